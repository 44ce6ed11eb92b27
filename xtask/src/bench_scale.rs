//! `cargo xtask bench-scale`: time and peak heap of every stage of the default pipeline (the
//! spatial map from ZoomOut) at growing vertex counts, with the errors, to show the growth.
//!
//! Sizes (all from the shared data, one pair each, same-class shapes):
//! * `5k`: TOSCA_r `david0 → david10` (≈5k, template truth from the `.vts` files);
//! * `12k`: SCAPE `mesh000 → mesh002` (12.5k, same-id truth);
//! * `50k`: TOSCA `david0 → david10` (52,565, same-id truth; very non-uniform meshes);
//! * `200k`: the `50k` pair subdivided at edge midpoints ([`meshio::TriMesh::subdivided_midpoint`],
//!   210k vertices; same face lists, so the new vertices correspond exactly: same-id truth).
//!
//! Peak memory is the largest live heap (the xtask's counting allocator) during each stage,
//! stage inputs included. Errors are normalized geodesic errors (÷ √area) on at most 5000
//! source points (every `n / 5000`-th vertex for same-id truth). `--baseline` also runs the
//! exact ZoomOut (all-against-all point maps, what every size used before the sub-sampled one)
//! on the pairs of at most 60k vertices, in the same run, for the ratio.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result, bail};
use meshio::{SurfacePoint, TriMesh};
use serde::Serialize;

use crate::alloc;

/// Arguments of `bench-scale`.
#[derive(clap::Args)]
pub struct Args {
    /// Data folder (default ../shared/data).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Sizes to run (comma-separated): 5k, 12k, 50k, 200k.
    #[arg(long, value_delimiter = ',', default_values_t = ["5k".to_string(), "12k".into(), "50k".into(), "200k".into()])]
    sizes: Vec<String>,
    /// Threads (rayon pool size; default 1).
    #[arg(long, default_value_t = 1)]
    threads: usize,
    /// Also run the exact (all-against-all) ZoomOut on pairs of at most 60k vertices.
    #[arg(long)]
    baseline: bool,
    /// Output folder (default results/bench_scale): results.json and summary.md.
    #[arg(long, default_value = "results/bench_scale")]
    out: PathBuf,
}

/// One measured stage.
#[derive(Serialize, Clone)]
struct Stage {
    name: String,
    seconds: f64,
    peak_mib: f64,
}

/// One size.
#[derive(Serialize)]
struct Row {
    size: String,
    n_source: usize,
    n_target: usize,
    stages: Vec<Stage>,
    total_seconds: f64,
    peak_mib: f64,
    zoomout_sampled: bool,
    zoomout_error: f64,
    spatial_vertex_error: f64,
    spatial_sub_vertex_error: f64,
    capped_balls: [usize; 2],
    support_nnz: usize,
    baseline_zoomout_seconds: Option<f64>,
    baseline_zoomout_error: Option<f64>,
}

fn mib(b: usize) -> f64 {
    b as f64 / (1u64 << 20) as f64
}

/// Runs `f`, returning its value, seconds and the peak heap during it.
fn measured<T>(name: &str, f: impl FnOnce() -> Result<T>) -> Result<(T, Stage)> {
    alloc::reset_peak();
    let t = Instant::now();
    let v = f()?;
    Ok((
        v,
        Stage {
            name: name.into(),
            seconds: t.elapsed().as_secs_f64(),
            peak_mib: mib(alloc::peak()),
        },
    ))
}

/// A pair and its evaluation points (source point k ↔ target point k).
struct Pair {
    src: TriMesh,
    tgt: TriMesh,
    eval_src: Vec<u32>,
    eval_tgt: Vec<u32>,
}

fn same_id(src: TriMesh, tgt: TriMesh) -> Result<Pair> {
    if src.n_vertices() != tgt.n_vertices() {
        bail!("same-id truth needs equal vertex counts");
    }
    let n = src.n_vertices();
    let stride = n.div_ceil(5000).max(1);
    let ids: Vec<u32> = (0..n as u32).step_by(stride).collect();
    Ok(Pair {
        src,
        tgt,
        eval_src: ids.clone(),
        eval_tgt: ids,
    })
}

fn load(size: &str, data: &std::path::Path) -> Result<Pair> {
    let read = |rel: &str| {
        meshio::read_mesh(data.join(rel)).with_context(|| data.join(rel).display().to_string())
    };
    match size {
        "5k" => {
            let src = read("TOSCA_r/off/david0.off")?;
            let tgt = read("TOSCA_r/off/david10.off")?;
            let a = meshio::gt::read_vts(data.join("TOSCA_r/corres/david0.vts"), src.n_vertices())?;
            let b =
                meshio::gt::read_vts(data.join("TOSCA_r/corres/david10.vts"), tgt.n_vertices())?;
            Ok(Pair {
                src,
                tgt,
                eval_src: a,
                eval_tgt: b,
            })
        }
        "12k" => same_id(
            read("SCAPE/off/mesh000.off")?,
            read("SCAPE/off/mesh002.off")?,
        ),
        "50k" => same_id(
            read("TOSCA/david/david0.off")?,
            read("TOSCA/david/david10.off")?,
        ),
        "200k" => same_id(
            read("TOSCA/david/david0.off")?.subdivided_midpoint()?,
            read("TOSCA/david/david10.off")?.subdivided_midpoint()?,
        ),
        other => bail!("unknown size `{other}` (5k, 12k, 50k, 200k)"),
    }
}

/// Mean normalized geodesic error of `points` (one per source vertex) on the evaluation pairs.
fn mean_error(p: &Pair, points: &[SurfacePoint]) -> Result<f64> {
    let ev = eval::Evaluator::new(&p.tgt);
    let pred: Vec<SurfacePoint> = p.eval_src.iter().map(|&v| points[v as usize]).collect();
    let truth: Vec<SurfacePoint> = p
        .eval_tgt
        .iter()
        .map(|&v| SurfacePoint::Vertex(v))
        .collect();
    let e = ev.errors(&pred, &truth)?;
    Ok(e.iter().sum::<f64>() / e.len().max(1) as f64)
}

fn vertices(map: &[u32]) -> Vec<SurfacePoint> {
    map.iter().map(|&v| SurfacePoint::Vertex(v)).collect()
}

fn run_size(size: &str, data: &std::path::Path, baseline: bool) -> Result<Row> {
    let (p, load_stage) = measured("load", || load(size, data))?;
    let opts = pipeline::Options::default();
    // the default `match`: the spatial map, whose ZoomOut start is continued to
    // `spatial_zoomout_k` (so the pair gets that many eigenpairs)
    let prep_opts = opts.for_methods(
        &[pipeline::Method::Spatial],
        p.src.n_vertices().min(p.tgt.n_vertices()),
    );
    let (pair, prep) = measured("eigenbases + descriptors", || {
        Ok(pipeline::PreparedPair::new(
            &p.src,
            &p.tgt,
            &prep_opts.fmap,
        )?)
    })?;
    let (zo, zo_stage) = measured("init search + zoomout", || {
        Ok(pipeline::run_method(
            &pair.source,
            &pair.target,
            pipeline::Method::ZoomOut,
            &opts,
            None,
        )?)
    })?;
    let (start, start_stage) = measured("zoomout continued (spatial start)", || {
        Ok(pipeline::continue_zoomout(
            &pair.source,
            &pair.target,
            &zo,
            opts.spatial_zoomout_k,
            &opts.continuation_options(&zo),
        )?)
    })?;
    let (sm, sp_stage) = measured("spatial map", || {
        Ok(pipeline::spatial_from(
            &pair.source,
            &pair.target,
            &start,
            &opts.fmap,
            &opts.spatial,
            None,
        )?)
    })?;
    let rep = &sm.spatial.as_ref().context("spatial map result")?.report;
    let t = &rep.timings;
    let search = zo.init_search.as_ref().map_or(0.0, |r| r.seconds);
    let mut stages = vec![load_stage, prep];
    stages.push(Stage {
        name: "  of which init search".into(),
        seconds: search,
        peak_mib: f64::NAN,
    });
    stages.push(Stage {
        name: "  of which zoomout".into(),
        seconds: zo.timings.refine,
        peak_mib: f64::NAN,
    });
    stages.insert(2, zo_stage);
    stages.push(start_stage);
    stages.push(sp_stage);
    for (name, s) in [
        ("geometry", t.geometry),
        ("support", t.support),
        ("terms", t.terms),
        ("init", t.init),
        ("optimize", t.optimize),
        ("extract", t.extract),
    ] {
        stages.push(Stage {
            name: format!("  of which {name}"),
            seconds: s,
            peak_mib: f64::NAN,
        });
    }
    let zoomout_error = mean_error(&p, &vertices(&zo.vertex_map))?;
    let spatial_vertex_error = mean_error(&p, &vertices(&sm.vertex_map))?;
    let spatial_sub_vertex_error = mean_error(&p, &sm.points)?;
    let (mut b_s, mut b_e) = (None, None);
    if baseline && p.src.n_vertices().max(p.tgt.n_vertices()) <= 60_000 {
        let mut o = opts.clone();
        o.fmap.zoomout.sampled_above = usize::MAX;
        let t0 = Instant::now();
        let r = pipeline::run_method(
            &pair.source,
            &pair.target,
            pipeline::Method::ZoomOut,
            &o,
            None,
        )?;
        b_s = Some(t0.elapsed().as_secs_f64());
        b_e = Some(mean_error(&p, &vertices(&r.vertex_map))?);
    }
    let total_seconds = stages
        .iter()
        .filter(|s| !s.name.starts_with(' ') && s.name != "load")
        .map(|s| s.seconds)
        .sum();
    let peak_mib = stages
        .iter()
        .filter(|s| s.peak_mib.is_finite())
        .map(|s| s.peak_mib)
        .fold(0.0, f64::max);
    Ok(Row {
        size: size.into(),
        n_source: p.src.n_vertices(),
        n_target: p.tgt.n_vertices(),
        stages,
        total_seconds,
        peak_mib,
        zoomout_sampled: fmap::uses_sampled_zoomout(
            p.src.n_vertices(),
            p.tgt.n_vertices(),
            &opts.fmap.zoomout,
        ),
        zoomout_error,
        spatial_vertex_error,
        spatial_sub_vertex_error,
        capped_balls: rep.capped_balls,
        support_nnz: rep.support.nnz,
        baseline_zoomout_seconds: b_s,
        baseline_zoomout_error: b_e,
    })
}

fn summary(rows: &[Row], threads: usize) -> String {
    let mut s = format!(
        "Default pipeline (spatial map from ZoomOut), `--threads {threads}`; seconds and peak \
         live heap (MiB) per stage.\n\n| stage |"
    );
    for r in rows {
        s += &format!(" {} ({} / {}) |", r.size, r.n_source, r.n_target);
    }
    s += "\n|---|";
    s += &"---:|".repeat(rows.len());
    s += "\n";
    if let Some(first) = rows.first() {
        for (i, st) in first.stages.iter().enumerate() {
            s += &format!("| {} |", st.name.trim_start().replace("  ", ""));
            for r in rows {
                let x = &r.stages[i];
                if x.peak_mib.is_finite() {
                    s += &format!(" {:.2} s, {:.0} MiB |", x.seconds, x.peak_mib);
                } else {
                    s += &format!(" {:.2} s |", x.seconds);
                }
            }
            s += "\n";
        }
    }
    let line = |name: &str, f: &dyn Fn(&Row) -> String| -> String {
        let mut l = format!("| {name} |");
        for r in rows {
            l += &format!(" {} |", f(r));
        }
        l + "\n"
    };
    s += &line("**total** (without load)", &|r| {
        format!("**{:.1} s, {:.0} MiB**", r.total_seconds, r.peak_mib)
    });
    s += &line("ZoomOut sub-sampled", &|r| r.zoomout_sampled.to_string());
    s += &line("error ZoomOut", &|r| format!("{:.4}", r.zoomout_error));
    s += &line("error spatial (vertex)", &|r| {
        format!("{:.4}", r.spatial_vertex_error)
    });
    s += &line("error spatial (sub-vertex)", &|r| {
        format!("{:.4}", r.spatial_sub_vertex_error)
    });
    s += &line("capped balls (src, tgt)", &|r| {
        format!("{}, {}", r.capped_balls[0], r.capped_balls[1])
    });
    s += &line("support nnz", &|r| r.support_nnz.to_string());
    s += &line("baseline exact ZoomOut (search + zoomout)", &|r| match (
        r.baseline_zoomout_seconds,
        r.baseline_zoomout_error,
    ) {
        (Some(t), Some(e)) => format!("{t:.1} s, error {e:.4}"),
        _ => "–".into(),
    });
    s
}

/// Runs the benchmark.
///
/// # Errors
/// Missing data, mesh or pipeline failures.
pub fn run(a: Args) -> Result<()> {
    let data = a.data.clone().unwrap_or_else(crate::default_data);
    crate::require_data(&data, "TOSCA")?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.max(1))
        .build()?;
    let mut rows = Vec::new();
    for size in &a.sizes {
        eprintln!("bench-scale: {size} …");
        let row = pool.install(|| run_size(size, &data, a.baseline))?;
        eprintln!(
            "bench-scale: {size}: {:.1} s, peak {:.0} MiB, errors zoomout {:.4} spatial {:.4}",
            row.total_seconds, row.peak_mib, row.zoomout_error, row.spatial_vertex_error
        );
        rows.push(row);
        std::fs::create_dir_all(&a.out)?;
        std::fs::write(
            a.out.join("results.json"),
            serde_json::to_string_pretty(&rows)? + "\n",
        )?;
        std::fs::write(a.out.join("summary.md"), summary(&rows, a.threads))?;
    }
    println!("{}", summary(&rows, a.threads));
    Ok(())
}
