#!/usr/bin/env python3
"""Inclination error of orient's `q` against the simulator's truth on a chapter-3 cohort.

Usage: scripts/cohort_inclination.py [--json OUT] NAME=CH3DIR [NAME=CH3DIR ...]

For every recording REC of each CH3DIR (a `make chapter3` / `make chapter3-tune` output):
orient's `q` per record is in CH3DIR/recordings/REC/zupt.ndjson (vicon-align's output is on
the mocap clock, so its `t` is the truth's `t`, matched to 1 ms as scripts/true_phases.py
does), the truth in CH3DIR/sim/REC/truth.ndjson (`true_q`: sensor → lab, lab z up; docs/imu-sim.md).
The inclination error of a record is the angle between the gravity direction in the sensor
frame from `q` and from `true_q`, R(q)ᵀẑ against R(true_q)ᵀẑ: independent of the heading, so
of the task frame (which differs from the lab by a rotation about z only, docs/schema.md).
RMS over the records inside a task (`task` not null) with a non-null `q`, degrees: per
recording, then over all records of the cohort (the pooled RMS) and the median of the
recordings' RMS. Prints a Markdown table, one column per NAME.
"""

import argparse
import glob
import json
import os
import re
import sys

import numpy as np

T = re.compile(r'"t":(-?[0-9.eE+-]+)')


def gravity_in_sensor(q):
    """R(q)ᵀ ẑ for quaternions [w,x,y,z] sensor → a z-up frame (third row of R)."""
    w, x, y, z = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    return np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], axis=1)


def recording(zupt, truth):
    tq = {}
    with open(truth) as f:
        for line in f:
            r = json.loads(line)
            if r.get("true_q") is not None:
                tq[round(r["t"] * 1000)] = r["true_q"]
    est, ref = [], []
    with open(zupt) as f:
        for line in f:
            r = json.loads(line)
            if r.get("task") is None or r.get("q") is None:
                continue
            q = tq.get(round(r["t"] * 1000))
            if q is not None:
                est.append(r["q"])
                ref.append(q)
    if not est:
        return np.array([])
    a = gravity_in_sensor(np.array(est, float))
    b = gravity_in_sensor(np.array(ref, float))
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(a, b), axis=1), np.sum(a * b, axis=1)))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json")
    ap.add_argument("runs", nargs="+", metavar="NAME=CH3DIR")
    a = ap.parse_args()
    runs = [r.split("=", 1) for r in a.runs]
    res = {}
    for name, d in runs:
        recs = sorted(os.path.basename(os.path.dirname(p)) for p in glob.glob(os.path.join(d, "recordings", "*", "zupt.ndjson")))
        if not recs:
            sys.exit(f"cohort_inclination: no recordings/*/zupt.ndjson in {d}")
        per, pooled = {}, []
        for rec in recs:
            e = recording(os.path.join(d, "recordings", rec, "zupt.ndjson"), os.path.join(d, "sim", rec, "truth.ndjson"))
            if e.size == 0:
                continue
            per[rec] = {"rms_deg": float(np.sqrt(np.mean(e * e))), "samples": int(e.size)}
            pooled.append(e)
        e = np.concatenate(pooled)
        res[name] = {"recordings": per, "pooled_rms_deg": float(np.sqrt(np.mean(e * e))),
                     "median_rms_deg": float(np.median([v["rms_deg"] for v in per.values()])), "samples": int(e.size)}
    names = [n for n, _ in runs]
    recs = sorted(set().union(*[res[n]["recordings"] for n in names]))
    print("| recording | " + " | ".join(f"`{n}`" for n in names) + " |")
    print("|---|" + "--:|" * len(names))
    for r in recs:
        print(f"| {r} | " + " | ".join(f"{res[n]['recordings'][r]['rms_deg']:.3f}°" if r in res[n]["recordings"] else "–"
                                       for n in names) + " |")
    print("| pooled RMS | " + " | ".join(f"**{res[n]['pooled_rms_deg']:.3f}°**" for n in names) + " |")
    print("| median of recordings | " + " | ".join(f"{res[n]['median_rms_deg']:.3f}°" for n in names) + " |")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(res, f, indent=1)


if __name__ == "__main__":
    main()
