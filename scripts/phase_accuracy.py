#!/usr/bin/env python3
"""phase_accuracy.py: how well dynamos-segment finds the true phases of simulated recordings.

Why: the trajectory error on real movement is limited by the phases (project issue 18,
item 1): the goal is exactly the four true movements per task, none in the holds, rests or
alignment wave, and onset / offset MAE <= 50 ms against the true phase bounds. This script
measures that, per participant and overall, through the pipe the user runs.

Three sub-commands:

  sessions OUT [--participants 001,003,004] [--hold 4] [--rest 8] [--bin DIR]
      Build one-task sessions from the UE-ADL drinking trials (../shared/data/ue_adl) as
      the old one-task real-kinematics script did (`mocap-import --markers O=sLAR1,X=sLAR2,Y=sLAR4,
      A=sLAR3`, `imu-sim from-mocap --hold H --rest R --seed 1`), plus the calibration
      of `imu-sim calib --seed 1` fitted with `imu-calibrate fit --acc-bias norm`
      (OUT/cal.json), and the front of the pipe of scripts/reconstruct.sh up to
      vicon-align (OUT/<trial>/aligned.ndjson; `imu-calibrate apply | vicon-align`).
  run OUT [--flags "..."] [--name NAME] [--bin DIR] [DIR...]
      dynamos-segment FLAGS --report DIR/NAME.json on each DIR/aligned.ndjson (every
      recording of OUT without DIRs); FLAGS default to today's pipe (the `segment_flags=` of
      scripts/reconstruct.sh; `--tasks K` is added from meta.json when FLAGS has none).
  score [--report NAME] [--json] DIR...
      Score the reports DIR/NAME.json (default segment.json: a scripts/reconstruct.sh
      output directory also works when meta.json is placed in it) against DIR/meta.json
      (or DIR/sim/meta.json).

Truth: `meta.json` `tasks[].phases` ([onset, offset] s, mocap clock; vicon-align puts the
stream on the mocap clock). `alignment_wave` ([start, end], {start, end} or {span: [start, end], ...}), when present,
is taken on the same clock. Matching follows imutraj_sim::segment_validate: detected phase
j of task k against true phase j of task k, onset error = detected onset - true onset,
offset error likewise (a positive onset error is late); a detected phase is *correct* when
its intersection-over-union with the true one is >= 0.5; the MAE is over the correct
phases, the worst errors too. A detected movement (report `movements[]`, whether or not the
event correction kept it) whose midpoint lies in no true phase is counted by where it lies:
a hold (between two phases of one task), the wave, or a rest (anywhere else).
"""
import argparse
import glob
import json
import os
import subprocess
import sys

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
DATA = os.path.join(ROOT, "..", "shared", "data", "ue_adl")
if not os.path.isdir(DATA):
    DATA = "/work/shared/data/ue_adl"


WAVE_MARGIN_S = 0.25
# The segment flags of scripts/reconstruct.sh (`segment_flags=`).
PIPE_FLAGS = ("--threshold fixed:0.06 --rest-edges 2 --rest-bias --edge-cutoff 6 --no-postprocess "
              "--phase4-search 10")


def default_bin():
    tgt = os.environ.get("CARGO_TARGET_DIR")
    return os.path.join(tgt, "release") if tgt else os.path.join(ROOT, "target", "release")


def sh(cmd, **kw):
    r = subprocess.run(cmd, shell=True, **kw)
    if r.returncode != 0:
        sys.exit(f"phase_accuracy: command failed ({r.returncode}): {cmd}")


def sessions(a):
    b = a.bin
    os.makedirs(a.out, exist_ok=True)
    sh(f"'{b}/imu-sim' calib --out '{a.out}/calib' --seed 1 > /dev/null")
    sh(f"'{b}/imu-calibrate' fit --acc-bias norm --out '{a.out}/cal.json' '{a.out}/calib/imu.ndjson'")
    for p in a.participants.split(","):
        for csv in sorted(glob.glob(os.path.join(DATA, f"ADL{p}D[LR][0-9].csv"))):
            name = os.path.basename(csv)[:-4]
            side, trial = name[7], name[8:]
            d = os.path.join(a.out, name)
            os.makedirs(d, exist_ok=True)
            sh(f"'{b}/mocap-import' --markers 'O={side}LAR1,X={side}LAR2,Y={side}LAR4,A={side}LAR3' "
               f"'{csv}' > '{d}/source.ndjson'")
            sh(f"'{b}/imu-sim' from-mocap --out '{d}' --mocap '{d}/source.ndjson' --markers O=O,X=X,Y=Y "
               f"--hold {a.hold} --rest {a.rest} --subject {int(p)} --trial {side}{trial} --seed 1 > /dev/null")
            sh(f"'{b}/imu-calibrate' apply --cal '{a.out}/cal.json' --report '{d}/calibrate.json' "
               f"< '{d}/imu.ndjson' | '{b}/vicon-align' --mocap '{d}/mocap.ndjson' --report '{d}/align.json' "
               f"> '{d}/aligned.ndjson'")
            print(f"phase_accuracy: {name} -> {d}", file=sys.stderr)


def recordings(out):
    return sorted(os.path.dirname(m) for m in glob.glob(os.path.join(out, "*", "aligned.ndjson")))


def run(a):
    dirs = a.dirs or recordings(a.out)
    for d in dirs:
        meta = read_meta(d)
        flags = a.flags
        if "--tasks" not in flags:
            flags += f" --tasks {len(meta['tasks'])}"
        r = subprocess.run(
            f"'{a.bin}/dynamos-segment' {flags} --report '{d}/{a.name}.json' < '{d}/aligned.ndjson' > /dev/null",
            shell=True, stderr=subprocess.PIPE, text=True)
        if r.returncode != 0:
            # A failed segmentation (e.g. too few bursts) is a result: no report, all missed.
            print(f"phase_accuracy: {d}: dynamos-segment failed: {r.stderr.strip()}", file=sys.stderr)
            try:
                os.remove(f"{d}/{a.name}.json")
            except FileNotFoundError:
                pass


def read_meta(d):
    for p in (os.path.join(d, "meta.json"), os.path.join(d, "sim", "meta.json")):
        if os.path.exists(p):
            with open(p) as f:
                return json.load(f)
    sys.exit(f"phase_accuracy: {d}: no meta.json")


def span(v):
    if isinstance(v, dict):
        if "span" in v:  # imu-sim session / r2g: {"span": [start, end], "freq_hz", ...}
            return span(v["span"])
        return (v.get("start"), v.get("end"))
    if isinstance(v, list) and len(v) == 2:
        return tuple(v)
    return None


def score_one(d, report):
    meta = read_meta(d)
    true = [[tuple(p) for p in t["phases"]] for t in meta["tasks"]]
    wave = span(meta.get("alignment_wave"))
    res = {"dir": d, "participant": str(meta.get("subject")), "true_movements": sum(map(len, true)),
           "tasks": len(true), "found": 0, "tasks_four": 0, "in_hold": 0, "in_rest": 0, "in_wave": 0,
           "correct": 0, "errors": [], "failed": False}
    path = os.path.join(d, report)
    if not os.path.exists(path):
        res["failed"] = True
        return res
    with open(path) as f:
        rep = json.load(f)
    movs = rep.get("movements", [])
    res["found"] = len(movs)
    for m in movs:
        mid = 0.5 * (m["onset_s"] + m["offset_s"])
        if any(a <= mid <= b for t in true for (a, b) in t):
            continue
        # The wave's first and last half-cycles, smeared by the 1.5 Hz filter of Ω, have their
        # midpoints just outside its span: a margin of WAVE_MARGIN_S.
        if wave and wave[0] is not None and wave[0] - WAVE_MARGIN_S <= mid <= wave[1] + WAVE_MARGIN_S:
            res["in_wave"] += 1
        elif any(t[j][1] < mid < t[j + 1][0] for t in true for j in range(len(t) - 1)):
            res["in_hold"] += 1
        else:
            res["in_rest"] += 1
    for k, t in enumerate(true):
        rows = rep["tasks"][k]["phases"] if k < len(rep.get("tasks") or []) else []
        if len(rows) == len(t):
            res["tasks_four"] += 1
        for j, (a, b) in enumerate(t):
            if j >= len(rows):
                continue
            on, off = rows[j]["onset_s"], rows[j]["offset_s"]
            inter = max(0.0, min(b, off) - max(a, on))
            union = max(b, off) - min(a, on)
            if union > 0 and inter / union >= 0.5:
                res["correct"] += 1
                res["errors"].append({"task": k + 1, "phase": j + 1, "onset_ms": 1e3 * (on - a),
                                      "offset_ms": 1e3 * (off - b)})
    return res


def summary(rows):
    errs = [e for r in rows for e in r["errors"]]
    mae = lambda k: sum(abs(e[k]) for e in errs) / len(errs) if errs else float("nan")
    mean = lambda k: sum(e[k] for e in errs) / len(errs) if errs else float("nan")
    worst = lambda k: max(errs, key=lambda e: abs(e[k]))[k] if errs else float("nan")
    return {
        "recordings": len(rows), "failed": sum(r["failed"] for r in rows),
        "true": sum(r["true_movements"] for r in rows), "found": sum(r["found"] for r in rows),
        "tasks": sum(r["tasks"] for r in rows), "tasks_four": sum(r["tasks_four"] for r in rows),
        "in_hold": sum(r["in_hold"] for r in rows), "in_rest": sum(r["in_rest"] for r in rows),
        "in_wave": sum(r["in_wave"] for r in rows), "correct": sum(r["correct"] for r in rows),
        "onset_mae_ms": mae("onset_ms"), "offset_mae_ms": mae("offset_ms"),
        "onset_mean_ms": mean("onset_ms"), "offset_mean_ms": mean("offset_ms"),
        "onset_worst_ms": worst("onset_ms"), "offset_worst_ms": worst("offset_ms"),
    }


def score(a):
    rows = [score_one(d, a.report) for d in a.dirs]
    groups = {}
    for r in rows:
        groups.setdefault(r["participant"], []).append(r)
    table = [(f"participant {p}", summary(g)) for p, g in sorted(groups.items())] + [("all", summary(rows))]
    if a.json:
        print(json.dumps({"rows": rows, "summary": dict(table)}, indent=1))
        return
    print(f"| {a.report} | recordings (failed) | found / true | tasks with 4 | in holds / rests / wave "
          "| correct | onset MAE ms | offset MAE ms | mean onset / offset ms | worst onset / offset ms |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for name, s in table:
        print(f"| {name} | {s['recordings']} ({s['failed']}) | {s['found']} / {s['true']} | "
              f"{s['tasks_four']} / {s['tasks']} | {s['in_hold']} / {s['in_rest']} / {s['in_wave']} | "
              f"{s['correct']} | {s['onset_mae_ms']:.1f} | {s['offset_mae_ms']:.1f} | "
              f"{s['onset_mean_ms']:+.1f} / {s['offset_mean_ms']:+.1f} | "
              f"{s['onset_worst_ms']:+.0f} / {s['offset_worst_ms']:+.0f} |")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("sessions")
    s.add_argument("out")
    s.add_argument("--participants", default="001,003,004")
    s.add_argument("--hold", default="4")
    s.add_argument("--rest", default="8")
    s.add_argument("--bin", default=default_bin())
    r = sub.add_parser("run")
    r.add_argument("out")
    r.add_argument("dirs", nargs="*")
    r.add_argument("--flags", default=PIPE_FLAGS)
    r.add_argument("--name", default="segment")
    r.add_argument("--bin", default=default_bin())
    c = sub.add_parser("score")
    c.add_argument("dirs", nargs="+")
    c.add_argument("--report", default="segment.json")
    c.add_argument("--json", action="store_true")
    a = ap.parse_args()
    {"sessions": sessions, "run": run, "score": score}[a.cmd](a)


if __name__ == "__main__":
    main()
