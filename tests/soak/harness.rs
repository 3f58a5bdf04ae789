//! The soak harness shared by `examples/soak.rs` (the hour) and
//! `tests/run_soak.rs` (CI's short version): `tracking-buoy run` fed the
//! trial fixture repeated end to end, streamed (nothing the size of the
//! audio is written to disk), with seeded random faults.
//!
//! - Audio: raw s16le on `run`'s stdin, the fixture's frames repeated every
//!   `L` seconds (a whole number of emission intervals, each repeat started
//!   at the nearest sample on the card's clock, so the pings stay on the
//!   UTC grid to within half a sample). Faults: dropout blocks (silence: a
//!   stdin stream cannot report a drop, so a dropped block is a silent
//!   one) and noise bursts (white noise at half full scale).
//! - GNSS and depth: the fixture's logs shifted by `k·L` per repeat, with
//!   random gaps and corrupted NMEA lines (one byte changed: the checksum
//!   fails), written to files `run` paces by the audio (a replay at full
//!   speed cannot pace a live UDP feed).
//! - Consumers that stop reading: `--nmea-out` and `--mavlink-out` to UDP
//!   sockets nobody reads, and HTTP clients that connect and never read or
//!   send.
//! - Measured: every ping accounted for (the summary's published count =
//!   the grid's pings, none out of sequence), the no-fix reasons, the
//!   latency figures, and the process's resident memory sampled through
//!   `/proc` every 0.5 s.

#![allow(dead_code)]

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpStream, UdpSocket};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use tracking_buoy::io::nmea::{parse_sentence, Sentence};
use tracking_buoy::io::wav::{Block, CaptureReader};
use tracking_buoy::pipeline::feed::parse_iso8601;
use tracking_buoy::waveform::Waveform;

pub const FIX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/trial/trial_short");
pub const START: &str = "2026-03-14T02:10:00.013Z";
/// The fixture's card: 40 kHz nominal, 87 ppm slow (fixtures/README.md).
const FS: f64 = 40_000.0;
const PPM: f64 = -87.0;
const INTERVAL_S: f64 = 0.2;

/// splitmix64: a seeded, reproducible generator.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn f64(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// What to run.
#[derive(Clone, Debug)]
pub struct Soak {
    /// The binary.
    pub bin: std::path::PathBuf,
    /// Audio seconds to stream (rounded down to whole repeats).
    pub seconds: f64,
    pub seed: u64,
    /// Per 0.1 s block: probability of a dropout / a noise burst.
    pub p_dropout: f64,
    pub p_burst: f64,
    /// Per NMEA line: probability of corruption.
    pub p_corrupt: f64,
    /// Per repeat: probability of a GNSS gap (1–3 s) / a depth gap (2.5–4 s).
    pub p_gnss_gap: f64,
    pub p_depth_gap: f64,
    /// Folder for the shifted logs.
    pub dir: std::path::PathBuf,
}

/// What was measured.
#[derive(Clone, Debug, Default)]
pub struct SoakReport {
    pub repeats: usize,
    pub audio_s: f64,
    pub wall_s: f64,
    pub expected_pings: u64,
    /// last − first + 1 of the published pings' grid indices.
    pub grid_span: u64,
    pub published: u64,
    pub fixes: u64,
    pub out_of_sequence: u64,
    pub summary: String,
    pub exit_code: Option<i32>,
    /// (fraction of the run, VmRSS kB) samples.
    pub rss_kb: Vec<(f64, u64)>,
    pub peak_kb: u64,
    pub latency_ms: [Option<f64>; 3],
    pub faults: String,
}

fn nmea_checksum(body: &str) -> u8 {
    body.bytes().fold(0, |a, b| a ^ b)
}

/// `hhmmss.ss` + `shift_s` (no midnight crossing: the fixture is at 02:10).
fn shift_time(t: &str, shift_s: f64) -> String {
    let h: f64 = t[0..2].parse().unwrap();
    let m: f64 = t[2..4].parse().unwrap();
    let s: f64 = t[4..].parse().unwrap();
    let x = h * 3600.0 + m * 60.0 + s + shift_s;
    let cs = (x * 100.0).round() as i64;
    let (hh, rem) = (cs / 360_000, cs % 360_000);
    let (mm, rem) = (rem / 6_000, rem % 6_000);
    format!("{hh:02}{mm:02}{:02}.{:02}", rem / 100, rem % 100)
}

fn shift_line(line: &str, shift_s: f64) -> String {
    let body = line.trim_end()[1..].split('*').next().unwrap_or("");
    let mut f: Vec<String> = body.split(',').map(str::to_string).collect();
    let timed = f[0].ends_with("GGA") || f[0].ends_with("RMC") || f[0].ends_with("GST");
    if timed && !f[1].is_empty() {
        f[1] = shift_time(&f[1], shift_s);
    }
    let body = f.join(",");
    format!("${body}*{:02X}", nmea_checksum(&body))
}

/// Writes the shifted logs; returns a description of the faults.
fn write_logs(s: &Soak, repeats: usize, len_s: f64, rng: &mut Rng) -> String {
    let start = parse_iso8601(START).unwrap().unix_s;
    let day = (start / 86_400.0).floor() * 86_400.0;
    let text = std::fs::read_to_string(format!("{FIX}.nmea")).unwrap();
    let mut lines = Vec::new();
    let mut t = f64::NEG_INFINITY;
    for l in text.lines() {
        match parse_sentence(l) {
            Ok((_, Sentence::Gga(g))) => t = day + g.time_s.unwrap() - start,
            Ok((_, Sentence::Rmc(r))) => t = day + r.time_s.unwrap() - start,
            _ => {}
        }
        lines.push((t, l.to_string()));
    }
    let depth_text = std::fs::read_to_string(format!("{FIX}_depth.csv")).unwrap();
    let depth: Vec<(f64, String)> = depth_text
        .lines()
        .skip(1)
        .map(|l| {
            let (a, b) = l.split_once(',').unwrap();
            (parse_iso8601(a).unwrap().unix_s - start, b.to_string())
        })
        .collect();
    let mut nmea = std::io::BufWriter::new(std::fs::File::create(s.dir.join("soak.nmea")).unwrap());
    let mut dcsv =
        std::io::BufWriter::new(std::fs::File::create(s.dir.join("soak_depth.csv")).unwrap());
    writeln!(dcsv, "time_utc,depth_m").unwrap();
    let (mut gaps, mut dgaps, mut corrupt) = (0, 0, 0);
    for k in 0..repeats {
        let shift = k as f64 * len_s;
        let gap = (rng.f64() < s.p_gnss_gap).then(|| {
            let a = rng.f64() * (len_s - 3.0);
            (a, a + 1.0 + 2.0 * rng.f64())
        });
        let dgap = (rng.f64() < s.p_depth_gap).then(|| {
            let a = rng.f64() * (len_s - 4.0);
            (a, a + 2.5 + 1.5 * rng.f64())
        });
        gaps += usize::from(gap.is_some());
        dgaps += usize::from(dgap.is_some());
        // Each repeat owns [0, L) of its time (the first also the pre-roll).
        for (t, l) in &lines {
            if *t >= len_s || (k > 0 && *t < 0.0) || gap.is_some_and(|(a, b)| (a..b).contains(t)) {
                continue;
            }
            let mut out = shift_line(l, shift);
            if rng.f64() < s.p_corrupt {
                corrupt += 1;
                let mut b = out.into_bytes();
                let i = 1 + (rng.next_u64() as usize) % (b.len() - 4);
                b[i] = if b[i] == b'7' { b'3' } else { b'7' };
                out = String::from_utf8_lossy(&b).to_string();
            }
            nmea.write_all(out.as_bytes()).unwrap();
            nmea.write_all(b"\r\n").unwrap();
        }
        for (t, v) in &depth {
            if *t >= len_s || (k > 0 && *t < 0.0) || dgap.is_some_and(|(a, b)| (a..b).contains(t)) {
                continue;
            }
            let mut iso = String::new();
            tracking_buoy::geo::UtcTime {
                unix_s: start + t + shift,
            }
            .parts()
            .write_iso8601(&mut iso)
            .unwrap();
            writeln!(dcsv, "{iso},{v}").unwrap();
        }
    }
    format!(
        "{gaps} GNSS gaps of 1-3 s, {dgaps} depth gaps of 2.5-4 s, {corrupt} corrupted NMEA lines"
    )
}

fn rss_kb(pid: u32) -> Option<(u64, u64)> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let get = |k: &str| {
        s.lines()
            .find(|l| l.starts_with(k))
            .and_then(|l| l.split_whitespace().nth(1))
            .and_then(|v| v.parse().ok())
    };
    Some((get("VmRSS:")?, get("VmHWM:")?))
}

fn number_after(s: &str, key: &str) -> Option<f64> {
    let i = s.find(key)? + key.len();
    s[i..]
        .trim_start()
        .split(|c: char| !(c.is_ascii_digit() || c == '.'))
        .next()?
        .parse()
        .ok()
}

/// Runs the soak.
pub fn run(s: &Soak) -> SoakReport {
    let mut rng = Rng::new(s.seed);
    // The fixture's frames.
    let mut r = CaptureReader::open(format!("{FIX}.wav"), &Waveform::tone(10_000.0, 1e-3)).unwrap();
    let mut frames: Vec<i16> = Vec::new();
    while let Some(b) = r.next_block().unwrap() {
        match b {
            Block::I16(v) => frames.extend_from_slice(v),
            Block::F32(v) => frames.extend(v.iter().map(|x| (x * 32_767.0) as i16)),
        }
    }
    let fsa = FS * (1.0 + PPM * 1e-6);
    let n_frames = frames.len() / 3;
    // A whole number of intervals that fits in the fixture.
    let len_s = ((n_frames as f64 / fsa) / INTERVAL_S).floor() * INTERVAL_S;
    let repeats = ((s.seconds / len_s).floor() as usize).max(1);
    std::fs::create_dir_all(&s.dir).unwrap();
    let faults_logs = write_logs(s, repeats, len_s, &mut rng);

    let quiet_nmea = UdpSocket::bind("127.0.0.1:0").unwrap();
    let quiet_mav = UdpSocket::bind("127.0.0.1:0").unwrap();
    let (nmea, mav, gnss, depth) = (
        format!("udp:{}", quiet_nmea.local_addr().unwrap()),
        format!("udp:{}", quiet_mav.local_addr().unwrap()),
        format!("file:{}", s.dir.join("soak.nmea").display()),
        format!("file:{}", s.dir.join("soak_depth.csv").display()),
    );
    let mut child = Command::new(&s.bin)
        .args([
            "run",
            "--audio",
            "stdin:s16le",
            "--sample-rate",
            "40000",
            "--channels",
            "3",
            "--audio-start",
            START,
            "--gnss",
            &gnss,
            "--depth",
            &depth,
            "--nmea-out",
            &nmea,
            "--mavlink-out",
            &mav,
            "--http",
            "127.0.0.1:0",
            "--clock-ppm",
            "-87",
            "--antenna-offset",
            "0.1,-0.2,1.2",
        ])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut line = String::new();
    err.read_line(&mut line).unwrap();
    let http = line
        .trim()
        .strip_prefix("http: serving http://")
        .and_then(|x| x.strip_suffix('/'))
        .unwrap_or("")
        .to_string();
    let err_rest = std::thread::spawn(move || {
        let mut t = String::new();
        let _ = err.read_to_string(&mut t);
        t
    });
    let mut stdout = child.stdout.take().unwrap();
    let out_h = std::thread::spawn(move || {
        let mut t = String::new();
        let _ = stdout.read_to_string(&mut t);
        t
    });
    let t0 = Instant::now();
    let total_frames = (repeats as f64 * len_s * fsa).round() as u64;
    let done = std::sync::Arc::new(std::sync::atomic::AtomicU64::new(0));
    // Memory: VmRSS every 50 ms. The core decides five minutes of audio in
    // about 4 s, and the writer's progress jumps by a pipe buffer at a
    // time: at 0.5 s a run could leave no sample between 10 % and 50 %
    // (seen in session 12's CI once the core got faster).
    let (d2, stop) = (
        done.clone(),
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
    );
    let stop2 = stop.clone();
    let mem = std::thread::spawn(move || {
        let mut v = Vec::new();
        let mut peak = 0;
        while !stop2.load(std::sync::atomic::Ordering::Relaxed) {
            if let Some((rss, hwm)) = rss_kb(pid) {
                let f = d2.load(std::sync::atomic::Ordering::Relaxed) as f64 / total_frames as f64;
                v.push((f, rss));
                peak = peak.max(hwm);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        (v, peak)
    });
    // HTTP clients that connect and never send or read, one every 2 s.
    let stop3 = stop.clone();
    let stuck = std::thread::spawn(move || {
        let mut n = 0u64;
        let mut held = Vec::new();
        while !stop3.load(std::sync::atomic::Ordering::Relaxed) {
            if let Ok(c) = TcpStream::connect(&http) {
                n += 1;
                held.push(c);
                if held.len() > 4 {
                    held.remove(0);
                }
            }
            std::thread::sleep(Duration::from_secs(2));
        }
        n
    });

    // Stream the audio.
    let mut stdin = child.stdin.take().unwrap();
    let block = 4000usize; // 0.1 s
    let mut buf: Vec<u8> = Vec::with_capacity(block * 6);
    let (mut dropouts, mut bursts) = (0u64, 0u64);
    let mut written: u64 = 0;
    for k in 0..repeats {
        let a = (k as f64 * len_s * fsa).round() as u64;
        let b = ((k + 1) as f64 * len_s * fsa).round() as u64;
        let n = (b - a) as usize;
        let mut i = 0;
        while i < n {
            let m = block.min(n - i);
            let fault = rng.f64();
            let dropout = fault < s.p_dropout;
            let burst = !dropout && fault < s.p_dropout + s.p_burst;
            dropouts += u64::from(dropout);
            bursts += u64::from(burst);
            buf.clear();
            for f in i..i + m {
                for c in 0..3 {
                    let mut v = if dropout { 0 } else { frames[f * 3 + c] };
                    if burst {
                        let noise = (rng.f64() - 0.5) * 32_767.0;
                        v = (f64::from(v) + noise).clamp(-32_768.0, 32_767.0) as i16;
                    }
                    buf.extend_from_slice(&v.to_le_bytes());
                }
            }
            if stdin.write_all(&buf).is_err() {
                break;
            }
            written += m as u64;
            done.store(written, std::sync::atomic::Ordering::Relaxed);
            i += m;
        }
    }
    drop(stdin);
    let status = child.wait().unwrap();
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let (rss, peak) = mem.join().unwrap();
    let stuck_clients = stuck.join().unwrap();
    let summary = out_h.join().unwrap();
    let stderr = err_rest.join().unwrap();
    let audio_s = repeats as f64 * len_s;
    // "pings A..=B on the grid, N out of sequence".
    let span = summary
        .find(" on the grid")
        .and_then(|i| summary[..i].rsplit(' ').next())
        .and_then(|t| t.split_once("..="))
        .and_then(|(a, b)| Some((a.parse::<u64>().ok()?, b.parse::<u64>().ok()?)));
    let (first, last) = span.unwrap_or((1, 0));
    SoakReport {
        repeats,
        audio_s,
        wall_s: t0.elapsed().as_secs_f64(),
        // Emissions 0.187 s + 0.2 s·j after the first sample (the grid is
        // on whole 0.2 s of UTC, the audio starts at .013) whose window
        // ends within the audio.
        expected_pings: ((audio_s - 0.387) / INTERVAL_S).floor() as u64 + 1,
        grid_span: last + 1 - first.min(last + 1),
        published: number_after(&summary, "pings published").unwrap_or(0.0) as u64,
        fixes: number_after(&summary, "fixes").unwrap_or(0.0) as u64,
        out_of_sequence: if last >= first {
            number_after(&summary, "on the grid,").unwrap_or(f64::NAN) as u64
        } else {
            u64::MAX
        },
        latency_ms: [
            number_after(&summary, "median"),
            number_after(&summary, "p95"),
            number_after(&summary, "max"),
        ],
        summary: format!("{summary}{stderr}"),
        exit_code: status.code(),
        rss_kb: rss,
        peak_kb: peak,
        faults: format!(
            "{dropouts} dropout blocks, {bursts} noise-burst blocks (0.1 s each), {faults_logs}, {stuck_clients} HTTP clients that never read, NMEA and MAVLink to UDP sockets never read"
        ),
    }
}

/// Resident memory growth over the second half of the run, kB: the
/// largest sample after 90 % minus the largest before 50 % (the first
/// 10 % is start-up).
///
/// Panics, naming the samples, when either span holds none: a growth
/// measured against a missing sample would be the whole footprint.
pub fn rss_growth_kb(r: &SoakReport) -> i64 {
    let max_in = |a: f64, b: f64| {
        r.rss_kb
            .iter()
            .filter(|(f, _)| (a..b).contains(f))
            .map(|x| x.1)
            .max()
            .unwrap_or_else(|| {
                panic!(
                    "no RSS sample between {:.0} % and {:.0} % of the run: {:?}",
                    100.0 * a,
                    100.0 * b,
                    r.rss_kb
                )
            }) as i64
    };
    max_in(0.9, 1.01) - max_in(0.1, 0.5)
}
