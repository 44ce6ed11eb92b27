//! Meshes as they come, each through `match` end to end: a map, or a refusal that names the
//! fix. Every mesh is built by code from the creature pair (exact correspondence known), so
//! the maps are also checked for accuracy; the tests on shared data skip when it is absent.

mod common;

use common::*;
use meshio::{MeshReport, TriMesh, primitives};

/// Source vertices of a map, all of them.
fn all(n: usize) -> Vec<usize> {
    (0..n).collect()
}

/// Faces around the given vertices.
fn faces_around(m: &TriMesh, vertices: &[usize]) -> Vec<usize> {
    let topo = m.topology();
    let mut f: Vec<usize> = vertices
        .iter()
        .flat_map(|&v| topo.vertex_faces(v).iter().map(|&f| f as usize))
        .collect();
    f.sort_unstable();
    f.dedup();
    f
}

const ZOOMOUT: &[&str] = &["--method", "zoomout"];

fn with_config<'a>(cfg: &'a std::path::Path, extra: &[&'a str]) -> Vec<&'a str> {
    let mut v = vec!["--config", cfg.to_str().unwrap()];
    v.extend_from_slice(extra);
    v
}

#[test]
fn holes_and_open_boundaries_are_matched() {
    let d = tmp("holes");
    let cfg = small_config(&d);
    let (src, tgt, gt) = creature_pair(3, 3);
    let (hs, smap) = without_faces(&src, &faces_around(&src, &[10, 200, 400]));
    let (ht, tmap) = without_faces(&tgt, &faces_around(&tgt, &[50, 300]));
    assert!(MeshReport::of(&hs).boundary_loops == 3 && MeshReport::of(&ht).boundary_loops == 2);
    let (s, t, o) = (
        write(&hs, &d, "s.off"),
        write(&ht, &d, "t.off"),
        d.join("out"),
    );
    match_ok(&s, &t, &o, &with_config(&cfg, ZOOMOUT));
    let map = read_map(&o);
    assert_eq!(map.len(), hs.n_vertices());
    let truth = truth_positions(&tgt, &gt.target);
    let truth: Vec<[f64; 3]> = smap.iter().map(|&v| truth[v as usize]).collect();
    let images: Vec<[f64; 3]> = map.iter().map(|&t| ht.positions()[t as usize]).collect();
    let _ = tmap;
    let e = mean_error(&images, &truth, &all(map.len()), tgt.total_area().sqrt());
    assert!(e < 0.05, "mean error {e}");
}

#[test]
fn several_components_match_the_largest_and_report_the_rest() {
    let d = tmp("components");
    let cfg = small_config(&d);
    let (src, tgt, gt) = creature_pair(3, 3);
    let far = |m: TriMesh, x: f64| {
        m.map_positions(|p| [p[0] * 0.2 + x, p[1] * 0.2, p[2] * 0.2])
            .unwrap()
    };
    // debris: a small sphere beside each shape (a later vertex range)
    let s2 = primitives::disjoint_union(&[&src, &far(primitives::icosphere(1), 5.0)]);
    let t2 = primitives::disjoint_union(&[&tgt, &far(primitives::icosphere(1), -5.0)]);
    let (s, t, o) = (
        write(&s2, &d, "s.ply"),
        write(&t2, &d, "t.obj"),
        d.join("out"),
    );
    let out = run_match(&s, &t, &o, &with_config(&cfg, ZOOMOUT));
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let map = read_map(&o);
    assert_eq!(
        map.len(),
        s2.n_vertices(),
        "one line per source vertex, debris included"
    );
    assert!(
        map.iter().all(|&t| (t as usize) < tgt.n_vertices()),
        "nothing maps into the target's dropped component"
    );
    let r = read_report(&o);
    assert_eq!(r["target_mesh"]["components"], 2);
    assert_eq!(r["target_mesh"]["matched_vertices"], tgt.n_vertices());
    assert_eq!(
        r["source_mesh"]["component_sizes"],
        serde_json::json!([642, 42])
    );
    let truth = truth_positions(&tgt, &gt.target);
    let images: Vec<[f64; 3]> = map.iter().map(|&t| t2.positions()[t as usize]).collect();
    let e = mean_error(
        &images,
        &truth,
        &all(src.n_vertices()),
        tgt.total_area().sqrt(),
    );
    assert!(e < 0.05, "mean error {e}");
    // without --quiet the dropped components are reported on standard error
    let out = bin()
        .args(["match", s.to_str().unwrap(), t.to_str().unwrap(), "--out"])
        .arg(d.join("out2"))
        .args(with_config(&cfg, ZOOMOUT))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("kept the largest of 2 components"), "{err}");
}

#[test]
fn non_manifold_edges_and_vertices_are_matched() {
    let d = tmp("nonmanifold");
    let cfg = small_config(&d);
    let (src, tgt, gt) = creature_pair(3, 3);
    let mut pos = tgt.positions().to_vec();
    let mut faces = tgt.faces().to_vec();
    let n = pos.len() as u32;
    // a fin on an edge (a third face on it) and a tetrahedron hanging from one vertex
    let [a, b, c] = faces[0];
    let pa = pos[a as usize];
    let pc = pos[c as usize];
    pos.push([pa[0] + 0.05, pa[1] + 0.05, pa[2] + 0.05]);
    faces.push([a, b, n]);
    let v = faces[300][0];
    let pv = pos[v as usize];
    pos.extend([
        [pv[0] + 0.1, pv[1], pv[2]],
        [pv[0], pv[1] + 0.1, pv[2]],
        [pv[0], pv[1], pv[2] + 0.1],
    ]);
    let (p, q, r) = (n + 1, n + 2, n + 3);
    faces.extend([[v, p, q], [v, q, r], [v, r, p], [p, r, q]]);
    let _ = pc;
    let nm = TriMesh::new(pos, faces).unwrap();
    let rep = MeshReport::of(&nm);
    assert!(rep.non_manifold_edges.count >= 1 && rep.non_manifold_vertices.count >= 1);
    let (s, t, o) = (
        write(&src, &d, "s.off"),
        write(&nm, &d, "t.off"),
        d.join("out"),
    );
    match_ok(&s, &t, &o, &with_config(&cfg, ZOOMOUT));
    let map = read_map(&o);
    let truth = truth_positions(&tgt, &gt.target);
    let images: Vec<[f64; 3]> = map.iter().map(|&t| nm.positions()[t as usize]).collect();
    let e = mean_error(&images, &truth, &all(map.len()), tgt.total_area().sqrt());
    assert!(e < 0.05, "mean error {e}");
}

/// Every face with its own three vertices (an STL-like triangle soup).
fn soup(m: &TriMesh) -> TriMesh {
    let mut pos = Vec::new();
    let mut faces = Vec::new();
    for t in m.faces() {
        let k = pos.len() as u32;
        pos.extend(t.iter().map(|&v| m.positions()[v as usize]));
        faces.push([k, k + 1, k + 2]);
    }
    TriMesh::new(pos, faces).unwrap()
}

#[test]
fn duplicate_vertices_that_cut_the_mesh_are_refused_then_welded() {
    let d = tmp("soup");
    let cfg = small_config(&d);
    let (src, tgt, gt) = creature_pair(3, 3);
    let ts = soup(&tgt);
    let (s, t, o) = (
        write(&src, &d, "s.off"),
        write(&ts, &d, "t.off"),
        d.join("out"),
    );
    let out = run_match(&s, &t, &o, &with_config(&cfg, ZOOMOUT));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("duplicate vertices") && err.contains("--on-bad-mesh repair"),
        "{err}"
    );
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(!o.exists(), "a refused run writes nothing");
    let mut args = with_config(&cfg, ZOOMOUT);
    args.extend(["--on-bad-mesh", "repair"]);
    match_ok(&s, &t, &o, &args);
    let map = read_map(&o);
    assert!(map.iter().all(|&t| (t as usize) < ts.n_vertices()));
    let truth = truth_positions(&tgt, &gt.target);
    let images: Vec<[f64; 3]> = map.iter().map(|&t| ts.positions()[t as usize]).collect();
    let e = mean_error(&images, &truth, &all(map.len()), tgt.total_area().sqrt());
    assert!(e < 0.05, "mean error {e}");
    assert_eq!(
        read_report(&o)["target_mesh"]["matched_vertices"],
        tgt.n_vertices()
    );
}

#[test]
fn duplicate_vertices_that_do_not_cut_the_mesh_are_matched_as_they_are() {
    // as in FAUST_r: a few vertices coincide with others (here one of a face's corners is
    // replaced by a copy of itself), the mesh stays one piece
    let d = tmp("dupvert");
    let cfg = small_config(&d);
    let (src, tgt, gt) = creature_pair(3, 3);
    let mut pos = tgt.positions().to_vec();
    let mut faces = tgt.faces().to_vec();
    for f in [5usize, 100, 250] {
        let v = faces[f][0];
        pos.push(pos[v as usize]);
        faces[f][0] = pos.len() as u32 - 1;
    }
    let t2 = TriMesh::new(pos, faces).unwrap();
    let r = MeshReport::of(&t2);
    assert_eq!((r.duplicate_vertices.count, r.components), (3, 1));
    let (s, t, o) = (
        write(&src, &d, "s.off"),
        write(&t2, &d, "t.off"),
        d.join("out"),
    );
    match_ok(&s, &t, &o, &with_config(&cfg, ZOOMOUT));
    let map = read_map(&o);
    let truth = truth_positions(&tgt, &gt.target);
    let images: Vec<[f64; 3]> = map.iter().map(|&t| t2.positions()[t as usize]).collect();
    let e = mean_error(&images, &truth, &all(map.len()), tgt.total_area().sqrt());
    assert!(e < 0.05, "mean error {e}");
}

#[test]
fn zero_area_faces_are_refused_with_the_fix_then_removed() {
    let d = tmp("zeroarea");
    let cfg = small_config(&d);
    let (src, tgt, gt) = creature_pair(3, 3);
    let mut pos = tgt.positions().to_vec();
    let mut faces = tgt.faces().to_vec();
    // a collinear face on an edge: its third corner is the edge's midpoint
    let [a, b, _] = faces[7];
    let (pa, pb) = (pos[a as usize], pos[b as usize]);
    pos.push([0, 1, 2].map(|k| 0.5 * (pa[k] + pb[k])));
    faces.push([a, b, pos.len() as u32 - 1]);
    let t2 = TriMesh::new(pos, faces).unwrap();
    assert_eq!(MeshReport::of(&t2).degenerate_faces.count, 1);
    let (s, t, o) = (
        write(&src, &d, "s.off"),
        write(&t2, &d, "t.off"),
        d.join("out"),
    );
    let out = run_match(&s, &t, &o, &with_config(&cfg, ZOOMOUT));
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("degenerate faces") && err.contains("--on-bad-mesh repair"),
        "{err}"
    );
    let mut args = with_config(&cfg, ZOOMOUT);
    args.extend(["--on-bad-mesh", "repair"]);
    match_ok(&s, &t, &o, &args);
    let map = read_map(&o);
    assert!(
        map.iter().all(|&t| (t as usize) < tgt.n_vertices()),
        "the midpoint is gone"
    );
    let truth = truth_positions(&tgt, &gt.target);
    let images: Vec<[f64; 3]> = map.iter().map(|&t| t2.positions()[t as usize]).collect();
    let e = mean_error(&images, &truth, &all(map.len()), tgt.total_area().sqrt());
    assert!(e < 0.05, "mean error {e}");
}

#[test]
fn a_needle_the_cotangent_laplacian_cannot_take_switches_to_the_robust_one() {
    let d = tmp("needle");
    let cfg = small_config(&d);
    let (src, tgt, gt) = creature_pair(3, 3);
    let mut pos = tgt.positions().to_vec();
    let mut faces = tgt.faces().to_vec();
    // a sliver fin between two far-apart vertices: height 5e-13 of its length, so its area is
    // above MeshReport's degenerate threshold (not refused) but its cotangents are not finite
    // in practice (spectral::DEGENERATE_FACE_RATIO), and its apex has no other face
    let (a, b) = (0u32, 400u32);
    let (pa, pb) = (pos[a as usize], pos[b as usize]);
    let len = meshio::vec3::dist(pa, pb);
    pos.push([
        0.5 * (pa[0] + pb[0]),
        0.5 * (pa[1] + pb[1]) + 5e-13 * len,
        0.5 * (pa[2] + pb[2]),
    ]);
    faces.push([a, b, pos.len() as u32 - 1]);
    let t2 = TriMesh::new(pos, faces).unwrap();
    let r = MeshReport::of(&t2);
    assert_eq!(r.degenerate_faces.count, 0, "not degenerate for the report");
    assert!(r.min_angle_degrees < 1e-9);
    let (s, t, o) = (
        write(&src, &d, "s.off"),
        write(&t2, &d, "t.off"),
        d.join("out"),
    );
    match_ok(&s, &t, &o, &with_config(&cfg, ZOOMOUT));
    let r = read_report(&o);
    assert_eq!(r["target_mesh"]["laplacian"], "robust");
    assert!(
        r["target_mesh"]["laplacian_reason"]
            .as_str()
            .unwrap()
            .contains("degenerate"),
        "{}",
        r["target_mesh"]
    );
    assert_eq!(r["source_mesh"]["laplacian"], "cotangent");
    let map = read_map(&o);
    let truth = truth_positions(&tgt, &gt.target);
    let images: Vec<[f64; 3]> = map.iter().map(|&t| t2.positions()[t as usize]).collect();
    let e = mean_error(&images, &truth, &all(map.len()), tgt.total_area().sqrt());
    // measured 0.050 (the other kinds here: 0.020–0.030; a wrong map: > 0.3)
    assert!(e < 0.08, "mean error {e}");
}

#[test]
fn very_different_resolutions_are_matched() {
    // 642 source vertices against 10242 target vertices
    let d = tmp("resolution");
    let cfg = small_config(&d);
    let (src, tgt, gt) = creature_pair(3, 5);
    assert_eq!(tgt.n_vertices(), 10242);
    let (s, t, o) = (
        write(&src, &d, "s.off"),
        write(&tgt, &d, "t.ply"),
        d.join("out"),
    );
    match_ok(&s, &t, &o, &with_config(&cfg, ZOOMOUT));
    let map = read_map(&o);
    let truth = truth_positions(&tgt, &gt.target);
    let images: Vec<[f64; 3]> = map.iter().map(|&t| tgt.positions()[t as usize]).collect();
    let e = mean_error(&images, &truth, &all(map.len()), tgt.total_area().sqrt());
    assert!(e < 0.05, "mean error {e}");
}

#[test]
fn shared_low_resolution_against_full_resolution() {
    // TOSCA_r cat0 (≈5k vertices, remeshed) against TOSCA cat2 (27894): a map, every line a
    // target vertex, sizes and timings reported
    let Some(data) = shared_data("TOSCA/cat/cat2.off") else {
        return;
    };
    let d = tmp("shared-res");
    let cfg = small_config(&d);
    let s = data.join("TOSCA_r/off/cat0.off");
    let t = data.join("TOSCA/cat/cat2.off");
    let o = d.join("out");
    match_ok(&s, &t, &o, &with_config(&cfg, ZOOMOUT));
    let map = read_map(&o);
    let (ns, nt) = (
        meshio::read_mesh(&s).unwrap().n_vertices(),
        meshio::read_mesh(&t).unwrap().n_vertices(),
    );
    assert_eq!(map.len(), ns);
    assert!(map.iter().all(|&v| (v as usize) < nt));
    let mut distinct = map.clone();
    distinct.sort_unstable();
    distinct.dedup();
    assert!(
        distinct.len() > ns / 2,
        "{} distinct images",
        distinct.len()
    );
    let r = read_report(&o);
    assert_eq!(r["target_mesh"]["vertices"], nt);
    assert_eq!(r["target_mesh"]["laplacian"], "cotangent");
}

#[test]
fn meshes_too_small_to_match_are_refused_in_words() {
    let d = tmp("small");
    let tri = TriMesh::new(
        vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
        vec![[0, 1, 2]],
    )
    .unwrap();
    let p = write(&tri, &d, "tri.off");
    let o = d.join("out");
    let out = run_match(&p, &p, &o, &[]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.trim_end().lines().count(), 1, "{err}");
    assert!(
        err.contains("too small to match") && err.contains("3 vertices"),
        "{err}"
    );
    assert!(!err.contains("eigenpairs requested"), "{err}");
    // info says so too, and exits 0: the mesh itself is fine
    let out = bin().args(["info", p.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stdout).contains("too small to match"));
}

#[test]
fn a_match_that_needs_more_memory_than_available_is_refused_up_front() {
    let d = tmp("memory");
    let (src, tgt, _) = creature_pair(3, 3);
    let (s, t, o) = (
        write(&src, &d, "s.off"),
        write(&tgt, &d, "t.off"),
        d.join("out"),
    );
    let t0 = std::time::Instant::now();
    let out = bin()
        .args(["--quiet", "match"])
        .args([&s, &t])
        .arg("--out")
        .arg(&o)
        .env("SPATIALMAPS_MEM_AVAILABLE", "10M")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("needs about") && err.contains("MiB of memory") && err.contains("10 MiB"),
        "{err}"
    );
    assert!(
        t0.elapsed().as_secs_f64() < 5.0,
        "refused before the heavy stages"
    );
    assert!(!o.exists());
    let out = bin()
        .args(["--quiet", "match"])
        .args([&s, &s])
        .arg("--out")
        .arg(&o)
        .args(["--method", "zoomout"])
        .env("SPATIALMAPS_MEM_AVAILABLE", "lots")
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(1),
        "a malformed override is an error"
    );
}

#[test]
fn an_interrupted_match_leaves_no_output() {
    // killed during the eigenbases of a 10k-vertex pair: nothing is written before every map is
    // computed, so the output folder stays empty (here: is never created). SIGTERM, not SIGINT:
    // a job started in the background by a non-interactive shell (a CI runner) inherits SIGINT
    // ignored, and the match would then run to its end.
    let d = tmp("interrupt");
    let (src, tgt, _) = creature_pair(5, 5);
    let (s, t, o) = (
        write(&src, &d, "s.off"),
        write(&tgt, &d, "t.off"),
        d.join("out"),
    );
    let mut child = bin()
        .args(["--quiet", "match"])
        .args([&s, &t])
        .arg("--out")
        .arg(&o)
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let killed = std::process::Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(killed.success());
    let status = child.wait().unwrap();
    assert!(
        !status.success(),
        "the match ended before it was interrupted"
    );
    let left: Vec<_> = std::fs::read_dir(&o)
        .map(|r| r.map(|e| e.unwrap().file_name()).collect())
        .unwrap_or_default();
    assert!(left.is_empty(), "{left:?}");
}
