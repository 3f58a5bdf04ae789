//! A firmware-style loop, end to end and in closed loop:
//!
//! ```text
//! synthesized hydrophone samples (40 kHz × 3, 10 ms blocks)
//!   → RangingCore (one PingRecord per emission)
//!   → preprocess::TripleCheck (eq. 1–3 + depth check)
//!   → fix::FixSolver (carrier-phase 3D fix, bearing)
//!   → control::Controller (capture / track / synchronize)
//!   → thruster commands → a kinematic buoy model → back into the synthesizer
//! ```
//!
//! The firmware part (ranging, check, fix, controller, mixer) runs with a
//! counting allocator armed and must not allocate; the synthesizer and the
//! buoy model stand in for the hardware and are outside it. The example
//! checks itself: it asserts that the buoy captures, tracks and
//! synchronizes over the UUV, that the published fixes agree with the truth,
//! and that the loop did not allocate.
//!
//! Five runs: the paper strategy and the steering preset on a static UUV,
//! the steering preset on a UUV moving east at 0.3 m/s, and the follower
//! (`control::follower`) on both UUVs. The follower counts as synchronized
//! once its fix puts the UUV within δ = 5 cm, and its published fixes are
//! those within the simulator's common 0.5 m gate.
//!
//! Run: `cargo run --profile fastrel --example firmware_loop`

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use tracking_buoy::control::{
    CaptureStrategy, ControlConfig, ControlInput, ControlState, Controller, Follower,
    FollowerConfig, FollowerInput, FollowerMode, HullModel, TargetFix, Transition,
};
use tracking_buoy::fix::{refined_ranges_m, FixConfig, FixMode, FixSolver};
use tracking_buoy::geometry::ArrayGeometry;
use tracking_buoy::preprocess::TripleCheck;
use tracking_buoy::ranging::{PingRecord, RangingConfig, RangingCore};
use tracking_buoy::synth::{BuoyPose, CaptureSynth, LinearTrack, SignalLevel, SynthConfig};

/// Counts allocations while armed.
struct Counting;
static ARMED: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if ARMED.load(Ordering::Relaxed) {
            ALLOCS.fetch_add(1, Ordering::Relaxed);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

/// The hardware stand-in: a buoy whose speed and yaw rate follow the
/// commands with first-order lags (1 s, 0.3 s).
#[derive(Clone, Copy, Debug)]
struct Buoy {
    n_m: f64,
    e_m: f64,
    heading_rad: f64,
    speed_m_per_s: f64,
    yaw_rate_rad_s: f64,
}

impl Buoy {
    fn step(&mut self, surge_cmd: f64, yaw_cmd: f64, dt_s: f64) {
        self.speed_m_per_s += (surge_cmd - self.speed_m_per_s) * (dt_s / 1.0).min(1.0);
        self.yaw_rate_rad_s += (yaw_cmd - self.yaw_rate_rad_s) * (dt_s / 0.3).min(1.0);
        self.heading_rad += self.yaw_rate_rad_s * dt_s;
        self.n_m += self.speed_m_per_s * self.heading_rad.cos() * dt_s;
        self.e_m += self.speed_m_per_s * self.heading_rad.sin() * dt_s;
    }

    /// Pose at `t_s`, extrapolated from `now_s` at constant speed and yaw rate.
    fn pose_at(&self, now_s: f64, t_s: f64) -> BuoyPose {
        let dt = t_s - now_s;
        let h = self.heading_rad + self.yaw_rate_rad_s * dt;
        BuoyPose {
            position_ned_m: [
                self.n_m + self.speed_m_per_s * self.heading_rad.cos() * dt,
                self.e_m + self.speed_m_per_s * self.heading_rad.sin() * dt,
                0.0,
            ],
            heading_rad: h,
        }
    }
}

/// What the firmware publishes per ping, kept in a preallocated log.
#[derive(Clone, Copy, Debug)]
struct Published {
    time_s: f64,
    state: ControlState,
    transition: Option<Transition>,
    horizontal_m: f64,
    azimuth_deg: f64,
    surge_m_per_s: f64,
    yaw_rate_rad_s: f64,
    left_pwm_us: f64,
    right_pwm_us: f64,
    fix_error_m: f64,
}

impl Published {
    const EMPTY: Published = Published {
        time_s: 0.0,
        state: ControlState::Wait,
        transition: None,
        horizontal_m: f64::NAN,
        azimuth_deg: f64::NAN,
        surge_m_per_s: 0.0,
        yaw_rate_rad_s: 0.0,
        left_pwm_us: 0.0,
        right_pwm_us: 0.0,
        fix_error_m: f64::NAN,
    };
}

const SECONDS: f64 = 120.0;

/// δ of the paper (5 cm): the follower's "synchronized" in this example.
const DELTA_M: f64 = 0.05;
/// The simulator's common synchronization gate (`sim::metrics::SYNC_GATE_M`).
const GATE_M: f64 = 0.5;

/// Which controller flies the buoy.
enum Pilot {
    Atc(Box<ControlConfig>),
    Follow,
}

/// The follower's model of this example's kinematic buoy: speed follows
/// the command with 1 s, yaw rate with 0.3 s; the follower's commanded
/// surge speed and yaw rate drive it directly (its thrusts are not used),
/// so only the limits and the steady-state inversion matter here.
fn follower_config() -> FollowerConfig {
    let hull = HullModel {
        surge_mass_kg: 10.0,
        yaw_inertia_kg_m2: 1.0,
        surge_drag: [10.0, 0.0],
        yaw_drag: [3.3, 0.0],
        arm_m: 0.12,
        max_forward_n: 20.0,
        max_reverse_n: 20.0,
    };
    let mut c = FollowerConfig::for_hull(hull);
    c.max_speed_m_per_s = 1.0;
    c.max_yaw_rate_rad_s = 0.5;
    c
}
const BLOCK: usize = 400; // 10 ms at 40 kHz

/// What one run measured.
struct Report {
    pings: u32,
    synchronized_at_s: Option<f64>,
    sync_pings: usize,
    transitions: usize,
    final_horizontal_m: f64,
    published_fixes: usize,
    fix_rms_m: f64,
    allocations: usize,
}

fn main() {
    // `--spin-rate R` (rad/s) overrides the paper strategy's spin rate, to
    // show the latency limit in docs/control.md; the self-checks then only
    // report.
    let args: Vec<String> = std::env::args().skip(1).collect();
    let spin_rate = match args.as_slice() {
        [] => None,
        [k, v] if k == "--spin-rate" => match v.parse::<f64>() {
            Ok(r) if r.is_finite() && r > 0.0 => Some(r),
            _ => {
                eprintln!("firmware_loop: --spin-rate needs a positive number, got {v}");
                std::process::exit(2);
            }
        },
        _ => {
            eprintln!("firmware_loop: usage: firmware_loop [--spin-rate RAD_PER_S]");
            std::process::exit(2);
        }
    };
    let mut paper = ControlConfig::paper();
    if let Some(r) = spin_rate {
        paper.capture.strategy = CaptureStrategy::FixedRateSpin { yaw_rate_rad_s: r };
    }
    let mut reports = Vec::new();
    // Per run: the measured levels (seed 3, this machine) and the asserted
    // bounds = measured + a margin: final distance + 2 cm (+ 7 cm for the
    // moving UUV behind ATC-NTP, which lags it by design), fix RMS
    // 2.5–2.7 cm measured, asserted below 3.5 cm (the fix noise itself), time
    // to synchronize measured + 10–20 %.
    // (name, pilot, UUV velocity, max final distance m, max fix RMS m, max time to sync s)
    for (name, pilot, uuv_velocity, max_final_m, max_rms_m, max_sync_s) in [
        // measured 0.010 m, 0.027 m, 70.8 s
        (
            "paper",
            Pilot::Atc(Box::new(paper)),
            [0.0, 0.0],
            0.03,
            0.035,
            85.0,
        ),
        // measured 0.010 m, 0.027 m, 53.6 s
        (
            "steering",
            Pilot::Atc(Box::new(ControlConfig::steering())),
            [0.0, 0.0],
            0.03,
            0.035,
            60.0,
        ),
        // measured 0.132 m, 0.025 m, 53.6 s
        (
            "steering, UUV moving 0.3 m/s east",
            Pilot::Atc(Box::new(ControlConfig::steering())),
            [0.0, 0.3],
            0.2,
            0.035,
            60.0,
        ),
        // measured 0.018 m, 0.026 m, 41.2 s (the final distance is one
        // sample of a buoy holding on fixes with 2.6 cm of noise: 0.001 m
        // before the follower's speed limit moved into the water frame,
        // 0.026 m before its two-regime UUV filter)
        ("follower", Pilot::Follow, [0.0, 0.0], 0.035, 0.035, 48.0),
        // measured 0.005 m, 0.026 m, 38.6 s (36.4 s before the two-regime
        // filter and the capture allocation)
        (
            "follower, UUV moving 0.3 m/s east",
            Pilot::Follow,
            [0.0, 0.3],
            0.03,
            0.035,
            43.0,
        ),
    ] {
        let r = run(pilot, uuv_velocity);
        println!(
            "[{name}] first synchronized: {}; {} pings in Synchronize; {} transitions",
            r.synchronized_at_s
                .map_or("never".to_string(), |t| format!("at {t:.1} s")),
            r.sync_pings,
            r.transitions
        );
        println!(
            "[{name}] final horizontal distance buoy-UUV {:.3} m; {} published fixes, RMS error vs truth {}; {} heap allocations in the firmware loop",
            r.final_horizontal_m,
            r.published_fixes,
            if r.published_fixes > 0 { format!("{:.3} m", r.fix_rms_m) } else { "n/a".to_string() },
            r.allocations
        );
        reports.push((name, r, max_final_m, max_rms_m, max_sync_s));
    }
    if spin_rate.is_some() {
        println!("non-default spin rate: self-checks skipped");
        return;
    }
    for (name, r, max_final_m, max_rms_m, max_sync_s) in &reports {
        assert_eq!(r.allocations, 0, "[{name}] the firmware loop allocated");
        assert!(
            r.pings as usize >= (SECONDS / 0.2) as usize - 3,
            "[{name}] pings {}",
            r.pings
        );
        let sync_s = r.synchronized_at_s.unwrap_or(f64::INFINITY);
        assert!(
            sync_s <= *max_sync_s,
            "[{name}] synchronized at {sync_s} s, expected by {max_sync_s} s"
        );
        assert!(
            r.final_horizontal_m < *max_final_m,
            "[{name}] buoy ended {} m from the UUV, expected < {max_final_m} m",
            r.final_horizontal_m
        );
        assert!(
            r.published_fixes > 50 && r.fix_rms_m < *max_rms_m,
            "[{name}] {} published fixes, RMS {} m, expected < {max_rms_m} m",
            r.published_fixes,
            r.fix_rms_m
        );
    }
}

/// One closed-loop run; the UUV starts at (30, −25, 12) m NED and moves at
/// `uuv_velocity_ned` (m/s, north and east).
fn run(pilot: Pilot, uuv_velocity_ned: [f64; 2]) -> Report {
    ALLOCS.store(0, Ordering::SeqCst);
    let uuv_start_m = [30.0, -25.0, 12.0];
    let uuv_at = move |t: f64| {
        [
            uuv_start_m[0] + uuv_velocity_ned[0] * t,
            uuv_start_m[1] + uuv_velocity_ned[1] * t,
            uuv_start_m[2],
        ]
    };
    let depth_m = uuv_start_m[2];
    let synth_config = SynthConfig {
        seed: 3,
        beacon: LinearTrack::fixed(uuv_start_m),
        level: SignalLevel::DirectSnrDb { snr_db: 15.0 },
        ..SynthConfig::default()
    };
    let mut synth = CaptureSynth::new(synth_config).expect("synth config");
    let fs = synth.sample_rate_hz();

    // Firmware objects: built once, before the loop.
    let geometry = ArrayGeometry::default();
    let mut core = RangingCore::new(RangingConfig::default()).expect("ranging config");
    let check = TripleCheck::new(&geometry, 0.1)
        .and_then(|c| c.with_uuv_depth(depth_m))
        .expect("check");
    let solver = FixSolver::new(FixConfig {
        range_sigma_m: 0.01,
        phase_sigma_rad: 0.03,
        ..FixConfig::default()
    });
    let mut controller = match pilot {
        Pilot::Atc(config) => Some(Controller::new(*config).expect("controller config")),
        Pilot::Follow => None,
    };
    let mut follower = Follower::new(follower_config()).expect("follower config");
    let (mut a, mut b, mut c) = (vec![0f32; BLOCK], vec![0f32; BLOCK], vec![0f32; BLOCK]);
    let mut log = vec![Published::EMPTY; (SECONDS / 0.2) as usize + 8];
    let mut logged = 0usize;

    let mut buoy = Buoy {
        n_m: 0.0,
        e_m: 0.0,
        heading_rad: 0.0,
        speed_m_per_s: 0.0,
        yaw_rate_rad_s: 0.0,
    };
    let mut command = (0.0f64, 0.0f64);
    let blocks = (SECONDS * fs) as usize / BLOCK;
    let mut pings = 0u32;
    let mut synchronized_at = None;
    for k in 0..blocks {
        let now_s = (k * BLOCK) as f64 / fs;
        // Hardware: the hydrophones hear the beacon from where the buoy is.
        let snapshot = buoy;
        synth
            .render_with_motion(
                &mut a,
                &mut b,
                &mut c,
                &uuv_at,
                &|t| snapshot.pose_at(now_s, t),
                &mut |_| {},
            )
            .expect("render");

        // Firmware: no allocation from here ...
        ARMED.store(true, Ordering::SeqCst);
        let heading = buoy.heading_rad;
        let speed = buoy.speed_m_per_s;
        let mut sink = |rec: &PingRecord| {
            pings += 1;
            let decision_s = now_s + BLOCK as f64 / fs;
            let Some(controller) = controller.as_mut() else {
                // The follower: the fix in NED from the buoy's pose at the
                // emission time, with its covariance rotated into NED.
                let fix = solver
                    .solve_record(rec, depth_m, FixMode::CarrierPhase)
                    .ok()
                    .flatten()
                    .filter(|f| f.ambiguity_confident);
                let pose = snapshot.pose_at(now_s, rec.emission_s);
                let target = fix.map(|f| {
                    let off = f.offset_ned_m(pose.heading_rad);
                    let (s, c) = pose.heading_rad.sin_cos();
                    let r = [[-s, c], [c, s]];
                    let b = f.covariance_m2;
                    let mut cov = [[0.0; 2]; 2];
                    for (i, row) in cov.iter_mut().enumerate() {
                        for (j, v) in row.iter_mut().enumerate() {
                            for k in 0..2 {
                                for l in 0..2 {
                                    *v += r[i][k] * b[k][l] * r[j][l];
                                }
                            }
                        }
                    }
                    TargetFix {
                        time_s: rec.emission_s,
                        north_m: pose.position_ned_m[0] + off[0],
                        east_m: pose.position_ned_m[1] + off[1],
                        covariance_m2: cov,
                    }
                });
                let out = follower.update(&FollowerInput {
                    time_s: decision_s,
                    fix: target,
                    position_ned_m: [snapshot.n_m, snapshot.e_m],
                    velocity_ned_m_per_s: [speed * heading.cos(), speed * heading.sin()],
                    heading_rad: heading,
                    yaw_rate_rad_s: snapshot.yaw_rate_rad_s,
                });
                command = (out.surge_m_per_s, out.yaw_rate_rad_s);
                let horizontal = fix.map_or(f64::NAN, |f| f.horizontal_m);
                let fix_error_m = match target {
                    Some(t) if horizontal < GATE_M => {
                        let uuv_then = uuv_at(t.time_s);
                        (t.north_m - uuv_then[0]).hypot(t.east_m - uuv_then[1])
                    }
                    _ => f64::NAN,
                };
                if logged < log.len() {
                    log[logged] = Published {
                        time_s: decision_s,
                        state: if horizontal < DELTA_M {
                            ControlState::Synchronize
                        } else if out.mode == FollowerMode::Wait {
                            ControlState::Wait
                        } else {
                            ControlState::Track
                        },
                        transition: None,
                        horizontal_m: horizontal,
                        azimuth_deg: fix.map_or(f64::NAN, |f| f.azimuth_rad.to_degrees()),
                        surge_m_per_s: out.surge_m_per_s,
                        yaw_rate_rad_s: out.yaw_rate_rad_s,
                        left_pwm_us: f64::NAN,
                        right_pwm_us: f64::NAN,
                        fix_error_m,
                    };
                    logged += 1;
                }
                return;
            };
            let checked = check.check_record(rec);
            let fix = solver
                .solve_record(rec, depth_m, FixMode::CarrierPhase)
                .ok()
                .flatten()
                .filter(|f| f.ambiguity_confident);
            let (mut input, fix) = match checked.accepted_m() {
                Some(r) => {
                    // The controller gets the ranges with carrier-phase differences.
                    let r = fix
                        .and_then(|f| f.phase)
                        .map_or(r, |d| refined_ranges_m(r, &d));
                    (
                        ControlInput::with_ping(decision_s, r, rec.emission_s, depth_m, heading),
                        fix,
                    )
                }
                _ => (
                    ControlInput::without_ping(decision_s, depth_m, heading),
                    None,
                ),
            };
            if let Some(f) = fix {
                input.azimuth_rad = Some(f.azimuth_rad);
                input.horizontal_m = Some(f.horizontal_m);
            }
            input.speed_m_per_s = speed;
            let out = controller.update(&input);
            command = (out.surge_m_per_s, out.yaw_rate_rad_s);
            // Published fix → NED with the buoy's (here: true) position.
            let fix_error_m = match out.fix {
                Some(rf) => {
                    // Compare at the time of validity: the buoy and the UUV then.
                    let buoy_then = snapshot.pose_at(now_s, rf.time_s).position_ned_m;
                    let uuv_then = uuv_at(rf.time_s);
                    (buoy_then[0] + rf.north_m - uuv_then[0])
                        .hypot(buoy_then[1] + rf.east_m - uuv_then[1])
                }
                None => f64::NAN,
            };
            if logged < log.len() {
                log[logged] = Published {
                    time_s: decision_s,
                    state: out.state,
                    transition: out.transition,
                    horizontal_m: out.terms.horizontal_m.unwrap_or(f64::NAN),
                    azimuth_deg: out.terms.azimuth_rad.unwrap_or(f64::NAN).to_degrees(),
                    surge_m_per_s: out.surge_m_per_s,
                    yaw_rate_rad_s: out.yaw_rate_rad_s,
                    left_pwm_us: out.thrusters.left_pwm_us,
                    right_pwm_us: out.thrusters.right_pwm_us,
                    fix_error_m,
                };
                logged += 1;
            }
        };
        core.push_planar_f32(&a, &b, &c, &mut sink)
            .expect("ranging");
        ARMED.store(false, Ordering::SeqCst);
        // ... to here.

        buoy.step(command.0, command.1, BLOCK as f64 / fs);
        if synchronized_at.is_none()
            && logged > 0
            && log[logged - 1].state == ControlState::Synchronize
        {
            synchronized_at = Some(now_s);
        }
    }

    let log = &log[..logged];
    let uuv_end = uuv_at(SECONDS);
    let horizontal_m = (buoy.n_m - uuv_end[0]).hypot(buoy.e_m - uuv_end[1]);
    let sync_pings = log
        .iter()
        .filter(|p| p.state == ControlState::Synchronize)
        .count();
    let errs: Vec<f64> = log
        .iter()
        .map(|p| p.fix_error_m)
        .filter(|e| e.is_finite())
        .collect();
    let fix_rms_m = (errs.iter().map(|e| e * e).sum::<f64>() / errs.len().max(1) as f64).sqrt();
    let transitions = log.iter().filter(|p| p.transition.is_some()).count();
    if std::env::var_os("TRACE").is_some() {
        println!("time_s,state,transition,horizontal_m,azimuth_deg,surge_m_per_s,yaw_rate_rad_s,left_pwm_us,right_pwm_us,fix_error_m");
        for p in log {
            println!(
                "{:.2},{},{},{:.3},{:.2},{:.3},{:.3},{:.0},{:.0},{:.3}",
                p.time_s,
                p.state.as_str(),
                p.transition.map_or("", |t| t.reason.as_str()),
                p.horizontal_m,
                p.azimuth_deg,
                p.surge_m_per_s,
                p.yaw_rate_rad_s,
                p.left_pwm_us,
                p.right_pwm_us,
                p.fix_error_m
            );
        }
    }
    Report {
        pings,
        synchronized_at_s: synchronized_at,
        sync_pings,
        transitions,
        final_horizontal_m: horizontal_m,
        published_fixes: errs.len(),
        fix_rms_m,
        allocations: ALLOCS.load(Ordering::SeqCst),
    }
}
