//! The spectral read-off of a vertex map: sub-vertex points where the map's spectrally smoothed
//! image lies on the target surface (the vertex-to-point projection of Ezuz & Ben-Chen 2017,
//! "Deblurring and denoising of maps between shapes", applied to the functional map of the
//! spatial map's own vertex map).
//!
//! A vertex map `T` gives every source vertex `b` the target embedding `Ψ[T(b), :]`. Its
//! functional map, fitted by weighted least squares in the source basis (`Cᵀ = (ΦᵀWΦ)⁻¹ ΦᵀW
//! Ψ[T, :]`, `W` the source's vertex areas: for an M-orthonormal Φ and `W ∝ M` this is the
//! functional map `Ψ[T, :]ᵀ M Φ` of the point map, transposed), smooths that image: `q_b = (Φ Cᵀ)[b, :]` is what the `k` lowest source frequencies say the
//! image of `b` is. `ΨC`-style maps are linear on every target triangle, so the target point
//! whose embedding `Σ λ_i Ψ[v_i, :]` is nearest to `q_b` is found exactly, triangle by
//! triangle, among the faces around `T(b)`. A map that is right up to the mesh's sampling is
//! moved inside the triangles it should land in. The fit is invariant to the scale of the
//! weights and of each basis, so the bases may be given for the input meshes or their
//! unit-area copies (as everywhere in this crate).

use faer::linalg::matmul::matmul;
use faer::linalg::solvers::Solve;
use faer::{Accum, Mat, MatRef, Par, Side};
use meshio::{SurfacePoint, TriMesh};
use rayon::prelude::*;

use crate::error::{CouplingError, Result};
use crate::support::row_major;

/// Squared distance and barycentric weights of the point of the triangle `(e0, e1, e2)` (rows of
/// an embedding, any dimension) nearest to `q`. Exact: the unconstrained minimum when it lies
/// inside, else the best of the three edges' clamped minima.
fn project_triangle(e0: &[f64], e1: &[f64], e2: &[f64], q: &[f64]) -> (f64, [f64; 3]) {
    // x(s, t) = e0 + s u + t v, u = e1 − e0, v = e2 − e0, w = q − e0
    let (mut uu, mut uv, mut vv, mut uw, mut vw, mut ww) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for i in 0..q.len() {
        let (u, v, w) = (e1[i] - e0[i], e2[i] - e0[i], q[i] - e0[i]);
        uu += u * u;
        uv += u * v;
        vv += v * v;
        uw += u * w;
        vw += v * w;
        ww += w * w;
    }
    let d2 =
        |s: f64, t: f64| ww - 2.0 * (s * uw + t * vw) + s * s * uu + 2.0 * s * t * uv + t * t * vv;
    let det = uu * vv - uv * uv;
    if det > 1e-14 * (uu * vv).max(f64::MIN_POSITIVE) {
        let s = (vv * uw - uv * vw) / det;
        let t = (uu * vw - uv * uw) / det;
        if s >= 0.0 && t >= 0.0 && s + t <= 1.0 {
            return (d2(s, t).max(0.0), [1.0 - s - t, s, t]);
        }
    }
    let clamp01 = |x: f64| {
        if x.is_finite() {
            x.clamp(0.0, 1.0)
        } else {
            0.0
        }
    };
    // edge e0–e1 (t = 0), edge e0–e2 (s = 0), edge e1–e2 (s = 1 − t)
    let s01 = if uu > 0.0 { clamp01(uw / uu) } else { 0.0 };
    let t02 = if vv > 0.0 { clamp01(vw / vv) } else { 0.0 };
    // along e1 → e2: s = 1 − τ, t = τ; d/dτ = 0 at τ = ((v − u)·(w − u)) / ‖v − u‖²
    let ee = uu - 2.0 * uv + vv;
    let tau = if ee > 0.0 {
        clamp01((vw - uw - uv + uu) / ee)
    } else {
        0.0
    };
    let cands = [
        (d2(s01, 0.0), [1.0 - s01, s01, 0.0]),
        (d2(0.0, t02), [1.0 - t02, 0.0, t02]),
        (d2(1.0 - tau, tau), [0.0, 1.0 - tau, tau]),
    ];
    let mut best = cands[0];
    for c in &cands[1..] {
        if c.0 < best.0 {
            best = *c;
        }
    }
    (best.0.max(0.0), best.1)
}

/// Every row of `query` (n × k) projected onto the target surface in the embedding `emb`
/// (m × k, one row per target vertex, linear on each face): for source `b`, the point of the
/// faces within `rings` rings of `centres[b]` (`0`: the faces touching it; `1`: also those
/// touching its neighbours) whose embedding is nearest to `query[b, :]`. The centre vertex is a
/// corner of its faces, so the point is never farther in the embedding than the centre. A
/// point with all its weight (within 10⁻¹²) on one corner is returned as that
/// [`SurfacePoint::Vertex`]. A centre without faces returns itself.
///
/// Cost O(n · faces · k), faces ≈ 6 (`rings = 0`) or ≈ 24 (`rings = 1`) on a regular mesh;
/// parallel over the sources with the same result for any thread count.
///
/// # Errors
/// [`CouplingError::InvalidInput`] when the widths differ, `emb` does not have a row per target
/// vertex, `centres` has the wrong length or an entry out of range, or a value of `query` or
/// `emb` is not finite.
pub fn project_onto_surface(
    query: MatRef<'_, f64>,
    emb: MatRef<'_, f64>,
    target: &TriMesh,
    centres: &[u32],
    rings: usize,
) -> Result<Vec<SurfacePoint>> {
    let m = target.n_vertices();
    if query.ncols() != emb.ncols() || emb.nrows() != m {
        return Err(CouplingError::InvalidInput {
            what: "spectral embedding",
            reason: format!(
                "query {}×{}, target embedding {}×{} for {m} target vertices",
                query.nrows(),
                query.ncols(),
                emb.nrows(),
                emb.ncols()
            ),
        });
    }
    if centres.len() != query.nrows() || centres.iter().any(|&a| a as usize >= m) {
        return Err(CouplingError::InvalidInput {
            what: "centres",
            reason: format!(
                "{} centres for {} queries, or one ≥ {m}",
                centres.len(),
                query.nrows()
            ),
        });
    }
    let k = query.ncols();
    let emb = row_major(emb);
    let q_all = row_major(query);
    if emb.iter().chain(&q_all).any(|x| !x.is_finite()) {
        return Err(CouplingError::InvalidInput {
            what: "spectral embedding",
            reason: "a value of the query or the target embedding is not finite".to_string(),
        });
    }
    let row = |i: usize| i * k..(i + 1) * k;
    let faces = target.faces();
    let topo = target.topology();
    Ok((0..centres.len())
        .into_par_iter()
        .map_init(
            || (Vec::<u32>::new(), Vec::<u32>::new(), Vec::<u32>::new()),
            |(cand, ring, frontier), b| {
                let a = centres[b];
                cand.clear();
                ring.clear();
                ring.push(a);
                frontier.clear();
                frontier.push(a);
                for _ in 0..rings {
                    let start = ring.len();
                    for i in 0..frontier.len() {
                        for &w in topo.neighbors(frontier[i] as usize) {
                            if !ring.contains(&w) {
                                ring.push(w);
                            }
                        }
                    }
                    frontier.clear();
                    frontier.extend_from_slice(&ring[start..]);
                }
                for &v in ring.iter() {
                    cand.extend_from_slice(topo.vertex_faces(v as usize));
                }
                cand.sort_unstable();
                cand.dedup();
                let q = &q_all[row(b)];
                let mut best = (f64::INFINITY, SurfacePoint::Vertex(a));
                for &f in cand.iter() {
                    let [v0, v1, v2] = faces[f as usize];
                    let (d, w) = project_triangle(
                        &emb[row(v0 as usize)],
                        &emb[row(v1 as usize)],
                        &emb[row(v2 as usize)],
                        q,
                    );
                    if d < best.0 {
                        best = (d, SurfacePoint::Face { face: f, bary: w });
                    }
                }
                match best.1 {
                    SurfacePoint::Face { face, bary } => {
                        match (0..3).find(|&c| bary[c] >= 1.0 - 1e-12) {
                            Some(c) => SurfacePoint::Vertex(faces[face as usize][c]),
                            None => best.1,
                        }
                    }
                    v => v,
                }
            },
        )
        .collect())
}

/// The spectral read-off of the vertex map `vmap` (source → target): the least-squares
/// functional map of `vmap` in the first `k_s` columns of `phi` (n × k_s used) and the first
/// `k_t` of `psi` (m × k_t used), `Cᵀ = (ΦᵀWΦ)⁻¹ ΦᵀW Ψ[vmap, :]` with `W = diag(weights)`
/// (the source's vertex areas; `None`: unweighted), and every source vertex's smoothed image
/// `(Φ Cᵀ)[b, :]` projected onto the target surface around `vmap[b]`
/// ([`project_onto_surface`], `rings`). The result does not change when `phi` is replaced by
/// any basis of its span, `psi` by `c · psi · Q` (c ≠ 0, Q orthogonal) or the weights by a
/// common multiple: scaling either basis or the weights gives the same points.
///
/// Cost O(n · k_s · k_t) for the fit and O(n · faces · k_t) for the projection; O((n + m) · k)
/// memory. Linear in the vertex counts.
///
/// # Errors
/// [`CouplingError::InvalidInput`] for sizes that do not match, a map entry out of range,
/// weights that are not all finite and positive, non-finite basis values, or a source basis
/// whose first `k_s` columns
/// are (nearly) linearly dependent (a Cholesky pivot of the fit's Gram matrix below 10⁻¹⁰ of
/// its largest diagonal entry).
pub fn spectral_sub_vertex_map(
    phi: MatRef<'_, f64>,
    psi: MatRef<'_, f64>,
    k_s: usize,
    k_t: usize,
    vmap: &[u32],
    weights: Option<&[f64]>,
    target: &TriMesh,
    rings: usize,
) -> Result<Vec<SurfacePoint>> {
    let (n, m) = (phi.nrows(), psi.nrows());
    if let Some(w) = weights
        && (w.len() != n || w.iter().any(|&x| !(x.is_finite() && x > 0.0)))
    {
        return Err(CouplingError::InvalidInput {
            what: "spectral read-off weights",
            reason: format!(
                "{} weights for {n} source vertices, or one not finite and > 0",
                w.len()
            ),
        });
    }
    if k_s == 0 || k_t == 0 || k_s > phi.ncols() || k_t > psi.ncols() || vmap.len() != n {
        return Err(CouplingError::InvalidInput {
            what: "spectral read-off",
            reason: format!(
                "bases {}×{} and {}×{}, k = {k_s}, {k_t}, a map of {} entries",
                n,
                phi.ncols(),
                m,
                psi.ncols(),
                vmap.len()
            ),
        });
    }
    if let Some(b) = vmap.iter().position(|&a| a as usize >= m) {
        return Err(CouplingError::InvalidInput {
            what: "spectral read-off",
            reason: format!(
                "source vertex {b} maps to {} of {m} target vertices",
                vmap[b]
            ),
        });
    }
    let phi = phi.subcols(0, k_s);
    let psi = psi.subcols(0, k_t);
    let g = Mat::<f64>::from_fn(n, k_t, |i, j| psi[(vmap[i] as usize, j)]);
    // Φᵀ W Φ and Φᵀ W G (W = diag(weights), or I)
    let wphi = Mat::<f64>::from_fn(n, k_s, |i, j| weights.map_or(1.0, |w| w[i]) * phi[(i, j)]);
    let mut gram = Mat::<f64>::zeros(k_s, k_s);
    matmul(
        gram.as_mut(),
        Accum::Replace,
        wphi.transpose(),
        phi,
        1.0,
        Par::Seq,
    );
    let mut x = Mat::<f64>::zeros(k_s, k_t);
    matmul(
        x.as_mut(),
        Accum::Replace,
        wphi.transpose(),
        g.as_ref(),
        1.0,
        Par::Seq,
    );
    let llt = gram
        .llt(Side::Lower)
        .map_err(|e| CouplingError::InvalidInput {
            what: "source basis",
            reason: format!("its first {k_s} columns are linearly dependent ({e:?})"),
        })?;
    // a pivot at rounding level is a dependent column too
    let l = llt.L();
    let top = (0..k_s).map(|i| gram[(i, i)]).fold(0.0f64, f64::max);
    let weak = |i: usize| {
        (l[(i, i)] * l[(i, i)]).partial_cmp(&(1e-10 * top)) != Some(std::cmp::Ordering::Greater)
    };
    if (0..k_s).any(weak) {
        return Err(CouplingError::InvalidInput {
            what: "source basis",
            reason: format!("its first {k_s} columns are (nearly) linearly dependent"),
        });
    }
    llt.solve_in_place(x.as_mut());
    let mut q = Mat::<f64>::zeros(n, k_t);
    matmul(q.as_mut(), Accum::Replace, phi, x.as_ref(), 1.0, Par::Seq);
    project_onto_surface(q.as_ref(), psi, target, vmap, rings)
}

#[cfg(test)]
mod tests {
    use super::project_triangle;

    /// Brute force over a fine barycentric grid.
    fn brute(e: [&[f64]; 3], q: &[f64]) -> f64 {
        let n = 400;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let (s, t) = (i as f64 / n as f64, j as f64 / n as f64);
                let d: f64 = (0..q.len())
                    .map(|c| {
                        let x = (1.0 - s - t) * e[0][c] + s * e[1][c] + t * e[2][c];
                        (x - q[c]) * (x - q[c])
                    })
                    .sum();
                best = best.min(d);
            }
        }
        best
    }

    #[test]
    fn the_projection_onto_a_triangle_is_the_nearest_point() {
        // deterministic pseudo-random triangles and queries in ℝ⁵, inside and outside
        let mut s = 12345u64;
        let mut r = || {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
        };
        for _ in 0..60 {
            let e: Vec<Vec<f64>> = (0..3).map(|_| (0..5).map(|_| r()).collect()).collect();
            let q: Vec<f64> = (0..5).map(|_| 1.5 * r()).collect();
            let (d, w) = project_triangle(&e[0], &e[1], &e[2], &q);
            assert!(w.iter().all(|&x| x >= 0.0) && (w.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            // the weights reproduce the distance
            let dw: f64 = (0..5)
                .map(|c| {
                    let x = w[0] * e[0][c] + w[1] * e[1][c] + w[2] * e[2][c];
                    (x - q[c]) * (x - q[c])
                })
                .sum();
            assert!((dw - d).abs() < 1e-10, "{dw} {d}");
            let b = brute([&e[0], &e[1], &e[2]], &q);
            assert!(d <= b + 1e-12, "projection {d} above the grid's best {b}");
            assert!(b - d < 1e-3 * (1.0 + b), "grid {b}, projection {d}");
        }
    }

    #[test]
    fn a_point_of_the_triangle_projects_onto_itself() {
        let e0 = [0.0, 0.0, 1.0];
        let e1 = [1.0, 0.0, 1.0];
        let e2 = [0.0, 2.0, 1.0];
        let q = [0.25, 0.5, 1.0];
        let (d, w) = project_triangle(&e0, &e1, &e2, &q);
        assert!(d < 1e-15);
        assert!((w[1] - 0.25).abs() < 1e-12 && (w[2] - 0.25).abs() < 1e-12);
        // a degenerate (collinear) triangle still gives its nearest point
        let (d, w) = project_triangle(&e0, &e1, &[2.0, 0.0, 1.0], &[0.5, 1.0, 1.0]);
        assert!((d - 1.0).abs() < 1e-12, "{d} {w:?}");
    }
}
