//! `spatialmaps eval SRC TGT --map FILE (--gt-identity | --gt-vts A B | --gt-map F | --gt-bary F)`.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use meshio::gt::{self, Base};
use meshio::{Correspondence, SurfacePoint, TriMesh};

/// Arguments of `eval`.
#[derive(clap::Args)]
#[command(group(clap::ArgGroup::new("truth").required(true).args(["gt_identity", "gt_vts", "gt_map", "gt_bary"])))]
pub struct Args {
    /// Source mesh.
    src: PathBuf,
    /// Target mesh.
    tgt: PathBuf,
    /// The map to score: a vertex list (line i = target vertex of source vertex i) or, with the
    /// extension `.bary`, lines `face w0 w1 w2` (sub-vertex points on the target).
    #[arg(long)]
    map: PathBuf,
    /// Indices in the map file are 1-based (MATLAB tools); default 0-based (this project, numpy).
    #[arg(long)]
    map_one_based: bool,
    /// Ground truth: same vertex ids (TOSCA, SCAPE).
    #[arg(long)]
    gt_identity: bool,
    /// Ground truth: template files A.vts B.vts (1-based; line k of A.vts ↔ line k of B.vts).
    #[arg(long, num_args = 2, value_names = ["A_VTS", "B_VTS"])]
    gt_vts: Option<Vec<PathBuf>>,
    /// Ground truth: a vertex list, line v = target vertex of source vertex v (SHREC'19 i_j.txt).
    #[arg(long)]
    gt_map: Option<PathBuf>,
    /// Ground truth: barycentric lines `face w0 w1 w2` per source vertex (SHREC'16 baryc_gt).
    #[arg(long)]
    gt_bary: Option<PathBuf>,
    /// Indices in --gt-map / --gt-bary are 0-based (default 1-based, as the SHREC files).
    #[arg(long)]
    gt_zero_based: bool,
    /// Symmetric ground truth for "symmetry allowed" figures: B.sym.vts with --gt-vts, or a
    /// file of the same kind as --gt-map / --gt-bary.
    #[arg(long)]
    sym: Option<PathBuf>,
    /// Where to write the JSON report (`-` for standard output).
    #[arg(long)]
    json: PathBuf,
    /// Also draw the cumulative error curves as SVG.
    #[arg(long)]
    svg: Option<PathBuf>,
    /// Also write the source mesh as a PLY coloured by each vertex's error against the direct
    /// truth, as `spatialmaps view` colours it (pale yellow 0 → dark red at --error-max and
    /// above; a vertex without a ground-truth point takes its neighbours' mean, up to 8 rings,
    /// grey beyond), to see where the map is wrong (render it with `cargo xtask render`, or
    /// open it in MeshLab).
    #[arg(long, value_name = "PLY")]
    error_ply: Option<PathBuf>,
    /// Top of the colour scale of --error-ply, in the normalized error units of the report
    /// (default 0.1, as `view`; 0.08 is the failure threshold of docs/RESULTS.md).
    #[arg(long, value_name = "E", default_value_t = 0.1, requires = "error_ply")]
    error_max: f64,
}

/// Reads a map to score or show: a vertex list, or with the extension `.bary` sub-vertex points.
pub fn read_map(
    path: &Path,
    one_based: bool,
    n_src: usize,
    tgt: &TriMesh,
) -> Result<Vec<SurfacePoint>> {
    let base = if one_based { Base::One } else { Base::Zero };
    let c = if path.extension().is_some_and(|e| e == "bary") {
        gt::read_bary_map(path, base, n_src, tgt.n_faces())?
    } else {
        gt::read_vertex_list_map(path, base, n_src, tgt.n_vertices())?
    };
    Ok(c.target)
}

/// Ground truth as the command line gives it (`eval`, `view`): exactly one of the options.
pub struct TruthFiles<'a> {
    /// `--gt-identity`.
    pub identity: bool,
    /// `--gt-vts A.vts B.vts`.
    pub vts: Option<&'a [PathBuf]>,
    /// `--gt-map FILE`.
    pub map: Option<&'a Path>,
    /// `--gt-bary FILE`.
    pub bary: Option<&'a Path>,
    /// `--gt-zero-based`.
    pub zero_based: bool,
    /// `--sym FILE`.
    pub sym: Option<&'a Path>,
}

impl TruthFiles<'_> {
    /// Whether any ground truth was given.
    pub fn given(&self) -> bool {
        self.identity || self.vts.is_some() || self.map.is_some() || self.bary.is_some()
    }

    /// Reads the direct and (if given) symmetric ground truth between `src` and `tgt`.
    pub fn read(
        &self,
        src: &TriMesh,
        tgt: &TriMesh,
    ) -> Result<(Correspondence, Option<Correspondence>)> {
        let gt_base = if self.zero_based {
            Base::Zero
        } else {
            Base::One
        };
        Ok(if self.identity {
            if self.sym.is_some() {
                bail!("--sym needs --gt-vts, --gt-map or --gt-bary");
            }
            (gt::identity(src.n_vertices(), tgt.n_vertices())?, None)
        } else if let Some(v) = self.vts {
            let av = gt::read_vts(&v[0], src.n_vertices())?;
            let bv = gt::read_vts(&v[1], tgt.n_vertices())?;
            let sym = match self.sym {
                Some(s) => Some(gt::from_vts(&av, &gt::read_vts(s, tgt.n_vertices())?)?),
                None => None,
            };
            (gt::from_vts(&av, &bv)?, sym)
        } else if let Some(m) = self.map {
            let rd =
                |p: &Path| gt::read_vertex_list_map(p, gt_base, src.n_vertices(), tgt.n_vertices());
            (rd(m)?, self.sym.map(rd).transpose()?)
        } else if let Some(b) = self.bary {
            let rd = |p: &Path| gt::read_bary_map(p, gt_base, src.n_vertices(), tgt.n_faces());
            (rd(b)?, self.sym.map(rd).transpose()?)
        } else {
            bail!("no ground truth given")
        })
    }
}

/// Runs `eval`.
pub fn run(a: Args, quiet: bool) -> Result<()> {
    if !(a.error_max.is_finite() && a.error_max > 0.0) {
        bail!(
            "--error-max must be a positive number (got {})",
            a.error_max
        );
    }
    let src = meshio::read_mesh(&a.src)?;
    let tgt = meshio::read_mesh(&a.tgt)?;
    let map = read_map(&a.map, a.map_one_based, src.n_vertices(), &tgt)?;
    let (direct, sym) = TruthFiles {
        identity: a.gt_identity,
        vts: a.gt_vts.as_deref(),
        map: a.gt_map.as_deref(),
        bary: a.gt_bary.as_deref(),
        zero_based: a.gt_zero_based,
        sym: a.sym.as_deref(),
    }
    .read(&src, &tgt)?;
    let t0 = std::time::Instant::now();
    let ev = eval::Evaluator::new(&tgt);
    let r = eval::evaluate_pair(&ev, &src, &map, &direct, sym.as_ref())?;
    let seconds = t0.elapsed().as_secs_f64();
    if let Some(ply) = &a.error_ply {
        // the colours of `spatialmaps view`'s error field, on the scale given here
        let errors = crate::view::vertex_errors(&src, &ev, &map, &direct)?;
        let colors = crate::view::error_colors(&errors, a.error_max);
        let enc = meshio::PlyEncoding::BinaryLittleEndian;
        meshio::write_atomic(ply, &meshio::encode_ply(&src, Some(&colors), enc, ply)?)?;
    }
    let out = serde_json::json!({
        "source": a.src.display().to_string(),
        "target": a.tgt.display().to_string(),
        "map": a.map.display().to_string(),
        "points": direct.len(),
        "normalization": "geodesic distance on the target / sqrt(target area)",
        "mean": r.direct.mean,
        "median": r.direct.median,
        "sym_allowed_mean": r.best_mean,
        "picked": r.picked,
        "coverage": r.quality.as_ref().map(|q| q.coverage_vertices),
        "seconds": seconds,
        "evaluation": r,
    });
    crate::write_json(&a.json, &out)?;
    if let Some(svg) = &a.svg {
        let mut curves = vec![("direct".to_string(), &r.direct.curve)];
        if let Some(s) = &r.symmetric {
            curves.push(("symmetric truth".to_string(), &s.curve));
        }
        let title = format!(
            "{} → {}",
            a.src.file_stem().unwrap_or_default().to_string_lossy(),
            a.tgt.file_stem().unwrap_or_default().to_string_lossy()
        );
        meshio::write_atomic(svg, eval::svg::curves(&title, &curves).as_bytes())?;
    }
    if !quiet && a.json.as_os_str() != "-" {
        eprintln!(
            "mean error {:.4} (median {:.4}, symmetry allowed {:.4}) over {} points in {seconds:.2} s",
            r.direct.mean,
            r.direct.median,
            r.best_mean,
            direct.len()
        );
    }
    Ok(())
}
