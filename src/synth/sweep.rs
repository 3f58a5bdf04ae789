//! A randomized scenario sweep: the accuracy gate of issue 8 (item 8).
//!
//! Hand-picked presets let a core fit them; the sweep draws scenarios from a
//! seed out of stated physical ranges ([`space`]), renders a short capture of
//! each through the synthesizer (exact truth), runs the ranging core on it
//! with the configuration that listens to the capture
//! ([`SynthConfig::ranging_config`]) and scores every channel-ping against
//! the truth and its Cramér–Rao bound. Scenario `i` of sweep seed `S` is a
//! pure function of `(S, i)`, so any row of a report reproduces with one
//! command (`cargo run --profile fastrel --example sweep -- --seed S --index i`).
//!
//! Classes (scenario `i` has class `CLASSES[i % 5]`, so each gets a fifth):
//! - [`SweepClass::Open`]: deep open water, no echo overlapping the pulse
//!   (a rough surface scatters it away): the plain CRB is the reference.
//! - [`SweepClass::Shallow`]: issue 8 item 2's shallow water (5–15 m), a
//!   surface echo ×−0.8…−1.0 overlapping the direct path and a bottom echo
//!   ×+0.3…+0.7 a few ms later.
//! - [`SweepClass::Overhead`]: item 3, the UUV within 1 m of the vertical,
//!   3–20 m deep: the inverted surface echo 0.2–0.6 ms late nearly cancels
//!   the pulse where they overlap.
//! - [`SweepClass::Harbour`]: item 4's noise on top of the white floor: ship
//!   noise (broadband below a few hundred Hz plus machinery tonals) and
//!   snapping shrimp, with the shallow class's echoes.
//! - [`SweepClass::Clipped`]: item 5, the pulse's peak 1–4× int16 full
//!   scale, read as int16.
//!
//! In every class: sample rate 40, 48 or 96 kHz; UUV speed 0–2 m/s on a
//! random horizontal course; 10 % of pings dropped (their windows are
//! noise-only: any fix there is a false fix); the pulse a 1 ms 10 kHz tone
//! whose shape is drawn from the family ([`PulseShape`]: rectangular 20 %,
//! raised-cosine edges 25–300 µs 40 %, resonant transducer Q 3–15 40 %).
//! The core is told the true shape (`SynthConfig::ranging_config`).

use super::clicks::ShrimpConfig;
use super::config::{Bottom, Dropouts, Multipath, SignalLevel, SynthConfig, SynthError};
use super::noise::ShipNoiseConfig;
use super::propagation::LinearTrack;
use super::{frames_for, CaptureSynth, PingTruth};
use crate::preprocess::check::{TripleCheck, DEFAULT_TOLERANCE_M};
use crate::preprocess::PreprocessConfigError;
use crate::ranging::{crb, PingRecord, RangingCore, RangingError};
use crate::rng::Rng;
use crate::waveform::Waveform;
use core::f64::consts::PI;

/// The stated physical ranges every scenario is drawn from (uniform unless
/// said otherwise).
pub mod space {
    /// Sample rates, Hz (one drawn with equal probability).
    pub const SAMPLE_RATES_HZ: [f64; 3] = [40_000.0, 48_000.0, 96_000.0];
    /// UUV speed, m/s, on a uniformly random horizontal course.
    pub const SPEED_M_PER_S: [f64; 2] = [0.0, 2.0];
    /// Probability that the beacon stays silent on a ping.
    pub const DROP_PROBABILITY: f64 = 0.1;
    /// Raised-cosine edge of the pulse, s (0 = rectangular: drawn with
    /// probability [`RECT_PROBABILITY`]; else uniform in this range).
    pub const EDGE_S: [f64; 2] = [25e-6, 300e-6];
    /// Probability of the rectangular envelope (the project's default pulse).
    pub const RECT_PROBABILITY: f64 = 0.2;
    /// Probability of the resonant transducer (else raised-cosine edges).
    pub const RESONATOR_PROBABILITY: f64 = 0.4;
    /// Quality factor of the resonant transducer (issue 8 item 1: Q 3–15).
    pub const RESONATOR_Q: [f64; 2] = [3.0, 15.0];
    /// Surface reflection coefficient (a pressure-release surface inverts).
    pub const SURFACE_COEFFICIENT: [f64; 2] = [-1.0, -0.8];
    /// Bottom reflection coefficient (sand to mud).
    pub const BOTTOM_COEFFICIENT: [f64; 2] = [0.3, 0.7];
    /// Open water: horizontal distance, UUV depth, SNR (dB).
    pub const OPEN_HORIZONTAL_M: [f64; 2] = [5.0, 250.0];
    /// Open water UUV depth, m.
    pub const OPEN_DEPTH_M: [f64; 2] = [2.0, 60.0];
    /// Open water direct-path SNR, dB (issue 8 item 7: from 6 dB up).
    pub const OPEN_SNR_DB: [f64; 2] = [6.0, 30.0];
    /// Shallow water depth, m (issue 8 item 2).
    pub const SHALLOW_WATER_M: [f64; 2] = [5.0, 15.0];
    /// Shallow UUV depth, m (at most 1 m above the bottom).
    pub const SHALLOW_DEPTH_M: [f64; 2] = [2.0, 10.0];
    /// Shallow horizontal distance, m.
    pub const SHALLOW_HORIZONTAL_M: [f64; 2] = [1.0, 40.0];
    /// Shallow direct-path SNR, dB.
    pub const SHALLOW_SNR_DB: [f64; 2] = [10.0, 25.0];
    /// Overhead: horizontal offset from the vertical, m (item 3).
    pub const OVERHEAD_HORIZONTAL_M: [f64; 2] = [0.0, 1.0];
    /// Overhead UUV depth, m.
    pub const OVERHEAD_DEPTH_M: [f64; 2] = [3.0, 20.0];
    /// Overhead water below the UUV, m.
    pub const OVERHEAD_BELOW_M: [f64; 2] = [2.0, 30.0];
    /// Overhead direct-path SNR, dB (item 3 states 15 dB; a band around it).
    pub const OVERHEAD_SNR_DB: [f64; 2] = [12.0, 25.0];
    /// Harbour direct-path SNR over the white floor, dB (item 4).
    pub const HARBOUR_SNR_DB: [f64; 2] = [10.0, 25.0];
    /// Harbour horizontal distance, m.
    pub const HARBOUR_HORIZONTAL_M: [f64; 2] = [5.0, 120.0];
    /// Harbour water depth, m.
    pub const HARBOUR_WATER_M: [f64; 2] = [8.0, 20.0];
    /// Ship broadband noise, rms full scale (log-uniform): 0.1 is 20 dB
    /// above the 0.01 white floor, as in item 4.
    pub const SHIP_BROADBAND_RMS_FS: [f64; 2] = [0.01, 0.1];
    /// Ship noise low-pass corner, Hz.
    pub const SHIP_CORNER_HZ: [f64; 2] = [100.0, 800.0];
    /// Snapping shrimp: clicks per second.
    pub const SHRIMP_RATE_PER_S: [f64; 2] = [10.0, 60.0];
    /// Clipped: the direct path's peak over full scale (item 5: up to 4×).
    pub const CLIP_PEAK_FS: [f64; 2] = [1.0, 4.0];
    /// Clipped direct-path SNR, dB.
    pub const CLIP_SNR_DB: [f64; 2] = [15.0, 30.0];
}

/// White noise per sample, full scale (the synthesizer's default floor).
const NOISE_RMS_FS: f64 = 0.01;

/// A fix further than this from the truth is a false fix (a later path, a
/// click, a burst): 0.5 m, issue 8 item 4's "none above", ≈ 13 samples at
/// 40 kHz, far outside any estimator's spread from 6 dB up.
pub const FALSE_FIX_M: f64 = 0.5;

/// Scenario classes; scenario `i` has class `CLASSES[i % CLASSES.len()]`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SweepClass {
    /// Deep open water, white noise, no overlapping echo.
    Open,
    /// Shallow water: overlapping surface echo, later bottom echo.
    Shallow,
    /// UUV within 1 m of the vertical: a near-cancelling surface echo.
    Overhead,
    /// Ship noise and snapping shrimp over the white floor, shallow echoes.
    Harbour,
    /// Pulse peak 1–4× full scale, int16.
    Clipped,
}

/// Every class, in the sweep's order.
pub const CLASSES: [SweepClass; 5] = [
    SweepClass::Open,
    SweepClass::Shallow,
    SweepClass::Overhead,
    SweepClass::Harbour,
    SweepClass::Clipped,
];

impl SweepClass {
    /// Short name for reports.
    pub fn name(self) -> &'static str {
        match self {
            SweepClass::Open => "open",
            SweepClass::Shallow => "shallow",
            SweepClass::Overhead => "overhead",
            SweepClass::Harbour => "harbour",
            SweepClass::Clipped => "clipped",
        }
    }
}

/// The pulse-shape family the sweep draws from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PulseShape {
    /// Rectangular envelope (no finite CRB: the sample grid is its floor).
    Rect,
    /// Raised-cosine edges of this length, s.
    Cosine {
        /// Edge length, s.
        edge_s: f64,
    },
    /// The tone through a second-order band-pass transducer of quality `q`
    /// (`Envelope::Resonator`: rise `1 − e^(−t/τ)`, ringing after).
    Resonator {
        /// Quality factor.
        q: f64,
    },
}

impl PulseShape {
    /// The 1 ms 10 kHz tone with this shape.
    pub fn waveform(self) -> Waveform {
        match self {
            PulseShape::Rect => Waveform::default(),
            PulseShape::Cosine { edge_s } => Waveform::default().with_ramps(edge_s),
            PulseShape::Resonator { q } => {
                Waveform::default().with_envelope(crate::waveform::Envelope::Resonator { q })
            }
        }
    }

    /// Short label for reports.
    pub fn label(self) -> String {
        match self {
            PulseShape::Rect => "rect".into(),
            PulseShape::Cosine { edge_s } => format!("cos {:.0} us", edge_s * 1e6),
            PulseShape::Resonator { q } => format!("resonator Q {q:.1}"),
        }
    }
}

/// One drawn scenario: everything the capture depends on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SweepScenario {
    /// The sweep's seed.
    pub sweep_seed: u64,
    /// Index within the sweep.
    pub index: u64,
    /// Class.
    pub class: SweepClass,
    /// The synthesizer's configuration (its seed derived from the two above).
    pub config: SynthConfig,
    /// The pulse shape drawn.
    pub shape: PulseShape,
    /// Direct-path SNR over the white floor, dB.
    pub snr_db: f64,
    /// Horizontal distance at t = 0, m.
    pub horizontal_m: f64,
    /// UUV depth, m.
    pub depth_m: f64,
    /// Water depth, m (`INFINITY` for open water).
    pub water_depth_m: f64,
    /// UUV speed, m/s.
    pub speed_m_per_s: f64,
    /// Peak of the direct path over full scale (clipped class; else < 1).
    pub peak_fs: f64,
    /// Samples are read as int16 (the clipped class).
    pub int16: bool,
}

fn log_uniform(rng: &mut Rng, r: [f64; 2]) -> f64 {
    r[0] * (r[1] / r[0]).powf(rng.uniform())
}

fn uniform(rng: &mut Rng, r: [f64; 2]) -> f64 {
    rng.uniform_in(r[0], r[1])
}

/// Stream of the scenario draws (apart from the synthesizer's own streams).
const DRAW_STREAM: u64 = 0x5357_4545_5000;

impl SweepScenario {
    /// Scenario `index` of the sweep with seed `sweep_seed`.
    pub fn draw(sweep_seed: u64, index: u64) -> SweepScenario {
        let class = CLASSES[(index % CLASSES.len() as u64) as usize];
        let mut rng = Rng::derive(sweep_seed, DRAW_STREAM.wrapping_add(index));
        let synth_seed = rng.next_u64();
        let fs = space::SAMPLE_RATES_HZ[(rng.uniform() * 3.0).min(2.0) as usize];
        let u = rng.uniform();
        let shape = if u < space::RECT_PROBABILITY {
            PulseShape::Rect
        } else if u < space::RECT_PROBABILITY + space::RESONATOR_PROBABILITY {
            PulseShape::Resonator {
                q: uniform(&mut rng, space::RESONATOR_Q),
            }
        } else {
            PulseShape::Cosine {
                edge_s: uniform(&mut rng, space::EDGE_S),
            }
        };
        let speed = uniform(&mut rng, space::SPEED_M_PER_S);
        let course = rng.uniform_in(-PI, PI);
        let bearing = rng.uniform_in(-PI, PI);
        let surface = uniform(&mut rng, space::SURFACE_COEFFICIENT);
        let bottom_k = uniform(&mut rng, space::BOTTOM_COEFFICIENT);
        let mut cfg = SynthConfig {
            seed: synth_seed,
            sample_rate_hz: fs,
            waveform: shape.waveform(),
            noise_rms_fs: NOISE_RMS_FS,
            dropouts: Dropouts {
                drop_probability: space::DROP_PROBABILITY,
                ..Dropouts::NONE
            },
            ..SynthConfig::default()
        };
        let (horizontal_m, depth_m, water_depth_m, snr_db);
        let mut peak_fs = 0.0;
        let mut int16 = false;
        match class {
            SweepClass::Open => {
                horizontal_m = uniform(&mut rng, space::OPEN_HORIZONTAL_M);
                depth_m = uniform(&mut rng, space::OPEN_DEPTH_M);
                water_depth_m = f64::INFINITY;
                snr_db = uniform(&mut rng, space::OPEN_SNR_DB);
            }
            SweepClass::Shallow | SweepClass::Harbour => {
                let (h, w, s) = if class == SweepClass::Shallow {
                    (
                        space::SHALLOW_HORIZONTAL_M,
                        space::SHALLOW_WATER_M,
                        space::SHALLOW_SNR_DB,
                    )
                } else {
                    (
                        space::HARBOUR_HORIZONTAL_M,
                        space::HARBOUR_WATER_M,
                        space::HARBOUR_SNR_DB,
                    )
                };
                horizontal_m = uniform(&mut rng, h);
                water_depth_m = uniform(&mut rng, w);
                let d = uniform(&mut rng, space::SHALLOW_DEPTH_M);
                depth_m = d.min(water_depth_m - 1.0);
                snr_db = uniform(&mut rng, s);
                cfg.multipath = Multipath {
                    surface_coefficient: Some(surface),
                    bottom: Some(Bottom {
                        water_depth_m,
                        coefficient: bottom_k,
                    }),
                };
            }
            SweepClass::Overhead => {
                horizontal_m = uniform(&mut rng, space::OVERHEAD_HORIZONTAL_M);
                depth_m = uniform(&mut rng, space::OVERHEAD_DEPTH_M);
                water_depth_m = depth_m + uniform(&mut rng, space::OVERHEAD_BELOW_M);
                snr_db = uniform(&mut rng, space::OVERHEAD_SNR_DB);
                cfg.multipath = Multipath {
                    surface_coefficient: Some(surface),
                    bottom: Some(Bottom {
                        water_depth_m,
                        coefficient: bottom_k,
                    }),
                };
            }
            SweepClass::Clipped => {
                horizontal_m = uniform(&mut rng, space::OPEN_HORIZONTAL_M);
                depth_m = uniform(&mut rng, space::OPEN_DEPTH_M);
                water_depth_m = f64::INFINITY;
                snr_db = uniform(&mut rng, space::CLIP_SNR_DB);
                peak_fs = uniform(&mut rng, space::CLIP_PEAK_FS);
                int16 = true;
            }
        }
        if class == SweepClass::Harbour {
            cfg.ship = Some(ShipNoiseConfig {
                broadband_rms_fs: log_uniform(&mut rng, space::SHIP_BROADBAND_RMS_FS),
                corner_hz: uniform(&mut rng, space::SHIP_CORNER_HZ),
                ..ShipNoiseConfig::default()
            });
            cfg.shrimp = Some(ShrimpConfig {
                rate_per_s: uniform(&mut rng, space::SHRIMP_RATE_PER_S),
                depth_m: [water_depth_m - 1.0, water_depth_m],
                ..ShrimpConfig::default()
            });
        }
        let a = NOISE_RMS_FS * (2.0 * 10f64.powf(snr_db / 10.0)).sqrt();
        if class == SweepClass::Clipped {
            cfg.output_gain = peak_fs / a;
        } else {
            peak_fs = a;
        }
        cfg.level = SignalLevel::DirectSnrDb { snr_db };
        // Keep the UUV clear of the surface and bottom over the capture: it
        // moves horizontally only.
        cfg.beacon = LinearTrack {
            start_ned_m: [
                horizontal_m * bearing.cos(),
                horizontal_m * bearing.sin(),
                depth_m,
            ],
            velocity_ned_m_per_s: [speed * course.cos(), speed * course.sin(), 0.0],
            start_s: 0.0,
        };
        SweepScenario {
            sweep_seed,
            index,
            class,
            config: cfg,
            shape,
            snr_db,
            horizontal_m,
            depth_m,
            water_depth_m,
            speed_m_per_s: speed,
            peak_fs,
            int16,
        }
    }

    /// The one command that reproduces this scenario's row.
    pub fn command(&self) -> String {
        format!(
            "cargo run --profile fastrel --example sweep -- --seed {} --index {}",
            self.sweep_seed, self.index
        )
    }

    /// One line describing the draw.
    pub fn describe(&self) -> String {
        let water = if self.water_depth_m.is_finite() {
            format!("{:.1} m water", self.water_depth_m)
        } else {
            "open water".into()
        };
        format!(
            "{} {:.0} kHz {} {:.1} dB, horizontal {:.1} m, depth {:.1} m, {water}, {:.2} m/s, peak {:.2} FS",
            self.class.name(),
            self.config.sample_rate_hz / 1e3,
            self.shape.label(),
            self.snr_db,
            self.horizontal_m,
            self.depth_m,
            self.speed_m_per_s,
            self.peak_fs
        )
    }

    /// The Cramér–Rao bound of the direct path's range, m, for this
    /// scenario's pulse, rate and SNR: the censored-data bound when clipped
    /// (`crb::clipped_range_std_m`), the two-path bound when the surface
    /// echo overlaps the pulse (`crb::two_path_range_std_m`, at channel A's
    /// echo delay of the first ping), else the plain bound. `INFINITY` for
    /// the rectangular tone (its samples do not move with a sub-sample
    /// delay: no finite bound).
    pub fn crb_m(&self, first: &PingTruth) -> f64 {
        let wf = self.config.waveform;
        let fs = self.config.sample_rate_hz;
        let c = self.config.sound_speed_m_per_s;
        if self.shape == PulseShape::Rect {
            return f64::INFINITY;
        }
        if self.int16 {
            return crb::clipped_range_std_m(&wf, fs, self.snr_db, self.peak_fs, 0.9999, c);
        }
        match (
            first.channels[0].surface_delay_s,
            self.config.multipath.surface_coefficient,
        ) {
            (Some(d), Some(k)) if d < wf.duration_s => {
                crb::two_path_range_std_m(&wf, fs, self.snr_db, d * fs, k, c)
            }
            _ => crb::range_std_m(&wf, fs, self.snr_db, c),
        }
    }
}

/// What went wrong running a scenario.
#[derive(Clone, Debug, PartialEq)]
pub enum SweepError {
    /// The synthesizer refused the draw.
    Synth(SynthError),
    /// The ranging core refused its configuration.
    Ranging(RangingError),
    /// The triple check refused the draw's array.
    Check(PreprocessConfigError),
}

impl core::fmt::Display for SweepError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SweepError::Synth(e) => write!(f, "synthesizer: {e}"),
            SweepError::Ranging(e) => write!(f, "ranging core: {e}"),
            SweepError::Check(e) => write!(f, "triple check: {e}"),
        }
    }
}

impl std::error::Error for SweepError {}

/// One scenario's score (`Default`: nothing scored, no bound).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ScenarioScore {
    /// Signed errors (measured − true range) of every fix on an emitted
    /// ping, m.
    pub errors_m: Vec<f64>,
    /// Ping and channel of each entry of `errors_m`.
    pub fix_at: Vec<(u64, usize)>,
    /// Channel-pings that were emitted (and reported by the core).
    pub expected: usize,
    /// Of those, detected.
    pub detected: usize,
    /// Fixes more than [`FALSE_FIX_M`] from the truth.
    pub false_fixes: usize,
    /// Fixes on pings the beacon did not emit (noise-only windows).
    pub invented: usize,
    /// Noise-only channel-windows scored.
    pub silent: usize,
    /// The scenario's CRB, m (`INFINITY` when none is finite).
    pub crb_m: f64,
    /// Emitted pings whose three ranges pass the eq. (1)–(3) check
    /// (`preprocess::check::TripleCheck` at its default tolerance): the
    /// triples a user's pipeline turns into fixes.
    pub checked_triples: usize,
    /// Of those, triples with a range more than [`FALSE_FIX_M`] off: wrong
    /// fixes that reach geolocation.
    pub false_triples: usize,
    /// Channel A's surface-echo delay behind the direct path on the first
    /// ping, s (`None` without a surface echo).
    pub surface_delay_s: Option<f64>,
    /// Channel A's bottom-echo delay behind the direct path on the first
    /// ping, s (`None` without a bottom).
    pub bottom_delay_s: Option<f64>,
}

impl ScenarioScore {
    /// Largest |error|, m (0 without fixes).
    pub fn max_abs_m(&self) -> f64 {
        self.errors_m.iter().fold(0.0, |m, e| m.max(e.abs()))
    }

    /// Root mean square error, m.
    pub fn rmse_m(&self) -> f64 {
        rms(&self.errors_m)
    }

    /// Whether channel A's first-ping echo delays lie in issue 8 item 2's
    /// stated ranges: surface echo 0.05–0.6 ms, bottom echo 2–15 ms behind
    /// the direct path (a missing echo is in range).
    pub fn in_stated_echo_ranges(&self) -> bool {
        self.surface_delay_s
            .map_or(true, |d| (0.05e-3..=0.6e-3).contains(&d))
            && self
                .bottom_delay_s
                .map_or(true, |d| (2e-3..=15e-3).contains(&d))
    }
}

fn rms(e: &[f64]) -> f64 {
    (e.iter().map(|x| x * x).sum::<f64>() / e.len().max(1) as f64).sqrt()
}

/// Renders `seconds` of the scenario in 4096-frame blocks, runs the core
/// on it (f32, or int16 for the clipped class) and scores every reported
/// ping against the truth.
pub fn run_scenario(sc: &SweepScenario, seconds: f64) -> Result<ScenarioScore, SweepError> {
    let cfg = sc.config;
    let mut synth = CaptureSynth::new(cfg).map_err(SweepError::Synth)?;
    let mut core = RangingCore::new(cfg.ranging_config()).map_err(SweepError::Ranging)?;
    let total = frames_for(seconds, cfg.sample_rate_hz) as usize;
    const BLOCK: usize = 4096;
    let mut x = [vec![0f32; BLOCK], vec![0f32; BLOCK], vec![0f32; BLOCK]];
    let mut q = [vec![0i16; BLOCK], vec![0i16; BLOCK], vec![0i16; BLOCK]];
    let mut truths: Vec<PingTruth> = Vec::new();
    let mut recs: Vec<PingRecord> = Vec::new();
    let mut done = 0;
    while done < total {
        let n = BLOCK.min(total - done);
        let [a, b, c] = &mut x;
        synth
            .render(&mut a[..n], &mut b[..n], &mut c[..n], &mut |t| {
                truths.push(*t)
            })
            .map_err(SweepError::Synth)?;
        let pushed = if sc.int16 {
            for (qc, xc) in q.iter_mut().zip(&x) {
                for (qi, &xi) in qc[..n].iter_mut().zip(&xc[..n]) {
                    *qi = crate::io::wav::write::f32_to_i16(xi);
                }
            }
            core.push_planar_i16(&q[0][..n], &q[1][..n], &q[2][..n], &mut |r| recs.push(*r))
        } else {
            core.push_planar_f32(&x[0][..n], &x[1][..n], &x[2][..n], &mut |r| recs.push(*r))
        };
        pushed.map_err(SweepError::Ranging)?;
        done += n;
    }
    let crb_m = truths.first().map_or(f64::INFINITY, |t| sc.crb_m(t));
    let first_a = truths.first().map(|t| t.channels[0]);
    let mut s = ScenarioScore {
        crb_m,
        surface_delay_s: first_a.and_then(|c| c.surface_delay_s),
        bottom_delay_s: first_a.and_then(|c| c.bottom_delay_s),
        ..ScenarioScore::default()
    };
    let check = TripleCheck::new(&cfg.array, DEFAULT_TOLERANCE_M).map_err(SweepError::Check)?;
    for r in &recs {
        let Some(t) = truths.iter().find(|t| t.ping == r.ping) else {
            continue;
        };
        if t.emitted && check.check_record(r).is_valid() {
            s.checked_triples += 1;
            let off = |ch: usize| {
                r.channels[ch]
                    .is_some_and(|a| (a.range_m - t.channels[ch].range_m).abs() > FALSE_FIX_M)
            };
            s.false_triples += usize::from((0..3).any(off));
        }
        for (ch, arrival) in r.channels.iter().enumerate() {
            match (t.emitted, arrival) {
                (true, Some(a)) => {
                    let e = a.range_m - t.channels[ch].range_m;
                    s.expected += 1;
                    s.detected += 1;
                    s.false_fixes += usize::from(e.abs() > FALSE_FIX_M);
                    s.errors_m.push(e);
                    s.fix_at.push((r.ping, ch));
                }
                (true, None) => s.expected += 1,
                (false, Some(_)) => {
                    s.silent += 1;
                    s.invented += 1;
                }
                (false, None) => s.silent += 1,
            }
        }
    }
    Ok(s)
}

/// Scenarios `indices` of sweep `seed`, `seconds` each, one after another.
pub fn run_serial(
    seed: u64,
    indices: impl Iterator<Item = u64>,
    seconds: f64,
) -> Result<Vec<(SweepScenario, ScenarioScore)>, SweepError> {
    indices
        .map(|i| {
            let sc = SweepScenario::draw(seed, i);
            run_scenario(&sc, seconds).map(|s| (sc, s))
        })
        .collect()
}

/// [`run_serial`] on rayon's thread pool (feature `sim`); same results in
/// the same order.
#[cfg(feature = "sim")]
pub fn run_parallel(
    seed: u64,
    indices: &[u64],
    seconds: f64,
) -> Result<Vec<(SweepScenario, ScenarioScore)>, SweepError> {
    use rayon::prelude::*;
    indices
        .par_iter()
        .map(|&i| {
            let sc = SweepScenario::draw(seed, i);
            run_scenario(&sc, seconds).map(|s| (sc, s))
        })
        .collect()
}

/// Per-class summary of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct ClassSummary {
    /// Scenarios.
    pub scenarios: usize,
    /// Fixes on emitted pings.
    pub fixes: usize,
    /// Root mean square error over every fix, m.
    pub rmse_m: f64,
    /// RMS of error/CRB over the fixes of scenarios with a finite CRB (the
    /// shaped pulses); `NAN` if none.
    pub rmse_over_crb: f64,
    /// 95th percentile of |error|, m.
    pub p95_m: f64,
    /// Largest |error|, m.
    pub max_m: f64,
    /// Detected / emitted channel-pings.
    pub detection: f64,
    /// Fixes more than [`FALSE_FIX_M`] off.
    pub false_fixes: usize,
    /// Fixes in noise-only windows.
    pub invented: usize,
    /// Noise-only channel-windows.
    pub silent: usize,
    /// Emitted pings whose triple passes the eq. (1)–(3) check.
    pub checked_triples: usize,
    /// Of those, with a range more than [`FALSE_FIX_M`] off.
    pub false_triples: usize,
}

/// The 95th percentile of `abs` (sorted ascending, not empty): the
/// smallest value at or above 95 % of them (the sweep's p95).
pub fn p95_of_sorted(abs: &[f64]) -> f64 {
    abs[((0.95 * abs.len() as f64).ceil() as usize).clamp(1, abs.len()) - 1]
}

/// Summarises the scores of `rows` (any subset: a class, a sample rate…).
pub fn summarize<'a>(
    rows: impl Iterator<Item = &'a (SweepScenario, ScenarioScore)>,
) -> ClassSummary {
    let mut abs: Vec<f64> = Vec::new();
    let (mut norm_sq, mut norm_n) = (0.0, 0usize);
    let mut out = ClassSummary {
        scenarios: 0,
        fixes: 0,
        rmse_m: 0.0,
        rmse_over_crb: f64::NAN,
        p95_m: 0.0,
        max_m: 0.0,
        detection: 0.0,
        false_fixes: 0,
        invented: 0,
        silent: 0,
        checked_triples: 0,
        false_triples: 0,
    };
    let (mut expected, mut detected) = (0, 0);
    for (_, s) in rows {
        out.scenarios += 1;
        abs.extend(s.errors_m.iter().map(|e| e.abs()));
        if s.crb_m.is_finite() && s.crb_m > 0.0 {
            norm_sq += s
                .errors_m
                .iter()
                .map(|e| (e / s.crb_m).powi(2))
                .sum::<f64>();
            norm_n += s.errors_m.len();
        }
        expected += s.expected;
        detected += s.detected;
        out.false_fixes += s.false_fixes;
        out.invented += s.invented;
        out.silent += s.silent;
        out.checked_triples += s.checked_triples;
        out.false_triples += s.false_triples;
    }
    abs.sort_by(f64::total_cmp);
    out.fixes = abs.len();
    out.rmse_m = rms(&abs);
    if norm_n > 0 {
        out.rmse_over_crb = (norm_sq / norm_n as f64).sqrt();
    }
    if !abs.is_empty() {
        out.p95_m = p95_of_sorted(&abs);
        out.max_m = abs[abs.len() - 1];
    }
    out.detection = detected as f64 / expected.max(1) as f64;
    out
}

/// The p95 a class reaches against the p95 its bound allows, over the
/// fixes of its scenarios with a finite bound (the shaped pulses).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundP95 {
    /// Fixes of scenarios with a finite CRB.
    pub fixes: usize,
    /// Their measured 95th percentile of |error|, m.
    pub p95_m: f64,
    /// The 95th percentile of |error| an unbiased estimator at each
    /// scenario's bound would give them: the `x` with
    /// `(1/n)·Σᵢ 2·(1 − Φ(x/σᵢ)) = 0.05`, `σᵢ` the CRB of fix `i`'s
    /// scenario (a mixture of zero-mean Gaussians at the bound), m.
    pub p95_at_bound_m: f64,
}

/// [`BoundP95`] of `rows` (any subset); `None` without a finite bound.
pub fn p95_against_bound<'a>(
    rows: impl Iterator<Item = &'a (SweepScenario, ScenarioScore)>,
) -> Option<BoundP95> {
    let mut abs = Vec::new();
    // Each scenario's bound and its number of fixes: the mixture's weights.
    let mut bounds = Vec::new();
    for (_, s) in rows {
        if s.crb_m.is_finite() && s.crb_m > 0.0 && !s.errors_m.is_empty() {
            abs.extend(s.errors_m.iter().map(|e| e.abs()));
            bounds.push((s.crb_m, s.errors_m.len() as f64));
        }
    }
    if abs.is_empty() {
        return None;
    }
    abs.sort_by(f64::total_cmp);
    let n = abs.len() as f64;
    let tail = |x: f64| {
        bounds
            .iter()
            .map(|&(sd, k)| k * crate::ranging::crb::erfc(x / (sd * core::f64::consts::SQRT_2)))
            .sum::<f64>()
            / n
    };
    // The mixture's two-sided tail falls from 1 at 0; bisect for 0.05
    // between 0 and 3 of the largest σ (each tail is below 0.003 there).
    let (mut lo, mut hi) = (0.0, 3.0 * bounds.iter().map(|b| b.0).fold(0.0, f64::max));
    for _ in 0..100 {
        let mid = 0.5 * (lo + hi);
        if tail(mid) > 0.05 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    Some(BoundP95 {
        fixes: abs.len(),
        p95_m: p95_of_sorted(&abs),
        p95_at_bound_m: 0.5 * (lo + hi),
    })
}

/// Ranks scenarios worst first: false and invented fixes, then missed
/// channel-pings, then the largest error.
pub fn worst_first(rows: &mut [(SweepScenario, ScenarioScore)]) {
    rows.sort_by(|(_, a), (_, b)| {
        let key = |s: &ScenarioScore| (s.false_fixes + s.invented, s.expected - s.detected);
        key(b)
            .cmp(&key(a))
            .then(b.max_abs_m().total_cmp(&a.max_abs_m()))
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_p95_at_the_bound_is_the_gaussian_quantile() {
        // One bound: 1.96 σ. Two equal halves at σ and 3σ: the mixture's.
        let row = |crb_m: f64, n: usize| {
            let sc = SweepScenario::draw(1, 0);
            let s = ScenarioScore {
                errors_m: vec![0.0; n],
                fix_at: vec![(0, 0); n],
                expected: n,
                detected: n,
                crb_m,
                ..ScenarioScore::default()
            };
            (sc, s)
        };
        let one = [row(0.01, 100)];
        let b = p95_against_bound(one.iter()).unwrap();
        assert!((b.p95_at_bound_m / 0.01 - 1.959964).abs() < 1e-5, "{b:?}");
        let two = [row(0.01, 100), row(0.03, 100), row(f64::INFINITY, 50)];
        let b = p95_against_bound(two.iter()).unwrap();
        assert_eq!(b.fixes, 200);
        let tail = |x: f64| {
            0.5 * crate::ranging::crb::erfc(x / (0.01 * core::f64::consts::SQRT_2))
                + 0.5 * crate::ranging::crb::erfc(x / (0.03 * core::f64::consts::SQRT_2))
        };
        assert!((tail(b.p95_at_bound_m) - 0.05).abs() < 1e-9);
        assert!(p95_against_bound([row(f64::INFINITY, 5)].iter()).is_none());
    }

    #[test]
    fn draws_are_reproducible_valid_and_within_the_stated_ranges() {
        for i in 0..200 {
            let a = SweepScenario::draw(7, i);
            assert_eq!(a, SweepScenario::draw(7, i));
            assert_ne!(a.config.seed, SweepScenario::draw(8, i).config.seed);
            a.config.validate().unwrap();
            assert_eq!(a.class, CLASSES[(i % 5) as usize]);
            assert!(space::SAMPLE_RATES_HZ.contains(&a.config.sample_rate_hz));
            assert!((0.0..=2.0).contains(&a.speed_m_per_s));
            if let Some(k) = a.config.multipath.surface_coefficient {
                assert!((-1.0..=-0.8).contains(&k));
            }
            if let Some(b) = a.config.multipath.bottom {
                assert!((0.3..=0.7).contains(&b.coefficient));
                assert!(a.depth_m < b.water_depth_m);
            }
            match a.class {
                SweepClass::Overhead => assert!(a.horizontal_m <= 1.0),
                SweepClass::Clipped => assert!(a.int16 && (1.0..=4.0).contains(&a.peak_fs)),
                SweepClass::Harbour => {
                    assert!(a.config.ship.is_some() && a.config.shrimp.is_some())
                }
                _ => assert!(a.config.ship.is_none()),
            }
        }
    }

    #[test]
    fn summary_counts_and_percentiles() {
        let sc = SweepScenario::draw(1, 0);
        let s = |errors_m: Vec<f64>, crb_m| ScenarioScore {
            fix_at: vec![(0, 0); errors_m.len()],
            expected: errors_m.len() + 1,
            detected: errors_m.len(),
            false_fixes: errors_m
                .iter()
                .filter(|e: &&f64| e.abs() > FALSE_FIX_M)
                .count(),
            errors_m,
            silent: 3,
            crb_m,
            checked_triples: 2,
            false_triples: 1,
            ..ScenarioScore::default()
        };
        let rows = vec![
            (sc, s(vec![0.01, -0.02, 0.03], 0.01)),
            (sc, s(vec![-0.04, 0.9], f64::INFINITY)),
        ];
        let sum = summarize(rows.iter());
        assert_eq!(
            (sum.scenarios, sum.fixes, sum.false_fixes, sum.silent),
            (2, 5, 1, 6)
        );
        assert!((sum.detection - 5.0 / 7.0).abs() < 1e-12);
        assert_eq!((sum.checked_triples, sum.false_triples), (4, 2));
        assert_eq!(sum.max_m, 0.9);
        assert_eq!(sum.p95_m, 0.9);
        // Only the first scenario has a finite bound: RMS of 1, 2, 3.
        assert!((sum.rmse_over_crb - (14.0f64 / 3.0).sqrt()).abs() < 1e-12);
        let mut r = rows.clone();
        worst_first(&mut r);
        assert_eq!(r[0].1.false_fixes, 1);
    }
}
