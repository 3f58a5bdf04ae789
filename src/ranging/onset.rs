//! Carrier energy per carrier period, at any sample rate: the detector of a
//! pulse start that the matched filter cannot see (a direct path nearly
//! cancelled by its inverted surface echo, ahead of a clean later path).
//!
//! A group is the `len` samples of one carrier period, `len = round(fs/f0)`
//! (at least 3): the same stretch of time at 40, 48 or 96 kHz. Its carrier
//! energy is the energy of the samples' projection on the plane of
//! `cos(ω i)`, `sin(ω i)` (ω = 2π f0/fs) with the group's mean removed from
//! both (so DC, and ship noise far below the carrier, do not count). The
//! plane does not depend on where the group starts (a shift rotates
//! `cos`/`sin` within it), so one basis serves every group.
//!
//! Statistics: in white noise of variance σ² the projection on a fixed
//! 2-dimensional subspace is σ²·χ²(2) (mean 2σ²), whatever `len` and fs,
//! so a threshold `ratio · 2σ²` has the same false-alarm probability per
//! group at every rate. A tone of amplitude A filling the group gives
//! ≈ `len·A²/2`. At fs = 4·f0 (`len` = 4, `cos` = 1,0,−1,0 with mean 0) the
//! energy is exactly `((x0 − x2)² + (x1 − x3)²)/2`: half the quadrature
//! group energy the earlier-onset search used before it was generalised,
//! whose noise mean was 4σ², so the same `ratio` means the same test.

/// Carrier-period groups at one sample rate (built once; `energy` does not
/// allocate).
#[derive(Clone, Debug)]
pub(crate) struct CarrierGroups {
    /// Samples per group (one carrier period, rounded, ≥ 3).
    len: usize,
    /// `cos(ω i)`, `sin(ω i)` minus their means over the group.
    c: Vec<f64>,
    s: Vec<f64>,
    /// Inverse Gram matrix of `(c, s)`: `[g00, g01, g11]`.
    ginv: [f64; 3],
}

/// Fewest samples per group: the group mean takes one degree of freedom,
/// the carrier's cos and sin two more.
const MIN_GROUP: usize = 3;

impl CarrierGroups {
    /// Groups of one period of `carrier_hz` at `fs` (any rate the waveform
    /// validates for: fs ≥ 2.5·f0, so `fs/f0` rounds to ≥ 3 samples).
    pub fn new(carrier_hz: f64, fs: f64) -> CarrierGroups {
        let len = ((fs / carrier_hz).round() as usize).max(MIN_GROUP);
        let omega = 2.0 * core::f64::consts::PI * carrier_hz / fs;
        let mut c: Vec<f64> = (0..len).map(|i| (omega * i as f64).cos()).collect();
        let mut s: Vec<f64> = (0..len).map(|i| (omega * i as f64).sin()).collect();
        for v in [&mut c, &mut s] {
            let mean = v.iter().sum::<f64>() / len as f64;
            v.iter_mut().for_each(|x| *x -= mean);
        }
        let cc: f64 = c.iter().map(|x| x * x).sum();
        let ss: f64 = s.iter().map(|x| x * x).sum();
        let cs: f64 = c.iter().zip(&s).map(|(a, b)| a * b).sum();
        let det = (cc * ss - cs * cs).max(1e-300);
        CarrierGroups {
            len,
            c,
            s,
            ginv: [ss / det, -cs / det, cc / det],
        }
    }

    /// Samples per group.
    pub fn len(&self) -> usize {
        self.len
    }

    /// Carrier energy of the group whose samples are `x(0) … x(len − 1)`
    /// (σ²·χ²(2) in white noise; ≈ `len·A²/2` for a tone of amplitude A);
    /// NaN if a sample is.
    pub fn energy(&self, x: impl Fn(usize) -> f32) -> f64 {
        let (mut a, mut b) = (0.0, 0.0);
        for i in 0..self.len {
            let y = x(i) as f64;
            a += y * self.c[i];
            b += y * self.s[i];
        }
        let [g00, g01, g11] = self.ginv;
        a * a * g00 + 2.0 * a * b * g01 + b * b * g11
    }

    /// The tone amplitude a group energy `e` implies (`e = len·A²/2`, exact
    /// when the group holds whole carrier periods, as at 40 kHz; within a
    /// few % at 48 and 96 kHz, whose groups hold 1.04 periods; a rough
    /// figure at rates where `fs/f0` is far from whole, e.g. 25 kHz). Used
    /// only as the impulse-masking floor (`DecideScratch::mask_impulses`).
    pub fn amplitude(&self, e: f64) -> f64 {
        (2.0 * e / self.len as f64).max(0.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// The derivation of `config::onset_threshold_db_for`: energy over the
    /// noise mean 2σ² is exponential per group, and groups on the fixed
    /// grid are independent, so noise crosses `t = ln(n/P)` somewhere in
    /// `n` groups with probability P. Checked at P = 0.05 (the default's
    /// 1e-4 would need 10⁶ lookbacks) over 4 000 lookbacks of 150 groups,
    /// at 40, 48 and 96 kHz: 200 expected, binomial sd 13.8.
    #[test]
    fn noise_crosses_the_lookback_threshold_with_the_stated_probability() {
        let (groups, lookbacks, p) = (150usize, 4000usize, 0.05);
        let t = (groups as f64 / p).ln();
        for fs in [40e3, 48e3, 96e3] {
            let g = CarrierGroups::new(10e3, fs);
            let mut rng = Rng::new(11);
            let mut x = vec![0f32; g.len()];
            let crossed = (0..lookbacks)
                .filter(|_| {
                    let mut any = false;
                    for _ in 0..groups {
                        x.iter_mut().for_each(|v| *v = rng.gaussian() as f32);
                        any |= g.energy(|i| x[i]) / 2.0 > t;
                    }
                    any
                })
                .count();
            let expected = lookbacks as f64 * (1.0 - (1.0 - p / groups as f64).powi(groups as i32));
            let sd = (expected * (1.0 - expected / lookbacks as f64)).sqrt();
            assert!(
                (crossed as f64 - expected).abs() < 4.0 * sd,
                "fs {fs}: {crossed} lookbacks crossed, {expected:.0} expected"
            );
        }
    }

    #[test]
    fn at_four_samples_per_period_it_is_half_the_quadrature_energy() {
        let g = CarrierGroups::new(10e3, 40e3);
        assert_eq!(g.len(), 4);
        let x = [0.3f32, -1.2, 0.7, 2.0];
        let quad = ((x[0] - x[2]) as f64).powi(2) + ((x[3] - x[1]) as f64).powi(2);
        assert!((g.energy(|i| x[i]) - quad / 2.0).abs() < 1e-9);
    }

    #[test]
    fn noise_mean_is_two_sigma2_and_a_tone_gives_len_a2_over_2_at_every_rate() {
        for fs in [25e3, 40e3, 48e3, 96e3, 192e3] {
            let g = CarrierGroups::new(10e3, fs);
            let mut rng = Rng::new(5);
            let n = 40_000;
            let mean = (0..n)
                .map(|_| {
                    let x: Vec<f32> = (0..g.len()).map(|_| rng.gaussian() as f32).collect();
                    g.energy(|i| x[i])
                })
                .sum::<f64>()
                / n as f64;
            // χ²(2) mean 2, standard error 2/√n = 0.01.
            assert!((mean - 2.0).abs() < 0.05, "fs {fs}: noise mean {mean}");
            // A tone plus an offset (DC does not count), at several phases.
            // `amplitude` assumes the group holds whole periods: checked
            // where fs/f0 is within 5 % of its rounding (40, 48, 96, 192
            // kHz); at 25 kHz three samples hold 1.2 periods.
            let w = 2.0 * core::f64::consts::PI * 10e3 / fs;
            let spp = fs / 10e3;
            if (spp / spp.round() - 1.0).abs() <= 0.05 {
                for phase in [0.0, 0.7, 2.0] {
                    let e = g.energy(|i| (5.0 + 2.0 * (w * i as f64 + phase).sin()) as f32);
                    let a = g.amplitude(e);
                    // Within 10 % of A = 2 (4 % of a period off whole).
                    assert!((a - 2.0).abs() < 0.2, "fs {fs}: amplitude {a}");
                }
            }
        }
    }
}
