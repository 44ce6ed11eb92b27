#!/usr/bin/env python3
"""A refinement against its start, per pair, from one `cargo xtask bench-*` folder.

    python3 scripts/refine_stats.py results/s15_rtosca zoomout spatial,spatial_vtx,spatial_1to1

For each method after the base (default base `zoomout`): the mean of the pair means over all
pairs (direct ground truth), and on the pairs the base gets right (its mean below --right,
default 0.05) the median of the per-pair ratios method / base and the ratio of the means; then
the pairs where the method is lower / higher than the base by more than --delta (default
0.002), the higher ones listed. These are the refinement issue's figures. Only the standard
library is used.
"""
import argparse
import json
import statistics
from pathlib import Path


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("folder")
    ap.add_argument("base", nargs="?", default="zoomout")
    ap.add_argument("methods", nargs="?", default="spatial")
    ap.add_argument("--right", type=float, default=0.05)
    ap.add_argument("--delta", type=float, default=0.002)
    a = ap.parse_args()
    d = json.loads((Path(a.folder) / "pairs.json").read_text())
    methods = a.methods.split(",")
    rows = []
    for p in d["pairs"]:
        m = p["methods"]
        if "Ok" not in m.get(a.base, {}) or any("Ok" not in m.get(o, {}) for o in methods):
            continue
        rows.append(
            (
                f"{p['source']}-{p['target']}",
                m[a.base]["Ok"]["direct_mean"],
                {o: m[o]["Ok"]["direct_mean"] for o in methods},
            )
        )
    right = [r for r in rows if r[1] < a.right]
    base_all = statistics.fmean(r[1] for r in rows)
    print(
        f"{a.folder}: {len(rows)} pairs, {len(right)} where {a.base} < {a.right}; "
        f"{a.base} mean {base_all:.5f}"
    )
    for o in methods:
        mean_all = statistics.fmean(r[2][o] for r in rows)
        ratios = [r[2][o] / r[1] for r in right]
        of_means = statistics.fmean(r[2][o] for r in right) / statistics.fmean(
            r[1] for r in right
        )
        lower = [r for r in rows if r[1] - r[2][o] > a.delta]
        higher = [r for r in rows if r[2][o] - r[1] > a.delta]
        print(
            f"  {o}: mean {mean_all:.5f} ({100 * (mean_all / base_all - 1):+.1f} %); "
            f"right pairs: median ratio {statistics.median(ratios):.3f}, "
            f"ratio of means {of_means:.3f}; lower / higher by > {a.delta}: "
            f"{len(lower)} / {len(higher)}"
            + (
                " (" + ", ".join(f"{r[0]} {r[1]:.4f} -> {r[2][o]:.4f}" for r in higher) + ")"
                if higher
                else ""
            )
        )


if __name__ == "__main__":
    main()
