//! The streaming ranging core: chunks of three channels in, one
//! [`PingRecord`] per emission out.
//!
//! Each channel keeps a linear buffer of raw samples and one of coarse
//! matched-filter outputs, both allocated in [`RangingCore::new`] and
//! compacted in place (the samples still needed move to the front), so the
//! push path never allocates. A push is cut at the exact sample where the
//! pending window becomes complete (window end + pulse + fit margins), the
//! window is decided, and the push goes on: the output does not depend on
//! how the stream is chunked.

use super::coarse::Coarse;
use super::combine::Combiner;
use super::config::RangingConfig;
use super::decide::{Decider, StreamMargins, View, Window};
use super::error::RangingError;
use super::front_end::FrontEnd;
use super::joint::{decide_ping, Memory};
use super::record::{PingRecord, CHANNELS};
use super::shape::{PulseShape, ShapeEstimate, ShapeEstimator};

/// Frames ingested per inner step.
const BLOCK: usize = 2048;
/// Magnitude non-finite or absurd samples are clamped to (full-scale units).
const SAMPLE_LIMIT: f32 = 1e6;

/// A sample as the core stores it: NaN → 0, ±inf and huge values clamped to
/// ±1e6 (far above the clip level, so left out of every fit).
#[inline]
pub(crate) fn sanitize(x: f32) -> f32 {
    if x.is_nan() {
        0.0
    } else {
        x.clamp(-SAMPLE_LIMIT, SAMPLE_LIMIT)
    }
}

/// Planar pushes need the three channels to have the same number of samples.
fn equal_lengths(a: usize, b: usize, c: usize) -> Result<(), RangingError> {
    if a == b && a == c {
        Ok(())
    } else {
        Err(RangingError::ChannelLengthMismatch { a, b, c })
    }
}

/// An i16 sample in full-scale units.
#[inline]
fn from_i16(x: i16) -> f32 {
    x as f32 * (1.0 / 32768.0)
}

#[derive(Debug)]
struct Channel {
    raw: Vec<f32>,
    raw_base: i64,
    /// The front end's output over the pending window's region
    /// (`ranging::front_end`), computed when the window needs it.
    fil: Vec<f32>,
    /// Absolute index of `fil[0]`.
    fil_base: i64,
    /// The coarse outputs of `fil` (every lag whose samples it holds).
    cfil: Vec<f32>,
    /// Lag of `cfil[0]`.
    cfil_base: i64,
    coarse: Vec<f32>,
    coarse_base: i64,
}

impl Channel {
    /// The decider's view: the filtered samples when `filtered`.
    fn view(&self, filtered: bool, white_noise_scale: f64) -> View<'_> {
        View {
            white_noise_scale: if filtered { white_noise_scale } else { 1.0 },
            raw: if filtered { &self.fil } else { &self.raw },
            raw_base: if filtered {
                self.fil_base
            } else {
                self.raw_base
            },
            coarse: if filtered { &self.cfil } else { &self.coarse },
            coarse_base: if filtered {
                self.cfil_base
            } else {
                self.coarse_base
            },
        }
    }
}

/// The streaming ranging core (see the module docs of [`crate::ranging`]).
#[derive(Debug)]
pub struct RangingCore {
    config: RangingConfig,
    coarse: Coarse,
    decider: Decider,
    combiner: Combiner,
    chans: [Channel; CHANNELS],
    frames: u64,
    first_ping: u64,
    window: Window,
    pad: i64,
    cap_raw: usize,
    cap_coarse: usize,
    sre: Vec<f32>,
    sim: Vec<f32>,
    carry: [f32; CHANNELS],
    carry_len: usize,
    max_chunk: usize,
    memory: Memory,
    /// The envelope estimator ([`PulseShape::Auto`]).
    shape: Option<ShapeEstimator>,
    /// The waveform the core starts from (the config's, or the initial
    /// template of [`PulseShape::Auto`]).
    initial_waveform: crate::waveform::Waveform,
    /// Scratch of [`Decider::set_waveform`].
    unit: Vec<f32>,
    /// The shape check's allowance while the initial template is in use
    /// (`ShapeEstimator::learning_tolerance`).
    learning_tolerance: f64,
    /// The in-band front end (`ranging::front_end`), run on a window's
    /// region when its test finds noise below the pulse's band.
    front: FrontEnd,
    /// Scratch of [`FrontEnd::noise_below_band`].
    test: Vec<f64>,
}

/// `config` with the shape check's allowance raised to `tolerance`.
fn learning(config: &RangingConfig, tolerance: f64) -> RangingConfig {
    let mut c = *config;
    c.detection.shape_tolerance = c.detection.shape_tolerance.max(tolerance as f32);
    c
}

pub(crate) fn window_for(config: &RangingConfig, ping: u64) -> Window {
    let emission_s = config.emission_s(ping);
    let start_s = emission_s + config.window_start_s;
    let end_s = start_s + config.window_len_s;
    let fs = config.sample_rate_hz;
    Window {
        ping,
        emission_s,
        start_s,
        end_s,
        n0: (start_s * fs).ceil() as i64,
        n1: (end_s * fs).ceil() as i64,
    }
}

/// First ping whose window starts at or after the first sample.
pub(crate) fn first_ping(config: &RangingConfig) -> u64 {
    let lead = config.first_emission_s + config.window_start_s;
    let mut k = if lead >= 0.0 {
        0
    } else {
        (-lead / config.interval_s).ceil() as u64
    };
    for _ in 0..4 {
        if window_for(config, k).n0 >= 0 {
            break;
        }
        k += 1;
    }
    k
}

impl RangingCore {
    /// Validates `config` and allocates every buffer the stream will need.
    pub fn new(config: RangingConfig) -> Result<RangingCore, RangingError> {
        config.validate()?;
        let mut config = config;
        let shape = (config.pulse_shape == PulseShape::Auto).then(|| {
            ShapeEstimator::new(
                &config.waveform,
                config.sample_rate_hz,
                config.detection.clip_level,
            )
        });
        if let Some(est) = &shape {
            config.waveform = est.initial();
        }
        let coarse = Coarse::new(
            &config.waveform,
            config.sample_rate_hz,
            config.detection.detector,
        );
        // With an estimator, buffers and margins are sized for the longest
        // shape it may choose, then the decider starts from the template.
        let sizing = match &shape {
            Some(est) => RangingConfig {
                waveform: est.longest(),
                ..config
            },
            None => config,
        };
        let mut decider = Decider::new(&sizing, &coarse);
        let mut unit = Vec::with_capacity(Decider::unit_len(&coarse));
        let learning_tolerance = shape.as_ref().map_or(0.0, |e| e.learning_tolerance());
        if shape.is_some() {
            decider.set_waveform(&learning(&config, learning_tolerance), &coarse, &mut unit);
        }
        let combiner = Combiner::new(&config, &decider);
        let front = FrontEnd::new(
            &config.waveform,
            config.sample_rate_hz,
            config.detection.clip_level,
            config.detection.in_band_front_end,
            BLOCK,
        );
        let step = coarse.step() as i64;
        let span = coarse.span() as i64;
        // The front end's delay: windows complete that many frames later,
        // so the raw and coarse buffers hold that much more.
        let delay = front.delay() as i64;
        // The stream's margins, a named sum of the decision's spans
        // (`decide::StreamMargins`), checked against what they must hold.
        let window_samples = (config.window_len_s * config.sample_rate_hz).ceil() as i64;
        let margins = StreamMargins::new(
            &decider.buffers(),
            window_samples,
            span,
            step,
            BLOCK as i64,
            delay,
        );
        debug_assert_eq!(
            margins.fits(
                &decider.buffers(),
                window_samples,
                span,
                step,
                BLOCK as i64,
                delay
            ),
            Ok(())
        );
        let (pad, cap_raw, cap_coarse) = (
            margins.pad,
            margins.cap_raw as usize,
            margins.cap_coarse as usize,
        );
        // Built one by one: `Vec::clone` would not keep the capacity.
        let chan = || Channel {
            raw: Vec::with_capacity(cap_raw.max(pad as usize)),
            raw_base: 0,
            fil: Vec::with_capacity(cap_raw),
            fil_base: 0,
            cfil: Vec::with_capacity(cap_coarse),
            cfil_base: 0,
            coarse: Vec::with_capacity(cap_coarse),
            coarse_base: 0,
        };
        let max_chunk = BLOCK / step as usize + 2;
        let scratch = coarse.scratch_len(max_chunk);
        let fp = first_ping(&config);
        let memory = Memory::new(&config, &coarse);
        let mut core = RangingCore {
            window: window_for(&config, fp),
            first_ping: fp,
            config,
            coarse,
            decider,
            combiner,
            chans: [chan(), chan(), chan()],
            frames: 0,
            pad,
            cap_raw,
            cap_coarse,
            sre: vec![0.0; scratch],
            sim: vec![0.0; scratch],
            carry: [0.0; CHANNELS],
            carry_len: 0,
            max_chunk,
            memory,
            shape,
            initial_waveform: config.waveform,
            unit,
            learning_tolerance,
            front,
            test: Vec::with_capacity(FrontEnd::test_scratch_len()),
        };
        core.reset();
        Ok(core)
    }

    /// The configuration the core runs with: the one it was built with,
    /// except that with [`PulseShape::Auto`] `waveform` is the shape in use
    /// (the initial template, then the estimate).
    pub fn config(&self) -> &RangingConfig {
        &self.config
    }

    /// What [`PulseShape::Auto`] has found so far (`None` before the
    /// estimate is complete, and with [`PulseShape::Given`]).
    pub fn shape(&self) -> Option<ShapeEstimate> {
        self.shape.as_ref().and_then(ShapeEstimator::result)
    }

    /// [`RangingCore::shape`], or else the estimate from the detections
    /// seen so far (for a caller that reached the end of a capture before
    /// the estimate had its information).
    pub fn shape_so_far(&self) -> Option<ShapeEstimate> {
        self.shape
            .as_ref()
            .and_then(|e| e.estimate_now(self.window.ping))
    }

    /// Windows decided inside a track gate so far (`ranging::gate`; 0
    /// unless `RangingConfig::gate` is on).
    pub fn gated_pings(&self) -> u64 {
        self.memory.gated
    }

    /// Complete frames (one sample of each channel) pushed so far.
    pub fn frames_seen(&self) -> u64 {
        self.frames
    }

    /// Back to the state right after [`RangingCore::new`], without allocating.
    pub fn reset(&mut self) {
        let step = self.coarse.step() as i64;
        for ch in &mut self.chans {
            ch.raw.clear();
            ch.raw.resize(self.pad as usize, 0.0);
            ch.fil.clear();
            ch.raw_base = -self.pad;
            ch.coarse.clear();
            ch.coarse_base = ch.raw_base.div_euclid(step);
        }
        self.frames = 0;
        self.window = window_for(&self.config, self.first_ping);
        self.carry_len = 0;
        self.memory = Memory {
            tail: self.memory.tail,
            ..Memory::default()
        };
        if let Some(est) = &mut self.shape {
            est.reset();
            self.config.waveform = self.initial_waveform;
            self.decider.set_waveform(
                &learning(&self.config, self.learning_tolerance),
                &self.coarse,
                &mut self.unit,
            );
        }
    }

    /// Planar f32 (full scale ±1.0). The slices must have equal lengths.
    pub fn push_planar_f32(
        &mut self,
        a: &[f32],
        b: &[f32],
        c: &[f32],
        sink: &mut impl FnMut(&PingRecord),
    ) -> Result<(), RangingError> {
        equal_lengths(a.len(), b.len(), c.len())?;
        let src = [a, b, c];
        self.drive(a.len(), sink, |ch, from, to, out| {
            out.extend(src[ch][from..to].iter().map(|&x| sanitize(x)));
        });
        Ok(())
    }

    /// Planar i16 (full scale ±32768). The slices must have equal lengths.
    pub fn push_planar_i16(
        &mut self,
        a: &[i16],
        b: &[i16],
        c: &[i16],
        sink: &mut impl FnMut(&PingRecord),
    ) -> Result<(), RangingError> {
        equal_lengths(a.len(), b.len(), c.len())?;
        let src = [a, b, c];
        self.drive(a.len(), sink, |ch, from, to, out| {
            out.extend(src[ch][from..to].iter().map(|&x| from_i16(x)));
        });
        Ok(())
    }

    /// Interleaved f32 A,B,C,A,B,C…; any length (a partial frame is carried
    /// to the next call). Nothing to fail: every length and every sample
    /// value is accepted (NaN, ±inf and |x| > 10⁶ are sanitized and counted
    /// as clipped), unlike the planar pushes, which reject channels of
    /// unequal length.
    pub fn push_interleaved_f32(&mut self, samples: &[f32], sink: &mut impl FnMut(&PingRecord)) {
        self.push_interleaved(samples, sink, sanitize);
    }

    /// Interleaved i16 A,B,C,A,B,C…; any length (a partial frame is carried
    /// to the next call). Nothing to fail (see
    /// [`RangingCore::push_interleaved_f32`]).
    pub fn push_interleaved_i16(&mut self, samples: &[i16], sink: &mut impl FnMut(&PingRecord)) {
        self.push_interleaved(samples, sink, from_i16);
    }

    fn push_interleaved<T: Copy>(
        &mut self,
        samples: &[T],
        sink: &mut impl FnMut(&PingRecord),
        conv: impl Fn(T) -> f32,
    ) {
        let mut rest = samples;
        if self.carry_len > 0 {
            while self.carry_len < CHANNELS && !rest.is_empty() {
                self.carry[self.carry_len] = conv(rest[0]);
                self.carry_len += 1;
                rest = &rest[1..];
            }
            if self.carry_len < CHANNELS {
                return;
            }
            let frame = self.carry;
            self.carry_len = 0;
            self.drive(1, sink, |ch, _, _, out| out.push(frame[ch]));
        }
        let frames = rest.len() / CHANNELS;
        let body = &rest[..frames * CHANNELS];
        self.drive(frames, sink, |ch, from, to, out| {
            out.extend(
                body[from * CHANNELS..to * CHANNELS]
                    .chunks_exact(CHANNELS)
                    .map(|f| conv(f[ch])),
            );
        });
        for &x in &rest[frames * CHANNELS..] {
            self.carry[self.carry_len] = conv(x);
            self.carry_len += 1;
        }
    }

    /// Samples stored per channel: the frames pushed less the front end's
    /// delay (output `n` of the front end needs input `n + delay`).
    fn stored(&self) -> i64 {
        self.frames as i64 - self.front.delay() as i64
    }

    /// Ingests `total` frames in blocks that end exactly where the pending
    /// window becomes complete; `fill(ch, from, to, out)` appends frames
    /// `[from, to)` of channel `ch` to `out`.
    fn drive(
        &mut self,
        total: usize,
        sink: &mut impl FnMut(&PingRecord),
        fill: impl Fn(usize, usize, usize, &mut Vec<f32>),
    ) {
        let mut done = 0;
        loop {
            while self.stored() >= self.window.n1 + self.decider.post_raw() {
                self.finish_window(sink);
            }
            if done == total {
                break;
            }
            let until = (self.window.n1 + self.decider.post_raw() - self.stored()).max(1) as usize;
            let take = (total - done).min(until).min(BLOCK);
            for ch in 0..CHANNELS {
                self.make_room(ch, take);
                fill(ch, done, done + take, &mut self.chans[ch].raw);
            }
            self.frames += take as u64;
            for ch in 0..CHANNELS {
                self.update_coarse(ch);
            }
            done += take;
        }
    }

    /// Drops samples no longer needed so that `incoming` more fit.
    fn make_room(&mut self, ch: usize, incoming: usize) {
        let step = self.coarse.step() as i64;
        let (qa, _) = self.decider.lag_range(&self.window);
        let self_frames = self.frames as i64;
        let delay = self.front.delay() as i64;
        let chan = &mut self.chans[ch];
        let c_next = chan.coarse_base + chan.coarse.len() as i64;
        if chan.raw.len() + incoming > self.cap_raw {
            let keep = (self.window.n0 - self.decider.pre_raw() - delay).min(c_next * step);
            let drop = (keep - chan.raw_base).clamp(0, chan.raw.len() as i64) as usize;
            chan.raw.copy_within(drop.., 0);
            chan.raw.truncate(chan.raw.len() - drop);
            chan.raw_base += drop as i64;
        }
        let span = self.coarse.span() as i64;
        let q_last = (self_frames + incoming as i64 - span).div_euclid(step);
        let new_coarse = (q_last - c_next + 1).max(0) as usize;
        if chan.coarse.len() + new_coarse > self.cap_coarse {
            let keep = (qa - 2).min(c_next);
            let drop = (keep - chan.coarse_base).clamp(0, chan.coarse.len() as i64) as usize;
            chan.coarse.copy_within(drop.., 0);
            chan.coarse.truncate(chan.coarse.len() - drop);
            chan.coarse_base += drop as i64;
        }
    }

    /// Computes every coarse output whose samples have all arrived.
    fn update_coarse(&mut self, ch: usize) {
        let step = self.coarse.step() as i64;
        let span = self.coarse.span() as i64;
        let chan = &mut self.chans[ch];
        let c_next = chan.coarse_base + chan.coarse.len() as i64;
        let q_last = (self.frames as i64 - span).div_euclid(step);
        if q_last < c_next {
            return;
        }
        let mut q = c_next;
        while q <= q_last {
            let count = ((q_last - q + 1) as usize).min(self.max_chunk);
            let start = (q * step - chan.raw_base) as usize;
            let len = chan.coarse.len();
            chan.coarse.resize(len + count, 0.0);
            self.coarse.compute(
                &chan.raw[start..],
                &mut chan.coarse[len..],
                &mut self.sre,
                &mut self.sim,
            );
            q += count as i64;
        }
    }

    /// Decides the pending window on all channels and emits its record.
    fn finish_window(&mut self, sink: &mut impl FnMut(&PingRecord)) {
        let w = self.window;
        // Per channel: the front end's samples when the window holds noise
        // below the pulse's band (`FrontEnd::noise_below_band`), else the
        // raw ones, with the coarse outputs of the samples it reads.
        let mut filtered = [false; CHANNELS];
        let (a, b) = (
            w.n0 - self.decider.pre_raw(),
            w.n1 + self.decider.post_raw(),
        );
        for (ch, f) in filtered.iter_mut().enumerate() {
            let c = &mut self.chans[ch];
            *f = self
                .front
                .noise_below_band(&c.raw, c.raw_base, w.n0, w.n1, &mut self.test);
            if *f {
                self.front
                    .filter_region(&c.raw, c.raw_base, a, b, &mut c.fil);
                c.fil_base = a;
                // Its coarse outputs: every lag whose samples `fil` holds.
                let (step, span) = (self.coarse.step() as i64, self.coarse.span() as i64);
                let qlo = a.div_euclid(step) + (a.rem_euclid(step) != 0) as i64;
                let qhi = (b - span).div_euclid(step);
                c.cfil.clear();
                c.cfil_base = qlo;
                let mut q = qlo;
                while q <= qhi {
                    let count = ((qhi - q + 1) as usize).min(self.max_chunk);
                    let len = c.cfil.len();
                    c.cfil.resize(len + count, 0.0);
                    self.coarse.compute(
                        &c.fil[(q * step - a) as usize..],
                        &mut c.cfil[len..],
                        &mut self.sre,
                        &mut self.sim,
                    );
                    q += count as i64;
                }
            }
        }
        let scale = self.front.white_noise_scale();
        let views = [0, 1, 2].map(|ch| self.chans[ch].view(filtered[ch], scale));
        let rec = decide_ping(
            &mut self.decider,
            &mut self.combiner,
            &views,
            &w,
            &mut self.memory,
            &self.config,
        );
        sink(&rec);
        if let Some(est) = &mut self.shape {
            let raws = [0, 1, 2].map(|ch| (&self.chans[ch].raw[..], self.chans[ch].raw_base));
            if let Some(wf) = est.observe(&rec, raws) {
                self.config.waveform = wf;
                self.decider
                    .set_waveform(&self.config, &self.coarse, &mut self.unit);
            }
        }
        self.window = window_for(&self.config, w.ping + 1);
    }
}

#[cfg(test)]
mod margin_tests {
    //! The stream buffers' capacities (`decide::StreamMargins`, no
    //! headroom) hold what compaction leaves in them: streamed with the
    //! in-band front end filtering (a window whose noise sits below the
    //! band), in chunks from one frame to several blocks, no buffer ever
    //! outgrows its capacity.
    use super::*;

    /// White noise (σ = 0.01) under a 300 Hz tonal 20 dB above it, a 1 ms
    /// 10 kHz pulse every ping: seeded (`crate::rng`), three channels alike.
    fn capture(fs: f64, seconds: f64) -> Vec<f32> {
        let n = (seconds * fs) as usize;
        let mut rng = crate::rng::Rng::new(9);
        (0..n)
            .map(|i| {
                let t = i as f64 / fs;
                let g = rng.gaussian();
                let local = t % 0.2 - 0.031;
                let pulse = if (0.0..1e-3).contains(&local) {
                    0.05 * (2.0 * std::f64::consts::PI * 10e3 * local).sin()
                } else {
                    0.0
                };
                let ship = 0.1 * (2.0 * std::f64::consts::PI * 300.0 * t).sin();
                (0.01 * g + ship + pulse) as f32
            })
            .collect()
    }

    #[test]
    fn stream_buffers_never_outgrow_their_capacities() {
        for fs in [40e3, 48e3, 96e3] {
            let config = RangingConfig {
                sample_rate_hz: fs,
                ..RangingConfig::default()
            };
            let x = capture(fs, 1.1);
            let mut core = RangingCore::new(config).unwrap();
            let delay = core.front.delay() as i64;
            assert!(delay > 2, "fs {fs}: the front end is on");
            let caps = |c: &RangingCore| {
                c.chans
                    .iter()
                    .map(|ch| {
                        [
                            ch.raw.capacity(),
                            ch.fil.capacity(),
                            ch.coarse.capacity(),
                            ch.cfil.capacity(),
                        ]
                    })
                    .collect::<Vec<_>>()
            };
            let before = caps(&core);
            let buf = core.decider.buffers();
            let ws = (config.window_len_s * fs).ceil() as i64;
            // What the check required before session 9: one front-end
            // delay, not two, on top of the window's raw samples.
            let (span, step) = (core.coarse.span() as i64, core.coarse.step() as i64);
            let old_raw_need = StreamMargins::window_case(&buf, ws, 0)
                .max(StreamMargins::coarse_case(span, step, BLOCK as i64))
                + delay;
            for chunk in [1usize, 997, 2048, 5000] {
                core.reset();
                let (mut max_raw, mut filtered, mut pings) = (0usize, false, 0usize);
                for part in x.chunks(chunk) {
                    core.push_planar_f32(part, part, part, &mut |_| pings += 1)
                        .unwrap();
                    for ch in &core.chans {
                        max_raw = max_raw.max(ch.raw.len());
                        filtered |= !ch.fil.is_empty();
                    }
                }
                assert_eq!(caps(&core), before, "fs {fs}, chunks of {chunk}");
                assert!(pings >= 4, "fs {fs}: {pings} pings");
                assert!(filtered, "fs {fs}: the front end filtered a window");
                if chunk == 1 {
                    // Frame by frame the buffer is seen at a window's
                    // completion: the front end's delay either side of
                    // the window's region, more than the old check held.
                    assert!(max_raw as i64 > old_raw_need, "fs {fs}: {max_raw}");
                }
            }
        }
    }
}
