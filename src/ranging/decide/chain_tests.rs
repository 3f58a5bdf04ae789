//! The decision chain, table-driven, one channel at a time: each row is
//! one event in white noise, the outcome the decider must give for it,
//! and the rule (or hypothesis) that must decide it ([`Trace`]).

use super::*;
use crate::ranging::core::window_for;
use crate::rng::Rng;
use crate::waveform::Waveform;

const FS: f64 = 40_000.0;
/// White noise per sample, full scale.
const SIGMA: f64 = 0.01;
/// Direct path start, samples after the window's first sample (30 m).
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
    /// A snapping-shrimp click's in-band part: peak `peak_fs`, 50 µs
    /// decay, ringing at the carrier (the component of a broadband click
    /// the matched filter passes; one ringing far off the carrier raises
    /// no candidate at all).
    Click { peak_fs: f64 },
    /// A click 10 ms before a 20 dB pulse.
    ClickThenPulse,
    /// Noise at full scale (every noise segment holds clipped samples)
    /// and a pulse 20 dB above it, clipped.
    Saturated,
}

/// What the row expects.
#[derive(Clone, Copy, Debug)]
enum Expect {
    /// No arrival, and no candidate above the threshold.
    NoCandidate,
    /// No arrival; one of the rules rejected at least one fit.
    Rejected(&'static [Rule]),
    /// An arrival within `tol_m` of the direct path, decided by the
    /// hypothesis, after one of `after` (if any) rejected a fit on the way
    /// (the click before the pulse).
    Arrival {
        tol_m: f64,
        by: Hypothesis,
        after: &'static [Rule],
    },
}

fn amplitude(snr_db: f64) -> f64 {
    SIGMA * (2.0 * 10f64.powf(snr_db / 10.0)).sqrt()
}

fn click(y: &mut [f64], start: f64, peak: f64) {
    for (i, v) in y.iter_mut().enumerate() {
        let x = (i as f64 - start) / FS;
        if (0.0..240e-6).contains(&x) {
            *v += peak * (-x / 50e-6).exp() * (2.0 * PI * 10_000.0 * x + 0.4).sin();
        }
    }
}

/// The channel's samples for `event` (0.45 s: ping 1's window and its
/// margins), the direct path at `t0`.
fn render(event: Event, wf: &Waveform, t0: f64, seed: u64) -> Vec<f32> {
    let n = (0.45 * FS) as usize;
    let mut rng = Rng::new(seed);
    let noise = if matches!(event, Event::Saturated) {
        1.0
    } else {
        SIGMA
    };
    let mut y: Vec<f64> = (0..n).map(|_| noise * rng.gaussian()).collect();
    let pulse = |y: &mut [f64], start: f64, a: f64, wf: &Waveform| {
        for (i, v) in y.iter_mut().enumerate() {
            *v += a * wf.value_at((i as f64 - start) / FS, 0.7);
        }
    };
    match event {
        Event::Noise => {}
        Event::Pulse { snr_db } => pulse(&mut y, t0, amplitude(snr_db), wf),
        Event::Echo {
            snr_db,
            gain,
            delay,
        } => {
            pulse(&mut y, t0, amplitude(snr_db), wf);
            pulse(&mut y, t0 + delay, gain * amplitude(snr_db), wf);
        }
        Event::Burst { len_s } => pulse(
            &mut y,
            t0,
            amplitude(20.0),
            &Waveform::tone(10_000.0, len_s),
        ),
        Event::Click { peak_fs } => click(&mut y, t0, peak_fs),
        Event::ClickThenPulse => {
            click(&mut y, t0 - 0.01 * FS, 0.5);
            pulse(&mut y, t0, amplitude(20.0), wf);
        }
        Event::Saturated => pulse(&mut y, t0, amplitude(20.0) / SIGMA, wf),
    }
    // Full scale, as a capture holds it.
    y.iter().map(|&v| v.clamp(-1.0, 1.0) as f32).collect()
}

/// Decides ping 1 of `raw` (from absolute sample 0) on its own.
fn decide_alone(config: &RangingConfig, raw: &[f32]) -> (Option<ChannelArrival>, Trace) {
    let coarse = Coarse::new(
        &config.waveform,
        config.sample_rate_hz,
        config.detection.detector,
    );
    let mut d = Decider::new(config, &coarse);
    let lags = (raw.len() - coarse.span()) / coarse.step();
    let c: Vec<f32> = (0..lags as i64)
        .map(|q| coarse.naive(raw, 0, q) as f32)
        .collect();
    let v = View {
        raw,
        raw_base: 0,
        coarse: &c,
        coarse_base: 0,
        white_noise_scale: 1.0,
    };
    let w = window_for(config, 1);
    let found = d.decide(&v, &w, None, None);
    (found, *d.trace())
}

#[test]
fn decision_chain_table_names_the_deciding_rule() {
    use Expect::*;
    let wf = Waveform::default().with_ramps(100e-6);
    let config = RangingConfig {
        waveform: wf,
        ..RangingConfig::default()
    };
    let one = |tol_m| Arrival {
        tol_m,
        by: Hypothesis::OnePath,
        after: &[],
    };
    let two = |tol_m| Arrival {
        tol_m,
        by: Hypothesis::DirectAndEcho,
        after: &[],
    };
    let rows: &[(&str, Event, Expect)] = &[
        // The threshold: a noise-only window's coarse maxima stay below
        // 13 dB over its noise mean (e^-20 per lag).
        ("noise only", Event::Noise, NoCandidate),
        (
            "clean pulse 20 dB",
            Event::Pulse { snr_db: 20.0 },
            one(0.02),
        ),
        ("weak pulse 6 dB", Event::Pulse { snr_db: 6.0 }, one(0.10)),
        // A 0.4 ms burst leaves ≥ 40 % of its energy unexplained by a 1 ms
        // pulse: the residual rule.
        (
            "short burst 0.4 ms",
            Event::Burst { len_s: 0.4e-3 },
            Rejected(&[Rule::Residual]),
        ),
        // A 5 ms burst fills the guards around any 1 ms fit, which the
        // total residual counts first.
        (
            "long burst 5 ms",
            Event::Burst { len_s: 5e-3 },
            Rejected(&[Rule::Residual]),
        ),
        // A strong click raises a candidate; the fit's energy sits in one
        // 0.1 ms stretch (or, once its samples are masked as impulses, too
        // little is left to be evidence).
        (
            "click 0.5 FS",
            Event::Click { peak_fs: 0.5 },
            Rejected(&[Rule::ClickLike, Rule::Evidence]),
        ),
        // A weak click's matched-filter output stays below the threshold.
        ("click 0.05 FS", Event::Click { peak_fs: 0.05 }, NoCandidate),
        (
            "click before the pulse",
            Event::ClickThenPulse,
            Arrival {
                tol_m: 0.02,
                by: Hypothesis::OnePath,
                // The click, 10 ms before, lies in the earlier-onset search's
                // look-back: its fits there are rejected as a click (or as
                // too weak once its samples are masked).
                after: &[Rule::ClickLike, Rule::Evidence],
            },
        ),
        (
            "echo -0.95 at 5.3 samples",
            Event::Echo {
                snr_db: 20.0,
                gain: -0.95,
                delay: 5.3,
            },
            two(0.03),
        ),
        (
            "echo -0.9 at 17.8 samples (overhead)",
            Event::Echo {
                snr_db: 15.0,
                gain: -0.9,
                delay: 17.8,
            },
            two(0.03),
        ),
        (
            "echo -0.85 at 10.5 samples",
            Event::Echo {
                snr_db: 18.0,
                gain: -0.85,
                delay: 10.5,
            },
            two(0.03),
        ),
        // Noise at full scale clips every noise segment: no shape check
        // can be trusted.
        (
            "saturated noise",
            Event::Saturated,
            Rejected(&[Rule::NoiseClipped]),
        ),
    ];
    let w = window_for(&config, 1);
    let t0 = w.n0 as f64 + START;
    let truth_m = 1500.0 * (t0 / FS - w.emission_s);
    let mut failures = vec![];
    for &(name, event, expect) in rows {
        for seed in 1..=3u64 {
            let raw = render(event, &wf, t0, seed);
            let (got, trace) = decide_alone(&config, &raw);
            let ok = match (expect, got) {
                (NoCandidate, None) => trace.candidates == 0,
                (Rejected(rules), None) => rules.iter().any(|&r| trace.count(r) > 0),
                (Arrival { tol_m, by, after }, Some(a)) => {
                    (a.range_m - truth_m).abs() <= tol_m
                        && trace.decided_by == Some(by)
                        && (after.is_empty() || after.iter().any(|&r| trace.count(r) > 0))
                }
                _ => false,
            };
            if !ok {
                failures.push(format!(
                    "{name}, seed {seed}: expected {expect:?}, got {:?}, {trace:?}",
                    got.map(|a| (a.range_m - truth_m, a.snr_db, a.quality))
                ));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn a_late_echo_of_the_previous_ping_is_no_candidate() {
    // The pulse 5 ms after the previous ping's arrival: inside its
    // support + `echo_guard_s`, so `earliest_arrival_s` excludes it.
    let wf = Waveform::default().with_ramps(100e-6);
    let config = RangingConfig {
        waveform: wf,
        ..RangingConfig::default()
    };
    let w = window_for(&config, 1);
    let t0 = w.n0 as f64 + START;
    let raw = render(Event::Pulse { snr_db: 20.0 }, &wf, t0, 1);
    let coarse = Coarse::new(&wf, FS, config.detection.detector);
    let mut d = Decider::new(&config, &coarse);
    let lags = (raw.len() - coarse.span()) / coarse.step();
    let c: Vec<f32> = (0..lags as i64)
        .map(|q| coarse.naive(&raw, 0, q) as f32)
        .collect();
    let v = View {
        raw: &raw,
        raw_base: 0,
        coarse: &c,
        coarse_base: 0,
        white_noise_scale: 1.0,
    };
    let prev = t0 / FS - 5e-3;
    assert!(d.decide(&v, &w, None, None).is_some());
    assert_eq!(d.decide(&v, &w, Some(prev), None), None);
    assert_eq!(d.trace().candidates, 0);
}

#[test]
fn a_direct_path_its_echo_nearly_cancels_keeps_its_edges() {
    // The rectangular tone and its inverted surface echo one carrier
    // period (4.06 samples at 40 kHz) later: the middle cancels to 10 %,
    // the two 4-sample edges stay at full amplitude. The single path's
    // refit masks those edges as outliers of ITS model; the two-path
    // hypothesis must see them again (sweep seed 1 index 1661: before, the
    // bottom echo 6 m late was reported on most pings; here 3 of 8 seeds
    // found the direct path).
    let wf = Waveform::default();
    let config = RangingConfig {
        waveform: wf,
        ..RangingConfig::default()
    };
    let w = window_for(&config, 1);
    let t0 = w.n0 as f64 + START;
    let truth_m = 1500.0 * (t0 / FS - w.emission_s);
    let mut good = 0;
    let mut seen = vec![];
    for seed in 1..=8u64 {
        let event = Event::Echo {
            snr_db: 17.8,
            gain: -0.957,
            delay: 4.06,
        };
        let (got, trace) = decide_alone(&config, &render(event, &wf, t0, seed));
        let err = got.map(|a| a.range_m - truth_m);
        // The rectangle's sample grid: ±1 sample is 3.75 cm.
        if err.is_some_and(|e| e.abs() <= 0.0375)
            && trace.decided_by == Some(Hypothesis::DirectAndEcho)
        {
            good += 1;
        }
        seen.push((seed, err, trace.decided_by));
    }
    // Measured 7 of 8: seed 3 accepts a single path 0.59 m early (open).
    assert!(good >= 7, "{seen:?}");
}
