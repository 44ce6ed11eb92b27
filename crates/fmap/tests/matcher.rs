//! Replicator dynamics and the game-theoretic matcher.

mod common;

use common::{blob, permuted_copy};
use faer::Mat;
use fmap::{
    MatcherOptions, PipelineOptions, PreparedShape, game_theoretic_matches, replicator_dynamics,
};

#[test]
fn replicator_stays_on_simplex_and_finds_the_consistent_group() {
    // 12 strategies: 0..5 are mutually consistent (payoff 1), the rest weakly related (0.2),
    // no self payoff
    let n = 12;
    let pay = Mat::<f64>::from_fn(n, n, |i, j| {
        if i == j {
            0.0
        } else if i < 5 && j < 5 {
            1.0
        } else {
            0.2
        }
    });
    let mut x = vec![0.0; n];
    for it in [1usize, 5, 50, 2000] {
        x = replicator_dynamics(pay.as_ref(), it).unwrap();
        let s: f64 = x.iter().sum();
        assert!((s - 1.0).abs() < 1e-12, "sum {s} after {it}");
        assert!(x.iter().all(|&v| v >= 0.0));
    }
    for (i, v) in x.iter().enumerate() {
        if i < 5 {
            assert!((v - 0.2).abs() < 1e-6, "x[{i}] = {v}");
        } else {
            assert!(*v < 1e-6, "x[{i}] = {v}");
        }
    }
}

#[test]
fn matcher_on_isometric_copy_returns_correct_one_to_one_matches() {
    let m = blob(3);
    let (copy, perm) = permuted_copy(&m, 13);
    let opts = PipelineOptions {
        n_eigen: 40,
        ..Default::default()
    };
    let (a, _, _) = PreparedShape::new(&m, &opts).unwrap();
    let (b, _, _) = PreparedShape::new(&copy, &opts).unwrap();
    let mo = MatcherOptions {
        n_samples: 60,
        target_matches: 30,
        ..Default::default()
    };
    let run = || {
        game_theoretic_matches(
            &a.mesh,
            &b.mesh,
            a.descriptors.as_ref(),
            b.descriptors.as_ref(),
            &mo,
        )
        .unwrap()
    };
    let matches = run();
    assert!(matches.len() >= 10, "{} matches", matches.len());
    assert_eq!(matches, run(), "deterministic");
    let mut seen_a = std::collections::HashSet::new();
    let mut seen_b = std::collections::HashSet::new();
    for &(s, t) in &matches {
        assert!(seen_a.insert(s) && seen_b.insert(t), "one-to-one");
    }
    // the samples are FPS on an isometric copy: the correct target of s is perm[s], and the
    // copy's samples are not the same vertices, so allow the sample spacing
    let fm = geodesics::FastMarching::new(&b.mesh);
    let spacing = (b.mesh.total_area() / 60.0).sqrt();
    let mut good = 0;
    for &(s, t) in &matches {
        let d = fm
            .distances(&[meshio::SurfacePoint::Vertex(perm[s as usize])], None)
            .unwrap();
        if d[t as usize] < 2.0 * spacing {
            good += 1;
        }
    }
    assert!(
        good * 10 >= matches.len() * 8,
        "{good} of {} matches correct",
        matches.len()
    );
}
