//! Property tests of the WAV capture reader: arbitrary bytes never panic, and
//! a valid header followed by arbitrary (possibly cut) data gives either
//! samples or a typed error.

#[path = "support/wav_spec.rs"]
mod wav_spec;
use proptest::prelude::*;
use std::io::Cursor;
use tracking_buoy::io::wav::{Block, CaptureReader, WavReadError};
use tracking_buoy::waveform::Waveform;

/// Reads everything; returns the number of samples or the error.
fn drain(bytes: &[u8], known_len: bool, block: usize) -> Result<usize, WavReadError> {
    let len = known_len.then_some(bytes.len() as u64);
    let mut r = CaptureReader::from_reader(bytes, len, &Waveform::default(), block)?;
    let mut n = 0;
    while let Some(b) = r.next_block()? {
        n += match b {
            Block::I16(s) => s.len(),
            Block::F32(s) => s.len(),
        };
    }
    Ok(n)
}

fn header(bits: u16, float: bool, frames: usize) -> Vec<u8> {
    let spec = wav_spec::spec_ex(bits, bits / 8, float).spec;
    let mut c = Cursor::new(Vec::new());
    {
        let mut w = hound::WavWriter::new(&mut c, spec).unwrap();
        for _ in 0..frames * 3 {
            if float {
                w.write_sample(0.0f32).unwrap();
            } else {
                w.write_sample(0i32).unwrap();
            }
        }
        w.finalize().unwrap();
    }
    c.into_inner()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..300),
                                   known in any::<bool>(), block in 1usize..64) {
        let _ = drain(&bytes, known, block);
    }

    #[test]
    fn riff_prefixed_garbage_never_panics(tail in proptest::collection::vec(any::<u8>(), 0..200),
                                          known in any::<bool>()) {
        let mut bytes = b"RIFF\x00\x01\x00\x00WAVEfmt ".to_vec();
        bytes.extend_from_slice(&tail);
        let _ = drain(&bytes, known, 5);
    }

    #[test]
    fn mutated_valid_headers_never_panic(kind in 0usize..5, frames in 0usize..20,
                                         flips in proptest::collection::vec((0usize..80, any::<u8>()), 0..4),
                                         cut in 0usize..400, known in any::<bool>(), block in 1usize..9) {
        let (bits, float) = [(8, false), (16, false), (24, false), (32, false), (32, true)][kind];
        let mut bytes = header(bits, float, frames);
        for (at, v) in flips {
            if at < bytes.len() {
                bytes[at] = v;
            }
        }
        bytes.truncate(bytes.len().saturating_sub(cut));
        match drain(&bytes, known, block) {
            Ok(n) => prop_assert_eq!(n % 3, 0),
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }

    #[test]
    fn rf64_prefixed_garbage_never_panics(tail in proptest::collection::vec(any::<u8>(), 0..200),
                                          known in any::<bool>(), block in 1usize..9) {
        let mut bytes = b"RF64\xff\xff\xff\xffWAVEds64\x1c\0\0\0".to_vec();
        bytes.extend_from_slice(&tail);
        let _ = drain(&bytes, known, block);
    }

    #[test]
    fn odd_chunks_before_data_with_or_without_pad(len in 0usize..40, pad in any::<bool>(),
                                                  fill in any::<u8>(), block in 1usize..9) {
        // A valid 16-bit file with an extra chunk of `len` bytes of `fill`
        // (odd lengths padded or not) after fmt: always the same samples.
        let good = header(16, false, 5);
        let mut bytes = good[..60].to_vec();
        bytes.extend_from_slice(b"JUNK");
        bytes.extend_from_slice(&(len as u32).to_le_bytes());
        bytes.extend(std::iter::repeat_n(fill, len));
        if len % 2 == 1 && pad {
            bytes.push(0);
        }
        bytes.extend_from_slice(&good[60..]);
        let riff_len = (bytes.len() - 8) as u32;
        bytes[4..8].copy_from_slice(&riff_len.to_le_bytes());
        prop_assert_eq!(drain(&bytes, true, block).unwrap(), 15);
    }

    #[test]
    fn cut_files_are_reported_truncated(kind in 0usize..5, frames in 1usize..50, cut in 1usize..40) {
        let (bits, float) = [(8, false), (16, false), (24, false), (32, false), (32, true)][kind];
        let bytes = header(bits, float, frames);
        let data = bytes.len() - 68;
        prop_assume!(cut <= data);
        let cut_bytes = &bytes[..bytes.len() - cut];
        prop_assert!(matches!(drain(cut_bytes, true, 4), Err(WavReadError::Truncated { .. })), "known length");
        prop_assert!(matches!(drain(cut_bytes, false, 4), Err(WavReadError::EndedEarly { .. })), "unknown length");
    }
}
