#!/bin/bash
R=/tmp/r10p/final
S=/work/shared/data
DV=$S/houses/procthor-dev
cd /work/wt/r10-policy && source /work/wt/env.sh
case $1 in
s9) date -u; $R/run_all.sh gibson hro_prior ;;
n1|n2) date -u
  pol=$2; rule=$3; o=$R/dev_noisy/${pol}${rule:+_$rule}; mkdir -p $o; cp -n $R/dev/episodes_spec.json $o/
  nice -n 5 hro-eval --houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 1 --min-geodesic 4 --semantic noisy --policy $pol ${rule:+--decision-rule $rule} --quiet --out $o ;;
esac
date -u; echo done $1
