//! Radius-limited sparse distance matrices and dense all-pairs distances.

use faer::Mat;
use faer::sparse::{SparseRowMat, SymbolicSparseRowMat};
use meshio::TriMesh;
use rayon::prelude::*;

use crate::error::GeodesicError;
use crate::fmm::{FastMarching, check_radius};

/// Geodesic distances between all pairs of vertices closer than a radius `R`, as a symmetric
/// CSR matrix: the "local sparse representation computed with a marching front" of the paper's
/// §4.2, used by the variance terms and the thresholded geodesic kernel (eq. (11)).
///
/// Row `i` holds the vertices `j` with `d(i, j) ≤ R` (from a march from `i` **or** from `j`)
/// with the value `min(d_ij, d_ji)` — fast marching is not exactly symmetric — in ascending
/// column order, the diagonal included as an **explicitly stored exact zero** (so that the
/// pattern says "i is within R of itself"; faer's sparse matrices keep stored zeros, see
/// [`LocalDistances::to_faer`]). Distances are in the mesh's units, indices 0-based.
///
/// Time O(Σ_i m_i log m_i) for balls of m_i vertices (parallel over sources), memory
/// O(nnz); no dense n × n anywhere.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LocalDistances {
    n: usize,
    radius: f64,
    /// Per vertex, how far its own march reached: `radius`, or the distance of the farthest
    /// of the `max_per_row` nearest vertices when the march was capped (empty: `radius` for
    /// every vertex).
    #[serde(default)]
    reach: Vec<f64>,
    row_ptr: Vec<usize>,
    col_idx: Vec<usize>,
    values: Vec<f64>,
}

impl LocalDistances {
    /// Builds the matrix for `mesh` with default fast-marching options.
    ///
    /// # Errors
    /// [`GeodesicError::InvalidRadius`] for a negative or NaN radius (a radius of `+∞` gives
    /// every reachable pair: dense, O(n²) memory — use [`all_pairs`] instead).
    pub fn new(mesh: &TriMesh, radius: f64) -> Result<Self, GeodesicError> {
        Self::from_solver(&FastMarching::new(mesh), radius)
    }

    /// Builds the matrix with a prepared solver: one radius-limited march per vertex, in
    /// parallel (rayon, one workspace per worker), then a linear-time symmetrization.
    ///
    /// # Errors
    /// [`GeodesicError::InvalidRadius`] for a negative or NaN radius.
    pub fn from_solver(fm: &FastMarching, radius: f64) -> Result<Self, GeodesicError> {
        Self::from_solver_capped(fm, radius, usize::MAX)
    }

    /// [`LocalDistances::from_solver`] with every march stopped after its `max_per_row` nearest
    /// vertices (itself included): where the mesh is much denser than `radius` suggests, the
    /// row of a vertex keeps its `max_per_row` nearest vertices, and [`LocalDistances::reach`]
    /// records how far that is. Rows can still be longer than `max_per_row` (pairs found by the
    /// other vertex's march are kept, as always), but the total is at most
    /// `2 n max_per_row`: time and memory linear in n whatever the local density.
    ///
    /// # Errors
    /// [`GeodesicError::InvalidRadius`] for a negative or NaN radius.
    pub fn from_solver_capped(
        fm: &FastMarching,
        radius: f64,
        max_per_row: usize,
    ) -> Result<Self, GeodesicError> {
        let radius = check_radius(Some(radius))?;
        let n = fm.n_vertices();
        let cap = max_per_row.max(1);
        let rows: Vec<Vec<(u32, f64)>> = (0..n as u32)
            .into_par_iter()
            .map_init(|| fm.workspace(), |ws, v| fm.ball(ws, v, radius, cap))
            .collect();
        let reach: Vec<f64> = rows
            .iter()
            .map(|r| {
                if r.len() >= cap {
                    r.iter().fold(0.0f64, |m, e| m.max(e.1)).min(radius)
                } else {
                    radius
                }
            })
            .collect();
        // the one-sided matrix A (row i = march from i), CSR
        let mut a_ptr = Vec::with_capacity(n + 1);
        a_ptr.push(0usize);
        let total: usize = rows.iter().map(Vec::len).sum();
        let mut a_col = Vec::with_capacity(total);
        let mut a_val = Vec::with_capacity(total);
        for row in rows {
            for (j, d) in row {
                a_col.push(j as usize);
                a_val.push(d);
            }
            a_ptr.push(a_col.len());
        }
        // its transpose by counting sort (rows of Aᵀ come out sorted since i ascends)
        let mut t_ptr = vec![0usize; n + 1];
        for &j in &a_col {
            t_ptr[j + 1] += 1;
        }
        for i in 0..n {
            t_ptr[i + 1] += t_ptr[i];
        }
        let mut fill = t_ptr.clone();
        let mut t_col = vec![0usize; total];
        let mut t_val = vec![0.0; total];
        for i in 0..n {
            for k in a_ptr[i]..a_ptr[i + 1] {
                let j = a_col[k];
                t_col[fill[j]] = i;
                t_val[fill[j]] = a_val[k];
                fill[j] += 1;
            }
        }
        // union of the patterns, min of the values, exact zero diagonal
        let mut row_ptr = Vec::with_capacity(n + 1);
        row_ptr.push(0usize);
        let mut col_idx = Vec::with_capacity(total);
        let mut values = Vec::with_capacity(total);
        for i in 0..n {
            let (mut x, xe) = (a_ptr[i], a_ptr[i + 1]);
            let (mut y, ye) = (t_ptr[i], t_ptr[i + 1]);
            while x < xe || y < ye {
                let cx = if x < xe { a_col[x] } else { usize::MAX };
                let cy = if y < ye { t_col[y] } else { usize::MAX };
                let (j, d) = if cx == cy {
                    let d = a_val[x].min(t_val[y]);
                    x += 1;
                    y += 1;
                    (cx, d)
                } else if cx < cy {
                    x += 1;
                    (cx, a_val[x - 1])
                } else {
                    y += 1;
                    (cy, t_val[y - 1])
                };
                col_idx.push(j);
                values.push(if j == i { 0.0 } else { d });
            }
            row_ptr.push(col_idx.len());
        }
        Ok(LocalDistances {
            n,
            radius,
            reach,
            row_ptr,
            col_idx,
            values,
        })
    }

    /// Number of rows (= columns = vertices).
    pub fn n_vertices(&self) -> usize {
        self.n
    }

    /// The radius `R` the matrix was built with (mesh units).
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// How far the march from vertex `i` reached (mesh units): [`LocalDistances::radius`],
    /// or less where [`LocalDistances::from_solver_capped`] stopped it at its cap. Every vertex
    /// within `reach(i)` of `i` is in row `i` (up to ties at the cap).
    pub fn reach(&self, i: usize) -> f64 {
        self.reach.get(i).copied().unwrap_or(self.radius)
    }

    /// Number of vertices whose march was capped (`reach < radius`).
    pub fn capped_rows(&self) -> usize {
        self.reach.iter().filter(|&&r| r < self.radius).count()
    }

    /// Number of stored entries (pairs kept, the n diagonal zeros included).
    pub fn nnz(&self) -> usize {
        self.col_idx.len()
    }

    /// CSR row pointers (length n + 1).
    pub fn row_ptr(&self) -> &[usize] {
        &self.row_ptr
    }

    /// CSR column indices (ascending within each row).
    pub fn col_idx(&self) -> &[usize] {
        &self.col_idx
    }

    /// CSR values: geodesic distances, mesh units.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    /// Row `i`: the vertices within `R` of `i` (ascending) and their distances.
    /// Panics if `i ≥ n` (programmer error).
    pub fn row(&self, i: usize) -> (&[usize], &[f64]) {
        let r = self.row_ptr[i]..self.row_ptr[i + 1];
        (&self.col_idx[r.clone()], &self.values[r])
    }

    /// The stored distance between `i` and `j`, `None` when the pair is not within `R`
    /// (or out of range). O(log row length).
    pub fn get(&self, i: usize, j: usize) -> Option<f64> {
        if i >= self.n {
            return None;
        }
        let (cols, vals) = self.row(i);
        cols.binary_search(&j).ok().map(|k| vals[k])
    }

    /// The matrix as a faer CSR matrix (a copy; O(nnz)). faer keeps explicitly stored zeros, so
    /// the diagonal stays part of the pattern; code that treats the matrix as "distance or
    /// absent" must test the pattern, not the value.
    pub fn to_faer(&self) -> SparseRowMat<usize, f64> {
        let symbolic = SymbolicSparseRowMat::new_checked(
            self.n,
            self.n,
            self.row_ptr.clone(),
            None,
            self.col_idx.clone(),
        );
        SparseRowMat::new(symbolic, self.values.clone())
    }
}

/// Dense matrix of geodesic distances (mesh units) between all pairs of vertices, by one full
/// march per vertex in parallel (rayon), symmetrized by `min(d_ij, d_ji)`, exact zero diagonal,
/// `f64::INFINITY` between components. For evaluation on meshes up to ~10k vertices: O(n²)
/// memory (800 MB at n = 10 000) and O(n² log n) time.
pub fn all_pairs(mesh: &TriMesh) -> Mat<f64> {
    FastMarching::new(mesh).all_pairs()
}

impl FastMarching {
    /// Dense all-pairs distances with this solver (see [`all_pairs`]).
    pub fn all_pairs(&self) -> Mat<f64> {
        let n = self.n_vertices();
        let mut m = Mat::<f64>::zeros(n, n);
        m.par_col_iter_mut().enumerate().for_each_init(
            || self.workspace(),
            |ws, (j, mut col)| {
                ws.begin(true);
                ws.relax(j as u32, 0.0, 0, false);
                self.run(ws, crate::fmm::Stop::NONE);
                for i in 0..n {
                    col[i] = ws.distance(i as u32);
                }
            },
        );
        for j in 0..n {
            m[(j, j)] = 0.0;
            for i in j + 1..n {
                let d = m[(i, j)].min(m[(j, i)]);
                m[(i, j)] = d;
                m[(j, i)] = d;
            }
        }
        m
    }
}
