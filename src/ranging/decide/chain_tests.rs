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
    /// The pulse, an inverted surface echo (`surface` = (gain, delay in
    /// samples)) and a bottom echo (`bottom`, the same).
    TwoEchoes {
        snr_db: f64,
        surface: (f64, f64),
        bottom: (f64, f64),
    },
    /// A keyed 10 kHz burst of `len_s` (not the pulse's 1 ms).
    Burst { len_s: f64, snr_db: f64 },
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
        Event::TwoEchoes {
            snr_db,
            surface,
            bottom,
        } => {
            pulse(&mut y, t0, amplitude(snr_db), wf);
            pulse(&mut y, t0 + surface.1, surface.0 * amplitude(snr_db), wf);
            pulse(&mut y, t0 + bottom.1, bottom.0 * amplitude(snr_db), wf);
        }
        Event::Burst { len_s, snr_db } => pulse(
            &mut y,
            t0,
            amplitude(snr_db),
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
    decide_with(&mut d, &coarse, config, raw)
}

/// [`decide_alone`] by a given decider.
fn decide_with(
    d: &mut Decider,
    coarse: &Coarse,
    config: &RangingConfig,
    raw: &[f32],
) -> (Option<ChannelArrival>, Trace) {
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
            Event::Burst {
                len_s: 0.4e-3,
                snr_db: 20.0,
            },
            Rejected(&[Rule::Residual]),
        ),
        // A 5 ms burst fills the guards around any 1 ms fit, which the
        // total residual counts first.
        (
            "long burst 5 ms",
            Event::Burst {
                len_s: 5e-3,
                snr_db: 20.0,
            },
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

/// The session-8 mechanism (docs/ranging.md, "Session 8: two-path bias"):
/// a resonator pulse (Q 12.8, τ = 16 samples at 40 kHz) at 18.6 dB with
/// its inverted surface echo (×−0.9) 4.76 samples behind, the draw of
/// sweep seed 1 index 96. Exact maximum likelihood on fine delay grids
/// (no nuisance terms: white noise only), 20 noise seeds:
/// - one path: every seed late (the pair's sum rises like one path a
///   couple of samples late with another carrier phase);
/// - two paths, the echo's complex amplitude free: unbiased, but its
///   outliers take an echo stronger than the direct path;
/// - two paths, the echo a real multiple `c`, `|c| ≤ 1`, of the direct
///   path (the physics of a surface reflection): near the bound.
/// - the residual drop from one path to two straddles `LR_MARGIN`.
#[test]
#[allow(clippy::needless_range_loop)]
fn a_hidden_surface_echo_biases_the_single_path_late() {
    let (q, snr, delay, gain) = (12.8, 18.6, 4.76, -0.9);
    let wf = Waveform::default().with_envelope(crate::waveform::Envelope::Resonator { q });
    let t0 = 800.3;
    let model = crate::ranging::fit::PulseModel::new(wf, FS);
    let crb_cm =
        100.0 * crate::ranging::crb::two_path_range_std_m(&wf, FS, snr, delay, gain, 1500.0);
    let to_cm = |t: f64| (t - t0) / FS * 1500.0 * 100.0;
    let s2 = SIGMA * SIGMA;
    let (mut one, mut free, mut real, mut drops) = (vec![], vec![], vec![], vec![]);
    for seed in 1..=20u64 {
        let raw = render(
            Event::Echo {
                snr_db: snr,
                gain,
                delay,
            },
            &wf,
            t0,
            seed,
        );
        let n_lo = (t0 - 30.0) as usize;
        let n_hi = (t0 + 150.0 + delay) as usize;
        let y: Vec<f64> = raw[n_lo..n_hi].iter().map(|&v| f64::from(v)).collect();
        let basis = |t: f64| -> Vec<(f64, f64)> {
            (0..y.len())
                .map(|m| model.uv((n_lo + m) as f64 - t))
                .collect()
        };
        // One path: `(−rss + yy, start)` maximised.
        let mut best_one = (f64::NEG_INFINITY, 0.0);
        for k in 0..=200 {
            let t = t0 - 4.0 + 0.07 * k as f64;
            let b = basis(t);
            let (mut g, mut r) = ([0.0f64; 3], [0.0f64; 2]);
            for (&(u, v), &ym) in b.iter().zip(&y) {
                g[0] += u * u;
                g[1] += u * v;
                g[2] += v * v;
                r[0] += u * ym;
                r[1] += v * ym;
            }
            let det = g[0] * g[2] - g[1] * g[1];
            let e = (g[2] * r[0] * r[0] - 2.0 * g[1] * r[0] * r[1] + g[0] * r[1] * r[1]) / det;
            if e > best_one.0 {
                best_one = (e, t);
            }
        }
        // Two paths: explained energy, free and real-coefficient.
        let (mut best_free, mut best_real) = ((f64::NEG_INFINITY, 0.0), (f64::NEG_INFINITY, 0.0));
        let starts: Vec<f64> = (0..=50).map(|k| t0 - 5.0 + 0.2 * k as f64).collect();
        let tables: Vec<Vec<(f64, f64)>> = (0..=130)
            .map(|k| basis(t0 - 5.0 + 0.2 * k as f64))
            .collect();
        for (i1, &t1) in starts.iter().enumerate() {
            for i2 in i1 + 10..(i1 + 80).min(tables.len()) {
                let (b1, b2) = (&tables[i1], &tables[i2]);
                let mut g = [[0.0f64; 4]; 4];
                let mut r = [0.0f64; 4];
                for ((&(u1, v1), &(u2, v2)), &ym) in b1.iter().zip(b2).zip(&y) {
                    let b = [u1, v1, u2, v2];
                    for i in 0..4 {
                        r[i] += b[i] * ym;
                        for j in 0..4 {
                            g[i][j] += b[i] * b[j];
                        }
                    }
                }
                let mut gg =
                    [[0.0f64; crate::ranging::fit::MAX_BASIS]; crate::ranging::fit::MAX_BASIS];
                let mut rr = [0.0f64; crate::ranging::fit::MAX_BASIS];
                for i in 0..4 {
                    rr[i] = r[i];
                    gg[i][..4].copy_from_slice(&g[i]);
                }
                if let Some(x) = crate::ranging::fit::solve_normal(&gg, &rr, 4) {
                    let e: f64 = (0..4).map(|i| x[i] * r[i]).sum();
                    if e > best_free.0 {
                        best_free = (e, t1);
                    }
                }
                for k in 0..=50 {
                    let c = -1.0 + 0.04 * k as f64;
                    let h00 = g[0][0] + 2.0 * c * g[0][2] + c * c * g[2][2];
                    let h01 = g[0][1] + c * (g[0][3] + g[2][1]) + c * c * g[2][3];
                    let h11 = g[1][1] + 2.0 * c * g[1][3] + c * c * g[3][3];
                    let (p0, p1) = (r[0] + c * r[2], r[1] + c * r[3]);
                    let det = h00 * h11 - h01 * h01;
                    let e = (h11 * p0 * p0 - 2.0 * h01 * p0 * p1 + h00 * p1 * p1) / det;
                    if det > 0.0 && e > best_real.0 {
                        best_real = (e, t1);
                    }
                }
            }
        }
        one.push(to_cm(best_one.1));
        free.push(to_cm(best_free.1));
        real.push(to_cm(best_real.1));
        drops.push((best_free.0 - best_one.0) / s2);
    }
    let n = one.len() as f64;
    let mean = |v: &[f64]| v.iter().sum::<f64>() / n;
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / n).sqrt();
    let report = format!(
        "CRB {crb_cm:.2} cm; one path mean {:.2} min {:.2}; free mean {:.2} rms {:.2}; real mean {:.2} rms {:.2}; drops {drops:.0?}",
        mean(&one),
        one.iter().cloned().fold(f64::INFINITY, f64::min),
        mean(&free),
        rms(&free),
        mean(&real),
        rms(&real)
    );
    println!("{report}");
    // Measured (20 seeds, `-- --nocapture`): one path mean +6.72, min
    // +2.85 cm; free mean −0.79, rms 5.28 cm; real mean −0.41, rms 4.72 cm
    // (1.00× the CRB of 4.72 cm); drops 34–83 σ², 7 of 20 below 48.
    assert!(one.iter().all(|&e| e > 2.0) && mean(&one) > 5.0, "{report}");
    assert!(mean(&free).abs() < 3.0, "{report}");
    assert!(
        rms(&real) < 1.15 * crb_cm && rms(&real) < rms(&free),
        "{report}"
    );
    let below = drops
        .iter()
        .filter(|&&d| d < super::rules::LR_MARGIN)
        .count();
    assert!(below > 0 && below < drops.len(), "{report}");
}

/// The two-path floor is a pulse energy, not a per-sample SNR
/// (`rules::two_path_min_snr`). At 96 kHz a rectangular tone at 9 dB per
/// sample with its inverted surface echo 0.248 ms behind (sweep seed 1,
/// index 1933: a harbour draw at 10.5 dB whose fitted direct path came out
/// at 9.3 dB) carries the energy of a 12.8 dB pulse at 40 kHz. With the
/// old per-sample 10 dB floor every seed was rejected (`TwoPathSnr`, then
/// the bottom echo 6 m later was reported): 0 of 6 found. Now 5 of 6 are
/// found within a sample pair (seed 4: 6.9 cm late).
#[test]
fn a_96_khz_overlap_below_10_db_per_sample_is_found() {
    let fs = 96_000.0;
    let wf = Waveform::default();
    let config = RangingConfig {
        sample_rate_hz: fs,
        waveform: wf,
        ..RangingConfig::default()
    };
    let w = window_for(&config, 1);
    let t0 = w.n0 as f64 + 1920.7;
    let truth_m = 1500.0 * (t0 / fs - w.emission_s);
    let a = amplitude(9.0);
    let mut found = 0;
    let mut seen = vec![];
    for seed in 1..=6u64 {
        let mut rng = Rng::new(seed);
        let raw: Vec<f32> = (0..(0.45 * fs) as usize)
            .map(|i| {
                let x = i as f64;
                let s = a * wf.value_at((x - t0) / fs, 0.7)
                    - 0.9 * a * wf.value_at((x - t0 - 23.8) / fs, 0.7);
                (s + SIGMA * rng.gaussian()) as f32
            })
            .collect();
        let (got, trace) = decide_alone(&config, &raw);
        let err = got.map(|a| a.range_m - truth_m);
        // The rectangle's sample grid at 96 kHz: one sample is 1.6 cm.
        if err.is_some_and(|e| e.abs() <= 0.032)
            && trace.decided_by == Some(Hypothesis::DirectAndEcho)
        {
            found += 1;
        }
        seen.push((seed, err, trace.decided_by, trace.count(Rule::TwoPathSnr)));
    }
    assert!(found >= 5, "{seen:?}");
}

#[test]
fn a_full_rate_candidate_early_on_its_lobe_still_finds_the_start() {
    // At 96 kHz the coarse filter is the direct correlation, one lag per
    // sample: on a strong rectangular pulse's rising lobe (a pulse long)
    // the noise raises local maxima, and the first one above the
    // threshold can lie most of a pulse before the start, beyond the lobe
    // walk's half pulse. The single path's integer search then ended on
    // its upper edge: 35 of these 40 decisions fell to the two-path model
    // (median error 1.06 cm, largest 11.3 cm; at 6 dB single paths 10
    // samples early passed, −17.5 cm). The search now goes on past an
    // upper edge (`Decider::evaluate`): measured 37 of 40 single paths,
    // median 0.31 cm, largest 3.4 cm.
    let fs = 96_000.0;
    let wf = Waveform::default();
    let config = RangingConfig {
        waveform: wf,
        sample_rate_hz: fs,
        ..RangingConfig::default()
    };
    let w = window_for(&config, 1);
    let t0 = w.n0 as f64 + 1920.7;
    let truth_m = 1500.0 * (t0 / fs - w.emission_s);
    let a = amplitude(10.0);
    let mut one_path = 0;
    let mut errs = vec![];
    for seed in 1..=40u64 {
        let mut rng = Rng::new(seed);
        let raw: Vec<f32> = (0..(0.45 * fs) as usize)
            .map(|i| (SIGMA * rng.gaussian() + a * wf.value_at((i as f64 - t0) / fs, 0.7)) as f32)
            .collect();
        let (got, trace) = decide_alone(&config, &raw);
        if trace.decided_by == Some(Hypothesis::OnePath) {
            one_path += 1;
        }
        errs.push(got.map_or(f64::INFINITY, |g| (g.range_m - truth_m).abs()));
    }
    let worst = errs.iter().copied().fold(0.0, f64::max);
    assert!(one_path >= 36, "{one_path} of 40 single paths");
    assert!(worst <= 0.05, "largest error {worst} m: {errs:?}");
}

/// A weak pair (`weak_pair_min_snr_db`, `rules::weak_pair_allowed`,
/// `rules::edges_spread_like_a_pulse`): the realistic capture's misses
/// were tones whose inverted surface echo lies a whole carrier period
/// behind, cancelling the tone to its two edges, at 3–10 dB. At 8 dB per
/// sample, an echo ×−0.9 2.1 periods (8.4 samples) behind a tone with
/// 0.1 ms raised-cosine edges (its body cancelled to 0.59 of the direct
/// amplitude, so one channel alone still raises a candidate): found as a
/// pair within 15 cm on most seeds,
/// where the 10 dB two-path floor alone (the weak-pair floor at it) finds
/// none (measured: 7 of 8 within 3.5 cm, against 0). Two clicks a pulse
/// length apart, which fill the pair's two edges, are no pair.
#[test]
fn a_tone_cancelled_to_its_edges_below_the_two_path_floor_is_a_weak_pair() {
    let wf = Waveform::default().with_ramps(100e-6);
    let config = RangingConfig {
        waveform: wf,
        ..RangingConfig::default()
    };
    let mut floor_only = config;
    floor_only.detection.weak_pair_min_snr_db = floor_only.detection.two_path_min_snr_db;
    let w = window_for(&config, 1);
    let t0 = w.n0 as f64 + START;
    let truth_m = 1500.0 * (t0 / FS - w.emission_s);
    let event = Event::Echo {
        snr_db: 8.0,
        gain: -0.9,
        delay: 8.4,
    };
    let (mut found, mut found_floor_only) = (0, 0);
    let mut seen = vec![];
    for seed in 1..=8u64 {
        let raw = render(event, &wf, t0, seed);
        let pair = |cfg: &RangingConfig| {
            let (got, trace) = decide_alone(cfg, &raw);
            let err = got.map(|a| a.range_m - truth_m);
            let ok = err.is_some_and(|e| e.abs() <= 0.15)
                && trace.decided_by == Some(Hypothesis::DirectAndEcho);
            (ok, err, trace.count(Rule::TwoPathSnr))
        };
        let (ok, err, snr_rejections) = pair(&config);
        let (ok_floor, _, _) = pair(&floor_only);
        found += usize::from(ok);
        found_floor_only += usize::from(ok_floor);
        seen.push((seed, err, snr_rejections));
    }
    assert!(found >= 6, "{found} of 8: {seen:?}");
    assert!(
        found_floor_only <= 1,
        "{found_floor_only} of 8 with the floor alone"
    );
    // Two clicks 40 samples (the pulse) apart, strong enough to raise a
    // candidate: none decided as a pair. Without the two-stretch rule
    // seed 6's clicks are taken as a pair (3 cm from the first click).
    let (mut pairs, mut click_pair_rejections) = (0, 0);
    for seed in 1..=8u64 {
        let mut raw = render(Event::Noise, &wf, t0, seed);
        let mut y: Vec<f64> = raw.iter().map(|&v| v as f64).collect();
        let peak = 6.0 * amplitude(8.0);
        click(&mut y, t0, peak);
        click(&mut y, t0 + 40.0, -0.9 * peak);
        raw = y.iter().map(|&v| v as f32).collect();
        let (got, trace) = decide_alone(&config, &raw);
        click_pair_rejections += trace.count(Rule::ClickPair);
        if got.is_some() && trace.decided_by == Some(Hypothesis::DirectAndEcho) {
            pairs += 1;
        }
    }
    assert_eq!(pairs, 0);
    assert!(click_pair_rejections > 0, "the rule was never reached");
}

/// A keyed tone burst as long as the longest pair the two-path fit may
/// take (1 ms rectangular pulse at 40 kHz: 34 samples, `burst_safe_delay`)
/// is no arrival, at 30 dB; nor one two pulses long. With the delay let
/// out to 38 samples (a decider whose buffers hold it), the burst as long
/// as that pair passes as one (`R/E` 0.024 against the 0.05 tolerance):
/// the hold is what rejects it.
#[test]
fn a_keyed_burst_as_long_as_the_longest_pair_is_no_arrival() {
    let wf = Waveform::tone(10e3, 1e-3);
    let config = RangingConfig {
        waveform: wf,
        ..RangingConfig::default()
    };
    let coarse = Coarse::new(&wf, FS, config.detection.detector);
    let w = window_for(&config, 1);
    let t0 = w.n0 as f64 + START;
    let held = Decider::new(&config, &coarse).pulse.max_delta;
    assert_eq!(held, 34);
    let (mut found_held, mut found_let_out) = (vec![], 0);
    for seed in 1..=6u64 {
        for len in [held, 40] {
            let burst = Event::Burst {
                len_s: (40 + len) as f64 / FS,
                snr_db: 30.0,
            };
            let (got, _) = decide_alone(&config, &render(burst, &wf, t0, seed));
            if got.is_some() {
                found_held.push((seed, len));
            }
        }
        // Buffers sized for a 1.2 ms pulse hold the let-out delay.
        let sizing = RangingConfig {
            waveform: Waveform::tone(10e3, 1.2e-3),
            ..config
        };
        let mut d = Decider::new(&sizing, &coarse);
        let mut unit = Vec::with_capacity(Decider::unit_len(&coarse));
        d.set_waveform(&config, &coarse, &mut unit);
        d.pulse.max_delta = 38;
        assert_eq!(d.spans().fits(&d.p.buffers), Ok(()));
        let burst = Event::Burst {
            len_s: 78.0 / FS,
            snr_db: 30.0,
        };
        let (got, _) = decide_with(&mut d, &coarse, &config, &render(burst, &wf, t0, seed));
        found_let_out += usize::from(got.is_some());
    }
    assert!(found_held.is_empty(), "{found_held:?}");
    assert!(found_let_out >= 5, "{found_let_out} of 6");
}

/// Decides `event` on `seeds` noise seeds, the third path on or off:
/// the errors (m) and the deciding hypotheses.
fn three_path_runs(
    config: &RangingConfig,
    event: Event,
    seeds: core::ops::RangeInclusive<u64>,
    third: bool,
) -> Vec<(u64, Option<f64>, Option<Hypothesis>)> {
    let w = window_for(config, 1);
    let t0 = w.n0 as f64 + START;
    let truth_m = 1500.0 * (t0 / FS - w.emission_s);
    let coarse = Coarse::new(
        &config.waveform,
        config.sample_rate_hz,
        config.detection.detector,
    );
    let mut d = Decider::new(config, &coarse);
    d.p.three_path = third;
    seeds
        .map(|seed| {
            let raw = render(event, &config.waveform, t0, seed);
            let (got, trace) = decide_with(&mut d, &coarse, config, &raw);
            (seed, got.map(|a| a.range_m - truth_m), trace.decided_by)
        })
        .collect()
}

#[test]
fn a_direct_path_with_a_surface_and_a_bottom_echo_is_found_by_three_paths() {
    // The direct path, its inverted surface echo (×−0.95 / −0.85) a few
    // samples behind and a bottom echo (×+0.4 / +0.6) inside the 40-sample
    // pulse (raised-cosine edges / rectangular): the pair's residual (or
    // its trail guard) keeps the bottom echo's energy and no single path
    // fits the sum, so the pair alone finds nothing on any of 6 seeds
    // (measured 0/6 and 0/6); the third path finds every one (measured
    // within 1.2 cm and 2.2 cm). (Tried and left out: the bottom echo
    // just after the pulse, ×0.55 at 41 samples, and a weaker surface echo,
    // ×−0.8 at 2.7: the pair alone decides those, 6–11 cm late and within
    // 4 cm, the same with or without the third path.)
    let cosine = Waveform::default().with_ramps(100e-6);
    let rect = Waveform::default();
    let mut report = vec![];
    for (wf, surface, bottom) in [
        (cosine, (-0.95, 3.6), (0.4, 31.2)),
        (rect, (-0.85, 4.4), (0.6, 36.0)),
    ] {
        let config = RangingConfig {
            waveform: wf,
            ..RangingConfig::default()
        };
        let event = Event::TwoEchoes {
            snr_db: 20.0,
            surface,
            bottom,
        };
        let on = three_path_runs(&config, event, 1..=6, true);
        let rect = wf.envelope == rect.envelope;
        let off = three_path_runs(&config, event, 1..=6, false);
        let good = |runs: &[(u64, Option<f64>, Option<Hypothesis>)]| {
            runs.iter()
                .filter(|r| r.1.is_some_and(|e| e.abs() <= 0.03))
                .count()
        };
        // Found by the three paths themselves, not by a pair or an onset.
        let by_three = on
            .iter()
            .filter(|r| r.2 == Some(Hypothesis::DirectAndTwoEchoes))
            .count();
        assert!(by_three >= 5, "{on:?}");
        report.push((rect, surface, bottom, good(&on), good(&off), on, off));
    }
    for r in &report {
        eprintln!(
            "{:?} {:?} {:?} on {} off {}\n  {:?}\n  {:?}",
            r.0, r.1, r.2, r.3, r.4, r.5, r.6
        );
    }
    for (_, _, _, on, off, ..) in &report {
        assert!(*on >= 5 && *off <= 1, "{report:#?}");
    }
}

#[test]
fn the_third_path_does_not_accept_clicks_bursts_or_noise() {
    // The extra freedom of a third path must not fit what the pair
    // rejects: keyed bursts shorter and longer than the pulse, strong
    // clicks, noise. The third path on, 6 seeds each.
    let config = RangingConfig {
        waveform: Waveform::default().with_ramps(100e-6),
        ..RangingConfig::default()
    };
    let mut accepted = vec![];
    let rect = RangingConfig {
        waveform: Waveform::default(),
        ..RangingConfig::default()
    };
    let mut events = vec![
        (config, Event::Noise),
        (config, Event::Click { peak_fs: 0.5 }),
    ];
    // Keyed bursts 0.4–5 ms long at 20 and 30 dB, against both templates.
    // (Measured and not asserted, session 13: bursts of 1.1 ms pass as a
    // pair with a short echo, as `burst_safe_delay` says any burst under
    // 1.11 pulses does; 1.9 ms bursts, a sample or two longer than the
    // longest pair (34 + 1 samples of refinement), pass as pairs on 3–5
    // of 6 seeds, the few uncovered samples too little for the trail
    // guard; a 1.6 ms burst at 20 dB passes on 2 of 6 seeds of the 0.1 ms
    // template, one as a pair and one as three paths, at the noise
    // allowance's edge. The synthesizer's interferers, 0.2–0.6 and
    // 2–10 ms, lie outside both.)
    for c in [config, rect] {
        for len_s in [0.4e-3, 1.3e-3, 2e-3, 2.3e-3, 5e-3] {
            for snr_db in [20.0, 30.0] {
                events.push((c, Event::Burst { len_s, snr_db }));
            }
        }
    }
    for (c, event) in events {
        for run in three_path_runs(&c, event, 1..=6, true) {
            if run.1.is_some() {
                accepted.push((event, run));
            }
        }
    }
    assert!(accepted.is_empty(), "{accepted:#?}");
}
