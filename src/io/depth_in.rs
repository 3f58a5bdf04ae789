//! `--depth`: the UUV's depth from a file, UDP, its autopilot over MAVLink,
//! or a constant.
//!
//! - `file:X.csv`: a header line, then `time,depth_m` rows; `time` is POSIX
//!   seconds or ISO 8601 UTC. [`DepthTable::depth_at`] interpolates
//!   linearly between the samples around a time and refuses a time further
//!   than `max_gap_s` from both neighbours (stale depth is never invented).
//! - `udp:ADDR`: datagrams holding one number, the depth in m.
//! - `mavlink:udp:ADDR`: MAVLink 2 frames from the UUV's autopilot; depth
//!   from `VFR_HUD.alt` or `GLOBAL_POSITION_INT.relative_alt`
//!   ([`super::mav::depth_from_message`]).
//! - `const:M`: a fixed depth (bench tests, a UUV at a known depth).
//!
//! The live kinds run on their own thread and keep only the latest value
//! with its receive time ([`DepthFeed`]).

use super::endpoint::Endpoint;
use super::gpsd::parse_iso8601_utc;
use crate::geo::UtcTime;
use std::fmt;
use std::net::{SocketAddr, UdpSocket};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A depth file that could not be read.
#[derive(Debug)]
pub struct DepthFileError {
    /// The file.
    pub path: String,
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for DepthFileError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "depth file {} line {}: {}",
            self.path, self.line, self.reason
        )
    }
}

impl std::error::Error for DepthFileError {}

/// Depth samples from a file, sorted by time.
#[derive(Clone, Debug)]
pub struct DepthTable {
    t_s: Vec<f64>,
    depth_m: Vec<f64>,
}

impl DepthTable {
    /// Reads `time,depth_m` rows after a header line.
    pub fn read(path: &Path) -> Result<Self, DepthFileError> {
        let name = path.display().to_string();
        let err = |line, reason: String| DepthFileError {
            path: name.clone(),
            line,
            reason,
        };
        let text = std::fs::read_to_string(path).map_err(|e| err(0, e.to_string()))?;
        let (mut t_s, mut depth_m) = (Vec::new(), Vec::new());
        for (i, line) in text.lines().enumerate().skip(1) {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let mut f = line.split(',');
            let (Some(t), Some(d)) = (f.next(), f.next()) else {
                return Err(err(i + 1, "expected time,depth_m".into()));
            };
            let t = t.trim();
            let t = t
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .or_else(|| parse_iso8601_utc(t).map(|u| u.unix_s))
                .ok_or_else(|| {
                    err(
                        i + 1,
                        format!("time {t:?} is neither POSIX seconds nor ISO 8601"),
                    )
                })?;
            let d = d
                .trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| err(i + 1, format!("depth_m {d:?} is not a number")))?;
            if t_s.last().is_some_and(|&last| t <= last) {
                return Err(err(i + 1, "times must increase".into()));
            }
            t_s.push(t);
            depth_m.push(d);
        }
        if t_s.is_empty() {
            return Err(err(1, "no depth samples".into()));
        }
        Ok(DepthTable { t_s, depth_m })
    }

    /// Depth at `t`, linear between neighbours; `None` when `t` is outside
    /// the samples or more than `max_gap_s` from the nearer neighbour.
    pub fn depth_at(&self, t: UtcTime, max_gap_s: f64) -> Option<f64> {
        let x = t.unix_s;
        let i = self.t_s.partition_point(|&s| s <= x);
        if i == 0 {
            return ((self.t_s[0] - x) <= max_gap_s).then_some(self.depth_m[0]);
        }
        if i == self.t_s.len() {
            let j = i - 1;
            return ((x - self.t_s[j]) <= max_gap_s).then_some(self.depth_m[j]);
        }
        let (t0, t1) = (self.t_s[i - 1], self.t_s[i]);
        if (x - t0).min(t1 - x) > max_gap_s {
            return None;
        }
        let w = (x - t0) / (t1 - t0);
        Some(self.depth_m[i - 1] + w * (self.depth_m[i] - self.depth_m[i - 1]))
    }
}

/// Latest live depth.
#[derive(Clone, Copy, Debug, Default)]
pub struct DepthState {
    /// Latest depth, m.
    pub depth_m: Option<f64>,
    /// When it arrived.
    pub received: Option<Instant>,
    /// Datagrams/messages that held no depth.
    pub ignored: u64,
    /// Datagrams that were not a number / not MAVLink.
    pub bad: u64,
}

/// A live depth source (`udp:` or `mavlink:udp:`) on its own thread.
pub struct DepthFeed {
    state: Arc<Mutex<DepthState>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

fn parse_number(b: &[u8]) -> Option<f64> {
    std::str::from_utf8(b)
        .ok()?
        .trim()
        .parse::<f64>()
        .ok()
        .filter(|v| v.is_finite())
}

fn decode_mavlink(b: &[u8]) -> (Option<f64>, bool) {
    use mavlink::common::MavMessage;
    let mut r = mavlink::peek_reader::PeekReader::new(b);
    let mut depth = None;
    let mut any = false;
    while let Ok((_, msg)) = mavlink::read_v2_msg::<MavMessage, _>(&mut r) {
        any = true;
        if let Some(d) = super::mav::depth_from_message(&msg) {
            depth = Some(d);
        }
    }
    (depth, any)
}

impl DepthFeed {
    /// Listens on `addr`; `mavlink` selects MAVLink frames, else numbers.
    pub fn spawn(addr: SocketAddr, mavlink: bool) -> std::io::Result<Self> {
        let sock = UdpSocket::bind(addr)?;
        sock.set_read_timeout(Some(Duration::from_millis(100)))?;
        let state = Arc::new(Mutex::new(DepthState::default()));
        let stop = Arc::new(AtomicBool::new(false));
        let (st, sp) = (state.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("depth-in".into())
            .spawn(move || {
                let mut buf = [0u8; 2048];
                while !sp.load(Ordering::Relaxed) {
                    let Ok(n) = sock.recv(&mut buf) else { continue };
                    let (d, understood) = if mavlink {
                        decode_mavlink(&buf[..n])
                    } else {
                        let d = parse_number(&buf[..n]);
                        (d, d.is_some())
                    };
                    let mut s = st.lock().unwrap_or_else(|p| p.into_inner());
                    match (d, understood) {
                        (Some(d), _) => {
                            s.depth_m = Some(d);
                            s.received = Some(Instant::now());
                        }
                        (None, true) => s.ignored += 1,
                        (None, false) => s.bad += 1,
                    }
                }
            })?;
        Ok(DepthFeed {
            state,
            stop,
            thread: Some(thread),
        })
    }

    /// A copy of the current state.
    pub fn snapshot(&self) -> DepthState {
        *self.state.lock().unwrap_or_else(|p| p.into_inner())
    }
}

impl Drop for DepthFeed {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Any depth input.
pub enum DepthSource {
    /// A fixed depth, m.
    Const(f64),
    /// A recorded table.
    File(DepthTable),
    /// A live feed.
    Live(DepthFeed),
}

impl DepthSource {
    /// Opens the source for an endpoint (`file:`, `udp:`, `mavlink:udp:`, `const:`).
    pub fn open(ep: &Endpoint) -> Result<Self, Box<dyn std::error::Error + Send + Sync>> {
        Ok(match ep {
            Endpoint::Const(d) => DepthSource::Const(*d),
            Endpoint::File(p) => DepthSource::File(DepthTable::read(p)?),
            Endpoint::Udp(a) => DepthSource::Live(DepthFeed::spawn(*a, false)?),
            Endpoint::MavlinkUdp(a) => DepthSource::Live(DepthFeed::spawn(*a, true)?),
            other => return Err(format!("{other:?} is not a depth source").into()),
        })
    }

    /// Depth for a ping at `t`: from the table at `t`, or the live value
    /// when it is at most `max_age_s` old at `now`. `None` = stale/missing.
    pub fn depth_at(&self, t: UtcTime, now: Instant, max_age_s: f64) -> Option<f64> {
        match self {
            DepthSource::Const(d) => Some(*d),
            DepthSource::File(tab) => tab.depth_at(t, max_age_s),
            DepthSource::Live(feed) => {
                let s = feed.snapshot();
                let age = now.saturating_duration_since(s.received?).as_secs_f64();
                (age <= max_age_s).then_some(s.depth_m?)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Result<DepthTable, DepthFileError> {
        let p = std::env::temp_dir().join(format!(
            "tb_depth_{}_{}.csv",
            std::process::id(),
            text.len()
        ));
        std::fs::write(&p, text).unwrap();
        let r = DepthTable::read(&p);
        std::fs::remove_file(&p).unwrap();
        r
    }

    #[test]
    fn interpolates_and_refuses_gaps() {
        let t = table("time,depth_m\n100,10\n101,12\n2026-12-17T00:00:00Z,5\n").unwrap();
        let at = |x: f64| t.depth_at(UtcTime { unix_s: x }, 2.0);
        assert_eq!(at(100.5), Some(11.0));
        assert_eq!(at(99.0), Some(10.0));
        assert_eq!(at(96.0), None);
        assert_eq!(at(1000.0), None); // between 101 and 2026: far from both
    }

    #[test]
    fn bad_rows_name_the_line() {
        let e = table("time,depth_m\n100,10\n101,deep\n").unwrap_err();
        assert_eq!(e.line, 3);
        assert!(e.reason.contains("deep"));
        let e = table("time,depth_m\n100,10\n100,11\n").unwrap_err();
        assert!(e.reason.contains("increase"));
        assert!(table("time,depth_m\n").is_err());
    }
}
