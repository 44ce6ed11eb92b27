//! Properties of the HKS / WKS descriptors.

use faer::Mat;
use meshio::primitives;
use spectral::{
    Basis, EigOptions, HksOptions, WksOptions, basis, hks, hks_landmarks, wks, wks_landmarks,
};

fn torus_basis(scale: f64) -> Basis {
    let mesh = primitives::torus(1.0, 0.4, 40, 20)
        .map_positions(|p| [scale * p[0], scale * p[1], scale * p[2]])
        .unwrap();
    let b = basis(&mesh, 48, &EigOptions::default()).unwrap();
    // cut at a spectral gap so that no eigenspace is split (the torus has multiplicities 2 and 4,
    // and a split eigenspace is neither symmetric nor reproducible)
    let l = &b.eigenvalues;
    let k = (2..=40)
        .rev()
        .find(|&k| l[k] - l[k - 1] > 1e-6 * l[k])
        .unwrap();
    b.truncated(k)
}

fn mass_norms(d: &Mat<f64>, mass: &[f64]) -> Vec<f64> {
    (0..d.ncols())
        .map(|q| {
            (0..d.nrows())
                .map(|x| mass[x] * d[(x, q)].powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .collect()
}

fn all_finite(d: &Mat<f64>) -> bool {
    (0..d.ncols()).all(|q| (0..d.nrows()).all(|x| d[(x, q)].is_finite()))
}

#[test]
fn wks_has_expected_shape_and_unit_mass_norm_columns() {
    let b = torus_basis(1.0);
    let d = wks(&b, &WksOptions::default()).unwrap();
    assert_eq!((d.nrows(), d.ncols()), (b.n(), 100));
    assert!(all_finite(&d));
    for n in mass_norms(&d, &b.mass) {
        assert!((n - 1.0).abs() < 1e-12, "{n}");
    }
    let r = wks(&b, &WksOptions::reference_pipeline()).unwrap();
    assert_eq!(r.ncols(), 50);
    // every second energy of the full set
    for x in [0, 17, 500] {
        assert!((r[(x, 3)] - d[(x, 6)]).abs() < 1e-12);
    }
    // WKS is a sum of squares: nonnegative
    assert!((0..d.ncols()).all(|q| (0..d.nrows()).all(|x| d[(x, q)] >= 0.0)));
}

#[test]
fn hks_has_expected_shape_and_unit_mass_norm_columns() {
    let b = torus_basis(1.0);
    let d = hks(
        &b,
        &HksOptions {
            n_times: 16,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!((d.nrows(), d.ncols()), (b.n(), 16));
    assert!(all_finite(&d));
    for n in mass_norms(&d, &b.mass) {
        assert!((n - 1.0).abs() < 1e-12);
    }
}

#[test]
fn descriptors_are_scale_invariant_up_to_the_norm_factor() {
    // a mesh scaled by s: normalized descriptors are divided by s
    let s = 3.0;
    let (a, b) = (torus_basis(1.0), torus_basis(s));
    for (da, db) in [
        (
            wks(&a, &WksOptions::default()).unwrap(),
            wks(&b, &WksOptions::default()).unwrap(),
        ),
        (
            hks(&a, &HksOptions::default()).unwrap(),
            hks(&b, &HksOptions::default()).unwrap(),
        ),
    ] {
        let mut worst = 0.0f64;
        for q in 0..da.ncols() {
            for x in 0..da.nrows() {
                worst = worst.max((da[(x, q)] - s * db[(x, q)]).abs() / da[(x, q)].abs().max(1e-3));
            }
        }
        assert!(worst < 1e-6, "{worst}");
    }
}

#[test]
fn wks_is_invariant_under_the_torus_rotation_symmetry() {
    // vertices (i, j) and (i+1, j) are equivalent under the rotation symmetry of the torus:
    // the descriptors must agree even where eigenvectors are only defined up to rotation.
    let b = torus_basis(1.0);
    let d = wks(&b, &WksOptions::default()).unwrap();
    let nv = 20;
    for j in 0..nv {
        for q in 0..d.ncols() {
            let (x, y) = (j, nv * 7 + j);
            assert!(
                (d[(x, q)] - d[(y, q)]).abs() < 1e-6 * d[(x, q)].abs().max(1e-6),
                "{j} {q}"
            );
        }
    }
}

#[test]
fn landmark_descriptors_are_kernels_at_the_landmark() {
    let b = torus_basis(1.0);
    let opts = WksOptions {
        n_energies: 10,
        normalize: false,
        ..Default::default()
    };
    let lm = [3usize, 250];
    let d = wks_landmarks(&b, &lm, &opts).unwrap();
    assert_eq!((d.nrows(), d.ncols()), (b.n(), 20));
    assert!(all_finite(&d));
    // evaluated at the landmark itself, the kernel is the plain signature
    let plain = wks(&b, &opts).unwrap();
    for (j, &l) in lm.iter().enumerate() {
        for e in 0..10 {
            assert!(
                (d[(l, j * 10 + e)] - plain[(l, e)]).abs()
                    < 1e-12 * plain[(l, e)].abs().max(1e-300)
            );
        }
    }
    // normalized version: unit mass norm; the heat kernel version too
    let dn = wks_landmarks(
        &b,
        &lm,
        &WksOptions {
            n_energies: 10,
            ..Default::default()
        },
    )
    .unwrap();
    let hn = hks_landmarks(
        &b,
        &lm,
        &HksOptions {
            n_times: 5,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(hn.ncols(), 10);
    for n in mass_norms(&dn, &b.mass)
        .into_iter()
        .chain(mass_norms(&hn, &b.mass))
    {
        assert!((n - 1.0).abs() < 1e-12);
    }
    assert!(wks_landmarks(&b, &[b.n()], &opts).is_err());
}

#[test]
fn descriptors_need_nonzero_eigenvalues() {
    let b = torus_basis(1.0).truncated(1);
    assert!(wks(&b, &WksOptions::default()).is_err());
    assert!(hks(&b, &HksOptions::default()).is_err());
}

#[test]
fn wks_with_max_pairs_equals_wks_of_the_truncated_basis() {
    let b = torus_basis(1.0);
    let k = b.k() / 2;
    let k = (2..=k)
        .rev()
        .find(|&k| b.eigenvalues[k] - b.eigenvalues[k - 1] > 1e-6 * b.eigenvalues[k])
        .unwrap();
    let capped = WksOptions {
        n_energies: 12,
        max_pairs: Some(k),
        ..Default::default()
    };
    let d_cap = wks(&b, &capped).unwrap();
    let d_trunc = wks(
        &b.truncated(k),
        &WksOptions {
            max_pairs: None,
            ..capped.clone()
        },
    )
    .unwrap();
    let d_all = wks(
        &b,
        &WksOptions {
            max_pairs: None,
            ..capped.clone()
        },
    )
    .unwrap();
    let (mut diff, mut moved) = (0.0f64, 0.0f64);
    for j in 0..d_cap.ncols() {
        for i in 0..d_cap.nrows() {
            diff = diff.max((d_cap[(i, j)] - d_trunc[(i, j)]).abs());
            moved = moved.max((d_all[(i, j)] - d_trunc[(i, j)]).abs());
        }
    }
    assert_eq!(
        diff, 0.0,
        "the cap must reproduce the truncated basis exactly"
    );
    // and the cap matters: the full basis spans other energies
    assert!(moved > 1e-6, "max |all − truncated| = {moved:e}");
}
