//! Scores over the loaded region: the integer matched-filter peak and the
//! leading-edge (onset) score the two-path grid is centred on.

use super::rules::{chi2_upper, SINGULAR_REL};
use super::Decider;

/// Energy of the projection of a signal `y` on the plane of two basis
/// vectors, from the Gram entries `[uu, uv, vv]` and `[uy, vy]` (one vector
/// if the plane is degenerate; 0 without any).
pub(super) fn projection(uu: f64, uv: f64, vv: f64, uy: f64, vy: f64) -> f64 {
    let det = uu * vv - uv * uv;
    if det > SINGULAR_REL * (uu + vv) * (uu + vv) && det > 0.0 {
        (vv * uy * uy - 2.0 * uv * uy * vy + uu * vy * vy) / det
    } else if uu + vv > 0.0 {
        (uy + vy).powi(2) / (uu + vv)
    } else {
        0.0
    }
}

impl Decider {
    /// Integer lag in `[lo, hi]` maximising the exact full-rate matched
    /// filter over the loaded region (which starts at absolute `base`).
    ///
    /// Lags whose template lies inside the region are taken `LAG_LANES` at
    /// a time, their sums interleaved (each lag's terms still added in
    /// template order, so the same sums; the lags' chains of additions
    /// overlap instead of running one after another).
    pub(super) fn best_integer_lag(&self, base: i64, lo: i64, hi: i64) -> i64 {
        const LAG_LANES: usize = 4;
        let (y, w) = (&self.s.y[..], &self.s.w[..]);
        let ds = self.pulse.ds as usize;
        let (hu, hv) = (&self.pulse.hu[..], &self.pulse.hv[..]);
        // One lag's power, the template cut at the region's end.
        let power = |t: i64| {
            let off = (t - base) as usize;
            let (mut a, mut b) = (0.0, 0.0);
            for i in 0..ds {
                let m = off + i;
                if m >= y.len() {
                    break;
                }
                let yw = y[m] * w[m];
                a += yw * hu[i];
                b += yw * hv[i];
            }
            a * a + b * b
        };
        let mut best = (lo, f64::NEG_INFINITY);
        let mut keep = |t: i64, p: f64| {
            if p > best.1 {
                best = (t, p);
            }
        };
        let inside = ds <= hu.len().min(hv.len());
        let mut t = lo;
        while t + LAG_LANES as i64 - 1 <= hi {
            let off = t - base;
            if inside && off >= 0 && off as usize + LAG_LANES - 1 + ds <= y.len() {
                let off = off as usize;
                let (mut a, mut b) = ([0.0f64; LAG_LANES], [0.0f64; LAG_LANES]);
                for i in 0..ds {
                    let (u, v) = (hu[i], hv[i]);
                    for k in 0..LAG_LANES {
                        let m = off + k + i;
                        let yw = y[m] * w[m];
                        a[k] += yw * u;
                        b[k] += yw * v;
                    }
                }
                for k in 0..LAG_LANES {
                    keep(t + k as i64, a[k] * a[k] + b[k] * b[k]);
                }
            } else {
                for k in 0..LAG_LANES as i64 {
                    keep(t + k, power(t + k));
                }
            }
            t += LAG_LANES as i64;
        }
        while t <= hi {
            keep(t, power(t));
            t += 1;
        }
        best.0
    }

    /// The leading-edge score of a direct path starting at integer lag `t`
    /// of the loaded region (which starts at absolute `base`): the carrier
    /// energy the pulse's first `lead_len` samples explain (a complex
    /// amplitude fitted to them) minus the carrier energy in the `lead_g`
    /// guard before it. Both are taken with the segment's mean removed and
    /// count only the carrier: ship noise (20 dB above the white floor below
    /// 800 Hz in harbour) is near-constant over these 0.2 ms and carries no
    /// 10 kHz carrier, and neither does a click's broadband energy beyond
    /// its share of the band; the surviving edges of a tone its echo
    /// cancels do. (Counting the guard's raw energy, ship noise moved the
    /// maximum tens of samples off the pulse: sweep seed 2026 index 233.)
    /// In white noise each part is σ²·χ²(2), the score's mean is 0.
    pub(super) fn onset_score(&self, base: i64, t: i64) -> f64 {
        let off = t - base;
        // Weighted sums of the pulse's basis over its first samples.
        let (mut n, mut su, mut sv, mut sy) = (0.0, 0.0, 0.0, 0.0);
        let (mut suu, mut suv, mut svv, mut suy, mut svy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..self.pulse.lead_len {
            let m = off + i;
            if m < 0 || m as usize >= self.s.y.len() {
                break;
            }
            let m = m as usize;
            let (u, vv) = (self.pulse.hu[i as usize], self.pulse.hv[i as usize]);
            let (yw, wt) = (self.s.y[m], self.s.w[m]);
            n += wt;
            su += wt * u;
            sv += wt * vv;
            sy += wt * yw;
            suu += wt * u * u;
            suv += wt * u * vv;
            svv += wt * vv * vv;
            suy += wt * u * yw;
            svy += wt * vv * yw;
        }
        let lead = if n > 0.0 {
            projection(
                suu - su * su / n,
                suv - su * sv / n,
                svv - sv * sv / n,
                suy - su * sy / n,
                svy - sv * sy / n,
            )
        } else {
            0.0
        };
        // The guard's carrier energy: its samples projected on the
        // carrier's cos/sin (the region's tables), mean removed.
        let (mut n, mut sc, mut ss, mut sy) = (0.0, 0.0, 0.0, 0.0);
        let (mut scc, mut scs, mut sss, mut scy, mut ssy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 1..=self.p.lead_g {
            let m = off - i;
            if m < 0 || m as usize >= self.s.y.len() || m as usize >= self.s.cn.len() {
                continue;
            }
            let m = m as usize;
            let (c, s, yw, wt) = (self.s.cn[m], self.s.sn[m], self.s.y[m], self.s.w[m]);
            n += wt;
            sc += wt * c;
            ss += wt * s;
            sy += wt * yw;
            scc += wt * c * c;
            scs += wt * c * s;
            sss += wt * s * s;
            scy += wt * c * yw;
            ssy += wt * s * yw;
        }
        let guard = if n > 0.0 {
            projection(
                scc - sc * sc / n,
                scs - sc * ss / n,
                sss - ss * ss / n,
                scy - sc * sy / n,
                ssy - ss * sy / n,
            )
        } else {
            0.0
        };
        lead - guard
    }

    /// The leading-edge onset: integer lag in `[lo, hi]` maximising
    /// [`Decider::onset_score`].
    pub(super) fn onset_lag(&self, base: i64, lo: i64, hi: i64) -> i64 {
        let mut best = (lo, f64::NEG_INFINITY);
        for t in lo..=hi {
            let j = self.onset_score(base, t);
            if j > best.1 {
                best = (t, j);
            }
        }
        best.0
    }

    /// The FIRST lag in `[lo, hi]` whose leading-edge score is significant:
    /// above the noise's χ²(2) `SHAPE_Z` quantile plus the guard's expected
    /// carrier noise energy (2σ², [`Decider::onset_score`]). An echo that cancels the direct path's
    /// middle and re-emerges after it leaves a second leading edge as
    /// strong as the direct one, where [`Decider::onset_lag`]'s maximum can
    /// sit; the first significant lag is at most `lead_len − 1` samples
    /// before the true start (its window then holds one pulse sample), so a
    /// grid over ±`lead_len` around it holds the start.
    pub(super) fn first_onset_lag(&self, base: i64, lo: i64, hi: i64, sigma2: f64) -> Option<i64> {
        let thr = sigma2 * (chi2_upper(2.0) + 2.0);
        (lo..=hi).find(|&t| self.onset_score(base, t) > thr)
    }
}
