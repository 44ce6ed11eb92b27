//! Per-shape geometry used by the energy: area-normalized mesh, lumped areas, local geodesic
//! distances and the thresholded Gaussian geodesic kernel (eq. 24).

use geodesics::{FastMarching, LocalDistances};
use meshio::TriMesh;

use crate::error::{CouplingError, Result};

/// A symmetric sparse matrix in CSR form (rows = columns = vertices), `u32` column indices.
#[derive(Debug, Clone, PartialEq)]
pub struct SymCsr {
    /// Row pointers (length n + 1).
    pub row_ptr: Vec<usize>,
    /// Column indices, ascending within each row.
    pub col: Vec<u32>,
    /// Values.
    pub val: Vec<f64>,
}

impl SymCsr {
    /// Number of rows.
    pub fn n(&self) -> usize {
        self.row_ptr.len() - 1
    }

    /// Row `i` as (columns, values). Panics if `i ≥ n` (programmer error).
    pub fn row(&self, i: usize) -> (&[u32], &[f64]) {
        let r = self.row_ptr[i]..self.row_ptr[i + 1];
        (&self.col[r.clone()], &self.val[r])
    }

    /// Number of stored entries.
    pub fn nnz(&self) -> usize {
        self.col.len()
    }
}

/// The thresholded Gaussian geodesic kernel of eq. 24,
/// `k_ij = exp(−d_ij² / (2σ²))` if `d_ij < R`, else 0 (diagonal `k_ii = 1` included),
/// with its normalization constant `c = 2πσ² (1 − exp(−R²/(2σ²)))`: the integral of the
/// truncated Gaussian over the plane, so that the integral operator `f ↦ (1/c) ∫ k(·, y) f(y) dy`
/// is a smoothing operator with row sums ≈ 1 on a smooth surface (units: area-normalized,
/// σ and R in units of √area when built on a unit-area mesh).
#[derive(Debug, Clone, PartialEq)]
pub struct GeodesicKernel {
    /// The kernel values, symmetric CSR.
    pub k: SymCsr,
    /// Gaussian width σ (mesh units).
    pub sigma: f64,
    /// Cut-off radius R (mesh units).
    pub radius: f64,
    /// Normalization `c = 2πσ²(1 − exp(−R²/(2σ²)))`.
    pub c: f64,
}

impl GeodesicKernel {
    /// Builds the kernel from local distances (their radius must be ≥ R, otherwise pairs
    /// between the two radii are silently missing — the pipeline guarantees it). O(nnz).
    /// On capped distances ([`LocalDistances::from_solver_capped`]) the pair `(i, j)` is kept
    /// when `d_ij < R · max(λ_i, λ_j)`, `λ = reach / radius` (≤ 1): the kernel is truncated
    /// where the mesh is dense, so that its rows stay bounded; σ and `c` are unchanged.
    ///
    /// # Errors
    /// [`CouplingError::InvalidOptions`] for a non-positive σ or R, or R above the radius of
    /// `dist`.
    pub fn new(dist: &LocalDistances, sigma: f64, radius: f64) -> Result<Self> {
        if !(sigma > 0.0 && sigma.is_finite()) {
            return Err(CouplingError::InvalidOptions {
                name: "kernel sigma",
                reason: "must be finite and > 0",
            });
        }
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(CouplingError::InvalidOptions {
                name: "kernel radius",
                reason: "must be finite and > 0",
            });
        }
        if radius > dist.radius() * (1.0 + 1e-12) {
            return Err(CouplingError::InvalidOptions {
                name: "kernel radius",
                reason: "exceeds the radius of the local distance matrix",
            });
        }
        let n = dist.n_vertices();
        let mut row_ptr = Vec::with_capacity(n + 1);
        row_ptr.push(0);
        let mut col = Vec::new();
        let mut val = Vec::new();
        let inv = 1.0 / (2.0 * sigma * sigma);
        // where a march was capped (dense regions), the cut-off shrinks with its reach, so that
        // every kept pair is one the distance matrix holds for sure (symmetric: the larger
        // reach of the two vertices decides)
        let scale = |i: usize| (dist.reach(i) / dist.radius()).min(1.0);
        for i in 0..n {
            let (cols, ds) = dist.row(i);
            let si = scale(i);
            for (&j, &d) in cols.iter().zip(ds) {
                if d < radius * si.max(scale(j)) {
                    col.push(j as u32);
                    val.push((-d * d * inv).exp());
                }
            }
            row_ptr.push(col.len());
        }
        let c = 2.0 * std::f64::consts::PI * sigma * sigma * (1.0 - (-radius * radius * inv).exp());
        Ok(Self {
            k: SymCsr { row_ptr, col, val },
            sigma,
            radius,
            c,
        })
    }
}

/// One shape as the energy sees it: the unit-area mesh, its lumped vertex areas `s` (sum 1),
/// local geodesic distances within `distance_radius`, and its mean edge length (the unit of
/// every resolution-relative radius).
#[derive(Debug, Clone)]
pub struct ShapeGeometry {
    /// Area-normalized mesh (total area 1).
    pub mesh: TriMesh,
    /// Lumped vertex areas (sum 1).
    pub areas: Vec<f64>,
    /// Geodesic distances of all pairs within [`LocalDistances::radius`].
    pub distances: LocalDistances,
    /// Mean edge length of `mesh`.
    pub mean_edge: f64,
    /// The fast-marching solver of `mesh` (reused for balls and Voronoi cells).
    pub solver: FastMarching,
}

impl ShapeGeometry {
    /// Prepares a shape that is **already area-normalized**; `distance_radius` in its units.
    /// Cost: the fast-marching setup O(f) plus one radius-limited march per vertex.
    ///
    /// # Errors
    /// [`CouplingError::Geodesics`] for an invalid radius.
    pub fn new(mesh: TriMesh, distance_radius: f64, which: &'static str) -> Result<Self> {
        Self::with_cap(mesh, distance_radius, usize::MAX, which)
    }

    /// [`ShapeGeometry::new`] with the local distances capped at the `max_per_row` nearest
    /// vertices per march ([`LocalDistances::from_solver_capped`]): bounded balls on meshes
    /// much denser in places than their mean edge length says. Cost linear in n.
    ///
    /// # Errors
    /// [`CouplingError::Geodesics`] for an invalid radius.
    pub fn with_cap(
        mesh: TriMesh,
        distance_radius: f64,
        max_per_row: usize,
        which: &'static str,
    ) -> Result<Self> {
        let solver = FastMarching::new(&mesh);
        let distances = LocalDistances::from_solver_capped(&solver, distance_radius, max_per_row)
            .map_err(|source| CouplingError::Geodesics { which, source })?;
        let areas = mesh.vertex_areas();
        let mean_edge = mesh.mean_edge_length();
        Ok(Self {
            mesh,
            areas,
            distances,
            mean_edge,
            solver,
        })
    }
}
