//! Property tests: no panic and chunking independence on arbitrary sample
//! values (NaN, ±inf, full scale) and arbitrary chunkings.

use proptest::prelude::*;
use tracking_buoy::ranging::{PingRecord, RangingConfig, RangingCore};

fn short_config() -> RangingConfig {
    // Short interval so that a few thousand samples hold several windows.
    RangingConfig {
        interval_s: 0.02,
        window_len_s: 0.02,
        ..RangingConfig::default()
    }
}

fn value() -> impl Strategy<Value = f32> {
    prop_oneof![
        4 => -1.0f32..1.0,
        1 => Just(f32::NAN),
        1 => Just(f32::INFINITY),
        1 => Just(f32::NEG_INFINITY),
        1 => Just(1.0f32),
        1 => Just(-1.0f32),
        1 => any::<f32>(),
    ]
}

fn run(cfg: RangingConfig, x: &[f32], chunks: &[usize]) -> Vec<PingRecord> {
    let mut core = RangingCore::new(cfg).unwrap();
    let mut out = vec![];
    let mut i = 0;
    let mut c = 0;
    while i < x.len() {
        let len = chunks[c % chunks.len()].max(1).min(x.len() - i);
        core.push_interleaved_f32(&x[i..i + len], &mut |r| out.push(*r));
        i += len;
        c += 1;
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]
    #[test]
    fn arbitrary_values_and_chunkings(x in proptest::collection::vec(value(), 0..12_000),
                                      chunks in proptest::collection::vec(1usize..3000, 1..6)) {
        let cfg = short_config();
        let whole = run(cfg, &x, &[usize::MAX]);
        let parts = run(cfg, &x, &chunks);
        prop_assert_eq!(&whole, &parts);
        for r in &whole {
            for a in r.channels.iter().flatten() {
                prop_assert!(a.range_m.is_finite() && a.snr_db.is_finite() && a.phase_rad.is_finite());
            }
        }
    }

    #[test]
    fn arbitrary_i16(x in proptest::collection::vec(any::<i16>(), 0..9_000), split in 1usize..500) {
        let cfg = short_config();
        let mut core = RangingCore::new(cfg).unwrap();
        let mut a = vec![];
        for c in x.chunks(split) {
            core.push_interleaved_i16(c, &mut |r| a.push(*r));
        }
        let mut core = RangingCore::new(cfg).unwrap();
        let mut b = vec![];
        core.push_interleaved_i16(&x, &mut |r| b.push(*r));
        prop_assert_eq!(a, b);
    }
}
