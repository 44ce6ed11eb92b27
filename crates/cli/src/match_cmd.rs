//! `spatialmaps match SRC TGT --out DIR [--method …]`: validate, match, write the map.

use fmap::search::InitSearch;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use meshio::TriMesh;

mod input;
pub(crate) use input::{Input, bary_output, summary as input_summary, to_original_ids};
use input::{check_size, load, read_init_map, read_landmarks};

/// The matching methods of the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// Functional map (descriptors + Laplacian commutativity), nearest-neighbour point map.
    Fm,
    /// FM refined by ICP.
    FmIcp,
    /// Descriptor commutativity (Nogneng & Ovsjanikov 2017) with orientation preservation.
    Idpc,
    /// Coherent point drift refinement.
    Cpd,
    /// ZoomOut (Melzi et al. 2019).
    Zoomout,
    /// The spatial map (this project's paper): a sparse bijective soft map optimized from ZoomOut,
    /// with sub-vertex correspondences (map.bary). With --partial: the partial spatial map
    /// (eq. 21–23) from partial ZoomOut.
    Spatial,
    /// Partial Functional Maps (Rodolà et al. 2017; --partial only).
    Pfm,
    /// Partial ZoomOut from PFM (--partial only).
    ZoomoutPartial,
}

impl MethodArg {
    fn method(self) -> pipeline::Method {
        match self {
            MethodArg::Fm => pipeline::Method::Fm,
            MethodArg::FmIcp => pipeline::Method::FmIcp,
            MethodArg::Idpc => pipeline::Method::Idpc,
            MethodArg::Cpd => pipeline::Method::Cpd,
            MethodArg::Zoomout => pipeline::Method::ZoomOut,
            MethodArg::Spatial | MethodArg::Pfm | MethodArg::ZoomoutPartial => {
                pipeline::Method::Spatial
            }
        }
    }
}

/// What to do with a mesh that has problems the pipeline cannot take (degenerate or duplicate
/// faces, unreferenced vertices, duplicate vertices that cut the mesh into pieces).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnBadMesh {
    /// Stop with a message naming the problems (default).
    Refuse,
    /// Remove them and weld duplicate vertices (results still refer to the input's vertex ids).
    Repair,
}

/// Arguments of `match`.
#[derive(clap::Args)]
pub struct Args {
    /// Source mesh (each of its vertices gets a point on the target).
    pub(crate) src: PathBuf,
    /// Target mesh.
    pub(crate) tgt: PathBuf,
    /// Output folder: map.txt, report.json (and, for the spatial map, map.bary and
    /// map_one_to_one.txt; PLYs when asked).
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Matching method (default: the spatial map, initialized from ZoomOut).
    #[arg(long, value_enum, default_value_t = MethodArg::Spatial)]
    pub(crate) method: MethodArg,
    /// Functional-map size for fm / fm-icp / idpc / cpd (default 75).
    #[arg(long)]
    pub(crate) k: Option<usize>,
    /// Refuse or repair meshes with degenerate/duplicate faces or unreferenced vertices.
    #[arg(long, value_enum, default_value_t = OnBadMesh::Refuse)]
    pub(crate) on_bad_mesh: OnBadMesh,
    /// Threads (default 1).
    #[arg(long, default_value_t = 1)]
    pub(crate) threads: usize,
    /// JSON file of pipeline settings: n_eigen, k, k_zoomout_start, zoomout_k_final, zoomout_step,
    /// zoomout_bijective_from (ZoomOut's iterations from this size on also fit the inverse
    /// point map, for `--method zoomout` and the spatial map's start alike; default none),
    /// zoomout_sampled_above (vertex count above which ZoomOut is sub-sampled, default 10000),
    /// zoomout_samples (default 3000), zoomout_local_cells (default 24), spatial_zoomout_k (the
    /// size the spatial map's ZoomOut start is continued to, default 150, for which the spatial
    /// map computes 150 eigenpairs unless n_eigen is given; 0: none), spatial_zoomout_step (the
    /// step of that continuation, default zoomout_step), spatial_zoomout_bijective (true or
    /// false, default true: the continuation also fits the inverse point map),
    /// spatial_zoomout_descriptors (the weight of the WKS descriptors in that continuation's
    /// point maps, default 1; 0: the embedding only), spatial_zoomout_guide_max_disagreement (a
    /// number ≥ 0 or null, default 0.08: the continuation is guided only on a pair whose
    /// descriptor disagreement under ZoomOut's map is at most this — the guide helps pairs of
    /// one body in two poses and hurts pairs of different bodies, whose descriptors disagree,
    /// docs/RESULTS.md; null: on every pair; `descriptor_guide` in report.json);
    /// reverse_search (null, or an object with max_margin, default 0.1, and min_disagreement,
    /// default 0.08: the initialization search is run again with its reverse stage when its
    /// margin is below max_margin and the descriptors disagree under ZoomOut's map by more
    /// than min_disagreement — two different bodies; `reverse_search` in report.json; null:
    /// never); and `search`, an object of
    /// the initialization search's options (`fmap::search::SearchOptions`, e.g.
    /// `{"search": {"lift_margin": 0, "extend_margin": 0, "anchor_margin": 0}}` for the first
    /// 66 runs only, or `{"search": {"reverse_margin": 0.1}}` to add the reverse search on every
    /// pair whose margin is below 0.1 (`init_search.reverse` in report.json); keys not
    /// given keep their defaults; `--init-search` still applies on top).
    #[arg(long)]
    pub(crate) config: Option<PathBuf>,
    /// Landmarks: a file of lines `source_vertex target_vertex` (0-based, input ids) used as
    /// landmark-conditioned descriptors in every functional-map solve.
    #[arg(long, conflicts_with = "auto_landmarks")]
    pub(crate) landmarks: Option<PathBuf>,
    /// Find ≈200 sparse landmarks automatically (game-theoretic matcher) and use them.
    #[arg(long)]
    pub(crate) auto_landmarks: bool,
    /// The source is a part of the target, in the same units (paper §4.1): with --method
    /// spatial (default) the partial spatial map (eq. 21–23) from partial ZoomOut, or pfm /
    /// zoomout-partial. Also writes region.txt (the covered region of the target: PFM's
    /// indicator ≥ ½; partial ZoomOut's closed image of its map; the spatial map's closed
    /// image trimmed to the part's area).
    #[arg(long)]
    pub(crate) partial: bool,
    /// Also write source.ply and target.ply coloured to show the map (the source by position, the
    /// target by the source colours pulled through the map).
    #[arg(long)]
    pub(crate) export: bool,
    /// Robust initialization of ZoomOut (and so of the spatial map): `K` enumerates the signs
    /// of the first K − 1 non-constant eigenfunctions (2^(K−1) starts, each refined in two ways,
    /// beside the descriptor-based starts), more = slower and more robust; `off` starts from
    /// the single descriptor-based map, as published. Default 6, extended to the signs of 8 when
    /// the winner's margin is below 0.15 (`init_search.extended` in report.json; K ≥ 8: no
    /// extension), then, below 0.3, the 32 lifted sign starts (`init_search.lifted`), then,
    /// below 0.3, up to 8 anchor-triplet starts (`init_search.anchored`). Landmarks bypass the
    /// search.
    #[arg(long, value_name = "K|off")]
    pub(crate) init_search: Option<InitSearch>,
    /// The spectral method the spatial map starts from (`--method spatial` only; default
    /// zoomout). `idpc` or `fm` is the paper's own setting.
    #[arg(long, value_enum, conflicts_with = "init_map")]
    init: Option<MethodArg>,
    /// Start the spatial map from this map instead (`--method spatial` only): a vertex map
    /// (`.txt`, line i = 0-based target vertex of source vertex i, as `map.txt`) or a
    /// barycentric map (`.bary`, lines `face w0 w1 w2`, as `map.bary`; each point is taken at
    /// its corner of largest weight). Input ids; any tool's output, a learned method's for
    /// example.
    #[arg(long, value_name = "FILE")]
    init_map: Option<PathBuf>,
    /// JSON file of spatial-map options (`coupling::SpatialMapOptions`; fields left out keep
    /// their defaults, e.g. `{"matched_coverage": 0.95, "support": {"radius_edges": 2.0}}`).
    #[arg(long)]
    pub(crate) spatial_options: Option<PathBuf>,
}

/// The initialization search's margin below which `match` says that its winner may be
/// globally wrong: on SHREC'19, 6 of the 8 pairs below it failed (limbs exchanged); on the four
/// benchmark sets 13 of 318 pairs are below it, 2 of them failures (docs/RESULTS.md, "Seated
/// bodies").
const UNCERTAIN_MARGIN: f64 = 0.07;

/// The warning printed (stderr, not with --quiet) when the search's winner (label `winner`)
/// beat the best different candidate by less than [`UNCERTAIN_MARGIN`] (`margin`; `None`:
/// every candidate reached the same map); `reversed`: the adaptive reverse search changed the
/// winner (the margin is then the forward search's, `init_search.margin`).
fn uncertain_search(margin: Option<f64>, winner: &str, reversed: bool) -> Option<String> {
    let m = margin?;
    (m < UNCERTAIN_MARGIN).then(|| {
        let how = if reversed {
            format!(
                "the forward search's best two maps scored only {m:.3} apart, and the search \
                 back from the target chose {winner} (reverse_search and init_search in \
                 report.json)"
            )
        } else {
            format!(
                "a different map scores only {m:.3} worse than the winner ({winner}; \
                 init_search in report.json)"
            )
        };
        format!(
            "warning: the initialization is uncertain: {how}; the map may be globally wrong \
             (limbs exchanged, a mirror): check it (--export), or give --landmarks"
        )
    })
}

/// A stage spinner on a terminal (nothing otherwise or with --quiet).
struct Stages {
    bar: Option<indicatif::ProgressBar>,
    t0: Instant,
}

impl Stages {
    fn new(quiet: bool) -> Stages {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = indicatif::ProgressBar::new_spinner();
            b.enable_steady_tick(std::time::Duration::from_millis(120));
            b
        });
        Stages {
            bar,
            t0: Instant::now(),
        }
    }
    fn stage(&self, msg: &str) {
        if let Some(b) = &self.bar {
            b.set_message(format!("[{:6.1}s] {msg}", self.t0.elapsed().as_secs_f64()));
        }
    }
    fn done(self) {
        if let Some(b) = self.bar {
            b.finish_and_clear();
        }
    }
}

/// The settings of `--config` (and of the flags that override it).
struct Settings {
    /// The spectral pipeline's.
    fmap: fmap::PipelineOptions,
    /// `spatial_zoomout_k`, when given.
    spatial_zoomout_k: Option<usize>,
    /// `spatial_zoomout_step`, when given.
    spatial_zoomout_step: Option<usize>,
    /// `spatial_zoomout_bijective`, when given.
    spatial_zoomout_bijective: Option<bool>,
    /// `reverse_search`, when given (`Some(None)`: given as null).
    reverse_search: Option<Option<pipeline::ReverseRule>>,
    /// `spatial_zoomout_descriptors`, when given.
    spatial_zoomout_descriptors: Option<f64>,
    /// `spatial_zoomout_guide_max_disagreement`, when given (`Some(None)`: given as null).
    spatial_zoomout_guide_max_disagreement: Option<Option<f64>>,
    /// Whether `n_eigen` was given (it is then kept: [`pipeline::Options::keep_n_eigen`]).
    n_eigen_given: bool,
}

fn options(a: &Args) -> Result<Settings> {
    let mut o = fmap::PipelineOptions::default();
    let mut spatial_zoomout_k = None;
    let mut spatial_zoomout_step = None;
    let mut spatial_zoomout_bijective = None;
    let mut reverse_search = None;
    let mut spatial_zoomout_descriptors = None;
    let mut spatial_zoomout_guide_max_disagreement = None;
    let mut n_eigen_given = false;
    if let Some(path) = &a.config {
        let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        let obj = v
            .as_object()
            .with_context(|| format!("{}: expected a JSON object", path.display()))?;
        for (key, val) in obj {
            if key == "search" {
                // the initialization search's options (fmap::search::SearchOptions; the keys
                // not given keep their defaults)
                let so: fmap::search::SearchOptions = serde_json::from_value(val.clone())
                    .with_context(|| format!("{}: `search`", path.display()))?;
                o.search = Some(so);
                continue;
            }
            if key == "reverse_search" {
                let rule = match val {
                    serde_json::Value::Null => None,
                    v => {
                        let r: pipeline::ReverseRule = serde_json::from_value(v.clone())
                            .with_context(|| {
                                format!(
                                    "{}: `reverse_search` must be null or an object with \
                                     max_margin and min_disagreement",
                                    path.display()
                                )
                            })?;
                        r.check().map_err(|e| {
                            anyhow::anyhow!("{}: `reverse_search`: {e}", path.display())
                        })?;
                        Some(r)
                    }
                };
                reverse_search = Some(rule);
                continue;
            }
            if key == "spatial_zoomout_bijective" {
                spatial_zoomout_bijective = Some(val.as_bool().with_context(|| {
                    format!("{}: `{key}` must be true or false", path.display())
                })?);
                continue;
            }
            if key == "spatial_zoomout_descriptors" {
                let w = val
                    .as_f64()
                    .with_context(|| format!("{}: `{key}` must be a number ≥ 0", path.display()))?;
                let w = fmap::DescriptorGuide::check_weight(w)
                    .map_err(|e| anyhow::anyhow!("{}: `{key}`: {e}", path.display()))?;
                spatial_zoomout_descriptors = Some(w);
                continue;
            }
            if key == "spatial_zoomout_guide_max_disagreement" {
                let t = match val {
                    serde_json::Value::Null => None,
                    v => Some(v.as_f64().filter(|t| *t >= 0.0).with_context(|| {
                        format!("{}: `{key}` must be a number ≥ 0 or null", path.display())
                    })?),
                };
                spatial_zoomout_guide_max_disagreement = Some(t);
                continue;
            }
            let n = val.as_u64().with_context(|| {
                format!("{}: `{key}` must be a positive integer", path.display())
            })? as usize;
            match key.as_str() {
                "n_eigen" => {
                    o.n_eigen = n;
                    n_eigen_given = true;
                }
                "k" => o.k = n,
                "k_zoomout_start" => o.k_zoomout_start = n,
                "zoomout_k_final" => o.zoomout.k_final = n,
                "zoomout_step" => o.zoomout.step = n,
                "zoomout_bijective_from" => o.zoomout.bijective_from = Some(n),
                "zoomout_sampled_above" => o.zoomout.sampled_above = n,
                "zoomout_samples" => o.zoomout.n_samples = n,
                "zoomout_local_cells" => o.zoomout.local_cells = n,
                "spatial_zoomout_k" => spatial_zoomout_k = Some(n),
                "spatial_zoomout_step" => spatial_zoomout_step = Some(n),
                other => bail!("{}: unknown setting `{other}`", path.display()),
            }
        }
    }
    if let Some(k) = a.k {
        o.k = k;
    }
    if let Some(i) = a.init_search {
        i.apply(&mut o.search);
    }

    let need = o.k.max(o.zoomout.k_final).max(o.k_zoomout_start);
    if need > o.n_eigen {
        o.n_eigen = need;
    }
    Ok(Settings {
        fmap: o,
        spatial_zoomout_k,
        spatial_zoomout_step,
        spatial_zoomout_bijective,
        reverse_search,
        spatial_zoomout_descriptors,
        spatial_zoomout_guide_max_disagreement,
        n_eigen_given,
    })
}

/// Colour of a point from its position in the unit cube of the bounding box (smooth, distinct
/// across the shape).
pub fn position_colors(mesh: &TriMesh) -> Vec<[u8; 3]> {
    let b = mesh.bounding_box();
    mesh.positions()
        .iter()
        .map(|p| {
            [0, 1, 2].map(|k| {
                let t = (p[k] - b.min[k]) / (b.max[k] - b.min[k]).max(f64::MIN_POSITIVE);
                (40.0 + 215.0 * t.clamp(0.0, 1.0)).round() as u8
            })
        })
        .collect()
}

/// The two PLY files of `--export` (paths and bytes): each target vertex takes the colour of
/// the source vertex whose image is nearest to it (so every target vertex is coloured, and
/// colours show where the map sends each part of the source).
pub fn export(
    dir: &Path,
    src: &TriMesh,
    tgt: &TriMesh,
    map: &[u32],
) -> Result<Vec<(PathBuf, Vec<u8>)>> {
    let cs = position_colors(src);
    let images: Vec<[f64; 3]> = map.iter().map(|&t| tgt.positions()[t as usize]).collect();
    let tree = kiddo::ImmutableKdTree::<f64, 3>::new_from_slice(&images).context("k-d tree")?;
    let ct: Vec<[u8; 3]> = tgt
        .positions()
        .iter()
        .map(|p| {
            let nn = tree
                .query(p)
                .nearest_one::<kiddo::SquaredEuclidean<f64>>()
                .execute();
            cs[nn.item as usize]
        })
        .collect();
    let enc = meshio::PlyEncoding::BinaryLittleEndian;
    let (ps, pt) = (dir.join("source.ply"), dir.join("target.ply"));
    Ok(vec![
        (ps.clone(), meshio::encode_ply(src, Some(&cs), enc, &ps)?),
        (pt.clone(), meshio::encode_ply(tgt, Some(&ct), enc, &pt)?),
    ])
}

/// Runs `match`. Nothing is written until every map is computed; then each output is written
/// atomically (temporary file + rename), report.json last, so an interrupted run (Ctrl-C) leaves
/// no output of its own, partial or complete, except when interrupted within the final writes.
pub fn run(a: Args, quiet: bool) -> Result<()> {
    let t_all = Instant::now();
    let src = load(&a.src, a.on_bad_mesh, quiet)?;
    let tgt = load(&a.tgt, a.on_bad_mesh, quiet)?;
    let settings = options(&a)?;
    let mut opts = settings.fmap;
    check_size(&a.src, &src, &opts)?;
    check_size(&a.tgt, &tgt, &opts)?;
    if let Some(path) = &a.landmarks {
        opts.landmarks = fmap::Landmarks::Given(read_landmarks(path, &src, &tgt)?);
    } else if a.auto_landmarks {
        opts.landmarks = fmap::Landmarks::Auto(fmap::MatcherOptions::default());
    }
    let partial_method = matches!(a.method, MethodArg::Pfm | MethodArg::ZoomoutPartial);
    if a.partial && !matches!(a.method, MethodArg::Spatial) && !partial_method {
        bail!("--partial needs --method spatial, pfm or zoomout-partial");
    }
    if partial_method && !a.partial {
        bail!(
            "--method pfm and zoomout-partial need --partial (the source is a part of the target)"
        );
    }
    if a.partial {
        return crate::partial_cmd::run(&a, &src, &tgt, opts, quiet, t_all);
    }
    let method = a.method.method();
    let spatial = match &a.spatial_options {
        Some(path) => {
            if a.method != MethodArg::Spatial {
                bail!("--spatial-options needs --method spatial");
            }
            let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
            serde_json::from_str(&text).with_context(|| {
                format!("{}: not a SpatialMapOptions JSON object", path.display())
            })?
        }
        None => coupling::SpatialMapOptions::default(),
    };
    if (a.init.is_some() || a.init_map.is_some()) && a.method != MethodArg::Spatial {
        bail!(
            "--init and --init-map choose the start of the spatial map: they need --method spatial"
        );
    }
    let spatial_init = match a.init {
        None => pipeline::SpatialInit::default(),
        Some(MethodArg::Spatial) => bail!(
            "--init spatial: the spatial map starts from a spectral method (fm, fm-icp, idpc, cpd or zoomout)"
        ),
        Some(m) => pipeline::SpatialInit(m.method().spectral()),
    };
    let init_map = match &a.init_map {
        Some(path) => Some(read_init_map(path, &src, &tgt)?),
        None => None,
    };
    let mut popts = pipeline::Options {
        fmap: opts,
        spatial,
        spatial_init,
        ..Default::default()
    };
    if let Some(k) = settings.spatial_zoomout_k {
        popts.spatial_zoomout_k = k;
    }
    popts.spatial_zoomout_step = settings.spatial_zoomout_step;
    if let Some(r) = settings.reverse_search {
        popts.reverse_search = r;
    }
    if let Some(b) = settings.spatial_zoomout_bijective {
        popts.spatial_zoomout_bijective = b;
    }
    if let Some(w) = settings.spatial_zoomout_descriptors {
        popts.spatial_zoomout_descriptors = w;
    }
    if let Some(t) = settings.spatial_zoomout_guide_max_disagreement {
        popts.spatial_zoomout_guide_max_disagreement = t;
    }
    if settings.n_eigen_given {
        popts.keep_n_eigen();
    }
    // the eigenpairs of the pair: raised for the spatial map's continued ZoomOut start; a map
    // of --init-map starts the spatial map as it is
    let prep = if init_map.is_some() {
        popts.clone()
    } else {
        popts.for_methods(&[method], src.mesh.n_vertices().min(tgt.mesh.n_vertices()))
    };
    let need = crate::resources::estimate(
        src.mesh.n_vertices(),
        tgt.mesh.n_vertices(),
        &prep.fmap,
        method == pipeline::Method::Spatial,
    );
    if let Some(avail) = crate::resources::available()?
        && need > avail
    {
        bail!(
            "matching {} ({} vertices) to {} ({} vertices) needs about {} of memory, but {} \
             is available; use coarser meshes (e.g. `cargo xtask resample`), fewer \
             eigenfunctions (--config with a smaller n_eigen), or a larger machine",
            a.src.display(),
            src.mesh.n_vertices(),
            a.tgt.display(),
            tgt.mesh.n_vertices(),
            crate::resources::human(need),
            crate::resources::human(avail)
        );
    }
    let stages = Stages::new(quiet);
    stages.stage("eigenbases and descriptors");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.max(1))
        .build()?;
    let (pair, mut run) = pool.install(|| -> Result<_, pipeline::PipelineError> {
        let pair = pipeline::PreparedPair::new(&src.mesh, &tgt.mesh, &prep.fmap)?;
        // the spatial map starts from the map of --init-map, or from ZoomOut (continued) or the
        // method of --init; its own stage runs below, with the progress display
        let run = match (&init_map, method) {
            (Some(map), _) => {
                pipeline::run_from_point_map(&pair.source, &pair.target, map.clone(), &popts)?
            }
            (None, pipeline::Method::Spatial) => {
                pipeline::spatial_start(&pair.source, &pair.target, &popts)?
            }
            (None, m) => pipeline::run_method(&pair.source, &pair.target, m, &popts, None)?,
        };
        Ok((pair, run))
    })?;
    for (path, shape) in [(&a.src, &pair.source), (&a.tgt, &pair.target)] {
        if let (Some(why), false) = (&shape.laplacian_reason, quiet) {
            eprintln!(
                "note: {}: the robust Laplacian is used: {why}",
                path.display()
            );
        }
    }
    if !quiet
        && let Some(r) = &run.init_search
        && let Some(note) = uncertain_search(
            r.margin,
            &r.candidates[r.winner].label,
            run.reverse_search.as_ref().is_some_and(|c| c.changed),
        )
    {
        eprintln!("{note}");
    }
    let mut spatial_report = serde_json::Value::Null;
    if method == pipeline::Method::Spatial {
        stages.stage("spatial map (FISTA)");
        let bar = stages.bar.clone();
        let mut progress = |l: &optim::IterLog| {
            if let Some(b) = &bar {
                b.set_message(format!(
                    "spatial map: iteration {} energy {:.4e}",
                    l.iter, l.energy
                ));
            }
        };
        run = pool.install(|| {
            pipeline::spatial_from(
                &pair.source,
                &pair.target,
                &run,
                &popts.fmap,
                &popts.spatial,
                Some(&mut progress),
            )
        })?;
    }
    // every output, computed before anything is written
    let mut outputs: Vec<(PathBuf, Vec<u8>)> = Vec::new();
    if let Some(sm) = &run.spatial {
        outputs.push(bary_output(&src, &tgt, &sm.sub_vertex_map, &a.out)?);
        spatial_report = serde_json::to_value(&sm.report)?;
        let one_to_one = to_original_ids(&src, &tgt, &sm.matched_vertex_map)?;
        outputs.push((
            a.out.join("map_one_to_one.txt"),
            meshio::gt::format_vertex_map(&one_to_one).into_bytes(),
        ));
    }
    let vertex_map = &run.vertex_map;
    stages.stage("writing");
    let map = to_original_ids(&src, &tgt, vertex_map)?;
    outputs.push((
        a.out.join("map.txt"),
        meshio::gt::format_vertex_map(&map).into_bytes(),
    ));
    if a.export {
        outputs.extend(export(&a.out, &src.original, &tgt.original, &map)?);
    }
    stages.done();
    let tm = fmap::Timings {
        eigen: pair.eigen_seconds,
        descriptors: pair.descriptor_seconds,
        ..run.timings.clone()
    };
    let report = serde_json::json!({
        "source": a.src.display().to_string(),
        "target": a.tgt.display().to_string(),
        "method": run.method.name(),
        "spatial_map": spatial_report,
        "spatial_init": match (&a.init_map, method) {
            (Some(p), _) => serde_json::json!({ "map": p.display().to_string() }),
            (None, pipeline::Method::Spatial) => serde_json::json!(popts.spatial_init.0.name()),
            _ => serde_json::Value::Null,
        },
        "spatial_options": if method == pipeline::Method::Spatial {
            serde_json::to_value(&popts.spatial)?
        } else {
            serde_json::Value::Null
        },
        "map": "map.txt: line i = 0-based target vertex matched to source vertex i (input ids)",
        "parameters": pipeline::ReportParameters::new(&popts, &pair, a.threads),
        "sparse_matches": run.matches.len(),
        "init_search": serde_json::to_value(&run.init_search)?,
        "descriptor_disagreement":
            pipeline::descriptor_disagreement(&pair.source, &pair.target, &run.vertex_map).ok(),
        "descriptor_guide": serde_json::to_value(&run.descriptor_guide)?,
        "reverse_search": serde_json::to_value(&run.reverse_search)?,
        "memory_estimate_bytes": need,
        "peak_resident_bytes": crate::resources::peak_resident(),
        "timings_s": {
            "eigen": tm.eigen,
            "descriptors": tm.descriptors,
            "matching": tm.matching,
            "fm_solve": tm.fm_solve,
            "init_search": run.init_search.as_ref().map(|r| r.seconds),
            "p2p": tm.p2p,
            "refine": tm.refine,
            "total_pipeline": tm.total(),
            "wall": t_all.elapsed().as_secs_f64(),
        },
        "source_mesh": input::summary(&src, &pair.source),
        "target_mesh": input::summary(&tgt, &pair.target),
    });
    let text = serde_json::to_string_pretty(&report)? + "\n";
    outputs.push((a.out.join("report.json"), text.into_bytes()));
    std::fs::create_dir_all(&a.out).with_context(|| a.out.display().to_string())?;
    for (path, bytes) in &outputs {
        meshio::write_atomic(path, bytes)?;
    }
    if !quiet {
        eprintln!(
            "{}: {} → {} in {:.1} s; wrote {}",
            run.method.name(),
            a.src.display(),
            a.tgt.display(),
            t_all.elapsed().as_secs_f64(),
            a.out.join("map.txt").display()
        );
        if let Some(sm) = &run.spatial {
            eprintln!(
                "  arg-max vertex map covers {:.1} % of the target's vertices; the one-to-one map \
                 ({}) covers {:.1} %, the sub-vertex map is in {}",
                100.0 * eval::vertex_coverage(&sm.vertex_map, tgt.mesh.n_vertices()),
                a.out.join("map_one_to_one.txt").display(),
                100.0 * sm.report.matched_coverage,
                a.out.join("map.bary").display()
            );
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{UNCERTAIN_MARGIN, uncertain_search};

    #[test]
    fn a_small_margin_is_reported_and_a_large_one_is_not() {
        for reversed in [false, true] {
            assert_eq!(uncertain_search(None, "descriptors", reversed), None);
            assert_eq!(
                uncertain_search(Some(UNCERTAIN_MARGIN), "descriptors", reversed),
                None
            );
            assert_eq!(uncertain_search(Some(0.5), "descriptors", reversed), None);
            let note = uncertain_search(Some(0.007), "signs++-+--+", reversed).unwrap();
            assert!(
                note.contains("0.007") && note.contains("signs++-+--+"),
                "{note}"
            );
            assert!(
                note.starts_with("warning: ") && note.contains("--landmarks"),
                "{note}"
            );
            assert_eq!(note.contains("reverse_search"), reversed, "{note}");
        }
    }
}
