#!/usr/bin/env python3
"""ZUPT against direct double integration on a simulated cohort (imu-sim r2g), per axis.

Usage: scripts/zupt_cohort.py [--subjects N] [--trials M] [--tasks K] [--seed S]
                              [--noise typical|harsh|none] [--out DIR] [--json OUT]

Because vicon-align and dynamos-segment are developed in parallel, this script feeds
orient and zupt the simulator's own answers instead of theirs:
- calibration from meta.json (acc_cal = M_a⁻¹(acc − b_a), gyr_cal = M_g⁻¹(gyr − b_g(0)));
  the gyroscope bias random walk after t = 0 is left in, as a real residual bias;
- labels task/phase of truth.ndjson at the IMU sample's mocap time
  t_mocap = t_imu·(1 + drift_ppm·1e-6) + delay_s (meta.json clock), nearest mocap sample;
- ref_pos = true_pos linearly interpolated at that time, ref_q = true_q of the nearest
  sample: orient computes ref_task from them (the mocap pose alone), the reference.
Then `orient [opts] | zupt [opts]` for each configuration, and the mean absolute error of
pos_ddi and pos_zupt against ref_task per axis, over the task samples of every task
(mean of the per-task means). Also checks ref_task against the simulator's true_task.
"""

import argparse
import json
import os
import subprocess
import sys

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.join(ROOT, "target", "release")

# (name, calibration leaves the gyroscope's initial bias in, orient args, zupt args). The
# names are orient's configurations; zupt runs the thesis's plain ZUPT (`--plain`, the default
# before issue 18) except in the `--linear` rows, as when docs/zupt.md's tables were measured.
CONFIGS = [
    ("bias removed (default)", False, [], ["--plain"]),
    ("--no-gyro-bias (thesis)", False, ["--no-gyro-bias"], ["--plain"]),
    ("bias removed, zupt --linear", False, [], ["--linear"]),
    ("--no-gyro-bias, zupt --linear", False, ["--no-gyro-bias"], ["--linear"]),
    ("bias removed, --gravity model", False, ["--gravity", "model"], ["--plain"]),
    ("bias removed, zupt detector (SHOE, no phase labels)", False, [], ["--plain", "--zero-velocity", "detector"]),
    ("gyro b(0) left in: bias removed (default)", True, [], ["--plain"]),
    ("gyro b(0) left in: --no-gyro-bias (thesis)", True, ["--no-gyro-bias"], ["--plain"]),
]


def read_ndjson(path):
    with open(path) as f:
        return [json.loads(l) for l in f if l.strip()]


def prepare(rec_dir, keep_gyro_bias=False):
    meta = json.load(open(os.path.join(rec_dir, "meta.json")))
    imu = read_ndjson(os.path.join(rec_dir, "imu.ndjson"))
    truth = read_ndjson(os.path.join(rec_dir, "truth.ndjson"))
    ma = np.linalg.inv(np.array(meta["acc"]["matrix"]))
    mg = np.linalg.inv(np.array(meta["gyr"]["matrix"]))
    ba = np.array(meta["acc"]["bias"])
    bg = np.zeros(3) if keep_gyro_bias else np.array(meta["gyr"]["bias"])
    c = meta["clock"]
    tt = np.array([r["t"] for r in truth])
    tp = np.array([r["true_pos"] for r in truth])
    tk = [r.get("true_task") for r in truth]
    lines = []
    for r in imu:
        tm = r["t"] * (1 + c["drift_ppm"] * 1e-6) + c["delay_s"]
        k = int(np.searchsorted(tt, tm))
        if k <= 0 or k >= len(tt):
            task = phase = None
            pos = q = true_task = None
        else:
            near = k if tt[k] - tm < tm - tt[k - 1] else k - 1
            task, phase = truth[near]["task"], truth[near]["phase"]
            w = (tm - tt[k - 1]) / (tt[k] - tt[k - 1])
            pos = ((1 - w) * tp[k - 1] + w * tp[k]).tolist()
            q = truth[near]["true_q"]
            true_task = None
            if tk[k - 1] is not None and tk[k] is not None and truth[k - 1]["task"] == truth[k]["task"]:
                true_task = ((1 - w) * np.array(tk[k - 1]) + w * np.array(tk[k])).tolist()
        acc = ma @ (np.array(r["acc"]) - ba)
        gyr = mg @ (np.array(r["gyr"]) - bg)
        lines.append(json.dumps({"t": r["t"], "acc": acc.tolist(), "gyr": gyr.tolist(), "mag": r["mag"],
                                 "task": task, "phase": phase, "ref_pos": pos, "ref_q": q,
                                 "true_task": true_task, "subject": r["subject"], "trial": r["trial"]}))
    return ("\n".join(lines) + "\n").encode()


def run_pipeline(stream, o_args, z_args):
    o = subprocess.run([os.path.join(BIN, "orient")] + o_args, input=stream, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, check=True)
    z = subprocess.run([os.path.join(BIN, "zupt")] + z_args, input=o.stdout, stdout=subprocess.PIPE,
                       stderr=subprocess.PIPE, check=True)
    if z.stderr or o.stderr:
        sys.stderr.write((o.stderr + z.stderr).decode())
    return [json.loads(l) for l in z.stdout.splitlines()]


def ref_check(recs):
    """Largest distance between orient's ref_task and the simulator's true_task, m."""
    d = [np.linalg.norm(np.array(r["ref_task"]) - np.array(r["true_task"])) for r in recs
         if r.get("task") is not None and r.get("ref_task") is not None and r.get("true_task") is not None]
    return max(d) if d else float("nan")


def task_errors(recs):
    """{task: (mae_ddi[3], mae_zupt[3])} over the task's own samples."""
    by = {}
    for r in recs:
        if r.get("task") is None or r.get("pos_zupt") is None or r.get("ref_task") is None:
            continue
        by.setdefault(r["task"], []).append(r)
    out = {}
    for k, rs in by.items():
        ref = np.array([r["ref_task"] for r in rs])
        ddi = np.array([r["pos_ddi"] for r in rs])
        zu = np.array([r["pos_zupt"] for r in rs])
        out[k] = (np.mean(np.abs(ddi - ref), axis=0), np.mean(np.abs(zu - ref), axis=0))
    return out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--subjects", type=int, default=3)
    ap.add_argument("--trials", type=int, default=1)
    ap.add_argument("--tasks", type=int, default=5)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--noise", default="typical")
    ap.add_argument("--out", default=os.path.join(ROOT, "results", "zupt", "tmp", "cohort"))
    ap.add_argument("--json")
    a = ap.parse_args()
    if not os.path.isdir(a.out):
        subprocess.run([os.path.join(BIN, "imu-sim"), "r2g", "--out", a.out, "--seed", str(a.seed), "--noise", a.noise,
                        "--subjects", str(a.subjects), "--trials", str(a.trials), "--tasks", str(a.tasks)],
                       check=True, stdout=subprocess.DEVNULL)
    recs = sorted(d for d in os.listdir(a.out) if os.path.isdir(os.path.join(a.out, d)))
    streams = {}
    worst_ref = 0.0
    results = {}
    for name, keep, o_args, z_args in CONFIGS:
        per_task = []
        for d in recs:
            if (d, keep) not in streams:
                streams[(d, keep)] = prepare(os.path.join(a.out, d), keep)
            out = run_pipeline(streams[(d, keep)], o_args, z_args)
            worst_ref = max(worst_ref, ref_check(out))
            per_task += list(task_errors(out).values())
        ddi = np.mean([e[0] for e in per_task], axis=0)
        zu = np.mean([e[1] for e in per_task], axis=0)
        results[name] = {"tasks": len(per_task), "mae_ddi_m": ddi.tolist(), "mae_zupt_m": zu.tolist(),
                         "zupt_better_every_axis": bool(np.all(zu < ddi))}
    print(f"cohort: {a.out} ({len(recs)} recordings, seed {a.seed}, noise {a.noise})")
    print("| configuration | tasks | DDI MAE x / y / z (m) | ZUPT MAE x / y / z (m) | ZUPT < DDI on every axis |")
    print("|---|---|---|---|---|")
    for name, r in results.items():
        f = lambda v: " / ".join(f"{x:.4f}" for x in v)
        print(f"| {name} | {r['tasks']} | {f(r['mae_ddi_m'])} | {f(r['mae_zupt_m'])} | {r['zupt_better_every_axis']} |")
    print(f"\nref_task (orient, from the mocap pose) vs the simulator's true_task: largest distance {worst_ref * 1000:.3f} mm")
    if a.json:
        with open(a.json, "w") as fo:
            json.dump({"configs": results, "ref_task_vs_true_task_max_m": worst_ref}, fo, indent=1)
    sys.exit(0 if results[CONFIGS[0][0]]["zupt_better_every_axis"] else 1)


if __name__ == "__main__":
    main()
