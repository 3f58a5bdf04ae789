//! Throughput of `CaptureReader::next_block` (bulk decode) for every WAV
//! encoding hound reads, on an in-memory 3-channel 40 kHz capture of 10 s
//! (1.2 M samples), default blocks of 8192 frames. Reported as samples per
//! second (all channels); × real time = samples/s ÷ 120 000. hound's own
//! per-sample iterator over the same bytes runs beside it for reference.

#[path = "../tests/support/wav_spec.rs"]
mod wav_spec;
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use std::hint::black_box;
use std::io::Cursor;
use tracking_buoy::io::wav::{Block, CaptureReader, DEFAULT_BLOCK_FRAMES};
use tracking_buoy::rng::Rng;
use tracking_buoy::waveform::Waveform;

const FRAMES: usize = 400_000;

fn capture(bits: u16, container: u16, float: bool) -> Vec<u8> {
    let spec = wav_spec::spec_ex(bits, container, float);
    let mut rng = Rng::new(5);
    let mut c = Cursor::new(Vec::new());
    {
        let mut w = hound::WavWriter::new_with_spec_ex(&mut c, spec).unwrap();
        let full = f64::from(1u32 << (bits - 1));
        for _ in 0..FRAMES * 3 {
            let x = 0.1 * rng.gaussian();
            if float {
                w.write_sample(x as f32).unwrap();
            } else {
                w.write_sample((x * full).round().clamp(-full, full - 1.0) as i32)
                    .unwrap();
            }
        }
        w.finalize().unwrap();
    }
    c.into_inner()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("wav_decode");
    group.throughput(Throughput::Elements((FRAMES * 3) as u64));
    group.sample_size(20);
    for (name, bits, container, float) in [
        ("u8", 8u16, 1u16, false),
        ("i16", 16, 2, false),
        ("i24", 24, 3, false),
        ("i24_in_4", 24, 4, false),
        ("i32", 32, 4, false),
        ("f32", 32, 4, true),
    ] {
        let bytes = capture(bits, container, float);
        group.bench_function(BenchmarkId::new("bulk", name), |b| {
            b.iter(|| {
                let mut r = CaptureReader::from_reader(
                    &bytes[..],
                    Some(bytes.len() as u64),
                    &Waveform::default(),
                    DEFAULT_BLOCK_FRAMES,
                )
                .unwrap();
                let mut acc = 0.0f32;
                while let Some(b) = r.next_block().unwrap() {
                    acc += match b {
                        Block::I16(s) => f32::from(s[0]),
                        Block::F32(s) => s[0],
                    };
                }
                black_box(acc)
            })
        });
        if !float && bits != 16 {
            let scale = (-f32::from(bits - 1)).exp2();
            group.bench_function(BenchmarkId::new("hound_iterator", name), |b| {
                b.iter(|| {
                    let mut r = hound::WavReader::new(&bytes[..]).unwrap();
                    let acc: f32 = r.samples::<i32>().map(|v| v.unwrap() as f32 * scale).sum();
                    black_box(acc)
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
