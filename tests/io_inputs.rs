//! The live inputs over loopback: GNSS from UDP, a serial pty, a fake gpsd
//! (and the real gpsd through gpsfake when installed), the paced NMEA
//! replay; depth from a file, UDP numbers and MAVLink; audio from a WAV
//! replay and raw stdin-style streams.
#![cfg(feature = "live")]

use std::io::{BufRead, BufReader, Write};
use std::net::{TcpListener, UdpSocket};
use std::time::{Duration, Instant};
use tracking_buoy::geo::UtcTime;
use tracking_buoy::io::depth_in::DepthSource;
use tracking_buoy::io::endpoint::Endpoint;
use tracking_buoy::io::gnss_in::{GnssFeed, GnssState, NmeaFileReplay};
use tracking_buoy::io::nmea::{checksum, GnssReader};

/// `$body*HH` with the checksum.
fn sentence(body: &str) -> String {
    format!("${body}*{:02X}\r\n", checksum(body.as_bytes()))
}

fn gga(time: &str, lat: &str) -> String {
    sentence(&format!(
        "GPGGA,{time},{lat},S,15112.0000,E,4,12,0.7,1.50,M,22.00,M,,"
    ))
}

fn free_udp_port() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Waits (bounded) until `pred` holds on the feed's state.
fn wait_for(feed: &GnssFeed, what: &str, pred: impl Fn(&GnssState) -> bool) -> GnssState {
    let t0 = Instant::now();
    loop {
        let s = feed.snapshot();
        if pred(&s) {
            return s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "timed out waiting for {what}: {s:?}"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn gnss_over_udp_counts_garbage_and_recovers() {
    let port = free_udp_port();
    let addr = format!("127.0.0.1:{port}").parse().unwrap();
    let feed = GnssFeed::spawn(&Endpoint::Udp(addr)).unwrap();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let t0 = Instant::now();
    // The thread binds asynchronously: resend until the first fix lands.
    let s = loop {
        tx.send_to(gga("123519.00", "3354.0000").as_bytes(), addr)
            .unwrap();
        let s = feed.snapshot();
        if s.fix.is_some() {
            break s;
        }
        assert!(t0.elapsed() < Duration::from_secs(5), "{s:?}");
        std::thread::sleep(Duration::from_millis(20));
    };
    assert_eq!(s.fix.unwrap().quality, 4);
    tx.send_to(b"$GPGGA,garbage*00\r\n", addr).unwrap();
    tx.send_to(sentence("HEHDT,123.4,T").as_bytes(), addr)
        .unwrap();
    let s = wait_for(&feed, "heading", |s| {
        s.fix.and_then(|f| f.heading_deg) == Some(123.4) && s.nmea.bad() >= 1
    });
    assert!(s.fix_age_s(Instant::now()).unwrap() < 5.0);
}

#[test]
fn gnss_from_a_serial_pty() {
    use std::io::Write as _;
    let (mut master, slave) = serialport::TTYPort::pair().unwrap();
    let name = serialport::SerialPort::name(&slave).unwrap();
    // The slave end stays open (writing to a pty master with no slave
    // open fails with EPIPE); the feed opens the same device again.
    let feed = GnssFeed::spawn(&Endpoint::Serial {
        device: name,
        baud: 115_200,
    })
    .unwrap();
    let t0 = Instant::now();
    // Write in small pieces, like a UART.
    let text = gga("010203.00", "3354.5000") + &sentence("GPHDT,45.0,T");
    while feed.snapshot().fix.and_then(|f| f.heading_deg).is_none() {
        for c in text.as_bytes().chunks(7) {
            master.write_all(c).unwrap();
        }
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "{:?}",
            feed.snapshot()
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let f = feed.snapshot().fix.unwrap();
    assert!((f.lat_deg + 33.0 + 54.5 / 60.0).abs() < 1e-9);
    drop(slave);
}

#[test]
fn gnss_from_a_fake_gpsd_with_reconnect() {
    let l = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = l.local_addr().unwrap();
    let server = std::thread::spawn(move || {
        for session in 0..2 {
            let (s, _) = l.accept().unwrap();
            s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
            let mut r = BufReader::new(s.try_clone().unwrap());
            let mut watch = String::new();
            r.read_line(&mut watch).unwrap();
            assert_eq!(watch, "?WATCH={\"enable\":true,\"json\":true}\n");
            let mut w = s;
            writeln!(
                w,
                "{{\"class\":\"VERSION\",\"release\":\"3.22\",\"proto_major\":3}}"
            )
            .unwrap();
            writeln!(
                w,
                "{{\"class\":\"TPV\",\"device\":\"/dev/ttyUSB0\",\"mode\":3,\"status\":2,\"time\":\"2026-12-17T15:30:0{session}.000Z\",\"lat\":-33.9{session},\"lon\":151.2,\"altHAE\":23.5,\"altMSL\":1.5,\"geoidSep\":22.0,\"speed\":0.2,\"track\":10.0}}"
            )
            .unwrap();
            writeln!(
                w,
                "{{\"class\":\"ATT\",\"device\":\"/dev/ttyUSB0\",\"heading\":271.5}}"
            )
            .unwrap();
            w.flush().unwrap();
            // Session 0 hangs up: the feed must reconnect by itself.
            std::thread::sleep(Duration::from_millis(if session == 0 { 100 } else { 1500 }));
        }
    });
    let feed = GnssFeed::spawn(&Endpoint::Gpsd(addr)).unwrap();
    let s = wait_for(&feed, "first gpsd fix", |s| {
        s.fix.is_some_and(|f| f.heading_deg.is_some())
    });
    let f = s.fix.unwrap();
    assert_eq!(
        (f.lat_deg, f.quality, f.heading_deg),
        (-33.90, 2, Some(271.5))
    );
    let s = wait_for(&feed, "reconnect", |s| {
        s.connects >= 2 && s.fix.is_some_and(|f| f.lat_deg == -33.91)
    });
    assert!(s.last_error.is_some(), "the hang-up is reported");
    server.join().unwrap();
}

/// The real gpsd replaying an NMEA log through gpsfake, when installed
/// (`.ci/run` installs gpsd and gpsd-tools and sets TB_REQUIRE_GPSD=1, so
/// CI cannot skip it).
#[test]
fn gnss_from_real_gpsd_via_gpsfake() {
    let have = std::process::Command::new("gpsfake")
        .arg("-h")
        .output()
        .is_ok();
    if !have {
        assert!(
            std::env::var_os("TB_REQUIRE_GPSD").is_none(),
            "TB_REQUIRE_GPSD is set but gpsfake is not installed"
        );
        eprintln!("gpsfake not installed: skipping the real-gpsd test");
        return;
    }
    let dir = std::env::temp_dir().join(format!("tb_gpsfake_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let log = dir.join("buoy.nmea");
    let mut text = String::new();
    for s in 0..20 {
        let t = format!("1530{s:02}.00");
        text += &gga(&t, "3354.0000");
        text += &sentence(&format!(
            "GPRMC,{t},A,3354.0000,S,15112.0000,E,0.5,10.0,171226,,,D"
        ));
        text += &sentence("GPHDT,200.0,T");
    }
    std::fs::write(&log, text).unwrap();
    let port = TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let mut child = std::process::Command::new("gpsfake")
        .args(["-q", "-1", "-c", "0.05", "-P"])
        .arg(port.to_string())
        .arg(&log)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let feed = GnssFeed::spawn(&Endpoint::Gpsd(
        format!("127.0.0.1:{port}").parse().unwrap(),
    ))
    .unwrap();
    let t0 = Instant::now();
    let mut got = None;
    while t0.elapsed() < Duration::from_secs(20) {
        let s = feed.snapshot();
        if let Some(f) = s.fix.filter(|f| f.heading_deg.is_some()) {
            got = Some(f);
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let _ = child.kill();
    let _ = child.wait();
    std::fs::remove_dir_all(&dir).unwrap();
    let f = got.expect("no fix with heading from gpsd within 20 s");
    assert!(
        (f.lat_deg + 33.9).abs() < 1e-6 && (f.lon_deg - 151.2).abs() < 1e-6,
        "{f:?}"
    );
    assert!((f.heading_deg.unwrap() - 200.0).abs() < 1e-6);
}

#[test]
fn nmea_file_replay_is_paced_by_the_audio_clock() {
    let p = std::env::temp_dir().join(format!("tb_replay_{}.nmea", std::process::id()));
    let text = gga("235959.00", "3354.0000")
        + &sentence("GPHDT,10.0,T")
        + "corrupt line\n"
        + &gga("000000.00", "3354.1000")
        + &gga("000001.00", "3354.2000");
    std::fs::write(&p, text).unwrap();
    let mut rep = NmeaFileReplay::open(&p).unwrap();
    let mut r = GnssReader::new();
    let day = UtcTime::from_date_and_seconds(2026, 12, 17, 0.0).unix_s;
    let at = |s: f64| UtcTime { unix_s: day + s };
    assert_eq!(rep.feed_until(at(86_399.5), &mut r).unwrap(), 3); // GGA, HDT, garbage
    assert_eq!(r.counters().garbage, 1); // a line outside any sentence
    assert!((r.buoy_fix().unwrap().lat_deg + 33.9).abs() < 1e-9);
    // Across midnight: 00:00:00 is due at 00:00:00.5 of the next day.
    assert_eq!(rep.feed_until(at(86_400.5), &mut r).unwrap(), 1);
    assert!(!rep.ended());
    assert_eq!(rep.feed_until(at(86_402.0), &mut r).unwrap(), 1);
    assert_eq!(rep.feed_until(at(86_403.0), &mut r).unwrap(), 0);
    assert!(rep.ended());
    std::fs::remove_file(&p).unwrap();
}

#[test]
fn depth_sources() {
    // const
    let now = Instant::now();
    let t = UtcTime { unix_s: 100.0 };
    let d = DepthSource::open(&Endpoint::Const(12.5)).unwrap();
    assert_eq!(d.depth_at(t, now, 1.0), Some(12.5));
    // file
    let p = std::env::temp_dir().join(format!("tb_depth_{}.csv", std::process::id()));
    std::fs::write(&p, "time_unix_s,depth_m\n99,10\n101,14\n").unwrap();
    let d = DepthSource::open(&Endpoint::File(p.clone())).unwrap();
    std::fs::remove_file(&p).unwrap();
    assert_eq!(d.depth_at(t, now, 2.0), Some(12.0));
    assert_eq!(d.depth_at(UtcTime { unix_s: 110.0 }, now, 2.0), None);

    // UDP numbers
    let port = free_udp_port();
    let addr = format!("127.0.0.1:{port}").parse().unwrap();
    let d = DepthSource::open(&Endpoint::Udp(addr)).unwrap();
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let t0 = Instant::now();
    while d.depth_at(t, Instant::now(), 1.0) != Some(31.25) {
        tx.send_to(b"nonsense", addr).unwrap();
        tx.send_to(b"31.25\n", addr).unwrap();
        assert!(t0.elapsed() < Duration::from_secs(5));
        std::thread::sleep(Duration::from_millis(20));
    }
    // Stale: a depth older than the allowed age is not given.
    std::thread::sleep(Duration::from_millis(150));
    assert_eq!(d.depth_at(t, Instant::now(), 0.1), None);

    // MAVLink VFR_HUD from the UUV's autopilot.
    use mavlink::common::{MavMessage, VFR_HUD_DATA};
    let port = free_udp_port();
    let addr = format!("127.0.0.1:{port}").parse().unwrap();
    let d = DepthSource::open(&Endpoint::MavlinkUdp(addr)).unwrap();
    let mut frame = Vec::new();
    let hud = MavMessage::VFR_HUD(VFR_HUD_DATA {
        airspeed: 0.0,
        groundspeed: 0.3,
        alt: -18.75,
        climb: 0.0,
        heading: 90,
        throttle: 0,
    });
    let h = mavlink::MavHeader {
        system_id: 1,
        component_id: 1,
        sequence: 0,
    };
    mavlink::write_v2_msg(&mut frame, h, &hud).unwrap();
    let t0 = Instant::now();
    while d.depth_at(t, Instant::now(), 1.0) != Some(18.75) {
        tx.send_to(&frame, addr).unwrap();
        assert!(t0.elapsed() < Duration::from_secs(5));
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn wav_replay_max_and_realtime() {
    use tracking_buoy::io::audio_in::{AudioSource, Replay, WavReplay};
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/static_280m.wav");
    let wf = tracking_buoy::waveform::Waveform::default();
    let mut a = WavReplay::open(&path, &wf, Replay::Max).unwrap();
    let fs = a.sample_rate_hz();
    let mut frames = 0u64;
    while let Some(b) = a.next_block().unwrap() {
        assert_eq!(b.first_frame, frames);
        assert_eq!(b.lost_frames, 0);
        frames += (b.samples.len() / 3) as u64;
    }
    let expect = hound::WavReader::open(&path).unwrap().duration();
    assert_eq!(frames, u64::from(expect));
    assert!(
        frames as f64 / fs > 0.3,
        "the fixture is long enough for the realtime check"
    );
    // Realtime: 0.2 s of samples take at least 0.2 s (minus one block).
    let mut a = WavReplay::open(&path, &wf, Replay::Realtime).unwrap();
    let t0 = Instant::now();
    let mut n = 0u64;
    while (n as f64) < 0.2 * fs {
        n += (a.next_block().unwrap().unwrap().samples.len() / 3) as u64;
    }
    let block_s = a.next_block().unwrap().unwrap().samples.len() as f64 / 3.0 / fs;
    assert!(
        t0.elapsed().as_secs_f64() >= 0.2 - block_s,
        "{:?}",
        t0.elapsed()
    );
}

#[test]
fn raw_audio_from_a_pipe() {
    use tracking_buoy::io::audio_in::{AudioSource, RawReader};
    use tracking_buoy::io::endpoint::RawEncoding;
    // `printf` through a real pipe, as `arecord -t raw | tracking-buoy run --audio stdin:s16le`.
    let mut child = std::process::Command::new("sh")
        .args(["-c", "printf '\\001\\000\\002\\000\\003\\000\\004\\000'"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let out = child.stdout.take().unwrap();
    let mut r = RawReader::new(out, RawEncoding::S16Le, 4, [3, 2, 1], 48_000.0).unwrap();
    let b = r.next_block().unwrap().unwrap();
    assert_eq!(b.samples, &[4.0 / 32_768.0, 3.0 / 32_768.0, 2.0 / 32_768.0]);
    assert!(r.next_block().unwrap().is_none());
    child.wait().unwrap();
}
