//! One ping across the three channels: the per-channel decisions, then the
//! cross-channel passes, in the one order the streaming core and the naive
//! oracle share.
//!
//! 1. Each channel is decided on its own (`decide`).
//! 2. Cross-channel consistency (`consistency::enforce`, Eq. (1)–(3) of
//!    Li et al. 2023 used to choose among candidates).
//! 3. Channels that missed the ping are completed with the others' help,
//!    and a ping heard only doubtfully is vetted as a combined detection
//!    (`combine`).
//! 4. The continuity gate (`consistency::gate`), then the channel memories.
//!
//! With a trusted track and `RangingConfig::gate` on, the ping is first
//! detected jointly inside the track's gate (`gate`): the three channels'
//! coarse statistics summed where each track range puts each channel's
//! arrival, against the gate's joint threshold; then each channel decided
//! around its arrival at the best range, the same consistency check, ≥ 2
//! channels. A gate that finds no fix leaves the window to steps 1–3 as
//! without a gate. Then the track takes the ping.

use super::coarse::Coarse;
use super::combine::Combiner;
use super::config::RangingConfig;
use super::consistency;
use super::decide::{Band, Decider, View, Window};
use super::gate::{self, GateBand, Track};
use super::record::{ChannelArrival, PingRecord, CHANNELS};
use super::scan_tail::ScanTail;

/// What one ping's decision carries over to the next.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Memory {
    /// Each channel's arrival in the previous window (late-echo guard).
    pub prev_arrival_s: [Option<f64>; CHANNELS],
    /// Each channel's last trusted ranges (continuity gate).
    pub trusted: consistency::Trusted,
    /// The range track of the gate (`gate`).
    pub track: Track,
    /// Windows decided inside a track gate so far.
    pub gated: u64,
    /// The false-alarm bound the gate's threshold solves (`scan_tail`):
    /// tabulated for the coarse filter's adjacent-lag correlation when the
    /// gate is on, the union bound otherwise.
    pub tail: ScanTail,
}

impl Memory {
    /// A fresh memory for a stream of `config` through `coarse`.
    pub fn new(config: &RangingConfig, coarse: &Coarse) -> Memory {
        Memory {
            tail: if config.gate.enabled {
                ScanTail::new(coarse.adjacent_lag_correlation())
            } else {
                ScanTail::default()
            },
            ..Memory::default()
        }
    }
}

/// Decides window `w` on the three channels' `views`.
pub(crate) fn decide_ping(
    decider: &mut Decider,
    combiner: &mut Combiner,
    views: &[View; CHANNELS],
    w: &Window,
    memory: &mut Memory,
    config: &RangingConfig,
) -> PingRecord {
    let prev = memory.prev_arrival_s;
    let mut rec = PingRecord {
        ping: w.ping,
        emission_s: w.emission_s,
        channels: [None; CHANNELS],
    };
    let gated = memory
        .track
        .band(w, config, decider.step(), &memory.tail)
        .map(|g| {
            memory.gated += 1;
            gated_fix(decider, views, w, &prev, &g, config, &mut rec);
            rec.detected_count() >= 2
        });
    if gated != Some(true) {
        rec.channels = [None; CHANNELS];
        for ch in 0..CHANNELS {
            rec.channels[ch] = decider.decide(&views[ch], w, prev[ch], None);
        }
        consistency::enforce(&mut rec, config, &mut |ch, lo_s, hi_s| {
            plain(decider, &views[ch], w, prev[ch], lo_s, hi_s)
        });
        combiner.complete(&mut rec, decider, views, w, &prev, config);
        combiner.vet(&mut rec, decider);
    }
    consistency::gate(&mut rec, &memory.trusted, config, &mut |ch, lo_s, hi_s| {
        plain(decider, &views[ch], w, prev[ch], lo_s, hi_s)
    });
    consistency::remember(&rec, config, &mut memory.trusted);
    for (p, a) in memory.prev_arrival_s.iter_mut().zip(rec.channels) {
        *p = a.map(|a| a.arrival_s);
    }
    if config.gate.enabled {
        let pulse_s = decider.pulse_samples() as f64 / config.sample_rate_hz;
        memory
            .track
            .observe(&rec, config, pulse_s, |snr| decider.evidence(snr));
    }
    rec
}

/// The track gate's joint detection (`ranging::gate`): the channels'
/// coarse statistics summed at the arrivals each track range in `g` puts
/// them at (each channel at its predicted offset), maximised over the
/// ranges; above `g.joint_ratio` each channel is decided in a band around
/// its arrival at that range (single-path fit, its own floor), then the
/// same consistency check. Fewer than two channels leave `rec` empty.
fn gated_fix(
    decider: &mut Decider,
    views: &[View; CHANNELS],
    w: &Window,
    prev: &[Option<f64>; CHANNELS],
    g: &GateBand,
    config: &RangingConfig,
    rec: &mut PingRecord,
) {
    let c = config.sound_speed.m_per_s();
    let fs = config.sample_rate_hz;
    let step = decider.step().max(1) as f64;
    let lag_m = c * step / fs;
    let (qa, qb) = decider.lag_range(w);
    // A channel without a noise level (a dead channel, all zeros) holds no
    // evidence: the others are summed against their own threshold.
    let mut noise = [0.0; CHANNELS];
    let mut live = [false; CHANNELS];
    for ch in 0..CHANNELS {
        noise[ch] = decider.coarse_noise(&views[ch], qa, qb);
        live[ch] = noise[ch].is_finite() && noise[ch] > 0.0;
    }
    let n_live = live.iter().filter(|&&l| l).count();
    let joint_ratio = match n_live {
        2 => g.joint_ratio[0],
        3 => g.joint_ratio[1],
        _ => return,
    };
    // Each channel's statistic at the lag its arrival at `range_m` falls on
    // (a marked lag, NaN, holds no evidence).
    let at = |ch: usize, range_m: f64| {
        let q = (g.arrival_s(ch, range_m, w.emission_s, c) * fs / step).round() as i64;
        let x = views[ch].coarse_at(q) as f64 / noise[ch];
        if !live[ch] || x.is_nan() {
            0.0
        } else {
            x
        }
    };
    let mut best = (f64::NEG_INFINITY, g.lo_m, [0.0; CHANNELS]);
    for k in 0..g.cells as usize {
        let range_m = g.lo_m + k as f64 * lag_m;
        let each: [f64; CHANNELS] = std::array::from_fn(|ch| at(ch, range_m));
        let sum: f64 = each.iter().sum();
        if sum > best.0 {
            best = (sum, range_m, each);
        }
    }
    let (sum, range_m, each) = best;
    if !sum.is_finite() || sum < joint_ratio {
        return;
    }
    // Where each channel's arrival lies: the joint peak's lag error at the
    // fix's evidence (the sum less its noise mean) and the offset's own.
    let pulse_s = decider.pulse_samples() as f64 / fs;
    let joint_m = gate::lag_error_m(c, pulse_s, sum - n_live as f64);
    let mut bands = [(0.0, 0.0); CHANNELS];
    let mut floors = [0.0; CHANNELS];
    let mut priors = [(0.0, 1.0); CHANNELS];
    // A channel decided in `[lo_s, hi_s)` (inside its band): at its most
    // probable lag given the fix, when the band's highest statistic reaches
    // its floor. The fit need explain nothing more (ratio 0): the joint
    // test has found the pulse.
    let lags_per_s = fs / step;
    let channel = |decider: &mut Decider, ch: usize, lo_s: f64, hi_s: f64, prior, floor| {
        let (lag, top) = prior_lag(&views[ch], noise[ch], (lo_s, hi_s), prior, lags_per_s)?;
        if top < floor {
            return None;
        }
        decider.decide_gated(&views[ch], w, prev[ch], lo_s, hi_s, 0.0, lag)
    };
    for ch in (0..CHANNELS).filter(|&ch| live[ch]) {
        let sigma_m = joint_m.hypot(g.offset_sigma_m[ch]);
        let h_m = gate::GATE_SIGMAS * sigma_m + 0.5 * lag_m;
        let t = g.arrival_s(ch, range_m, w.emission_s, c);
        bands[ch] = (t - h_m / c, t + h_m / c);
        // The channel's floor (`gate::channel_floor`): what noise alone
        // reaches in its band, or the 1e-3 quantile of its statistic under
        // the pulse the other channels carry, whichever is lower.
        let others: f64 = (0..CHANNELS)
            .filter(|&j| j != ch && live[j])
            .map(|j| each[j] - 1.0)
            .sum();
        let lags = (2.0 * h_m / lag_m).ceil() + 1.0;
        floors[ch] = gate::channel_floor(others / (n_live - 1) as f64, lags);
        priors[ch] = (t * lags_per_s, sigma_m / c * lags_per_s);
        let (lo_s, hi_s) = bands[ch];
        rec.channels[ch] = channel(decider, ch, lo_s, hi_s, priors[ch], floors[ch]);
    }
    consistency::enforce(rec, config, &mut |ch, lo_s, hi_s| {
        let (lo, hi) = (lo_s.max(bands[ch].0), hi_s.min(bands[ch].1));
        if !live[ch] || hi <= lo {
            return None;
        }
        channel(decider, ch, lo, hi, priors[ch], floors[ch])
    });
    if rec.detected_count() < 2 {
        rec.channels = [None; CHANNELS];
    }
}

/// The channel's most probable coarse lag in `band` (s) given the joint
/// fix, and the band's highest statistic: `(lag, highest)`, `None` when the
/// band holds no lag. For a pulse of unknown amplitude and phase the log
/// likelihood ratio at lag `l` is its coarse statistic `P(l)` (power over
/// the noise mean; under noise alone `ln Λ ~ χ²(2)/2`, the unit
/// exponential); the fix puts the arrival at `prior = (centre, sd)`, in
/// lags, Gaussian. So the lag maximises `P(l) − (l − centre)²/(2 sd²)`.
/// `lags_per_s` converts the band to lags.
fn prior_lag(
    view: &View,
    noise: f64,
    band: (f64, f64),
    prior: (f64, f64),
    lags_per_s: f64,
) -> Option<(i64, f64)> {
    let (a, b) = (
        (band.0 * lags_per_s).ceil() as i64,
        (band.1 * lags_per_s).floor() as i64,
    );
    let (centre, sd) = (prior.0, prior.1.max(f64::MIN_POSITIVE));
    let mut best: Option<(i64, f64)> = None;
    let mut highest = f64::NEG_INFINITY;
    for q in a..=b {
        let p = view.coarse_at(q) as f64 / noise;
        if p.is_nan() {
            continue;
        }
        highest = highest.max(p);
        let d = (q as f64 - centre) / sd;
        let score = p - 0.5 * d * d;
        if best.map_or(true, |(_, s)| score > s) {
            best = Some((q, score));
        }
    }
    best.map(|(q, _)| (q, highest))
}

/// A second pass at the usual threshold, restricted to `[lo_s, hi_s)`.
fn plain(
    decider: &mut Decider,
    view: &View,
    w: &Window,
    prev_arrival_s: Option<f64>,
    lo_s: f64,
    hi_s: f64,
) -> Option<ChannelArrival> {
    let band = Band {
        lo_s,
        hi_s,
        confirm: false,
    };
    decider.decide(view, w, prev_arrival_s, Some(band))
}
