//! Refinements of a functional map / point map: ICP (Ovsjanikov et al. 2012) and ZoomOut
//! (Melzi et al. 2019), both as pyFM implements them.

use faer::{Mat, MatRef};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use spectral::Basis;

use crate::error::{FmapError, Result};
use crate::map::{
    FunctionalMap, P2pRule, fmap_from_inverse_map_weighted, fmap_from_point_map_weighted,
    mass_weighted, nearest_orthogonal, point_map, point_maps,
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
    /// [`crate::zoomout_auto`] runs the sub-sampled ZoomOut ([`crate::zoomout_sampled`]) when
    /// the larger mesh has more vertices than this (default 10 000: the 5k benchmark meshes keep
    /// the exact ZoomOut, bit for bit; a 12.5k SCAPE pair and the 15k–52k TOSCA meshes are
    /// sampled). `usize::MAX`: never sampled.
    #[serde(default = "default_sampled_above")]
    pub sampled_above: usize,
    /// Farthest-point samples per shape of the sub-sampled ZoomOut (default 3000).
    #[serde(default = "default_n_samples")]
    pub n_samples: usize,
    /// Target samples around the image of a source sample whose cells the final full-resolution
    /// point map searches ([`crate::local_nearest`]; default 24).
    #[serde(default = "default_local_cells")]
    pub local_cells: usize,
    /// The iterations that start at this size or above (the larger of the map's two sizes) are
    /// **bijective** (Ren et al. 2021, "Discrete optimization for shape matching"): besides the
    /// point map `T` they read off the inverse point map `T⁻¹` (target → source,
    /// [`crate::inverse_point_map`], the same rule) and the next map is the mean of the two
    /// fits, `C = ½ (Ψ[T]ᵀ M_src Φ + Ψᵀ M_tgt Φ[T⁻¹])`. On the sub-sampled path (which always
    /// uses pyFM's rule) they are the two least-squares fits on the samples, `Φ_s Cᵀ ≈ Ψ_s[T]`
    /// and `Ψ_s C ≈ Φ_s[T⁻¹]`. The final point map is the forward one, as without. `None`
    /// (default): pyFM's ZoomOut. Each bijective iteration searches two point maps instead of
    /// one.
    #[serde(default)]
    pub bijective_from: Option<usize>,
    /// Descriptors in the point-map searches from a size on ([`DescriptorGuide`]; `None`,
    /// the default: the embedding only, pyFM's ZoomOut). Only [`zoomout_with_descriptors`],
    /// [`crate::zoomout_sampled_with_descriptors`] and [`crate::zoomout_auto_with_descriptors`]
    /// can follow it: it needs the two shapes' descriptors, and [`zoomout`] and
    /// [`crate::zoomout_sampled`] refuse it.
    #[serde(default)]
    pub descriptor_guide: Option<DescriptorGuide>,
}

/// Descriptor-guided point maps in ZoomOut: every point-map search of an iteration that starts
/// at size [`DescriptorGuide::from`] or above (the larger of the map's two sizes), and the
/// final one when ZoomOut ends there, is a nearest-neighbour search in the joint space of the
/// rule's spectral embedding and the two shapes' descriptors (`n × d` each, the same `d`
/// columns on both shapes), the descriptor rows scaled by `weight · √(k_end / d)` on both
/// sides, `k_end` the larger size ZoomOut ends at. For M-orthonormal bases on unit-area shapes
/// and descriptor columns of unit mass norm (the pipeline's WKS), the descriptor block's
/// mass-weighted mean squared row norm is then `weight²` times the final spectral
/// embedding's (on the pulled-back side, for a near-orthonormal map). The fitted maps are
/// ZoomOut's; the descriptors only steer which vertex each point map picks where the embedding
/// leaves it ambiguous. Measured: docs/RESULTS.md, "Descriptors in the continuation".
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DescriptorGuide {
    /// The size from which the point maps are guided.
    pub from: usize,
    /// The weight of the descriptor block (see above; `0` guides nothing, though the searches
    /// then run in the larger space).
    pub weight: f64,
}

impl DescriptorGuide {
    /// `weight` if it is a valid [`DescriptorGuide::weight`] (finite and ≥ 0), else the reason
    /// it is not: the one rule every front end (the CLI's `--config`, Python, xtask) and
    /// ZoomOut itself check. O(1).
    ///
    /// # Errors
    /// A message naming the bad value.
    pub fn check_weight(weight: f64) -> std::result::Result<f64, String> {
        if weight.is_finite() && weight >= 0.0 {
            Ok(weight)
        } else {
            Err(format!(
                "the descriptor weight must be a finite number ≥ 0, got {weight}"
            ))
        }
    }
}

fn default_sampled_above() -> usize {
    10_000
}
fn default_n_samples() -> usize {
    3000
}
fn default_local_cells() -> usize {
    24
}

impl ZoomOutOptions {
    /// The larger size ZoomOut reaches from a map whose larger size is `start`: `start` plus
    /// the whole number of steps that fit below [`ZoomOutOptions::k_final`] (`start` itself
    /// when `k_final ≤ start` or `step = 0`). O(1).
    pub fn reached_size(&self, start: usize) -> usize {
        start + self.growth_steps(start) * self.step
    }

    /// The number of ZoomOut iterations from a map whose larger size is `start`.
    fn growth_steps(&self, start: usize) -> usize {
        self.k_final
            .saturating_sub(start)
            .checked_div(self.step)
            .unwrap_or(0)
    }
}

impl Default for ZoomOutOptions {
    fn default() -> Self {
        ZoomOutOptions {
            k_final: 100,
            step: 5,
            rule: P2pRule::PyFm,
            sampled_above: default_sampled_above(),
            n_samples: default_n_samples(),
            local_cells: default_local_cells(),
            bijective_from: None,
            descriptor_guide: None,
        }
    }
}

/// ZoomOut: from a `k × k` map, repeat "point map → functional map of size k + step" until
/// `k_final`, then return the final map and its point map (pyFM `zoomout_refine` followed by
/// `get_p2p`). Works for rectangular inputs too (both sizes grow by `step`). The iterations
/// from [`ZoomOutOptions::bijective_from`] on also fit the inverse point map.
/// Cost: Σ_k O(n_src n_tgt k), twice that for a bijective iteration.
///
/// # Errors
/// [`FmapError::InvalidArgument`] for `step = 0`, `k_final` larger than a basis, or a
/// [`ZoomOutOptions::descriptor_guide`] (use [`zoomout_with_descriptors`]).
pub fn zoomout(
    fm: &FunctionalMap,
    src: &Basis,
    tgt: &Basis,
    opts: &ZoomOutOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    zoomout_with_descriptors(fm, src, tgt, None, opts)
}

/// [`zoomout`] whose point maps follow [`ZoomOutOptions::descriptor_guide`] with
/// `descriptors = Some((source, target))` (`n_src × d` and `n_tgt × d`). Without a guide in
/// `opts` the descriptors are not read and this is [`zoomout`], bit for bit. Cost: as
/// [`zoomout`] with `d` more columns in the guided searches.
///
/// # Errors
/// As [`zoomout`]; [`FmapError::InvalidArgument`] when a guide is set and `descriptors` is
/// `None` or of the wrong shape, or its weight is negative or not finite.
pub fn zoomout_with_descriptors(
    fm: &FunctionalMap,
    src: &Basis,
    tgt: &Basis,
    descriptors: Option<(MatRef<'_, f64>, MatRef<'_, f64>)>,
    opts: &ZoomOutOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    if opts.step == 0 {
        return Err(FmapError::InvalidArgument(
            "zoomout: step must be ≥ 1".into(),
        ));
    }
    let (mut ks, mut kt) = (fm.k_source(), fm.k_target());
    let grow = opts.growth_steps(ks.max(kt));
    let (ks_end, kt_end) = (ks + grow * opts.step, kt + grow * opts.step);
    if ks_end > src.k() || kt_end > tgt.k() {
        return Err(FmapError::InvalidArgument(format!(
            "zoomout to {ks_end}×{kt_end} needs more eigenpairs than the bases have ({}, {})",
            src.k(),
            tgt.k()
        )));
    }
    let guide = guide_blocks(opts, descriptors, src, tgt, ks_end.max(kt_end))?;
    let guided = |k: usize| guide.as_ref().and_then(|g| g.at(k));
    let weighted_full = mass_weighted(src, ks_end);
    let bijective = |k: usize| opts.bijective_from.is_some_and(|b| k >= b);
    // `M_tgt Ψ`, formed at the first bijective iteration
    let mut weighted_tgt: Option<Mat<f64>> = None;
    let mut cur = fm.clone();
    for _ in 0..grow {
        let k = ks.max(kt);
        let (map, inv) = point_maps(&cur, src, tgt, opts.rule, guided(k), bijective(k))?;
        ks += opts.step;
        kt += opts.step;
        cur = fmap_from_point_map_weighted(&map, weighted_full.as_ref().subcols(0, ks), tgt, kt);
        if let Some(inv) = inv {
            let wt = weighted_tgt.get_or_insert_with(|| mass_weighted(tgt, kt_end));
            let back = fmap_from_inverse_map_weighted(&inv, src, ks, wt.as_ref().subcols(0, kt));
            cur.c = Mat::from_fn(kt, ks, |i, j| 0.5 * (cur.c[(i, j)] + back[(i, j)]));
        }
    }
    let (map, _) = point_maps(&cur, src, tgt, opts.rule, guided(ks.max(kt)), false)?;
    Ok((cur, map))
}

/// A [`DescriptorGuide`] with its scaled descriptor blocks (source `n_src × d`, target
/// `n_tgt × d`).
pub(crate) struct Guide {
    /// The size from which the point maps are guided.
    pub from: usize,
    /// The source's descriptor rows, scaled.
    pub source: Mat<f64>,
    /// The target's descriptor rows, scaled.
    pub target: Mat<f64>,
}

impl Guide {
    /// The blocks to append to the point-map searches at size `k` (`None` below
    /// [`Guide::from`]).
    pub fn at(&self, k: usize) -> Option<(MatRef<'_, f64>, MatRef<'_, f64>)> {
        (k >= self.from).then(|| (self.source.as_ref(), self.target.as_ref()))
    }
}

/// The [`Guide`] of [`ZoomOutOptions::descriptor_guide`] (`None` without one) for a ZoomOut
/// ending at `k_end`, checked against the bases.
pub(crate) fn guide_blocks(
    opts: &ZoomOutOptions,
    descriptors: Option<(MatRef<'_, f64>, MatRef<'_, f64>)>,
    src: &Basis,
    tgt: &Basis,
    k_end: usize,
) -> Result<Option<Guide>> {
    let Some(g) = opts.descriptor_guide else {
        return Ok(None);
    };
    let Some((ds, dt)) = descriptors else {
        return Err(FmapError::InvalidArgument(
            "zoomout: a descriptor guide needs the shapes' descriptors \
             (zoomout_with_descriptors)"
                .into(),
        ));
    };
    let d = ds.ncols();
    if d == 0 || dt.ncols() != d || ds.nrows() != src.n() || dt.nrows() != tgt.n() {
        return Err(FmapError::InvalidArgument(format!(
            "zoomout: descriptors {}×{} and {}×{} for shapes of {} and {} vertices",
            ds.nrows(),
            ds.ncols(),
            dt.nrows(),
            dt.ncols(),
            src.n(),
            tgt.n()
        )));
    }
    let weight = DescriptorGuide::check_weight(g.weight)
        .map_err(|e| FmapError::InvalidArgument(format!("zoomout: {e}")))?;
    let scale = weight * (k_end as f64 / d as f64).sqrt();
    let scaled = |m: MatRef<'_, f64>| Mat::from_fn(m.nrows(), d, |i, j| scale * m[(i, j)]);
    Ok(Some(Guide {
        from: g.from,
        source: scaled(ds),
        target: scaled(dt),
    }))
}

/// Options of the coherent point drift refinement ([`cpd`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CpdOptions {
    /// EM iterations (default 15).
    pub iterations: usize,
    /// Outlier weight w of the uniform component (default 0.1).
    pub outlier_weight: f64,
    /// Posterior entries below this fraction of a target point's largest one are dropped
    /// (default 1e-6): the posterior is kept sparse, computed in blocks.
    pub truncation: f64,
    /// Stop when σ² changes by less than this relative amount (default 1e-4).
    pub tol: f64,
}

impl Default for CpdOptions {
    fn default() -> Self {
        CpdOptions {
            iterations: 15,
            outlier_weight: 0.1,
            truncation: 1e-6,
            tol: 1e-4,
        }
    }
}

/// Coherent point drift in the spectral embedding (Rodolà et al. 2015, "Point-wise map
/// recovery and refinement from functional correspondence"), in the embedding of `rule`:
///
/// * [`P2pRule::PyFm`] (default): the source points `φ_src(i)` (rows of `Φ_src[:, :k_s]`) are a
///   Gaussian mixture whose centroids are the transported target points `cᵀ φ_tgt(j)`;
/// * [`P2pRule::Transport`]: the target points `φ_tgt(j)` are the mixture, with the
///   transported source points `c φ_src(i)` as centroids.
///
/// Each mixture has an isotropic variance σ² and a uniform outlier component of weight `w`.
/// EM alternates the posteriors (blocked over data points, one GEMM per block, truncated to a
/// sparse set: no dense n × m matrix is stored) and the rigid M-step: the orthogonal map
/// `T = U Vᵀ` of the SVD of `Σ P_dc x_d b_cᵀ` (Procrustes; an unconstrained affine step was
/// measured to collapse the centroids), then σ² (EM-annealed, starting at the mean squared nearest-centroid
/// distance). The point map is the nearest neighbour under `rule` of the refined map
/// (= the largest posterior of each source point for `PyFm`; for `Transport`, the target point
/// of largest posterior of each source centroid). Cost per iteration
/// O(n_src n_tgt k + nnz k + k³).
///
/// # Errors
/// [`FmapError::InvalidArgument`] for an `fm` larger than the bases or bad options;
/// [`FmapError::LinearAlgebra`] when the M-step system cannot be factored.
pub fn cpd(
    fm: &FunctionalMap,
    src: &Basis,
    tgt: &Basis,
    rule: P2pRule,
    opts: &CpdOptions,
) -> Result<(FunctionalMap, Vec<u32>)> {
    if !(opts.outlier_weight >= 0.0 && opts.outlier_weight < 1.0) {
        return Err(FmapError::InvalidArgument(format!(
            "cpd: outlier weight must be in [0, 1), got {}",
            opts.outlier_weight
        )));
    }
    let (ks, kt) = (fm.k_source(), fm.k_target());
    if ks > src.k() || kt > tgt.k() {
        return Err(FmapError::InvalidArgument(
            "cpd: map larger than the bases".into(),
        ));
    }
    let phi_s = src.vectors.as_ref().subcols(0, ks);
    let phi_t = tgt.vectors.as_ref().subcols(0, kt);
    match rule {
        P2pRule::PyFm => {
            // data = source points, centroids = cᵀ φ_t(j): T = cᵀ (k_s × k_t)
            let (t, _) = cpd_core(phi_s, phi_t, fm.c.transpose().to_owned(), opts)?;
            let out = FunctionalMap::from_pull_back(t.as_ref());
            let map = point_map(&out, src, tgt, rule)?;
            Ok((out, map))
        }
        P2pRule::Transport => {
            let (t, best) = cpd_core(phi_t, phi_s, fm.c.clone(), opts)?;
            let out = FunctionalMap::new(t);
            let x = crate::map::mat_mul(phi_s, out.c.as_ref().transpose());
            let nn = crate::map::nearest_neighbors(x.as_ref(), phi_t)?;
            let map = best
                .iter()
                .zip(nn)
                .map(|(b, n)| if b.1 == u32::MAX { n } else { b.1 })
                .collect();
            Ok((out, map))
        }
    }
}

/// The refined map and, per centroid, (largest posterior, data point).
type CpdCore = (faer::Mat<f64>, Vec<(f64, u32)>);

/// EM of [`cpd`]: data points `data` (n_d × k_d), centroids `base · tᵀ` (n_c × k_d) with
/// `t` k_d × k_c. Returns the refined `t` and, per centroid, (largest posterior, data point).
fn cpd_core(
    data: faer::MatRef<'_, f64>,
    base: faer::MatRef<'_, f64>,
    mut t: faer::Mat<f64>,
    opts: &CpdOptions,
) -> Result<CpdCore> {
    use faer::Mat;
    let (nd, kd) = (data.nrows(), data.ncols());
    let nc = base.nrows();
    let d_norm: Vec<f64> = (0..nd)
        .map(|j| (0..kd).map(|a| data[(j, a)].powi(2)).sum())
        .collect();
    let mut x = crate::map::mat_mul(base, t.as_ref().transpose()); // nc × kd centroids
    let nn0 = crate::map::nearest_neighbors(data, x.as_ref())?;
    let mut sigma2 = (0..nd)
        .map(|j| {
            let i = nn0[j] as usize;
            (0..kd)
                .map(|a| (x[(i, a)] - data[(j, a)]).powi(2))
                .sum::<f64>()
        })
        .sum::<f64>()
        / (nd as f64 * kd as f64);
    sigma2 = sigma2.max(f64::MIN_POSITIVE);
    let w = opts.outlier_weight;
    let mut best: Vec<(f64, u32)> = vec![(0.0, u32::MAX); nc];
    for _ in 0..opts.iterations.max(1) {
        let log_c = if w > 0.0 {
            0.5 * kd as f64 * (2.0 * std::f64::consts::PI * sigma2).ln()
                + (w / (1.0 - w)).ln()
                + (nc as f64 / nd as f64).ln()
        } else {
            f64::NEG_INFINITY
        };
        let x_norm: Vec<f64> = (0..nc)
            .map(|i| (0..kd).map(|a| x[(i, a)].powi(2)).sum())
            .collect();
        let cut = opts.truncation.max(f64::MIN_POSITIVE).ln();
        const BLOCK: usize = 256;
        let blocks: Vec<Vec<(u32, u32, f64)>> = (0..nd.div_ceil(BLOCK))
            .into_par_iter()
            .map(|b| {
                let start = b * BLOCK;
                let len = BLOCK.min(nd - start);
                let mut g = Mat::<f64>::zeros(nc, len);
                faer::linalg::matmul::matmul(
                    g.as_mut(),
                    faer::Accum::Replace,
                    x.as_ref(),
                    data.subrows(start, len).transpose(),
                    1.0,
                    faer::Par::Seq,
                );
                let mut out = Vec::new();
                let mut kept = Vec::new();
                for r in 0..len {
                    let j = start + r;
                    let col = g.col(r);
                    let mut dmin = f64::INFINITY;
                    for i in 0..nc {
                        dmin = dmin.min(x_norm[i] - 2.0 * col[i]);
                    }
                    // logit_i − max = −(d_i − d_min)/(2σ²) ≥ cut
                    let lim = dmin - 2.0 * sigma2 * cut;
                    let mx = -(dmin + d_norm[j]).max(0.0) / (2.0 * sigma2);
                    let mut den = (log_c - mx).exp();
                    kept.clear();
                    for i in 0..nc {
                        let v = x_norm[i] - 2.0 * col[i];
                        if v <= lim {
                            let e = (-(v - dmin) / (2.0 * sigma2)).exp();
                            den += e;
                            kept.push((i, e));
                        }
                    }
                    for &(i, e) in &kept {
                        out.push((j as u32, i as u32, e / den));
                    }
                }
                out
            })
            .collect();
        // M-step accumulators: z_i = Σ_j P_ij x_j (data), m_i = Σ_j P_ij
        let mut z = Mat::<f64>::zeros(nc, kd);
        let mut m = vec![0.0; nc];
        best.iter_mut().for_each(|b| *b = (0.0, u32::MAX));
        for &(j, i, p) in blocks.iter().flatten() {
            let (i, j) = (i as usize, j as usize);
            m[i] += p;
            for a in 0..kd {
                z[(i, a)] += p * data[(j, a)];
            }
            if p > best[i].0 {
                best[i] = (p, j as u32);
            }
        }
        let np: f64 = m.iter().sum();
        if np <= 0.0 {
            break;
        }
        // rigid (orthogonal) M-step: t = argmin Σ P_dc ‖x_d − t b_c‖² over orthogonal t
        // = U Vᵀ of Zᵀ B (Procrustes), as for near-isometric shapes the map is orthogonal
        let rhs = crate::map::mat_mul(z.as_ref().transpose(), base);
        t = nearest_orthogonal(rhs.as_ref())?;
        x = crate::map::mat_mul(base, t.as_ref().transpose());
        let mut acc = 0.0;
        for &(j, i, p) in blocks.iter().flatten() {
            let (i, j) = (i as usize, j as usize);
            let mut s = 0.0;
            for a in 0..kd {
                s += (data[(j, a)] - x[(i, a)]).powi(2);
            }
            acc += p * s;
        }
        let new_sigma2 = (acc / (np * kd as f64)).max(1e-12 * sigma2);
        let change = (new_sigma2 - sigma2).abs() / sigma2;
        sigma2 = new_sigma2;
        if change < opts.tol {
            break;
        }
    }
    Ok((t, best))
}
