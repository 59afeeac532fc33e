#!/bin/bash
R=/tmp/r10p/final
S=/work/shared/data
cd /work/wt/r10-policy && source /work/wt/env.sh
T="python scripts/tune_policy.py --houses $S/houses/procthor-large $S/houses/procthor-dev/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4 --weights 0.6 --candidates 4 --out $R/tune --no-report"
case $1 in
s1) date -u; nice -n 5 $T --rules paper; $R/run_all.sh dev oracle-room_paper ;;
s2) date -u; nice -n 5 $T --rules prior --no-nearest; $R/run_all.sh dev hro_prior hro_paper ;;
s3) date -u; nice -n 5 $T --rules ratio --no-nearest; $R/run_all.sh dev hro_ratio oracle-room_ratio ;;
s4) date -u; nice -n 5 python -m nav_agent.sim.make_episodes gibson $S/gibson/train_info.pbz2 $R/gibson_eps --per-goal 1 --per-scene 1 --min-geodesic 4 --seed 0; $R/run_all.sh dev object; $R/run_all.sh gibson nearest object ;;
esac
date -u; echo done $1
