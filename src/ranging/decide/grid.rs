//! The joint integer grid of the two-path hypothesis: every pair of
//! integer direct start and echo delay, one small solve per pair.

use super::rules::{min_echo_delay_samples, GRID_TIE};
use super::Decider;
use crate::ranging::fit::{
    lag_products, start_sums, trend, GridNuisance, TREND_TERMS, TWO_PATH_BASIS,
};

/// Sums per integer path start of the two-path grid: `Σu²`, `Σuv`, `Σv²`,
/// `Σuy`, `Σvy`, then `Σu·T_k`, `Σv·T_k` of the nuisance terms.
pub(super) const GRID_SUMS: usize = 5 + 2 * TREND_TERMS;

/// Direct starts whose least residual the grid's first pass keeps on the
/// stack (a larger grid runs its second pass over every start: the same
/// result, slower). A capacity, not a threshold: it only decides which
/// starts' pairs are recomputed, never which pair is chosen.
const ROW_MINIMA: usize = 128;

/// Pairs within the tie of the least residual so far that the grid's one
/// pass keeps (on the stack); more tied pairs than this run the second
/// pass instead. A capacity, not a threshold: it never changes the pair
/// chosen.
const TIED_PAIRS: usize = 128;

/// Echo delays whose cross sums over a whole template the grid tabulates
/// on the stack (a longer two-path model sums per pair: the same sums).
const LAG_SUMS: usize = 256;

impl Decider {
    /// The least-squares two-path fit of the loaded sub-region `[a, b)` at
    /// every pair of integer starts: the direct path at `r1 ∈ [lo1, hi1]`,
    /// the echo at `r1 + d`, `d ∈ [min_echo_delay_samples, max_delta]`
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
        let dmin = min_echo_delay_samples(self.pulse.model.fs) as i64;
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
        if len < TWO_PATH_BASIS + 1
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
        let unit_weights = w.iter().all(|&x| x == 1.0);
        // The sums over the region that do not depend on the paths, factored
        // once per grid; with every weight 1 and the table in use, the block
        // and its factor are the scratch's shared ones for this length
        // (`fit::UnitGram`: the same sums, so the same bits).
        let unit = (!tab.is_empty()).then_some(&self.s.unit_gram);
        let (nuisance, wsum) = GridNuisance::of_samples(y, w, &trend_at, unit);
        if wsum < (TWO_PATH_BASIS + 1) as f64 {
            return FAIL;
        }
        let Some(mut nuisance) = nuisance else {
            return FAIL;
        };
        self.s.grid_sums.clear();
        for r in lo1..=hi_r {
            let mut p = start_sums(
                &self.pulse.hu,
                &self.pulse.hv,
                ds,
                y,
                w,
                &trend_at,
                r as usize,
            );
            nuisance.project(&mut p);
            self.s.grid_sums.push(p);
        }
        // The cross sums of a pair over its overlap, `Σ w·u1·u2`, … with
        // the direct path's template index `i ∈ [d, end)` and the echo's
        // `i − d`. Where every weight of the region is 1 and the overlap
        // runs to the template's end (`end = ds`), they depend on the delay
        // `d` alone: tabulated once per grid (`1·u1 = u1` exactly, and the
        // same products are added in the same order, so the same bits).
        let (hu, hv) = (&self.pulse.hu[..], &self.pulse.hv[..]);
        let full_end = ds.min(hu.len()).min(hv.len());
        let delays = (self.pulse.max_delta - dmin + 1).max(0) as usize;
        let mut lag_tab = [[0.0f64; 4]; LAG_SUMS];
        let tabulated_lags = delays <= LAG_SUMS && unit_weights;
        if tabulated_lags {
            for (k, c) in lag_tab[..delays].iter_mut().enumerate() {
                let du = (dmin as usize) + k;
                if du < full_end {
                    *c = lag_products(
                        None,
                        &hu[du..full_end],
                        &hv[du..full_end],
                        &hu[..full_end - du],
                        &hv[..full_end - du],
                    );
                }
            }
        }
        let cross = |r1u: usize, du: usize| -> [f64; 4] {
            let end = ds.min(len - r1u).min(hu.len()).min(hv.len());
            if tabulated_lags && end == full_end {
                lag_tab[du - dmin as usize]
            } else if du < end {
                lag_products(
                    Some(&w[r1u + du..r1u + end]),
                    &hu[du..end],
                    &hv[du..end],
                    &hu[..end - du],
                    &hv[..end - du],
                )
            } else {
                [0.0; 4]
            }
        };
        // The least residual, then, among the pairs tied with it (within
        // `GRID_TIE` σ²), the one with the strongest direct path. A weak
        // "direct path" ahead of the pulse whose first samples sit on
        // carrier zero crossings costs almost nothing in the residual; when
        // the model does not fit the samples exactly (a pulse a sample
        // longer than the template) such a pair can win by noise and put
        // the start samples early.
        //
        // One pass: every pair within `GRID_TIE` σ² of the least residual
        // SO FAR is kept (in order, up to `TIED_PAIRS`). The least residual
        // only falls, so each pair within the tie of the final one was
        // within the tie when it was computed and is kept; a kept pair
        // beyond the current tie can never qualify and is dropped when the
        // list is full. Choosing among the kept pairs in grid order with the
        // same tests gives the choice a second pass over every pair gives.
        // Only when more than `TIED_PAIRS` pairs are tied does the second
        // pass run: it keeps each direct start's least residual (up to
        // `ROW_MINIMA` starts) and skips the starts none of whose pairs can
        // be within the tie, the same pairs being recomputed to the same
        // bits otherwise.
        let mut best = FAIL;
        let mut tied = [(0.0f64, 0.0f64, 0i64, 0i64); TIED_PAIRS];
        let (mut n_tied, mut overflow) = (0usize, false);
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
                if !overflow {
                    for &(rss, power, r1, r2) in &tied[..n_tied] {
                        if rss <= tie && power > strongest {
                            strongest = power;
                            chosen = (r1, r2, rss);
                        }
                    }
                    break;
                }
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
                    let Some((rss, power)) =
                        nuisance.pair_in_row(&row_part, &p1, &p2, cross(r1 as usize, d as usize))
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
                        if overflow {
                            continue;
                        }
                        let now = best.2 + GRID_TIE * sigma2;
                        if rss <= now {
                            if n_tied == TIED_PAIRS {
                                let mut kept = 0;
                                for i in 0..n_tied {
                                    if tied[i].0 <= now {
                                        tied[kept] = tied[i];
                                        kept += 1;
                                    }
                                }
                                n_tied = kept;
                            }
                            if n_tied < TIED_PAIRS {
                                tied[n_tied] = (rss, power, r1, r2);
                                n_tied += 1;
                            } else {
                                overflow = true;
                            }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ranging::coarse::Coarse;
    use crate::ranging::config::{DetectorChoice, RangingConfig};
    use crate::rng::Rng;
    use crate::waveform::{Envelope, Waveform};

    /// The grid as it was before its one-pass tie and tabulated cross
    /// sums: every pair's cross sums summed with its weights, and a second
    /// pass over every pair for the tie.
    fn reference(
        dec: &mut Decider,
        a: usize,
        b: usize,
        lo1: i64,
        hi1: i64,
        sigma2: f64,
    ) -> (i64, i64, f64) {
        const FAIL: (i64, i64, f64) = (0, 0, f64::INFINITY);
        let len = b.saturating_sub(a);
        let ds = dec.pulse.ds as usize;
        let dmin = min_echo_delay_samples(dec.pulse.model.fs) as i64;
        let lo1 = lo1.max(0);
        let hi_r = hi1 + dec.pulse.max_delta;
        // `Spans::fits` proves the starts fit the sums' capacity (a debug
        // build fails here instead of giving up on the grid).
        debug_assert!(
            hi1 < lo1 || (hi_r - lo1 + 1) as usize <= dec.s.grid_sums.capacity(),
            "grid of {} starts, capacity {}",
            hi_r - lo1 + 1,
            dec.s.grid_sums.capacity()
        );
        if len < TWO_PATH_BASIS + 1
            || hi1 < lo1
            || (hi_r - lo1 + 1) as usize > dec.s.grid_sums.capacity()
        {
            return FAIL;
        }
        // The nuisance basis `trend(m, len)`, tabulated once per grid (the
        // scratch's table: the same values) instead of once per start and
        // sample; computed on the fly for a region beyond its capacity.
        let tabulated = len <= dec.s.trend_tab.capacity();
        if tabulated {
            dec.s.prepare_trend(len);
        }
        let tab: &[[f64; TREND_TERMS]] = if tabulated && dec.s.trend_len == len {
            &dec.s.trend_tab[..len]
        } else {
            &[]
        };
        let trend_at = |m: usize| match tab.get(m) {
            Some(t) => *t,
            None => trend(m, len),
        };
        let (y, w) = (&dec.s.y[a..b], &dec.s.w[a..b]);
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
        if wsum < (TWO_PATH_BASIS + 1) as f64 {
            return FAIL;
        }
        let Some(mut nuisance) = GridNuisance::new(&tt, &ty, yy) else {
            return FAIL;
        };
        dec.s.grid_sums.clear();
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
                let (u, v) = (dec.pulse.hu[i], dec.pulse.hv[i]);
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
            dec.s.grid_sums.push(p);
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
                let p1 = dec.s.grid_sums[row];
                // Every pair of a start whose own block fails fails.
                let Some(row_part) = nuisance.row(&p1) else {
                    continue;
                };
                for d in dmin..=dec.pulse.max_delta {
                    let r2 = r1 + d;
                    if r2 as usize >= len {
                        break;
                    }
                    let p2 = dec.s.grid_sums[(r2 - lo1) as usize];
                    // Cross sums over the overlap: direct index i, echo i − d.
                    // (The overlap ends at the template's or the region's
                    // end, `r1 + i < len`: sliced once, so the loop runs
                    // without index checks, in the same order.)
                    let (mut cuu, mut cuv, mut cvu, mut cvv) = (0.0, 0.0, 0.0, 0.0);
                    let (hu, hv) = (&dec.pulse.hu[..], &dec.pulse.hv[..]);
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

    #[test]
    fn one_pass_grid_is_the_two_pass_grid_bit_for_bit() {
        let fs = 40_000.0;
        let mut rng = Rng::new(29);
        for wf in [
            Waveform::default().with_ramps(1e-4),
            Waveform::default().with_envelope(Envelope::Resonator { q: 4.0 }),
            Waveform::default(),
        ] {
            let config = RangingConfig {
                waveform: wf,
                ..RangingConfig::default()
            };
            let coarse = Coarse::new(&wf, fs, DetectorChoice::Auto);
            let mut d = Decider::new(&config, &coarse);
            for trial in 0..24 {
                let (tau1, gap) = (60.0 + 0.37 * trial as f64, 2.5 + 1.3 * trial as f64);
                let (g, phi) = (-0.95 + 0.08 * (trial % 5) as f64, 0.7 * trial as f64);
                let noise = [1e-4, 1e-2, 0.05][trial % 3];
                let y: Vec<f64> = (0..260)
                    .map(|n| {
                        let x = |tau: f64| (n as f64 - tau) / fs;
                        0.14 * (wf.value_at(x(tau1), phi) + g * wf.value_at(x(tau1 + gap), phi))
                            + noise * rng.gaussian()
                    })
                    .collect();
                d.s.y.clear();
                d.s.w.clear();
                d.s.y.extend_from_slice(&y);
                d.s.w.extend(y.iter().map(|_| 1.0));
                // Masked samples: the cross sums are summed per pair.
                if trial % 4 == 1 {
                    d.s.w[70 + trial] = 0.0;
                    d.s.w[90] = 0.0;
                }
                let r0 = tau1.round() as i64 - 20;
                let (lo1, hi1) = (r0 - d.pulse.lead_len, r0 + d.pulse.lead_len);
                // σ² from tight (few pairs tied) to huge (every pair tied:
                // the second pass runs).
                for sigma2 in [noise * noise, 1e-6, 1e3, f64::NAN] {
                    let (a, b) = (20 + trial % 3, 250);
                    let fast = d.joint_grid(a, b, lo1, hi1, sigma2);
                    let slow = reference(&mut d, a, b, lo1, hi1, sigma2);
                    assert_eq!(
                        (fast.0, fast.1, fast.2.to_bits()),
                        (slow.0, slow.1, slow.2.to_bits()),
                        "{wf:?} trial {trial} σ² {sigma2}"
                    );
                }
            }
        }
    }
}
