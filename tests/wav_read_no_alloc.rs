//! Reading blocks does not allocate after `CaptureReader::from_reader`, for
//! every encoding (all bulk-decoded): 8-, 16-, 24- (3- and 4-byte
//! containers) and 32-bit integer PCM, and 32-bit float, including a partial
//! final block.

use std::io::Cursor;
use tracking_buoy::io::wav::{Block, CaptureReader};
use tracking_buoy::waveform::Waveform;

#[path = "support/counting_alloc.rs"]
mod counting_alloc;
#[path = "support/wav_spec.rs"]
mod wav_spec;

#[global_allocator]
static GLOBAL: counting_alloc::CountingAlloc = counting_alloc::CountingAlloc;

fn wav(bits: u16, container: u16, float: bool, frames: usize) -> Vec<u8> {
    let spec = wav_spec::spec_ex(bits, container, float);
    let mut c = Cursor::new(Vec::new());
    {
        let mut w = hound::WavWriter::new_with_spec_ex(&mut c, spec).unwrap();
        for n in 0..frames * 3 {
            if float {
                w.write_sample((n % 100) as f32 / 100.0).unwrap();
            } else {
                w.write_sample((n % 100) as i32).unwrap();
            }
        }
        w.finalize().unwrap();
    }
    c.into_inner()
}

#[test]
fn blocks_do_not_allocate() {
    counting_alloc::enable();
    for (bits, container, float) in [
        (16, 2, false),
        (32, 4, true),
        (24, 3, false),
        (24, 4, false),
        (32, 4, false),
        (8, 1, false),
    ] {
        // 20 full blocks of 1000 frames and a partial one of 7.
        let bytes = wav(bits, container, float, 20_007);
        let mut r = CaptureReader::from_reader(
            &bytes[..],
            Some(bytes.len() as u64),
            &Waveform::default(),
            1000,
        )
        .unwrap();
        let before = counting_alloc::allocations();
        let mut samples = 0;
        while let Some(b) = r.next_block().unwrap() {
            samples += match b {
                Block::I16(s) => s.len(),
                Block::F32(s) => s.len(),
            };
        }
        let after = counting_alloc::allocations();
        assert_eq!(samples, 60_021);
        assert_eq!(
            after - before,
            0,
            "{bits}-bit in {container} bytes, float={float}: allocations while reading"
        );
    }
}
