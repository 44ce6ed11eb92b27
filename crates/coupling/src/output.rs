//! What [`crate::spatial_map`] returns: the coupling on its support with the maps read off
//! it ([`SpatialMap`]), and the serializable report ([`SpatialMapReport`], [`StageTimings`]).

use std::sync::Arc;

use faer::sparse::SparseColMat;
use meshio::SurfacePoint;
use optim::{IterLog, SparsePattern, StopReason};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::options::{Constraints, SubVertexMethod};
use crate::support::SupportStats;

/// Wall-clock seconds of each stage of [`spatial_map`](crate::spatial_map).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct StageTimings {
    /// Normalization, fast-marching setup and local distances of both shapes.
    pub geometry: f64,
    /// Support construction and U₀ on it.
    pub support: f64,
    /// Energy terms (descriptor discrepancies, kernels, variance blocks).
    pub terms: f64,
    /// Initial point (Sinkhorn) and projection setup.
    pub init: f64,
    /// FISTA.
    pub optimize: f64,
    /// Vertex and sub-vertex maps.
    pub extract: f64,
    /// Everything.
    pub total: f64,
}

/// The serializable summary of a run (everything but the big vectors): for report.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpatialMapReport {
    /// Support statistics (nnz per row / column).
    pub support: SupportStats,
    /// Weighted energy of the initial point and of the result.
    pub initial_energy: f64,
    /// Weighted energy of the result.
    pub energy: f64,
    /// FISTA iterations.
    pub iterations: usize,
    /// The iteration limit FISTA ran with (the total over the row stages):
    /// [`SpatialMapOptions::fista`](crate::SpatialMapOptions::fista)'s, or [`LargeSupportFista::max_iter`](crate::LargeSupportFista::max_iter) on a large support;
    /// 0 in reports written before the field existed.
    #[serde(default)]
    pub fista_max_iter: usize,
    /// Why FISTA stopped.
    pub stop: StopReason,
    /// The constraint set actually used ([`Constraints::Auto`] resolved).
    pub constraints: Constraints,
    /// The read-off of [`SpatialMap::sub_vertex_map`]: [`SpatialMapOptions::sub_vertex`](crate::SpatialMapOptions::sub_vertex), except
    /// that [`SubVertexMethod::Spectral`] becomes [`SubVertexMethod::ProjectedMean`] for
    /// [`Constraints::Partial`] (not measured on parts) and where the spectral fit fails (a
    /// degenerate or non-finite basis).
    pub sub_vertex: SubVertexMethod,
    /// Max violation of the constraints that were enforced (relative: right-hand sides are 1).
    pub violation: f64,
    /// Max violation of the full transport constraints (eq. 20), whatever was enforced: for
    /// [`Constraints::SoftRows`] / [`Constraints::Partial`] the largest row-mass residual.
    pub transport_violation: f64,
    /// `(term, weight)` pairs.
    pub weights: Vec<(String, f64)>,
    /// Kernel σ and R, variance cap ρ (target), area-normalized units.
    pub kernel_sigma: f64,
    /// Kernel cut-off R.
    pub kernel_radius: f64,
    /// Local distance radius ρ on the target.
    pub distance_radius: f64,
    /// Per-iteration log (energy of each term, step, violation).
    pub log: Vec<IterLog>,
    /// Duplicate penalty of the one-to-one vertex map that reached the coverage target (units
    /// of the target's squared mean edge length; see [`SpatialMapOptions::matched_penalty`](crate::SpatialMapOptions::matched_penalty)).
    #[serde(default)]
    pub matched_penalty: f64,
    /// Fraction of the target's vertices the one-to-one vertex map covers.
    #[serde(default)]
    pub matched_coverage: f64,
    /// Vertices (source, target) whose local-distance march hit
    /// [`SpatialMapOptions::max_ball_vertices`](crate::SpatialMapOptions::max_ball_vertices) (balls shrunk there).
    #[serde(default)]
    pub capped_balls: [usize; 2],
    /// Columns and rows of the support longer than
    /// [`SpatialMapOptions::variance_exact_max`](crate::SpatialMapOptions::variance_exact_max), whose variance took the Euclidean moment
    /// form ([`VarianceTerm::with_moments`](crate::VarianceTerm::with_moments)); zero for a side whose variance weight is 0.
    #[serde(default)]
    pub variance_moment_segments: [usize; 2],
    /// Stage timings.
    pub timings: StageTimings,
}

/// The result of [`spatial_map`](crate::spatial_map).
#[derive(Debug, Clone)]
pub struct SpatialMap {
    /// The support of U (m × n, target rows × source columns).
    pub pattern: Arc<SparsePattern>,
    /// `U` on the pattern (CSC order), for the unit-area shapes: `U s_N = 1`, `Uᵀ s_M = 1`.
    pub coupling: Vec<f64>,
    /// Lumped areas of the unit-area target (length m), to form `Ω = S_M U`.
    pub target_areas: Vec<f64>,
    /// Lumped areas of the unit-area source (length n), to form `Π = U S_N`.
    pub source_areas: Vec<f64>,
    /// Vertex map: source vertex → target vertex with the largest `Ω` entry.
    pub vertex_map: Vec<u32>,
    /// One-to-one vertex map: the assignment of source vertices to distinct target vertices
    /// nearest (in total squared distance) to the coupling's own sub-vertex points
    /// ([`SubVertexMethod::ProjectedMean`], or [`SubVertexMethod::HeaviestFace`] when that is
    /// the read-off), a duplicate of the nearest
    /// vertex allowed at a penalty raised until the map covers
    /// [`SpatialMapOptions::matched_coverage`](crate::SpatialMapOptions::matched_coverage) of the target ([`assigned_vertex_map`](crate::assigned_vertex_map); the
    /// penalty and coverage reached are in the report). At a small cost in accuracy.
    pub matched_vertex_map: Vec<u32>,
    /// Sub-vertex map: one point of the target surface per source vertex (face indices are
    /// those of the input target mesh), by the read-off of [`SpatialMapOptions::sub_vertex`](crate::SpatialMapOptions::sub_vertex).
    pub sub_vertex_map: Vec<SurfacePoint>,
    /// Summary and log.
    pub report: SpatialMapReport,
}

impl SpatialMap {
    /// The row masses `(U s_N)_a` (length m): the area of the source sent to each target
    /// vertex per unit target area. For [`Constraints::Partial`] ≈ 1 on the region the part
    /// covers and ≈ 0 elsewhere (the covered region is `≥ ½`). O(nnz).
    pub fn row_masses(&self) -> Vec<f64> {
        let mut r = vec![0.0; self.target_areas.len()];
        let rows = self.pattern.row_idx();
        for b in 0..self.pattern.ncols() {
            for q in self.pattern.col_range(b) {
                r[rows[q] as usize] += self.coupling[q] * self.source_areas[b];
            }
        }
        r
    }

    /// The soft map `Ω = S_M U` as a faer sparse matrix (m × n; column b is the distribution
    /// of the image of source vertex b, summing to 1). O(nnz).
    ///
    /// # Errors
    /// Only if the stored data is inconsistent (never for a result of [`spatial_map`](crate::spatial_map)).
    pub fn soft_map(&self) -> Result<SparseColMat<usize, f64>> {
        let rows = self.pattern.row_idx();
        let omega: Vec<f64> = self
            .coupling
            .iter()
            .zip(rows)
            .map(|(u, &a)| u * self.target_areas[a as usize])
            .collect();
        Ok(self.pattern.to_faer(&omega)?)
    }
}
