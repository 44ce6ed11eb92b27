//! Shared helpers of the fmap tests.
#![allow(dead_code)]

use faer::Mat;
use fmap::{FunctionalMap, PipelineOptions, PreparedShape, ZoomOutOptions, fmap_from_point_map};
use meshio::TriMesh;

/// Pipeline options small enough for test meshes: 40 eigenpairs, k = 20, ZoomOut 10 → 30.
pub fn small_opts() -> PipelineOptions {
    PipelineOptions {
        n_eigen: 40,
        k: 20,
        k_zoomout_start: 10,
        zoomout: ZoomOutOptions {
            k_final: 30,
            step: 5,
            ..Default::default()
        },
        ..Default::default()
    }
}

/// Deterministic LCG in [0, 1).
pub struct Lcg(pub u64);
impl Lcg {
    /// Next value.
    pub fn uniform(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// An asymmetric blob (anisotropically scaled icosphere with a bump): distinct eigenvalues.
pub fn blob(subdiv: u32) -> TriMesh {
    meshio::primitives::icosphere(subdiv)
        .map_positions(|p| {
            let d2 = (p[0] - 0.6).powi(2) + (p[1] - 0.5).powi(2) + (p[2] - 0.62).powi(2);
            let s = 1.0 + 0.35 * (-d2 / 0.15).exp();
            [1.0 * p[0] * s, 1.45 * p[1] * s, 0.8 * p[2] * s]
        })
        .unwrap()
}

/// A rotated, scaled copy of `m` with vertex ids permuted: returns (copy, perm) with
/// copy vertex `perm[i]` = original vertex `i`.
pub fn permuted_copy(m: &TriMesh, seed: u64) -> (TriMesh, Vec<u32>) {
    let n = m.n_vertices();
    let mut rng = Lcg(seed);
    let mut perm: Vec<u32> = (0..n as u32).collect();
    for i in (1..n).rev() {
        let j = (rng.uniform() * (i + 1) as f64) as usize;
        perm.swap(i, j);
    }
    let (c, s) = (0.6f64.cos(), 0.6f64.sin());
    let scale = 2.5;
    let mut pos = vec![[0.0; 3]; n];
    for (i, p) in m.positions().iter().enumerate() {
        let q = [c * p[0] - s * p[1], s * p[0] + c * p[1], p[2]];
        pos[perm[i] as usize] = [scale * q[0] + 1.0, scale * q[1] - 2.0, scale * q[2]];
    }
    let faces = m
        .faces()
        .iter()
        .map(|f| {
            [
                perm[f[0] as usize],
                perm[f[1] as usize],
                perm[f[2] as usize],
            ]
        })
        .collect();
    (TriMesh::new(pos, faces).unwrap(), perm)
}

/// `m` prepared with 40 eigenpairs (the default pipeline's WKS).
pub fn prepared40(m: &TriMesh) -> PreparedShape {
    let opts = PipelineOptions {
        n_eigen: 40,
        ..Default::default()
    };
    PreparedShape::new(m, &opts).unwrap().0
}

/// The blob, its rotated, scaled and permuted copy, both prepared with 40 eigenpairs, and the
/// copy's permutation (`perm[i]` = copy vertex of source vertex `i`).
pub fn known_pair() -> (PreparedShape, PreparedShape, Vec<u32>) {
    let m = blob(3);
    let (copy, perm) = permuted_copy(&m, 7);
    (prepared40(&m), prepared40(&copy), perm)
}

/// The functional map of the known correspondence with a deterministic off-diagonal
/// perturbation of size `noise` (an imperfect start).
pub fn perturbed_truth(
    s: &PreparedShape,
    t: &PreparedShape,
    perm: &[u32],
    k: usize,
    noise: f64,
) -> FunctionalMap {
    let mut fm = fmap_from_point_map(perm, &s.basis, &t.basis, k, k).unwrap();
    for i in 0..k {
        for j in 0..k {
            if i != j {
                fm.c[(i, j)] += noise * (((i * 7 + j * 3) % 5) as f64 - 2.0) / 2.0;
            }
        }
    }
    FunctionalMap::new(fm.c)
}

/// Random descriptors (`d` columns, seeded) on `n_src` source vertices and the same rows
/// carried to the target by `perm`: descriptors that encode the correspondence.
pub fn encoding_descriptors(
    n_src: usize,
    n_tgt: usize,
    perm: &[u32],
    d: usize,
) -> (Mat<f64>, Mat<f64>) {
    let mut rng = Lcg(11);
    let ds = Mat::from_fn(n_src, d, |_, _| rng.uniform() - 0.5);
    let mut dt = Mat::zeros(n_tgt, d);
    for (i, &j) in perm.iter().enumerate() {
        for c in 0..d {
            dt[(j as usize, c)] = ds[(i, c)];
        }
    }
    (ds, dt)
}
