//! `tracking-buoy analyze` end to end: the built binary on captures written
//! here (exact fractional delays from `Waveform::value_at`), good and bad.
// The built binary / module needs the `cli` feature (`cargo test --no-default-features` skips this file).
#![cfg(feature = "cli")]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use tracking_buoy::rng::Rng;
use tracking_buoy::waveform::Waveform;

const FS: u32 = 40_000;
const C_M_PER_S: f64 = 1500.0;
const T_S: f64 = 0.2;
/// 2.9 s: emissions 0..=13 have their whole 0.2 s window (plus the pulse) inside.
const DURATION_S: f64 = 2.9;
const PINGS: usize = 14;
const RANGES_M: [f64; 3] = [30.0, 30.21, 30.34];
const DROPPED_PING: usize = 5;
const OUTLIER_PING: usize = 0;
/// Channel A of the outlier ping 1.5 m later than B and C: a clean but
/// impossible triple, reported as measured for the triangle check. It is
/// the first ping: after a ping all three channels agreed on, an arrival
/// that much later is taken for a later path by the continuity gate and
/// reported missing (`max_range_rate_m_per_s`).
const OUTLIER_RHO1_M: f64 = 31.5;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tracking-buoy"))
}

fn tmp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("tb-analyze-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The true range of channel `c` for ping `k` (None: dropped).
fn truth(k: usize, c: usize) -> Option<f64> {
    truth_with_outlier(k, c, OUTLIER_PING)
}

/// [`truth`] with the outlier on ping `outlier`.
fn truth_with_outlier(k: usize, c: usize, outlier: usize) -> Option<f64> {
    if k == DROPPED_PING {
        return None;
    }
    if k == outlier && c == 0 {
        return Some(OUTLIER_RHO1_M);
    }
    Some(RANGES_M[c])
}

/// Interleaved samples, full scale ±1: 1 ms 10 kHz pulses (amplitude 0.5,
/// random phase per ping and channel) plus white noise (σ = 0.01, SNR 31 dB).
fn capture() -> Vec<f64> {
    capture_with_outlier(OUTLIER_PING)
}

/// [`capture`] with the outlier on ping `outlier`.
fn capture_with_outlier(outlier: usize) -> Vec<f64> {
    let w = Waveform::default();
    let frames = (DURATION_S * f64::from(FS)) as usize;
    let mut x = vec![0.0; frames * 3];
    let mut rng = Rng::new(42);
    for v in x.iter_mut() {
        *v = 0.01 * rng.gaussian();
    }
    for k in 0..40 {
        for c in 0..3 {
            let Some(r) = truth_with_outlier(k, c, outlier) else {
                continue;
            };
            let phase = rng.uniform_in(0.0, std::f64::consts::TAU);
            let start_s = k as f64 * T_S + r / C_M_PER_S;
            let n0 = (start_s * f64::from(FS)).floor() as usize;
            for n in n0..n0 + 50 {
                if n >= frames {
                    break;
                }
                let t = n as f64 / f64::from(FS) - start_s;
                x[n * 3 + c] += 0.5 * w.value_at(t, phase);
            }
        }
    }
    x
}

fn write_wav(path: &Path, x: &[f64], bits: u16, float: bool, channels: u16, rate: u32) {
    let spec = hound::WavSpec {
        channels,
        sample_rate: rate,
        bits_per_sample: bits,
        sample_format: if float {
            hound::SampleFormat::Float
        } else {
            hound::SampleFormat::Int
        },
    };
    let mut w = hound::WavWriter::create(path, spec).unwrap();
    let frames = x.len() / 3;
    for n in 0..frames {
        for c in 0..usize::from(channels) {
            let v = x[n * 3 + c.min(2)];
            if float {
                w.write_sample(v as f32).unwrap();
            } else {
                let full = f64::from(1u32 << (bits - 1));
                w.write_sample((v * full).round().clamp(-full, full - 1.0) as i32)
                    .unwrap();
            }
        }
    }
    w.finalize().unwrap();
}

fn run(args: &[&str]) -> Output {
    bin().arg("analyze").args(args).output().unwrap()
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

struct Row {
    ping: usize,
    emission_s: f64,
    rho: [Option<f64>; 3],
    valid: bool,
    reason: String,
    snr: [Option<f64>; 3],
}

fn parse_csv(text: &str) -> Vec<Row> {
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| *h == name)
            .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
    };
    let (ping, em, valid, reason) = (
        col("ping"),
        col("emission_s"),
        col("valid"),
        col("reject_reason"),
    );
    let rho = [col("rho1_m"), col("rho2_m"), col("rho3_m")];
    let snr = [col("snr1_db"), col("snr2_db"), col("snr3_db")];
    let num = |s: &str| (!s.is_empty()).then(|| s.parse::<f64>().unwrap());
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            assert_eq!(f.len(), header.len(), "row {l}");
            Row {
                ping: f[ping].parse().unwrap(),
                emission_s: f[em].parse().unwrap(),
                rho: rho.map(|i| num(f[i])),
                valid: match f[valid] {
                    "true" => true,
                    "false" => false,
                    other => panic!("valid = {other}"),
                },
                reason: f[reason].to_string(),
                snr: snr.map(|i| num(f[i])),
            }
        })
        .collect()
}

fn check_rows(rows: &[Row], tol_m: f64) {
    assert_eq!(
        rows.len(),
        PINGS,
        "one row per emission with its window inside"
    );
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.ping, k);
        assert!((r.emission_s - k as f64 * T_S).abs() < 1e-9);
        for c in 0..3 {
            match (truth(k, c), r.rho[c]) {
                (Some(t), Some(m)) => {
                    assert!((m - t).abs() < tol_m, "ping {k} ch {c}: {m} vs {t}");
                    assert!(r.snr[c].unwrap() > 15.0, "ping {k} snr {:?}", r.snr[c]);
                }
                (None, None) => assert!(r.snr[c].is_none()),
                (t, m) => panic!("ping {k} ch {c}: truth {t:?}, measured {m:?}"),
            }
        }
        match k {
            DROPPED_PING => assert!(!r.valid && r.reason == "missing"),
            OUTLIER_PING => assert!(!r.valid && r.reason == "triangle"),
            _ => assert!(r.valid && r.reason.is_empty(), "ping {k}: {}", r.reason),
        }
    }
}

#[test]
fn ranges_every_encoding() {
    let dir = tmp_dir("enc");
    let x = capture();
    let mut first: Option<Vec<Row>> = None;
    for (bits, float) in [
        (16, false),
        (32, true),
        (24, false),
        (32, false),
        (8, false),
    ] {
        let path = dir.join(format!("cap-{bits}-{float}.wav"));
        write_wav(&path, &x, bits, float, 3, FS);
        let o = run(&[path.to_str().unwrap()]);
        assert!(o.status.success(), "{bits} bits: {}", stderr(&o));
        let rows = parse_csv(&stdout(&o));
        // This checks the plumbing (rate, channel order, interleaving, time
        // origin): a swapped channel is off by ≥ 0.13 m, a sample by 3.75 cm.
        // The core's accuracy has its own tests and reports.
        check_rows(&rows, 0.06);
        if let Some(f) = &first {
            for (a, b) in f.iter().zip(&rows) {
                for c in 0..3 {
                    if let (Some(p), Some(q)) = (a.rho[c], b.rho[c]) {
                        let lim = if bits == 8 { 0.05 } else { 2e-3 };
                        assert!((p - q).abs() < lim, "{bits} bits ping {} ch {c}", a.ping);
                    }
                }
            }
        } else {
            first = Some(rows);
        }
    }
}

#[test]
fn threads_and_formats_agree() {
    let dir = tmp_dir("fmt");
    let path = dir.join("cap.wav");
    write_wav(&path, &capture(), 16, false, 3, FS);
    let p = path.to_str().unwrap();
    let one = run(&[p, "--threads", "one"]);
    let two = run(&[p, "--threads", "two"]);
    assert!(one.status.success() && two.status.success());
    assert_eq!(
        one.stdout, two.stdout,
        "threading must not change the output"
    );

    // -o writes the file, nothing on stdout.
    let out = dir.join("out.csv");
    let o = run(&[p, "-o", out.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(o.stdout.is_empty());
    assert_eq!(std::fs::read(&out).unwrap(), one.stdout);

    // JSON: an array of objects with the same numbers.
    let j = run(&[p, "--format", "json"]);
    assert!(j.status.success(), "{}", stderr(&j));
    let v: serde_json::Value = serde_json::from_slice(&j.stdout).unwrap();
    let arr = v.as_array().unwrap();
    let rows = parse_csv(&stdout(&one));
    assert_eq!(arr.len(), rows.len());
    for (o, r) in arr.iter().zip(&rows) {
        assert_eq!(o["ping"].as_u64().unwrap() as usize, r.ping);
        assert_eq!(o["valid"].as_bool().unwrap(), r.valid);
        for c in 0..3 {
            match r.rho[c] {
                Some(m) => assert!((o["rho_m"][c].as_f64().unwrap() - m).abs() < 1e-4),
                None => assert!(o["rho_m"][c].is_null() && o["channels"][c].is_null()),
            }
        }
    }
    assert_eq!(arr[OUTLIER_PING]["reject_reason"], "triangle");
}

#[test]
fn depth_check_and_settings_reach_the_core() {
    let dir = tmp_dir("depth");
    let path = dir.join("cap.wav");
    write_wav(&path, &capture(), 16, false, 3, FS);
    let p = path.to_str().unwrap();
    // UUV at 40 m: vertical separation 39.7 m > every measured range (≈ 30 m).
    let rows = parse_csv(&stdout(&run(&[p, "--depth", "40"])));
    assert!(rows.iter().all(|r| !r.valid));
    assert!(rows
        .iter()
        .filter(|r| r.ping != DROPPED_PING && r.ping != OUTLIER_PING)
        .all(|r| r.reason == "shorter_than_depth"));
    // At 29 m depth (separation 28.7 m) the good pings pass.
    let rows = parse_csv(&stdout(&run(&[p, "--depth", "29"])));
    assert_eq!(rows.iter().filter(|r| r.valid).count(), PINGS - 2);
    // Sound speed scales every range.
    let rows = parse_csv(&stdout(&run(&[p, "--sound-speed", "1530"])));
    let r = rows[1].rho[0].unwrap();
    assert!((r - RANGES_M[0] * 1530.0 / 1500.0).abs() < 0.03, "{r}");
    // First emission shifted by 0.1 s: the window of "ping 0" starts mid-interval.
    let rows = parse_csv(&stdout(&run(&[p, "--first-emission", "0.1"])));
    assert_eq!(rows.len(), PINGS - 1);
    assert!((rows[0].emission_s - 0.1).abs() < 1e-9);
}

/// Runs a failing case: non-zero exit, one line on stderr naming `name`
/// and containing `what`, nothing on stdout, `-o` target untouched.
fn expect_failure(args: &[&str], name: &str, what: &str) {
    let o = run(args);
    assert!(!o.status.success(), "{args:?} should fail");
    assert!(o.stdout.is_empty(), "{args:?}: stdout {:?}", stdout(&o));
    let e = stderr(&o);
    assert_eq!(
        e.trim_end().lines().count(),
        1,
        "{args:?}: one line, got {e:?}"
    );
    assert!(e.contains(name), "{args:?}: {e} should name {name}");
    assert!(
        e.to_lowercase().contains(what),
        "{args:?}: {e} should say {what}"
    );
    assert!(!e.contains("panicked"));
}

#[test]
fn bad_captures_fail_cleanly() {
    let dir = tmp_dir("bad");
    let x = capture();
    let text = dir.join("notes.wav");
    std::fs::write(&text, "this is not a capture\n").unwrap();
    let empty = dir.join("empty.wav");
    std::fs::write(&empty, "").unwrap();
    let two = dir.join("two.wav");
    write_wav(&two, &x, 16, false, 2, FS);
    let slow = dir.join("slow.wav");
    write_wav(&slow, &x, 16, false, 3, 22_050);
    let good = dir.join("good.wav");
    write_wav(&good, &x, 16, false, 3, FS);
    let bytes = std::fs::read(&good).unwrap();
    let cut = dir.join("cut.wav");
    std::fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    let header_only = dir.join("header.wav");
    std::fs::write(&header_only, &bytes[..30]).unwrap();
    let missing = dir.join("nope.wav");

    let s = |p: &PathBuf| p.to_str().unwrap().to_string();
    for (path, what) in [
        (&text, "not a wav"),
        (&empty, "empty"),
        (&two, "2 channel"),
        (&slow, "sample rate 22050 hz is too low"),
        (&cut, "truncated"),
        (&header_only, "truncated"),
        (&missing, "cannot read"),
    ] {
        expect_failure(&[&s(path)], &s(path), what);
        // With -o: the error, and an existing target is left as it was.
        let out = dir.join("keep.csv");
        std::fs::write(&out, "previous\n").unwrap();
        expect_failure(&[&s(path), "-o", &s(&out)], &s(path), what);
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "previous\n");
    }
    // No temporary files left behind.
    let leftovers: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(".tracking-buoy")
        })
        .collect();
    assert!(leftovers.is_empty());
    // -o onto the capture itself is refused and the capture survives.
    let o = run(&[&s(&good), "-o", &s(&good)]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("-o"));
    assert_eq!(std::fs::read(&good).unwrap(), bytes);
    // A carrier the file's rate cannot carry.
    expect_failure(&[&s(&good), "--carrier-hz", "17000"], &s(&good), "too low");
}

#[test]
fn bad_arguments_fail_before_reading() {
    let o = run(&["/nonexistent.wav", "--interval", "0"]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.contains("--interval") && !e.contains("nonexistent"),
        "{e}"
    );
    // Valid but nothing to report: a header, a warning, success.
    let dir = tmp_dir("args");
    let path = dir.join("cap.wav");
    write_wav(&path, &capture()[..3 * 4000], 16, false, 3, FS);
    let o = run(&[path.to_str().unwrap(), "--first-emission", "50"]);
    assert!(o.status.success());
    assert_eq!(stdout(&o).lines().count(), 1);
    assert!(stderr(&o).contains("warning") && stderr(&o).contains("cap.wav"));
    let o = run(&["x.wav", "--format", "xml"]);
    assert!(!o.status.success());
    assert!(o.stdout.is_empty());
}

#[test]
fn mangled_files_never_panic_the_binary() {
    // A valid capture with random bytes overwritten / cut: the binary either
    // succeeds with a CSV or fails with one line; never a panic.
    let dir = tmp_dir("mangled");
    let good = dir.join("good.wav");
    write_wav(&good, &capture()[..3 * 12_000], 16, false, 3, FS);
    let bytes = std::fs::read(&good).unwrap();
    let mut rng = Rng::new(9);
    let (mut ok, mut failed) = (0, 0);
    for case in 0..40 {
        let mut b = bytes.clone();
        for _ in 0..1 + case % 4 {
            let at = (rng.uniform() * 80.0) as usize;
            b[at] = (rng.uniform() * 256.0) as u8;
        }
        if case % 3 == 0 {
            b.truncate((rng.uniform() * b.len() as f64) as usize);
        }
        let path = dir.join(format!("m{case}.wav"));
        std::fs::write(&path, &b).unwrap();
        let o = run(&[path.to_str().unwrap()]);
        let e = stderr(&o);
        assert!(!e.contains("panicked"), "case {case}: {e}");
        if o.status.success() {
            ok += 1;
            assert!(stdout(&o).starts_with("ping,emission_s,"));
        } else {
            failed += 1;
            assert!(o.stdout.is_empty(), "case {case}");
            assert_eq!(e.trim_end().lines().count(), 1, "case {case}: {e}");
            assert!(e.contains(path.to_str().unwrap()), "case {case}: {e}");
        }
    }
    assert!(ok > 0 && failed > 0, "{ok} succeeded, {failed} failed");
}

#[test]
fn smoothed_columns_follow_the_valid_triples() {
    let dir = tmp_dir("smooth");
    let path = dir.join("cap.wav");
    write_wav(&path, &capture(), 16, false, 3, FS);
    let p = path.to_str().unwrap();
    let plain = run(&[p]);
    assert!(!stdout(&plain).lines().next().unwrap().contains("smooth"));
    let rows = parse_csv(&stdout(&plain));

    // Eq. (4) with N = 4: one mean per 4 valid triples, on the 4th.
    let o = run(&[p, "--smooth", "block", "--smooth-n", "4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let s1 = header.iter().position(|h| *h == "smooth_rho1_m").unwrap();
    let mut pending = Vec::new();
    let mut outputs = 0;
    for (line, r) in text.lines().skip(1).zip(&rows) {
        let f: Vec<&str> = line.split(',').collect();
        if r.valid {
            pending.push(r.rho[0].unwrap());
        }
        if pending.len() == 4 {
            let mean = pending.iter().sum::<f64>() / 4.0;
            let got: f64 = f[s1].parse().unwrap();
            assert!(
                (got - mean).abs() < 2e-4,
                "ping {}: {got} vs {mean}",
                r.ping
            );
            pending.clear();
            outputs += 1;
        } else {
            assert!(f[s1].is_empty(), "ping {}", r.ping);
        }
    }
    assert_eq!(outputs, (PINGS - 2) / 4);

    // Alpha-beta: a value on every valid row, none on rejected rows.
    let o = run(&[p, "--smooth", "alpha-beta", "--format", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    for (obj, r) in v.as_array().unwrap().iter().zip(&rows) {
        assert_eq!(!obj["smoothed_rho_m"].is_null(), r.valid, "ping {}", r.ping);
        if r.valid {
            let s = obj["smoothed_rho_m"][2].as_f64().unwrap();
            assert!((s - RANGES_M[2]).abs() < 0.06, "ping {}: {s}", r.ping);
        }
    }
    let o = run(&[p, "--smooth", "sliding", "--smooth-n", "0"]);
    assert!(!o.status.success() && stderr(&o).contains("--smooth-n"));
}

#[test]
fn wider_recorder_files_need_channels() {
    let dir = tmp_dir("wide");
    let x = capture();
    let three = dir.join("three.wav");
    write_wav(&three, &x, 24, false, 3, FS);
    // A 5-channel recorder file: A on 2, B on 1, C on 4; 0 silent, 3 noise.
    let wide = dir.join("wide.wav");
    let spec = hound::WavSpec {
        channels: 5,
        sample_rate: FS,
        bits_per_sample: 24,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::create(&wide, spec).unwrap();
    let full = f64::from(1u32 << 23);
    let q = |v: f64| (v * full).round().clamp(-full, full - 1.0) as i32;
    let mut rng = Rng::new(7);
    for f in x.chunks_exact(3) {
        for v in [0.0, f[1], f[0], 0.3 * rng.gaussian(), f[2]] {
            w.write_sample(q(v)).unwrap();
        }
    }
    w.finalize().unwrap();
    let o = run(&[three.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let want = stdout(&o);
    let o = run(&[wide.to_str().unwrap(), "--channels", "2,1,4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o), want, "the selected channels are the capture");
    let w = wide.to_str().unwrap();
    expect_failure(&[w], "wide.wav", "--channels");
    expect_failure(
        &[w, "--channels", "2,1,5"],
        "wide.wav",
        "channel 5 does not exist",
    );
    // Flag errors come from clap (its own multi-line message).
    for (arg, what) in [("2,2,4", "must differ"), ("2,1", "three channels")] {
        let o = run(&[w, "--channels", arg]);
        assert!(!o.status.success() && o.stdout.is_empty());
        let e = stderr(&o);
        assert!(e.contains("--channels") && e.contains(what), "{e}");
    }
}

/// `-o` onto an existing device or pipe writes into it: renaming the
/// spooled rows onto it (as onto a regular file) would replace it with a
/// regular file (`-o /dev/null` once turned this machine's `/dev/null` into
/// one). A FIFO stands in for the device: it must stay a FIFO and carry
/// exactly the rows stdout gets.
#[cfg(unix)]
#[test]
fn output_onto_a_pipe_writes_into_it() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tmp_dir("fifo");
    let path = dir.join("cap.wav");
    write_wav(&path, &capture(), 16, false, 3, FS);
    let p = path.to_str().unwrap();
    let fifo = dir.join("rows.fifo");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("mkfifo unavailable: skipped");
        return;
    }
    let want = run(&[p]);
    assert!(want.status.success(), "{}", stderr(&want));
    // Opening the read end waits for a writer (forever, if the run
    // replaced the FIFO instead: so the type is checked first).
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    let status = bin()
        .args(["analyze", p, "-o", fifo.to_str().unwrap()])
        .stderr(std::process::Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());
    assert!(
        std::fs::metadata(&fifo).unwrap().file_type().is_fifo(),
        "the FIFO was replaced"
    );
    assert_eq!(reader.join().unwrap(), want.stdout);
}

/// The later-path gate (`--max-range-rate`): channel A 1.5 m later than its
/// track on ping 7, after pings all three channels agreed on, is a later
/// path and reported missing by default; with the gate off it is reported
/// as measured and the triangle check rejects the triple.
#[test]
fn a_later_arrival_off_the_track_is_missing_unless_the_gate_is_off() {
    let dir = tmp_dir("rate");
    let path = dir.join("cap.wav");
    write_wav(&path, &capture_with_outlier(7), 16, false, 3, FS);
    let p = path.to_str().unwrap();
    let on = parse_csv(&stdout(&run(&[p])));
    assert_eq!(on[7].rho[0], None);
    assert_eq!(on[7].reason, "missing");
    let off = parse_csv(&stdout(&run(&[p, "--max-range-rate", "0"])));
    let r = off[7].rho[0].expect("measured with the gate off");
    assert!((r - OUTLIER_RHO1_M).abs() < 0.03, "{r}");
    assert_eq!(off[7].reason, "triangle");
    // Every other ping is the same either way.
    for k in (0..PINGS).filter(|&k| k != 7) {
        assert_eq!(on[k].rho, off[k].rho, "ping {k}");
    }
    let bad = run(&[p, "--max-range-rate=-2"]);
    assert!(!bad.status.success());
    assert!(
        stderr(&bad).contains("--max-range-rate"),
        "{}",
        stderr(&bad)
    );
}
