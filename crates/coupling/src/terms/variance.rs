//! The variance terms (eq. 18–19): the spread of each column's (or row's) posterior.

use geodesics::LocalDistances;
use optim::SparsePattern;

use crate::error::{CouplingError, Result};

use super::{Term, check_areas};

/// Which posterior a [`VarianceTerm`] measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum VarianceSide {
    /// `V_M`, eq. 18: spread on the target of every column of `Ω` (the image of a source
    /// vertex), weighted by `s_N[b]`.
    Target,
    /// `V_N`, eq. 19: spread on the source of every row of `Π` (the pre-image of a target
    /// vertex), weighted by `s_M[a]`.
    Source,
}

/// The quadratic variance proxies of eq. 17–19:
///
/// * `V_M = Tr(Uᵀ S_M D_M² S_M U S_N) = Σ_b s_N[b] Σ_{a,a'} Ω_ab Ω_a'b d_M²(a, a')` (eq. 18),
/// * `V_N = Tr(U S_N D_N² S_N Uᵀ S_M) = Σ_a s_M[a] Σ_{b,b'} Π_ab Π_ab' d_N²(b, b')` (eq. 19),
///
/// with `V(p) ∈ [Var(p), 4 Var(p)]` (Theorem 1). Only the distances between entries of the
/// same column (resp. row) of the fixed support enter; they are read once from a
/// [`LocalDistances`] matrix of radius `ρ` and stored per segment (packed upper triangle,
/// `f32`). **Pairs farther apart than `ρ` get `d = ρ`** (capped; on distances capped per row,
/// [`LocalDistances::from_solver_capped`], the larger reach of the two vertices, a lower bound
/// of their distance): the penalty of mass split
/// between far-apart vertices is then underestimated but still the largest possible, which is
/// what the term needs to concentrate mass; the pipeline takes `ρ` ≥ the support diameter of
/// most columns. Gradient: `∂V_M/∂U_ab = 2 s_N[b] s_M[a] Σ_a' d²(a, a') Ω_a'b` (and likewise
/// for `V_N`). Cost O(Σ_segments nnz_seg²) per evaluation, memory 4 bytes per pair.
///
/// **Long segments** ([`VarianceTerm::with_moments`], an extension beyond the paper): a column
/// (row) with more than `exact_max` entries, which happens where one shape is locally much
/// finer than the other (a 7k-vertex source against a 52k target puts hundreds of target
/// vertices in one column; non-uniform meshes of similar size do it in places), uses the
/// squared **Euclidean** distances of the vertex positions instead, for which the double sum
/// is exact in O(nnz_seg) time and memory (24 bytes per entry of such segments):
/// `Σ_{a,a'} x_a x_a' ‖p_a − p_a'‖² = 2 (S Q − ‖P‖²)` with `S = Σ x_a`, `P = Σ x_a p_a`,
/// `Q = Σ x_a ‖p_a‖²`. Within a segment (a few edges across) the Euclidean distance is the
/// geodesic one to first order and never larger; it is not capped at ρ. The term stays
/// quadratic, so the optimizer's extrapolation still applies.
#[derive(Debug, Clone)]
pub struct VarianceTerm {
    side: VarianceSide,
    seg_ptr: Vec<usize>,
    pos: Vec<usize>,
    coef: Vec<f64>,
    seg_weight: Vec<f64>,
    pack_ptr: Vec<usize>,
    d2: Vec<f32>,
    /// Per segment: whether it is in the moment form (then `pack_ptr` stores no pairs).
    moment: Vec<bool>,
    /// Positions of the entries of the moment-form segments relative to the segment's first
    /// vertex, those segments only, in segment order.
    rel: Vec<[f64; 3]>,
    /// Per segment: where its positions start in `rel` (moment-form segments only).
    rel_off: Vec<usize>,
    x: Vec<f64>,
    y: Vec<f64>,
    cap: f64,
}

impl VarianceTerm {
    /// Builds `V_M` ([`VarianceSide::Target`], `dist` on the target) or `V_N`
    /// ([`VarianceSide::Source`], `dist` on the source). O(Σ nnz_seg² + nnz log).
    ///
    /// # Errors
    /// [`CouplingError::InvalidInput`] for inconsistent sizes.
    pub fn new(
        side: VarianceSide,
        pattern: &SparsePattern,
        s_n: &[f64],
        s_m: &[f64],
        dist: &LocalDistances,
    ) -> Result<Self> {
        Self::with_moments(side, pattern, s_n, s_m, dist, &[], usize::MAX)
    }

    /// As [`VarianceTerm::new`], but a segment with more than `exact_max` entries uses the
    /// Euclidean moment form (see the type's doc) with `positions`, one per vertex of the
    /// measured side (target for [`VarianceSide::Target`]). Cost O(Σ min(nnz_seg, exact_max)²
    /// + nnz) in time and memory, linear in nnz for a bounded `exact_max`.
    ///
    /// # Errors
    /// As [`VarianceTerm::new`]; [`CouplingError::InvalidInput`] when a long segment exists
    /// and `positions` does not have one entry per vertex of the side, or one is not finite.
    pub fn with_moments(
        side: VarianceSide,
        pattern: &SparsePattern,
        s_n: &[f64],
        s_m: &[f64],
        dist: &LocalDistances,
        positions: &[[f64; 3]],
        exact_max: usize,
    ) -> Result<Self> {
        check_areas(pattern, s_n, s_m)?;
        let expected = match side {
            VarianceSide::Target => pattern.nrows(),
            VarianceSide::Source => pattern.ncols(),
        };
        if dist.n_vertices() != expected {
            return Err(CouplingError::InvalidInput {
                what: "variance distances",
                reason: format!(
                    "distance matrix of {} vertices, expected {expected}",
                    dist.n_vertices()
                ),
            });
        }
        let cap = dist.radius();
        let rows = pattern.row_idx();
        let mut seg_ptr = vec![0usize];
        let mut pos = Vec::with_capacity(pattern.nnz());
        let mut coef = Vec::with_capacity(pattern.nnz());
        let mut other: Vec<usize> = Vec::with_capacity(pattern.nnz());
        let mut seg_weight = Vec::new();
        match side {
            VarianceSide::Target => {
                for b in 0..pattern.ncols() {
                    for p in pattern.col_range(b) {
                        let a = rows[p] as usize;
                        pos.push(p);
                        coef.push(s_m[a]);
                        other.push(a);
                    }
                    seg_ptr.push(pos.len());
                    seg_weight.push(s_n[b]);
                }
            }
            VarianceSide::Source => {
                let cols = pattern.row_cols();
                let rpos = pattern.row_positions();
                for a in 0..pattern.nrows() {
                    for q in pattern.row_range(a) {
                        let b = cols[q] as usize;
                        pos.push(rpos[q]);
                        coef.push(s_n[b]);
                        other.push(b);
                    }
                    seg_ptr.push(pos.len());
                    seg_weight.push(s_m[a]);
                }
            }
        }
        let n_seg = seg_weight.len();
        let moment: Vec<bool> = (0..n_seg)
            .map(|s| seg_ptr[s + 1] - seg_ptr[s] > exact_max)
            .collect();
        let mut rel = Vec::new();
        let mut rel_off = vec![0usize; n_seg];
        if moment.iter().any(|&m| m) {
            if positions.len() != expected || positions.iter().flatten().any(|c| !c.is_finite()) {
                return Err(CouplingError::InvalidInput {
                    what: "variance positions",
                    reason: format!(
                        "{} positions for {expected} vertices, or one not finite",
                        positions.len()
                    ),
                });
            }
            for s in (0..n_seg).filter(|&s| moment[s]) {
                rel_off[s] = rel.len();
                let o = positions[other[seg_ptr[s]]];
                for q in seg_ptr[s]..seg_ptr[s + 1] {
                    let p = positions[other[q]];
                    rel.push([p[0] - o[0], p[1] - o[1], p[2] - o[2]]);
                }
            }
        }
        // packed strict upper triangles, indices within a segment ascending
        let mut pack_ptr = vec![0usize];
        let mut d2 = Vec::new();
        let cap2 = (cap * cap) as f32;
        // a missing pair is farther than both marches reached: at least the larger reach
        // (= ρ unless the distances were capped in a dense region)
        let capped = dist.capped_rows() > 0;
        for s in 0..n_seg {
            if moment[s] {
                pack_ptr.push(d2.len());
                continue;
            }
            let idx = &other[seg_ptr[s]..seg_ptr[s + 1]];
            for i in 0..idx.len() {
                let (cols, ds) = dist.row(idx[i]);
                let reach_i = dist.reach(idx[i]);
                // two-pointer merge of the sorted row with idx[i+1..]
                let mut c = 0usize;
                for &j in &idx[i + 1..] {
                    while c < cols.len() && cols[c] < j {
                        c += 1;
                    }
                    if c < cols.len() && cols[c] == j {
                        d2.push((ds[c] * ds[c]) as f32);
                    } else if capped {
                        let r = reach_i.max(dist.reach(j));
                        d2.push((r * r) as f32);
                    } else {
                        d2.push(cap2);
                    }
                }
            }
            pack_ptr.push(d2.len());
        }
        let longest = (0..seg_weight.len())
            .map(|s| seg_ptr[s + 1] - seg_ptr[s])
            .max()
            .unwrap_or(0);
        Ok(Self {
            side,
            seg_ptr,
            pos,
            coef,
            seg_weight,
            pack_ptr,
            d2,
            moment,
            rel,
            rel_off,
            x: vec![0.0; longest],
            y: vec![0.0; longest],
            cap,
        })
    }

    /// The side this term measures.
    pub fn side(&self) -> VarianceSide {
        self.side
    }

    /// The distance cap ρ (mesh units).
    pub fn cap(&self) -> f64 {
        self.cap
    }

    /// Number of stored pairs (memory is 4 bytes each).
    pub fn n_pairs(&self) -> usize {
        self.d2.len()
    }

    /// Number of segments (columns for [`VarianceSide::Target`], rows for
    /// [`VarianceSide::Source`]) in the Euclidean moment form.
    pub fn n_moment_segments(&self) -> usize {
        self.moment.iter().filter(|&&m| m).count()
    }
}

impl Term for VarianceTerm {
    fn is_quadratic(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        match self.side {
            VarianceSide::Target => "variance_target",
            VarianceSide::Source => "variance_source",
        }
    }

    fn eval_add(&mut self, u: &[f64], scale: f64, grad: &mut [f64]) -> f64 {
        let Self {
            seg_ptr,
            pos,
            coef,
            seg_weight,
            pack_ptr,
            d2,
            moment,
            rel,
            rel_off,
            x,
            y,
            ..
        } = self;
        let mut e = 0.0;
        for s in 0..seg_weight.len() {
            let r = seg_ptr[s]..seg_ptr[s + 1];
            let len = r.len();
            if len < 2 {
                continue;
            }
            let x = &mut x[..len];
            let y = &mut y[..len];
            for (k, q) in r.clone().enumerate() {
                x[k] = coef[q] * u[pos[q]];
                y[k] = 0.0;
            }
            if moment[s] {
                // y_i = Σ_j x_j ‖p_i − p_j‖² = S ‖p_i‖² − 2 p_i · P + Q
                let rel = &rel[rel_off[s]..rel_off[s] + len];
                let (mut sum, mut pm, mut qm) = (0.0, [0.0; 3], 0.0);
                for (k, p) in rel.iter().enumerate() {
                    sum += x[k];
                    for c in 0..3 {
                        pm[c] += x[k] * p[c];
                    }
                    qm += x[k] * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
                }
                for (k, p) in rel.iter().enumerate() {
                    let pp = p[0] * p[0] + p[1] * p[1] + p[2] * p[2];
                    y[k] = sum * pp - 2.0 * (p[0] * pm[0] + p[1] * pm[1] + p[2] * pm[2]) + qm;
                }
            } else {
                // y = D² x (symmetric, zero diagonal), from the packed upper triangle
                let d2 = &d2[pack_ptr[s]..pack_ptr[s + 1]];
                let mut t = 0usize;
                for i in 0..len {
                    let xi = x[i];
                    let row = &d2[t..t + (len - i - 1)];
                    t += row.len();
                    let (head, tail) = y.split_at_mut(i + 1);
                    let xs = &x[i + 1..];
                    // y[j] += d_ij x_i (vectorizes), then y[i] += Σ_j d_ij x_j with four
                    // partial sums (a fixed summation order, so still deterministic)
                    for (yj, &d) in tail.iter_mut().zip(row) {
                        *yj += f64::from(d) * xi;
                    }
                    head[i] += dot_f32_f64(row, xs);
                }
            }
            let w = seg_weight[s];
            let quad: f64 = x.iter().zip(y.iter()).map(|(a, b)| a * b).sum();
            e += w * quad;
            let g = 2.0 * w * scale;
            for (k, q) in r.enumerate() {
                grad[pos[q]] += g * coef[q] * y[k];
            }
        }
        e
    }
}

/// `Σ_j d[j] x[j]` with `d` in `f32`, in four interleaved partial sums (vectorizable).
fn dot_f32_f64(d: &[f32], x: &[f64]) -> f64 {
    let mut acc = [0.0f64; 4];
    let dc = d.chunks_exact(4);
    let xc = x.chunks_exact(4);
    let (dr, xr) = (dc.remainder(), xc.remainder());
    for (dv, xv) in dc.zip(xc) {
        for k in 0..4 {
            acc[k] += f64::from(dv[k]) * xv[k];
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (&dv, &xv) in dr.iter().zip(xr) {
        s += f64::from(dv) * xv;
    }
    s
}
