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
//!   The maps are exactly those of one [`fmap::match_prepared`] call per method.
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

pub mod partial;

use std::sync::Arc;
use std::time::Instant;

use coupling::{CouplingError, SpatialMap, SpatialMapOptions};
use fmap::{FmapError, FunctionalMap, InitialSolve, PipelineOptions, PreparedShape, SolveStats};
use meshio::{SurfacePoint, TriMesh};
use serde::{Deserialize, Serialize};

/// A matching method: one of the spectral methods of [`fmap`], or the spatial map.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum Method {
    /// Classical functional map, nearest-neighbour point map ([`fmap::Method::Fm`]).
    Fm,
    /// ICP refinement of the IDPC map ([`fmap::Method::FmIcp`]).
    FmIcp,
    /// Descriptor commutativity with orientation, nearest-neighbour point map
    /// ([`fmap::Method::Idpc`]).
    Idpc,
    /// Coherent point drift refinement of the IDPC map ([`fmap::Method::Cpd`]).
    Cpd,
    /// ZoomOut from a `k_zoomout_start` map ([`fmap::Method::ZoomOut`]).
    ZoomOut,
    /// The spatial map ([`coupling::spatial_map`]) initialized from ZoomOut: a sparse coupling,
    /// its vertex map and its sub-vertex map.
    Spatial,
}

impl Method {
    /// Every method, in table order.
    pub const ALL: [Method; 6] = [
        Method::Fm,
        Method::FmIcp,
        Method::Idpc,
        Method::Cpd,
        Method::ZoomOut,
        Method::Spatial,
    ];

    /// Lower-case name (`fm`, `fm_icp`, `idpc`, `cpd`, `zoomout`, `spatial`): the report and
    /// benchmark name, equal to [`fmap::Method::name`] for the spectral methods.
    pub fn name(&self) -> &'static str {
        match self {
            Method::Spatial => "spatial",
            m => m.spectral().name(),
        }
    }

    /// Parses [`Method::name`], and the command-line spelling with `-` for `_` (`fm-icp`).
    pub fn from_name(s: &str) -> Option<Method> {
        let s = s.replace('-', "_");
        Method::ALL.into_iter().find(|m| m.name() == s)
    }

    /// The spectral method whose maps this method is, or starts from: itself, or
    /// [`fmap::Method::ZoomOut`] for [`Method::Spatial`].
    pub fn spectral(&self) -> fmap::Method {
        match self {
            Method::Fm => fmap::Method::Fm,
            Method::FmIcp => fmap::Method::FmIcp,
            Method::Idpc => fmap::Method::Idpc,
            Method::Cpd => fmap::Method::Cpd,
            Method::ZoomOut | Method::Spatial => fmap::Method::ZoomOut,
        }
    }

    /// The method of that spectral method (the inverse of [`Method::spectral`] on the
    /// spectral methods).
    pub fn from_spectral(m: fmap::Method) -> Method {
        match m {
            fmap::Method::Fm => Method::Fm,
            fmap::Method::FmIcp => Method::FmIcp,
            fmap::Method::Idpc => Method::Idpc,
            fmap::Method::Cpd => Method::Cpd,
            fmap::Method::ZoomOut => Method::ZoomOut,
        }
    }
}

/// Options of every stage.
#[derive(Clone, Debug)]
pub struct Options {
    /// Eigenbases, descriptors, sparse matches, functional maps and refinements (default
    /// [`PipelineOptions::default`]: 128 eigenpairs, k = 75, ZoomOut 20 → 100).
    pub fmap: PipelineOptions,
    /// The spatial map (default [`SpatialMapOptions::default`], the full coupling constraints).
    pub spatial: SpatialMapOptions,
    /// The spectral method whose run initializes [`Method::Spatial`] (default
    /// [`fmap::Method::ZoomOut`]; the paper's own setting starts from a plain spectral map such
    /// as [`fmap::Method::Idpc`]).
    pub spatial_init: SpatialInit,
    /// When the spatial map starts from ZoomOut, ZoomOut is first continued from its own
    /// `k_final` to this size ([`continue_zoomout`], in steps of
    /// [`Options::spatial_zoomout_step`]; clamped to the bases, so it
    /// needs that many eigenpairs: [`Options::n_eigen_for`]). Default 150: on every TOSCA_r
    /// test pair and resampled TOSCA pair the larger ZoomOut is the most accurate start
    /// measured (docs/RESULTS.md), while the `zoomout` method itself keeps its 100 and its
    /// time. `0`: no continuation.
    pub spatial_zoomout_k: usize,
    /// The size step of that continuation above ZoomOut's own `k_final` (`None`: ZoomOut's
    /// step, [`fmap::ZoomOutOptions::step`]). A coarser step reaches a larger size for the
    /// same number of point-map searches. The size reached is `k_final` plus a whole number of
    /// steps, at most [`Options::spatial_zoomout_k`]. With a step other than ZoomOut's,
    /// ZoomOut always runs to its `k_final` first and is continued from there (on the
    /// sub-sampled path the samples are then drawn twice). `Some(0)` makes the spatial map
    /// fail with [`PipelineError::Initialization`].
    pub spatial_zoomout_step: Option<usize>,
    /// Whether that continuation is bijective (default `true`): its iterations also fit the
    /// inverse point map ([`fmap::ZoomOutOptions::bijective_from`] lowered to the size the
    /// continuation starts at, the size ZoomOut reaches at its `k_final`), the `zoomout`
    /// method itself staying pyFM's. Measured (docs/RESULTS.md, "The continuation made
    /// bijective"): on every pair of the four 3k–5k benchmark sets (exact ZoomOut) the spatial
    /// map's mean error falls on each; on the nine TOSCA full-resolution pairs (4k–52k, eight
    /// of them on the sub-sampled path) the mean is unchanged, pairs moving by up to ±6 %. The
    /// continued steps search twice the point maps.
    pub spatial_zoomout_bijective: bool,
    /// The weight of the WKS descriptors in the point maps of that continuation (default 1;
    /// `0`: the embedding only): [`fmap::ZoomOutOptions::descriptor_guide`] from the size the
    /// continuation starts at, the descriptor block weighing (in mean squared norm) this
    /// squared times the final embedding ([`fmap::DescriptorGuide`]), on the exact and the
    /// sub-sampled path alike. A negative or non-finite weight makes the spatial map fail with
    /// [`PipelineError::Initialization`]. Measured: docs/RESULTS.md, "Descriptors in the
    /// continuation".
    pub spatial_zoomout_descriptors: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            fmap: PipelineOptions::default(),
            spatial: SpatialMapOptions::default(),
            spatial_init: SpatialInit::default(),
            spatial_zoomout_k: 150,
            spatial_zoomout_step: None,
            spatial_zoomout_bijective: true,
            spatial_zoomout_descriptors: 1.0,
        }
    }
}

impl Options {
    /// The step of the spatial start's continuation: [`Options::spatial_zoomout_step`], else
    /// ZoomOut's own.
    fn continuation_step(&self) -> usize {
        self.spatial_zoomout_step.unwrap_or(self.fmap.zoomout.step)
    }

    /// The spectral options with which the spatial start continues the ZoomOut run `run`
    /// ([`continue_zoomout`]): ZoomOut's step replaced by the continuation's
    /// ([`Options::spatial_zoomout_step`]), [`fmap::ZoomOutOptions::bijective_from`] by the
    /// continuation's (the run's size when [`Options::spatial_zoomout_bijective`] is set, or
    /// the options' own threshold if that is lower) and
    /// [`fmap::ZoomOutOptions::descriptor_guide`] by the continuation's (from the run's size,
    /// [`Options::spatial_zoomout_descriptors`]; the options' own when that is 0).
    /// `continue_zoomout(src, tgt, &run, k,
    /// &opts.continuation_options(&run))` is the start [`spatial_start`] returns. O(1) besides
    /// the clone.
    pub fn continuation_options(&self, run: &MethodRun) -> PipelineOptions {
        let mut o = self.fmap.clone();
        o.zoomout.step = self.continuation_step();
        self.set_continuation_thresholds(
            &mut o.zoomout,
            run.fmap.k_source().max(run.fmap.k_target()),
        );
        o
    }

    /// Sets `zo`'s bijective threshold and descriptor guide to the spatial start's, for a
    /// continuation that starts at size `from`: the one place both the continued run
    /// ([`Options::continuation_options`]) and the start run to its size at once take them
    /// from.
    fn set_continuation_thresholds(&self, zo: &mut fmap::ZoomOutOptions, from: usize) {
        zo.bijective_from = self.continuation_bijective_from(from);
        zo.descriptor_guide = self.continuation_guide(from);
    }

    /// [`fmap::ZoomOutOptions::descriptor_guide`] of the spatial start's ZoomOut, whose
    /// continuation starts at `from`: guided from `from` with
    /// [`Options::spatial_zoomout_descriptors`], or the options' own guide when that is 0.
    fn continuation_guide(&self, from: usize) -> Option<fmap::DescriptorGuide> {
        // a negative or NaN weight is passed on, for ZoomOut to refuse
        if self.spatial_zoomout_descriptors != 0.0 {
            Some(fmap::DescriptorGuide {
                from,
                weight: self.spatial_zoomout_descriptors,
            })
        } else {
            self.fmap.zoomout.descriptor_guide
        }
    }

    /// [`fmap::ZoomOutOptions::bijective_from`] of the spatial start's ZoomOut, whose
    /// continuation starts at `from`: the options' own, lowered to `from` when
    /// [`Options::spatial_zoomout_bijective`] is set.
    fn continuation_bijective_from(&self, from: usize) -> Option<usize> {
        let own = self.fmap.zoomout.bijective_from;
        if self.spatial_zoomout_bijective {
            Some(own.map_or(from, |b| b.min(from)))
        } else {
            own
        }
    }

    /// Keeps `fmap.n_eigen` as given (a user's explicit choice): caps
    /// [`Options::spatial_zoomout_k`] at it, so [`Options::n_eigen_for`] does not raise it and
    /// the spatial map's ZoomOut start is continued at most that far. O(1).
    pub fn keep_n_eigen(&mut self) {
        self.spatial_zoomout_k = self.spatial_zoomout_k.min(self.fmap.n_eigen);
    }

    /// Eigenpairs to compute for a pair on which `methods` run: `fmap.n_eigen`, raised to
    /// [`Options::spatial_zoomout_k`] when the spatial map runs from ZoomOut and both meshes
    /// have more than that many vertices (`min_vertices`: the smaller count; on smaller
    /// meshes the continuation is clamped to the bases instead). The extra eigenpairs leave the
    /// other methods' maps as they are (the WKS descriptors read only their first `max_pairs`
    /// eigenpairs, every other stage its own `k`). O(1).
    pub fn n_eigen_for(&self, methods: &[Method], min_vertices: usize) -> usize {
        let raised = self.fmap.n_eigen.max(self.spatial_zoomout_k);
        if methods.contains(&Method::Spatial)
            && self.spatial_init.0 == fmap::Method::ZoomOut
            && raised < min_vertices
        {
            raised
        } else {
            self.fmap.n_eigen
        }
    }

    /// These options with `fmap.n_eigen` set to [`Options::n_eigen_for`]: what to prepare a
    /// pair with ([`PreparedPair::new`]) when `methods` run on it.
    pub fn for_methods(&self, methods: &[Method], min_vertices: usize) -> Options {
        let mut o = self.clone();
        o.fmap.n_eigen = self.n_eigen_for(methods, min_vertices);
        o
    }
}

/// ZoomOut continued from a finished ZoomOut run `run` to size `k_final` (clamped to the
/// bases; the step, the sub-sampling rule, the bijective threshold and the descriptor guide of
/// `fmap_opts.zoomout`, the guide with the shapes' WKS descriptors: the spatial map's start
/// passes [`Options::continuation_options`], which makes it bijective and guided by default). With the run's own step
/// this is the same iteration, so the result is that of a ZoomOut to `k_final` from the
/// start; another step continues it in that step. `run` is returned unchanged
/// when its map is already that large. Its `timings.refine` and the `fmap`, `vertex_map` and
/// `points` are updated. Cost: the ZoomOut steps above the run's size, O(n m k) each.
///
/// # Errors
/// [`PipelineError::Fmap`] when ZoomOut fails.
pub fn continue_zoomout(
    src: &PreparedShape,
    tgt: &PreparedShape,
    run: &MethodRun,
    k_final: usize,
    fmap_opts: &PipelineOptions,
) -> Result<MethodRun> {
    let k = k_final.min(src.basis.k()).min(tgt.basis.k());
    if k <= run.fmap.k_source().max(run.fmap.k_target()) {
        return Ok(run.clone());
    }
    let t = Instant::now();
    let zo = fmap::ZoomOutOptions {
        k_final: k,
        ..fmap_opts.zoomout.clone()
    };
    let (fm, map) = fmap::zoomout_auto_with_descriptors(
        &run.fmap,
        (&src.mesh, &src.basis),
        (&tgt.mesh, &tgt.basis),
        Some((src.descriptors.as_ref(), tgt.descriptors.as_ref())),
        &zo,
    )?;
    let mut out = run.clone();
    out.timings.refine += t.elapsed().as_secs_f64();
    out.points = map.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
    out.vertex_map = map;
    out.fmap = fm;
    Ok(out)
}

/// The spectral method the spatial map starts from ([`Options::spatial_init`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SpatialInit(pub fmap::Method);

impl Default for SpatialInit {
    /// ZoomOut.
    fn default() -> Self {
        SpatialInit(fmap::Method::ZoomOut)
    }
}

/// The settings of a run as `report.json` lists them under `"parameters"` (the CLI's `match`
/// and the Python package's `match` write the same object from this one struct).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReportParameters {
    /// Eigenpairs per shape.
    pub n_eigen: usize,
    /// Functional-map size of FM / FM+ICP / IDPC / CPD.
    pub k: usize,
    /// Size ZoomOut starts from.
    pub k_zoomout_start: usize,
    /// Size ZoomOut ends at.
    pub zoomout_k_final: usize,
    /// ZoomOut's size step.
    pub zoomout_step: usize,
    /// The size from which ZoomOut's iterations are bijective
    /// ([`fmap::ZoomOutOptions::bijective_from`]; `None`: none, pyFM's ZoomOut).
    pub zoomout_bijective_from: Option<usize>,
    /// Vertex count above which ZoomOut is sub-sampled.
    pub zoomout_sampled_above: usize,
    /// Farthest-point samples of the sub-sampled ZoomOut.
    pub zoomout_samples: usize,
    /// Cells searched by the sub-sampled ZoomOut's local point map.
    pub zoomout_local_cells: usize,
    /// Whether this pair ran the sub-sampled ZoomOut ([`fmap::uses_sampled_zoomout`]).
    pub zoomout_sampled: bool,
    /// Worker threads.
    pub threads: usize,
    /// Size the spatial map's ZoomOut start is continued to ([`Options::spatial_zoomout_k`]).
    pub spatial_zoomout_k: usize,
    /// Step of that continuation ([`Options::spatial_zoomout_step`], or ZoomOut's step).
    pub spatial_zoomout_step: usize,
    /// Whether that continuation is bijective ([`Options::spatial_zoomout_bijective`]).
    pub spatial_zoomout_bijective: bool,
    /// The descriptors' weight in that continuation's point maps
    /// ([`Options::spatial_zoomout_descriptors`]; 0: none). The option as set: it acts only
    /// where a continuation runs (the spatial map from ZoomOut, `spatial_zoomout_k` above
    /// ZoomOut's size).
    pub spatial_zoomout_descriptors: f64,
}

impl ReportParameters {
    /// The parameters of `options` on `pair`, run with `threads` threads; `n_eigen` is the
    /// pair's (which [`Options::n_eigen_for`] may have raised). O(1).
    pub fn new(options: &Options, pair: &PreparedPair, threads: usize) -> Self {
        let opts = &options.fmap;
        ReportParameters {
            n_eigen: pair.source.basis.k().min(pair.target.basis.k()),
            spatial_zoomout_k: options.spatial_zoomout_k,
            spatial_zoomout_step: options.continuation_step(),
            spatial_zoomout_bijective: options.spatial_zoomout_bijective,
            spatial_zoomout_descriptors: options.spatial_zoomout_descriptors,
            k: opts.k,
            k_zoomout_start: opts.k_zoomout_start,
            zoomout_k_final: opts.zoomout.k_final,
            zoomout_step: opts.zoomout.step,
            zoomout_bijective_from: opts.zoomout.bijective_from,
            zoomout_sampled_above: opts.zoomout.sampled_above,
            zoomout_samples: opts.zoomout.n_samples,
            zoomout_local_cells: opts.zoomout.local_cells,
            zoomout_sampled: fmap::uses_sampled_zoomout(
                pair.source.basis.n(),
                pair.target.basis.n(),
                &opts.zoomout,
            ),
            threads,
        }
    }
}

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
    })
}

/// Sparse matches and the seconds they took.
type Matches = (Vec<(u32, u32)>, f64);

/// An initial functional map, its solver record, the search report (if it was searched) and the
/// seconds of the solve.
type Solve = (
    FunctionalMap,
    SolveStats,
    Option<fmap::search::SearchReport>,
    f64,
);

/// A spectral run's method and the size ZoomOut ran to when it is not `fmap.zoomout.k_final`.
type SpectralKey = (fmap::Method, Option<usize>);

/// The stages several methods share, each computed at most once.
struct Shared<'a> {
    src: &'a PreparedShape,
    tgt: &'a PreparedShape,
    opts: &'a Options,
    /// Sparse matches and their seconds.
    matches: Option<Result<Matches>>,
    /// Initial functional maps and their solve seconds, per solve.
    solves: Vec<(InitialSolve, Result<Solve>)>,
    /// Finished spectral runs (ZoomOut is used by `zoomout` and `spatial`), by method and the
    /// size ZoomOut was run to when it is not `fmap.zoomout.k_final`.
    spectral: Vec<(SpectralKey, Result<MethodRun>)>,
    /// Seconds of the timed stages computed since the last [`Shared::take_computed`].
    computed: f64,
    /// Whether the `zoomout` method is also run on this pair (then the spatial start
    /// continues its run instead of running ZoomOut to the larger size on its own).
    zoomout_wanted: bool,
}

impl<'a> Shared<'a> {
    /// Nothing computed yet.
    fn new(src: &'a PreparedShape, tgt: &'a PreparedShape, opts: &'a Options) -> Self {
        Shared {
            src,
            tgt,
            opts,
            matches: None,
            solves: Vec::new(),
            spectral: Vec::new(),
            computed: 0.0,
            zoomout_wanted: false,
        }
    }

    fn take_computed(&mut self) -> f64 {
        std::mem::take(&mut self.computed)
    }

    fn matches(&mut self) -> Result<Matches> {
        if self.matches.is_none() {
            let t = Instant::now();
            let r = fmap::sparse_matches(self.src, self.tgt, &self.opts.fmap);
            let secs = t.elapsed().as_secs_f64();
            self.computed += secs;
            self.matches = Some(r.map(|m| (m, secs)).map_err(PipelineError::from));
        }
        self.matches.clone().expect("just set")
    }

    fn solve(&mut self, which: InitialSolve) -> Result<Solve> {
        if let Some((_, r)) = self.solves.iter().find(|(w, _)| *w == which) {
            return r.clone();
        }
        let r = self.matches().and_then(|(m, _)| {
            let t = Instant::now();
            let (fm, stats, report) =
                fmap::initial_fmap_searched(self.src, self.tgt, which, &m, &self.opts.fmap)?;
            let secs = t.elapsed().as_secs_f64();
            self.computed += secs;
            Ok((fm, stats, report, secs))
        });
        self.solves.push((which, r.clone()));
        r
    }

    /// The spectral method `m`, computed once; `other_seconds` of the run is the time spent on
    /// it outside the timed stages.
    fn spectral(&mut self, m: fmap::Method) -> Result<MethodRun> {
        self.spectral_to(m, None)
    }

    /// [`Shared::spectral`], with ZoomOut run to `zoomout_k` instead of `fmap.zoomout.k_final`
    /// when given (the initial solve, and so the search, is the same).
    fn spectral_to(&mut self, m: fmap::Method, zoomout_k: Option<usize>) -> Result<MethodRun> {
        let key = (m, zoomout_k);
        if let Some((_, r)) = self.spectral.iter().find(|(k, _)| *k == key) {
            return r.clone();
        }
        let t0 = Instant::now();
        self.take_computed();
        let r = (|| -> Result<MethodRun> {
            let (matches, t_match) = self.matches()?;
            let (initial, solve, init_search, t_solve) = self.solve(m.initial_solve())?;
            let t = Instant::now();
            let mut fmap_opts = std::borrow::Cow::Borrowed(&self.opts.fmap);
            if let Some(k) = zoomout_k {
                // the spatial start: ZoomOut to k at once, the steps above the size ZoomOut
                // to its own k_final reaches being its continuation
                let from = (self.opts.fmap.zoomout)
                    .reached_size(initial.k_source().max(initial.k_target()));
                let zo = &mut fmap_opts.to_mut().zoomout;
                zo.k_final = k;
                self.opts.set_continuation_thresholds(zo, from);
            }
            let (fm, map) = fmap::refine_fmap(self.src, self.tgt, initial, m, &fmap_opts)?;
            let t_refine = t.elapsed().as_secs_f64();
            self.computed += t_refine;
            let mut timings = fmap::Timings {
                matching: t_match,
                fm_solve: t_solve,
                ..Default::default()
            };
            if m.refines() {
                timings.refine = t_refine;
            } else {
                timings.p2p = t_refine;
            }
            let points = map.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
            Ok(MethodRun {
                method: Method::from_spectral(m),
                vertex_map: map,
                points,
                fmap: fm,
                spatial: None,
                matches,
                solve,
                init_search,
                timings,
                spatial_seconds: None,
                other_seconds: 0.0,
            })
        })();
        let other = (t0.elapsed().as_secs_f64() - self.take_computed()).max(0.0);
        let r = r.map(|mut run| {
            run.other_seconds = other;
            run
        });
        self.spectral.push((key, r.clone()));
        r
    }

    /// The run the spatial map starts from: the method of [`Options::spatial_init`], and for
    /// ZoomOut its continuation to [`Options::spatial_zoomout_k`]; a failure of either is an
    /// [`PipelineError::Initialization`].
    fn spatial_start(&mut self) -> Result<MethodRun> {
        let m = self.opts.spatial_init.0;
        if self.opts.spatial_zoomout_step == Some(0) {
            return Err(PipelineError::Initialization(Arc::new(
                FmapError::InvalidArgument("spatial_zoomout_step must be ≥ 1".into()),
            )));
        }
        // ZoomOut continued from k_final to k in its own step is the same iteration as ZoomOut
        // run to k: when the `zoomout` method is not run on the pair as well and the
        // continuation keeps ZoomOut's step, run ZoomOut to k at once (the point map at
        // k_final, which no one asked for, is not computed; on the sub-sampled path neither
        // are the samples twice)
        let k = self
            .opts
            .spatial_zoomout_k
            .min(self.src.basis.k())
            .min(self.tgt.basis.k());
        let have_zoomout = self
            .spectral
            .iter()
            .any(|(key, _)| *key == (fmap::Method::ZoomOut, None));
        let step = self.opts.continuation_step();
        // a descriptor guide of the user's own is scaled by the size each ZoomOut call ends at
        // (fmap::DescriptorGuide): ZoomOut to k at once would scale it otherwise than the
        // k_final run continued, so the start is always the continued run then
        let same_step = step == self.opts.fmap.zoomout.step
            && self.opts.fmap.zoomout.descriptor_guide.is_none();
        let start = if m == fmap::Method::ZoomOut
            && !have_zoomout
            && !self.zoomout_wanted
            && same_step
            && k > self.opts.fmap.zoomout.k_final
        {
            self.spectral_to(m, Some(k))
        } else {
            self.spectral(m).and_then(|init| {
                if m == fmap::Method::ZoomOut {
                    continue_zoomout(
                        self.src,
                        self.tgt,
                        &init,
                        self.opts.spatial_zoomout_k,
                        &self.opts.continuation_options(&init),
                    )
                } else {
                    Ok(init)
                }
            })
        };
        start.map_err(|e| match e {
            PipelineError::Fmap(e) => PipelineError::Initialization(e),
            e => e,
        })
    }

    fn run(&mut self, method: Method, progress: Option<Progress<'_>>) -> Result<MethodRun> {
        match method {
            Method::Spatial => {
                let init = self.spatial_start()?;
                spatial_from(
                    self.src,
                    self.tgt,
                    &init,
                    &self.opts.fmap,
                    &self.opts.spatial,
                    progress,
                )
            }
            m => self.spectral(m.spectral()),
        }
    }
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
/// spatial map, of [`coupling::spatial_map`] from that ZoomOut).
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
