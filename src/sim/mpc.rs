//! Model-predictive tracking controller: the baseline the paper compares
//! against ("MPC tracking", its ref. \[20\]), built for the same buoy model.
//!
//! Each control step (default 0.2 s, one ping):
//! 1. predict the UUV over the horizon with a constant-velocity model fitted
//!    by least squares to the last few measured fixes — the trajectory
//!    prediction the paper argues against;
//! 2. roll the buoy model (the simulator's own dynamics, without current or
//!    waves, which the MPC does not know) out over the horizon with the
//!    previous solution shifted by one step, and linearise it along that
//!    nominal trajectory by finite differences (an LTV model
//!    `δx_{k+1} = A_k δx_k + B_k δu_k`);
//! 3. solve the condensed QP
//!    `min Σ_k w_p‖p_k − p̂_uuv,k‖² + w_u‖T_k/T_max‖²` subject to the thrust
//!    limits `−T_rev ≤ T_k ≤ T_fwd` and thrust-rate limits
//!    `|T_k − T_{k−1}| ≤ Ṫ_max·Δt` with clarabel (an interior-point solver,
//!    pure Rust); repeat steps 2–3 `sqp_iterations` times (sequential QP);
//! 4. apply the first thrust pair.
//!
//! The prediction model carries an offset-free drift estimate (integral
//! action on the one-step position prediction error), so an unknown current
//! does not leave a steady-state offset.

use super::dynamics::{rk4_step, BuoyState, Forcing, DIM};
use super::vehicle::VehicleParams;
use super::{check_at_least, SimError};
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// MPC tuning.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcConfig {
    /// Prediction step, s.
    pub step_s: f64,
    /// Horizon length in steps.
    pub horizon: usize,
    /// Weight on the squared position error, 1/m².
    pub position_weight: f64,
    /// Weight on the squared normalised thrust (T / T_max,fwd).
    pub thrust_weight: f64,
    /// Largest thrust change per second of one thruster, as a fraction of
    /// its forward limit per second.
    pub thrust_rate_per_s: f64,
    /// Sequential-QP iterations per control step.
    pub sqp_iterations: usize,
    /// Number of recent fixes the constant-velocity predictor fits.
    pub predictor_fixes: usize,
    /// Gain of the offset-free drift estimate (0 disables it): each step the
    /// model's one-step position prediction error, divided by the step, is
    /// added with this gain to an estimated drift velocity (current) that
    /// the prediction model then carries.
    pub drift_gain: f64,
}

impl Default for MpcConfig {
    fn default() -> Self {
        MpcConfig {
            step_s: 0.2,
            horizon: 25,
            position_weight: 10.0,
            thrust_weight: 0.05,
            thrust_rate_per_s: 2.0,
            sqp_iterations: 2,
            predictor_fixes: 10,
            drift_gain: 0.3,
        }
    }
}

/// Constant-velocity prediction of the UUV from timestamped fixes
/// (least-squares line through the last `capacity` fixes).
#[derive(Clone, Debug)]
pub struct ConstantVelocityPredictor {
    fixes: Vec<(f64, f64, f64)>,
    capacity: usize,
    next: usize,
    len: usize,
}

impl ConstantVelocityPredictor {
    /// A predictor fitting the last `capacity` (≥ 1) fixes.
    pub fn new(capacity: usize) -> Self {
        let capacity = capacity.max(1);
        ConstantVelocityPredictor {
            fixes: vec![(0.0, 0.0, 0.0); capacity],
            capacity,
            next: 0,
            len: 0,
        }
    }

    /// Adds a fix (time of validity, north, east). Non-finite fixes are ignored.
    pub fn push(&mut self, t_s: f64, north_m: f64, east_m: f64) {
        if !(t_s.is_finite() && north_m.is_finite() && east_m.is_finite()) {
            return;
        }
        self.fixes[self.next] = (t_s, north_m, east_m);
        self.next = (self.next + 1) % self.capacity;
        self.len = (self.len + 1).min(self.capacity);
    }

    /// Position and velocity at time `t_s` of the fitted line, or `None`
    /// before the first fix. With one fix, or fixes at one instant, the
    /// velocity is zero.
    pub fn predict(&self, t_s: f64) -> Option<([f64; 2], [f64; 2])> {
        if self.len == 0 {
            return None;
        }
        let pts = &self.fixes[..self.len];
        let n = self.len as f64;
        let tm = pts.iter().map(|p| p.0).sum::<f64>() / n;
        let nm = pts.iter().map(|p| p.1).sum::<f64>() / n;
        let em = pts.iter().map(|p| p.2).sum::<f64>() / n;
        let stt: f64 = pts.iter().map(|p| (p.0 - tm).powi(2)).sum();
        let (vn, ve) = if stt > 1e-9 {
            let sn: f64 = pts.iter().map(|p| (p.0 - tm) * (p.1 - nm)).sum();
            let se: f64 = pts.iter().map(|p| (p.0 - tm) * (p.2 - em)).sum();
            (sn / stt, se / stt)
        } else {
            (0.0, 0.0)
        };
        Some(([nm + vn * (t_s - tm), em + ve * (t_s - tm)], [vn, ve]))
    }

    /// Forgets all fixes.
    pub fn reset(&mut self) {
        self.len = 0;
        self.next = 0;
    }
}

/// What one MPC step decided.
#[derive(Clone, Debug, PartialEq)]
pub struct MpcStep {
    /// Thrust command for the left and right thrusters, N.
    pub thrust_cmd_n: [f64; 2],
    /// Predicted cost of the plan.
    pub cost: f64,
    /// Interior-point iterations of the last QP.
    pub iterations: u32,
}

/// The MPC controller.
pub struct Mpc {
    config: MpcConfig,
    vehicle: VehicleParams,
    substeps: usize,
    plan_n: Vec<[f64; 2]>,
    last_cmd_n: [f64; 2],
    predictor: ConstantVelocityPredictor,
    drift_ned_m_per_s: [f64; 2],
    last_prediction: Option<(f64, [f64; 2])>,
}

const NX: usize = DIM;

impl Mpc {
    /// A validated controller for this vehicle.
    pub fn new(config: MpcConfig, vehicle: VehicleParams) -> Result<Self, SimError> {
        vehicle.validate()?;
        check_at_least("mpc.step_s", config.step_s, 1e-3)?;
        check_at_least("mpc.position_weight", config.position_weight, 0.0)?;
        check_at_least("mpc.thrust_weight", config.thrust_weight, 1e-9)?;
        check_at_least("mpc.thrust_rate_per_s", config.thrust_rate_per_s, 1e-6)?;
        check_at_least("mpc.drift_gain", config.drift_gain, 0.0)?;
        if config.horizon == 0 || config.horizon > 200 {
            return Err(SimError::InvalidParameter {
                field: "mpc.horizon",
                value: config.horizon as f64,
                expected: "1..=200 steps",
            });
        }
        let max_dt = super::dynamics::max_stable_step_s(&vehicle);
        let substeps = (config.step_s / max_dt).ceil().max(1.0) as usize;
        Ok(Mpc {
            plan_n: vec![[0.0; 2]; config.horizon],
            predictor: ConstantVelocityPredictor::new(config.predictor_fixes),
            config,
            vehicle,
            substeps,
            last_cmd_n: [0.0; 2],
            drift_ned_m_per_s: [0.0; 2],
            last_prediction: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &MpcConfig {
        &self.config
    }

    /// Feeds a measured UUV fix (time of validity, NED north/east).
    pub fn push_fix(&mut self, t_s: f64, north_m: f64, east_m: f64) {
        self.predictor.push(t_s, north_m, east_m);
    }

    /// The estimated drift (current) velocity in NED, m/s.
    pub fn drift_ned_m_per_s(&self) -> [f64; 2] {
        self.drift_ned_m_per_s
    }

    /// The UUV predictor.
    pub fn predictor(&self) -> &ConstantVelocityPredictor {
        &self.predictor
    }

    fn model_step(&self, x: &[f64; NX], u: [f64; 2]) -> [f64; NX] {
        let dt = self.config.step_s / self.substeps as f64;
        let forcing = Forcing {
            thrust_cmd_n: u,
            current_ned_m_per_s: self.drift_ned_m_per_s,
            ..Default::default()
        };
        let mut s = BuoyState::from_array(*x);
        for _ in 0..self.substeps {
            s = rk4_step(&self.vehicle, &s, &forcing, dt);
        }
        s.to_array()
    }

    /// One control step from the buoy's estimated state at time `t_s`.
    /// Without any fix yet it holds zero thrust.
    pub fn step(&mut self, t_s: f64, state: &BuoyState) -> Result<MpcStep, SimError> {
        let n = self.config.horizon;
        let dt = self.config.step_s;
        let refs: Vec<[f64; 2]> = match self.predictor.predict(t_s) {
            None => {
                self.last_cmd_n = [0.0; 2];
                return Ok(MpcStep {
                    thrust_cmd_n: [0.0; 2],
                    cost: 0.0,
                    iterations: 0,
                });
            }
            Some(_) => (1..=n)
                .map(|k| {
                    self.predictor
                        .predict(t_s + k as f64 * dt)
                        .map(|p| p.0)
                        .unwrap_or([0.0; 2])
                })
                .collect(),
        };
        if !state.is_finite() {
            return Err(SimError::Diverged { time_s: t_s });
        }
        // Offset-free drift estimate from the last one-step prediction.
        if let Some((t_pred, p)) = self.last_prediction.take() {
            if (t_pred - t_s).abs() < 0.5 * dt {
                let g = self.config.drift_gain;
                for (i, d) in self.drift_ned_m_per_s.iter_mut().enumerate() {
                    let pos = if i == 0 { state.north_m } else { state.east_m };
                    *d = (*d + g * (pos - p[i]) / dt).clamp(-3.0, 3.0);
                }
            }
        }
        // Warm start: previous plan shifted by one step.
        let mut plan: Vec<[f64; 2]> = self.plan_n[1..].to_vec();
        plan.push(*self.plan_n.last().unwrap_or(&[0.0; 2]));
        let t = &self.vehicle.thrusters;
        let (lo, hi) = (-t.max_reverse_n, t.max_forward_n);
        let rate = self.config.thrust_rate_per_s * t.max_forward_n * dt;
        let wu = self.config.thrust_weight / (t.max_forward_n * t.max_forward_n);
        let wp = self.config.position_weight;
        let nu = 2 * n;
        let mut cost = 0.0;
        let mut iterations = 0;
        for _ in 0..self.config.sqp_iterations.max(1) {
            // Nominal rollout and LTV linearisation.
            let x0 = state.to_array();
            let mut xs = Vec::with_capacity(n + 1);
            xs.push(x0);
            let mut a_mats = Vec::with_capacity(n);
            let mut b_mats = Vec::with_capacity(n);
            for k in 0..n {
                let xk = xs[k];
                let uk = plan[k];
                let xn = self.model_step(&xk, uk);
                let mut a = [[0.0; NX]; NX]; // a[col][row]
                for (j, col) in a.iter_mut().enumerate() {
                    let h = 1e-5 * (1.0 + xk[j].abs());
                    let mut xp = xk;
                    xp[j] += h;
                    let f = self.model_step(&xp, uk);
                    for i in 0..NX {
                        col[i] = (f[i] - xn[i]) / h;
                    }
                }
                let mut b = [[0.0; NX]; 2];
                for (j, col) in b.iter_mut().enumerate() {
                    let h = 1e-3 * (1.0 + uk[j].abs());
                    let mut up = uk;
                    up[j] += h;
                    let f = self.model_step(&xk, up);
                    for i in 0..NX {
                        col[i] = (f[i] - xn[i]) / h;
                    }
                }
                a_mats.push(a);
                b_mats.push(b);
                xs.push(xn);
            }
            // Position sensitivities G[k][j] (2 × 2 blocks) of x_{k+1} to u_j, j ≤ k.
            // g[(k*2 + r) * nu + (2j + c)]
            let mut g = vec![0.0; 2 * n * nu];
            for j in 0..n {
                for c in 0..2 {
                    // Propagate the column B_j[:, c] forward.
                    let mut v = b_mats[j][c];
                    for k in j..n {
                        if k > j {
                            let mut w = [0.0; NX];
                            for (col, vc) in a_mats[k].iter().zip(v.iter()) {
                                for i in 0..NX {
                                    w[i] += col[i] * vc;
                                }
                            }
                            v = w;
                        }
                        g[(k * 2) * nu + 2 * j + c] = v[0];
                        g[(k * 2 + 1) * nu + 2 * j + c] = v[1];
                    }
                }
            }
            // H = wp GᵀG + wu I, f = wp Gᵀ(p̄ − r) + wu ū.
            let mut hmat = vec![0.0; nu * nu];
            let mut fvec = vec![0.0; nu];
            for row in 0..2 * n {
                let k = row / 2;
                let e = xs[k + 1][row % 2] - refs[k][row % 2];
                let grow = &g[row * nu..(row + 1) * nu];
                for a in 0..nu {
                    if grow[a] == 0.0 {
                        continue;
                    }
                    fvec[a] += wp * grow[a] * e;
                    for b in a..nu {
                        hmat[a * nu + b] += wp * grow[a] * grow[b];
                    }
                }
            }
            for a in 0..nu {
                hmat[a * nu + a] += wu;
                fvec[a] += wu * plan[a / 2][a % 2];
            }
            // Clarabel: min ½δᵀPδ + qᵀδ, P = 2H (upper triangle), q = 2f.
            let mut colptr = Vec::with_capacity(nu + 1);
            let mut rowval = Vec::new();
            let mut nzval = Vec::new();
            colptr.push(0);
            for col in 0..nu {
                for row in 0..=col {
                    let v = hmat[row * nu + col];
                    if v != 0.0 || row == col {
                        rowval.push(row);
                        nzval.push(2.0 * v);
                    }
                }
                colptr.push(rowval.len());
            }
            let p = CscMatrix::new(nu, nu, colptr, rowval, nzval);
            let q: Vec<f64> = fvec.iter().map(|v| 2.0 * v).collect();
            // Constraints Aδ + s = b, s ≥ 0: box (2 per variable) and rate (2 per variable).
            let m = 4 * nu;
            let mut cols: Vec<Vec<(usize, f64)>> = vec![Vec::new(); nu];
            let mut bvec = vec![0.0; m];
            for v in 0..nu {
                let (k, c) = (v / 2, v % 2);
                let ubar = plan[k][c];
                cols[v].push((2 * v, 1.0));
                bvec[2 * v] = hi - ubar;
                cols[v].push((2 * v + 1, -1.0));
                bvec[2 * v + 1] = ubar - lo;
                // Rate: (u_k − u_{k−1}) ≤ rate and −(u_k − u_{k−1}) ≤ rate.
                let prev = if k == 0 {
                    self.last_cmd_n[c]
                } else {
                    plan[k - 1][c]
                };
                let r0 = 2 * nu + 2 * v;
                cols[v].push((r0, 1.0));
                cols[v].push((r0 + 1, -1.0));
                if k > 0 {
                    let pv = v - 2;
                    cols[pv].push((r0, -1.0));
                    cols[pv].push((r0 + 1, 1.0));
                }
                bvec[r0] = rate - (ubar - prev);
                bvec[r0 + 1] = rate + (ubar - prev);
            }
            let mut colptr = vec![0];
            let mut rowval = Vec::new();
            let mut nzval = Vec::new();
            for c in &mut cols {
                c.sort_by_key(|e| e.0);
                for &(r, v) in c.iter() {
                    rowval.push(r);
                    nzval.push(v);
                }
                colptr.push(rowval.len());
            }
            let amat = CscMatrix::new(m, nu, colptr, rowval, nzval);
            // The shifted warm start can violate the rate limit at k = 0
            // after a disturbance: make the box feasible by relaxing b ≥ 0.
            for b in bvec.iter_mut() {
                if *b < 0.0 {
                    *b = 0.0;
                }
            }
            let cones = [SupportedConeT::NonnegativeConeT(m)];
            let settings = DefaultSettings {
                verbose: false,
                max_iter: 100,
                ..Default::default()
            };
            let mut solver =
                DefaultSolver::new(&p, &q, &amat, &bvec, &cones, settings).map_err(|e| {
                    SimError::Solver {
                        status: format!("{e:?}"),
                    }
                })?;
            solver.solve();
            let status = solver.solution.status;
            if !matches!(status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
                return Err(SimError::Solver {
                    status: format!("{status:?} at t = {t_s:.2} s"),
                });
            }
            iterations = solver.solution.iterations;
            let dx = &solver.solution.x;
            for v in 0..nu {
                plan[v / 2][v % 2] = (plan[v / 2][v % 2] + dx[v]).clamp(lo, hi);
            }
            cost = solver.solution.obj_val;
        }
        self.plan_n = plan;
        let cmd = self.plan_n[0];
        self.last_cmd_n = cmd;
        let next = self.model_step(&state.to_array(), cmd);
        self.last_prediction = Some((t_s + dt, [next[0], next[1]]));
        Ok(MpcStep {
            thrust_cmd_n: cmd,
            cost,
            iterations,
        })
    }

    /// Back to the state after `new()`.
    pub fn reset(&mut self) {
        for u in &mut self.plan_n {
            *u = [0.0; 2];
        }
        self.last_cmd_n = [0.0; 2];
        self.predictor.reset();
        self.drift_ned_m_per_s = [0.0; 2];
        self.last_prediction = None;
    }
}

/// The MPC as a closed-loop controller. It estimates its state from the
/// navigation sensors every controller gets: position and heading from
/// GNSS, the water-relative velocity from the GNSS Doppler velocity minus
/// its own drift (current) estimate rotated into the body frame, the yaw
/// rate from the gyro, and the actual thrusts from its own commands through
/// the thrusters' first-order lag (the hull's true state is never read).
/// It feeds every measured UUV fix to the predictor and publishes it; the
/// loop decides synchronization with the common gate.
pub struct MpcController {
    mpc: Mpc,
    thrust_est_n: [f64; 2],
    last_cmd_n: [f64; 2],
    last_time_s: Option<f64>,
}

impl MpcController {
    /// Wraps an MPC.
    pub fn new(mpc: Mpc) -> Self {
        MpcController {
            mpc,
            thrust_est_n: [0.0; 2],
            last_cmd_n: [0.0; 2],
            last_time_s: None,
        }
    }
}

impl super::closed_loop::BuoyController for MpcController {
    fn name(&self) -> &'static str {
        "mpc"
    }

    fn decide(
        &mut self,
        input: &super::closed_loop::ControlInput<'_>,
    ) -> Result<super::closed_loop::ControlDecision, SimError> {
        use super::closed_loop::{ControlDecision, Phase};
        if let Some(f) = input.fix {
            self.mpc.push_fix(f.t_s, f.north_m, f.east_m);
        }
        // Thrust estimate: the commands through the first-order lag.
        if let Some(t0) = self.last_time_s {
            let a = (-(input.time_s - t0).max(0.0) / self.mpc.vehicle.thrusters.lag_s).exp();
            for (t, c) in self.thrust_est_n.iter_mut().zip(self.last_cmd_n) {
                *t = c + (*t - c) * a;
            }
        }
        self.last_time_s = Some(input.time_s);
        let nav = &input.nav;
        let drift = self.mpc.drift_ned_m_per_s();
        let (sp, cp) = nav.heading_rad.sin_cos();
        let wn = nav.velocity_ned_m_per_s[0] - drift[0];
        let we = nav.velocity_ned_m_per_s[1] - drift[1];
        let est = BuoyState {
            north_m: nav.north_m,
            east_m: nav.east_m,
            heading_rad: nav.heading_rad,
            surge_m_per_s: cp * wn + sp * we,
            sway_m_per_s: -sp * wn + cp * we,
            yaw_rate_rad_per_s: nav.yaw_rate_rad_per_s,
            thrust_n: self.thrust_est_n,
        };
        let step = self.mpc.step(input.time_s, &est)?;
        self.last_cmd_n = step.thrust_cmd_n;
        let phase = match self.mpc.predictor().predict(input.time_s) {
            None => Phase::Idle,
            Some(_) => Phase::Track,
        };
        Ok(ControlDecision {
            thrust_cmd_n: step.thrust_cmd_n,
            phase,
            capture_started: false,
            published_fix: input.fix,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn predictor_fits_a_line() {
        let mut p = ConstantVelocityPredictor::new(5);
        assert!(p.predict(0.0).is_none());
        for i in 0..8 {
            let t = i as f64 * 0.2;
            p.push(t, 1.0 + 0.5 * t, -2.0 * t);
        }
        let (pos, vel) = p.predict(2.0).unwrap();
        assert!((vel[0] - 0.5).abs() < 1e-9 && (vel[1] + 2.0).abs() < 1e-9);
        assert!((pos[0] - 2.0).abs() < 1e-9 && (pos[1] + 4.0).abs() < 1e-9);
        p.push(f64::NAN, 0.0, 0.0);
        assert!(p.predict(2.0).unwrap().0[0].is_finite());
    }

    /// Closed loop on the exact model: the MPC drives the buoy to a target
    /// 30 m away that starts behind it, respecting the limits.
    #[test]
    fn drives_to_a_static_target_within_limits() {
        let v = VehicleParams::desistek_saga();
        let mut mpc = Mpc::new(MpcConfig::default(), v.clone()).unwrap();
        let mut s = BuoyState::at_rest(0.0, 0.0, 0.0);
        let target = [-20.0, 22.0];
        let mut last = [0.0; 2];
        let mut t = 0.0;
        for _ in 0..300 {
            mpc.push_fix(t, target[0], target[1]);
            let step = mpc.step(t, &s).unwrap();
            for (c, &u) in step.thrust_cmd_n.iter().enumerate() {
                assert!(
                    u <= v.thrusters.max_forward_n + 1e-6 && u >= -v.thrusters.max_reverse_n - 1e-6
                );
                let max_change = mpc.config().thrust_rate_per_s * v.thrusters.max_forward_n * 0.2;
                assert!(
                    (u - last[c]).abs() <= max_change + 1e-3,
                    "rate {u} {}",
                    last[c]
                );
            }
            last = step.thrust_cmd_n;
            let f = Forcing {
                thrust_cmd_n: step.thrust_cmd_n,
                ..Default::default()
            };
            for _ in 0..20 {
                s = rk4_step(&v, &s, &f, 0.01);
            }
            t += 0.2;
        }
        let d = ((s.north_m - target[0]).powi(2) + (s.east_m - target[1]).powi(2)).sqrt();
        assert!(d < 1.0, "final distance {d} m, state {s:?}");
    }
}
