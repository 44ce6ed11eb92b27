//! The energy terms of eq. 20 / 23 on a fixed sparse support, each with its value and its
//! analytic gradient with respect to the stored entries of `U` (CSC order of the pattern).
//!
//! Notation (paper §3–§4, shapes area-normalized so `Σ s_N = Σ s_M = 1`): `U` is m × n (target
//! rows `a`, source columns `b`), `Π = U S_N` (`Π_ab = U_ab s_N[b]`, rows sum to 1: the transfer
//! operator `f ↦ Π f` of eq. 11) and `Ω = S_M U` (`Ω_ab = s_M[a] U_ab`, columns sum to 1:
//! column `b` is the distribution of the image of source vertex `b`, eq. 12).

use std::sync::Arc;

use geodesics::LocalDistances;
use optim::{Objective, SparsePattern};

use crate::error::{CouplingError, Result};
use crate::geometry::GeodesicKernel;

/// One term of the energy: a smooth function of the values of `U` on the pattern.
pub trait Term: Send {
    /// Short name used in the optimization log (`"data"`, `"distortion"`, ...).
    fn name(&self) -> &'static str;

    /// Returns the (unweighted) value `E(u)` and **adds** `scale · ∇E(u)` into `grad`
    /// (`u` and `grad` of length nnz, CSC order). Works for any finite `u`, also with
    /// negative entries (FISTA's extrapolated points).
    fn eval_add(&mut self, u: &[f64], scale: f64, grad: &mut [f64]) -> f64;

    /// Whether the term is a quadratic polynomial of `u` (affine gradient), so that the
    /// optimizer may extrapolate gradients ([`optim::Objective::is_quadratic`]). Default `false`.
    fn is_quadratic(&self) -> bool {
        false
    }

    /// For constraint-penalty terms with Lagrange multiplier estimates (the method of
    /// multipliers): updates them at `u` and returns the current max constraint violation;
    /// `None` (the default) for terms without multipliers.
    fn update_multipliers(&mut self, _u: &[f64]) -> Option<f64> {
        None
    }

    /// The value alone (default: through [`Term::eval_add`] with a scratch gradient).
    fn value(&mut self, u: &[f64]) -> f64 {
        let mut g = vec![0.0; u.len()];
        self.eval_add(u, 0.0, &mut g)
    }
}

fn check_areas(p: &SparsePattern, s_n: &[f64], s_m: &[f64]) -> Result<()> {
    if s_n.len() != p.ncols() || s_m.len() != p.nrows() {
        return Err(CouplingError::InvalidInput {
            what: "areas",
            reason: format!(
                "s_n has {} and s_m {} entries for a {} × {} pattern",
                s_n.len(),
                s_m.len(),
                p.nrows(),
                p.ncols()
            ),
        });
    }
    Ok(())
}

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

/// Metric distortion, eq. 14, with the distance matrices replaced by the thresholded Gaussian
/// geodesic kernels `K_N`, `K_M` of eq. 24 (§4.2), as the commutativity of the transfer operator
/// with the kernel smoothing operators `K̂ f = (1/c) ∫ k(·, y) f(y) dy`:
///
/// `T K̂_N − K̂_M T` with `T = Π` has the matrix `A = (1/c)(Π K_N S_N − K_M S_M Π)`, and its
/// Hilbert–Schmidt norm (`‖A‖²_HS = Σ_ab s_M[a] A_ab² / s_N[b]`, the L² norm of the
/// operator's kernel) is, with `A_ab / s_N[b] = (1/c)(Π K_N − K_M Ω)_ab`,
///
/// `E_dist = c ‖T K̂_N − K̂_M T‖²_HS = (1/c) Σ_ab s_M[a] s_N[b] ((Π K_N)_ab − (K_M Ω)_ab)²`.
///
/// So the two forms one can read into eq. 14 — `Π K_N − K_M Ω` and the operator commutator —
/// are the same quantity in the natural norm; the factor `c` makes the value dimensionless and
/// independent of resolution (it is O(1) for a completely wrong map and 0 for an isometry
/// matched exactly). The paper's literal `U S_N K_N − K_M S_M U` differs by a column scaling by
/// `s_N` (it equals `c A S_N⁻¹` up to the S_N in K̂_N), which only matters on non-uniform meshes.
///
/// Gradient, with `W_ab = (2/c) s_M[a] s_N[b] R_ab` and `R = Π K_N − K_M Ω`:
/// `∂E/∂U_ab = s_N[b] Σ_{b'} k_N(b, b') W_ab' − s_M[a] Σ_{a'} k_M(a', a) W_a'b`.
///
/// Cost per evaluation O(Σ_b (|ball_N(b)| nnz_col + nnz_col |ball_M|)) = O(nnz × ball size),
/// computed one column of `R` at a time in a small dense buffer (no m × n or n × n matrix);
/// the slot of every contribution within its column of `R` is precomputed at construction
/// (memory: 4 bytes per contribution, the same O(nnz × ball size)).
#[derive(Debug, Clone)]
pub struct DistortionTerm {
    pattern: Arc<SparsePattern>,
    s_n: Vec<f64>,
    s_m: Vec<f64>,
    k_n: GeodesicKernel,
    k_m: GeodesicKernel,
    c: f64,
    /// Per column b: the rows of column b of `R` (the dilated pattern), first-touch order.
    r_ptr: Vec<usize>,
    r_rows: Vec<u32>,
    /// Per column b, for every (b' ∈ ball_N(b), p ∈ column b') in loop order: the slot of
    /// row(p) among column b's rows.
    p_ptr: Vec<usize>,
    p_slots: Vec<u32>,
    /// Per column b, for every (p ∈ column b, a' ∈ ball_M(row(p))) in loop order: the slot of a'.
    q_ptr: Vec<usize>,
    q_slots: Vec<u32>,
    /// [`DISTORTION_CHUNKS`] column ranges of about equal work, with their buffers.
    chunks: Vec<Chunk>,
}

/// The distortion term's columns are evaluated in this many fixed chunks (in parallel when
/// threads allow; independent of the thread count, so results are too).
const DISTORTION_CHUNKS: usize = 4;

/// One chunk of columns of a [`DistortionTerm`] and its work buffers.
#[derive(Debug, Clone)]
struct Chunk {
    cols: std::ops::Range<usize>,
    grad: Vec<f64>,
    acc: Vec<f64>,
    wbuf: Vec<f64>,
}

impl DistortionTerm {
    /// Builds the term from the kernels of both shapes (`k_n` on the source, `k_m` on the
    /// target); the normalization `c` is the mean of the two kernels' constants.
    ///
    /// # Errors
    /// [`CouplingError::InvalidInput`] for inconsistent sizes.
    pub fn new(
        pattern: Arc<SparsePattern>,
        s_n: Vec<f64>,
        s_m: Vec<f64>,
        k_n: GeodesicKernel,
        k_m: GeodesicKernel,
    ) -> Result<Self> {
        check_areas(&pattern, &s_n, &s_m)?;
        if k_n.k.n() != pattern.ncols() || k_m.k.n() != pattern.nrows() {
            return Err(CouplingError::InvalidInput {
                what: "kernels",
                reason: format!(
                    "kernel sizes {} (source) and {} (target) for a {} × {} pattern",
                    k_n.k.n(),
                    k_m.k.n(),
                    pattern.nrows(),
                    pattern.ncols()
                ),
            });
        }
        let (m, n) = (pattern.nrows(), pattern.ncols());
        let c = 0.5 * (k_n.c + k_m.c);
        // The index structure of R = Π K_N − K_M Ω, column by column, built once: every
        // evaluation then accumulates into a small dense buffer per column.
        let rows = pattern.row_idx();
        let mut slot_of = vec![u32::MAX; m];
        let (mut r_ptr, mut r_rows) = (vec![0usize], Vec::new());
        let (mut p_ptr, mut p_slots) = (vec![0usize], Vec::new());
        let (mut q_ptr, mut q_slots) = (vec![0usize], Vec::new());
        let mut longest = 0usize;
        for b in 0..n {
            let start = r_rows.len();
            let mut slot = |a: u32, r_rows: &mut Vec<u32>| -> u32 {
                let s = &mut slot_of[a as usize];
                if *s == u32::MAX {
                    *s = (r_rows.len() - start) as u32;
                    r_rows.push(a);
                }
                *s
            };
            let (nb_cols, _) = k_n.k.row(b);
            for &bp in nb_cols {
                for p in pattern.col_range(bp as usize) {
                    p_slots.push(slot(rows[p], &mut r_rows));
                }
            }
            for p in pattern.col_range(b) {
                let (nm_cols, _) = k_m.k.row(rows[p] as usize);
                for &a in nm_cols {
                    q_slots.push(slot(a, &mut r_rows));
                }
            }
            for &a in &r_rows[start..] {
                slot_of[a as usize] = u32::MAX;
            }
            longest = longest.max(r_rows.len() - start);
            r_ptr.push(r_rows.len());
            p_ptr.push(p_slots.len());
            q_ptr.push(q_slots.len());
        }
        let chunks = Self::chunks(&p_ptr, &q_ptr, longest);
        Ok(Self {
            pattern,
            s_n,
            s_m,
            k_n,
            k_m,
            c,
            r_ptr,
            r_rows,
            p_ptr,
            p_slots,
            chunks,
            q_ptr,
            q_slots,
        })
    }

    /// [`DISTORTION_CHUNKS`] consecutive column ranges with about equal index work.
    fn chunks(p_ptr: &[usize], q_ptr: &[usize], longest: usize) -> Vec<Chunk> {
        let n = p_ptr.len() - 1;
        let work = |b: usize| p_ptr[b] + q_ptr[b];
        let total = work(n).max(1);
        let mut chunks = Vec::with_capacity(DISTORTION_CHUNKS);
        let mut start = 0;
        for c in 1..=DISTORTION_CHUNKS {
            let end = if c == DISTORTION_CHUNKS {
                n
            } else {
                let goal = total * c / DISTORTION_CHUNKS;
                // work(b) is the cumulative work before column b: nondecreasing
                (start..n).find(|&b| work(b) >= goal).unwrap_or(n)
            };
            chunks.push(Chunk {
                cols: start..end,
                grad: Vec::new(),
                acc: vec![0.0; longest],
                wbuf: vec![0.0; longest],
            });
            start = end;
        }
        chunks
    }

    /// Column `b` of `R = Π K_N − K_M Ω`: adds its gradient contributions (times `scale`) to
    /// `grad` and returns its energy times `c`.
    fn column(
        &self,
        b: usize,
        u: &[f64],
        scale: f64,
        grad: &mut [f64],
        acc: &mut [f64],
        wbuf: &mut [f64],
    ) -> f64 {
        let Self {
            pattern,
            s_n,
            s_m,
            k_n,
            k_m,
            c,
            r_ptr,
            r_rows,
            p_ptr,
            p_slots,
            q_ptr,
            q_slots,
            ..
        } = self;
        let rows = pattern.row_idx();
        let inv_c = 1.0 / *c;
        let mut e = 0.0;
        let t_rows = &r_rows[r_ptr[b]..r_ptr[b + 1]];
        let len = t_rows.len();
        let acc = &mut acc[..len];
        let wbuf = &mut wbuf[..len];
        acc.fill(0.0);
        // R[:, b] = Σ_b' Π[:, b'] k_N(b', b) − Σ_a' k_M(·, a') Ω[a', b]
        let (nb_cols, nb_vals) = k_n.k.row(b);
        let mut k = p_ptr[b];
        for (&bp, &kv) in nb_cols.iter().zip(nb_vals) {
            let w = s_n[bp as usize] * kv;
            let r = pattern.col_range(bp as usize);
            let slots = &p_slots[k..k + r.len()];
            for (&sl, &x) in slots.iter().zip(&u[r.clone()]) {
                acc[sl as usize] += x * w;
            }
            k += r.len();
        }
        let mut k = q_ptr[b];
        for p in pattern.col_range(b) {
            let om = s_m[rows[p] as usize] * u[p];
            let (_, nm_vals) = k_m.k.row(rows[p] as usize);
            let slots = &q_slots[k..k + nm_vals.len()];
            for (&sl, &kv) in slots.iter().zip(nm_vals) {
                acc[sl as usize] -= kv * om;
            }
            k += nm_vals.len();
        }
        // energy and W = (2/c) s_M s_N R
        let sb = s_n[b];
        for ((wv, &r), &a) in wbuf.iter_mut().zip(acc.iter()).zip(t_rows) {
            let wsr = s_m[a as usize] * sb * r;
            e += wsr * r;
            *wv = 2.0 * inv_c * wsr;
        }
        // gradient, P part: entries (a, b') with b' in ball_N(b)
        let mut k = p_ptr[b];
        for (&bp, &kv) in nb_cols.iter().zip(nb_vals) {
            let w = scale * s_n[bp as usize] * kv;
            let r = pattern.col_range(bp as usize);
            let slots = &p_slots[k..k + r.len()];
            for (&sl, g) in slots.iter().zip(&mut grad[r.clone()]) {
                *g += w * wbuf[sl as usize];
            }
            k += r.len();
        }
        // gradient, Q part: entries (a, b) of column b
        let mut k = q_ptr[b];
        for p in pattern.col_range(b) {
            let a = rows[p] as usize;
            let (_, nm_vals) = k_m.k.row(a);
            let slots = &q_slots[k..k + nm_vals.len()];
            let s: f64 = slots
                .iter()
                .zip(nm_vals)
                .map(|(&sl, &kv)| kv * wbuf[sl as usize])
                .sum();
            k += nm_vals.len();
            grad[p] -= scale * s_m[a] * s;
        }
        e
    }
}

impl Term for DistortionTerm {
    fn is_quadratic(&self) -> bool {
        true
    }

    fn name(&self) -> &'static str {
        "distortion"
    }

    fn eval_add(&mut self, u: &[f64], scale: f64, grad: &mut [f64]) -> f64 {
        use rayon::prelude::*;
        // Fixed column chunks, each with its own gradient buffer, summed in chunk order: the
        // same result for any number of threads.
        let mut bufs = std::mem::take(&mut self.chunks);
        let this = &*self;
        let energies: Vec<f64> = bufs
            .par_iter_mut()
            .map(|c| {
                c.grad.clear();
                c.grad.resize(u.len(), 0.0);
                let mut e = 0.0;
                for b in c.cols.clone() {
                    e += this.column(b, u, scale, &mut c.grad, &mut c.acc, &mut c.wbuf);
                }
                e
            })
            .collect();
        let parts: Vec<&[f64]> = bufs.iter().map(|c| c.grad.as_slice()).collect();
        add_in_order(grad, &parts);
        let e: f64 = energies.iter().fold(0.0, |e, &ec| e + ec);
        self.chunks = bufs;
        e / self.c
    }
}

/// Entries per block of [`add_in_order`].
const ADD_BLOCK: usize = 1 << 14;

/// `grad[i] += parts[0][i]`, then `+= parts[1][i]`, … for every `i`: each entry sums the parts
/// in their order, as a serial loop over the parts would, so the result does not depend on the
/// thread count; the entries run in parallel blocks. Every part has `grad`'s length.
fn add_in_order(grad: &mut [f64], parts: &[&[f64]]) {
    use rayon::prelude::*;
    grad.par_chunks_mut(ADD_BLOCK)
        .enumerate()
        .for_each(|(b, g)| {
            let (off, len) = (b * ADD_BLOCK, g.len());
            for part in parts {
                for (a, &x) in g.iter_mut().zip(&part[off..off + len]) {
                    *a += x;
                }
            }
        });
}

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
    /// [`CouplingError::InvalidInput`] for inconsistent sizes.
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

/// The weighted sum of terms, `F(U) = Σ_t w_t E_t(U)`, as an [`optim::Objective`]; it records
/// the unweighted value of every term at the last evaluation for the log.
pub struct Energy {
    terms: Vec<(f64, Box<dyn Term>)>,
    last: Vec<(&'static str, f64)>,
    /// One gradient buffer per term (the terms are evaluated in parallel).
    scratch: Vec<Vec<f64>>,
}

impl std::fmt::Debug for Energy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Energy")
            .field(
                "terms",
                &self
                    .terms
                    .iter()
                    .map(|(w, t)| (t.name(), *w))
                    .collect::<Vec<_>>(),
            )
            .finish()
    }
}

impl Energy {
    /// An empty energy.
    pub fn new() -> Self {
        Self {
            terms: Vec::new(),
            last: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Adds `weight · term` (terms with weight 0 are skipped at evaluation but still listed).
    pub fn push(&mut self, weight: f64, term: Box<dyn Term>) {
        self.terms.push((weight, term));
    }

    /// Evaluates every term: returns the weighted total, overwrites `grad` with its gradient,
    /// and records the unweighted per-term values ([`Energy::last_terms`]).
    ///
    /// The terms are evaluated in parallel (rayon, one gradient buffer each) and their
    /// gradients summed in term order afterwards, so the result is the same for any number of
    /// threads. Extra memory: one `f64` per entry and term.
    pub fn evaluate(&mut self, u: &[f64], grad: &mut [f64]) -> f64 {
        use rayon::prelude::*;
        self.scratch.resize_with(self.terms.len(), Vec::new);
        let values: Vec<Option<f64>> = self
            .terms
            .par_iter_mut()
            .zip(self.scratch.par_iter_mut())
            .map(|((w, t), g)| {
                if *w == 0.0 {
                    return None;
                }
                g.clear();
                g.resize(u.len(), 0.0);
                Some(t.eval_add(u, *w, g))
            })
            .collect();
        grad.fill(0.0);
        let parts: Vec<&[f64]> = self
            .scratch
            .iter()
            .zip(&values)
            .filter(|(_, v)| v.is_some())
            .map(|(g, _)| g.as_slice())
            .collect();
        add_in_order(grad, &parts);
        self.last.clear();
        let mut total = 0.0;
        for ((w, t), v) in self.terms.iter().zip(values) {
            match v {
                None => self.last.push((t.name(), f64::NAN)),
                Some(v) => {
                    self.last.push((t.name(), v));
                    total += *w * v;
                }
            }
        }
        total
    }

    /// Unweighted per-term values of the last [`Energy::evaluate`] (NaN for skipped terms).
    pub fn last_terms(&self) -> &[(&'static str, f64)] {
        &self.last
    }

    /// Calls [`Term::update_multipliers`] on every term; returns the largest violation reported
    /// (`None` if no term has multipliers).
    pub fn update_multipliers(&mut self, u: &[f64]) -> Option<f64> {
        self.terms
            .iter_mut()
            .filter_map(|(_, t)| t.update_multipliers(u))
            .reduce(f64::max)
    }

    /// Sets the weight of every term called `name`; returns how many there were. O(terms).
    pub fn set_weight(&mut self, name: &str, weight: f64) -> usize {
        let mut k = 0;
        for (w, t) in &mut self.terms {
            if t.name() == name {
                *w = weight;
                k += 1;
            }
        }
        k
    }

    /// `(name, weight)` of every term.
    pub fn weights(&self) -> Vec<(&'static str, f64)> {
        self.terms.iter().map(|(w, t)| (t.name(), *w)).collect()
    }
}

impl Default for Energy {
    fn default() -> Self {
        Self::new()
    }
}

impl Objective for Energy {
    fn eval(&mut self, x: &[f64], grad: &mut [f64]) -> f64 {
        self.evaluate(x, grad)
    }

    fn terms(&self) -> Vec<(&'static str, f64)> {
        self.last.clone()
    }

    /// True when every term of non-zero weight is quadratic ([`Term::is_quadratic`]).
    fn is_quadratic(&self) -> bool {
        self.terms
            .iter()
            .all(|(w, t)| *w == 0.0 || t.is_quadratic())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn add_in_order_sums_each_entry_as_a_serial_loop_for_any_thread_count() {
        // three blocks and a partial one; magnitudes far apart, so the order of the additions
        // shows in the bits
        let n = 3 * ADD_BLOCK + 123;
        let part = |k: u64| -> Vec<f64> {
            (0..n as u64)
                .map(|i| {
                    let h = (i * 2_654_435_761 + k * 97) % 1000;
                    (h as f64 - 500.0) * 10f64.powi((k as i32) * 7 - 7)
                })
                .collect()
        };
        let parts = [part(0), part(1), part(2)];
        let refs: Vec<&[f64]> = parts.iter().map(|p| p.as_slice()).collect();
        let start: Vec<f64> = (0..n).map(|i| 1e-3 * i as f64).collect();
        let mut serial = start.clone();
        for p in &refs {
            for (a, &x) in serial.iter_mut().zip(*p) {
                *a += x;
            }
        }
        let mut other_order = start.clone();
        for p in refs.iter().rev() {
            for (a, &x) in other_order.iter_mut().zip(*p) {
                *a += x;
            }
        }
        assert_ne!(
            serial, other_order,
            "the order must matter for this test to mean anything"
        );
        for threads in [1, 2, 3] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let mut g = start.clone();
            pool.install(|| add_in_order(&mut g, &refs));
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&g), bits(&serial), "{threads} threads");
        }
    }
}
