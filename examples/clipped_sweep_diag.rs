//! Where the sweep's clipped class loses against the censored-data bound
//! (issue 8 items 5 and 7): every clipped scenario of a sweep with its
//! RMSE over its bound (`crb::clipped_range_std_m`), its mean error (bias)
//! over the bound, and the pooled RMSE/CRB by peak over full scale, SNR,
//! pulse shape, sample rate and UUV speed, and without the worst draws.
//!
//! ```sh
//! cargo run --profile fastrel --example clipped_sweep_diag -- --scenarios 2000 --seed 1
//! ```

use tracking_buoy::synth::sweep::{run_parallel, PulseShape, ScenarioScore, SweepScenario};

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    match args.iter().position(|a| a == name) {
        None => default,
        Some(i) => match args.get(i + 1).map(|v| v.parse()) {
            Some(Ok(v)) => v,
            _ => {
                eprintln!("clipped_sweep_diag: {name} needs a value");
                std::process::exit(2);
            }
        },
    }
}

/// Pooled RMS of error/CRB over the fixes of `rows` (finite bounds only),
/// the mean of error/CRB and the number of fixes.
fn pooled<'a>(rows: impl Iterator<Item = &'a (SweepScenario, ScenarioScore)>) -> (f64, f64, usize) {
    let (mut sq, mut sum, mut n) = (0.0, 0.0, 0usize);
    for (_, s) in rows {
        if s.crb_m.is_finite() {
            for e in &s.errors_m {
                let z = e / s.crb_m;
                sq += z * z;
                sum += z;
                n += 1;
            }
        }
    }
    let d = n.max(1) as f64;
    ((sq / d).sqrt(), sum / d, n)
}

fn line<'a>(label: &str, rows: impl Iterator<Item = &'a (SweepScenario, ScenarioScore)>) {
    let v: Vec<_> = rows.collect();
    let (r, m, n) = pooled(v.iter().copied());
    println!(
        "| {label:<22} | {:>5} | {n:>6} | {r:>8.2} | {m:>+9.2} |",
        v.iter().filter(|x| x.1.crb_m.is_finite()).count()
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = arg(&args, "--seed", 1);
    let n: u64 = arg(&args, "--scenarios", 2000);
    let seconds: f64 = arg(&args, "--seconds", 2.0);
    let indices: Vec<u64> = (0..n).filter(|i| i % 5 == 4).collect();
    let rows = match run_parallel(seed, &indices, seconds) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("clipped_sweep_diag: {e}");
            std::process::exit(1);
        }
    };
    let mut per: Vec<(f64, f64, &(SweepScenario, ScenarioScore))> = rows
        .iter()
        .filter(|r| r.1.crb_m.is_finite() && !r.1.errors_m.is_empty())
        .map(|r| {
            let (ratio, bias, _) = pooled(std::iter::once(r));
            (ratio, bias, r)
        })
        .collect();
    per.sort_by(|a, b| b.0.total_cmp(&a.0));
    println!("Per scenario (shaped pulses, worst RMSE/CRB first):");
    println!("| index | RMSE/CRB | mean/CRB | CRB cm | max cm | fixes | draw |");
    println!("|---|---|---|---|---|---|---|");
    for (ratio, bias, (sc, s)) in per.iter().take(25) {
        println!(
            "| {} | {ratio:.2} | {bias:+.2} | {:.3} | {:.2} | {} | {} |",
            sc.index,
            s.crb_m * 100.0,
            s.max_abs_m() * 100.0,
            s.errors_m.len(),
            sc.describe()
        );
    }
    println!();
    println!("| subset                 | scen. |  fixes | RMSE/CRB | mean/CRB |");
    println!("|---|---|---|---|---|");
    line("all shaped", rows.iter());
    for k in [1usize, 5, 10, 20] {
        let drop: Vec<u64> = per.iter().take(k).map(|p| (p.2).0.index).collect();
        line(
            &format!("without worst {k}"),
            rows.iter().filter(|r| !drop.contains(&r.0.index)),
        );
    }
    for (lo, hi) in [(1.0, 1.5), (1.5, 2.0), (2.0, 3.0), (3.0, 4.0)] {
        line(
            &format!("peak {lo}-{hi} FS"),
            rows.iter()
                .filter(|r| r.0.peak_fs >= lo && r.0.peak_fs < hi),
        );
    }
    for (lo, hi) in [(15.0, 20.0), (20.0, 25.0), (25.0, 30.0)] {
        line(
            &format!("SNR {lo}-{hi} dB"),
            rows.iter().filter(|r| r.0.snr_db >= lo && r.0.snr_db < hi),
        );
    }
    line(
        "cosine edges",
        rows.iter()
            .filter(|r| matches!(r.0.shape, PulseShape::Cosine { .. })),
    );
    for (lo, hi) in [(25e-6, 100e-6), (100e-6, 200e-6), (200e-6, 300e-6)] {
        line(
            &format!("cosine {:.0}-{:.0} us", lo * 1e6, hi * 1e6),
            rows.iter().filter(|r| {
                matches!(r.0.shape, PulseShape::Cosine { edge_s } if edge_s >= lo && edge_s < hi)
            }),
        );
    }
    line(
        "resonator",
        rows.iter()
            .filter(|r| matches!(r.0.shape, PulseShape::Resonator { .. })),
    );
    for (lo, hi) in [(3.0, 7.0), (7.0, 11.0), (11.0, 15.0)] {
        line(
            &format!("resonator Q {lo}-{hi}"),
            rows.iter()
                .filter(|r| matches!(r.0.shape, PulseShape::Resonator { q } if q >= lo && q < hi)),
        );
    }
    for fs in [40e3, 48e3, 96e3] {
        line(
            &format!("{:.0} kHz", fs / 1e3),
            rows.iter().filter(|r| r.0.config.sample_rate_hz == fs),
        );
    }
    for (lo, hi) in [(0.0, 0.5), (0.5, 1.0), (1.0, 1.5), (1.5, 2.01)] {
        line(
            &format!("speed {lo}-{hi} m/s"),
            rows.iter()
                .filter(|r| r.0.speed_m_per_s >= lo && r.0.speed_m_per_s < hi),
        );
    }
}
