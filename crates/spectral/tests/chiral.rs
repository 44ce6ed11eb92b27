//! Chiral descriptors change sign under mirroring and are unchanged by rigid motions; the
//! biharmonic embedding gives a distance that depends on the geometry only.

use faer::Mat;
use meshio::TriMesh;
use spectral::{EigOptions, WksOptions, basis, biharmonic_embedding, chiral_descriptors, wks};

/// An asymmetric blob (no reflective symmetry): the chiral descriptors are not all zero.
fn blob() -> TriMesh {
    meshio::primitives::icosphere(3)
        .map_positions(|p| {
            let d2 = (p[0] - 0.6).powi(2) + (p[1] - 0.5).powi(2) + (p[2] - 0.62).powi(2);
            let e2 = (p[0] + 0.5).powi(2) + (p[1] - 0.2).powi(2) + (p[2] + 0.7).powi(2);
            let s = 1.0 + 0.35 * (-d2 / 0.15).exp() + 0.25 * (-e2 / 0.1).exp();
            [1.0 * p[0] * s, 1.45 * p[1] * s, 0.8 * p[2] * s]
        })
        .unwrap()
}

/// The mirror image (x → −x) with the faces reversed, so that normals stay outward.
fn mirrored(m: &TriMesh) -> TriMesh {
    let pos = m.positions().iter().map(|p| [-p[0], p[1], p[2]]).collect();
    let faces = m.faces().iter().map(|f| [f[0], f[2], f[1]]).collect();
    TriMesh::new(pos, faces).unwrap()
}

fn chiral_of(m: &TriMesh) -> Mat<f64> {
    let b = basis(m, 40, &EigOptions::default()).unwrap();
    let d = wks(&b, &WksOptions::reference_pipeline()).unwrap();
    chiral_descriptors(m, d.as_ref(), &[(0, 5), (10, 15), (20, 30)]).unwrap()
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

#[test]
fn chiral_descriptors_change_sign_under_mirroring() {
    let m = blob();
    let a = chiral_of(&m);
    let b = chiral_of(&mirrored(&m));
    assert!(max_abs(&a) > 0.5, "the blob is chiral");
    let mut worst = 0.0f64;
    for j in 0..a.ncols() {
        for i in 0..a.nrows() {
            worst = worst.max((a[(i, j)] + b[(i, j)]).abs());
        }
    }
    assert!(worst < 1e-6 * max_abs(&a), "χ(mirror) ≠ −χ: {worst}");
}

#[test]
fn chiral_descriptors_are_invariant_to_rigid_motion_and_scale() {
    let m = blob();
    let (c, s) = (0.7f64.cos(), 0.7f64.sin());
    let moved = m
        .map_positions(|p| {
            [
                3.0 * (c * p[0] - s * p[2]) + 1.0,
                3.0 * p[1] - 2.0,
                3.0 * (s * p[0] + c * p[2]),
            ]
        })
        .unwrap();
    // unit-area copies: the descriptors are then identical
    let (a, _) = m.normalized().unwrap();
    let (b, _) = moved.normalized().unwrap();
    let (ca, cb) = (chiral_of(&a), chiral_of(&b));
    let mut worst = 0.0f64;
    for j in 0..ca.ncols() {
        for i in 0..ca.nrows() {
            worst = worst.max((ca[(i, j)] - cb[(i, j)]).abs());
        }
    }
    assert!(worst < 1e-6 * max_abs(&ca), "{worst}");
}

#[test]
fn chiral_columns_have_unit_mass_norm_and_bad_pairs_are_refused() {
    let m = blob();
    let c = chiral_of(&m);
    let mass = m.vertex_areas();
    for j in 0..c.ncols() {
        let n2: f64 = (0..c.nrows()).map(|i| mass[i] * c[(i, j)].powi(2)).sum();
        assert!((n2 - 1.0).abs() < 1e-12, "{n2}");
    }
    let d = Mat::<f64>::zeros(m.n_vertices(), 4);
    assert!(chiral_descriptors(&m, d.as_ref(), &[(0, 4)]).is_err());
    let short = Mat::<f64>::zeros(3, 4);
    assert!(chiral_descriptors(&m, short.as_ref(), &[(0, 1)]).is_err());
}

#[test]
fn biharmonic_distance_on_the_sphere_depends_on_the_angle_only() {
    let m = meshio::primitives::icosphere(3);
    let b = basis(&m, 60, &EigOptions::default()).unwrap();
    let e = biharmonic_embedding(&b, 60, 1e-8).unwrap();
    assert_eq!(e.ncols(), 59, "the constant eigenfunction is left out");
    let p = m.positions();
    let d = |i: usize, j: usize| -> f64 {
        (0..e.ncols())
            .map(|c| (e[(i, c)] - e[(j, c)]).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    // pairs at (nearly) the same angle from vertex 0 have (nearly) the same distance, and the
    // distance grows with the angle
    let mut by_angle: Vec<(f64, f64)> = (1..m.n_vertices())
        .map(|j| {
            (
                meshio::vec3::dot(p[0], p[j]).clamp(-1.0, 1.0).acos(),
                d(0, j),
            )
        })
        .collect();
    by_angle.sort_by(|a, b| a.0.total_cmp(&b.0));
    let far = by_angle.last().unwrap().1;
    for w in by_angle.windows(2) {
        if w[1].0 - w[0].0 < 1e-6 {
            assert!((w[1].1 - w[0].1).abs() < 0.02 * far, "{w:?}");
        } else if w[1].0 - w[0].0 > 0.05 {
            assert!(w[1].1 > w[0].1 - 0.02 * far, "not monotone: {w:?}");
        }
    }
    assert!(biharmonic_embedding(&b, 1, 1e-8).is_err());
}
