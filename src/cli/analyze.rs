//! `tracking-buoy analyze CAPTURE.wav`: ranges ρ1–ρ3 for every emission of a
//! 3-channel capture, checked with eq. (1)–(3) of Li et al. 2023.
//!
//! Raw arguments become validated [`Settings`] before any work; the capture's
//! header (channels, sample rate, encoding, length) is validated before any
//! output exists; rows go to a temporary file that is renamed onto `-o FILE`
//! (copied into it when FILE is an existing device or pipe, or copied to
//! stdout) only when the whole capture was analysed, so a
//! failure never leaves partial output. The file is streamed in blocks of
//! reused buffers: memory does not grow with its length.

use std::fs::File;
use std::io::{self, BufWriter, IsTerminal, Seek, Write};
use std::path::{Path, PathBuf};
use std::sync::mpsc;

use tracking_buoy::acoustics::SoundSpeed;
use tracking_buoy::geometry::ArrayGeometry;
use tracking_buoy::io::wav::{Block, CaptureReader, ReadOptions, SampleEncoding};
use tracking_buoy::preprocess::check::DEFAULT_TOLERANCE_M;
use tracking_buoy::preprocess::{
    AlphaBeta, BlockMean, CheckedTriple, SlidingMean, Smoother, TripleCheck,
};
use tracking_buoy::ranging::shape::{PulseShape, AUTO_INITIAL_ENVELOPE};

use tracking_buoy::ranging::{PingRecord, RangingConfig, RangingCore};
use tracking_buoy::waveform::{Envelope, Waveform};

use super::{CliError, CliResult};

/// `A,B,C`: three distinct 0-based channel numbers.
pub fn parse_channels(s: &str) -> Result<[u16; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [a, b, c] = parts[..] else {
        return Err(format!("{s:?}: give three channels A,B,C, e.g. 0,1,2"));
    };
    let n = |t: &str| {
        t.parse::<u16>()
            .map_err(|_| format!("{t:?} is not a channel number (0, 1, 2, …)"))
    };
    let ch = [n(a)?, n(b)?, n(c)?];
    if ch[0] == ch[1] || ch[0] == ch[2] || ch[1] == ch[2] {
        return Err(format!("{s:?}: the three channels must differ"));
    }
    Ok(ch)
}

/// Output format.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// A header row and one row per emission.
    Csv,
    /// A JSON array with one object per emission.
    Json,
}

/// Arguments of `analyze`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The capture: a WAV file (RIFF or RF64) with hydrophones A, B, C;
    /// 8/16/24/32-bit integer or 32-bit float PCM.
    pub capture: PathBuf,
    /// The file channels (0-based) of hydrophones A, B, C, e.g. `0,1,2`;
    /// needed when the file has more than 3 channels.
    #[arg(long, value_name = "A,B,C", value_parser = parse_channels)]
    pub channels: Option<[u16; 3]>,
    /// Time of the first emission t_0, s after the first sample.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub first_emission: f64,
    /// Emission interval T, s.
    #[arg(long, default_value_t = 0.2, allow_negative_numbers = true)]
    pub interval: f64,
    /// Sound speed, m/s.
    #[arg(long, default_value_t = 1500.0, allow_negative_numbers = true)]
    pub sound_speed: f64,
    /// Pulse length, ms.
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    pub pulse_ms: f64,
    /// Received pulse envelope: rect, cosine:MS (raised-cosine edges of MS
    /// ms), resonator:Q (band-pass transducer of quality Q), or auto: learnt
    /// from the capture's own pings on a first pass (see docs/ranging.md).
    #[arg(long, default_value = "auto")]
    pub envelope: String,
    /// Pulse carrier frequency, Hz.
    #[arg(long, default_value_t = 10_000.0, allow_negative_numbers = true)]
    pub carrier_hz: f64,
    /// UUV depth H, m: also reject ranges shorter than the vertical
    /// separation H − d_h (d_h = 0.3 m) by more than the tolerance.
    #[arg(long, allow_negative_numbers = true)]
    pub depth: Option<f64>,
    /// Noise tolerance of the range checks, m (eq. (1)–(3): |ρi − ρj| ≤ √3R + tolerance).
    #[arg(long, default_value_t = DEFAULT_TOLERANCE_M, allow_negative_numbers = true)]
    pub tolerance: f64,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Csv)]
    pub format: Format,
    /// Write to FILE instead of stdout (replaced atomically when done).
    #[arg(short = 'o', long = "output", value_name = "FILE")]
    pub output: Option<PathBuf>,
    /// Also output smoothed ranges of the valid triples: `block` (eq. (4),
    /// one value per --smooth-n valid pings), `sliding` (mean of the last
    /// --smooth-n), `alpha-beta` (lag-free constant-velocity tracker).
    #[arg(long, value_enum, default_value_t = Smooth::None)]
    pub smooth: Smooth,
    /// Window of the block and sliding means (the paper's N).
    #[arg(long, default_value_t = tracking_buoy::preprocess::PAPER_BLOCK_LEN)]
    pub smooth_n: usize,
    /// Decode on one thread and range on another (default: on when 2+ CPUs).
    #[arg(long, value_enum, default_value_t = Threads::Auto)]
    pub threads: Threads,
    /// Track-gated detection: once the last pings give a consistent track,
    /// search the next ping only around its predicted arrival, at the
    /// gate's lower threshold (docs/ranging.md, "Track-gated detection").
    #[arg(long, value_enum, default_value_t = OnOff::Off)]
    pub gate: OnOff,
    /// Later-path gate: the fastest the range to the UUV can grow, m/s
    /// (the UUV's and the buoy's speeds added; a track's own rate is added
    /// to it). An arrival later than its channel's track allows is a later
    /// path (a bottom echo) and is reported missing; 0 turns the gate off
    /// (docs/ranging.md, "Continuity gate").
    #[arg(
        long,
        value_name = "M_PER_S",
        default_value_t = tracking_buoy::ranging::DetectionConfig::default().max_range_rate_m_per_s
    )]
    pub max_range_rate: f64,
}

/// A feature switch.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnOff {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

/// Smoothing of the valid triples (see `docs/preprocess.md`).
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Smooth {
    /// No smoothed columns.
    None,
    /// Eq. (4): block mean of N.
    Block,
    /// Mean of the last N, every ping.
    Sliding,
    /// Alpha-beta tracker (α = 0.5, β = α²/(2 − α)).
    AlphaBeta,
}

/// Threading of the decode/range pipeline.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Threads {
    /// Two threads when the machine has at least two CPUs.
    Auto,
    /// Decode and range on the calling thread.
    One,
    /// A reader thread feeding the ranging core through a bounded channel.
    Two,
}

/// Validated settings: everything `run` needs, checked before any work.
#[derive(Debug)]
pub struct Settings {
    capture: PathBuf,
    channels: Option<[u16; 3]>,
    ranging: RangingConfig,
    check: TripleCheck,
    format: Format,
    output: Option<PathBuf>,
    two_threads: bool,
    smooth: Smooth,
    smooth_n: usize,
    /// `--envelope auto`: learn the envelope on a first pass.
    auto_envelope: bool,
}

fn finite(name: &str, v: f64, unit: &str) -> Result<f64, CliError> {
    if v.is_finite() {
        Ok(v)
    } else {
        Err(CliError::new(format!(
            "{name} {v} {unit} is not a finite number"
        )))
    }
}

impl Settings {
    /// Checks every argument; the capture itself is checked when opened.
    pub fn from_args(a: Args) -> Result<Settings, CliError> {
        let first_emission_s = finite("--first-emission", a.first_emission, "s")?;
        let max_range_rate = finite("--max-range-rate", a.max_range_rate, "m/s")?;
        if max_range_rate < 0.0 {
            return Err(CliError::new(format!(
                "--max-range-rate {max_range_rate} m/s must be 0 (off) or positive"
            )));
        }
        let interval_s = finite("--interval", a.interval, "s")?;
        if interval_s <= 0.0 {
            return Err(CliError::new(format!(
                "--interval {interval_s} s must be positive"
            )));
        }
        let sound_speed = SoundSpeed::Constant {
            m_per_s: a.sound_speed,
        };
        if !sound_speed.is_plausible() {
            return Err(CliError::new(format!(
                "--sound-speed {} m/s is not a plausible sound speed in water (1300-1800 m/s)",
                a.sound_speed
            )));
        }
        let pulse_ms = finite("--pulse-ms", a.pulse_ms, "ms")?;
        if pulse_ms <= 0.0 || pulse_ms * 1e-3 >= interval_s {
            return Err(CliError::new(format!(
                "--pulse-ms {pulse_ms} ms must be positive and shorter than the interval ({} ms)",
                interval_s * 1e3
            )));
        }
        let carrier_hz = finite("--carrier-hz", a.carrier_hz, "Hz")?;
        let mut waveform = Waveform::tone(carrier_hz, pulse_ms * 1e-3);
        waveform
            .validate()
            .map_err(|e| CliError::new(format!("--carrier-hz/--pulse-ms: {e}")))?;
        let auto_envelope = a.envelope.trim() == "auto";
        if !auto_envelope {
            waveform.envelope = Envelope::parse(&a.envelope)
                .map_err(|e| CliError::new(format!("--envelope: {e}, or auto")))?;
            waveform
                .validate()
                .map_err(|e| CliError::new(format!("--envelope {}: {e}", a.envelope)))?;
        }
        if a.smooth_n == 0 {
            return Err(CliError::new(
                "--smooth-n 0: the window must hold at least 1 triple",
            ));
        }
        let mut check = TripleCheck::new(&ArrayGeometry::default(), a.tolerance)
            .map_err(|e| CliError::new(format!("--tolerance: {e}")))?;
        if let Some(depth_m) = a.depth {
            check = check
                .with_uuv_depth(depth_m)
                .map_err(|e| CliError::new(format!("--depth: {e}")))?;
        }
        if let Some(out) = &a.output {
            if out.as_os_str().is_empty() || out.is_dir() {
                return Err(CliError::new(format!(
                    "-o {}: not a file path",
                    out.display()
                )));
            }
            let same = match (out.canonicalize(), a.capture.canonicalize()) {
                (Ok(o), Ok(c)) => o == c,
                _ => false,
            };
            if same {
                return Err(CliError::new(format!(
                    "-o {}: is the capture itself; refusing to overwrite it",
                    out.display()
                )));
            }
        }
        let ranging = RangingConfig {
            first_emission_s,
            interval_s,
            window_start_s: 0.0,
            window_len_s: interval_s,
            sound_speed,
            waveform,
            gate: tracking_buoy::ranging::GateConfig {
                enabled: a.gate == OnOff::On,
                ..Default::default()
            },
            detection: tracking_buoy::ranging::DetectionConfig {
                max_range_rate_m_per_s: max_range_rate,
                ..Default::default()
            },
            ..RangingConfig::default()
        };
        let two_threads = match a.threads {
            Threads::One => false,
            Threads::Two => true,
            Threads::Auto => std::thread::available_parallelism().is_ok_and(|n| n.get() >= 2),
        };
        Ok(Settings {
            capture: a.capture,
            channels: a.channels,
            ranging,
            check,
            format: a.format,
            output: a.output,
            two_threads,
            smooth: a.smooth,
            smooth_n: a.smooth_n,
            auto_envelope,
        })
    }
}

/// Parses, validates, analyses.
pub fn run(args: Args) -> CliResult {
    let settings = Settings::from_args(args)?;
    analyze(&settings)
}

/// Writes one row per emission.
struct RowWriter<W: Write> {
    out: W,
    format: Format,
    rows: u64,
    valid: u64,
    smoothed_columns: bool,
    /// The envelope the pings were decided with (`Envelope`'s text form).
    envelope: String,
}

fn opt(v: Option<f64>, decimals: usize) -> String {
    v.map_or(String::new(), |x| format!("{x:.decimals$}"))
}

impl<W: Write> RowWriter<W> {
    fn begin(&mut self) -> io::Result<()> {
        match self.format {
            Format::Csv => writeln!(
                self.out,
                "ping,emission_s,rho1_m,rho2_m,rho3_m,valid,reject_reason,\
                 snr1_db,snr2_db,snr3_db,quality1,quality2,quality3,phase1_rad,phase2_rad,phase3_rad{}",
                if self.smoothed_columns {
                    ",smooth_rho1_m,smooth_rho2_m,smooth_rho3_m"
                } else {
                    ""
                }
            ),
            Format::Json => self.out.write_all(b"["),
        }
    }

    fn row(
        &mut self,
        r: &PingRecord,
        c: &CheckedTriple,
        smoothed_m: Option<[f64; 3]>,
    ) -> io::Result<()> {
        let ch = &r.channels;
        let reason = c.rejection.map_or("", |x| x.code());
        match self.format {
            Format::Csv => {
                write!(self.out, "{},{:.6}", r.ping, r.emission_s)?;
                for a in ch {
                    write!(self.out, ",{}", opt(a.map(|a| a.range_m), 4))?;
                }
                write!(self.out, ",{},{reason}", c.is_valid())?;
                for a in ch {
                    write!(self.out, ",{}", opt(a.map(|a| f64::from(a.snr_db)), 2))?;
                }
                for a in ch {
                    write!(self.out, ",{}", a.map_or("", |a| a.quality.as_str()))?;
                }
                for a in ch {
                    write!(self.out, ",{}", opt(a.map(|a| f64::from(a.phase_rad)), 4))?;
                }
                if self.smoothed_columns {
                    for k in 0..3 {
                        write!(self.out, ",{}", opt(smoothed_m.map(|m| m[k]), 4))?;
                    }
                }
                writeln!(self.out)
            }
            Format::Json => {
                let channel = |a: &Option<tracking_buoy::ranging::ChannelArrival>| match a {
                    None => serde_json::Value::Null,
                    Some(a) => serde_json::json!({
                        "arrival_s": a.arrival_s,
                        "rho_m": a.range_m,
                        "snr_db": a.snr_db,
                        "phase_rad": a.phase_rad,
                        "quality": a.quality.as_str(),
                    }),
                };
                let mut v = serde_json::json!({
                    "envelope": self.envelope,
                    "ping": r.ping,
                    "emission_s": r.emission_s,
                    "rho_m": r.ranges_m(),
                    "valid": c.is_valid(),
                    "reject_reason": c.rejection.map(|x| x.code()),
                    "reject_detail": c.rejection.map(|x| x.to_string()),
                    "channels": [channel(&ch[0]), channel(&ch[1]), channel(&ch[2])],
                });
                if self.smoothed_columns {
                    v["smoothed_rho_m"] = serde_json::json!(smoothed_m);
                }
                let sep = if self.rows == 0 { "\n" } else { ",\n" };
                self.out.write_all(sep.as_bytes())?;
                serde_json::to_writer(&mut self.out, &v).map_err(io::Error::other)
            }
        }
        .map(|()| {
            self.rows += 1;
            self.valid += u64::from(c.is_valid());
        })
    }

    fn end(&mut self) -> io::Result<()> {
        if self.format == Format::Json {
            self.out.write_all(b"\n]\n")?;
        }
        self.out.flush()
    }
}

/// An interleaved block of samples handed from the reader thread to the core.
enum Samples {
    I16(Vec<i16>),
    F32(Vec<f32>),
}

fn analyze(s: &Settings) -> CliResult {
    let name = s.capture.display().to_string();
    let in_err = |e: &dyn std::fmt::Display| CliError::new(format!("{name}: {e}"));
    // 1. The capture, validated before any output exists.
    let options = ReadOptions {
        channels: s.channels,
        ..ReadOptions::default()
    };
    let mut reader = CaptureReader::open_with(&s.capture, &s.ranging.waveform, &options)
        .map_err(|e| in_err(&e))?;
    let info = *reader.info();
    let mut config = RangingConfig {
        sample_rate_hz: f64::from(info.sample_rate_hz),
        ..s.ranging
    };
    if s.auto_envelope {
        // A first pass learns the envelope (ranging::shape), then every
        // ping is decided with it.
        let envelope = learn_envelope(&s.capture, &options, config).map_err(|e| in_err(&e))?;
        config.waveform.envelope = envelope;
    }
    let envelope_text = config.waveform.envelope.to_string();
    let mut core = RangingCore::new(config).map_err(|e| in_err(&e))?;

    // 2. The output, in a temporary file until everything succeeded.
    let (tmp, out_name) = match &s.output {
        // An existing device or pipe (`-o /dev/null`, a FIFO): renaming a
        // file onto it would replace the device with a regular file, so
        // the rows are spooled unlinked and copied into it at the end.
        Some(path) if std::fs::metadata(path).is_ok_and(|m| !m.is_file() && !m.is_dir()) => {
            (Spool::Device(unlinked()?), path.display().to_string())
        }
        Some(path) => {
            let dir = match path.parent() {
                Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
                _ => PathBuf::from("."),
            };
            let tmp = tempfile::Builder::new()
                .prefix(".tracking-buoy-analyze-")
                .tempfile_in(&dir)
                .map_err(|e| {
                    CliError::new(format!(
                        "-o {}: cannot create a file in {}: {e}",
                        path.display(),
                        dir.display()
                    ))
                })?;
            (Spool::Named(tmp), path.display().to_string())
        }
        None => (Spool::Anonymous(unlinked()?), "stdout".to_string()),
    };
    let out_err = |e: io::Error| CliError::new(format!("{out_name}: cannot write: {e}"));
    let mut rows = RowWriter {
        out: BufWriter::with_capacity(1 << 16, tmp.file()),
        format: s.format,
        rows: 0,
        valid: 0,
        smoothed_columns: s.smooth != Smooth::None,
        envelope: envelope_text,
    };
    let mut smoother: Option<Box<dyn Smoother>> = match s.smooth {
        Smooth::None => None,
        Smooth::Block => Some(Box::new(
            BlockMean::new(s.smooth_n).map_err(|e| CliError::new(format!("--smooth-n: {e}")))?,
        )),
        Smooth::Sliding => Some(Box::new(
            SlidingMean::new(s.smooth_n).map_err(|e| CliError::new(format!("--smooth-n: {e}")))?,
        )),
        Smooth::AlphaBeta => Some(Box::new(AlphaBeta::default())),
    };
    rows.begin().map_err(out_err)?;

    // 3. Stream: blocks → ranging core → eq. (1)–(3) → rows.
    let progress = Progress::new(info.frames);
    let check = s.check;
    let mut write_error: Option<io::Error> = None;
    let write_failed = std::cell::Cell::new(false);
    let mut sink = |r: &PingRecord| {
        if write_error.is_none() {
            let checked = check.check_record(r);
            let smoothed = match (&mut smoother, checked.accepted_m()) {
                (Some(f), Some(triple)) => f.update(r.emission_s, triple),
                _ => None,
            };
            if let Err(e) = rows.row(r, &checked, smoothed) {
                write_error = Some(e);
                write_failed.set(true);
            }
        }
    };
    if s.two_threads {
        // The reader thread decodes into buffers it gets back from the core
        // side: two buffers in flight, no allocation per block.
        let (full_tx, full_rx) = mpsc::sync_channel::<Samples>(2);
        let (empty_tx, empty_rx) = mpsc::sync_channel::<Samples>(2);
        let block = reader.block_frames() * 3;
        let i16_file = matches!(reader.info().encoding, SampleEncoding::Int { bits: 16 });
        for _ in 0..2 {
            let buf = if i16_file {
                Samples::I16(Vec::with_capacity(block))
            } else {
                Samples::F32(Vec::with_capacity(block))
            };
            let _ = empty_tx.send(buf);
        }
        let result = std::thread::scope(|scope| {
            let decoder = scope.spawn(move || -> Result<(), String> {
                while let Ok(mut buf) = empty_rx.recv() {
                    let Some(b) = reader.next_block().map_err(|e| e.to_string())? else {
                        return Ok(());
                    };
                    match (&mut buf, b) {
                        (Samples::I16(v), Block::I16(s)) => {
                            v.clear();
                            v.extend_from_slice(s);
                        }
                        (Samples::F32(v), Block::F32(s)) => {
                            v.clear();
                            v.extend_from_slice(s);
                        }
                        _ => return Err("internal: block type changed mid-file".into()),
                    }
                    if full_tx.send(buf).is_err() {
                        return Ok(());
                    }
                }
                Ok(())
            });
            let mut frames = 0u64;
            while let Ok(buf) = full_rx.recv() {
                match &buf {
                    Samples::I16(v) => core.push_interleaved_i16(v, &mut sink),
                    Samples::F32(v) => core.push_interleaved_f32(v, &mut sink),
                }
                frames += match &buf {
                    Samples::I16(v) => v.len(),
                    Samples::F32(v) => v.len(),
                } as u64
                    / 3;
                progress.set(frames);
                if write_failed.get() {
                    break;
                }
                let _ = empty_tx.send(buf);
            }
            drop(full_rx);
            drop(empty_tx);
            let decoded = decoder
                .join()
                .map_err(|_| CliError::new(format!("{name}: the reader thread failed")))?;
            decoded.map_err(|e| in_err(&e))
        });
        result?;
    } else {
        loop {
            let block = reader.next_block().map_err(|e| in_err(&e))?;
            let Some(block) = block else { break };
            match block {
                Block::I16(v) => core.push_interleaved_i16(v, &mut sink),
                Block::F32(v) => core.push_interleaved_f32(v, &mut sink),
            }
            progress.set(reader.frames_read());
            if write_failed.get() {
                break;
            }
        }
    }
    if let Some(e) = write_error {
        return Err(out_err(e));
    }
    rows.end().map_err(out_err)?;
    let (n_rows, n_valid) = (rows.rows, rows.valid);
    drop(rows);
    progress.finish();

    // 4. Publish.
    tmp.publish(s.output.as_deref()).map_err(out_err)?;
    if n_rows == 0 {
        eprintln!(
            "tracking-buoy: warning: {name}: no emission has its whole receive window inside the {:.3} s capture",
            info.duration_s()
        );
    } else if io::stderr().is_terminal() {
        eprintln!(
            "{name}: {:.1} s at {} Hz ({}), {n_rows} emissions, {n_valid} valid",
            info.duration_s(),
            info.sample_rate_hz,
            info.encoding
        );
    }
    Ok(())
}

/// The first pass of `--envelope auto`: the capture through a core with
/// [`PulseShape::Auto`] until its estimate is complete (or to the end, then
/// with what it has). Prints what it found on stderr.
fn learn_envelope(
    path: &Path,
    options: &ReadOptions,
    config: RangingConfig,
) -> Result<Envelope, String> {
    let mut reader =
        CaptureReader::open_with(path, &config.waveform, options).map_err(|e| e.to_string())?;
    let mut core = RangingCore::new(RangingConfig {
        pulse_shape: PulseShape::Auto,
        ..config
    })
    .map_err(|e| e.to_string())?;
    let mut pings = 0u64;
    while core.shape().is_none() {
        let Some(block) = reader.next_block().map_err(|e| e.to_string())? else {
            break;
        };
        let mut count = |_: &PingRecord| pings += 1;
        match block {
            Block::I16(v) => core.push_interleaved_i16(v, &mut count),
            Block::F32(v) => core.push_interleaved_f32(v, &mut count),
        }
    }
    Ok(match core.shape_so_far() {
        Some(e) => {
            eprintln!(
                "tracking-buoy: pulse envelope {} learnt from {} detections in the first {} pings (residual {:.3}x the {} template's); every ping decided with it",
                e.envelope, e.detections, pings, e.residual_ratio, AUTO_INITIAL_ENVELOPE
            );
            e.envelope
        }
        None => {
            // No single-path detection to learn from (every ping needed the
            // echo model, or none was detected): the paper's rectangle.
            eprintln!(
                "tracking-buoy: pulse envelope: no single-path detection to learn it from in {pings} pings; every ping decided with the rect template"
            );
            Envelope::Rectangular
        }
    })
}

/// Where the rows go until the run succeeded.
enum Spool {
    /// Beside the `-o` file, renamed onto it at the end.
    Named(tempfile::NamedTempFile),
    /// Unlinked, copied to stdout at the end.
    Anonymous(File),
    /// Unlinked, copied into the `-o` device or pipe at the end.
    Device(File),
}

/// An unlinked temporary file to spool rows in.
fn unlinked() -> Result<File, CliError> {
    tempfile::tempfile().map_err(|e| CliError::new(format!("cannot create a temporary file: {e}")))
}

/// The spooled rows of `f`, from its start, into `out`.
fn copy_spool(f: &mut File, out: &mut impl Write) -> io::Result<()> {
    f.rewind()?;
    io::copy(f, out)?;
    out.flush()
}

impl Spool {
    fn file(&self) -> &File {
        match self {
            Spool::Named(t) => t.as_file(),
            Spool::Anonymous(f) | Spool::Device(f) => f,
        }
    }

    fn publish(self, output: Option<&Path>) -> io::Result<()> {
        match self {
            Spool::Named(t) => {
                if let Some(path) = output {
                    t.persist(path).map_err(|e| e.error)?;
                }
                Ok(())
            }
            Spool::Anonymous(mut f) => copy_spool(&mut f, &mut io::stdout().lock()),
            Spool::Device(mut f) => match output {
                Some(path) => copy_spool(
                    &mut f,
                    &mut std::fs::OpenOptions::new().write(true).open(path)?,
                ),
                None => Ok(()),
            },
        }
    }
}

/// A progress bar on stderr, only when stderr is a terminal.
struct Progress(Option<indicatif::ProgressBar>);

impl Progress {
    fn new(frames: u64) -> Progress {
        if !io::stderr().is_terminal() {
            return Progress(None);
        }
        let bar = indicatif::ProgressBar::new(frames);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} analyze [{bar:40}] {percent:>3}% {elapsed_precise} eta {eta}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        Progress(Some(bar))
    }

    fn set(&self, frames: u64) {
        if let Some(b) = &self.0 {
            b.set_position(frames);
        }
    }

    fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser)]
    struct T {
        #[command(flatten)]
        a: Args,
    }

    fn settings(args: &[&str]) -> Result<Settings, CliError> {
        let mut v = vec!["t", "x.wav"];
        v.extend_from_slice(args);
        Settings::from_args(T::try_parse_from(v).unwrap().a)
    }

    #[test]
    fn defaults_are_the_issue_s() {
        let s = settings(&[]).unwrap();
        assert_eq!(s.ranging.first_emission_s, 0.0);
        assert_eq!(s.ranging.interval_s, 0.2);
        assert_eq!(s.ranging.window_len_s, 0.2);
        assert_eq!(s.ranging.sound_speed.m_per_s(), 1500.0);
        assert_eq!(s.ranging.waveform.duration_s, 1e-3);
        assert_eq!(s.ranging.waveform.carrier_hz, 10_000.0);
        assert_eq!(s.format, Format::Csv);
        assert!(s.output.is_none());
        assert!(s.check.vertical_separation_m().is_none());
    }

    #[test]
    fn bad_arguments_name_the_flag() {
        for (args, flag) in [
            (&["--interval", "0"][..], "--interval"),
            (&["--interval", "-0.2"][..], "--interval"),
            (&["--sound-speed", "340"][..], "--sound-speed"),
            (&["--pulse-ms", "0"][..], "--pulse-ms"),
            (&["--pulse-ms", "300"][..], "--pulse-ms"),
            (&["--carrier-hz", "-5"][..], "--carrier-hz"),
            (&["--depth", "-3"][..], "--depth"),
            (&["--tolerance", "nan"][..], "--tolerance"),
            (&["--first-emission", "inf"][..], "--first-emission"),
        ] {
            let e = settings(args).expect_err(flag);
            assert!(e.message.contains(flag), "{args:?}: {}", e.message);
        }
        let s = settings(&["--depth", "25", "--interval", "0.5"]).unwrap();
        assert!((s.check.vertical_separation_m().unwrap() - 24.7).abs() < 1e-12);
        assert_eq!(s.ranging.window_len_s, 0.5);
    }

    #[test]
    fn max_range_rate_reaches_the_core_and_is_checked() {
        let core_default = tracking_buoy::ranging::DetectionConfig::default();
        let d = settings(&[]).unwrap().ranging.detection;
        assert_eq!(d, core_default);
        let off = settings(&["--max-range-rate", "0"]).unwrap();
        assert_eq!(off.ranging.detection.max_range_rate_m_per_s, 0.0);
        for bad in [
            "--max-range-rate=-1",
            "--max-range-rate=nan",
            "--max-range-rate=inf",
        ] {
            let e = settings(&[bad]).unwrap_err().to_string();
            assert!(e.contains("--max-range-rate"), "{bad}: {e}");
        }
    }

    #[test]
    fn gate_flag_switches_the_track_gate() {
        assert!(!settings(&[]).unwrap().ranging.gate.enabled);
        assert!(settings(&["--gate", "on"]).unwrap().ranging.gate.enabled);
        assert!(!settings(&["--gate", "off"]).unwrap().ranging.gate.enabled);
    }
}
