//! Wavefront OBJ geometry: `v x y z [w | r g b]` and `f a[/t][/n] b… c…` (1-based or negative
//! relative indices), polygons fan-triangulated; every other record is ignored.
//!
//! Hand-written rather than through `tobj`: `tobj` renumbers vertices in order of first use by a
//! face (and drops unreferenced ones), which would break "same vertex id = same point" ground
//! truth; here vertex `k` of the mesh is the `k`-th `v` record of the file. `tobj` is kept as a
//! test oracle for the geometry (see tests/io.rs).

use std::path::Path;

use super::{Format, Lines, RawMesh, parse_i64, parse_xyz};
use crate::error::Result;
use crate::mesh::TriMesh;

pub(super) fn read(bytes: &[u8], path: &Path) -> Result<RawMesh> {
    let mut lines = Lines::new(bytes, path);
    let mut positions = Vec::new();
    let mut vertex_lines = Vec::new();
    let mut faces = Vec::new();
    let mut face_lines = Vec::new();
    let mut polygons_triangulated = 0;
    let mut corners: Vec<i64> = Vec::new();
    while let Some(l) = lines.next_line()? {
        let l = match l.find('#') {
            Some(i) => &l[..i],
            None => l,
        };
        let mut t = l.split_whitespace();
        match t.next() {
            Some("v") => {
                let p = parse_xyz(&mut t, &lines, "vertex record")?;
                positions.push(p);
                vertex_lines.push(lines.line() as u32);
            }
            Some("f") => {
                corners.clear();
                for tok in t {
                    let idx = tok.split('/').next().unwrap_or("");
                    let i = parse_i64(idx, &lines, "a vertex index")?;
                    let v = match i {
                        0 => return Err(lines.error("vertex index 0 (OBJ indices are 1-based)")),
                        i if i > 0 => i - 1,
                        i => positions.len() as i64 + i, // relative: -1 is the last vertex
                    };
                    if v < 0 {
                        return Err(lines
                            .error(format!("relative index {i} points before the first vertex")));
                    }
                    corners.push(v);
                }
                if corners.len() < 3 {
                    return Err(lines.error(format!(
                        "face with {} corners, at least 3 needed",
                        corners.len()
                    )));
                }
                if corners.len() > 3 {
                    polygons_triangulated += 1;
                }
                for k in 1..corners.len() - 1 {
                    faces.push([corners[0], corners[k], corners[k + 1]]);
                    face_lines.push(lines.line() as u32);
                }
            }
            _ => {}
        }
    }
    Ok(RawMesh {
        positions,
        faces,
        vertex_lines,
        face_lines,
        polygons_triangulated,
        path: path.to_path_buf(),
        format: Format::Obj,
    })
}

pub(super) fn write(mesh: &TriMesh) -> Vec<u8> {
    use std::fmt::Write;
    let mut s = String::with_capacity(40 * mesh.n_vertices() + 20 * mesh.n_faces());
    for p in mesh.positions() {
        let _ = writeln!(s, "v {:?} {:?} {:?}", p[0], p[1], p[2]);
    }
    for t in mesh.faces() {
        let _ = writeln!(s, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    s.into_bytes()
}
