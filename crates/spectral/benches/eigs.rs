//! Criterion benchmark of the eigensolver on generated meshes (no data needed).

use criterion::{Criterion, criterion_group, criterion_main};
use meshio::primitives;
use spectral::{EigMethod, EigOptions, Laplacian, LaplacianKind, eigs};

fn bench(c: &mut Criterion) {
    let opts = EigOptions {
        method: EigMethod::Lanczos,
        ..Default::default()
    };
    let mut g = c.benchmark_group("eigs");
    g.sample_size(10);
    for (name, mesh) in [
        ("icosphere4_n2562_k50", primitives::icosphere(4)),
        ("torus_n10000_k100", primitives::torus(1.0, 0.35, 125, 80)),
    ] {
        let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap();
        let k = if mesh.n_vertices() > 5000 { 100 } else { 50 };
        g.bench_function(name, |b| b.iter(|| eigs(&lap, k, &opts).unwrap()));
    }
    g.bench_function("cotangent_laplacian_torus_n10000", |b| {
        let mesh = primitives::torus(1.0, 0.35, 125, 80);
        b.iter(|| Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
