//! The reverse search's choice: the same search from the target back to the source when the
//! margin is small, and the joint score that picks the forward candidate.

use super::*;

/// The reverse stage of [`search`] ([`SearchOptions::reverse_margin`]): the search from
/// `tgt` to `src` without it, then the forward finalist of the lowest joint score with a
/// reverse finalist. Returns the report and the chosen forward candidate (`None` when no
/// reverse finalist has a finite total: the forward winner stays). Cost: one more search (its
/// sample sets built again), one sample point map per reverse finalist and
/// O(f_fwd · f_rev · s) for the cycle errors of every distinct finalist pair.
#[allow(clippy::too_many_arguments)]
pub(super) fn reverse_choice(
    src: &PreparedShape,
    tgt: &PreparedShape,
    fm: &FmapOptions,
    k0: usize,
    opts: &SearchOptions,
    runs: &Runs,
    winner: usize,
    ss: &Sampled,
    st: &Sampled,
) -> Result<Option<(ReverseReport, usize)>> {
    let t0 = Instant::now();
    let ro = SearchOptions {
        reverse_margin: 0.0,
        ..opts.clone()
    };
    let rev = search(tgt, src, fm, k0, &ro)?;
    // every reverse finalist's sample map (target sample → source sample): the same map its
    // run ended with (the plain point map of its functional map); identical ones once
    let mut back: Vec<(f64, usize, Vec<u32>)> = Vec::new();
    for (j, (c, m)) in rev
        .report
        .candidates
        .iter()
        .zip(&rev.candidate_maps)
        .enumerate()
    {
        if !c.finalist || !c.total.is_finite() {
            continue;
        }
        let map = sample_map(m.c.as_ref(), st, ss, MapWeights::default())?;
        if let Some(e) = back.iter_mut().find(|e| e.2 == map) {
            if c.total < e.0 {
                (e.0, e.1) = (c.total, j);
            }
            continue;
        }
        back.push((c.total, j, map));
    }
    if back.is_empty() {
        return Ok(None);
    }
    let cycle = |f: &[u32], r: &[u32]| -> f64 {
        let on_src: f64 = (0..f.len())
            .map(|i| ss.dist[(i, r[f[i] as usize] as usize)])
            .sum::<f64>()
            / f.len() as f64
            / ss.mean_dist.max(f64::MIN_POSITIVE);
        let on_tgt: f64 = (0..r.len())
            .map(|j| st.dist[(j, f[r[j] as usize] as usize)])
            .sum::<f64>()
            / r.len() as f64
            / st.mean_dist.max(f64::MIN_POSITIVE);
        0.5 * (on_src + on_tgt)
    };
    let fwd: Vec<(f64, bool)> = runs
        .candidates
        .iter()
        .map(|c| (c.total, c.finalist))
        .collect();
    let rev_entries: Vec<(f64, &[u32])> = back.iter().map(|(t, _, m)| (*t, &m[..])).collect();
    let (forward, best) = joint_choice(
        &fwd,
        &runs.sample_maps,
        winner,
        &rev_entries,
        opts.w_cycle,
        cycle,
    );
    let label = |b: usize| {
        back.get(b)
            .map(|e| rev.report.candidates[e.1].label.clone())
            .unwrap_or_default()
    };
    Ok(Some((
        ReverseReport {
            winner: rev.report.candidates[rev.report.winner].label.clone(),
            margin: rev.report.margin,
            forward_winner: winner,
            paired: label(best.2),
            cycle: best.3,
            joint: best.0,
            forward_joint: forward.0,
            seconds: t0.elapsed().as_secs_f64(),
        },
        best.1,
    )))
}

/// A pairing of a forward and a reverse candidate: (joint score, forward candidate, reverse
/// entry, cycle error).
pub(super) type Pairing = (f64, usize, usize, f64);

/// The joint choice of the reverse stage: for every forward finalist `i` (`fwd[i]` = (total,
/// finalist); `maps[i]` its sample map) the best reverse entry `j` (`back[j]` = (total, sample
/// map)) by `total_i + total_j + w_cycle · cycle(map_i, map_j)`; returns the forward winner's
/// best pairing and the best pairing over all finalists (strictly lower joint scores win: ties
/// keep the forward winner, then the earlier candidate and reverse entry). Candidates that are
/// not finalists or whose total is not finite are never chosen. `back` must not be empty.
pub(super) fn joint_choice(
    fwd: &[(f64, bool)],
    maps: &[Vec<u32>],
    winner: usize,
    back: &[(f64, &[u32])],
    w_cycle: f64,
    cycle: impl Fn(&[u32], &[u32]) -> f64,
) -> (Pairing, Pairing) {
    let best_for = |i: usize| -> Pairing {
        back.iter()
            .enumerate()
            .map(|(b, (tj, r))| {
                let c = cycle(&maps[i], r);
                (fwd[i].0 + tj + w_cycle * c, i, b, c)
            })
            .min_by(|x, y| x.0.total_cmp(&y.0))
            .unwrap_or((f64::INFINITY, i, usize::MAX, f64::NAN))
    };
    let forward = best_for(winner);
    let mut best = forward;
    for (i, &(total, finalist)) in fwd.iter().enumerate() {
        if i == winner || !finalist || !total.is_finite() {
            continue;
        }
        let b = best_for(i);
        if b.0 < best.0 {
            best = b;
        }
    }
    (forward, best)
}
