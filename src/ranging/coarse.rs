//! The coarse, phase-invariant matched filter: the power of a complex
//! (analytic) correlation with the pulse, one value per coarse lag.
//!
//! * **Quadrature** (tone pulse, fs = 4·f0 up to a clock error, see
//!   [`QUAD_MAX_RATE_OFFSET`]): mixing by `e^{−jπn/2}`
//!   is multiplication by 1, −j, −1, j; summing each group of four mixed
//!   samples low-passes (nulls at multiples of fs/4, so the image at −2·f0
//!   vanishes) and decimates by 4. Baseband sample `q` is
//!   `b[q] = (x[4q] − x[4q+2]) + j(x[4q+3] − x[4q+1])`, and the output at
//!   lag `q` (pulse start at raw sample `4q`) is
//!   `|Σ_i b[q+i]·conj(h[i])|²` with `h` the template put through the same
//!   demodulator: `⌈N/4⌉` complex taps instead of `N` real ones, at a quarter
//!   of the rate.
//! * **Direct** (any rate ≥ 2.5 × the highest frequency, chirps): at every
//!   raw lag `n`, `(Σ_i x[n+i]·u_i)² + (Σ_i x[n+i]·v_i)²` with
//!   `u_i = value_at(i/fs, 0)`, `v_i = value_at(i/fs, π/2)`.
//!
//! Either way the output is only used to find candidates; the arrival itself
//! comes from the exact fit in [`super::fit`]. The loops are blocked by
//! eight outputs so that they compile to vector code.

use super::config::DetectorChoice;
use crate::waveform::{Modulation, Waveform};

/// Outputs computed together (register block).
const BLOCK: usize = 8;

/// Largest `|fs − 4·f0| / fs` at which the quadrature demodulator serves.
/// The template goes through the same demodulator, so a carrier slightly
/// off fs/4 stays exactly matched; what the offset costs is the image at
/// −2·f0, which the four-sample sum nulls only at exactly fs/2. The sum's
/// gain there is `|sin(4πf/fs) / (4·sin(πf/fs))| ≈ (π/2)·r` for
/// `r = |fs − 4·f0|/fs`; keeping the image 40 dB down (gain ≤ 0.01) gives
/// `r ≤ 0.02/π ≈ 6.4e-3`. Sound-card clocks are off by 10⁻⁴ at most (−87 ppm
/// reported), so a drifting recorder keeps the fast path.
const QUAD_MAX_RATE_OFFSET: f64 = 0.02 / core::f64::consts::PI;

/// SNR fraction the constant-tap shortcut may lose against the exact
/// template: 10⁻⁴ (0.0004 dB), far below what moves a detection. A
/// rectangular 1 ms tone at −87 ppm rotates its taps by 5.5 mrad in all,
/// which loses 2.5·10⁻⁶.
const FLAT_MAX_LOSS: f64 = 1e-4;

/// Largest magnitude of a baseband tap component, relative to the largest
/// tap, that is taken for a rounding remainder of zero and set to exactly
/// 0: 2⁻⁴⁰ ≈ 9·10⁻¹³. At fs = 4·f0 exactly, a tone's real components
/// `x(4i) − x(4i+2)` are `env·(sin 2πi − sin(2πi + π))`, zero but for the
/// f64 rounding of the phase `2π·f0·t` (about 2⁻⁵³ × the phase, below 2⁻⁴⁴
/// for any support under 100 ms). The filter sums in f32, whose rounding
/// of one tap is 2⁻²⁴: a component 2¹⁶ times smaller moves no output by a
/// measurable amount, and a template with one component exactly zero is
/// correlated with half the multiplications ([`Axis`]).
const ZERO_TAP_REL: f64 = 1.0 / (1u64 << 40) as f64;

/// Which baseband component of the template is exactly zero.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Axis {
    /// Neither: four real products per complex tap.
    Both,
    /// Every `h_re` is 0 (a tone at fs = 4·f0 with the sine phase of
    /// `Waveform::value_at(t, 0)`): `Σ b·conj(h) = Σ b_im·h_im − j·Σ b_re·h_im`.
    Imag,
    /// Every `h_im` is 0: `Σ b·conj(h) = Σ b_re·h_re + j·Σ b_im·h_re`.
    Real,
}

/// The coarse detector of one stream configuration.
#[derive(Clone, Debug)]
pub(crate) enum Coarse {
    /// fs = 4·f0 quadrature demodulation, decimation by 4.
    Quadrature {
        /// Template taps at baseband (real, imaginary).
        h_re: Vec<f32>,
        h_im: Vec<f32>,
        /// All taps equal (a rectangular tone whose length is a whole number
        /// of carrier periods): the correlation is a complex boxcar sum.
        constant: Option<(f32, f32)>,
        /// The component of every tap that is exactly zero, if any.
        axis: Axis,
    },
    /// Full-rate complex correlation.
    Direct {
        /// `value_at(i/fs, 0)` and `value_at(i/fs, π/2)`.
        u: Vec<f32>,
        v: Vec<f32>,
    },
}

impl Coarse {
    pub fn new(wf: &Waveform, fs: f64, choice: DetectorChoice) -> Coarse {
        let n = (wf.support_s() * fs).ceil().max(1.0) as usize;
        let quad = choice == DetectorChoice::Auto
            && matches!(wf.modulation, Modulation::Tone)
            && (fs - 4.0 * wf.carrier_hz).abs() <= QUAD_MAX_RATE_OFFSET * fs;
        if quad {
            let l = n.div_ceil(4);
            let mut h_re = vec![0.0f32; l];
            let mut h_im = vec![0.0f32; l];
            for (i, (re, im)) in h_re.iter_mut().zip(h_im.iter_mut()).enumerate() {
                let x = |m: usize| wf.value_at((4 * i + m) as f64 / fs, 0.0);
                *re = (x(0) - x(2)) as f32;
                *im = (x(3) - x(1)) as f32;
            }
            // Taps equal but for a slow rotation (a rectangular tone at a
            // rate a clock error puts slightly off 4·f0) or rounding: use
            // their mean when it keeps all but `FLAT_MAX_LOSS` of the
            // matched filter's output SNR.
            let (mr, mi) = (
                h_re.iter().map(|&x| f64::from(x)).sum::<f64>() / l as f64,
                h_im.iter().map(|&x| f64::from(x)).sum::<f64>() / l as f64,
            );
            let energy: f64 = h_re
                .iter()
                .zip(&h_im)
                .map(|(&r, &i)| f64::from(r).powi(2) + f64::from(i).powi(2))
                .sum();
            // |⟨h, m⟩|² / (|h|²·|m|²) with m the constant tap: the fraction
            // of the SNR the mean template keeps.
            let kept = (l as f64) * (mr * mr + mi * mi) / energy.max(f64::MIN_POSITIVE);
            let flat = energy > 0.0 && 1.0 - kept <= FLAT_MAX_LOSS;
            let constant = flat.then_some((mr as f32, mi as f32));
            // Rounding remainders of zero components become exact zeros.
            let peak = h_re
                .iter()
                .zip(&h_im)
                .map(|(&r, &i)| f64::from(r).hypot(f64::from(i)))
                .fold(0.0f64, f64::max);
            let negligible =
                |h: &[f32]| h.iter().all(|&x| f64::from(x).abs() <= ZERO_TAP_REL * peak);
            let axis = if peak == 0.0 {
                Axis::Both
            } else if negligible(&h_re) {
                h_re.fill(0.0);
                Axis::Imag
            } else if negligible(&h_im) {
                h_im.fill(0.0);
                Axis::Real
            } else {
                Axis::Both
            };
            Coarse::Quadrature {
                h_re,
                h_im,
                constant,
                axis,
            }
        } else {
            let u = (0..n)
                .map(|i| wf.value_at(i as f64 / fs, 0.0) as f32)
                .collect();
            let v = (0..n)
                .map(|i| wf.value_at(i as f64 / fs, core::f64::consts::FRAC_PI_2) as f32)
                .collect();
            Coarse::Direct { u, v }
        }
    }

    /// Raw samples between two coarse lags.
    pub fn step(&self) -> usize {
        match self {
            Coarse::Quadrature { .. } => 4,
            Coarse::Direct { .. } => 1,
        }
    }

    /// The intensity correlation of two adjacent outputs under white noise,
    /// `ρ = |r|²` with `r = Σᵢ h[i+1]·conj(h[i]) / Σᵢ |h[i]|²` the complex
    /// correlation of the filter's taps `h` one lag apart (the baseband taps
    /// as the filter uses them, constant or not; the direct filter's
    /// `u + jv`, whose output is circular but for the tiny `Σ w²` of a tone
    /// many periods long). For circular complex Gaussian outputs of unit
    /// power, two adjacent powers are then a bivariate exponential with
    /// correlation `ρ` (the track gate's threshold, `gate::JointTail`).
    /// 0 for a single tap.
    pub fn adjacent_lag_correlation(&self) -> f64 {
        let taps: Vec<(f64, f64)> = match self {
            Coarse::Quadrature {
                h_re,
                h_im,
                constant,
                ..
            } => match constant {
                Some((cr, ci)) => vec![(*cr as f64, *ci as f64); h_re.len()],
                None => h_re
                    .iter()
                    .zip(h_im)
                    .map(|(&r, &i)| (r as f64, i as f64))
                    .collect(),
            },
            Coarse::Direct { u, v } => u
                .iter()
                .zip(v)
                .map(|(&r, &i)| (r as f64, i as f64))
                .collect(),
        };
        let energy: f64 = taps.iter().map(|(r, i)| r * r + i * i).sum();
        if energy.is_nan() || energy <= 0.0 {
            return 0.0;
        }
        let (mut re, mut im) = (0.0, 0.0);
        for w in taps.windows(2) {
            let ((ar, ai), (br, bi)) = (w[0], w[1]);
            // h[i+1]·conj(h[i])
            re += br * ar + bi * ai;
            im += bi * ar - br * ai;
        }
        ((re * re + im * im) / (energy * energy)).min(1.0)
    }

    /// Raw samples one output reads, starting at its lag.
    pub fn span(&self) -> usize {
        match self {
            Coarse::Quadrature { h_re, .. } => 4 * h_re.len(),
            Coarse::Direct { u, .. } => u.len(),
        }
    }

    /// Baseband scratch length needed for `outputs` outputs.
    pub fn scratch_len(&self, outputs: usize) -> usize {
        match self {
            // Baseband (then block sums in place) + an accumulator.
            Coarse::Quadrature { h_re, .. } => 2 * (outputs + h_re.len() + BLOCK),
            Coarse::Direct { .. } => 0,
        }
    }

    /// Computes `out.len()` outputs; `raw` starts at the first output's lag
    /// and holds at least `(out.len() − 1)·step + span` samples.
    pub fn compute(&self, raw: &[f32], out: &mut [f32], sre: &mut [f32], sim: &mut [f32]) {
        let count = out.len();
        if count == 0 {
            return;
        }
        match self {
            Coarse::Quadrature {
                h_re,
                h_im,
                constant,
                axis,
            } => {
                let l = h_re.len();
                let nb = count + l - 1;
                {
                    let (sre, sim) = (&mut sre[..nb], &mut sim[..nb]);
                    for ((g, re), im) in raw[..4 * nb]
                        .chunks_exact(4)
                        .zip(sre.iter_mut())
                        .zip(sim.iter_mut())
                    {
                        *re = g[0] - g[2];
                        *im = g[3] - g[1];
                    }
                }
                if let Some((hr, hi)) = *constant {
                    // |Σ b·conj(h)|² = |h|²·|Σ_{i<L} b[q+i]|². The L-term
                    // sums are built from power-of-two block sums (one
                    // vectorised pass per level), in an order fixed by L
                    // alone: every output is the same expression of its own
                    // inputs, whatever the block boundaries.
                    let g2 = hr * hr + hi * hi;
                    let half = sre.len() / 2;
                    let (pr, rest_r) = sre.split_at_mut(half);
                    let (pi, rest_i) = sim.split_at_mut(half);
                    let (ar, ai) = (&mut rest_r[..count], &mut rest_i[..count]);
                    ar.fill(0.0);
                    ai.fill(0.0);
                    let (mut w, mut offset) = (1usize, 0usize);
                    while w <= l {
                        if l & w != 0 {
                            for (a, &p) in ar.iter_mut().zip(&pr[offset..offset + count]) {
                                *a += p;
                            }
                            for (a, &p) in ai.iter_mut().zip(&pi[offset..offset + count]) {
                                *a += p;
                            }
                            offset += w;
                        }
                        if 2 * w <= l {
                            let m = nb + 1 - 2 * w;
                            for j in 0..m {
                                pr[j] += pr[j + w];
                                pi[j] += pi[j + w];
                            }
                        }
                        w *= 2;
                    }
                    for ((o, &r), &i) in out.iter_mut().zip(ar.iter()).zip(ai.iter()) {
                        *o = g2 * (r * r + i * i);
                    }
                    return;
                }
                let (sre, sim) = (&sre[..nb], &sim[..nb]);
                match axis {
                    Axis::Both => correlate_both(sre, sim, h_re, h_im, out),
                    // Negated imaginary part: the same power.
                    Axis::Imag => correlate_one(sim, sre, h_im, out),
                    Axis::Real => correlate_one(sre, sim, h_re, out),
                }
            }
            Coarse::Direct { u, v } => {
                let l = u.len();
                let mut q = 0;
                while q + BLOCK <= count {
                    let mut au = [0.0f32; BLOCK];
                    let mut av = [0.0f32; BLOCK];
                    for i in 0..l {
                        let (hu, hv) = (u[i], v[i]);
                        let x = &raw[q + i..q + i + BLOCK];
                        for k in 0..BLOCK {
                            au[k] += x[k] * hu;
                            av[k] += x[k] * hv;
                        }
                    }
                    for k in 0..BLOCK {
                        out[q + k] = au[k] * au[k] + av[k] * av[k];
                    }
                    q += BLOCK;
                }
                while q < count {
                    let (mut au, mut av) = (0.0f32, 0.0f32);
                    for i in 0..l {
                        au += raw[q + i] * u[i];
                        av += raw[q + i] * v[i];
                    }
                    out[q] = au * au + av * av;
                    q += 1;
                }
            }
        }
    }

    /// The same outputs by the textbook definition, in f64, one at a time:
    /// the oracle the blocked loops are tested against. `raw[0]` is at
    /// absolute sample `raw_base`; lag `q` starts at raw sample `q·step`.
    pub fn naive(&self, raw: &[f32], raw_base: i64, q: i64) -> f64 {
        let at = |n: i64| -> f64 {
            let i = n - raw_base;
            if i >= 0 && (i as usize) < raw.len() {
                raw[i as usize] as f64
            } else {
                0.0
            }
        };
        match self {
            Coarse::Quadrature { h_re, h_im, .. } => {
                // Σ_n x[4q + n]·e^{−jπ(4q+n)/2}·conj(h[n/4]).
                let (mut re, mut im) = (0.0f64, 0.0f64);
                for n in 0..4 * h_re.len() as i64 {
                    let x = at(4 * q + n);
                    let (mr, mi) = match n % 4 {
                        0 => (1.0, 0.0),
                        1 => (0.0, -1.0),
                        2 => (-1.0, 0.0),
                        _ => (0.0, 1.0),
                    };
                    let (hr, hi) = (
                        h_re[(n / 4) as usize] as f64,
                        -(h_im[(n / 4) as usize] as f64),
                    );
                    let (zr, zi) = (x * mr, x * mi);
                    re += zr * hr - zi * hi;
                    im += zr * hi + zi * hr;
                }
                re * re + im * im
            }
            Coarse::Direct { u, v } => {
                let (mut a, mut b) = (0.0f64, 0.0f64);
                for i in 0..u.len() {
                    let x = at(q + i as i64);
                    a += x * u[i] as f64;
                    b += x * v[i] as f64;
                }
                a * a + b * b
            }
        }
    }
}

/// `out[q] = |Σ_i b[q+i]·conj(h[i])|²` with `b = bre + j·bim`, four real
/// products per tap, blocked by `BLOCK` outputs.
fn correlate_both(bre: &[f32], bim: &[f32], h_re: &[f32], h_im: &[f32], out: &mut [f32]) {
    let (count, l) = (out.len(), h_re.len());
    let mut q = 0;
    while q + BLOCK <= count {
        let mut ar = [0.0f32; BLOCK];
        let mut ai = [0.0f32; BLOCK];
        for i in 0..l {
            let (hr, hi) = (h_re[i], h_im[i]);
            let br = &bre[q + i..q + i + BLOCK];
            let bi = &bim[q + i..q + i + BLOCK];
            for k in 0..BLOCK {
                ar[k] += br[k] * hr + bi[k] * hi;
                ai[k] += bi[k] * hr - br[k] * hi;
            }
        }
        power(&mut out[q..q + BLOCK], &ar, &ai);
        q += BLOCK;
    }
    while q < count {
        let (mut ar, mut ai) = (0.0f32, 0.0f32);
        for i in 0..l {
            ar += bre[q + i] * h_re[i] + bim[q + i] * h_im[i];
            ai += bim[q + i] * h_re[i] - bre[q + i] * h_im[i];
        }
        out[q] = ar * ar + ai * ai;
        q += 1;
    }
}

/// `o[k] = ar[k]² + ai[k]²` for one block, in two passes (the same
/// rounding): written as one, the compiler pairs each `ar[k]` with its
/// `ai[k]` in a vector and gathers the samples lane by lane.
#[inline(always)]
fn power(o: &mut [f32], ar: &[f32; BLOCK], ai: &[f32; BLOCK]) {
    for k in 0..BLOCK {
        o[k] = ar[k] * ar[k];
    }
    for k in 0..BLOCK {
        o[k] += ai[k] * ai[k];
    }
}

/// `out[q] = (Σ_i p[q+i]·h[i])² + (Σ_i s[q+i]·h[i])²`: [`correlate_both`]
/// for a template with one component exactly zero, the other `h`
/// ([`Axis`]; `p` the samples it pairs with in the real part, `s` the
/// others). Bit for bit the same outputs as `correlate_both` on that
/// template: each zero product is ±0, which leaves a non-zero sum
/// unchanged (and a zero sum zero up to its sign, which squaring drops);
/// a negated product's sum is the negated sum (rounding is symmetric), and
/// squaring drops the sign.
fn correlate_one(p: &[f32], s: &[f32], h: &[f32], out: &mut [f32]) {
    let (count, l) = (out.len(), h.len());
    let mut q = 0;
    while q + BLOCK <= count {
        let mut ar = [0.0f32; BLOCK];
        let mut ai = [0.0f32; BLOCK];
        for (i, &hk) in h.iter().enumerate() {
            let (bp, bs) = (&p[q + i..q + i + BLOCK], &s[q + i..q + i + BLOCK]);
            for k in 0..BLOCK {
                ar[k] += bp[k] * hk;
                ai[k] += bs[k] * hk;
            }
        }
        power(&mut out[q..q + BLOCK], &ar, &ai);
        q += BLOCK;
    }
    while q < count {
        let (mut ar, mut ai) = (0.0f32, 0.0f32);
        for i in 0..l {
            ar += p[q + i] * h[i];
            ai += s[q + i] * h[i];
        }
        out[q] = ar * ar + ai * ai;
        q += 1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn blocked_matches_naive_both_paths() {
        let mut rng = Rng::new(5);
        let raw: Vec<f32> = (0..600).map(|_| rng.gaussian() as f32).collect();
        for (wf, fs, choice) in [
            (Waveform::default(), 40_000.0, DetectorChoice::Auto),
            (Waveform::default(), 40_000.0, DetectorChoice::Direct),
            (
                Waveform::default().with_ramps(1e-4),
                48_000.0,
                DetectorChoice::Auto,
            ),
        ] {
            let c = Coarse::new(&wf, fs, choice);
            let s = c.step();
            let count = (raw.len() - c.span()) / s - 3;
            let mut out = vec![0.0f32; count];
            let mut a = vec![7.0f32; c.scratch_len(count)];
            let mut b = vec![-3.0f32; c.scratch_len(count)];
            c.compute(&raw, &mut out, &mut a, &mut b);
            for (q, &o) in out.iter().enumerate() {
                let n = c.naive(&raw, 0, q as i64);
                assert!((o as f64 - n).abs() <= 1e-4 * n.max(1.0), "{q}: {o} vs {n}");
            }
        }
    }

    #[test]
    fn one_axis_templates_are_the_general_loop_bit_for_bit() {
        use crate::waveform::Envelope;
        let mut rng = Rng::new(17);
        let raw: Vec<f32> = (0..2400).map(|_| (0.3 * rng.gaussian()) as f32).collect();
        let resonator = Waveform {
            envelope: Envelope::Resonator { q: 3.6 },
            ..Waveform::default()
        };
        for wf in [
            Waveform::default().with_ramps(1e-4),
            Waveform::default().with_ramps(5e-5),
            resonator,
            Waveform::default(),
        ] {
            let c = Coarse::new(&wf, 40_000.0, DetectorChoice::Auto);
            let Coarse::Quadrature {
                h_re, h_im, axis, ..
            } = &c
            else {
                panic!("{wf:?}: not the quadrature path");
            };
            // A tone at exactly 4·f0 has real taps only from rounding.
            assert_eq!(*axis, Axis::Imag, "{wf:?}");
            assert!(h_re.iter().all(|&x| x == 0.0));
            assert!(h_im.iter().any(|&x| x != 0.0));
            // Odd counts exercise the unblocked tail too.
            for count in [1, 7, 8, 93, (raw.len() - c.span()) / 4] {
                let mut out = vec![0.0f32; count];
                let mut a = vec![7.0f32; c.scratch_len(count)];
                let mut b = vec![-3.0f32; c.scratch_len(count)];
                c.compute(&raw, &mut out, &mut a, &mut b);
                let nb = count + h_re.len() - 1;
                let bre: Vec<f32> = raw[..4 * nb].chunks_exact(4).map(|g| g[0] - g[2]).collect();
                let bim: Vec<f32> = raw[..4 * nb].chunks_exact(4).map(|g| g[3] - g[1]).collect();
                let mut general = vec![0.0f32; count];
                correlate_both(&bre, &bim, h_re, h_im, &mut general);
                if let Coarse::Quadrature { constant: None, .. } = &c {
                    for (q, (o, g)) in out.iter().zip(&general).enumerate() {
                        assert_eq!(o.to_bits(), g.to_bits(), "{wf:?} count {count} lag {q}");
                    }
                }
                for (q, &o) in out.iter().enumerate() {
                    let n = c.naive(&raw, 0, q as i64);
                    assert!((o as f64 - n).abs() <= 1e-4 * n.max(1.0), "{q}: {o} vs {n}");
                }
            }
        }
        // Off 4·f0 (a clock error) both components are real.
        let c = Coarse::new(
            &Waveform::default().with_ramps(1e-4),
            40_000.0 * (1.0 - 87e-6),
            DetectorChoice::Auto,
        );
        assert!(matches!(
            c,
            Coarse::Quadrature {
                axis: Axis::Both,
                ..
            }
        ));
    }

    #[test]
    fn a_drifting_clock_keeps_the_quadrature_path() {
        // A sound card 87 ppm slow: fs is 4·f0·(1 − 87e-6), not 4·f0.
        let fs = 40_000.0 * (1.0 - 87e-6);
        for wf in [Waveform::default(), Waveform::default().with_ramps(5e-5)] {
            let c = Coarse::new(&wf, fs, DetectorChoice::Auto);
            assert_eq!(c.step(), 4, "{wf:?}");
            let mut rng = Rng::new(11);
            for trial in 0..6 {
                let delay = 83.0 + 0.37 * trial as f64;
                let phi = rng.uniform() * core::f64::consts::TAU;
                let raw: Vec<f32> = (0..400)
                    .map(|n| {
                        (wf.value_at((n as f64 - delay) / fs, phi) + 0.01 * rng.gaussian()) as f32
                    })
                    .collect();
                let count = (raw.len() - c.span()) / 4 - 2;
                let mut out = vec![0.0f32; count];
                let mut a = vec![0.0f32; c.scratch_len(count)];
                let mut b = a.clone();
                c.compute(&raw, &mut out, &mut a, &mut b);
                let peak = (0..count)
                    .max_by(|&i, &j| out[i].total_cmp(&out[j]))
                    .unwrap();
                // The peak is the group holding the pulse start, and the
                // shortcut's output is within its stated SNR loss of the
                // exact template's.
                assert!((4 * peak) as f64 <= delay + 4.0 && delay <= (4 * peak + 4) as f64 + 4.0);
                let exact = c.naive(&raw, 0, peak as i64);
                assert!((f64::from(out[peak]) - exact).abs() <= 2.0 * FLAT_MAX_LOSS.sqrt() * exact);
            }
        }
        // Far off 4·f0 the direct path serves.
        let c = Coarse::new(&Waveform::default(), 41_000.0, DetectorChoice::Auto);
        assert_eq!(c.step(), 1);
    }

    #[test]
    fn quadrature_is_phase_invariant_on_aligned_pulse() {
        let wf = Waveform::default();
        let c = Coarse::new(&wf, 40_000.0, DetectorChoice::Auto);
        assert_eq!(c.step(), 4);
        let mut peaks = vec![];
        for k in 0..8 {
            let phi = k as f64 * 0.7;
            let raw: Vec<f32> = (0..200)
                .map(|n| wf.value_at((n as f64 - 40.0) / 40_000.0, phi) as f32)
                .collect();
            let mut out = vec![0.0f32; 20];
            let mut a = vec![0.0; c.scratch_len(20)];
            let mut b = a.clone();
            c.compute(&raw, &mut out, &mut a, &mut b);
            peaks.push(out[10]);
            assert!(out.iter().all(|&o| o <= out[10] * 1.0001));
        }
        let (lo, hi) = peaks
            .iter()
            .fold((f32::MAX, 0.0f32), |(l, h), &p| (l.min(p), h.max(p)));
        assert!(hi / lo < 1.0001, "{lo} {hi}");
    }
}
