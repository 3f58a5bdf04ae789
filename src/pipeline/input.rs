//! What the sources push: GNSS epochs and depth samples, with their times,
//! and how old each may be.

use crate::geo::{GeodeticPosition, UtcTime};

/// Where a heading came from (only `True` is used unless allowed).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum HeadingSource {
    /// A true heading (HDT, THS in an autonomous/valid mode).
    #[default]
    True,
    /// A magnetic heading corrected with its variation (HDG).
    Magnetic,
    /// Course over ground (RMC/VTG): the bow's direction only on a buoy
    /// under way; a labelled fallback.
    Course,
}

/// One GNSS epoch of the buoy's receiver: everything valid at one time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GnssEpoch {
    /// UTC of the epoch (GGA/GNS time on the date of RMC/ZDA).
    pub time: UtcTime,
    /// The antenna's position with ellipsoidal height (MSL + geoid
    /// separation), or `None` when the epoch has no valid fix.
    pub position: Option<GeodeticPosition>,
    /// Geoid separation N, m, when sent (output GGA altitudes use it).
    pub geoid_separation_m: Option<f64>,
    /// GGA quality digit (1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float…).
    pub quality: u8,
    /// Heading of the bow, degrees clockwise from true north, when sent in
    /// this epoch.
    pub heading_deg: Option<f64>,
    /// Its source.
    pub heading_source: HeadingSource,
    /// 1σ horizontal accuracy from GST (DRMS), m, when sent.
    pub horizontal_sigma_m: Option<f64>,
    /// 1σ vertical accuracy from GST, m, when sent.
    pub vertical_sigma_m: Option<f64>,
}

/// One reading of the UUV's depth gauge.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthSample {
    /// UTC of the reading.
    pub time: UtcTime,
    /// Depth below the sea surface, m (positive down).
    pub depth_m: f64,
}

/// How far apart (interpolation) and how old (hold) each input may be.
///
/// An input is interpolated between the two samples around the time it is
/// needed when they are at most `*_max_gap_s` apart; otherwise the nearest
/// sample is held if it is at most `*_max_age_s` away; otherwise the ping
/// has no such input (and says so).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InputLimits {
    /// GNSS position: largest interpolation gap, s.
    pub position_max_gap_s: f64,
    /// GNSS position: largest hold age, s (a buoy at 1 m/s moves 10 cm in 0.1 s).
    pub position_max_age_s: f64,
    /// Heading: largest interpolation gap, s.
    pub heading_max_gap_s: f64,
    /// Heading: largest hold age, s.
    pub heading_max_age_s: f64,
    /// Depth: largest interpolation gap, s (`--max-depth-gap`).
    pub depth_max_gap_s: f64,
    /// Depth: largest hold age, s.
    pub depth_max_age_s: f64,
    /// Accept course over ground as heading (labelled as such).
    pub accept_course_heading: bool,
    /// Accept magnetic headings (HDG with variation).
    pub accept_magnetic_heading: bool,
}

impl Default for InputLimits {
    /// GNSS at 1–20 Hz: interpolate across up to 1 s, hold 0.2 s (one
    /// ping); depth gauges at 1–10 Hz: interpolate across 2 s, hold 0.5 s.
    fn default() -> Self {
        InputLimits {
            position_max_gap_s: 1.0,
            position_max_age_s: 0.2,
            heading_max_gap_s: 1.0,
            heading_max_age_s: 0.2,
            depth_max_gap_s: 2.0,
            depth_max_age_s: 0.5,
            accept_course_heading: false,
            accept_magnetic_heading: true,
        }
    }
}
