//! Named scenario presets for tests, fixtures and the accuracy report.
//!
//! Every preset keeps the buoy at rest at the NED origin, heading north,
//! and places the UUV at bearing 30° (true) from it; all use the default
//! 40 kHz, 0.2 s, 1500 m/s, 10 kHz 1 ms tone unless overridden. The level is
//! the direct-path SNR of issue 2 (pulse power `A²/2` over the white noise's
//! variance per sample, σ = 0.01 full scale), exactly, on every channel of
//! every ping — except `moving`, which uses 1/r spreading referred to its
//! starting range.
//!
//! The pulse's envelope defaults to [`DEFAULT_ENVELOPE`], a resonant
//! transducer (a real one never emits a rectangle); `ScenarioParams::envelope`
//! (`synth --envelope`) picks any member of the family, the rectangle
//! included.

use super::clicks::ShrimpConfig;
use super::config::{Bottom, Dropouts, Multipath, SignalLevel, SynthConfig, SynthError};
use super::noise::ShipNoiseConfig;
use super::propagation::LinearTrack;
use crate::waveform::{Envelope, Waveform};

/// A named preset.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Scenario {
    /// White noise only, at the stated SNR; UUV static at 100 m, 10 m deep.
    White,
    /// White noise; UUV static at 280 m slant range, 20 m deep: time of
    /// flight ≈ 0.187 s, close to the 0.2 s interval.
    Static280m,
    /// 15 m of water, UUV 10 m deep at 30 m: an inverted surface echo
    /// 0.134 ms (1.34 carrier periods) after the direct path, overlapping it
    /// and adding to it, and a bottom echo (coefficient 0.5) 3.1 ms after.
    ShallowMultipath,
    /// UUV nearly below the buoy (20 m deep, 1.5 m off): the inverted
    /// surface echo arrives 0.399 ms (≈ 4 carrier periods) after the direct
    /// path and nearly cancels it where they overlap; bottom at 30 m
    /// (coefficient 0.5), 13.3 ms after.
    Overhead,
    /// Harbour: ship noise (broadband below ≈ 300 Hz plus 4 tonals below
    /// 1.8 kHz) and snapping-shrimp clicks (40/s, up to 0.8 full scale);
    /// UUV static at 80 m, 6 m deep.
    Harbour,
    /// 30 % of pings dropped, interferer bursts (±3 % of the carrier,
    /// 0.2–0.6 ms or 2–10 ms) in 80 % of the dropped windows and before the
    /// true arrival in 30 % of the emitted pings; UUV at 120 m.
    Dropouts,
    /// Output gain so the direct path's peak is 2× full scale: the pulse
    /// saturates (use with int16 output); UUV at 100 m.
    Clipped,
    /// UUV on a straight line at 1 m/s (10 m deep, starting 60 m away),
    /// 1/r spreading referred to the starting range.
    Moving,
}

/// Overrides common to all presets (`None` keeps the preset's value).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ScenarioParams {
    /// Seed.
    pub seed: u64,
    /// Direct-path SNR, dB (at the starting range for `moving`).
    pub snr_db: Option<f64>,
    /// Slant range from the array centre to the UUV at t = 0, m.
    pub range_m: Option<f64>,
    /// UUV depth, m.
    pub depth_m: Option<f64>,
    /// Pulse length, ms.
    pub pulse_ms: Option<f64>,
    /// Raised-cosine edge ramps of the pulse, µs (`None`: rectangular, the
    /// project's default waveform). With a rectangular envelope and an
    /// unknown carrier phase the sub-sample start is not identifiable from
    /// the samples (see `docs/synth.md`); ramps make it so. Overrides
    /// `envelope` when both are given.
    pub ramp_us: Option<f64>,
    /// The pulse's envelope (`None`: [`DEFAULT_ENVELOPE`]).
    pub envelope: Option<Envelope>,
}

/// The presets' envelope unless told otherwise: the tone through a
/// band-pass transducer of quality 8 (envelope time constant
/// `τ = Q/(π f0)` = 0.255 ms at 10 kHz, rising as `1 − e^(−t/τ)` and
/// ringing for `6τ` after the drive stops), in the middle of the Q 3–15
/// of real tonpilz and ring transducers.
pub const DEFAULT_ENVELOPE: Envelope = Envelope::Resonator { q: 8.0 };

/// Peak of the clipped preset's direct path, × full scale.
pub const CLIPPED_PEAK_FS: f64 = 2.0;
/// Bearing of the UUV from the buoy in every preset, degrees true.
pub const PRESET_BEARING_DEG: f64 = 30.0;

impl Scenario {
    /// Every preset, in the order of [`Scenario::NAMES`].
    pub const ALL: [Scenario; 8] = [
        Scenario::White,
        Scenario::Static280m,
        Scenario::ShallowMultipath,
        Scenario::Overhead,
        Scenario::Harbour,
        Scenario::Dropouts,
        Scenario::Clipped,
        Scenario::Moving,
    ];

    /// The names the CLI accepts.
    pub const NAMES: [&'static str; 8] = [
        "white",
        "static-280m",
        "shallow-multipath",
        "overhead",
        "harbour",
        "dropouts",
        "clipped",
        "moving",
    ];

    /// The CLI name.
    pub fn name(self) -> &'static str {
        let i = Scenario::ALL.iter().position(|&s| s == self).unwrap_or(0);
        Scenario::NAMES[i]
    }

    /// The preset called `name`.
    pub fn from_name(name: &str) -> Result<Scenario, SynthError> {
        Scenario::NAMES
            .iter()
            .position(|&n| n == name)
            .map(|i| Scenario::ALL[i])
            .ok_or_else(|| SynthError::UnknownScenario {
                name: name.to_string(),
            })
    }

    /// Whether the preset is meant to be written as 16-bit integers.
    pub fn prefers_i16(self) -> bool {
        matches!(self, Scenario::Clipped)
    }

    fn defaults(self) -> (f64, f64, f64) {
        // (slant range m, depth m, SNR dB)
        match self {
            Scenario::White => (100.0, 10.0, 20.0),
            Scenario::Static280m => (280.0, 20.0, 20.0),
            Scenario::ShallowMultipath => (30.0, 10.0, 20.0),
            Scenario::Overhead => (19.757, 20.0, 20.0),
            Scenario::Harbour => (80.0, 6.0, 20.0),
            Scenario::Dropouts => (120.0, 10.0, 20.0),
            Scenario::Clipped => (100.0, 10.0, 20.0),
            Scenario::Moving => (60.0, 10.0, 20.0),
        }
    }

    /// The configuration of this preset with `params` applied (validated).
    pub fn config(self, params: &ScenarioParams) -> Result<SynthConfig, SynthError> {
        let (range0, depth0, snr0) = self.defaults();
        let range_m = params.range_m.unwrap_or(range0);
        let depth_m = params.depth_m.unwrap_or(depth0);
        let snr_db = params.snr_db.unwrap_or(snr0);
        let mut cfg = SynthConfig {
            seed: params.seed,
            ..SynthConfig::default()
        };
        if let Some(ms) = params.pulse_ms {
            cfg.waveform = Waveform {
                duration_s: ms * 1e-3,
                ..cfg.waveform
            };
        }
        cfg.waveform.envelope = params.envelope.unwrap_or(DEFAULT_ENVELOPE);
        if let Some(us) = params.ramp_us {
            cfg.waveform = cfg.waveform.with_ramps(us * 1e-6);
        }
        let bad = |field, value, expected| SynthError::BadField {
            field,
            value,
            expected,
        };
        if !(depth_m.is_finite() && depth_m > 0.0) {
            return Err(bad(
                "depth_m",
                depth_m,
                "finite and > 0 (below the surface)",
            ));
        }
        let dz = depth_m - cfg.array.hydrophone_depth_m;
        if !(range_m.is_finite() && range_m > dz.abs() && range_m <= 1e5) {
            return Err(bad(
                "range_m",
                range_m,
                "finite, at most 100 km, and longer than the depth below the hydrophones",
            ));
        }
        let horizontal_m = (range_m * range_m - dz * dz).sqrt();
        let bearing = PRESET_BEARING_DEG.to_radians();
        let start = [
            horizontal_m * bearing.cos(),
            horizontal_m * bearing.sin(),
            depth_m,
        ];
        cfg.beacon = LinearTrack::fixed(start);
        cfg.level = SignalLevel::DirectSnrDb { snr_db };
        match self {
            Scenario::White | Scenario::Static280m => {}
            Scenario::ShallowMultipath => {
                cfg.multipath = Multipath {
                    surface_coefficient: Some(-1.0),
                    bottom: Some(Bottom {
                        water_depth_m: 15.0_f64.max(depth_m + 1.0),
                        coefficient: 0.5,
                    }),
                };
            }
            Scenario::Overhead => {
                cfg.multipath = Multipath {
                    surface_coefficient: Some(-1.0),
                    bottom: Some(Bottom {
                        water_depth_m: 30.0_f64.max(depth_m + 1.0),
                        coefficient: 0.5,
                    }),
                };
            }
            Scenario::Harbour => {
                cfg.ship = Some(ShipNoiseConfig::default());
                cfg.shrimp = Some(ShrimpConfig {
                    depth_m: [8.0_f64.max(depth_m), 12.0_f64.max(depth_m + 1.0)],
                    ..ShrimpConfig::default()
                });
            }
            Scenario::Dropouts => {
                cfg.dropouts = Dropouts {
                    drop_probability: 0.3,
                    burst_in_dropped_probability: 0.8,
                    burst_before_arrival_probability: 0.3,
                    ..Dropouts::NONE
                };
            }
            Scenario::Clipped => {
                let a = cfg.noise_rms_fs * (2.0 * 10f64.powf(snr_db / 10.0)).sqrt();
                cfg.output_gain = CLIPPED_PEAK_FS / a;
            }
            Scenario::Moving => {
                // Straight line at 1 m/s, heading 120° true (across and
                // toward the buoy's east side).
                let course = 120f64.to_radians();
                cfg.beacon.velocity_ned_m_per_s = [course.cos(), course.sin(), 0.0];
                cfg.level = SignalLevel::SpreadingSnrDb {
                    snr_db,
                    reference_range_m: range_m,
                };
            }
        }
        cfg.validate()?;
        Ok(cfg)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_round_trip_and_every_preset_is_valid() {
        for (s, n) in Scenario::ALL.iter().zip(Scenario::NAMES) {
            assert_eq!(Scenario::from_name(n).unwrap(), *s);
            assert_eq!(s.name(), n);
            s.config(&ScenarioParams::default()).unwrap();
        }
        let e = Scenario::from_name("nope").unwrap_err();
        assert!(e.to_string().contains("white, static-280m"), "{e}");
    }

    #[test]
    fn bad_overrides_are_named() {
        let p = ScenarioParams {
            range_m: Some(5.0),
            depth_m: Some(20.0),
            ..ScenarioParams::default()
        };
        let e = Scenario::White.config(&p).unwrap_err();
        assert!(e.to_string().starts_with("range_m"), "{e}");
        let p = ScenarioParams {
            pulse_ms: Some(-1.0),
            ..ScenarioParams::default()
        };
        assert!(Scenario::White.config(&p).is_err());
        let p = ScenarioParams {
            ramp_us: Some(600.0),
            ..ScenarioParams::default()
        };
        let e = Scenario::White.config(&p).unwrap_err();
        assert!(e.to_string().contains("ramp"), "{e}");
        let p = ScenarioParams {
            ramp_us: Some(100.0),
            pulse_ms: Some(2.0),
            ..ScenarioParams::default()
        };
        let w = Scenario::White.config(&p).unwrap().waveform;
        assert_eq!(w, Waveform::tone(10_000.0, 2e-3).with_ramps(100.0 * 1e-6));
        let p = ScenarioParams {
            envelope: Some(Envelope::Resonator { q: 60.0 }),
            ..ScenarioParams::default()
        };
        let e = Scenario::White.config(&p).unwrap_err();
        assert!(e.to_string().contains("quality"), "{e}");
    }

    #[test]
    fn the_default_envelope_is_the_transducer_and_rect_stays_an_option() {
        let w = Scenario::White
            .config(&ScenarioParams::default())
            .unwrap()
            .waveform;
        assert_eq!(w.envelope, DEFAULT_ENVELOPE);
        let p = ScenarioParams {
            envelope: Some(Envelope::Rectangular),
            ..ScenarioParams::default()
        };
        assert_eq!(
            Scenario::Harbour.config(&p).unwrap().waveform,
            Waveform::default()
        );
    }
}
