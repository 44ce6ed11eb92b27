//! The search's extra starts: anchor-triplet starts (`anchors.rs`'s triplets fitted by an 8 × 8
//! map) and lifted sign starts (the descriptor solve once per sign pattern, the pattern's
//! eigenfunctions added as descriptors), and the sign patterns themselves.

use super::*;

/// The anchor-triplet starts of [`SearchOptions::anchor_count`]: (kind, label, `k × k` start,
/// `k` = `anchor_k` capped by `k_coarse`, the sample counts and the eigenpairs; none when that
/// is below 2). O(C(a, 3) · m³ + 4 · keep · (s² + score)) for `a` anchors, `m` matches.
pub(super) fn anchor_starts(
    ss: &Sampled,
    st: &Sampled,
    opts: &SearchOptions,
    evaluate: &Evaluate<'_>,
) -> Result<Vec<(CandidateKind, String, Mat<f64>)>> {
    use crate::anchors::{AnchorParams, AnchorSamples, candidates};
    let k = opts
        .anchor_k
        .min(opts.k_coarse)
        .min(ss.len().min(st.len()))
        .min(ss.phi.ncols().min(st.phi.ncols()));
    if k < 2 {
        return Ok(Vec::new());
    }
    let pinv = std::cell::RefCell::new(Pinv::new());
    let fitted = |m: &[u32]| sampled::fit(m, ss, st, &mut pinv.borrow_mut(), k);
    fn side(s: &Sampled) -> AnchorSamples<'_> {
        AnchorSamples {
            dist: s.dist.as_ref(),
            descr: s.descr.as_ref(),
        }
    }
    let (src, tgt) = (side(ss), side(st));
    let anchors: Vec<usize> = (0..opts.anchor_count.min(ss.len())).collect();
    let params = AnchorParams {
        pool: opts.anchor_pool,
        matches: opts.anchor_matches,
        keep: opts.anchor_keep,
        unit: ss.mean_dist,
    };
    // a map whose fit fails scores +∞, and is then not kept
    let score = |m: &[u32]| {
        fitted(m)
            .and_then(|c| evaluate(&FunctionalMap::new(c), m))
            .map_or(f64::INFINITY, |(_, total)| total)
    };
    let differs = |a: &[u32], b: &[u32]| different(a, b, st);
    let kept = candidates(&src, &tgt, &anchors, params, score, differs);
    kept.into_iter()
        .enumerate()
        .map(|(i, (label, m))| Ok((CandidateKind::Anchors(i as u32), label, fitted(&m)?)))
        .collect()
}

/// The starts of [`SearchOptions::lift_k`]: one descriptor-based solve of size `k0` per sign
/// pattern, the first `lift_k` − 1 non-constant eigenfunctions added to both shapes'
/// descriptors (the target's with the pattern's signs), each scaled to `lift_weight` times the
/// mean descriptor column norm. The commutativity and orientation operators keep the plain
/// descriptors. `lift_k` solves (the solve is affine in the target's descriptors).
pub(super) fn lifted_starts(
    src: &PreparedShape,
    tgt: &PreparedShape,
    fm: &FmapOptions,
    k0: usize,
    opts: &SearchOptions,
    plain: Option<&FmapProblem>,
) -> Result<Vec<(CandidateKind, String, Mat<f64>)>> {
    use crate::energy::ShapeData;
    let q = src.descriptors.ncols();
    let l = opts.lift_k.min(k0).min(src.basis.k()).min(tgt.basis.k());
    if l < 2 {
        return Ok(Vec::new());
    }
    // the shape's descriptors and its eigenfunctions 1 … l − 1, each scaled to `lift_weight`
    // times the mean descriptor column norm
    let augmented = |s: &PreparedShape| -> Mat<f64> {
        let d = &s.descriptors;
        let phi = &s.basis.vectors;
        let col_norm = |m: &Mat<f64>, j: usize| {
            (0..m.nrows())
                .map(|i| m[(i, j)] * m[(i, j)])
                .sum::<f64>()
                .sqrt()
        };
        let mean_norm = (0..q).map(|j| col_norm(d, j)).sum::<f64>() / q.max(1) as f64;
        let scale: Vec<f64> = (1..l)
            .map(|e| opts.lift_weight * mean_norm / col_norm(phi, e).max(f64::MIN_POSITIVE))
            .collect();
        Mat::from_fn(d.nrows(), q + l - 1, |i, j| {
            if j < q {
                d[(i, j)]
            } else {
                scale[j - q] * phi[(i, j - q + 1)]
            }
        })
    };
    let fo = FmapOptions {
        orientation: Orientation::Preserving,
        operator_descriptors: Some(fm.operator_descriptors.unwrap_or(q).min(q)),
        ..fm.clone()
    };
    let src_aug = augmented(src);
    let tgt_aug = augmented(tgt);
    let src_data = ShapeData {
        basis: &src.basis,
        mesh: &src.mesh,
        descriptors: src_aug.as_ref(),
    };
    let tgt_data = ShapeData {
        basis: &tgt.basis,
        mesh: &tgt.mesh,
        descriptors: tgt_aug.as_ref(),
    };
    // The solve is affine in the target's descriptors and a pattern only flips added columns,
    // so the map of any pattern is that of no flip plus the change each of its flips makes
    // alone: l solves instead of 2^(l−1), of one assembled problem (a flip changes only its
    // right-hand side).
    // the plain descriptor solve's operators are these (same descriptors, orientation and
    // size): only its descriptor term is rebuilt
    // (should the reuse refuse, the problem is assembled anew: the same energy)
    let reused = plain
        .filter(|p| {
            p.shape() == (k0, k0) && Some(p.operator_descriptors()) == fo.operator_descriptors
        })
        .and_then(|p| p.with_descriptors(&tgt_data, &src_data).ok());
    let problem = match reused {
        Some(p) => p,
        None => FmapProblem::new(&tgt_data, &src_data, k0, k0, &fo)?,
    };
    let solve = |p: &FmapProblem| -> Result<Mat<f64>> {
        let (x, _) = p.solve()?;
        Ok(FunctionalMap::from_pull_back(x.as_ref()).c)
    };
    let base = solve(&problem)?;
    // eigenfunction e (1-based) is added column q + e − 1
    let single: Vec<Mat<f64>> = (1..l)
        .map(|e| Ok(solve(&problem.with_from_columns_negated(&[q + e - 1])?)? - &base))
        .collect::<Result<_>>()?;
    let mut out = Vec::new();
    for bits in 0..(1u32 << (l - 1)) {
        let mut c = base.clone();
        for (e, d) in single.iter().enumerate() {
            if (bits >> e) & 1 == 1 {
                c += d;
            }
        }
        let kind = CandidateKind::Lifted(bits);
        let label = kind.label(l);
        out.push((kind, label, c));
    }
    Ok(out)
}

/// `+`/`-` for `s_1 … s_{k−1}` of a sign pattern (bit `l − 1` set: `s_l = −1`).
pub(super) fn sign_string(bits: u32, k: usize) -> String {
    (1..k)
        .map(|l| if bits >> (l - 1) & 1 == 1 { '-' } else { '+' })
        .collect()
}

/// `diag(1, s_1, …, s_{k−1})` of [`CandidateKind::Signs`] `bits` (`s_l = −1` where bit `l − 1`
/// is set).
pub(super) fn sign_matrix(k: usize, bits: u32) -> Mat<f64> {
    Mat::from_fn(k, k, |i, j| {
        if i != j {
            0.0
        } else if i > 0 && (bits >> (i - 1)) & 1 == 1 {
            -1.0
        } else {
            1.0
        }
    })
}

/// `count` pairs of descriptor columns `(a, a + gap)` spread evenly over `q` columns.
pub(super) fn chiral_pairs(q: usize, count: usize) -> Vec<(usize, usize)> {
    let gap = (q / 10).max(1);
    if q <= gap || count == 0 {
        return Vec::new();
    }
    let span = q - gap;
    (0..count)
        .map(|i| {
            let a = i * span / count;
            (a, a + gap)
        })
        .collect()
}
