//! `tracking-buoy trial`: a synthesized sea trial (see `synth::trial`).

use std::path::PathBuf;

use tracking_buoy::synth::trial::{write_trial, TrialConfig};

use super::{CliError, CliResult};

/// Arguments of `trial`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Output folder (created).
    #[arg(long)]
    pub out: PathBuf,
    /// File stem: STEM.wav, STEM.nmea, STEM_depth.csv, STEM.truth.csv.
    #[arg(long, default_value = "trial")]
    pub stem: String,
    /// `short` (12 s, for fixtures) or `long` (100 s).
    #[arg(long, default_value = "short")]
    pub preset: String,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Capture length, s (default: the preset's).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// Sound card rate error, ppm.
    #[arg(long, allow_negative_numbers = true)]
    pub clock_ppm: Option<f64>,
}

/// Writes the trial and prints what it wrote.
pub fn run(a: Args) -> CliResult {
    let mut cfg = match a.preset.as_str() {
        "short" => TrialConfig::short(),
        "long" => TrialConfig::long(),
        other => {
            return Err(CliError::new(format!(
                "--preset {other}: expected short or long"
            )))
        }
    };
    cfg.seed = a.seed;
    if let Some(s) = a.seconds {
        if !(s.is_finite() && s > 0.0 && s < 1e6) {
            return Err(CliError::new(format!("--seconds {s}: must be positive")));
        }
        cfg.seconds = s;
    }
    if let Some(p) = a.clock_ppm {
        cfg.clock_ppm = p;
    }
    std::fs::create_dir_all(&a.out)
        .map_err(|e| CliError::new(format!("{}: {e}", a.out.display())))?;
    let s = write_trial(&cfg, &a.out, &a.stem).map_err(CliError::new)?;
    let mut start = String::new();
    let _ = tracking_buoy::geo::UtcTime {
        unix_s: cfg.start_unix_s,
    }
    .parts()
    .write_iso8601(&mut start);
    println!(
        "{}: {} frames, {} pings, {} GNSS epochs, {} depth samples; --wav-start {start} --clock-ppm {}",
        a.out.display(),
        s.frames,
        s.pings,
        s.gnss_epochs,
        s.depth_samples,
        cfg.clock_ppm
    );
    Ok(())
}
