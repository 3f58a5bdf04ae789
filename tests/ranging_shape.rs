//! The pulse-shape family (issue 8, item 1): the core on captures of every
//! envelope, told the true shape.

#[path = "support/shape_runs.rs"]
mod shape_runs;

use shape_runs::{errors, rms, run};
use tracking_buoy::ranging::crb;
use tracking_buoy::synth::{Scenario, ScenarioParams};
use tracking_buoy::waveform::Envelope;

#[test]
fn told_the_true_shape_the_core_sits_near_the_bound() {
    for env in [
        Envelope::Tapered { ramp_s: 50e-6 },
        Envelope::Resonator { q: 3.0 },
        Envelope::Resonator { q: 8.0 },
        Envelope::Resonator { q: 15.0 },
    ] {
        let mut cfg = Scenario::White
            .config(&ScenarioParams {
                seed: 3,
                envelope: Some(env),
                snr_db: Some(20.0),
                ..ScenarioParams::default()
            })
            .unwrap();
        cfg.beacon.velocity_ned_m_per_s = [0.3, 0.2, 0.0];
        let (recs, truth) = run(cfg, cfg.ranging_config(), 6.0, 4000);
        let (errs, emitted) = errors(&recs, &truth);
        let bound = crb::range_std_m(&cfg.waveform, 40_000.0, 20.0, 1500.0);
        eprintln!(
            "{env}: {} of {emitted}, RMSE {:.3} cm, CRB {:.3} cm",
            errs.len(),
            rms(&errs) * 100.0,
            bound * 100.0
        );
        assert_eq!(errs.len(), emitted, "{env}: every channel-ping detected");
        // Measured 0.94–1.03× over 87 fixes (seed 3); the RMSE of 87 draws
        // scatters by 1/√(2·87) = 7.6 %, so 1.2× is 2.6 σ of margin.
        assert!(
            rms(&errs) < 1.2 * bound,
            "{env}: RMSE {} vs CRB {bound}",
            rms(&errs)
        );
    }
}
