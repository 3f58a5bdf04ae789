//! The randomized scenario sweep (issue 8 item 8): `N` scenarios drawn from
//! seed `S` out of the stated physical ranges (`tracking_buoy::synth::sweep`),
//! each a short synthesized capture with exact truth, run through the
//! ranging core and scored. Prints per class RMSE, RMSE/CRB, p95, max,
//! detection, false fixes and invented fixes; the same per sample rate and
//! pulse shape; and the worst 10 scenarios with the command that reproduces
//! each.
//!
//! ```sh
//! cargo run --profile fastrel --example sweep -- --scenarios 2000 --seed 1
//! cargo run --profile fastrel --example sweep -- --seed 1 --index 17   # one scenario, every fix
//! ```
//! `--class shallow` keeps only that class's scenarios among the first
//! `--scenarios` (so the worst 10 are that class's);
//! `--delays stated|outside` keeps, after the run, only the scenarios whose
//! echo delays are (or are not) in issue 8 item 2's stated ranges, so the
//! worst 10 are those of the stated ranges (every table counts the kept ones);
//! `--seconds` (default 2 = 10 pings) sets each capture's length,
//! `--threads` rayon's pool size (default: all cores), `--scores FILE`
//! writes one CSV row per scenario (index, class, emitted and detected
//! channel-pings, false and invented fixes, max error, false triples) to compare two
//! builds scenario by scenario.

use std::io::Write;
use tracking_buoy::synth::sweep::{
    p95_against_bound, run_parallel, run_scenario, summarize, worst_first, ClassSummary,
    PulseShape, ScenarioScore, SweepClass, SweepScenario, CLASSES,
};

/// `println!` that ends the program quietly when stdout is closed (the
/// table piped into `head`), instead of panicking on the broken pipe.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write as _;
        if writeln!(std::io::stdout(), $($t)*).is_err() {
            std::process::exit(0);
        }
    }};
}

fn arg<T: std::str::FromStr>(args: &[String], name: &str) -> Option<T> {
    let i = args.iter().position(|a| a == name)?;
    match args.get(i + 1).map(|v| v.parse()) {
        Some(Ok(v)) => Some(v),
        _ => {
            eprintln!("sweep: {name} needs a value");
            std::process::exit(2);
        }
    }
}

fn header() {
    out!(
        "| {:<17} | {:>5} | {:>6} | {:>7} | {:>8} | {:>7} | {:>7} | {:>8} | {:>5} | {:>9} |",
        "class",
        "scen.",
        "fixes",
        "RMSE cm",
        "RMSE/CRB",
        "p95 cm",
        "max cm",
        "detected",
        "false",
        "invented"
    );
    out!(
        "|{:-<19}|{:-<7}|{:-<8}|{:-<9}|{:-<10}|{:-<9}|{:-<9}|{:-<10}|{:-<7}|{:-<11}|",
        "",
        "",
        "",
        "",
        "",
        "",
        "",
        "",
        "",
        ""
    );
}

fn row(name: &str, s: &ClassSummary) {
    let ratio = if s.rmse_over_crb.is_finite() {
        format!("{:.4}", s.rmse_over_crb)
    } else {
        "-".into()
    };
    out!(
        "| {:<17} | {:>5} | {:>6} | {:>7.2} | {:>8} | {:>7.2} | {:>7.2} | {:>7.1}% | {:>5} | {:>3} / {:<5} |",
        name,
        s.scenarios,
        s.fixes,
        s.rmse_m * 100.0,
        ratio,
        s.p95_m * 100.0,
        s.max_m * 100.0,
        s.detection * 100.0,
        s.false_fixes,
        s.invented,
        s.silent
    );
}

fn one(seed: u64, index: u64, seconds: f64) {
    let sc = SweepScenario::draw(seed, index);
    out!("scenario {index} of seed {seed}: {}", sc.describe());
    match run_scenario(&sc, seconds) {
        Ok(s) => {
            out!(
                "CRB {:.3} cm; {} of {} channel-pings detected, {} false, {} invented in {} silent",
                s.crb_m * 100.0,
                s.detected,
                s.expected,
                s.false_fixes,
                s.invented,
                s.silent
            );
            let ms =
                |d: Option<f64>| d.map_or("none".to_string(), |d| format!("{:.3} ms", d * 1e3));
            out!(
                "channel A, first ping: surface echo {} and bottom echo {} behind the direct path",
                ms(s.surface_delay_s),
                ms(s.bottom_delay_s)
            );
            for (e, (ping, ch)) in s.errors_m.iter().zip(&s.fix_at) {
                out!("ping {ping:3} channel {ch}: error {:+.2} cm", e * 100.0);
            }
        }
        Err(e) => {
            eprintln!("sweep: {e}");
            std::process::exit(1);
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seed: u64 = arg(&args, "--seed").unwrap_or(1);
    let seconds: f64 = arg(&args, "--seconds").unwrap_or(2.0);
    if let Some(index) = arg::<u64>(&args, "--index") {
        one(seed, index, seconds);
        return;
    }
    let n: u64 = arg(&args, "--scenarios").unwrap_or(500);
    if let Some(t) = arg::<usize>(&args, "--threads") {
        rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build_global()
            .expect("thread pool");
    }
    // `--class NAME`: only that class's scenarios (indices `i` with
    // `CLASSES[i % 5]` = NAME among the first `n`), so its worst 10 list.
    let class: Option<String> = arg(&args, "--class");
    if let Some(c) = &class {
        if !CLASSES.iter().any(|k| k.name() == c) {
            eprintln!("sweep: --class must be one of open, shallow, overhead, harbour, clipped");
            std::process::exit(2);
        }
    }
    let delays: Option<bool> = match arg::<String>(&args, "--delays").as_deref() {
        None => None,
        Some("stated") => Some(true),
        Some("outside") => Some(false),
        Some(_) => {
            eprintln!("sweep: --delays must be stated or outside");
            std::process::exit(2);
        }
    };
    // `--scores FILE`: one CSV row per scenario, to compare two builds
    // scenario by scenario (`join` on the index). Created before the run,
    // so a path that cannot be written fails at once.
    let scores = arg::<String>(&args, "--scores").map(|path| match std::fs::File::create(&path) {
        Ok(f) => (path, f),
        Err(e) => {
            eprintln!("sweep: {path}: {e}");
            std::process::exit(1);
        }
    });
    let indices: Vec<u64> = (0..n)
        .filter(|&i| match class.as_deref() {
            Some(c) => CLASSES[(i % CLASSES.len() as u64) as usize].name() == c,
            None => true,
        })
        .collect();
    let t0 = std::time::Instant::now();
    let mut rows: Vec<(SweepScenario, ScenarioScore)> = match run_parallel(seed, &indices, seconds)
    {
        Ok(r) => r,
        Err(e) => {
            eprintln!("sweep: {e}");
            std::process::exit(1);
        }
    };
    if let Some(keep) = delays {
        rows.retain(|r| r.1.in_stated_echo_ranges() == keep);
    }
    out!(
        "{n} scenarios of seed {seed}, {seconds} s each ({:.0} s of capture), in {:.1} s wall\n",
        n as f64 * seconds,
        t0.elapsed().as_secs_f64()
    );
    header();
    for class in CLASSES {
        if rows.iter().any(|r| r.0.class == class) {
            row(
                class.name(),
                &summarize(rows.iter().filter(|r| r.0.class == class)),
            );
        }
    }
    row("all", &summarize(rows.iter()));
    // Issue 8 item 2 states the surface echo 0.05–0.6 ms and the bottom echo
    // 2–15 ms behind the direct path; the drawn geometry also gives shorter
    // delays (a UUV up to 1 m above the bottom, or 40–120 m away: a bottom
    // echo overlapping the pulse, a surface echo under 2 samples that
    // cancels it into its derivative). Split, so each goal is judged on the
    // stated ranges and the rest is reported beside it.
    out!();
    header();
    for class in [SweepClass::Shallow, SweepClass::Harbour] {
        for (label, keep) in [("stated", true), ("outside", false)] {
            let sel: Vec<_> = rows
                .iter()
                .filter(|r| r.0.class == class && r.1.in_stated_echo_ranges() == keep)
                .cloned()
                .collect();
            if !sel.is_empty() {
                row(&format!("{} {label}", class.name()), &summarize(sel.iter()));
            }
        }
    }
    out!();
    header();
    for fs in tracking_buoy::synth::sweep::space::SAMPLE_RATES_HZ {
        row(
            &format!("{:.0} kHz", fs / 1e3),
            &summarize(rows.iter().filter(|r| r.0.config.sample_rate_hz == fs)),
        );
    }
    row(
        "rect pulse",
        &summarize(rows.iter().filter(|r| r.0.shape == PulseShape::Rect)),
    );
    row(
        "cosine edges",
        &summarize(
            rows.iter()
                .filter(|r| matches!(r.0.shape, PulseShape::Cosine { .. })),
        ),
    );
    row(
        "resonator",
        &summarize(
            rows.iter()
                .filter(|r| matches!(r.0.shape, PulseShape::Resonator { .. })),
        ),
    );
    // The p95 each class reaches against the one its bound allows (issue 8
    // states p95 ≤ 3 cm for shallow, overhead and harbour): over the fixes
    // of the shaped pulses, whose bound is finite.
    out!();
    out!("p95 against the bound (shaped pulses; an unbiased estimator at each scenario's CRB):");
    out!(
        "| {:<17} | {:>6} | {:>9} | {:>13} |",
        "class",
        "fixes",
        "p95 cm",
        "at bound cm"
    );
    out!("|{:-<19}|{:-<8}|{:-<11}|{:-<15}|", "", "", "", "");
    let bound_row = |name: &str, sel: &[&(SweepScenario, ScenarioScore)]| {
        if let Some(b) = p95_against_bound(sel.iter().copied()) {
            out!(
                "| {:<17} | {:>6} | {:>9.2} | {:>13.2} |",
                name,
                b.fixes,
                b.p95_m * 100.0,
                b.p95_at_bound_m * 100.0
            );
        }
    };
    for class in CLASSES {
        let sel: Vec<_> = rows.iter().filter(|r| r.0.class == class).collect();
        bound_row(class.name(), &sel);
        if matches!(class, SweepClass::Shallow | SweepClass::Harbour) {
            for (label, keep) in [("stated", true), ("outside", false)] {
                let part: Vec<_> = sel
                    .iter()
                    .copied()
                    .filter(|r| r.1.in_stated_echo_ranges() == keep)
                    .collect();
                bound_row(&format!("{} {label}", class.name()), &part);
            }
        }
    }
    // What reaches geolocation: the emitted pings whose three ranges pass
    // the eq. (1)–(3) check, and of them those with a range > 0.5 m off.
    out!();
    out!("Triples that pass the eq. (1)-(3) check (what a pipeline turns into fixes):");
    out!(
        "| {:<17} | {:>8} | {:>16} |",
        "class",
        "triples",
        "a range > 0.5 m"
    );
    out!("|{:-<19}|{:-<10}|{:-<18}|", "", "", "");
    let triple_row =
        |name: &str, sel: &mut dyn Iterator<Item = &(SweepScenario, ScenarioScore)>| {
            let s = summarize(sel);
            out!(
                "| {:<17} | {:>8} | {:>16} |",
                name,
                s.checked_triples,
                s.false_triples
            );
        };
    for class in CLASSES {
        triple_row(
            class.name(),
            &mut rows.iter().filter(|r| r.0.class == class),
        );
    }
    triple_row("all", &mut rows.iter());
    if let Some((path, file)) = scores {
        if let Err(e) = write_scores(file, &rows) {
            eprintln!("sweep: {path}: {e}");
            std::process::exit(1);
        }
    }
    out!();
    out!("Worst 10 (false + invented fixes, then misses, then max error):");
    worst_first(&mut rows);
    for (sc, s) in rows.iter().take(10) {
        out!(
            "  max {:6.2} cm, {}/{} detected, {} false, {} invented: {}\n    {}",
            s.max_abs_m() * 100.0,
            s.detected,
            s.expected,
            s.false_fixes,
            s.invented,
            sc.describe(),
            sc.command()
        );
    }
}

/// Writes one CSV row per scenario of `rows` to `file`: index, class,
/// channel-pings emitted and detected, false and invented fixes, max error,
/// triples passing the eq. (1)–(3) check with a range > 0.5 m off.
fn write_scores(
    file: std::fs::File,
    rows: &[(SweepScenario, ScenarioScore)],
) -> std::io::Result<()> {
    let mut f = std::io::BufWriter::new(file);
    writeln!(
        f,
        "index,class,expected,detected,false,invented,max_cm,false_triples"
    )?;
    let mut sorted: Vec<_> = rows.iter().collect();
    sorted.sort_by_key(|r| r.0.index);
    for (sc, s) in sorted {
        writeln!(
            f,
            "{},{},{},{},{},{},{:.2},{}",
            sc.index,
            sc.class.name(),
            s.expected,
            s.detected,
            s.false_fixes,
            s.invented,
            s.max_abs_m() * 100.0,
            s.false_triples
        )?;
    }
    f.flush()
}
