//! Spectral distances: the biharmonic embedding (Lipman, Rustamov & Funkhouser 2010).
//!
//! The biharmonic distance between vertices `x` and `y`,
//! `d_B(x, y)² = Σ_{l ≥ 1} (φ_l(x) − φ_l(y))² / λ_l²`,
//! is the Euclidean distance between rows of the embedding `Φ Λ⁻¹` (the constant eigenfunction
//! left out). It is intrinsic (invariant to isometries, like geodesic distance), smooth, globally
//! shape-aware and, because the weights fall as `1/λ²`, well approximated by a few dozen
//! eigenpairs. Robust initialization (`fmap::search`) uses it to score how much a candidate map
//! distorts distances between far-apart samples without any marching.

use faer::Mat;

use crate::eigs::Basis;
use crate::error::{Result, SpectralError};

/// The biharmonic embedding of every vertex: row `i` is `(φ_l(i) / λ_l)` for the eigenpairs
/// `l = 1 … k−1` of `basis` with `λ_l > zero_tol · λ_{k−1}` (the constant eigenfunction of each
/// connected component is left out). Euclidean distances between rows are biharmonic distances
/// in the basis' units (length², since λ is 1/length²); on an area-normalized mesh they are in
/// units of the total area.
///
/// Inputs: `basis` (any number of pairs ≥ 2), `k` the number of leading pairs to use (clamped
/// to `basis.k()`), `zero_tol` the relative threshold below which an eigenvalue counts as zero
/// (1e-8 is right for meshes with up to a few components).
/// Output: n × d, d ≤ k − 1. Cost O(n k).
///
/// # Errors
/// [`SpectralError::InvalidArgument`] when no eigenvalue is above the threshold (fewer than two
/// pairs, or a basis of a mesh made of isolated pieces only).
pub fn biharmonic_embedding(basis: &Basis, k: usize, zero_tol: f64) -> Result<Mat<f64>> {
    let k = k.min(basis.k());
    if k < 2 {
        return Err(SpectralError::InvalidArgument(
            "biharmonic embedding needs at least 2 eigenpairs".into(),
        ));
    }
    let top = basis.eigenvalues[k - 1].abs();
    let cols: Vec<usize> = (0..k)
        .filter(|&l| basis.eigenvalues[l] > zero_tol * top)
        .collect();
    if cols.is_empty() {
        return Err(SpectralError::InvalidArgument(
            "biharmonic embedding: every eigenvalue is zero".into(),
        ));
    }
    let n = basis.n();
    Ok(Mat::from_fn(n, cols.len(), |i, c| {
        let l = cols[c];
        basis.vectors[(i, l)] / basis.eigenvalues[l]
    }))
}
