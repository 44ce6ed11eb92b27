"""`L` and `M` agree with the Python tools researchers use, where the definitions agree:

* the cotangent stiffness and the lumped (one third of the adjacent areas) mass with pyFM's
  `cotangent_weights` and `dia_area_mat`;
* the robust Laplacian (intrinsic Delaunay on the mollified tufted cover) with
  `robust_laplacian.mesh_laplacian` (Sharp & Crane 2020), stiffness and mass;
* the eigenvalues with scipy's shift-invert `eigsh` on pyFM's matrices.

On shared benchmark meshes (skipped when the data or a package is missing)."""

import numpy as np
import pytest

import spatialmaps as sm

MESHES = ["TOSCA_r/off/cat0.off", "FAUST_r/off/tr_reg_000.off"]


def max_abs(a, b):
    import scipy.sparse as sp

    return abs(sp.csc_matrix(a) - sp.csc_matrix(b)).max()


@pytest.fixture(params=MESHES, ids=lambda m: m.split("/")[-1])
def mesh(request, data):
    path = data / request.param
    if not path.exists():
        pytest.skip(f"SKIPPED: {path} not found")
    return sm.read_mesh(path)


def test_cotangent_laplacian_and_mass_equal_pyfm(mesh):
    laplacian = pytest.importorskip("pyFM.mesh.laplacian",
                                    reason="SKIPPED: pyFM (pip install pyfmaps) not installed")
    v, f = mesh
    L, M = sm.laplacian(v, f)
    W = laplacian.cotangent_weights(v, f)
    A = laplacian.dia_area_mat(v, f)
    assert max_abs(L, W) < 1e-10
    assert max_abs(M, A) < 1e-10
    assert L.nnz == W.nnz


def test_robust_laplacian_and_mass_equal_robust_laplacian(mesh):
    rl = pytest.importorskip("robust_laplacian",
                             reason="SKIPPED: robust_laplacian not installed")
    v, f = mesh
    L, M = sm.laplacian(v, f, robust=True)
    L2, M2 = rl.mesh_laplacian(np.asarray(v), np.asarray(f))
    assert max_abs(L, L2) < 1e-10
    assert max_abs(M, M2) < 1e-10


def test_eigenvalues_equal_scipy_on_pyfm_matrices(mesh):
    laplacian = pytest.importorskip("pyFM.mesh.laplacian",
                                    reason="SKIPPED: pyFM (pip install pyfmaps) not installed")
    from scipy.sparse.linalg import eigsh

    v, f = mesh
    k = 20
    W = laplacian.cotangent_weights(v, f)
    A = laplacian.dia_area_mat(v, f)
    reference = np.sort(eigsh(W, k=k, M=A, sigma=-0.01)[0])
    evals, _ = sm.eigs(v, f, k)
    scale = reference[-1]
    assert np.abs(evals - reference).max() < 1e-8 * scale
