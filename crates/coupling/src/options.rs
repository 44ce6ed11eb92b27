//! The options and inputs of [`crate::spatial_map`]: the spectral [`Initialization`], the
//! constraint set, the sub-vertex read-off, FISTA's schedule on large supports and
//! [`SpatialMapOptions`] with its defaults (the paper's values where it gives them).

use faer::MatRef;
use optim::{FistaOptions, SinkhornOptions, TransportOptions};
use serde::{Deserialize, Serialize};

use crate::support::SupportOptions;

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
    /// [`CouplingError::Projection`](crate::CouplingError::Projection) if the support admits no such coupling.
    Full,
    /// Columns exact (`U ≥ 0, Uᵀ s_M = 1`, the multi-simplex) and rows as the penalty
    /// `gamma_rows Σ_a s_M[a] ((U s_N)_a − 1)²` (soft marginals): feasible on every support.
    /// Default (see [`SpatialMapOptions::constraints`] for the measurements).
    SoftRows,
    /// Partial matching (§4.1, eq. 23): the multi-simplex plus the squared hinge (weight γ).
    /// The source is the part: it is scaled by the **target's** normalization factor (not to
    /// unit area), so `Σ_b s_N[b] = A_N / A_M` and the rows of the covered region carry a mass
    /// `(U s_N)_a ≈ 1` (the inputs must be in the same units); the descriptors of both shapes
    /// are divided by the target's column norms. [`SpatialMap::row_masses`](crate::SpatialMap::row_masses) `≥ ½` is the
    /// covered region.
    Partial,
    /// [`Constraints::Full`] if the transport polytope on the support is non-empty (checked by
    /// projecting the initial point), else [`Constraints::SoftRows`].
    Auto,
}

/// Which sub-vertex extraction to use (see [`SubVertexRule`](crate::SubVertexRule)).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SubVertexMethod {
    /// [`SubVertexRule::HeaviestFace`](crate::SubVertexRule::HeaviestFace) (the paper's §5 approximation).
    HeaviestFace,
    /// [`SubVertexRule::ProjectedMean`](crate::SubVertexRule::ProjectedMean) with the support radius as cluster radius: the
    /// coupling's own read-off (§5).
    ProjectedMean,
    /// The spectral read-off of the spatial map's vertex map ([`spectral_sub_vertex_map`](crate::spectral_sub_vertex_map):
    /// the map's least-squares functional map in the initialization's bases, the size of
    /// [`Initialization::fmap`], and each source vertex's smoothed image projected onto the
    /// target triangles within one ring of its vertex). Default: on resampled TOSCA (sub-vertex
    /// truth) it lowers the per-pair median error on the pairs ZoomOut gets right from 0.93 to
    /// ≈ 0.85 of ZoomOut's, where the one of the coupling gives 0.93; on vertex-quantized truth
    /// (TOSCA_r) its points are ≈ 2 % farther from the truth's vertices than the coupling's
    /// (docs/RESULTS.md). The one-to-one vertex map is rounded from the
    /// [`SubVertexMethod::ProjectedMean`] points in every case. With [`Constraints::Partial`],
    /// and where the fit fails, the read-off is [`SubVertexMethod::ProjectedMean`]
    /// ([`SpatialMapReport::sub_vertex`](crate::SpatialMapReport::sub_vertex) says which was used).
    Spectral,
}

/// FISTA's schedule on large supports ([`SpatialMapOptions::large_support`]): on a support of
/// more than `above_entries` entries, `max_iter` and `lipschitz_shrink` replace those of
/// [`SpatialMapOptions::fista`](crate::SpatialMapOptions::fista) (everything else of it is kept).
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

/// Options of [`spatial_map`](crate::spatial_map). Every radius is relative to the mean edge length, so the cost per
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
    /// [`SpatialMapOptions::max_ball_vertices`](crate::SpatialMapOptions::max_ball_vertices) applies to shapes with more vertices than this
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
    /// see [`HingeTerm::two_sided`](crate::HingeTerm::two_sided)) so the rows approach `U s_N = 1` without a growing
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
    /// support. Which one ran is in [`SpatialMapReport::fista_max_iter`](crate::SpatialMapReport::fista_max_iter).
    pub large_support: Option<LargeSupportFista>,
    /// Transport projection options (default [`TransportOptions::default`]).
    pub transport: TransportOptions,
    /// Sub-vertex extraction (default [`SubVertexMethod::Spectral`]).
    pub sub_vertex: SubVertexMethod,
    /// Longest column (row) whose variance (eq. 18, 19) uses the local geodesic distances of
    /// every pair of its entries; longer ones, which occur where one shape is locally much
    /// finer than the other (pairs of different resolution, non-uniform meshes), use the
    /// Euclidean moment form, linear in their length ([`VarianceTerm::with_moments`](crate::VarianceTerm::with_moments)).
    /// Default `128`: above the longest column and row of the uniform 5k benchmark pair
    /// measured (61 and 75 on TOSCA_r cat0-cat2), whose energy is then the paper's.
    /// `usize::MAX` keeps the pair form everywhere: memory O(Σ nnz_seg²), which the CLI's
    /// memory estimate does not cover on pairs of different resolution.
    pub variance_exact_max: usize,
    /// Largest duplicate penalty of the one-to-one vertex map [`SpatialMap::matched_vertex_map`](crate::SpatialMap::matched_vertex_map)
    /// (see [`assigned_vertex_map`](crate::assigned_vertex_map)), in units of the target's squared mean edge length h²: a
    /// source vertex moves from its nearest target vertex to a free one when that costs less
    /// than the penalty in extra squared distance from its sub-vertex image. The penalty is
    /// raised until [`SpatialMapOptions::matched_coverage`](crate::SpatialMapOptions::matched_coverage) is reached or it hits this cap.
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
