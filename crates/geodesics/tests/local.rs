//! LocalDistances (sparse, radius-limited) and dense all-pairs distances.

use geodesics::{FastMarching, GeodesicError, LocalDistances, all_pairs};
use meshio::{SurfacePoint, primitives};

fn check_structure(l: &LocalDistances) {
    let n = l.n_vertices();
    assert_eq!(l.row_ptr().len(), n + 1);
    assert_eq!(l.row_ptr()[n], l.nnz());
    assert_eq!(l.values().len(), l.nnz());
    for i in 0..n {
        let (cols, vals) = l.row(i);
        assert!(cols.windows(2).all(|w| w[0] < w[1]), "row {i} not sorted");
        assert!(cols.iter().all(|&j| j < n));
        for (&j, &d) in cols.iter().zip(vals) {
            assert!(d >= 0.0 && d <= l.radius(), "({i}, {j}) = {d}");
        }
    }
}

#[test]
fn local_distances_are_symmetric_with_zero_diagonal() {
    let s = primitives::icosphere(3);
    let l = LocalDistances::new(&s, 0.4).unwrap();
    check_structure(&l);
    for i in 0..s.n_vertices() {
        assert_eq!(l.get(i, i), Some(0.0), "diagonal {i}");
        let (cols, vals) = l.row(i);
        for (&j, &d) in cols.iter().zip(vals) {
            assert_eq!(l.get(j, i), Some(d), "({i}, {j})");
        }
    }
}

#[test]
fn local_distances_take_the_min_of_both_marches() {
    let s = primitives::torus(2.0, 0.6, 30, 14);
    let fm = FastMarching::new(&s);
    let r = 0.9;
    let l = LocalDistances::from_solver(&fm, r).unwrap();
    let full = fm
        .par_distances(
            &(0..s.n_vertices() as u32)
                .map(SurfacePoint::Vertex)
                .collect::<Vec<_>>(),
            None,
        )
        .unwrap();
    let mut kept = 0;
    for i in 0..s.n_vertices() {
        for j in 0..s.n_vertices() {
            let (dij, dji) = (full[i][j], full[j][i]);
            let expect = if i == j {
                Some(0.0)
            } else if dij <= r || dji <= r {
                // present if either march reached the other within R
                Some(match (dij <= r, dji <= r) {
                    (true, true) => dij.min(dji),
                    (true, false) => dij,
                    _ => dji,
                })
            } else {
                None
            };
            assert_eq!(l.get(i, j), expect, "({i}, {j})");
            kept += expect.is_some() as usize;
        }
    }
    assert_eq!(kept, l.nnz());
}

#[test]
fn local_distances_are_monotone_in_radius() {
    let s = primitives::icosphere(3);
    let fm = FastMarching::new(&s);
    let small = LocalDistances::from_solver(&fm, 0.2).unwrap();
    let large = LocalDistances::from_solver(&fm, 0.5).unwrap();
    assert!(small.nnz() < large.nnz());
    for i in 0..s.n_vertices() {
        let (cols, vals) = small.row(i);
        for (&j, &d) in cols.iter().zip(vals) {
            assert_eq!(large.get(i, j), Some(d), "({i}, {j})");
        }
    }
    // radius 0: only the diagonal
    let zero = LocalDistances::from_solver(&fm, 0.0).unwrap();
    assert_eq!(zero.nnz(), s.n_vertices());
}

#[test]
fn local_distances_roughly_satisfy_the_triangle_inequality() {
    let s = primitives::icosphere(3);
    let l = LocalDistances::new(&s, 0.5).unwrap();
    let h = s.mean_edge_length();
    let mut worst: f64 = 0.0;
    for i in 0..s.n_vertices() {
        let (cols, vals) = l.row(i);
        for (&j, &dij) in cols.iter().zip(vals) {
            let (cols2, vals2) = l.row(j);
            for (&k, &djk) in cols2.iter().zip(vals2) {
                if let Some(dik) = l.get(i, k) {
                    worst = worst.max(dik - (dij + djk));
                }
            }
        }
    }
    // fast-marching error only: a small fraction of an edge
    assert!(worst < 0.02 * h, "violation {worst} (edge {h})");
}

#[test]
fn local_distances_convert_to_faer_keeping_the_zero_diagonal() {
    let s = primitives::icosphere(2);
    let l = LocalDistances::new(&s, 0.5).unwrap();
    let m = l.to_faer();
    assert_eq!(m.nrows(), s.n_vertices());
    assert_eq!(m.ncols(), s.n_vertices());
    let (sym, vals) = m.parts();
    assert_eq!(sym.row_ptr(), l.row_ptr());
    assert_eq!(sym.col_idx(), l.col_idx());
    assert_eq!(vals, l.values());
    assert_eq!(vals.len(), l.nnz());
    assert!(l.nnz() > s.n_vertices());
}

#[test]
fn local_distances_work_on_several_components_and_reject_bad_radii() {
    let a = primitives::icosphere(1);
    let b = primitives::grid(4, 4, 1.0)
        .map_positions(|p| [p[0] + 3.0, p[1], p[2]])
        .unwrap();
    let u = primitives::disjoint_union(&[&a, &b]);
    let l = LocalDistances::new(&u, 10.0).unwrap();
    let na = a.n_vertices();
    for i in 0..u.n_vertices() {
        let (cols, _) = l.row(i);
        let expect = if i < na { na } else { u.n_vertices() - na };
        assert_eq!(cols.len(), expect, "row {i}");
        assert!(cols.iter().all(|&j| (j < na) == (i < na)));
    }
    assert!(matches!(
        LocalDistances::new(&u, -1.0),
        Err(GeodesicError::InvalidRadius { .. })
    ));
    assert!(matches!(
        LocalDistances::new(&u, f64::NAN),
        Err(GeodesicError::InvalidRadius { .. })
    ));
}

#[test]
fn all_pairs_is_symmetric_min_of_rows_with_zero_diagonal() {
    let s = primitives::icosphere(2);
    let fm = FastMarching::new(&s);
    let d = all_pairs(&s);
    let n = s.n_vertices();
    assert_eq!((d.nrows(), d.ncols()), (n, n));
    let rows = fm
        .par_distances(
            &(0..n as u32).map(SurfacePoint::Vertex).collect::<Vec<_>>(),
            None,
        )
        .unwrap();
    for i in 0..n {
        assert_eq!(d[(i, i)], 0.0);
        for j in 0..n {
            assert_eq!(d[(i, j)], d[(j, i)]);
            if i != j {
                assert_eq!(d[(i, j)], rows[i][j].min(rows[j][i]));
            }
        }
    }
    // and it agrees with the sparse matrix where that has entries
    let l = LocalDistances::from_solver(&fm, 0.6).unwrap();
    for i in 0..n {
        let (cols, vals) = l.row(i);
        for (&j, &v) in cols.iter().zip(vals) {
            assert_eq!(d[(i, j)], v);
        }
    }
}

#[test]
fn all_pairs_is_infinite_between_components() {
    let a = primitives::icosphere(0);
    let b = primitives::icosphere(0)
        .map_positions(|p| [p[0] + 4.0, p[1], p[2]])
        .unwrap();
    let u = primitives::disjoint_union(&[&a, &b]);
    let d = all_pairs(&u);
    for i in 0..24 {
        for j in 0..24 {
            assert_eq!(d[(i, j)].is_finite(), (i < 12) == (j < 12));
        }
    }
}

#[test]
fn capped_marches_keep_the_nearest_vertices_and_record_their_reach() {
    let s = primitives::icosphere(3);
    let fm = FastMarching::new(&s);
    let r = 0.6;
    let full = LocalDistances::from_solver(&fm, r).unwrap();
    // a cap above every ball changes nothing
    let big = LocalDistances::from_solver_capped(&fm, r, s.n_vertices()).unwrap();
    assert_eq!(big.capped_rows(), 0);
    assert_eq!(big.row_ptr(), full.row_ptr());
    assert_eq!(big.col_idx(), full.col_idx());
    assert_eq!(big.values(), full.values());
    let cap = 12;
    let c = LocalDistances::from_solver_capped(&fm, r, cap).unwrap();
    check_structure(&c);
    assert!(c.capped_rows() > 0);
    assert!(c.nnz() <= 2 * cap * s.n_vertices());
    for i in 0..s.n_vertices() {
        let reach = c.reach(i);
        assert!(reach > 0.0 && reach <= r);
        // every vertex within the reach (with a margin below the cap's ties) is in the row, with
        // the uncapped distance
        let (cols, vals) = full.row(i);
        for (&j, &d) in cols.iter().zip(vals) {
            if d < 0.999 * reach {
                let got = c
                    .get(i, j)
                    .unwrap_or_else(|| panic!("({i}, {j}) at {d} < {reach}"));
                // (a march stopped early cannot re-open vertices: equal up to those corrections)
                assert!((got - d).abs() <= 1e-3 * r, "({i}, {j}): {got} vs {d}");
            }
        }
        // symmetric
        let (cc, cv) = c.row(i);
        for (&j, &d) in cc.iter().zip(cv) {
            assert_eq!(c.get(j, i), Some(d));
        }
    }
    // the uncapped matrix reports its radius as the reach everywhere
    assert!((0..s.n_vertices()).all(|i| full.reach(i) == r));
}
