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
//! With a trusted track and `RangingConfig::gate` on, steps 1–3 are first
//! tried inside the track's gate (`gate`): each channel at the gate's
//! channel threshold, the same consistency check, then the fix must carry
//! the gate's joint threshold with ≥ 2 channels. A gate that finds no fix
//! leaves the window to steps 1–3 as without a gate. Then the track takes
//! the ping.

use super::combine::Combiner;
use super::config::RangingConfig;
use super::consistency;
use super::decide::{Band, Decider, View, Window};
use super::gate::{GateBand, Track};
use super::record::{ChannelArrival, PingRecord, CHANNELS};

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
        .band(w, config, decider.pulse_samples(), decider.step())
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

/// Steps 1–2 inside the gate `g`, then the joint threshold: fewer than two
/// channels, or a summed evidence below `g.joint_ratio`, leave `rec` empty.
fn gated_fix(
    decider: &mut Decider,
    views: &[View; CHANNELS],
    w: &Window,
    prev: &[Option<f64>; CHANNELS],
    g: &GateBand,
    config: &RangingConfig,
    rec: &mut PingRecord,
) {
    for ch in 0..CHANNELS {
        rec.channels[ch] =
            decider.decide_gated(&views[ch], w, prev[ch], g.lo_s, g.hi_s, g.channel_ratio);
    }
    consistency::enforce(rec, config, &mut |ch, lo_s, hi_s| {
        let (lo, hi) = (lo_s.max(g.lo_s), hi_s.min(g.hi_s));
        if hi <= lo {
            return None;
        }
        decider.decide_gated(&views[ch], w, prev[ch], lo, hi, g.channel_ratio)
    });
    let evidence: f64 = rec
        .channels
        .iter()
        .flatten()
        .map(|a| decider.evidence(a.snr_db))
        .sum();
    if rec.detected_count() < 2 || evidence < g.joint_ratio {
        rec.channels = [None; CHANNELS];
    }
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
