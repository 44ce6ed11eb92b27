//! `match --partial` on small generated meshes: a part of a sphere into the sphere; bad input
//! (a part larger than the whole, a part of several pieces, a whole with a hole) gives a clear
//! message or the documented behaviour, never a panic.

use std::path::{Path, PathBuf};
use std::process::Command;

use meshio::TriMesh;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spatialmaps"))
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spatialmaps-partial-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The faces of `m` whose vertices all satisfy `keep`, unreferenced vertices dropped.
fn piece(m: &TriMesh, keep: impl Fn([f64; 3]) -> bool) -> TriMesh {
    let faces: Vec<[u32; 3]> = m
        .faces()
        .iter()
        .filter(|f| f.iter().all(|&v| keep(m.positions()[v as usize])))
        .copied()
        .collect();
    let sub = TriMesh::new(m.positions().to_vec(), faces).unwrap();
    meshio::repair(&sub, &meshio::RepairOptions::default())
        .unwrap()
        .mesh
}

fn write(dir: &Path, name: &str, m: &TriMesh) -> String {
    let p = dir.join(name);
    meshio::write_mesh(m, &p).unwrap();
    p.to_str().unwrap().to_string()
}

fn small_config(dir: &Path) -> String {
    let p = dir.join("config.json");
    std::fs::write(
        &p,
        r#"{"n_eigen": 40, "k": 20, "k_zoomout_start": 10, "zoomout_k_final": 30}"#,
    )
    .unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn a_part_larger_than_the_whole_is_refused_in_words() {
    let d = tmp("larger");
    let whole = meshio::primitives::icosphere(3);
    let part = piece(&whole, |p| p[2] > -0.1);
    let (w, p) = (write(&d, "whole.off", &whole), write(&d, "part.off", &part));
    let out = bin()
        .args(["match", &w, &p, "--partial", "--method", "pfm", "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("must be smaller than the whole"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    // pfm without --partial
    let out = bin()
        .args(["match", &p, &w, "--method", "pfm", "--out"])
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("need --partial"));
}

#[test]
fn pieces_and_holes_have_the_documented_behaviour() {
    let d = tmp("pieces");
    let whole = meshio::primitives::icosphere(3);
    // two caps: the largest is matched, the note says so; the whole has a hole: a note
    let part = piece(&whole, |p| p[2] > 0.3 || p[2] < -0.6);
    let holed = piece(&whole, |p| p[0] <= 0.9);
    let (w, p) = (write(&d, "holed.off", &holed), write(&d, "part.off", &part));
    let cfg = small_config(&d);
    let out_dir = d.join("out");
    let out = bin()
        .args([
            "match",
            &p,
            &w,
            "--partial",
            "--method",
            "zoomout-partial",
            "--config",
            &cfg,
            "--out",
        ])
        .arg(&out_dir)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("kept the largest of 2 components"), "{err}");
    assert!(
        err.contains("boundary edges; partial matching assumes"),
        "{err}"
    );
    let map = std::fs::read_to_string(out_dir.join("map.txt")).unwrap();
    assert_eq!(map.lines().count(), part.n_vertices());
    let region = std::fs::read_to_string(out_dir.join("region.txt")).unwrap();
    assert_eq!(region.lines().count(), holed.n_vertices());
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("report.json")).unwrap())
            .unwrap();
    assert_eq!(v["partial"], true);
    assert_eq!(v["method"], "zoomout_partial");
    assert_eq!(
        v["covered_region"]["indicator"].as_array().unwrap().len(),
        holed.n_vertices()
    );
    let covered = v["covered_region"]["vertices"].as_u64().unwrap() as usize;
    assert!(covered > 0 && covered < holed.n_vertices(), "{covered}");
    // the report's count and share are those of region.txt
    assert_eq!(region.lines().filter(|l| *l == "1").count(), covered);
    let share = v["covered_region"]["share_of_vertices"].as_f64().unwrap();
    assert!((share - covered as f64 / holed.n_vertices() as f64).abs() < 1e-12);
    assert!(v["timings_s"]["wall"].as_f64().unwrap() > 0.0);
    assert!(v["options"]["pfm"].is_object() && v["options"]["spatial"].is_null());
}
