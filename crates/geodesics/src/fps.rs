//! Farthest-point sampling by incremental multi-source fast marching.

use meshio::{SurfacePoint, TriMesh};

use crate::error::GeodesicError;
use crate::fmm::{FastMarching, Stop};

impl FastMarching {
    /// Farthest-point sampling: `k` vertices, starting with `first`, each next one the vertex
    /// farthest (geodesically) from those already chosen, ties broken by the smallest index
    /// (a vertex is never chosen twice, even when it coincides with a sample).
    ///
    /// The distance field to the chosen set is kept and updated incrementally: each new sample
    /// starts a march that only visits the vertices it brings closer (its geodesic Voronoi
    /// cell), so the marching cost over the whole run is about O(n log n · log k) on
    /// well-spread samples; the arg-max scan adds O(n k). Vertices of components not yet
    /// sampled are at distance `+∞` and so are picked first: every component gets a sample
    /// before any component gets a second one (when `k` allows). Deterministic.
    ///
    /// The incremental field may differ from a from-scratch multi-source march by the
    /// fast-marching error along the Voronoi boundaries.
    ///
    /// # Errors
    /// [`GeodesicError::VertexOutOfRange`] for `first`, [`GeodesicError::TooManySamples`] when
    /// `k > n`.
    pub fn farthest_point_sampling(&self, k: usize, first: u32) -> Result<Vec<u32>, GeodesicError> {
        let n = self.n_vertices();
        if (first as usize) >= n {
            return Err(GeodesicError::VertexOutOfRange {
                index: 0,
                vertex: first,
                n_vertices: n,
            });
        }
        if k > n {
            return Err(GeodesicError::TooManySamples {
                requested: k,
                n_vertices: n,
            });
        }
        let mut samples = Vec::with_capacity(k);
        if k == 0 {
            return Ok(samples);
        }
        let mut ws = self.workspace();
        ws.begin(true);
        self.seed(&mut ws, &SurfacePoint::Vertex(first), 0);
        self.run(&mut ws, Stop::NONE);
        samples.push(first);
        let mut chosen = vec![false; n];
        chosen[first as usize] = true;
        while samples.len() < k {
            let field = ws.raw();
            let mut best: Option<usize> = None;
            for v in 0..n {
                if !chosen[v] && best.is_none_or(|b| field[v] > field[b]) {
                    best = Some(v);
                }
            }
            let Some(best) = best else { break };
            chosen[best] = true;
            let s = best as u32;
            samples.push(s);
            if samples.len() == k {
                break;
            }
            ws.begin(false);
            ws.relax(s, 0.0, (samples.len() - 1) as u32, false);
            self.run(&mut ws, Stop::NONE);
        }
        Ok(samples)
    }
}

/// Farthest-point sampling of `k` vertices of `mesh` starting at `first` (see
/// [`FastMarching::farthest_point_sampling`]); 0-based vertex indices in the order chosen.
///
/// # Errors
/// [`GeodesicError::VertexOutOfRange`], [`GeodesicError::TooManySamples`].
pub fn farthest_point_sampling(
    mesh: &TriMesh,
    k: usize,
    first: u32,
) -> Result<Vec<u32>, GeodesicError> {
    FastMarching::new(mesh).farthest_point_sampling(k, first)
}
