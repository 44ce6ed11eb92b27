//! `cargo xtask make-partial`: SHREC'16-style partial shapes ("cuts" and "holes") built from the
//! shared full-resolution TOSCA classes, with exact sub-vertex ground truth.
//!
//! Per class the **null** (whole) shape is its lowest pose (pose 0; gorilla, which has no pose 0,
//! uses its lowest, 5). From every other pose of the class `--per-pose` cuts shapes and as many
//! holes shapes are cut out of the **full-resolution** mesh:
//!
//! - **cuts**: one or two planar cuts (each with probability ½; plane normals uniform on the
//!   sphere, offsets chosen on the area-weighted quantiles so the kept side has the drawn share),
//!   the largest connected piece kept; accepted when it holds 40–90 % of the area (drawn
//!   uniformly in 45–85 %, redrawn up to 200 times otherwise).
//! - **holes**: 3–6 geodesic balls (fast marching from random vertices) removed, each ball's
//!   radius modulated along the surface by a smooth random field (a sum of four random plane
//!   waves, ±35 %) so the boundaries are irregular; a common radius scale is found by bisection
//!   so that the drawn share (60–90 %) is left; the largest connected piece kept, accepted in
//!   60–90 %.
//!
//! Every part and every null shape is then simplified **independently** with the same
//! quadric-error simplifier as `cargo xtask resample` ([`crate::resample::simplify`]: the
//! simplified vertices are a subset of the full-resolution ones), the null to `--whole-vertices`
//! and each part to `--part-vertices` (so the two are triangulated differently, as in SHREC'16).
//! Ground truth: a simplified part vertex *is* full-resolution vertex i of its pose; vertex i of
//! the pose and vertex i of the null are the same point (TOSCA's same-id correspondence); that
//! point is located on the simplified null by an exact closest-point query (face + barycentric
//! weights). The true covered region of the whole: the simplified null vertices whose
//! full-resolution vertex belongs to the kept piece.
//!
//! The output follows the SHREC'16 Partial Correspondence layout, so `bench-partial` reads both
//! the same way (`--layout shrec16`):
//!
//! - `null/<class>.off` (+ `.orig`: line a = full-resolution id of simplified vertex a);
//! - `cuts/cuts_<class>_shape_<k>.off`, `.baryc_gt` (line a = **1-based** face of the simplified
//!   null and three barycentric weights, the SHREC'16 format), `.orig`, `.region` (line w = 1 when
//!   null vertex w is covered by the part, else 0; not in SHREC'16); likewise `holes/holes_…`;
//! - `manifest.json`: seed, settings, and per part its class, source pose, kind, number of cuts
//!   or holes, area share (of the full-resolution pose), vertex counts, boundary loops.
//!
//! Deterministic: one SplitMix64 stream per (class, pose, kind, copy), seeded from `--seed`.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use meshio::{MeshReport, RepairOptions, SurfaceLocator, SurfacePoint, TriMesh, vec3};
use serde::Serialize;

/// Arguments of `make-partial`.
#[derive(clap::Args)]
pub struct Args {
    /// Data folder holding `TOSCA/` (default ../shared/data).
    #[arg(long)]
    data: Option<PathBuf>,
    /// Output folder (receives null/, cuts/, holes/, manifest.json).
    #[arg(long)]
    out: PathBuf,
    /// Vertices of every simplified null (whole) shape.
    #[arg(long, default_value_t = 4000)]
    whole_vertices: usize,
    /// Vertices of every simplified part.
    #[arg(long, default_value_t = 3000)]
    part_vertices: usize,
    /// Cuts shapes and holes shapes made from every non-null pose.
    #[arg(long, default_value_t = 2)]
    per_pose: usize,
    /// Seed of the random cuts and holes.
    #[arg(long, default_value_t = 15)]
    seed: u64,
    /// Classes (default: every TOSCA class).
    #[arg(long, value_delimiter = ',')]
    classes: Vec<String>,
}

/// SplitMix64: a small, fast, well-mixed deterministic generator.
pub struct Rng(u64);

impl Rng {
    /// A stream from a seed and a label (class, pose, kind, copy).
    pub fn new(seed: u64, label: &str) -> Rng {
        let mut h = seed ^ 0x243F_6A88_85A3_08D3;
        for b in label.bytes() {
            h = (h ^ b as u64).wrapping_mul(0x100_0000_01B3);
        }
        Rng(h)
    }
    /// Next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [a, b).
    pub fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.uniform()
    }
    /// A uniformly distributed unit vector.
    pub fn direction(&mut self) -> [f64; 3] {
        loop {
            let v = [
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
                self.range(-1.0, 1.0),
            ];
            let n = vec3::norm(v);
            if n > 1e-3 && n <= 1.0 {
                return vec3::scale(v, 1.0 / n);
            }
        }
    }
}

/// The kind of a partial shape.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Kind {
    /// Planar cuts.
    Cuts,
    /// Geodesic holes.
    Holes,
}

impl Kind {
    /// `cuts` / `holes`.
    pub fn name(self) -> &'static str {
        match self {
            Kind::Cuts => "cuts",
            Kind::Holes => "holes",
        }
    }
}

/// A piece of a full-resolution mesh: its faces and area share.
pub struct Piece {
    /// The piece as a mesh (largest component, unreferenced vertices removed).
    pub mesh: TriMesh,
    /// `vertex_map[a]` = full-resolution vertex of piece vertex a.
    pub vertex_map: Vec<u32>,
    /// Area of the piece / area of the full mesh.
    pub share: f64,
    /// Cuts or holes actually made.
    pub count: usize,
}

/// The largest connected piece of `mesh` made of the faces with `keep[f]`.
fn piece_of(mesh: &TriMesh, keep: &[bool], count: usize) -> Result<Option<Piece>> {
    let faces: Vec<[u32; 3]> = mesh
        .faces()
        .iter()
        .zip(keep)
        .filter(|(_, k)| **k)
        .map(|(f, _)| *f)
        .collect();
    if faces.is_empty() {
        return Ok(None);
    }
    let sub = TriMesh::new(mesh.positions().to_vec(), faces)?;
    let rep = meshio::repair(
        &sub,
        &RepairOptions {
            keep_largest_component: true,
            ..RepairOptions::default()
        },
    )?;
    let share = rep.mesh.total_area() / mesh.total_area();
    Ok(Some(Piece {
        mesh: rep.mesh,
        vertex_map: rep.vertex_map,
        share,
        count,
    }))
}

/// One or two planar cuts of `mesh` keeping 40–90 % of its area (see the module doc).
///
/// # Errors
/// Mesh errors; no acceptable piece in 200 draws.
pub fn make_cuts(mesh: &TriMesh, rng: &mut Rng) -> Result<Piece> {
    let centroids: Vec<[f64; 3]> = (0..mesh.n_faces())
        .map(|f| {
            let c = mesh.face_corners(f);
            vec3::scale(vec3::add(vec3::add(c[0], c[1]), c[2]), 1.0 / 3.0)
        })
        .collect();
    let areas = mesh.face_areas();
    let total: f64 = areas.iter().sum();
    for _ in 0..200 {
        let target = rng.range(0.45, 0.85);
        let cuts = if rng.uniform() < 0.5 { 1 } else { 2 };
        let mut keep = vec![true; mesh.n_faces()];
        // each cut keeps the share target^(1/cuts) of what is left
        let per_cut = target.powf(1.0 / cuts as f64);
        for _ in 0..cuts {
            let n = rng.direction();
            let mut proj: Vec<(f64, f64)> = (0..mesh.n_faces())
                .filter(|&f| keep[f])
                .map(|f| (vec3::dot(n, centroids[f]), areas[f]))
                .collect();
            proj.sort_by(|a, b| a.0.total_cmp(&b.0));
            let left: f64 = proj.iter().map(|p| p.1).sum();
            // the threshold where the area above it is per_cut of what is left
            let mut acc = 0.0;
            let mut thr = proj.first().map_or(0.0, |p| p.0);
            for p in &proj {
                acc += p.1;
                if acc >= (1.0 - per_cut) * left {
                    thr = p.0;
                    break;
                }
            }
            for f in 0..mesh.n_faces() {
                if keep[f] && vec3::dot(n, centroids[f]) < thr {
                    keep[f] = false;
                }
            }
        }
        let kept: f64 = (0..mesh.n_faces())
            .filter(|&f| keep[f])
            .map(|f| areas[f])
            .sum();
        if kept < 0.4 * total {
            continue;
        }
        if let Some(p) = piece_of(mesh, &keep, cuts)?
            && (0.4..=0.9).contains(&p.share)
        {
            return Ok(p);
        }
    }
    bail!("no planar cut kept 40–90 % of the area in 200 draws")
}

/// 3–6 irregular geodesic holes in `mesh` leaving 60–90 % of its area (see the module doc).
///
/// # Errors
/// Mesh and fast-marching errors; no acceptable piece in 50 draws.
pub fn make_holes(mesh: &TriMesh, rng: &mut Rng) -> Result<Piece> {
    let fm = geodesics::FastMarching::new(mesh);
    let areas = mesh.face_areas();
    let total: f64 = areas.iter().sum();
    let sqrt_area = total.sqrt();
    let pos = mesh.positions();
    for _ in 0..50 {
        let target = rng.range(0.6, 0.9);
        let holes = 3 + (rng.next_u64() % 4) as usize;
        let mut fields = Vec::with_capacity(holes);
        for _ in 0..holes {
            let v = (rng.next_u64() % mesh.n_vertices() as u64) as u32;
            let d = fm.distances(&[SurfacePoint::Vertex(v)], None)?;
            let rel = rng.range(0.5, 1.5);
            fields.push((d, rel));
        }
        // smooth random modulation of the radius along the surface: four plane waves
        let waves: Vec<([f64; 3], f64, f64)> = (0..4)
            .map(|_| {
                (
                    rng.direction(),
                    rng.range(2.0, 6.0) / sqrt_area,
                    rng.range(0.0, std::f64::consts::TAU),
                )
            })
            .collect();
        let modulation: Vec<f64> = pos
            .iter()
            .map(|p| {
                let s: f64 = waves
                    .iter()
                    .map(|(n, w, ph)| (w * vec3::dot(*n, *p) + ph).sin())
                    .sum();
                1.0 + 0.35 * s / 4.0
            })
            .collect();
        let removed = |scale: f64| -> Vec<bool> {
            (0..mesh.n_vertices())
                .map(|v| {
                    fields
                        .iter()
                        .any(|(d, rel)| d[v] < scale * rel * modulation[v] * sqrt_area)
                })
                .collect()
        };
        let keep_faces = |gone: &[bool]| -> Vec<bool> {
            mesh.faces()
                .iter()
                .map(|f| !f.iter().any(|&v| gone[v as usize]))
                .collect()
        };
        let kept_share = |keep: &[bool]| -> f64 {
            keep.iter()
                .zip(&areas)
                .filter(|(k, _)| **k)
                .map(|(_, a)| a)
                .sum::<f64>()
                / total
        };
        // bisection on the radius scale (kept share decreases with it)
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..30 {
            let mid = 0.5 * (lo + hi);
            if kept_share(&keep_faces(&removed(mid))) > target {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let keep = keep_faces(&removed(0.5 * (lo + hi)));
        if let Some(p) = piece_of(mesh, &keep, holes)?
            && (0.6..=0.9).contains(&p.share)
        {
            return Ok(p);
        }
    }
    bail!("no set of holes left 60–90 % of the area in 50 draws")
}

/// A TOSCA class: its meshes `(pose number, path)` sorted by pose.
/// A class name and its meshes `(pose number, path)`, sorted by pose.
type Class = (String, Vec<(u32, PathBuf)>);

fn tosca_classes(data: &Path, only: &[String]) -> Result<Vec<Class>> {
    let root = data.join("TOSCA");
    let mut classes: Vec<String> = std::fs::read_dir(&root)
        .with_context(|| root.display().to_string())?
        .filter_map(|e| e.ok())
        .filter(|e| e.path().is_dir())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|c| only.is_empty() || only.contains(c))
        .collect();
    classes.sort();
    let mut out = Vec::new();
    for c in classes {
        let mut poses = Vec::new();
        for e in std::fs::read_dir(root.join(&c))? {
            let p = e?.path();
            if p.extension().is_none_or(|x| x != "off") {
                continue;
            }
            let stem = p.file_stem().unwrap_or_default().to_string_lossy();
            let num: u32 = stem
                .trim_start_matches(|ch: char| !ch.is_ascii_digit())
                .parse()
                .with_context(|| format!("{}: no pose number", p.display()))?;
            poses.push((num, p));
        }
        poses.sort();
        if poses.len() >= 2 {
            out.push((c, poses));
        }
    }
    Ok(out)
}

/// [`crate::resample::simplify`], or the mesh itself (identity ids) when it has no more than
/// about `target` vertices already (wolf: 4344 vertices in full resolution).
fn simplify_to(mesh: &TriMesh, target: usize) -> Result<(TriMesh, Vec<u32>)> {
    if mesh.n_faces() <= 2 * target || mesh.n_vertices() <= target + target / 50 {
        return Ok((mesh.clone(), (0..mesh.n_vertices() as u32).collect()));
    }
    crate::resample::simplify(mesh, target)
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

#[derive(Serialize)]
struct PartEntry {
    name: String,
    kind: Kind,
    class: String,
    pose: u32,
    copy: usize,
    /// cuts or holes made
    count: usize,
    /// area of the kept piece / area of the full-resolution pose
    area_share: f64,
    full_vertices: usize,
    vertices: usize,
    boundary_loops: usize,
    /// share of the null's vertices covered (the true region)
    region_share: f64,
    /// mean distance of the ground-truth points to the simplified null surface / √area (the
    /// error of locating the full-resolution vertex on the simplified null)
    truth_deviation_mean: f64,
}

/// Runs `make-partial`.
pub fn run(a: Args) -> Result<()> {
    let data = a.data.clone().unwrap_or_else(crate::default_data);
    crate::require_data(&data, "TOSCA")?;
    if a.whole_vertices < 100 || a.part_vertices < 100 {
        bail!("--whole-vertices and --part-vertices must be at least 100");
    }
    for d in ["null", "cuts", "holes"] {
        std::fs::create_dir_all(a.out.join(d))?;
    }
    let classes = tosca_classes(&data, &a.classes)?;
    if classes.is_empty() {
        bail!(
            "no TOSCA class with at least two poses in {}",
            data.display()
        );
    }
    let mut parts = Vec::new();
    let mut nulls = Vec::new();
    for (class, poses) in &classes {
        let (null_pose, null_path) = &poses[0];
        let full_null = meshio::read_mesh(null_path)?;
        let (whole, whole_orig) = simplify_to(&full_null, a.whole_vertices)?;
        let whole_area = whole.total_area();
        meshio::write_mesh(&whole, a.out.join("null").join(format!("{class}.off")))?;
        write_lines(
            &a.out.join("null").join(format!("{class}.orig")),
            whole_orig.iter().map(|v| v.to_string()),
        )?;
        let locator = SurfaceLocator::new(&whole);
        let rw = MeshReport::of(&whole);
        nulls.push(serde_json::json!({
            "class": class, "pose": null_pose, "full_vertices": full_null.n_vertices(),
            "vertices": whole.n_vertices(), "boundary_edges": rw.boundary_edges.count,
            "components": rw.components,
        }));
        eprintln!(
            "{class}: null = pose {null_pose}, {} -> {} vertices",
            full_null.n_vertices(),
            whole.n_vertices()
        );
        for (pose, path) in &poses[1..] {
            let full = meshio::read_mesh(path)?;
            if full.n_vertices() != full_null.n_vertices() {
                bail!(
                    "{}: {} vertices, the null shape has {}: no same-id correspondence",
                    path.display(),
                    full.n_vertices(),
                    full_null.n_vertices()
                );
            }
            for kind in [Kind::Cuts, Kind::Holes] {
                for copy in 0..a.per_pose {
                    let label = format!("{class}/{pose}/{}/{copy}", kind.name());
                    let mut rng = Rng::new(a.seed, &label);
                    let piece = match kind {
                        Kind::Cuts => make_cuts(&full, &mut rng),
                        Kind::Holes => make_holes(&full, &mut rng),
                    }
                    .with_context(|| label.clone())?;
                    let (part, orig_in_piece) = simplify_to(&piece.mesh, a.part_vertices)?;
                    let orig: Vec<u32> = orig_in_piece
                        .iter()
                        .map(|&v| piece.vertex_map[v as usize])
                        .collect();
                    let k = parts.len();
                    let name = format!("{}_{class}_shape_{k}", kind.name());
                    let dir = a.out.join(kind.name());
                    let mut dev = 0.0;
                    let mut gt = Vec::with_capacity(orig.len());
                    for &v in &orig {
                        let (sp, d) = locator
                            .closest(full_null.positions()[v as usize])
                            .context("simplified null has no faces")?;
                        dev += d;
                        gt.push(sp);
                    }
                    let mut in_piece = vec![false; full.n_vertices()];
                    for &v in &piece.vertex_map {
                        in_piece[v as usize] = true;
                    }
                    let region: Vec<bool> =
                        whole_orig.iter().map(|&v| in_piece[v as usize]).collect();
                    meshio::write_mesh(&part, dir.join(format!("{name}.off")))?;
                    write_lines(
                        &dir.join(format!("{name}.orig")),
                        orig.iter().map(|v| v.to_string()),
                    )?;
                    write_lines(
                        &dir.join(format!("{name}.baryc_gt")),
                        gt.iter().map(|p| match p {
                            SurfacePoint::Face { face, bary } => {
                                format!("{} {:?} {:?} {:?}", face + 1, bary[0], bary[1], bary[2])
                            }
                            SurfacePoint::Vertex(_) => unreachable!("locator returns faces"),
                        }),
                    )?;
                    write_lines(
                        &dir.join(format!("{name}.region")),
                        region.iter().map(|&r| u8::from(r).to_string()),
                    )?;
                    let loops = part.topology().boundary_loops(part.faces()).len();
                    let entry = PartEntry {
                        name: name.clone(),
                        kind,
                        class: class.clone(),
                        pose: *pose,
                        copy,
                        count: piece.count,
                        area_share: piece.share,
                        full_vertices: piece.mesh.n_vertices(),
                        vertices: part.n_vertices(),
                        boundary_loops: loops,
                        region_share: region.iter().filter(|&&r| r).count() as f64
                            / region.len() as f64,
                        truth_deviation_mean: dev / orig.len() as f64 / whole_area.sqrt(),
                    };
                    eprintln!(
                        "  {name}: pose {pose}, {} {}, {:.0} % of the area, {} vertices, {} \
                         boundary loops",
                        piece.count,
                        kind.name(),
                        100.0 * piece.share,
                        part.n_vertices(),
                        loops
                    );
                    parts.push(entry);
                }
            }
        }
    }
    let manifest = serde_json::json!({
        "generator": "cargo xtask make-partial",
        "seed": a.seed,
        "whole_vertices": a.whole_vertices,
        "part_vertices": a.part_vertices,
        "per_pose": a.per_pose,
        "simplifier": "meshoptimizer simplify (meshopt 0.7), Regularize, vertex subset (as resample)",
        "layout": "SHREC'16 Partial Correspondence: null/<class>.off, {cuts,holes}/<kind>_<class>_shape_<k>.off with .baryc_gt (1-based face of the null, 3 weights); extra: .orig (full-resolution ids), .region (0/1 per null vertex: the true covered region)",
        "cuts": "1 or 2 planar cuts (p = 1/2 each), kept share drawn in [0.45, 0.85], largest piece, accepted in [0.4, 0.9]",
        "holes": "3-6 geodesic balls, radius modulated ±35 % by four random plane waves, common scale by bisection to a kept share drawn in [0.6, 0.9], largest piece, accepted in [0.6, 0.9]",
        "nulls": nulls,
        "parts": parts,
    });
    meshio::write_atomic(
        &a.out.join("manifest.json"),
        serde_json::to_string_pretty(&manifest)?.as_bytes(),
    )?;
    let count = |k: Kind| parts.iter().filter(|p| p.kind == k).count();
    eprintln!(
        "{} cuts and {} holes shapes from {} classes written to {}",
        count(Kind::Cuts),
        count(Kind::Holes),
        classes.len(),
        a.out.display()
    );
    Ok(())
}
