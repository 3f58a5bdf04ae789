//! Input and output at the edges: WAV captures, NMEA sentences, depth logs, CSV/JSON/GeoJSON exports.

pub mod depth;
pub mod export;
pub mod nmea;
pub mod wav;

// The live runtime's edges (`tracking-buoy run`): endpoints, sinks, inputs.
#[cfg(feature = "alsa")]
pub mod alsa_in;
#[cfg(feature = "live")]
pub mod audio_in;
#[cfg(feature = "live")]
pub mod depth_in;
#[cfg(feature = "live")]
pub mod endpoint;
#[cfg(feature = "live")]
pub mod gnss_in;
#[cfg(feature = "live")]
pub mod gpsd;
#[cfg(feature = "live")]
pub mod http;
#[cfg(feature = "live")]
pub mod mav;
#[cfg(feature = "live")]
pub mod net;
#[cfg(feature = "live")]
pub mod nmea_out;
#[cfg(feature = "live")]
pub mod outcome;
#[cfg(feature = "live")]
pub mod serial;
#[cfg(feature = "live")]
pub mod thrust_out;
