//! Helpers shared by the command-line tests: running the binary, small matching settings,
//! meshes built by code with known correspondence, reading the outputs.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use meshio::{Correspondence, SurfaceLocator, SurfacePoint, TriMesh, primitives};

/// The `spatialmaps` binary.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_spatialmaps"))
}

/// A fresh folder for one test.
pub fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("spatialmaps-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Reduced settings (30 eigenfunctions, ZoomOut 10 → 30): fast on meshes of a few hundred to
/// a few thousand vertices.
pub fn small_config(dir: &Path) -> PathBuf {
    let p = dir.join("small.json");
    std::fs::write(
        &p,
        r#"{"n_eigen": 30, "k": 20, "k_zoomout_start": 10, "zoomout_k_final": 30}"#,
    )
    .unwrap();
    p
}

/// The shared benchmark data, or `None` (with the SKIPPED line) when absent.
pub fn shared_data(what: &str) -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if d.join(what).exists() {
        Some(d)
    } else {
        eprintln!("SKIPPED: ../shared/data/{what} not found");
        None
    }
}

/// The creature at rest (`subdivisions_src`) and bent (`subdivisions_tgt`), sampled
/// independently, with the exact correspondence of every source vertex (as
/// [`primitives::demo_pair`], at two resolutions).
pub fn creature_pair(
    subdivisions_src: u32,
    subdivisions_tgt: u32,
) -> (TriMesh, TriMesh, Correspondence) {
    if subdivisions_src == subdivisions_tgt {
        return primitives::demo_pair(subdivisions_src);
    }
    let rest = primitives::Creature { bend: [0.0; 6] };
    let posed = primitives::Creature {
        bend: [1.2, -1.0, 0.8, -0.7, 0.5, 0.0],
    };
    let (src, src_params) = rest.mesh(subdivisions_src, 1);
    let (tgt, tgt_params) = posed.mesh(subdivisions_tgt, 2);
    let loc = SurfaceLocator::new(&tgt_params);
    let target = src_params
        .positions()
        .iter()
        .map(|&u| loc.closest(u).unwrap().0)
        .collect();
    let corr = Correspondence {
        source: (0..src.n_vertices() as u32)
            .map(SurfacePoint::Vertex)
            .collect(),
        target,
    };
    (src, tgt, corr)
}

/// Runs `spatialmaps --quiet match SRC TGT --out OUT ARGS…`.
pub fn run_match(src: &Path, tgt: &Path, out: &Path, args: &[&str]) -> Output {
    bin()
        .args(["--quiet", "match"])
        .arg(src)
        .arg(tgt)
        .arg("--out")
        .arg(out)
        .args(args)
        .output()
        .unwrap()
}

/// Like [`run_match`], failing the test with the program's standard error when it fails.
pub fn match_ok(src: &Path, tgt: &Path, out: &Path, args: &[&str]) {
    let o = run_match(src, tgt, out, args);
    assert!(
        o.status.success(),
        "match failed: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The vertex map of `out/map.txt`.
pub fn read_map(out: &Path) -> Vec<u32> {
    std::fs::read_to_string(out.join("map.txt"))
        .unwrap()
        .lines()
        .map(|l| l.trim().parse().unwrap())
        .collect()
}

/// `out/report.json`.
pub fn read_report(out: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap()
}

/// The position of every true target point.
pub fn truth_positions(tgt: &TriMesh, truth: &[SurfacePoint]) -> Vec<[f64; 3]> {
    truth.iter().map(|p| tgt.point_position(p)).collect()
}

/// Mean Euclidean distance between `images[i]` and `truth[i]` over `which`, divided by `scale`
/// (√ of the target's area). Euclidean ≤ geodesic, so this is a lower bound of the usual
/// geodesic error; the bounds the tests use (a few percent) are far below what a wrong or
/// flipped map gives (tens of percent).
pub fn mean_error(images: &[[f64; 3]], truth: &[[f64; 3]], which: &[usize], scale: f64) -> f64 {
    let s: f64 = which
        .iter()
        .map(|&i| meshio::vec3::dist(images[i], truth[i]))
        .sum();
    let e = s / which.len() as f64 / scale;
    eprintln!("mean error {e:.4}");
    e
}

/// Writes `m` to `dir/name` and returns the path.
pub fn write(m: &TriMesh, dir: &Path, name: &str) -> PathBuf {
    let p = dir.join(name);
    meshio::write_mesh(m, &p).unwrap();
    p
}

/// The mesh with faces `drop` removed and the vertices left in no face removed too; returns
/// the new mesh and `new → old` vertex ids.
pub fn without_faces(m: &TriMesh, drop: &[usize]) -> (TriMesh, Vec<u32>) {
    let keep: Vec<[u32; 3]> = m
        .faces()
        .iter()
        .enumerate()
        .filter(|(f, _)| !drop.contains(f))
        .map(|(_, t)| *t)
        .collect();
    let holed = TriMesh::new(m.positions().to_vec(), keep).unwrap();
    let r = meshio::repair(&holed, &meshio::RepairOptions::default()).unwrap();
    (r.mesh, r.vertex_map)
}
