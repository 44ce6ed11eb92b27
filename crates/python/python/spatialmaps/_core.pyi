"""Type stubs of the native module ``spatialmaps._core`` (Rust, PyO3).

Use the documented functions of :mod:`spatialmaps` instead: they convert dtypes and build the
``scipy.sparse`` matrices and the :class:`spatialmaps.Result`. Every function here takes exact
dtypes (vertices ``float64 (n, 3)``, faces ``int64 (m, 3)``, 0-based), releases the GIL while
it works, and raises the exceptions of :mod:`spatialmaps._errors`.
"""

from typing import Any, Optional, Tuple, Union

import numpy as np
import numpy.typing as npt

F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
#: ``("vertices", v)`` or ``("bary", faces, weights)``.
Points = Union[Tuple[str, I64], Tuple[str, I64, F64]]
#: ``("identity",)``, ``("per_vertex", Points)`` or ``("pairs", a, b)``.
Truth = Union[Tuple[str], Tuple[str, Points], Tuple[str, I64, I64]]

__version__: str

def read_mesh(path: str) -> Tuple[F64, I64]: ...
def write_mesh(path: str, v: F64, f: I64) -> None: ...
def read_vts(path: str) -> I64: ...
def demo_pair(subdivisions: int) -> Tuple[F64, I64, F64, I64, I64, F64]: ...
def laplacian(v: F64, f: I64, robust: bool) -> Tuple[I64, I64, F64, F64]:
    """``(rows, cols, values, mass)``: the stiffness as COO triplets and the lumped mass."""
def eigs(v: F64, f: I64, k: int, robust: bool, threads: int) -> Tuple[F64, F64, F64, F64]:
    """``(eigenvalues, eigenvectors, mass, residuals)``."""
def wks(v: F64, f: I64, k: int, n_energies: int, variance: float, stride: int, scaled: bool,
        normalize: bool, robust: bool, threads: int, evals: Optional[F64] = None,
        evecs: Optional[F64] = None) -> F64: ...
def hks(v: F64, f: I64, k: int, n_times: int, scaled: bool, normalize: bool, robust: bool,
        threads: int, evals: Optional[F64] = None, evecs: Optional[F64] = None) -> F64: ...
def geodesics(v: F64, f: I64, sources: Points, radius: Optional[float] = None) -> F64: ...
def evaluate(v1: F64, f1: I64, v2: F64, f2: I64, map: Points, gt: Truth,
             sym: Optional[Truth] = None) -> str:
    """The ``eval`` command's JSON, as a string."""
def match_meshes(v1: F64, f1: I64, v2: F64, f2: I64, method: str, k: Optional[int] = None,
                 n_eigen: Optional[int] = None, k_zoomout_start: Optional[int] = None,
                 zoomout_k_final: Optional[int] = None, zoomout_step: Optional[int] = None,
                 spatial_zoomout_k: Optional[int] = None,
                 spatial_zoomout_step: Optional[int] = None,
                 spatial_zoomout_bijective: Optional[bool] = None,
                 spatial_zoomout_descriptors: Optional[float] = None,
                 spatial_zoomout_guide_max_disagreement: Optional[float] = None,
                 reverse_search: Optional[str] = None,
                 landmarks: Optional[I64] = None, auto_landmarks: bool = False,
                 partial: bool = False, spatial_options: Optional[str] = None,
                 on_bad_mesh: str = "refuse", threads: int = 1) -> dict[str, Any]:
    """``vertex_map``, ``faces``, ``bary``, ``one_to_one``, ``soft_rows``/``soft_cols``/
    ``soft_vals``/``soft_shape``, ``fmap`` and ``report`` (a JSON string)."""
