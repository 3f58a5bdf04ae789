//! The bulk decoder of `CaptureReader` gives, sample for sample and bit for
//! bit, what hound's per-sample iterator gives (`i32` scaled by
//! 2^−(bits−1), `i16` raw counts, `f32` unchanged) for every encoding hound
//! reads: 8-bit unsigned, 16-, 24- (3- and 4-byte containers) and 32-bit
//! signed integer PCM, and 32-bit float. Files are written by
//! `hound::WavWriter` (WAVE_FORMAT_EXTENSIBLE, as hound writes 3 channels)
//! and read back with odd lengths, block sizes that leave a partial final
//! block, and extreme values; a proptest fills the data chunk with
//! arbitrary bytes (garbage top bytes of 24-in-4 containers, NaN payloads).

#[path = "support/wav_spec.rs"]
mod wav_spec;
use proptest::prelude::*;
use std::io::Cursor;
use std::path::PathBuf;
use tracking_buoy::io::wav::{Block, CaptureReader, SampleEncoding, DEFAULT_BLOCK_FRAMES};
use tracking_buoy::rng::Rng;
use tracking_buoy::waveform::Waveform;

/// (valid bits, container bytes, float).
const ENCODINGS: [(u16, u16, bool); 6] = [
    (8, 1, false),
    (16, 2, false),
    (24, 3, false),
    (24, 4, false),
    (32, 4, false),
    (32, 4, true),
];

/// One decoded sample, comparable bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum S {
    I16(i16),
    F32(u32),
}

/// Extremes first, then deterministic pseudo-random values over the full range.
fn values(bits: u16, float: bool, n: usize, seed: u64) -> Vec<f64> {
    let mut rng = Rng::new(seed);
    let extremes: Vec<f64> = if float {
        vec![
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -1.0,
            1.0,
            -0.0,
            f64::from(f32::MAX),
            f64::from(f32::MIN_POSITIVE) / 4.0,
        ]
    } else {
        let max = (1i64 << (bits - 1)) - 1;
        let min = -(1i64 << (bits - 1));
        vec![
            min as f64,
            max as f64,
            0.0,
            -1.0,
            1.0,
            (min + 1) as f64,
            (max - 1) as f64,
        ]
    };
    (0..n)
        .map(|k| match extremes.get(k) {
            Some(&v) => v,
            None if float => rng.uniform_in(-1.5, 1.5),
            None => {
                let lo = -(1i64 << (bits - 1)) as f64;
                (rng.uniform() * (1u64 << bits) as f64 + lo).floor()
            }
        })
        .collect()
}

fn write_wav<W: std::io::Write + std::io::Seek>(
    w: W,
    bits: u16,
    container: u16,
    float: bool,
    vals: &[f64],
) {
    let mut w =
        hound::WavWriter::new_with_spec_ex(w, wav_spec::spec_ex(bits, container, float)).unwrap();
    for &v in vals {
        if float {
            w.write_sample(v as f32).unwrap();
        } else {
            w.write_sample(v as i32).unwrap();
        }
    }
    w.finalize().unwrap();
}

/// hound's own decode of the file, through its per-sample iterator.
fn hound_decode<R: std::io::Read>(r: R) -> Vec<S> {
    let mut r = hound::WavReader::new(r).unwrap();
    let spec = r.spec();
    match (spec.sample_format, spec.bits_per_sample) {
        (hound::SampleFormat::Float, _) => r
            .samples::<f32>()
            .map(|v| S::F32(v.unwrap().to_bits()))
            .collect(),
        (_, 16) => r.samples::<i16>().map(|v| S::I16(v.unwrap())).collect(),
        (_, bits) => {
            let scale = (-f32::from(bits - 1)).exp2();
            r.samples::<i32>()
                .map(|v| S::F32((v.unwrap() as f32 * scale).to_bits()))
                .collect()
        }
    }
}

/// Everything the bulk reader hands out, and the size of each block.
fn bulk_decode<R: std::io::Read>(mut r: CaptureReader<R>) -> (Vec<S>, Vec<usize>) {
    let mut all = Vec::new();
    let mut sizes = Vec::new();
    while let Some(b) = r.next_block().unwrap() {
        sizes.push(b.frames());
        match b {
            Block::I16(s) => all.extend(s.iter().map(|&v| S::I16(v))),
            Block::F32(s) => all.extend(s.iter().map(|v| S::F32(v.to_bits()))),
        }
    }
    (all, sizes)
}

fn temp_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("tb-wav-decode-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn files_decode_like_hounds_iterator_in_every_encoding_and_block_size() {
    let dir = temp_dir();
    for (e, &(bits, container, float)) in ENCODINGS.iter().enumerate() {
        for frames in [1usize, 2, 999, DEFAULT_BLOCK_FRAMES + 1] {
            let vals = values(bits, float, frames * 3, 17 + e as u64);
            let path = dir.join(format!("b{bits}-c{container}-f{float}-n{frames}.wav"));
            write_wav(
                std::io::BufWriter::new(std::fs::File::create(&path).unwrap()),
                bits,
                container,
                float,
                &vals,
            );
            let want = hound_decode(std::io::BufReader::new(std::fs::File::open(&path).unwrap()));
            assert_eq!(want.len(), frames * 3);

            // The file path: default blocks, a partial last block for 8193.
            let r = CaptureReader::open(&path, &Waveform::default()).unwrap();
            assert_eq!(r.info().bytes_per_sample, container);
            let enc = if float {
                SampleEncoding::Float32
            } else {
                SampleEncoding::Int { bits }
            };
            assert_eq!(r.info().encoding, enc);
            let (got, sizes) = bulk_decode(r);
            assert!(
                got == want,
                "{bits}/{container} float={float} {frames} frames"
            );
            if frames > DEFAULT_BLOCK_FRAMES {
                assert_eq!(sizes, vec![DEFAULT_BLOCK_FRAMES, 1]);
            }

            // In-memory, odd block sizes.
            let bytes = std::fs::read(&path).unwrap();
            for block in [1usize, 7, 1000] {
                let r = CaptureReader::from_reader(
                    &bytes[..],
                    Some(bytes.len() as u64),
                    &Waveform::default(),
                    block,
                )
                .unwrap();
                let (got, sizes) = bulk_decode(r);
                assert!(
                    got == want,
                    "{bits}/{container} float={float} block {block}"
                );
                assert_eq!(sizes.iter().sum::<usize>(), frames);
                assert!(sizes.iter().all(|&s| s >= 1 && s <= block));
            }
        }
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn extremes_have_the_expected_full_scale_values() {
    // u8 0 / 255, i24 min / max, i32 min / max, as f32 full scale.
    let expect: [(u16, u16, [f32; 2]); 4] = [
        (8, 1, [-1.0, 127.0 / 128.0]),
        (24, 3, [-1.0, 8_388_607.0 / 8_388_608.0]),
        (24, 4, [-1.0, 8_388_607.0 / 8_388_608.0]),
        // i32::MAX rounds to 2^31 in f32 (hound's i32 as f32 does the same).
        (32, 4, [-1.0, 1.0]),
    ];
    for (bits, container, [lo, hi]) in expect {
        let vals = values(bits, false, 3, 1);
        let mut c = Cursor::new(Vec::new());
        write_wav(&mut c, bits, container, false, &vals);
        let bytes = c.into_inner();
        let mut r = CaptureReader::from_reader(&bytes[..], None, &Waveform::default(), 8).unwrap();
        let Some(Block::F32(s)) = r.next_block().unwrap() else {
            panic!("{bits}-bit must give f32 blocks")
        };
        assert_eq!(&s[..3], &[lo, hi, 0.0], "{bits} bits in {container} bytes");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_data_bytes_decode_like_hound(kind in 0usize..6, frames in 1usize..40,
                                              seed in any::<u64>(), block in 1usize..17) {
        let (bits, container, float) = ENCODINGS[kind];
        let mut c = Cursor::new(Vec::new());
        write_wav(&mut c, bits, container, float, &vec![0.0; frames * 3]);
        let mut bytes = c.into_inner();
        let data_len = frames * 3 * usize::from(container);
        let start = bytes.len() - data_len;
        let mut rng = Rng::new(seed);
        for b in &mut bytes[start..] {
            *b = rng.next_u64() as u8;
        }
        let want = hound_decode(&bytes[..]);
        let r = CaptureReader::from_reader(&bytes[..], Some(bytes.len() as u64),
                                           &Waveform::default(), block).unwrap();
        let (got, _) = bulk_decode(r);
        prop_assert_eq!(got, want);
    }
}
