#!/usr/bin/env bash
# Same-run timing of the default `spatialmaps match` (the spatial map from ZoomOut, eigenbases
# included, one thread) against pyFM's whole ZoomOut pipeline (`../shared/peer/peer.py --method
# zoomout`), alternating on the same 5k pairs (TOSCA_r, FAUST_r test pairs), with the stage
# breakdown of report.json and the errors of both. Run from the repository root after
# `cargo build --release -p spatialmaps-cli`.
#   scripts/speed5k_vs_pyfm.sh [PAIRS_PER_DATASET] [OUT_DIR]
# Writes OUT_DIR/rows.tsv (one row per pair) and prints the means and the ratio.
set -euo pipefail
n=${1:-3}
out=${2:-results/speed5k_vs_pyfm}
PY=$(../shared/peer/setup.sh | tail -1)
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 RAYON_NUM_THREADS=1
mkdir -p "$out"
rows=$out/rows.tsv
: > "$rows"
for ds in TOSCA_r FAUST_r; do
  D=../shared/data/$ds
  head -"$n" "$D/test_pairs.txt" | while read -r s t; do
    o=$out/$ds/${s}__$t
    mkdir -p "$o"
    ./target/release/spatialmaps --quiet match "$D/off/$s.off" "$D/off/$t.off" --threads 1 --out "$o/ours"
    ./target/release/spatialmaps --quiet eval "$D/off/$s.off" "$D/off/$t.off" --map "$o/ours/map.bary" \
      --gt-vts "$D/corres/$s.vts" "$D/corres/$t.vts" --json "$o/ours_eval.json"
    "$PY" ../shared/peer/peer.py "$D/off/$s.off" "$D/off/$t.off" --no-resample --method zoomout \
      --gt-vts "$D/corres/$s.vts" "$D/corres/$t.vts" --out "$o/peer.json" > "$o/peer.log" 2>&1
    python3 - "$o" "$ds" "$s" "$t" >> "$rows" <<'PYEOF'
import json, sys
o, ds, s, t = sys.argv[1:5]
r = json.load(open(o + "/ours/report.json"))
tm, sm = r["timings_s"], r["spatial_map"]["timings"]
ev = json.load(open(o + "/ours_eval.json"))
peer = json.load(open(o + "/peer.json"))
print("\t".join(str(x) for x in [
    ds, s, t, round(tm["wall"], 3), round(tm["eigen"], 3), round(tm.get("init_search") or 0, 3),
    round(tm["refine"], 3), round(sm["total"], 3), round(sm["optimize"], 3),
    round(peer["timings_s"]["matching"], 3), round(ev["mean"], 5),
    round(peer["summary"]["zoomout"]["direct"], 5)]))
PYEOF
    tail -1 "$rows"
  done
done
python3 - "$rows" <<'PYEOF'
import sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip()]
f = lambda k: sum(float(r[k]) for r in rows) / len(rows)
print(f"{len(rows)} pairs: ours wall {f(3):.2f} s (eigen {f(4):.2f}, init search {f(5):.2f}, "
      f"zoomout {f(6):.2f}, spatial {f(7):.2f} of which FISTA {f(8):.2f}); "
      f"pyFM ZoomOut {f(9):.2f} s; pyFM / ours = {f(9) / f(3):.2f}; "
      f"mean error ours {f(10):.4f}, pyFM ZoomOut {f(11):.4f}")
PYEOF
