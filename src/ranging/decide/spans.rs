//! The sample spans the decision's fits read, and the margins and buffer
//! sizes built from them.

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
}

impl Spans {
    /// A candidate's fit region starts this far before its raw lag `cq`:
    /// the single-path lag is searched from `cq − 2·step`, the two-path
    /// grid's direct start from `cq − ds − 2·step` (an onset up to a pulse
    /// before the coarse peak), each fit with its lead guard, plus 2
    /// samples for the ±1-sample refinement and the rectangular tone's ±2
    /// span ... of which the guard takes `lead_g`.
    pub fn fit_before(&self) -> i64 {
        self.ds + 2 * self.step + self.lead_g + 2
    }

    /// ... and ends this far after it: the direct start up to `cq + ds +
    /// 2·step`, its echo up to `max_delta` later, the echo's pulse and
    /// trail guard, and 3 samples of refinement.
    pub fn fit_after(&self) -> i64 {
        2 * self.step + self.max_delta + 2 * self.ds + self.trail_g + 3
    }

    /// A candidate lag is tried while its pulse could start before the
    /// window's end: up to `ds + 2·step` past the window's last sample.
    pub fn late_candidate(&self) -> i64 {
        self.ds + 2 * self.step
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
        (self.late_candidate() + self.fit_after()).max(2 * self.step + self.coarse_span)
    }

    /// Longest region a fit loads (a candidate's).
    pub fn region_len(&self) -> i64 {
        self.fit_before() + self.fit_after()
    }
}
