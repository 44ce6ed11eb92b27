//! Feasibility, idempotence, optimality and KKT checks of the projections, Sinkhorn, and the
//! typed errors of infeasible supports.

mod common;

use std::sync::Arc;
use std::time::{Duration, Instant};

use common::*;
use optim::*;
use proptest::prelude::*;

fn transport(p: &SparsePattern, s_n: &[f64], s_m: &[f64]) -> TransportProjection {
    TransportProjection::new(
        Arc::new(p.clone()),
        s_n.to_vec(),
        s_m.to_vec(),
        TransportOptions::default(),
    )
    .unwrap()
}

/// Brute force over supports: the minimizer of ½‖u − v‖² on {u ≥ 0, Σ w u = 1} (w > 0).
fn brute_force_simplex(v: &[f64], w: &[f64]) -> Vec<f64> {
    let k = v.len();
    let mut best: Option<(f64, Vec<f64>)> = None;
    for mask in 1u32..(1 << k) {
        let (mut s1, mut s2) = (0.0, 0.0);
        for i in 0..k {
            if mask >> i & 1 == 1 {
                s1 += w[i] * v[i];
                s2 += w[i] * w[i];
            }
        }
        let tau = (s1 - 1.0) / s2;
        let u: Vec<f64> = (0..k)
            .map(|i| {
                if mask >> i & 1 == 1 {
                    v[i] - tau * w[i]
                } else {
                    0.0
                }
            })
            .collect();
        if u.iter().any(|&x| x < -1e-12) {
            continue;
        }
        let f: f64 = u.iter().zip(v).map(|(a, b)| (a - b) * (a - b)).sum();
        if best.as_ref().is_none_or(|(fb, _)| f < *fb) {
            best = Some((f, u));
        }
    }
    best.unwrap().1
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn multisimplex_projection_is_feasible_idempotent_and_optimal(
        seed in any::<u64>(), m in 1usize..12, n in 1usize..8, density in 0.1f64..0.9,
    ) {
        let mut rng = Rng(seed);
        let p = random_pattern(&mut rng, m, n, density);
        let w: Vec<f64> = (0..m).map(|_| rng.range(0.05, 1.0)).collect();
        let v = random_values(&mut rng, p.nnz(), 3.0);
        let mut proj = MultiSimplexProjection::new(Arc::new(p.clone()), w.clone()).unwrap();
        let mut u = vec![0.0; p.nnz()];
        let info = proj.project(&v, &mut u).unwrap();
        prop_assert!(info.violation <= 1e-12, "violation {}", info.violation);
        prop_assert!(proj.violation(&u) <= 1e-12);
        let mut uu = vec![0.0; p.nnz()];
        proj.project(&u, &mut uu).unwrap();
        prop_assert!(max_abs_diff(&u, &uu) <= 1e-12 * (1.0 + max_abs(&u)));
        // Optimality: ⟨v − P v, W − P v⟩ ≤ 0 for feasible W (normalized random columns).
        for _ in 0..3 {
            let mut wf: Vec<f64> = (0..p.nnz()).map(|_| rng.next()).collect();
            for j in 0..n {
                let s: f64 = p.col_range(j).map(|q| wf[q] * w[p.row_idx()[q] as usize]).sum();
                for q in p.col_range(j) { wf[q] /= s; }
            }
            let r: Vec<f64> = v.iter().zip(&u).map(|(a, b)| a - b).collect();
            let d: Vec<f64> = wf.iter().zip(&u).map(|(a, b)| a - b).collect();
            prop_assert!(dot(&r, &d) <= 1e-9, "{}", dot(&r, &d));
        }
    }

    #[test]
    fn multisimplex_satisfies_kkt_and_matches_brute_force(
        seed in any::<u64>(), k in 1usize..7,
    ) {
        let mut rng = Rng(seed);
        let p = SparsePattern::dense(k, 1).unwrap();
        let w: Vec<f64> = (0..k).map(|_| rng.range(0.1, 2.0)).collect();
        let v = random_values(&mut rng, k, 2.0);
        let mut proj = MultiSimplexProjection::new(Arc::new(p), w.clone()).unwrap();
        let mut u = vec![0.0; k];
        proj.project(&v, &mut u).unwrap();
        let tau = proj.thresholds()[0];
        for i in 0..k {
            if u[i] > 0.0 {
                prop_assert!((v[i] - u[i] - tau * w[i]).abs() <= 1e-12);
            } else {
                prop_assert!(v[i] <= tau * w[i] + 1e-12);
            }
        }
        let b = brute_force_simplex(&v, &w);
        prop_assert!(max_abs_diff(&u, &b) <= 1e-10, "{u:?} vs {b:?}");
    }

    #[test]
    fn transport_projection_is_feasible_idempotent_and_optimal(
        seed in any::<u64>(), m in 1usize..10, n in 1usize..10, density in 0.15f64..0.8,
    ) {
        let mut rng = Rng(seed);
        let p = random_pattern(&mut rng, m, n, density);
        let (s_n, s_m, _) = feasible_areas(&mut rng, &p);
        let scale = (m * n) as f64 / p.nnz() as f64;
        let v = random_values(&mut rng, p.nnz(), 3.0 * scale);
        let mut proj = transport(&p, &s_n, &s_m);
        let mut u = vec![0.0; p.nnz()];
        let info = proj.project(&v, &mut u).unwrap();
        prop_assert!(info.violation <= 1e-10);
        prop_assert!(transport_polytope_violation(&p, &s_n, &s_m, &u) <= 1e-9);
        prop_assert!(u.iter().all(|&x| x >= 0.0));
        // KKT: U = max(0, V − a s_nᵀ − s_m bᵀ) with the returned duals.
        let (a, b) = proj.duals();
        for j in 0..n {
            for q in p.col_range(j) {
                let i = p.row_idx()[q] as usize;
                let kkt = (v[q] - a[i] * s_n[j] - b[j] * s_m[i]).max(0.0);
                prop_assert!((kkt - u[q]).abs() <= 1e-12 * (1.0 + u[q].abs()));
            }
        }
        // Idempotence (cold start so the warm start cannot hide anything).
        let mut uu = vec![0.0; p.nnz()];
        project_transport_polytope(&p, &s_n, &s_m, &u, &mut uu, &TransportOptions::default()).unwrap();
        prop_assert!(max_abs_diff(&u, &uu) <= 1e-9 * (1.0 + max_abs(&u)));
        // Optimality against feasible points from Sinkhorn on random kernels.
        for _ in 0..2 {
            let k: Vec<f64> = (0..p.nnz()).map(|_| rng.range(0.1, 1.0)).collect();
            let wf = sinkhorn_scale(&p, &s_n, &s_m, &k, &SinkhornOptions::default()).unwrap().values;
            let r: Vec<f64> = v.iter().zip(&u).map(|(a, b)| a - b).collect();
            let d: Vec<f64> = wf.iter().zip(&u).map(|(a, b)| a - b).collect();
            let ip = dot(&r, &d);
            prop_assert!(ip <= 1e-9 * (1.0 + dot(&v, &v)), "⟨V − P, W − P⟩ = {ip}");
        }
    }

    #[test]
    fn block_coordinate_and_newton_agree(seed in any::<u64>(), m in 2usize..8, n in 2usize..8) {
        let mut rng = Rng(seed);
        let p = random_pattern(&mut rng, m, n, 0.5);
        let (s_n, s_m, _) = feasible_areas(&mut rng, &p);
        let v = random_values(&mut rng, p.nnz(), 5.0);
        let mut u1 = vec![0.0; p.nnz()];
        let mut u2 = vec![0.0; p.nnz()];
        let newton = TransportOptions::default();
        let bcd = TransportOptions { method: TransportMethod::BlockCoordinate, max_iter: 200_000,
            stall_window: 0, ..newton };
        project_transport_polytope(&p, &s_n, &s_m, &v, &mut u1, &newton).unwrap();
        project_transport_polytope(&p, &s_n, &s_m, &v, &mut u2, &bcd).unwrap();
        prop_assert!(max_abs_diff(&u1, &u2) <= 1e-7 * (1.0 + max_abs(&u1)));
    }

    #[test]
    fn sinkhorn_marginals_are_exact(seed in any::<u64>(), m in 1usize..12, n in 1usize..12) {
        let mut rng = Rng(seed);
        let p = random_pattern(&mut rng, m, n, 0.4);
        let (s_n, s_m, _) = feasible_areas(&mut rng, &p);
        let k: Vec<f64> = (0..p.nnz()).map(|_| rng.range(0.01, 1.0)).collect();
        let res = sinkhorn_scale(&p, &s_n, &s_m, &k, &SinkhornOptions::default()).unwrap();
        let rows = p.weighted_row_sums(&res.values, &s_n).unwrap();
        let cols = p.weighted_col_sums(&res.values, &s_m).unwrap();
        prop_assert!(rows.iter().chain(&cols).all(|x| (x - 1.0).abs() <= 1e-10));
        // U = diag(r) K diag(c).
        for j in 0..n {
            for q in p.col_range(j) {
                let i = p.row_idx()[q] as usize;
                let e = res.row_scale[i] * k[q] * res.col_scale[j];
                prop_assert!((e - res.values[q]).abs() <= 1e-14 * e.abs().max(1.0));
            }
        }
    }
}

#[test]
fn transport_projection_of_a_feasible_point_is_itself() {
    let mut rng = Rng(3);
    let p = random_pattern(&mut rng, 20, 15, 0.3);
    let (s_n, s_m, u0) = feasible_areas(&mut rng, &p);
    let mut u = vec![0.0; p.nnz()];
    project_transport_polytope(&p, &s_n, &s_m, &u0, &mut u, &TransportOptions::default()).unwrap();
    assert!(max_abs_diff(&u, &u0) <= 1e-9 * max_abs(&u0));
}

#[test]
fn warm_start_needs_fewer_iterations() {
    let mut rng = Rng(5);
    let p = random_pattern(&mut rng, 60, 50, 0.1);
    let (s_n, s_m, _) = feasible_areas(&mut rng, &p);
    let v = random_values(&mut rng, p.nnz(), 50.0);
    let mut proj = transport(&p, &s_n, &s_m);
    let mut u = vec![0.0; p.nnz()];
    let cold = proj.project(&v, &mut u).unwrap();
    let v2: Vec<f64> = v
        .iter()
        .map(|x| x * (1.0 + 1e-4 * rng.range(-1.0, 1.0)))
        .collect();
    let warm = proj.project(&v2, &mut u).unwrap();
    let again = proj.project(&v2, &mut u).unwrap();
    assert!(warm.iterations <= cold.iterations, "{warm:?} vs {cold:?}");
    assert!(warm.violation <= 1e-10);
    assert_eq!(
        again.iterations, 0,
        "re-projecting the same point must be free"
    );
}

#[test]
fn empty_row_and_column_are_reported_with_their_index() {
    let p = SparsePattern::from_entries(3, 2, &[(0, 0), (2, 1)]).unwrap();
    let s3 = vec![1.0 / 3.0; 3];
    let s2 = vec![0.5; 2];
    let err = TransportProjection::new(Arc::new(p.clone()), s2, s3, TransportOptions::default())
        .unwrap_err();
    assert_eq!(err, ProjectionError::EmptyRow { row: 1 });
    let p = SparsePattern::from_entries(2, 3, &[(0, 0), (1, 2)]).unwrap();
    let mut out = vec![0.0; 2];
    let err = project_weighted_multisimplex(&p, &[1.0, 1.0], &[1.0, 1.0], &mut out).unwrap_err();
    assert_eq!(err, ProjectionError::EmptyColumn { col: 1 });
}

#[test]
fn zero_weights_and_mass_mismatch_are_rejected() {
    let p = SparsePattern::from_entries(2, 2, &[(0, 0), (0, 1), (1, 1)]).unwrap();
    let err = MultiSimplexProjection::new(Arc::new(p.clone()), vec![0.0, 1.0]).unwrap_err();
    assert_eq!(err, ProjectionError::ZeroWeights { col: 0 });
    let mut out = vec![0.0; 3];
    let err = project_transport_polytope(
        &p,
        &[0.5, 0.5],
        &[0.5, 0.6],
        &[1.0; 3],
        &mut out,
        &TransportOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, ProjectionError::MassMismatch { .. }),
        "{err:?}"
    );
}

#[test]
fn disconnected_support_with_unbalanced_blocks_is_infeasible() {
    // Diagonal 2 × 2 support: U_00 s_n0 = 1 = U_00 s_m0 forces s_n0 = s_m0.
    let p = SparsePattern::from_entries(2, 2, &[(0, 0), (1, 1)]).unwrap();
    let mut out = vec![0.0; 2];
    let err = project_transport_polytope(
        &p,
        &[0.3, 0.7],
        &[0.4, 0.6],
        &[1.0, 1.0],
        &mut out,
        &TransportOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(err, ProjectionError::ComponentMassMismatch { row: 0, .. }),
        "{err:?}"
    );
}

#[test]
fn hall_obstruction_gives_infeasible_without_hanging() {
    // Connected support {(0,0), (0,1), (1,1)} with balanced totals but no feasible U:
    // U_11 = 1/s_n1 = 2.5, U_00 = 1/s_m0 = 2, then row 0 needs U_01 = -0.5.
    let p = SparsePattern::from_entries(2, 2, &[(0, 0), (0, 1), (1, 1)]).unwrap();
    let (s_n, s_m) = ([0.6, 0.4], [0.5, 0.5]);
    for method in [TransportMethod::Newton, TransportMethod::BlockCoordinate] {
        let opts = TransportOptions {
            method,
            ..TransportOptions::default()
        };
        let mut out = vec![0.0; 3];
        let t0 = Instant::now();
        let err =
            project_transport_polytope(&p, &s_n, &s_m, &[1.0; 3], &mut out, &opts).unwrap_err();
        assert!(t0.elapsed() < Duration::from_secs(5));
        match err {
            ProjectionError::Infeasible {
                violation,
                iterations,
            } => {
                assert!(violation > 1e-3, "{violation}");
                assert!(iterations <= opts.max_iter);
            }
            other => panic!("expected Infeasible, got {other:?}"),
        }
    }
    // Sinkhorn on the same support cannot converge either: typed error, bounded time.
    let err = sinkhorn_scale(
        &p,
        &s_n,
        &s_m,
        &[1.0; 3],
        &SinkhornOptions {
            max_iter: 500,
            ..SinkhornOptions::default()
        },
    )
    .unwrap_err();
    assert!(
        matches!(
            err,
            ProjectionError::NotConverged {
                iterations: 500,
                ..
            }
        ),
        "{err:?}"
    );
}

#[test]
fn non_finite_input_is_rejected() {
    let p = SparsePattern::dense(2, 2).unwrap();
    let mut out = vec![0.0; 4];
    let err = project_weighted_multisimplex(&p, &[1.0, 1.0], &[1.0, f64::NAN, 0.0, 0.0], &mut out)
        .unwrap_err();
    assert_eq!(
        err,
        ProjectionError::NonFinite {
            what: "v",
            index: 1
        }
    );
    let err = project_transport_polytope(
        &p,
        &[0.5, 0.5],
        &[0.5, 0.5],
        &[1.0; 3],
        &mut out,
        &TransportOptions::default(),
    )
    .unwrap_err();
    assert!(matches!(
        err,
        ProjectionError::Pattern(PatternError::LengthMismatch { .. })
    ));
}

#[test]
fn uniform_dense_transport_projection_matches_closed_form() {
    // Dense n × n, uniform areas 1/n: the polytope is {U ≥ 0, every row and column sums to n},
    // so U = 1 everywhere is feasible; for V = c·1 + D with D of zero row and column sums and
    // |D| < 1, the projection is 1 + D (shift along the constraint normals, stays positive).
    let n = 4;
    let p = SparsePattern::dense(n, n).unwrap();
    let s = vec![1.0 / n as f64; n];
    let mut v = vec![7.0; n * n];
    // Perturbation with zero row and column sums (stays interior).
    let d = [
        0.5, -0.5, 0.0, 0.0, -0.5, 0.5, 0.0, 0.0, 0.0, 0.0, 0.3, -0.3, 0.0, 0.0, -0.3, 0.3,
    ];
    for k in 0..n * n {
        v[k] += d[k];
    }
    let mut u = vec![0.0; n * n];
    project_transport_polytope(&p, &s, &s, &v, &mut u, &TransportOptions::default()).unwrap();
    for k in 0..n * n {
        assert!((u[k] - (1.0 + d[k])).abs() < 1e-12, "{k}: {}", u[k]);
    }
}

#[test]
fn multisimplex_projection_of_many_columns_is_that_of_each_column_alone() {
    // 5000 columns: the projection and its violation run in blocks of columns (in parallel
    // with the `rayon` feature); every column must come out as if projected on its own.
    let mut rng = Rng(4242);
    let (m, n) = (40, 5000);
    let p = random_pattern(&mut rng, m, n, 0.15);
    let w: Vec<f64> = (0..m).map(|_| rng.range(0.05, 1.0)).collect();
    let v = random_values(&mut rng, p.nnz(), 3.0);
    let mut proj = MultiSimplexProjection::new(Arc::new(p.clone()), w.clone()).unwrap();
    let mut u = vec![0.0; p.nnz()];
    let info = proj.project(&v, &mut u).unwrap();
    let rows = p.row_idx();
    let mut worst: f64 = 0.0;
    for j in [0, 1, 2047, 2048, 2049, 4095, 4096, n - 1] {
        let r = p.col_range(j);
        let wj: Vec<f64> = r.clone().map(|q| w[rows[q] as usize]).collect();
        let one = SparsePattern::dense(r.len(), 1).unwrap();
        let mut alone = vec![0.0; r.len()];
        project_weighted_multisimplex(&one, &wj, &v[r.clone()], &mut alone).unwrap();
        assert_eq!(&u[r.clone()], &alone[..], "column {j}");
    }
    for j in 0..n {
        let s: f64 = p.col_range(j).map(|q| w[rows[q] as usize] * u[q]).sum();
        worst = worst.max((s - 1.0).abs());
    }
    assert_eq!(info.violation, worst.max(0.0));
    assert!(info.violation <= 1e-12);
    // a column sum off by 0.25 in the first block, a negative entry in the last, and a column
    // sum off by 0.25 in the middle one
    let mut first = u.clone();
    let q_first = p.col_range(5).start;
    first[q_first] -= 0.25 / w[rows[q_first] as usize];
    assert!((proj.violation(&first) - 0.25_f64.max(-first[q_first])).abs() <= 1e-12);
    let mut bad = u.clone();
    let q_last = p.col_range(n - 1).start;
    bad[q_last] = -0.5;
    let s_last: f64 = p
        .col_range(n - 1)
        .map(|q| w[rows[q] as usize] * bad[q])
        .sum();
    let expected = 0.5_f64.max((s_last - 1.0).abs());
    assert!((proj.violation(&bad) - expected).abs() <= 1e-12);
    let mut off = u.clone();
    let q_mid = p.col_range(3000).start;
    off[q_mid] += 0.25 / w[rows[q_mid] as usize];
    assert!((proj.violation(&off) - 0.25).abs() <= 1e-12);
    off[q_mid] = f64::NAN;
    assert_eq!(proj.violation(&off), f64::INFINITY);
}
