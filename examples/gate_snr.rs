//! Track-gated detection against SNR (issue 8 item 6): the capture of
//! `tracking_buoy::synth::gate_trial` (UUV moving at 1.5 m/s about 45 m
//! away, 2 ms 10 kHz pulse, 2 s of acquisition at 10 dB, then the SNR under
//! test), with and without the gate. Prints detection (share of emitted
//! channel-pings), fixes further than 0.5 m from the truth and the RMSE of
//! the rest per SNR, beside the bound on any per-ping detector at the
//! gate's false-alarm probability (one told each arrival's lag,
//! `gate_trial::known_lag`); then noise-only windows (the beacon silent on half the
//! pings of a −6 dB track) and the false fixes in them; writes the plot
//! `docs/figures/gate_detection.png`.
//!
//! ```sh
//! cargo run --profile fastrel --example gate_snr -- --seeds 6 --seconds 20 --silent-windows 10000
//! ```
//! Exit 1 when a goal is missed (−6 dB ≥ 95 %, −9 dB ≥ 60 % with the gate;
//! at most 1 false fix per 10 000 gated noise-only windows).

use rayon::prelude::*;
use std::path::Path;
use tracking_buoy::ranging::gate::GateConfig;
use tracking_buoy::sim::plot::{draw_chart, Chart, Legend, Series, Style};
use tracking_buoy::synth::gate_trial::{known_lag, run, GateScore, KnownLagScore};

fn arg<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> T {
    match args.iter().position(|a| a == name) {
        None => default,
        Some(i) => match args.get(i + 1).map(|v| v.parse()) {
            Some(Ok(v)) => v,
            _ => {
                eprintln!("gate_snr: {name} needs a value");
                std::process::exit(2);
            }
        },
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seeds: u64 = arg(&args, "--seeds", 6);
    let seconds: f64 = arg(&args, "--seconds", 20.0);
    let silent_target: usize = arg(&args, "--silent-windows", 10_000);
    let threads: usize = arg(&args, "--threads", 2);
    let out: String = arg(
        &args,
        "--plot",
        "docs/figures/gate_detection.png".to_string(),
    );
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build_global()?;

    let snrs: Vec<f64> = (0..=8).map(|i| -12.0 + 1.5 * i as f64).collect();
    let jobs: Vec<(f64, u64, bool)> = snrs
        .iter()
        .flat_map(|&s| (0..seeds).flat_map(move |k| [(s, k, false), (s, k, true)]))
        .collect();
    let t0 = std::time::Instant::now();
    let scores: Vec<((f64, u64, bool), GateScore)> = jobs
        .par_iter()
        .map(|&(s, k, g)| run(1000 + k, s, seconds, 0.0, g).map(|r| ((s, k, g), r)))
        .collect::<Result<_, _>>()?;
    println!(
        "gate_snr: {} seeds x {seconds} s per SNR (after 2 s at 10 dB), 2 ms pulse, UUV 1.5 m/s at ~45 m ({:.1} s)",
        seeds,
        t0.elapsed().as_secs_f64()
    );
    // The bound on any per-ping detector at the gate's false-alarm
    // probability: told each arrival's lag (`gate_trial::known_lag`).
    let pfa = GateConfig::default().false_alarm_per_ping;
    let bound_jobs: Vec<(f64, u64)> = snrs
        .iter()
        .flat_map(|&s| (0..seeds).map(move |k| (s, k)))
        .collect();
    // ... and at the goal's own rate (1 false fix per 10 000 windows).
    const GOAL_PFA: f64 = 1e-4;
    let bounds: Vec<((f64, u64), [KnownLagScore; 2])> = bound_jobs
        .par_iter()
        .map(|&(s, k)| {
            let sums = known_lag(1000 + k, s, seconds)?;
            Ok(((s, k), [sums.score(pfa), sums.score(GOAL_PFA)]))
        })
        .collect::<Result<_, tracking_buoy::synth::gate_trial::GateTrialError>>()?;
    let bound_at = |snr: f64, i: usize| {
        let mut t = KnownLagScore::default();
        for (_, b) in bounds.iter().filter(|((s, _), _)| *s == snr) {
            t.add(&b[i]);
        }
        t
    };
    println!("| SNR dB | detected, no gate | with gate | known lag at {pfa:.0e} / at {GOAL_PFA:.0e} (bound, pings) | >0.5 m off, no gate / gate | RMSE cm, no gate / gate | gated windows |");
    println!("|---|---|---|---|---|---|---|");
    let (mut off_pts, mut on_pts, mut bound_pts) = (Vec::new(), Vec::new(), Vec::new());
    let at = |snr: f64, gate: bool| {
        let mut t = GateScore::default();
        for (_, s) in scores
            .iter()
            .filter(|((s, _, g), _)| *s == snr && *g == gate)
        {
            t.add(s);
        }
        t
    };
    let mut goals_met = true;
    for &s in &snrs {
        let (a, b, o, g) = (at(s, false), at(s, true), bound_at(s, 0), bound_at(s, 1));
        println!(
            "| {s:.1} | {:.1} % ({}/{}) | {:.1} % ({}/{}) | {:.1} % / {:.1} % ({}) | {} / {} | {:.1} / {:.1} | {} |",
            100.0 * a.detection(),
            a.detected,
            a.expected,
            100.0 * b.detection(),
            b.detected,
            b.expected,
            100.0 * o.detection(),
            100.0 * g.detection(),
            o.pings,
            a.wrong,
            b.wrong,
            100.0 * a.rmse_m(),
            100.0 * b.rmse_m(),
            b.gated
        );
        off_pts.push((s, 100.0 * a.detection()));
        on_pts.push((s, 100.0 * b.detection()));
        bound_pts.push((s, 100.0 * o.detection()));
        if (s == -6.0 && b.detection() < 0.95) || (s == -9.0 && b.detection() < 0.60) {
            goals_met = false;
        }
    }

    // Noise-only windows inside a track: the beacon silent on half the
    // pings of a −6 dB track, each silent window gated while the track holds.
    let per_run = (seconds / 0.2 * 0.5).max(1.0);
    let runs = (silent_target as f64 / per_run).ceil() as u64;
    let t1 = std::time::Instant::now();
    let noise: Vec<(GateScore, GateScore)> = (0..runs)
        .into_par_iter()
        .map(|k| {
            let on = run(5000 + k, -6.0, seconds, 0.5, true)?;
            let off = run(5000 + k, -6.0, seconds, 0.5, false)?;
            Ok((on, off))
        })
        .collect::<Result<_, tracking_buoy::synth::gate_trial::GateTrialError>>()?;
    let (mut on, mut off) = (GateScore::default(), GateScore::default());
    for (a, b) in &noise {
        on.add(a);
        off.add(b);
    }
    println!(
        "\nnoise-only windows (beacon silent on half the pings of a -6 dB track; {runs} runs, {:.1} s):",
        t1.elapsed().as_secs_f64()
    );
    println!("| gate | silent windows | with an arrival | arrivals | gated windows (all) | emitted detected |");
    println!("|---|---|---|---|---|---|");
    for (name, s) in [("off", &off), ("on", &on)] {
        println!(
            "| {name} | {} | {} | {} | {} | {:.1} % |",
            s.silent_windows,
            s.false_windows,
            s.invented,
            s.gated,
            100.0 * s.detection()
        );
    }
    let rate = on.false_windows as f64 / on.silent_windows.max(1) as f64;
    if rate > 1e-4 {
        goals_met = false;
    }

    let chart = Chart {
        title: "Detection of a 2 ms pulse, UUV at 1.5 m/s (white noise)".into(),
        x_label: "SNR per sample, dB".into(),
        y_label: "channel-pings detected, %".into(),
        series: vec![
            Series {
                label: "whole window (no gate)".into(),
                points: off_pts,
                color: 0,
                style: Style::Markers,
            },
            Series {
                label: "track gate".into(),
                points: on_pts,
                color: 1,
                style: Style::Markers,
            },
            Series {
                label: format!("bound: arrival lag known (pings, {pfa:.0e})"),
                points: bound_pts,
                color: 2,
                style: Style::Line,
            },
        ],
        equal_aspect: false,
        y_range: Some((0.0, 100.0)),
        legend: Legend::LowerRight,
    };
    if !out.is_empty() {
        if let Some(dir) = Path::new(&out).parent() {
            std::fs::create_dir_all(dir)?;
        }
        draw_chart(Path::new(&out), &chart, (800, 500))?;
        println!("\nwrote {out}");
    }
    if !goals_met {
        println!("a goal is missed (-6 dB >= 95 %, -9 dB >= 60 %, <= 1e-4 false windows)");
        std::process::exit(1);
    }
    Ok(())
}
