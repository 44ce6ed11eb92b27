//! Properties of the cotangent and robust Laplacians.

use faer::Mat;
use meshio::{TriMesh, primitives};
use spectral::{Laplacian, LaplacianKind, RobustOptions, diagnose};

fn dense(lap: &Laplacian) -> Mat<f64> {
    let l = lap.stiffness.as_ref();
    let n = l.nrows();
    let mut d = Mat::<f64>::zeros(n, n);
    for j in 0..n {
        for (&i, &v) in l.row_idx_of_col_raw(j).iter().zip(l.val_of_col(j)) {
            d[(i, j)] += v;
        }
    }
    d
}

fn max_abs(m: &Mat<f64>) -> f64 {
    let mut x = 0.0f64;
    for j in 0..m.ncols() {
        for i in 0..m.nrows() {
            x = x.max(m[(i, j)].abs());
        }
    }
    x
}

fn check_symmetric_null_constant(lap: &Laplacian) {
    let d = dense(lap);
    let n = d.nrows();
    for j in 0..n {
        for i in 0..n {
            assert_eq!(
                d[(i, j)].to_bits(),
                d[(j, i)].to_bits(),
                "asymmetric at {i},{j}"
            );
        }
    }
    let norm = lap.stiffness_norm_inf();
    for i in 0..n {
        let s: f64 = (0..n).map(|j| d[(i, j)]).sum();
        assert!(s.abs() <= 1e-12 * norm, "row {i} sums to {s}");
    }
}

fn min_eigenvalue(d: &Mat<f64>) -> (f64, f64) {
    let ev = d.self_adjoint_eigenvalues(faer::Side::Lower).unwrap();
    (ev[0], *ev.last().unwrap())
}

/// Deterministic jitter in [-a, a].
fn jitter(i: usize, a: f64) -> f64 {
    let x = ((i as f64 + 1.0) * 12.9898).sin() * 43758.5453;
    a * (2.0 * (x - x.floor()) - 1.0)
}

fn jittered_grid(nx: usize, amount: f64) -> TriMesh {
    let g = primitives::grid(nx, nx, 1.0);
    let h = 1.0 / nx as f64;
    let pos: Vec<[f64; 3]> = g
        .positions()
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let interior = p[0] > 1e-9 && p[0] < 1.0 - 1e-9 && p[1] > 1e-9 && p[1] < 1.0 - 1e-9;
            if interior {
                [
                    p[0] + jitter(2 * i, amount * h),
                    p[1] + jitter(2 * i + 1, amount * h),
                    0.0,
                ]
            } else {
                *p
            }
        })
        .collect();
    TriMesh::new(pos, g.faces().to_vec()).unwrap()
}

#[test]
fn stiffness_is_symmetric_and_annihilates_constants() {
    for mesh in [
        primitives::icosphere(2),
        primitives::torus(2.0, 0.7, 20, 11),
        jittered_grid(7, 0.3),
    ] {
        let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap();
        check_symmetric_null_constant(&lap);
        let (lo, hi) = min_eigenvalue(&dense(&lap));
        assert!(lo >= -1e-12 * hi, "L is not PSD: {lo}");
    }
}

#[test]
fn mass_sums_to_area() {
    let mesh = primitives::torus(2.0, 0.5, 24, 12);
    let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap();
    assert!((lap.total_mass() - mesh.total_area()).abs() <= 1e-12 * mesh.total_area());
    assert_eq!(lap.mass, mesh.vertex_areas());
}

#[test]
fn linear_precision_on_flat_patch() {
    for mesh in [primitives::grid(6, 5, 2.0), jittered_grid(9, 0.35)] {
        let lap = Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap();
        let d = dense(&lap);
        let topo = mesh.topology();
        let f: Vec<f64> = mesh
            .positions()
            .iter()
            .map(|p| 2.0 * p[0] - 3.0 * p[1] + 0.5)
            .collect();
        let mut checked = 0;
        for i in 0..mesh.n_vertices() {
            if topo.is_boundary_vertex(i) {
                continue;
            }
            let lf: f64 = (0..mesh.n_vertices()).map(|j| d[(i, j)] * f[j]).sum();
            assert!(lf.abs() < 1e-12, "interior row {i}: L f = {lf}");
            checked += 1;
        }
        assert!(checked > 10);
    }
}

#[test]
fn equilateral_triangle_has_single_cotangent_boundary_weights() {
    let s3 = 3f64.sqrt();
    let mesh = TriMesh::new(
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.5, s3 / 2.0, 0.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let d = dense(&Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap());
    let w = 0.5 / s3; // ½ cot 60°
    for (i, j) in [(0, 1), (1, 2), (0, 2)] {
        assert!((d[(i, j)] + w).abs() < 1e-15);
    }
    assert!((d[(0, 0)] - 2.0 * w).abs() < 1e-15);
}

/// Icosphere with one zero-area face glued in (a vertex at the midpoint of an edge, splitting
/// it) and one duplicated vertex position.
fn degenerate_sphere() -> TriMesh {
    let s = primitives::icosphere(2);
    let mut pos = s.positions().to_vec();
    let mut faces = s.faces().to_vec();
    // split face 0 = (a, b, c) at the midpoint m of edge (a, b), adding the sliver (a, m, b)
    // of zero area and the face pair (a, m, c), (m, b, c)
    let [a, b, c] = faces[0];
    let pa = pos[a as usize];
    let pb = pos[b as usize];
    pos.push([
        (pa[0] + pb[0]) / 2.0,
        (pa[1] + pb[1]) / 2.0,
        (pa[2] + pb[2]) / 2.0,
    ]);
    let m = (pos.len() - 1) as u32;
    faces[0] = [a, m, c];
    faces.push([m, b, c]);
    // The other face on edge (a, b) now needs m on its edge too: split it in two (b, a, d) ->
    // (b, m, d), (m, a, d); the midpoint is on the chord so these are flat, not degenerate.
    let other = faces
        .iter()
        .position(|t| (0..3).any(|k| t[k] == b && t[(k + 1) % 3] == a))
        .unwrap();
    let t = faces[other];
    let k = (0..3).find(|&k| t[k] == b && t[(k + 1) % 3] == a).unwrap();
    let d = t[(k + 2) % 3];
    faces[other] = [b, m, d];
    faces.push([m, a, d]);
    // a zero-area sliver (a, m, b) in addition (collinear corners) -> non-manifold edges too
    faces.push([a, m, b]);
    // duplicate vertex position: a copy of vertex 5 used by a new face with 5's neighbours
    let p5 = pos[5];
    pos.push(p5);
    let dup = (pos.len() - 1) as u32;
    let f5 = faces.iter().position(|t| t.contains(&5)).unwrap();
    let mut t = faces[f5];
    for v in t.iter_mut() {
        if *v == 5 {
            *v = dup;
        }
    }
    faces.push(t); // a face spanned by a copy of 5: duplicated geometry, zero-length edge to 5
    faces.push([5, dup, t.iter().copied().find(|&v| v != dup).unwrap()]);
    TriMesh::new(pos, faces).unwrap()
}

#[test]
fn degenerate_triangles_give_finite_laplacian() {
    let mesh = degenerate_sphere();
    let diag = diagnose(&mesh);
    assert!(diag.degenerate_faces >= 2, "{diag:?}");
    assert!(diag.needs_robust());
    for kind in [LaplacianKind::Cotangent, LaplacianKind::Robust] {
        let lap = Laplacian::new(&mesh, kind).unwrap();
        assert!(
            lap.stiffness.as_ref().val().iter().all(|v| v.is_finite()),
            "{kind:?}"
        );
        assert!(lap.mass.iter().all(|v| v.is_finite()));
        check_symmetric_null_constant(&lap);
    }
}

#[test]
fn clean_mesh_needs_no_robust_laplacian() {
    let d = diagnose(&primitives::icosphere(3));
    assert_eq!(d.degenerate_faces, 0);
    assert_eq!(d.non_manifold_edges, 0);
    assert!(!d.needs_robust(), "{d:?}");
}

/// A closed sphere with needle triangles: vertex 0 moved to within 1e-7 of a neighbour, and a
/// second vertex pushed onto the segment between two of its neighbours (obtuse, near-zero area).
fn needle_sphere() -> TriMesh {
    let s = primitives::icosphere(2);
    let mut pos = s.positions().to_vec();
    let nb = s.topology().neighbors(0)[0] as usize;
    let (p0, pn) = (pos[0], pos[nb]);
    pos[0] = [
        pn[0] + 1e-7 * (p0[0] - pn[0]),
        pn[1] + 1e-7 * (p0[1] - pn[1]),
        pn[2] + 1e-7 * (p0[2] - pn[2]),
    ];
    let v = 40usize;
    let ns = s.topology().neighbors(v);
    let (a, b) = (pos[ns[0] as usize], pos[ns[ns.len() / 2] as usize]);
    pos[v] = [
        (a[0] + b[0]) / 2.0,
        (a[1] + b[1]) / 2.0,
        (a[2] + b[2]) / 2.0,
    ];
    TriMesh::new(pos, s.faces().to_vec()).unwrap()
}

#[test]
fn robust_laplacian_on_needles_is_psd_with_nonnegative_weights() {
    let mesh = needle_sphere();
    let plain = dense(&Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap());
    let n = mesh.n_vertices();
    let plain_negative = (0..n)
        .flat_map(|j| (0..j).map(move |i| (i, j)))
        .filter(|&(i, j)| plain[(i, j)] > 0.0)
        .count();
    assert!(
        plain_negative > 0,
        "the test mesh should break the plain formula"
    );
    let (lap, report) = Laplacian::robust(&mesh, &RobustOptions::default()).unwrap();
    assert!(report.flips > 0, "{report:?}");
    assert!(!report.hit_flip_limit);
    check_symmetric_null_constant(&lap);
    let d = dense(&lap);
    let scale = max_abs(&d);
    for j in 0..n {
        for i in 0..n {
            if i != j {
                assert!(
                    d[(i, j)] <= 1e-12 * scale,
                    "positive off-diagonal {} at {i},{j}",
                    d[(i, j)]
                );
            }
        }
    }
    let (lo, hi) = min_eigenvalue(&d);
    assert!(lo >= -1e-12 * hi, "robust L not PSD: {lo}");
    assert!((lap.total_mass() - mesh.total_area()).abs() < 1e-4 * mesh.total_area());
    assert!(lap.mass.iter().all(|&m| m > 0.0));
}

#[test]
fn robust_equals_cotangent_on_a_delaunay_mesh() {
    let mesh = primitives::icosphere(2);
    let c = dense(&Laplacian::new(&mesh, LaplacianKind::Cotangent).unwrap());
    let (lap, report) = Laplacian::robust(&mesh, &RobustOptions::default()).unwrap();
    assert_eq!(report.flips, 0);
    let r = dense(&lap);
    let mut diff = c.clone();
    for j in 0..c.ncols() {
        for i in 0..c.nrows() {
            diff[(i, j)] -= r[(i, j)];
        }
    }
    // only the mollification δ (1e-6 of the mean edge length) separates them
    assert!(max_abs(&diff) <= 1e-5 * max_abs(&c), "{}", max_abs(&diff));
    let mc = mesh.vertex_areas();
    for (a, b) in mc.iter().zip(&lap.mass) {
        assert!((a - b).abs() <= 1e-5 * a);
    }
}

#[test]
fn robust_handles_nonmanifold_edges_and_boundaries() {
    // a "book": three triangles on one edge, plus an obtuse boundary triangle
    let pos = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.5, 1.0, 0.0],
        [0.5, -0.7, 0.3],
        [0.5, 0.1, 1.0],
        [0.5, 3.0, 0.05],
    ];
    let faces = vec![[0, 1, 2], [1, 0, 3], [0, 1, 4], [2, 1, 5]];
    let mesh = TriMesh::new(pos, faces).unwrap();
    let diag = diagnose(&mesh);
    assert_eq!(diag.non_manifold_edges, 1);
    assert!(diag.needs_robust());
    let (lap, report) = Laplacian::robust(&mesh, &RobustOptions::default()).unwrap();
    assert_eq!(report.non_manifold_edges, 1);
    check_symmetric_null_constant(&lap);
    let d = dense(&lap);
    for j in 0..6 {
        for i in 0..6 {
            if i != j {
                assert!(
                    d[(i, j)] <= 1e-12,
                    "positive off-diagonal at {i},{j}: {}",
                    d[(i, j)]
                );
            }
        }
    }
    assert!((lap.total_mass() - mesh.total_area()).abs() < 1e-5 * mesh.total_area());
}
