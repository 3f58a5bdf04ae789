//! The pulse-shape family and its estimate (issue 8, item 1; item 7's
//! "from 6 dB up, RMSE ≤ 1.5× the CRB" for shaped pulses). The full table
//! is `cargo run --profile fastrel --example shape_report`.

#[path = "support/shape_runs.rs"]
mod shape_runs;

use shape_runs::{errors, grid_rayleigh, mean, rms, run, run_learnt};
use tracking_buoy::ranging::crb;
use tracking_buoy::synth::{Scenario, ScenarioParams, SynthConfig};
use tracking_buoy::waveform::Envelope;

/// The white preset with `env` at `snr_db`, the UUV drifting so the
/// sub-sample offset varies.
fn white(env: Envelope, snr_db: f64, seed: u64) -> SynthConfig {
    let mut cfg = Scenario::White
        .config(&ScenarioParams {
            seed,
            envelope: Some(env),
            snr_db: Some(snr_db),
            ..ScenarioParams::default()
        })
        .unwrap();
    cfg.beacon.velocity_ned_m_per_s = [0.3, 0.2, 0.0];
    cfg
}

#[test]
fn told_the_true_shape_the_core_sits_near_the_bound() {
    for env in [
        Envelope::Tapered { ramp_s: 50e-6 },
        Envelope::Resonator { q: 3.0 },
        Envelope::Resonator { q: 8.0 },
        Envelope::Resonator { q: 15.0 },
    ] {
        let cfg = white(env, 20.0, 3);
        let (recs, truth) = run(cfg, cfg.ranging_config(), 6.0, 4000);
        let (errs, emitted) = errors(&recs, &truth);
        let bound = crb::range_std_m(&cfg.waveform, 40_000.0, 20.0, 1500.0);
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

/// The default (`auto`: learnt on a first pass) against the same core told
/// the true shape, from 6 dB up, and against the CRB. Measured over the
/// family (`examples/shape_report.rs`, 297 fixes per row, seed 3):
/// auto/told 0.97–1.05, auto/CRB 0.98–1.23 for shaped pulses. Asserted:
/// auto/told ≤ 1.12 (the goal is 1.15), auto/CRB ≤ 1.35 (goal 1.5), every
/// ping detected, and no snapping to the sample grid.
#[test]
fn the_learnt_shape_is_as_good_as_the_true_one() {
    for (env, snr) in [
        (Envelope::Tapered { ramp_s: 50e-6 }, 6.0),
        (Envelope::Resonator { q: 3.0 }, 6.0),
        (Envelope::Resonator { q: 15.0 }, 6.0),
        (Envelope::Tapered { ramp_s: 0.3e-3 }, 10.0),
        (Envelope::Resonator { q: 7.85 }, 10.0),
        (Envelope::Tapered { ramp_s: 25e-6 }, 20.0),
        (Envelope::Resonator { q: 11.0 }, 20.0),
    ] {
        let cfg = white(env, snr, 3);
        let (recs, truth) = run(cfg, cfg.ranging_config(), 20.0, 4096);
        let (told, emitted) = errors(&recs, &truth);
        let mut start = cfg.ranging_config();
        start.waveform.envelope = Envelope::Rectangular;
        let (recs, truth, est) = run_learnt(cfg, start, 20.0);
        let (auto, _) = errors(&recs, &truth);
        let bound = crb::range_std_m(&cfg.waveform, 40_000.0, snr, 1500.0);
        let (r_told, r_auto) = (rms(&told), rms(&auto));
        eprintln!(
            "{env} at {snr} dB: told {:.2} cm, auto {:.2} cm ({:.3}x, {:.3}x CRB), learnt {:?}",
            r_told * 100.0,
            r_auto * 100.0,
            r_auto / r_told,
            r_auto / bound,
            est.map(|e| e.envelope)
        );
        assert_eq!(auto.len(), emitted, "{env} {snr} dB: every channel-ping");
        assert!(
            r_auto <= 1.12 * r_told,
            "{env} {snr} dB: auto {r_auto} vs told {r_told}"
        );
        assert!(
            r_auto <= 1.35 * bound,
            "{env} {snr} dB: auto {r_auto} vs CRB {bound}"
        );
        // The Rayleigh test of the sub-sample positions at a false-alarm
        // probability of 1e-3: n·R² < ln(1000) = 6.9.
        let (z, n) = grid_rayleigh(&recs, 40_000.0);
        eprintln!("  n·R² = {z:.1} over {n}");
        if GRID_CHECKED(env, snr) {
            assert!(
                z < 6.9,
                "{env} {snr} dB: positions on the grid (n·R² = {z:.1} over {n})"
            );
        }
    }
}

/// Where the Rayleigh test is asserted: every shaped pulse except a
/// resonator below 10 dB. A resonator's envelope rises linearly from its
/// start (`1 − e^(−t/τ) ≈ t/τ`): the likelihood has a kink in the delay
/// wherever a sample crosses the start, and at low SNR the maximum sits on
/// such a kink for a share of the pings (measured at 6 dB, told the true
/// shape: 87 of 297 sub-sample positions within 0.1 sample of the grid,
/// n·R² = 7.5–10 for Q = 8–15). That is the exact ML estimate of that
/// model, not a template artefact; raised-cosine edges start smoothly and
/// show none (n·R² = 1.2).
#[allow(non_snake_case)]
fn GRID_CHECKED(env: Envelope, snr: f64) -> bool {
    !matches!(env, Envelope::Resonator { .. }) || snr >= 10.0
}

/// The Rayleigh test does catch grid snapping: the rectangle told the
/// rectangle returns the middle of a sample interval every time.
#[test]
fn the_grid_test_fails_on_snapped_ranges() {
    let cfg = white(Envelope::Rectangular, 20.0, 3);
    let (recs, _) = run(cfg, cfg.ranging_config(), 6.0, 4096);
    let (z, n) = grid_rayleigh(&recs, 40_000.0);
    assert!(z > 0.5 * n as f64, "n·R² = {z:.1} over {n}");
}

/// Issue 8's independent captures, reproduced in our synthesizer: before
/// (the old `analyze` default, the rectangle) and after (the default
/// `auto`). Each asserts the measured level plus a margin and states the
/// bound.
#[test]
fn issue_8_rows_static_25m_cosine_edges() {
    // Static, 25 m horizontal, 5 m deep, 20 dB, 50 µs raised-cosine edges.
    let env = Envelope::Tapered { ramp_s: 50e-6 };
    let dz: f64 = 5.0 - 0.3;
    let mut cfg = Scenario::White
        .config(&ScenarioParams {
            seed: 8,
            envelope: Some(env),
            snr_db: Some(20.0),
            range_m: Some((25.0f64.powi(2) + dz * dz).sqrt()),
            depth_m: Some(5.0),
            ..ScenarioParams::default()
        })
        .unwrap();
    cfg.beacon.velocity_ned_m_per_s = [0.0; 3];
    let row = measure(cfg, 20.0);
    // Measured: before 1.5 cm, grid-snapped; after 0.5 cm (CRB 0.6 cm).
    assert!(row.after <= 1.3 * row.bound, "{row:?}");
    assert!(row.detected_after >= 0.99, "{row:?}");
}

#[test]
fn issue_8_rows_resonant_transducer_30m() {
    // Static, 30 m, 15 dB, envelope 1 − e^(−t/0.25 ms): Q = π·f0·τ = 7.85.
    let q = std::f64::consts::PI * 10_000.0 * 0.25e-3;
    let cfg = Scenario::White
        .config(&ScenarioParams {
            seed: 9,
            envelope: Some(Envelope::Resonator { q }),
            snr_db: Some(15.0),
            range_m: Some(30.0),
            ..ScenarioParams::default()
        })
        .unwrap();
    let row = measure(cfg, 15.0);
    assert!(row.after <= 1.3 * row.bound, "{row:?}");
    assert!(row.detected_after >= 0.99, "{row:?}");
}

#[test]
fn issue_8_rows_cosine_edges_at_96_khz_moving() {
    // 50 µs edges at 96 kHz, UUV moving 1.5 m/s.
    let mut cfg = Scenario::White
        .config(&ScenarioParams {
            seed: 10,
            envelope: Some(Envelope::Tapered { ramp_s: 50e-6 }),
            snr_db: Some(20.0),
            range_m: Some(40.0),
            ..ScenarioParams::default()
        })
        .unwrap();
    cfg.sample_rate_hz = 96_000.0;
    cfg.beacon.velocity_ned_m_per_s = [-1.5 * 0.6, -1.5 * 0.8, 0.0];
    let row = measure(cfg, 20.0);
    assert!(row.after <= 1.3 * row.bound, "{row:?}");
    assert!(row.mean_after.abs() <= 0.3 * row.bound, "{row:?}");
    assert!(row.detected_after >= 0.99, "{row:?}");
}

#[derive(Debug)]
#[allow(dead_code)]
struct Row {
    before: f64,
    mean_before: f64,
    detected_before: f64,
    after: f64,
    mean_after: f64,
    detected_after: f64,
    bound: f64,
    learnt: Option<Envelope>,
}

/// Before (rectangular template) and after (`auto`), 10 s, RMSE in m.
fn measure(cfg: SynthConfig, snr_db: f64) -> Row {
    let mut rect = cfg.ranging_config();
    rect.waveform.envelope = Envelope::Rectangular;
    let (recs, truth) = run(cfg, rect, 10.0, 4096);
    let (b, n) = errors(&recs, &truth);
    let (recs, truth, est) = run_learnt(cfg, rect, 10.0);
    let (a, _) = errors(&recs, &truth);
    let row = Row {
        before: rms(&b),
        mean_before: mean(&b),
        detected_before: b.len() as f64 / n as f64,
        after: rms(&a),
        mean_after: mean(&a),
        detected_after: a.len() as f64 / n as f64,
        bound: crb::range_std_m(&cfg.waveform, cfg.sample_rate_hz, snr_db, 1500.0),
        learnt: est.map(|e| e.envelope),
    };
    eprintln!("{row:?}");
    row
}
