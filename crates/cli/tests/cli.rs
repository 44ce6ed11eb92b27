//! The command line as a user runs it: as a process, on generated meshes and shared data.

use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spatialmaps"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spatialmaps-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn sphere_file(dir: &Path) -> PathBuf {
    let p = dir.join("sphere.off");
    meshio::write_mesh(&meshio::primitives::icosphere(2), &p).unwrap();
    p
}

#[test]
fn info_json_has_the_documented_fields() {
    let d = tmp("info");
    let p = sphere_file(&d);
    let out = bin()
        .args(["info", p.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["vertices"], 162);
    assert_eq!(v["faces"], 320);
    assert_eq!(v["boundary_edges"], 0);
    assert_eq!(v["components"], 1);
    assert_eq!(v["non_manifold_edges"], 0);
    assert_eq!(v["degenerate_faces"], 0);
    assert!(v["area"].as_f64().unwrap() > 12.0);
}

#[test]
fn unreadable_files_exit_1_with_one_line() {
    let d = tmp("bad");
    let p = d.join("bad.off");
    std::fs::write(&p, "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n").unwrap();
    let t = d.join("truncated.ply");
    std::fs::write(&t, "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n").unwrap();
    // info reports a bad index (it is what info is for), and exits 1 since the mesh cannot
    // be used as it is; it cannot read a truncated file at all
    let out = bin()
        .args(["info", p.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["out_of_range_faces"], 1);
    assert_eq!(v["usable"], false);
    for args in [
        vec!["info", t.to_str().unwrap()],
        vec!["info", "/nonexistent/x.off"],
        vec!["eigs", p.to_str().unwrap(), "--k", "5", "--json", "-"],
    ] {
        let out = bin().args(&args).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{args:?}");
        let err = String::from_utf8(out.stderr).unwrap();
        assert_eq!(err.trim_end().lines().count(), 1, "{err}");
        assert!(err.starts_with("spatialmaps: error: "), "{err}");
        assert!(!err.contains("panicked"));
    }
    let out = bin().args(["info"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2), "usage errors exit 2");
}

#[test]
fn eigs_of_the_unit_sphere_are_near_l_l_plus_1() {
    let d = tmp("eigs");
    let p = d.join("s.off");
    meshio::write_mesh(&meshio::primitives::icosphere(3), &p).unwrap();
    let j = d.join("e.json");
    let st = bin()
        .args([
            "--quiet",
            "eigs",
            p.to_str().unwrap(),
            "--k",
            "9",
            "--json",
            j.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
    let ev: Vec<f64> = v["eigenvalues"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert_eq!(ev.len(), 9);
    assert!(ev[0].abs() < 1e-8);
    for &l in &ev[1..4] {
        assert!((l - 2.0).abs() < 0.05, "{l}");
    }
    for &l in &ev[4..9] {
        assert!((l - 6.0).abs() < 0.15, "{l}");
    }
    assert!(v["max_residual"].as_f64().unwrap() < 1e-9);
    assert!(v["orthonormality_error"].as_f64().unwrap() < 1e-10);
    assert_eq!(v["n"], 642);
}

#[test]
fn geodesics_writes_one_distance_per_vertex() {
    let d = tmp("geo");
    let p = d.join("g.off");
    meshio::write_mesh(&meshio::primitives::grid(4, 4, 1.0), &p).unwrap();
    let o = d.join("d.txt");
    let st = bin()
        .args([
            "geodesics",
            p.to_str().unwrap(),
            "--source",
            "0",
            "--radius",
            "0.6",
            "--out",
            o.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let lines: Vec<String> = std::fs::read_to_string(&o)
        .unwrap()
        .lines()
        .map(String::from)
        .collect();
    assert_eq!(lines.len(), 25);
    assert_eq!(lines[0], "0.0");
    assert!((lines[1].parse::<f64>().unwrap() - 0.25).abs() < 1e-12);
    assert_eq!(lines[24], "inf", "the far corner is beyond the radius");
}

#[test]
fn demo_runs_end_to_end_and_beats_a_loose_bound() {
    let d = tmp("demo");
    let out = bin()
        .args([
            "--quiet",
            "demo",
            "--subdivisions",
            "3",
            "--out",
            d.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    let methods = v["methods"].as_array().unwrap();
    let zo = methods.iter().find(|m| m["method"] == "zoomout").unwrap();
    let err = zo["mean_error"].as_f64().unwrap();
    assert!(err < 0.05, "ZoomOut on the demo pair: {err}");
    assert!(err >= v["vertex_map_floor_mean"].as_f64().unwrap() * 0.5);
    for f in [
        "source.off",
        "target.off",
        "ground_truth.bary",
        "map_zoomout.txt",
        "source.ply",
        "target.ply",
    ] {
        assert!(d.join(f).exists(), "{f}");
    }
    // the map file has one in-range line per source vertex
    let map = std::fs::read_to_string(d.join("map_zoomout.txt")).unwrap();
    assert_eq!(
        map.lines().count(),
        v["vertices"][0].as_u64().unwrap() as usize
    );
}

#[test]
fn match_then_eval_as_a_user_would() {
    let d = tmp("match");
    let (src, tgt, gt) = meshio::primitives::demo_pair(3);
    let (s, t) = (d.join("a.ply"), d.join("b.obj"));
    meshio::write_mesh(&src, &s).unwrap();
    meshio::write_mesh(&tgt, &t).unwrap();
    let topo = tgt.topology();
    meshio::gt::write_bary_map(d.join("gt.bary"), &gt.target, tgt.faces(), |v| {
        topo.vertex_faces(v as usize).first().copied()
    })
    .unwrap();
    let o = d.join("out");
    let st = bin()
        .args([
            "--quiet",
            "match",
            s.to_str().unwrap(),
            t.to_str().unwrap(),
            "--out",
            o.to_str().unwrap(),
            "--export",
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o.join("report.json")).unwrap()).unwrap();
    assert!(report["timings_s"]["eigen"].as_f64().unwrap() > 0.0);
    assert_eq!(
        report["method"], "spatial",
        "the spatial map is the default"
    );
    assert!(report["spatial_map"]["iterations"].as_u64().unwrap() > 0);
    let bary = std::fs::read_to_string(o.join("map.bary")).unwrap();
    assert_eq!(bary.lines().count(), src.n_vertices());
    // the one-to-one vertex map: a valid map that hits at least as many target vertices
    let m = meshio::read_mesh(&t).unwrap().n_vertices();
    let distinct = |f: &str| {
        let mut v: Vec<u32> = std::fs::read_to_string(o.join(f))
            .unwrap()
            .lines()
            .map(|l| l.trim().parse::<u32>().unwrap())
            .collect();
        assert_eq!(v.len(), src.n_vertices());
        assert!(v.iter().all(|&x| (x as usize) < m));
        v.sort_unstable();
        v.dedup();
        v.len()
    };
    assert!(distinct("map_one_to_one.txt") >= distinct("map.txt"));
    let covered = distinct("map_one_to_one.txt") as f64 / m as f64;
    let reported = report["spatial_map"]["matched_coverage"].as_f64().unwrap();
    assert!(
        (reported - covered).abs() < 1e-12,
        "{reported} vs {covered}"
    );
    // --spatial-options: a partial SpatialMapOptions JSON, recorded in the report; asking
    // the one-to-one map for full coverage covers at least as much as the default
    let opts = d.join("spatial.json");
    std::fs::write(
        &opts,
        r#"{"matched_coverage": 1.0, "matched_penalty": 100.0}"#,
    )
    .unwrap();
    let o2 = d.join("out_full");
    let with_options = || {
        bin()
            .args(["--quiet", "match", s.to_str().unwrap(), t.to_str().unwrap()])
            .args(["--out", o2.to_str().unwrap()])
            .args(["--spatial-options", opts.to_str().unwrap()])
            .output()
            .unwrap()
    };
    assert!(with_options().status.success());
    let r2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(o2.join("report.json")).unwrap()).unwrap();
    assert_eq!(r2["spatial_options"]["matched_coverage"], 1.0);
    assert_eq!(r2["spatial_options"]["matched_penalty"], 100.0);
    assert!(r2["spatial_map"]["matched_coverage"].as_f64().unwrap() >= reported);
    std::fs::write(&opts, r#"{"matched_coverage": "all"}"#).unwrap();
    let out = with_options();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("spatial.json") && err.contains("SpatialMapOptions"),
        "{err}"
    );
    let j = d.join("e.json");
    let st = bin()
        .args([
            "--quiet",
            "eval",
            s.to_str().unwrap(),
            t.to_str().unwrap(),
            "--map",
            o.join("map.txt").to_str().unwrap(),
            "--gt-bary",
            d.join("gt.bary").to_str().unwrap(),
            "--gt-zero-based",
            "--json",
            j.to_str().unwrap(),
            "--svg",
            d.join("e.svg").to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let e: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
    assert!(e["mean"].as_f64().unwrap() < 0.05, "{}", e["mean"]);
    assert!(e["coverage"].as_f64().unwrap() > 0.5);
    assert!(
        std::fs::read_to_string(d.join("e.svg"))
            .unwrap()
            .contains("<svg")
    );
}

#[test]
fn match_on_a_shared_pair_is_accurate() {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/FAUST_r");
    if !data.exists() {
        eprintln!("SKIPPED: ../shared/data/FAUST_r not found");
        return;
    }
    let d = tmp("shared");
    let s = data.join("off/tr_reg_000.off");
    let t = data.join("off/tr_reg_001.off");
    let st = bin()
        .args([
            "--quiet",
            "match",
            s.to_str().unwrap(),
            t.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let j = d.join("e.json");
    let st = bin()
        .args([
            "--quiet",
            "eval",
            s.to_str().unwrap(),
            t.to_str().unwrap(),
            "--map",
            d.join("map.txt").to_str().unwrap(),
            "--gt-vts",
            data.join("corres/tr_reg_000.vts").to_str().unwrap(),
            data.join("corres/tr_reg_001.vts").to_str().unwrap(),
            "--sym",
            data.join("corres/tr_reg_001.sym.vts").to_str().unwrap(),
            "--json",
            j.to_str().unwrap(),
        ])
        .status()
        .unwrap();
    assert!(st.success());
    let e: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
    // the default (spatial) method; the pyFM reference's ZoomOut reaches 0.0148 on this pair,
    // ours 0.0146 and the spatial map 0.0141; a loose bound guards against regressions
    assert!(e["mean"].as_f64().unwrap() < 0.04, "{}", e["mean"]);
}

/// `info` on `text` saved as `name`: exit code, standard output, standard error.
fn info(dir: &Path, name: &str, text: &str) -> (Option<i32>, String, String) {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    let out = bin().args(["info", p.to_str().unwrap()]).output().unwrap();
    (
        out.status.code(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

#[test]
fn info_exits_1_exactly_when_the_mesh_cannot_be_used_and_hints_fit() {
    let d = tmp("info-codes");
    let quad = "0 0 0\n1 0 0\n1 1 0\n0 1 0\n";
    // usable: exit 0, no stderr, even with problems match can handle or repair
    for (name, text) in [
        ("clean.off", format!("OFF\n4 2 0\n{quad}3 0 1 2\n3 0 2 3\n")),
        (
            "dup.off",
            format!("OFF\n4 3 0\n{quad}3 0 1 2\n3 0 2 3\n3 2 1 0\n"),
        ),
        (
            "unref.off",
            format!("OFF\n5 2 0\n{quad}9 9 9\n3 0 1 2\n3 0 2 3\n"),
        ),
    ] {
        let (code, stdout, stderr) = info(&d, name, &text);
        assert_eq!(code, Some(0), "{name}: {stderr}");
        assert!(stderr.is_empty(), "{name}: {stderr}");
        assert!(
            !stdout.contains("robust Laplacian (--robust)"),
            "{name}: {stdout}"
        );
    }
    let (_, stdout, _) = info(
        &d,
        "dup2.off",
        &format!("OFF\n4 3 0\n{quad}3 0 1 2\n3 0 2 3\n3 2 1 0\n"),
    );
    assert!(stdout.contains("--on-bad-mesh repair"), "{stdout}");
    // unusable: exit 1, the report on stdout, one line on stderr naming the file and why
    for (name, text, why, hint) in [
        (
            "onebased.off",
            format!("OFF\n4 2 0\n{quad}3 1 2 3\n3 1 3 4\n"),
            "out-of-range",
            "looks 1-based",
        ),
        (
            "truncated.off",
            format!("OFF\n4 2 0\n{quad}3 0 1 2\n3 0 2 7\n"),
            "out-of-range",
            "vertex list is truncated",
        ),
        (
            "nan.off",
            "OFF\n4 2 0\n0 0 nan\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n".to_string(),
            "non-finite",
            "NaN or infinite",
        ),
        (
            "cloud.off",
            format!("OFF\n4 0 0\n{quad}"),
            "no faces",
            "point cloud",
        ),
    ] {
        let (code, stdout, stderr) = info(&d, name, &text);
        assert_eq!(code, Some(1), "{name}");
        assert_eq!(stderr.trim_end().lines().count(), 1, "{name}: {stderr}");
        assert!(
            stderr.contains(name) && stderr.contains(why),
            "{name}: {stderr}"
        );
        assert!(
            stdout.contains("vertices,"),
            "{name}: the report is printed: {stdout}"
        );
        assert!(stdout.contains(hint), "{name}: {stdout}");
        assert!(
            !stdout.contains("Laplacian"),
            "{name}: no Laplacian advice for a mesh that cannot be read as one: {stdout}"
        );
    }
}

#[test]
fn the_spatial_map_starts_from_init_or_from_a_given_map() {
    let d = tmp("init");
    let (src, tgt, gt) = meshio::primitives::demo_pair(3);
    let (s, t) = (d.join("a.off"), d.join("b.off"));
    meshio::write_mesh(&src, &s).unwrap();
    meshio::write_mesh(&tgt, &t).unwrap();
    let topo = tgt.topology();
    let gt_path = d.join("gt.bary");
    meshio::gt::write_bary_map(&gt_path, &gt.target, tgt.faces(), |v| {
        topo.vertex_faces(v as usize).first().copied()
    })
    .unwrap();
    let run = |out: &str, extra: &[&str]| {
        bin()
            .args(["--quiet", "match", s.to_str().unwrap(), t.to_str().unwrap()])
            .args(["--out", d.join(out).to_str().unwrap()])
            .args(extra)
            .output()
            .unwrap()
    };
    let mean = |map: &Path| {
        let j = d.join("e.json");
        let st = bin()
            .args(["--quiet", "eval", s.to_str().unwrap(), t.to_str().unwrap()])
            .args(["--map", map.to_str().unwrap()])
            .args(["--gt-bary", gt_path.to_str().unwrap(), "--gt-zero-based"])
            .args(["--json", j.to_str().unwrap()])
            .status()
            .unwrap();
        assert!(st.success());
        let e: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(&j).unwrap()).unwrap();
        e["mean"].as_f64().unwrap()
    };
    let report = |out: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join(out).join("report.json")).unwrap())
            .unwrap()
    };
    assert!(run("idpc", &["--method", "idpc"]).status.success());
    assert!(run("from_idpc", &["--init", "idpc"]).status.success());
    assert_eq!(report("from_idpc")["spatial_init"], "idpc");
    assert_eq!(report("idpc")["spatial_init"], serde_json::Value::Null);
    // the spatial map does not make IDPC's map worse
    let e_idpc = mean(&d.join("idpc/map.txt"));
    let e_from = mean(&d.join("from_idpc/map.bary"));
    assert!(e_from <= e_idpc + 1e-3, "{e_from} vs IDPC {e_idpc}");
    // a given map: the ground truth rounded to the nearest corner, as a .bary file and as a
    // vertex list (642 vertices: rounding to corners costs ≈0.014); both give the same start,
    // and the spatial map stays near the truth
    let corners: Vec<u32> = gt
        .target
        .iter()
        .map(|p| match *p {
            meshio::SurfacePoint::Vertex(v) => v,
            meshio::SurfacePoint::Face { face, bary } => {
                let c = (0..3).max_by(|&x, &y| bary[x].total_cmp(&bary[y])).unwrap();
                tgt.faces()[face as usize][c]
            }
        })
        .collect();
    let list = d.join("start.txt");
    let text: String = corners.iter().map(|v| format!("{v}\n")).collect();
    std::fs::write(&list, text).unwrap();
    assert!(
        run("from_list", &["--init-map", list.to_str().unwrap()])
            .status
            .success()
    );
    assert!(
        run("from_bary", &["--init-map", gt_path.to_str().unwrap()])
            .status
            .success()
    );
    let a = std::fs::read(d.join("from_list/map.bary")).unwrap();
    assert_eq!(a, std::fs::read(d.join("from_bary/map.bary")).unwrap());
    assert_eq!(
        report("from_list")["spatial_init"]["map"],
        list.display().to_string()
    );
    let e_truth = mean(&list);
    let e_given = mean(&d.join("from_list/map.bary"));
    assert!(e_truth < 0.02, "{e_truth}");
    assert!(
        e_given < e_truth + 0.005 && e_given < e_idpc,
        "{e_given} from {e_truth}"
    );
    // refusals, in words
    std::fs::write(&list, "0\n1\n").unwrap();
    let out = run("bad", &["--init-map", list.to_str().unwrap()]);
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("start.txt") && err.contains("2 lines"),
        "{err}"
    );
    let out = run("bad2", &["--method", "zoomout", "--init", "idpc"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--method spatial"));
}

/// The colours of a binary PLY written by the project (vertex records: x, y, z as f64, then
/// red, green, blue).
fn ply_colors(path: &Path, n: usize) -> Vec<[u8; 3]> {
    let bytes = std::fs::read(path).unwrap();
    let end = b"end_header\n";
    let start = bytes.windows(end.len()).position(|w| w == end).unwrap() + end.len();
    (0..n)
        .map(|v| {
            let r = start + v * 27 + 24;
            [bytes[r], bytes[r + 1], bytes[r + 2]]
        })
        .collect()
}

#[test]
fn eval_colours_the_source_by_its_errors() {
    let d = tmp("error_ply");
    let (src, _, _) = meshio::primitives::demo_pair(2);
    let s = d.join("a.off");
    meshio::write_mesh(&src, &s).unwrap();
    let n = src.n_vertices();
    let eval = |map: &[u32], max: &str| {
        let m = d.join("map.txt");
        std::fs::write(&m, map.iter().map(|v| format!("{v}\n")).collect::<String>()).unwrap();
        let ply = d.join("err.ply");
        let out = bin()
            .args(["--quiet", "eval", s.to_str().unwrap(), s.to_str().unwrap()])
            .args(["--map", m.to_str().unwrap(), "--gt-identity"])
            .args(["--json", d.join("e.json").to_str().unwrap()])
            .args(["--error-ply", ply.to_str().unwrap(), "--error-max", max])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        // the mesh itself is the source, unchanged
        let back = meshio::read_mesh(&ply).unwrap();
        assert_eq!(back.positions(), src.positions());
        assert_eq!(back.faces(), src.faces());
        ply_colors(&ply, n)
    };
    // the exact map: every vertex at the bottom of the scale
    let identity: Vec<u32> = (0..n as u32).collect();
    assert!(
        eval(&identity, "0.05")
            .iter()
            .all(|&c| c == [255, 255, 204])
    );
    // every vertex sent to vertex 0: error 0 there, growing with the distance from it; with
    // the top of the scale at 0.01 (a tenth of an edge or so) all but vertex 0's neighbourhood
    // is at the top
    let c = eval(&vec![0; n], "0.01");
    assert_eq!(c[0], [255, 255, 204]);
    let top = c.iter().filter(|&&x| x == [128, 0, 38]).count();
    assert!(top > n * 9 / 10, "{top} of {n} at the top");
    // a scale that is not positive is refused
    let out = bin()
        .args(["--quiet", "eval", s.to_str().unwrap(), s.to_str().unwrap()])
        .args([
            "--map",
            d.join("map.txt").to_str().unwrap(),
            "--gt-identity",
        ])
        .args([
            "--json",
            "-",
            "--error-ply",
            d.join("x.ply").to_str().unwrap(),
        ])
        .args(["--error-max", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--error-max must be a positive"));
}
