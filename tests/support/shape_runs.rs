//! Runs the ranging core on a synthesized capture and scores it against the
//! truth: shared by `tests/ranging_shape.rs` and `examples/shape_report.rs`
//! (`#[path]`-included), so the test and the report measure the same thing.
#![allow(dead_code)]

use tracking_buoy::ranging::{PingRecord, RangingConfig, RangingCore, ShapeEstimate};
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

/// [`run`], also returning what the core's shape estimate found.
pub fn run_auto(
    cfg: SynthConfig,
    ranging: RangingConfig,
    seconds: f64,
    block: usize,
) -> (Vec<PingRecord>, Vec<PingTruth>, Option<ShapeEstimate>) {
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
    (recs, truth, core.shape_so_far())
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

/// What `analyze --envelope auto` does: a first pass with
/// `PulseShape::Auto` learns the envelope, then every ping is decided with
/// it (the rectangle when nothing was learnt).
pub fn run_learnt(
    cfg: SynthConfig,
    ranging: RangingConfig,
    seconds: f64,
) -> (Vec<PingRecord>, Vec<PingTruth>, Option<ShapeEstimate>) {
    let auto = RangingConfig {
        pulse_shape: tracking_buoy::ranging::PulseShape::Auto,
        ..ranging
    };
    let (_, _, est) = run_auto(cfg, auto, seconds, 4096);
    let mut learnt = ranging;
    learnt.waveform.envelope = est
        .map_or(tracking_buoy::ranging::shape::AUTO_INITIAL_ENVELOPE, |e| {
            e.envelope
        });
    let (recs, truth) = run(cfg, learnt, seconds, 4096);
    (recs, truth, est)
}

/// Rayleigh statistic `n·R²` of the sub-sample positions `arrival·fs mod 1`
/// of the detected arrivals: under positions spread uniformly it is
/// exponential with mean 1 (`P(n·R² > x) = e^(−x)`); ranges snapped to the
/// sample grid give `R ≈ 1`.
pub fn grid_rayleigh(recs: &[PingRecord], fs: f64) -> (f64, usize) {
    let (mut c, mut s, mut n) = (0.0, 0.0, 0usize);
    for r in recs {
        for a in r.channels.iter().flatten() {
            let th = 2.0 * std::f64::consts::PI * (a.arrival_s * fs).rem_euclid(1.0);
            c += th.cos();
            s += th.sin();
            n += 1;
        }
    }
    ((c * c + s * s) / n.max(1) as f64, n)
}
