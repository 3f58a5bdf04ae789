//! # tracking-buoy
//!
//! Positions an underwater vehicle (UUV) from an autonomous surface buoy by
//! acoustic ranging, after Li, Ruan, Zhou, Sun, Luo, "Positioning of Unmanned
//! Underwater Vehicle Based on Autonomous Tracking Buoy", Sensors 2023, 23, 4398.
//!
//! Data flows one way:
//!
//! ```text
//! samples ─▶ ranging ─▶ preprocess ─▶ control ─▶ thrusters
//!                 ranges + GNSS + depth ─▶ geo ─▶ fixes
//! ```
//!
//! `io` sits at the edges (WAV, NMEA, CSV/GeoJSON); `synth` makes hydrophone
//! captures with exact ground truth; `sim` (feature `sim`) drives the same
//! stages from outside with vehicle dynamics.
//!
//! Conventions (see `README.md`): buoy body frame x to starboard, y forward,
//! z up; navigation frame NED; heading clockwise from true north; emission k
//! at `t_k = t_0 + k·T` on the synchronized clock, sample `n` of a stream at
//! `n / fs`; an arrival is the time the START of the pulse reaches a
//! hydrophone; `ρ_i = c·(arrival_i − t_k)`.
#![forbid(unsafe_code)]
#![warn(missing_docs)]

pub mod acoustics;
pub mod control;
pub mod fix;
pub mod geo;
pub mod geometry;
pub mod io;
pub mod pipeline;
pub mod preprocess;
pub mod ranging;
pub mod rng;
#[cfg(feature = "sim")]
pub mod sim;
pub mod synth;
pub mod waveform;
