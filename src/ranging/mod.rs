//! The ranging core: three hydrophone streams in, one [`PingRecord`] per
//! emission out, with slant ranges ρ1, ρ2, ρ3.
//!
//! Emission `k` happens at `t_k = t_0 + k·T` on the synchronized clock; sample
//! `n` of the stream is at `n / fs`. The arrival on a channel is the time the
//! START of the direct-path pulse reaches that hydrophone, and
//! `ρ_i = c·(arrival_i − t_k)`.
//!
//! Pipeline per channel: a phase-invariant coarse matched filter
//! (`coarse`: quadrature demodulation and decimation at fs = 4·f0, direct
//! complex correlation otherwise) → per receive window a robust noise
//! estimate and candidates above a threshold → the exact fractional-delay
//! fit of the pulse model (`fit`) with a shape check → the first accepted
//! candidate is the direct path (`decide` documents what is rejected and
//! why). [`crb`] gives the Cramér–Rao bound of the arrival time and
//! [`naive`] the slow oracle the streaming core is tested against.

mod censored;
mod coarse;
mod combine;
pub mod config;
pub mod consistency;
mod core;
pub mod crb;
mod decide;
pub mod error;
mod fit;
mod front_end;
pub mod gate;
mod joint;
pub mod naive;
mod onset;
pub mod record;
pub(crate) mod scan_tail;
pub mod shape;

pub use self::core::RangingCore;
pub use config::{DetectionConfig, DetectorChoice, RangingConfig, MAX_WINDOW_SAMPLES};
pub use error::RangingError;
pub use gate::GateConfig;
pub use record::{ArrivalQuality, ChannelArrival, PingRecord, CHANNELS};
pub use shape::{PulseShape, ShapeEstimate};
