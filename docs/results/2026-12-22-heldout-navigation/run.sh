#!/bin/bash
# The tuning and held-out navigation runs (docs/EVALUATION.md), from the repository root:
#   bash docs/results/2026-12-22-heldout-navigation/run.sh prepare|tune|held|collect   (OUT=runs/heldout-navigation by default)
# Every hro-eval call runs one policy on a stored episode list (episodes_spec.json, or the
# Gibson episode folder), so all policies of a set see the same episodes. 2 processes at a
# time fit a 2-core machine (about 1 h 40 min in all on a 2-core AMD EPYC, 2026-12-22).
set -e
S=${SHARED:-../shared/data}; DV=$S/houses/procthor-dev; OUT=${OUT:-runs/heldout-navigation}
BIN=.venv/bin
TUNE="--houses $S/houses/procthor-large $DV/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4"
DEV="--houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 4 --min-geodesic 4"
APACHE="--houses $S/houses/procthor-apache --episodes-per-house 6 --min-geodesic 4"
GIBSON="--gibson-maps $S/gibson/train_info.pbz2 --gibson-episodes $OUT/gibson_episodes"
# the tuned flags (the config defaults since this run), given explicitly
TUNED="--decision-rule prior --set policy.affinity_weight=0.2 --set frontiers.num_candidates=8"
src() { case $1 in dev) echo "$DEV";; apache) echo "$APACHE";; gibson) echo "$GIBSON";; esac; }
held() { # set run-name policy [flags...]
  local set=$1 name=$2 pol=$3; shift 3
  local out=$OUT/held/$set/$name; mkdir -p $out
  [ -f $OUT/$set/episodes_spec.json ] && cp -n $OUT/$set/episodes_spec.json $out/
  $BIN/hro-eval $(src $set) --policy $pol --quiet --workers 1 --out $out "$@"
}
case $1 in
prepare)
  $BIN/python scripts/tune_policy.py $DEV --out $OUT/dev --episodes-only
  $BIN/python scripts/tune_policy.py $APACHE --max-episodes 160 --out $OUT/apache --episodes-only
  $BIN/python -m nav_agent.sim.make_episodes gibson $S/gibson/train_info.pbz2 $OUT/gibson_episodes \
    --per-goal 2 --per-scene 7 --min-geodesic 4 --seed 0 ;;
tune)
  $BIN/python scripts/tune_policy.py $TUNE --max-episodes 60 --rules paper,prior,ratio \
    --weights 0.6,0.4,0.8,0.2 --candidates 4,8 --workers 1 --out $OUT/tune
  mkdir -p $OUT/tune/oracle_prior_a0.6_n4; cp -n $OUT/tune/episodes_spec.json $OUT/tune/oracle_prior_a0.6_n4/
  $BIN/hro-eval $TUNE --policy oracle-room --decision-rule prior --quiet --workers 1 \
    --out $OUT/tune/oracle_prior_a0.6_n4 ;;
held)
  for set in dev apache gibson; do held $set nearest nearest; done
  for set in dev apache gibson; do held $set hro hro $TUNED; held $set object object $TUNED; done
  for set in dev apache; do
    held $set oracle-room oracle-room $TUNED
    held $set oracle-room_a0.6_n4 oracle-room --decision-rule prior
    held $set oracle-objects oracle-objects $TUNED
  done
  held dev hro_noisy hro $TUNED --semantic noisy
  held dev nearest_noisy nearest --semantic noisy
  held gibson nearest_old_stop_rule nearest --set planner.stop_sight_over_low_obstacles=false ;;
collect)
  cmp() { local dir=$1; shift; $BIN/python -m nav_agent.eval.compare $dir "$@"; }
  cmp $OUT/held/dev hro object nearest oracle-room oracle-room_a0.6_n4 oracle-objects
  cmp $OUT/held/apache hro object nearest oracle-room oracle-room_a0.6_n4 oracle-objects
  cmp $OUT/held/gibson hro object nearest ;;
esac
