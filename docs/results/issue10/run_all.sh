#!/bin/bash
# Post-merge tuning + held-out report (issue 10). Streams run in the background, nice 5.
# Usage: run_all.sh prepare | tune | dev A|B|C | gibson
cd /work/wt/r10-policy && source /work/wt/env.sh
S=/work/shared/data
L=$S/houses/procthor-large
DV=$S/houses/procthor-dev
R=/tmp/r10p/final
NT=${NT:-16}   # tuning episodes
ND=${ND:-30}   # held-out ProcTHOR episodes
NG=${NG:-25}   # held-out Gibson episodes
TUNE_ARGS="--houses $L $DV/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4"
DEV_ARGS="--houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 1 --min-geodesic 4"
G_ARGS="--gibson-maps $S/gibson/train_info.pbz2 --gibson-episodes $R/gibson_eps"
ev() { # out policy [flags...]
  local out=$1 pol=$2; shift 2
  nice -n 5 hro-eval $ARGS --policy $pol --quiet --out $out "$@"
}
case $1 in
prepare)
  date -u
  nice -n 5 python scripts/tune_policy.py $TUNE_ARGS --max-episodes $NT --out $R/tune --episodes-only &
  nice -n 5 python scripts/tune_policy.py $DEV_ARGS --max-episodes $ND --out $R/dev --episodes-only &
  nice -n 5 python -m nav_agent.sim.make_episodes gibson $S/gibson/train_info.pbz2 $R/gibson_eps --per-goal 1 --per-scene 1 --min-geodesic 4 --seed 0 &
  wait; date -u ;;
tune)
  date -u
  nice -n 5 python scripts/tune_policy.py $TUNE_ARGS --weights 0.6 --candidates 4 --out $R/tune
  date -u ;;
dev)
  ARGS="$DEV_ARGS"
  date -u
  for job in ${@:2}; do
    pol=${job%%_*}; rule=${job#*_}
    mkdir -p $R/dev/$job; cp -n $R/dev/episodes_spec.json $R/dev/$job/
    if [ "$rule" = "$job" ]; then ev $R/dev/$job $pol; else ev $R/dev/$job $pol --decision-rule $rule; fi
    date -u
  done ;;
gibson)
  ARGS="$G_ARGS --max-episodes $NG"
  date -u
  for job in ${@:2}; do
    pol=${job%%_*}; rule=${job#*_}
    if [ "$rule" = "$job" ]; then ev $R/gibson/$job $pol; else ev $R/gibson/$job $pol --decision-rule $rule; fi
    date -u
  done ;;
esac
