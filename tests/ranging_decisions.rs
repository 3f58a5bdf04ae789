//! The decision chain, table-driven: each row is one event (clicks,
//! bursts, near-cancelling echoes, weak pulses) put on all three channels
//! of a white-noise capture, and what the core must report for it: no fix,
//! or a fix within a stated error of the direct path's start.

use tracking_buoy::ranging::{RangingConfig, RangingCore};
use tracking_buoy::rng::Rng;
use tracking_buoy::waveform::Waveform;

const FS: f64 = 40_000.0;
/// White noise per sample, full scale.
const SIGMA: f64 = 0.01;
/// Direct path start in the second window, samples after its emission (the
/// window is the whole 200 ms interval): 30 m.
const START: f64 = 800.3;

#[derive(Clone, Copy, Debug)]
enum Event {
    /// Nothing but noise.
    Noise,
    /// The pulse at `snr_db`.
    Pulse { snr_db: f64 },
    /// The pulse and an echo of gain `gain` `delay` samples later.
    Echo { snr_db: f64, gain: f64, delay: f64 },
    /// A 10 kHz burst of `len_s` (not the pulse's 1 ms) at 20 dB.
    Burst { len_s: f64 },
    /// A snapping-shrimp click: peak `peak_fs`, 20 µs decay, 6 kHz ring.
    Click { peak_fs: f64 },
    /// A click 10 ms before a 20 dB pulse.
    ClickThenPulse,
}

/// `None`: no channel may report a fix. `Some(m)`: every channel reports
/// one within `m` metres of the truth.
type Expect = Option<f64>;

fn amplitude(snr_db: f64) -> f64 {
    SIGMA * (2.0 * 10f64.powf(snr_db / 10.0)).sqrt()
}

fn render(event: Event, wf: &Waveform, seed: u64) -> Vec<Vec<f32>> {
    let n = (0.45 * FS) as usize;
    let mut rng = Rng::new(seed);
    let mut ch: Vec<Vec<f64>> = (0..3)
        .map(|_| (0..n).map(|_| SIGMA * rng.gaussian()).collect())
        .collect();
    let t0 = 0.2 * FS + START;
    let pulse = |y: &mut [f64], start: f64, a: f64, wf: &Waveform| {
        for (i, v) in y.iter_mut().enumerate() {
            *v += a * wf.value_at((i as f64 - start) / FS, 0.7);
        }
    };
    for (k, y) in ch.iter_mut().enumerate() {
        // The three hydrophones hear it a fraction of a sample apart.
        let t = t0 + 0.37 * k as f64;
        match event {
            Event::Noise => {}
            Event::Pulse { snr_db } => pulse(y, t, amplitude(snr_db), wf),
            Event::Echo {
                snr_db,
                gain,
                delay,
            } => {
                pulse(y, t, amplitude(snr_db), wf);
                pulse(y, t + delay, gain * amplitude(snr_db), wf);
            }
            Event::Burst { len_s } => {
                let b = Waveform::tone(10_000.0, len_s);
                pulse(y, t, amplitude(20.0), &b);
            }
            Event::Click { peak_fs } => click(y, t, peak_fs),
            Event::ClickThenPulse => {
                click(y, t - 0.01 * FS, 0.5);
                pulse(y, t, amplitude(20.0), wf);
            }
        }
    }
    ch.iter()
        .map(|y| y.iter().map(|&v| v as f32).collect())
        .collect()
}

fn click(y: &mut [f64], start: f64, peak: f64) {
    for (i, v) in y.iter_mut().enumerate() {
        let x = (i as f64 - start) / FS;
        if (0.0..240e-6).contains(&x) {
            *v += peak * (-x / 20e-6).exp() * (2.0 * std::f64::consts::PI * 6000.0 * x + 0.4).sin();
        }
    }
}

#[test]
fn decision_chain_table() {
    let wf = Waveform::default().with_ramps(100e-6);
    let rows: &[(&str, Event, Expect)] = &[
        ("noise only", Event::Noise, None),
        (
            "clean pulse 20 dB",
            Event::Pulse { snr_db: 20.0 },
            Some(0.02),
        ),
        ("weak pulse 6 dB", Event::Pulse { snr_db: 6.0 }, Some(0.10)),
        ("short burst 0.4 ms", Event::Burst { len_s: 0.4e-3 }, None),
        ("long burst 5 ms", Event::Burst { len_s: 5e-3 }, None),
        ("click 0.5 FS", Event::Click { peak_fs: 0.5 }, None),
        ("click 0.05 FS", Event::Click { peak_fs: 0.05 }, None),
        ("click before the pulse", Event::ClickThenPulse, Some(0.02)),
        (
            "echo -0.95 at 5.3 samples",
            Event::Echo {
                snr_db: 20.0,
                gain: -0.95,
                delay: 5.3,
            },
            Some(0.03),
        ),
        (
            "echo -0.9 at 17.8 samples (overhead)",
            Event::Echo {
                snr_db: 15.0,
                gain: -0.9,
                delay: 17.8,
            },
            Some(0.03),
        ),
        (
            "echo -0.85 at 10.5 samples",
            Event::Echo {
                snr_db: 18.0,
                gain: -0.85,
                delay: 10.5,
            },
            Some(0.03),
        ),
    ];
    let mut failures = vec![];
    for &(name, event, expect) in rows {
        for seed in 1..=3u64 {
            let x = render(event, &wf, seed);
            let cfg = RangingConfig {
                waveform: wf,
                ..RangingConfig::default()
            };
            let mut core = RangingCore::new(cfg).unwrap();
            let mut recs = vec![];
            core.push_planar_f32(&x[0], &x[1], &x[2], &mut |r| recs.push(*r))
                .unwrap();
            let rec = recs.iter().find(|r| r.ping == 1).expect("ping 1 decided");
            for (k, got) in rec.channels.iter().enumerate() {
                let truth_m = 1500.0 * (START + 0.37 * k as f64) / FS;
                let ok = match (expect, got) {
                    (None, None) => true,
                    (Some(tol), Some(a)) => (a.range_m - truth_m).abs() <= tol,
                    _ => false,
                };
                if !ok {
                    failures.push(format!(
                        "{name}, seed {seed}, ch {k}: expected {expect:?}, got {:?}",
                        got.map(|a| (a.range_m - truth_m, a.snr_db, a.quality))
                    ));
                }
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
