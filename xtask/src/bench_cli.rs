//! `cargo xtask bench-shrec19` and `cargo xtask bench-tosca-full`: the command line
//! `spatialmaps match` run on full-resolution pairs as a user runs it, one process per pair and
//! method, so the meshes go through the CLI's own checks ("meshes as they come") and every run's
//! time and peak resident size (`report.json`) are its own.
//!
//! * `bench-shrec19`: the 56 shared SHREC'19 pairs (`SHREC19/pairs.txt`, 5k–52k vertices,
//!   different connectivity), ground truth `gt/i_j.txt` (1-based, FARM/SMPL fit, not exact).
//! * `bench-tosca-full`: one pair per shared TOSCA full-resolution class, the class's lowest pose
//!   → its next pose (4k–52k vertices), same-id truth (gorilla: corresponding ids, different
//!   triangulations).
//!
//! A mesh the CLI refuses (e.g. SHREC'19 34 and 35: one duplicate face each) is recorded with
//! the CLI's message and matched again with `--on-bad-mesh repair`. Of a mesh with several
//! components the CLI matches the largest; the vertices of the others take the map of their
//! nearest kept vertex. Ground-truth points whose true target lies outside the target's largest
//! component are not scored (their geodesic error is undefined); the counts are recorded.
//!
//! Output in `--out`: `pairs.jsonl` (one JSON record per pair and method, appended as each run
//! ends; a rerun skips the records already there, so an interrupted run resumes), `summary.md`
//! and `curves.svg` (mean cumulative curves), and `runs/PAIR-METHOD/` (the CLI's own outputs).

use std::collections::BTreeMap;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use meshio::gt::{self, Base};
use meshio::{Correspondence, SurfacePoint, TriMesh};
use serde::{Deserialize, Serialize};

/// Mean error above which a pair counts as a failure (e.g. a symmetric flip).
pub const FAILURE_ABOVE: f64 = 0.08;

/// Which full-resolution benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Suite {
    /// SHREC'19 shared pairs.
    Shrec19,
    /// One pair per TOSCA full-resolution class.
    ToscaFull,
}

impl Suite {
    fn name(self) -> &'static str {
        match self {
            Suite::Shrec19 => "shrec19",
            Suite::ToscaFull => "tosca_full",
        }
    }
}

/// Arguments of `bench-shrec19` and `bench-tosca-full`.
#[derive(clap::Args, Clone)]
pub struct Args {
    /// Data folder (default ../shared/data).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Use only the first N pairs of the list.
    #[arg(long)]
    pairs: Option<usize>,
    /// Methods (comma-separated): `zoomout` (`match --method zoomout`) and `spatial` (the
    /// default `match`; scored on map.bary, its vertex map map.txt scored beside it).
    #[arg(long, value_delimiter = ',', default_values_t = ["zoomout".to_string(), "spatial".into()])]
    methods: Vec<String>,
    /// Threads of each `spatialmaps match` process (pairs run one after the other).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Output folder (default results/BENCH).
    #[arg(long)]
    out: Option<PathBuf>,
    /// The `spatialmaps` binary (default: next to this xtask binary, e.g. target/release/).
    #[arg(long)]
    bin: Option<PathBuf>,
    /// A `match --config` JSON file passed to every run (e.g. `{"search": {"reverse_margin":
    /// 0.1}}`).
    #[arg(long)]
    config: Option<PathBuf>,
    /// A `match --spatial-options` JSON file passed to the `spatial` runs (e.g.
    /// `{"large_support": null}`).
    #[arg(long)]
    spatial_options: Option<PathBuf>,
    /// Only the pairs of this file (lines `source target`, names as in the benchmark's list,
    /// whitespace-separated), in the list's order; applied before `--pairs`.
    #[arg(long)]
    pair_file: Option<PathBuf>,
    /// Score every ⌈n/N⌉-th source vertex of the truth (deterministic; 0 = all). The geodesic
    /// evaluation of a bad map on a 50k target takes minutes with all points.
    #[arg(long, default_value_t = 5000)]
    sample: usize,
    /// Only rewrite summary.md and curves.svg from pairs.jsonl.
    #[arg(long)]
    summarize: bool,
}

/// One method on one pair.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Record {
    /// Source shape name.
    pub source: String,
    /// Target shape name.
    pub target: String,
    /// `zoomout` or `spatial`.
    pub method: String,
    /// Input vertex counts (source, target).
    pub vertices: (usize, usize),
    /// The CLI's message when it refused the meshes as they came (then rerun with repair).
    pub refused: Option<String>,
    /// The CLI's `note:` lines (repairs, components kept).
    pub notes: Vec<String>,
    /// The error, when the run or its evaluation failed.
    pub error: Option<String>,
    /// Mean geodesic error / √(target area) of the method's map.
    pub mean: Option<f64>,
    /// Median of the same errors.
    pub median: Option<f64>,
    /// Mean error of the vertex map (map.txt), for `spatial`.
    pub vertex_mean: Option<f64>,
    /// Ground-truth points scored, and left out (true target off the target's largest component).
    pub scored: (usize, usize),
    /// Wall-clock seconds of the `match` process.
    pub wall_seconds: f64,
    /// `timings_s` of report.json.
    pub timings: BTreeMap<String, Option<f64>>,
    /// `peak_resident_bytes` of report.json.
    pub peak_resident_bytes: Option<u64>,
    /// `memory_estimate_bytes` of report.json.
    pub memory_estimate_bytes: Option<u64>,
    /// Cumulative curve of the errors (t = 0 … 0.25 step 0.005).
    pub curve: Vec<f64>,
    /// Seconds of the evaluation (not part of the method's time).
    #[serde(default)]
    pub eval_seconds: f64,
    /// The descriptor disagreement as `bench-tosca` & co. record it (`bench::MethodResult`):
    /// for `spatial` the ZoomOut map's its start decided the guide from
    /// (`descriptor_guide.disagreement` of report.json), else the method's vertex map's
    /// (`descriptor_disagreement`).
    #[serde(default)]
    pub descriptor_disagreement: Option<f64>,
    /// `descriptor_guide.weight` of report.json: the weight the spatial start used, when it
    /// chose pair by pair.
    #[serde(default)]
    pub descriptor_weight: Option<f64>,
    /// `reverse_search` of report.json: the adaptive reverse search's decision, when its rule
    /// was checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reverse_search: Option<serde_json::Value>,
}

fn pair_list(suite: Suite, data: &Path) -> Result<Vec<(String, String)>> {
    match suite {
        Suite::Shrec19 => {
            let path = data.join("SHREC19/pairs.txt");
            let text =
                std::fs::read_to_string(&path).with_context(|| path.display().to_string())?;
            Ok(parse_pairs(&text))
        }
        Suite::ToscaFull => {
            let root = data.join("TOSCA");
            let mut classes: Vec<String> = std::fs::read_dir(&root)?
                .filter_map(|e| e.ok())
                .filter(|e| e.path().is_dir())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect();
            classes.sort();
            let mut pairs = Vec::new();
            for c in classes {
                let poses = tosca_poses(&root.join(&c), &c)?;
                if poses.len() >= 2 {
                    pairs.push((format!("{c}{}", poses[0]), format!("{c}{}", poses[1])));
                }
            }
            Ok(pairs)
        }
    }
}

/// `src<whitespace>tgt` per line; other lines are skipped.
fn parse_pairs(text: &str) -> Vec<(String, String)> {
    text.lines()
        .filter_map(|l| {
            let mut t = l.split_whitespace();
            Some((t.next()?.to_string(), t.next()?.to_string()))
        })
        .collect()
}

/// The pose numbers of `DIR/<class><pose>.off`, ascending.
fn tosca_poses(dir: &Path, class: &str) -> Result<Vec<u32>> {
    let mut poses: Vec<u32> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let name = e.file_name().to_string_lossy().into_owned();
            name.strip_prefix(class)?.strip_suffix(".off")?.parse().ok()
        })
        .collect();
    poses.sort_unstable();
    Ok(poses)
}

fn mesh_path(suite: Suite, data: &Path, name: &str) -> PathBuf {
    match suite {
        Suite::Shrec19 => data.join("SHREC19/off").join(format!("{name}.off")),
        Suite::ToscaFull => {
            let class: String = name.chars().take_while(|c| !c.is_ascii_digit()).collect();
            data.join("TOSCA").join(class).join(format!("{name}.off"))
        }
    }
}

/// The ground truth of a pair, restricted to the points whose true target lies on the target's
/// largest component; returns it with the number of points left out.
fn truth(
    suite: Suite,
    data: &Path,
    s: &str,
    t: &str,
    src: &TriMesh,
    tgt: &TriMesh,
) -> Result<(Correspondence, usize)> {
    let full = match suite {
        Suite::Shrec19 => gt::read_vertex_list_map(
            data.join("SHREC19/gt").join(format!("{s}_{t}.txt")),
            Base::One,
            src.n_vertices(),
            tgt.n_vertices(),
        )?,
        Suite::ToscaFull => {
            if src.n_vertices() != tgt.n_vertices() {
                bail!(
                    "{s} and {t} have {} and {} vertices: no same-id truth",
                    src.n_vertices(),
                    tgt.n_vertices()
                );
            }
            let ids: Vec<SurfacePoint> = (0..src.n_vertices() as u32)
                .map(SurfacePoint::Vertex)
                .collect();
            Correspondence {
                source: ids.clone(),
                target: ids,
            }
        }
    };
    Ok(restrict_to_largest(full, tgt))
}

/// Keeps the pairs of `c` whose target vertex lies on `tgt`'s largest component (ties: the lowest
/// label); returns them and the number dropped.
fn restrict_to_largest(c: Correspondence, tgt: &TriMesh) -> (Correspondence, usize) {
    let (label, count) = tgt.components();
    if count <= 1 {
        return (c, 0);
    }
    let mut size = vec![0usize; count];
    for &l in label.iter().filter(|&&l| l != u32::MAX) {
        size[l as usize] += 1;
    }
    let big = (0..count)
        .max_by_key(|&k| (size[k], usize::MAX - k))
        .unwrap_or(0) as u32;
    let on_big = |p: &SurfacePoint| match p {
        SurfacePoint::Vertex(v) => label[*v as usize] == big,
        SurfacePoint::Face { face, .. } => label[tgt.faces()[*face as usize][0] as usize] == big,
    };
    let keep: Vec<bool> = c.target.iter().map(on_big).collect();
    let dropped = keep.iter().filter(|k| !**k).count();
    let pick = |v: &[SurfacePoint]| -> Vec<SurfacePoint> {
        v.iter()
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(p, _)| *p)
            .collect()
    };
    (
        Correspondence {
            source: pick(&c.source),
            target: pick(&c.target),
        },
        dropped,
    )
}

/// Runs `spatialmaps match` once (with `--config config` and, for `spatial`, `--spatial-options`
/// when given); returns (success, stderr, wall seconds).
#[allow(clippy::too_many_arguments)]
fn run_match(
    bin: &Path,
    src: &Path,
    tgt: &Path,
    dir: &Path,
    method: &str,
    threads: usize,
    repair: bool,
    config: Option<&Path>,
    spatial_options: Option<&Path>,
) -> Result<(bool, String, f64)> {
    let mut cmd = Command::new(bin);
    cmd.arg("match")
        .arg(src)
        .arg(tgt)
        .arg("--out")
        .arg(dir)
        .arg("--threads")
        .arg(threads.to_string());
    if method == "zoomout" {
        cmd.args(["--method", "zoomout"]);
    }
    if repair {
        cmd.args(["--on-bad-mesh", "repair"]);
    }
    if let Some(c) = config {
        cmd.arg("--config").arg(c);
    }
    if let (Some(o), "spatial") = (spatial_options, method) {
        cmd.arg("--spatial-options").arg(o);
    }
    let t0 = Instant::now();
    let out = cmd
        .output()
        .with_context(|| format!("running {}", bin.display()))?;
    Ok((
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        t0.elapsed().as_secs_f64(),
    ))
}

fn run_one(
    a: &Args,
    suite: Suite,
    data: &Path,
    bin: &Path,
    out: &Path,
    s: &str,
    t: &str,
    method: &str,
) -> Result<Record> {
    let (sp, tp) = (mesh_path(suite, data, s), mesh_path(suite, data, t));
    let src = meshio::read_mesh(&sp)?;
    let tgt = meshio::read_mesh(&tp)?;
    let mut rec = Record {
        vertices: (src.n_vertices(), tgt.n_vertices()),
        ..empty(s, t, method)
    };
    let dir = out.join("runs").join(format!("{s}-{t}-{method}"));
    let run = |repair: bool| {
        run_match(
            bin,
            &sp,
            &tp,
            &dir,
            method,
            a.threads,
            repair,
            a.config.as_deref(),
            a.spatial_options.as_deref(),
        )
    };
    let (mut ok, mut stderr, mut wall) = run(false)?;
    if !ok && stderr.contains("--on-bad-mesh repair") {
        rec.refused = Some(last_line(&stderr));
        (ok, stderr, wall) = run(true)?;
    }
    rec.wall_seconds = wall;
    rec.notes = stderr
        .lines()
        .filter(|l| l.starts_with("note:"))
        .map(str::to_string)
        .collect();
    if !ok {
        rec.error = Some(last_line(&stderr));
        return Ok(rec);
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json"))?)?;
    if let Some(tm) = report.get("timings_s").and_then(|v| v.as_object()) {
        rec.timings = tm.iter().map(|(k, v)| (k.clone(), v.as_f64())).collect();
    }
    let spatial_total = report
        .pointer("/spatial_map/timings/total")
        .and_then(|v| v.as_f64());
    if spatial_total.is_some() {
        rec.timings.insert("spatial".into(), spatial_total);
    }
    rec.peak_resident_bytes = report.get("peak_resident_bytes").and_then(|v| v.as_u64());
    rec.memory_estimate_bytes = report.get("memory_estimate_bytes").and_then(|v| v.as_u64());
    rec.descriptor_disagreement = report
        .pointer("/descriptor_guide/disagreement")
        .or_else(|| report.get("descriptor_disagreement"))
        .and_then(|v| v.as_f64());
    rec.descriptor_weight = report
        .pointer("/descriptor_guide/weight")
        .and_then(|v| v.as_f64());
    rec.reverse_search = report
        .get("reverse_search")
        .filter(|v| !v.is_null())
        .cloned();
    let t_eval = Instant::now();
    let (gt, dropped) = truth(suite, data, s, t, &src, &tgt)?;
    let gt = every_kth(gt, a.sample);
    rec.scored = (gt.len(), dropped);
    let vertex_map = gt::read_vertex_list_map(
        dir.join("map.txt"),
        Base::Zero,
        src.n_vertices(),
        tgt.n_vertices(),
    )?
    .target;
    let bary = dir.join("map.bary");
    let mut maps = vec![vertex_map];
    if method == "spatial" && bary.exists() {
        maps.insert(
            0,
            gt::read_bary_map(&bary, Base::Zero, src.n_vertices(), tgt.n_faces())?.target,
        );
    }
    let ev = eval::Evaluator::new(&tgt);
    let refs: Vec<&[SurfacePoint]> = maps.iter().map(|m| m.as_slice()).collect();
    let evals = eval::evaluate_maps(&ev, &src, &refs, &gt, None)?;
    rec.mean = Some(evals[0].direct.mean);
    rec.median = Some(evals[0].direct.median);
    rec.curve = evals[0].direct.curve.fraction.clone();
    if evals.len() > 1 {
        rec.vertex_mean = Some(evals[1].direct.mean);
    }
    rec.eval_seconds = t_eval.elapsed().as_secs_f64();
    Ok(rec)
}

/// Every ⌈len/n⌉-th pair of `c` (all of them for `n` = 0 or ≥ len).
fn every_kth(c: Correspondence, n: usize) -> Correspondence {
    if n == 0 || n >= c.len() {
        return c;
    }
    let stride = c.len().div_ceil(n);
    Correspondence {
        source: c.source.iter().step_by(stride).copied().collect(),
        target: c.target.iter().step_by(stride).copied().collect(),
    }
}

fn last_line(s: &str) -> String {
    s.lines()
        .rev()
        .find(|l| !l.trim().is_empty())
        .unwrap_or("(no message)")
        .to_string()
}

/// The `spatialmaps` binary next to the running xtask binary.
fn default_bin() -> Result<PathBuf> {
    let exe = std::env::current_exe()?;
    let dir = exe.parent().context("xtask binary without a folder")?;
    Ok(dir.join(format!("spatialmaps{}", std::env::consts::EXE_SUFFIX)))
}

/// Runs a suite (see the module documentation).
pub fn run(suite: Suite, a: Args) -> Result<()> {
    for m in &a.methods {
        if m != "zoomout" && m != "spatial" {
            bail!("unknown method {m} (this benchmark runs zoomout and spatial)");
        }
    }
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(suite.name()));
    let jsonl = out.join("pairs.jsonl");
    if a.summarize {
        let mut recs = read_records(&jsonl)?;
        for r in &mut recs {
            fill_spatial_seconds(&out, r);
        }
        return write_summary(suite, &out, &recs);
    }
    let data = a.data.clone().unwrap_or_else(crate::default_data);
    crate::require_data(
        &data,
        if suite == Suite::Shrec19 {
            "SHREC19"
        } else {
            "TOSCA"
        },
    )?;
    let bin = match &a.bin {
        Some(b) => b.clone(),
        None => default_bin()?,
    };
    if !bin.exists() {
        bail!(
            "{} not found: build it first (cargo build --release -p spatialmaps-cli) or pass --bin",
            bin.display()
        );
    }
    let mut pairs = pair_list(suite, &data)?;
    if let Some(f) = &a.pair_file {
        let text = std::fs::read_to_string(f).with_context(|| f.display().to_string())?;
        let wanted = parse_pairs(&text);
        if let Some((s, t)) = wanted.iter().find(|p| !pairs.contains(p)) {
            bail!("{}: {s} {t} is not a pair of the benchmark", f.display());
        }
        pairs.retain(|p| wanted.contains(p));
    }
    if let Some(n) = a.pairs {
        pairs.truncate(n);
    }
    std::fs::create_dir_all(&out)?;
    let mut done = read_records(&jsonl).unwrap_or_default();
    let total = pairs.len() * a.methods.len();
    let mut k = 0;
    for (s, t) in &pairs {
        for m in &a.methods {
            k += 1;
            if done
                .iter()
                .any(|r| &r.source == s && &r.target == t && &r.method == m)
            {
                continue;
            }
            let rec = run_one(&a, suite, &data, &bin, &out, s, t, m).unwrap_or_else(|e| Record {
                error: Some(format!("{e:#}")),
                ..empty(s, t, m)
            });
            eprintln!(
                "[{k}/{total}] {s}→{t} {m}: {} in {:.1} s",
                match (rec.mean, &rec.error) {
                    (Some(e), _) => format!("error {e:.4}"),
                    (None, Some(e)) => format!("failed: {e}"),
                    _ => "no result".into(),
                },
                rec.wall_seconds
            );
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(&jsonl)?;
            writeln!(f, "{}", serde_json::to_string(&rec)?)?;
            done.push(rec);
        }
    }
    write_summary(suite, &out, &done)
}

/// Records written before the spatial map's seconds were kept: read them from the run's report.
fn fill_spatial_seconds(out: &Path, r: &mut Record) {
    if r.timings.contains_key("spatial") {
        return;
    }
    let path = out
        .join("runs")
        .join(format!("{}-{}-{}", r.source, r.target, r.method))
        .join("report.json");
    let total = std::fs::read_to_string(path)
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| {
            v.pointer("/spatial_map/timings/total")
                .and_then(|x| x.as_f64())
        });
    if total.is_some() {
        r.timings.insert("spatial".into(), total);
    }
}

fn empty(s: &str, t: &str, m: &str) -> Record {
    Record {
        source: s.into(),
        target: t.into(),
        method: m.into(),
        vertices: (0, 0),
        refused: None,
        notes: Vec::new(),
        error: None,
        mean: None,
        median: None,
        vertex_mean: None,
        scored: (0, 0),
        wall_seconds: 0.0,
        timings: BTreeMap::new(),
        peak_resident_bytes: None,
        memory_estimate_bytes: None,
        curve: Vec::new(),
        eval_seconds: 0.0,
        descriptor_disagreement: None,
        descriptor_weight: None,
        reverse_search: None,
    }
}

fn read_records(path: &Path) -> Result<Vec<Record>> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| serde_json::from_str(l).with_context(|| format!("{}: {l}", path.display())))
        .collect()
}

use crate::bench_cli_summary::write_summary;

#[cfg(test)]
#[path = "bench_cli_tests.rs"]
mod tests;
