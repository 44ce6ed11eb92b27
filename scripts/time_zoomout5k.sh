#!/bin/bash
# One-core time of `match --method zoomout` at 5k vertices, the search on (default) and off,
# interleaved (run from the repository root, ../shared beside it, after
# `cargo build --release -p spatialmaps-cli`). Prints per run: set, pair, mode, wall, eigen,
# search seconds, whether the search extended; then the mean wall per mode.
B=target/release/spatialmaps
T=$(mktemp -d)
OUT=${1:-$T/times.txt}
. "$(dirname "$0")/timing_pairs.sh"
timing_pairs > "$T/list"
while read -r set a b; do
  D=../shared/data/$set/off
  for mode in on off; do
    extra=""; [ $mode = off ] && extra="--init-search off"
    $B match "$D/$a.off" "$D/$b.off" --method zoomout --threads 1 --out "$T/r" --quiet $extra
    python3 -c "
import json;d=json.load(open('$T/r/report.json'));t=d['timings_s'];s=d.get('init_search') or {}
print('$set $a $b $mode', round(t['wall'],3), round(t['eigen'],3), round(t.get('init_search') or 0,3), s.get('extended', False))"
  done
done < "$T/list" | tee "$OUT"
python3 - "$OUT" <<'PY'
import sys
rows=[l.split() for l in open(sys.argv[1]) if len(l.split())==8]
for m in ['on','off']:
    w=[float(r[4]) for r in rows if r[3]==m]
    print(m, 'pairs', len(w), 'mean wall %.3f s' % (sum(w)/len(w)), 'max %.3f' % max(w))
ext=[r for r in rows if r[3]=='on' and r[7]=='True']
print('extended', len(ext), 'of', len([r for r in rows if r[3]=='on']))
PY
