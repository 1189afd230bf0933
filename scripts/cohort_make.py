#!/usr/bin/env python3
"""cohort_make.py MANIFEST OUT BIN SCRIPTS [reconstruct flags...] > OUT/cohort.mk

The Makefile scripts/cohort.sh runs: one rule per manifest row (reconstruct.sh --report into
OUT/NAME, done when OUT/NAME/.done exists), and `summary` (the cohort's rows, per-subject
summary, table and index). Refuses a manifest with a missing column, an empty or duplicate
name, or a file that does not exist, naming the row (MANIFEST:LINE: what)."""
import csv
import os
import re
import shlex
import sys

manifest, out, bin_dir, scripts, *extra = sys.argv[1:]
base = os.path.dirname(os.path.abspath(manifest))
NEED = ["name", "imu", "mocap", "subject", "trial", "tasks", "cal", "body"]


def die(line, what):
    sys.exit(f"cohort.sh: {manifest}:{line}: {what}")


def path(p):
    return p if os.path.isabs(p) else os.path.join(base, p)


with open(manifest, newline="") as f:
    rows = list(csv.reader(f))
if not rows:
    die(1, "empty manifest (a header row and one row per recording)")
head = [h.strip() for h in rows[0]]
missing = [c for c in NEED if c not in head]
if missing:
    die(1, f"missing column(s) {', '.join(missing)} (need {', '.join(NEED)})")
recs, seen = [], set()
for n, r in enumerate(rows[1:], 2):
    if not any(x.strip() for x in r):
        continue
    if len(r) != len(head):
        die(n, f"{len(r)} fields, the header has {len(head)}")
    v = {h: x.strip() for h, x in zip(head, r)}
    if not v["name"] or "/" in v["name"] or v["name"] in seen:
        die(n, f"name `{v['name']}` is empty, has a `/` or is not unique")
    seen.add(v["name"])
    for c in ("subject", "trial"):
        if not re.fullmatch(r"[A-Za-z0-9_.-]+", v[c]):
            die(n, f"{c} `{v[c]}`: letters, digits, _ . - only")
    if not v["tasks"].isdigit() or int(v["tasks"]) < 1:
        die(n, f"tasks `{v['tasks']}` is not a count ≥ 1")
    for c in ["imu", "mocap", "body"] + ([] if v["cal"] == "none" else ["cal"]):
        if not os.path.isfile(path(v[c])):
            die(n, f"{c} file {v[c]} does not exist")
    recs.append(v)
if not recs:
    die(2, "no recording rows")

q = shlex.quote
flags = " ".join(q(x) for x in extra)
print(f"# Written by scripts/cohort.sh from {manifest}; do not edit.\nSHELL := /bin/bash\n.DELETE_ON_ERROR:\n")
print("recordings: " + " ".join(f"{out}/{v['name']}/.done" for v in recs) + "\n")
for v in recs:
    d = f"{out}/{v['name']}"
    deps = " ".join(q(path(v[c])) for c in ["imu", "mocap", "body"] + ([] if v["cal"] == "none" else ["cal"]))
    cal = "none" if v["cal"] == "none" else q(path(v["cal"]))
    print(f"{d}/.done: {deps}")
    print(f"\t@rm -f {d}/.done && mkdir -p {d}")
    print(f"\t@{q(scripts)}/reconstruct.sh --bin {q(bin_dir)} --imu {q(path(v['imu']))} --mocap {q(path(v['mocap']))} "
          f"--cal {cal} --subject {q(path(v['body']))} --tasks {v['tasks']} --out {d} --label {q(v['name'])} "
          f"--subject-label {q(v['subject'])} --trial-label {q(v['trial'])} --report {flags} 2> {d}.log || {{ echo \"cohort: {v['name']} failed (log: {d}.log):\" >&2; tail -3 {d}.log >&2; exit 1; }}")
    print(f"\t@touch {d}/.done\n")
rows = " ".join(f"{out}/{v['name']}/scores.ndjson" for v in recs)
dirs = " ".join(f"{out}/{v['name']}" for v in recs)
print("TITLE ?= cohort\nsummary:")
print(f"\t@for f in {rows}; do [ -f $$f ] && cat $$f; done > {out}/scores.ndjson")
print(f"\t@{q(bin_dir)}/score --from-rows --by subject {out}/scores.ndjson > {out}/summary_by_subject.ndjson")
print(f"\t@{q(bin_dir)}/score --from-rows --format table {out}/scores.ndjson > {out}/table.md")
print(f"\t@{q(bin_dir)}/imutraj-report index $$(for d in {dirs}; do [ -f $$d/report.html ] && echo $$d; done) "
      f"--title \"$(TITLE)\" --out {out}/index.html")
print(f"\t@echo \"cohort: $$(ls {out}/*/.done 2>/dev/null | wc -l) of {len(recs)} recordings done -> {out}/index.html\"")
