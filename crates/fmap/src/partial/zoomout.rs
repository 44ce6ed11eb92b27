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
}

impl Default for PartialZoomOutOptions {
    fn default() -> Self {
        PartialZoomOutOptions {
            k_final: 100,
            step: 5,
            region_rings: 2,
        }
    }
}

/// Partial ZoomOut: from `start` (a point map part → whole, e.g. [`partial_fmap`]'s, whose
/// size `k_W0` is `start_k`), repeat "functional map `k_W × r(k_W)` of the point map
/// (`r` = [`partial_rank`]) → point map" with `k_W` growing by `step` up to `k_final`. The point
/// map is unrestricted (every whole vertex is a candidate); the region is
/// [`region_from_map`] of the final map. Cost Σ O(n m k).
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
    let region = region_from_map(&pair.whole.mesh, &map, opts.region_rings);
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
