//! Cramér–Rao bound of the arrival time of the sampled pulse with unknown
//! amplitude and carrier phase in white Gaussian noise.
//!
//! The model is the one the fit uses, sample by sample from
//! [`Waveform::value_at`]: `s_n = a·u_n(τ) + b·v_n(τ)`, `u = value_at(t − τ, 0)`,
//! `v = value_at(t − τ, π/2)`, parameters `(τ, a, b)`, noise variance σ² per
//! sample. The Fisher information is `J = JᵀJ / σ²` with the Jacobian
//! columns `∂s/∂τ` (central differences of the exact model), `u`, `v`; the
//! bound on τ is `(J⁻¹)_ττ`, i.e. `σ² / (‖∂s/∂τ‖² − ‖P_{u,v} ∂s/∂τ‖²)`.
//! It depends on where the pulse falls between samples and on the phase
//! (unless the ramps last a whole number of carrier periods at fs = 4·f0), so
//! it is averaged over 16 sub-sample offsets and 8 phases: as a variance
//! ([`arrival_time_std_s`], the bound on the RMSE over random offsets and
//! phases; a configuration where a short ramp's samples sit on carrier zero
//! crossings weighs heavily) or as an information
//! ([`arrival_time_std_avg_info_s`], `1/√E[J]`, smaller).
//! SNR is `A²/2` over σ² (the project's definition). A rectangular tone has
//! no finite bound from the sampled model (its samples do not move with a
//! sub-sample delay): the result is then `f64::INFINITY`, and the achievable
//! error is set by the sample grid (uniform over one sample: `1/(fs·√12)`).

use super::fit::{solve_normal, MAX_BASIS};
use crate::waveform::Waveform;
use core::f64::consts::PI;

/// CRB standard deviation of the arrival time, s: `√E[1/J]` over
/// sub-sample offsets and phases.
pub fn arrival_time_std_s(waveform: &Waveform, sample_rate_hz: f64, snr_db: f64) -> f64 {
    averaged(waveform, sample_rate_hz, snr_db).0
}

/// `1/√E[J]` over sub-sample offsets and phases, s (≤ [`arrival_time_std_s`]).
pub fn arrival_time_std_avg_info_s(waveform: &Waveform, sample_rate_hz: f64, snr_db: f64) -> f64 {
    averaged(waveform, sample_rate_hz, snr_db).1
}

fn averaged(waveform: &Waveform, sample_rate_hz: f64, snr_db: f64) -> (f64, f64) {
    let fs = sample_rate_hz;
    let amp = 1.0;
    let sigma2 = amp * amp / 2.0 / 10f64.powf(snr_db / 10.0);
    let n = (waveform.support_s() * fs).ceil() as i64 + 4;
    let h = 1e-4; // samples, for the central difference
    let mut var_sum = 0.0;
    let mut info_sum = 0.0;
    let mut count = 0.0;
    for off in 0..16 {
        let tau = 2.0 + (off as f64 + 0.5) / 16.0; // samples
        for p in 0..8 {
            let phi = p as f64 * PI / 8.0;
            let (a, b) = (amp * phi.cos(), amp * phi.sin());
            let (mut dd, mut du, mut dv, mut uu, mut uv, mut vv) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
            for i in 0..n {
                let t = |tau: f64| (i as f64 - tau) / fs;
                let s = |tau: f64| {
                    a * waveform.value_at(t(tau), 0.0) + b * waveform.value_at(t(tau), 0.5 * PI)
                };
                let d = (s(tau + h) - s(tau - h)) / (2.0 * h);
                let u = waveform.value_at(t(tau), 0.0);
                let v = waveform.value_at(t(tau), 0.5 * PI);
                dd += d * d;
                du += d * u;
                dv += d * v;
                uu += u * u;
                uv += u * v;
                vv += v * v;
            }
            let det = uu * vv - uv * uv;
            let proj = if det > 0.0 {
                (vv * du * du - 2.0 * uv * du * dv + uu * dv * dv) / det
            } else {
                0.0
            };
            let info = (dd - proj) / sigma2;
            let var = if info > 1e-12 * dd.max(1e-300) / sigma2 && info > 0.0 {
                1.0 / info
            } else {
                f64::INFINITY
            };
            var_sum += var;
            info_sum += info.max(0.0);
            count += 1.0;
        }
    }
    let avg_info = if info_sum > 0.0 {
        (count / info_sum).sqrt() / fs
    } else {
        f64::INFINITY
    };
    ((var_sum / count).sqrt() / fs, avg_info)
}

/// CRB standard deviation of the range, m, at sound speed `c_m_per_s`.
pub fn range_std_m(waveform: &Waveform, sample_rate_hz: f64, snr_db: f64, c_m_per_s: f64) -> f64 {
    c_m_per_s * arrival_time_std_s(waveform, sample_rate_hz, snr_db)
}

/// Fisher information about the mean `s` of one sample `N(s, σ²)` read
/// through a converter that saturates at ±`clip` (a two-sided censored,
/// "Tobit", observation), × σ²: 1 far inside the range, ≈ 0 deep in
/// saturation, the probability of saturating still carrying some near the
/// clip level. With `z± = (±clip − s)/σ`:
/// `Φ(z+) − Φ(z−) − z+φ(z+) + z−φ(z−) + φ(z+)²/(1 − Φ(z+)) + φ(z−)²/Φ(z−)`.
pub fn censored_sample_information(s: f64, clip: f64, sigma: f64) -> f64 {
    if !sigma.is_finite() || sigma <= 0.0 || !clip.is_finite() {
        return 1.0;
    }
    let zu = (clip - s) / sigma;
    let zl = (-clip - s) / sigma;
    let (pu, pl) = (normal_cdf(zu), normal_cdf(zl));
    let inner = (pu - pl) - (zu * normal_pdf(zu) - zl * normal_pdf(zl));
    let up = if 1.0 - pu > 1e-300 {
        normal_pdf(zu).powi(2) / (1.0 - pu)
    } else {
        0.0
    };
    let lo = if pl > 1e-300 {
        normal_pdf(zl).powi(2) / pl
    } else {
        0.0
    };
    (inner + up + lo).clamp(0.0, 1.0)
}

/// CRB standard deviation of the arrival time, samples, of one
/// configuration of a pulse of peak `peak_fs` (full-scale units) through a
/// converter saturating at ±`clip_level`, white noise `noise_rms_fs` per
/// sample: the pulse starts `offset_samples` after a sample, with
/// start-referred carrier phase `phase_rad` (the path is
/// `peak·value_at(t − τ, φ)`); amplitude and phase unknown. Each sample's
/// information is weighted by [`censored_sample_information`].
/// `clip_level = ∞` gives the unclipped bound. Infinite when the delay is not
/// identifiable (a rectangular tone).
pub fn clipped_arrival_time_std_at_samples(
    waveform: &Waveform,
    sample_rate_hz: f64,
    offset_samples: f64,
    phase_rad: f64,
    peak_fs: f64,
    noise_rms_fs: f64,
    clip_level: f64,
) -> f64 {
    let fs = sample_rate_hz;
    let tau = 2.0 + offset_samples;
    let n = (waveform.support_s() * fs).ceil() as i64 + 6;
    let h = 1e-4; // samples, for the central difference
    let sigma2 = noise_rms_fs * noise_rms_fs;
    let mut j = [[0.0f64; 3]; 3];
    for i in 0..n {
        let x = |tau: f64| (i as f64 - tau) / fs;
        let s = peak_fs * waveform.value_at(x(tau), phase_rad);
        let d = peak_fs
            * (waveform.value_at(x(tau + h), phase_rad) - waveform.value_at(x(tau - h), phase_rad))
            / (2.0 * h);
        let g = [
            d,
            waveform.value_at(x(tau), 0.0),
            waveform.value_at(x(tau), 0.5 * PI),
        ];
        let w = censored_sample_information(s, clip_level, noise_rms_fs) / sigma2;
        for r in 0..3 {
            for c in 0..3 {
                j[r][c] += w * g[r] * g[c];
            }
        }
    }
    // (J⁻¹)_ττ = det(J_ab) / det(J).
    let minor = j[1][1] * j[2][2] - j[1][2] * j[2][1];
    let det = j[0][0] * minor - j[0][1] * (j[1][0] * j[2][2] - j[1][2] * j[2][0])
        + j[0][2] * (j[1][0] * j[2][1] - j[1][1] * j[2][0]);
    if det > 1e-12 * j[0][0] * minor && minor > 0.0 {
        (minor / det).sqrt()
    } else {
        f64::INFINITY
    }
}

/// CRB standard deviation of the range, m, of a pulse peaking at `peak_fs`
/// full scale through a converter saturating at ±`clip_level`, at SNR
/// `snr_db` (`peak²/2` over the noise variance, before saturation), as
/// `√E[CRB]` over 16 sub-sample offsets and 8 phases (like
/// [`range_std_m`], which it equals without clipping). The bound of an
/// unbiased estimator on a clipped capture: the saturated samples carry
/// almost nothing (only that |s| ≥ clip), so it is larger than the
/// unclipped bound.
pub fn clipped_range_std_m(
    waveform: &Waveform,
    sample_rate_hz: f64,
    snr_db: f64,
    peak_fs: f64,
    clip_level: f64,
    c_m_per_s: f64,
) -> f64 {
    let sigma = peak_fs / (2.0 * 10f64.powf(snr_db / 10.0)).sqrt();
    let sd = rms_over_offsets_and_phases(|offset, phase| {
        clipped_arrival_time_std_at_samples(
            waveform,
            sample_rate_hz,
            offset,
            phase,
            peak_fs,
            sigma,
            clip_level,
        )
    });
    c_m_per_s * sd / sample_rate_hz
}

/// RMS of `sd(offset, phase)` over 16 sub-sample offsets (the middles of
/// sixteenths of a sample) and 8 carrier phases (multiples of π/8): the
/// average information of a pulse whose offset and phase are unknown.
fn rms_over_offsets_and_phases(sd: impl Fn(f64, f64) -> f64) -> f64 {
    let mut var = 0.0;
    for off in 0..16 {
        for p in 0..8 {
            let s = sd((off as f64 + 0.5) / 16.0, p as f64 * PI / 8.0);
            var += s * s;
        }
    }
    (var / 128.0).sqrt()
}

/// CRB standard deviation of the DIRECT path's arrival time, samples, when
/// an echo of unknown delay, amplitude and phase overlaps it: the model is
/// `s = value_at(t − τ1, φ) + g·value_at(t − τ1 − Δ, φ)` (unit direct
/// amplitude, echo gain `g`, e.g. −1 for a surface image), parameters
/// `(τ1, a1, b1, τ2, a2, b2)` — two paths, each with its own complex
/// amplitude, as the two-path fit has. `noise_rms` is σ per sample (the SNR
/// is `1/(2σ²)`); the direct path starts `offset_samples` after a sample.
/// The fit's low-frequency nuisance is not included (nearly orthogonal to
/// the pulse). Infinite when the direct start is not identifiable (a
/// rectangular tone, or an echo that coincides with the direct path).
pub fn two_path_arrival_time_std_at_samples(
    waveform: &Waveform,
    sample_rate_hz: f64,
    offset_samples: f64,
    phase_rad: f64,
    echo_delay_samples: f64,
    echo_gain: f64,
    noise_rms: f64,
) -> f64 {
    let fs = sample_rate_hz;
    let tau1 = 2.0 + offset_samples;
    let tau2 = tau1 + echo_delay_samples;
    let n = ((waveform.support_s() * fs).ceil() + echo_delay_samples.max(0.0)).ceil() as i64 + 6;
    let h = 1e-4; // samples, for the central differences
    let mut j = [[0.0f64; MAX_BASIS]; MAX_BASIS];
    for i in 0..n {
        let x = |tau: f64| (i as f64 - tau) / fs;
        let ds = |tau: f64, gain: f64| {
            gain * (waveform.value_at(x(tau + h), phase_rad)
                - waveform.value_at(x(tau - h), phase_rad))
                / (2.0 * h)
        };
        let g = [
            ds(tau1, 1.0),
            waveform.value_at(x(tau1), 0.0),
            waveform.value_at(x(tau1), 0.5 * PI),
            ds(tau2, echo_gain),
            waveform.value_at(x(tau2), 0.0),
            waveform.value_at(x(tau2), 0.5 * PI),
        ];
        for r in 0..6 {
            for c in 0..6 {
                j[r][c] += g[r] * g[c];
            }
        }
    }
    // (J⁻¹)_ττ: the first component of J x = e₁ (J in units of 1/σ²).
    let mut e1 = [0.0f64; MAX_BASIS];
    e1[0] = 1.0;
    match solve_normal(&j, &e1, 6) {
        Some(x) if x[0] > 0.0 && x[0].is_finite() => noise_rms * x[0].sqrt(),
        _ => f64::INFINITY,
    }
}

/// [`two_path_arrival_time_std_at_samples`] as a range, m: `√E[CRB]` over
/// 16 sub-sample offsets and 8 phases at SNR `snr_db` (like
/// [`range_std_m`], which it equals when the echo does not overlap).
pub fn two_path_range_std_m(
    waveform: &Waveform,
    sample_rate_hz: f64,
    snr_db: f64,
    echo_delay_samples: f64,
    echo_gain: f64,
    c_m_per_s: f64,
) -> f64 {
    let sigma = 1.0 / (2.0 * 10f64.powf(snr_db / 10.0)).sqrt();
    let sd = rms_over_offsets_and_phases(|offset, phase| {
        two_path_arrival_time_std_at_samples(
            waveform,
            sample_rate_hz,
            offset,
            phase,
            echo_delay_samples,
            echo_gain,
            sigma,
        )
    });
    c_m_per_s * sd / sample_rate_hz
}

fn normal_pdf(z: f64) -> f64 {
    (-0.5 * z * z).exp() / (2.0 * PI).sqrt()
}

pub(crate) fn normal_cdf(z: f64) -> f64 {
    0.5 * erfc(-z / core::f64::consts::SQRT_2)
}

/// Complementary error function, relative error < 1.2·10⁻⁷ (the Chebyshev
/// fit of Numerical Recipes' `erfcc`); plenty for a bound.
pub(crate) fn erfc(x: f64) -> f64 {
    let (t, poly) = erfc_parts(x.abs());
    let r = t * poly.exp();
    if x >= 0.0 {
        r
    } else {
        2.0 - r
    }
}

/// `ln erfc(x)` for `x ≥ 0` without underflow (the logarithm of [`erfc`]'s
/// form `t·e^{poly}` taken term by term: finite far into the tail, where
/// `erfc` itself underflows to 0); `ln erfc(x)` of [`erfc`] for `x < 0`.
pub(crate) fn ln_erfc(x: f64) -> f64 {
    if x < 0.0 {
        return erfc(x).ln();
    }
    let (t, poly) = erfc_parts(x);
    t.ln() + poly
}

/// `t = 1/(1 + z/2)` and the exponent of the Chebyshev fit at `z ≥ 0`.
fn erfc_parts(z: f64) -> (f64, f64) {
    let t = 1.0 / (1.0 + 0.5 * z);
    let poly = -z * z - 1.265_512_23
        + t * (1.000_023_68
            + t * (0.374_091_96
                + t * (0.096_784_18
                    + t * (-0.186_288_06
                        + t * (0.278_868_07
                            + t * (-1.135_203_98
                                + t * (1.488_515_87 + t * (-0.822_152_23 + t * 0.170_872_77))))))));
    (t, poly)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn two_path_bound_without_overlap_is_the_single_path_bound() {
        let wf = Waveform::default().with_ramps(100e-6);
        let one = range_std_m(&wf, 40_000.0, 20.0, 1500.0);
        // An echo that starts after the direct path ends takes nothing from it.
        let apart = two_path_range_std_m(&wf, 40_000.0, 20.0, 45.0, -1.0, 1500.0);
        assert!((apart / one - 1.0).abs() < 1e-3, "{apart} vs {one}");
        // An overlapping one does: the shared stretch says nothing about
        // which path is which.
        let overlap = two_path_range_std_m(&wf, 40_000.0, 20.0, 5.3, -0.99, 1500.0);
        assert!(overlap > 1.05 * one, "{overlap} vs {one}");
        // A rectangular tone's start is not identifiable from the samples.
        let rect = two_path_range_std_m(&Waveform::default(), 40_000.0, 20.0, 5.3, -1.0, 1500.0);
        assert!(rect.is_infinite() || rect > 1.0, "{rect}");
    }

    #[test]
    fn censored_information_limits_and_a_known_value() {
        assert!((censored_sample_information(0.0, 1.0, 0.05) - 1.0).abs() < 1e-9);
        assert!(censored_sample_information(2.0, 1.0, 0.05) < 1e-12);
        assert!(censored_sample_information(-2.0, 1.0, 0.05) < 1e-12);
        // At the clip level: 1/2 + φ(0)²/(1/2) = 1/2 + 1/π.
        let at = censored_sample_information(1.0, 1.0, 0.05);
        assert!((at - (0.5 + 1.0 / PI)).abs() < 1e-6, "{at}");
        assert_eq!(censored_sample_information(3.0, f64::INFINITY, 0.05), 1.0);
    }

    #[test]
    fn clipped_bound_without_clipping_is_the_plain_bound_and_grows_with_it() {
        let wf = Waveform::default().with_ramps(100e-6);
        let plain = range_std_m(&wf, 40_000.0, 20.0, 1500.0);
        let unclipped = clipped_range_std_m(&wf, 40_000.0, 20.0, 2.0, f64::INFINITY, 1500.0);
        assert!(
            (unclipped / plain - 1.0).abs() < 1e-3,
            "{unclipped} vs {plain}"
        );
        // 2 × full scale, clipped at 0.9999: about 1.3× the plain bound.
        let clipped = clipped_range_std_m(&wf, 40_000.0, 20.0, 2.0, 0.9999, 1500.0);
        assert!(clipped > 1.15 * plain && clipped < 1.6 * plain, "{clipped}");
        assert!(
            clipped_range_std_m(&Waveform::default(), 40_000.0, 20.0, 2.0, 0.9999, 1500.0)
                .is_infinite()
        );
    }

    #[test]
    fn short_ramps_give_the_issue_figures() {
        // 100 µs ramps = one carrier period: the bound does not depend on
        // offset or phase (4.77 mm at 20 dB, 15.1 mm at 10 dB).
        let wf = Waveform::default().with_ramps(100e-6);
        let at20 = range_std_m(&wf, 40_000.0, 20.0, 1500.0);
        let at10 = range_std_m(&wf, 40_000.0, 10.0, 1500.0);
        assert!((at20 - 4.7746e-3).abs() < 2e-5, "{at20}");
        assert!((at10 / at20 - 10f64.sqrt()).abs() < 1e-6);
        let c = 1500.0;
        let avg = c * arrival_time_std_avg_info_s(&wf, 40_000.0, 20.0);
        assert!((avg - at20).abs() < 1e-6 * at20);
        // 50 µs ramps: 3.4 mm at 20 dB and 10.7 mm at 10 dB on average
        // information, larger as an average variance.
        let wf = Waveform::default().with_ramps(50e-6);
        let a20 = c * arrival_time_std_avg_info_s(&wf, 40_000.0, 20.0);
        let a10 = c * arrival_time_std_avg_info_s(&wf, 40_000.0, 10.0);
        assert!((a20 - 3.387e-3).abs() < 2e-5, "{a20}");
        assert!((a10 - 10.71e-3).abs() < 5e-5, "{a10}");
        assert!(range_std_m(&wf, 40_000.0, 20.0, c) > a20);
    }

    #[test]
    fn rectangular_tone_has_no_finite_bound() {
        assert!(range_std_m(&Waveform::default(), 40_000.0, 20.0, 1500.0).is_infinite());
    }
}
