//! The realistic capture of issue 8 (item 10): a UUV shuttling between a
//! near and a far slant range at constant speed, its SNR falling with range
//! (1/r spreading from a stated SNR at the near end), a surface and a bottom
//! echo, and a shaped pulse (1 ms 10 kHz tone with raised-cosine edges). The
//! speed bench and the end-to-end `analyze` figures run on it, not on the
//! idealised white-noise fixture.

use super::config::{Bottom, Multipath, SignalLevel, SynthConfig};
use super::propagation::BuoyPose;
use crate::waveform::Waveform;

/// A beacon moving back and forth along a horizontal line through the buoy's
/// vertical at `bearing_rad` (true), at `depth_m`, so that its slant range
/// from the array centre goes `near_m → far_m → near_m` at `speed_m_per_s`
/// along the line (a triangle wave in horizontal distance).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Shuttle {
    /// Slant range at the near end, m.
    pub near_m: f64,
    /// Slant range at the far end, m.
    pub far_m: f64,
    /// UUV depth, m (below the surface).
    pub depth_m: f64,
    /// Depth of the hydrophones, m (the slant ranges are from their plane).
    pub hydrophone_depth_m: f64,
    /// Speed along the line, m/s.
    pub speed_m_per_s: f64,
    /// Bearing of the line from the buoy, rad (true).
    pub bearing_rad: f64,
}

impl Shuttle {
    /// Horizontal distance at slant range `r_m`, m.
    fn horizontal_m(&self, r_m: f64) -> f64 {
        let dz = self.depth_m - self.hydrophone_depth_m;
        (r_m * r_m - dz * dz).max(0.0).sqrt()
    }

    /// Beacon position at `t_s`, NED, m (starts at the near end, outbound).
    pub fn at(&self, t_s: f64) -> [f64; 3] {
        let (h0, h1) = (
            self.horizontal_m(self.near_m),
            self.horizontal_m(self.far_m),
        );
        let leg_s = (h1 - h0) / self.speed_m_per_s;
        let phase = (t_s / leg_s).rem_euclid(2.0);
        let frac = if phase <= 1.0 { phase } else { 2.0 - phase };
        let h = h0 + frac * (h1 - h0);
        [
            h * self.bearing_rad.cos(),
            h * self.bearing_rad.sin(),
            self.depth_m,
        ]
    }
}

/// The capture of issue 8 item 10: 15 ↔ 60 m at 1.5 m/s, 8 m deep in 25 m of
/// water, 10 dB at 15 m (−2 dB at 60 m by 1/r), surface echo ×−0.9, bottom
/// ×+0.5, 1 ms tone with 100 µs raised-cosine edges, white noise only (the
/// harbour noise kinds are the sweep's job). Returns the config (its
/// `beacon` is the near end, static: render with [`Shuttle::at`] through
/// `CaptureSynth::render_with_motion`) and the motion.
pub fn realistic_capture(seed: u64) -> (SynthConfig, Shuttle) {
    let cfg0 = SynthConfig::default();
    let shuttle = Shuttle {
        near_m: 15.0,
        far_m: 60.0,
        depth_m: 8.0,
        hydrophone_depth_m: cfg0.array.hydrophone_depth_m,
        speed_m_per_s: 1.5,
        bearing_rad: 30f64.to_radians(),
    };
    let mut cfg = SynthConfig {
        seed,
        waveform: Waveform::default().with_ramps(100e-6),
        level: SignalLevel::SpreadingSnrDb {
            snr_db: 10.0,
            reference_range_m: 15.0,
        },
        multipath: Multipath {
            surface_coefficient: Some(-0.9),
            bottom: Some(Bottom {
                water_depth_m: 25.0,
                coefficient: 0.5,
            }),
        },
        ..cfg0
    };
    cfg.beacon = super::propagation::LinearTrack::fixed(shuttle.at(0.0));
    (cfg, shuttle)
}

/// The buoy of [`realistic_capture`]: at rest at the origin, heading north.
pub fn buoy_at_rest(_t_s: f64) -> BuoyPose {
    BuoyPose::default()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn slant(s: &Shuttle, p: [f64; 3]) -> f64 {
        let dz = p[2] - s.hydrophone_depth_m;
        (p[0] * p[0] + p[1] * p[1] + dz * dz).sqrt()
    }

    #[test]
    fn shuttles_between_the_stated_ranges() {
        let (cfg, s) = realistic_capture(1);
        cfg.validate().unwrap();
        assert!((slant(&s, s.at(0.0)) - 15.0).abs() < 1e-9);
        let h0 = s.horizontal_m(15.0);
        let h1 = s.horizontal_m(60.0);
        let leg = (h1 - h0) / 1.5;
        assert!((slant(&s, s.at(leg)) - 60.0).abs() < 1e-9);
        assert!((slant(&s, s.at(2.0 * leg)) - 15.0).abs() < 1e-9);
        // Constant speed: 0.1 s moves 0.15 m along the line.
        let (a, b) = (s.at(1.0), s.at(1.1));
        let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
        assert!((d - 0.15).abs() < 1e-9, "{d}");
    }
}
