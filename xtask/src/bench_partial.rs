//! `cargo xtask bench-partial`: PFM, partial ZoomOut and the partial spatial map on every cuts
//! and holes part of a SHREC'16-layout folder (`cargo xtask make-partial` writes one; the real
//! SHREC'16 Partial Correspondence data has the same layout: `--layout shrec16`).
//!
//! Layout read: `null/<class>.off`; `cuts/` and `holes/` with `<kind>_<class>_shape_<k>.off` and
//! `.baryc_gt` (line a: 1-based face of the null and three barycentric weights: the true point
//! of part vertex a). The true covered region of the null is the `.region` file when present
//! (make-partial), otherwise (`shrec16`) the null vertices nearest to the true points, closed by
//! two rings ([`fmap::partial::region_from_map`]).
//!
//! Scores per pair and method: mean and median geodesic error on the whole / √(area of the
//! whole), the cumulative curve, the IoU of the method's covered region with the true one, the
//! seconds per stage. Output in `--out`: `pairs.json`, `summary.md` (tables per kind and in
//! total, pairwise win counts), `curves.svg`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use meshio::gt::{self, Base};
use meshio::{SurfacePoint, TriMesh};
use pipeline::partial::{PartialMethod, PartialOptions, run_partial};
use rayon::prelude::*;
use serde::Serialize;

/// The data layout.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Layout {
    /// `cargo xtask make-partial` output (SHREC'16 layout plus `.region` files).
    Generated,
    /// The SHREC'16 Partial Correspondence layout (null/, cuts/, holes/, .baryc_gt).
    Shrec16,
}

/// Arguments of `bench-partial`.
#[derive(clap::Args)]
pub struct Args {
    /// Data folder (null/, cuts/, holes/).
    #[arg(long)]
    data: PathBuf,
    /// Layout of the data folder.
    #[arg(long, value_enum, default_value_t = Layout::Generated)]
    layout: Layout,
    /// Kinds to run.
    #[arg(long, value_delimiter = ',', default_values_t = vec!["cuts".to_string(), "holes".to_string()])]
    kinds: Vec<String>,
    /// Only the first N parts of each kind.
    #[arg(long)]
    limit: Option<usize>,
    /// Pairs processed at once (each single-threaded).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// What the spatial map starts from: zoomout (partial ZoomOut, default) or pfm.
    #[arg(long, default_value = "zoomout")]
    spatial_init: String,
    /// JSON file of spatial-map options (`coupling::SpatialMapOptions`).
    #[arg(long)]
    spatial_options: Option<PathBuf>,
    /// JSON file of PFM options (`fmap::partial::PfmOptions`).
    #[arg(long)]
    pfm_options: Option<PathBuf>,
    /// JSON file of partial ZoomOut options (`fmap::partial::PartialZoomOutOptions`; its
    /// `region_rings` is also the spatial map's, its `trim_to_area` only partial ZoomOut's:
    /// see `--spatial-trim-to-area`), e.g. `{"trim_to_area": true}`.
    #[arg(long)]
    zoomout_options: Option<PathBuf>,
    /// The spatial map's region: the closed image trimmed to the part's area (`true`, the
    /// default, `PartialOptions::spatial_trim_to_area`) or the closed image (`false`).
    #[arg(long, default_value_t = true, action = clap::ArgAction::Set)]
    spatial_trim_to_area: bool,
    /// Output folder.
    #[arg(long, default_value = "results/partial")]
    out: PathBuf,
    /// Only rewrite summary.md from the pairs finished so far (`OUT/pairs.jsonl`).
    #[arg(long)]
    summarize_only: bool,
    /// Run only the partial-aware initialization search and append every pair's candidates
    /// (scores and true sample errors) to this JSON-lines file (`bench_partial_start`).
    #[arg(long)]
    dump_start: Option<PathBuf>,
}

/// A number of `pairs.jsonl` read back: JSON has no NaN, serde_json writes it as `null` (a
/// failed pair's fields, an undefined ratio), which is read back as NaN.
fn nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<f64, D::Error> {
    Ok(<Option<f64> as serde::Deserialize>::deserialize(d)?.unwrap_or(f64::NAN))
}

/// [`nan_if_null`] for every entry of a list.
fn nans_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<Vec<f64>, D::Error> {
    let v = <Vec<Option<f64>> as serde::Deserialize>::deserialize(d)?;
    Ok(v.into_iter().map(|x| x.unwrap_or(f64::NAN)).collect())
}

/// One method on one pair.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
struct MethodResult {
    #[serde(deserialize_with = "nan_if_null")]
    mean: f64,
    #[serde(deserialize_with = "nan_if_null")]
    median: f64,
    #[serde(deserialize_with = "nan_if_null")]
    iou: f64,
    /// IoU of the closed image of the method's vertex map (`region_rings` rings, not trimmed:
    /// the default region of partial ZoomOut, the spatial map's before its trim), for every
    /// method, so that another region rule can be compared with it in one run.
    #[serde(default, deserialize_with = "nan_if_null")]
    iou_closed_image: f64,
    #[serde(deserialize_with = "nan_if_null")]
    region_share: f64,
    rank: usize,
    seconds: BTreeMap<String, f64>,
    #[serde(deserialize_with = "nan_if_null")]
    total_seconds: f64,
    #[serde(deserialize_with = "nans_if_null")]
    curve: Vec<f64>,
}

#[derive(Clone, Debug, Serialize, serde::Deserialize)]
struct PairResult {
    part: String,
    whole: String,
    kind: String,
    vertices: (usize, usize),
    #[serde(deserialize_with = "nan_if_null")]
    area_ratio: f64,
    #[serde(deserialize_with = "nan_if_null")]
    true_region_share: f64,
    /// IoU with the true region of the closed image of the **true** map (its nearest
    /// vertices, `region_rings` rings): what the closed-image rule gives an exact map. Only
    /// when the true region comes from a `.region` file (otherwise it is that closed image).
    #[serde(default)]
    iou_truth_closed_image: Option<f64>,
    #[serde(deserialize_with = "nan_if_null")]
    prepare_seconds: f64,
    methods: BTreeMap<String, std::result::Result<MethodResult, String>>,
}

struct Part {
    kind: String,
    name: String,
    class: String,
    path: PathBuf,
}

fn list_parts(data: &Path, kinds: &[String], limit: Option<usize>) -> Result<Vec<Part>> {
    let mut out: Vec<Vec<Part>> = Vec::new();
    for kind in kinds {
        let dir = data.join(kind);
        if !dir.is_dir() {
            bail!(
                "{}: no such folder (expected null/, cuts/, holes/)",
                dir.display()
            );
        }
        let mut parts: Vec<(usize, Part)> = Vec::new();
        for e in std::fs::read_dir(&dir)? {
            let p = e?.path();
            if p.extension().is_none_or(|x| x != "off") {
                continue;
            }
            let name = p
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            // <kind>_<class>_shape_<k>
            let rest = name
                .strip_prefix(&format!("{kind}_"))
                .with_context(|| format!("{}: not named {kind}_<class>_shape_<k>", p.display()))?;
            let (class, k) = rest
                .rsplit_once("_shape_")
                .with_context(|| format!("{}: not named {kind}_<class>_shape_<k>", p.display()))?;
            let k: usize = k.parse().unwrap_or(usize::MAX);
            parts.push((
                k,
                Part {
                    kind: kind.clone(),
                    name: name.clone(),
                    class: class.to_string(),
                    path: p,
                },
            ));
        }
        parts.sort_by(|a, b| (a.0, &a.1.name).cmp(&(b.0, &b.1.name)));
        out.push(
            parts
                .into_iter()
                .map(|(_, p)| p)
                .take(limit.unwrap_or(usize::MAX))
                .collect::<Vec<_>>(),
        );
    }
    // interleaved (cuts, holes, cuts, …) so that a run stopped early covers both kinds
    let mut merged = Vec::new();
    let mut iters: Vec<_> = out.into_iter().map(|v| v.into_iter()).collect();
    loop {
        let mut any = false;
        for it in iters.iter_mut() {
            if let Some(p) = it.next() {
                merged.push(p);
                any = true;
            }
        }
        if !any {
            break;
        }
    }
    Ok(merged)
}

/// The true covered region of the whole and whether it was read from a `.region` file.
fn true_region(
    layout: Layout,
    part_path: &Path,
    whole: &TriMesh,
    gt_points: &[SurfacePoint],
) -> Result<(Vec<bool>, bool)> {
    let file = part_path.with_extension("region");
    if layout == Layout::Generated && file.exists() {
        let text = std::fs::read_to_string(&file)?;
        let r: Vec<bool> = text.lines().map(|l| l.trim() == "1").collect();
        if r.len() != whole.n_vertices() {
            bail!(
                "{}: {} lines for a null of {} vertices",
                file.display(),
                r.len(),
                whole.n_vertices()
            );
        }
        return Ok((r, true));
    }
    let closed = fmap::partial::region_from_map(whole, &nearest_vertices(whole, gt_points), 2);
    Ok((closed, false))
}

/// The vertex of largest barycentric weight of each point.
pub(crate) fn nearest_vertices(whole: &TriMesh, points: &[SurfacePoint]) -> Vec<u32> {
    points
        .iter()
        .map(|p| match p {
            SurfacePoint::Vertex(v) => *v,
            SurfacePoint::Face { face, bary } => {
                let f = whole.faces()[*face as usize];
                let k = (0..3)
                    .max_by(|&a, &b| bary[a].total_cmp(&bary[b]))
                    .unwrap_or(0);
                f[k]
            }
        })
        .collect()
}

fn iou(a: &[bool], b: &[bool]) -> f64 {
    let inter = a.iter().zip(b).filter(|(x, y)| **x && **y).count();
    let union = a.iter().zip(b).filter(|(x, y)| **x || **y).count();
    if union == 0 {
        1.0
    } else {
        inter as f64 / union as f64
    }
}

fn run_one(
    p: &Part,
    data: &Path,
    layout: Layout,
    opts: &PartialOptions,
    methods: &[PartialMethod],
    dump_start: Option<&Path>,
) -> Result<PairResult> {
    let part = meshio::read_mesh(&p.path)?;
    let whole_path = data.join("null").join(format!("{}.off", p.class));
    let whole = meshio::read_mesh(&whole_path)?;
    let truth = gt::read_bary_points(
        p.path.with_extension("baryc_gt"),
        Base::One,
        whole.n_faces(),
    )?;
    if truth.len() != part.n_vertices() {
        bail!(
            "{}: {} ground-truth lines for {} vertices",
            p.name,
            truth.len(),
            part.n_vertices()
        );
    }
    let (region_truth, region_file) = true_region(layout, &p.path, &whole, &truth)?;
    let t = Instant::now();
    let pair = fmap::partial::PartialPair::new(&part, &whole, &opts.fmap)?;
    let prepare = t.elapsed().as_secs_f64();
    if std::env::var("PARTIAL_DEBUG").is_ok() {
        debug_pair(&pair, &truth, &whole, opts)?;
    }
    let runs = if let Some(file) = dump_start {
        let e = crate::bench_partial_start::dump(
            file,
            (&p.name, &p.kind, &p.class),
            &pair,
            &truth,
            opts,
        )?;
        eprintln!("{}: start error {e:.4}", p.name);
        Vec::new()
    } else {
        run_partial(&pair, methods, opts)
    };
    let ev = eval::Evaluator::new(&whole);
    let mut out = BTreeMap::new();
    for (m, r) in runs {
        let res = match r {
            Err(e) => Err(e.to_string()),
            Ok(run) => match ev.errors(&run.points, &truth) {
                Err(e) => Err(format!("evaluation: {e}")),
                Ok(errs) => {
                    let s = eval::Summary::new(&errs);
                    let total: f64 = run.seconds.values().sum::<f64>() + prepare;
                    Ok(MethodResult {
                        mean: s.mean,
                        median: s.median,
                        iou: iou(&run.region, &region_truth),
                        iou_closed_image: iou(
                            &fmap::partial::region_from_map(
                                &pair.whole.mesh,
                                &run.vertex_map,
                                opts.zoomout.region_rings,
                            ),
                            &region_truth,
                        ),
                        region_share: run.region.iter().filter(|&&x| x).count() as f64
                            / run.region.len() as f64,
                        rank: run.rank,
                        seconds: run.seconds,
                        total_seconds: total,
                        curve: s.curve.fraction,
                    })
                }
            },
        };
        out.insert(m.name().to_string(), res);
    }
    Ok(PairResult {
        part: p.name.clone(),
        whole: p.class.clone(),
        kind: p.kind.clone(),
        vertices: (part.n_vertices(), whole.n_vertices()),
        area_ratio: pair.area_ratio,
        true_region_share: region_truth.iter().filter(|&&x| x).count() as f64
            / region_truth.len() as f64,
        iou_truth_closed_image: region_file.then(|| {
            iou(
                &fmap::partial::region_from_map(
                    &whole,
                    &nearest_vertices(&whole, &truth),
                    opts.zoomout.region_rings,
                ),
                &region_truth,
            )
        }),
        prepare_seconds: prepare,
        methods: out,
    })
}

fn summary(results: &[PairResult], command: &str, wall: f64) -> String {
    let names: Vec<&str> = PartialMethod::ALL.iter().map(|m| m.name()).collect();
    let mut s = format!(
        "# bench-partial — {} pairs\n\nCommand: `{command}`  \nShared 2-core machine, pairs one \
         at a time, single-threaded; wall clock {wall:.0} s.\n\nErrors: geodesic distance on \
         the whole / √(area of the whole), mean over the part's vertices, then over pairs. \
         IoU: covered region vs the true region. Seconds: per pair, every stage of the method \
         including the shared eigenbases, as a ratio to PFM's (same run).\n\n",
        results.len()
    );
    let mut kinds: Vec<&str> = results.iter().map(|r| r.kind.as_str()).collect();
    kinds.sort_unstable();
    kinds.dedup();
    kinds.push("total");
    s.push_str("| set | method | pairs | mean error | median of means | mean IoU | time / PFM |\n|---|---|---|---|---|---|---|\n");
    for kind in &kinds {
        let sel: Vec<&PairResult> = results
            .iter()
            .filter(|r| *kind == "total" || r.kind == *kind)
            .collect();
        let pfm_time: f64 = sel
            .iter()
            .filter_map(|r| r.methods.get("pfm").and_then(|m| m.as_ref().ok()))
            .map(|m| m.total_seconds)
            .sum();
        for n in &names {
            let ok: Vec<&MethodResult> = sel
                .iter()
                .filter_map(|r| r.methods.get(*n).and_then(|m| m.as_ref().ok()))
                .collect();
            if ok.is_empty() {
                continue;
            }
            let k = ok.len() as f64;
            let mut means: Vec<f64> = ok.iter().map(|m| m.mean).collect();
            means.sort_by(f64::total_cmp);
            let t: f64 = ok.iter().map(|m| m.total_seconds).sum();
            s.push_str(&format!(
                "| {kind} | {n} | {} | {:.4} | {:.4} | {:.3} | {:.2} |\n",
                ok.len(),
                ok.iter().map(|m| m.mean).sum::<f64>() / k,
                means[means.len() / 2],
                ok.iter().map(|m| m.iou).sum::<f64>() / k,
                t / pfm_time.max(f64::MIN_POSITIVE)
            ));
        }
    }
    let ceiling: Vec<f64> = results
        .iter()
        .filter_map(|r| r.iou_truth_closed_image)
        .collect();
    if !ceiling.is_empty() {
        s.push_str(&format!(
            "\nThe closed image of the **true** map (the region rule applied to an exact map): \
             mean IoU {:.3} over {} pairs.\n",
            ceiling.iter().sum::<f64>() / ceiling.len() as f64,
            ceiling.len()
        ));
    }
    s.push_str("\nPairs on which the row method's mean error is below the column method's:\n\n");
    for kind in &kinds {
        let sel: Vec<&PairResult> = results
            .iter()
            .filter(|r| *kind == "total" || r.kind == *kind)
            .collect();
        s.push_str(&format!(
            "\n{kind}:\n\n| | {} |\n|---|{}\n",
            names.join(" | "),
            "---|".repeat(names.len())
        ));
        for a in &names {
            s.push_str(&format!("| {a} |"));
            for b in &names {
                let (mut win, mut both) = (0, 0);
                for r in &sel {
                    if let (Some(Ok(x)), Some(Ok(y))) = (r.methods.get(*a), r.methods.get(*b)) {
                        both += 1;
                        if x.mean < y.mean {
                            win += 1;
                        }
                    }
                }
                if a == b {
                    s.push_str(" – |");
                } else {
                    s.push_str(&format!(" {win}/{both} |"));
                }
            }
            s.push('\n');
        }
    }
    let failed: Vec<String> = results
        .iter()
        .flat_map(|r| {
            r.methods
                .iter()
                .filter_map(move |(m, x)| x.as_ref().err().map(|e| format!("{} {m}: {e}", r.part)))
        })
        .collect();
    if !failed.is_empty() {
        s.push_str("\nFailures:\n\n");
        for f in failed {
            s.push_str(&format!("- {f}\n"));
        }
    }
    s
}

/// Runs `bench-partial`.
pub fn run(a: Args) -> Result<()> {
    if a.summarize_only {
        let text = std::fs::read_to_string(a.out.join("pairs.jsonl"))
            .with_context(|| format!("{}/pairs.jsonl", a.out.display()))?;
        let mut results: Vec<PairResult> = text
            .lines()
            .filter(|l| !l.trim().is_empty())
            .map(serde_json::from_str)
            .collect::<std::result::Result<_, _>>()?;
        results.sort_by(|x, y| (&x.kind, &x.part).cmp(&(&y.kind, &y.part)));
        let command = format!(
            "cargo xtask bench-partial {} (summary of the {} pairs finished)",
            std::env::args().skip(2).collect::<Vec<_>>().join(" "),
            results.len()
        );
        let s = summary(&results, &command, f64::NAN);
        meshio::write_atomic(&a.out.join("summary.md"), s.as_bytes())?;
        eprintln!("{s}");
        return Ok(());
    }
    let parts = list_parts(&a.data, &a.kinds, a.limit)?;
    if parts.is_empty() {
        bail!("no parts found in {}", a.data.display());
    }
    let spatial_init = match a.spatial_init.as_str() {
        "zoomout" => PartialMethod::ZoomOutPartial,
        "pfm" => PartialMethod::Pfm,
        o => bail!("--spatial-init {o}: expected zoomout or pfm"),
    };
    let mut opts = PartialOptions {
        spatial_init,
        spatial_trim_to_area: a.spatial_trim_to_area,
        ..PartialOptions::default()
    };
    if let Some(p) = &a.spatial_options {
        let text = std::fs::read_to_string(p).with_context(|| p.display().to_string())?;
        opts.spatial = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a SpatialMapOptions object", p.display()))?;
    }
    if let Some(p) = &a.pfm_options {
        let text = std::fs::read_to_string(p).with_context(|| p.display().to_string())?;
        opts.pfm = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a PfmOptions object", p.display()))?;
    }
    if let Some(p) = &a.zoomout_options {
        let text = std::fs::read_to_string(p).with_context(|| p.display().to_string())?;
        opts.zoomout = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a PartialZoomOutOptions object", p.display()))?;
    }
    std::fs::create_dir_all(&a.out)?;
    let jsonl = a.out.join("pairs.jsonl");
    if jsonl.exists() {
        std::fs::remove_file(&jsonl)?;
    }
    let methods = PartialMethod::ALL;
    let t0 = Instant::now();
    let done = Mutex::new(0usize);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.max(1))
        .build()?;
    let results: Vec<PairResult> = pool.install(|| {
        parts
            .par_iter()
            .map(|p| {
                let single = rayon::ThreadPoolBuilder::new().num_threads(1).build();
                let r = match single {
                    Ok(pl) => pl.install(|| {
                        run_one(
                            p,
                            &a.data,
                            a.layout,
                            &opts,
                            &methods,
                            a.dump_start.as_deref(),
                        )
                    }),
                    Err(e) => Err(e.into()),
                };
                let r = r.unwrap_or_else(|e| PairResult {
                    part: p.name.clone(),
                    whole: p.class.clone(),
                    kind: p.kind.clone(),
                    vertices: (0, 0),
                    area_ratio: f64::NAN,
                    true_region_share: f64::NAN,
                    iou_truth_closed_image: None,
                    prepare_seconds: 0.0,
                    methods: methods
                        .iter()
                        .map(|m| (m.name().to_string(), Err(format!("{e:#}"))))
                        .collect(),
                });
                let mut d = done.lock().unwrap_or_else(|e| e.into_inner());
                *d += 1;
                // every finished pair is appended to pairs.jsonl at once (a stopped run keeps them)
                if let Ok(line) = serde_json::to_string(&r) {
                    use std::io::Write;
                    if let Ok(mut f) = std::fs::OpenOptions::new()
                        .create(true)
                        .append(true)
                        .open(a.out.join("pairs.jsonl"))
                    {
                        let _ = writeln!(f, "{line}");
                    }
                }
                let line: Vec<String> = r
                    .methods
                    .iter()
                    .map(|(m, x)| match x {
                        Ok(x) => format!("{m} {:.4} (IoU {:.2})", x.mean, x.iou),
                        Err(e) => format!("{m} failed: {e}"),
                    })
                    .collect();
                eprintln!("[{}/{}] {}: {}", *d, parts.len(), p.name, line.join(", "));
                r
            })
            .collect()
    });
    let command = format!(
        "cargo xtask bench-partial {}",
        std::env::args().skip(2).collect::<Vec<_>>().join(" ")
    );
    let wall = t0.elapsed().as_secs_f64();
    meshio::write_atomic(
        &a.out.join("pairs.json"),
        serde_json::to_string_pretty(&serde_json::json!({
            "command": command,
            "layout": format!("{:?}", a.layout),
            "spatial_init": a.spatial_init,
            "spatial_trim_to_area": opts.spatial_trim_to_area,
            "pfm": opts.pfm,
            "zoomout": opts.zoomout,
            "spatial": opts.spatial,
            "pairs": results,
        }))?
        .as_bytes(),
    )?;
    meshio::write_atomic(
        &a.out.join("summary.md"),
        summary(&results, &command, wall).as_bytes(),
    )?;
    let thresholds: Vec<f64> = (0..=50).map(|i| i as f64 * 0.005).collect();
    let mut curves = Vec::new();
    for m in methods {
        let ok: Vec<&MethodResult> = results
            .iter()
            .filter_map(|r| r.methods.get(m.name()).and_then(|x| x.as_ref().ok()))
            .collect();
        if ok.is_empty() {
            continue;
        }
        let mut avg = vec![0.0; thresholds.len()];
        for r in &ok {
            for (x, f) in avg.iter_mut().zip(&r.curve) {
                *x += f / ok.len() as f64;
            }
        }
        curves.push((
            m.name().to_string(),
            eval::Curve {
                thresholds: thresholds.clone(),
                fraction: avg,
            },
        ));
    }
    let refs: Vec<(String, &eval::Curve)> = curves.iter().map(|(n, c)| (n.clone(), c)).collect();
    meshio::write_atomic(
        &a.out.join("curves.svg"),
        eval::svg::curves(&format!("partial ({} pairs)", results.len()), &refs).as_bytes(),
    )?;
    eprintln!("{}", summary(&results, &command, wall));
    Ok(())
}

/// Diagnostics of the spectral stage against the truth (PARTIAL_DEBUG=1).
fn debug_pair(
    pair: &fmap::partial::PartialPair,
    truth: &[SurfacePoint],
    whole: &TriMesh,
    opts: &PartialOptions,
) -> Result<()> {
    let near: Vec<u32> = truth
        .iter()
        .map(|p| match p {
            SurfacePoint::Vertex(v) => *v,
            SurfacePoint::Face { face, bary } => {
                let f = whole.faces()[*face as usize];
                let k = (0..3)
                    .max_by(|&a, &b| bary[a].total_cmp(&bary[b]))
                    .unwrap_or(0);
                f[k]
            }
        })
        .collect();
    let (pb, wb) = (&pair.part.basis, &pair.whole.basis);
    let ev = eval::Evaluator::new(whole);
    let k = opts.pfm.k;
    let r = fmap::partial::partial_rank(pb, wb, k);
    eprintln!(
        "ratio {:.3} rank {r} of {k}; part λ[1..5] {:?} whole λ[1..5] {:?}",
        pair.area_ratio,
        &pb.eigenvalues[..5],
        &wb.eigenvalues[..5]
    );
    for (kk, rr) in [
        (k, r),
        (k, k),
        (100, fmap::partial::partial_rank(pb, wb, 100)),
    ] {
        let c = fmap::fmap_from_point_map(&near, pb, wb, rr, kk)?;
        let m = fmap::partial::partial_point_map(c.c.as_ref(), pb, wb, None)?;
        let pts: Vec<SurfacePoint> = m.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
        let e = ev.errors(&pts, truth)?;
        eprintln!(
            "oracle C {kk}x{rr}: p2p error {:.4}",
            e.iter().sum::<f64>() / e.len() as f64
        );
        if kk == k && rr == r {
            let mut diag = String::new();
            for i in (0..rr).step_by((rr / 8).max(1)) {
                let j = (0..kk)
                    .max_by(|&a, &b| c.c[(a, i)].abs().total_cmp(&c.c[(b, i)].abs()))
                    .unwrap_or(0);
                diag.push_str(&format!("{i}->{j}({:.2}) ", c.c[(j, i)]));
            }
            eprintln!("  largest entry per column: {diag}");
        }
    }
    // descriptor agreement
    let (f, g) = (&pair.part.descriptors, &pair.whole.descriptors);
    let (mut num, mut den) = (0.0, 0.0);
    for (i, &v) in near.iter().enumerate() {
        for t in 0..f.ncols() {
            num += (f[(i, t)] - g[(v as usize, t)]).powi(2);
            den += f[(i, t)].powi(2);
        }
    }
    eprintln!(
        "descriptor relative residual at the truth: {:.3}",
        (num / den).sqrt()
    );
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A failed pair (NaN fields, written as `null`) and a method with NaN entries read back
    /// from `pairs.jsonl` as NaN, the rest unchanged.
    #[test]
    fn a_failed_pair_is_read_back_with_nan_fields() {
        let ok = MethodResult {
            mean: 0.05,
            median: f64::NAN,
            iou: 0.9,
            iou_closed_image: f64::NAN,
            region_share: 0.4,
            rank: 7,
            seconds: BTreeMap::from([("solve".to_string(), 1.5)]),
            total_seconds: 2.0,
            curve: vec![0.1, f64::NAN, 1.0],
        };
        let pair = PairResult {
            part: "cuts/x".into(),
            whole: "x".into(),
            kind: "cuts".into(),
            vertices: (0, 0),
            area_ratio: f64::NAN,
            true_region_share: f64::NAN,
            iou_truth_closed_image: None,
            prepare_seconds: 0.0,
            methods: BTreeMap::from([
                ("pfm".to_string(), Err("failed".to_string())),
                ("spatial".to_string(), Ok(ok)),
            ]),
        };
        let line = serde_json::to_string(&pair).unwrap();
        assert!(line.contains("\"area_ratio\":null"), "{line}");
        let back: PairResult = serde_json::from_str(&line).unwrap();
        assert!(back.area_ratio.is_nan() && back.true_region_share.is_nan());
        assert!(matches!(&back.methods["pfm"], Err(e) if e == "failed"));
        let m = back.methods["spatial"].as_ref().unwrap();
        assert_eq!(
            (m.mean, m.iou, m.rank, m.total_seconds),
            (0.05, 0.9, 7, 2.0)
        );
        assert!(m.median.is_nan() && m.iou_closed_image.is_nan());
        assert_eq!(m.curve[0], 0.1);
        assert!(m.curve[1].is_nan());
        assert_eq!(m.seconds["solve"], 1.5);
    }
}
