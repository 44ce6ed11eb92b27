#!/usr/bin/env bash
# Scores the maps written by `examples/pairs.rs` with the peer's exact-geodesic evaluator.
#   crates/fmap/scripts/score.sh DATASET_DIR OUT_DIR [METHODS]     (run from the repo root)
# One peer.py call per pair (`--method none --eval-map NAME=FILE ...`: the same gdist errors and
# the same 500-sample subset, seed 0, as evalmap.py --n 500 --seed 0, with the propagations
# shared between the maps). Prints "pair method direct_mean coverage" lines and writes
# OUT_DIR/<pair>/score.json.
set -euo pipefail
D=$1; OUT=$2; METHODS=${3:-fm,fm_icp,idpc,cpd,zoomout}
PY=$(../shared/peer/setup.sh)
for pd in "$OUT"/*__*/; do
  p=$(basename "$pd"); s=${p%%__*}; t=${p##*__}
  args=()
  for m in ${METHODS//,/ }; do
    [ -f "$pd/map_$m.txt" ] && args+=(--eval-map "$m=$pd/map_$m.txt")
  done
  OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $PY ../shared/peer/peer.py "$D/off/$s.off" "$D/off/$t.off" \
    --no-resample --method none --gt-vts "$D/corres/$s.vts" "$D/corres/$t.vts" \
    --out "$pd/score.json" "${args[@]}" >/dev/null
  $PY -c "
import json,sys
r=json.load(open('$pd/score.json'))['vts_eval']['results']
for m,v in r.items(): print('$p', m, '%.4f' % v['direct']['mean'], '%.3f' % v['coverage'])"
done
