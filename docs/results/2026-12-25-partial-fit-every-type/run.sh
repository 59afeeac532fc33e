#!/bin/bash
# hro and hro-rooms with the partial-view fit that recalls every room type, from the
# repository root:
#   bash docs/results/2026-12-25-partial-fit-every-type/run.sh fit|nav SET POLICY|regions|timing|collect
# fit: bench/fit_partial_views.py --write (fits.md / fits.json in the partial-view-rooms record,
# the shipped partial-view fit); nav SET POLICY: POLICY (hro, hro-rooms) with today's defaults
# on the held-out record's episode list of SET (tune, dev, apache, gibson) into OUT/SET/POLICY
# (OUT=runs/partial-fit-every-type by default), nice -n 10, copied into runs/SET/POLICY here;
# regions: bench/eval_region_rooms.py, whole regions against partial-while-open, into
# regions/; timing: nearest, hro and hro-rooms on the first 20 dev episodes, one after the
# other, nothing else running (the addendum); collect: table.md / results.json / paired.png.
set -e
S=${SHARED:-../shared/data}; DV=$S/houses/procthor-dev; OUT=${OUT:-runs/partial-fit-every-type}
REC=docs/results/2026-12-22-heldout-navigation; HERE=docs/results/2026-12-25-partial-fit-every-type
src() { case $1 in
  tune) echo "--houses $S/houses/procthor-large $DV/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4";;
  dev) echo "--houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 4 --min-geodesic 4";;
  apache) echo "--houses $S/houses/procthor-apache --episodes-per-house 6 --min-geodesic 4";;
  gibson) echo "--gibson-maps $S/gibson/train_info.pbz2 --gibson-episodes $REC/gibson/episodes";;
esac; }
case $1 in
fit) .venv/bin/python bench/fit_partial_views.py --write ;;
nav)
  out=$OUT/$2/$3; mkdir -p $out
  [ -f $REC/$2/episodes_spec.json ] && cp -n $REC/$2/episodes_spec.json $out/
  nice -n 10 .venv/bin/hro-eval $(src $2) --policy $3 --quiet --workers 1 --out $out
  mkdir -p $HERE/runs/$2/$3; cp $out/episodes.jsonl $out/run.json $HERE/runs/$2/$3/ ;;
regions) .venv/bin/python bench/eval_region_rooms.py --out $HERE/regions \
  --config "default=" --config "partial-while-open=view:partial-while-open" ;;
timing)
  for pol in nearest hro hro-rooms; do
    out=$OUT/dev/timing_$pol; rm -rf $out; mkdir -p $out; cp $REC/dev/episodes_spec.json $out/
    nice -n 10 .venv/bin/hro-eval $(src dev) --policy $pol --quiet --workers 1 --out $out \
      --max-episodes 20
    mkdir -p $HERE/runs/dev/timing_$pol; cp $out/episodes.jsonl $out/run.json $HERE/runs/dev/timing_$pol/
  done ;;
collect) .venv/bin/python $HERE/analyse.py ;;
esac
