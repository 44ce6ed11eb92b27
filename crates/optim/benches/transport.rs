//! One transport-polytope projection on random mesh-like local supports with nnz ≈ 5k × 30
//! and 50k × 30, cold (zero duals) and warm (duals of a nearby point, as inside FISTA).
//!
//! The support is "banded" the way a coupling on a surface is: source and target vertices are
//! the points of a g × g grid (row-major, so the matrix is block-banded with bandwidth ≈ 4g),
//! and column j holds the 30 target points nearest to source point j. Areas are random in
//! [0.5, 1.5] (normalized to sum 1), values random of the feasible magnitude with a third of
//! them negative (a far-from-feasible input, harder than FISTA's near-feasible ones).
//! Run: `cargo bench -p spatialmaps-optim --bench transport`.

use std::hint::black_box;
use std::sync::Arc;

use criterion::{Criterion, criterion_group, criterion_main};
use optim::{Projection, SparsePattern, TransportOptions, TransportProjection};

/// splitmix64: deterministic uniform numbers in [0, 1).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

const SUPPORT: usize = 30;

type Problem = (Arc<SparsePattern>, Vec<f64>, Vec<f64>, Vec<f64>);

fn problem(g: usize, seed: u64) -> Problem {
    let n = g * g;
    let mut rng = Rng(seed);
    let mut col_ptr = vec![0usize];
    let mut row_idx = Vec::new();
    for j in 0..n {
        let (x, y) = ((j % g) as i64, (j / g) as i64);
        let mut cand: Vec<(i64, usize)> = Vec::new();
        for dy in -4i64..=4 {
            for dx in -4i64..=4 {
                let (xx, yy) = (x + dx, y + dy);
                if xx >= 0 && yy >= 0 && xx < g as i64 && yy < g as i64 {
                    cand.push((dx * dx + dy * dy, yy as usize * g + xx as usize));
                }
            }
        }
        cand.sort();
        let mut rows: Vec<u32> = cand.iter().take(SUPPORT).map(|c| c.1 as u32).collect();
        rows.sort();
        row_idx.extend(rows);
        col_ptr.push(row_idx.len());
    }
    let p = SparsePattern::new(n, n, col_ptr, row_idx).unwrap();
    let area = |rng: &mut Rng| {
        let mut s: Vec<f64> = (0..n).map(|_| 0.5 + rng.next()).collect();
        let t: f64 = s.iter().sum();
        s.iter_mut().for_each(|x| *x /= t);
        s
    };
    let s_n = area(&mut rng);
    let s_m = area(&mut rng);
    let scale = n as f64 / SUPPORT as f64;
    let v = (0..p.nnz())
        .map(|_| scale * (2.0 * rng.next() - 0.5))
        .collect();
    (Arc::new(p), s_n, s_m, v)
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("transport_projection");
    group.sample_size(10);
    for g in [71usize, 224] {
        let (p, s_n, s_m, v) = problem(g, 7);
        let nnz = p.nnz();
        let mut proj =
            TransportProjection::new(p.clone(), s_n, s_m, TransportOptions::default()).unwrap();
        let mut out = vec![0.0; nnz];
        let info = proj.project(&v, &mut out).unwrap();
        eprintln!("n = {}, nnz = {nnz}: cold solve {info:?}", g * g);
        // Warm: the next FISTA input z = y − ∇F/L differs from the previous one by a small
        // step; here by a random perturbation of relative size 1e-3.
        let mut rng = Rng(11);
        let v2: Vec<f64> = v
            .iter()
            .map(|x| x + 1e-3 * x.abs() * (rng.next() - 0.5))
            .collect();
        let warm = proj.clone();
        let info = warm.clone().project(&v2, &mut out).unwrap();
        eprintln!("n = {}, nnz = {nnz}: warm solve {info:?}", g * g);
        group.bench_function(format!("cold/nnz={nnz}"), |bch| {
            bch.iter(|| {
                proj.reset_duals();
                black_box(proj.project(black_box(&v), &mut out).unwrap())
            })
        });
        group.bench_function(format!("warm/nnz={nnz}"), |bch| {
            bch.iter(|| {
                let mut w = warm.clone();
                black_box(w.project(black_box(&v2), &mut out).unwrap())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
