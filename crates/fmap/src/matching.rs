//! Automatic sparse matching: the game-theoretic matcher of Rodolà, Bronstein, Albarelli,
//! Bergamasco & Torsello, "A game-theoretic approach to deformable shape matching" (CVPR 2012).

use faer::{Mat, MatRef};
use geodesics::FastMarching;
use meshio::{SurfacePoint, TriMesh};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::error::{FmapError, Result};

/// Options of [`game_theoretic_matches`]; all deterministic, no user input needed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MatcherOptions {
    /// Farthest-point samples per shape (default 300; the first sample is vertex 0).
    pub n_samples: usize,
    /// Candidate matches per source sample: its nearest target samples in descriptor space
    /// (default 5).
    pub candidates_per_sample: usize,
    /// Payoff scale σ: `π = exp(−|d_src − d_tgt| / (σ · mean sample distance))` (default 0.1).
    pub sigma: f64,
    /// Stop when this many matches are selected (default 200).
    pub target_matches: usize,
    /// Replicator iterations per round (default 300).
    pub iterations: usize,
    /// A group smaller than this ends the rounds (default 3).
    pub min_group: usize,
    /// Support threshold: a candidate is in the group when its share exceeds this fraction of
    /// the largest one (default 0.05).
    pub support: f64,
}

impl Default for MatcherOptions {
    fn default() -> Self {
        MatcherOptions {
            n_samples: 300,
            candidates_per_sample: 5,
            sigma: 0.1,
            target_matches: 200,
            iterations: 300,
            min_group: 3,
            support: 0.05,
        }
    }
}

/// Replicator dynamics `x ← x ∘ (Πx) / (xᵀΠx)` on the simplex from the barycenter, for a
/// symmetric non-negative payoff `payoff` (N × N), for at most `iterations` steps or until the
/// L1 change is below 1e-10. Returns the final strategy (on the simplex). O(N²) per step.
///
/// # Errors
/// [`FmapError::InvalidArgument`] for a non-square or empty payoff.
pub fn replicator_dynamics(payoff: MatRef<'_, f64>, iterations: usize) -> Result<Vec<f64>> {
    let n = payoff.nrows();
    if n == 0 || payoff.ncols() != n {
        return Err(FmapError::InvalidArgument(format!(
            "replicator: payoff must be square and non-empty, got {}×{}",
            payoff.nrows(),
            payoff.ncols()
        )));
    }
    let mut x = vec![1.0 / n as f64; n];
    let mut px = vec![0.0; n];
    for _ in 0..iterations {
        px.fill(0.0);
        for j in 0..n {
            let xj = x[j];
            if xj == 0.0 {
                continue;
            }
            let col = payoff.col(j);
            for i in 0..n {
                px[i] += col[i] * xj;
            }
        }
        let denom: f64 = x.iter().zip(&px).map(|(a, b)| a * b).sum();
        if denom.is_nan() || denom <= 0.0 {
            break;
        }
        let mut change = 0.0;
        for i in 0..n {
            let v = x[i] * px[i] / denom;
            change += (v - x[i]).abs();
            x[i] = v;
        }
        if change < 1e-10 {
            break;
        }
    }
    Ok(x)
}

/// Sparse matches `(source vertex, target vertex)` between two shapes from their descriptors
/// (n × q each, e.g. WKS), by the game-theoretic matcher: farthest-point samples on both
/// shapes, candidate pairs (each source sample with its `candidates_per_sample` nearest target
/// samples in descriptor space), the payoff of two candidates
/// `exp(−|d_src(a, a') − d_tgt(b, b')| / (σ · mean distance))` (fast-marching geodesics between
/// the samples, one march per sample, rayon-parallel) and zero for conflicting candidates
/// (same source or same target sample); then rounds of replicator dynamics, each extracting
/// the support of the evolutionary stable strategy as a group of mutually consistent matches
/// (one-to-one, greedily by share), removing the candidates in conflict with it, until
/// `target_matches` are selected or a group is smaller than `min_group`. Deterministic.
/// Cost: 2·n_samples marches + O(rounds · iterations · N²), N = candidates.
///
/// # Errors
/// Geodesic failures; [`FmapError::InvalidArgument`] for descriptor sizes that do not match
/// the meshes or too few vertices.
pub fn game_theoretic_matches(
    src: &TriMesh,
    tgt: &TriMesh,
    descr_src: MatRef<'_, f64>,
    descr_tgt: MatRef<'_, f64>,
    opts: &MatcherOptions,
) -> Result<Vec<(u32, u32)>> {
    if descr_src.nrows() != src.n_vertices()
        || descr_tgt.nrows() != tgt.n_vertices()
        || descr_src.ncols() != descr_tgt.ncols()
    {
        return Err(FmapError::InvalidArgument(
            "matcher: descriptor sizes do not match the meshes".into(),
        ));
    }
    let ns = opts.n_samples.min(src.n_vertices());
    let nt = opts.n_samples.min(tgt.n_vertices());
    let (fs, ft) = (FastMarching::new(src), FastMarching::new(tgt));
    let ss = fs.farthest_point_sampling(ns, 0)?;
    let st = ft.farthest_point_sampling(nt, 0)?;
    let dist_between = |fm: &FastMarching, samples: &[u32]| -> Result<Mat<f64>> {
        let srcs: Vec<SurfacePoint> = samples.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
        let fields = fm.par_distances(&srcs, None)?;
        let n = samples.len();
        // symmetrized (fast marching is not exactly symmetric)
        Ok(Mat::from_fn(n, n, |i, j| {
            0.5 * (fields[i][samples[j] as usize] + fields[j][samples[i] as usize])
        }))
    };
    let ds = dist_between(&fs, &ss)?;
    let dt = dist_between(&ft, &st)?;
    let mean = |d: &Mat<f64>| {
        let n = d.nrows();
        let mut s = 0.0;
        let mut c = 0usize;
        for j in 0..n {
            for i in 0..n {
                if i != j && d[(i, j)].is_finite() {
                    s += d[(i, j)];
                    c += 1;
                }
            }
        }
        if c > 0 { s / c as f64 } else { 1.0 }
    };
    let scale = opts.sigma * 0.5 * (mean(&ds) + mean(&dt));
    // candidates: each source sample with its nearest target samples in descriptor space
    let q = descr_src.ncols();
    let kc = opts.candidates_per_sample.max(1).min(nt);
    let mut cands: Vec<(usize, usize)> = Vec::new();
    for (a, &va) in ss.iter().enumerate() {
        let mut d: Vec<(f64, usize)> = st
            .iter()
            .enumerate()
            .map(|(b, &vb)| {
                let s: f64 = (0..q)
                    .map(|c| (descr_src[(va as usize, c)] - descr_tgt[(vb as usize, c)]).powi(2))
                    .sum();
                (s, b)
            })
            .collect();
        d.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        cands.extend(d.iter().take(kc).map(|&(_, b)| (a, b)));
    }
    let n = cands.len();
    let cols: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|j| {
            let (a2, b2) = cands[j];
            (0..n)
                .map(|i| {
                    let (a1, b1) = cands[i];
                    if a1 == a2 || b1 == b2 {
                        0.0
                    } else {
                        (-(ds[(a1, a2)] - dt[(b1, b2)]).abs() / scale).exp()
                    }
                })
                .collect()
        })
        .collect();
    let full = Mat::from_fn(n, n, |i, j| cols[j][i]);
    let mut alive = vec![true; n];
    let mut used_a = vec![false; ns];
    let mut used_b = vec![false; nt];
    let mut out: Vec<(u32, u32)> = Vec::new();
    while out.len() < opts.target_matches {
        let idx: Vec<usize> = (0..n).filter(|&i| alive[i]).collect();
        if idx.len() < opts.min_group {
            break;
        }
        let sub = Mat::from_fn(idx.len(), idx.len(), |i, j| full[(idx[i], idx[j])]);
        let x = replicator_dynamics(sub.as_ref(), opts.iterations)?;
        let xmax = x.iter().copied().fold(0.0f64, f64::max);
        let mut order: Vec<usize> = (0..idx.len())
            .filter(|&i| x[i] > opts.support * xmax)
            .collect();
        order.sort_by(|&i, &j| x[j].total_cmp(&x[i]).then(i.cmp(&j)));
        let mut group = Vec::new();
        for i in order {
            let (a, b) = cands[idx[i]];
            if !used_a[a] && !used_b[b] {
                used_a[a] = true;
                used_b[b] = true;
                group.push((a, b));
            }
        }
        if group.len() < opts.min_group {
            break;
        }
        for &(a, b) in &group {
            out.push((ss[a], st[b]));
        }
        for (i, al) in alive.iter_mut().enumerate() {
            let (a, b) = cands[i];
            if used_a[a] || used_b[b] {
                *al = false;
            }
        }
    }
    out.truncate(opts.target_matches);
    Ok(out)
}
