"""Match a pair of the shared benchmark data, print its error, plot its error curve.

    python crates/python/examples/match_pair.py                       # FAUST_r tr_reg_000 -> 001
    python crates/python/examples/match_pair.py --dataset TOSCA_r --source cat0 --target cat2

The pair is matched with the default pipeline (the spatial map, from ZoomOut) and scored on the
dataset's 5000 ground-truth points (`.vts` files, with the left-right symmetric truth), exactly
as

    spatialmaps match SRC TGT --out OUT
    spatialmaps eval SRC TGT --map OUT/map.txt --gt-vts A.vts B.vts --sym B.sym.vts --json e.json

would: the printed line is the one `spatialmaps eval` prints. `--save-map FILE` writes the vertex
map in the format of `map.txt`, to check with the command. The cumulative error curves of the
vertex map, the one-to-one map and the sub-vertex map are written to `--plot` (PNG).
"""

import argparse
import time
from pathlib import Path

import numpy as np

import spatialmaps as sm

REPO = Path(__file__).resolve().parents[3]


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--data", type=Path, default=REPO.parent / "shared" / "data",
                    help="the shared data folder (default ../shared/data beside the repository)")
    ap.add_argument("--dataset", default="FAUST_r", help="TOSCA_r or FAUST_r (default FAUST_r)")
    ap.add_argument("--source", default="tr_reg_000")
    ap.add_argument("--target", default="tr_reg_001")
    ap.add_argument("--plot", type=Path, default=Path("error_curve.png"))
    ap.add_argument("--save-map", type=Path, help="write the vertex map (map.txt format)")
    ap.add_argument("--threads", type=int, default=1)
    a = ap.parse_args()

    d = a.data / a.dataset
    src_file, tgt_file = d / "off" / f"{a.source}.off", d / "off" / f"{a.target}.off"
    v1, f1 = sm.read_mesh(src_file)
    v2, f2 = sm.read_mesh(tgt_file)
    gt = (sm.read_vts(d / "corres" / f"{a.source}.vts"),
          sm.read_vts(d / "corres" / f"{a.target}.vts"))
    sym = (gt[0], sm.read_vts(d / "corres" / f"{a.target}.sym.vts"))

    t0 = time.perf_counter()
    r = sm.match(v1, f1, v2, f2, threads=a.threads)
    print(f"spatial map {a.source} -> {a.target}: {len(v1)} -> {len(v2)} vertices "
          f"in {time.perf_counter() - t0:.1f} s")
    if a.save_map:
        np.savetxt(a.save_map, r.vertex_map, fmt="%d")

    curves = {}
    for label, m in [("vertex map (map.txt)", r.vertex_map),
                     ("one-to-one map", r.one_to_one),
                     ("sub-vertex map", r.points)]:
        e = sm.evaluate(v1, f1, v2, f2, m, gt=gt, sym=sym)
        # the line `spatialmaps eval` prints
        print(f"{label}: mean error {e['mean']:.4f} (median {e['median']:.4f}, symmetry "
              f"allowed {e['sym_allowed_mean']:.4f}) over {e['points']} points in "
              f"{e['seconds']:.2f} s")
        curves[label] = e["evaluation"]["direct"]["fine_curve"]  # t = 0 ... 0.1

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for label, c in curves.items():
        ax.plot(c["thresholds"], c["fraction"], label=label)
    ax.set_xlabel("geodesic error / sqrt(area)")
    ax.set_ylabel("fraction of ground-truth points")
    ax.set_title(f"{a.dataset} {a.source} -> {a.target}")
    ax.set_xlim(0, 0.1)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    fig.savefig(a.plot, dpi=120)
    print(f"wrote {a.plot}")


if __name__ == "__main__":
    main()
