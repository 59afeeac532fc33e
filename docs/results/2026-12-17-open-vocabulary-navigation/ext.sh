#!/bin/bash
# Extension (the rule in docs/EVALUATION.md): the same runs resumed with --max-episodes 120.
cd /work/wt/r14-openvocab && source /work/wt/env.sh
T="refrigerator,counter,sink,dining table,dresser,pillow,painting,remote control,laptop,book,toilet paper,garbage can"
H=/work/shared/data/houses/procthor-dev/test.jsonl.gz
COMMON=(--houses $H --targets "$T" --episodes-per-target 1 --seed 0 --max-episodes 120 --quiet)
R=/tmp/r14-ov
case $1 in
nearest) exec nice -n 5 hro-eval "${COMMON[@]}" --policy nearest --out $R/nearest >> $R/nearest.log 2>&1;;
hro_kb) exec nice -n 5 hro-eval "${COMMON[@]}" --policy hro --backend packaged --out $R/hro_kb >> $R/hro_kb.log 2>&1;;
hro_lm) exec nice -n 5 hro-eval "${COMMON[@]}" --policy hro --backend packaged --no-knowledge-base --out $R/hro_lm >> $R/hro_lm.log 2>&1;;
esac
