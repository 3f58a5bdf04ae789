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
//!   consistent ranges. Otherwise the next crossing is tried.
//!
//! Every arrival found this way passed the same exact fit and shape checks
//! as any other and is flagged `Marginal`. Work is bounded: `3·(2D+1)`
//! operations per coarse lag of the window, and at most `max_candidates`
//! crossings, only in windows where a channel missed the ping.

use super::config::RangingConfig;
use super::consistency;
use super::decide::{Band, Decider, View, Window};
use super::record::{ArrivalQuality, PingRecord, CHANNELS};

/// The combined statistic's scratch and constants (sized once).
#[derive(Debug)]
pub(crate) struct Combiner {
    /// `S` over the window's coarse lags `[qa, qb)`.
    sum: Vec<f32>,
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
            reach,
            // A weak pulse's coarse peak wanders by about a quarter of its
            // length; at least 3 steps.
            margin: (decider.pulse_samples() / (4 * step)).max(3),
            ratio: 10f32.powf(d.combined_threshold_db / 10.0),
            max_crossings: d.max_candidates,
            enabled: d.combine_channels,
        }
    }

    /// Fills `sum` with `S` over the window's lags.
    fn fill(&mut self, decider: &mut Decider, views: &[View; CHANNELS], w: &Window) -> i64 {
        let (qa, qb) = decider.lag_range(w);
        let n = ((qb - qa).max(0) as usize).min(self.sum.capacity());
        self.sum.clear();
        self.sum.resize(n, 0.0);
        for v in views {
            let noise = decider.coarse_noise(v, qa, qb);
            if !noise.is_finite() {
                continue;
            }
            let inv = (1.0 / noise) as f32;
            for (i, s) in self.sum.iter_mut().enumerate() {
                let q = qa + i as i64;
                let mut m = 0.0f32;
                for d in -self.reach..=self.reach {
                    m = m.max(v.coarse_at(q + d));
                }
                *s += m * inv;
            }
        }
        qa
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
        if detected > 0 {
            let (lo_s, hi_s) = consistency::band_s(rec, (1 << CHANNELS) - 1, config);
            let band = Band {
                lo_s,
                hi_s,
                confirm: true,
            };
            for ch in 0..CHANNELS {
                if rec.channels[ch].is_none() {
                    rec.channels[ch] = confirm(decider, ch, band);
                }
            }
            // A lone doubtful arrival no other channel confirms may be a
            // click or a noise peak ahead of a ping the channels missed:
            // the combined scan decides, the lone arrival stays otherwise.
            let lone = rec.detected_count() == 1
                && rec
                    .channels
                    .iter()
                    .flatten()
                    .all(|a| a.quality == ArrivalQuality::Marginal);
            if !lone {
                return;
            }
        }
        let qa = self.fill(decider, views, w);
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
                if trial.detected_count() >= 2 {
                    *rec = trial;
                    return;
                }
            }
            // Past this crossing's peak and the band it opened.
            from = peak + (self.reach + self.margin) as usize + 1;
        }
    }
}
