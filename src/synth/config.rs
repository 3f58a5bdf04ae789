//! Everything a synthesized capture depends on, in one plain struct.

use super::clicks::ShrimpConfig;
use super::noise::{ShipNoiseConfig, MAX_TONALS};
use super::propagation::{BuoyPose, BuoyTrack, LinearTrack, PropagationError};
use crate::geometry::ArrayGeometry;
use crate::waveform::{Waveform, WaveformError};

/// How loud the beacon's direct path is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SignalLevel {
    /// Every channel of every ping gets exactly this direct-path SNR:
    /// `A²/2 / σ² = 10^(snr_db/10)`, with `A` the direct path's peak amplitude
    /// and `σ` the white noise's standard deviation per sample
    /// ([`SynthConfig::noise_rms_fs`]). The definition of issue 2; reflected
    /// paths keep their 1/r level and reflection coefficient relative to
    /// the direct path.
    DirectSnrDb {
        /// Direct-path SNR, dB.
        snr_db: f64,
    },
    /// Physical 1/r spreading: a direct path of length `reference_range_m`
    /// has SNR `snr_db` (same definition); a path of length `r` has
    /// amplitude `A_ref · reference_range_m / r`.
    SpreadingSnrDb {
        /// SNR at the reference range, dB.
        snr_db: f64,
        /// Reference path length, m.
        reference_range_m: f64,
    },
    /// Physical 1/r spreading with an absolute level: a path of length `r`
    /// has peak amplitude `amplitude_fs · reference_range_m / r`, whatever
    /// the noise (use this for noise-free captures).
    Amplitude {
        /// Peak amplitude at the reference range, full-scale units.
        amplitude_fs: f64,
        /// Reference path length, m.
        reference_range_m: f64,
    },
}

/// Surface and bottom image paths.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Multipath {
    /// Reflection coefficient of the sea surface, or `None` for no surface
    /// path. A calm sea surface is a pressure-release boundary: −1 (the echo
    /// is inverted).
    pub surface_coefficient: Option<f64>,
    /// The flat bottom, or `None` for deep water.
    pub bottom: Option<Bottom>,
}

impl Multipath {
    /// Direct path only.
    pub const NONE: Multipath = Multipath {
        surface_coefficient: None,
        bottom: None,
    };
}

/// A flat bottom.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Bottom {
    /// Water depth, m.
    pub water_depth_m: f64,
    /// Reflection coefficient (e.g. 0.3–0.7 for sand or mud at grazing angles).
    pub coefficient: f64,
}

/// Dropped pings and spurious 10 kHz interferers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dropouts {
    /// Probability that the beacon stays silent on a ping (the truth says so).
    pub drop_probability: f64,
    /// Probability of an interferer burst in a dropped ping's receive window.
    pub burst_in_dropped_probability: f64,
    /// Probability of an interferer burst in an emitted ping's window that
    /// ends at least [`Dropouts::guard_s`] before the first direct arrival.
    pub burst_before_arrival_probability: f64,
    /// Gap between the end of a burst and the first direct arrival, s.
    pub guard_s: f64,
    /// Burst carrier offset: uniform in ±`carrier_tolerance` × the beacon
    /// carrier (0.03 = ±3 %).
    pub carrier_tolerance: f64,
    /// Burst peak amplitude over the ping's direct-path amplitude, uniform
    /// in `[min, max]`.
    pub amplitude_ratio: [f64; 2],
}

impl Dropouts {
    /// No drops, no bursts.
    pub const NONE: Dropouts = Dropouts {
        drop_probability: 0.0,
        burst_in_dropped_probability: 0.0,
        burst_before_arrival_probability: 0.0,
        guard_s: 1e-3,
        carrier_tolerance: 0.03,
        amplitude_ratio: [0.5, 2.0],
    };
}

/// Short and long interferer bursts: durations uniform in one of these
/// ranges (chosen with equal probability), s. The beacon's 1 ms lies in
/// neither, so the ranging core can reject bursts by their length.
pub const BURST_DURATIONS_S: [[f64; 2]; 2] = [[0.2e-3, 0.6e-3], [2e-3, 10e-3]];

/// The whole description of a synthesized capture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SynthConfig {
    /// Seed of every random draw.
    pub seed: u64,
    /// Sample rate, Hz (40 kHz by default).
    pub sample_rate_hz: f64,
    /// First emission `t_0`, s.
    pub first_emission_s: f64,
    /// Emission interval `T`, s.
    pub interval_s: f64,
    /// Sound speed, m/s (uniform water).
    pub sound_speed_m_per_s: f64,
    /// The beacon's pulse.
    pub waveform: Waveform,
    /// The hydrophone triangle.
    pub array: ArrayGeometry,
    /// The buoy's motion.
    pub buoy: BuoyTrack,
    /// The beacon's (UUV's) motion, NED, m.
    pub beacon: LinearTrack,
    /// Level of the direct path.
    pub level: SignalLevel,
    /// White noise standard deviation per sample, full-scale units.
    pub noise_rms_fs: f64,
    /// Surface and bottom echoes.
    pub multipath: Multipath,
    /// Low-frequency ship noise, if any.
    pub ship: Option<ShipNoiseConfig>,
    /// Snapping-shrimp clicks, if any.
    pub shrimp: Option<ShrimpConfig>,
    /// Dropped pings and interferer bursts.
    pub dropouts: Dropouts,
    /// Gain applied to everything before the converter saturates at ±1 full
    /// scale (1 = none; > 1 to clip loud pulses).
    pub output_gain: f64,
}

impl Default for SynthConfig {
    /// A static UUV 100 m away at 10 m depth, 20 dB direct-path SNR, white
    /// noise of 0.01 full scale, nothing else.
    fn default() -> Self {
        SynthConfig {
            seed: 1,
            sample_rate_hz: 40_000.0,
            first_emission_s: 0.0,
            interval_s: 0.2,
            sound_speed_m_per_s: 1500.0,
            waveform: Waveform::default(),
            array: ArrayGeometry::default(),
            buoy: BuoyTrack::fixed(BuoyPose::default()),
            beacon: LinearTrack::fixed([86.0, 50.0, 10.0]),
            level: SignalLevel::DirectSnrDb { snr_db: 20.0 },
            noise_rms_fs: 0.01,
            multipath: Multipath::NONE,
            ship: None,
            shrimp: None,
            dropouts: Dropouts::NONE,
            output_gain: 1.0,
        }
    }
}

/// What is wrong with a synthesizer configuration or run.
#[derive(Clone, Debug, PartialEq)]
pub enum SynthError {
    /// The pulse cannot be synthesized at this rate.
    Waveform(WaveformError),
    /// A numeric field is out of range.
    BadField {
        /// The field, as `SynthConfig.field` path.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// A ping's time of flight could not be computed.
    Propagation {
        /// The ping.
        ping: u64,
        /// Why.
        error: PropagationError,
    },
    /// The three channel buffers have different lengths.
    ChannelLengths {
        /// Lengths of A, B, C.
        lens: [usize; 3],
    },
    /// No preset by this name.
    UnknownScenario {
        /// The name given.
        name: String,
    },
}

impl core::fmt::Display for SynthError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SynthError::Waveform(e) => write!(f, "{e}"),
            SynthError::BadField {
                field,
                value,
                expected,
            } => write!(f, "{field} = {value}: must be {expected}"),
            SynthError::Propagation { ping, error } => write!(f, "ping {ping}: {error}"),
            SynthError::ChannelLengths { lens } => write!(
                f,
                "channel buffers must have equal lengths, got A {}, B {}, C {}",
                lens[0], lens[1], lens[2]
            ),
            SynthError::UnknownScenario { name } => write!(
                f,
                "unknown scenario '{name}' (expected one of: {})",
                super::scenario::Scenario::NAMES.join(", ")
            ),
        }
    }
}

impl std::error::Error for SynthError {}

impl From<WaveformError> for SynthError {
    fn from(e: WaveformError) -> Self {
        SynthError::Waveform(e)
    }
}

fn check(
    ok: bool,
    field: &'static str,
    value: f64,
    expected: &'static str,
) -> Result<(), SynthError> {
    if ok {
        Ok(())
    } else {
        Err(SynthError::BadField {
            field,
            value,
            expected,
        })
    }
}

/// `level.snr_db` of either SNR level.
fn check_snr_db(snr_db: f64) -> Result<(), SynthError> {
    check(
        snr_db.is_finite() && snr_db.abs() <= 120.0,
        "level.snr_db",
        snr_db,
        "finite, within ±120 dB",
    )
}

/// An SNR level needs white noise to be relative to.
fn check_noise_for_snr(noise_rms_fs: f64) -> Result<(), SynthError> {
    check(
        noise_rms_fs > 0.0,
        "noise_rms_fs",
        noise_rms_fs,
        "> 0 when the level is an SNR",
    )
}

/// `level.reference_range_m` of the levels stated at a reference range.
fn check_reference_range_m(reference_range_m: f64) -> Result<(), SynthError> {
    check(
        reference_range_m.is_finite() && reference_range_m > 0.0,
        "level.reference_range_m",
        reference_range_m,
        "finite and > 0",
    )
}

fn finite3(v: [f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

impl SynthConfig {
    /// The ranging core's configuration that listens to this capture: its
    /// sample rate, emission schedule, sound speed and pulse; the receive
    /// window the whole interval; default detection settings.
    pub fn ranging_config(&self) -> crate::ranging::RangingConfig {
        crate::ranging::RangingConfig {
            sample_rate_hz: self.sample_rate_hz,
            first_emission_s: self.first_emission_s,
            interval_s: self.interval_s,
            window_len_s: self.interval_s,
            sound_speed: crate::acoustics::SoundSpeed::Constant {
                m_per_s: self.sound_speed_m_per_s,
            },
            waveform: self.waveform,
            ..crate::ranging::RangingConfig::default()
        }
    }

    /// Checks every field; the synthesizer runs only on a valid config.
    pub fn validate(&self) -> Result<(), SynthError> {
        let fs = self.sample_rate_hz;
        check(
            fs.is_finite() && fs > 0.0 && fs <= 10e6,
            "sample_rate_hz",
            fs,
            "finite, positive, at most 10 MHz",
        )?;
        self.waveform.validate_for_rate(fs)?;
        check(
            self.first_emission_s.is_finite() && self.first_emission_s >= 0.0,
            "first_emission_s",
            self.first_emission_s,
            "finite and >= 0",
        )?;
        check(
            self.interval_s.is_finite() && self.interval_s > self.waveform.duration_s,
            "interval_s",
            self.interval_s,
            "finite and longer than the pulse",
        )?;
        let c = self.sound_speed_m_per_s;
        check(
            c.is_finite() && (1300.0..=1800.0).contains(&c),
            "sound_speed_m_per_s",
            c,
            "between 1300 and 1800 m/s",
        )?;
        check(
            self.array.side_m.is_finite() && self.array.side_m > 0.0 && self.array.side_m < 100.0,
            "array.side_m",
            self.array.side_m,
            "finite, positive, below 100 m",
        )?;
        check(
            self.array.hydrophone_depth_m.is_finite() && self.array.hydrophone_depth_m > 0.0,
            "array.hydrophone_depth_m",
            self.array.hydrophone_depth_m,
            "finite and > 0 (below the surface)",
        )?;
        let b = &self.buoy;
        check(
            finite3(b.position.start_ned_m) && b.position.start_s.is_finite(),
            "buoy.position.start_ned_m",
            b.position.start_ned_m[0],
            "finite",
        )?;
        check(
            b.position.speed_m_per_s() < 0.1 * c,
            "buoy.position.velocity_ned_m_per_s",
            b.position.speed_m_per_s(),
            "finite and well below the sound speed",
        )?;
        check(
            b.heading_rad.is_finite(),
            "buoy.heading_rad",
            b.heading_rad,
            "finite",
        )?;
        check(
            b.yaw_rate_rad_per_s.is_finite() && b.yaw_rate_rad_per_s.abs() < 10.0,
            "buoy.yaw_rate_rad_per_s",
            b.yaw_rate_rad_per_s,
            "finite, below 10 rad/s",
        )?;
        let u = &self.beacon;
        check(
            finite3(u.start_ned_m) && u.start_s.is_finite(),
            "beacon.start_ned_m",
            u.start_ned_m[0],
            "finite",
        )?;
        check(
            u.start_ned_m[2] > 0.0,
            "beacon.start_ned_m[2] (depth)",
            u.start_ned_m[2],
            "below the surface (> 0 m)",
        )?;
        check(
            u.speed_m_per_s() < 0.1 * c,
            "beacon.velocity_ned_m_per_s",
            u.speed_m_per_s(),
            "finite and well below the sound speed",
        )?;
        match self.level {
            SignalLevel::DirectSnrDb { snr_db } => {
                check_snr_db(snr_db)?;
                check_noise_for_snr(self.noise_rms_fs)?;
            }
            SignalLevel::SpreadingSnrDb {
                snr_db,
                reference_range_m,
            } => {
                check_snr_db(snr_db)?;
                check_reference_range_m(reference_range_m)?;
                check_noise_for_snr(self.noise_rms_fs)?;
            }
            SignalLevel::Amplitude {
                amplitude_fs,
                reference_range_m,
            } => {
                check(
                    amplitude_fs.is_finite() && amplitude_fs >= 0.0,
                    "level.amplitude_fs",
                    amplitude_fs,
                    "finite and >= 0",
                )?;
                check_reference_range_m(reference_range_m)?;
            }
        }
        check(
            self.noise_rms_fs.is_finite() && self.noise_rms_fs >= 0.0,
            "noise_rms_fs",
            self.noise_rms_fs,
            "finite and >= 0",
        )?;
        if let Some(k) = self.multipath.surface_coefficient {
            check(
                k.is_finite() && k.abs() <= 1.0,
                "multipath.surface_coefficient",
                k,
                "finite, |k| <= 1",
            )?;
        }
        if let Some(bot) = self.multipath.bottom {
            check(
                bot.coefficient.is_finite() && bot.coefficient.abs() <= 1.0,
                "multipath.bottom.coefficient",
                bot.coefficient,
                "finite, |k| <= 1",
            )?;
            check(
                bot.water_depth_m.is_finite() && bot.water_depth_m > self.array.hydrophone_depth_m,
                "multipath.bottom.water_depth_m",
                bot.water_depth_m,
                "finite and deeper than the hydrophones",
            )?;
            check(
                u.start_ned_m[2] < bot.water_depth_m,
                "beacon.start_ned_m[2] (depth)",
                u.start_ned_m[2],
                "above the bottom",
            )?;
        }
        if let Some(s) = &self.ship {
            check(
                s.broadband_rms_fs.is_finite() && s.broadband_rms_fs >= 0.0,
                "ship.broadband_rms_fs",
                s.broadband_rms_fs,
                "finite and >= 0",
            )?;
            check(
                s.corner_hz.is_finite() && s.corner_hz > 0.0 && s.corner_hz < 0.45 * fs,
                "ship.corner_hz",
                s.corner_hz,
                "between 0 and 0.45 x the sample rate",
            )?;
            check(
                s.tonal_count <= MAX_TONALS,
                "ship.tonal_count",
                s.tonal_count as f64,
                "at most 8",
            )?;
            check(
                s.max_tonal_hz.is_finite() && s.max_tonal_hz > 50.0 && s.max_tonal_hz < 0.45 * fs,
                "ship.max_tonal_hz",
                s.max_tonal_hz,
                "above 50 Hz and below 0.45 x the sample rate",
            )?;
            check(
                s.tonal_amplitude_fs.is_finite() && s.tonal_amplitude_fs >= 0.0,
                "ship.tonal_amplitude_fs",
                s.tonal_amplitude_fs,
                "finite and >= 0",
            )?;
            if let Some(f) = s.blade_rate_hz {
                check(
                    f.is_finite() && f > 0.0 && f * (s.tonal_count as f64) < 0.45 * fs,
                    "ship.blade_rate_hz",
                    f,
                    "positive, its highest harmonic below 0.45 x the sample rate",
                )?;
            }
        }
        if let Some(s) = &self.shrimp {
            if let Some((field, value)) = s.invalid_field() {
                return Err(SynthError::BadField {
                    field,
                    value,
                    expected: "finite, non-negative, [min, max] with min <= max (rate <= 10000/s, decay <= 1 ms)",
                });
            }
        }
        let d = &self.dropouts;
        for (field, p) in [
            ("dropouts.drop_probability", d.drop_probability),
            (
                "dropouts.burst_in_dropped_probability",
                d.burst_in_dropped_probability,
            ),
            (
                "dropouts.burst_before_arrival_probability",
                d.burst_before_arrival_probability,
            ),
        ] {
            check(
                (0.0..=1.0).contains(&p),
                field,
                p,
                "a probability in [0, 1]",
            )?;
        }
        check(
            d.guard_s.is_finite() && d.guard_s >= 0.0,
            "dropouts.guard_s",
            d.guard_s,
            "finite and >= 0",
        )?;
        check(
            (0.0..0.5).contains(&d.carrier_tolerance),
            "dropouts.carrier_tolerance",
            d.carrier_tolerance,
            "in [0, 0.5)",
        )?;
        check(
            d.amplitude_ratio[0].is_finite()
                && d.amplitude_ratio[0] >= 0.0
                && d.amplitude_ratio[1] >= d.amplitude_ratio[0]
                && d.amplitude_ratio[1].is_finite(),
            "dropouts.amplitude_ratio",
            d.amplitude_ratio[0],
            "finite [min, max] with 0 <= min <= max",
        )?;
        check(
            self.output_gain.is_finite() && self.output_gain > 0.0,
            "output_gain",
            self.output_gain,
            "finite and > 0",
        )?;
        Ok(())
    }

    /// Emission time of ping `k`, s.
    pub fn emission_s(&self, k: u64) -> f64 {
        self.first_emission_s + k as f64 * self.interval_s
    }

    /// Water depth used for the bottom image (infinite without a bottom).
    pub fn water_depth_m(&self) -> f64 {
        self.multipath
            .bottom
            .map_or(f64::INFINITY, |b| b.water_depth_m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_valid_and_bad_fields_are_named() {
        SynthConfig::default().validate().unwrap();
        let bad = SynthConfig {
            interval_s: 0.0,
            ..SynthConfig::default()
        };
        match bad.validate() {
            Err(SynthError::BadField { field, .. }) => assert_eq!(field, "interval_s"),
            other => panic!("{other:?}"),
        }
        let bad = SynthConfig {
            sample_rate_hz: 20_000.0,
            ..SynthConfig::default()
        };
        assert!(matches!(bad.validate(), Err(SynthError::Waveform(_))));
        let bad = SynthConfig {
            noise_rms_fs: f64::NAN,
            ..SynthConfig::default()
        };
        assert!(bad.validate().is_err());
        let mut bad = SynthConfig::default();
        bad.multipath.bottom = Some(Bottom {
            water_depth_m: 5.0,
            coefficient: 0.5,
        });
        let e = bad.validate().unwrap_err();
        assert!(e.to_string().contains("above the bottom"), "{e}");
    }
}
