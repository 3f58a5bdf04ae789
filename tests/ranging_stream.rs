//! Streaming behaviour of the ranging core: accuracy on simple synthetic
//! pings, chunking independence, planar/interleaved/i16 agreement, the
//! naive oracle, reset and errors.

use tracking_buoy::ranging::{naive, PingRecord, RangingConfig, RangingCore, RangingError};
use tracking_buoy::rng::Rng;
use tracking_buoy::waveform::Waveform;

/// A tiny stand-in synthesizer: sums `amp·value_at(t − τ, φ)` at exact
/// fractional delays on three channels, plus white Gaussian noise.
fn capture(
    cfg: &RangingConfig,
    seconds: f64,
    ranges_m: &[[f64; 3]],
    amp: f64,
    noise: f64,
    seed: u64,
) -> [Vec<f32>; 3] {
    let fs = cfg.sample_rate_hz;
    let n = (seconds * fs) as usize;
    let c = cfg.sound_speed.m_per_s();
    let wf = cfg.waveform;
    let mut rng = Rng::new(seed);
    let mut out = [vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]];
    for (k, r) in ranges_m.iter().enumerate() {
        let phi = rng.uniform_in(-std::f64::consts::PI, std::f64::consts::PI);
        for ch in 0..3 {
            let tau = cfg.emission_s(k as u64) + r[ch] / c;
            let first = (tau * fs).floor().max(0.0) as usize;
            let last = (((tau + wf.duration_s) * fs).ceil() as usize + 1).min(n);
            // The emitted phase φ is common to all channels.
            for (i, x) in out[ch].iter_mut().enumerate().take(last).skip(first) {
                *x += (amp * wf.value_at(i as f64 / fs - tau, phi)) as f32;
            }
        }
    }
    for ch in &mut out {
        for x in ch.iter_mut() {
            *x += (noise * rng.gaussian()) as f32;
        }
    }
    out
}

fn run_planar(cfg: RangingConfig, x: &[Vec<f32>; 3], chunks: &[usize]) -> Vec<PingRecord> {
    let mut core = RangingCore::new(cfg).unwrap();
    let mut recs = vec![];
    let mut i = 0;
    let mut c = 0;
    while i < x[0].len() {
        let len = chunks[c % chunks.len()].min(x[0].len() - i);
        core.push_planar_f32(
            &x[0][i..i + len],
            &x[1][i..i + len],
            &x[2][i..i + len],
            &mut |r| recs.push(*r),
        )
        .unwrap();
        i += len;
        c += 1;
    }
    assert_eq!(core.frames_seen(), x[0].len() as u64);
    recs
}

/// `cfg` without the later-path gate (`max_range_rate_m_per_s` 0).
fn unbounded_range_rate(mut cfg: RangingConfig) -> RangingConfig {
    cfg.detection.max_range_rate_m_per_s = 0.0;
    cfg
}

/// Ranges 37.3 m apart from ping to ping (186 m/s: no vehicle), so that
/// every ping tests a new range; the tests that use them turn the
/// later-path gate off (`unbounded_range_rate`), which would rightly take
/// the growing ones for later paths.
fn truth(k: usize) -> [f64; 3] {
    let base = 20.0 + 37.3 * k as f64;
    [base, base + 0.21, base - 0.137]
}

#[test]
fn ranges_are_accurate_and_missing_pings_are_none() {
    let cfg = unbounded_range_rate(RangingConfig {
        waveform: Waveform::default().with_ramps(100e-6),
        ..RangingConfig::default()
    });
    let ranges: Vec<[f64; 3]> = (0..6).map(truth).collect();
    // SNR 20 dB: A²/2 / σ² = 100.
    let amp = 0.1;
    let noise = amp / (2.0f64 * 100.0).sqrt();
    let x = capture(&cfg, 1.25, &ranges, amp, noise, 1);
    let recs = run_planar(cfg, &x, &[1 << 20]);
    assert_eq!(recs.len(), 6);
    for (k, r) in recs.iter().enumerate() {
        assert_eq!(r.ping, k as u64);
        let got = r.full_triple_m().expect("all detected");
        for ch in 0..3 {
            assert!(
                (got[ch] - ranges[k][ch]).abs() < 0.02,
                "ping {k} ch {ch}: {} vs {}",
                got[ch],
                ranges[k][ch]
            );
        }
    }
    // Pure noise: nothing invented.
    let quiet = capture(&cfg, 1.0, &[], amp, noise, 2);
    let recs = run_planar(cfg, &quiet, &[4096]);
    assert!(recs.len() >= 4);
    assert!(recs.iter().all(|r| r.detected_count() == 0), "{recs:?}");
}

#[test]
fn chunking_and_formats_do_not_change_the_output() {
    let cfg = unbounded_range_rate(RangingConfig::default());
    let ranges: Vec<[f64; 3]> = (0..3).map(truth).collect();
    let x = capture(&cfg, 0.65, &ranges, 0.3, 0.01, 3);
    let whole = run_planar(cfg, &x, &[usize::MAX]);
    assert_eq!(whole.len(), 3);
    assert!(whole.iter().all(|r| r.detected_count() == 3));
    assert_eq!(run_planar(cfg, &x, &[1]), whole);
    assert_eq!(run_planar(cfg, &x, &[7, 1, 4093, 13, 2, 999]), whole);
    // Interleaved, split mid-frame.
    let inter: Vec<f32> = (0..x[0].len())
        .flat_map(|i| [x[0][i], x[1][i], x[2][i]])
        .collect();
    let mut core = RangingCore::new(cfg).unwrap();
    let mut recs = vec![];
    for chunk in inter.chunks(1001) {
        core.push_interleaved_f32(chunk, &mut |r| recs.push(*r));
    }
    assert_eq!(recs, whole);
    // Oracle.
    let slow = naive::process(&cfg, [&x[0], &x[1], &x[2]]).unwrap();
    assert_eq!(slow.len(), whole.len());
    for (a, b) in slow.iter().zip(&whole) {
        for ch in 0..3 {
            let (a, b) = (a.channels[ch].unwrap(), b.channels[ch].unwrap());
            assert!((a.range_m - b.range_m).abs() < 1e-6, "{a:?} {b:?}");
        }
    }
    // Reset gives the same again.
    core.reset();
    let mut again = vec![];
    core.push_interleaved_f32(&inter, &mut |r| again.push(*r));
    assert_eq!(again, whole);
}

#[test]
fn i16_matches_f32_of_the_same_values() {
    let cfg = RangingConfig::default();
    let ranges: Vec<[f64; 3]> = (0..2).map(truth).collect();
    let x = capture(&cfg, 0.45, &ranges, 0.3, 0.01, 4);
    let q: Vec<Vec<i16>> = x
        .iter()
        .map(|c| {
            c.iter()
                .map(|&v| (v * 32768.0).round().clamp(-32768.0, 32767.0) as i16)
                .collect()
        })
        .collect();
    let back: [Vec<f32>; 3] =
        [0, 1, 2].map(|ch| q[ch].iter().map(|&v| v as f32 / 32768.0).collect());
    let want = run_planar(cfg, &back, &[usize::MAX]);
    let mut core = RangingCore::new(cfg).unwrap();
    let mut got = vec![];
    core.push_planar_i16(&q[0], &q[1], &q[2], &mut |r| got.push(*r))
        .unwrap();
    assert_eq!(got, want);
    let inter: Vec<i16> = (0..q[0].len())
        .flat_map(|i| [q[0][i], q[1][i], q[2][i]])
        .collect();
    let mut core = RangingCore::new(cfg).unwrap();
    let mut got2 = vec![];
    for c in inter.chunks(5) {
        core.push_interleaved_i16(c, &mut |r| got2.push(*r));
    }
    assert_eq!(got2, want);
}

#[test]
fn bad_input_is_a_typed_error() {
    let mut core = RangingCore::new(RangingConfig::default()).unwrap();
    let e = core
        .push_planar_f32(&[0.0; 3], &[0.0; 2], &[0.0; 3], &mut |_| {})
        .unwrap_err();
    assert_eq!(e, RangingError::ChannelLengthMismatch { a: 3, b: 2, c: 3 });
    let bad = RangingConfig {
        sample_rate_hz: 20_000.0,
        ..RangingConfig::default()
    };
    assert!(matches!(
        RangingCore::new(bad),
        Err(RangingError::Waveform(_))
    ));
    let bad = RangingConfig {
        window_len_s: 0.3,
        ..RangingConfig::default()
    };
    assert!(matches!(
        RangingCore::new(bad),
        Err(RangingError::BadWindow { .. })
    ));
    assert!(!format!("{}", RangingError::BadInterval { interval_s: -1.0 }).is_empty());
}
