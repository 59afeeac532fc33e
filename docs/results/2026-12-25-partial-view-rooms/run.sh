#!/bin/bash
# Room classification of partial views, from the repository root:
#   bash docs/results/2026-12-25-partial-view-rooms/run.sh fit|nav SET|tune-a A|timing|collect
# fit: the whole-room and partial-view fits (writes fits.md / fits.json, ships the partial fit);
# nav SET (tune, dev, apache, gibson): hro-rooms with policy.region_views=partial-while-open
# on the held-out record's episode lists (OUT=runs/partial-view-rooms by default), nice -n 10;
# tune-a A: the same on the tuning list with policy.affinity_weight=A (the addendum);
# collect: table.md / results.json / paired.png against the partial-map record's runs.
set -e
S=${SHARED:-../shared/data}; DV=$S/houses/procthor-dev; OUT=${OUT:-runs/partial-view-rooms}
REC=docs/results/2026-12-22-heldout-navigation; HERE=docs/results/2026-12-25-partial-view-rooms
src() { case $1 in
  tune) echo "--houses $S/houses/procthor-large $DV/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4";;
  dev) echo "--houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 4 --min-geodesic 4";;
  apache) echo "--houses $S/houses/procthor-apache --episodes-per-house 6 --min-geodesic 4";;
  gibson) echo "--gibson-maps $S/gibson/train_info.pbz2 --gibson-episodes $REC/gibson/episodes";;
esac; }
case $1 in
fit) .venv/bin/python bench/fit_partial_views.py --write ;;
nav)
  out=$OUT/$2/hro-rooms-partial; mkdir -p $out
  [ -f $REC/$2/episodes_spec.json ] && cp -n $REC/$2/episodes_spec.json $out/
  nice -n 10 .venv/bin/hro-eval $(src $2) --policy hro-rooms --quiet --workers 1 --out $out \
    --set policy.beyond_spread_threshold=0.1 --set policy.region_views=partial-while-open
  mkdir -p $HERE/runs/$2/hro-rooms-partial
  cp $out/episodes.jsonl $out/run.json $HERE/runs/$2/hro-rooms-partial/ ;;
tune-a)
  out=$OUT/tune/hro-rooms-partial_a$2; mkdir -p $out; cp -n $REC/tune/episodes_spec.json $out/
  nice -n 10 .venv/bin/hro-eval $(src tune) --policy hro-rooms --quiet --workers 1 --out $out \
    --set policy.affinity_weight=$2
  mkdir -p $HERE/runs/tune/hro-rooms-partial_a$2
  cp $out/episodes.jsonl $out/run.json $HERE/runs/tune/hro-rooms-partial_a$2/ ;;
timing) # wall time, one after the other on the first 20 dev episodes, nothing else running
  for v in nearest:nearest:whole hro-rooms-whole:hro-rooms:whole hro-rooms-partial:hro-rooms:partial-while-open; do
    IFS=: read name pol view <<< "$v"; out=$OUT/dev/timing_$name; rm -rf $out; mkdir -p $out
    cp $REC/dev/episodes_spec.json $out/
    nice -n 10 .venv/bin/hro-eval $(src dev) --policy $pol --quiet --workers 1 --out $out \
      --max-episodes 20 --set policy.region_views=$view
    mkdir -p $HERE/runs/dev/timing_$name; cp $out/episodes.jsonl $out/run.json $HERE/runs/dev/timing_$name/
  done ;;
collect) .venv/bin/python $HERE/analyse.py ;;
esac
