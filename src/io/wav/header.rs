//! The RIFF/RF64 WAVE header, parsed by hand (streaming, no seeking).
//!
//! What real recorders write and hound 3.5.1 does not read:
//!
//! - **pad bytes**: a chunk of odd length is followed by one pad byte (RIFF
//!   rule). The parser skips it; for writers that omit it, the chunk header
//!   after an odd chunk is looked for at both places (see `pad_is_missing`:
//!   a zero byte is a pad, else the printable and known id wins);
//! - **RF64 / BW64** (EBU Tech 3306, ITU-R BS.2088): `RF64` + `ds64` chunk
//!   holding the 64-bit RIFF and data sizes, the 32-bit fields set to
//!   0xFFFFFFFF; multi-hour captures past 4 GiB;
//! - **broadcast wave `bext`** (EBU Tech 3285): OriginationDate,
//!   OriginationTime and TimeReference, see [`Bext`];
//! - chunks in any order before `data` (`bext` before `fmt`, `JUNK`,
//!   `fact`, `PEAK`, `LIST`, `iXML`, …), skipped without being buffered.
//!
//! Encodings are named when they cannot be decoded (µ-law, A-law, ADPCM,
//! 64-bit float, 12- or 20-bit PCM, big-endian RIFX, …): see
//! [`WavReadError::UnsupportedFormat`].

use super::read::decode::Layout;
use super::read::WavReadError;
use crate::geo::time::days_from_civil;
use crate::geo::UtcTime;
use std::io::{self, Read};

/// The RIFF family member the file is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WavContainer {
    /// Classic RIFF/WAVE (32-bit sizes, ≤ 4 GiB).
    Riff,
    /// RF64 or BW64: 64-bit sizes from the `ds64` chunk.
    Rf64,
}

/// The broadcast-wave `bext` chunk's timing fields (EBU Tech 3285 v2,
/// offsets 320–345 of the chunk).
///
/// - `origination_date`: `yyyy-mm-dd` (any of `-_:. ` as separators);
/// - `origination_time`: `hh:mm:ss`, the recorder's wall clock at the start;
/// - `time_reference_samples`: the first sample's count of samples since
///   midnight (64-bit), sample-accurate.
///
/// A field that does not parse is `None` (recorders leave them blank or NUL).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Bext {
    /// (year, month, day).
    pub origination_date: Option<(i64, u32, u32)>,
    /// (hour, minute, second).
    pub origination_time: Option<(u32, u32, u32)>,
    /// Samples since midnight of the first sample.
    pub time_reference_samples: u64,
}

impl Bext {
    /// The UTC time of the first sample, from the `bext` chunk:
    ///
    /// - when `time_reference_samples` > 0: 00:00:00 of OriginationDate +
    ///   TimeReference / `sample_rate_hz` (sample-accurate; a reference of a
    ///   day or more counts into the following days);
    /// - when it is 0: OriginationDate + OriginationTime (whole seconds);
    /// - `None` without a valid OriginationDate (or, with TimeReference 0,
    ///   without a valid OriginationTime).
    ///
    /// `bext` has no time zone: the times are taken as UTC, which holds when
    /// the recorder's clock is set to UTC (on a buoy it should be; otherwise
    /// give the start explicitly).
    pub fn start_utc(&self, sample_rate_hz: u32) -> Option<UtcTime> {
        let (y, m, d) = self.origination_date?;
        let midnight = days_from_civil(y, m, d) as f64 * 86_400.0;
        if self.time_reference_samples > 0 && sample_rate_hz > 0 {
            // Whole seconds and the fraction apart, so a reference of 10^12
            // samples keeps its sub-sample precision.
            let fs = u64::from(sample_rate_hz);
            let whole = (self.time_reference_samples / fs) as f64;
            let frac = (self.time_reference_samples % fs) as f64 / fs as f64;
            return Some(UtcTime {
                unix_s: midnight + whole + frac,
            });
        }
        let (h, mi, s) = self.origination_time?;
        Some(UtcTime {
            unix_s: midnight + f64::from(h * 3600 + mi * 60 + s),
        })
    }

    /// Parses the timing fields of a `bext` chunk body (at least 346 bytes).
    pub fn parse(body: &[u8]) -> Option<Bext> {
        if body.len() < BEXT_TIMING_END {
            return None;
        }
        let date = &body[320..330];
        let time = &body[330..338];
        let lo = u32::from_le_bytes([body[338], body[339], body[340], body[341]]);
        let hi = u32::from_le_bytes([body[342], body[343], body[344], body[345]]);
        Some(Bext {
            origination_date: parse_date(date),
            origination_time: parse_time(time),
            time_reference_samples: u64::from(hi) << 32 | u64::from(lo),
        })
    }
}

/// Bytes of a `bext` body up to the end of TimeReference.
const BEXT_TIMING_END: usize = 346;

fn digits(b: &[u8]) -> Option<u32> {
    b.iter().try_fold(0u32, |a, &c| {
        c.is_ascii_digit().then(|| a * 10 + u32::from(c - b'0'))
    })
}

fn is_sep(c: u8) -> bool {
    matches!(c, b'-' | b'_' | b':' | b' ' | b'.' | b'/')
}

fn parse_date(b: &[u8]) -> Option<(i64, u32, u32)> {
    if !is_sep(b[4]) || !is_sep(b[7]) {
        return None;
    }
    let (y, m, d) = (digits(&b[0..4])?, digits(&b[5..7])?, digits(&b[8..10])?);
    let days_in = match m {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if (y % 4 == 0 && y % 100 != 0) || y % 400 == 0 => 29,
        2 => 28,
        _ => return None,
    };
    (y >= 1900 && (1..=days_in).contains(&d)).then_some((i64::from(y), m, d))
}

fn parse_time(b: &[u8]) -> Option<(u32, u32, u32)> {
    if !is_sep(b[2]) || !is_sep(b[5]) {
        return None;
    }
    let (h, m, s) = (digits(&b[0..2])?, digits(&b[3..5])?, digits(&b[6..8])?);
    (h < 24 && m < 60 && s < 60).then_some((h, m, s))
}

/// The parsed header, positioned at the first data byte.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct WavHeader {
    /// RIFF or RF64.
    pub container: WavContainer,
    /// The fmt chunk's format tag (0xFFFE for WAVE_FORMAT_EXTENSIBLE).
    pub format_tag: u16,
    /// Channels in the file.
    pub channels: u16,
    /// Sample rate, Hz.
    pub sample_rate_hz: u32,
    /// Valid bits per sample (the extensible header's wValidBitsPerSample
    /// when it gives one, else wBitsPerSample).
    pub valid_bits: u16,
    /// Bytes per sample in the file (block align / channels).
    pub bytes_per_sample: u16,
    /// Integer or float samples.
    pub float: bool,
    /// Byte offset of the first sample.
    pub data_offset_bytes: u64,
    /// The data chunk's declared length, bytes (from `ds64` in RF64).
    pub data_len_bytes: u64,
    /// The `bext` chunk's timing, when the file has one before `data`.
    pub bext: Option<Bext>,
}

/// A reader that counts what it hands out and can give back a few bytes.
pub(super) struct HeaderSource<R> {
    inner: R,
    back: [u8; 16],
    back_start: usize,
    back_end: usize,
    pos: u64,
}

impl<R: Read> HeaderSource<R> {
    pub(super) fn new(inner: R) -> Self {
        HeaderSource {
            inner,
            back: [0; 16],
            back_start: 0,
            back_end: 0,
            pos: 0,
        }
    }

    /// Bytes handed out so far.
    pub(super) fn position(&self) -> u64 {
        self.pos
    }

    /// Puts `bytes` (≤ 16, the last ones read) back in front of the stream.
    fn unread(&mut self, bytes: &[u8]) {
        debug_assert!(self.back_start == self.back_end && bytes.len() <= self.back.len());
        let n = bytes.len().min(self.back.len());
        self.back[..n].copy_from_slice(&bytes[..n]);
        self.back_start = 0;
        self.back_end = n;
        self.pos -= n as u64;
    }

    /// Fills `buf` or reports how many bytes there were.
    fn fill(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let mut got = 0;
        while got < buf.len() {
            match self.read(&mut buf[got..]) {
                Ok(0) => break,
                Ok(n) => got += n,
                Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                Err(e) => return Err(e),
            }
        }
        Ok(got)
    }

    /// Exactly `buf.len()` bytes, or the header is truncated.
    fn exact(&mut self, buf: &mut [u8]) -> Result<(), WavReadError> {
        if self.fill(buf)? < buf.len() {
            return Err(WavReadError::TruncatedHeader);
        }
        Ok(())
    }

    /// Skips `n` bytes, or the header is truncated.
    fn skip(&mut self, mut n: u64) -> Result<(), WavReadError> {
        let mut scratch = [0u8; 512];
        while n > 0 {
            let k = n.min(scratch.len() as u64) as usize;
            let got = self.fill(&mut scratch[..k])?;
            if got < k {
                return Err(WavReadError::TruncatedHeader);
            }
            n -= k as u64;
        }
        Ok(())
    }
}

impl<R: Read> Read for HeaderSource<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = if self.back_start < self.back_end {
            let n = (self.back_end - self.back_start).min(buf.len());
            buf[..n].copy_from_slice(&self.back[self.back_start..self.back_start + n]);
            self.back_start += n;
            n
        } else {
            self.inner.read(buf)?
        };
        self.pos += n as u64;
        Ok(n)
    }
}

const fn unsupported(reason: &'static str) -> WavReadError {
    WavReadError::UnsupportedFormat { reason }
}

const fn malformed(reason: &'static str) -> WavReadError {
    WavReadError::Malformed { reason }
}

/// The name of a format tag this reader does not decode (mmreg.h values).
fn tag_name(tag: u16) -> &'static str {
    match tag {
        0x0002 => "MS ADPCM (format tag 0x0002)",
        0x0006 => "A-law (format tag 0x0006)",
        0x0007 => "µ-law (format tag 0x0007)",
        0x0011 => "IMA ADPCM (format tag 0x0011)",
        0x0031 => "GSM 6.10 (format tag 0x0031)",
        0x0050 => "MPEG audio (format tag 0x0050)",
        0x0055 => "MPEG Layer 3 (format tag 0x0055)",
        0x0092 => "Dolby AC-3 S/PDIF (format tag 0x0092)",
        0x0000 => "unknown (format tag 0x0000)",
        _ => "unknown compressed format (see the fmt chunk's format tag)",
    }
}

/// KSDATAFORMAT_SUBTYPE_* GUIDs share this tail after the 2-byte tag.
const GUID_TAIL: [u8; 14] = [
    0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80, 0x00, 0x00, 0xaa, 0x00, 0x38, 0x9b, 0x71,
];

/// A printable four-character code (chunk ids are ASCII 0x20–0x7E).
fn is_fourcc(b: &[u8]) -> bool {
    b.iter().all(|c| (0x20..=0x7e).contains(c))
}

/// Chunk ids seen in WAVE files before `data`.
const KNOWN_IDS: [&[u8; 4]; 16] = [
    b"data", b"fmt ", b"LIST", b"JUNK", b"junk", b"bext", b"fact", b"PEAK", b"iXML", b"cue ",
    b"smpl", b"inst", b"acid", b"axml", b"PAD ", b"FLLR",
];

/// After an odd-length chunk, `nine` = the pad byte and the next chunk
/// header, if the writer padded. The pad byte is written as 0 and no chunk
/// id starts with 0, so a 0 means padded; otherwise the writer omitted the
/// pad when the unpadded position holds a printable id and the padded one
/// does not, or when both are printable and only the unpadded one is a
/// known id.
fn pad_is_missing(nine: &[u8; 9]) -> bool {
    if nine[0] == 0 || !is_fourcc(&nine[0..4]) {
        return false;
    }
    let known = |b: &[u8]| KNOWN_IDS.iter().any(|id| &id[..] == b);
    !is_fourcc(&nine[1..5]) || (known(&nine[0..4]) && !known(&nine[1..5]))
}

struct Fmt {
    tag: u16,
    channels: u16,
    sample_rate_hz: u32,
    block_align: u16,
    valid_bits: u16,
    float: bool,
}

fn le16(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}
fn le32(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
}
fn le64(b: &[u8], at: usize) -> u64 {
    u64::from(le32(b, at)) | u64::from(le32(b, at + 4)) << 32
}

/// The fmt chunk body (first ≤ 40 bytes; longer bodies are skipped past).
fn parse_fmt(b: &[u8], len: u64) -> Result<Fmt, WavReadError> {
    if len < 16 {
        return Err(malformed("invalid fmt chunk size"));
    }
    let tag = le16(b, 0);
    let channels = le16(b, 2);
    let sample_rate_hz = le32(b, 4);
    let block_align = le16(b, 12);
    let bits = le16(b, 14);
    let mut fmt = Fmt {
        tag,
        channels,
        sample_rate_hz,
        block_align,
        valid_bits: bits,
        float: false,
    };
    match tag {
        0x0001 => {}
        0x0003 => fmt.float = true,
        0xfffe => {
            if len < 40 || le16(b, 16) < 22 {
                return Err(malformed(
                    "WAVE_FORMAT_EXTENSIBLE fmt chunk shorter than 40 bytes",
                ));
            }
            let valid = le16(b, 18);
            if valid > 0 {
                fmt.valid_bits = valid;
            }
            let sub = &b[24..40];
            if sub[2..] != GUID_TAIL {
                return Err(unsupported(
                    "WAVE_FORMAT_EXTENSIBLE with a non-standard sub-format GUID",
                ));
            }
            match le16(sub, 0) {
                0x0001 => {}
                0x0003 => fmt.float = true,
                other => return Err(unsupported(tag_name(other))),
            }
        }
        other => return Err(unsupported(tag_name(other))),
    }
    if channels == 0 {
        return Err(malformed("file contains zero channels"));
    }
    if sample_rate_hz == 0 {
        return Err(malformed("sample rate is 0"));
    }
    if block_align == 0 || block_align % channels != 0 {
        return Err(malformed(
            "block align is not a whole number of bytes per channel",
        ));
    }
    let container = block_align / channels;
    if u32::from(fmt.valid_bits) > u32::from(container) * 8 || fmt.valid_bits == 0 {
        return Err(malformed("sample bits exceed the size of a sample"));
    }
    Ok(fmt)
}

/// The decoder layout for a fmt, or the named reason it has none.
pub(super) fn layout_of(h: &WavHeader) -> Result<Layout, WavReadError> {
    let (bits, bytes) = (h.valid_bits, h.bytes_per_sample);
    if h.float {
        return match (bits, bytes) {
            (32, 4) => Ok(Layout::F32),
            (64, _) => Err(unsupported("64-bit float")),
            _ => Err(unsupported("float samples other than 32-bit")),
        };
    }
    match (bits, bytes) {
        (8, 1) => Ok(Layout::U8),
        (16, 2) => Ok(Layout::I16),
        (24, 3) => Ok(Layout::I24),
        (24, 4) => Ok(Layout::I24In4),
        (32, 4) => Ok(Layout::I32),
        (12, _) => Err(unsupported("12-bit PCM")),
        (20, _) => Err(unsupported("20-bit PCM")),
        (64, _) => Err(unsupported("64-bit integer PCM")),
        _ => Err(unsupported(
            "integer PCM other than 8, 16, 24 (in 3 or 4 bytes) or 32 bits",
        )),
    }
}

/// Reads the header up to the first data byte. The first 12 bytes are
/// checked for the RIFF/RF64 magic first, so "not a WAV" is told from "a WAV
/// cut in its header".
pub(super) fn read_header<R: Read>(src: &mut HeaderSource<R>) -> Result<WavHeader, WavReadError> {
    let mut magic = [0u8; 12];
    let got = src.fill(&mut magic)?;
    if got == 0 {
        return Err(WavReadError::EmptyFile);
    }
    let n = got.min(4);
    let container = if magic[..n] == b"RIFF"[..n] {
        WavContainer::Riff
    } else if magic[..n] == b"RF64"[..n] || magic[..n] == b"BW64"[..n] {
        WavContainer::Rf64
    } else if magic[..n] == b"RIFX"[..n] {
        return Err(unsupported("big-endian RIFX"));
    } else {
        return Err(WavReadError::NotWav {
            reason: "no RIFF tag found",
        });
    };
    if got >= 12 && &magic[8..12] != b"WAVE" {
        return Err(WavReadError::NotWav {
            reason: "no WAVE tag found",
        });
    }
    if got < 12 {
        return Err(WavReadError::TruncatedHeader);
    }

    let mut ds64_data_len: Option<u64> = None;
    let mut fmt: Option<Fmt> = None;
    let mut bext: Option<Bext> = None;
    let mut first = true;
    let mut after_odd = false;
    loop {
        let mut head = [0u8; 8];
        if after_odd {
            // The pad byte and the next chunk header; fall back to "no pad"
            // when only the unpadded position holds a printable chunk id.
            let mut nine = [0u8; 9];
            src.exact(&mut nine)?;
            if pad_is_missing(&nine) {
                head.copy_from_slice(&nine[..8]);
                src.unread(&nine[8..]);
            } else {
                head.copy_from_slice(&nine[1..]);
            }
        } else {
            src.exact(&mut head)?;
        }
        let id: [u8; 4] = [head[0], head[1], head[2], head[3]];
        let len32 = le32(&head, 4);
        if container == WavContainer::Rf64 && first && &id != b"ds64" {
            return Err(malformed("RF64 file without a ds64 chunk first"));
        }
        first = false;
        let len = u64::from(len32);
        match &id {
            b"ds64" => {
                if len < 28 {
                    return Err(malformed("ds64 chunk shorter than 28 bytes"));
                }
                let mut b = [0u8; 28];
                src.exact(&mut b)?;
                ds64_data_len = Some(le64(&b, 8));
                src.skip(len - 28)?;
            }
            b"fmt " => {
                let mut b = [0u8; 40];
                let k = len.min(40) as usize;
                src.exact(&mut b[..k])?;
                fmt = Some(parse_fmt(&b, len)?);
                src.skip(len - k as u64)?;
            }
            b"bext" => {
                let mut b = [0u8; BEXT_TIMING_END];
                let k = len.min(BEXT_TIMING_END as u64) as usize;
                src.exact(&mut b[..k])?;
                bext = Bext::parse(&b[..k]);
                src.skip(len - k as u64)?;
            }
            b"data" => {
                let fmt = fmt.ok_or(malformed("no fmt chunk before the data chunk"))?;
                let data_len_bytes = match (container, ds64_data_len) {
                    (WavContainer::Rf64, Some(d)) if len32 == u32::MAX => d,
                    _ => len,
                };
                return Ok(WavHeader {
                    container,
                    format_tag: fmt.tag,
                    channels: fmt.channels,
                    sample_rate_hz: fmt.sample_rate_hz,
                    valid_bits: fmt.valid_bits,
                    bytes_per_sample: fmt.block_align / fmt.channels,
                    float: fmt.float,
                    data_offset_bytes: src.position(),
                    data_len_bytes,
                    bext,
                });
            }
            _ => {
                if !is_fourcc(&id) {
                    return Err(malformed("a chunk id before the data chunk is not ASCII"));
                }
                src.skip(len)?;
            }
        }
        after_odd = len % 2 == 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn bext_body(date: &[u8; 10], time: &[u8; 8], tr: u64) -> Vec<u8> {
        let mut b = vec![0u8; 602];
        b[320..330].copy_from_slice(date);
        b[330..338].copy_from_slice(time);
        b[338..346].copy_from_slice(&tr.to_le_bytes());
        b
    }

    #[test]
    fn bext_start_from_time_reference_or_origination_time() {
        // 02:10:00.5 at 48 kHz = 7800.5 s · 48000 samples since midnight.
        let b = Bext::parse(&bext_body(b"2026-03-14", b"02:09:59", 374_424_000)).unwrap();
        assert_eq!(b.origination_date, Some((2026, 3, 14)));
        assert_eq!(b.origination_time, Some((2, 9, 59)));
        let t = b.start_utc(48_000).unwrap();
        let p = t.parts();
        assert_eq!(
            (p.year, p.month, p.day, p.hour, p.minute, p.second, p.millis),
            (2026, 3, 14, 2, 10, 0, 500)
        );
        // No TimeReference: the origination time, whole seconds.
        let b = Bext::parse(&bext_body(b"2026:03:14", b"23-59-58", 0)).unwrap();
        assert_eq!(
            b.start_utc(48_000).unwrap().unix_s,
            UtcTime::from_date_and_seconds(2026, 3, 14, 86_398.0).unix_s
        );
        // Blank fields give no start.
        let b = Bext::parse(&bext_body(&[0; 10], &[0; 8], 1000)).unwrap();
        assert_eq!(b.origination_date, None);
        assert!(b.start_utc(48_000).is_none());
        assert!(Bext::parse(&bext_body(b"2026-02-30", b"00:00:00", 0))
            .unwrap()
            .origination_date
            .is_none());
        assert!(Bext::parse(&[0u8; 100]).is_none());
    }
}
