//! The screened nearest-neighbour search equals the naive double-precision brute force,
//! including ties, duplicate points, near-ties below single precision, several query blocks
//! and data tiles, and non-finite values.

use faer::Mat;
use fmap::{nearest_neighbors, nearest_neighbors_exhaustive};
use proptest::prelude::*;

fn mat(rows: &[Vec<f64>], d: usize) -> Mat<f64> {
    Mat::from_fn(rows.len(), d, |i, j| rows[i][j])
}

/// Random points on a coarse grid (many exact ties and duplicates), some perturbed by
/// `≈ 1e-9` relative (near-ties far below the single-precision screen's resolution).
fn cloud(n: usize, d: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    let mut next = move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (s >> 33) as f64 / (1u64 << 31) as f64
    };
    (0..n)
        .map(|_| {
            (0..d)
                .map(|_| {
                    let g = (next() * 5.0).floor() - 2.0;
                    if next() < 0.3 {
                        g * (1.0 + 1e-9 * (next() - 0.5))
                    } else {
                        g
                    }
                })
                .collect()
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn screened_nn_equals_exhaustive_on_grids_with_ties_and_duplicates(
        nq in 1usize..150, nd in 1usize..400, d in 0usize..24, seed in any::<u64>(),
        dup in 0usize..20,
    ) {
        let mut data = cloud(nd, d, seed);
        // duplicate rows (ties to the smallest index)
        for t in 0..dup.min(nd) {
            let src = (t * 7 + 3) % nd;
            let dst = (t * 13 + 5) % nd;
            data[dst] = data[src].clone();
        }
        let mut query = cloud(nq, d, seed ^ 0x9e37_79b9);
        // queries that coincide with data rows
        for t in 0..nq.min(nd).min(10) {
            query[t] = data[(t * 11) % nd].clone();
        }
        let (q, x) = (mat(&query, d), mat(&data, d));
        prop_assert_eq!(
            nearest_neighbors(q.as_ref(), x.as_ref()).unwrap(),
            nearest_neighbors_exhaustive(q.as_ref(), x.as_ref()).unwrap()
        );
    }

    #[test]
    fn screened_nn_equals_exhaustive_on_smooth_random_embeddings(
        nq in 1usize..100, nd in 1usize..300, d in 1usize..40, seed in any::<u64>(),
        scale in -3i32..4,
    ) {
        // continuous coordinates at several magnitudes, shifted away from the origin (the
        // screened score ‖x‖² − 2qᵀx then cancels heavily)
        let sc = 10f64.powi(scale);
        let shift = |rows: Vec<Vec<f64>>| -> Vec<Vec<f64>> {
            rows.into_iter()
                .map(|r| r.into_iter().enumerate().map(|(c, v)| sc * (v + 0.37 * c as f64 + 50.0)).collect())
                .collect()
        };
        let data = shift(cloud(nd, d, seed).into_iter().map(|r| r.into_iter().map(|v| v * 0.731).collect()).collect());
        let query = shift(cloud(nq, d, !seed).into_iter().map(|r| r.into_iter().map(|v| v * 0.613).collect()).collect());
        let (q, x) = (mat(&query, d), mat(&data, d));
        prop_assert_eq!(
            nearest_neighbors(q.as_ref(), x.as_ref()).unwrap(),
            nearest_neighbors_exhaustive(q.as_ref(), x.as_ref()).unwrap()
        );
    }
}

#[test]
fn near_tie_below_single_precision_is_decided_exactly() {
    // two data points at squared distances 1 and 1 + 1e-12 from the query (indistinguishable
    // in f32), in both orders
    let d = 3;
    for flip in [false, true] {
        let near = vec![1.0, 0.0, 0.0];
        let far = vec![0.0, (1.0f64 + 1e-12).sqrt(), 0.0];
        let rows = if flip {
            vec![vec![5.0, 5.0, 5.0], far, near]
        } else {
            vec![vec![5.0, 5.0, 5.0], near, far]
        };
        let x = mat(&rows, d);
        let q = Mat::<f64>::zeros(1, d);
        let got = nearest_neighbors(q.as_ref(), x.as_ref()).unwrap();
        assert_eq!(got, vec![if flip { 2 } else { 1 }]);
    }
}

#[test]
fn several_query_blocks_and_data_tiles_equal_exhaustive() {
    // 4500 data rows (three tiles of 2048) and 200 queries (two blocks of 128), with the exact
    // nearest rows in the last tile for some queries and duplicated across tiles
    let d = 20;
    let mut data = cloud(4500, d, 3);
    for t in 0..50 {
        data[4400 + t] = data[t * 3].clone();
    }
    let query: Vec<Vec<f64>> = (0..200)
        .map(|i| {
            let mut r = data[(i * 37) % 4500].clone();
            r[i % d] += 1e-3;
            r
        })
        .collect();
    let (q, x) = (mat(&query, d), mat(&data, d));
    let fast = nearest_neighbors(q.as_ref(), x.as_ref()).unwrap();
    assert_eq!(
        fast,
        nearest_neighbors_exhaustive(q.as_ref(), x.as_ref()).unwrap()
    );
    assert!(fast.iter().any(|&j| j >= 4096));
    assert!(fast.iter().any(|&j| (2048..4096).contains(&j)));
}

#[test]
fn non_finite_values_match_exhaustive_without_panicking() {
    let d = 4;
    let mut data = cloud(100, d, 9);
    data[10][2] = f64::NAN;
    data[20][0] = f64::INFINITY;
    let mut query = cloud(30, d, 10);
    query[3][1] = f64::NAN;
    let (q, x) = (mat(&query, d), mat(&data, d));
    assert_eq!(
        nearest_neighbors(q.as_ref(), x.as_ref()).unwrap(),
        nearest_neighbors_exhaustive(q.as_ref(), x.as_ref()).unwrap()
    );
}

#[test]
fn mismatched_dimensions_and_empty_data_are_errors() {
    let q = Mat::<f64>::zeros(2, 3);
    assert!(nearest_neighbors(q.as_ref(), Mat::<f64>::zeros(4, 2).as_ref()).is_err());
    assert!(nearest_neighbors(q.as_ref(), Mat::<f64>::zeros(0, 3).as_ref()).is_err());
    assert!(nearest_neighbors_exhaustive(q.as_ref(), Mat::<f64>::zeros(0, 3).as_ref()).is_err());
}
