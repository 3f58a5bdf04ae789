//! The noise hypothesis: the window's coarse noise mean (the candidates'
//! threshold is a multiple of it) and the raw noise variance per sample
//! (the unit of every residual rule).

use super::rules::{NOISE_SEGMENTS, NOISE_SUBSAMPLE, POWER_FLOOR, SEGMENT_LEN};
use super::{Decider, View, Window};
use crate::ranging::fit::TREND_TERMS;
use core::f64::consts::LN_2;

impl Decider {
    /// The window's robust coarse noise mean.
    pub fn coarse_noise(&mut self, v: &View, qa: i64, qb: i64) -> f64 {
        let n = (qb - qa).max(0);
        let stride = (n as usize).div_ceil(NOISE_SUBSAMPLE).max(1) as i64;
        self.s.med.clear();
        let mut q = qa;
        while q < qb {
            if self.s.med.len() < self.s.med.capacity() {
                self.s.med.push(v.coarse_at(q));
            }
            q += stride;
        }
        if self.s.med.is_empty() {
            return f64::INFINITY;
        }
        let mid = self.s.med.len() / 2;
        let (_, m, _) = self
            .s
            .med
            .select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
        let mean = *m as f64 / LN_2;
        mean.max(POWER_FLOOR)
    }

    /// Median over segments of the raw variance per sample left after
    /// removing the same low-frequency nuisance the fit removes.
    pub(super) fn raw_noise(&mut self, v: &View, w: &Window) -> f64 {
        let len = (w.n1 - w.n0).max(1);
        let full = len >= SEGMENT_LEN as i64;
        let seg_len = (SEGMENT_LEN as i64).min(len).max(1);
        let count = (NOISE_SEGMENTS as i64).min((len / seg_len).max(1));
        let spacing = len / count;
        self.s.seg.clear();
        for s in 0..count {
            let start = w.n0 + s * spacing;
            let (mut yy, mut sy) = (0.0, 0.0);
            let mut proj = [0.0f64; TREND_TERMS];
            // The segment's samples (`raw_at`'s: 0 outside the view), read
            // as one slice when the view holds them all.
            let mut seg = [0.0f32; SEGMENT_LEN];
            let seg = &mut seg[..seg_len as usize];
            match v.raw_span(start, seg.len()) {
                Some(held) => seg.copy_from_slice(held),
                None => {
                    for (i, y) in seg.iter_mut().enumerate() {
                        *y = v.raw_at(start + i as i64);
                    }
                }
            }
            // Segments with clipped or non-finite samples say nothing about
            // the noise (every sample tested: the test vectorises).
            if seg.iter().fold(false, |c, y| c | (y.abs() >= self.p.clip)) {
                continue;
            }
            if full {
                for (&y, basis) in seg.iter().zip(&self.s.seg_basis) {
                    let y = y as f64;
                    yy += y * y;
                    for (p, q) in proj.iter_mut().zip(basis) {
                        *p += q * y;
                    }
                }
            } else {
                for &y in seg.iter() {
                    let y = y as f64;
                    yy += y * y;
                    sy += y;
                }
            }
            let (resid, dof) = if full {
                (
                    yy - proj.iter().map(|p| p * p).sum::<f64>(),
                    (seg_len - TREND_TERMS as i64) as f64,
                )
            } else {
                (
                    yy - sy * sy / seg_len as f64,
                    (seg_len as f64 - 1.0).max(1.0),
                )
            };
            self.s.seg.push((resid / dof).max(0.0));
        }
        if self.s.seg.is_empty() {
            return f64::INFINITY;
        }
        let mid = self.s.seg.len() / 2;
        let (_, m, _) = self
            .s
            .seg
            .select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
        (*m * v.white_noise_scale).max(POWER_FLOOR)
    }
}
