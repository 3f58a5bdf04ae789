//! The beacon's pulse: carrier, duration, envelope, modulation.
//!
//! The same description builds the ranging core's matched-filter template and
//! the synthesizer's received pulses, so the two can never disagree. A pulse
//! emitted at time 0 with carrier phase φ is, for `0 ≤ t < duration_s`,
//!
//! ```text
//! s(t) = env(t) · sin(θ(t) + φ),   θ(t) = 2π·f0·t              (tone)
//!                                   θ(t) = 2π·(f0·t + k·t²/2)   (chirp, k = (f1 − f0)/duration)
//! ```
//!
//! and zero outside `0 ≤ t < support_s()`. Time `t = 0` is the START of the
//! pulse: the instant the project calls the arrival.
//!
//! ## The envelope family
//! All envelopes are real, in [0, 1], and multiply the carrier: the fit's
//! carrier tables and the quadrature matched filter keep working for every
//! member. `D = duration_s` is the drive length (how long the beacon's
//! amplifier drives the transducer).
//!
//! - **Rectangle** (`rect`): `env(t) = 1` on `[0, D)`. The paper's plain
//!   tone burst. Its sampled start is not identifiable within a sample
//!   (`docs/synth.md`), so a fit with it snaps ranges to the sample grid.
//! - **Raised-cosine edges** (`cosine:MS`, ramp `r` in ms): on `[0, D)`,
//!   with `e = min(t, D − t)`, `env = ½(1 − cos(π e / r))` for `e < r`, else 1.
//!   `r = 0` is the rectangle; `r ≤ D/2`.
//! - **Band-pass resonator** (`resonator:Q`): the drive `sin(ω0 t + φ)` on
//!   `[0, D)` through the second-order band-pass resonator tuned to the
//!   carrier, `H(s) = (ω0/Q)·s / (s² + (ω0/Q)·s + ω0²)` (unit gain and zero
//!   phase at ω0). Its impulse response is
//!   `h(t) = (ω0/Q)·e^(−t/τ)·[cos ωd t − (1/(ωd τ))·sin ωd t]` for `t ≥ 0`,
//!   with the envelope time constant `τ = 2Q/ω0 = Q/(π f0)` (s) and
//!   `ωd = ω0·√(1 − 1/(4Q²))`. Shifted to the carrier, its complex envelope
//!   is the one-pole low-pass `(1/τ)·e^(−t/τ)` (the narrowband equivalent;
//!   what it leaves out, the counter-rotating image and the detuning
//!   `ω0 − ωd`, is of relative size `1/(2Q)` for a few `τ` after each
//!   switching instant). The envelope is therefore the low-pass's step
//!   response and, after the drive stops, its free decay (the ringing):
//!
//!   ```text
//!   env(t) = 1 − e^(−t/τ)                       0 ≤ t < D
//!   env(t) = (1 − e^(−D/τ))·e^(−(t − D)/τ)      D ≤ t < D + 6τ
//!   ```
//!
//!   and zero from `D + 6τ` on ([`RESONATOR_TAIL_TIME_CONSTANTS`]). The
//!   carrier runs on through the ringing. `τ` = 0.095 ms at Q = 3,
//!   0.25 ms at Q = 7.85, 0.48 ms at Q = 15 (10 kHz).
//!
//! ## How a template is sampled
//! Sample `n` of a pulse that starts at `τ0` (s) at rate `fs` is
//! `A·value_at(n/fs − τ0, φ)`: the formulas above evaluated at the exact
//! sample time, no rounding of the delay and no interpolation. The
//! synthesizer renders with the same function.

use core::f64::consts::PI;

/// Default carrier, Hz.
pub const DEFAULT_CARRIER_HZ: f64 = 10_000.0;
/// Default pulse length, s.
pub const DEFAULT_DURATION_S: f64 = 1e-3;
/// The lowest sample rate accepted, as a multiple of the highest frequency in the pulse.
pub const MIN_SAMPLE_RATE_PER_MAX_FREQUENCY: f64 = 2.5;
/// Where a resonator's ringing is cut off, in envelope time constants
/// after the drive stops: the envelope is down to e⁻⁶ = 0.25 %. The energy
/// left out is `(A²/2)·(τ fs/2)·e⁻¹²` per path: below one noise variance up
/// to 42 dB SNR at Q = 15 and 40 kHz (`τ fs/2` = 9.5 samples), so the cut is
/// invisible to the fit's residual tests at any SNR the project works at.
pub const RESONATOR_TAIL_TIME_CONSTANTS: f64 = 6.0;
/// The quality factors a resonator envelope accepts. Below 1 the resonator
/// is so broad that its narrowband envelope (error `1/(2Q)`) no longer
/// describes it; above 50 its ringing (`6τ` = 9.5 ms at 10 kHz) outlasts
/// every guard the ranging core keeps around a pulse.
pub const RESONATOR_Q_RANGE: [f64; 2] = [1.0, 50.0];

/// Amplitude envelope of the pulse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Envelope {
    /// Rectangular (the paper's plain tone burst).
    Rectangular,
    /// Raised-cosine ramps of `ramp_s` at each edge, flat in between: the
    /// shape a real transducer emits, with a finite bandwidth.
    Tapered {
        /// Length of each ramp, s (at most half the pulse).
        ramp_s: f64,
    },
    /// The tone through a second-order band-pass resonator of quality `q`
    /// tuned to the carrier: the envelope rises as `1 − e^(−t/τ)`,
    /// `τ = q/(π f0)`, and rings down after the drive stops (module doc).
    Resonator {
        /// Quality factor (dimensionless), in [`RESONATOR_Q_RANGE`].
        q: f64,
    },
}

/// What is wrong with an envelope's text form.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvelopeParseError {
    /// The text given.
    pub text: String,
}

impl core::fmt::Display for EnvelopeParseError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(
            f,
            "envelope `{}`: expected rect, cosine:MS (raised-cosine edges of MS ms, 0 to half the pulse) or resonator:Q (band-pass resonator of quality Q, {} to {})",
            self.text, RESONATOR_Q_RANGE[0], RESONATOR_Q_RANGE[1]
        )
    }
}

impl std::error::Error for EnvelopeParseError {}

impl Envelope {
    /// Parses `rect`, `cosine:MS` (ramp in ms) or `resonator:Q`. The numbers
    /// are checked against a pulse only by [`Waveform::validate`]; here they
    /// must be finite and non-negative (Q inside [`RESONATOR_Q_RANGE`]).
    pub fn parse(text: &str) -> Result<Envelope, EnvelopeParseError> {
        let err = || EnvelopeParseError {
            text: text.to_string(),
        };
        let t = text.trim();
        if t == "rect" || t == "rectangle" {
            return Ok(Envelope::Rectangular);
        }
        let (kind, num) = t.split_once(':').ok_or_else(err)?;
        let x: f64 = num.trim().parse().map_err(|_| err())?;
        match kind.trim() {
            "cosine" if x.is_finite() && x >= 0.0 => Ok(Envelope::Tapered { ramp_s: x * 1e-3 }),
            "resonator" if (RESONATOR_Q_RANGE[0]..=RESONATOR_Q_RANGE[1]).contains(&x) => {
                Ok(Envelope::Resonator { q: x })
            }
            _ => Err(err()),
        }
    }

    /// Whether the envelope is the rectangle (including zero-length ramps).
    pub fn is_rectangular(&self) -> bool {
        match *self {
            Envelope::Rectangular => true,
            Envelope::Tapered { ramp_s } => ramp_s <= 0.0,
            Envelope::Resonator { .. } => false,
        }
    }
}

impl core::fmt::Display for Envelope {
    /// The text form [`Envelope::parse`] reads back.
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            Envelope::Rectangular => write!(f, "rect"),
            Envelope::Tapered { ramp_s } => write!(f, "cosine:{}", ramp_s * 1e3),
            Envelope::Resonator { q } => write!(f, "resonator:{q}"),
        }
    }
}

/// Frequency content of the pulse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Modulation {
    /// A constant carrier at `carrier_hz`.
    Tone,
    /// A linear chirp from `carrier_hz` to `end_hz` over the pulse.
    LinearChirp {
        /// Frequency at the end of the pulse, Hz.
        end_hz: f64,
    },
}

/// The beacon's pulse.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Waveform {
    /// Carrier (start) frequency, Hz.
    pub carrier_hz: f64,
    /// Pulse length, s.
    pub duration_s: f64,
    /// Amplitude envelope.
    pub envelope: Envelope,
    /// Tone or chirp.
    pub modulation: Modulation,
}

impl Default for Waveform {
    fn default() -> Self {
        Waveform {
            carrier_hz: DEFAULT_CARRIER_HZ,
            duration_s: DEFAULT_DURATION_S,
            envelope: Envelope::Rectangular,
            modulation: Modulation::Tone,
        }
    }
}

/// What is wrong with a waveform description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WaveformError {
    /// A frequency is not finite and positive.
    BadFrequency {
        /// The offending value, Hz.
        hz: f64,
    },
    /// The duration is not finite and positive.
    BadDuration {
        /// The offending value, s.
        duration_s: f64,
    },
    /// The ramp is negative, not finite, or longer than half the pulse.
    BadRamp {
        /// The offending ramp, s.
        ramp_s: f64,
        /// The pulse length, s.
        duration_s: f64,
    },
    /// The resonator's quality factor is outside [`RESONATOR_Q_RANGE`].
    BadQ {
        /// The offending quality factor.
        q: f64,
    },
    /// The sample rate cannot represent the pulse.
    SampleRateTooLow {
        /// The stream's sample rate, Hz.
        sample_rate_hz: f64,
        /// The lowest acceptable rate, Hz (2.5 × the highest frequency).
        min_hz: f64,
    },
}

impl core::fmt::Display for WaveformError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match *self {
            WaveformError::BadFrequency { hz } => {
                write!(f, "pulse frequency must be finite and positive, got {hz} Hz")
            }
            WaveformError::BadDuration { duration_s } => write!(
                f,
                "pulse duration must be finite and positive, got {} ms",
                duration_s * 1e3
            ),
            WaveformError::BadRamp { ramp_s, duration_s } => write!(
                f,
                "pulse ramp of {} ms does not fit a {} ms pulse (at most half of it)",
                ramp_s * 1e3,
                duration_s * 1e3
            ),
            WaveformError::BadQ { q } => write!(
                f,
                "resonator quality factor must be within {} to {}, got {q}",
                RESONATOR_Q_RANGE[0], RESONATOR_Q_RANGE[1]
            ),
            WaveformError::SampleRateTooLow {
                sample_rate_hz,
                min_hz,
            } => write!(
                f,
                "sample rate {sample_rate_hz} Hz is too low for this pulse: need at least {min_hz} Hz (2.5 x its highest frequency)"
            ),
        }
    }
}

impl std::error::Error for WaveformError {}

impl Waveform {
    /// A tone burst with a rectangular envelope.
    pub fn tone(carrier_hz: f64, duration_s: f64) -> Self {
        Waveform {
            carrier_hz,
            duration_s,
            ..Waveform::default()
        }
    }

    /// The same pulse with raised-cosine edge ramps of `ramp_s`.
    pub fn with_ramps(mut self, ramp_s: f64) -> Self {
        self.envelope = Envelope::Tapered { ramp_s };
        self
    }

    /// The same pulse with `envelope`.
    pub fn with_envelope(mut self, envelope: Envelope) -> Self {
        self.envelope = envelope;
        self
    }

    /// The resonator's envelope time constant `τ = Q/(π f0)`, s (`None`
    /// for the other envelopes).
    pub fn resonator_time_constant_s(&self) -> Option<f64> {
        match self.envelope {
            Envelope::Resonator { q } => Some(q / (PI * self.carrier_hz)),
            _ => None,
        }
    }

    /// Length of the received pulse, s: where `value_at` is non-zero. The
    /// drive length `duration_s`, plus a resonator's ringing
    /// (`RESONATOR_TAIL_TIME_CONSTANTS · τ`).
    pub fn support_s(&self) -> f64 {
        match self.resonator_time_constant_s() {
            Some(tau) => self.duration_s + RESONATOR_TAIL_TIME_CONSTANTS * tau,
            None => self.duration_s,
        }
    }

    /// Highest instantaneous frequency in the pulse, Hz.
    pub fn max_frequency_hz(&self) -> f64 {
        match self.modulation {
            Modulation::Tone => self.carrier_hz,
            Modulation::LinearChirp { end_hz } => self.carrier_hz.max(end_hz),
        }
    }

    /// Checks the description alone.
    pub fn validate(&self) -> Result<(), WaveformError> {
        let good_hz = |hz: f64| hz.is_finite() && hz > 0.0;
        if !good_hz(self.carrier_hz) {
            return Err(WaveformError::BadFrequency {
                hz: self.carrier_hz,
            });
        }
        if let Modulation::LinearChirp { end_hz } = self.modulation {
            if !good_hz(end_hz) {
                return Err(WaveformError::BadFrequency { hz: end_hz });
            }
        }
        if !(self.duration_s.is_finite() && self.duration_s > 0.0) {
            return Err(WaveformError::BadDuration {
                duration_s: self.duration_s,
            });
        }
        match self.envelope {
            Envelope::Rectangular => {}
            Envelope::Tapered { ramp_s } => {
                if !(ramp_s.is_finite() && ramp_s >= 0.0 && ramp_s <= 0.5 * self.duration_s) {
                    return Err(WaveformError::BadRamp {
                        ramp_s,
                        duration_s: self.duration_s,
                    });
                }
            }
            Envelope::Resonator { q } => {
                if !(RESONATOR_Q_RANGE[0]..=RESONATOR_Q_RANGE[1]).contains(&q) {
                    return Err(WaveformError::BadQ { q });
                }
            }
        }
        Ok(())
    }

    /// Checks the description and that `sample_rate_hz` can carry it
    /// (at least 2.5 × its highest frequency).
    pub fn validate_for_rate(&self, sample_rate_hz: f64) -> Result<(), WaveformError> {
        self.validate()?;
        let min_hz = MIN_SAMPLE_RATE_PER_MAX_FREQUENCY * self.max_frequency_hz();
        if !(sample_rate_hz.is_finite() && sample_rate_hz >= min_hz) {
            return Err(WaveformError::SampleRateTooLow {
                sample_rate_hz,
                min_hz,
            });
        }
        Ok(())
    }

    /// Envelope at `t_s` after the pulse start, in [0, 1]; 0 outside
    /// `[0, support_s())` (formulas in the module doc).
    pub fn envelope_at(&self, t_s: f64) -> f64 {
        if let Envelope::Resonator { q } = self.envelope {
            let tau = q / (PI * self.carrier_hz);
            let d = self.duration_s;
            if !(t_s >= 0.0 && t_s < d + RESONATOR_TAIL_TIME_CONSTANTS * tau) {
                return 0.0;
            }
            return if t_s < d {
                -(-t_s / tau).exp_m1()
            } else {
                -(-d / tau).exp_m1() * (-(t_s - d) / tau).exp()
            };
        }
        if !(t_s >= 0.0 && t_s < self.duration_s) {
            return 0.0;
        }
        match self.envelope {
            Envelope::Rectangular => 1.0,
            Envelope::Tapered { ramp_s } => {
                if ramp_s <= 0.0 {
                    return 1.0;
                }
                let edge = t_s.min(self.duration_s - t_s);
                if edge >= ramp_s {
                    1.0
                } else {
                    0.5 * (1.0 - (PI * edge / ramp_s).cos())
                }
            }
            Envelope::Resonator { .. } => 0.0,
        }
    }

    /// Carrier phase θ(t) at `t_s` after the pulse start, rad (without the
    /// unknown emitted phase).
    pub fn phase_at(&self, t_s: f64) -> f64 {
        match self.modulation {
            Modulation::Tone => 2.0 * PI * self.carrier_hz * t_s,
            Modulation::LinearChirp { end_hz } => {
                let k = (end_hz - self.carrier_hz) / self.duration_s;
                2.0 * PI * (self.carrier_hz * t_s + 0.5 * k * t_s * t_s)
            }
        }
    }

    /// Unit-amplitude pulse value `env(t)·sin(θ(t) + phase_rad)` at `t_s`
    /// after the pulse start; 0 outside the pulse.
    pub fn value_at(&self, t_s: f64, phase_rad: f64) -> f64 {
        let e = self.envelope_at(t_s);
        if e == 0.0 {
            0.0
        } else {
            e * (self.phase_at(t_s) + phase_rad).sin()
        }
    }

    /// Energy of the unit-amplitude pulse divided by its support's worth of
    /// a unit sine, `∫ env² dt / support_s()` (1 for a rectangular tone;
    /// less with ramps or a resonator). With amplitude `A`, the pulse power
    /// is `A²/2 · energy_fraction()` averaged over `support_s()`.
    pub fn energy_fraction(&self) -> f64 {
        match self.envelope {
            Envelope::Rectangular => 1.0,
            Envelope::Tapered { ramp_s } => {
                // ∫ ramp² = ∫0^r ¼(1 − cos(πx/r))² dx = 3r/8 per edge.
                let flat = self.duration_s - 2.0 * ramp_s;
                (flat + 2.0 * 0.375 * ramp_s) / self.duration_s
            }
            Envelope::Resonator { q } => {
                // ∫0^D (1 − e^(−t/τ))² dt = D − 2τ(1 − e^(−D/τ)) + (τ/2)(1 − e^(−2D/τ));
                // ringing: (1 − e^(−D/τ))² · (τ/2)(1 − e^(−2·6)).
                let tau = q / (PI * self.carrier_hz);
                let d = self.duration_s;
                let g = -(-d / tau).exp_m1();
                let g2 = -(-2.0 * d / tau).exp_m1();
                let tail = -(-2.0 * RESONATOR_TAIL_TIME_CONSTANTS).exp_m1();
                let rise = d - 2.0 * tau * g + 0.5 * tau * g2;
                (rise + g * g * 0.5 * tau * tail) / self.support_s()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_is_paper_tone() {
        let w = Waveform::default();
        assert_eq!(w.carrier_hz, 10_000.0);
        assert_eq!(w.duration_s, 1e-3);
        assert!(w.validate_for_rate(40_000.0).is_ok());
        assert!(matches!(
            w.validate_for_rate(20_000.0),
            Err(WaveformError::SampleRateTooLow { .. })
        ));
        assert!(w.validate_for_rate(25_000.0).is_ok());
    }

    #[test]
    fn values_and_support() {
        let w = Waveform::default();
        assert_eq!(w.value_at(-1e-9, 0.0), 0.0);
        assert_eq!(w.value_at(1e-3, 0.0), 0.0);
        // Quarter period of 10 kHz is 25 µs: sin(π/2) = 1.
        assert!((w.value_at(25e-6, 0.0) - 1.0).abs() < 1e-12);
        let t = w.with_ramps(100e-6);
        assert_eq!(t.envelope_at(0.0), 0.0);
        assert!((t.envelope_at(50e-6) - 0.5).abs() < 1e-12);
        assert_eq!(t.envelope_at(500e-6), 1.0);
        assert!((t.energy_fraction() - (0.8 + 0.075) / 1.0).abs() < 1e-12);
    }

    #[test]
    fn bad_descriptions_are_named() {
        assert!(matches!(
            Waveform::tone(f64::NAN, 1e-3).validate(),
            Err(WaveformError::BadFrequency { .. })
        ));
        assert!(matches!(
            Waveform::tone(1e4, 0.0).validate(),
            Err(WaveformError::BadDuration { .. })
        ));
        assert!(matches!(
            Waveform::default().with_ramps(0.6e-3).validate(),
            Err(WaveformError::BadRamp { .. })
        ));
        let chirp = Waveform {
            modulation: Modulation::LinearChirp { end_hz: 12_000.0 },
            ..Waveform::default()
        };
        assert_eq!(chirp.max_frequency_hz(), 12_000.0);
        assert!(chirp.validate_for_rate(29_000.0).is_err());
    }

    #[test]
    fn resonator_envelope_rises_and_rings() {
        // Q = π·f0·τ: τ = 0.25 ms at 10 kHz.
        let q = PI * 10_000.0 * 0.25e-3;
        let w = Waveform::default().with_envelope(Envelope::Resonator { q });
        assert!(w.validate_for_rate(40_000.0).is_ok());
        let tau = w.resonator_time_constant_s().unwrap();
        assert!((tau - 0.25e-3).abs() < 1e-15);
        assert_eq!(w.envelope_at(0.0), 0.0);
        assert!((w.envelope_at(tau) - (1.0 - (-1f64).exp())).abs() < 1e-12);
        let g = 1.0 - (-4f64).exp();
        assert!((w.envelope_at(1e-3) - g).abs() < 1e-12, "continuous at D");
        assert!((w.envelope_at(1e-3 + tau) - g * (-1f64).exp()).abs() < 1e-12);
        assert!((w.support_s() - (1e-3 + 6.0 * tau)).abs() < 1e-15);
        assert_eq!(w.envelope_at(w.support_s()), 0.0);
        assert!(w.envelope_at(w.support_s() - 1e-9) > 0.0);
        // The carrier runs on through the ringing.
        let t = 1.2e-3 + 25e-6;
        assert!((w.value_at(t, 0.0) - w.envelope_at(t) * (2.0 * PI * 1e4 * t).sin()).abs() < 1e-12);
    }

    #[test]
    fn energy_fraction_is_the_integral_of_the_squared_envelope() {
        for env in [
            Envelope::Rectangular,
            Envelope::Tapered { ramp_s: 50e-6 },
            Envelope::Tapered { ramp_s: 0.3e-3 },
            Envelope::Resonator { q: 3.0 },
            Envelope::Resonator { q: 15.0 },
        ] {
            let w = Waveform::default().with_envelope(env);
            let n = 400_000;
            let dt = w.support_s() / n as f64;
            let num: f64 = (0..n)
                .map(|i| w.envelope_at((i as f64 + 0.5) * dt).powi(2) * dt)
                .sum::<f64>()
                / w.support_s();
            assert!(
                (num - w.energy_fraction()).abs() < 1e-6,
                "{env}: {num} vs {}",
                w.energy_fraction()
            );
        }
    }

    /// The resonator envelope against the exact response of
    /// `H(s) = (ω0/Q)s/(s² + (ω0/Q)s + ω0²)` to the gated tone, integrated
    /// as its ODE `y'' + (ω0/Q)y' + ω0²y = (ω0/Q)x'` (RK4, 1 µs/400 steps):
    /// the narrowband envelope differs by the counter-rotating image and
    /// the detuning, at most about `1/(2Q)` of the steady amplitude.
    #[test]
    fn resonator_envelope_is_the_narrowband_response_of_the_band_pass() {
        for q in [3.0, 7.85, 15.0] {
            for phi in [0.0, 1.1, 2.5] {
                let w = Waveform::default().with_envelope(Envelope::Resonator { q });
                let w0 = 2.0 * PI * w.carrier_hz;
                let d = w.duration_s;
                let drive = |t: f64| {
                    if (0.0..d).contains(&t) {
                        (w0 * t + phi).sin()
                    } else {
                        0.0
                    }
                };
                // State (y, z) with z = y' − (ω0/Q)x, so the step of x
                // at switch-on and off needs no delta function.
                let b = w0 / q;
                let f = |t: f64, y: f64, z: f64| {
                    let x = drive(t);
                    (z + b * x, -b * (z + b * x) - w0 * w0 * y)
                };
                let (mut y, mut z) = (0.0f64, 0.0f64);
                let h = 2.5e-9;
                let mut t = 0.0;
                let mut worst = 0.0f64;
                let steps = (w.support_s() / h) as usize;
                for k in 0..steps {
                    let (k1y, k1z) = f(t, y, z);
                    let (k2y, k2z) = f(t + h / 2.0, y + h / 2.0 * k1y, z + h / 2.0 * k1z);
                    let (k3y, k3z) = f(t + h / 2.0, y + h / 2.0 * k2y, z + h / 2.0 * k2z);
                    let (k4y, k4z) = f(t + h, y + h * k3y, z + h * k3z);
                    y += h / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
                    z += h / 6.0 * (k1z + 2.0 * k2z + 2.0 * k3z + k4z);
                    t = (k + 1) as f64 * h;
                    if k % 40 == 0 {
                        worst = worst.max((y - w.value_at(t, phi)).abs());
                    }
                }
                assert!(
                    worst < 0.75 / q,
                    "Q {q} φ {phi}: worst {worst} vs 1/(2Q) = {}",
                    0.5 / q
                );
            }
        }
    }

    #[test]
    fn envelopes_parse_and_print_back() {
        for (text, env) in [
            ("rect", Envelope::Rectangular),
            ("cosine:0.05", Envelope::Tapered { ramp_s: 0.05e-3 }),
            ("resonator:7.5", Envelope::Resonator { q: 7.5 }),
        ] {
            assert_eq!(Envelope::parse(text).unwrap(), env);
            assert_eq!(Envelope::parse(&env.to_string()).unwrap(), env);
        }
        for bad in [
            "",
            "square",
            "cosine",
            "cosine:-1",
            "cosine:x",
            "resonator:0.5",
            "resonator:51",
            "resonator:nan",
        ] {
            let e = Envelope::parse(bad).unwrap_err();
            assert!(e.to_string().contains("expected rect"), "{bad}: {e}");
        }
        assert!(matches!(
            Waveform::default()
                .with_envelope(Envelope::Resonator { q: 0.2 })
                .validate(),
            Err(WaveformError::BadQ { .. })
        ));
        assert!(Envelope::Tapered { ramp_s: 0.0 }.is_rectangular());
        assert!(!Envelope::Resonator { q: 3.0 }.is_rectangular());
    }
}
