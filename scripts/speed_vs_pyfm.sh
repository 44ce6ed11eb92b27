#!/usr/bin/env bash
# Same-run timing of the FM + ZoomOut step: `spatialmaps match --method zoomout` against the pyFM
# reference (`../shared/peer/peer.py --method zoomout`), alternating on the same pairs, one thread
# each. Run from the repository root after `cargo build --release -p spatialmaps-cli`.
#   scripts/speed_vs_pyfm.sh [PAIRS_PER_DATASET] [OUT_DIR]
set -euo pipefail
n=${1:-3}
out=${2:-results/speed_vs_pyfm}
PY=$(../shared/peer/setup.sh | tail -1)
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 RAYON_NUM_THREADS=1
for ds in TOSCA_r FAUST_r; do
  D=../shared/data/$ds
  head -"$n" "$D/test_pairs.txt" | while read -r s t; do
    o=$out/$ds/${s}__$t
    mkdir -p "$o"
    ./target/release/spatialmaps --quiet match "$D/off/$s.off" "$D/off/$t.off" --method zoomout --out "$o/ours"
    "$PY" ../shared/peer/peer.py "$D/off/$s.off" "$D/off/$t.off" --no-resample --method zoomout \
      --gt-vts "$D/corres/$s.vts" "$D/corres/$t.vts" --out "$o/peer.json" > "$o/peer.log" 2>&1
    "$PY" - "$o" <<'PYEOF'
import json, sys
o = sys.argv[1]
ours = json.load(open(o + "/ours/report.json"))["timings_s"]
peer = json.load(open(o + "/peer.json"))["timings_s"]
print(f"{o}: ours {ours['total_pipeline']:.2f} s, pyFM {peer['matching']:.2f} s, ratio {peer['matching'] / ours['total_pipeline']:.2f}")
PYEOF
  done
done
