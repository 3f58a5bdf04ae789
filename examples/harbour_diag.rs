//! Harbour-class ablation (issue 8 item 4 diagnosis): the sweep's harbour
//! draws of one seed, each run as drawn and with one part of its noise or
//! propagation removed, so the share of misses and false fixes each part
//! causes is measured rather than guessed.
//!
//! ```sh
//! cargo run --profile fastrel --example harbour_diag -- --scenarios 250 --seed 2026
//! ```
//! Variants: `as drawn`; `no ship` (ship noise off); `no shrimp`;
//! `no echoes` (surface and bottom off); `white only` (all three off);
//! `shrimp only` (ship and echoes off); `ship only` (shrimp and echoes off).
//! `--drawn` runs the first only; `--verbose` prints every scenario.
//!
//! Other modes:
//! - `--highpass LO [--to HI]`: the whole capture through a zero-phase FFT
//!   high-pass (0 below LO Hz, raised cosine to 1 at HI) before the core
//!   (the offline check of the in-band front end; `--highpass 0` = none);
//!   with `--class NAME`, `--index I`, `--fe-off` (core's front end off),
//!   `--ship-only`; prints detection, false fixes, p95, RMSE/CRB and every
//!   fix in a noise-only window.
//! - `--speed SECONDS`: the core's throughput with the front end off and on
//!   (scenarios 0 and 3 of `--seed`, best of 3).

use tracking_buoy::synth::config::Multipath;
use tracking_buoy::synth::sweep::{run_scenario, SweepClass, SweepScenario, FALSE_FIX_M};

fn arg<T: std::str::FromStr>(args: &[String], name: &str) -> Option<T> {
    let i = args.iter().position(|a| a == name)?;
    args.get(i + 1).and_then(|v| v.parse().ok())
}

type Variant = (&'static str, fn(&mut SweepScenario));

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = arg(&args, "--seed").unwrap_or(2026);
    let n: u64 = arg(&args, "--scenarios").unwrap_or(250);
    let seconds: f64 = arg(&args, "--seconds").unwrap_or(2.0);
    let verbose = args.iter().any(|a| a == "--verbose");
    if let Some(secs) = arg::<f64>(&args, "--speed") {
        speed(seed, secs);
        return;
    }
    if let Some(lo) = arg::<f64>(&args, "--highpass") {
        let hi: f64 = arg(&args, "--to").unwrap_or(2.0 * lo);
        let ship_only = args.iter().any(|a| a == "--ship-only");
        let (mut e, mut d, mut f) = (0, 0, 0);
        let mut errs = Vec::new();
        let fe = !args.iter().any(|a| a == "--fe-off");
        let class: String = arg(&args, "--class").unwrap_or("harbour".into());
        let mut ratio = Vec::new();
        let only: Option<u64> = arg(&args, "--index");
        for i in (0..n).filter(|&i| {
            SweepScenario::draw(seed, i).class.name() == class && only.map_or(true, |o| o == i)
        }) {
            let mut sc = SweepScenario::draw(seed, i);
            if ship_only {
                sc.config.shrimp = None;
                sc.config.multipath = Multipath::NONE;
            }
            let (a, b, c, er, crb) = run_filtered(&sc, seconds, lo, hi, fe);
            if crb.is_finite() {
                ratio.extend(er.iter().map(|e| e / crb));
            }
            if verbose {
                println!("  #{i}: {b}/{a} detected, {c} false: {}", sc.describe());
            }
            e += a;
            d += b;
            f += c;
            errs.extend(er);
        }
        errs.sort_by(f64::total_cmp);
        let p95 = errs
            .get(((errs.len() as f64 * 0.95).ceil() as usize).saturating_sub(1))
            .copied()
            .unwrap_or(0.0);
        let rr = (ratio.iter().map(|r| r * r).sum::<f64>() / ratio.len().max(1) as f64).sqrt();
        println!("{class}, high-pass {lo}-{hi} Hz, front end {fe}: {d}/{e} = {:.1} % detected, {f} false, p95 {:.2} cm, RMSE/CRB {rr:.2}", 100.0 * d as f64 / e as f64, p95 * 100.0);
        return;
    }
    let only_drawn = args.iter().any(|a| a == "--drawn");
    let variants: [Variant; 7] = [
        ("as drawn", |_| {}),
        ("no ship", |s| s.config.ship = None),
        ("no shrimp", |s| s.config.shrimp = None),
        ("no echoes", |s| s.config.multipath = Multipath::NONE),
        ("white only", |s| {
            s.config.ship = None;
            s.config.shrimp = None;
            s.config.multipath = Multipath::NONE;
        }),
        ("shrimp only", |s| {
            s.config.ship = None;
            s.config.multipath = Multipath::NONE;
        }),
        ("ship only", |s| {
            s.config.shrimp = None;
            s.config.multipath = Multipath::NONE;
        }),
    ];
    let indices: Vec<u64> = (0..n)
        .filter(|&i| SweepScenario::draw(seed, i).class == SweepClass::Harbour)
        .collect();
    println!(
        "{} harbour scenarios of seed {seed} (first {n}), {seconds} s each",
        indices.len()
    );
    println!("| variant | fixes | detected | false (> {FALSE_FIX_M} m) | p95 cm | invented |");
    println!("|---|---|---|---|---|---|");
    for (name, modify) in variants.into_iter().take(if only_drawn { 1 } else { 7 }) {
        let (mut det, mut exp, mut false_fixes, mut inv) = (0, 0, 0, 0);
        let mut errs: Vec<f64> = Vec::new();
        for &i in &indices {
            let mut sc = SweepScenario::draw(seed, i);
            modify(&mut sc);
            match run_scenario(&sc, seconds) {
                Ok(s) => {
                    det += s.detected;
                    exp += s.expected;
                    false_fixes += s.false_fixes;
                    inv += s.invented;
                    errs.extend(s.errors_m.iter().map(|e| e.abs()));
                    if verbose {
                        println!(
                            "  {name:11} #{i:4}: {}/{} detected, {} false, {} invented: {}",
                            s.detected,
                            s.expected,
                            s.false_fixes,
                            s.invented,
                            sc.describe()
                        );
                    }
                }
                Err(e) => {
                    eprintln!("harbour_diag: {e}");
                    std::process::exit(1);
                }
            }
        }
        errs.sort_by(f64::total_cmp);
        let p95 = errs
            .get(((errs.len() as f64 * 0.95).ceil() as usize).saturating_sub(1))
            .copied()
            .unwrap_or(0.0);
        println!(
            "| {name} | {} | {:.1} % | {false_fixes} | {:.2} | {inv} |",
            errs.len(),
            100.0 * det as f64 / exp.max(1) as f64,
            p95 * 100.0
        );
    }
}

/// Offline experiment: the whole capture through a zero-phase FFT
/// high-pass (0 below `lo_hz`, raised-cosine to 1 at `hi_hz`) before the
/// core, scored as `run_scenario` scores.
pub fn run_filtered(
    sc: &SweepScenario,
    seconds: f64,
    lo_hz: f64,
    hi_hz: f64,
    fe: bool,
) -> (usize, usize, usize, Vec<f64>, f64) {
    use tracking_buoy::ranging::RangingCore;
    use tracking_buoy::synth::{frames_for, CaptureSynth};
    let cfg = sc.config;
    let fs = cfg.sample_rate_hz;
    let mut synth = CaptureSynth::new(cfg).unwrap();
    let total = frames_for(seconds, fs) as usize;
    let mut x = [vec![0f32; total], vec![0f32; total], vec![0f32; total]];
    let mut truths = Vec::new();
    {
        let [a, b, c] = &mut x;
        synth.render(a, b, c, &mut |t| truths.push(*t)).unwrap();
    }
    if lo_hz > 0.0 {
        let mut planner = realfft::RealFftPlanner::<f64>::new();
        let fwd = planner.plan_fft_forward(total);
        let inv = planner.plan_fft_inverse(total);
        for ch in x.iter_mut() {
            let mut buf: Vec<f64> = ch.iter().map(|&v| v as f64).collect();
            let mut spec = fwd.make_output_vec();
            fwd.process(&mut buf, &mut spec).unwrap();
            for (k, s) in spec.iter_mut().enumerate() {
                let f = k as f64 * fs / total as f64;
                let g = if f <= lo_hz {
                    0.0
                } else if f >= hi_hz {
                    1.0
                } else {
                    0.5 - 0.5 * (std::f64::consts::PI * (f - lo_hz) / (hi_hz - lo_hz)).cos()
                };
                *s *= g / total as f64;
            }
            inv.process(&mut spec, &mut buf).unwrap();
            for (o, v) in ch.iter_mut().zip(&buf) {
                *o = *v as f32;
            }
        }
    }
    let mut rc = cfg.ranging_config();
    rc.detection.in_band_front_end = fe;
    let mut core = RangingCore::new(rc).unwrap();
    let mut recs = Vec::new();
    core.push_planar_f32(&x[0], &x[1], &x[2], &mut |r| recs.push(*r))
        .unwrap();
    let (mut exp, mut det, mut fal) = (0, 0, 0);
    let mut errs = Vec::new();
    for r in &recs {
        let Some(t) = truths.iter().find(|t| t.ping == r.ping) else {
            continue;
        };
        if !t.emitted {
            for (ch, a) in r.channels.iter().enumerate() {
                if let Some(a) = a {
                    println!("    invented: ping {} channel {ch}: range {:.2} m, snr {:.1} dB, quality {:?}", r.ping, a.range_m, a.snr_db, a.quality);
                }
            }
            continue;
        }
        for (ch, a) in r.channels.iter().enumerate() {
            exp += 1;
            if let Some(a) = a {
                det += 1;
                let e = a.range_m - t.channels[ch].range_m;
                fal += usize::from(e.abs() > FALSE_FIX_M);
                errs.push(e.abs());
            }
        }
    }
    let crb = truths.first().map_or(f64::INFINITY, |t| sc.crb_m(t));
    (exp, det, fal, errs, crb)
}

/// Core throughput with the front end on and off: scenario `seed`/`index 0`
/// (open water) rendered for `secs` s at each rate, pushed in 4096-frame
/// blocks, best of 3, as multiples of real time.
fn speed(seed: u64, secs: f64) {
    use tracking_buoy::ranging::RangingCore;
    use tracking_buoy::synth::{frames_for, CaptureSynth};
    for index in [0u64, 3] {
        let sc = SweepScenario::draw(seed, index);
        let cfg = sc.config;
        let total = frames_for(secs, cfg.sample_rate_hz) as usize;
        let mut x = [vec![0f32; total], vec![0f32; total], vec![0f32; total]];
        {
            let mut synth = CaptureSynth::new(cfg).unwrap();
            let [a, b, c] = &mut x;
            synth.render(a, b, c, &mut |_| {}).unwrap();
        }
        for fe in [false, true] {
            let mut rc = cfg.ranging_config();
            rc.detection.in_band_front_end = fe;
            let mut best = f64::INFINITY;
            for _ in 0..3 {
                let mut core = RangingCore::new(rc).unwrap();
                let t0 = std::time::Instant::now();
                let mut n = 0;
                for at in (0..total).step_by(4096) {
                    let e = (at + 4096).min(total);
                    core.push_planar_f32(&x[0][at..e], &x[1][at..e], &x[2][at..e], &mut |_| n += 1)
                        .unwrap();
                }
                best = best.min(t0.elapsed().as_secs_f64());
            }
            println!(
                "{}: front end {fe}: {:.0}x real time",
                sc.describe(),
                secs / best
            );
        }
    }
}
