//! The shape check of a fit: the rules of `rules.rs` applied to its
//! residual, guards, quarters and energy spread; the evidence a fit must
//! carry; the outlier mask of a refit.

use super::rules::*;
use super::{Accepted, Decider, Mode};
use crate::ranging::fit::LsFit;

/// What a fit is checked as, beyond its paths.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct CheckAs {
    /// Its region holds clipped samples: the mismatch allowance grows.
    pub clipped: bool,
    /// A weak pair (`weak_pair_min_snr_db`): its energy must not sit in two
    /// click-length stretches either (`edges_spread_like_a_pulse`).
    pub weak_pair: bool,
}

impl Decider {
    /// The shape check of a fit over the sub-region `[a, b)` with paths at
    /// `taus` (relative to `a`):
    /// * the whole residual within noise + `tol` × pulse energy;
    /// * the guards before the first path and after the last one silent
    ///   (residual energy within noise), which rejects bursts longer than
    ///   the model;
    /// * for one path, a constant complex amplitude over the four quarters
    ///   of the pulse (the drop in residual a per-quarter amplitude would
    ///   give is within noise), which rejects shorter bursts, other
    ///   carriers and transients;
    /// * the explained energy spread like a pulse's, not a click's; for a
    ///   weak pair (`how.weak_pair`), not two clicks' either.
    ///
    /// Returns the first rule the fit fails. With clipped samples the waveform is distorted by construction: the
    /// mismatch allowance grows (the arrival is flagged `Clipped`).
    pub(super) fn check(
        &self,
        a: usize,
        b: usize,
        taus: &[f64],
        f: &LsFit,
        sigma2: f64,
        how: CheckAs,
    ) -> Result<(), Rule> {
        let clipped = how.clipped;
        if !f.rss.is_finite() {
            return Err(Rule::NotFinite);
        }
        let tol = if clipped {
            self.pulse.tol.max(CLIPPED_SHAPE_TOLERANCE)
        } else {
            self.pulse.tol
        };
        if !residual_within_noise(f.rss, f.dof, sigma2, tol * f.path_energy) {
            return Err(Rule::Residual);
        }

        let first = taus.iter().copied().fold(f64::INFINITY, f64::min);
        let last =
            taus.iter().copied().fold(f64::NEG_INFINITY, f64::max) + self.pulse.model.len_samples;
        let (mut lead_e, mut lead_n, mut trail_e, mut trail_n) = (0.0, 0.0, 0.0, 0.0);
        // Per-quarter normal equations of the residual on the path basis.
        let mut q = [[0.0f64; 5]; QUARTERS];
        // Energy the paths explain, in total and over the last
        // `burst_len` samples (a ring of per-sample contributions).
        let mut ring = [0.0f64; BURST_RING];
        let (mut explained, mut in_ring, mut densest) = (0.0, 0.0, f64::NEG_INFINITY);
        // For a weak pair: the ring's sum at each of the last `burst_len`
        // samples, and the largest sum of a stretch ending `burst_len` or
        // more samples ago; the two densest disjoint stretches hold at most
        // `two_densest`.
        let mut sums = [0.0f64; BURST_RING];
        let (mut earlier, mut two_densest) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
        let mut two_stretches = |slot: usize, m: usize, in_ring: f64| {
            if how.weak_pair {
                if m >= self.p.burst_len {
                    earlier = earlier.max(sums[slot]);
                }
                sums[slot] = in_ring;
                two_densest = two_densest.max(in_ring + earlier);
            }
        };
        for m in 0..b - a {
            let slot = m % self.p.burst_len;
            in_ring -= ring[slot];
            ring[slot] = 0.0;
            let w = self.s.w[a + m];
            if w == 0.0 {
                two_stretches(slot, m, in_ring);
                continue;
            }
            let n = m as f64;
            let mut paths = 0.0;
            let mut k = 0;
            let (mut u0, mut v0) = (0.0, 0.0);
            for &t in taus {
                let (u, v) = self.basis_at(a + m, n - t);
                if k == 0 {
                    u0 = u;
                    v0 = v;
                }
                paths += f.coef[k] * u + f.coef[k + 1] * v;
                k += 2;
            }
            let detrended = self.s.y[a + m] - self.s.dot_trend(&f.coef[k..], m, b - a);
            let r = detrended - paths;
            // (y − trend)² − r²: what the paths take out of this sample.
            let c = w * paths * (2.0 * detrended - paths);
            ring[slot] = c;
            in_ring += c;
            explained += c;
            densest = f64::max(densest, in_ring);
            two_stretches(slot, m, in_ring);
            if n < first.floor() {
                lead_e += w * r * r;
                lead_n += w;
            } else if n >= last.ceil() {
                trail_e += w * r * r;
                trail_n += w;
            } else if taus.len() == 1 {
                let x = n - taus[0];
                let j = ((x / self.pulse.model.len_samples * QUARTERS as f64).floor() as i64)
                    .clamp(0, QUARTERS as i64 - 1) as usize;
                q[j][0] += w * u0 * u0;
                q[j][1] += w * u0 * v0;
                q[j][2] += w * v0 * v0;
                q[j][3] += w * u0 * r;
                q[j][4] += w * v0 * r;
            }
        }
        let guard_allowance =
            GUARD_SHARE_OF_TOLERANCE * tol / self.pulse.tol.max(TOL_FLOOR) * f.path_energy;
        if !guard_quiet(lead_e, lead_n, sigma2, guard_allowance)
            || !guard_quiet(trail_e, trail_n, sigma2, guard_allowance)
        {
            return Err(Rule::Guards);
        }
        if !energy_spread_like_a_pulse(explained, densest) {
            return Err(Rule::ClickLike);
        }
        if how.weak_pair && !edges_spread_like_a_pulse(explained, two_densest) {
            return Err(Rule::ClickPair);
        }
        if taus.len() != 1
            || amplitude_constant_over_quarters(
                &q,
                sigma2,
                QUARTER_SHARE_OF_TOLERANCE * tol * f.path_energy,
            )
        {
            Ok(())
        } else {
            Err(Rule::Quarters)
        }
    }

    /// Path basis `(u, v)` at region index `m`, `x` samples after the path start.
    #[inline]
    pub(super) fn basis_at(&self, m: usize, x: f64) -> (f64, f64) {
        if self.pulse.model.tone {
            let e = self.pulse.model.env(x);
            (e * self.s.sn[m], e * self.s.cn[m])
        } else {
            self.pulse.model.uv(x)
        }
    }

    /// The single-pulse amplitude with the fitted paths' energy: two paths
    /// that cancel each other have little, whatever their amplitudes.
    pub(super) fn effective_amp(&self, f: &LsFit) -> f64 {
        let unit = 0.5 * self.pulse.model.len_samples * self.pulse.model.wf.energy_fraction();
        (f.path_energy / unit.max(DENOM_FLOOR)).sqrt()
    }

    /// Strong enough to be a detection on its own?
    ///
    /// A candidate found on its own must explain half the detection
    /// threshold; one confirmed inside a band the whole confirm threshold
    /// (the band's other lags are noise it competed with).
    pub(super) fn strong_enough(&self, amp: f64, sigma2: f64, mode: Mode) -> bool {
        let share = match mode {
            Mode::Search => SEARCH_EVIDENCE_SHARE,
            Mode::Confirm | Mode::Gate { .. } => 1.0,
        };
        explains_threshold(
            amp,
            sigma2,
            self.pulse.model.len_samples,
            share,
            self.ratio(mode),
        )
    }

    /// Whether an accepted single path left more than noise (its residual
    /// above the 1e-4 χ² quantile, which a true lone pulse reaches once in
    /// 10 000 fits): the cue to try the two-path model against it. Not for
    /// clipped fits, whose mismatch is the saturation.
    pub(super) fn overlap_suspected(&self, acc: &Accepted, sigma2: f64) -> bool {
        self.p.two_path && !acc.clipped && acc.fit.rss > sigma2 * chi2_upper(acc.fit.dof)
    }

    /// Masks samples of `[a, b)` inside the fitted paths whose residual
    /// exceeds k·σ + A (`outlier_sigmas` noise deviations beyond the
    /// largest misfit a path of amplitude A can leave: the whole path),
    /// unless more than `MAX_OUTLIERS` are. (A further limit of a quarter
    /// of the region's samples, not derived, was removed in session 9: it
    /// was to keep the pulse's own misfit from being masked, which the
    /// per-sample limit already does, a misfit beyond the whole path
    /// being none the path can leave; the refit still passes every rule
    /// and is `Marginal`. Both sweeps were unchanged without it,
    /// `docs/ranging.md`.)
    pub(super) fn mask_outliers(
        &mut self,
        a: usize,
        b: usize,
        taus: &[f64],
        fit: &LsFit,
        sigma2: f64,
    ) -> usize {
        let limit = self.p.outlier_k * sigma2.sqrt() + fit.amp[0];
        let mut idx = [0usize; MAX_OUTLIERS];
        let mut count = 0;
        let reg = self.s.sub_region(a, b);

        for m in 0..b - a {
            let n = m as f64;
            // Only inside the pulse: the guards must stay silent.
            let inside = taus.iter().any(|&t| {
                let x = n - (t - a as f64);
                x >= 0.0 && x < self.pulse.model.len_samples
            });
            if reg.w[m] == 0.0 || !inside {
                continue;
            }
            let mut model = 0.0;
            let mut k = 0;
            for &t in taus {
                let x = n - (t - a as f64);
                let (u, vv) = if self.pulse.model.tone {
                    let e = self.pulse.model.env(x);
                    (e * reg.sn[m], e * reg.cn[m])
                } else {
                    self.pulse.model.uv(x)
                };
                model += fit.coef[k] * u + fit.coef[k + 1] * vv;
                k += 2;
            }
            model += self.s.dot_trend(&fit.coef[k..], m, b - a);
            if (reg.y[m] - model).abs() > limit {
                if count < idx.len() {
                    idx[count] = a + m;
                }
                count += 1;
            }
        }
        if count == 0 || count > idx.len() {
            return 0;
        }
        for &m in &idx[..count] {
            self.s.w[m] = 0.0;
        }
        count
    }
}
