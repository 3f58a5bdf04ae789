//! Differential-thrust mixer: desired surge speed and yaw rate → left/right
//! normalised thrust and PWM pulse widths.
//!
//! A positive yaw rate is clockwise seen from above (bow to starboard), which
//! needs more thrust on the LEFT thruster: `left = u + r`, `right = u − r`
//! with `u = surge / max_surge`, `r = yaw_rate / max_yaw_rate`. When
//! `|u| + |r|` exceeds the thrust limit, yaw keeps priority and surge is
//! reduced, so the buoy still turns when it is commanded to full speed.
//!
//! Calibration against quadratic drag: in steady state the thrust balances
//! `d·x + d₂·x|x|`, not a linear drag, so a command linear in the rate
//! overshoots every rate below full scale (a hull whose yaw drag is 60 %
//! quadratic at full rate spins at 0.29 rad/s when 0.25 is asked for). With
//! `yaw_quadratic_fraction = q = d₂·x_full² / (d·x_full + d₂·x_full²)` the
//! normalised command is `(1 − q)·ρ + q·ρ|ρ|` (ρ = rate / full rate), which
//! is exactly the steady-state thrust fraction; likewise for surge.
//! `q = 0` (default) is the linear mixer.

/// Mixer configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MixerConfig {
    /// Surge speed reached with both thrusters at normalised thrust 1, m/s.
    pub full_surge_m_per_s: f64,
    /// Yaw rate reached with full opposite thrust (left +1, right −1), rad/s.
    pub full_yaw_rate_rad_s: f64,
    /// Largest normalised thrust magnitude sent to a thruster, in (0, 1].
    pub thrust_limit: f64,
    /// Normalised commands with magnitude below this are sent as 0, in [0, 1).
    pub dead_band: f64,
    /// Whether thrusters may run in reverse (negative thrust).
    pub reverse_allowed: bool,
    /// PWM pulse width at zero thrust, µs.
    pub pwm_neutral_us: f64,
    /// PWM pulse-width change for normalised thrust ±1, µs (1500 ± 400 µs).
    pub pwm_full_scale_us: f64,
    /// Fraction of the full-rate surge drag that is quadratic, in [0, 1].
    pub surge_quadratic_fraction: f64,
    /// Fraction of the full-rate yaw drag that is quadratic, in [0, 1].
    pub yaw_quadratic_fraction: f64,
}

impl Default for MixerConfig {
    fn default() -> Self {
        MixerConfig {
            full_surge_m_per_s: 1.5,
            full_yaw_rate_rad_s: 1.0,
            thrust_limit: 1.0,
            dead_band: 0.02,
            reverse_allowed: true,
            pwm_neutral_us: 1500.0,
            pwm_full_scale_us: 400.0,
            surge_quadratic_fraction: 0.0,
            yaw_quadratic_fraction: 0.0,
        }
    }
}

/// One thruster command pair.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ThrusterCommand {
    /// Left thruster, normalised thrust in [−limit, limit].
    pub left: f64,
    /// Right thruster, normalised thrust in [−limit, limit].
    pub right: f64,
    /// Left PWM pulse width, µs.
    pub left_pwm_us: f64,
    /// Right PWM pulse width, µs.
    pub right_pwm_us: f64,
    /// The request had to be reduced to respect the thrust limit or the
    /// no-reverse rule.
    pub saturated: bool,
}

impl MixerConfig {
    /// Mixes a surge speed (m/s) and a yaw rate (rad/s). Non-finite inputs
    /// are treated as 0.
    pub fn mix(&self, surge_m_per_s: f64, yaw_rate_rad_s: f64) -> ThrusterCommand {
        let finite = |x: f64| if x.is_finite() { x } else { 0.0 };
        let limit = self.thrust_limit;
        let shape = |rho: f64, q: f64| (1.0 - q) * rho + q * rho * rho.abs();
        let u_req = finite(shape(
            surge_m_per_s / self.full_surge_m_per_s,
            self.surge_quadratic_fraction,
        ));
        let r_req = finite(shape(
            yaw_rate_rad_s / self.full_yaw_rate_rad_s,
            self.yaw_quadratic_fraction,
        ));
        let r = r_req.clamp(-limit, limit);
        let room = (limit - r.abs()).max(0.0);
        let u = u_req.clamp(-room, room);
        let mut left = u + r;
        let mut right = u - r;
        let mut saturated = u != u_req || r != r_req;
        if !self.reverse_allowed {
            if left < 0.0 || right < 0.0 {
                saturated = true;
            }
            left = left.max(0.0);
            right = right.max(0.0);
        }
        let db = |x: f64| if x.abs() < self.dead_band { 0.0 } else { x };
        left = db(left);
        right = db(right);
        ThrusterCommand {
            left,
            right,
            left_pwm_us: self.pwm_neutral_us + left * self.pwm_full_scale_us,
            right_pwm_us: self.pwm_neutral_us + right * self.pwm_full_scale_us,
            saturated,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mixes_by_hand() {
        let m = MixerConfig::default();
        // 0.75 m/s of 1.5 → u = 0.5; 0.2 rad/s → r = 0.2: left 0.7, right 0.3.
        let c = m.mix(0.75, 0.2);
        assert!((c.left - 0.7).abs() < 1e-12 && (c.right - 0.3).abs() < 1e-12);
        assert!((c.left_pwm_us - 1780.0).abs() < 1e-9 && (c.right_pwm_us - 1620.0).abs() < 1e-9);
        assert!(!c.saturated);
        // Clockwise spin in place: left forward, right reverse.
        let c = m.mix(0.0, 0.5);
        assert!(c.left > 0.0 && c.right < 0.0);
    }

    #[test]
    fn yaw_priority_dead_band_and_no_reverse() {
        let m = MixerConfig::default();
        let c = m.mix(1.5, 0.6);
        assert!(
            (c.left - 1.0).abs() < 1e-12 && (c.right + 0.2).abs() < 1e-12,
            "{c:?}"
        );
        assert!(c.saturated);
        let c = m.mix(0.015, 0.0);
        assert_eq!((c.left, c.right), (0.0, 0.0));
        assert_eq!(c.left_pwm_us, 1500.0);
        let m = MixerConfig {
            reverse_allowed: false,
            ..m
        };
        let c = m.mix(0.0, 0.5);
        assert_eq!(c.right, 0.0);
        assert!(c.left > 0.0 && c.saturated);
        let c = m.mix(f64::NAN, f64::INFINITY);
        assert!(c.left.is_finite() && c.right.is_finite());
    }

    #[test]
    fn quadratic_calibration_by_hand() {
        let m = MixerConfig {
            full_yaw_rate_rad_s: 0.5,
            yaw_quadratic_fraction: 0.4,
            ..MixerConfig::default()
        };
        // ρ = 0.5: 0.6·0.5 + 0.4·0.25 = 0.4; full rate still 1; sign kept.
        let c = m.mix(0.0, 0.25);
        assert!((c.left - 0.4).abs() < 1e-12 && (c.right + 0.4).abs() < 1e-12);
        assert!((m.mix(0.0, 0.5).left - 1.0).abs() < 1e-12);
        assert!((m.mix(0.0, -0.25).left + 0.4).abs() < 1e-12);
    }
}
