//! The [`Projection`] trait shared by the constraint sets, and segment helpers.

use serde::{Deserialize, Serialize};

use crate::error::ProjectionError;

/// What a projection call did.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProjectionInfo {
    /// Outer iterations (sweeps) performed; 1 for the one-pass multi-simplex projection, 0 when
    /// a warm-started transport projection was already feasible.
    pub iterations: usize,
    /// Inner iterations (conjugate-gradient steps of the transport projection's Newton
    /// method); 0 for methods without an inner solver.
    pub inner_iterations: usize,
    /// Max constraint violation of the returned point (see [`Projection::violation`]).
    pub violation: f64,
}

/// A Euclidean projection onto a closed convex set of value vectors on a fixed
/// [`SparsePattern`](crate::SparsePattern) (entries off the pattern are fixed at zero).
///
/// Implementations may keep state between calls (the transport projection warm-starts from its
/// previous dual variables), hence `&mut self`.
pub trait Projection {
    /// Writes the projection of `v` into `out` (both of length nnz).
    ///
    /// # Errors
    /// [`ProjectionError`] on malformed input, an infeasible set or non-convergence.
    fn project(&mut self, v: &[f64], out: &mut [f64]) -> Result<ProjectionInfo, ProjectionError>;

    /// Max constraint violation of `u`: the largest absolute residual of the equality
    /// constraints (all have right-hand side 1, so this is also the relative residual) or of
    /// `u ≥ 0` (the most negative entry, negated), whichever is larger. Returns `f64::INFINITY`
    /// if `u` has the wrong length or is not finite.
    fn violation(&self, u: &[f64]) -> f64;
}

/// One breakpoint of the weighted-simplex threshold search: `(v/w, w·v, w²)`.
pub(crate) type Breakpoint = (f64, f64, f64);

/// Solves `Σ_k w_k max(0, v_k − τ w_k) = target` for τ, given the breakpoints
/// `(v_k/w_k, w_k v_k, w_k²)` of the entries with `w_k > 0`; the buffer is sorted in place.
///
/// `g(τ) = Σ w_k max(0, v_k − τ w_k)` is continuous, piecewise linear and strictly decreasing
/// where positive; with the breakpoints `t_(1) ≥ t_(2) ≥ …` sorted descending, on
/// `[t_(k+1), t_(k)]` it equals `S1_k − τ S2_k` (prefix sums of `w v` and `w²`), so the root is
/// `τ_k = (S1_k − target)/S2_k` for the first `k` with `τ_k ≥ t_(k+1)`. Exact up to rounding;
/// O(K log K). Precondition (checked by callers): `bp` non-empty, `target > 0`.
pub(crate) fn simplex_tau(bp: &mut [Breakpoint], target: f64) -> f64 {
    bp.sort_unstable_by(|x, y| y.0.total_cmp(&x.0));
    let (mut s1, mut s2) = (0.0, 0.0);
    for k in 0..bp.len() {
        s1 += bp[k].1;
        s2 += bp[k].2;
        let tau = (s1 - target) / s2;
        if k + 1 == bp.len() || tau >= bp[k + 1].0 {
            return tau;
        }
    }
    // Unreachable for non-empty input: the last k always returns.
    f64::NAN
}

/// Computes `out[k] = f(k, scratch)` for every segment, in parallel with the `rayon` feature.
/// Each segment is independent, so the result does not depend on the thread count.
pub(crate) fn map_segments<F>(out: &mut [f64], f: F)
where
    F: Fn(usize, &mut Vec<Breakpoint>) -> f64 + Sync + Send,
{
    #[cfg(feature = "rayon")]
    {
        use rayon::prelude::*;
        out.par_iter_mut()
            .enumerate()
            .for_each_init(Vec::new, |s, (k, o)| *o = f(k, s));
    }
    #[cfg(not(feature = "rayon"))]
    {
        let mut s = Vec::new();
        for (k, o) in out.iter_mut().enumerate() {
            *o = f(k, &mut s);
        }
    }
}

/// Columns per block of [`column_blocks`]: large enough that a block outweighs its scheduling.
const COLUMN_BLOCK: usize = 2048;

/// Consecutive ranges of [`COLUMN_BLOCK`] of the `n` columns (the last one shorter).
fn column_block_ranges(n: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    (0..n)
        .step_by(COLUMN_BLOCK)
        .map(move |j0| j0..(j0 + COLUMN_BLOCK).min(n))
}

/// Calls `f(cols, out_cols, per_col)` for consecutive blocks of [`COLUMN_BLOCK`] columns:
/// `out_cols` holds the entries of those columns in `out` (CSC order, so `out_cols[0]` is
/// entry `col_ptr[cols.start]`) and `per_col` their values in `per_column` (one per column),
/// in parallel with the `rayon` feature. `f` must compute each value from its own inputs only,
/// so the result does not depend on the thread count (nor on the blocking). Preconditions
/// (those of a [`SparsePattern`](crate::SparsePattern)'s `col_ptr`): `col_ptr[0] == 0`,
/// nondecreasing, `out.len() == col_ptr[n]`, `per_column.len() == n`.
pub(crate) fn column_blocks<F>(col_ptr: &[usize], out: &mut [f64], per_column: &mut [f64], f: F)
where
    F: Fn(std::ops::Range<usize>, &mut [f64], &mut [f64]) + Sync,
{
    let n = col_ptr.len().saturating_sub(1);
    let mut blocks = Vec::with_capacity(n.div_ceil(COLUMN_BLOCK));
    let (mut rest, mut rest_cols) = (out, per_column);
    for cols in column_block_ranges(n) {
        let (o, tail) = rest.split_at_mut(col_ptr[cols.end] - col_ptr[cols.start]);
        let (c, tail_cols) = rest_cols.split_at_mut(cols.len());
        blocks.push((cols, o, c));
        (rest, rest_cols) = (tail, tail_cols);
    }
    #[cfg(feature = "rayon")]
    {
        use rayon::prelude::*;
        blocks
            .into_par_iter()
            .for_each(|(cols, o, c)| f(cols, o, c));
    }
    #[cfg(not(feature = "rayon"))]
    {
        for (cols, o, c) in blocks {
            f(cols, o, c);
        }
    }
}

/// The largest of `f(cols)` over the blocks of [`column_block_ranges`], in parallel with the
/// `rayon` feature (a maximum does not depend on the order it is taken in; `-∞` for no
/// columns).
pub(crate) fn max_over_column_blocks<F>(n: usize, f: F) -> f64
where
    F: Fn(std::ops::Range<usize>) -> f64 + Sync,
{
    #[cfg(feature = "rayon")]
    {
        use rayon::prelude::*;
        column_block_ranges(n)
            .collect::<Vec<_>>()
            .into_par_iter()
            .map(&f)
            .reduce(|| f64::NEG_INFINITY, f64::max)
    }
    #[cfg(not(feature = "rayon"))]
    {
        column_block_ranges(n)
            .map(f)
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Index of the first non-finite value, if any.
pub(crate) fn first_non_finite(v: &[f64]) -> Option<usize> {
    v.iter().position(|x| !x.is_finite())
}

pub(crate) fn check_finite(what: &'static str, v: &[f64]) -> Result<(), ProjectionError> {
    match first_non_finite(v) {
        Some(index) => Err(ProjectionError::NonFinite { what, index }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tau_solves_the_threshold_equation() {
        let v = [0.3, 1.2, -0.5, 0.9];
        let w = [1.0, 2.0, 0.5, 1.5];
        let mut bp: Vec<Breakpoint> = v
            .iter()
            .zip(&w)
            .map(|(&v, &w)| (v / w, w * v, w * w))
            .collect();
        let tau = simplex_tau(&mut bp, 1.0);
        let g: f64 = v
            .iter()
            .zip(&w)
            .map(|(&v, &w)| w * (v - tau * w).max(0.0))
            .sum();
        assert!((g - 1.0).abs() < 1e-14, "g = {g}");
    }
}
