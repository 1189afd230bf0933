#!/usr/bin/env python3
"""A tiny trajectories stream for `score outcomes` goldens (testdata/cli/score/outcomes-*.toml).

One recording, one task at 50 Hz: 0.2 s still (phase 0), a 0.8 s minimum-jerk reach of 0.2 m
along x (phase 1), 0.4 s still (phase 0), a 0.8 s return along x and up 0.1 m along z
(phase 2), 0.2 s still; records before and after the task carry task null. `ref_task` is the
analytic path; `pos_zupt` is it scaled by 1.05 plus a 2 mm offset in y (a method that
overshoots); `pos_rts` is null at one sample inside phase 2 (its phase-2 and whole-task
outcomes are null). Numbers are rounded to 6 decimals.
"""
import json


def mj(tau):
    tau = min(max(tau, 0.0), 1.0)
    return 10 * tau**3 - 15 * tau**4 + 6 * tau**5


def main():
    fs = 50.0
    rows = []
    n = int(round(2.4 * fs))
    rows.append({"t": 0.0, "task": None, "phase": None})
    for i in range(n + 1):
        t = 0.02 + i / fs
        s = i / fs
        if s < 0.2:
            ph, x, z = 0, 0.0, 0.0
        elif s < 1.0:
            ph, x, z = 1, 0.2 * mj((s - 0.2) / 0.8), 0.0
        elif s < 1.4:
            ph, x, z = 0, 0.2, 0.0
        elif s < 2.2:
            ph = 2
            w = mj((s - 1.4) / 0.8)
            x, z = 0.2 - 0.2 * w, 0.1 * w
        else:
            ph, x, z = 0, 0.0, 0.1
        ref = [round(x, 6), 0.0, round(z, 6)]
        zupt = [round(1.05 * x, 6), 0.002, round(1.05 * z, 6)]
        rts = None if i == 90 else [round(x, 6), 0.0, round(0.98 * z, 6)]
        rows.append({"t": round(t, 2), "task": 1, "phase": ph, "ref_task": ref, "pos_zupt": zupt, "pos_rts": rts})
    rows.append({"t": round(0.04 + n / fs, 2), "task": None, "phase": None})
    for r in rows:
        print(json.dumps(r, separators=(",", ":")))


main()
