//! The top-level entry point [`spatial_map`]: support, energy, initial point, FISTA, maps out.

use std::sync::Arc;
use std::time::Instant;

use faer::linalg::matmul::matmul;
use faer::sparse::SparseColMat;
use faer::{Accum, Mat, MatRef, Par};
use meshio::{SurfacePoint, TriMesh};
use optim::{
    FistaOptions, IterLog, MultiSimplexProjection, Projection, SinkhornOptions, SparsePattern,
    StopReason, TransportOptions, TransportProjection, fista, sinkhorn_scale,
};
use serde::{Deserialize, Serialize};

use crate::error::{CouplingError, Result};
use crate::geometry::{GeodesicKernel, ShapeGeometry};
use crate::maps::{SubVertexRule, assigned_vertex_map, sub_vertex_map, vertex_map};
use crate::readout::spectral_sub_vertex_map;
use crate::support::{Support, SupportOptions, SupportStats, build_support};
use crate::terms::{DataTerm, DistortionTerm, Energy, HingeTerm, VarianceSide, VarianceTerm};

/// The spectral initialization, as plain data (so this crate does not depend on `fmap`).
///
/// Bases and descriptors may be given for the input meshes or their unit-area copies: `U₀ =
/// Ψ C Φᵀ` is only used through per-column rankings and ratios, and descriptors are
/// renormalized here (each column to unit mass norm on the unit-area shape).
#[derive(Debug, Clone, Copy)]
pub struct Initialization<'a> {
    /// Source eigenbasis Φ, n × k_Φ (M-orthonormal); the first `fmap.ncols()` columns are used.
    pub source_basis: MatRef<'a, f64>,
    /// Target eigenbasis Ψ, m × k_Ψ; the first `fmap.nrows()` columns are used.
    pub target_basis: MatRef<'a, f64>,
    /// Functional map C (k_t × k_s) taking source coefficients to target coefficients:
    /// `Ψ C Φᵀ S_N` transports functions from the source to the target.
    pub fmap: MatRef<'a, f64>,
    /// Initial point map: source vertex → target vertex (e.g. ZoomOut's), length n, 0-based.
    pub point_map: &'a [u32],
    /// Inverse map: target vertex → source vertex, length m. `None`: computed as the nearest
    /// neighbour of every target vertex `Ψ[a, :k_t]` among the transported source embedding
    /// `(C Φ[b, :k_s]ᵀ)ᵀ` (the direction ZoomOut's point map uses, reversed), by blocked
    /// dense products: O(m n k) time, O(block · n) memory.
    pub inverse_map: Option<&'a [u32]>,
    /// Descriptors f_i on the source, n × q (e.g. WKS).
    pub source_descriptors: MatRef<'a, f64>,
    /// Corresponding descriptors g_i on the target, m × q.
    pub target_descriptors: MatRef<'a, f64>,
}

/// How the initial point is made from `U₀` on the support (§4.2: "thresholded ... projected
/// onto the discrete coupling constraints").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct InitOptions {
    /// Kernel `K_ab = (floor + max(0, U₀_ab / max_a U₀_ab)) · exp(−d_M(a, p(b))² / (2 w²))`,
    /// scaled by Sinkhorn to the marginals. `floor` keeps every support entry positive.
    /// Default `0.05`.
    pub floor: f64,
    /// `w` in target mean edge lengths: the initial mass is concentrated around the initial
    /// point map's images; `0` disables the proximity factor. Default `1.5`.
    pub proximity_edges: f64,
    /// Sinkhorn options (default tol 1e-6, 300 rounds; the result is then projected exactly;
    /// when Sinkhorn does not converge the unscaled kernel is projected).
    pub sinkhorn: SinkhornOptions,
}

impl Default for InitOptions {
    fn default() -> Self {
        Self {
            floor: 0.05,
            proximity_edges: 1.5,
            sinkhorn: SinkhornOptions {
                tol: 1e-6,
                max_iter: 300,
                ..SinkhornOptions::default()
            },
        }
    }
}

/// The constraint set of the optimization.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Constraints {
    /// The transport polytope `U ≥ 0, U s_N = 1, Uᵀ s_M = 1` (eq. 20); fails with
    /// [`CouplingError::Projection`] if the support admits no such coupling.
    Full,
    /// Columns exact (`U ≥ 0, Uᵀ s_M = 1`, the multi-simplex) and rows as the penalty
    /// `gamma_rows Σ_a s_M[a] ((U s_N)_a − 1)²` (soft marginals): feasible on every support.
    /// Default (see [`SpatialMapOptions::constraints`] for the measurements).
    SoftRows,
    /// Partial matching (§4.1, eq. 23): the multi-simplex plus the squared hinge (weight γ).
    /// The source is the part: it is scaled by the **target's** normalization factor (not to
    /// unit area), so `Σ_b s_N[b] = A_N / A_M` and the rows of the covered region carry a mass
    /// `(U s_N)_a ≈ 1` (the inputs must be in the same units); the descriptors of both shapes
    /// are divided by the target's column norms. [`SpatialMap::row_masses`] `≥ ½` is the
    /// covered region.
    Partial,
    /// [`Constraints::Full`] if the transport polytope on the support is non-empty (checked by
    /// projecting the initial point), else [`Constraints::SoftRows`].
    Auto,
}

/// Which sub-vertex extraction to use (see [`SubVertexRule`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SubVertexMethod {
    /// [`SubVertexRule::HeaviestFace`] (the paper's §5 approximation).
    HeaviestFace,
    /// [`SubVertexRule::ProjectedMean`] with the support radius as cluster radius: the
    /// coupling's own read-off (§5).
    ProjectedMean,
    /// The spectral read-off of the spatial map's vertex map ([`spectral_sub_vertex_map`]:
    /// the map's least-squares functional map in the initialization's bases, the size of
    /// [`Initialization::fmap`], and each source vertex's smoothed image projected onto the
    /// target triangles within one ring of its vertex). Default: on resampled TOSCA (sub-vertex
    /// truth) it lowers the per-pair median error on the pairs ZoomOut gets right from 0.93 to
    /// ≈ 0.85 of ZoomOut's, where the one of the coupling gives 0.93; on vertex-quantized truth
    /// (TOSCA_r) its points are ≈ 2 % farther from the truth's vertices than the coupling's
    /// (docs/RESULTS.md). The one-to-one vertex map is rounded from the
    /// [`SubVertexMethod::ProjectedMean`] points in every case. With [`Constraints::Partial`],
    /// and where the fit fails, the read-off is [`SubVertexMethod::ProjectedMean`]
    /// ([`SpatialMapReport::sub_vertex`] says which was used).
    Spectral,
}

/// FISTA's schedule on large supports ([`SpatialMapOptions::large_support`]): on a support of
/// more than `above_entries` entries, `max_iter` and `lipschitz_shrink` replace those of
/// [`SpatialMapOptions::fista`] (everything else of it is kept).
///
/// The cost of an iteration is one energy evaluation (plus one per backtrack), O(nnz × kernel
/// ball); on the 52k-vertex TOSCA pair david0 → david10 (0.9 M entries, two threads, a quiet
/// machine) 150 iterations take 15.6 s, half of the whole `match`. The default, 60 iterations
/// with the faster step growth 0.8, needs half the energy evaluations (77 against 158 there)
/// and raises that pair's sub-vertex error by 1.4 % (0.00771 → 0.00782; the same pair at 5k
/// vertices: 0.0117); on the large TOSCA and SHREC'19 pairs it applies to, +0.3 to +2.4 % of
/// the sub-vertex error (docs/RESULTS.md, "FISTA's schedule on large supports"). On 5k pairs
/// the same schedule costs 0.1–0.2 % of the sub-vertex error, 0.5–1 % of the vertex map and
/// 0.05 of the arg-max map's coverage ("FISTA's step schedule and iteration count"), which is
/// why it is used on large supports only. Fields left out of a JSON object keep these
/// defaults.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LargeSupportFista {
    /// Support entries (nnz of the coupling's pattern) above which the schedule applies.
    pub above_entries: usize,
    /// FISTA iterations on such supports.
    pub max_iter: usize,
    /// [`FistaOptions::lipschitz_shrink`] on such supports.
    pub lipschitz_shrink: f64,
}

impl Default for LargeSupportFista {
    /// Above 500 000 entries (the 12.5k-vertex SCAPE pairs have about 0.2 M, the 52k TOSCA
    /// pair 0.9 M): 60 iterations, shrink 0.8.
    fn default() -> Self {
        Self {
            above_entries: 500_000,
            max_iter: 60,
            lipschitz_shrink: 0.8,
        }
    }
}

/// Options of [`spatial_map`]. Every radius is relative to the mean edge length, so the cost per
/// iteration is linear in the vertex count; the energy itself is area-normalized.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SpatialMapOptions {
    /// Support rule (default [`SupportOptions::default`]).
    pub support: SupportOptions,
    /// Radius ρ of the local geodesic distances used by the variance terms (pairs beyond are
    /// capped at ρ) and for the candidate balls, as a multiple of the support radius `r` of each
    /// shape. Must be ≥ `support.candidate_factor`. Default `2.0` (the support diameter).
    pub distance_factor: f64,
    /// At most this many vertices per local-distance march (the nearest ones;
    /// [`geodesics::LocalDistances::from_solver_capped`]). Radii in mean edge lengths assume a
    /// uniform mesh: where a mesh is much denser than its mean (TOSCA's hands and faces at full
    /// resolution), a ball of `ρ` covers very many vertices, and the support, the kernel and
    /// the variance blocks grow with its square. Capped marches shrink every ball centred there
    /// (support, kernel, variance cap) to the reach of the march, so each column stays bounded
    /// and every stage linear in n (measured: 5187 of the 12.5k SCAPE balls and 36.8k of the
    /// 52.6k TOSCA david balls are capped at 40). Default `40`, applied only to shapes of more
    /// than `cap_above` vertices. `usize::MAX`: no cap.
    pub max_ball_vertices: usize,
    /// [`SpatialMapOptions::max_ball_vertices`] applies to shapes with more vertices than this
    /// (default 10 000, the threshold of the sub-sampled ZoomOut): the 5k benchmark meshes keep
    /// their uncapped balls (a cap of 96 would already shrink 627 of the 5k balls
    /// of TOSCA_r cat0, whose vertex density varies too).
    pub cap_above: usize,
    /// Cut-off R of the Gaussian kernel of eq. 24 in mean edge lengths (mean of the two
    /// shapes', so both shapes use the same R and σ). Default `1.5`.
    pub kernel_radius_edges: f64,
    /// σ = `kernel_sigma_ratio` · R. Default `0.5`.
    pub kernel_sigma_ratio: f64,
    /// Weight of the descriptor term (eq. 13). Default `1.0`.
    pub w_data: f64,
    /// α, weight of the kernel distortion term (eq. 14 with eq. 24). Default `1.0`.
    pub alpha: f64,
    /// β₁, weight of the target variance V_M (eq. 18). Default `1e4` (the variances are in
    /// area-normalized units, ≈ 10⁻³ at the start; tuned on the first 6 TOSCA_r pairs).
    pub beta1: f64,
    /// β₂, weight of the source variance V_N (eq. 19). Default `1e4`.
    pub beta2: f64,
    /// γ, weight of the squared hinge (eq. 22), used only when `partial`. Default `10.0`.
    pub gamma: f64,
    /// Which constraint set. Default [`Constraints::SoftRows`]. Tuning (ZoomOut cached,
    /// `RAYON_NUM_THREADS=1`, 150 iterations): on TOSCA_r cat0-cat2, cat2-cat4,
    /// centaur0-centaur2 and FAUST_r tr_reg_002-007, 000-004, 000-001, `Full` (reached by
    /// `Auto` only on centaur and FAUST, the support being infeasible on the cats) cost
    /// 75–120 s per pair at 60 iterations, ended with *lower* vertex coverage than ZoomOut
    /// (0.562 vs 0.633 on centaur, 0.598 vs 0.701 on tr_reg_002-007) and at 150 iterations
    /// aborted once with a stalled projection; `SoftRows` took 12–14 s and gave coverage
    /// 0.75–0.81 with errors at or below ZoomOut's. (Measured with the support radius 2.0 and
    /// two energy evaluations per FISTA iteration; both modes are cheaper now.)
    pub constraints: Constraints,
    /// Weight of the soft row-marginal penalty `Σ_a s_M[a] ((U s_N)_a − 1)²` used by
    /// [`Constraints::SoftRows`]. Default `1.0`. Tried 1, 1e2, 1e3, 1e4, 1e5 (β = 1e4, 60
    /// iterations, TOSCA_r cat0-cat2, cat2-cat4): larger values balance the rows better (max
    /// row residual 1.8 → 0.36) but keep `U` blurred (variances stay ≈ their initial 1.4e-3),
    /// and the arg-max vertex map collapses: coverage 0.59 → 0.46 → 0.28 → 0.23 → 0.22 and
    /// errors rise (sub-vertex 0.0431 → 0.0489 on cat0-cat2).
    pub gamma_rows: f64,
    /// Continuation of the row penalty ([`Constraints::SoftRows`] only): the FISTA iterations
    /// are split into `row_stages` equal stages, stage `s` using the weight
    /// `gamma_rows · row_growth^s`, each stage starting from the previous one's result (with
    /// the momentum reset). `1` stage = a fixed weight. Default `1`.
    pub row_stages: usize,
    /// Growth factor of the row-penalty weight per stage (see `row_stages`). Default `1.0`.
    pub row_growth: f64,
    /// Between stages, update the row penalty's Lagrange multipliers (method of multipliers,
    /// see [`HingeTerm::two_sided`]) so the rows approach `U s_N = 1` without a growing
    /// weight. Default `false`.
    pub row_multipliers: bool,
    /// Initial point (default [`InitOptions::default`]).
    pub init: InitOptions,
    /// FISTA options (default: [`FistaOptions::default`] with `max_iter = 150`, `tol_f = 1e-7`).
    /// 150 iterations: the energy has plateaued by then (cat0-cat2: 32.4 at the start, 2.40 at
    /// 50, 0.96 at 100, 0.91 at 125, 0.88 at 150) and so has coverage (cats, `SoftRows`:
    /// 0.22 at 0, 0.35 at 20, 0.59 at 60, 0.77 at 150, 0.79 at 300 iterations); 60 iterations
    /// stop mid-way, with coverage below ZoomOut's and errors above it on every pair tried
    /// (support radius 2.0; with 1.5, 100 iterations still lose 0.02–0.07 coverage). On
    /// supports above [`LargeSupportFista::above_entries`] its `max_iter` and
    /// `lipschitz_shrink` are replaced by those of [`SpatialMapOptions::large_support`] (60 at
    /// 0.8: the step is found in about 20 iterations instead of 90, and on 5k pairs the
    /// arg-max coverage still drops by about 0.05).
    pub fista: FistaOptions,
    /// FISTA's schedule on large supports (default [`LargeSupportFista::default`]: 60
    /// iterations above 500 000 support entries); `None` (JSON `null`) keeps `fista` on every
    /// support. Which one ran is in [`SpatialMapReport::fista_max_iter`].
    pub large_support: Option<LargeSupportFista>,
    /// Transport projection options (default [`TransportOptions::default`]).
    pub transport: TransportOptions,
    /// Sub-vertex extraction (default [`SubVertexMethod::Spectral`]).
    pub sub_vertex: SubVertexMethod,
    /// Longest column (row) whose variance (eq. 18, 19) uses the local geodesic distances of
    /// every pair of its entries; longer ones, which occur where one shape is locally much
    /// finer than the other (pairs of different resolution, non-uniform meshes), use the
    /// Euclidean moment form, linear in their length ([`VarianceTerm::with_moments`]).
    /// Default `128`: above the longest column and row of the uniform 5k benchmark pair
    /// measured (61 and 75 on TOSCA_r cat0-cat2), whose energy is then the paper's.
    /// `usize::MAX` keeps the pair form everywhere: memory O(Σ nnz_seg²), which the CLI's
    /// memory estimate does not cover on pairs of different resolution.
    pub variance_exact_max: usize,
    /// Largest duplicate penalty of the one-to-one vertex map [`SpatialMap::matched_vertex_map`]
    /// (see [`assigned_vertex_map`]), in units of the target's squared mean edge length h²: a
    /// source vertex moves from its nearest target vertex to a free one when that costs less
    /// than the penalty in extra squared distance from its sub-vertex image. The penalty is
    /// raised until [`SpatialMapOptions::matched_coverage`] is reached or it hits this cap.
    /// Default `16.0` (moves of up to ≈ 4 edges; on the three tuning pairs coverage 0.90 needed 4–5.7).
    /// `0` gives the nearest-vertex rounding of the sub-vertex map.
    pub matched_penalty: f64,
    /// Coverage the one-to-one vertex map aims for: the fraction of the target's vertices that
    /// are the image of some source vertex (default `0.9`; the arg-max vertex map covers
    /// ≈ 0.77–0.87 on the benchmarks, the exact correspondence rounded to vertices ≈ 0.78–0.82).
    /// The least penalty reaching it is used, so the map moves no point more than needed.
    pub matched_coverage: f64,
}

impl Default for SpatialMapOptions {
    fn default() -> Self {
        Self {
            support: SupportOptions::default(),
            distance_factor: 2.0,
            max_ball_vertices: 40,
            cap_above: 10_000,
            kernel_radius_edges: 1.5,
            kernel_sigma_ratio: 0.5,
            w_data: 1.0,
            alpha: 1.0,
            beta1: 1e4,
            beta2: 1e4,
            gamma: 10.0,
            constraints: Constraints::SoftRows,
            gamma_rows: 1.0,
            row_stages: 1,
            row_growth: 1.0,
            row_multipliers: false,
            init: InitOptions::default(),
            fista: FistaOptions {
                max_iter: 150,
                tol_f: 1e-7,
                ..FistaOptions::default()
            },
            large_support: Some(LargeSupportFista::default()),
            transport: TransportOptions::default(),
            sub_vertex: SubVertexMethod::Spectral,
            variance_exact_max: 128,
            matched_penalty: 16.0,
            matched_coverage: 0.9,
        }
    }
}

/// Wall-clock seconds of each stage of [`spatial_map`].
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimings {
    /// Normalization, fast-marching setup and local distances of both shapes.
    pub geometry: f64,
    /// Support construction and U₀ on it.
    pub support: f64,
    /// Energy terms (descriptor discrepancies, kernels, variance blocks).
    pub terms: f64,
    /// Initial point (Sinkhorn) and projection setup.
    pub init: f64,
    /// FISTA.
    pub optimize: f64,
    /// Vertex and sub-vertex maps.
    pub extract: f64,
    /// Everything.
    pub total: f64,
}

/// The serializable summary of a run (everything but the big vectors): for report.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpatialMapReport {
    /// Support statistics (nnz per row / column).
    pub support: SupportStats,
    /// Weighted energy of the initial point and of the result.
    pub initial_energy: f64,
    /// Weighted energy of the result.
    pub energy: f64,
    /// FISTA iterations.
    pub iterations: usize,
    /// The iteration limit FISTA ran with (the total over the row stages):
    /// [`SpatialMapOptions::fista`]'s, or [`LargeSupportFista::max_iter`] on a large support;
    /// 0 in reports written before the field existed.
    #[serde(default)]
    pub fista_max_iter: usize,
    /// Why FISTA stopped.
    pub stop: StopReason,
    /// The constraint set actually used ([`Constraints::Auto`] resolved).
    pub constraints: Constraints,
    /// The read-off of [`SpatialMap::sub_vertex_map`]: [`SpatialMapOptions::sub_vertex`], except
    /// that [`SubVertexMethod::Spectral`] becomes [`SubVertexMethod::ProjectedMean`] for
    /// [`Constraints::Partial`] (not measured on parts) and where the spectral fit fails (a
    /// degenerate or non-finite basis).
    pub sub_vertex: SubVertexMethod,
    /// Max violation of the constraints that were enforced (relative: right-hand sides are 1).
    pub violation: f64,
    /// Max violation of the full transport constraints (eq. 20), whatever was enforced: for
    /// [`Constraints::SoftRows`] / [`Constraints::Partial`] the largest row-mass residual.
    pub transport_violation: f64,
    /// `(term, weight)` pairs.
    pub weights: Vec<(String, f64)>,
    /// Kernel σ and R, variance cap ρ (target), area-normalized units.
    pub kernel_sigma: f64,
    /// Kernel cut-off R.
    pub kernel_radius: f64,
    /// Local distance radius ρ on the target.
    pub distance_radius: f64,
    /// Per-iteration log (energy of each term, step, violation).
    pub log: Vec<IterLog>,
    /// Duplicate penalty of the one-to-one vertex map that reached the coverage target (units
    /// of the target's squared mean edge length; see [`SpatialMapOptions::matched_penalty`]).
    #[serde(default)]
    pub matched_penalty: f64,
    /// Fraction of the target's vertices the one-to-one vertex map covers.
    #[serde(default)]
    pub matched_coverage: f64,
    /// Vertices (source, target) whose local-distance march hit
    /// [`SpatialMapOptions::max_ball_vertices`] (balls shrunk there).
    #[serde(default)]
    pub capped_balls: [usize; 2],
    /// Columns and rows of the support longer than
    /// [`SpatialMapOptions::variance_exact_max`], whose variance took the Euclidean moment
    /// form ([`VarianceTerm::with_moments`]); zero for a side whose variance weight is 0.
    #[serde(default)]
    pub variance_moment_segments: [usize; 2],
    /// Stage timings.
    pub timings: StageTimings,
}

/// The result of [`spatial_map`].
#[derive(Debug, Clone)]
pub struct SpatialMap {
    /// The support of U (m × n, target rows × source columns).
    pub pattern: Arc<SparsePattern>,
    /// `U` on the pattern (CSC order), for the unit-area shapes: `U s_N = 1`, `Uᵀ s_M = 1`.
    pub coupling: Vec<f64>,
    /// Lumped areas of the unit-area target (length m), to form `Ω = S_M U`.
    pub target_areas: Vec<f64>,
    /// Lumped areas of the unit-area source (length n), to form `Π = U S_N`.
    pub source_areas: Vec<f64>,
    /// Vertex map: source vertex → target vertex with the largest `Ω` entry.
    pub vertex_map: Vec<u32>,
    /// One-to-one vertex map: the assignment of source vertices to distinct target vertices
    /// nearest (in total squared distance) to the coupling's own sub-vertex points
    /// ([`SubVertexMethod::ProjectedMean`], or [`SubVertexMethod::HeaviestFace`] when that is
    /// the read-off), a duplicate of the nearest
    /// vertex allowed at a penalty raised until the map covers
    /// [`SpatialMapOptions::matched_coverage`] of the target ([`assigned_vertex_map`]; the
    /// penalty and coverage reached are in the report). At a small cost in accuracy.
    pub matched_vertex_map: Vec<u32>,
    /// Sub-vertex map: one point of the target surface per source vertex (face indices are
    /// those of the input target mesh), by the read-off of [`SpatialMapOptions::sub_vertex`].
    pub sub_vertex_map: Vec<SurfacePoint>,
    /// Summary and log.
    pub report: SpatialMapReport,
}

impl SpatialMap {
    /// The row masses `(U s_N)_a` (length m): the area of the source sent to each target
    /// vertex per unit target area. For [`Constraints::Partial`] ≈ 1 on the region the part
    /// covers and ≈ 0 elsewhere (the covered region is `≥ ½`). O(nnz).
    pub fn row_masses(&self) -> Vec<f64> {
        let mut r = vec![0.0; self.target_areas.len()];
        let rows = self.pattern.row_idx();
        for b in 0..self.pattern.ncols() {
            for q in self.pattern.col_range(b) {
                r[rows[q] as usize] += self.coupling[q] * self.source_areas[b];
            }
        }
        r
    }

    /// The soft map `Ω = S_M U` as a faer sparse matrix (m × n; column b is the distribution
    /// of the image of source vertex b, summing to 1). O(nnz).
    ///
    /// # Errors
    /// Only if the stored data is inconsistent (never for a result of [`spatial_map`]).
    pub fn soft_map(&self) -> Result<SparseColMat<usize, f64>> {
        let rows = self.pattern.row_idx();
        let omega: Vec<f64> = self
            .coupling
            .iter()
            .zip(rows)
            .map(|(u, &a)| u * self.target_areas[a as usize])
            .collect();
        Ok(self.pattern.to_faer(&omega)?)
    }
}

fn check_finite(what: &'static str, m: MatRef<'_, f64>) -> Result<()> {
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            if !m[(i, j)].is_finite() {
                return Err(CouplingError::InvalidInput {
                    what,
                    reason: format!("entry ({i}, {j}) is not finite"),
                });
            }
        }
    }
    Ok(())
}

/// Row-major descriptor values with every column scaled to unit mass norm `Σ_x s_x f(x)² = 1`
/// (columns of zero norm are kept as zeros).
fn normalized_descriptors(d: MatRef<'_, f64>, s: &[f64]) -> Vec<f64> {
    let (n, q) = (d.nrows(), d.ncols());
    let mut out = vec![0.0; n * q];
    for j in 0..q {
        let nrm: f64 = (0..n)
            .map(|x| s[x] * d[(x, j)] * d[(x, j)])
            .sum::<f64>()
            .sqrt();
        let inv = if nrm > 0.0 { 1.0 / nrm } else { 0.0 };
        for x in 0..n {
            out[x * q + j] = d[(x, j)] * inv;
        }
    }
    out
}

/// Mass norms `(Σ_x s_x d(x, j)²)^{1/2}` of the columns of `d`.
fn column_norms(d: MatRef<'_, f64>, s: &[f64]) -> Vec<f64> {
    (0..d.ncols())
        .map(|j| {
            (0..d.nrows())
                .map(|x| s[x] * d[(x, j)] * d[(x, j)])
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

/// Row-major descriptor values with column j divided by `norms[j]` (zero norms give zeros).
fn scaled_descriptors(d: MatRef<'_, f64>, norms: &[f64]) -> Vec<f64> {
    let (n, q) = (d.nrows(), d.ncols());
    let mut out = vec![0.0; n * q];
    for (j, &nrm) in norms.iter().enumerate() {
        let inv = if nrm > 0.0 { 1.0 / nrm } else { 0.0 };
        for x in 0..n {
            out[x * q + j] = d[(x, j)] * inv;
        }
    }
    out
}

/// Rows per block of the nearest-neighbour products.
const NN_BLOCK: usize = 256;

/// For every target vertex `a`, the source vertex `b` minimizing `‖Ψ[a] − C Φ[b]ᵀ‖²`
/// (ties: smallest b), by blocks of target rows against all source rows (one GEMM per block).
/// O(m n k) time, O(NN_BLOCK · n) memory.
pub fn spectral_inverse_map(
    phi: MatRef<'_, f64>,
    psi: MatRef<'_, f64>,
    c: MatRef<'_, f64>,
) -> Vec<u32> {
    let (n, m) = (phi.nrows(), psi.nrows());
    // transported source embedding X = Φ Cᵀ (n × k_t)
    let mut x = Mat::<f64>::zeros(n, c.nrows());
    matmul(
        x.as_mut(),
        Accum::Replace,
        phi,
        c.transpose(),
        1.0,
        Par::Seq,
    );
    let xn: Vec<f64> = (0..n)
        .map(|b| (0..x.ncols()).map(|j| x[(b, j)] * x[(b, j)]).sum())
        .collect();
    let mut out = vec![0u32; m];
    let mut g = Mat::<f64>::zeros(NN_BLOCK.min(m), n);
    let mut start = 0;
    while start < m {
        let len = NN_BLOCK.min(m - start);
        let mut gb = g.as_mut().subrows_mut(0, len);
        matmul(
            gb.as_mut(),
            Accum::Replace,
            psi.subrows(start, len),
            x.transpose(),
            1.0,
            Par::Seq,
        );
        for i in 0..len {
            let mut best = (f64::INFINITY, 0u32);
            for b in 0..n {
                let d = xn[b] - 2.0 * gb[(i, b)];
                if d < best.0 {
                    best = (d, b as u32);
                }
            }
            out[start + i] = best.1;
        }
        start += len;
    }
    out
}

fn validate(opts: &SpatialMapOptions) -> Result<()> {
    let bad = |name, reason| Err(CouplingError::InvalidOptions { name, reason });
    for (name, w) in [
        ("w_data", opts.w_data),
        ("alpha", opts.alpha),
        ("beta1", opts.beta1),
        ("beta2", opts.beta2),
        ("gamma", opts.gamma),
        ("gamma_rows", opts.gamma_rows),
    ] {
        if !(w >= 0.0 && w.is_finite()) {
            return bad(name, "weights must be finite and >= 0");
        }
    }
    if !(opts.distance_factor >= opts.support.candidate_factor && opts.distance_factor.is_finite())
    {
        return bad(
            "distance_factor",
            "must be finite and >= support.candidate_factor",
        );
    }
    if !(opts.kernel_radius_edges > 0.0 && opts.kernel_radius_edges.is_finite()) {
        return bad("kernel_radius_edges", "must be finite and > 0");
    }
    if !(opts.kernel_sigma_ratio > 0.0 && opts.kernel_sigma_ratio.is_finite()) {
        return bad("kernel_sigma_ratio", "must be finite and > 0");
    }
    if !(opts.matched_penalty >= 0.0 && opts.matched_penalty.is_finite()) {
        return bad("matched_penalty", "must be finite and >= 0");
    }
    if !(0.0..=1.0).contains(&opts.matched_coverage) {
        return bad("matched_coverage", "must be in [0, 1]");
    }
    if opts.row_stages == 0 || !(opts.row_growth > 0.0 && opts.row_growth.is_finite()) {
        return bad(
            "row_stages/row_growth",
            "need >= 1 stage and a finite growth > 0",
        );
    }
    if let Some(l) = opts.large_support
        && (l.max_iter == 0 || !(l.lipschitz_shrink > 0.0 && l.lipschitz_shrink <= 1.0))
    {
        return bad(
            "large_support",
            "needs max_iter >= 1 and lipschitz_shrink in (0, 1]",
        );
    }
    if !(opts.init.floor > 0.0 && opts.init.floor.is_finite()) {
        return bad("init.floor", "must be finite and > 0");
    }
    if !(opts.init.proximity_edges >= 0.0 && opts.init.proximity_edges.is_finite()) {
        return bad("init.proximity_edges", "must be finite and >= 0");
    }
    Ok(())
}

/// Everything the energy needs, built once: geometry of both unit-area shapes, the support and
/// the terms. Exposed so benches and tests can evaluate the energy without optimizing.
pub struct Problem {
    /// Source geometry (unit area).
    pub source: ShapeGeometry,
    /// Target geometry (unit area).
    pub target: ShapeGeometry,
    /// The support and U₀.
    pub support: Support,
    /// The pattern (shared with the terms and projections).
    pub pattern: Arc<SparsePattern>,
    /// The weighted energy.
    pub energy: Energy,
    /// Kernel σ (area-normalized units).
    pub kernel_sigma: f64,
    /// Kernel R.
    pub kernel_radius: f64,
    /// Segments (target variance's columns, source variance's rows) in the Euclidean moment
    /// form ([`VarianceTerm::n_moment_segments`]; 0 for a variance with weight 0).
    pub variance_moment_segments: [usize; 2],
    /// Seconds spent in geometry, support and terms.
    pub timings: StageTimings,
}

impl Problem {
    /// Normalizes both meshes, computes their local geodesic distances, builds the support from
    /// the initialization and the energy terms. See [`spatial_map`] for the inputs.
    ///
    /// # Errors
    /// As [`spatial_map`].
    pub fn new(
        src: &TriMesh,
        tgt: &TriMesh,
        init: &Initialization<'_>,
        opts: &SpatialMapOptions,
    ) -> Result<Self> {
        validate(opts)?;
        let (n, m) = (src.n_vertices(), tgt.n_vertices());
        let dims_ok = init.source_basis.nrows() == n
            && init.target_basis.nrows() == m
            && init.fmap.ncols() <= init.source_basis.ncols()
            && init.fmap.nrows() <= init.target_basis.ncols()
            && init.fmap.ncols() > 0
            && init.fmap.nrows() > 0
            && init.source_descriptors.nrows() == n
            && init.target_descriptors.nrows() == m
            && init.source_descriptors.ncols() == init.target_descriptors.ncols()
            && init.source_descriptors.ncols() > 0;
        if !dims_ok {
            return Err(CouplingError::InvalidInput {
                what: "initialization",
                reason: format!(
                    "n = {n}, m = {m}; Φ {}×{}, Ψ {}×{}, C {}×{}, F {}×{}, G {}×{}",
                    init.source_basis.nrows(),
                    init.source_basis.ncols(),
                    init.target_basis.nrows(),
                    init.target_basis.ncols(),
                    init.fmap.nrows(),
                    init.fmap.ncols(),
                    init.source_descriptors.nrows(),
                    init.source_descriptors.ncols(),
                    init.target_descriptors.nrows(),
                    init.target_descriptors.ncols()
                ),
            });
        }
        for (what, mat) in [
            ("source_basis", init.source_basis),
            ("target_basis", init.target_basis),
            ("fmap", init.fmap),
            ("source_descriptors", init.source_descriptors),
            ("target_descriptors", init.target_descriptors),
        ] {
            check_finite(what, mat)?;
        }
        let mut timings = StageTimings::default();
        let t = Instant::now();
        let (tgt_u, tgt_norm) = tgt.normalized().map_err(|source| CouplingError::Mesh {
            which: "target",
            source,
        })?;
        // partial matching (§4.1): the part keeps its area share of the whole (it is scaled by
        // the whole's factor, not to unit area), so the covered rows of U s_N are ≈ 1
        let partial = opts.constraints == Constraints::Partial;
        let src_u = if partial {
            let area = src.total_area();
            if area.is_nan() || area <= 0.0 {
                return Err(CouplingError::InvalidInput {
                    what: "source",
                    reason: "zero area".into(),
                });
            }
            let c = src.centroid();
            let inv = 1.0 / tgt_norm.scale;
            src.map_positions(|p| {
                [
                    (p[0] - c[0]) * inv,
                    (p[1] - c[1]) * inv,
                    (p[2] - c[2]) * inv,
                ]
            })
            .map_err(|source| CouplingError::Mesh {
                which: "source",
                source,
            })?
        } else {
            src.normalized()
                .map_err(|source| CouplingError::Mesh {
                    which: "source",
                    source,
                })?
                .0
        };
        let h_n = src_u.mean_edge_length();
        let h_m = tgt_u.mean_edge_length();
        let kernel_radius = opts.kernel_radius_edges * 0.5 * (h_n + h_m);
        let kernel_sigma = opts.kernel_sigma_ratio * kernel_radius;
        let rho = |h: f64| {
            (opts.distance_factor * opts.support.radius_edges * h).max(kernel_radius * 1.000001)
        };
        let cap = |n: usize| {
            if n > opts.cap_above {
                opts.max_ball_vertices
            } else {
                usize::MAX
            }
        };
        let source = ShapeGeometry::with_cap(src_u, rho(h_n), cap(n), "source")?;
        let target = ShapeGeometry::with_cap(tgt_u, rho(h_m), cap(m), "target")?;
        timings.geometry = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let ks = init.fmap.ncols();
        let kt = init.fmap.nrows();
        let mut psi_c = Mat::<f64>::zeros(m, ks);
        matmul(
            psi_c.as_mut(),
            Accum::Replace,
            init.target_basis.subcols(0, kt),
            init.fmap,
            1.0,
            Par::Seq,
        );
        let inverse = match init.inverse_map {
            Some(q) => q.to_vec(),
            None => spectral_inverse_map(
                init.source_basis.subcols(0, ks),
                init.target_basis.subcols(0, kt),
                init.fmap,
            ),
        };
        let support = build_support(
            &source,
            &target,
            init.source_basis.subcols(0, ks),
            psi_c.as_ref(),
            init.point_map,
            &inverse,
            &opts.support,
        )?;
        timings.support = t.elapsed().as_secs_f64();

        let t = Instant::now();
        let pattern = Arc::new(support.pattern.clone());
        let s_n = source.areas.clone();
        let s_m = target.areas.clone();
        let q = init.source_descriptors.ncols();
        // partial: both divided by the whole's column norms (equal values at corresponding
        // points stay equal); otherwise each shape's own
        let (f, g) = if partial {
            let norms = column_norms(init.target_descriptors, &s_m);
            (
                scaled_descriptors(init.source_descriptors, &norms),
                scaled_descriptors(init.target_descriptors, &norms),
            )
        } else {
            (
                normalized_descriptors(init.source_descriptors, &s_n),
                normalized_descriptors(init.target_descriptors, &s_m),
            )
        };
        let mut energy = Energy::new();
        energy.push(
            opts.w_data,
            Box::new(DataTerm::new(&pattern, &s_n, &s_m, &f, &g, q)?),
        );
        if opts.alpha > 0.0 {
            let k_n = GeodesicKernel::new(&source.distances, kernel_sigma, kernel_radius)?;
            let k_m = GeodesicKernel::new(&target.distances, kernel_sigma, kernel_radius)?;
            energy.push(
                opts.alpha,
                Box::new(DistortionTerm::new(
                    pattern.clone(),
                    s_n.clone(),
                    s_m.clone(),
                    k_n,
                    k_m,
                )?),
            );
        }
        // the two variances (eq. 18 on the target, eq. 19 on the source)
        let mut variance_moment_segments = [0usize; 2];
        for (i, (weight, side, geometry)) in [
            (opts.beta1, VarianceSide::Target, &target),
            (opts.beta2, VarianceSide::Source, &source),
        ]
        .into_iter()
        .enumerate()
        {
            if weight > 0.0 {
                let term = VarianceTerm::with_moments(
                    side,
                    &pattern,
                    &s_n,
                    &s_m,
                    &geometry.distances,
                    geometry.mesh.positions(),
                    opts.variance_exact_max,
                )?;
                variance_moment_segments[i] = term.n_moment_segments();
                energy.push(weight, Box::new(term));
            }
        }
        if opts.constraints == Constraints::Partial && opts.gamma > 0.0 {
            energy.push(
                opts.gamma,
                Box::new(HingeTerm::new(pattern.clone(), s_n.clone(), s_m.clone())?),
            );
        }
        timings.terms = t.elapsed().as_secs_f64();
        Ok(Self {
            source,
            target,
            support,
            pattern,
            energy,
            kernel_sigma,
            kernel_radius,
            variance_moment_segments,
            timings,
        })
    }

    /// The positive kernel of the initial point (see [`InitOptions`]), CSC order.
    pub fn initial_kernel(&self, init: &InitOptions) -> Vec<f64> {
        let p = &self.pattern;
        let w = init.proximity_edges * self.target.mean_edge;
        let mut k = vec![0.0; p.nnz()];
        for b in 0..p.ncols() {
            let r = p.col_range(b);
            let colmax = r
                .clone()
                .map(|q| self.support.u0[q])
                .fold(f64::NEG_INFINITY, f64::max);
            for q in r {
                let rel = if colmax > 0.0 {
                    (self.support.u0[q] / colmax).max(0.0)
                } else {
                    0.0
                };
                let prox = if w > 0.0 {
                    let d = self.support.dist_to_init[q];
                    (-d * d / (2.0 * w * w)).exp()
                } else {
                    1.0
                };
                // keep strictly positive even where the proximity factor underflows
                k[q] = ((init.floor + rel) * prox).max(1e-300);
            }
        }
        k
    }
}

/// Computes the spatial map (paper §4, eq. 20, or eq. 23, see [`Constraints`]) from `src` to
/// `tgt`: builds the support from the spectral initialization (§4.2), the energy
/// `w_data E_data + α E_dist + β₁ V_M + β₂ V_N (+ γ H)`, the initial point (U₀ on the support
/// made positive and Sinkhorn-scaled), minimizes with FISTA over the transport polytope (or the
/// multi-simplex), and extracts the vertex and sub-vertex maps. Both meshes are area-normalized
/// internally; every area-dependent output refers to the unit-area copies. `progress` is called
/// with every iteration's log line.
///
/// Cost: geometry O(n · ball_ρ log) per shape; one energy + gradient O(nnz × ball size);
/// memory O(nnz × support size) for the variance blocks; no dense m × n or n × n anywhere.
///
/// # Errors
/// [`CouplingError::InvalidInput`] (sizes, non-finite values, a point map out of range),
/// [`CouplingError::InvalidOptions`], [`CouplingError::Mesh`] (zero-area mesh),
/// [`CouplingError::Geodesics`], [`CouplingError::Projection`] (e.g. an infeasible support:
/// a target component that no image reaches), [`CouplingError::Optim`].
pub fn spatial_map(
    src: &TriMesh,
    tgt: &TriMesh,
    init: &Initialization<'_>,
    opts: &SpatialMapOptions,
    progress: Option<&mut dyn FnMut(&IterLog)>,
) -> Result<SpatialMap> {
    let t_total = Instant::now();
    let mut problem = Problem::new(src, tgt, init, opts)?;
    let mut timings = problem.timings;

    let t = Instant::now();
    let s_n = problem.source.areas.clone();
    let s_m = problem.target.areas.clone();
    let pattern = problem.pattern.clone();
    let kernel = problem.initial_kernel(&opts.init);
    let column_normalized = |mut x: Vec<f64>| {
        let rows = pattern.row_idx();
        for b in 0..pattern.ncols() {
            let r = pattern.col_range(b);
            let s: f64 = r.clone().map(|q| x[q] * s_m[rows[q] as usize]).sum();
            for q in r {
                x[q] /= s;
            }
        }
        x
    };
    let mut constraints = opts.constraints;
    let mut transport = None;
    let mut x0 = kernel.clone();
    if matches!(constraints, Constraints::Full | Constraints::Auto) {
        // any failure to find a feasible point on the support (empty row, unbalanced
        // component, Hall obstruction, no convergence) sends Auto to SoftRows
        let attempt =
            (|| -> std::result::Result<(TransportProjection, Vec<f64>), optim::ProjectionError> {
                let mut proj = TransportProjection::new(
                    pattern.clone(),
                    s_n.clone(),
                    s_m.clone(),
                    opts.transport,
                )?;
                let start = match sinkhorn_scale(&pattern, &s_n, &s_m, &kernel, &opts.init.sinkhorn)
                {
                    Ok(r) => r.values,
                    Err(optim::ProjectionError::NotConverged { .. }) => kernel.clone(),
                    Err(e) => return Err(e),
                };
                let mut x = vec![0.0; start.len()];
                proj.project(&start, &mut x)?;
                Ok((proj, x))
            })();
        match attempt {
            Ok((proj, x)) => {
                x0 = x;
                constraints = Constraints::Full;
                transport = Some(proj);
            }
            Err(e) if constraints == Constraints::Full => return Err(e.into()),
            Err(_) => constraints = Constraints::SoftRows,
        }
    }
    if constraints != Constraints::Full {
        x0 = column_normalized(kernel);
    }
    if constraints == Constraints::SoftRows && opts.gamma_rows > 0.0 {
        problem.energy.push(
            opts.gamma_rows,
            Box::new(HingeTerm::two_sided(
                pattern.clone(),
                s_n.clone(),
                s_m.clone(),
            )?),
        );
    }
    timings.init = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let stages = if constraints == Constraints::SoftRows && opts.gamma_rows > 0.0 {
        opts.row_stages
    } else {
        1
    };
    let mut progress = progress;
    let mut x = x0;
    let mut log: Vec<IterLog> = Vec::new();
    let mut initial_energy = None;
    let mut res = None;
    let mut violation = 0.0;
    let mut schedule = opts.fista;
    if let Some(l) = opts.large_support
        && pattern.nnz() > l.above_entries
    {
        schedule.max_iter = l.max_iter;
        schedule.lipschitz_shrink = l.lipschitz_shrink;
    }
    for stage in 0..stages {
        let mut fopts = schedule;
        if stages > 1 {
            fopts.max_iter =
                schedule.max_iter / stages + usize::from(stage < schedule.max_iter % stages);
            problem.energy.set_weight(
                "row_mass",
                opts.gamma_rows * opts.row_growth.powi(stage as i32),
            );
        }
        if stage > 0 && opts.row_multipliers {
            problem.energy.update_multipliers(&x);
        }
        let offset = log.last().map_or(0, |l| l.iter);
        let t_offset = log.last().map_or(0.0, |l| l.seconds);
        let mut shifted = |l: &IterLog| {
            if stage > 0 && l.iter == 0 {
                return; // the previous stage's last line
            }
            if let Some(cb) = progress.as_deref_mut() {
                let mut l = l.clone();
                l.iter += offset;
                l.seconds += t_offset;
                cb(&l);
            }
        };
        let (mut r, v) = match transport.as_mut() {
            Some(proj) => {
                let r = fista(&mut problem.energy, proj, &x, &fopts, Some(&mut shifted))?;
                let v = proj.violation(&r.x);
                (r, v)
            }
            None => {
                let mut proj = MultiSimplexProjection::new(pattern.clone(), s_m.clone())?;
                let r = fista(
                    &mut problem.energy,
                    &mut proj,
                    &x,
                    &fopts,
                    Some(&mut shifted),
                )?;
                let v = proj.violation(&r.x);
                (r, v)
            }
        };
        // stage 0 contributes its starting point; later stages start where the last ended
        for mut l in r.log.iter().skip(usize::from(stage > 0)).cloned() {
            l.iter += offset;
            l.seconds += t_offset;
            log.push(l);
        }
        x = std::mem::take(&mut r.x); // the next stage's start, and the result after the last
        violation = v;
        initial_energy.get_or_insert(r.initial_energy);
        res = Some(r);
    }
    let mut res = res.expect("at least one stage");
    res.x = x;
    res.initial_energy = initial_energy.expect("at least one stage");
    res.iterations = log.last().map_or(0, |l| l.iter);
    res.log = log;
    let row_residual = optim::transport_polytope_violation(&pattern, &s_n, &s_m, &res.x);
    timings.optimize = t.elapsed().as_secs_f64();

    let t = Instant::now();
    let vmap = vertex_map(&pattern, &res.x, &s_m);
    let rule = match opts.sub_vertex {
        SubVertexMethod::HeaviestFace => SubVertexRule::HeaviestFace,
        SubVertexMethod::ProjectedMean | SubVertexMethod::Spectral => {
            SubVertexRule::ProjectedMean {
                cluster_radius: problem.support.stats.radius_target,
            }
        }
    };
    let coupled = sub_vertex_map(
        &pattern,
        &res.x,
        &s_m,
        &problem.target.mesh,
        &problem.target.distances,
        rule,
    );
    // the spectral read-off is not measured on parts; where it cannot be made (a degenerate
    // basis), the coupling's own points are kept and the report says so
    let spectral =
        opts.sub_vertex == SubVertexMethod::Spectral && constraints != Constraints::Partial;
    let h_m = problem.target.mean_edge;
    // the read-off and the one-to-one rounding are independent: side by side when threads allow
    let read_off = || match spectral {
        true => match spectral_sub_vertex_map(
            init.source_basis,
            init.target_basis,
            init.fmap.ncols(),
            init.fmap.nrows(),
            &vmap,
            Some(&s_n),
            &problem.target.mesh,
            1,
        ) {
            Ok(points) => (points, SubVertexMethod::Spectral),
            Err(_) => (coupled.clone(), SubVertexMethod::ProjectedMean),
        },
        false if opts.sub_vertex == SubVertexMethod::Spectral => {
            (coupled.clone(), SubVertexMethod::ProjectedMean)
        }
        false => (coupled.clone(), opts.sub_vertex),
    };
    let one_to_one = || {
        assigned_vertex_map(
            &coupled,
            &problem.target.mesh,
            &problem.target.distances,
            opts.matched_penalty * h_m * h_m,
            opts.matched_coverage,
        )
    };
    let ((sub, readout), matched) = rayon::join(read_off, one_to_one);
    timings.extract = t.elapsed().as_secs_f64();
    timings.total = t_total.elapsed().as_secs_f64();
    let report = SpatialMapReport {
        support: problem.support.stats.clone(),
        initial_energy: res.initial_energy,
        energy: res.energy,
        iterations: res.iterations,
        fista_max_iter: schedule.max_iter,
        stop: res.stop,
        constraints,
        sub_vertex: readout,
        violation,
        transport_violation: row_residual,
        weights: problem
            .energy
            .weights()
            .into_iter()
            .map(|(k, w)| (k.to_string(), w))
            .collect(),
        kernel_sigma: problem.kernel_sigma,
        kernel_radius: problem.kernel_radius,
        distance_radius: problem.target.distances.radius(),
        capped_balls: [
            problem.source.distances.capped_rows(),
            problem.target.distances.capped_rows(),
        ],
        variance_moment_segments: problem.variance_moment_segments,
        log: res.log,
        matched_penalty: matched.penalty / (h_m * h_m),
        matched_coverage: matched.coverage,
        timings,
    };
    Ok(SpatialMap {
        pattern,
        coupling: res.x,
        target_areas: s_m,
        source_areas: s_n,
        vertex_map: vmap,
        matched_vertex_map: matched.map,
        sub_vertex_map: sub,
        report,
    })
}
