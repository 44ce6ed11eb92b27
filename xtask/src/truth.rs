//! `cargo xtask truth-coverage`: how much of the target the **exact** correspondence covers
//! once rounded to vertices, on the TOSCA_r test pairs.
//!
//! A vertex map's coverage (the share of target vertices that are the image of some source
//! vertex) is limited on two independently meshed shapes even for a perfect map: rounding a
//! bijection to the nearest target vertex leaves vertices whose Voronoi cell no source vertex
//! lands in. TOSCA_r ships its ground truth only on 5000 class samples, so a dense truth is
//! built through the full-resolution TOSCA meshes, which share the TOSCA_r coordinate frame
//! (checked by `cargo xtask resample`, 0.0001–0.0015 √area apart) and, within a class, their
//! vertex ids and face lists: a TOSCA_r vertex of A → its closest point on full-resolution A
//! (face + barycentric weights) → the same face and weights on full-resolution B → the nearest
//! TOSCA_r vertex of B. The share of B's vertices hit is the coverage of the rounded truth.
//! (For the resampled TOSCA / SCAPE sets the same figure is computed exactly by `resample`, in
//! its manifest, as `rounded_truth_coverage`.)

use std::path::PathBuf;

use anyhow::{Context, Result};
use kiddo::SquaredEuclidean;
use meshio::{SurfaceLocator, TriMesh};

/// Options of `cargo xtask truth-coverage`.
#[derive(clap::Args)]
pub struct Args {
    /// Data folder with `TOSCA/` and `TOSCA_r/` (default `../shared/data`).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Where to write the per-pair figures as JSON (default `results/truth_coverage.json`).
    #[arg(long)]
    out: Option<PathBuf>,
}

fn class_of(name: &str) -> &str {
    name.trim_end_matches(|c: char| c.is_ascii_digit())
}

/// Coverage of the dense truth rounded to target vertices, for one TOSCA_r pair.
fn pair_coverage(a_r: &TriMesh, b_r: &TriMesh, a_hi: &TriMesh, b_hi: &TriMesh) -> Result<f64> {
    let locator = SurfaceLocator::new(a_hi);
    let tree = kiddo::ImmutableKdTree::<f64, 3>::new_from_slice(b_r.positions())
        .context("k-d tree over the target vertices")?;
    let mut images = Vec::with_capacity(a_r.n_vertices());
    for &x in a_r.positions() {
        let (p, _) = locator
            .closest(x)
            .context("closest point on the full-resolution source")?;
        let y = meshio::gt::same_id_position(&p, a_hi.faces(), b_hi.positions())?;
        let nn = tree
            .query(&y)
            .nearest_one::<SquaredEuclidean<f64>>()
            .execute();
        images.push(nn.item as u32);
    }
    Ok(eval::vertex_coverage(&images, b_r.n_vertices()))
}

/// Runs the task: prints one line per pair and the mean, writes the JSON.
pub fn run(a: Args) -> Result<()> {
    let data = a.data.unwrap_or_else(crate::default_data);
    crate::require_data(&data, "TOSCA_r")?;
    crate::require_data(&data, "TOSCA")?;
    let out = a
        .out
        .unwrap_or_else(|| PathBuf::from("results/truth_coverage.json"));
    let pairs_file = data.join("TOSCA_r/test_pairs.txt");
    let text = std::fs::read_to_string(&pairs_file)
        .with_context(|| format!("reading {}", pairs_file.display()))?;
    let mut rows = Vec::new();
    for line in text.lines().filter(|l| !l.trim().is_empty()) {
        let mut it = line.split_whitespace();
        let (Some(s), Some(t)) = (it.next(), it.next()) else {
            continue;
        };
        let (cs, ct) = (class_of(s), class_of(t));
        let hi = |c: &str, n: &str| data.join(format!("TOSCA/{c}/{n}.off"));
        if cs != ct || !hi(cs, s).exists() || !hi(ct, t).exists() {
            eprintln!("{s}-{t}: no full-resolution copy of both shapes, skipped");
            continue;
        }
        let read = |p: PathBuf| meshio::read_mesh(&p).with_context(|| format!("{}", p.display()));
        let a_r = read(data.join(format!("TOSCA_r/off/{s}.off")))?;
        let b_r = read(data.join(format!("TOSCA_r/off/{t}.off")))?;
        let a_hi = read(hi(cs, s))?;
        let b_hi = read(hi(ct, t))?;
        let cov = pair_coverage(&a_r, &b_r, &a_hi, &b_hi)?;
        println!("{s}-{t}\t{cov:.3}");
        rows.push(serde_json::json!({"source": s, "target": t, "rounded_truth_coverage": cov}));
    }
    let covs: Vec<f64> = rows
        .iter()
        .filter_map(|r| r["rounded_truth_coverage"].as_f64())
        .collect();
    let mean = covs.iter().sum::<f64>() / covs.len().max(1) as f64;
    let min = covs.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = covs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    println!(
        "TOSCA_r: {} pairs, coverage of the rounded ground truth: mean {mean:.3}, min {min:.3}, max {max:.3}",
        covs.len()
    );
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir)?;
    }
    let json = serde_json::json!({
        "what": "coverage of the dense TOSCA_r ground truth (through full-resolution TOSCA) rounded to the nearest target vertex",
        "pairs": rows,
        "mean": mean, "min": min, "max": max,
    });
    meshio::write_atomic(&out, serde_json::to_string_pretty(&json)?.as_bytes())?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The identity between two copies of one mesh covers every vertex.
    #[test]
    fn identity_truth_covers_everything() {
        let m = meshio::primitives::icosphere(2);
        let cov = pair_coverage(&m, &m, &m, &m).unwrap();
        assert_eq!(cov, 1.0);
    }

    /// A target twice as fine as the source can be at most half covered by any vertex map.
    #[test]
    fn finer_target_is_covered_at_most_by_the_source_count() {
        let coarse = meshio::primitives::icosphere(2);
        let fine = meshio::primitives::icosphere(3);
        let cov = pair_coverage(&coarse, &fine, &fine, &fine).unwrap();
        let bound = coarse.n_vertices() as f64 / fine.n_vertices() as f64;
        assert!(
            cov <= bound + 1e-12 && cov > 0.5 * bound,
            "{cov} vs {bound}"
        );
    }

    #[test]
    fn class_names_drop_pose_numbers() {
        assert_eq!(class_of("michael12"), "michael");
        assert_eq!(class_of("cat0"), "cat");
    }
}
