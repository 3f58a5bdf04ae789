//! The library example of README.md, run on a shipped fixture: WAV blocks →
//! ranging core → eq. (1)–(3) check. Every ping of `white_20db.wav` must come
//! out valid and within a few centimetres of its truth file.

use tracking_buoy::geometry::ArrayGeometry;
use tracking_buoy::io::wav::{Block, CaptureReader};
use tracking_buoy::preprocess::TripleCheck;
use tracking_buoy::ranging::{RangingConfig, RangingCore};

fn truth_ranges(path: &str) -> Vec<[f64; 3]> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (c1, c2, c3) = (col("rho1_m"), col("rho2_m"), col("rho3_m"));
    lines
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            [c1, c2, c3].map(|c| f[c].parse::<f64>().unwrap())
        })
        .collect()
}

#[test]
fn readme_library_example_on_a_fixture() -> Result<(), Box<dyn std::error::Error>> {
    let config = RangingConfig::default();
    let mut reader = CaptureReader::open("fixtures/white_20db.wav", &config.waveform)?;
    let mut core = RangingCore::new(config)?;
    let check = TripleCheck::new(&ArrayGeometry::default(), 0.1)?;

    let mut valid = Vec::new();
    let mut rows = 0;
    while let Some(block) = reader.next_block()? {
        let mut sink = |rec: &tracking_buoy::ranging::PingRecord| {
            rows += 1;
            let checked = check.check(rec.ranges_m());
            if checked.is_valid() {
                valid.push((rec.ping, rec.full_triple_m().unwrap()));
            }
        };
        match block {
            Block::I16(s) => core.push_interleaved_i16(s, &mut sink),
            Block::F32(s) => core.push_interleaved_f32(s, &mut sink),
        }
    }

    let truth = truth_ranges("fixtures/white_20db.truth.csv");
    // 2 s of capture: pings 0..9; the last window ends at the end of the file.
    assert!(rows >= 9, "only {rows} pings reported");
    assert_eq!(
        valid.len(),
        rows,
        "every ping of a clean 20 dB capture is valid"
    );
    for (ping, rho) in valid {
        let t = truth[ping as usize];
        for i in 0..3 {
            let err = (rho[i] - t[i]).abs();
            assert!(err < 0.05, "ping {ping} channel {i}: error {err} m");
        }
    }
    Ok(())
}
