//! numpy arrays ⇄ meshes, point lists and correspondences, checked at the door.

use meshio::{Correspondence, SurfacePoint, TriMesh};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;

use crate::errors::{Error, Result};

/// The shape of an array as Python prints it, `(5, 2)`.
fn shape(s: &[usize]) -> String {
    match s {
        [n] => format!("({n},)"),
        _ => format!(
            "({})",
            s.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

/// The rows of an `(n, 3)` array (any memory layout).
fn rows3<T: Copy + numpy::Element>(
    a: &PyReadonlyArray2<'_, T>,
    what: &str,
    name: &str,
) -> Result<Vec<[T; 3]>> {
    let v = a.as_array();
    if v.ncols() != 3 {
        return Err(Error::input(format!(
            "{what}: {name} must be an ({}, 3) array, got shape {}",
            if name == "faces" { "m" } else { "n" },
            shape(v.shape())
        )));
    }
    Ok(v.rows().into_iter().map(|r| [r[0], r[1], r[2]]).collect())
}

/// Triangles from an `(m, 3)` integer array, every index in `0..n` (0-based).
fn faces(f: &PyReadonlyArray2<'_, i64>, n: usize, what: &str) -> Result<Vec<[u32; 3]>> {
    let rows = rows3(f, what, "faces")?;
    let mut out = Vec::with_capacity(rows.len());
    for (k, t) in rows.iter().enumerate() {
        if let Some(&v) = t.iter().find(|&&v| v < 0 || v as u64 >= n as u64) {
            // the message of meshio::MeshError::IndexOutOfRange
            return Err(Error::input(format!(
                "{what}: face {k} refers to vertex {v}, but the mesh has {n} vertices"
            )));
        }
        out.push(t.map(|v| v as u32));
    }
    Ok(out)
}

/// A mesh from `(n, 3)` float64 vertices and `(m, 3)` int64 faces (0-based), validated by
/// [`TriMesh::new`]; `what` names it in messages (`source`, `target`, `mesh`).
///
/// # Errors
/// [`crate::errors::Kind::Input`] for wrong shapes, out-of-range indices, non-finite coordinates.
pub fn mesh(
    v: &PyReadonlyArray2<'_, f64>,
    f: &PyReadonlyArray2<'_, i64>,
    what: &str,
) -> Result<TriMesh> {
    let positions = rows3(v, what, "vertices")?;
    let tris = faces(f, positions.len(), what)?;
    TriMesh::new(positions, tris).map_err(|e| Error::from(e).context(what))
}

/// The vertices of a mesh as an `(n, 3)` float64 array.
pub fn vertices_array<'py>(py: Python<'py>, mesh: &TriMesh) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = mesh.positions().iter().flatten().copied().collect();
    Array2::from_shape_vec((mesh.n_vertices(), 3), flat)
        .expect("n × 3 values")
        .into_pyarray(py)
}

/// The faces of a mesh as an `(m, 3)` int64 array.
pub fn faces_array<'py>(py: Python<'py>, mesh: &TriMesh) -> Bound<'py, PyArray2<i64>> {
    let flat: Vec<i64> = mesh.faces().iter().flatten().map(|&v| v as i64).collect();
    Array2::from_shape_vec((mesh.n_faces(), 3), flat)
        .expect("m × 3 values")
        .into_pyarray(py)
}

/// A 1-D array from a vector.
pub fn array1<'py, T: numpy::Element>(py: Python<'py>, v: Vec<T>) -> Bound<'py, PyArray1<T>> {
    PyArray1::from_vec(py, v)
}

/// An `(n, q)` array from row-major values.
pub fn array2<'py, T: numpy::Element>(
    py: Python<'py>,
    flat: Vec<T>,
    n: usize,
    q: usize,
) -> Bound<'py, PyArray2<T>> {
    Array2::from_shape_vec((n, q), flat)
        .expect("n × q values")
        .into_pyarray(py)
}

/// A faer matrix as an `(n, q)` float64 array.
pub fn mat_array<'py>(py: Python<'py>, m: faer::MatRef<'_, f64>) -> Bound<'py, PyArray2<f64>> {
    let (n, q) = (m.nrows(), m.ncols());
    let mut flat = Vec::with_capacity(n * q);
    for i in 0..n {
        for j in 0..q {
            flat.push(m[(i, j)]);
        }
    }
    array2(py, flat, n, q)
}

/// A vertex list (0-based) checked against `n_vertices`.
pub fn vertex_list(
    a: &PyReadonlyArray1<'_, i64>,
    n_vertices: usize,
    what: &str,
) -> Result<Vec<u32>> {
    let v = a.as_array();
    let mut out = Vec::with_capacity(v.len());
    for (k, &x) in v.iter().enumerate() {
        if x < 0 || x as u64 >= n_vertices as u64 {
            return Err(Error::input(format!(
                "{what}: entry {k} is vertex {x}, out of range (the mesh has {n_vertices} vertices)"
            )));
        }
        out.push(x as u32);
    }
    Ok(out)
}

/// Surface points from `faces` (k,) and barycentric weights (k, 3), checked and renormalized to
/// sum to one as [`meshio::gt::read_bary_points`] does with a file.
pub fn bary_points(
    faces: &PyReadonlyArray1<'_, i64>,
    bary: &PyReadonlyArray2<'_, f64>,
    n_faces: usize,
    what: &str,
) -> Result<Vec<SurfacePoint>> {
    let f = faces.as_array();
    let w = rows3(bary, what, "barycentric weights")?;
    if f.len() != w.len() {
        return Err(Error::input(format!(
            "{what}: {} faces for {} rows of barycentric weights",
            f.len(),
            w.len()
        )));
    }
    let mut out = Vec::with_capacity(w.len());
    for (k, (&face, w)) in f.iter().zip(w).enumerate() {
        if face < 0 {
            return Err(Error::input(format!(
                "{what}: point {k}: face {face} out of range (the mesh has {n_faces} faces)"
            )));
        }
        let face = face.min(u32::MAX as i64) as u32;
        SurfacePoint::Face { face, bary: w }
            .check(usize::MAX, n_faces)
            .map_err(|m| Error::input(format!("{what}: point {k}: {m}")))?;
        let s: f64 = w.iter().sum();
        out.push(SurfacePoint::Face {
            face,
            bary: w.map(|x| x / s),
        });
    }
    Ok(out)
}

/// Surface points as face indices and barycentric weights: a vertex becomes the first face
/// containing it with a unit weight at its corner (as `map.bary` is written by
/// [`meshio::gt::write_bary_map`]).
///
/// # Errors
/// A vertex point in no face.
pub fn points_to_faces(points: &[SurfacePoint], mesh: &TriMesh) -> Result<(Vec<i64>, Vec<f64>)> {
    let topo = mesh.topology();
    let mut faces = Vec::with_capacity(points.len());
    let mut bary = Vec::with_capacity(3 * points.len());
    for (i, p) in points.iter().enumerate() {
        let (f, w) = match *p {
            SurfacePoint::Face { face, bary } => (face, bary),
            SurfacePoint::Vertex(v) => {
                let f = *topo.vertex_faces(v as usize).first().ok_or_else(|| {
                    Error::input(format!("point {i}: target vertex {v} is in no face"))
                })?;
                let t = mesh.faces()[f as usize];
                let mut w = [0.0; 3];
                w[t.iter().position(|&x| x == v).unwrap_or(0)] = 1.0;
                (f, w)
            }
        };
        faces.push(f as i64);
        bary.extend_from_slice(&w);
    }
    Ok((faces, bary))
}

/// A predicted map or a ground truth as the Python layer hands it over: a tag and arrays.
pub enum Points<'py> {
    /// `("vertices", v)`: one target vertex per entry.
    Vertices(PyReadonlyArray1<'py, i64>),
    /// `("bary", faces, weights)`: one target surface point per entry.
    Bary(PyReadonlyArray1<'py, i64>, PyReadonlyArray2<'py, f64>),
}

impl<'py> Points<'py> {
    /// Parses `("vertices", v)` or `("bary", faces, weights)`.
    pub fn extract(obj: &Bound<'py, PyAny>) -> PyResult<Points<'py>> {
        let tag: String = obj.get_item(0)?.extract()?;
        match tag.as_str() {
            "vertices" => Ok(Points::Vertices(obj.get_item(1)?.extract()?)),
            "bary" => Ok(Points::Bary(
                obj.get_item(1)?.extract()?,
                obj.get_item(2)?.extract()?,
            )),
            other => Err(pyo3::exceptions::PyValueError::new_err(format!(
                "unknown point-list kind `{other}`"
            ))),
        }
    }

    /// The target points, checked against the target mesh.
    pub fn points(&self, target: &TriMesh, what: &str) -> Result<Vec<SurfacePoint>> {
        match self {
            Points::Vertices(v) => Ok(vertex_list(v, target.n_vertices(), what)?
                .into_iter()
                .map(SurfacePoint::Vertex)
                .collect()),
            Points::Bary(f, w) => bary_points(f, w, target.n_faces(), what),
        }
    }
}

/// A ground truth as the Python layer hands it over.
pub enum Truth<'py> {
    /// Same vertex ids ([`meshio::gt::identity`]).
    Identity,
    /// One target point per source vertex (a `--gt-map` / `--gt-bary` file).
    PerVertex(Points<'py>),
    /// Pairs of source and target vertices (two `.vts` files, 0-based).
    Pairs(PyReadonlyArray1<'py, i64>, PyReadonlyArray1<'py, i64>),
}

impl<'py> Truth<'py> {
    /// Parses `("identity",)`, `("per_vertex", points)` or `("pairs", a, b)`.
    pub fn extract(obj: &Bound<'py, PyAny>) -> PyResult<Truth<'py>> {
        let tag: String = obj.get_item(0)?.extract()?;
        match tag.as_str() {
            "identity" => Ok(Truth::Identity),
            "per_vertex" => Ok(Truth::PerVertex(Points::extract(&obj.get_item(1)?)?)),
            "pairs" => Ok(Truth::Pairs(
                obj.get_item(1)?.extract()?,
                obj.get_item(2)?.extract()?,
            )),
            other => Err(pyo3::exceptions::PyValueError::new_err(format!(
                "unknown ground-truth kind `{other}`"
            ))),
        }
    }

    /// The correspondence between `source` and `target`, checked as the `eval` command checks
    /// its files.
    pub fn correspondence(
        &self,
        source: &TriMesh,
        target: &TriMesh,
        what: &str,
    ) -> Result<Correspondence> {
        match self {
            Truth::Identity => Ok(meshio::gt::identity(
                source.n_vertices(),
                target.n_vertices(),
            )?),
            Truth::PerVertex(p) => {
                let target_points = p.points(target, what)?;
                if target_points.len() != source.n_vertices() {
                    return Err(Error::input(format!(
                        "{what}: {} points for a source mesh of {} vertices",
                        target_points.len(),
                        source.n_vertices()
                    )));
                }
                Ok(Correspondence {
                    source: (0..source.n_vertices() as u32)
                        .map(SurfacePoint::Vertex)
                        .collect(),
                    target: target_points,
                })
            }
            Truth::Pairs(a, b) => {
                let a = vertex_list(a, source.n_vertices(), &format!("{what} (source)"))?;
                let b = vertex_list(b, target.n_vertices(), &format!("{what} (target)"))?;
                Ok(meshio::gt::from_vts(&a, &b)?)
            }
        }
    }
}
