#!/bin/bash
# candidate-set measurement on the tuning set (n = 4 vs 8): hro prior n=8, oracle-room n=4 and n=8
R=/tmp/r10p/final
S=/work/shared/data
cd /work/wt/r10-policy && source /work/wt/env.sh
H="--houses $S/houses/procthor-large $S/houses/procthor-dev/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4"
case $1 in
s5) date -u; nice -n 5 python scripts/tune_policy.py $H --weights 0.6 --candidates 8 --rules prior --no-nearest --no-report --out $R/tune ;;
s6) date -u
  for n in 4 8; do
    o=$R/tune/oracle-room_prior_a0.6_n$n; mkdir -p $o; cp -n $R/tune/episodes_spec.json $o/
    nice -n 5 hro-eval $H --policy oracle-room --decision-rule prior --set policy.affinity_weight=0.6 --set frontiers.num_candidates=$n --quiet --out $o
    date -u
  done ;;
esac
date -u; echo done $1
