//! Censored-data (Tobit) maximum likelihood of a clipped pulse's delay.
//!
//! A converter that saturates at ±clip reports `y = clip(s + n)`: a sample
//! inside the range is `N(s, σ²)`, a saturated one only says `s + n ≥ clip`
//! (or `≤ −clip`). The least-squares fit (`fit::lsq`) treats a saturated
//! sample as the value `clip`, so its model (a pulse far above full scale)
//! misses those samples by a deterministic, offset- and phase-dependent
//! amount: the delay it returns carries an error that does not shrink with
//! the SNR (the sweep's clipped class at 25–30 dB: RMSE 1.5× the censored
//! bound, `docs/ranging.md`, "Clipping (session 7)"). The likelihood that
//! matches the converter is, per sample `m` with model mean `μ_m(θ)`,
//!
//! ```text
//! ℓ_m = −(y_m − μ_m)² / 2σ²          |y_m| < clip
//! ℓ_m = ln Φ((μ_m − y_m) / σ)         y_m ≥ clip   (P(μ + n ≥ y_m))
//! ℓ_m = ln Φ((y_m − μ_m) / σ)         y_m ≤ −clip  (P(μ + n ≤ y_m))
//! ```
//!
//! with `μ_m = a·u(m − τ) + b·v(m − τ) + Σ c_k T_k(m)` the fit's own model
//! (`u, v = value_at(·, 0), value_at(·, π/2)` of the pulse, the Legendre
//! nuisance `fit::trend`). Its information is the censored-data bound's
//! (`crb::clipped_range_std_m`, `crb::censored_sample_information`): the
//! maximiser is the estimator that bound is the bound of. Each `ℓ_m` is
//! concave in `μ_m` (`d²/dμ² ln Φ = −λ(z)(z + λ(z))/σ² < 0`, `λ = φ/Φ`), so
//! Gauss–Newton steps from the least-squares fit (the curvature of each
//! `ℓ_m` times the outer product of `∂μ_m/∂θ`, second derivatives of `μ`
//! left out), each accepted only if it raises the likelihood (halving
//! otherwise), converge to the nearby maximum.
//!
//! [`censored_refine`] runs only on windows that hold saturated samples
//! (without them the likelihood is the least-squares one and the fit is
//! already its maximum: it returns `None` and the caller keeps the fit). It
//! allocates nothing (fixed-size arrays on the stack), never panics, and is
//! deterministic.

use super::fit::{solve_normal, trend, LsFit, PulseModel, MAX_BASIS, TREND_TERMS};
use core::f64::consts::PI;

/// Parameters of the censored fit: delay, the path's `a`, `b`, the nuisance.
const PARAMS: usize = 3 + TREND_TERMS;
/// Gauss–Newton steps at most. From the least-squares fit the delay moves
/// by a fraction of a sample; the iteration converges quadratically near the
/// maximum, so a few steps reach [`STOP_SAMPLES`].
const MAX_STEPS: usize = 8;
/// Halvings of a step that does not raise the likelihood.
const MAX_HALVINGS: usize = 6;
/// Stop when the delay step is below this, samples: 10⁻⁶ sample is
/// 0.04 µm at 40 kHz, far below any bound.
const STOP_SAMPLES: f64 = 1e-6;
/// Largest delay step, samples: the least-squares start is within a fraction
/// of a sample of the censored maximum (its error is a share of a sample even
/// at 4× full scale); a longer step leaves the neighbourhood where the
/// linearised model holds.
const MAX_DELAY_STEP_SAMPLES: f64 = 0.5;
/// Half step of the central difference for `∂μ/∂τ`, samples (the error is
/// O(h²) of the pulse's curvature: 10⁻⁸ relative).
const DIFF_SAMPLES: f64 = 1e-4;

/// The starting point and result of a censored fit: the path's delay
/// (samples, relative to the region's first sample), its start-referred
/// amplitude and carrier phase (`A·value_at(t − τ, φ)`), and the nuisance
/// coefficients of `fit::trend` over the region.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct PathFit {
    pub tau: f64,
    pub amp: f64,
    pub phase: f64,
    pub nuisance: [f64; TREND_TERMS],
}

/// The censored data of one region: samples, weights (0: left out, e.g.
/// impulsive), the clip level (full scale) and the noise deviation per
/// sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Censored<'a> {
    pub y: &'a [f64],
    pub w: &'a [f64],
    pub clip: f64,
    pub sigma: f64,
}

/// What a sample says under the censored model.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Obs {
    /// Inside the converter's range: its value.
    Value,
    /// Saturated high: the true value is at least `y`.
    AtLeast,
    /// Saturated low: at most `y`.
    AtMost,
}

impl Censored<'_> {
    fn obs(&self, m: usize) -> Obs {
        let y = self.y[m];
        if y >= self.clip {
            Obs::AtLeast
        } else if y <= -self.clip {
            Obs::AtMost
        } else {
            Obs::Value
        }
    }

    /// Saturated samples with non-zero weight.
    pub fn saturated(&self) -> usize {
        (0..self.y.len().min(self.w.len()))
            .filter(|&m| self.w[m] != 0.0 && self.obs(m) != Obs::Value)
            .count()
    }
}

/// `ln Φ(z)`, accurate in the far lower tail (no underflow: the Chebyshev
/// form of `crb::erfc` is `t·e^{poly}`, whose logarithm is taken directly).
pub(crate) fn ln_normal_cdf(z: f64) -> f64 {
    if z >= 0.0 {
        // Φ(z) = 1 − ½ erfc(z/√2), close to 1: ln(1 − q).
        (-0.5 * super::crb::erfc(z / core::f64::consts::SQRT_2)).ln_1p()
    } else {
        // Φ(z) = ½ erfc(|z|/√2) = ½ t e^{poly}.
        super::crb::ln_erfc(-z / core::f64::consts::SQRT_2) - core::f64::consts::LN_2
    }
}

/// The inverse Mills ratio `λ(z) = φ(z)/Φ(z)`, stable for any `z`.
fn mills(z: f64) -> f64 {
    (-0.5 * z * z - 0.5 * (2.0 * PI).ln() - ln_normal_cdf(z)).exp()
}

/// One sample's log-likelihood at model mean `mu`, its derivative in `mu`
/// and its curvature `−d²ℓ/dμ²` (≥ 0).
fn sample_terms(obs: Obs, y: f64, mu: f64, sigma: f64) -> (f64, f64, f64) {
    let s2 = sigma * sigma;
    match obs {
        Obs::Value => {
            let r = y - mu;
            (-0.5 * r * r / s2, r / s2, 1.0 / s2)
        }
        Obs::AtLeast | Obs::AtMost => {
            // z = ±(μ − y)/σ: the standardised margin by which the model
            // clears the clip level in the saturated direction.
            let sign = if obs == Obs::AtLeast { 1.0 } else { -1.0 };
            let z = sign * (mu - y) / sigma;
            let lam = mills(z);
            let curv = (lam * (z + lam)).clamp(0.0, 1.0) / s2;
            (ln_normal_cdf(z), sign * lam / sigma, curv)
        }
    }
}

/// The model mean at region index `m` and its gradient in
/// `(τ, a, b, c_0 … c_7)`.
fn mean_and_gradient(
    model: &PulseModel,
    m: usize,
    len: usize,
    tau: f64,
    ab: [f64; 2],
    nuisance: &[f64; TREND_TERMS],
    grad: &mut [f64; PARAMS],
) -> f64 {
    let x = m as f64 - tau;
    let (u, v) = model.uv(x);
    let (up, vp) = model.uv(x + DIFF_SAMPLES);
    let (um, vm) = model.uv(x - DIFF_SAMPLES);
    // ∂μ/∂τ = −∂μ/∂x.
    grad[0] = -(ab[0] * (up - um) + ab[1] * (vp - vm)) / (2.0 * DIFF_SAMPLES);
    grad[1] = u;
    grad[2] = v;
    let t = trend(m, len);
    grad[3..].copy_from_slice(&t);
    model_mean(ab, u, v, &t, nuisance)
}

/// The model mean at region index `m` ([`mean_and_gradient`]'s, without
/// the gradient).
fn mean(
    model: &PulseModel,
    m: usize,
    len: usize,
    tau: f64,
    ab: [f64; 2],
    nuisance: &[f64; TREND_TERMS],
) -> f64 {
    let (u, v) = model.uv(m as f64 - tau);
    model_mean(ab, u, v, &trend(m, len), nuisance)
}

/// `μ = a·u + b·v + Σ c_k T_k`: the path's basis values `u, v` and the
/// nuisance basis `t` at one sample, combined.
#[inline(always)]
fn model_mean(
    ab: [f64; 2],
    u: f64,
    v: f64,
    t: &[f64; TREND_TERMS],
    nuisance: &[f64; TREND_TERMS],
) -> f64 {
    ab[0] * u + ab[1] * v + t.iter().zip(nuisance).map(|(t, c)| t * c).sum::<f64>()
}

/// The censored log-likelihood of `data` at `(tau, a, b, nuisance)`.
fn log_likelihood(
    model: &PulseModel,
    data: &Censored,
    tau: f64,
    ab: [f64; 2],
    nuisance: &[f64; TREND_TERMS],
) -> f64 {
    let len = data.y.len();
    let mut ll = 0.0;
    for m in 0..len.min(data.w.len()) {
        if data.w[m] == 0.0 {
            continue;
        }
        let mu = mean(model, m, len, tau, ab, nuisance);
        ll += data.w[m] * sample_terms(data.obs(m), data.y[m], mu, data.sigma).0;
    }
    ll
}

/// The gradient of [`log_likelihood`] in `(τ, a, b, c…)` and the
/// Gauss–Newton matrix (lower triangle).
fn score_and_information(
    model: &PulseModel,
    data: &Censored,
    tau: f64,
    ab: [f64; 2],
    nuisance: &[f64; TREND_TERMS],
) -> ([f64; MAX_BASIS], [[f64; MAX_BASIS]; MAX_BASIS]) {
    let len = data.y.len();
    let mut score = [0.0; MAX_BASIS];
    let mut info = [[0.0; MAX_BASIS]; MAX_BASIS];
    let mut g = [0.0; PARAMS];
    for m in 0..len.min(data.w.len()) {
        let w = data.w[m];
        if w == 0.0 {
            continue;
        }
        let mu = mean_and_gradient(model, m, len, tau, ab, nuisance, &mut g);
        let (_, d1, curv) = sample_terms(data.obs(m), data.y[m], mu, data.sigma);
        for i in 0..PARAMS {
            score[i] += w * d1 * g[i];
            let wg = w * curv * g[i];
            for j in 0..=i {
                info[i][j] += wg * g[j];
            }
        }
    }
    (score, info)
}

/// Refines a least-squares path fit of a region that holds saturated
/// samples to the censored-data maximum likelihood (module doc). `None`
/// when nothing needs it or nothing better is found: no saturated sample
/// in the region (the least-squares fit is then the maximum), a
/// rectangular tone (its samples do not move with a sub-sample delay: no
/// delay information beyond the sample grid, where the least-squares fit
/// already returns the middle of the best interval), a noise level that
/// is not positive and finite, a singular information matrix, or a
/// maximum further than [`MAX_DELAY_STEP_SAMPLES`] × `MAX_STEPS` from the
/// start. The result never has a lower likelihood than the start.
pub(crate) fn censored_refine(
    model: &PulseModel,
    data: &Censored,
    start: &PathFit,
) -> Option<PathFit> {
    if model.rect
        || !(data.sigma > 0.0 && data.sigma.is_finite())
        || !(data.clip > 0.0 && data.clip.is_finite())
        || data.saturated() == 0
    {
        return None;
    }
    let mut tau = start.tau;
    let mut ab = [start.amp * start.phase.cos(), start.amp * start.phase.sin()];
    let mut nu = start.nuisance;
    let mut ll = log_likelihood(model, data, tau, ab, &nu);
    if !ll.is_finite() {
        return None;
    }
    for _ in 0..MAX_STEPS {
        let (score, info) = score_and_information(model, data, tau, ab, &nu);
        let mut step = solve_normal(&info, &score, PARAMS)?;
        if !step[..PARAMS].iter().all(|s| s.is_finite()) {
            return None;
        }
        // Trust region on the delay (the other parameters scale with it).
        let cut = (MAX_DELAY_STEP_SAMPLES / step[0].abs()).min(1.0);
        step.iter_mut().for_each(|s| *s *= cut);
        let mut accepted = false;
        for _ in 0..=MAX_HALVINGS {
            let t = tau + step[0];
            let a = [ab[0] + step[1], ab[1] + step[2]];
            let mut n = nu;
            for k in 0..TREND_TERMS {
                n[k] += step[3 + k];
            }
            let l = log_likelihood(model, data, t, a, &n);
            if l.is_finite() && l >= ll {
                (tau, ab, nu, ll) = (t, a, n, l);
                accepted = true;
                break;
            }
            step.iter_mut().for_each(|s| *s *= 0.5);
        }
        if !accepted || step[0].abs() < STOP_SAMPLES {
            break;
        }
    }
    if (tau - start.tau).abs() > MAX_DELAY_STEP_SAMPLES * MAX_STEPS as f64 {
        return None;
    }
    Some(PathFit {
        tau,
        amp: ab[0].hypot(ab[1]),
        phase: ab[1].atan2(ab[0]),
        nuisance: nu,
    })
}

/// The delay of an accepted single-path least-squares fit `fit` at `tau`
/// (samples from `y[0]`) of the region `y`, `w` (the fit's samples and
/// weights, its nuisance over `y.len()` samples), refined to the
/// censored-data maximum likelihood when the region holds samples at or
/// beyond `clip`; otherwise (or when [`censored_refine`] finds nothing
/// better) `tau` itself. `sigma2` is the noise variance per sample.
pub(crate) fn censored_delay(
    model: &PulseModel,
    y: &[f64],
    w: &[f64],
    clip: f64,
    sigma2: f64,
    tau: f64,
    fit: &LsFit,
) -> f64 {
    let mut nuisance = [0.0; TREND_TERMS];
    nuisance.copy_from_slice(&fit.coef[2..2 + TREND_TERMS]);
    let start = PathFit {
        tau,
        amp: fit.amp[0],
        phase: fit.phase[0],
        nuisance,
    };
    let data = Censored {
        y,
        w,
        clip,
        sigma: sigma2.sqrt(),
    };
    censored_refine(model, &data, &start).map_or(tau, |f| f.tau)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The samples `y` (weights `w`) of a converter saturating at ±1.
    fn at_full_scale<'a>(y: &'a [f64], w: &'a [f64], sigma: f64) -> Censored<'a> {
        Censored {
            y,
            w,
            clip: 1.0,
            sigma,
        }
    }
    use crate::ranging::fit::{refine, Region};
    use crate::rng::Rng;
    use crate::waveform::{Envelope, Waveform};

    const FS: f64 = 48_000.0;

    /// A region of `len` samples holding `peak·value_at(t − τ, φ)` plus
    /// white noise `sigma`, read through a converter saturating at ±1.
    fn capture(
        wf: &Waveform,
        len: usize,
        tau: f64,
        phase: f64,
        peak: f64,
        sigma: f64,
        rng: &mut Rng,
    ) -> Vec<f64> {
        (0..len)
            .map(|m| {
                let s = peak * wf.value_at((m as f64 - tau) / FS, phase);
                (s + sigma * rng.gaussian()).clamp(-1.0, 1.0)
            })
            .collect()
    }

    /// The least-squares fit of `y` as the fit module does it (delay
    /// searched ±1 sample around `guess`), as a [`PathFit`].
    fn least_squares(model: &PulseModel, y: &[f64], guess: f64) -> PathFit {
        let w = vec![1.0; y.len()];
        let sn: Vec<f64> = (0..y.len())
            .map(|m| (model.omega * m as f64).sin())
            .collect();
        let cn: Vec<f64> = (0..y.len())
            .map(|m| (model.omega * m as f64).cos())
            .collect();
        let reg = Region::new(y, &w, 0.0, &sn, &cn);
        let (tau, f) = refine(model, &reg, [0.0; 2], 1, 0, guess - 1.0, guess + 1.0);
        let mut nuisance = [0.0; TREND_TERMS];
        nuisance.copy_from_slice(&f.coef[2..2 + TREND_TERMS]);
        PathFit {
            tau,
            amp: f.amp[0],
            phase: f.phase[0],
            nuisance,
        }
    }

    #[test]
    fn ln_normal_cdf_matches_the_cdf_and_its_tail() {
        for z in [-3.0, -1.0, 0.0, 0.5, 2.0] {
            let direct = super::super::crb::normal_cdf(z).ln();
            assert!((ln_normal_cdf(z) - direct).abs() < 1e-6, "{z}");
        }
        // Far tail: ln Φ(z) ≈ −z²/2 − ln(−z√(2π)).
        let z = -40.0f64;
        let asym = -0.5 * z * z - (-z * (2.0 * PI).sqrt()).ln();
        assert!(
            (ln_normal_cdf(z) - asym).abs() < 1e-3,
            "{}",
            ln_normal_cdf(z)
        );
        assert!((mills(-40.0) - 40.0).abs() < 0.1);
        assert!((mills(0.0) - 2.0 * (0.5 / PI).sqrt()).abs() < 1e-6);
    }

    #[test]
    fn score_matches_finite_differences_of_the_likelihood() {
        let wf = Waveform::default().with_ramps(60e-6);
        let model = PulseModel::new(wf, FS);
        let mut rng = Rng::new(3);
        let y = capture(&wf, 70, 10.3, 0.7, 3.0, 0.02, &mut rng);
        let w = vec![1.0; y.len()];
        let data = at_full_scale(&y, &w, 0.02);
        assert!(data.saturated() > 10);
        // Away from the truth, so every kind of sample has a sizeable score.
        let tau = 10.45;
        let ab = [2.7, 1.1];
        let mut nu = [0.0; TREND_TERMS];
        nu[0] = 0.01;
        nu[1] = -0.02;
        let (score, _) = score_and_information(&model, &data, tau, ab, &nu);
        let h = 1e-6;
        let at = |p: &[f64; PARAMS]| {
            let mut n = [0.0; TREND_TERMS];
            n.copy_from_slice(&p[3..]);
            log_likelihood(&model, &data, p[0], [p[1], p[2]], &n)
        };
        let mut p0 = [0.0; PARAMS];
        p0[0] = tau;
        p0[1] = ab[0];
        p0[2] = ab[1];
        p0[3..].copy_from_slice(&nu);
        for i in 0..PARAMS {
            let (mut hi, mut lo) = (p0, p0);
            hi[i] += h;
            lo[i] -= h;
            let fd = (at(&hi) - at(&lo)) / (2.0 * h);
            let tol = 1e-4 * score[i].abs().max(1.0);
            assert!(
                (fd - score[i]).abs() < tol,
                "param {i}: {fd} vs {}",
                score[i]
            );
        }
    }

    #[test]
    fn an_unclipped_window_keeps_the_least_squares_fit() {
        let wf = Waveform::default().with_ramps(100e-6);
        let model = PulseModel::new(wf, FS);
        let mut rng = Rng::new(5);
        let y = capture(&wf, 80, 12.6, -1.2, 0.5, 0.01, &mut rng);
        let ls = least_squares(&model, &y, 12.6);
        let w = vec![1.0; y.len()];
        let data = at_full_scale(&y, &w, 0.01);
        assert_eq!(data.saturated(), 0);
        assert_eq!(censored_refine(&model, &data, &ls), None);
        // And the least-squares fit is the censored likelihood's maximum
        // there: its score vanishes to the delay search's tolerance (a
        // bracket of 0.05 of the delay's estimated s.d., `fit::refine`:
        // at most 0.1 of the CRB; measured 0.0068 of it, asserted at 0.015).
        let ab = [ls.amp * ls.phase.cos(), ls.amp * ls.phase.sin()];
        let (score, info) = score_and_information(&model, &data, ls.tau, ab, &ls.nuisance);
        let step = solve_normal(&info, &score, PARAMS).unwrap();
        let mut e0 = score.map(|_| 0.0);
        e0[0] = 1.0;
        let crb_sd = solve_normal(&info, &e0, PARAMS).unwrap()[0].sqrt();
        assert!(
            step[0].abs() < 0.015 * crb_sd,
            "delay step {} samples, CRB {crb_sd}",
            step[0]
        );
    }

    #[test]
    fn rectangular_tone_is_left_to_the_least_squares_fit() {
        let wf = Waveform::default();
        let model = PulseModel::new(wf, FS);
        let mut rng = Rng::new(7);
        let y = capture(&wf, 80, 12.6, 0.3, 3.0, 0.01, &mut rng);
        let ls = least_squares(&model, &y, 12.6);
        let w = vec![1.0; y.len()];
        let data = at_full_scale(&y, &w, 0.01);
        assert!(data.saturated() > 0);
        assert_eq!(censored_refine(&model, &data, &ls), None);
    }

    /// A pulse at 3× full scale, 25 dB: the censored fit's delay is closer
    /// to the truth than the least-squares fit's, on average over seeds,
    /// for raised-cosine edges and for the resonant transducer. Measured
    /// (200 seeds): 0.121 vs 0.299 samples (bound 0.097) and 0.289 vs
    /// 0.375 (bound 0.253).
    #[test]
    fn censored_fit_beats_least_squares_at_three_times_full_scale() {
        for wf in [
            Waveform::default().with_ramps(50e-6),
            Waveform::default().with_envelope(Envelope::Resonator { q: 6.0 }),
        ] {
            let model = PulseModel::new(wf, FS);
            let peak = 3.0;
            let sigma = peak / (2.0 * 10f64.powf(2.5)).sqrt();
            let len = (wf.support_s() * FS).ceil() as usize + 24;
            let (mut ls_sq, mut ml_sq, mut ls_amp_sq, mut ml_amp_sq) = (0.0, 0.0, 0.0, 0.0);
            let seeds = 200;
            for seed in 0..seeds {
                let mut rng = Rng::new(1000 + seed);
                let tau = 10.0 + rng.uniform();
                let phase = rng.uniform_in(-PI, PI);
                let y = capture(&wf, len, tau, phase, peak, sigma, &mut rng);
                let ls = least_squares(&model, &y, tau.round());
                let w = vec![1.0; len];
                let data = at_full_scale(&y, &w, sigma);
                let ml = censored_refine(&model, &data, &ls).expect("saturated samples");
                ls_sq += (ls.tau - tau).powi(2);
                ml_sq += (ml.tau - tau).powi(2);
                ls_amp_sq += (ls.amp - peak).powi(2);
                ml_amp_sq += (ml.amp - peak).powi(2);
            }
            let rms = |sq: f64| (sq / seeds as f64).sqrt();
            let (ls_rms, ml_rms) = (rms(ls_sq), rms(ml_sq));
            let bound = crate::ranging::crb::clipped_range_std_m(&wf, FS, 25.0, peak, 1.0, FS);
            println!(
                "{:?}: delay RMS error ML {ml_rms:.4} vs LS {ls_rms:.4} samples (censored bound {bound:.4}); amplitude ML {:.3} vs LS {:.3}",
                wf.envelope,
                rms(ml_amp_sq),
                rms(ls_amp_sq)
            );
            assert!(
                ml_rms < ls_rms,
                "{:?}: ML {ml_rms} vs LS {ls_rms}",
                wf.envelope
            );
            // Its amplitude is the pulse's, not the clipped capture's (the
            // least-squares amplitude is pulled toward full scale).
            assert!(ml_amp_sq < ls_amp_sq);
        }
    }

    #[test]
    fn refine_is_deterministic_and_never_lowers_the_likelihood() {
        let wf = Waveform::default().with_ramps(80e-6);
        let model = PulseModel::new(wf, FS);
        let mut rng = Rng::new(11);
        let y = capture(&wf, 80, 12.2, 2.0, 2.5, 0.01, &mut rng);
        let ls = least_squares(&model, &y, 12.0);
        let w = vec![1.0; y.len()];
        let data = at_full_scale(&y, &w, 0.01);
        let a = censored_refine(&model, &data, &ls).unwrap();
        assert_eq!(Some(a), censored_refine(&model, &data, &ls));
        let ll = |p: &PathFit| {
            log_likelihood(
                &model,
                &data,
                p.tau,
                [p.amp * p.phase.cos(), p.amp * p.phase.sin()],
                &p.nuisance,
            )
        };
        assert!(ll(&a) >= ll(&ls));
    }
}
