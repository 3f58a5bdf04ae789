//! Issue 8, item 1: what the pulse shape costs and what `auto` recovers.
//! `cargo run --profile fastrel --example shape_report [-- matrix]`

#[path = "../tests/support/shape_runs.rs"]
mod shape_runs;

use shape_runs::run_auto;
use shape_runs::{errors, mean, rms, run};
use tracking_buoy::ranging::shape::AUTO_INITIAL_ENVELOPE;
use tracking_buoy::ranging::{crb, PulseShape};
use tracking_buoy::synth::{Scenario, ScenarioParams};
use tracking_buoy::waveform::Envelope;

fn main() {
    if std::env::args().nth(1).as_deref() == Some("matrix") {
        matrix();
    } else {
        auto();
    }
}

/// `auto` against the same core told the true shape, over the family.
fn auto() {
    let truths = [
        Envelope::Rectangular,
        Envelope::Tapered { ramp_s: 25e-6 },
        Envelope::Tapered { ramp_s: 50e-6 },
        Envelope::Tapered { ramp_s: 150e-6 },
        Envelope::Tapered { ramp_s: 0.3e-3 },
        Envelope::Resonator { q: 3.0 },
        Envelope::Resonator { q: 5.0 },
        Envelope::Resonator { q: 7.85 },
        Envelope::Resonator { q: 11.0 },
        Envelope::Resonator { q: 15.0 },
    ];
    println!("auto = analyze's default: the capture's pings learn the envelope (first pass), then every ping is decided with it; stream = the library's PulseShape::Auto in one pass (initial template until the estimate)");
    println!("| true shape | SNR dB | CRB cm | told: RMSE cm | auto: RMSE cm | auto/told | auto/CRB | auto mean cm | stream: RMSE cm | stream/told | detected told/auto/stream % | estimate (detections, from ping) |");
    println!("|---|---|---|---|---|---|---|---|---|---|---|---|");
    for snr in [6.0, 10.0, 20.0] {
        for truth in &truths {
            let mut cfg = Scenario::White
                .config(&ScenarioParams {
                    seed: 3,
                    envelope: Some(*truth),
                    snr_db: Some(snr),
                    ..ScenarioParams::default()
                })
                .unwrap();
            cfg.beacon.velocity_ned_m_per_s = [0.3, 0.2, 0.0];
            let bound = crb::range_std_m(&cfg.waveform, 40_000.0, snr, 1500.0);
            let told = cfg.ranging_config();
            let (recs, tr) = run(cfg, told, 20.0, 4096);
            let (et, n) = errors(&recs, &tr);
            let mut a = told;
            a.pulse_shape = PulseShape::Auto;
            let (recs, tr, est) = run_auto(cfg, a, 20.0, 4096);
            let (es, _) = errors(&recs, &tr);
            let mut learnt = told;
            learnt.waveform.envelope = est.map_or(AUTO_INITIAL_ENVELOPE, |e| e.envelope);
            let (recs, tr) = run(cfg, learnt, 20.0, 4096);
            let (ea, _) = errors(&recs, &tr);
            println!(
                "| {truth} | {snr} | {:.2} | {:.2} | {:.2} | {:.2} | {:.2} | {:+.2} | {:.2} | {:.2} | {:.1} / {:.1} / {:.1} | {} |",
                bound * 100.0,
                rms(&et) * 100.0,
                rms(&ea) * 100.0,
                rms(&ea) / rms(&et),
                rms(&ea) / bound,
                mean(&ea) * 100.0,
                rms(&es) * 100.0,
                rms(&es) / rms(&et),
                100.0 * et.len() as f64 / n as f64,
                100.0 * ea.len() as f64 / n as f64,
                100.0 * es.len() as f64 / n as f64,
                est.map_or("none".to_string(), |e| format!("{:.4} ({}, {})", e.envelope, e.detections, e.from_ping)),
            );
        }
    }
}

fn matrix() {
    let truths = [
        Envelope::Rectangular,
        Envelope::Tapered { ramp_s: 50e-6 },
        Envelope::Tapered { ramp_s: 0.3e-3 },
        Envelope::Resonator { q: 3.0 },
        Envelope::Resonator { q: 8.0 },
        Envelope::Resonator { q: 15.0 },
    ];
    let templates = [
        Envelope::Rectangular,
        Envelope::Tapered { ramp_s: 50e-6 },
        Envelope::Tapered { ramp_s: 0.1e-3 },
        Envelope::Tapered { ramp_s: 0.3e-3 },
        Envelope::Resonator { q: 3.0 },
        Envelope::Resonator { q: 8.0 },
        Envelope::Resonator { q: 15.0 },
    ];
    for snr in [20.0, 6.0] {
        println!("SNR {snr} dB: RMSE cm (mean cm, detected %) of the true shape (rows) with a template (columns)");
        print!("{:>14} {:>8}", "true \\ told", "CRB");
        for t in &templates {
            print!(" {:>20}", t.to_string());
        }
        println!();
        for truth in &truths {
            let mut cfg = Scenario::White
                .config(&ScenarioParams {
                    seed: 3,
                    envelope: Some(*truth),
                    snr_db: Some(snr),
                    ..ScenarioParams::default()
                })
                .unwrap();
            cfg.beacon.velocity_ned_m_per_s = [0.3, 0.2, 0.0];
            let bound = crb::range_std_m(&cfg.waveform, 40_000.0, snr, 1500.0);
            print!("{:>14} {:>8.2}", truth.to_string(), bound * 100.0);
            for t in &templates {
                let mut rc = cfg.ranging_config();
                rc.waveform.envelope = *t;
                let (recs, tr) = run(cfg, rc, 10.0, 4096);
                let (e, n) = errors(&recs, &tr);
                print!(
                    " {:>6.2} ({:>5.2}, {:>3.0})",
                    rms(&e) * 100.0,
                    mean(&e) * 100.0,
                    100.0 * e.len() as f64 / n as f64
                );
            }
            println!();
        }
    }
}
