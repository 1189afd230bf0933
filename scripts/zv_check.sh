#!/usr/bin/env bash
# zv_check.sh CAL SIM_DIR... — how well `zupt --max-residual` names a failed zero-velocity
# assumption (issue 18 item 5), against the simulator's truth.
#
# For every session (imu-sim output: imu.ndjson, mocap.ndjson, truth.ndjson) the front stage
# of scripts/reconstruct.sh runs with the TRUE phases, then with every phase shrunk by S
# seconds at both ends (scripts/shrink_phases.py: zero velocity imposed while the hand still
# moves). Prints, per S, the tasks integrated, how many zupt names doubtful and the quantiles
# of their residual velocity. Diagnosis only. Env: IMUTRAJ_BIN (default target/release),
# SHRINK (default "0 0.05 0.1 0.2"), ORIENT_FLAGS, ZUPT_FLAGS (reconstruct.sh's defaults).
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=${IMUTRAJ_BIN:-$here/../target/release}
cal=$1; shift
orient_flags=${ORIENT_FLAGS:---method rest-anchored --acc-bias static}
zupt_flags=${ZUPT_FLAGS:---method rts}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
for d in "$@"; do
  n=$(basename "$d")
  tasks=$(python3 -c "import json,sys; t=json.load(open(sys.argv[1]))['tasks']; print(len(t) if isinstance(t, list) else t)" "$d/meta.json")
  "$bin/imu-calibrate" apply --cal "$cal" < "$d/imu.ndjson" \
    | "$bin/vicon-align" --mocap "$d/mocap.ndjson" \
    | "$bin/dynamos-segment" --tasks "$tasks" 2> /dev/null \
    | python3 "$here/true_phases.py" "$d/truth.ndjson" > "$work/$n.ndjson"
done
for s in ${SHRINK:-0 0.05 0.1 0.2}; do
  for d in "$@"; do
    n=$(basename "$d")
    python3 "$here/shrink_phases.py" "$s" < "$work/$n.ndjson" \
      | "$bin/orient" $orient_flags 2> /dev/null \
      | "$bin/zupt" $zupt_flags --report "$work/$n.$s.json" > /dev/null 2>&1 || true
  done
  python3 - "$s" "$work" <<'PY'
import glob, json, sys
s, work = sys.argv[1], sys.argv[2]
r, m = [], []
flagged = 0
for f in sorted(glob.glob(f"{work}/*.{s}.json")):
    for t in json.load(open(f))["tasks"]:
        if t.get("max_residual_velocity") is not None:
            r.append(t["max_residual_velocity"])
            m.append(t.get("rest_motion") or 0.0)
            flagged += t.get("doubtful", False)
q = lambda v, p: sorted(v)[min(int(p * len(v)), len(v) - 1)] if v else float("nan")
print(f"shrink {float(s):.2f} s: {len(r)} tasks, {flagged} doubtful ({100 * flagged / max(len(r), 1):.0f} %); "
      f"rest motion m/s median {q(m, .5):.4f} p10 {q(m, .1):.4f} max {q(m, 1):.4f}; "
      f"residual median {q(r, .5):.3f} max {q(r, 1):.3f}")
PY
done
