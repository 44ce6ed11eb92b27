//! Scores of a candidate sample map that need no ground truth. Each is 0 for a perfect
//! isometry-preserving, orientation-preserving bijection and grows as the map goes wrong.

use serde::{Deserialize, Serialize};

use super::sampled::Sampled;

/// The measures of one candidate map between the samples of two shapes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Scores {
    /// Metric distortion: mean over sample pairs of `|d_s(i, j) − d_t(T i, T j)|`, divided by
    /// the mean source distance (biharmonic distances). An arm or leg swap distorts; a mirror
    /// flip does not (it is an isometry).
    pub distortion: f64,
    /// Share of the orientation probes (small sample triangles) whose image is reversed
    /// relative to the target's normals: ≈ 0 for a direct map, ≈ 1 for a mirror flip.
    pub orientation: f64,
    /// Descriptor mismatch: mean `‖f_s(i) − f_t(T i)‖²` over the samples divided by its value
    /// over all sample pairs (1 = no better than a random map).
    pub descriptor: f64,
    /// Share of the target samples that are the image of some source sample.
    pub coverage: f64,
    /// Round trip: mean biharmonic distance from a source sample to its image mapped back by the
    /// inverse of the functional map, over the mean source distance.
    pub round_trip: f64,
    /// Chirality mismatch: like [`Scores::descriptor`] for the chiral descriptors (which
    /// change sign where the map mirrors the surface).
    pub chirality: f64,
    /// Laplacian commutativity of the functional map `c`:
    /// `Σ c_ij² (μ_i − λ_j)² / Σ c_ij² (μ_i² + λ_j²)` with λ, μ the source and target
    /// eigenvalues (0 when `c` maps eigenfunctions to eigenfunctions of the same eigenvalue, as
    /// an isometry does; 0 also when no map is given).
    pub laplacian: f64,
    /// Orthogonality defect of `c`: `‖cᵀc − I‖_F / √k` (0 for an area-preserving map).
    pub orthogonality: f64,
}

/// Computes every [`Scores`] measure of the sample map `map` (source sample → target sample)
/// with inverse `inverse` (target sample → source sample). O(s² + s q).
pub(crate) fn scores(map: &[u32], inverse: &[u32], src: &Sampled, tgt: &Sampled) -> Scores {
    Scores {
        laplacian: 0.0,
        orthogonality: 0.0,
        distortion: distortion(map, src, tgt),
        orientation: orientation(map, src, tgt),
        descriptor: mismatch(map, src.descr.as_ref(), tgt.descr.as_ref()),
        chirality: mismatch(map, src.chiral.as_ref(), tgt.chiral.as_ref()),
        coverage: coverage(map, tgt.len()),
        round_trip: round_trip(map, inverse, src),
    }
}

fn distortion(map: &[u32], src: &Sampled, tgt: &Sampled) -> f64 {
    let s = map.len();
    let mut sum = 0.0;
    for j in 0..s {
        let tj = map[j] as usize;
        for i in 0..j {
            let ti = map[i] as usize;
            sum += (src.dist[(i, j)] - tgt.dist[(ti, tj)]).abs();
        }
    }
    let pairs = (s * (s - 1) / 2).max(1) as f64;
    sum / pairs / src.mean_dist.max(f64::MIN_POSITIVE)
}

fn orientation(map: &[u32], src: &Sampled, tgt: &Sampled) -> f64 {
    super::sampled::reversed_share(map, &src.probes, &tgt.pos, &tgt.normals)
}

fn mismatch(map: &[u32], a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>) -> f64 {
    let (s, q) = (a.nrows(), a.ncols());
    if q == 0 {
        return 0.0;
    }
    let sq = |i: usize, j: usize| -> f64 {
        (0..q)
            .map(|c| {
                let d = a[(i, c)] - b[(j, c)];
                d * d
            })
            .sum()
    };
    let matched: f64 = (0..s).map(|i| sq(i, map[i] as usize)).sum::<f64>() / s as f64;
    // the all-pairs mean, from the means and second moments of both sample sets
    let t = b.nrows();
    let mut mean_s = vec![0.0; q];
    let mut mean_t = vec![0.0; q];
    let mut m2 = 0.0;
    for c in 0..q {
        for i in 0..s {
            mean_s[c] += a[(i, c)] / s as f64;
            m2 += a[(i, c)].powi(2) / s as f64;
        }
        for j in 0..t {
            mean_t[c] += b[(j, c)] / t as f64;
            m2 += b[(j, c)].powi(2) / t as f64;
        }
    }
    let cross_term: f64 = (0..q).map(|c| 2.0 * mean_s[c] * mean_t[c]).sum();
    let random = (m2 - cross_term).max(f64::MIN_POSITIVE);
    matched / random
}

fn coverage(map: &[u32], n_target: usize) -> f64 {
    let mut hit = vec![false; n_target];
    for &j in map {
        hit[j as usize] = true;
    }
    hit.iter().filter(|&&h| h).count() as f64 / n_target.max(1) as f64
}

fn round_trip(map: &[u32], inverse: &[u32], src: &Sampled) -> f64 {
    let s = map.len();
    let sum: f64 = (0..s)
        .map(|i| src.dist[(i, inverse[map[i] as usize] as usize)])
        .sum();
    sum / s as f64 / src.mean_dist.max(f64::MIN_POSITIVE)
}

/// [`Scores::laplacian`] and [`Scores::orthogonality`] of `c` (`k_t × k_s`) with source and
/// target eigenvalues `ev_s`, `ev_t`. O(k³).
pub fn spectral_scores(c: faer::MatRef<'_, f64>, ev_s: &[f64], ev_t: &[f64]) -> (f64, f64) {
    let (kt, ks) = (c.nrows(), c.ncols());
    let (mut num, mut den) = (0.0, 0.0);
    for j in 0..ks {
        for i in 0..kt {
            let w = c[(i, j)] * c[(i, j)];
            num += w * (ev_t[i] - ev_s[j]).powi(2);
            den += w * (ev_t[i].powi(2) + ev_s[j].powi(2));
        }
    }
    let lap = if den > 0.0 { num / den } else { 0.0 };
    let mut defect = 0.0;
    for a in 0..ks {
        for b in 0..ks {
            let mut g = 0.0;
            for i in 0..kt {
                g += c[(i, a)] * c[(i, b)];
            }
            if a == b {
                g -= 1.0;
            }
            defect += g * g;
        }
    }
    (lap, (defect / ks.max(1) as f64).sqrt())
}
