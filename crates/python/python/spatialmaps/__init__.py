"""spatialmaps: dense correspondence between deformable 3-D shapes.

Python bindings of the spatialmaps Rust crates: the spatial map of *Spatial Maps: From Low Rank
Spectral to Sparse Spatial Functional Representations* and the pipeline around it (functional
maps, ZoomOut, ICP, CPD), Laplace-Beltrami operators and eigenbases, heat and wave kernel
signatures, geodesic distances, mesh I/O and the standard evaluation protocol.

Conventions
-----------
* Meshes are numpy arrays: vertices ``(n, 3)`` float, faces ``(m, 3)`` integer, **0-based**.
  Other dtypes are converted (a copy is made when needed).
* A map from SOURCE to TARGET gives every source vertex a point on the target:
  ``vertex_map[i]`` is the target vertex of source vertex ``i``.
* Sub-vertex points are a face index and three barycentric weights (in the face's vertex order).
* Work runs in Rust with the GIL released, on ``threads`` threads (default 1).
* Errors are :class:`SpatialMapsError` subclasses (:class:`InputError` is also a ``ValueError``,
  :class:`FileError` an ``OSError``, :class:`ComputationError` a ``RuntimeError``) with the
  messages of the ``spatialmaps`` command.

Example
-------
>>> import spatialmaps as sm
>>> v1, f1, v2, f2, truth = sm.demo_pair(2)
>>> r = sm.match(v1, f1, v2, f2, n_eigen=30, k_zoomout_start=10, zoomout_k_final=20)
>>> r.vertex_map.shape == (len(v1),)
True
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from typing import Any, Optional, Sequence, Tuple, Union

import numpy as np

from . import _core
from ._errors import ComputationError, FileError, InputError, SpatialMapsError

__version__: str = _core.__version__

__all__ = [
    "Result",
    "SpatialMapsError",
    "InputError",
    "FileError",
    "ComputationError",
    "match",
    "laplacian",
    "eigs",
    "wks",
    "hks",
    "geodesics",
    "evaluate",
    "read_mesh",
    "write_mesh",
    "read_vts",
    "demo_pair",
    "METHODS",
]

#: The matching methods, as ``spatialmaps match --method`` names them.
METHODS: Tuple[str, ...] = ("spatial", "zoomout", "fm", "fm-icp", "idpc", "cpd")

ArrayLike = Any
#: A map or a set of surface points: target vertices ``(n,)``, or ``(faces (n,), bary (n, 3))``.
PointsLike = Union[ArrayLike, Tuple[ArrayLike, ArrayLike]]


def _vertices(v: ArrayLike, what: str = "vertices") -> np.ndarray:
    a = np.ascontiguousarray(v, dtype=np.float64)
    if a.ndim != 2:
        raise InputError(f"{what} must be an (n, 3) array, got shape {a.shape}")
    return a


def _faces(f: ArrayLike, what: str = "faces") -> np.ndarray:
    a = np.asarray(f)
    if a.ndim != 2:
        raise InputError(f"{what} must be an (m, 3) array, got shape {a.shape}")
    if a.size and not np.issubdtype(a.dtype, np.integer):
        if not np.all(np.equal(np.mod(a, 1), 0)):
            raise InputError(f"{what} must hold integer vertex indices")
    return np.ascontiguousarray(a, dtype=np.int64)


def _index_array(a: ArrayLike, what: str) -> np.ndarray:
    x = np.asarray(a)
    if x.ndim != 1:
        raise InputError(f"{what} must be a 1-D array of indices, got shape {x.shape}")
    if x.size and not np.issubdtype(x.dtype, np.integer):
        if not np.all(np.equal(np.mod(x, 1), 0)):
            raise InputError(f"{what} must hold integer indices")
    return np.ascontiguousarray(x, dtype=np.int64)


def _points(p: PointsLike, what: str) -> tuple:
    """``("vertices", v)`` or ``("bary", faces, weights)`` for the native module."""
    if isinstance(p, tuple) and len(p) == 2 and np.ndim(p[1]) == 2:
        faces, bary = p
        return ("bary", _index_array(faces, f"{what} faces"),
                np.ascontiguousarray(bary, dtype=np.float64))
    return ("vertices", _index_array(p, what))


def _truth(gt: Any, what: str) -> tuple:
    if isinstance(gt, str):
        if gt != "identity":
            raise InputError(f'{what} must be "identity", a vertex array, a (faces, bary) '
                             f"pair or a (source_vertices, target_vertices) pair, not {gt!r}")
        return ("identity",)
    if isinstance(gt, tuple) and len(gt) == 2:
        a, b = np.asarray(gt[0]), np.asarray(gt[1])
        if b.ndim == 2:  # (faces, bary): one target point per source vertex
            return ("per_vertex", _points((a, b), what))
        return ("pairs", _index_array(a, f"{what} source vertices"),
                _index_array(b, f"{what} target vertices"))
    return ("per_vertex", _points(gt, what))


def _scipy_sparse():
    try:
        import scipy.sparse as sp
    except ImportError as e:  # pragma: no cover - scipy is a dependency
        raise ImportError("spatialmaps needs scipy for its sparse matrices "
                          "(pip install scipy)") from e
    return sp


@dataclass
class Result:
    """The result of :func:`match` (what ``spatialmaps match`` writes, as arrays).

    All indices are 0-based ids of the meshes as given (also after ``on_bad_mesh="repair"``).
    """

    #: ``(n_source,)`` int64: target vertex of every source vertex (``map.txt``).
    vertex_map: np.ndarray
    #: ``(n_source,)`` int64: target face of the sub-vertex point of every source vertex
    #: (``map.bary``; for the spectral methods, a face containing the ``vertex_map`` vertex).
    faces: np.ndarray
    #: ``(n_source, 3)`` float64: barycentric weights of those points in their faces.
    bary: np.ndarray
    #: ``(n_source,)`` int64: the one-to-one vertex map (distinct target vertices where
    #: possible, ``map_one_to_one.txt``); ``None`` for the spectral methods.
    one_to_one: Optional[np.ndarray]
    #: The soft map as triplets ``(rows, cols, values)``: entry ``(target vertex, source vertex,
    #: weight)``, every source column summing to 1; ``None`` for the spectral methods.
    soft_map_triplets: Optional[Tuple[np.ndarray, np.ndarray, np.ndarray]]
    #: ``(n_target, n_source)`` of the soft map, ``None`` for the spectral methods.
    soft_map_shape: Optional[Tuple[int, int]]
    #: The functional map ``C`` (k_target x k_source) of the method (the ZoomOut map the
    #: spatial map starts from, for ``method="spatial"``), on the area-normalized meshes.
    fmap: np.ndarray
    #: ``report.json`` of ``spatialmaps match``: method, parameters, timings, the spatial map's
    #: optimization report, the meshes' problems (without the file names).
    report: dict = field(repr=False)
    #: ``(n_target,)`` bool: with ``partial=True``, the region of the target (the whole) the
    #: source (the part) covers (``region.txt`` of ``spatialmaps match --partial``: PFM's
    #: indicator ≥ ½, partial ZoomOut's closed image of its map, the spatial map's closed image
    #: trimmed to the part's area); ``None`` otherwise.
    region: Optional[np.ndarray] = None

    @property
    def soft_map(self):
        """The soft map as a ``scipy.sparse.csc_matrix`` (n_target x n_source), or ``None``."""
        if self.soft_map_triplets is None:
            return None
        rows, cols, vals = self.soft_map_triplets
        return _scipy_sparse().csc_matrix((vals, (rows, cols)), shape=self.soft_map_shape)

    @property
    def points(self) -> Tuple[np.ndarray, np.ndarray]:
        """The sub-vertex map as ``(faces, bary)``, the form :func:`evaluate` takes."""
        return self.faces, self.bary

    def positions(self, target_vertices: ArrayLike, target_faces: ArrayLike) -> np.ndarray:
        """Positions ``(n_source, 3)`` of the sub-vertex points on the given target mesh."""
        v = _vertices(target_vertices)
        f = _faces(target_faces)
        corners = v[f[self.faces]]  # (n, 3 corners, 3 coordinates)
        return np.einsum("nk,nkd->nd", self.bary, corners)


def match(v1: ArrayLike, f1: ArrayLike, v2: ArrayLike, f2: ArrayLike,
          method: str = "spatial", *, k: Optional[int] = None,
          n_eigen: Optional[int] = None, k_zoomout_start: Optional[int] = None,
          zoomout_k_final: Optional[int] = None, zoomout_step: Optional[int] = None,
          spatial_zoomout_k: Optional[int] = None, spatial_zoomout_step: Optional[int] = None,
          spatial_zoomout_bijective: Optional[bool] = None,
          spatial_zoomout_descriptors: Optional[float] = None,
          spatial_zoomout_guide_max_disagreement: Optional[float] = None,
          reverse_search: Union[bool, dict, None] = None,
          landmarks: Optional[ArrayLike] = None, auto_landmarks: bool = False,
          partial: bool = False, spatial_options: Optional[dict] = None,
          on_bad_mesh: str = "refuse", threads: int = 1) -> Result:
    """Match a source mesh ``(v1, f1)`` to a target mesh ``(v2, f2)``: ``spatialmaps match``.

    Runs the default pipeline of the Rust ``pipeline`` crate (the same code and defaults as
    the command line): Laplace-Beltrami eigenbases and WKS descriptors of both area-normalized
    shapes, the method's functional map, and for ``method="spatial"`` (the default) the sparse
    spatial coupling optimized from ZoomOut.

    Parameters
    ----------
    v1, f1, v2, f2 : array_like
        Source and target meshes: vertices ``(n, 3)``, 0-based triangles ``(m, 3)``.
    method : str
        ``"spatial"``, ``"zoomout"``, ``"fm"``, ``"fm-icp"``, ``"idpc"`` or ``"cpd"``; with
        ``partial=True``: ``"spatial"`` (the partial spatial map), ``"pfm"`` (Partial
        Functional Maps) or ``"zoomout-partial"``.
    k : int, optional
        Functional-map size of fm / fm-icp / idpc / cpd (default 75), ``--k``.
    n_eigen, k_zoomout_start, zoomout_k_final, zoomout_step : int, optional
        The settings of ``--config`` (defaults 128, 20, 100, 5); ``n_eigen`` is raised to the
        largest map size if needed. ``method="spatial"`` continues its ZoomOut start to
        k = 150, bijectively (each step also fits the inverse point map) and, where the
        pair's descriptors agree, with the WKS descriptors in its point maps, and so computes 150
        eigenpairs unless ``n_eigen`` is given (the continuation is then clamped to it).
    spatial_zoomout_k, spatial_zoomout_step : int, optional
        The size that continuation reaches (default 150; 0: none) and its step (default
        ``zoomout_step``), the ``--config`` keys of the same names.
    spatial_zoomout_bijective : bool, optional
        Whether the continuation also fits the inverse point map (default True; False: pyFM's
        ZoomOut continued), the ``--config`` key of the same name.
    spatial_zoomout_descriptors : float, optional
        The weight of the WKS descriptors in the continuation's point maps (default 1; 0:
        the spectral embedding only), the ``--config`` key of the same name.
    spatial_zoomout_guide_max_disagreement : float, optional
        The continuation is guided only when the pair's descriptor disagreement under
        ZoomOut's map (``report["descriptor_guide"]``) is at most this (default 0.08; the
        guide helps pairs of one body in two poses and hurts pairs of different bodies, whose
        descriptors disagree); ``float("inf")``: on every pair. The ``--config`` key of the
        same name.
    reverse_search : bool or dict, optional
        The adaptive reverse search (default on, ``True``): when the initialization search is
        uncertain (margin below ``max_margin``, default 0.1) and the descriptors disagree under
        ZoomOut's map by more than ``min_disagreement`` (default 0.08: two different bodies),
        the search runs again with its search from the target back to the source
        (``report["reverse_search"]`` says whether it ran and changed the map). ``False``:
        never; a dict sets ``max_margin`` and/or ``min_disagreement``. The ``--config`` key of
        the same name.
    landmarks : array_like, optional
        ``(k, 2)`` pairs (source vertex, target vertex) used in every functional-map solve.
    auto_landmarks : bool
        Find about 200 sparse landmarks automatically (game-theoretic matcher) and use them.
    partial : bool
        The source is a part of the target (paper §4.1): runs the partial pipeline of
        ``spatialmaps match --partial`` (a partial-aware initialization search, Partial
        Functional Maps, partial ZoomOut and, for ``"spatial"``, the spatial map with the
        multi-simplex and hinge constraints) and returns the covered region of the target
        (``Result.region``). The part must be smaller (in area) than the whole; no landmarks.
    spatial_options : dict, optional
        Fields of ``coupling::SpatialMapOptions`` (as ``--spatial-options``), e.g.
        ``{"matched_coverage": 0.95}``; fields left out keep their defaults.
    on_bad_mesh : str
        ``"refuse"`` (default) or ``"repair"`` meshes with degenerate or duplicate faces or
        unreferenced vertices (``"repair"`` also welds duplicate vertices); results refer to
        the input ids either way. Of a mesh with several components the largest is matched
        and the vertices of the others take the map of their nearest kept vertex, as the
        CLI's ``match`` does.
    threads : int
        Threads of the Rust code (default 1).

    Returns
    -------
    Result
        Vertex map, sub-vertex map (faces + barycentric weights), one-to-one map, soft map,
        functional map and the report.

    Raises
    ------
    InputError
        Bad arrays, a refused mesh, bad landmarks, unknown method or options.
    ComputationError
        A stage of the pipeline failed.
    """
    reverse_json = None
    if reverse_search is False:
        reverse_json = "null"
    elif isinstance(reverse_search, dict):
        reverse_json = json.dumps(reverse_search)
    elif reverse_search is not None and reverse_search is not True:
        raise InputError("reverse_search must be False, True or a dict with max_margin and "
                         "min_disagreement")
    spatial_json = None
    if spatial_options is not None:
        if not isinstance(spatial_options, dict):
            raise InputError("spatial_options must be a dict of SpatialMapOptions fields")
        spatial_json = json.dumps(spatial_options)
    lm = None
    if landmarks is not None:
        lm = np.asarray(landmarks)
        if lm.ndim != 2:
            raise InputError(f"landmarks must be a (k, 2) array, got shape {lm.shape}")
        lm = np.ascontiguousarray(lm, dtype=np.int64)
    d = _core.match_meshes(
        _vertices(v1, "source vertices"), _faces(f1, "source faces"),
        _vertices(v2, "target vertices"), _faces(f2, "target faces"),
        str(method), k=k, n_eigen=n_eigen, k_zoomout_start=k_zoomout_start,
        zoomout_k_final=zoomout_k_final, zoomout_step=zoomout_step,
        spatial_zoomout_k=spatial_zoomout_k, spatial_zoomout_step=spatial_zoomout_step,
        spatial_zoomout_bijective=(None if spatial_zoomout_bijective is None
                                   else bool(spatial_zoomout_bijective)),
        spatial_zoomout_descriptors=(None if spatial_zoomout_descriptors is None
                                     else float(spatial_zoomout_descriptors)),
        spatial_zoomout_guide_max_disagreement=(
            None if spatial_zoomout_guide_max_disagreement is None
            else float(spatial_zoomout_guide_max_disagreement)),
        reverse_search=reverse_json, landmarks=lm,
        auto_landmarks=bool(auto_landmarks), partial=bool(partial),
        spatial_options=spatial_json, on_bad_mesh=str(on_bad_mesh), threads=int(threads))
    soft = None
    if d["soft_shape"] is not None:
        soft = (d["soft_rows"], d["soft_cols"], d["soft_vals"])
    return Result(vertex_map=d["vertex_map"], faces=d["faces"], bary=d["bary"],
                  one_to_one=d["one_to_one"], soft_map_triplets=soft,
                  soft_map_shape=d["soft_shape"], fmap=d["fmap"],
                  report=json.loads(d["report"]), region=d["region"])


def laplacian(v: ArrayLike, f: ArrayLike, robust: bool = False):
    """Cotangent (or robust) Laplacian ``L`` and lumped mass ``M`` of a mesh.

    ``L`` is the symmetric positive semi-definite stiffness matrix (off-diagonals
    ``-(cot a + cot b) / 2``, rows summing to zero) and ``M`` the diagonal lumped mass
    (one third of the adjacent face areas), so that ``L phi = lambda M phi`` approximates
    ``-Delta phi = lambda phi`` in the mesh's units. The same sign convention as
    ``robust_laplacian.mesh_laplacian`` and pyFM. ``robust=True`` builds the intrinsic Delaunay
    Laplacian on the mollified tufted cover (Sharp & Crane 2020) for degenerate and
    non-manifold meshes.

    Returns
    -------
    (L, M) : scipy.sparse.csc_matrix, scipy.sparse.dia_matrix
        Both ``n x n``.
    """
    rows, cols, vals, mass = _core.laplacian(_vertices(v), _faces(f), bool(robust))
    sp = _scipy_sparse()
    n = mass.shape[0]
    L = sp.csc_matrix((vals, (rows, cols)), shape=(n, n))
    M = sp.diags(mass, 0, shape=(n, n), format="dia")
    return L, M


def eigs(v: ArrayLike, f: ArrayLike, k: int, robust: bool = False, threads: int = 1):
    """The ``k`` smallest eigenpairs of ``L phi = lambda M phi`` (see :func:`laplacian`).

    Shift-invert block Lanczos on a sparse Cholesky factorization (dense for small meshes);
    every pair meets a backward error of 1e-10.

    Returns
    -------
    (evals, evecs) : ndarray ``(k,)``, ndarray ``(n, k)``
        Ascending eigenvalues in the mesh's units (1 / length^2) and ``M``-orthonormal
        eigenvectors (``evecs.T @ M @ evecs = I``), each with its largest entry positive.
    """
    evals, evecs, _mass, _res = _core.eigs(_vertices(v), _faces(f), int(k), bool(robust),
                                           int(threads))
    return evals, evecs


def _basis(basis):
    if basis is None:
        return None, None
    evals, evecs = basis
    return (np.ascontiguousarray(evals, dtype=np.float64),
            np.ascontiguousarray(evecs, dtype=np.float64))


def wks(v: ArrayLike, f: ArrayLike, k: int = 128, *, n_energies: int = 100,
        variance: float = 7.0, stride: int = 1, scaled: bool = True, normalize: bool = True,
        robust: bool = False, basis: Optional[Tuple[ArrayLike, ArrayLike]] = None,
        threads: int = 1) -> np.ndarray:
    """Wave kernel signature ``(n, ceil(n_energies / stride))`` from ``k`` eigenpairs.

    Log-energies evenly spaced between the first non-zero and the last eigenvalue, Gaussian
    width ``variance * (e_max - e_min) / n_energies`` (pyFM's choice); with ``scaled`` each
    energy is divided by the sum of its coefficients, with ``normalize`` each column has unit
    ``M``-norm. ``basis=(evals, evecs)`` reuses the pairs of :func:`eigs` instead of solving.
    The matching pipeline uses ``stride=2`` on 128 pairs.
    """
    evals, evecs = _basis(basis)
    return _core.wks(_vertices(v), _faces(f), int(k), int(n_energies), float(variance),
                     int(stride), bool(scaled), bool(normalize), bool(robust), int(threads),
                     evals=evals, evecs=evecs)


def hks(v: ArrayLike, f: ArrayLike, k: int = 128, *, n_times: int = 100, scaled: bool = True,
        normalize: bool = True, robust: bool = False,
        basis: Optional[Tuple[ArrayLike, ArrayLike]] = None, threads: int = 1) -> np.ndarray:
    """Heat kernel signature ``(n, n_times)`` from ``k`` eigenpairs, log-spaced times.

    With ``scaled`` each time is divided by ``sum_i exp(-t lambda_i)``, with ``normalize`` each
    column has unit ``M``-norm. ``basis=(evals, evecs)`` reuses the pairs of :func:`eigs`.
    """
    evals, evecs = _basis(basis)
    return _core.hks(_vertices(v), _faces(f), int(k), int(n_times), bool(scaled),
                     bool(normalize), bool(robust), int(threads), evals=evals, evecs=evecs)


def geodesics(v: ArrayLike, f: ArrayLike, sources: PointsLike,
              radius: Optional[float] = None) -> np.ndarray:
    """Geodesic distance ``(n,)`` from every vertex to the nearest source, by fast marching.

    ``sources`` are vertices ``(s,)`` or surface points ``(faces (s,), bary (s, 3))``.
    Distances are in the mesh's units; vertices farther than ``radius`` (or on another
    component) get ``inf``. Fast marching is first order: against exact polyhedral distances
    the mean relative error is about 0.3-0.5 % on 5000-vertex shapes.
    """
    if np.isscalar(sources):
        sources = [sources]
    return _core.geodesics(_vertices(v), _faces(f), _points(sources, "sources"),
                           None if radius is None else float(radius))


def evaluate(v1: ArrayLike, f1: ArrayLike, v2: ArrayLike, f2: ArrayLike, map: PointsLike,
             gt: Any = "identity", sym: Any = None) -> dict:
    """Score a map against ground truth: the figures of ``spatialmaps eval``.

    Errors are geodesic distances on the target between the predicted and the true image of
    each ground-truth point, divided by sqrt(target area).

    Parameters
    ----------
    map : array_like or (faces, bary)
        Target vertex of every source vertex ``(n1,)``, or sub-vertex points (e.g.
        ``result.points``).
    gt : ``"identity"``, array_like, (faces, bary) or (a, b)
        ``"identity"`` (same vertex ids, ``--gt-identity``); a target vertex per source vertex
        (``--gt-map``); target surface points per source vertex (``--gt-bary``); or two
        vertex arrays ``(a, b)``, source vertex ``a[k]`` matching target vertex ``b[k]``
        (``--gt-vts``, with :func:`read_vts` of the two files).
    sym : optional
        The left-right symmetric ground truth in one of the last three forms (``--sym``).

    Returns
    -------
    dict
        ``mean``, ``median``, ``sym_allowed_mean``, ``picked``, ``coverage``, ``points``,
        ``seconds`` and ``evaluation`` (``direct`` / ``symmetric`` summaries with the
        cumulative ``curve`` = ``{"thresholds", "fraction"}`` on 0 ... 0.25 and the
        ``fine_curve`` on 0 ... 0.1, ``quality``), exactly the JSON of the command.
    """
    text = _core.evaluate(_vertices(v1, "source vertices"), _faces(f1, "source faces"),
                          _vertices(v2, "target vertices"), _faces(f2, "target faces"),
                          _points(map, "map"), _truth(gt, "gt"),
                          None if sym is None else _truth(sym, "sym"))
    return json.loads(text)


def read_mesh(path: Union[str, os.PathLike]) -> Tuple[np.ndarray, np.ndarray]:
    """Read an OFF, PLY or OBJ file: ``(vertices (n, 3) float64, faces (m, 3) int64)``.

    Polygons are fan-triangulated; vertex order is the file's (also for OBJ).
    """
    return _core.read_mesh(str(path))


def write_mesh(path: Union[str, os.PathLike], v: ArrayLike, f: ArrayLike) -> None:
    """Write a mesh as OFF, PLY (binary) or OBJ, from the extension. Coordinates are written
    with enough digits to read back the same float64 values."""
    _core.write_mesh(str(path), _vertices(v), _faces(f))


def read_vts(path: Union[str, os.PathLike]) -> np.ndarray:
    """Read a ``.vts`` ground-truth file (1-based, one index per line) as 0-based indices."""
    return _core.read_vts(str(path))


def demo_pair(subdivisions: int = 3):
    """The demo pair of ``spatialmaps demo``: a six-limbed creature in two poses, sampled
    independently, with its exact sub-vertex correspondence.

    Returns
    -------
    (v1, f1, v2, f2, truth)
        ``truth = (faces, bary)``: the true target point of every source vertex, the form
        :func:`evaluate` takes as ``gt``. ``subdivisions`` 3 gives 642 vertices per shape
        (at most 6).
    """
    v1, f1, v2, f2, tf, tb = _core.demo_pair(int(subdivisions))
    return v1, f1, v2, f2, (tf, tb)

