//! The one-to-one vertex map ([`coupling::assigned_vertex_map`]) is an optimal assignment of
//! surface points to distinct vertices with outside options at the penalty it reports (checked
//! by brute force on a small grid, through the warm-started penalty sweep), reaches its coverage
//! target with the least penalty of its sweep, reduces to the nearest-vertex rounding at
//! penalty 0, and is a bijection when the penalty is large and one exists.

use coupling::assigned_vertex_map;
use geodesics::LocalDistances;
use meshio::{SurfacePoint, TriMesh, primitives};
use proptest::prelude::*;

fn sq(a: [f64; 3], b: [f64; 3]) -> f64 {
    (0..3).map(|k| (a[k] - b[k]).powi(2)).sum()
}

/// Least total cost: point `b` takes a distinct vertex `a` at `d²(b, a)` or its nearest vertex
/// as a duplicate at `d²(b, nearest) + penalty`.
fn brute_force_best(cost: &[Vec<f64>], penalty: f64) -> f64 {
    fn rec(b: usize, cost: &[Vec<f64>], used: &mut Vec<bool>, penalty: f64) -> f64 {
        if b == cost.len() {
            return 0.0;
        }
        let near = cost[b].iter().cloned().fold(f64::INFINITY, f64::min);
        let mut best = near + penalty + rec(b + 1, cost, used, penalty);
        for a in 0..cost[b].len() {
            if !used[a] {
                used[a] = true;
                best = best.min(cost[b][a] + rec(b + 1, cost, used, penalty));
                used[a] = false;
            }
        }
        best
    }
    rec(0, cost, &mut vec![false; cost[0].len()], penalty)
}

/// Random points on the faces of `mesh` (xorshift from `seed`).
fn random_points(mesh: &TriMesh, n: usize, seed: u64) -> Vec<SurfacePoint> {
    let mut state = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            let face = ((next() * mesh.n_faces() as f64) as u32).min(mesh.n_faces() as u32 - 1);
            let (u, v) = (next(), next());
            let (u, v) = if u + v > 1.0 {
                (1.0 - u, 1.0 - v)
            } else {
                (u, v)
            };
            SurfacePoint::Face {
                face,
                bary: [1.0 - u - v, u, v],
            }
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn assignment_is_optimal_with_outside_options(
        n in 2usize..6,
        seed in 0u64..10_000,
        penalty in 0.001f64..0.3,
        target in 0.2f64..1.2,
    ) {
        // 3 × 3 vertices on the unit square; the radius reaches every vertex from every corner
        let mesh = primitives::grid(2, 2, 1.0);
        let dist = LocalDistances::new(&mesh, 2.0).unwrap();
        let points = random_points(&mesh, n, seed);
        let pos = mesh.positions();
        let cost: Vec<Vec<f64>> = points
            .iter()
            .map(|p| {
                let x = mesh.point_position(p);
                pos.iter().map(|&q| sq(x, q)).collect()
            })
            .collect();
        // the sweep stops at the first penalty of its schedule reaching the coverage target
        // (targets above 1 are never reached: it runs to the cap) and is optimal for it
        let res = assigned_vertex_map(&points, &mesh, &dist, penalty, target);
        let m = mesh.n_vertices() as f64;
        let mut distinct = res.map.clone();
        distinct.sort_unstable();
        distinct.dedup();
        prop_assert!((res.coverage - distinct.len() as f64 / m).abs() < 1e-15);
        prop_assert!(res.coverage >= target || res.penalty == penalty);
        let on_schedule = res.penalty == 0.0
            || (0..=16).any(|k| res.penalty == penalty * 2f64.powf(-(k as f64) / 2.0));
        prop_assert!(on_schedule, "penalty {} not on the schedule", res.penalty);
        let penalty = res.penalty;
        let map = res.map;
        // cost of the returned map: per vertex, at most one point away from its nearest vertex
        // (it is the matched one); the others are duplicates at +penalty
        let mut total = 0.0;
        for a in 0..mesh.n_vertices() {
            let users: Vec<usize> = (0..n).filter(|&b| map[b] as usize == a).collect();
            if users.is_empty() {
                continue;
            }
            let is_nearest = |b: usize| {
                let near = cost[b].iter().cloned().fold(f64::INFINITY, f64::min);
                cost[b][a] <= near + 1e-15
            };
            let far: Vec<usize> = users.iter().copied().filter(|&b| !is_nearest(b)).collect();
            prop_assert!(far.len() <= 1, "vertex {a} taken by several points away from their nearest");
            total += users.iter().map(|&b| cost[b][a]).sum::<f64>()
                + penalty * (users.len() - 1) as f64;
        }
        let best = brute_force_best(&cost, penalty);
        prop_assert!(
            total <= best + 1e-3 * penalty * n as f64 + 1e-12,
            "{total} > optimum {best}"
        );
    }

    #[test]
    fn zero_penalty_is_the_nearest_vertex(seed in 0u64..10_000) {
        let mesh = primitives::grid(3, 3, 1.0);
        let dist = LocalDistances::new(&mesh, 0.5).unwrap();
        let points = random_points(&mesh, 12, seed);
        let map = assigned_vertex_map(&points, &mesh, &dist, 0.0, 1.0).map;
        for (p, &a) in points.iter().zip(&map) {
            let x = mesh.point_position(p);
            let d = sq(x, mesh.positions()[a as usize]);
            for q in mesh.positions() {
                prop_assert!(d <= sq(x, *q) + 1e-15);
            }
        }
    }
}

#[test]
fn large_penalty_gives_a_bijection_when_one_exists() {
    // points on the vertices of a 4 × 4 grid keep their vertex
    let mesh = primitives::grid(3, 3, 3.0);
    let dist = LocalDistances::new(&mesh, 1.5).unwrap();
    let on_vertex: Vec<SurfacePoint> = (0..mesh.n_vertices() as u32)
        .map(SurfacePoint::Vertex)
        .collect();
    let id = assigned_vertex_map(&on_vertex, &mesh, &dist, 1.0, 1.0).map;
    assert_eq!(id, (0..mesh.n_vertices() as u32).collect::<Vec<_>>());
    // 16 points at the centroids of the first 16 faces: nearest rounding collapses some of
    // them, a large penalty spreads them over all 16 vertices
    let points: Vec<SurfacePoint> = (0..16)
        .map(|k| SurfacePoint::Face {
            face: (k % mesh.n_faces()) as u32,
            bary: [0.34, 0.33, 0.33],
        })
        .collect();
    let nearest = assigned_vertex_map(&points, &mesh, &dist, 0.0, 1.0).map;
    let mut distinct = nearest.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert!(distinct.len() < 16);
    let full = assigned_vertex_map(&points, &mesh, &dist, 100.0, 1.0);
    assert_eq!(full.coverage, 1.0);
    let mut spread = full.map;
    spread.sort_unstable();
    assert_eq!(
        spread,
        (0..16).collect::<Vec<u32>>(),
        "every vertex used once"
    );
}

#[test]
fn invalid_points_map_to_no_vertex() {
    let mesh = primitives::grid(1, 1, 1.0);
    let dist = LocalDistances::new(&mesh, 1.0).unwrap();
    let points = [
        SurfacePoint::Vertex(99),
        SurfacePoint::Face {
            face: 7,
            bary: [1.0, 0.0, 0.0],
        },
        SurfacePoint::Vertex(0),
    ];
    let map = assigned_vertex_map(&points, &mesh, &dist, 0.5, 1.0).map;
    assert_eq!(map, vec![u32::MAX, u32::MAX, 0]);
}
