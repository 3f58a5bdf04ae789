//! The decision's rules and every constant behind them, each with its
//! derivation: a false-alarm (or false-rejection) probability, a physical
//! bound, or, where no derivation exists, a name ending in `_EMPIRICAL`
//! and a comment saying what it does (`docs/ranging.md`, "Decision
//! chain", lists them all).

/// Coarse outputs sampled for the noise median, at most.
pub(super) const NOISE_SUBSAMPLE: usize = 256;
/// Segments used for the raw-sample noise variance.
pub(super) const NOISE_SEGMENTS: usize = 10;
/// Length of each segment, samples.
pub(super) const SEGMENT_LEN: usize = 64;
/// Longest impulsive transient (a snapping-shrimp click), s: a fit whose
/// explained energy sits mostly in this span is rejected.
pub(super) const BURST_S: f64 = 1e-4;
/// Most of the paths' explained energy allowed in one `BURST_S` stretch.
pub(super) const MAX_BURST_SHARE: f64 = 0.8;
/// Capacity of the per-sample ring over `BURST_S` (samples; caps very high rates).
pub(super) const BURST_RING: usize = 64;
/// Shortest echo delay of the two-path model, samples (grid and refinement).
pub(super) const MIN_ECHO_DELAY_SAMPLES: f64 = 2.0;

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
/// noise moves the coarse amplitude by about 1/√(2·20) ≈ 16 % rms, so 1.5×
/// is > 6σ of it).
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

/// Least share of the coarse detection's amplitude the direct path of an
/// accepted two-path fit carries. An echo of a near-cancelling pair carries
/// at most the direct path's amplitude (|reflection coefficient| ≤ 1, and
/// its longer path is weaker), and where they overlap the pair's sum is at
/// most twice the direct path: a coarse peak that is ≥ 5× the direct path
/// is something else (a click or burst the "direct path" only touches).
/// Kept from the code before (`0.2·a_coarse`): 1/5 allows two near-equal
/// paths adding in phase (2×) with a factor 2.5 for the coarse peak's noise
/// and the matched filter's mismatch to the sum.
pub(super) const DIRECT_SHARE: f64 = 0.2;

/// Residual margin, in units of σ², within which two-path grid pairs count
/// as tied (a likelihood ratio of e^-4.5).
pub(super) const GRID_TIE: f64 = 9.0;

/// Least drop in residual, in units of σ², for which a two-path fit
/// replaces an accepted single path whose residual is above the noise:
/// the 1e-5 quantile of χ² with 4 degrees of freedom (the echo's complex
/// amplitude and delay, and the direct start it moves), doubled for the
/// hundreds of delay pairs the grid tries.
pub(super) const LR_MARGIN: f64 = 48.0;

/// Share of the detection threshold a fit found by a search must explain
/// on its own: the coarse peak that raised the candidate carried the
/// threshold, and a pulse whose fit explains half of it (−3 dB) still
/// stands out of the window's noise (a noise peak that crossed the
/// threshold is left with about the noise's own χ²(2) energy). A
/// confirmation must explain the whole confirm threshold: the band's other
/// lags are noise it competed with.
pub(super) const SEARCH_EVIDENCE_SHARE: f64 = 0.5;

/// Standard-normal quantile of the shape checks' false-rejection rate
/// (1e-4 per check: a true pulse fails one of the three noise tests about
/// once in 3 000 fits).
pub(super) const SHAPE_Z: f64 = 3.719;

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
/// (`explained`), at most `MAX_BURST_SHARE` may sit in the densest
/// `BURST_S` stretch (`densest`). A pulse's energy is spread over its
/// length (over both edges when an echo cancels its middle: each edge
/// holds at most the edge's share, ≤ ½ of what the pair explains), a
/// broadband click's (snapping shrimp, ≤ 0.1 ms) sits in one stretch, and
/// two near-cancelling paths can fit a click with their edges.
pub(super) fn energy_spread_like_a_pulse(explained: f64, densest: f64) -> bool {
    explained.is_finite() && explained > 0.0 && densest <= MAX_BURST_SHARE * explained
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
        if det > 1e-12 * (g[0] + g[2]).powi(2) && det > 0.0 {
            gain += (g[2] * g[3] * g[3] - 2.0 * g[1] * g[3] * g[4] + g[0] * g[4] * g[4]) / det;
        }
    }
    gain <= sigma2 * chi2_upper(8.0) + allowance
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
