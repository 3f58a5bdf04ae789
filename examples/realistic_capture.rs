//! Writes the realistic capture of issue 8 item 10 (`synth::shuttle`): a UUV
//! shuttling 15 ↔ 60 m at 1.5 m/s, 10 dB at 15 m falling by 1/r, surface and
//! bottom echoes, a 1 ms tone with 100 µs raised-cosine edges, as an int16
//! WAV with its truth CSV, streamed in 4096-frame blocks (memory flat). For
//! the end-to-end `analyze` speed figure:
//!
//! ```sh
//! cargo run --profile fastrel --example realistic_capture -- /tmp/shuttle.wav 600
//! cargo build --profile fastrel --bin tracking-buoy
//! /usr/bin/time -v target/fastrel/tracking-buoy analyze /tmp/shuttle.wav --threads one -o /dev/null
//! /usr/bin/time -v target/fastrel/tracking-buoy analyze /tmp/shuttle.wav --threads one --envelope cosine:0.1 -o /dev/null
//! ```
//! (the first with the default `--envelope auto`, the second told the true
//! edges; `docs/ranging.md` has the measured figures). Scoring an
//! `analyze` CSV against the truth:
//!
//! ```sh
//! target/fastrel/tracking-buoy analyze /tmp/shuttle.wav -o /tmp/shuttle_out.csv
//! cargo run --profile fastrel --example realistic_capture -- --score /tmp/shuttle_out.csv /tmp/shuttle.truth.csv
//! ```
//! prints the channel-pings emitted and detected, RMSE, p95 and max error,
//! the ranges more than 0.5 m off and those reported on silent pings.

use std::io::Write;
use std::path::Path;
use tracking_buoy::io::wav::write::{truth_csv_row, CaptureWriter, SampleFormat, TRUTH_CSV_HEADER};
use tracking_buoy::synth::sweep::p95_of_sorted;
use tracking_buoy::synth::{frames_for, shuttle, CaptureSynth};

/// A CSV file: its header's column names and its rows of fields.
type Table = (Vec<String>, Vec<Vec<String>>);

/// Reads `path` as a [`Table`].
fn read_csv(path: &str) -> Result<Table, Box<dyn std::error::Error>> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    let mut lines = text.lines();
    let head = lines.next().ok_or_else(|| format!("{path}: empty"))?;
    let head = head.split(',').map(str::to_string).collect();
    let rows = lines
        .filter(|l| !l.is_empty())
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    Ok((head, rows))
}

/// Index of column `name` in `head`, or an error naming the file.
fn column(head: &[String], name: &str, path: &str) -> Result<usize, String> {
    head.iter()
        .position(|h| h == name)
        .ok_or_else(|| format!("{path}: no column `{name}`"))
}

/// `--score OUT TRUTH`: every channel range of `analyze`'s CSV against the
/// truth of the same ping.
fn score(out: &str, truth: &str) -> Result<(), Box<dyn std::error::Error>> {
    let (th, tr) = read_csv(truth)?;
    let (oh, or) = read_csv(out)?;
    let (t_ping, t_emitted) = (column(&th, "ping", truth)?, column(&th, "emitted", truth)?);
    let o_ping = column(&oh, "ping", out)?;
    const CHANNELS: [&str; 3] = ["rho1_m", "rho2_m", "rho3_m"];
    let mut o_rho = [0usize; 3];
    let mut t_rho = [0usize; 3];
    for (k, ch) in CHANNELS.iter().enumerate() {
        o_rho[k] = column(&oh, ch, out)?;
        t_rho[k] = column(&th, ch, truth)?;
    }
    let mut truth_by_ping = std::collections::HashMap::new();
    for r in &tr {
        truth_by_ping.insert(r[t_ping].clone(), r);
    }
    let (mut emitted, mut silent_reported) = (0usize, 0usize);
    let mut errors: Vec<f64> = Vec::new();
    for r in &or {
        let Some(t) = truth_by_ping.get(&r[o_ping]) else {
            continue;
        };
        for (k, ch) in CHANNELS.iter().enumerate() {
            let measured = r[o_rho[k]].parse::<f64>().ok();
            if t[t_emitted] != "true" {
                silent_reported += usize::from(measured.is_some());
                continue;
            }
            emitted += 1;
            let true_m: f64 = t[t_rho[k]]
                .parse()
                .map_err(|e| format!("{truth}: ping {}, {ch}: {e}", t[t_ping]))?;
            if let Some(m) = measured {
                errors.push(m - true_m);
            }
        }
    }
    if errors.is_empty() {
        return Err(format!("{out}: no range to score against {truth}").into());
    }
    let mut abs: Vec<f64> = errors.iter().map(|e| e.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let rmse = (errors.iter().map(|e| e * e).sum::<f64>() / errors.len() as f64).sqrt();
    let p95 = p95_of_sorted(&abs);
    println!(
        "{out}: {} of {emitted} channel-pings detected ({:.2} %), RMSE {:.2} cm, p95 {:.2} cm, max {:.1} cm, {} more than 0.5 m off, {silent_reported} reported on silent pings",
        errors.len(),
        100.0 * errors.len() as f64 / emitted.max(1) as f64,
        100.0 * rmse,
        100.0 * p95,
        100.0 * abs[abs.len() - 1],
        abs.iter().filter(|&&e| e > 0.5).count()
    );
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().is_some_and(|a| a == "--score") {
        let (Some(out), Some(truth)) = (args.get(1), args.get(2)) else {
            return Err("--score needs the analyze CSV and the truth CSV".into());
        };
        return score(out, truth);
    }
    let out = args.first().map_or("/tmp/shuttle.wav", |s| s.as_str());
    let seconds: f64 = args.get(1).map_or(Ok(600.0), |s| s.parse())?;
    let (cfg, motion) = shuttle::realistic_capture(1);
    let mut synth = CaptureSynth::new(cfg)?;
    let mut wav = CaptureWriter::create(Path::new(out), cfg.sample_rate_hz, SampleFormat::I16)?;
    let truth_path = Path::new(out).with_extension("truth.csv");
    let mut truth = std::io::BufWriter::new(std::fs::File::create(&truth_path)?);
    writeln!(truth, "{TRUTH_CSV_HEADER}")?;
    let total = frames_for(seconds, cfg.sample_rate_hz) as usize;
    const BLOCK: usize = 4096;
    let mut x = [vec![0f32; BLOCK], vec![0f32; BLOCK], vec![0f32; BLOCK]];
    let mut done = 0;
    let mut rows: Vec<String> = Vec::new();
    while done < total {
        let n = BLOCK.min(total - done);
        let [a, b, c] = &mut x;
        synth.render_with_motion(
            &mut a[..n],
            &mut b[..n],
            &mut c[..n],
            &|t| motion.at(t),
            &shuttle::buoy_at_rest,
            &mut |t| rows.push(truth_csv_row(t)),
        )?;
        for r in rows.drain(..) {
            writeln!(truth, "{r}")?;
        }
        wav.write_planar(&x[0][..n], &x[1][..n], &x[2][..n])?;
        done += n;
    }
    let frames = wav.finalize()?;
    truth.flush()?;
    eprintln!(
        "wrote {out}: {frames} frames x 3 at {} Hz (int16), truth {}",
        cfg.sample_rate_hz,
        truth_path.display()
    );
    Ok(())
}
