//! One energy + gradient evaluation (all terms, default options) on synthetic pairs of ≈3k,
//! 12k and 50k vertices: a torus matched to a rotated copy of itself, identity initial map.
//! The support has a resolution-independent number of entries per column, so the time should
//! grow linearly with the vertex count. Run: `RAYON_NUM_THREADS=1 cargo bench -p spatialmaps-coupling
//! --bench energy`.

use std::hint::black_box;

use coupling::{Initialization, Problem, SpatialMapOptions};
use criterion::{Criterion, criterion_group, criterion_main};
use faer::Mat;
use meshio::{TriMesh, primitives};

fn rotated(m: &TriMesh) -> TriMesh {
    let (c, s) = (0.6f64.cos(), 0.6f64.sin());
    m.map_positions(|p| [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]])
        .unwrap()
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("energy_and_gradient");
    group.sample_size(10);
    for &(nu, nv) in &[(75usize, 40usize), (150, 80), (316, 158)] {
        let src = primitives::torus(1.0, 0.35, nu, nv);
        let tgt = rotated(&src);
        let n = src.n_vertices();
        let basis = Mat::<f64>::from_fn(n, 4, |i, j| {
            if j == 0 {
                1.0
            } else {
                src.positions()[i][j - 1]
            }
        });
        let desc = Mat::<f64>::from_fn(n, 3, |i, j| src.positions()[i][j]);
        let cm = Mat::<f64>::identity(4, 4);
        let map: Vec<u32> = (0..n as u32).collect();
        let init = Initialization {
            source_basis: basis.as_ref(),
            target_basis: basis.as_ref(),
            fmap: cm.as_ref(),
            point_map: &map,
            inverse_map: Some(&map),
            source_descriptors: desc.as_ref(),
            target_descriptors: desc.as_ref(),
        };
        let mut problem = Problem::new(&src, &tgt, &init, &SpatialMapOptions::default()).unwrap();
        let u = problem.initial_kernel(&Default::default());
        let mut grad = vec![0.0; u.len()];
        let nnz = problem.pattern.nnz();
        eprintln!(
            "n = {n}: nnz = {nnz} ({:.1} per column), setup {:.2} s (geometry {:.2}, support {:.2}, terms {:.2})",
            nnz as f64 / n as f64,
            problem.timings.geometry + problem.timings.support + problem.timings.terms,
            problem.timings.geometry,
            problem.timings.support,
            problem.timings.terms
        );
        group.bench_function(format!("n={n}"), |b| {
            b.iter(|| black_box(problem.energy.evaluate(black_box(&u), &mut grad)))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
