//! A stateful reader of the buoy's GNSS stream: counts bad sentences, keeps
//! the latest position, heading and velocity.

use super::lines::{LineSplitter, Piece};
use super::read::{parse_sentence, Gga, NmeaError, Sentence};
use crate::geo::ellipsoid::Ellipsoid;
use crate::geo::geodesic::direct;
use crate::geo::{Attitude, BuoyState, GeoError, GeodeticPosition, UtcTime};

pub use super::lines::MAX_SENTENCE_LEN;

/// What the reader has seen.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct NmeaCounters {
    /// Sentences parsed and used.
    pub ok: u64,
    /// Rejected for a checksum mismatch.
    pub checksum_errors: u64,
    /// Rejected for format: no `$`, no/garbled checksum, non-ASCII, bad field.
    pub malformed: u64,
    /// Valid sentences of types this reader does not use (GSV, GSA, …).
    pub unsupported: u64,
    /// Non-proprietary sentences longer than [`MAX_SENTENCE_LEN`].
    pub too_long: u64,
    /// Lines with bytes outside any sentence (comments, binary, text).
    pub garbage: u64,
    /// Proprietary sentences (`$P…`) longer than [`MAX_SENTENCE_LEN`]:
    /// vendors' status dumps, skipped, not bad.
    pub skipped_proprietary: u64,
}

impl NmeaCounters {
    /// All rejected sentences and lines (checksum + malformed + too long + garbage).
    pub fn bad(&self) -> u64 {
        self.checksum_errors + self.malformed + self.too_long + self.garbage
    }

    /// Counts a piece the splitter rejected, or a sentence parse error.
    pub(crate) fn count_piece(&mut self, p: &Piece<'_>) {
        match p {
            Piece::Sentence(_) => {}
            Piece::TooLong { proprietary: true } => self.skipped_proprietary += 1,
            Piece::TooLong { proprietary: false } => self.too_long += 1,
            Piece::NotAscii => self.malformed += 1,
            Piece::Garbage => self.garbage += 1,
        }
    }

    /// Counts why a sentence was rejected.
    pub(crate) fn count_error(&mut self, e: NmeaError) {
        match e {
            NmeaError::ChecksumMismatch { .. } => self.checksum_errors += 1,
            NmeaError::Unsupported { .. } => self.unsupported += 1,
            NmeaError::TooLong { .. } => self.too_long += 1,
            _ => self.malformed += 1,
        }
    }
}

/// The buoy's latest GNSS state.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GnssFix {
    /// UTC time of the GGA fix, seconds since midnight.
    pub time_s: Option<f64>,
    /// UTC date from the latest RMC.
    pub date: Option<(i64, u32, u32)>,
    /// Antenna latitude, degrees.
    pub lat_deg: f64,
    /// Antenna longitude, degrees.
    pub lon_deg: f64,
    /// Antenna altitude above the geoid, m.
    pub alt_msl_m: Option<f64>,
    /// Geoid separation, m.
    pub geoid_separation_m: Option<f64>,
    /// GGA fix quality (1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, …).
    pub quality: u8,
    /// HDOP.
    pub hdop: Option<f64>,
    /// True heading from the latest HDT, degrees (course over ground is NOT
    /// used as heading: a drifting buoy's course says nothing of its bow).
    pub heading_deg: Option<f64>,
    /// Speed over ground from the latest RMC/VTG, m/s.
    pub sog_m_s: Option<f64>,
    /// Course over ground from the latest RMC/VTG, degrees true.
    pub cog_deg: Option<f64>,
}

impl GnssFix {
    /// Ellipsoidal height h = H_msl + N, m, when both are known.
    pub fn ellipsoidal_height_m(&self) -> Option<f64> {
        Some(self.alt_msl_m? + self.geoid_separation_m?)
    }

    /// The antenna position with the ellipsoidal height (falls back to the
    /// MSL altitude when no geoid separation was sent: then the result is
    /// above the geoid, and so is every UUV altitude derived from it).
    pub fn antenna_position(&self) -> Result<GeodeticPosition, GeoError> {
        let h = self
            .ellipsoidal_height_m()
            .or(self.alt_msl_m)
            .unwrap_or(0.0);
        GeodeticPosition::new(self.lat_deg, self.lon_deg, h)
    }

    /// The buoy state at `time_of_validity` (a ping's emission): the antenna
    /// position dead-reckoned from the GGA time along the course over ground
    /// at the speed over ground (a buoy at 1 m/s moves 10 cm in the 0.1 s
    /// between a GNSS epoch and a ping), level attitude with the HDT heading.
    /// Errors: no heading, no GGA time, or more than `max_age_s` between the
    /// fix and the time of validity. Without a date (no RMC yet) the time of
    /// day is compared modulo 24 h.
    pub fn buoy_state_at(
        &self,
        time_of_validity: UtcTime,
        max_age_s: f64,
    ) -> Result<BuoyState, GeoError> {
        let heading = self.heading_deg.ok_or(GeoError::Missing {
            field: "heading (HDT)",
        })?;
        let fix_sod = self.time_s.ok_or(GeoError::Missing { field: "GGA time" })?;
        let dt = match self.utc() {
            Some(t) => time_of_validity.unix_s - t.unix_s,
            None => {
                let d = time_of_validity.seconds_of_day() - fix_sod;
                d - 86_400.0 * (d / 86_400.0).round()
            }
        };
        if !dt.is_finite() || dt.abs() > max_age_s {
            return Err(GeoError::Stale {
                field: "GNSS fix",
                age_s: dt,
                max_age_s,
            });
        }
        let mut antenna = self.antenna_position()?;
        if let (Some(v), Some(cog)) = (self.sog_m_s, self.cog_deg) {
            let r = direct(
                &Ellipsoid::WGS84,
                antenna.lat_deg,
                antenna.lon_deg,
                cog,
                v * dt,
            );
            antenna = GeodeticPosition::new(r.lat_deg, r.lon_deg, antenna.alt_m)?;
        }
        Ok(BuoyState {
            antenna,
            attitude: Attitude::level(heading),
        })
    }

    /// UTC of the fix when both the time (GGA) and the date (RMC) are known.
    pub fn utc(&self) -> Option<UtcTime> {
        let (y, m, d) = self.date?;
        Some(UtcTime::from_date_and_seconds(y, m, d, self.time_s?))
    }
}

/// Reads NMEA lines or raw bytes; never fails on bad input, counts it.
///
/// Keeps the latest state: position from GGA or GNS, date from RMC or ZDA,
/// heading from HDT (an empty HDT clears it), speed and course from RMC
/// (status A) or VTG (mode not N). For time-stamped epochs with headings
/// of every kind, fix-quality rules and maximum ages, use
/// [`EpochAssembler`](super::EpochAssembler).
#[derive(Clone, Debug)]
pub struct GnssReader {
    counters: NmeaCounters,
    gga: Option<Gga>,
    date: Option<(i64, u32, u32)>,
    /// Time of day and status of the latest RMC.
    rmc: Option<(Option<f64>, bool)>,
    heading_deg: Option<f64>,
    sog_m_s: Option<f64>,
    cog_deg: Option<f64>,
    splitter: LineSplitter,
}

impl Default for GnssReader {
    fn default() -> Self {
        Self::new()
    }
}

const KNOT_M_S: f64 = 1852.0 / 3600.0;

/// Whether a GGA quality digit is a real fix: not 0 (invalid), 6
/// (estimated / dead reckoning), 7 (manual input) or 8 (simulator).
pub fn is_real_fix(quality: u8) -> bool {
    !matches!(quality, 0 | 6 | 7 | 8)
}

impl GnssReader {
    /// An empty reader.
    pub fn new() -> Self {
        GnssReader {
            counters: NmeaCounters::default(),
            gga: None,
            date: None,
            rmc: None,
            heading_deg: None,
            sog_m_s: None,
            cog_deg: None,
            splitter: LineSplitter::new(),
        }
    }

    /// Counters so far.
    pub fn counters(&self) -> NmeaCounters {
        self.counters
    }

    /// Parses one line (through the same splitter as [`GnssReader::push_bytes`],
    /// so both agree), updates the state and returns its last good sentence,
    /// or `None` and counts why it was rejected.
    pub fn push_line(&mut self, line: &str) -> Option<Sentence> {
        self.push_line_verbose(line).ok()
    }

    /// Parses one line and returns the error too (for logging); the state
    /// and counters update as in [`GnssReader::push_line`]. A line without
    /// any sentence gives [`NmeaError::MissingStart`].
    pub fn push_line_verbose(&mut self, line: &str) -> Result<Sentence, NmeaError> {
        let mut result = Err(NmeaError::MissingStart);
        let mut splitter = core::mem::take(&mut self.splitter);
        splitter.push_line(line, &mut |p| {
            if let Some(r) = self.piece(p) {
                result = r;
            }
        });
        self.splitter = splitter;
        result
    }

    /// Feeds raw bytes from a serial port or socket in any chunking; calls
    /// `sink` for each good sentence. A `$` starts a new sentence (resyncs
    /// after garbage), CR or LF ends one. No allocation.
    pub fn push_bytes(&mut self, bytes: &[u8], sink: &mut impl FnMut(&Sentence)) {
        let mut splitter = core::mem::take(&mut self.splitter);
        splitter.push(bytes, &mut |p| {
            if let Some(Ok(s)) = self.piece(p) {
                sink(&s);
            }
        });
        self.splitter = splitter;
    }

    fn piece(&mut self, p: Piece<'_>) -> Option<Result<Sentence, NmeaError>> {
        self.counters.count_piece(&p);
        let Piece::Sentence(line) = p else {
            return match p {
                Piece::TooLong { .. } => Some(Err(NmeaError::TooLong {
                    len: MAX_SENTENCE_LEN + 1,
                    max: MAX_SENTENCE_LEN,
                })),
                Piece::NotAscii => Some(Err(NmeaError::NotAscii)),
                _ => None,
            };
        };
        Some(match parse_sentence(line) {
            Ok((_, s)) => {
                self.counters.ok += 1;
                self.apply(&s);
                Ok(s)
            }
            Err(e) => {
                self.counters.count_error(e);
                Err(e)
            }
        })
    }

    fn apply(&mut self, s: &Sentence) {
        match s {
            Sentence::Gga(g) => self.gga = Some(*g),
            Sentence::Gns(g) => {
                self.gga = Some(Gga {
                    time_s: g.time_s,
                    lat_deg: g.lat_deg,
                    lon_deg: g.lon_deg,
                    quality: g.quality(),
                    satellites: g.satellites,
                    hdop: g.hdop,
                    alt_msl_m: g.alt_msl_m,
                    geoid_separation_m: g.geoid_separation_m,
                    dgps_age_s: None,
                })
            }
            Sentence::Rmc(r) => {
                if r.date.is_some() {
                    self.date = r.date;
                }
                self.rmc = Some((r.time_s, r.valid));
                if r.valid {
                    self.sog_m_s = r.sog_knots.map(|k| k * KNOT_M_S).or(self.sog_m_s);
                    self.cog_deg = r.cog_deg.or(self.cog_deg);
                }
            }
            Sentence::Zda(z) => {
                if z.date.is_some() {
                    self.date = z.date;
                }
            }
            Sentence::Vtg(v) => {
                if v.mode == Some(b'N') {
                    return;
                }
                let sog = v
                    .sog_knots
                    .map(|k| k * KNOT_M_S)
                    .or(v.sog_kmh.map(|k| k / 3.6));
                self.sog_m_s = sog.or(self.sog_m_s);
                self.cog_deg = v.cog_true_deg.or(self.cog_deg);
            }
            // An empty HDT says the heading is gone.
            Sentence::Hdt(h) => self.heading_deg = h.heading_deg,
            Sentence::Ths(_) | Sentence::Hdg(_) | Sentence::Gst(_) | Sentence::Ssb(_) => {}
        }
    }

    /// The latest buoy fix: needs a GGA (or GNS) that is a real fix
    /// ([`is_real_fix`]: not quality 0, 6, 7 or 8) with a position, and not
    /// contradicted by an RMC of the same time with status V.
    pub fn buoy_fix(&self) -> Option<GnssFix> {
        let g = self.gga?;
        if !is_real_fix(g.quality) {
            return None;
        }
        if let Some((t, false)) = self.rmc {
            if t.is_some() && t == g.time_s {
                return None;
            }
        }
        Some(GnssFix {
            time_s: g.time_s,
            date: self.date,
            lat_deg: g.lat_deg?,
            lon_deg: g.lon_deg?,
            alt_msl_m: g.alt_msl_m,
            geoid_separation_m: g.geoid_separation_m,
            quality: g.quality,
            hdop: g.hdop,
            heading_deg: self.heading_deg,
            sog_m_s: self.sog_m_s,
            cog_deg: self.cog_deg,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const STREAM: &str = "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47\r\n\
$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A\r\n\
$GPGSV,3,1,12,02,48,019,39,05,65,322,32,06,25,068,32,12,35,244,18*70\r\n\
$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*48\r\n\
garbage$HEHDT,274.07,T*19\r\n\
$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48\r\n";

    #[test]
    fn counts_and_state() {
        let mut r = GnssReader::new();
        let mut n = 0;
        r.push_bytes(STREAM.as_bytes(), &mut |_| n += 1);
        let c = r.counters();
        assert_eq!(
            (c.ok, c.checksum_errors, c.unsupported, c.malformed),
            (4, 1, 1, 0),
            "{c:?}"
        );
        assert_eq!(n, 4);
        let f = r.buoy_fix().unwrap();
        assert_eq!(f.heading_deg, Some(274.07));
        assert_eq!(f.date, Some((1994, 3, 23)));
        assert!((f.sog_m_s.unwrap() - 5.5 * 1852.0 / 3600.0).abs() < 1e-12);
        assert_eq!(f.cog_deg, Some(54.7));
        assert!((f.antenna_position().unwrap().alt_m - 592.3).abs() < 1e-9);
        assert_eq!(f.utc().unwrap().parts().hour, 12);
    }

    #[test]
    fn buoy_state_is_dead_reckoned_to_the_time_of_validity() {
        let mut r = GnssReader::new();
        r.push_bytes(STREAM.as_bytes(), &mut |_| {});
        let f = r.buoy_fix().unwrap();
        let t0 = f.utc().unwrap();
        let later = UtcTime {
            unix_s: t0.unix_s + 0.2,
        };
        let b = f.buoy_state_at(later, 1.0).unwrap();
        assert_eq!(b.attitude.heading_deg, 274.07);
        // 5.5 kn (VTG, the latest) for 0.2 s on 54.7°: 0.566 m.
        let e = crate::geo::Ellipsoid::WGS84;
        let lat = f.lat_deg.to_radians();
        let dn = (b.antenna.lat_deg - f.lat_deg).to_radians() * e.meridian_radius_m(lat);
        let de = (b.antenna.lon_deg - f.lon_deg).to_radians()
            * e.prime_vertical_radius_m(lat)
            * lat.cos();
        let moved = dn.hypot(de);
        assert!(
            (moved - 5.5 * 1852.0 / 3600.0 * 0.2).abs() < 1e-6,
            "{moved}"
        );
        assert!((de.atan2(dn).to_degrees() - 54.7).abs() < 1e-3);
        assert!(matches!(
            f.buoy_state_at(
                UtcTime {
                    unix_s: t0.unix_s + 5.0
                },
                1.0
            ),
            Err(GeoError::Stale { .. })
        ));
        let mut no_heading = f;
        no_heading.heading_deg = None;
        assert!(matches!(
            no_heading.buoy_state_at(later, 1.0),
            Err(GeoError::Missing { .. })
        ));
    }

    #[test]
    fn chunking_does_not_matter() {
        let mut whole = GnssReader::new();
        whole.push_bytes(STREAM.as_bytes(), &mut |_| {});
        for chunk in [1, 2, 3, 7, 64] {
            let mut r = GnssReader::new();
            for c in STREAM.as_bytes().chunks(chunk) {
                r.push_bytes(c, &mut |_| {});
            }
            assert_eq!(r.counters(), whole.counters(), "chunk {chunk}");
            assert_eq!(r.buoy_fix(), whole.buoy_fix());
        }
    }

    #[test]
    fn over_long_and_binary_lines_are_counted_not_fatal() {
        let mut r = GnssReader::new();
        let mut long = vec![b'$'];
        long.extend(std::iter::repeat_n(b'A', 400));
        long.extend_from_slice(b"\r\n");
        r.push_bytes(&long, &mut |_| {});
        r.push_bytes(&[b'$', 0xff, 0xfe, b'\n'], &mut |_| {});
        r.push_bytes(b"$GPHDT,10.0,T*", &mut |_| {});
        r.push_bytes(b"\n", &mut |_| {});
        let c = r.counters();
        assert_eq!(c.too_long, 1);
        assert_eq!(c.malformed, 2);
        assert!(r.buoy_fix().is_none());
    }

    #[test]
    fn no_fix_without_quality() {
        let mut r = GnssReader::new();
        let body = "GPGGA,123519,,,,,0,00,,,M,,M,,";
        let line = format!("${body}*{:02X}", super::super::checksum(body.as_bytes()));
        assert!(r.push_line(&line).is_some());
        assert!(r.buoy_fix().is_none());
    }
}
