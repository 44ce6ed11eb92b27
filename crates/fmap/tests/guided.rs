//! Descriptor-guided ZoomOut (`ZoomOutOptions::descriptor_guide`,
//! `fmap::zoomout_with_descriptors`): a guided step is the nearest-neighbour search in the
//! joint space of the embedding and the scaled descriptors, computed here by brute force;
//! descriptors that encode the correspondence steer a start the embedding alone cannot
//! recover; a guide from beyond the last point map changes nothing, bit for bit; a guide
//! without descriptors, with descriptors of the wrong shape or a negative weight is a typed
//! error; the sub-sampled path follows the guide too.

mod common;

use common::{Lcg, encoding_descriptors, known_pair as pair, perturbed_truth};
use faer::Mat;
use fmap::{
    DescriptorGuide, ZoomOutOptions, fmap_from_point_map, nearest_neighbors_exhaustive, zoomout,
    zoomout_auto_with_descriptors, zoomout_sampled, zoomout_sampled_with_descriptors,
    zoomout_with_descriptors,
};

/// `[a | s·b]`.
fn joint(a: faer::MatRef<'_, f64>, b: faer::MatRef<'_, f64>, s: f64) -> Mat<f64> {
    let k = a.ncols();
    Mat::from_fn(a.nrows(), k + b.ncols(), |i, j| {
        if j < k { a[(i, j)] } else { s * b[(i, j - k)] }
    })
}

#[test]
fn a_guided_step_is_the_nearest_neighbour_in_the_joint_space() {
    let (s, t, perm) = pair();
    let fm = perturbed_truth(&s, &t, &perm, 10, 0.2);
    let (ds, dt) = (s.descriptors.as_ref(), t.descriptors.as_ref());
    let d = ds.ncols();
    let weight = 0.7;
    let opts = ZoomOutOptions {
        k_final: 15,
        step: 5,
        descriptor_guide: Some(DescriptorGuide { from: 10, weight }),
        ..Default::default()
    };
    let (c, map) =
        zoomout_with_descriptors(&fm, &s.basis, &t.basis, Some((ds, dt)), &opts).unwrap();
    // by hand (pyFM's rule: source rows Φ, target rows Ψ C), the scale weight·√(k_end / d)
    let scale = weight * (15.0 / d as f64).sqrt();
    let step = |c: &Mat<f64>, k: usize| {
        let phi = s.basis.vectors.as_ref().subcols(0, k);
        let psi_c = t.basis.vectors.as_ref().subcols(0, k) * c.as_ref();
        nearest_neighbors_exhaustive(
            joint(phi, ds, scale).as_ref(),
            joint(psi_c.as_ref(), dt, scale).as_ref(),
        )
        .unwrap()
    };
    let t1 = step(&fm.c, 10);
    let c1 = fmap_from_point_map(&t1, &s.basis, &t.basis, 15, 15).unwrap();
    let gap = (0..15)
        .flat_map(|i| (0..15).map(move |j| (i, j)))
        .map(|(i, j)| (c.c[(i, j)] - c1.c[(i, j)]).abs())
        .fold(0.0_f64, f64::max);
    assert!(gap < 1e-12, "{gap}");
    assert_eq!(map, step(&c1.c, 15));
    // and the guide changes the map: the unguided ZoomOut picks other vertices
    let plain = ZoomOutOptions {
        descriptor_guide: None,
        ..opts.clone()
    };
    let (_, unguided) = zoomout(&fm, &s.basis, &t.basis, &plain).unwrap();
    assert_ne!(map, unguided);
}

#[test]
fn descriptors_that_encode_the_correspondence_steer_a_bad_start() {
    let (s, t, perm) = pair();
    // a start too poor for the embedding alone
    let fm = perturbed_truth(&s, &t, &perm, 10, 0.8);
    // descriptors equal on corresponding vertices: random rows, carried to the copy by perm
    let (ds, dt) = encoding_descriptors(s.basis.n(), t.basis.n(), &perm, 6);
    let plain = ZoomOutOptions {
        k_final: 20,
        step: 5,
        ..Default::default()
    };
    let guided = ZoomOutOptions {
        descriptor_guide: Some(DescriptorGuide {
            from: 10,
            weight: 3.0,
        }),
        ..plain.clone()
    };
    let hits = |m: &[u32]| m.iter().zip(&perm).filter(|(a, b)| a == b).count();
    let (_, m_plain) = zoomout(&fm, &s.basis, &t.basis, &plain).unwrap();
    let descr = Some((ds.as_ref(), dt.as_ref()));
    let (_, m_guided) = zoomout_with_descriptors(&fm, &s.basis, &t.basis, descr, &guided).unwrap();
    assert_eq!(hits(&m_guided), perm.len());
    assert!(
        hits(&m_plain) < perm.len() * 9 / 10,
        "the start should defeat the embedding alone: {} of {}",
        hits(&m_plain),
        perm.len()
    );
}

#[test]
fn a_guide_from_beyond_the_last_point_map_changes_nothing() {
    let (s, t, perm) = pair();
    let fm = perturbed_truth(&s, &t, &perm, 10, 0.2);
    let descr = Some((s.descriptors.as_ref(), t.descriptors.as_ref()));
    let plain = ZoomOutOptions {
        k_final: 25,
        step: 5,
        ..Default::default()
    };
    // point maps at 10, 15, 20 and the final one at 25: a guide from 26 is never used
    let late = ZoomOutOptions {
        descriptor_guide: Some(DescriptorGuide {
            from: 26,
            weight: 1.0,
        }),
        ..plain.clone()
    };
    let (c0, m0) = zoomout(&fm, &s.basis, &t.basis, &plain).unwrap();
    let (c1, m1) = zoomout_with_descriptors(&fm, &s.basis, &t.basis, descr, &late).unwrap();
    assert_eq!(c0.c, c1.c);
    assert_eq!(m0, m1);
    // no guide: the descriptors are not read
    let (c2, m2) = zoomout_with_descriptors(&fm, &s.basis, &t.basis, descr, &plain).unwrap();
    assert_eq!(c0.c, c2.c);
    assert_eq!(m0, m2);
    // the final point map alone guided (by unrelated random descriptors, heavily): the same
    // functional map, another point map
    let mut rng = Lcg(5);
    let rs = Mat::from_fn(s.basis.n(), 4, |_, _| rng.uniform());
    let rt = Mat::from_fn(t.basis.n(), 4, |_, _| rng.uniform());
    let last = ZoomOutOptions {
        descriptor_guide: Some(DescriptorGuide {
            from: 25,
            weight: 3.0,
        }),
        ..plain.clone()
    };
    let random = Some((rs.as_ref(), rt.as_ref()));
    let (c3, m3) = zoomout_with_descriptors(&fm, &s.basis, &t.basis, random, &last).unwrap();
    assert_eq!(c0.c, c3.c);
    assert_ne!(m0, m3);
}

#[test]
fn a_guide_needs_descriptors_of_the_shapes_and_a_weight_of_at_least_zero() {
    let (s, t, perm) = pair();
    let fm = perturbed_truth(&s, &t, &perm, 10, 0.1);
    let guided = ZoomOutOptions {
        k_final: 15,
        step: 5,
        descriptor_guide: Some(DescriptorGuide {
            from: 10,
            weight: 1.0,
        }),
        ..Default::default()
    };
    let (ds, dt) = (s.descriptors.as_ref(), t.descriptors.as_ref());
    assert!(zoomout(&fm, &s.basis, &t.basis, &guided).is_err());
    let short = ds.subrows(0, 10);
    assert!(zoomout_with_descriptors(&fm, &s.basis, &t.basis, Some((short, dt)), &guided).is_err());
    let narrow = dt.subcols(0, 3);
    assert!(
        zoomout_with_descriptors(&fm, &s.basis, &t.basis, Some((ds, narrow)), &guided).is_err()
    );
    for weight in [-1.0, f64::NAN] {
        let bad = ZoomOutOptions {
            descriptor_guide: Some(DescriptorGuide { from: 10, weight }),
            ..guided.clone()
        };
        assert!(zoomout_with_descriptors(&fm, &s.basis, &t.basis, Some((ds, dt)), &bad).is_err());
    }
}

#[test]
fn the_sampled_path_follows_the_guide() {
    let (s, t, perm) = pair();
    // a start the sampled embedding alone gets partly wrong; descriptors equal on
    // corresponding vertices
    let fm = perturbed_truth(&s, &t, &perm, 10, 0.8);
    let (ds, dt) = encoding_descriptors(s.basis.n(), t.basis.n(), &perm, 6);
    let plain = ZoomOutOptions {
        k_final: 20,
        step: 5,
        sampled_above: 10,
        n_samples: 300,
        local_cells: 16,
        ..Default::default()
    };
    let guided = ZoomOutOptions {
        descriptor_guide: Some(DescriptorGuide {
            from: 10,
            weight: 3.0,
        }),
        ..plain.clone()
    };
    let src = (&s.mesh, &s.basis);
    let tgt = (&t.mesh, &t.basis);
    let descr = Some((ds.as_ref(), dt.as_ref()));
    let hits = |m: &[u32]| m.iter().zip(&perm).filter(|(a, b)| a == b).count();
    let (_, m_plain) = zoomout_sampled(&fm, src, tgt, &plain).unwrap();
    let (_, m_guided) = zoomout_auto_with_descriptors(&fm, src, tgt, descr, &guided).unwrap();
    assert_eq!(hits(&m_guided), perm.len());
    assert!(
        hits(&m_plain) < perm.len() * 9 / 10,
        "the start should defeat the embedding alone: {} of {}",
        hits(&m_plain),
        perm.len()
    );
    // a guide from beyond the final size: the unguided run, bit for bit; and the guide
    // without descriptors is refused
    let late = ZoomOutOptions {
        descriptor_guide: Some(DescriptorGuide {
            from: 21,
            weight: 3.0,
        }),
        ..plain.clone()
    };
    let (c0, m0) = zoomout_sampled(&fm, src, tgt, &plain).unwrap();
    let (c1, m1) = zoomout_sampled_with_descriptors(&fm, src, tgt, descr, &late).unwrap();
    assert_eq!(c0.c, c1.c);
    assert_eq!(m0, m1);
    assert!(zoomout_sampled(&fm, src, tgt, &guided).is_err());
}
