//! `tracking-buoy synth`: writes a synthesized 3-channel capture and its truth.

use super::{CliError, CliResult};
use std::path::PathBuf;
use tracking_buoy::io::wav::write::{write_capture, SampleFormat};
use tracking_buoy::synth::{Scenario, ScenarioParams};
use tracking_buoy::waveform::Envelope;

/// Arguments of `synth`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Preset: white, static-280m, shallow-multipath, overhead, harbour,
    /// dropouts, clipped, moving.
    #[arg(long)]
    scenario: String,
    /// Length of the capture, s.
    #[arg(long, default_value_t = 2.0, allow_negative_numbers = true)]
    seconds: f64,
    /// Seed of every random draw.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Direct-path SNR, dB (pulse power A²/2 over the white noise variance).
    #[arg(long, allow_negative_numbers = true)]
    snr_db: Option<f64>,
    /// Slant range from the array centre to the UUV at t = 0, m.
    #[arg(long, allow_negative_numbers = true)]
    range_m: Option<f64>,
    /// UUV depth, m.
    #[arg(long, allow_negative_numbers = true)]
    depth: Option<f64>,
    /// Pulse length, ms.
    #[arg(long, allow_negative_numbers = true)]
    pulse_ms: Option<f64>,
    /// Raised-cosine edge ramps of the pulse, µs (the same as
    /// `--envelope cosine:MS` in µs).
    #[arg(long, allow_negative_numbers = true, conflicts_with = "envelope")]
    ramp_us: Option<f64>,
    /// Pulse envelope: rect, cosine:MS (raised-cosine edges of MS ms) or
    /// resonator:Q (the tone through a band-pass transducer of quality Q).
    /// Default: resonator:8.
    #[arg(long)]
    envelope: Option<String>,
    /// Sample encoding: i16 or f32 (default: i16 for `clipped`, else f32).
    #[arg(long)]
    format: Option<String>,
    /// Output WAV file.
    #[arg(short = 'o', long = "output")]
    output: PathBuf,
    /// Ground-truth CSV file (one row per emission).
    #[arg(long)]
    truth: Option<PathBuf>,
}

/// Largest capture written, s (a WAV data chunk must stay below 4 GiB).
const MAX_SECONDS: f64 = 7200.0;

/// Validates the arguments, then streams the capture to disk.
pub fn run(args: Args) -> CliResult {
    let scenario = Scenario::from_name(&args.scenario)
        .map_err(|e| CliError::new(format!("--scenario: {e}")))?;
    if !(args.seconds.is_finite() && args.seconds > 0.0 && args.seconds <= MAX_SECONDS) {
        return Err(CliError::new(format!(
            "--seconds {}: must be a positive number of seconds, at most {MAX_SECONDS}",
            args.seconds
        )));
    }
    let format = match args.format.as_deref() {
        None if scenario.prefers_i16() => SampleFormat::I16,
        None => SampleFormat::F32,
        Some("i16") => SampleFormat::I16,
        Some("f32") => SampleFormat::F32,
        Some(other) => {
            return Err(CliError::new(format!(
                "--format {other}: expected i16 or f32"
            )))
        }
    };
    let envelope = args
        .envelope
        .as_deref()
        .map(Envelope::parse)
        .transpose()
        .map_err(|e| CliError::new(format!("--envelope: {e}")))?;
    let params = ScenarioParams {
        seed: args.seed,
        snr_db: args.snr_db,
        range_m: args.range_m,
        depth_m: args.depth,
        pulse_ms: args.pulse_ms,
        ramp_us: args.ramp_us,
        envelope,
    };
    let config = scenario.config(&params).map_err(|e| {
        let msg = e.to_string();
        // Name the flag for the overrides the user can set.
        let flag = [
            ("range_m", "--range-m"),
            ("depth_m", "--depth"),
            ("level.snr_db", "--snr-db"),
            (
                "ramp",
                if args.ramp_us.is_some() {
                    "--ramp-us"
                } else {
                    "--envelope"
                },
            ),
            ("quality", "--envelope"),
            ("pulse", "--pulse-ms"),
        ]
        .iter()
        .find(|(field, _)| msg.contains(field))
        .map(|(_, flag)| *flag);
        match flag {
            Some(f) => CliError::new(format!("{f}: {msg}")),
            None => CliError::new(format!("scenario {}: {msg}", scenario.name())),
        }
    })?;
    if args.truth.as_ref() == Some(&args.output) {
        return Err(CliError::new(format!(
            "--truth {}: must differ from the output WAV file",
            args.output.display()
        )));
    }
    let summary = write_capture(
        &config,
        args.seconds,
        &args.output,
        format,
        args.truth.as_deref(),
    )
    .map_err(|e| {
        // Leave no partial capture or truth behind.
        let _ = std::fs::remove_file(&args.output);
        if let Some(t) = &args.truth {
            let _ = std::fs::remove_file(t);
        }
        CliError::new(e.to_string())
    })?;
    eprintln!(
        "wrote {}: scenario {}, seed {}, envelope {}, {} frames x 3 channels at {} Hz ({}), {} pings ({} emitted), {} clipped samples{}",
        args.output.display(),
        scenario.name(),
        args.seed,
        config.waveform.envelope,
        summary.frames,
        config.sample_rate_hz,
        format.as_str(),
        summary.pings,
        summary.emitted,
        summary.clipped_samples,
        args.truth
            .as_ref()
            .map(|p| format!("; truth {}", p.display()))
            .unwrap_or_default()
    );
    Ok(())
}
