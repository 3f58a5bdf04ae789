//! A synthesized sea trial: from a known UUV path and a moving, turning
//! buoy, the three files a real trial produces — the hydrophone WAV (with
//! the sound card's clock error), the buoy's NMEA log (GGA, GST, HDT, RMC
//! at the GNSS rate, from the ANTENNA's position) and the UUV's depth log
//! (CSV `time_utc,depth_m`) — plus the truth per ping.
//!
//! Motion (NED about a geodetic origin on the sea surface):
//! - the UUV runs north at `uuv_speed_m_s`, weaving ±5 m east over 60 s and
//!   between `depth_m ± 2 m` over 45 s;
//! - the buoy sits `standoff(t)` metres from the UUV's surface projection,
//!   in a direction that rotates slowly; `standoff(t)` follows the
//!   keyframes of [`TrialConfig::standoff_keys`] (smoothstep between them),
//!   and a standoff of 0 puts hydrophone A over the UUV (synchronized,
//!   with a 2 cm wobble);
//! - the heading swings ±40° over 30 s plus ±3° over 4 s (heading changes
//!   of up to ~13°/s).
//!
//! Clock: sample `n` of the WAV is at UTC `start + n / (fs·(1 + ppm·1e-6))`
//! (the synthesizer renders at that true rate; the header says `fs`).
//! Emissions fall on the UTC grid `epoch + k·T` with the epoch at midnight.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::capture::CaptureSynth;
use super::config::{SignalLevel, SynthConfig};
use super::propagation::{BuoyPose, BuoyTrack, LinearTrack};
use crate::geo::{FixKind, GeoFix, GeodesyModel, GeodeticPosition, NedOffset, UtcTime};
use crate::geometry::{body_to_ned, ArrayGeometry, Hydrophone};
use crate::io::nmea::{checksum, write_gga, write_gst, NmeaWriterConfig, SentenceBuf};
use crate::io::wav::write::{CaptureWriter, SampleFormat};
use crate::rng::Rng;

/// Everything a synthesized trial depends on.
#[derive(Clone, Debug, PartialEq)]
pub struct TrialConfig {
    /// Seed of every random draw.
    pub seed: u64,
    /// Capture length, s.
    pub seconds: f64,
    /// UTC of the WAV's first sample, POSIX s.
    pub start_unix_s: f64,
    /// Emission interval, s.
    pub interval_s: f64,
    /// Nominal sample rate (the WAV header's), Hz.
    pub sample_rate_hz: f64,
    /// Sound card rate error, ppm (+ = fast).
    pub clock_ppm: f64,
    /// Direct-path SNR, dB.
    pub snr_db: f64,
    /// NED origin on the sea surface (ellipsoidal height of the waterline).
    pub origin: GeodeticPosition,
    /// Geoid separation N, m (GGA altitude = h − N).
    pub geoid_separation_m: f64,
    /// GNSS antenna in the body frame relative to O on the waterline, m.
    pub antenna_body_m: [f64; 3],
    /// The hydrophones.
    pub array: ArrayGeometry,
    /// GNSS epochs per second.
    pub gnss_rate_hz: f64,
    /// GNSS horizontal noise per axis, m (RTK fixed: ~5 mm).
    pub gnss_sigma_m: f64,
    /// Heading noise, degrees.
    pub heading_sigma_deg: f64,
    /// Depth readings per second.
    pub depth_rate_hz: f64,
    /// Depth gauge noise, m.
    pub depth_sigma_m: f64,
    /// Mean UUV depth, m.
    pub depth_m: f64,
    /// UUV speed north, m/s.
    pub uuv_speed_m_s: f64,
    /// `(time_s, standoff_m)` keyframes, in time order; the standoff is
    /// smoothstepped between them and held after the last.
    pub standoff_keys: Vec<(f64, f64)>,
}

impl TrialConfig {
    /// 100 s: 15 s synchronized, 2–10 m following for 35 s, 20–60 m
    /// standoff for 40 s; 40 kHz, −87 ppm, 20 dB, 10 Hz GNSS, 5 Hz depth.
    pub fn long() -> Self {
        TrialConfig {
            seed: 1,
            seconds: 100.0,
            // 2026-03-14T02:10:00.013Z
            start_unix_s: UtcTime::from_date_and_seconds(2026, 3, 14, 7800.013).unix_s,
            interval_s: 0.2,
            sample_rate_hz: 40_000.0,
            clock_ppm: -87.0,
            snr_db: 20.0,
            origin: GeodeticPosition {
                lat_deg: 43.2951,
                lon_deg: 5.3622,
                alt_m: 49.6,
            },
            geoid_separation_m: 49.6,
            antenna_body_m: [0.1, -0.2, 1.2],
            array: ArrayGeometry::default(),
            gnss_rate_hz: 10.0,
            gnss_sigma_m: 0.005,
            heading_sigma_deg: 0.03,
            depth_rate_hz: 5.0,
            depth_sigma_m: 0.01,
            depth_m: 8.0,
            uuv_speed_m_s: 0.5,
            standoff_keys: vec![
                (0.0, 0.0),
                (15.0, 0.0),
                (18.0, 2.0),
                (32.0, 10.0),
                (48.0, 3.0),
                (54.0, 20.0),
                (75.0, 60.0),
                (100.0, 30.0),
            ],
        }
    }

    /// 12 s for `fixtures/`: 3 s synchronized, 2–8 m following, 20–26 m standoff.
    pub fn short() -> Self {
        TrialConfig {
            seconds: 12.0,
            standoff_keys: vec![
                (0.0, 0.0),
                (3.0, 0.0),
                (4.0, 2.0),
                (7.0, 8.0),
                (8.5, 20.0),
                (12.0, 26.0),
            ],
            ..TrialConfig::long()
        }
    }

    /// The true sample rate against UTC, Hz.
    pub fn actual_rate_hz(&self) -> f64 {
        self.sample_rate_hz * (1.0 + self.clock_ppm * 1e-6)
    }

    /// Standoff at `t_s` (seconds since the first sample), m.
    pub fn standoff_m(&self, t_s: f64) -> f64 {
        let k = &self.standoff_keys;
        match k.iter().position(|&(t, _)| t > t_s) {
            None => k.last().map_or(0.0, |x| x.1),
            Some(0) => k[0].1,
            Some(i) => {
                let (t0, s0) = k[i - 1];
                let (t1, s1) = k[i];
                let u = ((t_s - t0) / (t1 - t0)).clamp(0.0, 1.0);
                s0 + (s1 - s0) * u * u * (3.0 - 2.0 * u)
            }
        }
    }

    /// The UUV (beacon) at `t_s`, NED, m.
    pub fn uuv_ned_m(&self, t_s: f64) -> [f64; 3] {
        let w = std::f64::consts::TAU;
        [
            self.uuv_speed_m_s * t_s,
            5.0 * (w * t_s / 60.0).sin(),
            self.depth_m + 2.0 * (w * t_s / 45.0).sin(),
        ]
    }

    /// The buoy heading at `t_s`, rad.
    pub fn heading_rad(&self, t_s: f64) -> f64 {
        let w = std::f64::consts::TAU;
        (20.0 + 40.0 * (w * t_s / 30.0).sin() + 3.0 * (w * t_s / 4.0).sin()).to_radians()
    }

    /// The buoy pose at `t_s`.
    pub fn buoy_pose(&self, t_s: f64) -> BuoyPose {
        let heading = self.heading_rad(t_s);
        let u = self.uuv_ned_m(t_s);
        let s = self.standoff_m(t_s);
        let dir = 1.0 + 0.03 * t_s;
        let w = std::f64::consts::TAU * t_s / 5.0;
        // Synchronized: A over the UUV (2 cm wobble); else O at the standoff.
        let a = body_to_ned(heading, self.array.hydrophone_body_m(Hydrophone::A));
        let sync = (1.0 - s / 2.0).clamp(0.0, 1.0);
        let o = [
            u[0] + s * dir.cos() - sync * (a[0] - 0.02 * w.cos()),
            u[1] + s * dir.sin() - sync * (a[1] - 0.02 * w.sin()),
            0.0,
        ];
        BuoyPose {
            position_ned_m: o,
            heading_rad: heading,
        }
    }

    /// The emission grid's epoch (midnight UTC of the start's day).
    pub fn epoch_unix_s(&self) -> f64 {
        (self.start_unix_s / 86_400.0).floor() * 86_400.0
    }

    /// Index of the first emission at or after the first sample.
    pub fn first_ping(&self) -> u64 {
        ((self.start_unix_s - self.epoch_unix_s()) / self.interval_s - 1e-9).ceil() as u64
    }

    /// The synthesizer's configuration (true rate, emissions relative to sample 0).
    pub fn synth_config(&self) -> SynthConfig {
        let k0 = self.first_ping();
        SynthConfig {
            seed: self.seed,
            sample_rate_hz: self.actual_rate_hz(),
            first_emission_s: (self.epoch_unix_s() - self.start_unix_s)
                + k0 as f64 * self.interval_s,
            interval_s: self.interval_s,
            array: self.array,
            buoy: BuoyTrack::fixed(BuoyPose::default()),
            beacon: LinearTrack::fixed([0.0, 0.0, 10.0]),
            level: SignalLevel::DirectSnrDb {
                snr_db: self.snr_db,
            },
            ..SynthConfig::default()
        }
    }

    /// Geodetic position of a NED point (tangent plane at the origin).
    pub fn geodetic(&self, ned_m: [f64; 3]) -> GeodeticPosition {
        let off = NedOffset {
            north_m: ned_m[0],
            east_m: ned_m[1],
            down_m: ned_m[2],
        };
        GeodesyModel::Wgs84TangentPlane
            .apply(&self.origin, &off)
            .unwrap_or(self.origin)
    }
}

/// What [`write_trial`] wrote.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialSummary {
    /// WAV frames.
    pub frames: u64,
    /// Pings emitted.
    pub pings: u64,
    /// GNSS epochs written.
    pub gnss_epochs: u64,
    /// Depth readings written.
    pub depth_samples: u64,
}

/// Header of the trial's truth CSV.
pub const TRIAL_TRUTH_HEADER: &str = "ping,time_utc,uuv_lat_deg,uuv_lon_deg,uuv_alt_m,uuv_n_m,uuv_e_m,uuv_depth_m,buoy_n_m,buoy_e_m,buoy_heading_deg,horizontal_from_o_m,horizontal_from_a_m";

fn iso(t: f64) -> String {
    let mut s = String::new();
    let _ = UtcTime { unix_s: t }.parts().write_iso8601(&mut s);
    s
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> String {
    format!("{}: {e}", path.display())
}

fn nmea_line(body: &str) -> String {
    format!("${body}*{:02X}\r\n", checksum(body.as_bytes()))
}

fn hhmmss(t: f64) -> String {
    let p = UtcTime { unix_s: t }.parts();
    let sod = t.rem_euclid(86_400.0);
    let cs = ((sod - sod.floor()) * 100.0).round().min(99.0);
    format!(
        "{:02}{:02}{:02}.{:02}",
        p.hour,
        p.minute,
        sod.floor() as u64 % 60,
        cs as u64
    )
}

/// Writes `stem.wav`, `stem.nmea`, `stem_depth.csv` and `stem.truth.csv`
/// into `dir`.
pub fn write_trial(cfg: &TrialConfig, dir: &Path, stem: &str) -> Result<TrialSummary, String> {
    let wav_path = dir.join(format!("{stem}.wav"));
    let synth_cfg = cfg.synth_config();
    let mut synth = CaptureSynth::new(synth_cfg).map_err(|e| format!("trial: {e}"))?;
    let mut wav = CaptureWriter::create(&wav_path, cfg.sample_rate_hz, SampleFormat::I16)
        .map_err(|e| io_err(&wav_path, e))?;
    let truth_path = dir.join(format!("{stem}.truth.csv"));
    let mut truth = BufWriter::new(File::create(&truth_path).map_err(|e| io_err(&truth_path, e))?);
    writeln!(truth, "{TRIAL_TRUTH_HEADER}").map_err(|e| io_err(&truth_path, e))?;
    let frames = (cfg.seconds * cfg.actual_rate_hz()).round() as u64;
    let block = 4000usize;
    let (mut a, mut b, mut c) = (vec![0f32; block], vec![0f32; block], vec![0f32; block]);
    let k0 = cfg.first_ping();
    let mut pings = 0u64;
    let mut truth_err = None;
    let mut done = 0u64;
    while done < frames {
        let n = ((frames - done) as usize).min(block);
        synth
            .render_with_motion(
                &mut a[..n],
                &mut b[..n],
                &mut c[..n],
                &|t| cfg.uuv_ned_m(t),
                &|t| cfg.buoy_pose(t),
                &mut |p| {
                    pings += 1;
                    let t = p.emission_s;
                    let u = p.beacon_ned_m;
                    let pos = cfg.geodetic([u[0], u[1], 0.0]);
                    let o = p.buoy.position_ned_m;
                    let ah = p.buoy.hydrophone_ned_m(&cfg.array, Hydrophone::A);
                    let row = format!(
                        "{},{},{:.10},{:.10},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4},{:.4}",
                        k0 + p.ping,
                        iso(cfg.start_unix_s + t),
                        pos.lat_deg,
                        pos.lon_deg,
                        cfg.origin.alt_m - u[2],
                        u[0],
                        u[1],
                        u[2],
                        o[0],
                        o[1],
                        p.buoy.heading_rad.to_degrees().rem_euclid(360.0),
                        (u[0] - o[0]).hypot(u[1] - o[1]),
                        (u[0] - ah[0]).hypot(u[1] - ah[1]),
                    );
                    if let Err(e) = writeln!(truth, "{row}") {
                        truth_err = Some(e);
                    }
                },
            )
            .map_err(|e| format!("trial: {e}"))?;
        wav.write_planar(&a[..n], &b[..n], &c[..n])
            .map_err(|e| io_err(&wav_path, e))?;
        done += n as u64;
    }
    if let Some(e) = truth_err {
        return Err(io_err(&truth_path, e));
    }
    wav.finalize().map_err(|e| io_err(&wav_path, e))?;
    truth.flush().map_err(|e| io_err(&truth_path, e))?;

    // GNSS log: from 2 s before the first sample to 2 s after the last.
    let mut rng = Rng::derive(cfg.seed, 0x6e6d6561);
    let nmea_path = dir.join(format!("{stem}.nmea"));
    let mut nmea = BufWriter::new(File::create(&nmea_path).map_err(|e| io_err(&nmea_path, e))?);
    let t_first = ((cfg.start_unix_s - 2.0) * cfg.gnss_rate_hz).ceil() as i64;
    let t_last = ((cfg.start_unix_s + cfg.seconds + 2.0) * cfg.gnss_rate_hz).floor() as i64;
    let wcfg = NmeaWriterConfig {
        gga_quality: 4,
        ..NmeaWriterConfig::default()
    };
    let mut buf = SentenceBuf::new();
    let mut epochs = 0u64;
    for i in t_first..=t_last {
        let t_utc = i as f64 / cfg.gnss_rate_hz;
        let t = t_utc - cfg.start_unix_s;
        let pose = cfg.buoy_pose(t);
        let ant = body_to_ned(pose.heading_rad, cfg.antenna_body_m);
        let o = pose.position_ned_m;
        let ned = [
            o[0] + ant[0] + cfg.gnss_sigma_m * rng.gaussian(),
            o[1] + ant[1] + cfg.gnss_sigma_m * rng.gaussian(),
            o[2] + ant[2],
        ];
        let pos = cfg.geodetic(ned);
        let p = UtcTime { unix_s: t_utc }.parts();
        let fix = GeoFix {
            ping: 0,
            time_of_validity: UtcTime { unix_s: t_utc },
            position: pos,
            depth_m: 0.0,
            horizontal_sigma_m: cfg.gnss_sigma_m * std::f64::consts::SQRT_2,
            vertical_sigma_m: 2.0 * cfg.gnss_sigma_m,
            geoid_separation_m: Some(cfg.geoid_separation_m),
            beacon_id: 0,
            kind: FixKind::Measured,
        };
        let rmc = format!(
            "GPRMC,{},A,,,,,0.0,0.0,{:02}{:02}{:02},,,R",
            hhmmss(t_utc),
            p.day,
            p.month,
            p.year.rem_euclid(100)
        );
        // RMC without a position is legal (fields empty) but today's reader
        // wants them: write the same position.
        let rmc = rmc.replacen(
            ",A,,,,,",
            &format!(",A,{},", ddmm(pos.lat_deg, pos.lon_deg)),
            1,
        );
        let heading = (pose.heading_rad.to_degrees() + cfg.heading_sigma_deg * rng.gaussian())
            .rem_euclid(360.0);
        let mut lines = nmea_line(&rmc);
        lines += write_gga(&fix, &wcfg, &mut buf).map_err(|e| io_err(&nmea_path, e))?;
        lines += "\r\n";
        lines += write_gst(&fix, &wcfg, &mut buf).map_err(|e| io_err(&nmea_path, e))?;
        lines += "\r\n";
        lines += &nmea_line(&format!("GPHDT,{heading:.3},T"));
        nmea.write_all(lines.as_bytes())
            .map_err(|e| io_err(&nmea_path, e))?;
        epochs += 1;
    }
    nmea.flush().map_err(|e| io_err(&nmea_path, e))?;

    // Depth log.
    let depth_path = dir.join(format!("{stem}_depth.csv"));
    let mut depth = BufWriter::new(File::create(&depth_path).map_err(|e| io_err(&depth_path, e))?);
    writeln!(depth, "time_utc,depth_m").map_err(|e| io_err(&depth_path, e))?;
    let d_first = ((cfg.start_unix_s - 2.0) * cfg.depth_rate_hz).ceil() as i64;
    let d_last = ((cfg.start_unix_s + cfg.seconds + 2.0) * cfg.depth_rate_hz).floor() as i64;
    let mut samples = 0u64;
    for i in d_first..=d_last {
        let t_utc = i as f64 / cfg.depth_rate_hz;
        let d = cfg.uuv_ned_m(t_utc - cfg.start_unix_s)[2] + cfg.depth_sigma_m * rng.gaussian();
        writeln!(depth, "{},{d:.4}", iso(t_utc)).map_err(|e| io_err(&depth_path, e))?;
        samples += 1;
    }
    depth.flush().map_err(|e| io_err(&depth_path, e))?;
    Ok(TrialSummary {
        frames,
        pings,
        gnss_epochs: epochs,
        depth_samples: samples,
    })
}

fn ddmm(lat: f64, lon: f64) -> String {
    let f = |v: f64, w: usize, pos: char, neg: char| {
        let a = v.abs();
        let d = a.floor();
        let m = (a - d) * 60.0;
        format!(
            "{:0w$}{:010.7},{}",
            d as u32,
            m,
            if v >= 0.0 { pos } else { neg }
        )
    };
    format!("{},{}", f(lat, 2, 'N', 'S'), f(lon, 3, 'E', 'W'))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn standoff_follows_the_keys_and_sync_puts_a_over_the_uuv() {
        let c = TrialConfig::long();
        assert_eq!(c.standoff_m(5.0), 0.0);
        assert!((c.standoff_m(32.0) - 10.0).abs() < 1e-12);
        assert!((c.standoff_m(200.0) - 30.0).abs() < 1e-12);
        let t = 7.3;
        let p = c.buoy_pose(t);
        let a = p.hydrophone_ned_m(&c.array, Hydrophone::A);
        let u = c.uuv_ned_m(t);
        let d = (a[0] - u[0]).hypot(a[1] - u[1]);
        assert!(d <= 0.02 + 1e-9, "{d}");
        assert_eq!(c.first_ping(), 39_001);
        assert!((c.synth_config().first_emission_s - 0.187).abs() < 1e-6);
    }
}
