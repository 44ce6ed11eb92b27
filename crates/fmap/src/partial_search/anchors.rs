//! Anchor-triplet candidates of the partial-aware search ([`crate::anchors`]: three part
//! samples matched by descriptor to whole samples, triples whose geodesic distances agree,
//! each extended to every part sample by trilateration), with the part anchors chosen away from
//! the part's boundary. Geodesic distances within a part are at least the whole's between the
//! same points (a part is a subset of the whole's surface), equal away from cuts and holes,
//! which is what the triplet test and the trilateration rely on.

use geodesics::FastMarching;
use meshio::SurfacePoint;

use super::{PartialSearchOptions, Samples};
use crate::anchors::{AnchorParams, AnchorSamples};
use crate::error::{FmapError, Result};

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

/// The anchor-triplet candidates ([`crate::anchors::candidates`]). Part anchors: the first
/// `opts.anchor_part` part samples (farthest-point order: the extremities first) at least a
/// tenth of the mean part distance from the boundary; whole anchors among the first
/// `opts.anchor_pool` whole samples, `opts.anchor_matches` per part anchor; up to
/// `opts.anchor_keep` distinct maps by `score`. Returns (label, sample map) pairs.
pub(super) fn candidates(
    part: &Samples,
    whole: &Samples,
    boundary: &[f64],
    opts: &PartialSearchOptions,
    score: impl Fn(&[u32]) -> f64,
    differs: impl Fn(&[u32], &[u32]) -> bool,
) -> Vec<(String, Vec<u32>)> {
    let anchors: Vec<usize> = (0..part.ids.len())
        .filter(|&i| boundary[i] >= 0.1 * part.mean)
        .take(opts.anchor_part)
        .collect();
    let src = AnchorSamples {
        dist: part.geo.as_ref(),
        descr: part.descr.as_ref(),
    };
    let tgt = AnchorSamples {
        dist: whole.geo.as_ref(),
        descr: whole.descr.as_ref(),
    };
    let p = AnchorParams {
        pool: opts.anchor_pool,
        matches: opts.anchor_matches,
        keep: opts.anchor_keep,
        unit: part.mean,
    };
    crate::anchors::candidates(&src, &tgt, &anchors, p, score, differs)
}
