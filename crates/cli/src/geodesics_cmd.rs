//! `spatialmaps geodesics MESH --source V [--radius R] --out FILE`.

use std::path::PathBuf;

use anyhow::Result;
use meshio::SurfacePoint;

/// Arguments of `geodesics`.
#[derive(clap::Args)]
pub struct Args {
    /// Mesh file (.off, .ply or .obj).
    mesh: PathBuf,
    /// Source vertex (0-based); repeat for several sources (distance to the nearest).
    #[arg(long, required = true)]
    source: Vec<u32>,
    /// Stop at this distance, in the mesh's own units (farther vertices get `inf`).
    #[arg(long)]
    radius: Option<f64>,
    /// Output file: one distance per vertex per line, in the mesh's units (`inf` = unreachable).
    #[arg(long)]
    out: PathBuf,
}

/// Runs `geodesics`.
pub fn run(a: Args, quiet: bool) -> Result<()> {
    let mesh = meshio::read_mesh(&a.mesh)?;
    let sources: Vec<SurfacePoint> = a.source.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
    let t0 = std::time::Instant::now();
    let d = geodesics::distances(&mesh, &sources, a.radius)?;
    let mut s = String::with_capacity(24 * d.len());
    for x in &d {
        if x.is_finite() {
            s.push_str(&format!("{x:?}\n"));
        } else {
            s.push_str("inf\n");
        }
    }
    meshio::write_atomic(&a.out, s.as_bytes())?;
    if !quiet {
        let reached = d.iter().filter(|x| x.is_finite()).count();
        eprintln!(
            "{reached} of {} vertices reached in {:.3} s; written to {}",
            d.len(),
            t0.elapsed().as_secs_f64(),
            a.out.display()
        );
    }
    Ok(())
}
