//! `spatialmaps info MESH [--json]`.

use std::path::PathBuf;

use anyhow::Result;
use meshio::MeshReport;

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
        "clean": r.is_clean(),
        "suggests_robust_laplacian": r.suggests_robust_laplacian(),
        "details": r,
    })
}

/// Runs `info`.
pub fn run(a: Args, quiet: bool) -> Result<()> {
    let raw = meshio::read_raw(&a.mesh)?;
    let r = MeshReport::of_raw(&raw);
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report_json(&a.mesh, &r))?
        );
        return Ok(());
    }
    if quiet {
        return Ok(());
    }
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
    let problems = r.problems();
    if problems.is_empty() {
        println!("  clean: no problems found");
    } else {
        for p in problems {
            println!("  problem: {p}");
        }
    }
    if r.suggests_robust_laplacian() {
        println!("  hint: use the robust Laplacian (--robust) for this mesh");
    }
    Ok(())
}
