//! Diagnostics of the robust initialization on a dataset's test pairs (development tool):
//! every candidate's scores and its error against the ground truth (Euclidean, on the
//! area-normalized target), one JSON line per pair.
//!
//! ```text
//! cargo run --release -p fmap --example search_diag -- DATASET_DIR OUT.jsonl [FIRST] [COUNT]
//! ```
//! `DATASET_DIR` holds `test_pairs.txt`, `off/<name>.off` and `corres/<name>.vts`.
//! `SEARCH_OPTIONS` may hold a JSON `fmap::search::SearchOptions`.

use std::fs;
use std::io::Write;
use std::path::PathBuf;

use anyhow::{Context, bail};
use fmap::search::{SearchOptions, score_vertex_map, search};
use fmap::{PipelineOptions, PreparedShape, point_map, zoomout};
use meshio::vec3::dist;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 3 {
        bail!("usage: search_diag DATASET_DIR OUT.jsonl [FIRST] [COUNT]");
    }
    let dir = PathBuf::from(&args[1]);
    let first: usize = args.get(3).map(|s| s.parse()).transpose()?.unwrap_or(0);
    let count: usize = args
        .get(4)
        .map(|s| s.parse())
        .transpose()?
        .unwrap_or(usize::MAX);
    let mut out = fs::File::create(&args[2])?;
    let sopts: SearchOptions = match std::env::var("SEARCH_OPTIONS") {
        Ok(s) => serde_json::from_str(&s)?,
        Err(_) => SearchOptions::default(),
    };
    let opts = PipelineOptions::default();
    let pairs = fs::read_to_string(dir.join("test_pairs.txt"))?;
    for line in pairs
        .lines()
        .filter(|l| !l.trim().is_empty())
        .skip(first)
        .take(count)
    {
        let mut it = line.split_whitespace();
        let (s, t) = (it.next().context("pair")?, it.next().context("pair")?);
        let ms = meshio::read_mesh(dir.join("off").join(format!("{s}.off")))?;
        let mt = meshio::read_mesh(dir.join("off").join(format!("{t}.off")))?;
        let va =
            meshio::gt::read_vts(dir.join("corres").join(format!("{s}.vts")), ms.n_vertices())?;
        let vb =
            meshio::gt::read_vts(dir.join("corres").join(format!("{t}.vts")), mt.n_vertices())?;
        let sym_path = dir.join("corres").join(format!("{t}.sym.vts"));
        let vbs = if sym_path.exists() {
            meshio::gt::read_vts(&sym_path, mt.n_vertices())?
        } else {
            vb.clone()
        };
        let (ps, _, _) = PreparedShape::new(&ms, &opts)?;
        let (pt, _, _) = PreparedShape::new(&mt, &opts)?;
        let err = |map: &[u32]| -> f64 {
            let p = pt.mesh.positions();
            va.iter()
                .zip(&vb)
                .map(|(&a, &b)| dist(p[map[a as usize] as usize], p[b as usize]))
                .sum::<f64>()
                / va.len() as f64
        };
        let err_sym = |map: &[u32]| -> f64 {
            let p = pt.mesh.positions();
            va.iter()
                .zip(&vbs)
                .map(|(&a, &b)| dist(p[map[a as usize] as usize], p[b as usize]))
                .sum::<f64>()
                / va.len() as f64
        };
        let r = search(&ps, &pt, &opts.fm_full, opts.k_zoomout_start, &sopts)?;
        let mut cands = Vec::new();
        let mut cand_maps: Vec<Vec<u32>> = Vec::new();
        // CAND_ERR=0: the candidates' errors are skipped (NaN), except the winner's (each
        // costs a full-resolution point map)
        let cand_err = std::env::var("CAND_ERR").as_deref() != Ok("0");
        for (i, (c, fm)) in r
            .report
            .candidates
            .iter()
            .zip(&r.candidate_maps)
            .enumerate()
        {
            let fwd = r.report.reverse.as_ref().map(|v| v.forward_winner);
            if !cand_err && i != r.report.winner && Some(i) != fwd {
                cands.push(serde_json::json!({
                    "label": c.label, "scores": c.scores, "total": c.total, "err": f64::NAN, "err_sym": f64::NAN, "finalist": c.finalist,
                }));
                continue;
            }
            let map = point_map(fm, &ps.basis, &pt.basis, opts.rule)?;
            if let Ok(d) = std::env::var("DUMP_DIR") {
                let p = PathBuf::from(d).join(format!("{s}__{t}__{}.txt", c.label));
                meshio::gt::write_vertex_map(p, &map)?;
            }
            cands.push(serde_json::json!({
                "label": c.label, "scores": c.scores, "total": c.total, "err": err(&map), "err_sym": err_sym(&map), "finalist": c.finalist,
            }));
            cand_maps.push(map);
        }
        // PAIRWISE=1 (with the candidates' errors): the mean distance on the area-normalized
        // target between every two candidates' vertex maps
        let pairwise: Vec<Vec<f64>> = if cand_err && std::env::var("PAIRWISE").as_deref() == Ok("1")
        {
            let p = pt.mesh.positions();
            (0..cand_maps.len())
                .map(|i| {
                    (0..cand_maps.len())
                        .map(|j| {
                            let d: f64 = cand_maps[i]
                                .iter()
                                .zip(&cand_maps[j])
                                .map(|(&a, &b)| dist(p[a as usize], p[b as usize]))
                                .sum();
                            (d / cand_maps[i].len() as f64 * 1e4).round() / 1e4
                        })
                        .collect()
                })
                .collect()
        } else {
            Vec::new()
        };
        let (_, zmap) = zoomout(&r.fmap, &ps.basis, &pt.basis, &opts.zoomout)?;
        // the forward winner's final error when the reverse search chose another candidate
        let final_err_forward = match &r.report.reverse {
            Some(v) if v.forward_winner != r.report.winner => {
                let (_, m) = zoomout(
                    &r.candidate_maps[v.forward_winner],
                    &ps.basis,
                    &pt.basis,
                    &opts.zoomout,
                )?;
                err(&m)
            }
            _ => err(&zmap),
        };
        // the ground truth as a vertex map (each source vertex takes the truth of the nearest
        // ground-truth sample), scored like a candidate
        let sp = ps.mesh.positions();
        let truth: Vec<u32> = (0..ps.mesh.n_vertices())
            .map(|v| {
                let k = (0..va.len())
                    .min_by(|&x, &y| {
                        dist(sp[va[x] as usize], sp[v]).total_cmp(&dist(sp[va[y] as usize], sp[v]))
                    })
                    .expect("samples");
                vb[k]
            })
            .collect();
        let truth_scores = score_vertex_map(&ps, &pt, &truth, &sopts)?;
        // finalists: the best distinct candidates by a cheap score, each through the full ZoomOut
        let cheap = |c: &fmap::search::Candidate| {
            c.scores.distortion + c.scores.orientation + 3.0 * c.scores.laplacian
        };
        // the winner first, then the others by the search's total
        let mut order: Vec<usize> = (0..r.report.candidates.len()).collect();
        order.sort_by(|&a, &b| {
            r.report.candidates[a]
                .total
                .total_cmp(&r.report.candidates[b].total)
        });
        let n_final: usize = std::env::var("N_FINALISTS")
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(4);
        let oracle = (0..cands.len())
            .filter(|_| cand_err)
            .min_by(|&a, &b| {
                cands[a]["err"]
                    .as_f64()
                    .unwrap()
                    .total_cmp(&cands[b]["err"].as_f64().unwrap())
            })
            .unwrap_or(r.report.winner);
        let mut picked: Vec<usize> = Vec::new();
        let mut picked_maps: Vec<Vec<u32>> = Vec::new();
        for &i in order.iter().chain(std::iter::once(&oracle)) {
            if picked.len() >= n_final && i != oracle {
                continue;
            }
            let m = point_map(&r.candidate_maps[i], &ps.basis, &pt.basis, opts.rule)?;
            let same = picked_maps.iter().any(|q| {
                let p = pt.mesh.positions();
                let d: f64 = q
                    .iter()
                    .zip(&m)
                    .map(|(&a, &b)| dist(p[a as usize], p[b as usize]))
                    .sum();
                d / (m.len() as f64) < 0.05
            });
            if !same {
                picked.push(i);
                picked_maps.push(m);
            }
        }
        let mut finalists = Vec::new();
        if std::env::var("FINALISTS").as_deref() == Ok("0") {
            picked.clear();
        }
        for &i in &picked {
            let (fm, m) = zoomout(&r.candidate_maps[i], &ps.basis, &pt.basis, &opts.zoomout)?;
            let sc = score_vertex_map(&ps, &pt, &m, &sopts)?;
            let (lap, orth) = fmap::search::spectral_scores(
                fm.c.as_ref(),
                &ps.basis.eigenvalues,
                &pt.basis.eigenvalues,
            );
            let (lap40, _) = fmap::search::spectral_scores(
                fm.c.as_ref().submatrix(0, 0, 40, 40),
                &ps.basis.eigenvalues,
                &pt.basis.eigenvalues,
            );
            // descriptor mismatch over all vertices
            let (ds, dt) = (&ps.descriptors, &pt.descriptors);
            let q = ds.ncols();
            let fm_err: f64 = (0..m.len())
                .map(|v| {
                    (0..q)
                        .map(|c| (ds[(v, c)] - dt[(m[v] as usize, c)]).powi(2))
                        .sum::<f64>()
                })
                .sum::<f64>()
                / m.len() as f64;
            finalists.push(serde_json::json!({
                "candidate": i, "label": r.report.candidates[i].label, "cheap": cheap(&r.report.candidates[i]),
                "scores": sc, "lap100": lap, "orth100": orth, "lap40": lap40, "descr_full": fm_err,
                "err": err(&m), "err_sym": err_sym(&m),
            }));
        }
        let line = serde_json::json!({
            "finalists": finalists,
            "source": s, "target": t, "winner": r.report.winner, "margin": r.report.margin,
            "search_seconds": r.report.seconds, "part_seconds": r.report.part_seconds, "reused_runs": r.report.reused_runs, "final_err": err(&zmap), "candidates": cands,
            "truth": {"label": "truth", "scores": truth_scores, "err": err(&truth)}, "pairwise": pairwise,
            "reverse": r.report.reverse, "final_err_forward": final_err_forward,
        });
        writeln!(out, "{line}")?;
        eprintln!(
            "{s}->{t}: winner {} err {:.4} search {:.2}s",
            r.report.candidates[r.report.winner].label,
            err(&zmap),
            r.report.seconds
        );
    }
    Ok(())
}
