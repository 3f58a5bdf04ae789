//! One channel, one receive window: noise estimate, candidates, exact fit,
//! shape check, first accepted arrival.
//!
//! The chain, top to bottom ([`Decider::decide`], `docs/ranging.md`,
//! "Decision chain"):
//!
//! 1. **Noise** (`noise.rs`): the window's coarse noise mean (median of a
//!    subsample of its coarse outputs / ln 2: robust to the pulse, echoes
//!    and clicks, which occupy a few percent of the window) and the raw
//!    noise variance per sample (median over segments).
//! 2. **Candidates** (`candidates.rs`): local maxima of the coarse
//!    matched-filter power at least the mode's threshold above the noise
//!    mean, in time order (inside a track gate: only the gate's highest).
//! 3. **Hypotheses** (`hypotheses.rs`, `grid.rs`): each candidate is
//!    fitted as one path, then if needed as a direct path plus one
//!    overlapping echo (the joint integer grid, then refinement), and a
//!    strong pair the shape check rejects as a direct path plus two
//!    echoes (`Decider::third_path`). Noise and clicks are the hypotheses
//!    the rules reject.
//! 4. **Scores and rules** (`check.rs`, `rules.rs`, `scores.rs`): the fit
//!    must explain the samples down to the noise with silent guards, an
//!    amplitude constant over the pulse and its energy spread like a
//!    pulse's (not a click's); it must carry the coarse detection's energy
//!    and the mode's share of the threshold. Every threshold is a χ²
//!    quantile at a stated false-alarm probability or a physical bound
//!    (`rules.rs`).
//! 5. **First consistent arrival**: the first candidate in time that
//!    survives, inside the window (and its band) and not a late echo of
//!    the previous ping, unless an earlier onset of carrier energy
//!    (`earlier.rs`: a direct path nearly cancelled by its surface echo)
//!    passes the same fits: the direct path, even when an echo is
//!    stronger.
//!
//! Clipped samples stay in the fit (see `DecideScratch::load`); samples
//! far off the fit (impulsive noise) are left out of a refit.
//!
//! Types: [`DecideParams`] (fixed, from the configuration),
//! [`PulseParams`] (the pulse model in use, switched by
//! [`Decider::set_waveform`]), [`DecideScratch`] (the buffers, sized once:
//! [`Decider::decide`] never allocates), and per call [`Mode`] and `Call`.

mod candidates;
mod check;
mod earlier;
mod grid;
mod hypotheses;
mod noise;
mod rules;
mod scores;
mod scratch;
mod spans;

pub(crate) use rules::SHAPE_Z;
pub(crate) use spans::{Buffers, Spans, StreamMargins};

use self::rules::*;
use self::scratch::{orthonormal_trend, DecideScratch};
use super::coarse::Coarse;
use super::config::RangingConfig;
use super::fit::{wrap_pi, LsFit, PulseModel};
use super::onset::CarrierGroups;
use super::record::{ArrivalQuality, ChannelArrival};
use core::f64::consts::PI;

/// One receive window, in absolute samples.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Window {
    pub ping: u64,
    pub emission_s: f64,
    pub start_s: f64,
    pub end_s: f64,
    /// First raw sample in the window.
    pub n0: i64,
    /// One past the last raw sample in the window.
    pub n1: i64,
}

/// The band a second pass is restricted to: arrivals in `[lo_s, hi_s)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Band {
    pub lo_s: f64,
    pub hi_s: f64,
    /// Pointed to by the other channels (or their combined statistic): the
    /// lower `confirm_threshold_db` applies.
    pub confirm: bool,
}

/// A read-only view of a channel: raw samples and coarse outputs, each with
/// the absolute index of its first element.
pub(crate) struct View<'a> {
    pub raw: &'a [f32],
    pub raw_base: i64,
    pub coarse: &'a [f32],
    pub coarse_base: i64,
    /// The white noise level per sample over the variance per sample the
    /// raw samples show: 1 for the capture's samples; for the in-band
    /// front end's (`ranging::front_end`), 1 / the share of white noise
    /// it keeps, since it removes noise only below the pulse's band and
    /// the fits' amplitudes see the in-band level.
    pub white_noise_scale: f64,
}

impl View<'_> {
    #[inline]
    fn raw_at(&self, n: i64) -> f32 {
        let i = n - self.raw_base;
        if i >= 0 && (i as usize) < self.raw.len() {
            self.raw[i as usize]
        } else {
            0.0
        }
    }
    /// The raw samples `[start, start + len)` as one slice, when the view
    /// holds all of them (`raw_at` would read each of them as is).
    #[inline]
    fn raw_span(&self, start: i64, len: usize) -> Option<&[f32]> {
        let i = usize::try_from(start - self.raw_base).ok()?;
        self.raw.get(i..i.checked_add(len)?)
    }
    #[inline]
    pub(crate) fn coarse_at(&self, q: i64) -> f32 {
        let i = q - self.coarse_base;
        if i >= 0 && (i as usize) < self.coarse.len() {
            self.coarse[i as usize]
        } else {
            0.0
        }
    }
}

/// The fixed parameters of the decision, built once from the
/// configuration (the waveform-independent part; [`PulseParams`] holds
/// the pulse's).
#[derive(Debug)]
pub(crate) struct DecideParams {
    /// Samples per coarse lag.
    step: i64,
    /// Guard before a modelled path, samples.
    lead_g: i64,
    /// Guard after a modelled path, samples.
    trail_g: i64,
    /// `BURST_S` in samples, 2 ..= `BURST_RING`.
    burst_len: usize,
    /// Candidate threshold of a search (coarse power over its noise mean).
    thr_ratio: f64,
    /// Candidate threshold inside a band the other channels point to.
    confirm_ratio: f64,
    max_candidates: usize,
    clip: f32,
    outlier_k: f64,
    marginal_db: f32,
    two_path: bool,
    /// A strong pair the shape check rejects tries a third path
    /// (`Decider::third_path`); always on outside the tests, which turn
    /// it off to show what the pair alone decides.
    three_path: bool,
    /// Least SNR (linear, `A²/2σ²` of the direct path) of an accepted
    /// two-path fit.
    two_path_min_snr: f64,
    /// ... and of a weak pair (`weak_pair_min_snr_db`).
    weak_pair_min_snr: f64,
    echo_guard_s: f64,
    carrier_hz: f64,
    sound_speed: f64,
    /// Samples searched before an accepted arrival for an earlier onset.
    lookback: i64,
    /// Onset threshold: carrier-period group energy over the noise's
    /// χ²(2) mean (per unit σ², [`CarrierGroups`]).
    onset_ratio: f64,
    /// Carrier-period groups of the earlier-onset search.
    groups: CarrierGroups,
    /// Raw samples one coarse output reads.
    coarse_span: i64,
    /// The margins and buffer sizes of the waveform the decider was built
    /// for (`Spans::buffers`): a waveform switched to later must fit them.
    buffers: Buffers,
}

/// The pulse model in use and what is derived from it: built with the
/// decider, switched without allocating by [`Decider::set_waveform`].
#[derive(Debug)]
pub(crate) struct PulseParams {
    model: PulseModel,
    /// Pulse length, whole samples (ceil).
    ds: i64,
    /// Samples of the leading-edge score.
    lead_len: i64,
    /// Longest echo delay of the two-path model, samples.
    max_delta: i64,
    /// Exact template at integer offsets: value_at(i/fs, 0), value_at(i/fs, π/2).
    hu: Vec<f64>,
    hv: Vec<f64>,
    /// Coarse output of a unit-amplitude pulse at its own lag.
    unit_coarse: f64,
    /// Shape tolerance (share of the fitted pulse energy).
    tol: f64,
}

/// The per-channel decision logic: its fixed parameters, the pulse model
/// in use and its scratch (sized once; [`Decider::decide`] never
/// allocates). The mode of a decision is an argument ([`Mode`]), never
/// state of the decider.
#[derive(Debug)]
pub(crate) struct Decider {
    p: DecideParams,
    pulse: PulseParams,
    s: DecideScratch,
}

/// How a decision is made. It is an argument of every step of the
/// decision, never state of the decider.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Mode {
    /// A search of the window (or of a band the consistency check allows)
    /// at `threshold_db`.
    Search,
    /// A confirmation inside a band the other channels (or their combined
    /// statistic) point to, at `confirm_threshold_db`: single-path fits
    /// only, and what it finds is flagged `Marginal`.
    Confirm,
    /// A channel of the track gate's joint fix (`ranging::gate`): the one
    /// candidate is the coarse lag `lag` the joint detection puts its
    /// arrival on (taken as the lobe's top), at `ratio` (coarse power over
    /// its noise mean, linear); like a confirmation, single-path fits only,
    /// the fit must explain `ratio`, flagged `Marginal`.
    Gate { ratio: f64, lag: i64 },
}

impl Mode {
    /// Restricted to a band something else pointed to (not a search).
    fn pointed(self) -> bool {
        !matches!(self, Mode::Search)
    }
}

/// Why [`Decider::double_at`] accepted nothing.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum TwoPathMiss {
    /// The grid's best direct start was the first it searched: the start
    /// lies earlier (`start_bracketed`).
    StartEarlier,
    /// Fitted, and rejected by a rule (or nothing to fit).
    Rejected,
}

/// The per-call state of one decision (on the stack, never in the
/// decider): the window, the mode, its coarse lags `[qa, qb)`, the
/// candidate threshold (coarse power), the span arrivals may lie in and
/// the raw noise variance (NaN until a candidate needs it).
#[derive(Clone, Copy, Debug)]
struct Call {
    window: Window,
    mode: Mode,
    qa: i64,
    qb: i64,
    thr: f64,
    earliest_s: f64,
    end_s: f64,
    sigma2: f64,
}

impl Call {
    /// Rule "inside the window": an arrival in `[earliest_s, end_s)` (the
    /// window, or its band, after a late echo of the previous ping).
    fn admits(&self, arrival_s: f64) -> bool {
        arrival_s >= self.earliest_s && arrival_s < self.end_s
    }
}

/// A fitted candidate.
struct Accepted {
    tau: f64,
    fit: LsFit,
    clipped: bool,
    marginal: bool,
    /// The hypothesis it was fitted under.
    hypothesis: Hypothesis,
}

/// The two-path fit's reach before [`held_delta`], samples: the pulse's
/// drive length, or `max_echo_delay_fraction` of its support where that is
/// longer (a ringing pulse, whose tail an echo can overlap).
fn echo_delay_cap(config: &RangingConfig, model: &PulseModel) -> i64 {
    let of_support = config.detection.max_echo_delay_fraction * model.len_samples;
    let drive = config.waveform.duration_s * model.fs;
    (of_support.max(drive).floor() as i64).max(2)
}

/// The two-path fit's longest echo delay, samples: `cap`, held for a tone
/// to the longest at which the shape check rejects a keyed tone burst as
/// long as the pair ([`burst_safe_delay`]; a chirp keeps `cap`).
fn held_delta(config: &RangingConfig, model: &PulseModel, cap: i64) -> i64 {
    if !model.tone {
        return cap;
    }
    let tol = config.detection.shape_tolerance as f64;
    let safe = burst_safe_delay(&config.waveform, model.fs, tol, cap.max(0) as usize);
    (safe as i64).max(2)
}

impl Decider {
    pub fn new(config: &RangingConfig, coarse: &Coarse) -> Decider {
        let fs = config.sample_rate_hz;
        let d = &config.detection;
        let model = PulseModel::new(config.waveform, fs);
        let step = coarse.step() as i64;
        let ds = model.len_samples.ceil().max(1.0) as i64;
        let lead_g = ((d.lead_guard_s * fs).ceil() as i64).max(2);
        let trail_g = ((d.trail_guard_s * fs).ceil() as i64).max(2);
        let lead_len = ((d.leading_fit_s * fs).round() as i64).clamp(2, ds);
        let max_delta = held_delta(config, &model, echo_delay_cap(config, &model));
        let hu = (0..ds)
            .map(|i| config.waveform.value_at(i as f64 / fs, 0.0))
            .collect();
        let hv = (0..ds)
            .map(|i| config.waveform.value_at(i as f64 / fs, 0.5 * PI))
            .collect();
        let spans = Spans {
            ds,
            step,
            lead_g,
            trail_g,
            max_delta,
            coarse_span: coarse.span() as i64,
            lead_len,
        };
        let buffers = spans.buffers();
        debug_assert_eq!(spans.fits(&buffers), Ok(()));
        let region_cap = buffers.region_cap as usize;
        let model_omega = model.omega;
        let unit: Vec<f32> = (0..Decider::unit_len(coarse))
            .map(|i| config.waveform.value_at(i as f64 / fs, UNIT_PHASE_RAD) as f32)
            .collect();
        let unit_coarse = coarse.naive(&unit, 0, 0).max(POWER_FLOOR);
        Decider {
            p: DecideParams {
                step,
                lead_g,
                trail_g,
                burst_len: ((BURST_S * fs).ceil() as usize).clamp(2, BURST_RING),
                thr_ratio: 10f64.powf(d.threshold_db as f64 / 10.0),
                confirm_ratio: 10f64.powf(d.confirm_threshold_db as f64 / 10.0),
                max_candidates: d.max_candidates,
                clip: d.clip_level,
                outlier_k: d.outlier_sigmas as f64,
                marginal_db: d.marginal_snr_db,
                two_path: d.two_path,
                three_path: true,
                two_path_min_snr: two_path_min_snr(
                    d.two_path_min_snr_db,
                    config.waveform.duration_s * fs,
                ),
                weak_pair_min_snr: two_path_min_snr(
                    d.weak_pair_min_snr_db,
                    config.waveform.duration_s * fs,
                ),
                echo_guard_s: d.echo_guard_s,
                carrier_hz: config.waveform.carrier_hz,
                sound_speed: config.sound_speed.m_per_s(),
                lookback: (d.lookback_s * fs).round() as i64,
                onset_ratio: 10f64.powf(d.onset_threshold_db as f64 / 10.0),
                groups: CarrierGroups::new(config.waveform.carrier_hz, fs),
                coarse_span: coarse.span() as i64,
                buffers,
            },
            pulse: PulseParams {
                model,
                ds,
                lead_len,
                max_delta,
                hu,
                hv,
                unit_coarse,
                tol: d.shape_tolerance as f64,
            },
            s: DecideScratch {
                med: Vec::with_capacity(NOISE_SUBSAMPLE + NOISE_SUBSAMPLE_SLACK),
                seg: Vec::with_capacity(NOISE_SEGMENTS),
                y: Vec::with_capacity(region_cap),
                w: Vec::with_capacity(region_cap),
                // Carrier tables sin/cos(ω m) over any region, computed once.
                sn: (0..region_cap)
                    .map(|m| (model_omega * m as f64).sin())
                    .collect(),
                cn: (0..region_cap)
                    .map(|m| (model_omega * m as f64).cos())
                    .collect(),
                absy: Vec::with_capacity(region_cap),
                seg_basis: orthonormal_trend(SEGMENT_LEN),
                trend_tab: Vec::with_capacity(region_cap),
                trend_len: 0,
                unit_gram: crate::ranging::fit::UnitGram::new(0),
                clipped: 0,
                trace: Trace::default(),
                grid_sums: Vec::with_capacity(buffers.grid_cap as usize),
            },
        }
    }

    /// What the last decision did (its candidates, the rules that rejected
    /// fits, the hypothesis that decided).
    #[cfg(test)]
    pub fn trace(&self) -> &Trace {
        &self.s.trace
    }

    /// Samples of the unit pulse that calibrates the coarse amplitude
    /// (the scratch `set_waveform` needs).
    pub fn unit_len(coarse: &Coarse) -> usize {
        coarse.span() + UNIT_PAD_SAMPLES
    }

    /// Samples needed before a window's first sample (`Spans::pre_raw`).
    pub fn pre_raw(&self) -> i64 {
        self.p.buffers.pre_raw
    }

    /// Samples needed after a window's last sample (`Spans::post_raw`).
    pub fn post_raw(&self) -> i64 {
        self.p.buffers.post_raw
    }

    /// The margins and buffer sizes the decider was built with.
    pub fn buffers(&self) -> Buffers {
        self.p.buffers
    }

    /// Switches the pulse model to `config.waveform` (a learned envelope,
    /// `ranging::shape`) without allocating: the fit template, the pulse
    /// length and what is derived from it, the coarse response of a unit
    /// pulse (`unit` is scratch of at least [`Decider::unit_len`]), and the
    /// shape check's mismatch allowance. The buffers and margins stay those
    /// of the waveform the decider was built for, which must have the
    /// longest support; a longer one is ignored.
    pub fn set_waveform(&mut self, config: &RangingConfig, coarse: &Coarse, unit: &mut Vec<f32>) {
        let fs = config.sample_rate_hz;
        let d = &config.detection;
        let model = PulseModel::new(config.waveform, fs);
        let ds = model.len_samples.ceil().max(1.0) as i64;
        if ds as usize > self.pulse.hu.capacity() || Decider::unit_len(coarse) > unit.capacity() {
            return;
        }
        self.pulse.lead_len = ((d.leading_fit_s * fs).round() as i64).clamp(2, ds);
        self.pulse.max_delta = held_delta(config, &model, echo_delay_cap(config, &model));
        let wf = config.waveform;
        self.pulse.hu.clear();
        self.pulse
            .hu
            .extend((0..ds).map(|i| wf.value_at(i as f64 / fs, 0.0)));
        self.pulse.hv.clear();
        self.pulse
            .hv
            .extend((0..ds).map(|i| wf.value_at(i as f64 / fs, 0.5 * PI)));
        unit.clear();
        unit.extend(
            (0..Decider::unit_len(coarse))
                .map(|i| wf.value_at(i as f64 / fs, UNIT_PHASE_RAD) as f32),
        );
        self.pulse.unit_coarse = coarse.naive(unit, 0, 0).max(POWER_FLOOR);
        self.pulse.ds = ds;
        self.pulse.model = model;
        self.pulse.tol = d.shape_tolerance as f64;
        // A delay longer than the buffers were sized for (a pulse held
        // shorter there) is shortened to fit.
        while self.pulse.max_delta > 2 && self.spans().fits(&self.p.buffers).is_err() {
            self.pulse.max_delta -= 1;
        }
        debug_assert_eq!(self.spans().fits(&self.p.buffers), Ok(()));
    }

    /// The spans of the current pulse model (`set_waveform` may shorten
    /// them below those the buffers were sized for, never lengthen them).
    pub fn spans(&self) -> Spans {
        Spans {
            ds: self.pulse.ds,
            step: self.p.step,
            lead_g: self.p.lead_g,
            trail_g: self.p.trail_g,
            max_delta: self.pulse.max_delta,
            coarse_span: self.p.coarse_span,
            lead_len: self.pulse.lead_len,
        }
    }

    /// Coarse lags whose pulse start lies in the window: `[qa, qb)`.
    pub fn lag_range(&self, w: &Window) -> (i64, i64) {
        (
            w.n0.div_euclid(self.p.step) + (w.n0.rem_euclid(self.p.step) != 0) as i64,
            {
                let q = w.n1.div_euclid(self.p.step);
                q + (w.n1.rem_euclid(self.p.step) != 0) as i64
            },
        )
    }

    /// The candidate threshold (coarse power over its noise mean) of `mode`.
    fn ratio(&self, mode: Mode) -> f64 {
        match mode {
            Mode::Search => self.p.thr_ratio,
            Mode::Confirm => self.p.confirm_ratio,
            Mode::Gate { ratio, .. } => ratio,
        }
    }

    /// Decimation of the coarse outputs, samples per coarse lag.
    pub fn step(&self) -> i64 {
        self.p.step
    }

    /// Pulse length, whole samples.
    pub fn pulse_samples(&self) -> i64 {
        self.pulse.ds
    }

    /// The pulse energy over the noise variance per sample of an arrival
    /// with this SNR (dB): what its fit explains, in the units of the coarse
    /// power over its noise mean.
    pub fn evidence(&self, snr_db: f32) -> f64 {
        10f64.powf(snr_db as f64 / 10.0) * self.pulse.model.len_samples / 2.0
    }

    /// Decides the arrival of one channel in one window.
    ///
    /// `restrict`, when given, keeps only arrivals inside its band (the
    /// second passes of the cross-channel checks); a `confirm` band also
    /// lowers the candidate threshold to `confirm_threshold_db` and flags
    /// what it finds `Marginal`.
    pub fn decide(
        &mut self,
        v: &View,
        w: &Window,
        prev_arrival_s: Option<f64>,
        restrict: Option<Band>,
    ) -> Option<ChannelArrival> {
        let confirm = restrict.is_some_and(|b| b.confirm);
        let mode = if confirm { Mode::Confirm } else { Mode::Search };
        self.decide_mode(
            v,
            w,
            prev_arrival_s,
            restrict.map(|b| (b.lo_s, b.hi_s)),
            mode,
        )
    }

    /// Decides one channel of a track gate's joint fix: its candidate at
    /// coarse lag `lag`, its arrival inside `[lo_s, hi_s)`, at `ratio`
    /// (coarse power over its noise mean, linear; `ranging::gate`). What it
    /// finds is flagged `Marginal`.
    #[allow(clippy::too_many_arguments)]
    pub fn decide_gated(
        &mut self,
        v: &View,
        w: &Window,
        prev_arrival_s: Option<f64>,
        lo_s: f64,
        hi_s: f64,
        ratio: f64,
        lag: i64,
    ) -> Option<ChannelArrival> {
        let mode = Mode::Gate { ratio, lag };
        self.decide_mode(v, w, prev_arrival_s, Some((lo_s, hi_s)), mode)
    }

    fn decide_mode(
        &mut self,
        v: &View,
        w: &Window,
        prev_arrival_s: Option<f64>,
        restrict: Option<(f64, f64)>,
        mode: Mode,
    ) -> Option<ChannelArrival> {
        self.s.trace = Trace::default();
        let mut found = self.decide_inner(v, w, prev_arrival_s, restrict, mode);
        if mode.pointed() {
            if let Some(a) = found.as_mut() {
                if a.quality == ArrivalQuality::Good {
                    a.quality = ArrivalQuality::Marginal;
                }
            }
        }
        found
    }

    /// The chain: noise → candidates in time order → hypotheses (one
    /// path, direct + echo; noise and clicks rejected by the rules) → the
    /// first arrival inside `[earliest_s, end_s)`, or an earlier onset
    /// before it (a direct path its echo nearly cancels).
    fn decide_inner(
        &mut self,
        v: &View,
        w: &Window,
        prev_arrival_s: Option<f64>,
        restrict: Option<(f64, f64)>,
        mode: Mode,
    ) -> Option<ChannelArrival> {
        // 1. Noise, the threshold and the span arrivals may lie in.
        let mut call = self.open(v, w, prev_arrival_s, restrict, mode)?;
        let fs = self.pulse.model.fs;
        // 2. Candidates, in time order.
        let mut scan = self.scan(v, &call);
        while let Some(c) = self.next_candidate(v, &call, &mut scan) {
            self.s.trace.candidates += 1;
            let sigma2 = self.raw_noise_once(v, &mut call);
            if !sigma2.is_finite() {
                // Every noise segment clipped: no trustworthy shape check.
                self.s.trace.reject(Rule::NoiseClipped);
                return None;
            }
            // 3. Hypotheses and their scores: the candidate's fits.
            let a_coarse = (c.p as f64 / self.pulse.unit_coarse).sqrt();
            let top = match mode {
                Mode::Gate { .. } => c.cq,
                _ => self.lobe_top(v, c.q, c.p) * self.p.step,
            };
            if let Some(acc) = self.evaluate(v, c.cq, top, sigma2, a_coarse, mode) {
                // 4. The first consistent arrival.
                let arrival_s = acc.tau / fs;
                if call.admits(arrival_s) {
                    // A direct path nearly cancelled by its surface echo
                    // hardly shows in the matched filter: look just before
                    // the accepted arrival for an earlier onset.
                    let from = (call.earliest_s * fs).ceil().max((w.n0) as f64);
                    let onset = if mode.pointed() {
                        None
                    } else {
                        self.earlier_onset(v, acc.tau, from, sigma2, Some(acc.tau))
                    };
                    if let Some(e) = onset {
                        let es = e.tau / fs;
                        if es >= call.earliest_s && es < arrival_s {
                            self.s.trace.decided_by = Some(Hypothesis::EarlierOnset);
                            return Some(self.report(e, es, w, sigma2));
                        }
                    }
                    self.s.trace.decided_by = Some(acc.hypothesis);
                    return Some(self.report(acc, arrival_s, w, sigma2));
                }
                self.s.trace.reject(Rule::OutsideWindow);
            }
            scan.rejected(c.cq, self.spans().same_lobe());
        }
        // Restricted to a narrow band by the other channels: the band may
        // hold a direct path too cancelled by its echo for the matched
        // filter; look for an onset of carrier energy inside it.
        if let Some((lo, hi)) = restrict.filter(|_| !mode.pointed()) {
            let sigma2 = self.raw_noise_once(v, &mut call);
            if sigma2.is_finite() && hi > lo {
                let from = (call.earliest_s * fs).ceil();
                // (`earlier_onset` stops two groups before its `tau`.)
                let tau = call.end_s * fs + ONSET_STOP_GROUPS * self.p.groups.len() as f64;
                if let Some(e) = self.earlier_onset(v, tau, from, sigma2, None) {
                    let es = e.tau / fs;
                    if call.admits(es) {
                        self.s.trace.decided_by = Some(Hypothesis::BandOnset);
                        return Some(self.report(e, es, w, sigma2));
                    }
                }
            }
        }
        None
    }

    /// The per-call state of a decision of `w` (`None`: the window holds
    /// no coarse lag): its lags, the mode's candidate threshold over the
    /// window's coarse noise, and the span `[earliest_s, end_s)` an arrival
    /// may lie in (after a late echo of the previous ping, inside
    /// `restrict`).
    fn open(
        &mut self,
        v: &View,
        w: &Window,
        prev_arrival_s: Option<f64>,
        restrict: Option<(f64, f64)>,
        mode: Mode,
    ) -> Option<Call> {
        let (qa, qb) = self.lag_range(w);
        if qb <= qa {
            return None;
        }
        let noise = self.coarse_noise(v, qa, qb);
        let thr = noise * self.ratio(mode);
        let mut earliest_s = earliest_arrival_s(
            w.start_s,
            prev_arrival_s,
            self.pulse.model.wf.support_s(),
            self.p.echo_guard_s,
        );
        let mut end_s = w.end_s;
        if let Some((lo, hi)) = restrict {
            earliest_s = earliest_s.max(lo);
            end_s = end_s.min(hi);
        }
        Some(Call {
            window: *w,
            mode,
            qa,
            qb,
            thr,
            earliest_s,
            end_s,
            sigma2: f64::NAN,
        })
    }

    /// The raw-sample noise variance of `call`'s window, estimated the
    /// first time a candidate needs it.
    fn raw_noise_once(&mut self, v: &View, call: &mut Call) -> f64 {
        if call.sigma2.is_nan() {
            call.sigma2 = self.raw_noise(v, &call.window);
        }
        call.sigma2
    }

    fn report(&self, acc: Accepted, arrival_s: f64, w: &Window, sigma2: f64) -> ChannelArrival {
        let amp = acc.fit.amp[0];
        let snr_db = (10.0 * (amp * amp / (2.0 * sigma2)).log10()) as f32;
        let flight_s = arrival_s - w.emission_s;
        let cycles = self.p.carrier_hz * flight_s;
        let phase = wrap_pi(acc.fit.phase[0] - 2.0 * PI * (cycles - cycles.floor()));
        let quality = if acc.clipped {
            ArrivalQuality::Clipped
        } else if acc.marginal || snr_db < self.p.marginal_db {
            ArrivalQuality::Marginal
        } else {
            ArrivalQuality::Good
        };
        ChannelArrival {
            arrival_s,
            range_m: self.p.sound_speed * flight_s,
            snr_db,
            phase_rad: phase as f32,
            quality,
        }
    }
}

#[cfg(test)]
mod tests;

#[cfg(test)]
mod chain_tests;
