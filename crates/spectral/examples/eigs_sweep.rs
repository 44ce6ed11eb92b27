//! Parameter sweep of the Lanczos eigensolver (block size, basis size, restart keep), runs
//! interleaved so that machine noise hits every configuration alike:
//! `cargo run --release -p spatialmaps-spectral --example eigs_sweep -- RUNS K b:m:keep ... -- MESH.off ...`
//! (`m` or `keep` may be `-` for the default). Meshes are read with `meshio::read_mesh` and scaled
//! to unit area, the cotangent Laplacian is built as the pipeline does (its build time is
//! printed), then for every mesh and config it prints the median solve time over RUNS runs
//! (`Par::Seq`, the defaults otherwise) and the median of every phase of
//! [`spectral::EigStats`]: factorization (with the symbolic analysis), inertia check, block
//! solves, orthogonalization, Rayleigh–Ritz (with the backward-error predictions), restart
//! compression and Ritz vectors, explicit residual verification.

use spectral::{EigMethod, EigOptions, EigSolver, Laplacian, LaplacianKind};

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let sep = args.iter().position(|a| a == "--").unwrap_or(args.len());
    let runs: usize = args.first().map_or(Ok(5), |s| s.parse())?;
    let k: usize = args.get(1).map_or(Ok(128), |s| s.parse())?;
    let cfgs: Vec<(usize, Option<usize>, Option<usize>)> = args[2..sep]
        .iter()
        .map(|c| {
            let p: Vec<&str> = c.split(':').collect();
            let opt = |i: usize| p.get(i).and_then(|s| s.parse().ok());
            (opt(0).unwrap_or(8), opt(1), opt(2))
        })
        .collect();
    let mut laps = Vec::new();
    for path in &args[(sep + 1).min(args.len())..] {
        let mesh = meshio::read_mesh(path)?.normalized()?.0;
        let mut build = Vec::new();
        for _ in 0..runs {
            let t = std::time::Instant::now();
            let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent)?;
            build.push(t.elapsed().as_secs_f64());
            std::hint::black_box(&lap);
        }
        build.sort_by(f64::total_cmp);
        println!(
            "{path}: Laplacian::new median {:.1} ms",
            1e3 * build[build.len() / 2]
        );
        laps.push((
            path.clone(),
            Laplacian::new(&mesh, LaplacianKind::Cotangent)?,
        ));
    }
    let mut times = vec![vec![Vec::new(); cfgs.len()]; laps.len()];
    let mut info = vec![vec![String::new(); cfgs.len()]; laps.len()];
    let mut stages = vec![vec![Vec::new(); cfgs.len()]; laps.len()];
    for _ in 0..runs {
        for (li, (_, lap)) in laps.iter().enumerate() {
            for (ci, &(b, m, keep)) in cfgs.iter().enumerate() {
                let opts = EigOptions {
                    method: EigMethod::Lanczos,
                    block_size: b,
                    basis_size: m,
                    restart_keep: keep,
                    ..Default::default()
                };
                let mut solver = EigSolver::new(opts);
                let t = std::time::Instant::now();
                let basis = solver.solve(lap, k)?;
                times[li][ci].push(t.elapsed().as_secs_f64());
                let st = solver.last_stats().cloned().unwrap_or_default();
                stages[li][ci].push([
                    st.factor_s,
                    st.inertia_s,
                    st.solve_s,
                    st.orth_s,
                    st.rayleigh_ritz_s,
                    st.restart_s,
                    st.verify_s,
                ]);
                info[li][ci] = format!(
                    "restarts {} solves {} reorth {} maxres {:.1e}",
                    st.restarts,
                    st.block_solves,
                    st.reorth_applied,
                    basis.residuals.iter().copied().fold(0.0, f64::max)
                );
            }
        }
    }
    for (li, (path, _)) in laps.iter().enumerate() {
        println!("{path}");
        for (ci, c) in cfgs.iter().enumerate() {
            let t = &mut times[li][ci];
            t.sort_by(f64::total_cmp);
            println!(
                "  b {:2} m {:>4} keep {:>4}: median {:.3} s  [{}]",
                c.0,
                c.1.map_or("-".into(), |x| x.to_string()),
                c.2.map_or("-".into(), |x| x.to_string()),
                t[t.len() / 2],
                info[li][ci]
            );
            let names = [
                "factor", "inertia", "solve", "orth", "rr", "restart", "verify",
            ];
            let med: Vec<String> = (0..names.len())
                .map(|q| {
                    let mut x: Vec<f64> = stages[li][ci].iter().map(|s| s[q]).collect();
                    x.sort_by(f64::total_cmp);
                    format!("{} {:.1}", names[q], 1e3 * x[x.len() / 2])
                })
                .collect();
            println!("      stage medians (ms): {}", med.join(", "));
        }
    }
    Ok(())
}
