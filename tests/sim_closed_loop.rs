//! Closed-loop runs of the simulator with the MPC baseline (ideal measurements).
// The built binary / module needs the `sim` feature (`cargo test --no-default-features` skips this file).
#![cfg(feature = "sim")]

use tracking_buoy::sim::closed_loop::{run, Phase, Scenario};
use tracking_buoy::sim::mpc::{Mpc, MpcConfig, MpcController};
use tracking_buoy::sim::uuv::{Trajectory, UuvConfig};

fn line_uuv() -> UuvConfig {
    UuvConfig {
        trajectory: Trajectory::Line {
            north_m: 15.0,
            east_m: 10.0,
            course_rad: 0.5,
            speed_m_per_s: 0.5,
        },
        depth_m: 10.0,
        depth_sigma_m: 0.05,
    }
}

fn mpc_for(sc: &Scenario) -> MpcController {
    MpcController::new(Mpc::new(MpcConfig::default(), sc.vehicle.clone()).unwrap())
}

#[test]
fn mpc_follows_a_moving_uuv_and_is_deterministic() {
    let sc = Scenario::calm(line_uuv(), 60.0, 7);
    let a = run(&sc, &mut mpc_for(&sc), |_| false).unwrap();
    let b = run(&sc, &mut mpc_for(&sc), |_| false).unwrap();
    assert_eq!(a.ticks.len(), 300);
    assert_eq!(
        a.ticks.last().unwrap().buoy,
        b.ticks.last().unwrap().buoy,
        "deterministic from the seed"
    );
    // After the approach, the buoy stays close to the UUV.
    let late: Vec<f64> = a.ticks[200..]
        .iter()
        .map(|t| t.horizontal_distance_m)
        .collect();
    let mean = late.iter().sum::<f64>() / late.len() as f64;
    assert!(mean < 1.0, "mean distance {mean} m");
    // Synchronization points under the common gate (the measured fix within 0.5 m).
    assert!(a
        .ticks
        .iter()
        .any(|t| tracking_buoy::sim::metrics::is_sync_point(
            t,
            tracking_buoy::sim::metrics::SYNC_GATE_M
        )));
    assert!((a.uuv_path_m - 30.0).abs() < 0.01, "{}", a.uuv_path_m);
    assert!(a.buoy_path_m > 30.0);
}

#[test]
fn invalid_scenarios_are_rejected() {
    let mut sc = Scenario::calm(line_uuv(), 10.0, 1);
    sc.physics_step_s = 0.03; // larger than half the 0.05 s thruster lag
    assert!(run(&sc, &mut mpc_for(&sc), |_| false).is_err());
    let mut sc = Scenario::calm(line_uuv(), 10.0, 1);
    sc.physics_step_s = 0.007; // not a fraction of 0.2 s
    assert!(run(&sc, &mut mpc_for(&sc), |_| false).is_err());
}

use tracking_buoy::sim::acoustic::AcousticConfig;
use tracking_buoy::sim::atc::{AtcNtpController, AtcNtpSettings};
use tracking_buoy::sim::closed_loop::MeasurementMode;
use tracking_buoy::sim::experiments::capture_uuv;
use tracking_buoy::sim::metrics::{first_capture, track_outcome};

fn paper_capture(sigma: f64, spin: f64) -> AtcNtpSettings {
    let mut s = AtcNtpSettings::paper(sigma, 180.0);
    s.config.capture.strategy = tracking_buoy::control::CaptureStrategy::FixedRateSpin {
        yaw_rate_rad_s: spin,
    };
    s
}

#[test]
fn atc_ntp_captures_from_170_degrees_within_the_corrected_bound_plus_latency() {
    let sc = Scenario::calm(capture_uuv(170.0, 40.0), 60.0, 2);
    let mut ctl = AtcNtpController::new(&paper_capture(0.95, 0.25), &sc.vehicle).unwrap();
    let mut ended = false;
    let log = run(&sc, &mut ctl, |t| {
        let stop = ended;
        ended = ended || t.decision.phase == Phase::Track;
        stop
    })
    .unwrap();
    let c = first_capture(&log).expect("captured");
    // θmax(0.95) = 2.9°, plus one ping of latency at 0.25 rad/s (2.9°) and the coast.
    assert!(c.capture_error_deg < 8.0, "{c:?}");
    // 165° at ≤ 0.25 rad/s cannot take less than 11 s: the paper's < 1 s is impossible here.
    assert!(c.capture_time_s > 10.0 && c.capture_time_s < 20.0, "{c:?}");
}

#[test]
fn acoustic_mode_runs_the_real_chain_and_steering_synchronizes() {
    let mut sc = Scenario::calm(capture_uuv(60.0, 12.0), 40.0, 4);
    sc.measurement = MeasurementMode::Acoustic(AcousticConfig::default());
    let mut s = AtcNtpSettings::paper(0.95, 3.0);
    let st = tracking_buoy::control::ControlConfig::steering();
    s.config.capture.strategy = st.capture.strategy;
    s.config.capture.surge = st.capture.surge;
    s.config.capture.recapture_min_horizontal_m = st.capture.recapture_min_horizontal_m;
    s.use_fix_bearing = true;
    let mut ctl = AtcNtpController::new(&s, &sc.vehicle).unwrap();
    let log = run(&sc, &mut ctl, |t| t.decision.phase == Phase::Synchronize).unwrap();
    let o = track_outcome(&log);
    assert!(o.time_to_sync_s.is_finite(), "never synchronized: {o:?}");
    // 12 m away: the traced path is within 5 % of the straight line.
    assert!(
        o.traced_path_m < 12.0 * 1.05 && o.traced_path_m > 11.5,
        "{o:?}"
    );
    // The published fix at the synchronization point is within 10 cm of the truth.
    let last = log.ticks.last().unwrap();
    if let (Some(f), Some(truth)) = (last.decision.published_fix, last.fix_truth) {
        let e = ((f.north_m - truth[0]).powi(2) + (f.east_m - truth[1]).powi(2)).sqrt();
        assert!(e < 0.1, "fix error {e} m");
    }
}
