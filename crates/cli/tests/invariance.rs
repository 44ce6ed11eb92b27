//! Invariances of `match`: the map does not depend on the target's position, orientation or
//! units, permuting a mesh's vertices permutes the map, and the output files do not depend on
//! the thread count or the run.

mod common;

use std::path::Path;

use common::*;
use meshio::TriMesh;

const ZOOMOUT: &[&str] = &["--method", "zoomout"];

/// ZoomOut as published: from the single descriptor-based start (`--init-search off`).
fn published_args(cfg: &Path) -> Vec<&str> {
    let mut v = zoomout_args(cfg);
    v.extend_from_slice(&["--init-search", "off"]);
    v
}

fn zoomout_args(cfg: &Path) -> Vec<&str> {
    let mut v = vec!["--config", cfg.to_str().unwrap()];
    v.extend_from_slice(ZOOMOUT);
    v
}

/// `m` with vertex `i` renumbered `perm[i]` (faces follow).
fn permuted(m: &TriMesh, perm: &[u32]) -> TriMesh {
    let mut pos = vec![[0.0; 3]; m.n_vertices()];
    for (i, &p) in perm.iter().enumerate() {
        pos[p as usize] = m.positions()[i];
    }
    let faces = m
        .faces()
        .iter()
        .map(|t| t.map(|v| perm[v as usize]))
        .collect();
    TriMesh::new(pos, faces).unwrap()
}

/// A fixed permutation of `0..n` without structure (`i ↦ 7919·i + 13 mod n`, n prime to 7919).
fn scramble(n: usize) -> Vec<u32> {
    assert_ne!(n % 7919, 0);
    (0..n).map(|i| ((7919 * i + 13) % n) as u32).collect()
}

/// Fraction of equal entries.
fn agreement(a: &[u32], b: &[u32]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).filter(|(x, y)| x == y).count() as f64 / a.len() as f64
}

/// Largest distance between the images of the two maps where they differ, in mean target edge
/// lengths.
fn worst_disagreement(a: &[u32], b: &[u32], tgt: &TriMesh) -> f64 {
    let h = tgt.mean_edge_length();
    a.iter()
        .zip(b)
        .map(|(&x, &y)| {
            meshio::vec3::dist(tgt.positions()[x as usize], tgt.positions()[y as usize]) / h
        })
        .fold(0.0, f64::max)
}

#[test]
fn scaling_by_a_power_of_two_gives_the_identical_map() {
    // area normalization divides the 4× copy back to the same bits, so the map is identical
    let d = tmp("scale2");
    let cfg = small_config(&d);
    let (src, tgt, _) = creature_pair(3, 3);
    let big = tgt.map_positions(|p| p.map(|c| 4.0 * c)).unwrap();
    let s = write(&src, &d, "s.off");
    let (t, tb) = (write(&tgt, &d, "t.off"), write(&big, &d, "tb.off"));
    let (o, ob) = (d.join("o"), d.join("ob"));
    match_ok(&s, &t, &o, &zoomout_args(&cfg));
    match_ok(&s, &tb, &ob, &zoomout_args(&cfg));
    assert_eq!(
        std::fs::read(o.join("map.txt")).unwrap(),
        std::fs::read(ob.join("map.txt")).unwrap()
    );
}

#[test]
fn a_target_moved_rotated_and_in_other_units_gives_the_same_map() {
    // cm → m (× 0.01), rotated about a skew axis, moved: every coordinate changes in its last
    // bits, and the operators and bases with them (≈ 1e-15 relative). The maps are still
    // identical here: a vertex map could only change where two candidate target vertices are
    // that close to a tie, which no vertex of this pair is. (Identical bits are guaranteed
    // only for power-of-two scalings, see above; on another pair a near-tie could make one
    // vertex choose a neighbour. The test would then show it.)
    let d = tmp("rigid");
    let cfg = small_config(&d);
    let (src, tgt, _) = creature_pair(3, 3);
    let (c, s_) = (0.6f64.cos(), 0.6f64.sin());
    let moved = tgt
        .map_positions(|p| {
            let r = [c * p[0] - s_ * p[1], s_ * p[0] + c * p[1], p[2]];
            let r = [r[0], c * r[1] - s_ * r[2], s_ * r[1] + c * r[2]];
            [0.01 * r[0] + 3.5, 0.01 * r[1] - 1.25, 0.01 * r[2] + 0.75]
        })
        .unwrap();
    let s = write(&src, &d, "s.off");
    let (t, tm) = (write(&tgt, &d, "t.off"), write(&moved, &d, "tm.off"));
    let (o, om) = (d.join("o"), d.join("om"));
    match_ok(&s, &t, &o, &published_args(&cfg));
    match_ok(&s, &tm, &om, &published_args(&cfg));
    let (a, b) = (read_map(&o), read_map(&om));
    assert_eq!(
        a,
        b,
        "agreement {:.4}, differing images up to {:.1} edge lengths apart",
        agreement(&a, &b),
        worst_disagreement(&a, &b, &tgt)
    );
    // with the initialization search (the default) the sampled ZoomOuts of its candidates pass
    // the last-bit differences on through many point-map rounds: the same candidate wins and
    // the maps agree on almost every vertex, the others a neighbour or two away
    let (o, om) = (d.join("o_search"), d.join("om_search"));
    match_ok(&s, &t, &o, &zoomout_args(&cfg));
    match_ok(&s, &tm, &om, &zoomout_args(&cfg));
    let (a, b) = (read_map(&o), read_map(&om));
    let (agree, worst) = (agreement(&a, &b), worst_disagreement(&a, &b, &tgt));
    assert!(
        agree > 0.95 && worst < 3.0,
        "agreement {agree:.4}, worst {worst:.1} edges"
    );
}

#[test]
fn permuting_the_vertices_permutes_the_map() {
    // source permuted by π, target by σ: map'[π(i)] = σ(map[i]). Ties are broken by index
    // (docs/ARCHITECTURE.md), which depends on the order only where two candidates are
    // exactly equal; but the eigensolver's sums run in vertex order and its random start block
    // is indexed by vertex, so the bases agree to rounding and to the solver tolerance (2562
    // vertices: the Lanczos path), not bit for bit. As for rigid motions the maps are still
    // identical unless a vertex is that close to a tie, which none of this pair is.
    let d = tmp("perm");
    let cfg = small_config(&d);
    let (src, tgt, _) = creature_pair(4, 4);
    let (pi, sigma) = (scramble(src.n_vertices()), scramble(tgt.n_vertices()));
    let (ps, pt) = (permuted(&src, &pi), permuted(&tgt, &sigma));
    let (s, t) = (write(&src, &d, "s.off"), write(&tgt, &d, "t.off"));
    let (s2, t2) = (write(&ps, &d, "ps.off"), write(&pt, &d, "pt.off"));
    let mut inv_sigma = vec![0u32; sigma.len()];
    for (i, &p) in sigma.iter().enumerate() {
        inv_sigma[p as usize] = i as u32;
    }
    // b is on permuted ids: bring it back
    let back_of = |b: &[u32]| -> Vec<u32> {
        (0..src.n_vertices())
            .map(|i| inv_sigma[b[pi[i] as usize] as usize])
            .collect()
    };
    let (o, op) = (d.join("o"), d.join("op"));
    match_ok(&s, &t, &o, &published_args(&cfg));
    match_ok(&s2, &t2, &op, &published_args(&cfg));
    let (a, b) = (read_map(&o), read_map(&op));
    let back = back_of(&b);
    assert_eq!(
        a,
        back,
        "agreement {:.4}, differing images up to {:.1} edge lengths apart",
        agreement(&a, &back),
        worst_disagreement(&a, &back, &tgt)
    );
    // with the initialization search (the default): its sampled ZoomOuts carry the bases'
    // rounding-level differences (and index tie-breaks) through many point-map rounds; the
    // same candidate wins and the maps agree on most vertices (0.85 here), the others within a
    // few edges (a flip or a swap would be tens of edges away)
    let (o, op) = (d.join("o_search"), d.join("op_search"));
    match_ok(&s, &t, &o, &zoomout_args(&cfg));
    match_ok(&s2, &t2, &op, &zoomout_args(&cfg));
    let (a, b) = (read_map(&o), read_map(&op));
    let back = back_of(&b);
    let (agree, worst) = (agreement(&a, &back), worst_disagreement(&a, &back, &tgt));
    assert!(
        agree > 0.8 && worst < 4.0,
        "agreement {agree:.4}, worst {worst:.1} edges"
    );
}

/// Every output file of a run, report.json without its timings (stage seconds, the spatial
/// map's timings and the seconds of each logged iteration) and thread count.
fn outputs(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut v: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .map(|p| {
            let name = p.file_name().unwrap().to_string_lossy().into_owned();
            let mut bytes = std::fs::read(&p).unwrap();
            if name == "report.json" {
                let mut r: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
                r["timings_s"] = serde_json::Value::Null;
                r["parameters"]["threads"] = serde_json::Value::Null;
                r["peak_resident_bytes"] = serde_json::Value::Null;
                if r["init_search"].is_object() {
                    r["init_search"]["seconds"] = serde_json::Value::Null;
                    r["init_search"]["part_seconds"] = serde_json::Value::Null;
                }
                if r["spatial_map"].is_object() {
                    r["spatial_map"]["timings"] = serde_json::Value::Null;
                    if let Some(log) = r["spatial_map"]["log"].as_array_mut() {
                        for it in log {
                            it["seconds"] = serde_json::Value::Null;
                        }
                    }
                }
                bytes = serde_json::to_vec(&r).unwrap();
            }
            (name, bytes)
        })
        .collect();
    v.sort();
    v
}

#[test]
fn outputs_are_identical_with_one_and_two_threads_and_across_runs() {
    let d = tmp("threads");
    let cfg = small_config(&d);
    let (src, tgt, _) = creature_pair(3, 3);
    let (s, t) = (write(&src, &d, "s.off"), write(&tgt, &d, "t.off"));
    // ZoomOut, small settings
    let mut runs = Vec::new();
    for (name, threads) in [("z1", "1"), ("z2", "2"), ("z1b", "1")] {
        let o = d.join(name);
        let mut args = zoomout_args(&cfg);
        args.extend(["--threads", threads, "--export"]);
        match_ok(&s, &t, &o, &args);
        runs.push(outputs(&o));
    }
    assert_eq!(
        runs[0].len(),
        4,
        "map.txt, report.json, source.ply, target.ply"
    );
    assert_eq!(runs[0], runs[1], "1 vs 2 threads");
    assert_eq!(runs[0], runs[2], "repeated run");
    // the default method (the spatial map), default settings
    let mut runs = Vec::new();
    for (name, threads) in [("s1", "1"), ("s2", "2")] {
        let o = d.join(name);
        match_ok(&s, &t, &o, &["--threads", threads]);
        runs.push(outputs(&o));
    }
    let names: Vec<&str> = runs[0].iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["map.bary", "map.txt", "map_one_to_one.txt", "report.json"]
    );
    for (a, b) in runs[0].iter().zip(&runs[1]) {
        assert!(a == b, "{} differs between 1 and 2 threads", a.0);
    }
}
