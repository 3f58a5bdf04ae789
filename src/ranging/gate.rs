//! Track-gated detection (issue 8 item 6): once the last pings give a
//! consistent track, the next ping is searched only around its predicted
//! arrival, at a lower threshold that keeps the per-ping false-alarm
//! probability.
//!
//! **The track.** A constant-velocity Kalman filter on the ping's range,
//! state `[r, ṙ]`, and beside it each channel's offset from that range
//! (its range minus the track's). A fix is ≥ 2 channels pairwise within
//! `side + tolerance` plus their timing slacks, the consistency check's
//! rule (Eq. (1)–(3) of Li et al. 2023); it measures the track's range as
//! the mean over its channels of each range less its offset. Fixed size, a
//! few flops per ping, updated in ping order in `joint::decide_ping`:
//! deterministic and chunking-independent like the rest of the core.
//! - Process noise: the range rate of a UUV at up to `max_speed_m_s` lies in
//!   `±v`; between pings `T` apart the filter knows nothing more, so the
//!   rate is a random walk whose step is uniform over that whole range,
//!   variance `v²/3` per ping; the range itself changes by at most `v·T`
//!   per ping, which the rate term carries (`T²·v²/3`). A channel's offset
//!   is the projection of its hydrophone's position (at most the
//!   circumradius `R = side/√3` from the centre) on the line of sight, so
//!   it moves by at most `R·ω·T` per ping, `ω` = `max_turn_rate_rad_s`: a
//!   random walk with step variance `(R·ω·T)²/3`.
//! - Measurement noise: the coarse matched filter's lag error, its
//!   triangle's slope `1/L` (L the pulse length) against its noise
//!   `1/√(2E)` (E the evidence, `Decider::evidence`): `σ = c·L/(2√(2E))`,
//!   at the fix's summed evidence for the range, at each channel's own for
//!   its offset (a scalar Kalman update against the updated range). The
//!   first fix's channels define the range (their mean); a channel no fix
//!   has measured starts at offset 0 with the prior `(2R)²/3` (its range
//!   lies within `2R` of the others' mean).
//!
//! **The gate.** The track's range is searched over `± GATE_SIGMAS·√P_rr`
//! of its prediction (3.29: a Gaussian prediction error leaves it with
//! probability 1e-3) plus half a coarse lag, in steps of one coarse lag:
//! `Q` ranges. At each, every channel's coarse statistic (power over its
//! noise mean) is read at the lag its predicted offset puts its arrival on,
//! and the three are summed. The offsets are not searched: their error
//! (a few cm once measured, against a matched-filter lobe of a pulse
//! length) costs a little of the pulse's power, while searching each over
//! `±d` lags would multiply the cells the threshold must cover by
//! `(2d + 1)³`.
//!
//! **The threshold**, from the detector's noise-only statistic: the coarse
//! power over its noise mean of complex Gaussian noise is exponential with
//! mean 1 (χ²(2)/2), so the sum over the three channels at one range is
//! Gamma(3), tail `Q₃(t) = e^(−t)(1 + t + t²/2)`. The gate takes the largest
//! sum over `Q` consecutive ranges, each one coarse lag on from the last on
//! every channel; the joint threshold `t_J` solves `B(t_J) = P_fa`, the
//! gate's `false_alarm_per_ping` ([`GateConfig`]), with `B` the
//! first-exceedance bound of `ranging::scan_tail`:
//! `B(t) = Q₃(t) + (Q − 1)·P(X_{i−1} ≤ t < X_i)`, the scan's maximum
//! exceeding `t` only where the sequence crosses it upward (or at its
//! first range). The crossing probability comes from the correlation of
//! adjacent lags, fixed by the coarse filter's own taps
//! (`Coarse::adjacent_lag_correlation`: 0.98 for a 2 ms resonator:8 pulse
//! at 40 kHz), so the bound counts each excursion once. The union bound
//! `Q·Q₃(t)` that sessions 5–11 used counts an excursion once per lag it
//! spans, 2–3× too often for a pulse 20 lags long: for the gate of the
//! trial's −6 dB row (Q = 20, 3e-5) it set `t_J` = 18.68 where the
//! first-exceedance bound sets 17.40, for the same probability. The cells are the gate's lags, not "independent cells" of
//! one pulse length: the matched filter of an envelope with a sharp edge has
//! a correlation with a cusp, whose maximum over an interval exceeds a high
//! threshold far more often than `W/L + 1` cells would (measured for the
//! first gate: 2.3 % false fixes per gated noise window with that count at
//! a 1e-4 design); the first-exceedance bound needs no such count.
//!
//! **The channels of a fix.** Above `t_J`, each channel is decided (single
//! path, `Decider::decide_gated`) in a band around its arrival at the best
//! range: `± GATE_SIGMAS` of the joint peak's lag error (at the sum's
//! evidence less its noise mean) combined with the offset's error, plus
//! half a lag. Its band's highest statistic must reach `channel_floor`:
//! the lower of what noise alone reaches in the band and what a channel
//! hearing the other channels' pulse shows, each missed with probability
//! 1e-3. Its candidate is the band's most probable lag given the fix
//! (`joint::prior_lag`: the lag's log-likelihood ratio, its coarse
//! statistic, plus the fix's Gaussian log prior), not the band's highest
//! lag: a weak channel's own peak wanders further than the fix does. Then
//! the consistency check; fewer than two channels: no fix. A dead channel
//! (all zeros, no noise level) holds no evidence: the other two are summed
//! against the two-channel threshold, `Q·Q₂(t) = P_fa`.
//!
//! **Lost.** A track with per-ping detection probability `p_d ≥ 0.5` (below
//! that a gate is not worth holding) misses `n` pings in a row with
//! probability at most `0.5^n`: after `n = 10` (`0.5^10 < 1e-3`) it is lost.
//! A fix outside the gate (a gated detection inconsistent with the track, or
//! the whole window's detection elsewhere) restarts it. A new track is
//! trusted after `CONFIRM_FIXES` fixes in a row, each inside the previous
//! one's gate. Without a trusted track, or when the gate finds no fix, the
//! whole window is decided as without a gate: a missing ping is still
//! reported missing, never invented.

use super::config::RangingConfig;
use super::consistency;
use super::decide::Window;
use super::record::{PingRecord, CHANNELS};
use super::scan_tail::ScanTail;
use super::RangingError;

/// Gaussian prediction error beyond `GATE_SIGMAS·σ` with probability 1e-3
/// (two-sided normal quantile).
pub(crate) const GATE_SIGMAS: f64 = 3.29;

/// One-sided standard normal quantile at 1e-3: a channel whose statistic
/// falls below its 1e-3 quantile under the fix's signal is not part of it.
const MISS_SIGMAS: f64 = 3.09;

/// The probability [`channel_floor`] misses what it guards against.
const MISS_PROBABILITY: f64 = 1e-3;

/// Least per-ping detection probability of a track worth gating on.
const TRACK_MIN_DETECTION: f64 = 0.5;

/// Probability of the misses in a row that declare a track lost, were it
/// real (at `TRACK_MIN_DETECTION`).
const LOST_PROBABILITY: f64 = 1e-3;

/// Fixes in a row, each inside the previous one's gate, that make a track
/// trusted: three ranges are the fewest a constant-velocity model can be
/// checked on (two fix the state, the third tests it).
const CONFIRM_FIXES: u32 = 3;

/// The track gate's settings (`RangingConfig::gate`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GateConfig {
    /// Search the next ping only around the track's predicted arrival once
    /// the last pings give a consistent track (default off: opt-in,
    /// `analyze --gate on`).
    pub enabled: bool,
    /// Fastest range rate the track allows, m/s: the UUV's speed bound
    /// (issue 8's physical range: 2 m/s). Sets the process noise.
    pub max_speed_m_s: f64,
    /// Fastest the line of sight to the UUV turns in the array's frame,
    /// rad/s: the buoy's yaw rate plus the UUV's crossing rate. Sets how
    /// fast each channel's offset from the track's range may change
    /// (circumradius × rate). Default 0.5 rad/s: the Otter buoy's top yaw
    /// rate at full differential thrust is 0.3–0.45 rad/s
    /// (`sim::VehicleParams::otter`), a UUV crossing at 2 m/s 40 m away
    /// adds 0.05.
    pub max_turn_rate_rad_s: f64,
    /// False-alarm probability of one gated ping in noise alone (a fix made
    /// of noise), from which the gate's threshold is derived. Default
    /// 3e-5: a third of issue 8 item 6's "at most 1 false fix per 10 000
    /// noise-only windows". The first-exceedance bound the threshold
    /// solves (`ranging::scan_tail`) is nearly exact at the thresholds a
    /// gate uses (0.8 of its value measured on the coarse filter), so the
    /// rest of the goal is left to what the bound does not cover: the
    /// noise level's estimate and the whole-window decision after a gate
    /// that found nothing.
    pub false_alarm_per_ping: f64,
}

impl Default for GateConfig {
    fn default() -> Self {
        GateConfig {
            enabled: false,
            max_speed_m_s: 2.0,
            max_turn_rate_rad_s: 0.5,
            false_alarm_per_ping: 3e-5,
        }
    }
}

impl GateConfig {
    pub(crate) fn validate(&self) -> Result<(), RangingError> {
        let bad =
            |field: &'static str, value: f64| Err(RangingError::BadDetection { field, value });
        let v = self.max_speed_m_s;
        if !(v.is_finite() && v > 0.0 && v <= 100.0) {
            return bad("gate.max_speed_m_s", v);
        }
        let w = self.max_turn_rate_rad_s;
        if !(w.is_finite() && (0.0..=100.0).contains(&w)) {
            return bad("gate.max_turn_rate_rad_s", w);
        }
        let p = self.false_alarm_per_ping;
        if !(p.is_finite() && p > 0.0 && p < 0.5) {
            return bad("gate.false_alarm_per_ping", p);
        }
        Ok(())
    }
}

/// The track of the ping's range (see the module docs). `Default`: none.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Track {
    /// `[r, ṙ]` predicted at `ping` (m, m/s), when a track exists.
    state: Option<[f64; 2]>,
    /// Its covariance.
    p: [[f64; 2]; 2],
    /// Each channel's range minus the track's range at `ping`, m.
    offset_m: [f64; CHANNELS],
    /// Their variances, m².
    offset_var_m2: [f64; CHANNELS],
    /// Ping the state refers to.
    ping: u64,
    /// Fixes in a row inside the gate.
    fixes: u32,
    /// Pings in a row without a fix.
    misses: u32,
}

/// The gate of one ping: the track ranges searched, each channel's offset
/// from them and the joint threshold (coarse power over its noise mean,
/// summed over the channels, linear).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GateBand {
    /// The track's range is searched over `[lo_m, hi_m]`, one coarse lag
    /// at a time.
    pub lo_m: f64,
    pub hi_m: f64,
    /// Each channel's predicted range minus the track's, m.
    pub offset_m: [f64; CHANNELS],
    /// Their standard deviations, m.
    pub offset_sigma_m: [f64; CHANNELS],
    /// The joint statistic's threshold `t_J` for two and for three live
    /// channels (a dead channel, without a noise level, holds no evidence).
    pub joint_ratio: [f64; CHANNELS - 1],
    /// Track ranges searched, `Q`.
    pub cells: f64,
}

impl GateBand {
    /// Channel `ch`'s arrival time for the track range `range_m` of a ping
    /// emitted at `emission_s`.
    pub fn arrival_s(&self, ch: usize, range_m: f64, emission_s: f64, c: f64) -> f64 {
        emission_s + (range_m + self.offset_m[ch]) / c
    }
}

/// Tail of the sum of `k` unit exponentials (Gamma(k, 1)) at `t`.
pub(crate) fn gamma_tail(k: u32, t: f64) -> f64 {
    let (mut term, mut sum) = (1.0, 1.0);
    for j in 1..k {
        term *= t / j as f64;
        sum += term;
    }
    (-t).exp() * sum
}

/// The floor a channel's statistic (coarse power over its noise mean, its
/// highest lag in its band of `lags` lags) must reach to join a gated fix:
/// the lower of two levels, each missed with probability 1e-3 by what it
/// guards against.
/// - What noise alone reaches: one of `lags` unit exponentials exceeds `t`
///   with probability at most `lags·e^(−t)`, so `t = ln(lags / 1e-3)`. A
///   channel above it hears a pulse, whatever the others.
/// - What a channel hearing the fix's pulse shows: `|√λ + n|²` at its lag,
///   `λ` the evidence the other channels carry and `n` complex Gaussian of
///   unit power, whose amplitude is about `√λ + N(0, ½)`: its lower 1e-3
///   quantile is `(√λ − MISS_SIGMAS·√½)²`, 0 when that reaches zero.
///
/// A strong fix's channel may fade well below the others (multipath between
/// hydrophones 0.6 m apart): the noise level admits it. A weak fix's
/// channel is admitted at what the fix's pulse leaves it: at low SNR a
/// channel that hears nothing cannot be told from one that hears the pulse
/// faintly.
pub(crate) fn channel_floor(lambda: f64, lags: f64) -> f64 {
    let noise = (lags.max(1.0) / MISS_PROBABILITY).ln();
    let a = lambda.max(0.0).sqrt() - MISS_SIGMAS * 0.5f64.sqrt();
    noise.min(if a > 0.0 { a * a } else { 0.0 })
}

/// The coarse matched filter's lag error at evidence `e` (`Decider::evidence`),
/// m: its triangle's slope `1/L` against its noise `1/√(2e)`,
/// `c·L/(2√(2e))`.
pub(crate) fn lag_error_m(c: f64, pulse_s: f64, e: f64) -> f64 {
    c * pulse_s / (2.0 * (2.0 * e.max(1.0)).sqrt())
}

/// Misses in a row after which a track is lost.
pub(crate) fn max_misses() -> u32 {
    (LOST_PROBABILITY.ln() / (1.0 - TRACK_MIN_DETECTION).ln()).ceil() as u32
}

/// The channel's range spread around the array centre: the circumradius.
fn circumradius_m(config: &RangingConfig) -> f64 {
    config.detection.array_side_m / 3f64.sqrt()
}

/// Variance per ping of a channel's offset: it moves by at most
/// `R·ω·T` (circumradius, turn rate, interval), uniform over that range.
fn offset_process_m2(config: &RangingConfig) -> f64 {
    let d = circumradius_m(config) * config.gate.max_turn_rate_rad_s * config.interval_s;
    d * d / 3.0
}

/// Prior variance of the offset of a channel no fix has measured: its
/// range differs from the mean of the others' by at most `2R`, uniform.
fn offset_prior_m2(config: &RangingConfig) -> f64 {
    let d = 2.0 * circumradius_m(config);
    d * d / 3.0
}

/// Half-width of the innovation a fix may show and still continue the
/// track, m: `GATE_SIGMAS` of its variance `var_m2` plus the consistency
/// tolerance (the model error the cross-channel check allows).
fn half_width_m(config: &RangingConfig, var_m2: f64) -> f64 {
    GATE_SIGMAS * var_m2.max(0.0).sqrt() + config.detection.consistency_tolerance_m
}

impl Track {
    /// Whether a trusted track exists.
    pub fn trusted(&self) -> bool {
        self.state.is_some() && self.fixes >= CONFIRM_FIXES
    }

    /// Pings from the state to `ping`, at most one past the misses that
    /// lose a track.
    fn steps(&self, ping: u64) -> Option<u64> {
        self.state?;
        let n = ping.checked_sub(self.ping)?;
        Some(n.min(u64::from(max_misses()) + 1))
    }

    /// The state and covariance predicted at `ping`.
    fn predicted(&self, ping: u64, config: &RangingConfig) -> Option<([f64; 2], [[f64; 2]; 2])> {
        let x = self.state?;
        let n = self.steps(ping)?;
        let (mut x, mut p) = (x, self.p);
        let t = config.interval_s;
        let v = config.gate.max_speed_m_s;
        let q = v * v / 3.0;
        // n steps of F = [[1, T], [0, 1]] with the rate's random walk.
        for _ in 0..n {
            x = [x[0] + t * x[1], x[1]];
            let p00 = p[0][0] + 2.0 * t * p[0][1] + t * t * p[1][1];
            let p01 = p[0][1] + t * p[1][1];
            p = [[p00, p01], [p01, p[1][1] + q]];
        }
        x[1] = x[1].clamp(-v, v);
        Some((x, p))
    }

    /// Each channel's offset variance predicted at `ping`.
    fn offset_var_at(&self, ping: u64, config: &RangingConfig) -> [f64; CHANNELS] {
        let n = self.steps(ping).unwrap_or(0) as f64;
        self.offset_var_m2
            .map(|v| v + n * offset_process_m2(config))
    }

    /// The gate of window `w`, when a trusted track exists: `step` the
    /// samples per coarse lag.
    pub fn band(
        &self,
        w: &Window,
        config: &RangingConfig,
        step: i64,
        tail: &ScanTail,
    ) -> Option<GateBand> {
        if !config.gate.enabled || !self.trusted() {
            return None;
        }
        let (x, p) = self.predicted(w.ping, config)?;
        let c = config.sound_speed.m_per_s();
        let fs = config.sample_rate_hz;
        let lag_m = c * step.max(1) as f64 / fs;
        // The true track range lies within GATE_SIGMAS of the prediction
        // (probability 1e-3 outside); half a lag more for the grid.
        let h = GATE_SIGMAS * p[0][0].max(0.0).sqrt() + 0.5 * lag_m;
        let offset_m = self.offset_m;
        // Every channel's arrival inside the window.
        let (mut lo_m, mut hi_m) = (x[0] - h, x[0] + h);
        for o in offset_m {
            lo_m = lo_m.max((w.start_s - w.emission_s) * c - o);
            hi_m = hi_m.min((w.end_s - w.emission_s) * c - o);
        }
        if hi_m <= lo_m {
            return None;
        }
        let cells = ((hi_m - lo_m) / lag_m).floor() + 1.0;
        // A gate as wide as the window gains nothing: decide the window.
        if cells * lag_m >= (w.end_s - w.start_s) * c {
            return None;
        }
        let pfa = config.gate.false_alarm_per_ping;
        Some(GateBand {
            lo_m,
            hi_m,
            offset_m,
            offset_sigma_m: self
                .offset_var_at(w.ping, config)
                .map(|v| v.max(0.0).sqrt()),
            joint_ratio: [2, 3].map(|k| tail.threshold(k, cells, pfa)),
            cells,
        })
    }

    /// Takes ping `rec` (decided) into the track; `evidence(snr_db)` is the
    /// decider's evidence of an arrival.
    pub fn observe(
        &mut self,
        rec: &PingRecord,
        config: &RangingConfig,
        pulse_s: f64,
        evidence: impl Fn(f32) -> f64,
    ) {
        let predicted = self.predicted(rec.ping, config);
        let offset_var = self.offset_var_at(rec.ping, config);
        let fix = measurement(rec, config, pulse_s, &evidence, &self.offset_m, &offset_var);
        match (fix, predicted) {
            (Some((z, r)), Some((x, p))) => {
                let s = p[0][0] + r;
                if (z - x[0]).abs() <= half_width_m(config, s) {
                    let k0 = p[0][0] / s;
                    let k1 = p[0][1] / s;
                    let nu = z - x[0];
                    let v = config.gate.max_speed_m_s;
                    self.state = Some([x[0] + k0 * nu, (x[1] + k1 * nu).clamp(-v, v)]);
                    self.p = [
                        [(1.0 - k0) * p[0][0], (1.0 - k0) * p[0][1]],
                        [(1.0 - k0) * p[0][1], p[1][1] - k1 * p[0][1]],
                    ];
                    self.offset_var_m2 = offset_var;
                    self.update_offsets(rec, config, pulse_s, &evidence);
                    self.fixes = self.fixes.saturating_add(1);
                } else {
                    self.start(rec, config, pulse_s, &evidence);
                }
                self.ping = rec.ping;
                self.misses = 0;
            }
            (Some(_), None) => {
                self.start(rec, config, pulse_s, &evidence);
                self.ping = rec.ping;
            }
            (None, Some(_)) => {
                self.misses += 1;
                // A tentative track needs its fixes in a row.
                if !self.trusted() || self.misses >= max_misses() {
                    *self = Track::default();
                }
            }
            (None, None) => {}
        }
    }

    /// Each measured channel's offset from the updated track range: a
    /// scalar Kalman update (random walk, `offset_process_m2`), measured
    /// with the coarse lag error at the channel's own evidence.
    fn update_offsets(
        &mut self,
        rec: &PingRecord,
        config: &RangingConfig,
        pulse_s: f64,
        evidence: &impl Fn(f32) -> f64,
    ) {
        let Some([x, _]) = self.state else { return };
        let c = config.sound_speed.m_per_s();
        for (ch, a) in rec.channels.iter().enumerate() {
            let Some(a) = a else { continue };
            let m = lag_error_m(c, pulse_s, evidence(a.snr_db));
            let var = self.offset_var_m2[ch];
            let k = var / (var + m * m);
            self.offset_m[ch] += k * (a.range_m - x - self.offset_m[ch]);
            self.offset_var_m2[ch] = (1.0 - k) * var;
        }
    }

    /// A new (tentative) track at fix `rec`: the range its channels' mean,
    /// each measured channel's offset from it, the others' at their prior.
    fn start(
        &mut self,
        rec: &PingRecord,
        config: &RangingConfig,
        pulse_s: f64,
        evidence: &impl Fn(f32) -> f64,
    ) {
        let zero = [0.0; CHANNELS];
        let prior = [offset_prior_m2(config); CHANNELS];
        // The first fix's channels define the track range (their mean).
        let Some((z, r)) = measurement(rec, config, pulse_s, evidence, &zero, &zero) else {
            return;
        };
        let v = config.gate.max_speed_m_s;
        let c = config.sound_speed.m_per_s();
        self.state = Some([z, 0.0]);
        self.p = [[r, 0.0], [0.0, v * v / 3.0]];
        for (ch, a) in rec.channels.iter().enumerate() {
            (self.offset_m[ch], self.offset_var_m2[ch]) = match a {
                Some(a) => {
                    let m = lag_error_m(c, pulse_s, evidence(a.snr_db));
                    (a.range_m - z, m * m)
                }
                None => (0.0, prior[ch]),
            };
        }
        self.fixes = 1;
        self.misses = 0;
    }
}

/// A fix's measurement of the track range and its variance, `(range,
/// variance)`, when ≥ 2 channels lie within `side + tolerance` (plus their
/// timing slacks) of each other: the mean over its channels of each range
/// less its channel's offset (`offset_m`, variances `offset_var_m2`), with
/// the coarse lag error at the summed evidence.
fn measurement(
    rec: &PingRecord,
    config: &RangingConfig,
    pulse_s: f64,
    evidence: &impl Fn(f32) -> f64,
    offset_m: &[f64; CHANNELS],
    offset_var_m2: &[f64; CHANNELS],
) -> Option<(f64, f64)> {
    let (mut n, mut sum, mut e, mut var_o) = (0usize, 0.0, 0.0, 0.0);
    for (i, a) in rec.channels.iter().enumerate() {
        let Some(a) = a else { continue };
        n += 1;
        sum += a.range_m - offset_m[i];
        var_o += offset_var_m2[i];
        e += evidence(a.snr_db);
        // Pairwise as `consistency::enforce` checks.
        if rec.channels[i + 1..]
            .iter()
            .flatten()
            .any(|b| !consistency::agree(config, a, b))
        {
            return None;
        }
    }
    if n < 2 {
        return None;
    }
    let sigma = lag_error_m(config.sound_speed.m_per_s(), pulse_s, e);
    let nf = n as f64;
    Some((sum / nf, sigma * sigma + var_o / (nf * nf)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ranging::record::{ArrivalQuality, ChannelArrival};

    fn rec(ping: u64, ranges: [Option<f64>; 3]) -> PingRecord {
        PingRecord {
            ping,
            emission_s: ping as f64 * 0.2,
            channels: ranges.map(|r| {
                r.map(|range_m| ChannelArrival {
                    arrival_s: ping as f64 * 0.2 + range_m / 1500.0,
                    range_m,
                    snr_db: 10.0,
                    phase_rad: 0.0,
                    quality: ArrivalQuality::Good,
                })
            }),
        }
    }

    fn window(ping: u64) -> Window {
        crate::ranging::core::window_for(&config(), ping)
    }

    fn config() -> RangingConfig {
        let mut c = RangingConfig::default();
        c.gate.enabled = true;
        c
    }

    #[test]
    fn gamma_tail_inverts() {
        let union = ScanTail::default();
        for &p in &[1e-2, 1e-5, 1e-9] {
            let t = union.threshold(3, 1.0, p);
            assert!((gamma_tail(3, t) / p - 1.0).abs() < 1e-9);
        }
        // One channel: the exponential's own tail.
        assert!((union.threshold(1, 1.0, 1e-4) - 1e4f64.ln()).abs() < 1e-9);
    }

    #[test]
    fn bad_gate_settings_name_their_field() {
        for (field, f) in [
            (
                "gate.max_speed_m_s",
                (|c: &mut RangingConfig| c.gate.max_speed_m_s = -1.0) as fn(&mut _),
            ),
            ("gate.max_turn_rate_rad_s", |c: &mut RangingConfig| {
                c.gate.max_turn_rate_rad_s = f64::INFINITY
            }),
            ("gate.false_alarm_per_ping", |c: &mut RangingConfig| {
                c.gate.false_alarm_per_ping = 0.0
            }),
            ("gate.false_alarm_per_ping", |c: &mut RangingConfig| {
                c.gate.false_alarm_per_ping = f64::NAN
            }),
        ] {
            let mut c = config();
            f(&mut c);
            match c.validate() {
                Err(RangingError::BadDetection { field: got, .. }) => assert_eq!(got, field),
                other => panic!("{field}: {other:?}"),
            }
        }
        assert!(config().validate().is_ok());
    }

    #[test]
    fn lost_after_ten_misses() {
        assert_eq!(max_misses(), 10);
    }

    #[test]
    fn channel_floor_takes_the_lower_of_noise_and_the_fix() {
        // A strong fix: its channel at the 1e-3 quantile of the pulse, or
        // above what 10 noise lags reach with probability 1e-3.
        let noise = (10.0f64 / 1e-3).ln();
        assert!((channel_floor(400.0, 10.0) - noise).abs() < 1e-12);
        // A weak fix: (√λ − 3.09·√½)², far below the noise level.
        let weak = (10f64.sqrt() - 3.09 * 0.5f64.sqrt()).powi(2);
        assert!((channel_floor(10.0, 10.0) - weak).abs() < 1e-12);
        assert!(weak < 1.0);
        // Below the quantile's reach: no floor; no lag: one lag.
        assert_eq!(channel_floor(4.0, 10.0), 0.0);
        assert_eq!(channel_floor(-3.0, 10.0), 0.0);
        assert!((channel_floor(1e6, 0.0) - 1e3f64.ln()).abs() < 1e-12);
    }

    #[test]
    fn trusted_after_three_consistent_fixes_and_lost_after_misses() {
        let cfg = config();
        let mut t = Track::default();
        let ev = |s: f32| 10f64.powf(s as f64 / 10.0) * 40.0;
        for k in 0..3u64 {
            assert!(t.band(&window(k), &cfg, 4, &ScanTail::default()).is_none());
            let r = 50.0 + 0.3 * k as f64;
            t.observe(
                &rec(k, [Some(r), Some(r + 0.2), Some(r - 0.1)]),
                &cfg,
                2e-3,
                ev,
            );
        }
        let g = t
            .band(&window(3), &cfg, 4, &ScanTail::default())
            .expect("trusted");
        // Each channel's predicted range: the track's plus its offset.
        for (ch, d) in [0.0, 0.2, -0.1].into_iter().enumerate() {
            let r = 50.9 + d;
            assert!(g.lo_m + g.offset_m[ch] < r && g.hi_m + g.offset_m[ch] > r);
            // The offsets are measured to within their lag error.
            assert!(g.offset_sigma_m[ch] < 0.1, "{:?}", g.offset_sigma_m);
        }
        assert!((g.offset_m[1] - g.offset_m[0] - 0.2).abs() < 1e-9);
        assert!((g.offset_m[2] - g.offset_m[0] + 0.1).abs() < 1e-9);
        // Narrow: far fewer track ranges than the window's 2000 lags.
        assert!(g.cells < 40.0, "{}", g.cells);
        // The joint threshold keeps the ping's false-alarm probability over
        // the ranges searched (here by the union bound), below the window's
        // three channels at 13 dB (20 each) and above their noise mean (3).
        let pfa = cfg.gate.false_alarm_per_ping;
        for (k, t) in [(2, g.joint_ratio[0]), (3, g.joint_ratio[1])] {
            assert!((g.cells * gamma_tail(k, t) / pfa - 1.0).abs() < 1e-6);
        }
        // With the coarse filter's correlation (a 2 ms rectangle's 20 lags
        // a pulse), the first-exceedance bound: lower thresholds, at the
        // same probability.
        let tail = ScanTail::new(0.95f64.powi(2));
        let h = t.band(&window(3), &cfg, 4, &tail).expect("trusted");
        for k in 0..2 {
            assert!(h.joint_ratio[k] < g.joint_ratio[k] - 0.3, "{h:?} {g:?}");
        }
        assert!((tail.scan_tail(3, h.cells, h.joint_ratio[1]) / pfa - 1.0).abs() < 1e-6);
        assert!(g.joint_ratio[1] < 60.0 && g.joint_ratio[1] > 3.0);
        assert!(g.joint_ratio[0] < g.joint_ratio[1] && g.joint_ratio[0] > 2.0);
        for k in 3..13u64 {
            assert!(t.trusted(), "ping {k}");
            t.observe(&rec(k, [None; 3]), &cfg, 2e-3, ev);
        }
        assert!(!t.trusted());
    }

    #[test]
    fn a_channel_missing_from_the_first_fix_is_learned_later() {
        let cfg = config();
        let mut t = Track::default();
        let ev = |_: f32| 400.0;
        t.observe(&rec(0, [Some(50.0), Some(50.2), None]), &cfg, 2e-3, ev);
        let prior = t.offset_var_m2[2];
        assert!((prior - offset_prior_m2(&cfg)).abs() < 1e-12);
        for k in 1..4u64 {
            t.observe(
                &rec(k, [Some(50.0), Some(50.2), Some(49.8)]),
                &cfg,
                2e-3,
                ev,
            );
        }
        let g = t
            .band(&window(4), &cfg, 4, &ScanTail::default())
            .expect("trusted");
        assert!(g.offset_sigma_m[2] * g.offset_sigma_m[2] < prior / 10.0);
        // Channel 2 sits 0.3 m before channel 0 (the track's gauge is the
        // first fix's mean): within its measured error.
        let d = g.offset_m[2] - g.offset_m[0];
        assert!((d + 0.2).abs() < 3.0 * g.offset_sigma_m[2], "{d}");
    }

    #[test]
    fn a_fix_outside_the_gate_restarts_the_track() {
        let cfg = config();
        let mut t = Track::default();
        let ev = |_: f32| 400.0;
        for k in 0..4u64 {
            t.observe(&rec(k, [Some(50.0), Some(50.2), None]), &cfg, 2e-3, ev);
        }
        assert!(t.trusted());
        t.observe(&rec(4, [Some(80.0), Some(80.2), None]), &cfg, 2e-3, ev);
        assert!(!t.trusted());
        // A single channel is no fix: a miss, which ends a tentative track.
        t.observe(&rec(5, [Some(80.0), None, None]), &cfg, 2e-3, ev);
        assert_eq!(t, Track::default());
    }
}
