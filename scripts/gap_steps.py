#!/usr/bin/env python3
"""gap_steps.py IMU.ndjson... — how many IMU clock steps lie between 3 and 6.5 nominal steps
(the integrators' gap rule and vicon-align's --gap-factor; docs/schema.md, "Time gaps") and
how many beyond 6.5, over the given streams (nominal = the median step of each)."""
import json
import sys

mid = big = 0
for path in sys.argv[1:]:
    t = [json.loads(line)["t"] for line in open(path) if line.strip()]
    d = [b - a for a, b in zip(t, t[1:])]
    med = sorted(d)[len(d) // 2]
    mid += sum(1 for x in d if 3 * med < x <= 6.5 * med)
    big += sum(1 for x in d if x > 6.5 * med)
print(f"{len(sys.argv) - 1} streams: {mid} steps of 3-6.5 nominal steps, {big} longer")
