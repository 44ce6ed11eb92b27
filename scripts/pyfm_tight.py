"""Runs the pyFM reference pipeline (../shared/peer/peer.py, same arguments) with pyFM's
functional-map solve converged tightly: L-BFGS-B with factr=10, pgtol=1e-12 and no iteration
cap, instead of pyFM's defaults (factr=1e7, pgtol=1e-5). Used to test whether differences
between our ZoomOut and pyFM's come from pyFM's inexact k = 20 solve (docs/RESULTS.md).

    $(../shared/peer/setup.sh | tail -1) scripts/pyfm_tight.py SRC.off TGT.off [peer.py options]
"""
import os
import runpy
import sys

import scipy.optimize as so

import pyFM.functional as functional

_orig = so.fmin_l_bfgs_b


def _tight(func, x0, args=(), factr=1e7, pgtol=1e-5, **kw):
    kw.setdefault("maxiter", 100000)
    kw.setdefault("maxfun", 1000000)
    return _orig(func, x0, args=args, factr=10.0, pgtol=1e-12, **kw)


functional.fmin_l_bfgs_b = _tight
peer = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "peer", "peer.py")
sys.argv = ["peer.py"] + sys.argv[1:]
sys.path.insert(0, os.path.dirname(peer))
runpy.run_path(peer, run_name="__main__")
