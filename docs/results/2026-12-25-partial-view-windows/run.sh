#!/bin/bash
# hro's frontier windows sent as partial views, from the repository root:
#   bash docs/results/2026-12-25-partial-view-windows/run.sh nav SET NAME VIEW|check|timing|collect
# nav SET NAME VIEW: hro with policy.window_view=VIEW (whole, partial) on the held-out record's
# episode list of SET (tune, dev, apache, gibson) into OUT/SET/NAME (OUT=runs/partial-view-windows
# by default), nice -n 10, copied into runs/SET/NAME here;
# check: hro (whole windows) on the first 20 dev episodes, to compare with the rooms-policy
# record's hro run; timing: nearest, hro whole, hro partial on the first 20 dev episodes, one
# after the other; collect: table.md / results.json / paired.png.
set -e
S=${SHARED:-../shared/data}; DV=$S/houses/procthor-dev; OUT=${OUT:-runs/partial-view-windows}
REC=docs/results/2026-12-22-heldout-navigation; HERE=docs/results/2026-12-25-partial-view-windows
src() { case $1 in
  tune) echo "--houses $S/houses/procthor-large $DV/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4";;
  dev) echo "--houses $DV/val.jsonl.gz $DV/test.jsonl.gz --episodes-per-house 4 --min-geodesic 4";;
  apache) echo "--houses $S/houses/procthor-apache --episodes-per-house 6 --min-geodesic 4";;
  gibson) echo "--gibson-maps $S/gibson/train_info.pbz2 --gibson-episodes $REC/gibson/episodes";;
esac; }
run() { # set name policy view [flags...]
  local set=$1 name=$2 pol=$3 view=$4; shift 4
  local out=$OUT/$set/$name; mkdir -p $out
  [ -f $REC/$set/episodes_spec.json ] && cp -n $REC/$set/episodes_spec.json $out/
  nice -n 10 .venv/bin/hro-eval $(src $set) --policy $pol --quiet --workers 1 --out $out \
    --set policy.window_view=$view "$@"
  mkdir -p $HERE/runs/$set/$name; cp $out/episodes.jsonl $out/run.json $HERE/runs/$set/$name/
}
case $1 in
nav) run $2 $3 hro $4 ;;
check) run dev hro_first20 hro whole --max-episodes 20 ;;
timing)
  for v in nearest:nearest:whole hro-whole:hro:whole hro-partial:hro:partial; do
    IFS=: read name pol view <<< "$v"; rm -rf $OUT/dev/timing_$name
    run dev timing_$name $pol $view --max-episodes 20
  done ;;
collect) .venv/bin/python $HERE/analyse.py ;;
esac
