//! The low-level renderer: adds pulses with exact fractional delays into
//! caller-owned block buffers.
//!
//! A block covers the sample indices `[n0, n0 + len)` of a stream whose sample
//! `n` is at `t_n = n / fs` on the synchronized clock. A [`Path`] is one copy
//! of a pulse at one hydrophone; its contribution to sample `n` is
//!
//! ```text
//! x[n] += amplitude · coefficient · w.value_at((t_n − arrival_s) · time_scale, phase_rad)
//! ```
//!
//! evaluated at the exact sample time — no rounding of the delay to a sample,
//! no interpolation filter — so the arrival of the rendered pulse is exactly
//! `arrival_s` and the ground truth is exact by construction. Rendering is a
//! pure function of the sample index, so the result does not depend on how a
//! stream is cut into blocks. Nothing here allocates.

use crate::waveform::Waveform;

/// One copy of a pulse arriving at one hydrophone.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Path {
    /// Time the START of this copy reaches the hydrophone, s on the
    /// synchronized clock.
    pub arrival_s: f64,
    /// Peak amplitude of the copy, full-scale units (≥ 0; 1/r spreading is
    /// already applied by the caller).
    pub amplitude: f64,
    /// Product of the reflection coefficients along the path: +1 for the
    /// direct path, −1 for the surface image (a pressure-release surface
    /// inverts the pulse), the bottom's coefficient for the bottom image.
    /// Its sign is the sign of the copy.
    pub coefficient: f64,
    /// Carrier phase of the emitted pulse, rad (the `phase_rad` argument of
    /// [`Waveform::value_at`]).
    pub phase_rad: f64,
    /// Doppler time compression: the received copy is the emitted pulse
    /// evaluated at `(t − arrival_s)·time_scale` (1 for fixed endpoints;
    /// `> 1` when the path shortens during the pulse).
    pub time_scale: f64,
}

impl Path {
    /// A direct (coefficient +1), Doppler-free copy.
    pub fn direct(arrival_s: f64, amplitude: f64, phase_rad: f64) -> Self {
        Path {
            arrival_s,
            amplitude,
            coefficient: 1.0,
            phase_rad,
            time_scale: 1.0,
        }
    }

    /// Signed gain `amplitude · coefficient`.
    pub fn gain(&self) -> f64 {
        self.amplitude * self.coefficient
    }

    /// Time the copy ends at the hydrophone, s.
    pub fn end_s(&self, waveform: &Waveform) -> f64 {
        self.arrival_s + waveform.support_s() / self.time_scale
    }

    /// Whether every field is finite and the time scale positive (a path
    /// that is not would render nothing).
    pub fn is_renderable(&self) -> bool {
        self.arrival_s.is_finite()
            && self.amplitude.is_finite()
            && self.coefficient.is_finite()
            && self.phase_rad.is_finite()
            && self.time_scale.is_finite()
            && self.time_scale > 0.0
    }
}

/// The sample indices `[first, last)` whose times fall inside `[start_s,
/// end_s)` (with one sample of margin on each side, harmless because the
/// rendered functions are zero outside their support), clipped to the block
/// `[n0, n0 + len)`, as offsets into the block. `None` when they do not meet.
pub fn block_span(
    start_s: f64,
    end_s: f64,
    sample_rate_hz: f64,
    n0: u64,
    len: usize,
) -> Option<(usize, usize)> {
    if !(start_s.is_finite() && end_s.is_finite() && end_s >= start_s) || len == 0 {
        return None;
    }
    let first_n = (start_s * sample_rate_hz).floor() - 1.0;
    let last_n = (end_s * sample_rate_hz).ceil() + 1.0;
    let block_start = n0 as f64;
    let block_end = block_start + len as f64;
    if last_n < block_start || first_n >= block_end {
        return None;
    }
    let lo = (first_n - block_start).max(0.0) as usize;
    let hi = ((last_n + 1.0 - block_start).min(len as f64)) as usize;
    (lo < hi).then_some((lo, hi))
}

/// Adds one path of `waveform` into `out`, which holds samples
/// `[n0, n0 + out.len())` of a stream at `sample_rate_hz`. Only the samples
/// the pulse covers are touched; a path that is not renderable adds nothing.
pub fn add_path(out: &mut [f32], n0: u64, sample_rate_hz: f64, waveform: &Waveform, path: &Path) {
    if !path.is_renderable() || sample_rate_hz.is_nan() || sample_rate_hz <= 0.0 {
        return;
    }
    let Some((lo, hi)) = block_span(
        path.arrival_s,
        path.end_s(waveform),
        sample_rate_hz,
        n0,
        out.len(),
    ) else {
        return;
    };
    let gain = path.gain();
    let dt = 1.0 / sample_rate_hz;
    for (i, x) in out[lo..hi].iter_mut().enumerate() {
        let n = n0.saturating_add((lo + i) as u64);
        let t_s = n as f64 * dt;
        let local_s = (t_s - path.arrival_s) * path.time_scale;
        *x += (gain * waveform.value_at(local_s, path.phase_rad)) as f32;
    }
}

/// Adds every path in `paths` (see [`add_path`]).
pub fn add_paths(
    out: &mut [f32],
    n0: u64,
    sample_rate_hz: f64,
    waveform: &Waveform,
    paths: &[Path],
) {
    for p in paths {
        add_path(out, n0, sample_rate_hz, waveform, p);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_sample_values() {
        let w = Waveform::default();
        let fs = 40_000.0;
        let p = Path::direct(0.010_003_7, 0.5, 0.3);
        let mut out = vec![0f32; 2000];
        add_path(&mut out, 0, fs, &w, &p);
        for (n, &x) in out.iter().enumerate() {
            let t = n as f64 / fs;
            let want = 0.5 * w.value_at(t - p.arrival_s, 0.3);
            assert!((x as f64 - want).abs() < 1e-7, "n {n}: {x} vs {want}");
        }
        // 40 samples of pulse, starting at the first sample after the arrival.
        let nonzero: Vec<usize> = (0..out.len()).filter(|&n| out[n] != 0.0).collect();
        assert_eq!(nonzero.first(), Some(&401));
        assert_eq!(nonzero.len(), 40);
    }

    #[test]
    fn blocks_do_not_matter() {
        let w = Waveform::default().with_ramps(100e-6);
        let fs = 40_000.0;
        let paths = [
            Path::direct(0.001_234_567, 0.7, 1.0),
            Path {
                coefficient: -1.0,
                time_scale: 1.001,
                ..Path::direct(0.001_634_567, 0.6, 1.0)
            },
        ];
        let mut whole = vec![0f32; 300];
        add_paths(&mut whole, 0, fs, &w, &paths);
        for block in [1usize, 7, 64, 299] {
            let mut pieces = vec![0f32; 300];
            let mut n0 = 0;
            while n0 < 300 {
                let len = block.min(300 - n0);
                add_paths(&mut pieces[n0..n0 + len], n0 as u64, fs, &w, &paths);
                n0 += len;
            }
            assert_eq!(whole, pieces, "block {block}");
        }
    }

    #[test]
    fn garbage_paths_render_nothing() {
        let w = Waveform::default();
        let mut out = vec![0f32; 100];
        for p in [
            Path::direct(f64::NAN, 1.0, 0.0),
            Path::direct(0.0, f64::INFINITY, 0.0),
            Path {
                time_scale: 0.0,
                ..Path::direct(0.0, 1.0, 0.0)
            },
            Path::direct(1e300, 1.0, 0.0),
            Path::direct(-1e300, 1.0, 0.0),
        ] {
            add_path(&mut out, 0, 40_000.0, &w, &p);
        }
        add_path(
            &mut out,
            u64::MAX - 10,
            40_000.0,
            &w,
            &Path::direct(0.0, 1.0, 0.0),
        );
        assert!(out.iter().all(|&x| x == 0.0));
        assert_eq!(block_span(0.0, 1.0, 40_000.0, 0, 0), None);
    }
}
