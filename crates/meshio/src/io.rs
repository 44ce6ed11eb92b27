//! Reading and writing meshes: OFF (hand parser), PLY (`ply-rs-bw`), OBJ (hand parser).
//!
//! Every reader first produces a [`RawMesh`]: the file's vertices and triangles exactly as written
//! (indices not yet checked against the vertex count, coordinates not yet checked for finiteness),
//! each with the line it came from. [`RawMesh::into_mesh`] validates it into a [`TriMesh`] and names
//! the file and line of the first problem; [`crate::MeshReport::of_raw`] counts every problem instead.

use std::path::{Path, PathBuf};

use crate::error::{MeshError, Result};
use crate::mesh::TriMesh;

mod obj;
mod off;
mod ply;

pub use ply::{PlyEncoding, encode_ply, write_ply};

/// The mesh file formats the crate reads and writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum Format {
    /// Object File Format (ASCII; `OFF`, `COFF`, `NOFF`, `CNOFF`, `STOFF` headers).
    Off,
    /// Stanford PLY (ASCII or binary, float or double coordinates).
    Ply,
    /// Wavefront OBJ (`v` and `f` records; everything else ignored).
    Obj,
}

impl Format {
    /// The format named by a path's extension (case-insensitive).
    ///
    /// # Errors
    /// [`MeshError::UnknownFormat`] for any other extension.
    pub fn from_path(path: &Path) -> Result<Format> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        match ext.as_deref() {
            Some("off") => Ok(Format::Off),
            Some("ply") => Ok(Format::Ply),
            Some("obj") => Ok(Format::Obj),
            _ => Err(MeshError::UnknownFormat {
                path: path.to_path_buf(),
            }),
        }
    }

    fn name(self) -> &'static str {
        match self {
            Format::Off => "OFF",
            Format::Ply => "PLY",
            Format::Obj => "OBJ",
        }
    }
}

/// What the first bytes of a file look like (used to check content against extension).
fn sniff(bytes: &[u8]) -> Option<Format> {
    let start = bytes
        .iter()
        .position(|b| !b.is_ascii_whitespace())
        .unwrap_or(bytes.len());
    let head = &bytes[start..bytes.len().min(start + 16)];
    if head.starts_with(b"ply") {
        return Some(Format::Ply);
    }
    let word: Vec<u8> = head
        .iter()
        .take_while(|b| b.is_ascii_alphanumeric())
        .copied()
        .collect();
    if word.ends_with(b"OFF") {
        return Some(Format::Off);
    }
    if matches!(
        word.as_slice(),
        b"v" | b"vn" | b"vt" | b"f" | b"o" | b"g" | b"s" | b"mtllib" | b"usemtl"
    ) {
        return Some(Format::Obj);
    }
    None
}

/// A mesh as written in a file, before validation.
#[derive(Clone, Debug)]
pub struct RawMesh {
    /// Vertex positions as read (may contain NaN or infinities).
    pub positions: Vec<[f64; 3]>,
    /// Triangles as read, 0-based (may be negative or ≥ the vertex count). Polygons are already
    /// fan-triangulated `(v0, v_i, v_{i+1})`.
    pub faces: Vec<[i64; 3]>,
    /// 1-based line of each vertex record (0 for binary payloads).
    pub vertex_lines: Vec<u32>,
    /// 1-based line of each triangle's record (0 for binary payloads).
    pub face_lines: Vec<u32>,
    /// Number of polygons with more than three corners that were triangulated.
    pub polygons_triangulated: usize,
    /// The file it came from.
    pub path: PathBuf,
    /// Its format.
    pub format: Format,
}

impl RawMesh {
    /// Validates into a [`TriMesh`].
    ///
    /// # Errors
    /// [`MeshError::Parse`] naming the file and line of the first non-finite coordinate or
    /// out-of-range index, or [`MeshError::Empty`] for a file without vertices.
    pub fn into_mesh(self) -> Result<TriMesh> {
        let n = self.positions.len();
        for (v, p) in self.positions.iter().enumerate() {
            if let Some(c) = p.iter().find(|c| !c.is_finite()) {
                return Err(MeshError::parse(
                    &self.path,
                    self.vertex_lines.get(v).copied().unwrap_or(0) as usize,
                    format!("vertex {v} has a non-finite coordinate {c}"),
                ));
            }
        }
        let mut faces = Vec::with_capacity(self.faces.len());
        for (f, t) in self.faces.iter().enumerate() {
            if let Some(&v) = t.iter().find(|&&v| v < 0 || v as u64 >= n as u64) {
                return Err(MeshError::parse(
                    &self.path,
                    self.face_lines.get(f).copied().unwrap_or(0) as usize,
                    format!("face refers to vertex {v}, but the file has {n} vertices (0-based)"),
                ));
            }
            faces.push([t[0] as u32, t[1] as u32, t[2] as u32]);
        }
        if n == 0 {
            return Err(MeshError::Empty {
                what: "the file has no vertices",
            });
        }
        TriMesh::new(self.positions, faces)
    }
}

/// Reads the raw content of a mesh file; the format follows the extension and is checked
/// against the content. O(file size); never allocates more than a small multiple of the file size.
///
/// # Errors
/// I/O errors, [`MeshError::UnknownFormat`], [`MeshError::FormatMismatch`], and
/// [`MeshError::Parse`] with file and line for malformed content (truncation, wrong counts,
/// bad numbers, binary junk in ASCII files, counts larger than the file could hold).
pub fn read_raw(path: impl AsRef<Path>) -> Result<RawMesh> {
    let path = path.as_ref();
    let format = Format::from_path(path)?;
    let bytes = std::fs::read(path).map_err(|e| MeshError::io(path, e))?;
    read_raw_bytes(&bytes, format, path)
}

/// Like [`read_raw`] on bytes already in memory; `path` is only used in messages.
///
/// # Errors
/// As [`read_raw`].
pub fn read_raw_bytes(bytes: &[u8], format: Format, path: &Path) -> Result<RawMesh> {
    if let Some(found) = sniff(bytes)
        && found != format
    {
        return Err(MeshError::FormatMismatch {
            path: path.to_path_buf(),
            expected: format.name(),
            found: found.name(),
        });
    }
    match format {
        Format::Off => off::read(bytes, path),
        Format::Ply => ply::read(bytes, path),
        Format::Obj => obj::read(bytes, path),
    }
}

/// Reads and validates a mesh (OFF, PLY or OBJ by extension).
///
/// ```no_run
/// let mesh = meshio::read_mesh("../shared/data/TOSCA_r/off/cat0.off")?;
/// println!("{} vertices", mesh.n_vertices());
/// # Ok::<(), meshio::MeshError>(())
/// ```
///
/// # Errors
/// As [`read_raw`] and [`RawMesh::into_mesh`].
pub fn read_mesh(path: impl AsRef<Path>) -> Result<TriMesh> {
    read_raw(path)?.into_mesh()
}

/// Like [`read_mesh`] on bytes in memory (`path` names the source in messages and, through its
/// extension, the format).
///
/// # Errors
/// As [`read_mesh`].
pub fn read_mesh_bytes(bytes: &[u8], path: &Path) -> Result<TriMesh> {
    read_raw_bytes(bytes, Format::from_path(path)?, path)?.into_mesh()
}

/// Writes a mesh, in the format named by the extension (PLY as binary little-endian).
/// The file is written to a temporary sibling and renamed, so it is never left half-written.
///
/// # Errors
/// I/O errors and [`MeshError::UnknownFormat`].
pub fn write_mesh(mesh: &TriMesh, path: impl AsRef<Path>) -> Result<()> {
    let path = path.as_ref();
    let bytes = match Format::from_path(path)? {
        Format::Off => off::write(mesh),
        Format::Obj => obj::write(mesh),
        Format::Ply => ply::write(mesh, None, PlyEncoding::BinaryLittleEndian, path)?,
    };
    write_atomic(path, &bytes)
}

/// Writes `bytes` to `path` through a temporary file in the same folder and a rename.
///
/// # Errors
/// I/O errors, with the path.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|e| MeshError::io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        MeshError::io(path, e)
    })
}

/// Line-oriented text access shared by the ASCII parsers: splits on `\n`, strips `\r`, checks
/// UTF-8 per line, and tracks 1-based line numbers.
pub(crate) struct Lines<'a> {
    bytes: &'a [u8],
    pos: usize,
    line: usize,
    path: &'a Path,
}

impl<'a> Lines<'a> {
    pub(crate) fn new(bytes: &'a [u8], path: &'a Path) -> Self {
        Lines {
            bytes,
            pos: 0,
            line: 0,
            path,
        }
    }

    /// The next line (without terminator), or `None` at the end.
    pub(crate) fn next_line(&mut self) -> Result<Option<&'a str>> {
        if self.pos >= self.bytes.len() {
            return Ok(None);
        }
        let rest = &self.bytes[self.pos..];
        let end = rest.iter().position(|&b| b == b'\n').unwrap_or(rest.len());
        let mut raw = &rest[..end];
        self.pos += end + 1;
        self.line += 1;
        if raw.last() == Some(&b'\r') {
            raw = &raw[..raw.len() - 1];
        }
        match std::str::from_utf8(raw) {
            Ok(s) if !s.contains('\0') => Ok(Some(s)),
            _ => Err(self.error("binary data in a text file")),
        }
    }

    pub(crate) fn line(&self) -> usize {
        self.line
    }

    pub(crate) fn error(&self, message: impl Into<String>) -> MeshError {
        MeshError::parse(self.path, self.line, message)
    }
}

/// Parses a float token, naming it in the error.
pub(crate) fn parse_f64(tok: &str, lines: &Lines<'_>, what: &str) -> Result<f64> {
    tok.parse::<f64>()
        .map_err(|_| lines.error(format!("cannot read {what} from `{}`", clip(tok))))
}

/// Parses the first three tokens of `t` as a position; `what` names the record in the error
/// ("vertex 12", "vertex record").
pub(crate) fn parse_xyz<'a>(
    t: &mut impl Iterator<Item = &'a str>,
    lines: &Lines<'_>,
    what: &str,
) -> Result<[f64; 3]> {
    let mut p = [0.0; 3];
    for (k, c) in p.iter_mut().enumerate() {
        let tok = t
            .next()
            .ok_or_else(|| lines.error(format!("{what} has {k} coordinates, expected 3")))?;
        *c = parse_f64(tok, lines, "a coordinate")?;
    }
    Ok(p)
}

/// Parses an integer token, naming it in the error.
pub(crate) fn parse_i64(tok: &str, lines: &Lines<'_>, what: &str) -> Result<i64> {
    tok.parse::<i64>()
        .map_err(|_| lines.error(format!("cannot read {what} from `{}`", clip(tok))))
}

fn clip(s: &str) -> String {
    if s.chars().count() > 24 {
        format!("{}…", s.chars().take(24).collect::<String>())
    } else {
        s.to_string()
    }
}
