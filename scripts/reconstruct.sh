#!/usr/bin/env bash
# reconstruct.sh — the main job on one recording of your own:
#   IMU recording + mocap recording + subject measurements in,
#   trajectories + scores + figures out.
#
# Usage:
#   scripts/reconstruct.sh --imu IMU.ndjson --mocap MOCAP.ndjson --subject SUBJECT.json|measure \
#       --cal CAL.json --tasks K --out DIR [--stage all|front|back] [--bin DIR] [--figures] [--report] [--label NAME]
#       [--align-flags "..."] [--segment-flags "..."] [--orient-flags "..."] [--zupt-flags "..."]
#       [--trajopt-flags "..."]
#       [--true-phases TRUTH.ndjson] [--true-orientation TRUTH.ndjson]
#       [--cluster O,X,Y] [--subject-label S] [--trial-label T]
#
# Inputs are streams in the imutraj schema (docs/schema.md): convert lab files first with
# `imu-import` and `mocap-import` (C3D, Vicon Nexus CSV, device CSV, MATLAB files); a file
# that is not such a stream is refused before anything runs. CAL.json comes from
# `imu-calibrate fit` on a calibration session (`--cal none`: a factory-calibrated sensor,
# used as it is); `--cluster O,X,Y` names the cluster's markers (vicon-align --cluster);
# `--subject-label`/`--trial-label` label a stream that has no `subject`/`trial` (the scores'
# per-subject rows need them); SUBJECT.json holds h1, h2, h3 (m),
# typed from a tape measure or derived with `trajopt measure`; `--subject measure` derives them
# from this recording's own mocap reference (the thesis used per-subject means over all trials:
# run `--stage front` for each trial, `trajopt measure DIR*/zupt.ndjson > subject.json`, then
# `--stage back`).
#
# Writes into DIR: trajectories.ndjson (every sample with ref_task, pos_ddi, pos_zupt, pos_rts,
# pos_mj, pos_opt, pos_opt_rts, pos_opt_imutraj), scores.ndjson (per task, axis and method), table.md, one JSON report per stage
# (calibrate, align, segment, orient, zupt, trajopt), with --figures, figures/*.svg, and with
# --report, report.html (imutraj-report recording; REPORT_SUBTITLE sets its subtitle).
# --*-flags replace a stage's flags (word-split). Defaults: align "--mount" (the reference in
# the sensor's frame, the taped-on cluster's rotation fitted from the two rates,
# docs/vicon-align.md; "" takes the cluster's axes as the sensor's), segment "--threshold fixed:0.06
# --rest-edges 2 --rest-bias --edge-cutoff 6 --no-postprocess --phase4-search 10" (tuned on the
# chapter-3 tuning participants ADL001/003/004 only; --phase4-search finds a fourth phase too weak
# for the threshold in the hold after a task's third, docs/dynamos-segment.md §8; "" runs DynAMoS
# as published), orient
# "--method rest-anchored --acc-bias static" (the offline smoother anchored on the static
# phases, with the accelerometer bias estimated from them, docs/orient.md;
# "" runs the thesis's Madgwick filter), zupt "--method rts" (ZUPT with linear de-drift, plus the
# zero-velocity-aided Kalman/RTS smoother's pos_rts, docs/zupt.md; "--plain" is the thesis's
# ZUPT), trajopt none.
# --true-phases takes the phases from a simulator's truth.ndjson instead of dynamos-segment
# (scripts/true_phases.py): a diagnosis of what the phases cost, never a result.
# --true-orientation replaces orient's q and acc_free with the simulator's true attitude
# (scripts/true_orientation.py): a diagnosis of what the orientation costs, never a result.
set -euo pipefail

bin=""
figures=0
report=0
label=""
stage=all
align_flags="--mount"
segment_flags="--threshold fixed:0.06 --rest-edges 2 --rest-bias --edge-cutoff 6 --no-postprocess --phase4-search 10"
orient_flags="--method rest-anchored --acc-bias static"
zupt_flags="--method rts"
trajopt_flags=""
true_phases=""
true_orientation=""
cluster=""
subject_label=""
trial_label=""
while [ $# -gt 0 ]; do
  case "$1" in
    --imu) imu=$2; shift 2 ;;
    --mocap) mocap=$2; shift 2 ;;
    --subject) subject=$2; shift 2 ;;
    --cal) cal=$2; shift 2 ;;
    --tasks) tasks=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --bin) bin=$2; shift 2 ;;
    --figures) figures=1; shift ;;
    --report) report=1; shift ;;
    --label) label=$2; shift 2 ;;
    --stage) stage=$2; shift 2 ;;
    --align-flags) align_flags=$2; shift 2 ;;
    --segment-flags) segment_flags=$2; shift 2 ;;
    --orient-flags) orient_flags=$2; shift 2 ;;
    --zupt-flags) zupt_flags=$2; shift 2 ;;
    --trajopt-flags) trajopt_flags=$2; shift 2 ;;
    --true-phases) true_phases=$2; shift 2 ;;
    --true-orientation) true_orientation=$2; shift 2 ;;
    --cluster) cluster=$2; shift 2 ;;
    --subject-label) subject_label=$2; shift 2 ;;
    --trial-label) trial_label=$2; shift 2 ;;
    -h|--help) sed -n '2,45p' "$0"; exit 0 ;;
    *) echo "reconstruct.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
case "$stage" in
  all) need=(imu mocap subject cal tasks out) ;;
  front) need=(imu mocap cal tasks out) ;;
  back) need=(subject out) ;;
  *) echo "reconstruct.sh: --stage must be all, front or back" >&2; exit 2 ;;
esac
for v in "${need[@]}"; do
  if [ -z "${!v:-}" ]; then echo "reconstruct.sh: --$v is required (see --help)" >&2; exit 2; fi
done
if [ -z "$bin" ]; then bin="$(cd "$(dirname "$0")/.." && pwd)/target/release"; fi
label=${label:-${imu:-$out}}
mkdir -p "$out"
# No temporary file outlives a failed run.
trap 'rm -f "$out/zupt.ndjson.tmp" "$out/trajectories.ndjson.tmp"' EXIT

# A stream is NDJSON: refuse anything else before the pipe starts, naming the converter.
check_stream() { # FILE ROLE CONVERTER
  local first
  first=$(head -c 4096 "$1" 2> /dev/null | head -n 1 || true)
  if [ ! -f "$1" ]; then echo "reconstruct.sh: $1: no such file (--$2)" >&2; exit 2; fi
  case "$first" in
    "{"*) ;;
    *) echo "reconstruct.sh: $1: not an imutraj stream (its first line is not a JSON object): convert it with $3 first" >&2; exit 1 ;;
  esac
}
if [ "$stage" != back ]; then
  check_stream "$imu" imu "imu-import"
  check_stream "$mocap" mocap "mocap-import"
  if [ "$cal" != none ] && [ ! -f "$cal" ]; then echo "reconstruct.sh: $cal: no such file (--cal; none for a factory-calibrated sensor)" >&2; exit 2; fi
fi
if [ -n "$cluster" ]; then align_flags="--cluster $cluster $align_flags"; fi
# Labels for a stream without them, after `t` (a stream that has them keeps its own).
for l in "$subject_label" "$trial_label"; do
  if [ -n "$l" ] && ! [[ "$l" =~ ^[A-Za-z0-9_.-]+$ ]]; then
    echo "reconstruct.sh: label \`$l\`: letters, digits, _ . - only (--subject-label, --trial-label)" >&2; exit 2
  fi
done
label_stream() {
  local add="" first
  first=$(head -n 1 "$imu")
  if [ -n "$subject_label" ] && [[ "$first" != *'"subject":'* ]]; then
    if [[ "$subject_label" =~ ^[0-9]+$ ]]; then add+=",\"subject\":$subject_label"; else add+=",\"subject\":\"$subject_label\""; fi
  fi
  if [ -n "$trial_label" ] && [[ "$first" != *'"trial":'* ]]; then add+=",\"trial\":\"$trial_label\""; fi
  if [ -n "$add" ]; then sed -E "s/^(\{\"t\":[^,}]*)/\1${add}/" "$imu"; else cat "$imu"; fi
}
calibrate() {
  if [ "$cal" = none ]; then
    echo '{"tool": "imu-calibrate", "cal": "none", "note": "factory-calibrated sensor: used as it is"}' > "$out/calibrate.json"
    cat
  else "$bin/imu-calibrate" apply --cal "$cal" --report "$out/calibrate.json"; fi
}

# One shell pipe of the tools: each stage adds its own fields and passes the rest through.
if [ "$stage" != back ]; then
  label_stream | calibrate \
    | "$bin/vicon-align" --mocap "$mocap" $align_flags --report "$out/align.json" \
    | "$bin/dynamos-segment" --tasks "$tasks" $segment_flags --report "$out/segment.json" \
    | if [ -n "$true_phases" ]; then python3 "$(dirname "$0")/true_phases.py" "$true_phases"; else cat; fi \
    | "$bin/orient" $orient_flags --report "$out/orient.json" \
    | if [ -n "$true_orientation" ]; then python3 "$(dirname "$0")/true_orientation.py" "$true_orientation"; else cat; fi \
    | "$bin/zupt" $zupt_flags --report "$out/zupt.json" \
    > "$out/zupt.ndjson.tmp"
  mv "$out/zupt.ndjson.tmp" "$out/zupt.ndjson"
  if [ "$stage" = front ]; then
    echo "reconstruct: $label: $(grep -c . "$out/zupt.ndjson") samples through zupt -> $out" >&2
    exit 0
  fi
fi
if [ "$subject" = measure ]; then
  "$bin/trajopt" measure "$out/zupt.ndjson" > "$out/subject.json"
  subject="$out/subject.json"
fi
has_rts=0
if head -c 100000 "$out/zupt.ndjson" | grep -c '"pos_rts"' > /dev/null; then has_rts=1; fi
# The thesis objective (trajopt's default) writes pos_mj/pos_opt; the project's error-model
# objective runs beside it as a measured alternative (pos_mj_imutraj/pos_opt_imutraj).
"$bin/trajopt" $trajopt_flags --subject "$subject" --report "$out/trajopt.json" < "$out/zupt.ndjson" \
  | "$bin/trajopt" --objective imutraj --out-field pos_opt_imutraj --ref-field pos_mj_imutraj \
    --subject "$subject" --report "$out/trajopt_imutraj.json" \
  | if [ "$has_rts" = 1 ]; then
      # The thesis objective again, started from and tied to the smoother's trajectory
      # (issue 18 item 6); its reference is the same pos_mj.
      "$bin/trajopt" $trajopt_flags --init pos_rts --out-field pos_opt_rts --subject "$subject" \
        --report "$out/trajopt_rts.json"
    else cat; fi > "$out/trajectories.ndjson.tmp"
mv "$out/trajectories.ndjson.tmp" "$out/trajectories.ndjson"


# Every estimate the stream has (zupt --method rts adds pos_rts, hence pos_opt_rts).
est=(--est DDI=pos_ddi --est ZUPT=pos_zupt)
if [ "$has_rts" = 1 ]; then est+=(--est RTS=pos_rts); fi
est+=(--est min-jerk=pos_mj --est optimised=pos_opt)
if [ "$has_rts" = 1 ]; then est+=(--est optimised-from-RTS=pos_opt_rts); fi
est+=(--est imutraj-objective=pos_opt_imutraj)
# zupt's own verdict on each task (no mocap: issue 18 item 5) joins the rows and the table.
zrep=(); if [ -f "$out/zupt.json" ]; then zrep=(--zupt-report "$out/zupt.json"); fi
"$bin/score" --ref ref_task "${est[@]}" "${zrep[@]}" "$out/trajectories.ndjson" > "$out/scores.ndjson"
"$bin/score" --ref ref_task "${est[@]}" "${zrep[@]}" --format table "$out/trajectories.ndjson" > "$out/table.md" 2>/dev/null

if [ "$figures" = 1 ]; then
  mkdir -p "$out/figures"
  "$bin/score" plot task --task 1 --est DDI=pos_ddi --est ZUPT=pos_zupt --est optimised=pos_opt \
    --out "$out/figures/task1_trajectory.svg" "$out/trajectories.ndjson"
  "$bin/score" plot velocity --task 1 --est ZUPT=vel_zupt --out "$out/figures/task1_velocity.svg" \
    "$out/trajectories.ndjson"
fi
if [ "$report" = 1 ]; then
  "$bin/imutraj-report" recording "$out" --out "$out/report.html" ${REPORT_SUBTITLE:+--subtitle "$REPORT_SUBTITLE"}
fi
echo "reconstruct: $label: $(grep -c . "$out/trajectories.ndjson") samples -> $out" >&2
