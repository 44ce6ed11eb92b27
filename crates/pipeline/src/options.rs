//! The pipeline's options: which [`Method`]s, the spatial map's start ([`SpatialInit`] and
//! the continuation of its ZoomOut) and the parameters `report.json` records
//! ([`ReportParameters`]).

use serde::{Deserialize, Serialize};

use crate::{MethodRun, PreparedPair};
use coupling::SpatialMapOptions;
use fmap::PipelineOptions;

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
    /// `k_final` to this size ([`continue_zoomout`](crate::continue_zoomout), in steps of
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
    /// fail with [`PipelineError::Initialization`](crate::PipelineError::Initialization).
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
    /// The weight of the WKS descriptors in the point maps of that continuation (default 1,
    /// the measured weight, applied on a pair only under the rule of
    /// [`Options::spatial_zoomout_guide_max_disagreement`]; 0: the embedding only):
    /// [`fmap::ZoomOutOptions::descriptor_guide`] from the size the
    /// continuation starts at, the descriptor block weighing (in mean squared norm) this
    /// squared times the final embedding ([`fmap::DescriptorGuide`]), on the exact and the
    /// sub-sampled path alike. A negative or non-finite weight makes the spatial map fail with
    /// [`PipelineError::Initialization`](crate::PipelineError::Initialization). Measured (docs/RESULTS.md, "Descriptors in the
    /// continuation", "The descriptor guide on SHREC'19" and "An adaptive descriptor guide"):
    /// at weight 1 it lowers the mean on pairs of one body in two poses (TOSCA, FAUST, SCAPE)
    /// by 1–3 %, and raises it on pairs of different bodies (SHREC'19: 16 of 56 pairs worse
    /// than ZoomOut by more than 0.002, some by 0.03–0.08), whose WKS do not agree.
    pub spatial_zoomout_descriptors: f64,
    /// The adaptive rule of that guide (default `Some(0.08)`): when set (and the weight above
    /// is positive), the continuation is guided only if the pair's descriptors agree under
    /// the ZoomOut map it starts from, i.e. its [`fmap::descriptor_disagreement`] is at most
    /// this; above it the continuation runs unguided. `None`: the weight applies on every
    /// pair. Tuned on every other pair of the five benchmark sets (docs/RESULTS.md, "An
    /// adaptive descriptor guide"): one body in two poses gives at most 0.08 on 314 of the
    /// 318 pairs of TOSCA_r, FAUST_r and the resampled sets (up to 0.114), two different
    /// bodies (SHREC'19) 0.02–0.36, the guide hurting there from 0.083 on. The
    /// decision, with the disagreement, is in [`MethodRun::descriptor_guide`]. Checking costs
    /// one O((n + m) q) pass, and makes the start always continue the ZoomOut run instead of
    /// running ZoomOut to the larger size at once (one point map more; on the sub-sampled
    /// path the samples drawn twice).
    pub spatial_zoomout_guide_max_disagreement: Option<f64>,
    /// The adaptive reverse search of ZoomOut's start (default [`ReverseRule::default`]:
    /// margin below 0.1, disagreement above 0.08): when the initialization search was
    /// uncertain (its margin below [`ReverseRule::max_margin`]) and the shapes' descriptors
    /// disagree under the ZoomOut map it led to (its [`fmap::descriptor_disagreement`] above
    /// [`ReverseRule::min_disagreement`], the mark of two different bodies rather than two
    /// poses of one), the search is run again with its reverse stage
    /// ([`fmap::search::SearchOptions::reverse_margin`]: the search from the target back to
    /// the source, the forward candidate chosen jointly with the reverse one), and ZoomOut
    /// again from its choice when it differs. The decision is in
    /// [`MethodRun::reverse_search`]. Measured (docs/RESULTS.md, "The reverse search where the
    /// descriptors disagree"). Applies to the `zoomout` method and the spatial map's start
    /// alike, not when [`fmap::search::SearchOptions::reverse_margin`] already runs the
    /// reverse stage on every uncertain pair. `None`: never. Cost where it runs: the search
    /// twice, the reverse search once and ZoomOut again when the choice changed; and, as the
    /// adaptive guide does, it makes the spatial start always continue the ZoomOut run
    /// instead of running ZoomOut to the larger size at once (one point map more; on the
    /// sub-sampled path the samples drawn twice). A reverse search that fails leaves the
    /// forward choice ([`crate::ReverseChoice::error`]).
    pub reverse_search: Option<ReverseRule>,
}

/// When the adaptive reverse search runs ([`Options::reverse_search`]). As JSON (the CLI's
/// `--config`, the Python `reverse_search`), an object whose missing fields keep their
/// defaults and whose unknown fields are refused.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ReverseRule {
    /// The search's margin ([`fmap::search::SearchReport::margin`]) below which it may run
    /// (default 0.1, the reverse search's own measured setting).
    pub max_margin: f64,
    /// The descriptor disagreement of ZoomOut's map above which it runs (default 0.08, the
    /// threshold of [`Options::spatial_zoomout_guide_max_disagreement`]: pairs of one body in
    /// two poses stay at or below it on 314 of the 318 benchmark pairs).
    pub min_disagreement: f64,
}

impl Default for ReverseRule {
    fn default() -> Self {
        ReverseRule {
            max_margin: 0.1,
            min_disagreement: 0.08,
        }
    }
}

impl ReverseRule {
    /// Whether the rule's two numbers are valid: finite and ≥ 0. O(1).
    ///
    /// # Errors
    /// A message naming the bad value.
    pub fn check(&self) -> std::result::Result<(), String> {
        for (name, v) in [
            ("max_margin", self.max_margin),
            ("min_disagreement", self.min_disagreement),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!(
                    "the reverse rule's {name} must be a finite number ≥ 0, got {v}"
                ));
            }
        }
        Ok(())
    }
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
            spatial_zoomout_guide_max_disagreement: Some(0.08),
            reverse_search: Some(ReverseRule::default()),
        }
    }
}

impl Options {
    /// Whether the adaptive reverse search ([`Options::reverse_search`]) may be decided on a
    /// ZoomOut run: the rule set, the search on and its own reverse stage off.
    pub(crate) fn reverse_rule_applies(&self) -> bool {
        self.reverse_search.is_some()
            && self
                .fmap
                .search
                .as_ref()
                // the search's own test: its reverse stage is on when the margin is > 0
                .is_some_and(|s| {
                    s.reverse_margin.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
                })
    }

    /// Whether the spatial start decides its descriptor guide pair by pair
    /// ([`Options::spatial_zoomout_guide_max_disagreement`] set, a valid positive weight).
    pub(crate) fn adaptive_guide(&self) -> bool {
        self.spatial_zoomout_guide_max_disagreement.is_some()
            && fmap::DescriptorGuide::check_weight(self.spatial_zoomout_descriptors)
                .is_ok_and(|w| w > 0.0)
    }

    /// The step of the spatial start's continuation: [`Options::spatial_zoomout_step`], else
    /// ZoomOut's own.
    pub(crate) fn continuation_step(&self) -> usize {
        self.spatial_zoomout_step.unwrap_or(self.fmap.zoomout.step)
    }

    /// The spectral options with which the spatial start continues the ZoomOut run `run`
    /// ([`continue_zoomout`](crate::continue_zoomout)): ZoomOut's step replaced by the continuation's
    /// ([`Options::spatial_zoomout_step`]), [`fmap::ZoomOutOptions::bijective_from`] by the
    /// continuation's (the run's size when [`Options::spatial_zoomout_bijective`] is set, or
    /// the options' own threshold if that is lower) and
    /// [`fmap::ZoomOutOptions::descriptor_guide`] by the continuation's (from the run's size,
    /// [`Options::spatial_zoomout_descriptors`]; the options' own when that is 0).
    /// `continue_zoomout(src, tgt, &run, k,
    /// &opts.continuation_options(&run))` is the start [`spatial_start`](crate::spatial_start) returns. O(1) besides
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
    pub(crate) fn set_continuation_thresholds(&self, zo: &mut fmap::ZoomOutOptions, from: usize) {
        zo.bijective_from = self.continuation_bijective_from(from);
        zo.descriptor_guide = self.continuation_guide(from);
    }

    /// [`fmap::ZoomOutOptions::descriptor_guide`] of the spatial start's ZoomOut, whose
    /// continuation starts at `from`: guided from `from` with
    /// [`Options::spatial_zoomout_descriptors`], or the options' own guide when that is 0.
    pub(crate) fn continuation_guide(&self, from: usize) -> Option<fmap::DescriptorGuide> {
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
    pub(crate) fn continuation_bijective_from(&self, from: usize) -> Option<usize> {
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
    /// The disagreement above which that weight is not used
    /// ([`Options::spatial_zoomout_guide_max_disagreement`]; `None`: the weight on every pair).
    pub spatial_zoomout_guide_max_disagreement: Option<f64>,
    /// The adaptive reverse search's rule ([`Options::reverse_search`]; `None`: off).
    pub reverse_search: Option<ReverseRule>,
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
            spatial_zoomout_guide_max_disagreement: options.spatial_zoomout_guide_max_disagreement,
            reverse_search: options.reverse_search,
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
