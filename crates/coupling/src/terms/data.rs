//! The data term (eq. 13): descriptor commutativity through the transfer operator.

use optim::SparsePattern;

use crate::error::{CouplingError, Result};

use super::{Term, check_areas};

/// Descriptor commutativity, eq. 13 (Nogneng & Ovsjanikov 2017), written with the transfer
/// operator `Π = U S_N` and a target-area-weighted Frobenius norm:
///
/// `E_data = Σ_i ‖S_M^{1/2} (Π diag(f_i) − diag(g_i) Π)‖²_F
///         = Σ_ab s_M[a] Π_ab² δ_ab,   δ_ab = (1/q) Σ_i (f_i(b) − g_i(a))²`.
///
/// **Why not the literal eq. 13.** The paper writes `U S_N diag(f) − diag(g) S_M U`, whose
/// entry is `U_ab (s_N[b] f(b) − s_M[a] g(a))`: it compares `f` and `g` only where
/// `s_N[b] ≈ s_M[a]`, so on independently remeshed shapes it penalizes differences of vertex
/// areas rather than of descriptors. The commutator of the transfer operator with the
/// multiplication operators, `Π diag(f) − diag(g) Π` (entry `Π_ab (f(b) − g(a))`), is the
/// statement "transporting `f` gives `g`" that the paper means (eq. 11), and it is what we use.
/// The rows are weighted by the target areas so that the value is an area integral over the
/// target: for a bijection on equal meshes it is the area-weighted mean of `δ` (resolution
/// independent); descriptors are divided by `q` so the value does not grow with their number.
///
/// Gradient: `∂E/∂U_ab = 2 s_M[a] s_N[b]² δ_ab U_ab`. Cost O(nnz) (δ precomputed, O(nnz q)).
#[derive(Debug, Clone)]
pub struct DataTerm {
    /// `s_M[a] s_N[b]² δ_ab` per stored entry.
    w: Vec<f64>,
}

impl DataTerm {
    /// Builds the term. `f` (n × q, row-major: `f[b*q + i] = f_i(b)`) and `g` (m × q) are the
    /// descriptor values, already normalized by the caller (the pipeline normalizes each column
    /// to unit mass norm). O(nnz q).
    ///
    /// # Errors
    /// [`CouplingError::InvalidInput`] for inconsistent sizes.
    pub fn new(
        pattern: &SparsePattern,
        s_n: &[f64],
        s_m: &[f64],
        f: &[f64],
        g: &[f64],
        q: usize,
    ) -> Result<Self> {
        check_areas(pattern, s_n, s_m)?;
        if q == 0 || f.len() != pattern.ncols() * q || g.len() != pattern.nrows() * q {
            return Err(CouplingError::InvalidInput {
                what: "descriptors",
                reason: format!(
                    "q = {q}, source values {} (expected {}), target values {} (expected {})",
                    f.len(),
                    pattern.ncols() * q,
                    g.len(),
                    pattern.nrows() * q
                ),
            });
        }
        let rows = pattern.row_idx();
        let mut w = vec![0.0; pattern.nnz()];
        for b in 0..pattern.ncols() {
            let fb = &f[b * q..(b + 1) * q];
            for p in pattern.col_range(b) {
                let a = rows[p] as usize;
                let ga = &g[a * q..(a + 1) * q];
                let delta: f64 = fb
                    .iter()
                    .zip(ga)
                    .map(|(x, y)| (x - y) * (x - y))
                    .sum::<f64>()
                    / q as f64;
                w[p] = s_m[a] * s_n[b] * s_n[b] * delta;
            }
        }
        Ok(Self { w })
    }
}

impl Term for DataTerm {
    fn is_quadratic(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        "data"
    }

    fn eval_add(&mut self, u: &[f64], scale: f64, grad: &mut [f64]) -> f64 {
        let mut e = 0.0;
        for ((g, &w), &x) in grad.iter_mut().zip(&self.w).zip(u) {
            e += w * x * x;
            *g += scale * 2.0 * w * x;
        }
        e
    }
}
