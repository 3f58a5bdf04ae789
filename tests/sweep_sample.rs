//! CI's fixed-seed sample of the randomized scenario sweep (issue 8 item 8,
//! `tracking_buoy::synth::sweep`): 50 scenarios per class, 2 s (10 pings)
//! each, drawn from seed 2026 out of the stated physical ranges, scored
//! against the synthesizer's exact truth. Each class asserts the levels
//! measured on this sample plus a margin, so a regression of the core fails
//! CI; the goal for the class is printed beside it (met, or a known
//! miss with the measured value).
//!
//! The same scenarios as `cargo run --profile fastrel --example sweep --
//! --scenarios 250 --seed 2026` (scenario `i` has class `i % 5`); the full
//! sweep (thousands) is in docs/ranging.md. Re-measure after a change to the
//! core with `cargo test --test sweep_sample -- --nocapture`: each test
//! prints its class's measured levels.
//!
//! Margins: detection 2 percentage points below the measured rate; counts of
//! false fixes and of false triples passing the eq. (1)–(3) check (session
//! 13, measured 0 / 0 / 1 / 1 / 0 in the class order below) 15 % (at least
//! 3) above the measured count, rounded up; p95, max and
//! RMSE/CRB 25 % above the measured value (a 50-scenario class's p95 moves by
//! about that when one scenario's geometry changes outcome). Invented fixes
//! (noise-only windows) must stay at the measured 0.

use tracking_buoy::synth::sweep::{
    run_serial, summarize, ClassSummary, ScenarioScore, SweepClass, SweepScenario, CLASSES,
};

const SEED: u64 = 2026;
const PER_CLASS: u64 = 50;
const SECONDS: f64 = 2.0;

/// Asserted limits of one class.
struct Levels {
    /// Detected / emitted channel-pings, at least.
    min_detection: f64,
    /// Fixes more than 0.5 m off, at most.
    max_false_fixes: usize,
    /// Triples passing the eq. (1)–(3) check with a range more than 0.5 m
    /// off (wrong fixes that reach geolocation), at most.
    max_false_triples: usize,
    /// 95th percentile of |error|, m, at most.
    max_p95_m: f64,
    /// Largest |error|, m, at most.
    max_max_m: f64,
    /// RMS of error/CRB over the shaped pulses, at most.
    max_rmse_over_crb: f64,
}

/// The goal for a class, for the printed verdict.
struct Goal {
    min_detection: f64,
    max_false_fixes: usize,
    max_p95_m: f64,
    max_rmse_over_crb: f64,
}

// Measured on the merged core of session 3 plus the `detect` branch
// (earlier-onset search at every sample rate, its fits ending at the later
// path, its two-path grid moved earlier while the start is unbracketed,
// the leading-edge score on carrier energy only, a clean arrival later than
// a start two channels agree on replaced by the start its own samples hold
// in their band): the values in the comments. Before it: shallow 91.53 % / 15 false / p95 10.50 cm / max
// 3.87 m; overhead 98.39 % / 37 false / p95 11.57 cm / max 11.34 m; harbour
// 67.49 % / 83 false / p95 5.74 m / max 19.69 m. Open and clipped are
// unchanged.

/// Open water. Measured: detection 100.00 %, 0 false, p95 3.58 cm, max
/// 16.37 cm, RMSE/CRB 1.04 (p95 3.75 cm before session 11's single-path
/// search past its upper edge, which mends full-rate rectangular draws).
const OPEN: Levels = Levels {
    min_detection: 0.98,
    max_false_fixes: 3,
    max_false_triples: 3,
    max_p95_m: 0.045,
    max_max_m: 0.205,
    max_rmse_over_crb: 1.30,
};
/// Shallow water. Measured: detection 99.52 % (92.82 % before session
/// 13's third path, `Decider::third_path`: a bottom echo inside the pulse
/// behind a surface echo a few samples late), 0 false, p95 8.92 cm (9.32
/// before), max 44.72 cm, RMSE/CRB 1.72 (1.74 before; 100 % on the 24
/// draws whose echo delays lie in the stated ranges, asserted at
/// the goal below).
const SHALLOW: Levels = Levels {
    min_detection: 0.975,
    max_false_fixes: 3,
    max_false_triples: 3,
    max_p95_m: 0.1115,
    max_max_m: 0.60,
    max_rmse_over_crb: 2.15,
};
/// Overhead. Measured: detection 99.40 %, 1 false, p95 5.90 cm, max
/// 54.9 cm, RMSE/CRB 1.44 (session 9: the earlier-onset threshold at the
/// lookback's 1e-4 false-alarm level; before it 99.07 %, 3 false, p95
/// 5.91 cm, max 1.72 m, RMSE/CRB 2.52; session 7: the later-path rule, the
/// two-path hypothesis on the unmasked samples and its brackets following
/// the start; before: 99.07 %, 3 false, p95 6.91 cm, RMSE/CRB 2.64).
const OVERHEAD: Levels = Levels {
    min_detection: 0.970,
    max_false_fixes: 3,
    max_false_triples: 3,
    max_p95_m: 0.074,
    max_max_m: 0.69,
    max_rmse_over_crb: 1.80,
};
/// Harbour. Measured: detection 98.61 % (1201 fixes), 4 false, p95
/// 9.19 cm, max 7.74 m, RMSE/CRB 2.82, 0 invented (session 9: the
/// earlier-onset threshold at the lookback's 1e-4 false-alarm level, then
/// a clean later path weaker than a pulse two channels agree on reported
/// missing, `consistency::later_path_is_weaker`: 98.92 %, 6 false, p95
/// 9.76 cm, RMSE/CRB 11.37 between the two; before both 98.60 % (1201
/// fixes), 8 false, p95 9.79 cm, RMSE/CRB 15.96),
/// with session 7's
/// later-path rule (without its "only a track gates" condition: 98.36 %,
/// 5 false, RMSE/CRB 11.4; before the rule: 98.85 %, 9 false), the in-band
/// front end (`ranging::front_end`) and the white noise level in its
/// windows (before that level: 98.60 %, 12 false, p95 8.47 cm, max 9.49 m;
/// before the front end 67.98 %, 44 false, p95 2.14 m, max 19.68 m,
/// RMSE/CRB 261).
const HARBOUR: Levels = Levels {
    // Issue 8's goal itself (session 13: met on the full seed-1 sweep,
    // 97.1 %), 1.6 points under this sample's 98.61 %.
    min_detection: 0.97,
    max_false_fixes: 6,
    max_false_triples: 3,
    max_p95_m: 0.115,
    max_max_m: 9.7,
    max_rmse_over_crb: 3.5,
};
/// Clipped (1–4× full scale, int16). Measured with the censored-data ML
/// delay (`ranging::censored`, session 7): detection 100.00 %, 0 false, p95
/// 2.55 cm, max 7.70 cm, RMSE/CRB (censored-data bound) 1.05 (session
/// 11's single-path search past its upper edge: p95 2.61 cm and max 12.68
/// cm before, a rectangular tone at a full-rate coarse lag; before the
/// censored fit p95 2.97 cm, RMSE/CRB 1.40). The ratio is asserted at the
/// issue's goal, 1.2 (14 % above the measured 1.05).
const CLIPPED: Levels = Levels {
    min_detection: 0.98,
    max_false_fixes: 3,
    max_false_triples: 3,
    max_p95_m: 0.0319,
    max_max_m: 0.097,
    max_rmse_over_crb: 1.20,
};

/// Issue 8: items 7 (open: RMSE ≤ 1.5× CRB from 6 dB), 2 (shallow: no
/// later-path fix, p95 ≤ 3 cm, ≥ 99 %), 3 (overhead: 100 %, p95 ≤ 3 cm),
/// 4 (harbour: ≥ 97 %, p95 ≤ 3 cm, none above 0.5 m), 5 (clipped: within
/// 1.2× the censored-data bound).
fn goal(class: SweepClass) -> Goal {
    let any = f64::INFINITY;
    match class {
        SweepClass::Open => Goal {
            min_detection: 1.0,
            max_false_fixes: 0,
            max_p95_m: any,
            max_rmse_over_crb: 1.5,
        },
        SweepClass::Shallow => Goal {
            min_detection: 0.99,
            max_false_fixes: 0,
            max_p95_m: 0.03,
            max_rmse_over_crb: any,
        },
        SweepClass::Overhead => Goal {
            min_detection: 1.0,
            max_false_fixes: 0,
            max_p95_m: 0.03,
            max_rmse_over_crb: any,
        },
        SweepClass::Harbour => Goal {
            min_detection: 0.97,
            max_false_fixes: 0,
            max_p95_m: 0.03,
            max_rmse_over_crb: any,
        },
        SweepClass::Clipped => Goal {
            min_detection: 1.0,
            max_false_fixes: 0,
            max_p95_m: any,
            max_rmse_over_crb: 1.2,
        },
    }
}

/// The class's scenarios of the sample, scored.
fn measure(class: SweepClass) -> Vec<(SweepScenario, ScenarioScore)> {
    let k = CLASSES.iter().position(|&c| c == class).unwrap() as u64;
    let indices = (0..PER_CLASS).map(|j| k + CLASSES.len() as u64 * j);
    let rows = run_serial(SEED, indices, SECONDS).expect("every draw is a valid scenario");
    assert!(rows.iter().all(|r| r.0.class == class));
    rows
}

/// Asserts the class's levels; returns its scored scenarios.
fn check(class: SweepClass, lim: &Levels) -> Vec<(SweepScenario, ScenarioScore)> {
    let rows = measure(class);
    let s: ClassSummary = summarize(rows.iter());
    let g = goal(class);
    let ratio_ok = |limit: f64| !s.rmse_over_crb.is_finite() || s.rmse_over_crb <= limit;
    let goal_met = s.detection >= g.min_detection
        && s.false_fixes <= g.max_false_fixes
        && s.p95_m <= g.max_p95_m
        && ratio_ok(g.max_rmse_over_crb)
        && s.invented == 0;
    println!(
        "{}: {} scenarios, {} fixes, detection {:.2} %, {} false, {} false of {} checked triples, {} invented / {} silent, p95 {:.2} cm, max {:.2} cm, RMSE {:.2} cm, RMSE/CRB {:.2}; issue 8 goal {}",
        class.name(),
        s.scenarios,
        s.fixes,
        s.detection * 100.0,
        s.false_fixes,
        s.false_triples,
        s.checked_triples,
        s.invented,
        s.silent,
        s.p95_m * 100.0,
        s.max_m * 100.0,
        s.rmse_m * 100.0,
        s.rmse_over_crb,
        if goal_met { "met" } else { "KNOWN MISS" }
    );
    assert_eq!(s.scenarios as u64, PER_CLASS);
    assert!(s.fixes >= 500, "{} fixes", s.fixes);
    assert!(s.silent > 0, "the sample has noise-only windows");
    assert_eq!(s.invented, 0, "fixes in noise-only windows");
    assert!(
        s.detection >= lim.min_detection,
        "detection {}",
        s.detection
    );
    assert!(
        s.false_fixes <= lim.max_false_fixes,
        "{} false fixes",
        s.false_fixes
    );
    assert!(
        s.false_triples <= lim.max_false_triples,
        "{} false triples of {} passing the check",
        s.false_triples,
        s.checked_triples
    );
    assert!(s.p95_m <= lim.max_p95_m, "p95 {} m", s.p95_m);
    assert!(s.max_m <= lim.max_max_m, "max {} m", s.max_m);
    assert!(s.rmse_over_crb.is_finite(), "the sample has shaped pulses");
    assert!(
        s.rmse_over_crb <= lim.max_rmse_over_crb,
        "RMSE/CRB {}",
        s.rmse_over_crb
    );
    rows
}

#[test]
fn open_water() {
    check(SweepClass::Open, &OPEN);
}

#[test]
fn shallow_water() {
    let rows = check(SweepClass::Shallow, &SHALLOW);
    // Issue 8 item 2's ≥ 99 % detected, asserted at the goal itself on the
    // draws whose echo delays lie in its stated ranges (measured: 100.00 %
    // of the 24 draws here, session 13; 99.5 % of 168 on the full seed-1
    // sweep).
    let stated: Vec<_> = rows
        .into_iter()
        .filter(|r| r.1.in_stated_echo_ranges())
        .collect();
    let s = summarize(stated.iter());
    println!(
        "shallow, stated echo ranges: {} scenarios, detection {:.2} %, {} false",
        s.scenarios,
        s.detection * 100.0,
        s.false_fixes
    );
    assert!(s.scenarios >= 20, "{} stated draws", s.scenarios);
    assert!(s.detection >= 0.99, "detection {}", s.detection);
}

#[test]
fn overhead() {
    check(SweepClass::Overhead, &OVERHEAD);
}

#[test]
fn harbour() {
    check(SweepClass::Harbour, &HARBOUR);
}

#[test]
fn clipped() {
    check(SweepClass::Clipped, &CLIPPED);
}

/// The harbour draws of the full sweep (seed 1) whose false fixes were two
/// channels on one shrimp click, 23–60 m ahead of the pulse, confirmed by
/// a `Marginal` fit (`consistency::confirms_an_earlier_arrival`, session
/// 10): 2 false fixes each before that rule, none now (largest errors
/// 2.2–5.3 cm measured).
#[test]
fn harbour_click_pairs_are_not_confirmed() {
    let rows = run_serial(1, [653, 948, 1258, 1613].into_iter(), SECONDS).expect("valid scenarios");
    for (sc, s) in &rows {
        assert_eq!(sc.class, SweepClass::Harbour);
        assert_eq!(
            s.false_fixes, 0,
            "index {}: {} false fixes",
            sc.index, s.false_fixes
        );
        assert!(
            s.max_abs_m() < 0.1,
            "index {}: max {} m",
            sc.index,
            s.max_abs_m()
        );
    }
}
