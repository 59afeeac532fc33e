#!/bin/bash
# Rooms on a partly explored map, from the repository root:
#   bash docs/results/2026-12-22-partial-map-rooms/run.sh sweep|segmentation|calibrate|tune NAME POLICY [--set ...]|held SET|stages SET|timing|collect|record
# (OUT=runs/partial-map-rooms by default). Episode lists: the held-out record's (tune/, dev/,
# apache/ episodes_spec.json, gibson/episodes). nice -n 10.
set -e
S=${SHARED:-../shared/data}; DV=$S/houses/procthor-dev; OUT=${OUT:-runs/partial-map-rooms}
REC=docs/results/2026-12-22-heldout-navigation; HERE=docs/results/2026-12-22-partial-map-rooms
src() { case $1 in
  tune) echo "--houses $S/houses/procthor-large $DV/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4";;
  dev) echo "--houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 4 --min-geodesic 4";;
  apache) echo "--houses $S/houses/procthor-apache --episodes-per-house 6 --min-geodesic 4";;
  gibson) echo "--gibson-maps $S/gibson/train_info.pbz2 --gibson-episodes $REC/gibson/episodes";;
esac; }
run() { # set run-name policy [flags...]
  local set=$1 name=$2 pol=$3; shift 3
  local out=$OUT/$set/$name; mkdir -p $out
  [ -f $REC/$set/episodes_spec.json ] && cp -n $REC/$set/episodes_spec.json $out/
  nice -n 10 .venv/bin/hro-eval $(src $set) --policy $pol --quiet --workers 1 --out $out \
    --set policy.beyond_spread_threshold=0.1 "$@"
}
case $1 in
sweep) .venv/bin/python $HERE/sweep_margin.py 30 ;;  # chooses rooms.unknown_margin_m
segmentation) # the room segmentation record's measurement with the partial-map segmentation
  .venv/bin/python bench/eval_room_segmentation.py --out $HERE/segmentation --episodes 8 --no-sweep ;;
calibrate) # P(new room | call) on the tuning houses' frontiers, with these regions
  .venv/bin/python bench/eval_frontier_rooms.py --tuning-episodes 58 --episodes 20 --check-calibration \
    --out $HERE/frontier_calls ;;
tune) set=tune; name=$2; pol=$3; shift 3; run tune $name $pol "$@" ;;
held) run $2 hro-rooms hro-rooms ;;
stages) # the stage oracles that read the agent's regions, on SET (tune, dev, apache)
  run $2 oracle-region-rooms oracle-region-rooms; run $2 oracle-openings oracle-openings ;;
timing) # wall time, one after the other on the first 20 dev episodes, nothing else running
  rm -rf $OUT/dev/timing_*
  run dev timing_nearest nearest --max-episodes 20
  run dev timing_hro-rooms_margin0 hro-rooms --max-episodes 20 --set rooms.unknown_margin_m=0
  run dev timing_hro-rooms hro-rooms --max-episodes 20 ;;
collect) .venv/bin/python $HERE/analyse.py $OUT ;;
record)
  for run in $OUT/*/*; do
    dest=$HERE/runs/$(basename $(dirname $run))/$(basename $run); mkdir -p $dest
    cp $run/episodes.jsonl $run/run.json $dest/; cp $run/summary.* $dest/ 2>/dev/null || true
  done ;;
esac
