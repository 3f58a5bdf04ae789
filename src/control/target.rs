//! Constant-velocity Kalman filters of the UUV's horizontal position and
//! velocity in NED, fed with the fixes' covariance (the follower's
//! estimator, [`super::follower`]), run as an interacting multiple model.
//!
//! State `x = [N, E, v_N, v_E]`, model `ẋ = [v_N, v_E, w_N, w_E]` with white
//! acceleration of power spectral density `q` (m²/s³) per axis (Bar-Shalom,
//! Li, Kirubarajan 2001, *Estimation with Applications to Tracking and
//! Navigation*, Sec. 6.2.2, the "continuous white noise acceleration"
//! model): over `Δt`, `F = [[I, Δt·I], [0, I]]` and
//! `Q = q·[[Δt³/3·I, Δt²/2·I], [Δt²/2·I, Δt·I]]`.
//!
//! A UUV on a survey alternates long straight lines (it hardly accelerates)
//! and short turns (its velocity changes by its speed within seconds). One
//! `q` must trade the lag at a turn against the noise on a line; two
//! models, a quiet one and a manoeuvring one, mixed by the interacting
//! multiple model (IMM) algorithm (Bar-Shalom et al., Sec. 11.6.6), give
//! each regime its own: the fixes' likelihood under each model says which
//! regime the UUV is in. The regimes switch as a continuous-time Markov
//! chain with mean sojourn times `T_quiet` and `T_manoeuvre`, so over a fix
//! interval `Δt` the switching probabilities are exact:
//! `p_qm = λ_q/(λ_q+λ_m)·(1 − e^{−(λ_q+λ_m)Δt})` with `λ = 1/T` (and
//! symmetrically `p_mq`). With equal `q` the two models coincide and the
//! filter is the plain constant-velocity Kalman filter.
//!
//! The filter is kept at the time of validity of its last fix; predictions
//! to later times (the decision time plus the actuation lead) do not change
//! it. Fixed-size arrays, no allocation, bounded work per call.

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

/// The two regimes' models and how the UUV switches between them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ManoeuvreModel {
    /// White-acceleration PSD on a straight line, m²/s³.
    pub quiet_accel_psd_m2_s3: f64,
    /// White-acceleration PSD in a turn, m²/s³.
    pub manoeuvre_accel_psd_m2_s3: f64,
    /// Mean time between turns (the quiet regime's sojourn), s.
    pub quiet_sojourn_s: f64,
    /// Mean duration of a turn, s.
    pub manoeuvre_sojourn_s: f64,
}

impl ManoeuvreModel {
    /// One regime: the plain constant-velocity filter with PSD `q`.
    pub fn single(accel_psd_m2_s3: f64) -> Self {
        ManoeuvreModel {
            quiet_accel_psd_m2_s3: accel_psd_m2_s3,
            manoeuvre_accel_psd_m2_s3: accel_psd_m2_s3,
            quiet_sojourn_s: 1.0,
            manoeuvre_sojourn_s: 1.0,
        }
    }

    /// The chain's stationary probabilities `[quiet, manoeuvre]`.
    fn stationary(&self) -> [f64; 2] {
        let t = self.quiet_sojourn_s + self.manoeuvre_sojourn_s;
        [self.quiet_sojourn_s / t, self.manoeuvre_sojourn_s / t]
    }

    /// `P[i][j]`, the probability of regime `j` after `dt` given `i` now.
    fn transition(&self, dt: f64) -> [[f64; 2]; 2] {
        let (lq, lm) = (1.0 / self.quiet_sojourn_s, 1.0 / self.manoeuvre_sojourn_s);
        let s = lq + lm;
        let e = -(-s * dt).exp_m1();
        let (pqm, pmq) = (lq / s * e, lm / s * e);
        [[1.0 - pqm, pqm], [pmq, 1.0 - pmq]]
    }

    fn psd(&self) -> [f64; 2] {
        [self.quiet_accel_psd_m2_s3, self.manoeuvre_accel_psd_m2_s3]
    }
}

/// One constant-velocity model's state and covariance.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Cv {
    x: [f64; 4],
    p: [[f64; 4]; 4],
}

fn propagate(m: &Cv, q: f64, dt: f64) -> Cv {
    let x = &m.x;
    let xp = [x[0] + dt * x[2], x[1] + dt * x[3], x[2], x[3]];
    let mut f = [[0.0; 4]; 4];
    for (i, row) in f.iter_mut().enumerate() {
        row[i] = 1.0;
    }
    f[0][2] = dt;
    f[1][3] = dt;
    let mut pp = mul_transposed(&mat_mul(&f, &m.p), &f);
    let (q11, q12, q22) = (q * dt * dt * dt / 3.0, q * dt * dt / 2.0, q * dt);
    for a in 0..2 {
        pp[a][a] += q11;
        pp[a][a + 2] += q12;
        pp[a + 2][a] += q12;
        pp[a + 2][a + 2] += q22;
    }
    Cv { x: xp, p: pp }
}

/// A fix's innovation against a predicted model.
struct Innovation {
    y: [f64; 2],
    s_inv: [[f64; 2]; 2],
    det_s: f64,
    /// Squared Mahalanobis distance `yᵀ S⁻¹ y`.
    d2: f64,
}

fn innovate(m: &Cv, fix: &TargetFix) -> Option<Innovation> {
    let (pp, r) = (&m.p, &fix.covariance_m2);
    // y = z − H x, S = H P Hᵀ + R with H = [I 0].
    let y = [fix.north_m - m.x[0], fix.east_m - m.x[1]];
    let s = [
        [pp[0][0] + r[0][0], pp[0][1] + r[0][1]],
        [pp[1][0] + r[1][0], pp[1][1] + r[1][1]],
    ];
    let det = s[0][0] * s[1][1] - s[0][1] * s[1][0];
    if !(det.is_finite() && det > 0.0) {
        return None;
    }
    let si = [
        [s[1][1] / det, -s[0][1] / det],
        [-s[1][0] / det, s[0][0] / det],
    ];
    let d2 =
        y[0] * (si[0][0] * y[0] + si[0][1] * y[1]) + y[1] * (si[1][0] * y[0] + si[1][1] * y[1]);
    d2.is_finite().then_some(Innovation {
        y,
        s_inv: si,
        det_s: det,
        d2,
    })
}

fn kalman_update(m: &Cv, inn: &Innovation, r: &[[f64; 2]; 2]) -> Cv {
    let (pp, si, y) = (&m.p, &inn.s_inv, &inn.y);
    // K = P Hᵀ S⁻¹ (4 × 2).
    let mut k = [[0.0; 2]; 4];
    for (i, ki) in k.iter_mut().enumerate() {
        for (j, kij) in ki.iter_mut().enumerate() {
            *kij = pp[i][0] * si[0][j] + pp[i][1] * si[1][j];
        }
    }
    let mut x = m.x;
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
    let mut p = mul_transposed(&mat_mul(&a, pp), &a);
    for (i, row) in p.iter_mut().enumerate() {
        for (j, v) in row.iter_mut().enumerate() {
            *v += k[i][0] * (r[0][0] * k[j][0] + r[0][1] * k[j][1])
                + k[i][1] * (r[1][0] * k[j][0] + r[1][1] * k[j][1]);
        }
    }
    Cv { x, p }
}

/// The probability-weighted mean and covariance (with the spread of the
/// means) of the models.
fn combine(models: &[Cv; 2], w: [f64; 2]) -> Cv {
    let mut x = [0.0; 4];
    for (m, wi) in models.iter().zip(w) {
        for (xk, mk) in x.iter_mut().zip(m.x) {
            *xk += wi * mk;
        }
    }
    let mut p = [[0.0; 4]; 4];
    for (m, wi) in models.iter().zip(w) {
        let d = [m.x[0] - x[0], m.x[1] - x[1], m.x[2] - x[2], m.x[3] - x[3]];
        for i in 0..4 {
            for j in 0..4 {
                p[i][j] += wi * (m.p[i][j] + d[i] * d[j]);
            }
        }
    }
    Cv { x, p }
}

/// The UUV filter: two constant-velocity models (quiet, manoeuvring)
/// mixed by the IMM algorithm.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetFilter {
    model: ManoeuvreModel,
    gate_chi2: f64,
    initial_speed_sigma_m_per_s: f64,
    models: [Cv; 2],
    probability: [f64; 2],
    time_s: f64,
    initialized: bool,
    consecutive_gated: u32,
}

/// Consecutive gated fixes after which the filter restarts at the new fix:
/// three fixes in a row failing a gate at `p_fa` each happen by chance with
/// probability `p_fa³` (1e-12 at the default 1e-4), so the target has
/// manoeuvred beyond the model (or the filter diverged).
pub const RESTART_AFTER_GATED: u32 = 3;

/// `a · bᵀ`.
fn mul_transposed(a: &[[f64; 4]; 4], b: &[[f64; 4]; 4]) -> [[f64; 4]; 4] {
    let mut c = [[0.0; 4]; 4];
    for (ci, ai) in c.iter_mut().zip(a) {
        for (cij, bj) in ci.iter_mut().zip(b) {
            *cij = ai.iter().zip(bj).map(|(x, y)| x * y).sum();
        }
    }
    c
}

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
    /// The plain constant-velocity filter with white-acceleration PSD
    /// `accel_psd_m2_s3`, an innovation gate `gate_chi2` on the squared
    /// Mahalanobis distance (2 degrees of freedom) and the velocity
    /// uncertainty of a new track `initial_speed_sigma_m_per_s`.
    pub fn new(accel_psd_m2_s3: f64, gate_chi2: f64, initial_speed_sigma_m_per_s: f64) -> Self {
        Self::interacting(
            ManoeuvreModel::single(accel_psd_m2_s3),
            gate_chi2,
            initial_speed_sigma_m_per_s,
        )
    }

    /// The two-regime filter. Values are validated by
    /// [`super::follower::FollowerConfig::validate`].
    pub fn interacting(
        model: ManoeuvreModel,
        gate_chi2: f64,
        initial_speed_sigma_m_per_s: f64,
    ) -> Self {
        let zero = Cv {
            x: [0.0; 4],
            p: [[0.0; 4]; 4],
        };
        TargetFilter {
            model,
            gate_chi2,
            initial_speed_sigma_m_per_s,
            models: [zero; 2],
            probability: model.stationary(),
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

    /// Probability that the UUV is turning (the manoeuvring regime), given
    /// the fixes so far.
    pub fn manoeuvre_probability(&self) -> f64 {
        self.probability[1]
    }

    /// Back to the state after `new()`.
    pub fn reset(&mut self) {
        *self = Self::interacting(self.model, self.gate_chi2, self.initial_speed_sigma_m_per_s);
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
                let c = combine(&self.models, self.probability);
                [c.x[2], c.x[3]]
            } else {
                [0.0; 2]
            };
            let sv2 = self.initial_speed_sigma_m_per_s * self.initial_speed_sigma_m_per_s;
            let mut p = [[0.0; 4]; 4];
            p[0][0] = r[0][0];
            p[0][1] = r[0][1];
            p[1][0] = r[1][0];
            p[1][1] = r[1][1];
            p[2][2] = sv2;
            p[3][3] = sv2;
            let m = Cv {
                x: [fix.north_m, fix.east_m, v[0], v[1]],
                p,
            };
            self.models = [m; 2];
            self.probability = self.model.stationary();
            self.time_s = fix.time_s;
            self.initialized = true;
            self.consecutive_gated = 0;
            return FixUse::Initialized;
        }
        let dt = fix.time_s - self.time_s;
        if dt.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
            return FixUse::Invalid;
        }
        // Mixing (interaction): each model j starts from the mixture of
        // the models weighted by P(regime i now | regime j after dt).
        let tr = self.model.transition(dt);
        let mu = self.probability;
        let c = [
            tr[0][0] * mu[0] + tr[1][0] * mu[1],
            tr[0][1] * mu[0] + tr[1][1] * mu[1],
        ];
        let psd = self.model.psd();
        let mut predicted = self.models;
        let mut innovations: [Option<Innovation>; 2] = [None, None];
        for j in 0..2 {
            let w = if c[j] > 0.0 {
                [tr[0][j] * mu[0] / c[j], tr[1][j] * mu[1] / c[j]]
            } else {
                [0.5, 0.5]
            };
            let mixed = combine(&self.models, w);
            predicted[j] = propagate(&mixed, psd[j], dt);
            innovations[j] = innovate(&predicted[j], fix);
        }
        let [Some(i0), Some(i1)] = innovations else {
            return FixUse::Invalid;
        };
        // The gate: a fix that no regime explains is an outlier.
        if i0.d2.min(i1.d2) > self.gate_chi2 {
            self.consecutive_gated += 1;
            return FixUse::Gated;
        }
        self.consecutive_gated = 0;
        // Model probabilities from the Gaussian likelihoods, in logs
        // (ln Λ = −d²/2 − ln det S / 2, the 2π cancels).
        let ll = [
            -0.5 * i0.d2 - 0.5 * i0.det_s.ln(),
            -0.5 * i1.d2 - 0.5 * i1.det_s.ln(),
        ];
        let top = ll[0].max(ll[1]);
        let w = [c[0] * (ll[0] - top).exp(), c[1] * (ll[1] - top).exp()];
        let total = w[0] + w[1];
        if total.is_finite() && total > 0.0 {
            self.probability = [w[0] / total, w[1] / total];
        }
        self.models = [
            kalman_update(&predicted[0], &i0, &r),
            kalman_update(&predicted[1], &i1, &r),
        ];
        self.time_s = fix.time_s;
        FixUse::Updated
    }

    /// The estimate predicted to `time_s` (≥ the last fix's time; earlier
    /// times give the estimate at the last fix), or `None` before the first
    /// fix: each model predicted with its own PSD, then combined with the
    /// regime probabilities.
    pub fn predict(&self, time_s: f64) -> Option<TargetEstimate> {
        if !self.initialized {
            return None;
        }
        let dt = if time_s.is_finite() {
            (time_s - self.time_s).max(0.0)
        } else {
            0.0
        };
        let psd = self.model.psd();
        let m = [
            propagate(&self.models[0], psd[0], dt),
            propagate(&self.models[1], psd[1], dt),
        ];
        let Cv { x, p } = combine(&m, self.probability);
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

    /// A UUV on a line at 0.5 m/s north that turns 90° to the east at
    /// t = 30 s; fixes every 0.2 s with 3 cm noise. Returns the RMS velocity
    /// error on the line (10–30 s), the mean velocity error over the 4 s
    /// after the turn, and the largest manoeuvre probability on the line
    /// and after the turn.
    fn line_then_turn(mut f: TargetFilter, seed: u64) -> (f64, f64, f64, f64) {
        let mut rng = Rng::new(seed);
        let sigma = 0.03;
        let (mut line_ss, mut line_n, mut turn_sum, mut turn_n) = (0.0, 0.0, 0.0, 0.0);
        let (mut p_line, mut p_turn) = (0.0f64, 0.0f64);
        for k in 0..200 {
            let t = 0.2 * k as f64;
            let (n, e, v) = if t < 30.0 {
                (0.5 * t, 0.0, [0.5, 0.0])
            } else {
                (15.0, 0.5 * (t - 30.0), [0.0, 0.5])
            };
            f.update(&fix(
                t,
                n + sigma * rng.gaussian(),
                e + sigma * rng.gaussian(),
                sigma,
            ));
            let est = f.predict(t).unwrap();
            let err =
                (est.velocity_ned_m_per_s[0] - v[0]).hypot(est.velocity_ned_m_per_s[1] - v[1]);
            if (10.0..30.0).contains(&t) {
                line_ss += err * err;
                line_n += 1.0;
                p_line = p_line.max(f.manoeuvre_probability());
            } else if (30.0..34.0).contains(&t) {
                turn_sum += err;
                turn_n += 1.0;
                p_turn = p_turn.max(f.manoeuvre_probability());
            }
        }
        ((line_ss / line_n).sqrt(), turn_sum / turn_n, p_line, p_turn)
    }

    fn two_regimes() -> ManoeuvreModel {
        ManoeuvreModel {
            quiet_accel_psd_m2_s3: 1.25e-3,
            manoeuvre_accel_psd_m2_s3: 0.1225,
            quiet_sojourn_s: 60.0,
            manoeuvre_sojourn_s: 4.0,
        }
    }

    #[test]
    fn two_regimes_are_quiet_on_a_line_and_quick_in_a_turn() {
        let quiet = line_then_turn(TargetFilter::new(1.25e-3, 18.42, 1.0), 11);
        let turning = line_then_turn(TargetFilter::new(0.1225, 18.42, 1.0), 11);
        let imm = line_then_turn(TargetFilter::interacting(two_regimes(), 18.42, 1.0), 11);
        println!("quiet {quiet:?}\nturning {turning:?}\nimm {imm:?}");
        // Measured (seed 11): line velocity RMS 2.34 / 2.22 / 12.4 cm/s
        // (IMM / quiet / manoeuvring), mean error over the 4 s after the
        // turn 14.5 / 24.8 / 16.7 cm/s, manoeuvre probability at most 0.07
        // on the line and 0.99995 after the turn. On the line the IMM is
        // nearly as quiet as the quiet model ...
        assert!(imm.0 < 1.2 * quiet.0 && imm.0 < 0.25 * turning.0, "{imm:?}");
        // ... and after the turn it lags less than either model alone.
        assert!(imm.1 < 0.7 * quiet.1 && imm.1 < turning.1, "{imm:?}");
        // It knows which regime it is in.
        assert!(imm.2 < 0.15 && imm.3 > 0.99, "{imm:?}");
    }

    #[test]
    fn equal_regimes_are_the_plain_filter() {
        let m = ManoeuvreModel {
            quiet_accel_psd_m2_s3: 0.05,
            manoeuvre_accel_psd_m2_s3: 0.05,
            quiet_sojourn_s: 60.0,
            manoeuvre_sojourn_s: 4.0,
        };
        let mut a = TargetFilter::new(0.05, 18.42, 1.0);
        let mut b = TargetFilter::interacting(m, 18.42, 1.0);
        let mut rng = Rng::new(3);
        for k in 0..100 {
            let t = 0.2 * k as f64;
            let z = fix(
                t,
                0.3 * t + 0.02 * rng.gaussian(),
                0.02 * rng.gaussian(),
                0.02,
            );
            assert_eq!(a.update(&z), b.update(&z));
            let (ea, eb) = (a.predict(t + 0.3).unwrap(), b.predict(t + 0.3).unwrap());
            for i in 0..2 {
                assert!((ea.position_ned_m[i] - eb.position_ned_m[i]).abs() < 1e-9);
                assert!((ea.velocity_ned_m_per_s[i] - eb.velocity_ned_m_per_s[i]).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn switching_probabilities_are_a_markov_chain() {
        let m = two_regimes();
        for dt in [0.0, 0.2, 1.0, 1e3] {
            let p = m.transition(dt);
            for row in p {
                assert!((row[0] + row[1] - 1.0).abs() < 1e-12);
                assert!(row.iter().all(|v| (0.0..=1.0).contains(v)));
            }
        }
        // Long gaps forget the regime: every row tends to the stationary law.
        let p = m.transition(1e3);
        let pi = m.stationary();
        assert!((p[0][1] - pi[1]).abs() < 1e-9 && (p[1][1] - pi[1]).abs() < 1e-9);
        // Over a short step the quiet regime is left at rate 1/T_quiet.
        let p = m.transition(0.2);
        // (to first order in Δt·(λ_q + λ_m) ≈ 0.05).
        assert!((p[0][1] - 0.2 / 60.0).abs() < 0.05 * 0.2 / 60.0);
    }
}
