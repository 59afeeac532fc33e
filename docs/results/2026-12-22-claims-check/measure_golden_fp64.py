"""fp64 vs fp32: the reasoner golden cases (tests/room_reasoner/golden_cases.py) answered with the tiny GPT-2 in fp64, against the fp32 recording: the largest difference bounds fp32 rounding (the tolerance of test_reasoner_golden.py is set from it).

.venv/bin/python docs/results/2026-12-22-claims-check/measure_golden_fp64.py
"""

import sys, json, math
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[3] / "tests" / "room_reasoner"))
import golden_cases as gc
import reasoner_fakes as rf

orig = rf.make_tiny_gpt2


def f64():
    m, t = orig()
    return m.double(), t


gc.make_tiny_gpt2 = f64
a64 = gc.answers()
rec = json.load(open(gc.GOLDEN))
worst = [0.0, ""]


def walk(x, y, where):
    if isinstance(y, float) and isinstance(x, (int, float)):
        d = abs(x - y)
        if d > worst[0]:
            worst[:] = [d, where]
    elif isinstance(y, dict):
        for k in y:
            walk(x[k], y[k], where + "." + k)
    elif isinstance(y, list):
        for i, (p, q) in enumerate(zip(x, y)):
            walk(p, q, f"{where}[{i}]")


walk(a64, rec, "")
print("max |fp64 - recorded fp32|:", worst)
