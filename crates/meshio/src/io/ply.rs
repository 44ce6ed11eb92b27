//! PLY through `ply-rs-bw` (the maintained fork of `ply-rs`): ASCII and binary, `float` or
//! `double` coordinates, any integer type for the face list (`vertex_indices` or `vertex_index`).
//! Elements other than `vertex` and `face` are read and discarded.

use std::io::{BufReader, Cursor};
use std::path::Path;

use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    Addable, DefaultElement, ElementDef, Encoding, Ply, Property, PropertyAccess,
    PropertyAccessResult, PropertyDef, PropertyType, ScalarType,
};
use ply_rs_bw::writer::Writer;

use super::{Format, RawMesh};
use crate::error::{MeshError, Result};
use crate::mesh::TriMesh;

/// Binary or ASCII payload for [`write_ply`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlyEncoding {
    /// Human-readable.
    Ascii,
    /// Compact, the usual choice.
    BinaryLittleEndian,
}

#[derive(Default)]
struct PlyVertex {
    p: [f64; 3],
}

fn scalar(p: &Property) -> Option<f64> {
    Some(match *p {
        Property::Float(v) => v as f64,
        Property::Double(v) => v,
        Property::Char(v) => v as f64,
        Property::UChar(v) => v as f64,
        Property::Short(v) => v as f64,
        Property::UShort(v) => v as f64,
        Property::Int(v) => v as f64,
        Property::UInt(v) => v as f64,
        _ => return None,
    })
}

impl PropertyAccess for PlyVertex {
    fn new() -> Self {
        PlyVertex::default()
    }
    fn set_property(&mut self, key: &str, property: Property) -> PropertyAccessResult {
        let k = match key {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => return PropertyAccessResult::Ignored,
        };
        match scalar(&property) {
            Some(v) => {
                self.p[k] = v;
                PropertyAccessResult::Set
            }
            None => PropertyAccessResult::Ignored,
        }
    }
}

#[derive(Default)]
struct PlyFace {
    corners: Vec<i64>,
}

impl PropertyAccess for PlyFace {
    fn new() -> Self {
        PlyFace::default()
    }
    fn set_property(&mut self, key: &str, property: Property) -> PropertyAccessResult {
        if key != "vertex_indices" && key != "vertex_index" {
            return PropertyAccessResult::Ignored;
        }
        self.corners = match property {
            Property::ListChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUChar(v) => v.into_iter().map(i64::from).collect(),
            Property::ListShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUShort(v) => v.into_iter().map(i64::from).collect(),
            Property::ListInt(v) => v.into_iter().map(i64::from).collect(),
            Property::ListUInt(v) => v.into_iter().map(i64::from).collect(),
            _ => return PropertyAccessResult::Ignored,
        };
        PropertyAccessResult::Set
    }
}

/// A record of an element we do not use: every property is parsed and dropped, so skipping an
/// element allocates nothing per record (a `DefaultElement` would keep a map of every record).
struct Skipped;

impl PropertyAccess for Skipped {
    fn new() -> Self {
        Skipped
    }
}

fn ply_err(path: &Path, e: impl std::fmt::Display, line: Option<usize>) -> MeshError {
    MeshError::parse(path, line.unwrap_or(0), format!("PLY: {e}"))
}

pub(super) fn read(bytes: &[u8], path: &Path) -> Result<RawMesh> {
    let mut reader = Reader::new(BufReader::new(Cursor::new(bytes)));
    let vparser = Parser::<PlyVertex>::new();
    let fparser = Parser::<PlyFace>::new();
    let oparser = Parser::<Skipped>::new();
    let header = vparser
        .read_header(&mut reader)
        .map_err(|e| ply_err(path, &e, e.line()))?;
    // Refuse, before reading, counts the file could not hold (a record takes ≥ 1 byte).
    let announced: u64 = header.elements.values().map(|e| e.count as u64).sum();
    if announced > bytes.len() as u64 {
        return Err(MeshError::parse(
            path,
            0,
            format!(
                "PLY header announces {announced} records, more than a {}-byte file can hold",
                bytes.len()
            ),
        ));
    }
    let vdef = header
        .elements
        .get("vertex")
        .ok_or_else(|| MeshError::parse(path, 0, "PLY header has no `vertex` element"))?;
    for axis in ["x", "y", "z"] {
        if !vdef.properties.contains_key(axis) {
            return Err(MeshError::parse(
                path,
                0,
                format!("PLY vertex element has no `{axis}` property"),
            ));
        }
    }
    let ascii = header.encoding == Encoding::Ascii;
    let mut positions = Vec::new();
    let mut vertex_lines = Vec::new();
    let mut faces = Vec::new();
    let mut face_lines = Vec::new();
    let mut polygons_triangulated = 0;
    for (name, def) in &header.elements {
        let start_line = reader.line() + 1;
        match name.as_str() {
            "vertex" => {
                let vs = vparser
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(|e| ply_err(path, &e, e.line()))?;
                for (k, v) in vs.into_iter().enumerate() {
                    positions.push(v.p);
                    vertex_lines.push(if ascii { (start_line + k) as u32 } else { 0 });
                }
            }
            "face" => {
                let fs = fparser
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(|e| ply_err(path, &e, e.line()))?;
                for (k, f) in fs.into_iter().enumerate() {
                    let line = if ascii { (start_line + k) as u32 } else { 0 };
                    let c = &f.corners;
                    if c.len() < 3 {
                        return Err(MeshError::parse(
                            path,
                            line as usize,
                            format!("PLY face {k} has {} corners, at least 3 needed", c.len()),
                        ));
                    }
                    if c.len() > 3 {
                        polygons_triangulated += 1;
                    }
                    for i in 1..c.len() - 1 {
                        faces.push([c[0], c[i], c[i + 1]]);
                        face_lines.push(line);
                    }
                }
            }
            _ => {
                oparser
                    .read_payload_for_element(&mut reader, def, &header)
                    .map_err(|e| ply_err(path, &e, e.line()))?;
            }
        }
    }
    Ok(RawMesh {
        positions,
        faces,
        vertex_lines,
        face_lines,
        polygons_triangulated,
        path: path.to_path_buf(),
        format: Format::Ply,
    })
}

/// Encodes a mesh as PLY with `double` coordinates, `int` face lists and, when `colors` is given
/// (one `[r, g, b]` per vertex), `uchar` vertex colours `red green blue`.
///
/// # Errors
/// [`MeshError::Write`] when `colors` has the wrong length.
pub(super) fn write(
    mesh: &TriMesh,
    colors: Option<&[[u8; 3]]>,
    encoding: PlyEncoding,
    path: &Path,
) -> Result<Vec<u8>> {
    if let Some(c) = colors
        && c.len() != mesh.n_vertices()
    {
        return Err(MeshError::Write {
            path: path.to_path_buf(),
            message: format!("{} colours for {} vertices", c.len(), mesh.n_vertices()),
        });
    }
    let mut ply = Ply::<DefaultElement>::new();
    ply.header.encoding = match encoding {
        PlyEncoding::Ascii => Encoding::Ascii,
        PlyEncoding::BinaryLittleEndian => Encoding::BinaryLittleEndian,
    };
    ply.header
        .comments
        .push("written by spatialmaps/meshio".to_string());
    let mut vdef = ElementDef::new("vertex".to_string());
    for axis in ["x", "y", "z"] {
        vdef.properties.add(PropertyDef::new(
            axis.to_string(),
            PropertyType::Scalar(ScalarType::Double),
        ));
    }
    if colors.is_some() {
        for ch in ["red", "green", "blue"] {
            vdef.properties.add(PropertyDef::new(
                ch.to_string(),
                PropertyType::Scalar(ScalarType::UChar),
            ));
        }
    }
    ply.header.elements.add(vdef);
    let mut fdef = ElementDef::new("face".to_string());
    fdef.properties.add(PropertyDef::new(
        "vertex_indices".to_string(),
        PropertyType::List(ScalarType::UChar, ScalarType::Int),
    ));
    ply.header.elements.add(fdef);
    let mut vertices = Vec::with_capacity(mesh.n_vertices());
    for (v, p) in mesh.positions().iter().enumerate() {
        let mut e = DefaultElement::new();
        e.insert("x".to_string(), Property::Double(p[0]));
        e.insert("y".to_string(), Property::Double(p[1]));
        e.insert("z".to_string(), Property::Double(p[2]));
        if let Some(c) = colors {
            e.insert("red".to_string(), Property::UChar(c[v][0]));
            e.insert("green".to_string(), Property::UChar(c[v][1]));
            e.insert("blue".to_string(), Property::UChar(c[v][2]));
        }
        vertices.push(e);
    }
    let faces = mesh
        .faces()
        .iter()
        .map(|t| {
            let mut e = DefaultElement::new();
            e.insert(
                "vertex_indices".to_string(),
                Property::ListInt(t.iter().map(|&v| v as i32).collect()),
            );
            e
        })
        .collect();
    ply.payload.insert("vertex".to_string(), vertices);
    ply.payload.insert("face".to_string(), faces);
    let mut out = Vec::new();
    Writer::new()
        .write_ply(&mut out, &mut ply)
        .map_err(|e| MeshError::Write {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
    Ok(out)
}

/// The bytes of a PLY file (see [`write_ply`]); `path` names the file in errors.
///
/// # Errors
/// [`MeshError::Write`] when `colors` has not one entry per vertex.
pub fn encode_ply(
    mesh: &TriMesh,
    colors: Option<&[[u8; 3]]>,
    encoding: PlyEncoding,
    path: &Path,
) -> Result<Vec<u8>> {
    write(mesh, colors, encoding, path)
}

/// Writes a PLY file, optionally with per-vertex colours (for looking at maps in MeshLab,
/// Blender, …), atomically (temporary file + rename).
///
/// # Errors
/// I/O errors and [`MeshError::Write`] when `colors` has not one entry per vertex.
pub fn write_ply(
    mesh: &TriMesh,
    colors: Option<&[[u8; 3]]>,
    encoding: PlyEncoding,
    path: impl AsRef<Path>,
) -> Result<()> {
    let path = path.as_ref();
    let bytes = write(mesh, colors, encoding, path)?;
    super::write_atomic(path, &bytes)
}
