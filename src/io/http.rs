//! `--http 127.0.0.1:8080`: the JSON API and the live page.
//!
//! | path | content |
//! |---|---|
//! | `GET /api/v1/position` | the UUV: valid, ping, time of validity, lat, lon, depth, 1σ horizontal/vertical, method, the reason when not valid, local north/east |
//! | `GET /api/v1/buoy` | the buoy: GNSS position/quality/age, heading, controller state, thrust |
//! | `GET /api/v1/ranges` | latest ρ, SNR and quality per channel, and a short history |
//! | `GET /api/v1/status` | input ages, clock/PPS state, sample-rate error, xruns, counters, warnings |
//! | `GET /api/v1/tracks` | buoy and UUV tracks in local metres (for the page) |
//! | `GET /` | the live page (HTML + inline script, no external assets) |
//!
//! The runtime writes a [`LiveView`]; the server thread only reads it
//! (one mutex, held for a copy or a serialisation). Histories are bounded
//! rings, so the view's memory is fixed.

use crate::geo::ecef::{ecef_delta_to_ned, geodetic_to_ecef};
use crate::geo::{Ellipsoid, FixKind};
use crate::io::outcome::PingOutcome;
use serde::Serialize;
use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

/// The live page, compiled into the binary.
pub const PAGE_HTML: &str = include_str!("../../assets/web/index.html");

/// Points kept per track / history (≈ 10 min at one ping per second).
pub const HISTORY_LEN: usize = 600;

/// `/api/v1/position`.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct PositionView {
    /// A valid fix from the latest ping.
    pub valid: bool,
    /// Latest ping index (with or without a fix).
    pub ping: Option<u64>,
    /// Time of validity of the latest ping (ISO 8601 UTC).
    pub time_of_validity: Option<String>,
    /// The same as POSIX seconds.
    pub time_of_validity_unix_s: Option<f64>,
    /// UUV latitude, degrees (null without a valid fix).
    pub lat_deg: Option<f64>,
    /// UUV longitude, degrees.
    pub lon_deg: Option<f64>,
    /// UUV depth, m.
    pub depth_m: Option<f64>,
    /// 1σ horizontal accuracy (DRMS), m.
    pub horizontal_sigma_m: Option<f64>,
    /// 1σ vertical accuracy, m.
    pub vertical_sigma_m: Option<f64>,
    /// How the fix was made (`acoustic_measured`, `acoustic_filtered`).
    pub method: Option<String>,
    /// Why the latest ping has no valid fix (plain words).
    pub reason: Option<String>,
    /// Local north of the origin, m.
    pub north_m: Option<f64>,
    /// Local east of the origin, m.
    pub east_m: Option<f64>,
}

/// `/api/v1/buoy`.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct BuoyView {
    /// A current GNSS fix is available.
    pub gnss_valid: bool,
    /// Antenna latitude, degrees.
    pub lat_deg: Option<f64>,
    /// Antenna longitude, degrees.
    pub lon_deg: Option<f64>,
    /// GGA quality.
    pub quality: Option<u8>,
    /// Age of the GNSS fix, s.
    pub gnss_age_s: Option<f64>,
    /// True heading, degrees.
    pub heading_deg: Option<f64>,
    /// Controller state (`WAIT`, `CAPTURE`, `TRACK`, `SYNC`).
    pub controller_state: Option<String>,
    /// Left thrust [−1, 1].
    pub thrust_left: Option<f64>,
    /// Right thrust [−1, 1].
    pub thrust_right: Option<f64>,
    /// Local north of the origin, m.
    pub north_m: Option<f64>,
    /// Local east of the origin, m.
    pub east_m: Option<f64>,
}

/// One channel's latest range.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct ChannelRange {
    /// `A`, `B`, `C`.
    pub channel: String,
    /// Range ρ, m (null when not detected).
    pub range_m: Option<f64>,
    /// SNR, dB.
    pub snr_db: Option<f64>,
    /// Quality word of the detection (`good`, `doubtful`, `missing`, …).
    pub quality: String,
}

/// One ping in the range history.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct RangeSample {
    /// Ping index.
    pub ping: u64,
    /// ρ per channel, m.
    pub range_m: [Option<f64>; 3],
    /// SNR per channel, dB.
    pub snr_db: [Option<f64>; 3],
}

/// `/api/v1/ranges`.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct RangesView {
    /// Latest ping index.
    pub ping: Option<u64>,
    /// Per channel.
    pub channels: Vec<ChannelRange>,
    /// The last pings, oldest first.
    pub history: VecDeque<RangeSample>,
}

/// One input's health.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct InputView {
    /// `audio`, `gnss`, `depth`.
    pub name: String,
    /// The endpoint given.
    pub source: String,
    /// Seconds since its last data (null: never).
    pub age_s: Option<f64>,
    /// Within its allowed age.
    pub ok: bool,
}

/// Clock and PPS state.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct ClockView {
    /// How sample 0 is mapped to UTC (`iso`, `pps`, `wall`).
    pub mode: String,
    /// UTC of sample 0 (ISO 8601).
    pub audio_start: Option<String>,
    /// PPS locked (null when no PPS channel is configured).
    pub pps_locked: Option<bool>,
    /// Sample-rate error estimate, ppm (null when not measured).
    pub sample_rate_error_ppm: Option<f64>,
}

/// `/api/v1/status`.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct StatusView {
    /// Seconds since start.
    pub uptime_s: f64,
    /// Per input.
    pub inputs: Vec<InputView>,
    /// Clock.
    pub clock: ClockView,
    /// Audio overruns / dropped blocks.
    pub xruns: u64,
    /// Audio frames lost.
    pub lost_frames: u64,
    /// Pings seen.
    pub pings: u64,
    /// Pings with a valid fix.
    pub fixes: u64,
    /// Pings without, by reason.
    pub no_fix: std::collections::BTreeMap<String, u64>,
    /// Output messages sent / dropped per output.
    pub outputs: std::collections::BTreeMap<String, [u64; 2]>,
    /// Current warnings in plain words.
    pub warnings: Vec<String>,
}

/// `/api/v1/tracks`: local metres (north, east) of the origin.
#[derive(Clone, Debug, Default, Serialize, PartialEq)]
pub struct TracksView {
    /// The origin (first buoy fix) as `[lat, lon]`.
    pub origin: Option<[f64; 2]>,
    /// Buoy track `[north, east]`.
    pub buoy: VecDeque<[f64; 2]>,
    /// UUV track `[north, east]` (valid fixes only).
    pub uuv: VecDeque<[f64; 2]>,
}

/// Everything the server shows.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ViewState {
    /// UUV.
    pub position: PositionView,
    /// Buoy.
    pub buoy: BuoyView,
    /// Ranges.
    pub ranges: RangesView,
    /// Status.
    pub status: StatusView,
    /// Tracks.
    pub tracks: TracksView,
    #[serde(skip)]
    origin_ecef: Option<[f64; 3]>,
}

fn push_bounded<T>(q: &mut VecDeque<T>, v: T) {
    if q.len() == HISTORY_LEN {
        q.pop_front();
    }
    q.push_back(v);
}

impl ViewState {
    /// Local (north, east) of a position from the origin (the first
    /// position given sets it), m, exact on the WGS84 ellipsoid.
    pub fn local_ne(&mut self, lat_deg: f64, lon_deg: f64) -> [f64; 2] {
        let ell = Ellipsoid::WGS84;
        let p = geodetic_to_ecef(&ell, lat_deg, lon_deg, 0.0);
        let o = *self.origin_ecef.get_or_insert(p);
        if self.tracks.origin.is_none() {
            self.tracks.origin = Some([lat_deg, lon_deg]);
        }
        let [olat, olon] = self.tracks.origin.unwrap_or([lat_deg, lon_deg]);
        let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
        let ned = ecef_delta_to_ned(olat, olon, d);
        [ned[0], ned[1]]
    }

    /// Appends a buoy position to its track (and sets the buoy's local n/e).
    pub fn push_buoy(&mut self, lat_deg: f64, lon_deg: f64) {
        let ne = self.local_ne(lat_deg, lon_deg);
        self.buoy.north_m = Some(ne[0]);
        self.buoy.east_m = Some(ne[1]);
        push_bounded(&mut self.tracks.buoy, ne);
    }

    /// Appends a valid UUV fix to its track (and sets its local n/e).
    pub fn push_uuv(&mut self, lat_deg: f64, lon_deg: f64) {
        let ne = self.local_ne(lat_deg, lon_deg);
        self.position.north_m = Some(ne[0]);
        self.position.east_m = Some(ne[1]);
        push_bounded(&mut self.tracks.uuv, ne);
    }

    /// Records one ping's outcome: the position view (a no-fix clears the
    /// position and says why: the last fix is never shown as current),
    /// the UUV track, and the ping counters.
    pub fn record_outcome(&mut self, outcome: &PingOutcome) {
        let t = outcome.time_of_validity();
        let mut iso = String::new();
        let iso = t.and_then(|t| t.parts().write_iso8601(&mut iso).ok().map(|_| iso));
        self.status.pings += 1;
        let p = &mut self.position;
        *p = PositionView {
            ping: Some(outcome.ping()),
            time_of_validity: iso,
            time_of_validity_unix_s: t.map(|t| t.unix_s),
            ..PositionView::default()
        };
        match outcome {
            PingOutcome::Fix(f) => {
                self.status.fixes += 1;
                p.valid = true;
                p.lat_deg = Some(f.position.lat_deg);
                p.lon_deg = Some(f.position.lon_deg);
                p.depth_m = Some(f.depth_m);
                p.horizontal_sigma_m = Some(f.horizontal_sigma_m);
                p.vertical_sigma_m = Some(f.vertical_sigma_m);
                p.method = Some(
                    match f.kind {
                        FixKind::Measured => "acoustic_measured",
                        FixKind::Filtered => "acoustic_filtered",
                    }
                    .to_string(),
                );
                self.push_uuv(f.position.lat_deg, f.position.lon_deg);
            }
            PingOutcome::NoFix { reason, .. } => {
                p.reason = Some(reason.describe().to_string());
                *self
                    .status
                    .no_fix
                    .entry(reason.as_str().to_string())
                    .or_insert(0) += 1;
            }
        }
    }

    /// Appends a ping's ranges to the history.
    pub fn push_ranges(&mut self, s: RangeSample) {
        push_bounded(&mut self.ranges.history, s);
    }
}

/// The view shared between the runtime and the server.
#[derive(Default)]
pub struct LiveView {
    state: Mutex<ViewState>,
}

impl LiveView {
    /// An empty view.
    pub fn new() -> Arc<Self> {
        Arc::new(LiveView::default())
    }

    /// Changes the view.
    pub fn update<T>(&self, f: impl FnOnce(&mut ViewState) -> T) -> T {
        f(&mut self.state.lock().unwrap_or_else(|p| p.into_inner()))
    }

    /// The JSON body for an API path, `None` for an unknown path.
    pub fn json(&self, path: &str) -> Option<String> {
        let s = self.state.lock().unwrap_or_else(|p| p.into_inner());
        let r = match path {
            "/api/v1/position" => serde_json::to_string(&s.position),
            "/api/v1/buoy" => serde_json::to_string(&s.buoy),
            "/api/v1/ranges" => serde_json::to_string(&s.ranges),
            "/api/v1/status" => serde_json::to_string(&s.status),
            "/api/v1/tracks" => serde_json::to_string(&s.tracks),
            _ => return None,
        };
        // Serialising plain data with finite-or-null fields cannot fail;
        // should it, the client gets a JSON error object, not a panic.
        Some(r.unwrap_or_else(|e| format!("{{\"error\":\"{e}\"}}")))
    }
}

/// Longest request head read (request line + headers).
const MAX_REQUEST_BYTES: usize = 8 << 10;

/// Per-connection read/write timeout: one slow or silent client holds the
/// (single) server thread at most this long.
const CLIENT_TIMEOUT: Duration = Duration::from_secs(2);

/// The HTTP server thread: `std::net`, one connection at a time, HTTP/1.1
/// with `Connection: close` (the page polls a few small JSON bodies twice
/// a second; no keep-alive state to leak).
pub struct HttpServer {
    addr: SocketAddr,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl HttpServer {
    /// Serves `view` on `addr` (port 0 picks a free one: see
    /// [`HttpServer::addr`]).
    pub fn start(addr: SocketAddr, view: Arc<LiveView>) -> io::Result<Self> {
        let listener = TcpListener::bind(addr)
            .map_err(|e| io::Error::new(e.kind(), format!("HTTP server on {addr}: {e}")))?;
        listener.set_nonblocking(true)?;
        let addr = listener.local_addr()?;
        let stop = Arc::new(AtomicBool::new(false));
        let sp = stop.clone();
        let thread = std::thread::Builder::new()
            .name("http".into())
            .spawn(move || {
                while !sp.load(Ordering::Relaxed) {
                    match listener.accept() {
                        Ok((stream, _)) => {
                            // Errors are the client's (hung up, timed out).
                            let _ = serve(stream, &view);
                        }
                        Err(_) => std::thread::sleep(Duration::from_millis(10)),
                    }
                }
            })?;
        Ok(HttpServer {
            addr,
            stop,
            thread: Some(thread),
        })
    }

    /// The bound address.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl Drop for HttpServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// Reads one request head and answers it.
fn serve(mut stream: TcpStream, view: &LiveView) -> io::Result<()> {
    stream.set_nonblocking(false)?;
    stream.set_read_timeout(Some(CLIENT_TIMEOUT))?;
    stream.set_write_timeout(Some(CLIENT_TIMEOUT))?;
    let mut head = Vec::with_capacity(1024);
    let mut buf = [0u8; 1024];
    while !head.windows(4).any(|w| w == b"\r\n\r\n") {
        let n = stream.read(&mut buf)?;
        if n == 0 {
            return Ok(());
        }
        head.extend_from_slice(&buf[..n]);
        if head.len() > MAX_REQUEST_BYTES {
            return respond(&mut stream, 431, "text/plain", b"request head too large\n");
        }
    }
    let line = head.split(|&b| b == b'\r').next().unwrap_or(&[]);
    let line = std::str::from_utf8(line).unwrap_or("");
    let mut parts = line.split(' ');
    let (method, target) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    let path = target.split('?').next().unwrap_or("");
    if method != "GET" {
        return respond(&mut stream, 405, "text/plain", b"only GET\n");
    }
    if path == "/" || path == "/index.html" {
        return respond(
            &mut stream,
            200,
            "text/html; charset=utf-8",
            PAGE_HTML.as_bytes(),
        );
    }
    match view.json(path) {
        Some(body) => respond(&mut stream, 200, "application/json", body.as_bytes()),
        None => respond(&mut stream, 404, "text/plain", b"not found\n"),
    }
}

fn respond(stream: &mut TcpStream, code: u16, content_type: &str, body: &[u8]) -> io::Result<()> {
    let reason = match code {
        200 => "OK",
        404 => "Not Found",
        405 => "Method Not Allowed",
        _ => "Request Header Fields Too Large",
    };
    write!(
        stream,
        "HTTP/1.1 {code} {reason}\r\nContent-Type: {content_type}\r\nContent-Length: {}\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n",
        body.len()
    )?;
    stream.write_all(body)?;
    stream.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn local_metres_and_bounded_tracks() {
        let mut v = ViewState::default();
        v.push_buoy(-33.9, 151.2);
        // 0.001° of latitude ≈ 110.9 m at 34°S (meridian radius).
        v.push_uuv(-33.899, 151.2);
        let n = v.position.north_m.unwrap();
        assert!((n - 110.92).abs() < 0.05, "{n}");
        assert!(v.position.east_m.unwrap().abs() < 1e-6);
        for _ in 0..(HISTORY_LEN + 10) {
            v.push_buoy(-33.9, 151.2);
        }
        assert_eq!(v.tracks.buoy.len(), HISTORY_LEN);
    }
}
