//! FISTA: known optima of convex problems, the monotone safeguard on non-convex ones, restart,
//! logging and determinism.

mod common;

use std::sync::Arc;

use common::*;
use optim::*;

/// F(x) = Σ ½ q_i (x_i − c_i)², reporting its two halves as terms.
struct Quad {
    q: Vec<f64>,
    c: Vec<f64>,
    last: (f64, f64),
}

impl Objective for Quad {
    fn eval(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let h = x.len() / 2;
        let (mut a, mut b) = (0.0, 0.0);
        for i in 0..x.len() {
            let d = x[i] - self.c[i];
            g[i] = self.q[i] * d;
            let e = 0.5 * self.q[i] * d * d;
            if i < h { a += e } else { b += e }
        }
        self.last = (a, b);
        a + b
    }
    fn terms(&self) -> Vec<(&'static str, f64)> {
        vec![("first", self.last.0), ("second", self.last.1)]
    }
}

/// A non-convex objective: Σ sin(3 x_i) c_i − ½ ‖x‖² · 0.1.
struct Wavy {
    c: Vec<f64>,
}

impl Objective for Wavy {
    fn eval(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        let mut f = 0.0;
        for i in 0..x.len() {
            f += self.c[i] * (3.0 * x[i]).sin() - 0.05 * x[i] * x[i];
            g[i] = 3.0 * self.c[i] * (3.0 * x[i]).cos() - 0.1 * x[i];
        }
        f
    }
}

fn tight() -> FistaOptions {
    FistaOptions {
        max_iter: 20_000,
        tol_f: 0.0,
        tol_g: 1e-11,
        ..FistaOptions::default()
    }
}

/// Closed form of min Σ ½ q (x − c)² on {x ≥ 0, Σ w x = 1}: x = max(0, c − τ w / q), τ by
/// bisection on the decreasing Σ w x(τ).
fn simplex_quadratic_optimum(q: &[f64], c: &[f64], w: &[f64]) -> Vec<f64> {
    let x = |tau: f64| -> Vec<f64> {
        (0..q.len())
            .map(|i| (c[i] - tau * w[i] / q[i]).max(0.0))
            .collect()
    };
    let g = |tau: f64| dot(&x(tau), w) - 1.0;
    let (mut lo, mut hi) = (-1e6, 1e6);
    for _ in 0..300 {
        let mid = 0.5 * (lo + hi);
        if g(mid) > 0.0 { lo = mid } else { hi = mid }
    }
    x(0.5 * (lo + hi))
}

#[test]
fn convex_quadratic_over_simplex_reaches_closed_form_optimum() {
    let mut rng = Rng(21);
    let k = 40;
    let q: Vec<f64> = (0..k).map(|_| rng.range(1.0, 100.0)).collect();
    let c: Vec<f64> = (0..k).map(|_| rng.range(-0.5, 1.0)).collect();
    let w: Vec<f64> = (0..k).map(|_| rng.range(0.2, 1.0)).collect();
    let p = Arc::new(SparsePattern::dense(k, 1).unwrap());
    let mut proj = MultiSimplexProjection::new(p, w.clone()).unwrap();
    let mut obj = Quad {
        q: q.clone(),
        c: c.clone(),
        last: (0.0, 0.0),
    };
    let res = fista(&mut obj, &mut proj, &vec![1.0; k], &tight(), None).unwrap();
    let xs = simplex_quadratic_optimum(&q, &c, &w);
    assert!(
        max_abs_diff(&res.x, &xs) < 1e-8,
        "{}",
        max_abs_diff(&res.x, &xs)
    );
    assert!(res.energy <= res.initial_energy);
    assert_eq!(res.stop, StopReason::GradientTolerance);
}

#[test]
fn convex_quadratic_over_transport_polytope_is_a_fixed_point() {
    let mut rng = Rng(8);
    let pat = random_pattern(&mut rng, 15, 12, 0.35);
    let (s_n, s_m, u0) = feasible_areas(&mut rng, &pat);
    let nnz = pat.nnz();
    let q: Vec<f64> = (0..nnz).map(|_| rng.range(1.0, 30.0)).collect();
    let c = random_values(&mut rng, nnz, 2.0 * max_abs(&u0));
    let p = Arc::new(pat.clone());
    let mut proj =
        TransportProjection::new(p, s_n.clone(), s_m.clone(), TransportOptions::default()).unwrap();
    let mut obj = Quad {
        q: q.clone(),
        c: c.clone(),
        last: (0.0, 0.0),
    };
    let res = fista(&mut obj, &mut proj, &u0, &tight(), None).unwrap();
    // Optimality: x = P(x − ∇F(x)/L) for the fixed step 1/L = 1/max q.
    let mut g = vec![0.0; nnz];
    obj.eval(&res.x, &mut g);
    let lmax = q.iter().cloned().fold(0.0, f64::max);
    let z: Vec<f64> = res.x.iter().zip(&g).map(|(x, g)| x - g / lmax).collect();
    let mut px = vec![0.0; nnz];
    project_transport_polytope(&pat, &s_n, &s_m, &z, &mut px, &TransportOptions::default())
        .unwrap();
    let fp = max_abs_diff(&px, &res.x);
    assert_eq!(res.stop, StopReason::GradientTolerance);
    assert!(res.iterations < 1000, "{} iterations", res.iterations);
    assert!(fp < 1e-8 * max_abs(&res.x), "fixed-point residual {fp}");
    assert!(transport_polytope_violation(&pat, &s_n, &s_m, &res.x) <= 1e-9);
    // The same energy with the default (looser) options, and far fewer iterations.
    let mut proj2 =
        TransportProjection::new(Arc::new(pat.clone()), s_n, s_m, TransportOptions::default())
            .unwrap();
    let quick = fista(&mut obj, &mut proj2, &u0, &FistaOptions::default(), None).unwrap();
    assert!((quick.energy - res.energy).abs() <= 1e-6 * res.energy.abs().max(1.0));
}

#[test]
fn non_convex_objective_never_ends_above_start() {
    for seed in 0..10 {
        let mut rng = Rng(100 + seed);
        let pat = random_pattern(&mut rng, 12, 6, 0.5);
        let w: Vec<f64> = (0..12).map(|_| rng.range(0.1, 1.0)).collect();
        let nnz = pat.nnz();
        let mut proj = MultiSimplexProjection::new(Arc::new(pat), w).unwrap();
        let mut obj = Wavy {
            c: (0..nnz).map(|_| rng.range(-1.0, 1.0)).collect(),
        };
        let x0: Vec<f64> = (0..nnz).map(|_| rng.range(0.0, 2.0)).collect();
        let opts = FistaOptions {
            lipschitz_shrink: 0.5,
            max_iter: 300,
            ..FistaOptions::default()
        };
        let res = fista(&mut obj, &mut proj, &x0, &opts, None).unwrap();
        assert!(res.energy <= res.initial_energy);
        let min_logged = res
            .log
            .iter()
            .map(|l| l.energy)
            .fold(f64::INFINITY, f64::min);
        assert_eq!(res.energy, min_logged);
        assert_eq!(res.log[res.best_iter].energy, res.energy);
        assert!(proj.violation(&res.x) <= 1e-12);
        let mut g = vec![0.0; nnz];
        assert_eq!(obj.eval(&res.x, &mut g), res.energy);
    }
}

#[test]
fn restart_triggers_on_ill_conditioned_problem_and_never_without_it() {
    let mut rng = Rng(4);
    let k = 30;
    let q: Vec<f64> = (0..k)
        .map(|i| 1.0 + 1000.0 * (i as f64 / k as f64).powi(3))
        .collect();
    let c: Vec<f64> = (0..k).map(|_| rng.range(0.0, 0.2)).collect();
    let p = Arc::new(SparsePattern::dense(k, 1).unwrap());
    let run = |restart| {
        let mut proj = MultiSimplexProjection::new(p.clone(), vec![1.0; k]).unwrap();
        let mut obj = Quad {
            q: q.clone(),
            c: c.clone(),
            last: (0.0, 0.0),
        };
        let opts = FistaOptions {
            restart,
            max_iter: 3000,
            ..tight()
        };
        fista(&mut obj, &mut proj, &vec![1.0 / k as f64; k], &opts, None).unwrap()
    };
    let with = run(RestartScheme::Both);
    let without = run(RestartScheme::Never);
    assert!(with.log.iter().any(|l| l.restarted));
    assert!(!without.log.iter().any(|l| l.restarted));
    let func = run(RestartScheme::Function);
    let grad = run(RestartScheme::Gradient);
    assert!(func.log.iter().any(|l| l.restarted) && grad.log.iter().any(|l| l.restarted));
    // All reach the same optimum.
    for r in [&without, &func, &grad] {
        assert!(max_abs_diff(&r.x, &with.x) < 1e-7);
    }
}

#[test]
fn fista_is_deterministic_and_logs_every_iteration() {
    let mut rng = Rng(77);
    let pat = random_pattern(&mut rng, 10, 10, 0.4);
    let (s_n, s_m, u0) = feasible_areas(&mut rng, &pat);
    let nnz = pat.nnz();
    let q: Vec<f64> = (0..nnz).map(|_| rng.range(1.0, 10.0)).collect();
    let c = random_values(&mut rng, nnz, max_abs(&u0));
    let run = || {
        let mut proj = TransportProjection::new(
            Arc::new(pat.clone()),
            s_n.clone(),
            s_m.clone(),
            TransportOptions::default(),
        )
        .unwrap();
        let mut obj = Quad {
            q: q.clone(),
            c: c.clone(),
            last: (0.0, 0.0),
        };
        let mut seen = Vec::new();
        let mut cb = |l: &IterLog| seen.push((l.iter, l.energy));
        let res = fista(
            &mut obj,
            &mut proj,
            &u0,
            &FistaOptions::default(),
            Some(&mut cb),
        )
        .unwrap();
        (res, seen)
    };
    let (a, seen_a) = run();
    let (b, _) = run();
    assert_eq!(a.x, b.x);
    assert_eq!(a.iterations, b.iterations);
    let ea: Vec<f64> = a.log.iter().map(|l| l.energy).collect();
    let eb: Vec<f64> = b.log.iter().map(|l| l.energy).collect();
    assert_eq!(ea, eb);
    // One callback per log line, iteration 0 first; terms are those of the logged iterate.
    assert_eq!(seen_a.len(), a.log.len());
    assert_eq!(seen_a[0].0, 0);
    for l in &a.log {
        let s: f64 = l.terms.iter().map(|t| t.1).sum();
        assert!((s - l.energy).abs() <= 1e-12 * l.energy.abs().max(1.0));
        assert!(l.violation <= 1e-9);
    }
    // The result round-trips through JSON.
    let json = serde_json::to_string(&a).unwrap();
    let back: FistaResult = serde_json::from_str(&json).unwrap();
    // (serde_json's default float parser may be off by one ulp.)
    assert!(max_abs_diff(&back.x, &a.x) <= 1e-15 * max_abs(&a.x));
    assert_eq!(back.log.len(), a.log.len());
}

#[test]
fn invalid_options_and_projection_errors_are_typed() {
    let p = Arc::new(SparsePattern::dense(3, 1).unwrap());
    let mut proj = MultiSimplexProjection::new(p, vec![1.0; 3]).unwrap();
    let mut obj = Quad {
        q: vec![1.0; 3],
        c: vec![0.0; 3],
        last: (0.0, 0.0),
    };
    let bad = FistaOptions {
        backtrack_factor: 1.0,
        ..FistaOptions::default()
    };
    assert!(matches!(
        fista(&mut obj, &mut proj, &[0.0; 3], &bad, None),
        Err(OptimError::InvalidOptions {
            name: "backtrack_factor",
            ..
        })
    ));
    assert!(matches!(
        fista(
            &mut obj,
            &mut proj,
            &[0.0; 2],
            &FistaOptions::default(),
            None
        ),
        Err(OptimError::Projection(ProjectionError::Pattern(
            PatternError::LengthMismatch { .. }
        )))
    ));
}

/// F(x) = ½ xᵀ A x − bᵀ x with a dense, coupled, indefinite-free A = BᵀB + I, counting
/// evaluations; `quadratic` says whether it declares itself quadratic.
struct Coupled {
    a: Vec<Vec<f64>>,
    b: Vec<f64>,
    quadratic: bool,
    evals: usize,
}

impl Objective for Coupled {
    fn eval(&mut self, x: &[f64], g: &mut [f64]) -> f64 {
        self.evals += 1;
        let mut f = 0.0;
        for i in 0..x.len() {
            let ax: f64 = self.a[i].iter().zip(x).map(|(a, x)| a * x).sum();
            g[i] = ax - self.b[i];
            f += 0.5 * x[i] * ax - self.b[i] * x[i];
        }
        f
    }
    fn is_quadratic(&self) -> bool {
        self.quadratic
    }
}

#[test]
fn quadratic_shortcut_follows_the_same_iterates_with_fewer_evaluations() {
    let mut rng = Rng(77);
    let k = 30;
    let bm: Vec<Vec<f64>> = (0..k)
        .map(|_| (0..k).map(|_| rng.range(-1.0, 1.0)).collect())
        .collect();
    let a: Vec<Vec<f64>> = (0..k)
        .map(|i| {
            (0..k)
                .map(|j| (0..k).map(|r| bm[r][i] * bm[r][j]).sum::<f64>() + f64::from(i == j))
                .collect()
        })
        .collect();
    let b: Vec<f64> = (0..k).map(|_| rng.range(-3.0, 3.0)).collect();
    let w: Vec<f64> = (0..k).map(|_| rng.range(0.2, 1.0)).collect();
    let opts = FistaOptions {
        max_iter: 200,
        tol_f: 0.0,
        tol_g: 0.0,
        ..FistaOptions::default()
    };
    let mut runs = Vec::new();
    for quadratic in [false, true] {
        let p = Arc::new(SparsePattern::dense(k, 1).unwrap());
        let mut proj = MultiSimplexProjection::new(p, w.clone()).unwrap();
        let mut obj = Coupled {
            a: a.clone(),
            b: b.clone(),
            quadratic,
            evals: 0,
        };
        let res = fista(&mut obj, &mut proj, &vec![1.0; k], &opts, None).unwrap();
        runs.push((res, obj.evals));
    }
    let ((full, n_full), (short, n_short)) = (&runs[0], &runs[1]);
    // the same iterates up to rounding, at every logged iteration
    assert_eq!(full.log.len(), short.log.len());
    for (u, v) in full.log.iter().zip(&short.log) {
        assert!(
            (u.energy - v.energy).abs() <= 1e-10 * u.energy.abs().max(1.0),
            "iteration {}: {} vs {}",
            u.iter,
            u.energy,
            v.energy
        );
    }
    assert!(max_abs_diff(&full.x, &short.x) < 1e-9);
    // one evaluation saved at every iteration that used momentum (here about a third of them;
    // the rest follow a restart)
    assert!(*n_short + 50 < *n_full, "{n_short} evaluations vs {n_full}");
}

/// Delegates to a projection but reports the index of each call as its violation, so a log
/// shows which call's [`ProjectionInfo`] it kept.
struct Numbered<P> {
    inner: P,
    calls: usize,
}

impl<P: Projection> Projection for Numbered<P> {
    fn project(&mut self, v: &[f64], out: &mut [f64]) -> Result<ProjectionInfo, ProjectionError> {
        let mut info = self.inner.project(v, out)?;
        info.violation = self.calls as f64;
        self.calls += 1;
        Ok(info)
    }

    fn violation(&self, u: &[f64]) -> f64 {
        self.inner.violation(u)
    }
}

#[test]
fn the_log_keeps_the_violation_of_the_accepted_trial() {
    // A Lipschitz guess far too small forces backtracking: every iteration's log line must
    // carry the projection of its last, accepted trial (call 0 projects the start).
    let mut rng = Rng(5);
    let pat = random_pattern(&mut rng, 8, 8, 0.5);
    let w: Vec<f64> = (0..8).map(|_| rng.range(0.1, 1.0)).collect();
    let nnz = pat.nnz();
    let mut proj = Numbered {
        inner: MultiSimplexProjection::new(Arc::new(pat), w).unwrap(),
        calls: 0,
    };
    let mut obj = Quad {
        q: (0..nnz).map(|_| rng.range(1.0, 10.0)).collect(),
        c: random_values(&mut rng, nnz, 1.0),
        last: (0.0, 0.0),
    };
    let u0 = vec![0.5; nnz];
    let opts = FistaOptions {
        max_iter: 30,
        tol_f: 0.0,
        tol_g: 0.0,
        initial_lipschitz: Some(1e-6),
        ..FistaOptions::default()
    };
    let res = fista(&mut obj, &mut proj, &u0, &opts, None).unwrap();
    assert_eq!(res.log[0].violation, 0.0);
    assert!(res.log[1].backtracks > 10, "{}", res.log[1].backtracks);
    let mut call = 0;
    for l in &res.log[1..] {
        call += 1 + l.backtracks;
        assert_eq!(l.violation, call as f64, "iteration {}", l.iter);
    }
    assert_eq!(proj.calls, call + 1);
}
