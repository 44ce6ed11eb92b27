//! # eval — how good is a correspondence?
//!
//! The standard protocol of the shape-matching literature (Kim et al. 2011; see the project's
//! `docs/RESULTS.md`): for every ground-truth pair `(x, y)` — `x` on the source, `y` on the
//! target — the error is the **geodesic distance on the target** between the predicted image of
//! `x` and `y`, divided by √(target area). Predicted points and ground truth may be vertices or
//! sub-vertex points ([`meshio::SurfacePoint`]: face + barycentric weights).
//!
//! * [`Evaluator`]: holds a target mesh with its fast-marching solver and computes per-point
//!   errors ([`Evaluator::errors`]), expected errors of soft maps ([`Evaluator::soft_errors`]),
//!   in parallel over points (rayon). Each distance is a fast march from the ground-truth point
//!   stopped as soon as the predicted point is reached, so a good map is cheap to score.
//! * [`Summary`]: mean, median, the cumulative curve on t = 0 … 0.25 (step 0.005) and a finer one
//!   on t = 0 … 0.1 (step 0.001).
//! * [`PairEvaluation`]: direct and symmetric ground truth ("symmetry allowed" = per pair the
//!   better mean of the two, with which one was picked), plus [`MapQuality`]: coverage (share of
//!   target vertices hit and share of target area), bijectivity (round-trip error when the
//!   backward map exists) and edge distortion.
//! * Output: everything is `serde`-serializable; [`svg::curves`] draws the cumulative curves as a
//!   standalone SVG and [`markdown_table`] writes the table that goes into `docs/RESULTS.md`.
//!
//! ```
//! use eval::{Evaluator, Summary};
//! use meshio::{SurfacePoint, primitives};
//!
//! let sphere = primitives::icosphere(3);
//! let ev = Evaluator::new(&sphere);
//! // the identity map has zero error; a map to the antipode the largest possible
//! let truth: Vec<SurfacePoint> = (0..10).map(SurfacePoint::Vertex).collect();
//! let e = ev.errors(&truth, &truth).unwrap();
//! assert!(e.iter().all(|&x| x == 0.0));
//! let s = Summary::new(&e);
//! assert_eq!(s.curve.fraction[0], 1.0);
//! ```
//!
//! Cost: one stopped march per point, O(r log r) for the r vertices closer to the ground truth
//! than the prediction; a 3000-vertex pair with 3000 points takes a fraction of a second.

use geodesics::{FastMarching, GeodesicError};
use meshio::{Correspondence, SurfacePoint, TriMesh, vec3};
use rayon::prelude::*;
use serde::Serialize;

pub mod svg;

/// Errors of the evaluation.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A predicted or ground-truth point is not on the mesh.
    #[error("point {index}: {source}")]
    BadPoint {
        /// Index in the caller's list.
        index: usize,
        /// What is wrong.
        #[source]
        source: GeodesicError,
    },
    /// Lists of different lengths, or a map that does not cover a ground-truth source point.
    #[error("{0}")]
    Mismatch(String),
    /// A mesh without area.
    #[error("the target mesh has zero area")]
    ZeroArea,
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, EvalError>;

/// Geodesic-error computations on one target mesh.
pub struct Evaluator<'a> {
    mesh: &'a TriMesh,
    fm: FastMarching,
    sqrt_area: f64,
}

impl<'a> Evaluator<'a> {
    /// Prepares the fast-marching solver of `target`. O(f).
    pub fn new(target: &'a TriMesh) -> Evaluator<'a> {
        Evaluator {
            mesh: target,
            fm: FastMarching::new(target),
            sqrt_area: target.total_area().sqrt(),
        }
    }

    /// √(target area), the normalization of every error (mesh units).
    pub fn sqrt_area(&self) -> f64 {
        self.sqrt_area
    }

    /// The target mesh.
    pub fn mesh(&self) -> &TriMesh {
        self.mesh
    }

    /// Normalized geodesic errors `d(predicted[k], truth[k]) / √area` for every k. Points on
    /// another component than their ground truth get `f64::INFINITY`.
    ///
    /// # Errors
    /// [`EvalError::Mismatch`] for lists of different lengths, [`EvalError::BadPoint`] for a point
    /// not on the mesh, [`EvalError::ZeroArea`].
    pub fn errors(&self, predicted: &[SurfacePoint], truth: &[SurfacePoint]) -> Result<Vec<f64>> {
        Ok(self
            .errors_many(&[predicted], truth)?
            .pop()
            .unwrap_or_default())
    }

    /// [`Evaluator::errors`] for several maps at once: `out[m][k]` is the error of
    /// `predicted[m][k]`. One march per ground-truth point serves every map (it stops one reach
    /// of the mesh past the farthest prediction,
    /// [`geodesics::FastMarching::surface_distances_stopped`], so a map's errors do not depend
    /// on the other maps), and scoring five methods costs about one.
    ///
    /// # Errors
    /// As [`Evaluator::errors`].
    pub fn errors_many(
        &self,
        predicted: &[&[SurfacePoint]],
        truth: &[SurfacePoint],
    ) -> Result<Vec<Vec<f64>>> {
        if let Some(p) = predicted.iter().find(|p| p.len() != truth.len()) {
            return Err(EvalError::Mismatch(format!(
                "{} predicted points for {} ground-truth points",
                p.len(),
                truth.len()
            )));
        }
        if self.sqrt_area <= 0.0 {
            return Err(EvalError::ZeroArea);
        }
        for list in predicted.iter().copied().chain(std::iter::once(truth)) {
            for (index, p) in list.iter().enumerate() {
                self.fm
                    .check_sources(std::slice::from_ref(p))
                    .map_err(|source| EvalError::BadPoint { index, source })?;
            }
        }
        let per_point: Vec<Vec<f64>> = truth
            .par_iter()
            .enumerate()
            .map_init(
                || (self.fm.workspace(), Vec::new()),
                |(ws, targets), (k, t)| {
                    targets.clear();
                    targets.extend(predicted.iter().map(|p| p[k]));
                    if targets.iter().all(|p| same_point(self.mesh, t, p)) {
                        return vec![0.0; targets.len()];
                    }
                    let d = self
                        .fm
                        .surface_distances_stopped(ws, t, targets)
                        .unwrap_or_else(|_| vec![f64::INFINITY; targets.len()]);
                    targets
                        .iter()
                        .zip(d)
                        .map(|(p, d)| {
                            if same_point(self.mesh, t, p) {
                                0.0
                            } else {
                                d / self.sqrt_area
                            }
                        })
                        .collect()
                },
            )
            .collect();
        Ok((0..predicted.len())
            .map(|m| per_point.iter().map(|row| row[m]).collect())
            .collect())
    }

    /// Expected errors of a soft map: for ground-truth point k with predicted distribution
    /// `weights[k] = [(target vertex j, T_kj), …]`, `Σ_j T_kj d(j, truth[k]) / Σ_j T_kj / √area`.
    /// Each distance field is a march from `truth[k]` with a radius grown (doubling from 1.5× the
    /// largest Euclidean distance) until every vertex of the support is reached.
    ///
    /// # Errors
    /// As [`Evaluator::errors`]; an empty or all-zero distribution is a [`EvalError::Mismatch`].
    pub fn soft_errors(
        &self,
        weights: &[Vec<(u32, f64)>],
        truth: &[SurfacePoint],
    ) -> Result<Vec<f64>> {
        if weights.len() != truth.len() {
            return Err(EvalError::Mismatch(format!(
                "{} distributions for {} ground-truth points",
                weights.len(),
                truth.len()
            )));
        }
        let nv = self.mesh.n_vertices();
        for (k, w) in weights.iter().enumerate() {
            let total: f64 = w.iter().map(|x| x.1).sum();
            if w.is_empty() || total.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return Err(EvalError::Mismatch(format!(
                    "distribution {k} is empty or not positive"
                )));
            }
            if let Some(&(j, _)) = w.iter().find(|x| x.0 as usize >= nv) {
                return Err(EvalError::BadPoint {
                    index: k,
                    source: GeodesicError::VertexOutOfRange {
                        index: 0,
                        vertex: j,
                        n_vertices: nv,
                    },
                });
            }
        }
        let pos = self.mesh.positions();
        let slack = 2.0 * self.mesh.mean_edge_length();
        truth
            .par_iter()
            .zip(weights.par_iter())
            .enumerate()
            .map_init(
                || self.fm.workspace(),
                |ws, (k, (t, w))| {
                    let x = self.mesh.point_position(t);
                    let far = w
                        .iter()
                        .map(|&(j, _)| vec3::dist(x, pos[j as usize]))
                        .fold(0.0, f64::max);
                    let mut r = 1.5 * far + slack;
                    loop {
                        self.fm
                            .march(ws, std::slice::from_ref(t), Some(r))
                            .map_err(|source| EvalError::BadPoint { index: k, source })?;
                        let all = w.iter().all(|&(j, _)| ws.distance(j).is_finite());
                        if all || r > 1e3 * self.sqrt_area {
                            break;
                        }
                        r *= 2.0;
                    }
                    let total: f64 = w.iter().map(|x| x.1).sum();
                    let e: f64 = w.iter().map(|&(j, tw)| tw * ws.distance(j)).sum();
                    Ok(e / total / self.sqrt_area)
                },
            )
            .collect()
    }
}

fn same_point(mesh: &TriMesh, a: &SurfacePoint, b: &SurfacePoint) -> bool {
    match (a, b) {
        (SurfacePoint::Vertex(x), SurfacePoint::Vertex(y)) => x == y,
        _ => mesh.point_position(a) == mesh.point_position(b),
    }
}

/// A cumulative error curve: `fraction[i]` = share of points with error ≤ `thresholds[i]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Curve {
    /// Error thresholds (normalized units).
    pub thresholds: Vec<f64>,
    /// Share of points at or below each threshold, in [0, 1].
    pub fraction: Vec<f64>,
}

impl Curve {
    /// The curve of `errors` on `t = 0, step, …, max` (inclusive, `round(max/step) + 1` points).
    pub fn new(errors: &[f64], max: f64, step: f64) -> Curve {
        let n = (max / step).round() as usize + 1;
        let thresholds: Vec<f64> = (0..n).map(|i| i as f64 * step).collect();
        let mut sorted: Vec<f64> = errors.to_vec();
        sorted.sort_by(f64::total_cmp);
        let fraction = thresholds
            .iter()
            .map(|&t| {
                if sorted.is_empty() {
                    0.0
                } else {
                    // small tolerance so that errors computed as exactly t count at t
                    sorted.partition_point(|&e| e <= t + 1e-12) as f64 / sorted.len() as f64
                }
            })
            .collect();
        Curve {
            thresholds,
            fraction,
        }
    }

    /// Area under the curve divided by its width (1 = every error is zero).
    pub fn auc(&self) -> f64 {
        if self.thresholds.len() < 2 {
            return self.fraction.first().copied().unwrap_or(0.0);
        }
        let mut a = 0.0;
        for i in 1..self.thresholds.len() {
            a += 0.5
                * (self.fraction[i] + self.fraction[i - 1])
                * (self.thresholds[i] - self.thresholds[i - 1]);
        }
        a / (self.thresholds[self.thresholds.len() - 1] - self.thresholds[0])
    }
}

/// Statistics of a list of normalized errors.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// Number of points.
    pub n: usize,
    /// Mean error (infinite errors count as their own: the mean is then infinite).
    pub mean: f64,
    /// Median error.
    pub median: f64,
    /// Largest error.
    pub max: f64,
    /// Cumulative curve on t = 0 … 0.25, step 0.005 (the usual figure).
    pub curve: Curve,
    /// Cumulative curve on t = 0 … 0.1, step 0.001.
    pub fine_curve: Curve,
}

impl Summary {
    /// Summarizes `errors` (empty input gives zeros with `n = 0`).
    pub fn new(errors: &[f64]) -> Summary {
        let n = errors.len();
        let mut s = errors.to_vec();
        s.sort_by(f64::total_cmp);
        let median = if n == 0 {
            0.0
        } else if n % 2 == 1 {
            s[n / 2]
        } else {
            0.5 * (s[n / 2 - 1] + s[n / 2])
        };
        Summary {
            n,
            mean: if n == 0 {
                0.0
            } else {
                s.iter().sum::<f64>() / n as f64
            },
            median,
            max: s.last().copied().unwrap_or(0.0),
            curve: Curve::new(errors, 0.25, 0.005),
            fine_curve: Curve::new(errors, 0.1, 0.001),
        }
    }
}

/// Which ground truth gave the "symmetry allowed" figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Picked {
    /// The direct ground truth.
    Direct,
    /// The left–right symmetric ground truth.
    Symmetric,
}

/// Map-quality figures that need no ground truth.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MapQuality {
    /// Share of target vertices that are the image of at least one source vertex.
    pub coverage_vertices: f64,
    /// Share of the target area (lumped vertex areas) covered by those vertices.
    pub coverage_area: f64,
    /// Mean over source edges of |ℓ_target / ℓ_source − 1|, with ℓ the Euclidean length of an edge
    /// and of its image after both meshes are scaled to unit area; edges whose ends map to the
    /// same vertex count as ratio 0.
    pub edge_distortion: f64,
    /// Mean round-trip error d_source(x, back(forward(x))) / √(source area), when the backward
    /// map was given.
    pub bijectivity: Option<f64>,
}

/// Share of the target vertices `0..n_target` that are the image of at least one entry of
/// `map` (a vertex map's coverage; entries `>= n_target` are ignored). `0` for an empty target.
/// O(len + n_target).
pub fn vertex_coverage(map: &[u32], n_target: usize) -> f64 {
    let mut hit = vec![false; n_target];
    let mut count = 0usize;
    for &v in map {
        if let Some(h) = hit.get_mut(v as usize)
            && !*h
        {
            *h = true;
            count += 1;
        }
    }
    count as f64 / n_target.max(1) as f64
}

/// Map quality of a vertex map `forward` (source vertex → target vertex), optionally with the
/// backward map (target vertex → source vertex) for the round-trip error.
///
/// # Errors
/// [`EvalError::Mismatch`] for maps of the wrong length or with out-of-range entries.
pub fn map_quality(
    source: &TriMesh,
    target: &TriMesh,
    forward: &[u32],
    backward: Option<&[u32]>,
) -> Result<MapQuality> {
    if forward.len() != source.n_vertices() {
        return Err(EvalError::Mismatch(format!(
            "the map has {} entries for {} source vertices",
            forward.len(),
            source.n_vertices()
        )));
    }
    if forward.iter().any(|&v| v as usize >= target.n_vertices()) {
        return Err(EvalError::Mismatch(
            "the map points outside the target".into(),
        ));
    }
    let mut hit = vec![false; target.n_vertices()];
    for &v in forward {
        hit[v as usize] = true;
    }
    let areas = target.vertex_areas();
    let total: f64 = areas.iter().sum();
    let coverage_vertices = vertex_coverage(forward, target.n_vertices());
    let coverage_area = hit
        .iter()
        .zip(&areas)
        .filter(|(h, _)| **h)
        .map(|(_, a)| a)
        .sum::<f64>()
        / total.max(f64::MIN_POSITIVE);
    let (ss, st) = (source.total_area().sqrt(), target.total_area().sqrt());
    let edges = source.topology().edges();
    let mut dist = 0.0;
    for &[a, b] in edges {
        let ls = source.edge_length(a, b) / ss;
        let lt = target.edge_length(forward[a as usize], forward[b as usize]) / st;
        dist += if ls > 0.0 { (lt / ls - 1.0).abs() } else { 0.0 };
    }
    let edge_distortion = if edges.is_empty() {
        0.0
    } else {
        dist / edges.len() as f64
    };
    let bijectivity = match backward {
        None => None,
        Some(back) => {
            if back.len() != target.n_vertices()
                || back.iter().any(|&v| v as usize >= source.n_vertices())
            {
                return Err(EvalError::Mismatch(
                    "the backward map does not fit the meshes".into(),
                ));
            }
            let ev = Evaluator::new(source);
            let truth: Vec<SurfacePoint> = (0..source.n_vertices() as u32)
                .map(SurfacePoint::Vertex)
                .collect();
            let round: Vec<SurfacePoint> = forward
                .iter()
                .map(|&t| SurfacePoint::Vertex(back[t as usize]))
                .collect();
            let e = ev.errors(&round, &truth)?;
            Some(e.iter().sum::<f64>() / e.len().max(1) as f64)
        }
    };
    Ok(MapQuality {
        coverage_vertices,
        coverage_area,
        edge_distortion,
        bijectivity,
    })
}

/// The predicted target point of every ground-truth source point: `map[v]` for a vertex `v`,
/// and for a face point the prediction of its heaviest corner (documented approximation).
///
/// # Errors
/// [`EvalError::Mismatch`] when a ground-truth source point is not covered by `map`.
pub fn predictions(
    map: &[SurfacePoint],
    gt: &Correspondence,
    source_faces: &[[u32; 3]],
) -> Result<Vec<SurfacePoint>> {
    gt.source
        .iter()
        .map(|s| {
            let v = match *s {
                SurfacePoint::Vertex(v) => v,
                SurfacePoint::Face { face, .. } if (face as usize) < source_faces.len() => {
                    s.nearest_vertex(source_faces)
                }
                SurfacePoint::Face { face, .. } => {
                    return Err(EvalError::Mismatch(format!(
                        "ground-truth source face {face} out of range"
                    )));
                }
            };
            map.get(v as usize).copied().ok_or_else(|| {
                EvalError::Mismatch(format!("the map has no entry for source vertex {v}"))
            })
        })
        .collect()
}

/// Everything measured on one pair for one map.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairEvaluation {
    /// Errors against the direct ground truth.
    pub direct: Summary,
    /// Errors against the symmetric ground truth, when there is one.
    pub symmetric: Option<Summary>,
    /// Which one has the lower mean ("symmetry allowed"); `Direct` without a symmetric truth.
    pub picked: Picked,
    /// The "symmetry allowed" mean: min(direct, symmetric).
    pub best_mean: f64,
    /// Coverage, distortion, bijectivity (only for vertex maps; `None` for sub-vertex maps).
    pub quality: Option<MapQuality>,
}

/// Scores `map` (one predicted target point per source vertex) against the direct and, if given,
/// the symmetric ground truth on `ev`'s target. Quality figures are computed when every predicted
/// point is a vertex (`source` is needed for them).
///
/// # Errors
/// As [`Evaluator::errors`] and [`predictions`].
pub fn evaluate_pair(
    ev: &Evaluator<'_>,
    source: &TriMesh,
    map: &[SurfacePoint],
    gt: &Correspondence,
    sym: Option<&Correspondence>,
) -> Result<PairEvaluation> {
    Ok(evaluate_maps(ev, source, &[map], gt, sym)?
        .pop()
        .expect("one map in, one evaluation out"))
}

/// [`evaluate_pair`] for several maps of the same pair, sharing the marches
/// ([`Evaluator::errors_many`]).
///
/// # Errors
/// As [`evaluate_pair`].
pub fn evaluate_maps(
    ev: &Evaluator<'_>,
    source: &TriMesh,
    maps: &[&[SurfacePoint]],
    gt: &Correspondence,
    sym: Option<&Correspondence>,
) -> Result<Vec<PairEvaluation>> {
    let score = |truth: &Correspondence| -> Result<Vec<Summary>> {
        let preds = maps
            .iter()
            .map(|m| predictions(m, truth, source.faces()))
            .collect::<Result<Vec<_>>>()?;
        let refs: Vec<&[SurfacePoint]> = preds.iter().map(|p| p.as_slice()).collect();
        Ok(ev
            .errors_many(&refs, &truth.target)?
            .iter()
            .map(|e| Summary::new(e))
            .collect())
    };
    let direct = score(gt)?;
    let symmetric = match sym {
        Some(s) => Some(score(s)?),
        None => None,
    };
    let mut out = Vec::with_capacity(maps.len());
    for (m, d) in direct.into_iter().enumerate() {
        let symmetric = symmetric.as_ref().map(|s| s[m].clone());
        let (picked, best_mean) = match &symmetric {
            Some(s) if s.mean < d.mean => (Picked::Symmetric, s.mean),
            _ => (Picked::Direct, d.mean),
        };
        let vertex_map: Option<Vec<u32>> = maps[m]
            .iter()
            .map(|p| match p {
                SurfacePoint::Vertex(v) => Some(*v),
                _ => None,
            })
            .collect();
        let quality = match vertex_map {
            Some(vm) => Some(map_quality(source, ev.mesh(), &vm, None)?),
            None => None,
        };
        out.push(PairEvaluation {
            direct: d,
            symmetric,
            picked,
            best_mean,
            quality,
        });
    }
    Ok(out)
}

/// A markdown table with one row per `(label, evaluation)`: direct mean and median,
/// symmetry-allowed mean (and which truth), coverage, and, for several rows, their average.
pub fn markdown_table(rows: &[(String, &PairEvaluation)]) -> String {
    let mut s = String::from(
        "| pair / method | direct mean | direct median | sym-allowed mean | picked | coverage (vertices) | coverage (area) |\n|---|---|---|---|---|---|---|\n",
    );
    let fmt_opt = |x: Option<f64>| x.map(|v| format!("{v:.3}")).unwrap_or_else(|| "–".into());
    for (label, e) in rows {
        s.push_str(&format!(
            "| {label} | {:.4} | {:.4} | {:.4} | {:?} | {} | {} |\n",
            e.direct.mean,
            e.direct.median,
            e.best_mean,
            e.picked,
            fmt_opt(e.quality.as_ref().map(|q| q.coverage_vertices)),
            fmt_opt(e.quality.as_ref().map(|q| q.coverage_area)),
        ));
    }
    if rows.len() > 1 {
        let n = rows.len() as f64;
        let avg =
            |f: &dyn Fn(&PairEvaluation) -> f64| rows.iter().map(|(_, e)| f(e)).sum::<f64>() / n;
        s.push_str(&format!(
            "| **average ({} rows)** | **{:.4}** | **{:.4}** | **{:.4}** | | | |\n",
            rows.len(),
            avg(&|e| e.direct.mean),
            avg(&|e| e.direct.median),
            avg(&|e| e.best_mean),
        ));
    }
    s
}

/// The examples of the crate's README, run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
