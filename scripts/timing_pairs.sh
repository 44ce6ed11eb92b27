# The 18 pairs of the one-core timing sample (sourced by scripts/time_*.sh): the first 8 test
# pairs of TOSCA_r and FAUST_r and two FAUST_r pairs whose search extends. Prints
# "SET SOURCE TARGET" per line; run from the repository root, ../shared beside it.
timing_pairs() {
  local set
  for set in TOSCA_r FAUST_r; do
    head -n 8 "../shared/data/$set/test_pairs.txt" | while read -r a b; do echo "$set $a $b"; done
  done
  echo "FAUST_r tr_reg_007 tr_reg_008"
  echo "FAUST_r tr_reg_016 tr_reg_020"
}
