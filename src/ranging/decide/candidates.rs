//! Candidates: local maxima of the coarse matched-filter power above the
//! mode's threshold, and the top of each one's lobe.

use super::rules::LOBE_FLOOR_SHARE_EMPIRICAL;
use super::{Call, Decider, Mode, View};

/// One candidate: coarse lag `q` (raw lag `cq = q·step`), its coarse
/// power `p`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Candidate {
    pub q: i64,
    pub cq: i64,
    pub p: f32,
}

/// The candidate scan of one window (per call): an index into the view's
/// coarse outputs, the candidates tried so far and the lags a rejected
/// candidate's lobe covers.
#[derive(Debug)]
pub(super) struct Scan {
    i: usize,
    end: usize,
    thr32: f32,
    /// Inside a track gate: the gate's highest coarse lag (the only
    /// candidate there).
    gate_peak: Option<Option<usize>>,
    tried: usize,
    skip_until: i64,
}

impl Scan {
    /// After a rejected candidate at raw lag `cq`: later maxima of its lobe
    /// are skipped (`Spans::same_lobe`).
    pub fn rejected(&mut self, cq: i64, same_lobe: i64) {
        self.skip_until = cq + same_lobe;
    }
}

impl Decider {
    /// The scan of `call`'s window: the coarse outputs of the window (and
    /// one either side) at or above `call.thr`.
    pub(super) fn scan(&self, v: &View, call: &Call) -> Scan {
        let (qa, qb) = (call.qa, call.qb);
        let lo = (qa - 1 - v.coarse_base).max(0) as usize;
        let hi = ((qb + 1 - v.coarse_base).max(0) as usize).min(v.coarse.len());
        // In a track gate's joint fix the only candidate is the lag the
        // joint detection puts the channel's arrival on.
        let gate_peak = match call.mode {
            Mode::Gate { lag, .. } => Some(
                usize::try_from(lag - v.coarse_base)
                    .ok()
                    .filter(|&i| i > lo && i + 1 < hi && !v.coarse[i].is_nan()),
            ),
            _ => None,
        };
        Scan {
            i: lo + 1,
            end: hi.saturating_sub(1),
            thr32: call.thr as f32,
            gate_peak,
            tried: 0,
            skip_until: i64::MIN,
        }
    }

    /// The next candidate in time: a local maximum of the coarse power at
    /// or above the threshold, inside the window's lags, outside the lobe
    /// of a rejected one, whose pulse could lie in `[earliest_s, end_s)`;
    /// at most `max_candidates` per window. `None`: no more.
    pub(super) fn next_candidate(
        &self,
        v: &View,
        call: &Call,
        scan: &mut Scan,
    ) -> Option<Candidate> {
        let fs = self.pulse.model.fs;
        while scan.i < scan.end {
            let i = scan.i;
            scan.i += 1;
            if scan.gate_peak.is_some_and(|g| g != Some(i)) {
                continue;
            }
            let p32 = v.coarse[i];
            if p32.is_nan() || p32 < scan.thr32 {
                continue;
            }
            let q = v.coarse_base + i as i64;
            if q < call.qa || q >= call.qb {
                continue;
            }
            let p = p32 as f64;
            let (pl, pr) = (v.coarse[i - 1] as f64, v.coarse[i + 1] as f64);
            if scan.gate_peak.is_none() && !(p >= pl && p > pr) {
                continue;
            }
            let cq = q * self.p.step;
            if cq < scan.skip_until {
                continue;
            }
            if (cq + self.pulse.ds) as f64 / fs < call.earliest_s {
                continue;
            }
            if (cq - self.spans().late_candidate()) as f64 / fs >= call.end_s {
                break;
            }
            scan.tried += 1;
            if scan.tried > self.p.max_candidates {
                break;
            }
            return Some(Candidate { q, cq, p: p32 });
        }
        scan.i = scan.end;
        None
    }

    /// The coarse lag where the lobe of the local maximum at `q` (power `p`)
    /// peaks: a weak pulse's broad matched-filter top breaks into several
    /// local maxima, the first of them off the pulse's start by up to half
    /// its length, while the maximum-likelihood lag is the lobe's highest
    /// point. The highest coarse lag within half a pulse after `q`, before
    /// the power first falls below `LOBE_FLOOR_SHARE_EMPIRICAL·p`, is returned (`q` if none is
    /// higher). An echo more than half a pulse later, or after a dip, keeps
    /// its own candidate; an overlapping one is left to the two-path fit.
    pub(super) fn lobe_top(&self, v: &View, q: i64, p: f32) -> i64 {
        let reach = self.spans().lobe_lags();
        let mut best = (q, p);
        for j in q + 1..=q + reach {
            let x = v.coarse_at(j);
            if x.is_nan() || x < LOBE_FLOOR_SHARE_EMPIRICAL * p {
                break;
            }
            if x > best.1 {
                best = (j, x);
            }
        }
        best.0
    }
}
