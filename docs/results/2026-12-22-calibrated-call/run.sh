#!/bin/bash
# The calibrated same-room / new-room call of hro-rooms, from the repository root:
#   bash docs/results/2026-12-22-calibrated-call/run.sh calibrate|features|check|tune|held SET|timing|kept|collect|record
# (OUT=runs/calibrated by default). Episode lists: the held-out record's (tune/, dev/, apache/
# episodes_spec.json, gibson/episodes), as for every policy compared here. nice -n 10.
set -e
S=${SHARED:-../shared/data}; DV=$S/houses/procthor-dev; OUT=${OUT:-runs/calibrated}
REC=docs/results/2026-12-22-heldout-navigation; HERE=docs/results/2026-12-22-calibrated-call
src() { case $1 in
  tune) echo "--houses $S/houses/procthor-large $DV/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4";;
  dev) echo "--houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 4 --min-geodesic 4";;
  apache) echo "--houses $S/houses/procthor-apache --episodes-per-house 6 --min-geodesic 4";;
  gibson) echo "--gibson-maps $S/gibson/train_info.pbz2 --gibson-episodes $REC/gibson/episodes";;
esac; }
run() { # set run-name policy call [flags...]
  local set=$1 name=$2 pol=$3 call=$4; shift 4
  local out=$OUT/$set/$name; mkdir -p $out
  [ -f $REC/$set/episodes_spec.json ] && cp -n $REC/$set/episodes_spec.json $out/
  nice -n 10 .venv/bin/hro-eval $(src $set) --policy $pol --quiet --workers 1 --out $out \
    --set policy.beyond_spread_threshold=0.1 --set policy.beyond_call=$call "$@"
}
case $1 in
calibrate) # P(new room | call) on the tuning houses' frontiers (frontier_rooms.P_NEW_IF_*)
  .venv/bin/python bench/eval_frontier_rooms.py --tuning-episodes 58 --episodes 20 --check-calibration \
    --out $HERE/frontier_calls ;;
check) # the incumbent (width) on the first 20 tuning episodes: as the rooms-policy record's?
  run tune hro-rooms_width_first20 hro-rooms width --max-episodes 20 ;;
tune) run tune hro-rooms-calibrated hro-rooms calibrated ;;
held) run $2 hro-rooms-calibrated hro-rooms calibrated ;;
timing) # wall time, one after the other on the first 20 dev episodes
  run dev timing_nearest nearest width --max-episodes 20
  run dev timing_hro-rooms-calibrated hro-rooms calibrated --max-episodes 20 ;;
kept) # how often each call keeps the nearest ordering (reruns the held-out episodes)
  for set in dev apache; do for call in calibrated width; do
    nice -n 10 .venv/bin/python $HERE/count_kept_nearest.py $set $call
  done; done ;;
features) .venv/bin/python $HERE/call_features.py ;;  # a learned call from the geometry?
collect) .venv/bin/python $HERE/analyse.py $OUT ;;
record)
  for run in $OUT/*/hro-rooms-calibrated $OUT/tune/hro-rooms_width_first20 $OUT/dev/timing_*; do
    dest=$HERE/runs/$(basename $(dirname $run))/$(basename $run); mkdir -p $dest
    cp $run/episodes.jsonl $run/run.json $dest/; cp $run/summary.* $dest/ 2>/dev/null || true
  done ;;
esac
