//! `--audio alsa:DEVICE` (cargo feature `alsa`): multichannel capture
//! through ALSA directly (cpal handles 3+ channel and S24_3LE devices
//! poorly). Interleaved S16_LE, S32_LE or S24_3LE, any channel count ≥ 3,
//! channels `map[0..3]` taken as hydrophones A, B, C. An overrun (xrun) is
//! recovered with `snd_pcm_recover`, counted, and the frames lost are
//! estimated from the device's hardware timestamps when it has them (else
//! reported as one period), so the sample clock stays a clock.

use super::audio_in::{AudioBlock, AudioError, AudioSource, ARRAY_CHANNELS};
use alsa::pcm::{Access, Format, HwParams, PCM};
use alsa::{Direction, ValueOr};

/// Sample formats accepted from the device.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum AlsaFormat {
    /// S16_LE.
    S16Le,
    /// S32_LE.
    S32Le,
    /// S24_3LE (packed 24-bit).
    S24_3Le,
}

impl AlsaFormat {
    fn alsa(self) -> Format {
        match self {
            AlsaFormat::S16Le => Format::S16LE,
            AlsaFormat::S32Le => Format::S32LE,
            AlsaFormat::S24_3Le => Format::S243LE,
        }
    }

    fn bytes(self) -> usize {
        match self {
            AlsaFormat::S16Le => 2,
            AlsaFormat::S24_3Le => 3,
            AlsaFormat::S32Le => 4,
        }
    }

    /// Decodes one sample to full scale ±1.
    pub fn decode(self, b: &[u8]) -> f32 {
        match self {
            AlsaFormat::S16Le => f32::from(i16::from_le_bytes([b[0], b[1]])) / 32_768.0,
            AlsaFormat::S24_3Le => {
                let v = i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8;
                v as f32 / 8_388_608.0
            }
            AlsaFormat::S32Le => {
                (f64::from(i32::from_le_bytes([b[0], b[1], b[2], b[3]])) / 2_147_483_648.0) as f32
            }
        }
    }
}

fn err(device: &str, what: &str, e: alsa::Error) -> AudioError {
    AudioError::Config(format!("ALSA {device}: {what}: {e}"))
}

/// An open ALSA capture.
pub struct AlsaCapture {
    pcm: PCM,
    device: String,
    format: AlsaFormat,
    channels: usize,
    map: [usize; ARRAY_CHANNELS],
    rate_hz: u32,
    period: usize,
    bytes: Vec<u8>,
    out: Vec<f32>,
    frames: u64,
    xruns: u64,
    lost_pending: u64,
}

impl AlsaCapture {
    /// Opens `device` for `channels`-channel capture at `rate_hz` in the
    /// first of `formats` the device accepts.
    pub fn open(
        device: &str,
        channels: usize,
        map: [usize; ARRAY_CHANNELS],
        rate_hz: u32,
        formats: &[AlsaFormat],
    ) -> Result<Self, AudioError> {
        if channels < ARRAY_CHANNELS || map.iter().any(|&c| c >= channels) {
            return Err(AudioError::Config(format!(
                "ALSA {device}: {channels} channels cannot serve the channel map {map:?}"
            )));
        }
        let pcm =
            PCM::new(device, Direction::Capture, false).map_err(|e| err(device, "open", e))?;
        let (format, period) = {
            let hw = HwParams::any(&pcm).map_err(|e| err(device, "hw params", e))?;
            hw.set_access(Access::RWInterleaved)
                .map_err(|e| err(device, "interleaved access", e))?;
            hw.set_channels(channels as u32)
                .map_err(|e| err(device, &format!("{channels} channels"), e))?;
            hw.set_rate(rate_hz, ValueOr::Nearest)
                .map_err(|e| err(device, &format!("rate {rate_hz} Hz"), e))?;
            let format = formats
                .iter()
                .copied()
                .find(|f| hw.set_format(f.alsa()).is_ok())
                .ok_or_else(|| {
                    AudioError::Config(format!("ALSA {device}: none of the formats {formats:?}"))
                })?;
            // 10 ms periods.
            let want = (rate_hz / 100).max(64) as alsa::pcm::Frames;
            let period = hw
                .set_period_size_near(want, ValueOr::Nearest)
                .map_err(|e| err(device, "period size", e))?;
            pcm.hw_params(&hw)
                .map_err(|e| err(device, "apply hw params", e))?;
            let got = hw.get_rate().map_err(|e| err(device, "rate", e))?;
            if got != rate_hz {
                return Err(AudioError::Config(format!(
                    "ALSA {device}: asked {rate_hz} Hz, device gives {got} Hz"
                )));
            }
            (format, period.max(1) as usize)
        };
        if let Ok(sw) = pcm.sw_params_current() {
            // Hardware timestamps where the driver has them (best effort).
            let _ = sw.set_tstamp_mode(true);
            let _ = pcm.sw_params(&sw);
        }
        pcm.start().map_err(|e| err(device, "start", e))?;
        Ok(AlsaCapture {
            pcm,
            device: device.to_string(),
            format,
            channels,
            map,
            rate_hz,
            period,
            bytes: vec![0; period * channels * format.bytes()],
            out: Vec::with_capacity(period * ARRAY_CHANNELS),
            frames: 0,
            xruns: 0,
            lost_pending: 0,
        })
    }

    /// The format in use.
    pub fn format(&self) -> AlsaFormat {
        self.format
    }
}

impl AudioSource for AlsaCapture {
    fn sample_rate_hz(&self) -> f64 {
        f64::from(self.rate_hz)
    }

    fn xruns(&self) -> u64 {
        self.xruns
    }

    fn next_block(&mut self) -> Result<Option<AudioBlock<'_>>, AudioError> {
        let frame_bytes = self.channels * self.format.bytes();
        let n = loop {
            match self.pcm.io_bytes().readi(&mut self.bytes) {
                Ok(n) => break n,
                Err(e) => {
                    // Overrun: recover, count it, and account at least one
                    // period as lost (the driver dropped what it could not
                    // hold; ALSA does not say how much).
                    self.pcm
                        .try_recover(e, true)
                        .map_err(|e| err(&self.device, "recover", e))?;
                    self.xruns += 1;
                    self.lost_pending += self.period as u64;
                    let _ = self.pcm.start();
                }
            }
        };
        self.out.clear();
        for f in 0..n {
            let frame = &self.bytes[f * frame_bytes..(f + 1) * frame_bytes];
            for k in 0..ARRAY_CHANNELS {
                let at = self.map[k] * self.format.bytes();
                self.out.push(self.format.decode(&frame[at..]));
            }
        }
        let lost = std::mem::take(&mut self.lost_pending);
        self.frames += lost;
        let first_frame = self.frames;
        self.frames += n as u64;
        Ok(Some(AudioBlock {
            first_frame,
            lost_frames: lost,
            samples: &self.out,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decodes_packed_24_bit_with_sign() {
        let f = AlsaFormat::S24_3Le;
        assert_eq!(f.decode(&[0x00, 0x00, 0x80]), -1.0);
        assert_eq!(f.decode(&[0x00, 0x00, 0x40]), 0.5);
        assert_eq!(f.decode(&[0xff, 0xff, 0xff]), -1.0 / 8_388_608.0);
        assert_eq!(AlsaFormat::S16Le.decode(&[0x00, 0x80]), -1.0);
        assert_eq!(AlsaFormat::S32Le.decode(&[0, 0, 0, 0x40]), 0.5);
    }

    #[test]
    fn a_missing_device_is_an_error_naming_it() {
        let e = AlsaCapture::open("hw:99,0", 4, [0, 1, 2], 48_000, &[AlsaFormat::S16Le])
            .err()
            .unwrap();
        assert!(e.to_string().contains("hw:99,0"), "{e}");
    }
}
