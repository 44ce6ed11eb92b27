"""The adaptive descriptor guide's threshold, from per-pair results: for each threshold T,
each pair takes the guided run's error when the disagreement of its ZoomOut map
(`descriptor_disagreement` of a `--methods zoomout` bench run) is at most T, the unguided
run's otherwise -- the rule of `pipeline::Options::spatial_zoomout_guide_max_disagreement`,
which continues the same ZoomOut run either way (checked pair by pair against a run of the
rule itself in docs/RESULTS.md, "An adaptive descriptor guide").

Usage (from the repository root):
    python3 scripts/guide_threshold.py [--half all|even|odd] AGREE UNGUIDED GUIDED [...]
each triple three bench folders of one set: the zoomout run with the disagreements, the
spatial rows without and with the guide (ZoomOut's error taken from these when they have it).
`pairs.json` (bench-tosca, -tosca-r, -faust-r,
-scape) and `pairs.jsonl` (bench-shrec19) are both read. "even"/"odd": every other pair of the
agreement run's order, from the first / the second.
"""
import argparse
import json
import os

THRESHOLDS = [0.0, 0.05, 0.06, 0.065, 0.07, 0.075, 0.08, 0.085, 0.09, 0.1, 0.12, float("inf")]


def load(folder):
    """{(source, target): {method: (direct mean, descriptor_disagreement)}} in file order."""
    out = {}
    js = os.path.join(folder, "pairs.json")
    if os.path.exists(js):
        for p in json.load(open(js))["pairs"]:
            ms = out.setdefault((p["source"], p["target"]), {})
            for m, r in p["methods"].items():
                if "Ok" in r:
                    ms[m] = (r["Ok"]["direct_mean"], r["Ok"].get("descriptor_disagreement"))
    else:
        for line in open(os.path.join(folder, "pairs.jsonl")):
            r = json.loads(line)
            if r.get("mean") is None:
                continue
            ms = out.setdefault((r["source"], r["target"]), {})
            ms[r["method"]] = (r["mean"], r.get("descriptor_disagreement"))
            if r.get("vertex_mean") is not None:
                ms[r["method"] + "_vtx"] = (r["vertex_mean"], None)
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--half", default="all", choices=["all", "even", "odd"])
    ap.add_argument("folders", nargs="+")
    a = ap.parse_args()
    if len(a.folders) % 3:
        ap.error("folders come in triples: AGREE UNGUIDED GUIDED")
    for i in range(0, len(a.folders), 3):
        agree, un, gu = (load(f) for f in a.folders[i:i + 3])
        keys = [k for k in agree if "zoomout" in agree[k] and k in un and k in gu
                and agree[k]["zoomout"][1] is not None]
        keys = {"all": keys, "even": keys[0::2], "odd": keys[1::2]}[a.half]
        # ZoomOut's error from the spatial runs' folders when they ran it (the agreement run
        # may score fewer points, e.g. bench-shrec19 --sample), else from the agreement run
        zo = [next(f[k]["zoomout"][0] for f in (gu, un, agree) if "zoomout" in f[k])
              for k in keys]
        dis = [agree[k]["zoomout"][1] for k in keys]
        mz = sum(zo) / len(zo)
        methods = [m for m in ("spatial", "spatial_vtx")
                   if all(m in un[k] and m in gu[k] for k in keys)]
        print(f"== {a.folders[i + 1]} / {a.folders[i + 2]}: {len(keys)} pairs ({a.half}), "
              f"ZoomOut {mz:.5f}, disagreement {min(dis):.3f}-{max(dis):.3f}")
        for t in THRESHOLDS:
            cells = []
            for m in methods:
                v = [(gu if d <= t else un)[k][m][0] for k, d in zip(keys, dis)]
                mean = sum(v) / len(v)
                worse = sum(x > z + 0.002 for x, z in zip(v, zo))
                fails = sum(x > 0.08 for x in v)
                cells.append(f"{m} {mean:.5f} ({100 * (mean / mz - 1):+.1f} %, "
                             f"{fails} failures, {worse} above ZoomOut + 0.002)")
            print(f"  T {t:<6g} guided {sum(d <= t for d in dis):3d}: " + "; ".join(cells))


if __name__ == "__main__":
    main()
