//! Fast marching: exactness on planar meshes, convergence on the sphere, sources, radius,
//! components, determinism, errors.

use geodesics::{FastMarching, FmmOptions, GeodesicError, UpdateRule, distances};
use meshio::{SurfacePoint, TriMesh, primitives, vec3};

fn euclid(a: [f64; 3], b: [f64; 3]) -> f64 {
    vec3::dist(a, b)
}

/// A flat grid with interior vertices jittered in the plane (deterministic LCG), which gives
/// many obtuse triangles.
fn jittered_grid(n: usize, amount: f64) -> TriMesh {
    let g = primitives::grid(n, n, 1.0);
    let h = 1.0 / n as f64;
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut rnd = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        ((state >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    let pos: Vec<[f64; 3]> = g
        .positions()
        .iter()
        .map(|&p| {
            let interior = p[0] > 1e-9 && p[0] < 1.0 - 1e-9 && p[1] > 1e-9 && p[1] < 1.0 - 1e-9;
            let (dx, dy) = (rnd() * amount * h, rnd() * amount * h);
            if interior {
                [p[0] + dx, p[1] + dy, 0.0]
            } else {
                p
            }
        })
        .collect();
    TriMesh::new(pos, g.faces().to_vec()).unwrap()
}

fn relative_errors(d: &[f64], exact: &[f64]) -> Vec<f64> {
    d.iter()
        .zip(exact)
        .filter(|(_, e)| **e > 1e-12)
        .map(|(a, e)| (a - e).abs() / e)
        .collect()
}

#[test]
fn flat_grid_vertex_source_is_exact() {
    let g = primitives::grid(20, 20, 1.0);
    for src in [0u32, 220, 37] {
        let d = distances(&g, &[SurfacePoint::Vertex(src)], None).unwrap();
        let p0 = g.positions()[src as usize];
        for (v, p) in g.positions().iter().enumerate() {
            let e = euclid(p0, *p);
            assert!((d[v] - e).abs() < 1e-12, "src {src} v {v}: {} vs {e}", d[v]);
        }
    }
}

#[test]
fn flat_grid_face_source_is_exact() {
    let g = primitives::grid(16, 16, 2.0);
    let fm = FastMarching::new(&g);
    for (face, bary) in [
        (0u32, [0.2, 0.3, 0.5]),
        (301, [0.6, 0.3, 0.1]),
        (140, [1.0, 0.0, 0.0]),
    ] {
        let s = SurfacePoint::Face { face, bary };
        let x = g.point_position(&s);
        let d = fm.distances(&[s], None).unwrap();
        for (v, p) in g.positions().iter().enumerate() {
            assert!((d[v] - euclid(x, *p)).abs() < 1e-12, "face {face} v {v}");
        }
    }
}

fn jittered_errors(options: FmmOptions) -> (usize, usize, f64, f64) {
    let g = jittered_grid(24, 0.3);
    for f in 0..g.n_faces() {
        assert!(
            g.face_normal(f)[2] > 0.0,
            "face {f} flipped: not a planar embedding"
        );
    }
    let fm = FastMarching::with_options(&g, options);
    let (obtuse, unfolded) = fm.obtuse_stats();
    let src = 12 * 25 + 12;
    let p0 = g.positions()[src];
    let exact: Vec<f64> = g.positions().iter().map(|p| euclid(p0, *p)).collect();
    let d = fm
        .distances(&[SurfacePoint::Vertex(src as u32)], None)
        .unwrap();
    // fast marching paths are never shorter than the straight line on a planar mesh
    for (a, e) in d.iter().zip(&exact) {
        assert!(*a >= e - 1e-12);
    }
    let rel = relative_errors(&d, &exact);
    let mean = rel.iter().sum::<f64>() / rel.len() as f64;
    let max = rel.iter().cloned().fold(0.0, f64::max);
    (obtuse, unfolded, mean, max)
}

#[test]
fn jittered_flat_grid_is_exact_with_obtuse_unfolding() {
    let (obtuse, unfolded, mean, max) = jittered_errors(FmmOptions::default());
    eprintln!(
        "jittered grid: {obtuse} obtuse, {unfolded} unfolded, mean rel {mean:.3e}, max rel {max:.3e}"
    );
    assert!(
        obtuse > 100,
        "the jitter must create obtuse triangles ({obtuse})"
    );
    assert!(
        unfolded * 10 >= obtuse * 9,
        "{unfolded} of {obtuse} unfolded"
    );
    assert!(max < 1e-12, "max relative error {max}");
    // the one-pass method without any obtuse treatment is not exact here; the unfolding alone
    // (one pass) or the reopening alone each repair it
    let plain = FmmOptions {
        unfold_obtuse: false,
        reopen: false,
        ..FmmOptions::default()
    };
    let (_, _, mean_plain, _) = jittered_errors(plain);
    let split = FmmOptions {
        reopen: false,
        ..FmmOptions::default()
    };
    let (_, _, mean_split, _) = jittered_errors(split);
    let reopen_only = FmmOptions {
        unfold_obtuse: false,
        ..FmmOptions::default()
    };
    let (_, _, _, max_reopen) = jittered_errors(reopen_only);
    eprintln!(
        "one-pass: mean rel {mean_plain:.3e} without unfolding, {mean_split:.3e} with; \
         reopening without unfolding: max rel {max_reopen:.3e}"
    );
    assert!(mean_plain > 1e-4, "{mean_plain}");
    assert!(mean_split < 1e-12, "{mean_split}");
    assert!(max_reopen < 1e-12, "{max_reopen}");
}

#[test]
fn plane_wave_rule_is_first_order_accurate_on_flat_grid() {
    let g = primitives::grid(30, 30, 1.0);
    let opts = FmmOptions {
        update: UpdateRule::PlaneWave,
        ..FmmOptions::default()
    };
    let fm = FastMarching::with_options(&g, opts);
    let src = 15 * 31 + 15;
    let p0 = g.positions()[src];
    let exact: Vec<f64> = g.positions().iter().map(|p| euclid(p0, *p)).collect();
    let d = fm
        .distances(&[SurfacePoint::Vertex(src as u32)], None)
        .unwrap();
    let rel = relative_errors(&d, &exact);
    let mean = rel.iter().sum::<f64>() / rel.len() as f64;
    assert!(mean < 0.03, "plane wave mean relative error {mean}");
    // and clearly worse than the point-source rule, which is exact here
    assert!(mean > 1e-4);
}

fn sphere_errors(subdiv: u32, rule: UpdateRule) -> (f64, f64) {
    let s = primitives::icosphere(subdiv);
    let opts = FmmOptions {
        update: rule,
        ..FmmOptions::default()
    };
    let fm = FastMarching::with_options(&s, opts);
    let d = fm.distances(&[SurfacePoint::Vertex(0)], None).unwrap();
    let p0 = s.positions()[0];
    let mut sum = 0.0;
    let mut max: f64 = 0.0;
    for (v, p) in s.positions().iter().enumerate() {
        let exact = vec3::dot(p0, *p).clamp(-1.0, 1.0).acos();
        let e = (d[v] - exact).abs();
        sum += e;
        max = max.max(e);
    }
    (sum / s.n_vertices() as f64, max)
}

#[test]
fn sphere_error_shrinks_under_refinement() {
    let errs: Vec<(f64, f64)> = (2..=5)
        .map(|k| sphere_errors(k, UpdateRule::PointSource))
        .collect();
    for w in errs.windows(2) {
        // first-order convergence (halving the edge length about halves the error; the
        // largest errors sit at the antipode, the cut locus where all geodesics meet)
        assert!(w[1].0 < 0.55 * w[0].0, "{errs:?}");
        assert!(w[1].1 < 0.65 * w[0].1, "{errs:?}");
    }
    // at 10242 vertices (mean edge ≈ 0.038) the mean error is ≈ 0.1 % of the mean distance
    assert!(errs[3].0 < 4e-3, "{errs:?}");
    assert!(errs[3].1 < 3e-2, "{errs:?}");
}

#[test]
fn sphere_plane_wave_also_converges() {
    // the plane wave converges more slowly (≈ h^0.6 here) and is less accurate than the point
    // source at every level
    let e2 = sphere_errors(2, UpdateRule::PlaneWave);
    let e5 = sphere_errors(5, UpdateRule::PlaneWave);
    assert!(e5.0 < 0.45 * e2.0, "{e2:?} {e5:?}");
    assert!(e5.1 < 0.4 * e2.1, "{e2:?} {e5:?}");
    assert!(sphere_errors(5, UpdateRule::PointSource).0 < 0.5 * e5.0);
}

#[test]
fn multi_source_is_min_of_single_sources() {
    let s = primitives::icosphere(3);
    let fm = FastMarching::new(&s);
    let srcs = [
        SurfacePoint::Vertex(3),
        SurfacePoint::Vertex(400),
        SurfacePoint::Face {
            face: 77,
            bary: [0.1, 0.6, 0.3],
        },
    ];
    let multi = fm.distances(&srcs, None).unwrap();
    let singles = fm.par_distances(&srcs, None).unwrap();
    let mut worst: f64 = 0.0;
    for v in 0..s.n_vertices() {
        let m = singles.iter().map(|d| d[v]).fold(f64::INFINITY, f64::min);
        worst = worst.max((multi[v] - m).abs());
    }
    eprintln!("multi-source vs min of singles: max difference {worst:.3e}");
    for v in 0..s.n_vertices() {
        let m = singles.iter().map(|d| d[v]).fold(f64::INFINITY, f64::min);
        // triangle updates never mix two sources' fronts, so the fields agree to rounding
        assert!((multi[v] - m).abs() < 1e-12, "v {v}: {} vs {m}", multi[v]);
    }
}

#[test]
fn surface_point_at_vertex_equals_vertex_source() {
    let s = primitives::icosphere(3);
    let fm = FastMarching::new(&s);
    for f in [0u32, 500, 1279] {
        let t = s.faces()[f as usize];
        for k in 0..3 {
            let mut bary = [0.0; 3];
            bary[k] = 1.0;
            let a = fm
                .distances(&[SurfacePoint::Face { face: f, bary }], None)
                .unwrap();
            let b = fm.distances(&[SurfacePoint::Vertex(t[k])], None).unwrap();
            for v in 0..s.n_vertices() {
                assert!((a[v] - b[v]).abs() < 1e-12, "face {f} corner {k} v {v}");
            }
        }
    }
}

#[test]
fn radius_limited_march_matches_full_march_inside_and_is_infinite_outside() {
    let s = primitives::icosphere(4);
    let fm = FastMarching::new(&s);
    let full = fm.distances(&[SurfacePoint::Vertex(10)], None).unwrap();
    let mut ws = fm.workspace();
    for r in [0.0, 0.05, 0.4, 1.5] {
        fm.march(&mut ws, &[SurfacePoint::Vertex(10)], Some(r))
            .unwrap();
        let part = ws.to_vec();
        for v in 0..s.n_vertices() {
            if full[v] <= r {
                assert_eq!(part[v], full[v]);
            } else {
                assert_eq!(part[v], f64::INFINITY);
            }
        }
        let inside = full.iter().filter(|d| **d <= r).count();
        assert_eq!(ws.visited().len(), inside);
    }
}

#[test]
fn workspace_reuse_gives_identical_results() {
    let s = primitives::icosphere(3);
    let fm = FastMarching::new(&s);
    let mut ws = fm.workspace();
    let srcs = [SurfacePoint::Vertex(1), SurfacePoint::Vertex(600)];
    fm.march(&mut ws, &srcs[..1], Some(0.7)).unwrap();
    fm.march(&mut ws, &srcs[1..], None).unwrap();
    let reused = ws.to_vec();
    let fresh = fm.distances(&srcs[1..], None).unwrap();
    assert_eq!(reused, fresh);
}

#[test]
fn results_are_deterministic_and_parallel_equals_serial() {
    let s = primitives::torus(2.0, 0.7, 40, 20);
    let fm = FastMarching::new(&s);
    let srcs: Vec<SurfacePoint> = (0..8).map(|k| SurfacePoint::Vertex(k * 97)).collect();
    let par = fm.par_distances(&srcs, None).unwrap();
    for (k, src) in srcs.iter().enumerate() {
        let a = fm.distances(std::slice::from_ref(src), None).unwrap();
        let b = distances(&s, std::slice::from_ref(src), None).unwrap();
        assert_eq!(a, par[k]);
        assert_eq!(a, b);
    }
}

#[test]
fn unreachable_components_are_infinite() {
    let a = primitives::icosphere(1);
    let b = primitives::grid(3, 3, 1.0)
        .map_positions(|p| [p[0] + 5.0, p[1], p[2]])
        .unwrap();
    let u = primitives::disjoint_union(&[&a, &b]);
    let d = distances(&u, &[SurfacePoint::Vertex(0)], None).unwrap();
    for v in 0..u.n_vertices() {
        if v < a.n_vertices() {
            assert!(d[v].is_finite());
        } else {
            assert_eq!(d[v], f64::INFINITY);
        }
    }
    // a vertex in no face reaches only itself
    let mut pos = a.positions().to_vec();
    pos.push([9.0, 9.0, 9.0]);
    let lone = TriMesh::new(pos, a.faces().to_vec()).unwrap();
    let iso = lone.n_vertices() as u32 - 1;
    let d = distances(&lone, &[SurfacePoint::Vertex(iso)], None).unwrap();
    assert_eq!(d[iso as usize], 0.0);
    assert!(d[..iso as usize].iter().all(|x| x.is_infinite()));
}

#[test]
fn meshes_with_boundary_and_degenerate_faces_do_not_break() {
    // a grid with one degenerate (repeated-vertex) face and one zero-area face appended
    let g = primitives::grid(6, 6, 1.0);
    let mut faces = g.faces().to_vec();
    faces.push([3, 3, 10]);
    faces.push([0, 1, 2]); // collinear vertices along the bottom edge: zero area
    let m = TriMesh::new(g.positions().to_vec(), faces).unwrap();
    let d = distances(&m, &[SurfacePoint::Vertex(0)], None).unwrap();
    for (v, p) in m.positions().iter().enumerate() {
        assert!((d[v] - euclid(m.positions()[0], *p)).abs() < 1e-12);
    }
}

#[test]
fn bad_input_gives_typed_errors() {
    let s = primitives::icosphere(1);
    let n = s.n_vertices();
    let nf = s.n_faces();
    assert_eq!(
        distances(
            &s,
            &[SurfacePoint::Vertex(0), SurfacePoint::Vertex(n as u32)],
            None
        ),
        Err(GeodesicError::VertexOutOfRange {
            index: 1,
            vertex: n as u32,
            n_vertices: n
        })
    );
    assert!(matches!(
        distances(
            &s,
            &[SurfacePoint::Face {
                face: nf as u32,
                bary: [1.0, 0.0, 0.0]
            }],
            None
        ),
        Err(GeodesicError::FaceOutOfRange { index: 0, .. })
    ));
    for bary in [[0.5, 0.6, 0.0], [f64::NAN, 0.5, 0.5], [1.2, -0.2, 0.0]] {
        assert!(matches!(
            distances(&s, &[SurfacePoint::Face { face: 0, bary }], None),
            Err(GeodesicError::InvalidBarycentric { .. })
        ));
    }
    assert_eq!(distances(&s, &[], None), Err(GeodesicError::NoSources));
    for r in [-1.0, f64::NAN] {
        assert!(matches!(
            distances(&s, &[SurfacePoint::Vertex(0)], Some(r)),
            Err(GeodesicError::InvalidRadius { .. })
        ));
    }
    assert!(distances(&s, &[SurfacePoint::Vertex(0)], Some(f64::INFINITY)).is_ok());
}

#[test]
fn a_workspace_from_another_mesh_is_refitted_not_a_panic() {
    let small = primitives::icosphere(1);
    let large = primitives::icosphere(3);
    let fs = FastMarching::new(&small);
    let fl = FastMarching::new(&large);
    let mut ws = fs.workspace();
    fl.march(&mut ws, &[SurfacePoint::Vertex(600)], None)
        .unwrap();
    assert_eq!(
        ws.to_vec(),
        fl.distances(&[SurfacePoint::Vertex(600)], None).unwrap()
    );
    let d = fl
        .surface_distance(
            &mut fs.workspace(),
            &SurfacePoint::Vertex(0),
            &SurfacePoint::Vertex(600),
        )
        .unwrap();
    assert!(d.is_finite());
}
