//! Streaming, validated reading of hydrophone captures: three channels
//! (A, B, C) chosen from a WAV file of 3 or more.
//!
//! [`CaptureReader`] parses the header itself ([`header`](super::header):
//! RIFF and RF64/BW64, pad bytes after odd-length chunks, chunks in any
//! order before `data`, WAVE_FORMAT_EXTENSIBLE, the broadcast-wave `bext`
//! start time), then hands out the data chunk in blocks of interleaved
//! frames (A, B, C, A, B, C, …) from buffers allocated at open time, so
//! memory stays flat however long the capture is.
//!
//! Every supported encoding is decoded in bulk: the raw bytes of a block are
//! read into a byte buffer allocated once and converted with
//! `from_le_bytes`, exactly as hound's per-sample iterator would (see
//! `decode.rs`; several times faster than the iterator, see
//! `docs/analyze.md`):
//!
//! - 16-bit PCM gives [`Block::I16`] (raw counts, full scale ±32768);
//! - 8-bit (unsigned, offset 128), 24-bit (3 bytes, or the low 3 bytes of a
//!   4-byte container) and 32-bit integer PCM give [`Block::F32`] scaled by
//!   2^−(bits−1) to full scale ±1.0, and 32-bit IEEE float gives
//!   [`Block::F32`] unchanged.
//!
//! Anything else is refused up front with its encoding named
//! ([`WavReadError::UnsupportedFormat`]: "unsupported encoding IMA ADPCM",
//! "… µ-law", "… 64-bit float", "… 12-bit PCM", "… big-endian RIFX", …).
//!
//! Channels: a 3-channel file is read as A, B, C = channels 0, 1, 2; a wider
//! one (recorders have 4 or 8) needs [`ReadOptions::channels`], and
//! [`ReadOptions::aux_channel`] hands out one more channel (e.g. the GNSS
//! PPS) as f32 beside each block ([`CaptureReader::next_block_with_aux`]).
//! A 3-channel file read as 0, 1, 2 without an aux channel takes the
//! unchanged fast path (no gathering).
//!
//! Before any sample is handed out the reader checks what it can: the file
//! is a WAVE file, the channels exist, the sample rate can carry the
//! beacon's pulse ([`Waveform::validate_for_rate`]), the data chunk is not
//! empty, and — when the total length of the source is known (files) — that
//! the data chunk the header declares is all there. A source that ends early
//! anyway is reported as [`WavReadError::EndedEarly`] on the block that hits
//! the end.

pub(super) mod decode;

use super::header::{layout_of, read_header, Bext, HeaderSource, WavContainer, WavHeader};
use crate::geo::UtcTime;
use crate::waveform::{Waveform, WaveformError};
use decode::Layout;
use std::fmt;
use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;

/// Number of channels a capture hands out (hydrophones A, B, C).
pub const CAPTURE_CHANNELS: u16 = 3;

/// Default block size, frames (one frame = one sample of each of the 3 channels).
pub const DEFAULT_BLOCK_FRAMES: usize = 8192;

/// How the samples of a capture are stored.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SampleEncoding {
    /// Signed integer PCM with this many significant bits (8, 16, 24 or 32).
    Int {
        /// Significant bits per sample.
        bits: u16,
    },
    /// 32-bit IEEE float, full scale ±1.0.
    Float32,
}

impl fmt::Display for SampleEncoding {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SampleEncoding::Int { bits } => write!(f, "{bits}-bit integer PCM"),
            SampleEncoding::Float32 => f.write_str("32-bit float"),
        }
    }
}

/// Which channels of the file to read, and how many frames per block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ReadOptions {
    /// File channels (0-based) of hydrophones A, B, C; `None` reads a
    /// 3-channel file as 0, 1, 2 and refuses a wider one (which three is
    /// the user's call: recorders have 4 or 8).
    pub channels: Option<[u16; 3]>,
    /// One more file channel handed out beside each block as f32 full scale
    /// ±1.0 (the GNSS PPS, for disciplining the sample clock).
    pub aux_channel: Option<u16>,
    /// Maximum frames per block (at least 1).
    pub block_frames: usize,
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            channels: None,
            aux_channel: None,
            block_frames: DEFAULT_BLOCK_FRAMES,
        }
    }
}

/// What the header of a capture says, after validation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CaptureInfo {
    /// Sample rate, Hz.
    pub sample_rate_hz: u32,
    /// Sample encoding.
    pub encoding: SampleEncoding,
    /// Bytes used to store one sample in the file.
    pub bytes_per_sample: u16,
    /// Number of frames (samples per channel) in the data chunk.
    pub frames: u64,
    /// Byte offset of the first sample of the data chunk.
    pub data_offset_bytes: u64,
    /// RIFF or RF64.
    pub container: WavContainer,
    /// Channels in the file.
    pub file_channels: u16,
    /// The file channels read as hydrophones A, B, C.
    pub channels: [u16; 3],
    /// The extra channel handed out beside each block, if any.
    pub aux_channel: Option<u16>,
    /// The broadcast-wave `bext` timing, when the file has one.
    pub bext: Option<Bext>,
}

impl CaptureInfo {
    /// Length of the capture, s.
    pub fn duration_s(&self) -> f64 {
        self.frames as f64 / f64::from(self.sample_rate_hz)
    }

    /// Length of the data chunk, bytes.
    pub fn data_len_bytes(&self) -> u64 {
        self.frames * u64::from(self.file_channels) * u64::from(self.bytes_per_sample)
    }

    /// UTC time of the first sample from the `bext` chunk
    /// ([`Bext::start_utc`]: OriginationDate + TimeReference / sample rate,
    /// or + OriginationTime when TimeReference is 0), `None` without one.
    pub fn start_utc(&self) -> Option<UtcTime> {
        self.bext?.start_utc(self.sample_rate_hz)
    }
}
/// Why a capture cannot be read.
#[derive(Debug)]
pub enum WavReadError {
    /// The operating system refused to open or read the source.
    Io {
        /// The underlying error.
        source: io::Error,
    },
    /// The source holds no bytes at all.
    EmptyFile,
    /// The source does not start with a RIFF/WAVE header.
    NotWav {
        /// What is missing.
        reason: &'static str,
    },
    /// The source ends inside the header (before the data chunk starts).
    TruncatedHeader,
    /// The header is a WAVE header but is inconsistent.
    Malformed {
        /// What is inconsistent.
        reason: &'static str,
    },
    /// An encoding this reader does not decode, named: "IMA ADPCM (format
    /// tag 0x0011)", "µ-law …", "A-law …", "64-bit float", "12-bit PCM",
    /// "20-bit PCM", "big-endian RIFX", …
    UnsupportedFormat {
        /// The encoding.
        reason: &'static str,
    },
    /// Fewer than 3 channels: a capture needs hydrophones A, B, C.
    WrongChannelCount {
        /// Channels in the file.
        channels: u16,
    },
    /// More than 3 channels and no selection ([`ReadOptions::channels`]).
    ChannelsNeeded {
        /// Channels in the file.
        channels: u16,
    },
    /// A selected channel is not in the file.
    NoSuchChannel {
        /// The selected channel (0-based).
        channel: u16,
        /// Channels in the file.
        channels: u16,
    },
    /// A channel is selected twice (hydrophones and aux must differ).
    DuplicateChannel {
        /// The channel (0-based).
        channel: u16,
    },
    /// The sample rate cannot carry the beacon's pulse.
    SampleRateTooLow {
        /// The file's sample rate, Hz.
        sample_rate_hz: u32,
        /// The lowest acceptable rate, Hz (2.5 × the pulse's highest frequency).
        min_hz: f64,
    },
    /// The pulse description the capture is checked against is itself invalid.
    BadWaveform {
        /// What is wrong with it.
        source: WaveformError,
    },
    /// The data chunk holds no samples.
    NoSamples,
    /// The source is shorter than the data chunk its header declares
    /// (detected from the source's length before any sample is read).
    Truncated {
        /// Frames the header declares.
        declared_frames: u64,
        /// Whole frames actually present.
        available_frames: u64,
    },
    /// The source ended before the data chunk did (detected while reading,
    /// for sources whose length was not known up front).
    EndedEarly {
        /// Frames the header declares.
        declared_frames: u64,
        /// Whole frames present before the source ended.
        frames_read: u64,
    },
}

impl fmt::Display for WavReadError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            WavReadError::Io { source } => write!(f, "cannot read: {source}"),
            WavReadError::EmptyFile => f.write_str("the file is empty (0 bytes), not a WAV capture"),
            WavReadError::NotWav { reason } => write!(f, "not a WAV file ({reason})"),
            WavReadError::TruncatedHeader => {
                f.write_str("truncated: the file ends inside the WAV header")
            }
            WavReadError::Malformed { reason } => write!(f, "malformed WAV header: {reason}"),
            WavReadError::UnsupportedFormat { reason } => {
                write!(f, "unsupported encoding {reason}")
            }
            WavReadError::WrongChannelCount { channels } => write!(
                f,
                "has {channels} channel(s); a capture needs 3 (hydrophones A, B, C)"
            ),
            WavReadError::ChannelsNeeded { channels } => write!(
                f,
                "has {channels} channels: choose the hydrophones A, B, C (e.g. --channels 0,1,2)"
            ),
            WavReadError::NoSuchChannel { channel, channels } => write!(
                f,
                "channel {channel} does not exist: the file has {channels} (0 to {})",
                channels.saturating_sub(1)
            ),
            WavReadError::DuplicateChannel { channel } => {
                write!(f, "channel {channel} is selected twice")
            }
            WavReadError::SampleRateTooLow {
                sample_rate_hz,
                min_hz,
            } => write!(
                f,
                "sample rate {sample_rate_hz} Hz is too low for the pulse: need at least {min_hz} Hz (2.5 x its highest frequency)"
            ),
            WavReadError::BadWaveform { source } => write!(f, "invalid pulse description: {source}"),
            WavReadError::NoSamples => f.write_str("the data chunk is empty (no samples)"),
            WavReadError::Truncated {
                declared_frames,
                available_frames,
            } => write!(
                f,
                "truncated: the header declares {declared_frames} frames but only {available_frames} are present"
            ),
            WavReadError::EndedEarly {
                declared_frames,
                frames_read,
            } => write!(
                f,
                "truncated: the data ended after {frames_read} of the {declared_frames} frames the header declares"
            ),
        }
    }
}

impl std::error::Error for WavReadError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            WavReadError::Io { source } => Some(source),
            WavReadError::BadWaveform { source } => Some(source),
            _ => None,
        }
    }
}

impl From<io::Error> for WavReadError {
    fn from(source: io::Error) -> Self {
        WavReadError::Io { source }
    }
}

/// A block and the aux channel's samples of the same frames.
pub type BlockWithAux<'a> = (Block<'a>, Option<&'a [f32]>);

/// One block of interleaved frames (A, B, C, A, B, C, …); always a whole
/// number of frames, never empty.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Block<'a> {
    /// 16-bit PCM counts, full scale ±32768.
    I16(&'a [i16]),
    /// Float samples, full scale ±1.0 (32-bit float files, and integer
    /// encodings other than 16-bit scaled by 2^−(bits−1)).
    F32(&'a [f32]),
}

impl Block<'_> {
    /// Number of frames in the block.
    pub fn frames(&self) -> usize {
        match self {
            Block::I16(s) => s.len() / usize::from(CAPTURE_CHANNELS),
            Block::F32(s) => s.len() / usize::from(CAPTURE_CHANNELS),
        }
    }
}

/// The decoded block buffer: raw counts for 16-bit PCM, f32 otherwise.
enum Out {
    I16(Vec<i16>),
    F32(Vec<f32>),
}

/// Where the hydrophone bytes of a file frame are, when they must be gathered.
#[derive(Clone, Copy)]
struct Gather {
    /// Bytes per file frame.
    frame_bytes: usize,
    /// Byte offsets of A, B, C within a file frame.
    offsets: [usize; 3],
}

/// A validated capture, read block by block with buffers allocated once.
pub struct CaptureReader<R> {
    info: CaptureInfo,
    block_frames: usize,
    frames_read: u64,
    source: HeaderSource<R>,
    layout: Layout,
    /// Raw bytes of one block of file frames.
    raw: Vec<u8>,
    /// `Some` when the hydrophone channels are gathered from wider frames.
    gather: Option<Gather>,
    /// The gathered 3-channel bytes (empty without gathering).
    picked: Vec<u8>,
    out: Out,
    /// Byte offset of the aux channel in a file frame, its bytes and samples.
    aux: Option<(usize, Vec<u8>, Vec<f32>)>,
}

impl CaptureReader<BufReader<File>> {
    /// Opens and validates the capture at `path` against the beacon's pulse
    /// (the sample rate must carry it): a 3-channel file, blocks of
    /// [`DEFAULT_BLOCK_FRAMES`]. See [`CaptureReader::open_with`].
    pub fn open(path: impl AsRef<Path>, waveform: &Waveform) -> Result<Self, WavReadError> {
        Self::open_with(path, waveform, &ReadOptions::default())
    }

    /// Opens the capture at `path` with a channel selection. The file is
    /// buffered with 8 KiB for the header; bulk block reads are larger than
    /// that and bypass the buffer (no extra copy).
    pub fn open_with(
        path: impl AsRef<Path>,
        waveform: &Waveform,
        options: &ReadOptions,
    ) -> Result<Self, WavReadError> {
        let file = File::open(path.as_ref())?;
        let len = file.metadata()?.len();
        CaptureReader::from_reader_with(
            BufReader::with_capacity(8 << 10, file),
            Some(len),
            waveform,
            options,
        )
    }
}

/// Reads until `buf` is full or the source ends; returns the bytes read.
fn read_full<R: Read>(source: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut filled = 0;
    while filled < buf.len() {
        match source.read(&mut buf[filled..]) {
            Ok(0) => break,
            Ok(n) => filled += n,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(filled)
}

/// Reads only the header of a WAV source (any channel count, any encoding
/// the header parser names): for probing a file before choosing channels.
pub fn read_wav_header<R: Read>(source: R) -> Result<WavHeader, WavReadError> {
    read_header(&mut HeaderSource::new(source))
}

/// The hydrophone and aux channels for a file of `file_channels`.
fn select(
    file_channels: u16,
    options: &ReadOptions,
) -> Result<([u16; 3], Option<u16>), WavReadError> {
    let channels = match options.channels {
        Some(c) => c,
        None if file_channels == CAPTURE_CHANNELS => [0, 1, 2],
        None if file_channels < CAPTURE_CHANNELS => {
            return Err(WavReadError::WrongChannelCount {
                channels: file_channels,
            })
        }
        None => {
            return Err(WavReadError::ChannelsNeeded {
                channels: file_channels,
            })
        }
    };
    for (k, &c) in channels
        .iter()
        .chain(options.aux_channel.iter())
        .enumerate()
    {
        if c >= file_channels {
            return Err(WavReadError::NoSuchChannel {
                channel: c,
                channels: file_channels,
            });
        }
        if channels[..k.min(3)].contains(&c) {
            return Err(WavReadError::DuplicateChannel { channel: c });
        }
    }
    Ok((channels, options.aux_channel))
}

impl<R: Read> CaptureReader<R> {
    /// Validates the header read from `source` and prepares to stream the
    /// data of a 3-channel file in blocks of `block_frames` frames (at least
    /// 1). See [`CaptureReader::from_reader_with`].
    pub fn from_reader(
        source: R,
        total_len_bytes: Option<u64>,
        waveform: &Waveform,
        block_frames: usize,
    ) -> Result<Self, WavReadError> {
        let options = ReadOptions {
            block_frames,
            ..ReadOptions::default()
        };
        Self::from_reader_with(source, total_len_bytes, waveform, &options)
    }

    /// Validates the header read from `source` and prepares to stream the
    /// channels `options` selects.
    ///
    /// `total_len_bytes` is the length of the whole source when known (a
    /// file's size): with it a truncated capture is rejected here, before any
    /// sample is read.
    pub fn from_reader_with(
        source: R,
        total_len_bytes: Option<u64>,
        waveform: &Waveform,
        options: &ReadOptions,
    ) -> Result<Self, WavReadError> {
        if total_len_bytes == Some(0) {
            return Err(WavReadError::EmptyFile);
        }
        if let Err(source) = waveform.validate() {
            return Err(WavReadError::BadWaveform { source });
        }
        let mut source = HeaderSource::new(source);
        let header = read_header(&mut source)?;
        let layout = layout_of(&header)?;
        let (channels, aux_channel) = select(header.channels, options)?;
        match waveform.validate_for_rate(f64::from(header.sample_rate_hz)) {
            Ok(()) => {}
            Err(WaveformError::SampleRateTooLow { min_hz, .. }) => {
                return Err(WavReadError::SampleRateTooLow {
                    sample_rate_hz: header.sample_rate_hz,
                    min_hz,
                })
            }
            Err(source) => return Err(WavReadError::BadWaveform { source }),
        }
        let cb = u64::from(header.bytes_per_sample);
        let frame_bytes = u64::from(header.channels) * cb;
        let data_len = header.data_len_bytes;
        if data_len == 0 {
            return Err(WavReadError::NoSamples);
        }
        if data_len % cb != 0 {
            return Err(WavReadError::Malformed {
                reason: "data chunk length is not a multiple of the sample size",
            });
        }
        if data_len % frame_bytes != 0 {
            return Err(WavReadError::Malformed {
                reason: "data chunk length is not a whole number of frames",
            });
        }
        let frames = data_len / frame_bytes;
        let encoding = match layout {
            Layout::F32 => SampleEncoding::Float32,
            _ => SampleEncoding::Int {
                bits: header.valid_bits,
            },
        };
        let info = CaptureInfo {
            sample_rate_hz: header.sample_rate_hz,
            encoding,
            bytes_per_sample: header.bytes_per_sample,
            frames,
            data_offset_bytes: header.data_offset_bytes,
            container: header.container,
            file_channels: header.channels,
            channels,
            aux_channel,
            bext: header.bext,
        };
        if let Some(total) = total_len_bytes {
            let available = total.saturating_sub(header.data_offset_bytes);
            if available < data_len {
                return Err(WavReadError::Truncated {
                    declared_frames: frames,
                    available_frames: available / frame_bytes,
                });
            }
        }

        let block_frames = options.block_frames.max(1);
        let block_samples = block_frames * usize::from(CAPTURE_CHANNELS);
        let cb = usize::from(header.bytes_per_sample);
        let frame_bytes = usize::from(header.channels) * cb;
        let out = match layout {
            Layout::I16 => Out::I16(vec![0i16; block_samples]),
            _ => Out::F32(vec![0f32; block_samples]),
        };
        let gather =
            (header.channels != CAPTURE_CHANNELS || channels != [0, 1, 2]).then(|| Gather {
                frame_bytes,
                offsets: channels.map(|c| usize::from(c) * cb),
            });
        let picked = if gather.is_some() {
            vec![0u8; block_samples * cb]
        } else {
            Vec::new()
        };
        let aux = aux_channel.map(|c| {
            (
                usize::from(c) * cb,
                vec![0u8; block_frames * cb],
                vec![0f32; block_frames],
            )
        });
        Ok(CaptureReader {
            info,
            block_frames,
            frames_read: 0,
            source,
            layout,
            raw: vec![0u8; block_frames * frame_bytes],
            gather,
            picked,
            out,
            aux,
        })
    }

    /// What the header says.
    pub fn info(&self) -> &CaptureInfo {
        &self.info
    }

    /// Frames handed out so far.
    pub fn frames_read(&self) -> u64 {
        self.frames_read
    }

    /// Maximum frames per block.
    pub fn block_frames(&self) -> usize {
        self.block_frames
    }

    /// The next block of interleaved frames (A, B, C), or `None` after the
    /// last one. Reuses the buffers allocated by the constructor.
    pub fn next_block(&mut self) -> Result<Option<Block<'_>>, WavReadError> {
        Ok(self.next_block_with_aux()?.map(|(b, _)| b))
    }

    /// The next block, and the aux channel's samples of the same frames
    /// (f32 full scale ±1.0; `None` without [`ReadOptions::aux_channel`]).
    pub fn next_block_with_aux(&mut self) -> Result<Option<BlockWithAux<'_>>, WavReadError> {
        let remaining = self.info.frames - self.frames_read;
        if remaining == 0 {
            return Ok(None);
        }
        let frames = (self.block_frames as u64).min(remaining) as usize;
        let samples = frames * usize::from(CAPTURE_CHANNELS);
        let cb = self.layout.container_bytes();
        let frame_bytes = usize::from(self.info.file_channels) * cb;
        let raw = &mut self.raw[..frames * frame_bytes];
        let got = read_full(&mut self.source, raw)?;
        if got < raw.len() {
            return Err(WavReadError::EndedEarly {
                declared_frames: self.info.frames,
                frames_read: self.frames_read + (got / frame_bytes) as u64,
            });
        }
        let bytes: &[u8] = match self.gather {
            None => raw,
            Some(g) => {
                let picked = &mut self.picked[..samples * cb];
                for (dst, src) in picked
                    .chunks_exact_mut(3 * cb)
                    .zip(raw.chunks_exact(g.frame_bytes))
                {
                    for (k, &off) in g.offsets.iter().enumerate() {
                        dst[k * cb..(k + 1) * cb].copy_from_slice(&src[off..off + cb]);
                    }
                }
                picked
            }
        };
        let block = match &mut self.out {
            Out::I16(out) => {
                let out = &mut out[..samples];
                decode::i16_le(bytes, out);
                Block::I16(out)
            }
            Out::F32(out) => {
                let out = &mut out[..samples];
                decode::to_f32(self.layout, bytes, out);
                Block::F32(out)
            }
        };
        let aux = match &mut self.aux {
            None => None,
            Some((off, abytes, aout)) => {
                let abytes = &mut abytes[..frames * cb];
                for (dst, src) in abytes
                    .chunks_exact_mut(cb)
                    .zip(raw.chunks_exact(frame_bytes))
                {
                    dst.copy_from_slice(&src[*off..*off + cb]);
                }
                let aout = &mut aout[..frames];
                decode::to_f32_full_scale(self.layout, abytes, aout);
                Some(&aout[..])
            }
        };
        self.frames_read += frames as u64;
        Ok(Some((block, aux)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wav_bytes(spec: hound::WavSpec, frames: usize, value: impl Fn(usize) -> f64) -> Vec<u8> {
        let mut cursor = io::Cursor::new(Vec::new());
        {
            let mut w = hound::WavWriter::new(&mut cursor, spec).unwrap();
            for n in 0..frames * usize::from(spec.channels) {
                let x = value(n);
                match spec.sample_format {
                    hound::SampleFormat::Float => w.write_sample(x as f32).unwrap(),
                    hound::SampleFormat::Int => {
                        let full = f64::from(1u32 << (spec.bits_per_sample - 1));
                        let v = (x * full).round().clamp(-full, full - 1.0) as i32;
                        w.write_sample(v).unwrap()
                    }
                }
            }
            w.finalize().unwrap();
        }
        cursor.into_inner()
    }

    /// A minimal WAVE header (RIFF, fmt, data) for `frames` 3-channel frames
    /// of `bits`-bit integer PCM in `container`-byte samples: a plain 16-byte
    /// PCM fmt chunk, or WAVE_FORMAT_EXTENSIBLE with `bits` valid bits.
    fn pcm_header(bits: u16, container: u16, frames: u32, extensible: bool) -> Vec<u8> {
        let channels = CAPTURE_CHANNELS;
        let block_align = channels * container;
        let byte_rate = u32::from(block_align) * 40_000;
        let data_len = frames * u32::from(block_align);
        let fmt_len: u32 = if extensible { 40 } else { 16 };
        let mut h = Vec::with_capacity(68);
        h.extend_from_slice(b"RIFF");
        h.extend_from_slice(&(4 + 8 + fmt_len + 8 + data_len).to_le_bytes());
        h.extend_from_slice(b"WAVE");
        h.extend_from_slice(b"fmt ");
        h.extend_from_slice(&fmt_len.to_le_bytes());
        h.extend_from_slice(&(if extensible { 0xfffeu16 } else { 1u16 }).to_le_bytes());
        h.extend_from_slice(&channels.to_le_bytes());
        h.extend_from_slice(&40_000u32.to_le_bytes());
        h.extend_from_slice(&byte_rate.to_le_bytes());
        h.extend_from_slice(&block_align.to_le_bytes());
        let stored_bits = if extensible { container * 8 } else { bits };
        h.extend_from_slice(&stored_bits.to_le_bytes());
        if extensible {
            h.extend_from_slice(&22u16.to_le_bytes());
            h.extend_from_slice(&bits.to_le_bytes());
            h.extend_from_slice(&0u32.to_le_bytes());
            // KSDATAFORMAT_SUBTYPE_PCM
            h.extend_from_slice(&[
                0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x10, 0x00, 0x80, 0x00, 0x00, 0xaa, 0x00, 0x38,
                0x9b, 0x71,
            ]);
        }
        h.extend_from_slice(b"data");
        h.extend_from_slice(&data_len.to_le_bytes());
        h
    }

    fn spec(channels: u16, rate: u32, bits: u16, float: bool) -> hound::WavSpec {
        hound::WavSpec {
            channels,
            sample_rate: rate,
            bits_per_sample: bits,
            sample_format: if float {
                hound::SampleFormat::Float
            } else {
                hound::SampleFormat::Int
            },
        }
    }

    fn open_bytes(bytes: &[u8], block: usize) -> Result<CaptureReader<&[u8]>, WavReadError> {
        CaptureReader::from_reader(bytes, Some(bytes.len() as u64), &Waveform::default(), block)
    }

    /// Reads everything as f32 full-scale ±1, block by block.
    fn read_all(r: &mut CaptureReader<&[u8]>) -> Result<Vec<f32>, WavReadError> {
        let mut all = Vec::new();
        while let Some(b) = r.next_block()? {
            match b {
                Block::I16(s) => all.extend(s.iter().map(|&v| f32::from(v) / 32768.0)),
                Block::F32(s) => all.extend_from_slice(s),
            }
        }
        Ok(all)
    }

    fn ramp(n: usize) -> f64 {
        // Distinct values per sample and channel, inside ±1.
        ((n * 7919) % 2001) as f64 / 1000.0 - 1.0
    }

    #[test]
    fn every_encoding_round_trips_in_any_block_size() {
        let frames = 1000;
        for (bits, float, tol) in [
            (8u16, false, 1.0 / 128.0),
            (16, false, 1.0 / 32768.0),
            (24, false, 1e-6),
            (32, false, 1e-6),
            (32, true, 0.0),
        ] {
            let bytes = wav_bytes(spec(3, 40_000, bits, float), frames, ramp);
            for block in [1, 7, 4096] {
                let mut r = open_bytes(&bytes, block).unwrap();
                assert_eq!(r.info().frames, frames as u64);
                assert_eq!(r.info().sample_rate_hz, 40_000);
                // hound writes WAVE_FORMAT_EXTENSIBLE for 3 channels: 68-byte header.
                assert_eq!(r.info().data_offset_bytes, 68);
                let got = read_all(&mut r).unwrap();
                assert_eq!(got.len(), frames * 3, "{bits} bits");
                for (n, g) in got.iter().enumerate() {
                    let want = ramp(n) as f32;
                    assert!(
                        (g - want).abs() <= tol as f32 + 1e-7,
                        "{bits}-bit float={float} sample {n}: {g} vs {want}"
                    );
                }
                assert_eq!(r.frames_read(), frames as u64);
                assert!(r.next_block().unwrap().is_none());
            }
        }
    }

    #[test]
    fn sixteen_bit_is_bulk_decoded_as_raw_counts() {
        let bytes = wav_bytes(spec(3, 40_000, 16, false), 3, |n| n as f64 / 32768.0 - 0.5);
        let mut r = open_bytes(&bytes, 2).unwrap();
        assert_eq!(r.info().encoding, SampleEncoding::Int { bits: 16 });
        match r.next_block().unwrap().unwrap() {
            Block::I16(s) => assert_eq!(s, &[-16384, -16383, -16382, -16381, -16380, -16379]),
            other => panic!("expected i16, got {other:?}"),
        }
        match r.next_block().unwrap().unwrap() {
            Block::I16(s) => assert_eq!(s.len(), 3),
            other => panic!("expected i16, got {other:?}"),
        }
    }

    #[test]
    fn float_values_pass_through_bit_exact_including_non_finite() {
        let vals = [
            f32::NAN,
            f32::INFINITY,
            -1.0,
            0.25,
            f32::NEG_INFINITY,
            1e-30,
        ];
        let bytes = wav_bytes(spec(3, 40_000, 32, true), 2, |n| f64::from(vals[n]));
        let mut r = open_bytes(&bytes, 16).unwrap();
        let Block::F32(s) = r.next_block().unwrap().unwrap() else {
            panic!("float file must give f32 blocks")
        };
        assert!(s[0].is_nan());
        assert_eq!(&s[1..], &vals[1..]);
    }

    #[test]
    fn header_problems_are_named() {
        let good = wav_bytes(spec(3, 40_000, 16, false), 100, ramp);
        assert!(matches!(open_bytes(&[], 8), Err(WavReadError::EmptyFile)));
        assert!(matches!(
            open_bytes(b"hello, this is text", 8),
            Err(WavReadError::NotWav { .. })
        ));
        assert!(matches!(
            open_bytes(b"RIFF\x10\0\0\0AVI LIST", 8),
            Err(WavReadError::NotWav { .. })
        ));
        assert!(matches!(
            open_bytes(&good[..30], 8),
            Err(WavReadError::TruncatedHeader)
        ));
        assert!(matches!(
            open_bytes(&good[..6], 8),
            Err(WavReadError::TruncatedHeader)
        ));
        let two = wav_bytes(spec(2, 40_000, 16, false), 100, ramp);
        assert!(matches!(
            open_bytes(&two, 8),
            Err(WavReadError::WrongChannelCount { channels: 2 })
        ));
        let slow = wav_bytes(spec(3, 22_050, 16, false), 100, ramp);
        match open_bytes(&slow, 8) {
            Err(WavReadError::SampleRateTooLow {
                sample_rate_hz,
                min_hz,
            }) => {
                assert_eq!(sample_rate_hz, 22_050);
                assert_eq!(min_hz, 25_000.0);
            }
            other => panic!("expected SampleRateTooLow, got {:?}", other.err()),
        }
        let empty = wav_bytes(spec(3, 40_000, 16, false), 0, ramp);
        assert!(matches!(
            open_bytes(&empty, 8),
            Err(WavReadError::NoSamples)
        ));
        // ADPCM format tag (2).
        let mut adpcm = good.clone();
        adpcm[20] = 2;
        assert!(matches!(
            open_bytes(&adpcm, 8),
            Err(WavReadError::UnsupportedFormat { .. })
        ));
    }

    #[test]
    fn truncation_is_detected_before_any_sample() {
        let good = wav_bytes(spec(3, 40_000, 16, false), 100, ramp);
        let cut = &good[..good.len() - 7];
        match open_bytes(cut, 8) {
            Err(WavReadError::Truncated {
                declared_frames,
                available_frames,
            }) => {
                assert_eq!(declared_frames, 100);
                assert_eq!(available_frames, 98);
            }
            other => panic!("expected Truncated, got {:?}", other.err()),
        }
        // Length unknown up front: reported on the block that runs out.
        let mut r = CaptureReader::from_reader(cut, None, &Waveform::default(), 64).unwrap();
        assert!(r.next_block().unwrap().is_some());
        match r.next_block() {
            Err(WavReadError::EndedEarly {
                declared_frames,
                frames_read,
            }) => {
                assert_eq!(declared_frames, 100);
                assert_eq!(frames_read, 98);
            }
            other => panic!("expected EndedEarly, got {:?}", other.err()),
        }
        // Same for 24-bit (3-byte containers).
        let g24 = wav_bytes(spec(3, 40_000, 24, false), 100, ramp);
        let cut24 = &g24[..g24.len() - 10];
        assert!(matches!(
            open_bytes(cut24, 8),
            Err(WavReadError::Truncated {
                available_frames: 98,
                ..
            })
        ));
        let mut r = CaptureReader::from_reader(cut24, None, &Waveform::default(), 1000).unwrap();
        assert!(matches!(
            r.next_block(),
            Err(WavReadError::EndedEarly {
                frames_read: 98,
                ..
            })
        ));
    }

    #[test]
    fn extra_chunks_before_data_are_skipped() {
        let good = wav_bytes(spec(3, 40_000, 16, false), 10, ramp);
        // After RIFF/WAVE (12) and the 40-byte extensible fmt chunk (8 + 40).
        let mut with_list = good[..60].to_vec();
        with_list.extend_from_slice(b"LIST\x04\0\0\0abcd");
        with_list.extend_from_slice(&good[60..]);
        let riff_len = (with_list.len() - 8) as u32;
        with_list[4..8].copy_from_slice(&riff_len.to_le_bytes());
        let mut r = open_bytes(&with_list, 4).unwrap();
        assert_eq!(r.info().data_offset_bytes, 80);
        let got = read_all(&mut r).unwrap();
        assert_eq!(got.len(), 30);
        assert!((got[4] - ramp(4) as f32).abs() < 1e-4);
    }

    #[test]
    fn twenty_four_bits_in_four_byte_containers() {
        // 32-bit containers, 24 valid bits: hound reads the low three bytes
        // and ignores the top one, with an extensible header and with a
        // plain PCM header whose block alignment says 4 bytes per sample.
        let vals: [i32; 6] = [0, 1 << 22, -(1 << 22), (1 << 23) - 1, -(1 << 23), 12345];
        for extensible in [true, false] {
            let mut bytes = pcm_header(24, 4, 2, extensible);
            assert_eq!(bytes.len(), if extensible { 68 } else { 44 });
            for (k, v) in vals.iter().enumerate() {
                let top = [0x00u32, 0xff, 0x5a][k % 3] << 24;
                bytes.extend_from_slice(&((*v as u32 & 0x00ff_ffff) | top).to_le_bytes());
            }
            let mut r = open_bytes(&bytes, 8).unwrap();
            assert_eq!(r.info().bytes_per_sample, 4);
            assert_eq!(r.info().encoding, SampleEncoding::Int { bits: 24 });
            assert_eq!(r.info().frames, 2);
            let got = read_all(&mut r).unwrap();
            for (g, v) in got.iter().zip(vals) {
                assert_eq!(*g, v as f32 / 8_388_608.0);
            }
            // Cut by one container: truncated, counted in 12-byte frames.
            assert!(matches!(
                open_bytes(&bytes[..bytes.len() - 4], 8),
                Err(WavReadError::Truncated {
                    declared_frames: 2,
                    available_frames: 1
                })
            ));
        }
    }

    #[test]
    fn containers_hound_cannot_decode_are_refused_up_front() {
        // (valid bits, container bytes) that hound's i32 decoder rejects.
        for (bits, container) in [(16u16, 4u16), (8, 2), (16, 3), (8, 4)] {
            let mut bytes = pcm_header(bits, container, 1, true);
            bytes.extend(std::iter::repeat(0u8).take(3 * usize::from(container)));
            assert!(
                matches!(
                    open_bytes(&bytes, 8),
                    Err(WavReadError::UnsupportedFormat { .. })
                ),
                "{bits} bits in {container} bytes"
            );
            // Confirm hound really refuses to decode these samples.
            let mut h = hound::WavReader::new(&bytes[..]).unwrap();
            assert!(h.samples::<i32>().next().unwrap().is_err());
        }
    }

    #[test]
    fn errors_display_one_line() {
        let e = WavReadError::Truncated {
            declared_frames: 10,
            available_frames: 3,
        };
        let s = e.to_string();
        assert!(s.contains("truncated") && !s.contains('\n'));
    }
}
