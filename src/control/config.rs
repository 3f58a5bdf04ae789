//! Controller configuration (separate from its state) and its validation.
//!
//! Units: metres, seconds, radians; yaw rates positive clockwise seen from
//! above (heading increasing).

use super::capture::{SpinRule, ThetaMaxForm};
use super::mixer::MixerConfig;
use super::pid::PidGains;
use super::track::HorizontalModel;
use crate::geometry::ArrayGeometry;
use std::fmt;

/// How the buoy turns toward the UUV while capturing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum CaptureStrategy {
    /// The paper's: spin at a fixed rate in the direction given by the sector
    /// rule until the capture criterion holds.
    FixedRateSpin {
        /// Spin rate, rad/s (> 0).
        yaw_rate_rad_s: f64,
    },
    /// Beyond the paper: yaw rate proportional to the estimated azimuth β
    /// (`gain·β`, clamped), from the range differences or from a bearing
    /// supplied by `crate::fix`. Also steers during Track. Falls back to the
    /// sector rule at the full rate when no azimuth is available.
    Proportional {
        /// Yaw rate per radian of azimuth, 1/s (> 0).
        gain_per_s: f64,
        /// Largest yaw rate, rad/s (> 0).
        max_yaw_rate_rad_s: f64,
    },
}

/// What surge speed the buoy keeps while it captures.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum CaptureSurge {
    /// Spin in place (the paper): surge command 0.
    #[default]
    Stop,
    /// Keep the last surge command (smoother path when re-capturing).
    KeepLast,
}

/// Capture (Section 3.2, Eq. (5) and (6)) and re-capture hysteresis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaptureConfig {
    /// Capture accuracy σ ∈ [0, 1] of Eq. (5) (0.95 in the paper).
    pub sigma: f64,
    /// Which form of Eq. (6) the terms report.
    pub theta_max_form: ThetaMaxForm,
    /// Which ∠BOC rule sets the spin direction.
    pub spin_rule: SpinRule,
    /// Track/Synchronize fall back to Capture when |azimuth| exceeds this,
    /// rad (10° in the paper).
    pub trigger_rad: f64,
    /// Capture ends when Eq. (5) holds AND |azimuth| ≤ MINHA, rad (3°, 5°,
    /// 7°, 9° in the paper). π makes Eq. (5) the only test; σ = 0 makes MINHA
    /// the only test.
    pub minha_rad: f64,
    /// How to turn.
    pub strategy: CaptureStrategy,
    /// Surge while capturing.
    pub surge: CaptureSurge,
    /// No re-capture from Track while the horizontal distance is below this,
    /// m (0 in the paper, which re-captures often near the UUV, where a few
    /// centimetres sideways are 10°). With the proportional strategy, Track
    /// steering is also faded in linearly over this distance.
    pub recapture_min_horizontal_m: f64,
}

impl Default for CaptureConfig {
    fn default() -> Self {
        CaptureConfig {
            sigma: 0.95,
            theta_max_form: ThetaMaxForm::Corrected,
            spin_rule: SpinRule::Corrected,
            trigger_rad: 10f64.to_radians(),
            minha_rad: 3f64.to_radians(),
            strategy: CaptureStrategy::FixedRateSpin {
                yaw_rate_rad_s: 0.2,
            },
            surge: CaptureSurge::Stop,
            recapture_min_horizontal_m: 0.0,
        }
    }
}

/// Whose speed is P(t−1) in Eq. (10).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PidBase {
    /// The controller's own previous command (default).
    #[default]
    Command,
    /// The buoy's measured speed from the input, when finite (Algorithm 1:
    /// "combine the current actual speed").
    MeasuredSpeed,
}

/// Tracking and synchronization (Section 3.3–3.4, Eq. (7)–(10)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrackConfig {
    /// Which form of Eq. (9) gives the error e.
    pub model: HorizontalModel,
    /// PID gains (units in [`PidGains`]).
    pub gains: PidGains,
    /// Slowest surge command, m/s (negative = reverse allowed).
    pub min_speed_m_per_s: f64,
    /// Fastest surge command, m/s.
    pub max_speed_m_per_s: f64,
    /// δ of Eq. (7): Track → Synchronize below this horizontal distance, m
    /// (0.5 dm = 0.05 m in the paper's simulation).
    pub delta_m: f64,
    /// Synchronize → Track above this horizontal distance, m (≥ δ; the gap is
    /// hysteresis against range noise). Re-capture is not triggered in
    /// Synchronize: right above the UUV the azimuth is undefined.
    pub sync_exit_m: f64,
    /// Range noise tolerated before ρ1 < |H − d_h| counts as impossible and
    /// before a range difference larger than the side counts as impossible, m.
    pub range_tolerance_m: f64,
    /// P(t−1) of Eq. (10).
    pub pid_base: PidBase,
}

impl Default for TrackConfig {
    fn default() -> Self {
        TrackConfig {
            model: HorizontalModel::Corrected,
            gains: PidGains::default(),
            min_speed_m_per_s: -0.3,
            max_speed_m_per_s: 1.0,
            delta_m: 0.05,
            sync_exit_m: 0.15,
            range_tolerance_m: 0.1,
            pid_base: PidBase::Command,
        }
    }
}

/// Missing pings: hold, then slow down, then wait.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkConfig {
    /// Keep the last command this long after the last usable ping, s.
    pub hold_s: f64,
    /// Then ramp the command linearly to zero over this long, s; after that
    /// the controller enters Wait (zero command) until a usable ping returns.
    pub slowdown_s: f64,
    /// A ping whose time of validity is older than this at the update is
    /// stale and ignored, s.
    pub max_age_s: f64,
}

impl Default for LinkConfig {
    fn default() -> Self {
        LinkConfig {
            hold_s: 0.6,
            slowdown_s: 2.0,
            max_age_s: 1.0,
        }
    }
}

/// Everything the controller needs; cheap to copy.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControlConfig {
    /// The hydrophone array.
    pub geometry: ArrayGeometry,
    /// Capture.
    pub capture: CaptureConfig,
    /// Track and synchronize.
    pub track: TrackConfig,
    /// Missing-ping behaviour.
    pub link: LinkConfig,
    /// Thruster mixer.
    pub mixer: MixerConfig,
}

impl ControlConfig {
    /// Algorithm 1 as published (with the errata corrected): fixed-rate spin
    /// in place, re-capture whenever the azimuth leaves the 10° band,
    /// σ = 0.95, MINHA = 3°, δ = 0.05 m. Same as `Default`.
    pub fn paper() -> Self {
        ControlConfig::default()
    }

    /// Beyond the paper: turn proportionally toward the estimated azimuth
    /// (1.0 /s, at most 0.6 rad/s) and keep steering in Track, keep the speed
    /// while re-capturing, and do not re-capture within 1 m of the UUV.
    pub fn steering() -> Self {
        let mut c = ControlConfig::default();
        c.capture.strategy = CaptureStrategy::Proportional {
            gain_per_s: 1.0,
            max_yaw_rate_rad_s: 0.6,
        };
        c.capture.surge = CaptureSurge::KeepLast;
        c.capture.recapture_min_horizontal_m = 1.0;
        c
    }
}

/// An invalid configuration value.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ControlConfigError {
    /// A parameter is outside its valid range.
    InvalidParameter {
        /// Field path, e.g. `capture.sigma`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// What is accepted.
        expected: &'static str,
    },
}

impl fmt::Display for ControlConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControlConfigError::InvalidParameter {
                field,
                value,
                expected,
            } => {
                write!(
                    f,
                    "invalid controller parameter {field} = {value}: expected {expected}"
                )
            }
        }
    }
}

impl std::error::Error for ControlConfigError {}

fn check(
    field: &'static str,
    value: f64,
    ok: bool,
    expected: &'static str,
) -> Result<(), ControlConfigError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(ControlConfigError::InvalidParameter {
            field,
            value,
            expected,
        })
    }
}

impl ControlConfig {
    /// Checks every field; [`super::Controller::new`] calls this.
    pub fn validate(&self) -> Result<(), ControlConfigError> {
        let g = &self.geometry;
        check("geometry.side_m", g.side_m, g.side_m > 0.0, "> 0")?;
        check(
            "geometry.hydrophone_depth_m",
            g.hydrophone_depth_m,
            g.hydrophone_depth_m >= 0.0,
            ">= 0",
        )?;
        let c = &self.capture;
        check(
            "capture.sigma",
            c.sigma,
            (0.0..=1.0).contains(&c.sigma),
            "in [0, 1]",
        )?;
        check(
            "capture.trigger_rad",
            c.trigger_rad,
            c.trigger_rad > 0.0 && c.trigger_rad <= std::f64::consts::PI,
            "in (0, π]",
        )?;
        let pi = std::f64::consts::PI;
        let minha_ok = c.minha_rad > 0.0 && (c.minha_rad <= c.trigger_rad || c.minha_rad == pi);
        check(
            "capture.minha_rad",
            c.minha_rad,
            minha_ok,
            "in (0, capture.trigger_rad], or π to disable",
        )?;
        match c.strategy {
            CaptureStrategy::FixedRateSpin { yaw_rate_rad_s } => {
                check(
                    "capture.strategy.yaw_rate_rad_s",
                    yaw_rate_rad_s,
                    yaw_rate_rad_s > 0.0,
                    "> 0",
                )?;
            }
            CaptureStrategy::Proportional {
                gain_per_s,
                max_yaw_rate_rad_s,
            } => {
                check(
                    "capture.strategy.gain_per_s",
                    gain_per_s,
                    gain_per_s > 0.0,
                    "> 0",
                )?;
                check(
                    "capture.strategy.max_yaw_rate_rad_s",
                    max_yaw_rate_rad_s,
                    max_yaw_rate_rad_s > 0.0,
                    "> 0",
                )?;
            }
        }
        check(
            "capture.recapture_min_horizontal_m",
            c.recapture_min_horizontal_m,
            c.recapture_min_horizontal_m >= 0.0,
            ">= 0",
        )?;
        let t = &self.track;
        check("track.gains.kp_per_s", t.gains.kp_per_s, true, "finite")?;
        check("track.gains.ki_per_s2", t.gains.ki_per_s2, true, "finite")?;
        check("track.gains.kd", t.gains.kd, true, "finite")?;
        check(
            "track.max_speed_m_per_s",
            t.max_speed_m_per_s,
            t.max_speed_m_per_s > 0.0,
            "> 0",
        )?;
        check(
            "track.min_speed_m_per_s",
            t.min_speed_m_per_s,
            t.min_speed_m_per_s < t.max_speed_m_per_s && t.min_speed_m_per_s <= 0.0,
            "<= 0 and < max_speed_m_per_s",
        )?;
        check("track.delta_m", t.delta_m, t.delta_m > 0.0, "> 0")?;
        check(
            "track.sync_exit_m",
            t.sync_exit_m,
            t.sync_exit_m >= t.delta_m,
            ">= track.delta_m",
        )?;
        check(
            "track.range_tolerance_m",
            t.range_tolerance_m,
            t.range_tolerance_m >= 0.0,
            ">= 0",
        )?;
        let l = &self.link;
        check("link.hold_s", l.hold_s, l.hold_s >= 0.0, ">= 0")?;
        check("link.slowdown_s", l.slowdown_s, l.slowdown_s >= 0.0, ">= 0")?;
        check("link.max_age_s", l.max_age_s, l.max_age_s > 0.0, "> 0")?;
        let m = &self.mixer;
        check(
            "mixer.full_surge_m_per_s",
            m.full_surge_m_per_s,
            m.full_surge_m_per_s > 0.0,
            "> 0",
        )?;
        check(
            "mixer.full_yaw_rate_rad_s",
            m.full_yaw_rate_rad_s,
            m.full_yaw_rate_rad_s > 0.0,
            "> 0",
        )?;
        check(
            "mixer.thrust_limit",
            m.thrust_limit,
            m.thrust_limit > 0.0 && m.thrust_limit <= 1.0,
            "in (0, 1]",
        )?;
        check(
            "mixer.dead_band",
            m.dead_band,
            (0.0..1.0).contains(&m.dead_band),
            "in [0, 1)",
        )?;
        check(
            "mixer.pwm_neutral_us",
            m.pwm_neutral_us,
            m.pwm_neutral_us > 0.0,
            "> 0",
        )?;
        for (field, q) in [
            ("mixer.surge_quadratic_fraction", m.surge_quadratic_fraction),
            ("mixer.yaw_quadratic_fraction", m.yaw_quadratic_fraction),
        ] {
            check(field, q, (0.0..=1.0).contains(&q), "in [0, 1]")?;
        }
        check(
            "mixer.pwm_full_scale_us",
            m.pwm_full_scale_us,
            m.pwm_full_scale_us > 0.0 && m.pwm_full_scale_us <= m.pwm_neutral_us,
            "in (0, pwm_neutral_us]",
        )?;
        Ok(())
    }
}
