//! Accuracy report of the ranging core: RMSE, p95 and max error of ρ against
//! truth, detection rate and false fixes, over SNR −6…30 dB beside the
//! Cramér–Rao bound, plus the scenario rows of issue 2.
//!
//! `cargo run --release --example ranging_accuracy` (deterministic: fixed seeds).
//! It checks every row against its goal (issue 8 items 2–5 and 7, issue 2)
//! and exits non-zero when a row misses that is not on `KNOWN_MISSES` (each
//! entry with its measured value). CI runs it (`.ci/run`).
//! `RANGING_ONLY=<substring>` runs only the matching rows;
//! `RANGING_DEBUG=1` prints every fix more than 10 cm off, every missed
//! channel-ping and every invented fix; `NO_COMBINE=1` runs the stress rows
//! without three-channel combining, for comparison.

// Per-channel loops index several parallel arrays: explicit indices read best.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::PI;
use tracking_buoy::geometry::ArrayGeometry;
use tracking_buoy::ranging::{crb, PingRecord, RangingConfig, RangingCore};
use tracking_buoy::rng::Rng;
use tracking_buoy::synth::scenario::CLIPPED_PEAK_FS;
use tracking_buoy::synth::{
    frames_for, CaptureSynth, PingTruth, Scenario as Preset, ScenarioParams, SynthConfig,
};
use tracking_buoy::waveform::Waveform;

const FS: f64 = 40_000.0;
const C: f64 = 1500.0;
const T: f64 = 0.2;

/// One propagation path to one hydrophone.
#[derive(Clone, Copy)]
struct Path {
    delay_s: f64,
    amp: f64,
}

/// What to put in one ping's window.
#[derive(Clone, Default)]
struct Ping {
    /// Per channel: direct path first, then echoes. Empty = dropped ping.
    paths: [Vec<Path>; 3],
    /// Spurious bursts (start after emission, duration, carrier, amplitude, per-channel extra delay).
    bursts: Vec<(f64, f64, f64, f64, [f64; 3])>,
}

struct Scenario {
    wf: Waveform,
    noise_rms: f64,
    clicks_per_s: f64,
    click_peak: [f64; 2],
    ship_rms: f64,
    gain: f64,
    int16: bool,
}

/// Renders a capture: exact fractional delays from `Waveform::value_at`,
/// random emitted phase per ping, white noise, optional shrimp clicks,
/// low-frequency ship noise, gain, saturation at ±1 and int16 quantisation.
fn render(sc: &Scenario, pings: &[Ping], seed: u64) -> [Vec<f32>; 3] {
    let n = ((pings.len() as f64 + 0.1) * T * FS) as usize;
    let mut rng = Rng::derive(seed, 1);
    let mut x = [vec![0.0f64; n], vec![0.0f64; n], vec![0.0f64; n]];
    let add = |x: &mut Vec<f64>, start_s: f64, dur_s: f64, f: &dyn Fn(f64) -> f64| {
        let a = ((start_s * FS).floor().max(0.0)) as usize;
        let b = (((start_s + dur_s) * FS).ceil() as usize + 1).min(x.len());
        for (i, v) in x.iter_mut().enumerate().take(b).skip(a) {
            *v += f(i as f64 / FS - start_s);
        }
    };
    for (k, p) in pings.iter().enumerate() {
        let tk = k as f64 * T;
        let phi = rng.uniform_in(-PI, PI);
        for ch in 0..3 {
            for path in &p.paths[ch] {
                let wf = sc.wf;
                let amp = path.amp;
                // Every path carries the emitted phase; the sign of `amp`
                // models an inverting surface reflection.
                add(&mut x[ch], tk + path.delay_s, wf.duration_s, &|t| {
                    amp * wf.value_at(t, phi)
                });
            }
        }
        for &(start, dur, f, amp, extra) in &p.bursts {
            let ph = rng.uniform_in(-PI, PI);
            for ch in 0..3 {
                add(&mut x[ch], tk + start + extra[ch], dur, &|t| {
                    if t >= 0.0 && t < dur {
                        amp * (2.0 * PI * f * t + ph).sin()
                    } else {
                        0.0
                    }
                });
            }
        }
    }
    if sc.clicks_per_s > 0.0 {
        let dur = n as f64 / FS;
        let mut t = 0.0;
        loop {
            t += -rng.uniform().max(1e-12).ln() / sc.clicks_per_s;
            if t >= dur {
                break;
            }
            let peak = sc.click_peak[0] * (sc.click_peak[1] / sc.click_peak[0]).powf(rng.uniform());
            let tau = rng.uniform_in(10e-6, 40e-6);
            let f = rng.uniform_in(2e3, 15e3);
            let ph = rng.uniform_in(-PI, PI);
            // Geometrically consistent: within ±0.4 ms across the array.
            for (ch, xc) in x.iter_mut().enumerate() {
                let t_i = t + 0.2e-3 * (ch as f64 - 1.0) * rng.uniform();
                add(xc, t_i, 12.0 * tau, &|s| {
                    if s >= 0.0 {
                        peak * (-s / tau).exp() * (2.0 * PI * f * s + ph).sin()
                    } else {
                        0.0
                    }
                });
            }
        }
    }
    if sc.ship_rms > 0.0 {
        // A few low-frequency tones with random phases (ship machinery and
        // propeller lines), common level on all hydrophones.
        let lines: Vec<(f64, f64)> = (0..6)
            .map(|_| (rng.uniform_in(20.0, 400.0), rng.uniform_in(-PI, PI)))
            .collect();
        let a = sc.ship_rms * (2.0f64 / lines.len() as f64).sqrt();
        for (ch, xc) in x.iter_mut().enumerate() {
            for (i, v) in xc.iter_mut().enumerate() {
                let t = i as f64 / FS;
                *v += lines
                    .iter()
                    .map(|&(f, p)| a * (2.0 * PI * f * t + p + ch as f64 * 0.01).sin())
                    .sum::<f64>();
            }
        }
    }
    let mut out = [vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]];
    for ch in 0..3 {
        for i in 0..n {
            let mut v = (x[ch][i] + sc.noise_rms * rng.gaussian()) * sc.gain;
            v = v.clamp(-1.0, 32767.0 / 32768.0);
            if sc.int16 {
                v = (v * 32768.0).round() / 32768.0;
            }
            out[ch][i] = v as f32;
        }
    }
    out
}

fn run(cfg: RangingConfig, x: &[Vec<f32>; 3], int16: bool) -> Vec<PingRecord> {
    let mut core = RangingCore::new(cfg).expect("valid config");
    let mut recs = vec![];
    if int16 {
        let q: Vec<Vec<i16>> = x
            .iter()
            .map(|c| {
                c.iter()
                    .map(|&v| (v * 32768.0).round().clamp(-32768.0, 32767.0) as i16)
                    .collect()
            })
            .collect();
        core.push_planar_i16(&q[0], &q[1], &q[2], &mut |r| recs.push(*r))
            .unwrap();
    } else {
        core.push_planar_f32(&x[0], &x[1], &x[2], &mut |r| recs.push(*r))
            .unwrap();
    }
    recs
}

#[derive(Default)]
struct Stats {
    errors: Vec<f64>,
    expected: usize,
    detected: usize,
    /// Fixes more than 0.5 m from the truth.
    outliers: usize,
    /// Fixes where there was no pulse (invented).
    invented: usize,
}

impl Stats {
    /// Compares records with the truth (direct-path range per channel, None = no pulse).
    fn add(&mut self, recs: &[PingRecord], truth: &[[Option<f64>; 3]]) {
        for (r, t) in recs.iter().zip(truth) {
            for ch in 0..3 {
                match (t[ch], r.channels[ch]) {
                    (Some(tr), Some(a)) => {
                        self.expected += 1;
                        self.detected += 1;
                        let e = a.range_m - tr;
                        if std::env::var_os("RANGING_DEBUG").is_some() && e.abs() > 0.1 {
                            eprintln!(
                                "ping {} ch {ch}: err {e:.3} m truth {tr:.3} {:?}",
                                r.ping, a
                            );
                        }
                        if e.abs() > 0.5 {
                            self.outliers += 1;
                        }
                        self.errors.push(e.abs());
                    }
                    (Some(tr), None) => {
                        if std::env::var_os("RANGING_DEBUG").is_some() {
                            eprintln!("ping {} ch {ch}: MISSED, truth {tr:.3}", r.ping);
                        }
                        self.expected += 1
                    }
                    (None, Some(a)) => {
                        if std::env::var_os("RANGING_DEBUG").is_some() {
                            eprintln!("ping {} ch {ch}: INVENTED {:?}", r.ping, a);
                        }
                        self.invented += 1
                    }
                    (None, None) => {}
                }
            }
        }
    }
    fn rmse(&self) -> f64 {
        (self.errors.iter().map(|e| e * e).sum::<f64>() / self.errors.len().max(1) as f64).sqrt()
    }
    fn pct(&self, p: f64) -> f64 {
        let mut v = self.errors.clone();
        v.sort_by(|a, b| a.total_cmp(b));
        if v.is_empty() {
            return f64::NAN;
        }
        v[((p * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1]
    }
    fn max(&self) -> f64 {
        self.errors.iter().copied().fold(0.0, f64::max)
    }
    fn rate(&self) -> f64 {
        self.detected as f64 / self.expected.max(1) as f64
    }
    fn row(&self, name: &str, crb_m: f64) {
        let crb = if crb_m.is_finite() {
            format!("{:8.2}", crb_m * 100.0)
        } else {
            "     n/a".into()
        };
        let ratio = if crb_m.is_finite() {
            format!("{:5.2}", self.rmse() / crb_m)
        } else {
            "  n/a".into()
        };
        // No fix at all (a noise-only row): no error statistics to print.
        let cm = |v: f64| {
            if self.errors.is_empty() {
                format!("{:>8}", "-")
            } else {
                format!("{:8.2}", v * 100.0)
            }
        };
        let (crb, ratio) = if self.errors.is_empty() {
            (format!("{:>8}", "-"), format!("{:>5}", "-"))
        } else {
            (crb, ratio)
        };
        let detect = if self.expected == 0 {
            format!("{:>8}", "-")
        } else {
            format!("{:>7.1}%", self.rate() * 100.0)
        };
        println!(
            "{:<34} {} {} {} {} {} {} {:>6} {:>6}",
            name,
            cm(self.rmse()),
            cm(self.pct(0.95)),
            cm(self.max()),
            crb,
            ratio,
            detect,
            self.outliers,
            self.invented
        );
    }
}

/// Direct paths only, random ranges 3–290 m, with a ±0.6 m spread across channels.
fn white_pings(n: usize, amp: f64, rng: &mut Rng) -> (Vec<Ping>, Vec<[Option<f64>; 3]>) {
    let mut pings = vec![];
    let mut truth = vec![];
    for _ in 0..n {
        let r = rng.uniform_in(3.0, 290.0);
        let mut p = Ping::default();
        let mut t = [None; 3];
        for ch in 0..3 {
            let rc = r + rng.uniform_in(-0.3, 0.3);
            p.paths[ch].push(Path {
                delay_s: rc / C,
                amp,
            });
            t[ch] = Some(rc);
        }
        pings.push(p);
        truth.push(t);
    }
    (pings, truth)
}

/// Exact maximum-likelihood RMSE of the arrival, m, by Monte Carlo: one
/// pulse in white noise, unknown amplitude and phase, the arrival searched
/// over ±0.5 ms around the truth (as if detection had found it) on a
/// 0.25-sample grid, then refined by golden section. What the best possible
/// estimator achieves where the CRB is not attainable (the threshold region).
fn ml_oracle_rmse_m(wf: Waveform, snr_db: f64, trials: usize, seed: u64) -> f64 {
    let mut rng = Rng::new(seed);
    let amp = 1.0;
    let sigma = amp / (2.0 * 10f64.powf(snr_db / 10.0)).sqrt();
    let half = 0.5e-3 * FS;
    let lead = (half + 4.0) as usize;
    let n = lead + (wf.duration_s * FS).ceil() as usize + lead;
    let mut x = vec![0.0; n];
    // Energy of the LS projection on the pulse at delay `d` samples.
    let energy = |x: &[f64], d: f64| -> f64 {
        let (mut uu, mut uv, mut vv, mut xu, mut xv) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (i, &xi) in x.iter().enumerate() {
            let t = (i as f64 - d) / FS;
            if t < 0.0 || t > wf.duration_s {
                continue;
            }
            let u = wf.value_at(t, 0.0);
            let v = wf.value_at(t, 0.5 * PI);
            uu += u * u;
            uv += u * v;
            vv += v * v;
            xu += xi * u;
            xv += xi * v;
        }
        let det = uu * vv - uv * uv;
        if det <= 0.0 {
            return 0.0;
        }
        (vv * xu * xu - 2.0 * uv * xu * xv + uu * xv * xv) / det
    };
    let mut sq = 0.0;
    for _ in 0..trials {
        let d0 = lead as f64 + rng.uniform_in(-0.5, 0.5);
        let phi = rng.uniform_in(-PI, PI);
        for (i, v) in x.iter_mut().enumerate() {
            let t = (i as f64 - d0) / FS;
            let s = if (0.0..=wf.duration_s).contains(&t) {
                amp * wf.value_at(t, phi)
            } else {
                0.0
            };
            *v = s + sigma * rng.gaussian();
        }
        let (mut best, mut best_e) = (d0, f64::NEG_INFINITY);
        let mut d = d0 - half;
        while d <= d0 + half {
            let e = energy(&x, d);
            if e > best_e {
                best = d;
                best_e = e;
            }
            d += 0.25;
        }
        let (mut lo, mut hi) = (best - 0.25, best + 0.25);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        for _ in 0..30 {
            let (a, b) = (hi - g * (hi - lo), lo + g * (hi - lo));
            if energy(&x, a) > energy(&x, b) {
                hi = b;
            } else {
                lo = a;
            }
        }
        let err_m = (0.5 * (lo + hi) - d0) / FS * C;
        sq += err_m * err_m;
    }
    (sq / trials as f64).sqrt()
}

/// Low-SNR rows beside the exact ML estimator: where the CRB is not
/// attainable, the ML RMSE is the physical reference.
fn ml_table(rows: &[(Waveform, &str, f64, f64, f64)], failures: &mut Vec<String>) {
    if rows.is_empty() {
        return;
    }
    println!();
    println!("Low SNR beside the exact maximum-likelihood estimator (400 trials, arrival known to ±0.5 ms):");
    println!(
        "{:<34} {:>8} {:>8} {:>8} {:>8} {:>8}",
        "case", "ours cm", "ML cm", "ours/ML", "CRB cm", "ML/CRB"
    );
    for &(wf, label, snr_db, ours, rate) in rows {
        let ml = ml_oracle_rmse_m(wf, snr_db, 400, 90 + snr_db as u64);
        let bound = crb::range_std_m(&wf, FS, snr_db, C);
        let ours_txt = if rate > 0.0 {
            format!("{:8.2}", ours * 100.0)
        } else {
            format!("{:>8}", "-")
        };
        // Issue 8 item 7: from 0 to 3 dB, RMSE within 1.1× of exact ML.
        if (0.0..=3.0).contains(&snr_db) && ours > 1.1 * ml {
            failures.push(format!(
                "synth white {label} {snr_db:+.0} dB vs ML: RMSE {:.2} cm = {:.2}× exact ML {:.2} cm",
                ours * 100.0,
                ours / ml,
                ml * 100.0
            ));
        }
        println!(
            "{:<34} {ours_txt} {:8.2} {:8.2} {:8.2} {:8.2}",
            format!("synth white {label} {snr_db:+.0} dB"),
            ml * 100.0,
            ours / ml,
            bound * 100.0,
            ml / bound
        );
    }
}

fn header() {
    println!(
        "{:<34} {:>8} {:>8} {:>8} {:>8} {:>5} {:>8} {:>6} {:>6}",
        "case", "RMSE cm", "p95 cm", "max cm", "CRB cm", "/CRB", "detect", ">0.5m", "invent"
    );
}

/// Runs the ranging core on a synthesized capture (`tracking_buoy::synth`),
/// streaming block by block, and scores it against the synthesizer's truth.
fn synth_stats(cfg: SynthConfig, seconds: f64, int16: bool) -> Stats {
    let rcfg = cfg.ranging_config();
    let mut synth = CaptureSynth::new(cfg).expect("valid synth config");
    let mut core = RangingCore::new(rcfg).expect("valid ranging config");
    let total = frames_for(seconds, cfg.sample_rate_hz) as usize;
    let block = 4000;
    let (mut a, mut b, mut c) = (
        vec![0.0f32; block],
        vec![0.0f32; block],
        vec![0.0f32; block],
    );
    let (mut qa, mut qb, mut qc) = (vec![0i16; block], vec![0i16; block], vec![0i16; block]);
    let mut truths: Vec<PingTruth> = vec![];
    let mut recs: Vec<PingRecord> = vec![];
    let mut done = 0;
    while done < total {
        let n = block.min(total - done);
        synth
            .render(&mut a[..n], &mut b[..n], &mut c[..n], &mut |t| {
                truths.push(*t)
            })
            .expect("render");
        if int16 {
            for (q, x) in [(&mut qa, &a), (&mut qb, &b), (&mut qc, &c)] {
                for (qi, &xi) in q[..n].iter_mut().zip(&x[..n]) {
                    *qi = (xi * 32768.0).round().clamp(-32768.0, 32767.0) as i16;
                }
            }
            core.push_planar_i16(&qa[..n], &qb[..n], &qc[..n], &mut |r| recs.push(*r))
                .unwrap();
        } else {
            core.push_planar_f32(&a[..n], &b[..n], &c[..n], &mut |r| recs.push(*r))
                .unwrap();
        }
        done += n;
    }
    let truth: Vec<[Option<f64>; 3]> = recs
        .iter()
        .map(|r| {
            let t = truths
                .iter()
                .find(|t| t.ping == r.ping)
                .expect("truth of every reported ping");
            if t.emitted {
                t.channels.map(|c| Some(c.range_m))
            } else {
                [None; 3]
            }
        })
        .collect();
    let mut st = Stats::default();
    st.add(&recs, &truth);
    st
}

fn synth_section(failures: &mut Vec<String>) {
    let seconds = 20.0; // 100 pings × 3 channels per row
    let ramped = Waveform::default().with_ramps(100e-6);
    let long = Waveform::tone(10_000.0, 2e-3).with_ramps(100e-6);
    let only = std::env::var("RANGING_ONLY").ok();
    let skip = |name: &str| only.as_ref().is_some_and(|o| !name.contains(o.as_str()));
    println!("Synthesizer (tracking_buoy::synth) captures, 20 s = 100 pings × 3 channels per row.");
    println!("White noise: UUV ≈ 100 m, drifting 0.36 m/s so the sub-sample offset varies.");
    header();
    let mut low_snr = vec![];
    for (wf, label) in [
        (ramped, "1 ms ramped"),
        (long, "2 ms ramped"),
        (Waveform::default(), "1 ms rect"),
    ] {
        for snr_db in [-6.0, -3.0, 0.0, 3.0, 6.0, 10.0, 15.0, 20.0, 25.0, 30.0] {
            if (label == "2 ms ramped" && snr_db > 6.0) || (label == "1 ms rect" && snr_db < 10.0) {
                continue;
            }
            let name = format!("synth white {label} {snr_db:+.0} dB");
            if skip(&name) {
                continue;
            }
            let params = ScenarioParams {
                seed: 7 + snr_db as u64,
                snr_db: Some(snr_db),
                ..ScenarioParams::default()
            };
            let mut cfg = Preset::White.config(&params).expect("preset");
            cfg.waveform = wf;
            cfg.beacon.velocity_ned_m_per_s = [0.3, 0.2, 0.0];
            let st = synth_stats(cfg, seconds, false);
            let bound = crb::range_std_m(&wf, FS, snr_db, C);
            st.row(&name, bound);
            if label != "1 ms rect" && snr_db <= 6.0 {
                low_snr.push((wf, label, snr_db, st.rmse(), st.rate()));
            }
            let need_all = (label == "1 ms ramped" && snr_db >= 3.0)
                || (label == "2 ms ramped" && snr_db >= 0.0)
                || label == "1 ms rect";
            if need_all && st.rate() < 1.0 {
                failures.push(format!("{name}: detection {:.1} %", st.rate() * 100.0));
            }
            // Issue 8 item 7: from 6 dB up RMSE ≤ 1.5× the CRB; 0–3 dB is
            // judged against the exact ML estimator (the low-SNR table).
            if label != "1 ms rect" && snr_db >= 6.0 && st.rmse() > 1.5 * bound {
                failures.push(format!(
                    "{name}: RMSE {:.2} cm > 1.5 × CRB {:.2} cm",
                    st.rmse() * 100.0,
                    bound * 100.0
                ));
            }
            if st.invented > 0 {
                failures.push(format!("{name}: {} invented fixes", st.invented));
            }
        }
    }
    ml_table(&low_snr, failures);
    println!();
    println!("Scenario presets of tracking_buoy::synth (default 1 ms rectangular tone; \"ramped\" = 100 µs ramps):");
    header();
    for (sc, int16) in [
        (Preset::Static280m, false),
        (Preset::ShallowMultipath, false),
        (Preset::Overhead, false),
        (Preset::Harbour, false),
        (Preset::Dropouts, false),
        (Preset::Clipped, true),
    ] {
        for (wf, label) in [(Waveform::default(), "rect"), (ramped, "ramped")] {
            let name = format!("synth {} {label}", sc.name());
            if skip(&name) {
                continue;
            }
            let mut cfg = sc
                .config(&ScenarioParams {
                    seed: 3,
                    ..ScenarioParams::default()
                })
                .expect("preset");
            cfg.waveform = wf;
            let st = synth_stats(cfg, seconds, int16);
            let bound = if label == "ramped" && sc == Preset::Clipped {
                // Saturated samples carry (almost) nothing: the censored-data bound.
                crb::clipped_range_std_m(&wf, FS, 20.0, CLIPPED_PEAK_FS, 0.9999, C)
            } else if label == "ramped" {
                crb::range_std_m(&wf, FS, 20.0, C)
            } else {
                f64::INFINITY
            };
            st.row(&name, bound);
            let (p95, max) = (st.pct(0.95), st.max());
            // The goals of issue 8 (items 2–5, 7) and issue 2.
            let miss = match sc {
                Preset::Static280m => {
                    st.rate() < 1.0
                        || st.outliers > 0
                        || (label == "ramped" && st.rmse() > 1.5 * bound)
                }
                Preset::ShallowMultipath => {
                    p95 > 0.03 || max > 0.10 || st.rate() < 0.99 || st.outliers > 0
                }
                Preset::Overhead => p95 > 0.03 || max > 0.10 || st.rate() < 1.0,
                Preset::Harbour => p95 > 0.03 || max > 0.5 || st.invented > 0 || st.rate() < 0.97,
                Preset::Dropouts => st.invented > 0 || st.outliers > 0 || st.rate() < 1.0,
                // Ramped: within 1.2× the censored-data bound; rect: no
                // finite bound, its floor is ±1.5 samples (5.6 cm).
                Preset::Clipped => {
                    st.rate() < 1.0
                        || if label == "ramped" {
                            st.rmse() > 1.2 * bound
                        } else {
                            max > 1.5 * C / FS
                        }
                }
                _ => false,
            };
            if miss {
                failures.push(format!(
                    "{name}: RMSE {:.2} cm, p95 {:.2} cm, max {:.2} cm, detection {:.1} %, {} > 0.5 m, {} invented",
                    st.rmse() * 100.0,
                    p95 * 100.0,
                    max * 100.0,
                    st.rate() * 100.0,
                    st.outliers,
                    st.invented
                ));
            }
        }
    }
    println!();
}

/// Rows known to miss their goal, each with the value measured when it was
/// put here (`cargo run --profile fastrel --example ranging_accuracy`, the
/// commit in docs/ranging.md) and why. A miss whose text starts with one of
/// these prefixes is reported as known unless it is worse than its listed
/// figures (`worse_than_listed`); any other miss fails the run (exit
/// status 1), so a regression fails CI. A listed row that meets its goal
/// again is reported as "now met" so the entry can be removed.
const KNOWN_MISSES: &[(&str, &str)] = &[
    // The rectangular tone's floor is the sample grid (±1.5 samples =
    // 5.6 cm when its edge samples sit on carrier zero crossings): p95
    // 4.28 cm measured, against 3 cm.
    ("synth harbour rect:", "p95 4.28 cm"),
    // Exact ML is itself at 1.79× the CRB at 0 dB with the 2 ms pulse; the
    // core is 1.17–1.20× of ML (the ML oracle's ±0.5 ms prior truncates its
    // own large errors).
    ("synth white 2 ms ramped +0 dB vs ML:", "1.17× exact ML"),
    ("synth white 2 ms ramped +3 dB vs ML:", "1.20× exact ML"),
    // The stress generator (random geometry per ping, continuity gate off),
    // issue 8 items 2 and 4, the decision logic's open work: low-SNR far
    // pings whose direct path a grazing surface echo nearly cancels, fixed on
    // the bottom echo 2–8 m later; in harbour noise, clicks and ship tonals.
    (
        "stress multipath rect:",
        "p95 14.83 cm, max 403.62 cm, detection 95.7 %",
    ),
    // (Session 9, the onset threshold at the lookback's 1e-4 false-alarm
    // level instead of 16 dB: rect detection 95.3 → 95.7 %; ramped p95
    // 23.55 → 18.49 cm, 10 → 7 fixes off, detection 97.0 → 96.7 %.)
    (
        "stress multipath ramped:",
        "p95 18.49 cm, max 778.91 cm, detection 96.7 %",
    ),
    // (With the in-band front end, `ranging::front_end`, and the white
    // noise level in its windows; before the front end rect p95 8.86 cm,
    // max 95.7 m, 97.0 %, ramped p95 5.87 cm, max 18.32 cm, 96.3 %; with
    // it but the filtered samples' own variance as the noise level rect
    // p95 5.43 cm, max 37.71 cm, 96.7 %, ramped 5.41 cm, 17.25 cm, 96.7 %.)
    // Session 9 (the onset threshold): rect p95 5.70 → 5.53 cm, max
    // 161.66 → 37.71 cm, the 2 fixes more than 0.5 m off gone.
    (
        "stress harbour rect:",
        "p95 5.53 cm, max 37.71 cm, detection 97.7 %",
    ),
    (
        "stress harbour ramped:",
        "p95 5.36 cm, max 17.25 cm, detection 97.7 %",
    ),
    // A 0.52 ms interferer burst at 7.7 dB, 3 % off the carrier, 20 ms before
    // the ping: 2 fixes 30 m early (docs/ranging.md, "stress rows").
    ("stress dropped + bursts ramped:", "2 outliers"),
    // Windows where two channels are confirmed on one click (the combiner's
    // band, Marginal fits at noise level once the click's samples are
    // masked). Before the in-band front end: rect 2, ramped 0, because the
    // ship noise inflated the raw-sample variance that also hid 1 harbour
    // ping in 3; with it and the filtered samples' own variance as the
    // noise level 6 and 15; with the white level (`View::white_noise_scale`)
    // 4 and 2 (docs/ranging.md, "Harbour noise"); session 7 (the two-path
    // hypothesis on the samples as loaded, not the single path's outlier
    // mask) 2 and 2.
    (
        "stress noise only harbour rect:",
        "2 invented fixes in 1000 windows",
    ),
    (
        "stress noise only harbour ramped:",
        "2 invented fixes in 1000 windows",
    ),
];

/// The number right after `key` in `s` (`"p95 5.70 cm"` → 5.70 for
/// `"p95 "`).
fn number_after(s: &str, key: &str) -> Option<f64> {
    let rest = &s[s.find(key)? + key.len()..];
    let end = rest
        .find(|c: char| !(c.is_ascii_digit() || c == '.'))
        .unwrap_or(rest.len());
    rest[..end].parse().ok()
}

/// The number right before `key` in `s` (`"4 invented fixes"` → 4 for
/// `" invented fixes"`).
fn number_before(s: &str, key: &str) -> Option<f64> {
    let head = &s[..s.find(key)?];
    let start = head
        .rfind(|c: char| !(c.is_ascii_digit() || c == '.'))
        .map_or(0, |i| i + 1);
    head[start..].parse().ok()
}

/// Why the measured miss `f` is worse than its listed values `m`, if it
/// is: each figure the listing names (p95 and max in cm, detection %, the
/// ratio to exact ML, invented fixes, outliers) against the listed value
/// plus a margin (errors and ratios 5 % above, detection 0.5 point below,
/// counts one more; the rows are deterministic, so the margin only absorbs
/// a change in the last printed digit).
/// A figure of a miss's text where higher is worse: its name, how to read
/// it, and the margin (factor, then added) it may exceed its listing by.
type Figure = (&'static str, fn(&str) -> Option<f64>, f64, f64);

fn worse_than_listed(f: &str, m: &str) -> Option<String> {
    let higher_is_worse: [Figure; 5] = [
        ("p95", |t| number_after(t, "p95 "), 1.05, 0.0),
        ("max", |t| number_after(t, "max "), 1.05, 0.0),
        (
            "ratio to exact ML",
            |t| number_before(t, "× exact ML"),
            1.05,
            0.0,
        ),
        (
            "invented fixes",
            |t| number_before(t, " invented fixes"),
            1.0,
            1.0,
        ),
        ("outliers", |t| number_before(t, " outliers"), 1.0, 1.0),
    ];
    for (what, get, factor, extra) in higher_is_worse {
        if let Some(listed) = get(m) {
            match get(f) {
                Some(now) if now <= listed * factor + extra => {}
                Some(now) => return Some(format!("{what} {now} > {listed}")),
                None => return Some(format!("{what} not measured")),
            }
        }
    }
    if let Some(listed) = number_after(m, "detection ") {
        match number_after(f, "detection ") {
            Some(now) if now >= listed - 0.5 => {}
            Some(now) => return Some(format!("detection {now} % < {listed} %")),
            None => return Some("detection not measured".to_string()),
        }
    }
    None
}

fn main() {
    let mut failures: Vec<String> = vec![];
    synth_section(&mut failures);
    stress_section(&mut failures);
    let known = |f: &str| KNOWN_MISSES.iter().find(|(p, _)| f.starts_with(p));
    let (listed, mut unexpected): (Vec<&String>, Vec<&String>) =
        failures.iter().partition(|f| known(f).is_some());
    println!("Known misses: {}", listed.len());
    // A known miss still fails the run when it got worse than listed.
    let mut regressed = vec![];
    for f in &listed {
        let m = known(f).unwrap().1;
        match worse_than_listed(f, m) {
            Some(why) => {
                println!("  REGRESSED: {f} (listed at {m}: {why})");
                regressed.push(*f);
            }
            None => println!("  KNOWN: {f} (listed at {m})"),
        }
    }
    unexpected.extend(regressed);
    let only = std::env::var_os("RANGING_ONLY").is_some();
    for (p, m) in KNOWN_MISSES {
        if !only && !failures.iter().any(|f| f.starts_with(p)) {
            println!("  NOW MET (remove from KNOWN_MISSES): {p} (listed at {m})");
        }
    }
    println!("Unexpected misses: {}", unexpected.len());
    for f in &unexpected {
        println!("  MISSED: {f}");
    }
    if !unexpected.is_empty() {
        std::process::exit(1);
    }
}

/// The stand-alone generator's harder variants (random geometry per ping,
/// louder clicks and ship noise, more bursts): reported, not asserted.
fn stress_section(all_failures: &mut Vec<String>) {
    let mut failures: Vec<String> = vec![];
    let ramped = Waveform::default().with_ramps(100e-6);
    let long = Waveform::tone(10_000.0, 2e-3).with_ramps(100e-6);
    let amp = 0.1;
    let pings_per_row = 100;

    println!(
        "White noise, 1 ms tone with 100 µs raised-cosine ramps (and 2 ms where marked), 40 kHz,"
    );
    println!("{pings_per_row} pings × 3 channels per row, random range 3–290 m, phase and sub-sample offset;");
    println!("a new geometry every ping, so the continuity gate is off in these rows.");
    println!("SNR = A²/2 over the white-noise variance per sample. >0.5m = fixes more than 0.5 m off;\ninvent = fixes where no pulse was sent.\n");
    header();
    for (wf, label) in [(ramped, "1 ms"), (long, "2 ms")] {
        for snr_db in [-6.0, -3.0, 0.0, 3.0, 6.0, 10.0, 15.0, 20.0, 25.0, 30.0] {
            if label == "2 ms" && snr_db > 6.0 {
                continue;
            }
            if std::env::var("RANGING_ONLY")
                .is_ok_and(|o| !format!("{label} white {snr_db:+.0} dB").contains(&o))
            {
                continue;
            }
            let mut rng = Rng::derive(11, (snr_db * 10.0 + 100.0) as u64);
            let (pings, truth) = white_pings(pings_per_row, amp, &mut rng);
            let noise = amp / (2.0 * 10f64.powf(snr_db / 10.0)).sqrt();
            let sc = Scenario {
                wf,
                noise_rms: noise,
                clicks_per_s: 0.0,
                click_peak: [0.0; 2],
                ship_rms: 0.0,
                gain: 1.0,
                int16: false,
            };
            let x = render(&sc, &pings, (snr_db * 10.0 + 1000.0) as u64);
            let mut st = Stats::default();
            st.add(&run(stress_config(wf), &x, false), &truth);
            let bound = crb::range_std_m(&wf, FS, snr_db, C);
            st.row(&format!("stress {label} white {snr_db:+.0} dB"), bound);
            if snr_db >= 6.0 && label == "1 ms" && st.rmse() > 1.5 * bound {
                failures.push(format!(
                    "1 ms white {snr_db} dB: RMSE {:.2} cm > 1.5 × CRB {:.2} cm",
                    st.rmse() * 100.0,
                    bound * 100.0
                ));
            }
            if snr_db >= 0.0 && label == "2 ms" && st.rate() < 1.0 {
                failures.push(format!(
                    "2 ms white {snr_db} dB: detection {:.1} %",
                    st.rate() * 100.0
                ));
            }
            if st.invented > 0 {
                failures.push(format!(
                    "{label} white {snr_db} dB: {} invented fixes",
                    st.invented
                ));
            }
        }
    }
    println!();
    scenarios(&mut failures);
    println!();
    println!("Stress rows outside their goals: {}", failures.len());
    for f in &failures {
        println!("  stress: {f}");
    }
    println!();
    all_failures.extend(failures.into_iter().map(|f| format!("stress {f}")));
}

/// Direct, surface-image and bottom-image paths from a beacon at body
/// position `b` (z up, negative = depth) to each hydrophone, with 1/r
/// spreading referred to `amp_at_10m` at 10 m.
fn geometric_paths(
    b: [f64; 3],
    water_depth_m: f64,
    surface: f64,
    bottom: f64,
    amp_at_10m: f64,
) -> ([Vec<Path>; 3], [Option<f64>; 3]) {
    let h = ArrayGeometry::default().hydrophones_body_m();
    let mut paths: [Vec<Path>; 3] = Default::default();
    let mut truth = [None; 3];
    for ch in 0..3 {
        let d = |z: f64| {
            ((b[0] - h[ch][0]).powi(2) + (b[1] - h[ch][1]).powi(2) + (z - h[ch][2]).powi(2)).sqrt()
        };
        let direct = d(b[2]);
        truth[ch] = Some(direct);
        paths[ch].push(Path {
            delay_s: direct / C,
            amp: amp_at_10m * 10.0 / direct,
        });
        if surface != 0.0 {
            let r = d(-b[2]);
            paths[ch].push(Path {
                delay_s: r / C,
                amp: surface * amp_at_10m * 10.0 / r,
            });
        }
        if bottom != 0.0 {
            let r = d(-2.0 * water_depth_m - b[2]);
            paths[ch].push(Path {
                delay_s: r / C,
                amp: bottom * amp_at_10m * 10.0 / r,
            });
        }
    }
    (paths, truth)
}

/// The stress generator draws a new geometry for every ping (the vehicle
/// "jumps" by up to 280 m between pings), which the core's continuity gate
/// (`max_jump_m`, and the later-path rule `max_range_rate_m_per_s`) exists
/// to reject: these rows run with both off, so they measure the per-ping
/// detector alone.
fn stress_config(wf: Waveform) -> RangingConfig {
    let mut cfg = RangingConfig {
        waveform: wf,
        ..RangingConfig::default()
    };
    cfg.detection.max_jump_m = 0.0;
    cfg.detection.max_range_rate_m_per_s = 0.0;
    cfg.detection.combine_channels = std::env::var_os("NO_COMBINE").is_none();
    cfg
}

fn scenario_row(
    name: &str,
    sc: &Scenario,
    pings: &[Ping],
    truth: &[[Option<f64>; 3]],
    seed: u64,
    crb_m: f64,
) -> Stats {
    if let Ok(only) = std::env::var("RANGING_ONLY") {
        if !name.contains(&only) {
            return Stats::default();
        }
    }
    let x = render(sc, pings, seed);
    let mut st = Stats::default();
    st.add(&run(stress_config(sc.wf), &x, sc.int16), truth);
    st.row(name, crb_m);
    st
}

fn scenarios(failures: &mut Vec<String>) {
    println!(
        "Stress scenarios, default 1 ms rectangular tone unless marked \"ramped\" (100 µs ramps):"
    );
    header();
    let rect = Waveform::default();
    let ramped = Waveform::default().with_ramps(100e-6);
    let n = 100;
    let plain = |wf: Waveform, noise_rms: f64| Scenario {
        wf,
        noise_rms,
        clicks_per_s: 0.0,
        click_peak: [0.0; 2],
        ship_rms: 0.0,
        gain: 1.0,
        int16: false,
    };

    // Static UUV at 280 m (time of flight 0.187 s of the 0.2 s interval), 30 m deep.
    for (wf, label) in [(rect, "rect"), (ramped, "ramped")] {
        let mut pings = vec![];
        let mut truth = vec![];
        for _ in 0..n {
            let (p, t) = geometric_paths([200.0, 194.0, -30.0], 60.0, 0.0, 0.0, 0.1);
            pings.push(Ping {
                paths: p,
                bursts: vec![],
            });
            truth.push(t);
        }
        // 10 dB at 280 m: amplitude 0.1·10/280.
        let a = 0.1 * 10.0 / 280.0;
        let noise = a / (2.0f64 * 10.0).sqrt();
        let bound = if label == "ramped" {
            crb::range_std_m(&wf, FS, 10.0, C)
        } else {
            f64::INFINITY
        };
        let st = scenario_row(
            &format!("static 280 m, 10 dB, {label}"),
            &plain(wf, noise),
            &pings,
            &truth,
            21,
            bound,
        );
        if st.rate() < 1.0 || st.outliers > 0 {
            failures.push(format!(
                "static 280 m {label}: detection {:.1} %, {} outliers",
                st.rate() * 100.0,
                st.outliers
            ));
        }
        if label == "ramped" && st.rmse() > 1.5 * bound {
            failures.push(format!(
                "static 280 m ramped: RMSE {:.2} cm > 1.5 × CRB",
                st.rmse() * 100.0
            ));
        }
    }

    // Shallow water, 15 m deep: surface (−0.95) and bottom (+0.5) images.
    // Half the pings overhead (UUV 2–14 m below, within 1 m horizontally:
    // the inverted surface echo 0.4–0.6 ms behind the direct path, overlapping it).
    for (wf, label) in [(rect, "rect"), (ramped, "ramped")] {
        let mut rng = Rng::new(31);
        let mut pings = vec![];
        let mut truth = vec![];
        for k in 0..n {
            let depth = rng.uniform_in(2.0, 14.0);
            let b = if k % 2 == 0 {
                [rng.uniform_in(-1.0, 1.0), rng.uniform_in(-1.0, 1.0), -depth]
            } else {
                let r = rng.uniform_in(5.0, 150.0);
                let az = rng.uniform_in(-PI, PI);
                [r * az.sin(), r * az.cos(), -depth]
            };
            let (p, t) = geometric_paths(b, 15.0, -0.95, 0.5, 0.1);
            pings.push(Ping {
                paths: p,
                bursts: vec![],
            });
            truth.push(t);
        }
        // White noise at 20 dB relative to a 10 m path.
        let noise = 0.1 / (2.0f64 * 100.0).sqrt();
        let st = scenario_row(
            &format!("shallow multipath, {label}"),
            &plain(wf, noise),
            &pings,
            &truth,
            32,
            f64::NAN,
        );
        if st.pct(0.95) > 0.03 || st.max() > 0.10 || st.rate() < 0.99 {
            failures.push(format!(
                "multipath {label}: p95 {:.2} cm, max {:.2} cm, detection {:.1} %",
                st.pct(0.95) * 100.0,
                st.max() * 100.0,
                st.rate() * 100.0
            ));
        }
    }

    // Harbour: ship noise + snapping shrimp (40 clicks/s, 0.05–0.8 FS peaks,
    // often louder than the ping) over 20 dB white noise.
    for (wf, label) in [(rect, "rect"), (ramped, "ramped")] {
        let mut rng = Rng::new(41);
        let mut pings = vec![];
        let mut truth = vec![];
        for _ in 0..n {
            let r = rng.uniform_in(10.0, 250.0);
            let az = rng.uniform_in(-PI, PI);
            let (p, t) = geometric_paths(
                [r * az.sin(), r * az.cos(), -rng.uniform_in(2.0, 10.0)],
                30.0,
                0.0,
                0.0,
                0.2,
            );
            pings.push(Ping {
                paths: p,
                bursts: vec![],
            });
            truth.push(t);
        }
        let sc = Scenario {
            wf,
            noise_rms: 0.004,
            clicks_per_s: 40.0,
            click_peak: [0.05, 0.8],
            ship_rms: 0.02,
            gain: 1.0,
            int16: false,
        };
        let st = scenario_row(
            &format!("harbour, shrimp + ship, {label}"),
            &sc,
            &pings,
            &truth,
            42,
            f64::NAN,
        );
        if st.pct(0.95) > 0.03 || st.max() > 0.5 || st.invented > 0 || st.rate() < 0.97 {
            failures.push(format!(
                "harbour {label}: p95 {:.2} cm, max {:.2} cm, {} invented, detection {:.1} %",
                st.pct(0.95) * 100.0,
                st.max() * 100.0,
                st.invented,
                st.rate() * 100.0
            ));
        }
    }

    // Dropped pings (40 %) with spurious bursts (carrier within ±3 % of
    // 10 kHz, 0.2–0.6 ms or 2–10 ms, 0.5–2 × the ping's level, from random
    // directions) in their windows, and bursts 2–30 ms before true arrivals.
    for (wf, label) in [(rect, "rect"), (ramped, "ramped")] {
        let mut rng = Rng::new(51);
        let mut pings = vec![];
        let mut truth = vec![];
        for _ in 0..n {
            let r = rng.uniform_in(30.0, 280.0);
            let az = rng.uniform_in(-PI, PI);
            let (mut p, mut t) =
                geometric_paths([r * az.sin(), r * az.cos(), -5.0], 30.0, 0.0, 0.0, 0.5);
            let level = p[0][0].amp;
            let dropped = rng.chance(0.4);
            if dropped {
                p = Default::default();
                t = [None; 3];
            }
            let mut bursts = vec![];
            let count = if dropped {
                1 + (rng.uniform() * 2.0) as usize
            } else {
                usize::from(rng.chance(0.5))
            };
            for _ in 0..count {
                let dur = if rng.chance(0.5) {
                    rng.uniform_in(0.2e-3, 0.6e-3)
                } else {
                    rng.uniform_in(2e-3, 10e-3)
                };
                let start = if dropped {
                    rng.uniform_in(0.0, 0.185)
                } else {
                    (r / C - rng.uniform_in(2e-3, 30e-3) - dur).max(0.0)
                };
                let f = 10_000.0 * rng.uniform_in(0.97, 1.03);
                let dirn = rng.uniform_in(-PI, PI);
                let extra = [0, 1, 2].map(|ch| 0.2e-3 * (dirn + ch as f64 * 2.0 * PI / 3.0).cos());
                bursts.push((start, dur, f, level * rng.uniform_in(0.5, 2.0), extra));
            }
            pings.push(Ping { paths: p, bursts });
            truth.push(t);
        }
        // 20 dB at the ping's level at 100 m.
        let noise = 0.05 / (2.0f64 * 100.0).sqrt();
        let st = scenario_row(
            &format!("dropped + bursts, {label}"),
            &plain(wf, noise),
            &pings,
            &truth,
            52,
            f64::NAN,
        );
        if st.invented > 0 || st.outliers > 0 {
            failures.push(format!(
                "dropped + bursts {label}: {} invented, {} outliers",
                st.invented, st.outliers
            ));
        }
    }

    // No ping at all, 1000 windows (200 s): white noise, then harbour noise
    // (ship noise and 40 shrimp clicks/s, as in the harbour row). Every fix
    // is invented; the three-channel combined scan runs in every window.
    for (label, clicks_per_s, ship_rms) in [("white", 0.0, 0.0), ("harbour", 40.0, 0.02)] {
        for (wf, wl) in [(rect, "rect"), (ramped, "ramped")] {
            let windows = 1000;
            let pings = vec![Ping::default(); windows];
            let truth = vec![[None; 3]; windows];
            let sc = Scenario {
                wf,
                noise_rms: 0.004,
                clicks_per_s,
                click_peak: [0.05, 0.8],
                ship_rms,
                gain: 1.0,
                int16: false,
            };
            let st = scenario_row(
                &format!("noise only, {label}, {wl} (1000 w.)"),
                &sc,
                &pings,
                &truth,
                71 + clicks_per_s as u64,
                f64::NAN,
            );
            if st.invented > 0 {
                failures.push(format!(
                    "noise only {label} {wl}: {} invented fixes in {windows} windows",
                    st.invented
                ));
            }
        }
    }

    // Clipped int16: the ping peaks at 2 × full scale, 30 dB SNR.
    for (wf, label) in [(rect, "rect"), (ramped, "ramped")] {
        let mut rng = Rng::new(61);
        let (pings, truth) = white_pings(n, 2.0, &mut rng);
        let sc = Scenario {
            wf,
            noise_rms: 2.0 / (2.0f64 * 1000.0).sqrt(),
            clicks_per_s: 0.0,
            click_peak: [0.0; 2],
            ship_rms: 0.0,
            gain: 1.0,
            int16: true,
        };
        let bound = if label == "ramped" {
            crb::clipped_range_std_m(&wf, FS, 30.0, 2.0, 0.9999, C)
        } else {
            f64::INFINITY
        };
        let st = scenario_row(
            &format!("clipped int16 (2× FS), {label}"),
            &sc,
            &pings,
            &truth,
            62,
            bound,
        );
        let over = if label == "ramped" {
            st.rmse() > 1.2 * bound
        } else {
            st.max() > 1.5 * C / FS
        };
        if over || st.rate() < 1.0 {
            failures.push(format!(
                "clipped {label}: max {:.2} cm, detection {:.1} %",
                st.max() * 100.0,
                st.rate() * 100.0
            ));
        }
    }
}
