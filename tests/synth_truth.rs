//! The synthesizer's ground truth is the truth: ρ from the 3D geometry,
//! exact fractional delays, the stated SNR, the echoes, drops and bursts
//! where the truth says.

// Index loops over channels and samples read closer to the maths here.
#![allow(clippy::needless_range_loop)]

use std::f64::consts::PI;
use tracking_buoy::synth::{
    BuoyPose, BuoyTrack, CaptureSynth, LinearTrack, PingPlan, PingTruth, Scenario, ScenarioParams,
    SignalLevel, SynthConfig,
};
use tracking_buoy::waveform::Envelope;

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Renders `seconds` in blocks of `block` frames: three channels and the truth.
fn render(cfg: SynthConfig, seconds: f64, block: usize) -> ([Vec<f32>; 3], Vec<PingTruth>) {
    let mut s = CaptureSynth::new(cfg).unwrap();
    let n = (seconds * cfg.sample_rate_hz).round() as usize;
    let mut out = [vec![0f32; n], vec![0f32; n], vec![0f32; n]];
    let mut truth = Vec::new();
    let mut start = 0;
    while start < n {
        let len = block.min(n - start);
        let [a, b, c] = &mut out;
        s.render(
            &mut a[start..start + len],
            &mut b[start..start + len],
            &mut c[start..start + len],
            &mut |t| truth.push(*t),
        )
        .unwrap();
        start += len;
    }
    (out, truth)
}

/// Noise-free version of a preset: same geometry, 1/r level with the
/// direct path at 0.4 full scale at the starting range.
fn quiet(mut cfg: SynthConfig) -> SynthConfig {
    let r = dist(
        cfg.beacon.start_ned_m,
        [0.0, 0.0, cfg.array.hydrophone_depth_m],
    );
    cfg.level = SignalLevel::Amplitude {
        amplitude_fs: 0.4,
        reference_range_m: r,
    };
    cfg.noise_rms_fs = 0.0;
    cfg.ship = None;
    cfg.shrimp = None;
    cfg.output_gain = 1.0;
    cfg
}

#[test]
fn rho_is_the_3d_distance_from_the_beacon_to_each_hydrophone() {
    let side = 0.6;
    let r = side / 3f64.sqrt();
    let cfg = SynthConfig {
        buoy: BuoyTrack::fixed(BuoyPose {
            position_ned_m: [3.0, -2.0, 0.0],
            heading_rad: PI / 2.0, // east
        }),
        beacon: LinearTrack::fixed([50.0, 40.0, 12.0]),
        ..SynthConfig::default()
    };
    // Written out by hand from the paper's layout: heading east, forward is
    // east and starboard is south; hydrophones 0.3 m deep.
    let hyd = [
        [3.0, -2.0 + r, 0.3],
        [3.0 + side / 2.0, -2.0 - r / 2.0, 0.3],
        [3.0 - side / 2.0, -2.0 - r / 2.0, 0.3],
    ];
    for k in [0u64, 7, 123] {
        let t = PingPlan::new(&cfg, k).unwrap().truth;
        assert_eq!(t.emission_s, 0.2 * k as f64);
        let rho = t.ranges_m().unwrap();
        for i in 0..3 {
            let want = dist(hyd[i], [50.0, 40.0, 12.0]);
            assert!(
                (rho[i] - want).abs() < 1e-9,
                "ping {k} ch {i}: {} vs {want}",
                rho[i]
            );
            let tof = t.channels[i].arrival_s - t.emission_s;
            assert!((tof - want / 1500.0).abs() < 1e-12);
        }
    }
}

#[test]
fn moving_endpoints_satisfy_the_light_cone() {
    let cfg = SynthConfig {
        buoy: BuoyTrack {
            position: LinearTrack {
                start_ned_m: [0.0, 0.0, 0.0],
                velocity_ned_m_per_s: [1.5, -0.5, 0.0],
                start_s: 0.0,
            },
            heading_rad: 0.3,
            yaw_rate_rad_per_s: 0.2,
        },
        beacon: LinearTrack {
            start_ned_m: [150.0, 60.0, 20.0],
            velocity_ned_m_per_s: [-1.0, 0.5, 0.1],
            start_s: 0.0,
        },
        ..SynthConfig::default()
    };
    for k in [0u64, 10, 50] {
        let t = PingPlan::new(&cfg, k).unwrap().truth;
        let p_b = cfg.beacon.at(t.emission_s);
        assert_eq!(t.beacon_ned_m, p_b);
        for (i, h) in tracking_buoy::geometry::Hydrophone::ALL.iter().enumerate() {
            let ch = t.channels[i];
            let p_h = cfg.buoy.at(ch.arrival_s).hydrophone_ned_m(&cfg.array, *h);
            let gap = dist(p_h, p_b) - 1500.0 * (ch.arrival_s - t.emission_s);
            assert!(gap.abs() < 1e-8, "ping {k} ch {i}: {gap}");
            assert!((ch.range_m - dist(p_h, p_b)).abs() < 1e-8);
            // Closing at ~2.5 m/s: the pulse is compressed by ~v/c.
            assert!(ch.time_scale > 1.0 && ch.time_scale < 1.0 + 3.0 / 1500.0);
        }
    }
}

/// Least-squares fit of `a·sin(ωt) + b·cos(ωt)` to samples `n` in `ns`.
fn fit_tone(x: &[f32], ns: std::ops::Range<usize>, fs: f64, f0: f64) -> (f64, f64) {
    let w = 2.0 * PI * f0;
    let (mut ss, mut sc, mut cc, mut xs, mut xc) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for n in ns {
        let t = n as f64 / fs;
        let (s, c) = (w * t).sin_cos();
        let v = x[n] as f64;
        ss += s * s;
        sc += s * c;
        cc += c * c;
        xs += v * s;
        xc += v * c;
    }
    let det = ss * cc - sc * sc;
    ((xs * cc - xc * sc) / det, (xc * ss - xs * sc) / det)
}

#[test]
fn fractional_delays_are_exact_in_the_rendered_samples() {
    // A tone x = A·sin(ω(t − τ) + φ) = a·sin ωt + b·cos ωt with
    // atan2(b, a) = φ − ωτ: fitting the samples recovers τ to a fraction of
    // a nanosecond, far below one 25 µs sample. (The rectangle: a shaped
    // envelope is rendered by the same `value_at`, tested in `waveform`.)
    let mut cfg = quiet(
        Scenario::White
            .config(&ScenarioParams {
                envelope: Some(Envelope::Rectangular),
                ..ScenarioParams::default()
            })
            .unwrap(),
    );
    cfg.beacon = LinearTrack {
        start_ned_m: [70.3, 41.7, 9.1],
        velocity_ned_m_per_s: [0.0; 3],
        start_s: 0.0,
    };
    let fs = cfg.sample_rate_hz;
    let f0 = cfg.waveform.carrier_hz;
    let (x, truth) = render(cfg, 2.0, 1013);
    let mut fractions = Vec::new();
    for t in &truth {
        for ch in 0..3 {
            let c = t.channels[ch];
            let tau = c.arrival_s;
            // Support: the first nonzero sample is the first at or after τ.
            let first = (tau * fs).ceil() as usize;
            assert_eq!(x[ch][first - 1], 0.0);
            assert_ne!(x[ch][first], 0.0);
            let last = ((tau + cfg.waveform.duration_s) * fs).ceil() as usize;
            assert_eq!(x[ch][last], 0.0);
            let (a, b) = fit_tone(&x[ch], first..last, fs, f0);
            let amp = (a * a + b * b).sqrt();
            assert!(
                (amp - c.amplitude_fs).abs() < 1e-6 * c.amplitude_fs.max(1.0),
                "{amp}"
            );
            let psi = b.atan2(a);
            let period = 1.0 / f0;
            // τ ≡ (φ − ψ)/ω modulo one carrier period; the support fixes the period.
            let base = (t.emitted_phase_rad - psi) / (2.0 * PI * f0);
            let k = ((tau - base) / period).round();
            let tau_fit = base + k * period;
            assert!(
                (tau_fit - tau).abs() < 1e-9,
                "ping {} ch {ch}: fit {tau_fit} truth {tau}",
                t.ping
            );
            // The truth's phase (ranging convention) is the fit's phase referred to t_k.
            let want = psi + 2.0 * PI * f0 * t.emission_s;
            let d = (c.phase_rad - want).rem_euclid(2.0 * PI);
            assert!(
                d.min(2.0 * PI - d) < 1e-5,
                "phase {} vs {want}",
                c.phase_rad
            );
            fractions.push((tau * fs).fract());
        }
    }
    // And the delays really are fractional: not all on the sample grid.
    assert!(fractions.iter().any(|&f| f > 0.1 && f < 0.9));
}

#[test]
fn the_stated_snr_is_the_measured_snr() {
    for snr_db in [0.0, 10.0, 20.0] {
        let cfg = Scenario::White
            .config(&ScenarioParams {
                snr_db: Some(snr_db),
                seed: 5,
                envelope: Some(Envelope::Rectangular),
                ..ScenarioParams::default()
            })
            .unwrap();
        let fs = cfg.sample_rate_hz;
        let (x, truth) = render(cfg, 4.0, 4096);
        // Noise: every sample outside the pulses.
        let mut in_pulse = vec![false; x[0].len()];
        for t in &truth {
            for c in &t.channels {
                let lo = (c.arrival_s * fs).floor() as usize;
                let hi = (((c.arrival_s + 1e-3) * fs).ceil() as usize + 1).min(in_pulse.len());
                in_pulse[lo.min(hi)..hi].iter_mut().for_each(|v| *v = true);
            }
        }
        let (mut s2, mut n) = (0.0, 0usize);
        for ch in &x {
            for (v, &p) in ch.iter().zip(&in_pulse) {
                if !p {
                    s2 += (*v as f64).powi(2);
                    n += 1;
                }
            }
        }
        let noise_var = s2 / n as f64;
        assert!((noise_var.sqrt() / cfg.noise_rms_fs - 1.0).abs() < 0.01);
        // Signal: amplitude fitted at the true delay, averaged over pings.
        let mut a2 = 0.0;
        let mut m = 0;
        for t in &truth {
            for (ch, c) in t.channels.iter().enumerate() {
                assert!((c.snr_db - snr_db).abs() < 1e-9);
                let first = (c.arrival_s * fs).ceil() as usize;
                let last = ((c.arrival_s + 1e-3) * fs).ceil() as usize;
                let (a, b) = fit_tone(&x[ch], first..last, fs, 10_000.0);
                a2 += a * a + b * b;
                m += 1;
            }
        }
        // E[â²] = A² + 2σ²/N·… : subtract the fit's noise bias (2σ²/N per fit).
        let mean_a2 = a2 / m as f64 - 2.0 * noise_var / 40.0;
        let measured_db = 10.0 * (mean_a2 / 2.0 / noise_var).log10();
        assert!(
            (measured_db - snr_db).abs() < 0.3,
            "stated {snr_db} dB, measured {measured_db:.3} dB"
        );
    }
}

#[test]
fn overhead_surface_echo_is_inverted_and_0_4_ms_late() {
    let cfg = quiet(
        Scenario::Overhead
            .config(&ScenarioParams::default())
            .unwrap(),
    );
    let fs = cfg.sample_rate_hz;
    let (x, truth) = render(cfg, 0.5, 555);
    let w = cfg.waveform;
    for t in &truth {
        for ch in 0..3 {
            let c = t.channels[ch];
            let d = c.surface_delay_s.unwrap();
            assert!((d - 0.4e-3).abs() < 0.02e-3, "surface delay {d}");
            assert!(c.bottom_delay_s.unwrap() > 10e-3);
            // The samples are direct − (r_d/r_s)·direct(t − d) (+ the bottom echo later).
            let r_s = c.range_m + 1500.0 * d;
            let first = (c.arrival_s * fs).ceil() as usize;
            for n in first..first + 80 {
                let tn = n as f64 / fs;
                let want = c.amplitude_fs
                    * (w.value_at(tn - c.arrival_s, t.emitted_phase_rad)
                        - c.range_m / r_s * w.value_at(tn - c.arrival_s - d, t.emitted_phase_rad));
                assert!(
                    (x[ch][n] as f64 - want).abs() < 1e-5,
                    "n {n}: {} vs {want}",
                    x[ch][n]
                );
            }
            // The bottom echo, alone 13 ms later: 0.5 · (r_d/r_b) · direct(t − d_b).
            let d_b = c.bottom_delay_s.unwrap();
            let r_b = c.range_m + 1500.0 * d_b;
            let first_b = ((c.arrival_s + d_b) * fs).ceil() as usize;
            for n in first_b - 2..first_b + 42 {
                let tn = n as f64 / fs;
                let want = 0.5 * c.amplitude_fs * c.range_m / r_b
                    * w.value_at(tn - c.arrival_s - d_b, t.emitted_phase_rad);
                assert!(
                    (x[ch][n] as f64 - want).abs() < 1e-5,
                    "n {n}: {} vs {want}",
                    x[ch][n]
                );
            }
        }
    }
}

#[test]
fn dropped_pings_are_silent_and_bursts_stay_out_of_the_way() {
    let preset = Scenario::Dropouts
        .config(&ScenarioParams {
            seed: 11,
            ..ScenarioParams::default()
        })
        .unwrap();
    let cfg = quiet(preset);
    let fs = cfg.sample_rate_hz;
    let (x, truth) = render(cfg, 12.0, 4096);
    let (mut dropped, mut short, mut long, mut before) = (0, 0, 0, 0);
    for t in &truth {
        let plan = PingPlan::new(&cfg, t.ping).unwrap();
        assert_eq!(plan.truth, *t);
        let first_arrival = t
            .channels
            .iter()
            .map(|c| c.arrival_s)
            .fold(f64::INFINITY, f64::min);
        for b in plan.bursts.iter().flatten() {
            let d = b.waveform.duration_s;
            assert!(
                (0.2e-3..=0.6e-3).contains(&d) || (2e-3..=10e-3).contains(&d),
                "{d}"
            );
            if d < 1e-3 {
                short += 1
            } else {
                long += 1
            }
            assert!((b.waveform.carrier_hz / 10_000.0 - 1.0).abs() <= 0.03);
            for p in &b.paths {
                assert!(p.arrival_s >= t.emission_s);
                if t.emitted {
                    assert!(p.end_s(&b.waveform) <= first_arrival - 1e-3 + 1e-12);
                } else {
                    assert!(p.end_s(&b.waveform) <= t.emission_s + cfg.interval_s + 1e-12);
                }
            }
            before += usize::from(t.emitted);
        }
        if !t.emitted {
            dropped += 1;
            assert!(t.ranges_m().is_none());
            // Nothing at the would-be arrival but bursts (none overlaps it here ⇒ silence).
            for (ch, c) in t.channels.iter().enumerate() {
                let lo = (c.arrival_s * fs) as usize;
                let overlapping = plan.bursts.iter().flatten().any(|b| {
                    let p = b.paths[ch];
                    p.arrival_s < c.arrival_s + 1e-3 && p.end_s(&b.waveform) > c.arrival_s
                });
                if !overlapping && lo + 41 < x[ch].len() {
                    assert!(
                        x[ch][lo..lo + 41].iter().all(|&v| v == 0.0),
                        "ping {}",
                        t.ping
                    );
                }
            }
        }
    }
    assert!(dropped >= 5, "{dropped} dropped of {}", truth.len());
    assert!(
        short >= 2 && long >= 2 && before >= 2,
        "{short} {long} {before}"
    );
}

#[test]
fn clipped_preset_saturates_the_pulse_at_full_scale() {
    let cfg = Scenario::Clipped
        .config(&ScenarioParams::default())
        .unwrap();
    let fs = cfg.sample_rate_hz;
    let (x, truth) = render(cfg, 1.0, 4096);
    for t in &truth {
        for (ch, c) in t.channels.iter().enumerate() {
            let first = (c.arrival_s * fs).ceil() as usize;
            let pulse = &x[ch][first..first + 40];
            let railed = pulse.iter().filter(|v| v.abs() == 1.0).count();
            assert!(
                railed >= 10,
                "ping {} ch {ch}: {railed} samples at full scale",
                t.ping
            );
        }
    }
    assert!(x.iter().flatten().all(|v| v.abs() <= 1.0));
}

#[test]
fn harbour_has_loud_clicks_and_low_frequency_ship_noise() {
    let cfg = Scenario::Harbour
        .config(&ScenarioParams::default())
        .unwrap();
    let (x, truth) = render(cfg, 2.0, 4096);
    let pulse_amp = truth[0].channels[0].amplitude_fs;
    let peak = x[0].iter().fold(0f32, |m, v| m.max(v.abs())) as f64;
    assert!(peak > 2.0 * pulse_amp, "peak {peak} vs pulse {pulse_amp}");
    // Low-passed (200-sample mean ≈ 200 Hz) power far above white noise's share.
    let lp: Vec<f64> = x[0]
        .windows(200)
        .step_by(50)
        .map(|w| w.iter().map(|&v| v as f64).sum::<f64>() / 200.0)
        .collect();
    let lp_var = lp.iter().map(|v| v * v).sum::<f64>() / lp.len() as f64;
    let white_share = cfg.noise_rms_fs.powi(2) / 200.0;
    assert!(lp_var > 100.0 * white_share, "{lp_var} vs {white_share}");
}

#[test]
fn a_rectangular_pulse_start_is_not_identifiable_within_a_sample_but_a_ramped_one_is() {
    // With unknown carrier phase, moving a rectangular tone's start by δ
    // inside one sample cell and its phase by ω·δ leaves every sample the
    // same: the data carry no sub-sample start information (an RMSE floor of
    // one sample/√12 ≈ 1.08 cm at 40 kHz, whatever the SNR). Edge ramps
    // break the tie.
    use tracking_buoy::synth::{add_path, Path};
    use tracking_buoy::waveform::Waveform;
    let fs = 40_000.0;
    let w = 2.0 * PI * 10_000.0;
    let tau = 0.010_000_1; // just after sample 400
    let delta = 0.8 / fs; // still before sample 401
    let render = |wave: &Waveform, tau: f64, phase: f64| {
        let mut x = vec![0f32; 1000];
        add_path(&mut x, 0, fs, wave, &Path::direct(tau, 0.5, phase));
        x
    };
    let rect = Waveform::default();
    let a = render(&rect, tau, 0.3);
    let b = render(&rect, tau + delta, 0.3 + w * delta);
    let diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0f32, f32::max);
    assert!(diff < 1e-6, "{diff}");
    let ramped = rect.with_ramps(100e-6);
    let a = render(&ramped, tau, 0.3);
    let b = render(&ramped, tau + delta, 0.3 + w * delta);
    let diff = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0f32, f32::max);
    assert!(diff > 0.02, "{diff}");
}
