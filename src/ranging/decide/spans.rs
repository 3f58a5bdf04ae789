//! The sample spans the decision's fits read, and the margins and buffer
//! sizes built from them: every margin is a named sum of these parts, and
//! [`Spans::fits`] proves that every region the fits read lies inside the
//! buffers (a region that does not fit would otherwise fail silently:
//! `View::raw_at` reads 0.0 outside the stream buffer, `DecideScratch::load`
//! cuts a region to the scratch, `prepare_trend` and `joint_grid` give up).

/// Coarse lags either side of a candidate's lag over which its pulse
/// start is searched: one lag is the decimation (the coarse peak of a
/// noise-free pulse lies within one lag of its start), the second a
/// margin for the noise's shift of the peak. The second lag is not
/// derived (it is the reach the search has always had; a derivation needs
/// the probability that the coarse peak of a pulse at the 13 dB threshold
/// lies more than one lag from its start, per envelope and rate, and
/// every margin moves with it).
pub(super) const LAG_REACH_EMPIRICAL: i64 = 2;

/// Samples the single-path delay refinement may move a start either side
/// of its integer lag: ±2 for a rectangular tone (its integer
/// matched-filter peak is flat within noise over a couple of samples),
/// ±1 for other envelopes; the single-path region reaches this far beyond
/// its guards on either side.
pub(super) const SINGLE_REFINE_SAMPLES: i64 = 2;

/// ... and for envelopes other than the rectangle (±1: their residual is
/// smooth in the start, the integer lag is within a sample of its minimum).
pub(super) const SMOOTH_REFINE_SAMPLES: i64 = 1;

/// Samples the two-path refinement may move each start from its grid
/// point (±1: the grid is the integer lattice).
pub(super) const TWO_PATH_REFINE_SAMPLES: i64 = 1;

/// Samples past the echo's pulse and trail guard that the two-path
/// check's region keeps (`double_at` cuts its region at
/// `⌈r2⌉ + ds + trail_g + TWO_PATH_CUT_SLACK`): the fractional echo start
/// `r2` is rounded up (≤ 1 sample) and refined ≤ `TWO_PATH_REFINE_SAMPLES`
/// past its grid point.
pub(super) const TWO_PATH_CUT_SLACK: i64 = 2;

/// The largest number of raw samples between two coarse lags
/// (`Coarse::step`: 4 for the quadrature detector at fs = 4·f0, 1 for the
/// direct one). The stream's zero padding is a multiple of it, so the
/// coarse lag grid starts on a raw sample.
pub(crate) const COARSE_STEP_MAX: i64 = 4;

/// Coarse lags the stream must hold beyond a window's last sample: the
/// window's last lag is rounded up from its last sample (< 1 lag), and
/// the candidate scan's local-maximum test reads one lag past it.
pub(crate) const SCAN_EXTRA_LAGS: i64 = 2;

/// Samples the window's sample span may exceed `window_len·fs`: `n0` and
/// `n1` are both rounded up from fractional sample times, each ≤ 1 sample.
pub(crate) const WINDOW_ROUNDING: i64 = 2;

/// The sample spans the decision's fits read, from which every margin and
/// buffer size is built (issue 8 item 11: no bare sums). All in samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Spans {
    /// Pulse support, whole samples (ceil).
    pub ds: i64,
    /// Samples per coarse lag.
    pub step: i64,
    /// Guard before a modelled path.
    pub lead_g: i64,
    /// Guard after a modelled path.
    pub trail_g: i64,
    /// Longest echo delay of the two-path model.
    pub max_delta: i64,
    /// Raw samples one coarse output reads.
    pub coarse_span: i64,
    /// Samples of the leading-edge score; the two-path grid searches the
    /// direct start ± this around its onset.
    pub lead_len: i64,
}

/// A region of absolute (or region-relative) samples `[lo, hi)`.
pub(crate) type Extent = (i64, i64);

impl Spans {
    /// Raw samples either side of a candidate lag over which its start is
    /// searched (`LAG_REACH_EMPIRICAL` lags).
    pub fn lag_reach(&self) -> i64 {
        LAG_REACH_EMPIRICAL * self.step
    }

    /// The span of a candidate's two-path onset search around its raw lag
    /// `cq`: an onset up to a pulse before or after the coarse peak.
    pub fn onset_search(&self, cq: i64) -> Extent {
        (
            cq - self.ds - self.lag_reach(),
            cq + self.ds + self.lag_reach(),
        )
    }

    /// A candidate's fit region starts this far before its raw lag `cq`:
    /// the earliest onset of its two-path search (`onset_search`), its
    /// lead guard and the single path's refinement reach.
    pub fn fit_before(&self) -> i64 {
        self.ds + self.lag_reach() + self.lead_g + SINGLE_REFINE_SAMPLES
    }

    /// ... and ends this far after it: the direct start up to the latest
    /// onset, its echo up to `max_delta` later, the echo's pulse and trail
    /// guard, the echo's refinement and the check region's cut slack.
    pub fn fit_after(&self) -> i64 {
        self.lag_reach()
            + self.max_delta
            + 2 * self.ds
            + self.trail_g
            + TWO_PATH_REFINE_SAMPLES
            + TWO_PATH_CUT_SLACK
    }

    /// The region loaded for a candidate at raw lag `cq`.
    pub fn candidate_region(&self, cq: i64) -> Extent {
        (cq - self.fit_before(), cq + self.fit_after())
    }

    /// The region loaded for an onset group at `t1`: a candidate's, a
    /// pulse shorter at the end (the onset's echo ends a pulse earlier
    /// than a candidate's).
    pub fn onset_region(&self, t1: i64) -> Extent {
        (t1 - self.fit_before(), t1 + self.fit_after() - self.ds)
    }

    /// The latest integer start the single path's search reaches when its
    /// maximum sits on the upper edge of `[cq − lag_reach, top + lag_reach]`
    /// (`Decider::evaluate`): a pulse after the candidate, where a pulse's
    /// matched-filter lobe, rising from a pulse before its start, peaks.
    pub fn single_search_last(&self, cq: i64) -> i64 {
        cq + self.ds
    }

    /// The single-path fit region around integer start `ti` (absolute or
    /// region-relative): its guards and the refinement's reach.
    pub fn single_region(&self, ti: i64) -> Extent {
        (
            ti - self.lead_g - SINGLE_REFINE_SAMPLES,
            ti + self.ds + self.trail_g + SINGLE_REFINE_SAMPLES,
        )
    }

    /// The two-path grid region around onset `t1`: direct starts
    /// `t1 ± lead_len` with the lead guard, the echo up to `max_delta`
    /// later with its pulse and trail guard, each ± the refinement. (It
    /// is cut to the loaded region: see [`Spans::fits`].)
    pub fn two_path_region(&self, t1: i64) -> Extent {
        (
            t1 - self.lead_len - self.lead_g - TWO_PATH_REFINE_SAMPLES,
            t1 + self.lead_len + self.max_delta + self.ds + self.trail_g + TWO_PATH_REFINE_SAMPLES,
        )
    }

    /// A candidate lag is tried while its pulse could start before the
    /// window's end: up to `ds + lag_reach` past the window's last sample.
    pub fn late_candidate(&self) -> i64 {
        self.ds + self.lag_reach()
    }

    /// Raw samples needed before a window's first sample: a candidate or an
    /// onset group at the window's first sample reads `fit_before` before it.
    pub fn pre_raw(&self) -> i64 {
        self.fit_before()
    }

    /// Raw samples needed after a window's last sample: the latest
    /// candidate's fit region, and the coarse outputs one lag past the
    /// window's last lag (each reads `coarse_span` samples).
    pub fn post_raw(&self) -> i64 {
        (self.late_candidate() + self.fit_after())
            .max(SCAN_EXTRA_LAGS * self.step + self.coarse_span)
    }

    /// Longest region a fit loads (a candidate's).
    pub fn region_len(&self) -> i64 {
        self.fit_before() + self.fit_after()
    }

    /// Integer starts the two-path grid tabulates: direct starts
    /// `± lead_len` around its onset and echoes up to `max_delta` after the
    /// latest. Exact, and the grid's capacity (no headroom): `double_at`
    /// searches `r1 ∈ [max(r0 − lead_len, 0), r0 + lead_len]` and
    /// `joint_grid` tabulates `lo1 ..= hi1 + max_delta`, at most
    /// `2·lead_len + max_delta + 1` starts (`Buffers::grid_cap` one short
    /// fails [`Spans::fits`], and `joint_grid` debug-asserts the count).
    pub fn grid_starts(&self) -> i64 {
        2 * self.lead_len + self.max_delta + 1
    }

    /// Samples after a rejected candidate within which later local maxima
    /// belong to the same lobe (half a pulse: the span `lobe_top` already
    /// searched) and are skipped.
    pub fn same_lobe(&self) -> i64 {
        self.ds / 2
    }

    /// Coarse lags the lobe of a candidate is followed for (half a pulse,
    /// at least one lag: `Decider::lobe_top`).
    pub fn lobe_lags(&self) -> i64 {
        (self.ds / 2 / self.step).max(1)
    }

    /// The buffer sizes these spans need.
    pub fn buffers(&self) -> Buffers {
        Buffers {
            pre_raw: self.pre_raw(),
            post_raw: self.post_raw(),
            region_cap: self.region_len(),
            grid_cap: self.grid_starts(),
        }
    }

    /// Whether every region the fits read under these spans lies inside
    /// `buffers` (built for these spans or for longer ones), for a window
    /// `[n0, n1)` (the extents move with the window, so `n0 = n1 = 0`
    /// stands for any): for the earliest and the latest candidate
    /// (`n1 + late_candidate − 1`) and onset group (`n0`, `n1`), the loaded
    /// region inside `[n0 − pre_raw, n1 + post_raw)` and within the region
    /// scratch; each single-path region, at the extremes of its start
    /// search, inside its candidate's loaded region; the coarse outputs the
    /// scan reads (up to the lag after the window's last, rounded up) inside
    /// the stream; the two-path grid's starts within its sums' capacity.
    ///
    /// The two-path grid region (`two_path_region`) is NOT required to
    /// lie inside the loaded region: `double_at` cuts it to it (by up to
    /// `lead_len − 1` samples of lead guard at the earliest onset, and at
    /// the loaded region's end), which is how the ranges have always been
    /// computed; changing it changes results.
    pub fn fits(&self, buffers: &Buffers) -> Result<(), Shortfall> {
        let need = |what: &'static str, needed: i64, have: i64| {
            if needed <= have {
                Ok(())
            } else {
                Err(Shortfall { what, needed, have })
            }
        };
        let (n0, n1) = (0, 0);
        let (lo, hi) = (n0 - buffers.pre_raw, n1 + buffers.post_raw);
        for cq in [n0, n1 + self.late_candidate() - 1] {
            let (a, b) = self.candidate_region(cq);
            need("samples before the window", lo - a, 0)?;
            need("samples after the window", b - hi, 0)?;
            need("region scratch", b - a, buffers.region_cap)?;
            // The single path's integer start is searched from
            // `cq − lag_reach` to the lobe's top + `lag_reach`, and on to
            // `single_search_last` past that edge.
            let top = cq + self.lobe_lags() * self.step;
            for ti in [
                cq - self.lag_reach(),
                top + self.lag_reach(),
                self.single_search_last(cq),
            ] {
                let (sa, sb) = self.single_region(ti);
                need("single-path region before its candidate's", a - sa, 0)?;
                need("single-path region after its candidate's", sb - b, 0)?;
            }
        }
        for t1 in [n0, n1] {
            let (a, b) = self.onset_region(t1);
            need("onset samples before the window", lo - a, 0)?;
            need("onset samples after the window", b - hi, 0)?;
            need("onset region scratch", b - a, buffers.region_cap)?;
        }
        // The lag after the window's last, which starts < 1 lag + 1 lag
        // after the window's last sample, and its `coarse_span` samples.
        need(
            "coarse outputs after the window",
            n1 + 2 * self.step - 1 + self.coarse_span,
            hi,
        )?;
        need("two-path grid starts", self.grid_starts(), buffers.grid_cap)
    }
}

/// The buffer sizes and stream margins of a decider, samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Buffers {
    /// Raw samples kept before a window's first sample.
    pub pre_raw: i64,
    /// Raw samples needed after a window's last sample before it is decided.
    pub post_raw: i64,
    /// Samples of the region scratch (and of the carrier and nuisance tables).
    pub region_cap: i64,
    /// Integer starts of the two-path grid's sums.
    pub grid_cap: i64,
}

/// A region that does not fit its buffer (what, samples needed, samples there).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Shortfall {
    pub what: &'static str,
    pub needed: i64,
    pub have: i64,
}

/// The stream buffers of `RangingCore`, built from named parts: each
/// capacity is the largest of the cases its compaction (`RangingCore::
/// make_room`) can leave it in, with no headroom (`fits` checks each case;
/// a capacity one short of one fails it, and a stream whose buffer outgrew
/// its capacity would allocate: `tests/ranging_alloc.rs`, and
/// `core::margin_tests` with the in-band front end filtering).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct StreamMargins {
    /// Zeros before the first sample: a window at sample 0 reads `pre_raw`
    /// before it, the coarse output of lag −1 reads `coarse_span`, the scan
    /// reads `SCAN_EXTRA_LAGS` lags beyond the window; rounded up to
    /// `COARSE_STEP_MAX` so the coarse lag grid starts on a raw sample.
    pub pad: i64,
    /// Raw samples the buffer holds (and the filtered region's buffer).
    /// Compaction keeps samples from `min(n0 − pre_raw − front_delay,
    /// next coarse lag's first sample)`, and a block never goes past the
    /// pending window's completion (`n1 + post_raw + front_delay` frames
    /// in), so the buffer holds at most the larger of
    /// [`StreamMargins::window_case`] (the front end reads `front_delay`
    /// samples either side of the window's region) and
    /// [`StreamMargins::coarse_case`] (the next coarse output's samples,
    /// fewer than `coarse_span`, and a block).
    pub cap_raw: i64,
    /// Coarse outputs the buffer (and the filtered region's) holds: the
    /// largest of a window's lags from two before its first
    /// ([`StreamMargins::window_lags`]), a block's, and a filtered region's
    /// ([`StreamMargins::filtered_lags`]).
    pub cap_coarse: i64,
}

impl StreamMargins {
    /// Margins for `buffers`, a window of `window_samples` (its length ×
    /// fs, rounded up), coarse outputs of `coarse_span` samples every
    /// `step`, blocks of `block` frames, and the in-band front end's
    /// `front_delay` (`ranging::front_end`: a window completes that many
    /// frames later, and its test and filtered region read that many
    /// samples either side of it).
    pub fn new(
        buffers: &Buffers,
        window_samples: i64,
        coarse_span: i64,
        step: i64,
        block: i64,
        front_delay: i64,
    ) -> StreamMargins {
        let before =
            buffers.pre_raw + front_delay + coarse_span + SCAN_EXTRA_LAGS * COARSE_STEP_MAX;
        let pad = (before + COARSE_STEP_MAX - 1) / COARSE_STEP_MAX * COARSE_STEP_MAX;
        let cap_raw = Self::window_case(buffers, window_samples, front_delay)
            .max(Self::coarse_case(coarse_span, step, block));
        let cap_coarse = Self::window_lags(buffers, window_samples, coarse_span, step, front_delay)
            .max(Self::block_lags(step, block))
            .max(Self::filtered_lags(
                buffers,
                window_samples,
                coarse_span,
                step,
            ));
        StreamMargins {
            pad,
            cap_raw,
            cap_coarse,
        }
    }

    /// Raw samples from `n0 − pre_raw − front_delay` to the window's
    /// completion at `n1 + post_raw + front_delay`.
    pub fn window_case(buffers: &Buffers, window_samples: i64, front_delay: i64) -> i64 {
        window_samples + WINDOW_ROUNDING + buffers.pre_raw + buffers.post_raw + 2 * front_delay
    }

    /// Raw samples from the next coarse output's first (fewer than
    /// `coarse_span` before the last sample in) to the end of a block.
    pub fn coarse_case(coarse_span: i64, step: i64, block: i64) -> i64 {
        coarse_span + step + block
    }

    /// Coarse lags from two before the window's first (`⌈n0/step⌉ − 2`,
    /// what compaction keeps) to the last whose samples are in at the
    /// window's completion (`⌊(n1 + post_raw + front_delay −
    /// coarse_span)/step⌋`), counted with the window's span rounded up.
    pub fn window_lags(
        buffers: &Buffers,
        window_samples: i64,
        coarse_span: i64,
        step: i64,
        front_delay: i64,
    ) -> i64 {
        let wspan = window_samples + WINDOW_ROUNDING;
        (wspan + buffers.post_raw + front_delay - coarse_span).max(0) / step + 3
    }

    /// Coarse lags one block completes (`⌈block/step⌉`, ≤ `block/step + 1`).
    pub fn block_lags(step: i64, block: i64) -> i64 {
        block / step + 1
    }

    /// Coarse lags of a filtered region `[n0 − pre_raw, n1 + post_raw)`:
    /// `⌈a/step⌉ ..= ⌊(b − coarse_span)/step⌋`.
    pub fn filtered_lags(
        buffers: &Buffers,
        window_samples: i64,
        coarse_span: i64,
        step: i64,
    ) -> i64 {
        let len = window_samples + WINDOW_ROUNDING + buffers.pre_raw + buffers.post_raw;
        (len - coarse_span).max(0) / step + 1
    }

    /// Whether these margins hold what the stream needs for `buffers`
    /// (the derivations of [`StreamMargins`]'s fields): the pad at least
    /// `pre_raw + front_delay` and a whole number of lags; the raw buffer
    /// at least each of its two cases; the coarse buffer at least each of
    /// its three.
    pub fn fits(
        &self,
        buffers: &Buffers,
        window_samples: i64,
        coarse_span: i64,
        step: i64,
        block: i64,
        front_delay: i64,
    ) -> Result<(), Shortfall> {
        let need = |what: &'static str, needed: i64, have: i64| {
            if needed <= have {
                Ok(())
            } else {
                Err(Shortfall { what, needed, have })
            }
        };
        need(
            "pad before the first sample",
            buffers.pre_raw + front_delay,
            self.pad,
        )?;
        need("pad a whole number of lags", self.pad % step, 0)?;
        need(
            "raw buffer (window)",
            Self::window_case(buffers, window_samples, front_delay),
            self.cap_raw,
        )?;
        need(
            "raw buffer (coarse)",
            Self::coarse_case(coarse_span, step, block),
            self.cap_raw,
        )?;
        need(
            "coarse buffer (window)",
            Self::window_lags(buffers, window_samples, coarse_span, step, front_delay),
            self.cap_coarse,
        )?;
        need(
            "coarse buffer (block)",
            Self::block_lags(step, block),
            self.cap_coarse,
        )?;
        need(
            "coarse buffer (filtered region)",
            Self::filtered_lags(buffers, window_samples, coarse_span, step),
            self.cap_coarse,
        )
    }
}
