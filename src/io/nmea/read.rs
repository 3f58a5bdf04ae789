//! Parsing one sentence: GGA, GNS, RMC, ZDA, VTG, HDT, THS, HDG, GST and `$PSIMSSB`.

use super::checksum::split_and_verify;
use super::fields::Fields;
use std::fmt;

/// Why a sentence was rejected.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NmeaError {
    /// The line does not start with `$` or `!`.
    MissingStart,
    /// Non-ASCII bytes in the line.
    NotAscii,
    /// No `*HH` checksum.
    MissingChecksum,
    /// The checksum is not two hex digits.
    BadChecksumField,
    /// The checksum does not match the content.
    ChecksumMismatch {
        /// XOR of the received body.
        calculated: u8,
        /// The value after `*`.
        found: u8,
    },
    /// Longer than the reader's line buffer.
    TooLong {
        /// Bytes received before giving up.
        len: usize,
        /// The limit.
        max: usize,
    },
    /// A valid sentence of a type this parser does not read.
    Unsupported {
        /// The address field (`GPGSV`, `PSIMSNS`, …), truncated to 8 bytes.
        address: [u8; 8],
    },
    /// A field has the wrong format or an impossible value.
    BadField {
        /// Sentence type (`GGA`, …).
        sentence: &'static str,
        /// Field name.
        field: &'static str,
        /// 1-based field index after the address.
        index: usize,
    },
}

impl fmt::Display for NmeaError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            NmeaError::MissingStart => f.write_str("NMEA sentence does not start with '$'"),
            NmeaError::NotAscii => f.write_str("NMEA sentence contains non-ASCII bytes"),
            NmeaError::MissingChecksum => f.write_str("NMEA sentence has no '*HH' checksum"),
            NmeaError::BadChecksumField => f.write_str("NMEA checksum is not two hex digits"),
            NmeaError::ChecksumMismatch { calculated, found } => {
                write!(
                    f,
                    "NMEA checksum mismatch: calculated {calculated:02X}, found {found:02X}"
                )
            }
            NmeaError::TooLong { len, max } => {
                write!(f, "NMEA sentence longer than {max} bytes ({len})")
            }
            NmeaError::Unsupported { address } => {
                let n = address
                    .iter()
                    .position(|&b| b == 0)
                    .unwrap_or(address.len());
                write!(
                    f,
                    "unsupported NMEA sentence {}",
                    String::from_utf8_lossy(&address[..n])
                )
            }
            NmeaError::BadField {
                sentence,
                field,
                index,
            } => {
                write!(f, "{sentence}: field {index} ({field}) is malformed")
            }
        }
    }
}

impl std::error::Error for NmeaError {}

/// The two-letter talker of a standard sentence (`GP`, `GN`, `HE`, …), or
/// `P` + space for proprietary ones.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Talker(pub [u8; 2]);

/// `$--GGA`: GNSS fix data.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Gga {
    /// UTC time of the fix, seconds since midnight.
    pub time_s: Option<f64>,
    /// Latitude, degrees (positive north).
    pub lat_deg: Option<f64>,
    /// Longitude, degrees (positive east).
    pub lon_deg: Option<f64>,
    /// Fix quality (0 invalid, 1 GPS, 2 DGPS, 4 RTK fixed, 5 RTK float, …).
    pub quality: u8,
    /// Satellites in use.
    pub satellites: Option<u32>,
    /// Horizontal dilution of precision.
    pub hdop: Option<f64>,
    /// Antenna altitude above the geoid (mean sea level), m.
    pub alt_msl_m: Option<f64>,
    /// Geoid separation N (ellipsoid − geoid), m.
    pub geoid_separation_m: Option<f64>,
    /// Age of differential corrections, s.
    pub dgps_age_s: Option<f64>,
}

impl Gga {
    /// Ellipsoidal height h = H_msl + N, m (needs both).
    pub fn ellipsoidal_height_m(&self) -> Option<f64> {
        Some(self.alt_msl_m? + self.geoid_separation_m?)
    }
}

/// `$--RMC`: recommended minimum data.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Rmc {
    /// UTC time, seconds since midnight.
    pub time_s: Option<f64>,
    /// Status A (valid) → true, V → false.
    pub valid: bool,
    /// Latitude, degrees.
    pub lat_deg: Option<f64>,
    /// Longitude, degrees.
    pub lon_deg: Option<f64>,
    /// Speed over ground, knots.
    pub sog_knots: Option<f64>,
    /// Course over ground, degrees true.
    pub cog_deg: Option<f64>,
    /// UTC date (year, month, day).
    pub date: Option<(i64, u32, u32)>,
    /// Magnetic variation, degrees (east positive).
    pub magnetic_variation_deg: Option<f64>,
    /// FAA mode indicator (NMEA 2.3+), e.g. b'A', b'D', b'R', b'N'.
    pub mode: Option<u8>,
}

/// `$--VTG`: course and speed over ground.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Vtg {
    /// Course over ground, degrees true.
    pub cog_true_deg: Option<f64>,
    /// Course over ground, degrees magnetic.
    pub cog_magnetic_deg: Option<f64>,
    /// Speed over ground, knots.
    pub sog_knots: Option<f64>,
    /// Speed over ground, km/h.
    pub sog_kmh: Option<f64>,
    /// FAA mode indicator (NMEA 2.3+): A, D, E, M, S, or N (not valid).
    pub mode: Option<u8>,
}

/// `$--GNS`: multi-constellation fix data (NMEA 3.0+).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Gns {
    /// UTC time of the fix, seconds since midnight.
    pub time_s: Option<f64>,
    /// Latitude, degrees.
    pub lat_deg: Option<f64>,
    /// Longitude, degrees.
    pub lon_deg: Option<f64>,
    /// The mode characters, one per constellation (GPS, GLONASS, Galileo,
    /// BeiDou, …): N no fix, A autonomous, D differential, P precise, R RTK
    /// fixed, F RTK float, E estimated, M manual, S simulator. Up to 8,
    /// zero padded.
    pub modes: [u8; 8],
    /// Satellites in use.
    pub satellites: Option<u32>,
    /// HDOP.
    pub hdop: Option<f64>,
    /// Antenna altitude above the geoid, m.
    pub alt_msl_m: Option<f64>,
    /// Geoid separation, m.
    pub geoid_separation_m: Option<f64>,
}

impl Gns {
    /// The mode as a GGA quality digit: the best constellation's mode, R → 4,
    /// F → 5, P → 3, D → 2, A → 1, E → 6, M → 7, S → 8, none / N → 0.
    pub fn quality(&self) -> u8 {
        let rank = |c: u8| match c {
            b'R' => (7, 4),
            b'F' => (6, 5),
            b'P' => (5, 3),
            b'D' => (4, 2),
            b'A' => (3, 1),
            b'E' => (2, 6),
            b'M' => (1, 7),
            b'S' => (1, 8),
            _ => (0, 0),
        };
        self.modes
            .iter()
            .map(|&c| rank(c))
            .max()
            .map_or(0, |(_, q)| q)
    }
}

/// `$--ZDA`: UTC date and time.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Zda {
    /// UTC time, seconds since midnight.
    pub time_s: Option<f64>,
    /// UTC date (year, month, day), when all three fields are there.
    pub date: Option<(i64, u32, u32)>,
}

/// `$--THS`: true heading and its mode (NMEA 4.0+).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Ths {
    /// Heading, degrees true.
    pub heading_deg: Option<f64>,
    /// Mode: A autonomous, E estimated (dead reckoning), M manual input,
    /// S simulator, V not valid.
    pub mode: Option<u8>,
}

/// `$--HDG`: magnetic sensor heading with deviation and variation.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Hdg {
    /// Magnetic sensor heading, degrees.
    pub sensor_deg: Option<f64>,
    /// Magnetic deviation, degrees (east positive).
    pub deviation_deg: Option<f64>,
    /// Magnetic variation, degrees (east positive).
    pub variation_deg: Option<f64>,
}

impl Hdg {
    /// True heading = sensor + deviation + variation (east positive), in
    /// [0, 360); needs the sensor and the variation (deviation 0 when
    /// absent). `None` without variation: a magnetic heading is not a true
    /// heading.
    pub fn true_heading_deg(&self) -> Option<f64> {
        let h = self.sensor_deg? + self.deviation_deg.unwrap_or(0.0) + self.variation_deg?;
        Some(h.rem_euclid(360.0))
    }
}

/// `$--GST`: pseudorange error statistics (1σ).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Gst {
    /// UTC time, seconds since midnight.
    pub time_s: Option<f64>,
    /// RMS of the pseudorange residuals, m.
    pub rms_m: Option<f64>,
    /// 1σ of the semi-major axis of the error ellipse, m.
    pub semi_major_m: Option<f64>,
    /// 1σ of the semi-minor axis, m.
    pub semi_minor_m: Option<f64>,
    /// Orientation of the semi-major axis, degrees from true north.
    pub orientation_deg: Option<f64>,
    /// 1σ latitude error, m.
    pub lat_sigma_m: Option<f64>,
    /// 1σ longitude error, m.
    pub lon_sigma_m: Option<f64>,
    /// 1σ altitude error, m.
    pub alt_sigma_m: Option<f64>,
}

/// `$--HDT`: true heading.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Hdt {
    /// Heading, degrees true.
    pub heading_deg: Option<f64>,
}

/// Coordinates of a `$PSIMSSB` position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SsbCoordinates {
    /// Coordinate system `D`: latitude/longitude in degrees (written ddmm.mmm,N,dddmm.mmm,E).
    Geographic {
        /// Latitude, degrees.
        lat_deg: f64,
        /// Longitude, degrees.
        lon_deg: f64,
    },
    /// Coordinate system `C` (Cartesian) or `U` (UTM): two numbers, m.
    Planar {
        /// The system letter.
        system: u8,
        /// First coordinate (X or easting), m.
        x_m: f64,
        /// Second coordinate (Y or northing), m.
        y_m: f64,
    },
    /// No coordinates (status V, or empty fields).
    None,
}

/// `$PSIMSSB`: the Kongsberg/Simrad HiPAP USBL position telegram.
///
/// Layout: `$PSIMSSB,time,code,status,error,system,orientation,filter,
/// coordinates…,depth,accuracy,additional-info,value1,value2*hh`, where
/// `system` is `D` (degrees: `ddmm.mmm,N,dddmm.mmm,E`, two fields each) or
/// `C`/`U` (one field each).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Ssb {
    /// UTC time of validity, seconds since midnight.
    pub time_s: Option<f64>,
    /// Transponder/beacon code, e.g. `B01` (up to 4 bytes, zero padded).
    pub code: [u8; 4],
    /// Status A (ok) → true, V → false.
    pub ok: bool,
    /// Orientation letter (`N` north-up, `H` heading-up, `E` easting/northing).
    pub orientation: u8,
    /// Software filter letter (`M` measured, `F` filtered, `P` predicted).
    pub filter: u8,
    /// The position.
    pub coordinates: SsbCoordinates,
    /// Depth, m.
    pub depth_m: Option<f64>,
    /// Expected accuracy, m.
    pub accuracy_m: Option<f64>,
}

/// One parsed sentence.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sentence {
    /// GNSS fix.
    Gga(Gga),
    /// Recommended minimum.
    Rmc(Rmc),
    /// Course and speed.
    Vtg(Vtg),
    /// Heading.
    Hdt(Hdt),
    /// Multi-constellation fix.
    Gns(Gns),
    /// Date and time.
    Zda(Zda),
    /// True heading with mode.
    Ths(Ths),
    /// Magnetic heading with deviation and variation.
    Hdg(Hdg),
    /// Position error statistics.
    Gst(Gst),
    /// HiPAP USBL position.
    Ssb(Ssb),
}

/// Verifies the checksum and parses one sentence (CR/LF and surrounding
/// whitespace allowed). Never panics.
pub fn parse_sentence(line: &str) -> Result<(Talker, Sentence), NmeaError> {
    let body = split_and_verify(line)?;
    let (address, rest) = match body.find(',') {
        Some(i) => (&body[..i], &body[i + 1..]),
        None => (body, ""),
    };
    if address == "PSIMSSB" {
        return Ok((Talker(*b"P "), Sentence::Ssb(parse_ssb(rest)?)));
    }
    let unsupported = || {
        let mut a = [0u8; 8];
        for (d, s) in a.iter_mut().zip(address.bytes()) {
            *d = s;
        }
        NmeaError::Unsupported { address: a }
    };
    if address.len() != 5 || address.starts_with('P') {
        return Err(unsupported());
    }
    let b = address.as_bytes();
    let talker = Talker([b[0], b[1]]);
    let s = match &address[2..] {
        "GGA" => Sentence::Gga(parse_gga(rest)?),
        "RMC" => Sentence::Rmc(parse_rmc(rest)?),
        "VTG" => Sentence::Vtg(parse_vtg(rest)?),
        "HDT" => Sentence::Hdt(parse_hdt(rest)?),
        "GNS" => Sentence::Gns(parse_gns(rest)?),
        "ZDA" => Sentence::Zda(parse_zda(rest)?),
        "THS" => Sentence::Ths(parse_ths(rest)?),
        "HDG" => Sentence::Hdg(parse_hdg(rest)?),
        "GST" => Sentence::Gst(parse_gst(rest)?),
        _ => return Err(unsupported()),
    };
    Ok((talker, s))
}

fn parse_gga(rest: &str) -> Result<Gga, NmeaError> {
    let mut f = Fields::new("GGA", rest);
    let time_s = f.opt_time("time")?;
    let lat_deg = f.opt_coordinate("latitude", 2, b'N', b'S')?;
    let lon_deg = f.opt_coordinate("longitude", 3, b'E', b'W')?;
    let quality = match f.opt_char("quality")? {
        Some(c @ b'0'..=b'9') => c - b'0',
        None => 0,
        Some(_) => {
            return Err(NmeaError::BadField {
                sentence: "GGA",
                field: "quality",
                index: 6,
            })
        }
    };
    let satellites = f.opt_f64("satellites")?;
    if satellites.is_some_and(|n| n < 0.0 || n.fract() != 0.0 || n > 999.0) {
        return Err(NmeaError::BadField {
            sentence: "GGA",
            field: "satellites",
            index: 7,
        });
    }
    let hdop = f.opt_f64("hdop")?;
    let alt_msl_m = f.opt_f64("altitude")?;
    f.unit("altitude unit", b'M')?;
    let geoid_separation_m = f.opt_f64("geoid separation")?;
    f.unit("geoid separation unit", b'M')?;
    let dgps_age_s = f.opt_f64("dgps age")?;
    Ok(Gga {
        time_s,
        lat_deg,
        lon_deg,
        quality,
        satellites: satellites.map(|n| n as u32),
        hdop,
        alt_msl_m,
        geoid_separation_m,
        dgps_age_s,
    })
}

fn parse_rmc(rest: &str) -> Result<Rmc, NmeaError> {
    let mut f = Fields::new("RMC", rest);
    let time_s = f.opt_time("time")?;
    let valid = match f.opt_char("status")? {
        Some(b'A') => true,
        Some(b'V') | None => false,
        Some(_) => {
            return Err(NmeaError::BadField {
                sentence: "RMC",
                field: "status",
                index: 2,
            })
        }
    };
    let lat_deg = f.opt_coordinate("latitude", 2, b'N', b'S')?;
    let lon_deg = f.opt_coordinate("longitude", 3, b'E', b'W')?;
    let sog_knots = f.opt_f64("speed over ground")?;
    let cog_deg = f.opt_f64("course over ground")?;
    let date = f.opt_date("date")?;
    let var = f.opt_f64("magnetic variation")?;
    let var_dir = f.opt_char("variation direction")?;
    let magnetic_variation_deg = match (var, var_dir) {
        (Some(v), Some(b'W')) => Some(-v),
        (Some(v), _) => Some(v),
        _ => None,
    };
    let mode = f.opt_char("mode").unwrap_or(None);
    Ok(Rmc {
        time_s,
        valid,
        lat_deg,
        lon_deg,
        sog_knots,
        cog_deg,
        date,
        magnetic_variation_deg,
        mode,
    })
}

fn parse_vtg(rest: &str) -> Result<Vtg, NmeaError> {
    let mut f = Fields::new("VTG", rest);
    let cog_true_deg = f.opt_f64("course true")?;
    f.unit("course true unit", b'T')?;
    let cog_magnetic_deg = f.opt_f64("course magnetic")?;
    f.unit("course magnetic unit", b'M')?;
    let sog_knots = f.opt_f64("speed knots")?;
    f.unit("speed knots unit", b'N')?;
    let sog_kmh = f.opt_f64("speed km/h")?;
    f.unit("speed km/h unit", b'K')?;
    let mode = f.opt_char("mode").unwrap_or(None);
    Ok(Vtg {
        cog_true_deg,
        cog_magnetic_deg,
        sog_knots,
        sog_kmh,
        mode,
    })
}

fn bad(sentence: &'static str, field: &'static str, index: usize) -> NmeaError {
    NmeaError::BadField {
        sentence,
        field,
        index,
    }
}

fn heading_in_range(h: Option<f64>, sentence: &'static str, index: usize) -> Result<(), NmeaError> {
    if h.is_some_and(|h| !(0.0..=360.0).contains(&h)) {
        return Err(bad(sentence, "heading", index));
    }
    Ok(())
}

fn parse_gns(rest: &str) -> Result<Gns, NmeaError> {
    let mut f = Fields::new("GNS", rest);
    let time_s = f.opt_time("time")?;
    let lat_deg = f.opt_coordinate("latitude", 2, b'N', b'S')?;
    let lon_deg = f.opt_coordinate("longitude", 3, b'E', b'W')?;
    let (m, i) = f.next_raw();
    if m.len() > 8 || !m.bytes().all(|c| c.is_ascii_uppercase()) {
        return Err(bad("GNS", "mode", i));
    }
    let mut modes = [0u8; 8];
    for (d, c) in modes.iter_mut().zip(m.bytes()) {
        *d = c;
    }
    let satellites = f.opt_f64("satellites")?;
    if satellites.is_some_and(|n| n < 0.0 || n.fract() != 0.0 || n > 999.0) {
        return Err(bad("GNS", "satellites", 6));
    }
    let hdop = f.opt_f64("hdop")?;
    let alt_msl_m = f.opt_f64("altitude")?;
    let geoid_separation_m = f.opt_f64("geoid separation")?;
    Ok(Gns {
        time_s,
        lat_deg,
        lon_deg,
        modes,
        satellites: satellites.map(|n| n as u32),
        hdop,
        alt_msl_m,
        geoid_separation_m,
    })
}

fn parse_zda(rest: &str) -> Result<Zda, NmeaError> {
    let mut f = Fields::new("ZDA", rest);
    let time_s = f.opt_time("time")?;
    let mut int = |name: &'static str, lo: u32, hi: u32| -> Result<Option<u32>, NmeaError> {
        let (s, i) = f.next_raw();
        if s.is_empty() {
            return Ok(None);
        }
        match s.parse::<u32>() {
            Ok(v) if (lo..=hi).contains(&v) => Ok(Some(v)),
            _ => Err(bad("ZDA", name, i)),
        }
    };
    let day = int("day", 1, 31)?;
    let month = int("month", 1, 12)?;
    let year = int("year", 1980, 9999)?;
    let date = match (year, month, day) {
        (Some(y), Some(m), Some(d)) => {
            // Reject 31 April and the like: the day must survive a round trip.
            let days = crate::geo::time::days_from_civil(i64::from(y), m, d);
            if crate::geo::time::civil_from_days(days) != (i64::from(y), m, d) {
                return Err(bad("ZDA", "day", 2));
            }
            Some((i64::from(y), m, d))
        }
        _ => None,
    };
    Ok(Zda { time_s, date })
}

fn parse_ths(rest: &str) -> Result<Ths, NmeaError> {
    let mut f = Fields::new("THS", rest);
    let heading_deg = f.opt_f64("heading")?;
    heading_in_range(heading_deg, "THS", 1)?;
    let mode = f.opt_char("mode")?;
    Ok(Ths { heading_deg, mode })
}

fn parse_hdg(rest: &str) -> Result<Hdg, NmeaError> {
    let mut f = Fields::new("HDG", rest);
    let sensor_deg = f.opt_f64("sensor heading")?;
    heading_in_range(sensor_deg, "HDG", 1)?;
    let mut signed = |name: &'static str| -> Result<Option<f64>, NmeaError> {
        let v = f.opt_f64(name)?;
        let (d, i) = f.next_raw();
        match (v, d) {
            (None, _) => Ok(None),
            (Some(v), "E") => Ok(Some(v)),
            (Some(v), "W") => Ok(Some(-v)),
            (Some(_), _) => Err(bad("HDG", name, i)),
        }
    };
    let deviation_deg = signed("deviation")?;
    let variation_deg = signed("variation")?;
    Ok(Hdg {
        sensor_deg,
        deviation_deg,
        variation_deg,
    })
}

fn parse_gst(rest: &str) -> Result<Gst, NmeaError> {
    let mut f = Fields::new("GST", rest);
    let time_s = f.opt_time("time")?;
    const NAMES: [&str; 7] = [
        "rms",
        "semi-major sigma",
        "semi-minor sigma",
        "orientation",
        "latitude sigma",
        "longitude sigma",
        "altitude sigma",
    ];
    let mut v = [None; 7];
    for (k, name) in NAMES.iter().enumerate() {
        v[k] = f.opt_f64(name)?;
        // Every field but the orientation is a standard deviation (≥ 0).
        if k != 3 && v[k].is_some_and(|x: f64| x < 0.0) {
            return Err(bad("GST", name, k + 2));
        }
    }
    Ok(Gst {
        time_s,
        rms_m: v[0],
        semi_major_m: v[1],
        semi_minor_m: v[2],
        orientation_deg: v[3],
        lat_sigma_m: v[4],
        lon_sigma_m: v[5],
        alt_sigma_m: v[6],
    })
}

fn parse_hdt(rest: &str) -> Result<Hdt, NmeaError> {
    let mut f = Fields::new("HDT", rest);
    let heading_deg = f.opt_f64("heading")?;
    f.unit("heading unit", b'T')?;
    heading_in_range(heading_deg, "HDT", 1)?;
    Ok(Hdt { heading_deg })
}

fn parse_ssb(rest: &str) -> Result<Ssb, NmeaError> {
    let mut f = Fields::new("PSIMSSB", rest);
    let time_s = f.opt_time("time")?;
    let (code_s, i) = f.next_raw();
    if code_s.len() > 4 {
        return Err(NmeaError::BadField {
            sentence: "PSIMSSB",
            field: "code",
            index: i,
        });
    }
    let mut code = [0u8; 4];
    for (d, s) in code.iter_mut().zip(code_s.bytes()) {
        *d = s;
    }
    let ok = f.opt_char("status")? == Some(b'A');
    let _error_code = f.next_raw();
    let system = f.opt_char("coordinate system")?.unwrap_or(b' ');
    let orientation = f.opt_char("orientation")?.unwrap_or(b' ');
    let filter = f.opt_char("filter")?.unwrap_or(b' ');
    let coordinates = if system == b'D' {
        let lat = f.opt_coordinate("latitude", 2, b'N', b'S')?;
        let lon = f.opt_coordinate("longitude", 3, b'E', b'W')?;
        match (lat, lon) {
            (Some(lat_deg), Some(lon_deg)) => SsbCoordinates::Geographic { lat_deg, lon_deg },
            _ => SsbCoordinates::None,
        }
    } else {
        let x = f.opt_f64("x")?;
        let y = f.opt_f64("y")?;
        match (x, y) {
            (Some(x_m), Some(y_m)) => SsbCoordinates::Planar { system, x_m, y_m },
            _ => SsbCoordinates::None,
        }
    };
    let depth_m = f.opt_f64("depth")?;
    let accuracy_m = f.opt_f64("accuracy")?;
    Ok(Ssb {
        time_s,
        code,
        ok,
        orientation,
        filter,
        coordinates,
        depth_m,
        accuracy_m,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classic_gga() {
        let (t, s) =
            parse_sentence("$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47")
                .unwrap();
        assert_eq!(t, Talker(*b"GP"));
        let Sentence::Gga(g) = s else { panic!("{s:?}") };
        assert_eq!(g.time_s, Some(12.0 * 3600.0 + 35.0 * 60.0 + 19.0));
        assert!((g.lat_deg.unwrap() - 48.1173).abs() < 1e-12);
        assert!((g.lon_deg.unwrap() - 11.516_666_666_666_667).abs() < 1e-12);
        assert_eq!((g.quality, g.satellites, g.hdop), (1, Some(8), Some(0.9)));
        assert_eq!(g.alt_msl_m, Some(545.4));
        assert!((g.ellipsoidal_height_m().unwrap() - 592.3).abs() < 1e-9);
    }

    #[test]
    fn southern_western_and_empty_fields() {
        let body = "GNGGA,000001.50,3354.0000,S,15112.0000,W,4,,,,,,,";
        let line = format!("${body}*{:02X}", super::super::checksum(body.as_bytes()));
        let (_, s) = parse_sentence(&line).unwrap();
        let Sentence::Gga(g) = s else { panic!() };
        assert_eq!(g.lat_deg, Some(-33.9));
        assert!((g.lon_deg.unwrap() + 151.2).abs() < 1e-12);
        assert_eq!(g.quality, 4);
        assert_eq!(g.alt_msl_m, None);
    }

    #[test]
    fn classic_rmc_vtg_hdt() {
        let (_, s) =
            parse_sentence("$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A")
                .unwrap();
        let Sentence::Rmc(r) = s else { panic!() };
        assert!(r.valid);
        assert_eq!(r.date, Some((1994, 3, 23)));
        assert_eq!(
            (r.sog_knots, r.cog_deg, r.magnetic_variation_deg),
            (Some(22.4), Some(84.4), Some(-3.1))
        );
        let (_, s) = parse_sentence("$GPVTG,054.7,T,034.4,M,005.5,N,010.2,K*48").unwrap();
        assert_eq!(
            s,
            Sentence::Vtg(Vtg {
                cog_true_deg: Some(54.7),
                cog_magnetic_deg: Some(34.4),
                sog_knots: Some(5.5),
                sog_kmh: Some(10.2),
                mode: None,
            })
        );
        let (t, s) = parse_sentence("$HEHDT,274.07,T*19").unwrap();
        assert_eq!(t, Talker(*b"HE"));
        assert_eq!(
            s,
            Sentence::Hdt(Hdt {
                heading_deg: Some(274.07)
            })
        );
    }

    #[test]
    fn real_hipap_cartesian_telegram() {
        // A HiPAP log line (published with its checksum) in Cartesian mode.
        let (_, s) = parse_sentence(
            "$PSIMSSB,083733.386,M17,A,,C,N,F,46.649,1.632,24.829,1.414,T,0.033681,*54",
        )
        .unwrap();
        let Sentence::Ssb(b) = s else { panic!() };
        assert_eq!(&b.code, b"M17\0");
        assert!(b.ok);
        assert_eq!((b.orientation, b.filter), (b'N', b'F'));
        assert_eq!(
            b.coordinates,
            SsbCoordinates::Planar {
                system: b'C',
                x_m: 46.649,
                y_m: 1.632
            }
        );
        assert_eq!((b.depth_m, b.accuracy_m), (Some(24.829), Some(1.414)));
    }

    #[test]
    fn hipap_degrees_form() {
        // HiPAP's geographic output as listed in a public device definition
        // (published without its checksum; *hh computed here).
        let body = "PSIMSSB,121826.836,M21,A,,D,N,F,1814.33567,N,06847.28996,W,0.000,20.000,N,,";
        let line = format!("${body}*{:02X}", super::super::checksum(body.as_bytes()));
        let (_, s) = parse_sentence(&line).unwrap();
        let Sentence::Ssb(b) = s else { panic!() };
        let SsbCoordinates::Geographic { lat_deg, lon_deg } = b.coordinates else {
            panic!("{b:?}")
        };
        assert!((lat_deg - (18.0 + 14.33567 / 60.0)).abs() < 1e-12);
        assert!((lon_deg + (68.0 + 47.28996 / 60.0)).abs() < 1e-12);
        assert_eq!(
            (b.depth_m, b.accuracy_m, b.filter),
            (Some(0.0), Some(20.0), b'F')
        );
        assert_eq!(b.time_s, Some(12.0 * 3600.0 + 18.0 * 60.0 + 26.836));
    }

    #[test]
    fn malformed_fields_are_typed_errors() {
        let bad = |body: &str| {
            let line = format!("${body}*{:02X}", super::super::checksum(body.as_bytes()));
            parse_sentence(&line)
        };
        assert!(matches!(
            bad("GPGGA,123519,4807.038,X,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
            Err(NmeaError::BadField {
                field: "latitude",
                ..
            })
        ));
        assert!(matches!(
            bad("GPGGA,123519,9107.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,"),
            Err(NmeaError::BadField { .. })
        ));
        assert!(matches!(
            bad("GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,inf,M,46.9,M,,"),
            Err(NmeaError::BadField {
                field: "altitude",
                ..
            })
        ));
        assert!(matches!(
            bad("GPHDT,400.0,T"),
            Err(NmeaError::BadField { .. })
        ));
        assert!(matches!(
            bad("GPGSV,3,1,12"),
            Err(NmeaError::Unsupported { .. })
        ));
        assert!(matches!(
            bad("PSIMSNS,1,2"),
            Err(NmeaError::Unsupported { .. })
        ));
        assert!(matches!(bad(""), Err(NmeaError::Unsupported { .. })));
    }
}
