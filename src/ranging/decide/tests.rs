//! Unit tests of the decision: margins, the two-path grid, the rules.

use super::*;
use crate::ranging::config::DetectorChoice;
use crate::waveform::Waveform;

/// Deciders over the rates and envelopes the margins must hold for.
fn deciders() -> Vec<(String, RangingConfig, Decider)> {
    use crate::waveform::Envelope;
    let mut out = vec![];
    for fs in [25e3, 40e3, 48e3, 96e3, 192e3] {
        for wf in [
            Waveform::default(),
            Waveform::default().with_ramps(3e-4),
            Waveform::default().with_envelope(Envelope::Resonator { q: 15.0 }),
        ] {
            let config = RangingConfig {
                sample_rate_hz: fs,
                waveform: wf,
                ..RangingConfig::default()
            };
            let coarse = Coarse::new(&wf, fs, config.detection.detector);
            out.push((
                format!("fs {fs} {wf:?}"),
                config,
                Decider::new(&config, &coarse),
            ));
        }
    }
    out
}

#[test]
fn every_fit_region_fits_the_margins_and_the_scratch() {
    for (name, config, d) in deciders() {
        let sp = d.spans();
        let buf = d.buffers();
        assert_eq!(sp.fits(&buf), Ok(()), "{name}");
        // The scratch the decider allocated holds what `Buffers` says.
        assert!(d.s.y.capacity() as i64 >= buf.region_cap, "{name}");
        assert!(d.s.sn.len() as i64 >= buf.region_cap, "{name}");
        assert!(d.s.grid_sums.capacity() as i64 >= buf.grid_cap, "{name}");
        // An actual window: the earliest and the latest candidate's region
        // inside the samples the stream keeps for it.
        let w = crate::ranging::core::window_for(&config, 3);
        for cq in [w.n0, w.n1 + sp.late_candidate() - 1] {
            let (a, b) = sp.candidate_region(cq);
            assert!(a >= w.n0 - d.pre_raw(), "{name}: starts {a}");
            assert!(b <= w.n1 + d.post_raw(), "{name}: ends {b}");
        }
        // The coarse outputs one lag past the window's last.
        let (_, qb) = d.lag_range(&w);
        assert!(
            qb * sp.step + sp.coarse_span <= w.n1 + d.post_raw(),
            "{name}"
        );
        // The stream margins the core builds hold what they must.
        let ws = (config.window_len_s * config.sample_rate_hz).ceil() as i64;
        let m = StreamMargins::new(&buf, ws, sp.coarse_span, sp.step, 2048, 0);
        assert_eq!(
            m.fits(&buf, ws, sp.coarse_span, sp.step, 2048, 0),
            Ok(()),
            "{name}"
        );
    }
}

#[test]
fn widening_a_span_without_widening_the_buffers_fails_the_check() {
    for (name, _, d) in deciders() {
        let sp = d.spans();
        let buf = d.buffers();
        let miss = |wider: Spans| wider.fits(&buf).map_err(|e| e.what);
        // A wider lead guard: the single-path region starts before the
        // loaded region (and the loaded region before the kept samples).
        let e = miss(Spans {
            lead_g: sp.lead_g + 1,
            ..sp
        });
        assert_eq!(e, Err("samples before the window"), "{name}");
        let e = miss(Spans {
            trail_g: sp.trail_g + 1,
            ..sp
        });
        assert!(
            matches!(e, Err("samples after the window" | "region scratch")),
            "{name}: {e:?}"
        );
        let e = miss(Spans {
            max_delta: sp.max_delta + 1,
            ..sp
        });
        assert!(
            matches!(e, Err("samples after the window" | "region scratch")),
            "{name}: {e:?}"
        );
        let e = miss(Spans {
            lead_len: sp.lead_len + 2,
            ..sp
        });
        assert_eq!(e, Err("two-path grid starts"), "{name}");
        // Buffers one sample short of what the spans need.
        for short in [
            Buffers {
                pre_raw: buf.pre_raw - 1,
                ..buf
            },
            // (`post_raw` holds one sample more than the latest
            // candidate's region reads: the candidate lag is exclusive.)
            Buffers {
                post_raw: buf.post_raw - 2,
                ..buf
            },
            Buffers {
                region_cap: buf.region_cap - 1,
                ..buf
            },
        ] {
            assert!(sp.fits(&short).is_err(), "{name}: {short:?}");
        }
        // The stream margins, built for the decider's buffers, do not hold
        // a pre margin four lags wider (the pad) or a raw buffer short by
        // a sample.
        let (ws, block) = (8000, 2048);
        let m = StreamMargins::new(&buf, ws, sp.coarse_span, sp.step, block, 0);
        let wider = Buffers {
            pre_raw: m.pad + 1,
            ..buf
        };
        assert_eq!(
            m.fits(&wider, ws, sp.coarse_span, sp.step, block, 0)
                .map_err(|e| e.what),
            Err("pad before the first sample"),
            "{name}"
        );
        let short = StreamMargins {
            cap_raw: ws + 2 + buf.pre_raw + buf.post_raw - 1,
            ..m
        };
        assert!(
            short
                .fits(&buf, ws, sp.coarse_span, sp.step, block, 0)
                .is_err(),
            "{name}"
        );
    }
}

#[test]
#[cfg(debug_assertions)]
#[should_panic(expected = "outside the buffer")]
fn a_region_outside_the_buffer_fails_instead_of_reading_zeros() {
    let config = RangingConfig::default();
    let coarse = Coarse::new(
        &config.waveform,
        config.sample_rate_hz,
        DetectorChoice::Auto,
    );
    let mut d = Decider::new(&config, &coarse);
    let raw = vec![0.0f32; 100];
    let v = View {
        raw: &raw,
        raw_base: 0,
        coarse: &[],
        coarse_base: 0,
        white_noise_scale: 1.0,
    };
    d.s.load(&v, -5, 50, d.p.clip);
}

/// A decider for `wf` at 40 kHz with `y` loaded as the region starting
/// at absolute sample 0 (all weights 1).
fn loaded(wf: Waveform, y: &[f64]) -> Decider {
    let config = RangingConfig {
        waveform: wf,
        ..RangingConfig::default()
    };
    let coarse = Coarse::new(&wf, config.sample_rate_hz, DetectorChoice::Auto);
    let mut d = Decider::new(&config, &coarse);
    d.s.y.clear();
    d.s.w.clear();
    d.s.y.extend_from_slice(y);
    d.s.w.extend(y.iter().map(|_| 1.0));
    d
}

/// Direct path at `tau1` (samples), echo of gain `g` at `tau2`,
/// amplitude 0.14, start-referred carrier phase `phi`, no noise.
fn two_paths(wf: &Waveform, tau1: f64, tau2: f64, g: f64, phi: f64) -> Vec<f64> {
    (0..300)
        .map(|n| {
            let x = |tau: f64| (n as f64 - tau) / 40_000.0;
            0.14 * (wf.value_at(x(tau1), phi) + g * wf.value_at(x(tau2), phi))
        })
        .collect()
}

#[test]
fn two_path_grid_finds_the_direct_start_from_a_late_onset() {
    // Inverted echo 5.3 samples behind, onset estimate 6 samples late:
    // the coordinate search (delay, start, delay) from there stopped
    // in a local minimum; the joint grid does not.
    let wf = Waveform::default().with_ramps(100e-6);
    for (tau1, phi) in [(100.3, 0.4), (100.8, -2.0), (101.1, 2.9)] {
        let y = two_paths(&wf, tau1, tau1 + 5.3, -0.99, phi);
        let mut d = loaded(wf, &y);
        let acc = d
            .double(
                0,
                tau1.floor() as i64 + 6,
                1e-8,
                false,
                false,
                None,
                Mode::Search,
            )
            .expect("two-path fit accepted");
        assert!((acc.tau - tau1).abs() < 0.02, "{} vs {tau1}", acc.tau);
    }
}

#[test]
fn chi2_quantile_is_the_1e4_tail() {
    // Exact upper 1e-4 quantiles of χ²(n) (the closed-form survival
    // function of even n): 31.83 (n = 8), 101.42 (54); Wilson–Hilferty
    // with `SHAPE_Z` = Φ⁻¹(1 − 1e-4) within 1.5 %.
    let rel = |n: f64, exact: f64| (chi2_upper(n) / exact - 1.0).abs();
    assert!(rel(8.0, 31.83) < 0.015, "{}", chi2_upper(8.0));
    assert!(rel(54.0, 101.42) < 0.015, "{}", chi2_upper(54.0));
}

#[test]
fn rejection_rules_accept_noise_levels_and_reject_excess() {
    let s2 = 1e-4;
    // Residual: 54 dof at the noise level passes, 3× fails.
    assert!(residual_within_noise(54.0 * s2, 54.0, s2, 0.0));
    assert!(!residual_within_noise(3.0 * 54.0 * s2, 54.0, s2, 0.0));
    // The allowance is added.
    assert!(residual_within_noise(
        3.0 * 54.0 * s2,
        54.0,
        s2,
        2.0 * 54.0 * s2
    ));
    // Guards: 10 samples of noise pass, a burst's energy does not; no
    // samples pass.
    assert!(guard_quiet(10.0 * s2, 10.0, s2, 0.0));
    assert!(!guard_quiet(100.0 * s2, 10.0, s2, 0.0));
    assert!(guard_quiet(1.0, 0.0, s2, 0.0));
    // Click: all energy in one stretch fails; half in each edge passes.
    assert!(!energy_spread_like_a_pulse(1.0, 0.95));
    assert!(energy_spread_like_a_pulse(1.0, 0.5));
    assert!(!energy_spread_like_a_pulse(f64::NAN, 0.1));
    assert!(!energy_spread_like_a_pulse(0.0, 0.0));
}

#[test]
fn quarter_rule_rejects_an_amplitude_that_changes() {
    // Unit basis per quarter (Σu² = Σv² = 10, orthogonal): a residual
    // correlated with the basis by c per quarter gains 4·c²/10.
    let s2 = 1e-4;
    let quarter = |c: f64| [10.0, 0.0, 10.0, c, 0.0];
    let noise_like = [quarter(0.01); 4]; // gain 4e-5 = 0.4 σ²
    assert!(amplitude_constant_over_quarters(&noise_like, s2, 0.0));
    let changing = [quarter(0.0), quarter(0.0), quarter(0.2), quarter(0.2)];
    // gain 2·0.004 = 8e-3 = 80 σ² > 37 σ²
    assert!(!amplitude_constant_over_quarters(&changing, s2, 0.0));
    // A quarter without samples is skipped.
    let empty = [[0.0; 5], quarter(0.01), quarter(0.01), quarter(0.01)];
    assert!(amplitude_constant_over_quarters(&empty, s2, 0.0));
}

#[test]
fn grid_start_on_its_first_lag_is_not_located() {
    assert!(!start_bracketed(9, 9));
    assert!(start_bracketed(10, 9));
}

#[test]
fn rect_two_path_start_between_tied_intervals() {
    // The direct path starts exactly on a sample at a carrier zero
    // crossing: its first sample, and the one after its last, are 0, so
    // the start intervals (99, 100] and (100, 101] fit equally. The
    // arg-max returns one of them (0.5 sample off); the posterior mean
    // returns the middle, the truth.
    let wf = Waveform::default();
    let y = two_paths(&wf, 100.0, 105.3, -0.99, 0.0);
    let mut d = loaded(wf, &y);
    let acc = d
        .double(0, 102, 1e-8, false, false, None, Mode::Search)
        .expect("two-path fit accepted");
    assert!((acc.tau - 100.0).abs() < 0.05, "{}", acc.tau);
}
