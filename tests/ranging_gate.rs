//! Track-gated detection (issue 8 item 6, `ranging::gate`) on the capture
//! of `tracking_buoy::synth::gate_trial`: a 2 ms pulse from a UUV moving at
//! 1.5 m/s, a track acquired in 2 s at 10 dB, then the SNR under test.
//! Asserts the levels `examples/gate_snr.rs` measured on these seeds, minus
//! a margin, so a regression fails CI; and that the gate never makes a fix
//! out of a noise-only window more often than the goal allows.
//!
//! Re-measure with `cargo test --profile test --test ranging_gate -- --nocapture`.

use tracking_buoy::synth::gate_trial::{run, GateScore};

const SECONDS: f64 = 10.0;

// Measured (`cargo run --profile test --example gate_snr -- --seeds 2
// --seconds 10`, the same seeds and lengths, default
// `false_alarm_per_ping` 3e-5, the joint gate of session 8 with session
// 12's first-exceedance threshold, `ranging::scan_tail`): at −6 dB the gate
// detects 95.6 % (281/294) of the channel-pings, 29 of them more than
// 0.5 m off (88.4 %, 26 off with the union bound of sessions 8–11);
// without it 55.1 % (162/294), 15 off. At 0 dB both detect all 294. The 16
// noise-run seeds: 394 silent windows, 0 arrivals.

/// Detection with the gate at −6 dB, at least: measured 95.6 % minus 4
/// points.
const MIN_GATED_DETECTION: f64 = 0.916;
/// The gate's gain over the whole window at −6 dB, at least: measured
/// 40.5 points, half of it.
const MIN_GAIN: f64 = 0.20;
/// Fixes more than 0.5 m off with the gate at −6 dB, at most: measured 29
/// plus 15 %, rounded up.
const MAX_GATED_WRONG: usize = 34;

/// The three channels of `cfg`'s capture, `frames` long.
fn render(cfg: tracking_buoy::synth::SynthConfig, frames: usize) -> [Vec<f32>; 3] {
    let mut x = [vec![0f32; frames], vec![0f32; frames], vec![0f32; frames]];
    let [a, b, c] = &mut x;
    tracking_buoy::synth::CaptureSynth::new(cfg)
        .unwrap()
        .render(a, b, c, &mut |_| {})
        .unwrap();
    x
}

fn total(seeds: std::ops::Range<u64>, snr_db: f64, drop: f64, gate: bool) -> GateScore {
    let mut t = GateScore::default();
    for k in seeds {
        t.add(&run(k, snr_db, SECONDS, drop, gate).expect("trial"));
    }
    t
}

#[test]
fn gate_detects_more_at_minus_6_db() {
    let off = total(1000..1002, -6.0, 0.0, false);
    let on = total(1000..1002, -6.0, 0.0, true);
    println!(
        "-6 dB: no gate {:.1} % ({}/{}, {} off by > 0.5 m), gate {:.1} % ({}/{}, {} off), gated windows {}",
        100.0 * off.detection(),
        off.detected,
        off.expected,
        off.wrong,
        100.0 * on.detection(),
        on.detected,
        on.expected,
        on.wrong,
        on.gated
    );
    assert!(on.gated > 0, "the gate never opened");
    assert!(on.detection() >= MIN_GATED_DETECTION, "{}", on.detection());
    assert!(
        on.detection() > off.detection() + MIN_GAIN,
        "{} vs {}",
        on.detection(),
        off.detection()
    );
    assert!(on.wrong <= MAX_GATED_WRONG, "{}", on.wrong);
}

/// A strong ping's channels all join the gated fix: the gate may never
/// detect less than the whole window (a channel fading below its
/// neighbours is admitted at the noise level, `gate::channel_floor`).
#[test]
fn gate_loses_nothing_at_0_db() {
    let off = total(1000..1002, 0.0, 0.0, false);
    let on = total(1000..1002, 0.0, 0.0, true);
    println!(
        "0 dB: no gate {}/{}, gate {}/{} ({} gated windows)",
        off.detected, off.expected, on.detected, on.expected, on.gated
    );
    assert!(on.gated > 0, "the gate never opened");
    assert!(
        on.detected >= off.detected,
        "{} < {}",
        on.detected,
        off.detected
    );
}

#[test]
fn gated_noise_only_windows_make_no_false_fix() {
    let on = total(5000..5016, -6.0, 0.5, true);
    println!(
        "silent windows {}, with an arrival {}, arrivals {}, gated windows {}",
        on.silent_windows, on.false_windows, on.invented, on.gated
    );
    // Most silent windows lie inside a held track: the gate was open.
    assert!(
        on.gated as usize >= on.silent_windows,
        "{} {}",
        on.gated,
        on.silent_windows
    );
    assert!(on.silent_windows >= 350, "{}", on.silent_windows);
    assert_eq!(on.invented, 0);
}

#[test]
fn gated_output_does_not_depend_on_chunking() {
    use tracking_buoy::ranging::{naive, RangingCore};
    use tracking_buoy::synth::{frames_for, gate_trial};
    let cfg = gate_trial::config(7, 0.0, 0.3);
    let n = frames_for(4.0, cfg.sample_rate_hz) as usize;
    let x = render(cfg, n);
    let mut rc = cfg.ranging_config();
    rc.gate.enabled = true;
    let run = |chunks: &[usize]| {
        let mut core = RangingCore::new(rc).unwrap();
        let mut recs = Vec::new();
        let (mut i, mut k) = (0, 0);
        while i < n {
            let len = chunks[k % chunks.len()].min(n - i);
            core.push_planar_f32(
                &x[0][i..i + len],
                &x[1][i..i + len],
                &x[2][i..i + len],
                &mut |r| recs.push(*r),
            )
            .unwrap();
            i += len;
            k += 1;
        }
        (recs, core.gated_pings())
    };
    let (whole, gated) = run(&[usize::MAX]);
    let counts: Vec<usize> = whole.iter().map(|r| r.detected_count()).collect();
    assert!(gated >= 5, "{gated} {counts:?}");
    assert!(whole.iter().any(|r| r.detected_count() > 0));
    assert_eq!(run(&[1, 7, 4093, 13, 2, 999]), (whole.clone(), gated));
    // The naive oracle shares `decide_ping` and its track.
    let slow = naive::process(&rc, [&x[0], &x[1], &x[2]]).unwrap();
    assert_eq!(slow.len(), whole.len());
    for (s, w) in slow.iter().zip(&whole) {
        assert_eq!(s.detected_count(), w.detected_count(), "ping {}", w.ping);
    }
}

/// A dead hydrophone (all zeros: no noise level) leaves the gate to the
/// other two channels, summed against their own threshold: nothing is
/// reported on it, and the gate still detects more than the whole window.
#[test]
fn a_dead_channel_leaves_the_gate_to_the_other_two() {
    use tracking_buoy::ranging::RangingCore;
    use tracking_buoy::synth::{frames_for, gate_trial};
    let count = |gate: bool| {
        let mut per_channel = [0usize; 3];
        let mut gated = 0;
        for seed in 1000..1002u64 {
            let cfg = gate_trial::config(seed, -6.0, 0.0);
            let acq = gate_trial::config(seed ^ 0x5eed, gate_trial::ACQUISITION_SNR_DB, 0.0);
            let fs = cfg.sample_rate_hz;
            let n = frames_for(gate_trial::ACQUISITION_S + SECONDS, fs) as usize;
            let acq_n = (gate_trial::ACQUISITION_S * fs).round() as usize;
            let mut x = render(cfg, n);
            let y = render(acq, acq_n);
            for ch in 0..2 {
                let (d, s) = (&mut x[ch], &y[ch]);
                d[..acq_n].copy_from_slice(&s[..acq_n]);
            }
            x[2].fill(0.0);
            let mut rc = cfg.ranging_config();
            rc.gate.enabled = gate;
            let mut core = RangingCore::new(rc).unwrap();
            let first = (gate_trial::ACQUISITION_S / cfg.interval_s).round() as u64;
            core.push_planar_f32(&x[0], &x[1], &x[2], &mut |r| {
                if r.ping >= first {
                    for (k, a) in r.channels.iter().enumerate() {
                        per_channel[k] += usize::from(a.is_some());
                    }
                }
            })
            .unwrap();
            gated += core.gated_pings();
        }
        (per_channel, gated)
    };
    let (off, _) = count(false);
    let (on, gated) = count(true);
    println!("dead channel 2, -6 dB: no gate {off:?}, gate {on:?}, gated windows {gated}");
    assert!(gated > 0, "the gate never opened");
    assert_eq!(on[2], 0);
    assert_eq!(off[2], 0);
    // Measured: 8 + 8 of the 2 × 98 pings without the gate, 57 + 57 with
    // it (49 + 49 with the union bound of sessions 8–11; before session 8's
    // dead-channel rule the gate gave up on the ping: 8 + 8). At least half
    // that gain.
    assert!(on[0] + on[1] >= off[0] + off[1] + 49, "{on:?} vs {off:?}");
}
