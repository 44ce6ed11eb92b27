//! `spatialmaps info MESH [--json]`.
//!
//! Exit status: 0 when the mesh can be used as it is (by `match`, `eigs`, `geodesics`), 1 when
//! it cannot ([`MeshReport::errors`]: out-of-range indices, non-finite coordinates, no faces);
//! the report is printed either way, and one line on standard error says why it cannot.

use std::path::PathBuf;

use anyhow::{Result, bail};
use meshio::{MeshReport, RawMesh};

/// Arguments of `info`.
#[derive(clap::Args)]
pub struct Args {
    /// Mesh file (.off, .ply or .obj).
    mesh: PathBuf,
    /// Print the report as JSON on standard output.
    #[arg(long)]
    json: bool,
}

/// The report as flat JSON: counts at the top level, examples and details below.
pub fn report_json(path: &std::path::Path, r: &MeshReport) -> serde_json::Value {
    serde_json::json!({
        "file": path.display().to_string(),
        "vertices": r.vertices,
        "faces": r.faces,
        "edges": r.edges,
        "area": r.area,
        "bbox_diagonal": r.bbox_diagonal,
        "boundary_edges": r.boundary_edges.count,
        "boundary_loops": r.boundary_loops,
        "components": r.components,
        "component_sizes": r.component_sizes,
        "non_manifold_edges": r.non_manifold_edges.count,
        "non_manifold_vertices": r.non_manifold_vertices.count,
        "degenerate_faces": r.degenerate_faces.count,
        "duplicate_faces": r.duplicate_faces.count,
        "unreferenced_vertices": r.unreferenced_vertices.count,
        "non_finite_vertices": r.non_finite_vertices.count,
        "out_of_range_faces": r.out_of_range_faces.count,
        "inconsistently_oriented_edges": r.inconsistently_oriented_edges.count,
        "polygons_triangulated": r.polygons_triangulated,
        "min_angle_degrees": r.min_angle_degrees,
        "duplicate_vertices": r.duplicate_vertices.count,
        "clean": r.is_clean(),
        "usable": r.is_usable(),
        "errors": r.errors(),
        "suggests_robust_laplacian": r.suggests_robust_laplacian(),
        "details": r,
    })
}

/// The vertex count below which `match` refuses a mesh with its default settings (it computes
/// this many eigenfunctions per shape).
pub fn default_min_vertices() -> usize {
    fmap::PipelineOptions::default().n_eigen
}

/// Hints that fit what the report found, for humans (each a full sentence).
pub fn hints(raw: &RawMesh, r: &MeshReport) -> Vec<String> {
    let mut out = Vec::new();
    let n = raw.positions.len() as i64;
    if r.out_of_range_faces.count > 0 {
        let min = raw.faces.iter().flatten().copied().min().unwrap_or(0);
        let max = raw.faces.iter().flatten().copied().max().unwrap_or(0);
        if raw.format != meshio::Format::Obj && min >= 1 && max == n {
            out.push(format!(
                "the indices run from 1 to {n}: the file looks 1-based, but {} indices are \
                 0-based; subtract 1 from every index (or re-export the mesh)",
                format_name(raw.format)
            ));
        } else {
            out.push(format!(
                "faces refer to vertices the file does not have (indices {min}..={max}, {n} \
                 vertices): the vertex list is truncated or the face indices are wrong; \
                 re-export the mesh"
            ));
        }
    }
    if r.non_finite_vertices.count > 0 {
        out.push(
            "NaN or infinite coordinates: fix or delete those vertices (and their faces) in \
             the tool that wrote the file"
                .to_string(),
        );
    }
    if r.vertices > 0 && r.faces == r.out_of_range_faces.count {
        out.push(
            "without faces this is a point cloud: matching needs a triangle mesh (reconstruct \
             a surface first)"
                .to_string(),
        );
    }
    if !r.is_usable() {
        return out;
    }
    if r.removable_count() > 0 {
        out.push(
            "`spatialmaps match` refuses degenerate or duplicate faces and unreferenced \
             vertices; `--on-bad-mesh repair` removes them, with the map still on this file's \
             vertex ids"
                .to_string(),
        );
    }
    if r.duplicate_vertices.count > 0 {
        out.push(
            "duplicate vertices are matched as they are unless they cut the mesh into pieces; \
             `match --on-bad-mesh repair` welds them"
                .to_string(),
        );
    }
    if r.components > 1 {
        let kept = r.component_sizes.first().copied().unwrap_or(0);
        out.push(format!(
            "{} components: `spatialmaps match` matches the largest ({kept} of {} vertices) \
             and gives the vertices of the others the map of their nearest vertex in it",
            r.components, r.vertices
        ));
    }
    let matched = if r.components > 1 {
        r.component_sizes.first().copied().unwrap_or(0)
    } else {
        r.vertices - r.unreferenced_vertices.count
    };
    let need = default_min_vertices();
    if matched < need {
        out.push(format!(
            "too small to match with the default settings: {matched} vertices, but matching \
             computes {need} eigenfunctions per shape and needs at least that many vertices; \
             use a finer mesh, or fewer eigenfunctions with `match --config` \
             (e.g. {{\"n_eigen\": {m}, \"k\": {m}, \"zoomout_k_final\": {m}}})",
            m = matched.clamp(1, need)
        ));
    }
    if r.suggests_robust_laplacian() {
        out.push(format!(
            "the cotangent Laplacian is at risk here ({}): `eigs --robust` uses the robust \
             one; `match` switches to it by itself when the cotangent one is unusable and says \
             so in report.json",
            robust_reasons(r)
        ));
    }
    out
}

fn robust_reasons(r: &MeshReport) -> String {
    let mut why = Vec::new();
    if r.non_manifold_edges.count > 0 {
        why.push("non-manifold edges".to_string());
    }
    if r.non_manifold_vertices.count > 0 {
        why.push("non-manifold vertices".to_string());
    }
    if r.degenerate_faces.count > 0 {
        why.push("degenerate faces".to_string());
    }
    if r.min_angle_degrees < 1.0 {
        why.push(format!("angles down to {:.2e}°", r.min_angle_degrees));
    }
    why.join(", ")
}

fn format_name(f: meshio::Format) -> &'static str {
    match f {
        meshio::Format::Off => "OFF",
        meshio::Format::Ply => "PLY",
        meshio::Format::Obj => "OBJ",
    }
}

/// Runs `info`: prints the report (text or JSON), then fails (exit 1, one line on standard
/// error) when the mesh cannot be used as it is.
pub fn run(a: Args, quiet: bool) -> Result<()> {
    let raw = meshio::read_raw(&a.mesh)?;
    let r = MeshReport::of_raw(&raw);
    let hints = hints(&raw, &r);
    if a.json {
        let mut v = report_json(&a.mesh, &r);
        v["hints"] = serde_json::json!(hints);
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else if !quiet {
        println!("{}", a.mesh.display());
        println!(
            "  {} vertices, {} faces, {} edges, area {:.6}, bbox diagonal {:.6}",
            r.vertices, r.faces, r.edges, r.area, r.bbox_diagonal
        );
        println!(
            "  {} component(s) {:?}, {} boundary edge(s) in {} loop(s), min angle {:.2}°",
            r.components,
            r.component_sizes,
            r.boundary_edges.count,
            r.boundary_loops,
            r.min_angle_degrees
        );
        let mut problems = r.problems();
        if r.vertices > 0 && r.faces == r.out_of_range_faces.count {
            problems.push("no faces".to_string());
        }
        if problems.is_empty() {
            println!("  clean: no problems found");
        } else {
            for p in problems {
                println!("  problem: {p}");
            }
        }
        for h in &hints {
            println!("  hint: {h}");
        }
    }
    let errors = r.errors();
    if !errors.is_empty() {
        bail!(
            "{}: cannot be used as it is: {}",
            a.mesh.display(),
            errors.join("; ")
        );
    }
    Ok(())
}
