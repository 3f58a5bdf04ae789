//! The paper's controller (ATC-NTP, `crate::control`) driven by the
//! simulator: ping record → `crate::preprocess` checks (eq. (1)–(3) and the
//! depth check) → a smoother (eq. (4) block mean, sliding mean, alpha-beta or
//! none) → `Controller::update` → mixer → thrust.
//!
//! The mixer's full-scale surge speed and yaw rate are set to the vehicle's
//! steady top speed and top yaw rate, so a normalised command of 1 asks
//! for what the thrusters can deliver; normalised thrust maps to newtons
//! through the vehicle's asymmetric forward/reverse limits.

use super::closed_loop::{BuoyController, ControlDecision, ControlInput, MeasuredFix, Phase};
use super::sensors::NavReading;
use super::vehicle::{ThrusterParams, VehicleParams};
use super::SimError;
use crate::control::{ControlConfig, ControlState, Controller};
use crate::preprocess::{AlphaBeta, BlockMean, SlidingMean, Smoother, TripleCheck};

/// Which smoother sits between the checks and the controller.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SmootherKind {
    /// Every accepted triple goes straight to the controller.
    None,
    /// Eq. (4) as published: one mean per `len` accepted triples.
    BlockMean {
        /// Block length (10 in the paper).
        len: usize,
    },
    /// Mean of the last `len` accepted triples, every ping.
    SlidingMean {
        /// Window length.
        len: usize,
    },
    /// Alpha-beta tracker per range (Benedict–Bordner β).
    AlphaBeta {
        /// Position gain α.
        alpha: f64,
    },
}

/// Settings of the ATC-NTP controller in the simulator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AtcNtpSettings {
    /// The controller's configuration (σ, trigger, MINHA, δ, gains …).
    pub config: ControlConfig,
    /// Smoother.
    pub smoother: SmootherKind,
    /// Range tolerance of the eq. (1)–(3) checks, m.
    pub check_tolerance_m: f64,
    /// Beyond the paper: hand the controller the azimuth and horizontal
    /// distance of the carrier-phase 3D fix (`crate::fix`) instead of its
    /// own estimates from the (smoothed) envelope ranges.
    pub use_fix_bearing: bool,
}

impl AtcNtpSettings {
    /// The paper's settings: σ, trigger 10°, this MINHA, δ = 0.05 m, the
    /// fixed-rate spin, no smoothing beyond the checks.
    pub fn paper(sigma: f64, minha_deg: f64) -> Self {
        let mut config = ControlConfig::paper();
        config.capture.sigma = sigma;
        config.capture.minha_rad = minha_deg.to_radians();
        config.capture.trigger_rad = 10f64.to_radians();
        config.track.delta_m = 0.05;
        AtcNtpSettings {
            config,
            smoother: SmootherKind::None,
            check_tolerance_m: 0.1,
            use_fix_bearing: false,
        }
    }
}

enum AnySmoother {
    None,
    Block(BlockMean),
    Sliding(SlidingMean),
    AlphaBeta(AlphaBeta),
}

impl AnySmoother {
    fn update(&mut self, t_s: f64, r: [f64; 3]) -> Option<[f64; 3]> {
        match self {
            AnySmoother::None => Some(r),
            AnySmoother::Block(s) => s.update(t_s, r),
            AnySmoother::Sliding(s) => s.update(t_s, r),
            AnySmoother::AlphaBeta(s) => s.update(t_s, r),
        }
    }
}

/// ATC-NTP as a [`BuoyController`].
pub struct AtcNtpController {
    controller: Controller,
    check: TripleCheck,
    smoother: AnySmoother,
    thrusters: ThrusterParams,
    previous_nav: Option<(f64, NavReading)>,
    use_fix_bearing: bool,
}

fn stage(stage: &'static str, e: impl std::fmt::Display) -> SimError {
    SimError::Stage {
        stage,
        message: e.to_string(),
    }
}

impl AtcNtpController {
    /// Builds the controller for this vehicle.
    pub fn new(settings: &AtcNtpSettings, vehicle: &VehicleParams) -> Result<Self, SimError> {
        vehicle.validate()?;
        let mut config = settings.config;
        config.mixer.full_surge_m_per_s = vehicle.top_speed_m_per_s();
        config.mixer.full_yaw_rate_rad_s = vehicle.top_yaw_rate_rad_per_s();
        let (u, r) = (
            config.mixer.full_surge_m_per_s,
            config.mixer.full_yaw_rate_rad_s,
        );
        let q = |d: f64, d2: f64, x: f64| d2 * x * x / (d * x + d2 * x * x);
        config.mixer.surge_quadratic_fraction =
            q(vehicle.linear_damping[0], vehicle.quadratic_damping[0], u);
        config.mixer.yaw_quadratic_fraction =
            q(vehicle.linear_damping[2], vehicle.quadratic_damping[2], r);
        let controller = Controller::new(config).map_err(|e| stage("control", e))?;
        let check = TripleCheck::new(&config.geometry, settings.check_tolerance_m)
            .map_err(|e| stage("preprocess", e))?;
        let smoother = match settings.smoother {
            SmootherKind::None => AnySmoother::None,
            SmootherKind::BlockMean { len } => {
                AnySmoother::Block(BlockMean::new(len).map_err(|e| stage("preprocess", e))?)
            }
            SmootherKind::SlidingMean { len } => {
                AnySmoother::Sliding(SlidingMean::new(len).map_err(|e| stage("preprocess", e))?)
            }
            SmootherKind::AlphaBeta { alpha } => AnySmoother::AlphaBeta(
                AlphaBeta::benedict_bordner(alpha).map_err(|e| stage("preprocess", e))?,
            ),
        };
        Ok(AtcNtpController {
            controller,
            check,
            smoother,
            thrusters: vehicle.thrusters.clone(),
            previous_nav: None,
            use_fix_bearing: settings.use_fix_bearing,
        })
    }

    /// The wrapped controller.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }
}

impl BuoyController for AtcNtpController {
    fn name(&self) -> &'static str {
        "atc-ntp"
    }

    fn decide(&mut self, input: &ControlInput<'_>) -> Result<ControlDecision, SimError> {
        let depth = input.uuv_depth_m;
        let smoothed = input.record.and_then(|rec| {
            let checked = match self.check.with_uuv_depth(depth.max(0.0)) {
                Ok(c) => c.check_record(rec),
                Err(_) => self.check.check_record(rec),
            };
            checked
                .accepted_m()
                .and_then(|r| self.smoother.update(rec.emission_s, r))
                .map(|r| (r, rec.emission_s))
        });
        let mut ci = match smoothed {
            Some((r, t_emit)) => crate::control::ControlInput::with_ping(
                input.time_s,
                r,
                t_emit,
                depth,
                input.nav.heading_rad,
            ),
            None => crate::control::ControlInput::without_ping(
                input.time_s,
                depth,
                input.nav.heading_rad,
            ),
        };
        ci.speed_m_per_s = input.nav.speed_m_per_s();
        if self.use_fix_bearing && ci.ranges_m.is_some() {
            if let Some(f) = input.relative_fix {
                ci.azimuth_rad = Some(f.azimuth_rad);
                ci.horizontal_m = Some(f.horizontal_m);
            }
        }
        let before = self.controller.state();
        let out = self.controller.update(&ci);
        let phase = match out.state {
            ControlState::Wait => Phase::Idle,
            ControlState::Capture => Phase::Capture,
            ControlState::Track => Phase::Track,
            ControlState::Synchronize => Phase::Synchronize,
        };
        // The fix is the UUV's offset from O at the ping's emission time; the
        // previous decision's GNSS reading was taken at that instant.
        let published_fix = out.fix.map(|f| {
            let base = match self.previous_nav {
                Some((t, nav)) if (t - f.time_s).abs() < 1e-6 => nav,
                _ => input.nav,
            };
            MeasuredFix {
                t_s: f.time_s,
                north_m: base.north_m + f.north_m,
                east_m: base.east_m + f.east_m,
            }
        });
        self.previous_nav = Some((input.time_s, input.nav));
        Ok(ControlDecision {
            thrust_cmd_n: [
                self.thrusters.thrust_for_command_n(out.thrusters.left),
                self.thrusters.thrust_for_command_n(out.thrusters.right),
            ],
            phase,
            capture_started: out.state == ControlState::Capture && before != ControlState::Capture,
            published_fix,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::dynamics::{rk4_step, BuoyState, Forcing};

    /// The mixer is calibrated against the quadratic drag: a commanded spin
    /// runs at the commanded rate (the linear mixer ran 0.25 rad/s at
    /// 0.29 rad/s on the Desistek SAGA), and half speed is half speed.
    #[test]
    fn commanded_spin_and_speed_are_what_the_hull_does() {
        for v in [VehicleParams::desistek_saga(), VehicleParams::otter()] {
            let c = AtcNtpController::new(&AtcNtpSettings::paper(0.95, 3.0), &v).unwrap();
            let mixer = c.controller().config().mixer;
            let run = |u: f64, r: f64| {
                let m = mixer.mix(u, r);
                let f = Forcing {
                    thrust_cmd_n: [
                        v.thrusters.thrust_for_command_n(m.left),
                        v.thrusters.thrust_for_command_n(m.right),
                    ],
                    ..Default::default()
                };
                let mut s = BuoyState::at_rest(0.0, 0.0, 0.0);
                for _ in 0..3000 {
                    s = rk4_step(&v, &s, &f, 0.01);
                }
                s
            };
            let s = run(0.0, 0.25);
            // The Otter's asymmetric thrusters push it ahead while spinning
            // (the Munk and Coriolis terms then change the rate a little).
            let tol = if v.name == "otter" { 0.01 } else { 1e-3 };
            assert!(
                (s.yaw_rate_rad_per_s - 0.25).abs() < tol,
                "{}: {}",
                v.name,
                s.yaw_rate_rad_per_s
            );
            let half = 0.5 * v.top_speed_m_per_s();
            let s = run(half, 0.0);
            assert!(
                (s.surge_m_per_s - half).abs() < 1e-3,
                "{}: {} vs {half}",
                v.name,
                s.surge_m_per_s
            );
        }
    }
}
