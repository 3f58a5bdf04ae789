//! Noise generators that stream block by block.
//!
//! Every generator draws its randomness from [`Rng`] streams derived from
//! the capture's seed and keeps its state (filter memories, delay lines)
//! across calls, so the samples it adds depend only on the seed and the
//! sample index — never on how the stream is cut into blocks. Nothing here
//! allocates after construction.

use super::propagation::BuoyPose;
use crate::geometry::{body_to_ned, ArrayGeometry, HYDROPHONE_COUNT};
use crate::rng::Rng;
use core::f64::consts::PI;

/// Stream numbers for [`Rng::derive`], one per noise source, so adding a
/// source never changes the samples of another.
pub(crate) mod streams {
    pub const WHITE: u64 = 0x1000;
    pub const SHIP: u64 = 0x2000;
    pub const SHRIMP: u64 = 0x3000;
    pub const PING: u64 = 0x1_0000_0000;
}

/// Independent white Gaussian noise on each channel, standard deviation
/// `sigma_fs` (full-scale units) per sample.
#[derive(Clone, Debug)]
pub struct WhiteNoise {
    sigma_fs: f64,
    rngs: [Rng; HYDROPHONE_COUNT],
}

impl WhiteNoise {
    /// White noise of `sigma_fs` per sample, from `seed`.
    pub fn new(seed: u64, sigma_fs: f64) -> Self {
        WhiteNoise {
            sigma_fs,
            rngs: core::array::from_fn(|i| Rng::derive(seed, streams::WHITE + i as u64)),
        }
    }

    /// The standard deviation per sample, full-scale units.
    pub fn sigma_fs(&self) -> f64 {
        self.sigma_fs
    }

    /// Adds the next `channels[i].len()` samples of channel `i`'s noise.
    /// Channels may be advanced by different amounts; each stays aligned
    /// with its own sample count.
    pub fn add_to(&mut self, channels: [&mut [f32]; HYDROPHONE_COUNT]) {
        for (rng, out) in self.rngs.iter_mut().zip(channels) {
            for x in out.iter_mut() {
                *x += (self.sigma_fs * rng.gaussian()) as f32;
            }
        }
    }
}

/// Largest number of tonals of the ship noise.
pub const MAX_TONALS: usize = 8;
/// Length of the ship noise's delay line, samples (a power of two longer
/// than the array's largest delay at the highest sample rate used).
const SHIP_DELAY_LINE: usize = 1024;

/// Low-frequency ship noise, parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShipNoiseConfig {
    /// RMS of the broadband part (white noise through a 2nd-order
    /// Butterworth low-pass at `corner_hz`), full-scale units.
    pub broadband_rms_fs: f64,
    /// Corner of the low-pass, Hz (ship noise falls ≈ 20 dB/decade above
    /// ≈ 100–500 Hz).
    pub corner_hz: f64,
    /// Number of tonals (propeller blade rate and machinery lines), at
    /// most [`MAX_TONALS`], at frequencies drawn uniformly in
    /// `[50 Hz, max_tonal_hz)`.
    pub tonal_count: usize,
    /// Highest tonal frequency, Hz (below ≈ 2 kHz for a ship).
    pub max_tonal_hz: f64,
    /// Amplitude of each tonal, full-scale units (peak).
    pub tonal_amplitude_fs: f64,
    /// Propeller blade rate, Hz: when given, the tonals are its harmonics
    /// `k · blade_rate_hz`, k = 1 ..= `tonal_count` (a propeller's line
    /// spectrum), instead of frequencies drawn in `[50 Hz, max_tonal_hz)`.
    pub blade_rate_hz: Option<f64>,
}

impl Default for ShipNoiseConfig {
    fn default() -> Self {
        ShipNoiseConfig {
            broadband_rms_fs: 0.05,
            corner_hz: 300.0,
            tonal_count: 4,
            max_tonal_hz: 1800.0,
            tonal_amplitude_fs: 0.03,
            blade_rate_hz: None,
        }
    }
}

#[derive(Clone, Copy, Debug)]
struct Tonal {
    hz: f64,
    amplitude_fs: f64,
    phase_rad: f64,
}

/// Tonals are advanced by a rotating phasor and recomputed exactly every
/// this many samples, when the delays also follow the buoy's heading (at
/// multiples of it, so the result depends only on the sample index, never
/// on the block size).
const TONAL_RESYNC: u64 = 1024;

/// Ship noise from one distant ship: a plane wave from a random horizontal
/// direction (fixed in NED), so the three hydrophones see the same noise
/// with the geometric delays of that direction for the buoy's current
/// heading (the broadband part through a linear-interpolated delay line —
/// exact enough far below the sample rate — and the tonals analytically).
/// Each delay is `(u·p_i + R)/c ≥ 0`, `u` the direction of travel and `p_i`
/// the hydrophone's horizontal offset from the array centre, so a turning
/// buoy changes the delays smoothly.
#[derive(Clone, Debug)]
pub struct ShipNoise {
    rng: Rng,
    sample_rate_hz: f64,
    // Biquad (direct form I) coefficients and state.
    b: [f64; 3],
    a: [f64; 2],
    x_hist: [f64; 2],
    y_hist: [f64; 2],
    input_sigma: f64,
    line: [f64; SHIP_DELAY_LINE],
    written: u64,
    delays_samples: [f64; HYDROPHONE_COUNT],
    delays_s: [f64; HYDROPHONE_COUNT],
    travel_ned: [f64; 2],
    array: ArrayGeometry,
    sound_speed_m_per_s: f64,
    tonals: [Tonal; MAX_TONALS],
    tonal_count: usize,
    /// Per tonal and channel: (sin, cos) of the current phase.
    phasors: [[(f64, f64); HYDROPHONE_COUNT]; MAX_TONALS],
    /// Per tonal: (sin, cos) of the phase step per sample.
    steps: [(f64, f64); MAX_TONALS],
}

impl ShipNoise {
    /// Ship noise for `config` at `sample_rate_hz`, arriving from a random
    /// direction (drawn from `seed`) at the array `array`.
    pub fn new(
        seed: u64,
        config: &ShipNoiseConfig,
        sample_rate_hz: f64,
        array: &ArrayGeometry,
        sound_speed_m_per_s: f64,
    ) -> Self {
        let mut rng = Rng::derive(seed, streams::SHIP);
        // RBJ cookbook low-pass, Q = 1/√2 (Butterworth).
        let fc = config.corner_hz.clamp(1.0, 0.45 * sample_rate_hz);
        let w0 = 2.0 * PI * fc / sample_rate_hz;
        let alpha = w0.sin() / (2.0 * core::f64::consts::FRAC_1_SQRT_2);
        let cw = w0.cos();
        let a0 = 1.0 + alpha;
        let b = [
            (1.0 - cw) / 2.0 / a0,
            (1.0 - cw) / a0,
            (1.0 - cw) / 2.0 / a0,
        ];
        let a = [-2.0 * cw / a0, (1.0 - alpha) / a0];
        // Power gain of the filter for white input: Σ h².
        let mut energy = 0.0;
        let (mut x1, mut x2, mut y1, mut y2) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..(1 << 16) {
            let x0 = if i == 0 { 1.0 } else { 0.0 };
            let y0 = b[0] * x0 + b[1] * x1 + b[2] * x2 - a[0] * y1 - a[1] * y2;
            x2 = x1;
            x1 = x0;
            y2 = y1;
            y1 = y0;
            energy += y0 * y0;
        }
        let input_sigma = if energy > 0.0 {
            config.broadband_rms_fs / energy.sqrt()
        } else {
            0.0
        };
        // Plane wave travelling horizontally along `u` (NED).
        let bearing = rng.uniform_in(0.0, 2.0 * PI);
        let travel_ned = [bearing.cos(), bearing.sin()];
        let mut tonals = [Tonal {
            hz: 0.0,
            amplitude_fs: 0.0,
            phase_rad: 0.0,
        }; MAX_TONALS];
        let tonal_count = config.tonal_count.min(MAX_TONALS);
        for (k, t) in tonals.iter_mut().take(tonal_count).enumerate() {
            let drawn = rng.uniform_in(50.0, config.max_tonal_hz.max(50.0));
            *t = Tonal {
                hz: config.blade_rate_hz.map_or(drawn, |f| f * (k + 1) as f64),
                amplitude_fs: config.tonal_amplitude_fs,
                phase_rad: rng.uniform_in(0.0, 2.0 * PI),
            };
        }
        let steps = tonals.map(|t| (2.0 * PI * t.hz / sample_rate_hz).sin_cos());
        let mut ship = ShipNoise {
            phasors: [[(0.0, 1.0); HYDROPHONE_COUNT]; MAX_TONALS],
            steps,
            rng,
            sample_rate_hz,
            b,
            a,
            x_hist: [0.0; 2],
            y_hist: [0.0; 2],
            input_sigma,
            line: [0.0; SHIP_DELAY_LINE],
            written: 0,
            delays_samples: [0.0; HYDROPHONE_COUNT],
            delays_s: [0.0; HYDROPHONE_COUNT],
            travel_ned,
            array: *array,
            sound_speed_m_per_s,
            tonals,
            tonal_count,
        };
        ship.set_heading(0.0);
        ship
    }

    fn set_heading(&mut self, heading_rad: f64) {
        let r = self.array.radius_m();
        let u = self.travel_ned;
        let max_delay_samples = (SHIP_DELAY_LINE - 4) as f64;
        for (i, p) in self.array.hydrophones_body_m().iter().enumerate() {
            let v = body_to_ned(heading_rad, *p);
            let d = ((u[0] * v[0] + u[1] * v[1]) + r) / self.sound_speed_m_per_s;
            let d = if d.is_finite() {
                d.max(0.0)
            } else {
                r / self.sound_speed_m_per_s
            };
            self.delays_s[i] = d;
            self.delays_samples[i] = (d * self.sample_rate_hz).min(max_delay_samples);
        }
    }

    /// Current per-hydrophone delays of the ship's plane wave, s (each in
    /// `[0, 2R/c]`).
    pub fn delays_s(&self) -> [f64; HYDROPHONE_COUNT] {
        self.delays_s
    }

    /// Adds the next `len` samples of ship noise to the three channels
    /// (all of length `len`; shorter slices get the first samples only) for
    /// a buoy whose pose at time `t` is `buoy_at(t)` (only its heading
    /// matters, sampled every 1024 samples).
    pub fn add_to(
        &mut self,
        channels: [&mut [f32]; HYDROPHONE_COUNT],
        buoy_at: &impl Fn(f64) -> BuoyPose,
    ) {
        let len = channels.iter().map(|c| c.len()).min().unwrap_or(0);
        let [ca, cb, cc] = channels;
        let mask = SHIP_DELAY_LINE - 1;
        for i in 0..len {
            // Broadband source sample.
            let x0 = self.input_sigma * self.rng.gaussian();
            let y0 = self.b[0] * x0 + self.b[1] * self.x_hist[0] + self.b[2] * self.x_hist[1]
                - self.a[0] * self.y_hist[0]
                - self.a[1] * self.y_hist[1];
            self.x_hist = [x0, self.x_hist[0]];
            self.y_hist = [y0, self.y_hist[0]];
            let n = self.written;
            self.line[(n as usize) & mask] = y0;
            self.written += 1;
            if n % TONAL_RESYNC == 0 {
                let t_s = n as f64 / self.sample_rate_hz;
                self.set_heading(buoy_at(t_s).heading_rad);
                for (j, tonal) in self.tonals[..self.tonal_count].iter().enumerate() {
                    for ch in 0..HYDROPHONE_COUNT {
                        let t_ch = t_s - self.delays_s[ch];
                        self.phasors[j][ch] =
                            (2.0 * PI * tonal.hz * t_ch + tonal.phase_rad).sin_cos();
                    }
                }
            }
            for (ch, out) in [&mut *ca, &mut *cb, &mut *cc].into_iter().enumerate() {
                let d = self.delays_samples[ch];
                let whole = d.floor();
                let frac = d - whole;
                let k = whole as u64;
                let at = |j: u64| {
                    if j <= n {
                        self.line[((n - j) as usize) & mask]
                    } else {
                        0.0
                    }
                };
                let mut v = (1.0 - frac) * at(k) + frac * at(k + 1);
                for (j, tonal) in self.tonals[..self.tonal_count].iter().enumerate() {
                    let (s, c) = self.phasors[j][ch];
                    v += tonal.amplitude_fs * s;
                    // Advance to the next sample: (s, c) · e^{iΔ}.
                    let (sd, cd) = self.steps[j];
                    self.phasors[j][ch] = (s * cd + c * sd, c * cd - s * sd);
                }
                out[i] += v as f32;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run_white(block: usize, n: usize) -> Vec<[f32; 3]> {
        let mut w = WhiteNoise::new(9, 0.1);
        crate::synth::render_in_blocks(block, n, |abc, _| w.add_to(abc))
    }

    #[test]
    fn white_is_block_independent_and_has_the_stated_sigma() {
        let whole = run_white(10_000, 10_000);
        assert_eq!(whole, run_white(1, 10_000));
        assert_eq!(whole, run_white(333, 10_000));
        for ch in 0..3 {
            let var: f64 =
                whole.iter().map(|s| (s[ch] as f64).powi(2)).sum::<f64>() / whole.len() as f64;
            assert!((var.sqrt() - 0.1).abs() < 0.003, "{}", var.sqrt());
        }
        // Channels are independent.
        assert_ne!(whole[5][0], whole[5][1]);
    }

    fn run_ship(block: usize, n: usize, cfg: &ShipNoiseConfig) -> Vec<[f32; 3]> {
        run_ship_turning(block, n, cfg, 0.0)
    }

    fn run_ship_turning(
        block: usize,
        n: usize,
        cfg: &ShipNoiseConfig,
        yaw_rate: f64,
    ) -> Vec<[f32; 3]> {
        let buoy_at = |t: f64| BuoyPose {
            position_ned_m: [0.0; 3],
            heading_rad: yaw_rate * t,
        };
        let mut s = ShipNoise::new(4, cfg, 40_000.0, &ArrayGeometry::default(), 1500.0);
        crate::synth::render_in_blocks(block, n, |abc, _| s.add_to(abc, &buoy_at))
    }

    #[test]
    fn ship_noise_level_blocks_and_coherence() {
        let cfg = ShipNoiseConfig {
            tonal_count: 0,
            ..ShipNoiseConfig::default()
        };
        let n = 200_000;
        let whole = run_ship(n, n, &cfg);
        assert_eq!(whole, run_ship(97, n, &cfg));
        let rms = (whole[1000..]
            .iter()
            .map(|s| (s[0] as f64).powi(2))
            .sum::<f64>()
            / (n - 1000) as f64)
            .sqrt();
        assert!(
            (rms - cfg.broadband_rms_fs).abs() < 0.2 * cfg.broadband_rms_fs,
            "{rms}"
        );
        // Low-frequency plane wave: the channels are strongly correlated.
        let dot = |i: usize, j: usize| whole.iter().map(|s| s[i] as f64 * s[j] as f64).sum::<f64>();
        let corr = dot(0, 1) / (dot(0, 0) * dot(1, 1)).sqrt();
        assert!(corr > 0.8, "{corr}");
    }

    #[test]
    fn ship_tonals_match_their_analytic_form() {
        let cfg = ShipNoiseConfig {
            broadband_rms_fs: 0.0,
            ..ShipNoiseConfig::default()
        };
        let n = 5000;
        let got = run_ship(n, n, &cfg);
        assert_eq!(got, run_ship(333, n, &cfg));
        let s = ShipNoise::new(4, &cfg, 40_000.0, &ArrayGeometry::default(), 1500.0);
        for (k, sample) in got.iter().enumerate() {
            for (ch, &x) in sample.iter().enumerate() {
                let t = k as f64 / 40_000.0 - s.delays_s[ch];
                let want: f64 = s.tonals[..s.tonal_count]
                    .iter()
                    .map(|tn| tn.amplitude_fs * (2.0 * PI * tn.hz * t + tn.phase_rad).sin())
                    .sum();
                assert!((x as f64 - want).abs() < 1e-6, "{k} {ch}");
            }
        }
    }

    #[test]
    fn ship_tonals_are_below_the_limit_and_delayed_geometrically() {
        let cfg = ShipNoiseConfig::default();
        let s = ShipNoise::new(4, &cfg, 40_000.0, &ArrayGeometry::default(), 1500.0);
        for t in &s.tonals[..s.tonal_count] {
            assert!(t.hz >= 50.0 && t.hz < 1800.0);
        }
        let d = s.delays_s();
        let r_over_c = ArrayGeometry::default().radius_m() / 1500.0;
        assert!(d
            .iter()
            .all(|&x| (0.0..=2.0 * r_over_c + 1e-15).contains(&x)));
        // Differences are those of the plane wave across the 0.6 m sides.
        for i in 0..3 {
            for j in 0..3 {
                assert!((d[i] - d[j]).abs() <= 0.6 / 1500.0 + 1e-12);
            }
        }
    }

    #[test]
    fn a_turning_buoy_turns_the_ship_noise_delays_block_independently() {
        let cfg = ShipNoiseConfig::default();
        let n = 20_000;
        let whole = run_ship_turning(n, n, &cfg, 0.35);
        assert_eq!(whole, run_ship_turning(1, n, &cfg, 0.35));
        assert_eq!(whole, run_ship_turning(1000, n, &cfg, 0.35));
        assert_ne!(whole, run_ship(n, n, &cfg));
        let mut s = ShipNoise::new(4, &cfg, 40_000.0, &ArrayGeometry::default(), 1500.0);
        let before = s.delays_s();
        s.set_heading(1.0);
        assert_ne!(before, s.delays_s());
    }
}
