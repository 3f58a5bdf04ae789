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
        // One more direct start either side: two starts beyond the grid's
        // capacity (which has no headroom).
        let e = miss(Spans {
            lead_len: sp.lead_len + 1,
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
            Buffers {
                grid_cap: buf.grid_cap - 1,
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
        // With a front end (delay 9 samples, M = 4 at 40 kHz): margins one
        // sample or lag short of `new`'s fail, and so does a raw buffer
        // holding one delay, not two, beyond the window's region (what
        // the check asked before session 9; `core::margin_tests` shows a
        // stream outgrowing it).
        let delay = 9;
        let m = StreamMargins::new(&buf, ws, sp.coarse_span, sp.step, block, delay);
        let fits = |m: StreamMargins| m.fits(&buf, ws, sp.coarse_span, sp.step, block, delay);
        assert_eq!(fits(m), Ok(()), "{name}");
        for short in
            [
                StreamMargins {
                    cap_raw: m.cap_raw - 1,
                    ..m
                },
                StreamMargins {
                    cap_coarse: m.cap_coarse - 1,
                    ..m
                },
                StreamMargins {
                    cap_raw: StreamMargins::window_case(&buf, ws, 0)
                        .max(StreamMargins::coarse_case(sp.coarse_span, sp.step, block))
                        + delay,
                    ..m
                },
            ]
        {
            assert!(fits(short).is_err(), "{name}: {short:?}");
        }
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
    // Weak pair: two clicks fill two stretches; two edges longer than a
    // click leave most of their energy outside the two densest.
    assert!(!edges_spread_like_a_pulse(1.0, 0.97));
    assert!(edges_spread_like_a_pulse(1.0, 0.6));
    // Its floor: 6 dB (3.98 linear) at 40 samples; an echo 4 samples (a
    // click, 0.1 ms at 40 kHz) behind is no weak pair however strong.
    let weak = two_path_min_snr(6.0, 40.0);
    let amp = |snr_db: f64| (2.0 * s2 * 10f64.powf(snr_db / 10.0)).sqrt();
    assert!(weak_pair_allowed(amp(7.0), s2, weak, 8.4, 4.0));
    assert!(!weak_pair_allowed(amp(5.0), s2, weak, 8.4, 4.0));
    assert!(!weak_pair_allowed(amp(9.0), s2, weak, 4.0, 4.0));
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

#[test]
fn a_region_of_as_many_samples_as_parameters_leaves_no_residual() {
    // `region_holds_a_residual`: over as many samples as the fit has
    // parameters (2 per path + the nuisance terms) a fit passes through
    // noise exactly, so its residual tests nothing; one sample more
    // leaves a residual of the noise's order.
    use crate::ranging::fit::{lsq, TREND_TERMS};
    let wf = Waveform::default().with_ramps(100e-6);
    let mut rng = crate::rng::Rng::new(7);
    let noise: Vec<f64> = (0..64).map(|_| rng.uniform() - 0.5).collect();
    for paths in [1usize, 2] {
        let k = 2 * paths + TREND_TERMS;
        let taus: Vec<f64> = [0.4, 3.7][..paths].to_vec();
        for (n, holds) in [(k, false), (k + 1, true), (k + 4, true)] {
            assert_eq!(rules::region_holds_a_residual(n, paths), holds);
            let mut d = loaded(wf, &noise[..n]);
            d.s.prepare_trend(n);
            let reg = d.s.sub_region(0, n);
            let fit = lsq(&d.pulse.model, &reg, &taus, true);
            let yy: f64 = noise[..n].iter().map(|y| y * y).sum();
            if holds {
                assert!(fit.rss > 1e-6 * yy, "{paths} paths, {n}: {}", fit.rss);
            } else {
                assert!(
                    fit.rss.is_nan() || fit.rss <= 1e-9 * yy,
                    "{paths} paths, {n} samples: {}",
                    fit.rss
                );
            }
        }
    }
}

#[test]
fn direct_share_bound_is_twice_the_direct_path() {
    // `direct_carries_share`: a direct path and an echo no stronger than
    // it (|g| ≤ 1), at any delay the two-path model spans and any relative
    // carrier phase, give a coarse amplitude (`a_coarse`, the peak over
    // lags) of at most twice the direct path's, noise-free; in phase and
    // close it comes near 2 (the bound is tight), and × 1.5 for the coarse
    // amplitude's noise is `PATHS_PEAK_MAX`.
    for wf in [Waveform::default(), Waveform::default().with_ramps(100e-6)] {
        let config = RangingConfig {
            waveform: wf,
            ..RangingConfig::default()
        };
        let fs = config.sample_rate_hz;
        let coarse = Coarse::new(&wf, fs, DetectorChoice::Auto);
        let d = Decider::new(&config, &coarse);
        let (amp, tau1) = (0.14, 100.0);
        let mut worst: f64 = 0.0;
        for delay in 2..=d.pulse.max_delta {
            for g in [1.0, 0.7, -0.7, -1.0] {
                for k in 0..8 {
                    let theta = k as f64 * std::f64::consts::PI / 4.0;
                    let y: Vec<f32> = (0..400)
                        .map(|n| {
                            let x = |tau: f64| (n as f64 - tau) / fs;
                            (amp * (wf.value_at(x(tau1), 0.0)
                                + g * wf.value_at(x(tau1 + delay as f64), theta)))
                                as f32
                        })
                        .collect();
                    let peak = (0..400 / coarse.step() as i64)
                        .map(|q| coarse.naive(&y, 0, q))
                        .fold(0.0, f64::max);
                    let a_coarse = (peak / d.pulse.unit_coarse).sqrt();
                    worst = worst.max(a_coarse / amp);
                }
            }
        }
        assert!(worst <= 2.0 + 1e-6, "{wf:?}: {worst}");
        assert!(worst > 1.8, "{wf:?}: {worst}");
        assert!(rules::direct_carries_share(amp, 2.0 * amp * 1.5));
        assert!(!rules::direct_carries_share(amp, 2.0 * amp * 1.5 * 1.01));
    }
}

#[test]
fn few_samples_never_mask_the_pulse() {
    // The impulse mask's limit is at least `PATHS_PEAK_MAX` × the
    // detection's amplitude, whatever the 75th percentile of however few
    // samples: two paths adding in phase (2 A) are kept. An impulse far
    // beyond the limit is masked once a sample lies above the percentile
    // (5 samples on); below, the percentile is the impulse itself and
    // nothing is masked (the fit's rules then judge it).
    let amp = 0.1;
    for n in 1..12usize {
        let y: Vec<f64> = (0..n)
            .map(|m| if m % 2 == 0 { 2.0 * amp } else { -0.05 * amp })
            .collect();
        let mut d = loaded(Waveform::default(), &y);
        assert_eq!(d.s.mask_impulses(0, n, 1e-3, amp, 4.0), 0, "{n}");
        let mut y = y;
        y[n / 2] = 100.0 * amp;
        let mut d = loaded(Waveform::default(), &y);
        let masked = d.s.mask_impulses(0, n, 1e-3, amp, 4.0);
        assert_eq!(masked, usize::from(n >= 5), "{n}");
    }
}

#[test]
fn the_shortest_stated_echo_delay_is_on_the_grid() {
    // `min_echo_delay_samples`: issue 8's shortest surface-echo delay
    // (0.05 ms) is covered at every rate, and nothing a sample shorter.
    for (fs, samples) in [
        (25e3, 1.0),
        (40e3, 2.0),
        (48e3, 2.0),
        (96e3, 4.0),
        (192e3, 9.0),
    ] {
        let d = rules::min_echo_delay_samples(fs);
        assert_eq!(d, samples, "{fs}");
        assert!(d <= rules::MIN_ECHO_DELAY_S * fs + 1e-9, "{fs}");
        assert!(d + 1.0 > rules::MIN_ECHO_DELAY_S * fs, "{fs}");
    }
    // A drift-corrected rate off the nominal (the trial fixture's capture
    // clock, −87 ppm: `tests/track_cli.rs` lost 6 of 57 fixes when
    // 39 996.5 Hz rounded down to 1 sample) gets the nominal delay.
    for (fs, samples) in [
        (39_996.5, 2.0),
        (40_003.5, 2.0),
        (95_998.0, 4.0),
        (47_995.0, 2.0),
    ] {
        assert_eq!(rules::min_echo_delay_samples(fs), samples, "{fs}");
    }
}

/// `burst_pair_misfit` against an independent least squares (nalgebra's
/// SVD on the dense basis, the least over 256 burst phases), and against
/// the closed form `f(1 − f)/2` where the overlap is whole carrier periods
/// (4 samples a period at 40 kHz).
#[test]
fn a_pair_fits_a_burst_as_long_as_itself_to_f_one_minus_f_over_two() {
    use crate::waveform::Envelope;
    use nalgebra::{DMatrix, DVector};
    let fs = 40e3;
    for wf in [
        Waveform::tone(10e3, 1e-3),
        Waveform::tone(10e3, 1e-3).with_ramps(1e-4),
        Waveform::tone(10e3, 1e-3).with_envelope(Envelope::Resonator { q: 8.0 }),
    ] {
        for d in [20usize, 27, 32, 35, 37, 60] {
            let burst = Waveform::tone(10e3, 1e-3 + d as f64 / fs);
            let n = (wf.support_s() * fs).ceil() as usize + d + 1;
            let basis = DMatrix::from_fn(n, 4, |i, j| {
                let t = (i as f64 - if j < 2 { 0.0 } else { d as f64 }) / fs;
                wf.value_at(t, if j % 2 == 0 { 0.0 } else { 0.5 * PI })
            });
            let svd = basis.clone().svd(true, true);
            let mut least = f64::INFINITY;
            for k in 0..256 {
                let phi = PI * k as f64 / 256.0;
                let y = DVector::from_fn(n, |i, _| burst.value_at(i as f64 / fs, phi));
                let model = &basis * svd.solve(&y, 1e-12).unwrap();
                least = least.min((&y - &model).norm_squared() / model.norm_squared());
            }
            let got = burst_pair_misfit(&wf, fs, d);
            // The phase grid's least lies at or just above the exact one.
            assert!(
                got <= least * (1.0 + 1e-9) && got >= least * (1.0 - 1e-3),
                "{wf:?} d {d}: {got} vs {least}"
            );
            if wf.envelope.is_rectangular() && d <= 40 && (40 - d) % 4 == 0 {
                let f = d as f64 / 40.0;
                assert!((got - f * (1.0 - f) / 2.0).abs() < 1e-9, "d {d}: {got}");
            }
        }
    }
}

/// The held delay is the last of the run of burst-rejecting delays from
/// half a pulse, at each rate, and the decider keeps to it; a shaped pulse
/// keeps the configured cap.
#[test]
fn the_two_path_delay_is_held_where_a_burst_as_long_as_the_pair_fails() {
    use crate::waveform::Envelope;
    let tol = crate::ranging::config::DetectionConfig::default().shape_tolerance as f64;
    let rect = Waveform::tone(10e3, 1e-3);
    for (fs, want) in [(40e3, 34), (48e3, 41), (96e3, 83)] {
        let cap = (fs * 1e-3) as usize;
        let d = burst_safe_delay(&rect, fs, tol, cap);
        assert_eq!(d, want, "fs {fs}");
        assert!(burst_pair_misfit(&rect, fs, d) > tol);
        assert!(burst_pair_misfit(&rect, fs, d + 1) <= tol);
        for wf in [
            rect,
            rect.with_ramps(3e-4),
            rect.with_envelope(Envelope::Resonator { q: 8.0 }),
        ] {
            let config = RangingConfig {
                sample_rate_hz: fs,
                waveform: wf,
                ..RangingConfig::default()
            };
            let coarse = Coarse::new(&wf, fs, config.detection.detector);
            let cap = (config.detection.max_echo_delay_fraction * wf.support_s() * fs)
                .floor()
                .max((wf.duration_s * fs).floor());
            let held = Decider::new(&config, &coarse).pulse.max_delta;
            if wf.envelope.is_rectangular() {
                assert_eq!(held, want as i64, "fs {fs}");
            } else {
                assert_eq!(held, cap as i64, "fs {fs} {wf:?}");
            }
        }
    }
    // From a tolerance of 1/8 on, no delay past half a pulse rejects.
    assert_eq!(burst_safe_delay(&rect, 40e3, 0.2, 40), 20);
}
