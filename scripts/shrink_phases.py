#!/usr/bin/env python3
"""shrink_phases.py SECONDS < labelled.ndjson > labelled.ndjson

Diagnosis only: make the zero-velocity assumption fail on purpose. Every dynamic phase
(`phase` 1-4) loses SECONDS at its start and at its end (those samples get `phase` 0), so the
pipe imposes zero velocity while the hand still moves, as the thesis's subject 6 did (§3.5).
The labelled stream comes from true_phases.py (the simulator's true phases); the check
(`zupt --max-residual`) must name these tasks and not the unshrunk ones
(scripts/zv_check.sh). Records are edited as text: only the value of `phase` changes."""
import re
import sys

shrink = float(sys.argv[1])
PHASE = re.compile(rb'"phase":(-?[0-9]+|null)')
T = re.compile(rb'\{"t":(-?[0-9.eE+-]+)')
lines = sys.stdin.buffer.readlines()
t = [float(T.match(x).group(1)) for x in lines]
ph = [PHASE.findall(x)[-1] for x in lines]
keep = list(ph)
i = 0
while i < len(lines):
    if ph[i] in (b"0", b"null"):
        i += 1
        continue
    j = i
    while j + 1 < len(lines) and ph[j + 1] == ph[i]:
        j += 1
    for k in range(i, j + 1):
        if t[k] - t[i] < shrink or t[j] - t[k] < shrink:
            keep[k] = b"0"
    i = j + 1
out = sys.stdout.buffer
for x, p, q in zip(lines, ph, keep):
    if p != q:
        cut = x.rfind(b'"phase":')
        x = x[:cut] + b'"phase":' + q + x[cut + 8 + len(p):]
    out.write(x)
