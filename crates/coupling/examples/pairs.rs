//! ZoomOut (fmap crate), then the spatial map, on test pairs of a dataset; per-pair errors,
//! coverage and stage times.
//!
//! ```text
//! cargo run --release -p spatialmaps-coupling --example pairs -- DATASET_DIR N_PAIRS OUT_DIR \
//!     [--skip K] [--set key=value,...] [--configs "key=value,...;key=value,..."]
//! ```
//! `DATASET_DIR` holds `test_pairs.txt`, `off/<name>.off` and `corres/<name>.vts` (1-based;
//! source vertex `A.vts[k]-1` ↔ target vertex `B.vts[k]-1`). Pairs `K+1 ..= K+N_PAIRS` of
//! `test_pairs.txt` are run. Errors are geodesic distances on the target (fast marching,
//! `eval` crate) divided by √(target area), over all 5000 ground-truth samples.
//! `--set` changes the default options, `--configs` runs several option sets per pair (keys:
//! `w_data alpha beta1 beta2 radius cand top_t row_min kernel sigma dfac iters floor prox sub`
//! with `sub=hf|pm`). Output: a table on stdout and `OUT_DIR/report.json` (per pair: ZoomOut
//! and spatial errors, coverage, support statistics, stage timings, the FISTA log).
//! Set `COUPLING_CACHE=DIR` to cache the ZoomOut results (bases, descriptors, C, map) between
//! runs. For single-thread timings run with `RAYON_NUM_THREADS=1`.

use std::fs;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, bail};
use coupling::{Initialization, SpatialMapOptions, SubVertexMethod, spatial_map};
use faer::Mat;
use meshio::{SurfacePoint, TriMesh};

/// What ZoomOut gives the spatial map.
struct ZoomOut {
    phi: Mat<f64>,
    psi: Mat<f64>,
    c: Mat<f64>,
    f: Mat<f64>,
    g: Mat<f64>,
    map: Vec<u32>,
    seconds: f64,
}

fn write_mat(w: &mut impl Write, m: &Mat<f64>) -> std::io::Result<()> {
    w.write_all(&(m.nrows() as u64).to_le_bytes())?;
    w.write_all(&(m.ncols() as u64).to_le_bytes())?;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            w.write_all(&m[(i, j)].to_le_bytes())?;
        }
    }
    Ok(())
}

fn read_u64(r: &mut impl Read) -> std::io::Result<u64> {
    let mut b = [0u8; 8];
    r.read_exact(&mut b)?;
    Ok(u64::from_le_bytes(b))
}

fn read_mat(r: &mut impl Read) -> std::io::Result<Mat<f64>> {
    let (nr, nc) = (read_u64(r)? as usize, read_u64(r)? as usize);
    let mut m = Mat::<f64>::zeros(nr, nc);
    for j in 0..nc {
        for i in 0..nr {
            m[(i, j)] = f64::from_bits(read_u64(r)?);
        }
    }
    Ok(m)
}

fn zoomout(ms: &TriMesh, mt: &TriMesh, cache: Option<PathBuf>) -> anyhow::Result<ZoomOut> {
    if let Some(p) = &cache
        && p.exists()
    {
        let mut r = std::io::BufReader::new(fs::File::open(p)?);
        let (phi, psi, c, f, g) = (
            read_mat(&mut r)?,
            read_mat(&mut r)?,
            read_mat(&mut r)?,
            read_mat(&mut r)?,
            read_mat(&mut r)?,
        );
        let n = read_u64(&mut r)? as usize;
        let map = (0..n)
            .map(|_| read_u64(&mut r).map(|v| v as u32))
            .collect::<std::io::Result<_>>()?;
        let seconds = f64::from_bits(read_u64(&mut r)?);
        return Ok(ZoomOut {
            phi,
            psi,
            c,
            f,
            g,
            map,
            seconds,
        });
    }
    let t = Instant::now();
    let opts = fmap::PipelineOptions::default();
    let res = fmap::match_shapes(ms, mt, fmap::Method::ZoomOut, &opts)?;
    let seconds = t.elapsed().as_secs_f64();
    let z = ZoomOut {
        phi: res.source.basis.vectors.clone(),
        psi: res.target.basis.vectors.clone(),
        c: res.fmap.c.clone(),
        f: res.source.descriptors.clone(),
        g: res.target.descriptors.clone(),
        map: res.map.clone(),
        seconds,
    };
    if let Some(p) = cache {
        let mut w = std::io::BufWriter::new(fs::File::create(p)?);
        for m in [&z.phi, &z.psi, &z.c, &z.f, &z.g] {
            write_mat(&mut w, m)?;
        }
        w.write_all(&(z.map.len() as u64).to_le_bytes())?;
        for &v in &z.map {
            w.write_all(&(v as u64).to_le_bytes())?;
        }
        w.write_all(&z.seconds.to_bits().to_le_bytes())?;
    }
    Ok(z)
}

fn apply(opts: &mut SpatialMapOptions, spec: &str) -> anyhow::Result<()> {
    for kv in spec.split(',').filter(|s| !s.trim().is_empty()) {
        let (k, v) = kv
            .split_once('=')
            .with_context(|| format!("bad option {kv}"))?;
        let x = || {
            v.parse::<f64>()
                .with_context(|| format!("bad value in {kv}"))
        };
        match k.trim() {
            "w_data" => opts.w_data = x()?,
            "alpha" => opts.alpha = x()?,
            "beta1" => opts.beta1 = x()?,
            "beta2" => opts.beta2 = x()?,
            "beta" => {
                opts.beta1 = x()?;
                opts.beta2 = x()?;
            }
            "radius" => opts.support.radius_edges = x()?,
            "cand" => opts.support.candidate_factor = x()?,
            "top_t" => opts.support.top_t = x()? as usize,
            "row_min" => opts.support.row_min = x()? as usize,
            "row_factor" => opts.support.row_factor = x()?,
            "kernel" => opts.kernel_radius_edges = x()?,
            "sigma" => opts.kernel_sigma_ratio = x()?,
            "dfac" => opts.distance_factor = x()?,
            "iters" => opts.fista.max_iter = x()? as usize,
            "floor" => opts.init.floor = x()?,
            "prox" => opts.init.proximity_edges = x()?,
            "gamma_rows" => opts.gamma_rows = x()?,
            "row_stages" => opts.row_stages = x()? as usize,
            "row_growth" => opts.row_growth = x()?,
            "alm" => opts.row_multipliers = x()? > 0.0,
            "mode" => {
                opts.constraints = match v {
                    "full" => coupling::Constraints::Full,
                    "soft" => coupling::Constraints::SoftRows,
                    "auto" => coupling::Constraints::Auto,
                    _ => bail!("mode must be full, soft or auto"),
                }
            }
            "sub" => {
                opts.sub_vertex = match v {
                    "hf" => SubVertexMethod::HeaviestFace,
                    "pm" => SubVertexMethod::ProjectedMean,
                    _ => bail!("sub must be hf or pm"),
                }
            }
            _ => bail!("unknown option {k}"),
        }
    }
    Ok(())
}

fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

fn errors(
    ev: &eval::Evaluator<'_>,
    map: &[SurfacePoint],
    a: &[u32],
    b: &[u32],
) -> anyhow::Result<Vec<f64>> {
    let pred: Vec<SurfacePoint> = a.iter().map(|&v| map[v as usize]).collect();
    let truth: Vec<SurfacePoint> = b.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
    Ok(ev.errors(&pred, &truth)?)
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() < 4 {
        bail!("usage: pairs DATASET_DIR N_PAIRS OUT_DIR [--skip K] [--set k=v,..] [--configs ..]");
    }
    let dir = PathBuf::from(&args[1]);
    let n_pairs: usize = args[2].parse().context("N_PAIRS")?;
    let out = PathBuf::from(&args[3]);
    let mut skip = 0usize;
    let mut base = SpatialMapOptions::default();
    let mut configs = vec![String::new()];
    let mut i = 4;
    while i < args.len() {
        match args[i].as_str() {
            "--skip" => skip = args.get(i + 1).context("--skip K")?.parse()?,
            "--set" => apply(&mut base, args.get(i + 1).context("--set k=v")?)?,
            "--configs" => {
                configs = args
                    .get(i + 1)
                    .context("--configs")?
                    .split(';')
                    .map(str::to_string)
                    .collect()
            }
            a => bail!("unknown argument {a}"),
        }
        i += 2;
    }
    let cache = std::env::var("COUPLING_CACHE").ok().map(PathBuf::from);
    if let Some(c) = &cache {
        fs::create_dir_all(c)?;
    }
    fs::create_dir_all(&out)?;
    let pairs = fs::read_to_string(dir.join("test_pairs.txt"))
        .with_context(|| format!("{}/test_pairs.txt", dir.display()))?;
    let mut report = Vec::new();
    let mut sums = vec![[0.0f64; 6]; configs.len()];
    let mut wins = vec![0usize; configs.len()];
    let mut count = 0usize;
    println!(
        "{:<26} {:>3} {:>8} {:>8} {:>8} {:>6} {:>6} {:>6} {:>6} {:>5}",
        "pair", "cfg", "zo_vert", "sp_vert", "sp_sub", "cov_zo", "cov_sp", "zo_s", "sp_s", "iters"
    );
    for line in pairs
        .lines()
        .filter(|l| !l.trim().is_empty())
        .skip(skip)
        .take(n_pairs)
    {
        let mut it = line.split_whitespace();
        let (s, t) = (it.next().context("pair")?, it.next().context("pair")?);
        let ms = meshio::read_mesh(dir.join("off").join(format!("{s}.off")))?;
        let mt = meshio::read_mesh(dir.join("off").join(format!("{t}.off")))?;
        let va =
            meshio::gt::read_vts(dir.join("corres").join(format!("{s}.vts")), ms.n_vertices())?;
        let vb =
            meshio::gt::read_vts(dir.join("corres").join(format!("{t}.vts")), mt.n_vertices())?;
        let z = zoomout(
            &ms,
            &mt,
            cache
                .as_ref()
                .map(|c| c.join(format!("{}__{s}__{t}.bin", dir_name(&dir)))),
        )?;
        let ev = eval::Evaluator::new(&mt);
        let zo_points: Vec<SurfacePoint> = z.map.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
        let e_zo = mean(&errors(&ev, &zo_points, &va, &vb)?);
        let q_zo = eval::map_quality(&ms, &mt, &z.map, None)?;
        count += 1;
        for (ci, cfg) in configs.iter().enumerate() {
            let mut opts = base.clone();
            apply(&mut opts, cfg)?;
            let init = Initialization {
                source_basis: z.phi.as_ref(),
                target_basis: z.psi.as_ref(),
                fmap: z.c.as_ref(),
                point_map: &z.map,
                inverse_map: None,
                source_descriptors: z.f.as_ref(),
                target_descriptors: z.g.as_ref(),
            };
            let sm = spatial_map(&ms, &mt, &init, &opts, None)?;
            let sp_points: Vec<SurfacePoint> = sm
                .vertex_map
                .iter()
                .map(|&v| SurfacePoint::Vertex(v))
                .collect();
            let e_sv = mean(&errors(&ev, &sp_points, &va, &vb)?);
            let e_ss = mean(&errors(&ev, &sm.sub_vertex_map, &va, &vb)?);
            let q_sp = eval::map_quality(&ms, &mt, &sm.vertex_map, None)?;
            if std::env::var_os("COUPLING_DIAG").is_some() {
                diagnose(&sm);
                // the one-to-one rounding at several coverage targets (penalty cap 16 h²,
                // h the mean edge)
                let h = mt.mean_edge_length();
                let ld = geodesics::LocalDistances::new(&mt, 3.0 * h)?;
                for target in [0.85, 0.9, 0.95] {
                    let t0 = Instant::now();
                    let mm = coupling::assigned_vertex_map(
                        &sm.sub_vertex_map,
                        &mt,
                        &ld,
                        16.0 * h * h,
                        target,
                    );
                    let dt = t0.elapsed().as_secs_f64();
                    let pts: Vec<SurfacePoint> =
                        mm.map.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
                    let e = mean(&errors(&ev, &pts, &va, &vb)?);
                    eprintln!(
                        "  one-to-one (coverage target {target}): error {e:.4}, coverage {:.3}, penalty {:.2} h², {dt:.3} s",
                        mm.coverage,
                        mm.penalty / (h * h)
                    );
                }
            }
            let tm = sm.report.timings;
            println!(
                "{:<26} {:>3} {:>8.4} {:>8.4} {:>8.4} {:>6.3} {:>6.3} {:>6.1} {:>6.2} {:>5} {:?}",
                format!("{s}-{t}"),
                ci,
                e_zo,
                e_sv,
                e_ss,
                q_zo.coverage_vertices,
                q_sp.coverage_vertices,
                z.seconds,
                tm.total,
                sm.report.iterations,
                sm.report.constraints
            );
            let acc = &mut sums[ci];
            for (k, v) in [
                e_zo,
                e_sv,
                e_ss,
                q_zo.coverage_vertices,
                q_sp.coverage_vertices,
                tm.total,
            ]
            .into_iter()
            .enumerate()
            {
                acc[k] += v;
            }
            if e_ss < e_zo {
                wins[ci] += 1;
            }
            report.push(serde_json::json!({
                "pair": format!("{s}-{t}"),
                "config": cfg,
                "zoomout": {"mean_error": e_zo, "coverage": q_zo.coverage_vertices, "seconds": z.seconds},
                "spatial_vertex": {"mean_error": e_sv, "coverage": q_sp.coverage_vertices},
                "spatial_sub_vertex": {"mean_error": e_ss},
                "constraints": format!("{:?}", sm.report.constraints),
                "spatial": sm.report,
            }));
        }
    }
    println!("--- averages over {count} pairs (sub-vertex better than ZoomOut on #pairs)");
    for (ci, cfg) in configs.iter().enumerate() {
        let a = sums[ci].map(|x| x / count.max(1) as f64);
        println!(
            "cfg {ci} [{cfg}]: zo {:.4}  sp_vert {:.4}  sp_sub {:.4}  cov {:.3} -> {:.3}  sp_s {:.2}  wins {}/{count}",
            a[0], a[1], a[2], a[3], a[4], a[5], wins[ci]
        );
    }
    fs::write(
        out.join("report.json"),
        serde_json::to_string_pretty(&report)?,
    )?;
    Ok(())
}

fn dir_name(p: &Path) -> String {
    p.file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Row masses `r_a = (U s_N)_a` of the target vertices the vertex map hits and misses, and how
/// concentrated the columns are (`COUPLING_DIAG=1`).
fn diagnose(sm: &coupling::SpatialMap) {
    let p = &sm.pattern;
    let rows = p.row_idx();
    let m = p.nrows();
    let mut r = vec![0.0; m];
    let mut colmax = Vec::with_capacity(p.ncols());
    for b in 0..p.ncols() {
        let mut best: f64 = 0.0;
        for q in p.col_range(b) {
            r[rows[q] as usize] += sm.coupling[q] * sm.source_areas[b];
            best = best.max(sm.coupling[q] * sm.target_areas[rows[q] as usize]);
        }
        colmax.push(best);
    }
    let mut hit = vec![false; m];
    for &v in &sm.vertex_map {
        hit[v as usize] = true;
    }
    let stats = |sel: bool| {
        let v: Vec<f64> = (0..m).filter(|&a| hit[a] == sel).map(|a| r[a]).collect();
        let n = v.len().max(1) as f64;
        let low = v.iter().filter(|&&x| x < 0.3).count() as f64 / n;
        let high = v.iter().filter(|&&x| x > 1.5).count() as f64 / n;
        (v.len(), v.iter().sum::<f64>() / n, low, high)
    };
    colmax.sort_by(f64::total_cmp);
    eprintln!(
        "  diag: hit rows {:?}, missed rows {:?} (count, mean mass, share < 0.3, share > 1.5); column max-share median {:.3}, p10 {:.3}",
        stats(true),
        stats(false),
        colmax[colmax.len() / 2],
        colmax[colmax.len() / 10]
    );
}
