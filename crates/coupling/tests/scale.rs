//! The spatial map's problem on a large, very non-uniform generated mesh: with the capped local
//! distances every column, kernel row and variance block stays bounded whatever the local
//! density (memory and time linear in n), and the capped problem still evaluates.

use coupling::{Initialization, Problem, SpatialMapOptions};
use faer::Mat;
use meshio::{TriMesh, primitives};
use optim::Objective;

/// An icosphere of 10 242 vertices whose vertices crowd towards the north pole (polar angle
/// θ ↦ θ² / π): the edges there are ≈ 40× shorter than in the south, so a ball of a few mean
/// edge lengths holds thousands of vertices near the pole.
fn crowded() -> TriMesh {
    primitives::icosphere(5)
        .map_positions(|p| {
            let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
            let th = (p[2] / r).clamp(-1.0, 1.0).acos();
            let ph = p[1].atan2(p[0]);
            let t2 = th * th / std::f64::consts::PI;
            [t2.sin() * ph.cos(), t2.sin() * ph.sin(), t2.cos()]
        })
        .unwrap()
}

#[test]
fn capped_balls_bound_every_column_on_a_crowded_mesh() {
    let m = crowded();
    let n = m.n_vertices();
    assert!(n > 10_000);
    let basis = Mat::from_fn(
        n,
        4,
        |i, j| {
            if j == 0 { 1.0 } else { m.positions()[i][j - 1] }
        },
    );
    let desc = Mat::from_fn(n, 3, |i, j| m.positions()[i][j] + 2.0);
    let id: Vec<u32> = (0..n as u32).collect();
    let c = Mat::<f64>::identity(4, 4);
    let init = Initialization {
        source_basis: basis.as_ref(),
        target_basis: basis.as_ref(),
        fmap: c.as_ref(),
        point_map: &id,
        inverse_map: Some(&id),
        source_descriptors: desc.as_ref(),
        target_descriptors: desc.as_ref(),
    };
    let opts = SpatialMapOptions::default();
    assert!(n > opts.cap_above);
    let cap = opts.max_ball_vertices;
    let mut p = Problem::new(&m, &m, &init, &opts).unwrap();
    // the marches near the pole were capped, and the local distances stay linear in n
    assert!(p.target.distances.capped_rows() > n / 10);
    assert!(p.target.distances.nnz() <= 2 * cap * n);
    // every column of the support is bounded by a few balls
    let st = &p.support.stats;
    assert!(st.per_col.max <= 3 * cap, "{:?}", st.per_col);
    assert!(st.per_row.max <= 3 * cap, "{:?}", st.per_row);
    assert!(st.nnz <= 2 * cap * n, "{}", st.nnz);
    // the energy evaluates to a finite value with a finite gradient at U₀ made positive
    let u: Vec<f64> = p.support.u0.iter().map(|v| v.abs() + 1e-3).collect();
    let mut g = vec![0.0; u.len()];
    let e = p.energy.eval(&u, &mut g);
    assert!(e.is_finite() && g.iter().all(|x| x.is_finite()));
    // uncapped, the same mesh's balls near the pole are many times larger
    let uncapped = SpatialMapOptions {
        cap_above: usize::MAX,
        ..SpatialMapOptions::default()
    };
    let fm = geodesics::FastMarching::new(&p.target.mesh);
    let full = geodesics::LocalDistances::from_solver(&fm, p.target.distances.radius()).unwrap();
    let longest = (0..n).map(|i| full.row(i).0.len()).max().unwrap();
    assert!(longest > 8 * cap, "longest uncapped ball {longest}");
    assert_eq!(uncapped.max_ball_vertices, cap);
}
