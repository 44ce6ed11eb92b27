//! Geodesic lateration: a sub-vertex refinement of a map by its distances to landmarks
//! (an extension beyond the paper's energy, see docs/RESULTS.md).
//!
//! A near-isometric map preserves geodesic distances. Given a map `T` (one surface point per
//! source vertex), take `K` farthest-point landmarks `l_k` on the source and their images
//! `T(l_k)`; every source vertex `x` is then moved to the target point `y` near `T(x)` whose
//! distances to the images best match the source distances, in weighted least squares:
//!
//! `y = argmin_y Σ_k w_k(x) (d_M(y, T(l_k)) − d_N(x, l_k))²`,  `w_k(x) = exp(−d_N(x, l_k)² / 2s²)`,
//!
//! with `d_M` linear inside each target triangle (the fields are sampled at the vertices), so
//! each candidate triangle is a 2 × 2 least-squares problem on its barycentric weights, clamped
//! to the triangle. The landmarks' images move with the map; a few rounds are made.
//!
//! The distances are normalized by √area on each shape, so shapes of different scale match.
//! Cost per round: `K` full marches on the target (`O(K m log m)`, in parallel over the
//! landmarks) and `O(n · faces within the search rings · K)` for the fits (in parallel over
//! the source vertices); memory `O((n + m) K)`. Deterministic for any thread count (every
//! vertex's fit is independent, and the marches are per landmark).

use meshio::{SurfacePoint, TriMesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{CouplingError, Result};

/// Options of [`laterate`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LaterationOptions {
    /// Landmarks: farthest-point samples on the source (default 64).
    pub landmarks: usize,
    /// Rounds (default 3): each recomputes the landmarks' images and refits every vertex.
    pub rounds: usize,
    /// Weight scale `s` of a landmark, relative to √(source area) (default 0.25).
    pub scale: f64,
    /// Landmarks closer than this many source mean edge lengths to the vertex are ignored
    /// (default 0: none): their images carry the map's own error at that place.
    pub exclude_edges: f64,
    /// Candidate triangles: those around the target vertices within this many rings of the
    /// current image's nearest vertex (default 2).
    pub rings: usize,
    /// Over-relaxation ω of every move (default 1: the fitted point itself; ω > 1 moves
    /// `ω` times as far in space and projects back onto the target surface).
    pub relaxation: f64,
}

impl Default for LaterationOptions {
    fn default() -> Self {
        Self {
            landmarks: 64,
            rounds: 3,
            scale: 0.25,
            exclude_edges: 0.0,
            rings: 2,
            relaxation: 1.0,
        }
    }
}

/// What [`laterate`] did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct LaterationReport {
    /// Per round: mean move of the points (target √area units, Euclidean).
    pub mean_move: Vec<f64>,
    /// Per round: the mean weighted residual `√(Σ w r² / Σ w)` after the fit (√area units).
    pub residual: Vec<f64>,
}

/// Refines `map` (one target point per source vertex) by geodesic lateration (module doc).
///
/// # Errors
/// [`CouplingError::InvalidInput`] for a map of the wrong length, invalid points, or meshes
/// with fewer vertices than landmarks; geodesic errors from the marches.
pub fn laterate(
    source: &TriMesh,
    target: &TriMesh,
    map: &[SurfacePoint],
    opts: &LaterationOptions,
) -> Result<(Vec<SurfacePoint>, LaterationReport)> {
    let n = source.n_vertices();
    if map.len() != n {
        return Err(CouplingError::InvalidInput {
            what: "map",
            reason: format!("{} points for {n} source vertices", map.len()),
        });
    }
    for (i, p) in map.iter().enumerate() {
        p.check(target.n_vertices(), target.n_faces())
            .map_err(|reason| CouplingError::InvalidInput {
                what: "map",
                reason: format!("source vertex {i}: {reason}"),
            })?;
    }
    let k = opts.landmarks.min(n);
    if k < 3 || !(opts.scale > 0.0) {
        return Err(CouplingError::InvalidInput {
            what: "lateration options",
            reason: format!("need ≥ 3 landmarks and scale > 0 (got {k}, {})", opts.scale),
        });
    }
    let fm_n = geodesics::FastMarching::new(source);
    let fm_m = geodesics::FastMarching::new(target);
    let geo = |which| move |source| CouplingError::Geodesics { which, source };
    let marks = fm_n.farthest_point_sampling(k, 0).map_err(geo("source"))?;
    let sq_n = source.total_area().sqrt();
    let sq_m = target.total_area().sqrt();
    let src_pts: Vec<SurfacePoint> = marks.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
    // vertex-major n × K source fields, normalized
    let dn = vertex_major(
        &fm_n.par_distances(&src_pts, None).map_err(geo("source"))?,
        n,
        1.0 / sq_n,
    );
    let s2 = 2.0 * (opts.scale).powi(2);
    let excl = opts.exclude_edges * source.mean_edge_length() / sq_n;
    let weights: Vec<f64> = dn
        .iter()
        .map(|&d| {
            if d < excl || !d.is_finite() {
                0.0
            } else {
                (-d * d / s2).exp()
            }
        })
        .collect();
    let topo = target.topology();
    let faces = target.faces();
    let pos = target.positions();
    let locator = (opts.relaxation != 1.0).then(|| meshio::SurfaceLocator::new(target));
    let mut cur = map.to_vec();
    let mut report = LaterationReport::default();
    for _ in 0..opts.rounds {
        let images: Vec<SurfacePoint> = marks.iter().map(|&v| cur[v as usize]).collect();
        let dm = vertex_major(
            &fm_m.par_distances(&images, None).map_err(geo("target"))?,
            target.n_vertices(),
            1.0 / sq_m,
        );
        let fits: Vec<(SurfacePoint, f64, f64)> = (0..n)
            .into_par_iter()
            .map_init(Vec::new, |scratch, x| {
                let t = &dn[x * k..(x + 1) * k];
                let w = &weights[x * k..(x + 1) * k];
                let start = cur[x].nearest_vertex(faces);
                let cand = ring_faces(topo, start, opts.rings, scratch);
                let mut best = (cur[x], f64::INFINITY);
                for &f in &cand {
                    let (p, r) = fit_face(faces[f as usize], f, &dm, k, t, w);
                    if r < best.1 {
                        best = (p, r);
                    }
                }
                if let Some(loc) = &locator {
                    let (p0, p1) = (point(pos, faces, &cur[x]), point(pos, faces, &best.0));
                    let q = std::array::from_fn(|d| p0[d] + opts.relaxation * (p1[d] - p0[d]));
                    if let Some((sp, _)) = loc.closest(q) {
                        best.0 = sp;
                    }
                }
                let wsum: f64 = w.iter().sum();
                let moved = dist3(point(pos, faces, &cur[x]), point(pos, faces, &best.0)) / sq_m;
                (best.0, (best.1 / wsum.max(1e-300)).sqrt(), moved)
            })
            .collect();
        let mut mv = 0.0;
        let mut res = 0.0;
        for (i, (p, r, m)) in fits.into_iter().enumerate() {
            cur[i] = p;
            res += r;
            mv += m;
        }
        report.mean_move.push(mv / n as f64);
        report.residual.push(res / n as f64);
    }
    Ok((cur, report))
}

/// Transposes K fields of length `len` into `len × K` (vertex-major), scaled.
fn vertex_major(fields: &[Vec<f64>], len: usize, scale: f64) -> Vec<f64> {
    let k = fields.len();
    let mut out = vec![0.0; len * k];
    for (j, f) in fields.iter().enumerate() {
        for (v, &d) in f.iter().enumerate() {
            out[v * k + j] = d * scale;
        }
    }
    out
}

/// Faces incident to the vertices within `rings` rings of `start`.
fn ring_faces(topo: &meshio::Topology, start: u32, rings: usize, seen: &mut Vec<u32>) -> Vec<u32> {
    seen.clear();
    seen.push(start);
    let mut lo = 0;
    for _ in 0..rings {
        let hi = seen.len();
        for i in lo..hi {
            for &nb in topo.neighbors(seen[i] as usize) {
                if !seen.contains(&nb) {
                    seen.push(nb);
                }
            }
        }
        lo = hi;
    }
    let mut f: Vec<u32> = seen
        .iter()
        .flat_map(|&v| topo.vertex_faces(v as usize).iter().copied())
        .collect();
    f.sort_unstable();
    f.dedup();
    f
}

/// Weighted least squares of the linear interpolant on face `f` against the targets `t`:
/// the best point of the triangle and its weighted squared residual.
fn fit_face(
    tri: [u32; 3],
    f: u32,
    dm: &[f64],
    k: usize,
    t: &[f64],
    w: &[f64],
) -> (SurfacePoint, f64) {
    let da = &dm[tri[0] as usize * k..][..k];
    let db = &dm[tri[1] as usize * k..][..k];
    let dc = &dm[tri[2] as usize * k..][..k];
    // r = (da − t) + u (db − da) + v (dc − da)
    let (mut a11, mut a12, mut a22, mut b1, mut b2, mut c0) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for j in 0..k {
        let (e0, e1, e2) = (da[j] - t[j], db[j] - da[j], dc[j] - da[j]);
        if !(e0.is_finite() && e1.is_finite() && e2.is_finite()) {
            continue;
        }
        let wj = w[j];
        a11 += wj * e1 * e1;
        a12 += wj * e1 * e2;
        a22 += wj * e2 * e2;
        b1 += wj * e1 * e0;
        b2 += wj * e2 * e0;
        c0 += wj * e0 * e0;
    }
    let val = |u: f64, v: f64| {
        c0 + 2.0 * (u * b1 + v * b2) + u * u * a11 + 2.0 * u * v * a12 + v * v * a22
    };
    let mut best = (0.0, 0.0, c0);
    let mut inside = false;
    let det = a11 * a22 - a12 * a12;
    if det > 1e-300 {
        let u = (-b1 * a22 + b2 * a12) / det;
        let v = (-b2 * a11 + b1 * a12) / det;
        if u >= 0.0 && v >= 0.0 && u + v <= 1.0 {
            best = (u, v, val(u, v));
            inside = true;
        }
    }
    if !inside {
        // the edges: v = 0, u = 0, u + v = 1
        let cands = [
            (clamp01(if a11 > 0.0 { -b1 / a11 } else { 0.0 }), 0.0),
            (0.0, clamp01(if a22 > 0.0 { -b2 / a22 } else { 0.0 })),
            {
                // u = 1 − v: r = (db − t) + v (dc − db)
                let q = a22 - 2.0 * a12 + a11;
                let l = b2 - b1 + a12 - a11;
                let v = clamp01(if q > 0.0 { -l / q } else { 0.0 });
                (1.0 - v, v)
            },
        ];
        for (u, v) in cands {
            let e = val(u, v);
            if e < best.2 {
                best = (u, v, e);
            }
        }
    }
    let (u, v, e) = best;
    (
        SurfacePoint::Face {
            face: f,
            bary: [1.0 - u - v, u, v],
        },
        e.max(0.0),
    )
}

fn clamp01(x: f64) -> f64 {
    x.clamp(0.0, 1.0)
}

fn point(pos: &[[f64; 3]], faces: &[[u32; 3]], p: &SurfacePoint) -> [f64; 3] {
    match *p {
        SurfacePoint::Vertex(v) => pos[v as usize],
        SurfacePoint::Face { face, bary } => {
            let t = faces[face as usize];
            let mut out = [0.0; 3];
            for (c, &w) in t.iter().zip(&bary) {
                for d in 0..3 {
                    out[d] += w * pos[*c as usize][d];
                }
            }
            out
        }
    }
}

fn dist3(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}
