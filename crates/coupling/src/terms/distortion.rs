//! The distortion term (eq. 14 with the kernel of eq. 24), in fixed column chunks.

use std::sync::Arc;

use optim::SparsePattern;

use crate::error::{CouplingError, Result};
use crate::geometry::GeodesicKernel;

use super::{Term, add_in_order, check_areas};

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
