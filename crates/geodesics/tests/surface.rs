//! Surface-point distances and farthest-point sampling.

use geodesics::{
    FastMarching, GeodesicError, farthest_point_sampling, surface_distance, surface_distances,
};
use meshio::{SurfacePoint, TriMesh, primitives, vec3};

fn face_point(face: u32, bary: [f64; 3]) -> SurfacePoint {
    SurfacePoint::Face { face, bary }
}

#[test]
fn surface_distance_is_exact_on_a_flat_grid() {
    let g = primitives::grid(12, 12, 1.0);
    let pairs = [
        (
            face_point(0, [0.2, 0.3, 0.5]),
            face_point(287, [0.1, 0.1, 0.8]),
        ),
        (
            face_point(5, [0.6, 0.2, 0.2]),
            face_point(140, [0.3, 0.3, 0.4]),
        ),
        (SurfacePoint::Vertex(7), face_point(200, [0.5, 0.25, 0.25])),
        (face_point(100, [0.2, 0.2, 0.6]), SurfacePoint::Vertex(150)),
        // neighbouring and identical faces
        (
            face_point(30, [0.2, 0.3, 0.5]),
            face_point(31, [0.4, 0.4, 0.2]),
        ),
        (
            face_point(30, [0.2, 0.3, 0.5]),
            face_point(30, [0.7, 0.1, 0.2]),
        ),
    ];
    let fm = FastMarching::new(&g);
    let mut ws = fm.workspace();
    for (a, b) in pairs {
        let exact = vec3::dist(g.point_position(&a), g.point_position(&b));
        let d = fm.surface_distance(&mut ws, &a, &b).unwrap();
        assert!((d - exact).abs() < 1e-12, "{a:?} -> {b:?}: {d} vs {exact}");
        let free = surface_distance(&g, &a, &b).unwrap();
        assert_eq!(free, d);
    }
}

#[test]
fn surface_distance_of_a_point_to_itself_is_zero() {
    let s = primitives::icosphere(2);
    for p in [face_point(17, [0.3, 0.3, 0.4]), SurfacePoint::Vertex(5)] {
        assert_eq!(surface_distance(&s, &p, &p).unwrap(), 0.0);
    }
}

#[test]
fn surface_distance_at_vertices_matches_vertex_marching() {
    let s = primitives::icosphere(3);
    let fm = FastMarching::new(&s);
    let full = fm.distances(&[SurfacePoint::Vertex(4)], None).unwrap();
    let mut ws = fm.workspace();
    for v in [0u32, 100, 641] {
        let d = fm
            .surface_distance(&mut ws, &SurfacePoint::Vertex(4), &SurfacePoint::Vertex(v))
            .unwrap();
        assert_eq!(d, full[v as usize]);
        // a face point sitting on that vertex gives the same value
        let f = s.topology().vertex_faces(v as usize)[0];
        let k = s.faces()[f as usize].iter().position(|&c| c == v).unwrap();
        let mut bary = [0.0; 3];
        bary[k] = 1.0;
        let d2 = fm
            .surface_distance(&mut ws, &SurfacePoint::Vertex(4), &face_point(f, bary))
            .unwrap();
        assert!((d2 - d).abs() < 1e-12);
    }
}

#[test]
fn surface_distance_on_the_sphere_approximates_the_great_circle() {
    let s = primitives::icosphere(4);
    let fm = FastMarching::new(&s);
    let mut ws = fm.workspace();
    let a = face_point(10, [0.2, 0.5, 0.3]);
    let targets: Vec<SurfacePoint> = (0..40)
        .map(|k| face_point(k * 127 % s.n_faces() as u32, [0.25, 0.35, 0.4]))
        .collect();
    let batch = fm.surface_distances(&mut ws, &a, &targets).unwrap();
    let pa = s.point_position(&a);
    let pa = vec3::scale(pa, 1.0 / vec3::norm(pa));
    for (b, d) in targets.iter().zip(&batch) {
        let pb = s.point_position(b);
        let pb = vec3::scale(pb, 1.0 / vec3::norm(pb));
        let exact = vec3::dot(pa, pb).clamp(-1.0, 1.0).acos();
        // the polyhedral surface is inscribed; fast marching adds a first-order error
        assert!((d - exact).abs() < 0.03 * exact.max(0.1), "{d} vs {exact}");
        // batched = one-by-one
        let single = fm.surface_distance(&mut ws, &a, b).unwrap();
        assert!((single - d).abs() < 1e-12, "{single} vs {d}");
    }
    let free = surface_distances(&s, &a, &targets).unwrap();
    assert_eq!(free, batch);
}

#[test]
fn surface_distance_between_components_is_infinite_and_bad_points_are_errors() {
    let a = primitives::icosphere(1);
    let b = primitives::icosphere(1)
        .map_positions(|p| [p[0] + 3.0, p[1], p[2]])
        .unwrap();
    let u = primitives::disjoint_union(&[&a, &b]);
    let far = face_point(a.n_faces() as u32 + 3, [0.3, 0.3, 0.4]);
    assert_eq!(
        surface_distance(&u, &SurfacePoint::Vertex(0), &far).unwrap(),
        f64::INFINITY
    );
    assert!(matches!(
        surface_distance(
            &u,
            &SurfacePoint::Vertex(0),
            &face_point(0, [0.5, 0.5, 0.5])
        ),
        Err(GeodesicError::InvalidBarycentric { index: 1, .. })
    ));
    assert!(matches!(
        surface_distances(
            &u,
            &SurfacePoint::Vertex(0),
            &[SurfacePoint::Vertex(1), SurfacePoint::Vertex(999)]
        ),
        Err(GeodesicError::VertexOutOfRange { index: 2, .. })
    ));
}

#[test]
fn farthest_point_sampling_is_deterministic_distinct_and_spread() {
    let s = primitives::icosphere(3);
    let k = 32;
    let a = farthest_point_sampling(&s, k, 0).unwrap();
    let b = farthest_point_sampling(&s, k, 0).unwrap();
    assert_eq!(a, b);
    assert_eq!(a[0], 0);
    let mut sorted = a.clone();
    sorted.sort_unstable();
    sorted.dedup();
    assert_eq!(sorted.len(), k);
    // the second sample is the (fast-marching) farthest vertex from the first: the antipode
    let p0 = s.positions()[0];
    let p1 = s.positions()[a[1] as usize];
    assert!(vec3::dot(p0, p1) < -0.999, "{p1:?}");
    // each new sample is the farthest from the previous ones, so the covering radius shrinks:
    // compare with a from-scratch multi-source march
    let fm = FastMarching::new(&s);
    let mut prev = f64::INFINITY;
    for m in [2, 8, 32] {
        let srcs: Vec<SurfacePoint> = a[..m].iter().map(|&v| SurfacePoint::Vertex(v)).collect();
        let d = fm.distances(&srcs, None).unwrap();
        let cover = d.iter().cloned().fold(0.0, f64::max);
        assert!(cover < prev);
        prev = cover;
    }
    // 32 well-spread points on the unit sphere cover it within ~0.45 (the best possible is ≈ 0.37)
    assert!(prev < 0.5, "covering radius {prev}");
}

#[test]
fn farthest_point_sampling_visits_every_component_first() {
    let a = primitives::icosphere(1);
    let b = primitives::grid(3, 3, 1.0)
        .map_positions(|p| [p[0] + 5.0, p[1], p[2]])
        .unwrap();
    let c = primitives::icosphere(0)
        .map_positions(|p| [p[0] - 5.0, p[1], p[2]])
        .unwrap();
    let u = primitives::disjoint_union(&[&a, &b, &c]);
    let (labels, n) = u.components();
    assert_eq!(n, 3);
    let samples = farthest_point_sampling(&u, 5, 0).unwrap();
    let mut comps: Vec<u32> = samples[..3].iter().map(|&v| labels[v as usize]).collect();
    comps.sort_unstable();
    assert_eq!(comps, vec![0, 1, 2]);
}

#[test]
fn farthest_point_sampling_rejects_bad_arguments() {
    let s = primitives::icosphere(0);
    assert!(matches!(
        farthest_point_sampling(&s, 13, 0),
        Err(GeodesicError::TooManySamples { .. })
    ));
    assert!(matches!(
        farthest_point_sampling(&s, 3, 12),
        Err(GeodesicError::VertexOutOfRange { .. })
    ));
    assert_eq!(
        farthest_point_sampling(&s, 0, 0).unwrap(),
        Vec::<u32>::new()
    );
    // all vertices: a permutation
    let mut all = farthest_point_sampling(&s, 12, 3).unwrap();
    all.sort_unstable();
    assert_eq!(all, (0..12).collect::<Vec<u32>>());
    // duplicated vertex positions do not make a sample repeat
    let mut pos = s.positions().to_vec();
    pos.push(pos[0]);
    let dup = TriMesh::new(pos, s.faces().to_vec()).unwrap();
    let mut all = farthest_point_sampling(&dup, 13, 0).unwrap();
    all.sort_unstable();
    assert_eq!(all, (0..13).collect::<Vec<u32>>());
}

#[test]
fn stopped_multi_target_distances_equal_single_queries() {
    let m = meshio::primitives::icosphere(3);
    let fm = geodesics::FastMarching::new(&m);
    let mut ws = fm.workspace();
    let src = meshio::SurfacePoint::Face {
        face: 7,
        bary: [0.2, 0.3, 0.5],
    };
    let targets = vec![
        meshio::SurfacePoint::Vertex(100),
        meshio::SurfacePoint::Face {
            face: 300,
            bary: [0.6, 0.2, 0.2],
        },
        meshio::SurfacePoint::Face {
            face: 7,
            bary: [0.5, 0.5, 0.0],
        },
    ];
    let many = fm
        .surface_distances_stopped(&mut ws, &src, &targets)
        .unwrap();
    for (t, d) in targets.iter().zip(&many) {
        let single = fm.surface_distance(&mut ws, &src, t).unwrap();
        assert!(
            (single - d).abs() <= 1e-12 * single.max(1.0),
            "{single} vs {d}"
        );
    }
}

#[test]
fn stopped_distances_are_those_of_the_full_march_whatever_the_other_targets() {
    // an irregular sphere (vertices moved tangentially and radially), on which the march
    // reopens accepted vertices: a target's value must not depend on where the march stops
    let base = meshio::primitives::icosphere(4);
    let mut s = 99u64;
    let mut r = || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let pos: Vec<[f64; 3]> = base
        .positions()
        .iter()
        .map(|p| {
            let f = 1.0 + 0.08 * r();
            [
                p[0] * f + 0.02 * r(),
                p[1] * f + 0.02 * r(),
                p[2] * f + 0.02 * r(),
            ]
        })
        .collect();
    let m = meshio::TriMesh::new(pos, base.faces().to_vec()).unwrap();
    let fm = geodesics::FastMarching::new(&m);
    let mut ws = fm.workspace();
    let nv = m.n_vertices() as u32;
    let nf = m.n_faces() as u32;
    let mut reopened = 0;
    for q in 0..10u32 {
        let src = meshio::SurfacePoint::Face {
            face: (q * 97) % nf,
            bary: [0.2, 0.3, 0.5],
        };
        // every 11th vertex alone, and three points together
        let all: Vec<meshio::SurfacePoint> = (0..nv)
            .step_by(11)
            .map(meshio::SurfacePoint::Vertex)
            .collect();
        let full_all = fm.surface_distances(&mut ws, &src, &all).unwrap();
        reopened += ws.reopened();
        for (t, f) in all.iter().zip(&full_all) {
            let alone = fm
                .surface_distances_stopped(&mut ws, &src, std::slice::from_ref(t))
                .unwrap()[0];
            assert_eq!(alone.to_bits(), f.to_bits(), "source {q}, target {t:?}");
        }
        let targets = vec![
            meshio::SurfacePoint::Vertex((q * 13 + 5) % nv),
            meshio::SurfacePoint::Face {
                face: (q * 331 + 17) % nf,
                bary: [0.6, 0.2, 0.2],
            },
            meshio::SurfacePoint::Vertex((q * 211 + 3) % nv),
        ];
        let full = fm.surface_distances(&mut ws, &src, &targets).unwrap();
        let together = fm
            .surface_distances_stopped(&mut ws, &src, &targets)
            .unwrap();
        for k in 0..targets.len() {
            assert_eq!(
                together[k].to_bits(),
                full[k].to_bits(),
                "source {q}, target {k}"
            );
        }
    }
    assert!(
        reopened > 0,
        "the mesh should make the march reopen vertices"
    );
}
