//! Issue 11's goals for the firmware follower in the sync trial, default
//! settings (acoustic mode, Desistek SAGA, harbour with 0.2 m/s current and
//! Hs 0.1 m, 300 s, seeds 1–5), under the common synchronization gate.
//!
//! With the simulator-fidelity changes of issue 11 (wave-induced roll and
//! pitch, the MTi-300-class AHRS, the derived Desistek drag: top speed
//! 1.04 m/s), the fix solved with the AHRS reading weighted by its accuracy
//! (`crate::fix::TiltWeighting`) and the follower's two-regime UUV filter,
//! capture allocation and turn-aware current learning, the measured levels
//! are (`simulate sync-trial --controllers follower`; deterministic): mean
//! distance 0.1975 m, MSPPE 4.57 cm, within 0.5 m 91.9 %, MRPE 3.01 %, fix
//! RMS at the sync points 3.01 cm. All three goals are met (≤ 0.2 m,
//! < 6.67 cm, ≥ 85 %); the MPC on the same terms is at 0.231 m. Asserted:
//! the measured levels plus a margin (the mean distance at the goal, 1.3 %
//! above the level; the others about 5 %, 2 points on the fraction), so a
//! regression shows; the update time goal (≤ 50 µs) is a speed target and
//! lives in the `simulate` summary and `docs/control.md`, not here.
#![cfg(feature = "sim")]

use tracking_buoy::sim::acoustic::AcousticConfig;
use tracking_buoy::sim::closed_loop::{MeasurementMode, TiltCompensation};
use tracking_buoy::sim::experiments::{self, ControllerSpec, ExperimentOptions};
use tracking_buoy::sim::follower::follower_config;
use tracking_buoy::sim::metrics::mean_sd;
use tracking_buoy::sim::vehicle::VehicleParams;

#[test]
fn follower_meets_the_sync_trial_goals() {
    let vehicle = VehicleParams::desistek_saga();
    let opts = ExperimentOptions {
        seeds: 5,
        base_seed: 1,
        quick: false,
        vehicle: vehicle.clone(),
        measurement: MeasurementMode::Acoustic(AcousticConfig::default()),
        harbour_current_m_per_s: 0.2,
        harbour_hs_m: 0.1,
        sound_speed_m_per_s: 1500.0,
        tilt_compensation: TiltCompensation::Weighted,
        ahrs_sigma_rad: ExperimentOptions::default_ahrs_sigma_rad(),
    };
    let specs = vec![(
        f64::NAN,
        ControllerSpec::Follower(follower_config(&vehicle)),
    )];
    let r = experiments::sync_trial(&opts, &specs).unwrap();
    assert_eq!(r.rows.len(), 5);
    assert!(r.rows.iter().all(|row| !row.controller.contains("mpc")));
    let m = |f: fn(&tracking_buoy::sim::metrics::SyncOutcome) -> f64| {
        mean_sd(&r.rows.iter().map(|row| f(&row.outcome)).collect::<Vec<_>>()).0
    };
    let mean_distance = m(|o| o.mean_distance_m);
    let msppe = m(|o| o.msppe_m);
    let within = m(|o| o.within_fraction);
    let mrpe = m(|o| o.mrpe_pct);
    let fix_rms = m(|o| o.fix_rms_m);
    let report = format!(
        "mean distance {mean_distance:.4} m, MSPPE {msppe:.4} m, within {within:.4}, MRPE {mrpe:.2} %, fix RMS {fix_rms:.4} m"
    );
    // Measured 0.1975 m; the goal is ≤ 0.2 m.
    assert!(mean_distance <= 0.2, "{report}");
    // Measured 4.57 cm; the goal is < 6.67 cm.
    assert!(msppe < 0.048, "{report}");
    // Measured 91.9 %; the goal is 85 %.
    assert!(within >= 0.90, "{report}");
    // Measured 3.01 %.
    assert!(mrpe.is_finite() && mrpe < 3.2, "{report}");
    // The fixes at the sync points (3.01 cm measured).
    assert!(fix_rms < 0.032, "{report}");
}
