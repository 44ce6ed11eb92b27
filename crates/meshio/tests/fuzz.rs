//! Property tests: arbitrary bytes and mutated valid files never make a reader panic; they give an
//! `Err` or a valid mesh.

use std::path::Path;

use meshio::{Format, MeshReport, PlyEncoding, primitives, read_mesh_bytes, read_raw_bytes};
use proptest::prelude::*;

fn valid_files() -> Vec<(&'static str, Vec<u8>)> {
    let m = primitives::icosphere(0);
    let d = std::env::temp_dir().join(format!("meshio-fuzz-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let mut out = Vec::new();
    for (name, enc) in [
        ("a.off", None),
        ("a.obj", None),
        ("a.ply", Some(PlyEncoding::Ascii)),
        ("b.ply", Some(PlyEncoding::BinaryLittleEndian)),
    ] {
        let p = d.join(name);
        match enc {
            None => meshio::write_mesh(&m, &p).unwrap(),
            Some(e) => meshio::write_ply(&m, None, e, &p).unwrap(),
        }
        let ext: &'static str = if name.ends_with("off") {
            "x.off"
        } else if name.ends_with("obj") {
            "x.obj"
        } else {
            "x.ply"
        };
        out.push((ext, std::fs::read(&p).unwrap()));
    }
    out
}

fn check(bytes: &[u8], name: &str) {
    match read_mesh_bytes(bytes, Path::new(name)) {
        Ok(m) => {
            assert!(m.positions().iter().flatten().all(|c| c.is_finite()));
            assert!(
                m.faces()
                    .iter()
                    .flatten()
                    .all(|&v| (v as usize) < m.n_vertices())
            );
        }
        Err(e) => assert!(!e.to_string().is_empty()),
    }
    let fmt = Format::from_path(Path::new(name)).unwrap();
    if let Ok(raw) = read_raw_bytes(bytes, fmt, Path::new(name)) {
        let _ = MeshReport::of_raw(&raw);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..512),
                                   which in 0usize..3) {
        let name = ["x.off", "x.obj", "x.ply"][which];
        check(&bytes, name);
        // and with a plausible header in front
        let mut prefixed = match which { 0 => b"OFF\n".to_vec(), 1 => b"v ".to_vec(), _ => b"ply\n".to_vec() };
        prefixed.extend_from_slice(&bytes);
        check(&prefixed, name);
    }

    #[test]
    fn mutated_valid_files_never_panic(which in 0usize..4,
                                       edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..8)) {
        let files = valid_files();
        let (name, mut bytes) = files[which].clone();
        for (idx, byte, op) in edits {
            if bytes.is_empty() { break; }
            let i = idx.index(bytes.len());
            match op {
                0 => bytes[i] = byte,
                1 => { bytes.insert(i, byte); }
                _ => { bytes.truncate(i); }
            }
        }
        check(&bytes, name);
    }
}

#[test]
fn raw_report_counts_what_the_validator_refuses() {
    let text = "OFF\n4 2 0\n0 0 0\n1 0 0\n0 1 nan\n1 1 0\n3 0 1 2\n3 0 1 9\n";
    let raw = read_raw_bytes(text.as_bytes(), Format::Off, Path::new("r.off")).unwrap();
    let r = MeshReport::of_raw(&raw);
    assert_eq!(r.non_finite_vertices.examples, vec![2]);
    assert_eq!(r.out_of_range_faces.examples, vec![1]);
    assert_eq!(r.faces, 2);
    assert!(raw.into_mesh().is_err());
}

#[test]
fn inputs_the_fuzzer_found_are_read_without_panicking() {
    // `cargo xtask fuzz` inputs that panicked in the boundary-loop walk (an open chain at a
    // vertex without an outgoing boundary edge): obj #2153 and off #1097 of seed 0x5EED
    let obj = "v 0.0 0e0 0.000\nv 1e0 0.000 0.0\nv 0e0 1e0 0\nv 2.000 0.000 0.000\n\
               v 9 9.000 9.000\nf 1 2 3\nf 1 1 3\n";
    let off = "# generated\nOFF\n5 5 0\n0e0 -1e308 0\n1e0 0.0 0e0\n0.0 1.0 0\n2e0 0e0 0.000\n\
               \x20 # comment\n\n9.0 9 9.000\n3 0 1 2\n3 2 1 0\n3 0 1 3\n3 0 0 2\n3 0 0 3\n";
    for (text, name) in [(obj, "x.obj"), (off, "x.off")] {
        check(text.as_bytes(), name);
        let m = read_mesh_bytes(text.as_bytes(), Path::new(name)).unwrap();
        let r = MeshReport::of(&m);
        assert!(
            r.degenerate_faces.count > 0 && r.boundary_loops > 0,
            "{name}"
        );
        // the OFF's -1e308 coordinate makes every face degenerate at the bbox's scale
        match meshio::repair(&m, &meshio::RepairOptions::default()) {
            Ok(rep) => assert_eq!(MeshReport::of(&rep.mesh).degenerate_faces.count, 0),
            Err(e) => assert!(
                name == "x.off" && e.to_string().contains("nothing left"),
                "{e}"
            ),
        }
    }
}
