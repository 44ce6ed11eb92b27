//! Projection onto the weighted multi-simplex (the partial-matching constraints, eq. 23).

use std::sync::Arc;

use crate::error::ProjectionError;
use crate::pattern::{SparsePattern, check_len};
use crate::projection::{
    Breakpoint, Projection, ProjectionInfo, check_finite, column_blocks, max_over_column_blocks,
    simplex_tau,
};

/// Validates weights for the multi-simplex: finite, `≥ 0`, every column with an entry of
/// positive weight.
fn validate_multisimplex(p: &SparsePattern, w: &[f64]) -> Result<(), ProjectionError> {
    check_len("weights_m", p.nrows(), w.len())?;
    for (index, &value) in w.iter().enumerate() {
        if !(value.is_finite() && value >= 0.0) {
            return Err(ProjectionError::InvalidWeight {
                what: "weights_m",
                index,
                value,
                requirement: "finite and >= 0",
            });
        }
    }
    for j in 0..p.ncols() {
        let rows = p.col_rows(j);
        if rows.is_empty() {
            return Err(ProjectionError::EmptyColumn { col: j });
        }
        if rows.iter().all(|&i| w[i as usize] == 0.0) {
            return Err(ProjectionError::ZeroWeights { col: j });
        }
    }
    Ok(())
}

/// The projection itself, after validation: thresholds into `tau`, values into `out`, one
/// pass over each block of columns (the threshold of a column, then its values).
fn project_columns(p: &SparsePattern, w: &[f64], v: &[f64], out: &mut [f64], tau: &mut [f64]) {
    let rows = p.row_idx();
    let ptr = p.col_ptr();
    column_blocks(ptr, out, tau, |cols, o, t| {
        let base = ptr[cols.start];
        let mut bp: Vec<Breakpoint> = Vec::new();
        for (j, tj) in cols.zip(t) {
            bp.clear();
            for q in p.col_range(j) {
                let wi = w[rows[q] as usize];
                if wi > 0.0 {
                    bp.push((v[q] / wi, wi * v[q], wi * wi));
                }
            }
            *tj = simplex_tau(&mut bp, 1.0);
            for q in p.col_range(j) {
                o[q - base] = (v[q] - *tj * w[rows[q] as usize]).max(0.0);
            }
        }
    });
}

fn multisimplex_violation(p: &SparsePattern, w: &[f64], u: &[f64]) -> f64 {
    if u.len() != p.nnz() {
        return f64::INFINITY;
    }
    let rows = p.row_idx();
    let block = |cols: std::ops::Range<usize>| {
        let mut viol: f64 = 0.0;
        for j in cols {
            let mut s = 0.0;
            for q in p.col_range(j) {
                if !u[q].is_finite() {
                    return f64::INFINITY;
                }
                s += w[rows[q] as usize] * u[q];
                viol = viol.max(-u[q]);
            }
            viol = viol.max((s - 1.0).abs());
        }
        viol
    };
    max_over_column_blocks(p.ncols(), block).max(0.0)
}

/// Euclidean projection onto the weighted multi-simplex on a pattern: for every column `j`
/// independently,
///
/// `minimize ‖u − v_j‖²  s.t.  u ≥ 0,  Σ_i w_i u_i = 1`  over the column's support,
///
/// i.e. the partial-matching constraints `U ≥ 0, Uᵀ s_M = 1` of eq. 23 with `w = s_M` (with
/// `w = 1` it is the standard multi-simplex `Ω ≥ 0, Ωᵀ1 = 1` in the paper's Ω variable).
/// The solution is `u_i = max(0, v_i − τ_j w_i)` with τ_j found exactly by sorting the
/// breakpoints `v_i / w_i`; entries with `w_i = 0` are unconstrained by the equality and get
/// `max(0, v_i)`. Cost O(nnz log nnz_col), one pass; exact up to rounding (residual ~1e-15).
///
/// Inputs: `weights_m` of length m (`≥ 0`), `v` and `out` of length nnz (CSC order).
///
/// # Errors
/// Length mismatches, non-finite `v`, negative/non-finite weights,
/// [`ProjectionError::EmptyColumn`], [`ProjectionError::ZeroWeights`].
pub fn project_weighted_multisimplex(
    pattern: &SparsePattern,
    weights_m: &[f64],
    v: &[f64],
    out: &mut [f64],
) -> Result<ProjectionInfo, ProjectionError> {
    validate_multisimplex(pattern, weights_m)?;
    pattern.check_values("v", v)?;
    pattern.check_values("out", out)?;
    check_finite("v", v)?;
    let mut tau = vec![0.0; pattern.ncols()];
    project_columns(pattern, weights_m, v, out, &mut tau);
    Ok(ProjectionInfo {
        iterations: 1,
        inner_iterations: 0,
        violation: multisimplex_violation(pattern, weights_m, out),
    })
}

/// Stateful [`Projection`] onto the weighted multi-simplex (see
/// [`project_weighted_multisimplex`]): validates the pattern and weights once, keeps the
/// thresholds τ_j of the last call.
#[derive(Debug, Clone)]
pub struct MultiSimplexProjection {
    pattern: Arc<SparsePattern>,
    weights: Vec<f64>,
    tau: Vec<f64>,
}

impl MultiSimplexProjection {
    /// Builds the projection for `pattern` with row weights `weights_m` (length m, `≥ 0`;
    /// `s_M` for eq. 23).
    ///
    /// # Errors
    /// As [`project_weighted_multisimplex`] for the pattern and weights.
    pub fn new(pattern: Arc<SparsePattern>, weights_m: Vec<f64>) -> Result<Self, ProjectionError> {
        validate_multisimplex(&pattern, &weights_m)?;
        let tau = vec![0.0; pattern.ncols()];
        Ok(Self {
            pattern,
            weights: weights_m,
            tau,
        })
    }

    /// The pattern.
    pub fn pattern(&self) -> &Arc<SparsePattern> {
        &self.pattern
    }

    /// The row weights.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// The thresholds τ_j (Lagrange multipliers of the column constraints) of the last call.
    pub fn thresholds(&self) -> &[f64] {
        &self.tau
    }
}

impl Projection for MultiSimplexProjection {
    fn project(&mut self, v: &[f64], out: &mut [f64]) -> Result<ProjectionInfo, ProjectionError> {
        self.pattern.check_values("v", v)?;
        self.pattern.check_values("out", out)?;
        check_finite("v", v)?;
        project_columns(&self.pattern, &self.weights, v, out, &mut self.tau);
        Ok(ProjectionInfo {
            iterations: 1,
            inner_iterations: 0,
            violation: multisimplex_violation(&self.pattern, &self.weights, out),
        })
    }

    fn violation(&self, u: &[f64]) -> f64 {
        multisimplex_violation(&self.pattern, &self.weights, u)
    }
}
