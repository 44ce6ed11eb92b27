//! Accuracy of fast marching against exact polyhedral geodesics (MMP, gdist) written by
//! `../shared/peer/exact_geodesics.py`.
//!
//! ```text
//! PY=$(../shared/peer/setup.sh)
//! $PY ../shared/peer/exact_geodesics.py ../shared/data/TOSCA_r/off/cat0.off --random 20 --seed 0 --out /tmp/cat0.txt
//! cargo run --release -p spatialmaps-geodesics --example accuracy_vs_exact -- \
//!     ../shared/data/TOSCA_r/off/cat0.off /tmp/cat0.txt [--plane-wave] [--no-unfold] [--no-reopen] [--split-only] [--show-worst]
//! ```
//!
//! For every source column of the exact file, marches from the same vertex and compares at every
//! other vertex: relative error |d_fmm − d_exact| / d_exact (pooled over all sources and
//! vertices: mean, median, 99th percentile, max) and the mean absolute error / √area.
//! Prints one line per source and a final `summary` line.

use std::path::Path;
use std::time::Instant;

use geodesics::{FastMarching, FmmOptions, UpdateRule};
use meshio::SurfacePoint;

/// Sources (header `# sources ...`) and the n × k matrix of exact distances (row per vertex).
fn read_exact(path: &Path) -> Result<(Vec<u32>, Vec<Vec<f64>>), String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut sources = Vec::new();
    let mut rows = Vec::new();
    for line in text.lines() {
        if let Some(h) = line.strip_prefix("# sources") {
            sources = h
                .split_whitespace()
                .map(|s| s.parse().map_err(|_| format!("bad source id {s}")))
                .collect::<Result<_, _>>()?;
        } else if !line.trim().is_empty() && !line.starts_with('#') {
            let row: Vec<f64> = line
                .split_whitespace()
                .map(|s| s.parse().map_err(|_| format!("bad number {s}")))
                .collect::<Result<_, _>>()?;
            rows.push(row);
        }
    }
    Ok((sources, rows))
}

fn percentile(sorted: &[f64], p: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let k = ((p * sorted.len() as f64).ceil() as usize).clamp(1, sorted.len()) - 1;
    sorted[k]
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let pos: Vec<&String> = args.iter().filter(|a| !a.starts_with("--")).collect();
    if pos.len() != 2 {
        return Err("usage: accuracy_vs_exact MESH.off EXACT.txt [--plane-wave] [--no-unfold] [--no-reopen] [--split-only] [--show-worst]".into());
    }
    let has = |f: &str| args.iter().any(|a| a == f);
    let options = FmmOptions {
        update: if has("--plane-wave") {
            UpdateRule::PlaneWave
        } else {
            UpdateRule::PointSource
        },
        unfold_obtuse: !has("--no-unfold"),
        reopen: !has("--no-reopen"),
        keep_obtuse: !has("--split-only"),
        ..FmmOptions::default()
    };
    let mesh = meshio::read_mesh(pos[0]).map_err(|e| e.to_string())?;
    let (sources, rows) = read_exact(Path::new(pos[1]))?;
    if rows.len() != mesh.n_vertices() || sources.is_empty() {
        return Err(format!(
            "{} rows / {} sources for a mesh of {} vertices",
            rows.len(),
            sources.len(),
            mesh.n_vertices()
        ));
    }
    let sqrt_area = mesh.total_area().sqrt();
    let t0 = Instant::now();
    let fm = FastMarching::with_options(&mesh, options.clone());
    let build = t0.elapsed().as_secs_f64();
    let (obtuse, unfolded) = fm.obtuse_stats();
    println!(
        "mesh {} ({} vertices, {} faces), options {:?}, obtuse corners {obtuse} (unfolded {unfolded}), solver built in {:.1} ms",
        pos[0],
        mesh.n_vertices(),
        mesh.n_faces(),
        options,
        build * 1e3
    );
    let mut ws = fm.workspace();
    let mut all_rel = Vec::new();
    let mut abs_sum = 0.0;
    let mut march_time = 0.0;
    let mut reopened = 0usize;
    for (k, &s) in sources.iter().enumerate() {
        let t = Instant::now();
        fm.march(&mut ws, &[SurfacePoint::Vertex(s)], None)
            .map_err(|e| e.to_string())?;
        march_time += t.elapsed().as_secs_f64();
        reopened += ws.reopened();
        let mut rel = Vec::with_capacity(mesh.n_vertices());
        for v in 0..mesh.n_vertices() {
            let exact = rows[v][k];
            if v as u32 == s || !exact.is_finite() || exact <= 0.0 {
                continue;
            }
            let d = ws.distance(v as u32);
            if has("--show-worst") && (d - exact).abs() > 0.1 * exact {
                println!(
                    "  source {s} vertex {v}: fmm {d:.6} exact {exact:.6} (mean edge {:.4})",
                    mesh.mean_edge_length()
                );
            }
            rel.push((d - exact).abs() / exact);
            abs_sum += (d - exact).abs() / sqrt_area;
        }
        let mean = rel.iter().sum::<f64>() / rel.len() as f64;
        let mut sorted = rel.clone();
        sorted.sort_by(f64::total_cmp);
        println!(
            "source {s:>6}: mean rel {:.4} %  p99 {:.4} %  max {:.4} %",
            100.0 * mean,
            100.0 * percentile(&sorted, 0.99),
            100.0 * sorted.last().copied().unwrap_or(f64::NAN)
        );
        all_rel.extend(rel);
    }
    let n = all_rel.len();
    let mean = all_rel.iter().sum::<f64>() / n as f64;
    all_rel.sort_by(f64::total_cmp);
    println!(
        "summary: {} sources, {n} pairs: mean rel {:.4} %  median {:.4} %  p99 {:.4} %  max {:.4} %  mean abs/sqrt(area) {:.3e}  march {:.2} ms/source, {:.1} reopenings/source",
        sources.len(),
        100.0 * mean,
        100.0 * percentile(&all_rel, 0.5),
        100.0 * percentile(&all_rel, 0.99),
        100.0 * all_rel[n - 1],
        abs_sum / n as f64,
        1e3 * march_time / sources.len() as f64,
        reopened as f64 / sources.len() as f64
    );
    Ok(())
}
