//! The slow, obviously correct oracle: the whole capture in memory, every
//! coarse output computed from its textbook definition in f64 one lag at a
//! time, each window decided from scratch. It shares the per-window
//! decision rules with [`super::RangingCore`] (there is one definition of
//! what an arrival is) and replaces everything the streaming core adds for
//! speed: block ingestion, buffer compaction, the blocked/vectorised f32
//! correlators, window cutting. Tests assert both give the same records.

use super::coarse::Coarse;
use super::combine::Combiner;
use super::config::RangingConfig;
use super::core::{first_ping, sanitize, window_for};
use super::decide::{Decider, View};
use super::error::RangingError;
use super::joint::{decide_ping, Memory};
use super::record::{PingRecord, CHANNELS};

/// All complete pings of a planar capture, computed the slow way.
pub fn process(
    config: &RangingConfig,
    channels: [&[f32]; CHANNELS],
) -> Result<Vec<PingRecord>, RangingError> {
    config.validate()?;
    let n = channels[0].len();
    if channels.iter().any(|c| c.len() != n) {
        return Err(RangingError::ChannelLengthMismatch {
            a: channels[0].len(),
            b: channels[1].len(),
            c: channels[2].len(),
        });
    }
    let coarse = Coarse::new(
        &config.waveform,
        config.sample_rate_hz,
        config.detection.detector,
    );
    let mut decider = Decider::new(config, &coarse);
    let step = coarse.step() as i64;
    // Zeros before the first sample, as the streaming core keeps them, so
    // every region the decision reads lies inside the buffer.
    let pad = decider.pre_raw().max(0) as usize;
    let raws: Vec<Vec<f32>> = channels
        .iter()
        .map(|c| {
            core::iter::repeat(0.0)
                .take(pad)
                .chain(c.iter().map(|&x| sanitize(x)))
                .collect()
        })
        .collect();
    let mut combiner = Combiner::new(config, &decider);
    let mut memory = Memory::default();
    let mut out = Vec::new();
    let mut k = first_ping(config);
    loop {
        let w = window_for(config, k);
        if w.n1 + decider.post_raw() > n as i64 {
            break;
        }
        let (qa, qb) = decider.lag_range(&w);
        let q0 = qa - 2;
        let coarse_vals: Vec<Vec<f32>> = raws
            .iter()
            .map(|raw| {
                (q0..qb + 2)
                    .map(|q| {
                        if q * step + coarse.span() as i64 <= n as i64 {
                            coarse.naive(raw, -(pad as i64), q) as f32
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let view = |ch: usize| View {
            raw: &raws[ch],
            raw_base: -(pad as i64),
            coarse: &coarse_vals[ch],
            coarse_base: q0,
        };
        let views = [view(0), view(1), view(2)];
        let rec = decide_ping(&mut decider, &mut combiner, &views, &w, &mut memory, config);
        out.push(rec);
        k += 1;
    }
    Ok(out)
}
