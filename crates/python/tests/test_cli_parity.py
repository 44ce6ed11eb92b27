"""The Python package gives what the `spatialmaps` command gives on the same pair: the same maps
(vertex, sub-vertex, one-to-one), the same report figures, the same evaluation, and the same
error messages."""

import json

import numpy as np
import pytest

import spatialmaps as sm

from conftest import cli_error

# small settings so that one match takes about a second on the 642-vertex demo pair
SMALL = {"n_eigen": 40, "k": 20, "k_zoomout_start": 10, "zoomout_k_final": 30}


@pytest.fixture(scope="module")
def pair(tmp_path_factory):
    """The demo pair written to OFF and read back (the arrays the command sees), its exact
    truth written as the `--gt-bary` file of `spatialmaps eval`, and the settings file."""
    d = tmp_path_factory.mktemp("pair")
    v1, f1, v2, f2, (tf, tb) = sm.demo_pair(3)
    sm.write_mesh(d / "src.off", v1, f1)
    sm.write_mesh(d / "tgt.off", v2, f2)
    v1, f1 = sm.read_mesh(d / "src.off")
    v2, f2 = sm.read_mesh(d / "tgt.off")
    with open(d / "truth.bary", "w") as out:
        for face, w in zip(tf, tb):
            out.write(f"{face} " + " ".join(repr(float(x)) for x in w) + "\n")
    (d / "config.json").write_text(json.dumps(SMALL))
    return d, (v1, f1, v2, f2), (tf, tb)


def read_bary(path):
    rows = [line.split() for line in open(path)]
    return (np.array([int(r[0]) for r in rows]),
            np.array([[float(x) for x in r[1:4]] for r in rows]))


@pytest.mark.parametrize("method", ["spatial", "fm-icp"])
def test_match_gives_the_cli_maps_and_report(cli, pair, method):
    d, (v1, f1, v2, f2), _ = pair
    out = d / f"cli-{method}"
    cli("--quiet", "match", d / "src.off", d / "tgt.off", "--out", out, "--method", method,
        "--config", d / "config.json")
    r = sm.match(v1, f1, v2, f2, method=method, **SMALL)
    assert np.array_equal(r.vertex_map, np.loadtxt(out / "map.txt", dtype=np.int64))
    report = json.loads((out / "report.json").read_text())
    assert r.report["method"] == report["method"]
    assert r.report["parameters"] == report["parameters"]
    assert r.report["sparse_matches"] == report["sparse_matches"]
    assert r.report["descriptor_disagreement"] == report["descriptor_disagreement"]
    assert r.report["descriptor_guide"] == report["descriptor_guide"]
    if method == "spatial":
        assert np.array_equal(r.one_to_one,
                              np.loadtxt(out / "map_one_to_one.txt", dtype=np.int64))
        faces, bary = read_bary(out / "map.bary")
        assert np.array_equal(r.faces, faces)
        assert np.array_equal(r.bary, bary)  # written with round-trip precision
        ours, theirs = r.report["spatial_map"], report["spatial_map"]
        for key in ("iterations", "energy", "initial_energy", "violation", "matched_coverage",
                    "constraints", "support"):
            assert ours[key] == theirs[key], key
        assert r.report["spatial_options"] == report["spatial_options"]
        # the soft map: columns are distributions, and its arg-max is the vertex map
        omega = r.soft_map
        assert omega.shape == (len(v2), len(v1))
        assert np.allclose(np.asarray(omega.sum(axis=0)).ravel(), 1.0, atol=1e-8)
        assert np.array_equal(np.asarray(omega.argmax(axis=0)).ravel(), r.vertex_map)
    else:
        assert r.one_to_one is None and r.soft_map is None


def test_the_spatial_start_settings_give_the_cli_maps(cli, pair):
    # the continuation's settings of --config, as keyword arguments: pyFM's continuation to 35
    # in steps of 5 with the descriptor guide, not the default bijective and unguided one
    d, (v1, f1, v2, f2), _ = pair
    settings = dict(SMALL, spatial_zoomout_k=35, spatial_zoomout_step=5,
                    spatial_zoomout_bijective=False, spatial_zoomout_descriptors=1.0)
    cfg = d / "config_start.json"
    cfg.write_text(json.dumps(settings))
    out = d / "cli-start"
    cli("--quiet", "match", d / "src.off", d / "tgt.off", "--out", out, "--config", cfg)
    r = sm.match(v1, f1, v2, f2, **settings)
    report = json.loads((out / "report.json").read_text())
    assert r.report["parameters"] == report["parameters"]
    assert report["parameters"]["spatial_zoomout_bijective"] is False
    assert report["parameters"]["spatial_zoomout_descriptors"] == 1.0
    assert report["parameters"]["spatial_zoomout_k"] == 35
    faces, bary = read_bary(out / "map.bary")
    assert np.array_equal(r.faces, faces)
    assert np.array_equal(r.bary, bary)
    # and the default (bijective) start gives another sub-vertex map
    default = sm.match(v1, f1, v2, f2, spatial_zoomout_k=35, **SMALL)
    assert default.report["parameters"]["spatial_zoomout_bijective"] is True
    assert default.report["parameters"]["spatial_zoomout_descriptors"] == 1.0
    assert default.report["parameters"]["spatial_zoomout_guide_max_disagreement"] == 0.08
    assert not np.array_equal(default.bary, r.bary)
    # the adaptive guide's threshold, as the --config key: at 0 nothing is guided (the
    # unguided start), at infinity every pair (the guided one), and the report says which
    unguided = sm.match(v1, f1, v2, f2, spatial_zoomout_k=35, spatial_zoomout_descriptors=0.0,
                        **SMALL)
    guided = sm.match(v1, f1, v2, f2, spatial_zoomout_k=35,
                      spatial_zoomout_guide_max_disagreement=float("inf"), **SMALL)
    assert not np.array_equal(unguided.bary, guided.bary)
    for t, want, weight in [(0.0, unguided, 0.0), (1e9, guided, 1.0)]:
        a = sm.match(v1, f1, v2, f2, spatial_zoomout_k=35,
                     spatial_zoomout_guide_max_disagreement=t, **SMALL)
        assert np.array_equal(a.bary, want.bary)
        g = a.report["descriptor_guide"]
        assert g["weight"] == weight and g["max_disagreement"] == t
        assert 0.0 < g["disagreement"] < 1.0
    with pytest.raises(sm.InputError):
        sm.match(v1, f1, v2, f2, spatial_zoomout_guide_max_disagreement=-1.0, **SMALL)
    # a negative weight is refused
    with pytest.raises(sm.InputError):
        sm.match(v1, f1, v2, f2, spatial_zoomout_descriptors=-1.0, **SMALL)


def test_evaluate_gives_the_cli_figures(cli, pair):
    d, (v1, f1, v2, f2), truth = pair
    out = d / "cli-spatial-eval"
    cli("--quiet", "match", d / "src.off", d / "tgt.off", "--out", out, "--config",
        d / "config.json")
    r = sm.match(v1, f1, v2, f2, **SMALL)
    for map_file, ours in [("map.txt", r.vertex_map), ("map.bary", r.points)]:
        cli("--quiet", "eval", d / "src.off", d / "tgt.off", "--map", out / map_file,
            "--gt-bary", d / "truth.bary", "--gt-zero-based", "--json", out / "e.json")
        theirs = json.loads((out / "e.json").read_text())
        e = sm.evaluate(v1, f1, v2, f2, ours, gt=truth)
        for key in ("mean", "median", "sym_allowed_mean", "picked", "coverage", "points"):
            assert e[key] == theirs[key], (map_file, key)
        assert e["evaluation"]["direct"] == theirs["evaluation"]["direct"]
        assert e["evaluation"]["quality"] == theirs["evaluation"]["quality"]
    # a good map on this pair (the demo's spatial map is at about 0.02)
    assert e["mean"] < 0.05


def test_repair_gives_the_cli_maps_on_the_input_ids(cli, pair):
    """A source with an unreferenced vertex and a duplicated face: refused by default with the
    problems named, repaired on request, and the maps refer to the input's vertex ids."""
    d, (v1, f1, v2, f2), _ = pair
    v1b = np.vstack([v1, [[5.0, 5.0, 5.0]]])           # an unreferenced vertex
    f1b = np.vstack([f1, f1[:1]])                       # a duplicate face
    sm.write_mesh(d / "src_bad.off", v1b, f1b)
    p = cli("match", d / "src_bad.off", d / "tgt.off", "--out", d / "bad", "--config",
            d / "config.json", "--method", "zoomout", check=False)
    message = cli_error(p)
    with pytest.raises(sm.InputError) as e:
        sm.match(v1b, f1b, v2, f2, method="zoomout", **SMALL)
    # the same list of problems; the hint names the Python spelling of the option
    problems = message.split(": ", 1)[1].split(" — ")[0]
    assert str(e.value) == f'source: {problems} — pass on_bad_mesh="repair" to remove them'
    out = d / "repaired"
    cli("--quiet", "match", d / "src_bad.off", d / "tgt.off", "--out", out, "--config",
        d / "config.json", "--method", "zoomout", "--on-bad-mesh", "repair")
    r = sm.match(v1b, f1b, v2, f2, method="zoomout", on_bad_mesh="repair", **SMALL)
    assert len(r.vertex_map) == len(v1b)
    assert np.array_equal(r.vertex_map, np.loadtxt(out / "map.txt", dtype=np.int64))
    assert r.report["source_mesh"]["repaired"] is True


def test_the_reverse_rule_is_the_cli_config_key(cli, pair):
    """reverse_search: a dict is the --config object (here one that always runs the reverse
    search: the same map and decision as the CLI's), False turns it off, a bad one is
    refused."""
    d, (v1, f1, v2, f2), _ = pair
    rule = {"max_margin": 1e9, "min_disagreement": 0.0}
    cfg = json.loads((d / "config.json").read_text())
    cfg["reverse_search"] = rule
    (d / "config_rev.json").write_text(json.dumps(cfg))
    out = d / "cli-rev"
    cli("--quiet", "match", d / "src.off", d / "tgt.off", "--out", out, "--config",
        d / "config_rev.json", "--method", "zoomout")
    theirs = json.loads((out / "report.json").read_text())
    r = sm.match(v1, f1, v2, f2, method="zoomout", reverse_search=rule, **SMALL)
    assert np.array_equal(r.vertex_map, np.loadtxt(out / "map.txt", dtype=np.int64))
    assert r.report["reverse_search"] == theirs["reverse_search"]
    assert r.report["reverse_search"]["ran"] is True
    assert r.report["parameters"]["reverse_search"] == rule
    off = sm.match(v1, f1, v2, f2, method="zoomout", reverse_search=False, **SMALL)
    assert off.report["reverse_search"] is None
    assert off.report["parameters"]["reverse_search"] is None
    default = sm.match(v1, f1, v2, f2, method="zoomout", **SMALL)
    assert default.report["parameters"]["reverse_search"] == {
        "max_margin": 0.1, "min_disagreement": 0.08}
    for bad in [{"max_margin": -1.0}, {"margin": 0.1}, 0.1]:
        with pytest.raises(sm.InputError):
            sm.match(v1, f1, v2, f2, method="zoomout", reverse_search=bad, **SMALL)
    # checked for parts too, as the CLI checks its --config with --partial
    with pytest.raises(sm.InputError, match="reverse_search"):
        sm.match(v1, f1, v2, f2, partial=True, reverse_search={"max_margin": -1.0}, **SMALL)


def test_duplicates_that_cut_a_mesh_are_refused_as_by_the_cli(cli, pair):
    """A source given as a triangle soup (every face its own three vertices): the duplicate
    vertices cut it into pieces, so both front ends refuse it with the same words unless
    asked to repair, and then weld it and give the same map on the input ids."""
    d, (v1, f1, v2, f2), _ = pair
    v1s = v1[f1].reshape(-1, 3)
    f1s = np.arange(len(v1s)).reshape(-1, 3)
    sm.write_mesh(d / "src_soup.off", v1s, f1s)
    p = cli("match", d / "src_soup.off", d / "tgt.off", "--out", d / "soup", "--config",
            d / "config.json", "--method", "zoomout", check=False)
    message = cli_error(p)
    assert "duplicate vertices" in message
    with pytest.raises(sm.InputError) as e:
        sm.match(v1s, f1s, v2, f2, method="zoomout", **SMALL)
    what = message.split(": ", 1)[1].split(" — ")[0]
    assert str(e.value) == f'source: {what} — pass on_bad_mesh="repair" to weld them'
    out = d / "soup_repaired"
    cli("--quiet", "match", d / "src_soup.off", d / "tgt.off", "--out", out, "--config",
        d / "config.json", "--method", "zoomout", "--on-bad-mesh", "repair")
    r = sm.match(v1s, f1s, v2, f2, method="zoomout", on_bad_mesh="repair", **SMALL)
    assert len(r.vertex_map) == len(v1s)
    assert np.array_equal(r.vertex_map, np.loadtxt(out / "map.txt", dtype=np.int64))
    cli_report = json.loads((out / "report.json").read_text())
    assert r.report["source_mesh"] == cli_report["source_mesh"]
    assert r.report["source_mesh"]["matched_vertices"] == len(v1)


def test_error_messages_are_the_cli_messages(cli, tmp_path):
    bad = tmp_path / "truncated.off"
    bad.write_text("OFF\n3 1 0\n0 0 0\n1 0 0\n")
    message = cli_error(cli("eigs", bad, "--k", "3", "--json", "-", check=False))
    with pytest.raises(sm.InputError) as e:
        sm.read_mesh(bad)
    assert str(e.value) == message
    missing = tmp_path / "missing.off"
    message = cli_error(cli("info", missing, check=False))
    with pytest.raises(sm.FileError) as e:
        sm.read_mesh(missing)
    assert str(e.value) == message
    # same-id ground truth on meshes of different sizes
    v1, f1, v2, f2, _ = sm.demo_pair(2)
    v3, f3, _, _, _ = sm.demo_pair(1)
    sm.write_mesh(tmp_path / "a.off", v1, f1)
    sm.write_mesh(tmp_path / "b.off", v3, f3)
    (tmp_path / "map.txt").write_text("0\n" * len(v1))
    message = cli_error(cli("eval", tmp_path / "a.off", tmp_path / "b.off", "--map",
                            tmp_path / "map.txt", "--gt-identity", "--json", "-",
                            check=False))
    with pytest.raises(sm.InputError) as e:
        sm.evaluate(v1, f1, v3, f3, np.zeros(len(v1), dtype=int), gt="identity")
    assert str(e.value) == message
