//! The pipeline itself: audio, GNSS and depth in; one outcome per ping out.

use std::collections::VecDeque;
use std::fmt;

use crate::fix::{FixConfig, FixMode, FixSolver};
use crate::geo::{
    horizontal_from_slant, AccuracyModel, Attitude, BuoyState, ClockMap, GeoError,
    GeodeticPosition, Locator, PingGeolocator, UtcTime,
};
use crate::geometry::Hydrophone;
use crate::ranging::{PingRecord, RangingConfig, RangingCore, RangingError};

use super::clock::{EmissionGrid, SampleClock};
use super::history::{Interp, Lookup, Series};
use super::input::{DepthSample, GnssEpoch, HeadingSource, InputLimits};
use super::outcome::{BuoySample, FixMethod, MethodFix, NoFixReason, PingOutcome};

/// Receives the pipeline's outcomes, one per emitted ping, in ping order.
pub trait OutcomeSink {
    /// One ping's outcome.
    fn outcome(&mut self, outcome: &PingOutcome);
}

impl<F: FnMut(&PingOutcome)> OutcomeSink for F {
    fn outcome(&mut self, outcome: &PingOutcome) {
        self(outcome)
    }
}

/// Everything the pipeline needs, fixed for a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PipelineConfig {
    /// The ranging core's settings. `sample_rate_hz` is the NOMINAL rate
    /// (the file header's); `first_emission_s` and `interval_s` are replaced
    /// from `clock` and `grid`.
    pub ranging: RangingConfig,
    /// Sample index → UTC.
    pub clock: SampleClock,
    /// The emission grid.
    pub grid: EmissionGrid,
    /// Installation (antenna lever arm, hydrophones) and Earth model.
    pub locator: Locator,
    /// Error budget for the accuracy estimates (the GNSS part is replaced
    /// by the receiver's GST when it sends one).
    pub accuracy: AccuracyModel,
    /// The 3D solver's settings.
    pub fix: FixConfig,
    /// Maximum gaps and ages of the inputs.
    pub limits: InputLimits,
    /// δ of the paper's synchronization test, m: the `paper` fix is
    /// published only while the horizontal distance from A is at most δ.
    pub sync_radius_m: f64,
    /// Largest spread of the three channels' SNRs for a 3D fix, dB. The
    /// hydrophones are 0.6 m apart, so a point source at ≥ 2 m reaches them
    /// within 20·log10(2.6/2) = 2.3 dB of each other; each SNR estimate
    /// (40 samples) scatters by ≈ 1 dB (1σ) near 20 dB, so the difference of
    /// two by √2 dB; 2.3 + 3·√2 ≈ 6.5 dB. A wider spread means one channel's
    /// fit is distorted (its phase cannot be trusted).
    pub max_snr_spread_db: f64,
    /// Compute the paper's fix.
    pub paper: bool,
    /// Compute the 3D fix.
    pub fix3d: bool,
    /// Beacon number for `$PSIMSSB`.
    pub beacon_id: u8,
    /// Samples kept per input history (bounds memory; 1024 = 100 s of 10 Hz GNSS).
    pub history_capacity: usize,
    /// Pings waiting for their inputs at most (then the oldest is decided
    /// with what has arrived).
    pub max_pending: usize,
}

impl PipelineConfig {
    /// Defaults around a clock and a grid: the ranging core's defaults at
    /// the clock's nominal rate, the default installation and WGS84, δ =
    /// 0.05 m (the paper's 0.5 dm), both methods.
    pub fn new(clock: SampleClock, grid: EmissionGrid) -> Self {
        PipelineConfig {
            ranging: RangingConfig {
                sample_rate_hz: clock.nominal_rate_hz,
                interval_s: grid.interval_s,
                window_len_s: grid.interval_s,
                ..RangingConfig::default()
            },
            clock,
            grid,
            locator: Locator::default(),
            accuracy: AccuracyModel::default(),
            fix: FixConfig::default(),
            limits: InputLimits::default(),
            sync_radius_m: 0.05,
            max_snr_spread_db: 6.5,
            paper: true,
            fix3d: true,
            beacon_id: 1,
            history_capacity: 1024,
            max_pending: 64,
        }
    }
}

/// Why a pipeline could not be built.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PipelineError {
    /// The ranging core refused its configuration.
    Ranging(RangingError),
    /// A setting is out of its range.
    BadSetting {
        /// Which setting.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        expected: &'static str,
    },
    /// The capture starts before the emission grid's epoch.
    StartBeforeEpoch {
        /// UTC of sample 0.
        start_unix_s: f64,
        /// The grid's epoch.
        epoch_unix_s: f64,
    },
}

impl fmt::Display for PipelineError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PipelineError::Ranging(e) => write!(f, "ranging: {e}"),
            PipelineError::BadSetting {
                field,
                value,
                expected,
            } => write!(f, "{field} = {value}: must be {expected}"),
            PipelineError::StartBeforeEpoch {
                start_unix_s,
                epoch_unix_s,
            } => write!(
                f,
                "the capture starts at {start_unix_s:.3} (POSIX s), before the emission epoch {epoch_unix_s:.3}"
            ),
        }
    }
}

impl std::error::Error for PipelineError {}

/// Running counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct PipelineCounters {
    /// Pings decided.
    pub pings: u64,
    /// Pings with all three channels detected.
    pub detected: u64,
    /// Paper fixes published.
    pub paper_fixes: u64,
    /// 3D fixes published.
    pub fix3d_fixes: u64,
    /// Pings decided early because the queue was full.
    pub forced: u64,
    /// GNSS epochs refused (time not increasing, not finite).
    pub gnss_refused: u64,
    /// GNSS headings refused (source not accepted).
    pub heading_refused: u64,
    /// Depth samples refused.
    pub depth_refused: u64,
    /// Frames of audio gaps pushed as silence.
    pub gap_frames: u64,
}

/// Frames handed to the ranging core at once (≈ 51 ms at 40 kHz: a ping
/// is decided at most that long after its window is complete).
const CHUNK_FRAMES: usize = 2048;
/// Room kept in the queue for the records of one chunk.
const CHUNK_RECORDS: usize = 4;

/// The pipeline (see the module docs).
#[derive(Debug)]
pub struct Pipeline {
    config: PipelineConfig,
    core: RangingCore,
    solver: FixSolver,
    first_k: u64,
    pending: VecDeque<PingRecord>,
    /// [lat, lon, h_ellipsoidal, geoid separation, GST σ_h, quality].
    position: Series<6>,
    /// [heading_deg, source code].
    heading: Series<2>,
    depth: Series<1>,
    zeros: Vec<f32>,
    counters: PipelineCounters,
}

fn source_code(s: HeadingSource) -> f64 {
    match s {
        HeadingSource::True => 0.0,
        HeadingSource::Magnetic => 1.0,
        HeadingSource::Course => 2.0,
    }
}

fn source_of(code: f64) -> HeadingSource {
    if code < 0.5 {
        HeadingSource::True
    } else if code < 1.5 {
        HeadingSource::Magnetic
    } else {
        HeadingSource::Course
    }
}

fn some_finite(v: f64) -> Option<f64> {
    v.is_finite().then_some(v)
}

impl Pipeline {
    /// Validates the configuration and allocates everything the run needs.
    pub fn new(config: PipelineConfig) -> Result<Pipeline, PipelineError> {
        let bad = |field, value, expected| {
            Err(PipelineError::BadSetting {
                field,
                value,
                expected,
            })
        };
        let c = &config;
        if !(c.clock.start_unix_s.is_finite()) {
            return bad("clock start", c.clock.start_unix_s, "a finite UTC time");
        }
        if !(c.clock.rate_error_ppm.is_finite() && c.clock.rate_error_ppm.abs() < 10_000.0) {
            return bad(
                "clock rate error (ppm)",
                c.clock.rate_error_ppm,
                "finite, within ±10 000 ppm",
            );
        }
        if !(c.grid.interval_s.is_finite() && c.grid.interval_s > 0.0) {
            return bad("emission interval (s)", c.grid.interval_s, "positive");
        }
        if !c.grid.epoch_unix_s.is_finite() {
            return bad("emission epoch", c.grid.epoch_unix_s, "a finite UTC time");
        }
        if !(c.sync_radius_m.is_finite() && c.sync_radius_m >= 0.0) {
            return bad("sync radius (m)", c.sync_radius_m, "finite, >= 0");
        }
        let l = &c.limits;
        for (field, v) in [
            ("position max gap (s)", l.position_max_gap_s),
            ("position max age (s)", l.position_max_age_s),
            ("heading max gap (s)", l.heading_max_gap_s),
            ("heading max age (s)", l.heading_max_age_s),
            ("depth max gap (s)", l.depth_max_gap_s),
            ("depth max age (s)", l.depth_max_age_s),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return bad(field, v, "finite, >= 0");
            }
        }
        let start = UtcTime {
            unix_s: c.clock.start_unix_s,
        };
        let Some(first_k) = c.grid.first_at_or_after(start) else {
            return Err(PipelineError::StartBeforeEpoch {
                start_unix_s: c.clock.start_unix_s,
                epoch_unix_s: c.grid.epoch_unix_s,
            });
        };
        // The core runs on true seconds since sample 0: the actual rate.
        let first_emission_s = ((c.grid.epoch_unix_s - c.clock.start_unix_s)
            + first_k as f64 * c.grid.interval_s)
            .max(0.0);
        let ranging = RangingConfig {
            sample_rate_hz: c.clock.actual_rate_hz(),
            first_emission_s,
            interval_s: c.grid.interval_s,
            ..c.ranging
        };
        let core = RangingCore::new(ranging).map_err(PipelineError::Ranging)?;
        let cap = c.history_capacity.max(8);
        let max_pending = c.max_pending.max(CHUNK_RECORDS * 2);
        Ok(Pipeline {
            solver: FixSolver::new(c.fix),
            first_k,
            pending: VecDeque::with_capacity(max_pending),
            position: Series::new(
                cap,
                Interp::LatLonHeight,
                l.position_max_gap_s,
                l.position_max_age_s,
            ),
            heading: Series::new(
                cap,
                Interp::AngleDeg,
                l.heading_max_gap_s,
                l.heading_max_age_s,
            ),
            depth: Series::new(cap, Interp::Linear, l.depth_max_gap_s, l.depth_max_age_s),
            zeros: vec![0.0; CHUNK_FRAMES],
            counters: PipelineCounters::default(),
            config: PipelineConfig {
                ranging,
                max_pending,
                history_capacity: cap,
                ..config
            },
            core,
        })
    }

    /// The configuration in use (with the ranging core's derived fields).
    pub fn config(&self) -> &PipelineConfig {
        &self.config
    }

    /// Counts so far.
    pub fn counters(&self) -> PipelineCounters {
        let mut c = self.counters;
        c.gnss_refused += self.position.out_of_order;
        c.heading_refused += self.heading.out_of_order;
        c.depth_refused += self.depth.out_of_order;
        c
    }

    /// Grid index of the first emission the capture can hear.
    pub fn first_ping(&self) -> u64 {
        self.first_k
    }

    /// UTC of the next sample to be pushed (the audio's watermark).
    pub fn audio_time(&self) -> UtcTime {
        self.config
            .clock
            .utc_of_stream_s(self.core.frames_seen() as f64 / self.config.ranging.sample_rate_hz)
    }

    /// Interleaved 16-bit frames A,B,C,A,B,C… (any length; a partial frame
    /// is carried).
    pub fn push_interleaved_i16(&mut self, samples: &[i16], sink: &mut impl OutcomeSink) {
        for chunk in samples.chunks(CHUNK_FRAMES * 3) {
            self.make_room(sink);
            let pending = &mut self.pending;
            self.core
                .push_interleaved_i16(chunk, &mut |r| queue(pending, r));
            self.resolve(sink);
        }
    }

    /// Interleaved f32 frames (full scale ±1).
    pub fn push_interleaved_f32(&mut self, samples: &[f32], sink: &mut impl OutcomeSink) {
        for chunk in samples.chunks(CHUNK_FRAMES * 3) {
            self.make_room(sink);
            let pending = &mut self.pending;
            self.core
                .push_interleaved_f32(chunk, &mut |r| queue(pending, r));
            self.resolve(sink);
        }
    }

    /// Planar f32 channels A, B, C of equal length (extra samples of a
    /// longer slice are ignored).
    pub fn push_planar_f32(
        &mut self,
        a: &[f32],
        b: &[f32],
        c: &[f32],
        sink: &mut impl OutcomeSink,
    ) {
        let n = a.len().min(b.len()).min(c.len());
        let mut i = 0;
        while i < n {
            let j = (i + CHUNK_FRAMES).min(n);
            self.make_room(sink);
            let pending = &mut self.pending;
            let _ = self
                .core
                .push_planar_f32(&a[i..j], &b[i..j], &c[i..j], &mut |r| queue(pending, r));
            self.resolve(sink);
            i = j;
        }
    }

    /// `frames` of missing audio (an xrun, a dropped block): pushed as
    /// silence so the sample clock stays right; pings inside report not detected.
    pub fn push_gap_frames(&mut self, frames: u64, sink: &mut impl OutcomeSink) {
        let mut left = frames;
        self.counters.gap_frames += frames;
        let zeros = std::mem::take(&mut self.zeros);
        while left > 0 {
            let n = (left as usize).min(zeros.len());
            self.push_planar_f32(&zeros[..n], &zeros[..n], &zeros[..n], sink);
            left -= n as u64;
        }
        self.zeros = zeros;
    }

    /// One GNSS epoch (in time order). The position and the heading are
    /// kept separately: an epoch may carry either.
    pub fn push_gnss(&mut self, e: &GnssEpoch, sink: &mut impl OutcomeSink) {
        let t = e.time.unix_s;
        if let Some(p) = e.position {
            let nan = f64::NAN;
            self.position.push(
                t,
                [
                    p.lat_deg,
                    p.lon_deg,
                    p.alt_m,
                    e.geoid_separation_m.unwrap_or(nan),
                    e.horizontal_sigma_m.unwrap_or(nan),
                    f64::from(e.quality),
                ],
            );
        }
        if let Some(h) = e.heading_deg {
            let ok = match e.heading_source {
                HeadingSource::True => true,
                HeadingSource::Magnetic => self.config.limits.accept_magnetic_heading,
                HeadingSource::Course => self.config.limits.accept_course_heading,
            };
            if ok && h.is_finite() {
                self.heading
                    .push(t, [h.rem_euclid(360.0), source_code(e.heading_source)]);
            } else {
                self.counters.heading_refused += 1;
            }
        }
        self.resolve(sink);
    }

    /// One depth reading (in time order).
    pub fn push_depth(&mut self, d: DepthSample, sink: &mut impl OutcomeSink) {
        if d.depth_m.is_finite() {
            self.depth.push(d.time.unix_s, [d.depth_m]);
        } else {
            self.counters.depth_refused += 1;
        }
        self.resolve(sink);
    }

    /// The GNSS source has ended (no more epochs will come).
    pub fn end_gnss(&mut self, sink: &mut impl OutcomeSink) {
        self.position.end();
        self.heading.end();
        self.resolve(sink);
    }

    /// The depth source has ended.
    pub fn end_depth(&mut self, sink: &mut impl OutcomeSink) {
        self.depth.end();
        self.resolve(sink);
    }

    /// End of everything: every waiting ping is decided with what arrived.
    pub fn finish(&mut self, sink: &mut impl OutcomeSink) {
        self.position.end();
        self.heading.end();
        self.depth.end();
        self.resolve(sink);
        while let Some(r) = self.pending.pop_front() {
            self.decide(&r, sink);
        }
    }

    fn make_room(&mut self, sink: &mut impl OutcomeSink) {
        while self.pending.len() + CHUNK_RECORDS > self.config.max_pending {
            let Some(r) = self.pending.pop_front() else {
                break;
            };
            self.counters.forced += 1;
            self.decide(&r, sink);
        }
    }

    fn times_of(&self, r: &PingRecord) -> (UtcTime, UtcTime) {
        let emission = self.config.grid.emission(self.first_k + r.ping);
        let (mut sum, mut n) = (0.0, 0u32);
        for a in r.channels.iter().flatten() {
            sum += a.arrival_s;
            n += 1;
        }
        let rx_stream_s = if n > 0 {
            sum / f64::from(n)
        } else {
            r.emission_s + self.config.ranging.window_start_s + self.config.ranging.window_len_s
        };
        (emission, self.config.clock.utc_of_stream_s(rx_stream_s))
    }

    fn resolve(&mut self, sink: &mut impl OutcomeSink) {
        let now = self.audio_time().unix_s;
        while let Some(r) = self.pending.front().copied() {
            let (emission, reception) = self.times_of(&r);
            let ready = self.position.settled_for(reception.unix_s, now)
                && self.heading.settled_for(reception.unix_s, now)
                && self.depth.settled_for(emission.unix_s, now);
            if !ready {
                break;
            }
            self.pending.pop_front();
            self.decide(&r, sink);
        }
        // Keep what a ping still to come (or waiting) may need.
        let keep_from = match self.pending.front() {
            Some(r) => self.times_of(r).0.unix_s,
            None => now - 3.0 * self.config.grid.interval_s - self.config.ranging.window_len_s,
        };
        let margin = 1e-3;
        self.position.prune_before(keep_from - margin);
        self.heading.prune_before(keep_from - margin);
        self.depth.prune_before(keep_from - margin);
    }

    fn buoy_at(&self, t: f64) -> Result<BuoySample, NoFixReason> {
        let p = match self.position.at(t) {
            Lookup::Missing { nearest_s, gap_s } => {
                return Err(NoFixReason::NoGnss { nearest_s, gap_s })
            }
            l => l.value().unwrap_or([f64::NAN; 6]),
        };
        let h = match self.heading.at(t) {
            Lookup::Missing { nearest_s, .. } => {
                return Err(NoFixReason::StaleHeading { nearest_s })
            }
            l => l.value().unwrap_or([f64::NAN; 2]),
        };
        let antenna = GeodeticPosition::new(p[0], p[1], p[2]).map_err(NoFixReason::Geo)?;
        Ok(BuoySample {
            state: BuoyState {
                antenna,
                attitude: Attitude::level(h[0]),
            },
            geoid_separation_m: some_finite(p[3]),
            heading_source: source_of(h[1]),
            gnss_horizontal_sigma_m: some_finite(p[4]),
            quality: p[5].round().clamp(0.0, 255.0) as u8,
        })
    }

    fn depth_at(&self, t: f64) -> Result<f64, NoFixReason> {
        match self.depth.at(t) {
            Lookup::Missing { nearest_s, gap_s } => Err(NoFixReason::NoDepth { nearest_s, gap_s }),
            l => Ok(l.value().map_or(f64::NAN, |v| v[0])),
        }
    }

    fn decide(&mut self, r: &PingRecord, sink: &mut impl OutcomeSink) {
        let (emission, reception) = self.times_of(r);
        let k = self.first_k + r.ping;
        let buoy = self.buoy_at(reception.unix_s);
        let depth_m = self.depth_at(emission.unix_s);
        let missing =
            r.channels
                .iter()
                .enumerate()
                .fold(0u8, |m, (i, c)| if c.is_none() { m | 1 << i } else { m });
        let mut geo = PingGeolocator {
            locator: self.config.locator,
            clock: ClockMap {
                epoch_unix_s: self.config.grid.epoch_unix_s,
            },
            accuracy: self.config.accuracy,
            beacon_id: self.config.beacon_id,
        };
        if let Ok(b) = &buoy {
            if let Some(s) = b.gnss_horizontal_sigma_m {
                geo.accuracy.gnss_horizontal_sigma_m = s;
            }
        }
        let emission_s = k as f64 * self.config.grid.interval_s;
        let inputs = || -> Result<(BuoySample, f64), NoFixReason> { Ok((buoy?, depth_m?)) };
        let paper = if !self.config.paper {
            Err(NoFixReason::Disabled)
        } else if r.channels[0].is_none() {
            Err(NoFixReason::NotDetected {
                missing_channels: missing,
            })
        } else {
            inputs().and_then(|(b, d)| self.paper_fix(&geo, r, k, &b, d))
        };
        let fix3d = if !self.config.fix3d {
            Err(NoFixReason::Disabled)
        } else if missing != 0 {
            Err(NoFixReason::NotDetected {
                missing_channels: missing,
            })
        } else {
            inputs().and_then(|(b, d)| self.fix3d(&geo, r, k, emission_s, &b, d))
        };
        let outcome = PingOutcome {
            ping: k,
            emission,
            reception,
            record: *r,
            buoy,
            depth_m,
            paper,
            fix3d,
        };
        self.counters.pings += 1;
        self.counters.detected += u64::from(missing == 0);
        self.counters.paper_fixes += u64::from(outcome.paper.is_ok());
        self.counters.fix3d_fixes += u64::from(outcome.fix3d.is_ok());
        sink.outcome(&outcome);
    }

    /// Eq. (11)–(18), corrected, gated by the synchronization test
    /// √(ρ1² − (H − d_A)²) ≤ δ (eq. 7/9 of the paper, with the hydrophone depth).
    fn paper_fix(
        &self,
        geo: &PingGeolocator,
        r: &PingRecord,
        k: u64,
        b: &BuoySample,
        depth_m: f64,
    ) -> Result<MethodFix, NoFixReason> {
        let rho1 = r.channels[0].map_or(f64::NAN, |a| a.range_m);
        let inst = &self.config.locator.installation;
        let a_depth = b
            .state
            .attitude
            .hydrophone_ned_m(&inst.geometry, Hydrophone::A)[2];
        let vertical = depth_m - a_depth;
        let e = horizontal_from_slant(rho1, vertical, self.config.locator.range_depth_tolerance_m)
            .map_err(geo_reason)?;
        if e.distance_m > self.config.sync_radius_m {
            return Err(NoFixReason::NotSynchronized {
                horizontal_m: e.distance_m,
                radius_m: self.config.sync_radius_m,
            });
        }
        let mut record = *r;
        record.ping = k;
        record.emission_s = k as f64 * self.config.grid.interval_s;
        let fix = geo
            .fix_from_ping(&record, &b.state, depth_m, None, b.geoid_separation_m)
            .map_err(geo_reason)?
            .ok_or(NoFixReason::NotDetected {
                missing_channels: 1,
            })?;
        Ok(MethodFix {
            method: FixMethod::Paper,
            geo: fix,
            body_m: [0.0, inst.geometry.radius_m() + e.distance_m, -depth_m],
            ambiguity_ratio: None,
        })
    }

    fn fix3d(
        &self,
        geo: &PingGeolocator,
        r: &PingRecord,
        k: u64,
        emission_s: f64,
        b: &BuoySample,
        depth_m: f64,
    ) -> Result<MethodFix, NoFixReason> {
        let (lo, hi) =
            r.channels
                .iter()
                .flatten()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), a| {
                    let s = f64::from(a.snr_db);
                    (lo.min(s), hi.max(s))
                });
        if hi - lo > self.config.max_snr_spread_db {
            return Err(NoFixReason::InconsistentChannels {
                snr_spread_db: hi - lo,
            });
        }
        let fix = match self.solver.solve_record(r, depth_m, FixMode::CarrierPhase) {
            Ok(Some(f)) => f,
            Ok(None) => {
                return Err(NoFixReason::NotDetected {
                    missing_channels: 0,
                })
            }
            Err(crate::fix::FixError::DepthBeyondRange {
                vertical_m,
                range_m,
            }) => {
                return Err(NoFixReason::ClockMismatch {
                    range_m,
                    vertical_m,
                })
            }
            Err(e) => return Err(NoFixReason::Solver(e)),
        };
        if !fix.ambiguity_confident {
            return Err(NoFixReason::AmbiguousCycles {
                ratio: fix.ambiguity_ratio.unwrap_or(f64::NAN),
            });
        }
        let g = geo
            .fix_from_acoustic(k, emission_s, &b.state, &fix, depth_m, b.geoid_separation_m)
            .map_err(geo_reason)?;
        Ok(MethodFix {
            method: FixMethod::Fix3d,
            geo: g,
            body_m: fix.position_body_m,
            ambiguity_ratio: fix.ambiguity_ratio,
        })
    }
}

fn geo_reason(e: GeoError) -> NoFixReason {
    match e {
        GeoError::RangeShorterThanDepth {
            range_m,
            vertical_m,
            ..
        } => NoFixReason::ClockMismatch {
            range_m,
            vertical_m,
        },
        other => NoFixReason::Geo(other),
    }
}

fn queue(pending: &mut VecDeque<PingRecord>, r: &PingRecord) {
    // `make_room` keeps CHUNK_RECORDS free before every chunk, and a chunk
    // of CHUNK_FRAMES completes at most ⌈CHUNK_FRAMES / (fs·T)⌉ + 1 windows,
    // so this never reallocates for T ≥ 26 ms at 40 kHz.
    pending.push_back(*r);
}
