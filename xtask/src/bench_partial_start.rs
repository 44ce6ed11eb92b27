//! `cargo xtask bench-partial --dump-start FILE`: only the partial-aware initialization search
//! ([`fmap::partial_search::partial_search`]) on every pair, every candidate's
//! ground-truth-free scores next to its **true** error on the part's samples (geodesic distance
//! on the unit-area whole between a sample's image and its true point), one JSON line per pair.
//! This is what the search's weights were tuned on (offline, from the file).

use std::path::Path;

use anyhow::Result;
use meshio::SurfacePoint;
use serde::Serialize;

#[derive(Serialize)]
struct CandidateLine {
    label: String,
    scores: fmap::partial_search::PartialScores,
    total: f64,
    /// Mean true error of the sample map (unit-area whole).
    true_error: f64,
}

#[derive(Serialize)]
struct PairLine<'a> {
    part: &'a str,
    kind: &'a str,
    class: &'a str,
    winner: usize,
    full_winner: Option<usize>,
    margin: Option<f64>,
    seconds: f64,
    /// Mean true error of the winner's full-resolution vertex map.
    winner_full_error: f64,
    candidates: Vec<CandidateLine>,
}

/// Runs the search on one prepared pair and appends its line to `file`.
pub fn dump(
    file: &Path,
    names: (&str, &str, &str),
    pair: &fmap::partial::PartialPair,
    truth: &[SurfacePoint],
    opts: &pipeline::partial::PartialOptions,
) -> Result<f64> {
    let so = opts.pfm.partial_search.clone().unwrap_or_default();
    let near = crate::bench_partial::nearest_vertices(&pair.whole.mesh, truth);
    let extra = [true, false].map(|refine| fmap::partial_search::ExtraStart {
        label: if refine { "oracle" } else { "oracle-raw" }.into(),
        map: near.clone(),
        refine,
        compete: false,
    });
    let r = fmap::partial_search::partial_search_with(pair, &opts.fmap, &so, &extra)?;
    let fm = geodesics::FastMarching::new(&pair.whole.mesh);
    let src: Vec<SurfacePoint> = r.part_samples.iter().map(|&v| truth[v as usize]).collect();
    let fields = fm.par_distances(&src, None)?;
    let candidates = r
        .report
        .candidates
        .iter()
        .zip(&r.sample_maps)
        .map(|(c, m)| CandidateLine {
            label: c.label.clone(),
            scores: c.scores.clone(),
            total: c.total,
            true_error: m
                .iter()
                .enumerate()
                .map(|(i, &v)| fields[i][v as usize])
                .sum::<f64>()
                / m.len() as f64,
        })
        .collect();
    let pts: Vec<SurfacePoint> = r.map.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
    let errs = eval::Evaluator::new(&pair.whole.mesh).errors(&pts, truth)?;
    let winner_full_error = errs.iter().sum::<f64>() / errs.len() as f64;
    let line = PairLine {
        part: names.0,
        kind: names.1,
        class: names.2,
        winner: r.report.winner,
        full_winner: r.report.full_winner,
        margin: r.report.margin,
        seconds: r.report.seconds,
        winner_full_error,
        candidates,
    };
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(file)?;
    writeln!(f, "{}", serde_json::to_string(&line)?)?;
    Ok(winner_full_error)
}
