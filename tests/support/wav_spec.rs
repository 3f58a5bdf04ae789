//! The hound spec of a 3-channel, 40 kHz test capture in any encoding,
//! shared by the WAV tests and the decoding bench (`#[path]`-included).

/// `bits` valid bits per sample in `container` bytes, integer or float.
pub fn spec_ex(bits: u16, container: u16, float: bool) -> hound::WavSpecEx {
    hound::WavSpecEx {
        spec: hound::WavSpec {
            channels: 3,
            sample_rate: 40_000,
            bits_per_sample: bits,
            sample_format: if float {
                hound::SampleFormat::Float
            } else {
                hound::SampleFormat::Int
            },
        },
        bytes_per_sample: container,
    }
}
