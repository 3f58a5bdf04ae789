//! The tail of the track gate's joint statistic maximised over a scan of
//! consecutive lags (`ranging::gate`): the false-alarm probability its
//! threshold is derived from.
//!
//! At one lag, the sum `X` over `k` live channels of each channel's coarse
//! power over its noise mean is, in white noise, Gamma(k, 1) (each power a
//! unit exponential, `gate::gamma_tail`). The gate takes the largest sum
//! over `Q` consecutive lags. The union bound `Q·Q_k(t)` treats those `Q`
//! sums as if each could exceed `t` on its own; but two adjacent lags of a
//! pulse-long matched filter are nearly the same sum (their intensity
//! correlation `ρ` is 0.90 for a 2 ms rectangle at 40 kHz, 0.98 for the
//! resonator:8 pulse with its ringing), so the bound
//! counts most excursions several times. The **first-exceedance bound**
//! counts each excursion once, at the lag where it starts:
//!
//! `P(max_{i<Q} X_i > t) ≤ P(X_0 > t) + Σ_{i=1}^{Q−1} P(X_{i−1} ≤ t < X_i)
//!                       = Q_k(t) + (Q − 1)·u_k(t)`
//!
//! (the maximum exceeds `t` only if `X_0` does or the sequence crosses `t`
//! upward somewhere; the sequence is stationary in white noise). It is an
//! upper bound for any dependence beyond adjacent lags, and nearly exact
//! for a high threshold, where an excursion rarely dips below `t` and comes
//! back within one scan.
//!
//! **The crossing probability** `u_k(t) = P(X ≤ t < Y)` for `(X, Y)` the sums
//! at two adjacent lags. On each channel the two complex outputs (unit
//! power) are jointly circular Gaussian with correlation `r`, `|r|² = ρ`
//! (`Coarse::adjacent_lag_correlation`), so `z' = r·z + √(1−ρ)·w` with `w`
//! independent. Given the channels' `z` (sum of powers `X = x`),
//! `Y/(1−ρ)` is a noncentral Gamma: a Poisson(`μ = ρx/(1−ρ)`) mixture of
//! Gamma(`k + N`). With `P(Gamma(m) > s) = P(Poisson(s) ≤ m − 1)`:
//!
//! `P(Y > t | X = x) = P(N_s ≤ k − 1 + N_μ)`, `s = t/(1−ρ)`,
//! `N_s ~ Poisson(s)`, `N_μ ~ Poisson(μ)` independent,
//!
//! and `u_k(t) = ∫₀ᵗ f_k(x)·P(Y > t | X = x) dx`, `f_k` the Gamma(k) density
//! (composite Simpson; the Poisson sums by their recurrences from the
//! mode, ± `POISSON_SIGMAS` standard deviations). This is Kibble's
//! bivariate gamma, the joint law of two adjacent squared envelopes summed
//! over channels.
//!
//! `u_k` is tabulated once ([`ScanTail::new`], `TAIL_POINTS` values of `t`
//! for k = 2 and 3; 45–140 ms at construction, only with the gate on) and
//! interpolated in `ln u`, so a ping's threshold is a bisection on a few
//! flops. Outside the table, or without a correlation
//! (`ScanTail::default`), the union bound serves (`u_k = Q_k`).

use super::gate::gamma_tail;

/// Smallest `t` of the table.
const TAIL_T0: f64 = 2.0;
/// Step of the table in `t`.
const TAIL_DT: f64 = 0.5;
/// Values of `t` in the table: up to `TAIL_T0 + (TAIL_POINTS − 1)·TAIL_DT`
/// = 50, where `Q₃(t) ≈ 2·10⁻¹⁹`, far below any false-alarm probability a
/// gate is designed for.
const TAIL_POINTS: usize = 97;
/// Simpson intervals of the integral over `x`.
const SIMPSON_INTERVALS: usize = 128;
/// Poisson terms summed within this many standard deviations of the mean
/// (plus `POISSON_PAD`): by the Chernoff bound a Poisson(λ) tail beyond
/// `λ ± a` holds at most `exp(−a²/(2(λ + a/3)))`, below e^(−37) for
/// `a = 10√λ` and λ ≥ 100 (and the pad covers smaller λ): far below the
/// sums' f64 resolution.
const POISSON_SIGMAS: f64 = 10.0;
/// Terms added beyond `POISSON_SIGMAS` for small means.
const POISSON_PAD: f64 = 20.0;
/// Largest correlation tabulated: a longer filter's (a 10 ms pulse at
/// 96 kHz, 0.998) is taken at this one. The crossing probability falls as
/// `ρ` grows (Kibble's joint tail `P(X > t, Y > t)` rises with `ρ`: its
/// series in `ρⁿ` has non-negative terms), so a smaller `ρ` overstates it:
/// conservative, and it bounds the table's cost (Poisson means up to
/// `t/(1 − ρ)`).
const RHO_MAX: f64 = 0.995;

/// The table of `ln u_k(t)` (module docs) for k = 2, 3 live channels.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ScanTail {
    /// `ln u_k(t)` at `t = TAIL_T0 + i·TAIL_DT`, `[k = 2, k = 3]`; `None`:
    /// the union bound.
    ln_up: Option<[[f64; TAIL_POINTS]; 2]>,
}

impl Default for ScanTail {
    /// The union bound (no correlation assumed).
    fn default() -> Self {
        ScanTail { ln_up: None }
    }
}

impl ScanTail {
    /// The table for adjacent lags of intensity correlation `rho`; a
    /// correlation outside `(0, 1)` (a one-tap filter, or NaN) leaves the
    /// union bound.
    pub fn new(rho: f64) -> Self {
        if !(rho > 0.0 && rho < 1.0) {
            return ScanTail::default();
        }
        let rho = rho.min(RHO_MAX);
        let mut ln_up = [[0.0; TAIL_POINTS]; 2];
        for (row, k) in ln_up.iter_mut().zip([2u32, 3]) {
            for (i, v) in row.iter_mut().enumerate() {
                let t = TAIL_T0 + i as f64 * TAIL_DT;
                // u_k ≤ Q_k: the crossing needs Y > t.
                let u = crossing(k, rho, t).min(gamma_tail(k, t));
                *v = u.max(f64::MIN_POSITIVE).ln();
            }
        }
        ScanTail { ln_up: Some(ln_up) }
    }

    /// `u_k(t)`: the table's, interpolated in `ln u` (the chord of a concave
    /// curve: at most 0.2 % low at the `t` a gate uses, which moves its
    /// threshold by 0.002); the union bound's
    /// `Q_k(t)` outside it or for `k` other than 2 and 3.
    fn up(&self, k: u32, t: f64) -> f64 {
        let row = match (self.ln_up.as_ref(), k) {
            (Some(tab), 2) => &tab[0],
            (Some(tab), 3) => &tab[1],
            _ => return gamma_tail(k, t),
        };
        let x = (t - TAIL_T0) / TAIL_DT;
        if !(x >= 0.0 && x <= (TAIL_POINTS - 1) as f64) {
            return gamma_tail(k, t);
        }
        let i = (x.floor() as usize).min(TAIL_POINTS - 2);
        let f = x - i as f64;
        ((1.0 - f) * row[i] + f * row[i + 1]).exp()
    }

    /// Bound on the probability that the `k`-channel sum exceeds `t`
    /// somewhere in a scan of `cells` consecutive lags of noise alone:
    /// `Q_k(t) + (cells − 1)·u_k(t)` (module docs).
    pub fn scan_tail(&self, k: u32, cells: f64, t: f64) -> f64 {
        gamma_tail(k, t) + (cells - 1.0).max(0.0) * self.up(k, t)
    }

    /// The threshold whose [`ScanTail::scan_tail`] over `cells` lags is
    /// `pfa` (bisection, 100 fixed steps: exact to f64 and deterministic;
    /// the bound falls with `t`).
    pub fn threshold(&self, k: u32, cells: f64, pfa: f64) -> f64 {
        let (mut lo, mut hi) = (0.0f64, 800.0f64);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if self.scan_tail(k, cells, mid) > pfa {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        0.5 * (lo + hi)
    }
}

/// `ln n!` (exact sum below 32, Stirling's series with three correction
/// terms above: error below 1e-15 relative there).
fn ln_factorial(n: f64) -> f64 {
    if n < 32.0 {
        let mut s = 0.0;
        let mut i = 2.0;
        while i <= n {
            s += f64::ln(i);
            i += 1.0;
        }
        return s;
    }
    let x = n + 1.0;
    (x - 0.5) * x.ln() - x + 0.5 * (2.0 * core::f64::consts::PI).ln() + 1.0 / (12.0 * x)
        - 1.0 / (360.0 * x * x * x)
        + 1.0 / (1260.0 * x.powi(5))
}

/// The Poisson(`lambda`) probabilities over the summed range: the first
/// index and the probability there (`lambda > 0`).
fn poisson_start(lambda: f64) -> (f64, f64) {
    let lo = (lambda - POISSON_SIGMAS * lambda.sqrt() - POISSON_PAD)
        .max(0.0)
        .floor();
    let ln_p = lo * lambda.ln() - lambda - ln_factorial(lo);
    (lo, ln_p.exp())
}

/// Last index summed for Poisson(`lambda`).
fn poisson_end(lambda: f64) -> f64 {
    (lambda + POISSON_SIGMAS * lambda.sqrt() + POISSON_PAD).ceil()
}

/// `P(Y > t | X = x)` for the `k`-channel sums `X`, `Y` at adjacent lags of
/// intensity correlation `rho`: `P(N_s ≤ k − 1 + N_μ)` (module docs).
fn exceed_given(k: u32, rho: f64, t: f64, x: f64) -> f64 {
    let s = t / (1.0 - rho);
    let mu = rho * x / (1.0 - rho);
    let k1 = f64::from(k) - 1.0;
    // N_μ's probabilities, from its first summed index up.
    let (m_lo, mut p_mu) = if mu > 0.0 {
        poisson_start(mu)
    } else {
        (0.0, 1.0)
    };
    let m_hi = if mu > 0.0 { poisson_end(mu) } else { 0.0 };
    // Poisson(s)'s CDF at k − 1 + m, built up from its first summed index.
    let (j_lo, mut p_s) = poisson_start(s);
    let j_hi = poisson_end(s);
    let mut j = j_lo;
    let mut cdf = 0.0;
    let mut total = 0.0;
    let mut m = m_lo;
    while m <= m_hi {
        let top = k1 + m;
        while j <= top && j <= j_hi {
            cdf += p_s;
            j += 1.0;
            p_s *= s / j;
        }
        // Past the summed range the CDF is 1 (to f64).
        let f = if top > j_hi { 1.0 } else { cdf.min(1.0) };
        total += p_mu * f;
        m += 1.0;
        p_mu *= mu / m;
    }
    total.min(1.0)
}

/// `u_k(t) = P(X ≤ t < Y)` (module docs): Simpson over `x` in `[lo, t]`,
/// `lo` where the integrand is negligible: `Y` given `x` has standard
/// deviation at most `σ = √((1−ρ)(2t + k))` for `x ≤ t`, and reaching `t`
/// from `x` needs `t − x` above its mean `ρx + (1−ρ)k ≤ x + k`; 20σ + k
/// below `t` that is beyond e^(−200).
fn crossing(k: u32, rho: f64, t: f64) -> f64 {
    let kf = f64::from(k);
    let sigma = ((1.0 - rho) * (2.0 * t + kf)).sqrt();
    let lo = (t - 20.0 * sigma - kf).max(0.0);
    simpson(lo, t, SIMPSON_INTERVALS, |x| {
        gamma_density(k, x) * exceed_given(k, rho, t, x)
    })
}

/// The Gamma(`k`, 1) density at `x` (0 for `x ≤ 0`).
fn gamma_density(k: u32, x: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    let kf = f64::from(k);
    ((kf - 1.0) * x.ln() - x - ln_factorial(kf - 1.0)).exp()
}

/// Composite Simpson's rule for `f` over `[lo, hi]`, `n` (even) intervals.
fn simpson(lo: f64, hi: f64, n: usize, f: impl Fn(f64) -> f64) -> f64 {
    let h = (hi - lo) / n as f64;
    let mut sum = 0.0;
    for i in 0..=n {
        let w = if i == 0 || i == n {
            1.0
        } else if i % 2 == 1 {
            4.0
        } else {
            2.0
        };
        sum += w * f(lo + i as f64 * h);
    }
    sum * h / 3.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn ln_factorial_is_exact_across_its_two_branches() {
        let mut exact = 0.0;
        for n in 1..200u32 {
            exact += f64::from(n).ln();
            let got = ln_factorial(f64::from(n));
            assert!(
                (got - exact).abs() <= 1e-12 * exact.max(1.0),
                "{n}: {got} vs {exact}"
            );
        }
    }

    #[test]
    fn independent_lags_cross_with_the_product_of_their_tails() {
        // ρ → 0: P(X ≤ t < Y) = (1 − Q_k(t))·Q_k(t).
        for k in [2u32, 3] {
            for t in [3.0, 8.0, 15.0] {
                let q = gamma_tail(k, t);
                let got = crossing(k, 1e-9, t);
                // Simpson's error on the Gamma density over [0, t]: 1e-4.
                assert!(
                    (got / ((1.0 - q) * q) - 1.0).abs() < 1e-4,
                    "k {k} t {t}: {got}"
                );
            }
        }
    }

    #[test]
    fn a_given_x_mixes_to_the_marginal_tail() {
        // ∫ f_k(x)·P(Y > t | x) dx over all x is Q_k(t): integrate the
        // conditional over [0, 80] and compare.
        for (k, rho, t) in [(3u32, 0.9, 10.0), (2, 0.5, 6.0), (3, 0.99, 14.0)] {
            let got = simpson(0.0, 80.0, 4000, |x| {
                gamma_density(k, x) * exceed_given(k, rho, t, x)
            });
            let want = gamma_tail(k, t);
            assert!(
                (got / want - 1.0).abs() < 1e-6,
                "{k} {rho} {t}: {got} vs {want}"
            );
        }
    }

    /// `n` pairs of adjacent-lag sums over `k` channels, each channel's pair
    /// of unit-power circular Gaussians with correlation `√rho`.
    fn crossing_rate(k: u32, rho: f64, t: f64, n: usize, seed: u64) -> f64 {
        let mut rng = Rng::new(seed);
        let (r, c) = (rho.sqrt(), (1.0 - rho).sqrt());
        let h = core::f64::consts::FRAC_1_SQRT_2;
        let mut hits = 0usize;
        for _ in 0..n {
            let (mut x, mut y) = (0.0, 0.0);
            for _ in 0..k {
                let (a, b) = (h * rng.gaussian(), h * rng.gaussian());
                let (wa, wb) = (h * rng.gaussian(), h * rng.gaussian());
                let (a2, b2) = (r * a + c * wa, r * b + c * wb);
                x += a * a + b * b;
                y += a2 * a2 + b2 * b2;
            }
            hits += usize::from(x <= t && y > t);
        }
        hits as f64 / n as f64
    }

    #[test]
    fn the_crossing_probability_matches_a_simulation() {
        // 400 000 pairs: at these t the crossings number 1 500–6 000, a
        // standard error of 1.3–2.6 %; 4 standard errors allowed.
        for (k, rho, t) in [(3u32, 0.9, 10.0), (3, 0.95, 8.0), (2, 0.8, 6.0)] {
            let n = 400_000;
            let sim = crossing_rate(k, rho, t, n, 7 + k as u64);
            let got = crossing(k, rho, t);
            let se = (got / n as f64).sqrt();
            assert!(
                (sim - got).abs() < 4.0 * se,
                "{k} {rho} {t}: sim {sim} vs {got}"
            );
        }
    }

    #[test]
    fn correlated_lags_lower_the_threshold_below_the_union_bound() {
        // A 2 ms rectangle at 40 kHz: 20 coarse lags per pulse, ρ = 0.95².
        let tail = ScanTail::new(0.95f64.powi(2));
        let union = ScanTail::default();
        for cells in [1.0, 5.0, 20.0, 50.0] {
            let (a, b) = (
                tail.threshold(3, cells, 3e-5),
                union.threshold(3, cells, 3e-5),
            );
            if cells == 1.0 {
                assert!((a - b).abs() < 1e-9, "{a} vs {b}");
            } else {
                assert!(a < b - 0.3, "{cells}: {a} vs {b}");
            }
            // The bound it solves is the one it reports.
            assert!((tail.scan_tail(3, cells, a) / 3e-5 - 1.0).abs() < 1e-9);
        }
        // Out of the table: the union bound.
        assert_eq!(
            tail.scan_tail(3, 20.0, 60.0),
            union.scan_tail(3, 20.0, 60.0)
        );
    }

    #[test]
    fn the_table_interpolates_the_crossing_probability() {
        let rho = 0.9;
        let tail = ScanTail::new(rho);
        for t in [7.3, 12.1, 18.7, 25.2] {
            let exact = crossing(3, rho, t);
            let got = tail.up(3, t);
            // Linear in ln u over steps of 0.5: the chord of a concave
            // curve, at most 0.2 % low here (the threshold 0.002 lower).
            assert!(got <= exact * (1.0 + 1e-9), "{t}: {got} vs {exact}");
            assert!(got / exact > 0.998, "{t}: {got} vs {exact}");
        }
    }

    /// The bound against the core's own coarse filter in white noise: the
    /// largest three-channel sum over scans of 20 lags, for the gate
    /// trial's 2 ms resonator:8 pulse and a 2 ms rectangle at 40 kHz. The
    /// measured exceedance must lie under the bound (4 standard errors of
    /// slack) and near it (the simulation in the module's derivation gave
    /// 0.81–0.84 of it at this threshold): the union bound, 2.5× higher,
    /// fails the second check.
    #[test]
    fn the_bound_holds_and_is_tight_for_the_coarse_filter() {
        use crate::ranging::coarse::Coarse;
        use crate::ranging::config::DetectorChoice;
        use crate::waveform::{Envelope, Waveform};
        let fs = 40e3;
        for env in [Envelope::Resonator { q: 8.0 }, Envelope::Rectangular] {
            let wf = Waveform::tone(10e3, 2e-3).with_envelope(env);
            let coarse = Coarse::new(&wf, fs, DetectorChoice::Auto);
            let step = coarse.step();
            let (cells, scans) = (20usize, 60_000usize);
            let outputs = cells * scans;
            let raw_len = (outputs - 1) * step + coarse.span();
            let mut rng = Rng::new(11);
            let mut sum = vec![0f64; outputs];
            let mut out = vec![0f32; outputs];
            let mut sre = vec![0f32; coarse.scratch_len(outputs)];
            let mut sim = vec![0f32; coarse.scratch_len(outputs)];
            for _ in 0..3 {
                let raw: Vec<f32> = (0..raw_len).map(|_| rng.gaussian() as f32).collect();
                coarse.compute(&raw, &mut out, &mut sre, &mut sim);
                let mean = out.iter().map(|&p| p as f64).sum::<f64>() / outputs as f64;
                for (s, &p) in sum.iter_mut().zip(&out) {
                    *s += p as f64 / mean;
                }
            }
            let t = 10.0;
            let hits = sum
                .chunks(cells)
                .filter(|c| c.iter().any(|&x| x > t))
                .count();
            let measured = hits as f64 / scans as f64;
            let tail = ScanTail::new(coarse.adjacent_lag_correlation());
            let bound = tail.scan_tail(3, cells as f64, t);
            let se = (bound / scans as f64).sqrt();
            assert!(
                measured < bound + 4.0 * se,
                "{env:?}: {measured} vs bound {bound}"
            );
            assert!(
                measured > 0.7 * bound,
                "{env:?}: {measured} vs bound {bound}"
            );
        }
    }
}
