//! Real receiver logs from a directory given by `NMEA_CORPUS_DIR` (e.g. the
//! gpsd project's test/daemon/*.log): no panic; line input, whole-file bytes
//! and 1-byte chunks give the same epochs and counters; a summary per file
//! on stderr. Without the variable there is nothing to read.

use tracking_buoy::io::nmea::{BuoyEpoch, EpochAssembler, EpochConfig, EpochCounters};

fn bytes_in(text: &[u8], chunk: usize) -> (Vec<BuoyEpoch>, EpochCounters) {
    let mut a = EpochAssembler::new(EpochConfig::default());
    let mut out = Vec::new();
    for c in text.chunks(chunk) {
        a.push_bytes(c, &mut |e| out.push(*e));
    }
    a.finish(&mut |e| out.push(*e));
    (out, a.counters())
}

#[test]
fn corpus_from_the_environment() {
    let Some(dir) = std::env::var_os("NMEA_CORPUS_DIR") else {
        return;
    };
    let mut paths: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "log"))
        .collect();
    paths.sort();
    let mut total = EpochCounters::default();
    let (mut with_pos, mut with_head) = (0u64, 0u64);
    for p in &paths {
        let text = std::fs::read(p).unwrap();
        let whole = bytes_in(&text, text.len().max(1));
        let one = bytes_in(&text, 1);
        assert_eq!(whole, one, "{}: chunking changes the result", p.display());
        // Line input (split as a text reader would, on LF) agrees.
        let mut a = EpochAssembler::new(EpochConfig::default());
        let mut out = Vec::new();
        for line in text.split(|&b| b == b'\n') {
            match std::str::from_utf8(line) {
                Ok(l) => a.push_line(l, &mut |e| out.push(*e)),
                Err(_) => {
                    a.push_bytes(line, &mut |e| out.push(*e));
                    a.push_bytes(b"\n", &mut |e| out.push(*e));
                }
            }
        }
        a.finish(&mut |e| out.push(*e));
        assert_eq!(
            (out, a.counters()),
            whole,
            "{}: lines vs bytes",
            p.display()
        );
        let (e, c) = whole;
        let pos = e.iter().filter(|e| e.position.is_some()).count() as u64;
        let head = e.iter().filter(|e| e.heading.is_some()).count() as u64;
        eprintln!(
            "{}: epochs {} (position {pos}, heading {head}), ok {}, checksum {}, malformed {}, garbage {}, unsupported {}, long proprietary {}, too long {}, not fixes {}, undated dropped {}",
            p.file_name().unwrap().to_string_lossy(),
            c.epochs, c.nmea.ok, c.nmea.checksum_errors, c.nmea.malformed, c.nmea.garbage,
            c.nmea.unsupported, c.nmea.skipped_proprietary, c.nmea.too_long, c.not_fixes, c.undated_dropped
        );
        with_pos += pos;
        with_head += head;
        total.epochs += c.epochs;
        total.not_fixes += c.not_fixes;
        total.undated_dropped += c.undated_dropped;
        total.nmea.ok += c.nmea.ok;
        total.nmea.checksum_errors += c.nmea.checksum_errors;
        total.nmea.garbage += c.nmea.garbage;
        total.nmea.skipped_proprietary += c.nmea.skipped_proprietary;
        total.nmea.too_long += c.nmea.too_long;
    }
    eprintln!(
        "TOTAL {} files: epochs {} (position {with_pos}, heading {with_head}), sentences ok {}, checksum errors {}, garbage lines {}, long proprietary {}, too long {}, not fixes {}, undated dropped {}",
        paths.len(), total.epochs, total.nmea.ok, total.nmea.checksum_errors, total.nmea.garbage,
        total.nmea.skipped_proprietary, total.nmea.too_long, total.not_fixes, total.undated_dropped
    );
}
