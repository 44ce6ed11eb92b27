//! Shared helpers of the fmap tests.
#![allow(dead_code)]

use fmap::{PipelineOptions, ZoomOutOptions};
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
