//! The controller in closed loop with a simple kinematic buoy (first-order
//! speed and yaw-rate lags), ranges computed from the geometry, optionally
//! with Gaussian noise. Checks that Algorithm 1 goes Capture → Track →
//! Synchronize and stays over the UUV.

use tracking_buoy::control::{
    ControlConfig, ControlInput, ControlOutput, ControlState, Controller,
};
use tracking_buoy::geometry::{body_to_ned, ArrayGeometry};
use tracking_buoy::rng::Rng;

struct Buoy {
    n_m: f64,
    e_m: f64,
    heading_rad: f64,
    speed_m_per_s: f64,
    yaw_rate_rad_s: f64,
}

impl Buoy {
    /// At N = E = 0, heading north, not moving.
    fn at_rest_at_origin() -> Buoy {
        Buoy {
            n_m: 0.0,
            e_m: 0.0,
            heading_rad: 0.0,
            speed_m_per_s: 0.0,
            yaw_rate_rad_s: 0.0,
        }
    }

    fn step(&mut self, surge_cmd: f64, yaw_cmd: f64, dt: f64) {
        self.speed_m_per_s += (surge_cmd - self.speed_m_per_s) * (dt / 1.0).min(1.0);
        self.yaw_rate_rad_s += (yaw_cmd - self.yaw_rate_rad_s) * (dt / 0.3).min(1.0);
        self.heading_rad += self.yaw_rate_rad_s * dt;
        self.n_m += self.speed_m_per_s * self.heading_rad.cos() * dt;
        self.e_m += self.speed_m_per_s * self.heading_rad.sin() * dt;
    }

    fn ranges(&self, uuv_ned: [f64; 3], noise_m: f64, rng: &mut Rng) -> [f64; 3] {
        let g = ArrayGeometry::default();
        g.hydrophones_body_m().map(|h| {
            let p = body_to_ned(self.heading_rad, h);
            let d = [
                uuv_ned[0] - self.n_m - p[0],
                uuv_ned[1] - self.e_m - p[1],
                uuv_ned[2] - p[2],
            ];
            (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() + noise_m * rng.gaussian()
        })
    }

    fn horizontal_to(&self, uuv_ned: [f64; 3]) -> f64 {
        (uuv_ned[0] - self.n_m).hypot(uuv_ned[1] - self.e_m)
    }
}

/// Runs `seconds` of simulated time with pings every 0.2 s and a 20 ms
/// physics step; the UUV moves at `uuv_vel` (N, E) m/s.
fn run(
    config: ControlConfig,
    uuv0: [f64; 3],
    uuv_vel: [f64; 2],
    noise_m: f64,
    seconds: f64,
) -> (Buoy, [f64; 3], Vec<ControlOutput>) {
    let mut c = Controller::new(config).unwrap();
    let mut b = Buoy::at_rest_at_origin();
    let mut rng = Rng::new(7);
    let mut uuv = uuv0;
    let mut out = Vec::new();
    let (mut surge, mut yaw) = (0.0, 0.0);
    let steps = (seconds / 0.02) as usize;
    for k in 0..steps {
        let t = k as f64 * 0.02;
        if k % 10 == 0 {
            let r = b.ranges(uuv, noise_m, &mut rng);
            let o = c.update(&ControlInput::with_ping(t, r, t, uuv[2], b.heading_rad));
            surge = o.surge_m_per_s;
            yaw = o.yaw_rate_rad_s;
            out.push(o);
        }
        b.step(surge, yaw, 0.02);
        uuv[0] += uuv_vel[0] * 0.02;
        uuv[1] += uuv_vel[1] * 0.02;
    }
    (b, uuv, out)
}

#[test]
fn static_uuv_is_captured_tracked_and_synchronized() {
    // UUV 50 m away at 127° from north, 10 m deep; buoy heading north.
    let uuv = [-30.0, 40.0, 10.0];
    let (b, uuv, out) = run(ControlConfig::default(), uuv, [0.0, 0.0], 0.0, 150.0);
    let states: Vec<ControlState> = out.iter().map(|o| o.state).collect();
    let first = |s: ControlState| states.iter().position(|&x| x == s);
    let (cap, trk, syn) = (
        first(ControlState::Capture),
        first(ControlState::Track),
        first(ControlState::Synchronize),
    );
    assert!(
        cap.is_some() && trk > cap && syn > trk,
        "{cap:?} {trk:?} {syn:?}"
    );
    assert_eq!(*states.last().unwrap(), ControlState::Synchronize);
    let d = b.horizontal_to(uuv);
    assert!(d < 0.15, "final horizontal distance {d} m");
    // Fixes published in Synchronize agree with the truth (noise-free ranges).
    let last = out.last().unwrap();
    let fix = last.fix.expect("fix published in Synchronize");
    assert!(fix.horizontal_m < 0.15, "{fix:?}");
    // No transition churn once synchronized.
    let syn = syn.unwrap();
    let after = out[syn..].iter().filter(|o| o.transition.is_some()).count();
    assert!(after <= 4, "{after} transitions after synchronizing");
}

#[test]
fn proportional_capture_follows_moving_uuv_with_noisy_ranges() {
    let config = ControlConfig::steering();
    // UUV starts behind-left and drives east at 0.3 m/s; ranges with 1 mm noise
    // (carrier-phase grade).
    let (b, uuv, out) = run(config, [-20.0, -15.0, 8.0], [0.0, 0.3], 0.001, 200.0);
    let d = b.horizontal_to(uuv);
    if std::env::var("DBG").is_ok() {
        for o in out.iter().step_by(5) {
            eprintln!(
                "{:6.1} {:12} {:?} u={:.3} r={:.3} h={:?} az={:?}",
                o.time_s,
                o.state.as_str(),
                o.transition.map(|t| t.reason),
                o.surge_m_per_s,
                o.yaw_rate_rad_s,
                o.terms.horizontal_m,
                o.terms.azimuth_rad.map(f64::to_degrees)
            );
        }
    }
    assert!(d < 1.0, "final horizontal distance {d} m");
    assert!(out.iter().any(|o| o.state == ControlState::Synchronize));
    assert!(out
        .iter()
        .all(|o| o.surge_m_per_s.is_finite() && o.yaw_rate_rad_s.is_finite()));
}

#[test]
fn paper_spin_with_envelope_grade_noise_gets_close() {
    // 1 cm range noise (envelope ranging): Track must bring the buoy near
    // the UUV even if δ = 5 cm is then hard to hold.
    let (b, uuv, out) = run(
        ControlConfig::default(),
        [25.0, -25.0, 12.0],
        [0.0, 0.0],
        0.01,
        150.0,
    );
    let d = b.horizontal_to(uuv);
    assert!(d < 1.5, "final horizontal distance {d} m");
    assert!(out.iter().any(|o| o.state == ControlState::Track));
}

#[test]
fn paper_static_scenario_path_is_nearly_straight() {
    // Section 4: buoy at (0, 0), UUV at (200, 80) m (x east, y north in the
    // paper's plots; here N = 80, E = 200), σ = 0.95, trigger 10°, MINHA 3°,
    // δ = 0.05 m. Straight line 215.41 m.
    let uuv = [80.0, 200.0, 10.0];
    let mut c = Controller::new(ControlConfig::paper()).unwrap();
    let mut b = Buoy::at_rest_at_origin();
    let mut rng = Rng::new(1);
    let (mut surge, mut yaw) = (0.0, 0.0);
    let (mut path_m, mut captures, mut synced) = (0.0, 0, false);
    for k in 0..(400.0 / 0.02) as usize {
        let t = k as f64 * 0.02;
        if k % 10 == 0 {
            let r = b.ranges(uuv, 0.0, &mut rng);
            let o = c.update(&ControlInput::with_ping(t, r, t, uuv[2], b.heading_rad));
            surge = o.surge_m_per_s;
            yaw = o.yaw_rate_rad_s;
            if o.transition
                .is_some_and(|tr| tr.to == ControlState::Capture)
            {
                captures += 1;
            }
            if o.state == ControlState::Synchronize {
                synced = true;
                break;
            }
        }
        let (n0, e0) = (b.n_m, b.e_m);
        b.step(surge, yaw, 0.02);
        path_m += (b.n_m - n0).hypot(b.e_m - e0);
    }
    let straight = 80f64.hypot(200.0);
    assert!(synced, "never synchronized");
    // Measured: 215.56 m (1.0007 × the straight line) and 4 captures;
    // asserted: 1.003 × (+0.3 %, a quarter of the paper's best excess of
    // 0.55 %) and 1..=6 captures (the paper's MINHA 3° run made 13).
    assert!(
        path_m < 1.003 * straight,
        "path {path_m} m vs straight {straight} m"
    );
    assert!((1..=6).contains(&captures), "{captures}");
    if std::env::var("DBG").is_ok() {
        eprintln!("path {path_m:.3} m, straight {straight:.2} m, captures {captures}");
    }
}

/// Seconds from the first ping to the first Capture → Track transition.
fn capture_time_s(config: ControlConfig, uuv: [f64; 3]) -> Option<f64> {
    let mut c = Controller::new(config).unwrap();
    let mut b = Buoy::at_rest_at_origin();
    let mut rng = Rng::new(3);
    let (mut surge, mut yaw) = (0.0, 0.0);
    for k in 0..(120.0 / 0.02) as usize {
        let t = k as f64 * 0.02;
        if k % 10 == 0 {
            let r = b.ranges(uuv, 0.0, &mut rng);
            let o = c.update(&ControlInput::with_ping(t, r, t, uuv[2], b.heading_rad));
            if o.state == ControlState::Track {
                return Some(t);
            }
            surge = o.surge_m_per_s;
            yaw = o.yaw_rate_rad_s;
        }
        b.step(surge, yaw, 0.02);
    }
    None
}

#[test]
fn corrected_boc_rule_turns_the_short_way() {
    use tracking_buoy::control::SpinRule;
    // UUV behind-starboard at 150° from the bow (ρ2 > ρ3, D in ∠BOC).
    let a = 150f64.to_radians();
    let uuv = [40.0 * a.cos(), 40.0 * a.sin(), 10.0];
    let corrected = capture_time_s(ControlConfig::paper(), uuv);
    let mut printed = ControlConfig::paper();
    printed.capture.spin_rule = SpinRule::Paper;
    let paper = capture_time_s(printed, uuv);
    // The short way: 150° at 0.2 rad/s is about 13 s.
    let corrected = corrected.expect("corrected rule captures");
    assert!(corrected < 16.0, "corrected rule took {corrected} s");
    // The printed rule turns counter-clockwise, which brings the UUV to
    // behind-port, where the same rule turns clockwise again: the buoy hunts
    // around dead astern and never captures.
    assert_eq!(paper, None, "printed rule captured after {paper:?} s");
    if std::env::var("DBG").is_ok() {
        eprintln!("capture from 150°: corrected ∠BOC rule {corrected:.1} s, printed rule {paper:?} (120 s limit)");
    }
}

/// The published `RelativeFix` points the right way: with δ widened to 10 m
/// (so Synchronize is reached at offsets of metres) and exact ranges, the
/// fix's north/east equals the true UUV offset from O at every heading and
/// offset tried. A mirrored or rotated offset would be metres off.
#[test]
fn relative_fix_north_east_is_the_true_vector() {
    let mut config = ControlConfig::paper();
    config.capture.sigma = 0.0;
    config.capture.minha_rad = std::f64::consts::PI;
    config.capture.trigger_rad = std::f64::consts::PI;
    config.track.delta_m = 10.0;
    config.track.sync_exit_m = 20.0;
    let mut rng = Rng::new(2);
    let mut checked = 0;
    for heading_deg in [0.0, 37.0, 90.0, 160.0, 215.0, 300.0] {
        for offset in [
            [3.0, 0.0],
            [0.0, 4.0],
            [-2.5, 1.5],
            [1.0, -5.0],
            [-4.0, -3.0],
        ] {
            let mut c = Controller::new(config).unwrap();
            let b = Buoy {
                n_m: 10.0,
                e_m: -7.0,
                heading_rad: f64::to_radians(heading_deg),
                speed_m_per_s: 0.0,
                yaw_rate_rad_s: 0.0,
            };
            // First synchronize over a UUV 1 m dead ahead (capture ends only
            // with ρ1 the smallest range), then move it to the offset: from
            // Synchronize there is no re-capture, and 20 m is the exit.
            let (s, c_) = b.heading_rad.sin_cos();
            let ahead = [b.n_m + c_, b.e_m + s, 10.0];
            let uuv = [b.n_m + offset[0], b.e_m + offset[1], 10.0];
            let mut fix = None;
            for k in 0..12 {
                let t = 0.2 * k as f64;
                let target = if k < 6 { ahead } else { uuv };
                let r = b.ranges(target, 0.0, &mut rng);
                let o = c.update(&ControlInput::with_ping(t, r, t, uuv[2], b.heading_rad));
                if k == 5 {
                    assert_eq!(o.state, ControlState::Synchronize, "{heading_deg}°");
                }
                if k >= 6 && o.state == ControlState::Synchronize {
                    fix = o.fix;
                }
            }
            let f = fix.unwrap_or_else(|| panic!("no fix at {heading_deg}°, {offset:?}"));
            let err = (f.north_m - offset[0]).hypot(f.east_m - offset[1]);
            // Exact ranges: the only error is the depth-based horizontal
            // model's blend, centimetres at these offsets.
            assert!(
                err < 0.05,
                "heading {heading_deg}°, offset {offset:?}: fix N {:.3} E {:.3} ({err:.3} m off)",
                f.north_m,
                f.east_m
            );
            checked += 1;
        }
    }
    assert_eq!(checked, 30);
}
