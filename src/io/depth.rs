//! The UUV's depth log: CSV with a header naming `time_utc` and `depth_m`.
//!
//! ```text
//! time_utc,depth_m
//! 2026-03-14T02:10:00.000Z,12.41
//! 2026-03-14T02:10:01.000Z,12.44
//! ```
//!
//! - Columns in any order, other columns ignored, fields trimmed, blank
//!   lines skipped; a `#` line is a comment.
//! - Times are ISO 8601: `YYYY-MM-DDTHH:MM:SS[.fff…]` (or a space for `T`),
//!   followed by `Z`, `+hh:mm` / `-hh:mm` (converted to UTC) or nothing
//!   (taken as UTC, as the column name says).
//! - Times must not go backwards; depths must be finite numbers (m, positive down).
//! - Every error names the file and the line ([`DepthLogError`]); a missing
//!   file, or one without any sample, is an error naming it.
//!
//! [`DepthReader`] streams the samples; [`DepthLog`] holds them all (a
//! depth log at 1 Hz is 3 600 rows an hour) and interpolates to a ping's time.

use crate::geo::time::days_from_civil;
use crate::geo::UtcTime;
use std::fmt;
use std::fs::File;
use std::io::{self, BufRead, BufReader};
use std::path::{Path, PathBuf};

/// One depth sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthSample {
    /// UTC time of the sample.
    pub time: UtcTime,
    /// Depth, m (positive down).
    pub depth_m: f64,
}

/// Why a depth log cannot be read.
#[derive(Debug)]
pub enum DepthLogError {
    /// The file cannot be opened or read.
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        source: io::Error,
    },
    /// The file has no header, or no sample after it.
    Empty {
        /// The file.
        path: PathBuf,
    },
    /// The header lacks a column.
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// `time_utc` or `depth_m`.
        column: &'static str,
    },
    /// A row has fewer fields than the header needs.
    ShortRow {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
    },
    /// A time is not ISO 8601.
    BadTime {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// The field.
        text: String,
    },
    /// A depth is not a finite number.
    BadDepth {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// The field.
        text: String,
    },
    /// A time is earlier than the one before.
    TimeGoesBack {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
    },
}

impl fmt::Display for DepthLogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            DepthLogError::Io { path, source } => {
                write!(f, "{}: cannot read the depth log: {source}", path.display())
            }
            DepthLogError::Empty { path } => write!(
                f,
                "{}: the depth log is empty (needs a header time_utc,depth_m and samples)",
                path.display()
            ),
            DepthLogError::MissingColumn { path, column } => write!(
                f,
                "{}:1: the header has no column {column} (needs time_utc,depth_m)",
                path.display()
            ),
            DepthLogError::ShortRow { path, line } => {
                write!(f, "{}:{line}: too few fields", path.display())
            }
            DepthLogError::BadTime { path, line, text } => write!(
                f,
                "{}:{line}: time_utc {text:?} is not ISO 8601 (e.g. 2026-03-14T02:10:00.013Z)",
                path.display()
            ),
            DepthLogError::BadDepth { path, line, text } => write!(
                f,
                "{}:{line}: depth_m {text:?} is not a finite number",
                path.display()
            ),
            DepthLogError::TimeGoesBack { path, line } => write!(
                f,
                "{}:{line}: time_utc is earlier than on the line before",
                path.display()
            ),
        }
    }
}

impl std::error::Error for DepthLogError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            DepthLogError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Parses an ISO 8601 UTC time: `YYYY-MM-DDTHH:MM:SS[.f…][Z|±hh:mm]`.
pub fn parse_iso8601_utc(s: &str) -> Option<UtcTime> {
    let b = s.as_bytes();
    if b.len() < 19 || b[4] != b'-' || b[7] != b'-' || !matches!(b[10], b'T' | b't' | b' ') {
        return None;
    }
    if b[13] != b':' || b[16] != b':' {
        return None;
    }
    let num = |r: std::ops::Range<usize>| -> Option<u32> {
        b[r].iter().try_fold(0u32, |a, &c| {
            c.is_ascii_digit().then(|| a * 10 + u32::from(c - b'0'))
        })
    };
    let (y, mo, d) = (num(0..4)?, num(5..7)?, num(8..10)?);
    let (h, mi, sec) = (num(11..13)?, num(14..16)?, num(17..19)?);
    let days = days_from_civil(i64::from(y), mo, d);
    if !(1..=12).contains(&mo)
        || d == 0
        || crate::geo::time::civil_from_days(days) != (i64::from(y), mo, d)
        || h > 23
        || mi > 59
        || sec > 60
    {
        return None;
    }
    let mut rest = &s[19..];
    let mut frac = 0.0;
    if let Some(r) = rest.strip_prefix(['.', ',']) {
        let n = r.bytes().take_while(u8::is_ascii_digit).count();
        if n == 0 {
            return None;
        }
        frac = format!("0.{}", &r[..n]).parse::<f64>().ok()?;
        rest = &r[n..];
    }
    let offset_s = match rest {
        "" | "Z" | "z" => 0.0,
        _ => {
            let o = rest.as_bytes();
            let sign = match o.first()? {
                b'+' => 1.0,
                b'-' => -1.0,
                _ => return None,
            };
            let (oh, om) = match o.len() {
                6 if o[3] == b':' => (&rest[1..3], &rest[4..6]),
                5 => (&rest[1..3], &rest[3..5]),
                3 => (&rest[1..3], "00"),
                _ => return None,
            };
            let (oh, om): (u32, u32) = (oh.parse().ok()?, om.parse().ok()?);
            if oh > 23 || om > 59 || !rest[1..].bytes().all(|c| c.is_ascii_digit() || c == b':') {
                return None;
            }
            sign * f64::from(oh * 3600 + om * 60)
        }
    };
    let sod = f64::from(h * 3600 + mi * 60 + sec) + frac - offset_s;
    Some(UtcTime::from_date_and_seconds(i64::from(y), mo, d, sod))
}

/// Streams the samples of a depth log.
pub struct DepthReader<R> {
    path: PathBuf,
    lines: io::Lines<R>,
    line_no: u64,
    time_col: usize,
    depth_col: usize,
    last: Option<UtcTime>,
    samples: u64,
}

impl DepthReader<BufReader<File>> {
    /// Opens `path` and reads its header.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, DepthLogError> {
        let path = path.as_ref();
        let file = File::open(path).map_err(|source| DepthLogError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        DepthReader::new(path, BufReader::new(file))
    }
}

impl<R: BufRead> DepthReader<R> {
    /// Reads the header from `reader`; `path` names the source in errors.
    pub fn new(path: impl AsRef<Path>, reader: R) -> Result<Self, DepthLogError> {
        let path = path.as_ref().to_path_buf();
        let mut lines = reader.lines();
        let mut line_no = 0;
        let header = loop {
            line_no += 1;
            match lines.next() {
                None => return Err(DepthLogError::Empty { path }),
                Some(Err(source)) => return Err(DepthLogError::Io { path, source }),
                Some(Ok(l)) if l.trim().is_empty() || l.trim_start().starts_with('#') => {}
                Some(Ok(l)) => break l,
            }
        };
        let cols: Vec<&str> = header
            .trim_start_matches('\u{feff}')
            .split(',')
            .map(str::trim)
            .collect();
        let find = |name: &'static str| {
            cols.iter()
                .position(|c| c.eq_ignore_ascii_case(name))
                .ok_or(DepthLogError::MissingColumn {
                    path: path.clone(),
                    column: name,
                })
        };
        let time_col = find("time_utc")?;
        let depth_col = find("depth_m")?;
        Ok(DepthReader {
            path,
            lines,
            line_no,
            time_col,
            depth_col,
            last: None,
            samples: 0,
        })
    }

    /// The next sample, `None` at the end (an error if there was none at all).
    pub fn next_sample(&mut self) -> Result<Option<DepthSample>, DepthLogError> {
        loop {
            self.line_no += 1;
            let line = match self.lines.next() {
                None if self.samples == 0 => {
                    return Err(DepthLogError::Empty {
                        path: self.path.clone(),
                    })
                }
                None => return Ok(None),
                Some(Err(source)) => {
                    return Err(DepthLogError::Io {
                        path: self.path.clone(),
                        source,
                    })
                }
                Some(Ok(l)) => l,
            };
            let t = line.trim();
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            let fields: Vec<&str> = t.split(',').map(str::trim).collect();
            let line_no = self.line_no;
            let (Some(ts), Some(ds)) = (fields.get(self.time_col), fields.get(self.depth_col))
            else {
                return Err(DepthLogError::ShortRow {
                    path: self.path.clone(),
                    line: line_no,
                });
            };
            let time = parse_iso8601_utc(ts).ok_or_else(|| DepthLogError::BadTime {
                path: self.path.clone(),
                line: line_no,
                text: ts.to_string(),
            })?;
            let depth_m = ds
                .parse::<f64>()
                .ok()
                .filter(|d| d.is_finite())
                .ok_or_else(|| DepthLogError::BadDepth {
                    path: self.path.clone(),
                    line: line_no,
                    text: ds.to_string(),
                })?;
            if self.last.is_some_and(|l| time.unix_s < l.unix_s) {
                return Err(DepthLogError::TimeGoesBack {
                    path: self.path.clone(),
                    line: line_no,
                });
            }
            self.last = Some(time);
            self.samples += 1;
            return Ok(Some(DepthSample { time, depth_m }));
        }
    }
}

/// A whole depth log, for interpolation.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthLog {
    samples: Vec<DepthSample>,
}

impl DepthLog {
    /// Reads the whole log at `path`.
    pub fn read(path: impl AsRef<Path>) -> Result<Self, DepthLogError> {
        Self::from_depth_reader(DepthReader::open(path)?)
    }

    /// Reads a whole log from `reader` (`path` names it in errors).
    pub fn from_reader(
        path: impl AsRef<Path>,
        reader: impl BufRead,
    ) -> Result<Self, DepthLogError> {
        Self::from_depth_reader(DepthReader::new(path, reader)?)
    }

    fn from_depth_reader<R: BufRead>(mut r: DepthReader<R>) -> Result<Self, DepthLogError> {
        let mut samples = Vec::new();
        while let Some(s) = r.next_sample()? {
            samples.push(s);
        }
        Ok(DepthLog { samples })
    }

    /// The samples, in time order (never empty).
    pub fn samples(&self) -> &[DepthSample] {
        &self.samples
    }

    /// The first and last sample times.
    pub fn span(&self) -> (UtcTime, UtcTime) {
        let n = self.samples.len();
        (self.samples[0].time, self.samples[n - 1].time)
    }

    /// The depth at `time`, linearly interpolated between the two samples
    /// around it; `None` outside the log or when those samples are more
    /// than `max_gap_s` apart (a sample exactly at `time` is used as is).
    pub fn depth_at(&self, time: UtcTime, max_gap_s: f64) -> Option<f64> {
        let t = time.unix_s;
        let k = self.samples.partition_point(|s| s.time.unix_s < t);
        let after = self.samples.get(k)?;
        if after.time.unix_s == t {
            return Some(after.depth_m);
        }
        let before = self.samples.get(k.checked_sub(1)?)?;
        let gap = after.time.unix_s - before.time.unix_s;
        if gap > max_gap_s {
            return None;
        }
        let w = (t - before.time.unix_s) / gap;
        Some(before.depth_m + w * (after.depth_m - before.depth_m))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn log(text: &str) -> Result<DepthLog, DepthLogError> {
        DepthLog::from_reader("dive.csv", text.as_bytes())
    }

    #[test]
    fn iso8601_forms() {
        let t = parse_iso8601_utc("2026-03-14T02:10:00.013Z").unwrap();
        let want = UtcTime::from_date_and_seconds(2026, 3, 14, 7800.013).unix_s;
        assert!((t.unix_s - want).abs() < 1e-6);
        assert_eq!(
            parse_iso8601_utc("2026-03-14 04:10:00+02:00")
                .unwrap()
                .unix_s,
            UtcTime::from_date_and_seconds(2026, 3, 14, 7800.0).unix_s
        );
        assert_eq!(
            parse_iso8601_utc("2026-03-13T21:10:00-0500")
                .unwrap()
                .unix_s,
            UtcTime::from_date_and_seconds(2026, 3, 14, 7800.0).unix_s
        );
        assert!(parse_iso8601_utc("2026-03-14T02:10:00").is_some());
        for bad in [
            "2026-02-30T00:00:00Z",
            "2026-03-14T24:00:00Z",
            "2026-03-14T02:10:00.Z",
            "2026-03-14T02:10:00Q",
            "14/03/2026 02:10:00",
            "",
        ] {
            assert!(parse_iso8601_utc(bad).is_none(), "{bad}");
        }
    }

    #[test]
    fn reads_interpolates_and_respects_gaps() {
        let l = log("# UUV depth\ndepth_m, time_utc ,temp\n12.0,2026-03-14T02:10:00Z,4\n\n14.0,2026-03-14T02:10:02Z,4\n20.0,2026-03-14T02:10:12Z,4\n").unwrap();
        assert_eq!(l.samples().len(), 3);
        let at = |s: f64| UtcTime::from_date_and_seconds(2026, 3, 14, 7800.0 + s);
        assert_eq!(l.depth_at(at(1.0), 5.0), Some(13.0));
        assert_eq!(l.depth_at(at(2.0), 5.0), Some(14.0));
        assert_eq!(l.depth_at(at(7.0), 5.0), None, "10 s gap > 5 s");
        assert_eq!(l.depth_at(at(7.0), 10.0), Some(17.0));
        assert_eq!(l.depth_at(at(-1.0), 5.0), None);
        assert_eq!(l.depth_at(at(13.0), 5.0), None);
    }

    #[test]
    fn errors_name_file_and_line() {
        let e = log("").unwrap_err();
        assert!(matches!(e, DepthLogError::Empty { .. }), "{e}");
        assert!(e.to_string().contains("dive.csv"));
        let e = log("time_utc,depth_m\n").unwrap_err();
        assert!(matches!(e, DepthLogError::Empty { .. }));
        let e = log("time,depth\n").unwrap_err();
        assert!(matches!(
            e,
            DepthLogError::MissingColumn {
                column: "time_utc",
                ..
            }
        ));
        let e =
            log("time_utc,depth_m\n2026-03-14T02:10:00Z,1\n2026-03-14T02:10:0xZ,1\n").unwrap_err();
        assert!(matches!(e, DepthLogError::BadTime { line: 3, .. }), "{e}");
        assert!(e.to_string().starts_with("dive.csv:3:"), "{e}");
        let e = log("time_utc,depth_m\n2026-03-14T02:10:00Z,nan\n").unwrap_err();
        assert!(matches!(e, DepthLogError::BadDepth { line: 2, .. }));
        let e = log("time_utc,depth_m\n2026-03-14T02:10:00Z\n").unwrap_err();
        assert!(matches!(e, DepthLogError::ShortRow { line: 2, .. }));
        let e =
            log("time_utc,depth_m\n2026-03-14T02:10:01Z,1\n2026-03-14T02:10:00Z,1\n").unwrap_err();
        assert!(matches!(e, DepthLogError::TimeGoesBack { line: 3, .. }));
        let e = DepthLog::read("/nonexistent/dive.csv").unwrap_err();
        assert!(matches!(e, DepthLogError::Io { .. }));
        assert!(e.to_string().contains("/nonexistent/dive.csv"));
    }
}
