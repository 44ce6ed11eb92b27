//! Where the eigensolver's time goes, for tuning:
//! `cargo run --release -p spectral --example eigs_profile -- MESH.off [k] [block] [basis] [keep]`
//! (the mesh is scaled to unit area; prints the per-phase [`spectral::EigStats`]).

use spectral::{EigMethod, EigOptions, EigSolver, Laplacian, LaplacianKind};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        anyhow::bail!("usage: eigs_profile MESH.off [k] [block] [basis] [keep]");
    };
    let k: usize = args.get(1).map_or(Ok(100), |s| s.parse())?;
    let block: usize = args.get(2).map_or(Ok(8), |s| s.parse())?;
    let basis: Option<usize> = args.get(3).map(|s| s.parse()).transpose()?;
    let keep: Option<usize> = args.get(4).map(|s| s.parse()).transpose()?;
    let mesh = meshio::read_mesh(path)?.normalized()?.0;
    let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent)?;
    let opts = EigOptions {
        method: EigMethod::Lanczos,
        block_size: block,
        basis_size: basis,
        restart_keep: keep,
        ..Default::default()
    };
    let mut solver = EigSolver::new(opts);
    let t = std::time::Instant::now();
    let b = solver.solve(&lap, k)?;
    let total = t.elapsed().as_secs_f64();
    println!(
        "n = {}, k = {k}: {total:.3} s, λ_k = {:.6}, max residual {:.2e}, factor nnz {}",
        b.n(),
        b.eigenvalues[k - 1],
        b.residuals.iter().copied().fold(0.0, f64::max),
        solver.symbolic().map_or(0, |s| s.factor_nnz())
    );
    println!("{:#?}", solver.last_stats());
    Ok(())
}
