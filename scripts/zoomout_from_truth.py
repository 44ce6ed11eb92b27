"""pyFM's ZoomOut started from the ground truth's own small functional map.

Usage (the peer venv of ../shared/peer/setup.sh, from the repository root):
    PY scripts/zoomout_from_truth.py DATASET SRC TGT K0 [--data ../shared/data]

Fits the truth's K0 x K0 functional map by least squares on the ground-truth points
(`corres/*.vts`), and runs pyFM's `zoomout_refine` (step 1, to k = 100) from it and from its
sign diagonal. Prints the mean Euclidean error of each result on the source, divided by
sqrt(source area): whether ZoomOut keeps a right start of that size.
"""
import argparse

import numpy as np
from pyFM.mesh import TriMesh
from pyFM.refine.zoomout import zoomout_refine

ap = argparse.ArgumentParser()
ap.add_argument("dataset")
ap.add_argument("src")
ap.add_argument("tgt")
ap.add_argument("k0", type=int)
ap.add_argument("--data", default="../shared/data")
a = ap.parse_args()
d = f"{a.data}/{a.dataset}"
ms = TriMesh.load(f"{d}/off/{a.src}.off")
mt = TriMesh.load(f"{d}/off/{a.tgt}.off")
ms.process(k=110, intrinsic=False, verbose=False)
mt.process(k=110, intrinsic=False, verbose=False)
vs = np.loadtxt(f"{d}/corres/{a.src}.vts", int) - 1
vt = np.loadtxt(f"{d}/corres/{a.tgt}.vts", int) - 1
# C (target x source): source coefficients -> target coefficients
c_truth = np.linalg.lstsq(ms.eigenvectors[vs, : a.k0], mt.eigenvectors[vt, : a.k0], rcond=None)[0].T
off = np.abs(c_truth - np.diag(np.diag(c_truth))).max()
print(f"{a.src}->{a.tgt} k0 {a.k0}: largest off-diagonal entry of the truth's map {off:.2f}")
for name, c0 in [("truth", c_truth), ("sign diagonal", np.diag(np.sign(np.diag(c_truth))))]:
    _, p2p = zoomout_refine(c0, ms.eigenvectors, mt.eigenvectors, nit=100 - a.k0, step=1,
                            return_p2p=True, verbose=False)
    # p2p: target vertex -> source vertex
    err = np.linalg.norm(ms.vertlist[p2p[vt]] - ms.vertlist[vs], axis=1).mean() / np.sqrt(ms.area)
    print(f"  ZoomOut from the {name}: error {err:.4f}")
