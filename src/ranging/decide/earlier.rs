//! The earlier-onset search: a direct path nearly cancelled by its
//! surface echo hardly shows in the matched filter; onsets of carrier
//! energy before an accepted arrival (or inside a band the other channels
//! point to) are verified by the same fits.

use super::rules::{onset_strong, Rule, MAX_ONSET_TRIES, ONSET_STOP_GROUPS};
use super::{Accepted, Decider, Mode, View};

impl Decider {
    /// Onsets of carrier energy in the `lookback` before an accepted arrival
    /// at `tau` (absolute samples, not before `from`), each verified by the
    /// same fits and shape checks; the first that passes.
    ///
    /// The groups are one carrier period long at any sample rate
    /// ([`CarrierGroups`]: σ²·χ²(2) in white noise, so the threshold
    /// `onset_ratio · 2σ²` has the same false-alarm probability per group
    /// at 40, 48 or 96 kHz; at fs = 4·f0 it is exactly the quadrature
    /// search this replaced). Tones only (a chirp has no single carrier).
    ///
    /// `later`, when given, is the start of the accepted later path (the
    /// arrival this search looks before). Its samples belong to that path,
    /// not to an earlier one: every fit region here ends at it. (A direct
    /// pair's resonator tail, `6τ` = up to 2.9 ms, reaches a bottom echo
    /// 2–15 ms later; counted as unexplained residual it failed every fit
    /// of the true direct path, and the bottom echo was reported: sweep
    /// seed 2026 index 247, 96 kHz, Q 11.9, 4 m late on every ping.)
    pub(super) fn earlier_onset(
        &mut self,
        v: &View,
        tau: f64,
        from: f64,
        sigma2: f64,
        later: Option<f64>,
    ) -> Option<Accepted> {
        if !self.pulse.model.tone || self.p.lookback <= 0 {
            return None;
        }
        let gl = self.p.groups.len() as i64;
        let glf = gl as f64;
        // Groups on a grid of `gl` samples (absolute, so chunking and the
        // caller's `tau` do not move it), ending two groups before `tau`.
        let first = ((tau - self.p.lookback as f64).max(from) / glf).ceil() as i64;
        let last = ((tau - ONSET_STOP_GROUPS * glf) / glf).floor() as i64;
        let thr = self.p.onset_ratio * 2.0 * sigma2;
        // A verified fit must start near its group: the two-path grid
        // searches ± `lead_len` around an onset found within the group.
        let reach = (self.pulse.lead_len + gl) as f64;
        let mut tries = 0;
        let mut g = first;
        while g <= last && tries < MAX_ONSET_TRIES {
            let n = gl * g;
            let e = self.p.groups.energy(|i| v.raw_at(n + i as i64));
            if e.is_nan() || e < thr {
                g += 1;
                continue;
            }
            tries += 1;
            let t1 = n;
            // The candidate's region (`Spans`), a pulse shorter at the end
            // (the onset's echo ends a pulse earlier than a candidate's).
            let (base, end) = self.spans().onset_region(t1);
            let end = later.map_or(end, |l| end.min(l.floor() as i64));
            self.s.load(v, base, end, self.p.clip);
            let clipped = self.s.clipped > 0;
            let core_a = (t1 - gl - base).max(0) as usize;
            let core_b = (t1 + self.pulse.ds + 2 * gl - base).max(0) as usize;
            // The group's carrier amplitude (energy = len·A²/2).
            let amp = self.p.groups.amplitude(e);
            let impulses =
                self.s
                    .mask_impulses(core_a, core_b, sigma2.sqrt(), amp, self.p.outlier_k)
                    > 0;
            let ti = self.best_integer_lag(base, t1 - gl, t1 + gl);
            // The onset must carry the group's energy (`onset_strong`).
            let strong = |a: &Accepted| onset_strong(a.fit.amp[0], sigma2);
            if let Some(acc) = self.single(base, ti, sigma2, clipped, impulses, Mode::Search) {
                if strong(&acc) {
                    if self.overlap_suspected(&acc, sigma2) {
                        let on = self.onset_lag(base, t1 - gl, t1 + gl);
                        if let Some(two) = self
                            .double(
                                base,
                                on,
                                sigma2,
                                false,
                                impulses,
                                Some(acc.tau),
                                Mode::Search,
                            )
                            .filter(|d| strong(d) && (d.tau - n as f64).abs() <= reach)
                        {
                            return Some(two);
                        }
                    }
                    return Some(acc);
                }
                self.s.trace.reject(Rule::OnsetWeak);
            }
            // The grid may be moved earlier (`double_sliding`) down to the
            // start of the loaded region, a pulse before the group.
            // (The earliest onset whose `Spans::two_path_region` starts
            // inside the loaded region.)
            let floor = base - self.spans().two_path_region(0).0;
            let near = |a: &Accepted, slid: i64| {
                a.tau <= n as f64 + reach && a.tau >= (n - slid) as f64 - reach
            };
            let on = self.onset_lag(base, t1 - gl, t1 + gl);
            if let (Some(acc), slid) =
                self.double_sliding(base, on, floor, sigma2, clipped, impulses)
            {
                if strong(&acc) && near(&acc, slid) {
                    return Some(acc);
                }
            }
            // The coordinate search starts from the direct path's start: a
            // leading-edge estimate a few samples late can trap it in a far
            // echo delay. The group itself holds the onset: start there too.
            if on != n {
                if let (Some(acc), slid) =
                    self.double_sliding(base, n, floor, sigma2, clipped, impulses)
                {
                    if strong(&acc) && near(&acc, slid) {
                        return Some(acc);
                    }
                }
            }
            // Next onset at least a pulse later.
            g += (self.pulse.ds / gl).max(1);
        }
        None
    }
}
