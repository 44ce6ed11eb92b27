//! Timing of fast marching on real meshes (skipped with a message when `../shared/data` is
//! absent):
//! * one full single-source march on the 52k-vertex TOSCA `david0` (solver prebuilt);
//! * the radius-limited balls from every vertex of TOSCA_r `cat0` (~5k vertices) at
//!   R = 5 % of √area, i.e. building [`geodesics::LocalDistances`] (parallel over sources).
//!
//! `cargo bench -p geodesics --bench march -- --sample-size 10`

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, criterion_group, criterion_main};
use geodesics::{FastMarching, LocalDistances};
use meshio::{SurfacePoint, TriMesh};

fn data_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data")
}

/// Minimal ASCII OFF reader (triangles only), enough for the shared data.
fn read_off(path: &Path) -> Option<TriMesh> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut tok = text
        .lines()
        .map(|l| l.split('#').next().unwrap_or(""))
        .flat_map(str::split_whitespace);
    if !tok.next()?.ends_with("OFF") {
        return None;
    }
    let nv: usize = tok.next()?.parse().ok()?;
    let nf: usize = tok.next()?.parse().ok()?;
    tok.next()?;
    let mut pos = Vec::with_capacity(nv);
    for _ in 0..nv {
        let mut p = [0.0; 3];
        for c in &mut p {
            *c = tok.next()?.parse().ok()?;
        }
        pos.push(p);
    }
    let mut faces = Vec::with_capacity(nf);
    for _ in 0..nf {
        let k: usize = tok.next()?.parse().ok()?;
        let idx: Vec<u32> = (0..k).filter_map(|_| tok.next()?.parse().ok()).collect();
        for i in 1..k.saturating_sub(1) {
            faces.push([idx[0], idx[i], idx[i + 1]]);
        }
    }
    TriMesh::new(pos, faces).ok()
}

fn bench_march(c: &mut Criterion) {
    let david = data_dir().join("TOSCA/david/david0.off");
    match read_off(&david) {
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
    match read_off(&cat) {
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
