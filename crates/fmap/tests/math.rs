//! Mathematical properties of the functional-map energy, solver, conversions and refinements.

mod common;

use common::{Lcg, blob, permuted_copy, small_opts};
use faer::Mat;
use fmap::{
    FmapOptions, FmapProblem, FunctionalMap, IcpOptions, Method, P2pRule, PipelineOptions,
    PreparedShape, ShapeData, fmap_from_point_map, icp, match_shapes, nearest_neighbors, point_map,
    solve_fmap, zoomout,
};

fn prepared_pair() -> (PreparedShape, PreparedShape, Vec<u32>) {
    let m = blob(3);
    let (copy, perm) = permuted_copy(&m, 7);
    let opts = small_opts();
    let (a, _, _) = PreparedShape::new(&m, &opts).unwrap();
    let (b, _, _) = PreparedShape::new(&copy, &opts).unwrap();
    (a, b, perm)
}

#[test]
fn fm_on_isometric_copy_is_signed_identity_and_recovers_permutation() {
    let (a, b, perm) = prepared_pair();
    // distinct eigenvalues (the test relies on it)
    for w in a.basis.eigenvalues[..21].windows(2) {
        assert!(w[1] - w[0] > 1e-3 * w[1], "{w:?}");
    }
    for opts in [
        PipelineOptions::default().fm_full,
        PipelineOptions::default().fm_plain,
    ] {
        let (fm, stats) = solve_fmap(&a, &b, 20, &opts).unwrap();
        assert!(stats.relative_residual < 1e-9);
        for i in 0..20 {
            for j in 0..20 {
                let v = fm.c[(i, j)];
                if i == j {
                    assert!((v.abs() - 1.0).abs() < 1e-6, "C[{i},{i}] = {v}");
                } else {
                    assert!(v.abs() < 1e-6, "C[{i},{j}] = {v}");
                }
            }
        }
        let map = point_map(&fm, &a.basis, &b.basis, P2pRule::PyFm).unwrap();
        assert_eq!(map, perm);
        let map2 = point_map(&fm, &a.basis, &b.basis, P2pRule::Transport).unwrap();
        assert_eq!(map2, perm);
    }
}

#[test]
fn zoomout_and_icp_keep_the_exact_permutation() {
    let (a, b, perm) = prepared_pair();
    let fm = fmap_from_point_map(&perm, &a.basis, &b.basis, 10, 10).unwrap();
    let (z, zmap) = zoomout(&fm, &a.basis, &b.basis, &small_opts().zoomout).unwrap();
    assert_eq!(z.k_source(), 30);
    assert_eq!(zmap, perm);
    let (_, imap) = icp(&fm, &a.basis, &b.basis, &IcpOptions::default()).unwrap();
    assert_eq!(imap, perm);
}

#[test]
fn zoomout_from_a_perturbed_map_recovers_the_permutation() {
    let (a, b, perm) = prepared_pair();
    // the true 10×10 map, rotated a little in the (1,2) and (3,4) planes
    let mut fm = fmap_from_point_map(&perm, &a.basis, &b.basis, 10, 10).unwrap();
    let (c, s) = (0.3f64.cos(), 0.3f64.sin());
    let mut r = Mat::<f64>::identity(10, 10);
    for p in [1, 3, 5, 7] {
        r[(p, p)] = c;
        r[(p + 1, p + 1)] = c;
        r[(p, p + 1)] = -s;
        r[(p + 1, p)] = s;
    }
    fm.c = &fm.c * &r;
    let before = point_map(&fm, &a.basis, &b.basis, P2pRule::PyFm).unwrap();
    let wrong = before.iter().zip(&perm).filter(|(a, b)| a != b).count();
    assert!(
        wrong > 20,
        "the perturbation must break the initial map ({wrong} wrong)"
    );
    let (_, zmap) = zoomout(&fm, &a.basis, &b.basis, &small_opts().zoomout).unwrap();
    let wrong = zmap.iter().zip(&perm).filter(|(a, b)| a != b).count();
    assert_eq!(wrong, 0);
}

fn problem(k_from: usize, k_to: usize) -> (FmapProblem, PreparedShape, PreparedShape) {
    problem_with(k_from, k_to, &FmapOptions::default())
}

/// A blob and a stretched copy, prepared with 30 eigenpairs.
fn stretched_pair() -> (PreparedShape, PreparedShape) {
    let m = blob(2);
    let m2 = m.map_positions(|p| [p[0] * 1.1, p[1], p[2] * 0.9]).unwrap();
    let opts = PipelineOptions {
        n_eigen: 30,
        ..Default::default()
    };
    let (a, _, _) = PreparedShape::new(&m, &opts).unwrap();
    let (b, _, _) = PreparedShape::new(&m2, &opts).unwrap();
    (a, b)
}

fn problem_with(
    k_from: usize,
    k_to: usize,
    fm: &FmapOptions,
) -> (FmapProblem, PreparedShape, PreparedShape) {
    let (a, b) = stretched_pair();
    let da = ShapeData {
        basis: &a.basis,
        mesh: &a.mesh,
        descriptors: a.descriptors.as_ref(),
    };
    let db = ShapeData {
        basis: &b.basis,
        mesh: &b.mesh,
        descriptors: b.descriptors.as_ref(),
    };
    let p = FmapProblem::new(&da, &db, k_from, k_to, fm).unwrap();
    (p, a, b)
}

#[test]
fn dense_direct_solve_equals_cg_solve() {
    use fmap::{LaplacianTerm, Orientation};
    let variants = [
        FmapOptions::default(),
        FmapOptions {
            orientation: Orientation::Reversing,
            laplacian: LaplacianTerm::Plain,
            ..FmapOptions::default()
        },
        FmapOptions {
            w_dcomm: 0.0,
            w_orient: 0.0,
            ..FmapOptions::default()
        },
        FmapOptions {
            fix_constant: false,
            w_orient: 0.0,
            ..FmapOptions::default()
        },
    ];
    for fm in &variants {
        for (kf, kt) in [(12, 9), (9, 12), (16, 16)] {
            let (dense, _, _) = problem_with(kf, kt, fm);
            let cg_opts = FmapOptions {
                dense_max_unknowns: 0,
                tol: 1e-13,
                ..fm.clone()
            };
            let (cg, _, _) = problem_with(kf, kt, &cg_opts);
            let (xd, sd) = dense.solve().unwrap();
            let (xc, sc) = cg.solve().unwrap();
            assert_eq!(sd.iterations, 0, "the dense path ran");
            assert!(sc.iterations > 0, "the CG path ran");
            assert!(sd.relative_residual < 1e-11, "{}", sd.relative_residual);
            let scale = (0..kf)
                .flat_map(|j| (0..kt).map(move |i| (i, j)))
                .fold(0.0f64, |m, (i, j)| m.max(xc[(i, j)].abs()));
            let diff = (0..kf)
                .flat_map(|j| (0..kt).map(move |i| (i, j)))
                .fold(0.0f64, |m, (i, j)| m.max((xd[(i, j)] - xc[(i, j)]).abs()));
            assert!(
                diff < 1e-9 * scale,
                "{kf}x{kt}: |dense − cg| = {diff}, |x| = {scale}"
            );
            assert!((sd.energy - sc.energy).abs() <= 1e-10 * sc.energy.abs().max(1e-300));
        }
    }
}

/// The energy's view of a prepared shape with descriptors `d`.
fn data<'a>(s: &'a PreparedShape, d: &'a Mat<f64>) -> ShapeData<'a> {
    ShapeData {
        basis: &s.basis,
        mesh: &s.mesh,
        descriptors: d.as_ref(),
    }
}

#[test]
fn negating_added_descriptor_columns_equals_assembling_the_negated_problem() {
    // the lifted starts of the search: one assembly, one solve per negated added column
    let (a, b) = stretched_pair();
    let q = a.descriptors.ncols();
    // three added columns: eigenfunctions 1, 2, 3 of each shape
    let aug = |s: &PreparedShape, negate: &[usize]| -> Mat<f64> {
        Mat::from_fn(s.descriptors.nrows(), q + 3, |i, j| {
            if j < q {
                s.descriptors[(i, j)]
            } else {
                let v = s.basis.vectors[(i, j - q + 1)];
                if negate.contains(&j) { -v } else { v }
            }
        })
    };
    let fm = FmapOptions {
        operator_descriptors: Some(q),
        ..FmapOptions::default()
    };
    let (ab, bb) = (aug(&a, &[]), aug(&b, &[]));
    let base = FmapProblem::new(&data(&a, &ab), &data(&b, &bb), 12, 12, &fm).unwrap();
    let flips = [q, q + 2];
    let an = aug(&a, &flips);
    let fresh = FmapProblem::new(&data(&a, &an), &data(&b, &bb), 12, 12, &fm).unwrap();
    let reused = base.with_from_columns_negated(&flips).unwrap();
    assert_eq!(fresh.mu, reused.mu);
    let (xf, _) = fresh.solve().unwrap();
    let (xr, _) = reused.solve().unwrap();
    let (x0, _) = base.solve().unwrap();
    let (mut diff, mut moved) = (0.0f64, 0.0f64);
    for j in 0..12 {
        for i in 0..12 {
            diff = diff.max((xf[(i, j)] - xr[(i, j)]).abs());
            moved = moved.max((xf[(i, j)] - x0[(i, j)]).abs());
        }
    }
    assert!(diff < 1e-12, "reused and fresh solutions differ by {diff}");
    assert!(
        moved > 1e-6,
        "the flips must change the solution (moved {moved})"
    );
    // an operator descriptor's sign is part of the operators: refused
    assert!(base.with_from_columns_negated(&[0]).is_err());
    assert!(base.with_from_columns_negated(&[q + 3]).is_err());
}

#[test]
fn appending_descriptor_columns_equals_assembling_the_longer_problem() {
    // the lifted starts of the search reuse the plain solve's operators
    let (a, b) = stretched_pair();
    let q = a.descriptors.ncols();
    let aug = |s: &PreparedShape| -> Mat<f64> {
        Mat::from_fn(s.descriptors.nrows(), q + 3, |i, j| {
            if j < q {
                s.descriptors[(i, j)]
            } else {
                3.0 * s.basis.vectors[(i, j - q + 1)]
            }
        })
    };
    let plain_of = |fm: &FmapOptions| {
        FmapProblem::new(
            &data(&a, &a.descriptors),
            &data(&b, &b.descriptors),
            12,
            10,
            fm,
        )
        .unwrap()
    };
    for normalize_weights in [true, false] {
        let fm = FmapOptions {
            normalize_weights,
            ..FmapOptions::default()
        };
        let plain = plain_of(&fm);
        assert_eq!(plain.operator_descriptors(), q);
        let (aa, ba) = (aug(&a), aug(&b));
        let fresh = FmapProblem::new(
            &data(&a, &aa),
            &data(&b, &ba),
            12,
            10,
            &FmapOptions {
                operator_descriptors: Some(q),
                ..fm.clone()
            },
        )
        .unwrap();
        let reused = plain
            .with_descriptors(&data(&a, &aa), &data(&b, &ba))
            .unwrap();
        // built by the same code from the same numbers: equal, not only close
        assert_eq!(fresh.mu, reused.mu);
        assert_eq!(fresh.coefficients(), reused.coefficients());
        let (xf, _) = fresh.solve().unwrap();
        let (xr, _) = reused.solve().unwrap();
        let (x0, _) = plain.solve().unwrap();
        assert_eq!(xf, xr, "reused and fresh solutions differ");
        let mut moved = 0.0f64;
        for j in 0..12 {
            for i in 0..10 {
                moved = moved.max((xf[(i, j)] - x0[(i, j)]).abs());
            }
        }
        assert!(
            moved > 1e-6,
            "the added columns must change the solution ({moved})"
        );
    }
    // descriptors other than the operators' are refused
    let plain = plain_of(&FmapOptions::default());
    let mut other = a.descriptors.clone();
    other[(0, 0)] += 1.0;
    other[(5, 3)] -= 2.0;
    assert!(
        plain
            .with_descriptors(&data(&a, &other), &data(&b, &b.descriptors))
            .is_err()
    );
    let short = a.descriptors.as_ref().subcols(0, q - 1).to_owned();
    let short_b = b.descriptors.as_ref().subcols(0, q - 1).to_owned();
    assert!(
        plain
            .with_descriptors(&data(&a, &short), &data(&b, &short_b))
            .is_err()
    );
}

#[test]
fn energy_gradient_matches_finite_differences() {
    let (p, _, _) = problem(12, 9);
    let mut rng = Lcg(3);
    let x = Mat::<f64>::from_fn(9, 12, |_, _| rng.uniform() - 0.5);
    let g = p.gradient(x.as_ref());
    let h = 1e-4;
    let mut worst = 0.0f64;
    let gmax = (0..12)
        .flat_map(|j| (0..9).map(move |i| (i, j)))
        .fold(0.0f64, |m, (i, j)| m.max(g[(i, j)].abs()));
    for j in 0..12 {
        for i in 0..9 {
            let mut xp = x.clone();
            xp[(i, j)] += h;
            let mut xm = x.clone();
            xm[(i, j)] -= h;
            let fd = (p.energy(xp.as_ref()) - p.energy(xm.as_ref())) / (2.0 * h);
            worst = worst.max((fd - g[(i, j)]).abs());
        }
    }
    // the energy is quadratic: central differences are exact up to rounding
    assert!(worst < 1e-7 * gmax.max(1.0), "worst {worst}, |g| {gmax}");
}

#[test]
fn solution_satisfies_the_normal_equations() {
    let (p, _, _) = problem(15, 15);
    let (x, stats) = p.solve().unwrap();
    let g = p.gradient(x.as_ref());
    let g0 = p.gradient(Mat::<f64>::zeros(15, 15).as_ref());
    let norm = |m: &Mat<f64>, c0: usize| {
        (c0..m.ncols())
            .flat_map(|j| (0..m.nrows()).map(move |i| (i, j)))
            .map(|(i, j)| m[(i, j)].powi(2))
            .sum::<f64>()
            .sqrt()
    };
    assert!(
        norm(&g, 1) < 1e-9 * norm(&g0, 1),
        "{} vs {}",
        norm(&g, 1),
        norm(&g0, 1)
    );
    // the fixed first column is ±e0
    assert!((x[(0, 0)].abs() - 1.0).abs() < 1e-12);
    assert!((1..15).all(|i| x[(i, 0)] == 0.0));
    // and it is a minimum: any perturbation of the free columns increases the energy
    let mut rng = Lcg(11);
    for _ in 0..5 {
        let mut y = x.clone();
        for j in 1..15 {
            for i in 0..15 {
                y[(i, j)] += 1e-3 * (rng.uniform() - 0.5);
            }
        }
        assert!(p.energy(y.as_ref()) > stats.energy);
    }
}

#[test]
fn nearest_neighbors_equal_brute_force() {
    let mut rng = Lcg(5);
    for d in [3usize, 30, 100] {
        let data = Mat::<f64>::from_fn(700, d, |_, _| rng.uniform());
        let query = Mat::<f64>::from_fn(530, d, |_, _| rng.uniform());
        let nn = nearest_neighbors(query.as_ref(), data.as_ref()).unwrap();
        for i in 0..530 {
            let mut best = (f64::INFINITY, 0usize);
            for j in 0..700 {
                let s: f64 = (0..d).map(|c| (query[(i, c)] - data[(j, c)]).powi(2)).sum();
                if s < best.0 {
                    best = (s, j);
                }
            }
            assert_eq!(nn[i] as usize, best.1, "d = {d}, query {i}");
        }
    }
    // larger data on a curve (near-ties between neighbours) and random
    for curve in [true, false] {
        let d = 40;
        let data = Mat::<f64>::from_fn(2600, d, |i, c| {
            if curve {
                ((i as f64) * 0.003 * (c + 1) as f64).sin()
            } else {
                rng.uniform()
            }
        });
        let query = Mat::<f64>::from_fn(300, d, |i, c| {
            if curve {
                ((i as f64 * 8.7 + 0.5) * 0.003 * (c + 1) as f64).sin() + 0.01 * rng.uniform()
            } else {
                rng.uniform()
            }
        });
        let nn = nearest_neighbors(query.as_ref(), data.as_ref()).unwrap();
        for i in 0..300 {
            let mut best = (f64::INFINITY, 0usize);
            for j in 0..2600 {
                let s: f64 = (0..d).map(|c| (query[(i, c)] - data[(j, c)]).powi(2)).sum();
                if s < best.0 {
                    best = (s, j);
                }
            }
            assert_eq!(nn[i] as usize, best.1, "curve {curve}, query {i}");
        }
    }
    // exact duplicates: ties go to the smallest index
    let data = Mat::<f64>::from_fn(10, 4, |i, c| ((i % 5) * 10 + c) as f64);
    let nn = nearest_neighbors(data.as_ref(), data.as_ref()).unwrap();
    assert_eq!(nn, vec![0, 1, 2, 3, 4, 0, 1, 2, 3, 4]);
}

#[test]
fn fmap_of_a_point_map_transfers_functions_like_the_map() {
    let (a, b, perm) = prepared_pair();
    // pushing target eigenfunctions through the pull-back equals composing with the map
    let fm = fmap_from_point_map(&perm, &a.basis, &b.basis, 15, 15).unwrap();
    let pb = fm.pull_back();
    // exact isometric copy: the pull-back is orthogonal (signed identity)
    let prod = &pb * pb.transpose();
    for i in 0..15 {
        for j in 0..15 {
            let e = if i == j { 1.0 } else { 0.0 };
            assert!((prod[(i, j)] - e).abs() < 1e-8);
        }
    }
    let back = FunctionalMap::from_pull_back(pb.as_ref());
    assert_eq!(back.c, fm.c);
}

#[test]
fn pipeline_is_deterministic() {
    let m = blob(3);
    let (copy, _) = permuted_copy(&m, 9);
    let copy = copy.map_positions(|p| [p[0] * 1.05, p[1], p[2]]).unwrap();
    let opts = small_opts();
    for method in [Method::Idpc, Method::ZoomOut, Method::FmIcp] {
        let r1 = match_shapes(&m, &copy, method, &opts).unwrap();
        let r2 = match_shapes(&m, &copy, method, &opts).unwrap();
        assert_eq!(r1.map, r2.map);
        assert_eq!(r1.fmap.c, r2.fmap.c);
    }
}

/// Reference `Φᵀ W(f) Φ` of [`fmap::operators::orientation_operators`], face by face:
/// `Σ_faces (area/3) (Σ_corners φ_a) ⟨n × ∇f, ∇φ_b⟩`, gradients of the linear interpolants from
/// the face's Gram matrix (not the rotated-edge formulas of the implementation).
fn orientation_reference(
    mesh: &meshio::TriMesh,
    phi: faer::MatRef<'_, f64>,
    f: &[f64],
) -> Mat<f64> {
    let k = phi.ncols();
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let dot = |a: [f64; 3], b: [f64; 3]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let mut out = Mat::<f64>::zeros(k, k);
    let pos = mesh.positions();
    for face in mesh.faces() {
        let v = face.map(|x| x as usize);
        let (e1, e2) = (sub(pos[v[1]], pos[v[0]]), sub(pos[v[2]], pos[v[0]]));
        let nn = cross(e1, e2);
        let area = 0.5 * dot(nn, nn).sqrt();
        let nrm = nn.map(|x| x / (2.0 * area));
        let (g11, g12, g22) = (dot(e1, e1), dot(e1, e2), dot(e2, e2));
        let det = g11 * g22 - g12 * g12;
        // the gradient of the linear function with values u at the corners
        let grad = |u: [f64; 3]| {
            let (d1, d2) = (u[1] - u[0], u[2] - u[0]);
            let (a1, a2) = ((g22 * d1 - g12 * d2) / det, (g11 * d2 - g12 * d1) / det);
            [0, 1, 2].map(|c| a1 * e1[c] + a2 * e2[c])
        };
        let rot = cross(nrm, grad(v.map(|x| f[x])));
        for b in 0..k {
            let w = area / 3.0 * dot(rot, grad(v.map(|x| phi[(x, b)])));
            for a in 0..k {
                out[(a, b)] += w * (phi[(v[0], a)] + phi[(v[1], a)] + phi[(v[2], a)]);
            }
        }
    }
    out
}

#[test]
fn reduced_operators_equal_their_definitions_for_any_thread_count() {
    let (a, _, _) = prepared_pair();
    let k = 12;
    // 11 columns: a batch of 8 and one of 3
    let mut rng = Lcg(5);
    let descr = Mat::from_fn(a.basis.n(), 11, |i, q| {
        if q == 0 {
            a.basis.vectors[(i, 3)]
        } else {
            a.descriptors[(i, q % a.descriptors.ncols())] + 0.1 * rng.uniform()
        }
    });
    let phi = a.basis.vectors.as_ref().subcols(0, k);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| {
                (
                    fmap::operators::multiplication_operators(&a.basis, k, descr.as_ref()),
                    fmap::operators::orientation_operators(
                        &a.mesh,
                        &a.basis,
                        k,
                        descr.as_ref(),
                        false,
                    ),
                    fmap::operators::orientation_operators(
                        &a.mesh,
                        &a.basis,
                        k,
                        descr.as_ref(),
                        true,
                    ),
                )
            })
    };
    let (mul, ori, rev) = run(1);
    assert_eq!((mul.len(), ori.len(), rev.len()), (11, 11, 11));
    for q in 0..11 {
        let f: Vec<f64> = (0..a.basis.n()).map(|i| descr[(i, q)]).collect();
        // Φᵀ M diag(f) Φ
        let mut want = Mat::<f64>::zeros(k, k);
        for i in 0..a.basis.n() {
            for r in 0..k {
                for c in 0..k {
                    want[(r, c)] += a.basis.mass[i] * f[i] * phi[(i, r)] * phi[(i, c)];
                }
            }
        }
        let scale = want.norm_max();
        assert!((&mul[q] - &want).norm_max() <= 1e-12 * scale, "q = {q}");
        let want = orientation_reference(&a.mesh, phi, &f);
        let scale = want.norm_max();
        assert!(scale > 0.0);
        assert!(
            (&ori[q] - &want).norm_max() <= 1e-10 * scale,
            "q = {q}: {}",
            (&ori[q] - &want).norm_max() / scale
        );
        assert!((&rev[q] + &want).norm_max() <= 1e-10 * scale, "q = {q}");
    }
    for threads in [2, 3] {
        let (m2, o2, r2) = run(threads);
        assert!(m2 == mul && o2 == ori && r2 == rev, "{threads} threads");
    }
}
