//! `cargo xtask bench-{tosca,scape,tosca-r,faust-r}` and `cargo xtask merge`: every matcher on
//! every evaluated pair, scored by the `eval` crate.
//!
//! Output, in `--out` (default `results/<bench>`; a shard writes `…/shard-I-of-N/`):
//! `pairs.json` (per pair and method: errors, coverage, seconds per stage), `summary.md` (the
//! tables that go into docs/RESULTS.md) and `curves.svg` (the pooled cumulative curves).

use std::path::{Path, PathBuf};
use std::sync::Mutex;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use meshio::gt::{self, Base};
use meshio::{Correspondence, SurfacePoint, TriMesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

mod output;
pub(crate) use output::mean_curve;
pub use output::{Meta, merge};
use output::{machine, write_outputs};

/// Which benchmark.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Bench {
    /// TOSCA resampled to ≈3000 vertices (`cargo xtask resample`), all ordered same-class pairs;
    /// symmetric truth from the `<target>.sym.loc` files (all classes but gorilla).
    Tosca,
    /// SCAPE resampled likewise (symmetric truth on every pair).
    Scape,
    /// TOSCA_r (≈5k, remeshed), `test_pairs.txt`, `.vts` ground truth with symmetric truth.
    ToscaR,
    /// FAUST_r likewise.
    FaustR,
}

impl Bench {
    fn name(self) -> &'static str {
        match self {
            Bench::Tosca => "tosca",
            Bench::Scape => "scape",
            Bench::ToscaR => "tosca_r",
            Bench::FaustR => "faust_r",
        }
    }
}

/// Arguments shared by the bench tasks.
#[derive(clap::Args, Clone)]
pub struct Args {
    /// Data folder (default ../shared/data).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Resampled data folder for bench-tosca / bench-scape (made by `cargo xtask resample`;
    /// created on the fly when missing).
    #[arg(long, default_value = "results/resampled")]
    resampled: PathBuf,
    /// Pairs file (`src<TAB>tgt` per line); default: the benchmark's own list.
    #[arg(long)]
    pairs: Option<PathBuf>,
    /// Use only the first N pairs of the list.
    #[arg(long)]
    limit: Option<usize>,
    /// Methods to run (comma-separated): fm, fm_icp, idpc, cpd, zoomout, spatial.
    #[arg(long, value_delimiter = ',', default_values_t = default_methods())]
    methods: Vec<String>,
    /// Pairs processed at once (each pair runs single-threaded).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Process only shard I of N (`I/N`, 0-based), for cluster schedulers; merge with `cargo xtask merge`.
    #[arg(long)]
    shard: Option<String>,
    /// Score only N ground-truth points per pair, a seeded random subset (default: all).
    #[arg(long)]
    sample: Option<usize>,
    /// Output folder (default results/BENCH).
    #[arg(long)]
    out: Option<PathBuf>,
    /// JSON file of spatial-map options (`coupling::SpatialMapOptions`; fields left out keep
    /// their defaults, e.g. `{"support": {"radius_edges": 2.5}}`).
    #[arg(long)]
    spatial_options: Option<PathBuf>,
    /// The spectral method the spatial rows start from (fm, fm_icp, idpc, cpd, zoomout;
    /// default zoomout), as `match --init`.
    #[arg(long, default_value = "zoomout")]
    spatial_init: String,
    /// `off`: ZoomOut starts from the single descriptor-based map (no initialization search);
    /// `K`: the search enumerates the signs of the first K − 1 non-constant eigenfunctions
    /// (1–12, default 6); as `match --init-search`.
    #[arg(long, value_name = "K|off")]
    init_search: Option<fmap::search::InitSearch>,
    /// JSON file of the initialization search's options (`fmap::search::SearchOptions`; fields
    /// left out keep their defaults, e.g. `{"reverse_margin": 0.1}`), as `search` in `match
    /// --config`; `--init-search` applies on top.
    #[arg(long)]
    search_options: Option<PathBuf>,
    /// Eigenpairs per shape (default that of `fmap::PipelineOptions`, 128), as `n_eigen` in
    /// `match --config`.
    #[arg(long)]
    n_eigen: Option<usize>,
    /// Size ZoomOut ends at (default 100), as `zoomout_k_final` in `match --config`.
    #[arg(long)]
    zoomout_k_final: Option<usize>,
    /// ZoomOut's size step, as `zoomout_step` in `match --config`.
    #[arg(long)]
    zoomout_step: Option<usize>,
    /// ZoomOut's iterations from this size on are bijective (`fmap::ZoomOutOptions::bijective_from`;
    /// default none), as `zoomout_bijective_from` in `match --config`. It applies to the
    /// `zoomout` method and to the spatial map's start alike.
    #[arg(long)]
    zoomout_bijective_from: Option<usize>,
    /// Size the spatial map's ZoomOut start is continued to (default 150), as
    /// `spatial_zoomout_k` in `match --config`.
    #[arg(long)]
    spatial_zoomout_k: Option<usize>,
    /// Step of that continuation (default ZoomOut's step), as `spatial_zoomout_step` in `match
    /// --config`.
    #[arg(long)]
    spatial_zoomout_step: Option<usize>,
    /// The adaptive reverse search's rule, `MAX_MARGIN,MIN_DISAGREEMENT` (default
    /// `0.1,0.08`) or `none`, as `reverse_search` in `match --config`.
    #[arg(long, value_name = "M,T|none")]
    reverse_search: Option<String>,
    /// Whether that continuation is bijective (default true), as `spatial_zoomout_bijective`
    /// in `match --config`.
    #[arg(long)]
    spatial_zoomout_bijective: Option<bool>,
    /// Weight of the WKS descriptors in that continuation's point maps (0: none), as
    /// `spatial_zoomout_descriptors` in `match --config`.
    #[arg(long)]
    spatial_zoomout_descriptors: Option<f64>,
    /// The descriptor disagreement above which that weight is not used (`none`: used on
    /// every pair), as `spatial_zoomout_guide_max_disagreement` in `match --config`.
    #[arg(long, value_name = "T|none")]
    spatial_zoomout_guide_max_disagreement: Option<String>,
}

/// `--reverse-search`: `none`, or `MAX_MARGIN,MIN_DISAGREEMENT`.
fn parse_reverse_rule(text: &str) -> Result<Option<pipeline::ReverseRule>> {
    if text == "none" {
        return Ok(None);
    }
    let v: Vec<f64> = text
        .split(',')
        .map(|t| t.trim().parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .ok()
        .filter(|v: &Vec<f64>| v.len() == 2)
        .with_context(|| format!("--reverse-search: `{text}` is not `none` or `M,T`"))?;
    let rule = pipeline::ReverseRule {
        max_margin: v[0],
        min_disagreement: v[1],
    };
    rule.check()
        .map_err(|e| anyhow::anyhow!("--reverse-search: {e}"))?;
    Ok(Some(rule))
}

fn default_methods() -> Vec<String> {
    crate::methods::ALL.iter().map(|s| s.to_string()).collect()
}

/// One method's result on one pair.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct MethodResult {
    /// Mean error against the direct ground truth (geodesic / √area).
    pub direct_mean: f64,
    /// Median error against the direct ground truth.
    pub direct_median: f64,
    /// Mean against the symmetric truth, where the dataset has one.
    pub sym_mean: Option<f64>,
    /// min(direct, symmetric): "symmetry allowed".
    pub best_mean: f64,
    /// `direct` or `symmetric`.
    pub picked: String,
    /// Share of target vertices hit by the vertex map.
    pub coverage: Option<f64>,
    /// Seconds per stage (eigen and descriptors are shared by the methods of a pair and
    /// counted in each method's total).
    pub seconds: std::collections::BTreeMap<String, f64>,
    /// Total seconds of the method (shared stages included, evaluation excluded).
    pub total_seconds: f64,
    /// Cumulative curve of the errors used for `best_mean` (t = 0 … 0.25 step 0.005).
    pub curve: Vec<f64>,
    /// Seconds spent evaluating, the pair's shared evaluation divided by the methods (not part
    /// of the method's time).
    pub eval_seconds: f64,
    /// The pair's descriptor disagreement under the method's map
    /// ([`fmap::descriptor_disagreement`]; `zoomout` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub descriptor_disagreement: Option<f64>,
    /// The descriptor weight the spatial rows' start used, when it chose pair by pair.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub descriptor_weight: Option<f64>,
    /// The adaptive reverse search's decision on the run's ZoomOut
    /// (`pipeline::ReverseChoice`, as report.json's `reverse_search`), when its rule was
    /// checked.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reverse_search: Option<serde_json::Value>,
}

/// All methods on one pair.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PairResult {
    /// Source shape name.
    pub source: String,
    /// Target shape name.
    pub target: String,
    /// Vertex counts (source, target).
    pub vertices: (usize, usize),
    /// Per method (by name): the result, or the error message.
    pub methods: std::collections::BTreeMap<String, std::result::Result<MethodResult, String>>,
}

/// The evaluated data of one pair.
pub struct PairData {
    /// Source shape name.
    pub src_name: String,
    /// Target shape name.
    pub tgt_name: String,
    /// Source mesh.
    pub src: TriMesh,
    /// Target mesh.
    pub tgt: TriMesh,
    /// Direct ground truth.
    pub gt: Correspondence,
    /// Symmetric ground truth, when the dataset has one.
    pub sym: Option<Correspondence>,
}

fn read_pairs(path: &Path) -> Result<Vec<(String, String)>> {
    let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
    Ok(text
        .lines()
        .filter_map(|l| {
            let mut t = l.split_whitespace();
            Some((t.next()?.to_string(), t.next()?.to_string()))
        })
        .collect())
}

/// Lists the pairs of a benchmark and a loader for each.
fn pair_list(bench: Bench, a: &Args) -> Result<(PathBuf, Vec<(String, String)>)> {
    let data = a.data.clone().unwrap_or_else(crate::default_data);
    let (root, default_pairs) = match bench {
        Bench::ToscaR | Bench::FaustR => {
            let ds = if bench == Bench::ToscaR {
                "TOSCA_r"
            } else {
                "FAUST_r"
            };
            crate::require_data(&data, ds)?;
            (data.join(ds), data.join(ds).join("test_pairs.txt"))
        }
        Bench::Tosca | Bench::Scape => {
            let ds = if bench == Bench::Tosca {
                "TOSCA"
            } else {
                "SCAPE"
            };
            let root = a.resampled.join(ds);
            if !root.join("pairs.tsv").exists() {
                crate::require_data(&data, if ds == "SCAPE" { "SCAPE/off" } else { ds })?;
                eprintln!(
                    "{} missing: running `cargo xtask resample` for {ds} first",
                    root.display()
                );
                crate::resample::resample_dataset(&data, &a.resampled, ds, 3000)?;
            }
            (root.clone(), root.join("pairs.tsv"))
        }
    };
    let mut pairs = read_pairs(a.pairs.as_deref().unwrap_or(&default_pairs))?;
    if let Some(n) = a.limit {
        pairs.truncate(n);
    }
    Ok((root, pairs))
}

fn load_pair(bench: Bench, root: &Path, s: &str, t: &str) -> Result<PairData> {
    match bench {
        Bench::ToscaR | Bench::FaustR => {
            let src = meshio::read_mesh(root.join("off").join(format!("{s}.off")))?;
            let tgt = meshio::read_mesh(root.join("off").join(format!("{t}.off")))?;
            let c = root.join("corres");
            let a = gt::read_vts(c.join(format!("{s}.vts")), src.n_vertices())?;
            let b = gt::read_vts(c.join(format!("{t}.vts")), tgt.n_vertices())?;
            let bs = gt::read_vts(c.join(format!("{t}.sym.vts")), tgt.n_vertices())?;
            Ok(PairData {
                src_name: s.into(),
                tgt_name: t.into(),
                gt: gt::from_vts(&a, &b)?,
                sym: Some(gt::from_vts(&a, &bs)?),
                src,
                tgt,
            })
        }
        Bench::Tosca | Bench::Scape => {
            let src = meshio::read_mesh(root.join(format!("{s}.off")))?;
            let tgt = meshio::read_mesh(root.join(format!("{t}.off")))?;
            let orig =
                gt::read_vertex_list(root.join(format!("{s}.orig")), Base::Zero, usize::MAX)?;
            if orig.len() != src.n_vertices() {
                bail!(
                    "{s}.orig has {} lines for {} vertices",
                    orig.len(),
                    src.n_vertices()
                );
            }
            // direct truth: loc_t[orig_s[a]]; symmetric truth (where resample built one for the
            // target, see resample.rs): symloc_t[orig_s[a]]
            let through = |file: &str| -> Result<Correspondence> {
                let loc = gt::read_bary_points(root.join(file), Base::Zero, tgt.n_faces())?;
                let target = orig
                    .iter()
                    .map(|&v| {
                        loc.get(v as usize).copied().with_context(|| {
                            format!("{s}.orig names full-resolution vertex {v}, beyond {file}")
                        })
                    })
                    .collect::<Result<Vec<SurfacePoint>>>()?;
                Ok(Correspondence {
                    source: (0..src.n_vertices() as u32)
                        .map(SurfacePoint::Vertex)
                        .collect(),
                    target,
                })
            };
            let gt = through(&format!("{t}.loc"))?;
            let sym_file = format!("{t}.sym.loc");
            let sym = if root.join(&sym_file).exists() {
                Some(through(&sym_file)?)
            } else {
                None
            };
            Ok(PairData {
                src_name: s.into(),
                tgt_name: t.into(),
                gt,
                sym,
                src,
                tgt,
            })
        }
    }
}

/// Keeps `n` ground-truth pairs chosen by a seeded shuffle (the same for every method and run).
fn subsample(p: &mut PairData, n: usize) {
    let len = p.gt.len();
    if n >= len {
        return;
    }
    let mut idx: Vec<usize> = (0..len).collect();
    let mut state = 0x5EED_u64;
    for i in (1..len).rev() {
        state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        idx.swap(i, (z % (i as u64 + 1)) as usize);
    }
    idx.truncate(n);
    idx.sort_unstable();
    fn pick(c: &Correspondence, idx: &[usize]) -> Correspondence {
        Correspondence {
            source: idx.iter().map(|&k| c.source[k]).collect(),
            target: idx.iter().map(|&k| c.target[k]).collect(),
        }
    }
    p.gt = pick(&p.gt, &idx);
    p.sym = p.sym.as_ref().map(|s| pick(s, &idx));
}

fn parse_shard(s: &str) -> Result<(usize, usize)> {
    let (i, n) = s.split_once('/').context("--shard takes I/N")?;
    let (i, n): (usize, usize) = (i.parse()?, n.parse()?);
    if n == 0 || i >= n {
        bail!("--shard {s}: need 0 ≤ I < N");
    }
    Ok((i, n))
}

fn run_pair(p: &PairData, methods: &[String], opts: &pipeline::Options) -> PairResult {
    let mut out = std::collections::BTreeMap::new();
    let runs = crate::methods::run_all(&p.src, &p.tgt, methods, opts);
    let ev = eval::Evaluator::new(&p.tgt);
    let ok: Vec<(&String, &crate::methods::Run)> = runs
        .iter()
        .filter_map(|(n, r)| r.as_ref().ok().map(|r| (n, r)))
        .collect();
    let maps: Vec<&[SurfacePoint]> = ok.iter().map(|(_, r)| r.points.as_slice()).collect();
    let t0 = Instant::now();
    let evals = eval::evaluate_maps(&ev, &p.src, &maps, &p.gt, p.sym.as_ref());
    let eval_seconds = t0.elapsed().as_secs_f64();
    for (name, r) in &runs {
        if let Err(e) = r {
            out.insert(name.clone(), Err(e.clone()));
        }
    }
    match evals {
        Err(e) => {
            for (name, _) in &ok {
                out.insert((*name).clone(), Err(format!("evaluation: {e}")));
            }
        }
        Ok(evals) => {
            for ((name, run), e) in ok.iter().zip(evals) {
                let curve = match (&e.symmetric, e.picked) {
                    (Some(s), eval::Picked::Symmetric) => s.curve.fraction.clone(),
                    _ => e.direct.curve.fraction.clone(),
                };
                out.insert(
                    (*name).clone(),
                    Ok(MethodResult {
                        direct_mean: e.direct.mean,
                        direct_median: e.direct.median,
                        sym_mean: e.symmetric.as_ref().map(|s| s.mean),
                        best_mean: e.best_mean,
                        picked: format!("{:?}", e.picked).to_lowercase(),
                        coverage: match (&e.quality, &run.vertex_map) {
                            (Some(q), _) => Some(q.coverage_vertices),
                            (None, Some(vm)) => eval::map_quality(&p.src, &p.tgt, vm, None)
                                .ok()
                                .map(|q| q.coverage_vertices),
                            (None, None) => None,
                        },
                        total_seconds: run.seconds.values().sum(),
                        seconds: run.seconds.clone(),
                        curve,
                        eval_seconds: eval_seconds / ok.len().max(1) as f64,
                        descriptor_disagreement: run.descriptor_disagreement,
                        descriptor_weight: run.descriptor_weight,
                        reverse_search: run
                            .reverse_search
                            .as_ref()
                            .and_then(|c| serde_json::to_value(c).ok()),
                    }),
                );
            }
        }
    }
    PairResult {
        source: p.src_name.clone(),
        target: p.tgt_name.clone(),
        vertices: (p.src.n_vertices(), p.tgt.n_vertices()),
        methods: out,
    }
}

/// Runs a benchmark.
pub fn run(bench: Bench, a: Args) -> Result<()> {
    for m in &a.methods {
        if !crate::methods::ALL.contains(&m.as_str()) {
            bail!(
                "unknown method {m} (known: {})",
                crate::methods::ALL.join(", ")
            );
        }
    }
    let mut opts = pipeline::Options::default();
    if let Some(path) = &a.spatial_options {
        let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
        opts.spatial = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a SpatialMapOptions JSON object", path.display()))?;
    }
    opts.spatial_init = match pipeline::Method::from_name(&a.spatial_init) {
        Some(pipeline::Method::Spatial) | None => {
            bail!(
                "--spatial-init {}: expected fm, fm_icp, idpc, cpd or zoomout",
                a.spatial_init
            )
        }
        Some(m) => pipeline::SpatialInit(m.spectral()),
    };
    if let Some(n) = a.n_eigen {
        opts.fmap.n_eigen = n;
    }
    if let Some(k) = a.zoomout_k_final {
        opts.fmap.zoomout.k_final = k;
    }
    if a.zoomout_bijective_from.is_some() {
        opts.fmap.zoomout.bijective_from = a.zoomout_bijective_from;
    }
    if let Some(k) = a.zoomout_step {
        opts.fmap.zoomout.step = k;
    }
    if let Some(k) = a.spatial_zoomout_k {
        opts.spatial_zoomout_k = k;
    }
    opts.spatial_zoomout_step = a.spatial_zoomout_step;
    if let Some(b) = a.spatial_zoomout_bijective {
        opts.spatial_zoomout_bijective = b;
    }
    if let Some(w) = a.spatial_zoomout_descriptors {
        opts.spatial_zoomout_descriptors = fmap::DescriptorGuide::check_weight(w)
            .map_err(|e| anyhow::anyhow!("--spatial-zoomout-descriptors: {e}"))?;
    }
    if let Some(r) = &a.reverse_search {
        opts.reverse_search = parse_reverse_rule(r)?;
    }
    if let Some(t) = &a.spatial_zoomout_guide_max_disagreement {
        opts.spatial_zoomout_guide_max_disagreement = match t.as_str() {
            "none" => None,
            t => Some(
                t.parse::<f64>()
                    .ok()
                    .filter(|t| *t >= 0.0)
                    .with_context(|| {
                        format!(
                            "--spatial-zoomout-guide-max-disagreement: `{t}` is not a number ≥ 0"
                        )
                    })?,
            ),
        };
    }
    if let Some(path) = &a.search_options {
        let text = std::fs::read_to_string(path).with_context(|| path.display().to_string())?;
        opts.fmap.search = Some(
            serde_json::from_str(&text)
                .with_context(|| format!("{}: not a SearchOptions JSON object", path.display()))?,
        );
    }
    if let Some(i) = a.init_search {
        i.apply(&mut opts.fmap.search);
    }
    let (root, pairs) = pair_list(bench, &a)?;
    let (shard_i, shard_n) = match &a.shard {
        Some(s) => parse_shard(s)?,
        None => (0, 1),
    };
    let mine: Vec<(usize, (String, String))> = pairs
        .into_iter()
        .enumerate()
        .filter(|(k, _)| k % shard_n == shard_i)
        .collect();
    let mut out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("results").join(bench.name()));
    if a.shard.is_some() {
        out = out.join(format!("shard-{shard_i}-of-{shard_n}"));
    }
    std::fs::create_dir_all(&out)?;
    let bar = indicatif::ProgressBar::new(mine.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{elapsed_precise} [{bar:40}] {pos}/{len} {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let started = Instant::now();
    let results: Mutex<Vec<(usize, PairResult)>> = Mutex::new(Vec::new());
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.max(1))
        .build()?;
    let failures: Mutex<Vec<String>> = Mutex::new(Vec::new());
    pool.install(|| {
        mine.par_iter().for_each(|(k, (s, t))| {
            match load_pair(bench, &root, s, t) {
                Ok(mut p) => {
                    if let Some(n) = a.sample {
                        subsample(&mut p, n);
                    }
                    let r = run_pair(&p, &a.methods, &opts);
                    bar.set_message(format!("{s}→{t}"));
                    if bar.is_hidden() {
                        // no terminal: one line per pair instead of the bar
                        eprintln!("[{}/{}] {s}→{t} done", bar.position() + 1, mine.len());
                    }
                    results.lock().expect("no poisoning").push((*k, r));
                }
                Err(e) => failures
                    .lock()
                    .expect("no poisoning")
                    .push(format!("{s}→{t}: {e:#}")),
            }
            bar.inc(1);
        })
    });
    bar.finish_and_clear();
    let failures = failures.into_inner().expect("no poisoning");
    for f in &failures {
        eprintln!("failed to load {f}");
    }
    let mut results = results.into_inner().expect("no poisoning");
    results.sort_by_key(|r| r.0);
    let results: Vec<PairResult> = results.into_iter().map(|r| r.1).collect();
    let meta = Meta {
        bench: bench.name().to_string(),
        methods: a.methods.clone(),
        threads: a.threads,
        shard: a.shard.clone(),
        wall_seconds: started.elapsed().as_secs_f64(),
        machine: machine(),
        command: std::env::args().collect::<Vec<_>>().join(" "),
    };
    write_outputs(&out, &meta, &results)?;
    eprintln!(
        "{}: {} pairs in {:.0} s → {}",
        bench.name(),
        results.len(),
        meta.wall_seconds,
        out.display()
    );
    if !failures.is_empty() {
        bail!("{} pairs could not be loaded", failures.len());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn write_points(path: &Path, pts: &[(u32, [f64; 3])]) {
        let s: String = pts
            .iter()
            .map(|(f, w)| format!("{f} {} {} {}\n", w[0], w[1], w[2]))
            .collect();
        std::fs::write(path, s).unwrap();
    }

    #[test]
    fn resampled_pairs_read_the_symmetric_truth_through_orig() {
        let dir = std::env::temp_dir().join(format!("xtask-bench-sym-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let m = meshio::primitives::icosphere(0);
        for name in ["a", "b", "c"] {
            meshio::write_mesh(&m, dir.join(format!("{name}.off"))).unwrap();
        }
        // a's simplified vertex i is full-resolution vertex 2i mod 12 (full meshes of 12 vertices)
        let orig: String = (0..12).map(|i| format!("{}\n", (2 * i) % 12)).collect();
        std::fs::write(dir.join("a.orig"), orig).unwrap();
        let loc: Vec<(u32, [f64; 3])> = (0..12).map(|v| (v, [1.0, 0.0, 0.0])).collect();
        let sym: Vec<(u32, [f64; 3])> = (0..12).map(|v| (19 - v, [0.0, 0.5, 0.5])).collect();
        for name in ["b", "c"] {
            write_points(&dir.join(format!("{name}.loc")), &loc);
        }
        write_points(&dir.join("b.sym.loc"), &sym);
        let p = load_pair(Bench::Tosca, &dir, "a", "b").unwrap();
        let s = p.sym.expect("b has a .sym.loc");
        assert_eq!(s.source, p.gt.source);
        for i in 0..12usize {
            let v = (2 * i as u32) % 12;
            assert_eq!(
                p.gt.target[i],
                SurfacePoint::Face {
                    face: v,
                    bary: [1.0, 0.0, 0.0]
                }
            );
            assert_eq!(
                s.target[i],
                SurfacePoint::Face {
                    face: 19 - v,
                    bary: [0.0, 0.5, 0.5]
                }
            );
        }
        // no .sym.loc (e.g. gorilla): no symmetric truth
        let p = load_pair(Bench::Tosca, &dir, "a", "c").unwrap();
        assert!(p.sym.is_none());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
