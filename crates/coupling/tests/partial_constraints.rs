//! The constraints of partial matching (§4.1, eq. 21–23), as [`coupling::Constraints::Partial`]
//! enforces them: the **multi-simplex** (every part vertex `b` sends mass 1:
//! `Σ_a s_M[a] U_ab = 1`, `U ≥ 0`) exactly, by projection, and the **hinge** (every whole vertex
//! `a` receives at most 1: `r_a = Σ_b U_ab s_N[b] ≤ 1`) as the squared penalty
//! [`coupling::HingeTerm`]. Checked on random supports, areas and energies: the projection
//! is feasible to 1e-12 and idempotent, and FISTA with a large hinge weight keeps the exact
//! columns while driving every row mass to at most 1 + 1e-3, where without the hinge the same
//! problem overfills a row by more than 10 %.

use std::sync::Arc;

use coupling::{Energy, HingeTerm, Term};
use optim::{FistaOptions, MultiSimplexProjection, Projection, SparsePattern, fista};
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
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

/// `½ ‖U − V‖²`: a strongly convex stand-in for the data terms.
struct Quadratic(Vec<f64>);
impl Term for Quadratic {
    fn name(&self) -> &'static str {
        "quadratic"
    }
    fn eval_add(&mut self, u: &[f64], scale: f64, grad: &mut [f64]) -> f64 {
        let mut e = 0.0;
        for ((g, x), v) in grad.iter_mut().zip(u).zip(&self.0) {
            e += 0.5 * (x - v) * (x - v);
            *g += scale * (x - v);
        }
        e
    }
    fn is_quadratic(&self) -> bool {
        true
    }
}

/// A random support (every column non-empty), part areas `s_N` summing to `share` of the
/// whole's areas `s_M`.
fn problem(
    rng: &mut Rng,
    m: usize,
    n: usize,
    density: f64,
    share: f64,
) -> (SparsePattern, Vec<f64>, Vec<f64>) {
    let mut entries = Vec::new();
    for b in 0..n {
        entries.push(((b * 7) % m, b));
        for a in 0..m {
            if rng.next() < density {
                entries.push((a, b));
            }
        }
    }
    let p = SparsePattern::from_entries(m, n, &entries).unwrap();
    let s_m: Vec<f64> = (0..m).map(|_| rng.range(0.5, 1.5)).collect();
    let total: f64 = s_m.iter().sum();
    let mut s_n: Vec<f64> = (0..n).map(|_| rng.range(0.5, 1.5)).collect();
    let sn: f64 = s_n.iter().sum();
    s_n.iter_mut().for_each(|x| *x *= share * total / sn);
    (p, s_m, s_n)
}

fn column_masses(p: &SparsePattern, s_m: &[f64], u: &[f64]) -> Vec<f64> {
    (0..p.ncols())
        .map(|b| {
            p.col_range(b)
                .map(|q| s_m[p.row_idx()[q] as usize] * u[q])
                .sum()
        })
        .collect()
}

fn row_masses(p: &SparsePattern, s_n: &[f64], u: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; p.nrows()];
    for (b, &s) in s_n.iter().enumerate() {
        for q in p.col_range(b) {
            r[p.row_idx()[q] as usize] += u[q] * s;
        }
    }
    r
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// The exact projection onto the multi-simplex: columns sum to 1 (weights s_M) within
    /// 1e-12, entries ≥ 0, and projecting again changes nothing.
    #[test]
    fn multisimplex_projection_is_exact(
        seed in any::<u64>(), m in 2usize..14, n in 1usize..10, density in 0.1f64..0.9,
    ) {
        let mut rng = Rng(seed);
        let (p, s_m, _) = problem(&mut rng, m, n, density, 0.5);
        let v: Vec<f64> = (0..p.nnz()).map(|_| rng.range(-3.0, 3.0)).collect();
        let mut proj = MultiSimplexProjection::new(Arc::new(p.clone()), s_m.clone()).unwrap();
        let mut u = vec![0.0; p.nnz()];
        proj.project(&v, &mut u).unwrap();
        prop_assert!(u.iter().all(|&x| x >= 0.0));
        for c in column_masses(&p, &s_m, &u) {
            prop_assert!((c - 1.0).abs() <= 1e-12, "column mass {c}");
        }
        let mut uu = vec![0.0; p.nnz()];
        proj.project(&u, &mut uu).unwrap();
        let d = u.iter().zip(&uu).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(d <= 1e-12, "not idempotent: {d}");
    }

    /// FISTA over the multi-simplex with the hinge (weight γ = 1e6): columns exact, U ≥ 0,
    /// every row mass ≤ 1 + 1e-3; the same energy without the hinge overfills a row.
    #[test]
    fn hinge_bounds_the_rows(
        seed in any::<u64>(), m in 4usize..12, n in 2usize..8, share in 0.3f64..0.8,
    ) {
        let mut rng = Rng(seed);
        // dense support: a feasible point exists (U = 1 / Σ s_M has rows Σ s_N / Σ s_M ≤ share)
        let (p, s_m, s_n) = problem(&mut rng, m, n, 1.0, share);
        // piled on whole vertex 0 the part's mass gives that row Σ s_N / s_M[0]: only a problem
        // where that overfills the row tests the hinge (the areas are random: some do not)
        prop_assume!(s_n.iter().sum::<f64>() > 1.5 * s_m[0]);
        let p = Arc::new(p);
        // every part vertex prefers whole vertex 0: the unpenalized optimum piles mass there
        let v: Vec<f64> = (0..p.ncols())
            .flat_map(|b| p.col_range(b).collect::<Vec<_>>())
            .map(|q| if p.row_idx()[q] == 0 { 10.0 } else { rng.range(0.0, 0.1) })
            .collect();
        let opts = FistaOptions { max_iter: 20_000, tol_f: 1e-14, ..FistaOptions::default() };
        let mut worst = [0.0f64; 2];
        for (k, gamma) in [0.0, 1e6].into_iter().enumerate() {
            let mut e = Energy::new();
            e.push(1.0, Box::new(Quadratic(v.clone())));
            if gamma > 0.0 {
                e.push(gamma, Box::new(HingeTerm::new(p.clone(), s_n.clone(), s_m.clone()).unwrap()));
            }
            let mut proj = MultiSimplexProjection::new(p.clone(), s_m.clone()).unwrap();
            let x0 = vec![1.0 / s_m.iter().sum::<f64>(); p.nnz()];
            let r = fista(&mut e, &mut proj, &x0, &opts, None).unwrap();
            prop_assert!(r.x.iter().all(|&x| x >= 0.0));
            for c in column_masses(&p, &s_m, &r.x) {
                prop_assert!((c - 1.0).abs() <= 1e-12, "column mass {c}");
            }
            worst[k] = row_masses(&p, &s_n, &r.x).into_iter().fold(0.0, f64::max);
        }
        prop_assert!(worst[0] > 1.1, "the test problem does not overfill a row: {}", worst[0]);
        prop_assert!(worst[1] <= 1.0 + 1e-3, "row mass {} with the hinge", worst[1]);
    }
}
