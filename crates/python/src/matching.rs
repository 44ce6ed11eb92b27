//! `spatialmaps.match`: the `spatialmaps match` command on arrays.
//!
//! The same steps as the command (`crates/cli/src/match_cmd.rs`), so that the same pair and
//! options give the same maps and report: the meshes are validated (refused, or repaired with
//! the results carried back to the input ids), the options start from
//! [`pipeline::Options::default`] with the command's settings applied on top, and the method
//! runs through [`pipeline::run_method`]. The Python tests compare the two on one pair.

use std::time::Instant;

use meshio::{SurfacePoint, TriMesh};

use crate::errors::{Error, Kind, Result};

/// What to do with a mesh the pipeline cannot take (degenerate or duplicate faces,
/// unreferenced vertices): the CLI's `--on-bad-mesh`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum OnBadMesh {
    /// Stop with a message naming the problems.
    Refuse,
    /// Remove them; results still refer to the input's vertex ids.
    Repair,
}

impl OnBadMesh {
    /// Parses `refuse` / `repair`.
    pub fn parse(s: &str) -> Result<OnBadMesh> {
        match s {
            "refuse" => Ok(OnBadMesh::Refuse),
            "repair" => Ok(OnBadMesh::Repair),
            other => Err(Error::input(format!(
                "on_bad_mesh must be \"refuse\" or \"repair\", not {other:?}"
            ))),
        }
    }
}

/// The settings of one match: the CLI's flags.
#[derive(Clone, Debug)]
pub struct Request {
    /// `spatial`, `zoomout`, `fm`, `fm-icp` (or `fm_icp`), `idpc`, `cpd`.
    pub method: String,
    /// Functional-map size of fm / fm-icp / idpc / cpd (`--k`).
    pub k: Option<usize>,
    /// Eigenpairs per shape (the `--config` key `n_eigen`).
    pub n_eigen: Option<usize>,
    /// ZoomOut start size (`k_zoomout_start`).
    pub k_zoomout_start: Option<usize>,
    /// ZoomOut final size (`zoomout_k_final`).
    pub zoomout_k_final: Option<usize>,
    /// ZoomOut step (`zoomout_step`).
    pub zoomout_step: Option<usize>,
    /// Size the spatial map's ZoomOut start is continued to (`spatial_zoomout_k`).
    pub spatial_zoomout_k: Option<usize>,
    /// Step of that continuation (`spatial_zoomout_step`).
    pub spatial_zoomout_step: Option<usize>,
    /// Whether that continuation is bijective (`spatial_zoomout_bijective`).
    pub spatial_zoomout_bijective: Option<bool>,
    /// The descriptors' weight in that continuation's point maps
    /// (`spatial_zoomout_descriptors`; finite and ≥ 0).
    pub spatial_zoomout_descriptors: Option<f64>,
    /// The disagreement above which that weight is not used
    /// (`spatial_zoomout_guide_max_disagreement`; ≥ 0, `inf`: the weight on every pair).
    pub spatial_zoomout_guide_max_disagreement: Option<f64>,
    /// The adaptive reverse search's rule as JSON (`reverse_search` of `--config`: `null`
    /// for off, or an object with `max_margin` and `min_disagreement`); `None`: the default.
    pub reverse_search: Option<String>,
    /// Landmark pairs (source vertex, target vertex), 0-based input ids (`--landmarks`).
    pub landmarks: Option<Vec<(i64, i64)>>,
    /// `--auto-landmarks`.
    pub auto_landmarks: bool,
    /// `--partial`.
    pub partial: bool,
    /// A partial `coupling::SpatialMapOptions` JSON object (`--spatial-options`).
    pub spatial_options: Option<String>,
    /// `--on-bad-mesh`.
    pub on_bad_mesh: OnBadMesh,
    /// `--threads`.
    pub threads: usize,
}

/// A validated (possibly repaired) input mesh and the way back to the user's ids: the CLI's
/// [`pipeline::MatchInput`].
pub(crate) type Input = pipeline::MatchInput;

/// Checks and repairs a mesh for matching as the CLI's `match` does
/// ([`pipeline::MatchInput::new`]): refused without `repair` when it has degenerate or
/// duplicate faces, unreferenced vertices or duplicate vertices that cut it into pieces; of
/// several components the largest kept, the others taking the map of their nearest kept vertex.
pub(crate) fn load(mesh: TriMesh, what: &str, on_bad: OnBadMesh) -> Result<Input> {
    pipeline::MatchInput::new(mesh, on_bad == OnBadMesh::Repair).map_err(|e| {
        let hint = match e {
            pipeline::InputError::Problems(_) => " — pass on_bad_mesh=\"repair\" to remove them",
            pipeline::InputError::DuplicatesCut { .. } => {
                " — pass on_bad_mesh=\"repair\" to weld them"
            }
            _ => "",
        };
        Error::input(format!("{what}: {e}{hint}"))
    })
}

/// What `report.json` says about an input (`"source_mesh"`, `"target_mesh"`), as the CLI's.
pub(crate) fn summary(input: &Input, shape: &fmap::PreparedShape) -> Result<serde_json::Value> {
    serde_json::to_value(input.summary(shape))
        .map_err(|e| Error::new(Kind::Computation, e.to_string()))
}

fn landmarks(pairs: &[(i64, i64)], src: &Input, tgt: &Input) -> Result<Vec<(u32, u32)>> {
    let (is, it) = (
        pipeline::kept_ids(&src.vertex_map, src.n_original())?,
        pipeline::kept_ids(&tgt.vertex_map, tgt.n_original())?,
    );
    let get = |m: &[Option<u32>], v: i64| usize::try_from(v).ok().and_then(|v| m.get(v).copied());
    let mut out = Vec::with_capacity(pairs.len());
    for (k, &(a, b)) in pairs.iter().enumerate() {
        let (Some(Some(na)), Some(Some(nb))) = (get(&is, a), get(&it, b)) else {
            return Err(Error::input(format!(
                "landmarks: pair {k}: vertex out of range or removed by repair ({} source, {} \
                 target vertices)",
                src.n_original(),
                tgt.n_original()
            )));
        };
        out.push((na, nb));
    }
    if out.is_empty() {
        return Err(Error::input("landmarks: no landmark pairs"));
    }
    Ok(out)
}

pub(crate) fn fmap_options(r: &Request) -> fmap::PipelineOptions {
    let mut o = pipeline::Options::default().fmap;
    if let Some(n) = r.n_eigen {
        o.n_eigen = n;
    }
    if let Some(n) = r.k_zoomout_start {
        o.k_zoomout_start = n;
    }
    if let Some(n) = r.zoomout_k_final {
        o.zoomout.k_final = n;
    }
    if let Some(n) = r.zoomout_step {
        o.zoomout.step = n;
    }
    if let Some(k) = r.k {
        o.k = k;
    }
    let need = o.k.max(o.zoomout.k_final).max(o.k_zoomout_start);
    if need > o.n_eigen {
        o.n_eigen = need;
    }
    o
}

pub(crate) use pipeline::InputIds;

/// The soft map `Ω = S_M U` (target rows × source columns, each column sums to 1) as triplets.
pub struct SoftMap {
    /// Target vertex of each entry.
    pub rows: Vec<u32>,
    /// Source vertex of each entry.
    pub cols: Vec<u32>,
    /// The entries.
    pub values: Vec<f64>,
    /// `(n_target, n_source)`.
    pub shape: (usize, usize),
}

/// What a match returns, on the input ids.
pub struct Output {
    /// Target vertex of every source vertex (`map.txt`).
    pub vertex_map: Vec<u32>,
    /// Target point of every source vertex (`map.bary` for the spatial map; the vertices of
    /// `vertex_map` for the spectral methods), on the input target's faces.
    pub points: Vec<SurfacePoint>,
    /// The one-to-one vertex map (`map_one_to_one.txt`, spatial map only).
    pub one_to_one: Option<Vec<u32>>,
    /// The soft map `Ω` on the input ids (spatial map only).
    pub soft_map: Option<SoftMap>,
    /// The functional map (k_tgt × k_src, row-major) and its size.
    pub fmap: (Vec<f64>, usize, usize),
    /// `report.json` without the file names.
    pub report: serde_json::Value,
    /// The target mesh as given (to express points as faces).
    pub target: TriMesh,
    /// Partial matching: the covered region of the target (input ids; vertices removed by
    /// repair are not covered). `None` for full matching.
    pub region: Option<Vec<bool>>,
}

/// The request's `reverse_search` read and checked (`None`: not given, the default rule).
///
/// # Errors
/// [`Kind::Input`] for JSON that is not `null` or a rule object, or a rule with a bad number.
fn reverse_rule(r: &Request) -> Result<Option<Option<pipeline::ReverseRule>>> {
    let Some(text) = &r.reverse_search else {
        return Ok(None);
    };
    let rule: Option<pipeline::ReverseRule> = serde_json::from_str(text).map_err(|e| {
        Error::input(format!(
            "reverse_search must be False, True or a dict with max_margin and \
             min_disagreement: {e}"
        ))
    })?;
    if let Some(rule) = &rule {
        rule.check()
            .map_err(|e| Error::input(format!("reverse_search: {e}")))?;
    }
    Ok(Some(rule))
}

/// Runs the match.
///
/// # Errors
/// [`Kind::Input`] for refused meshes, bad landmarks and options; the pipeline's failures as
/// [`Kind::Computation`].
pub fn run(src: TriMesh, tgt: TriMesh, r: &Request) -> Result<Output> {
    // checked for parts too, which do not use it (as the CLI's --config)
    let _ = reverse_rule(r)?;
    if r.partial {
        return crate::partial::run(src, tgt, r);
    }
    let t_all = Instant::now();
    let method = pipeline::Method::from_name(&r.method).ok_or_else(|| {
        Error::input(format!(
            "unknown method {:?} (expected \"spatial\", \"zoomout\", \"fm\", \"fm-icp\", \
             \"idpc\" or \"cpd\")",
            r.method
        ))
    })?;
    let src = load(src, "source", r.on_bad_mesh)?;
    let tgt = load(tgt, "target", r.on_bad_mesh)?;
    let mut popts = pipeline::Options {
        fmap: fmap_options(r),
        ..Default::default()
    };
    // as `match --config`: the continuation's settings first, then an explicit n_eigen caps it
    if let Some(k) = r.spatial_zoomout_k {
        popts.spatial_zoomout_k = k;
    }
    popts.spatial_zoomout_step = r.spatial_zoomout_step;
    if let Some(b) = r.spatial_zoomout_bijective {
        popts.spatial_zoomout_bijective = b;
    }
    if let Some(w) = r.spatial_zoomout_descriptors {
        popts.spatial_zoomout_descriptors = fmap::DescriptorGuide::check_weight(w)
            .map_err(|e| Error::input(format!("spatial_zoomout_descriptors: {e}")))?;
    }
    if let Some(rule) = reverse_rule(r)? {
        popts.reverse_search = rule;
    }
    if let Some(t) = r.spatial_zoomout_guide_max_disagreement {
        if t.is_nan() || t < 0.0 {
            return Err(Error::input(format!(
                "spatial_zoomout_guide_max_disagreement must be a number ≥ 0, got {t}"
            )));
        }
        popts.spatial_zoomout_guide_max_disagreement = Some(t);
    }
    if r.n_eigen.is_some() {
        // an explicit n_eigen is kept (the spatial map's ZoomOut start is continued at most
        // that far)
        popts.keep_n_eigen();
    }
    if let Some(pairs) = &r.landmarks {
        popts.fmap.landmarks = fmap::Landmarks::Given(landmarks(pairs, &src, &tgt)?);
    } else if r.auto_landmarks {
        popts.fmap.landmarks = fmap::Landmarks::Auto(fmap::MatcherOptions::default());
    }
    let spatial = method == pipeline::Method::Spatial;
    if let Some(text) = &r.spatial_options {
        if !spatial {
            return Err(Error::input("spatial_options needs method=\"spatial\""));
        }
        popts.spatial = serde_json::from_str(text).map_err(|e| {
            Error::input(format!(
                "spatial_options: not a SpatialMapOptions JSON object: {e}"
            ))
        })?;
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(r.threads.max(1))
        .build()
        .map_err(|e| Error::new(Kind::Computation, format!("thread pool: {e}")))?;
    let (pair, run) = pool.install(|| -> pipeline::Result<_> {
        let prep = popts.for_methods(&[method], src.mesh.n_vertices().min(tgt.mesh.n_vertices()));
        let pair = pipeline::PreparedPair::new(&src.mesh, &tgt.mesh, &prep.fmap)?;
        let run = pipeline::run_method(&pair.source, &pair.target, method, &popts, None)?;
        Ok((pair, run))
    })?;

    let ids = InputIds::new(&src, &tgt)?;
    let to_original = |map: &[u32]| ids.vertex_map(map);
    let vertex_map = to_original(&run.vertex_map);
    let points = ids.points(&run.points);
    let mut one_to_one = None;
    let mut soft_map = None;
    let mut spatial_report = serde_json::Value::Null;
    if let Some(sm) = &run.spatial {
        one_to_one = Some(to_original(&sm.matched_vertex_map));
        spatial_report = serde_json::to_value(&sm.report)
            .map_err(|e| Error::new(Kind::Computation, e.to_string()))?;
        let omega = sm.soft_map().map_err(|e| {
            Error::new(
                Kind::Computation,
                format!("soft map: {}", crate::errors::one_line(&e)),
            )
        })?;
        let omega = omega.as_ref();
        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..omega.ncols() {
            let col = src.vertex_map[j];
            for (&i, &x) in omega.row_idx_of_col_raw(j).iter().zip(omega.val_of_col(j)) {
                rows.push(tgt.vertex_map[i]);
                cols.push(col);
                vals.push(x);
            }
        }
        soft_map = Some(SoftMap {
            rows,
            cols,
            values: vals,
            shape: (tgt.n_original(), src.n_original()),
        });
    }
    let c = run.fmap.c.as_ref();
    let mut fm = Vec::with_capacity(c.nrows() * c.ncols());
    for i in 0..c.nrows() {
        for j in 0..c.ncols() {
            fm.push(c[(i, j)]);
        }
    }
    let tm = fmap::Timings {
        eigen: pair.eigen_seconds,
        descriptors: pair.descriptor_seconds,
        ..run.timings.clone()
    };
    let report = serde_json::json!({
        "method": run.method.name(),
        "spatial_map": spatial_report,
        "spatial_options": if spatial {
            serde_json::to_value(&popts.spatial).map_err(|e| Error::new(Kind::Computation, e.to_string()))?
        } else {
            serde_json::Value::Null
        },
        "parameters": pipeline::ReportParameters::new(&popts, &pair, r.threads),
        "sparse_matches": run.matches.len(),
        "descriptor_disagreement":
            pipeline::descriptor_disagreement(&pair.source, &pair.target, &run.vertex_map).ok(),
        "descriptor_guide": serde_json::to_value(&run.descriptor_guide)
            .map_err(|e| Error::new(Kind::Computation, e.to_string()))?,
        "reverse_search": serde_json::to_value(&run.reverse_search)
            .map_err(|e| Error::new(Kind::Computation, e.to_string()))?,
        "timings_s": {
            "eigen": tm.eigen,
            "descriptors": tm.descriptors,
            "matching": tm.matching,
            "fm_solve": tm.fm_solve,
            "p2p": tm.p2p,
            "refine": tm.refine,
            "total_pipeline": tm.total(),
            "wall": t_all.elapsed().as_secs_f64(),
        },
        "source_mesh": summary(&src, &pair.source)?,
        "target_mesh": summary(&tgt, &pair.target)?,
    });
    Ok(Output {
        vertex_map,
        points,
        one_to_one,
        soft_map,
        fmap: (fm, c.nrows(), c.ncols()),
        report,
        target: tgt.original,
        region: None,
    })
}
