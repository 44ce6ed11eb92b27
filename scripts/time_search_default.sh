#!/bin/bash
# One-core time of `match --method zoomout` at 5k vertices: the search off, the search with
# the options of a JSON file given as $1 (e.g. the previous default), and the current default,
# interleaved pair by pair (run from the repository root, ../shared beside it, after
# `cargo build --release -p spatialmaps-cli`). Same pairs as scripts/time_zoomout5k.sh. Prints
# per run: set, pair, mode, wall, search seconds, extended, lifted; then per mode the mean wall.
B=target/release/spatialmaps
CFG=$1
T=$(mktemp -d)
OUT=${2:-$T/times.txt}
. "$(dirname "$0")/timing_pairs.sh"
timing_pairs > "$T/list"
while read -r set a b; do
  D=../shared/data/$set/off
  for mode in off given default; do
    extra=""
    [ $mode = off ] && extra="--init-search off"
    [ $mode = given ] && extra="--config $CFG"
    $B match "$D/$a.off" "$D/$b.off" --method zoomout --threads 1 --out "$T/r" --quiet $extra
    python3 -c "
import json;d=json.load(open('$T/r/report.json'));t=d['timings_s'];s=d.get('init_search') or {}
print('$set $a $b $mode', round(t['wall'],3), round(t.get('init_search') or 0,3), s.get('extended', False), s.get('lifted', False))"
  done
done < "$T/list" | tee "$OUT"
python3 - "$OUT" <<'PY'
import sys
rows=[l.split() for l in open(sys.argv[1]) if len(l.split())==8]
base={}
for r in rows:
    if r[3]=='off': base[(r[1],r[2])]=float(r[4])
for m in ['off','given','default']:
    w=[float(r[4]) for r in rows if r[3]==m]
    rat=sorted(float(r[4])/base[(r[1],r[2])] for r in rows if r[3]==m)
    print(m, 'runs', len(w), 'mean wall %.3f s' % (sum(w)/len(w)), 'max %.3f' % max(w), 'median ratio to off %.3f' % rat[len(rat)//2])
PY
