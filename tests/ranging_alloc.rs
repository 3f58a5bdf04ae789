//! The push path of the ranging core never touches the heap after
//! construction: a counting global allocator proves it. (`unsafe` is
//! needed to implement `GlobalAlloc`; it is confined to this test file.)

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use tracking_buoy::ranging::{PulseShape, RangingConfig, RangingCore};
use tracking_buoy::rng::Rng;
use tracking_buoy::waveform::{Modulation, Waveform};

struct Counting;

static COUNTING: AtomicBool = AtomicBool::new(false);
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.load(Ordering::SeqCst) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        if COUNTING.load(Ordering::SeqCst) {
            ALLOCS.fetch_add(1, Ordering::SeqCst);
        }
        System.realloc(ptr, layout, new_size)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn stream(cfg: &RangingConfig, seconds: f64, seed: u64) -> Vec<f32> {
    let fs = cfg.sample_rate_hz;
    let n = (seconds * fs) as usize;
    let mut rng = Rng::new(seed);
    let mut x = vec![0.0f32; 3 * n];
    for (i, f) in x.chunks_exact_mut(3).enumerate() {
        let t = i as f64 / fs;
        let k = (t / cfg.interval_s).floor();
        let local = t - k * cfg.interval_s;
        for (ch, s) in f.iter_mut().enumerate() {
            let tau = 0.05 + 0.0003 * ch as f64 + 0.0001 * (k % 3.0);
            let mut v = 0.3 * cfg.waveform.value_at(local - tau, 0.4) + 0.01 * rng.gaussian();
            // Clicks, clipping and garbage.
            if rng.chance(1e-3) {
                v = 5.0;
            }
            if rng.chance(1e-4) {
                v = f64::NAN;
            }
            if rng.chance(1e-4) {
                v = f64::INFINITY;
            }
            // Spurious short bursts.
            if (0.12..0.1204).contains(&local) {
                v += 0.3 * (2.0 * std::f64::consts::PI * 10_200.0 * local).sin();
            }
            *s = v as f32;
        }
    }
    x
}

/// Returns the windows the last stream decided inside a track gate.
fn count_allocs(cfg: RangingConfig) -> u64 {
    let x = stream(&cfg, 1.3, 9);
    let xi: Vec<i16> = x
        .iter()
        .map(|&v| (v.clamp(-1.0, 1.0) * 32767.0) as i16)
        .collect();
    let planar: Vec<Vec<f32>> = (0..3)
        .map(|ch| x.iter().skip(ch).step_by(3).copied().collect())
        .collect();
    let mut core = RangingCore::new(cfg).unwrap();
    let mut detected = 0usize;
    let mut pings = 0usize;
    COUNTING.store(true, Ordering::SeqCst);
    {
        let mut sink = |r: &tracking_buoy::ranging::PingRecord| {
            pings += 1;
            detected += r.detected_count();
        };
        for chunk in x.chunks(1 + 3 * 997) {
            core.push_interleaved_f32(chunk, &mut sink);
        }
        core.reset();
        for chunk in xi.chunks(5) {
            core.push_interleaved_i16(chunk, &mut sink);
        }
        core.reset();
        core.push_planar_f32(&planar[0], &planar[1], &planar[2], &mut sink)
            .unwrap();
    }
    COUNTING.store(false, Ordering::SeqCst);
    assert_eq!(ALLOCS.load(Ordering::SeqCst), 0, "push allocated");
    if cfg.pulse_shape == PulseShape::Auto {
        assert!(core.shape().is_some(), "the shape estimate did not run");
    }
    assert!(pings >= 15, "{pings}");
    assert!(detected >= 30, "{detected}");
    core.gated_pings()
}

#[test]
fn push_paths_do_not_allocate() {
    // One test function so the global counter is not shared between threads.
    assert_eq!(count_allocs(RangingConfig::default()), 0);
    // The track gate (`ranging::gate`): trusted after 3 pings, so the last
    // stream's later pings are decided inside it, without allocating.
    // (`stream` puts channel C 0.9 m behind A: an array of side 1 m.)
    let mut gated = RangingConfig::default();
    gated.gate.enabled = true;
    gated.detection.array_side_m = 1.0;
    assert!(count_allocs(gated) >= 2);
    count_allocs(RangingConfig {
        waveform: Waveform::default().with_ramps(100e-6),
        ..RangingConfig::default()
    });
    // Learning the pulse shape (`ranging::shape`, one-path and two-path
    // fits of every family member on the first strong detections) runs
    // inside the push path too.
    count_allocs(RangingConfig {
        waveform: Waveform::default().with_ramps(100e-6),
        pulse_shape: PulseShape::Auto,
        ..RangingConfig::default()
    });
    count_allocs(RangingConfig {
        sample_rate_hz: 48_000.0,
        waveform: Waveform {
            modulation: Modulation::LinearChirp { end_hz: 12_000.0 },
            ..Waveform::default()
        },
        ..RangingConfig::default()
    });
}
