#!/bin/bash
# ZoomOut ending at k = 150 and 200 instead of 100 (`match --config`). Prints the mean geodesic
# error (direct truth) per pair. Run from the repository root with ../shared beside it, after
# `cargo build --release -p spatialmaps-cli`.
B=target/release/spatialmaps
OUT=${OUT:-results/zoomout_kfinal}
mkdir -p $OUT
echo '{"n_eigen": 210, "zoomout_k_final": 200}' > $OUT/k200.json
echo '{"n_eigen": 160, "zoomout_k_final": 150}' > $OUT/k150.json
for p in "TOSCA_r cat0 cat2" "TOSCA_r centaur0 centaur2" "FAUST_r tr_reg_004 tr_reg_009" "FAUST_r tr_reg_012 tr_reg_015" "FAUST_r tr_reg_000 tr_reg_001"; do
  set -- $p; D=../shared/data/$1
  O=$OUT/$2_$3; mkdir -p $O
  ev(){ $B eval $D/off/$2.off $D/off/$3.off --map $1 --gt-vts $D/corres/$2.vts $D/corres/$3.vts --json - --quiet | python3 -c "import json,sys; print(round(json.load(sys.stdin)['mean'],5))"; }
  line="$2-$3"
  for k in 150 200; do
    $B match $D/off/$2.off $D/off/$3.off --method zoomout --config $OUT/k$k.json --out $O/k$k --quiet
    line="$line k$k $(ev $O/k$k/map.txt $2 $3)"
  done
  echo $line
done
