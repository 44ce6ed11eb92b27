#!/usr/bin/env python3
"""How far a benchmark pair is from an isometry: exact geodesic distances (gdist, MMP) between
the same 20 ground-truth points on both shapes, normalized by sqrt(area), from the first 10 of
them; prints the median relative difference and the mean absolute one (pairs closer than
0.02 sqrt(area) left out).

    PY=$(../shared/peer/setup.sh | tail -1)
    $PY scripts/geodesic_isometry.py SRC.off TGT.off [SRC.vts TGT.vts]

Without .vts files the meshes must share vertex ids (TOSCA, SCAPE). Seeded: same output every
run.
"""
import sys

import gdist
import numpy as np


def read_off(path):
    tok = open(path).read().split()
    assert tok[0] == "OFF", path
    n, f = int(tok[1]), int(tok[2])
    v = np.array(tok[4:4 + 3 * n], float).reshape(n, 3)
    faces = np.array(tok[4 + 3 * n:4 + 3 * n + 4 * f], int).reshape(f, 4)[:, 1:]
    return v, faces.astype(np.int32)


def sqrt_area(v, f):
    e1, e2 = v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]]
    return np.sqrt(0.5 * np.linalg.norm(np.cross(e1, e2), axis=1).sum())


def main():
    vs, fs = read_off(sys.argv[1])
    vt, ft = read_off(sys.argv[2])
    if len(sys.argv) > 4:
        a = np.loadtxt(sys.argv[3], int) - 1
        b = np.loadtxt(sys.argv[4], int) - 1
    else:
        a = b = np.arange(len(vs))
    ks = np.random.default_rng(0).choice(len(a), 20, replace=False)
    pa, pb = a[ks].astype(np.int32), b[ks].astype(np.int32)
    na, nb = sqrt_area(vs, fs), sqrt_area(vt, ft)
    rel, dif = [], []
    for i in range(10):
        ds = gdist.compute_gdist(vs, fs, pa[i:i + 1], pa) / na
        dt = gdist.compute_gdist(vt, ft, pb[i:i + 1], pb) / nb
        keep = ds > 0.02
        rel += list(np.abs(dt[keep] - ds[keep]) / ds[keep])
        dif += list(np.abs(dt[keep] - ds[keep]))
    print(f"median relative difference {np.median(rel):.4f}, mean absolute {np.mean(dif):.4f}")


if __name__ == "__main__":
    main()
