//! `spatialmaps match SRC TGT --out DIR [--method …]`: validate, match, write the map.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use meshio::{MeshReport, RepairOptions, TriMesh};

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
    /// with sub-vertex correspondences (map.bary).
    Spatial,
}

impl MethodArg {
    fn method(self) -> pipeline::Method {
        match self {
            MethodArg::Fm => pipeline::Method::Fm,
            MethodArg::FmIcp => pipeline::Method::FmIcp,
            MethodArg::Idpc => pipeline::Method::Idpc,
            MethodArg::Cpd => pipeline::Method::Cpd,
            MethodArg::Zoomout => pipeline::Method::ZoomOut,
            MethodArg::Spatial => pipeline::Method::Spatial,
        }
    }
}

/// What to do with a mesh that has problems the pipeline cannot take (degenerate or duplicate
/// faces, unreferenced vertices).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnBadMesh {
    /// Stop with a message naming the problems (default).
    Refuse,
    /// Remove them (results still refer to the input's vertex ids).
    Repair,
}

/// Arguments of `match`.
#[derive(clap::Args)]
pub struct Args {
    /// Source mesh (each of its vertices gets a point on the target).
    src: PathBuf,
    /// Target mesh.
    tgt: PathBuf,
    /// Output folder: map.txt, report.json (and, for the spatial map, map.bary and
    /// map_one_to_one.txt; PLYs when asked).
    #[arg(long)]
    out: PathBuf,
    /// Matching method (default: the spatial map, initialized from ZoomOut).
    #[arg(long, value_enum, default_value_t = MethodArg::Spatial)]
    method: MethodArg,
    /// Functional-map size for fm / fm-icp / idpc / cpd (default 75).
    #[arg(long)]
    k: Option<usize>,
    /// Refuse or repair meshes with degenerate/duplicate faces or unreferenced vertices.
    #[arg(long, value_enum, default_value_t = OnBadMesh::Refuse)]
    on_bad_mesh: OnBadMesh,
    /// Threads (default 1).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// JSON file of pipeline settings: n_eigen, k, k_zoomout_start, zoomout_k_final, zoomout_step.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Landmarks: a file of lines `source_vertex target_vertex` (0-based, input ids) used as
    /// landmark-conditioned descriptors in every functional-map solve.
    #[arg(long, conflicts_with = "auto_landmarks")]
    landmarks: Option<PathBuf>,
    /// Find ≈200 sparse landmarks automatically (game-theoretic matcher) and use them.
    #[arg(long)]
    auto_landmarks: bool,
    /// The source is a part of the target (spatial map only): relax the target-side marginal
    /// (paper §4.1, eq. 21–23).
    #[arg(long)]
    partial: bool,
    /// Also write source.ply and target.ply coloured to show the map (the source by position, the
    /// target by the source colours pulled through the map).
    #[arg(long)]
    export: bool,
    /// JSON file of spatial-map options (`coupling::SpatialMapOptions`; fields left out keep
    /// their defaults, e.g. `{"matched_coverage": 0.95, "support": {"radius_edges": 2.0}}`).
    #[arg(long)]
    spatial_options: Option<PathBuf>,
}

/// A validated (possibly repaired) input mesh and the way back to the user's ids.
struct Input {
    mesh: TriMesh,
    /// `vertex_map[new] = original`, identity when nothing was repaired.
    vertex_map: Vec<u32>,
    n_original: usize,
    /// The mesh as read (before any repair).
    original: TriMesh,
    /// `face_map[new] = original` face, identity when nothing was repaired.
    face_map: Vec<u32>,
    report: MeshReport,
    repaired: bool,
}

fn load(path: &Path, on_bad: OnBadMesh, quiet: bool) -> Result<Input> {
    let mesh = meshio::read_mesh(path)?;
    let report = MeshReport::of(&mesh);
    let blocking = report.degenerate_faces.count
        + report.duplicate_faces.count
        + report.unreferenced_vertices.count;
    let n_original = mesh.n_vertices();
    if blocking == 0 {
        if !quiet && !report.problems().is_empty() {
            eprintln!(
                "note: {}: {} (matching anyway)",
                path.display(),
                report.problems().join("; ")
            );
        }
        return Ok(Input {
            vertex_map: (0..n_original as u32).collect(),
            original: mesh.clone(),
            face_map: (0..mesh.n_faces() as u32).collect(),
            mesh,
            n_original,
            report,
            repaired: false,
        });
    }
    match on_bad {
        OnBadMesh::Refuse => bail!(
            "{}: {} — rerun with --on-bad-mesh repair to remove them",
            path.display(),
            report.problems().join("; ")
        ),
        OnBadMesh::Repair => {
            let rep = meshio::repair(&mesh, &RepairOptions::default())?;
            if !quiet {
                eprintln!(
                    "repaired {}: {} → {} vertices, {} → {} faces",
                    path.display(),
                    mesh.n_vertices(),
                    rep.mesh.n_vertices(),
                    mesh.n_faces(),
                    rep.mesh.n_faces()
                );
            }
            Ok(Input {
                mesh: rep.mesh,
                vertex_map: rep.vertex_map,
                face_map: rep.face_map,
                original: mesh,
                n_original,
                report,
                repaired: true,
            })
        }
    }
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

fn read_landmarks(path: &Path, src: &Input, tgt: &Input) -> Result<Vec<(u32, u32)>> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    let inv = |inp: &Input| {
        let mut m = vec![None; inp.n_original];
        for (new, &old) in inp.vertex_map.iter().enumerate() {
            m[old as usize] = Some(new as u32);
        }
        m
    };
    let (is, it) = (inv(src), inv(tgt));
    let mut out = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.split('#').next().unwrap_or("").trim();
        if line.is_empty() {
            continue;
        }
        let v: Vec<&str> = line.split_whitespace().collect();
        let parse = |t: Option<&&str>| t.and_then(|t| t.parse::<usize>().ok());
        let (Some(a), Some(b)) = (parse(v.first()), parse(v.get(1))) else {
            bail!(
                "{}:{}: expected `source_vertex target_vertex`",
                path.display(),
                k + 1
            );
        };
        let (Some(Some(na)), Some(Some(nb))) = (is.get(a), it.get(b)) else {
            bail!(
                "{}:{}: vertex out of range or removed by repair ({} source, {} target vertices)",
                path.display(),
                k + 1,
                src.n_original,
                tgt.n_original
            );
        };
        out.push((*na, *nb));
    }
    if out.is_empty() {
        bail!("{}: no landmark pairs", path.display());
    }
    Ok(out)
}

fn options(a: &Args) -> Result<fmap::PipelineOptions> {
    let mut o = fmap::PipelineOptions::default();
    if let Some(path) = &a.config {
        let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
        let v: serde_json::Value =
            serde_json::from_str(&text).with_context(|| format!("{}: not JSON", path.display()))?;
        let obj = v
            .as_object()
            .with_context(|| format!("{}: expected a JSON object", path.display()))?;
        for (key, val) in obj {
            let n = val.as_u64().with_context(|| {
                format!("{}: `{key}` must be a positive integer", path.display())
            })? as usize;
            match key.as_str() {
                "n_eigen" => o.n_eigen = n,
                "k" => o.k = n,
                "k_zoomout_start" => o.k_zoomout_start = n,
                "zoomout_k_final" => o.zoomout.k_final = n,
                "zoomout_step" => o.zoomout.step = n,
                other => bail!("{}: unknown setting `{other}`", path.display()),
            }
        }
    }
    if let Some(k) = a.k {
        o.k = k;
    }
    let need = o.k.max(o.zoomout.k_final).max(o.k_zoomout_start);
    if need > o.n_eigen {
        o.n_eigen = need;
    }
    Ok(o)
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

/// Writes the two PLY files of `--export`: each target vertex takes the colour of the source
/// vertex whose image is nearest to it (so every target vertex is coloured, and colours show
/// where the map sends each part of the source).
pub fn export(dir: &Path, src: &TriMesh, tgt: &TriMesh, map: &[u32]) -> Result<()> {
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
    meshio::write_ply(
        src,
        Some(&cs),
        meshio::PlyEncoding::BinaryLittleEndian,
        dir.join("source.ply"),
    )?;
    meshio::write_ply(
        tgt,
        Some(&ct),
        meshio::PlyEncoding::BinaryLittleEndian,
        dir.join("target.ply"),
    )?;
    Ok(())
}

/// For every original source vertex, the kept (repaired-mesh) vertex that stands for it: itself,
/// or for a removed vertex the nearest kept vertex in space.
fn kept_index_of_original(src: &Input) -> Result<Vec<u32>> {
    if !src.repaired {
        return Ok((0..src.n_original as u32).collect());
    }
    let original = src.original.positions();
    let tree = kiddo::ImmutableKdTree::<f64, 3>::new_from_slice(src.mesh.positions())
        .context("k-d tree")?;
    let mut inv = vec![None; src.n_original];
    for (new, &old) in src.vertex_map.iter().enumerate() {
        inv[old as usize] = Some(new as u32);
    }
    Ok((0..src.n_original)
        .map(|v| {
            inv[v].unwrap_or_else(|| {
                tree.query(&original[v])
                    .nearest_one::<kiddo::SquaredEuclidean<f64>>()
                    .execute()
                    .item
            })
        })
        .collect())
}

/// The map on the user's original ids: every original source vertex gets the (original) target
/// vertex of the kept source vertex that stands for it.
fn to_original_ids(src: &Input, tgt: &Input, map: &[u32]) -> Result<Vec<u32>> {
    Ok(kept_index_of_original(src)?
        .iter()
        .map(|&k| tgt.vertex_map[map[k as usize] as usize])
        .collect())
}

/// Runs `match`.
pub fn run(a: Args, quiet: bool) -> Result<()> {
    let t_all = Instant::now();
    std::fs::create_dir_all(&a.out).with_context(|| a.out.display().to_string())?;
    let src = load(&a.src, a.on_bad_mesh, quiet)?;
    let tgt = load(&a.tgt, a.on_bad_mesh, quiet)?;
    let mut opts = options(&a)?;
    if let Some(path) = &a.landmarks {
        opts.landmarks = fmap::Landmarks::Given(read_landmarks(path, &src, &tgt)?);
    } else if a.auto_landmarks {
        opts.landmarks = fmap::Landmarks::Auto(fmap::MatcherOptions::default());
    }
    if a.partial && a.method != MethodArg::Spatial {
        bail!("--partial needs --method spatial");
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
    let mut popts = pipeline::Options {
        fmap: opts,
        spatial,
    };
    if a.partial {
        popts.spatial.constraints = coupling::Constraints::Partial;
    }
    let opts = &popts.fmap;
    let stages = Stages::new(quiet);
    stages.stage("eigenbases and descriptors");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.max(1))
        .build()?;
    // the spatial map starts from ZoomOut
    let spectral = match method {
        pipeline::Method::Spatial => pipeline::Method::ZoomOut,
        m => m,
    };
    let (pair, mut run) = pool.install(|| -> Result<_, pipeline::PipelineError> {
        let pair = pipeline::PreparedPair::new(&src.mesh, &tgt.mesh, &popts.fmap)?;
        let run = pipeline::run_method(&pair.source, &pair.target, spectral, &popts, None)?;
        Ok((pair, run))
    })?;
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
            pipeline::spatial_from_zoomout(
                &pair.source,
                &pair.target,
                &run,
                &popts.spatial,
                Some(&mut progress),
            )
        })?;
    }
    if let Some(sm) = &run.spatial {
        // sub-vertex map on the input ids: faces of the (repaired) target → original faces;
        // removed source vertices take the point of the nearest kept vertex
        let pts: Vec<meshio::SurfacePoint> = kept_index_of_original(&src)?
            .iter()
            .map(|&v| match sm.sub_vertex_map[v as usize] {
                meshio::SurfacePoint::Face { face, bary } => meshio::SurfacePoint::Face {
                    face: tgt.face_map[face as usize],
                    bary,
                },
                meshio::SurfacePoint::Vertex(t) => {
                    meshio::SurfacePoint::Vertex(tgt.vertex_map[t as usize])
                }
            })
            .collect();
        let topo = tgt.original.topology();
        meshio::gt::write_bary_map(a.out.join("map.bary"), &pts, tgt.original.faces(), |v| {
            topo.vertex_faces(v as usize).first().copied()
        })?;
        spatial_report = serde_json::to_value(&sm.report)?;
        let one_to_one = to_original_ids(&src, &tgt, &sm.matched_vertex_map)?;
        meshio::gt::write_vertex_map(a.out.join("map_one_to_one.txt"), &one_to_one)?;
    }
    let vertex_map = &run.vertex_map;
    stages.stage("writing");
    let map = to_original_ids(&src, &tgt, vertex_map)?;
    meshio::gt::write_vertex_map(a.out.join("map.txt"), &map)?;
    if a.export {
        export(&a.out, &src.original, &tgt.original, &map)?;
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
        "spatial_options": if method == pipeline::Method::Spatial {
            serde_json::to_value(&popts.spatial)?
        } else {
            serde_json::Value::Null
        },
        "map": "map.txt: line i = 0-based target vertex matched to source vertex i (input ids)",
        "parameters": {
            "n_eigen": opts.n_eigen,
            "k": opts.k,
            "k_zoomout_start": opts.k_zoomout_start,
            "zoomout_k_final": opts.zoomout.k_final,
            "zoomout_step": opts.zoomout.step,
            "threads": a.threads,
        },
        "sparse_matches": run.matches.len(),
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
        "source_mesh": {"vertices": src.n_original, "repaired": src.repaired, "problems": src.report.problems()},
        "target_mesh": {"vertices": tgt.n_original, "repaired": tgt.repaired, "problems": tgt.report.problems()},
    });
    crate::write_json(&a.out.join("report.json"), &report)?;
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
