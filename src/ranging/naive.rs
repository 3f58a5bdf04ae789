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
use super::front_end::FrontEnd;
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
    // The in-band front end by its definition (direct convolution in
    // f64); its last `delay` samples need inputs after the capture, which
    // the streaming core never has: windows end `delay` earlier.
    let front = FrontEnd::new(
        &config.waveform,
        config.sample_rate_hz,
        config.detection.clip_level,
        config.detection.in_band_front_end,
        1,
    );
    let delay = front.delay() as i64;
    // (The front end's test and region read `delay` samples before them.)
    let pad = (decider.pre_raw() + delay).max(0) as usize;
    let pad_with = |c: &[f32]| -> Vec<f32> {
        core::iter::repeat(0.0)
            .take(pad)
            .chain(c.iter().copied())
            .collect()
    };
    let raws: Vec<Vec<f32>> = channels
        .iter()
        .map(|c| pad_with(&c.iter().map(|&x| sanitize(x)).collect::<Vec<f32>>()))
        .collect();
    let fils: Vec<Vec<f32>> = channels
        .iter()
        .map(|c| {
            let clean: Vec<f32> = c.iter().map(|&x| sanitize(x)).collect();
            pad_with(&front.filter_whole(&clean))
        })
        .collect();
    let mut test = Vec::with_capacity(FrontEnd::test_scratch_len());
    let mut combiner = Combiner::new(config, &decider);
    let mut memory = Memory::new(config, &coarse);
    let mut out = Vec::new();
    let mut k = first_ping(config);
    loop {
        let w = window_for(config, k);
        if w.n1 + decider.post_raw() + delay > n as i64 {
            break;
        }
        let (qa, qb) = decider.lag_range(&w);
        let q0 = qa - 2;
        let filtered: Vec<bool> = (0..CHANNELS)
            .map(|ch| front.noise_below_band(&raws[ch], -(pad as i64), w.n0, w.n1, &mut test))
            .collect();
        // A filtered window's coarse outputs are those of the front end's
        // samples over the window's region, every lag whose samples it
        // holds (0 outside, as the streaming core's view reads them).
        let (ra, rb) = (w.n0 - decider.pre_raw(), w.n1 + decider.post_raw());
        let (qlo, qhi) = (
            ra.div_euclid(step) + (ra.rem_euclid(step) != 0) as i64,
            (rb - coarse.span() as i64).div_euclid(step),
        );
        let coarse_vals: Vec<Vec<f32>> = (0..CHANNELS)
            .map(|ch| {
                (q0..qb + 2)
                    .map(|q| {
                        if filtered[ch] {
                            if q >= qlo && q <= qhi {
                                coarse.naive(&fils[ch], -(pad as i64), q) as f32
                            } else {
                                0.0
                            }
                        } else if q * step + coarse.span() as i64 <= n as i64 {
                            coarse.naive(&raws[ch], -(pad as i64), q) as f32
                        } else {
                            0.0
                        }
                    })
                    .collect()
            })
            .collect();
        let view = |ch: usize| View {
            raw: if filtered[ch] { &fils[ch] } else { &raws[ch] },
            raw_base: -(pad as i64),
            coarse: &coarse_vals[ch],
            coarse_base: q0,
            white_noise_scale: if filtered[ch] {
                front.white_noise_scale()
            } else {
                1.0
            },
        };
        let views = [view(0), view(1), view(2)];
        let rec = decide_ping(&mut decider, &mut combiner, &views, &w, &mut memory, config);
        out.push(rec);
        k += 1;
    }
    Ok(out)
}
