#!/bin/bash
# The stage oracles of hro-rooms on the held-out protocol, from the repository root:
#   bash docs/results/2026-12-22-stage-oracles/run.sh check|lane-dev|lane-apache|collect|record
# (OUT=runs/stage-oracles by default). Same episode lists as the rooms-policy record
# (docs/results/2026-12-22-heldout-navigation episodes_spec.json), one process per lane, nice 10.
set -e
R=docs/results/2026-12-22-rooms-policy; OUT=${OUT:-runs/stage-oracles}; export OUT
held() { bash $R/run.sh held "$@"; }
STAGES="oracle-region-rooms oracle-openings oracle-map-rooms oracle-segmentation"
case $1 in
check) # hro-rooms, oracle-beyond, oracle-openings on the first 10 dev episodes with today's
  # code: the same per-episode results as the runs compared (analyse.py, reruns)?
  S=${SHARED:-../shared/data}; DV=$S/houses/procthor-dev
  for p in ${CHECK_POLICIES:-hro-rooms oracle-beyond oracle-openings}; do
    mkdir -p $OUT/dev/${p}_first10
    cp -n docs/results/2026-12-22-heldout-navigation/dev/episodes_spec.json $OUT/dev/${p}_first10/
    nice -n 10 .venv/bin/hro-eval --houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 4 \
      --min-geodesic 4 --policy $p --quiet --workers 1 --max-episodes 10 --out $OUT/dev/${p}_first10 \
      --set policy.beyond_call=width  # the call of these runs (the default is "calibrated" since)
  done ;;
lane-dev) for p in $STAGES; do held dev $p; done ;;
lane-apache) for p in $STAGES; do held apache $p; done ;;
collect) .venv/bin/python docs/results/2026-12-22-stage-oracles/analyse.py $OUT ;;
record) # the new runs' files into the record
  D=docs/results/2026-12-22-stage-oracles/runs
  for run in $OUT/*/oracle-region-rooms $OUT/*/oracle-openings $OUT/*/oracle-map-rooms $OUT/*/oracle-segmentation $OUT/dev/*_first10; do
    dest=$D/$(basename $(dirname $run))/$(basename $run); mkdir -p $dest
    cp $run/episodes.jsonl $run/run.json $dest/; cp $run/summary.* $dest/ 2>/dev/null || true
  done ;;
esac
