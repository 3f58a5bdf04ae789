//! Three-channel combining: pings too weak for one channel's detector.
//!
//! One channel's detector needs its coarse matched-filter power
//! `threshold_db` (13 dB) above the noise mean anywhere in a 200 ms window;
//! inside a band a few coarse lags wide the same false-alarm rate needs far
//! less. The three hydrophones hear the same ping within `side / c`
//! (0.4 ms for the 0.6 m triangle, Eq. (1)–(3) of Li et al. 2023), so:
//!
//! - **Some channels detected it:** each missing channel is decided again,
//!   at `confirm_threshold_db`, inside the band the detected ones allow
//!   (`consistency::band_s`: within `side + tolerance` plus each one's
//!   SNR-dependent timing slack).
//! - **None did:** the combined statistic
//!   `S[q] = Σ_ch max_{|d| ≤ D} P_ch[q + d] / N_ch`, with `P_ch` the coarse
//!   power, `N_ch` its robust noise mean and `D` the largest inter-channel
//!   lag in coarse steps, is scanned in time order. At its first crossing of
//!   `combined_threshold_db` every channel is decided again at
//!   `confirm_threshold_db` inside a band around the crossing's peak; the
//!   crossing counts only if at least two channels confirm it with
//!   consistent ranges and their fits themselves carry the combined
//!   threshold (the summed pulse energy over noise of the confirmed fits:
//!   a crossing made by clicks, whose samples the fits leave out, confirmed
//!   by noise fits does not). Otherwise the next crossing is tried.
//!
//! Every arrival found this way passed the same exact fit and shape checks
//! as any other and is flagged `Marginal`. Work is bounded: `3·(2D+1)`
//! operations per coarse lag of the window, and at most 8 crossings, only in windows where a channel missed the ping.

use super::config::RangingConfig;
use super::consistency;
use super::decide::{Band, Decider, View, Window};
use super::record::{ArrivalQuality, PingRecord, CHANNELS};

/// Most crossings of the combined statistic tried per window (each costs
/// three restricted decisions).
const MAX_CROSSINGS: usize = 8;

/// Largest level difference between a ping's arrivals on the three
/// hydrophones that combining accepts, dB.
const MAX_LEVEL_SPREAD_DB: f32 = 10.0;

/// The combined statistic's scratch and constants (sized once).
#[derive(Debug)]
pub(crate) struct Combiner {
    /// `S` over the window's coarse lags `[qa, qb)`.
    sum: Vec<f32>,
    /// One channel's `P` over `[qa − D, qb + D)` (`fill`'s scratch).
    lags: Vec<f32>,
    /// One channel's `max_{|d| ≤ D} P[q + d]` over `[qa, qb)` (`fill`'s
    /// scratch).
    peaks: Vec<f32>,
    /// Largest inter-channel lag, coarse steps.
    reach: i64,
    /// Extra coarse steps either side of a crossing's band (peak jitter).
    margin: i64,
    /// Threshold of `S`, in units of one channel's noise mean.
    ratio: f32,
    max_crossings: usize,
    enabled: bool,
}

impl Combiner {
    pub fn new(config: &RangingConfig, decider: &Decider) -> Combiner {
        let d = &config.detection;
        let fs = config.sample_rate_hz;
        let step = decider.step().max(1);
        let span_s = (d.array_side_m + d.consistency_tolerance_m) / config.sound_speed.m_per_s();
        let reach = ((span_s * fs) / step as f64).ceil() as i64;
        let bins = ((config.window_len_s * fs).ceil() as i64 / step + 8) as usize;
        Combiner {
            sum: Vec::with_capacity(bins),
            lags: Vec::with_capacity(bins + 2 * reach.max(0) as usize),
            peaks: Vec::with_capacity(bins),
            reach,
            // A weak pulse's coarse peak wanders by about a quarter of its
            // length; at least 3 steps.
            margin: (decider.pulse_samples() / (4 * step)).max(3),
            ratio: 10f32.powf(d.combined_threshold_db / 10.0),
            max_crossings: d.max_candidates.min(MAX_CROSSINGS),
            enabled: d.combine_channels,
        }
    }

    /// Fills `sum` with `S` over the window's lags and returns the first
    /// lag, or `None` when no lag can reach the threshold (the sum of the
    /// channels' window maxima is below it: most noise-only windows stop
    /// here, after one pass over the coarse outputs).
    fn fill(&mut self, decider: &mut Decider, views: &[View; CHANNELS], w: &Window) -> Option<i64> {
        let (qa, qb) = decider.lag_range(w);
        let n = ((qb - qa).max(0) as usize).min(self.sum.capacity());
        let mut inv = [0.0f32; CHANNELS];
        let mut bound = 0.0f32;
        for (ch, v) in views.iter().enumerate() {
            let noise = decider.coarse_noise(v, qa, qb);
            if !noise.is_finite() {
                continue;
            }
            inv[ch] = (1.0 / noise) as f32;
            let peak = (qa - self.reach..qb + self.reach)
                .map(|q| v.coarse_at(q))
                .fold(0.0f32, f32::max);
            bound += peak * inv[ch];
        }
        if bound.is_nan() || bound < self.ratio {
            return None;
        }
        self.sum.clear();
        self.sum.resize(n, 0.0);
        // `max_{|d| ≤ D} P[q + d]` of each lag, from 0 and in the order
        // `d = −D ..= D` (the same maxima, so the same bits): the channel's
        // lags copied once, then one pass over them per `d`, every lag in
        // step (no bounds test per read).
        let width = (2 * self.reach + 1).max(0) as usize;
        let span = (n + width).saturating_sub(1);
        for (v, &inv) in views.iter().zip(&inv) {
            if inv == 0.0 {
                continue;
            }
            self.peaks.clear();
            self.peaks.resize(n, 0.0);
            if width > 0 {
                self.lags.clear();
                let from = qa - self.reach;
                self.lags.extend(
                    (0..span.min(self.lags.capacity())).map(|j| v.coarse_at(from + j as i64)),
                );
                if self.lags.len() == span {
                    for d in 0..width {
                        for (m, &p) in self.peaks.iter_mut().zip(&self.lags[d..d + n]) {
                            *m = m.max(p);
                        }
                    }
                } else {
                    // (Beyond the scratch, never with `new`'s capacities.)
                    for (i, m) in self.peaks.iter_mut().enumerate() {
                        for d in -self.reach..=self.reach {
                            *m = m.max(v.coarse_at(qa + i as i64 + d));
                        }
                    }
                }
            }
            for (s, &m) in self.sum.iter_mut().zip(&self.peaks) {
                *s += m * inv;
            }
        }
        Some(qa)
    }

    /// The first crossing of the threshold at or after index `from`:
    /// `(index of its peak, band)`.
    fn next_crossing(&self, from: usize, qa: i64, step: i64, fs: f64) -> Option<(usize, Band)> {
        let mut i = from;
        while i < self.sum.len() && self.sum[i] < self.ratio {
            i += 1;
        }
        if i >= self.sum.len() {
            return None;
        }
        while i + 1 < self.sum.len() && self.sum[i + 1] >= self.sum[i] {
            i += 1;
        }
        let q = qa + i as i64;
        let half = self.reach + self.margin;
        let band = Band {
            lo_s: ((q - half) * step) as f64 / fs,
            hi_s: ((q + half + 1) * step) as f64 / fs,
            confirm: true,
        };
        Some((i, band))
    }

    /// What the fits of `rec` explain together, in units of one channel's
    /// coarse noise mean (compared with the combined threshold).
    fn evidence(&self, decider: &Decider, rec: &PingRecord) -> f64 {
        rec.channels
            .iter()
            .flatten()
            .map(|a| decider.evidence(a.snr_db))
            .sum()
    }

    /// A ping whose every arrival is doubtful (`Marginal`) is a combined
    /// detection in all but name: its fits together must carry the combined
    /// threshold, or it is reported missing. (Two channels each just above
    /// their own threshold on the same click, at −3 dB, were the measured
    /// case.)
    pub fn vet(&self, rec: &mut PingRecord, decider: &Decider) {
        if !self.enabled || rec.detected_count() == 0 {
            return;
        }
        if all_doubtful(rec) && self.evidence(decider, rec) < self.ratio as f64 {
            rec.channels = [None; CHANNELS];
        }
    }

    /// Fills in the channels of `rec` that missed the ping (see the module
    /// docs). `prev[ch]` is each channel's previous arrival (late-echo guard).
    pub fn complete(
        &mut self,
        rec: &mut PingRecord,
        decider: &mut Decider,
        views: &[View; CHANNELS],
        w: &Window,
        prev: &[Option<f64>; CHANNELS],
        config: &RangingConfig,
    ) {
        let detected = rec.detected_count();
        if !self.enabled || detected == CHANNELS {
            return;
        }
        let confirm = |decider: &mut Decider, ch: usize, band: Band| {
            decider.decide(&views[ch], w, prev[ch], Some(band))
        };
        let lone_doubtful = detected == 1 && all_doubtful(rec);
        if detected > 0 {
            let (lo_s, hi_s) = consistency::band_s(rec, (1 << CHANNELS) - 1, config);
            let band = Band {
                lo_s,
                hi_s,
                confirm: true,
            };
            let mut found = *rec;
            for ch in 0..CHANNELS {
                if found.channels[ch].is_none() {
                    found.channels[ch] = confirm(decider, ch, band);
                }
            }
            level_check(&mut found, rec, true);
            // A lone doubtful arrival and its confirmations must together
            // carry the combined threshold, like a combined-scan result.
            let carried = !lone_doubtful || self.evidence(decider, &found) >= self.ratio as f64;
            if !lone_doubtful || (found.detected_count() > 1 && carried) {
                *rec = found;
                return;
            }
            // A lone doubtful arrival no other channel hears, even at the
            // confirm threshold, 0.6 m away: a click or a noise peak, maybe
            // ahead of a ping all three missed. The combined scan decides;
            // if it finds nothing the ping is reported missing.
            rec.channels = [None; CHANNELS];
        }
        let Some(qa) = self.fill(decider, views, w) else {
            return;
        };
        let step = decider.step();
        let fs = config.sample_rate_hz;
        let mut from = 0;
        for _ in 0..self.max_crossings {
            let Some((peak, band)) = self.next_crossing(from, qa, step, fs) else {
                return;
            };
            let mut trial = PingRecord {
                channels: [None; CHANNELS],
                ..*rec
            };
            for ch in 0..CHANNELS {
                trial.channels[ch] = confirm(decider, ch, band);
            }
            if trial.detected_count() >= 2 {
                consistency::enforce(&mut trial, config, &mut |ch, lo, hi| {
                    let b = Band {
                        lo_s: lo,
                        hi_s: hi,
                        confirm: true,
                    };
                    confirm(decider, ch, b)
                });
                let strongest = trial;
                level_check(&mut trial, &strongest, false);
                let evidence = self.evidence(decider, &trial);
                if trial.detected_count() >= 2 && evidence >= self.ratio as f64 {
                    *rec = trial;
                    return;
                }
            }
            // Past this crossing's peak and the band it opened.
            from = peak + (self.reach + self.margin) as usize + 1;
        }
    }
}

/// Every arrival of `rec` is `Marginal` (true when there is none).
fn all_doubtful(rec: &PingRecord) -> bool {
    rec.channels
        .iter()
        .flatten()
        .all(|a| a.quality == ArrivalQuality::Marginal)
}

/// Drops arrivals of `rec` more than `MAX_LEVEL_SPREAD_DB` below the
/// strongest arrival of `reference`: hydrophones 0.6 m apart hear one ping
/// at nearly the same level (spreading differs by < 0.1 dB beyond 10 m), so
/// a confirmation that weak beside a strong fit is a noise peak in the band
/// (measured in harbour noise: clicks fitted on one channel, noise
/// "confirming" them 12–16 dB below).
/// With `only_new`, arrivals `reference` already had are kept whatever
/// their level.
fn level_check(rec: &mut PingRecord, reference: &PingRecord, only_new: bool) {
    let strongest = reference
        .channels
        .iter()
        .flatten()
        .map(|a| a.snr_db)
        .fold(f32::NEG_INFINITY, f32::max);
    for (slot, had) in rec.channels.iter_mut().zip(reference.channels) {
        if only_new && had.is_some() {
            continue;
        }
        if slot.is_some_and(|a| a.snr_db < strongest - MAX_LEVEL_SPREAD_DB) {
            *slot = None;
        }
    }
}
