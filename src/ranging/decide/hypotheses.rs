//! The hypotheses a candidate is fitted under: one path (the pulse), then a
//! direct path plus one overlapping echo, then (a strong pair the shape
//! check rejects) a direct path plus two echoes; each kept only if the
//! shape check and the evidence rules pass.

use super::check::CheckAs;
use super::rules::*;
use super::spans::{SINGLE_REFINE_SAMPLES, SMOOTH_REFINE_SAMPLES, TWO_PATH_CUT_SLACK};
use super::{Accepted, Decider, Mode, TwoPathMiss, View};
use crate::ranging::censored::censored_delay;
use crate::ranging::fit::{lsq, refine, wrap_pi, LsFit};

impl Decider {
    /// Fits one candidate near raw lag `cq`.
    ///
    /// `a_coarse` is the amplitude the coarse detection implies: a fit that
    /// explains much less than that (a click whose samples were masked, a
    /// burst the model fits poorly) is not this candidate's pulse.
    ///
    /// `top` (≥ `cq`) is the top of the candidate's matched-filter lobe
    /// (see [`Decider::lobe_top`]): the single-path lag is searched up to it.
    pub(super) fn evaluate(
        &mut self,
        v: &View,
        cq: i64,
        top: i64,
        sigma2: f64,
        a_coarse: f64,
        mode: Mode,
    ) -> Option<Accepted> {
        let sp = self.spans();
        let reach = sp.lag_reach();
        let sigma = sigma2.sqrt();
        // One region covers every fit below.
        let (base, end) = sp.candidate_region(cq);
        self.s.load(v, base, end, self.p.clip);
        let clipped_any = self.s.clipped > 0;
        let core_a = (cq - reach - base).max(0) as usize;
        let core_b = (cq + self.pulse.ds + reach - base).max(0) as usize;
        let impulses = self
            .s
            .mask_impulses(core_a, core_b, sigma, a_coarse, self.p.outlier_k);

        // 1. Single path.
        let hi = top.max(cq) + reach;
        let mut ti = self.best_integer_lag(base, cq - reach, hi);
        if ti == hi {
            // The full-rate matched filter is largest on the search's
            // upper edge: the start lies later. At full-rate coarse lags
            // (the direct correlation, one lag per sample) the noise
            // raises local maxima on a strong pulse's rising lobe, so the
            // first one above the threshold can lie most of a pulse before
            // the start, beyond the lobe walk's half pulse (`lobe_top`);
            // a pulse's lobe peaks at its start, at most a pulse after it
            // begins to rise. The search goes on to a pulse after the
            // candidate (`Spans::single_search_last`, inside the loaded
            // region: `Spans::fits`).
            let far = sp.single_search_last(cq);
            if far > hi {
                ti = self.best_integer_lag(base, hi, far);
            }
        }
        if let Some(acc) = self.single(base, ti, sigma2, clipped_any, impulses > 0, mode) {
            // (Clipping caps the coarse peak and the fitted energy alike.)
            if !(clipped_any || carries_coarse_peak(self.effective_amp(&acc.fit), a_coarse)) {
                self.s.trace.reject(Rule::CoarsePeak);
                return None;
            }
            // A direct path and an echo a few samples behind it (inverted,
            // adding to it where they overlap) pass as one stronger path a
            // few samples late, within the shape tolerance: when the single
            // path leaves more than noise, the two-path model decides.
            if self.overlap_suspected(&acc, sigma2) {
                let (lo, hi) = sp.onset_search(cq);
                if let Some(two) = self.two_path_from_onsets(
                    base,
                    (lo, hi),
                    sigma2,
                    false,
                    impulses > 0,
                    Some(acc.tau),
                    a_coarse,
                    mode,
                ) {
                    return Some(two);
                }
            }
            return Some(acc);
        }
        // A confirmation looks for a weak pulse: too weak for the two-path
        // fit (`two_path_min_snr_db`), and each two-path search costs dozens
        // of solves.
        if !self.p.two_path || mode.pointed() {
            return None;
        }
        // 2. Direct path overlapped by an echo, fitted on the samples as
        // loaded (with the impulse mask only): the single path's refit left
        // out the samples far off ITS model (`mask_outliers`), and the
        // uncancelled edges of a direct path its inverted echo nearly
        // cancels are such samples (sweep seed 1 index 1661: a 4-sample
        // overlap at 40 kHz, both edges masked, no fit explained the rest
        // and the bottom echo 6 m late was reported).
        self.s.load(v, base, end, self.p.clip);
        let impulses = self
            .s
            .mask_impulses(core_a, core_b, sigma, a_coarse, self.p.outlier_k);
        let (lo, hi) = sp.onset_search(cq);
        self.two_path_from_onsets(
            base,
            (lo, hi),
            sigma2,
            clipped_any,
            impulses > 0,
            None,
            a_coarse,
            mode,
        )
    }

    /// The two-path fit (see [`Decider::double`]) from the strongest
    /// leading edge in `lags` and, failing that, from the first significant
    /// one (an echo that re-emerges after cancelling the direct path's
    /// middle has an edge as strong as the direct path's; the grid around
    /// the later one then does not bracket the start). The fit must carry
    /// the candidate's coarse energy: its paths' effective amplitude at
    /// least half `a_coarse` (a click whose samples were masked leaves
    /// less), its direct path at least 1/`PATHS_PEAK_MAX` of it
    /// (`direct_carries_share`).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn two_path_from_onsets(
        &mut self,
        base: i64,
        lags: (i64, i64),
        sigma2: f64,
        clipped: bool,
        impulses: bool,
        versus: Option<f64>,
        a_coarse: f64,
        mode: Mode,
    ) -> Option<Accepted> {
        // The fit must carry the candidate's coarse energy.
        let carries = |d: &Self, acc: &Accepted| {
            if !carries_coarse_peak(d.effective_amp(&acc.fit), a_coarse) {
                Err(Rule::CoarsePeak)
            } else if !direct_carries_share(acc.fit.amp[0], a_coarse) {
                Err(Rule::DirectShare)
            } else {
                Ok(())
            }
        };
        let t1 = self.onset_lag(base, lags.0, lags.1);
        if let Some(acc) = self.double(base, t1, sigma2, clipped, impulses, versus, mode) {
            match carries(self, &acc) {
                Ok(()) => return Some(acc),
                Err(rule) => self.s.trace.reject(rule),
            }
        }
        let first = self.first_onset_lag(base, lags.0, lags.1, sigma2)?;
        if (first - t1).abs() <= self.pulse.lead_len {
            return None;
        }
        // The start lies in `[first, first + lead_len)`: centre the grid
        // (± `lead_len`) on that span.
        let acc = self.double(
            base,
            first + self.pulse.lead_len / 2,
            sigma2,
            clipped,
            impulses,
            versus,
            mode,
        )?;
        match carries(self, &acc) {
            Ok(()) => Some(acc),
            Err(rule) => {
                self.s.trace.reject(rule);
                None
            }
        }
    }

    pub(super) fn single(
        &mut self,
        base: i64,
        ti: i64,
        sigma2: f64,
        clipped: bool,
        impulses: bool,
        mode: Mode,
    ) -> Option<Accepted> {
        let (sa, sb) = self.spans().single_region(ti);
        let a = (sa - base).max(0) as usize;
        let b = ((sb - base).max(0) as usize).min(self.s.y.len());
        if !region_holds_a_residual(b.saturating_sub(a), 1) {
            self.s.trace.reject(Rule::ShortRegion);
            return None;
        }
        let rel = (ti - base) as f64;
        // The integer matched-filter peak of a rectangular tone is flat to
        // within noise over a couple of samples: search ±2 there.
        let span = if self.pulse.model.rect {
            SINGLE_REFINE_SAMPLES as f64
        } else {
            SMOOTH_REFINE_SAMPLES as f64
        };
        let mut refit = false;
        let (mut tau, mut fit) = {
            self.s.prepare_trend(b - a);
            let reg = self.s.sub_region(a, b);
            refine(
                &self.pulse.model,
                &reg,
                [0.0; 2],
                1,
                0,
                rel - a as f64 - span,
                rel - a as f64 + span,
            )
        };
        // Impulsive samples far from the model: leave them out, refit once.
        let one_path = CheckAs {
            clipped,
            weak_pair: false,
        };
        let mut verdict = if fit.rss.is_finite() {
            self.check(a, b, &[tau], &fit, sigma2, one_path)
        } else {
            Err(Rule::NotFinite)
        };
        if fit.rss.is_finite() && verdict.is_err() {
            let masked = self.mask_outliers(a, b, &[tau + a as f64], &fit, sigma2);
            if masked > 0 {
                refit = true;
                self.s.prepare_trend(b - a);
                let reg = self.s.sub_region(a, b);
                let r = refine(
                    &self.pulse.model,
                    &reg,
                    [0.0; 2],
                    1,
                    0,
                    rel - a as f64 - span,
                    rel - a as f64 + span,
                );
                tau = r.0;
                fit = r.1;
                verdict = self.check(a, b, &[tau], &fit, sigma2, one_path);
            }
        }
        let verdict = verdict.and_then(|()| {
            if self.strong_enough(fit.amp[0], sigma2, mode) {
                Ok(())
            } else {
                Err(Rule::Evidence)
            }
        });
        match verdict {
            Ok(()) => Some(Accepted {
                // Saturated samples: the censored-data ML delay (`censored`).
                tau: (base + a as i64) as f64
                    + if clipped {
                        let (y, w) = (&self.s.y[a..b], &self.s.w[a..b]);
                        censored_delay(
                            &self.pulse.model,
                            y,
                            w,
                            self.p.clip as f64,
                            sigma2,
                            tau,
                            &fit,
                        )
                    } else {
                        tau
                    },
                fit,
                clipped,
                marginal: impulses || refit,
                hypothesis: Hypothesis::OnePath,
            }),
            Err(rule) => {
                self.s.trace.reject(rule);
                None
            }
        }
    }

    /// The two-path fit (direct + one overlapping echo) from the onset `t1`.
    ///
    /// `versus`, when given, is an accepted single-path arrival (absolute
    /// samples) whose residual was above the noise: the two-path fit is then
    /// returned only if, on the same samples, it explains more than that
    /// path at its delay by a likelihood-ratio margin (`LR_MARGIN` σ²) and
    /// does not put the direct path more than a sample later.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn double(
        &mut self,
        base: i64,
        t1: i64,
        sigma2: f64,
        clipped: bool,
        impulses: bool,
        versus: Option<f64>,
        mode: Mode,
    ) -> Option<Accepted> {
        self.double_at(base, t1, sigma2, clipped, impulses, versus, mode)
            .ok()
    }

    /// The two-path fit (no `versus`, `Mode::Search`) from onset `t`, the
    /// grid moved `lead_len` earlier each time its best direct start is
    /// its first (the start lies earlier: a slowly rising resonator pulse,
    /// Q 10–15, τ = 0.3–0.5 ms, has its strongest leading edge up to a
    /// rise time after its start; sweep seed 2026 index 117: 10 samples),
    /// while the grid stays at or after `floor`. Returns the fit and how
    /// far the grid moved, samples.
    #[allow(clippy::too_many_arguments)]
    pub(super) fn double_sliding(
        &mut self,
        base: i64,
        t: i64,
        floor: i64,
        sigma2: f64,
        clipped: bool,
        impulses: bool,
    ) -> (Option<Accepted>, i64) {
        let mut at = t;
        loop {
            match self.double_at(base, at, sigma2, clipped, impulses, None, Mode::Search) {
                Ok(a) => return (Some(a), t - at),
                Err(TwoPathMiss::StartEarlier) if at - self.pulse.lead_len >= floor => {
                    at -= self.pulse.lead_len;
                }
                Err(_) => return (None, t - at),
            }
        }
    }

    /// [`Decider::double`], saying why it found nothing: `StartEarlier`
    /// when the grid's best direct start was its first (`start_bracketed`).
    #[allow(clippy::too_many_arguments)]
    pub(super) fn double_at(
        &mut self,
        base: i64,
        t1: i64,
        sigma2: f64,
        clipped: bool,
        impulses: bool,
        versus: Option<f64>,
        mode: Mode,
    ) -> Result<Accepted, TwoPathMiss> {
        // The onset can lock onto a strong overlap up to `lead_len` after
        // the true start: search the direct path's start over that span
        // jointly with the echo delay, on the integer grid, in one fixed region.
        // (Cut to the loaded region: `Spans::fits`.)
        let (ga, gb) = self.spans().two_path_region(t1);
        let a = (ga - base).max(0) as usize;
        let b = ((gb - base).max(0) as usize).min(self.s.y.len());
        if !region_holds_a_residual(b.saturating_sub(a), 2) {
            return Err(self.miss(Rule::ShortRegion));
        }
        let r0 = t1 - base - a as i64;
        // Every (direct start, echo delay) pair on the integer grid: a
        // coordinate search (delay, then start, then delay) starting from a
        // late onset stops in a local minimum a few samples late when the
        // echo nearly cancels or doubles the direct path.
        let (lo1, hi1) = ((r0 - self.pulse.lead_len).max(0), r0 + self.pulse.lead_len);
        let best = self.joint_grid(a, b, lo1, hi1, sigma2);
        if !start_bracketed(best.0, lo1) {
            self.s.trace.reject(Rule::StartEarlier);
            return Err(TwoPathMiss::StartEarlier);
        }
        let best = (best.0 as f64, best.1 as f64, best.2);
        if !best.2.is_finite() {
            return Err(self.miss(Rule::NotFinite));
        }
        let (r1, r2) = (best.0, best.1);
        // (The grid's whole region: a third path's search, `third_path`.)
        let b_grid = b;
        // Refine and check on the region the two paths actually cover, so
        // that a later (bottom) echo beyond them is not counted against them.
        let b = b.min(
            a + (r2.ceil() as usize)
                + self.pulse.ds as usize
                + self.p.trail_g as usize
                + TWO_PATH_CUT_SLACK as usize,
        );
        // The refinement keeps the echo at least `min_echo_delay_samples`
        // behind the direct path, like the grid: two near-equal paths of
        // opposite sign a fraction of a sample apart cancel into the
        // pulse's derivative, short transients at its edges, which can
        // fit a broadband click (a snapping shrimp) as a "pulse".
        let (tau, fit) = {
            self.s.prepare_trend(b - a);
            let reg = self.s.sub_region(a, b);
            let model = &self.pulse.model;
            let d = min_echo_delay_samples(model.fs);
            // The direct start within ± 1 sample of `c`, the echo held at
            // `t2`; the echo within ± 1 sample of `t2` (never beyond its
            // grid delay + 1: the region is cut there), the direct path
            // held at `t`.
            let direct = |t: f64, t2: f64, c: f64| {
                refine(model, &reg, [t, t2], 2, 0, c - 1.0, (c + 1.0).min(t2 - d))
            };
            let echo = |t: f64, t2: f64| {
                refine(
                    model,
                    &reg,
                    [t, t2],
                    2,
                    1,
                    (t2 - 1.0).max(t + d),
                    (t2 + 1.0).min(r2 + 1.0),
                )
            };
            let (t, _) = direct(r1, r2, r1);
            let (mut t2, _) = echo(t, r2);
            let (mut t, mut f) = direct(t, t2, r1);
            // The brackets are the grid's pair ± 1 sample. A slowly rising
            // pulse (a resonator, Q ≥ 6) with its echo can put the
            // continuous optimum beyond them: the start then sits on the
            // bracket's edge, the same 0.3–1.7 samples from the truth on
            // many noise seeds (Q 9 at 18.6 dB, echo −0.9 at 9 samples: 8
            // of 10 seeds at one of four integer starts). The brackets
            // move a sample at a time while the start is on an edge and
            // stays among the grid's starts `[lo1, hi1]` (the loaded
            // region covers those, `Spans::two_path_region`), at most
            // `lead_len` samples. Measured on the full sweep (seed 1):
            // overhead p95 8.45 → 6.30 cm, all classes 10.28 → 9.84 cm.
            let mut c1 = r1;
            for _ in 0..self.pulse.lead_len {
                let hi_t = (c1 + 1.0).min(t2 - d);
                let step = if t - (c1 - 1.0) < BRACKET_EDGE_SAMPLES && c1 - 1.0 > lo1 as f64 {
                    -1.0
                } else if hi_t - t < BRACKET_EDGE_SAMPLES
                    && hi_t == c1 + 1.0
                    && c1 + 1.0 < hi1 as f64
                {
                    1.0
                } else {
                    break;
                };
                c1 += step;
                t2 = echo(t, t2).0;
                let (tn, fnew) = direct(t, t2, c1);
                if fnew.rss.is_nan() || fnew.rss >= f.rss {
                    break;
                }
                (t, f) = (tn, fnew);
            }
            (t, (f, t2))
        };
        let (fit, r2) = fit;
        // Below `two_path_min_snr`, a short burst (a direct path and a
        // near-cancelling "echo" one burst-length later) fits about as well
        // as a true overlap: too weak to tell apart, so not accepted.
        let (eff, direct) = (self.effective_amp(&fit), fit.amp[0]);
        if let Some(t_single) = versus {
            let rel = t_single - (base + a as i64) as f64;
            // The best single path on the same samples (re-searched ±3
            // samples: the accepted one may sit in a neighbouring interval).
            self.s.prepare_trend(b - a);
            let reg = self.s.sub_region(a, b);
            let (_, one) = refine(
                &self.pulse.model,
                &reg,
                [rel, 0.0],
                1,
                0,
                rel - SINGLE_RESEARCH_SAMPLES,
                rel + SINGLE_RESEARCH_SAMPLES,
            );
            // Only if the two paths explain the samples down to the noise:
            // a misfit neither model explains (a burst a sample longer
            // than the pulse, a distorted pulse) keeps the single path.
            if !two_paths_beat_one(fit.rss, fit.dof, one.rss, tau, rel, sigma2) {
                return Err(self.miss(Rule::TwoPathNotBetter));
            }
        }
        let _ = impulses;
        // Below it, a weak pair (`weak_pair_min_snr_db`): edges longer
        // than a click, and their energy checked for two clicks' below.
        let strong = two_path_strong_enough(direct, sigma2, self.p.two_path_min_snr);
        if !strong
            && !weak_pair_allowed(
                direct,
                sigma2,
                self.p.weak_pair_min_snr,
                r2 - tau,
                self.p.burst_len as f64,
            )
        {
            return Err(self.miss(Rule::TwoPathSnr));
        }
        if let Err(rule) = self.check(
            a,
            b,
            &[tau, r2],
            &fit,
            sigma2,
            CheckAs {
                clipped,
                weak_pair: !strong,
            },
        ) {
            // A second echo (a bottom echo inside or just after the
            // pulse, behind a surface echo a few samples late) leaves a
            // pair's residual or trail guard above the noise: a strong
            // pair found by a search tries a third path.
            if self.p.three_path
                && matches!(rule, Rule::Residual | Rule::Guards)
                && strong
                && !clipped
                && versus.is_none()
                && matches!(mode, Mode::Search)
            {
                if let Some(acc) = self.third_path(base, a, b_grid, tau, r2, sigma2, mode) {
                    return Ok(acc);
                }
            }
            return Err(self.miss(rule));
        }
        if !self.strong_enough(fit.amp[0].min(eff), sigma2, mode) {
            return Err(self.miss(Rule::Evidence));
        }
        let (tau, fit) = self.rect_posterior_mean(a, b, tau, r2, fit, sigma2);
        Ok(Accepted {
            tau: (base + a as i64) as f64 + tau,
            fit,
            clipped,
            marginal: true,
            hypothesis: Hypothesis::DirectAndEcho,
        })
    }

    /// A direct path at `tau`, an echo at `t2` (relative to `a`, as the
    /// pair's fit left them) and a third path later than the direct one,
    /// fitted on `[a, b_grid)` (the pair's grid region, inside the loaded
    /// buffers: `Spans::fits`). The third path's integer start is searched
    /// over every sample from `min_echo_delay_samples` after the direct
    /// start to `max_delta` after it (the pair's burst-safe echo cap:
    /// a third path no later than the pair's echo fits no longer keyed
    /// burst than the pair's grid already allows) whose pulse and trail
    /// guard still fit the region; then each start is refined within ±1
    /// sample, the others held, twice over. Accepted only if adding the
    /// third path drops the residual by `THIRD_PATH_LR_MARGIN` σ² and the
    /// three paths, on the region they cover, pass every rule of the
    /// shape check and the evidence rule; the arrival is the direct start.
    #[allow(clippy::too_many_arguments)]
    fn third_path(
        &mut self,
        base: i64,
        a: usize,
        b_grid: usize,
        tau: f64,
        t2: f64,
        sigma2: f64,
        mode: Mode,
    ) -> Option<Accepted> {
        let model = &self.pulse.model;
        let d = min_echo_delay_samples(model.fs);
        let (ds, trail) = (self.pulse.ds, self.p.trail_g);
        let len = b_grid.checked_sub(a)? as i64;
        let lo3 = (tau + d).ceil() as i64;
        let hi3 =
            (tau.floor() as i64 + self.pulse.max_delta).min(len - ds - trail - TWO_PATH_CUT_SLACK);
        if hi3 < lo3 || !region_holds_a_residual(len as usize, 3) {
            return None;
        }
        self.s.prepare_trend(b_grid - a);
        let reg = self.s.sub_region(a, b_grid);
        let pair = lsq(model, &reg, &[tau, t2], true);
        if !pair.rss.is_finite() {
            return None;
        }
        let mut best = (f64::INFINITY, lo3);
        for t3 in lo3..=hi3 {
            if (t3 as f64 - t2).abs() < d {
                continue;
            }
            let f = lsq(model, &reg, &[tau, t2, t3 as f64], true);
            if f.rss < best.0 {
                best = (f.rss, t3);
            }
        }
        if !third_path_beats_pair(best.0, pair.rss, sigma2) {
            return None;
        }
        // Each start within ±1 sample, the others held (the direct path
        // kept `d` before both echoes, the echoes `d` apart and after it).
        let mut t = [tau, t2, best.1 as f64];
        for _ in 0..THIRD_PATH_REFINE_ROUNDS {
            for k in 0..3 {
                let (mut lo, mut hi) = (t[k] - 1.0, t[k] + 1.0);
                if k == 0 {
                    hi = hi.min(t[1].min(t[2]) - d);
                } else {
                    lo = lo.max(t[0] + d);
                }
                lo = lo.max(0.0);
                if hi < lo {
                    continue;
                }
                t[k] = argmin_on_grid(lo, hi, |x| {
                    let mut q = t;
                    q[k] = x;
                    lsq(model, &reg, &q, true).rss
                });
            }
        }
        // The region the three paths cover (a later echo beyond them not
        // counted against them), as the pair's cut.
        let last = t[1].max(t[2]);
        let b = b_grid.min(
            a + last.ceil().max(0.0) as usize
                + ds as usize
                + trail as usize
                + TWO_PATH_CUT_SLACK as usize,
        );
        self.s.prepare_trend(b - a);
        let reg = self.s.sub_region(a, b);
        let fit = lsq(&self.pulse.model, &reg, &t, true);
        if let Err(rule) = self.check(a, b, &t, &fit, sigma2, CheckAs::default()) {
            self.s.trace.reject(rule);
            return None;
        }
        if !nearer_echo_inverted(&t, &fit.phase) {
            self.s.trace.reject(Rule::EchoNotInverted);
            return None;
        }
        let eff = self.effective_amp(&fit);
        if !self.strong_enough(fit.amp[0].min(eff), sigma2, mode) {
            self.s.trace.reject(Rule::Evidence);
            return None;
        }
        Some(Accepted {
            tau: (base + a as i64) as f64 + t[0],
            fit,
            clipped: false,
            marginal: true,
            hypothesis: Hypothesis::DirectAndTwoEchoes,
        })
    }

    /// Counts a two-path rejection by `rule` ([`TwoPathMiss::Rejected`]).
    fn miss(&mut self, rule: Rule) -> TwoPathMiss {
        self.s.trace.reject(rule);
        TwoPathMiss::Rejected
    }

    /// A rectangular tone's residual is flat in the direct start between
    /// sample crossings; when the direct path's edge samples fall near
    /// carrier zero crossings the neighbouring sample intervals fit about
    /// as well (its start is then known only to ±1 sample, and with an
    /// overlapping echo only its edges carry it). The posterior mean of the
    /// start over the best interval and its two neighbours (flat prior,
    /// likelihood `exp(−Δrss/2σ²)`, the echo held) replaces the arg-max,
    /// whose noise-driven pick between tied intervals is off by a whole
    /// sample. Other envelopes: returned unchanged. The fit's start-referred
    /// phase moves with the start (the carrier itself does not).
    pub(super) fn rect_posterior_mean(
        &mut self,
        a: usize,
        b: usize,
        tau: f64,
        tau2: f64,
        fit: LsFit,
        sigma2: f64,
    ) -> (f64, LsFit) {
        if !(self.pulse.model.rect && self.pulse.model.tone) {
            return (tau, fit);
        }
        self.s.prepare_trend(b - a);
        let reg = self.s.sub_region(a, b);
        let (mut sw, mut swt) = (1.0, tau);
        for k in [-1.0, 1.0] {
            let t = tau + k;
            if t < 0.0 || t + min_echo_delay_samples(self.pulse.model.fs) > tau2 {
                continue;
            }
            let f = lsq(&self.pulse.model, &reg, &[t, tau2], true);
            let d = (f.rss - fit.rss) / (2.0 * sigma2);
            if d.is_finite() {
                let wk = (-d.max(-MAX_LOG_WEIGHT)).exp();
                sw += wk;
                swt += wk * t;
            }
        }
        let mean = swt / sw;
        let mut out = fit;
        out.phase[0] = wrap_pi(fit.phase[0] + self.pulse.model.omega * (mean - tau));
        (mean, out)
    }
}

/// The `x` in `[lo, hi]` of least `f`: a grid of `1/THIRD_PATH_GRID` sample
/// steps, then one of a `THIRD_PATH_GRID`-th of that around its best; the
/// middle of a run of tied points (a rectangular tone's residual is flat
/// between sample crossings: the unbiased choice, as `fit::refine`'s).
fn argmin_on_grid(lo: f64, hi: f64, f: impl Fn(f64) -> f64) -> f64 {
    let grid = |lo: f64, hi: f64, n: usize| {
        let step = (hi - lo) / n as f64;
        let (mut best, mut first, mut last) = (f64::INFINITY, lo, lo);
        for i in 0..=n {
            let x = lo + step * i as f64;
            let v = f(x);
            if v < best {
                (best, first, last) = (v, x, x);
            } else if v == best && last + step * 1.5 > x {
                last = x;
            }
        }
        (0.5 * (first + last), step)
    };
    let n = ((hi - lo) * THIRD_PATH_GRID as f64).ceil().max(1.0) as usize;
    let (x, step) = grid(lo, hi, n);
    grid((x - step).max(lo), (x + step).min(hi), 2 * THIRD_PATH_GRID).0
}
