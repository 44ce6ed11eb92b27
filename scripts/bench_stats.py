#!/usr/bin/env python3
"""Summary figures of `cargo xtask bench-*` output folders (their pairs.json).

    python3 scripts/bench_stats.py results/init_tosca [results/init_faust ...]
    python3 scripts/bench_stats.py --compare results/base_tosca results/init_tosca
    python3 scripts/bench_stats.py --halves results/init_faust

For every folder and method: pairs, mean of the per-pair mean errors (direct ground truth and
symmetry allowed), failures (pairs whose mean error exceeds --fail, default 0.08), median of the
per-pair means, mean coverage of the vertex map and mean seconds per pair (`total_seconds`, all
stages of the method, evaluation excluded). With --compare A B: the same for both and, per pair,
every pair whose direct or symmetry-allowed mean changed by more than --delta (default 0.002).
Only the standard library is used.
"""
import argparse
import json
import statistics
import sys
from pathlib import Path


def load(folder):
    d = json.loads((Path(folder) / "pairs.json").read_text())
    rows = {}
    for p in d["pairs"]:
        for method, r in p["methods"].items():
            if "Ok" not in r:
                rows.setdefault(method, {})[(p["source"], p["target"])] = None
                continue
            rows.setdefault(method, {})[(p["source"], p["target"])] = r["Ok"]
    return d["meta"], rows


def stats(res, fail):
    ok = [r for r in res.values() if r is not None]
    direct = [r["direct_mean"] for r in ok]
    best = [r["best_mean"] for r in ok]
    cov = [r["coverage"] for r in ok if r.get("coverage") is not None]
    secs = [r["total_seconds"] for r in ok]
    return {
        "pairs": f"{len(ok)}/{len(res)}",
        "direct_mean": statistics.fmean(direct),
        "sym_allowed_mean": statistics.fmean(best),
        "fail_direct": sum(e > fail for e in direct),
        "fail_sym_allowed": sum(e > fail for e in best),
        "median_of_means": statistics.median(direct),
        "coverage": statistics.fmean(cov) if cov else float("nan"),
        "seconds_per_pair": statistics.fmean(secs),
    }


def print_stats(folder, meta, rows, fail, halves):
    for method, res in rows.items():
        s = stats(res, fail)
        print(
            f"{folder} [{meta['bench']}] {method}: pairs {s['pairs']}, "
            f"direct mean {s['direct_mean']:.5f}, sym-allowed mean {s['sym_allowed_mean']:.5f}, "
            f"failures (> {fail}) direct {s['fail_direct']} / sym-allowed {s['fail_sym_allowed']}, "
            f"median {s['median_of_means']:.5f}, coverage {s['coverage']:.4f}, "
            f"s/pair {s['seconds_per_pair']:.2f} (wall {meta['wall_seconds']:.0f} s, "
            f"{meta['threads']} at a time)"
        )
        failing = [
            f"{k[0]}-{k[1]} {r['direct_mean']:.4f}" + (" (sym-allowed %.4f)" % r["best_mean"]
                                                     if r["picked"] == "symmetric" else "")
            for k, r in res.items() if r is not None and r["direct_mean"] > fail
        ]
        print(f"  failing pairs: {', '.join(failing) if failing else 'none'}")
        if halves:
            items = list(res.items())
            for name, part in (("odd lines", items[0::2]), ("even lines", items[1::2])):
                h = stats(dict(part), fail)
                print(
                    f"  {name} of the pair list ({h['pairs']}): direct mean {h['direct_mean']:.5f}, "
                    f"sym-allowed mean {h['sym_allowed_mean']:.5f}, failures direct {h['fail_direct']}"
                )


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    ap.add_argument("--compare", action="store_true", help="exactly two folders: before, after")
    ap.add_argument("--fail", type=float, default=0.08)
    ap.add_argument("--delta", type=float, default=0.002)
    ap.add_argument("--halves", action="store_true",
                    help="also the pairs on odd and on even lines of the pair list apart")
    a = ap.parse_args()
    loaded = [(f, *load(f)) for f in a.folders]
    for f, meta, rows in loaded:
        print_stats(f, meta, rows, a.fail, a.halves)
    if not a.compare:
        return
    if len(loaded) != 2:
        sys.exit("--compare takes exactly two folders")
    (fa, _, ra), (fb, _, rb) = loaded
    for method in ra:
        if method not in rb:
            continue
        print(f"\n{method}: pairs changed by more than {a.delta} ({fa} -> {fb})")
        print("| pair | direct before | direct after | sym-allowed before | sym-allowed after |")
        print("|---|---|---|---|---|")
        better = worse = sbetter = sworse = 0
        for key, x in ra[method].items():
            y = rb[method].get(key)
            if x is None or y is None:
                continue
            dd = y["direct_mean"] - x["direct_mean"]
            db = y["best_mean"] - x["best_mean"]
            if abs(dd) > a.delta or abs(db) > a.delta:
                better += dd < -a.delta
                worse += dd > a.delta
                sbetter += db < -a.delta
                sworse += db > a.delta
                tag = lambda r: " (s)" if r["picked"] == "symmetric" else ""
                print(
                    f"| {key[0]}-{key[1]} | {x['direct_mean']:.4f} | {y['direct_mean']:.4f} | "
                    f"{x['best_mean']:.4f}{tag(x)} | {y['best_mean']:.4f}{tag(y)} |"
                )
        print(f"direct error lower on {better}, higher on {worse}; "
              f"symmetry-allowed error lower on {sbetter}, higher on {sworse}")


if __name__ == "__main__":
    main()
