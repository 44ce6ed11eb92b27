//! `spatialmaps eigs MESH --k K [--robust] --json OUT`.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context, Result};
use spectral::{EigOptions, Laplacian, LaplacianKind};

/// Arguments of `eigs`.
#[derive(clap::Args)]
pub struct Args {
    /// Mesh file (.off, .ply or .obj).
    mesh: PathBuf,
    /// Number of eigenpairs (the smallest).
    #[arg(long, default_value_t = 100)]
    k: usize,
    /// Use the robust (intrinsic Delaunay, mollified) Laplacian.
    #[arg(long)]
    robust: bool,
    /// Where to write the JSON result (`-` for standard output).
    #[arg(long)]
    json: PathBuf,
    /// Threads for the factorization and dense kernels (default 1).
    #[arg(long, default_value_t = 1)]
    threads: usize,
}

/// Runs `eigs`.
pub fn run(a: Args, quiet: bool) -> Result<()> {
    let mesh = meshio::read_mesh(&a.mesh)?;
    let t0 = Instant::now();
    let kind = if a.robust {
        LaplacianKind::Robust
    } else {
        LaplacianKind::Cotangent
    };
    let lap = Laplacian::new(&mesh, kind).with_context(|| format!("{}", a.mesh.display()))?;
    let opts = EigOptions {
        par: crate::par(a.threads),
        ..Default::default()
    };
    let basis =
        spectral::eigs(&lap, a.k, &opts).with_context(|| format!("{}", a.mesh.display()))?;
    let seconds = t0.elapsed().as_secs_f64();
    let max_residual = basis.residuals.iter().copied().fold(0.0, f64::max);
    let out = serde_json::json!({
        "file": a.mesh.display().to_string(),
        "n": mesh.n_vertices(),
        "k": basis.k(),
        "laplacian": if a.robust { "robust" } else { "cotangent" },
        "units": "eigenvalues of L φ = λ M φ for the mesh as given (1 / length² of the file's units)",
        "eigenvalues": basis.eigenvalues,
        "max_residual": max_residual,
        "orthonormality_error": basis.orthonormality_error(),
        "seconds": seconds,
    });
    crate::write_json(&a.json, &out)?;
    if !quiet && a.json.as_os_str() != "-" {
        eprintln!(
            "{} eigenpairs of {} ({} vertices) in {seconds:.2} s, max residual {max_residual:.1e}",
            basis.k(),
            a.mesh.display(),
            mesh.n_vertices()
        );
    }
    Ok(())
}
