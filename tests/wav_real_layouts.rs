//! The WAV reader on the layouts real recorders write (crafted here, byte by
//! byte, after the chunk orders found in published files): odd-length chunks
//! with and without their pad byte, `bext` before `fmt`, `JUNK`/`fact`/
//! `PEAK`/`LIST` chunks, WAVE_FORMAT_EXTENSIBLE, RF64 with a `ds64` chunk
//! (also declaring more than 4 GiB), 4- and 8-channel files with a channel
//! selection and an aux channel, and every unsupported encoding named.
//! Where hound reads a file, the samples agree with hound's bit for bit.
//! Then hound's own test WAVs (shipped in its crates.io package) when their
//! directory is found: no panic, same header as hound, same samples.

use std::io::Cursor;
use std::path::PathBuf;
use tracking_buoy::io::wav::{
    read_wav_header, Block, CaptureReader, ReadOptions, SampleEncoding, WavContainer, WavReadError,
};
use tracking_buoy::waveform::Waveform;

const PCM_GUID_TAIL: [u8; 14] = [
    0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80, 0x00, 0x00, 0xaa, 0x00, 0x38, 0x9b, 0x71,
];

/// A 16-byte PCMWAVEFORMAT (or IEEE float with `tag` 3) fmt body.
fn fmt(tag: u16, channels: u16, rate: u32, bits: u16, container: u16) -> Vec<u8> {
    let align = channels * container;
    let mut b = Vec::new();
    b.extend_from_slice(&tag.to_le_bytes());
    b.extend_from_slice(&channels.to_le_bytes());
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * u32::from(align)).to_le_bytes());
    b.extend_from_slice(&align.to_le_bytes());
    b.extend_from_slice(&bits.to_le_bytes());
    b
}

/// A 40-byte WAVE_FORMAT_EXTENSIBLE fmt body with sub-format `sub`.
fn fmt_ext(channels: u16, rate: u32, valid: u16, container: u16, sub: u16) -> Vec<u8> {
    let mut b = fmt(0xfffe, channels, rate, container * 8, container);
    b.extend_from_slice(&22u16.to_le_bytes());
    b.extend_from_slice(&valid.to_le_bytes());
    b.extend_from_slice(&0u32.to_le_bytes());
    b.extend_from_slice(&sub.to_le_bytes());
    b.extend_from_slice(&PCM_GUID_TAIL);
    b
}

/// RIFF/WAVE from chunks; odd chunks get their pad byte when `pad`.
fn riff(chunks: &[(&[u8; 4], Vec<u8>)], pad: bool) -> Vec<u8> {
    let mut body = b"WAVE".to_vec();
    for (id, data) in chunks {
        body.extend_from_slice(*id);
        body.extend_from_slice(&(data.len() as u32).to_le_bytes());
        body.extend_from_slice(data);
        if pad && data.len() % 2 == 1 {
            body.push(0);
        }
    }
    let mut f = b"RIFF".to_vec();
    f.extend_from_slice(&(body.len() as u32).to_le_bytes());
    f.extend_from_slice(&body);
    f
}

/// 16-bit samples, value = 100·frame + channel.
fn pcm16(channels: u16, frames: usize) -> Vec<u8> {
    (0..frames)
        .flat_map(|n| (0..channels).map(move |c| 100 * n as i16 + c as i16))
        .flat_map(i16::to_le_bytes)
        .collect()
}

fn read_i16(bytes: &[u8], options: &ReadOptions) -> Result<Vec<i16>, WavReadError> {
    let mut r = CaptureReader::from_reader_with(
        bytes,
        Some(bytes.len() as u64),
        &Waveform::default(),
        options,
    )?;
    let mut all = Vec::new();
    while let Some(b) = r.next_block()? {
        let Block::I16(s) = b else {
            panic!("16-bit PCM gives i16 blocks")
        };
        all.extend_from_slice(s);
    }
    Ok(all)
}

fn opts(block: usize) -> ReadOptions {
    ReadOptions {
        block_frames: block,
        ..ReadOptions::default()
    }
}

fn hound_i16(bytes: &[u8]) -> Result<Vec<i16>, hound::Error> {
    hound::WavReader::new(bytes)?.samples::<i16>().collect()
}

fn bext(date: &[u8; 10], time: &[u8; 8], time_ref: u64, coding_history: &[u8]) -> Vec<u8> {
    let mut b = vec![0u8; 602];
    b[..11].copy_from_slice(b"hydrophones");
    b[320..330].copy_from_slice(date);
    b[330..338].copy_from_slice(time);
    b[338..346].copy_from_slice(&time_ref.to_le_bytes());
    b[346..348].copy_from_slice(&1u16.to_le_bytes());
    b.extend_from_slice(coding_history);
    b
}

#[test]
fn odd_list_chunk_with_its_pad_byte_is_read() {
    // The case the issue reports: a legal file hound 3.5.1 misreads.
    let want: Vec<i16> = (0..30).map(|k| 100 * (k / 3) + k % 3).collect();
    let bytes = riff(
        &[
            (b"fmt ", fmt(1, 3, 48_000, 16, 2)),
            (
                b"LIST",
                b"INFOISFT\x05\0\0\0Sox\0\0".to_vec()[..15].to_vec(),
            ),
            (b"data", pcm16(3, 10)),
        ],
        true,
    );
    assert_eq!(read_i16(&bytes, &opts(4)).unwrap(), want);
    assert!(
        hound_i16(&bytes).map_or(true, |h| h != want),
        "hound 3.5.1 skips no pad byte (the regression this test guards)"
    );
    // A writer that omitted the pad byte: still read (and hound agrees).
    let unpadded = riff(
        &[
            (b"fmt ", fmt(1, 3, 48_000, 16, 2)),
            (b"JUNK", vec![0; 7]),
            (b"data", pcm16(3, 10)),
        ],
        false,
    );
    assert_eq!(read_i16(&unpadded, &opts(3)).unwrap(), want);
    assert_eq!(hound_i16(&unpadded).unwrap(), want);
}

#[test]
fn recorder_chunk_orders_are_read_and_agree_with_hound() {
    let want: Vec<i16> = (0..60).map(|k| 100 * (k / 3) + k % 3).collect();
    let layouts: Vec<Vec<(&[u8; 4], Vec<u8>)>> = vec![
        // Broadcast wave: bext before fmt, then a coding history of even length.
        vec![
            (
                b"bext",
                bext(b"2026-03-14", b"02:10:00", 0, b"A=PCM,F=48000\r\n\0"),
            ),
            (b"fmt ", fmt(1, 3, 48_000, 16, 2)),
            (b"data", pcm16(3, 20)),
        ],
        // JUNK placeholder (RF64-ready writers), fact and PEAK.
        vec![
            (b"JUNK", vec![0; 28]),
            (b"fmt ", fmt_ext(3, 48_000, 16, 2, 1)),
            (b"fact", 20u32.to_le_bytes().to_vec()),
            (b"PEAK", vec![1; 24]),
            (b"data", pcm16(3, 20)),
        ],
        // iXML and a LIST/INFO after fmt, 18-byte WAVEFORMATEX.
        vec![
            (b"fmt ", [fmt(1, 3, 48_000, 16, 2), vec![0, 0]].concat()),
            (b"iXML", b"<BWFXML></BWFXML>\0\0\0".to_vec()),
            (b"LIST", b"INFOICMT\x04\0\0\0buoy".to_vec()),
            (b"data", pcm16(3, 20)),
        ],
    ];
    for (k, chunks) in layouts.iter().enumerate() {
        let bytes = riff(chunks, true);
        for block in [1, 7, 64] {
            assert_eq!(read_i16(&bytes, &opts(block)).unwrap(), want, "layout {k}");
        }
        assert_eq!(hound_i16(&bytes).unwrap(), want, "hound, layout {k}");
    }
}

#[test]
fn bext_start_time_is_on_capture_info() {
    // 02:10:00.013 at 48 kHz: 7 800.013 s · 48 000 = 374 400 624 samples.
    let bytes = riff(
        &[
            (b"fmt ", fmt(1, 3, 48_000, 16, 2)),
            (b"bext", bext(b"2026-03-14", b"02:10:00", 374_400_624, b"")),
            (b"data", pcm16(3, 4)),
        ],
        true,
    );
    let r = CaptureReader::from_reader(&bytes[..], None, &Waveform::default(), 8).unwrap();
    let b = r.info().bext.unwrap();
    assert_eq!(b.origination_date, Some((2026, 3, 14)));
    assert_eq!(b.time_reference_samples, 374_400_624);
    let p = r.info().start_utc().unwrap().parts();
    assert_eq!(
        (p.year, p.month, p.day, p.hour, p.minute, p.second, p.millis),
        (2026, 3, 14, 2, 10, 0, 13)
    );
    // Without bext there is no start time.
    let plain = riff(
        &[(b"fmt ", fmt(1, 3, 48_000, 16, 2)), (b"data", pcm16(3, 4))],
        true,
    );
    let r = CaptureReader::from_reader(&plain[..], None, &Waveform::default(), 8).unwrap();
    assert!(r.info().start_utc().is_none());
}

/// An RF64 file: ds64 first, 0xFFFFFFFF in the 32-bit sizes.
fn rf64(data_len: u64, data: &[u8], channels: u16) -> Vec<u8> {
    let fmt = fmt(1, channels, 48_000, 16, 2);
    let mut ds64 = Vec::new();
    let riff_size = 4 + (8 + 28) + (8 + fmt.len() as u64) + 8 + data_len;
    ds64.extend_from_slice(&riff_size.to_le_bytes());
    ds64.extend_from_slice(&data_len.to_le_bytes());
    ds64.extend_from_slice(&(data_len / (2 * u64::from(channels))).to_le_bytes());
    ds64.extend_from_slice(&0u32.to_le_bytes());
    let mut f = b"RF64".to_vec();
    f.extend_from_slice(&u32::MAX.to_le_bytes());
    f.extend_from_slice(b"WAVE");
    f.extend_from_slice(b"ds64");
    f.extend_from_slice(&(ds64.len() as u32).to_le_bytes());
    f.extend_from_slice(&ds64);
    f.extend_from_slice(b"fmt ");
    f.extend_from_slice(&(fmt.len() as u32).to_le_bytes());
    f.extend_from_slice(&fmt);
    f.extend_from_slice(b"data");
    f.extend_from_slice(&u32::MAX.to_le_bytes());
    f.extend_from_slice(data);
    f
}

#[test]
fn rf64_sizes_come_from_ds64() {
    let data = pcm16(3, 50);
    let bytes = rf64(data.len() as u64, &data, 3);
    let want: Vec<i16> = (0..150).map(|k| 100 * (k / 3) + k % 3).collect();
    assert_eq!(read_i16(&bytes, &opts(16)).unwrap(), want);
    let h = read_wav_header(&bytes[..]).unwrap();
    assert_eq!(h.container, WavContainer::Rf64);
    assert_eq!(h.data_len_bytes, 300);
    assert_eq!(h.data_offset_bytes, 12 + 36 + 24 + 8);
    // A 6 GiB capture declared: refused up front when the length is known,
    // read until the source ends when it is not.
    let declared = 6u64 << 30;
    let frames = declared / 6;
    let big = rf64(declared, &data, 3);
    match CaptureReader::from_reader(&big[..], Some(big.len() as u64), &Waveform::default(), 8) {
        Err(WavReadError::Truncated {
            declared_frames,
            available_frames,
        }) => assert_eq!((declared_frames, available_frames), (frames, 50)),
        other => panic!("expected Truncated, got {:?}", other.err()),
    }
    let mut r = CaptureReader::from_reader(&big[..], None, &Waveform::default(), 16).unwrap();
    assert_eq!(r.info().frames, frames);
    assert_eq!(r.info().container, WavContainer::Rf64);
    let mut n = 0;
    let end = loop {
        match r.next_block() {
            Ok(Some(b)) => n += b.frames(),
            Ok(None) => panic!("the source is shorter than declared"),
            Err(e) => break e,
        }
    };
    assert_eq!(n, 48);
    assert!(matches!(
        end,
        WavReadError::EndedEarly {
            frames_read: 50,
            ..
        }
    ));
    // RF64 without ds64 first is malformed, not "not a WAV".
    let mut no_ds64 = riff(
        &[(b"fmt ", fmt(1, 3, 48_000, 16, 2)), (b"data", pcm16(3, 4))],
        true,
    );
    no_ds64[..4].copy_from_slice(b"RF64");
    assert!(matches!(
        read_i16(&no_ds64, &opts(8)),
        Err(WavReadError::Malformed { .. })
    ));
}

#[test]
fn eight_channel_recorder_with_selection_and_aux() {
    let frames = 37;
    let bytes = riff(
        &[
            (b"fmt ", fmt_ext(8, 48_000, 16, 2, 1)),
            (b"data", pcm16(8, frames)),
        ],
        true,
    );
    // Without a selection: refused, naming the count.
    let e = read_i16(&bytes, &opts(8)).unwrap_err();
    assert!(matches!(e, WavReadError::ChannelsNeeded { channels: 8 }));
    assert!(e.to_string().contains("--channels"), "{e}");
    let sel = ReadOptions {
        channels: Some([5, 2, 7]),
        aux_channel: Some(0),
        block_frames: 10,
    };
    let mut r =
        CaptureReader::from_reader_with(&bytes[..], None, &Waveform::default(), &sel).unwrap();
    assert_eq!(r.info().file_channels, 8);
    assert_eq!(r.info().channels, [5, 2, 7]);
    assert_eq!(r.info().frames, frames as u64);
    let mut got = Vec::new();
    let mut aux = Vec::new();
    while let Some((b, a)) = r.next_block_with_aux().unwrap() {
        let Block::I16(s) = b else { panic!() };
        got.extend_from_slice(s);
        aux.extend_from_slice(a.unwrap());
    }
    let want: Vec<i16> = (0..frames as i16)
        .flat_map(|n| [100 * n + 5, 100 * n + 2, 100 * n + 7])
        .collect();
    assert_eq!(got, want);
    let want_aux: Vec<f32> = (0..frames).map(|n| (100 * n) as f32 / 32768.0).collect();
    assert_eq!(aux, want_aux);
    // Bad selections are typed errors.
    for (channels, aux_channel) in [([0, 1, 8], None), ([0, 1, 1], None), ([0, 1, 2], Some(2))] {
        let o = ReadOptions {
            channels: Some(channels),
            aux_channel,
            block_frames: 8,
        };
        assert!(matches!(
            read_i16(&bytes, &o),
            Err(WavReadError::NoSuchChannel { .. } | WavReadError::DuplicateChannel { .. })
        ));
    }
    // 24-bit 4-channel: the selection goes through the same bulk decoder.
    let mut d24 = Vec::new();
    for n in 0..5i32 {
        for c in 0..4i32 {
            d24.extend_from_slice(&((n * 1000 + c) << 8).to_le_bytes()[1..]);
        }
    }
    let bytes = riff(
        &[(b"fmt ", fmt_ext(4, 48_000, 24, 3, 1)), (b"data", d24)],
        true,
    );
    let o = ReadOptions {
        channels: Some([3, 0, 1]),
        aux_channel: None,
        block_frames: 2,
    };
    let mut r =
        CaptureReader::from_reader_with(&bytes[..], None, &Waveform::default(), &o).unwrap();
    assert_eq!(r.info().encoding, SampleEncoding::Int { bits: 24 });
    let mut got = Vec::new();
    while let Some(b) = r.next_block().unwrap() {
        let Block::F32(s) = b else { panic!() };
        got.extend(s.iter().map(|v| (v * 8_388_608.0) as i32));
    }
    let want: Vec<i32> = (0..5)
        .flat_map(|n| [n * 1000 + 3, n * 1000, n * 1000 + 1])
        .collect();
    assert_eq!(got, want);
}

#[test]
fn unsupported_encodings_are_named() {
    let data = vec![0u8; 96];
    let cases: Vec<(Vec<u8>, &str)> = vec![
        (fmt(0x11, 3, 48_000, 4, 1), "IMA ADPCM"),
        (fmt(0x02, 3, 48_000, 4, 1), "MS ADPCM"),
        (fmt(0x07, 3, 48_000, 8, 1), "µ-law"),
        (fmt(0x06, 3, 48_000, 8, 1), "A-law"),
        (fmt(0x03, 3, 48_000, 64, 8), "64-bit float"),
        (fmt_ext(3, 48_000, 12, 2, 1), "12-bit PCM"),
        (fmt_ext(3, 48_000, 20, 3, 1), "20-bit PCM"),
        (fmt_ext(3, 48_000, 8, 1, 7), "µ-law"),
        (fmt_ext(3, 48_000, 64, 8, 3), "64-bit float"),
    ];
    for (f, name) in cases {
        let bytes = riff(&[(b"fmt ", f), (b"data", data.clone())], true);
        let e = read_i16(&bytes, &opts(8)).unwrap_err();
        assert!(
            matches!(e, WavReadError::UnsupportedFormat { .. }),
            "{name}: {e}"
        );
        let msg = e.to_string();
        assert!(
            msg.starts_with("unsupported encoding ") && msg.contains(name),
            "{msg}"
        );
    }
    let mut rifx = riff(
        &[(b"fmt ", fmt(1, 3, 48_000, 16, 2)), (b"data", pcm16(3, 2))],
        true,
    );
    rifx[..4].copy_from_slice(b"RIFX");
    let e = read_i16(&rifx, &opts(8)).unwrap_err();
    assert!(e.to_string().contains("big-endian RIFX"), "{e}");
}

/// hound's test WAVs from the crates.io package in the cargo registry.
fn hound_testsamples() -> Option<PathBuf> {
    let home = std::env::var_os("CARGO_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cargo")))?;
    let src = home.join("registry").join("src");
    for reg in std::fs::read_dir(src).ok()?.flatten() {
        let d = reg.path().join("hound-3.5.1").join("testsamples");
        if d.is_dir() {
            return Some(d);
        }
    }
    None
}

fn wav_files(dir: &std::path::Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap().flatten() {
        let p = e.path();
        if p.is_dir() {
            wav_files(&p, out);
        } else {
            out.push(p);
        }
    }
}

/// The data bytes of a real file in a 3-channel file of ours with the same
/// fmt (so the real encodings go through both decoders).
fn rechannel(header: &tracking_buoy::io::wav::WavHeader, data: &[u8]) -> Vec<u8> {
    let cb = header.bytes_per_sample;
    let frame = 3 * usize::from(cb);
    let data = &data[..data.len() / frame * frame];
    let f = if header.format_tag == 0xfffe {
        fmt_ext(
            3,
            header.sample_rate_hz,
            header.valid_bits,
            cb,
            if header.float { 3 } else { 1 },
        )
    } else {
        fmt(
            header.format_tag,
            3,
            header.sample_rate_hz,
            header.valid_bits,
            cb,
        )
    };
    riff(&[(b"fmt ", f), (b"data", data.to_vec())], true)
}

#[test]
fn hounds_own_test_files() {
    let Some(dir) = hound_testsamples() else {
        eprintln!("hound-3.5.1/testsamples not found in the cargo registry: skipped");
        return;
    };
    let (files, agreed) = check_corpus(&dir);
    assert!(files >= 20, "hound 3.5.1 ships 15 samples and 6 fuzz files");
    assert!(agreed >= 13, "hound reads at least its 13 non-fuzz samples");
}

/// Any other corpus, given by `WAV_CORPUS_DIR` (e.g. scipy's io/tests/data).
#[test]
fn corpus_from_the_environment() {
    let Some(dir) = std::env::var_os("WAV_CORPUS_DIR") else {
        return;
    };
    check_corpus(std::path::Path::new(&dir));
}

/// Every file: no panic; where hound reads it, the same header and samples.
/// Returns (files, files agreeing with hound).
fn check_corpus(dir: &std::path::Path) -> (usize, usize) {
    let mut files = Vec::new();
    wav_files(dir, &mut files);
    files.sort();
    let low_rate = Waveform {
        carrier_hz: 1_000.0,
        ..Waveform::default()
    };
    let (mut agreed, mut refused, mut undecodable) = (0, 0, 0);
    for path in &files {
        let bytes = std::fs::read(path).unwrap();
        let ours = read_wav_header(&bytes[..]);
        if std::env::var_os("WAV_CORPUS_VERBOSE").is_some() {
            match &ours {
                Ok(h) => eprintln!(
                    "{}: {} ch {} Hz {} bits",
                    path.display(),
                    h.channels,
                    h.sample_rate_hz,
                    h.valid_bits
                ),
                Err(e) => eprintln!("{}: {e}", path.display()),
            }
        }
        // Never a panic, whatever the file; and the 3-channel reader too.
        let _ = CaptureReader::from_reader(&bytes[..], Some(bytes.len() as u64), &low_rate, 7)
            .map(|mut r| while let Ok(Some(_)) = r.next_block() {});
        let Ok(h) = hound::WavReader::new(Cursor::new(&bytes)) else {
            refused += 1;
            continue;
        };
        let h_spec = h.spec();
        let ours =
            ours.unwrap_or_else(|e| panic!("{}: hound reads it, we say {e}", path.display()));
        assert_eq!(ours.channels, h_spec.channels, "{}", path.display());
        assert_eq!(
            ours.sample_rate_hz,
            h_spec.sample_rate,
            "{}",
            path.display()
        );
        assert_eq!(
            ours.valid_bits,
            h_spec.bits_per_sample,
            "{}",
            path.display()
        );
        assert_eq!(
            ours.float,
            h_spec.sample_format == hound::SampleFormat::Float,
            "{}",
            path.display()
        );
        assert_eq!(
            ours.data_len_bytes / u64::from(ours.bytes_per_sample),
            u64::from(h.len()),
            "{}",
            path.display()
        );
        // The real sample bytes through both decoders.
        let start = ours.data_offset_bytes as usize;
        let end = (start + ours.data_len_bytes as usize).min(bytes.len());
        let data = &bytes[start.min(end)..end];
        if data.len() < 3 * usize::from(ours.bytes_per_sample) {
            agreed += 1; // header agreed; too few samples for a 3-channel frame
            continue;
        }
        let three = rechannel(&ours, data);
        let mut r = match CaptureReader::from_reader(&three[..], None, &low_rate, 5) {
            Ok(r) => r,
            Err(WavReadError::UnsupportedFormat { reason }) => {
                // hound reads the header but cannot decode the samples either.
                let mut hr = hound::WavReader::new(&three[..]).unwrap();
                let decodes = if h_spec.sample_format == hound::SampleFormat::Float {
                    hr.samples::<f32>().next().is_some_and(|v| v.is_ok())
                } else {
                    hr.samples::<i32>().next().is_some_and(|v| v.is_ok())
                };
                assert!(
                    !decodes,
                    "{}: we refuse {reason}, hound decodes it",
                    path.display()
                );
                undecodable += 1;
                continue;
            }
            Err(e) => panic!("{}: {e}", path.display()),
        };
        let mut mine = Vec::new();
        while let Some(b) = r.next_block().unwrap() {
            match b {
                Block::I16(s) => mine.extend(s.iter().map(|&v| f32::from(v) / 32768.0)),
                Block::F32(s) => mine.extend_from_slice(s),
            }
        }
        let mut hr = hound::WavReader::new(&three[..]).unwrap();
        let theirs: Vec<f32> = if h_spec.sample_format == hound::SampleFormat::Float {
            hr.samples::<f32>().map(Result::unwrap).collect()
        } else {
            let scale = (-f32::from(h_spec.bits_per_sample - 1)).exp2();
            hr.samples::<i32>()
                .map(|v| v.unwrap() as f32 * scale)
                .collect()
        };
        assert_eq!(mine.len(), theirs.len(), "{}", path.display());
        assert!(
            mine.iter()
                .zip(&theirs)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "{}: samples differ from hound's",
            path.display()
        );
        agreed += 1;
    }
    // An RF64 file with a RIFF twin (same name without "-rf64"): same samples.
    let mut twins = 0;
    for path in &files {
        let name = path.file_name().unwrap().to_string_lossy().to_string();
        let Some(plain) = name.strip_suffix("-rf64.wav") else {
            continue;
        };
        let twin = path.with_file_name(format!("{plain}.wav"));
        let (Ok(a), Ok(b)) = (std::fs::read(path), std::fs::read(&twin)) else {
            continue;
        };
        let (ha, hb) = (
            read_wav_header(&a[..]).unwrap(),
            read_wav_header(&b[..]).unwrap(),
        );
        assert_eq!(ha.container, WavContainer::Rf64, "{name}");
        let slice = |x: &[u8], h: &tracking_buoy::io::wav::WavHeader| {
            let start = h.data_offset_bytes as usize;
            x[start..(start + h.data_len_bytes as usize).min(x.len())].to_vec()
        };
        assert_eq!(
            slice(&a, &ha),
            slice(&b, &hb),
            "{name}: RF64 data = RIFF data"
        );
        assert_eq!(
            (
                ha.channels,
                ha.sample_rate_hz,
                ha.valid_bits,
                ha.data_len_bytes
            ),
            (
                hb.channels,
                hb.sample_rate_hz,
                hb.valid_bits,
                hb.data_len_bytes
            ),
            "{name}"
        );
        twins += 1;
    }
    eprintln!(
        "{}: {twins} RF64 files read as their RIFF twins",
        dir.display()
    );
    eprintln!(
        "{}: {} files, {agreed} agree with hound, {refused} hound refuses, {undecodable} neither decodes",
        dir.display(),
        files.len()
    );
    (files.len(), agreed)
}
