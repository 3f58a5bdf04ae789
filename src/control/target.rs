//! Constant-velocity Kalman filter of the UUV's horizontal position and
//! velocity in NED, fed with the fixes' covariance (the follower's
//! estimator, [`super::follower`]).
//!
//! State `x = [N, E, v_N, v_E]`, model `ẋ = [v_N, v_E, w_N, w_E]` with white
//! acceleration of power spectral density `q` (m²/s³) per axis (Bar-Shalom,
//! Li, Kirubarajan 2001, *Estimation with Applications to Tracking and
//! Navigation*, Sec. 6.2.2, the "continuous white noise acceleration"
//! model): over `Δt`, `F = [[I, Δt·I], [0, I]]` and
//! `Q = q·[[Δt³/3·I, Δt²/2·I], [Δt²/2·I, Δt·I]]`. The filter is kept at the
//! time of validity of its last fix; predictions to later times (the
//! decision time plus the actuation lead) do not change it.
//!
//! Fixed-size arrays, no allocation, bounded work per call.

/// A UUV fix in NED with its covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetFix {
    /// Time of validity (the ping's emission time), s.
    pub time_s: f64,
    /// North, m.
    pub north_m: f64,
    /// East, m.
    pub east_m: f64,
    /// Covariance of (north, east), m², row-major.
    pub covariance_m2: [[f64; 2]; 2],
}

/// What happened to a fix offered to the filter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FixUse {
    /// The first fix (or the first after a reset): the filter starts at it.
    Initialized,
    /// Used in a measurement update.
    Updated,
    /// Its innovation failed the gate; not used.
    Gated,
    /// Not newer than the last fix, not finite, or with a covariance that
    /// is not positive definite: not used.
    Invalid,
}

/// The filter's estimate at some time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TargetEstimate {
    /// Time of the estimate, s.
    pub time_s: f64,
    /// North, east, m.
    pub position_ned_m: [f64; 2],
    /// Velocity north, east, m/s.
    pub velocity_ned_m_per_s: [f64; 2],
    /// Position standard deviation (√ of the trace of the position block), m.
    pub position_sigma_m: f64,
}

/// The constant-velocity filter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetFilter {
    accel_psd_m2_s3: f64,
    gate_chi2: f64,
    initial_speed_sigma_m_per_s: f64,
    x: [f64; 4],
    p: [[f64; 4]; 4],
    time_s: f64,
    initialized: bool,
    consecutive_gated: u32,
}

/// Consecutive gated fixes after which the filter restarts at the new fix:
/// three fixes in a row failing a gate at `p_fa` each happen by chance with
/// probability `p_fa³` (1e-12 at the default 1e-4), so the target has
/// manoeuvred beyond the model (or the filter diverged).
pub const RESTART_AFTER_GATED: u32 = 3;

fn mat_mul(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut c = [[0.0; 4]; 4];
    for i in 0..4 {
        for j in 0..4 {
            let mut s = 0.0;
            for (k, bk) in b.iter().enumerate() {
                s += a[i][k] * bk[j];
            }
            c[i][j] = s;
        }
    }
    c
}

impl TargetFilter {
    /// A filter with white-acceleration PSD `accel_psd_m2_s3`, an innovation
    /// gate `gate_chi2` on the squared Mahalanobis distance (2 degrees of
    /// freedom) and the velocity uncertainty of a new track
    /// `initial_speed_sigma_m_per_s`. Values are validated by
    /// [`super::follower::FollowerConfig::validate`].
    pub fn new(accel_psd_m2_s3: f64, gate_chi2: f64, initial_speed_sigma_m_per_s: f64) -> Self {
        TargetFilter {
            accel_psd_m2_s3,
            gate_chi2,
            initial_speed_sigma_m_per_s,
            x: [0.0; 4],
            p: [[0.0; 4]; 4],
            time_s: 0.0,
            initialized: false,
            consecutive_gated: 0,
        }
    }

    /// True once a fix has started the filter.
    pub fn is_initialized(&self) -> bool {
        self.initialized
    }

    /// Time of validity of the last fix used, s.
    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// Back to the state after `new()`.
    pub fn reset(&mut self) {
        self.initialized = false;
        self.consecutive_gated = 0;
        self.x = [0.0; 4];
        self.p = [[0.0; 4]; 4];
    }

    fn propagate(&self, dt: f64) -> ([f64; 4], [[f64; 4]; 4]) {
        let x = &self.x;
        let xp = [x[0] + dt * x[2], x[1] + dt * x[3], x[2], x[3]];
        let mut f = [[0.0; 4]; 4];
        for (i, row) in f.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        f[0][2] = dt;
        f[1][3] = dt;
        let fp = mat_mul(&f, &self.p);
        let mut pp = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                let mut s = 0.0;
                for k in 0..4 {
                    s += fp[i][k] * f[j][k];
                }
                pp[i][j] = s;
            }
        }
        let q = self.accel_psd_m2_s3;
        let (q11, q12, q22) = (q * dt * dt * dt / 3.0, q * dt * dt / 2.0, q * dt);
        for a in 0..2 {
            pp[a][a] += q11;
            pp[a][a + 2] += q12;
            pp[a + 2][a] += q12;
            pp[a + 2][a + 2] += q22;
        }
        (xp, pp)
    }

    /// Offers a fix. Fixes must arrive in time order.
    pub fn update(&mut self, fix: &TargetFix) -> FixUse {
        let r = fix.covariance_m2;
        let finite = [
            fix.time_s,
            fix.north_m,
            fix.east_m,
            r[0][0],
            r[0][1],
            r[1][1],
        ]
        .iter()
        .all(|v| v.is_finite());
        let det_r = r[0][0] * r[1][1] - r[0][1] * r[1][0];
        if !finite || r[0][0] <= 0.0 || det_r <= 0.0 {
            return FixUse::Invalid;
        }
        if !self.initialized || self.consecutive_gated >= RESTART_AFTER_GATED {
            // Restart at the fix; keep the velocity of a restarted track.
            let v = if self.initialized {
                [self.x[2], self.x[3]]
            } else {
                [0.0; 2]
            };
            self.x = [fix.north_m, fix.east_m, v[0], v[1]];
            let sv2 = self.initial_speed_sigma_m_per_s * self.initial_speed_sigma_m_per_s;
            self.p = [[0.0; 4]; 4];
            self.p[0][0] = r[0][0];
            self.p[0][1] = r[0][1];
            self.p[1][0] = r[1][0];
            self.p[1][1] = r[1][1];
            self.p[2][2] = sv2;
            self.p[3][3] = sv2;
            self.time_s = fix.time_s;
            self.initialized = true;
            self.consecutive_gated = 0;
            return FixUse::Initialized;
        }
        let dt = fix.time_s - self.time_s;
        if dt.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return FixUse::Invalid;
        }
        let (xp, pp) = self.propagate(dt);
        // Innovation y = z − H x, S = H P Hᵀ + R with H = [I 0].
        let y = [fix.north_m - xp[0], fix.east_m - xp[1]];
        let s = [
            [pp[0][0] + r[0][0], pp[0][1] + r[0][1]],
            [pp[1][0] + r[1][0], pp[1][1] + r[1][1]],
        ];
        let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
        if !(det.is_finite() && det > 0.0) {
            return FixUse::Invalid;
        }
        let si = [
            [s[1][1] / det, -s[0][1] / det],
            [-s[1][0] / det, s[0][0] / det],
        ];
        let d2 =
            y[0] * (si[0][0] * y[0] + si[0][1] * y[1]) + y[1] * (si[1][0] * y[0] + si[1][1] * y[1]);
        if d2 > self.gate_chi2 {
            self.consecutive_gated += 1;
            return FixUse::Gated;
        }
        self.consecutive_gated = 0;
        // K = P Hᵀ S⁻¹ (4 × 2).
        let mut k = [[0.0; 2]; 4];
        for (i, ki) in k.iter_mut().enumerate() {
            for (j, kij) in ki.iter_mut().enumerate() {
                *kij = pp[i][0] * si[0][j] + pp[i][1] * si[1][j];
            }
        }
        let mut x = xp;
        for (i, xi) in x.iter_mut().enumerate() {
            *xi += k[i][0] * y[0] + k[i][1] * y[1];
        }
        // Joseph form P = (I − KH) P (I − KH)ᵀ + K R Kᵀ keeps P symmetric
        // and positive definite in finite precision.
        let mut a = [[0.0; 4]; 4];
        for i in 0..4 {
            a[i][i] = 1.0;
            a[i][0] -= k[i][0];
            a[i][1] -= k[i][1];
        }
        let ap = mat_mul(&a, &pp);
        let mut p = [[0.0; 4]; 4];
        for i in 0..4 {
            for j in 0..4 {
                let mut v = 0.0;
                for l in 0..4 {
                    v += ap[i][l] * a[j][l];
                }
                let kr = k[i][0] * (r[0][0] * k[j][0] + r[0][1] * k[j][1])
                    + k[i][1] * (r[1][0] * k[j][0] + r[1][1] * k[j][1]);
                p[i][j] = v + kr;
            }
        }
        self.x = x;
        self.p = p;
        self.time_s = fix.time_s;
        FixUse::Updated
    }

    /// The estimate predicted to `time_s` (≥ the last fix's time; earlier
    /// times give the estimate at the last fix), or `None` before the first fix.
    pub fn predict(&self, time_s: f64) -> Option<TargetEstimate> {
        if !self.initialized {
            return None;
        }
        let dt = if time_s.is_finite() {
            (time_s - self.time_s).max(0.0)
        } else {
            0.0
        };
        let (x, p) = self.propagate(dt);
        Some(TargetEstimate {
            time_s: self.time_s + dt,
            position_ned_m: [x[0], x[1]],
            velocity_ned_m_per_s: [x[2], x[3]],
            position_sigma_m: (p[0][0] + p[1][1]).max(0.0).sqrt(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn fix(t: f64, n: f64, e: f64, sigma: f64) -> TargetFix {
        TargetFix {
            time_s: t,
            north_m: n,
            east_m: e,
            covariance_m2: [[sigma * sigma, 0.0], [0.0, sigma * sigma]],
        }
    }

    #[test]
    fn learns_a_constant_velocity_from_noisy_fixes() {
        // A truly constant-velocity target: a small acceleration PSD, so the
        // filter averages 200 fixes (velocity σ ≈ 3 mm/s at the end).
        let mut f = TargetFilter::new(1e-4, 18.42, 1.0);
        let mut rng = Rng::new(7);
        assert!(f.predict(0.0).is_none());
        let sigma = 0.02;
        for k in 0..200 {
            let t = 0.2 * k as f64;
            let u = f.update(&fix(
                t,
                3.0 + 0.4 * t + sigma * rng.gaussian(),
                -1.0 - 0.3 * t + sigma * rng.gaussian(),
                sigma,
            ));
            assert!(
                matches!(u, FixUse::Updated | FixUse::Initialized),
                "{k}: {u:?}"
            );
        }
        let e = f.predict(40.0).unwrap();
        assert!((e.velocity_ned_m_per_s[0] - 0.4).abs() < 0.01, "{e:?}");
        assert!((e.velocity_ned_m_per_s[1] + 0.3).abs() < 0.01, "{e:?}");
        // Predicted 0.2 s past the last fix (t = 39.8 s).
        assert!(
            (e.position_ned_m[0] - (3.0 + 0.4 * 40.0)).abs() < 0.02,
            "{e:?}"
        );
        assert!(
            (e.position_ned_m[1] - (-1.0 - 0.3 * 40.0)).abs() < 0.02,
            "{e:?}"
        );
        // The filter averages: its position σ is below one fix's.
        assert!(e.position_sigma_m < sigma * std::f64::consts::SQRT_2);
    }

    #[test]
    fn gates_an_outlier_and_restarts_after_a_manoeuvre() {
        let mut f = TargetFilter::new(0.01, 18.42, 1.0);
        for k in 0..50 {
            f.update(&fix(0.2 * k as f64, 0.0, 0.0, 0.02));
        }
        // One fix 1 m off: 50 σ, gated.
        assert_eq!(f.update(&fix(10.0, 1.0, 0.0, 0.02)), FixUse::Gated);
        assert_eq!(f.update(&fix(10.2, 0.0, 0.0, 0.02)), FixUse::Updated);
        // The target jumped: after three gated fixes the filter restarts.
        for k in 0..RESTART_AFTER_GATED {
            assert_eq!(
                f.update(&fix(10.4 + 0.2 * k as f64, 5.0, 0.0, 0.02)),
                FixUse::Gated
            );
        }
        assert_eq!(f.update(&fix(11.2, 5.0, 0.0, 0.02)), FixUse::Initialized);
        assert!((f.predict(11.2).unwrap().position_ned_m[0] - 5.0).abs() < 1e-12);
    }

    #[test]
    fn rejects_bad_fixes() {
        let mut f = TargetFilter::new(0.01, 18.42, 1.0);
        assert_eq!(f.update(&fix(0.0, f64::NAN, 0.0, 0.02)), FixUse::Invalid);
        assert_eq!(f.update(&fix(0.0, 0.0, 0.0, 0.0)), FixUse::Invalid);
        assert_eq!(f.update(&fix(1.0, 0.0, 0.0, 0.02)), FixUse::Initialized);
        assert_eq!(f.update(&fix(1.0, 0.0, 0.0, 0.02)), FixUse::Invalid);
        assert_eq!(f.update(&fix(0.5, 0.0, 0.0, 0.02)), FixUse::Invalid);
        f.reset();
        assert!(!f.is_initialized() && f.predict(2.0).is_none());
    }
}
