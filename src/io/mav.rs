//! MAVLink at the edges (`mavlink` crate, dialect `common`, MAVLink 2 with
//! message extensions so `GPS_INPUT` carries `yaw`):
//!
//! - [`gps_input`]: a ping's outcome as `GPS_INPUT` for ArduSub
//!   (`GPS_TYPE=14`): sent for every ping; `fix_type` 0 without a valid
//!   fix; `horiz_accuracy`/`vert_accuracy` = the fix's 1σ; `time_week` and
//!   `time_week_ms` = the ping's emission time in GPS time; `ignore_flags`
//!   for what is not estimated (DOPs, velocities, speed accuracy; the
//!   altitude and accuracies too when there is no fix).
//! - [`manual_control`]: the buoy controller's thrust as `MANUAL_CONTROL`.
//! - [`depth_from_message`]: the UUV's depth from its own autopilot
//!   (`VFR_HUD.alt`, ArduSub's depth as a negative altitude).
//! - [`MavlinkUdpSink`]: frames to a UDP address with one sequence counter.

use super::net::{MessageSink, SinkCounters, UdpSink};
use super::outcome::PingOutcome;
use crate::control::ThrusterCommand;
use crate::geo::UtcTime;
use mavlink::common::{GpsInputIgnoreFlags, MavMessage, GPS_INPUT_DATA, MANUAL_CONTROL_DATA};
use mavlink::MavHeader;
use std::io;
use std::net::SocketAddr;

/// GPS time − UTC, s: the leap seconds inserted since the GPS epoch
/// (1980-01-06), 18 since 2017-01-01 (IERS Bulletin C: none announced
/// since). Update when the IERS announces one.
pub const GPS_MINUS_UTC_S: f64 = 18.0;

/// The GPS epoch 1980-01-06T00:00:00 UTC as POSIX seconds.
pub const GPS_EPOCH_UNIX_S: f64 = 315_964_800.0;

/// Seconds in a GPS week.
const WEEK_S: f64 = 604_800.0;

/// `(week, ms of week)` of a UTC instant in GPS time (UTC + [`GPS_MINUS_UTC_S`]),
/// the ms rounded to the nearest millisecond. `None` before the GPS epoch.
pub fn gps_week_ms(t: UtcTime) -> Option<(u16, u32)> {
    let gps_s = t.unix_s - GPS_EPOCH_UNIX_S + GPS_MINUS_UTC_S;
    if gps_s.is_nan() || gps_s < 0.0 {
        return None;
    }
    let total_ms = (gps_s * 1000.0).round() as u64;
    let week_ms = (WEEK_S as u64) * 1000;
    let week = total_ms / week_ms;
    Some((u16::try_from(week).ok()?, (total_ms % week_ms) as u32))
}

/// MAVLink yaw in centidegrees where 0 means "no yaw": `None` → 0; north
/// → 36000; else the heading in (0, 36000).
pub fn mavlink_yaw_cdeg(heading_deg: Option<f64>) -> u16 {
    match heading_deg {
        Some(h) if h.is_finite() => {
            let c = (h.rem_euclid(360.0) * 100.0).round() as u32 % 36_000;
            if c == 0 {
                36_000
            } else {
                c as u16
            }
        }
        _ => 0,
    }
}

/// Options of the `GPS_INPUT` stream.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GpsInputConfig {
    /// `gps_id` (ArduPilot GPS instance, 0 = the first).
    pub gps_id: u8,
    /// `satellites_visible` reported with a valid fix. An acoustic fix has
    /// no satellites; ArduPilot's EKF GPS checks want ≥ 6 before it uses a
    /// GPS, so integrators set this to the buoy receiver's count or relax
    /// `EK3_GPS_CHECK` (see docs/run.md). 0 by default: nothing invented.
    pub satellites_visible: u8,
}

/// A ping's outcome as `GPS_INPUT`. `emission` is the ping's emission time
/// (UTC) when known (for a fix it is the time of validity); `uuv_yaw_deg`
/// the UUV's heading if known (the tracker does not estimate it: `None`).
pub fn gps_input(
    outcome: &PingOutcome,
    uuv_yaw_deg: Option<f64>,
    cfg: &GpsInputConfig,
) -> GPS_INPUT_DATA {
    let not_estimated = GpsInputIgnoreFlags::GPS_INPUT_IGNORE_FLAG_HDOP
        | GpsInputIgnoreFlags::GPS_INPUT_IGNORE_FLAG_VDOP
        | GpsInputIgnoreFlags::GPS_INPUT_IGNORE_FLAG_VEL_HORIZ
        | GpsInputIgnoreFlags::GPS_INPUT_IGNORE_FLAG_VEL_VERT
        | GpsInputIgnoreFlags::GPS_INPUT_IGNORE_FLAG_SPEED_ACCURACY;
    let t = outcome.time_of_validity();
    let (time_week, time_week_ms) = t.and_then(gps_week_ms).unwrap_or((0, 0));
    let time_usec = t
        .map(|t| (t.unix_s * 1e6).round())
        .filter(|us| *us >= 0.0)
        .map_or(0, |us| us as u64);
    // "If unknown, set to: UINT16_MAX" (common.xml).
    let unknown_dop = f32::from(u16::MAX);
    let mut m = GPS_INPUT_DATA {
        time_usec,
        gps_id: cfg.gps_id,
        ignore_flags: not_estimated,
        time_week_ms,
        time_week,
        fix_type: 0,
        lat: 0,
        lon: 0,
        alt: 0.0,
        hdop: unknown_dop,
        vdop: unknown_dop,
        vn: 0.0,
        ve: 0.0,
        vd: 0.0,
        speed_accuracy: 0.0,
        horiz_accuracy: 0.0,
        vert_accuracy: 0.0,
        satellites_visible: 0,
        yaw: mavlink_yaw_cdeg(uuv_yaw_deg),
    };
    match outcome.fix() {
        Some(f) if f.horizontal_sigma_m.is_finite() && f.vertical_sigma_m.is_finite() => {
            m.fix_type = 3;
            m.lat = (f.position.lat_deg * 1e7).round() as i32;
            m.lon = (f.position.lon_deg * 1e7).round() as i32;
            // MSL when the geoid separation is known, else ellipsoidal.
            m.alt = (f.position.alt_m - f.geoid_separation_m.unwrap_or(0.0)) as f32;
            m.horiz_accuracy = f.horizontal_sigma_m as f32;
            m.vert_accuracy = f.vertical_sigma_m as f32;
            m.satellites_visible = cfg.satellites_visible;
        }
        _ => {
            m.ignore_flags |= GpsInputIgnoreFlags::GPS_INPUT_IGNORE_FLAG_ALT
                | GpsInputIgnoreFlags::GPS_INPUT_IGNORE_FLAG_HORIZONTAL_ACCURACY
                | GpsInputIgnoreFlags::GPS_INPUT_IGNORE_FLAG_VERTICAL_ACCURACY;
        }
    }
    m
}

/// The thrust command as `MANUAL_CONTROL` to `target` (a boat autopilot):
/// x = surge = (left + right)/2, r = yaw = (left − right)/2, both scaled to
/// [−1000, 1000]; y = 0; z = 500 (mid throttle, unused by a skid-steer
/// rover mapping); no buttons.
pub fn manual_control(cmd: &ThrusterCommand, target: u8) -> MANUAL_CONTROL_DATA {
    let scale = |v: f64| (v.clamp(-1.0, 1.0) * 1000.0).round() as i16;
    MANUAL_CONTROL_DATA {
        target,
        x: scale(0.5 * (cmd.left + cmd.right)),
        y: 0,
        z: 500,
        r: scale(0.5 * (cmd.left - cmd.right)),
        buttons: 0,
        buttons2: 0,
        enabled_extensions: 0,
        s: 0,
        t: 0,
        aux1: 0,
        aux2: 0,
        aux3: 0,
        aux4: 0,
        aux5: 0,
        aux6: 0,
    }
}

/// The UUV's depth (m, positive down) from one of its autopilot's
/// messages: `VFR_HUD.alt` (ArduSub reports depth as negative altitude) or
/// `GLOBAL_POSITION_INT.relative_alt` (mm). Other messages → `None`.
pub fn depth_from_message(msg: &MavMessage) -> Option<f64> {
    match msg {
        MavMessage::VFR_HUD(d) if d.alt.is_finite() => Some(-f64::from(d.alt)),
        MavMessage::GLOBAL_POSITION_INT(d) => Some(-f64::from(d.relative_alt) / 1000.0),
        _ => None,
    }
}

/// MAVLink 2 frames over UDP from one system/component.
pub struct MavlinkUdpSink {
    udp: UdpSink,
    header: MavHeader,
    frame: Vec<u8>,
}

/// MAVLink system id the tracker sends as (a companion computer's usual
/// id is the vehicle's own; 1 = ArduSub's default SYSID_THISMAV).
pub const DEFAULT_SYSTEM_ID: u8 = 1;
/// Component id: MAV_COMP_ID_USER1 range start would be 25; we use 220
/// (MAV_COMP_ID_GPS2… are 220/221) so autopilots log it as a GPS source.
pub const DEFAULT_COMPONENT_ID: u8 = 220;

impl MavlinkUdpSink {
    /// Sends to `dest` as `system_id`/`component_id`.
    pub fn new(dest: SocketAddr, system_id: u8, component_id: u8) -> io::Result<Self> {
        Ok(MavlinkUdpSink {
            udp: UdpSink::new(dest)?,
            header: MavHeader {
                system_id,
                component_id,
                sequence: 0,
            },
            frame: Vec::with_capacity(280),
        })
    }

    /// Encodes and sends one message (one datagram); the sequence advances
    /// even when the datagram is dropped, so the receiver sees the loss.
    pub fn send(&mut self, msg: &MavMessage) -> io::Result<bool> {
        self.frame.clear();
        mavlink::write_v2_msg(&mut self.frame, self.header, msg)
            .map_err(|e| io::Error::other(format!("MAVLink encode: {e}")))?;
        self.header.sequence = self.header.sequence.wrapping_add(1);
        self.udp.send(&self.frame)
    }

    /// Datagrams sent / dropped / failed.
    pub fn counters(&self) -> SinkCounters {
        self.udp.counters()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geo::time::UtcTime;

    #[test]
    fn gps_time_is_utc_plus_18_s() {
        assert_eq!(GPS_MINUS_UTC_S, 18.0);
        // 2017-01-01T00:00:00Z, right after the last leap second: GPS week
        // 1930, Sunday 00:00:18 GPS → 18 000 ms (week 1930 began 2017-01-01).
        let t = UtcTime::from_date_and_seconds(2017, 1, 1, 0.0);
        assert_eq!(gps_week_ms(t), Some((1930, 18_000)));
        // The GPS epoch itself minus the offset is week 0, ms 0.
        let t0 = UtcTime {
            unix_s: GPS_EPOCH_UNIX_S - GPS_MINUS_UTC_S,
        };
        assert_eq!(gps_week_ms(t0), Some((0, 0)));
        // A Saturday 23:59:50 UTC rolls into the next GPS week.
        let sat = UtcTime::from_date_and_seconds(2026, 12, 19, 86_390.0);
        let (w, ms) = gps_week_ms(sat).unwrap();
        let sun = UtcTime::from_date_and_seconds(2026, 12, 13, 0.0);
        let (w0, ms0) = gps_week_ms(sun).unwrap();
        assert_eq!((w, ms), (w0 + 1, 8_000));
        assert_eq!(ms0, 18_000);
        assert_eq!(gps_week_ms(UtcTime { unix_s: 0.0 }), None);
    }

    #[test]
    fn yaw_zero_means_none_and_north_is_36000() {
        assert_eq!(mavlink_yaw_cdeg(None), 0);
        assert_eq!(mavlink_yaw_cdeg(Some(0.0)), 36_000);
        assert_eq!(mavlink_yaw_cdeg(Some(360.0)), 36_000);
        assert_eq!(mavlink_yaw_cdeg(Some(359.999)), 36_000);
        assert_eq!(mavlink_yaw_cdeg(Some(-90.0)), 27_000);
        assert_eq!(mavlink_yaw_cdeg(Some(12.345)), 1_235);
        assert_eq!(mavlink_yaw_cdeg(Some(f64::NAN)), 0);
    }

    #[test]
    fn manual_control_mixes_back_to_surge_and_yaw() {
        let c = ThrusterCommand {
            left: 0.6,
            right: 0.2,
            ..Default::default()
        };
        let m = manual_control(&c, 1);
        assert_eq!((m.x, m.r, m.y, m.z, m.target), (400, 200, 0, 500, 1));
        let c = ThrusterCommand {
            left: 3.0,
            right: 3.0,
            ..Default::default()
        };
        assert_eq!(manual_control(&c, 1).x, 1000);
    }
}
