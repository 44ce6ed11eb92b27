//! The squared partiality hinge (eq. 22) on the row masses.

use std::sync::Arc;

use optim::SparsePattern;

use crate::error::Result;

use super::{Term, check_areas};

/// The partiality penalty of eq. 22 on the row masses `r_a = (U s_N)_a`, **squared** so the
/// energy stays C¹ (FISTA needs a Lipschitz gradient; the plain hinge `(r − 1)_+` has a kink
/// exactly on the constraint `r = 1` that the full problem enforces):
///
/// `H = Σ_a s_M[a] (r_a − 1)_+²`,  `∂H/∂U_ab = 2 s_M[a] s_N[b] (r_a − 1)_+`.
///
/// Used with the multi-simplex constraints of eq. 23 (columns only). With `two_sided` it is the
/// quadratic penalty `Σ_a s_M[a] (r_a − 1)²` of **soft row marginals** (named `"row_mass"`):
/// the full problem of eq. 20 with the row constraints `U s_N = 1` relaxed into a penalty,
/// which is feasible on any support with non-empty columns (used when the transport polytope
/// on the support is empty). Cost O(nnz).
#[derive(Debug, Clone)]
pub struct HingeTerm {
    pattern: Arc<SparsePattern>,
    s_n: Vec<f64>,
    s_m: Vec<f64>,
    r: Vec<f64>,
    two_sided: bool,
    mu: Vec<f64>,
}

impl HingeTerm {
    /// Builds the term.
    ///
    /// # Errors
    /// [`CouplingError::InvalidInput`](crate::CouplingError::InvalidInput) for inconsistent sizes.
    pub fn new(pattern: Arc<SparsePattern>, s_n: Vec<f64>, s_m: Vec<f64>) -> Result<Self> {
        check_areas(&pattern, &s_n, &s_m)?;
        let m = pattern.nrows();
        Ok(Self {
            pattern,
            s_n,
            s_m,
            r: vec![0.0; m],
            two_sided: false,
            mu: Vec::new(),
        })
    }

    /// The two-sided variant `Σ_a s_M[a] ((r_a − 1)² + μ_a (r_a − 1))` (soft row marginals),
    /// with multipliers `μ` starting at zero and updated by [`Term::update_multipliers`]: with
    /// weight γ this is the augmented Lagrangian of the row constraints `r = 1` with penalty
    /// parameter 2γ and Lagrange multipliers `γ μ_a s_M[a]`, so alternating minimization and
    /// `μ ← μ + 2 (r − 1)` (the method of multipliers) drives the rows to exactness without
    /// γ → ∞.
    ///
    /// # Errors
    /// As [`HingeTerm::new`].
    pub fn two_sided(pattern: Arc<SparsePattern>, s_n: Vec<f64>, s_m: Vec<f64>) -> Result<Self> {
        let mut t = Self::new(pattern, s_n, s_m)?;
        t.two_sided = true;
        Ok(t)
    }
}

impl Term for HingeTerm {
    /// The two-sided row penalty is quadratic; the one-sided hinge is only piecewise so.
    fn is_quadratic(&self) -> bool {
        self.two_sided
    }

    fn name(&self) -> &'static str {
        if self.two_sided { "row_mass" } else { "hinge" }
    }

    /// Two-sided only: `μ_a ← μ_a + 2 (r_a(u) − 1)`; returns the max |r_a − 1| at `u`.
    fn update_multipliers(&mut self, u: &[f64]) -> Option<f64> {
        if !self.two_sided {
            return None;
        }
        let rows = self.pattern.row_idx();
        self.r.fill(0.0);
        for b in 0..self.pattern.ncols() {
            for p in self.pattern.col_range(b) {
                self.r[rows[p] as usize] += u[p] * self.s_n[b];
            }
        }
        if self.mu.is_empty() {
            self.mu = vec![0.0; self.r.len()];
        }
        let mut worst: f64 = 0.0;
        for (mu, r) in self.mu.iter_mut().zip(&self.r) {
            *mu += 2.0 * (r - 1.0);
            worst = worst.max((r - 1.0).abs());
        }
        Some(worst)
    }

    fn eval_add(&mut self, u: &[f64], scale: f64, grad: &mut [f64]) -> f64 {
        let rows = self.pattern.row_idx();
        self.r.fill(0.0);
        for b in 0..self.pattern.ncols() {
            for p in self.pattern.col_range(b) {
                self.r[rows[p] as usize] += u[p] * self.s_n[b];
            }
        }
        let mut e = 0.0;
        for a in 0..self.r.len() {
            let h = if self.two_sided {
                self.r[a] - 1.0
            } else {
                (self.r[a] - 1.0).max(0.0)
            };
            let mu = self.mu.get(a).copied().unwrap_or(0.0);
            e += self.s_m[a] * h * (h + mu);
            self.r[a] = self.s_m[a] * (2.0 * h + mu);
        }
        for b in 0..self.pattern.ncols() {
            for p in self.pattern.col_range(b) {
                grad[p] += scale * self.r[rows[p] as usize] * self.s_n[b];
            }
        }
        e
    }
}
