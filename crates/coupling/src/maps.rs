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

/// Marker of a source that took its outside option in [`assigned_vertex_map`].
const OUTSIDE: u32 = u32::MAX - 1;
/// Marker of an unassigned source / unowned vertex.
const FREE: u32 = u32::MAX;

/// Bid increment of the auction in [`assigned_vertex_map`], relative to the penalty.
const ASSIGN_EPS_REL: f64 = 1e-3;
/// Penalty steps of [`assigned_vertex_map`]'s sweep: `max_penalty · 2^{−k/2}`, k = STEPS..0.
const ASSIGN_STEPS: i32 = 16;

/// Result of [`assigned_vertex_map`].
#[derive(Debug, Clone, PartialEq)]
pub struct Assignment {
    /// Target vertex of every source vertex (`u32::MAX` for an invalid point).
    pub map: Vec<u32>,
    /// The duplicate penalty the map is optimal for (squared length units; 0 = nearest-vertex
    /// rounding).
    pub penalty: f64,
    /// Fraction of the target's vertices that are the image of some source vertex.
    pub coverage: f64,
}

/// A vertex map that is **one-to-one wherever the geometry allows**, rounded from a sub-vertex
/// map so that it covers at least `target_coverage` of the target's vertices at the least
/// squared move. For a duplicate penalty λ, the map is the assignment `σ` of source vertices to
/// distinct target vertices minimizing the total squared distance `Σ_b ‖x_b − p_{σ(b)}‖²`
/// between each sub-vertex image `x_b = points[b]` and its vertex, where source `b` may instead
/// keep its nearest candidate as a duplicate at an extra cost λ: the discrete optimal-transport
/// (W₂) rounding of the sub-vertex map. λ = 0 is the nearest-vertex rounding; as λ grows, more
/// target vertices become someone's image. The function sweeps λ upwards (`max_penalty ·
/// 2^{−k/2}`, k = 16 … 0, after λ = 0) and stops at the first λ whose map covers
/// `target_coverage` (fraction of the target's vertices), or at `max_penalty`.
///
/// Why the squared cost: moving a point by `d` across an error `e` raises the error by about
/// `d² / 2|e|`, so many short moves cost less accuracy than a few long ones. Why a coverage
/// target: the penalty that reaches a given coverage depends on the meshes (how differently
/// they are sampled), so a fixed penalty either under-covers or moves points needlessly. The
/// arg-max [`vertex_map`] rounds each column on its own; even the exact ground truth rounded
/// that way covers only ≈ 78–82 % of the target vertices of two independently meshed shapes.
///
/// Candidates of `b`: the target vertices within `dist`'s radius (geodesic) of a corner of the
/// face carrying `x_b` (of the vertex itself for a vertex point), pruned to those that can beat
/// the outside option at `max_penalty`; distances are Euclidean, which at this range equals the
/// geodesic one to within the mesh's curvature. Each λ is solved by Bertsekas' forward auction
/// with bid increment `ε = 10⁻³ λ`, warm-started from the previous λ's prices and assignment
/// (raising λ only lowers the outside options, so ε-complementary slackness is kept and only
/// the sources that took their outside option bid again); the map ends within `n · ε` of the
/// optimal total for its λ. Deterministic (sources bid in index order, ties go to the smallest
/// vertex). `max_penalty` in squared mesh length units (the pipeline passes a multiple of the
/// squared mean edge length); non-finite or negative values are treated as 0. Points on faces
/// or vertices `target` does not have map to `u32::MAX`. Cost: about that of one auction at
/// the final λ, O(n · candidates) per pass, a few passes in practice (≈ 0.05–0.2 s at 5k
/// vertices).
pub fn assigned_vertex_map(
    points: &[SurfacePoint],
    target: &TriMesh,
    dist: &LocalDistances,
    max_penalty: f64,
    target_coverage: f64,
) -> Assignment {
    let m = target.n_vertices();
    let pos = target.positions();
    let faces = target.faces();
    let max_penalty = if max_penalty.is_finite() {
        max_penalty.max(0.0)
    } else {
        0.0
    };
    // candidate lists (CSR): vertex and benefit = −squared distance
    let mut ptr = Vec::with_capacity(points.len() + 1);
    ptr.push(0usize);
    let mut cand: Vec<u32> = Vec::new();
    let mut benefit: Vec<f64> = Vec::new();
    let mut nearest = Vec::with_capacity(points.len());
    let mut scratch: Vec<usize> = Vec::new();
    for p in points {
        // the face's corners (or the vertex itself); none for an invalid point
        let (corner_buf, n_corners) = match *p {
            SurfacePoint::Vertex(v) if (v as usize) < m => ([v as usize, 0, 0], 1),
            SurfacePoint::Face { face, .. } if (face as usize) < faces.len() => {
                (faces[face as usize].map(|v| v as usize), 3)
            }
            _ => ([0; 3], 0),
        };
        let corners = &corner_buf[..n_corners];
        scratch.clear();
        for &c in corners {
            scratch.push(c);
            if c < dist.n_vertices() {
                scratch.extend_from_slice(dist.row(c).0);
            }
        }
        let x = if corners.is_empty() {
            [0.0; 3]
        } else {
            target.point_position(p)
        };
        scratch.sort_unstable();
        scratch.dedup();
        let mut best = (f64::NEG_INFINITY, u32::MAX);
        let first = cand.len();
        for &a in scratch.iter().filter(|&&a| a < m) {
            let d = vec3::sub(x, pos[a]);
            let w = -vec3::dot(d, d);
            if w > best.0 {
                best = (w, a as u32);
            }
            cand.push(a as u32);
            benefit.push(w);
        }
        // exact pruning: prices are ≥ 0, so a candidate whose benefit is not above the outside
        // option's (nearest − max_penalty) can never win a bid
        let mut keep = first;
        for q in first..cand.len() {
            if benefit[q] > best.0 - max_penalty {
                cand[keep] = cand[q];
                benefit[keep] = benefit[q];
                keep += 1;
            }
        }
        cand.truncate(keep);
        benefit.truncate(keep);
        nearest.push(best);
        ptr.push(cand.len());
    }
    let n = points.len();
    // the target vertex of source b: its auction object, or its nearest vertex
    let image = |b: usize, a: u32| {
        if a == OUTSIDE || a == FREE {
            nearest[b].1
        } else {
            a
        }
    };
    let mut used = vec![false; m];
    let mut coverage_of = |assigned: &[u32]| -> f64 {
        used.fill(false);
        let mut hit = 0usize;
        for (b, &a) in assigned.iter().enumerate() {
            let v = image(b, a) as usize;
            if v < m && !used[v] {
                used[v] = true;
                hit += 1;
            }
        }
        if m == 0 { 0.0 } else { hit as f64 / m as f64 }
    };
    // λ = 0: the nearest-vertex rounding
    let mut assigned = vec![OUTSIDE; n];
    let mut coverage = coverage_of(&assigned);
    let mut penalty = 0.0;
    if coverage < target_coverage && max_penalty > 0.0 {
        let mut price = vec![0.0f64; m];
        let mut owner = vec![FREE; m];
        let mut stack: Vec<u32> = Vec::with_capacity(n);
        for k in (0..=ASSIGN_STEPS).rev() {
            penalty = max_penalty * 2f64.powf(-(k as f64) / 2.0);
            let eps = ASSIGN_EPS_REL * penalty;
            // only the sources on their outside option can gain from the lower outside value
            stack.extend(
                (0..n as u32)
                    .rev()
                    .filter(|&b| assigned[b as usize] == OUTSIDE),
            );
            while let Some(b) = stack.pop() {
                let bu = b as usize;
                let (mut best, mut best_a, mut second) =
                    (nearest[bu].0 - penalty, OUTSIDE, f64::NEG_INFINITY);
                for q in ptr[bu]..ptr[bu + 1] {
                    let a = cand[q];
                    let v = benefit[q] - price[a as usize];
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
                price[au] += best - second + eps;
                let prev = owner[au];
                owner[au] = b;
                assigned[bu] = best_a;
                if prev != FREE {
                    assigned[prev as usize] = FREE;
                    stack.push(prev);
                }
            }
            coverage = coverage_of(&assigned);
            if coverage >= target_coverage {
                break;
            }
        }
    }
    Assignment {
        map: assigned
            .iter()
            .enumerate()
            .map(|(b, &a)| image(b, a))
            .collect(),
        penalty,
        coverage,
    }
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
