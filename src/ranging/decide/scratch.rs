//! The decision's scratch: the loaded region (samples and weights), the
//! carrier and nuisance tables and the buffers of the noise estimates and
//! the two-path grid, all sized once in `Decider::new`; what loads a
//! region and masks its impulsive samples.

use super::grid::GRID_SUMS;
use super::rules::Trace;
use super::rules::{IMPULSE_OVER_Q75, PATHS_PEAK_MAX};
use super::View;
use crate::ranging::fit::{trend, Region, UnitGram, TREND_TERMS};

/// The preallocated buffers of the decision (no call allocates: every
/// `push`/`extend` stays within the capacity `Decider::new` gave).
#[derive(Debug)]
pub(crate) struct DecideScratch {
    /// Noise-median subsample of the coarse outputs.
    pub(super) med: Vec<f32>,
    /// Per-segment raw noise variances.
    pub(super) seg: Vec<f64>,
    /// The loaded region's samples ...
    pub(super) y: Vec<f64>,
    /// ... and their weights (0: masked).
    pub(super) w: Vec<f64>,
    /// Carrier tables sin/cos(ω m) over any region, computed once.
    pub(super) sn: Vec<f64>,
    pub(super) cn: Vec<f64>,
    /// |y| over a candidate's core (the impulse mask's percentile).
    pub(super) absy: Vec<f64>,
    /// Orthonormal nuisance basis over one noise segment.
    pub(super) seg_basis: Vec<[f64; TREND_TERMS]>,
    /// `trend(m, trend_len)` for `m < trend_len`: the nuisance basis of the
    /// region size last prepared (`prepare_trend`), shared by its fits.
    pub(super) trend_tab: Vec<[f64; TREND_TERMS]>,
    pub(super) trend_len: usize,
    /// The unit-weight nuisance block of regions of `trend_len` samples.
    pub(super) unit_gram: UnitGram,
    /// Clipped samples in the loaded region.
    pub(super) clipped: usize,
    /// What the current decision did (`Decider::trace`).
    pub(super) trace: Trace,
    /// Per-start sums of the two-path grid (see `Decider::joint_grid`).
    pub(super) grid_sums: Vec<[f64; GRID_SUMS]>,
}

/// Gram–Schmidt of the nuisance basis over `len` samples.
pub(super) fn orthonormal_trend(len: usize) -> Vec<[f64; TREND_TERMS]> {
    let mut q: Vec<[f64; TREND_TERMS]> = (0..len).map(|m| trend(m, len)).collect();
    for j in 0..TREND_TERMS {
        for i in 0..j {
            let d: f64 = q.iter().map(|r| r[i] * r[j]).sum();
            for r in q.iter_mut() {
                r[j] -= d * r[i];
            }
        }
        let n = q.iter().map(|r| r[j] * r[j]).sum::<f64>().sqrt();
        for r in q.iter_mut() {
            r[j] /= n;
        }
    }
    q
}

/// The nuisance part of a fit at region index `m` of `len`.
#[inline]
pub(super) fn dot_trend(coef: &[f64], m: usize, len: usize) -> f64 {
    dot_basis(&trend(m, len), coef)
}

/// `Σ t_k·c_k` over the nuisance basis `t` and the coefficients `c`.
#[inline(always)]
fn dot_basis(t: &[f64; TREND_TERMS], coef: &[f64]) -> f64 {
    t.iter().zip(coef).map(|(t, c)| t * c).sum()
}

impl DecideScratch {
    /// Loads raw samples `[a, b)` into the region scratch.
    ///
    /// The margins (`Spans`) guarantee the region lies inside the view and
    /// fits the scratch: a debug build asserts it (a region that does not
    /// fit fails a test instead of reading 0.0 or being cut); a release
    /// build cuts it to the scratch, never allocating on the hot path.
    pub(super) fn load(&mut self, v: &View, a: i64, b: i64, clip: f32) {
        self.y.clear();
        self.w.clear();
        let cap = self.y.capacity() as i64;
        debug_assert!(b - a <= cap, "region of {} samples, scratch {cap}", b - a);
        debug_assert!(
            a >= v.raw_base && b <= v.raw_base + v.raw.len() as i64,
            "region [{a}, {b}) outside the buffer [{}, {})",
            v.raw_base,
            v.raw_base + v.raw.len() as i64
        );
        let b = b.min(a + cap);
        self.clipped = 0;
        // The samples as one slice when the view holds them all (the
        // margins see to it): the same values, without a test per sample.
        if let Some(x) = v.raw_span(a, (b - a).max(0) as usize) {
            self.clipped = x.iter().map(|x| (x.abs() >= clip) as usize).sum();
            self.y.extend(x.iter().map(|&x| x as f64));
            // Every weight 1, as the loop below explains.
            self.w.resize(x.len(), 1.0);
            return;
        }
        for n in a..b {
            let x = v.raw_at(n);
            let clipped = x.abs() >= clip;
            self.clipped += clipped as usize;
            self.y.push(x as f64);
            // Clipped samples stay in the least-squares fit: a saturated
            // carrier keeps its phase and its edges, and leaving them out
            // can leave too few samples (the shape allowance grows instead,
            // see `check`); leaving them out of a final refit measured
            // 1.5–2× the RMSE at 2 × full scale. The accepted single path's
            // delay is then refined by the censored-data likelihood, where
            // a saturated sample says |s| ≥ clip (`ranging::censored`:
            // 1.30 → 1.03× the censored-data bound on the sweep's clipped
            // class).
            self.w.push(1.0);
        }
    }

    /// Masks samples far above the 75th percentile of |y| over `[a, b)` of
    /// the loaded region (impulsive noise), and above 3 × `pulse_amp` (the
    /// amplitude the detection implies: no sample of one path, or of two
    /// adding, exceeds it), returns how many were masked.
    pub(super) fn mask_impulses(
        &mut self,
        a: usize,
        b: usize,
        sigma: f64,
        pulse_amp: f64,
        outlier_k: f64,
    ) -> usize {
        let b = b.min(self.y.len());
        if a >= b {
            return 0;
        }
        self.absy.clear();
        for m in a..b {
            if self.w[m] > 0.0 {
                self.absy.push(self.y[m].abs());
            }
        }
        // However few the samples (a percentile of three is a pulse peak),
        // the limit below is at least `PATHS_PEAK_MAX × pulse_amp`, above
        // every sample one or two paths of the detection's amplitude reach:
        // no minimum count is needed to keep the pulse unmasked
        // (`few_samples_never_mask_the_pulse`).
        if self.absy.is_empty() {
            return 0;
        }
        // The 75th percentile (`IMPULSE_OVER_Q75`).
        let k = self.absy.len() * 3 / 4;
        let (_, q75, _) = self.absy.select_nth_unstable_by(k, |x, y| x.total_cmp(y));
        // (When an echo cancels most of the pulse the percentile is small:
        // the amplitude floor keeps the uncancelled samples.)
        let limit =
            f64::max(IMPULSE_OVER_Q75 * *q75, PATHS_PEAK_MAX * pulse_amp) + outlier_k * sigma;
        let mut masked = 0;
        for m in 0..self.y.len() {
            if self.w[m] > 0.0 && self.y[m].abs() > limit {
                self.w[m] = 0.0;
                masked += 1;
            }
        }
        masked
    }

    /// Tabulates the nuisance basis for regions of `len` samples (no
    /// allocation: `len` ≤ the region scratch's capacity).
    pub(super) fn prepare_trend(&mut self, len: usize) {
        // `Spans::fits`: no region exceeds the scratch (a debug build
        // fails here instead of fitting without the table).
        debug_assert!(
            len <= self.trend_tab.capacity(),
            "region of {len} samples, nuisance table {}",
            self.trend_tab.capacity()
        );
        if self.trend_len == len || len > self.trend_tab.capacity() {
            return;
        }
        self.trend_tab.clear();
        self.trend_tab.extend((0..len).map(|m| trend(m, len)));
        self.trend_len = len;
        self.unit_gram = UnitGram::new(len);
    }

    /// [`dot_trend`] at region index `m` of `len`, the basis read from the
    /// table when it holds regions of `len` samples (its rows are
    /// `trend(m, len)`: the same values, so the same bits).
    #[inline]
    pub(super) fn dot_trend(&self, coef: &[f64], m: usize, len: usize) -> f64 {
        match self.trend_tab.get(m) {
            Some(t) if self.trend_len == len => dot_basis(t, coef),
            _ => dot_trend(coef, m, len),
        }
    }

    /// The region `[a, b)` of the loaded samples; call `prepare_trend(b − a)`
    /// first for the tabulated nuisance basis.
    pub(super) fn sub_region(&self, a: usize, b: usize) -> Region<'_> {
        let reg = Region::new(
            &self.y[a..b],
            &self.w[a..b],
            a as f64,
            &self.sn[a..b],
            &self.cn[a..b],
        );
        if self.trend_len == b - a {
            reg.with_trend(&self.trend_tab)
                .with_unit_gram(&self.unit_gram)
        } else {
            reg
        }
    }
}
