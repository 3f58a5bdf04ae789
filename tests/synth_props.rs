//! Any override, finite or not, gives either a clear error or a capture of
//! finite samples within full scale whose truth is self-consistent.

use proptest::prelude::*;
use tracking_buoy::synth::{CaptureSynth, Scenario, ScenarioParams};

/// Mostly plausible values, sometimes garbage.
fn any_f64(lo: f64, hi: f64) -> impl Strategy<Value = Option<f64>> {
    prop_oneof![
        6 => Just(None),
        6 => (lo..hi).prop_map(Some),
        1 => Just(Some(f64::NAN)),
        1 => Just(Some(f64::INFINITY)),
        1 => Just(Some(-0.0)),
        1 => Just(Some(-1e300)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    #[test]
    fn overrides_never_panic(
        which in 0usize..8,
        seed in any::<u64>(),
        snr_db in any_f64(-20.0, 60.0),
        range_m in any_f64(1.0, 400.0),
        depth_m in any_f64(0.5, 40.0),
        pulse_ms in any_f64(0.1, 5.0),
        ramp_us in any_f64(0.0, 300.0),
        q in any_f64(0.5, 60.0),
        block in 1usize..3000,
    ) {
        let scenario = Scenario::ALL[which];
        let envelope = q.map(|q| tracking_buoy::waveform::Envelope::Resonator { q });
        let params = ScenarioParams { seed, snr_db, range_m, depth_m, pulse_ms, ramp_us, envelope };
        let Ok(cfg) = scenario.config(&params) else {
            // The error names a field and formats without panicking.
            let e = scenario.config(&params).unwrap_err().to_string();
            prop_assert!(!e.is_empty());
            return Ok(());
        };
        let mut s = CaptureSynth::new(cfg).unwrap();
        let n = 8_000; // 0.2 s
        let (mut a, mut b, mut c) = (vec![0f32; block], vec![0f32; block], vec![0f32; block]);
        let mut done = 0;
        let mut pings = Vec::new();
        while done < n {
            let len = block.min(n - done);
            s.render(&mut a[..len], &mut b[..len], &mut c[..len], &mut |t| pings.push(*t)).unwrap();
            for x in a[..len].iter().chain(&b[..len]).chain(&c[..len]) {
                prop_assert!(x.is_finite() && x.abs() <= 1.0);
            }
            done += len;
        }
        prop_assert_eq!(pings.len(), 1);
        for ch in &pings[0].channels {
            prop_assert!(ch.range_m.is_finite() && ch.range_m > 0.0);
            prop_assert!((ch.range_m - 1500.0 * (ch.arrival_s - pings[0].emission_s)).abs() < 1e-6);
        }
    }
}
