//! The decision's rules and every constant behind them, each with its
//! derivation: a false-alarm (or false-rejection) probability, a physical
//! bound, or, where no derivation exists, a name ending in `_EMPIRICAL`
//! and a comment saying what it does (`docs/ranging.md`, "Decision
//! chain", lists them all).

use crate::ranging::fit::TREND_TERMS;
use crate::waveform::Waveform;

/// Coarse outputs sampled for the noise median, at most. In noise the
/// coarse power is exponential with mean μ; the median of n samples has a
/// relative standard deviation of 1/(√n·ln 2): 9 % (0.4 dB on the
/// threshold) at n = 256, while the pulse, echoes and clicks occupy a few
/// percent of the window and move the median by about as much.
pub(super) const NOISE_SUBSAMPLE: usize = 256;
/// Capacity of the median's buffer beyond `NOISE_SUBSAMPLE` (the stride
/// keeps the count ≤ `NOISE_SUBSAMPLE`; never used, kept so the capacity
/// test in `coarse_noise` never binds).
pub(super) const NOISE_SUBSAMPLE_SLACK: usize = 8;
/// Segments used for the raw-sample noise variance: their median ignores
/// up to 4 segments holding a pulse, an echo or a click.
pub(super) const NOISE_SEGMENTS: usize = 10;
/// Length of each segment, samples: 64 − 8 nuisance terms leave 56
/// degrees of freedom, a relative standard deviation of √(2/56) = 19 % per
/// segment, ≈ 7 % for the median of 10.
pub(super) const SEGMENT_LEN: usize = 64;
/// Longest impulsive transient (a snapping-shrimp click), s: a fit whose
/// explained energy sits mostly in this span is rejected.
pub(super) const BURST_S: f64 = 1e-4;
/// Most of the paths' explained energy allowed in one `BURST_S` stretch.
/// Bounded by the physics to (½, 1): a pulse's energy is spread over its
/// length (≤ 10 % in 0.1 ms of a 1 ms pulse), each edge of a
/// near-cancelling pair holds at most ½ of what the pair explains, a
/// click's fit holds all of it in one stretch up to the noise. The value
/// inside that interval is not derived. (Session 9, by arithmetic: a
/// rectangular pair, echo −g at d samples, pulse L samples, puts at most
/// 1/(1 + g² + (1−g)²(L−d)/d) of its model energy in one edge, ≤ 0.53 at
/// L = 40 for d = 2–4 and any g ≤ 1; a derived threshold needs that
/// share's spread under noise at the two-path SNR floor, and the clicks'
/// on the other side: a Monte Carlo not done.)
pub(super) const MAX_BURST_SHARE_EMPIRICAL: f64 = 0.8;
/// Capacity of the per-sample ring over `BURST_S`, samples: `BURST_S·fs`
/// up to 640 kHz (beyond, the stretch is capped at 64 samples).
pub(super) const BURST_RING: usize = 64;
/// Shortest echo delay of the two-path model, s: the shortest surface-echo
/// delay issue 8 states (item 2: "arriving 0.05–0.6 ms after the direct
/// path"). Two near-equal paths of opposite sign closer than that cancel
/// into the pulse's derivative, short transients at its edges that can fit
/// a click; the model need not cover them.
pub(super) const MIN_ECHO_DELAY_S: f64 = 5e-5;

/// [`MIN_ECHO_DELAY_S`] in whole samples at `fs` (grid and refinement):
/// rounded down, so the stated delay itself is on the grid, and at least
/// one sample (a delay of none is one path). 2 at 40 and 48 kHz, 4 at
/// 96 kHz. The rate is taken 1e-3 high before rounding down: a sample
/// clock within 1 000 ppm of its nominal rate (ten times a crystal's
/// tolerance; `track` hands the core a drift-corrected rate, 39 996.5 Hz
/// for the trial fixture's −87 ppm) gets the nominal rate's delay, not one
/// sample less.
pub(super) fn min_echo_delay_samples(fs: f64) -> f64 {
    (MIN_ECHO_DELAY_S * fs * (1.0 + 1e-3)).floor().max(1.0)
}

/// Samples of the unit pulse beyond the coarse output's span (never read:
/// `Coarse::naive` at lag 0 reads `span` samples; the pad only keeps a
/// lag rounding from reading past the pulse's end).
pub(super) const UNIT_PAD_SAMPLES: usize = 8;

/// Carrier phase of the unit pulse whose coarse output calibrates the
/// coarse amplitude (any phase: the coarse power is phase-invariant).
pub(super) const UNIT_PHASE_RAD: f64 = 0.3;

/// A sample more than this many times the 75th percentile of |y| over the
/// candidate is an impulse: over a region the pulse fills, that percentile
/// of a tone is A·sin(3π/8) ≈ 0.92·A; no sample of one path exceeds A, of
/// two adding 2A ≈ 2.2× the percentile, so 4× leaves room for a region the
/// pulse fills only in part.
pub(super) const IMPULSE_OVER_Q75: f64 = 4.0;

/// ... and more than this many times the amplitude the detection implies:
/// two paths adding in phase reach 2× it; the factor 1.5 more covers the
/// coarse amplitude's own error at the detection threshold (13 dB: the
/// noise moves the coarse amplitude by about 1/√(2·20) ≈ 16 % rms, so the
/// further 50 % is 3.2σ of it, exceeded with probability ≈ 8e-4 at the
/// threshold and less above it; session 9 corrected "> 6σ").
pub(super) const PATHS_PEAK_MAX: f64 = 3.0;

/// Shape tolerance (share of the fitted energy) when the fit region holds
/// clipped samples: a tone saturated at 1/r of its peak leaves, after the
/// best linear fit of the tone, a residual of 2.4 / 5.4 / 9.8 / 12.6 % of
/// the fitted energy at r = 1.5 / 2 / 3 / 4 (the range goes to
/// 4× full scale); 0.3 is more than twice the 4× figure, for the edges and
/// the nuisance terms the clipped part also leaks into.
pub(super) const CLIPPED_SHAPE_TOLERANCE: f64 = 0.3;

/// The guards may hold this share of the shape tolerance's energy beyond
/// their noise quantile (1 % at the default 5 %: 0.05 % of the pulse
/// energy, the ramp-shape mismatch a guard sample next to the pulse sees).
pub(super) const GUARD_SHARE_OF_TOLERANCE: f64 = 0.01;

/// The quarter test's allowance beyond its χ²(8) quantile: half the shape
/// tolerance (per-quarter amplitudes can take up at most the whole
/// mismatch, which the total residual test already bounds by `tol`).
pub(super) const QUARTER_SHARE_OF_TOLERANCE: f64 = 0.5;

/// Most onsets of carrier energy verified by fits per earlier-onset search
/// (each costs a single-path and up to two two-path fits; a direct path
/// nearly cancelled by its echo gives one or two, clicks the rest).
pub(super) const MAX_ONSET_TRIES: usize = 4;

/// Least share of the coarse detection's amplitude the fitted paths carry
/// (effective amplitude): at the 13 dB threshold the coarse amplitude's
/// noise is ≈ 16 % rms, so a fit explaining the candidate's pulse keeps
/// far more than half; a click whose samples were masked, or a burst the
/// model fits poorly, keeps less.
pub(super) const FIT_COARSE_SHARE: f64 = 0.5;

/// Residual margin, in units of σ², within which two-path grid pairs count
/// as tied: a likelihood ratio of e^-4.5, the 3σ interval of one parameter
/// (Δχ² = 9: two pairs differing only by noise exceed it with probability
/// 0.27 %).
pub(super) const GRID_TIE: f64 = 9.0;

/// A refined start this close to its bracket's edge, samples, sits on it
/// (a two-path delay search ends in a bracket at most
/// `fit::REFINE_MAX_WIDTH_SAMPLES` wide, the point it returns at most 0.38
/// of that from an edge the minimum is on, `fit::refine`): the optimum
/// lies beyond, and the bracket moves.
pub(super) const BRACKET_EDGE_SAMPLES: f64 = 1e-3;
const _: () = assert!(0.382 * crate::ranging::fit::REFINE_MAX_WIDTH_SAMPLES < BRACKET_EDGE_SAMPLES);

/// Least drop in residual, in units of σ², for which a two-path fit
/// replaces an accepted single path whose residual is above the noise:
/// twice the 1e-4 quantile of χ² with 4 degrees of freedom (23.5; the
/// echo's complex amplitude and delay, and the direct start it moves).
/// Under a lone pulse a pair's drop exceeds 48 σ² with probability
/// 9.4e-10, ≈ 3e-7 over the few hundred delay pairs the grid tries.
pub(super) const LR_MARGIN: f64 = 48.0;

/// Least drop in residual, in units of σ², for which a third path is
/// added to a strong pair that failed the shape check: the same margin
/// as `LR_MARGIN`. Under a true pair the third path's drop is a χ² of its
/// complex amplitude (2 degrees of freedom) maximised over its start;
/// counting the start and the re-refined starts of the others as two
/// more, it exceeds 48 σ² with probability 9.4e-10, ≈ 4e-7 over the at
/// most a few hundred integer starts searched (`max_delta`).
pub(super) const THIRD_PATH_LR_MARGIN: f64 = LR_MARGIN;

/// Rule "a third path beats the pair": on the same samples the three-path
/// residual is below the pair's by `THIRD_PATH_LR_MARGIN` σ².
pub(super) fn third_path_beats_pair(three_rss: f64, pair_rss: f64, sigma2: f64) -> bool {
    three_rss < pair_rss - THIRD_PATH_LR_MARGIN * sigma2
}

/// Rule "the nearer echo is the surface's": of a direct path and two
/// echoes (starts `taus`, start-referred phases `phase`, the direct
/// path's first), the echo nearer the direct path is inverted,
/// `cos(φ_k − φ_0) < 0`. The three-path model is for a direct path, a
/// surface echo a few samples behind it and a bottom echo inside or just
/// after the pulse; the sea surface is a pressure-release boundary whose
/// coherent reflection coefficient has a negative real part (−1 when flat;
/// roughness scales it by `exp(−2k²h²sin²θ)` but keeps its sign), so its
/// echo's phase is the direct path's + π. An "echo" a couple of samples
/// behind the direct path and in phase with it (the two cancelling into
/// a click's transients) is no surface echo: sweep seed 1 index 1958, a
/// click fitted 46 m before the pulse. (A hydrophone nearer the bottom
/// than the surface hears the bottom echo first: that geometry is left to
/// the pair's model.)
pub(super) fn nearer_echo_inverted(taus: &[f64], phase: &[f64]) -> bool {
    if taus.len() < 3 || phase.len() < 3 {
        return false;
    }
    let k = if taus[1] <= taus[2] { 1 } else { 2 };
    (phase[k] - phase[0]).cos() < 0.0
}

/// Coordinate rounds of the three-path refinement (each start within ±1
/// sample, the others held): the second settles the starts the first
/// moved together (a direct path and an echo that overlap); not a
/// threshold, a search effort.
pub(super) const THIRD_PATH_REFINE_ROUNDS: usize = 2;

/// Grid points per sample of the three-path refinement's first pass (the
/// second refines the best by the same factor, to 1/64 sample: 0.24 mm
/// at 96 kHz, 0.15 mm at 160 kHz, far below the range's CRB): a search
/// resolution, not a threshold.
pub(super) const THIRD_PATH_GRID: usize = 8;

/// Share of the detection threshold a fit found by a search must explain
/// on its own: the coarse peak that raised the candidate carried the
/// threshold, and a pulse whose fit explains half of it (−3 dB) still
/// stands out of the window's noise (a noise peak that crossed the
/// threshold is left with about the noise's own χ²(2) energy). A
/// confirmation must explain the whole confirm threshold: the band's other
/// lags are noise it competed with.
pub(super) const SEARCH_EVIDENCE_SHARE: f64 = 0.5;

/// Rule "a residual to test": a least-squares fit of `paths` paths (two
/// coefficients each, the carrier's quadratures) and the `TREND_TERMS`
/// nuisance terms over `samples` samples leaves `samples − (2·paths +
/// TREND_TERMS)` degrees of freedom. With none left it passes through every
/// sample (noise or pulse alike: residual 0), so no rule on the residual
/// can test it; a region cut by the loaded region's edges to that many
/// samples or fewer is not fitted (`Rule::ShortRegion`). (Replaces a bare
/// 4-sample floor; `fit::lsq` clamps `dof` to ≥ 1, which would otherwise
/// pass a zero residual.)
pub(super) fn region_holds_a_residual(samples: usize, paths: usize) -> bool {
    samples > 2 * paths + TREND_TERMS
}

/// Segments of a single path's pulse whose complex amplitudes the quarter
/// test compares (χ²(2·QUARTERS) under a true pulse). A quarter of a 1 ms
/// pulse is 0.25 ms: a 0.2–0.6 ms burst (issue 8's range) leaves at least
/// one quarter empty, and one of 0.75 ms still one quarter.
pub(super) const QUARTERS: usize = 4;

/// Most samples one outlier refit leaves out (the mask's index buffer): a
/// snapping-shrimp click of `BURST_S` is 4–10 samples at 40–96 kHz, 19 at
/// 192 kHz; 64 covers three of them at the highest rate.
pub(super) const MAX_OUTLIERS: usize = 64;

/// Least SNR (linear, `A²/2σ²` per sample) of the direct path an earlier
/// onset must carry: 6 dB, the lowest SNR the ranging goals cover (issue
/// 8: "from 6 dB up"); the onset group's own threshold is a false-alarm
/// probability (`onset_threshold_db`), this is the specification's floor,
/// not a derivation. (Session 9: needed, without it harbour false fixes
/// rise on both sweeps, 155 → 170 on seed 1; a noise quantile is no
/// substitute, a noise-only fit over L samples having A²/2σ² ~ χ²(2)/L,
/// 1e-4 quantile 0.46 at L = 40: it keeps out clicks with real energy,
/// and a derivation needs the onset fit's SNR under the click model.)
pub(super) const ONSET_MIN_SNR_EMPIRICAL: f64 = 4.0;

/// Groups (carrier periods) before the accepted arrival at which the
/// earlier-onset search stops: the arrival's own leading edge fills the
/// group holding its start and, shifted by up to a period of start
/// uncertainty, the one before.
pub(super) const ONSET_STOP_GROUPS: f64 = 2.0;

/// A two-path fit that replaces an accepted single path may put the
/// direct start at most this many samples after the single path's (the
/// echo explains the misfit behind it; a direct start moved later is the
/// echo taken for the direct path). The value is not derived. (Session 9:
/// needed, without it seed 1's p95 rises 2.2 % in shallow stated water;
/// tying it to the refinement reach assumed a single path never starts
/// before the direct path, false noise-free: an in-phase echo 2 samples
/// behind puts the best single path 2.3 samples early, 6 for a Q 8
/// resonator. A derivation needs the spread of the two-path minus
/// single-path start under a true pair at the two-path SNR floor.)
pub(super) const TWO_PATH_MAX_LATER_EMPIRICAL: f64 = 1.0;

/// Samples either side of an accepted single path over which the best
/// single path on a two-path region is re-searched: the single path's
/// refinement reach (`spans::SINGLE_REFINE_SAMPLES`) and one neighbouring
/// sample interval.
pub(super) const SINGLE_RESEARCH_SAMPLES: f64 = 3.0;

/// Largest log-weight of a neighbouring interval in the rectangular
/// tone's posterior mean: e^40 ≈ 2e17 stays finite and takes all the
/// weight from the centre's (1) to within 1e-17, as the unclamped weight
/// would.
pub(super) const MAX_LOG_WEIGHT: f64 = 40.0;

/// Power floor of a matched-filter lobe, as a share of its local maximum:
/// the lobe of a candidate is followed while the power stays above it
/// (−3 dB, the lobe's half-power points); a dip below it separates two
/// arrivals. Not derived from a probability. (A derivation: the share
/// below which one pulse's coarse power at the 13 dB threshold dips within
/// half a pulse of its top with probability 1e-4, per envelope; not
/// computed in session 9.)
pub(super) const LOBE_FLOOR_SHARE_EMPIRICAL: f32 = 0.5;

/// Numerical floors (never decision thresholds): a Gram determinant below
/// `SINGULAR_REL` × its squared trace is singular (f64 resolves 2.2e-16;
/// 1e-12 leaves four orders for the sums' rounding) ...
pub(super) const SINGULAR_REL: f64 = 1e-12;
/// ... a noise power below `POWER_FLOOR` is taken as this (far below the
/// quantisation noise of a 16-bit capture, (2^-15)²/12 ≈ 7.8e-11, so it
/// binds only on digital silence) ...
pub(super) const POWER_FLOOR: f64 = 1e-30;
/// ... and an energy or tolerance denominator below `DENOM_FLOOR` is
/// taken as this (a unit pulse's energy is ≥ 0.5 sample, a tolerance
/// ≥ 0: the floor only keeps a zero from dividing).
pub(super) const DENOM_FLOOR: f64 = 1e-9;
/// The shape tolerance's floor in the guard allowance's ratio.
pub(super) const TOL_FLOOR: f64 = 1e-6;

/// Standard-normal quantile of the shape checks' false-rejection rate
/// (1e-4 per check: a true pulse fails one of the three noise tests about
/// once in 3 000 fits).
pub(crate) const SHAPE_Z: f64 = 3.719;

/// Upper `SHAPE_Z` quantile of a χ² with `n` degrees of freedom
/// (Wilson–Hilferty; within 1.5 % for n ≥ 3). A residual of `n` noise
/// samples exceeds `σ²·chi2_upper(n)` with probability 1e-4. (A normal
/// approximation, `n + 4·√(2n)`, rejected 0.2 % of true pulses in the
/// 10-sample guards.)
pub(super) fn chi2_upper(n: f64) -> f64 {
    let n = n.max(1.0);
    let h = 2.0 / (9.0 * n);
    n * (1.0 - h + SHAPE_Z * h.sqrt()).powi(3)
}

/// The least share of its model energy a two-path fit leaves in its
/// residual, `R/E`, when the pair (two pulses `wf`, `d` samples apart at
/// `fs`, each with its own complex amplitude) is fitted by least squares
/// to a rectangular tone burst as long as the pair's drive, `len + d`
/// samples (`len` the pulse's drive): an interferer, a tone keyed on and
/// off, whose carrier phase is free (the least over it).
///
/// Rectangular pulse, continuous, in complex baseband, `f = d/len`: by
/// symmetry both amplitudes are equal, `a = B/(2 − f)`, the residual is
/// `R = len·B²·f(1 − f)/(2 − f)` and the model energy (the overlap counted
/// as `(2a)²`, as `LsFit::path_energy` does) `E = 2·len·B²/(2 − f)`, so
/// `R/E = f(1 − f)/2`. Sampled, that holds where the overlap is a whole or
/// half number of carrier periods; between, the two quadratures' overlap
/// lets the fit do up to ~30 % better, and a shaped pulse fits the burst's
/// keyed edges worse: hence the sampled least squares on the pulse itself.
///
/// The burst's phase `φ` enters linearly (`y(φ) = cos φ·y₀ + sin φ·y₁`),
/// so `R` and `E` are quadratic forms in `(cos φ, sin φ)` and their least
/// ratio is the smaller generalised eigenvalue of the two 2 × 2 forms.
pub(crate) fn burst_pair_misfit(wf: &Waveform, fs: f64, d: usize) -> f64 {
    use core::f64::consts::FRAC_PI_2;
    let delay = d as f64;
    let burst = Waveform::tone(wf.carrier_hz, wf.duration_s + delay / fs);
    let n = (wf.support_s() * fs).ceil() as usize + d + 1;
    let (mut g, mut r, mut yy) = ([[0.0f64; 4]; 4], [[0.0f64; 4]; 2], [[0.0f64; 2]; 2]);
    for i in 0..n {
        let (t0, t1) = (i as f64 / fs, (i as f64 - delay) / fs);
        let b = [
            wf.value_at(t0, 0.0),
            wf.value_at(t0, FRAC_PI_2),
            wf.value_at(t1, 0.0),
            wf.value_at(t1, FRAC_PI_2),
        ];
        let y = [burst.value_at(t0, 0.0), burst.value_at(t0, FRAC_PI_2)];
        for k in 0..2 {
            for l in 0..2 {
                yy[k][l] += y[k] * y[l];
            }
        }
        for p in 0..4 {
            for k in 0..2 {
                r[k][p] += b[p] * y[k];
            }
            for q in 0..=p {
                g[p][q] += b[p] * b[q];
            }
        }
    }
    let scale = g[0][0].max(g[2][2]);
    let solve = |k: usize| crate::ranging::fit::cholesky_solve(&g, &r[k], 4, scale);
    let (Some(x0), Some(x1)) = (solve(0), solve(1)) else {
        // (d = 0: the two paths are one.)
        return 0.0;
    };
    // Projections' inner products `p_k·p_l = x_kᵀ r_l`; the residuals are
    // orthogonal to them, so `r_k·r_l = y_k·y_l − p_k·p_l`.
    let dot = |x: &[f64; 4], l: usize| (0..4).map(|p| x[p] * r[l][p]).sum::<f64>();
    let e = [[dot(&x0, 0), dot(&x0, 1)], [dot(&x1, 0), dot(&x1, 1)]];
    let e01 = 0.5 * (e[0][1] + e[1][0]);
    let m = [
        [yy[0][0] - e[0][0], yy[0][1] - e01],
        [yy[0][1] - e01, yy[1][1] - e[1][1]],
    ];
    // det(M − λ·E) = 0: a·λ² + b·λ + c.
    let a = e[0][0] * e[1][1] - e01 * e01;
    let b = -(m[0][0] * e[1][1] + m[1][1] * e[0][0] - 2.0 * m[0][1] * e01);
    let c = m[0][0] * m[1][1] - m[0][1] * m[0][1];
    if a <= DENOM_FLOOR * e[0][0].max(e[1][1]).powi(2) {
        return 0.0;
    }
    let disc = (b * b - 4.0 * a * c).max(0.0);
    ((-b - disc.sqrt()) / (2.0 * a)).max(0.0)
}

/// The longest echo delay, samples, up to `cap`, the two-path fit may take
/// for the pulse `wf` at `fs` and shape tolerance `tol`: every delay from
/// half the pulse's drive up to it leaves a keyed tone burst as long as
/// the pair more than `tol` of its energy ([`burst_pair_misfit`]), so the
/// shape check rejects such a burst, noise-free. (At the drive's length a
/// rectangular pair is a burst two pulses long, exactly; at half of it the
/// misfit is 1/8, so from `tol ≥ 1/8` on a rectangular pulse's delay is
/// held there. Longer bursts differ from the pair beyond its ends, where
/// the guards see them: `guard_quiet`.) At the default 0.05 the 1 ms
/// rectangular tone is held to 34 samples at 40 kHz, 41 at 48 kHz and 83
/// at 96 kHz; a shaped pulse (raised-cosine edges of 0.3 ms, a resonator)
/// never fits the burst's keyed edges that well, and keeps `cap`.
pub(crate) fn burst_safe_delay(wf: &Waveform, fs: f64, tol: f64, cap: usize) -> usize {
    let half = ((wf.duration_s * fs).round().max(1.0) as usize).div_ceil(2);
    (half + 1..=cap)
        .find(|&d| burst_pair_misfit(wf, fs, d) <= tol)
        .map_or(cap, |d| d - 1)
}

/// Rule "explained down to the noise": the residual `rss` of a fit with
/// `dof` degrees of freedom is within the noise's χ²(dof) 1e-4 quantile
/// (σ²·`chi2_upper`) plus `allowance` (the shape tolerance × the fitted
/// energy: the template's mismatch to a real pulse). A 0.2–0.6 ms burst
/// leaves ≥ 40 % of its energy unexplained, a click almost all of it.
pub(super) fn residual_within_noise(rss: f64, dof: f64, sigma2: f64, allowance: f64) -> bool {
    rss <= sigma2 * chi2_upper(dof) + allowance
}

/// Rule "silent guards": the residual energy `e` over the `n` guard
/// samples before the first path (or after the last) is within their
/// noise's χ²(n) 1e-4 quantile plus `allowance`. A burst longer than the
/// modelled paths (2–10 ms interferers) leaves its energy there. No guard
/// samples: nothing to test.
pub(super) fn guard_quiet(e: f64, n: f64, sigma2: f64, allowance: f64) -> bool {
    n < 1.0 || e <= sigma2 * chi2_upper(n) + allowance
}

/// Rule "a pulse is not a click": of the energy the fitted paths explain
/// (`explained`), at most `MAX_BURST_SHARE_EMPIRICAL` may sit in the densest
/// `BURST_S` stretch (`densest`). A pulse's energy is spread over its
/// length (over both edges when an echo cancels its middle: each edge
/// holds at most the edge's share, ≤ ½ of what the pair explains), a
/// broadband click's (snapping shrimp, ≤ 0.1 ms) sits in one stretch, and
/// two near-cancelling paths can fit a click with their edges.
pub(super) fn energy_spread_like_a_pulse(explained: f64, densest: f64) -> bool {
    explained.is_finite() && explained > 0.0 && densest <= MAX_BURST_SHARE_EMPIRICAL * explained
}

/// Rule "a weak pair is two edges, not two clicks": a two-path fit below
/// the two-path floor (a weak pair, `weak_pair_min_snr_db`) is a tone
/// cancelled to its edges by an inverted echo a whole carrier period
/// behind, each edge as long as the echo's delay; its explained energy
/// (`explained`) must not sit in the two densest disjoint `BURST_S`
/// stretches (`two_densest`) beyond `MAX_BURST_SHARE_EMPIRICAL`, the share
/// the one-stretch rule allows ([`energy_spread_like_a_pulse`]). Two
/// clicks a pulse length apart fill the pair's two edges, each within one
/// stretch; a cancelled tone's edges longer than a click (the weak pair's
/// delay is, [`weak_pair_allowed`]) spread over more.
pub(super) fn edges_spread_like_a_pulse(explained: f64, two_densest: f64) -> bool {
    energy_spread_like_a_pulse(explained, two_densest)
}

/// Rule "a weak pair's floor": a two-path fit whose direct path is below
/// the two-path floor may still be taken when it reaches `weak_min_snr`
/// ([`two_path_min_snr`] of `weak_pair_min_snr_db`) and its echo lies more
/// than a click (`burst_len` samples, `BURST_S`) behind its direct path
/// (`delay` samples): edges no longer than a click are each a click's
/// shape, and only the full floor tells such a pair from clicks.
pub(super) fn weak_pair_allowed(
    direct: f64,
    sigma2: f64,
    weak_min_snr: f64,
    delay: f64,
    burst_len: f64,
) -> bool {
    delay > burst_len && two_path_strong_enough(direct, sigma2, weak_min_snr)
}

/// Rule "one complex amplitude": `q[j]` holds the normal equations
/// `[Σu², Σuv, Σv², Σu·r, Σv·r]` of the residual `r` on the path basis over
/// quarter `j` of a single path. The drop in residual that a separate
/// complex amplitude per quarter would give is χ²(8)-distributed under a
/// true pulse; above its 1e-4 quantile plus `allowance` the candidate is a
/// shorter burst, another carrier (±3 %) or a transient.
pub(super) fn amplitude_constant_over_quarters(
    q: &[[f64; 5]; 4],
    sigma2: f64,
    allowance: f64,
) -> bool {
    let mut gain = 0.0;
    for g in q {
        let det = g[0] * g[2] - g[1] * g[1];
        // A quarter without samples (masked) or with a singular basis
        // has no amplitude of its own to test.
        if det > SINGULAR_REL * (g[0] + g[2]).powi(2) && det > 0.0 {
            gain += (g[2] * g[3] * g[3] - 2.0 * g[1] * g[3] * g[4] + g[0] * g[4] * g[4]) / det;
        }
    }
    gain <= sigma2 * chi2_upper(2.0 * QUARTERS as f64) + allowance
}

/// Whether the two-path grid's best direct start `r1` lies inside the
/// searched starts `lo1 ..`: on the earliest start the residual may still
/// fall further before it (the onset the grid was centred on was late, e.g.
/// on the edge where an echo re-emerges after cancelling the direct path's
/// middle), so the start is not located and the fit is not accepted (the
/// caller retries from the first significant leading edge). Measured on
/// the shallow-water draws of `tests/ranging_scenarios.rs` (seed 1004): a
/// direct path put 3.5 samples late on the grid's first start, accepted
/// with a residual of 385 σ² over 57 degrees of freedom, within the 5 %
/// shape tolerance.
pub(super) fn start_bracketed(r1: i64, lo1: i64) -> bool {
    r1 > lo1
}

/// Rule "the fit carries the coarse peak": the fitted paths' effective
/// amplitude `eff` (their energy as one pulse's) is at least
/// `FIT_COARSE_SHARE` of the amplitude the coarse detection implies. A
/// click whose samples were masked, or a burst the model fits poorly,
/// keeps less.
pub(super) fn carries_coarse_peak(eff: f64, a_coarse: f64) -> bool {
    eff >= FIT_COARSE_SHARE * a_coarse
}

/// Rule "the direct path carries its share": the direct path of a
/// two-path fit is at least 1/`PATHS_PEAK_MAX` of the coarse amplitude
/// `a_coarse`. The bound `PATHS_PEAK_MAX` puts on a sample, read the other
/// way: an echo carries at most the direct path's amplitude
/// (|reflection coefficient| ≤ 1, and its longer path is weaker), so the
/// matched filter of the pair, at any lag, is at most twice the direct
/// path's (noise-free; `direct_share_bound_is_twice_the_direct_path`), and
/// the coarse amplitude's own error at the 13 dB threshold adds the factor
/// 1.5. A coarse peak more than 3× the direct path is something else (a
/// click or burst the "direct path" only touches). (Replaces a share of
/// 0.2, whose factor 2.5 beyond the physical 2 was not derived; session 9
/// sweeps: unchanged within the accuracy rule, `docs/ranging.md`.)
pub(super) fn direct_carries_share(direct: f64, a_coarse: f64) -> bool {
    direct * PATHS_PEAK_MAX >= a_coarse
}

/// Rule "evidence": a fit of amplitude `amp` over a pulse of `len`
/// samples explains the pulse energy `snr·len/2` (in units of the noise
/// variance, those of the coarse power over its noise mean); it must reach
/// `share` of the candidate threshold `ratio`.
pub(super) fn explains_threshold(amp: f64, sigma2: f64, len: f64, share: f64, ratio: f64) -> bool {
    let snr = amp * amp / (2.0 * sigma2);
    snr * len / 2.0 >= share * ratio
}

/// Samples of the pulse at which `two_path_min_snr_db` is stated: the
/// default 1 ms drive at 40 kHz.
pub(super) const TWO_PATH_REFERENCE_SAMPLES: f64 = 40.0;

/// The per-sample SNR floor (linear) of "strong enough for two paths" for
/// a drive of `pulse_samples` samples: the floor `min_snr_db` holds for
/// [`TWO_PATH_REFERENCE_SAMPLES`], and elsewhere the same pulse energy
/// `E/σ² = SNR·N`. What tells a true overlap from a burst fitted as one is
/// the energy of the edge a burst lacks over the noise, not the SNR per
/// sample: at 96 kHz a 10 dB pulse carries 2.4 times the energy it
/// carries at 40 kHz (a per-sample floor rejected true overlaps at 96 kHz
/// that the residual test resolves: sweep seed 1, index 1933, 9.3 dB).
pub(super) fn two_path_min_snr(min_snr_db: f32, pulse_samples: f64) -> f64 {
    10f64.powf(min_snr_db as f64 / 10.0) * TWO_PATH_REFERENCE_SAMPLES
        / pulse_samples.max(DENOM_FLOOR)
}

/// Rule "strong enough for two paths": the direct path's SNR
/// (`A²/2σ²`) reaches `min_snr` ([`two_path_min_snr`] of
/// `two_path_min_snr_db`): below it a short burst (a direct path and a
/// near-cancelling "echo" one burst-length later) fits about as well as a
/// true overlap.
pub(super) fn two_path_strong_enough(direct: f64, sigma2: f64, min_snr: f64) -> bool {
    direct * direct / (2.0 * sigma2) >= min_snr
}

/// Rule "an onset carries the group's energy": the direct path it fits is
/// at least `ONSET_MIN_SNR_EMPIRICAL` above the noise per sample.
pub(super) fn onset_strong(amp: f64, sigma2: f64) -> bool {
    amp * amp / 2.0 >= ONSET_MIN_SNR_EMPIRICAL * sigma2
}

/// Rule "two paths beat one": on the same samples, the two-path residual
/// `two_rss` (of `two_dof` degrees of freedom) is below the best single
/// path's `one_rss` by `LR_MARGIN` σ², explains the samples down to the
/// noise's 1e-4 quantile (a misfit neither model explains keeps the single
/// path), and puts the direct start `tau` at most
/// `TWO_PATH_MAX_LATER_EMPIRICAL` after the single path's `single_tau`.
pub(super) fn two_paths_beat_one(
    two_rss: f64,
    two_dof: f64,
    one_rss: f64,
    tau: f64,
    single_tau: f64,
    sigma2: f64,
) -> bool {
    two_rss < one_rss - LR_MARGIN * sigma2
        && two_rss <= sigma2 * chi2_upper(two_dof)
        && tau <= single_tau + TWO_PATH_MAX_LATER_EMPIRICAL
}

/// Rule "not a late echo of the previous ping": the earliest arrival of a
/// window starting at `start_s` is after the previous window's arrival,
/// its pulse's support and `echo_guard_s` (reverberation of the previous
/// ping; `DetectionConfig::echo_guard_s`).
pub(super) fn earliest_arrival_s(
    start_s: f64,
    prev_arrival_s: Option<f64>,
    support_s: f64,
    echo_guard_s: f64,
) -> f64 {
    match prev_arrival_s {
        Some(p) => start_s.max(p + support_s + echo_guard_s),
        None => start_s,
    }
}

/// The rules a candidate can fail, as [`Trace`] counts them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Rule {
    /// The fit did not solve (singular, or a non-finite residual).
    NotFinite,
    /// The region, cut to the loaded samples, leaves the fit no degree of
    /// freedom (`region_holds_a_residual`).
    ShortRegion,
    /// "Explained down to the noise" (`residual_within_noise`).
    Residual,
    /// "Silent guards" (`guard_quiet`).
    Guards,
    /// "A pulse is not a click" (`energy_spread_like_a_pulse`).
    ClickLike,
    /// "A weak pair is two edges, not two clicks"
    /// (`edges_spread_like_a_pulse`).
    ClickPair,
    /// "One complex amplitude" (`amplitude_constant_over_quarters`).
    Quarters,
    /// "Evidence" (`explains_threshold` at the mode's share).
    Evidence,
    /// "The fit carries the coarse peak" (`carries_coarse_peak`).
    CoarsePeak,
    /// "The direct path carries its share" (`direct_carries_share`).
    DirectShare,
    /// Two-path fit below `two_path_min_snr_db`.
    TwoPathSnr,
    /// "Two paths beat one" (`two_paths_beat_one`).
    TwoPathNotBetter,
    /// The two-path grid's start is not bracketed (`start_bracketed`).
    StartEarlier,
    /// An earlier onset's fit too weak (`onset_strong`).
    OnsetWeak,
    /// An accepted fit outside `[earliest_s, end_s)` (`Call::admits`).
    OutsideWindow,
    /// Every noise segment clipped: no trustworthy shape check.
    NoiseClipped,
    /// A three-path fit whose echo nearer the direct path is not inverted
    /// (`nearer_echo_inverted`).
    EchoNotInverted,
}

impl Rule {
    /// Number of rules.
    pub const COUNT: usize = Rule::EchoNotInverted as usize + 1;
}

/// The hypothesis that decided an arrival.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Hypothesis {
    /// One path (the pulse alone).
    OnePath,
    /// A direct path and one overlapping echo.
    DirectAndEcho,
    /// A direct path, an inverted surface echo and a later echo
    /// (`Decider::third_path`).
    DirectAndTwoEchoes,
    /// An onset of carrier energy before the accepted candidate (a direct
    /// path its echo nearly cancels).
    EarlierOnset,
    /// An onset of carrier energy inside a band the other channels point to.
    BandOnset,
}

/// What one decision did (reset at every call; counters only, so the
/// decision never depends on it): the candidates it tried, how often each
/// rule rejected a fit, and the hypothesis that decided the arrival.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(crate) struct Trace {
    pub candidates: u32,
    pub rejected: [u32; Rule::COUNT],
    pub decided_by: Option<Hypothesis>,
}

impl Trace {
    /// Counts a rejection by `rule`.
    #[inline]
    pub fn reject(&mut self, rule: Rule) {
        let n = &mut self.rejected[rule as usize];
        *n = n.saturating_add(1);
    }

    /// How often `rule` rejected a fit.
    #[cfg(test)]
    pub fn count(&self, rule: Rule) -> u32 {
        self.rejected[rule as usize]
    }
}
