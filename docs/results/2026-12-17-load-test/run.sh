#!/bin/bash
# The load-test runs, from the repository root (5 minutes each; the service is started by the
# script). The admission-off and deadline-sweep runs add --max-queue-wait-ms.
set -e
PY=.venv/bin/python
$PY scripts/load_test.py --duration 300 --clients 32
$PY scripts/load_test.py --duration 300 --clients 4
HRO_SCORING=calibrated $PY scripts/load_test.py --duration 300 --clients 32
HRO_SCORING=calibrated $PY scripts/load_test.py --duration 300 --clients 4
HRO_SCORING=calibrated $PY scripts/load_test.py --duration 300 --clients 32 --max-queue-wait-ms 600000
for ms in 1000 2000 5000; do
  HRO_SCORING=calibrated $PY scripts/load_test.py --duration 150 --clients 32 --max-queue-wait-ms $ms
done
