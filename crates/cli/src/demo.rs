//! `spatialmaps demo [--out DIR]`: the whole job on a pair the program builds itself.
//!
//! The pair is a five-limbed "creature" in a rest pose and in a bent pose, each sampled
//! independently (two rotations of the sampling sphere), with the exact correspondence known
//! through the sphere parameter (`meshio::primitives::demo_pair`). Every method is run, scored
//! against that truth, and the outputs are written as `match` would.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use meshio::SurfacePoint;

/// Arguments of `demo`.
#[derive(clap::Args)]
pub struct Args {
    /// Output folder (meshes, ground truth, one map per method, report.json, coloured PLYs).
    #[arg(long, default_value = "demo-out")]
    out: PathBuf,
    /// Icosphere subdivisions of the samplings (4 = 2562 vertices per shape).
    #[arg(long, default_value_t = 4)]
    subdivisions: u32,
    /// Also print the table as JSON on standard output.
    #[arg(long)]
    json: bool,
}

const METHODS: [(fmap::Method, &str); 5] = [
    (fmap::Method::Fm, "fm"),
    (fmap::Method::FmIcp, "fm-icp"),
    (fmap::Method::Idpc, "idpc"),
    (fmap::Method::Cpd, "cpd"),
    (fmap::Method::ZoomOut, "zoomout"),
];

/// Runs `demo`.
pub fn run(a: Args, quiet: bool) -> Result<()> {
    let t_all = Instant::now();
    std::fs::create_dir_all(&a.out)?;
    let (src, tgt, gt) = meshio::primitives::demo_pair(a.subdivisions);
    meshio::write_mesh(&src, a.out.join("source.off"))?;
    meshio::write_mesh(&tgt, a.out.join("target.off"))?;
    let topo = tgt.topology();
    meshio::gt::write_bary_map(
        a.out.join("ground_truth.bary"),
        &gt.target,
        tgt.faces(),
        |v| topo.vertex_faces(v as usize).first().copied(),
    )?;
    if !quiet {
        eprintln!(
            "demo pair: {} and {} vertices (independent samplings, exact sub-vertex ground truth)",
            src.n_vertices(),
            tgt.n_vertices()
        );
    }
    let opts = fmap::PipelineOptions::default();
    let (s, e1, d1) = fmap::PreparedShape::new(&src, &opts)?;
    let (t, e2, d2) = fmap::PreparedShape::new(&tgt, &opts)?;
    let shared = e1 + e2 + d1 + d2;
    let ev = eval::Evaluator::new(&tgt);
    let mut rows = Vec::new();
    let mut maps: Vec<(String, Vec<u32>)> = Vec::new();
    let mut zoomout: Option<(faer::Mat<f64>, Vec<u32>, f64)> = None;
    for (method, name) in METHODS {
        let t0 = Instant::now();
        let r = fmap::match_prepared(&s, &t, method, &opts);
        let secs = t0.elapsed().as_secs_f64() + shared;
        match r {
            Ok((fm, map, ..)) => {
                if method == fmap::Method::ZoomOut {
                    zoomout = Some((fm.c.clone(), map.clone(), secs));
                }
                meshio::gt::write_vertex_map(a.out.join(format!("map_{name}.txt")), &map)?;
                let pts: Vec<SurfacePoint> = map.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
                let e = eval::evaluate_pair(&ev, &src, &pts, &gt, None)?;
                rows.push(serde_json::json!({
                    "method": name,
                    "mean_error": e.direct.mean,
                    "median_error": e.direct.median,
                    "coverage": e.quality.as_ref().map(|q| q.coverage_vertices),
                    "seconds": secs,
                }));
                maps.push((name.to_string(), map));
            }
            Err(err) => rows.push(serde_json::json!({"method": name, "error": err.to_string()})),
        }
    }
    // the spatial map, from ZoomOut: sub-vertex points and its vertex map
    if let Some((c, zo_map, zo_secs)) = &zoomout {
        let t0 = Instant::now();
        let init = coupling::Initialization {
            source_basis: s.basis.vectors.as_ref(),
            target_basis: t.basis.vectors.as_ref(),
            fmap: c.as_ref(),
            point_map: zo_map,
            inverse_map: None,
            source_descriptors: s.descriptors.as_ref(),
            target_descriptors: t.descriptors.as_ref(),
        };
        match coupling::spatial_map(
            &s.mesh,
            &t.mesh,
            &init,
            &coupling::SpatialMapOptions::default(),
            None,
        ) {
            Ok(sm) => {
                let secs = zo_secs + t0.elapsed().as_secs_f64();
                let vtx: Vec<SurfacePoint> = sm
                    .vertex_map
                    .iter()
                    .map(|&v| SurfacePoint::Vertex(v))
                    .collect();
                let es = eval::evaluate_maps(&ev, &src, &[&sm.sub_vertex_map, &vtx], &gt, None)?;
                let cov = es[1].quality.as_ref().map(|q| q.coverage_vertices);
                for (label, e) in [
                    ("spatial (sub-vertex)", &es[0]),
                    ("spatial (vertex map)", &es[1]),
                ] {
                    rows.push(serde_json::json!({
                        "method": label,
                        "mean_error": e.direct.mean,
                        "median_error": e.direct.median,
                        "coverage": cov,
                        "seconds": secs,
                    }));
                }
                meshio::gt::write_vertex_map(a.out.join("map_spatial.txt"), &sm.vertex_map)?;
                meshio::gt::write_bary_map(
                    a.out.join("map_spatial.bary"),
                    &sm.sub_vertex_map,
                    tgt.faces(),
                    |v| topo.vertex_faces(v as usize).first().copied(),
                )?;
            }
            Err(err) => {
                rows.push(serde_json::json!({"method": "spatial", "error": err.to_string()}))
            }
        }
    }
    // the quantization floor: the best any vertex-to-vertex map can do on this pair
    let best: Vec<SurfacePoint> = gt
        .target
        .iter()
        .map(|p| SurfacePoint::Vertex(p.nearest_vertex(tgt.faces())))
        .collect();
    let floor = eval::Summary::new(&ev.errors(&best, &gt.target)?);
    if let Some((name, map)) = maps.iter().find(|(n, _)| n == "zoomout").or(maps.last()) {
        crate::match_cmd::export(&a.out, &src, &tgt, map)?;
        if !quiet {
            eprintln!("coloured PLYs of the {name} map: source.ply, target.ply");
        }
    }
    let report = serde_json::json!({
        "pair": "meshio::primitives::demo_pair",
        "subdivisions": a.subdivisions,
        "vertices": [src.n_vertices(), tgt.n_vertices()],
        "errors": "geodesic distance on the target / sqrt(target area), against the exact ground truth",
        "vertex_map_floor_mean": floor.mean,
        "methods": rows,
        "seconds": t_all.elapsed().as_secs_f64(),
    });
    crate::write_json(&a.out.join("report.json"), &report)?;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else if !quiet {
        println!("| method | mean error | median | coverage | seconds |");
        println!("|---|---|---|---|---|");
        for r in &rows {
            match r.get("error") {
                Some(e) => println!(
                    "| {} | failed: {e} | | | |",
                    r["method"].as_str().unwrap_or("")
                ),
                None => println!(
                    "| {} | {:.4} | {:.4} | {:.3} | {:.2} |",
                    r["method"].as_str().unwrap_or(""),
                    r["mean_error"].as_f64().unwrap_or(f64::NAN),
                    r["median_error"].as_f64().unwrap_or(f64::NAN),
                    r["coverage"].as_f64().unwrap_or(f64::NAN),
                    r["seconds"].as_f64().unwrap_or(f64::NAN)
                ),
            }
        }
        println!(
            "(best possible vertex map: mean error {:.4}); outputs in {}",
            floor.mean,
            a.out.display()
        );
    }
    Ok(())
}
