//! Runs the ranging core on a synthesized capture and scores it against the
//! truth: shared by `tests/ranging_shape.rs` and `examples/shape_report.rs`
//! (`#[path]`-included), so the test and the report measure the same thing.
#![allow(dead_code)]

use tracking_buoy::ranging::{PingRecord, RangingConfig, RangingCore};
use tracking_buoy::synth::{frames_for, CaptureSynth, PingTruth, SynthConfig};

/// Renders `seconds` of `cfg` and runs a core built from `ranging` on it in
/// blocks of `block` frames (f32).
pub fn run(
    cfg: SynthConfig,
    ranging: RangingConfig,
    seconds: f64,
    block: usize,
) -> (Vec<PingRecord>, Vec<PingTruth>) {
    let mut synth = CaptureSynth::new(cfg).unwrap();
    let mut core = RangingCore::new(ranging).unwrap();
    let total = frames_for(seconds, cfg.sample_rate_hz) as usize;
    let mut x = [
        vec![0.0f32; block],
        vec![0.0f32; block],
        vec![0.0f32; block],
    ];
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
        core.push_planar_f32(&x[0][..n], &x[1][..n], &x[2][..n], &mut |r| recs.push(*r))
            .unwrap();
        done += n;
    }
    (recs, truth)
}

/// Signed range errors (measured − true, m) of the detected channels, and
/// the number of emitted channel-pings, of the records `recs`.
pub fn errors(recs: &[PingRecord], truth: &[PingTruth]) -> (Vec<f64>, usize) {
    let (mut errs, mut emitted) = (vec![], 0);
    for r in recs {
        let Some(t) = truth.iter().find(|t| t.ping == r.ping) else {
            continue;
        };
        if !t.emitted {
            continue;
        }
        for ch in 0..3 {
            emitted += 1;
            if let Some(a) = r.channels[ch] {
                errs.push(a.range_m - t.channels[ch].range_m);
            }
        }
    }
    (errs, emitted)
}

/// Root mean square, m.
pub fn rms(e: &[f64]) -> f64 {
    (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt()
}

/// Mean, m.
pub fn mean(e: &[f64]) -> f64 {
    e.iter().sum::<f64>() / e.len().max(1) as f64
}
