#!/bin/bash
R=/tmp/r10p/final
S=/work/shared/data
A=$S/houses/procthor-apache
cd /work/wt/r10-policy && source /work/wt/env.sh
date -u
nice -n 5 python scripts/tune_policy.py --houses $A --episodes-per-house 1 --min-geodesic 4 --out $R/apache --episodes-only
for job in "nearest" "object" "hro prior" "oracle-room prior"; do
  set -- $job; o=$R/apache/$1${2:+_$2}; mkdir -p $o; cp -n $R/apache/episodes_spec.json $o/
  (nice -n 5 hro-eval --houses $A --episodes-per-house 1 --min-geodesic 4 --policy $1 ${2:+--decision-rule $2} --quiet --out $o; date -u; echo done $o) &
done
wait; date -u
