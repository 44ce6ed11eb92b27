#!/bin/bash
# Same-run timing (run from the repository root, ../shared beside it, after
# `cargo build --release -p spatialmaps-cli`): match --method zoomout with and without the initialization search, interleaved
B=target/release/spatialmaps
T=$(mktemp -d)
for rep in 1 2 3; do
for p in "TOSCA_r cat0 cat2" "FAUST_r tr_reg_000 tr_reg_001" "FAUST_r tr_reg_010 tr_reg_011"; do
  set -- $p; D=../shared/data/$1/off
  for mode in on off; do
    extra=""; [ $mode = off ] && extra="--init-search off"
    $B match $D/$2.off $D/$3.off --method zoomout --threads 1 --out $T/ts_$mode --quiet $extra
    python3 -c "import json;d=json.load(open('$T/ts_$mode/report.json'));t=d['timings_s'];print('$1 $2 $3 $mode',round(t['wall'],3),round(t['eigen'],3),t.get('init_search'))"
  done
done; done
