#!/bin/bash
# One-core A/B of two `spatialmaps` binaries (e.g. a copy of the binary built before a change
# and the one after): default `match --method zoomout` at 5k vertices on the timing sample
# (scripts/timing_pairs.sh), interleaved pair by pair; checks that both write the same map.
# Usage (from the repository root, ../shared beside it): scripts/time_ab.sh BIN_A BIN_B [OUT]
# Prints per run: set, pair, A|B, wall, search seconds, extended, lifted (or FAIL); per pair
# "same" or "DIFF" (or "SKIP" when a run failed); then per binary the mean wall and search time,
# the median ratio B/A and the count of identical maps.
if [ $# -lt 2 ]; then
  echo "usage: $0 BIN_A BIN_B [OUT]" >&2
  exit 2
fi
A=$1
B=$2
T=$(mktemp -d)
OUT=${3:-$T/times.txt}
. "$(dirname "$0")/timing_pairs.sh"
timing_pairs > "$T/list"
while read -r set a b; do
  D=../shared/data/$set/off
  ok=1
  for mode in A B; do
    bin=$A; [ $mode = B ] && bin=$B
    rm -rf "${T:?}/$mode"
    if ! "$bin" match "$D/$a.off" "$D/$b.off" --method zoomout --threads 1 --out "$T/$mode" --quiet < /dev/null; then
      echo "FAIL $set $a $b $mode"
      ok=0
      continue
    fi
    python3 -c "
import json;d=json.load(open('$T/$mode/report.json'));t=d['timings_s'];s=d.get('init_search') or {}
print('$set $a $b $mode', round(t['wall'],3), round(t.get('init_search') or 0,3), s.get('extended', False), s.get('lifted', False))"
  done
  if [ $ok = 0 ]; then echo "SKIP $set $a $b";
  elif cmp -s "$T/A/map.txt" "$T/B/map.txt"; then echo "same $set $a $b";
  else echo "DIFF $set $a $b"; fi
done < "$T/list" | tee "$OUT"
python3 - "$OUT" <<'PY'
import sys, statistics
rows = [l.split() for l in open(sys.argv[1]) if len(l.split()) == 8]
for m in 'AB':
    w = [float(r[4]) for r in rows if r[3] == m]
    s = [float(r[5]) for r in rows if r[3] == m]
    if w:
        print(m, 'runs', len(w), 'mean wall %.3f s' % statistics.mean(w), 'mean search %.3f s' % statistics.mean(s))
wall = {m: {(r[0], r[1], r[2]): float(r[4]) for r in rows if r[3] == m} for m in 'AB'}
both = [k for k in wall['A'] if k in wall['B']]
if both:
    print('median ratio B/A %.3f' % statistics.median(wall['B'][k] / wall['A'][k] for k in both))
lines = [l.split()[0] for l in open(sys.argv[1]) if l.split()]
print('maps identical on', lines.count('same'), 'of', len(lines) - lines.count('FAIL') - sum(len(r) == 8 for r in rows), 'pairs;', lines.count('FAIL'), 'failed runs')
PY
