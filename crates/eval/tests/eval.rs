//! Errors, curves and map quality on meshes with known geodesics.

use eval::{Curve, Evaluator, Picked, Summary, evaluate_pair, map_quality, svg, vertex_coverage};
use meshio::{Correspondence, SurfacePoint, primitives};

#[test]
fn errors_on_a_flat_grid_are_euclidean_over_sqrt_area() {
    // 2 × 2 square: area 4, geodesic = Euclidean; fast marching is exact along grid lines
    let g = primitives::grid(8, 8, 2.0);
    let ev = Evaluator::new(&g);
    assert!((ev.sqrt_area() - 2.0).abs() < 1e-14);
    let truth = vec![SurfacePoint::Vertex(0), SurfacePoint::Vertex(0)];
    let pred = vec![SurfacePoint::Vertex(8), SurfacePoint::Vertex(0)]; // (2, 0) and itself
    let e = ev.errors(&pred, &truth).unwrap();
    assert!((e[0] - 1.0).abs() < 1e-12, "{}", e[0]);
    assert_eq!(e[1], 0.0);
}

#[test]
fn sub_vertex_points_are_scored_between_vertices() {
    let g = primitives::grid(8, 8, 2.0);
    let ev = Evaluator::new(&g);
    // a point halfway along the first grid edge, from vertex 0: 0.125 / 2
    let f = g.topology().vertex_faces(0)[0];
    let t = g.faces()[f as usize];
    let mut bary = [0.0; 3];
    let k0 = t.iter().position(|&v| v == 0).unwrap();
    let k1 = t.iter().position(|&v| v == 1).unwrap();
    bary[k0] = 0.5;
    bary[k1] = 0.5;
    let p = SurfacePoint::Face { face: f, bary };
    let e = ev.errors(&[p], &[SurfacePoint::Vertex(0)]).unwrap();
    assert!((e[0] - 0.0625).abs() < 1e-12, "{}", e[0]);
}

#[test]
fn sphere_errors_match_great_circle_distance() {
    let s = primitives::icosphere(4);
    let ev = Evaluator::new(&s);
    let p = s.positions();
    let truth: Vec<SurfacePoint> = (0..40).map(SurfacePoint::Vertex).collect();
    let pred: Vec<SurfacePoint> = (0..40).map(|v| SurfacePoint::Vertex(v + 500)).collect();
    let e = ev.errors(&pred, &truth).unwrap();
    for v in 0..40usize {
        let exact = meshio::vec3::dot(p[v], p[v + 500]).clamp(-1.0, 1.0).acos() / ev.sqrt_area();
        assert!(
            (e[v] - exact).abs() < 0.02 * exact + 1e-3,
            "{} vs {exact}",
            e[v]
        );
    }
}

#[test]
fn curves_are_monotone_and_exact_on_known_errors() {
    let e = vec![0.0, 0.01, 0.02, 0.2, 0.3];
    let c = Curve::new(&e, 0.25, 0.005);
    assert_eq!(c.thresholds.len(), 51);
    assert_eq!(c.fraction[0], 0.2);
    assert_eq!(c.fraction[2], 0.4); // t = 0.01
    assert_eq!(c.fraction[4], 0.6); // t = 0.02
    assert_eq!(*c.fraction.last().unwrap(), 0.8);
    assert!(c.fraction.windows(2).all(|w| w[0] <= w[1]));
    let s = Summary::new(&e);
    assert!((s.mean - 0.106).abs() < 1e-15);
    assert_eq!(s.median, 0.02);
    assert_eq!(s.fine_curve.thresholds.len(), 101);
    assert!((Curve::new(&[0.0; 4], 0.1, 0.01).auc() - 1.0).abs() < 1e-15);
}

#[test]
fn soft_map_error_is_the_weighted_mean_of_distances() {
    let g = primitives::grid(8, 8, 2.0);
    let ev = Evaluator::new(&g);
    // mass split 3:1 between the truth itself and a vertex at distance 2 → 0.5 · 2 / 2 ... :
    let w = vec![vec![(0u32, 3.0), (8u32, 1.0)]];
    let e = ev.soft_errors(&w, &[SurfacePoint::Vertex(0)]).unwrap();
    assert!((e[0] - 0.25 * 2.0 / 2.0).abs() < 1e-12, "{}", e[0]);
    assert!(
        ev.soft_errors(&[vec![]], &[SurfacePoint::Vertex(0)])
            .is_err()
    );
}

#[test]
fn identity_map_has_full_coverage_no_distortion_and_exact_round_trip() {
    let s = primitives::icosphere(2);
    let id: Vec<u32> = (0..s.n_vertices() as u32).collect();
    let q = map_quality(&s, &s, &id, Some(&id)).unwrap();
    assert_eq!(q.coverage_vertices, 1.0);
    assert!((q.coverage_area - 1.0).abs() < 1e-14);
    assert!(q.edge_distortion < 1e-14);
    assert_eq!(q.bijectivity, Some(0.0));
    let constant = vec![0u32; s.n_vertices()];
    let q = map_quality(&s, &s, &constant, None).unwrap();
    assert_eq!(q.coverage_vertices, 1.0 / s.n_vertices() as f64);
    assert!((q.edge_distortion - 1.0).abs() < 1e-14);
    assert!(map_quality(&s, &s, &id[1..], None).is_err());
}

#[test]
fn symmetric_truth_is_picked_when_it_is_better() {
    let s = primitives::icosphere(2);
    let n = s.n_vertices() as u32;
    // the map sends every vertex to its antipode; the "symmetric" truth is the antipode too
    let p = s.positions().to_vec();
    let antipode: Vec<u32> = (0..n)
        .map(|v| {
            (0..n)
                .min_by(|&a, &b| {
                    let d = |w: u32| {
                        meshio::vec3::dist(p[w as usize], meshio::vec3::scale(p[v as usize], -1.0))
                    };
                    d(a).total_cmp(&d(b))
                })
                .unwrap()
        })
        .collect();
    let map: Vec<SurfacePoint> = antipode.iter().map(|&v| SurfacePoint::Vertex(v)).collect();
    let gt = meshio::gt::identity(n as usize, n as usize).unwrap();
    let sym = Correspondence {
        source: gt.source.clone(),
        target: map.clone(),
    };
    let ev = Evaluator::new(&s);
    let r = evaluate_pair(&ev, &s, &map, &gt, Some(&sym)).unwrap();
    assert_eq!(r.picked, Picked::Symmetric);
    assert_eq!(r.best_mean, 0.0);
    assert!(r.direct.mean > 0.25, "antipodes are far: {}", r.direct.mean);
    let svg = svg::curves("test", &[("direct".into(), &r.direct.curve)]);
    assert!(svg.starts_with("<svg") && svg.contains("polyline"));
    let table = eval::markdown_table(&[("a".into(), &r), ("b".into(), &r)]);
    assert!(table.contains("average (2 rows)"));
}

#[test]
fn vertex_coverage_counts_distinct_images_in_range() {
    assert_eq!(vertex_coverage(&[0, 1, 1, 3], 4), 0.75);
    assert_eq!(
        vertex_coverage(&[2, 2, 9], 4),
        0.25,
        "out-of-range entries are ignored"
    );
    assert_eq!(vertex_coverage(&[], 0), 0.0);
}
