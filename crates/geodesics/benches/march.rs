//! Timing of fast marching on real meshes (skipped with a message when `../shared/data` is
//! absent):
//! * one full single-source march on the 52k-vertex TOSCA `david0` (solver prebuilt);
//! * the radius-limited balls from every vertex of TOSCA_r `cat0` (~5k vertices) at
//!   R = 5 % of √area, i.e. building [`geodesics::LocalDistances`] (parallel over sources).
//!
//! `cargo bench -p spatialmaps-geodesics --bench march -- --sample-size 10`

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use geodesics::{FastMarching, LocalDistances};
use meshio::SurfacePoint;

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
}

fn bench_march(c: &mut Criterion) {
    let david = data_dir().join("TOSCA/david/david0.off");
    match meshio::read_mesh(&david).ok() {
        Some(mesh) => {
            let fm = FastMarching::new(&mesh);
            let mut ws = fm.workspace();
            c.bench_function("march_full_david0_52k", |b| {
                b.iter(|| {
                    fm.march(&mut ws, &[SurfacePoint::Vertex(0)], None).unwrap();
                    black_box(ws.visited().len())
                })
            });
            c.bench_function("build_solver_david0_52k", |b| {
                b.iter(|| black_box(FastMarching::new(&mesh).n_vertices()))
            });
        }
        None => eprintln!("skipping david0 march: {} not found", david.display()),
    }
    let cat = data_dir().join("TOSCA_r/off/cat0.off");
    match meshio::read_mesh(&cat).ok() {
        Some(mesh) => {
            let fm = FastMarching::new(&mesh);
            let r = 0.05 * mesh.total_area().sqrt();
            let nnz = LocalDistances::from_solver(&fm, r).unwrap().nnz();
            eprintln!(
                "cat0: {} vertices, R = {r:.4}, nnz = {nnz}",
                mesh.n_vertices()
            );
            c.bench_function("local_distances_cat0_R5pct", |b| {
                b.iter(|| black_box(LocalDistances::from_solver(&fm, r).unwrap().nnz()))
            });
        }
        None => eprintln!("skipping cat0 local distances: {} not found", cat.display()),
    }
}

criterion_group!(benches, bench_march);
criterion_main!(benches);
