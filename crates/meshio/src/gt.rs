//! Ground-truth correspondences and map files, converted at the door to 0-based
//! [`Correspondence`]s of [`SurfacePoint`]s.
//!
//! | format | meaning | function |
//! |---|---|---|
//! | same vertex ids (TOSCA, SCAPE) | vertex i ↔ vertex i | [`identity`] |
//! | same vertex ids, a sub-vertex point | face point carried to another pose by its corner ids | [`same_id_position`] |
//! | `.vts` / `.sym.vts` (TOSCA_r, FAUST_r) | one **1-based** vertex per line; `A.vts[k] ↔ B.vts[k]` | [`read_vts`], [`from_vts`] |
//! | SHREC'19 `i_j.txt` | line v: **1-based** vertex of j matching vertex v of i | [`read_vertex_list_map`] |
//! | SHREC'16 `baryc_gt` | line v: **1-based** triangle and three weights | [`read_bary_map`] |
//! | our `map.txt` | line i: **0-based** target vertex of source vertex i | [`read_vertex_list_map`], [`write_vertex_map`] |
//! | our `map.bary` | line i: **0-based** face and three weights | [`read_bary_map`], [`write_bary_map`] |

use std::path::Path;

use crate::error::{MeshError, Result};
use crate::surface_point::{Correspondence, SurfacePoint};

fn corr_err(path: &Path, line: usize, message: impl Into<String>) -> MeshError {
    MeshError::Correspondence {
        path: path.to_path_buf(),
        line,
        message: message.into(),
    }
}

fn read_bytes(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| MeshError::io(path, e))
}

fn as_text<'a>(bytes: &'a [u8], path: &Path) -> Result<&'a str> {
    std::str::from_utf8(bytes).map_err(|e| {
        let line = 1 + bytes[..e.valid_up_to()]
            .iter()
            .filter(|&&b| b == b'\n')
            .count();
        corr_err(path, line, "binary data in a text file")
    })
}

/// Non-empty, non-comment lines with their 1-based numbers.
fn records(text: &str) -> impl Iterator<Item = (usize, &str)> {
    text.lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.split('#').next().unwrap_or("").trim()))
        .filter(|(_, l)| !l.is_empty())
}

/// Whether the integers of a map file are 0- or 1-based.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Base {
    /// 0-based (our own files, numpy tools).
    Zero,
    /// 1-based (MATLAB-era files: `.vts`, SHREC'19, SHREC'16).
    One,
}

impl Base {
    fn offset(self) -> i64 {
        match self {
            Base::Zero => 0,
            Base::One => 1,
        }
    }
}

/// Same vertex ids: vertex i of the source ↔ vertex i of the target, for every i.
///
/// # Errors
/// [`MeshError::Correspondence`] when the vertex counts differ.
pub fn identity(n_source: usize, n_target: usize) -> Result<Correspondence> {
    if n_source != n_target {
        return Err(corr_err(
            Path::new("<same-id ground truth>"),
            0,
            format!(
                "same-id ground truth needs equal vertex counts, got {n_source} and {n_target}"
            ),
        ));
    }
    let pts: Vec<SurfacePoint> = (0..n_source as u32).map(SurfacePoint::Vertex).collect();
    Ok(Correspondence {
        source: pts.clone(),
        target: pts,
    })
}

/// Reads a list of vertex indices, one per line (`.vts` files are [`Base::One`]), checked against
/// `n_vertices`, returned 0-based.
///
/// # Errors
/// I/O, a non-integer line, an index below the base or ≥ `n_vertices` (with file and line).
pub fn read_vertex_list(path: impl AsRef<Path>, base: Base, n_vertices: usize) -> Result<Vec<u32>> {
    let path = path.as_ref();
    parse_vertex_list(&read_bytes(path)?, path, base, n_vertices)
}

/// Like [`read_vertex_list`] on bytes already in memory; `path` is only used in messages.
/// O(input size); allocates at most one `u32` per line.
///
/// # Errors
/// As [`read_vertex_list`] (without I/O errors), plus binary (non-UTF-8) content.
pub fn parse_vertex_list(
    bytes: &[u8],
    path: &Path,
    base: Base,
    n_vertices: usize,
) -> Result<Vec<u32>> {
    let text = as_text(bytes, path)?;
    let mut out = Vec::new();
    for (line, rec) in records(text) {
        let tok = rec.split_whitespace().next().unwrap_or("");
        let v: i64 = tok.parse().map_err(|_| {
            corr_err(
                path,
                line,
                format!("expected a vertex index, found `{tok}`"),
            )
        })?;
        let v0 = v - base.offset();
        if v0 < 0 || v0 as u64 >= n_vertices as u64 {
            return Err(corr_err(
                path,
                line,
                format!(
                    "vertex index {v} out of range for a mesh of {n_vertices} vertices ({}-based)",
                    base.offset()
                ),
            ));
        }
        out.push(v0 as u32);
    }
    Ok(out)
}

/// Reads a `.vts` / `.sym.vts` file (1-based) for a mesh of `n_vertices` vertices.
///
/// # Errors
/// As [`read_vertex_list`].
pub fn read_vts(path: impl AsRef<Path>, n_vertices: usize) -> Result<Vec<u32>> {
    read_vertex_list(path, Base::One, n_vertices)
}

/// Template ground truth: `a[k] ↔ b[k]` (both already 0-based, from [`read_vts`]).
///
/// # Errors
/// [`MeshError::Correspondence`] when the lists have different lengths.
pub fn from_vts(a: &[u32], b: &[u32]) -> Result<Correspondence> {
    if a.len() != b.len() {
        return Err(corr_err(
            Path::new("<vts>"),
            0,
            format!(
                "the two .vts lists have {} and {} entries",
                a.len(),
                b.len()
            ),
        ));
    }
    Ok(Correspondence {
        source: a.iter().map(|&v| SurfacePoint::Vertex(v)).collect(),
        target: b.iter().map(|&v| SurfacePoint::Vertex(v)).collect(),
    })
}

/// A dense vertex map: line i holds the target vertex of source vertex i (SHREC'19 `i_j.txt`
/// is [`Base::One`], our `map.txt` is [`Base::Zero`]). Checks one line per source vertex.
///
/// # Errors
/// As [`read_vertex_list`], plus a line-count mismatch.
pub fn read_vertex_list_map(
    path: impl AsRef<Path>,
    base: Base,
    n_source: usize,
    n_target: usize,
) -> Result<Correspondence> {
    let path = path.as_ref();
    let tgt = read_vertex_list(path, base, n_target)?;
    if tgt.len() != n_source {
        return Err(corr_err(
            path,
            0,
            format!(
                "{} lines for a source mesh of {n_source} vertices",
                tgt.len()
            ),
        ));
    }
    Ok(Correspondence {
        source: (0..n_source as u32).map(SurfacePoint::Vertex).collect(),
        target: tgt.into_iter().map(SurfacePoint::Vertex).collect(),
    })
}

/// A barycentric map: line i holds `face w0 w1 w2` for source vertex i (SHREC'16 `baryc_gt` is
/// [`Base::One`] for the face, our `map.bary` is [`Base::Zero`]). Weights must be a convex
/// combination (to [`crate::BARY_TOLERANCE`]); they are renormalised to sum to one.
///
/// # Errors
/// I/O, malformed lines, out-of-range faces, bad weights, line-count mismatch.
pub fn read_bary_map(
    path: impl AsRef<Path>,
    base: Base,
    n_source: usize,
    n_target_faces: usize,
) -> Result<Correspondence> {
    let path = path.as_ref();
    let target = read_bary_points(path, base, n_target_faces)?;
    if target.len() != n_source {
        return Err(corr_err(
            path,
            0,
            format!(
                "{} lines for a source mesh of {n_source} vertices",
                target.len()
            ),
        ));
    }
    Ok(Correspondence {
        source: (0..n_source as u32).map(SurfacePoint::Vertex).collect(),
        target,
    })
}

/// The points of a barycentric file (lines `face w0 w1 w2`, see [`read_bary_map`]) without a
/// line-count check: for files indexed by something other than a mesh's vertices (e.g. the
/// resampled benchmarks' `.loc`, one line per full-resolution vertex).
///
/// # Errors
/// As [`read_bary_map`], except the line count.
pub fn read_bary_points(
    path: impl AsRef<Path>,
    base: Base,
    n_target_faces: usize,
) -> Result<Vec<SurfacePoint>> {
    let path = path.as_ref();
    parse_bary_points(&read_bytes(path)?, path, base, n_target_faces)
}

/// Like [`read_bary_points`] on bytes already in memory; `path` is only used in messages.
/// O(input size); allocates at most one point per line.
///
/// # Errors
/// As [`read_bary_points`] (without I/O errors), plus binary (non-UTF-8) content.
pub fn parse_bary_points(
    bytes: &[u8],
    path: &Path,
    base: Base,
    n_target_faces: usize,
) -> Result<Vec<SurfacePoint>> {
    let text = as_text(bytes, path)?;
    let mut target = Vec::new();
    for (line, rec) in records(text) {
        let t: Vec<&str> = rec.split_whitespace().collect();
        if t.len() < 4 {
            return Err(corr_err(path, line, "expected `face w0 w1 w2`"));
        }
        let f: f64 = t[0]
            .parse()
            .map_err(|_| corr_err(path, line, format!("cannot read a face from `{}`", t[0])))?;
        if f.fract() != 0.0 || !f.is_finite() {
            return Err(corr_err(
                path,
                line,
                format!("face index `{}` is not an integer", t[0]),
            ));
        }
        let f0 = f as i64 - base.offset();
        let mut w = [0.0; 3];
        for k in 0..3 {
            w[k] = t[k + 1].parse().map_err(|_| {
                corr_err(
                    path,
                    line,
                    format!("cannot read a weight from `{}`", t[k + 1]),
                )
            })?;
        }
        if f0 < 0 {
            return Err(corr_err(
                path,
                line,
                format!("face index {f} below the base"),
            ));
        }
        let face = f0.min(u32::MAX as i64) as u32;
        SurfacePoint::Face { face, bary: w }
            .check(usize::MAX, n_target_faces)
            .map_err(|m| corr_err(path, line, m))?;
        let s: f64 = w.iter().sum(); // ≈ 1 after the check
        let p = SurfacePoint::Face {
            face,
            bary: w.map(|x| x / s),
        };
        target.push(p);
    }
    Ok(target)
}

/// The text of a vertex map file: line i = the 0-based target vertex of source vertex i.
pub fn format_vertex_map(map: &[u32]) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(8 * map.len());
    for v in map {
        let _ = writeln!(s, "{v}");
    }
    s
}

/// Writes a vertex map, line i = the 0-based target vertex of source vertex i (atomically).
///
/// # Errors
/// I/O errors.
pub fn write_vertex_map(path: impl AsRef<Path>, map: &[u32]) -> Result<()> {
    crate::io::write_atomic(path.as_ref(), format_vertex_map(map).as_bytes())
}

/// The text of a barycentric map file: line i = `face w0 w1 w2` (0-based face) for source
/// vertex i; a vertex point is written as a face containing it with a unit weight. `faces` are
/// the target's; `path` names the file in errors.
///
/// # Errors
/// [`MeshError::Correspondence`] for a vertex point in no face.
pub fn format_bary_map(
    path: &Path,
    points: &[SurfacePoint],
    target_faces: &[[u32; 3]],
    vertex_faces: impl Fn(u32) -> Option<u32>,
) -> Result<String> {
    use std::fmt::Write;
    let mut s = String::with_capacity(48 * points.len());
    for (i, p) in points.iter().enumerate() {
        let (f, w) = match *p {
            SurfacePoint::Face { face, bary } => (face, bary),
            SurfacePoint::Vertex(v) => {
                let f = vertex_faces(v).ok_or_else(|| {
                    corr_err(path, i + 1, format!("target vertex {v} is in no face"))
                })?;
                let t = target_faces[f as usize];
                let mut w = [0.0; 3];
                w[t.iter().position(|&x| x == v).unwrap_or(0)] = 1.0;
                (f, w)
            }
        };
        let _ = writeln!(s, "{f} {:?} {:?} {:?}", w[0], w[1], w[2]);
    }
    Ok(s)
}

/// Writes a barycentric map (see [`format_bary_map`]) atomically.
///
/// # Errors
/// I/O errors; [`MeshError::Correspondence`] for a vertex point in no face.
pub fn write_bary_map(
    path: impl AsRef<Path>,
    points: &[SurfacePoint],
    target_faces: &[[u32; 3]],
    vertex_faces: impl Fn(u32) -> Option<u32>,
) -> Result<()> {
    let path = path.as_ref();
    let s = format_bary_map(path, points, target_faces, vertex_faces)?;
    crate::io::write_atomic(path, s.as_bytes())
}

/// The position of a surface point of a reference mesh **carried by vertex ids** to another mesh
/// with the same vertex ids ("same id = same point", TOSCA and SCAPE): `Σ_k w_k · target[c_k]`,
/// where `c_k` are the point's corner vertices in `reference_faces` and `w_k` its weights. The
/// reference and target may have different face lists (SCAPE's edge flips): the carried point is
/// then the same convex combination of the same vertices, which lies on or next to the target
/// surface. O(1).
///
/// # Errors
/// [`MeshError::Correspondence`] for a face outside `reference_faces` or a vertex outside
/// `target_positions`.
pub fn same_id_position(
    point: &SurfacePoint,
    reference_faces: &[[u32; 3]],
    target_positions: &[[f64; 3]],
) -> Result<[f64; 3]> {
    let here = Path::new("<same-id point>");
    if let SurfacePoint::Face { face, .. } = *point
        && face as usize >= reference_faces.len()
    {
        return Err(corr_err(
            here,
            0,
            format!(
                "face {face} out of range (the reference mesh has {} faces)",
                reference_faces.len()
            ),
        ));
    }
    let mut x = [0.0; 3];
    for (v, w) in point.vertex_weights(reference_faces) {
        let p = target_positions.get(v as usize).ok_or_else(|| {
            corr_err(
                here,
                0,
                format!(
                    "vertex {v} out of range (the target mesh has {} vertices)",
                    target_positions.len()
                ),
            )
        })?;
        for k in 0..3 {
            x[k] += w * p[k];
        }
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_id_position_is_the_same_convex_combination_on_the_target() {
        let faces = [[0, 1, 2], [0, 2, 3]];
        // the target: the reference's vertices moved (another pose), same ids
        let target = [
            [0.0, 0.0, 0.0],
            [2.0, 0.0, 0.0],
            [0.0, 4.0, 0.0],
            [1.0, 1.0, 8.0],
        ];
        let p = SurfacePoint::Face {
            face: 1,
            bary: [0.25, 0.25, 0.5],
        };
        let x = same_id_position(&p, &faces, &target).unwrap();
        assert_eq!(x, [0.5, 1.5, 4.0]);
        let v = same_id_position(&SurfacePoint::Vertex(1), &faces, &target).unwrap();
        assert_eq!(v, [2.0, 0.0, 0.0]);
    }

    #[test]
    fn same_id_position_rejects_out_of_range_ids() {
        let faces = [[0, 1, 2]];
        let target = [[0.0; 3], [1.0, 0.0, 0.0]];
        let bad_face = SurfacePoint::Face {
            face: 1,
            bary: [1.0, 0.0, 0.0],
        };
        assert!(same_id_position(&bad_face, &faces, &target).is_err());
        // vertex 2 exists in the reference face but not in the (smaller) target
        let p = SurfacePoint::Face {
            face: 0,
            bary: [0.0, 0.0, 1.0],
        };
        assert!(same_id_position(&p, &faces, &target).is_err());
        assert!(same_id_position(&SurfacePoint::Vertex(5), &faces, &target).is_err());
    }
}
