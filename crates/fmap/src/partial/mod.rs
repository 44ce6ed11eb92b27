//! Partial shapes: a **part** matched into a **whole** it is (nearly isometric to) a piece of.
//!
//! * [`PartialPair`]: both shapes at the **whole's** scale (the whole has unit area, the part
//!   keeps its area share `A_P / A_W`, which the partial maps need: the rank of the functional
//!   map and the spatial map's row masses depend on it), their eigenbases and WKS descriptors on
//!   a **common** energy grid (the whole's), so corresponding points have equal descriptors.
//! * [`partial_fmap`]: Partial Functional Maps (Rodolà, Cosmo, Bronstein, Torsello, Cremers
//!   2017, "Partial functional correspondence", the paper's ref. \[23\]): a `k × k` map `C` (whole ×
//!   part coefficients) whose non-zeros lie along a **slanted diagonal** of slope `k / r`, the
//!   rank `r = #{i : λ_i^P ≤ λ_k^W}` estimated from the eigenvalue growth (Weyl: `r ≈ k A_P /
//!   A_W`), alternated with a soft indicator `u ∈ [0, 1]` on the whole marking the region the
//!   part covers. Energy (weights in [`PfmOptions`]):
//!
//!   `E(C, u) = ‖C A − Ψᵀ M_W diag(u) G‖² + μ_mask ‖W ∘ C‖² + μ_lap ‖Λ_W C − C Λ_P‖²`
//!   `        + μ_area (A_P − Σ_a s_a u_a)² + μ_per [ε uᵀ L u + ε⁻¹ Σ_a s_a u_a² (1 − u_a)²]`
//!
//!   with `A = Φᵀ M_P F`, `F`, `G` the descriptors, `W_ji` the distance of `(i, j)` from the line
//!   `j = i k / r` (columns beyond `r` are pushed to zero), and the last bracket the
//!   Modica–Mortola phase-field approximation of the perimeter of `{u = 1}` (the Mumford–Shah
//!   style regularizer of the paper; `L` the cotangent stiffness matrix, `ε` a few edge lengths).
//!   The `C`-step is exact (the energy is separable over the rows of `C`: one `k × k` Cholesky
//!   solve per row); the `u`-step is projected gradient descent with Armijo backtracking on
//!   the box `[0, 1]^m`. Differences to the published method, for simplicity and determinism:
//!   the Frobenius instead of the ℓ2,1 data norm, the indicator optimized directly in `[0, 1]`
//!   instead of through `½(tanh(2v − 1) + 1)`, and the orthogonality of the first `r` columns
//!   imposed by a polar projection after each `C`-step instead of a penalty.
//!   The point map sends every part vertex to the nearest whole vertex of the region `u ≥ ½`
//!   in the embedding `Ψ C[:, :r]` vs `Φ[:, :r]`.
//! * [`partial_zoomout`]: ZoomOut (Melzi et al. 2019) with a rectangular `k_W × r(k_W)` map,
//!   `k_W` growing by `step` and the part's size following the same rank rule.
//! * [`region_from_map`]: the covered region of a vertex map (images closed by a few rings);
//!   [`trim_region_to_area`]: a region eroded from its boundary to a given area;
//!   [`covered_region`]: partial ZoomOut's rule, the first and optionally the second.
//!
//! Everything is deterministic; costs are O(m k q) per `u`-step gradient and O(k⁴) per `C`-step.

use faer::linalg::solvers::Solve;
use faer::{Mat, MatRef, Side};
use meshio::TriMesh;
use serde::{Deserialize, Serialize};
use spectral::{Basis, Laplacian, LaplacianKind};

use crate::error::{FmapError, Result};
use crate::map::{FunctionalMap, fmap_from_point_map, mat_mul, nearest_neighbors};
use crate::pipeline::{PipelineOptions, PreparedShape};

mod region;
mod zoomout;
use region::{RegionProblem, minimize_region};
pub use zoomout::{
    PartialZoomOutOptions, covered_region, partial_zoomout, region_from_map, trim_region_to_area,
};

/// A part and a whole prepared for partial matching (see the module doc).
#[derive(Clone, Debug)]
pub struct PartialPair {
    /// The part, scaled by the whole's normalization (area `area_ratio`), centred at its own
    /// area centroid; basis and common-grid WKS.
    pub part: PreparedShape,
    /// The whole, area-normalized (unit area); basis and WKS.
    pub whole: PreparedShape,
    /// `A_P / A_W` in the user's units (< 1 for a proper part).
    pub area_ratio: f64,
    /// Seconds of the eigenbases.
    pub eigen_seconds: f64,
    /// Seconds of the descriptors.
    pub descriptor_seconds: f64,
}

/// WKS of `basis` on the log-energy grid `energies` with width `sigma`: column `t` is
/// `Σ_i c_i(t) φ_i(x)²`, `c_i(t) = exp(−(e_t − log λ_i)² / 2σ²) / Σ_i c_i(t)` over the
/// non-zero modes (λ_i > 1e-8 λ_max). Not normalized, so two shapes at the same scale get the
/// same values at corresponding points.
pub fn wks_on_grid(basis: &Basis, energies: &[f64], sigma: f64) -> Mat<f64> {
    let lmax = basis.eigenvalues.last().copied().unwrap_or(0.0).max(0.0);
    let modes: Vec<usize> = (0..basis.k())
        .filter(|&i| basis.eigenvalues[i] > 1e-8 * lmax)
        .collect();
    let n = basis.n();
    let mut d = Mat::<f64>::zeros(n, energies.len());
    for (t, &e) in energies.iter().enumerate() {
        let c: Vec<f64> = modes
            .iter()
            .map(|&i| (-(e - basis.eigenvalues[i].ln()).powi(2) / (2.0 * sigma * sigma)).exp())
            .collect();
        let s: f64 = c.iter().sum();
        if s <= 0.0 {
            continue;
        }
        for (r, &i) in modes.iter().enumerate() {
            let w = c[r] / s;
            let col = basis.vectors.col(i);
            for x in 0..n {
                d[(x, t)] += w * col[x] * col[x];
            }
        }
    }
    d
}

impl PartialPair {
    /// Prepares `part` and `whole` (any units, the **same** units for both): the whole
    /// area-normalized, the part scaled by the same factor; `opts.n_eigen` eigenpairs each (of
    /// the Laplacian chosen by `opts.laplacian`), and the WKS of both on the whole's energy
    /// grid (`opts.wks.n_energies` log-energies between the whole's first non-zero and last
    /// eigenvalue, σ = `opts.wks.variance` × spacing, every `opts.wks.stride`-th kept), each
    /// column divided by its mass norm on the whole (the same factor on both shapes).
    ///
    /// # Errors
    /// [`FmapError::InvalidArgument`] when the part's area is not smaller than the whole's
    /// (a "part" larger than the whole: the shapes are swapped, or in different units);
    /// mesh (zero area) and eigensolver errors.
    pub fn new(part: &TriMesh, whole: &TriMesh, opts: &PipelineOptions) -> Result<PartialPair> {
        let (a_p, a_w) = (part.total_area(), whole.total_area());
        if !(a_p > 0.0 && a_w > 0.0) {
            return Err(FmapError::InvalidArgument(format!(
                "partial matching: zero area (part {a_p}, whole {a_w})"
            )));
        }
        let ratio = a_p / a_w;
        if ratio >= 1.0 {
            return Err(FmapError::InvalidArgument(format!(
                "partial matching: the part's area is {ratio:.3} times the whole's; a part must \
                 be smaller than the whole it is matched into (are the two swapped, or in \
                 different units?)"
            )));
        }
        let t = std::time::Instant::now();
        let (whole_u, norm) = whole.normalized()?;
        let c = part.centroid();
        let inv = 1.0 / norm.scale;
        let part_u = part.map_positions(|p| {
            [
                (p[0] - c[0]) * inv,
                (p[1] - c[1]) * inv,
                (p[2] - c[2]) * inv,
            ]
        })?;
        let (bw, kw, rw) = crate::pipeline::eigenbasis(&whole_u, opts)?;
        let (bp, kp, rp) = crate::pipeline::eigenbasis(&part_u, opts)?;
        let eigen_seconds = t.elapsed().as_secs_f64();
        let t = std::time::Instant::now();
        let lw: Vec<f64> = bw
            .eigenvalues
            .iter()
            .copied()
            .filter(|&l| l > 1e-8)
            .collect();
        if lw.len() < 2 {
            return Err(FmapError::InvalidArgument(
                "partial matching: the whole has fewer than two non-zero eigenvalues".into(),
            ));
        }
        let (e0, e1) = (lw[0].ln(), lw[lw.len() - 1].ln());
        let ne = opts.wks.n_energies.max(2);
        let energies: Vec<f64> = (0..ne)
            .step_by(opts.wks.stride.max(1))
            .map(|i| e0 + (e1 - e0) * i as f64 / (ne - 1) as f64)
            .collect();
        let sigma = opts.wks.variance * (e1 - e0) / ne as f64;
        let mut dw = wks_on_grid(&bw, &energies, sigma);
        let mut dp = wks_on_grid(&bp, &energies, sigma);
        for j in 0..dw.ncols() {
            let nrm: f64 = (0..dw.nrows())
                .map(|x| bw.mass[x] * dw[(x, j)].powi(2))
                .sum::<f64>()
                .sqrt();
            if nrm > 0.0 {
                dw.col_mut(j).iter_mut().for_each(|v| *v /= nrm);
                dp.col_mut(j).iter_mut().for_each(|v| *v /= nrm);
            }
        }
        let descriptor_seconds = t.elapsed().as_secs_f64();
        let translation = c;
        Ok(PartialPair {
            part: PreparedShape {
                mesh: part_u,
                normalization: meshio::Normalization {
                    scale: norm.scale,
                    translation,
                },
                basis: bp,
                descriptors: dp,
                laplacian: kp,
                laplacian_reason: rp,
            },
            whole: PreparedShape {
                mesh: whole_u,
                normalization: norm,
                basis: bw,
                descriptors: dw,
                laplacian: kw,
                laplacian_reason: rw,
            },
            area_ratio: ratio,
            eigen_seconds,
            descriptor_seconds,
        })
    }
}

/// The rank of a partial functional map of whole size `k_whole`: the number of the part's
/// eigenvalues (non-zero ones counted with the constant) at most `λ_{k_whole}` of the whole,
/// at least 1, at most the part's basis size. Both bases at the same scale.
pub fn partial_rank(part: &Basis, whole: &Basis, k_whole: usize) -> usize {
    let k = k_whole.clamp(1, whole.k());
    let lk = whole.eigenvalues[k - 1];
    part.eigenvalues
        .iter()
        .take_while(|&&l| l <= lk)
        .count()
        .clamp(1, part.k())
}

/// Options of [`partial_fmap`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PfmOptions {
    /// Size `k` of the map (whole and part bases). Default 50.
    pub k: usize,
    /// μ_mask, weight of the slanted-diagonal mask (distances in units of k). Default 1.0.
    pub mu_mask: f64,
    /// μ_lap, weight of the Laplacian commutativity (eigenvalues divided by λ_k of the whole).
    /// Default 0.1.
    pub mu_lap: f64,
    /// μ_area, weight of the area term (relative to the part's area²). Default 1.0.
    pub mu_area: f64,
    /// μ_per, weight of the phase-field perimeter. Default 0.01.
    pub mu_per: f64,
    /// ε of the phase field, in mean edge lengths of the whole. Default 3.0.
    pub epsilon_edges: f64,
    /// Alternations of the `C`- and `u`-steps. Default 6.
    pub outer_iterations: usize,
    /// Projected-gradient steps per `u`-step. Default 50.
    pub inner_steps: usize,
    /// Replace the first `r` columns of `C` by their polar factor after each `C`-step (they
    /// are isometric up to the basis truncation). Default true.
    pub orthogonalize: bool,
    /// μ_prox, weight of `‖C − C_map‖²`, `C_map` the functional map of the current point map
    /// (restricted to the current region): it keeps the alternation near the start and
    /// refines it ICP-style (descriptors in the data term scaled to `‖A‖ = √k`). Default 1.0.
    pub mu_prox: f64,
    /// Start from the robust initialization search of the full pipeline ([`crate::search`],
    /// run on the part and the whole as if both were complete: sign flips, orientation and
    /// chirality scores; without its anchor triplets) instead of the uniform indicator: its point map gives the first
    /// `C_map` and region. Default true; false is the published start (`u = A_P/A_W`).
    pub init_search: bool,
    /// With [`PfmOptions::init_search`]: the partial-aware search
    /// ([`crate::partial_search::partial_search`]: the full search's candidates, slanted sign
    /// flips and anchor triplets, refined by a sampled partial ZoomOut and scored by geodesic
    /// distortion, orientation and descriptors valid for parts) instead of the full search's
    /// own choice (`anchor_part: 0` in its options: the search before the anchors).
    /// Default `Some(default)`; `None` is the full-shape search alone.
    pub partial_search: Option<crate::partial_search::PartialSearchOptions>,
}

impl Default for PfmOptions {
    fn default() -> Self {
        PfmOptions {
            k: 50,
            mu_mask: 1.0,
            mu_lap: 0.1,
            mu_area: 1.0,
            mu_per: 0.01,
            epsilon_edges: 3.0,
            outer_iterations: 6,
            inner_steps: 50,
            orthogonalize: true,
            mu_prox: 1.0,
            init_search: true,
            partial_search: Some(crate::partial_search::PartialSearchOptions::default()),
        }
    }
}

/// Output of [`partial_fmap`] and [`partial_zoomout`].
#[derive(Clone, Debug)]
pub struct PartialMap {
    /// The functional map, `k_W × r` (whole × part coefficients; the zero columns beyond the
    /// rank dropped).
    pub fmap: FunctionalMap,
    /// Rank `r` (columns of `fmap`).
    pub rank: usize,
    /// Point map part → whole (`map[i]` = whole vertex of part vertex i).
    pub map: Vec<u32>,
    /// Soft indicator of the covered region on the whole (length m, in [0, 1]).
    pub indicator: Vec<f64>,
    /// The covered region: `indicator ≥ ½`.
    pub region: Vec<bool>,
    /// Energy after each alternation (PFM; empty for ZoomOut).
    pub energies: Vec<f64>,
    /// The partial-aware initialization search's report (PFM with
    /// [`PfmOptions::partial_search`]; `None` otherwise).
    pub search: Option<crate::partial_search::PartialSearchReport>,
}

/// The `C`-step: for every row j, `(A Aᵀ + diag(w_j)) c_j = A B_jᵀ`.
fn solve_c(
    a: MatRef<'_, f64>,
    b: MatRef<'_, f64>,
    w: MatRef<'_, f64>,
    prox: Option<(f64, MatRef<'_, f64>)>,
) -> Result<Mat<f64>> {
    let (kp, kw) = (a.nrows(), b.nrows());
    let aat = mat_mul(a, a.transpose());
    let abt = mat_mul(a, b.transpose()); // kp × kw
    let mut c = Mat::<f64>::zeros(kw, kp);
    for j in 0..kw {
        let mut h = aat.clone();
        for i in 0..kp {
            h[(i, i)] += w[(j, i)] + 1e-12 + prox.map_or(0.0, |p| p.0);
        }
        let llt = h
            .llt(Side::Lower)
            .map_err(|e| FmapError::LinearAlgebra(format!("PFM C-step: {e:?}")))?;
        let mut rhs = Mat::<f64>::from_fn(kp, 1, |i, _| {
            abt[(i, j)] + prox.map_or(0.0, |(mu, c0)| mu * c0[(j, i)])
        });
        llt.solve_in_place(rhs.as_mut());
        for i in 0..kp {
            c[(j, i)] = rhs[(i, 0)];
        }
    }
    Ok(c)
}

/// Nearest whole vertex (among `allowed`, all when none is) of every part vertex, in the
/// embedding of a `k_W × r` map: part row `Φ[i, :r]` vs whole rows `(Ψ[:, :k_W] C)[a]`.
pub fn partial_point_map(
    c: MatRef<'_, f64>,
    part: &Basis,
    whole: &Basis,
    allowed: Option<&[bool]>,
) -> Result<Vec<u32>> {
    let (kw, r) = (c.nrows(), c.ncols());
    if kw > whole.k() || r > part.k() {
        return Err(FmapError::InvalidArgument(format!(
            "partial point map: a {kw}×{r} map for bases of {} (whole) and {} (part)",
            whole.k(),
            part.k()
        )));
    }
    let emb = mat_mul(whole.vectors.as_ref().subcols(0, kw), c);
    let idx: Vec<usize> = match allowed {
        Some(a) if a.iter().any(|&x| x) => (0..emb.nrows()).filter(|&i| a[i]).collect(),
        _ => (0..emb.nrows()).collect(),
    };
    let mut sub = Mat::<f64>::zeros(idx.len(), r);
    for (row, &i) in idx.iter().enumerate() {
        for j in 0..r {
            sub[(row, j)] = emb[(i, j)];
        }
    }
    let nn = nearest_neighbors(part.vectors.as_ref().subcols(0, r), sub.as_ref())?;
    Ok(nn.into_iter().map(|j| idx[j as usize] as u32).collect())
}

/// The options of the full-shape search ([`crate::search`]) when it runs between a part and a
/// whole (PFM's start, the partial-aware search's full candidates): `so` without its
/// anchor-triplet starts, whose biharmonic distances a cut changes everywhere (the partial-aware
/// search makes its own from geodesic distances), and without the reverse search (a whole does
/// not map into a part).
pub(crate) fn full_search_options(
    so: &crate::search::SearchOptions,
) -> crate::search::SearchOptions {
    crate::search::SearchOptions {
        anchor_count: 0,
        reverse_margin: 0.0,
        ..so.clone()
    }
}

/// Partial functional maps (see the module doc): alternates the exact `C`-step and the
/// projected-gradient `u`-step `opts.outer_iterations` times from `u = A_P / A_W` everywhere.
/// Returns the `k × r` map, its point map (restricted to the region), the indicator and region.
/// Cost: outer × (k⁴ + inner × O(m k q)) plus one nearest-neighbour search O(n m r).
///
/// # Errors
/// [`FmapError::InvalidArgument`] for `k` larger than a basis or below 2, or non-finite
/// weights; linear-algebra failures.
pub fn partial_fmap(
    pair: &PartialPair,
    opts: &PfmOptions,
    pipeline: &PipelineOptions,
) -> Result<PartialMap> {
    let (part, whole) = (&pair.part, &pair.whole);
    let k = opts.k;
    if k < 2 || k > part.basis.k() || k > whole.basis.k() {
        return Err(FmapError::InvalidArgument(format!(
            "PFM: k = {k} must be in 2..={} (the computed eigenpairs)",
            part.basis.k().min(whole.basis.k())
        )));
    }
    for (name, w) in [
        ("mu_mask", opts.mu_mask),
        ("mu_lap", opts.mu_lap),
        ("mu_area", opts.mu_area),
        ("mu_per", opts.mu_per),
        ("epsilon_edges", opts.epsilon_edges),
    ] {
        if !(w.is_finite() && w >= 0.0) {
            return Err(FmapError::InvalidArgument(format!(
                "PFM: {name} = {w} must be finite and ≥ 0"
            )));
        }
    }
    let r = partial_rank(&part.basis, &whole.basis, k);
    let phi = part.basis.vectors.as_ref().subcols(0, k);
    let psi = whole.basis.vectors.as_ref().subcols(0, k);
    // A = Φᵀ M_P F (k × q)
    let mut mf = part.descriptors.clone();
    for t in 0..mf.ncols() {
        for x in 0..mf.nrows() {
            mf[(x, t)] *= part.basis.mass[x];
        }
    }
    let mut a = mat_mul(phi.transpose(), mf.as_ref());
    let a_scale = (k as f64).sqrt() / a.norm_l2().max(f64::MIN_POSITIVE);
    scale_mat(&mut a, a_scale);
    // elementwise penalty on C (whole row j, part column i)
    let lk = whole.basis.eigenvalues[k - 1].max(f64::MIN_POSITIVE);
    let slope = k as f64 / r as f64;
    let norm = (1.0 + slope * slope).sqrt();
    let mut w = Mat::<f64>::zeros(k, k);
    for j in 0..k {
        for i in 0..k {
            let d = (j as f64 - slope * i as f64).abs() / norm / k as f64;
            let dl = (whole.basis.eigenvalues[j] - part.basis.eigenvalues[i]) / lk;
            w[(j, i)] = opts.mu_mask * d * d + opts.mu_lap * dl * dl;
        }
    }
    let lap = Laplacian::new(&whole.mesh, LaplacianKind::Cotangent)?;
    let s = &whole.basis.mass;
    let data_scale = 1.0 / a.squared_norm_l2().max(f64::MIN_POSITIVE);
    let mut u = vec![pair.area_ratio; s.len()];
    let mut map: Option<Vec<u32>> = None;
    let mut search = None;
    if let (true, Some(so)) = (opts.init_search, &opts.partial_search) {
        let r = crate::partial_search::partial_search(pair, pipeline, so)?;
        u = region_from_map(&whole.mesh, &r.map, 2)
            .iter()
            .map(|&b| f64::from(u8::from(b)))
            .collect();
        map = Some(r.map);
        search = Some(r.report);
    } else if opts.init_search {
        let mut full = pipeline.clone();
        full.search = full.search.as_ref().map(full_search_options);
        let (fm0, _, _) = crate::pipeline::initial_fmap_searched(
            part,
            whole,
            crate::pipeline::InitialSolve::ZoomOutStart,
            &[],
            &full,
        )?;
        let m0 = crate::map::point_map(&fm0, &part.basis, &whole.basis, crate::P2pRule::PyFm)?;
        u = region_from_map(&whole.mesh, &m0, 2)
            .iter()
            .map(|&b| f64::from(u8::from(b)))
            .collect();
        map = Some(m0);
    }
    let mut energies = Vec::new();
    let mut c = Mat::<f64>::zeros(k, k);
    for _ in 0..opts.outer_iterations.max(1) {
        let c_map = match &map {
            Some(m) if opts.mu_prox > 0.0 => {
                let mut full = Mat::<f64>::zeros(k, k);
                let cm = fmap_from_point_map(m, &part.basis, &whole.basis, r, k)?;
                full.as_mut().subcols_mut(0, r).copy_from(cm.c.as_ref());
                Some(full)
            }
            _ => None,
        };
        // C-step
        let mut ug = whole.descriptors.clone();
        for t in 0..ug.ncols() {
            for x in 0..ug.nrows() {
                ug[(x, t)] *= s[x] * u[x];
            }
        }
        let mut b = mat_mul(psi.transpose(), ug.as_ref());
        scale_mat(&mut b, a_scale);
        c = solve_c(
            a.as_ref(),
            b.as_ref(),
            w.as_ref(),
            c_map.as_ref().map(|c0| (opts.mu_prox, c0.as_ref())),
        )?;
        if opts.orthogonalize {
            let q = crate::map::nearest_orthogonal(c.as_ref().subcols(0, r))?;
            c.as_mut().subcols_mut(0, r).copy_from(q.as_ref());
            for i in r..k {
                c.col_mut(i).fill(0.0);
            }
        }
        // u-step
        let problem = RegionProblem {
            psi,
            g: whole.descriptors.as_ref(),
            s,
            l: &lap.stiffness,
            ca: mat_mul(c.as_ref(), a.as_ref()),
            area: pair.area_ratio,
            mu_area: opts.mu_area,
            mu_per: opts.mu_per,
            eps: opts.epsilon_edges * whole.mesh.mean_edge_length(),
            data_scale,
        };
        let e = minimize_region(&problem, &mut u, opts.inner_steps);
        energies.push(e);
        let region: Vec<bool> = u.iter().map(|&x| x >= 0.5).collect();
        let c_r = c.as_ref().subcols(0, r).to_owned();
        map = Some(partial_point_map(
            c_r.as_ref(),
            &part.basis,
            &whole.basis,
            Some(&region),
        )?);
    }
    let region: Vec<bool> = u.iter().map(|&x| x >= 0.5).collect();
    let c_r = c.as_ref().subcols(0, r).to_owned();
    let map = map.expect("at least one alternation");
    Ok(PartialMap {
        fmap: FunctionalMap::new(c_r),
        rank: r,
        map,
        indicator: u,
        region,
        energies,
        search,
    })
}

fn scale_mat(m: &mut Mat<f64>, s: f64) {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            m[(i, j)] *= s;
        }
    }
}
