//! # pipeline — every matching method on one prepared pair, sharing what they share
//!
//! The orchestration above [`fmap`] (spectral functional maps) and [`coupling`] (the spatial
//! map, this project's paper), which do not know each other. The CLI (`spatialmaps match`,
//! `spatialmaps demo`) and the benchmarks (`cargo xtask bench-*`) run their methods through
//! this crate:
//!
//! * [`Method`]: FM, FM+ICP, IDPC, CPD, ZoomOut (paper §5 "Comparisons") and the spatial map
//!   (§4–§5, started from ZoomOut), with the names the command line and the benchmark tables use.
//! * [`run_methods`]: a list of methods on one prepared pair. The sparse matches are computed
//!   once, every functional-map solve once ([`fmap::Method::initial_solve`]: IDPC, FM+ICP and
//!   CPD all start from the same `k = 75` map), ZoomOut once for `zoomout` and `spatial`.
//!   The maps are exactly those of one [`fmap::match_prepared`] call per method, but for
//!   ZoomOut on a pair where the adaptive reverse search ([`Options::reverse_search`]) runs:
//!   there those of `match_prepared` with the search's reverse stage on.
//! * [`run_method`]: one method, with an optional progress callback for the spatial map's
//!   optimization.
//! * [`spatial_from`]: the spatial map initialized from a spectral run (the
//!   [`coupling::Initialization`] built from its functional and point maps): ZoomOut by
//!   default ([`Options::spatial_init`]), any other method, or a vertex map from elsewhere
//!   ([`run_from_point_map`]).
//! * [`PreparedPair`]: both shapes area-normalized with eigenbases and WKS descriptors.
//!
//! ```
//! use pipeline::{Method, Options, PreparedPair, run_methods};
//!
//! let (src, tgt, _truth) = meshio::primitives::demo_pair(3); // 642 vertices each
//! let mut opts = Options::default();
//! opts.fmap.n_eigen = 40;
//! opts.fmap.k = 20;
//! opts.fmap.k_zoomout_start = 10;
//! opts.fmap.zoomout.k_final = 30;
//! let pair = PreparedPair::new(&src, &tgt, &opts.fmap).unwrap();
//! let methods = [Method::Idpc, Method::Cpd, Method::Spatial];
//! let runs = run_methods(&pair.source, &pair.target, &methods, &opts);
//! for (method, run) in &runs {
//!     let run = run.as_ref().unwrap();
//!     assert_eq!(run.method, *method);
//!     assert_eq!(run.vertex_map.len(), src.n_vertices());
//!     assert_eq!(run.points.len(), src.n_vertices());
//! }
//! // IDPC and CPD started from the same solve; the spatial map is a near-exact coupling
//! let (_, idpc) = &runs[0];
//! let (_, cpd) = &runs[1];
//! assert_eq!(idpc.as_ref().unwrap().solve.iterations, cpd.as_ref().unwrap().solve.iterations);
//! let spatial = runs[2].1.as_ref().unwrap().spatial.as_ref().unwrap();
//! assert!(spatial.report.violation < 1e-6);
//! ```
//!
//! Conventions: as [`fmap`] — maps go SOURCE → TARGET (`vertex_map[i]` is the target vertex of
//! source vertex `i`, 0-based), everything is computed on the area-normalized meshes of the
//! [`fmap::PreparedShape`]s. Deterministic: the methods run one after the other, each stage as
//! deterministic as the crate that owns it.

mod input;
mod input_ids;
mod options;
pub mod partial;
mod shared;

pub use input::{InputError, InputIds, InputSummary, MatchInput};
pub use input_ids::{kept_ids, kept_vertex_of_original};
pub use options::{Method, Options, ReportParameters, ReverseRule, SpatialInit};
use shared::Shared;
pub use shared::continue_zoomout;

use std::sync::Arc;
use std::time::Instant;

use coupling::{CouplingError, SpatialMap, SpatialMapOptions};
use fmap::{FmapError, FunctionalMap, PipelineOptions, PreparedShape, SolveStats};
use meshio::{SurfacePoint, TriMesh};

/// Failure of one method (or of preparing the pair). Cheap to clone: methods that share a
/// failed stage share its error.
#[derive(Clone, Debug, thiserror::Error)]
pub enum PipelineError {
    /// Preparing the source shape failed (normalization, eigenbasis, descriptors).
    #[error("source: {0}")]
    Source(#[source] Arc<FmapError>),
    /// Preparing the target shape failed.
    #[error("target: {0}")]
    Target(#[source] Arc<FmapError>),
    /// A spectral stage failed (sparse matches, functional-map solve, point map, refinement).
    #[error(transparent)]
    Fmap(Arc<FmapError>),
    /// The spectral map the spatial map starts from ([`Options::spatial_init`]) could not be
    /// computed.
    #[error("initialization of the spatial map: {0}")]
    Initialization(Arc<FmapError>),
    /// The spatial map failed.
    #[error(transparent)]
    Coupling(Arc<CouplingError>),
}

impl From<FmapError> for PipelineError {
    fn from(e: FmapError) -> Self {
        PipelineError::Fmap(Arc::new(e))
    }
}

impl From<CouplingError> for PipelineError {
    fn from(e: CouplingError) -> Self {
        PipelineError::Coupling(Arc::new(e))
    }
}

/// `Result` with [`PipelineError`].
pub type Result<T, E = PipelineError> = std::result::Result<T, E>;

/// Both shapes of a pair prepared for matching ([`PreparedShape::new`]).
#[derive(Clone, Debug)]
pub struct PreparedPair {
    /// The prepared source.
    pub source: PreparedShape,
    /// The prepared target.
    pub target: PreparedShape,
    /// Wall-clock seconds of normalization + eigenbases, both shapes (see [`PreparedPair::new`]).
    pub eigen_seconds: f64,
    /// Wall-clock seconds of the descriptors, both shapes.
    pub descriptor_seconds: f64,
}

impl PreparedPair {
    /// Normalizes both meshes, computes `opts.n_eigen` eigenpairs and the WKS descriptors of
    /// each. Cost: two sparse eigensolves (the bulk of a run's time for the spectral methods),
    /// run side by side when the thread pool has two threads or more (each eigensolve is
    /// sequential and independent of the other, so the result is the same for any thread
    /// count). `eigen_seconds` and `descriptor_seconds` split the wall clock of the two
    /// preparations in proportion to the two shapes' summed stage times.
    ///
    /// # Errors
    /// [`PipelineError::Source`] / [`PipelineError::Target`] with the shape's failure (zero
    /// area, eigensolver, descriptors).
    pub fn new(src: &TriMesh, tgt: &TriMesh, opts: &PipelineOptions) -> Result<PreparedPair> {
        let t = std::time::Instant::now();
        let (s, g) = rayon::join(
            || PreparedShape::new(src, opts),
            || PreparedShape::new(tgt, opts),
        );
        let wall = t.elapsed().as_secs_f64();
        let (source, e1, d1) = s.map_err(|e| PipelineError::Source(Arc::new(e)))?;
        let (target, e2, d2) = g.map_err(|e| PipelineError::Target(Arc::new(e)))?;
        let (e, d) = (e1 + e2, d1 + d2);
        let eigen_share = if e + d > 0.0 { e / (e + d) } else { 1.0 };
        Ok(PreparedPair {
            source,
            target,
            eigen_seconds: wall * eigen_share,
            descriptor_seconds: wall * (1.0 - eigen_share),
        })
    }
}

/// One method's output on a pair.
#[derive(Clone, Debug)]
pub struct MethodRun {
    /// The method.
    pub method: Method,
    /// Vertex map: `vertex_map[i]` is the target vertex of source vertex `i`.
    pub vertex_map: Vec<u32>,
    /// Predicted target point of every source vertex: the vertices of `vertex_map` for the
    /// spectral methods, the sub-vertex map ([`SpatialMap::sub_vertex_map`]) for the spatial map.
    pub points: Vec<SurfacePoint>,
    /// The method's functional map (source → target); for [`Method::Spatial`], the ZoomOut map
    /// it was initialized from.
    pub fmap: FunctionalMap,
    /// The spatial map (coupling, maps, optimization report) for [`Method::Spatial`].
    pub spatial: Option<SpatialMap>,
    /// Sparse matches used as landmarks (empty when none).
    pub matches: Vec<(u32, u32)>,
    /// Convergence of the initial functional-map solve.
    pub solve: SolveStats,
    /// The robust initialization search ZoomOut started from ([`fmap::search`]; ZoomOut and
    /// the spatial map, when [`PipelineOptions::search`] is on and no landmarks are given).
    pub init_search: Option<fmap::search::SearchReport>,
    /// Seconds per spectral stage (for [`Method::Spatial`], those of its ZoomOut). Shared stages
    /// (matches, a solve several methods start from) are counted in full in every method that
    /// uses them. `eigen` and `descriptors` are zero (see [`PreparedPair`]).
    pub timings: fmap::Timings,
    /// Seconds of the spatial-map stage ([`Method::Spatial`] only).
    pub spatial_seconds: Option<f64>,
    /// Seconds spent on the method outside the timed stages (bookkeeping, copies).
    pub other_seconds: f64,
    /// How the spatial start chose its descriptor guide, when it chose pair by pair
    /// ([`Options::spatial_zoomout_guide_max_disagreement`]); `None` otherwise.
    pub descriptor_guide: Option<GuideChoice>,
    /// How the adaptive reverse search decided on this run's ZoomOut ([`Options::reverse_search`]),
    /// when its rule was checked (ZoomOut from the initialization search, the search's own
    /// reverse stage off); `None` otherwise.
    pub reverse_search: Option<ReverseChoice>,
}

/// The adaptive reverse search's decision on one ZoomOut run ([`Options::reverse_search`]), as
/// `report.json` lists it under `"reverse_search"`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct ReverseChoice {
    /// The rule applied.
    pub rule: ReverseRule,
    /// The forward search's margin (`None`: every candidate reached the same map).
    pub margin: Option<f64>,
    /// [`fmap::descriptor_disagreement`] of the ZoomOut map of the forward search's choice;
    /// `None` when the margin alone ruled the reverse search out (NaN, `null` in JSON, when
    /// it cannot be measured: then it does not run).
    pub disagreement: Option<f64>,
    /// Whether the reverse search ran.
    pub ran: bool,
    /// Whether it changed the search's winning candidate (ZoomOut then runs again from the
    /// new one; its map usually differs).
    pub changed: bool,
    /// Why the reverse search failed, when it did (the forward choice then stays).
    pub error: Option<String>,
}

/// The spatial start's choice of its continuation's descriptor guide on one pair
/// ([`Options::spatial_zoomout_guide_max_disagreement`]), as `report.json` lists it under
/// `"descriptor_guide"`.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct GuideChoice {
    /// [`fmap::descriptor_disagreement`] of the ZoomOut map the continuation starts from
    /// (dimensionless; ≈ 0: the descriptors agree along the map, ≈ 1: no better than chance;
    /// NaN, `null` in JSON, when it cannot be measured — descriptors that do not vary — and
    /// the continuation then runs unguided).
    pub disagreement: f64,
    /// The threshold it was compared with.
    pub max_disagreement: f64,
    /// The weight the continuation used: [`Options::spatial_zoomout_descriptors`] when the
    /// disagreement is at most the threshold, else 0 (unguided).
    pub weight: f64,
}

impl MethodRun {
    /// Total seconds of the method: every stage (shared ones included) except the eigenbases and
    /// descriptors of the pair.
    pub fn seconds(&self) -> f64 {
        self.timings.total() + self.spatial_seconds.unwrap_or(0.0) + self.other_seconds
    }
}

/// A progress callback of the spatial map's optimization (one call per FISTA iteration).
pub type Progress<'a> = &'a mut dyn FnMut(&optim::IterLog);

/// The spatial map initialized from a spectral run (paper §4.2: the support, the initial point
/// and the data term come from the run's functional map `C` and point map; the descriptors are
/// the shapes' WKS). `init` may be any [`MethodRun`] with a functional map of size at most the
/// bases — ZoomOut ([`Method::Spatial`]'s default), IDPC, FM, FM+ICP, CPD, or a map from
/// elsewhere ([`run_from_point_map`]).
///
/// Returns the [`Method::Spatial`] run: `vertex_map` and `points` are the spatial map's vertex
/// and sub-vertex maps, `fmap`, `matches`, `solve` and `timings` those of `init`. Cost: that
/// of [`coupling::spatial_map`]; above [`fmap::ZoomOutOptions::sampled_above`] vertices (from
/// `fmap_opts`) the inverse map of the support is searched locally
/// ([`fmap::inverse_point_map_sampled`], linear in the vertex count), below exactly.
///
/// # Errors
/// [`PipelineError::Initialization`] when the sampled inverse map fails;
/// [`PipelineError::Coupling`] when the spatial map fails (inconsistent sizes, infeasible
/// support, optimizer failure).
pub fn spatial_from(
    src: &PreparedShape,
    tgt: &PreparedShape,
    init: &MethodRun,
    fmap_opts: &PipelineOptions,
    opts: &SpatialMapOptions,
    progress: Option<Progress<'_>>,
) -> Result<MethodRun> {
    let t0 = Instant::now();
    // above the sampling threshold the inverse map is searched locally around a sampled one
    // (linear in the vertex count) instead of all-against-all
    let zo = &fmap_opts.zoomout;
    let inverse = if fmap::uses_sampled_zoomout(src.basis.n(), tgt.basis.n(), zo) {
        Some(
            fmap::inverse_point_map_sampled(
                init.fmap.c.as_ref(),
                (&src.mesh, &src.basis),
                (&tgt.mesh, &tgt.basis),
                zo.n_samples,
                zo.local_cells,
            )
            .map_err(|e| PipelineError::Initialization(Arc::new(e)))?,
        )
    } else {
        None
    };
    let initialization = coupling::Initialization {
        source_basis: src.basis.vectors.as_ref(),
        target_basis: tgt.basis.vectors.as_ref(),
        fmap: init.fmap.c.as_ref(),
        point_map: &init.vertex_map,
        inverse_map: inverse.as_deref(),
        source_descriptors: src.descriptors.as_ref(),
        target_descriptors: tgt.descriptors.as_ref(),
    };
    let sm = coupling::spatial_map(&src.mesh, &tgt.mesh, &initialization, opts, progress)?;
    let run = MethodRun {
        method: Method::Spatial,
        vertex_map: sm.vertex_map.clone(),
        points: sm.sub_vertex_map.clone(),
        fmap: init.fmap.clone(),
        spatial: Some(sm),
        matches: init.matches.clone(),
        solve: init.solve.clone(),
        init_search: init.init_search.clone(),
        timings: init.timings.clone(),
        spatial_seconds: Some(t0.elapsed().as_secs_f64()),
        other_seconds: init.other_seconds,
        descriptor_guide: init.descriptor_guide.clone(),
        reverse_search: init.reverse_search.clone(),
    };
    Ok(run)
}

/// A vertex map from elsewhere (a learned method, another tool) as a run the spatial map can
/// start from ([`spatial_from`]): its functional map is the `k × k` projection of the map
/// ([`fmap::fmap_from_point_map`], `k` = `opts.fmap.zoomout.k_final` clamped to the bases),
/// `method` is [`Method::ZoomOut`] only as a placeholder of the run's kind — the run is the
/// given map, unrefined — and its timings are those of the projection. O(n_src · k²).
///
/// # Errors
/// [`PipelineError::Fmap`] with [`FmapError::InvalidArgument`] for a map of the wrong length or
/// with a target vertex out of range.
pub fn run_from_point_map(
    src: &PreparedShape,
    tgt: &PreparedShape,
    map: Vec<u32>,
    opts: &Options,
) -> Result<MethodRun> {
    let t0 = Instant::now();
    let k = opts
        .fmap
        .zoomout
        .k_final
        .min(src.basis.k())
        .min(tgt.basis.k());
    let fm = fmap::fmap_from_point_map(&map, &src.basis, &tgt.basis, k, k)?;
    let points = map.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
    Ok(MethodRun {
        method: Method::ZoomOut,
        vertex_map: map,
        points,
        fmap: fm,
        spatial: None,
        matches: Vec::new(),
        solve: SolveStats::default(),
        init_search: None,
        timings: fmap::Timings {
            p2p: t0.elapsed().as_secs_f64(),
            ..Default::default()
        },
        spatial_seconds: None,
        other_seconds: 0.0,
        descriptor_guide: None,
        reverse_search: None,
    })
}

/// How well the pair's WKS descriptors agree under the vertex map `map` (source vertex → target
/// vertex): [`fmap::descriptor_disagreement`] with the shapes' descriptors and lumped masses
/// (≈ 0: they agree along the map; ≈ 1: no better than chance). `report.json` lists it for
/// the method's vertex map as `"descriptor_disagreement"`; the spatial start's adaptive guide
/// ([`Options::spatial_zoomout_guide_max_disagreement`]) reads it off ZoomOut's map.
/// O((n + m) q).
///
/// # Errors
/// [`PipelineError::Fmap`] when `map` does not fit the shapes or the descriptors do not vary.
pub fn descriptor_disagreement(
    src: &PreparedShape,
    tgt: &PreparedShape,
    map: &[u32],
) -> Result<f64> {
    Ok(fmap::descriptor_disagreement(
        src.descriptors.as_ref(),
        &src.basis.mass,
        tgt.descriptors.as_ref(),
        &tgt.basis.mass,
        map,
    )?)
}

/// The run [`Method::Spatial`] starts from on a prepared pair: the spectral method of
/// [`Options::spatial_init`], continued to [`Options::spatial_zoomout_k`] when it is ZoomOut
/// ([`continue_zoomout`]). [`run_method`] with [`Method::Spatial`] is [`spatial_from`] on it;
/// a caller that wants the two stages apart (a progress display, another start) calls this.
///
/// # Errors
/// [`PipelineError::Initialization`] when the start fails.
pub fn spatial_start(
    src: &PreparedShape,
    tgt: &PreparedShape,
    opts: &Options,
) -> Result<MethodRun> {
    Shared::new(src, tgt, opts).spatial_start()
}

/// Runs `methods` (in order, repeats allowed) on one prepared pair, computing every shared stage
/// once: the sparse matches ([`fmap::sparse_matches`]), each initial functional-map solve
/// ([`fmap::initial_fmap`]; IDPC, FM+ICP and CPD share one), and ZoomOut (for `zoomout` and
/// `spatial`). Each method's maps are exactly those of [`fmap::match_prepared`] (and, for the
/// spatial map, of [`coupling::spatial_map`] from that ZoomOut), with the search's reverse
/// stage on where the adaptive reverse search ([`Options::reverse_search`]) runs.
///
/// Returns one entry per requested method; failures are per method (a failed shared stage
/// fails every method that needs it, with the same error; the spatial map reports a ZoomOut
/// failure as [`PipelineError::Initialization`]). Cost: the sum of the distinct stages.
pub fn run_methods(
    src: &PreparedShape,
    tgt: &PreparedShape,
    methods: &[Method],
    opts: &Options,
) -> Vec<(Method, Result<MethodRun>)> {
    let mut shared = Shared::new(src, tgt, opts);
    shared.zoomout_wanted = methods.contains(&Method::ZoomOut);
    let mut spatial: Option<Result<MethodRun>> = None;
    methods
        .iter()
        .map(|&m| {
            let r = if m == Method::Spatial {
                spatial.get_or_insert_with(|| shared.run(m, None)).clone()
            } else {
                shared.run(m, None)
            };
            (m, r)
        })
        .collect()
}

/// Runs one method on a prepared pair (as [`run_methods`] with one method), calling `progress`
/// at every iteration of the spatial map's optimization.
///
/// # Errors
/// As the method's stages (see [`PipelineError`]).
pub fn run_method(
    src: &PreparedShape,
    tgt: &PreparedShape,
    method: Method,
    opts: &Options,
    progress: Option<Progress<'_>>,
) -> Result<MethodRun> {
    let mut shared = Shared::new(src, tgt, opts);
    shared.run(method, progress)
}

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
