//! Configuration of the ranging core: the emission schedule, the receive
//! window, the pulse and the detection settings.

use super::error::RangingError;
use super::gate::GateConfig;
use super::shape::PulseShape;
use crate::acoustics::SoundSpeed;
use crate::waveform::Waveform;

/// Longest receive window the core buffers, samples (7 minutes at 40 kHz).
pub const MAX_WINDOW_SAMPLES: u64 = 1 << 24;

/// Which coarse detector to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DetectorChoice {
    /// Quadrature demodulation + decimation by 4 when the sample rate is
    /// 4 × the carrier of a tone pulse (to within 0.64 %, so a drifting
    /// sound-card clock keeps it); direct complex correlation at the full
    /// rate otherwise.
    Auto,
    /// Always the direct full-rate complex correlation (the general path).
    Direct,
}

/// Detection settings. `Default` is tuned for the default 10 kHz, 1 ms tone
/// at 40 kHz, and works for other pulses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectionConfig {
    /// Coarse matched-filter power over its robust noise mean that makes a
    /// candidate, dB. 13 dB gives a false-candidate rate of ~1e-5 per
    /// window and channel in white noise.
    pub threshold_db: f32,
    /// Shape check: the fit residual may exceed what the noise explains by
    /// this fraction of the fitted pulse energy (model mismatch allowance).
    pub shape_tolerance: f32,
    /// Most candidates examined per channel and window (bounds the work).
    pub max_candidates: usize,
    /// Samples before the pulse start that the fit models as silence, s.
    pub lead_guard_s: f64,
    /// Samples after the pulse end that the fit models as silence, s.
    pub trail_guard_s: f64,
    /// Try a two-path (direct + overlapping echo) fit when the single-path
    /// fit fails the shape check.
    pub two_path: bool,
    /// Least SNR of an accepted two-path fit (the direct path's pulse power
    /// over the noise variance per sample), dB, for a 1 ms drive at 40 kHz
    /// (40 samples); at other rates and drive lengths the floor is the same
    /// pulse energy `SNR·N` (10 dB at 40 kHz is 6.2 dB at 96 kHz). Weaker,
    /// a short spurious burst fits the two-path model (a direct path and a
    /// near-cancelling echo one burst-length later) about as well as a true
    /// overlap does.
    pub two_path_min_snr_db: f32,
    /// Least SNR, dB (at 40 samples, the same pulse energy elsewhere), of a
    /// **weak pair**: a two-path fit below `two_path_min_snr_db` that is
    /// still accepted when its echo lies more than a click (0.1 ms) behind
    /// and its explained energy is not held by two click-length stretches
    /// (`rules::edges_spread_like_a_pulse`): an inverted surface echo a
    /// whole carrier period behind cancels a tone to its two edges, and
    /// only a pair explains them. Default 6 dB, the lowest SNR issue 8's
    /// goals cover ("from 6 dB up"): the specification's floor, not a
    /// derivation. At or above `two_path_min_snr_db`: no weak pairs.
    pub weak_pair_min_snr_db: f32,
    /// Longest echo delay the two-path fit considers beyond the pulse's
    /// drive, as a fraction of its support (default 0.8: only a ringing
    /// pulse, a resonator, reaches past its drive). An echo always reaches
    /// over the whole drive, held for a tone to the longest delay at which
    /// a keyed tone burst as long as the pair fails the shape check
    /// (`decide::rules::burst_safe_delay`: 34 samples of the rectangular
    /// 1 ms pulse at 40 kHz and the default `shape_tolerance`, 41 at 48 kHz,
    /// 83 at 96 kHz; a shaped pulse fits the burst's keyed edges too badly
    /// to be held).
    pub max_echo_delay_fraction: f64,
    /// Length of the leading part used to locate the start of a direct path
    /// overlapped by an echo, s.
    pub leading_fit_s: f64,
    /// After an arrival at `τ` in window k, arrivals earlier than
    /// `τ + pulse + echo_guard_s` in window k+1 are late echoes of ping k, s.
    pub echo_guard_s: f64,
    /// |sample| at or above this (full-scale units) counts as clipped: the
    /// arrival is flagged `Clipped`, the shape tolerance grows to cover a
    /// saturated tone's mismatch, and noise segments holding one are not
    /// used for the noise estimate. Clipped samples STAY in the
    /// least-squares fit (leaving them out lost fixes and measured 1.5–2×
    /// the RMSE), and a fit whose region holds them is refined by the
    /// censored-data likelihood, under which a saturated sample still says
    /// |s| ≥ clip (`ranging::censored`; within 1.03× of the censored-data
    /// bound `crb::clipped_range_std_m` on the sweep, `docs/ranging.md`).
    pub clip_level: f32,
    /// An arrival with an SNR below this is flagged `Marginal`, dB.
    pub marginal_snr_db: f32,
    /// Samples deviating from the fit by more than this many noise sigmas
    /// (plus a third of the pulse amplitude) are treated as impulsive noise
    /// and left out of the refit.
    pub outlier_sigmas: f32,
    /// Which coarse detector to run.
    pub detector: DetectorChoice,
    /// Before an accepted arrival, this much is searched for an earlier
    /// onset of carrier energy (a direct path nearly cancelled by an
    /// inverted surface echo, ahead of a clean bottom echo), s; 0 disables.
    /// Quadrature path (fs = 4·f0) only.
    pub lookback_s: f64,
    /// Carrier energy of a one-period group (`ranging::onset`) over its
    /// white-noise mean that marks an onset, dB. The default,
    /// [`onset_threshold_db_for`] of the default lookback and carrier, is
    /// the level white noise reaches somewhere in the lookback with
    /// probability [`ONSET_FALSE_ALARM`]: 11.5 dB for 15 ms at 10 kHz
    /// (150 groups). A group that passes is only a candidate: the fits
    /// and shape checks decide it.
    pub onset_threshold_db: f32,
    /// Side of the hydrophone triangle, m: two arrivals of one ping cannot
    /// differ by more than `side + consistency_tolerance_m` in range
    /// (Eq. (1)–(3) of Li et al. 2023, used here to choose among candidates).
    pub array_side_m: f64,
    /// Tolerance added to the side in that check, m.
    pub consistency_tolerance_m: f64,
    /// Continuity gate: a `Marginal` arrival farther than this per ping from
    /// the channel's last `Good` range (≤ 5 pings back) is decided again in
    /// that band or reported missing, m; 0 disables.
    pub max_jump_m: f64,
    /// Later-path gate: the fastest a channel's range can grow, m/s (the
    /// UUV's and the buoy's speed bounds added: issue 8's 2 m/s each). An
    /// arrival later than the channel's last agreed range (another channel
    /// agreed with it, ≤ 5 pings back, continuing the agreed range before
    /// it) by more than this plus the rate those two show, over the
    /// elapsed time, plus the array's side (a hydrophone moves by up to it
    /// as the buoy turns) and the timing slack, is not the direct path (a
    /// bottom echo is 3–22 m later); it is decided again around the agreed
    /// range or reported missing (`consistency::gate`). An earlier arrival
    /// is never gated (the direct path is the first). 0 disables.
    pub max_range_rate_m_per_s: f64,
    /// Combine the three channels when one misses a ping: inside the band
    /// the detected channels allow, or, when none detected it, around the
    /// first crossing of the channels' summed coarse power, each missing
    /// channel is decided again at `confirm_threshold_db`.
    pub combine_channels: bool,
    /// Threshold of the combined statistic (the sum over channels of each
    /// channel's coarse power over its noise mean, each maximised over the
    /// inter-channel lags the array allows), dB over one channel's noise mean.
    pub combined_threshold_db: f32,
    /// Candidate threshold of a channel decided again inside a band the
    /// other channels point to, dB (lower than `threshold_db`: the band is a
    /// few coarse lags wide, not the whole window).
    pub confirm_threshold_db: f32,
    /// Pass every channel through the in-band front end
    /// (`ranging::front_end`: a zero-phase high-pass one carrier period
    /// long, so ship noise below a few kHz never reaches the noise estimate
    /// or the fits). Tone pulses only; a chirp is never filtered.
    pub in_band_front_end: bool,
}

/// Default [`DetectionConfig::lookback_s`], s: the longest delay of a
/// bottom echo behind its direct path that issue 8 states (2–15 ms).
pub const DEFAULT_LOOKBACK_S: f64 = 15e-3;

/// Probability that white noise alone marks an onset somewhere in one
/// lookback: the same 1e-4 at which every shape rule rejects a true pulse
/// (`SHAPE_Z`).
pub const ONSET_FALSE_ALARM: f64 = 1e-4;

/// The onset threshold, dB over the group's white-noise mean, at which
/// noise alone crosses it somewhere in `lookback_s` with probability
/// [`ONSET_FALSE_ALARM`]. A group of one carrier period holds the carrier's
/// two quadratures, so its energy is σ²·χ²(2), and energy over its mean
/// 2σ² is exponential: `P(r > t) = e^(−t)` per group. The lookback holds
/// `n = lookback_s·carrier_hz` groups (on a fixed grid, one period each),
/// so `n·e^(−t) = P` gives `t = ln(n/P)`: 14.2 (11.5 dB) for 150 groups.
pub fn onset_threshold_db_for(lookback_s: f64, carrier_hz: f64) -> f32 {
    let groups = (lookback_s * carrier_hz).max(1.0);
    (10.0 * (groups / ONSET_FALSE_ALARM).ln().log10()) as f32
}

impl Default for DetectionConfig {
    fn default() -> Self {
        DetectionConfig {
            threshold_db: 13.0,
            shape_tolerance: 0.05,
            max_candidates: 24,
            lead_guard_s: 200e-6,
            trail_guard_s: 300e-6,
            two_path: true,
            two_path_min_snr_db: 10.0,
            weak_pair_min_snr_db: 6.0,
            max_echo_delay_fraction: 0.8,
            leading_fit_s: 200e-6,
            echo_guard_s: 10e-3,
            clip_level: 0.9999,
            marginal_snr_db: 6.0,
            outlier_sigmas: 6.0,
            detector: DetectorChoice::Auto,
            lookback_s: DEFAULT_LOOKBACK_S,
            onset_threshold_db: onset_threshold_db_for(
                DEFAULT_LOOKBACK_S,
                crate::waveform::DEFAULT_CARRIER_HZ,
            ),
            array_side_m: crate::geometry::PAPER_SIDE_M,
            consistency_tolerance_m: 0.15,
            max_jump_m: 5.0,
            max_range_rate_m_per_s: 4.0,
            combine_channels: true,
            combined_threshold_db: 14.5,
            confirm_threshold_db: 8.0,
            in_band_front_end: true,
        }
    }
}

impl DetectionConfig {
    fn validate(&self) -> Result<(), RangingError> {
        let bad =
            |field: &'static str, value: f64| Err(RangingError::BadDetection { field, value });
        let t = self.threshold_db as f64;
        if !(t.is_finite() && (0.0..=60.0).contains(&t)) {
            return bad("threshold_db", t);
        }
        let s = self.shape_tolerance as f64;
        if !(s.is_finite() && (0.0..=1.0).contains(&s)) {
            return bad("shape_tolerance", s);
        }
        if self.max_candidates == 0 || self.max_candidates > 1024 {
            return bad("max_candidates", self.max_candidates as f64);
        }
        for (field, v) in [
            ("lead_guard_s", self.lead_guard_s),
            ("trail_guard_s", self.trail_guard_s),
            ("leading_fit_s", self.leading_fit_s),
            ("echo_guard_s", self.echo_guard_s),
            ("lookback_s", self.lookback_s),
            ("consistency_tolerance_m", self.consistency_tolerance_m),
        ] {
            if !(v.is_finite() && (0.0..=1.0).contains(&v)) {
                return bad(field, v);
            }
        }
        let f = self.max_echo_delay_fraction;
        if !(f.is_finite() && (0.0..=1.0).contains(&f)) {
            return bad("max_echo_delay_fraction", f);
        }
        let c = self.clip_level as f64;
        if !(c.is_finite() && c > 0.0) {
            return bad("clip_level", c);
        }
        let m = self.marginal_snr_db as f64;
        if !m.is_finite() {
            return bad("marginal_snr_db", m);
        }
        if !(self.array_side_m.is_finite()
            && self.array_side_m >= 0.0
            && self.array_side_m <= 100.0)
        {
            return bad("array_side_m", self.array_side_m);
        }
        if !(self.max_jump_m.is_finite() && self.max_jump_m >= 0.0) {
            return bad("max_jump_m", self.max_jump_m);
        }
        let rr = self.max_range_rate_m_per_s;
        if !(rr.is_finite() && rr >= 0.0) {
            return bad("max_range_rate_m_per_s", rr);
        }
        let ot = self.onset_threshold_db as f64;
        if !(ot.is_finite() && (3.0..=60.0).contains(&ot)) {
            return bad("onset_threshold_db", ot);
        }
        for (field, v) in [
            ("combined_threshold_db", self.combined_threshold_db as f64),
            ("two_path_min_snr_db", self.two_path_min_snr_db as f64),
            ("weak_pair_min_snr_db", self.weak_pair_min_snr_db as f64),
            ("confirm_threshold_db", self.confirm_threshold_db as f64),
        ] {
            if !(v.is_finite() && (0.0..=60.0).contains(&v)) {
                return bad(field, v);
            }
        }
        let o = self.outlier_sigmas as f64;
        if !(o.is_finite() && o >= 2.0) {
            return bad("outlier_sigmas", o);
        }
        Ok(())
    }
}

/// Configuration of [`super::RangingCore`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RangingConfig {
    /// Sample rate of each channel, Hz (default 40 000).
    pub sample_rate_hz: f64,
    /// Emission time of ping 0, `t_0`, s on the stream clock (default 0).
    pub first_emission_s: f64,
    /// Emission interval `T`, s (default 0.2).
    pub interval_s: f64,
    /// The receive window of ping k starts at `t_k + window_start_s` (default 0).
    pub window_start_s: f64,
    /// Its length, s (default = `interval_s`: ranges up to `c·T` = 300 m).
    pub window_len_s: f64,
    /// Sound speed for `ρ = c·(arrival − t_k)` (default 1500 m/s).
    pub sound_speed: SoundSpeed,
    /// The beacon's pulse (default 10 kHz, 1 ms, rectangular).
    pub waveform: Waveform,
    /// Whether `waveform.envelope` is the received envelope
    /// ([`PulseShape::Given`], the default) or the core learns it from the
    /// capture ([`PulseShape::Auto`], `ranging::shape`).
    pub pulse_shape: PulseShape,
    /// Detection settings.
    pub detection: DetectionConfig,
    /// Track-gated detection (`ranging::gate`; default off).
    pub gate: GateConfig,
}

impl Default for RangingConfig {
    fn default() -> Self {
        RangingConfig {
            sample_rate_hz: 40_000.0,
            first_emission_s: 0.0,
            interval_s: 0.2,
            window_start_s: 0.0,
            window_len_s: 0.2,
            sound_speed: SoundSpeed::default(),
            waveform: Waveform::default(),
            pulse_shape: PulseShape::Given,
            detection: DetectionConfig::default(),
            gate: GateConfig::default(),
        }
    }
}

impl RangingConfig {
    /// Checks every field; the first problem found is returned.
    pub fn validate(&self) -> Result<(), RangingError> {
        let fs = self.sample_rate_hz;
        if !(fs.is_finite() && fs > 0.0) {
            return Err(RangingError::BadSampleRate { sample_rate_hz: fs });
        }
        self.waveform.validate_for_rate(fs)?;
        if !(self.interval_s.is_finite() && self.interval_s > 0.0) {
            return Err(RangingError::BadInterval {
                interval_s: self.interval_s,
            });
        }
        if !self.first_emission_s.is_finite() {
            return Err(RangingError::BadFirstEmission {
                first_emission_s: self.first_emission_s,
            });
        }
        let (ws, wl) = (self.window_start_s, self.window_len_s);
        if !(ws.is_finite()
            && wl.is_finite()
            && ws >= 0.0
            && wl > 0.0
            && wl <= self.interval_s * (1.0 + 1e-12))
        {
            return Err(RangingError::BadWindow {
                window_start_s: ws,
                window_len_s: wl,
                interval_s: self.interval_s,
            });
        }
        let samples = (wl * fs).ceil() + (self.waveform.support_s() * fs).ceil() * 4.0;
        if samples > MAX_WINDOW_SAMPLES as f64 {
            return Err(RangingError::WindowTooLong {
                samples: samples as u64,
                max_samples: MAX_WINDOW_SAMPLES,
            });
        }
        if !self.sound_speed.is_plausible() {
            return Err(RangingError::BadSoundSpeed {
                m_per_s: self.sound_speed.m_per_s(),
            });
        }
        if (ws * fs) > 1e15 || (self.interval_s * fs) < 1.0 {
            return Err(RangingError::BadInterval {
                interval_s: self.interval_s,
            });
        }
        self.detection.validate()?;
        self.gate.validate()
    }

    /// Time at which emission `k` happens, `t_k = t_0 + k·T`, s.
    pub fn emission_s(&self, k: u64) -> f64 {
        self.first_emission_s + k as f64 * self.interval_s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_onset_threshold_is_the_lookbacks_false_alarm_level() {
        // 150 groups of 0.1 ms in 15 ms: ln(150/1e-4) = 14.22 = 11.53 dB.
        let d = DetectionConfig::default();
        assert!(
            (d.onset_threshold_db - 11.53).abs() < 0.01,
            "{}",
            d.onset_threshold_db
        );
        // Ten times the lookback: ln(1500/1e-4) = 16.52 = 12.18 dB.
        assert!((onset_threshold_db_for(0.15, 10e3) - 12.18).abs() < 0.01);
        RangingConfig::default().validate().unwrap();
    }
}
