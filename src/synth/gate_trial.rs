//! The capture that measures track-gated detection (issue 8 item 6,
//! `ranging::gate`): a UUV moving at 1.5 m/s about 45 m away, a 2 ms
//! 10 kHz tone (the synthesizer's default resonator envelope, told to the
//! core), white noise. The first `ACQUISITION_S` are at `ACQUISITION_SNR_DB`
//! (a track is acquired while the UUV is near, as it is when it then moves
//! out of range), the rest at the SNR under test; only the pings after the
//! acquisition are scored. With `drop_probability > 0` the beacon stays
//! silent on that share of the scored pings: each silent window is a
//! noise-only window, any arrival there a false fix.
//!
//! Used by `examples/gate_snr.rs` (the report and the figure) and
//! `tests/ranging_gate.rs` (the asserted levels).

use super::capture::CaptureSynth;
use super::config::{Dropouts, SignalLevel, SynthConfig, SynthError};
use super::propagation::LinearTrack;
use super::scenario::DEFAULT_ENVELOPE;
use crate::ranging::scan_tail::ScanTail;
use crate::ranging::{RangingConfig, RangingCore, RangingError};
use crate::waveform::Waveform;

/// Length of the acquisition segment, s (10 pings).
pub const ACQUISITION_S: f64 = 2.0;
/// SNR of the acquisition segment, dB.
pub const ACQUISITION_SNR_DB: f64 = 10.0;
/// Pulse length, s (issue 8 item 6: a 2 ms pulse).
pub const PULSE_S: f64 = 2e-3;
/// A fix further than this from the truth is a false fix (as in the sweep).
pub const FALSE_FIX_M: f64 = super::sweep::FALSE_FIX_M;

/// What went wrong in a trial.
#[derive(Debug)]
pub enum GateTrialError {
    /// The synthesizer rejected its configuration.
    Synth(SynthError),
    /// The ranging core rejected its configuration.
    Ranging(RangingError),
}

impl std::fmt::Display for GateTrialError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GateTrialError::Synth(e) => write!(f, "gate trial synthesizer: {e}"),
            GateTrialError::Ranging(e) => write!(f, "gate trial ranging core: {e}"),
        }
    }
}

impl std::error::Error for GateTrialError {}

/// One trial's counts over the scored pings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GateScore {
    /// Channel-pings emitted.
    pub expected: usize,
    /// Of those, detected.
    pub detected: usize,
    /// Detected further than `FALSE_FIX_M` from the truth.
    pub wrong: usize,
    /// Silent (noise-only) windows.
    pub silent_windows: usize,
    /// Channel arrivals reported in silent windows.
    pub invented: usize,
    /// Silent windows with at least one arrival.
    pub false_windows: usize,
    /// Windows the core decided inside a track gate (all pings).
    pub gated: u64,
    /// Squared errors of the detections within `FALSE_FIX_M`, m².
    pub sum_sq_m2: f64,
}

impl GateScore {
    /// Adds `other`'s counts.
    pub fn add(&mut self, other: &GateScore) {
        self.expected += other.expected;
        self.detected += other.detected;
        self.wrong += other.wrong;
        self.silent_windows += other.silent_windows;
        self.invented += other.invented;
        self.false_windows += other.false_windows;
        self.gated += other.gated;
        self.sum_sq_m2 += other.sum_sq_m2;
    }

    /// Share of the emitted channel-pings detected.
    pub fn detection(&self) -> f64 {
        self.detected as f64 / self.expected.max(1) as f64
    }

    /// RMSE of the detections within `FALSE_FIX_M`, m.
    pub fn rmse_m(&self) -> f64 {
        (self.sum_sq_m2 / (self.detected - self.wrong).max(1) as f64).sqrt()
    }
}

/// The synthesizer configuration of a trial at `snr_db`.
pub fn config(seed: u64, snr_db: f64, drop_probability: f64) -> SynthConfig {
    SynthConfig {
        seed,
        waveform: Waveform::tone(10e3, PULSE_S).with_envelope(DEFAULT_ENVELOPE),
        beacon: LinearTrack {
            start_ned_m: [40.0, 20.0, 10.0],
            velocity_ned_m_per_s: [1.2, 0.9, 0.0],
            start_s: 0.0,
        },
        level: SignalLevel::DirectSnrDb { snr_db },
        dropouts: Dropouts {
            drop_probability,
            ..Dropouts::NONE
        },
        ..SynthConfig::default()
    }
}

/// Runs one trial: `ACQUISITION_S` at the acquisition SNR, then `seconds`
/// at `snr_db`, through a core with the gate `gate` on or off.
pub fn run(
    seed: u64,
    snr_db: f64,
    seconds: f64,
    drop_probability: f64,
    gate: bool,
) -> Result<GateScore, GateTrialError> {
    let test_cfg = config(seed, snr_db, drop_probability);
    let acq_cfg = config(seed ^ 0x5eed, ACQUISITION_SNR_DB, 0.0);
    let mut test = CaptureSynth::new(test_cfg).map_err(GateTrialError::Synth)?;
    let mut acq = CaptureSynth::new(acq_cfg).map_err(GateTrialError::Synth)?;
    let mut rc: RangingConfig = test_cfg.ranging_config();
    rc.gate.enabled = gate;
    let mut core = RangingCore::new(rc).map_err(GateTrialError::Ranging)?;
    let fs = test_cfg.sample_rate_hz;
    let acq_frames = (ACQUISITION_S * fs).round() as usize;
    let total = super::frames_for(ACQUISITION_S + seconds, fs) as usize;
    let first_scored = (ACQUISITION_S / test_cfg.interval_s).round() as u64;
    const BLOCK: usize = 4096;
    let mut x = [vec![0f32; BLOCK], vec![0f32; BLOCK], vec![0f32; BLOCK]];
    let mut y = [vec![0f32; BLOCK], vec![0f32; BLOCK], vec![0f32; BLOCK]];
    let mut truths = Vec::new();
    let mut recs = Vec::new();
    let mut done = 0;
    while done < total {
        let n = BLOCK.min(total - done);
        let [a, b, c] = &mut x;
        test.render(&mut a[..n], &mut b[..n], &mut c[..n], &mut |t| {
            truths.push(*t)
        })
        .map_err(GateTrialError::Synth)?;
        if done < acq_frames {
            let [a, b, c] = &mut y;
            acq.render(&mut a[..n], &mut b[..n], &mut c[..n], &mut |_| {})
                .map_err(GateTrialError::Synth)?;
            for ch in 0..3 {
                let m = (acq_frames - done).min(n);
                x[ch][..m].copy_from_slice(&y[ch][..m]);
            }
        }
        core.push_planar_f32(&x[0][..n], &x[1][..n], &x[2][..n], &mut |r| recs.push(*r))
            .map_err(GateTrialError::Ranging)?;
        done += n;
    }
    let mut s = GateScore {
        gated: core.gated_pings(),
        ..GateScore::default()
    };
    for r in recs.iter().filter(|r| r.ping >= first_scored) {
        let Some(t) = truths.iter().find(|t| t.ping == r.ping) else {
            continue;
        };
        if t.emitted {
            for (ch, a) in r.channels.iter().enumerate() {
                s.expected += 1;
                if let Some(a) = a {
                    s.detected += 1;
                    let e = a.range_m - t.channels[ch].range_m;
                    if e.abs() > FALSE_FIX_M {
                        s.wrong += 1;
                    } else {
                        s.sum_sq_m2 += e * e;
                    }
                }
            }
        } else {
            s.silent_windows += 1;
            let n = r.detected_count();
            s.invented += n;
            s.false_windows += usize::from(n > 0);
        }
    }
    Ok(s)
}

/// What the known-lag detector ([`known_lag`]) found over the scored pings.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KnownLagScore {
    /// Emitted pings scored.
    pub pings: usize,
    /// Of those, detected.
    pub detected: usize,
}

impl KnownLagScore {
    /// Adds `other`'s counts.
    pub fn add(&mut self, other: &KnownLagScore) {
        self.pings += other.pings;
        self.detected += other.detected;
    }

    /// Share of the emitted pings detected.
    pub fn detection(&self) -> f64 {
        self.detected as f64 / self.pings.max(1) as f64
    }
}

/// Noise-only lags per channel and ping that set the known-lag detector's
/// noise level: 5 ms apart, before the arrival (the previous ping's echoes
/// have died out 150 ms earlier).
const NOISE_LAGS: usize = 16;
/// Their spacing, s.
const NOISE_LAG_SPACING_S: f64 = 5e-3;

/// The known-lag detector's statistic on every scored ping of a capture
/// ([`known_lag`]); [`KnownLag::score`] counts it against a threshold.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct KnownLag {
    /// The channels' summed statistic of each scored ping (those whose
    /// three arrivals lie inside the capture).
    pub sums: Vec<f64>,
}

impl KnownLag {
    /// The pings detected at false-alarm probability `pfa`: each sum
    /// against the threshold that solves `Q₃(t) = pfa` (one cell).
    pub fn score(&self, pfa: f64) -> KnownLagScore {
        let threshold = ScanTail::default().threshold(3, 1.0, pfa);
        KnownLagScore {
            pings: self.sums.len(),
            detected: self.sums.iter().filter(|&&x| x >= threshold).count(),
        }
    }
}

/// The bound on any per-ping detector, at the false-alarm probability
/// [`KnownLag::score`] is given, on the trial's capture at `snr_db` (after
/// the acquisition, which it does not need): a detector told each
/// channel's true arrival time (and
/// Doppler), not its amplitude or phase. Its statistic is the channels'
/// sum of `|⟨x, w⟩|²` over its noise mean, `w` the pulse's complex template
/// (`value_at` at phases 0 and π/2) at the true arrival: Gamma(3) in noise
/// alone, so its threshold solves `Q₃(t) = pfa` (one cell: no lag
/// searched), and by the Neyman–Pearson lemma for a pulse of unknown phase
/// on each channel no test at that `pfa` that searches lags, as a track
/// gate must, detects more. The noise mean is the statistic's average at
/// `NOISE_LAGS` noise-only lags per channel and ping.
pub fn known_lag(seed: u64, snr_db: f64, seconds: f64) -> Result<KnownLag, GateTrialError> {
    let cfg = config(seed, snr_db, 0.0);
    let mut synth = CaptureSynth::new(cfg).map_err(GateTrialError::Synth)?;
    let fs = cfg.sample_rate_hz;
    let total = super::frames_for(ACQUISITION_S + seconds, fs) as usize;
    let mut x = [vec![0f32; total], vec![0f32; total], vec![0f32; total]];
    let mut truths = Vec::new();
    {
        let [a, b, c] = &mut x;
        synth
            .render(a, b, c, &mut |t| truths.push(*t))
            .map_err(GateTrialError::Synth)?;
    }
    let wf = cfg.waveform;
    let support = (wf.support_s() * fs).ceil() as i64 + 2;
    // |⟨x, w⟩|² for the pulse starting at `start_s` (time scale `scale`).
    let stat = |ch: usize, start_s: f64, scale: f64| -> Option<f64> {
        let n0 = (start_s * fs).floor() as i64;
        if n0 < 0 || n0 + support >= total as i64 {
            return None;
        }
        let (mut re, mut im) = (0.0, 0.0);
        for n in n0..n0 + support {
            let t = (n as f64 / fs - start_s) * scale;
            let s = x[ch][n as usize] as f64;
            re += s * wf.value_at(t, 0.0);
            im += s * wf.value_at(t, core::f64::consts::FRAC_PI_2);
        }
        Some(re * re + im * im)
    };
    let first_scored = (ACQUISITION_S / cfg.interval_s).round() as u64;
    let scored: Vec<_> = truths
        .iter()
        .filter(|t| t.ping >= first_scored && t.emitted)
        .collect();
    // The noise mean per channel.
    let mut noise = [0.0; 3];
    for (ch, level) in noise.iter_mut().enumerate() {
        let (mut sum, mut n) = (0.0, 0usize);
        for t in &scored {
            for j in 1..=NOISE_LAGS {
                let at = t.channels[ch].arrival_s - j as f64 * NOISE_LAG_SPACING_S;
                if let Some(p) = stat(ch, at, 1.0) {
                    sum += p;
                    n += 1;
                }
            }
        }
        *level = sum / n.max(1) as f64;
    }
    let mut sums = Vec::with_capacity(scored.len());
    for t in &scored {
        let mut sum = 0.0;
        let mut whole = true;
        for (ch, level) in noise.iter().enumerate() {
            let c = &t.channels[ch];
            match stat(ch, c.arrival_s, c.time_scale) {
                Some(p) => sum += p / level,
                None => whole = false,
            }
        }
        if whole {
            sums.push(sum);
        }
    }
    Ok(KnownLag { sums })
}
