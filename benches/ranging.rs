//! Throughput of the ranging core's push path: 3 channels at 40 kHz, one
//! second of signal (5 pings at 20 dB, 1 ms tone) per iteration, reported
//! as samples per second (all channels); × real time = samples/s ÷ 120 000.
//! Before criterion, a CPU-time report runs the same push path on pings and
//! on noise alone (the worst case: every window misses on all channels and
//! runs the combined three-channel scan).
//! The naive oracle (whole capture, textbook correlation) runs beside it.
//!
//! The realistic capture of issue 8 item 10 (`synth::shuttle`): a UUV
//! shuttling 15 ↔ 60 m at 1.5 m/s, SNR falling by 1/r from 10 dB at 15 m,
//! surface (×−0.9) and bottom (×0.5) echoes, a 1 ms tone with 100 µs
//! raised-cosine edges: one full 62 s round trip per iteration, in chunks of
//! 4096 frames, by criterion and by CPU time (the goal: ≥ 1 500× real time on
//! one core).
//!
//! `cargo bench --profile fastrel --bench ranging` (the default bench profile
//! inherits the release profile's fat LTO); with a filter that matches no
//! criterion group (`-- zzz`) only the CPU-time reports run.

use criterion::{criterion_group, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use tracking_buoy::ranging::{naive, DetectionConfig, DetectorChoice, RangingConfig, RangingCore};
use tracking_buoy::rng::Rng;
use tracking_buoy::synth::{frames_for, shuttle, CaptureSynth};

/// The realistic capture: one round trip of `synth::shuttle::realistic_capture`.
fn realistic() -> (RangingConfig, [Vec<f32>; 3]) {
    let (cfg, motion) = shuttle::realistic_capture(3);
    let n0 = shuttle_frames(&motion, cfg.sample_rate_hz);
    let mut synth = CaptureSynth::new(cfg).unwrap();
    let mut x = [vec![0.0f32; n0], vec![0.0f32; n0], vec![0.0f32; n0]];
    let [a, b, c] = &mut x;
    synth
        .render_with_motion(
            a,
            b,
            c,
            &|t| motion.at(t),
            &shuttle::buoy_at_rest,
            &mut |_| {},
        )
        .unwrap();
    (cfg.ranging_config(), x)
}

/// Frames of one round trip (out and back), rounded up to whole seconds.
fn shuttle_frames(m: &shuttle::Shuttle, fs: f64) -> usize {
    let dz = m.depth_m - m.hydrophone_depth_m;
    let h = |r: f64| (r * r - dz * dz).sqrt();
    let round_trip_s = 2.0 * (h(m.far_m) - h(m.near_m)) / m.speed_m_per_s;
    frames_for(round_trip_s.ceil(), fs) as usize
}

fn push_all(core: &mut RangingCore, x: &[Vec<f32>; 3]) -> usize {
    core.reset();
    let mut n = 0;
    for chunk in 0..(x[0].len() / 4096 + 1) {
        let (s, e) = (chunk * 4096, ((chunk + 1) * 4096).min(x[0].len()));
        core.push_planar_f32(&x[0][s..e], &x[1][s..e], &x[2][s..e], &mut |r| {
            n += r.detected_count()
        })
        .unwrap();
    }
    n
}

fn capture(cfg: &RangingConfig, seconds: f64, pings: bool) -> [Vec<f32>; 3] {
    let fs = cfg.sample_rate_hz;
    let n = (seconds * fs) as usize;
    let mut rng = Rng::new(3);
    let mut out = [vec![0.0f32; n], vec![0.0f32; n], vec![0.0f32; n]];
    let amp = if pings { 0.1 } else { 0.0 };
    let noise = 0.1 / (2.0f64 * 100.0).sqrt();
    for (ch, x) in out.iter_mut().enumerate() {
        for (i, v) in x.iter_mut().enumerate() {
            let t = i as f64 / fs;
            let k = (t / cfg.interval_s).floor();
            let local = t - k * cfg.interval_s;
            let tau = 0.0731 + 0.00021 * ch as f64 + 0.013 * (k % 4.0);
            *v =
                (amp * cfg.waveform.value_at(local - tau, 0.3 * k) + noise * rng.gaussian()) as f32;
        }
    }
    out
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("ranging_push");
    let seconds = 1.0;
    for (name, detector) in [
        ("quadrature", DetectorChoice::Auto),
        ("direct", DetectorChoice::Direct),
    ] {
        let cfg = RangingConfig {
            detection: DetectionConfig {
                detector,
                ..DetectionConfig::default()
            },
            ..RangingConfig::default()
        };
        let x = capture(&cfg, seconds, true);
        let inter: Vec<f32> = (0..x[0].len())
            .flat_map(|i| [x[0][i], x[1][i], x[2][i]])
            .collect();
        let inter16: Vec<i16> = inter.iter().map(|&v| (v * 32767.0) as i16).collect();
        group.throughput(Throughput::Elements(3 * x[0].len() as u64));
        let mut core = RangingCore::new(cfg).unwrap();
        group.bench_function(BenchmarkId::new("planar_f32", name), |b| {
            b.iter(|| {
                core.reset();
                let mut n = 0;
                for chunk in 0..(x[0].len() / 4096 + 1) {
                    let (s, e) = (chunk * 4096, ((chunk + 1) * 4096).min(x[0].len()));
                    core.push_planar_f32(&x[0][s..e], &x[1][s..e], &x[2][s..e], &mut |r| {
                        n += r.detected_count()
                    })
                    .unwrap();
                }
                black_box(n)
            })
        });
        group.bench_function(BenchmarkId::new("interleaved_i16", name), |b| {
            b.iter(|| {
                core.reset();
                let mut n = 0;
                for chunk in inter16.chunks(3 * 4096) {
                    core.push_interleaved_i16(chunk, &mut |r| n += r.detected_count());
                }
                black_box(n)
            })
        });
        if name == "quadrature" {
            group.sample_size(10);
            group.bench_function(BenchmarkId::new("naive_oracle", name), |b| {
                b.iter(|| black_box(naive::process(&cfg, [&x[0], &x[1], &x[2]]).unwrap().len()))
            });
            group.sample_size(100);
        }
    }
    group.finish();
    let mut group = c.benchmark_group("ranging_realistic");
    let (cfg, x) = realistic();
    group.throughput(Throughput::Elements(3 * x[0].len() as u64));
    group.sample_size(10);
    let mut core = RangingCore::new(cfg).unwrap();
    group.bench_function("shuttle_15_60m_planar_f32", |b| {
        b.iter(|| black_box(push_all(&mut core, &x)))
    });
    group.finish();
}

/// The realistic capture by this thread's CPU time, and its detection rate.
fn realistic_cpu_report() {
    let (cfg, x) = realistic();
    let seconds = x[0].len() as f64 / cfg.sample_rate_hz;
    let mut core = RangingCore::new(cfg).unwrap();
    let iters = 20;
    let (w0, c0) = (std::time::Instant::now(), thread_cpu_s());
    let mut n = 0;
    for _ in 0..iters {
        n = push_all(&mut core, &x);
    }
    let wall = w0.elapsed().as_secs_f64();
    println!(
        "ranging_realistic (15 <-> 60 m, 10 dB at 15 m, echoes, 100 us edges), {iters} x {seconds:.0} s of 3 x 40 kHz, {n} channel fixes of {} per pass: wall {:.0}x real time",
        3 * (seconds / 0.2) as usize,
        iters as f64 * seconds / wall
    );
    if let (Some(a), Some(b)) = (c0, thread_cpu_s()) {
        println!(
            "  by this thread's CPU time ({:.2} s): {:.0}x real time",
            b - a,
            iters as f64 * seconds / (b - a)
        );
    }
}

/// This thread's CPU time (user + system), s, from /proc (Linux); None elsewhere.
fn thread_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/thread-self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are 14 and 15.
    let rest = &stat[stat.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Throughput by CPU time as well as wall time: on a shared machine the wall
/// clock also counts time the scheduler gave to other processes.
fn cpu_time_report(pings: bool) {
    let cfg = RangingConfig::default();
    let x = capture(&cfg, 1.0, pings);
    let what = if pings {
        "5 pings at 20 dB"
    } else {
        "noise only: every window misses on all channels and runs the combined scan"
    };
    let mut core = RangingCore::new(cfg).unwrap();
    let iters = 2000;
    let (w0, c0) = (std::time::Instant::now(), thread_cpu_s());
    let mut n = 0usize;
    for _ in 0..iters {
        core.reset();
        for chunk in 0..(x[0].len() / 4096 + 1) {
            let (s, e) = (chunk * 4096, ((chunk + 1) * 4096).min(x[0].len()));
            core.push_planar_f32(&x[0][s..e], &x[1][s..e], &x[2][s..e], &mut |r| {
                n += r.detected_count()
            })
            .unwrap();
        }
    }
    let wall = w0.elapsed().as_secs_f64();
    let samples = (iters * 3 * x[0].len()) as f64;
    println!(
        "ranging_push planar_f32 quadrature, {iters} × 1 s of 3 × 40 kHz, {what} ({n} detections): wall {:.0} M samples/s = {:.0}x real time",
        samples / wall / 1e6,
        iters as f64 / wall
    );
    if let (Some(a), Some(b)) = (c0, thread_cpu_s()) {
        let cpu = b - a;
        println!(
            "  by this thread's CPU time ({cpu:.2} s): {:.0} M samples/s = {:.0}x real time",
            samples / cpu / 1e6,
            iters as f64 / cpu
        );
    }
}

criterion_group!(benches, bench);

fn main() {
    cpu_time_report(true);
    cpu_time_report(false);
    realistic_cpu_report();
    benches();
    Criterion::default().configure_from_args().final_summary();
}
