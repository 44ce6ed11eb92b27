//! Properties of the eigensolvers.

use meshio::{TriMesh, primitives};
use spectral::{
    Basis, EigMethod, EigOptions, EigSolver, Laplacian, LaplacianKind, SpectralError, basis, eigs,
};

fn lanczos() -> EigOptions {
    EigOptions {
        method: EigMethod::Lanczos,
        ..Default::default()
    }
}

fn dense() -> EigOptions {
    EigOptions {
        method: EigMethod::Dense,
        ..Default::default()
    }
}

fn check_basis(b: &Basis, tol_res: f64) {
    assert!(
        b.eigenvalues.windows(2).all(|w| w[0] <= w[1]),
        "not ascending"
    );
    let worst = b.residuals.iter().copied().fold(0.0, f64::max);
    assert!(worst <= tol_res, "residual {worst:e}");
    let ortho = b.orthonormality_error();
    assert!(ortho <= 1e-10, "‖ΦᵀMΦ − I‖ = {ortho:e}");
}

/// Largest |λ_l − l(l+1)| over full shells l = 1..=lmax of the unit sphere.
fn sphere_error(b: &Basis, lmax: usize) -> f64 {
    let mut i = 1;
    let mut worst = 0.0f64;
    for l in 1..=lmax {
        let exact = (l * (l + 1)) as f64;
        for _ in 0..(2 * l + 1) {
            worst = worst.max((b.eigenvalues[i] - exact).abs() / exact);
            i += 1;
        }
    }
    worst
}

#[test]
fn sphere_spectrum_is_l_l_plus_1_and_improves_under_refinement() {
    let lmax = 4; // 25 eigenpairs
    let k = (lmax + 1) * (lmax + 1);
    let mut errors = Vec::new();
    for s in 2..=4 {
        let mesh = primitives::icosphere(s);
        let b = basis(&mesh, k, &EigOptions::default()).unwrap();
        check_basis(&b, 1e-9);
        assert!(b.eigenvalues[0].abs() < 1e-9);
        // multiplicity 2l+1: the gap between shells dwarfs the spread within one
        let mut i = 1;
        for l in 1..=lmax {
            let shell = &b.eigenvalues[i..i + 2 * l + 1];
            let spread = shell[2 * l] - shell[0];
            assert!(
                spread < 0.05 * (l * (l + 1)) as f64,
                "shell {l} at s={s}: {shell:?}"
            );
            i += 2 * l + 1;
        }
        errors.push(sphere_error(&b, lmax));
    }
    // O(h²) convergence: each subdivision halves h, so the error drops about 4×
    assert!(errors[0] < 0.15, "{errors:?}");
    assert!(
        errors[1] < 0.3 * errors[0] && errors[2] < 0.3 * errors[1],
        "{errors:?}"
    );
    assert!(errors[2] < 0.01, "{errors:?}");
}

#[test]
fn lanczos_agrees_with_dense_path() {
    let mesh = primitives::torus(1.0, 0.4, 40, 16); // 640 vertices
    let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap();
    let k = 40;
    let bl = eigs(&lap, k, &lanczos()).unwrap();
    let bd = eigs(&lap, k, &dense()).unwrap();
    check_basis(&bl, 1e-9);
    check_basis(&bd, 1e-9);
    let scale = bd.eigenvalues[k - 1];
    for (a, b) in bl.eigenvalues.iter().zip(&bd.eigenvalues) {
        assert!((a - b).abs() <= 1e-10 * scale, "{a} vs {b}");
    }
    // Same invariant subspace: each Lanczos vector lies in the span of the dense ones
    // (k+2 dense vectors so that a cluster cut at k stays inside).
    let bd2 = eigs(&lap, k + 8, &dense()).unwrap();
    let c = bd2.project(bl.vectors.as_ref());
    for j in 0..k - 2 {
        let captured: f64 = (0..k + 8).map(|i| c[(i, j)] * c[(i, j)]).sum();
        assert!((captured - 1.0).abs() < 1e-9, "vector {j}: {captured}");
    }
}

#[test]
fn lanczos_meets_residual_and_orthonormality_targets() {
    let mesh = primitives::icosphere(4); // 2562 vertices
    let b = basis(&mesh, 60, &EigOptions::default()).unwrap();
    assert_eq!(b.k(), 60);
    assert_eq!(b.n(), 2562);
    check_basis(&b, 1e-9);
}

#[test]
fn one_zero_eigenvalue_per_component() {
    let s = primitives::icosphere(3);
    let t = s
        .map_positions(|p| [p[0] * 0.5 + 4.0, p[1] * 0.5, p[2] * 0.5])
        .unwrap();
    let mesh = primitives::disjoint_union(&[&s, &t, &primitives::torus(1.0, 0.3, 30, 12)]);
    for opts in [lanczos(), dense()] {
        let b = basis(&mesh, 6, &opts).unwrap();
        check_basis(&b, 1e-9);
        let scale = b.eigenvalues[5];
        assert!(
            b.eigenvalues[..3].iter().all(|l| l.abs() < 1e-9 * scale),
            "{:?}",
            b.eigenvalues
        );
        assert!(b.eigenvalues[3] > 0.1, "{:?}", b.eigenvalues);
    }
}

#[test]
fn eigenvalues_scale_with_inverse_area() {
    let mesh = primitives::torus(1.0, 0.35, 48, 24);
    let big = mesh
        .map_positions(|p| [10.0 * p[0], 10.0 * p[1], 10.0 * p[2]])
        .unwrap();
    let a = basis(&mesh, 30, &EigOptions::default()).unwrap();
    let b = basis(&big, 30, &EigOptions::default()).unwrap();
    for i in 1..30 {
        assert!((a.eigenvalues[i] - 100.0 * b.eigenvalues[i]).abs() < 1e-9 * a.eigenvalues[i]);
    }
}

#[test]
fn lanczos_is_deterministic() {
    let mesh = primitives::torus(1.0, 0.3, 50, 25);
    let x = basis(&mesh, 40, &lanczos()).unwrap();
    let y = basis(&mesh, 40, &lanczos()).unwrap();
    assert_eq!(
        x.eigenvalues
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>(),
        y.eigenvalues
            .iter()
            .map(|v| v.to_bits())
            .collect::<Vec<_>>()
    );
    for j in 0..40 {
        for i in 0..x.n() {
            assert_eq!(x.vectors[(i, j)].to_bits(), y.vectors[(i, j)].to_bits());
        }
    }
}

#[test]
fn not_converged_is_reported() {
    let mesh = primitives::icosphere(4);
    let opts = EigOptions {
        max_restarts: 0,
        basis_size: Some(64),
        tol: 1e-14,
        ..lanczos()
    };
    match basis(&mesh, 50, &opts) {
        Err(SpectralError::NotConverged {
            converged,
            requested,
            max_residual,
            iterations,
        }) => {
            assert_eq!(requested, 50);
            assert!(converged < 50);
            assert!(max_residual > 1e-14);
            assert_eq!(iterations, 0);
        }
        other => panic!("expected NotConverged, got {other:?}"),
    }
    // the same request with a partial result allowed returns only converged pairs
    let popts = EigOptions {
        allow_partial: true,
        tol: 1e-8,
        ..opts.clone()
    };
    match basis(&mesh, 50, &popts) {
        Ok(b) => {
            assert!(b.k() >= 1 && b.k() <= 50);
            assert!(b.residuals.iter().all(|&r| r <= 1e-8));
            assert!(b.orthonormality_error() <= 1e-10);
        }
        Err(SpectralError::NotConverged { converged, .. }) => assert_eq!(converged, 0),
        Err(other) => panic!("{other:?}"),
    }
}

#[test]
fn unreferenced_vertex_is_a_typed_error() {
    let s = primitives::icosphere(1);
    let mut pos = s.positions().to_vec();
    pos.push([5.0, 5.0, 5.0]);
    let mesh = TriMesh::new(pos, s.faces().to_vec()).unwrap();
    let err = basis(&mesh, 3, &EigOptions::default()).unwrap_err();
    match err {
        SpectralError::ZeroMass { vertex, count, .. } => {
            assert_eq!(vertex, 42);
            assert_eq!(count, 1);
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn solver_reuses_symbolic_analysis_for_same_connectivity() {
    let a = primitives::torus(1.0, 0.3, 40, 30);
    let b = primitives::torus(1.0, 0.45, 40, 30);
    let la = Laplacian::new(&a, LaplacianKind::Cotangent).unwrap();
    let lb = Laplacian::new(&b, LaplacianKind::Cotangent).unwrap();
    let mut solver = EigSolver::new(lanczos());
    let _ = solver.solve(&la, 20).unwrap();
    let sym = solver.symbolic().unwrap().clone();
    assert!(sym.is_compatible(&lb));
    let with_reuse = solver.solve(&lb, 20).unwrap();
    let fresh = eigs(&lb, 20, &lanczos()).unwrap();
    for (x, y) in with_reuse.eigenvalues.iter().zip(&fresh.eigenvalues) {
        assert!((x - y).abs() <= 1e-12 * y.abs().max(1.0));
    }
}

#[test]
fn invalid_requests_are_rejected() {
    let mesh = primitives::icosphere(1);
    assert!(matches!(
        basis(&mesh, 0, &EigOptions::default()),
        Err(SpectralError::InvalidArgument(_))
    ));
    assert!(matches!(
        basis(&mesh, 43, &EigOptions::default()),
        Err(SpectralError::InvalidArgument(_))
    ));
    let pos = EigOptions {
        sigma: 0.1,
        ..Default::default()
    };
    assert!(matches!(
        basis(&mesh, 3, &pos),
        Err(SpectralError::InvalidArgument(_))
    ));
}

#[test]
fn robust_laplacian_basis_on_clean_mesh_matches_cotangent() {
    let mesh = primitives::icosphere(3);
    let lc = Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap();
    let lr = Laplacian::new(&mesh, LaplacianKind::Robust).unwrap();
    let a = eigs(&lc, 16, &EigOptions::default()).unwrap();
    let b = eigs(&lr, 16, &EigOptions::default()).unwrap();
    for i in 1..16 {
        assert!((a.eigenvalues[i] - b.eigenvalues[i]).abs() < 1e-4 * a.eigenvalues[i]);
    }
}

#[test]
fn lanczos_finds_multiplicities_larger_than_the_block() {
    // Shells l = 5, 6 of the sphere have multiplicity 11 and 13 > block size 8; a block Krylov
    // space sees at most b vectors of an eigenspace in exact arithmetic, so this checks that the
    // missing copies are recovered (rounding + restarts) and none is skipped.
    let mesh = primitives::icosphere(3); // 642 vertices
    let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap();
    let k = 49; // l = 0..=6 exactly
    let bl = eigs(&lap, k, &lanczos()).unwrap();
    let bd = eigs(&lap, k + 1, &dense()).unwrap();
    check_basis(&bl, 1e-9);
    let scale = bd.eigenvalues[k];
    for (i, (a, b)) in bl.eigenvalues.iter().zip(&bd.eigenvalues).enumerate() {
        assert!((a - b).abs() <= 1e-10 * scale, "pair {i}: {a} vs {b}");
    }
}

#[test]
fn lanczos_finds_eigenspaces_much_larger_than_the_block() {
    // 12 identical spheres: λ = 0 has multiplicity 12 and the l = 1 level multiplicity 36, both
    // far above the block size 8.
    let s = primitives::icosphere(1);
    let copies: Vec<TriMesh> = (0..12)
        .map(|c| {
            s.map_positions(|p| [p[0] + 3.0 * c as f64, p[1], p[2]])
                .unwrap()
        })
        .collect();
    let refs: Vec<&TriMesh> = copies.iter().collect();
    let mesh = primitives::disjoint_union(&refs);
    let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap();
    let k = 48;
    let mut solver = EigSolver::new(lanczos());
    let bl = solver.solve(&lap, k).unwrap();
    // the first Krylov run cannot see all 36 copies; the inertia check notices and reruns
    assert!(solver.last_stats().unwrap().inertia_reruns >= 1);
    let bd = eigs(&lap, k + 1, &dense()).unwrap();
    check_basis(&bl, 1e-9);
    let scale = bd.eigenvalues[k];
    assert!(bl.eigenvalues[..12].iter().all(|l| l.abs() < 1e-9 * scale));
    assert!(bl.eigenvalues[12] > 0.1 * scale);
    for (i, (a, b)) in bl.eigenvalues.iter().zip(&bd.eigenvalues).enumerate() {
        assert!((a - b).abs() <= 1e-10 * scale, "pair {i}: {a} vs {b}");
    }
}

/// `T = M^{1/2} (L − σM)^{-1} M^{1/2}` applied to blocks of 1, 3, 4, 8 and 16 columns (the row-major
/// simplicial kernels and faer's solve) agrees column by column and inverts `L − σM`.
#[test]
fn shift_invert_blocks_agree_with_single_column_solves() {
    use faer::Mat;
    use faer::dyn_stack::{MemBuffer, MemStack};
    use spectral::ShiftInvert;
    let lap = Laplacian::new(&primitives::icosphere(3), LaplacianKind::Cotangent).unwrap();
    let n = lap.n();
    let sigma = -0.01 / lap.total_mass();
    let op = ShiftInvert::new(&lap, sigma, faer::Par::Seq, None).unwrap();
    let x = Mat::<f64>::from_fn(n, 16, |i, j| ((i * 31 + j * 17) % 23) as f64 / 23.0 - 0.5);
    let single = |j: usize| {
        let mut y = x.as_ref().subcols(j, 1).to_owned();
        let mut buf = MemBuffer::new(op.apply_scratch(1));
        op.apply_in_place(y.as_mut(), MemStack::new(&mut buf));
        y
    };
    let reference: Vec<Mat<f64>> = (0..16).map(single).collect();
    // The single-column result solves (L − σM) M^{-1/2} y = M^{1/2} x.
    for (j, y) in reference.iter().enumerate().take(2) {
        let mut z = Mat::<f64>::zeros(n, 1);
        for i in 0..n {
            z[(i, 0)] = y[(i, 0)] / lap.mass[i].sqrt();
        }
        let mut lz = Mat::<f64>::zeros(n, 1);
        faer::sparse::linalg::matmul::sparse_dense_matmul(
            lz.as_mut(),
            faer::Accum::Replace,
            lap.stiffness.as_ref(),
            z.as_ref(),
            1.0,
            faer::Par::Seq,
        );
        let (mut err, mut scale) = (0.0f64, 0.0f64);
        for i in 0..n {
            let r = lz[(i, 0)] - sigma * lap.mass[i] * z[(i, 0)] - lap.mass[i].sqrt() * x[(i, j)];
            err = err.max(r.abs());
            scale = scale.max((lap.mass[i].sqrt() * x[(i, j)]).abs());
        }
        assert!(err <= 1e-10 * scale, "column {j}: residual {err:e}");
    }
    for b in [3usize, 4, 8, 16] {
        let mut y = x.as_ref().subcols(0, b).to_owned();
        let mut buf = MemBuffer::new(op.apply_scratch(b));
        op.apply_in_place(y.as_mut(), MemStack::new(&mut buf));
        for (j, r) in reference.iter().enumerate().take(b) {
            let mut worst = 0.0f64;
            let mut norm = 0.0f64;
            for i in 0..n {
                worst = worst.max((y[(i, j)] - r[(i, 0)]).abs());
                norm = norm.max(r[(i, 0)].abs());
            }
            assert!(worst <= 1e-13 * norm, "b = {b}, column {j}: {worst:e}");
        }
    }
}

/// A run long enough to lock converged pairs at its restarts still returns the dense solver's
/// eigenvalues, with every pair (locked or not) verified below the tolerance.
#[test]
fn locked_pairs_match_the_dense_solver() {
    let mesh = primitives::torus(1.0, 0.3, 50, 25); // 1250 vertices
    let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap();
    let k = 100;
    let mut solver = EigSolver::new(lanczos());
    let b = solver.solve(&lap, k).unwrap();
    let stats = solver.last_stats().unwrap().clone();
    assert!(stats.restarts > 0, "no restart: {stats:?}");
    assert!(stats.locked > 0, "nothing locked: {stats:?}");
    let d = eigs(&lap, k, &dense()).unwrap();
    check_basis(&b, 1e-10);
    for i in 1..k {
        let rel = (b.eigenvalues[i] - d.eigenvalues[i]).abs() / d.eigenvalues[i];
        assert!(
            rel < 1e-9,
            "λ_{i}: {} vs {}",
            b.eigenvalues[i],
            d.eigenvalues[i]
        );
    }
}
