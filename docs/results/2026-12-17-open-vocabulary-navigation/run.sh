#!/bin/bash
# Open-vocabulary evaluation: three runs on one episode list (docs/EVALUATION.md).
cd /work/wt/r14-openvocab && source /work/wt/env.sh
T="refrigerator,counter,sink,dining table,dresser,pillow,painting,remote control,laptop,book,toilet paper,garbage can"
H=/work/shared/data/houses/procthor-dev/test.jsonl.gz
COMMON=(--houses $H --targets "$T" --episodes-per-target 1 --seed 0 --max-episodes 60 --quiet)
R=/tmp/r14-ov
mkdir -p $R/nearest $R/hro_kb $R/hro_lm
# the episode list, generated once
python -c "
from pathlib import Path
from nav_agent.eval.cli import spec_from_args
from nav_agent.eval.cli_args import eval_parser
from nav_agent.eval.harness import load_source
import sys
args = eval_parser().parse_args(['--houses','$H','--targets','$T','--episodes-per-target','1','--seed','0','--out','$R/nearest'])
_, eps = load_source(spec_from_args(args, 'nearest'))
print(len(eps), 'episodes')
"
cp $R/nearest/episodes_spec.json $R/hro_kb/; cp $R/nearest/episodes_spec.json $R/hro_lm/
date
nice -n 5 hro-eval "${COMMON[@]}" --policy nearest --out $R/nearest > $R/nearest.log 2>&1 &
nice -n 5 hro-eval "${COMMON[@]}" --policy hro --backend packaged --out $R/hro_kb > $R/hro_kb.log 2>&1 &
nice -n 5 hro-eval "${COMMON[@]}" --policy hro --backend packaged --no-knowledge-base --out $R/hro_lm > $R/hro_lm.log 2>&1 &
wait
date
