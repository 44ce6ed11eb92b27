#!/usr/bin/env bash
# After scripts/zoomout_vs_pyfm_all.sh: reruns the pyFM reference on every test pair with its
# functional-map solve converged tightly (scripts/pyfm_tight.py) and counts, per pair, the
# source vertices whose ZoomOut match differs from ours — against the tight run and against
# the default run. One thread. Run from the repository root.
#   scripts/zoomout_vs_pyfm_tight.sh [ALL_DIR] [OUT_DIR]
set -euo pipefail
all=${1:-results/zoomout_vs_pyfm_all}
out=${2:-results/zoomout_vs_pyfm_tight}
PY=$(../shared/peer/setup.sh | tail -1)
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
mkdir -p "$out"
: > "$out/differences.txt"
for ds in TOSCA_r FAUST_r; do
  D=../shared/data/$ds
  while read -r s t; do
    o=$out/$ds/${s}__$t
    r=$all/$ds/${s}__$t
    mkdir -p "$o"
    if [ ! -s "$o/peer/map_zoomout.txt" ]; then
      "$PY" scripts/pyfm_tight.py "$D/off/$s.off" "$D/off/$t.off" --no-resample --method zoomout \
        --gt-vts "$D/corres/$s.vts" "$D/corres/$t.vts" --vts-n 20 --save-dir "$o/peer" \
        --out "$o/peer.json" > "$o/log" 2>&1
    fi
    tight=$(paste "$r/ours/map.txt" "$o/peer/map_zoomout.txt" | awk '$1 != $2' | wc -l)
    default=$(paste "$r/ours/map.txt" "$r/peer/map_zoomout.txt" | awk '$1 != $2' | wc -l)
    echo "$ds $s $t $tight $default" | tee -a "$out/differences.txt"
  done < "$D/test_pairs.txt"
done
awk '{n++; t+=$4; d+=$5; if ($4 == 0) z++} END {printf "%d pairs: identical to tight pyFM on %d; differing vertices: %d vs tight, %d vs default pyFM\n", n, z, t, d}' "$out/differences.txt"
