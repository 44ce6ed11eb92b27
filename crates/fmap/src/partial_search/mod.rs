//! A partial-aware initialization search for [`crate::partial::partial_fmap`]: candidate maps
//! of a **part** into a **whole**, each refined by a partial ZoomOut on farthest-point samples,
//! scored without ground truth by quantities that stay valid when one shape is a piece of the
//! other; the best one starts PFM.
//!
//! Candidates:
//! * every candidate of the full-shape search ([`crate::search::search`] run on the part and
//!   the whole, with the pipeline's search options: the descriptor solve and the sign flips
//!   `diag(1, ±1, …)` of the first eigenfunctions, each after its sampled ZoomOut, plain and
//!   chirally steered, and the extension's and lifted starts when its margin asks for them;
//!   not its anchor-triplet starts, whose biharmonic distances a cut changes), its map cut to
//!   the partial rank;
//! * the sign flips on the **slanted** diagonal of a small partial map (whole size
//!   [`PartialSearchOptions::sign_k`], part size the rank `r` of [`crate::partial::partial_rank`]:
//!   `C[round(i k / r), i] = ±1`);
//! * **anchor triplets** (module `anchors`): three part samples away from the boundary matched
//!   by descriptors to coarse whole samples, kept when their geodesic distances agree, each
//!   extended to all part samples by trilateration: of the `4 · anchor_keep` triplets whose
//!   distances agree best, the best [`PartialSearchOptions::anchor_keep`] distinct maps by the
//!   total score below.
//!
//! Each is refined by a sampled partial ZoomOut (whole size from
//! [`PartialSearchOptions::k_start`] to [`PartialSearchOptions::k_end`], the part's size
//! following the rank rule; point maps searched among the whole's samples) and scored
//! ([`PartialScores`]):
//! * **distortion** of **geodesic** distances between part samples and between their images:
//!   the part's intrinsic distances are at least the whole's between the corresponding points
//!   (equal for cuts away from the cut, longer around holes), so the median relative
//!   difference (robust to the pairs whose path crosses a removed region) and the mean
//!   violation `max(0, d_W(T i, T j) − d_P(i, j))` (valid for every pair) both vanish for
//!   the true map;
//! * **orientation**: the share of small part-sample triangles whose image is reversed on the
//!   whole (≈ 1 for a mirror flip, which is an isometry and invisible to the distortion);
//! * **descriptor** mismatch of the common-grid WKS (1 = no better than a random map).
//!
//! Total = `distortion + w_mean · mean_distortion + w_violation · violation + w_orientation ·
//! orientation + w_descriptor · descriptor` (weights tuned on the even-numbered generated
//! parts, confirmed on the odd ones: docs/RESULTS.md, "The partial-aware start"); the
//! winner's map starts PFM.
//! Everything is deterministic.

use std::time::Instant;

use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::{MatRef, Side};
use geodesics::FastMarching;
use meshio::SurfacePoint;
use serde::{Deserialize, Serialize};

use crate::anchors::sq_dist;
use crate::error::{FmapError, Result};
use crate::map::{FunctionalMap, mat_mul, nearest_neighbors};
use crate::partial::{PartialPair, partial_point_map, partial_rank};
use crate::pipeline::{InitialSolve, PipelineOptions, PreparedShape};
use crate::search::farthest_points;
use crate::search::sampled::{orientation_probes, reversed_share};

mod anchors;

/// Options of [`partial_search`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct PartialSearchOptions {
    /// Farthest-point samples of the part (default 150).
    pub part_samples: usize,
    /// Farthest-point samples of the whole, the candidate images (default 1000: with 400 the
    /// true map's sample distortion was dominated by the snapping to samples).
    pub whole_samples: usize,
    /// Include the full-shape search's candidates (default true; its options are the
    /// pipeline's [`PipelineOptions::search`], or [`SearchOptions::default`](crate::search::SearchOptions::default) when off,
    /// always without its anchor triplets, whose biharmonic distances a cut changes: this
    /// search makes its own from geodesic distances).
    pub full_candidates: bool,
    /// Whole size of the slanted sign-flip candidates (default 10: 2^(r−1) candidates, r the
    /// partial rank at that size, 16–128 on the generated parts; 0 or 1 disables them).
    pub sign_k: usize,
    /// The sampled partial ZoomOut starts at this whole size (default 10) ...
    pub k_start: usize,
    /// ... and grows by [`PartialSearchOptions::step`] to this one (default 40).
    pub k_end: usize,
    /// Growth per step (default 2).
    pub step: usize,
    /// Weight of [`PartialScores::mean_distortion`] (default 1; the median
    /// [`PartialScores::distortion`] has weight 1).
    pub w_mean_distortion: f64,
    /// Weight of [`PartialScores::violation`] (default 0).
    pub w_violation: f64,
    /// Weight of [`PartialScores::orientation`] (default 0.25).
    pub w_orientation: f64,
    /// Weight of [`PartialScores::descriptor`] (default 0.3).
    pub w_descriptor: f64,
    /// Part anchors of the anchor-triplet candidates: the first this many part samples (in
    /// farthest-point order) at least a tenth of the mean part distance from the part's
    /// boundary (default 8; below 3, or [`PartialSearchOptions::anchor_keep`] = 0, disables
    /// the family). The triplet test costs O(C(anchor_part, 3) · anchor_matches³).
    pub anchor_part: usize,
    /// Whole anchors are chosen among the first this many whole samples (default 150).
    pub anchor_pool: usize,
    /// Whole candidates per part anchor, nearest by descriptor (default 6).
    pub anchor_matches: usize,
    /// Anchor-triplet candidates kept (distinct maps, best total first; default 8): of the
    /// `4 · anchor_keep` triplets whose distances agree best, each trilaterated (O(s_P s_W))
    /// and scored; the kept ones are refined like the other candidates.
    pub anchor_keep: usize,
}

impl Default for PartialSearchOptions {
    fn default() -> Self {
        PartialSearchOptions {
            part_samples: 150,
            whole_samples: 1000,
            full_candidates: true,
            sign_k: 10,
            k_start: 10,
            k_end: 40,
            step: 2,
            w_mean_distortion: 1.0,
            w_violation: 0.0,
            w_orientation: 0.25,
            w_descriptor: 0.3,
            anchor_part: 8,
            anchor_pool: 150,
            anchor_matches: 6,
            anchor_keep: 8,
        }
    }
}

/// The ground-truth-free scores of one candidate (samples of the part → samples of the whole).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PartialScores {
    /// Median over part-sample pairs of `|d_P(i, j) − d_W(T i, T j)|`, over the mean part
    /// distance (geodesic distances).
    pub distortion: f64,
    /// Mean over pairs of `max(0, d_W(T i, T j) − d_P(i, j))`, over the mean part distance:
    /// a true map never stretches (the part's distances bound the whole's).
    pub violation: f64,
    /// Mean over pairs of `|d_P − d_W|` over the mean part distance (not robust to holes; for
    /// reference).
    pub mean_distortion: f64,
    /// Share of the part's orientation probes whose image is reversed (mirror flip ≈ 1).
    pub orientation: f64,
    /// Descriptor mismatch: mean `‖f_P(i) − f_W(T i)‖²` over the mean over all sample pairs.
    pub descriptor: f64,
    /// Area share of the whole's samples hit (the whole's Voronoi cells of the images).
    pub coverage: f64,
}

/// One candidate of [`partial_search`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartialCandidate {
    /// `full:<label of the full search>`, `slanted-signs+-…` or `anchors:a,b,c>A,B,C` (sample
    /// positions of the part's and the whole's anchors).
    pub label: String,
    /// Its scores after the sampled partial ZoomOut.
    pub scores: PartialScores,
    /// The weighted total (lower is better).
    pub total: f64,
}

/// What [`partial_search`] considered and chose.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PartialSearchReport {
    /// Every candidate, in the order generated.
    pub candidates: Vec<PartialCandidate>,
    /// Index of the winner.
    pub winner: usize,
    /// Total of the best candidate whose map differs from the winner's (mean geodesic distance
    /// between their images above a tenth of the mean whole-sample distance) minus the
    /// winner's; `None` when all agree.
    pub margin: Option<f64>,
    /// Index (in `candidates`) of the full-shape search's own choice, when it ran.
    pub full_winner: Option<usize>,
    /// Wall-clock seconds (full-shape search included).
    pub seconds: f64,
}

/// The result of [`partial_search`].
#[derive(Clone, Debug)]
pub struct PartialSearchResult {
    /// The winner's map (`k_end × r(k_end)`, whole × part coefficients).
    pub fmap: FunctionalMap,
    /// Its full-resolution point map part → whole (nearest neighbours in the embedding).
    pub map: Vec<u32>,
    /// The report.
    pub report: PartialSearchReport,
    /// The part's sample vertices.
    pub part_samples: Vec<u32>,
    /// Every candidate's sample map (part sample → **whole vertex**), as `report.candidates`.
    pub sample_maps: Vec<Vec<u32>>,
}

/// A shape reduced to farthest-point samples with geodesic distances between them.
struct Samples {
    ids: Vec<u32>,
    phi: Mat<f64>,
    geo: Mat<f64>,
    mean: f64,
    pos: Vec<[f64; 3]>,
    normals: Vec<[f64; 3]>,
    descr: Mat<f64>,
}

impl Samples {
    fn new(shape: &PreparedShape, n: usize) -> Result<Samples> {
        let ids = farthest_points(&shape.mesh, n);
        let s = ids.len();
        if s < 8 {
            return Err(FmapError::InvalidArgument(format!(
                "partial search needs at least 8 samples, the mesh gives {s}"
            )));
        }
        let fm = FastMarching::new(&shape.mesh);
        let src: Vec<SurfacePoint> = ids.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
        let fields = fm
            .par_distances(&src, None)
            .map_err(|e| FmapError::InvalidArgument(format!("partial search geodesics: {e}")))?;
        // symmetrized; unreachable pairs (several components) at the largest finite distance
        let mut geo = Mat::from_fn(s, s, |i, j| fields[i][ids[j] as usize]);
        let big = (0..s)
            .flat_map(|i| (0..s).map(move |j| (i, j)))
            .map(|(i, j)| geo[(i, j)])
            .filter(|d| d.is_finite())
            .fold(0.0, f64::max);
        for j in 0..s {
            for i in 0..j {
                let (a, b) = (geo[(i, j)], geo[(j, i)]);
                let v = match (a.is_finite(), b.is_finite()) {
                    (true, true) => 0.5 * (a + b),
                    (true, false) => a,
                    (false, true) => b,
                    _ => big,
                };
                geo[(i, j)] = v;
                geo[(j, i)] = v;
            }
            geo[(j, j)] = 0.0;
        }
        let mut sum = 0.0;
        for j in 0..s {
            for i in 0..j {
                sum += geo[(i, j)];
            }
        }
        let mean = sum / (s * (s - 1) / 2) as f64;
        let b = &shape.basis;
        let phi = Mat::from_fn(s, b.k(), |i, c| b.vectors[(ids[i] as usize, c)]);
        let all_p = shape.mesh.positions();
        let all_n = shape.mesh.vertex_normals();
        let d = &shape.descriptors;
        Ok(Samples {
            phi,
            geo,
            mean,
            pos: ids.iter().map(|&v| all_p[v as usize]).collect(),
            normals: ids.iter().map(|&v| all_n[v as usize]).collect(),
            descr: Mat::from_fn(s, d.ncols(), |i, c| d[(ids[i] as usize, c)]),
            ids,
        })
    }
}

/// The sample map of a partial `c` (`k_W × r`): part sample → nearest whole sample in the
/// embedding (`Φ_P[i, :r]` vs `Ψ_W[a, :k_W] c`).
fn sample_map(c: MatRef<'_, f64>, part: &Samples, whole: &Samples) -> Result<Vec<u32>> {
    let (kw, r) = (c.nrows(), c.ncols());
    let emb = mat_mul(whole.phi.as_ref().subcols(0, kw), c);
    nearest_neighbors(part.phi.as_ref().subcols(0, r), emb.as_ref())
}

/// Least-squares `k_W × r` map of a sample map: `c = (Φ_P⁺ Ψ_W[map, :k_W])ᵀ` on the part's
/// samples.
fn fit(map: &[u32], part: &Samples, whole: &Samples, kw: usize, r: usize) -> Result<Mat<f64>> {
    let a = part.phi.as_ref().subcols(0, r);
    let g = mat_mul(a.transpose(), a);
    let llt = g.llt(Side::Lower).map_err(|e| {
        FmapError::LinearAlgebra(format!(
            "partial search: the part's sample basis of size {r} is rank-deficient ({e:?})"
        ))
    })?;
    let b = Mat::from_fn(map.len(), kw, |i, c| whole.phi[(map[i] as usize, c)]);
    let mut x = mat_mul(a.transpose(), b.as_ref()); // r × kw
    llt.solve_in_place(x.as_mut());
    Ok(x.transpose().to_owned())
}

/// The scores of a sample map; `random` is [`random_mismatch`] of the two sample sets.
fn scores(
    map: &[u32],
    part: &Samples,
    whole: &Samples,
    probes: &[[u32; 3]],
    random: f64,
) -> PartialScores {
    let s = map.len();
    let mut diffs = Vec::with_capacity(s * (s - 1) / 2);
    let (mut viol, mut sum) = (0.0, 0.0);
    for j in 0..s {
        for i in 0..j {
            let dp = part.geo[(i, j)];
            let dw = whole.geo[(map[i] as usize, map[j] as usize)];
            diffs.push((dp - dw).abs());
            sum += (dp - dw).abs();
            viol += (dw - dp).max(0.0);
        }
    }
    let np = diffs.len().max(1) as f64;
    let scale = part.mean.max(f64::MIN_POSITIVE);
    let mid = diffs.len() / 2;
    let median = if diffs.is_empty() {
        0.0
    } else {
        *diffs.select_nth_unstable_by(mid, f64::total_cmp).1
    };
    let mut hit = vec![false; whole.ids.len()];
    for &a in map {
        hit[a as usize] = true;
    }
    PartialScores {
        distortion: median / scale,
        violation: viol / np / scale,
        mean_distortion: sum / np / scale,
        orientation: reversed_share(map, probes, &whole.pos, &whole.normals),
        descriptor: mismatch(map, part.descr.as_ref(), whole.descr.as_ref(), random),
        coverage: hit.iter().filter(|&&h| h).count() as f64 / hit.len() as f64,
    }
}

/// Mean squared descriptor distance over the pairs (every part sample, every fourth whole
/// sample): what a random map scores. The same for every candidate, so computed once.
fn random_mismatch(a: MatRef<'_, f64>, b: MatRef<'_, f64>) -> f64 {
    let mut random = 0.0;
    for i in 0..a.nrows() {
        for j in (0..b.nrows()).step_by(4) {
            random += sq_dist(a, i, b, j);
        }
    }
    random / (a.nrows() * b.nrows().div_ceil(4)).max(1) as f64
}

fn mismatch(map: &[u32], a: MatRef<'_, f64>, b: MatRef<'_, f64>, random: f64) -> f64 {
    if a.ncols() == 0 {
        return 0.0;
    }
    let matched = (0..map.len())
        .map(|i| sq_dist(a, i, b, map[i] as usize))
        .sum::<f64>()
        / map.len() as f64;
    matched / random.max(f64::MIN_POSITIVE)
}

/// Runs the partial-aware search (module doc) on `pair`; `pipeline` gives the full-shape
/// search's options and descriptor energy. Cost: the full-shape search, two sets of geodesic
/// distances (O(s n log n)) and one from the part's boundary (O(n log n)), the anchor
/// triplets (O(C(anchor_part, 3) · anchor_matches³) tests, `4 · anchor_keep` trilaterations of
/// O(s_P s_W)), and per candidate a sampled ZoomOut (O(s_P s_W k) per step) and its scores
/// (O(s_P²)).
///
/// # Errors
/// [`FmapError::InvalidArgument`] for `k_end` beyond a basis, `step = 0`, too few samples or
/// no candidate; failures of the full-shape search and of the linear algebra.
pub fn partial_search(
    pair: &PartialPair,
    pipeline: &PipelineOptions,
    opts: &PartialSearchOptions,
) -> Result<PartialSearchResult> {
    partial_search_with(pair, pipeline, opts, &[])
}

/// A start given as a full-resolution vertex map part → whole (e.g. from landmarks, or the
/// truth in a diagnostic), added to the candidates of [`partial_search_with`].
#[derive(Clone, Debug)]
pub struct ExtraStart {
    /// Its label in the report.
    pub label: String,
    /// `map[i]` = whole vertex of part vertex `i`.
    pub map: Vec<u32>,
    /// Refine it by the sampled partial ZoomOut like the others (`false`: scored as given).
    pub refine: bool,
    /// It may win (`false`: only reported, e.g. the truth in a diagnostic).
    pub compete: bool,
}

/// [`partial_search`] with extra candidates (each moved to the whole's samples: every part
/// sample's image goes to the Euclidean-nearest whole sample).
///
/// # Errors
/// As [`partial_search`]; [`FmapError::InvalidArgument`] for an extra map of the wrong length
/// or out of range.
pub fn partial_search_with(
    pair: &PartialPair,
    pipeline: &PipelineOptions,
    opts: &PartialSearchOptions,
    extra: &[ExtraStart],
) -> Result<PartialSearchResult> {
    let t0 = Instant::now();
    let (pp, pw) = (&pair.part, &pair.whole);
    let k_max = pp.basis.k().min(pw.basis.k());
    if opts.k_end > k_max || opts.k_end < 2 || opts.step == 0 {
        return Err(FmapError::InvalidArgument(format!(
            "partial search: k_end = {} must be in 2..={k_max} and step ≥ 1",
            opts.k_end
        )));
    }
    let n_whole = pw.mesh.n_vertices();
    if let Some(e) = extra.iter().find(|e| {
        e.map.len() != pp.mesh.n_vertices() || e.map.iter().any(|&v| v as usize >= n_whole)
    }) {
        return Err(FmapError::InvalidArgument(format!(
            "partial search: the extra start '{}' does not fit the meshes",
            e.label
        )));
    }
    let part = Samples::new(pp, opts.part_samples)?;
    let whole = Samples::new(pw, opts.whole_samples)?;
    let probes = orientation_probes(&part.pos, &part.normals);
    let random = random_mismatch(part.descr.as_ref(), whole.descr.as_ref());
    let rank = |kw: usize| partial_rank(&pp.basis, &pw.basis, kw);
    let mut starts: Vec<(String, Mat<f64>)> = Vec::new();
    let mut full_winner = None;
    if opts.full_candidates {
        let so = crate::partial::full_search_options(&pipeline.search.clone().unwrap_or_default());
        let (k0, fm) = InitialSolve::ZoomOutStart.size_and_energy(pipeline);
        let r = crate::search::search(pp, pw, fm, k0, &so)?;
        full_winner = Some(r.report.winner);
        for (c, m) in r.report.candidates.iter().zip(&r.candidate_maps) {
            let kw = m.c.nrows().min(k_max);
            let cut = rank(kw).min(m.c.ncols());
            starts.push((
                format!("full:{}", c.label),
                m.c.as_ref().submatrix(0, 0, kw, cut).to_owned(),
            ));
        }
    }
    if opts.sign_k >= 2 {
        let kw = opts.sign_k.min(k_max);
        let r = rank(kw).max(2);
        for bits in 0..(1u32 << (r - 1)) {
            let mut c = Mat::<f64>::zeros(kw, r);
            let mut label = String::from("slanted-signs");
            for i in 0..r {
                let j = ((i * kw) as f64 / r as f64).round() as usize;
                let neg = i > 0 && (bits >> (i - 1)) & 1 == 1;
                if i > 0 {
                    label.push(if neg { '-' } else { '+' });
                }
                c[(j.min(kw - 1), i)] = if neg { -1.0 } else { 1.0 };
            }
            starts.push((label, c));
        }
    }
    let mut candidates = Vec::with_capacity(starts.len());
    let mut maps = Vec::with_capacity(starts.len());
    let mut fmaps = Vec::with_capacity(starts.len());
    let mut runs: Vec<(String, Vec<u32>, bool)> = Vec::new();
    for (label, c0) in &starts {
        runs.push((label.clone(), sample_map(c0.as_ref(), &part, &whole)?, true));
    }
    let total_of = |sc: &PartialScores| {
        sc.distortion
            + opts.w_mean_distortion * sc.mean_distortion
            + opts.w_violation * sc.violation
            + opts.w_orientation * sc.orientation
            + opts.w_descriptor * sc.descriptor
    };
    let differs =
        |a: &[u32], b: &[u32]| crate::search::maps_differ(a, b, whole.geo.as_ref(), whole.mean);
    if opts.anchor_part >= 3 && opts.anchor_keep > 0 {
        let boundary = anchors::boundary_distances(&pp.mesh, &part.ids)?;
        let score = |m: &[u32]| total_of(&scores(m, &part, &whole, &probes, random));
        let kept = anchors::candidates(&part, &whole, &boundary, opts, score, differs);
        runs.extend(kept.into_iter().map(|(l, m)| (l, m, true)));
    }
    let n_compete = runs.len();
    if n_compete == 0 {
        return Err(FmapError::InvalidArgument(
            "partial search: no candidates (full_candidates off, sign_k < 2, no anchor triplet)"
                .into(),
        ));
    }
    let wp = pw.mesh.positions();
    for e in extra {
        let m = part
            .ids
            .iter()
            .map(|&v| {
                let p = wp[e.map[v as usize] as usize];
                (0..whole.pos.len())
                    .min_by(|&a, &b| {
                        meshio::vec3::dist(p, whole.pos[a])
                            .total_cmp(&meshio::vec3::dist(p, whole.pos[b]))
                    })
                    .unwrap_or(0) as u32
            })
            .collect();
        runs.push((e.label.clone(), m, e.refine));
    }
    for (label, start, refine) in runs {
        let mut map = start;
        let mut kw = opts.k_start.clamp(2, opts.k_end);
        let mut c;
        loop {
            if !refine {
                kw = opts.k_end;
                c = fit(&map, &part, &whole, kw, rank(kw))?;
                break;
            }
            let r = rank(kw);
            c = fit(&map, &part, &whole, kw, r)?;
            map = sample_map(c.as_ref(), &part, &whole)?;
            if kw >= opts.k_end {
                break;
            }
            kw = (kw + opts.step).min(opts.k_end);
        }
        let sc = scores(&map, &part, &whole, &probes, random);
        let total = total_of(&sc);
        candidates.push(PartialCandidate {
            label,
            scores: sc,
            total,
        });
        maps.push(map);
        fmaps.push(c);
    }
    let eligible: Vec<usize> = (0..candidates.len())
        .filter(|&i| i < n_compete || extra[i - n_compete].compete)
        .collect();
    let winner = eligible
        .iter()
        .copied()
        .min_by(|&a, &b| candidates[a].total.total_cmp(&candidates[b].total))
        .expect("non-empty");
    let margin = eligible
        .iter()
        .copied()
        .filter(|&i| differs(&maps[i], &maps[winner]))
        .map(|i| candidates[i].total - candidates[winner].total)
        .min_by(f64::total_cmp);
    let c = fmaps.swap_remove(winner);
    let map = partial_point_map(c.as_ref(), &pp.basis, &pw.basis, None)?;
    let sample_maps = maps
        .iter()
        .map(|m| m.iter().map(|&a| whole.ids[a as usize]).collect())
        .collect();
    Ok(PartialSearchResult {
        fmap: FunctionalMap::new(c),
        map,
        report: PartialSearchReport {
            candidates,
            winner,
            margin,
            full_winner,
            seconds: t0.elapsed().as_secs_f64(),
        },
        part_samples: part.ids.clone(),
        sample_maps,
    })
}
