//! Candidates: local maxima of the coarse matched-filter power above the
//! mode's threshold, and the top of each one's lobe.

use super::{Decider, View};

impl Decider {
    /// The coarse lag where the lobe of the local maximum at `q` (power `p`)
    /// peaks: a weak pulse's broad matched-filter top breaks into several
    /// local maxima, the first of them off the pulse's start by up to half
    /// its length, while the maximum-likelihood lag is the lobe's highest
    /// point. The highest coarse lag within half a pulse after `q`, before
    /// the power first falls below `p/2`, is returned (`q` if none is
    /// higher). An echo more than half a pulse later, or after a dip, keeps
    /// its own candidate; an overlapping one is left to the two-path fit.
    pub(super) fn lobe_top(&self, v: &View, q: i64, p: f32) -> i64 {
        let reach = self.spans().lobe_lags();
        let mut best = (q, p);
        for j in q + 1..=q + reach {
            let x = v.coarse_at(j);
            if x.is_nan() || x < 0.5 * p {
                break;
            }
            if x > best.1 {
                best = (j, x);
            }
        }
        best.0
    }
}
