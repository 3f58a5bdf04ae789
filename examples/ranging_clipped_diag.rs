//! Diagnostic of the ranging core on clipped int16 captures: per-fix error
//! beside the censored-data Cramér–Rao bound of that very ping (the Fisher
//! information of the samples the converter did not saturate, plus what a
//! saturated sample says: |s| ≥ clip, a Tobit term), the sub-sample offset,
//! the carrier phase and how many ramp samples survive.
//!
//! `cargo run --profile fastrel --example ranging_clipped_diag -- [SEED] [SNR_DB] [DRIFT] [rect]`
//! (defaults 3, 20 dB, drift 0 m/s: the synth `clipped` preset row of
//! `ranging_accuracy`; a drift makes the sub-sample offset vary from ping to ping).

use std::f64::consts::PI;
use tracking_buoy::ranging::{crb, PingRecord, RangingCore};
use tracking_buoy::synth::{frames_for, CaptureSynth, PingTruth, Scenario, ScenarioParams};
use tracking_buoy::waveform::Waveform;

struct Fix {
    ping: u64,
    ch: usize,
    err_m: f64,
    frac: f64,
    phase: f64,
    crb_cens_m: f64,
    crb_plain_m: f64,
    ramp_kept: usize,
    kept: usize,
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let seed: u64 = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(3);
    let snr_db: f64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(20.0);
    let drift: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let rect = args.get(4).is_some_and(|s| s == "rect");
    let seconds = 20.0;
    let wf = if rect {
        Waveform::default()
    } else {
        Waveform::default().with_ramps(100e-6)
    };
    let mut cfg = Scenario::Clipped
        .config(&ScenarioParams {
            seed,
            snr_db: Some(snr_db),
            ..ScenarioParams::default()
        })
        .expect("preset");
    cfg.waveform = wf;
    cfg.beacon.velocity_ned_m_per_s = [drift, 0.6 * drift, 0.0];
    let fs = cfg.sample_rate_hz;
    let c_m_s = cfg.sound_speed_m_per_s;
    let gain = cfg.output_gain;
    let sigma = cfg.noise_rms_fs * gain;
    let rcfg = cfg.ranging_config();
    let clip = rcfg.detection.clip_level as f64;
    let mut synth = CaptureSynth::new(cfg).expect("synth");
    let mut core = RangingCore::new(rcfg).expect("core");
    let total = frames_for(seconds, fs) as usize;
    let block = 4000;
    let mut x = [
        vec![0.0f32; block],
        vec![0.0f32; block],
        vec![0.0f32; block],
    ];
    let mut q = [vec![0i16; block], vec![0i16; block], vec![0i16; block]];
    let mut truths: Vec<PingTruth> = vec![];
    let mut recs: Vec<PingRecord> = vec![];
    let mut done = 0;
    while done < total {
        let n = block.min(total - done);
        let [a, b, c] = &mut x;
        synth
            .render(&mut a[..n], &mut b[..n], &mut c[..n], &mut |t| {
                truths.push(*t)
            })
            .expect("render");
        for ch in 0..3 {
            for i in 0..n {
                q[ch][i] = (x[ch][i] * 32768.0).round().clamp(-32768.0, 32767.0) as i16;
            }
        }
        core.push_planar_i16(&q[0][..n], &q[1][..n], &q[2][..n], &mut |r| recs.push(*r))
            .expect("push");
        done += n;
    }
    let ramp_samples = match wf.envelope {
        tracking_buoy::waveform::Envelope::Tapered { ramp_s } => (ramp_s * fs).ceil() as i64,
        _ => 1,
    };
    let mut fixes = vec![];
    let mut missed = 0;
    for r in &recs {
        let Some(t) = truths.iter().find(|t| t.ping == r.ping) else {
            continue;
        };
        for ch in 0..3 {
            let tr = t.channels[ch];
            let Some(a) = r.channels[ch] else {
                missed += 1;
                continue;
            };
            let tau = tr.arrival_s * fs;
            let amp = tr.amplitude_fs * gain;
            // Start-referred phase: sin(2π f0 (t − t_k) + φ_rx) = value_at(t − τ, φ).
            let ph = 2.0 * PI * wf.carrier_hz * (tr.arrival_s - t.emission_s) + tr.phase_rad;
            let (frac, phase_rel) = (tau - tau.floor(), ph);
            let at = |clip_level: f64| {
                crb::clipped_arrival_time_std_at_samples(
                    &wf, fs, frac, phase_rel, amp, sigma, clip_level,
                )
            };
            let (cens, plain) = (at(clip), at(f64::INFINITY));
            let len = (wf.duration_s * fs).ceil() as i64;
            let (mut kept, mut ramp_kept) = (0, 0);
            for n in tau.ceil() as i64..tau.ceil() as i64 + len {
                let s = amp * wf.value_at((n as f64 - tau) / fs, ph);
                if s.abs() < clip {
                    kept += 1;
                    let k = n - tau.ceil() as i64;
                    if k < ramp_samples || k >= len - ramp_samples {
                        ramp_kept += 1;
                    }
                }
            }
            fixes.push(Fix {
                ping: r.ping,
                ch,
                err_m: a.range_m - tr.range_m,
                frac: tau - tau.floor(),
                phase: ph.rem_euclid(0.5 * PI),
                crb_cens_m: cens * c_m_s / fs,
                crb_plain_m: plain * c_m_s / fs,
                ramp_kept,
                kept,
            });
        }
    }
    let nf = fixes.len().max(1) as f64;
    let rms =
        |f: &dyn Fn(&Fix) -> f64| (fixes.iter().map(|x| f(x).powi(2)).sum::<f64>() / nf).sqrt();
    let mean_err = fixes.iter().map(|f| f.err_m).sum::<f64>() / nf;
    let max = fixes.iter().map(|f| f.err_m.abs()).fold(0.0, f64::max);
    // Normalised error: how many of its own censored CRBs each fix is off.
    let z_rms = rms(&|f| f.err_m / f.crb_cens_m);
    let z_max = fixes
        .iter()
        .map(|f| (f.err_m / f.crb_cens_m).abs())
        .fold(0.0, f64::max);
    println!(
        "seed {seed}, {snr_db} dB, drift {drift} m/s, {}: {} fixes, {missed} missed, σ = {sigma:.4} FS",
        if rect { "rect" } else { "ramped" },
        fixes.len()
    );
    println!(
        "RMSE {:.3} cm (bias {:+.3} cm), max {:.3} cm; RMS censored CRB {:.3} cm, RMS unclipped CRB {:.3} cm",
        rms(&|f| f.err_m) * 100.0,
        mean_err * 100.0,
        max * 100.0,
        rms(&|f| f.crb_cens_m) * 100.0,
        rms(&|f| f.crb_plain_m) * 100.0
    );
    println!(
        "library bound averaged over offsets and phases (crb::clipped_range_std_m): {:.3} cm",
        crb::clipped_range_std_m(&wf, fs, snr_db, 2.0, clip, c_m_s) * 100.0
    );
    println!(
        "error / own censored CRB: RMS {z_rms:.2}, max {z_max:.2} (Gaussian max of {} ≈ {:.1})",
        fixes.len(),
        (2.0 * nf.ln()).sqrt()
    );
    let mut by_chan = [(0.0, 0.0, 0.0, 0usize); 3];
    for f in &fixes {
        let e = &mut by_chan[f.ch];
        e.0 += f.err_m;
        e.1 += f.err_m * f.err_m;
        e.2 += f.crb_cens_m * f.crb_cens_m;
        e.3 += 1;
    }
    for (ch, e) in by_chan.iter().enumerate() {
        let n = e.3.max(1) as f64;
        let fr = fixes.iter().find(|f| f.ch == ch).map_or(0.0, |f| f.frac);
        println!(
            "  ch {ch}: bias {:+.3} cm, RMSE {:.3} cm, RMS censored CRB {:.3} cm (offset of first fix {fr:.2})",
            e.0 / n * 100.0,
            (e.1 / n).sqrt() * 100.0,
            (e.2 / n).sqrt() * 100.0
        );
    }
    // Error vs carrier phase at the start (mod π/2: at fs = 4 f0 the sample
    // pattern repeats every quarter period).
    println!("  by start phase mod π/2 (8 bins): RMSE cm / RMS censored CRB cm / count");
    for bin in 0..8 {
        let lo = bin as f64 * PI / 16.0;
        let sel: Vec<&Fix> = fixes
            .iter()
            .filter(|f| f.phase >= lo && f.phase < lo + PI / 16.0)
            .collect();
        let n = sel.len().max(1) as f64;
        println!(
            "    [{:.2}, {:.2}): {:.3} / {:.3} / {}",
            lo,
            lo + PI / 16.0,
            (sel.iter().map(|f| f.err_m.powi(2)).sum::<f64>() / n).sqrt() * 100.0,
            (sel.iter().map(|f| f.crb_cens_m.powi(2)).sum::<f64>() / n).sqrt() * 100.0,
            sel.len()
        );
    }
    let mut worst: Vec<&Fix> = fixes.iter().collect();
    worst.sort_by(|a, b| b.err_m.abs().total_cmp(&a.err_m.abs()));
    println!("  worst fixes: ping ch err_cm frac phase crb_cens_cm crb_plain_cm kept ramp_kept");
    for f in worst.iter().take(8) {
        println!(
            "    {:3} {} {:+.3} {:.2} {:.2} {:.3} {:.3} {} {}",
            f.ping,
            f.ch,
            f.err_m * 100.0,
            f.frac,
            f.phase,
            f.crb_cens_m * 100.0,
            f.crb_plain_m * 100.0,
            f.kept,
            f.ramp_kept
        );
    }
}
