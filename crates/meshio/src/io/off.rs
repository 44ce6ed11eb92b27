//! ASCII OFF. Hand-written: no maintained crate reads f64 OFF with one-line headers (see
//! docs/ARCHITECTURE.md).
//!
//! Accepted: a header keyword `[ST][C][N]OFF` (`4OFF`/`nOFF` and `OFF BINARY` are refused),
//! the counts `nv nf [ne]` on the keyword's line or on the next non-comment line, `#` comments
//! and blank lines anywhere, extra columns after the coordinates (colours, normals, texture
//! coordinates) and after a face's indices (colours), and polygons (fan-triangulated).

use std::path::Path;

use super::{Format, Lines, RawMesh, parse_i64, parse_xyz};
use crate::error::Result;
use crate::mesh::TriMesh;

/// Shortest possible vertex record ("0 0 0\n") and face record ("3 0 0 0\n"), in bytes: a header
/// announcing more records than the file could hold is refused before anything is allocated.
const MIN_VERTEX_BYTES: u64 = 6;
const MIN_FACE_BYTES: u64 = 8;

/// The next line with content, comments stripped and trimmed.
fn next_content<'a>(lines: &mut Lines<'a>) -> Result<Option<&'a str>> {
    while let Some(l) = lines.next_line()? {
        let l = match l.find('#') {
            Some(i) => &l[..i],
            None => l,
        }
        .trim();
        if !l.is_empty() {
            return Ok(Some(l));
        }
    }
    Ok(None)
}

pub(super) fn read(bytes: &[u8], path: &Path) -> Result<RawMesh> {
    let mut lines = Lines::new(bytes, path);
    let first = next_content(&mut lines)?.ok_or_else(|| lines.error("empty file"))?;
    let mut toks = first.split_whitespace();
    let keyword = toks.next().unwrap_or("");
    let body = keyword.strip_prefix("ST").unwrap_or(keyword);
    let body = body.strip_prefix('C').unwrap_or(body);
    let body = body.strip_prefix('N').unwrap_or(body);
    if body != "OFF" {
        return Err(lines.error(if keyword.ends_with("OFF") {
            format!("unsupported OFF variant `{keyword}` (only 3-D OFF, COFF, NOFF, STOFF)")
        } else {
            format!("expected the OFF header keyword, found `{keyword}`")
        }));
    }
    let mut rest: Vec<&str> = toks.collect();
    if rest.first() == Some(&"BINARY") {
        return Err(lines.error("binary OFF is not supported; convert it to ASCII OFF or PLY"));
    }
    if rest.is_empty() {
        let l = next_content(&mut lines)?
            .ok_or_else(|| lines.error("file ends before the vertex and face counts"))?;
        rest = l.split_whitespace().collect();
    }
    if rest.len() < 2 {
        return Err(lines.error("expected `n_vertices n_faces [n_edges]`"));
    }
    let nv = parse_i64(rest[0], &lines, "the vertex count")?;
    let nf = parse_i64(rest[1], &lines, "the face count")?;
    if nv < 0 || nf < 0 {
        return Err(lines.error("negative vertex or face count"));
    }
    let (nv, nf) = (nv as u64, nf as u64);
    let need = nv
        .saturating_mul(MIN_VERTEX_BYTES)
        .saturating_add(nf.saturating_mul(MIN_FACE_BYTES));
    if need > bytes.len() as u64 {
        return Err(lines.error(format!(
            "the header announces {nv} vertices and {nf} faces, more than a {}-byte file can hold",
            bytes.len()
        )));
    }
    let (nv, nf) = (nv as usize, nf as usize);
    let mut positions = Vec::with_capacity(nv);
    let mut vertex_lines = Vec::with_capacity(nv);
    for v in 0..nv {
        let l = next_content(&mut lines)?.ok_or_else(|| {
            lines.error(format!(
                "file ends after {v} of the {nv} vertices the header announces"
            ))
        })?;
        let p = parse_xyz(&mut l.split_whitespace(), &lines, &format!("vertex {v}"))?;
        positions.push(p);
        vertex_lines.push(lines.line() as u32);
    }
    let mut faces = Vec::with_capacity(nf);
    let mut face_lines = Vec::with_capacity(nf);
    let mut polygons_triangulated = 0;
    let mut corners: Vec<i64> = Vec::new();
    for f in 0..nf {
        let l = next_content(&mut lines)?.ok_or_else(|| {
            lines.error(format!(
                "file ends after {f} of the {nf} faces the header announces"
            ))
        })?;
        let mut t = l.split_whitespace();
        let count = parse_i64(t.next().unwrap_or(""), &lines, "a face's corner count")?;
        if count < 3 {
            return Err(lines.error(format!("face {f} has {count} corners, at least 3 needed")));
        }
        // a polygon cannot have more corners than tokens on its line
        if count as usize > l.len() {
            return Err(lines.error(format!(
                "face {f} announces {count} corners on a short line"
            )));
        }
        corners.clear();
        for k in 0..count {
            let tok = t
                .next()
                .ok_or_else(|| lines.error(format!("face {f} lists {k} of its {count} corners")))?;
            let v = parse_i64(tok, &lines, "a vertex index")?;
            if v < 0 {
                return Err(lines.error(format!("face {f} has a negative vertex index {v}")));
            }
            corners.push(v);
        }
        if count > 3 {
            polygons_triangulated += 1;
        }
        for k in 1..corners.len() - 1 {
            faces.push([corners[0], corners[k], corners[k + 1]]);
            face_lines.push(lines.line() as u32);
        }
    }
    Ok(RawMesh {
        positions,
        faces,
        vertex_lines,
        face_lines,
        polygons_triangulated,
        path: path.to_path_buf(),
        format: Format::Off,
    })
}

/// ASCII OFF with full `f64` round-trip precision (shortest representation that parses back).
pub(super) fn write(mesh: &TriMesh) -> Vec<u8> {
    use std::fmt::Write;
    let mut s = String::with_capacity(40 * mesh.n_vertices() + 20 * mesh.n_faces());
    let _ = writeln!(s, "OFF\n{} {} 0", mesh.n_vertices(), mesh.n_faces());
    for p in mesh.positions() {
        let _ = writeln!(s, "{:?} {:?} {:?}", p[0], p[1], p[2]);
    }
    for t in mesh.faces() {
        let _ = writeln!(s, "3 {} {} {}", t[0], t[1], t[2]);
    }
    s.into_bytes()
}
