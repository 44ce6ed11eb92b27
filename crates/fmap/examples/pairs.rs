//! Runs the pipeline on the first N test pairs of a dataset and writes the maps and timings.
//!
//! ```text
//! cargo run --release -p spatialmaps-fmap --example fmap_pairs -- DATASET_DIR N_PAIRS OUT_DIR [METHODS]
//! ```
//! `DATASET_DIR` holds `test_pairs.txt` (source TAB target) and `off/<name>.off`; `METHODS` is a
//! comma list of `fm,fm_icp,idpc,cpd,zoomout` (default all). Output:
//! `OUT_DIR/<src>__<tgt>/map_<method>.txt` (line i = 0-based target vertex of source vertex i)
//! and `OUT_DIR/timings.json` (seconds per stage, per pair and method). For single-thread
//! timings run with `RAYON_NUM_THREADS=1`. Environment overrides for experiments:
//! `FMAP_RULE=transport`, `FMAP_K`, `FMAP_K0`, `FMAP_LANDMARKS=auto`.

use std::fs;
use std::path::PathBuf;

use anyhow::{Context, bail};
use fmap::{Method, P2pRule, PipelineOptions, PreparedShape, match_prepared};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        bail!("usage: pairs DATASET_DIR N_PAIRS OUT_DIR [METHODS]");
    }
    let dir = PathBuf::from(&args[1]);
    let n_pairs: usize = args[2].parse().context("N_PAIRS")?;
    let out = PathBuf::from(&args[3]);
    let methods: Vec<Method> = args
        .get(4)
        .map(|s| s.as_str())
        .unwrap_or("fm,fm_icp,idpc,cpd,zoomout")
        .split(',')
        .map(|m| Method::from_name(m).with_context(|| format!("unknown method {m}")))
        .collect::<anyhow::Result<_>>()?;
    let mut opts = PipelineOptions::default();
    if std::env::var("FMAP_RULE").as_deref() == Ok("transport") {
        opts.rule = P2pRule::Transport;
        opts.icp.rule = P2pRule::Transport;
        opts.zoomout.rule = P2pRule::Transport;
    }
    if let Ok(k) = std::env::var("FMAP_K") {
        opts.k = k.parse()?;
    }
    if std::env::var("FMAP_LANDMARKS").as_deref() == Ok("auto") {
        opts.landmarks = fmap::Landmarks::Auto(fmap::MatcherOptions::default());
    }
    if let Ok(k) = std::env::var("FMAP_K0") {
        opts.k_zoomout_start = k.parse()?;
    }
    let pairs = fs::read_to_string(dir.join("test_pairs.txt"))?;
    let mut report = Vec::new();
    for line in pairs.lines().filter(|l| !l.trim().is_empty()).take(n_pairs) {
        let mut it = line.split_whitespace();
        let (s, t) = (it.next().context("pair")?, it.next().context("pair")?);
        let ms = meshio::read_mesh(dir.join("off").join(format!("{s}.off")))?;
        let mt = meshio::read_mesh(dir.join("off").join(format!("{t}.off")))?;
        let (ps, e1, d1) = PreparedShape::new(&ms, &opts)?;
        let (pt, e2, d2) = PreparedShape::new(&mt, &opts)?;
        let pair_dir = out.join(format!("{s}__{t}"));
        fs::create_dir_all(&pair_dir)?;
        let mut per = serde_json::Map::new();
        for &m in &methods {
            let (_, map, _, tm, st) = match_prepared(&ps, &pt, m, &opts)?;
            meshio::gt::write_vertex_map(pair_dir.join(format!("map_{}.txt", m.name())), &map)?;
            let total = e1 + e2 + d1 + d2 + tm.total();
            println!(
                "{s}->{t} {:8} eigen {:.2} descr {:.2} match {:.2} fm {:.3} p2p {:.3} refine {:.2} total {:.2} (cg {} it, res {:.1e})",
                m.name(),
                e1 + e2,
                d1 + d2,
                tm.matching,
                tm.fm_solve,
                tm.p2p,
                tm.refine,
                total,
                st.iterations,
                st.relative_residual
            );
            per.insert(
                m.name().into(),
                serde_json::json!({
                    "eigen": e1 + e2, "descriptors": d1 + d2, "matching": tm.matching,
                    "fm_solve": tm.fm_solve, "p2p": tm.p2p, "refine": tm.refine, "total": total,
                    "cg_iterations": st.iterations,
                }),
            );
        }
        report.push(serde_json::json!({"source": s, "target": t, "methods": per}));
    }
    fs::write(
        out.join("timings.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    Ok(())
}
