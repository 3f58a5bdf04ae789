//! Learning the received pulse shape from the capture's own strong pings
//! (issue 8, item 1).
//!
//! Nobody knows a transducer's envelope exactly, and a template of the
//! wrong shape biases every arrival (a rectangle on a resonator's slow rise
//! is centimetres late). With [`PulseShape::Auto`] the core starts from
//! [`AUTO_INITIAL_ENVELOPE`], a smooth-edged template that does not snap
//! ranges to the sample grid, and fits the envelope family of
//! [`crate::waveform`] to its first strong detections:
//!
//! - a detection counts when it is not `Marginal` (one path, no onset
//!   search, no masking) and at least [`ESTIMATE_MIN_SNR_DB`] above the
//!   noise (saturated samples are left out of every member's fit, and
//!   a detection with more than half its stretch saturated is skipped);
//! - each family member `θ` on the grid [`cosine_grid_s`] (rectangle and
//!   raised-cosine edges, 0–0.3 ms) and [`RESONATOR_GRID_Q`] (Q 3–15) is
//!   fitted to the same fixed stretch of samples around the detection:
//!   delay (integer scan over ±[`SEARCH_S`], then the fit's own fractional
//!   refinement), complex amplitude and the fit's low-frequency nuisance by
//!   least squares, giving its one-path residual `RSS₁_θ`;
//! - **echo**: a close inverted surface echo (issue 8 item 2: the same
//!   waveform [`ECHO_DELAY_S`] = 0.05–0.6 ms behind, coefficient about
//!   −0.9) overlaps the 1 ms pulse and can pass the core's decision as one
//!   path; fitted with one path, every member is distorted by it and a
//!   wrong one wins (the realistic capture's 0.1 ms raised-cosine edges
//!   read as `resonator:3.68`, the shallow fixture's rectangle as
//!   `resonator:3`). So each member is also fitted as that physical model,
//!   a direct path plus a delayed copy of itself with its own complex
//!   amplitude (integer grid of direct start × echo delay by 4 × 4 Schur
//!   solves, [`two_path_grid`], then the fit's refinement of the direct and
//!   of the echo's delay), residual `RSS₂_θ`. A member is credited with
//!   `RSS_θ = min(RSS₁_θ, RSS₂_θ + x·σ̂²)`: the two-path fit only when it is
//!   better by more than the threshold `x` at which a detection with no
//!   echo passes the test with probability [`ECHO_FALSE_ALARM`] = 1e-3
//!   (`x = 2 ln(M/α)`, χ²₂ tail and a union bound over the scanned delays:
//!   [`echo_penalty`]; 22.8 at 40 kHz), with the noise variance `σ̂²` the
//!   detection's least two-path `RSS₂/dof` over the members. The penalty
//!   is paid, not only tested: a wrong member that needs an echo to mimic
//!   the true one (the extra freedom makes members less distinct) must beat
//!   the true member's one-path residual by `x·σ̂²`, where a hard switch to
//!   `RSS₂` would hand it the whole drop. With an echo every member pays
//!   the same penalty, so the comparison is that of the two-path fits;
//! - with white Gaussian noise of one variance the log-likelihood of the
//!   detections is `−Σ RSS_θ / 2σ²` once delays and amplitudes are
//!   maximised out (a profile likelihood), so the maximum-likelihood shape
//!   minimises the summed residual. Once the detections carry
//!   [`ESTIMATE_INFORMATION`] (or [`ESTIMATE_MAX_DETECTIONS`] were seen)
//!   the grid's best member is taken, refined by the vertex of
//!   the parabola through it and its two neighbours in its branch;
//! - from the next ping on, the fit uses it ([`RangingCore::shape`]
//!   reports what was found and from which ping).
//!
//! Cost: at most 3 detections per ping, each `(cosine + resonator grid +
//! initial template) × (scan + refinement)` least-squares solves over a
//! fixed-length region for one path, and per member one two-path grid
//! (`(2·search + 1) × echo delays` = 25 × 23 pairs at 40 kHz, 4 × 4 solves
//! on sums made once per start) and its refinement, all on buffers
//! allocated in `ShapeEstimator::new`; it runs where the core finishes a
//! window, so it does not depend on how the stream is chunked. Measured
//! (`cargo test --release --lib shape::tests::cost -- --ignored
//! --nocapture`): 2.7–3.3 ms per detection, 0.64–1.0 ms with one path
//! alone (mostly the two refinements, ≈ 50 two-path solves per member);
//! the realistic capture's 33 detections cost ≈ 0.1 s once, and its whole
//! `analyze` run is no slower (the learnt cosine decides faster than the
//! resonator learnt before). Firmware that knows its transducer gives
//! [`PulseShape::Given`] and the envelope in `RangingConfig::waveform`.
//!
//! [`RangingCore::shape`]: super::RangingCore::shape

use super::fit::{
    lag_products, lsq, refine, start_sums, trend, GridNuisance, LsFit, PulseModel, Region,
    StartSums, TREND_TERMS, TWO_PATH_BASIS,
};
use super::record::{ArrivalQuality, PingRecord, CHANNELS};
use crate::waveform::{Envelope, Waveform};
use core::f64::consts::PI;

/// How the core knows the received pulse's envelope.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PulseShape {
    /// `RangingConfig::waveform.envelope` is the received envelope.
    Given,
    /// Estimated from the capture (module doc); `waveform.envelope` is
    /// ignored.
    Auto,
}

/// The template [`PulseShape::Auto`] uses until it has an estimate: the
/// Q = 8 resonator (τ = 0.255 ms), in the middle of the family's rise
/// times, smooth (its residual is smooth in the delay: no snapping to the
/// sample grid). Measured (`examples/shape_report.rs matrix`): at 6 dB it
/// detects every member of the family; a cosine or rectangular template
/// loses 1–77 % of the slow resonators' pings at 20 dB.
pub const AUTO_INITIAL_ENVELOPE: Envelope = Envelope::Resonator { q: 8.0 };

/// Least SNR of a detection the estimate uses, dB: the core's own
/// `Marginal` limit, below which detections are too often noise.
pub const ESTIMATE_MIN_SNR_DB: f32 = 6.0;

/// Information the estimate waits for: the summed linear SNR
/// `Σ 10^(SNR/10)` of its detections (each detection's pulse energy over
/// the noise is proportional to it). `12 · 10^1.5` is twelve detections at
/// 15 dB (4 pings × 3 channels), or 95 at 6 dB: the shape's share of the
/// residual (a few % of the edge energy between neighbouring grid members)
/// then stands above the χ² scatter of the summed residual.
pub const ESTIMATE_INFORMATION: f64 = 12.0 * 31.622_776_601_683_793;

/// Most detections the estimate waits for (100 pings × 3 channels): it is
/// then taken with what it has, so a weak capture is not left on the
/// initial template for ever.
pub const ESTIMATE_MAX_DETECTIONS: usize = 300;

/// Delay search around the detected arrival, s: covers the bias of the
/// initial template on the family's slowest member (≈ τ = 0.48 ms / 2).
pub const SEARCH_S: f64 = 0.3e-3;

/// Samples modelled as silence before the earliest start and after the
/// longest support, s (the core's own lead guard).
const GUARD_S: f64 = 0.2e-3;

/// Echo delays the two-path model scans, s: the overlapping surface echo
/// issue 8 states (item 2: "arriving 0.05–0.6 ms after the direct path";
/// the decider's two-path model starts at the same 0.05 ms). Closer, two
/// near-equal paths of opposite sign cancel into the pulse's derivative,
/// which is a different shape, not an echo the model need cover.
pub const ECHO_DELAY_S: (f64, f64) = (5e-5, 6e-4);

/// False-alarm probability of the echo test: the chance that a detection
/// of the true member with no echo is credited with the two-path model
/// (module doc, "Echo").
pub const ECHO_FALSE_ALARM: f64 = 1e-3;

/// Sub-sample positions per sample at which the echo's fractional delay
/// is effectively tried (the fit's refinement grid spacing is a quarter
/// sample): counted as separate tests in [`echo_penalty`].
const ECHO_TESTS_PER_SAMPLE: f64 = 4.0;

/// Raised-cosine edge lengths of the grid, s (0: the rectangle).
pub const COSINE_GRID_S: [f64; 9] = [
    0.0, 25e-6, 50e-6, 75e-6, 100e-6, 150e-6, 200e-6, 250e-6, 300e-6,
];
/// Resonator quality factors of the grid.
pub const RESONATOR_GRID_Q: [f64; 9] = [3.0, 4.0, 5.0, 6.0, 7.5, 9.0, 10.5, 12.5, 15.0];

/// The grid's raised-cosine edges that fit a pulse of `duration_s` (at most
/// half of it), s.
pub fn cosine_grid_s(duration_s: f64) -> impl Iterator<Item = f64> {
    COSINE_GRID_S
        .into_iter()
        .filter(move |&r| r <= 0.5 * duration_s)
}

const N_COS: usize = COSINE_GRID_S.len();
const N_RES: usize = RESONATOR_GRID_Q.len();
const N_CAND: usize = N_COS + N_RES;

/// What the estimate found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShapeEstimate {
    /// The envelope used from `from_ping` on.
    pub envelope: Envelope,
    /// Detections it was fitted to.
    pub detections: usize,
    /// First ping decided with it.
    pub from_ping: u64,
    /// Its summed residual over that of the initial template on the same
    /// samples, both credited alike (one path or two paths plus the echo's
    /// penalty, module doc; ≤ 1: how much better it explains them).
    pub residual_ratio: f64,
}

/// The estimator's state and scratch (sized once).
#[derive(Debug)]
pub(crate) struct ShapeEstimator {
    fs: f64,
    models: Vec<PulseModel>,
    /// Grid members usable with this pulse length (a ramp longer than half
    /// the pulse is not).
    usable: [bool; N_CAND],
    initial: PulseModel,
    /// The members' and (last) the initial template's sampled templates.
    templates: Vec<Template>,
    grid: GridScratch,
    rss: [f64; N_CAND],
    rss_initial: f64,
    used: usize,
    info: f64,
    search: i64,
    lead: i64,
    /// Echo delays scanned, samples: integer scan `echo.0..=echo.1`,
    /// refined within `echo_span` (fractional).
    echo: (i64, i64),
    echo_span: (f64, f64),
    /// [`echo_penalty`] at this rate.
    penalty: f64,
    len: usize,
    clip: f32,
    y: Vec<f64>,
    w: Vec<f64>,
    sn: Vec<f64>,
    cn: Vec<f64>,
    trend_tab: Vec<[f64; TREND_TERMS]>,
    result: Option<ShapeEstimate>,
}

impl ShapeEstimator {
    /// For pulses like `waveform` (its envelope ignored) at `fs`.
    pub fn new(waveform: &Waveform, fs: f64, clip: f32) -> ShapeEstimator {
        let mut models = Vec::with_capacity(N_CAND);
        let mut usable = [false; N_CAND];
        for (i, &r) in COSINE_GRID_S.iter().enumerate() {
            usable[i] = r <= 0.5 * waveform.duration_s;
            let env = if r > 0.0 {
                Envelope::Tapered {
                    ramp_s: r.min(0.5 * waveform.duration_s),
                }
            } else {
                Envelope::Rectangular
            };
            models.push(PulseModel::new(waveform.with_envelope(env), fs));
        }
        for (i, &q) in RESONATOR_GRID_Q.iter().enumerate() {
            usable[N_COS + i] = true;
            models.push(PulseModel::new(
                waveform.with_envelope(Envelope::Resonator { q }),
                fs,
            ));
        }
        let longest = models.iter().map(|m| m.len_samples).fold(0.0, f64::max);
        let search = (SEARCH_S * fs).ceil() as i64;
        let lead = (GUARD_S * fs).ceil() as i64;
        let len = (2 * (search + lead) + longest.ceil() as i64 + 2) as usize;
        let omega = 2.0 * PI * waveform.carrier_hz / fs;
        let echo_span = (ECHO_DELAY_S.0 * fs, ECHO_DELAY_S.1 * fs);
        // A delay a rounding error off a whole sample counts as that sample.
        let echo = (
            ((echo_span.0 - 1e-9).ceil() as i64).max(1),
            (echo_span.1 + 1e-9).floor() as i64,
        );
        let initial = PulseModel::new(waveform.with_envelope(AUTO_INITIAL_ENVELOPE), fs);
        let templates: Vec<Template> = models
            .iter()
            .chain(core::iter::once(&initial))
            .map(Template::new)
            .collect();
        let ds_max = templates.iter().map(|t| t.hu.len()).max().unwrap_or(0);
        let lags = (echo.1 - echo.0 + 1).max(0) as usize;
        let grid = GridScratch {
            starts: Vec::with_capacity((2 * search + 1 + echo.1.max(0)) as usize),
            lags: Vec::with_capacity(lags * (ds_max + 1)),
        };
        ShapeEstimator {
            fs,
            models,
            usable,
            initial,
            templates,
            grid,
            rss: [0.0; N_CAND],
            rss_initial: 0.0,
            used: 0,
            info: 0.0,
            search,
            lead,
            echo,
            echo_span,
            penalty: echo_penalty(echo_span.1 - echo_span.0),
            len,
            clip,
            y: vec![0.0; len],
            w: vec![1.0; len],
            sn: (0..len).map(|m| (omega * m as f64).sin()).collect(),
            cn: (0..len).map(|m| (omega * m as f64).cos()).collect(),
            trend_tab: (0..len).map(|m| trend(m, len)).collect(),
            result: None,
        }
    }

    /// The grid member with the longest support: what the core's buffers
    /// and margins are sized for (a refined estimate stays inside the grid's
    /// span, so never longer).
    pub fn longest(&self) -> Waveform {
        self.models
            .iter()
            .map(|m| m.wf)
            .fold(self.initial.wf, |a, b| {
                if b.support_s() > a.support_s() {
                    b
                } else {
                    a
                }
            })
    }

    /// The template used until the estimate is complete.
    pub fn initial(&self) -> Waveform {
        self.initial.wf
    }

    /// The shape check's mismatch allowance while the initial template is
    /// in use: the largest fraction of a noiseless family member's energy
    /// that the initial template leaves unexplained (best delay, amplitude
    /// and phase; over the grid, two sub-sample offsets and two phases),
    /// plus half of it for the noise-free fit's optimism. Without it, the
    /// shape check rejects the very pings the estimate learns from.
    pub fn learning_tolerance(&self) -> f64 {
        let len = self.len;
        let mut y = vec![0.0; len];
        let w = vec![1.0; len];
        let mut worst = 0.0f64;
        for (i, m) in self.models.iter().enumerate() {
            if !self.usable[i] {
                continue;
            }
            for (off, phi) in [(0.0, 0.3), (0.5, 1.9)] {
                let start = (self.search + self.lead) as f64 + off;
                for (n, v) in y.iter_mut().enumerate() {
                    *v = m.wf.value_at((n as f64 - start) / self.fs, phi);
                }
                let energy: f64 = y.iter().map(|v| v * v).sum();
                let reg = Region::new(&y, &w, 0.0, &self.sn, &self.cn).with_trend(&self.trend_tab);
                let rss = best_rss(&self.initial, &reg, start, self.search);
                worst = worst.max(rss / energy.max(1e-300));
            }
        }
        (1.5 * worst).min(1.0)
    }

    /// What was found, once found.
    pub fn result(&self) -> Option<ShapeEstimate> {
        self.result
    }

    /// The estimate from the detections seen so far, without waiting for
    /// [`ESTIMATE_INFORMATION`] (`None` before the first detection); its
    /// `from_ping` is `next_ping`. For a caller at the end of a capture.
    pub fn estimate_now(&self, next_ping: u64) -> Option<ShapeEstimate> {
        if let Some(r) = self.result {
            return Some(r);
        }
        if self.used == 0 {
            return None;
        }
        let best = self.best();
        Some(ShapeEstimate {
            envelope: self.refined(best),
            detections: self.used,
            from_ping: next_ping,
            residual_ratio: self.rss[best] / self.rss_initial.max(1e-300),
        })
    }

    /// The grid member of least summed residual.
    fn best(&self) -> usize {
        (0..N_CAND)
            .filter(|&i| self.usable[i])
            .map(|i| (i, self.rss[i]))
            .fold((0, f64::INFINITY), |b, c| if c.1 < b.1 { c } else { b })
            .0
    }

    /// Back to no estimate.
    pub fn reset(&mut self) {
        self.rss = [0.0; N_CAND];
        self.rss_initial = 0.0;
        self.used = 0;
        self.info = 0.0;
        self.result = None;
    }

    /// Uses the strong detections of `rec` (raw samples `raws[ch]` starting
    /// at absolute sample `raw_base[ch]`). Returns the estimated waveform
    /// the first time the estimate is complete.
    pub fn observe(
        &mut self,
        rec: &PingRecord,
        raws: [(&[f32], i64); CHANNELS],
    ) -> Option<Waveform> {
        if self.result.is_some() {
            return None;
        }
        for (ch, &(raw, base)) in raws.iter().enumerate() {
            let Some(a) = rec.channels[ch] else { continue };
            // A `Marginal` arrival needed the echo model, the onset search
            // or impulse masking: an overlapping echo distorts its apparent
            // shape (learnt from them, the overhead fixture's cancelling
            // echo read as 0.3 ms edges).
            if a.quality == ArrivalQuality::Marginal
                || a.snr_db.is_nan()
                || a.snr_db < ESTIMATE_MIN_SNR_DB
            {
                continue;
            }
            let start = a.arrival_s * self.fs;
            if !start.is_finite() {
                continue;
            }
            let n0 = start.floor() as i64 - self.search - self.lead;
            let i0 = n0 - base;
            if i0 < 0 || i0 as usize + self.len > raw.len() {
                continue;
            }
            let slice = &raw[i0 as usize..i0 as usize + self.len];
            // Saturated samples are left out of every member's fit alike
            // (the comparison stays on the same samples): a clipped
            // capture's edges still tell its shape.
            for ((y, w), &x) in self.y.iter_mut().zip(self.w.iter_mut()).zip(slice) {
                *y = x as f64;
                *w = if x.abs() >= self.clip { 0.0 } else { 1.0 };
            }
            if self.w.iter().sum::<f64>() < 0.5 * self.len as f64 {
                continue;
            }
            let mut reg =
                Region::new(&self.y, &self.w, 0.0, &self.sn, &self.cn).with_trend(&self.trend_tab);
            reg.n0 = n0;
            // Each member's (and the initial template's, last) one-path and
            // two-path residuals; the noise variance from the best
            // two-path fit; each credited with the better of one path and
            // two paths plus the echo's penalty (module doc, "Echo").
            let mut one = [f64::INFINITY; N_CAND + 1];
            let mut two = [f64::INFINITY; N_CAND + 1];
            let mut sigma2 = f64::INFINITY;
            for i in 0..=N_CAND {
                let model = if i < N_CAND {
                    if !self.usable[i] {
                        continue;
                    }
                    &self.models[i]
                } else {
                    &self.initial
                };
                one[i] = best_rss(model, &reg, start, self.search);
                let tpl = &self.templates[i];
                let f = best_two_path(
                    model,
                    tpl,
                    &reg,
                    &self.trend_tab,
                    &mut self.grid,
                    start,
                    self.search,
                    self.echo,
                    self.echo_span,
                );
                two[i] = f.rss;
                if f.rss.is_finite() {
                    sigma2 = sigma2.min(f.rss / f.dof);
                }
            }
            let pen = if sigma2.is_finite() {
                self.penalty * sigma2
            } else {
                f64::INFINITY
            };
            for i in 0..N_CAND {
                if self.usable[i] {
                    self.rss[i] += one[i].min(two[i] + pen);
                }
            }
            self.rss_initial += one[N_CAND].min(two[N_CAND] + pen);
            self.used += 1;
            self.info += 10f64.powf(f64::from(a.snr_db.min(40.0)) / 10.0);
        }
        if self.used == 0
            || (self.info < ESTIMATE_INFORMATION && self.used < ESTIMATE_MAX_DETECTIONS)
        {
            return None;
        }
        let best = self.best();
        let envelope = self.refined(best);
        let wf = self.models[best].wf.with_envelope(envelope);
        self.result = Some(ShapeEstimate {
            envelope,
            detections: self.used,
            from_ping: rec.ping + 1,
            residual_ratio: self.rss[best] / self.rss_initial.max(1e-300),
        });
        Some(wf)
    }

    /// The vertex of the parabola through grid member `i` and its
    /// neighbours in its branch, inside their span; the member itself at a
    /// branch end.
    fn refined(&self, i: usize) -> Envelope {
        let (lo, hi, p): (usize, usize, &[f64]) = if i < N_COS {
            (0, N_COS, &COSINE_GRID_S)
        } else {
            (N_COS, N_CAND, &RESONATOR_GRID_Q)
        };
        let k = i - lo;
        let member = self.models[i].wf.envelope;
        if i == lo || i + 1 >= hi || !self.usable[i + 1] {
            return member;
        }
        let (x0, x1, x2) = (p[k - 1], p[k], p[k + 1]);
        let (y0, y1, y2) = (self.rss[i - 1], self.rss[i], self.rss[i + 1]);
        // Lagrange parabola through three points: vertex where its
        // derivative vanishes.
        let d0 = (y1 - y0) / (x1 - x0);
        let d1 = (y2 - y1) / (x2 - x1);
        let curv = (d1 - d0) / (x2 - x0);
        if curv.is_nan() || curv <= 0.0 {
            return member;
        }
        let x = (0.5 * (x0 + x1) - d0 / (2.0 * curv)).clamp(x0, x2);
        match member {
            Envelope::Resonator { .. } => Envelope::Resonator { q: x },
            _ if x <= 0.0 => Envelope::Rectangular,
            _ => Envelope::Tapered { ramp_s: x },
        }
    }
}

/// Least residual of one path of `model` starting within `±search`
/// samples of `start` (absolute, fractional): integer scan, then the fit's
/// refinement within a sample of the best.
fn best_rss(model: &PulseModel, reg: &Region, start: f64, search: i64) -> f64 {
    let c = start.round();
    let mut best = (c, f64::INFINITY);
    for d in -search..=search {
        let t = c + d as f64;
        let f = lsq(model, reg, &[t], true);
        if f.rss < best.1 {
            best = (t, f.rss);
        }
    }
    let (_, f) = refine(model, reg, [best.0, 0.0], 1, 0, best.0 - 1.0, best.0 + 1.0);
    f.rss.min(best.1)
}

/// The echo's penalty in units of the noise variance: the two-path
/// model's residual drop over one path, `ΔRSS/σ²`, that a detection with
/// no echo exceeds with probability [`ECHO_FALSE_ALARM`]. At one fixed echo
/// delay the model adds the echo's complex amplitude, two linear
/// parameters, so under no echo `ΔRSS/σ²` is χ² with 2 degrees of freedom,
/// whose tail is exactly `P(χ²₂ > x) = e^(−x/2)`. The delay is scanned over
/// `span` samples, tried at [`ECHO_TESTS_PER_SAMPLE`] positions per sample:
/// by the union bound over those `M = 4·span + 1` tests,
/// `P(max > x) ≤ M e^(−x/2)`, so `x = 2 ln(M/α)` (22.8 at 40 kHz for
/// 0.05–0.6 ms, `M` = 89; conservative, since neighbouring delays' tests
/// share all but a sliver of the pulse). `σ²` is estimated from the
/// detection's best two-path residual over its `≈ 180` degrees of freedom
/// (relative spread ≈ 10 %, ignored: the statistic is then an F ratio close
/// to the χ²).
fn echo_penalty(span: f64) -> f64 {
    let tests = ECHO_TESTS_PER_SAMPLE * span.max(0.0) + 1.0;
    2.0 * (tests / ECHO_FALSE_ALARM).ln()
}

/// The best fit of `model` as a direct path starting within `±search`
/// samples of `start` plus a delayed copy with its own complex amplitude,
/// `echo` whole samples behind (integer scan of both delays), then the
/// fit's refinement of the direct delay with the echo held and of the
/// echo's delay (within `span`) with the direct path held.
#[allow(clippy::too_many_arguments)]
fn best_two_path(
    model: &PulseModel,
    tpl: &Template,
    reg: &Region,
    trend_tab: &[[f64; TREND_TERMS]],
    scratch: &mut GridScratch,
    start: f64,
    search: i64,
    echo: (i64, i64),
    span: (f64, f64),
) -> LsFit {
    let c = start.round() as i64;
    let (lo1, hi1) = (c - search - reg.n0, c + search - reg.n0);
    let (r1, d, rss) = two_path_grid(tpl, reg.y, reg.w, trend_tab, lo1, hi1, echo, scratch);
    if !rss.is_finite() {
        return LsFit::FAILED;
    }
    let t = (reg.n0 + r1) as f64;
    let e = t + d as f64;
    let mut f = lsq(model, reg, &[t, e], true);
    // Both refinements keep the echo's delay inside `span`.
    let lo = (t - 1.0).max(e - span.1);
    let hi = (t + 1.0).min(e - span.0);
    let mut t = t;
    if lo < hi {
        let (t2, f2) = refine(model, reg, [t, e], 2, 0, lo, hi);
        if f2.rss < f.rss {
            (t, f) = (t2, f2);
        }
    }
    let lo = (e - 1.0).max(t + span.0);
    let hi = (e + 1.0).min(t + span.1);
    if lo < hi {
        let (_, f3) = refine(model, reg, [t, e], 2, 1, lo, hi);
        if f3.rss < f.rss {
            f = f3;
        }
    }
    f
}

/// One member's sampled template at integer starts:
/// `value_at(i/fs, 0)` and `value_at(i/fs, π/2)`, `i < ⌈len⌉` (the plane
/// `fit::lsq`'s tone basis spans, so the same residuals).
#[derive(Debug)]
struct Template {
    hu: Vec<f64>,
    hv: Vec<f64>,
}

impl Template {
    fn new(model: &PulseModel) -> Template {
        let ds = model.len_samples.ceil().max(1.0) as usize;
        let at = |i: usize, phi: f64| model.wf.value_at(i as f64 / model.fs, phi);
        Template {
            hu: (0..ds).map(|i| at(i, 0.0)).collect(),
            hv: (0..ds).map(|i| at(i, 0.5 * PI)).collect(),
        }
    }
}

/// The two-path grid's scratch: each integer start's projected sums, and
/// the template's cross sums per echo delay and overlap end.
#[derive(Debug)]
struct GridScratch {
    starts: Vec<StartSums>,
    /// `lags[k·(ds + 1) + e]`: `[Σu_i u_{i−d}, Σu_i v_{i−d}, Σv_i u_{i−d},
    /// Σv_i v_{i−d}]` over `d ≤ i < e` for the `k`-th echo delay `d`.
    lags: Vec<[f64; 4]>,
}

/// The best integer pair of the two-path model on the region: the direct
/// path at region-relative start `r1 ∈ [lo1, hi1]`, the echo at `r1 + d`,
/// `d ∈ [echo.0, echo.1]`, each with its own complex amplitude, plus the
/// region's nuisance; `(r1, d, rss)` (`rss = ∞` if none solves). One 4 × 4
/// solve per pair on the Schur complement of the nuisance block
/// (`fit::GridNuisance`, the decider's joint grid's algebra): each start's
/// sums are made and projected once, each pair's cross sums come from a
/// table of the template's lag products (weights all 1) or are summed
/// over the overlap.
#[allow(clippy::too_many_arguments)]
fn two_path_grid(
    tpl: &Template,
    y: &[f64],
    w: &[f64],
    trend_tab: &[[f64; TREND_TERMS]],
    lo1: i64,
    hi1: i64,
    echo: (i64, i64),
    s: &mut GridScratch,
) -> (i64, i64, f64) {
    const FAIL: (i64, i64, f64) = (0, 0, f64::INFINITY);
    let len = y.len();
    let ds = tpl.hu.len();
    let (hu, hv) = (&tpl.hu[..], &tpl.hv[..]);
    let hi_r = hi1 + echo.1;
    if lo1 < 0 || hi1 < lo1 || echo.0 < 1 || (hi_r - lo1 + 1) as usize > s.starts.capacity() {
        return FAIL;
    }
    let trend_at = |m: usize| trend_tab[m];
    let (nuisance, wsum) = GridNuisance::of_samples(y, w, &trend_at, None);
    let Some(mut nuisance) = nuisance else {
        return FAIL;
    };
    if wsum < (TWO_PATH_BASIS + 1) as f64 {
        return FAIL;
    }
    s.starts.clear();
    for r in lo1..=hi_r {
        let mut p = start_sums(hu, hv, ds, y, w, &trend_at, r as usize);
        nuisance.project(&mut p);
        s.starts.push(p);
    }
    let unit = w.iter().all(|&x| x == 1.0);
    let lags = (echo.1 - echo.0 + 1) as usize;
    let row_len = ds + 1;
    let tabulated = unit && lags * row_len <= s.lags.capacity();
    if tabulated {
        s.lags.clear();
        for k in 0..lags {
            let d = echo.0 as usize + k;
            let mut acc = [0.0f64; 4];
            for e in 0..=ds {
                if e > d {
                    let (i, j) = (e - 1, e - 1 - d);
                    acc[0] += hu[i] * hu[j];
                    acc[1] += hu[i] * hv[j];
                    acc[2] += hv[i] * hu[j];
                    acc[3] += hv[i] * hv[j];
                }
                s.lags.push(acc);
            }
        }
    }
    let lag_tab = &s.lags;
    let cross = |r1: usize, d: usize| -> [f64; 4] {
        let end = ds.min(len - r1);
        if tabulated {
            return lag_tab[(d - echo.0 as usize) * row_len + end];
        }
        if d >= end {
            return [0.0; 4];
        }
        lag_products(
            Some(&w[r1 + d..r1 + end]),
            &hu[d..end],
            &hv[d..end],
            &hu[..end - d],
            &hv[..end - d],
        )
    };
    let mut best = FAIL;
    for r1 in lo1..=hi1 {
        let p1 = s.starts[(r1 - lo1) as usize];
        let Some(row) = nuisance.row(&p1) else {
            continue;
        };
        for d in echo.0..=echo.1 {
            let r2 = r1 + d;
            if r2 as usize >= len {
                break;
            }
            let p2 = s.starts[(r2 - lo1) as usize];
            if let Some((rss, _)) =
                nuisance.pair_in_row(&row, &p1, &p2, cross(r1 as usize, d as usize))
            {
                if rss < best.2 {
                    best = (r1, d, rss);
                }
            }
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ranging::record::ChannelArrival;
    use crate::rng::Rng;

    /// Four pings of 20 dB detections of `truth` on three channels (the
    /// initial template's detection a few samples off the start), each
    /// with an inverted echo ×−0.9 drawn 0.1–0.3 ms behind if `echo`,
    /// observed by a fresh estimator from seed `seed`: the estimate (if
    /// one was taken) and the estimator's result.
    fn learn(truth: Envelope, seed: u64, echo: bool) -> (Option<Envelope>, Option<ShapeEstimate>) {
        let base = Waveform::default();
        let fs = 40_000.0;
        let wf = base.with_envelope(truth);
        let mut est = ShapeEstimator::new(&base, fs, 0.9999);
        let mut rng = Rng::new(seed);
        let sigma = 0.01;
        let amp = sigma * (2.0 * 100.0f64).sqrt();
        let mut got = None;
        for ping in 0..4u64 {
            let mut raws = [[0.0f32; 600]; CHANNELS];
            let mut rec = PingRecord {
                ping,
                emission_s: 0.0,
                channels: [None; CHANNELS],
            };
            for (ch, raw) in raws.iter_mut().enumerate() {
                let tau = 150.0 + rng.uniform_in(0.0, 1.0) + ch as f64;
                let d = if echo {
                    rng.uniform_in(100e-6, 300e-6) * fs
                } else {
                    0.0
                };
                let phi = rng.uniform_in(0.0, 2.0 * PI);
                for (n, x) in raw.iter_mut().enumerate() {
                    let mut v = wf.value_at((n as f64 - tau) / fs, phi);
                    if echo {
                        v -= 0.9 * wf.value_at((n as f64 - tau - d) / fs, phi);
                    }
                    *x = (amp * v + sigma * rng.gaussian()) as f32;
                }
                rec.channels[ch] = Some(ChannelArrival {
                    // The initial template's detection: a few samples off.
                    arrival_s: (tau + 3.0) / fs,
                    range_m: 0.0,
                    snr_db: 20.0,
                    phase_rad: 0.0,
                    quality: ArrivalQuality::Good,
                });
            }
            let views = [0, 1, 2].map(|c| (&raws[c][..], 0i64));
            if let Some(w) = est.observe(&rec, views) {
                got = Some(w.envelope);
            }
        }
        (got, est.result())
    }

    /// Four pings of clean 20 dB detections of each true shape: the estimate
    /// lands on (or next to) it.
    #[test]
    fn recovers_the_family_member_from_clean_detections() {
        for truth in [
            Envelope::Rectangular,
            Envelope::Tapered { ramp_s: 50e-6 },
            Envelope::Tapered { ramp_s: 250e-6 },
            Envelope::Resonator { q: 3.5 },
            Envelope::Resonator { q: 8.0 },
            Envelope::Resonator { q: 14.0 },
        ] {
            let (got, r) = learn(truth, 7, false);
            let got = got.expect("an estimate after 6 detections");
            let r = r.unwrap();
            // 100 (20 dB) per detection: 379 is reached after 2 pings.
            assert_eq!((r.detections, r.from_ping), (6, 2));
            assert_near(truth, got, "");
        }
    }

    /// The estimate is `truth` within the grid's spacing: raised-cosine
    /// edges within 25 µs, Q within 20 % (its grid steps are 13–33 %).
    fn assert_near(truth: Envelope, got: Envelope, what: &str) {
        match (truth, got) {
            (Envelope::Rectangular, Envelope::Rectangular) => {}
            (Envelope::Rectangular, Envelope::Tapered { ramp_s }) => {
                assert!(ramp_s < 25e-6, "{what}{truth} → {got}")
            }
            (Envelope::Tapered { ramp_s: a }, Envelope::Tapered { ramp_s: b }) => {
                assert!((a - b).abs() <= 25e-6, "{what}{truth} → {got}")
            }
            (Envelope::Resonator { q: a }, Envelope::Resonator { q: b }) => {
                assert!((a - b).abs() <= 0.2 * a, "{what}{truth} → {got}")
            }
            _ => panic!("{what}{truth} → {got}"),
        }
    }

    /// 20 dB detections, each with an inverted surface echo (×−0.9,
    /// 0.1–0.3 ms behind, inside the 1 ms pulse) that the core passed as one
    /// path, three seeds: the estimate is still the true member, within the
    /// clean test's tolerances ([`assert_near`]; 0.1 ms raised-cosine edges
    /// first, then the clean test's family). The one-path estimator fails
    /// at the first: cosine:0.1 → resonator:3.92 (seed 7).
    #[test]
    fn learns_the_shape_under_a_close_inverted_echo() {
        let truths = [
            Envelope::Tapered { ramp_s: 100e-6 },
            Envelope::Rectangular,
            Envelope::Tapered { ramp_s: 50e-6 },
            Envelope::Tapered { ramp_s: 250e-6 },
            Envelope::Resonator { q: 3.5 },
            Envelope::Resonator { q: 8.0 },
            Envelope::Resonator { q: 14.0 },
        ];
        for (truth, seed) in truths.into_iter().flat_map(|t| [7, 8, 9].map(|s| (t, s))) {
            let (got, _) = learn(truth, seed, true);
            let got = got.expect("an estimate after 6 detections");
            assert_near(truth, got, &format!("seed {seed}: "));
        }
    }

    /// The estimator's cost per detection (one ping of three 10 dB
    /// detections of 0.1 ms edges, observed 20 times from a reset), printed:
    /// `cargo test --release --lib shape::tests::cost -- --ignored
    /// --nocapture` (a measurement, not a check: timing depends on the
    /// machine).
    #[test]
    #[ignore]
    fn cost_per_detection() {
        let base = Waveform::default();
        let fs = 40_000.0;
        let wf = base.with_envelope(Envelope::Tapered { ramp_s: 100e-6 });
        let mut est = ShapeEstimator::new(&base, fs, 0.9999);
        let mut rng = Rng::new(1);
        let sigma = 0.01;
        let amp = sigma * (2.0 * 10.0f64).sqrt();
        let mut raws = [[0.0f32; 600]; CHANNELS];
        let mut rec = PingRecord {
            ping: 0,
            emission_s: 0.0,
            channels: [None; CHANNELS],
        };
        for (ch, raw) in raws.iter_mut().enumerate() {
            let tau = 150.3 + ch as f64;
            for (n, x) in raw.iter_mut().enumerate() {
                *x =
                    (amp * wf.value_at((n as f64 - tau) / fs, 0.4) + sigma * rng.gaussian()) as f32;
            }
            rec.channels[ch] = Some(ChannelArrival {
                arrival_s: (tau + 3.0) / fs,
                range_m: 0.0,
                snr_db: 10.0,
                phase_rad: 0.0,
                quality: ArrivalQuality::Good,
            });
        }
        let views = [0, 1, 2].map(|c| (&raws[c][..], 0i64));
        let n = 20;
        let t0 = std::time::Instant::now();
        for p in 0..n {
            rec.ping = p;
            est.reset();
            est.observe(&rec, views);
        }
        let ms = t0.elapsed().as_secs_f64() * 1e3 / (3 * n) as f64;
        eprintln!("shape estimate: {ms:.3} ms per detection");
    }
}
