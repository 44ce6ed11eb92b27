//! Reduced linear operators of descriptors: the multiplication operators of descriptor
//! commutativity (Nogneng & Ovsjanikov 2017) and the orientation operators of Ren et al. 2018,
//! as pyFM builds them.

use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, MatMut, MatRef, Par};
use meshio::TriMesh;
use rayon::prelude::*;
use spectral::Basis;

/// Multiplication operators `Φ[:, :k]ᵀ M diag(f_q) Φ[:, :k]` (k × k, symmetric) of the columns
/// `f_q` of `descr` (n × q). O(q · n · k²), one GEMM per chunk of columns.
pub fn multiplication_operators(basis: &Basis, k: usize, descr: MatRef<'_, f64>) -> Vec<Mat<f64>> {
    let phi = basis.vectors.as_ref().subcols(0, k);
    let n = basis.n();
    // M Φ (n × k), used as the transposed view (faer's GEMM with a k × n column-major left
    // factor and the transposed stacked block was measured ~20× slower)
    let mut w = phi.to_owned();
    for r in 0..k {
        for i in 0..n {
            w[(i, r)] *= basis.mass[i];
        }
    }
    let phit = vertex_major(phi);
    chunked(
        descr.ncols(),
        k,
        n,
        false,
        |q, mut yt| {
            for i in 0..n {
                let f = descr[(i, q)];
                let src = &phit[i * k..(i + 1) * k];
                for (d, &s) in column(&mut yt, i).iter_mut().zip(src) {
                    *d = f * s;
                }
            }
        },
        w.as_ref().transpose(),
    )
}

/// Orientation operators `Φ[:, :k]ᵀ W(f_q) Φ[:, :k]` (k × k) of the columns of `descr` on
/// `mesh` (the mesh the basis was computed on): `W(f) g` is, at each vertex, the area-weighted
/// average over the adjacent faces of `⟨n × ∇f, ∇g⟩` (pyFM `get_orientation_op`; the inverse
/// vertex area of pyFM's operator cancels against the mass of the projection). With
/// `reversing`, the operators are negated (orientation-reversing maps, to be used on one of
/// the two shapes). O(q · (f k + n k²)).
pub fn orientation_operators(
    mesh: &TriMesh,
    basis: &Basis,
    k: usize,
    descr: MatRef<'_, f64>,
    reversing: bool,
) -> Vec<Mat<f64>> {
    let n = basis.n();
    let phi = basis.vectors.as_ref().subcols(0, k);
    let pos = mesh.positions();
    // per face: the three edge coefficients a=(i0,i1), (i1,i2), (i2,i0) need, per descriptor,
    // Sij = ⅓⟨Jc_next, rot⟩ and Sji = ⅓⟨Jc_prev, rot⟩ (pyFM's index pattern)
    struct FaceGeo {
        v: [usize; 3],
        jc: [[f64; 3]; 3],
        g2: [f64; 3],
        g3: [f64; 3],
        nrm: [f64; 3],
    }
    let faces: Vec<FaceGeo> = mesh
        .faces()
        .iter()
        .enumerate()
        .map(|(fi, f)| {
            let [a, b, c] = [f[0] as usize, f[1] as usize, f[2] as usize];
            let (v1, v2, v3) = (pos[a], pos[b], pos[c]);
            let nrm = mesh.face_normal(fi);
            let area = mesh.face_area(fi).max(f64::MIN_POSITIVE);
            let half = |x: [f64; 3]| [x[0] / 2.0, x[1] / 2.0, x[2] / 2.0];
            let jc1 = half(cross(nrm, sub(v3, v2)));
            let jc2 = half(cross(nrm, sub(v1, v3)));
            let jc3 = half(cross(nrm, sub(v2, v1)));
            let s = 1.0 / (2.0 * area);
            let g2 = scale(cross(nrm, sub(v1, v3)), s);
            let g3 = scale(cross(nrm, sub(v2, v1)), s);
            FaceGeo {
                v: [a, b, c],
                jc: [jc1, jc2, jc3],
                g2,
                g3,
                nrm,
            }
        })
        .collect();
    let sign = if reversing { -1.0 } else { 1.0 };
    let phit = vertex_major(phi);
    let arch = pulp::Arch::new();
    chunked(
        descr.ncols(),
        k,
        n,
        true,
        // compiled for the best instruction set the processor has (pulp dispatches at run
        // time): wider vectors, the same operations per entry (separate multiplies and adds,
        // no fused multiply-add), so the same values
        |q, mut yt| {
            arch.dispatch(|| {
                for fg in &faces {
                    let [a, b, c] = fg.v;
                    let (fa, fb, fc) = (descr[(a, q)], descr[(b, q)], descr[(c, q)]);
                    let grad = add(scale(fg.g2, fb - fa), scale(fg.g3, fc - fa));
                    let rot = cross(fg.nrm, grad);
                    let [jc1, jc2, jc3] = fg.jc;
                    let sij = [
                        dot(jc2, rot) / 3.0,
                        dot(jc3, rot) / 3.0,
                        dot(jc1, rot) / 3.0,
                    ];
                    let sji = [
                        dot(jc1, rot) / 3.0,
                        dot(jc2, rot) / 3.0,
                        dot(jc3, rot) / 3.0,
                    ];
                    let pairs = [(a, b), (b, c), (c, a)];
                    for (e, &(i, j)) in pairs.iter().enumerate() {
                        // W[i, j] += sij, W[j, i] += sji, W[i, i] -= sij, W[j, j] -= sji; the two
                        // columns are updated one after the other: each entry gets the same
                        // additions in the same order as in one interleaved loop (also for a
                        // degenerate face with i = j, whose two terms are both s · 0)
                        let (s1, s2) = (sij[e] * sign, sji[e] * sign);
                        let (pi, pj) = (&phit[i * k..(i + 1) * k], &phit[j * k..(j + 1) * k]);
                        for ((y, &xi), &xj) in column(&mut yt, i).iter_mut().zip(pi).zip(pj) {
                            *y += s1 * (xj - xi);
                        }
                        for ((y, &xi), &xj) in column(&mut yt, j).iter_mut().zip(pi).zip(pj) {
                            *y += s2 * (xi - xj);
                        }
                    }
                }
            })
        },
        phi.transpose(),
    )
}

/// `Φ` (n × k) as one vector, vertex by vertex: entries `i k .. (i + 1) k` are row `i`.
fn vertex_major(phi: MatRef<'_, f64>) -> Vec<f64> {
    let (n, k) = (phi.nrows(), phi.ncols());
    let mut out = Vec::with_capacity(n * k);
    for i in 0..n {
        out.extend((0..k).map(|c| phi[(i, c)]));
    }
    out
}

/// Column `i` of a block whose rows are contiguous (a row range of a column-major matrix), as
/// a slice.
#[inline(always)]
fn column<'a>(m: &'a mut MatMut<'_, f64>, i: usize) -> &'a mut [f64] {
    m.as_mut()
        .col_mut(i)
        .try_as_col_major_mut()
        .expect("blocks of a column-major matrix have unit row stride")
        .as_slice_mut()
}

/// Computes `left · Y_q` (k × k) for q in 0..count, where `fill(q, Yᵀ)` writes the transpose
/// (k × n) of the n × k matrix `Y_q` into its block (zeroed first when `accumulates`); batched
/// into GEMMs of up to 8 operators, with one reused buffer (no per-chunk allocation or copy);
/// the blocks of a batch are filled in parallel (rayon), which leaves every value unchanged.
fn chunked(
    count: usize,
    k: usize,
    n: usize,
    accumulates: bool,
    fill: impl Fn(usize, MatMut<'_, f64>) + Sync,
    left: MatRef<'_, f64>,
) -> Vec<Mat<f64>> {
    const CHUNK: usize = 8;
    let mut out = Vec::with_capacity(count);
    let mut big = Mat::<f64>::zeros(CHUNK.min(count) * k, n);
    let mut prod = Mat::<f64>::zeros(k, CHUNK.min(count) * k);
    let mut q0 = 0;
    while q0 < count {
        let len = CHUNK.min(count - q0);
        // the blocks are disjoint row ranges: filled in parallel, each as it would be alone
        let mut blocks = Vec::with_capacity(len);
        let mut rest = big.as_mut().subrows_mut(0, len * k);
        for _ in 0..len {
            let (blk, tail) = rest.split_at_row_mut(k);
            blocks.push(blk);
            rest = tail;
        }
        blocks.into_par_iter().enumerate().for_each(|(t, mut blk)| {
            if accumulates {
                blk.fill(0.0);
            }
            fill(q0 + t, blk);
        });
        let mut pr = prod.as_mut().subcols_mut(0, len * k);
        matmul(
            pr.as_mut(),
            Accum::Replace,
            left,
            big.as_ref().subrows(0, len * k).transpose(),
            1.0,
            Par::Seq,
        );
        for t in 0..len {
            out.push(prod.as_ref().subcols(t * k, k).to_owned());
        }
        q0 += len;
    }
    out
}

#[inline(always)]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}
#[inline(always)]
fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}
#[inline(always)]
fn scale(a: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] * s, a[1] * s, a[2] * s]
}
#[inline(always)]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
#[inline(always)]
fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}
