//! The outputs of a benchmark run: `pairs.json`, `summary.md` (the tables for docs/RESULTS.md,
//! with the symmetric-truth section), `curves.svg`, and `cargo xtask merge` of shards.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use serde::{Deserialize, Serialize};

use super::{MethodResult, PairResult};

/// Run metadata stored with the results.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Meta {
    /// Benchmark name.
    pub bench: String,
    /// Methods run.
    pub methods: Vec<String>,
    /// Pairs in parallel.
    pub threads: usize,
    /// Shard, if any.
    pub shard: Option<String>,
    /// Wall-clock seconds of the run.
    pub wall_seconds: f64,
    /// CPU model and core count.
    pub machine: String,
    /// The command line.
    pub command: String,
}

pub(super) fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!("{cpu}, {cores} cores")
}

#[derive(Serialize, Deserialize)]
struct PairsFile {
    meta: Meta,
    pairs: Vec<PairResult>,
}

pub(super) fn write_outputs(out: &Path, meta: &Meta, results: &[PairResult]) -> Result<()> {
    let file = PairsFile {
        meta: meta.clone(),
        pairs: results.to_vec(),
    };
    meshio::write_atomic(
        &out.join("pairs.json"),
        serde_json::to_string_pretty(&file)?.as_bytes(),
    )?;
    meshio::write_atomic(
        &out.join("summary.md"),
        summary_markdown(meta, results).as_bytes(),
    )?;
    let thresholds: Vec<f64> = (0..=50).map(|i| i as f64 * 0.005).collect();
    let mut curves = Vec::new();
    for m in &meta.methods {
        let ok = ok_results(results, m);
        if ok.is_empty() {
            continue;
        }
        let per_pair: Vec<&[f64]> = ok.iter().map(|r| r.curve.as_slice()).collect();
        curves.push((m.clone(), mean_curve(&thresholds, &per_pair)));
    }
    let refs: Vec<(String, &eval::Curve)> = curves.iter().map(|(n, c)| (n.clone(), c)).collect();
    let title = format!(
        "{} ({} pairs{})",
        meta.bench,
        results.len(),
        sym_note(results)
    );
    meshio::write_atomic(
        &out.join("curves.svg"),
        eval::svg::curves(&title, &refs).as_bytes(),
    )?;
    Ok(())
}

/// The successful results of method `m`, pair by pair.
fn ok_results<'a>(results: &'a [PairResult], m: &str) -> Vec<&'a MethodResult> {
    results
        .iter()
        .filter_map(|p| p.methods.get(m).and_then(|r| r.as_ref().ok()))
        .collect()
}

fn sym_note(results: &[PairResult]) -> &'static str {
    if results.iter().any(pair_has_sym) {
        ", symmetry allowed"
    } else {
        ", direct ground truth"
    }
}

fn summary_markdown(meta: &Meta, results: &[PairResult]) -> String {
    let mut s = format!(
        "# {} — {} pairs\n\nCommand: `{}`  \nMachine: {}; {} pair(s) at a time, each single-threaded; wall clock {:.0} s.\n\nErrors are geodesic distances on the target divided by √(target area); \"sym-allowed\" is per pair the better of the direct and symmetric ground truth (equal to direct where the dataset has no symmetric truth). Seconds are per pair, all stages of the method (shared eigen/descriptor stages included), evaluation excluded.\n\n",
        meta.bench,
        results.len(),
        meta.command,
        meta.machine,
        meta.threads,
        meta.wall_seconds
    );
    s.push_str("| method | pairs ok | direct mean | sym-allowed mean | median (avg) | coverage | seconds / pair |\n|---|---|---|---|---|---|---|\n");
    for m in &meta.methods {
        let ok = ok_results(results, m);
        if ok.is_empty() {
            s.push_str(&format!(
                "| {m} | 0 / {} | – | – | – | – | – |\n",
                results.len()
            ));
            continue;
        }
        let n = ok.len() as f64;
        let avg = |f: &dyn Fn(&MethodResult) -> f64| ok.iter().map(|r| f(r)).sum::<f64>() / n;
        let cov: Vec<f64> = ok.iter().filter_map(|r| r.coverage).collect();
        s.push_str(&format!(
            "| {m} | {} / {} | {:.4} | {:.4} | {:.4} | {} | {:.2} |\n",
            ok.len(),
            results.len(),
            avg(&|r| r.direct_mean),
            avg(&|r| r.best_mean),
            avg(&|r| r.direct_median),
            if cov.is_empty() {
                "–".to_string()
            } else {
                format!("{:.3}", cov.iter().sum::<f64>() / cov.len() as f64)
            },
            avg(&|r| r.total_seconds),
        ));
    }
    s.push_str(&symmetric_section(meta, results));
    s.push_str(
        "\n## Per pair (sym-allowed mean; `s` = the symmetric truth was picked)\n\n| pair |",
    );
    for m in &meta.methods {
        s.push_str(&format!(" {m} |"));
    }
    s.push_str("\n|---|");
    for _ in &meta.methods {
        s.push_str("---|");
    }
    s.push('\n');
    for p in results {
        s.push_str(&format!("| {}-{} |", p.source, p.target));
        for m in &meta.methods {
            match p.methods.get(m) {
                Some(Ok(r)) => s.push_str(&format!(
                    " {:.4}{} |",
                    r.best_mean,
                    if r.picked == "symmetric" { " s" } else { "" }
                )),
                Some(Err(e)) => s.push_str(&format!(
                    " error: {} |",
                    e.chars().take(40).collect::<String>()
                )),
                None => s.push_str(" – |"),
            }
        }
        s.push('\n');
    }
    s
}

/// Whether a pair was scored against a symmetric truth (by any method that ran).
fn pair_has_sym(p: &PairResult) -> bool {
    p.methods
        .values()
        .any(|r| r.as_ref().is_ok_and(|m| m.sym_mean.is_some()))
}

/// The summary's account of the symmetric ground truth: on how many pairs it exists (naming the
/// pairs without one) and, per method, on how many pairs it was the better of the two.
fn symmetric_section(meta: &Meta, results: &[PairResult]) -> String {
    let with = results.iter().filter(|p| pair_has_sym(p)).count();
    let mut s = format!(
        "\nSymmetric ground truth on {with} of {} pairs",
        results.len()
    );
    let without: Vec<String> = results
        .iter()
        .filter(|p| !pair_has_sym(p))
        .map(|p| format!("{}-{}", p.source, p.target))
        .collect();
    if with == 0 {
        s.push_str(" (none: sym-allowed = direct).\n");
        return s;
    }
    if without.is_empty() {
        s.push_str(".\n");
    } else {
        s.push_str(&format!(
            "; without one (sym-allowed = direct): {}.\n",
            without.join(", ")
        ));
    }
    s.push_str("\n| method | symmetric truth picked | sym mean where picked | direct mean there |\n|---|---|---|---|\n");
    for m in &meta.methods {
        let ok: Vec<&MethodResult> = ok_results(results, m)
            .into_iter()
            .filter(|r| r.sym_mean.is_some())
            .collect();
        let picked: Vec<&&MethodResult> = ok.iter().filter(|r| r.picked == "symmetric").collect();
        let n = picked.len().max(1) as f64;
        if picked.is_empty() {
            s.push_str(&format!("| {m} | 0 / {} | – | – |\n", ok.len()));
        } else {
            s.push_str(&format!(
                "| {m} | {} / {} | {:.4} | {:.4} |\n",
                picked.len(),
                ok.len(),
                picked.iter().map(|r| r.best_mean).sum::<f64>() / n,
                picked.iter().map(|r| r.direct_mean).sum::<f64>() / n,
            ));
        }
    }
    s
}

/// The mean of per-pair cumulative curves sampled at `thresholds` (each `curves[i]` has one
/// fraction per threshold), as the `curves.svg` of every bench draws them.
pub(crate) fn mean_curve(thresholds: &[f64], curves: &[&[f64]]) -> eval::Curve {
    let mut fraction = vec![0.0; thresholds.len()];
    for c in curves {
        for (a, f) in fraction.iter_mut().zip(c.iter()) {
            *a += f / curves.len() as f64;
        }
    }
    eval::Curve {
        thresholds: thresholds.to_vec(),
        fraction,
    }
}

/// `cargo xtask merge DIR`: combines `DIR/shard-*/pairs.json` into `DIR/{pairs.json, summary.md,
/// curves.svg}`.
pub fn merge(dir: &Path) -> Result<()> {
    let mut shards: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| {
            p.file_name()
                .is_some_and(|n| n.to_string_lossy().starts_with("shard-"))
        })
        .collect();
    shards.sort();
    if shards.is_empty() {
        bail!("no shard-*/ folders in {}", dir.display());
    }
    let mut all = Vec::new();
    let mut meta: Option<Meta> = None;
    let mut wall = 0.0f64;
    for sh in &shards {
        let f: PairsFile = serde_json::from_str(&std::fs::read_to_string(sh.join("pairs.json"))?)
            .with_context(|| sh.display().to_string())?;
        wall = wall.max(f.meta.wall_seconds);
        meta.get_or_insert(f.meta);
        all.extend(f.pairs);
    }
    all.sort_by(|a, b| (&a.source, &a.target).cmp(&(&b.source, &b.target)));
    let mut meta = meta.context("no shards")?;
    meta.shard = None;
    meta.wall_seconds = wall;
    meta.command = format!("{} (merged from {} shards)", meta.command, shards.len());
    write_outputs(dir, &meta, &all)?;
    eprintln!(
        "merged {} pairs from {} shards into {}",
        all.len(),
        shards.len(),
        dir.display()
    );
    Ok(())
}
