#!/usr/bin/env python3
"""true_orientation.py TRUTH < oriented.ndjson > oriented.ndjson

Diagnosis only (never in the headline pipe): replace orient's `q` and `acc_free` inside every
task with the simulator's TRUE orientation, so zupt can be measured with a perfect attitude
(issue 18's "true orientation and true phases" row). The stream is orient's output on the
mocap clock; truth.ndjson's `true_q` (sensor -> lab, lab z up; docs/imu-sim.md) is joined on
`t` to 1 ms, as scripts/true_phases.py does.

Per task, as orient defines its frame (docs/orient.md, steps 5-6): psi is the heading of the
sensor x axis at the task's first record, q = Rz(-psi) * true_q, and
acc_free = R(q) (acc - b) - g z, with the accelerometer offset b (sensor frame) and g fitted by
linear least squares to the task's static records (`phase` 0: R(q_k) acc_k = R(q_k) b + g z),
the true-orientation form of orient's `--acc-bias static`. Records outside tasks, and a task with a record missing from the truth, pass
unchanged. Only the values of `q` and `acc_free` change; every other byte passes through."""
import json
import math
import re
import sys

import numpy as np

T = re.compile(rb'\{"t":(-?[0-9.eE+-]+)')
TASK = re.compile(rb'"task":(-?[0-9]+|null)')
PHASE = re.compile(rb'"phase":(-?[0-9]+|null)')
ACC = re.compile(rb'"acc":\[([^\]]*)\]')
Q = re.compile(rb'"q":(\[[^\]]*\]|null)')
FREE = re.compile(rb'"acc_free":(\[[^\]]*\]|null)')


def qmul(a, b):
    w1, x1, y1, z1 = a
    w2, x2, y2, z2 = b
    return (w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2, w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2, w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2)


def rot(q, v):
    w, x, y, z = qmul(qmul(q, (0.0, *v)), (q[0], -q[1], -q[2], -q[3]))
    return (x, y, z)


def qmat(q):
    w, x, y, z = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]]


truth = {}
with open(sys.argv[1], "rb") as f:
    for line in f:
        r = json.loads(line)
        if r.get("true_q") is not None:
            truth[round(r["t"] * 1000)] = tuple(r["true_q"])


def fmt(v):
    return ("[" + ",".join(repr(float(x)) for x in v) + "]").encode()


def flush(block, out):
    qs = []
    for line in block:
        tq = truth.get(round(float(T.match(line).group(1)) * 1000))
        if tq is None or not Q.search(line) or not FREE.search(line):
            out.writelines(block)
            return
        qs.append(tq)
    x = rot(qs[0], (1.0, 0.0, 0.0))
    psi = math.atan2(x[1], x[0])
    r = (math.cos(-psi / 2), 0.0, 0.0, math.sin(-psi / 2))
    qt = [qmul(r, q) for q in qs]
    acc = np.array([[float(v) for v in ACC.search(line).group(1).split(b",")] for line in block])
    R = np.array([qmat(q) for q in qt])
    rest = np.array([PHASE.search(line).group(1) in (b"0", b"null") for line in block])
    b, g = np.zeros(3), 9.81
    if rest.sum() >= 10:
        A = np.concatenate([R[rest], np.broadcast_to([[0.0], [0.0], [1.0]], (int(rest.sum()), 3, 1))], axis=2)
        y = np.einsum("kij,kj->ki", R[rest], acc[rest])
        x = np.linalg.lstsq(A.reshape(-1, 4), y.reshape(-1), rcond=None)[0]
        b, g = x[:3], x[3]
    free = np.einsum("kij,kj->ki", R, acc - b) - np.array([0.0, 0.0, g])
    for q, v, line in zip(qt, free, block):
        line = Q.sub(lambda m: b'"q":' + fmt(q), line, count=1)
        line = FREE.sub(lambda m: b'"acc_free":' + fmt(v), line, count=1)
        out.write(line)


out = sys.stdout.buffer
block, label = [], None
for line in sys.stdin.buffer:
    m = TASK.search(line)
    task = m.group(1) if m else b"null"
    if task != label and block:
        (flush if label != b"null" else lambda b, o: o.writelines(b))(block, out)
        block = []
    label = task
    block.append(line)
if block:
    (flush if label != b"null" else lambda b, o: o.writelines(b))(block, out)
