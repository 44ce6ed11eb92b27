//! The one-to-one vertex map from a coupling ([`coupling::matched_vertex_map`]) is an optimal
//! assignment with outside options (checked by brute force on small supports).

use coupling::{matched_vertex_map, vertex_map};
use optim::SparsePattern;
use proptest::prelude::*;

/// Total value of a map: `w(b, σ(b))` for matched columns, `max_b − penalty` for duplicates of
/// the arg-max (a row used by more than one column counts once, for the best of them).
fn brute_force_best(cols: &[Vec<(usize, f64)>], m: usize, penalty: f64) -> f64 {
    fn rec(b: usize, cols: &[Vec<(usize, f64)>], used: &mut Vec<bool>, penalty: f64) -> f64 {
        if b == cols.len() {
            return 0.0;
        }
        let maxw = cols[b].iter().map(|e| e.1).fold(0.0, f64::max);
        let mut best = maxw - penalty + rec(b + 1, cols, used, penalty);
        for &(a, w) in &cols[b] {
            if !used[a] {
                used[a] = true;
                best = best.max(w + rec(b + 1, cols, used, penalty));
                used[a] = false;
            }
        }
        best
    }
    rec(0, cols, &mut vec![false; m], penalty)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn matched_map_is_an_optimal_assignment(
        m in 2usize..6,
        n in 2usize..7,
        seed in 0u64..10_000,
        penalty in 0.01f64..1.5,
    ) {
        let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut entries = Vec::new();
        for b in 0..n {
            entries.push(((b * 7 + seed as usize) % m, b));
            for a in 0..m {
                if next() < 0.5 {
                    entries.push((a, b));
                }
            }
        }
        let p = SparsePattern::from_entries(m, n, &entries).unwrap();
        let rows = p.row_idx();
        let s_m = vec![1.0; m];
        let values: Vec<f64> = (0..p.nnz()).map(|_| next()).collect();
        let cols: Vec<Vec<(usize, f64)>> = (0..n)
            .map(|b| p.col_range(b).map(|q| (rows[q] as usize, values[q])).collect())
            .collect();
        let map = matched_vertex_map(&p, &values, &s_m, penalty);
        let argmax = vertex_map(&p, &values, &s_m);
        // value of the returned map: each row's first column (in the map) is "matched",
        // further columns on the same row are duplicates of their arg-max
        let mut used = vec![false; m];
        let mut total = 0.0;
        for b in 0..n {
            let a = map[b] as usize;
            let w = cols[b].iter().find(|e| e.0 == a).map(|e| e.1);
            prop_assert!(w.is_some(), "column {b} mapped outside its support");
            let maxw = cols[b].iter().map(|e| e.1).fold(0.0, f64::max);
            if !used[a] {
                used[a] = true;
                total += w.unwrap().max(maxw - penalty);
            } else {
                prop_assert_eq!(a, argmax[b] as usize, "a duplicate must be the arg-max");
                total += maxw - penalty;
            }
        }
        let best = brute_force_best(&cols, m, penalty);
        prop_assert!(total >= best - 1e-4 * n as f64 - 1e-12, "{total} < optimum {best}");
    }
}

#[test]
fn large_penalty_gives_a_perfect_matching_when_one_exists() {
    // a 4 × 4 support whose arg-max collapses onto row 0 but which contains the identity
    let entries: Vec<(usize, usize)> = (0..4).flat_map(|b| [(0, b), (b, b)]).collect();
    let p = SparsePattern::from_entries(4, 4, &entries).unwrap();
    let rows = p.row_idx();
    let values: Vec<f64> = (0..p.nnz())
        .map(|q| if rows[q] == 0 { 0.7 } else { 0.3 })
        .collect();
    let s_m = vec![1.0; 4];
    assert_eq!(vertex_map(&p, &values, &s_m), vec![0, 0, 0, 0]);
    let mut map = matched_vertex_map(&p, &values, &s_m, 1.0);
    map.sort();
    assert_eq!(map, vec![0, 1, 2, 3]);
    // a small penalty keeps the arg-max where giving it up costs more than a duplicate
    let cheap = matched_vertex_map(&p, &values, &s_m, 0.1);
    assert_eq!(cheap.iter().filter(|&&a| a == 0).count(), 4);
}
