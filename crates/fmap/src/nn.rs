//! The exact nearest-neighbour kernel behind [`crate::nearest_neighbors`]: a single-precision
//! GEMM screen with a rigorous rounding bound, then an exact double-precision re-check.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatRef, Par, RowRef};
use rayon::prelude::*;

/// Queries per block (one rayon task; the score tile is `DATA_TILE × QUERY_BLOCK` f32).
const QUERY_BLOCK: usize = 128;
/// Data rows per tile: 2048 × 128 × 4 B = 1 MiB of scores, resident in L2.
const DATA_TILE: usize = 2048;

/// The naive double-precision nearest row of `data_t` (`d × n_d`, one data row per column) to
/// `q`: first index minimizing `Σ_c (q_c − x_c)²` (strict `<`).
pub(crate) fn exact_row(q: RowRef<'_, f64>, data_t: MatRef<'_, f64>) -> usize {
    let mut best = 0;
    let mut best_d = f64::INFINITY;
    for j in 0..data_t.ncols() {
        let s = exact_dist(q, data_t, j);
        if s < best_d {
            best_d = s;
            best = j;
        }
    }
    best
}

#[inline]
fn exact_dist(q: RowRef<'_, f64>, data_t: MatRef<'_, f64>, j: usize) -> f64 {
    let x = data_t.col(j);
    let mut s = 0.0;
    for c in 0..q.ncols() {
        let t = q[c] - x[c];
        s += t * t;
    }
    s
}

/// The scans of one score tile (all queries of a block), generic over the SIMD instruction
/// set ([`pulp::Arch::dispatch`] picks the best available one at run time).
struct TileScan<'a> {
    /// Dot products in the first `tl` rows (one query per column); overwritten with the scores.
    g: &'a mut Mat<f32>,
    /// Rows of the tile.
    tl: usize,
    /// `‖x‖²` of the tile's data rows (f32).
    norms: &'a [f32],
    /// Index of the tile's first data row.
    offset: usize,
    /// Twice the screening bound per query.
    two_e: &'a [f64],
    /// Running screened minimum per query.
    best: &'a mut [f32],
    /// Candidates `(query, data row, screened score)`, appended query by query, each query's
    /// rows in index order.
    cand: &'a mut Vec<(u32, u32, f32)>,
}

impl pulp::WithSimd for TileScan<'_> {
    type Output = ();

    #[inline(always)]
    fn with_simd<S: pulp::Simd>(self, simd: S) {
        let TileScan {
            g,
            tl,
            norms,
            offset,
            two_e,
            best,
            cand,
        } = self;
        let (nh, nt) = S::as_simd_f32s(norms);
        let lanes = core::mem::size_of::<S::f32s>() / core::mem::size_of::<f32>();
        let two = simd.splat_f32s(2.0);
        for r in 0..best.len() {
            let col = &mut g.col_as_slice_mut(r)[..tl];
            // pass 1: scores ‖x‖² − 2g in place, and their minimum (NaN-ignoring: a NaN
            // minimum sends the row to the exhaustive scan anyway)
            let tile_min = {
                let (gh, gt) = S::as_mut_simd_f32s(col);
                // four independent minima (the min latency would bound one accumulator)
                let inf = simd.splat_f32s(f32::INFINITY);
                let mut m = [inf; 4];
                let (g4, g1) = gh.as_chunks_mut::<4>();
                let (n4, n1) = nh.as_chunks::<4>();
                for (gv, nv) in g4.iter_mut().zip(n4) {
                    for l in 0..4 {
                        let v = simd.sub_f32s(nv[l], simd.mul_f32s(two, gv[l]));
                        gv[l] = v;
                        m[l] = simd.min_f32s(v, m[l]);
                    }
                }
                for (gv, &nv) in g1.iter_mut().zip(n1) {
                    let v = simd.sub_f32s(nv, simd.mul_f32s(two, *gv));
                    *gv = v;
                    m[0] = simd.min_f32s(v, m[0]);
                }
                let m01 = simd.min_f32s(m[0], m[1]);
                let m23 = simd.min_f32s(m[2], m[3]);
                let mut tm = simd.reduce_min_f32s(simd.min_f32s(m01, m23));
                for (gv, &nv) in gt.iter_mut().zip(nt) {
                    let v = nv - 2.0 * *gv;
                    *gv = v;
                    tm = if v < tm { v } else { tm };
                }
                tm
            };
            if tile_min.is_nan() {
                best[r] = f32::NAN;
            } else if tile_min < best[r] {
                best[r] = tile_min;
            }
            // pass 2: every row within twice the bound of the running minimum
            let thr = f32_up(best[r] as f64 + two_e[r]);
            let tv = simd.splat_f32s(thr);
            let out = &mut *cand;
            let col: &[f32] = col;
            let (gh, _) = S::as_simd_f32s(col);
            for (ci, gv) in gh.iter().enumerate() {
                let mask = simd.less_than_or_equal_f32s(*gv, tv);
                if simd.first_true_m32s(mask) < lanes {
                    let start = ci * lanes;
                    for (l, &v) in col[start..start + lanes].iter().enumerate() {
                        if v <= thr {
                            out.push((r as u32, (offset + start + l) as u32, v));
                        }
                    }
                }
            }
            let start = gh.len() * lanes;
            for (l, &v) in col[start..].iter().enumerate() {
                if v <= thr {
                    out.push((r as u32, (offset + start + l) as u32, v));
                }
            }
        }
    }
}

/// `f32` rounded upwards from `x` (so that `(x as f32) ≥ x` after the cast).
#[inline(always)]
fn f32_up(x: f64) -> f32 {
    let y = x as f32;
    if (y as f64) < x { y.next_up() } else { y }
}

/// The screened exact search (arguments checked by the caller: same column count, data
/// non-empty).
///
/// Bound: with `u = 2⁻²⁴`, casting both operands to f32, the f32 dot product of length `d`,
/// the f32 norm and the final `‖x‖² − 2g` differ from the exact score `‖x‖² − 2⟨q, x⟩` by at most
/// `((d + 3) · 2‖q‖‖x‖ + 2‖x‖²) u` (to first order); `e = 4 (d + 4) u (2‖q‖ M + M²)` with
/// `M = max ‖x‖` is over twice that, the slack covering the double-precision rounding of the
/// reference sums. The true nearest row `j*` satisfies
/// `s̃_{j*} ≤ s_{j*} + e ≤ s_best + e ≤ s̃_best + 2e`, so every row within `2e` of the screened
/// minimum is a candidate and the exact re-check over them (in index order, strict `<`)
/// reproduces the naive brute force.
pub(crate) fn screened(query: MatRef<'_, f64>, data: MatRef<'_, f64>) -> Vec<u32> {
    let nd = data.nrows();
    let d = data.ncols();
    let nq = query.nrows();
    let norms: Vec<f64> = (0..nd)
        .map(|j| (0..d).map(|c| data[(j, c)] * data[(j, c)]).sum())
        .collect();
    let norms32: Vec<f32> = norms.iter().map(|&v| v as f32).collect();
    let max_norm = norms.iter().fold(0.0f64, |m, &v| m.max(v)).sqrt();
    let data32 = Mat::<f32>::from_fn(nd, d, |i, j| data[(i, j)] as f32);
    // data rows as contiguous columns for the exact re-scoring
    let data_t = data.transpose().to_owned();
    let u = f32::EPSILON as f64 * 0.5;
    let tile = DATA_TILE.min(nd);
    let arch = pulp::Arch::new();
    let out: Vec<Vec<u32>> = (0..nq.div_ceil(QUERY_BLOCK))
        .into_par_iter()
        .map_init(
            // score tile and candidate buffer, reused by the blocks of one worker (the tile is
            // overwritten by each GEMM, the buffer cleared per block)
            || (Mat::<f32>::zeros(tile, QUERY_BLOCK.min(nq)), Vec::new()),
            |(g, cand), b| {
                let start = b * QUERY_BLOCK;
                let len = QUERY_BLOCK.min(nq - start);
                // the block's queries as columns (d × len): the GEMM's right factor column-major
                let qbt = Mat::<f32>::from_fn(d, len, |c, i| query[(start + i, c)] as f32);
                // twice the screening error bound, per query, as f32 rounded up
                let two_e: Vec<f64> = (0..len)
                    .map(|r| {
                        let qrow = query.row(start + r);
                        let qn = (0..d).map(|c| qrow[c] * qrow[c]).sum::<f64>().sqrt();
                        2.0 * 4.0
                            * (d as f64 + 4.0)
                            * u
                            * (2.0 * qn * max_norm + max_norm * max_norm)
                    })
                    .collect();
                let mut best = vec![f32::INFINITY; len];
                cand.clear();
                let mut t0 = 0;
                while t0 < nd {
                    let tl = tile.min(nd - t0);
                    let mut gt = g.as_mut().submatrix_mut(0, 0, tl, len);
                    matmul(
                        gt.as_mut(),
                        Accum::Replace,
                        data32.as_ref().subrows(t0, tl),
                        qbt.as_ref(),
                        1.0f32,
                        Par::Seq,
                    );
                    // the scans, compiled for the best available SIMD instruction set
                    arch.dispatch(TileScan {
                        g: &mut *g,
                        tl,
                        norms: &norms32[t0..t0 + tl],
                        offset: t0,
                        two_e: &two_e,
                        best: &mut best,
                        cand: &mut *cand,
                    });
                    t0 += tl;
                }
                // one tile: already grouped by query; several: grouped by tile, then query
                // (the stable sort keeps each query's rows in index order)
                if nd > tile {
                    cand.sort_by_key(|e| e.0);
                }
                let mut next = 0;
                (0..len)
                    .map(|r| {
                        let qrow = query.row(start + r);
                        let thr = f32_up(best[r] as f64 + two_e[r]);
                        let mut bj = usize::MAX;
                        let mut bd = f64::INFINITY;
                        let first = next;
                        while next < cand.len() && cand[next].0 as usize == r {
                            next += 1;
                        }
                        for &(_, j, v) in &cand[first..next] {
                            if v <= thr {
                                let s = exact_dist(qrow, data_t.as_ref(), j as usize);
                                if s < bd {
                                    bd = s;
                                    bj = j as usize;
                                }
                            }
                        }
                        if bj == usize::MAX || !best[r].is_finite() || !two_e[r].is_finite() {
                            // non-finite scores: the exhaustive scan decides
                            bj = exact_row(qrow, data_t.as_ref());
                        }
                        bj as u32
                    })
                    .collect()
            },
        )
        .collect();
    out.into_iter().flatten().collect()
}

/// A data set prepared once for many exact nearest-neighbour searches among subsets of its
/// rows ([`Prepared::nearest_among`]): the rows as f64 and f32 columns and their squared norms.
pub(crate) struct Prepared {
    /// Data rows as columns (`d × n_d`), for the exact re-check.
    data_t: Mat<f64>,
    /// The same in f32, for the screening GEMM.
    data32_t: Mat<f32>,
    /// `‖x‖²` of every row, rounded to f32.
    norms32: Vec<f32>,
    /// `max ‖x‖` over all rows.
    max_norm: f64,
}

impl Prepared {
    /// Prepares `data` (`n_d × d`). O(n_d d).
    pub(crate) fn new(data: MatRef<'_, f64>) -> Prepared {
        let data_t = data.transpose().to_owned();
        let d = data.ncols();
        let norms: Vec<f64> = (0..data.nrows())
            .map(|j| {
                let x = data_t.col(j);
                (0..d).map(|c| x[c] * x[c]).sum()
            })
            .collect();
        Prepared {
            data32_t: Mat::<f32>::from_fn(d, data.nrows(), |c, j| data_t[(c, j)] as f32),
            norms32: norms.iter().map(|&v| v as f32).collect(),
            max_norm: norms.iter().fold(0.0f64, |m, &v| m.max(v)).sqrt(),
            data_t,
        }
    }

    /// For every row of `query` (`n_q × d`), the nearest data row among `cand` (data row
    /// indices, ascending): the first candidate minimizing the exact double-precision
    /// `Σ_c (q_c − x_c)²`, as [`exact_row`] over the candidate rows alone, so the naive brute
    /// force on the gathered candidates equals it. The same f32 screen with a rigorous bound
    /// and exact re-check as [`screened`] (the bound uses the norm of the largest data row).
    /// O(n_q · |cand| · d), single-threaded. `cand` must be non-empty.
    pub(crate) fn nearest_among(&self, query: MatRef<'_, f64>, cand: &[u32]) -> Vec<u32> {
        let d = self.data_t.nrows();
        let nq = query.nrows();
        let nc = cand.len();
        let c32 = Mat::<f32>::from_fn(d, nc, |c, i| self.data32_t[(c, cand[i] as usize)]);
        let qbt = Mat::<f32>::from_fn(d, nq, |c, i| query[(i, c)] as f32);
        let mut g = Mat::<f32>::zeros(nc, nq);
        matmul(
            g.as_mut(),
            Accum::Replace,
            c32.as_ref().transpose(),
            qbt.as_ref(),
            1.0f32,
            Par::Seq,
        );
        let u = f32::EPSILON as f64 * 0.5;
        let m = self.max_norm;
        (0..nq)
            .map(|r| {
                let qrow = query.row(r);
                let qn = (0..d).map(|c| qrow[c] * qrow[c]).sum::<f64>().sqrt();
                let two_e = 2.0 * 4.0 * (d as f64 + 4.0) * u * (2.0 * qn * m + m * m);
                let col = g.col_as_slice(r);
                let scores = cand
                    .iter()
                    .zip(col)
                    .map(|(&j, &gv)| self.norms32[j as usize] - 2.0 * gv);
                let best = scores
                    .clone()
                    .fold(f32::INFINITY, |a, v| if v < a { v } else { a });
                if !best.is_finite() || !two_e.is_finite() {
                    // non-finite scores: the exhaustive scan of the candidates decides
                    let sub = Mat::from_fn(d, nc, |c, i| self.data_t[(c, cand[i] as usize)]);
                    return cand[exact_row(qrow, sub.as_ref())];
                }
                let thr = f32_up(best as f64 + two_e);
                let mut bj = cand[0];
                let mut bd = f64::INFINITY;
                for (&j, v) in cand.iter().zip(scores) {
                    if v <= thr {
                        let s = exact_dist(qrow, self.data_t.as_ref(), j as usize);
                        if s < bd {
                            bd = s;
                            bj = j;
                        }
                    }
                }
                bj
            })
            .collect()
    }
}
