//! Every energy term's analytic gradient matches central finite differences on random supports
//! and random positive couplings.

use std::sync::Arc;

use coupling::{
    DataTerm, DistortionTerm, GeodesicKernel, HingeTerm, ShapeGeometry, Term, VarianceSide,
    VarianceTerm,
};
use meshio::primitives;
use optim::SparsePattern;
use proptest::prelude::*;

struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

struct Setup {
    pattern: Arc<SparsePattern>,
    src: ShapeGeometry,
    tgt: ShapeGeometry,
    u: Vec<f64>,
    f: Vec<f64>,
    g: Vec<f64>,
    q: usize,
}

fn setup(seed: u64, density: f64) -> Setup {
    let (s, _) = primitives::icosphere(1).normalized().unwrap();
    let (t, _) = primitives::torus(1.0, 0.4, 8, 6).normalized().unwrap();
    let src = ShapeGeometry::new(s, 0.35, "source").unwrap();
    let tgt = ShapeGeometry::new(t, 0.35, "target").unwrap();
    let (n, m) = (src.mesh.n_vertices(), tgt.mesh.n_vertices());
    let mut rng = Rng(seed);
    let mut entries = Vec::new();
    for b in 0..n {
        entries.push((b % m, b));
        for a in 0..m {
            if rng.next() < density {
                entries.push((a, b));
            }
        }
    }
    let pattern = Arc::new(SparsePattern::from_entries(m, n, &entries).unwrap());
    let u = (0..pattern.nnz())
        .map(|_| 0.1 + 100.0 * rng.next())
        .collect();
    let q = 3;
    let f = (0..n * q).map(|_| rng.next() - 0.5).collect();
    let g = (0..m * q).map(|_| rng.next() - 0.5).collect();
    Setup {
        pattern,
        src,
        tgt,
        u,
        f,
        g,
        q,
    }
}

/// Max over random directions v of (|FD(v) − ⟨∇E, v⟩| − the difference's rounding) /
/// max(|⟨∇E, v⟩|, 1e-12 ‖∇E‖ ‖v‖).
fn fd_error(term: &mut dyn Term, u: &[f64], seed: u64) -> f64 {
    fd_error_piecewise(term, u, seed, None)
}

/// Names the smooth piece of a piecewise-smooth term a point lies in.
type Piece = dyn Fn(&[f64]) -> Vec<bool>;

/// As [`fd_error`] for a term that is smooth only piecewise: `piece(u)` names the smooth piece
/// `u` lies in (for the hinge, the set of rows with `r_a > 1`), and the step is halved until
/// `u − hv`, `u` and `u + hv` lie in the same piece, so the difference never straddles a kink
/// (where central differences of a C¹ function are wrong by O(h) even for a correct gradient).
/// A direction along which no step down to 2⁻¹⁵ of the first stays within the piece is skipped;
/// at least 3 of the 6 must be tested.
fn fd_error_piecewise(term: &mut dyn Term, u: &[f64], seed: u64, piece: Option<&Piece>) -> f64 {
    let n = u.len();
    let mut grad = vec![0.0; n];
    let e0 = term.eval_add(u, 1.0, &mut grad);
    assert!(e0.is_finite());
    let gnorm = grad.iter().map(|x| x * x).sum::<f64>().sqrt();
    let unorm = u.iter().map(|x| x * x).sum::<f64>().sqrt();
    let mut rng = Rng(seed);
    let mut worst: f64 = 0.0;
    let mut tested = 0;
    for trial in 0..6 {
        // random dense directions, and single-entry directions
        let v: Vec<f64> = if trial < 3 {
            (0..n).map(|_| rng.next() - 0.5).collect()
        } else {
            let k = (rng.next() * n as f64) as usize % n;
            (0..n).map(|i| if i == k { 1.0 } else { 0.0 }).collect()
        };
        let vnorm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let mut h = 1e-4 * unorm / vnorm;
        let step = |h: f64| -> (Vec<f64>, Vec<f64>) {
            let up = u.iter().zip(&v).map(|(a, b)| a + h * b).collect();
            let um = u.iter().zip(&v).map(|(a, b)| a - h * b).collect();
            (up, um)
        };
        let (mut up, mut um) = step(h);
        if let Some(piece) = piece {
            let here = piece(u);
            let straddles = |up: &[f64], um: &[f64]| piece(up) != here || piece(um) != here;
            // at most 2⁻¹⁵ of the first step: the rounding allowance below grows as 1/h
            let mut halvings = 0;
            while straddles(&up, &um) && halvings < 15 {
                h *= 0.5;
                (up, um) = step(h);
                halvings += 1;
            }
            if straddles(&up, &um) {
                continue;
            }
        }
        tested += 1;
        let (ep, em) = (term.value(&up), term.value(&um));
        let fd = (ep - em) / (2.0 * h);
        let an: f64 = grad.iter().zip(&v).map(|(a, b)| a * b).sum();
        // The difference of two rounded sums of nnz terms: its own rounding, ≈ nnz·ε·|E|/h at
        // worst, is allowed for (it dominates only when ⟨∇E, v⟩ is nearly zero).
        let rounding = n as f64 * f64::EPSILON * (ep.abs() + em.abs()) / (2.0 * h);
        let denom = an.abs().max(1e-12 * gnorm * vnorm);
        worst = worst.max(((fd - an).abs() - rounding).max(0.0) / denom);
    }
    assert!(
        tested >= 3,
        "only {tested} of 6 directions stayed within one smooth piece"
    );
    worst
}

/// The hinge's smooth piece at `u`: which rows have a mass `r_a = Σ_b U_ab s_N[b]` above 1.
fn hinge_piece(s: &Setup) -> impl Fn(&[f64]) -> Vec<bool> + use<> {
    let (pattern, s_n) = (s.pattern.clone(), s.src.areas.clone());
    move |u: &[f64]| {
        let mut r = vec![0.0; pattern.nrows()];
        for b in 0..pattern.ncols() {
            for p in pattern.col_range(b) {
                r[pattern.row_idx()[p] as usize] += u[p] * s_n[b];
            }
        }
        r.iter().map(|&r| r > 1.0).collect()
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(12))]

    #[test]
    fn data_gradient_matches_finite_differences(seed in 0u64..1000, density in 0.05f64..0.4) {
        let s = setup(seed, density);
        let mut t = DataTerm::new(&s.pattern, &s.src.areas, &s.tgt.areas, &s.f, &s.g, s.q).unwrap();
        let err = fd_error(&mut t, &s.u, seed);
        prop_assert!(err <= 1e-6, "relative error {err}");
    }

    #[test]
    fn distortion_gradient_matches_finite_differences(seed in 0u64..1000, density in 0.05f64..0.4) {
        let s = setup(seed, density);
        let kn = GeodesicKernel::new(&s.src.distances, 0.12, 0.3).unwrap();
        let km = GeodesicKernel::new(&s.tgt.distances, 0.12, 0.3).unwrap();
        let mut t = DistortionTerm::new(
            s.pattern.clone(), s.src.areas.clone(), s.tgt.areas.clone(), kn, km).unwrap();
        let err = fd_error(&mut t, &s.u, seed);
        prop_assert!(err <= 1e-6, "relative error {err}");
    }

    #[test]
    fn target_variance_gradient_matches_finite_differences(seed in 0u64..1000, density in 0.05f64..0.4) {
        let s = setup(seed, density);
        let mut t = VarianceTerm::new(
            VarianceSide::Target, &s.pattern, &s.src.areas, &s.tgt.areas, &s.tgt.distances).unwrap();
        let err = fd_error(&mut t, &s.u, seed);
        prop_assert!(err <= 1e-6, "relative error {err}");
    }

    #[test]
    fn source_variance_gradient_matches_finite_differences(seed in 0u64..1000, density in 0.05f64..0.4) {
        let s = setup(seed, density);
        let mut t = VarianceTerm::new(
            VarianceSide::Source, &s.pattern, &s.src.areas, &s.tgt.areas, &s.src.distances).unwrap();
        let err = fd_error(&mut t, &s.u, seed);
        prop_assert!(err <= 1e-6, "relative error {err}");
    }

    #[test]
    fn moment_variance_gradient_matches_finite_differences(seed in 0u64..1000, density in 0.05f64..0.4, all in proptest::bool::ANY) {
        let s = setup(seed, density);
        for (side, dist, pos, mut lens) in [
            (VarianceSide::Target, &s.tgt.distances, s.tgt.mesh.positions(), s.pattern.nnz_per_col()),
            (VarianceSide::Source, &s.src.distances, s.src.mesh.positions(), s.pattern.nnz_per_row()),
        ] {
            // every segment in the moment form, or the longer half of them beside the pair form
            lens.sort_unstable();
            let exact_max = if all { 0 } else { lens[lens.len() / 2] };
            let mut t = VarianceTerm::with_moments(
                side, &s.pattern, &s.src.areas, &s.tgt.areas, dist, pos, exact_max).unwrap();
            prop_assume!(t.n_moment_segments() > 0);
            let err = fd_error(&mut t, &s.u, seed);
            prop_assert!(err <= 1e-6, "relative error {err}");
        }
    }

    #[test]
    fn row_penalty_with_multipliers_gradient_matches_finite_differences(seed in 0u64..1000, density in 0.05f64..0.4) {
        let s = setup(seed, density);
        let mut t = HingeTerm::two_sided(s.pattern.clone(), s.src.areas.clone(), s.tgt.areas.clone()).unwrap();
        // multipliers from a different point, so the linear part is non-trivial
        let v: Vec<f64> = s.u.iter().map(|x| 0.5 * x).collect();
        let worst = t.update_multipliers(&v).unwrap();
        prop_assert!(worst > 0.0);
        let err = fd_error(&mut t, &s.u, seed);
        prop_assert!(err <= 1e-6, "relative error {err}");
    }

    #[test]
    fn hinge_gradient_matches_finite_differences(seed in 0u64..1000, density in 0.05f64..0.4) {
        let s = setup(seed, density);
        let mut t = HingeTerm::new(s.pattern.clone(), s.src.areas.clone(), s.tgt.areas.clone()).unwrap();
        let active = hinge_piece(&s);
        prop_assert!(active(&s.u).iter().any(|&a| a), "no active row: the test would test nothing");
        let err = fd_error_piecewise(&mut t, &s.u, seed, Some(&active));
        prop_assert!(err <= 1e-6, "relative error {err}");
    }
}

/// The variance of a column concentrated on one vertex is zero, and of a column split evenly
/// between two vertices at distance d it is s_N[b] · 2 · (½ · ½ · d²) (eq. 18 by hand).
#[test]
fn variance_of_two_point_column_is_exact() {
    let s = setup(1, 0.0);
    let (m, n) = (s.tgt.mesh.n_vertices(), s.src.mesh.n_vertices());
    let (cols, ds) = s.tgt.distances.row(0);
    let (a2, d) = cols
        .iter()
        .zip(ds)
        .find(|&(&c, _)| c != 0)
        .map(|(&c, &d)| (c, d))
        .unwrap();
    let pattern = SparsePattern::from_entries(m, n, &[(0, 0), (a2, 0), (1, 1)]).unwrap();
    let sm = &s.tgt.areas;
    let mut t = VarianceTerm::new(
        VarianceSide::Target,
        &pattern,
        &s.src.areas,
        sm,
        &s.tgt.distances,
    )
    .unwrap();
    // Ω_00 = Ω_a2,0 = 1/2
    let u = vec![0.5 / sm[0], 0.5 / sm[a2], 1.0 / sm[1]];
    let v = t.value(&u);
    let expected = s.src.areas[0] * 2.0 * 0.25 * d * d;
    assert!((v - expected).abs() <= 1e-6 * expected, "{v} vs {expected}");
}

/// Every term that declares itself quadratic has an affine gradient,
/// `∇E(u + v) − ∇E(u) = ∇E(w + v) − ∇E(w)`, and its value obeys the exact quadratic
/// interpolation `E(u + v) = E(u) + ½ ⟨∇E(u) + ∇E(u + v), v⟩` (what FISTA relies on).
#[test]
fn quadratic_terms_have_affine_gradients() {
    let s = setup(5, 0.2);
    let kn = GeodesicKernel::new(&s.src.distances, 0.12, 0.3).unwrap();
    let km = GeodesicKernel::new(&s.tgt.distances, 0.12, 0.3).unwrap();
    let (sn, sm) = (s.src.areas.clone(), s.tgt.areas.clone());
    let mut terms: Vec<Box<dyn Term>> = vec![
        Box::new(DataTerm::new(&s.pattern, &sn, &sm, &s.f, &s.g, s.q).unwrap()),
        Box::new(DistortionTerm::new(s.pattern.clone(), sn.clone(), sm.clone(), kn, km).unwrap()),
        Box::new(
            VarianceTerm::new(VarianceSide::Target, &s.pattern, &sn, &sm, &s.tgt.distances)
                .unwrap(),
        ),
        Box::new(
            VarianceTerm::new(VarianceSide::Source, &s.pattern, &sn, &sm, &s.src.distances)
                .unwrap(),
        ),
        Box::new(HingeTerm::two_sided(s.pattern.clone(), sn.clone(), sm.clone()).unwrap()),
    ];
    let one_sided = HingeTerm::new(s.pattern.clone(), sn.clone(), sm.clone()).unwrap();
    assert!(!one_sided.is_quadratic());
    let n = s.u.len();
    let mut rng = Rng(9);
    let v: Vec<f64> = (0..n).map(|_| 50.0 * (rng.next() - 0.5)).collect();
    let w: Vec<f64> = (0..n).map(|_| 100.0 * rng.next()).collect();
    let add = |a: &[f64], b: &[f64]| -> Vec<f64> { a.iter().zip(b).map(|(x, y)| x + y).collect() };
    for t in &mut terms {
        assert!(t.is_quadratic(), "{}", t.name());
        let mut grad_at = |x: &[f64]| {
            let mut g = vec![0.0; n];
            let e = t.eval_add(x, 1.0, &mut g);
            (e, g)
        };
        let (eu, gu) = grad_at(&s.u);
        let (euv, guv) = grad_at(&add(&s.u, &v));
        let (_, gw) = grad_at(&w);
        let (_, gwv) = grad_at(&add(&w, &v));
        let gnorm = guv.iter().map(|x| x.abs()).fold(0.0, f64::max);
        for i in 0..n {
            let d = (guv[i] - gu[i]) - (gwv[i] - gw[i]);
            assert!(
                d.abs() <= 1e-9 * gnorm,
                "{}: entry {i} off by {d}",
                t.name()
            );
        }
        let half: f64 = gu
            .iter()
            .zip(&guv)
            .zip(&v)
            .map(|((a, b), c)| (a + b) * c)
            .sum();
        let interp = eu + 0.5 * half;
        assert!(
            (interp - euv).abs() <= 1e-9 * euv.abs().max(eu.abs()),
            "{}: {interp} vs {euv}",
            t.name()
        );
    }
}

/// The distortion term's column chunks are evaluated in parallel: value and gradient must be
/// bit-identical for any thread count.
#[test]
fn distortion_is_the_same_for_any_thread_count() {
    let s = setup(7, 0.3);
    let kn = GeodesicKernel::new(&s.src.distances, 0.12, 0.3).unwrap();
    let km = GeodesicKernel::new(&s.tgt.distances, 0.12, 0.3).unwrap();
    let t = DistortionTerm::new(
        s.pattern.clone(),
        s.src.areas.clone(),
        s.tgt.areas.clone(),
        kn,
        km,
    )
    .unwrap();
    let run = |threads: usize| {
        let mut t = t.clone();
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let mut g = vec![0.5; s.u.len()];
        let e = pool.install(|| t.eval_add(&s.u, 1.5, &mut g));
        (
            e.to_bits(),
            g.iter().map(|x| x.to_bits()).collect::<Vec<_>>(),
        )
    };
    let one = run(1);
    assert!(f64::from_bits(one.0) > 0.0);
    assert_eq!(run(2), one);
    assert_eq!(run(3), one);
}

/// The case proptest found (CI, 21 Dec): a row mass within one finite-difference step of 1, so
/// the plain central difference straddles the hinge's kink (relative error 0.22 against a
/// correct gradient). Within one smooth piece the gradient matches.
#[test]
fn hinge_gradient_matches_beside_a_kink() {
    let s = setup(739, 0.073_300_673_733_718_8);
    let mut t =
        HingeTerm::new(s.pattern.clone(), s.src.areas.clone(), s.tgt.areas.clone()).unwrap();
    let straddled = fd_error(&mut t, &s.u, 739);
    let active = hinge_piece(&s);
    let within = fd_error_piecewise(&mut t, &s.u, 739, Some(&active));
    assert!(
        straddled > 1e-3,
        "the case no longer straddles a kink ({straddled})"
    );
    assert!(within <= 1e-6, "relative error {within}");
}

/// The moment form is the double sum of eq. 18 / 19 with squared Euclidean distances, computed
/// here pair by pair; segments at or below `exact_max` keep the pair form of `new`.
#[test]
fn moment_variance_is_the_euclidean_double_sum() {
    let s = setup(3, 0.3);
    let (m, n) = (s.tgt.mesh.n_vertices(), s.src.mesh.n_vertices());
    let (sn, sm) = (&s.src.areas, &s.tgt.areas);
    let rows = s.pattern.row_idx();
    let entries: Vec<(usize, usize, f64)> = (0..n)
        .flat_map(|b| {
            s.pattern
                .col_range(b)
                .map(move |p| (rows[p] as usize, b, p))
        })
        .map(|(a, b, p)| (a, b, s.u[p]))
        .collect();
    // Σ_seg w_seg Σ_{i,j in seg} x_i x_j ‖p_i − p_j‖², segments grouped by `key`
    let brute = |key: &dyn Fn(usize, usize) -> (usize, usize, f64, f64), pos: &[[f64; 3]]| {
        let mut segs: Vec<Vec<(usize, f64)>> = vec![Vec::new(); n.max(m)];
        let mut weight = vec![0.0; n.max(m)];
        for &(a, b, u) in &entries {
            let (seg, v, w, c) = key(a, b);
            segs[seg].push((v, c * u));
            weight[seg] = w;
        }
        let d2 = |p: [f64; 3], q: [f64; 3]| (0..3).map(|c| (p[c] - q[c]).powi(2)).sum::<f64>();
        let mut total = 0.0;
        for (seg, w) in segs.iter().zip(&weight) {
            for &(i, x) in seg {
                for &(j, y) in seg {
                    total += w * x * y * d2(pos[i], pos[j]);
                }
            }
        }
        total
    };
    for (side, dist, pos, segments) in [
        (
            VarianceSide::Target,
            &s.tgt.distances,
            s.tgt.mesh.positions(),
            n,
        ),
        (
            VarianceSide::Source,
            &s.src.distances,
            s.src.mesh.positions(),
            m,
        ),
    ] {
        // V_M: column b, weight s_N[b], values Ω = s_M[a] U; V_N: row a, s_M[a], Π = U s_N[b]
        let key = |a: usize, b: usize| match side {
            VarianceSide::Target => (b, a, sn[b], sm[a]),
            VarianceSide::Source => (a, b, sm[a], sn[b]),
        };
        let expected = brute(&key, pos);
        let mut t = VarianceTerm::with_moments(side, &s.pattern, sn, sm, dist, pos, 0).unwrap();
        assert_eq!(t.n_moment_segments(), segments);
        assert_eq!(t.n_pairs(), 0);
        let v = t.value(&s.u);
        assert!(
            (v - expected).abs() <= 1e-10 * expected,
            "{side:?}: {v} vs {expected}"
        );
    }
    // mixed: the segments above the median length in the moment form, the others in the pair
    // form, is the pair form on the short segments plus the moment form on the long ones (the
    // variance is a sum over segments, so zeroing a segment's entries removes it)
    for (side, dist, pos, lens) in [
        (
            VarianceSide::Target,
            &s.tgt.distances,
            s.tgt.mesh.positions(),
            s.pattern.nnz_per_col(),
        ),
        (
            VarianceSide::Source,
            &s.src.distances,
            s.src.mesh.positions(),
            s.pattern.nnz_per_row(),
        ),
    ] {
        let mut sorted = lens.clone();
        sorted.sort_unstable();
        let k = sorted[sorted.len() / 2];
        let long = |a: usize, b: usize| match side {
            VarianceSide::Target => lens[b] > k,
            VarianceSide::Source => lens[a] > k,
        };
        let keep = |want_long: bool| -> Vec<f64> {
            entries
                .iter()
                .map(|&(a, b, u)| if long(a, b) == want_long { u } else { 0.0 })
                .collect()
        };
        let mut hybrid =
            VarianceTerm::with_moments(side, &s.pattern, sn, sm, dist, pos, k).unwrap();
        assert!(hybrid.n_moment_segments() > 0 && hybrid.n_pairs() > 0);
        let mut pairs = VarianceTerm::new(side, &s.pattern, sn, sm, dist).unwrap();
        let mut moments =
            VarianceTerm::with_moments(side, &s.pattern, sn, sm, dist, pos, 0).unwrap();
        let parts = pairs.value(&keep(false)) + moments.value(&keep(true));
        let v = hybrid.value(&s.u);
        assert!(
            (v - parts).abs() <= 1e-12 * parts,
            "{side:?}: {v} vs {parts}"
        );
    }
    let pt = s.tgt.mesh.positions();
    // a bound above every segment: the pair form, value for value
    let mut exact =
        VarianceTerm::new(VarianceSide::Target, &s.pattern, sn, sm, &s.tgt.distances).unwrap();
    let mut hybrid = VarianceTerm::with_moments(
        VarianceSide::Target,
        &s.pattern,
        sn,
        sm,
        &s.tgt.distances,
        pt,
        m,
    )
    .unwrap();
    assert_eq!(hybrid.n_moment_segments(), 0);
    assert_eq!(exact.value(&s.u), hybrid.value(&s.u));
    // positions are required once a segment is long
    assert!(
        VarianceTerm::with_moments(
            VarianceSide::Target,
            &s.pattern,
            sn,
            sm,
            &s.tgt.distances,
            &[],
            0
        )
        .is_err()
    );
}
