//! `cargo xtask resample`: the paper's non-coherent resampling of TOSCA and SCAPE (§5).
//!
//! Each full-resolution mesh is simplified **independently** with quadric-error edge collapses
//! (meshoptimizer's `simplify`, through the `meshopt` crate, with its `Regularize` option for
//! well-shaped triangles) to ≈`--vertices` vertices. meshoptimizer keeps a subset of the input
//! vertices (it does not move them), so every simplified vertex *is* a full-resolution vertex:
//! locating it on the full-resolution surface is exact. Ground truth for a pair (A, B) of one
//! class is then built as the paper describes: simplified vertex a of A = full-resolution vertex
//! i of A ↔ (same-id correspondence) full-resolution vertex i of B, located on the simplified B
//! by an exact closest-point query (face + barycentric weights).
//!
//! Output, per dataset folder `OUT/<dataset>/`:
//! - `<name>.off`: the simplified mesh;
//! - `<name>.orig`: line a = the 0-based full-resolution vertex id of simplified vertex a;
//! - `<name>.loc`: line i = `face w0 w1 w2`, the 0-based face of the simplified mesh and the
//!   barycentric weights of the point closest to full-resolution vertex i;
//! - `pairs.tsv`: every ordered same-class pair `src<TAB>tgt`;
//! - `manifest.json`: per mesh the class, vertex counts and the Hausdorff-type distance from the
//!   full-resolution vertices to the simplified surface; per pair the **quantization floor** — the
//!   mean, over the source's simplified vertices, of the Euclidean distance from the ground-truth
//!   point on the target to its nearest target vertex, over √(target area): a lower bound on the
//!   error of any vertex-to-vertex map (Euclidean ≤ geodesic).
//!
//! The ground truth of a pair is `loc_B[orig_A[a]]` for every simplified vertex a of A.
//!
//! ## Symmetric ground truth
//!
//! Left-right mirror images are as good an answer as the direct one for an intrinsic matcher, so
//! the benchmarks also score against the **symmetric** ground truth and report the better of the
//! two per pair ("symmetry allowed"). Neither TOSCA hi-res nor SCAPE ships one, so `resample`
//! builds a mirror self-map σ on every full-resolution mesh it can ([`mirror`] has the tools):
//!
//! - **TOSCA**: TOSCA_r holds the same poses remeshed to ≈5k vertices with `A.vts` / `A.sym.vts`
//!   (line k of the two are mirror images on A). TOSCA_r and TOSCA hi-res share a coordinate frame
//!   (checked per mesh: the closest-point distances of the TOSCA_r vertices to the hi-res surface
//!   are ≈0.002 √area; a scale + translation is fitted anyway, [`mirror::fit_frame`], and reported
//!   in the manifest). σ(v) for a hi-res vertex v: the TOSCA_r sample nearest to v (Euclidean,
//!   samples at their TOSCA_r vertices), its mirror sample, located on the hi-res surface
//!   (closest point). Gorilla has no TOSCA_r copy: its meshes get no symmetric truth.
//! - **SCAPE**: SHREC'19 holds three SCAPE poses (mesh012, mesh014, mesh030; checked to have the
//!   same vertices in the same order as `SCAPE/off`, up to a similarity) with `smpl.vts` (SMPL
//!   template vertex k → shape vertex) and the SMPL template (id 44), which is mirror symmetric:
//!   its plane is fitted ([`mirror::fit_mirror_plane`], from x = const) and each template vertex
//!   mirrored to the vertex nearest its reflection. Each of the three fits gives a self-map of
//!   the SCAPE vertex ids (v → nearest template sample → its mirror sample), evaluated on one
//!   reference SCAPE mesh (the first of the three); σ is their robust average
//!   ([`mirror::consensus`], tolerance 0.05 √area) located on that mesh. SCAPE meshes share
//!   vertex ids, so σ serves all 30: it is carried to mesh B by corner ids
//!   ([`meshio::gt::same_id_position`]) and located on B's full-resolution surface.
//!
//! Written per mesh with a self-map (absent otherwise, and stale copies removed):
//! - `<name>.mirror`: line v = `face w0 w1 w2`, σ(v) on the **full-resolution** mesh (0-based face);
//! - `<name>.sym.loc`: line v = `face w0 w1 w2`, σ(v) located on the **simplified** mesh.
//!
//! The symmetric ground truth of a pair (A, B) is `symloc_B[orig_A[a]]`: simplified vertex a of
//! A = full-resolution vertex v of A ↔ vertex v of B ↔ its mirror σ_B(v) on B, located on the
//! simplified B. The manifest reports per mesh the self-map's checks (frame fit, involution
//! error |σ(σ(x)) − x|, distance |σ(x) − x| between the two truths), per pair the symmetric
//! quantization floor and the mean distance between the direct and symmetric truth, and under
//! `symmetric_truth` the method and its validation (TOSCA: each pose's self-map scored against
//! the TOSCA_r `.sym.vts` truth of every pose of its class; SCAPE: the three fits against each
//! other and against the average; SMPL: the template mirror's quality).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

mod mirror;

use anyhow::{Context, Result, bail};
use kiddo::SquaredEuclidean;
use meshio::{MeshReport, RepairOptions, SurfaceLocator, SurfacePoint, TriMesh, vec3};
use mirror::{SampledMirror, Stats};
use serde::Serialize;

/// Arguments of `resample`.
#[derive(clap::Args)]
pub struct Args {
    /// Data folder holding `TOSCA/` and `SCAPE/off/` (default ../shared/data).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Output folder.
    #[arg(long, default_value = "results/resampled")]
    out: PathBuf,
    /// Target vertex count of every simplified mesh.
    #[arg(long, default_value_t = 3000)]
    vertices: usize,
    /// Datasets to process.
    #[arg(long, value_delimiter = ',', default_values_t = vec!["TOSCA".to_string(), "SCAPE".to_string()])]
    datasets: Vec<String>,
}

#[derive(Serialize)]
struct MeshEntry {
    name: String,
    class: String,
    full_vertices: usize,
    vertices: usize,
    faces: usize,
    /// max over full-resolution vertices of the distance to the simplified surface / √area
    max_deviation: f64,
    mean_deviation: f64,
    boundary_edges: usize,
    components: usize,
    /// meshoptimizer does not guarantee a manifold result; these are reported, not repaired
    non_manifold_edges: usize,
    min_angle_degrees: f64,
    /// how the mirror self-map was made and checked, or why there is none
    symmetric_truth: serde_json::Value,
}

#[derive(Serialize)]
struct PairEntry {
    source: String,
    target: String,
    quantization_floor_mean: f64,
    /// share of the target's vertices that are the nearest vertex of some source vertex's
    /// ground-truth point: the coverage of the best vertex-to-vertex map (the truth rounded)
    rounded_truth_coverage: f64,
    /// the same for the symmetric ground truth (null without one)
    sym_quantization_floor_mean: Option<f64>,
    /// mean distance between the direct and the symmetric ground-truth point / √(target area)
    direct_vs_symmetric_mean: Option<f64>,
}

/// Simplifies `mesh` to about `target` vertices; returns the simplified mesh and, for each of its
/// vertices, the input vertex it is.
pub fn simplify(mesh: &TriMesh, target: usize) -> Result<(TriMesh, Vec<u32>)> {
    let pos32: Vec<[f32; 3]> = mesh
        .positions()
        .iter()
        .map(|p| [p[0] as f32, p[1] as f32, p[2] as f32])
        .collect();
    let bytes = meshopt::typed_to_bytes(&pos32);
    let adapter = meshopt::VertexDataAdapter::new(bytes, 12, 0)?;
    let indices: Vec<u32> = mesh.faces().iter().flatten().copied().collect();
    // target faces ≈ 2 · vertices for closed surfaces of low genus; correct once by the outcome
    let mut target_faces = 2 * target;
    let mut best: Option<(TriMesh, Vec<u32>)> = None;
    for _ in 0..4 {
        let out = meshopt::simplify(
            &indices,
            &adapter,
            (3 * target_faces).min(indices.len()),
            1.0,
            meshopt::SimplifyOptions::Regularize,
            None,
        );
        let faces: Vec<[u32; 3]> = out.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect();
        let sub = TriMesh::new(mesh.positions().to_vec(), faces)?;
        let rep = meshio::repair(&sub, &RepairOptions::default())?;
        let nv = rep.mesh.n_vertices();
        let done = (nv as f64 - target as f64).abs() <= 0.02 * target as f64;
        best = Some((rep.mesh, rep.vertex_map));
        if done || nv == 0 {
            break;
        }
        target_faces = ((target_faces as f64) * target as f64 / nv as f64).round() as usize;
    }
    best.context("simplification produced nothing")
}

/// The `.off` files of a folder, sorted, with their stems.
fn off_files(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|x| x == "off"))
        .collect();
    files.sort();
    Ok(files
        .into_iter()
        .map(|f| {
            let name = f
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned();
            (name, f)
        })
        .collect())
}

fn list_meshes(data: &Path, dataset: &str) -> Result<Vec<(String, String, PathBuf)>> {
    let mut out = Vec::new();
    match dataset {
        "TOSCA" => {
            let root = data.join("TOSCA");
            let mut classes: Vec<_> = std::fs::read_dir(&root)?
                .filter_map(|e| e.ok())
                .filter(|e| e.path().is_dir())
                .map(|e| e.file_name().to_string_lossy().into_owned())
                .collect();
            classes.sort();
            for c in classes {
                for (name, f) in off_files(&root.join(&c))? {
                    out.push((name, c.clone(), f));
                }
            }
        }
        "SCAPE" => {
            for (name, f) in off_files(&data.join("SCAPE/off"))? {
                out.push((name, "scape".to_string(), f));
            }
        }
        other => bail!("unknown dataset {other} (TOSCA or SCAPE)"),
    }
    Ok(out)
}

fn write_lines(path: &Path, lines: impl Iterator<Item = String>) -> Result<()> {
    let mut s = String::new();
    for l in lines {
        s.push_str(&l);
        s.push('\n');
    }
    meshio::write_atomic(path, s.as_bytes())?;
    Ok(())
}

/// Runs `resample`.
pub fn run(a: Args) -> Result<()> {
    let data = a.data.clone().unwrap_or_else(crate::default_data);
    for ds in &a.datasets {
        let what = if ds == "SCAPE" {
            "SCAPE/off"
        } else {
            ds.as_str()
        };
        crate::require_data(&data, what)?;
        resample_dataset(&data, &a.out, ds, a.vertices)?;
    }
    Ok(())
}

/// Resamples one dataset (`TOSCA` or `SCAPE`) of `data` into `out_root/<ds>` with ≈`vertices`
/// vertices per mesh.
///
/// # Errors
/// Unreadable meshes, I/O, simplification failures.
pub fn resample_dataset(data: &Path, out_root: &Path, ds: &str, vertices: usize) -> Result<()> {
    {
        let out = out_root.join(ds);
        std::fs::create_dir_all(&out)?;
        let meshes = list_meshes(data, ds)?;
        let mut entries = Vec::new();
        let mut full: Vec<TriMesh> = Vec::new();
        let mut simp: Vec<TriMesh> = Vec::new();
        let mut origs: Vec<Vec<u32>> = Vec::new();
        let mut locs: Vec<Vec<SurfacePoint>> = Vec::new();
        for (k, (name, class, path)) in meshes.iter().enumerate() {
            let t0 = std::time::Instant::now();
            let m = meshio::read_mesh(path)?;
            let (s, orig) = simplify(&m, vertices)?;
            let loc = SurfaceLocator::new(&s);
            let sqrt_area = s.total_area().sqrt();
            let mut max_dev = 0.0f64;
            let mut sum_dev = 0.0;
            let mut pts = Vec::with_capacity(m.n_vertices());
            for p in m.positions() {
                let (sp, d) = loc.closest(*p).context("simplified mesh has no faces")?;
                max_dev = max_dev.max(d);
                sum_dev += d;
                pts.push(sp);
            }
            meshio::write_mesh(&s, out.join(format!("{name}.off")))?;
            write_lines(
                &out.join(format!("{name}.orig")),
                orig.iter().map(|v| v.to_string()),
            )?;
            write_lines(
                &out.join(format!("{name}.loc")),
                pts.iter().map(|p| match p {
                    SurfacePoint::Face { face, bary } => {
                        format!("{face} {:?} {:?} {:?}", bary[0], bary[1], bary[2])
                    }
                    SurfacePoint::Vertex(_) => unreachable!("locator returns face points"),
                }),
            )?;
            let r = MeshReport::of(&s);
            eprintln!(
                "[{}/{}] {ds}/{name}: {} -> {} vertices, max deviation {:.4} (of √area), {:.1}s",
                k + 1,
                meshes.len(),
                m.n_vertices(),
                s.n_vertices(),
                max_dev / sqrt_area,
                t0.elapsed().as_secs_f64()
            );
            entries.push(MeshEntry {
                name: name.clone(),
                class: class.clone(),
                full_vertices: m.n_vertices(),
                vertices: s.n_vertices(),
                faces: s.n_faces(),
                max_deviation: max_dev / sqrt_area,
                mean_deviation: sum_dev / m.n_vertices() as f64 / sqrt_area,
                boundary_edges: r.boundary_edges.count,
                components: r.components,
                non_manifold_edges: r.non_manifold_edges.count,
                min_angle_degrees: r.min_angle_degrees,
                symmetric_truth: serde_json::Value::Null,
            });
            full.push(m);
            simp.push(s);
            origs.push(orig);
            locs.push(pts);
        }
        // mirror self-maps on the full-resolution meshes, located on the simplified ones
        let (sigmas, sym_reports, sym_summary) = match ds {
            "TOSCA" => tosca_self_maps(data, &meshes, &full)?,
            _ => scape_self_maps(data, &meshes, &full)?,
        };
        let mut symlocs: Vec<Option<Vec<SurfacePoint>>> = Vec::with_capacity(meshes.len());
        for (i, (name, _, _)) in meshes.iter().enumerate() {
            entries[i].symmetric_truth = sym_reports[i].clone();
            let mirror_path = out.join(format!("{name}.mirror"));
            let sym_path = out.join(format!("{name}.sym.loc"));
            match &sigmas[i] {
                Some(sigma) => {
                    let loc = SurfaceLocator::new(&simp[i]);
                    let pts = sigma
                        .iter()
                        .map(|p| {
                            loc.closest(full[i].point_position(p))
                                .map(|q| q.0)
                                .context("simplified mesh has no faces")
                        })
                        .collect::<Result<Vec<SurfacePoint>>>()?;
                    write_points(&mirror_path, sigma)?;
                    write_points(&sym_path, &pts)?;
                    symlocs.push(Some(pts));
                }
                None => {
                    for stale in [&mirror_path, &sym_path] {
                        if stale.exists() {
                            std::fs::remove_file(stale)
                                .with_context(|| format!("removing stale {}", stale.display()))?;
                        }
                    }
                    symlocs.push(None);
                }
            }
        }
        // every ordered same-class pair, with its quantization floor
        let mut pairs = Vec::new();
        for i in 0..meshes.len() {
            for j in 0..meshes.len() {
                if i == j || meshes[i].1 != meshes[j].1 {
                    continue;
                }
                if full[i].n_vertices() != full[j].n_vertices() {
                    bail!(
                        "{} and {} have different full-resolution vertex counts",
                        meshes[i].0,
                        meshes[j].0
                    );
                }
                let tgt = &simp[j];
                let tree = kiddo::ImmutableKdTree::<f64, 3>::new_from_slice(tgt.positions())
                    .context("k-d tree over the target vertices")?;
                let sqrt_area = tgt.total_area().sqrt();
                let mut images = Vec::with_capacity(origs[i].len());
                let floor: f64 = origs[i]
                    .iter()
                    .map(|&v| {
                        let x = tgt.point_position(&locs[j][v as usize]);
                        let nn = tree
                            .query(&x)
                            .nearest_one::<SquaredEuclidean<f64>>()
                            .execute();
                        images.push(nn.item);
                        nn.distance.sqrt()
                    })
                    .sum::<f64>()
                    / origs[i].len() as f64
                    / sqrt_area;
                let rounded_truth_coverage = eval::vertex_coverage(&images, tgt.n_vertices());
                let (sym_floor, direct_vs_sym) = match &symlocs[j] {
                    Some(sl) => {
                        let (mut floor, mut apart) = (0.0, 0.0);
                        for &v in &origs[i] {
                            let x = tgt.point_position(&sl[v as usize]);
                            floor += tree
                                .query(&x)
                                .nearest_one::<SquaredEuclidean<f64>>()
                                .execute()
                                .distance
                                .sqrt();
                            apart += vec3::dist(x, tgt.point_position(&locs[j][v as usize]));
                        }
                        let n = origs[i].len() as f64 * sqrt_area;
                        (Some(floor / n), Some(apart / n))
                    }
                    None => (None, None),
                };
                pairs.push(PairEntry {
                    source: meshes[i].0.clone(),
                    target: meshes[j].0.clone(),
                    quantization_floor_mean: floor,
                    rounded_truth_coverage,
                    sym_quantization_floor_mean: sym_floor,
                    direct_vs_symmetric_mean: direct_vs_sym,
                });
            }
        }
        write_lines(
            &out.join("pairs.tsv"),
            pairs.iter().map(|p| format!("{}\t{}", p.source, p.target)),
        )?;
        let manifest = serde_json::json!({
            "dataset": ds,
            "target_vertices": vertices,
            "simplifier": "meshoptimizer simplify (meshopt 0.7), Regularize, vertex subset",
            "meshes": entries,
            "pairs": pairs,
            "symmetric_truth": sym_summary,
        });
        meshio::write_atomic(
            &out.join("manifest.json"),
            serde_json::to_string_pretty(&manifest)?.as_bytes(),
        )?;
        let mean_floor = pairs.iter().map(|p| p.quantization_floor_mean).sum::<f64>()
            / pairs.len().max(1) as f64;
        let with_sym: Vec<&PairEntry> = pairs
            .iter()
            .filter(|p| p.sym_quantization_floor_mean.is_some())
            .collect();
        let avg = |f: &dyn Fn(&PairEntry) -> Option<f64>| {
            with_sym.iter().filter_map(|p| f(p)).sum::<f64>() / with_sym.len().max(1) as f64
        };
        let sym_note = if with_sym.is_empty() {
            "no symmetric truth".to_string()
        } else {
            format!(
                "symmetric truth on {} pairs (mean symmetric floor {:.4}, mean direct-vs-symmetric \
                 distance {:.4})",
                with_sym.len(),
                avg(&|p| p.sym_quantization_floor_mean),
                avg(&|p| p.direct_vs_symmetric_mean)
            )
        };
        let cov: Vec<f64> = pairs.iter().map(|p| p.rounded_truth_coverage).collect();
        eprintln!(
            "{ds}: {} meshes, {} ordered pairs, mean quantization floor {:.4}; coverage of the \
             ground truth rounded to the nearest target vertex: mean {:.3}, min {:.3}, max {:.3}; \
             {sym_note}; written to {}",
            meshes.len(),
            pairs.len(),
            mean_floor,
            cov.iter().sum::<f64>() / cov.len().max(1) as f64,
            cov.iter().cloned().fold(f64::INFINITY, f64::min),
            cov.iter().cloned().fold(f64::NEG_INFINITY, f64::max),
            out.display()
        );
    }
    Ok(())
}

/// Writes surface points as lines `face w0 w1 w2` (0-based face), the `.loc` format.
fn write_points(path: &Path, points: &[SurfacePoint]) -> Result<()> {
    write_lines(
        path,
        points.iter().map(|p| match p {
            SurfacePoint::Face { face, bary } => {
                format!("{face} {:?} {:?} {:?}", bary[0], bary[1], bary[2])
            }
            SurfacePoint::Vertex(_) => unreachable!("locator returns face points"),
        }),
    )
}

/// Per mesh its mirror self-map on the full-resolution mesh (or none) and a JSON report; plus
/// the dataset-level summary.
type SelfMaps = (
    Vec<Option<Vec<SurfacePoint>>>,
    Vec<serde_json::Value>,
    serde_json::Value,
);

fn no_self_maps(ds: &str, n: usize, why: String) -> SelfMaps {
    eprintln!("{ds}: {why}: no symmetric ground truth");
    let r = serde_json::json!({ "available": false, "reason": why });
    (vec![None; n], vec![r.clone(); n], r)
}

fn mean(x: &[f64]) -> f64 {
    x.iter().sum::<f64>() / x.len().max(1) as f64
}

/// TOSCA: each hi-res pose's self-map from its TOSCA_r copy (see the module docs), and its
/// accuracy against the TOSCA_r symmetric truth of every pose of its class.
fn tosca_self_maps(
    data: &Path,
    meshes: &[(String, String, PathBuf)],
    full: &[TriMesh],
) -> Result<SelfMaps> {
    let root = data.join("TOSCA_r");
    let n = meshes.len();
    if !root.join("off").is_dir() || !root.join("corres").is_dir() {
        return Ok(no_self_maps(
            "TOSCA",
            n,
            format!("TOSCA_r not found in {}", data.display()),
        ));
    }
    let mut sigmas: Vec<Option<Vec<SurfacePoint>>> = vec![None; n];
    let mut reports = vec![serde_json::Value::Null; n];
    // per pose with a TOSCA_r copy: its samples located on the hi-res mesh, and their mirrors
    type Samples = (Vec<SurfacePoint>, Vec<[f64; 3]>);
    let mut copies: Vec<Option<Samples>> = vec![None; n];
    let mut missing = Vec::new();
    for (i, (name, _, _)) in meshes.iter().enumerate() {
        let off = root.join("off").join(format!("{name}.off"));
        let vts = root.join("corres").join(format!("{name}.vts"));
        let sym = root.join("corres").join(format!("{name}.sym.vts"));
        if !(off.exists() && vts.exists() && sym.exists()) {
            reports[i] = serde_json::json!({
                "available": false,
                "reason": format!("no TOSCA_r copy of {name}"),
            });
            missing.push(name.clone());
            continue;
        }
        let r = meshio::read_mesh(&off)?;
        let a = meshio::gt::read_vts(&vts, r.n_vertices())?;
        let b = meshio::gt::read_vts(&sym, r.n_vertices())?;
        if a.len() != b.len() {
            bail!("{} and {} differ in length", vts.display(), sym.display());
        }
        let hi = &full[i];
        let loc = SurfaceLocator::new(hi);
        let unit = hi.total_area().sqrt();
        let frame = mirror::fit_frame(r.positions(), hi, &loc, 10)?;
        let x = |v: u32| frame.apply(r.positions()[v as usize]);
        let sm = SampledMirror::new(a.iter().zip(&b).map(|(&u, &w)| (x(u), x(w))))?;
        let sigma = mirror::dense_self_map(hi, &loc, |p| sm.image(p))?;
        let inv = Stats::of(&mirror::involution_errors(hi, &sigma), unit);
        let dist = Stats::of(&mirror::mirror_distances(hi, &sigma), unit);
        let samples = a
            .iter()
            .map(|&u| loc.closest(x(u)).map(|q| q.0).context("mesh has no faces"))
            .collect::<Result<Vec<_>>>()?;
        copies[i] = Some((samples, b.iter().map(|&w| x(w)).collect()));
        reports[i] = serde_json::json!({
            "available": true,
            "source": format!("TOSCA_r/off/{name}.off, corres/{name}.vts + {name}.sym.vts"),
            "samples": a.len(),
            "distinct_sample_vertices": sm.len(),
            "frame_fit": {
                "scale": frame.scale,
                "translation_over_sqrt_area": vec3::scale(frame.translation, 1.0 / unit),
                "mean_distance_before": frame.mean_before / unit,
                "max_distance_before": frame.max_before / unit,
                "mean_distance_after": frame.mean_after / unit,
                "max_distance_after": frame.max_after / unit,
            },
            "involution_error": inv,
            "mirror_distance": dist,
        });
        eprintln!(
            "TOSCA/{name}: mirror self-map from TOSCA_r (frame: scale {:.5}, closest-point distance \
             {:.5} -> {:.5} √area), involution error mean {:.4}, |σ(x) − x| mean {:.3}",
            frame.scale,
            frame.mean_before / unit,
            frame.mean_after / unit,
            inv.mean,
            dist.mean
        );
        sigmas[i] = Some(sigma);
    }
    // accuracy: pose A's self-map, carried by vertex ids to pose B, at B's TOSCA_r samples,
    // against B's TOSCA_r mirror samples (A = B: the carrying alone; A ≠ B: cross-validated)
    let mut per_class: BTreeMap<String, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for b in 0..n {
        let Some((samples, mirrors)) = &copies[b] else {
            continue;
        };
        let unit = full[b].total_area().sqrt();
        let (mut own, mut other) = (Vec::new(), Vec::new());
        for a in 0..n {
            let Some(sa) = &sigmas[a] else { continue };
            if meshes[a].1 != meshes[b].1 || full[a].n_vertices() != full[b].n_vertices() {
                continue;
            }
            let mut err = Vec::with_capacity(samples.len());
            for (p, y) in samples.iter().zip(mirrors) {
                let mut est = [0.0; 3];
                for (v, w) in p.vertex_weights(full[b].faces()) {
                    let q = meshio::gt::same_id_position(
                        &sa[v as usize],
                        full[a].faces(),
                        full[b].positions(),
                    )?;
                    est = vec3::add(est, vec3::scale(q, w));
                }
                err.push(vec3::dist(est, *y));
            }
            let s = Stats::of(&err, unit);
            if a == b {
                own.push(s.mean);
            } else {
                other.push(s.mean);
            }
        }
        if let Some(o) = reports[b].as_object_mut() {
            o.insert(
                "accuracy_own_pose_mean".into(),
                serde_json::json!(mean(&own)),
            );
            o.insert(
                "accuracy_other_poses_mean".into(),
                serde_json::json!(if other.is_empty() {
                    None
                } else {
                    Some(mean(&other))
                }),
            );
        }
        let e = per_class.entry(meshes[b].1.clone()).or_default();
        e.0.extend(own);
        e.1.extend(other);
    }
    let all_own: Vec<f64> = per_class.values().flat_map(|v| v.0.clone()).collect();
    let all_other: Vec<f64> = per_class.values().flat_map(|v| v.1.clone()).collect();
    let field = |k: &str| -> Vec<f64> {
        reports
            .iter()
            .filter_map(|r| r.pointer(k).and_then(|v| v.as_f64()))
            .collect()
    };
    let frame_before = field("/frame_fit/mean_distance_before");
    let frame_after = field("/frame_fit/mean_distance_after");
    let scales = field("/frame_fit/scale");
    let summary = serde_json::json!({
        "available": true,
        "method": "per pose: TOSCA_r copy (frame fitted by scale + translation ICP), every hi-res \
                   vertex -> nearest TOSCA_r sample (A.vts) -> its mirror sample (A.sym.vts) -> \
                   closest point on the hi-res surface",
        "files": "<name>.mirror: σ(v) on the full-resolution mesh; <name>.sym.loc: σ(v) located \
                  on the simplified mesh; pair (A, B) symmetric truth = symloc_B[orig_A[a]]",
        "meshes_with_truth": sigmas.iter().filter(|s| s.is_some()).count(),
        "meshes_without_truth": missing,
        "frame_fit_mean_distance_before_mean": mean(&frame_before),
        "frame_fit_mean_distance_after_mean": mean(&frame_after),
        "frame_fit_scale_range": [
            scales.iter().copied().fold(f64::INFINITY, f64::min),
            scales.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ],
        "involution_error_mean": mean(&field("/involution_error/mean")),
        "mirror_distance_mean": mean(&field("/mirror_distance/mean")),
        "accuracy_note": "mean Euclidean distance / √area, at each pose's TOSCA_r samples, between \
                          the hi-res self-map and the TOSCA_r .sym.vts truth: own pose = the \
                          self-map built from that pose; other poses = built from another pose of \
                          the class and carried by vertex ids (a cross-validation)",
        "accuracy_own_pose_mean": mean(&all_own),
        "accuracy_other_poses_mean": mean(&all_other),
        "accuracy_per_class": per_class
            .iter()
            .map(|(c, (o, x))| (c.clone(), serde_json::json!({
                "own_pose": mean(o),
                "other_poses": if x.is_empty() { None } else { Some(mean(x)) },
            })))
            .collect::<serde_json::Map<_, _>>(),
    });
    eprintln!(
        "TOSCA: self-map accuracy vs TOSCA_r .sym.vts: own pose {:.4}, other poses {:.4} √area \
         (mean); {} meshes without symmetric truth: {}",
        mean(&all_own),
        mean(&all_other),
        missing.len(),
        missing.join(", ")
    );
    Ok((sigmas, reports, summary))
}

/// SCAPE: one self-map of the SCAPE vertex ids from the SMPL fits of SHREC'19 (see the module
/// docs), carried to every SCAPE mesh.
fn scape_self_maps(
    data: &Path,
    meshes: &[(String, String, PathBuf)],
    full: &[TriMesh],
) -> Result<SelfMaps> {
    let root = data.join("SHREC19");
    let n = meshes.len();
    let template_path = root.join("off").join("44.off");
    if !root.join("names.tsv").exists() || !template_path.exists() {
        return Ok(no_self_maps(
            "SCAPE",
            n,
            format!(
                "SHREC19 (names.tsv, off/44.off) not found in {}",
                data.display()
            ),
        ));
    }
    // the SMPL template's mirror
    let template = meshio::read_mesh(&template_path)?;
    let tunit = template.total_area().sqrt();
    let c = template.centroid();
    let tm = mirror::fit_mirror_plane(
        template.positions(),
        mirror::MirrorPlane {
            normal: [1.0, 0.0, 0.0],
            offset: c[0],
        },
        10,
    )?;
    eprintln!(
        "SCAPE: SMPL template mirror plane n = {:?}, offset {:.6}: mean reflection-to-vertex \
         distance {:.5} √area, involution exact on {:.1} % of vertices, mean error {:.5} √area",
        tm.plane.normal,
        tm.plane.offset,
        tm.mean_reflection_distance / tunit,
        100.0 * tm.involution_exact,
        tm.involution_mean / tunit
    );
    // the SHREC'19 copies of SCAPE meshes and their SMPL fits
    let names = std::fs::read_to_string(root.join("names.tsv"))?;
    let mut fits: Vec<(String, usize, Vec<u32>)> = Vec::new();
    let mut checks = Vec::new();
    for line in names.lines() {
        let mut t = line.split('\t');
        let (Some(id), Some(name)) = (t.next(), t.next()) else {
            continue;
        };
        let (id, name) = (id.trim(), name.trim());
        let Some(j) = meshes.iter().position(|m| m.0 == name) else {
            continue;
        };
        let sh = meshio::read_mesh(root.join("off").join(format!("{id}.off")))?;
        if sh.n_vertices() != full[j].n_vertices() {
            checks.push(
                serde_json::json!({"id": id, "name": name, "same_vertices": false,
                "reason": "vertex counts differ"}),
            );
            continue;
        }
        // same vertices in the same order up to a similarity: every edge's length ratio equal
        let ratios: Vec<f64> = full[j]
            .topology()
            .edges()
            .iter()
            .map(|&[a, b]| sh.edge_length(a, b) / full[j].edge_length(a, b).max(f64::MIN_POSITIVE))
            .collect();
        // (SHREC'19 coordinates are rounded to 1e-6: compare absolute length deviations)
        let rmean = mean(&ratios);
        let sh_unit = sh.total_area().sqrt();
        let spread = full[j]
            .topology()
            .edges()
            .iter()
            .map(|&[a, b]| (sh.edge_length(a, b) - rmean * full[j].edge_length(a, b)).abs())
            .fold(0.0, f64::max)
            / sh_unit;
        let same = spread < 1e-4;
        checks.push(
            serde_json::json!({"id": id, "name": name, "same_vertices": same,
            "edge_length_ratio": rmean, "edge_length_max_deviation_over_sqrt_area": spread}),
        );
        eprintln!(
            "SCAPE: SHREC19 {id} = {name}: edge-length ratio {rmean:.6}, largest edge-length \
             deviation {spread:.2e} √area ({})",
            if same {
                "same vertices"
            } else {
                "different, not used"
            }
        );
        if !same {
            continue;
        }
        let smpl = meshio::gt::read_vts(
            root.join("smpl").join(format!("{id}.smpl.vts")),
            sh.n_vertices(),
        )?;
        if smpl.len() != template.n_vertices() {
            bail!(
                "SHREC19 smpl/{id}.smpl.vts has {} lines for a template of {} vertices",
                smpl.len(),
                template.n_vertices()
            );
        }
        fits.push((format!("{id} ({name})"), j, smpl));
    }
    if fits.is_empty() {
        return Ok(no_self_maps(
            "SCAPE",
            n,
            "no SHREC19 copy of a SCAPE mesh".into(),
        ));
    }
    // every fit's self-map of the SCAPE ids, evaluated on the reference mesh
    let r = fits[0].1;
    let rmesh = &full[r];
    let rloc = SurfaceLocator::new(rmesh);
    let unit = rmesh.total_area().sqrt();
    let xr = rmesh.positions();
    let mut fit_maps: Vec<Vec<SurfacePoint>> = Vec::new();
    for (_, _, smpl) in &fits {
        let sm = SampledMirror::new(
            (0..smpl.len()).map(|k| (xr[smpl[k] as usize], xr[smpl[tm.map[k] as usize] as usize])),
        )?;
        fit_maps.push(mirror::dense_self_map(rmesh, &rloc, |p| sm.image(p))?);
    }
    let tol = 0.05 * unit;
    let sigma_r = (0..rmesh.n_vertices())
        .map(|v| {
            let cands: Vec<[f64; 3]> = fit_maps
                .iter()
                .map(|m| rmesh.point_position(&m[v]))
                .collect();
            let c = mirror::consensus(&cands, tol).context("no candidates")?;
            rloc.closest(c).map(|q| q.0).context("mesh has no faces")
        })
        .collect::<Result<Vec<SurfacePoint>>>()?;
    let mut fit_reports = Vec::new();
    for (k, (label, _, _)) in fits.iter().enumerate() {
        let d: Vec<f64> = (0..rmesh.n_vertices())
            .map(|v| {
                vec3::dist(
                    rmesh.point_position(&fit_maps[k][v]),
                    rmesh.point_position(&sigma_r[v]),
                )
            })
            .collect();
        let mut vs_others = serde_json::Map::new();
        for (l, (other, _, _)) in fits.iter().enumerate() {
            if l != k {
                let e: Vec<f64> = (0..rmesh.n_vertices())
                    .map(|v| {
                        vec3::dist(
                            rmesh.point_position(&fit_maps[k][v]),
                            rmesh.point_position(&fit_maps[l][v]),
                        )
                    })
                    .collect();
                vs_others.insert(other.clone(), serde_json::json!(Stats::of(&e, unit)));
            }
        }
        let inv = Stats::of(&mirror::involution_errors(rmesh, &fit_maps[k]), unit);
        eprintln!(
            "SCAPE: self-map from SHREC19 {label}: involution error mean {:.4}, distance to the \
             average {:.4} √area",
            inv.mean,
            Stats::of(&d, unit).mean
        );
        fit_reports.push(serde_json::json!({
            "fit": label,
            "involution_error": inv,
            "distance_to_average": Stats::of(&d, unit),
            "distance_to_other_fits": vs_others,
        }));
    }
    let inv_r = Stats::of(&mirror::involution_errors(rmesh, &sigma_r), unit);
    let dist_r = Stats::of(&mirror::mirror_distances(rmesh, &sigma_r), unit);
    eprintln!(
        "SCAPE: averaged self-map on {}: involution error mean {:.4} (p95 {:.4}), |σ(x) − x| mean {:.3} √area",
        meshes[r].0, inv_r.mean, inv_r.p95, dist_r.mean
    );
    // carried to every SCAPE mesh by vertex ids
    let mut sigmas = Vec::with_capacity(n);
    let mut reports = Vec::with_capacity(n);
    for (b, mesh) in full.iter().enumerate() {
        let loc = SurfaceLocator::new(mesh);
        let ub = mesh.total_area().sqrt();
        let sigma = if b == r {
            sigma_r.clone()
        } else {
            sigma_r
                .iter()
                .map(|p| {
                    let x = meshio::gt::same_id_position(p, rmesh.faces(), mesh.positions())?;
                    loc.closest(x).map(|q| q.0).context("mesh has no faces")
                })
                .collect::<Result<Vec<SurfacePoint>>>()?
        };
        reports.push(serde_json::json!({
            "available": true,
            "source": format!("the SCAPE self-map of {} carried by vertex ids", meshes[r].0),
            "involution_error": Stats::of(&mirror::involution_errors(mesh, &sigma), ub),
            "mirror_distance": Stats::of(&mirror::mirror_distances(mesh, &sigma), ub),
        }));
        sigmas.push(Some(sigma));
    }
    let field = |k: &str| -> Vec<f64> {
        reports
            .iter()
            .filter_map(|r| r.pointer(k).and_then(|v| v.as_f64()))
            .collect()
    };
    let summary = serde_json::json!({
        "available": true,
        "method": "SMPL template (SHREC19 44) mirror: plane fitted from x = const, template vertex \
                   -> vertex nearest its reflection; per SHREC19 copy of a SCAPE mesh, SCAPE vertex \
                   -> nearest template sample (smpl.vts, on the reference mesh) -> its mirror \
                   sample; the fits averaged (mirror::consensus, tolerance 0.05 √area) and located \
                   on the reference mesh; carried to every SCAPE mesh by vertex ids and located \
                   on its full-resolution surface",
        "files": "<name>.mirror: σ(v) on the full-resolution mesh; <name>.sym.loc: σ(v) located \
                  on the simplified mesh; pair (A, B) symmetric truth = symloc_B[orig_A[a]]",
        "reference_mesh": meshes[r].0,
        "template": {
            "vertices": template.n_vertices(),
            "plane_normal": tm.plane.normal,
            "plane_offset": tm.plane.offset,
            "mean_reflection_to_vertex_distance": tm.mean_reflection_distance / tunit,
            "involution_exact_share": tm.involution_exact,
            "involution_error_mean": tm.involution_mean / tunit,
        },
        "shrec19_copies": checks,
        "fits": fit_reports,
        "reference_involution_error": inv_r,
        "reference_mirror_distance": dist_r,
        "involution_error_mean": mean(&field("/involution_error/mean")),
        "mirror_distance_mean": mean(&field("/mirror_distance/mean")),
    });
    Ok((sigmas, reports, summary))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn data_or_skip(what: &str) -> Option<PathBuf> {
        let d = crate::default_data();
        if d.join(what).exists() {
            Some(d)
        } else {
            eprintln!("skipping: {} not found", d.join(what).display());
            None
        }
    }

    fn load(
        data: &Path,
        ds: &str,
        keep: &[&str],
    ) -> (Vec<(String, String, PathBuf)>, Vec<TriMesh>) {
        let meshes: Vec<_> = list_meshes(data, ds)
            .unwrap()
            .into_iter()
            .filter(|m| keep.contains(&m.0.as_str()))
            .collect();
        let full = meshes
            .iter()
            .map(|m| meshio::read_mesh(&m.2).unwrap())
            .collect();
        (meshes, full)
    }

    #[test]
    fn tosca_self_maps_are_involutive_mirrors_that_match_tosca_r() {
        let Some(data) = data_or_skip("TOSCA_r") else {
            return;
        };
        let keep = ["centaur0", "centaur2", "wolf0", "wolf1", "gorilla5"];
        let (meshes, full) = load(&data, "TOSCA", &keep);
        assert_eq!(meshes.len(), keep.len());
        let (sigmas, reports, summary) = tosca_self_maps(&data, &meshes, &full).unwrap();
        // gorilla has no TOSCA_r copy, so no symmetric truth
        let g = meshes.iter().position(|m| m.0 == "gorilla5").unwrap();
        assert!(sigmas[g].is_none());
        assert_eq!(reports[g]["available"], false);
        assert_eq!(summary["meshes_without_truth"][0], "gorilla5");
        for (i, r) in reports.iter().enumerate() {
            if i == g {
                continue;
            }
            assert_eq!(sigmas[i].as_ref().unwrap().len(), full[i].n_vertices());
            // TOSCA_r is in the hi-res frame (wolf was not remeshed: distance 0)
            let f = &r["frame_fit"];
            assert!(f["mean_distance_before"].as_f64().unwrap() < 0.005, "{r}");
            assert!((f["scale"].as_f64().unwrap() - 1.0).abs() < 0.002, "{r}");
            let inv = r["involution_error"]["mean"].as_f64().unwrap();
            let far = r["mirror_distance"]["mean"].as_f64().unwrap();
            let own = r["accuracy_own_pose_mean"].as_f64().unwrap();
            let other = r["accuracy_other_poses_mean"].as_f64().unwrap();
            assert!(inv < 0.015, "{r}");
            assert!(far > 0.08, "{r}");
            assert!(own < 0.006 && other < 0.012, "{r}");
        }
    }

    #[test]
    fn scape_self_map_from_smpl_is_an_involutive_mirror() {
        let Some(data) = data_or_skip("SHREC19") else {
            return;
        };
        let (meshes, full) = load(
            &data,
            "SCAPE",
            &["mesh000", "mesh012", "mesh014", "mesh030"],
        );
        assert_eq!(meshes.len(), 4);
        let (sigmas, reports, summary) = scape_self_maps(&data, &meshes, &full).unwrap();
        assert!(sigmas.iter().all(|s| s.is_some()));
        let t = &summary["template"];
        assert!(t["involution_exact_share"].as_f64().unwrap() > 0.9, "{t}");
        assert!(
            t["mean_reflection_to_vertex_distance"].as_f64().unwrap() < 0.005,
            "{t}"
        );
        for c in summary["shrec19_copies"].as_array().unwrap() {
            assert_eq!(c["same_vertices"], true, "{c}");
        }
        for f in summary["fits"].as_array().unwrap() {
            assert!(
                f["distance_to_average"]["mean"].as_f64().unwrap() < 0.03,
                "{f}"
            );
        }
        for r in &reports {
            assert!(
                r["involution_error"]["mean"].as_f64().unwrap() < 0.02,
                "{r}"
            );
            assert!(r["mirror_distance"]["mean"].as_f64().unwrap() > 0.15, "{r}");
        }
    }
}
