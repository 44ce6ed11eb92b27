//! The fixed sparse support of `U` (§4.2) and the spectral initial values `U₀ = Ψ C Φᵀ` on it.

use faer::MatRef;
use serde::{Deserialize, Serialize};

use crate::error::{CouplingError, Result};
use crate::geometry::ShapeGeometry;
use optim::SparsePattern;

/// How the support of `U` is chosen. Radii are in units of the mean edge length of the shape
/// the ball lives on, so the number of entries per column does not change with the resolution
/// (which is what makes one energy evaluation linear in the vertex count).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct SupportOptions {
    /// Radius `r` of the geodesic ball around the initial image `p(b)` kept in column `b`, in
    /// target mean edge lengths. Default `1.5`. Tuned on TOSCA_r cat0-cat2, cat2-cat4 and
    /// centaur0-centaur2 (150 FISTA iterations, one thread): against `2.0` the sub-vertex errors
    /// were equal or lower (0.0431/0.0839/0.0149 vs 0.0430/0.0840/0.0150), the vertex-map
    /// coverage about the same (0.745/0.781/0.820 vs 0.754/0.784/0.813) and the spatial stage
    /// took half the time (the variance terms cost O(nnz per column²)); `1.5` with 100
    /// iterations lost 0.02–0.07 coverage.
    pub radius_edges: f64,
    /// Candidates for the spectral top-t entries are the target vertices within
    /// `candidate_factor · r` of `p(b)`. Default `1.6`.
    pub candidate_factor: f64,
    /// Every column also keeps its `top_t` largest `U₀ = Ψ C Φᵀ` entries among the candidates.
    /// Default `6`.
    pub top_t: usize,
    /// Every row `a` keeps the source ball `B_N(q(a), row_factor · r)` around its inverse
    /// image `q(a)` (the nearest neighbour of `a` in the spectral embedding, see
    /// [`crate::Initialization::inverse_map`]; `r` in source edges). This makes the support
    /// "onto" in both directions, which the transport polytope needs (Hall's condition: a
    /// target region that no column reaches with enough source area makes it empty).
    /// Default `1.0`.
    pub row_factor: f64,
    /// Every row keeps at least `row_min` entries (topped up with the largest `U₀` entries
    /// among the source vertices within `r` of `q(a)`). Default `4`.
    pub row_min: usize,
}

impl Default for SupportOptions {
    fn default() -> Self {
        Self {
            radius_edges: 1.5,
            candidate_factor: 1.6,
            top_t: 6,
            row_factor: 1.0,
            row_min: 4,
        }
    }
}

/// Min / mean / max of a count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CountStats {
    /// Minimum.
    pub min: usize,
    /// Mean.
    pub mean: f64,
    /// Maximum.
    pub max: usize,
}

impl CountStats {
    /// Statistics of `v` (zeros for an empty slice).
    pub fn of(v: &[usize]) -> Self {
        if v.is_empty() {
            return Self {
                min: 0,
                mean: 0.0,
                max: 0,
            };
        }
        Self {
            min: *v.iter().min().unwrap_or(&0),
            mean: v.iter().sum::<usize>() as f64 / v.len() as f64,
            max: *v.iter().max().unwrap_or(&0),
        }
    }
}

/// What the support looks like.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SupportStats {
    /// Rows m (target vertices).
    pub nrows: usize,
    /// Columns n (source vertices).
    pub ncols: usize,
    /// Stored entries.
    pub nnz: usize,
    /// Entries per column (source vertex).
    pub per_col: CountStats,
    /// Entries per row (target vertex).
    pub per_row: CountStats,
    /// Ball radius `r` on the target (area-normalized units, √area = 1).
    pub radius_target: f64,
    /// Ball radius on the source (area-normalized units).
    pub radius_source: f64,
    /// Rows that had fewer than `row_min` entries after the column and row balls and were
    /// topped up.
    pub rows_completed: usize,
    /// Target vertices hit by the initial point map (its coverage, as a fraction).
    pub initial_coverage: f64,
}

/// The support pattern with, per entry, the spectral value `U₀_ab` and the geodesic distance
/// from `a` to the initial image `p(b)` (capped at the target distance radius).
#[derive(Debug, Clone)]
pub struct Support {
    /// The m × n pattern.
    pub pattern: SparsePattern,
    /// `U₀ = Ψ C Φᵀ` on the pattern (CSC order).
    pub u0: Vec<f64>,
    /// `d_M(a, p(b))` on the pattern (CSC order), capped.
    pub dist_to_init: Vec<f64>,
    /// Statistics.
    pub stats: SupportStats,
}

fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Row-major copy of a dense matrix (also the read-off's, `readout.rs`).
pub(crate) fn row_major(m: MatRef<'_, f64>) -> Vec<f64> {
    let (r, c) = (m.nrows(), m.ncols());
    let mut out = vec![0.0; r * c];
    for j in 0..c {
        for i in 0..r {
            out[i * c + j] = m[(i, j)];
        }
    }
    out
}

/// Builds the support (rule: see [`SupportOptions`]): for every source vertex `b`, the target
/// ball `B_M(p(b), r)`, plus the `top_t` largest `U₀` entries within `candidate_factor · r`;
/// for every target vertex `a` the source ball `B_N(q(a), row_factor · r)` and at least
/// `row_min` entries. The initial map's pairs `(p(b), b)` and the inverse pairs `(a, q(a))`
/// are in by construction. Where the local distances were capped
/// ([`geodesics::LocalDistances::from_solver_capped`]: a dense region), every radius around a
/// centre `v` is scaled by `λ = reach(v) / ρ ≤ 1`, so a column holds a bounded number of
/// entries whatever the local density.
/// `U₀` is only evaluated on candidates, as `(Ψ C)[a, :] · Φ[b, :]`: O(nnz_cand · k).
///
/// `phi` is n × k_s, `psi_c = Ψ C` is m × k_s. Both geometries must have local distances with
/// radius ≥ `candidate_factor · r` (resp. ≥ `r` on the source).
///
/// # Errors
/// [`CouplingError::InvalidInput`] for inconsistent sizes or a point map out of range;
/// [`CouplingError::InvalidOptions`]; [`CouplingError::Geodesics`].
pub fn build_support(
    src: &ShapeGeometry,
    tgt: &ShapeGeometry,
    phi: MatRef<'_, f64>,
    psi_c: MatRef<'_, f64>,
    point_map: &[u32],
    inverse_map: &[u32],
    opts: &SupportOptions,
) -> Result<Support> {
    let n = src.mesh.n_vertices();
    let m = tgt.mesh.n_vertices();
    if point_map.len() != n {
        return Err(CouplingError::InvalidInput {
            what: "point_map",
            reason: format!("{} entries for {n} source vertices", point_map.len()),
        });
    }
    if let Some(b) = point_map.iter().position(|&a| a as usize >= m) {
        return Err(CouplingError::InvalidInput {
            what: "point_map",
            reason: format!(
                "source vertex {b} maps to {} but the target has {m} vertices",
                point_map[b]
            ),
        });
    }
    if inverse_map.len() != m || inverse_map.iter().any(|&b| b as usize >= n) {
        return Err(CouplingError::InvalidInput {
            what: "inverse_map",
            reason: format!(
                "{} entries for {m} target vertices, or an entry ≥ n = {n}",
                inverse_map.len()
            ),
        });
    }
    if phi.nrows() != n || psi_c.nrows() != m || phi.ncols() != psi_c.ncols() {
        return Err(CouplingError::InvalidInput {
            what: "spectral embedding",
            reason: format!(
                "Φ is {}×{}, ΨC is {}×{} (expected n = {n}, m = {m}, equal widths)",
                phi.nrows(),
                phi.ncols(),
                psi_c.nrows(),
                psi_c.ncols()
            ),
        });
    }
    if !(opts.radius_edges > 0.0 && opts.radius_edges.is_finite()) {
        return Err(CouplingError::InvalidOptions {
            name: "support.radius_edges",
            reason: "must be finite and > 0",
        });
    }
    if !(opts.candidate_factor >= 1.0 && opts.candidate_factor.is_finite()) {
        return Err(CouplingError::InvalidOptions {
            name: "support.candidate_factor",
            reason: "must be finite and >= 1",
        });
    }
    let r_m = opts.radius_edges * tgt.mean_edge;
    let r_n = opts.radius_edges * src.mean_edge;
    let r_cand = opts.candidate_factor * r_m;
    if r_cand > tgt.distances.radius() * (1.0 + 1e-12)
        || r_n > src.distances.radius() * (1.0 + 1e-12)
    {
        return Err(CouplingError::InvalidOptions {
            name: "support radius",
            reason: "the candidate ball exceeds the radius of the local distance matrices",
        });
    }
    let k = phi.ncols();
    let phi_r = row_major(phi);
    let pc_r = row_major(psi_c);
    let u0_of = |a: usize, b: usize| dot(&pc_r[a * k..(a + 1) * k], &phi_r[b * k..(b + 1) * k]);

    let mut entries: Vec<(usize, usize)> = Vec::with_capacity(n * 40);
    let mut cand: Vec<(f64, usize)> = Vec::new();
    // where the local distances were capped (dense regions), the balls shrink with the reach
    // of the march at their centre (λ = 1 elsewhere: the radii above)
    let lambda =
        |g: &ShapeGeometry, v: usize| (g.distances.reach(v) / g.distances.radius()).min(1.0);
    for b in 0..n {
        let pb = point_map[b] as usize;
        let (cols, ds) = tgt.distances.row(pb);
        cand.clear();
        let l = lambda(tgt, pb);
        let (r_m, r_cand) = (r_m * l, r_cand * l);
        for (&a, &d) in cols.iter().zip(ds) {
            if d <= r_m {
                entries.push((a, b));
            } else if d <= r_cand {
                cand.push((u0_of(a, b), a));
            }
        }
        if opts.top_t > 0 && !cand.is_empty() {
            // largest U₀ first, ties by index (deterministic)
            cand.sort_unstable_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
            for &(_, a) in cand.iter().take(opts.top_t) {
                entries.push((a, b));
            }
        }
    }
    // rows: the ball B_N(q(a), row_factor · r) around the inverse image, always; and at least
    // row_min entries (the largest U₀ among the source vertices within r of q(a))
    let mut count = vec![0usize; m];
    for &(a, _) in &entries {
        count[a] += 1;
    }
    let mut hit = vec![false; m];
    for &a in point_map {
        hit[a as usize] = true;
    }
    let initial_coverage = hit.iter().filter(|&&h| h).count() as f64 / m.max(1) as f64;
    let r_row = opts.row_factor * r_n;
    let mut rows_completed = 0;
    let mut rowc: Vec<(f64, usize)> = Vec::new();
    for a in 0..m {
        let qa = inverse_map[a] as usize;
        entries.push((a, qa));
        let (cols, ds) = src.distances.row(qa);
        rowc.clear();
        let mut added = 1;
        let l = lambda(src, qa);
        let (r_row, r_n) = (r_row * l, r_n * l);
        for (&b, &d) in cols.iter().zip(ds) {
            if b == qa {
                continue;
            }
            if d <= r_row {
                entries.push((a, b));
                added += 1;
            } else if d <= r_n {
                rowc.push((u0_of(a, b), b));
            }
        }
        let need = opts.row_min.saturating_sub(count[a] + added);
        if need > 0 {
            rows_completed += 1;
            rowc.sort_unstable_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
            for &(_, b) in rowc.iter().take(need) {
                entries.push((a, b));
            }
        }
    }
    let pattern = SparsePattern::from_entries(m, n, &entries)?;
    let rows = pattern.row_idx();
    let cap = tgt.distances.radius();
    let mut u0 = vec![0.0; pattern.nnz()];
    let mut dist_to_init = vec![cap; pattern.nnz()];
    for b in 0..n {
        let pb = point_map[b] as usize;
        for p in pattern.col_range(b) {
            let a = rows[p] as usize;
            u0[p] = u0_of(a, b);
            if let Some(d) = tgt.distances.get(pb, a) {
                dist_to_init[p] = d;
            }
        }
    }
    let stats = SupportStats {
        nrows: m,
        ncols: n,
        nnz: pattern.nnz(),
        per_col: CountStats::of(&pattern.nnz_per_col()),
        per_row: CountStats::of(&pattern.nnz_per_row()),
        radius_target: r_m,
        radius_source: r_n,
        rows_completed,
        initial_coverage,
    };
    Ok(Support {
        pattern,
        u0,
        dist_to_init,
        stats,
    })
}
