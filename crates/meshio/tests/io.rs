//! Readers and writers: round trips, tolerated variants, refused inputs, and every shared mesh.

use std::path::{Path, PathBuf};

use meshio::{
    Format, MeshError, MeshReport, PlyEncoding, TriMesh, primitives, read_mesh, read_mesh_bytes,
    read_raw_bytes, write_mesh, write_ply,
};

fn tmpdir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("meshio-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn assert_same(a: &TriMesh, b: &TriMesh) {
    assert_eq!(a.faces(), b.faces());
    assert_eq!(
        a.positions(),
        b.positions(),
        "positions must round-trip bit-exactly"
    );
}

fn awkward_mesh() -> TriMesh {
    // coordinates that need all 17 significant digits, negative and tiny values
    let s = primitives::icosphere(1);
    s.map_positions(|p| [p[0] * 1e-7 + 1.0 / 3.0, -p[1] * 12345.678901234567, p[2]])
        .unwrap()
}

#[test]
fn off_round_trip_is_exact() {
    let m = awkward_mesh();
    let p = tmpdir("off").join("m.off");
    write_mesh(&m, &p).unwrap();
    assert_same(&m, &read_mesh(&p).unwrap());
}

#[test]
fn obj_round_trip_is_exact() {
    let m = awkward_mesh();
    let p = tmpdir("obj").join("m.obj");
    write_mesh(&m, &p).unwrap();
    assert_same(&m, &read_mesh(&p).unwrap());
}

#[test]
fn ply_binary_and_ascii_round_trips_are_exact() {
    let m = awkward_mesh();
    let d = tmpdir("ply");
    let p = d.join("m.ply");
    write_mesh(&m, &p).unwrap();
    assert_same(&m, &read_mesh(&p).unwrap());
    let colors: Vec<[u8; 3]> = (0..m.n_vertices()).map(|v| [v as u8, 7, 200]).collect();
    let q = d.join("c.ply");
    write_ply(&m, Some(&colors), PlyEncoding::Ascii, &q).unwrap();
    let text = std::fs::read_to_string(&q).unwrap();
    assert!(text.contains("property uchar red"));
    // ASCII PLY writes doubles with Rust's shortest round-trip formatting
    assert_same(&m, &read_mesh(&q).unwrap());
}

#[test]
fn ply_float_coordinates_and_quads_are_read() {
    let text = "ply\nformat ascii 1.0\ncomment unit square\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\nproperty uchar red\nelement face 1\nproperty list uchar uint vertex_index\nend_header\n0 0 0 1\n1 0 0 2\n1 1 0 3\n0 1 0 4\n4 0 1 2 3\n";
    let m = read_mesh_bytes(text.as_bytes(), Path::new("sq.ply")).unwrap();
    assert_eq!(m.n_faces(), 2);
    assert!((m.total_area() - 1.0).abs() < 1e-15);
}

#[test]
fn obj_matches_tobj_geometry() {
    // tobj renumbers vertices by first use, so compare triangles as point triples
    let text = "# test\no thing\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 5 5 5\nvn 0 0 1\nf 3//1 4//1 1//1\nf 1/1/1 2/1/1 3/1/1\nf -5 -4 -2\n";
    let p = tmpdir("tobj").join("t.obj");
    std::fs::write(&p, text).unwrap();
    let ours = read_mesh(&p).unwrap();
    assert_eq!(
        ours.n_vertices(),
        5,
        "unreferenced vertices are kept in file order"
    );
    let (models, _) = tobj::load_obj(
        &p,
        &tobj::LoadOptions {
            triangulate: true,
            ..Default::default()
        },
    )
    .unwrap();
    let mesh = &models[0].mesh;
    let tri = |pos: &[f64], idx: &[u32]| -> Vec<[[i64; 3]; 3]> {
        idx.chunks(3)
            .map(|c| [c[0], c[1], c[2]].map(|i| [0, 1, 2].map(|k| pos[3 * i as usize + k] as i64)))
            .collect()
    };
    let flat: Vec<f64> = ours.positions().iter().flatten().copied().collect();
    let ours_idx: Vec<u32> = ours.faces().iter().flatten().copied().collect();
    assert_eq!(tri(&flat, &ours_idx), tri(&mesh.positions, &mesh.indices));
}

#[test]
fn off_header_variants_comments_and_polygons() {
    let one_line = "OFF 4 2 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n3 0 1 2\n3 0 2 3\n";
    let two_line = "# comment first\n\nOFF\n# counts next\n4 1 0\n0 0 0 255 0 0\n1 0 0 0 255 0 # colour columns\n1 1 0 0 0 255\n0 1 0 9 9 9\n\n4 0 1 2 3 200 100 50\n";
    let coff = "COFF\n3 1 3\n0 0 0 1 1 1 1\n1 0 0 1 1 1 1\n0 1 0 1 1 1 1\n3 0 1 2\n";
    let noff = "NOFF\r\n3 1 0\r\n0 0 0 0 0 1\r\n1 0 0 0 0 1\r\n0 1 0 0 0 1\r\n3 0 1 2\r\n";
    for (text, nf) in [(one_line, 2), (two_line, 2), (coff, 1), (noff, 1)] {
        let m = read_mesh_bytes(text.as_bytes(), Path::new("x.off"))
            .unwrap_or_else(|e| panic!("{e} for\n{text}"));
        assert_eq!(m.n_faces(), nf);
    }
    let raw = read_raw_bytes(two_line.as_bytes(), Format::Off, Path::new("x.off")).unwrap();
    assert_eq!(raw.polygons_triangulated, 1);
}

fn off_err(text: &str) -> String {
    match read_mesh_bytes(text.as_bytes(), Path::new("bad.off")) {
        Ok(_) => panic!("accepted bad input:\n{text}"),
        Err(e) => e.to_string(),
    }
}

#[test]
fn bad_off_files_are_named_errors() {
    let cases = [
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n# a comment long enough that the counts fit the file\n",
            "file ends after 2 of the 3 vertices",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n",
            "file ends after 0 of the 1 faces",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n",
            "refers to vertex 7",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n",
            "negative vertex index",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 nan 0\n0 1 0\n3 0 1 2\n",
            "non-finite coordinate",
        ),
        ("OFF\n1000000000000 1 0\n0 0 0\n", "more than a"),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 0\n0 1\n3 0 1 2\n",
            "has 2 coordinates",
        ),
        (
            "OFF\n3 1 0\n0 0 0\n1 0 x\n0 1 0\n3 0 1 2\n",
            "cannot read a coordinate",
        ),
        ("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n2 0 1\n", "at least 3"),
        ("OFF BINARY\n", "binary OFF"),
        ("4OFF\n", "unsupported OFF variant"),
        ("", "empty file"),
    ];
    for (text, want) in cases {
        let e = off_err(text);
        assert!(e.contains(want), "`{e}` should mention `{want}`");
        assert!(e.starts_with("bad.off:"), "`{e}` should name the file");
    }
    let mut junk = b"OFF\n3 1 0\n0 0 0\n".to_vec();
    junk.extend_from_slice(&[0xff, 0xfe, 0x00, 0x12, b'\n']);
    junk.extend_from_slice(b"1 0 0\n0 1 0\n3 0 1 2\n");
    let e = read_mesh_bytes(&junk, Path::new("bad.off")).unwrap_err();
    assert!(e.to_string().contains("bad.off:4: binary data"), "{e}");
}

#[test]
fn line_numbers_point_at_the_problem() {
    let e = off_err("OFF\n# c\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n\n3 0 1 9\n");
    assert!(e.starts_with("bad.off:8:"), "{e}");
}

#[test]
fn extension_and_content_must_agree() {
    let e = read_mesh_bytes(b"ply\nformat ascii 1.0\n", Path::new("m.off")).unwrap_err();
    assert!(matches!(e, MeshError::FormatMismatch { .. }), "{e}");
    let e = read_mesh_bytes(b"OFF\n0 0 0\n", Path::new("m.obj")).unwrap_err();
    assert!(matches!(e, MeshError::FormatMismatch { .. }), "{e}");
    let e = read_mesh_bytes(b"OFF\n", Path::new("m.stl")).unwrap_err();
    assert!(matches!(e, MeshError::UnknownFormat { .. }), "{e}");
}

#[test]
fn ply_huge_header_counts_are_refused_without_allocation() {
    let text = "ply\nformat binary_little_endian 1.0\nelement vertex 1000000000000\nproperty double x\nproperty double y\nproperty double z\nend_header\n";
    let e = read_mesh_bytes(text.as_bytes(), Path::new("h.ply")).unwrap_err();
    assert!(e.to_string().contains("more than"), "{e}");
}

#[test]
fn unreadable_file_is_an_io_error_with_the_path() {
    let e = read_mesh("/nonexistent/dir/m.off").unwrap_err();
    assert!(matches!(e, MeshError::Io { .. }));
    assert!(e.to_string().contains("/nonexistent/dir/m.off"));
}

/// The shared benchmark data, when present next to the repository.
fn shared_data() -> Option<PathBuf> {
    let d = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    if d.join("MANIFEST.tsv").exists() {
        Some(d)
    } else {
        eprintln!("SKIPPED: ../shared/data not found (see README: benchmark data)");
        None
    }
}

#[test]
fn every_shared_mesh_loads_with_manifest_counts() {
    let Some(d) = shared_data() else { return };
    let manifest = std::fs::read_to_string(d.join("MANIFEST.tsv")).unwrap();
    let mut checked = 0;
    for line in manifest.lines().skip(1) {
        let c: Vec<&str> = line.split('\t').collect();
        if c.len() < 5 || c[3] == "-" {
            continue;
        }
        let m = read_mesh(d.join(c[0])).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(m.n_vertices().to_string(), c[3], "{}", c[0]);
        assert_eq!(m.n_faces().to_string(), c[4], "{}", c[0]);
        let r = MeshReport::of(&m);
        assert_eq!(r.out_of_range_faces.count, 0);
        assert!(r.area > 0.0);
        checked += 1;
    }
    assert!(checked > 100, "only {checked} meshes in the manifest");
}
