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
mod self_maps;

use anyhow::{Context, Result, bail};
use kiddo::SquaredEuclidean;
use meshio::{MeshReport, RepairOptions, SurfaceLocator, SurfacePoint, TriMesh, vec3};
use mirror::{SampledMirror, Stats};
use self_maps::{scape_self_maps, tosca_self_maps};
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
