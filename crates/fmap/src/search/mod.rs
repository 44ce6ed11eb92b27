//! Robust initialization: several candidate functional maps, each refined cheaply by ZoomOut on
//! farthest-point samples, scored without ground truth; the best one starts the full ZoomOut.
//!
//! A single descriptor-based functional map is globally wrong on a sizeable share of pairs
//! (mirror flips, arms or legs exchanged, front and back confused), and no local refinement
//! repairs that. The search considers
//!
//! * the descriptor-based solve ([`crate::PipelineOptions::fm_full`], size `k_zoomout_start`,
//!   with the orientation-preserving term of Ren et al. 2018);
//! * the sign ambiguity of the first eigenfunctions: every diagonal `diag(1, ±1, …, ±1)` of size
//!   [`SearchOptions::sign_k`] (`2^(sign_k − 1)` candidates, as Smooth Shells' initial search),
//!   and, when the winner's margin is small, the further patterns of
//!   [`SearchOptions::extend_sign_k`];
//! * unless the margin is large, the descriptor-based solve once per sign pattern, the
//!   pattern held by the first eigenfunctions added as descriptors
//!   ([`SearchOptions::lift_k`]): a start of size `k0` whose low block is the pattern;
//! * unless the margin is still large, **anchor triplets** ([`SearchOptions::anchor_count`]):
//!   source extremities matched by descriptor to target samples, triples whose biharmonic
//!   distances agree, each extended to every sample by trilateration and fitted by a small
//!   functional map — starts that do not rely on the low eigenfunctions agreeing (where every
//!   start above is partly wrong, a limb or the head mismatched, one of these can be right);
//!
//! refines each by ZoomOut on [`SearchOptions::n_samples`] farthest points up to
//! [`SearchOptions::k_coarse`] — once plainly and (all but the lifted starts) once with the
//! point-map search steered by
//! chiral descriptors ([`spectral::chiral_descriptors`], which tell left from right and flag
//! locally mirrored regions; [`SearchOptions::steering`]) — and scores each sample map
//! ([`Scores`]): metric distortion of biharmonic distances, orientation of small sample
//! triangles, descriptor and chirality mismatch, Laplacian commutativity of the map. The
//! winner's map (`k_coarse × k_coarse`) is returned with every candidate's scores and the margin
//! of the winner ([`SearchReport`]). Optionally (not by default), when that margin is still
//! small, the **reverse search** ([`SearchOptions::reverse_margin`]) runs all of the above from
//! the target to the source and the winner becomes the forward candidate that, with some
//! reverse candidate, has the lowest sum of the two totals plus their cycle error: the two
//! directions are independent evidence, and on the humans of SHREC'19 the direction that fails
//! is often matched by one that does not (but a confident wrong reverse can also overrule a
//! right forward choice).
//!
//! Why these scores: a mirror flip is an isometry (no distortion, same intrinsic descriptors),
//! only orientation and chirality see it; an arm or leg swap distorts distances; a front–back
//! confusion of a body is nearly isometric and orientation-preserving, only the descriptors
//! (feet, face) and the Laplacian commutativity of the refined map see it. The weights were
//! tuned on every second TOSCA_r and FAUST_r test pair and confirmed on the others (see
//! docs/RESULTS.md).

mod options;
mod report;
mod reverse;
pub(crate) mod sampled;
mod score;
mod starts;

use std::time::Instant;

use faer::Mat;

pub use options::{InitSearch, SearchOptions, Steering};
pub use report::{
    Candidate, CandidateKind, ReverseReport, SearchReport, SearchResult, SearchSeconds,
};
pub use sampled::{farthest_points, farthest_points_with_owner};
pub use score::{Scores, spectral_scores};

use crate::energy::{FmapOptions, FmapProblem, Orientation};
use crate::error::{FmapError, Result};
use crate::map::FunctionalMap;
use crate::pipeline::PreparedShape;
use reverse::reverse_choice;
use sampled::{
    MapWeights, Pinv, RunMemo, Sampled, inverse_sample_map, sample_map, sampled_zoomout,
};
use starts::{anchor_starts, chiral_pairs, lifted_starts, sign_matrix, sign_string};

/// Searches the initial functional map `src → tgt` among the candidates of [`SearchOptions`]
/// (see the module doc). `fm` is the energy of the descriptor-based candidates and `k0` their
/// size (the pipeline passes `fm_full` and `k_zoomout_start`).
///
/// Cost: two sample sets (O(n s)), one or two functional-map solves, and per candidate a
/// sampled ZoomOut (O(s² k) per step) and the scores (O(s²)); the anchor-triplet stage adds
/// O(C(a, 3) · m³) triplet tests and `4 · anchor_keep` trilaterations (O(s²) each) before its
/// runs.
///
/// # Errors
/// [`FmapError::InvalidArgument`] when the bases are smaller than `k_coarse` or `k0`, or a mesh
/// has fewer than 8 vertices; when no start is configured (no descriptor orientation,
/// `sign_k` < 2 and `anchor_count` < 3); when only anchor starts are configured and no
/// triplet's distances agree; a `w_cycle` that is negative or not finite while the reverse
/// search is on; solver and linear-algebra failures (of either direction).
pub fn search(
    src: &PreparedShape,
    tgt: &PreparedShape,
    fm: &FmapOptions,
    k0: usize,
    opts: &SearchOptions,
) -> Result<SearchResult> {
    let t0 = Instant::now();
    let k_max = src.basis.k().min(tgt.basis.k());
    if opts.k_coarse > k_max || k0 > k_max || opts.sign_k > k_max {
        return Err(FmapError::InvalidArgument(format!(
            "robust initialization to k = {} needs that many eigenpairs (have {k_max})",
            opts.k_coarse.max(k0).max(opts.sign_k)
        )));
    }
    if opts.reverse_margin > 0.0 && !(opts.w_cycle.is_finite() && opts.w_cycle >= 0.0) {
        return Err(FmapError::InvalidArgument(format!(
            "robust initialization: w_cycle must be finite and ≥ 0, got {}",
            opts.w_cycle
        )));
    }
    let pairs = chiral_pairs(src.descriptors.ncols(), opts.chiral_pairs);
    let ss = Sampled::new(src, opts.n_samples, opts.k_dist, &pairs, opts.chiral_smooth)?;
    let st = Sampled::new(tgt, opts.n_samples, opts.k_dist, &pairs, opts.chiral_smooth)?;
    let mut part = SearchSeconds {
        sampling: t0.elapsed().as_secs_f64(),
        ..Default::default()
    };
    let t = Instant::now();

    let mut starts: Vec<(CandidateKind, String, Mat<f64>)> = Vec::new();
    let mut solve = None;
    // the orientation-preserving problem, whose operators the lifted starts reuse
    let mut preserving = None;
    for &o in &opts.descriptor_orientations {
        let fo = FmapOptions {
            orientation: o,
            ..fm.clone()
        };
        let problem = FmapProblem::new(&tgt.data(), &src.data(), k0, k0, &fo)?;
        let (x, stats) = problem.solve()?;
        let c = FunctionalMap::from_pull_back(x.as_ref());
        if o == Orientation::Preserving {
            preserving = Some(problem);
        }
        solve.get_or_insert(stats);
        let kind = CandidateKind::Descriptors(o);
        let label = kind.label(opts.sign_k);
        starts.push((kind, label, c.c));
    }
    part.solves = t.elapsed().as_secs_f64();
    let t = Instant::now();
    if opts.sign_k >= 2 {
        for bits in 0..(1u32 << (opts.sign_k - 1)) {
            let kind = CandidateKind::Signs(bits);
            let label = kind.label(opts.sign_k);
            starts.push((kind, label, sign_matrix(opts.sign_k, bits)));
        }
    }
    let anchors_on = opts.anchor_count >= 3 && opts.anchor_keep > 0;
    if starts.is_empty() && !anchors_on {
        return Err(FmapError::InvalidArgument(
            "robust initialization: no candidates (give descriptor orientations, sign_k ≥ 2 or \
             anchor_count ≥ 3)"
                .into(),
        ));
    }

    let evaluate = |c: &FunctionalMap, map: &[u32]| -> Result<(Scores, f64)> {
        let inverse = inverse_sample_map(c.c.as_ref(), &ss, &st)?;
        let mut scores = score::scores(map, &inverse, &ss, &st);
        (scores.laplacian, scores.orthogonality) =
            score::spectral_scores(c.c.as_ref(), &src.basis.eigenvalues, &tgt.basis.eigenvalues);
        let total = scores.distortion
            + opts.w_orientation * scores.orientation
            + opts.w_descriptor * scores.descriptor
            + opts.w_round_trip * scores.round_trip
            + opts.w_chirality * scores.chirality
            + opts.w_laplacian * scores.laplacian;
        Ok((scores, total))
    };
    let mut runs = Runs::default();
    let mut memo = RunMemo::default();
    let mut pinv = Pinv::new();
    let mut batch = |starts: &[(CandidateKind, String, Mat<f64>)],
                     steering: &[Steering],
                     runs: &mut Runs|
     -> Result<()> {
        run_batch(
            starts, steering, runs, &mut memo, &mut pinv, &ss, &st, opts, &evaluate,
        )
    };
    batch(&starts, &opts.steering, &mut runs)?;
    let (mut winner, mut margin) = runs.winner(&st);
    let extend = opts.extend_sign_k > opts.sign_k.max(1)
        && opts.extend_sign_k <= k_max
        && margin.is_none_or(|m| m < opts.extend_margin);
    if extend {
        // the sign patterns of `extend_sign_k` that flip an eigenfunction beyond `sign_k`
        let more: Vec<_> = (0..(1u32 << (opts.extend_sign_k - 1)))
            .filter(|bits| bits >> (opts.sign_k.max(1) - 1) != 0)
            .map(|bits| {
                let kind = CandidateKind::Signs(bits);
                let label = kind.label(opts.extend_sign_k);
                (kind, label, sign_matrix(opts.extend_sign_k, bits))
            })
            .collect();
        batch(&more, &opts.steering, &mut runs)?;
        (winner, margin) = runs.winner(&st);
    }
    let lifted = opts.lift_k >= 2 && margin.is_none_or(|m| m < opts.lift_margin);
    if lifted {
        let starts = lifted_starts(src, tgt, fm, k0, opts, preserving.as_ref())?;
        // the descriptors already shaped these starts: the plain refinement only, by default
        let plain = [Steering::default()];
        let steering = if opts.lift_steered {
            &opts.steering[..]
        } else {
            &plain[..]
        };
        batch(&starts, steering, &mut runs)?;
        (winner, margin) = runs.winner(&st);
    }
    let anchored = anchors_on && margin.is_none_or(|m| m < opts.anchor_margin);
    if anchored {
        let starts = anchor_starts(&ss, &st, opts, &evaluate)?;
        batch(&starts, &opts.steering, &mut runs)?;
        (winner, margin) = runs.winner(&st);
    }
    if runs.candidates.is_empty() {
        return Err(FmapError::InvalidArgument(
            "robust initialization: no candidates (no start, and no anchor triplet whose \
             distances agree)"
                .into(),
        ));
    }
    let reused_runs = memo.hits;
    part.candidates = t.elapsed().as_secs_f64();
    let reverse = if opts.reverse_margin > 0.0 && margin.is_some_and(|m| m < opts.reverse_margin) {
        match reverse_choice(src, tgt, fm, k0, opts, &runs, winner, &ss, &st)? {
            Some((report, chosen)) => {
                winner = chosen;
                Some(report)
            }
            None => None,
        }
    } else {
        None
    };
    let Runs {
        candidates,
        maps,
        sample_maps: _,
    } = runs;
    Ok(SearchResult {
        fmap: maps[winner].clone(),
        candidate_maps: maps,
        report: SearchReport {
            candidates,
            winner,
            margin,
            extended: extend,
            lifted,
            anchored,
            seconds: t0.elapsed().as_secs_f64(),
            part_seconds: part,
            reused_runs,
            reverse,
        },
        solve: solve.unwrap_or_default(),
    })
}

/// Scores a candidate's map and sample map: its [`Scores`] and weighted total.
type Evaluate<'a> = dyn Fn(&FunctionalMap, &[u32]) -> Result<(Scores, f64)> + 'a;

/// Every run of [`search`] so far, in the order generated.
#[derive(Default)]
struct Runs {
    candidates: Vec<Candidate>,
    maps: Vec<FunctionalMap>,
    sample_maps: Vec<Vec<u32>>,
}

impl Runs {
    /// The best finalist and its margin over the best finalist with a different map.
    fn winner(&self, st: &Sampled) -> (usize, Option<f64>) {
        let finalists: Vec<usize> = (0..self.candidates.len())
            .filter(|&i| self.candidates[i].finalist)
            .collect();
        let total = |i: usize| self.candidates[i].total;
        let winner = finalists
            .iter()
            .copied()
            .min_by(|&a, &b| total(a).total_cmp(&total(b)))
            .unwrap_or(0);
        let margin = finalists
            .iter()
            .copied()
            .filter(|&i| different(&self.sample_maps[i], &self.sample_maps[winner], st))
            .map(|i| total(i) - total(winner))
            .min_by(f64::total_cmp);
        (winner, margin)
    }
}

/// Runs every start under every steering of `opts` (to `k_prune` and the best `beam` on to
/// `k_coarse` when pruning, else all to `k_coarse`) and appends them to `runs`.
#[allow(clippy::too_many_arguments)]
fn run_batch(
    starts: &[(CandidateKind, String, Mat<f64>)],
    steering: &[Steering],
    runs: &mut Runs,
    memo: &mut RunMemo,
    pinv: &mut Pinv,
    ss: &Sampled,
    st: &Sampled,
    opts: &SearchOptions,
    evaluate: &Evaluate<'_>,
) -> Result<()> {
    let batch: Vec<(&CandidateKind, &String, &Mat<f64>, Steering)> = starts
        .iter()
        .flat_map(|(kind, label, c0)| steering.iter().map(move |s| (kind, label, c0, *s)))
        .collect();
    // stage 1: every run to `k_prune`; stage 2: the best `beam` distinct ones to `k_coarse`
    let prune = opts.beam > 0 && opts.beam < batch.len() && opts.k_prune < opts.k_coarse;
    let k1 = if prune { opts.k_prune } else { opts.k_coarse };
    let first = runs.candidates.len();
    let weights = |s: Steering| sampled::MapWeights {
        descr: s.descriptors,
        chiral: s.chiral,
    };
    for &(kind, label, c0, steering) in &batch {
        let (c, map) = sampled_zoomout(
            c0.as_ref(),
            ss,
            st,
            pinv,
            k1,
            opts.fine_until,
            opts.step,
            weights(steering),
            Some(&mut *memo),
        )?;
        let (scores, total) = evaluate(&c, &map)?;
        let mut label = label.clone();
        if steering != Steering::default() {
            label += &format!("@d{}c{}", steering.descriptors, steering.chiral);
        }
        runs.candidates.push(Candidate {
            label,
            kind: kind.clone(),
            steering,
            scores,
            total,
            finalist: !prune,
        });
        runs.maps.push(c);
        runs.sample_maps.push(map);
    }
    if prune {
        let mut order: Vec<usize> = (first..runs.candidates.len()).collect();
        order.sort_by(|&a, &b| {
            runs.candidates[a]
                .total
                .total_cmp(&runs.candidates[b].total)
        });
        let mut kept: Vec<usize> = Vec::new();
        for &i in &order {
            if kept.len() >= opts.beam {
                break;
            }
            if kept
                .iter()
                .all(|&j| different(&runs.sample_maps[i], &runs.sample_maps[j], st))
            {
                kept.push(i);
            }
        }
        for &i in &kept {
            let steering = runs.candidates[i].steering;
            let (c, map) = sampled_zoomout(
                runs.maps[i].c.as_ref(),
                ss,
                st,
                pinv,
                opts.k_coarse,
                opts.fine_until,
                opts.step,
                weights(steering),
                Some(&mut *memo),
            )?;
            let (scores, total) = evaluate(&c, &map)?;
            let cand = &mut runs.candidates[i];
            cand.scores = scores;
            cand.total = total;
            cand.finalist = true;
            runs.maps[i] = c;
            runs.sample_maps[i] = map;
        }
    }
    Ok(())
}

/// Scores a full-resolution vertex map `map` (`map[i]` = target vertex of source vertex `i`)
/// without ground truth, the way [`search`] scores its candidates: the map is restricted to the
/// source samples and every image is moved to its nearest target sample (Euclidean). The
/// inverse needed by [`Scores::round_trip`] is the nearest-sample inverse of the same map.
/// O(n s + s²).
///
/// # Errors
/// As [`search`]; [`FmapError::InvalidArgument`] for a map of the wrong length or with an entry
/// out of range.
pub fn score_vertex_map(
    src: &PreparedShape,
    tgt: &PreparedShape,
    map: &[u32],
    opts: &SearchOptions,
) -> Result<Scores> {
    if map.len() != src.mesh.n_vertices()
        || map.iter().any(|&j| j as usize >= tgt.mesh.n_vertices())
    {
        return Err(FmapError::InvalidArgument(
            "score_vertex_map: the map does not fit the meshes".into(),
        ));
    }
    let pairs = chiral_pairs(src.descriptors.ncols(), opts.chiral_pairs);
    let ss = Sampled::new(src, opts.n_samples, opts.k_dist, &pairs, opts.chiral_smooth)?;
    let st = Sampled::new(tgt, opts.n_samples, opts.k_dist, &pairs, opts.chiral_smooth)?;
    let nearest = |p: [f64; 3], set: &Sampled| -> u32 {
        let mut best = (f64::INFINITY, 0u32);
        for (j, q) in set.pos.iter().enumerate() {
            let d = meshio::vec3::dist(p, *q);
            if d < best.0 {
                best = (d, j as u32);
            }
        }
        best.1
    };
    let tp = tgt.mesh.positions();
    let sample_map: Vec<u32> = ss
        .ids
        .iter()
        .map(|&v| nearest(tp[map[v as usize] as usize], &st))
        .collect();
    // inverse: each target sample goes to the source sample whose image is nearest to it
    let images: Vec<[f64; 3]> = sample_map.iter().map(|&j| st.pos[j as usize]).collect();
    let inverse: Vec<u32> = st
        .pos
        .iter()
        .map(|&q| {
            let mut best = (f64::INFINITY, 0u32);
            for (i, p) in images.iter().enumerate() {
                let d = meshio::vec3::dist(q, *p);
                if d < best.0 {
                    best = (d, i as u32);
                }
            }
            best.1
        })
        .collect();
    Ok(score::scores(&sample_map, &inverse, &ss, &st))
}

/// Two sample maps are different solutions when their images are, on average, more than a
/// tenth of the mean target distance apart.
fn different(a: &[u32], b: &[u32], tgt: &Sampled) -> bool {
    maps_differ(a, b, tgt.dist.as_ref(), tgt.mean_dist)
}

/// Whether two sample maps `a`, `b` (into the same target samples) are different solutions:
/// the mean of `dist` (target sample distances) between their images is above a tenth of
/// `mean` (the mean target sample distance). The rule of the full and the partial search. O(s).
pub(crate) fn maps_differ(a: &[u32], b: &[u32], dist: faer::MatRef<'_, f64>, mean: f64) -> bool {
    let d: f64 = a
        .iter()
        .zip(b)
        .map(|(&x, &y)| dist[(x as usize, y as usize)])
        .sum::<f64>()
        / a.len() as f64;
    d > 0.1 * mean
}

#[cfg(test)]
mod tests {
    use super::reverse::joint_choice;

    /// Share of the samples that the round trip `r ∘ f` does not bring back.
    fn misses(f: &[u32], r: &[u32]) -> f64 {
        let n = f.len();
        (0..n).filter(|&i| r[f[i] as usize] as usize != i).count() as f64 / n as f64
    }

    const ID: [u32; 4] = [0, 1, 2, 3];
    const SWAP: [u32; 4] = [1, 0, 3, 2];

    #[test]
    fn the_reverse_overrules_a_near_tie_and_keeps_a_clear_winner() {
        // forward: 0 = a swap (the winner by 0.01), 1 = the identity, 2 = pruned, 3 = NaN total
        let maps = vec![SWAP.to_vec(), ID.to_vec(), ID.to_vec(), ID.to_vec()];
        let fwd = [(1.00, true), (1.01, true), (0.5, false), (f64::NAN, true)];
        // reverse: the identity wins clearly, a swap behind it
        let back: Vec<(f64, &[u32])> = vec![(1.0, &ID[..]), (1.3, &SWAP[..])];
        let (forward, best) = joint_choice(&fwd, &maps, 0, &back, 1.0, misses);
        // the swap pairs best with the reverse swap (no cycle error): 1.0 + 1.3
        assert_eq!((forward.1, forward.2), (0, 1));
        assert!((forward.0 - 2.3).abs() < 1e-12 && forward.3 == 0.0);
        // the identity with the identity: 1.01 + 1.0, lower: the reverse overrules the winner;
        // the pruned candidate (lower total) and the NaN one are never chosen
        assert_eq!((best.1, best.2), (1, 0));
        assert!((best.0 - 2.01).abs() < 1e-12);
        // a clear forward winner stays: the identity 0.3 behind it
        let fwd = [(1.00, true), (1.31, true), (0.5, false), (f64::NAN, true)];
        let (forward, best) = joint_choice(&fwd, &maps, 0, &back, 1.0, misses);
        assert_eq!(best, forward);
        // the cycle weight decides between a consistent and an inconsistent pairing: with the
        // swap alone on the reverse side, the identity pays its whole cycle error
        let back: Vec<(f64, &[u32])> = vec![(1.0, &SWAP[..])];
        let fwd = [(1.00, true), (0.9, true), (0.5, false), (f64::NAN, true)];
        let (_, best) = joint_choice(&fwd, &maps, 0, &back, 1.0, misses);
        assert_eq!(best.1, 0, "{best:?}");
        let (_, best) = joint_choice(&fwd, &maps, 0, &back, 0.0, misses);
        assert_eq!(best.1, 1, "{best:?}");
    }

    #[test]
    fn ties_keep_the_forward_winner() {
        let maps = vec![ID.to_vec(), ID.to_vec()];
        let fwd = [(1.0, true), (1.0, true)];
        let back: Vec<(f64, &[u32])> = vec![(1.0, &ID[..])];
        let (forward, best) = joint_choice(&fwd, &maps, 1, &back, 1.0, misses);
        assert_eq!(best, forward);
        assert_eq!(best.1, 1);
    }
}
