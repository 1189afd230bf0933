#!/usr/bin/env python3
"""chapter3_readme.py DIR SOURCE NOISE SEED NREC TASKS PARTICIPANTS — write DIR/README.md of
the chapter-3 reproduction. Every number is one of score's summaries (`--by subject`:
DIR/summary_by_subject.ndjson and, for the real-kinematics cohort, the diagnoses'
diagnosis_by_subject.ndjson and floor_by_subject.ndjson) or tables, plus the count of tasks
with four phases from the segmentation reports: cm = mean ± std over tasks of the per-task
mean absolute error; % ROM = thesis §3.4 (score's default `--pct subject`). Called by
scripts/chapter3_report.sh."""
import json
import sys
from collections import defaultdict

d, source, noise, seed, nrec, tasks, participants = sys.argv[1:8]
nrec = int(nrec)
THESIS = {  # Table 3.1: mean ± std, cm and % ROM, x / y / z
    "DDI": {"cm": [(15, 9.4), (14, 9.1), (4.0, 2.8)], "pct": [(51, 32), (47, 30), (13, 9.1)]},
    "ZUPT": {"cm": [(4.9, 2.7), (3.9, 1.5), (2.0, 0.9)], "pct": [(16, 9.4), (13, 5.0), (7.1, 3.0)]},
    "optimised": {"cm": [(2.0, 1.2), (1.2, 0.72), (1.4, 0.71)], "pct": [(6.7, 4.0), (4.3, 2.4), (4.8, 2.5)]},
}
FIELD = {"DDI": "pos_ddi", "ZUPT": "pos_zupt", "min-jerk": "pos_mj", "optimised": "pos_opt",
         "imutraj objective": "pos_opt_imutraj", "ZUPT, plain (the thesis's)": "pos_zupt_plain",
         "RTS smoother": "pos_rts", "optimised from RTS": "pos_opt_rts"}
# Rows beside Table 3.1, each with the thesis row it is set beside (None: the thesis has none).
# `ZUPT` is zupt's default since issue 18 (linear de-drift); the plain one is the thesis's.
BESIDE = [("DDI", "DDI"), ("ZUPT, plain (the thesis's)", "ZUPT"), ("ZUPT", "ZUPT"),
          ("RTS smoother", None), ("optimised", "optimised"), ("optimised from RTS", "optimised"),
          ("imutraj objective", "optimised")]
AXES = ("x", "y", "z")


def rows_of(path):
    try:
        return [json.loads(line) for line in open(path) if line.strip()]
    except FileNotFoundError:
        return []


def cell(p, nd=1):
    """`mean ± std`; the mean alone when there is no std (one task or subject), n/a for none."""
    if p is None or p[0] is None:
        return "n/a"
    return f"{p[0]:.{nd}f}" + ("" if p[1] is None else f" ± {p[1]:.{nd}f}")


def summaries(path):
    """score's summary rows, keyed (group, method, axis); the group of `by: all` is None."""
    return {(json.dumps(r.get("group")) if r.get("by") != "all" else None, r["method"], r["axis"]): r
            for r in rows_of(path) if r.get("row") == "summary"}


def cm_of(summ, method, axis, group=None):
    r = summ.get((group, method, axis))
    return None if r is None or r.get("mae_cm_mean") is None else (r["mae_cm_mean"], r["mae_cm_std"])


def pct_of(summ, method, axis):
    r = summ.get((None, method, axis))
    return None if r is None or r.get("mae_pct_mean") is None else (r["mae_pct_mean"], r["mae_pct_std"])


summ = summaries(f"{d}/summary_by_subject.ndjson")


def imu_check_line(line):
    """zupt's IMU-only verdict (docs/zupt.md, "Residual check"): the count, the recordings, and
    the ZUPT error of the named tasks beside the others', from scores.ndjson."""
    head = line.split(" (residual", 1)[0].rstrip(".")
    named, errs, top = {}, {}, [0.0, 0.0]
    for r in rows_of(f"{d}/scores.ndjson"):
        if r.get("row") != "task" or r.get("imu_doubtful") is None:
            continue
        errs.setdefault((r["method"], r["imu_doubtful"]), {}).setdefault(r["axis"], []).append(r["mae_cm"])
        if r["method"] != "pos_zupt" or r["axis"] != "x":
            continue
        top = [max(top[0], r.get("imu_residual_mps") or 0.0), max(top[1], r.get("imu_rest_motion_mps") or 0.0)]
        if r["imu_doubtful"]:
            rec = r["input"].split("/")[-2]
            named[rec] = named.get(rec, 0) + 1
    def mean(v):
        return " / ".join(f"{sum(v[a]) / len(v[a]):.2f}" for a in "xyz") if v.get("x") else "–"
    recs = ", ".join(f"{k} ({v})" for k, v in sorted(named.items()))
    by = "; ".join(f"{lab} {mean(errs.get((m, True), {}))} against {mean(errs.get((m, False), {}))}"
                   for m, lab in (("pos_zupt", "ZUPT"), ("pos_rts", "RTS"), ("pos_opt", "optimised"))
                   if (m, False) in errs)
    return (f"{head}{': ' + recs if recs else ''}. Error of the named tasks against the others, x / y / z cm: "
            f"{by}. Largest residual {top[0]:.3f} m/s, largest rest motion {top[1]:.4f} m/s; nothing is excluded.")


def short_skips(text):
    """score lists every skipped (task, method) pair; the README gives the count (score.log has them)."""
    out = []
    for line in text.splitlines():
        if line.startswith("Skipped "):
            line = line.split(":", 1)[0] + " (a task without four phases or without body measurements has no `pos_mj`/`pos_opt`; `score.log` lists them)."
        if line.startswith("IMU check "):
            line = imu_check_line(line)
        out.append(line)
    return "\n".join(out) + "\n"


table = short_skips(open(f"{d}/table.md").read())
final = short_skips(open(f"{d}/table_final.md").read())
lines = []
w = lines.append
real = source == "real"
if real:
    w("# Chapter 3 on IMU synthesised from real kinematics\n")
    w(f"Produced by `make chapter3`. **IMU synthesised from real kinematics**: every recording is one "
      f"thesis-protocol session (`imu-sim session`, thesis §3.2.1: static, the alignment wave, {tasks} "
      "drinking tasks of four phases with about four seconds static between them and 8–12 s rest "
      "between tasks) whose movements are a real Vicon drinking trial of the UE-ADL database "
      "(`testdata/ue_adl/`, 100 Hz, forearm cluster `xLAR1..4`; each repetition replays the trial at "
      "its own speed, ×0.9–1.1, with its own holds). The IMU rides on the forearm cluster, mounted "
      "like a watch (x towards the hand cluster, z up at rest; thesis fig. 3.3), and is sampled by the "
      f"simulator's sensor model (`--noise {noise}`, seed {seed}; docs/imu-sim.md) on its own clock; "
      "the mocap reference `ref_task` is computed by the pipeline from the simulated markers alone.\n")
    w(f"**Split.** Parameters are tuned only on participants ADL001, ADL003 and ADL004 "
      f"(`make chapter3-tune`, results/chapter3_tune/). This report is on participants "
      f"**{participants}**: {nrec} recordings, one per real drinking trial (both arms).\n")
    w("**No leakage.** The body measurements of a trial (h1, h2, h3 and the two further levels "
      "`x_drink`, `y_bottle`, `trajopt measure`) are the means over the *same participant's other "
      "trials with the same arm* (leave-one-trial-out, `subjects/<trial>.json`); the scored trial's "
      "own mocap never enters its estimate. A trial none of whose siblings segments into four phases "
      "in every task has no measurements and no optimised estimate (`subjects/*.json` says so).\n")
    import re
    _src = open(f"{__import__('os').path.dirname(__file__)}/reconstruct.sh").read()
    _flags = {k: (re.search(rf'^{k}_flags="([^"]*)"', _src, re.M) or [None, "?"])[1]
              for k in ("segment", "orient", "zupt")}
    w("Every recording runs through one shell pipe of the tools, the README's "
      "(`scripts/reconstruct.sh`: `imu-calibrate apply | vicon-align | dynamos-segment | orient | "
      "zupt`, then `trajopt`), with the flags chosen on the tuning participants: dynamos-segment "
      f"`{_flags['segment']}`, orient `{_flags['orient']}` and zupt `{_flags['zupt']}` (the thesis's "
      "DynAMoS and Madgwick stay the tools' defaults, and `zupt --plain` is the thesis's ZUPT); "
      "`score` compares each task's trajectory with `ref_task`.\n")
else:
    w("# Chapter 3 reproduction on the minimum-jerk simulator (simulated data)\n")
    w(f"Produced by `make chapter3 CH3_SOURCE=synthetic`: `imu-sim r2g` simulates the cohort (seed "
      f"{seed}, noise preset `{noise}`), {nrec} recordings of {tasks} tasks. **Simulated data whose "
      "movements follow the optimiser's own prior** (minimum-jerk phases, the bottle on the forearm's "
      "heading) and whose body measurements come from the scored mocap: it tests the software, it "
      "cannot tell the method from its prior. The headline is `make chapter3` (real kinematics).\n")
w("## Mean absolute error per axis (score's Table 3.1 layout)\n")
w(table)
w("\n## Beside the thesis's Table 3.1\n")
w("cm: mean ± std over tasks of each task's mean absolute error; % ROM as thesis §3.4: per "
  "subject, the mean absolute error over the mean Vicon range of motion of that axis, then mean ± "
  "std over subjects.\n")
label = "this run (real kinematics)" if real else "this run (simulated)"
w(f"| method | axis | thesis cm | {label} cm | thesis % ROM | {label} % ROM |")
w("|---|---|--:|--:|--:|--:|")
for m, tm in BESIDE:
    if cm_of(summ, FIELD[m], "x") is None:
        continue
    for i, a in enumerate(AXES):
        cm, pct = cm_of(summ, FIELD[m], a), pct_of(summ, FIELD[m], a)
        t = THESIS.get(tm) if tm else None
        tcm, tpct = (cell(t["cm"][i]), cell(t["pct"][i])) if t else ("–", "–")
        w(f"| {m} | {a} | {tcm} | {cell(cm, 2)} | {tpct} | {cell(pct)} |")
w("\n`ZUPT, plain` is the thesis's ZUPT (`zupt --plain`: velocity reset to zero in every static "
  "phase, nothing else), set beside its ZUPT row. `ZUPT` is zupt's default since project issue 18: "
  "the same with the residual velocity removed linearly over each dynamic interval. `RTS smoother` "
  "is `zupt --method rts`: a zero-velocity-aided error-state Kalman filter with Rauch–Tung–Striebel "
  "smoothing over each task (docs/zupt.md); like ZUPT it uses no body measurement, and the thesis "
  "has no such row (§4 names an EKF as the next step). `optimised` is trajopt's default, the thesis "
  "objective (§3.3.6–3.3.7: coupled symmetry eq. 3.2 "
  "and smoothness eq. 3.5 as printed, the mean absolute error to the three-level reference of "
  "§3.3.7, the trajectory returning to its start, and a quadratic tie to the ZUPT estimate that "
  "stands in for fmincon's starting point; docs/trajopt.md); `optimised from RTS` is the same "
  "objective started from and tied to the smoother's trajectory (`trajopt --init pos_rts`). "
  "`imutraj objective` is the project's "
  "error-model objective (`trajopt --objective imutraj`: five levels, a de-drifted ZUPT-velocity tie "
  "weighted by a drift model), a measured alternative. The optimised rows' thesis columns repeat "
  "the thesis's optimised row.\n")
# The optimised rows cover only the tasks with four phases (and measurements): set ZUPT and
# both objectives side by side on exactly those tasks.
per_task = defaultdict(dict)
for r in rows_of(f"{d}/scores.ndjson"):
    if r.get("row") == "task" and r.get("mae_cm") is not None:
        per_task[(r["input"], r["task"], r["axis"])][r["method"]] = r["mae_cm"]
same = {m: [] for m in ("pos_zupt", "pos_rts", "pos_opt", "pos_opt_rts", "pos_opt_imutraj")}
for a in AXES:
    both = [v for k, v in per_task.items() if k[2] == a and "pos_opt" in v and "pos_zupt" in v]
    for m in same:
        vals = [v[m] for v in both if m in v]
        same[m].append(sum(vals) / len(vals) if vals else None)
n_same = sum(1 for k, v in per_task.items() if k[2] == "x" and "pos_opt" in v and "pos_zupt" in v)
if n_same:
    fmt = lambda xs: " / ".join("n/a" if x is None else f"{x:.2f}" for x in xs)  # noqa: E731
    w(f"\nOn the same {n_same} tasks (those with an optimised estimate), mean absolute error x / y / z: "
      f"ZUPT {fmt(same['pos_zupt'])} cm, "
      + (f"RTS smoother {fmt(same['pos_rts'])} cm, " if any(same['pos_rts']) else "")
      + f"thesis objective {fmt(same['pos_opt'])} cm, "
      + (f"thesis objective from RTS {fmt(same['pos_opt_rts'])} cm, " if any(same['pos_opt_rts']) else "")
      + f"imutraj objective {fmt(same['pos_opt_imutraj'])} cm.\n")
ref_cm = [cm_of(summ, FIELD["min-jerk"], a) for a in AXES]
w("\nThe bare reference (`min-jerk`, the optimiser's prior built from the measurements alone) "
  "scores " + " / ".join(cell(c, 2) for c in ref_cm) + " cm (x / y / z).\n")
if real:
    w("## Per participant\n")
    w("Mean absolute error (cm, x / y / z) over each participant's tasks; `opt tasks` counts the "
      "tasks with an optimised estimate (trajopt needs the task's four phases, and the trial needs "
      "measurements from its siblings).\n")
    import glob
    import os
    four = defaultdict(lambda: [0, 0])
    for seg in glob.glob(f"{d}/recordings/*/segment.json"):
        p = int(os.path.basename(os.path.dirname(seg))[3:6])
        for t in json.load(open(seg)).get("tasks", []):
            four[p][0] += len(t.get("phases", [])) == 4
            four[p][1] += 1
    w("| participant | tasks | with four phases | ZUPT | RTS smoother | opt tasks | optimised | imutraj objective |")
    w("|---|--:|--:|--:|--:|--:|--:|--:|")
    for g in sorted({k[0] for k in summ if k[0] is not None}):
        def per(method):
            n = summ.get((g, method, "x"), {}).get("n_tasks", 0)
            return n, (" / ".join(f"{cm_of(summ, method, a, g)[0]:.2f}" for a in AXES) if n else "–")
        nz, z = per("pos_zupt")
        _, rt = per("pos_rts")
        no, o = per("pos_opt")
        _, oi = per("pos_opt_imutraj")
        f4 = four.get(json.loads(g), [0, 0])
        w(f"| {json.loads(g)} | {nz} | {f4[0]} of {f4[1]} | {z} | {rt} | {no} | {o} | {oi} |")
    w("")
    diag = summaries(f"{d}/diagnosis_by_subject.ndjson")
    floor = summaries(f"{d}/floor_by_subject.ndjson")
    if diag:
        w("## Which stage limits the error\n")
        w("The same recordings and the same pipe, with the simulator's **true phases** in place of "
          "dynamos-segment's (`scripts/reconstruct.sh --true-phases`, `diagnosis/`):\n")
        w("| ZUPT with | x (cm) | y (cm) | z (cm) |")
        w("|---|--:|--:|--:|")
        w("| dynamos-segment's phases (the pipe) | " + " | ".join(cell(cm_of(summ, "pos_zupt", a), 2) for a in AXES) + " |")
        w("| the true phases | " + " | ".join(cell(cm_of(diag, "pos_zupt", a), 2) for a in AXES) + " |")
        if floor:
            w("| the true phases and an ideal sensor (`--noise none`, `floor/`) | "
              + " | ".join(cell(cm_of(floor, "pos_zupt", a), 2) for a in AXES) + " |")
        w("")
    w("How to read it: the phases cost little (true phases ≈ the pipe), the sensor's errors cost "
      "most (the ideal-sensor floor is far lower). They grow with the length of a dynamic phase: a "
      "participant who lifts the cup and drinks in one slow movement has a 5–8 s phase 2, over which "
      "the residual accelerometer bias and the gyroscope's drift integrate twice. A task whose four "
      "phases are not all found has a ZUPT estimate but no optimised one: DynAMoS looks at the "
      "gyroscope only, and a return of the hand that barely turns the forearm stays below its "
      "threshold (the per-participant table counts them).\n")
    w("## Why the numbers differ from the thesis\n")
    w("- The movements are real, but of another cohort (UE-ADL: a 7 cm plastic cup, seated, both "
      "arms) than the thesis's (a bottle at 1.5 forearm lengths, dominant arm). Their range in the "
      "task frame differs, so centimetres compare more fairly than percentages; both are shown.\n"
      "- The phases of a real trial are cut at its grasp, mouth and release speed minima and held "
      "still for about four seconds (the protocol's static periods); the thesis's subjects held "
      "still themselves, with whatever residual motion they had.\n"
      "- The sensor is a model of the thesis's device (docs/imu-sim.md), not the device.\n"
      "- The thesis's body measurements were per-subject means over all of the subject's trials, the "
      "scored one included; here the scored trial is left out.\n")
import os as _os
if _os.path.exists(f"{d}/costs_table.md"):
    w("## The thesis's functional-selection experiment (§3.3.6)\n")
    w("Each functional of eqs. 3.1–3.5 as printed (and the mean absolute error to the three-level "
      "reference) for the mocap trajectory and for ZUPT, per task (`trajopt costs`, "
      "[figures/costs.svg](figures/costs.svg), the thesis's figs. 3.11–3.15). A functional on which "
      "ZUPT is mostly larger than the mocap is one whose minimisation can move ZUPT towards the truth.\n")
    w(open(f"{d}/costs_table.md").read())
if _os.path.exists(f"{d}/outcomes_agreement.md"):
    w("## Clinical outcomes\n")
    w("The drinking task's clinical outcomes per task (`score outcomes`, docs/outcomes.md: movement "
      "time, peak and mean hand speed, time to peak, movement units, SPARC, log dimensionless jerk, "
      "path length, range of motion) from each IMU trajectory and from the mocap reference, and "
      "their Bland–Altman agreement over the cohort (IMU − mocap; "
      "[figures/outcomes_bland_altman.svg](figures/outcomes_bland_altman.svg)). Both sides are cut "
      "by the same (IMU-detected) phases, so movement time agrees by construction. Per recording: "
      "`recordings/<name>/outcomes.ndjson` and `outcomes.csv`, every phase too.\n")
    w(open(f"{d}/outcomes_agreement.md").read())
w("## Final-displacement error\n")
w(final)
w("\n## Figures\n")
for f, what in [("task_trajectory.svg", "reference vs DDI vs ZUPT vs optimised, one task, per axis (thesis fig. 3.17)"),
                ("errors_cm.svg", "per-subject error distributions per method, cm (figs. 3.18–3.20)"),
                ("errors_cm_ddi.svg", "the same for DDI alone (its drift would squash the other boxes)"),
                ("errors_pct.svg", "the same in % of the range of motion (figs. 3.21–3.23)"),
                ("errors_pct_ddi.svg", "DDI in % of the range of motion"),
                ("task_velocity.svg", "velocity of mocap vs ZUPT, one task (fig. 3.24)")]:
    w(f"- [{f}](figures/{f}): {what}" + (" — IMU synthesised from real kinematics" if real else " — simulated"))
w("\nFiles: `scores.ndjson` (one row per task, axis and method), `summary_by_subject.ndjson`, "
  "`recordings/<name>/` (trajectories and each stage's report), `subjects/` (the measurements used), "
  "`score.log` (what was skipped and why).")
open(f"{d}/README.md", "w").write("\n".join(lines) + "\n")
