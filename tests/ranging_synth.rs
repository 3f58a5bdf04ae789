//! The ranging core on captures from the synthesizer (`tracking_buoy::synth`),
//! scored against its exact truth. Short captures (a few seconds) keep this
//! fast; the full sweep is `cargo run --release --example ranging_accuracy`.

use tracking_buoy::ranging::{crb, PingRecord, RangingCore};
use tracking_buoy::synth::{
    frames_for, CaptureSynth, PingTruth, Scenario, ScenarioParams, SynthConfig,
};
use tracking_buoy::waveform::Waveform;

// Asserted levels: each is the level measured on the test's fixed seed plus
// a margin (about 30 % on an error; for the rectangular tone its physical
// floor, ±1.5 samples = 5.6 cm when the edge samples sit on carrier zero
// crossings, plus 5 mm of noise), so a regression fails. The measured value
// is in each comment; re-measure after a change to the core with
// `cargo test --test ranging_synth -- --nocapture` (each test prints it).

/// `overhead_surface_echo_does_not_move_the_arrival` (seed 7, ramped, 4 s):
/// largest |error|, m. Measured 0.0130 m over 57 fixes (the test used to
/// allow 0.10 m).
const OVERHEAD_RAMPED_MAX_M: f64 = 0.017;
/// `shallow_multipath_rect_direct_path_not_the_bottom_echo` (seed 3, rect,
/// 1.2 s): largest |error|, m. Measured 0.0466 m over 15 fixes (the test
/// used to allow 0.2 m); the rect floor 5.6 cm + 5 mm.
const SHALLOW_RECT_MAX_M: f64 = 0.061;
/// `dropped_pings_and_bursts_give_no_false_fix` (seed 8, rect, 10 s):
/// fraction of the emitted channel-pings detected. Measured 1.0.
const DROPOUTS_MIN_DETECTION: f64 = 1.0;
/// Same test: largest |error|, m. Measured 0.0558 m; the rect floor + 5 mm.
const DROPOUTS_MAX_M: f64 = 0.061;
/// `harbour_shrimp_clicks_are_not_taken_for_the_pulse` (seed 3, ramped,
/// 2 s): fraction of the emitted channel-pings detected. Measured 0.963
/// (26 of 27).
const HARBOUR_MIN_DETECTION: f64 = 0.96;
/// Same test: largest |error|, m. Measured 0.0133 m (the test used to
/// allow 0.05 m).
const HARBOUR_RAMPED_MAX_M: f64 = 0.017;

/// Renders `seconds` of `cfg` and runs the core on it in blocks of `block`
/// frames, as f32 or int16.
fn run(
    cfg: SynthConfig,
    seconds: f64,
    block: usize,
    int16: bool,
) -> (Vec<PingRecord>, Vec<PingTruth>) {
    let mut synth = CaptureSynth::new(cfg).unwrap();
    let mut core = RangingCore::new(cfg.ranging_config()).unwrap();
    let total = frames_for(seconds, cfg.sample_rate_hz) as usize;
    let mut x = [
        vec![0.0f32; block],
        vec![0.0f32; block],
        vec![0.0f32; block],
    ];
    let mut q = [vec![0i16; block], vec![0i16; block], vec![0i16; block]];
    let (mut recs, mut truth) = (vec![], vec![]);
    let mut done = 0;
    while done < total {
        let n = block.min(total - done);
        let [a, b, c] = &mut x;
        synth
            .render(&mut a[..n], &mut b[..n], &mut c[..n], &mut |t| {
                truth.push(*t)
            })
            .unwrap();
        if int16 {
            for ch in 0..3 {
                for i in 0..n {
                    q[ch][i] = (x[ch][i] * 32768.0).round().clamp(-32768.0, 32767.0) as i16;
                }
            }
            core.push_planar_i16(&q[0][..n], &q[1][..n], &q[2][..n], &mut |r| recs.push(*r))
                .unwrap();
        } else {
            core.push_planar_f32(&x[0][..n], &x[1][..n], &x[2][..n], &mut |r| recs.push(*r))
                .unwrap();
        }
        done += n;
    }
    (recs, truth)
}

/// (errors of the detected channels, missed emitted channels, invented channels)
fn score(recs: &[PingRecord], truth: &[PingTruth]) -> (Vec<f64>, usize, usize) {
    let (mut errs, mut missed, mut invented) = (vec![], 0, 0);
    for r in recs {
        let t = truth
            .iter()
            .find(|t| t.ping == r.ping)
            .expect("truth for every record");
        for ch in 0..3 {
            match (t.emitted, r.channels[ch]) {
                (true, Some(a)) => errs.push((a.range_m - t.channels[ch].range_m).abs()),
                (true, None) => missed += 1,
                (false, Some(_)) => invented += 1,
                (false, None) => {}
            }
        }
    }
    (errs, missed, invented)
}

fn rms(e: &[f64]) -> f64 {
    (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt()
}

fn preset(s: Scenario, seed: u64, wf: Waveform) -> SynthConfig {
    let mut cfg = s
        .config(&ScenarioParams {
            seed,
            ..ScenarioParams::default()
        })
        .unwrap();
    cfg.waveform = wf;
    cfg
}

#[test]
fn white_noise_near_the_bound_with_the_right_phase() {
    let wf = Waveform::default().with_ramps(100e-6);
    let mut cfg = preset(Scenario::White, 5, wf);
    cfg.beacon.velocity_ned_m_per_s = [0.3, 0.2, 0.0];
    let (recs, truth) = run(cfg, 6.0, 4000, false);
    assert_eq!(recs.len(), 29);
    let (errs, missed, invented) = score(&recs, &truth);
    assert_eq!((missed, invented), (0, 0));
    let bound = crb::range_std_m(&wf, 40_000.0, 20.0, 1500.0);
    assert!(
        rms(&errs) < 1.5 * bound,
        "RMSE {} vs CRB {bound}",
        rms(&errs)
    );
    assert!(errs.iter().all(|&e| e < 6.0 * bound));
    // Carrier phase per record.rs's convention, as the synthesizer's truth has it.
    for r in &recs {
        let t = truth.iter().find(|t| t.ping == r.ping).unwrap();
        for ch in 0..3 {
            let d = r.channels[ch].unwrap().phase_rad as f64 - t.channels[ch].phase_rad;
            let d = (d + std::f64::consts::PI).rem_euclid(2.0 * std::f64::consts::PI)
                - std::f64::consts::PI;
            assert!(d.abs() < 0.25, "ping {} ch {ch}: phase off by {d}", r.ping);
        }
    }
}

#[test]
fn static_280m_every_ping() {
    let (recs, truth) = run(
        preset(Scenario::Static280m, 6, Waveform::default()),
        3.0,
        1234,
        false,
    );
    let (errs, missed, invented) = score(&recs, &truth);
    assert_eq!((missed, invented), (0, 0));
    assert!(errs.iter().all(|&e| e < 0.06), "{errs:?}");
}

#[test]
fn overhead_surface_echo_does_not_move_the_arrival() {
    let (recs, truth) = run(
        preset(
            Scenario::Overhead,
            7,
            Waveform::default().with_ramps(100e-6),
        ),
        4.0,
        4000,
        false,
    );
    let (errs, missed, invented) = score(&recs, &truth);
    assert_eq!((missed, invented), (0, 0));
    let max = errs.iter().copied().fold(0.0, f64::max);
    println!(
        "overhead ramped seed 7: max {max:.4} m over {} fixes",
        errs.len()
    );
    assert!(errs.len() >= 57, "{} fixes", errs.len());
    assert!(max < OVERHEAD_RAMPED_MAX_M, "max {max} m: {errs:?}");
}

#[test]
fn dropped_pings_and_bursts_give_no_false_fix() {
    let (recs, truth) = run(
        preset(Scenario::Dropouts, 8, Waveform::default()),
        10.0,
        4000,
        false,
    );
    assert!(
        truth.iter().any(|t| !t.emitted && t.bursts > 0),
        "scenario has bursts in dropped windows"
    );
    let (errs, missed, invented) = score(&recs, &truth);
    assert_eq!(invented, 0);
    // A core that detects nothing invents nothing either: the emitted pings
    // must be found, too.
    let emitted = truth
        .iter()
        .filter(|t| t.emitted && recs.iter().any(|r| r.ping == t.ping))
        .count();
    assert!(emitted >= 30, "{emitted} emitted pings reported");
    assert_eq!(errs.len() + missed, 3 * emitted);
    let detection = errs.len() as f64 / (3 * emitted) as f64;
    let max = errs.iter().copied().fold(0.0, f64::max);
    println!("dropouts seed 8: detection {detection:.4}, max {max:.4} m");
    assert!(detection >= DROPOUTS_MIN_DETECTION, "detection {detection}");
    assert!(max < DROPOUTS_MAX_M, "max {max} m: {errs:?}");
}

#[test]
fn clipped_int16_within_a_centimetre_or_two() {
    let (recs, truth) = run(
        preset(Scenario::Clipped, 9, Waveform::default().with_ramps(100e-6)),
        3.0,
        4000,
        true,
    );
    let (errs, missed, invented) = score(&recs, &truth);
    assert_eq!((missed, invented), (0, 0));
    assert!(errs.iter().all(|&e| e < 0.02), "{errs:?}");
    assert!(recs.iter().all(|r| r
        .channels
        .iter()
        .flatten()
        .all(|a| a.quality == tracking_buoy::ranging::ArrivalQuality::Clipped)));
}

#[test]
fn clipped_int16_at_the_censored_data_bound() {
    // 2 × full scale: about 2/3 of the pulse samples saturate. The bound of
    // an unbiased estimator is then the censored-data CRB (what the
    // unsaturated samples and the saturation itself say): 0.64 cm at 20 dB,
    // 0.31 cm at 30 dB, against 0.48 / 0.15 cm unclipped. The fit, which keeps
    // the saturated samples in its linear model, reaches it: RMSE 0.94–1.01×
    // at 20 dB, 0.66–0.75× at 30 dB over seeds 3, 5, 7, 11, 13
    // (`examples/ranging_clipped_diag.rs`). On this seed a final refit
    // without the saturated samples measured 1.47× / 1.22× (max 2.1 cm at
    // 30 dB), a censored active-set refit 1.08× / 0.86×. The UUV drifts, so
    // the sub-sample offset varies from ping to ping.
    let wf = Waveform::default().with_ramps(100e-6);
    for (snr_db, ratio, max_m) in [(20.0, 1.1, 0.032), (30.0, 0.85, 0.01)] {
        let mut cfg = Scenario::Clipped
            .config(&ScenarioParams {
                seed: 11,
                snr_db: Some(snr_db),
                ..ScenarioParams::default()
            })
            .unwrap();
        cfg.waveform = wf;
        cfg.beacon.velocity_ned_m_per_s = [0.3, 0.18, 0.0];
        let (recs, truth) = run(cfg, 20.0, 4000, true);
        let (errs, missed, invented) = score(&recs, &truth);
        assert_eq!((missed, invented), (0, 0));
        assert!(errs.len() >= 290, "{} fixes", errs.len());
        let bound = crb::clipped_range_std_m(&wf, 40_000.0, snr_db, 2.0, 0.9999, 1500.0);
        let max = errs.iter().copied().fold(0.0, f64::max);
        assert!(
            rms(&errs) < ratio * bound && max < max_m,
            "{snr_db} dB: RMSE {} m, max {max} m, censored CRB {bound} m",
            rms(&errs)
        );
    }
}

#[test]
fn harbour_capture_is_independent_of_chunking() {
    let cfg = preset(Scenario::Harbour, 10, Waveform::default());
    let (a, _) = run(cfg, 1.5, 60_000, false);
    let (b, _) = run(cfg, 1.5, 777, false);
    assert_eq!(a, b);
    assert_eq!(a.len(), 7);
}

#[test]
fn harbour_shrimp_clicks_are_not_taken_for_the_pulse() {
    // Seed 3, ramped pulse: ping 8 channel A holds a one-sample shrimp click
    // ≈ 10 ms before the direct path, which a two-path fit of near-cancelling
    // paths used to explain (14 m short).
    let (recs, truth) = run(
        preset(Scenario::Harbour, 3, Waveform::default().with_ramps(100e-6)),
        2.0,
        4000,
        false,
    );
    let (errs, missed, invented) = score(&recs, &truth);
    assert_eq!(invented, 0);
    assert!(errs.len() >= 15, "{} fixes", errs.len());
    let detection = errs.len() as f64 / (errs.len() + missed) as f64;
    let max = errs.iter().copied().fold(0.0, f64::max);
    println!("harbour ramped seed 3: detection {detection:.4}, max {max:.4} m");
    assert!(detection >= HARBOUR_MIN_DETECTION, "detection {detection}");
    assert!(max < HARBOUR_RAMPED_MAX_M, "max {max} m: {errs:?}");
}

#[test]
fn shallow_multipath_rect_direct_path_not_the_bottom_echo() {
    // Seed 3, rectangular tone: in pings 3 and 5 the direct path, nearly
    // cancelled by its inverted surface echo, was passed over for the clean
    // bottom echo 4.5 m later.
    let (recs, truth) = run(
        preset(Scenario::ShallowMultipath, 3, Waveform::default()),
        1.2,
        4000,
        false,
    );
    let (errs, missed, invented) = score(&recs, &truth);
    assert_eq!((missed, invented), (0, 0));
    assert!(errs.len() >= 12, "{} fixes", errs.len());
    let max = errs.iter().copied().fold(0.0, f64::max);
    println!(
        "shallow rect seed 3: max {max:.4} m over {} fixes",
        errs.len()
    );
    assert!(max < SHALLOW_RECT_MAX_M, "max {max} m: {errs:?}");
}

/// A 2 ms pulse at −3 dB: one channel alone detects under half of the pings
/// (coarse power ~16 dB over noise against a 13 dB threshold, anywhere in
/// 200 ms); combining the three channels finds nearly all of them.
#[test]
fn weak_pings_are_found_by_combining_the_three_channels() {
    let wf = Waveform::tone(10_000.0, 2e-3).with_ramps(100e-6);
    let mut cfg = Scenario::White
        .config(&ScenarioParams {
            seed: 4,
            snr_db: Some(-3.0),
            ..ScenarioParams::default()
        })
        .unwrap();
    cfg.waveform = wf;
    cfg.beacon.velocity_ned_m_per_s = [0.3, 0.2, 0.0];
    let detected = |combine: bool| {
        let mut synth = CaptureSynth::new(cfg).unwrap();
        let mut rcfg = cfg.ranging_config();
        rcfg.detection.combine_channels = combine;
        let mut core = RangingCore::new(rcfg).unwrap();
        let n = frames_for(10.0, cfg.sample_rate_hz) as usize;
        let mut x = [vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]];
        let mut truth = vec![];
        let [a, b, c] = &mut x;
        synth.render(a, b, c, &mut |t| truth.push(*t)).unwrap();
        let mut recs = vec![];
        core.push_planar_f32(&x[0], &x[1], &x[2], &mut |r| recs.push(*r))
            .unwrap();
        let (errs, missed, invented) = score(&recs, &truth);
        assert_eq!(invented, 0);
        // Near the physical limit, not wildly off: the exact ML RMSE at
        // −3 dB is 17 cm (`ranging_accuracy`'s low-SNR table).
        assert!(rms(&errs) < 0.4, "RMSE {} m", rms(&errs));
        errs.len() as f64 / (errs.len() + missed) as f64
    };
    let (alone, combined) = (detected(false), detected(true));
    assert!(alone < 0.6, "one channel alone: {alone}");
    assert!(combined > 0.95, "combined: {combined}");
}

/// Harbour noise (ship noise and snapping shrimp) with the beacon silent:
/// every window misses on all channels, so the combined scan runs in each
/// and the clicks make it cross; no fix may come of it. (The accuracy
/// report's "noise only, harbour" rows run 1000 windows of louder clicks.)
#[test]
fn harbour_noise_alone_gives_no_fix() {
    let mut cfg = preset(Scenario::Harbour, 8, Waveform::default());
    cfg.dropouts.drop_probability = 1.0;
    let (recs, truth) = run(cfg, 20.0, 8192, false);
    assert_eq!(recs.len(), 99);
    assert!(truth.iter().all(|t| !t.emitted));
    let (_, _, invented) = score(&recs, &truth);
    assert_eq!(invented, 0);
}

#[test]
fn shallow_multipath_ramped_at_the_two_path_bound() {
    // The inverted surface echo 5.3 samples behind the direct path makes
    // them look like one stronger path 2–4 samples late, within the shape
    // tolerance (it had a 10–15 cm late bias): the two-path model must win.
    // Its bound: the direct start with an unknown overlapping echo.
    let wf = Waveform::default().with_ramps(100e-6);
    for seed in [5, 11] {
        let (recs, truth) = run(
            preset(Scenario::ShallowMultipath, seed, wf),
            8.0,
            4000,
            false,
        );
        let (errs, missed, invented) = score(&recs, &truth);
        assert_eq!((missed, invented), (0, 0), "seed {seed}");
        let delay_samples = truth[0].channels[0].surface_delay_s.unwrap() * 40_000.0;
        let bound = crb::two_path_range_std_m(&wf, 40_000.0, 20.0, delay_samples, -0.99, 1500.0);
        assert!(
            rms(&errs) < 1.3 * bound,
            "seed {seed}: RMSE {} vs two-path CRB {bound}",
            rms(&errs)
        );
        assert!(errs.iter().all(|&e| e < 0.03), "seed {seed}: {errs:?}");
    }
}

#[test]
fn overhead_rect_within_the_sample_grid() {
    // Overhead, the echo cancels the direct path over all but its first and
    // last 0.4 ms: those samples were masked as impulses (the 75th
    // percentile of |y| is small) and the two-path fit locked 2–5 samples
    // late (8–19 cm). The rectangular tone's floor is ±1.5 samples (5.6 cm).
    for seed in [5, 11] {
        let (recs, truth) = run(
            preset(Scenario::Overhead, seed, Waveform::default()),
            20.0,
            4000,
            false,
        );
        let (errs, missed, invented) = score(&recs, &truth);
        assert_eq!((missed, invented), (0, 0), "seed {seed}");
        let worst = errs.iter().copied().fold(0.0, f64::max);
        assert!(worst < 0.07, "seed {seed}: max {worst}");
    }
}
