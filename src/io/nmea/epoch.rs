//! Turning a GNSS sentence stream into time-stamped buoy epochs.
//!
//! A receiver sends a burst of sentences per epoch (GGA, GST, HDT, VTG,
//! ZDA, …). [`EpochAssembler`] groups them:
//!
//! - **Timed** sentences (GGA, GNS, RMC, ZDA, GST) carry the epoch's UTC time
//!   of day; equal times (to 1 ms) belong to one epoch, a new time closes
//!   the open epoch and opens the next.
//! - **Untimed** sentences (HDT, THS, HDG, VTG) carry no time of their own:
//!   they belong to the epoch of the timed sentences around them. Between
//!   two epochs the order of the burst decides ([`UntimedOrder`]): by default
//!   (`Auto`) the untimed sentence types seen before the stream's first
//!   timed sentence lead their epoch (Hemisphere: HDT, GGA, VTG, ZDA), the
//!   others trail it (u-blox: GGA, …, HDT). Of several sentences of one
//!   type between two epochs (a 10 Hz HDT under a 1 Hz GGA), a leading
//!   type's last and a trailing type's first are used: the ones nearest to
//!   their epoch. An untimed sentence between two timed sentences of the
//!   same time is in that epoch whatever the order.
//! - **Date** from RMC or ZDA; an epoch without one takes the latest date
//!   with midnight rollover (a time of day more than 12 h before the date's
//!   own time of day is the next day). Epochs before the first date wait
//!   (at most [`MAX_UNDATED`]) and are dated when it arrives; without any
//!   date in the log, [`EpochConfig::fallback_date`] (e.g. the WAV's day).
//! - **Position** from GGA or GNS, with quality, satellites, HDOP, and the
//!   GST sigmas of the same epoch. Altitudes stay in the GGA's datum (MSL
//!   altitude and geoid separation as sent). Not a real fix, unless the
//!   config accepts it: GGA quality 0, 6 (estimated), 7 (manual), 8
//!   (simulator) (GNS modes N, E, M, S); an epoch whose RMC says V.
//! - **Heading**, by kind: true (HDT; THS with an accepted mode, by default
//!   only A autonomous), magnetic-corrected (HDG with its variation field:
//!   sensor + deviation + variation), course over ground (VTG, mode not N,
//!   or RMC status A; only when [`EpochConfig::course_fallback`] is on and
//!   the speed is high enough for the course to mean anything). The best
//!   kind still within its maximum age is reported. An empty HDT (or THS
//!   with mode V) ends the true heading.
//! - Position and heading are carried to later epochs only within their
//!   maximum age, each with its own time of validity.
//!
//! Streaming with bounded memory: one open epoch, the untimed sentences
//! since the last timed one (at most [`MAX_PENDING`]), at most
//! [`MAX_UNDATED`] epochs awaiting a date; the buffers are allocated at
//! construction.

use super::lines::{LineSplitter, Piece};
use super::read::{parse_sentence, Gga, Gst, Sentence};
use super::reader::{is_real_fix, NmeaCounters};
use crate::geo::time::{civil_from_days, days_from_civil};
use crate::geo::UtcTime;
use std::collections::VecDeque;

/// Epochs kept while waiting for the first date (at 10 Hz, 25 s of log).
pub const MAX_UNDATED: usize = 256;

/// Untimed sentences kept between two timed ones (a burst has a handful).
pub const MAX_PENDING: usize = 32;

/// Two times of day within this are the same epoch, s (NMEA times carry
/// at most 3 decimals: half of their last digit).
const SAME_EPOCH_S: f64 = 0.0005;

const KNOT_M_S: f64 = 1852.0 / 3600.0;

/// Where untimed sentences between two epochs belong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UntimedOrder {
    /// Learned from the stream's start (see the module doc).
    Auto,
    /// To the epoch before (the burst starts with a timed sentence).
    Previous,
    /// To the epoch after (the burst starts with them).
    Next,
}

/// A set of one-letter mode indicators (A–Z).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ModeSet(u32);

impl ModeSet {
    /// The set of the given letters (others ignored).
    pub fn of(letters: &[u8]) -> Self {
        ModeSet(
            letters
                .iter()
                .filter(|c| c.is_ascii_uppercase())
                .fold(0, |m, c| m | 1 << (c - b'A')),
        )
    }

    /// Whether `c` is in the set.
    pub fn contains(&self, c: u8) -> bool {
        c.is_ascii_uppercase() && self.0 & (1 << (c - b'A')) != 0
    }
}

/// What the assembler accepts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpochConfig {
    /// Accept GGA quality 6 / GNS mode E (estimated, dead reckoning).
    pub accept_estimated: bool,
    /// Accept GGA quality 7 / GNS mode M (manual input).
    pub accept_manual: bool,
    /// Accept GGA quality 8 / GNS mode S (simulator).
    pub accept_simulated: bool,
    /// Keep an epoch's position although its RMC says V (void).
    pub accept_void_rmc: bool,
    /// Use VTG course and speed although its mode says N (not valid).
    pub accept_invalid_vtg: bool,
    /// THS modes taken as a true heading (default: only A, autonomous).
    pub ths_modes: ModeSet,
    /// Use HDG (magnetic sensor + deviation + variation) as a heading,
    /// flagged [`HeadingKind::MagneticCorrected`].
    pub magnetic_heading: bool,
    /// Use the course over ground as a last-resort heading, flagged
    /// [`HeadingKind::CourseOverGround`] (a drifting buoy's course says
    /// nothing of its bow: off by default).
    pub course_fallback: bool,
    /// Lowest speed over ground for the course fallback, m/s. Default 0.5:
    /// a GNSS Doppler velocity of σ ≈ 0.05 m/s per axis gives a course σ of
    /// about σ_v / v = 0.1 rad ≈ 6° at 0.5 m/s, and worse below.
    pub course_min_speed_m_s: f64,
    /// Maximum age of a position carried to later epochs, s. Default 1.0:
    /// interpolating between fixes Δt apart under an unknown acceleration
    /// a errs by up to a·Δt²/8; a buoy in waves (a ≤ 0.5 m/s²) stays within
    /// 5 cm, the tracking budget, for Δt ≤ √(8·0.05/0.5) ≈ 0.9 s, i.e. one
    /// 1 Hz epoch.
    pub position_max_age_s: f64,
    /// Maximum age of a heading, s. Default 1.0: the same a·Δt²/8 bound
    /// with a yaw acceleration of ≤ 8°/s² keeps the heading within 1°.
    pub heading_max_age_s: f64,
    /// Where untimed sentences between epochs belong.
    pub untimed_order: UntimedOrder,
    /// Date for a log that never gives one (RMC or ZDA), e.g. the capture's day.
    pub fallback_date: Option<(i64, u32, u32)>,
}

impl Default for EpochConfig {
    fn default() -> Self {
        EpochConfig {
            accept_estimated: false,
            accept_manual: false,
            accept_simulated: false,
            accept_void_rmc: false,
            accept_invalid_vtg: false,
            ths_modes: ModeSet::of(b"A"),
            magnetic_heading: true,
            course_fallback: false,
            course_min_speed_m_s: 0.5,
            position_max_age_s: 1.0,
            heading_max_age_s: 1.0,
            untimed_order: UntimedOrder::Auto,
            fallback_date: None,
        }
    }
}

/// The position's 1σ errors from the epoch's GST.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct PositionSigma {
    /// Latitude 1σ, m.
    pub lat_m: Option<f64>,
    /// Longitude 1σ, m.
    pub lon_m: Option<f64>,
    /// Altitude 1σ, m.
    pub alt_m: Option<f64>,
    /// Error ellipse semi-major axis 1σ, m.
    pub semi_major_m: Option<f64>,
    /// Error ellipse semi-minor axis 1σ, m.
    pub semi_minor_m: Option<f64>,
    /// Orientation of the semi-major axis, degrees from true north.
    pub orientation_deg: Option<f64>,
}

/// The antenna's position at one epoch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Position {
    /// Time of validity (the epoch of the GGA/GNS).
    pub time: UtcTime,
    /// Latitude, degrees.
    pub lat_deg: f64,
    /// Longitude, degrees.
    pub lon_deg: f64,
    /// Altitude above the geoid (the GGA's datum), m.
    pub alt_msl_m: Option<f64>,
    /// Geoid separation N as sent, m.
    pub geoid_separation_m: Option<f64>,
    /// GGA quality digit (GNS modes mapped as in [`Gns::quality`](super::Gns::quality)).
    pub quality: u8,
    /// Satellites in use.
    pub satellites: Option<u32>,
    /// HDOP.
    pub hdop: Option<f64>,
    /// The GST sigmas of the same epoch.
    pub sigma: Option<PositionSigma>,
}

impl Position {
    /// Ellipsoidal height h = H_msl + N, m, when both are known.
    pub fn ellipsoidal_height_m(&self) -> Option<f64> {
        Some(self.alt_msl_m? + self.geoid_separation_m?)
    }
}

/// What a heading is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeadingKind {
    /// True heading of the bow (HDT, THS).
    True,
    /// Magnetic heading corrected by the variation sent with it (HDG).
    MagneticCorrected,
    /// Course over ground (VTG/RMC): the fallback, not the bow.
    CourseOverGround,
}

/// Which sentence gave a heading.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum HeadingSource {
    /// `$--HDT`.
    Hdt,
    /// `$--THS`.
    Ths,
    /// `$--HDG`.
    Hdg,
    /// `$--VTG`.
    Vtg,
    /// `$--RMC`.
    Rmc,
}

/// A heading with its time of validity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heading {
    /// Time of validity (the epoch it arrived in).
    pub time: UtcTime,
    /// Degrees clockwise from true north, [0, 360).
    pub deg: f64,
    /// True, magnetic-corrected or course.
    pub kind: HeadingKind,
    /// The sentence.
    pub source: HeadingSource,
}

/// Speed and course over ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Velocity {
    /// Speed over ground, m/s.
    pub sog_m_s: f64,
    /// Course over ground, degrees true, when sent.
    pub cog_deg: Option<f64>,
}

/// One buoy epoch.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuoyEpoch {
    /// UTC time of the epoch.
    pub time: UtcTime,
    /// The latest real fix within its maximum age (its own time may be earlier).
    pub position: Option<Position>,
    /// The best heading within its maximum age.
    pub heading: Option<Heading>,
    /// Speed and course sent in this epoch.
    pub velocity: Option<Velocity>,
}

/// What the assembler has seen, beyond the sentence counters.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct EpochCounters {
    /// Sentences and lines (checksum errors, garbage, …).
    pub nmea: NmeaCounters,
    /// Epochs handed out.
    pub epochs: u64,
    /// Epochs dropped for want of a date.
    pub undated_dropped: u64,
    /// Positions refused: quality 0/6/7/8 (as configured) or RMC V.
    pub not_fixes: u64,
    /// Headings refused: THS mode not accepted, HDG without variation.
    pub headings_refused: u64,
    /// VTG with mode N, not used.
    pub vtg_not_valid: u64,
}

/// The heading evidence of one epoch.
#[derive(Clone, Copy, Debug, Default)]
struct HeadingObs {
    /// `Some(None)` = the true heading was ended (empty HDT, THS V).
    true_deg: Option<Option<(f64, HeadingSource)>>,
    magnetic_deg: Option<f64>,
}

/// An epoch being assembled (time of day, not yet dated).
#[derive(Clone, Copy, Debug)]
struct Open {
    tod_s: f64,
    date: Option<(i64, u32, u32)>,
    fix: Option<Gga>,
    gst: Option<Gst>,
    rmc_void: bool,
    heading: HeadingObs,
    velocity: Option<(Velocity, HeadingSource)>,
}

impl Open {
    fn new(tod_s: f64) -> Self {
        Open {
            tod_s,
            date: None,
            fix: None,
            gst: None,
            rmc_void: false,
            heading: HeadingObs::default(),
            velocity: None,
        }
    }
}

/// Which untimed sentence type (for the learned order).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Untimed {
    Hdt,
    Ths,
    Hdg,
    Vtg,
}

/// Streams sentences into [`BuoyEpoch`]s; never fails on bad input.
#[derive(Clone, Debug)]
pub struct EpochAssembler {
    config: EpochConfig,
    counters: EpochCounters,
    splitter: LineSplitter,
    open: Option<Open>,
    pending: Vec<Sentence>,
    /// Untimed types that lead their epoch (learned or configured), bit per type.
    leaders: u8,
    seen_timed: bool,
    /// The latest date and the time of day it belongs to.
    date_ref: Option<((i64, u32, u32), f64)>,
    undated: VecDeque<Open>,
    position: Option<Position>,
    true_heading: Option<Heading>,
    magnetic_heading: Option<Heading>,
    course: Option<Heading>,
}

fn untimed_kind(s: &Sentence) -> Option<Untimed> {
    match s {
        Sentence::Hdt(_) => Some(Untimed::Hdt),
        Sentence::Ths(_) => Some(Untimed::Ths),
        Sentence::Hdg(_) => Some(Untimed::Hdg),
        Sentence::Vtg(_) => Some(Untimed::Vtg),
        _ => None,
    }
}

/// An empty HDT, or a THS without heading or with mode V.
fn ends_heading(s: &Sentence) -> bool {
    match s {
        Sentence::Hdt(h) => h.heading_deg.is_none(),
        Sentence::Ths(t) => t.heading_deg.is_none() || t.mode == Some(b'V'),
        _ => false,
    }
}

fn bit(k: Untimed) -> u8 {
    1 << (k as u8)
}

fn add_days(date: (i64, u32, u32), days: i64) -> (i64, u32, u32) {
    civil_from_days(days_from_civil(date.0, date.1, date.2) + days)
}

impl EpochAssembler {
    /// An assembler with `config`; allocates its bounded buffers now.
    pub fn new(config: EpochConfig) -> Self {
        let leaders = match config.untimed_order {
            UntimedOrder::Next => 0xff,
            _ => 0,
        };
        EpochAssembler {
            config,
            counters: EpochCounters::default(),
            splitter: LineSplitter::new(),
            open: None,
            pending: Vec::with_capacity(MAX_PENDING),
            leaders,
            seen_timed: false,
            date_ref: None,
            undated: VecDeque::with_capacity(MAX_UNDATED),
            position: None,
            true_heading: None,
            magnetic_heading: None,
            course: None,
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> EpochCounters {
        self.counters
    }

    /// The configuration.
    pub fn config(&self) -> &EpochConfig {
        &self.config
    }

    /// Feeds raw bytes in any chunking; `sink` gets each finished epoch.
    pub fn push_bytes(&mut self, bytes: &[u8], sink: &mut impl FnMut(&BuoyEpoch)) {
        let mut splitter = core::mem::take(&mut self.splitter);
        splitter.push(bytes, &mut |p| self.piece(p, sink));
        self.splitter = splitter;
    }

    /// Feeds one text line (same result as its bytes and a newline).
    pub fn push_line(&mut self, line: &str, sink: &mut impl FnMut(&BuoyEpoch)) {
        let mut splitter = core::mem::take(&mut self.splitter);
        splitter.push_line(line, &mut |p| self.piece(p, sink));
        self.splitter = splitter;
    }

    /// Ends the stream: the open epoch (and any still waiting for a date,
    /// dated with [`EpochConfig::fallback_date`] if there is one) goes out.
    pub fn finish(&mut self, sink: &mut impl FnMut(&BuoyEpoch)) {
        let mut splitter = core::mem::take(&mut self.splitter);
        splitter.finish(&mut |p| self.piece(p, sink));
        self.splitter = splitter;
        let pending = core::mem::take(&mut self.pending);
        if let Some(mut open) = self.open.take() {
            // Leading sentences after the last epoch lead an epoch the log
            // does not have: only the trailing ones count.
            let mut after = Open::new(open.tod_s);
            self.distribute(Some(&mut open), &mut after, &pending);
            self.close(open, sink);
        }
        self.pending = pending;
        self.pending.clear();
        if self.date_ref.is_none() {
            if let Some(d) = self.config.fallback_date {
                if let Some(first) = self.undated.front() {
                    self.date_ref = Some((d, first.tod_s));
                }
                self.drain_undated(sink);
            }
        }
        self.counters.undated_dropped += self.undated.len() as u64;
        self.undated.clear();
    }

    fn piece(&mut self, p: Piece<'_>, sink: &mut impl FnMut(&BuoyEpoch)) {
        self.counters.nmea.count_piece(&p);
        let Piece::Sentence(line) = p else { return };
        match parse_sentence(line) {
            Ok((_, s)) => {
                self.counters.nmea.ok += 1;
                self.sentence(s, sink);
            }
            Err(e) => self.counters.nmea.count_error(e),
        }
    }

    /// One parsed sentence.
    pub fn sentence(&mut self, s: Sentence, sink: &mut impl FnMut(&BuoyEpoch)) {
        let tod = match &s {
            Sentence::Gga(g) => g.time_s,
            Sentence::Gns(g) => g.time_s,
            Sentence::Rmc(r) => r.time_s,
            Sentence::Zda(z) => z.time_s,
            Sentence::Gst(g) => g.time_s,
            Sentence::Hdt(_) | Sentence::Ths(_) | Sentence::Hdg(_) | Sentence::Vtg(_) => {
                if self.pending.len() < MAX_PENDING {
                    self.pending.push(s);
                } else if let Some(mut open) = self.open.take() {
                    self.apply_untimed(&mut open, &s);
                    self.open = Some(open);
                }
                return;
            }
            Sentence::Ssb(_) => return,
        };
        // A timed sentence without its time cannot be placed.
        let Some(tod) = tod else { return };
        if !self.seen_timed {
            self.seen_timed = true;
            if self.config.untimed_order == UntimedOrder::Auto {
                for p in &self.pending {
                    if let Some(k) = untimed_kind(p) {
                        self.leaders |= bit(k);
                    }
                }
            }
        }
        let pending = core::mem::take(&mut self.pending);
        let mut next_pending = pending;
        match self.open.take() {
            Some(mut open) if (open.tod_s - tod).abs() <= SAME_EPOCH_S => {
                for p in &next_pending {
                    self.apply_untimed(&mut open, p);
                }
                self.apply_timed(&mut open, &s);
                self.open = Some(open);
            }
            previous => {
                let mut new = Open::new(tod);
                if let Some(mut old) = previous {
                    self.distribute(Some(&mut old), &mut new, &next_pending);
                    self.close(old, sink);
                } else {
                    for p in &next_pending {
                        self.apply_untimed(&mut new, p);
                    }
                }
                self.apply_timed(&mut new, &s);
                self.open = Some(new);
            }
        }
        next_pending.clear();
        self.pending = next_pending;
    }

    /// Untimed sentences between two epochs: leading types go to `new`
    /// (the last one, the nearest to it, wins); trailing types to `old`,
    /// only their first one (the nearest to it). A later end of heading
    /// (empty HDT) of a trailing type belongs to `new`. This keeps a 10 Hz
    /// HDT under a 1 Hz GGA within one HDT interval of its epoch.
    fn distribute(&mut self, mut old: Option<&mut Open>, new: &mut Open, pending: &[Sentence]) {
        let mut given_old = 0u8;
        for p in pending {
            let Some(k) = untimed_kind(p) else { continue };
            if self.leaders & bit(k) != 0 {
                self.apply_untimed(new, p);
            } else if given_old & bit(k) == 0 {
                given_old |= bit(k);
                match old.as_deref_mut() {
                    Some(o) => self.apply_untimed(o, p),
                    None => self.apply_untimed(new, p),
                }
            } else if ends_heading(p) {
                self.apply_untimed(new, p);
            }
        }
    }

    fn accept_quality(&self, q: u8) -> bool {
        is_real_fix(q)
            || (q == 6 && self.config.accept_estimated)
            || (q == 7 && self.config.accept_manual)
            || (q == 8 && self.config.accept_simulated)
    }

    fn apply_timed(&mut self, open: &mut Open, s: &Sentence) {
        match s {
            Sentence::Gga(g) => {
                open.fix = Some(*g);
            }
            Sentence::Gns(g) => {
                open.fix = Some(Gga {
                    time_s: g.time_s,
                    lat_deg: g.lat_deg,
                    lon_deg: g.lon_deg,
                    quality: g.quality(),
                    satellites: g.satellites,
                    hdop: g.hdop,
                    alt_msl_m: g.alt_msl_m,
                    geoid_separation_m: g.geoid_separation_m,
                    dgps_age_s: None,
                });
            }
            Sentence::Rmc(r) => {
                if r.date.is_some() {
                    open.date = r.date;
                }
                if !r.valid {
                    open.rmc_void = true;
                } else if let Some(k) = r.sog_knots {
                    open.velocity.get_or_insert((
                        Velocity {
                            sog_m_s: k * KNOT_M_S,
                            cog_deg: r.cog_deg,
                        },
                        HeadingSource::Rmc,
                    ));
                }
            }
            Sentence::Zda(z) if z.date.is_some() => open.date = z.date,
            Sentence::Gst(g) => open.gst = Some(*g),
            _ => {}
        }
    }

    fn apply_untimed(&mut self, open: &mut Open, s: &Sentence) {
        match s {
            Sentence::Hdt(h) => {
                open.heading.true_deg = Some(h.heading_deg.map(|d| (d, HeadingSource::Hdt)));
            }
            Sentence::Ths(t) => match (t.heading_deg, t.mode) {
                (_, Some(b'V')) | (None, _) => open.heading.true_deg = Some(None),
                (Some(d), Some(m)) if self.config.ths_modes.contains(m) => {
                    open.heading.true_deg = Some(Some((d, HeadingSource::Ths)));
                }
                _ => self.counters.headings_refused += 1,
            },
            Sentence::Hdg(h) => match h.true_heading_deg() {
                Some(d) if self.config.magnetic_heading => open.heading.magnetic_deg = Some(d),
                _ => self.counters.headings_refused += 1,
            },
            Sentence::Vtg(v) => {
                if v.mode == Some(b'N') && !self.config.accept_invalid_vtg {
                    self.counters.vtg_not_valid += 1;
                    return;
                }
                let sog = v
                    .sog_knots
                    .map(|k| k * KNOT_M_S)
                    .or(v.sog_kmh.map(|k| k / 3.6));
                if let Some(sog_m_s) = sog {
                    // VTG is the velocity sentence: it wins over RMC's.
                    open.velocity = Some((
                        Velocity {
                            sog_m_s,
                            cog_deg: v.cog_true_deg,
                        },
                        HeadingSource::Vtg,
                    ));
                }
            }
            _ => {}
        }
    }

    /// A closed epoch: dated now, or queued until a date arrives.
    fn close(&mut self, open: Open, sink: &mut impl FnMut(&BuoyEpoch)) {
        if let Some(d) = open.date {
            self.date_ref = Some((d, open.tod_s));
        }
        if self.date_ref.is_none() {
            if let Some(d) = self.config.fallback_date {
                self.date_ref = Some((d, open.tod_s));
            }
        }
        if self.date_ref.is_none() {
            if self.undated.len() == MAX_UNDATED {
                self.undated.pop_front();
                self.counters.undated_dropped += 1;
            }
            self.undated.push_back(open);
            return;
        }
        if !self.undated.is_empty() {
            // The first date dates the waiting epochs, going backwards.
            self.backdate();
            self.drain_undated(sink);
        }
        self.finalize(open, sink);
    }

    /// Re-anchors the date reference at the first waiting epoch.
    fn backdate(&mut self) {
        let Some((mut date, mut tod)) = self.date_ref else {
            return;
        };
        for e in self.undated.iter().rev() {
            if e.tod_s > tod + 43_200.0 {
                date = add_days(date, -1);
            }
            tod = e.tod_s;
        }
        self.date_ref = Some((date, tod));
    }

    fn drain_undated(&mut self, sink: &mut impl FnMut(&BuoyEpoch)) {
        while let Some(e) = self.undated.pop_front() {
            self.finalize(e, sink);
        }
    }

    /// The UTC time of an epoch's time of day, with midnight rollover.
    fn date_epoch(&mut self, open: &Open) -> Option<UtcTime> {
        let (mut date, ref_tod) = match open.date {
            Some(d) => (d, open.tod_s),
            None => self.date_ref?,
        };
        if open.date.is_none() {
            if open.tod_s < ref_tod - 43_200.0 {
                date = add_days(date, 1);
            } else if open.tod_s > ref_tod + 43_200.0 {
                date = add_days(date, -1);
            }
        }
        self.date_ref = Some((date, open.tod_s));
        Some(UtcTime::from_date_and_seconds(
            date.0, date.1, date.2, open.tod_s,
        ))
    }

    fn finalize(&mut self, open: Open, sink: &mut impl FnMut(&BuoyEpoch)) {
        let Some(time) = self.date_epoch(&open) else {
            self.counters.undated_dropped += 1;
            return;
        };
        if let Some(g) = open.fix {
            let real =
                self.accept_quality(g.quality) && (!open.rmc_void || self.config.accept_void_rmc);
            match (real, g.lat_deg, g.lon_deg) {
                (true, Some(lat_deg), Some(lon_deg)) => {
                    let sigma = open.gst.map(|s| PositionSigma {
                        lat_m: s.lat_sigma_m,
                        lon_m: s.lon_sigma_m,
                        alt_m: s.alt_sigma_m,
                        semi_major_m: s.semi_major_m,
                        semi_minor_m: s.semi_minor_m,
                        orientation_deg: s.orientation_deg,
                    });
                    self.position = Some(Position {
                        time,
                        lat_deg,
                        lon_deg,
                        alt_msl_m: g.alt_msl_m,
                        geoid_separation_m: g.geoid_separation_m,
                        quality: g.quality,
                        satellites: g.satellites,
                        hdop: g.hdop,
                        sigma,
                    });
                }
                _ => self.counters.not_fixes += 1,
            }
        }
        match open.heading.true_deg {
            Some(Some((deg, source))) => {
                self.true_heading = Some(Heading {
                    time,
                    deg: deg.rem_euclid(360.0),
                    kind: HeadingKind::True,
                    source,
                })
            }
            Some(None) => self.true_heading = None,
            None => {}
        }
        if let Some(deg) = open.heading.magnetic_deg {
            self.magnetic_heading = Some(Heading {
                time,
                deg,
                kind: HeadingKind::MagneticCorrected,
                source: HeadingSource::Hdg,
            });
        }
        let velocity = open.velocity.map(|(v, _)| v);
        if let Some((v, source)) = open.velocity {
            if let Some(cog) = v.cog_deg {
                if self.config.course_fallback && v.sog_m_s >= self.config.course_min_speed_m_s {
                    self.course = Some(Heading {
                        time,
                        deg: cog.rem_euclid(360.0),
                        kind: HeadingKind::CourseOverGround,
                        source,
                    });
                }
            }
        }
        let fresh =
            |h: &Option<Heading>, max: f64| h.filter(|h| time.unix_s - h.time.unix_s <= max);
        let max_h = self.config.heading_max_age_s;
        let heading = fresh(&self.true_heading, max_h)
            .or(fresh(&self.magnetic_heading, max_h))
            .or(fresh(&self.course, max_h));
        let position = self
            .position
            .filter(|p| time.unix_s - p.time.unix_s <= self.config.position_max_age_s);
        self.counters.epochs += 1;
        sink(&BuoyEpoch {
            time,
            position,
            heading,
            velocity,
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::io::nmea::checksum;

    fn line(body: &str) -> String {
        format!("${body}*{:02X}", checksum(body.as_bytes()))
    }

    fn run(lines: &[&str], config: EpochConfig) -> (Vec<BuoyEpoch>, EpochCounters) {
        let mut a = EpochAssembler::new(config);
        let mut out = Vec::new();
        for l in lines {
            a.push_line(&line(l), &mut |e| out.push(*e));
        }
        a.finish(&mut |e| out.push(*e));
        (out, a.counters())
    }

    #[test]
    fn midnight_rollover_without_a_new_date() {
        let (e, _) = run(
            &[
                "GPZDA,235959.50,14,03,2026,00,00",
                "GPGGA,235959.50,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
                "GPGGA,000000.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
            ],
            EpochConfig::default(),
        );
        assert_eq!(e.len(), 2);
        let p = e[1].time.parts();
        assert_eq!((p.year, p.month, p.day, p.hour), (2026, 3, 15, 0));
        assert!((e[1].time.unix_s - e[0].time.unix_s - 0.5).abs() < 1e-6);
    }

    #[test]
    fn epochs_before_the_first_date_are_dated_backwards_across_midnight() {
        let (e, c) = run(
            &[
                "GPGGA,235959.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
                "GPGGA,000000.00,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,",
                "GPZDA,000001.00,15,03,2026,00,00",
            ],
            EpochConfig::default(),
        );
        assert_eq!(c.undated_dropped, 0);
        assert_eq!(e.len(), 3);
        let d: Vec<_> = e.iter().map(|e| e.time.parts().day).collect();
        assert_eq!(d, [14, 15, 15]);
    }

    #[test]
    fn mode_set() {
        let m = ModeSet::of(b"AD");
        assert!(m.contains(b'A') && m.contains(b'D') && !m.contains(b'E') && !m.contains(b'1'));
    }
}
