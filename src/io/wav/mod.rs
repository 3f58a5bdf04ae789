//! Hydrophone captures as WAV files: RIFF or RF64, 3 channels chosen from
//! 3 or more, with the broadcast-wave start time.

pub mod header;
pub mod read;
pub mod write;

pub use header::{Bext, WavContainer, WavHeader};
pub use read::{
    read_wav_header, Block, BlockWithAux, CaptureInfo, CaptureReader, ReadOptions, SampleEncoding,
    WavReadError, CAPTURE_CHANNELS, DEFAULT_BLOCK_FRAMES,
};
