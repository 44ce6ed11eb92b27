#!/bin/bash
# Alternated A/B timing of two `spatialmaps` binaries (e.g. a copy of the binary built before
# a change and the one after) on the default `match` (the spatial map): the 52k TOSCA pair
# david0 → david10 with two threads, then TOSCA_r cat0 → cat2 and FAUST_r tr_reg_000 → 001
# with one; checks that both write the same three map files.
# Usage (from the repository root, ../shared beside it):
#   scripts/time_ab_default.sh BIN_A BIN_B [RUNS_52K] [RUNS_5K] [OUT]
# (OUT keeps the per-run lines; the runs' output folders are removed at the end)
# Prints per run: pair, A|B, wall, eigen, search, ZoomOut, spatial stage, FISTA, extract (s),
# peak resident (GiB); per pair "same" or "DIFF"; then per pair and binary the means.
if [ $# -lt 2 ]; then
  echo "usage: $0 BIN_A BIN_B [RUNS_52K] [RUNS_5K] [OUT]" >&2
  exit 2
fi
A=$1
B=$2
R52=${3:-2}
R5=${4:-3}
T=$(mktemp -d)
trap 'rm -rf "$T"' EXIT
OUT=${5:-$T/times.txt}
D=../shared/data
run() { # name src tgt threads mode
  local bin=$A
  [ "$5" = B ] && bin=$B
  rm -rf "${T:?}/$1_$5"
  "$bin" --quiet match "$2" "$3" --threads "$4" --out "$T/$1_$5" < /dev/null || { echo "FAIL $1 $5"; return 1; }
  python3 -c "
import json;d=json.load(open('$T/$1_$5/report.json'));t=d['timings_s'];s=d['spatial_map']['timings']
print('$1 $5', *[round(x or 0,3) for x in (t['wall'],t['eigen'],t.get('init_search'),t['refine'],s['total'],s['optimize'],s['extract'],(d.get('peak_resident_bytes') or 0)/2**30)])"
}
same() {
  for f in map.txt map.bary map_one_to_one.txt; do
    [ -e "$T/$1_A/$f" ] && [ -e "$T/$1_B/$f" ] || { echo "SKIP $1 (a run failed)"; return; }
    cmp -s "$T/$1_A/$f" "$T/$1_B/$f" || { echo "DIFF $1 $f"; return; }
  done
  echo "same $1"
}
{
  for _ in $(seq "$R52"); do
    for m in A B; do run david0-david10 $D/TOSCA/david/david0.off $D/TOSCA/david/david10.off 2 $m; done
    same david0-david10
  done
  for _ in $(seq "$R5"); do
    for m in A B; do
      run cat0-cat2 $D/TOSCA_r/off/cat0.off $D/TOSCA_r/off/cat2.off 1 $m
      run tr_reg_000-001 $D/FAUST_r/off/tr_reg_000.off $D/FAUST_r/off/tr_reg_001.off 1 $m
    done
    same cat0-cat2
    same tr_reg_000-001
  done
} | tee "$OUT"
python3 - "$OUT" <<'PY'
import sys, statistics
rows = {}
for l in open(sys.argv[1]):
    w = l.split()
    if len(w) == 10:
        rows.setdefault((w[0], w[1]), []).append([float(x) for x in w[2:]])
print("pair mode runs: wall eigen search zoomout spatial fista extract peak_GiB (means)")
for (p, m), v in sorted(rows.items()):
    print(p, m, len(v), *[round(statistics.mean(c), 2) for c in zip(*v)])
PY
