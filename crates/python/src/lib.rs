//! # spatialmaps (Python) — the native module `spatialmaps._core`
//!
//! The Rust half of the `spatialmaps` Python package (built with maturin as an abi3 wheel; the
//! Python half in `python/spatialmaps/` converts dtypes, builds `scipy.sparse` matrices and the
//! `Result` object, and documents every function). Each function here takes numpy arrays of
//! exact dtypes (vertices `float64 (n, 3)`, faces `int64 (m, 3)`, 0-based), copies them into
//! the crates' types, **releases the GIL** for the work, and returns new numpy arrays. Errors
//! become the exceptions of `spatialmaps._errors` with the messages the `spatialmaps` command
//! prints (module `errors`).
//!
//! | Python | crates |
//! |---|---|
//! | `match` | [`pipeline::run_method`] with [`pipeline::Options::default`] and the CLI's settings |
//! | `laplacian`, `eigs`, `wks`, `hks` | [`spectral`] |
//! | `geodesics` | [`geodesics::distances`] |
//! | `evaluate` | [`eval::evaluate_pair`], the `eval` command's JSON |
//! | `read_mesh`, `write_mesh`, `read_vts`, `demo_pair` | [`meshio`] |
//!
//! The module needs a Python interpreter to be loaded, so its tests are the pytest suite of
//! `crates/python/tests`.

mod convert;
mod errors;
mod matching;
mod partial;

use std::path::PathBuf;

use meshio::{SurfacePoint, TriMesh};
use numpy::{PyArray1, PyArray2, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use convert::{Points, Truth, array1, array2, faces_array, mat_array, vertices_array};
use errors::{Error, Kind};

/// Arrays of a mesh: `(vertices (n, 3) float64, faces (m, 3) int64)`.
type MeshArrays<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<i64>>);

/// The Laplacian kind of a `robust` flag.
fn kind(robust: bool) -> spectral::LaplacianKind {
    if robust {
        spectral::LaplacianKind::Robust
    } else {
        spectral::LaplacianKind::Cotangent
    }
}

/// faer parallelism for a thread count (1 = sequential), as the CLI's `--threads`.
fn par(threads: usize) -> faer::Par {
    if threads <= 1 {
        faer::Par::Seq
    } else {
        faer::Par::rayon(threads)
    }
}

/// Reads a mesh file (`.off`, `.ply`, `.obj`).
#[pyfunction]
fn read_mesh<'py>(py: Python<'py>, path: PathBuf) -> PyResult<MeshArrays<'py>> {
    let mesh = py.detach(|| meshio::read_mesh(&path).map_err(Error::from))?;
    Ok((vertices_array(py, &mesh), faces_array(py, &mesh)))
}

/// Writes a mesh in the format named by the extension.
#[pyfunction]
fn write_mesh(
    py: Python<'_>,
    path: PathBuf,
    v: PyReadonlyArray2<'_, f64>,
    f: PyReadonlyArray2<'_, i64>,
) -> PyResult<()> {
    let mesh = convert::mesh(&v, &f, "mesh")?;
    py.detach(|| meshio::write_mesh(&mesh, &path).map_err(Error::from))?;
    Ok(())
}

/// A `.vts` file (1-based indices) as 0-based vertex indices.
#[pyfunction]
fn read_vts<'py>(py: Python<'py>, path: PathBuf) -> PyResult<Bound<'py, PyArray1<i64>>> {
    let v = py.detach(|| {
        meshio::gt::read_vertex_list(&path, meshio::gt::Base::One, u32::MAX as usize)
            .map_err(Error::from)
    })?;
    Ok(array1(py, v.into_iter().map(i64::from).collect()))
}

/// The demo pair: `(v1, f1, v2, f2, truth_faces, truth_bary)`.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn demo_pair<'py>(
    py: Python<'py>,
    subdivisions: u32,
) -> PyResult<(
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<i64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray2<i64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray2<f64>>,
)> {
    if subdivisions > 6 {
        return Err(Error::input(format!(
            "subdivisions must be at most 6 (40 962 vertices), got {subdivisions}"
        ))
        .into());
    }
    let (src, tgt, truth, faces, bary) = py.detach(|| -> errors::Result<_> {
        let (src, tgt, truth) = meshio::primitives::demo_pair(subdivisions);
        let (faces, bary) = convert::points_to_faces(&truth.target, &tgt)?;
        Ok((src, tgt, truth, faces, bary))
    })?;
    let n = truth.target.len();
    Ok((
        vertices_array(py, &src),
        faces_array(py, &src),
        vertices_array(py, &tgt),
        faces_array(py, &tgt),
        array1(py, faces),
        array2(py, bary, n, 3),
    ))
}

/// The Laplacian as COO triplets and the lumped mass: `(rows, cols, values, mass)`.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn laplacian<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'py, f64>,
    f: PyReadonlyArray2<'py, i64>,
    robust: bool,
) -> PyResult<(
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<i64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
)> {
    let mesh = convert::mesh(&v, &f, "mesh")?;
    let (rows, cols, vals, mass) = py.detach(|| -> errors::Result<_> {
        let lap = spectral::Laplacian::new(&mesh, kind(robust))?;
        let l = lap.stiffness.as_ref();
        let (mut rows, mut cols, mut vals) = (Vec::new(), Vec::new(), Vec::new());
        for j in 0..l.ncols() {
            for (&i, &x) in l.row_idx_of_col_raw(j).iter().zip(l.val_of_col(j)) {
                rows.push(i as i64);
                cols.push(j as i64);
                vals.push(x);
            }
        }
        Ok((rows, cols, vals, lap.mass))
    })?;
    Ok((
        array1(py, rows),
        array1(py, cols),
        array1(py, vals),
        array1(py, mass),
    ))
}

/// The `k` smallest eigenpairs: `(eigenvalues, eigenvectors (n, k), mass, residuals)`.
#[pyfunction]
#[allow(clippy::type_complexity)]
fn eigs<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'py, f64>,
    f: PyReadonlyArray2<'py, i64>,
    k: usize,
    robust: bool,
    threads: usize,
) -> PyResult<(
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
)> {
    let mesh = convert::mesh(&v, &f, "mesh")?;
    let basis = py.detach(|| solve_basis(&mesh, k, robust, threads))?;
    Ok((
        array1(py, basis.eigenvalues.clone()),
        mat_array(py, basis.vectors.as_ref()),
        array1(py, basis.mass.clone()),
        array1(py, basis.residuals.clone()),
    ))
}

fn solve_basis(
    mesh: &TriMesh,
    k: usize,
    robust: bool,
    threads: usize,
) -> errors::Result<spectral::Basis> {
    let lap = spectral::Laplacian::new(mesh, kind(robust))?;
    let opts = spectral::EigOptions {
        par: par(threads),
        ..Default::default()
    };
    Ok(spectral::eigs(&lap, k, &opts)?)
}

/// A basis from the caller's `(eigenvalues, eigenvectors)` with the mesh's lumped mass, or
/// solved for `k` pairs.
fn basis_of(
    mesh: &TriMesh,
    given: Option<(Vec<f64>, faer::Mat<f64>)>,
    k: usize,
    robust: bool,
    threads: usize,
) -> errors::Result<spectral::Basis> {
    match given {
        None => solve_basis(mesh, k, robust, threads),
        Some((eigenvalues, vectors)) => {
            let lap = spectral::Laplacian::new(mesh, kind(robust))?;
            if vectors.nrows() != mesh.n_vertices() || vectors.ncols() != eigenvalues.len() {
                return Err(Error::input(format!(
                    "basis: eigenvectors of shape ({}, {}) for {} vertices and {} eigenvalues",
                    vectors.nrows(),
                    vectors.ncols(),
                    mesh.n_vertices(),
                    eigenvalues.len()
                )));
            }
            let residuals = vec![0.0; eigenvalues.len()];
            Ok(spectral::Basis {
                eigenvalues,
                vectors,
                mass: lap.mass,
                residuals,
            })
        }
    }
}

/// `(eigenvalues, eigenvectors)` given by the caller, copied.
fn given_basis(
    evals: Option<PyReadonlyArray1<'_, f64>>,
    evecs: Option<PyReadonlyArray2<'_, f64>>,
) -> PyResult<Option<(Vec<f64>, faer::Mat<f64>)>> {
    match (evals, evecs) {
        (Some(l), Some(phi)) => {
            let l = l.as_array().to_vec();
            let p = phi.as_array();
            let m = faer::Mat::from_fn(p.nrows(), p.ncols(), |i, j| p[(i, j)]);
            Ok(Some((l, m)))
        }
        (None, None) => Ok(None),
        _ => Err(Error::input("basis: give both eigenvalues and eigenvectors").into()),
    }
}

/// Wave kernel signature `(n, q)`.
#[pyfunction]
#[pyo3(signature = (v, f, k, n_energies, variance, stride, scaled, normalize, robust, threads, evals=None, evecs=None))]
fn wks<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'py, f64>,
    f: PyReadonlyArray2<'py, i64>,
    k: usize,
    n_energies: usize,
    variance: f64,
    stride: usize,
    scaled: bool,
    normalize: bool,
    robust: bool,
    threads: usize,
    evals: Option<PyReadonlyArray1<'py, f64>>,
    evecs: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let mesh = convert::mesh(&v, &f, "mesh")?;
    let given = given_basis(evals, evecs)?;
    let opts = spectral::WksOptions {
        n_energies,
        variance,
        stride,
        scaled,
        normalize,
        max_pairs: None,
    };
    let d = py.detach(|| -> errors::Result<_> {
        let basis = basis_of(&mesh, given, k, robust, threads)?;
        Ok(spectral::wks(&basis, &opts)?)
    })?;
    Ok(mat_array(py, d.as_ref()))
}

/// Heat kernel signature `(n, q)`.
#[pyfunction]
#[pyo3(signature = (v, f, k, n_times, scaled, normalize, robust, threads, evals=None, evecs=None))]
fn hks<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'py, f64>,
    f: PyReadonlyArray2<'py, i64>,
    k: usize,
    n_times: usize,
    scaled: bool,
    normalize: bool,
    robust: bool,
    threads: usize,
    evals: Option<PyReadonlyArray1<'py, f64>>,
    evecs: Option<PyReadonlyArray2<'py, f64>>,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let mesh = convert::mesh(&v, &f, "mesh")?;
    let given = given_basis(evals, evecs)?;
    let opts = spectral::HksOptions {
        n_times,
        scaled,
        normalize,
    };
    let d = py.detach(|| -> errors::Result<_> {
        let basis = basis_of(&mesh, given, k, robust, threads)?;
        Ok(spectral::hks(&basis, &opts)?)
    })?;
    Ok(mat_array(py, d.as_ref()))
}

/// Geodesic distance of every vertex to the nearest source (`inf` beyond `radius`).
#[pyfunction]
#[pyo3(name = "geodesics", signature = (v, f, sources, radius=None))]
fn geodesic_distances<'py>(
    py: Python<'py>,
    v: PyReadonlyArray2<'py, f64>,
    f: PyReadonlyArray2<'py, i64>,
    sources: &Bound<'py, PyAny>,
    radius: Option<f64>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    let mesh = convert::mesh(&v, &f, "mesh")?;
    let sources: Vec<SurfacePoint> = Points::extract(sources)?.points(&mesh, "sources")?;
    let d = py.detach(|| geodesics::distances(&mesh, &sources, radius).map_err(Error::from))?;
    Ok(array1(py, d))
}

/// The `eval` command's JSON (without the file names), as a string.
#[pyfunction]
#[pyo3(signature = (v1, f1, v2, f2, map, gt, sym=None))]
fn evaluate(
    py: Python<'_>,
    v1: PyReadonlyArray2<'_, f64>,
    f1: PyReadonlyArray2<'_, i64>,
    v2: PyReadonlyArray2<'_, f64>,
    f2: PyReadonlyArray2<'_, i64>,
    map: &Bound<'_, PyAny>,
    gt: &Bound<'_, PyAny>,
    sym: Option<&Bound<'_, PyAny>>,
) -> PyResult<String> {
    let src = convert::mesh(&v1, &f1, "source")?;
    let tgt = convert::mesh(&v2, &f2, "target")?;
    let map = Points::extract(map)?.points(&tgt, "map")?;
    if map.len() != src.n_vertices() {
        return Err(Error::input(format!(
            "map: {} entries for a source mesh of {} vertices",
            map.len(),
            src.n_vertices()
        ))
        .into());
    }
    let truth = Truth::extract(gt)?;
    let direct = truth.correspondence(&src, &tgt, "gt")?;
    let sym = match sym {
        None => None,
        Some(s) => {
            let s = Truth::extract(s)?;
            if matches!(truth, Truth::Identity) || matches!(s, Truth::Identity) {
                return Err(Error::input(
                    "sym needs a ground truth given as pairs or per vertex, not \"identity\"",
                )
                .into());
            }
            Some(s.correspondence(&src, &tgt, "sym")?)
        }
    };
    let text = py.detach(|| -> errors::Result<String> {
        let t0 = std::time::Instant::now();
        let ev = eval::Evaluator::new(&tgt);
        let r = eval::evaluate_pair(&ev, &src, &map, &direct, sym.as_ref())?;
        let seconds = t0.elapsed().as_secs_f64();
        let out = serde_json::json!({
            "points": direct.len(),
            "normalization": "geodesic distance on the target / sqrt(target area)",
            "mean": r.direct.mean,
            "median": r.direct.median,
            "sym_allowed_mean": r.best_mean,
            "picked": r.picked,
            "coverage": r.quality.as_ref().map(|q| q.coverage_vertices),
            "seconds": seconds,
            "evaluation": r,
        });
        serde_json::to_string(&out).map_err(|e| Error::new(Kind::Computation, e.to_string()))
    })?;
    Ok(text)
}

/// Matches two meshes; a dict of arrays and the report (a JSON string).
#[pyfunction]
#[pyo3(signature = (v1, f1, v2, f2, method, k=None, n_eigen=None, k_zoomout_start=None,
    zoomout_k_final=None, zoomout_step=None, spatial_zoomout_k=None, spatial_zoomout_step=None,
    spatial_zoomout_bijective=None, spatial_zoomout_descriptors=None,
    spatial_zoomout_guide_max_disagreement=None, reverse_search=None, landmarks=None,
    auto_landmarks=false,
    partial=false, spatial_options=None, on_bad_mesh="refuse", threads=1))]
fn match_meshes<'py>(
    py: Python<'py>,
    v1: PyReadonlyArray2<'py, f64>,
    f1: PyReadonlyArray2<'py, i64>,
    v2: PyReadonlyArray2<'py, f64>,
    f2: PyReadonlyArray2<'py, i64>,
    method: String,
    k: Option<usize>,
    n_eigen: Option<usize>,
    k_zoomout_start: Option<usize>,
    zoomout_k_final: Option<usize>,
    zoomout_step: Option<usize>,
    spatial_zoomout_k: Option<usize>,
    spatial_zoomout_step: Option<usize>,
    spatial_zoomout_bijective: Option<bool>,
    spatial_zoomout_descriptors: Option<f64>,
    spatial_zoomout_guide_max_disagreement: Option<f64>,
    reverse_search: Option<String>,
    landmarks: Option<PyReadonlyArray2<'py, i64>>,
    auto_landmarks: bool,
    partial: bool,
    spatial_options: Option<String>,
    on_bad_mesh: &str,
    threads: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let src = convert::mesh(&v1, &f1, "source")?;
    let tgt = convert::mesh(&v2, &f2, "target")?;
    let landmarks = match landmarks {
        None => None,
        Some(a) => {
            let a = a.as_array();
            if a.ncols() != 2 {
                return Err(Error::input(format!(
                    "landmarks must be a (k, 2) array of (source, target) vertices, got {} columns",
                    a.ncols()
                ))
                .into());
            }
            Some(a.rows().into_iter().map(|r| (r[0], r[1])).collect())
        }
    };
    let request = matching::Request {
        method,
        k,
        n_eigen,
        k_zoomout_start,
        zoomout_k_final,
        zoomout_step,
        spatial_zoomout_k,
        spatial_zoomout_step,
        spatial_zoomout_bijective,
        spatial_zoomout_descriptors,
        spatial_zoomout_guide_max_disagreement,
        reverse_search,
        landmarks,
        auto_landmarks,
        partial,
        spatial_options,
        on_bad_mesh: matching::OnBadMesh::parse(on_bad_mesh)?,
        threads,
    };
    let (out, faces, bary, report) = py.detach(|| -> errors::Result<_> {
        let out = matching::run(src, tgt, &request)?;
        let (faces, bary) = convert::points_to_faces(&out.points, &out.target)?;
        let report = serde_json::to_string(&out.report)
            .map_err(|e| Error::new(Kind::Computation, e.to_string()))?;
        Ok((out, faces, bary, report))
    })?;
    let n = out.vertex_map.len();
    let d = PyDict::new(py);
    let to_i64 = |v: &[u32]| v.iter().map(|&x| i64::from(x)).collect::<Vec<_>>();
    d.set_item("vertex_map", array1(py, to_i64(&out.vertex_map)))?;
    d.set_item("faces", array1(py, faces))?;
    d.set_item("bary", array2(py, bary, n, 3))?;
    match &out.one_to_one {
        Some(m) => d.set_item("one_to_one", array1(py, to_i64(m)))?,
        None => d.set_item("one_to_one", py.None())?,
    }
    match out.soft_map {
        Some(s) => {
            d.set_item("soft_rows", array1(py, to_i64(&s.rows)))?;
            d.set_item("soft_cols", array1(py, to_i64(&s.cols)))?;
            d.set_item("soft_vals", array1(py, s.values))?;
            d.set_item("soft_shape", s.shape)?;
        }
        None => d.set_item("soft_shape", py.None())?,
    }
    let (c, rows, cols) = out.fmap;
    d.set_item("fmap", array2(py, c, rows, cols))?;
    match out.region {
        Some(r) => d.set_item("region", array1(py, r))?,
        None => d.set_item("region", py.None())?,
    }
    d.set_item("report", report)?;
    Ok(d)
}

/// The native module of the `spatialmaps` package.
#[pymodule]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(read_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(write_mesh, m)?)?;
    m.add_function(wrap_pyfunction!(read_vts, m)?)?;
    m.add_function(wrap_pyfunction!(demo_pair, m)?)?;
    m.add_function(wrap_pyfunction!(laplacian, m)?)?;
    m.add_function(wrap_pyfunction!(eigs, m)?)?;
    m.add_function(wrap_pyfunction!(wks, m)?)?;
    m.add_function(wrap_pyfunction!(hks, m)?)?;
    m.add_function(wrap_pyfunction!(geodesic_distances, m)?)?;
    m.add_function(wrap_pyfunction!(evaluate, m)?)?;
    m.add_function(wrap_pyfunction!(match_meshes, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
