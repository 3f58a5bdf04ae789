//! Input and output at the edges: WAV captures, NMEA sentences, depth logs, CSV/JSON/GeoJSON exports.

pub mod depth;
pub mod export;
pub mod nmea;
pub mod wav;
