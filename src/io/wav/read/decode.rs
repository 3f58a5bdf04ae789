//! Bulk conversion of little-endian WAV sample bytes, exactly as hound
//! decodes them one at a time.
//!
//! hound 3.5 decodes integer samples by (container bytes, valid bits):
//! `(1, 8)` unsigned with offset 128, `(2, 16)`, `(3, 24)`, `(4, 24)` (the
//! low three bytes, sign-extended from bit 23; the top byte is ignored) and
//! `(4, 32)` signed little-endian, and float as `(4, 32)`; nothing else.
//! [`Layout`] names exactly those cases. The integer layouts other than
//! 16-bit are scaled to full scale ±1.0 as `v as f32 · 2^−(bits−1)`, the
//! same two operations (one rounding, for 32-bit only) as applying that
//! scale to hound's `i32`, so the results are bit-identical (tested against
//! hound's iterator in `tests/wav_decode_matches_hound.rs`).

/// How one sample is stored, for the cases hound decodes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Layout {
    /// 8-bit PCM: unsigned, 128 = zero.
    U8,
    /// 16-bit signed PCM, kept as raw counts.
    I16,
    /// 24-bit signed PCM in 3 bytes.
    I24,
    /// 24-bit signed PCM in the low 3 bytes of a 4-byte container.
    I24In4,
    /// 32-bit signed PCM.
    I32,
    /// 32-bit IEEE float.
    F32,
}

impl Layout {
    /// The layout for hound's (sample format, valid bits, container bytes),
    /// or `None` where hound's `i32`/`f32` decoder refuses the combination
    /// (the header parser's `layout_of` agrees; checked in the tests).
    #[cfg(test)]
    pub(super) fn from_hound(format: hound::SampleFormat, bits: u16, bytes: u16) -> Option<Self> {
        match (format, bits, bytes) {
            (hound::SampleFormat::Int, 8, 1) => Some(Layout::U8),
            (hound::SampleFormat::Int, 16, 2) => Some(Layout::I16),
            (hound::SampleFormat::Int, 24, 3) => Some(Layout::I24),
            (hound::SampleFormat::Int, 24, 4) => Some(Layout::I24In4),
            (hound::SampleFormat::Int, 32, 4) => Some(Layout::I32),
            (hound::SampleFormat::Float, 32, 4) => Some(Layout::F32),
            _ => None,
        }
    }

    /// Bytes per stored sample.
    pub(crate) fn container_bytes(self) -> usize {
        match self {
            Layout::U8 => 1,
            Layout::I16 => 2,
            Layout::I24 => 3,
            Layout::I24In4 | Layout::I32 | Layout::F32 => 4,
        }
    }
}

/// 2^−7, 2^−23, 2^−31: one count of 8-, 24- and 32-bit PCM at full scale ±1.0.
const SCALE_8: f32 = 1.0 / 128.0;
const SCALE_24: f32 = 1.0 / 8_388_608.0;
const SCALE_32: f32 = 1.0 / 2_147_483_648.0;

/// 16-bit PCM bytes to raw counts; `out.len()` samples from `2 · out.len()` bytes.
pub(super) fn i16_le(bytes: &[u8], out: &mut [i16]) {
    for (o, b) in out.iter_mut().zip(bytes.chunks_exact(2)) {
        *o = i16::from_le_bytes([b[0], b[1]]);
    }
}

/// Non-16-bit layouts to f32 (full scale ±1.0 for the integer ones, float
/// bit patterns unchanged); `out.len()` samples from
/// `layout.container_bytes() · out.len()` bytes. `Layout::I16` is not an
/// f32 layout and leaves `out` untouched (the caller uses [`i16_le`]).
pub(super) fn to_f32(layout: Layout, bytes: &[u8], out: &mut [f32]) {
    match layout {
        Layout::U8 => {
            for (o, &b) in out.iter_mut().zip(bytes) {
                *o = f32::from(i16::from(b) - 128) * SCALE_8;
            }
        }
        Layout::I24 => {
            for (o, b) in out.iter_mut().zip(bytes.chunks_exact(3)) {
                *o = sext24(u32::from_le_bytes([b[0], b[1], b[2], 0])) as f32 * SCALE_24;
            }
        }
        Layout::I24In4 => {
            for (o, b) in out.iter_mut().zip(bytes.chunks_exact(4)) {
                // The top byte is shifted out, bit 23 sign-extended.
                *o = sext24(u32::from_le_bytes([b[0], b[1], b[2], b[3]])) as f32 * SCALE_24;
            }
        }
        Layout::I32 => {
            for (o, b) in out.iter_mut().zip(bytes.chunks_exact(4)) {
                *o = i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32 * SCALE_32;
            }
        }
        Layout::F32 => {
            for (o, b) in out.iter_mut().zip(bytes.chunks_exact(4)) {
                *o = f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
            }
        }
        Layout::I16 => {}
    }
}

/// Any layout to f32 full scale ±1.0 (16-bit counts scaled by 2^−15).
pub(crate) fn to_f32_full_scale(layout: Layout, bytes: &[u8], out: &mut [f32]) {
    if layout == Layout::I16 {
        for (o, b) in out.iter_mut().zip(bytes.chunks_exact(2)) {
            *o = f32::from(i16::from_le_bytes([b[0], b[1]])) * SCALE_16;
        }
    } else {
        to_f32(layout, bytes, out);
    }
}

/// 2^−15: one count of 16-bit PCM at full scale ±1.0.
const SCALE_16: f32 = 1.0 / 32_768.0;

/// The low 24 bits of `w` as a signed integer (sign-extended from bit 23).
#[inline(always)]
fn sext24(w: u32) -> i32 {
    ((w << 8) as i32) >> 8
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(layout: Layout, bytes: &[u8]) -> f32 {
        let mut out = [f32::NAN];
        to_f32(layout, bytes, &mut out);
        out[0]
    }

    #[test]
    fn extremes_of_each_width() {
        assert_eq!(one(Layout::U8, &[0]), -1.0);
        assert_eq!(one(Layout::U8, &[128]), 0.0);
        assert_eq!(one(Layout::U8, &[255]), 127.0 / 128.0);
        assert_eq!(one(Layout::I24, &[0, 0, 0x80]), -1.0);
        assert_eq!(
            one(Layout::I24, &[0xff, 0xff, 0x7f]),
            8_388_607.0 / 8_388_608.0
        );
        assert_eq!(one(Layout::I24, &[0xff, 0xff, 0xff]), -1.0 / 8_388_608.0);
        assert_eq!(one(Layout::I32, &[0, 0, 0, 0x80]), -1.0);
        // i32::MAX rounds to 2^31 in f32, as `i32::MAX as f32` does.
        assert_eq!(one(Layout::I32, &[0xff, 0xff, 0xff, 0x7f]), 1.0);
        assert_eq!(one(Layout::I32, &[1, 0, 0, 0]), SCALE_32);
    }

    #[test]
    fn twenty_four_in_four_ignores_the_top_byte() {
        for top in [0x00, 0x5a, 0xff] {
            assert_eq!(one(Layout::I24In4, &[0, 0, 0x80, top]), -1.0);
            assert_eq!(one(Layout::I24In4, &[1, 0, 0, top]), SCALE_24);
        }
    }

    #[test]
    fn layouts_match_hounds_decoder_table() {
        use hound::SampleFormat::{Float, Int};
        assert_eq!(Layout::from_hound(Int, 24, 4), Some(Layout::I24In4));
        assert_eq!(Layout::from_hound(Float, 32, 4), Some(Layout::F32));
        for (f, bits, bytes) in [
            (Int, 16, 4),
            (Int, 8, 2),
            (Int, 16, 3),
            (Float, 24, 4),
            (Int, 32, 3),
        ] {
            assert_eq!(
                Layout::from_hound(f, bits, bytes),
                None,
                "{bits} in {bytes}"
            );
        }
        for l in [
            Layout::U8,
            Layout::I16,
            Layout::I24,
            Layout::I24In4,
            Layout::I32,
            Layout::F32,
        ] {
            assert!((1..=4).contains(&l.container_bytes()));
        }
    }
}
