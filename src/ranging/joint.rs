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

use super::combine::Combiner;
use super::config::RangingConfig;
use super::consistency;
use super::decide::{Band, Decider, View, Window};
use super::record::{ChannelArrival, PingRecord, CHANNELS};

/// What one ping's decision carries over to the next.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct Memory {
    /// Each channel's arrival in the previous window (late-echo guard).
    pub prev_arrival_s: [Option<f64>; CHANNELS],
    /// Each channel's last trusted `(ping, range_m)` (continuity gate).
    pub last_good: [Option<(u64, f64)>; CHANNELS],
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
    for ch in 0..CHANNELS {
        rec.channels[ch] = decider.decide(&views[ch], w, prev[ch], None);
    }
    consistency::enforce(&mut rec, config, &mut |ch, lo_s, hi_s| {
        plain(decider, &views[ch], w, prev[ch], lo_s, hi_s)
    });
    combiner.complete(&mut rec, decider, views, w, &prev, config);
    combiner.vet(&mut rec, decider);
    consistency::gate(
        &mut rec,
        &memory.last_good,
        config,
        &mut |ch, lo_s, hi_s| plain(decider, &views[ch], w, prev[ch], lo_s, hi_s),
    );
    consistency::remember(&rec, &mut memory.last_good);
    for (p, a) in memory.prev_arrival_s.iter_mut().zip(rec.channels) {
        *p = a.map(|a| a.arrival_s);
    }
    rec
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
