//! What the pipeline emits for each ping: a fix by each method, or why not.

use std::fmt;

use crate::fix::FixError;
use crate::geo::{BuoyState, GeoError, GeoFix, UtcTime};
use crate::ranging::PingRecord;

use super::input::HeadingSource;

/// How a fix was computed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FixMethod {
    /// Eq. (11)–(18) of Li et al. 2023, corrected (vector lever arm, WGS84):
    /// ρ1 and the depth give the horizontal distance from hydrophone A, laid
    /// along the heading. Valid only while synchronized (the buoy within δ
    /// of the UUV's surface projection), as in the paper.
    Paper,
    /// The per-ping 3D fix from ρ1–ρ3, the carrier phases and the depth
    /// (`crate::fix::FixSolver`, carrier-phase mode), with its error estimate.
    Fix3d,
}

impl FixMethod {
    /// The name used in outputs (`method` column).
    pub fn as_str(self) -> &'static str {
        match self {
            FixMethod::Paper => "paper",
            FixMethod::Fix3d => "fix3d",
        }
    }
}

/// Why a ping has no fix by a method. Every ping that was emitted gets a
/// fix or one of these: a missing fix is reported, never hidden.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NoFixReason {
    /// The method is switched off.
    Disabled,
    /// The ranging core found no pulse on these channels (bit i = channel i).
    NotDetected {
        /// Bit mask of the channels without a detection.
        missing_channels: u8,
    },
    /// No GNSS position at the reception time.
    NoGnss {
        /// Time from the nearest epoch to the reception, s, if any epoch was seen.
        nearest_s: Option<f64>,
        /// Width of the bracketing gap when it was too wide, s.
        gap_s: Option<f64>,
    },
    /// No heading, or none recent enough.
    StaleHeading {
        /// Time from the nearest heading to the reception, s, if any.
        nearest_s: Option<f64>,
    },
    /// No depth at the emission time.
    NoDepth {
        /// Time from the nearest depth sample to the emission, s, if any.
        nearest_s: Option<f64>,
        /// Width of the bracketing gap when it was too wide (`--max-depth-gap`), s.
        gap_s: Option<f64>,
    },
    /// ρ1 is shorter than the vertical separation: an arrival before the
    /// pulse could have got there. Either the sample clock does not match
    /// the emission grid (start time, rate) or the depth is wrong.
    ClockMismatch {
        /// The slant range, m.
        range_m: f64,
        /// The vertical separation hydrophone–UUV, m.
        vertical_m: f64,
    },
    /// Paper method: the buoy is not within δ of the UUV.
    NotSynchronized {
        /// Horizontal distance from hydrophone A from ρ1 and the depth, m.
        horizontal_m: f64,
        /// δ, m.
        radius_m: f64,
    },
    /// The 3D fix's integer carrier cycles are doubtful (ratio test).
    AmbiguousCycles {
        /// Second-best over best score.
        ratio: f64,
    },
    /// The channels' SNRs differ by more than a point source 0.6 m across
    /// can explain: one channel's fit is distorted and its phase not to be
    /// trusted (see `PipelineConfig::max_snr_spread_db`).
    InconsistentChannels {
        /// Highest minus lowest channel SNR, dB.
        snr_spread_db: f64,
    },
    /// The 3D solver refused the ranges.
    Solver(FixError),
    /// Geolocation refused the inputs.
    Geo(GeoError),
}

impl NoFixReason {
    /// A short code for CSV output.
    pub fn code(&self) -> &'static str {
        match self {
            NoFixReason::Disabled => "disabled",
            NoFixReason::NotDetected { .. } => "not_detected",
            NoFixReason::NoGnss { .. } => "no_gnss",
            NoFixReason::StaleHeading { .. } => "stale_heading",
            NoFixReason::NoDepth { .. } => "no_depth",
            NoFixReason::ClockMismatch { .. } => "clock_mismatch",
            NoFixReason::NotSynchronized { .. } => "not_synchronized",
            NoFixReason::AmbiguousCycles { .. } => "ambiguous_cycles",
            NoFixReason::InconsistentChannels { .. } => "inconsistent_channels",
            NoFixReason::Solver(_) => "solver",
            NoFixReason::Geo(_) => "geo",
        }
    }
}

fn opt_s(v: Option<f64>) -> String {
    v.map_or("none seen".into(), |x| format!("{x:+.3} s away"))
}

impl fmt::Display for NoFixReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            NoFixReason::Disabled => write!(f, "method disabled"),
            NoFixReason::NotDetected { missing_channels } => {
                write!(f, "no pulse detected on channel mask {missing_channels:03b}")
            }
            NoFixReason::NoGnss { nearest_s, gap_s } => write!(
                f,
                "no GNSS position at reception (nearest epoch {}{})",
                opt_s(*nearest_s),
                gap_s.map_or(String::new(), |g| format!(", gap {g:.3} s"))
            ),
            NoFixReason::StaleHeading { nearest_s } => {
                write!(f, "no recent heading (nearest {})", opt_s(*nearest_s))
            }
            NoFixReason::NoDepth { nearest_s, gap_s } => write!(
                f,
                "no UUV depth at emission (nearest sample {}{})",
                opt_s(*nearest_s),
                gap_s.map_or(String::new(), |g| format!(", gap {g:.3} s"))
            ),
            NoFixReason::ClockMismatch { range_m, vertical_m } => write!(
                f,
                "rho1 {range_m:.3} m is shorter than the vertical separation {vertical_m:.3} m: clock mismatch or wrong depth"
            ),
            NoFixReason::NotSynchronized {
                horizontal_m,
                radius_m,
            } => write!(
                f,
                "not synchronized: {horizontal_m:.3} m from A, delta {radius_m:.3} m"
            ),
            NoFixReason::AmbiguousCycles { ratio } => {
                write!(f, "carrier cycles doubtful (ratio {ratio:.2})")
            }
            NoFixReason::InconsistentChannels { snr_spread_db } => write!(
                f,
                "channel SNRs {snr_spread_db:.1} dB apart: a distorted arrival"
            ),
            NoFixReason::Solver(e) => write!(f, "3D fix: {e}"),
            NoFixReason::Geo(e) => write!(f, "geolocation: {e}"),
        }
    }
}

/// The buoy's state at a ping's reception, as interpolated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuoySample {
    /// Antenna position and attitude.
    pub state: BuoyState,
    /// Geoid separation of the epoch before, m.
    pub geoid_separation_m: Option<f64>,
    /// Source of the heading.
    pub heading_source: HeadingSource,
    /// GST horizontal 1σ, m, when the receiver sent it.
    pub gnss_horizontal_sigma_m: Option<f64>,
    /// GGA quality digit of the epoch before.
    pub quality: u8,
}

/// One method's fix of one ping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MethodFix {
    /// Which method.
    pub method: FixMethod,
    /// Position, time of validity (the emission), accuracy.
    pub geo: GeoFix,
    /// UUV position in the buoy body frame from O (x starboard, y forward,
    /// z up), m.
    pub body_m: [f64; 3],
    /// Integer-cycle ratio of the 3D fix (None for the paper method).
    pub ambiguity_ratio: Option<f64>,
}

/// Everything the pipeline knows about one emitted ping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PingOutcome {
    /// Emission index on the UTC grid (`t_k = epoch + k·T`).
    pub ping: u64,
    /// Emission time: every fix's time of validity.
    pub emission: UtcTime,
    /// Reception: the mean arrival over the detected channels (the end of
    /// the receive window when none was detected).
    pub reception: UtcTime,
    /// The ranging core's record (`emission_s` on the capture's clock).
    pub record: PingRecord,
    /// The buoy at reception, or why not.
    pub buoy: Result<BuoySample, NoFixReason>,
    /// The UUV's depth at emission, m, or why not.
    pub depth_m: Result<f64, NoFixReason>,
    /// The paper's fix.
    pub paper: Result<MethodFix, NoFixReason>,
    /// The 3D fix.
    pub fix3d: Result<MethodFix, NoFixReason>,
}

impl PingOutcome {
    /// The fix by `method`.
    pub fn fix(&self, method: FixMethod) -> &Result<MethodFix, NoFixReason> {
        match method {
            FixMethod::Paper => &self.paper,
            FixMethod::Fix3d => &self.fix3d,
        }
    }

    /// True when every channel detected the pulse.
    pub fn detected(&self) -> bool {
        self.record.detected_count() == crate::ranging::record::CHANNELS
    }
}
