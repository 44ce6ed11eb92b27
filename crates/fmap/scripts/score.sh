#!/usr/bin/env bash
# Scores the maps written by `examples/pairs.rs` with the peer's independent evaluator.
#   crates/fmap/scripts/score.sh DATASET_DIR OUT_DIR [METHODS]     (run from the repo root)
# Prints one line per pair and method: "pair method mean" (direct ground truth, 500 samples,
# seed 0), then the per-method average.
set -euo pipefail
D=$1; OUT=$2; METHODS=${3:-fm,fm_icp,idpc,cpd,zoomout}
PY=$(../shared/peer/setup.sh)
for pd in "$OUT"/*__*/; do
  p=$(basename "$pd"); s=${p%%__*}; t=${p##*__}
  for m in ${METHODS//,/ }; do
    f="$pd/map_$m.txt"; [ -f "$f" ] || continue
    r=$($PY ../shared/peer/evalmap.py "$D/off/$s.off" "$D/off/$t.off" "$f" \
        --vts "$D/corres/$s.vts" "$D/corres/$t.vts" --n 500 --seed 0 2>/dev/null | tail -1)
    echo "$p $m $r"
  done
done
