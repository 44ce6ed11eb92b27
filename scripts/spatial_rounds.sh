#!/bin/bash
# Outer rounds of the spatial map by hand: round 1 is the default `match` (spatial map from
# ZoomOut), round r+1 starts from round r's vertex map (`--init-map`). Prints the mean geodesic
# error (direct truth) of ZoomOut and of each round's sub-vertex map. Run from the repository
# root with ../shared beside it, after `cargo build --release -p spatialmaps-cli`.
B=target/release/spatialmaps
OUT=${OUT:-results/spatial_rounds}
for p in "TOSCA_r cat0 cat2" "TOSCA_r centaur0 centaur2" "FAUST_r tr_reg_004 tr_reg_009" "FAUST_r tr_reg_012 tr_reg_015"; do
  set -- $p; D=../shared/data/$1
  O=$OUT/$2_$3; mkdir -p $O
  ev(){ $B eval $D/off/$2.off $D/off/$3.off --map $1 --gt-vts $D/corres/$2.vts $D/corres/$3.vts --json - --quiet | python3 -c "import json,sys; print(round(json.load(sys.stdin)['mean'],5))"; }
  $B match $D/off/$2.off $D/off/$3.off --method zoomout --out $O/zo --quiet
  $B match $D/off/$2.off $D/off/$3.off --out $O/r1 --quiet
  line="$2-$3 zo $(ev $O/zo/map.txt $2 $3) r1 $(ev $O/r1/map.bary $2 $3)"
  prev=$O/r1/map.txt
  for r in 2 3 4; do
    $B match $D/off/$2.off $D/off/$3.off --init-map $prev --out $O/r$r --quiet
    line="$line r$r $(ev $O/r$r/map.bary $2 $3)"; prev=$O/r$r/map.txt
  done
  echo $line
done
