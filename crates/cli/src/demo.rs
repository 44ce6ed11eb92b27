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

/// The spectral methods with their labels (file names and table rows); the spatial map is run
/// after them, from ZoomOut.
const METHODS: [(pipeline::Method, &str); 5] = [
    (pipeline::Method::Fm, "fm"),
    (pipeline::Method::FmIcp, "fm-icp"),
    (pipeline::Method::Idpc, "idpc"),
    (pipeline::Method::Cpd, "cpd"),
    (pipeline::Method::ZoomOut, "zoomout"),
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
    let opts = pipeline::Options::default();
    let mut methods: Vec<pipeline::Method> = METHODS.iter().map(|m| m.0).collect();
    methods.push(pipeline::Method::Spatial);
    // as `match`: the spatial map's ZoomOut start is continued, which needs more eigenpairs
    let prep = opts.for_methods(&methods, src.n_vertices().min(tgt.n_vertices()));
    let pair = pipeline::PreparedPair::new(&src, &tgt, &prep.fmap)?;
    let shared = pair.eigen_seconds + pair.descriptor_seconds;
    let ev = eval::Evaluator::new(&tgt);
    let mut rows = Vec::new();
    let mut maps: Vec<(String, Vec<u32>)> = Vec::new();
    // one solve for idpc, fm-icp and cpd; one ZoomOut for zoomout and the spatial map
    let runs = pipeline::run_methods(&pair.source, &pair.target, &methods, &opts);
    for ((_, name), (_, r)) in METHODS.iter().zip(&runs) {
        match r {
            Ok(run) => {
                let map = &run.vertex_map;
                meshio::gt::write_vertex_map(a.out.join(format!("map_{name}.txt")), map)?;
                let e = eval::evaluate_pair(&ev, &src, &run.points, &gt, None)?;
                rows.push(serde_json::json!({
                    "method": name,
                    "mean_error": e.direct.mean,
                    "median_error": e.direct.median,
                    "coverage": e.quality.as_ref().map(|q| q.coverage_vertices),
                    "seconds": run.seconds() + shared,
                }));
                maps.push((name.to_string(), map.clone()));
            }
            Err(err) => rows.push(serde_json::json!({"method": name, "error": err.to_string()})),
        }
    }
    // the spatial map, from ZoomOut (when ZoomOut succeeded): sub-vertex points and its vertex map
    let zoomout_ok = runs
        .iter()
        .any(|(m, r)| *m == pipeline::Method::ZoomOut && r.is_ok());
    let spatial = runs.iter().find(|(m, _)| *m == pipeline::Method::Spatial);
    if let (true, Some((_, r))) = (zoomout_ok, spatial) {
        match r {
            Ok(run) => {
                let sm = run
                    .spatial
                    .as_ref()
                    .expect("a spatial run has its spatial map");
                let secs = run.seconds() + shared;
                let vtx: Vec<SurfacePoint> = sm
                    .vertex_map
                    .iter()
                    .map(|&v| SurfacePoint::Vertex(v))
                    .collect();
                let one_to_one: Vec<SurfacePoint> = sm
                    .matched_vertex_map
                    .iter()
                    .map(|&v| SurfacePoint::Vertex(v))
                    .collect();
                let es = eval::evaluate_maps(
                    &ev,
                    &src,
                    &[&sm.sub_vertex_map, &vtx, &one_to_one],
                    &gt,
                    None,
                )?;
                let cov =
                    |e: &eval::PairEvaluation| e.quality.as_ref().map(|q| q.coverage_vertices);
                for (label, e, c) in [
                    ("spatial (sub-vertex)", &es[0], cov(&es[1])),
                    ("spatial (vertex map)", &es[1], cov(&es[1])),
                    ("spatial (one-to-one)", &es[2], cov(&es[2])),
                ] {
                    rows.push(serde_json::json!({
                        "method": label,
                        "mean_error": e.direct.mean,
                        "median_error": e.direct.median,
                        "coverage": c,
                        "seconds": secs,
                    }));
                }
                meshio::gt::write_vertex_map(
                    a.out.join("map_spatial_one_to_one.txt"),
                    &sm.matched_vertex_map,
                )?;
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
    let best_vertices: Vec<u32> = gt
        .target
        .iter()
        .map(|p| p.nearest_vertex(tgt.faces()))
        .collect();
    let best: Vec<SurfacePoint> = best_vertices
        .iter()
        .map(|&v| SurfacePoint::Vertex(v))
        .collect();
    let floor = eval::Summary::new(&ev.errors(&best, &gt.target)?);
    // ... and its coverage: even the exact map, rounded to vertices, misses target vertices
    let floor_coverage = eval::vertex_coverage(&best_vertices, tgt.n_vertices());
    if let Some((name, map)) = maps.iter().find(|(n, _)| n == "zoomout").or(maps.last()) {
        for (path, bytes) in crate::match_cmd::export(&a.out, &src, &tgt, map)? {
            meshio::write_atomic(&path, &bytes)?;
        }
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
        "rounded_truth_coverage": floor_coverage,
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
            "(best possible vertex map, the exact map rounded to vertices: mean error {:.4}, \
             coverage {:.3}); outputs in {}",
            floor.mean,
            floor_coverage,
            a.out.display()
        );
    }
    Ok(())
}
