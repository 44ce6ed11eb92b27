"""Shared fixtures: the repository, the shared benchmark data and the `spatialmaps` binary.

The data is read from ``../shared/data`` beside the repository (its licences forbid
redistribution); tests that need it, or the binary, or an optional peer package, are skipped
with a ``SKIPPED: ...`` reason when it is absent.
"""

import os
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
DATA = REPO.parent / "shared" / "data"


def cli_binary():
    """The `spatialmaps` binary: $SPATIALMAPS_BIN, else target/{debug,release} of the
    repository (or of $CARGO_TARGET_DIR), else the one on PATH."""
    env = os.environ.get("SPATIALMAPS_BIN")
    if env:
        return Path(env) if Path(env).exists() else None
    roots = [Path(os.environ["CARGO_TARGET_DIR"])] if "CARGO_TARGET_DIR" in os.environ else []
    roots.append(REPO / "target")
    for root in roots:
        for profile in ("debug", "release"):
            p = root / profile / "spatialmaps"
            if p.exists():
                return p
    found = shutil.which("spatialmaps")
    return Path(found) if found else None


@pytest.fixture(scope="session")
def cli():
    """Runs the `spatialmaps` binary; returns the CompletedProcess (text mode)."""
    exe = cli_binary()
    if exe is None:
        pytest.skip("SKIPPED: no spatialmaps binary (cargo build -p spatialmaps-cli, or set "
                    "SPATIALMAPS_BIN)")

    def run(*args, check=True):
        p = subprocess.run([str(exe), *map(str, args)], capture_output=True, text=True)
        if check and p.returncode != 0:
            raise AssertionError(f"spatialmaps {' '.join(map(str, args))} failed:\n{p.stderr}")
        return p

    return run


@pytest.fixture(scope="session")
def data():
    """The shared data folder (skips when absent)."""
    if not DATA.is_dir():
        pytest.skip(f"SKIPPED: shared data not found at {DATA}")
    return DATA


def cli_error(p):
    """The message of a failed command: its one stderr line without `spatialmaps: error: `."""
    assert p.returncode == 1, p.stderr
    lines = p.stderr.strip().splitlines()
    assert len(lines) == 1, p.stderr
    prefix = "spatialmaps: error: "
    assert lines[0].startswith(prefix), lines[0]
    return lines[0][len(prefix):]
