#!/usr/bin/env bash
# ZoomOut accuracy against the pyFM reference on EVERY line of the TOSCA_r and FAUST_r
# test_pairs.txt (38 + 69 pairs), both maps scored by the same evaluator: `spatialmaps eval`
# (fast-marching geodesics, all ground-truth points of the .vts files, direct truth).
# The reference is run with `--vts-n 20` only to keep its own (gdist) evaluation short; its map
# does not depend on that. One thread each. Run from the repository root after
# `cargo build --release -p spatialmaps-cli`.
#   scripts/zoomout_vs_pyfm_all.sh [OUT_DIR] [MAX_PAIRS_PER_DATASET]
set -euo pipefail
out=${1:-results/zoomout_vs_pyfm_all}
max=${2:-1000}
PY=$(../shared/peer/setup.sh | tail -1)
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 RAYON_NUM_THREADS=1
for ds in TOSCA_r FAUST_r; do
  D=../shared/data/$ds
  head -"$max" "$D/test_pairs.txt" | while read -r s t; do
    o=$out/$ds/${s}__$t
    mkdir -p "$o"
    if [ ! -s "$o/ours_eval.json" ]; then
      ./target/release/spatialmaps --quiet match "$D/off/$s.off" "$D/off/$t.off" --method zoomout --out "$o/ours"
      ./target/release/spatialmaps --quiet eval "$D/off/$s.off" "$D/off/$t.off" --map "$o/ours/map.txt" \
        --gt-vts "$D/corres/$s.vts" "$D/corres/$t.vts" --json "$o/ours_eval.json"
    fi
    if [ ! -s "$o/peer_eval.json" ]; then
      "$PY" ../shared/peer/peer.py "$D/off/$s.off" "$D/off/$t.off" --no-resample --method zoomout \
        --gt-vts "$D/corres/$s.vts" "$D/corres/$t.vts" --vts-n 20 --save-dir "$o/peer" \
        --out "$o/peer.json" > "$o/peer.log" 2>&1
      ./target/release/spatialmaps --quiet eval "$D/off/$s.off" "$D/off/$t.off" --map "$o/peer/map_zoomout.txt" \
        --gt-vts "$D/corres/$s.vts" "$D/corres/$t.vts" --json "$o/peer_eval.json"
    fi
    echo "$ds $s $t done"
  done
done
"${PY}" - "$out" <<'PYEOF'
import json, os, sys
out = sys.argv[1]
for ds in ("TOSCA_r", "FAUST_r"):
    d = os.path.join(out, ds)
    if not os.path.isdir(d):
        continue
    rows = []
    for p in sorted(os.listdir(d)):
        try:
            a = json.load(open(os.path.join(d, p, "ours_eval.json")))
            b = json.load(open(os.path.join(d, p, "peer_eval.json")))
        except FileNotFoundError:
            continue
        rows.append((p, a["mean"], b["mean"]))
    n = len(rows)
    if n == 0:
        continue
    ours = sum(r[1] for r in rows) / n
    peer = sum(r[2] for r in rows) / n
    better = sum(r[1] < r[2] - 5e-5 for r in rows)
    worse = sum(r[1] > r[2] + 5e-5 for r in rows)
    print(f"{ds}: {n} pairs, ours {ours:.5f}, pyFM {peer:.5f}; ours better on {better}, "
          f"worse on {worse}, equal (within 5e-5) on {n - better - worse}")
    for p, a, b in rows:
        if abs(a - b) > 5e-4:
            print(f"  {p}: ours {a:.4f}, pyFM {b:.4f}")
PYEOF
