//! File feeds for the offline `track`: today's NMEA parser assembled into
//! [`GnssEpoch`]s, the depth CSV, ISO 8601 times, and the driver that
//! interleaves them with the WAV so that the pipeline sees each input ahead
//! of the audio (as a live feed would, a little later).
//!
//! The epoch assembler here is deliberately small (GGA + RMC date + HDT,
//! GGA qualities 0/6/7/8 refused); the `io::nmea` epoch assembler and the
//! `io` depth reader replace it where they exist.

use std::io::BufRead;

use crate::geo::{GeodeticPosition, UtcTime};
use crate::io::nmea::{parse_sentence, Sentence};

use super::engine::{OutcomeSink, Pipeline};
use super::input::{DepthSample, GnssEpoch, HeadingSource};

/// Parses an ISO 8601 UTC time: `YYYY-MM-DDTHH:MM:SS[.fff][Z|±hh:mm]` (a
/// space may replace the `T`; no zone means UTC).
pub fn parse_iso8601(s: &str) -> Option<UtcTime> {
    let s = s.trim();
    let b = s.as_bytes();
    if b.len() < 19 {
        return None;
    }
    let num = |r: std::ops::Range<usize>| -> Option<u32> {
        let t = s.get(r)?;
        if t.bytes().all(|c| c.is_ascii_digit()) {
            t.parse().ok()
        } else {
            None
        }
    };
    if b[4] != b'-'
        || b[7] != b'-'
        || !(b[10] == b'T' || b[10] == b' ')
        || b[13] != b':'
        || b[16] != b':'
    {
        return None;
    }
    let (y, mo, d) = (num(0..4)?, num(5..7)?, num(8..10)?);
    let (h, mi, sec) = (num(11..13)?, num(14..16)?, num(17..19)?);
    if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || sec > 60 {
        return None;
    }
    let mut rest = &s[19..];
    let mut frac = 0.0;
    if let Some(r) = rest.strip_prefix('.') {
        let n = r.bytes().take_while(u8::is_ascii_digit).count();
        if n == 0 {
            return None;
        }
        frac = format!("0.{}", &r[..n]).parse().ok()?;
        rest = &r[n..];
    }
    let offset_s = match rest {
        "" | "Z" | "z" => 0.0,
        z if (z.len() == 6 && z.as_bytes()[3] == b':') || z.len() == 5 => {
            let sign = match z.as_bytes()[0] {
                b'+' => 1.0,
                b'-' => -1.0,
                _ => return None,
            };
            let digits: String = z[1..].chars().filter(|c| *c != ':').collect();
            if digits.len() != 4 || !digits.bytes().all(|c| c.is_ascii_digit()) {
                return None;
            }
            let hh: f64 = digits[..2].parse().ok()?;
            let mm: f64 = digits[2..].parse().ok()?;
            sign * (hh * 3600.0 + mm * 60.0)
        }
        _ => return None,
    };
    let sod = f64::from(h) * 3600.0 + f64::from(mi) * 60.0 + f64::from(sec) + frac;
    Some(UtcTime {
        unix_s: UtcTime::from_date_and_seconds(i64::from(y), mo, d, sod).unix_s - offset_s,
    })
}

/// Assembles NMEA lines into GNSS epochs: a GGA opens an epoch, the HDT
/// after it (no time of its own) belongs to it, RMC/ZDA give the date.
#[derive(Clone, Debug)]
pub struct EpochAssembler {
    date: Option<(i64, u32, u32)>,
    fallback_date: Option<(i64, u32, u32)>,
    last_sod: Option<f64>,
    day_offset: i64,
    current: Option<GnssEpoch>,
    /// Lines read.
    pub lines: u64,
    /// Lines with a bad checksum or format (counted, not fatal).
    pub bad_lines: u64,
    /// GGA epochs refused for their quality (0 invalid, 6 estimated, 7 manual, 8 simulator).
    pub refused_quality: u64,
}

impl EpochAssembler {
    /// `fallback_date`: the date to use until an RMC/ZDA gives one (e.g. the
    /// capture's start date).
    pub fn new(fallback_date: Option<(i64, u32, u32)>) -> Self {
        EpochAssembler {
            date: None,
            fallback_date,
            last_sod: None,
            day_offset: 0,
            current: None,
            lines: 0,
            bad_lines: 0,
            refused_quality: 0,
        }
    }

    /// One line; returns the epoch it completed, if any.
    pub fn push_line(&mut self, line: &str) -> Option<GnssEpoch> {
        self.lines += 1;
        let line = line.trim();
        if line.is_empty() {
            return None;
        }
        let s = match parse_sentence(line) {
            Ok((_, s)) => s,
            Err(crate::io::nmea::NmeaError::Unsupported { .. }) => return None,
            Err(_) => {
                self.bad_lines += 1;
                return None;
            }
        };
        match s {
            Sentence::Rmc(r) => {
                if let Some(d) = r.date {
                    if self.date != Some(d) {
                        self.day_offset = 0;
                    }
                    self.date = Some(d);
                }
                None
            }
            Sentence::Hdt(h) => {
                if let Some(e) = &mut self.current {
                    e.heading_deg = h.heading_deg;
                    e.heading_source = HeadingSource::True;
                }
                None
            }
            Sentence::Gga(g) => {
                let sod = g.time_s?;
                let (y, m, d) = self.date.or(self.fallback_date)?;
                if let Some(last) = self.last_sod {
                    if sod + 43_200.0 < last {
                        self.day_offset += 1;
                    }
                }
                self.last_sod = Some(sod);
                let time = UtcTime {
                    unix_s: UtcTime::from_date_and_seconds(y, m, d, sod).unix_s
                        + self.day_offset as f64 * 86_400.0,
                };
                let good = !matches!(g.quality, 0 | 6 | 7 | 8);
                if !good {
                    self.refused_quality += 1;
                }
                let position = match (good, g.lat_deg, g.lon_deg) {
                    (true, Some(lat), Some(lon)) => {
                        let h = g.ellipsoidal_height_m().or(g.alt_msl_m).unwrap_or(0.0);
                        GeodeticPosition::new(lat, lon, h).ok()
                    }
                    _ => None,
                };
                let next = GnssEpoch {
                    time,
                    position,
                    geoid_separation_m: g.geoid_separation_m,
                    quality: g.quality,
                    heading_deg: None,
                    heading_source: HeadingSource::True,
                    horizontal_sigma_m: None,
                    vertical_sigma_m: None,
                };
                self.current.replace(next)
            }
            _ => None,
        }
    }

    /// The epoch still open at the end of the log.
    pub fn finish(&mut self) -> Option<GnssEpoch> {
        self.current.take()
    }
}

/// A bad line of the depth CSV.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthCsvError {
    /// 1-based line number.
    pub line: u64,
    /// What was wrong.
    pub message: String,
}

impl std::fmt::Display for DepthCsvError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "line {}: {}", self.line, self.message)
    }
}

/// Reads `time_utc,depth_m` rows (header required; other columns ignored).
#[derive(Debug)]
pub struct DepthCsv<R> {
    input: R,
    line: u64,
    columns: Option<(usize, usize)>,
    buf: String,
}

impl<R: BufRead> DepthCsv<R> {
    /// A reader over `input`.
    pub fn new(input: R) -> Self {
        DepthCsv {
            input,
            line: 0,
            columns: None,
            buf: String::new(),
        }
    }

    /// The next sample, `Ok(None)` at the end.
    pub fn next_sample(&mut self) -> Result<Option<DepthSample>, DepthCsvError> {
        loop {
            self.buf.clear();
            self.line += 1;
            let err = |line, message: String| DepthCsvError { line, message };
            let n = self
                .input
                .read_line(&mut self.buf)
                .map_err(|e| err(self.line, e.to_string()))?;
            if n == 0 {
                if self.columns.is_none() {
                    return Err(err(self.line, "empty: no header `time_utc,depth_m`".into()));
                }
                return Ok(None);
            }
            let row = self.buf.trim();
            if row.is_empty() || row.starts_with('#') {
                continue;
            }
            let Some((tc, dc)) = self.columns else {
                let names: Vec<&str> = row.split(',').map(str::trim).collect();
                let t = names.iter().position(|c| *c == "time_utc");
                let d = names.iter().position(|c| *c == "depth_m");
                match (t, d) {
                    (Some(t), Some(d)) => self.columns = Some((t, d)),
                    _ => {
                        return Err(err(
                            self.line,
                            format!("header `{row}` lacks the columns time_utc and depth_m"),
                        ))
                    }
                }
                continue;
            };
            let cells: Vec<&str> = row.split(',').map(str::trim).collect();
            let (Some(t), Some(d)) = (cells.get(tc), cells.get(dc)) else {
                return Err(err(self.line, format!("`{row}`: missing a column")));
            };
            let time = parse_iso8601(t)
                .ok_or_else(|| err(self.line, format!("time_utc `{t}` is not an ISO 8601 time")))?;
            let depth_m: f64 = d
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| err(self.line, format!("depth_m `{d}` is not a number")))?;
            return Ok(Some(DepthSample { time, depth_m }));
        }
    }
}

/// Lookahead of the GNSS and depth feeds ahead of the audio, s: every input
/// a ping needs has been pushed before its window completes.
pub const FEED_LOOKAHEAD_S: f64 = 2.0;

/// Streams `gnss` lines and `depth` rows into `pipeline` up to `until`
/// (UTC POSIX s); keeps the first sample past it for the next call.
#[derive(Debug)]
pub struct SideFeeds<G, D> {
    gnss: G,
    depth: DepthCsv<D>,
    /// The assembler (its counters are reported).
    pub assembler: EpochAssembler,
    next_epoch: Option<GnssEpoch>,
    next_depth: Option<DepthSample>,
    gnss_done: bool,
    depth_done: bool,
    line: String,
    /// First and last GNSS epoch times seen.
    pub gnss_span: Option<(f64, f64)>,
    /// First and last depth times seen.
    pub depth_span: Option<(f64, f64)>,
    /// Depth samples read.
    pub depth_samples: u64,
}

fn widen(span: &mut Option<(f64, f64)>, t: f64) {
    *span = Some(match *span {
        None => (t, t),
        Some((a, b)) => (a.min(t), b.max(t)),
    });
}

impl<G: BufRead, D: BufRead> SideFeeds<G, D> {
    /// Feeds from an NMEA log and a depth CSV.
    pub fn new(gnss: G, depth: D, fallback_date: Option<(i64, u32, u32)>) -> Self {
        SideFeeds {
            gnss,
            depth: DepthCsv::new(depth),
            assembler: EpochAssembler::new(fallback_date),
            next_epoch: None,
            next_depth: None,
            gnss_done: false,
            depth_done: false,
            line: String::new(),
            gnss_span: None,
            depth_span: None,
            depth_samples: 0,
        }
    }

    fn pull_epoch(&mut self) -> Result<Option<GnssEpoch>, String> {
        while !self.gnss_done {
            self.line.clear();
            let n = self
                .gnss
                .read_line(&mut self.line)
                .map_err(|e| e.to_string())?;
            if n == 0 {
                self.gnss_done = true;
                return Ok(self.assembler.finish());
            }
            let line = std::mem::take(&mut self.line);
            let e = self.assembler.push_line(&line);
            self.line = line;
            if e.is_some() {
                return Ok(e);
            }
        }
        Ok(None)
    }

    /// Pushes everything up to `until_unix_s` into the pipeline. Errors:
    /// the GNSS log unreadable (`Err(("gnss", …))`) or a bad depth row.
    pub fn feed_until(
        &mut self,
        until_unix_s: f64,
        pipeline: &mut Pipeline,
        sink: &mut impl OutcomeSink,
    ) -> Result<(), (&'static str, String)> {
        loop {
            if self.next_epoch.is_none() {
                self.next_epoch = self.pull_epoch().map_err(|e| ("gnss", e))?;
                if self.next_epoch.is_none() {
                    pipeline.end_gnss(sink);
                    break;
                }
            }
            let Some(e) = self.next_epoch else { break };
            if e.time.unix_s > until_unix_s {
                break;
            }
            widen(&mut self.gnss_span, e.time.unix_s);
            pipeline.push_gnss(&e, sink);
            self.next_epoch = None;
        }
        loop {
            if self.next_depth.is_none() && !self.depth_done {
                self.next_depth = self
                    .depth
                    .next_sample()
                    .map_err(|e| ("depth", e.to_string()))?;
                if self.next_depth.is_none() {
                    self.depth_done = true;
                    pipeline.end_depth(sink);
                }
            }
            let Some(d) = self.next_depth else { break };
            if d.time.unix_s > until_unix_s {
                break;
            }
            widen(&mut self.depth_span, d.time.unix_s);
            self.depth_samples += 1;
            pipeline.push_depth(d, sink);
            self.next_depth = None;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn iso_times() {
        let t = parse_iso8601("2026-03-14T02:10:00.013Z").unwrap();
        assert!(
            (t.unix_s - (1_773_446_400.0 + 7800.013)).abs() < 1e-6,
            "{}",
            t.unix_s
        );
        assert_eq!(
            parse_iso8601("2026-03-14 04:10:00+02:00").unwrap().unix_s,
            parse_iso8601("2026-03-14T02:10:00").unwrap().unix_s
        );
        for bad in [
            "2026-13-14T02:10:00Z",
            "2026-03-14",
            "2026-03-14T02:10:00.Z",
            "x026-03-14T02:10:00Z",
        ] {
            assert!(parse_iso8601(bad).is_none(), "{bad}");
        }
    }

    #[test]
    fn epochs_take_the_hdt_after_their_gga_and_refuse_bad_qualities() {
        let mut a = EpochAssembler::new(None);
        let lines = [
            "$GPRMC,123519,A,4807.038,N,01131.000,E,022.4,084.4,230394,003.1,W*6A",
            "$GPGGA,123519,4807.038,N,01131.000,E,1,08,0.9,545.4,M,46.9,M,,*47",
            "$HEHDT,274.07,T*19",
            "$GPGGA,123520,4807.038,N,01131.000,E,6,08,0.9,545.4,M,46.9,M,,*4A",
        ];
        let mut out = Vec::new();
        for l in lines {
            out.extend(a.push_line(l));
        }
        out.extend(a.finish());
        assert_eq!(out.len(), 2);
        assert_eq!(out[0].heading_deg, Some(274.07));
        assert!(out[0].position.is_some() && out[1].position.is_none());
        assert_eq!(a.refused_quality, 1);
        let d = UtcTime::from_date_and_seconds(1994, 3, 23, 12.0 * 3600.0 + 35.0 * 60.0 + 19.0);
        assert_eq!(out[0].time.unix_s, d.unix_s);
    }

    #[test]
    fn depth_csv_rows_and_errors() {
        let csv =
            "time_utc,depth_m\n2026-03-14T02:10:00.000Z,8.25\n\n2026-03-14T02:10:00.200Z,8.30\n";
        let mut r = DepthCsv::new(csv.as_bytes());
        assert_eq!(r.next_sample().unwrap().unwrap().depth_m, 8.25);
        assert_eq!(r.next_sample().unwrap().unwrap().depth_m, 8.30);
        assert_eq!(r.next_sample().unwrap(), None);
        let e = DepthCsv::new("".as_bytes()).next_sample().unwrap_err();
        assert!(e.message.contains("empty"), "{e}");
        let e = DepthCsv::new("t,d\n".as_bytes()).next_sample().unwrap_err();
        assert!(e.message.contains("time_utc"), "{e}");
        let e = DepthCsv::new("time_utc,depth_m\nyesterday,3\n".as_bytes())
            .next_sample()
            .unwrap_err();
        assert_eq!(e.line, 2);
    }
}

/// What [`run_offline`] saw of the capture.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OfflineRun {
    /// Frames pushed.
    pub frames: u64,
}

/// Runs a whole capture through `pipeline`: each WAV block is preceded by
/// the GNSS epochs and depth samples up to [`FEED_LOOKAHEAD_S`] past its
/// end, then the inputs are drained and the pipeline finished. `progress`
/// gets the frames read so far. Errors name the input: `("wav", …)`,
/// `("gnss", …)`, `("depth", …)`.
pub fn run_offline<R: std::io::Read + std::io::Seek, G: BufRead, D: BufRead>(
    pipeline: &mut Pipeline,
    wav: &mut crate::io::wav::CaptureReader<R>,
    feeds: &mut SideFeeds<G, D>,
    sink: &mut impl OutcomeSink,
    progress: &mut impl FnMut(u64),
) -> Result<OfflineRun, (&'static str, String)> {
    let rate = pipeline.config().clock.actual_rate_hz();
    loop {
        let block_s = wav.block_frames() as f64 / rate;
        let until = pipeline.audio_time().unix_s + block_s + FEED_LOOKAHEAD_S;
        feeds.feed_until(until, pipeline, sink)?;
        let block = wav.next_block().map_err(|e| ("wav", e.to_string()))?;
        let Some(block) = block else { break };
        match block {
            crate::io::wav::Block::I16(v) => pipeline.push_interleaved_i16(v, sink),
            crate::io::wav::Block::F32(v) => pipeline.push_interleaved_f32(v, sink),
        }
        progress(wav.frames_read());
    }
    feeds.feed_until(f64::INFINITY, pipeline, sink)?;
    pipeline.finish(sink);
    Ok(OfflineRun {
        frames: wav.frames_read(),
    })
}
