//! Accuracy against exact polyhedral geodesics (MMP, gdist), run only when precomputed exact
//! distances are given:
//!
//! ```text
//! PY=$(../shared/peer/setup.sh)
//! $PY ../shared/peer/exact_geodesics.py ../shared/data/TOSCA_r/off/cat0.off --random 20 --seed 0 --out /tmp/cat0.txt
//! GEODESICS_EXACT=../shared/data/TOSCA_r/off/cat0.off:/tmp/cat0.txt cargo test -p spatialmaps-geodesics --test exact -- --nocapture
//! ```
//!
//! (several `mesh:exact` pairs may be separated by commas; relative paths are taken from the
//! directory `cargo test` runs in, i.e. `crates/geodesics`, unless they exist from the current
//! directory). Asserts the acceptance thresholds: mean relative error ≤ 1 %, 99th percentile ≤ 3 %.

use std::path::{Path, PathBuf};

use geodesics::FastMarching;
use meshio::SurfacePoint;

fn resolve(p: &str) -> PathBuf {
    let direct = PathBuf::from(p);
    if direct.exists() {
        return direct;
    }
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(p)
}

#[test]
fn fast_marching_matches_exact_polyhedral_geodesics() {
    let Ok(spec) = std::env::var("GEODESICS_EXACT") else {
        eprintln!("skipping: set GEODESICS_EXACT=MESH.off:EXACT.txt[,...] (see tests/exact.rs)");
        return;
    };
    for pair in spec.split(',').filter(|s| !s.is_empty()) {
        let (mesh_path, exact_path) = pair.split_once(':').expect("MESH.off:EXACT.txt");
        let mesh = meshio::read_mesh(resolve(mesh_path)).expect("mesh");
        let text = std::fs::read_to_string(resolve(exact_path)).expect("exact distances");
        let mut sources: Vec<u32> = Vec::new();
        let mut rows: Vec<Vec<f64>> = Vec::new();
        for line in text.lines() {
            if let Some(h) = line.strip_prefix("# sources") {
                sources = h.split_whitespace().map(|s| s.parse().unwrap()).collect();
            } else if !line.trim().is_empty() && !line.starts_with('#') {
                rows.push(
                    line.split_whitespace()
                        .map(|s| s.parse().unwrap())
                        .collect(),
                );
            }
        }
        assert_eq!(rows.len(), mesh.n_vertices());
        let fm = FastMarching::new(&mesh);
        let srcs: Vec<SurfacePoint> = sources.iter().map(|&s| SurfacePoint::Vertex(s)).collect();
        let fields = fm.par_distances(&srcs, None).unwrap();
        let mut rel = Vec::new();
        for (k, field) in fields.iter().enumerate() {
            for v in 0..mesh.n_vertices() {
                let e = rows[v][k];
                if v as u32 != sources[k] && e.is_finite() && e > 0.0 {
                    rel.push((field[v] - e).abs() / e);
                }
            }
        }
        let mean = rel.iter().sum::<f64>() / rel.len() as f64;
        rel.sort_by(f64::total_cmp);
        let p99 = rel[((0.99 * rel.len() as f64).ceil() as usize).clamp(1, rel.len()) - 1];
        eprintln!(
            "{mesh_path}: {} sources, mean rel {:.4} %, p99 {:.4} %",
            sources.len(),
            100.0 * mean,
            100.0 * p99
        );
        assert!(mean <= 0.01, "{mesh_path}: mean relative error {mean}");
        assert!(p99 <= 0.03, "{mesh_path}: 99th percentile {p99}");
    }
}
