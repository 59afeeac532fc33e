#!/bin/bash
# collect.sh CHOSEN_RULE : comparison tables and copies into docs/results/issue10
R=/tmp/r10p/final
C=$1
D=/work/wt/r10-policy/docs/results/issue10
cd /work/wt/r10-policy && source /work/wt/env.sh
S=/work/shared/data
python scripts/tune_policy.py --houses $S/houses/procthor-large $S/houses/procthor-dev/train.jsonl.gz --episodes-per-house 1 --min-geodesic 4 --weights 0.6 --candidates 4 --out $R/tune > /dev/null
mk() { # view-dir run-dir names...
  local v=$1 src=$2; shift 2
  rm -rf $v; mkdir -p $v
  for n in "$@"; do ln -s $src/$n $v/$n; done
  python -m nav_agent.eval.compare $v "$@" > /dev/null
}
mk $R/view_dev $R/dev hro_$C object nearest oracle-room_$C
mk $R/view_dev_rules $R/dev hro_paper hro_prior hro_ratio nearest
mk $R/view_tune_n $R/tune prior_a0.6_n4 prior_a0.6_n8 nearest
[ -d $R/dev_noisy/nearest ] && mk $R/view_dev_noisy $R/dev_noisy hro_prior nearest
[ -d $R/apache/hro_prior ] && mk $R/view_apache $R/apache hro_prior object nearest oracle-room_prior
[ -d $R/gibson/hro_$C ] && mk $R/view_gibson $R/gibson hro_$C object nearest
mkdir -p $D
for v in tune view_dev view_dev_rules view_tune_n view_dev_noisy view_gibson view_apache; do
  [ -d $R/$v ] || continue
  o=$D/${v#view_}; rm -rf $o; mkdir -p $o
  cp $R/$v/*.md $R/$v/*.json $R/$v/*.png $o/ 2>/dev/null
  for run in $R/$v/*/; do
    n=$(basename $run); mkdir -p $o/runs/$n
    cp -L $run/summary.json $run/summary.md $run/episodes.jsonl $run/run.json $o/runs/$n/ 2>/dev/null
  done
done
cp $R/run_all.sh $R/streams*.sh $R/collect.sh $D/
rm -rf $D/tune/runs/oracle-room_prior_a0.6_n4  # stopped after 11 episodes (compute); not reported
cp $R/dev/episodes_spec.json $D/dev_episodes_spec.json; cp $R/tune/episodes_spec.json $D/tune_episodes_spec.json
ls -R $D | head -50
