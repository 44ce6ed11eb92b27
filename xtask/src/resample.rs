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

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use kiddo::SquaredEuclidean;
use meshio::{MeshReport, RepairOptions, SurfaceLocator, SurfacePoint, TriMesh};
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
}

#[derive(Serialize)]
struct PairEntry {
    source: String,
    target: String,
    quantization_floor_mean: f64,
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
            3 * target_faces,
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
            });
            full.push(m);
            simp.push(s);
            origs.push(orig);
            locs.push(pts);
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
                let floor: f64 = origs[i]
                    .iter()
                    .map(|&v| {
                        let x = tgt.point_position(&locs[j][v as usize]);
                        tree.query(&x)
                            .nearest_one::<SquaredEuclidean<f64>>()
                            .execute()
                            .distance
                            .sqrt()
                    })
                    .sum::<f64>()
                    / origs[i].len() as f64
                    / sqrt_area;
                pairs.push(PairEntry {
                    source: meshes[i].0.clone(),
                    target: meshes[j].0.clone(),
                    quantization_floor_mean: floor,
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
        });
        meshio::write_atomic(
            &out.join("manifest.json"),
            serde_json::to_string_pretty(&manifest)?.as_bytes(),
        )?;
        let mean_floor = pairs.iter().map(|p| p.quantization_floor_mean).sum::<f64>()
            / pairs.len().max(1) as f64;
        eprintln!(
            "{ds}: {} meshes, {} ordered pairs, mean quantization floor {:.4}; written to {}",
            meshes.len(),
            pairs.len(),
            mean_floor,
            out.display()
        );
    }
    Ok(())
}
