//! Partial ZoomOut (a rectangular map whose part size follows the rank rule) and the covered
//! region of a vertex map.

use meshio::TriMesh;
use serde::{Deserialize, Serialize};

#[cfg(doc)]
use super::partial_fmap;
use super::{PartialMap, PartialPair, partial_point_map, partial_rank};
use crate::error::{FmapError, Result};
use crate::map::fmap_from_point_map;

/// Options of [`partial_zoomout`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PartialZoomOutOptions {
    /// Final whole size `k_W`. Default 100.
    pub k_final: usize,
    /// Growth of `k_W` per step. Default 5.
    pub step: usize,
    /// Closing radius (rings) of [`region_from_map`] for the covered region. Default 2.
    pub region_rings: usize,
    /// The closed image is then trimmed to the part's area ([`trim_region_to_area`]; default
    /// false: on the generated benchmark it lowered partial ZoomOut's mean IoU on both halves,
    /// docs/RESULTS.md). The partial spatial map's region has its own switch,
    /// `pipeline::partial::PartialOptions::spatial_trim_to_area` (default true).
    pub trim_to_area: bool,
}

impl Default for PartialZoomOutOptions {
    fn default() -> Self {
        PartialZoomOutOptions {
            k_final: 100,
            step: 5,
            region_rings: 2,
            trim_to_area: false,
        }
    }
}

/// Partial ZoomOut: from `start` (a point map part → whole, e.g. [`partial_fmap`]'s, whose
/// size `k_W0` is `start_k`), repeat "functional map `k_W × r(k_W)` of the point map
/// (`r` = [`partial_rank`]) → point map" with `k_W` growing by `step` up to `k_final`. The point
/// map is unrestricted (every whole vertex is a candidate); the region is
/// [`covered_region`] of the final map. Cost Σ O(n m k).
///
/// # Errors
/// [`FmapError::InvalidArgument`] for `step = 0`, `k_final` beyond the whole's basis, a
/// point map of the wrong size.
pub fn partial_zoomout(
    pair: &PartialPair,
    start: &[u32],
    start_k: usize,
    opts: &PartialZoomOutOptions,
) -> Result<PartialMap> {
    let (part, whole) = (&pair.part.basis, &pair.whole.basis);
    if opts.step == 0 {
        return Err(FmapError::InvalidArgument(
            "partial zoomout: step must be ≥ 1".into(),
        ));
    }
    if opts.k_final > whole.k() {
        return Err(FmapError::InvalidArgument(format!(
            "partial zoomout: k_final = {} exceeds the whole's {} eigenpairs",
            opts.k_final,
            whole.k()
        )));
    }
    let mut map = start.to_vec();
    let mut kw = start_k.max(1);
    let mut fm = None;
    let mut rank = 1;
    while kw < opts.k_final || fm.is_none() {
        kw = (kw + opts.step).min(opts.k_final);
        rank = partial_rank(part, whole, kw);
        let c = fmap_from_point_map(&map, part, whole, rank, kw)?;
        map = partial_point_map(c.c.as_ref(), part, whole, None)?;
        fm = Some(c);
        if kw >= opts.k_final {
            break;
        }
    }
    let region = covered_region(pair, &map, opts);
    Ok(PartialMap {
        fmap: fm.expect("at least one step"),
        rank,
        map,
        indicator: region.iter().map(|&b| f64::from(u8::from(b))).collect(),
        region,
        energies: Vec::new(),
        search: None,
    })
}

/// The region of the pair's whole covered by the vertex map `map` (part → whole), by the rule
/// of `opts`: [`region_from_map`] with `region_rings`, then, with `trim_to_area`,
/// [`trim_region_to_area`] to the part's area. O(E log n).
pub fn covered_region(pair: &PartialPair, map: &[u32], opts: &PartialZoomOutOptions) -> Vec<bool> {
    let closed = region_from_map(&pair.whole.mesh, map, opts.region_rings);
    if opts.trim_to_area {
        trim_region_to_area(&pair.whole.mesh, &closed, pair.part.mesh.total_area())
    } else {
        closed
    }
}

/// The region of `whole` covered by a vertex map into it: the vertices hit, closed
/// morphologically by `rings` rings (dilated `rings` times, then eroded `rings` times, along
/// edges), which fills the gaps a coarser part leaves between its images. O(rings · edges).
pub fn region_from_map(whole: &TriMesh, map: &[u32], rings: usize) -> Vec<bool> {
    let n = whole.n_vertices();
    let topo = whole.topology();
    let mut r = vec![false; n];
    for &v in map {
        if (v as usize) < n {
            r[v as usize] = true;
        }
    }
    for _ in 0..rings {
        let prev = r.clone();
        for (v, x) in r.iter_mut().enumerate() {
            if !prev[v] && topo.neighbors(v).iter().any(|&w| prev[w as usize]) {
                *x = true;
            }
        }
    }
    for _ in 0..rings {
        let prev = r.clone();
        for (v, x) in r.iter_mut().enumerate() {
            if prev[v] && topo.neighbors(v).iter().any(|&w| !prev[w as usize]) {
                *x = false;
            }
        }
    }
    r
}

/// `region` (a set of vertices of `whole`) eroded along the surface to at most the area
/// `area` (in the units of `whole`; the pair's whole has unit area, so the part's area ratio):
/// its vertices are ranked by their distance along edges (Euclidean edge lengths, Dijkstra) to
/// the nearest vertex outside it, and kept deepest first as long as their vertex areas (a third
/// of the adjacent faces') add up to at most `area`. Ties: the smaller index first. A region
/// no larger than `area` (to a relative 1e-12), or with no vertex outside it, is returned as it
/// is, so applying the trim twice gives the result of applying it once. The result has one
/// entry per vertex of `whole` (entries of `region` beyond them are ignored, missing ones count
/// as outside). Meant for the closed image of a map ([`region_from_map`]), which the scatter of
/// the boundary's images makes larger than the part. O(E log n).
pub fn trim_region_to_area(whole: &TriMesh, region: &[bool], area: f64) -> Vec<bool> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = whole.n_vertices();
    let va = whole.vertex_areas();
    let inside = |v: usize| region.get(v).copied().unwrap_or(false);
    let total: f64 = (0..n).filter(|&v| inside(v)).map(|v| va[v]).sum();
    // (the relative slack: a trimmed region, summed in another order, stays at most `area`)
    if total <= area * (1.0 + 1e-12) || (0..n).all(inside) {
        return (0..n).map(inside).collect();
    }
    // depth of every region vertex: its distance to the complement
    #[derive(PartialEq)]
    struct D(f64);
    impl Eq for D {}
    impl PartialOrd for D {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for D {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            self.0.total_cmp(&o.0)
        }
    }
    let topo = whole.topology();
    let pos = whole.positions();
    let mut depth = vec![f64::INFINITY; n];
    let mut heap = BinaryHeap::new();
    for (v, d) in depth.iter_mut().enumerate() {
        if !inside(v) {
            *d = 0.0;
            heap.push(Reverse((D(0.0), v)));
        }
    }
    while let Some(Reverse((D(d), v))) = heap.pop() {
        if d > depth[v] {
            continue;
        }
        for &w in topo.neighbors(v) {
            let w = w as usize;
            let nd = d + meshio::vec3::dist(pos[v], pos[w]);
            if nd < depth[w] {
                depth[w] = nd;
                heap.push(Reverse((D(nd), w)));
            }
        }
    }
    let mut order: Vec<usize> = (0..n).filter(|&v| inside(v)).collect();
    order.sort_by(|&a, &b| depth[b].total_cmp(&depth[a]).then(a.cmp(&b)));
    let mut out = vec![false; n];
    let mut kept = 0.0;
    for v in order {
        if kept + va[v] > area {
            break;
        }
        out[v] = true;
        kept += va[v];
    }
    out
}
