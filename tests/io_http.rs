//! The HTTP API and the live page: JSON endpoints over loopback, and the
//! page loaded by headless Chromium (Debian's `chromium`; `.ci/run`
//! installs it and sets TB_REQUIRE_CHROMIUM=1 so CI cannot skip it).
#![cfg(feature = "live")]

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;
use tracking_buoy::geo::{FixKind, GeoFix, GeodeticPosition, UtcTime};
use tracking_buoy::io::http::{HttpServer, LiveView, RangeSample, PAGE_HTML};
use tracking_buoy::io::outcome::{NoFixReason, PingOutcome};

fn get(addr: SocketAddr, path: &str) -> (u16, String) {
    let mut s = TcpStream::connect_timeout(&addr, Duration::from_secs(2)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    write!(s, "GET {path} HTTP/1.0\r\nHost: x\r\n\r\n").unwrap();
    let mut text = String::new();
    s.read_to_string(&mut text).unwrap();
    let code = text[9..12].parse().unwrap();
    let body = text
        .split_once("\r\n\r\n")
        .map(|x| x.1)
        .unwrap_or("")
        .to_string();
    (code, body)
}

fn fix(ping: u64, north_m: f64) -> GeoFix {
    GeoFix {
        ping,
        time_of_validity: UtcTime {
            unix_s: 1_797_500_000.0 + ping as f64,
        },
        position: GeodeticPosition::new(-33.9 + north_m / 111_000.0, 151.2, -25.0).unwrap(),
        depth_m: 25.0,
        horizontal_sigma_m: 0.05,
        vertical_sigma_m: 0.04,
        geoid_separation_m: None,
        beacon_id: 1,
        kind: FixKind::Measured,
    }
}

#[test]
fn json_api_reports_fix_then_no_fix_with_reason() {
    let view = LiveView::new();
    let server = HttpServer::start("127.0.0.1:0".parse().unwrap(), view.clone()).unwrap();
    let addr = server.addr();
    view.update(|v| {
        v.push_buoy(-33.9, 151.2);
        v.record_outcome(&PingOutcome::Fix(fix(1, 5.0)));
    });
    let (code, body) = get(addr, "/api/v1/position");
    assert_eq!(code, 200);
    let j: serde_json::Value = serde_json::from_str(&body).unwrap();
    assert_eq!(j["valid"], true);
    assert_eq!(j["ping"], 1);
    assert_eq!(j["method"], "acoustic_measured");
    assert!((j["north_m"].as_f64().unwrap() - 5.0).abs() < 0.05, "{j}");
    assert!(j["time_of_validity"].as_str().unwrap().ends_with('Z'));

    view.update(|v| {
        v.record_outcome(&PingOutcome::NoFix {
            ping: 2,
            time_of_validity: None,
            reason: NoFixReason::DepthStale,
        })
    });
    let j: serde_json::Value = serde_json::from_str(&get(addr, "/api/v1/position").1).unwrap();
    assert_eq!(j["valid"], false);
    assert!(
        j["lat_deg"].is_null(),
        "the last fix is not shown as current"
    );
    assert_eq!(j["reason"], "no current UUV depth");
    let st: serde_json::Value = serde_json::from_str(&get(addr, "/api/v1/status").1).unwrap();
    assert_eq!(st["pings"], 2);
    assert_eq!(st["fixes"], 1);
    assert_eq!(st["no_fix"]["depth_stale"], 1);
    for p in ["/api/v1/buoy", "/api/v1/ranges", "/api/v1/tracks"] {
        let (code, body) = get(addr, p);
        assert_eq!(code, 200, "{p}");
        serde_json::from_str::<serde_json::Value>(&body).unwrap();
    }
    assert_eq!(get(addr, "/nope").0, 404);
    let (code, page) = get(addr, "/");
    assert_eq!(code, 200);
    assert_eq!(page, PAGE_HTML);
}

#[test]
fn the_page_has_no_external_assets() {
    for bad in [
        "src=\"http",
        "href=\"http",
        "src='http",
        "url(http",
        "@import",
        "//cdn",
    ] {
        assert!(
            !PAGE_HTML.contains(bad),
            "page references an external asset: {bad}"
        );
    }
}

/// Finds Debian's chromium.
fn chromium() -> Option<&'static str> {
    ["chromium", "chromium-browser"].into_iter().find(|c| {
        std::process::Command::new(c)
            .arg("--version")
            .output()
            .is_ok_and(|o| o.status.success())
    })
}

/// Loads the page in headless Chromium while a feeder publishes pings:
/// a fix appears in the page and the console shows no error.
#[test]
fn headless_chromium_shows_a_fix_without_console_errors() {
    let Some(browser) = chromium() else {
        assert!(
            std::env::var_os("TB_REQUIRE_CHROMIUM").is_none(),
            "TB_REQUIRE_CHROMIUM is set but chromium is not installed"
        );
        eprintln!("chromium not installed: skipping the browser test");
        return;
    };
    let view = LiveView::new();
    let server = HttpServer::start("127.0.0.1:0".parse().unwrap(), view.clone()).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let (v, sp) = (view.clone(), stop.clone());
    let feeder = std::thread::spawn(move || {
        let mut ping = 0u64;
        while !sp.load(Ordering::Relaxed) && ping < 2000 {
            ping += 1;
            // A UUV moving north at 0.2 m per ping, the buoy 3 m behind;
            // pings 25 and 50 are not detected (early, so that the page,
            // loaded after Chromium's ~2 s start, shows a current fix).
            let north_m = 0.2 * ping as f64;
            let lost = ping <= 50 && ping % 25 == 0;
            v.update(|s| {
                s.push_buoy(-33.9 + (north_m - 3.0) / 111_000.0, 151.2);
                s.buoy.controller_state = Some("SYNC".into());
                s.buoy.gnss_valid = true;
                s.buoy.quality = Some(4);
                s.buoy.heading_deg = Some(0.0);
                if lost {
                    s.record_outcome(&PingOutcome::NoFix {
                        ping,
                        time_of_validity: None,
                        reason: NoFixReason::NotDetected,
                    });
                } else {
                    s.record_outcome(&PingOutcome::Fix(fix(ping, north_m)));
                }
                let wobble = 0.02 * (ping as f64 * 0.7).sin();
                s.push_ranges(RangeSample {
                    ping,
                    range_m: [
                        Some(25.2 + wobble),
                        Some(25.35 + wobble),
                        (!lost).then_some(25.3),
                    ],
                    snr_db: [
                        Some(20.0 + 2.0 * wobble * 50.0),
                        Some(18.5),
                        (!lost).then_some(17.0),
                    ],
                });
            });
            std::thread::sleep(Duration::from_millis(20));
        }
    });
    let dir = std::env::temp_dir().join(format!("tb_chromium_{}", std::process::id()));
    let url = format!("http://{}/", server.addr());
    let out = std::process::Command::new(browser)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--no-first-run",
            "--enable-logging=stderr",
            "--v=0",
            "--virtual-time-budget=3000",
            "--window-size=1200,900",
        ])
        .arg(format!("--user-data-dir={}", dir.display()))
        .arg("--dump-dom")
        .arg(&url)
        .output()
        .unwrap();
    // `TB_LIVE_SCREENSHOT=docs/figures/live_page.png cargo test --test
    // io_http headless` also saves what the browser shows.
    if let Some(png) = std::env::var_os("TB_LIVE_SCREENSHOT") {
        let shot = std::process::Command::new(browser)
            .args([
                "--headless",
                "--no-sandbox",
                "--disable-gpu",
                "--no-first-run",
            ])
            .args([
                "--virtual-time-budget=3000",
                "--window-size=1200,1000",
                "--hide-scrollbars",
            ])
            .arg(format!("--user-data-dir={}", dir.display()))
            .arg(format!(
                "--screenshot={}",
                std::path::Path::new(&png).display()
            ))
            .arg(&url)
            .output()
            .unwrap();
        assert!(
            shot.status.success(),
            "{}",
            String::from_utf8_lossy(&shot.stderr)
        );
    }
    stop.store(true, Ordering::Relaxed);
    feeder.join().unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let dom = String::from_utf8_lossy(&out.stdout);
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "chromium failed: {log}");
    assert!(
        dom.contains("fix ping"),
        "no fix in the page:\n{dom}\n{log}"
    );
    let console: Vec<&str> = log.lines().filter(|l| l.contains("CONSOLE")).collect();
    assert!(
        !console
            .iter()
            .any(|l| l.contains("Uncaught") || l.contains("Error")),
        "console errors: {console:#?}"
    );
}
