//! Writes the default Lanczos eigenbasis of a unit-area mesh to a file, to compare two builds:
//! `cargo run --release -p spatialmaps-spectral --example eigs_dump -- MESH.off OUT.bin [k]`
//! (little-endian f64: n, k, eigenvalues, residuals, then Φ column-major; times the solve).
//! With a third path `OTHER.bin` it instead compares OUT.bin with OTHER.bin (max relative
//! eigenvalue difference, min |⟨φ_a, φ_b⟩_M| over pairs whose eigenvalue gap is > 1e-6 relative).

use spectral::{EigOptions, Laplacian, LaplacianKind, eigs};

fn read(path: &str) -> anyhow::Result<(usize, usize, Vec<f64>)> {
    let bytes = std::fs::read(path)?;
    let v: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
        .collect();
    Ok((v[0] as usize, v[1] as usize, v[2..].to_vec()))
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    anyhow::ensure!(
        args.len() >= 2,
        "usage: eigs_dump MESH.off OUT.bin [k | OTHER.bin]"
    );
    let mesh = meshio::read_mesh(&args[0])?.normalized()?.0;
    let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent)?;
    if let Some(other) = args.get(2).filter(|s| s.ends_with(".bin")) {
        let (n, k, a) = read(&args[1])?;
        let (n2, k2, b) = read(other)?;
        anyhow::ensure!(n == n2 && k == k2, "different sizes");
        let (la, lb) = (&a[..k], &b[..k]);
        let rel = (0..k)
            .map(|i| (la[i] - lb[i]).abs() / la[i].abs().max(1e-300))
            .skip(1)
            .fold(0.0f64, f64::max);
        let abs0 = (la[0] - lb[0]).abs();
        let (pa, pb) = (&a[2 * k..], &b[2 * k..]);
        let mut worst: f64 = 1.0;
        let mut identical = 0;
        for j in 0..k {
            let gap = |i: usize| (la[i] - la[j]).abs() / la[j].abs().max(1.0);
            if (j > 0 && gap(j - 1) < 1e-6) || (j + 1 < k && gap(j + 1) < 1e-6) {
                continue;
            }
            let d: f64 = (0..n)
                .map(|i| pa[j * n + i] * pb[j * n + i] * lap.mass[i])
                .sum();
            worst = worst.min(d);
            if pa[j * n..(j + 1) * n] == pb[j * n..(j + 1) * n] {
                identical += 1;
            }
        }
        let ra = a[k..2 * k].iter().copied().fold(0.0, f64::max);
        let rb = b[k..2 * k].iter().copied().fold(0.0, f64::max);
        println!(
            "max rel eigenvalue diff (j ≥ 1) {rel:.2e}, |λ0 diff| {abs0:.2e}, min <φa,φb>_M (signed) {worst:.15}, bit-identical columns {identical}/{k}, max residual {ra:.2e} vs {rb:.2e}"
        );
        return Ok(());
    }
    let k: usize = args.get(2).map_or(Ok(128), |s| s.parse())?;
    let t = std::time::Instant::now();
    let b = eigs(&lap, k, &EigOptions::default())?;
    println!("{}: {:.3} s", args[0], t.elapsed().as_secs_f64());
    let mut out: Vec<f64> = vec![b.n() as f64, k as f64];
    out.extend(&b.eigenvalues);
    out.extend(&b.residuals);
    for j in 0..k {
        out.extend(b.vectors.col(j).iter());
    }
    let bytes: Vec<u8> = out.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(&args[1], bytes)?;
    Ok(())
}
