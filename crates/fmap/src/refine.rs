//! Refinements of a functional map / point map: ICP (Ovsjanikov et al. 2012) and ZoomOut
//! (Melzi et al. 2019), both as pyFM implements them.

use serde::{Deserialize, Serialize};
use spectral::Basis;

use crate::error::{FmapError, Result};
use crate::map::{
    FunctionalMap, P2pRule, fmap_from_point_map_weighted, mass_weighted, nearest_orthogonal,
    point_map,
};

/// ICP options.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct IcpOptions {
    /// Iterations (default 10, the reference pipeline's). Stops early when the point map no
    /// longer changes.
    pub iterations: usize,
    /// Point-map rule (default pyFM's).
    pub rule: P2pRule,
}

impl Default for IcpOptions {
    fn default() -> Self {
        IcpOptions {
            iterations: 10,
            rule: P2pRule::PyFm,
        }
    }
}

/// ICP in the spectral domain: alternate the point map of `c` and the nearest orthogonal
/// matrix to the functional map of that point map (same size as `fm`). Returns the refined map
/// and its point map. Cost per iteration O(n_src n_tgt k + n k² + k³).
///
/// # Errors
/// [`FmapError::InvalidArgument`] when `fm` is larger than the bases; SVD failures.
pub fn icp(
    fm: &FunctionalMap,
    src: &Basis,
    tgt: &Basis,
    opts: &IcpOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    let (ks, kt) = (fm.k_source(), fm.k_target());
    let weighted = mass_weighted(src, ks);
    let mut cur = fm.clone();
    let mut map = point_map(&cur, src, tgt, opts.rule)?;
    for _ in 0..opts.iterations {
        let raw = fmap_from_point_map_weighted(&map, weighted.as_ref(), tgt, kt);
        cur = FunctionalMap::new(nearest_orthogonal(raw.c.as_ref())?);
        let next = point_map(&cur, src, tgt, opts.rule)?;
        let same = next == map;
        map = next;
        if same {
            break;
        }
    }
    Ok((cur, map))
}

/// ZoomOut options (defaults: the reference pipeline's 20 → 100 in steps of 5).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ZoomOutOptions {
    /// Final size (default 100); the start is the size of the input map.
    pub k_final: usize,
    /// Increment per iteration (default 5).
    pub step: usize,
    /// Point-map rule (default pyFM's).
    pub rule: P2pRule,
}

impl Default for ZoomOutOptions {
    fn default() -> Self {
        ZoomOutOptions {
            k_final: 100,
            step: 5,
            rule: P2pRule::PyFm,
        }
    }
}

/// ZoomOut: from a `k × k` map, repeat "point map → functional map of size k + step" until
/// `k_final`, then return the final map and its point map (pyFM `zoomout_refine` followed by
/// `get_p2p`). Works for rectangular inputs too (both sizes grow by `step`).
/// Cost: Σ_k O(n_src n_tgt k).
///
/// # Errors
/// [`FmapError::InvalidArgument`] for `step = 0` or `k_final` larger than a basis.
pub fn zoomout(
    fm: &FunctionalMap,
    src: &Basis,
    tgt: &Basis,
    opts: &ZoomOutOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    if opts.step == 0 {
        return Err(FmapError::InvalidArgument("zoomout: step must be ≥ 1".into()));
    }
    let (mut ks, mut kt) = (fm.k_source(), fm.k_target());
    let grow = opts.k_final.saturating_sub(ks.max(kt)) / opts.step;
    let (ks_end, kt_end) = (ks + grow * opts.step, kt + grow * opts.step);
    if ks_end > src.k() || kt_end > tgt.k() {
        return Err(FmapError::InvalidArgument(format!(
            "zoomout to {ks_end}×{kt_end} needs more eigenpairs than the bases have ({}, {})",
            src.k(),
            tgt.k()
        )));
    }
    let weighted_full = mass_weighted(src, ks_end);
    let mut cur = fm.clone();
    for _ in 0..grow {
        let map = point_map(&cur, src, tgt, opts.rule)?;
        ks += opts.step;
        kt += opts.step;
        cur = fmap_from_point_map_weighted(
            &map,
            weighted_full.as_ref().subcols(0, ks),
            tgt,
            kt,
        );
    }
    let map = point_map(&cur, src, tgt, opts.rule)?;
    Ok((cur, map))
}
