//! `tracking-buoy locate` run as a user would: the built binary.
// The built binary / module needs the `cli` feature (`cargo test --no-default-features` skips this file).
#![cfg(feature = "cli")]

use geographiclib_rs::{DirectGeodesic, Geodesic};
use std::process::Command;
use tracking_buoy::geo::reduce_to_ellipsoid_m;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_tracking-buoy"))
        .arg("locate")
        .args(args)
        .output()
        .expect("run tracking-buoy");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Parses the two-line CSV into (header columns, row fields).
fn csv(stdout: &str) -> (Vec<String>, Vec<String>) {
    let mut lines = stdout.lines();
    let h = lines
        .next()
        .expect("header")
        .split(',')
        .map(str::to_owned)
        .collect();
    let r = lines
        .next()
        .expect("row")
        .split(',')
        .map(str::to_owned)
        .collect();
    assert!(lines.next().is_none(), "exactly one row: {stdout}");
    (h, r)
}

fn field(h: &[String], r: &[String], name: &str) -> f64 {
    let i = h
        .iter()
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name}"));
    r[i].parse().unwrap()
}

fn decimals(r: &[String], i: usize) -> usize {
    r[i].split('.').nth(1).map_or(0, str::len)
}

#[test]
fn southern_hemisphere_fix_matches_geographiclib() {
    let (ok, out, err) = run(&[
        "--lat",
        "-33.9",
        "--lon",
        "151.2",
        "--alt",
        "20",
        "--yaw",
        "45",
        "--rho1",
        "50",
        "--depth",
        "30",
        "--lever-arm",
        "0.5",
    ]);
    assert!(ok, "{err}");
    let (h, r) = csv(&out);
    assert!(out.starts_with("lat_deg,lon_deg,alt_m"), "{out}");
    assert!(
        decimals(&r, 0) >= 9 && decimals(&r, 1) >= 9 && decimals(&r, 2) >= 4,
        "{out}"
    );
    // e = 0.5 + √(50² − 30²) = 40.5 m at 45°.
    let e = 40.5;
    let s = reduce_to_ellipsoid_m(-33.9, 45.0, e, 20.0);
    let (lat2, lon2): (f64, f64) = Geodesic::wgs84().direct(-33.9, 151.2, 45.0, s);
    let lat = field(&h, &r, "lat_deg");
    let lon = field(&h, &r, "lon_deg");
    assert!((lat - lat2).abs() < 1e-9, "{lat} vs {lat2}");
    assert!((lon - lon2).abs() < 1e-9, "{lon} vs {lon2}");
    assert_eq!(field(&h, &r, "alt_m"), -10.0);
    assert!((field(&h, &r, "horizontal_m") - 40.5).abs() < 1e-4);
}

#[test]
fn paper_model_is_selectable_and_differs_by_its_known_scale_error() {
    let args = [
        "--lat", "45", "--lon", "7", "--alt", "0", "--yaw", "0", "--rho1", "1000", "--depth", "0",
    ];
    let (_, w, _) = run(&args);
    let mut p_args = args.to_vec();
    p_args.extend(["--geodesy", "paper"]);
    let (ok, p, err) = run(&p_args);
    assert!(ok, "{err}");
    let (hw, rw) = csv(&w);
    let (hp, rp) = csv(&p);
    assert!(rp.last().unwrap() == "paper" && rw.last().unwrap() == "wgs84");
    // At 45° the paper's Ec is 0.34 % larger than the meridian radius: 3.4 m short per km.
    let dlat_m = (field(&hp, &rp, "lat_deg") - field(&hw, &rw, "lat_deg")) * 111_132.0;
    assert!((dlat_m + 3.37).abs() < 0.1, "{dlat_m}");
}

#[test]
fn antimeridian_longitude_is_normalised() {
    let (ok, out, err) = run(&[
        "--lat",
        "-16.5",
        "--lon",
        "179.99999",
        "--alt",
        "0",
        "--yaw",
        "90",
        "--rho1",
        "100",
        "--depth",
        "10",
    ]);
    assert!(ok, "{err}");
    let (h, r) = csv(&out);
    let lon = field(&h, &r, "lon_deg");
    assert!((-180.0..-179.99).contains(&lon), "{lon}");
}

#[test]
fn slightly_short_range_clamps_to_the_lever_arm() {
    let (ok, out, err) = run(&[
        "--lat",
        "10",
        "--lon",
        "20",
        "--alt",
        "1",
        "--yaw",
        "90",
        "--rho1",
        "29.4",
        "--depth",
        "30",
        "--lever-arm",
        "0.7",
    ]);
    assert!(ok, "{err}");
    let (h, r) = csv(&out);
    assert!((field(&h, &r, "horizontal_m") - 0.7).abs() < 1e-9);
    assert!((field(&h, &r, "east_m") - 0.7).abs() < 1e-9);
    assert!(err.contains("clamped"), "{err}");
}

#[test]
fn invalid_input_is_one_clear_line_and_non_zero_exit() {
    let base = ["--lon", "0", "--alt", "0", "--yaw", "0", "--depth", "30"];
    let cases: [(&[&str], &str); 7] = [
        (&["--lat", "91", "--rho1", "40"], "--lat"),
        (&["--lat", "-90.5", "--rho1", "40"], "--lat"),
        (&["--lat", "NaN", "--rho1", "40"], "--lat"),
        (&["--lat", "0", "--rho1", "inf"], "--rho1"),
        (&["--lat", "0", "--rho1", "28.9"], "shorter than --depth"),
        (
            &["--lat", "0", "--rho1", "40", "--geodesy", "wgs72"],
            "--geodesy",
        ),
        (&["--lat", "0", "--rho1", "-40"], "--rho1"),
    ];
    for (extra, needle) in cases {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        let (ok, out, err) = run(&args);
        assert!(!ok, "{args:?} should fail: {out}");
        assert!(out.is_empty(), "{args:?}: {out}");
        assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let (ok, _, err) = run(&[
        "--lat", "0", "--lon", "0", "--alt", "0", "--yaw", "nan", "--rho1", "40", "--depth", "30",
    ]);
    assert!(!ok && err.contains("--yaw"), "{err}");
    let (ok, _, err) = run(&[
        "--lat", "0", "--lon", "0", "--alt", "0", "--yaw", "0", "--rho1", "40", "--depth", "-3",
    ]);
    assert!(!ok && err.contains("--depth"), "{err}");
}

#[test]
fn negative_values_parse_as_typed() {
    // Negative yaw, longitude, altitude and lever arm, written the way people type them.
    let (ok, out, err) = run(&[
        "--lat",
        "-33.9",
        "--lon",
        "-70.5",
        "--alt",
        "-2.5",
        "--yaw",
        "-90",
        "--rho1",
        "50",
        "--depth",
        "30",
        "--lever-arm",
        "-0.5",
    ]);
    assert!(ok, "{err}");
    let (h, r) = csv(&out);
    // e = −0.5 + 40 = 39.5 m toward the west.
    assert!((field(&h, &r, "east_m") + 39.5).abs() < 1e-9, "{out}");
    assert!(field(&h, &r, "lon_deg") < -70.5);
    assert_eq!(field(&h, &r, "alt_m"), -32.5);
}
