//! A firmware-grade follower for a moving UUV, selectable beside the
//! paper's ATC-NTP state machine ([`super::Controller`], which stays as it
//! is for reproducing Li et al. 2023).
//!
//! Where ATC-NTP turns toward the UUV and drives over it with a PID on the
//! range-derived distance (Eq. (8)–(11)), the follower
//! 1. estimates the UUV's NED position and velocity with two
//!    constant-velocity Kalman filters (a survey line, a turn) mixed by the
//!    interacting multiple model and fed with each fix and its covariance
//!    ([`super::target::TargetFilter`]);
//! 2. predicts the UUV over the ping latency (the fix is valid at the
//!    emission time, one ping before the decision) plus an actuation lead;
//! 3. asks for the ground velocity `v_ref = v̂_uuv + k_p·(p̂_uuv − p̂_buoy)`
//!    (UUV velocity feed-forward plus a position correction), both
//!    positions predicted to the same instant (the buoy's from its GNSS
//!    position and velocity), scaled down to what the hull can reach
//!    through the water: `|v_ref + I| ≤ max_speed_m_per_s`, so a following
//!    current adds to the ground speed and a head current takes from it;
//! 4. closes the loop on the buoy's own GNSS velocity: the water-relative
//!    velocity it steers for is `w = v_ref + I + k_v·(v_ref − v_gnss)`
//!    (limited to `max_speed_m_per_s`) with `İ = k_i·(v_ref − v_gnss)`, so
//!    `I` learns minus the current; while `w` is at the limit, the integral
//!    does not learn the part of the error along it (anti-windup), and
//!    nothing while the hull has not yet turned onto `w` (a turn's lag is
//!    not a current);
//! 5. points the hull along `w` (or against it, driving astern, when that
//!    is the shorter turn) and asks for the surge speed `w·bow`; below
//!    `hold_heading_below_m_per_s` it holds its heading instead of
//!    turning toward a direction that is mostly noise;
//! 6. turns surge speed and yaw rate into the two thrusts with the hull's
//!    steady-state drag (feed-forward) plus a proportional term on the
//!    measured surge speed and gyro yaw rate, yaw first at the limit
//!    (surge first below 45° of heading error while capturing: until the
//!    buoy first reaches the UUV), and limits each thrust and its rate of
//!    change.
//!
//! Heading and the array: the three hydrophones sit 120° apart on a circle,
//! so the carrier-phase fix has the same geometry (the same HDOP) at every
//! heading; what spoils it is turning (the array rotates during the 8 ms
//! pulse and between pings). A twin-thruster hull can only move along its
//! bow axis, so the follower holds the heading of the motion it needs and
//! never spins: its yaw rate is limited to `max_yaw_rate_rad_s`, and it
//! reverses rather than turning through more than 90° + hysteresis.
//!
//! Missing pings: the filter predicts (coasts) for `coast_s`, then the
//! commanded velocity is ramped to zero over `slowdown_s`, then the thrust
//! is zero (Wait) until a fix returns; after more than `max_gap_s` without a
//! fix the filter restarts at the next one.
//!
//! Firmware-grade: configuration split from state, every update bounded
//! (a 4-state filter, no loop that depends on the data), no allocation
//! after construction, only `core` arithmetic; every update returns the
//! terms behind its command.

use super::target::{FixUse, ManoeuvreModel, TargetEstimate, TargetFilter, TargetFix};

/// The hull model the follower inverts for its feed-forward (steady-state
/// drag) and feedback scaling. Body frame as Fossen's: surge forward, yaw
/// positive clockwise seen from above.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HullModel {
    /// Surge mass incl. added mass, kg.
    pub surge_mass_kg: f64,
    /// Yaw inertia incl. added inertia, kg·m².
    pub yaw_inertia_kg_m2: f64,
    /// Linear and quadratic surge drag, N·s/m and N·s²/m².
    pub surge_drag: [f64; 2],
    /// Linear and quadratic yaw drag, N·m·s and N·m·s².
    pub yaw_drag: [f64; 2],
    /// Lateral distance of each thruster from the centre line, m.
    pub arm_m: f64,
    /// Largest forward thrust of one thruster, N.
    pub max_forward_n: f64,
    /// Largest reverse thrust of one thruster (positive number), N.
    pub max_reverse_n: f64,
}

/// Tuning of the follower. Units in the names; see the module doc for the
/// structure.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerConfig {
    /// The hull.
    pub hull: HullModel,
    /// The UUV filter's two regimes (straight line, turn) and how the UUV
    /// switches between them ([`ManoeuvreModel`]; equal PSDs give one plain
    /// constant-velocity filter).
    pub uuv_model: ManoeuvreModel,
    /// Innovation gate on the squared Mahalanobis distance (2 dof).
    pub gate_chi2: f64,
    /// Velocity σ of a new track, m/s.
    pub initial_speed_sigma_m_per_s: f64,
    /// 1σ noise of the buoy's GNSS (Doppler) velocity per axis, m/s: while
    /// the hull is at its speed limit, the velocity integral learns only
    /// while the hull's heading is within `asin(σ_v / v_max)` of its
    /// water-velocity demand (the cross-velocity a larger misalignment
    /// makes exceeds the measurement noise and is the turn's, not the
    /// current's).
    pub gnss_velocity_sigma_m_per_s: f64,
    /// Variance added to each fix's covariance for the buoy's own GNSS
    /// position error (the fix is GNSS + offset), m² per axis.
    pub gnss_variance_m2: f64,
    /// Lead added to the prediction beyond the decision time (the delay
    /// until a command acts: half a control period plus the thrust lag), s.
    pub lead_s: f64,
    /// Position gain, 1/s.
    pub position_gain_per_s: f64,
    /// Largest speed through the water asked for, m/s (the ground speed
    /// is this plus the learned current's component).
    pub max_speed_m_per_s: f64,
    /// Proportional gain of the GNSS velocity loop (dimensionless).
    pub velocity_gain: f64,
    /// Integral gain of the GNSS velocity loop, 1/s.
    pub velocity_integral_per_s: f64,
    /// Bound of the velocity integral (the largest current it can learn), m/s.
    pub velocity_integral_max_m_per_s: f64,
    /// Heading gain: yaw rate per heading error, 1/s.
    pub heading_gain_per_s: f64,
    /// Largest yaw rate asked for, rad/s.
    pub max_yaw_rate_rad_s: f64,
    /// Inner surge-speed loop bandwidth, 1/s (force = mass · gain · error).
    pub surge_loop_per_s: f64,
    /// Inner yaw-rate loop bandwidth, 1/s (moment = inertia · gain · error).
    pub yaw_loop_per_s: f64,
    /// Below this water-relative speed the heading is held, m/s.
    pub hold_heading_below_m_per_s: f64,
    /// Hysteresis of the ahead/astern choice beyond 90°, rad.
    pub reverse_hysteresis_rad: f64,
    /// Allow driving astern.
    pub reverse_allowed: bool,
    /// Largest rate of change of one thrust, N/s.
    pub max_thrust_rate_n_per_s: f64,
    /// Time without a fix the filter coasts at full authority, s.
    pub coast_s: f64,
    /// Then the command ramps to zero over this time, s.
    pub slowdown_s: f64,
    /// A fix gap longer than this restarts the filter at the next fix, s.
    pub max_gap_s: f64,
}

/// An invalid follower parameter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerConfigError {
    /// The field.
    pub field: &'static str,
    /// Its value.
    pub value: f64,
    /// What was expected.
    pub expected: &'static str,
}

impl core::fmt::Display for FollowerConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "follower config: {} = {} (expected {})",
            self.field, self.value, self.expected
        )
    }
}

impl std::error::Error for FollowerConfigError {}

/// How much a UUV's velocity wanders while it holds a survey line, m/s:
/// its speed and cross-track loops hold the velocity within a few cm/s
/// (0.05 m/s, 1σ) ...
pub const LINE_SPEED_WANDER_M_PER_S: f64 = 0.05;
/// ... over about its control loops' time constant, s. The quiet model's
/// white-acceleration PSD is the velocity variance gained per second,
/// `q = σ_v² / τ` = 1.25e-3 m²/s³.
pub const LINE_WANDER_TIME_S: f64 = 2.0;
/// The velocity change of a turn, m/s: a 90° turn at a survey speed of
/// 0.5 m/s changes the velocity by √2 · 0.5 ≈ 0.7 m/s ...
pub const TURN_SPEED_CHANGE_M_PER_S: f64 = 0.7;
/// ... within the time of a turn, s: 90° at a ROV's 0.4 rad/s takes ≈ 4 s.
/// The manoeuvring model's PSD is `Δv² / τ` ≈ 0.12 m²/s³, and the mean
/// sojourn in the manoeuvring regime is this time.
pub const TURN_TIME_S: f64 = 4.0;
/// The mean time between turns, s: a 30 m survey line at 0.5 m/s.
pub const LINE_TIME_S: f64 = 60.0;

impl FollowerConfig {
    /// Defaults for a hull. The UUV filter: the quiet and manoeuvring
    /// models from [`LINE_SPEED_WANDER_M_PER_S`], [`LINE_WANDER_TIME_S`],
    /// [`TURN_SPEED_CHANGE_M_PER_S`], [`TURN_TIME_S`] and [`LINE_TIME_S`]
    /// (a single constant-velocity filter had to trade the lag at a corner
    /// against the noise on a line with one PSD; 0.05 m²/s³ gave 0.208 m
    /// of mean distance in the sync trial where the two models give
    /// 0.1975 m, `docs/sim.md`). The gate is the χ²
    /// (2 dof) quantile for a false rejection probability of 1e-4:
    /// −2·ln(1e-4) = 18.42. The GNSS variance: 1.1 cm per axis (RTK 1 cm +
    /// 1 ppm at 1 km); its velocity noise 0.05 m/s (a receiver's Doppler
    /// velocity, 1σ). Position gain 0.8/s: the loop's bandwidth stays
    /// below the hull's surge response (m/d ≈ 1 s) and the 5 Hz sampling.
    /// Lead 0.1 s: the thrust lag plus the rise of the command. The other
    /// gains (velocity 0.2 and 0.3/s, heading 1.5/s, surge and yaw loops
    /// 2/s and 3/s) were chosen in the simulator's sync trial (acoustic
    /// mode, Desistek SAGA, seeds 1–5); `docs/control.md` lists the
    /// neighbours tried and what they gave.
    pub fn for_hull(hull: HullModel) -> Self {
        FollowerConfig {
            hull,
            uuv_model: ManoeuvreModel {
                quiet_accel_psd_m2_s3: LINE_SPEED_WANDER_M_PER_S * LINE_SPEED_WANDER_M_PER_S
                    / LINE_WANDER_TIME_S,
                manoeuvre_accel_psd_m2_s3: TURN_SPEED_CHANGE_M_PER_S * TURN_SPEED_CHANGE_M_PER_S
                    / TURN_TIME_S,
                quiet_sojourn_s: LINE_TIME_S,
                manoeuvre_sojourn_s: TURN_TIME_S,
            },
            gnss_velocity_sigma_m_per_s: 0.05,
            gate_chi2: -2.0 * 1e-4f64.ln(),
            initial_speed_sigma_m_per_s: 1.0,
            gnss_variance_m2: 0.011 * 0.011,
            lead_s: 0.1,
            position_gain_per_s: 0.8,
            max_speed_m_per_s: 1.0,
            velocity_gain: 0.2,
            velocity_integral_per_s: 0.3,
            velocity_integral_max_m_per_s: 1.5,
            heading_gain_per_s: 1.5,
            max_yaw_rate_rad_s: 0.5,
            surge_loop_per_s: 2.0,
            yaw_loop_per_s: 3.0,
            hold_heading_below_m_per_s: 0.05,
            reverse_hysteresis_rad: 20f64.to_radians(),
            reverse_allowed: true,
            max_thrust_rate_n_per_s: 4.0 * hull.max_forward_n,
            coast_s: 0.6,
            slowdown_s: 2.0,
            max_gap_s: 5.0,
        }
    }

    /// Checks every field.
    pub fn validate(&self) -> Result<(), FollowerConfigError> {
        let h = &self.hull;
        let positive = [
            ("hull.surge_mass_kg", h.surge_mass_kg),
            ("hull.yaw_inertia_kg_m2", h.yaw_inertia_kg_m2),
            ("hull.arm_m", h.arm_m),
            ("hull.max_forward_n", h.max_forward_n),
            ("hull.max_reverse_n", h.max_reverse_n),
            (
                "uuv_model.quiet_accel_psd_m2_s3",
                self.uuv_model.quiet_accel_psd_m2_s3,
            ),
            (
                "uuv_model.manoeuvre_accel_psd_m2_s3",
                self.uuv_model.manoeuvre_accel_psd_m2_s3,
            ),
            ("uuv_model.quiet_sojourn_s", self.uuv_model.quiet_sojourn_s),
            (
                "uuv_model.manoeuvre_sojourn_s",
                self.uuv_model.manoeuvre_sojourn_s,
            ),
            ("gate_chi2", self.gate_chi2),
            (
                "initial_speed_sigma_m_per_s",
                self.initial_speed_sigma_m_per_s,
            ),
            ("position_gain_per_s", self.position_gain_per_s),
            ("max_speed_m_per_s", self.max_speed_m_per_s),
            ("heading_gain_per_s", self.heading_gain_per_s),
            ("max_yaw_rate_rad_s", self.max_yaw_rate_rad_s),
            ("max_thrust_rate_n_per_s", self.max_thrust_rate_n_per_s),
            ("max_gap_s", self.max_gap_s),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(FollowerConfigError {
                    field,
                    value,
                    expected: "finite and > 0",
                });
            }
        }
        let non_negative = [
            ("hull.surge_drag[0]", h.surge_drag[0]),
            ("hull.surge_drag[1]", h.surge_drag[1]),
            ("hull.yaw_drag[0]", h.yaw_drag[0]),
            ("hull.yaw_drag[1]", h.yaw_drag[1]),
            ("gnss_variance_m2", self.gnss_variance_m2),
            (
                "gnss_velocity_sigma_m_per_s",
                self.gnss_velocity_sigma_m_per_s,
            ),
            ("lead_s", self.lead_s),
            ("velocity_gain", self.velocity_gain),
            ("velocity_integral_per_s", self.velocity_integral_per_s),
            (
                "velocity_integral_max_m_per_s",
                self.velocity_integral_max_m_per_s,
            ),
            ("surge_loop_per_s", self.surge_loop_per_s),
            ("yaw_loop_per_s", self.yaw_loop_per_s),
            (
                "hold_heading_below_m_per_s",
                self.hold_heading_below_m_per_s,
            ),
            ("reverse_hysteresis_rad", self.reverse_hysteresis_rad),
            ("coast_s", self.coast_s),
            ("slowdown_s", self.slowdown_s),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(FollowerConfigError {
                    field,
                    value,
                    expected: "finite and >= 0",
                });
            }
        }
        if h.surge_drag[0] + h.surge_drag[1] <= 0.0 || h.yaw_drag[0] + h.yaw_drag[1] <= 0.0 {
            return Err(FollowerConfigError {
                field: "hull.surge_drag/yaw_drag",
                value: 0.0,
                expected: "some linear or quadratic drag in surge and yaw",
            });
        }
        if self.reverse_hysteresis_rad >= core::f64::consts::FRAC_PI_2 {
            return Err(FollowerConfigError {
                field: "reverse_hysteresis_rad",
                value: self.reverse_hysteresis_rad,
                expected: "below π/2",
            });
        }
        Ok(())
    }
}

/// One update's inputs: the buoy's navigation sensors now and, when a ping
/// was received, the UUV fix it gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerInput {
    /// Decision time, s.
    pub time_s: f64,
    /// The UUV fix of the latest ping (NED, with covariance), if any.
    pub fix: Option<TargetFix>,
    /// Buoy GNSS position now (north, east), m.
    pub position_ned_m: [f64; 2],
    /// Buoy GNSS velocity over ground now (north, east), m/s.
    pub velocity_ned_m_per_s: [f64; 2],
    /// Heading, rad clockwise from north.
    pub heading_rad: f64,
    /// Yaw rate from the gyro, rad/s (positive clockwise).
    pub yaw_rate_rad_s: f64,
}

/// What the follower is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum FollowerMode {
    /// No usable fix yet (or lost): zero thrust.
    Wait,
    /// Fixes arriving: following.
    Follow,
    /// No fix for less than `coast_s`: following the prediction.
    Coast,
    /// No fix for longer: the command ramps to zero.
    SlowDown,
}

impl FollowerMode {
    /// Lower-case name.
    pub fn as_str(self) -> &'static str {
        match self {
            FollowerMode::Wait => "wait",
            FollowerMode::Follow => "follow",
            FollowerMode::Coast => "coast",
            FollowerMode::SlowDown => "slow-down",
        }
    }
}

/// The terms behind one command.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FollowerTerms {
    /// The UUV estimate predicted to the decision time plus the lead.
    pub target: TargetEstimate,
    /// Position error target − buoy, both predicted to t + lead (north, east), m.
    pub position_error_ned_m: [f64; 2],
    /// Ground velocity asked for, m/s.
    pub velocity_ref_ned_m_per_s: [f64; 2],
    /// Velocity integral (minus the learned current), m/s.
    pub velocity_integral_ned_m_per_s: [f64; 2],
    /// Water-relative velocity steered for, m/s.
    pub water_velocity_ned_m_per_s: [f64; 2],
    /// Heading reference, rad.
    pub heading_ref_rad: f64,
    /// Driving astern.
    pub astern: bool,
    /// Authority factor (1 following, ramping to 0 in slow-down).
    pub authority: f64,
    /// Capturing: the buoy has not yet reached the UUV since the track
    /// started (surge before yaw below 45° of heading error).
    pub capturing: bool,
    /// Probability that the UUV is turning (the target filter's
    /// manoeuvring regime).
    pub manoeuvre_probability: f64,
}

/// One update's result.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FollowerOutput {
    /// Mode after this update.
    pub mode: FollowerMode,
    /// What became of the fix offered, if one was.
    pub fix_use: Option<FixUse>,
    /// Surge speed asked for (water-relative), m/s.
    pub surge_m_per_s: f64,
    /// Yaw rate asked for, rad/s.
    pub yaw_rate_rad_s: f64,
    /// Thrust of the left and right thrusters, N (within the limits).
    pub thrust_n: [f64; 2],
    /// Some thrust or rate limit was active.
    pub saturated: bool,
    /// The terms.
    pub terms: FollowerTerms,
}

/// The follower's state.
#[derive(Clone, Copy, Debug)]
pub struct Follower {
    config: FollowerConfig,
    filter: TargetFilter,
    integral: [f64; 2],
    heading_ref_rad: Option<f64>,
    astern: bool,
    last_time_s: Option<f64>,
    last_fix_time_s: Option<f64>,
    last_fix_received_s: Option<f64>,
    last_thrust_n: [f64; 2],
    captured: bool,
}

fn wrap_pi(a: f64) -> f64 {
    let t = core::f64::consts::TAU;
    let w = (a + core::f64::consts::PI).rem_euclid(t) - core::f64::consts::PI;
    if w.is_finite() {
        w
    } else {
        0.0
    }
}

/// The largest `s` in [0, 1] with `|s·v + i| ≤ v_max`: how much of the
/// ground velocity `v` the hull can reach through the water when `i` is
/// minus the current. 0 when even `s = 0` is out of reach (a current
/// faster than the hull), 1 when `v` itself is reachable.
fn reachable_scale(v: [f64; 2], i: [f64; 2], v_max: f64) -> f64 {
    let reach = |s: f64| (s * v[0] + i[0]).hypot(s * v[1] + i[1]) <= v_max;
    if reach(1.0) {
        return 1.0;
    }
    // |s·v + i|² = v_max²: a² s² + 2 b s + (|i|² − v_max²) = 0.
    let a2 = v[0] * v[0] + v[1] * v[1];
    let b = v[0] * i[0] + v[1] * i[1];
    let c0 = i[0] * i[0] + i[1] * i[1] - v_max * v_max;
    let disc = b * b - a2 * c0;
    if a2 <= 0.0 || c0 > 0.0 || disc < 0.0 {
        return 0.0;
    }
    let s = (-b + disc.sqrt()) / a2;
    if s.is_finite() {
        s.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

fn finite2(v: [f64; 2]) -> bool {
    v[0].is_finite() && v[1].is_finite()
}

impl Follower {
    /// A validated follower.
    pub fn new(config: FollowerConfig) -> Result<Self, FollowerConfigError> {
        config.validate()?;
        Ok(Follower {
            filter: TargetFilter::interacting(
                config.uuv_model,
                config.gate_chi2,
                config.initial_speed_sigma_m_per_s,
            ),
            config,
            integral: [0.0; 2],
            heading_ref_rad: None,
            astern: false,
            last_time_s: None,
            last_fix_time_s: None,
            last_fix_received_s: None,
            last_thrust_n: [0.0; 2],
            captured: false,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &FollowerConfig {
        &self.config
    }

    /// The UUV filter.
    pub fn filter(&self) -> &TargetFilter {
        &self.filter
    }

    /// Back to the state after `new()`, without allocation.
    pub fn reset(&mut self) {
        self.filter.reset();
        self.integral = [0.0; 2];
        self.heading_ref_rad = None;
        self.astern = false;
        self.last_time_s = None;
        self.last_fix_time_s = None;
        self.last_fix_received_s = None;
        self.last_thrust_n = [0.0; 2];
        self.captured = false;
    }

    fn zero(&mut self, mode: FollowerMode, fix_use: Option<FixUse>, dt: f64) -> FollowerOutput {
        let thrust_n = self.rate_limit([0.0; 2], dt);
        FollowerOutput {
            mode,
            fix_use,
            surge_m_per_s: 0.0,
            yaw_rate_rad_s: 0.0,
            thrust_n,
            saturated: false,
            terms: FollowerTerms::default(),
        }
    }

    fn rate_limit(&mut self, want: [f64; 2], dt: f64) -> [f64; 2] {
        let step = self.config.max_thrust_rate_n_per_s * dt;
        let mut out = [0.0; 2];
        for (i, o) in out.iter_mut().enumerate() {
            let prev = self.last_thrust_n[i];
            *o = want[i].clamp(prev - step, prev + step);
        }
        self.last_thrust_n = out;
        out
    }

    /// One update (call once per control period, with or without a fix).
    /// Never panics; a non-finite or backwards time gives a zero command.
    pub fn update(&mut self, input: &FollowerInput) -> FollowerOutput {
        let c = self.config;
        let t = input.time_s;
        let dt = match self.last_time_s {
            Some(t0) if t.is_finite() && t > t0 => (t - t0).min(1.0),
            Some(_) => {
                // Backwards or non-finite time: hold nothing, change nothing.
                return FollowerOutput {
                    mode: FollowerMode::Wait,
                    fix_use: None,
                    surge_m_per_s: 0.0,
                    yaw_rate_rad_s: 0.0,
                    thrust_n: [0.0; 2],
                    saturated: false,
                    terms: FollowerTerms::default(),
                };
            }
            None if t.is_finite() => 0.0,
            None => return self.zero(FollowerMode::Wait, None, 0.0),
        };
        self.last_time_s = Some(t);
        // The fix: add the buoy's own GNSS variance, restart after a gap.
        let fix_use = input.fix.map(|f| {
            let mut f = f;
            f.covariance_m2[0][0] += c.gnss_variance_m2;
            f.covariance_m2[1][1] += c.gnss_variance_m2;
            if let Some(last) = self.last_fix_time_s {
                if f.time_s - last > c.max_gap_s {
                    self.filter.reset();
                }
            }
            let u = self.filter.update(&f);
            if matches!(u, FixUse::Initialized | FixUse::Updated) {
                self.last_fix_time_s = Some(f.time_s);
                self.last_fix_received_s = Some(t);
            }
            u
        });
        let nav_ok = finite2(input.position_ned_m)
            && finite2(input.velocity_ned_m_per_s)
            && input.heading_rad.is_finite()
            && input.yaw_rate_rad_s.is_finite();
        let since_fix = match self.last_fix_received_s {
            Some(r) => t - r,
            None => f64::INFINITY,
        };
        let lost = since_fix > c.coast_s + c.slowdown_s;
        if !nav_ok || !self.filter.is_initialized() || lost {
            self.integral = [0.0; 2];
            // A track found again starts with a capture.
            self.captured = false;
            return self.zero(FollowerMode::Wait, fix_use, dt);
        }
        let (mode, authority) = if since_fix <= 1e-9 {
            (FollowerMode::Follow, 1.0)
        } else if since_fix <= c.coast_s {
            (FollowerMode::Coast, 1.0)
        } else {
            let a = if c.slowdown_s > 0.0 {
                (1.0 - (since_fix - c.coast_s) / c.slowdown_s).clamp(0.0, 1.0)
            } else {
                0.0
            };
            (FollowerMode::SlowDown, a)
        };
        let Some(target) = self.filter.predict(t + c.lead_s) else {
            return self.zero(FollowerMode::Wait, fix_use, dt);
        };
        // Guidance: UUV velocity feed-forward + position correction, both
        // positions predicted to the same instant t + lead (the buoy's with
        // its GNSS velocity), so the lead compensates the actuation delay
        // without placing the buoy ahead of the UUV.
        let e = [
            target.position_ned_m[0]
                - (input.position_ned_m[0] + c.lead_s * input.velocity_ned_m_per_s[0]),
            target.position_ned_m[1]
                - (input.position_ned_m[1] + c.lead_s * input.velocity_ned_m_per_s[1]),
        ];
        let mut v_ref = [
            target.velocity_ned_m_per_s[0] + c.position_gain_per_s * e[0],
            target.velocity_ned_m_per_s[1] + c.position_gain_per_s * e[1],
        ];
        // The speed limit is the hull's, through the water: the ground
        // velocity v is reachable while |v + I| ≤ v_max (I is minus the
        // learned current), so a following current adds to the ground speed
        // and a head current takes from it.
        let k = reachable_scale(v_ref, self.integral, c.max_speed_m_per_s);
        v_ref = [v_ref[0] * k * authority, v_ref[1] * k * authority];
        // GNSS velocity loop.
        let ev = [
            v_ref[0] - input.velocity_ned_m_per_s[0],
            v_ref[1] - input.velocity_ned_m_per_s[1],
        ];
        let mut w = [
            authority * (v_ref[0] + self.integral[0] + c.velocity_gain * ev[0]),
            authority * (v_ref[1] + self.integral[1] + c.velocity_gain * ev[1]),
        ];
        let mut w_speed = w[0].hypot(w[1]);
        let w_saturated = w_speed > c.max_speed_m_per_s;
        if w_saturated {
            let s = c.max_speed_m_per_s / w_speed;
            w = [w[0] * s, w[1] * s];
            w_speed = c.max_speed_m_per_s;
        }
        // Conditional integration (anti-windup): while the hull is at its
        // speed limit, the part of the velocity error along the saturated
        // direction is the limit's doing, not the current's, so the
        // integral learns only the part across it (and all of it when that
        // part would shrink the demand).
        let mut learn = ev;
        if w_saturated && w_speed > 0.0 {
            let u = [w[0] / w_speed, w[1] / w_speed];
            let along = ev[0] * u[0] + ev[1] * u[1];
            if along > 0.0 {
                learn = [ev[0] - along * u[0], ev[1] - along * u[1]];
            }
        }
        let imax = c.velocity_integral_max_m_per_s;
        // While at the limit, a heading that has not yet turned onto `w`
        // makes a ground-velocity error across it that is the turn's lag,
        // not the current: the integral learns only while the misalignment
        // (ahead or astern) is within asin(σ_v / v_max), where the error it
        // makes is below the GNSS velocity noise.
        if w_saturated {
            let off = wrap_pi(w[1].atan2(w[0]) - input.heading_rad).abs();
            let off = off.min(core::f64::consts::PI - off);
            let aligned_within = (c.gnss_velocity_sigma_m_per_s / c.max_speed_m_per_s)
                .min(1.0)
                .asin();
            if off > aligned_within {
                learn = [0.0; 2];
            }
        }
        for (i, ei) in learn.iter().enumerate() {
            self.integral[i] =
                (self.integral[i] + c.velocity_integral_per_s * ei * dt).clamp(-imax, imax);
        }
        // Heading: along w (or against it, astern), held when |w| is small.
        let psi = input.heading_rad;
        let mut heading_ref = self.heading_ref_rad.unwrap_or(psi);
        if w_speed >= c.hold_heading_below_m_per_s {
            let course = w[1].atan2(w[0]);
            let off = wrap_pi(course - psi).abs();
            let limit = core::f64::consts::FRAC_PI_2
                + if self.astern {
                    -c.reverse_hysteresis_rad
                } else {
                    c.reverse_hysteresis_rad
                };
            self.astern = c.reverse_allowed && off > limit;
            heading_ref = if self.astern {
                wrap_pi(course + core::f64::consts::PI)
            } else {
                course
            };
        }
        self.heading_ref_rad = Some(heading_ref);
        let (sp, cp) = psi.sin_cos();
        let surge_ref = w[0] * cp + w[1] * sp;
        let yaw_ref = (c.heading_gain_per_s * wrap_pi(heading_ref - psi))
            .clamp(-c.max_yaw_rate_rad_s, c.max_yaw_rate_rad_s);
        // Measured water-relative surge: GNSS velocity plus the learned
        // current correction (the integral is minus the current).
        let surge_meas = (input.velocity_ned_m_per_s[0] + self.integral[0]) * cp
            + (input.velocity_ned_m_per_s[1] + self.integral[1]) * sp;
        let h = &c.hull;
        let x_n = h.surge_drag[0] * surge_ref
            + h.surge_drag[1] * surge_ref * surge_ref.abs()
            + h.surge_mass_kg * c.surge_loop_per_s * (surge_ref - surge_meas);
        let n_nm = h.yaw_drag[0] * yaw_ref
            + h.yaw_drag[1] * yaw_ref * yaw_ref.abs()
            + h.yaw_inertia_kg_m2 * c.yaw_loop_per_s * (yaw_ref - input.yaw_rate_rad_s);
        // Allocation: T_L − T_R = N/arm, T_L + T_R = X. Yaw first at the
        // limit (the heading that keeps the motion along the bow), except
        // while capturing: until the buoy first reaches the UUV (the first
        // update whose demand is within the speed limit) the task is the
        // shortest time to reach it, and while the heading error is below
        // 45° the motion along the course exceeds the motion across it
        // (cos > sin), so surge goes first and the turn takes what is left.
        if !w_saturated {
            self.captured = true;
        }
        let capturing = !self.captured;
        let half_diff = n_nm / (2.0 * h.arm_m);
        let surge_first =
            capturing && wrap_pi(heading_ref - psi).abs() < core::f64::consts::FRAC_PI_4;
        let (half_sum, d) = if surge_first {
            let hs = (0.5 * x_n).clamp(-h.max_reverse_n, h.max_forward_n);
            let room = (h.max_forward_n - hs).min(hs + h.max_reverse_n).max(0.0);
            (hs, half_diff.clamp(-room, room))
        } else {
            let max_diff = h.max_forward_n.min(h.max_reverse_n);
            let d = half_diff.clamp(-max_diff, max_diff);
            let lo = -h.max_reverse_n + d.abs();
            let hi = h.max_forward_n - d.abs();
            ((0.5 * x_n).clamp(lo, hi), d)
        };
        let want = [half_sum + d, half_sum - d];
        let thrust_n = self.rate_limit(want, dt);
        let saturated = d != half_diff
            || half_sum != 0.5 * x_n
            || thrust_n[0] != want[0]
            || thrust_n[1] != want[1];
        FollowerOutput {
            mode,
            fix_use,
            surge_m_per_s: surge_ref,
            yaw_rate_rad_s: yaw_ref,
            thrust_n,
            saturated,
            terms: FollowerTerms {
                target,
                position_error_ned_m: e,
                velocity_ref_ned_m_per_s: v_ref,
                velocity_integral_ned_m_per_s: self.integral,
                water_velocity_ned_m_per_s: w,
                heading_ref_rad: heading_ref,
                astern: self.astern,
                authority,
                capturing,
                manoeuvre_probability: self.filter.manoeuvre_probability(),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_speed_limit_is_through_the_water() {
        // 2 m/s asked, hull 1 m/s: half of it in still water, more with a
        // following current (I = −current), less against one, none when
        // the current outruns the hull.
        let close = |a: f64, b: f64| (a - b).abs() < 1e-12;
        assert!(close(reachable_scale([2.0, 0.0], [0.0, 0.0], 1.0), 0.5));
        assert!(close(reachable_scale([2.0, 0.0], [-0.5, 0.0], 1.0), 0.75));
        assert!(close(reachable_scale([2.0, 0.0], [0.5, 0.0], 1.0), 0.25));
        assert_eq!(reachable_scale([2.0, 0.0], [1.5, 0.0], 1.0), 0.0);
        assert_eq!(reachable_scale([0.3, 0.4], [0.0, 0.0], 1.0), 1.0);
        // Across the current: |(2s, 0) + (0, 0.6)| = 1 at s = 0.4.
        assert!(close(reachable_scale([2.0, 0.0], [0.0, 0.6], 1.0), 0.4));
        assert_eq!(reachable_scale([f64::NAN, 0.0], [0.0, 0.0], 1.0), 0.0);
    }

    fn hull() -> HullModel {
        // The Desistek SAGA preset of `sim::vehicle`.
        HullModel {
            surge_mass_kg: 11.7182,
            yaw_inertia_kg_m2: 0.9159,
            surge_drag: [11.7391, 10.0],
            yaw_drag: [5.0, 2.0],
            arm_m: 0.119,
            max_forward_n: 20.0,
            max_reverse_n: 20.0,
        }
    }

    fn input(t: f64, fix: Option<[f64; 2]>) -> FollowerInput {
        FollowerInput {
            time_s: t,
            fix: fix.map(|p| TargetFix {
                time_s: t - 0.2,
                north_m: p[0],
                east_m: p[1],
                covariance_m2: [[4e-4, 0.0], [0.0, 4e-4]],
            }),
            position_ned_m: [0.0; 2],
            velocity_ned_m_per_s: [0.0; 2],
            heading_rad: 0.0,
            yaw_rate_rad_s: 0.0,
        }
    }

    #[test]
    fn waits_without_a_fix_then_drives_toward_the_uuv() {
        let mut f = Follower::new(FollowerConfig::for_hull(hull())).unwrap();
        let o = f.update(&input(0.0, None));
        assert_eq!((o.mode, o.thrust_n), (FollowerMode::Wait, [0.0; 2]));
        // UUV 5 m dead ahead: drive forward, no turn.
        let mut o = f.update(&input(0.2, Some([5.0, 0.0])));
        for k in 2..10 {
            o = f.update(&input(0.2 * k as f64, Some([5.0, 0.0])));
        }
        assert_eq!(o.mode, FollowerMode::Follow);
        assert!(
            o.thrust_n[0] > 0.0 && (o.thrust_n[0] - o.thrust_n[1]).abs() < 1e-9,
            "{o:?}"
        );
        assert!(o.surge_m_per_s > 0.5 && !o.terms.astern);
    }

    #[test]
    fn turns_the_short_way_and_reverses_for_a_uuv_astern() {
        let mut f = Follower::new(FollowerConfig::for_hull(hull())).unwrap();
        // UUV to starboard (east): turn clockwise, left thrust harder.
        f.update(&input(0.0, Some([0.0, 5.0])));
        let o = f.update(&input(0.2, Some([0.0, 5.0])));
        assert!(
            o.yaw_rate_rad_s > 0.0 && o.thrust_n[0] > o.thrust_n[1],
            "{o:?}"
        );
        // UUV dead astern: no half turn, drive astern.
        let mut f = Follower::new(FollowerConfig::for_hull(hull())).unwrap();
        f.update(&input(0.0, Some([-5.0, 0.0])));
        let o = f.update(&input(0.2, Some([-5.0, 0.0])));
        assert!(o.terms.astern && o.surge_m_per_s < 0.0, "{o:?}");
        assert!(o.yaw_rate_rad_s.abs() < 1e-9, "{o:?}");
    }

    #[test]
    fn captures_surge_first_then_holds_heading_first() {
        // UUV 6 m away, 30° to starboard: while capturing, both thrusters
        // push forward (surge first below 45°) and the turn gets the rest.
        let bearing = 30f64.to_radians();
        let far = [6.0 * bearing.cos(), 6.0 * bearing.sin()];
        let mut c = FollowerConfig::for_hull(hull());
        c.max_thrust_rate_n_per_s = 1e6;
        let mut f = Follower::new(c).unwrap();
        f.update(&input(0.0, Some(far)));
        let o = f.update(&input(0.2, Some(far)));
        assert!(o.terms.capturing, "{o:?}");
        assert!(o.thrust_n[0] > 0.0 && o.thrust_n[1] > 0.0, "{o:?}");
        assert!(o.thrust_n[0] > o.thrust_n[1], "turning to starboard: {o:?}");
        // Once it has been within its speed limit (the buoy next to the
        // UUV), the capture is over: the same far, off-heading demand (the
        // buoy's GNSS now 6 m away again) turns first.
        let mut f = Follower::new(c).unwrap();
        let beside = |t: f64, buoy: [f64; 2]| FollowerInput {
            position_ned_m: buoy,
            ..input(t, Some(far))
        };
        f.update(&beside(0.0, [far[0] - 0.05, far[1]]));
        let o = f.update(&beside(0.2, [far[0] - 0.05, far[1]]));
        assert!(!o.terms.capturing, "{o:?}");
        let o = f.update(&beside(0.4, [0.0, 0.0]));
        assert_eq!(o.fix_use, Some(FixUse::Updated));
        assert!(!o.terms.capturing, "{o:?}");
        assert!(
            o.thrust_n[0] > 0.0 && o.thrust_n[1] < 0.0,
            "yaw first: the thrusters turn the hull ({o:?})"
        );
    }

    #[test]
    fn respects_thrust_and_rate_limits_and_coasts_then_stops() {
        let cfg = FollowerConfig::for_hull(hull());
        let mut f = Follower::new(cfg).unwrap();
        let mut last = [0.0; 2];
        let mut t = 0.0;
        for k in 0..20 {
            let o = f.update(&input(t, Some([30.0 * (k % 2) as f64 - 15.0, 40.0])));
            for (i, &u) in o.thrust_n.iter().enumerate() {
                assert!((-20.0 - 1e-9..=20.0 + 1e-9).contains(&u), "{o:?}");
                assert!(
                    (u - last[i]).abs() <= cfg.max_thrust_rate_n_per_s * 0.2 + 1e-9,
                    "{o:?}"
                );
            }
            last = o.thrust_n;
            t += 0.2;
        }
        // No more fixes: coast, slow down, stop.
        let mut modes = [false; 4];
        for _ in 0..20 {
            let o = f.update(&input(t, None));
            modes[o.mode as usize] = true;
            t += 0.2;
        }
        let o = f.update(&input(t, None));
        assert_eq!(o.mode, FollowerMode::Wait);
        assert!(modes[FollowerMode::Coast as usize] && modes[FollowerMode::SlowDown as usize]);
        // A bad time changes nothing and commands zero.
        let o = f.update(&input(f64::NAN, Some([1.0, 1.0])));
        assert_eq!(o.thrust_n, [0.0; 2]);
    }

    #[test]
    fn rejects_bad_configuration() {
        let mut c = FollowerConfig::for_hull(hull());
        c.position_gain_per_s = -1.0;
        let e = Follower::new(c).unwrap_err();
        assert_eq!(e.field, "position_gain_per_s");
        let mut c = FollowerConfig::for_hull(hull());
        c.hull.yaw_drag = [0.0, 0.0];
        assert!(Follower::new(c).is_err());
    }
}
