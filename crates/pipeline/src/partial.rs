//! Partial matching: a part matched into a whole (paper §4.1), by Partial Functional Maps
//! ([`fmap::partial::partial_fmap`]), partial ZoomOut ([`fmap::partial::partial_zoomout`]) and
//! the partial spatial map ([`coupling::spatial_map`] with [`coupling::Constraints::Partial`]),
//! each with the region of the whole it covers.
//!
//! The three share their stages: PFM runs once; partial ZoomOut starts from PFM's point map;
//! the spatial map starts from partial ZoomOut's (or PFM's, [`PartialOptions::spatial_init`])
//! functional and point maps. Everything runs on the [`fmap::partial::PartialPair`] (the whole
//! at unit area, the part at the whole's scale).

use std::collections::BTreeMap;
use std::sync::Arc;
use std::time::Instant;

use coupling::{Constraints, SpatialMap, SpatialMapOptions};
use fmap::partial::{
    PartialMap, PartialPair, PartialZoomOutOptions, PfmOptions, partial_fmap, partial_zoomout,
};
use fmap::{FunctionalMap, PipelineOptions};
use meshio::SurfacePoint;
use serde::{Deserialize, Serialize};

use crate::{PipelineError, Result};

/// A partial matching method.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub enum PartialMethod {
    /// Partial Functional Maps (Rodolà et al. 2017).
    Pfm,
    /// Partial ZoomOut from the PFM point map.
    ZoomOutPartial,
    /// The partial spatial map (eq. 21–23) from partial ZoomOut (or PFM).
    Spatial,
}

impl PartialMethod {
    /// Every method, in table order.
    pub const ALL: [PartialMethod; 3] = [
        PartialMethod::Pfm,
        PartialMethod::ZoomOutPartial,
        PartialMethod::Spatial,
    ];

    /// `pfm`, `zoomout_partial`, `spatial_partial` (report and benchmark names).
    pub fn name(&self) -> &'static str {
        match self {
            PartialMethod::Pfm => "pfm",
            PartialMethod::ZoomOutPartial => "zoomout_partial",
            PartialMethod::Spatial => "spatial_partial",
        }
    }
}

/// Options of the partial methods.
#[derive(Clone, Debug)]
pub struct PartialOptions {
    /// Eigenpairs, Laplacian and WKS grid (default [`PipelineOptions::default`]: 128 pairs).
    pub fmap: PipelineOptions,
    /// PFM (default [`PfmOptions::default`]).
    pub pfm: PfmOptions,
    /// Partial ZoomOut (default [`PartialZoomOutOptions::default`]: 50 → 100).
    pub zoomout: PartialZoomOutOptions,
    /// The spatial map; `constraints` is forced to [`Constraints::Partial`], under which a
    /// [`coupling::SubVertexMethod::Spectral`] read-off is
    /// [`coupling::SubVertexMethod::ProjectedMean`] (default [`SpatialMapOptions::default`]).
    pub spatial: SpatialMapOptions,
    /// What the spatial map starts from: [`PartialMethod::ZoomOutPartial`] (default) or
    /// [`PartialMethod::Pfm`].
    pub spatial_init: PartialMethod,
    /// As [`crate::Options::spatial_zoomout_k`] for the full pipeline: the partial ZoomOut the
    /// spatial map starts from is continued from `zoomout.k_final` to this whole size (same
    /// step, clamped to the whole's eigenpairs). Default 125, the largest size in steps of 5
    /// within the 128 eigenpairs (the partial pipeline's eigenpairs also shape its WKS, so they
    /// are not raised). `0`: no continuation.
    pub spatial_zoomout_k: usize,
    /// The spatial map's covered region is the closed image of its vertex map (`zoomout`'s
    /// `region_rings`) **trimmed to the part's area** ([`fmap::partial::trim_region_to_area`];
    /// default true: the hinge lets every whole vertex receive at most its share, so the
    /// covered area is the part's; with the anchor-triplet start it raised the mean IoU on
    /// both halves of the generated benchmark, docs/RESULTS.md). `false`: the closed image.
    /// Partial ZoomOut's own region follows `zoomout.trim_to_area` (default false).
    pub spatial_trim_to_area: bool,
}

impl Default for PartialOptions {
    fn default() -> Self {
        PartialOptions {
            fmap: PipelineOptions::default(),
            pfm: PfmOptions::default(),
            zoomout: PartialZoomOutOptions::default(),
            spatial: SpatialMapOptions::default(),
            spatial_init: PartialMethod::ZoomOutPartial,
            spatial_zoomout_k: 125,
            spatial_trim_to_area: true,
        }
    }
}

/// One partial method's output.
#[derive(Clone, Debug)]
pub struct PartialRun {
    /// The method.
    pub method: PartialMethod,
    /// Vertex map part → whole.
    pub vertex_map: Vec<u32>,
    /// Predicted whole point of every part vertex (the sub-vertex map for the spatial map).
    pub points: Vec<SurfacePoint>,
    /// The functional map (`k_W × r`); for the spatial map, the one it started from.
    pub fmap: FunctionalMap,
    /// Rank `r` of the functional map.
    pub rank: usize,
    /// Soft indicator of the covered region on the whole, in [0, 1] (PFM's `u`, partial
    /// ZoomOut's region as 0/1, the spatial map's row masses clamped to [0, 1]).
    pub indicator: Vec<f64>,
    /// The covered region (PFM: `indicator ≥ ½`; partial ZoomOut: the closed image of the
    /// vertex map, trimmed to the part's area with `PartialZoomOutOptions::trim_to_area`; the
    /// spatial map: the same with [`PartialOptions::spatial_trim_to_area`], by default
    /// trimmed; [`fmap::partial::covered_region`]).
    pub region: Vec<bool>,
    /// The spatial map ([`PartialMethod::Spatial`]).
    pub spatial: Option<SpatialMap>,
    /// Seconds per stage of this method, shared stages included (`pfm`, `zoomout`, `spatial`).
    pub seconds: BTreeMap<String, f64>,
    /// The report of the partial-aware initialization search PFM started from (candidates,
    /// scores, winner, margin; [`fmap::partial_search`]), when it ran.
    pub search: Option<fmap::partial_search::PartialSearchReport>,
}

fn from_map(method: PartialMethod, m: &PartialMap, seconds: BTreeMap<String, f64>) -> PartialRun {
    PartialRun {
        method,
        vertex_map: m.map.clone(),
        points: m.map.iter().map(|&v| SurfacePoint::Vertex(v)).collect(),
        fmap: m.fmap.clone(),
        rank: m.rank,
        indicator: m.indicator.clone(),
        region: m.region.clone(),
        spatial: None,
        seconds,
        search: m.search.clone(),
    }
}

fn fmap_err(e: fmap::FmapError) -> PipelineError {
    PipelineError::Fmap(Arc::new(e))
}

/// Runs `methods` on a prepared part–whole pair, computing every shared stage once (see the
/// module doc). Failures are per method (a failed shared stage fails all that need it).
pub fn run_partial(
    pair: &PartialPair,
    methods: &[PartialMethod],
    opts: &PartialOptions,
) -> Vec<(PartialMethod, Result<PartialRun>)> {
    let mut secs = BTreeMap::new();
    let needs_zo = methods.iter().any(|m| {
        *m == PartialMethod::ZoomOutPartial
            || (*m == PartialMethod::Spatial && opts.spatial_init == PartialMethod::ZoomOutPartial)
    });
    let t = Instant::now();
    let pfm = partial_fmap(pair, &opts.pfm, &opts.fmap).map_err(fmap_err);
    secs.insert("pfm".to_string(), t.elapsed().as_secs_f64());
    let zo = if needs_zo {
        let t = Instant::now();
        let r = pfm.as_ref().map_err(Clone::clone).and_then(|p| {
            partial_zoomout(pair, &p.map, opts.pfm.k, &opts.zoomout)
                .map(|mut z| {
                    // the start search is PFM's, shared by every method
                    z.search = p.search.clone();
                    z
                })
                .map_err(fmap_err)
        });
        secs.insert("zoomout".to_string(), t.elapsed().as_secs_f64());
        Some(r)
    } else {
        None
    };
    let pick = |keys: &[&str]| -> BTreeMap<String, f64> {
        secs.iter()
            .filter(|(k, _)| keys.contains(&k.as_str()))
            .map(|(k, v)| (k.clone(), *v))
            .collect()
    };
    let mut spatial: Option<Result<PartialRun>> = None;
    methods
        .iter()
        .map(|&m| {
            let r = match m {
                PartialMethod::Pfm => pfm
                    .as_ref()
                    .map(|p| from_map(m, p, pick(&["pfm"])))
                    .map_err(Clone::clone),
                PartialMethod::ZoomOutPartial => match zo.as_ref().expect("computed") {
                    Ok(z) => Ok(from_map(m, z, pick(&["pfm", "zoomout"]))),
                    Err(e) => Err(e.clone()),
                },
                PartialMethod::Spatial => spatial
                    .get_or_insert_with(|| {
                        let (init, keys): (Result<&PartialMap>, &[&str]) = match opts.spatial_init {
                            PartialMethod::Pfm => {
                                (pfm.as_ref().map_err(Clone::clone), &["pfm"][..])
                            }
                            _ => (
                                zo.as_ref()
                                    .expect("computed")
                                    .as_ref()
                                    .map_err(Clone::clone),
                                &["pfm", "zoomout"][..],
                            ),
                        };
                        let init = init?;
                        let mut s = pick(keys);
                        let continued = if opts.spatial_init == PartialMethod::ZoomOutPartial {
                            let t = Instant::now();
                            let c = continue_partial_zoomout(pair, init, opts)?;
                            if c.is_some() {
                                let dt = t.elapsed().as_secs_f64();
                                s.insert("zoomout_continued".to_string(), dt);
                            }
                            c
                        } else {
                            None
                        };
                        let init = continued.as_ref().unwrap_or(init);
                        let t = Instant::now();
                        let region = PartialZoomOutOptions {
                            trim_to_area: opts.spatial_trim_to_area,
                            ..opts.zoomout.clone()
                        };
                        let run = spatial_partial(pair, init, &opts.spatial, &region)?;
                        s.insert("spatial".to_string(), t.elapsed().as_secs_f64());
                        Ok(PartialRun { seconds: s, ..run })
                    })
                    .clone(),
            };
            (m, r)
        })
        .collect()
}

/// The partial ZoomOut `zo` continued from `opts.zoomout.k_final` to
/// [`PartialOptions::spatial_zoomout_k`] (clamped to the whole's eigenpairs, in
/// `opts.zoomout.step` steps); `None` when that is not larger. Keeps `zo`'s search report.
fn continue_partial_zoomout(
    pair: &PartialPair,
    zo: &PartialMap,
    opts: &PartialOptions,
) -> Result<Option<PartialMap>> {
    let step = opts.zoomout.step.max(1);
    let room = pair
        .whole
        .basis
        .k()
        .min(opts.spatial_zoomout_k)
        .saturating_sub(opts.zoomout.k_final);
    let k = opts.zoomout.k_final + room / step * step;
    if k <= opts.zoomout.k_final {
        return Ok(None);
    }
    let zopts = PartialZoomOutOptions {
        k_final: k,
        ..opts.zoomout.clone()
    };
    let mut c = partial_zoomout(pair, &zo.map, opts.zoomout.k_final, &zopts).map_err(fmap_err)?;
    c.search = zo.search.clone();
    Ok(Some(c))
}

/// The partial spatial map from an initial partial map (PFM or partial ZoomOut): the coupling
/// with [`Constraints::Partial`] (every part vertex sends mass 1, every whole vertex receives
/// at most 1 through the squared hinge) on the pair's bases and common descriptors. Region:
/// [`fmap::partial::covered_region`] of its vertex map with `region` (the image closed by
/// `region_rings` rings; trimmed to the part's area with `trim_to_area`, which
/// [`run_partial`] sets from [`PartialOptions::spatial_trim_to_area`]); the soft
/// indicator is the row masses clamped to [0, 1]. (The row masses ≥ ½ as the region: mean IoU 0.72 against
/// 0.76 for the closed image on the generated benchmark, docs/RESULTS.md.) The sub-vertex
/// map is the coupling's own (`coupling::spatial_map` reads
/// [`coupling::SubVertexMethod::Spectral`] as [`coupling::SubVertexMethod::ProjectedMean`] for
/// parts).
///
/// # Errors
/// [`PipelineError::Coupling`] when the spatial map fails.
pub fn spatial_partial(
    pair: &PartialPair,
    init: &PartialMap,
    opts: &SpatialMapOptions,
    region: &PartialZoomOutOptions,
) -> Result<PartialRun> {
    let opts = SpatialMapOptions {
        constraints: Constraints::Partial,
        ..opts.clone()
    };
    let i = coupling::Initialization {
        source_basis: pair.part.basis.vectors.as_ref(),
        target_basis: pair.whole.basis.vectors.as_ref(),
        fmap: init.fmap.c.as_ref(),
        point_map: &init.map,
        inverse_map: None,
        source_descriptors: pair.part.descriptors.as_ref(),
        target_descriptors: pair.whole.descriptors.as_ref(),
    };
    let sm = coupling::spatial_map(&pair.part.mesh, &pair.whole.mesh, &i, &opts, None)?;
    let indicator: Vec<f64> = sm.row_masses().iter().map(|r| r.clamp(0.0, 1.0)).collect();
    Ok(PartialRun {
        method: PartialMethod::Spatial,
        vertex_map: sm.vertex_map.clone(),
        points: sm.sub_vertex_map.clone(),
        fmap: init.fmap.clone(),
        rank: init.rank,
        region: fmap::partial::covered_region(pair, &sm.vertex_map, region),
        indicator,
        spatial: Some(sm),
        seconds: BTreeMap::new(),
        search: init.search.clone(),
    })
}

/// What `report.json` of a partial run holds about the run itself, shared by the command
/// line's `match --partial` and the Python `match(partial=True)` (each adds its file names,
/// paths and mesh repairs). Serializes to the report's keys: `partial`, `method`,
/// `area_ratio`, `rank`, `covered_region`, `init_search`, `spatial_map`, `options`,
/// `timings_s`.
#[derive(Clone, Debug, Serialize)]
pub struct PartialReport {
    /// Always `true`.
    pub partial: bool,
    /// [`PartialMethod::name`].
    pub method: &'static str,
    /// Area of the part over area of the whole (input units).
    pub area_ratio: f64,
    /// Rank `r` of the functional map.
    pub rank: usize,
    /// The covered region: vertex count and share of the whole's vertices.
    pub covered_region: CoveredRegion,
    /// The partial-aware start search ([`PartialRun::search`]).
    pub init_search: Option<fmap::partial_search::PartialSearchReport>,
    /// The spatial map's report ([`PartialMethod::Spatial`] only).
    pub spatial_map: Option<coupling::SpatialMapReport>,
    /// The options that shaped the run.
    pub options: PartialReportOptions,
    /// Seconds: `eigen` and `descriptors` of both shapes, `stages` per stage, `wall` of the
    /// whole command as the caller measured it.
    pub timings_s: PartialTimings,
}

/// [`PartialReport::covered_region`].
#[derive(Clone, Debug, Serialize)]
pub struct CoveredRegion {
    /// Whole vertices in the region.
    pub vertices: usize,
    /// `vertices` over the whole's vertex count.
    pub share_of_vertices: f64,
}

/// [`PartialReport::options`].
#[derive(Clone, Debug, Serialize)]
pub struct PartialReportOptions {
    /// Eigenpairs per shape.
    pub n_eigen: usize,
    /// PFM's options.
    pub pfm: PfmOptions,
    /// Partial ZoomOut's options.
    pub zoomout: PartialZoomOutOptions,
    /// The spatial map's options ([`PartialMethod::Spatial`] only).
    pub spatial: Option<SpatialMapOptions>,
    /// [`PartialOptions::spatial_zoomout_k`] ([`PartialMethod::Spatial`] only).
    pub spatial_zoomout_k: Option<usize>,
    /// [`PartialOptions::spatial_trim_to_area`] ([`PartialMethod::Spatial`] only).
    pub spatial_trim_to_area: Option<bool>,
}

/// [`PartialReport::timings_s`].
#[derive(Clone, Debug, Serialize)]
pub struct PartialTimings {
    /// Normalization and eigenbases of both shapes.
    pub eigen: f64,
    /// Descriptors of both shapes.
    pub descriptors: f64,
    /// Seconds per stage ([`PartialRun::seconds`]).
    pub stages: BTreeMap<String, f64>,
    /// The caller's wall clock.
    pub wall: f64,
}

impl PartialReport {
    /// The report of `run` on `pair` under `opts`; `region` is the covered region on the
    /// whole's vertices (in whichever numbering the caller writes), `wall` the caller's
    /// seconds. O(|region|) plus copies of the reports.
    pub fn new(
        pair: &PartialPair,
        run: &PartialRun,
        opts: &PartialOptions,
        region: &[bool],
        wall: f64,
    ) -> Self {
        let covered = region.iter().filter(|&&r| r).count();
        PartialReport {
            partial: true,
            method: run.method.name(),
            area_ratio: pair.area_ratio,
            rank: run.rank,
            covered_region: CoveredRegion {
                vertices: covered,
                share_of_vertices: covered as f64 / region.len().max(1) as f64,
            },
            init_search: run.search.clone(),
            spatial_map: run.spatial.as_ref().map(|sm| sm.report.clone()),
            options: PartialReportOptions {
                n_eigen: opts.fmap.n_eigen,
                pfm: opts.pfm.clone(),
                zoomout: opts.zoomout.clone(),
                spatial: (run.method == PartialMethod::Spatial).then(|| opts.spatial.clone()),
                spatial_zoomout_k: (run.method == PartialMethod::Spatial)
                    .then_some(opts.spatial_zoomout_k),
                spatial_trim_to_area: (run.method == PartialMethod::Spatial)
                    .then_some(opts.spatial_trim_to_area),
            },
            timings_s: PartialTimings {
                eigen: pair.eigen_seconds,
                descriptors: pair.descriptor_seconds,
                stages: run.seconds.clone(),
                wall,
            },
        }
    }
}
