//! Anchor-triplet sample maps, shared by the partial-aware search ([`crate::partial_search`])
//! and the full-shape search ([`crate::search`]): a few source samples (the anchors), each
//! matched by its descriptor to a few target samples, every triple of matches whose three
//! intrinsic distances agree with the source's, and each such triplet extended to every source
//! sample by **trilateration** (a source sample goes to the target sample whose distances to the
//! three target anchors are closest to its own distances to the source anchors).
//!
//! This family does not depend on the eigenbases agreeing at low frequency, which is what the
//! spectral candidates need; three distinct anchors on a surface fix its orientation, so a
//! mirrored triplet gives the mirrored map (which an orientation score rejects), not a blend.
//! The distances may be geodesic (the partial search) or biharmonic (the full search): the
//! triplet test is relative to the source's mean distance.

use faer::MatRef;

/// One side's samples as the anchor family sees them.
pub(crate) struct AnchorSamples<'a> {
    /// Intrinsic distances between the samples (s × s, symmetric).
    pub dist: MatRef<'a, f64>,
    /// Descriptor rows of the samples (s × q).
    pub descr: MatRef<'a, f64>,
}

/// How many anchors, matches and candidates.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AnchorParams {
    /// Target anchors are chosen among the first this many target samples.
    pub pool: usize,
    /// Target candidates per source anchor, nearest by descriptor.
    pub matches: usize,
    /// Distinct candidates returned; `4 · keep` triplets are trilaterated.
    pub keep: usize,
    /// The distance unit of the triplet test: the source's mean sample distance.
    pub unit: f64,
}

/// A triplet of source samples and their matched target samples (positions in the sample lists).
#[derive(Clone, Copy, Debug, PartialEq)]
struct Triplet {
    src: [usize; 3],
    tgt: [usize; 3],
    /// Sum over the three pairs of `|d_S − d_T|`, over the source's mean distance.
    cost: f64,
}

/// Squared Euclidean distance between row `i` of `a` and row `j` of `b`.
pub(crate) fn sq_dist(a: MatRef<'_, f64>, i: usize, b: MatRef<'_, f64>, j: usize) -> f64 {
    (0..a.ncols())
        .map(|c| (a[(i, c)] - b[(j, c)]).powi(2))
        .sum()
}

/// The triplets of `anchors` (source sample positions), best (lowest cost) first, at most
/// `4 · p.keep` of them (ties: by the source's, then the target's sample positions). Target
/// candidates of each anchor: its `p.matches` nearest (descriptor distance) among the first
/// `p.pool` target samples. A triple of distinct target samples is kept when each of its three
/// distances differs from the source's by at most `0.25` times the source's mean distance (a
/// NaN distance fails the test). Time
/// O(C(a, 3) · m³) for `a` anchors and `m` matches (triples failing a pair test are cut early),
/// memory O(keep): the list is pruned to the best while it is built.
fn triplets(
    src: &AnchorSamples,
    tgt: &AnchorSamples,
    anchors: &[usize],
    p: AnchorParams,
) -> Vec<Triplet> {
    let pool = p.pool.min(tgt.dist.nrows());
    let matches: Vec<Vec<usize>> = anchors
        .iter()
        .map(|&a| {
            let mut c: Vec<(f64, usize)> = (0..pool)
                .map(|j| (sq_dist(src.descr, a, tgt.descr, j), j))
                .collect();
            c.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            c.into_iter().take(p.matches).map(|(_, j)| j).collect()
        })
        .collect();
    let scale = p.unit.max(f64::MIN_POSITIVE);
    let tol = 0.25;
    let cap = 4 * p.keep;
    let order = |a: &Triplet, b: &Triplet| {
        a.cost
            .total_cmp(&b.cost)
            .then(a.src.cmp(&b.src))
            .then(a.tgt.cmp(&b.tgt))
    };
    let mut out: Vec<Triplet> = Vec::new();
    let n = anchors.len();
    for x in 0..n {
        for y in x + 1..n {
            for z in y + 1..n {
                let s = [anchors[x], anchors[y], anchors[z]];
                let d = |a: usize, b: usize| src.dist[(s[a], s[b])];
                for &ax in &matches[x] {
                    for &ay in &matches[y] {
                        if ax == ay {
                            continue;
                        }
                        let exy = (d(0, 1) - tgt.dist[(ax, ay)]).abs() / scale;
                        if exy.is_nan() || exy > tol {
                            continue;
                        }
                        for &az in &matches[z] {
                            if az == ax || az == ay {
                                continue;
                            }
                            let exz = (d(0, 2) - tgt.dist[(ax, az)]).abs() / scale;
                            let eyz = (d(1, 2) - tgt.dist[(ay, az)]).abs() / scale;
                            if exz.is_nan() || eyz.is_nan() || exz > tol || eyz > tol {
                                continue;
                            }
                            out.push(Triplet {
                                src: s,
                                tgt: [ax, ay, az],
                                cost: exy + exz + eyz,
                            });
                            if out.len() >= 2 * cap.max(1) {
                                out.sort_by(order);
                                out.truncate(cap);
                            }
                        }
                    }
                }
            }
        }
    }
    out.sort_by(order);
    out.truncate(cap);
    out
}

/// The sample map of a triplet: each source sample to the target sample whose distances to the
/// three target anchors are nearest (Euclidean, in distance space) to its own. O(s_S s_T).
fn trilaterate(t: &Triplet, src: &AnchorSamples, tgt: &AnchorSamples) -> Vec<u32> {
    let s_t = tgt.dist.nrows();
    (0..src.dist.nrows())
        .map(|i| {
            let q = t.src.map(|a| src.dist[(i, a)]);
            let mut best = (f64::INFINITY, 0usize);
            for j in 0..s_t {
                let e: f64 = (0..3)
                    .map(|k| (q[k] - tgt.dist[(j, t.tgt[k])]).powi(2))
                    .sum();
                if e < best.0 {
                    best = (e, j);
                }
            }
            best.1 as u32
        })
        .collect()
}

/// The anchor-triplet candidates: every triplet of `anchors` trilaterated and scored by `score`
/// (lower is better; ties by label; a NaN score counts as `+∞`, and a map scored `+∞` is never
/// kept), then, best first, kept unless `differs` says it is the
/// same map as one kept already, up to `p.keep`. Returns (label, sample map) pairs, labels
/// `anchors:a,b,c>A,B,C` (sample positions of the source's and the target's anchors).
/// O(C(a, 3) · m³ + 4 · keep · (s_S s_T + score)).
pub(crate) fn candidates(
    src: &AnchorSamples,
    tgt: &AnchorSamples,
    anchors: &[usize],
    p: AnchorParams,
    score: impl Fn(&[u32]) -> f64,
    differs: impl Fn(&[u32], &[u32]) -> bool,
) -> Vec<(String, Vec<u32>)> {
    let mut scored: Vec<(f64, String, Vec<u32>)> = triplets(src, tgt, anchors, p)
        .iter()
        .map(|t| {
            let m = trilaterate(t, src, tgt);
            let label = format!(
                "anchors:{},{},{}>{},{},{}",
                t.src[0], t.src[1], t.src[2], t.tgt[0], t.tgt[1], t.tgt[2]
            );
            let sc = score(&m);
            (if sc.is_nan() { f64::INFINITY } else { sc }, label, m)
        })
        .filter(|(sc, _, _)| *sc < f64::INFINITY)
        .collect();
    scored.sort_by(|a, b| a.0.total_cmp(&b.0).then_with(|| a.1.cmp(&b.1)));
    let mut kept: Vec<(String, Vec<u32>)> = Vec::new();
    for (_, label, m) in scored {
        if kept.len() >= p.keep {
            break;
        }
        if kept.iter().all(|(_, k)| differs(k, &m)) {
            kept.push((label, m));
        }
    }
    kept
}
