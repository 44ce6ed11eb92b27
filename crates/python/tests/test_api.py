"""The Python API on generated meshes: shapes and dtypes, mathematical properties, and bad input
raising typed exceptions."""

import numpy as np
import pytest

import spatialmaps as sm


@pytest.fixture(scope="module")
def demo():
    return sm.demo_pair(2)  # 162 vertices per shape


def test_mesh_round_trips_through_every_format(tmp_path, demo):
    v, f = demo[0], demo[1]
    for ext in ("off", "ply", "obj"):
        sm.write_mesh(tmp_path / f"m.{ext}", v, f)
        v2, f2 = sm.read_mesh(tmp_path / f"m.{ext}")
        assert v2.dtype == np.float64 and f2.dtype == np.int64
        assert np.array_equal(v2, v) and np.array_equal(f2, f), ext


def test_laplacian_is_symmetric_psd_with_zero_row_sums_and_mass_equal_to_area(demo):
    v, f = demo[0], demo[1]
    L, M = sm.laplacian(v, f)
    assert L.shape == M.shape == (len(v), len(v))
    assert abs(L - L.T).max() < 1e-14
    assert np.abs(np.asarray(L.sum(axis=1))).max() < 1e-12
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    area = 0.5 * np.linalg.norm(np.cross(b - a, c - a), axis=1).sum()
    assert abs(M.diagonal().sum() - area) < 1e-12 * area
    assert np.linalg.eigvalsh(L.toarray()).min() > -1e-10


def test_eigs_solve_the_generalized_problem_and_are_m_orthonormal(demo):
    v, f = demo[0], demo[1]
    L, M = sm.laplacian(v, f)
    evals, evecs = sm.eigs(v, f, 12)
    assert evals.shape == (12,) and evecs.shape == (len(v), 12)
    assert np.all(np.diff(evals) >= 0) and abs(evals[0]) < 1e-9
    assert np.abs(evecs.T @ (M @ evecs) - np.eye(12)).max() < 1e-9
    assert np.abs(L @ evecs - (M @ evecs) * evals).max() < 1e-8


def test_descriptors_have_unit_mass_norm_and_reuse_a_given_basis(demo):
    v, f = demo[0], demo[1]
    _, M = sm.laplacian(v, f)
    basis = sm.eigs(v, f, 30)
    w = sm.wks(v, f, 30, n_energies=20)
    assert w.shape == (len(v), 20)
    assert np.allclose(np.einsum("i,ij,ij->j", M.diagonal(), w, w), 1.0)
    assert np.array_equal(sm.wks(v, f, n_energies=20, basis=basis), w)
    h = sm.hks(v, f, basis=basis, n_times=8)
    assert h.shape == (len(v), 8) and np.all(np.isfinite(h))


def test_geodesics_are_zero_at_the_sources_and_limited_by_the_radius(demo):
    v, f = demo[0], demo[1]
    d = sm.geodesics(v, f, 0)
    assert d[0] == 0.0 and np.all(np.isfinite(d)) and np.all(d[1:] > 0)
    # never shorter than the straight line
    assert np.all(d >= np.linalg.norm(v - v[0], axis=1) - 1e-12)
    near = sm.geodesics(v, f, (0, 7), radius=0.3 * d.max())  # a tuple of vertices works too
    assert near[0] == near[7] == 0.0
    assert np.all(np.isinf(near[near > 0.3 * d.max()]))
    # a surface point at a corner of a face is that vertex
    face = 3
    w = np.zeros((1, 3))
    w[0, 1] = 1.0
    at_corner = sm.geodesics(v, f, (np.array([face]), w))
    assert np.allclose(at_corner, sm.geodesics(v, f, int(f[face, 1])), atol=1e-12)


def test_identity_map_scores_zero_with_full_coverage(demo):
    v, f = demo[0], demo[1]
    e = sm.evaluate(v, f, v, f, np.arange(len(v)), gt="identity")
    assert e["mean"] == 0.0 and e["coverage"] == 1.0 and e["points"] == len(v)
    assert e["evaluation"]["direct"]["curve"]["fraction"][0] == 1.0
    # vts-style pairs on a subset; a map to one vertex has positive error
    a = np.arange(0, len(v), 3)
    e = sm.evaluate(v, f, v, f, np.zeros(len(v), dtype=np.int32), gt=(a, a))
    assert e["points"] == len(a) and e["mean"] > 0


def test_match_result_is_consistent_for_every_method(demo):
    v1, f1, v2, f2, truth = demo
    small = dict(n_eigen=30, k=15, k_zoomout_start=10, zoomout_k_final=20)
    for method in sm.METHODS:
        r = sm.match(v1, f1, v2, f2, method=method, **small)
        n = len(v1)
        assert r.vertex_map.shape == (n,) and r.vertex_map.dtype == np.int64
        assert r.faces.shape == (n,) and r.bary.shape == (n, 3)
        assert np.all((r.vertex_map >= 0) & (r.vertex_map < len(v2)))
        assert np.allclose(r.bary.sum(axis=1), 1.0)
        assert r.report["method"] == method.replace("-", "_")
        if method == "spatial":
            # the one-to-one map covers at least as much of the target as the arg-max map
            assert len(np.unique(r.one_to_one)) >= len(np.unique(r.vertex_map))
        else:
            # the sub-vertex map of a spectral method is its vertex map
            assert np.allclose(r.positions(v2, f2), v2[r.vertex_map])



def test_match_keeps_the_largest_component_as_the_cli_does(demo):
    # a stray triangle far from the source: matched on the largest component, its vertices
    # take the map of their nearest kept vertex (before, the eigenbasis of the two pieces
    # made the sampled or exact ZoomOut fail)
    v1, f1, v2, f2, _ = demo
    small = dict(n_eigen=30, k=15, k_zoomout_start=10, zoomout_k_final=20)
    n = len(v1)
    stray = v1[:3] + np.array([10.0, 0.0, 0.0])
    v = np.vstack([v1, stray])
    f = np.vstack([f1, [[n, n + 1, n + 2]]])
    whole = sm.match(v1, f1, v2, f2, method="zoomout", **small)
    r = sm.match(v, f, v2, f2, method="zoomout", **small)
    assert r.vertex_map.shape == (n + 3,)
    assert np.array_equal(r.vertex_map[:n], whole.vertex_map)
    # the stray vertices' nearest kept vertex is the one they were copied from, plus 10 in x:
    # vertex argmin over the kept vertices of |v - stray|
    nearest = [int(np.argmin(((v1 - p) ** 2).sum(1))) for p in stray]
    assert np.array_equal(r.vertex_map[n:], whole.vertex_map[nearest])
    assert r.report["source_mesh"]["repaired"] is True

BAD_INPUT = [
    ("faces with two columns", lambda v, f: (v, f[:, :2]), "faces must be an (m, 3) array"),
    ("a face index out of range", lambda v, f: (v, np.vstack([f, [[0, 1, len(v)]]])),
     "refers to vertex {0}"),
    ("a negative face index", lambda v, f: (v, np.vstack([f, [[0, 1, -1]]])),
     "refers to vertex -1"),
    ("a NaN coordinate", lambda v, f: (np.vstack([v[:-1], [[np.nan, 0, 0]]]), f),
     "non-finite coordinate"),
    ("1-D vertices", lambda v, f: (v.ravel(), f), "must be an (n, 3) array"),
    ("no vertices", lambda v, f: (np.zeros((0, 3)), np.zeros((0, 3), dtype=int)),
     "the mesh is empty"),
]


@pytest.mark.parametrize("name,corrupt,expected", BAD_INPUT, ids=[b[0] for b in BAD_INPUT])
def test_bad_meshes_raise_input_errors_everywhere(demo, name, corrupt, expected):
    v, f = corrupt(demo[0], demo[1])
    if "{0}" in expected:
        expected = expected.format(len(demo[0]))
    calls = [
        lambda: sm.laplacian(v, f),
        lambda: sm.eigs(v, f, 5),
        lambda: sm.geodesics(v, f, 0),
        lambda: sm.match(v, f, demo[2], demo[3]),
        lambda: sm.evaluate(v, f, demo[2], demo[3], np.zeros(max(len(v), 1), dtype=int)),
    ]
    for call in calls:
        with pytest.raises(sm.InputError) as e:
            call()
        assert isinstance(e.value, ValueError)
        assert expected in str(e.value), str(e.value)


def test_bad_arguments_raise(demo, tmp_path):
    v1, f1, v2, f2, truth = demo
    with pytest.raises(sm.InputError, match="unknown method"):
        sm.match(v1, f1, v2, f2, method="nearest")
    with pytest.raises(sm.InputError, match="partial=True needs method"):
        sm.match(v1, f1, v2, f2, method="fm", partial=True)
    with pytest.raises(sm.InputError, match="SpatialMapOptions"):
        sm.match(v1, f1, v2, f2, spatial_options={"no_such_option": 1, "support": 3})
    with pytest.raises(sm.InputError, match="landmarks"):
        sm.match(v1, f1, v2, f2, landmarks=[[0, 10**6]])
    with pytest.raises(sm.InputError, match="on_bad_mesh"):
        sm.match(v1, f1, v2, f2, on_bad_mesh="ignore")
    with pytest.raises(sm.InputError, match="out of range"):
        sm.geodesics(v1, f1, [len(v1)])
    with pytest.raises(sm.InputError, match="entries for a source mesh"):
        sm.evaluate(v1, f1, v2, f2, np.zeros(3, dtype=int), gt=truth)
    with pytest.raises(sm.InputError, match="convex combination"):
        sm.evaluate(v1, f1, v2, f2, (truth[0], 2 * truth[1]), gt=truth)
    with pytest.raises(sm.FileError):
        sm.read_vts(tmp_path / "missing.vts")
    with pytest.raises(sm.InputError, match="unknown mesh format"):
        sm.write_mesh(tmp_path / "m.stl", v1, f1)
    with pytest.raises(sm.SpatialMapsError):
        sm.eigs(v1, f1, 10 * len(v1))


def test_gil_is_released_during_work(demo):
    """A Python thread keeps running while `match` works in Rust: it could not if the call
    held the GIL."""
    import threading

    v1, f1, v2, f2, _ = demo
    ticks = []
    done = threading.Event()

    def tick():
        while not done.is_set():
            ticks.append(1)
            done.wait(0.001)

    t = threading.Thread(target=tick)
    t.start()
    sm.match(v1, f1, v2, f2, n_eigen=30, k=15, k_zoomout_start=10, zoomout_k_final=20)
    done.set()
    t.join()
    # the ticking thread ran while Rust was matching (it could not, holding the GIL)
    assert len(ticks) > 5


def _largest_piece(v, f, keep_face):
    """The faces of ``f`` where ``keep_face`` holds, their largest edge-connected piece, with
    the vertices compacted: ``(v', f', kept original vertex ids)``."""
    f = f[keep_face]
    parent = np.arange(len(v))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    for a, b, c in f:
        for x, y in ((a, b), (b, c)):
            rx, ry = find(x), find(y)
            if rx != ry:
                parent[rx] = ry
    roots = np.array([find(a) for a in f[:, 0]])
    big = np.bincount(roots).argmax()
    f = f[roots == big]
    used = np.unique(f)
    new = -np.ones(len(v), dtype=np.int64)
    new[used] = np.arange(len(used))
    return v[used], new[f], used


def test_partial_match_runs_the_partial_pipeline():
    # 642 vertices per shape: PFM's k = 50 and ZoomOut's 100 eigenpairs need more than 162
    v1, f1, v2, f2, truth = sm.demo_pair(3)
    # the part: the source on one side of a plane through its centroid (largest piece), about
    # half of it, so that a region covering the whole shape is wrong
    side = v1[:, 0] - v1[:, 0].mean() <= 0.0
    vp, fp, kept = _largest_piece(v1, f1, side[f1].all(axis=1))
    assert 0.3 * len(v1) < len(vp) < 0.7 * len(v1)
    seen = {}
    for method in ("pfm", "zoomout-partial", "spatial"):
        r = sm.match(vp, fp, v2, f2, method=method, partial=True)
        n = len(vp)
        assert r.vertex_map.shape == (n,) and r.vertex_map.dtype == np.int64
        assert np.all((r.vertex_map >= 0) & (r.vertex_map < len(v2)))
        assert r.faces.shape == (n,) and np.allclose(r.bary.sum(axis=1), 1.0)
        assert r.region.shape == (len(v2),) and r.region.dtype == np.bool_
        assert 0.0 < r.region.mean() < 1.0
        assert r.report["partial"] is True
        assert r.report["method"] == method.replace("-", "_").replace("spatial", "spatial_partial")
        search = r.report["init_search"]
        assert len(search["candidates"]) > 1 and 0 <= search["winner"] < len(search["candidates"])
        if method == "spatial":
            assert r.one_to_one is not None and r.report["spatial_map"] is not None
        else:
            # the sub-vertex map of a spectral method is its vertex map
            assert np.allclose(r.positions(v2, f2), v2[r.vertex_map])
        seen[method] = r
    # the three start from the same (deterministic) search: equal reports but for the seconds
    a, b = (dict(seen[m].report["init_search"], seconds=0) for m in ("pfm", "spatial"))
    assert a == b
    # a "part" larger than the whole is refused
    with pytest.raises(sm.InputError, match="smaller than the whole"):
        sm.match(v2, f2, vp, fp, partial=True)
    with pytest.raises(sm.InputError, match="landmarks"):
        sm.match(vp, fp, v2, f2, partial=True, landmarks=[[0, 0]])
