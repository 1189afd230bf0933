#!/usr/bin/env python3
"""chapter3_stages.py CH3DIR STAGE... > stages.md

Issue 18's table, where the trajectory error comes from stage by stage, from the score rows
`make chapter3-stages` wrote in CH3DIR/stages/STAGE/*.ndjson (one file per recording). For
each STAGE: the tasks scored and `score --from-rows --by subject`'s `all` summary of every
method present (mean absolute error, cm, mean over tasks; % of the range of motion per
subject, thesis §3.4). The pipe of each stage is in mk/chapter3.mk (CH3_STAGE_FLAGS_*)."""
import glob
import json
import os
import subprocess
import sys

LABEL = {"pos_zupt": "ZUPT", "pos_rts": "RTS", "pos_ddi": "DDI"}
root, stages = sys.argv[1], sys.argv[2:]
score = os.path.join(os.environ.get("IMUTRAJ_BIN", "target/release"), "score")
desc = json.loads(os.environ.get("CH3_STAGE_DESC", "{}"))
print("| stage | pipe | tasks | estimate | x / y / z, cm | x / y / z, % ROM |")
print("|---|---|--:|---|---|---|")
for st in stages:
    files = sorted(glob.glob(f"{root}/stages/{st}/*.ndjson"))
    if not files:
        print(f"| {st} | {desc.get(st, '')} | 0 | – | not run | |")
        continue
    out = subprocess.run([score, "--from-rows", "--by", "subject", *files], capture_output=True, text=True, check=True)
    rows = [json.loads(l) for l in out.stdout.splitlines()]
    allr = {(r["method"], r["axis"]): r for r in rows if r.get("row") == "summary" and r.get("by") == "all"}
    for m in ["pos_zupt", "pos_rts"]:
        if (m, "x") not in allr:
            continue
        ax = [allr[(m, a)] for a in "xyz"]
        cm = " / ".join(f"{r['mae_cm_mean']:.2f}" for r in ax)
        pct = " / ".join(f"{r['mae_pct_mean']:.1f}" for r in ax)
        print(f"| {st} | {desc.get(st, '')} | {ax[0]['n_tasks']} | {LABEL[m]} | {cm} | {pct} |")
