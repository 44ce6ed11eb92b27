#!/usr/bin/env python3
"""Re-weighting the initialization search's scores offline.

Input: the JSON lines of `crates/fmap/examples/search_diag.rs` (every candidate's scores and its
Euclidean error against the ground truth) for the TOSCA_r and FAUST_r test pairs, one file per
dataset and starting line, e.g.

    cargo run --release -p spatialmaps-fmap --example search_diag -- ../shared/data/TOSCA_r diag_tosca_0.jsonl 0 19
    cargo run --release -p spatialmaps-fmap --example search_diag -- ../shared/data/TOSCA_r diag_tosca_19.jsonl 19 19
    cargo run --release -p spatialmaps-fmap --example search_diag -- ../shared/data/FAUST_r diag_faust_0.jsonl 0 35
    cargo run --release -p spatialmaps-fmap --example search_diag -- ../shared/data/FAUST_r diag_faust_35.jsonl 35 34
    python3 scripts/search_reweight.py diag_tosca_0.jsonl diag_tosca_19.jsonl diag_faust_0.jsonl diag_faust_35.jsonl

(the number after the dataset name in each file name is the 0-based line of test_pairs.txt the
file starts at). For every weighting of a grid the winner of each pair is recomputed; weightings
are ranked on the odd lines (1st, 3rd, ... of each list) and shown with their figures on the
even lines. Only the standard library is used.
"""
import itertools
import json
import re
import sys


def load(paths):
    rows = []
    for f in paths:
        m = re.search(r"_(\d+)\.jsonl$", f)
        start = int(m.group(1)) if m else 0
        for i, line in enumerate(open(f)):
            d = json.loads(line)
            d["line"] = start + i
            rows.append(d)
    return rows


def total(c, w):
    s = c["scores"]
    return (s["distortion"] + w[0] * s["orientation"] + w[1] * s["descriptor"]
            + w[2] * s["chirality"] + w[3] * s["laplacian"])


def evaluate(w, sel):
    errs = [min(d["candidates"], key=lambda c: total(c, w))["err"] for d in sel]
    return sum(errs) / len(errs), sum(e > 0.08 for e in errs)


def main():
    rows = load(sys.argv[1:])
    odd = [d for d in rows if d["line"] % 2 == 0]
    even = [d for d in rows if d["line"] % 2 == 1]
    current = (1.0, 0.3, 1.0, 10.0)  # fmap::search::SearchOptions::default()
    for name, sel in (("all", rows), ("odd", odd), ("even", even)):
        oracle = sum(min(c["err"] for c in d["candidates"]) for d in sel) / len(sel)
        print("%-4s %3d pairs: current %.4f (%d > 0.08), oracle %.4f"
              % ((name, len(sel)) + evaluate(current, sel) + (oracle,)))
    grid = itertools.product([0.25, 0.5, 1, 1.5, 2], [0, 0.15, 0.3, 0.6, 1],
                             [0.5, 1, 1.5, 2, 3, 4], [2.5, 5, 10, 20, 40])
    ranked = sorted((evaluate(w, odd)[::-1], w) for w in grid)
    print("best weightings (orientation, descriptor, chirality, laplacian) on the odd lines:")
    for (bad, m), w in ranked[:10]:
        me, be = evaluate(w, even)
        print("  %s odd %.4f (%d) | even %.4f (%d)" % (w, m, bad, me, be))


if __name__ == "__main__":
    main()
