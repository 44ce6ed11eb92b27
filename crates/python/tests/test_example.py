"""The example script, as a new user runs it: it matches a shared pair, prints the error line of
`spatialmaps eval` for the same map, and writes the error-curve plot."""

import re
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import REPO

EXAMPLE = REPO / "crates" / "python" / "examples" / "match_pair.py"


def test_example_prints_the_eval_error_and_writes_the_curve(cli, data, tmp_path):
    pytest.importorskip("matplotlib", reason="SKIPPED: matplotlib not installed")
    pair = data / "FAUST_r"
    if not (pair / "off" / "tr_reg_000.off").exists():
        pytest.skip(f"SKIPPED: {pair} not found")
    plot, map_file = tmp_path / "curve.png", tmp_path / "map.txt"
    p = subprocess.run([sys.executable, str(EXAMPLE), "--data", str(data), "--plot", str(plot),
                        "--save-map", str(map_file)], capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    line = next(x for x in p.stdout.splitlines() if x.startswith("vertex map (map.txt): "))
    ours = re.sub(r" in [0-9.]+ s$", "", line.split(": ", 1)[1])
    c = pair / "corres"
    e = cli("eval", pair / "off" / "tr_reg_000.off", pair / "off" / "tr_reg_001.off",
            "--map", map_file, "--gt-vts", c / "tr_reg_000.vts", c / "tr_reg_001.vts",
            "--sym", c / "tr_reg_001.sym.vts", "--json", tmp_path / "e.json")
    theirs = re.sub(r" in [0-9.]+ s$", "", e.stderr.strip())
    assert ours == theirs
    assert plot.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and plot.stat().st_size > 10_000
