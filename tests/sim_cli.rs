//! `tracking-buoy simulate`: files and columns, and one-line errors.
// The built binary / module needs the `cli` feature (`cargo test --no-default-features` skips this file).
#![cfg(feature = "cli")]

use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_tracking-buoy"))
}

#[test]
fn capture_trace_quick_writes_csv_json_and_png() {
    let dir = std::env::temp_dir().join(format!("tb-sim-cli-{}", std::process::id()));
    let out = bin()
        .args([
            "simulate",
            "capture-trace",
            "--quick",
            "--seeds",
            "2",
            "--mode",
            "ideal",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("x real time"), "{stdout}");
    let csv = std::fs::read_to_string(dir.join("capture_trace.csv")).unwrap();
    assert!(csv.starts_with("seed,t_s,delta_theta_deg,yaw_deg,phase"));
    let json = std::fs::read_to_string(dir.join("capture_trace_summary.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(v["options"]["seeds"], 2);
    assert!(
        v["capture_error_deg"]["mean"].as_f64().unwrap() < 8.0,
        "{json}"
    );
    assert!(
        std::fs::metadata(dir.join("capture_trace.png"))
            .unwrap()
            .len()
            > 10_000
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_arguments_give_one_line_errors() {
    for (args, needle) in [
        (vec!["--seeds", "0"], "--seeds 0"),
        (vec!["--vehicle", "titanic"], "--vehicle titanic"),
        (vec!["--spin-rate", "-1"], "--spin-rate"),
        (vec!["--hs", "NaN"], "--hs"),
    ] {
        let dir = std::env::temp_dir().join("tb-sim-cli-bad");
        let out = bin()
            .args([
                "simulate",
                "capture-trace",
                "--quick",
                "--mode",
                "ideal",
                "--out",
            ])
            .arg(&dir)
            .args(&args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    }
}
