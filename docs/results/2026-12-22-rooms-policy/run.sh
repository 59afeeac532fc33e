#!/bin/bash
# The room-beyond policies on the held-out protocol (docs/EVALUATION.md), from the repository root:
#   bash docs/results/2026-12-22-rooms-policy/run.sh check|tune|held SET POLICY|gibson|timing|collect|record
# (OUT=runs/rooms-policy by default). The episode lists are those of the held-out record
# (docs/results/2026-12-22-heldout-navigation: tune/, dev/, apache/ episodes_spec.json and the
# gibson/episodes folder), so every policy sees the same episodes. At most two processes at a
# time on a 2-core machine, each nice -n 10.
set -e
S=${SHARED:-../shared/data}; DV=$S/houses/procthor-dev; OUT=${OUT:-runs/rooms-policy}
REC=docs/results/2026-12-22-heldout-navigation; BIN=.venv/bin
TUNE="--houses $S/houses/procthor-large $DV/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4"
DEV="--houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 4 --min-geodesic 4"
APACHE="--houses $S/houses/procthor-apache --episodes-per-house 6 --min-geodesic 4"
GIBSON="--gibson-maps $S/gibson/train_info.pbz2 --gibson-episodes $REC/gibson/episodes"
THRESHOLDS=${THRESHOLDS:-"0.02 0.05 0.1"}
CHOSEN=${CHOSEN:-}  # the spread threshold the tuning chose (empty: the config default)
src() { case $1 in tune) echo "$TUNE";; dev) echo "$DEV";; apache) echo "$APACHE";; gibson) echo "$GIBSON";; esac; }
run() { # set run-name policy [flags...]: one policy on the record's episode list of the set
  local set=$1 name=$2 pol=$3; shift 3
  local out=$OUT/$set/$name; mkdir -p $out
  [ -f $REC/$set/episodes_spec.json ] && cp -n $REC/$set/episodes_spec.json $out/
  # policy.beyond_call=width: the call these runs used (the default became "calibrated" later,
  # docs/results/2026-12-22-calibrated-call); the flag changes nothing for the other policies
  nice -n 10 $BIN/hro-eval $(src $set) --policy $pol --quiet --workers 1 --out $out \
    --set policy.beyond_call=width "$@"
}
chosen() { [ -n "$CHOSEN" ] && echo "--set policy.beyond_spread_threshold=$CHOSEN"; }
case $1 in
check) # nearest on the first 20 episodes of each held-out set, against the record's records
  for set in dev apache gibson; do run $set nearest_first20 nearest --max-episodes 20; done
  $BIN/python docs/results/2026-12-22-rooms-policy/same_records.py $OUT $REC ;;
tune) # the spread threshold of hro-rooms, by mean SPL on the 60 tuning episodes
  for t in $THRESHOLDS; do
    run tune hro-rooms_t$t hro-rooms --set policy.beyond_spread_threshold=$t
  done ;;
held) # one run: held SET POLICY (hro-rooms and oracle-beyond with the chosen threshold)
  run $2 $3 $3 $(chosen) ;;
gibson)
  run gibson hro-rooms hro-rooms $(chosen) ;;
timing) # wall time: nearest, then hro-rooms, on the first 20 dev episodes, one after the other
  run dev timing_nearest nearest --max-episodes 20
  run dev timing_hro-rooms hro-rooms --max-episodes 20 $(chosen) ;;
collect) # the record's nearest / oracle runs beside the new ones, then the paired tables
  for set in dev apache gibson; do
    for p in nearest oracle-room oracle-objects; do
      [ -d $REC/$set/runs/$p ] && [ ! -e $OUT/$set/$p ] && cp -r $REC/$set/runs/$p $OUT/$set/$p
    done
  done
  [ ! -e $OUT/tune/nearest ] && mkdir -p $OUT/tune && cp -r $REC/tune/runs/nearest $OUT/tune/nearest
  $BIN/python docs/results/2026-12-22-rooms-policy/analyse.py $OUT docs/results/2026-12-22-rooms-policy
  $BIN/python -m nav_agent.eval.compare $OUT/dev hro-rooms oracle-beyond hro nearest oracle-room oracle-objects
  $BIN/python -m nav_agent.eval.compare $OUT/apache hro-rooms oracle-beyond hro nearest oracle-room oracle-objects
  [ -d $OUT/gibson/hro-rooms ] && $BIN/python -m nav_agent.eval.compare $OUT/gibson hro-rooms nearest ;;
record) # the new runs' files into the record (the reused runs stay in the held-out record)
  D=docs/results/2026-12-22-rooms-policy/runs
  for run in $OUT/tune/hro-rooms_t* $OUT/*/hro-rooms $OUT/*/oracle-beyond $OUT/*/hro $OUT/*/nearest_first20 $OUT/dev/timing_*; do
    [ -f $run/episodes.jsonl ] || continue
    dest=$D/$(basename $(dirname $run))/$(basename $run); mkdir -p $dest
    cp $run/episodes.jsonl $run/run.json $dest/; cp $run/summary.* $dest/ 2>/dev/null || true
  done
  cp $OUT/nearest_check.json docs/results/2026-12-22-rooms-policy/ ;;
esac
