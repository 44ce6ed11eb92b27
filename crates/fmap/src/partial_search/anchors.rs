//! Anchor-triplet candidates of the partial-aware search: three part samples far from the
//! part's boundary, each matched by its descriptor to a few coarse samples of the whole, every
//! triple of matches whose geodesic distances agree with the part's, and each such triplet
//! extended to every part sample by **trilateration** (a part sample goes to the whole sample
//! whose geodesic distances to the three whole anchors are closest to its own distances to the
//! part anchors).
//!
//! This candidate family does not depend on the eigenbases agreeing at low frequency, which is
//! what the spectral candidates need and what a cut destroys; three distinct anchors on a
//! surface fix its orientation, so a mirrored triplet gives the mirrored map (rejected by the
//! orientation score), not a blend. Geodesic distances within a part are at least the whole's
//! between the same points (a part is a subset of the whole's surface), equal away from cuts
//! and holes, which is what the triplet test and the trilateration rely on.

use geodesics::FastMarching;
use meshio::SurfacePoint;

use super::{PartialSearchOptions, Samples, sq_dist};
use crate::error::{FmapError, Result};

/// A triplet of part samples and their matched whole samples (positions in the sample lists).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Triplet {
    part: [usize; 3],
    whole: [usize; 3],
    /// Sum over the three pairs of `|d_P − d_W|`, over the mean part distance.
    cost: f64,
}

/// Geodesic distance (mesh units) from each part sample to the part's boundary;
/// `f64::INFINITY` for a closed part and for samples on a component without boundary.
/// O(n log n) (one fast march from every boundary vertex).
pub(super) fn boundary_distances(mesh: &meshio::TriMesh, ids: &[u32]) -> Result<Vec<f64>> {
    let topo = mesh.topology();
    let mut on = vec![false; mesh.n_vertices()];
    for e in topo.boundary_edges() {
        for v in topo.edges()[e] {
            on[v as usize] = true;
        }
    }
    let src: Vec<SurfacePoint> = (0..on.len())
        .filter(|&v| on[v])
        .map(|v| SurfacePoint::Vertex(v as u32))
        .collect();
    if src.is_empty() {
        return Ok(vec![f64::INFINITY; ids.len()]);
    }
    let d = FastMarching::new(mesh)
        .distances(&src, None)
        .map_err(|e| FmapError::InvalidArgument(format!("partial search boundary: {e}")))?;
    Ok(ids.iter().map(|&v| d[v as usize]).collect())
}

/// The triplets, best (lowest cost) first, at most `4 · opts.anchor_keep` of them (ties: by
/// the part's, then the whole's sample positions). Time O(C(a, 3) · m³) for `a` =
/// `anchor_part`, `m` = `anchor_matches` (triples failing a pair test are cut early), memory
/// O(anchor_keep): the list is pruned to the best while it is built.
///
/// Part anchors: the first `opts.anchor_part` part samples (farthest-point order: the
/// extremities first) at least a tenth of the mean part distance from the boundary. Whole
/// candidates of each: its `opts.anchor_matches` nearest (descriptor distance) among the first
/// `opts.anchor_pool` whole samples. A triple of distinct whole samples is kept when each of its
/// three distances is within `0.25` of the mean part distance of the part's.
fn triplets(
    part: &Samples,
    whole: &Samples,
    boundary: &[f64],
    opts: &PartialSearchOptions,
) -> Vec<Triplet> {
    let anchors: Vec<usize> = (0..part.ids.len())
        .filter(|&i| boundary[i] >= 0.1 * part.mean)
        .take(opts.anchor_part)
        .collect();
    let pool = opts.anchor_pool.min(whole.ids.len());
    let (dp, dw) = (part.descr.as_ref(), whole.descr.as_ref());
    let matches: Vec<Vec<usize>> = anchors
        .iter()
        .map(|&a| {
            let mut c: Vec<(f64, usize)> = (0..pool).map(|j| (sq_dist(dp, a, dw, j), j)).collect();
            c.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            c.into_iter()
                .take(opts.anchor_matches)
                .map(|(_, j)| j)
                .collect()
        })
        .collect();
    let scale = part.mean.max(f64::MIN_POSITIVE);
    let tol = 0.25;
    let cap = 4 * opts.anchor_keep;
    let order = |a: &Triplet, b: &Triplet| {
        a.cost
            .total_cmp(&b.cost)
            .then(a.part.cmp(&b.part))
            .then(a.whole.cmp(&b.whole))
    };
    let mut out: Vec<Triplet> = Vec::new();
    let n = anchors.len();
    for x in 0..n {
        for y in x + 1..n {
            for z in y + 1..n {
                let p = [anchors[x], anchors[y], anchors[z]];
                let d = |a: usize, b: usize| part.geo[(p[a], p[b])];
                for &ax in &matches[x] {
                    for &ay in &matches[y] {
                        if ax == ay {
                            continue;
                        }
                        let exy = (d(0, 1) - whole.geo[(ax, ay)]).abs() / scale;
                        if exy > tol {
                            continue;
                        }
                        for &az in &matches[z] {
                            if az == ax || az == ay {
                                continue;
                            }
                            let exz = (d(0, 2) - whole.geo[(ax, az)]).abs() / scale;
                            let eyz = (d(1, 2) - whole.geo[(ay, az)]).abs() / scale;
                            if exz > tol || eyz > tol {
                                continue;
                            }
                            out.push(Triplet {
                                part: p,
                                whole: [ax, ay, az],
                                cost: exy + exz + eyz,
                            });
                            if out.len() >= 2 * cap.max(1) {
                                out.sort_by(order);
                                out.truncate(cap);
                            }
                        }
                    }
                }
            }
        }
    }
    out.sort_by(order);
    out.truncate(cap);
    out
}

/// The sample map of a triplet: each part sample to the whole sample whose distances to the
/// three whole anchors are nearest (Euclidean, in distance space) to its own. O(s_P s_W).
fn trilaterate(t: &Triplet, part: &Samples, whole: &Samples) -> Vec<u32> {
    let s_w = whole.ids.len();
    (0..part.ids.len())
        .map(|i| {
            let q = t.part.map(|a| part.geo[(i, a)]);
            let mut best = (f64::INFINITY, 0usize);
            for j in 0..s_w {
                let e: f64 = (0..3)
                    .map(|k| (q[k] - whole.geo[(j, t.whole[k])]).powi(2))
                    .sum();
                if e < best.0 {
                    best = (e, j);
                }
            }
            best.1 as u32
        })
        .collect()
}

/// The anchor-triplet candidates: every triplet of [`triplets`] trilaterated and scored by
/// `score` (lower is better; ties by label), then, best first, kept unless `differs` says it is
/// the same map as one kept already, up to `opts.anchor_keep`. Returns (label, sample map)
/// pairs, labels `anchors:a,b,c>A,B,C` (sample positions of the part's and the whole's
/// anchors). O(4 · anchor_keep · (s_P s_W + score)) after [`triplets`].
pub(super) fn candidates(
    part: &Samples,
    whole: &Samples,
    boundary: &[f64],
    opts: &PartialSearchOptions,
    score: impl Fn(&[u32]) -> f64,
    differs: impl Fn(&[u32], &[u32]) -> bool,
) -> Vec<(String, Vec<u32>)> {
    let mut scored: Vec<(f64, String, Vec<u32>)> = triplets(part, whole, boundary, opts)
        .iter()
        .map(|t| {
            let m = trilaterate(t, part, whole);
            let label = format!(
                "anchors:{},{},{}>{},{},{}",
                t.part[0], t.part[1], t.part[2], t.whole[0], t.whole[1], t.whole[2]
            );
            (score(&m), label, m)
        })
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    let mut kept: Vec<(String, Vec<u32>)> = Vec::new();
    for (_, label, m) in scored {
        if kept.len() >= opts.anchor_keep {
            break;
        }
        if kept.iter().all(|(_, k)| differs(k, &m)) {
            kept.push((label, m));
        }
    }
    kept
}
