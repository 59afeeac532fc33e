#!/bin/bash
# Rooms on the agent's map against the ProcTHOR room polygons, from the repository root:
#   bash docs/results/2026-12-22-room-segmentation/run.sh [segmentation|frontiers|all]
# segmentation: the parameter grid on the tuning houses (procthor-dev train + procthor-large,
#   fully explored), the fully explored maps of every set, 8 `nearest` episodes per set at
#   25 / 50 / 100 % of their steps, segmented.png (about 8 min on a loaded 2-core machine).
# frontiers: the same-room / new-room call of every frontier on the agent's map every 25
#   steps of 16 `nearest` episodes per tuning set and 12 per held-out set (frontier_rooms/,
#   about 8 min).
set -e
S=${SHARED:-../shared/data}
OUT=docs/results/2026-12-22-room-segmentation
case ${1:-all} in
segmentation) nice -n 10 .venv/bin/python bench/eval_room_segmentation.py --data $S --out $OUT --episodes 8 ;;
frontiers) nice -n 10 .venv/bin/python bench/eval_frontier_rooms.py --data $S --out $OUT/frontier_rooms \
  --episodes 12 --tuning-episodes 16 --every 25 ;;
all) bash $0 segmentation; bash $0 frontiers ;;
*) echo "usage: $0 [segmentation|frontiers|all]"; exit 2 ;;
esac
