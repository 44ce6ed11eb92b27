//! Sinkhorn scaling of a positive kernel on the support (the initial point of §4.2).

use serde::{Deserialize, Serialize};

use crate::error::ProjectionError;
use crate::pattern::SparsePattern;
use crate::transport::{transport_polytope_violation, validate_transport};

/// Options of [`sinkhorn_scale`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SinkhornOptions {
    /// Stop when the max marginal residual is `≤ tol` (right-hand sides are 1). Default `1e-10`.
    pub tol: f64,
    /// Max row+column scaling rounds before [`ProjectionError::NotConverged`]. Default `10_000`.
    pub max_iter: usize,
    /// Relative tolerance of the mass consistency check `Σ s_M = Σ s_N`. Default `1e-11`.
    pub mass_tol: f64,
}

impl Default for SinkhornOptions {
    fn default() -> Self {
        Self {
            tol: 1e-10,
            max_iter: 10_000,
            mass_tol: 1e-11,
        }
    }
}

/// Result of [`sinkhorn_scale`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SinkhornResult {
    /// `U = diag(r) K diag(c)` on the pattern (length nnz, CSC order).
    pub values: Vec<f64>,
    /// Row scales `r` (length m).
    pub row_scale: Vec<f64>,
    /// Column scales `c` (length n).
    pub col_scale: Vec<f64>,
    /// Scaling rounds performed.
    pub iterations: usize,
    /// Final max marginal residual.
    pub violation: f64,
}

/// Sinkhorn–Knopp scaling on a sparse support: finds `U = diag(r) K diag(c)` with
/// `Σ_j U_ij s_N[j] = 1` for every row and `Σ_i U_ij s_M[i] = 1` for every column (the
/// constraints of eq. 20), alternating `c_j = 1 / Σ_i K_ij r_i s_M[i]` and
/// `r_i = 1 / Σ_j K_ij c_j s_N[j]`. Cost O(nnz) per round; the number of rounds grows with the
/// support's graph diameter and when the only feasible couplings vanish on some support entries
/// (then convergence is sublinear).
///
/// Inputs: `k_values` (length nnz, CSC order) `≥ 0` and finite, every row and column with a
/// positive entry; `s_n`, `s_m` strictly positive with equal sums.
///
/// # Errors
/// The data checks of [`crate::project_transport_polytope`]; [`ProjectionError::EmptyRow`] /
/// [`ProjectionError::EmptyColumn`] also for rows/columns whose kernel entries are all zero;
/// [`ProjectionError::InvalidWeight`] for a negative kernel entry;
/// [`ProjectionError::NotConverged`] after `max_iter` rounds.
pub fn sinkhorn_scale(
    pattern: &SparsePattern,
    s_n: &[f64],
    s_m: &[f64],
    k_values: &[f64],
    opts: &SinkhornOptions,
) -> Result<SinkhornResult, ProjectionError> {
    validate_transport(pattern, s_n, s_m, opts.mass_tol)?;
    pattern.check_values("k_values", k_values)?;
    for (index, &value) in k_values.iter().enumerate() {
        if !(value.is_finite() && value >= 0.0) {
            return Err(ProjectionError::InvalidWeight {
                what: "k_values",
                index,
                value,
                requirement: "finite and >= 0",
            });
        }
    }
    let (m, n) = (pattern.nrows(), pattern.ncols());
    let rows = pattern.row_idx();
    for j in 0..n {
        if pattern.col_range(j).all(|q| k_values[q] == 0.0) {
            return Err(ProjectionError::EmptyColumn { col: j });
        }
    }
    let mut row_has = vec![false; m];
    for (q, &k) in k_values.iter().enumerate() {
        if k > 0.0 {
            row_has[rows[q] as usize] = true;
        }
    }
    if let Some(row) = row_has.iter().position(|&h| !h) {
        return Err(ProjectionError::EmptyRow { row });
    }
    let mut r = vec![1.0; m];
    let mut c = vec![1.0; n];
    let mut acc = vec![0.0; m];
    let mut iterations = 0;
    let mut violation = f64::INFINITY;
    while iterations < opts.max_iter {
        iterations += 1;
        // Columns exact.
        for j in 0..n {
            let s: f64 = pattern
                .col_range(j)
                .map(|q| {
                    let i = rows[q] as usize;
                    k_values[q] * r[i] * s_m[i]
                })
                .sum();
            c[j] = 1.0 / s;
        }
        // Row sums with the new column scales, then rows exact.
        acc.fill(0.0);
        for j in 0..n {
            let w = c[j] * s_n[j];
            for q in pattern.col_range(j) {
                acc[rows[q] as usize] += k_values[q] * w;
            }
        }
        for i in 0..m {
            r[i] = 1.0 / acc[i];
        }
        // Column residuals after the row update (rows are exact now).
        violation = 0.0;
        for j in 0..n {
            let s: f64 = pattern
                .col_range(j)
                .map(|q| {
                    let i = rows[q] as usize;
                    k_values[q] * r[i] * s_m[i]
                })
                .sum();
            violation = violation.max((c[j] * s - 1.0).abs());
        }
        if !violation.is_finite() {
            break;
        }
        if violation <= opts.tol {
            let mut values = vec![0.0; pattern.nnz()];
            for j in 0..n {
                for q in pattern.col_range(j) {
                    values[q] = r[rows[q] as usize] * k_values[q] * c[j];
                }
            }
            let violation = transport_polytope_violation(pattern, s_n, s_m, &values);
            return Ok(SinkhornResult {
                values,
                row_scale: r,
                col_scale: c,
                iterations,
                violation,
            });
        }
    }
    Err(ProjectionError::NotConverged {
        violation,
        iterations,
    })
}
