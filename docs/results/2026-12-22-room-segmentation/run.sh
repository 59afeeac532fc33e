#!/bin/bash
# Rooms on the agent's map against the ProcTHOR room polygons, from the repository root:
#   bash docs/results/2026-12-22-room-segmentation/run.sh [segmentation]
# segmentation: the parameter grid on the tuning houses (procthor-dev train + procthor-large,
#   fully explored), the fully explored maps of every set, 8 `nearest` episodes per set at
#   25 / 50 / 100 % of their steps, segmented.png (about 8 min on a loaded 2-core machine).
set -e
S=${SHARED:-../shared/data}
OUT=docs/results/2026-12-22-room-segmentation
case ${1:-segmentation} in
segmentation) nice -n 10 .venv/bin/python bench/eval_room_segmentation.py --data $S --out $OUT --episodes 8 ;;
*) echo "usage: $0 [segmentation]"; exit 2 ;;
esac
