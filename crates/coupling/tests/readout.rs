//! The spectral read-off (`coupling::spectral_sub_vertex_map`): it recovers sub-vertex points
//! a vertex map can only round, does not depend on the scale of the bases, leaves an exact
//! vertex map on its vertices, and refuses inconsistent input.

use coupling::{project_onto_surface, spectral_sub_vertex_map};
use faer::Mat;
use meshio::{SurfacePoint, TriMesh, primitives};

const N: usize = 20; // grid cells per side; spacing h = 1 / N

/// Deterministic uniform numbers in [−1, 1).
fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// The unit grid with every vertex moved by up to 0.4 h in x and y (boundary vertices only
/// along their side, corners fixed): a source whose vertex `b` lies inside the target grid,
/// nearest to the grid's vertex `b`.
fn jittered(target: &TriMesh) -> TriMesh {
    let h = 1.0 / N as f64;
    let mut r = lcg(7);
    let pos = target
        .positions()
        .iter()
        .map(|p| {
            let on = |c: f64| !(1e-12..=1.0 - 1e-12).contains(&c);
            let (dx, dy) = (0.4 * h * r(), 0.4 * h * r());
            [
                if on(p[0]) { p[0] } else { p[0] + dx },
                if on(p[1]) { p[1] } else { p[1] + dy },
                0.0,
            ]
        })
        .collect();
    TriMesh::new(pos, target.faces().to_vec()).unwrap()
}

/// The affine functions `[1, x, y]` of a mesh's vertices, times `scale`.
fn affine_basis(mesh: &TriMesh, scale: f64) -> Mat<f64> {
    let p = mesh.positions();
    Mat::from_fn(mesh.n_vertices(), 3, |i, j| {
        scale * if j == 0 { 1.0 } else { p[i][j - 1] }
    })
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn the_read_off_recovers_the_points_a_vertex_map_rounds() {
    let target = primitives::grid(N, N, 1.0);
    let source = jittered(&target);
    let h = 1.0 / N as f64;
    // the vertex map: each source vertex to its nearest target vertex (the grid vertex it was
    // moved from), wrong by 0.2 h on average
    let vmap: Vec<u32> = (0..source.n_vertices() as u32).collect();
    let phi = affine_basis(&source, 1.0);
    let psi = affine_basis(&target, 1.0);
    let areas = source.vertex_areas();
    for weights in [None, Some(&areas[..])] {
        let pts =
            spectral_sub_vertex_map(phi.as_ref(), psi.as_ref(), 3, 3, &vmap, weights, &target, 1)
                .unwrap();
        let (mut e_vertex, mut e_read, mut worst) = (0.0, 0.0, 0.0f64);
        for (b, p) in pts.iter().enumerate() {
            let truth = source.positions()[b];
            e_vertex += dist(target.positions()[b], truth);
            let e = dist(target.point_position(p), truth);
            e_read += e;
            worst = worst.max(e);
        }
        let n = pts.len() as f64;
        let (e_vertex, e_read) = (e_vertex / n / h, e_read / n / h);
        assert!(
            e_vertex > 0.15,
            "the vertex map's mean error is {e_vertex} h"
        );
        // the least-squares affine fit shrinks by var(jitter) / var(position) ≈ 0.2 %, so the
        // read-off is off by at most ≈ 0.002 (0.04 h) at the border and much less inside
        assert!(e_read < 0.03, "mean error of the read-off {e_read} h");
        assert!(
            worst < 0.06 * h,
            "largest error of the read-off {} h",
            worst / h
        );
        assert!(
            pts.iter()
                .all(|p| p.check(target.n_vertices(), target.n_faces()).is_ok())
        );
    }
}

#[test]
fn the_read_off_does_not_depend_on_the_scale_of_the_bases() {
    let target = primitives::grid(N, N, 1.0);
    let source = jittered(&target);
    let vmap: Vec<u32> = (0..source.n_vertices() as u32).collect();
    let areas = source.vertex_areas();
    let run = |s: f64, t: f64, w: Option<f64>| {
        let (phi, psi) = (affine_basis(&source, s), affine_basis(&target, t));
        let weights: Option<Vec<f64>> = w.map(|f| areas.iter().map(|a| f * a).collect());
        spectral_sub_vertex_map(
            phi.as_ref(),
            psi.as_ref(),
            3,
            3,
            &vmap,
            weights.as_deref(),
            &target,
            1,
        )
        .unwrap()
    };
    let same = |a: &[SurfacePoint], b: &[SurfacePoint]| {
        for (p, q) in a.iter().zip(b) {
            let d = dist(target.point_position(p), target.point_position(q));
            assert!(d < 1e-9, "{p:?} {q:?}");
        }
    };
    same(&run(1.0, 1.0, None), &run(3.0, 0.25, None));
    same(&run(1.0, 1.0, Some(1.0)), &run(0.5, 4.0, Some(7.0)));
}

#[test]
fn an_exact_vertex_map_stays_on_its_vertices() {
    // source = target, the identity map: every smoothed image is the vertex's own embedding
    let mesh = primitives::icosphere(2);
    let phi = affine_basis(&mesh, 1.0);
    let mut basis = Mat::<f64>::zeros(mesh.n_vertices(), 4);
    for i in 0..mesh.n_vertices() {
        for j in 0..3 {
            basis[(i, j)] = phi[(i, j)];
        }
        basis[(i, 3)] = mesh.positions()[i][2];
    }
    let id: Vec<u32> = (0..mesh.n_vertices() as u32).collect();
    let pts =
        spectral_sub_vertex_map(basis.as_ref(), basis.as_ref(), 4, 4, &id, None, &mesh, 1).unwrap();
    for (b, p) in pts.iter().enumerate() {
        assert_eq!(*p, SurfacePoint::Vertex(b as u32));
    }
}

#[test]
fn the_projection_is_never_farther_than_its_centre() {
    let target = primitives::grid(N, N, 1.0);
    let psi = affine_basis(&target, 1.0);
    let mut r = lcg(3);
    let n = 200;
    let query = Mat::from_fn(n, 3, |_, j| if j == 0 { 1.0 } else { 0.5 + 0.6 * r() });
    let centres: Vec<u32> = (0..n as u32)
        .map(|i| (i * 37) % target.n_vertices() as u32)
        .collect();
    for rings in [0, 1, 2] {
        let pts =
            project_onto_surface(query.as_ref(), psi.as_ref(), &target, &centres, rings).unwrap();
        for (b, p) in pts.iter().enumerate() {
            let x = target.point_position(p);
            let q = [query[(b, 1)], query[(b, 2)], 0.0];
            let c = target.positions()[centres[b] as usize];
            assert!(dist(x, q) <= dist(c, q) + 1e-12, "rings {rings}, query {b}");
        }
    }
}

#[test]
fn inconsistent_input_is_refused() {
    let target = primitives::grid(4, 4, 1.0);
    let psi = affine_basis(&target, 1.0);
    let m = target.n_vertices();
    let id: Vec<u32> = (0..m as u32).collect();
    let mut bad = id.clone();
    bad[3] = m as u32;
    let sub = |phi: &Mat<f64>, map: &[u32], k: usize| {
        spectral_sub_vertex_map(phi.as_ref(), psi.as_ref(), k, 3, map, None, &target, 1)
    };
    assert!(sub(&psi, &bad, 3).is_err()); // map entry out of range
    assert!(sub(&psi, &id[..m - 1], 3).is_err()); // wrong length
    assert!(sub(&psi, &id, 4).is_err()); // k larger than the basis
    // linearly dependent source basis
    let dep = Mat::from_fn(m, 3, |i, j| if j == 2 { psi[(i, 1)] } else { psi[(i, j)] });
    assert!(sub(&dep, &id, 3).is_err());
    // weights of the wrong length, or not positive
    let w = |w: &[f64]| {
        spectral_sub_vertex_map(psi.as_ref(), psi.as_ref(), 3, 3, &id, Some(w), &target, 1)
    };
    assert!(w(&vec![1.0; m - 1]).is_err());
    let mut zero = vec![1.0; m];
    zero[2] = 0.0;
    assert!(w(&zero).is_err());
    assert!(w(&vec![1.0; m]).is_ok());
    // the projection: widths or row counts that do not match
    let q = Mat::<f64>::zeros(2, 2);
    assert!(project_onto_surface(q.as_ref(), psi.as_ref(), &target, &[0, 1], 1).is_err());
    let q = Mat::<f64>::zeros(2, 3);
    assert!(project_onto_surface(q.as_ref(), psi.as_ref(), &target, &[0], 1).is_err());
}

#[test]
fn the_spatial_map_reports_its_read_off_and_parts_keep_the_couplings() {
    use coupling::{Constraints, Initialization, SpatialMapOptions, SubVertexMethod, spatial_map};
    let mesh = primitives::icosphere(2);
    let n = mesh.n_vertices();
    let desc = Mat::<f64>::from_fn(n, 3, |i, j| mesh.positions()[i][j]);
    let basis = Mat::<f64>::from_fn(n, 4, |i, j| {
        if j == 0 {
            1.0
        } else {
            mesh.positions()[i][j - 1]
        }
    });
    let c = Mat::<f64>::identity(4, 4);
    let map: Vec<u32> = (0..n as u32).collect();
    let init = Initialization {
        source_basis: basis.as_ref(),
        target_basis: basis.as_ref(),
        fmap: c.as_ref(),
        point_map: &map,
        inverse_map: None,
        source_descriptors: desc.as_ref(),
        target_descriptors: desc.as_ref(),
    };
    let run = |o: SpatialMapOptions| spatial_map(&mesh, &mesh, &init, &o, None).unwrap();
    let full = run(SpatialMapOptions::default());
    assert_eq!(full.report.sub_vertex, SubVertexMethod::Spectral);
    // the default read-off is the spectral one of the spatial vertex map
    let expected = spectral_sub_vertex_map(
        basis.as_ref(),
        basis.as_ref(),
        4,
        4,
        &full.vertex_map,
        Some(&full.source_areas),
        &mesh,
        1,
    )
    .unwrap();
    assert_eq!(full.sub_vertex_map, expected);
    let part = run(SpatialMapOptions {
        constraints: Constraints::Partial,
        ..SpatialMapOptions::default()
    });
    assert_eq!(part.report.sub_vertex, SubVertexMethod::ProjectedMean);
    let coupled = run(SpatialMapOptions {
        sub_vertex: SubVertexMethod::ProjectedMean,
        ..SpatialMapOptions::default()
    });
    assert_eq!(coupled.report.sub_vertex, SubVertexMethod::ProjectedMean);
    assert_eq!(coupled.vertex_map, full.vertex_map);
    assert_eq!(coupled.matched_vertex_map, full.matched_vertex_map);
}

/// The read-off's fit is the weighted least-squares solution, computed here another way (QR
/// of `√W Φ` against `√W Ψ[vmap]`), with a source basis larger than the target's
/// (`k_s` = 6 ≠ `k_t` = 3, columns beyond them ignored), on a noisy vertex map where the
/// weights change the answer.
#[test]
fn the_fit_is_the_weighted_least_squares_solution_for_unequal_sizes() {
    use faer::linalg::solvers::SolveLstsq;
    let target = primitives::grid(N, N, 1.0);
    let source = jittered(&target);
    let (n, m) = (source.n_vertices(), target.n_vertices());
    // a noisy map: every 5th source vertex sent to a neighbour of its vertex
    let topo = target.topology();
    let vmap: Vec<u32> = (0..n)
        .map(|b| match b % 5 {
            0 => topo.neighbors(b)[0],
            _ => b as u32,
        })
        .collect();
    // source basis [1, x, y, x², xy, y², x³] (7 columns, the first 6 used), target [1, x, y, x²]
    let p = source.positions();
    let mono = |i: usize, j: usize| {
        let (x, y) = (p[i][0], p[i][1]);
        [1.0, x, y, x * x, x * y, y * y, x * x * x][j]
    };
    let phi = Mat::from_fn(n, 7, mono);
    let psi = {
        let q = target.positions();
        Mat::from_fn(m, 4, |i, j| [1.0, q[i][0], q[i][1], q[i][0] * q[i][0]][j])
    };
    let (k_s, k_t) = (6, 3);
    // weights far from uniform: 1 on the left half, 50 on the right
    let weights: Vec<f64> = p
        .iter()
        .map(|v| if v[0] < 0.5 { 1.0 } else { 50.0 })
        .collect();
    let direct = |w: &[f64]| {
        let a = Mat::from_fn(n, k_s, |i, j| w[i].sqrt() * phi[(i, j)]);
        let g = Mat::from_fn(n, k_t, |i, j| w[i].sqrt() * psi[(vmap[i] as usize, j)]);
        let x = a.qr().solve_lstsq(g.as_ref());
        let mut q = Mat::<f64>::zeros(n, k_t);
        for i in 0..n {
            for j in 0..k_t {
                q[(i, j)] = (0..k_s).map(|l| phi[(i, l)] * x[(l, j)]).sum();
            }
        }
        project_onto_surface(q.as_ref(), psi.subcols(0, k_t), &target, &vmap, 1).unwrap()
    };
    let gap = |a: &[SurfacePoint], b: &[SurfacePoint]| {
        a.iter()
            .zip(b)
            .map(|(p, q)| dist(target.point_position(p), target.point_position(q)))
            .fold(0.0f64, f64::max)
    };
    let read = |w: Option<&[f64]>| {
        spectral_sub_vertex_map(phi.as_ref(), psi.as_ref(), k_s, k_t, &vmap, w, &target, 1).unwrap()
    };
    let weighted = read(Some(&weights));
    let unweighted = read(None);
    let h = 1.0 / N as f64;
    assert!(gap(&weighted, &direct(&weights)) < 1e-9);
    assert!(gap(&unweighted, &direct(&vec![1.0; n])) < 1e-9);
    // the weights matter here, so the first check could not pass by ignoring them
    let apart = gap(&weighted, &unweighted);
    assert!(
        apart > 1e-4 * h,
        "weighted and unweighted fits agree to {apart}"
    );
}
