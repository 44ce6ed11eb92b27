//! Reading the largest shared mesh (TOSCA david0, 52,565 vertices), against the time to merely
//! read its bytes in the same run. Skips when ../shared/data is absent.

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};

fn bench(c: &mut Criterion) {
    let p =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/TOSCA/david/david0.off");
    if !p.exists() {
        eprintln!("SKIPPED: {} not found", p.display());
        return;
    }
    let mut g = c.benchmark_group("read_david0");
    g.sample_size(20);
    g.bench_function("fs_read_bytes", |b| b.iter(|| std::fs::read(&p).unwrap()));
    g.bench_function("read_mesh_off", |b| {
        b.iter(|| meshio::read_mesh(&p).unwrap())
    });
    let m = meshio::read_mesh(&p).unwrap();
    g.bench_function("report", |b| b.iter(|| meshio::MeshReport::of(&m)));
    let tmp = std::env::temp_dir().join("meshio-bench-david0.ply");
    meshio::write_mesh(&m, &tmp).unwrap();
    g.bench_function("read_mesh_ply_binary", |b| {
        b.iter(|| meshio::read_mesh(&tmp).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
