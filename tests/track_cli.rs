//! `tracking-buoy track` and `tracking-buoy trial` end to end, on the
//! synthesized trial shipped in `fixtures/` (see fixtures/README.md).
#![cfg(feature = "cli")]

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

use tracking_buoy::geo::ecef::{ecef_delta_to_ned, geodetic_to_ecef};
use tracking_buoy::geo::Ellipsoid;

const FIX: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/fixtures/trial/trial_short");
const START: &str = "2026-03-14T02:10:00.013Z";

fn run(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tracking-buoy"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

fn track(out: &Path, extra: &[&str], gnss: &str, depth: &str) -> (i32, String, String) {
    let wav = format!("{FIX}.wav");
    let mut a = vec![
        "track",
        "--wav",
        &wav,
        "--gnss",
        gnss,
        "--depth",
        depth,
        "--out",
        out.to_str().unwrap(),
    ];
    a.extend_from_slice(extra);
    run(&a)
}

#[test]
fn the_fixture_trial_gives_a_track_close_to_its_truth() {
    let dir = tempfile::tempdir().unwrap();
    let gnss = format!("{FIX}.nmea");
    let depth = format!("{FIX}_depth.csv");
    let (code, stdout, stderr) = track(
        dir.path(),
        &[
            "--wav-start",
            START,
            "--clock-ppm",
            "-87",
            "--antenna-offset",
            "0.1,-0.2,1.2",
        ],
        &gnss,
        &depth,
    );
    assert_eq!(code, 0, "{stderr}");
    assert!(
        stdout.contains("pings 59") && stdout.contains("clock: --clock-ppm -87"),
        "{stdout}"
    );
    for f in [
        "track.csv",
        "track.geojson",
        "track.gpx",
        "fixes.nmea",
        "map.png",
        "ranges.png",
        "snr.png",
        "error.png",
        "clock.png",
        "report.html",
    ] {
        assert!(dir.path().join(f).metadata().unwrap().len() > 0, "{f}");
    }
    let report = std::fs::read_to_string(dir.path().join("report.html")).unwrap();
    assert!(report.contains("data:image/png;base64,") && !report.contains("src=\"http"));
    let gj: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("track.geojson")).unwrap())
            .unwrap();
    assert_eq!(gj["type"], "FeatureCollection");
    // Truth by ping.
    let truth_text = std::fs::read_to_string(format!("{FIX}.truth.csv")).unwrap();
    let truth: HashMap<u64, [f64; 3]> = truth_text
        .lines()
        .skip(1)
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let f = |i: usize| c[i].parse::<f64>().unwrap();
            (c[0].parse().unwrap(), [f(2), f(3), f(4)])
        })
        .collect();
    let csv = std::fs::read_to_string(dir.path().join("track.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    for col in [
        "time_utc",
        "uuv_lat_deg",
        "uuv_lon_deg",
        "uuv_alt_m",
        "method",
        "h_acc_m",
    ] {
        assert!(head.contains(&col), "{col}");
    }
    let idx = |n: &str| head.iter().position(|c| *c == n).unwrap();
    let (mut h2, mut v2, mut n) = (0.0, 0.0, 0);
    let ell = Ellipsoid::WGS84;
    for l in lines {
        let c: Vec<&str> = l.split(',').collect();
        assert_eq!(c[idx("time_utc")].len(), 24, "ISO 8601 with ms: {l}");
        if c[idx("method")] != "fix3d" || c[idx("status")] != "fix" {
            continue;
        }
        let t = truth[&c[idx("ping")].parse::<u64>().unwrap()];
        let f = |n: &str| c[idx(n)].parse::<f64>().unwrap();
        let a = geodetic_to_ecef(&ell, t[0], t[1], t[2]);
        let b = geodetic_to_ecef(&ell, f("uuv_lat_deg"), f("uuv_lon_deg"), f("uuv_alt_m"));
        let d = ecef_delta_to_ned(t[0], t[1], [b[0] - a[0], b[1] - a[1], b[2] - a[2]]);
        h2 += d[0] * d[0] + d[1] * d[1];
        v2 += d[2] * d[2];
        n += 1;
    }
    let (h, v) = ((h2 / n as f64).sqrt(), (v2 / n as f64).sqrt());
    println!("fixture: {n} fix3d fixes, horizontal RMS {h:.4} m, vertical RMS {v:.4} m");
    // Measured 57 fixes, horizontal RMS 5.9 cm, vertical 0.9 cm (the 12 s
    // fixture races the buoy from 8 to 20 m in 1.5 s; the goals
    // per leg are asserted on the 100 s trial in tests/track_trial.rs).
    assert!(n >= 52, "{n}");
    assert!(h <= 0.07, "horizontal RMS {h}");
    assert!(v <= 0.02, "vertical RMS {v}");
    let nmea = std::fs::read_to_string(dir.path().join("fixes.nmea")).unwrap();
    assert!(nmea.lines().any(|l| l.starts_with("$PSIMSSB,")) && nmea.contains("\r\n"));
}

#[test]
fn bad_inputs_are_named_with_their_time_ranges() {
    let dir = tempfile::tempdir().unwrap();
    let gnss = format!("{FIX}.nmea");
    let depth = format!("{FIX}_depth.csv");
    let empty = dir.path().join("empty.csv");
    std::fs::write(&empty, "").unwrap();
    let (code, _, err) = track(
        &dir.path().join("a"),
        &["--wav-start", START],
        &gnss,
        empty.to_str().unwrap(),
    );
    assert_eq!(code, 1);
    assert!(
        err.contains("empty.csv") && err.contains("empty") && err.contains("02:10:00.013Z"),
        "{err}"
    );
    let short = dir.path().join("short.nmea");
    let text = std::fs::read_to_string(&gnss).unwrap();
    std::fs::write(
        &short,
        text.lines().take(40).collect::<Vec<_>>().join("\r\n"),
    )
    .unwrap();
    let (code, _, err) = track(
        &dir.path().join("b"),
        &["--wav-start", START],
        short.to_str().unwrap(),
        &depth,
    );
    assert_eq!(code, 1);
    assert!(
        err.contains("short.nmea") && err.contains("does not cover") && err.contains("02:09:58"),
        "{err}"
    );
    let (code, _, err) = track(&dir.path().join("c"), &[], &gnss, &depth);
    assert_eq!(code, 1);
    assert!(err.contains("--wav-start"), "{err}");
    // Emissions 5 ms later than the beacon's: ranges 7.5 m short, shorter
    // than the UUV's depth while it is near: named as a clock mismatch.
    let (code, out, err) = track(
        &dir.path().join("d"),
        &[
            "--wav-start",
            START,
            "--emission-epoch",
            "2026-03-14T00:00:00.005Z",
            "--no-plots",
        ],
        &gnss,
        &depth,
    );
    assert!(
        out.contains("clock_mismatch") || err.contains("clock mismatch"),
        "{code} {out} {err}"
    );
}

#[test]
fn the_fixture_is_what_the_trial_command_writes() {
    let dir = tempfile::tempdir().unwrap();
    let (code, _, err) = run(&[
        "trial",
        "--out",
        dir.path().to_str().unwrap(),
        "--stem",
        "trial_short",
        "--preset",
        "short",
    ]);
    assert_eq!(code, 0, "{err}");
    for ext in [".wav", ".nmea", "_depth.csv", ".truth.csv"] {
        let a = std::fs::read(dir.path().join(format!("trial_short{ext}"))).unwrap();
        let b = std::fs::read(format!("{FIX}{ext}")).unwrap();
        assert!(a == b, "fixtures/trial/trial_short{ext} differs from `tracking-buoy trial`: regenerate it (fixtures/README.md)");
    }
}
