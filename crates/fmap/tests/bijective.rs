//! The bijective ZoomOut (`ZoomOutOptions::bijective_from`) and the inverse point map
//! (`fmap::inverse_point_map`): the inverse map inverts a known correspondence under both
//! rules, a bijective step is exactly the mean of the forward and the inverse fits, a
//! threshold no iteration reaches changes nothing (bit for bit), and the sub-sampled variant
//! recovers a known map as the plain one does.

mod common;

use common::{known_pair as pair, perturbed_truth};
use faer::Mat;
use fmap::{
    FunctionalMap, P2pRule, ZoomOutOptions, fmap_from_point_map, inverse_point_map,
    nearest_neighbors_exhaustive, point_map, zoomout, zoomout_sampled,
};

#[test]
fn the_inverse_point_map_inverts_a_known_correspondence_under_both_rules() {
    let (s, t, perm) = pair();
    let fm = perturbed_truth(&s, &t, &perm, 20, 0.0);
    for rule in [P2pRule::PyFm, P2pRule::Transport] {
        let fwd = point_map(&fm, &s.basis, &t.basis, rule).unwrap();
        let inv = inverse_point_map(&fm, &s.basis, &t.basis, rule).unwrap();
        assert_eq!(fwd, perm, "{rule:?}");
        assert_eq!(inv.len(), t.mesh.n_vertices());
        for (i, &j) in perm.iter().enumerate() {
            assert_eq!(inv[j as usize] as usize, i, "{rule:?}");
        }
    }
    // a map larger than the bases is a typed error
    let big = FunctionalMap::new(Mat::zeros(41, 41));
    assert!(inverse_point_map(&big, &s.basis, &t.basis, P2pRule::PyFm).is_err());
}

#[test]
fn the_inverse_point_map_is_the_nearest_neighbour_of_each_rule() {
    // a rectangular, far-from-orthogonal map (15 × 20): the two rules are different searches
    let (s, t, perm) = pair();
    let full = perturbed_truth(&s, &t, &perm, 20, 0.3);
    let fm = FunctionalMap::new(full.c.as_ref().subrows(0, 15).to_owned());
    let phi = s.basis.vectors.as_ref().subcols(0, 20);
    let psi = t.basis.vectors.as_ref().subcols(0, 15);
    let pulled = psi * fm.c.as_ref(); // Ψ C: target deltas pulled back (n_t × 20)
    let pushed = phi * fm.c.as_ref().transpose(); // Φ Cᵀ: source deltas pushed (n_s × 15)
    let pyfm = inverse_point_map(&fm, &s.basis, &t.basis, P2pRule::PyFm).unwrap();
    let transport = inverse_point_map(&fm, &s.basis, &t.basis, P2pRule::Transport).unwrap();
    assert_eq!(
        pyfm,
        nearest_neighbors_exhaustive(pulled.as_ref(), phi).unwrap()
    );
    assert_eq!(
        transport,
        nearest_neighbors_exhaustive(psi, pushed.as_ref()).unwrap()
    );
    assert_ne!(pyfm, transport);
}

#[test]
fn a_bijective_step_is_the_mean_of_the_forward_and_the_inverse_fit() {
    let (s, t, perm) = pair();
    let fm = perturbed_truth(&s, &t, &perm, 10, 0.1);
    let (k0, k1) = (10, 15);
    let opts = ZoomOutOptions {
        k_final: k1,
        step: 5,
        bijective_from: Some(k0),
        ..Default::default()
    };
    let (c, map) = zoomout(&fm, &s.basis, &t.basis, &opts).unwrap();
    // by hand: C_fwd = Ψ[T]ᵀ M_s Φ, C_inv = Ψᵀ M_t Φ[T⁻¹]
    let fwd = point_map(&fm, &s.basis, &t.basis, P2pRule::PyFm).unwrap();
    let inv = inverse_point_map(&fm, &s.basis, &t.basis, P2pRule::PyFm).unwrap();
    let c_fwd = fmap_from_point_map(&fwd, &s.basis, &t.basis, k1, k1)
        .unwrap()
        .c;
    let mut c_inv = Mat::<f64>::zeros(k1, k1);
    for (j, &i) in inv.iter().enumerate() {
        let m = t.basis.mass[j];
        for a in 0..k1 {
            for b in 0..k1 {
                c_inv[(a, b)] += t.basis.vectors[(j, a)] * m * s.basis.vectors[(i as usize, b)];
            }
        }
    }
    let mut worst = 0.0f64;
    for a in 0..k1 {
        for b in 0..k1 {
            let want = 0.5 * (c_fwd[(a, b)] + c_inv[(a, b)]);
            worst = worst.max((c.c[(a, b)] - want).abs());
        }
    }
    assert!(worst < 1e-12, "largest deviation {worst:e}");
    // the two fits differ at this start (the step did something the forward fit alone does not)
    let gap = (0..k1)
        .flat_map(|a| (0..k1).map(move |b| (a, b)))
        .map(|(a, b)| (c_fwd[(a, b)] - c_inv[(a, b)]).abs())
        .fold(0.0, f64::max);
    assert!(gap > 1e-3, "{gap:e}");
    // the returned point map is the forward map of the returned functional map
    assert_eq!(
        map,
        point_map(&c, &s.basis, &t.basis, P2pRule::PyFm).unwrap()
    );
}

#[test]
fn a_threshold_no_iteration_reaches_changes_nothing() {
    let (s, t, perm) = pair();
    let fm = perturbed_truth(&s, &t, &perm, 10, 0.1);
    let plain = ZoomOutOptions {
        k_final: 25,
        step: 5,
        ..Default::default()
    };
    // iterations start at 10, 15 and 20: a threshold above 20 is never reached
    let late = ZoomOutOptions {
        bijective_from: Some(21),
        ..plain.clone()
    };
    let (c0, m0) = zoomout(&fm, &s.basis, &t.basis, &plain).unwrap();
    let (c1, m1) = zoomout(&fm, &s.basis, &t.basis, &late).unwrap();
    assert_eq!(c0.c, c1.c);
    assert_eq!(m0, m1);
    // the last iteration bijective: a different map
    let last = ZoomOutOptions {
        bijective_from: Some(20),
        ..plain.clone()
    };
    let (c2, _) = zoomout(&fm, &s.basis, &t.basis, &last).unwrap();
    assert_ne!(c0.c, c2.c);
}

#[test]
fn the_sampled_bijective_zoomout_recovers_a_known_map() {
    let (s, t, perm) = pair();
    let fm = perturbed_truth(&s, &t, &perm, 10, 0.05);
    let plain = ZoomOutOptions {
        k_final: 30,
        step: 5,
        n_samples: 300,
        local_cells: 16,
        ..Default::default()
    };
    let bij = ZoomOutOptions {
        bijective_from: Some(15),
        ..plain.clone()
    };
    let src = (&s.mesh, &s.basis);
    let tgt = (&t.mesh, &t.basis);
    let (c_plain, m_plain) = zoomout_sampled(&fm, src, tgt, &plain).unwrap();
    let (c_bij, m_bij) = zoomout_sampled(&fm, src, tgt, &bij).unwrap();
    assert_ne!(c_plain.c, c_bij.c);
    assert_eq!(c_bij.k_source(), 30);
    let hits = |m: &[u32]| m.iter().zip(&perm).filter(|(a, b)| a == b).count();
    let n = perm.len() as f64;
    assert!(hits(&m_plain) as f64 > 0.99 * n, "{}", hits(&m_plain));
    assert!(hits(&m_bij) as f64 > 0.99 * n, "{}", hits(&m_bij));
    // a threshold above the last step's start (25) but below the final size: the bijective
    // loop runs and no step is bijective, so it is the plain run bit for bit
    let never = ZoomOutOptions {
        bijective_from: Some(26),
        ..plain.clone()
    };
    let (c_never, m_never) = zoomout_sampled(&fm, src, tgt, &never).unwrap();
    assert_eq!(c_never.c, c_plain.c);
    assert_eq!(m_never, m_plain);
}
