//! The in-band front end: a zero-phase high-pass that takes out of every
//! channel what varies slowly compared with the carrier (ship noise: its
//! broadband part below a few hundred Hz and its machinery tonals below
//! ≈ 2 kHz, issue 8 item 4) before the decider's statistics see them.
//!
//! Why: every later stage models the noise as white. The coarse matched
//! filter is narrow-band and hardly sees ship noise, but the raw-sample
//! noise variance, the exact fits' residuals and their shape checks are
//! broadband: ship noise 20 dB over the floor below an 800 Hz corner (a
//! second-order roll-off, so still at the floor's level near 5 kHz) raised
//! the raw-sample variance ≈ 4× and left coloured residuals, and 1 harbour
//! channel-ping in 3 was missed (`docs/ranging.md`, "Harbour noise").
//!
//! The filter. `B` is the moving mean over one carrier period,
//! `M = round(fs / f0)` samples: its response `B(f) = sin(πfM/fs) /
//! (M·sin(πf/fs))` is 1 at DC and has its first null at `fs/M ≈ f0`, so it
//! passes what is slow compared with the carrier and (exactly at fs = 4·f0)
//! nothing of the carrier itself. `L = B∘B` is a triangle of 2M − 1 taps,
//! symmetric (delay M − 1, an integer), a low-pass with `L(f) = B(f)²`.
//! Kaiser–Hamming sharpening, `S = 3L² − 2L³`, keeps it a low-pass but
//! flat at both ends (`1 − S = (1 − L)²(1 + 2L)`, `S ≈ 3L²` where L is
//! small), and the front end is its complement `F = δ − S`:
//! `F(f) = 1 − 3B⁴ + 2B⁶`, zero phase (delay `3(M − 1)` samples,
//! compensated: output sample `n` is the filtered sample `n`), rising as f⁴
//! from DC (80 dB/decade), scaled so the carrier passes with gain 1. At
//! fs = 4·f0 (M = 4): −59 dB at 800 Hz, −28 dB at 2 kHz, −4 dB at f0/2;
//! within 0.05 % of 1 at f0 ± 1 kHz, 1.2 % at ± 2 kHz (the pulse's main lobe
//! and first sidelobes: a first try, `(1 − B²)²`, was off by 2–3 % at
//! ± 1 kHz and took the open class's RMSE from 1.04 to 1.90 × the CRB).
//! The same shape relative to f0 at every rate (M = 5 at 48 kHz, 10 at
//! 96 kHz). White noise keeps ≈ 72 % (40 kHz) to 89 % (96 kHz) of its
//! variance, the loss outside the pulse's band: the in-band floor, the
//! matched filter's SNR and the CRB do not change.
//!
//! Cost: six M-term sums per sample (vectorised over a block), no
//! allocation after construction; every output is the same expression of
//! its own inputs whatever the chunking.
//!
//! Clipped samples keep their censored-data meaning (|s| ≥ clip, see
//! `DetectionConfig::clip_level`) only unfiltered: an output whose support
//! (`±3(M − 1)` samples) holds a clipped input is the input itself, so the
//! decider still finds the clipped samples at the clip level and treats
//! them as it does without the front end. Only tone pulses are filtered
//! (a chirp's band is not one carrier's); with `DetectionConfig::
//! in_band_front_end` off, or for a chirp, the front end is the identity.
//!
//! When it is used: per channel and window, only when the window holds
//! noise below the pulse's band ([`FrontEnd::noise_below_band`], a test
//! with a 1e-4 false-alarm rate in white noise); the core then filters the
//! window's region on demand ([`FrontEnd::filter_region`]) with its coarse
//! outputs, and otherwise decides on the raw samples exactly as without
//! the front end.

use crate::waveform::{Modulation, Waveform};

/// The front end of one channel (see the module docs).
#[derive(Clone, Debug)]
pub(crate) struct FrontEnd {
    /// Moving-mean length, samples (0: identity).
    m: usize,
    /// Group delay `3(M − 1)`, samples.
    delay: usize,
    /// 1/M.
    inv_m: f32,
    /// Output scale: 1 / F(f0).
    gain: f32,
    /// |input| at or above this is clipped (bypass, see the module docs).
    clip: f32,
    /// Inputs since reset.
    seen: u64,
    /// Absolute index of the last clipped input.
    last_clip: i64,
    /// The last `delay` inputs, then the block.
    x: Vec<f32>,
    /// Stage outputs `B x` … `B⁵ x`: the last `M − 1`, then the block.
    s: [Vec<f32>; 5],
    /// `B⁶ x` over the block.
    s6: Vec<f32>,
    /// Most inputs handled in one pass.
    block: usize,
    /// Threshold of [`FrontEnd::noise_below_band`] on the median share of
    /// a segment's energy below the band (see `excess_threshold`).
    excess_share: f64,
    /// Taps of `L = B∘B` (2M − 1, the triangle), for the test.
    tri: Vec<f32>,
    /// See [`FrontEnd::white_noise_scale`].
    white_noise_scale: f64,
}

/// Segments of a window tested by [`FrontEnd::noise_below_band`] (as the
/// decider's raw-noise estimate: 10 × 64 samples spread over the window).
const TEST_SEGMENTS: usize = 10;
/// Samples per tested segment.
const TEST_SEGMENT_LEN: usize = 64;
/// Standard-normal quantile of the test's false alarm in white noise:
/// 1e-4 per channel-window (the decider's `SHAPE_Z`), so white-noise
/// captures keep the unfiltered samples in all but 1 window in 10 000.
const TEST_Z: f64 = 3.719;

/// The white-noise threshold of the low-band energy share (see
/// [`FrontEnd::noise_below_band`]). The low band is `g = L = B∘B` applied
/// to the samples: in white noise its share of a segment's energy has mean
/// `ρ = Σg²` and, as a quadratic form of Gaussian noise over `N` samples,
/// the variance of a χ² with `ν = N·(Σg²)² / Σ_k R_g[k]²` degrees of freedom
/// scaled to mean ρ (`R_g` the autocorrelation of `g`; the segment's total
/// energy has ≈ N degrees of freedom and adds `2/N` to the relative
/// variance). The median of `S` segments has ≈ π/2 / S of one segment's
/// variance, so the share exceeds
/// `ρ·(1 + z·√(π/(2S))·√(2/ν + 2/N))` with probability ≈ 1e-4.
fn excess_threshold(g: &[f64]) -> f64 {
    let rho: f64 = g.iter().map(|v| v * v).sum();
    let r2: f64 = (-(g.len() as i64) + 1..g.len() as i64)
        .map(|k| {
            let r: f64 = (0..g.len() as i64)
                .filter(|&i| i + k >= 0 && ((i + k) as usize) < g.len())
                .map(|i| g[i as usize] * g[(i + k) as usize])
                .sum();
            r * r
        })
        .sum();
    let n = TEST_SEGMENT_LEN as f64;
    let nu = n * rho * rho / r2.max(1e-300);
    let rel_sd =
        (core::f64::consts::PI / (2.0 * TEST_SEGMENTS as f64)).sqrt() * (2.0 / nu + 2.0 / n).sqrt();
    rho * (1.0 + TEST_Z * rel_sd)
}

/// Moving-mean length for `wf` at `fs`: one carrier period (0 for a chirp).
fn period_samples(wf: &Waveform, fs: f64) -> usize {
    match wf.modulation {
        Modulation::Tone if wf.carrier_hz > 0.0 => (fs / wf.carrier_hz).round().max(2.0) as usize,
        _ => 0,
    }
}

/// `B(f)` of the M-sample moving mean at `f / fs = nu`.
fn mean_response(m: usize, nu: f64) -> f64 {
    let s = (core::f64::consts::PI * nu).sin();
    if s.abs() < 1e-12 {
        return 1.0;
    }
    (core::f64::consts::PI * nu * m as f64).sin() / (m as f64 * s)
}

impl FrontEnd {
    /// The front end for `wf` at `fs` (identity when `enabled` is false or
    /// the pulse is not a tone); `block` inputs at most per internal pass.
    pub fn new(wf: &Waveform, fs: f64, clip: f32, enabled: bool, block: usize) -> FrontEnd {
        let m = if enabled { period_samples(wf, fs) } else { 0 };
        let delay = if m > 0 { 3 * (m - 1) } else { 0 };
        let gain = if m > 0 {
            let b2 = mean_response(m, wf.carrier_hz / fs).powi(2);
            (1.0 / (1.0 - 3.0 * b2 * b2 + 2.0 * b2 * b2 * b2)) as f32
        } else {
            1.0
        };
        let block = block.max(1);
        let hist = m.saturating_sub(1);
        let mut fe = FrontEnd {
            m,
            delay,
            inv_m: if m > 0 { 1.0 / m as f32 } else { 1.0 },
            gain,
            clip,
            seen: 0,
            last_clip: i64::MIN / 2,
            x: Vec::with_capacity(delay + block),
            s: core::array::from_fn(|_| Vec::with_capacity(hist + block)),
            s6: Vec::with_capacity(block),
            block,
            excess_share: f64::INFINITY,
            tri: Vec::new(),
            white_noise_scale: 1.0,
        };
        if m > 0 {
            let tri: Vec<f64> = (0..2 * m - 1)
                .map(|k| {
                    (m - (k as i64 - (m as i64 - 1)).unsigned_abs() as usize) as f64
                        / (m * m) as f64
                })
                .collect();
            fe.excess_share = excess_threshold(&tri);
            fe.tri = tri.iter().map(|&v| v as f32).collect();
        }
        if m > 0 {
            let kept: f64 = fe.impulse_response().iter().map(|h| h * h).sum();
            fe.white_noise_scale = 1.0 / kept;
        }
        fe.reset();
        fe
    }

    /// The white noise level over the variance per sample the front end
    /// leaves of white noise (1 / Σ h², Parseval: ≈ 1 / 0.72, 1 / 0.78,
    /// 1 / 0.89 at 40 / 48 / 96 kHz; 1 for the identity). The front end
    /// keeps the pulse's band at gain 1, so the noise a fit's amplitude
    /// sees is the white level; the filtered samples' own variance is
    /// lower by the share removed below the band.
    pub fn white_noise_scale(&self) -> f64 {
        self.white_noise_scale
    }

    /// Samples by which the output lags the input (`2(M − 1)`; 0 for the
    /// identity): output `n` is ready once input `n + delay` is in.
    pub fn delay(&self) -> usize {
        self.delay
    }

    /// Back to the state after [`FrontEnd::new`] (inputs before the first
    /// are zeros), without allocating.
    pub fn reset(&mut self) {
        let hist = self.m.saturating_sub(1);
        self.seen = 0;
        self.last_clip = i64::MIN / 2;
        self.x.clear();
        self.x.resize(self.delay, 0.0);
        for s in &mut self.s {
            s.clear();
            s.resize(hist, 0.0);
        }
        self.s6.clear();
    }

    /// Filters `input` (consecutive samples of the stream) and appends the
    /// outputs that are complete to `out`: one per input, except that the
    /// first `delay` inputs after a reset complete none (the outputs before
    /// sample 0 are not emitted). Output `n` is filtered sample `n`.
    pub fn process(&mut self, input: &[f32], out: &mut Vec<f32>) {
        if self.m == 0 {
            out.extend_from_slice(input);
            self.seen += input.len() as u64;
            return;
        }
        for chunk in input.chunks(self.block) {
            self.pass(chunk, out);
        }
    }

    fn pass(&mut self, input: &[f32], out: &mut Vec<f32>) {
        let (m, d, n) = (self.m, self.delay, input.len());
        let h = m - 1;
        self.x.extend_from_slice(input);
        let inv = self.inv_m;
        // Stage k: s_k[h + i] = (1/M)·Σ_{j<M} s_{k−1}[off + i − j], summed
        // in the order j = 0, 1, … for every output (vectorised across i).
        fn stage(src: &[f32], off: usize, dst: &mut Vec<f32>, n: usize, m: usize, inv: f32) {
            let len = dst.len();
            dst.resize(len + n, 0.0);
            let out = &mut dst[len..];
            for j in 0..m {
                let s = &src[off - j..off - j + n];
                for (o, &v) in out.iter_mut().zip(s) {
                    *o += v;
                }
            }
            for o in out.iter_mut() {
                *o *= inv;
            }
        }
        stage(&self.x, d, &mut self.s[0], n, m, inv);
        for k in 1..5 {
            let (done, rest) = self.s.split_at_mut(k);
            stage(&done[k - 1], h, &mut rest[0], n, m, inv);
        }
        self.s6.clear();
        stage(&self.s[4], h, &mut self.s6, n, m, inv);
        // z = x[· − 3h] − 3·(B⁴x)[· − h] + 2·(B⁶x) (causal indices; `d` =
        // 3h): output index seen + i − d.
        let base = self.seen as i64 - d as i64;
        let first = (-base).max(0) as usize;
        let gain = self.gain;
        let start = out.len();
        let s4 = &self.s[3];
        let lo = first.min(n);
        out.extend(
            self.x[lo..n]
                .iter()
                .zip(&s4[lo..n])
                .zip(&self.s6[lo..n])
                .map(|((&x, &b4), &b6)| (x - 3.0 * b4 + 2.0 * b6) * gain),
        );
        // Clipped inputs within ±d of an output: the input itself.
        let reach = 2 * d as i64;
        let clip = self.clip;
        let any = self.x[d..d + n].iter().any(|v| v.abs() >= clip);
        if any || self.last_clip >= self.seen as i64 - reach {
            for i in 0..n {
                let at = self.seen as i64 + i as i64;
                if self.x[d + i].abs() >= clip {
                    self.last_clip = at;
                }
                if i >= first && self.last_clip >= at - reach {
                    out[start + i - first] = self.x[i];
                }
            }
        }
        self.seen += n as u64;
        // Keep the histories.
        let keep = |v: &mut Vec<f32>, k: usize| {
            let len = v.len();
            v.copy_within(len - k.., 0);
            v.truncate(k);
        };
        keep(&mut self.x, d);
        for v in &mut self.s {
            keep(v, h);
        }
    }

    /// Filters samples `[a, b)` of `raw` (sample `n` at index `n − base`;
    /// it must hold `[a − delay, b + delay)`) into `out` (cleared; capacity
    /// `b − a + delay` keeps it allocation-free): output `n` is filtered
    /// sample `n`, the same value the streaming [`FrontEnd::process`] gives
    /// whatever precedes `a − delay`.
    pub fn filter_region(&mut self, raw: &[f32], base: i64, a: i64, b: i64, out: &mut Vec<f32>) {
        out.clear();
        let d = self.delay as i64;
        let (from, to) = (a - d - base, b + d - base);
        if b <= a || from < 0 || to as usize > raw.len() {
            // Outside the buffer (the margins guarantee it is not): the raw
            // samples, so nothing is invented.
            let (f, t) = (
                (a - base).max(0) as usize,
                ((b - base).max(0) as usize).min(raw.len()),
            );
            out.extend_from_slice(&raw[f.min(t)..t]);
            return;
        }
        self.reset();
        self.process(&raw[from as usize..to as usize], out);
        // Outputs `[a − d, a)` read zeros for the inputs before `a − d`.
        let d = self.delay;
        let len = out.len();
        out.copy_within(d.min(len).., 0);
        out.truncate(len.saturating_sub(d));
    }

    /// Whether the window `[n0, n1)` holds noise below the pulse's band
    /// beyond the white floor's share (ship noise), so the decider should
    /// read the filtered samples instead of the raw ones: the median, over
    /// up to 10 segments of 64 samples spread over the window (those
    /// holding a clipped sample skipped), of the share of each segment's
    /// energy that the front end's low-pass `L = B∘B` passes,
    /// `Σ(Lx)² / Σx²`, above its white-noise 1e-4 quantile
    /// (`excess_threshold`; in white noise the share's mean is `Σ L_k²`,
    /// 0.17 at M = 4). Ship noise at even the white floor's power, nearly
    /// all of it where `L ≈ 1`, puts the share near 0.6. In white noise the
    /// raw samples are kept: the front end removes only noise that no
    /// statistic of the decider needs gone, and reshapes the out-of-band
    /// content of a rectangular pulse (its edges: 0.1–0.3 % of its energy
    /// moved into the guards, enough to fail their test above ≈ 20 dB).
    ///
    /// `raw` holds samples from absolute index `base` on, including
    /// `M − 1` before `n0`; `shares` (capacity
    /// [`FrontEnd::test_scratch_len`]) is scratch (no allocation).
    pub fn noise_below_band(
        &self,
        raw: &[f32],
        base: i64,
        n0: i64,
        n1: i64,
        shares: &mut Vec<f64>,
    ) -> bool {
        if self.m == 0 {
            return false;
        }
        let len = n1 - n0;
        let sl = TEST_SEGMENT_LEN as i64;
        if len < sl {
            return false;
        }
        let h = (self.m - 1) as i64;
        let count = (TEST_SEGMENTS as i64).min(len / sl);
        let spacing = len / count;
        shares.clear();
        for k in 0..count {
            let a = n0 + k * spacing;
            let (ia, ib) = (a - h - base, a + sl + h - base);
            if ia < 0 || ib as usize > raw.len() {
                continue;
            }
            let x = &raw[ia as usize..ib as usize];
            // (Every sample tested, no early exit: the test vectorises.)
            if x.iter().fold(false, |c, v| c | (v.abs() >= self.clip)) {
                continue;
            }
            // `Lx` at the segment's samples, `Σ_k x[i + k]·tri[k]`: each
            // output's products added in tap order, every output in step
            // (one pass per tap). (From 0.0 where `Iterator::sum` starts
            // at −0.0: they differ at most in the sign of a zero, and only
            // `(Lx)²` is used.)
            let mut low = [0.0f32; TEST_SEGMENT_LEN];
            for (k, &t) in self.tri.iter().enumerate() {
                for (l, &u) in low.iter_mut().zip(&x[k..]) {
                    *l += u * t;
                }
            }
            let (mut ex, mut el) = (0.0f64, 0.0f64);
            for (i, &l) in low.iter().enumerate() {
                let u = x[i + h as usize];
                ex += f64::from(u) * f64::from(u);
                el += f64::from(l) * f64::from(l);
            }
            if ex > 0.0 && shares.len() < shares.capacity() {
                shares.push(el / ex);
            }
        }
        if shares.is_empty() {
            return false;
        }
        let mid = shares.len() / 2;
        let (_, m, _) = shares.select_nth_unstable_by(mid, |a, b| a.total_cmp(b));
        *m > self.excess_share
    }

    /// Capacity [`FrontEnd::noise_below_band`]'s scratch needs.
    pub fn test_scratch_len() -> usize {
        TEST_SEGMENTS
    }

    /// The filter's zero-phase impulse response `f[k]`, k = −delay ..= delay
    /// (index `k + delay`), from its definition `δ − 3L∘L + 2L∘L∘L`,
    /// `L = B∘B`, scaled by the carrier gain, in f64: the oracle
    /// [`FrontEnd::process`] is tested against and [`super::naive`] filters
    /// with.
    pub fn impulse_response(&self) -> Vec<f64> {
        if self.m == 0 {
            return vec![1.0];
        }
        let (m, h) = (self.m, self.m - 1);
        let conv = |a: &[f64], b: &[f64]| -> Vec<f64> {
            let mut c = vec![0.0; a.len() + b.len() - 1];
            for (i, &x) in a.iter().enumerate() {
                for (j, &y) in b.iter().enumerate() {
                    c[i + j] += x * y;
                }
            }
            c
        };
        let boxcar = vec![1.0 / m as f64; m];
        let l = conv(&boxcar, &boxcar); // 2h + 1 taps, centre h.
        let l4 = conv(&l, &l); // 4h + 1 taps, centre 2h.
        let l6 = conv(&l4, &l); // 6h + 1 taps, centre 3h.
        let mut f: Vec<f64> = l6.iter().map(|v| 2.0 * v).collect();
        for (i, v) in l4.iter().enumerate() {
            f[h + i] -= 3.0 * v;
        }
        f[3 * h] += 1.0;
        f.iter().map(|v| v * self.gain as f64).collect()
    }

    /// Filters a whole capture in f64 by direct convolution with
    /// [`FrontEnd::impulse_response`] (zeros outside it), with the same
    /// clipped-sample bypass: the slow oracle.
    pub fn filter_whole(&self, x: &[f32]) -> Vec<f32> {
        if self.m == 0 {
            return x.to_vec();
        }
        let f = self.impulse_response();
        let d = self.delay as i64;
        let n = x.len() as i64;
        (0..n)
            .map(|k| {
                // Bypass when a clipped input lies in the support [k − d, k + d].
                let clipped = (k - d..=k + d)
                    .filter(|&j| j >= 0 && j < n)
                    .any(|j| x[j as usize].abs() >= self.clip);
                if clipped {
                    return x[k as usize];
                }
                let mut acc = 0.0f64;
                for (i, &fi) in f.iter().enumerate() {
                    let j = k + i as i64 - d;
                    if j >= 0 && j < n {
                        acc += fi * x[j as usize] as f64;
                    }
                }
                acc as f32
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use core::f64::consts::PI;

    fn tone() -> Waveform {
        Waveform::default()
    }

    /// Response of the front end to a long sinusoid at `hz`: output rms
    /// over input rms in the steady state.
    fn gain_at(fs: f64, hz: f64) -> f64 {
        let mut fe = FrontEnd::new(&tone(), fs, 0.9999, true, 512);
        let n = (fs * 0.2) as usize;
        let x: Vec<f32> = (0..n)
            .map(|i| (0.5 * (2.0 * PI * hz * i as f64 / fs).sin()) as f32)
            .collect();
        let mut y = Vec::new();
        fe.process(&x, &mut y);
        let skip = n / 4;
        let rms = |v: &[f32]| {
            (v.iter().map(|&a| (a as f64).powi(2)).sum::<f64>() / v.len() as f64).sqrt()
        };
        rms(&y[skip..y.len() - skip]) / rms(&x[skip..y.len() - skip])
    }

    #[test]
    fn passes_the_carrier_and_removes_ship_noise_bands() {
        for fs in [40_000.0, 48_000.0, 96_000.0] {
            // The carrier: gain 1 (scaled); f0 ± 1 kHz within 0.1 %,
            // ± 2 kHz within 1.5 %.
            assert!((gain_at(fs, 10_000.0) - 1.0).abs() < 2e-4, "{fs}");
            for (hz, tol) in [(9e3, 1e-3), (11e3, 1e-3), (8e3, 0.015), (12e3, 0.015)] {
                let g = gain_at(fs, hz);
                assert!((g - 1.0).abs() < tol, "{fs} {hz}: {g}");
            }
            // f⁴ from DC: 800 Hz ≤ −50 dB, 2 kHz ≤ −25 dB.
            assert!(gain_at(fs, 800.0) < 10f64.powf(-50.0 / 20.0), "{fs}");
            assert!(gain_at(fs, 2_000.0) < 10f64.powf(-25.0 / 20.0), "{fs}");
        }
    }

    #[test]
    fn streaming_matches_the_direct_convolution_in_any_chunking() {
        let mut rng = Rng::new(3);
        let n = 3000;
        let mut x: Vec<f32> = (0..n).map(|_| (0.1 * rng.gaussian()) as f32).collect();
        // A clipped run and a sanitised huge value.
        for v in &mut x[1200..1210] {
            *v = 0.9999;
        }
        x[2500] = 1e6;
        for fs in [40_000.0, 48_000.0, 96_000.0] {
            let fe = FrontEnd::new(&tone(), fs, 0.9999, true, 97);
            let slow = fe.filter_whole(&x);
            let d = fe.delay();
            let mut whole = Vec::new();
            let mut f = fe.clone();
            f.process(&x, &mut whole);
            assert_eq!(whole.len(), n - d);
            for (k, (&a, &b)) in whole.iter().zip(&slow).enumerate() {
                assert!(
                    (a - b).abs() <= 1e-5 * (1.0 + b.abs()),
                    "{fs} {k}: {a} vs {b}"
                );
            }
            // Clipped samples come out unchanged.
            assert_eq!(&whole[1200..1210], &x[1200..1210]);
            assert_eq!(whole[2500], 1e6);
            // Odd chunks give the same bits.
            let mut f = fe.clone();
            f.reset();
            let mut chunked = Vec::new();
            let mut at = 0;
            for len in [1usize, 5, 64, 333, 7].iter().cycle() {
                if at >= n {
                    break;
                }
                let e = (at + len).min(n);
                f.process(&x[at..e], &mut chunked);
                at = e;
            }
            assert_eq!(chunked, whole);
        }
    }

    #[test]
    fn identity_when_off_or_for_a_chirp() {
        let x = [0.1f32, -0.2, 0.3, 0.0, 0.5];
        let chirp = Waveform {
            modulation: Modulation::LinearChirp { end_hz: 12_000.0 },
            ..tone()
        };
        for fe in [
            FrontEnd::new(&tone(), 40_000.0, 0.9999, false, 8),
            FrontEnd::new(&chirp, 40_000.0, 0.9999, true, 8),
        ] {
            let mut f = fe.clone();
            let mut y = Vec::new();
            f.process(&x, &mut y);
            assert_eq!(f.delay(), 0);
            assert_eq!(y, x);
        }
    }

    #[test]
    fn white_noise_keeps_what_the_response_says() {
        // Output variance of unit white noise = Σ f[k]² = 2∫₀^½ F(ν)² dν
        // (Parseval), F(ν) = g·(1 − 3B⁴ + 2B⁶): the impulse response and the
        // closed-form response agree, and the share kept is ≈ 72 / 78 / 89 %
        // at 40 / 48 / 96 kHz (all of the loss outside the pulse's band).
        for (fs, lo, hi) in [
            (40_000.0, 0.70, 0.74),
            (48_000.0, 0.76, 0.80),
            (96_000.0, 0.87, 0.91),
        ] {
            let fe = FrontEnd::new(&tone(), fs, 0.9999, true, 64);
            let e: f64 = fe.impulse_response().iter().map(|v| v * v).sum();
            let steps = 20_000;
            let g = fe.gain as f64;
            let integral: f64 = (0..steps)
                .map(|i| {
                    let nu = (i as f64 + 0.5) / steps as f64 * 0.5;
                    let b2 = mean_response(fe.m, nu).powi(2);
                    (g * (1.0 - 3.0 * b2 * b2 + 2.0 * b2 * b2 * b2)).powi(2)
                })
                .sum::<f64>()
                / steps as f64;
            assert!((e - integral).abs() < 1e-4, "{fs}: {e} vs {integral}");
            assert!((lo..hi).contains(&e), "{fs}: {e}");
            // The decider's white level in a filtered window is its
            // samples' variance over this share.
            assert!((fe.white_noise_scale() * e - 1.0).abs() < 1e-12, "{fs}");
        }
    }
}
