//! The joint integer grid of the two-path hypothesis: every pair of
//! integer direct start and echo delay, one small solve per pair.

use super::rules::{GRID_TIE, MIN_ECHO_DELAY_SAMPLES_EMPIRICAL};
use super::Decider;
use crate::ranging::fit::{trend, GridNuisance, MAX_BASIS, TREND_TERMS};

/// Sums per integer path start of the two-path grid: `Σu²`, `Σuv`, `Σv²`,
/// `Σuy`, `Σvy`, then `Σu·T_k`, `Σv·T_k` of the nuisance terms.
pub(super) const GRID_SUMS: usize = 5 + 2 * TREND_TERMS;

/// Direct starts whose least residual the grid's first pass keeps on the
/// stack (a larger grid runs its second pass over every start: the same
/// result, slower). A capacity, not a threshold: it only decides which
/// starts' pairs are recomputed, never which pair is chosen.
const ROW_MINIMA: usize = 128;

impl Decider {
    /// The least-squares two-path fit of the loaded sub-region `[a, b)` at
    /// every pair of integer starts: the direct path at `r1 ∈ [lo1, hi1]`,
    /// the echo at `r1 + d`, `d ∈ [MIN_ECHO_DELAY_SAMPLES_EMPIRICAL, max_delta]`
    /// (region-relative samples). Returns the best `(r1, r2, rss)`
    /// (`rss = ∞` if none solves).
    ///
    /// Each pair costs one 4 × 4 solve on the Schur complement of the
    /// nuisance block (`fit::GridNuisance`, factored once per grid): the
    /// sums each path has with itself, the samples and the nuisance are
    /// tabulated (and projected) once per start, only the
    /// cross-path sums (over the overlap) are accumulated per pair. The
    /// basis `value_at(m − r, 0)`, `value_at(m − r, π/2)` spans the same plane
    /// as `fit::lsq`'s, so the residual is the same.
    pub(super) fn joint_grid(
        &mut self,
        a: usize,
        b: usize,
        lo1: i64,
        hi1: i64,
        sigma2: f64,
    ) -> (i64, i64, f64) {
        const FAIL: (i64, i64, f64) = (0, 0, f64::INFINITY);
        let len = b.saturating_sub(a);
        let ds = self.pulse.ds as usize;
        let dmin = MIN_ECHO_DELAY_SAMPLES_EMPIRICAL as i64;
        let lo1 = lo1.max(0);
        let hi_r = hi1 + self.pulse.max_delta;
        // `Spans::fits` proves the starts fit the sums' capacity (a debug
        // build fails here instead of giving up on the grid).
        debug_assert!(
            hi1 < lo1 || (hi_r - lo1 + 1) as usize <= self.s.grid_sums.capacity(),
            "grid of {} starts, capacity {}",
            hi_r - lo1 + 1,
            self.s.grid_sums.capacity()
        );
        if len < MAX_BASIS + 1
            || hi1 < lo1
            || (hi_r - lo1 + 1) as usize > self.s.grid_sums.capacity()
        {
            return FAIL;
        }
        // The nuisance basis `trend(m, len)`, tabulated once per grid (the
        // scratch's table: the same values) instead of once per start and
        // sample; computed on the fly for a region beyond its capacity.
        let tabulated = len <= self.s.trend_tab.capacity();
        if tabulated {
            self.s.prepare_trend(len);
        }
        let tab: &[[f64; TREND_TERMS]] = if tabulated && self.s.trend_len == len {
            &self.s.trend_tab[..len]
        } else {
            &[]
        };
        let trend_at = |m: usize| match tab.get(m) {
            Some(t) => *t,
            None => trend(m, len),
        };
        let (y, w) = (&self.s.y[a..b], &self.s.w[a..b]);
        // Sums over the region that do not depend on the paths.
        let (mut yy, mut wsum) = (0.0, 0.0);
        let mut tt = [[0.0f64; TREND_TERMS]; TREND_TERMS];
        let mut ty = [0.0f64; TREND_TERMS];
        for m in 0..len {
            if w[m] == 0.0 {
                continue;
            }
            let t = trend_at(m);
            yy += w[m] * y[m] * y[m];
            wsum += w[m];
            for i in 0..TREND_TERMS {
                ty[i] += w[m] * t[i] * y[m];
                for j in 0..=i {
                    tt[i][j] += w[m] * t[i] * t[j];
                }
            }
        }
        if wsum < (MAX_BASIS + 1) as f64 {
            return FAIL;
        }
        let Some(mut nuisance) = GridNuisance::new(&tt, &ty, yy) else {
            return FAIL;
        };
        self.s.grid_sums.clear();
        for r in lo1..=hi_r {
            let mut p = [0.0f64; GRID_SUMS];
            for i in 0..ds {
                let m = r as usize + i;
                if m >= len {
                    break;
                }
                let wm = w[m];
                if wm == 0.0 {
                    continue;
                }
                let (u, v) = (self.pulse.hu[i], self.pulse.hv[i]);
                p[0] += wm * u * u;
                p[1] += wm * u * v;
                p[2] += wm * v * v;
                p[3] += wm * u * y[m];
                p[4] += wm * v * y[m];
                let t = trend_at(m);
                for k in 0..TREND_TERMS {
                    p[5 + k] += wm * u * t[k];
                    p[5 + TREND_TERMS + k] += wm * v * t[k];
                }
            }
            nuisance.project(&mut p);
            self.s.grid_sums.push(p);
        }
        let mut best = FAIL;
        // Two passes: the least residual, then, among the pairs tied with
        // it (within `GRID_TIE` σ²), the one with the strongest direct
        // path. A weak "direct path" ahead of the pulse whose first
        // samples sit on carrier zero crossings costs almost nothing in the
        // residual; when the model does not fit the samples exactly (a
        // pulse a sample longer than the template) such a pair can win by
        // noise and put the start samples early.
        //
        // The first pass keeps each direct start's least residual (up to
        // `ROW_MINIMA` starts): the second skips the starts none of whose
        // pairs can be within the tie, the same pairs being recomputed to
        // the same bits otherwise.
        let mut tie = f64::INFINITY;
        let (mut strongest, mut chosen) = (f64::NEG_INFINITY, FAIL);
        let mut row_min = [f64::INFINITY; ROW_MINIMA];
        let rows_kept = ((hi1 - lo1 + 1) as usize) <= ROW_MINIMA;
        for pass in 0..2 {
            if pass == 1 {
                if !best.2.is_finite() {
                    break;
                }
                tie = best.2 + GRID_TIE * sigma2;
            }
            for r1 in lo1..=hi1 {
                let row = (r1 - lo1) as usize;
                // (`row_min` is never NaN: a start whose pairs all failed
                // or gave NaN keeps ∞ and is skipped, its pairs failing the
                // tie test too; a NaN tie skips nothing.)
                if pass == 1 && rows_kept && row_min[row] > tie {
                    continue;
                }
                let p1 = self.s.grid_sums[row];
                // Every pair of a start whose own block fails fails.
                let Some(row_part) = nuisance.row(&p1) else {
                    continue;
                };
                for d in dmin..=self.pulse.max_delta {
                    let r2 = r1 + d;
                    if r2 as usize >= len {
                        break;
                    }
                    let p2 = self.s.grid_sums[(r2 - lo1) as usize];
                    // Cross sums over the overlap: direct index i, echo i − d.
                    // (The overlap ends at the template's or the region's
                    // end, `r1 + i < len`: sliced once, so the loop runs
                    // without index checks, in the same order.)
                    let (mut cuu, mut cuv, mut cvu, mut cvv) = (0.0, 0.0, 0.0, 0.0);
                    let (hu, hv) = (&self.pulse.hu[..], &self.pulse.hv[..]);
                    let (r1u, du) = (r1 as usize, d as usize);
                    let end = ds.min(len - r1u).min(hu.len()).min(hv.len());
                    if du < end {
                        let direct = hu[du..end].iter().zip(&hv[du..end]);
                        let echo = hu[..end - du].iter().zip(&hv[..end - du]);
                        for ((&wm, (&u1, &v1)), (&u2, &v2)) in
                            w[r1u + du..r1u + end].iter().zip(direct).zip(echo)
                        {
                            cuu += wm * u1 * u2;
                            cuv += wm * u1 * v2;
                            cvu += wm * v1 * u2;
                            cvv += wm * v1 * v2;
                        }
                    }
                    let Some((rss, power)) =
                        nuisance.pair_in_row(&row_part, &p1, &p2, [cuu, cuv, cvu, cvv])
                    else {
                        continue;
                    };
                    if pass == 0 {
                        if rss < best.2 {
                            best = (r1, r2, rss);
                        }
                        if rows_kept && rss < row_min[row] {
                            row_min[row] = rss;
                        }
                    } else if rss <= tie && power > strongest {
                        strongest = power;
                        chosen = (r1, r2, rss);
                    }
                }
            }
        }
        if chosen.2.is_finite() {
            chosen
        } else {
            best
        }
    }
}
