#!/usr/bin/env python3
"""Robustness suite (issue 10): every streaming tool on a catalogue of bad inputs, fault
scenarios (gaps, saturation, occlusion, singular calibration, missing measurements, missing
phases) and a whole-pipeline "nothing is lost" check.

Valid inputs come from the real pipeline on a small simulated recording (imu-sim r2g, one
subject, one trial, three tasks, seed 5) and a calibration session (imu-sim calib, seed 5).

1. Catalogue: each case mutates one line of a tool's valid input (a line inside a task,
   where the mutated field is required) and checks the exact exit status and that the first
   stderr line starts with `tool: <stdin>:<line>: `. Also: empty input, a closed downstream
   pipe (status 0, nothing on stderr), blank lines (skipped, still counted), and bad lines in
   the files named by flags (vicon-align --mocap).
2. Scenarios: what each tool must do with a fault (see SCENARIOS in docs/robustness.md).
3. Nothing is lost: on a clean and on a faulty recording (dropped packets + saturation),
   records out = records in at every stage (vicon-align: one record per mocap frame inside
   the overlap, the rest accounted for in its report); every input field passes through
   unchanged and in order; every task a stage skips is named on stderr and in its report;
   score writes rows or a `skipped` row for every (task, method).

Usage: scripts/robustness.py [--bin target/debug] [--work DIR] [--markdown FILE]
Prints one line per check and a closing `robustness: N passed, N failed`; exit status 1
when any check fails. A check listed in KNOWN is a tool defect already reported to the
lead: it is printed as `FAIL (known: …)` and still counts as failed. Python standard library
only.
"""

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile

HUGE = 17 << 20  # longer than the readers' 16 MiB line limit

# Tool defects found by this suite and reported to the lead (issue 10 report). They stay
# failures until the tool is fixed; this table only annotates the output.
KNOWN = {

}


class Results:
    def __init__(self):
        self.passed = 0
        self.failed = 0
        self.rows = []  # (section, tool, case, status, ok, message)

    def add(self, section, tool, case, ok, msg, status=""):
        self.passed += bool(ok)
        self.failed += not ok
        tag = "ok  " if ok else "FAIL"
        if not ok and (tool, case) in KNOWN:
            tag = f"FAIL (known: {KNOWN[(tool, case)]})"
        print(f"{tag} {tool:16} {case:34} {msg}", flush=True)
        self.rows.append((section, tool, case, status, ok, msg))


def run(cmd, stdin_bytes, cwd):
    p = subprocess.run(cmd, input=stdin_bytes, capture_output=True, cwd=cwd, timeout=300)
    return p.returncode, p.stdout, p.stderr.decode("utf-8", "replace")


def lines_of(path):
    with open(path, "rb") as f:
        return [ln for ln in f.read().split(b"\n") if ln.strip()]


def join(lines, terminate=True):
    data = b"\n".join(lines)
    return data + b"\n" if terminate else data


def dumps(obj):
    return json.dumps(obj, separators=(",", ":")).encode()


def mutate_field(line, key, value_text):
    obj = json.loads(line)
    if value_text is None:
        obj.pop(key, None)
        return dumps(obj)
    obj[key] = "__PLACEHOLDER__"
    s = json.dumps(obj, separators=(",", ":"))
    return s.replace('"__PLACEHOLDER__"', value_text).encode()


def first_line(stderr):
    """The first stderr line that is not a warning: a tool may warn before it fails or
    skips (zupt names doubtful tasks, docs/zupt.md "Residual check"), and the error is
    what these checks judge."""
    lines = [ln for ln in stderr.strip().splitlines()
             if ": warning: " not in ln and ": doubtful: " not in ln]
    return lines[0] if lines else (stderr.strip().splitlines() or [""])[0]


def panicked(status, stderr):
    return status == 101 or "panicked" in stderr or "internal error" in stderr


def check_error(tool, status, stderr, want_status, where):
    """Exit status `want_status` and a first stderr line `tool: <where>: …`."""
    if panicked(status, stderr):
        return False, f"panicked: {first_line(stderr)!r}"
    if status != want_status:
        return False, f"status {status}, want {want_status}; stderr {first_line(stderr)!r}"
    first = first_line(stderr)
    if where is not None and not first.startswith(f"{tool}: {where}: "):
        return False, f"stderr {first!r} does not start with `{tool}: {where}: `"
    if where is None and not first.startswith(f"{tool}: "):
        return False, f"stderr {first!r} lacks the `{tool}: ` prefix"
    return True, first


def site_of(lines, key, in_task):
    """1-based line, a few lines into the first run of lines whose `key` is non-null (and
    whose `task` is non-null when in_task): there the field is required."""
    for i, ln in enumerate(lines):
        o = json.loads(ln)
        if o.get(key) is not None and (not in_task or o.get("task") is not None):
            return i + 6
    raise SystemExit(f"setup: no line with a non-null `{key}`")


def catalogue(tool, lines):
    """(case, stdin bytes, expected status, expected line, nullable): `nullable` marks a
    missing field the schema lets a tool treat as null (skip the task, say so)."""
    k = tool["key"]
    n = len(lines)
    s = site_of(lines, k, tool.get("in_task", False))
    t_prev = json.loads(lines[s - 2])["t"]
    t_before = json.loads(lines[s - 3])["t"]
    out = []

    def with_line(i, new):
        v = list(lines)
        v[i - 1] = new
        return join(v)

    line = lines[s - 1]
    out.append(("non-JSON line", with_line(s, b"this is not json"), 1, s, False))
    out.append(("JSON but not an object", with_line(s, b"[1,2,3]"), 1, s, False))
    out.append(("NaN literal", with_line(s, line.replace(b'"t":', b'"nan":NaN,"t":', 1)), 1, s, False))
    out.append(("Infinity literal", with_line(s, mutate_field(line, k, "[Infinity,0,0]")), 1, s, False))
    out.append((f"`{k}` out of range (1e999)", with_line(s, mutate_field(line, k, "[1e999,0,0]")), 1, s, False))
    out.append((f"missing `{k}`", with_line(s, mutate_field(line, k, None)), 1, s, tool.get("nullable", False)))
    out.append((f"mistyped `{k}` (string)", with_line(s, mutate_field(line, k, '"x"')), 1, s, False))
    out.append((f"`{k}` of wrong length [1,2]", with_line(s, mutate_field(line, k, "[1,2]")), 1, s, False))
    out.append((f"`{k}` holding a string", with_line(s, mutate_field(line, k, '[1,"2",3]')), 1, s, False))
    out.append(("duplicated timestamp", with_line(s, mutate_field(line, "t", json.dumps(t_prev))), 1, s, False))
    out.append(("time going back", with_line(s, mutate_field(line, "t", json.dumps(t_before))), 1, s, False))
    out.append(("missing `t`", with_line(s, mutate_field(line, "t", None)), 1, s, False))
    out.append(("`t` a string", with_line(s, mutate_field(line, "t", '"0.5"')), 1, s, False))
    out.append(("huge line (17 MiB)", with_line(s, b'{"t":' + b"1" * HUGE + b"}"), 1, s, False))
    out.append(("truncated last line", join(lines[:-1] + [lines[-1][: len(lines[-1]) // 2]], terminate=False), 1, n, False))
    out.append(("not UTF-8", with_line(s, line.replace(b'"t"', b'"\xff"', 1)), 1, s, False))
    v = list(lines)
    v.insert(s - 3, b"")
    v[s] = b"this is not json"  # old line s, now line s+1 after the blank line
    out.append(("blank line, then a bad line", join(v), 1, s + 1, False))
    return out


def trajopt_cmd(b):
    """`trajopt` (top-level run) or `trajopt run` (older interface), whichever this build has."""
    h = subprocess.run([b("trajopt"), "--help"], capture_output=True).stdout.decode()
    has_run = any(ln.split()[:1] == ["run"] for ln in h.splitlines() if ln.startswith("  "))
    return [b("trajopt"), "run"] if has_run else [b("trajopt")]


def setup(b, work):
    """Simulate, calibrate and run the pipeline stage by stage; return the tool table."""
    sim = os.path.join(work, "sim")
    stages = os.path.join(work, "stages")
    os.makedirs(stages, exist_ok=True)
    if not os.path.isdir(sim):
        subprocess.run([b("imu-sim"), "r2g", "--subjects", "1", "--trials", "1", "--tasks", "3",
                        "--seed", "5", "--out", sim], check=True, capture_output=True)
    calib = os.path.join(work, "calib")
    if not os.path.isdir(calib):
        subprocess.run([b("imu-sim"), "calib", "--seed", "5", "--out", calib], check=True, capture_output=True)
    rec = os.path.join(sim, "s01_t1")
    cal = os.path.join(work, "cal.json")
    with open(os.path.join(calib, "imu.ndjson"), "rb") as fi:
        subprocess.run([b("imu-calibrate"), "fit", "--out", cal], stdin=fi, check=True, capture_output=True)
    env = {"rec": rec, "cal": cal, "work": work, "stages": stages,
           "mocap": os.path.join(rec, "mocap.ndjson"), "subject": os.path.join(rec, "subject.json")}
    pipeline = [
        dict(name="imu-calibrate", cmd=[b("imu-calibrate"), "apply", "--cal", cal], key="acc",
             src=os.path.join(rec, "imu.ndjson")),
        dict(name="vicon-align", cmd=[b("vicon-align"), "--mocap", env["mocap"]], key="gyr"),
        dict(name="dynamos-segment", cmd=[b("dynamos-segment"), "--tasks", "3"], key="gyr"),
        dict(name="orient", cmd=[b("orient")], key="acc", in_task=True),
        dict(name="zupt", cmd=[b("zupt")], key="acc_free", in_task=True, nullable=True),
        dict(name="trajopt", cmd=trajopt_cmd(b) + ["--subject", env["subject"]], key="pos_zupt",
             in_task=True, nullable=True),
        dict(name="score", cmd=[b("score"), "--ref", "ref_task", "--est", "pos_zupt"], key="pos_zupt",
             in_task=True, nullable=True),
    ]
    prev = None
    for tool in pipeline:
        src = tool.pop("src", None) or prev
        tool["input"] = os.path.join(stages, tool["name"] + ".in.ndjson")
        shutil.copyfile(src, tool["input"])
        nxt = os.path.join(stages, tool["name"] + ".out.ndjson")
        with open(src, "rb") as fi, open(nxt, "wb") as fo:
            p = subprocess.run(tool["cmd"], stdin=fi, stdout=fo, stderr=subprocess.PIPE)
        if p.returncode != 0:
            raise SystemExit(f"setup: {tool['name']} failed on its valid input: {p.stderr.decode()}")
        prev = nxt
    # imu-calibrate fit reads a stream too (its output is a file, not a stream).
    fit = dict(name="imu-calibrate", label="imu-calibrate fit", key="acc", pipe=False,
               cmd=[b("imu-calibrate"), "fit", "--out", os.path.join(work, "fit-out.json")],
               input=os.path.join(calib, "imu.ndjson"))
    return [fit] + pipeline, env


# ---------------------------------------------------------------------------------------
# 1. Catalogue of bad lines, empty input, closed pipe


def run_catalogue(res, tools, work):
    for tool in tools:
        lines = lines_of(tool["input"])
        name = tool["name"]
        label = tool.get("label", name)
        for case, data, want_status, want_line, nullable in catalogue(tool, lines):
            status, _, stderr = run(tool["cmd"], data, work)
            ok, msg = check_error(name, status, stderr, want_status, f"<stdin>:{want_line}")
            if not ok and nullable and status == 0 and not panicked(status, stderr):
                # Treated as null (schema): acceptable when the skip is announced on stderr.
                named = f":{want_line}:" in stderr or f"line {want_line}" in stderr
                ok = "skipped" in stderr
                msg = ("treated as null, task skipped" + (" (line named): " if named else " (line not named): ")
                       if ok else "silently accepted: ") + first_line(stderr)
            res.add("catalogue", label, case, ok, msg, status)
        # Empty input: an empty stream out (status 0), or a clear message (status 1).
        status, out, stderr = run(tool["cmd"], b"", work)
        if status == 0:
            ok = out == b"" or tool.get("pipe") is False or name == "score"
            msg = f"exit 0, {len(out)} bytes out" + (f"; {first_line(stderr)}" if stderr.strip() else "")
        else:
            ok, msg = check_error(name, status, stderr, 1, None)
        res.add("catalogue", label, "empty input", ok, msg, status)
        # Only blank lines: the same as empty, never a panic.
        status2, _, stderr2 = run(tool["cmd"], b"\n\n\n", work)
        ok = status2 == status and not panicked(status2, stderr2)
        res.add("catalogue", label, "only blank lines", ok, f"exit {status2} (empty input: {status})", status2)
        if tool.get("pipe") is False:
            continue
        # Closed downstream pipe: status 0, nothing on stderr.
        with open(tool["input"], "rb") as fi:
            data = fi.read()
        p = subprocess.run(["bash", "-c", 'set -o pipefail; "$@" | head -c 1 >/dev/null', "_"] + tool["cmd"],
                           input=data, capture_output=True, cwd=work)
        ok = p.returncode == 0 and p.stderr == b""
        res.add("catalogue", label, "closed downstream pipe (head -c 1)", ok,
                f"exit {p.returncode}" + (f", stderr {p.stderr.decode()[:100]!r}" if p.stderr else ", quiet"),
                p.returncode)


def run_mocap_file_cases(res, b, env, work):
    """Bad lines in the file named by --mocap name that file and its line."""
    src = os.path.join(env["stages"], "vicon-align.in.ndjson")
    with open(src, "rb") as f:
        imu = f.read()
    mlines = lines_of(env["mocap"])
    s = 40
    line = mlines[s - 1]
    obj = json.loads(line)
    t_before = json.loads(mlines[s - 3])["t"]
    cases = [
        ("mocap: non-JSON line", b"{not json"),
        ("mocap: time going back", mutate_field(line, "t", json.dumps(t_before))),
        ("mocap: missing `t`", mutate_field(line, "t", None)),
        ("mocap: `markers` mistyped", mutate_field(line, "markers", "5")),
        ("mocap: marker of wrong length", dumps({**obj, "markers": {**obj["markers"], "O": [1, 2]}})),
        ("mocap: marker holding a string", dumps({**obj, "markers": {**obj["markers"], "X": [1, "a", 2]}})),
        ("mocap: huge line (17 MiB)", b'{"t":' + b"1" * HUGE + b"}"),
    ]
    path = os.path.join(work, "mocap-bad.ndjson")
    for case, new in cases:
        v = list(mlines)
        v[s - 1] = new
        with open(path, "wb") as f:
            f.write(join(v))
        status, _, stderr = run([b("vicon-align"), "--mocap", path], imu, work)
        ok, msg = check_error("vicon-align", status, stderr, 1, f"{path}:{s}")
        res.add("catalogue", "vicon-align", case, ok, msg.replace(work + "/", ""), status)
    with open(path, "wb") as f:
        f.write(b"")
    status, _, stderr = run([b("vicon-align"), "--mocap", path], imu, work)
    ok, msg = check_error("vicon-align", status, stderr, 1, path)
    res.add("catalogue", "vicon-align", "mocap: empty file", ok, msg.replace(work + "/", ""), status)


# ---------------------------------------------------------------------------------------
# 2. Fault scenarios


def write_lines(path, objs):
    with open(path, "wb") as f:
        for o in objs:
            f.write(dumps(o) + b"\n")


def load_objs(path):
    return [json.loads(ln) for ln in lines_of(path)]


def task_span(objs, task):
    idx = [i for i, o in enumerate(objs) if o.get("task") == task]
    return idx[0], idx[-1]


def run_scenarios(res, b, env, work):
    stages = env["stages"]
    rec = env["rec"]

    # Gap in t (0.5 s, dropped packets without a `gap` flag), inside task 2, given
    # directly to each stage. Integrating tools must skip task 2 and name the gap's line;
    # vicon-align must flag it; dynamos-segment must at least say so.
    for name in ["vicon-align", "dynamos-segment", "orient", "zupt", "trajopt"]:
        objs = load_objs(os.path.join(stages, name + ".in.ndjson"))
        if name == "vicon-align":
            lo, hi = 50.0, 50.5  # IMU clock; task 2 is at about 46–57 s on the mocap clock
        else:
            a, z = task_span(objs, 2) if "task" in objs[0] else task_span(load_objs(os.path.join(stages, "orient.in.ndjson")), 2)
            lo = objs[(a + z) // 2]["t"]
            hi = lo + 0.5
        kept = [o for o in objs if not (lo < o["t"] < hi)]
        gap_line = next(i + 1 for i, o in enumerate(kept) if o["t"] >= hi)
        path = os.path.join(work, f"tgap-{name}.ndjson")
        write_lines(path, kept)
        cmd = dict((t["name"], t["cmd"]) for t in TOOLS)[name]
        report = os.path.join(work, f"tgap-{name}.report.json")
        with open(path, "rb") as f:
            status, out, stderr = run(cmd + ["--report", report] if name != "trajopt" else
                                      cmd + ["--report", report], f.read(), work)
        case = "gap in t (0.5 s)"
        nout = len([ln for ln in out.split(b"\n") if ln.strip()])
        if panicked(status, stderr) or status != 0:
            res.add("scenario", name, case, False, f"status {status}: {first_line(stderr)}", status)
            continue
        rep = json.load(open(report)) if os.path.exists(report) else {}
        if name != "vicon-align" and nout != len(kept):
            res.add("scenario", name, case, False, f"{nout} records out of {len(kept)}", status)
            continue
        if name == "vicon-align":
            flagged = sum(1 for ln in out.split(b"\n") if b'"gap":true' in ln)
            ok = rep.get("imu_gaps") == 1 and flagged > 0
            res.add("scenario", name, case, ok, f"imu_gaps {rep.get('imu_gaps')}, {flagged} frames with gap: true", status)
        elif name == "dynamos-segment":
            ok = f":{gap_line}" in stderr or f"line {gap_line}" in stderr
            res.add("scenario", name, case, ok,
                    first_line(stderr) if stderr.strip() else f"exit 0, no message (gap at line {gap_line})", status)
        else:
            skipped = [t for t in rep.get("tasks", []) if t.get("task") == 2 and t.get("skipped")]
            named = "task 2" in stderr and (f"line {gap_line}" in stderr or f":{gap_line}:" in stderr)
            ok = bool(skipped) and named
            res.add("scenario", name, case, ok, first_line(stderr) or "no message", status)

    # Saturation (`sat: true`, as imu-calibrate --full-scale-* and vicon-align write it) on
    # a few samples inside task 2, given directly to each integrating stage: task 2 is
    # skipped at the first saturated sample's line, named on stderr and in the report, the
    # other tasks are integrated; --allow-saturated integrates task 2 again.
    for name in ["orient", "zupt", "trajopt"]:
        objs = load_objs(os.path.join(stages, name + ".in.ndjson"))
        a, z = task_span(objs, 2)
        first_sat = (a + z) // 2
        v = [{**o, "sat": first_sat <= i < first_sat + 5} for i, o in enumerate(objs)]
        sat_line = first_sat + 1
        path = os.path.join(work, f"sat-{name}.ndjson")
        write_lines(path, v)
        cmd = dict((t["name"], t["cmd"]) for t in TOOLS)[name]
        report = os.path.join(work, f"sat-{name}.report.json")
        with open(path, "rb") as f:
            data = f.read()
        status, out, stderr = run(cmd + ["--report", report], data, work)
        case = "saturated samples in task 2"
        if panicked(status, stderr) or status != 0:
            res.add("scenario", name, case, False, f"status {status}: {first_line(stderr)}", status)
            continue
        rep = json.load(open(report))
        outo = [json.loads(ln) for ln in out.split(b"\n") if ln.strip()]
        field = {"orient": "acc_free", "zupt": "pos_zupt", "trajopt": "pos_opt"}[name]
        skipped = sorted(t["task"] for t in rep.get("tasks", []) if t.get("skipped"))
        msg_ok = first_line(stderr).startswith(f"{name}: <stdin>:{sat_line}: task 2 skipped: ") and "saturated" in first_line(stderr)
        nulls = all(o.get(field) is None for o in outo if o.get("task") == 2)
        others = all(o.get(field) is not None for o in outo if o.get("task") in (1, 3))
        ok = msg_ok and skipped == [2] and nulls and others and len(outo) == len(v)
        detail = "" if ok else f" [skipped {skipped}, task 2 null {nulls}, tasks 1, 3 computed {others}, {len(outo)}/{len(v)} records]"
        res.add("scenario", name, case, ok, first_line(stderr) + detail, status)
        status, out, stderr = run(cmd + ["--allow-saturated", "--report", report], data, work)
        rep = json.load(open(report)) if status == 0 else {}
        outo = [json.loads(ln) for ln in out.split(b"\n") if ln.strip()]
        ok = (status == 0 and not any(t.get("skipped") for t in rep.get("tasks", []))
              and all(o.get(field) is not None for o in outo if o.get("task") in (1, 2, 3)))
        res.add("scenario", name, "saturated, --allow-saturated", ok,
                f"exit {status}, no task skipped, {field} computed in every task" if ok else
                f"exit {status}: {first_line(stderr)}", status)

    # Whole-recording occlusion: every marker null in every frame.
    mocap = load_objs(env["mocap"])
    path = os.path.join(work, "mocap-all-null.ndjson")
    write_lines(path, [{**o, "markers": {k: None for k in o["markers"]}} for o in mocap])
    with open(os.path.join(stages, "vicon-align.in.ndjson"), "rb") as f:
        status, _, stderr = run([b("vicon-align"), "--mocap", path], f.read(), work)
    ok, msg = check_error("vicon-align", status, stderr, 1, path)
    res.add("scenario", "vicon-align", "markers null for the whole recording", ok, msg.replace(work + "/", ""), status)

    # One cluster marker never visible (the other two are).
    path = os.path.join(work, "mocap-no-Y.ndjson")
    write_lines(path, [{**o, "markers": {**o["markers"], "Y": None}} for o in mocap])
    with open(os.path.join(stages, "vicon-align.in.ndjson"), "rb") as f:
        status, _, stderr = run([b("vicon-align"), "--mocap", path], f.read(), work)
    ok, msg = check_error("vicon-align", status, stderr, 1, path)
    res.add("scenario", "vicon-align", "marker Y never visible", ok, msg.replace(work + "/", ""), status)

    # Calibration files that do not invert, or are not calibrations.
    cal = json.load(open(env["cal"]))
    with open(os.path.join(stages, "imu-calibrate.in.ndjson"), "rb") as f:
        imu = f.read()
    variants = []
    c = json.loads(json.dumps(cal))
    c["acc"]["matrix"] = [[1, 0, 0], [0, 1, 0], [0, 0, 0]]
    variants.append(("singular acc.matrix (zero row)", c))
    c = json.loads(json.dumps(cal))
    c["gyr"]["matrix"] = [[1, 2, 3], [2, 4, 6], [0, 0, 1]]
    variants.append(("singular gyr.matrix (rank 2)", c))
    c = json.loads(json.dumps(cal))
    c["acc"]["matrix"] = [[1, 0], [0, 1]]
    variants.append(("acc.matrix 2×2", c))
    c = json.loads(json.dumps(cal))
    del c["gyr"]["bias"]
    variants.append(("missing gyr.bias", c))
    variants.append(("not a calibration ({})", {}))
    c = json.loads(json.dumps(cal))
    c["gyr"]["g_sensitivity"] = [[1e308, 0, 0], [0, 0, 0], [0, 0, 0]]
    variants.append(("implausible: g-sensitivity 1e308", c))
    c = json.loads(json.dumps(cal))
    c["acc"]["matrix"] = [[x * 9.81 for x in row] for row in c["acc"]["matrix"]]
    variants.append(("implausible: acc.matrix in g (×9.81)", c))
    c = json.loads(json.dumps(cal))
    c["gyr"]["bias"] = [0.0, 0.0, 35.0]
    variants.append(("implausible: gyr.bias 35 rad/s (deg/s?)", c))
    c = json.loads(json.dumps(cal))
    c["acc"]["matrix"] = [c["acc"]["matrix"][1], c["acc"]["matrix"][0], c["acc"]["matrix"][2]]
    variants.append(("implausible: acc axes x, y swapped", c))
    for case, c in variants:
        path = os.path.join(work, "cal-bad.json")
        json.dump(c, open(path, "w"))
        status, out, stderr = run([b("imu-calibrate"), "apply", "--cal", path], imu, work)
        ok, msg = check_error("imu-calibrate", status, stderr, 1, path)
        ok = ok and out == b""
        res.add("scenario", "imu-calibrate", f"calibration: {case}", ok, msg.replace(work + "/", ""), status)
    path = os.path.join(work, "cal-trunc.json")
    open(path, "w").write(json.dumps(cal)[:50])
    status, _, stderr = run([b("imu-calibrate"), "apply", "--cal", path], imu, work)
    ok, msg = check_error("imu-calibrate", status, stderr, 1, f"{path}:1")
    res.add("scenario", "imu-calibrate", "calibration: truncated JSON", ok, msg.replace(work + "/", ""), status)

    # Subject files with missing or bad measurements.
    subj = json.load(open(env["subject"]))
    with open(os.path.join(stages, "trajopt.in.ndjson"), "rb") as f:
        tin = f.read()
    for case, s in [("missing h3", {k: v for k, v in subj.items() if k != "h3"}),
                    ("h1 a string", {**subj, "h1": "0.3"}),
                    ("h2 null", {**subj, "h2": None}),
                    ("not an object", [0.3, 0.2, 0.3])]:
        path = os.path.join(work, "subject-bad.json")
        json.dump(s, open(path, "w"))
        status, out, stderr = run(trajopt_cmd(b) + ["--subject", path], tin, work)
        ok, msg = check_error("trajopt", status, stderr, 1, path)
        ok = ok and out == b""
        res.add("scenario", "trajopt", f"subject file: {case}", ok, msg.replace(work + "/", ""), status)

    # A task with fewer than four phases.
    # (a) trajopt: phase 3 of task 2 relabelled static → task 2 skipped, named, others solved.
    objs = load_objs(os.path.join(stages, "trajopt.in.ndjson"))
    v = [{**o, "phase": 0} if o.get("task") == 2 and o.get("phase") == 3 else o for o in objs]
    path = os.path.join(work, "three-phases.ndjson")
    write_lines(path, v)
    report = os.path.join(work, "three-phases.report.json")
    with open(path, "rb") as f:
        status, out, stderr = run(trajopt_cmd(b) + ["--subject", env["subject"], "--report", report], f.read(), work)
    first2 = next(i + 1 for i, o in enumerate(v) if o.get("task") == 2)
    ok = status == 0 and stderr.startswith(f"trajopt: <stdin>:{first2}: task 2 skipped")
    rep = json.load(open(report)) if status == 0 else {}
    tasks = {t["task"]: t for t in rep.get("tasks", [])}
    ok = ok and tasks.get(2, {}).get("skipped") and not tasks.get(1, {}).get("skipped") and not tasks.get(3, {}).get("skipped")
    outo = [json.loads(ln) for ln in out.split(b"\n") if ln.strip()]
    ok = ok and len(outo) == len(v) and all(o.get("pos_opt") is None for o in outo if o.get("task") == 2)
    res.add("scenario", "trajopt", "task with three phases", bool(ok), first_line(stderr), status)
    # (b) dynamos-segment: the gyroscope flat through phase 3 of task 2 → fewer than four
    # phases reported (stderr and report), never padded; records out = in. The split then
    # holds a one-phase "task" far shorter than the others, which dynamos-segment refuses
    # without --force-tasks (issue 19); with it, the labels and the warnings as before.
    meta = json.load(open(os.path.join(rec, "meta.json")))
    on, off = meta["tasks"][1]["phases"][2]
    objs = load_objs(os.path.join(stages, "dynamos-segment.in.ndjson"))
    v = [{**o, "gyr": [0.0, 0.0, 0.0]} if on - 0.2 <= o["t"] <= off + 0.2 else o for o in objs]
    path = os.path.join(work, "flat-phase.ndjson")
    write_lines(path, v)
    report = os.path.join(work, "flat-phase.report.json")
    with open(path, "rb") as f:
        status, out, stderr = run([b("dynamos-segment"), "--tasks", "3", "--force-tasks", "--report", report],
                                  f.read(), work)
    rep = json.load(open(report)) if status == 0 else {}
    nout = len([ln for ln in out.split(b"\n") if ln.strip()])
    inc = rep.get("incomplete_tasks", [])
    ok = status == 0 and nout == len(v) and inc and "fewer than four" in stderr
    res.add("scenario", "dynamos-segment", "a phase missing (flat gyroscope)", bool(ok),
            f"incomplete_tasks {inc}; {first_line(stderr)}", status)

    # Saturation: accelerometer x at +16 g for 0.1 s, gyroscope z at −2000 dps for 0.05 s.
    objs = load_objs(os.path.join(rec, "imu.ndjson"))
    n_sat = 0
    v = []
    for o in objs:
        o = dict(o)
        if 50.0 <= o["t"] < 50.1:
            o["acc"] = [16 * 9.81, o["acc"][1], o["acc"][2]]
            n_sat += 1
        elif 51.0 <= o["t"] < 51.05:
            o["gyr"] = [o["gyr"][0], o["gyr"][1], -2000 * 3.141592653589793 / 180]
            n_sat += 1
        v.append(o)
    path = os.path.join(work, "imu-sat.ndjson")
    write_lines(path, v)
    report = os.path.join(work, "sat.report.json")
    with open(path, "rb") as f:
        status, out, stderr = run([b("imu-calibrate"), "apply", "--cal", env["cal"], "--full-scale-acc", "16",
                                   "--full-scale-gyr", "2000", "--report", report], f.read(), work)
    flagged = sum(1 for ln in out.split(b"\n") if b'"sat":true' in ln)
    rep = json.load(open(report)) if status == 0 else {}
    ok = status == 0 and flagged == n_sat and rep.get("saturated") == n_sat
    res.add("scenario", "imu-calibrate", "saturation (field and report)", ok,
            f"{flagged} samples with sat: true, report {rep.get('saturated')}, want {n_sat}", status)
    calsat = os.path.join(work, "imu-sat.cal.ndjson")
    open(calsat, "wb").write(out)
    report = os.path.join(work, "sat.align.json")
    with open(calsat, "rb") as f:
        status, out, stderr = run([b("vicon-align"), "--mocap", env["mocap"], "--report", report], f.read(), work)
    flagged = sum(1 for ln in out.split(b"\n") if b'"sat":true' in ln)
    rep = json.load(open(report)) if status == 0 else {}
    ok = status == 0 and flagged > 0 and rep.get("sat_frames") == flagged
    res.add("scenario", "vicon-align", "saturation carried to mocap frames", ok,
            f"{flagged} frames with sat: true, report sat_frames {rep.get('sat_frames')}", status)


# ---------------------------------------------------------------------------------------
# 3. Nothing is lost: the whole pipeline, stage by stage


def check_appends(name, lin, lout):
    """Each output line is its input line with fields appended (all fields through, same
    text, same order)."""
    for i, (a, z) in enumerate(zip(lin, lout)):
        if not (z.startswith(a[:-1]) and a.endswith(b"}")):
            return f"line {i + 1}: input fields not passed through unchanged"
    return None


def check_calibrate(lin, lout):
    owned = {"acc", "gyr", "mag", "sat"}
    for i, (a, z) in enumerate(zip(lin, lout)):
        oa, oz = json.loads(a), json.loads(z)
        ka = [k for k in oa]
        kz = [k for k in oz if k in oa]
        if ka != kz or any(oa[k] != oz[k] for k in oa if k not in owned):
            return f"line {i + 1}: fields changed or reordered"
    return None


def pipeline_lost(res, b, env, work, label, imu_path, expect=None):
    """Run the pipeline stage by stage on imu_path; check counts, pass-through and that
    every skipped task is named on stderr and in the report. `expect`: task → words one of
    which the skip reason must contain, for the tasks orient, zupt and trajopt must skip
    (none when None); score must then write a `skipped` row for each of them."""
    expect = expect or {}
    d = os.path.join(work, "lost-" + label)
    os.makedirs(d, exist_ok=True)
    stages = [
        ("imu-calibrate", [b("imu-calibrate"), "apply", "--cal", env["cal"], "--full-scale-acc", "16",
                           "--full-scale-gyr", "2000"]),
        ("vicon-align", [b("vicon-align"), "--mocap", env["mocap"]]),
        ("dynamos-segment", [b("dynamos-segment"), "--tasks", "3"]),
        ("orient", [b("orient")]),
        ("zupt", [b("zupt")]),
        ("trajopt", trajopt_cmd(b) + ["--subject", env["subject"]]),
    ]
    src = imu_path
    mocap_n = len(lines_of(env["mocap"]))
    case = f"records out = in ({label})"
    for name, cmd in stages:
        out = os.path.join(d, name + ".ndjson")
        report = os.path.join(d, name + ".json")
        with open(src, "rb") as fi, open(out, "wb") as fo:
            p = subprocess.run(cmd + ["--report", report], stdin=fi, stdout=fo, stderr=subprocess.PIPE)
        stderr = p.stderr.decode("utf-8", "replace")
        if p.returncode != 0:
            res.add("lost", name, case, False, f"status {p.returncode}: {first_line(stderr)}", p.returncode)
            return
        lin, lout = lines_of(src), lines_of(out)
        rep = json.load(open(report))
        problems = []
        if name == "vicon-align":
            want = rep["frames_in"] - rep["dropped_before"]["frames"] - rep["dropped_after"]["frames"]
            if rep["frames_in"] != mocap_n:
                problems.append(f"report frames_in {rep['frames_in']} != {mocap_n} mocap lines")
            if rep["imu_records_in"] != len(lin):
                problems.append(f"report imu_records_in {rep['imu_records_in']} != {len(lin)}")
            if len(lout) != want or rep["frames_out"] != len(lout):
                problems.append(f"{len(lout)} frames out, report frames_out {rep['frames_out']}, want {want}")
            msg = (f"{len(lin)} IMU records, {mocap_n} mocap frames in → {len(lout)} out "
                   f"(dropped {rep['dropped_before']['frames']} before, {rep['dropped_after']['frames']} after the overlap)")
        else:
            if len(lout) != len(lin):
                problems.append(f"{len(lout)} records out of {len(lin)}")
            bad = check_calibrate(lin, lout) if name == "imu-calibrate" else check_appends(name, lin, lout)
            if bad:
                problems.append(bad)
            recs = rep.get("records", rep.get("samples"))
            if recs is not None and recs != len(lin):
                problems.append(f"report says {recs} records")
            msg = f"{len(lin)} in → {len(lout)} out"
        # Skipped tasks: named on stderr and in the report.
        skipped = [t["task"] for t in rep.get("tasks", []) if isinstance(t, dict) and t.get("skipped")]
        for k in skipped:
            if f"task {k}" not in stderr:
                problems.append(f"task {k} skipped in the report but not named on stderr")
        for ln in stderr.splitlines():
            if "skipped" in ln and "task " in ln:
                k = int(ln.split("task ", 1)[1].split()[0].rstrip(":,"))
                if k not in skipped:
                    problems.append(f"stderr names task {k} skipped, the report does not")
        if name in ("orient", "zupt", "trajopt"):
            if sorted(skipped) != sorted(expect):
                problems.append(f"skipped tasks {skipped}, want {sorted(expect)}")
            reasons = {t["task"]: t.get("skipped") or "" for t in rep.get("tasks", []) if isinstance(t, dict)}
            for k, words in expect.items():
                if not any(w in reasons.get(k, "") for w in words):
                    problems.append(f"task {k} skipped for {reasons.get(k)!r}, want {' or '.join(words)}")
        if skipped:
            msg += f"; skipped tasks {skipped} (stderr and report: " + "; ".join(
                f"{t['task']}: {t['skipped'].split(' (')[0]}" for t in rep["tasks"] if t.get("skipped")) + ")"
        res.add("lost", name, case, not problems, "; ".join(problems) or msg, p.returncode)
        src = out
    # score: rows or a `skipped` row for every (task, method).
    est = ["pos_ddi", "pos_zupt", "pos_mj", "pos_opt"]
    cmd = [b("score"), "--ref", "ref_task"] + sum((["--est", e] for e in est), []) + [src]
    p = subprocess.run(cmd, capture_output=True)
    rows = [json.loads(ln) for ln in p.stdout.split(b"\n") if ln.strip()]
    tasks = sorted({o["task"] for o in load_objs(src) if o.get("task") is not None})
    problems = []
    for k in tasks:
        for e in est:
            have = [r for r in rows if r.get("task") == k and r.get("method") == e]
            axes = sorted(r["axis"] for r in have if r["row"] == "task" and r["axis"] in ("x", "y", "z"))
            skip = [r for r in have if r["row"] == "skipped"]
            if not (axes == ["x", "y", "z"] and not skip) and not (len(skip) == 1 and not axes):
                problems.append(f"task {k} {e}: {len(axes)} axis rows, {len(skip)} skipped rows")
    for k in expect:
        for e in est:
            if not any(r.get("task") == k and r.get("method") == e and r["row"] == "skipped" for r in rows):
                problems.append(f"task {k} {e}: no `skipped` row")
    nskip = sum(r["row"] == "skipped" for r in rows)
    if nskip and "skipped" not in p.stderr.decode():
        problems.append("skipped rows not announced on stderr")
    ok = p.returncode == 0 and not problems
    res.add("lost", "score", case, ok, "; ".join(problems) or
            f"{len(tasks)} tasks × {len(est)} methods: {len(rows) - nskip} axis rows, {nskip} skipped rows", p.returncode)


def run_lost(res, b, env, work):
    pipeline_lost(res, b, env, work, "clean", os.path.join(env["rec"], "imu.ndjson"))
    # Faulty: dropped packets (0.5 s) inside task 2 and a saturation burst (accelerometer x
    # at +16 g, gyroscope z at -2000 °/s, 0.1 s) inside task 3, on the IMU clock. The task
    # times come from the clean run (mocap clock) and vicon-align's delay (t_mocap = t_imu +
    # delay).
    clean = os.path.join(work, "lost-clean")
    seg = load_objs(os.path.join(clean, "dynamos-segment.ndjson"))
    delay = json.load(open(os.path.join(clean, "vicon-align.json")))["delay_s"]
    mid = {}
    for k in (2, 3):
        a, z = task_span(seg, k)
        mid[k] = 0.5 * (seg[a]["t"] + seg[z]["t"]) - delay
    objs = load_objs(os.path.join(env["rec"], "imu.ndjson"))
    v = []
    for o in objs:
        if mid[2] < o["t"] < mid[2] + 0.5:
            continue
        if mid[3] <= o["t"] < mid[3] + 0.1:
            o = {**o, "acc": [16 * 9.81, o["acc"][1], o["acc"][2]],
                 "gyr": [o["gyr"][0], o["gyr"][1], -2000 * 3.141592653589793 / 180]}
        v.append(o)
    path = os.path.join(work, "imu-faulty.ndjson")
    write_lines(path, v)
    pipeline_lost(res, b, env, work, "gap + saturation", path,
                  expect={2: ("gap", "time step"), 3: ("saturated",)})


TOOLS = []


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--bin", default="target/debug")
    ap.add_argument("--work")
    ap.add_argument("--markdown")
    args = ap.parse_args()
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    bindir = os.path.join(root, args.bin)
    work = os.path.abspath(args.work or tempfile.mkdtemp(prefix="imutraj-robust-"))
    os.makedirs(work, exist_ok=True)

    def b(name):
        return os.path.join(bindir, name)

    tools, env = setup(b, work)
    TOOLS.extend(tools)
    res = Results()
    run_catalogue(res, tools, work)
    run_mocap_file_cases(res, b, env, work)
    run_scenarios(res, b, env, work)
    run_lost(res, b, env, work)

    if args.markdown:
        with open(args.markdown, "w") as f:
            f.write("<!-- generated by scripts/robustness.py --markdown; do not edit -->\n\n")
            titles = {"catalogue": "Bad input", "scenario": "Fault scenarios", "lost": "Nothing is lost"}
            for sec, title in titles.items():
                f.write(f"### {title}\n\n| tool | case | exit | result | first stderr line / observation |\n|---|---|---|---|---|\n")
                for s, name, case, status, ok, msg in res.rows:
                    if s == sec:
                        m = msg.replace("|", "/").replace("`", "'")
                        f.write(f"| {name} | {case.replace('|', '/')} | {status} | {'pass' if ok else '**FAIL**'} | `{m}` |\n")
                f.write("\n")
            f.write(f"robustness: {res.passed} passed, {res.failed} failed\n")
    print(f"robustness: {res.passed} passed, {res.failed} failed")
    sys.exit(1 if res.failed else 0)


if __name__ == "__main__":
    main()
