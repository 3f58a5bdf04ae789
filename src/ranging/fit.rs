//! The exact fractional-delay pulse model and its least-squares fit.
//!
//! A received path is modelled sample by sample from [`Waveform`] itself,
//! with no interpolation: at absolute sample `n` (time `n/fs`) a path that
//! starts at the fractional sample position `τ` contributes
//!
//! ```text
//! a·u_n(τ) + b·v_n(τ),  u_n = env(x)·sin θ(x),  v_n = env(x)·cos θ(x),  x = (n − τ)/fs
//! ```
//!
//! i.e. `A·value_at(x, φ)` with `a = A cos φ`, `b = A sin φ` (the unknown
//! amplitude and carrier phase enter linearly). For a given set of delays the
//! amplitudes (and an optional low-frequency nuisance that absorbs ship
//! noise) are solved exactly by linear least squares; the delays are
//! found by a one-dimensional search on the residual. This replaces the
//! parabolic interpolation of the envelope peak, which at fs = 4·f0 carries a
//! carrier-phase-dependent bias of about 1 cm even without noise.
//!
//! For a tone, `θ(x) = ω·x`, so `u, v` span the same plane as
//! `env(x)·sin(ω m), env(x)·cos(ω m)` with `m` the index inside the fit
//! region: the sines are tabulated once per region and each delay evaluation
//! costs only envelope values. A rectangular tone's residual is piecewise
//! constant in `τ` (it changes only when a sample crosses a pulse edge): the
//! fit then returns the middle of the best interval, the unbiased choice.
//!
//! The nuisance (degree-7 Legendre polynomials over the region) is the same
//! for every trial delay of a region: its block of the normal equations is
//! factored once per region ([`NuisanceGram`]) and each trial solves only its
//! 2 or 4 path unknowns on the Schur complement; the two-path grid does the
//! same per pair of starts ([`GridNuisance`]). The delay search is a grid
//! spaced at most a quarter sample, then Brent's method where the residual is
//! smooth (raised-cosine edges) and a golden section where it has kinks (a
//! resonator's linear rise, a rectangular chirp), stopped once its bracket
//! is below a twentieth of the delay's own CRB ([`search_width`]).

// Small dense linear algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use crate::waveform::{Envelope, Modulation, Waveform, RESONATOR_TAIL_TIME_CONSTANTS};
use core::cell::OnceCell;
use core::f64::consts::PI;

/// Terms of the low-frequency nuisance (Legendre polynomials of degree
/// 0–7 over the fit region): they absorb ship noise (machinery tonals up to
/// ≈ 2 kHz, cavitation below a few hundred Hz), which is nearly orthogonal
/// to the pulse.
pub(crate) const TREND_TERMS: usize = 8;
/// Most paths of one fit: a direct path and up to two overlapping echoes
/// (a surface echo a few samples behind it and a bottom echo inside or
/// just after the pulse).
pub(crate) const MAX_PATHS: usize = 3;
/// Path columns of one fit: `MAX_PATHS` × (sin, cos).
pub(crate) const PATH_COLS: usize = 2 * MAX_PATHS;
/// Most basis functions of one fit: `MAX_PATHS` paths × (sin, cos) + the
/// nuisance.
pub(crate) const MAX_BASIS: usize = PATH_COLS + TREND_TERMS;
/// Basis functions of the two-path fit (two paths × (sin, cos) + the
/// nuisance): the fewest weighted samples a region needs, beyond them, to
/// leave the two-path grid a residual.
pub(crate) const TWO_PATH_BASIS: usize = 4 + TREND_TERMS;

/// The nuisance basis at index `m` of a region of `len` samples: Legendre
/// polynomials by their three-term recurrence.
#[inline]
pub(crate) fn trend(m: usize, len: usize) -> [f64; TREND_TERMS] {
    let x = 2.0 * (m as f64 + 0.5) / len.max(1) as f64 - 1.0;
    let mut p = [0.0; TREND_TERMS];
    p[0] = 1.0;
    if TREND_TERMS > 1 {
        p[1] = x;
    }
    for n in 1..TREND_TERMS - 1 {
        let nf = n as f64;
        p[n + 1] = ((2.0 * nf + 1.0) * x * p[n] - nf * p[n - 1]) / (nf + 1.0);
    }
    p
}

/// The pulse as seen at one sample rate.
#[derive(Clone, Debug)]
pub(crate) struct PulseModel {
    pub wf: Waveform,
    pub fs: f64,
    /// Carrier advance per sample, rad.
    pub omega: f64,
    pub tone: bool,
    pub rect: bool,
    /// Pulse length in samples (fractional).
    pub len_samples: f64,
    /// The envelope has a continuous slope everywhere (raised-cosine edges
    /// of non-zero length), so the residual is smooth in the delay and its
    /// minimum is found by Brent's parabolic steps. A resonator's envelope
    /// rises linearly from its start: the residual has a kink wherever a
    /// sample crosses it, may have a local minimum on either side of one
    /// within the search bracket, and keeps the golden-section search
    /// (measured: Brent's search on the resonator moved `auto`'s learnt Q
    /// of the realistic capture by 6e-4 and a few ranges by a sample).
    pub smooth: bool,
    /// A resonator's per-path envelope-walk constants ([`EnvWalk`]), from
    /// the model alone: computed once here instead of per fit.
    walk: Option<ResonatorWalk>,
    /// Where a rectangular or tapered envelope is exactly 1 ([`FlatPart`]).
    flat: Option<FlatPart>,
}

/// The samples where a rectangular or tapered envelope is exactly 1, as
/// thresholds on `x` (samples after the start): for `x ≥ 0`,
/// `Waveform::envelope_at(x/fs)` is 1 when `from_x ≤ x < to_x`, found by
/// [`least_passing`] on the same comparisons (`t < D`, `t ≥ ramp`,
/// `D − t ≥ ramp`), so [`EnvWalk`] skips the division there and evaluates
/// the envelope elsewhere.
#[derive(Clone, Copy, Debug)]
struct FlatPart {
    from_x: f64,
    to_x: f64,
}

impl FlatPart {
    fn new(wf: &Waveform, fs: f64) -> Option<FlatPart> {
        let d = wf.duration_s;
        let inside_x = first_at_or_above(d, fs)?;
        match wf.envelope {
            Envelope::Rectangular => Some(FlatPart {
                from_x: 0.0,
                to_x: inside_x,
            }),
            Envelope::Tapered { ramp_s } if ramp_s <= 0.0 => Some(FlatPart {
                from_x: 0.0,
                to_x: inside_x,
            }),
            Envelope::Tapered { ramp_s } if ramp_s.is_finite() && d - ramp_s > 0.0 => {
                let from_x = first_at_or_above(ramp_s, fs)?;
                // `D − t < ramp` holds from some `x` on (`D − t` falls as
                // `x` grows): the least such `x` ends the flat part.
                let end_x = least_passing((d - ramp_s) * fs, |x| d - x / fs < ramp_s)?;
                Some(FlatPart {
                    from_x,
                    to_x: inside_x.min(end_x),
                })
            }
            _ => None,
        }
    }
}

/// The constants of a resonator's [`EnvWalk`]: where its support and drive
/// end, `1/τ`, the per-sample factor `e^(−1/(fs τ))` and the tail scale,
/// and the same two ends as thresholds on `x` (samples) that reproduce
/// `x/fs`'s comparisons without the division ([`first_at_or_above`]).
#[derive(Clone, Copy, Debug)]
struct ResonatorWalk {
    drive_s: f64,
    support_s: f64,
    inv_tau: f64,
    factor: f64,
    tail: f64,
    /// For `x ≥ 0`: `x/fs < support_s` exactly when `x < support_x`
    /// (`None`: the threshold search failed, divide per sample).
    support_x: Option<f64>,
    /// For `x ≥ 0`: `x/fs < drive_s` exactly when `x < drive_x`.
    drive_x: Option<f64>,
}

impl ResonatorWalk {
    fn new(wf: &Waveform, fs: f64) -> Option<ResonatorWalk> {
        // (A drive longer than 600 τ would take `e^(D/τ)` near overflow and
        // `e^(−t/τ)` into subnormals: such a pulse is evaluated per sample.)
        let long_drive = |tau: f64| wf.duration_s / tau > 600.0;
        wf.resonator_time_constant_s()
            .filter(|&tau| !long_drive(tau))
            .map(|tau| {
                let d = wf.duration_s;
                let support = d + RESONATOR_TAIL_TIME_CONSTANTS * tau;
                // After the drive stops: (1 − e^(−D/τ))·e^(−(t−D)/τ) = tail·e^(−t/τ).
                let tail = -(-d / tau).exp_m1() * (d / tau).exp();
                ResonatorWalk {
                    drive_s: d,
                    support_s: support,
                    inv_tau: 1.0 / tau,
                    factor: (-1.0 / (fs * tau)).exp(),
                    tail,
                    support_x: first_at_or_above(support, fs),
                    drive_x: first_at_or_above(d, fs),
                }
            })
    }
}

/// The least non-negative `x` with `x / fs ≥ c` in floating point (`c`,
/// `fs` positive and finite), so that for every `x ≥ 0`, `x / fs < c`
/// exactly when `x < first_at_or_above(c, fs)`: a correctly rounded
/// division is monotone in `x`, so the `x` that pass form an up-set and
/// its least member is found by stepping one ulp at a time from `c·fs`
/// (within a few ulps of it, [`least_passing`]). `None` when the inputs
/// are out of that range or the search does not settle.
fn first_at_or_above(c: f64, fs: f64) -> Option<f64> {
    let ok = |v: f64| v > 0.0 && v.is_finite();
    if !(ok(c) && ok(fs)) {
        return None;
    }
    least_passing(c * fs, |x| x / fs >= c)
}

/// The least positive `x` for which `pass(x)` holds, `pass` being monotone
/// (once true, true for every larger `x`), searched one ulp at a time from
/// `estimate`; `None` when the estimate is not positive and finite or the
/// boundary is more than `STEPS` ulps from it.
fn least_passing(estimate: f64, pass: impl Fn(f64) -> bool) -> Option<f64> {
    /// Ulps searched: the estimates are within 2–3 roundings of the
    /// boundary, 64 is ample.
    const STEPS: usize = 64;
    if !(estimate > 0.0 && estimate.is_finite()) {
        return None;
    }
    let up = |v: f64| f64::from_bits(v.to_bits() + 1);
    let down = |v: f64| f64::from_bits(v.to_bits() - 1);
    let mut x = estimate;
    let mut steps = 0;
    // Down while the one below still passes…
    while x > 0.0 && pass(down(x)) {
        x = down(x);
        steps += 1;
        if steps > STEPS {
            return None;
        }
    }
    // …up until `x` passes.
    while !pass(x) {
        x = up(x);
        steps += 1;
        if steps > STEPS || !x.is_finite() {
            return None;
        }
    }
    Some(x)
}

impl PulseModel {
    pub fn new(wf: Waveform, fs: f64) -> Self {
        PulseModel {
            wf,
            fs,
            omega: 2.0 * PI * wf.carrier_hz / fs,
            tone: matches!(wf.modulation, Modulation::Tone),
            rect: wf.envelope.is_rectangular(),
            len_samples: wf.support_s() * fs,
            smooth: matches!(wf.envelope, Envelope::Tapered { ramp_s } if ramp_s > 0.0),
            walk: ResonatorWalk::new(&wf, fs),
            flat: FlatPart::new(&wf, fs),
        }
    }

    /// Envelope `x` samples after the pulse start.
    #[inline]
    pub fn env(&self, x: f64) -> f64 {
        self.wf.envelope_at(x / self.fs)
    }

    /// `(value_at(x, 0), value_at(x, π/2))` at `x` samples after the start.
    #[inline]
    pub fn uv(&self, x: f64) -> (f64, f64) {
        let t = x / self.fs;
        let e = self.wf.envelope_at(t);
        if e == 0.0 {
            (0.0, 0.0)
        } else {
            let (s, c) = self.wf.phase_at(t).sin_cos();
            (e * s, e * c)
        }
    }
}

/// The envelope of one path at `x`, `x + 1`, `x + 2`, … samples after its
/// start (each call one sample later than the last): what
/// [`PulseModel::env`] gives, with a resonator's exponential carried from
/// sample to sample (`e^(−t/τ)` times `e^(−1/(fs τ))`: one `exp` per path
/// instead of one `expm1` per sample, agreeing to ≈ 1e-14 of the
/// amplitude). Every support test is `Waveform::envelope_at`'s own
/// comparison of `t = x/fs`, so the same samples are in and out.
struct EnvWalk {
    /// The model's resonator constants (`None`: evaluate per sample).
    resonator: Option<ResonatorWalk>,
    /// `e^(−t/τ)` at the next sample (NaN before the first sample inside
    /// the support).
    q: f64,
}

impl EnvWalk {
    #[inline(always)]
    fn new(model: &PulseModel) -> EnvWalk {
        EnvWalk {
            resonator: model.walk,
            q: f64::NAN,
        }
    }

    #[inline(always)]
    fn next(&mut self, model: &PulseModel, x: f64) -> f64 {
        let Some(r) = self.resonator else {
            if let Some(f) = model.flat {
                if x >= f.from_x && x < f.to_x && x >= 0.0 {
                    return 1.0;
                }
            }
            return model.env(x);
        };
        // `t = x/fs` tested against the support and the drive: for `x ≥ 0`
        // by the model's exact thresholds on `x` (no division), else (and
        // where a threshold is missing) by dividing, as `envelope_at` does.
        let (inside, driven) = match (x >= 0.0, r.support_x, r.drive_x) {
            (true, Some(sx), Some(dx)) => (x < sx, x < dx),
            _ => {
                let t = x / model.fs;
                (t >= 0.0 && t < r.support_s, t < r.drive_s)
            }
        };
        if !inside {
            return 0.0;
        }
        if self.q.is_nan() {
            let t = x / model.fs;
            self.q = (-t * r.inv_tau).exp();
        }
        let e = if driven {
            1.0 - self.q
        } else {
            r.tail * self.q
        };
        self.q *= r.factor;
        e
    }
}

/// One fit region: samples `y` (with 0/1 weights `w`) starting at absolute
/// sample `n0`, and for a tone the carrier tables `sin(ω m)`, `cos(ω m)`.
pub(crate) struct Region<'a> {
    pub y: &'a [f64],
    pub w: &'a [f64],
    pub n0: i64,
    /// The carrier tables hold `sin/cos(ω (m + carrier_offset))`.
    pub carrier_offset: f64,
    pub sn: &'a [f64],
    pub cn: &'a [f64],
    /// The nuisance basis per sample (`trend(m, y.len())`), when the caller
    /// has it tabulated; computed on the fly otherwise.
    pub trend: Option<&'a [[f64; TREND_TERMS]]>,
    /// The nuisance's part of the normal equations, which no delay changes:
    /// computed by the first fit with the nuisance, reused by the others
    /// (a refinement solves dozens of delays on one region).
    pub nuisance: OnceCell<NuisanceGram>,
    /// The factored nuisance block of `y.len()` unit-weight samples, shared
    /// by every region of that length ([`UnitGram`]), when the caller keeps
    /// one.
    pub unit: Option<&'a UnitGram>,
}

impl<'a> Region<'a> {
    /// `[lo, hi)` cut to the samples, weights and carrier tables the region
    /// holds (`lo ≤ hi`).
    fn within_tables(&self, lo: usize, hi: usize) -> (usize, usize) {
        let hi = hi
            .min(self.y.len())
            .min(self.w.len())
            .min(self.sn.len())
            .min(self.cn.len());
        (lo.min(hi), hi)
    }

    pub fn new(
        y: &'a [f64],
        w: &'a [f64],
        carrier_offset: f64,
        sn: &'a [f64],
        cn: &'a [f64],
    ) -> Region<'a> {
        Region {
            y,
            w,
            n0: 0,
            carrier_offset,
            sn,
            cn,
            trend: None,
            nuisance: OnceCell::new(),
            unit: None,
        }
    }

    /// With the shared unit-weight nuisance block of regions of this length
    /// (computed at its first use); one of another length is ignored.
    pub fn with_unit_gram(mut self, unit: &'a UnitGram) -> Region<'a> {
        if unit.len == self.y.len() {
            self.unit = Some(unit);
        }
        self
    }

    /// With the nuisance basis tabulated (`table[m] = trend(m, y.len())`,
    /// at least `y.len()` rows); a table of another length is ignored.
    pub fn with_trend(mut self, table: &'a [[f64; TREND_TERMS]]) -> Region<'a> {
        if table.len() >= self.y.len() {
            self.trend = Some(table);
        }
        self
    }

    /// The nuisance basis at index `m`.
    #[inline]
    pub fn trend_at(&self, m: usize) -> [f64; TREND_TERMS] {
        match self.trend {
            Some(t) => t[m],
            None => trend(m, self.y.len()),
        }
    }

    fn nuisance(&self) -> &NuisanceGram {
        self.nuisance.get_or_init(|| {
            NuisanceGram::of_samples(self.y, self.w, &|m| self.trend_at(m), self.unit)
        })
    }
}

/// The nuisance block of `len` samples of weight 1 and its Cholesky factor,
/// which depend on the region's length alone: computed once for all the
/// fits of regions of that length (at the first one that needs it) instead
/// of once per region. Its sums are those [`Region`]'s own loop makes with
/// `w = 1` (`1·t = t` exactly, in the same order), so every fit gets the
/// same bits.
#[derive(Debug)]
pub(crate) struct UnitGram {
    len: usize,
    gram: OnceCell<NuisanceGram>,
}

impl UnitGram {
    /// For regions of `len` samples.
    pub fn new(len: usize) -> UnitGram {
        UnitGram {
            len,
            gram: OnceCell::new(),
        }
    }

    /// The factored block (`r`, `yy`, `wsum`, `z` zero), computed from the
    /// nuisance basis `trend(m)` at its first use.
    fn gram(&self, trend: &impl Fn(usize) -> [f64; TREND_TERMS]) -> NuisanceGram {
        *self.gram.get_or_init(|| {
            let mut n = NuisanceGram::EMPTY;
            for m in 0..self.len {
                n.add_block(1.0, &trend(m));
            }
            n.factor();
            // `factor` solved for a zero right-hand side: leave `z` to
            // `with_samples`.
            n.z = [0.0; TREND_TERMS];
            n
        })
    }
}

/// The nuisance block of a region's normal equations (lower triangle), its
/// right-hand side, and the weighted data energy and sample count.
///
/// With it, its Cholesky factor `N = L Lᵀ` and `z = L⁻¹ r_n`: every trial
/// delay of the region then solves only its 2 or 4 path unknowns, on the
/// Schur complement of the nuisance block (see [`lsq`]).
#[derive(Clone, Copy, Debug)]
pub(crate) struct NuisanceGram {
    g: [[f64; TREND_TERMS]; TREND_TERMS],
    r: [f64; TREND_TERMS],
    yy: f64,
    wsum: f64,
    /// Lower Cholesky factor of `g` (valid when `pivot_min > 0`).
    l: [[f64; TREND_TERMS]; TREND_TERMS],
    /// `L⁻¹ r`.
    z: [f64; TREND_TERMS],
    /// Largest diagonal entry of `g`.
    diag_max: f64,
    /// Smallest pivot (before its square root) of the factorisation; 0 when
    /// it failed.
    pivot_min: f64,
}

impl NuisanceGram {
    /// No samples yet, not factored.
    const EMPTY: NuisanceGram = NuisanceGram {
        g: [[0.0; TREND_TERMS]; TREND_TERMS],
        r: [0.0; TREND_TERMS],
        yy: 0.0,
        wsum: 0.0,
        l: [[0.0; TREND_TERMS]; TREND_TERMS],
        z: [0.0; TREND_TERMS],
        diag_max: 0.0,
        pivot_min: f64::INFINITY,
    };

    /// The factored nuisance block of samples `y` with weights `w` and
    /// nuisance basis `trend(m)`. With every weight 1 the block and its
    /// factor are those of every region of this length: `unit`'s, when it
    /// is for `y.len()` samples, and only the sums with the samples are
    /// computed here.
    fn of_samples(
        y: &[f64],
        w: &[f64],
        trend: &impl Fn(usize) -> [f64; TREND_TERMS],
        unit: Option<&UnitGram>,
    ) -> NuisanceGram {
        if let Some(unit) = unit.filter(|u| u.len == y.len()) {
            if w.iter().all(|&w| w == 1.0) {
                return unit.gram(trend).with_samples(y, trend);
            }
        }
        let mut n = NuisanceGram::EMPTY;
        for (m, (&w, &y)) in w.iter().zip(y).enumerate() {
            if w == 0.0 {
                continue;
            }
            let t = trend(m);
            n.add_sample(w, &t, y);
            n.add_block(w, &t);
        }
        n.factor();
        n
    }

    /// A factored unit-weight block ([`UnitGram`]) with the sums of the
    /// samples `y` added: the right-hand side, `|y|²` and the weight sum
    /// as [`Region`]'s loop makes them with `w = 1`, and `z` as `factor`
    /// solves it (left 0 where the factorisation failed, as `factor`
    /// leaves it).
    fn with_samples(mut self, y: &[f64], trend: &impl Fn(usize) -> [f64; TREND_TERMS]) -> Self {
        for (m, &y) in y.iter().enumerate() {
            self.add_sample(1.0, &trend(m), y);
        }
        if self.pivot_min > 0.0 {
            self.z = self.forward(&self.r);
        }
        self
    }

    /// One sample's terms of the right-hand side, `|y|²` and the weight
    /// sum: sample `y` of weight `w` and nuisance basis `t`.
    #[inline(always)]
    fn add_sample(&mut self, w: f64, t: &[f64; TREND_TERMS], y: f64) {
        self.yy += w * y * y;
        self.wsum += w;
        for i in 0..TREND_TERMS {
            let wt = w * t[i];
            self.r[i] += wt * y;
        }
    }

    /// One sample's terms of the block (lower triangle): weight `w`,
    /// nuisance basis `t`.
    #[inline(always)]
    fn add_block(&mut self, w: f64, t: &[f64; TREND_TERMS]) {
        for i in 0..TREND_TERMS {
            let wt = w * t[i];
            for j in 0..=i {
                self.g[i][j] += wt * t[j];
            }
        }
    }

    /// Factors `g` (lower Cholesky) and solves `L z = r`.
    fn factor(&mut self) {
        let k = TREND_TERMS;
        self.diag_max = (0..k).map(|i| self.g[i][i]).fold(0.0f64, f64::max);
        for i in 0..k {
            for j in 0..=i {
                let mut s = self.g[i][j];
                for p in 0..j {
                    s -= self.l[i][p] * self.l[j][p];
                }
                if i == j {
                    if !(s > 0.0 && s.is_finite()) {
                        self.pivot_min = 0.0;
                        return;
                    }
                    self.pivot_min = self.pivot_min.min(s);
                    self.l[i][i] = s.sqrt();
                } else {
                    self.l[i][j] = s / self.l[j][j];
                }
            }
        }
        self.z = self.forward(&self.r);
    }

    /// `L⁻¹ c` (forward substitution): `z` of `factor`, and the reference
    /// of [`NuisanceGram::forward_columns`].
    fn forward(&self, c: &[f64; TREND_TERMS]) -> [f64; TREND_TERMS] {
        let mut z = [0.0f64; TREND_TERMS];
        for i in 0..TREND_TERMS {
            let mut s = c[i];
            for p in 0..i {
                s -= self.l[i][p] * z[p];
            }
            z[i] = s / self.l[i][i];
        }
        z
    }

    /// `L⁻¹ c_k` (forward substitution) of the first `N` columns of `c` (the
    /// others 0), computed in lockstep: each column gets the same
    /// operations in the same order (so the same bits), and the divisions
    /// of different columns, independent, overlap instead of forming one
    /// chain per column after another.
    #[inline(always)]
    fn forward_columns<const N: usize, const M: usize>(
        &self,
        c: &[[f64; TREND_TERMS]; M],
    ) -> [[f64; TREND_TERMS]; M] {
        let mut z = [[0.0f64; TREND_TERMS]; M];
        for i in 0..TREND_TERMS {
            for k in 0..N {
                let mut s = c[k][i];
                for p in 0..i {
                    s -= self.l[i][p] * z[k][p];
                }
                z[k][i] = s / self.l[i][i];
            }
        }
        z
    }

    /// `L⁻ᵀ c` (back substitution).
    #[inline]
    fn backward(&self, c: &[f64; TREND_TERMS]) -> [f64; TREND_TERMS] {
        let mut x = [0.0f64; TREND_TERMS];
        for i in (0..TREND_TERMS).rev() {
            let mut s = c[i];
            for p in i + 1..TREND_TERMS {
                s -= self.l[p][i] * x[p];
            }
            x[i] = s / self.l[i][i];
        }
        x
    }
}

/// A region's sums that involve the path columns at one set of delays: the
/// path block `a` (lower triangle), the path–nuisance block `c[i][t]` and
/// the paths' right-hand side.
struct PathSums {
    a: [[f64; PATH_COLS]; PATH_COLS],
    c: [[f64; TREND_TERMS]; PATH_COLS],
    r: [f64; PATH_COLS],
}

/// The path sums of `P` paths at `taus` over region indices `[lo, hi)`
/// (the samples where a path is non-zero: elsewhere every term is 0, so
/// leaving them out changes no sum). Each sum runs over `m` in order, the
/// same terms in the same order as a full pass, so the sums are exact
/// copies of those of one.
#[inline(always)]
fn path_sums<const P: usize>(
    model: &PulseModel,
    reg: &Region,
    taus: &[f64],
    lo: usize,
    hi: usize,
) -> PathSums {
    /// Weighted samples gathered per pass: each column's sums then run in
    /// registers over the gathered samples (one pass per column), in the
    /// same sample order as one pass over everything.
    const CHUNK: usize = 32;
    let mut s = PathSums {
        a: [[0.0; PATH_COLS]; PATH_COLS],
        c: [[0.0; TREND_TERMS]; PATH_COLS],
        r: [0.0; PATH_COLS],
    };
    let mut walk: [EnvWalk; MAX_PATHS] = core::array::from_fn(|_| EnvWalk::new(model));
    let mut b = [[0.0f64; CHUNK]; PATH_COLS];
    let mut wy = [(0.0f64, 0.0f64); CHUNK];
    let mut t = [[0.0f64; TREND_TERMS]; CHUNK];
    let mut m = lo;
    while m < hi {
        let mut n_got = 0;
        while m < hi && n_got < CHUNK {
            let n = reg.n0 + m as i64;
            let mut bm = [0.0f64; PATH_COLS];
            for p in 0..P {
                let x = n as f64 - taus[p];
                if model.tone {
                    // (Every sample steps the walk, weighted or not.)
                    let e = walk[p].next(model, x);
                    bm[2 * p] = e * reg.sn[m];
                    bm[2 * p + 1] = e * reg.cn[m];
                } else {
                    let (u, v) = model.uv(x);
                    bm[2 * p] = u;
                    bm[2 * p + 1] = v;
                }
            }
            let w = reg.w[m];
            if w != 0.0 {
                for i in 0..2 * P {
                    b[i][n_got] = bm[i];
                }
                wy[n_got] = (w, reg.y[m]);
                t[n_got] = reg.trend_at(m);
                n_got += 1;
            }
            m += 1;
        }
        for i in 0..2 * P {
            let (mut r, mut a, mut c) = (s.r[i], s.a[i], s.c[i]);
            for j in 0..n_got {
                let (w, y) = wy[j];
                let wb = w * b[i][j];
                r += wb * y;
                for k in 0..=i {
                    a[k] += wb * b[k][j];
                }
                for k in 0..TREND_TERMS {
                    c[k] += wb * t[j][k];
                }
            }
            (s.r[i], s.a[i], s.c[i]) = (r, a, c);
        }
    }
    s
}

/// [`path_sums`] of one tone path at `tau`: the same terms added to the
/// same sums in the same order (so the same bits), in one pass whose 21
/// sums stay in registers, without the gather's copies. Column 0 is
/// `e·sin`, column 1 `e·cos` (`a[1][0] += w·b1·b0`, as [`path_sums`] has it).
#[inline(always)]
fn one_tone_path_sums(
    model: &PulseModel,
    reg: &Region,
    tau: f64,
    lo: usize,
    hi: usize,
) -> PathSums {
    let (lo, hi) = reg.within_tables(lo, hi);
    let (y, w) = (&reg.y[lo..hi], &reg.w[lo..hi]);
    let (sn, cn) = (&reg.sn[lo..hi], &reg.cn[lo..hi]);
    let mut walk = EnvWalk::new(model);
    let mut acc = ([0.0f64; 5], [[0.0f64; TREND_TERMS]; 2]);
    let first = reg.n0 + lo as i64;
    match reg.trend {
        Some(tab) if tab.len() >= hi => {
            let tab = &tab[lo..hi];
            for j in 0..y.len() {
                // (Every sample steps the walk, weighted or not.)
                let e = walk.next(model, (first + j as i64) as f64 - tau);
                let (b0, b1) = (e * sn[j], e * cn[j]);
                if w[j] != 0.0 {
                    one_tone_add(&mut acc, w[j], y[j], b0, b1, &tab[j]);
                }
            }
        }
        _ => {
            for j in 0..y.len() {
                let e = walk.next(model, (first + j as i64) as f64 - tau);
                let (b0, b1) = (e * sn[j], e * cn[j]);
                if w[j] != 0.0 {
                    one_tone_add(&mut acc, w[j], y[j], b0, b1, &reg.trend_at(lo + j));
                }
            }
        }
    }
    one_tone_sums(acc)
}

/// One path's sums while [`one_tone_path_sums`] runs: `[r0, a00, r1, a10,
/// a11]`, then the nuisance sums of both columns.
type OneToneAcc = ([f64; 5], [[f64; TREND_TERMS]; 2]);

/// A weighted sample's terms of one tone path (columns `b0 = e·sin`,
/// `b1 = e·cos`), added in [`path_sums`]' order.
#[inline(always)]
fn one_tone_add(acc: &mut OneToneAcc, w: f64, y: f64, b0: f64, b1: f64, t: &[f64; TREND_TERMS]) {
    let (s, c) = acc;
    let wb0 = w * b0;
    s[0] += wb0 * y;
    s[1] += wb0 * b0;
    for k in 0..TREND_TERMS {
        c[0][k] += wb0 * t[k];
    }
    let wb1 = w * b1;
    s[2] += wb1 * y;
    s[3] += wb1 * b0;
    s[4] += wb1 * b1;
    for k in 0..TREND_TERMS {
        c[1][k] += wb1 * t[k];
    }
}

/// The [`PathSums`] of one path (columns 0 and 1) from its accumulators.
#[inline(always)]
fn one_tone_sums(acc: OneToneAcc) -> PathSums {
    let (s, c) = acc;
    let mut out = PathSums {
        a: [[0.0; PATH_COLS]; PATH_COLS],
        c: [[0.0; TREND_TERMS]; PATH_COLS],
        r: [0.0; PATH_COLS],
    };
    out.r[0] = s[0];
    out.a[0][0] = s[1];
    out.r[1] = s[2];
    out.a[1][0] = s[3];
    out.a[1][1] = s[4];
    out.c[0] = c[0];
    out.c[1] = c[1];
    out
}

/// Most samples of a path's support [`FixedPath`] holds (a longer pulse
/// refines by [`lsq`] alone: the same results, slower). A capacity, not a
/// threshold: 2 ms of drive and a Q-15 resonator's ringing at 96 kHz is
/// under 600.
const FIXED_PATH_SAMPLES: usize = 1024;

/// The path a two-path refinement holds while it moves the other
/// ([`refine`]): its envelope at each sample of its support and its own
/// sums (the columns' sums with themselves, the samples and the nuisance),
/// which no trial delay of the other path changes.
///
/// The envelope lives in a buffer the caller owns (`refine`'s stack), so
/// the path itself is small: building and moving it copies no table.
struct FixedPath<'e> {
    /// Support `[lo, hi)` (region indices) and the envelope there
    /// (`hi − lo` values).
    lo: usize,
    hi: usize,
    env: &'e [f64],
    /// [`one_tone_path_sums`] of the path alone.
    own: PathSums,
}

impl<'e> FixedPath<'e> {
    /// The tone path at `tau` of `reg`, its envelope written to `buf`;
    /// `None` for a chirp or a support beyond [`FIXED_PATH_SAMPLES`].
    fn new(
        model: &PulseModel,
        reg: &Region,
        tau: f64,
        buf: &'e mut [f64; FIXED_PATH_SAMPLES],
    ) -> Option<FixedPath<'e>> {
        if !model.tone {
            return None;
        }
        let (lo, hi) = support(model, reg, &[tau]);
        let (lo, hi) = reg.within_tables(lo, hi);
        if hi - lo > FIXED_PATH_SAMPLES {
            return None;
        }
        let env = &mut buf[..hi - lo];
        let mut walk = EnvWalk::new(model);
        let first = reg.n0 + lo as i64;
        for (j, e) in env.iter_mut().enumerate() {
            *e = walk.next(model, (first + j as i64) as f64 - tau);
        }
        Some(FixedPath {
            lo,
            hi,
            env,
            own: one_tone_path_sums(model, reg, tau, lo, hi),
        })
    }

    /// The envelope at region index `m` (0 outside the support, where the
    /// walk gives 0 too).
    #[inline(always)]
    fn env_at(&self, m: usize) -> f64 {
        if m >= self.lo && m < self.hi {
            self.env[m - self.lo]
        } else {
            0.0
        }
    }
}

/// [`path_sums`] of two tone paths, path `which` at `tau` and the other
/// `fixed`: the moving path's own sums over its support
/// ([`one_tone_path_sums`]'s terms), the fixed one's from `fixed`, and the
/// cross sums `a[2][0]`, `a[2][1]`, `a[3][0]`, `a[3][1]`
/// (`Σ w·b_i·b_k`, `i` of path 1, `k` of path 0, multiplied in that order)
/// over the moving path's support. Every sum gets the same non-zero terms
/// in the same sample order as [`path_sums`]' pass over both supports
/// (the terms left out are products with a zero envelope), so the same
/// bits.
#[inline(always)]
fn two_tone_path_sums(
    model: &PulseModel,
    reg: &Region,
    tau: f64,
    which: usize,
    fixed: &FixedPath,
) -> PathSums {
    let (lo, hi) = support(model, reg, &[tau]);
    let (lo, hi) = reg.within_tables(lo, hi);
    let mut walk = EnvWalk::new(model);
    let mut acc = ([0.0f64; 5], [[0.0f64; TREND_TERMS]; 2]);
    // [a20, a21, a30, a31].
    let mut cross = [0.0f64; 4];
    let first = reg.n0 + lo as i64;
    for m in lo..hi {
        let e = walk.next(model, (first + (m - lo) as i64) as f64 - tau);
        let (b0, b1) = (e * reg.sn[m], e * reg.cn[m]);
        let w = reg.w[m];
        if w != 0.0 {
            let ef = fixed.env_at(m);
            let (f0, f1) = (ef * reg.sn[m], ef * reg.cn[m]);
            one_tone_add(&mut acc, w, reg.y[m], b0, b1, &reg.trend_at(m));
            // Path 1's column times path 0's.
            let ((p0, p1), (q0, q1)) = if which == 0 {
                ((f0, f1), (b0, b1))
            } else {
                ((b0, b1), (f0, f1))
            };
            let wb2 = w * p0;
            cross[0] += wb2 * q0;
            cross[1] += wb2 * q1;
            let wb3 = w * p1;
            cross[2] += wb3 * q0;
            cross[3] += wb3 * q1;
        }
    }
    let mut out = fixed.own_into(which);
    let moving = one_tone_sums(acc);
    let at = 2 * which;
    out.r[at] = moving.r[0];
    out.r[at + 1] = moving.r[1];
    out.a[at][at] = moving.a[0][0];
    out.a[at + 1][at] = moving.a[1][0];
    out.a[at + 1][at + 1] = moving.a[1][1];
    out.c[at] = moving.c[0];
    out.c[at + 1] = moving.c[1];
    out.a[2][0] = cross[0];
    out.a[2][1] = cross[1];
    out.a[3][0] = cross[2];
    out.a[3][1] = cross[3];
    out
}

impl FixedPath<'_> {
    /// [`PathSums`] holding only the fixed path's own sums, in the columns
    /// of path `1 − which`.
    fn own_into(&self, which: usize) -> PathSums {
        let mut out = PathSums {
            a: [[0.0; PATH_COLS]; PATH_COLS],
            c: [[0.0; TREND_TERMS]; PATH_COLS],
            r: [0.0; PATH_COLS],
        };
        let at = 2 * (1 - which);
        out.r[at] = self.own.r[0];
        out.r[at + 1] = self.own.r[1];
        out.a[at][at] = self.own.a[0][0];
        out.a[at + 1][at] = self.own.a[1][0];
        out.a[at + 1][at + 1] = self.own.a[1][1];
        out.c[at] = self.own.c[0];
        out.c[at + 1] = self.own.c[1];
        out
    }
}

/// Region indices `[lo, hi)` outside of which every path at `taus` is 0
/// (one sample of slack either side: the envelope itself decides the edge).
fn support(model: &PulseModel, reg: &Region, taus: &[f64]) -> (usize, usize) {
    let len = reg.y.len();
    let (mut lo, mut hi) = (len, 0);
    for &tau in taus {
        let first = tau - reg.n0 as f64;
        if !first.is_finite() {
            return (0, len);
        }
        let a = (first.floor() - 1.0).clamp(0.0, len as f64) as usize;
        let b = (first + model.len_samples).ceil() + 1.0;
        let b = b.clamp(0.0, len as f64) as usize;
        lo = lo.min(a);
        hi = hi.max(b);
    }
    (lo, hi.max(lo))
}

/// Solves the normal equations of `np` path unknowns plus the region's
/// nuisance by the Schur complement of the (already factored) nuisance
/// block `N = L Lᵀ`: with `Z = L⁻¹ C`, `S = A − Zᵀ Z`, `r' = r_p − Zᵀ z`,
/// the paths are `x_p = S⁻¹ r'` and the nuisance `x_n = L⁻ᵀ (z − Z x_p)`:
/// the same solution as the full `(np + 8)`-square Cholesky, for
/// `8·np` forward substitutions and one `np`-square factorisation instead of
/// a 12-square one. `None` where the full matrix is not numerically
/// positive definite (a pivot below `1e-10` of its largest diagonal entry,
/// the rule of [`solve_normal`]).
fn solve_schur(s: &PathSums, np: usize, nu: &NuisanceGram) -> Option<[f64; MAX_BASIS]> {
    // The path count as a constant (the loops over it unrolled; the same
    // operations in the same order).
    match np {
        0 => solve_schur_n::<0>(s, nu),
        1 => solve_schur_n::<1>(s, nu),
        2 => solve_schur_n::<2>(s, nu),
        3 => solve_schur_n::<3>(s, nu),
        4 => solve_schur_n::<4>(s, nu),
        5 => solve_schur_n::<5>(s, nu),
        _ => solve_schur_n::<6>(s, nu),
    }
}

/// [`solve_schur`] for `NP` path unknowns.
#[inline(always)]
fn solve_schur_n<const NP: usize>(s: &PathSums, nu: &NuisanceGram) -> Option<[f64; MAX_BASIS]> {
    let np = NP;
    let scale = (0..np).map(|i| s.a[i][i]).fold(nu.diag_max, f64::max);
    let positive = scale > 0.0 && scale.is_finite() && nu.pivot_min > scale * 1e-10;
    if !positive {
        return None;
    }
    // `L⁻¹ c_i` of every path column, the columns in lockstep.
    let zc = match np {
        0 => [[0.0f64; TREND_TERMS]; PATH_COLS],
        1 => nu.forward_columns::<1, PATH_COLS>(&s.c),
        2 => nu.forward_columns::<2, PATH_COLS>(&s.c),
        3 => nu.forward_columns::<3, PATH_COLS>(&s.c),
        4 => nu.forward_columns::<4, PATH_COLS>(&s.c),
        5 => nu.forward_columns::<5, PATH_COLS>(&s.c),
        _ => nu.forward_columns::<6, PATH_COLS>(&s.c),
    };
    let dot = |a: &[f64; TREND_TERMS], b: &[f64; TREND_TERMS]| {
        let mut acc = 0.0;
        for t in 0..TREND_TERMS {
            acc += a[t] * b[t];
        }
        acc
    };
    // Schur complement (lower triangle) and reduced right-hand side.
    let mut sc = [[0.0f64; PATH_COLS]; PATH_COLS];
    let mut rr = [0.0f64; PATH_COLS];
    for i in 0..np {
        rr[i] = s.r[i] - dot(&zc[i], &nu.z);
        for j in 0..=i {
            sc[i][j] = s.a[i][j] - dot(&zc[i], &zc[j]);
        }
    }
    let xp = cholesky_solve(&sc, &rr, np, scale)?;
    let mut x = [0.0f64; MAX_BASIS];
    x[..PATH_COLS].copy_from_slice(&xp);
    let mut rest = nu.z;
    for t in 0..TREND_TERMS {
        for i in 0..np {
            rest[t] -= zc[i][t] * x[i];
        }
    }
    let xn = nu.backward(&rest);
    x[np..np + TREND_TERMS].copy_from_slice(&xn);
    Some(x)
}

/// Result of one linear least-squares solve.
#[derive(Clone, Copy, Debug)]
pub(crate) struct LsFit {
    /// Residual sum of squares (weighted samples).
    pub rss: f64,
    /// Energy of the fitted pulse paths (without the nuisance terms).
    pub path_energy: f64,
    /// Number of weighted samples minus parameters.
    pub dof: f64,
    /// Amplitude of each path.
    pub amp: [f64; MAX_PATHS],
    /// Start-referred carrier phase `φ` of each path: the path is
    /// `A·value_at(t − τ, φ)`.
    pub phase: [f64; MAX_PATHS],
    /// Parameter vector (paths' a, b, then nuisance).
    pub coef: [f64; MAX_BASIS],
}

impl LsFit {
    pub const FAILED: LsFit = LsFit {
        rss: f64::INFINITY,
        path_energy: 0.0,
        dof: 0.0,
        amp: [0.0; MAX_PATHS],
        phase: [0.0; MAX_PATHS],
        coef: [0.0; MAX_BASIS],
    };
}

/// Basis values at region index `m` for paths at `taus`, plus trend.
#[inline]
fn basis(
    model: &PulseModel,
    reg: &Region,
    taus: &[f64],
    with_trend: bool,
    m: usize,
    out: &mut [f64; MAX_BASIS],
) -> usize {
    let n = reg.n0 + m as i64;
    let mut k = 0;
    for &tau in taus {
        let x = n as f64 - tau;
        if model.tone {
            let e = model.env(x);
            out[k] = e * reg.sn[m];
            out[k + 1] = e * reg.cn[m];
        } else {
            let (u, v) = model.uv(x);
            out[k] = u;
            out[k + 1] = v;
        }
        k += 2;
    }
    if with_trend {
        out[k..k + TREND_TERMS].copy_from_slice(&reg.trend_at(m));
        k += TREND_TERMS;
    }
    k
}

/// Least squares of the region on the paths at `taus` (1 or 2 absolute
/// fractional sample positions), optionally with the low-frequency nuisance.
pub(crate) fn lsq(model: &PulseModel, reg: &Region, taus: &[f64], trend: bool) -> LsFit {
    if trend {
        return lsq_nuisance::<true>(model, reg, taus);
    }
    let mut g = [[0.0f64; MAX_BASIS]; MAX_BASIS];
    let mut r = [0.0f64; MAX_BASIS];
    let mut yy = 0.0;
    let mut wsum = 0.0;
    let mut b = [0.0f64; MAX_BASIS];
    let mut k = 0;
    for m in 0..reg.y.len() {
        let w = reg.w[m];
        if w == 0.0 {
            continue;
        }
        k = basis(model, reg, taus, false, m, &mut b);
        let y = reg.y[m];
        yy += w * y * y;
        wsum += w;
        for i in 0..k {
            let wb = w * b[i];
            r[i] += wb * y;
            for j in 0..=i {
                g[i][j] += wb * b[j];
            }
        }
    }
    if k == 0 {
        return LsFit::FAILED;
    }
    let Some(x) = solve_normal(&g, &r, k) else {
        return LsFit::FAILED;
    };
    let explained: f64 = (0..k).map(|i| x[i] * r[i]).sum();
    let mut path_block = [[0.0f64; PATH_COLS]; PATH_COLS];
    for i in 0..PATH_COLS {
        path_block[i].copy_from_slice(&g[i][..PATH_COLS]);
    }
    finish(model, reg, taus, &x, explained, &path_block, yy, wsum, k)
}

/// [`lsq`] with the nuisance: only the path rows depend on the delays, the
/// nuisance block is the region's cached, factored [`NuisanceGram`], and
/// the path sums run over the paths' support only. Without `AMPS` the
/// paths' amplitudes and phases are left 0 ([`with_amplitudes`] adds them).
fn lsq_nuisance<const AMPS: bool>(model: &PulseModel, reg: &Region, taus: &[f64]) -> LsFit {
    let paths = taus.len().min(MAX_PATHS);
    let nu = reg.nuisance();
    if nu.wsum == 0.0 {
        return LsFit::FAILED;
    }
    let (lo, hi) = support(model, reg, &taus[..paths]);
    let s = match paths {
        0 => path_sums::<0>(model, reg, taus, lo, hi),
        1 if model.tone => one_tone_path_sums(model, reg, taus[0], lo, hi),
        1 => path_sums::<1>(model, reg, taus, lo, hi),
        2 => path_sums::<2>(model, reg, taus, lo, hi),
        _ => path_sums::<3>(model, reg, taus, lo, hi),
    };
    fit_from_sums::<AMPS>(model, reg, taus, &s, nu)
}

/// [`lsq_nuisance`] of two tone paths, the path `1 − which` being
/// `fixed`'s: the same sums (see [`two_tone_path_sums`]), so the same fit.
fn lsq_fixed<const AMPS: bool>(
    model: &PulseModel,
    reg: &Region,
    taus: &[f64; 2],
    which: usize,
    fixed: &FixedPath,
) -> LsFit {
    let nu = reg.nuisance();
    if nu.wsum == 0.0 {
        return LsFit::FAILED;
    }
    let s = two_tone_path_sums(model, reg, taus[which], which, fixed);
    fit_from_sums::<AMPS>(model, reg, taus, &s, nu)
}

/// The rest of [`lsq_nuisance`] from its path sums: the Schur solve and
/// [`finish`] (without `AMPS`, [`finish_rss`] alone).
#[inline(always)]
fn fit_from_sums<const AMPS: bool>(
    model: &PulseModel,
    reg: &Region,
    taus: &[f64],
    s: &PathSums,
    nu: &NuisanceGram,
) -> LsFit {
    let paths = taus.len().min(MAX_PATHS);
    let np = 2 * paths;
    let Some(x) = solve_schur(s, np, nu) else {
        return LsFit::FAILED;
    };
    let k = np + TREND_TERMS;
    let mut explained = 0.0;
    for i in 0..np {
        explained += x[i] * s.r[i];
    }
    for t in 0..TREND_TERMS {
        explained += x[np + t] * nu.r[t];
    }
    let fit = finish_rss(taus, &x, explained, &s.a, nu.yy, nu.wsum, k);
    if AMPS {
        with_amplitudes(model, reg, taus, fit)
    } else {
        fit
    }
}

/// The fit from the solved parameters `x` of `k` basis functions: the
/// residual, the paths' energy (from the path block of `g`, lower
/// triangle), their amplitudes and start-referred phases.
#[allow(clippy::too_many_arguments)]
fn finish(
    model: &PulseModel,
    reg: &Region,
    taus: &[f64],
    x: &[f64; MAX_BASIS],
    explained: f64,
    g: &[[f64; PATH_COLS]; PATH_COLS],
    yy: f64,
    wsum: f64,
    k: usize,
) -> LsFit {
    let fit = finish_rss(taus, x, explained, g, yy, wsum, k);
    with_amplitudes(model, reg, taus, fit)
}

/// [`finish`] but for the paths' amplitudes and phases (left 0): what a
/// delay search compares (`rss`, and `dof` for its width), without the
/// `hypot`, `atan2` and angle wrap of every trial; [`with_amplitudes`]
/// adds them to the fit the search returns. Its `dof` is at least 1 (0
/// marks [`LsFit::FAILED`]).
#[inline(always)]
fn finish_rss(
    taus: &[f64],
    x: &[f64; MAX_BASIS],
    explained: f64,
    g: &[[f64; PATH_COLS]; PATH_COLS],
    yy: f64,
    wsum: f64,
    k: usize,
) -> LsFit {
    let paths = taus.len().min(MAX_PATHS);
    let np = 2 * paths;
    let mut path_energy = 0.0;
    for i in 0..np {
        for j in 0..np {
            let gij = if j <= i { g[i][j] } else { g[j][i] };
            path_energy += x[i] * gij * x[j];
        }
    }
    LsFit {
        rss: (yy - explained).max(0.0),
        path_energy: path_energy.max(0.0),
        dof: (wsum - k as f64).max(1.0),
        amp: [0.0; MAX_PATHS],
        phase: [0.0; MAX_PATHS],
        coef: *x,
    }
}

/// The paths' amplitudes and start-referred phases of a [`finish_rss`]
/// fit at `taus`, from its coefficients (a failed fit, `dof` 0, is
/// returned as it is).
fn with_amplitudes(model: &PulseModel, reg: &Region, taus: &[f64], fit: LsFit) -> LsFit {
    if fit.dof == 0.0 {
        return fit;
    }
    let x = &fit.coef;
    let paths = taus.len().min(MAX_PATHS);
    let mut amp = [0.0; MAX_PATHS];
    let mut phase = [0.0; MAX_PATHS];
    for p in 0..paths {
        let (a, bb) = (x[2 * p], x[2 * p + 1]);
        amp[p] = a.hypot(bb);
        let mut ph = bb.atan2(a);
        if model.tone {
            // The tabulated carrier is referred to the region start n0.
            ph += model.omega * (taus[p] - reg.n0 as f64 + reg.carrier_offset);
        }
        phase[p] = wrap_pi(ph);
    }
    LsFit { amp, phase, ..fit }
}

/// Solves the normal equations `G x = r` of the first `k` basis functions
/// (`G` symmetric, only its lower triangle read) by Cholesky; `None` when
/// `G` is not numerically positive definite.
pub(crate) fn solve_normal(
    g: &[[f64; MAX_BASIS]; MAX_BASIS],
    r: &[f64; MAX_BASIS],
    k: usize,
) -> Option<[f64; MAX_BASIS]> {
    let scale = (0..k).map(|i| g[i][i]).fold(0.0f64, f64::max);
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    cholesky_solve(g, r, k, scale)
}

/// Solves `G x = r` on the leading `k` × `k` block of `g` (symmetric, only
/// its lower triangle read) by Cholesky `G = L Lᵀ` and two substitutions;
/// `None` where a pivot is at or below `1e-10 · scale` (not numerically
/// positive definite). Entries of `x` from `k` on are 0. The one
/// factorisation behind [`solve_normal`] and `solve_schur`.
#[inline(always)]
pub(crate) fn cholesky_solve<const N: usize>(
    g: &[[f64; N]; N],
    r: &[f64; N],
    k: usize,
    scale: f64,
) -> Option<[f64; N]> {
    let mut l = [[0.0f64; N]; N];
    for i in 0..k {
        for j in 0..=i {
            let mut s = g[i][j];
            for p in 0..j {
                s -= l[i][p] * l[j][p];
            }
            if i == j {
                if s <= scale * 1e-10 {
                    return None;
                }
                l[i][i] = s.sqrt();
            } else {
                l[i][j] = s / l[j][j];
            }
        }
    }
    let mut z = [0.0f64; N];
    for i in 0..k {
        let mut s = r[i];
        for p in 0..i {
            s -= l[i][p] * z[p];
        }
        z[i] = s / l[i][i];
    }
    let mut x = [0.0f64; N];
    for i in (0..k).rev() {
        let mut s = z[i];
        for p in i + 1..k {
            s -= l[p][i] * x[p];
        }
        x[i] = s / l[i][i];
    }
    Some(x)
}

/// One integer path start's sums in the two-path grid
/// (`Decider::joint_grid`): `Σu²`, `Σuv`, `Σv²`, `Σuy`, `Σvy`, then
/// `Σu·T_k` and `Σv·T_k` over the nuisance terms.
pub(crate) type StartSums = [f64; 5 + 2 * TREND_TERMS];

/// The [`StartSums`] (before [`GridNuisance::project`]) of a template
/// `(hu, hv)` of `n` samples starting at region index `r`, over the
/// samples of `y` (weights `w`, nuisance terms `trend_at`) it covers:
/// the sums each start of a two-path grid has with itself, the samples and
/// the nuisance (the decider's `Decider::joint_grid`, the shape
/// estimator's two-path grid).
#[inline]
pub(crate) fn start_sums(
    hu: &[f64],
    hv: &[f64],
    n: usize,
    y: &[f64],
    w: &[f64],
    trend_at: &impl Fn(usize) -> [f64; TREND_TERMS],
    r: usize,
) -> StartSums {
    let mut p = [0.0f64; 5 + 2 * TREND_TERMS];
    for i in 0..n.min(y.len().saturating_sub(r)) {
        let m = r + i;
        let wm = w[m];
        if wm == 0.0 {
            continue;
        }
        let (u, v) = (hu[i], hv[i]);
        p[0] += wm * u * u;
        p[1] += wm * u * v;
        p[2] += wm * v * v;
        p[3] += wm * u * y[m];
        p[4] += wm * v * y[m];
        let t = trend_at(m);
        for k in 0..TREND_TERMS {
            p[5 + k] += wm * u * t[k];
            p[5 + TREND_TERMS + k] += wm * v * t[k];
        }
    }
    p
}

/// `[Σ w·u1·u2, Σ w·u1·v2, Σ w·v1·u2, Σ w·v1·v2]` over the slices in order
/// (`w` = 1 when `None`: the same bits, `1·u1 = u1`): a two-path grid
/// pair's cross sums over the overlap of its direct path `(u1, v1)` and
/// its echo `(u2, v2)`.
#[inline]
pub(crate) fn lag_products(
    w: Option<&[f64]>,
    u1: &[f64],
    v1: &[f64],
    u2: &[f64],
    v2: &[f64],
) -> [f64; 4] {
    let (mut cuu, mut cuv, mut cvu, mut cvv) = (0.0, 0.0, 0.0, 0.0);
    let direct = u1.iter().zip(v1);
    let echo = u2.iter().zip(v2);
    match w {
        Some(w) => {
            for ((&wm, (&u1, &v1)), (&u2, &v2)) in w.iter().zip(direct).zip(echo) {
                cuu += wm * u1 * u2;
                cuv += wm * u1 * v2;
                cvu += wm * v1 * u2;
                cvv += wm * v1 * v2;
            }
        }
        None => {
            for ((&u1, &v1), (&u2, &v2)) in direct.zip(echo) {
                cuu += u1 * u2;
                cuv += u1 * v2;
                cvu += v1 * u2;
                cvv += v1 * v2;
            }
        }
    }
    [cuu, cuv, cvu, cvv]
}

/// The two-path grid's normal equations solved on the Schur complement of
/// their nuisance block, which is the same for every pair of starts: it is
/// factored once per grid, each start's sums are projected once
/// ([`GridNuisance::project`]), and each pair solves a 4 × 4 system
/// ([`GridNuisance::pair_in_row`]) instead of the full 12 × 12 one: the same
/// solution (to rounding) as [`solve_normal`] on the full matrix.
/// A direct start's share of [`GridNuisance::pair_in_row`] ([`GridNuisance::row`]).
pub(crate) struct GridRow {
    /// The Schur complement's Cholesky factor, rows 0 and 1 filled.
    l: [[f64; 4]; 4],
    /// The forward solve, entries 0 and 1 filled.
    zp: [f64; 4],
    /// `|z|²` of the nuisance's forward solve.
    zz: f64,
    /// The pivot floor.
    tiny: f64,
}

pub(crate) struct GridNuisance {
    nu: NuisanceGram,
    /// Largest diagonal entry of the full matrices seen so far (the
    /// nuisance's and every projected start's own `Σu²`, `Σv²`): the scale
    /// of the pivot test.
    scale: f64,
}

impl GridNuisance {
    /// From the nuisance block `tt` (lower triangle), its right-hand side
    /// `ty` and the data energy `yy`; `None` when the block is not
    /// positive definite. The tests' reference grids build their sums
    /// themselves; the grid uses [`GridNuisance::of_samples`].
    #[cfg(test)]
    pub fn new(
        tt: &[[f64; TREND_TERMS]; TREND_TERMS],
        ty: &[f64; TREND_TERMS],
        yy: f64,
    ) -> Option<GridNuisance> {
        let mut nu = NuisanceGram {
            g: *tt,
            r: *ty,
            yy,
            wsum: 0.0,
            l: [[0.0; TREND_TERMS]; TREND_TERMS],
            z: [0.0; TREND_TERMS],
            diag_max: 0.0,
            pivot_min: f64::INFINITY,
        };
        nu.factor();
        (nu.pivot_min > 0.0).then_some(GridNuisance {
            scale: nu.diag_max,
            nu,
        })
    }

    /// The grid's nuisance of the region's samples `y`, weights `w` and
    /// nuisance basis `trend(m)` (the block `unit`'s when every weight is 1
    /// and `unit` is for `y.len()` samples: the same sums as `Region`'s),
    /// and the region's weight sum; `None` when the block is not positive
    /// definite (then no pair solves either).
    pub fn of_samples(
        y: &[f64],
        w: &[f64],
        trend: &impl Fn(usize) -> [f64; TREND_TERMS],
        unit: Option<&UnitGram>,
    ) -> (Option<GridNuisance>, f64) {
        let nu = NuisanceGram::of_samples(y, w, trend, unit);
        let grid = (nu.pivot_min > 0.0).then_some(GridNuisance {
            scale: nu.diag_max,
            nu,
        });
        (grid, nu.wsum)
    }

    /// Projects one start's sums in place: `Σu·T`, `Σv·T` become
    /// `z_u = L⁻¹ Σu·T`, `z_v = L⁻¹ Σv·T`; its own block becomes the Schur
    /// complement (`Σu² − z_u·z_u`, …) and its right-hand side the reduced
    /// one (`Σuy − z_u·z`, …).
    pub fn project(&mut self, p: &mut StartSums) {
        self.scale = self.scale.max(p[0]).max(p[2]);
        let mut c = [[0.0f64; TREND_TERMS]; 4];
        c[0].copy_from_slice(&p[5..5 + TREND_TERMS]);
        c[1].copy_from_slice(&p[5 + TREND_TERMS..5 + 2 * TREND_TERMS]);
        let [zu, zv, _, _] = self.nu.forward_columns::<2, 4>(&c);
        let z = &self.nu.z;
        let dot = |a: &[f64; TREND_TERMS], b: &[f64; TREND_TERMS]| {
            let mut acc = 0.0;
            for t in 0..TREND_TERMS {
                acc += a[t] * b[t];
            }
            acc
        };
        p[0] -= dot(&zu, &zu);
        p[1] -= dot(&zu, &zv);
        p[2] -= dot(&zv, &zv);
        p[3] -= dot(&zu, z);
        p[4] -= dot(&zv, z);
        p[5..5 + TREND_TERMS].copy_from_slice(&zu);
        p[5 + TREND_TERMS..5 + 2 * TREND_TERMS].copy_from_slice(&zv);
    }

    /// The part of [`GridNuisance::pair_in_row`] that depends on the direct
    /// start alone (the Cholesky factor's and the forward solve's first
    /// two rows, and `|z|²`), computed once per direct start; `None` where
    /// every pair of that start fails.
    pub fn row(&self, p1: &StartSums) -> Option<GridRow> {
        let tiny = self.scale * 1e-10;
        let nuisance_positive = self.nu.pivot_min > tiny;
        if !nuisance_positive {
            return None;
        }
        let sc = [[p1[0], 0.0], [p1[1], p1[2]]];
        let mut l = [[0.0f64; 4]; 4];
        for i in 0..2 {
            for j in 0..=i {
                let mut v = sc[i][j];
                for p in 0..j {
                    v -= l[i][p] * l[j][p];
                }
                if i == j {
                    if v.is_nan() || v <= tiny {
                        return None;
                    }
                    l[i][i] = v.sqrt();
                } else {
                    l[i][j] = v / l[j][j];
                }
            }
        }
        let rr = [p1[3], p1[4]];
        let mut zp = [0.0f64; 4];
        for i in 0..2 {
            let mut v = rr[i];
            for p in 0..i {
                v -= l[i][p] * zp[p];
            }
            zp[i] = v / l[i][i];
        }
        let mut zz = 0.0;
        for t in 0..TREND_TERMS {
            zz += self.nu.z[t] * self.nu.z[t];
        }
        Some(GridRow { l, zp, zz, tiny })
    }

    /// The two-path fit of the direct path with projected sums `p1` and the
    /// echo with `p2`, given their cross sums over the overlap
    /// `[Σu1·u2, Σu1·v2, Σv1·u2, Σv1·v2]`: `(rss, a² + b²)` of the direct
    /// path, or `None` where the full matrix is not numerically positive
    /// definite (a pivot at most `1e-10` of the largest diagonal entry, the
    /// rule of [`solve_normal`]).
    /// `row` is the direct start's [`GridNuisance::row`] (the factor's
    /// first rows, shared by all its pairs: the same operations in the
    /// same order as one solve per pair, so the same bits).
    #[inline]
    pub fn pair_in_row(
        &self,
        row: &GridRow,
        p1: &StartSums,
        p2: &StartSums,
        cross: [f64; 4],
    ) -> Option<(f64, f64)> {
        let [cuu, cuv, cvu, cvv] = cross;
        let part = |p: &StartSums, k: usize| {
            let mut z = [0.0f64; TREND_TERMS];
            z.copy_from_slice(&p[5 + k * TREND_TERMS..5 + (k + 1) * TREND_TERMS]);
            z
        };
        let (u1, v1, u2, v2) = (part(p1, 0), part(p1, 1), part(p2, 0), part(p2, 1));
        let dot = |a: &[f64; TREND_TERMS], b: &[f64; TREND_TERMS]| {
            let mut acc = 0.0;
            for t in 0..TREND_TERMS {
                acc += a[t] * b[t];
            }
            acc
        };
        // The 4 × 4 Schur complement (lower triangle) below the direct
        // block: direct (u, v), echo (u, v).
        let mut sc = [[0.0f64; 4]; 4];
        sc[2][0] = cuu - dot(&u2, &u1);
        sc[2][1] = cvu - dot(&u2, &v1);
        sc[2][2] = p2[0];
        sc[3][0] = cuv - dot(&v2, &u1);
        sc[3][1] = cvv - dot(&v2, &v1);
        sc[3][2] = p2[1];
        sc[3][3] = p2[2];
        let rr = [p1[3], p1[4], p2[3], p2[4]];
        let tiny = row.tiny;
        // Rows 2 and 3 of the Cholesky factor, the forward and the back
        // solve, written out: the operations of the loops over `i`, `j`,
        // `p` (`v = s_ij − Σ_p l_ip·l_jp` in order of `p`, then a division
        // by `l_jj` or a square root) in the same order, so the same bits,
        // in straight-line code (the loops compiled to a chain of
        // dependent divisions through memory).
        let (l00, l10, l11) = (row.l[0][0], row.l[1][0], row.l[1][1]);
        let l20 = sc[2][0] / l00;
        let l21 = (sc[2][1] - l20 * l10) / l11;
        let v22 = sc[2][2] - l20 * l20 - l21 * l21;
        if v22.is_nan() || v22 <= tiny {
            return None;
        }
        let l22 = v22.sqrt();
        let l30 = sc[3][0] / l00;
        let l31 = (sc[3][1] - l30 * l10) / l11;
        let l32 = (sc[3][2] - l30 * l20 - l31 * l21) / l22;
        let v33 = sc[3][3] - l30 * l30 - l31 * l31 - l32 * l32;
        if v33.is_nan() || v33 <= tiny {
            return None;
        }
        let l33 = v33.sqrt();
        let (zp0, zp1) = (row.zp[0], row.zp[1]);
        let zp2 = (rr[2] - l20 * zp0 - l21 * zp1) / l22;
        let zp3 = (rr[3] - l30 * zp0 - l31 * zp1 - l32 * zp2) / l33;
        let x3 = zp3 / l33;
        let x2 = (zp2 - l32 * x3) / l22;
        let x1 = (zp1 - l21 * x2 - l31 * x3) / l11;
        let x0 = (zp0 - l10 * x1 - l20 * x2 - l30 * x3) / l00;
        let x = [x0, x1, x2, x3];
        // Explained energy rᵀG⁻¹r = |z|² + r'ᵀS⁻¹r'.
        let explained = row.zz + (0..4).map(|i| x[i] * rr[i]).sum::<f64>();
        Some(((self.nu.yy - explained).max(0.0), x[0] * x[0] + x[1] * x[1]))
    }
}

/// Wraps an angle to (−π, π].
pub(crate) fn wrap_pi(x: f64) -> f64 {
    if !x.is_finite() {
        return 0.0;
    }
    let mut y = x % (2.0 * PI);
    if y > PI {
        y -= 2.0 * PI;
    } else if y <= -PI {
        y += 2.0 * PI;
    }
    y
}

/// Finds the delay of path `which` (0 or 1) in `[lo, hi]` that minimises the
/// residual, the other path (if any) held at `taus[1 − which]`.
/// Returns the delay and its fit.
pub(crate) fn refine(
    model: &PulseModel,
    reg: &Region,
    taus: [f64; 2],
    paths: usize,
    which: usize,
    lo: f64,
    hi: f64,
) -> (f64, LsFit) {
    // Two paths: the one held is tabulated once for all trial delays.
    if paths == 2 && which < 2 && model.tone {
        let mut env = [0.0f64; FIXED_PATH_SAMPLES];
        if let Some(f) = FixedPath::new(model, reg, taus[1 - which], &mut env) {
            let eval = |t: f64| {
                let mut tt = taus;
                tt[which] = t;
                lsq_fixed::<false>(model, reg, &tt, which, &f)
            };
            let (t, fit) = search(model, &eval, paths, which, lo, hi);
            return (t, amplitudes_at(model, reg, taus, paths, which, t, fit));
        }
    }
    // (`lsq` with the nuisance, the amplitudes of the returned fit only.)
    let eval = |t: f64| {
        let mut tt = taus;
        tt[which] = t;
        lsq_nuisance::<false>(model, reg, &tt[..paths])
    };
    let (t, fit) = search(model, &eval, paths, which, lo, hi);
    (t, amplitudes_at(model, reg, taus, paths, which, t, fit))
}

/// [`with_amplitudes`] of a fit [`refine`]'s search returned for path
/// `which` at `t`.
fn amplitudes_at(
    model: &PulseModel,
    reg: &Region,
    taus: [f64; 2],
    paths: usize,
    which: usize,
    t: f64,
    fit: LsFit,
) -> LsFit {
    let mut tt = taus;
    tt[which] = t;
    with_amplitudes(model, reg, &tt[..paths], fit)
}

/// [`refine`]'s search of `eval(t).rss` over `[lo, hi]` for path `which`
/// of `paths`.
#[inline(always)]
fn search(
    model: &PulseModel,
    eval: &impl Fn(f64) -> LsFit,
    paths: usize,
    which: usize,
    lo: f64,
    hi: f64,
) -> (f64, LsFit) {
    if model.tone && model.rect {
        // Piecewise constant: breakpoints where a sample crosses an edge,
        // τ = n (start edge) or τ = n − len (end edge).
        let mut bp = [0.0f64; 16];
        let mut nb = 0;
        bp[nb] = lo;
        nb += 1;
        let frac_end = model.len_samples;
        let mut n = lo.floor() as i64;
        while (n as f64) <= hi.ceil() + frac_end && nb < 14 {
            for cand in [n as f64, n as f64 - frac_end] {
                if cand > lo && cand < hi && nb < 15 {
                    bp[nb] = cand;
                    nb += 1;
                }
            }
            n += 1;
        }
        bp[nb] = hi;
        nb += 1;
        let s = &mut bp[..nb];
        // Insertion sort: a handful of values, no library sort on the hot path.
        for i in 1..nb {
            let mut j = i;
            while j > 0 && s[j - 1] > s[j] {
                s.swap(j - 1, j);
                j -= 1;
            }
        }
        let mut best = (0.5 * (lo + hi), LsFit::FAILED);
        for i in 0..nb - 1 {
            if s[i + 1] - s[i] < 1e-9 {
                continue;
            }
            let mid = 0.5 * (s[i] + s[i + 1]);
            let f = eval(mid);
            if f.rss < best.1.rss {
                best = (mid, f);
            }
        }
        return best;
    }
    // Tapered, resonant or chirped: grid, then inside the grid's bracket
    // Brent's minimisation where the residual is smooth (parabolic steps
    // through the three best points, golden-section steps where a parabola
    // would not shrink the bracket fast enough), the golden-section search
    // elsewhere; both stop once the bracket is narrower than
    // [`search_width`], a fraction of the fit's own delay CRB.
    let points = grid_points(lo, hi);
    let step = (hi - lo) / (points - 1) as f64;
    let mut bi = 0;
    let mut bf = LsFit::FAILED;
    let mut grid_rss = [f64::INFINITY; GRID];
    for i in 0..points {
        let f = eval(lo + step * i as f64);
        grid_rss[i] = f.rss;
        if f.rss < bf.rss {
            bf = f;
            bi = i;
        }
    }
    let a = (lo + step * (bi as f64 - 1.0)).max(lo);
    let b = (lo + step * (bi as f64 + 1.0)).min(hi);
    // Only the two-path refinement tests how close its direct start is to
    // its bracket's edge (`REFINE_MAX_WIDTH_SAMPLES`); the other searches
    // may stop at any width up to the grid's spacing (they then still halve
    // the grid's bracket).
    let widest = if paths == 2 && which == 0 {
        REFINE_MAX_WIDTH_SAMPLES
    } else {
        step
    };
    let width = search_width(&grid_rss[..points], bi, step, &bf, widest);
    let (t, f) = if model.smooth {
        // The grid's neighbours of its best point are the bracket's ends:
        // with them Brent's first step is already the parabola's vertex.
        let seed =
            (bi > 0 && bi + 1 < points).then(|| [(a, grid_rss[bi - 1]), (b, grid_rss[bi + 1])]);
        brent(eval, a, b, lo + step * bi as f64, bf, seed, width)
    } else {
        golden(eval, a, b, width)
    };
    if f.rss <= bf.rss {
        (t, f)
    } else {
        (lo + step * bi as f64, bf)
    }
}

/// Most points of the trial-delay grid that brackets the minimum before the
/// one-dimensional search.
const GRID: usize = 9;

/// Widest spacing of the trial-delay grid, samples: a quarter sample, as
/// the 9-point grid over ± 1 sample always had. (A half-sample grid, 5
/// points, was tried in session 8: it moved the open class's RMSE/CRB on
/// the seed-2026 sweep by +1.05 %, beyond the accuracy rule's 1 %: the
/// grid picks the basin the search then refines, so its spacing changes
/// results by whole local minima, not by the search's tolerance.)
const GRID_SPACING_SAMPLES: f64 = 0.25;

/// Points of the trial-delay grid on `[lo, hi]`: spaced at most
/// `GRID_SPACING_SAMPLES` (9 over the ± 1 sample of a refinement; fewer
/// over the shorter bracket of a direct start held before its echo), at
/// least 3, at most `GRID` (the ± 3-sample re-search: 0.75 sample).
fn grid_points(lo: f64, hi: f64) -> usize {
    let gaps = ((hi - lo) / GRID_SPACING_SAMPLES).ceil();
    if gaps.is_finite() && gaps >= 2.0 {
        (gaps as usize + 1).min(GRID)
    } else {
        3
    }
}

/// Golden-section search of `eval(t).rss` on `[a, b]` until the bracket is
/// at most `width` wide, and at most 24 steps (the bracket shrinks to
/// 0.618^24 ≈ 1e-5 of its width): robust where the residual has kinks (see
/// [`PulseModel::smooth`]). The point returned and the minimum (of a
/// residual unimodal on `[a, b]`) both lie in the last bracket, so they are
/// at most `width` apart.
fn golden(eval: &impl Fn(f64) -> LsFit, a: f64, b: f64, width: f64) -> (f64, LsFit) {
    let (mut a, mut b) = (a, b);
    let gr = 0.5 * (5f64.sqrt() - 1.0);
    let mut c = b - gr * (b - a);
    let mut d = a + gr * (b - a);
    let mut fc = eval(c);
    let mut fd = eval(d);
    for _ in 0..24 {
        if b - a <= width {
            break;
        }
        if fc.rss < fd.rss {
            b = d;
            d = c;
            fd = fc;
            c = b - gr * (b - a);
            fc = eval(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + gr * (b - a);
            fd = eval(d);
        }
    }
    if fc.rss < fd.rss {
        (c, fc)
    } else {
        (d, fd)
    }
}
/// Narrowest final bracket of a delay search, samples: 4e-6 of a sample is
/// 0.15 µm of range at 40 kHz, far below any noise the fit sees, so the
/// search stops long before the residual's rounding (≈ 1e-16 relative)
/// could move it (the golden section's 24 steps from a half-sample bracket
/// end at 5e-6; Brent's tolerance per point is a quarter of it, 1e-6).
/// Used when the fit's own CRB cannot be estimated ([`search_width`]).
const REFINE_MIN_WIDTH_SAMPLES: f64 = 4e-6;

/// Widest final bracket of a two-path search of the direct start, samples.
/// The two-path refinement moves its bracket while the start found sits within
/// `BRACKET_EDGE_SAMPLES` (1e-3, `decide::rules`) of an edge: a golden
/// section whose minimum is at an edge ends 0.38 × its last width inside
/// it, Brent's search within half of it, so a width of at most 1e-3 keeps
/// that test's meaning (asserted next to it).
pub(crate) const REFINE_MAX_WIDTH_SAMPLES: f64 = 1e-3;

/// The final bracket width as a fraction of the fit's delay standard
/// deviation. The point returned and the true minimum of the residual lie
/// in the last bracket (of width `w`): the search adds at most `w` to the
/// delay's error, at most `w²` to its mean square. Kept below 1 % of the
/// CRB's variance σ_τ² that is `w ≤ 0.1 σ_τ`; the estimate of σ_τ from
/// the grid ([`search_width`]: a quarter-sample chord for the curvature,
/// the fit's residual per degree of freedom for the noise) is taken to be
/// good to a factor 2, hence 0.05.
const WIDTH_PER_DELAY_SD: f64 = 0.05;

/// The final bracket width of a refinement's search, samples, from its
/// own grid of trial delays (`rss` at spacing `step`, least at `best`):
/// `WIDTH_PER_DELAY_SD` × the delay's standard deviation, clamped to
/// [`REFINE_MIN_WIDTH_SAMPLES`, `widest`].
///
/// The CRB of the delay: with white noise of variance σ² the residual is
/// `−2σ²` × the log-likelihood (amplitudes, phases and nuisance profiled
/// out), so the Fisher information of the delay is `rss''/(2σ²)` and
/// `σ_τ² = 2σ²/rss''` (the curvature of the profiled residual at its
/// minimum). `rss''` is the second difference of the grid around its best
/// point (its inner neighbours when that is an end), σ² the best fit's
/// `rss/dof`. Where either is not a positive finite number (a failed fit, a
/// flat or concave residual) the narrowest width is used.
fn search_width(rss: &[f64], best: usize, step: f64, fit: &LsFit, widest: f64) -> f64 {
    if rss.len() < 3 {
        return REFINE_MIN_WIDTH_SAMPLES;
    }
    let i = best.clamp(1, rss.len() - 2);
    let curvature = (rss[i - 1] - 2.0 * rss[i] + rss[i + 1]) / (step * step);
    let noise_var = fit.rss / fit.dof;
    let var_tau = 2.0 * noise_var / curvature;
    if !(var_tau.is_finite() && var_tau > 0.0 && curvature > 0.0 && fit.dof > 0.0) {
        return REFINE_MIN_WIDTH_SAMPLES;
    }
    (WIDTH_PER_DELAY_SD * var_tau.sqrt()).clamp(
        REFINE_MIN_WIDTH_SAMPLES,
        widest.max(REFINE_MIN_WIDTH_SAMPLES),
    )
}

/// Most evaluations of one Brent search (it needs ≈ 8–12 on a smooth
/// residual to the narrowest width; golden-section steps alone reach it
/// from a half-sample bracket in 27).
const REFINE_MAX_STEPS: usize = 40;

/// Brent's minimisation of `eval(t).rss` on `[a, b]` from the point `x0`
/// (residual `f0`): parabolic steps through the three best points, golden
/// sections where a parabola would leave the bracket or shrink it too
/// slowly (Brent 1973, ch. 5), until the bracket is at most `width` wide
/// (the tolerance per point is `width/4`: Brent stops when
/// `|x − (a+b)/2| ≤ 2·tol − (b−a)/2`, so `b − a ≤ 4·tol`). Returns the best
/// point and its fit.
///
/// `seed`, when given, holds two points already evaluated (`(t, rss)`, no
/// lower than `f0`, e.g. the bracket's ends from a grid): they start as
/// Brent's second and third best points, and the last two steps are taken
/// as their distance from `x0`, so the first step may be parabolic
/// (without, `x0` stands for all three and the first steps are golden).
fn brent(
    eval: &impl Fn(f64) -> LsFit,
    a: f64,
    b: f64,
    x0: f64,
    f0: LsFit,
    seed: Option<[(f64, f64); 2]>,
    width: f64,
) -> (f64, LsFit) {
    const CGOLD: f64 = 0.381_966_011_250_105_1; // (3 − √5)/2
    let (mut a, mut b) = (a.min(b), a.max(b));
    let (mut x, mut w, mut v) = (x0, x0, x0);
    let (mut fx, mut fw, mut fv) = (f0.rss, f0.rss, f0.rss);
    let mut best = f0;
    let (mut d, mut e) = (0.0f64, 0.0f64);
    if let Some([p, q]) = seed {
        let (p, q) = if p.1 <= q.1 { (p, q) } else { (q, p) };
        (w, fw) = p;
        (v, fv) = q;
        (d, e) = ((w - x).abs(), (v - x).abs());
    }
    let tol1 = 0.25 * width;
    let tol2 = 2.0 * tol1;
    for _ in 0..REFINE_MAX_STEPS {
        let xm = 0.5 * (a + b);
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 {
            // The parabola through (x, fx), (w, fw), (v, fv).
            let r = (x - w) * (fx - fv);
            let q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            let mut q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let e_prev = e;
            e = d;
            let step = p / q;
            if step.is_finite()
                && p.abs() < (0.5 * q * e_prev).abs()
                && p > q * (a - x)
                && p < q * (b - x)
            {
                d = step;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol1.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fit_u = eval(u);
        let fu = fit_u.rss;
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx) = (u, fu);
            best = fit_u;
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, best)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Unit weights and the model's carrier tables over `y` (from sample
    /// 0): the parts of a test's `Region`.
    fn unit_region(model: &PulseModel, y: &[f64]) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let (sn, cn) = (0..y.len())
            .map(|m| (model.omega * m as f64).sin_cos())
            .unzip();
        (vec![1.0; y.len()], sn, cn)
    }

    #[test]
    fn noiseless_tapered_delay_and_phase_are_exact() {
        let wf = Waveform::default().with_ramps(100e-6);
        let model = PulseModel::new(wf, 40_000.0);
        for &(tau, phi) in &[(20.3, 0.4), (20.77, -2.0), (21.0, 3.0)] {
            let y: Vec<f64> = (0..70)
                .map(|n| 0.7 * wf.value_at((n as f64 - tau) / 40_000.0, phi))
                .collect();
            let (w, sn, cn) = unit_region(&model, &y);
            let reg = Region::new(&y, &w, 0.0, &sn, &cn);
            let (t, f) = refine(
                &model,
                &reg,
                [0.0; 2],
                1,
                0,
                tau.floor() - 1.0,
                tau.floor() + 2.0,
            );
            assert!((t - tau).abs() < 1e-3, "{t} vs {tau}");
            assert!((f.amp[0] - 0.7).abs() < 1e-3);
            assert!(
                wrap_pi(f.phase[0] - phi).abs() < 1e-2,
                "{} vs {phi}",
                f.phase[0]
            );
        }
    }

    #[test]
    fn rectangular_returns_interval_middle() {
        let wf = Waveform::default();
        let model = PulseModel::new(wf, 40_000.0);
        let tau = 20.3;
        let y: Vec<f64> = (0..70)
            .map(|n| wf.value_at((n as f64 - tau) / 40_000.0, 1.0))
            .collect();
        let (w, sn, cn) = unit_region(&model, &y);
        let reg = Region::new(&y, &w, 0.0, &sn, &cn);
        let (t, f) = refine(&model, &reg, [0.0; 2], 1, 0, 19.0, 22.0);
        assert_eq!(t, 20.5);
        assert!(f.rss < 1e-12);
    }

    /// The full `(np + 8)`-square normal equations of [`lsq`], built sample
    /// by sample over the whole region and solved by one Cholesky: the
    /// oracle of the Schur-complement solve.
    fn lsq_reference(model: &PulseModel, reg: &Region, taus: &[f64]) -> LsFit {
        let mut g = [[0.0f64; MAX_BASIS]; MAX_BASIS];
        let mut r = [0.0f64; MAX_BASIS];
        let (mut yy, mut wsum, mut k) = (0.0, 0.0, 0);
        let mut b = [0.0f64; MAX_BASIS];
        for m in 0..reg.y.len() {
            let w = reg.w[m];
            if w == 0.0 {
                continue;
            }
            k = basis(model, reg, taus, true, m, &mut b);
            let y = reg.y[m];
            yy += w * y * y;
            wsum += w;
            for i in 0..k {
                r[i] += w * b[i] * y;
                for j in 0..=i {
                    g[i][j] += w * b[i] * b[j];
                }
            }
        }
        let Some(x) = solve_normal(&g, &r, k) else {
            return LsFit::FAILED;
        };
        let explained: f64 = (0..k).map(|i| x[i] * r[i]).sum();
        let mut path_block = [[0.0f64; PATH_COLS]; PATH_COLS];
        for i in 0..PATH_COLS {
            path_block[i].copy_from_slice(&g[i][..PATH_COLS]);
        }
        finish(model, reg, taus, &x, explained, &path_block, yy, wsum, k)
    }

    /// The tone paths' specialised sums (one path in one pass; two with
    /// one held by [`FixedPath`]) are [`path_sums`]' to the bit, with and
    /// without the nuisance table, and so are the fits.
    #[test]
    fn specialised_sums_are_the_generic_sums_bit_for_bit() {
        use crate::rng::Rng;
        let mut rng = Rng::new(2026);
        let same = |a: &PathSums, b: &PathSums, what: &str| {
            for i in 0..4 {
                assert_eq!(a.r[i].to_bits(), b.r[i].to_bits(), "r[{i}] {what}");
                for k in 0..4 {
                    assert_eq!(
                        a.a[i][k].to_bits(),
                        b.a[i][k].to_bits(),
                        "a[{i}][{k}] {what}"
                    );
                }
                for k in 0..TREND_TERMS {
                    assert_eq!(
                        a.c[i][k].to_bits(),
                        b.c[i][k].to_bits(),
                        "c[{i}][{k}] {what}"
                    );
                }
            }
        };
        let shapes = [
            Waveform::default(),
            Waveform::default().with_ramps(100e-6),
            Waveform::default().with_envelope(Envelope::Resonator { q: 3.6 }),
            Waveform::default().with_envelope(Envelope::Resonator { q: 12.0 }),
        ];
        for (si, wf) in shapes.into_iter().enumerate() {
            for fs in [40_000.0, 96_000.0] {
                let model = PulseModel::new(wf, fs);
                let ds = model.len_samples.ceil() as usize;
                let len = 2 * ds + 40;
                let y: Vec<f64> = (0..len).map(|_| rng.gaussian()).collect();
                let w: Vec<f64> = (0..len)
                    .map(|m| if m % 13 == 4 { 0.0 } else { 1.0 })
                    .collect();
                let sn: Vec<f64> = (0..len).map(|m| (model.omega * m as f64).sin()).collect();
                let cn: Vec<f64> = (0..len).map(|m| (model.omega * m as f64).cos()).collect();
                let tab: Vec<[f64; TREND_TERMS]> = (0..len).map(|m| trend(m, len)).collect();
                for tabulated in [false, true] {
                    let mut reg = Region::new(&y, &w, 0.0, &sn, &cn);
                    reg.n0 = 3;
                    let reg = if tabulated { reg.with_trend(&tab) } else { reg };
                    for _ in 0..20 {
                        let t1 = rng.uniform_in(-3.0, (ds / 2) as f64);
                        let t2 = t1 + rng.uniform_in(0.5, ds as f64 + 10.0);
                        let what = format!("shape {si} fs {fs} tab {tabulated} {t1} {t2}");
                        let (lo, hi) = support(&model, &reg, &[t1]);
                        same(
                            &one_tone_path_sums(&model, &reg, t1, lo, hi),
                            &path_sums::<1>(&model, &reg, &[t1], lo, hi),
                            &what,
                        );
                        let (lo, hi) = support(&model, &reg, &[t1, t2]);
                        let generic = path_sums::<2>(&model, &reg, &[t1, t2], lo, hi);
                        for which in 0..2 {
                            let taus = [t1, t2];
                            let mut buf = [0.0; FIXED_PATH_SAMPLES];
                            let fixed =
                                FixedPath::new(&model, &reg, taus[1 - which], &mut buf).unwrap();
                            same(
                                &two_tone_path_sums(&model, &reg, taus[which], which, &fixed),
                                &generic,
                                &format!("{what} which {which}"),
                            );
                            let (f, o) = (
                                lsq_fixed::<true>(&model, &reg, &taus, which, &fixed),
                                lsq(&model, &reg, &taus, true),
                            );
                            assert_eq!(f.rss.to_bits(), o.rss.to_bits(), "{what}");
                            assert_eq!(f.phase[1].to_bits(), o.phase[1].to_bits(), "{what}");
                        }
                    }
                }
            }
        }
    }

    #[test]
    fn schur_solve_matches_the_full_normal_equations() {
        use crate::rng::Rng;
        use crate::waveform::Envelope;
        let mut rng = Rng::new(7);
        let chirp = Waveform {
            modulation: Modulation::LinearChirp { end_hz: 12_000.0 },
            ..Waveform::default().with_ramps(50e-6)
        };
        let shapes = [
            Waveform::default(),
            Waveform::default().with_ramps(100e-6),
            Waveform {
                envelope: Envelope::Resonator { q: 8.0 },
                ..Waveform::default()
            },
            chirp,
        ];
        for (si, wf) in shapes.into_iter().enumerate() {
            for fs in [40_000.0, 96_000.0] {
                let model = PulseModel::new(wf, fs);
                let ds = model.len_samples.ceil() as usize;
                let len = ds + ds / 2 + 30;
                let (t1, t2) = (12.3, 12.3 + 0.4 * ds as f64);
                let y: Vec<f64> = (0..len)
                    .map(|n| {
                        let x = |t: f64| (n as f64 - t) / fs;
                        0.3 * wf.value_at(x(t1), 0.7) - 0.25 * wf.value_at(x(t2), 2.1)
                            + 0.02 * (n as f64 / 9.0).sin()
                            + 0.01 * rng.gaussian()
                    })
                    .collect();
                // A few samples left out, as the impulse masks do.
                let w: Vec<f64> = (0..len)
                    .map(|m| if m % 17 == 5 { 0.0 } else { 1.0 })
                    .collect();
                let sn: Vec<f64> = (0..len).map(|m| (model.omega * m as f64).sin()).collect();
                let cn: Vec<f64> = (0..len).map(|m| (model.omega * m as f64).cos()).collect();
                let tab: Vec<[f64; TREND_TERMS]> = (0..len).map(|m| trend(m, len)).collect();
                let reg = Region::new(&y, &w, 0.0, &sn, &cn).with_trend(&tab);
                let t3 = t1 + 0.8 * ds as f64;
                let cases: [&[f64]; 7] = [
                    &[t1],
                    &[t1 + 0.37],
                    &[t1, t2],
                    &[t1 - 0.6, t2 + 0.2],
                    // Three paths (`MAX_PATHS`).
                    &[t1, t2, t3],
                    &[t1 + 0.2, t1 + 3.4, t3 - 0.3],
                    // A path wholly outside the region: singular, both fail.
                    &[len as f64 + 5.0],
                ];
                for taus in cases {
                    let (f, o) = (
                        lsq(&model, &reg, taus, true),
                        lsq_reference(&model, &reg, taus),
                    );
                    let what = format!("shape {si} fs {fs} taus {taus:?}: {f:?} vs {o:?}");
                    assert_eq!(f.rss.is_finite(), o.rss.is_finite(), "{what}");
                    if !o.rss.is_finite() {
                        continue;
                    }
                    let e = o.path_energy.max(o.rss);
                    assert!((f.rss - o.rss).abs() <= 1e-9 * e, "{what}");
                    assert!((f.path_energy - o.path_energy).abs() <= 1e-9 * e, "{what}");
                    assert_eq!(f.dof, o.dof, "{what}");
                    for i in 0..2 * taus.len() + TREND_TERMS {
                        assert!((f.coef[i] - o.coef[i]).abs() <= 1e-7, "{what}");
                    }
                }
            }
        }
    }

    /// Every number of a nuisance block, as bits.
    fn gram_bits(n: &NuisanceGram) -> Vec<u64> {
        let mut v: Vec<f64> = n.g.iter().flatten().copied().collect();
        v.extend(n.l.iter().flatten());
        v.extend(n.r.iter().chain(&n.z));
        v.extend([n.yy, n.wsum, n.diag_max, n.pivot_min]);
        v.iter().map(|x| x.to_bits()).collect()
    }

    #[test]
    fn shared_unit_gram_is_the_regions_own_block_bit_for_bit() {
        use crate::rng::Rng;
        let mut rng = Rng::new(41);
        // 5 samples: the 8-term block is singular (the factor fails).
        for len in [5usize, 40, 151] {
            let tab: Vec<_> = (0..len).map(|m| trend(m, len)).collect();
            let (sn, cn) = (vec![0.0; len], vec![0.0; len]);
            let unit = UnitGram::new(len);
            for trial in 0..4 {
                let y: Vec<f64> = (0..len).map(|_| rng.gaussian()).collect();
                let mut w = vec![1.0; len];
                // A masked sample: the region's own loop serves.
                if trial == 3 {
                    w[len / 2] = 0.0;
                }
                let own = Region::new(&y, &w, 0.0, &sn, &cn).with_trend(&tab);
                let shared = Region::new(&y, &w, 0.0, &sn, &cn)
                    .with_trend(&tab)
                    .with_unit_gram(&unit);
                assert!(shared.unit.is_some());
                assert_eq!(
                    gram_bits(own.nuisance()),
                    gram_bits(shared.nuisance()),
                    "len {len} trial {trial}"
                );
            }
            assert!(unit.gram.get().is_some(), "len {len}");
            // One of another length is not used.
            let other = UnitGram::new(len + 1);
            let y = vec![0.5; len];
            let w = vec![1.0; len];
            let r = Region::new(&y, &w, 0.0, &sn, &cn).with_unit_gram(&other);
            assert!(r.unit.is_none());
        }
    }

    #[test]
    fn lockstep_forward_solves_are_one_column_at_a_time_bit_for_bit() {
        use crate::rng::Rng;
        let mut rng = Rng::new(7);
        let len = 90;
        let tab: Vec<_> = (0..len).map(|m| trend(m, len)).collect();
        let (y, w) = (vec![0.0; len], vec![1.0; len]);
        let (sn, cn) = (vec![0.0; len], vec![0.0; len]);
        let reg = Region::new(&y, &w, 0.0, &sn, &cn).with_trend(&tab);
        let nu = reg.nuisance();
        assert!(nu.pivot_min > 0.0);
        for _ in 0..20 {
            let mut c = [[0.0f64; TREND_TERMS]; PATH_COLS];
            for col in c.iter_mut() {
                for v in col.iter_mut() {
                    *v = 10.0 * rng.gaussian();
                }
            }
            let bits = |z: &[f64; TREND_TERMS]| z.map(f64::to_bits);
            let z6 = nu.forward_columns::<PATH_COLS, PATH_COLS>(&c);
            let z2 = nu.forward_columns::<2, PATH_COLS>(&c);
            for k in 0..PATH_COLS {
                assert_eq!(bits(&z6[k]), bits(&nu.forward(&c[k])));
                let two = if k < 2 {
                    nu.forward(&c[k])
                } else {
                    [0.0; TREND_TERMS]
                };
                assert_eq!(bits(&z2[k]), bits(&two));
            }
        }
    }

    #[test]
    fn support_thresholds_reproduce_the_division() {
        let down = |v: f64| f64::from_bits(v.to_bits() - 1);
        for q in [1.0, 3.0, 3.6438130563757896, 8.0, 15.0] {
            for fs in [40_000.0, 48_000.0, 96_000.0, 44_100.0] {
                let wf = Waveform::default().with_envelope(Envelope::Resonator { q });
                let r = ResonatorWalk::new(&wf, fs).expect("a resonator walks");
                for (c, th) in [(r.support_s, r.support_x), (r.drive_s, r.drive_x)] {
                    let x = th.expect("the threshold is found");
                    assert!(x / fs >= c && down(x) / fs < c, "Q {q} fs {fs} c {c}");
                    // Every `n − τ` near the boundary compares the same way.
                    for k in 0..2000 {
                        let tau = 1234.0 + k as f64 * 0.000_731 - 0.7;
                        let n = (x + tau).floor();
                        for m in [n - 1.0, n, n + 1.0] {
                            let xm = m - tau;
                            assert_eq!(xm / fs < c, xm < x, "Q {q} fs {fs} x {xm}");
                        }
                    }
                }
            }
        }
        assert_eq!(first_at_or_above(0.0, 40_000.0), None);
        assert_eq!(first_at_or_above(1e-3, f64::INFINITY), None);
    }

    /// The flat part's thresholds give the envelope's own value to the bit,
    /// at and around every boundary.
    #[test]
    fn flat_part_walk_is_the_envelope_to_the_bit() {
        let up = |v: f64| f64::from_bits(v.to_bits() + 1);
        let down = |v: f64| f64::from_bits(v.to_bits() - 1);
        for wf in [
            Waveform::default(),
            Waveform::default().with_ramps(50e-6),
            Waveform::default().with_ramps(100e-6),
            Waveform::default().with_ramps(300e-6),
        ] {
            for fs in [40_000.0, 44_100.0, 48_000.0, 96_000.0] {
                let model = PulseModel::new(wf, fs);
                let f = model.flat.expect("a flat part");
                let mut xs: Vec<f64> = (0..4000).map(|k| k as f64 * 0.0217 - 3.0).collect();
                for b in [f.from_x, f.to_x] {
                    xs.extend([b, up(b), up(up(b))]);
                    if b > 0.0 {
                        xs.extend([down(down(b)), down(b)]);
                    }
                }
                for x in xs {
                    let mut walk = EnvWalk::new(&model);
                    let (e, o) = (walk.next(&model, x), model.env(x));
                    assert_eq!(e.to_bits(), o.to_bits(), "fs {fs} x {x}: {e} vs {o}");
                }
            }
        }
    }

    #[test]
    fn envelope_walk_matches_the_envelope() {
        for q in [1.0, 3.0, 8.0, 15.0, 50.0] {
            for fs in [40_000.0, 96_000.0] {
                let wf = Waveform::default().with_envelope(Envelope::Resonator { q });
                let model = PulseModel::new(wf, fs);
                for x0 in [-7.3, -0.25, 0.0, 0.6] {
                    let mut walk = EnvWalk::new(&model);
                    let n = (model.len_samples + 20.0) as usize;
                    for i in 0..n {
                        let x = x0 + i as f64;
                        let (e, o) = (walk.next(&model, x), model.env(x));
                        assert!((e - o).abs() <= 1e-13, "Q {q} fs {fs} x {x}: {e} vs {o}");
                        assert_eq!(e == 0.0, o == 0.0, "Q {q} fs {fs} x {x}");
                    }
                }
            }
        }
    }

    /// The two-path grid's solve as one function per pair (main at c58184f,
    /// before the per-start share was split off), for the bit-identity test.
    fn pair_reference(
        g: &GridNuisance,
        p1: &StartSums,
        p2: &StartSums,
        cross: [f64; 4],
    ) -> Option<(f64, f64)> {
        let this = g;
        let [cuu, cuv, cvu, cvv] = cross;
        let part = |p: &StartSums, k: usize| {
            let mut z = [0.0f64; TREND_TERMS];
            z.copy_from_slice(&p[5 + k * TREND_TERMS..5 + (k + 1) * TREND_TERMS]);
            z
        };
        let (u1, v1, u2, v2) = (part(p1, 0), part(p1, 1), part(p2, 0), part(p2, 1));
        let dot = |a: &[f64; TREND_TERMS], b: &[f64; TREND_TERMS]| {
            let mut acc = 0.0;
            for t in 0..TREND_TERMS {
                acc += a[t] * b[t];
            }
            acc
        };
        // The 4 × 4 Schur complement (lower triangle): direct (u, v), echo (u, v).
        let mut sc = [[0.0f64; 4]; 4];
        sc[0][0] = p1[0];
        sc[1][0] = p1[1];
        sc[1][1] = p1[2];
        sc[2][0] = cuu - dot(&u2, &u1);
        sc[2][1] = cvu - dot(&u2, &v1);
        sc[2][2] = p2[0];
        sc[3][0] = cuv - dot(&v2, &u1);
        sc[3][1] = cvv - dot(&v2, &v1);
        sc[3][2] = p2[1];
        sc[3][3] = p2[2];
        let rr = [p1[3], p1[4], p2[3], p2[4]];
        let tiny = this.scale * 1e-10;
        let nuisance_positive = this.nu.pivot_min > tiny;
        if !nuisance_positive {
            return None;
        }
        let mut l = [[0.0f64; 4]; 4];
        for i in 0..4 {
            for j in 0..=i {
                let mut v = sc[i][j];
                for p in 0..j {
                    v -= l[i][p] * l[j][p];
                }
                if i == j {
                    if v.is_nan() || v <= tiny {
                        return None;
                    }
                    l[i][i] = v.sqrt();
                } else {
                    l[i][j] = v / l[j][j];
                }
            }
        }
        let mut zp = [0.0f64; 4];
        for i in 0..4 {
            let mut v = rr[i];
            for p in 0..i {
                v -= l[i][p] * zp[p];
            }
            zp[i] = v / l[i][i];
        }
        let mut x = [0.0f64; 4];
        for i in (0..4).rev() {
            let mut v = zp[i];
            for p in i + 1..4 {
                v -= l[p][i] * x[p];
            }
            x[i] = v / l[i][i];
        }
        // Explained energy rᵀG⁻¹r = |z|² + r'ᵀS⁻¹r'.
        let explained = dot(&this.nu.z, &this.nu.z) + (0..4).map(|i| x[i] * rr[i]).sum::<f64>();
        Some(((this.nu.yy - explained).max(0.0), x[0] * x[0] + x[1] * x[1]))
    }

    #[test]
    fn grid_pair_from_its_row_is_bit_identical_to_one_solve_per_pair() {
        use crate::rng::Rng;
        let mut rng = Rng::new(66);
        let (mut solved, mut failed) = (0, 0);
        for trial in 0..300 {
            let len = 40 + (rng.uniform() * 200.0) as usize;
            let mut tt = [[0.0f64; TREND_TERMS]; TREND_TERMS];
            let mut ty = [0.0f64; TREND_TERMS];
            let mut yy = 0.0;
            for m in 0..len {
                let t = trend(m, len);
                let y = rng.uniform() - 0.5;
                yy += y * y;
                for i in 0..TREND_TERMS {
                    ty[i] += t[i] * y;
                    for j in 0..=i {
                        tt[i][j] += t[i] * t[j];
                    }
                }
            }
            let Some(mut g) = GridNuisance::new(&tt, &ty, yy) else {
                continue;
            };
            let mut start = |rng: &mut Rng| {
                let mut p: StartSums = [0.0; 5 + 2 * TREND_TERMS];
                for v in p.iter_mut() {
                    *v = rng.uniform() - 0.5;
                }
                // Own energies: mostly well above the projections, some
                // (every 7th trial) near-singular.
                let e = if trial % 7 == 0 { 1e-9 } else { 5.0 };
                p[0] = e + rng.uniform();
                p[2] = e + rng.uniform();
                g.project(&mut p);
                p
            };
            let (p1, p2) = (start(&mut rng), start(&mut rng));
            let cross = [0.0; 4].map(|_: f64| rng.uniform() - 0.5);
            let old = pair_reference(&g, &p1, &p2, cross);
            let new = g
                .row(&p1)
                .and_then(|row| g.pair_in_row(&row, &p1, &p2, cross));
            let bits = |r: Option<(f64, f64)>| r.map(|(a, b)| (a.to_bits(), b.to_bits()));
            assert_eq!(bits(old), bits(new), "trial {trial}");
            if old.is_some() {
                solved += 1;
            } else {
                failed += 1;
            }
        }
        // Both the solved and the failing branches were compared.
        assert!(
            solved > 100 && failed > 10,
            "{solved} solved, {failed} failed"
        );
    }

    #[test]
    fn refinement_stops_within_a_twentieth_of_the_crb() {
        use crate::rng::Rng;
        let mut rng = Rng::new(11);
        let fs = 40_000.0;
        let sigma = 0.02;
        let (mut worst, mut worst_excess) = (0.0f64, 0.0f64);
        for wf in [
            Waveform::default().with_ramps(100e-6),
            Waveform::default().with_envelope(Envelope::Resonator { q: 4.0 }),
            Waveform::default().with_envelope(Envelope::Resonator { q: 12.0 }),
        ] {
            let model = PulseModel::new(wf, fs);
            assert!(!model.rect);
            for trial in 0..300 {
                let tau = 20.0 + rng.uniform();
                let phi = 6.0 * rng.uniform();
                // 5 to 40 dB per sample over the pulse (A²/2σ²).
                let amp = [0.05, 0.2, 1.0, 3.0][trial % 4];
                let len = 40 + (wf.support_s() * fs).ceil() as usize;
                let y: Vec<f64> = (0..len)
                    .map(|n| amp * wf.value_at((n as f64 - tau) / fs, phi) + sigma * rng.gaussian())
                    .collect();
                let (w, sn, cn) = unit_region(&model, &y);
                let reg = Region::new(&y, &w, 0.0, &sn, &cn);
                let eval = |t: f64| lsq(&model, &reg, &[t], true);
                let (lo, hi) = (tau.floor() - 1.0, tau.floor() + 2.0);
                let (tb, fb) = refine(&model, &reg, [0.0; 2], 1, 0, lo, hi);
                // The same grid, then the search to the narrowest width.
                let (a, b, x0, best, step) = grid_bracket(&eval, lo, hi);
                let (tg, fg) = if model.smooth {
                    brent(&eval, a, b, x0, best, None, REFINE_MIN_WIDTH_SAMPLES)
                } else {
                    golden(&eval, a, b, REFINE_MIN_WIDTH_SAMPLES)
                };
                let (tg, fg) = if fg.rss <= best.rss {
                    (tg, fg)
                } else {
                    (x0, best)
                };
                // The delay's CRB at this offset and phase (no clipping).
                let crb = crate::ranging::crb::clipped_arrival_time_std_at_samples(
                    &wf,
                    fs,
                    tau.fract(),
                    phi,
                    amp,
                    sigma,
                    f64::INFINITY,
                );
                let off = (tb - tg).abs() / crb;
                worst = worst.max(off);
                worst_excess = worst_excess.max((fb.rss - fg.rss) / (sigma * sigma));
                // The bound is `WIDTH_PER_DELAY_SD` of the estimated σ_τ,
                // good to a factor 2 (0.1 CRB); measured at most 0.016 CRB
                // (the point returned is usually well inside the last
                // bracket), asserted at 0.03.
                assert!(
                    off <= 0.03,
                    "{:?} trial {trial}: {tb} vs {tg}, CRB {crb}",
                    wf.envelope
                );
                assert!((tb - tg).abs() <= step, "{:?} trial {trial}", wf.envelope);
                // Its residual exceeds the least by a negligible share of σ²
                // (the likelihood ratio's log by half of it; measured at most
                // 0.0038 σ², where a resonator's start crossing a sample puts
                // a kink at the minimum, asserted at 0.01 σ²).
                assert!(
                    fb.rss - fg.rss <= 0.01 * sigma * sigma,
                    "{:?} trial {trial}: excess {} σ², off {off} CRB, {tb} vs {tg}, amp {amp}",
                    wf.envelope,
                    (fb.rss - fg.rss) / (sigma * sigma)
                );
            }
        }
        eprintln!(
            "largest |refined − converged| / CRB: {worst:.4}, residual excess {worst_excess:.4} σ²"
        );
    }

    /// `refine`'s grid over `[lo, hi]` and the bracket around its best
    /// point: `(a, b, best point, its fit, grid step)`.
    fn grid_bracket(eval: &impl Fn(f64) -> LsFit, lo: f64, hi: f64) -> (f64, f64, f64, LsFit, f64) {
        let points = grid_points(lo, hi);
        let step = (hi - lo) / (points - 1) as f64;
        let grid: Vec<LsFit> = (0..points).map(|i| eval(lo + step * i as f64)).collect();
        let bi = (0..points).fold(0, |b, i| if grid[i].rss < grid[b].rss { i } else { b });
        let (a, b) = (
            (lo + step * (bi as f64 - 1.0)).max(lo),
            (lo + step * (bi as f64 + 1.0)).min(hi),
        );
        (a, b, lo + step * bi as f64, grid[bi], step)
    }

    #[test]
    fn brent_and_golden_find_the_same_smooth_minimum() {
        use crate::rng::Rng;
        let mut rng = Rng::new(11);
        let wf = Waveform::default().with_ramps(100e-6);
        let model = PulseModel::new(wf, 40_000.0);
        assert!(model.smooth);

        for trial in 0..200 {
            let tau = 20.0 + rng.uniform();
            let phi = 6.0 * rng.uniform();
            let y: Vec<f64> = (0..72)
                .map(|n| {
                    0.2 * wf.value_at((n as f64 - tau) / 40_000.0, phi) + 0.02 * rng.gaussian()
                })
                .collect();
            let (w, sn, cn) = unit_region(&model, &y);
            let reg = Region::new(&y, &w, 0.0, &sn, &cn);
            let eval = |t: f64| lsq(&model, &reg, &[t], true);
            let (lo, hi) = (tau.floor() - 1.0, tau.floor() + 2.0);
            // Both searches to the narrowest width on the grid's bracket.
            let (a, b, x0, best, _) = grid_bracket(&eval, lo, hi);
            let (tb, fb) = brent(&eval, a, b, x0, best, None, REFINE_MIN_WIDTH_SAMPLES);
            let (tg, fg) = golden(&eval, a, b, REFINE_MIN_WIDTH_SAMPLES);
            assert!(fb.rss <= fg.rss * (1.0 + 1e-12), "trial {trial}");
            assert!((tb - tg).abs() < 2e-5, "trial {trial}: {tb} vs {tg}");
        }
    }

    #[test]
    fn wrap() {
        assert!((wrap_pi(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_pi(-PI) - PI).abs() < 1e-12);
        assert_eq!(wrap_pi(f64::NAN), 0.0);
    }
}
