//! False fixes of the ranging core in white noise alone, against the
//! combined-statistic threshold of three-channel combining
//! (`DetectionConfig::combined_threshold_db`, default 14.5 dB).
//!
//! `cargo run --release --example combine_false_alarms -- [SECONDS]`
//! (default 200 s = 1000 receive windows per row; deterministic). Every fix
//! is false: the beacon is silent. It prints, per pulse and threshold, the
//! windows with any fix and the channel fixes, and the rate per window.

use tracking_buoy::ranging::{DetectionConfig, RangingConfig, RangingCore};
use tracking_buoy::rng::Rng;
use tracking_buoy::waveform::Waveform;

fn main() {
    let seconds: f64 = match std::env::args().nth(1) {
        None => 200.0,
        Some(s) => match s.parse::<f64>() {
            Ok(v) if v.is_finite() && v >= 1.0 => v,
            _ => {
                eprintln!("combine_false_alarms: SECONDS must be a number ≥ 1, got {s:?}");
                std::process::exit(2);
            }
        },
    };
    let pulses = [
        (Waveform::default(), "1 ms rectangular"),
        (
            Waveform::tone(10_000.0, 2e-3).with_ramps(100e-6),
            "2 ms ramped",
        ),
    ];
    println!("White noise only, 3 × 40 kHz, {seconds} s per row (beacon silent).");
    println!(
        "{:<18} {:>9} {:>8} {:>12} {:>13} {:>12}",
        "pulse", "combined", "windows", "with a fix", "channel fixes", "per window"
    );
    for (wf, name) in pulses {
        for thr_db in [13.0f32, 14.0, 14.5, 15.0] {
            let cfg = RangingConfig {
                waveform: wf,
                detection: DetectionConfig {
                    combined_threshold_db: thr_db,
                    ..DetectionConfig::default()
                },
                ..RangingConfig::default()
            };
            let mut core = RangingCore::new(cfg).expect("valid config");
            let mut rng = Rng::new(7);
            let frames = (seconds * cfg.sample_rate_hz) as usize;
            let block = 4000;
            let mut buf = vec![0f32; 3 * block];
            let (mut windows, mut with_fix, mut fixes) = (0usize, 0usize, 0usize);
            let mut done = 0;
            while done < frames {
                let n = block.min(frames - done);
                for x in buf[..3 * n].iter_mut() {
                    *x = 0.01 * rng.gaussian() as f32;
                }
                core.push_interleaved_f32(&buf[..3 * n], &mut |r| {
                    windows += 1;
                    let d = r.detected_count();
                    fixes += d;
                    with_fix += usize::from(d > 0);
                });
                done += n;
            }
            let rate = if with_fix == 0 {
                format!("< {:.0e}", 1.0 / windows.max(1) as f64)
            } else {
                format!("{:.1e}", with_fix as f64 / windows.max(1) as f64)
            };
            println!(
                "{name:<18} {thr_db:>6.1} dB {windows:>8} {with_fix:>12} {fixes:>13} {rate:>12}"
            );
        }
    }
}
