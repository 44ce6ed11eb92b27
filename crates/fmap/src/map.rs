//! The functional map type and its conversions to and from point-to-point maps.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par};
use serde::{Deserialize, Serialize};
use spectral::Basis;

use crate::error::{FmapError, Result};

/// A functional map from functions on the **SOURCE** shape to functions on the **TARGET** shape,
/// in truncated Laplace–Beltrami bases: `c` is `k_target × k_source` and `c · a_src ≈ a_tgt` for
/// the coefficients `a = Φᵀ M f` of corresponding functions (paper eq. 4, `CA = B`).
///
/// For a point map `T : SOURCE → TARGET` (Π the `n_src × n_tgt` 0/1 matrix with `Π[i, T(i)] = 1`)
/// the induced map is the area-weighted push-forward `c = Φ_tgtᵀ Πᵀ M_src Φ_src`, which is the
/// transpose of the pull-back `Φ_srcᵀ M_src Π Φ_tgt` (pyFM's `FM_12` when pyFM's `mesh1` is
/// the target, as in the reference pipeline): see [`FunctionalMap::pull_back`].
#[derive(Clone, Debug)]
pub struct FunctionalMap {
    /// The matrix, `k_target × k_source`.
    pub c: Mat<f64>,
}

impl FunctionalMap {
    /// Wraps a `k_target × k_source` matrix.
    pub fn new(c: Mat<f64>) -> Self {
        FunctionalMap { c }
    }

    /// Builds the map from a pull-back matrix `p` (`k_source × k_target`, maps target
    /// coefficients to source coefficients; pyFM's `FM_12` with `mesh1` = target): `c = pᵀ`.
    pub fn from_pull_back(p: MatRef<'_, f64>) -> Self {
        FunctionalMap {
            c: p.transpose().to_owned(),
        }
    }

    /// The pull-back `cᵀ` (`k_source × k_target`).
    pub fn pull_back(&self) -> Mat<f64> {
        self.c.transpose().to_owned()
    }

    /// Number of source basis functions (columns of `c`).
    pub fn k_source(&self) -> usize {
        self.c.ncols()
    }

    /// Number of target basis functions (rows of `c`).
    pub fn k_target(&self) -> usize {
        self.c.nrows()
    }

    /// Transfers source coefficients (`k_source × q`) to target coefficients (`k_target × q`).
    ///
    /// # Errors
    /// [`FmapError::InvalidArgument`] when the row count is not `k_source`.
    pub fn transfer(&self, a_src: MatRef<'_, f64>) -> Result<Mat<f64>> {
        if a_src.nrows() != self.k_source() {
            return Err(FmapError::InvalidArgument(format!(
                "transfer: {} coefficient rows for a map with k_source = {}",
                a_src.nrows(),
                self.k_source()
            )));
        }
        Ok(mat_mul(self.c.as_ref(), a_src))
    }
}

/// How a point map is read off a functional map `c` (`k_t × k_s`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum P2pRule {
    /// pyFM's `get_p2p` (no adjoint): source vertex `i` goes to the target vertex `j` whose row
    /// of `Φ_tgt[:, :k_t] · c` is nearest to row `i` of `Φ_src[:, :k_s]` (each target delta is
    /// pulled back with `cᵀ`, and compared with the source deltas). The default.
    #[default]
    PyFm,
    /// Push-forward of the source deltas: `i ↦ argmin_j ‖Φ_src[i, :k_s] cᵀ − Φ_tgt[j, :k_t]‖`.
    /// Identical to [`P2pRule::PyFm`] for an orthogonal square `c`.
    Transport,
}

/// Exact nearest neighbours: for each row of `query` (`n_q × d`), the index of the nearest row
/// of `data` (`n_d × d`) in Euclidean distance (ties: smallest index), equal to the naive
/// double-precision brute force [`nearest_neighbors_exhaustive`].
///
/// Blocked brute force in two passes per tile of 128 queries × 2048 data rows (the score tile
/// stays in the L2 cache): a single-precision GEMM screens the scores `‖x‖² − 2 qᵀx` (at
/// twice the double-precision GEMM rate), every data row whose screened score is within twice
/// a rigorous rounding bound of the best one is kept as a candidate (one vectorized scan that
/// also takes the minimum), and the candidates are re-scored exactly in double precision
/// (`Σ_c (q_c − x_c)²`, the same sum as the naive brute force), the best of those winning. So
/// the result equals the double-precision brute force, at GEMM speed: O(n_q n_d d) flops,
/// O(128 · 2048) extra memory per block, rayon-parallel over query blocks, deterministic.
/// A row whose screen fails (non-finite values) is scanned exhaustively in double precision.
/// Measured alternatives: a cluster-pruned exact search (farthest-point centres, triangle
/// inequality bounds) was 6× slower on the 5k-vertex TOSCA_r pairs at k = 20–100, because the
/// high-frequency embedding is too rough for the bounds to prune; the lower bound of the first
/// 16 coordinates still leaves ~10 % of the rows (measured on cat0→cat6 along ZoomOut);
/// k-d trees (kiddo) target low dimensions.
///
/// # Errors
/// [`FmapError::InvalidArgument`] for different dimensions or empty `data`.
pub fn nearest_neighbors(query: MatRef<'_, f64>, data: MatRef<'_, f64>) -> Result<Vec<u32>> {
    check_nn_args(query, data)?;
    Ok(crate::nn::screened(query, data))
}

/// The naive double-precision brute force: for each row of `query`, the first index `j`
/// minimizing `Σ_c (query[i, c] − data[j, c])²` (computed in this order, strict `<`). The
/// reference [`nearest_neighbors`] equals. O(n_q n_d d), single-threaded.
///
/// # Errors
/// [`FmapError::InvalidArgument`] for different dimensions or empty `data`.
pub fn nearest_neighbors_exhaustive(
    query: MatRef<'_, f64>,
    data: MatRef<'_, f64>,
) -> Result<Vec<u32>> {
    check_nn_args(query, data)?;
    let data_t = data.transpose().to_owned();
    Ok((0..query.nrows())
        .map(|i| crate::nn::exact_row(query.row(i), data_t.as_ref()) as u32)
        .collect())
}

fn check_nn_args(query: MatRef<'_, f64>, data: MatRef<'_, f64>) -> Result<()> {
    if query.ncols() != data.ncols() {
        return Err(FmapError::InvalidArgument(format!(
            "nearest_neighbors: query has {} columns, data {}",
            query.ncols(),
            data.ncols()
        )));
    }
    if data.nrows() == 0 {
        return Err(FmapError::InvalidArgument(
            "nearest_neighbors: empty data".into(),
        ));
    }
    Ok(())
}

fn check_dims(fm: &FunctionalMap, src: &Basis, tgt: &Basis) -> Result<()> {
    if fm.k_source() > src.k() || fm.k_target() > tgt.k() {
        return Err(FmapError::InvalidArgument(format!(
            "functional map is {}×{} but the bases have k_src = {}, k_tgt = {}",
            fm.k_target(),
            fm.k_source(),
            src.k(),
            tgt.k()
        )));
    }
    Ok(())
}

/// The point map `SOURCE → TARGET` (entry `i` = target vertex of source vertex `i`) induced by
/// `fm` under `rule`, by exact nearest neighbours in the spectral embedding
/// ([`nearest_neighbors`]). Cost O(n_src · n_tgt · k).
///
/// # Errors
/// [`FmapError::InvalidArgument`] when `fm` is larger than the bases.
pub fn point_map(fm: &FunctionalMap, src: &Basis, tgt: &Basis, rule: P2pRule) -> Result<Vec<u32>> {
    let (s, t) = rule_embeddings(fm, src, tgt, rule)?;
    nearest_neighbors(s.as_ref(), t.as_ref())
}

/// The two point sets a point map of `fm` under `rule` is a nearest-neighbour search between:
/// the source side (`n_src × d`) and the target side (`n_tgt × d`) — `Φ_src[:, :k_s]` and
/// `Φ_tgt[:, :k_t] c` for [`P2pRule::PyFm`], `Φ_src[:, :k_s] cᵀ` and `Φ_tgt[:, :k_t]` for
/// [`P2pRule::Transport`]. O(n k_s k_t).
fn rule_embeddings(
    fm: &FunctionalMap,
    src: &Basis,
    tgt: &Basis,
    rule: P2pRule,
) -> Result<(Mat<f64>, Mat<f64>)> {
    check_dims(fm, src, tgt)?;
    let phi_s = src.vectors.as_ref().subcols(0, fm.k_source());
    let phi_t = tgt.vectors.as_ref().subcols(0, fm.k_target());
    Ok(match rule {
        P2pRule::PyFm => (phi_s.to_owned(), mat_mul(phi_t, fm.c.as_ref())),
        P2pRule::Transport => (mat_mul(phi_s, fm.c.as_ref().transpose()), phi_t.to_owned()),
    })
}

/// The inverse point map `TARGET → SOURCE` (entry `j` = source vertex of target vertex `j`)
/// read off `fm` under `rule` in the same embedding as [`point_map`]: [`P2pRule::PyFm`] sends
/// target vertex `j` to the source vertex whose row of `Φ_src[:, :k_s]` is nearest to row `j`
/// of `Φ_tgt[:, :k_t] · c`; [`P2pRule::Transport`] sends it to the source vertex whose
/// pushed-forward row `Φ_src[i, :k_s] cᵀ` is nearest to `Φ_tgt[j, :k_t]`. Exact nearest
/// neighbours ([`nearest_neighbors`]); cost O(n_src · n_tgt · k).
///
/// # Errors
/// [`FmapError::InvalidArgument`] when `fm` is larger than the bases.
pub fn inverse_point_map(
    fm: &FunctionalMap,
    src: &Basis,
    tgt: &Basis,
    rule: P2pRule,
) -> Result<Vec<u32>> {
    let (s, t) = rule_embeddings(fm, src, tgt, rule)?;
    nearest_neighbors(t.as_ref(), s.as_ref())
}

/// The point map of `fm` under `rule` and, with `inverse`, its inverse point map (as
/// [`point_map`] and [`inverse_point_map`], from one embedding), the nearest-neighbour
/// searches in the joint space of the embedding and the `extra` columns when given (`extra.0`
/// appended to the source side, `extra.1` to the target side, rows of the source and target
/// vertices; the caller checks their shapes). O(n_src · n_tgt · (k + d)) per search.
pub(crate) fn point_maps(
    fm: &FunctionalMap,
    src: &Basis,
    tgt: &Basis,
    rule: P2pRule,
    extra: Option<(MatRef<'_, f64>, MatRef<'_, f64>)>,
    inverse: bool,
) -> Result<(Vec<u32>, Option<Vec<u32>>)> {
    let (mut s, mut t) = rule_embeddings(fm, src, tgt, rule)?;
    if let Some((es, et)) = extra {
        s = hcat(s.as_ref(), es);
        t = hcat(t.as_ref(), et);
    }
    let map = nearest_neighbors(s.as_ref(), t.as_ref())?;
    let inv = if inverse {
        Some(nearest_neighbors(t.as_ref(), s.as_ref())?)
    } else {
        None
    };
    Ok((map, inv))
}

/// `[a | b]`: the columns of `a` followed by those of `b` (`b` has `a`'s row count).
pub(crate) fn hcat(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let k = a.ncols();
    Mat::from_fn(a.nrows(), k + b.ncols(), |i, j| {
        if j < k { a[(i, j)] } else { b[(i, j - k)] }
    })
}

/// The functional map (`k_tgt × k_src`) of a point map `SOURCE → TARGET` (`map[i]` = target
/// vertex of source vertex `i`): `c = Φ_tgt[map, :k_tgt]ᵀ M_src Φ_src[:, :k_src]`, the transpose
/// of the M-orthonormal projection of the pulled-back target basis (pyFM `p2p_to_FM` with
/// the area matrix). O(n_src · k_src · k_tgt).
///
/// # Errors
/// [`FmapError::InvalidArgument`] for a map of the wrong length, an index out of range, or
/// `k` larger than a basis.
pub fn fmap_from_point_map(
    map: &[u32],
    src: &Basis,
    tgt: &Basis,
    k_src: usize,
    k_tgt: usize,
) -> Result<FunctionalMap> {
    if map.len() != src.n() {
        return Err(FmapError::InvalidArgument(format!(
            "point map has {} entries for a source of {} vertices",
            map.len(),
            src.n()
        )));
    }
    if k_src > src.k() || k_tgt > tgt.k() {
        return Err(FmapError::InvalidArgument(format!(
            "k_src = {k_src}, k_tgt = {k_tgt} exceed the bases ({}, {})",
            src.k(),
            tgt.k()
        )));
    }
    if let Some(&bad) = map.iter().find(|&&j| j as usize >= tgt.n()) {
        return Err(FmapError::InvalidArgument(format!(
            "point map entry {bad} out of range for a target of {} vertices",
            tgt.n()
        )));
    }
    let weighted = mass_weighted(src, k_src);
    Ok(fmap_from_point_map_weighted(
        map,
        weighted.as_ref(),
        tgt,
        k_tgt,
    ))
}

/// `M Φ[:, :k]` (n × k).
pub(crate) fn mass_weighted(b: &Basis, k: usize) -> Mat<f64> {
    let mut w = b.vectors.as_ref().subcols(0, k).to_owned();
    for c in 0..k {
        for (i, m) in b.mass.iter().enumerate() {
            w[(i, c)] *= m;
        }
    }
    w
}

/// [`fmap_from_point_map`] with `M_src Φ_src[:, :k_src]` precomputed (unchecked).
pub(crate) fn fmap_from_point_map_weighted(
    map: &[u32],
    weighted_src: MatRef<'_, f64>,
    tgt: &Basis,
    k_tgt: usize,
) -> FunctionalMap {
    let n = map.len();
    let mut g = Mat::<f64>::zeros(n, k_tgt);
    for c in 0..k_tgt {
        let col = tgt.vectors.col(c);
        for (i, &j) in map.iter().enumerate() {
            g[(i, c)] = col[j as usize];
        }
    }
    FunctionalMap {
        c: mat_mul(g.as_ref().transpose(), weighted_src),
    }
}

/// The functional map (`k_tgt × k_src`) of an inverse point map `TARGET → SOURCE` (`inv[j]` =
/// source vertex of target vertex `j`), with `M_tgt Φ_tgt[:, :k_tgt]` precomputed:
/// `c = (M_tgt Φ_tgt)ᵀ Φ_src[inv, :k_src]`, the M-orthonormal projection of the source basis
/// pushed forward through `inv` (unchecked; `weighted_tgt` is `n_tgt × k_tgt`).
/// O(n_tgt · k_src · k_tgt).
pub(crate) fn fmap_from_inverse_map_weighted(
    inv: &[u32],
    src: &Basis,
    k_src: usize,
    weighted_tgt: MatRef<'_, f64>,
) -> Mat<f64> {
    let mut g = Mat::<f64>::zeros(inv.len(), k_src);
    for c in 0..k_src {
        let col = src.vectors.col(c);
        for (j, &i) in inv.iter().enumerate() {
            g[(j, c)] = col[i as usize];
        }
    }
    mat_mul(weighted_tgt.transpose(), g.as_ref())
}

/// The orthogonal matrix nearest to `c` in Frobenius norm (`U Vᵀ` from the SVD; for a
/// rectangular `c`, `U I Vᵀ`).
///
/// # Errors
/// [`FmapError::LinearAlgebra`] when the SVD fails (non-finite entries).
pub fn nearest_orthogonal(c: MatRef<'_, f64>) -> Result<Mat<f64>> {
    let svd = c
        .thin_svd()
        .map_err(|e| FmapError::LinearAlgebra(format!("SVD failed: {e:?}")))?;
    Ok(mat_mul(svd.U(), svd.V().transpose()))
}

/// `a · b` (sequential GEMM).
pub(crate) fn mat_mul(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> Mat<f64> {
    let mut out = Mat::<f64>::zeros(a.nrows(), b.ncols());
    matmul(out.as_mut(), Accum::Replace, a, b, 1.0, Par::Seq);
    out
}
