//! Snapping-shrimp clicks: short, loud, broadband transients, Poisson in
//! time, each from a random point near the bottom, reaching the three
//! hydrophones with the delays and 1/r levels of that point. Because the
//! delays are geometrically consistent, the triangle check of Eq. (1)–(3)
//! of Li et al. 2023 cannot reject a click: the ranging core has to look at
//! the pulse shape.
//!
//! One click at hydrophone `i`, arriving at `t_i`:
//!
//! ```text
//! x(t) = a_i · exp(−(t − t_i)/τ) · sin(2π·f·(t − t_i) + φ),   t_i ≤ t < t_i + 12τ
//! ```
//!
//! with a sharp onset (φ random), `τ` of tens of microseconds (bandwidth
//! ≈ 1/(πτ), ≈ 10–30 kHz: broadband at 40 kHz) and `f` random in 2–15 kHz.

use super::noise::streams;
use super::propagation::{distance, BuoyPose};
use super::render::block_span;
use crate::geometry::{ArrayGeometry, HYDROPHONE_COUNT};
use crate::rng::Rng;
use core::f64::consts::PI;

/// Length of a click in decay constants.
const CLICK_DECAYS: f64 = 12.0;

/// Parameters of the shrimp clicks.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ShrimpConfig {
    /// Mean click rate, clicks per second (Poisson).
    pub rate_per_s: f64,
    /// Peak amplitude at the array centre, full-scale units, in `[min, max]`,
    /// drawn by `peak_law`.
    pub peak_fs: [f64; 2],
    /// How the peak amplitudes are distributed in `peak_fs`.
    pub peak_law: PeakLaw,
    /// Decay constant τ, s, uniform in `[min, max]`.
    pub decay_s: [f64; 2],
    /// Horizontal distance of the shrimp from the buoy, m, uniform in `[min, max]`.
    pub distance_m: [f64; 2],
    /// Depth of the shrimp, m, uniform in `[min, max]` (they live on the bottom).
    pub depth_m: [f64; 2],
}

impl Default for ShrimpConfig {
    fn default() -> Self {
        ShrimpConfig {
            rate_per_s: 40.0,
            peak_fs: [0.05, 0.8],
            decay_s: [10e-6, 40e-6],
            distance_m: [5.0, 80.0],
            depth_m: [8.0, 12.0],
            peak_law: PeakLaw::LogUniform,
        }
    }
}

/// The distribution of the clicks' peak amplitudes over `peak_fs = [min, max]`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PeakLaw {
    /// Log-uniform in `[min, max]`.
    LogUniform,
    /// Pareto with scale `min` and tail index `alpha`,
    /// `P(peak > x) = (min/x)^alpha`, truncated at `max` (a draw above it
    /// is set to `max`: the loudest snaps saturate the converter anyway).
    /// Snapping-shrimp noise is heavy-tailed: α ≈ 1–1.5 (issue 8 uses 1.2).
    Pareto {
        /// Tail index, > 0.
        alpha: f64,
    },
}

impl PeakLaw {
    /// A peak amplitude in `[lo, hi]` from the uniform draw `u ∈ [0, 1)`.
    fn draw(self, u: f64, lo: f64, hi: f64) -> f64 {
        match self {
            PeakLaw::LogUniform => (lo.ln() + u * (hi.ln() - lo.ln())).exp(),
            PeakLaw::Pareto { alpha } => (lo * (1.0 - u).powf(-1.0 / alpha)).min(hi),
        }
    }
}

impl ShrimpConfig {
    /// First bad field, if any: `(name, value)`.
    pub fn invalid_field(&self) -> Option<(&'static str, f64)> {
        let range_ok = |r: [f64; 2], lo: f64| {
            r[0].is_finite() && r[1].is_finite() && r[0] >= lo && r[1] >= r[0]
        };
        if !(self.rate_per_s.is_finite() && self.rate_per_s >= 0.0 && self.rate_per_s <= 10_000.0) {
            return Some(("shrimp.rate_per_s", self.rate_per_s));
        }
        if !(range_ok(self.peak_fs, 0.0) && self.peak_fs[0] > 0.0) {
            return Some(("shrimp.peak_fs", self.peak_fs[0]));
        }
        if let PeakLaw::Pareto { alpha } = self.peak_law {
            if !(alpha.is_finite() && alpha > 0.0) {
                return Some(("shrimp.peak_law.alpha", alpha));
            }
        }
        if !(range_ok(self.decay_s, 0.0) && self.decay_s[0] > 0.0 && self.decay_s[1] <= 1e-3) {
            return Some(("shrimp.decay_s", self.decay_s[0]));
        }
        if !range_ok(self.distance_m, 0.0) {
            return Some(("shrimp.distance_m", self.distance_m[0]));
        }
        if !range_ok(self.depth_m, 0.0) {
            return Some(("shrimp.depth_m", self.depth_m[0]));
        }
        None
    }
}

/// One click as it reaches the three hydrophones.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Click {
    /// Arrival (onset) at A, B, C, s.
    pub arrival_s: [f64; HYDROPHONE_COUNT],
    /// Peak amplitude at A, B, C, full-scale units.
    pub amplitude_fs: [f64; HYDROPHONE_COUNT],
    /// Decay constant, s.
    pub decay_s: f64,
    /// Ringing frequency, Hz.
    pub ring_hz: f64,
    /// Onset phase, rad.
    pub phase_rad: f64,
}

impl Click {
    /// Value of the click at hydrophone `ch` at time `t_s`.
    pub fn value_at(&self, ch: usize, t_s: f64) -> f64 {
        let u = t_s - self.arrival_s[ch];
        if !(u >= 0.0 && u < CLICK_DECAYS * self.decay_s) {
            return 0.0;
        }
        self.amplitude_fs[ch]
            * (-u / self.decay_s).exp()
            * (2.0 * PI * self.ring_hz * u + self.phase_rad).sin()
    }

    fn end_s(&self) -> f64 {
        self.arrival_s
            .iter()
            .cloned()
            .fold(f64::NEG_INFINITY, f64::max)
            + CLICK_DECAYS * self.decay_s
    }

    fn add_to(&self, channels: &mut [&mut [f32]; HYDROPHONE_COUNT], n0: u64, fs: f64) {
        for (ch, out) in channels.iter_mut().enumerate() {
            let start = self.arrival_s[ch];
            let end = start + CLICK_DECAYS * self.decay_s;
            if let Some((lo, hi)) = block_span(start, end, fs, n0, out.len()) {
                for (i, x) in out[lo..hi].iter_mut().enumerate() {
                    let t = (n0 + (lo + i) as u64) as f64 / fs;
                    *x += self.value_at(ch, t) as f32;
                }
            }
        }
    }
}

/// The click process, streaming.
#[derive(Clone, Debug)]
pub struct ShrimpClicks {
    config: ShrimpConfig,
    rng: Rng,
    sample_rate_hz: f64,
    sound_speed_m_per_s: f64,
    array: ArrayGeometry,
    next_centre_s: f64,
    pending: Vec<Click>,
    clicks_made: u64,
}

impl ShrimpClicks {
    /// Clicks from `seed` starting at time 0.
    pub fn new(
        seed: u64,
        config: &ShrimpConfig,
        sample_rate_hz: f64,
        array: &ArrayGeometry,
        sound_speed_m_per_s: f64,
    ) -> Self {
        let mut rng = Rng::derive(seed, streams::SHRIMP);
        let next_centre_s = Self::gap_s(&mut rng, config.rate_per_s);
        ShrimpClicks {
            config: *config,
            rng,
            sample_rate_hz,
            sound_speed_m_per_s,
            array: *array,
            next_centre_s,
            pending: Vec::with_capacity(256),
            clicks_made: 0,
        }
    }

    fn gap_s(rng: &mut Rng, rate: f64) -> f64 {
        if rate > 0.0 {
            -(1.0 - rng.uniform()).ln() / rate
        } else {
            f64::INFINITY
        }
    }

    /// Number of clicks generated so far.
    pub fn clicks_made(&self) -> u64 {
        self.clicks_made
    }

    fn make_click(&mut self, centre_s: f64, buoy_at: &impl Fn(f64) -> BuoyPose) -> Click {
        let c = &self.config;
        let r = &mut self.rng;
        let bearing = r.uniform_in(0.0, 2.0 * PI);
        let horiz = r.uniform_in(c.distance_m[0], c.distance_m[1]);
        let depth = r.uniform_in(c.depth_m[0], c.depth_m[1]);
        let peak = c.peak_law.draw(r.uniform(), c.peak_fs[0], c.peak_fs[1]);
        let decay_s = r.uniform_in(c.decay_s[0], c.decay_s[1]);
        let ring_hz = r.uniform_in(2_000.0, 15_000.0);
        let phase_rad = r.uniform_in(0.0, 2.0 * PI);
        let pose = buoy_at(centre_s);
        let o = pose.position_ned_m;
        let src = [
            o[0] + horiz * bearing.cos(),
            o[1] + horiz * bearing.sin(),
            depth,
        ];
        let centre = [o[0], o[1], o[2] + self.array.hydrophone_depth_m];
        let r0 = distance(src, centre).max(1e-3);
        let hyd = pose.hydrophones_ned_m(&self.array);
        let mut arrival_s = [0.0; HYDROPHONE_COUNT];
        let mut amplitude_fs = [0.0; HYDROPHONE_COUNT];
        for i in 0..HYDROPHONE_COUNT {
            let ri = distance(src, hyd[i]).max(1e-3);
            arrival_s[i] = centre_s + (ri - r0) / self.sound_speed_m_per_s;
            amplitude_fs[i] = peak * r0 / ri;
        }
        Click {
            arrival_s,
            amplitude_fs,
            decay_s,
            ring_hz,
            phase_rad,
        }
    }

    /// Adds the clicks of the block `[n0, n0 + len)` (all channels the same
    /// length) for a buoy whose pose at time `t` is `buoy_at(t)`.
    pub fn add_to(
        &mut self,
        mut channels: [&mut [f32]; HYDROPHONE_COUNT],
        n0: u64,
        buoy_at: &impl Fn(f64) -> BuoyPose,
    ) {
        let len = channels.iter().map(|c| c.len()).min().unwrap_or(0);
        let fs = self.sample_rate_hz;
        let t_end = (n0 + len as u64) as f64 / fs;
        // Carried-over clicks first.
        for click in &self.pending {
            click.add_to(&mut channels, n0, fs);
        }
        self.pending.retain(|c| c.end_s() >= t_end);
        // A click can reach a hydrophone up to R/c before the array centre.
        let lead_s = self.array.radius_m() / self.sound_speed_m_per_s + 1.0 / fs;
        while self.next_centre_s < t_end + lead_s {
            let click = self.make_click(self.next_centre_s, buoy_at);
            self.clicks_made += 1;
            click.add_to(&mut channels, n0, fs);
            if click.end_s() >= t_end {
                self.pending.push(click);
            }
            self.next_centre_s += Self::gap_s(&mut self.rng, self.config.rate_per_s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::propagation::BuoyTrack;

    fn run(block: usize, n: usize) -> (Vec<[f32; 3]>, u64) {
        let cfg = ShrimpConfig {
            rate_per_s: 200.0,
            ..ShrimpConfig::default()
        };
        let mut s = ShrimpClicks::new(3, &cfg, 40_000.0, &ArrayGeometry::default(), 1500.0);
        let buoy = BuoyTrack::fixed(BuoyPose::default());
        let out = crate::synth::render_in_blocks(block, n, |abc, start| {
            s.add_to(abc, start as u64, &|t| buoy.at(t))
        });
        (out, s.clicks_made())
    }

    #[test]
    fn clicks_are_block_independent_loud_and_poisson() {
        let n = 80_000; // 2 s
        let (whole, made) = run(n, n);
        assert_eq!(whole, run(1, n).0);
        assert_eq!(whole, run(313, n).0);
        // 200 per second for 2 s: 400 ± a few σ (σ = 20).
        assert!((320..480).contains(&made), "{made}");
        let peak = whole
            .iter()
            .flat_map(|s| s.iter())
            .fold(0f32, |m, &x| m.max(x.abs()));
        assert!(peak > 0.3, "{peak}");
    }

    #[test]
    fn pareto_peaks_have_the_stated_tail() {
        // P(peak > x) = (min/x)^α: with α = 1.2, min = 0.01, a tenth of the
        // draws exceed 0.01 · 10^(1/1.2) = 0.068, a hundredth 0.464.
        let law = PeakLaw::Pareto { alpha: 1.2 };
        let mut rng = Rng::new(9);
        let n = 100_000;
        let draws: Vec<f64> = (0..n).map(|_| law.draw(rng.uniform(), 0.01, 4.0)).collect();
        let above = |x: f64| draws.iter().filter(|&&d| d > x).count() as f64 / n as f64;
        assert!((above(0.0681) - 0.1).abs() < 0.005, "{}", above(0.0681));
        assert!((above(0.464) - 0.01).abs() < 0.0015, "{}", above(0.464));
        assert!(draws.iter().all(|&d| (0.01..=4.0).contains(&d)));
    }

    #[test]
    fn delays_are_geometric() {
        let cfg = ShrimpConfig::default();
        let mut s = ShrimpClicks::new(5, &cfg, 40_000.0, &ArrayGeometry::default(), 1500.0);
        let buoy = BuoyTrack::fixed(BuoyPose::default());
        for _ in 0..100 {
            let c = s.make_click(1.0, &|t| buoy.at(t));
            for i in 0..3 {
                for j in 0..3 {
                    let dt = (c.arrival_s[i] - c.arrival_s[j]).abs();
                    assert!(dt <= 0.6 / 1500.0 + 1e-12, "{dt}");
                }
            }
        }
    }
}
