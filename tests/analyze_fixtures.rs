//! `tracking-buoy analyze` on the shipped fixtures, against their truth
//! files: one row per emission with a complete window, ping times, a range
//! exactly where the beacon emitted (no false fix, no invented range),
//! median and largest errors and the count of valid rows at their measured
//! levels (constants below), the clipped capture flagged, and
//! the `valid` column consistent with eq. (1)–(3).
// The built binary / module needs the `cli` feature (`cargo test --no-default-features` skips this file).
#![cfg(feature = "cli")]

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

type Table = Vec<HashMap<String, String>>;

// Per fixture: the largest |error| and the number of valid rows `analyze`
// must give. Errors: the measured max + 30 % (at most the rectangular
// tone's floor: every fixture uses the 1 ms rectangular tone, whose start
// is known only to the sample grid, ±1.5 samples = 5.6 cm when its edge
// samples sit on carrier zero crossings). Valid rows: the measured count,
// which is every row reported (the last emission's window ends with the
// file, so it is not reported). Re-measure with
// `cargo test --test analyze_fixtures -- --nocapture`.

/// white_20db: max 0.0325 m measured; 9 rows, 9 valid.
const WHITE_MAX_M: f64 = 0.042;
const WHITE_VALID: usize = 9;
/// static_280m: max 0.0071 m measured; 4 rows, 4 valid.
const STATIC_MAX_M: f64 = 0.0095;
const STATIC_VALID: usize = 4;
/// dropouts: max 0.0199 m measured; 14 rows, 11 valid (4, 5, 11 missing).
const DROPOUTS_MAX_M: f64 = 0.026;
const DROPOUTS_VALID: usize = 11;
/// harbour: max 0.0443 m measured; 9 rows, 9 valid.
const HARBOUR_MAX_M: f64 = 0.056;
const HARBOUR_VALID: usize = 9;
/// clipped_i16: max 0.0325 m measured; 4 rows, 4 valid.
const CLIPPED_MAX_M: f64 = 0.042;
const CLIPPED_VALID: usize = 4;
/// overhead_multipath: max 0.0190 m measured; 4 rows, 4 valid.
const OVERHEAD_MAX_M: f64 = 0.025;
const OVERHEAD_VALID: usize = 4;
/// shallow_multipath: max 0.0297 m measured; 4 rows, 4 valid.
const SHALLOW_MAX_M: f64 = 0.039;
const SHALLOW_VALID: usize = 4;

fn parse(text: &str) -> Table {
    let mut lines = text.lines();
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    lines
        .map(|l| {
            header
                .iter()
                .cloned()
                .zip(l.split(',').map(String::from))
                .collect()
        })
        .collect()
}

fn analyze(name: &str) -> (Table, Table) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let wav = dir.join(format!("{name}.wav"));
    // Every fixture runs with the default `--envelope auto`. The
    // shallow-multipath fixture's inverted echo 0.134 ms behind the direct
    // path passes as one single-path pulse; fitted with one path the shape
    // estimate learnt resonator:3 from it (median 3.3 cm), and with the
    // estimate's two-path (echo) model it learns the rectangle every
    // fixture has (fixtures/README.md; docs/ranging.md, "The received
    // pulse shape"), asserted here.
    let out = Command::new(env!("CARGO_BIN_EXE_tracking-buoy"))
        .arg("analyze")
        .arg(&wav)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{name}: {stderr}");
    if name == "shallow_multipath" {
        assert!(
            stderr.contains("pulse envelope rect learnt"),
            "{name}: {stderr}"
        );
    }
    let rows = parse(&String::from_utf8(out.stdout).unwrap());
    let truth = parse(&std::fs::read_to_string(dir.join(format!("{name}.truth.csv"))).unwrap());
    (rows, truth)
}

fn num(s: &str) -> Option<f64> {
    (!s.is_empty()).then(|| s.parse().unwrap())
}

/// Checks the invariants and returns the absolute range errors, m.
fn check(name: &str) -> (Table, Vec<f64>) {
    let (rows, truth) = analyze(name);
    assert!(
        rows.len() == truth.len() || rows.len() + 1 == truth.len(),
        "{name}: {} rows for {} emissions",
        rows.len(),
        truth.len()
    );
    let mut errors = Vec::new();
    for (r, t) in rows.iter().zip(&truth) {
        assert_eq!(r["ping"], t["ping"], "{name}");
        let (em, tem) = (
            num(&r["emission_s"]).unwrap(),
            num(&t["emission_s"]).unwrap(),
        );
        assert!((em - tem).abs() < 1e-6, "{name} ping {}", r["ping"]);
        let mut rho = [0.0; 3];
        for c in 1..=3 {
            let key = format!("rho{c}_m");
            match (num(&r[&key]), num(&t[&key])) {
                (Some(m), Some(tr)) => {
                    errors.push((m - tr).abs());
                    rho[c - 1] = m;
                }
                (None, None) => {
                    assert_eq!(r["valid"], "false");
                    assert_eq!(r["reject_reason"], "missing");
                }
                (m, tr) => panic!(
                    "{name} ping {} ch {c}: measured {m:?}, truth {tr:?}",
                    r["ping"]
                ),
            }
        }
        if r["valid"] == "true" {
            assert!(r["reject_reason"].is_empty());
            for (i, j) in [(0, 1), (0, 2), (1, 2)] {
                assert!(
                    (rho[i] - rho[j]).abs() <= 0.6 + 0.1,
                    "{name} ping {}",
                    r["ping"]
                );
            }
        } else {
            assert!(!r["reject_reason"].is_empty());
        }
    }
    errors.sort_by(f64::total_cmp);
    (rows, errors)
}

fn median(e: &[f64]) -> f64 {
    e[e.len() / 2]
}

fn max(e: &[f64]) -> f64 {
    e.last().copied().unwrap_or(f64::NAN)
}

fn valid(rows: &Table) -> usize {
    rows.iter().filter(|r| r["valid"] == "true").count()
}

/// Median and max error within `max_m`, at least `min_valid` valid rows.
fn assert_levels(name: &str, rows: &Table, e: &[f64], max_m: f64, min_valid: usize) {
    println!(
        "{name}: {} rows, {} valid, {} ranges, median {:.4} m, max {:.4} m",
        rows.len(),
        valid(rows),
        e.len(),
        median(e),
        max(e)
    );
    assert!(median(e) < 0.03, "{name}: median error {}", median(e));
    assert!(max(e) < max_m, "{name}: max error {} m", max(e));
    assert!(
        valid(rows) >= min_valid,
        "{name}: {} valid rows, want {min_valid}",
        valid(rows)
    );
}

#[test]
fn white_and_static() {
    for (name, max_m, valid) in [
        ("white_20db", WHITE_MAX_M, WHITE_VALID),
        ("static_280m", STATIC_MAX_M, STATIC_VALID),
    ] {
        let (rows, e) = check(name);
        assert!(rows.iter().all(|r| r["valid"] == "true"), "{name}");
        assert_eq!(e.len(), 3 * rows.len(), "{name}: every channel ranged");
        assert_levels(name, &rows, &e, max_m, valid);
    }
}

#[test]
fn dropouts_give_no_false_fix() {
    let (rows, e) = check("dropouts");
    let missing: Vec<&str> = rows
        .iter()
        .filter(|r| r["reject_reason"] == "missing")
        .map(|r| r["ping"].as_str())
        .collect();
    assert_eq!(missing, ["4", "5", "11"]);
    // The 11 emitted pings reported, every channel, every one valid.
    assert_eq!(e.len(), 3 * DROPOUTS_VALID);
    assert_levels("dropouts", &rows, &e, DROPOUTS_MAX_M, DROPOUTS_VALID);
}

#[test]
fn harbour_clipped_multipath() {
    let (rows, e) = check("harbour");
    assert_levels("harbour", &rows, &e, HARBOUR_MAX_M, HARBOUR_VALID);
    let (rows, e) = check("clipped_i16");
    assert_levels("clipped_i16", &rows, &e, CLIPPED_MAX_M, CLIPPED_VALID);
    assert!(rows.iter().all(|r| r["quality1"] == "clipped"));
    for (name, max_m, min_valid) in [
        ("overhead_multipath", OVERHEAD_MAX_M, OVERHEAD_VALID),
        ("shallow_multipath", SHALLOW_MAX_M, SHALLOW_VALID),
    ] {
        let (rows, e) = check(name);
        assert_levels(name, &rows, &e, max_m, min_valid);
    }
}
