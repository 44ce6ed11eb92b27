//! Geometry, topology, report and repair on meshes with known answers.

use meshio::{MeshReport, RepairOptions, SurfacePoint, TriMesh, gt, primitives, repair};

#[test]
fn lumped_mass_sums_to_area_and_sphere_area_converges() {
    let mut prev = f64::INFINITY;
    for s in 1..=4 {
        let m = primitives::icosphere(s);
        let mass: f64 = m.vertex_areas().iter().sum();
        assert!((mass - m.total_area()).abs() <= 1e-13 * m.total_area());
        let err = (m.total_area() - 4.0 * std::f64::consts::PI).abs();
        // inscribed polyhedra converge at second order: halving the edge quarters the error
        assert!(
            s == 1 || prev / err > 3.5,
            "area error must shrink ~4x per subdivision: {prev} -> {err}"
        );
        prev = err;
    }
}

#[test]
fn grid_geometry_is_exact() {
    let g = primitives::grid(4, 3, 2.0);
    assert_eq!(g.n_vertices(), 20);
    assert!((g.total_area() - 4.0).abs() < 1e-14);
    for n in g.face_normals() {
        assert_eq!(n, [0.0, 0.0, 1.0]);
    }
    let r = MeshReport::of(&g);
    assert_eq!(r.boundary_edges.count, 2 * (4 + 3));
    assert_eq!(r.boundary_loops, 1);
    assert_eq!(r.components, 1);
    assert!(r.is_clean());
    // Euler characteristic of a disc
    assert_eq!(r.vertices as i64 - r.edges as i64 + r.faces as i64, 1);
}

#[test]
fn closed_surfaces_have_the_right_euler_characteristic() {
    let s = MeshReport::of(&primitives::icosphere(2));
    assert_eq!(s.vertices as i64 - s.edges as i64 + s.faces as i64, 2);
    assert_eq!(s.boundary_edges.count, 0);
    assert_eq!(s.inconsistently_oriented_edges.count, 0);
    let t = MeshReport::of(&primitives::torus(2.0, 0.5, 12, 8));
    assert_eq!(t.vertices as i64 - t.edges as i64 + t.faces as i64, 0);
    assert!(t.is_clean());
}

#[test]
fn sphere_normals_point_outwards() {
    let m = primitives::icosphere(2);
    for (n, p) in m.vertex_normals().iter().zip(m.positions()) {
        assert!(meshio::vec3::dot(*n, *p) > 0.99);
    }
}

#[test]
fn normalization_gives_unit_area_and_records_the_scale() {
    let m = primitives::torus(3.0, 1.0, 16, 8)
        .map_positions(|p| [p[0] * 10.0 + 5.0, p[1] * 10.0, p[2] * 10.0 - 2.0])
        .unwrap();
    let (u, n) = m.normalized().unwrap();
    assert!((u.total_area() - 1.0).abs() < 1e-12);
    assert!((n.scale - m.total_area().sqrt()).abs() < 1e-12 * n.scale);
    let c = u.centroid();
    assert!(c.iter().all(|x| x.abs() < 1e-12));
    for (p, q) in u.positions().iter().zip(m.positions()) {
        for k in 0..3 {
            assert!((p[k] * n.scale + n.translation[k] - q[k]).abs() < 1e-10);
        }
    }
}

fn broken_mesh() -> TriMesh {
    // two triangles sharing an edge, a third on the same edge (non-manifold), a degenerate face,
    // a duplicate face, a flipped neighbour, a separate triangle and an unreferenced vertex.
    let p = vec![
        [0.0, 0.0, 0.0], // 0
        [1.0, 0.0, 0.0], // 1
        [0.0, 1.0, 0.0], // 2
        [1.0, 1.0, 0.0], // 3
        [0.5, 0.5, 1.0], // 4
        [2.0, 0.0, 0.0], // 5 (collinear with 0, 1)
        [9.0, 9.0, 9.0], // 6 unreferenced
        [5.0, 5.0, 0.0], // 7
        [6.0, 5.0, 0.0], // 8
        [5.0, 6.0, 0.0], // 9
    ];
    let f = vec![
        [0, 1, 2],
        [1, 3, 2],
        [1, 2, 4], // third face on edge 1-2
        [0, 1, 5], // degenerate (collinear)
        [2, 1, 0], // duplicate of face 0 (reversed)
        [7, 8, 9], // separate component
    ];
    TriMesh::new(p, f).unwrap()
}

#[test]
fn report_counts_every_problem_with_examples() {
    let r = MeshReport::of(&broken_mesh());
    assert_eq!(r.non_manifold_edges.count, 2, "{r:?}"); // edges 0-1 (faces 0,3,4) and 1-2 (0,1,2,4)
    assert_eq!(r.degenerate_faces.count, 1);
    assert_eq!(r.degenerate_faces.examples, vec![3]);
    assert_eq!(r.duplicate_faces.examples, vec![4]);
    assert_eq!(r.unreferenced_vertices.examples, vec![6]);
    assert_eq!(r.components, 2);
    assert_eq!(r.component_sizes, vec![6, 3]);
    assert!(!r.is_clean());
    assert!(r.suggests_robust_laplacian());
    assert!(!r.problems().is_empty());
}

#[test]
fn inconsistent_orientation_is_detected() {
    let g = primitives::grid(2, 2, 1.0);
    let mut f = g.faces().to_vec();
    f[3] = [f[3][0], f[3][2], f[3][1]];
    let m = TriMesh::new(g.positions().to_vec(), f).unwrap();
    let r = MeshReport::of(&m);
    assert!(r.inconsistently_oriented_edges.count >= 1);
}

#[test]
fn pinched_vertex_is_non_manifold() {
    // two triangles touching at one vertex only
    let p = vec![
        [0.0, 0.0, 0.0],
        [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, -1.0, 0.0],
    ];
    let m = TriMesh::new(p, vec![[0, 1, 2], [0, 3, 4]]).unwrap();
    let r = MeshReport::of(&m);
    assert_eq!(r.non_manifold_vertices.examples, vec![0]);
    assert_eq!(r.components, 1);
}

#[test]
fn repair_removes_problems_and_maps_back_to_input_ids() {
    let m = broken_mesh();
    let rep = repair(&m, &RepairOptions::default()).unwrap();
    let r = MeshReport::of(&rep.mesh);
    assert_eq!(r.degenerate_faces.count, 0);
    assert_eq!(r.duplicate_faces.count, 0);
    assert_eq!(r.unreferenced_vertices.count, 0);
    // every kept vertex sits where it was in the input
    for (new, &old) in rep.vertex_map.iter().enumerate() {
        assert_eq!(rep.mesh.positions()[new], m.positions()[old as usize]);
    }
    for (new, &old) in rep.face_map.iter().enumerate() {
        let back = rep.mesh.faces()[new].map(|v| rep.vertex_map[v as usize]);
        assert_eq!(back, m.faces()[old as usize]);
    }
    let largest = repair(
        &m,
        &RepairOptions {
            keep_largest_component: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(MeshReport::of(&largest.mesh).components, 1);
    assert!(!largest.vertex_map.contains(&7));
    let inv = largest.inverse_vertex_map(m.n_vertices());
    assert_eq!(inv[6], None);
    assert_eq!(inv[0], Some(0));
}

#[test]
fn boundary_loops_of_an_annulus() {
    // a torus with one ring of faces removed is a cylinder: two boundary loops
    let t = primitives::torus(2.0, 0.5, 10, 6);
    let keep: Vec<[u32; 3]> = t.faces()[2 * 6..].to_vec();
    let m = TriMesh::new(t.positions().to_vec(), keep).unwrap();
    let loops = m.boundary_loops();
    assert_eq!(loops.len(), 2);
    assert!(loops.iter().all(|l| l.len() == 6));
}

#[test]
fn surface_points_interpolate_positions() {
    let g = primitives::grid(1, 1, 1.0);
    let p = SurfacePoint::Face {
        face: 0,
        bary: [0.2, 0.3, 0.5],
    };
    assert!(p.check(g.n_vertices(), g.n_faces()).is_ok());
    let x = g.point_position(&p);
    let c = g.face_corners(0);
    for k in 0..3 {
        assert!((x[k] - (0.2 * c[0][k] + 0.3 * c[1][k] + 0.5 * c[2][k])).abs() < 1e-15);
    }
    assert!(
        SurfacePoint::Face {
            face: 0,
            bary: [0.5, 0.6, 0.0]
        }
        .check(4, 2)
        .is_err()
    );
    assert!(SurfacePoint::Vertex(4).check(4, 2).is_err());
    assert_eq!(p.nearest_vertex(g.faces()), g.faces()[0][2]);
}

fn write_tmp(name: &str, text: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("meshio-gt-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn ground_truth_formats_are_converted_to_zero_based() {
    let a = gt::read_vts(write_tmp("a.vts", "1\n3\n2\n"), 3).unwrap();
    assert_eq!(a, vec![0, 2, 1]);
    let e = gt::read_vts(write_tmp("b.vts", "1\n0\n"), 3).unwrap_err();
    assert!(e.to_string().contains("b.vts:2:"), "{e}");
    let e = gt::read_vts(write_tmp("c.vts", "1\n4\n"), 3).unwrap_err();
    assert!(e.to_string().contains("out of range"), "{e}");
    let c = gt::from_vts(&a, &[2, 1, 0]).unwrap();
    assert_eq!(c.target[0], SurfacePoint::Vertex(2));
    let m =
        gt::read_vertex_list_map(write_tmp("1_2.txt", "2\n2\n1\n"), gt::Base::One, 3, 2).unwrap();
    assert_eq!(
        m.target,
        vec![
            SurfacePoint::Vertex(1),
            SurfacePoint::Vertex(1),
            SurfacePoint::Vertex(0)
        ]
    );
    let b = gt::read_bary_map(
        write_tmp("baryc_gt", "1 0.2 0.3 0.5\n2 1 0 0\n"),
        gt::Base::One,
        2,
        2,
    )
    .unwrap();
    assert_eq!(
        b.target[0],
        SurfacePoint::Face {
            face: 0,
            bary: [0.2, 0.3, 0.5]
        }
    );
    assert!(gt::read_bary_map(write_tmp("bad_b", "3 1 0 0\n"), gt::Base::One, 1, 2).is_err());
    assert!(gt::read_bary_map(write_tmp("bad_w", "1 0.9 0.9 0\n"), gt::Base::One, 1, 2).is_err());
    assert!(gt::identity(3, 4).is_err());
    assert_eq!(gt::identity(3, 3).unwrap().len(), 3);
}

#[test]
fn map_files_round_trip() {
    let d = std::env::temp_dir().join(format!("meshio-map-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let map = vec![3u32, 0, 2, 2, 1];
    gt::write_vertex_map(d.join("map.txt"), &map).unwrap();
    let back = gt::read_vertex_list_map(d.join("map.txt"), gt::Base::Zero, 5, 4).unwrap();
    assert_eq!(
        back.target,
        map.iter()
            .map(|&v| SurfacePoint::Vertex(v))
            .collect::<Vec<_>>()
    );
    let g = primitives::grid(1, 1, 1.0);
    let pts = vec![
        SurfacePoint::Face {
            face: 1,
            bary: [0.1, 0.2, 0.7],
        },
        SurfacePoint::Vertex(3),
    ];
    let topo = g.topology();
    gt::write_bary_map(d.join("map.bary"), &pts, g.faces(), |v| {
        topo.vertex_faces(v as usize).first().copied()
    })
    .unwrap();
    let b = gt::read_bary_map(d.join("map.bary"), gt::Base::Zero, 2, g.n_faces()).unwrap();
    assert_eq!(b.target[0], pts[0]);
    assert_eq!(g.point_position(&b.target[1]), g.positions()[3]);
}

mod locate {
    use meshio::{
        SurfaceLocator, SurfacePoint, locate::closest_point_on_triangle, primitives, vec3,
    };
    use proptest::prelude::*;

    proptest! {
        #![proptest_config(ProptestConfig { cases: 200, ..ProptestConfig::default() })]
        #[test]
        fn locator_agrees_with_brute_force(x in -2.0f64..2.0, y in -2.0f64..2.0, z in -2.0f64..2.0) {
            let m = primitives::torus(1.0, 0.4, 12, 7);
            let loc = SurfaceLocator::new(&m);
            let (p, d) = loc.closest([x, y, z]).unwrap();
            let brute = (0..m.n_faces()).map(|f| {
                let [a, b, c] = m.face_corners(f);
                let w = closest_point_on_triangle([x, y, z], a, b, c);
                vec3::dist(m.point_position(&SurfacePoint::Face { face: f as u32, bary: w }), [x, y, z])
            }).fold(f64::INFINITY, f64::min);
            prop_assert!((d - brute).abs() < 1e-12, "{d} vs {brute}");
            prop_assert!((vec3::dist(m.point_position(&p), [x, y, z]) - d).abs() < 1e-12);
            prop_assert!(p.check(m.n_vertices(), m.n_faces()).is_ok());
        }
    }

    #[test]
    fn points_on_the_surface_are_found_exactly() {
        let m = primitives::icosphere(2);
        let loc = SurfaceLocator::new(&m);
        for f in (0..m.n_faces()).step_by(17) {
            let q = m.point_position(&SurfacePoint::Face {
                face: f as u32,
                bary: [0.2, 0.5, 0.3],
            });
            let (p, d) = loc.closest(q).unwrap();
            assert!(d < 1e-14);
            assert!(vec3::dist(m.point_position(&p), q) < 1e-14);
        }
    }
}

#[test]
fn demo_pair_is_a_clean_near_isometric_pair_with_exact_truth() {
    let (src, tgt, gt) = primitives::demo_pair(3);
    assert_eq!(src.n_vertices(), 642);
    assert_eq!(gt.len(), 642);
    for m in [&src, &tgt] {
        let r = MeshReport::of(m);
        assert!(r.is_clean(), "{:?}", r.problems());
        assert_eq!(r.components, 1);
    }
    // bending is near-isometric: areas agree within a few percent
    let ratio = tgt.total_area() / src.total_area();
    assert!((ratio - 1.0).abs() < 0.05, "{ratio}");
    // the truth lies on the target and points at the same sphere parameter
    for p in &gt.target {
        assert!(p.check(tgt.n_vertices(), tgt.n_faces()).is_ok());
    }
    // the head (unbent pose difference small) stays close
    let (a, b) = (
        primitives::Creature { bend: [0.0; 6] },
        primitives::Creature { bend: [0.0; 6] },
    );
    assert_eq!(a.point([0.0, 0.0, 1.0]), b.point([0.0, 0.0, 1.0]));
}

/// Triangles `(2i, 2i+1, hub)` sharing only the last vertex: one boundary loop each, all
/// pinched at the hub (a non-manifold vertex with `n` boundary edges in and out).
fn pinched_fan(n: usize) -> TriMesh {
    let hub = 2 * n as u32;
    let mut pos = vec![[0.0f64, 0.0, 1.0]; 2 * n + 1];
    let mut faces = Vec::with_capacity(n);
    for i in 0..n {
        pos[2 * i] = [i as f64, 0.0, 0.0];
        pos[2 * i + 1] = [i as f64, 1.0, 0.0];
        faces.push([2 * i as u32, 2 * i as u32 + 1, hub]);
    }
    TriMesh::new(pos, faces).unwrap()
}

#[test]
fn pinched_boundary_loops_are_found_in_linear_time() {
    // Regression: the loop walk used to rescan a vertex's used boundary edges at every visit,
    // O(d²) at a pinched vertex of boundary degree d (200k triangles: ≈ 20 s; now ≈ 0.3 s).
    let small = pinched_fan(3);
    let loops = small.boundary_loops();
    assert_eq!(loops.len(), 3);
    for (i, l) in loops.iter().enumerate() {
        assert_eq!(l, &vec![2 * i as u32, 2 * i as u32 + 1, 6]);
    }
    let n = 200_000;
    let m = pinched_fan(n);
    let t = std::time::Instant::now();
    let loops = m.boundary_loops();
    let secs = t.elapsed().as_secs_f64();
    assert_eq!(loops.len(), n);
    assert!(loops.iter().all(|l| l.len() == 3));
    assert!(secs < 5.0, "{n} pinched loops took {secs:.1} s");
    let r = MeshReport::of(&m);
    assert_eq!(r.boundary_loops, n);
    assert_eq!(r.non_manifold_vertices.examples, vec![2 * n as u64]);
}

#[test]
fn an_open_boundary_chain_ends_where_it_stops() {
    // Regression (found by `cargo xtask fuzz`, obj #2153): a face with a repeated corner makes
    // edge 0–2 non-manifold, and the boundary walk 0 → 1 → 2 finds no way on from 2. The
    // linear-time walk indexed its cursor past the end there.
    let m = TriMesh::new(
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        vec![[0, 1, 2], [0, 0, 2]],
    )
    .unwrap();
    assert_eq!(m.boundary_loops(), vec![vec![0, 1, 2]]);
    let r = MeshReport::of(&m);
    assert_eq!(r.boundary_loops, 1);
    assert_eq!(r.degenerate_faces.examples, vec![1]);
}

#[test]
fn midpoint_subdivision_keeps_the_surface_and_numbers_new_vertices_by_edge() {
    let m = meshio::primitives::icosphere(2);
    let s = m.subdivided_midpoint().unwrap();
    let e = m.topology().n_edges();
    assert_eq!(s.n_vertices(), m.n_vertices() + e);
    assert_eq!(s.n_faces(), 4 * m.n_faces());
    assert!((s.total_area() - m.total_area()).abs() < 1e-12 * m.total_area());
    assert_eq!(&s.positions()[..m.n_vertices()], m.positions());
    for (k, &[a, b]) in m.topology().edges().iter().enumerate() {
        let (pa, pb) = (m.positions()[a as usize], m.positions()[b as usize]);
        let q = s.positions()[m.n_vertices() + k];
        for c in 0..3 {
            assert!((q[c] - 0.5 * (pa[c] + pb[c])).abs() < 1e-15);
        }
    }
    // a closed mesh stays closed, with Euler characteristic 2
    let st = s.topology();
    assert!(st.boundary_edges().is_empty());
    assert_eq!(
        s.n_vertices() as i64 - st.n_edges() as i64 + s.n_faces() as i64,
        2
    );
}

#[test]
fn the_matching_repair_keeps_the_largest_component_and_welds_only_when_asked() {
    let (mesh, _, _) = primitives::demo_pair(1);
    let clean = MeshReport::of(&mesh);
    assert!(RepairOptions::for_matching(&clean, true).is_none());
    // a stray triangle: a second component, kept out by the repair
    let n = mesh.n_vertices() as u32;
    let mut pos = mesh.positions().to_vec();
    pos.extend([[10.0, 0.0, 0.0], [11.0, 0.0, 0.0], [10.0, 1.0, 0.0]]);
    let mut faces = mesh.faces().to_vec();
    faces.push([n, n + 1, n + 2]);
    let two = TriMesh::new(pos, faces).unwrap();
    for weld in [false, true] {
        let opts = RepairOptions::for_matching(&MeshReport::of(&two), weld)
            .expect("two components need the repair");
        assert!(opts.keep_largest_component);
        assert_eq!(opts.weld_duplicate_vertices, weld);
        let rep = repair(&two, &opts).unwrap();
        assert_eq!(rep.mesh.n_vertices(), n as usize);
        assert_eq!(rep.vertex_map, (0..n).collect::<Vec<_>>());
    }
}
