//! Maps out of a coupling: vertex map and sub-vertex map (§5).

use meshio::locate::closest_point_on_triangle;
use meshio::{SurfacePoint, TriMesh, vec3};
use optim::SparsePattern;
use serde::{Deserialize, Serialize};

use geodesics::LocalDistances;

/// How a column of `Ω` (the distribution of the image of a source vertex) becomes one point on
/// the target surface (the Karcher mean of §5, approximated).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum SubVertexRule {
    /// The paper's approximation: among the faces around the column's heaviest vertex, the one
    /// whose three corners carry the most mass; barycentric weights = the normalized masses of
    /// its corners.
    HeaviestFace,
    /// The mass-weighted Euclidean mean of the column's entries within `cluster_radius` (mesh
    /// units) of its heaviest vertex, moved to the closest point on the faces around the
    /// vertices of that cluster holding at least 5 % of its mass. On a concentrated
    /// distribution this is the Karcher mean (the extrinsic mean projected back on the surface)
    /// and it does not need most of the mass to sit on one triangle. Default.
    ProjectedMean {
        /// Radius of the cluster around the heaviest vertex (area-normalized units; the
        /// pipeline uses the support radius).
        cluster_radius: f64,
    },
}

/// Share of the cluster mass a vertex needs for its faces to be projection candidates.
const FACE_CANDIDATE_SHARE: f64 = 0.05;

/// For every column (source vertex) the row (target vertex) of its largest value (ties: the
/// smallest row). `values` in CSC order. O(nnz).
pub fn vertex_map(pattern: &SparsePattern, values: &[f64], s_m: &[f64]) -> Vec<u32> {
    let rows = pattern.row_idx();
    (0..pattern.ncols())
        .map(|b| {
            let mut best = (f64::NEG_INFINITY, u32::MAX);
            for p in pattern.col_range(b) {
                let a = rows[p];
                let w = s_m[a as usize] * values[p];
                if w > best.0 {
                    best = (w, a);
                }
            }
            best.1
        })
        .collect()
}

/// Marker of a column that took its outside option in [`matched_vertex_map`].
const OUTSIDE: u32 = u32::MAX - 1;
/// Marker of an unassigned column / unowned row.
const FREE: u32 = u32::MAX;
/// Bid increment of the auction in [`matched_vertex_map`] (column-mass units).
const AUCTION_EPS: f64 = 1e-4;

/// A vertex map that is **one-to-one wherever the support allows**: the assignment of source
/// vertices (columns) to distinct target vertices (rows) maximizing `Σ_b Ω_{σ(b) b}` over the
/// support, where a column may instead take its arg-max row as a duplicate at a cost of
/// `duplicate_penalty` (in units of column mass, `Ω` columns summing to 1). This is the
/// rounding of a bijective coupling to a bijection (the vertex of the Birkhoff polytope nearest
/// in the linear sense), and the answer to "which target vertex is the image of each source
/// vertex" when every target vertex should be someone's image: [`vertex_map`] rounds each
/// column on its own, and even the exact ground truth rounded that way covers only ≈ 75–88 %
/// of the target vertices of two independently meshed shapes.
///
/// Solved by Bertsekas' forward auction (one phase from zero prices, bid increment ε = 1e-4);
/// every column always has its outside option, so it terminates, and the result is within
/// `n · ε` of the optimal total (ε-complementary slackness). Deterministic (columns
/// bid in index order, ties go to the smallest row). `duplicate_penalty = +∞` is not allowed
/// (pass a large finite value, e.g. `1.0`, which already exceeds any column value). Typical
/// cost: a few passes over the nnz entries per phase.
pub fn matched_vertex_map(
    pattern: &SparsePattern,
    values: &[f64],
    s_m: &[f64],
    duplicate_penalty: f64,
) -> Vec<u32> {
    let (m, n) = (pattern.nrows(), pattern.ncols());
    let rows = pattern.row_idx();
    let argmax = vertex_map(pattern, values, s_m);
    let w: Vec<f64> = (0..pattern.nnz())
        .map(|p| (s_m[rows[p] as usize] * values[p]).max(0.0))
        .collect();
    let penalty = if duplicate_penalty.is_finite() {
        duplicate_penalty.max(0.0)
    } else {
        1.0
    };
    let outside: Vec<f64> = (0..n)
        .map(|b| pattern.col_range(b).map(|p| w[p]).fold(0.0, f64::max) - penalty)
        .collect();
    // One forward auction from zero prices (no ε-scaling: with outside options, resetting the
    // assignment between scaling phases would leave objects unassigned at positive prices and
    // break complementary slackness). Rows never bid on keep price 0, which is what makes the
    // result ε-optimal for this asymmetric problem.
    let mut price = vec![0.0f64; m];
    let mut owner = vec![FREE; m];
    let mut assigned = vec![FREE; n];
    let mut stack: Vec<u32> = (0..n as u32).rev().collect();
    while let Some(b) = stack.pop() {
        let bu = b as usize;
        let (mut best, mut best_a, mut second) = (outside[bu], OUTSIDE, f64::NEG_INFINITY);
        for p in pattern.col_range(bu) {
            let a = rows[p];
            let v = w[p] - price[a as usize];
            if v > best {
                second = best;
                best = v;
                best_a = a;
            } else if v > second {
                second = v;
            }
        }
        if best_a == OUTSIDE {
            assigned[bu] = OUTSIDE;
            continue;
        }
        let au = best_a as usize;
        price[au] += best - second + AUCTION_EPS;
        let prev = owner[au];
        owner[au] = b;
        assigned[bu] = best_a;
        if prev != FREE {
            assigned[prev as usize] = FREE;
            stack.push(prev);
        }
    }
    assigned
        .iter()
        .zip(&argmax)
        .map(|(&a, &am)| if a == OUTSIDE || a == FREE { am } else { a })
        .collect()
}

/// The sub-vertex map: one [`SurfacePoint`] on `target` per source vertex (column of `Ω =
/// S_M U`, `values` = U in CSC order). `dist` are the target's local geodesic distances (for
/// the cluster of [`SubVertexRule::ProjectedMean`]; pairs beyond its radius count as outside).
/// Columns without positive mass give their vertex-map vertex. Cost O(nnz · (log + faces per
/// vertex)).
pub fn sub_vertex_map(
    pattern: &SparsePattern,
    values: &[f64],
    s_m: &[f64],
    target: &TriMesh,
    dist: &LocalDistances,
    rule: SubVertexRule,
) -> Vec<SurfacePoint> {
    let rows = pattern.row_idx();
    let topo = target.topology();
    let faces = target.faces();
    let pos = target.positions();
    let vmap = vertex_map(pattern, values, s_m);
    let mut mass = vec![0.0; target.n_vertices()];
    let mut out = Vec::with_capacity(pattern.ncols());
    for b in 0..pattern.ncols() {
        let star = vmap[b] as usize;
        let range = pattern.col_range(b);
        for p in range.clone() {
            mass[rows[p] as usize] = (s_m[rows[p] as usize] * values[p]).max(0.0);
        }
        let point = if star == u32::MAX as usize || mass[star] <= 0.0 {
            SurfacePoint::Vertex(vmap[b].min(target.n_vertices() as u32 - 1))
        } else {
            match rule {
                SubVertexRule::HeaviestFace => {
                    let mut best: Option<(f64, u32)> = None;
                    for &f in topo.vertex_faces(star) {
                        let w: f64 = faces[f as usize].iter().map(|&v| mass[v as usize]).sum();
                        if best.is_none_or(|(bw, bf)| w > bw || (w == bw && f < bf)) {
                            best = Some((w, f));
                        }
                    }
                    match best {
                        Some((w, f)) if w > 0.0 => {
                            let fc = faces[f as usize];
                            let bary = [0, 1, 2].map(|k| mass[fc[k] as usize] / w);
                            SurfacePoint::Face { face: f, bary }
                        }
                        _ => SurfacePoint::Vertex(star as u32),
                    }
                }
                SubVertexRule::ProjectedMean { cluster_radius } => {
                    let mut total = 0.0;
                    let mut mean = [0.0; 3];
                    let mut members: Vec<(usize, f64)> = Vec::new();
                    for p in range.clone() {
                        let a = rows[p] as usize;
                        let w = mass[a];
                        if w <= 0.0 {
                            continue;
                        }
                        let inside =
                            a == star || dist.get(star, a).is_some_and(|d| d <= cluster_radius);
                        if inside {
                            total += w;
                            mean = vec3::add(mean, vec3::scale(pos[a], w));
                            members.push((a, w));
                        }
                    }
                    mean = vec3::scale(mean, 1.0 / total);
                    let mut best: Option<(f64, u32, [f64; 3])> = None;
                    for &(a, w) in &members {
                        if w < FACE_CANDIDATE_SHARE * total && a != star {
                            continue;
                        }
                        for &f in topo.vertex_faces(a) {
                            let fc = faces[f as usize];
                            let bary = closest_point_on_triangle(
                                mean,
                                pos[fc[0] as usize],
                                pos[fc[1] as usize],
                                pos[fc[2] as usize],
                            );
                            let x = target.point_position(&SurfacePoint::Face { face: f, bary });
                            let d = vec3::dist(x, mean);
                            if best.is_none_or(|(bd, bf, _)| d < bd || (d == bd && f < bf)) {
                                best = Some((d, f, bary));
                            }
                        }
                    }
                    match best {
                        Some((_, face, bary)) => SurfacePoint::Face { face, bary },
                        None => SurfacePoint::Vertex(star as u32),
                    }
                }
            }
        };
        for p in range {
            mass[rows[p] as usize] = 0.0;
        }
        out.push(point);
    }
    out
}
