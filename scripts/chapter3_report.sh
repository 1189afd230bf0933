#!/usr/bin/env bash
# chapter3_report.sh [--source real|synthetic] [--tasks K] [--participants "P..."] DIR NOISE SEED
#     TRAJECTORIES...
# Score every recording of the chapter-3 reproduction together, draw the figures and write
# DIR/README.md, which sets the numbers beside the thesis's Table 3.1. Called by `make chapter3`.
# With --source real, also reads DIR/diagnosis/*.ndjson when present (the same pipe with the
# simulator's true phases: what the phases cost).
set -euo pipefail
source=synthetic tasks="" participants=""
while [ $# -gt 0 ]; do
  case "$1" in
    --source) source=$2; shift 2 ;;
    --tasks) tasks=$2; shift 2 ;;
    --participants) participants=$2; shift 2 ;;
    *) break ;;
  esac
done
dir=$1 noise=$2 seed=$3
shift 3
bin="${IMUTRAJ_BIN:-$(cd "$(dirname "$0")/.." && pwd)/target/release}"
# Every estimate the streams have: `zupt --method rts` (the pipe's default) adds pos_rts and
# trajopt then pos_opt_rts.
rts=0
if head -c 100000 "$1" | grep -c '"pos_rts"' > /dev/null; then rts=1; fi
est=(--est DDI=pos_ddi --est ZUPT=pos_zupt)
if [ "$rts" = 1 ]; then est+=(--est RTS=pos_rts); fi
est+=(--est min-jerk=pos_mj --est optimised=pos_opt)
if [ "$rts" = 1 ] && grep -q -l '"pos_opt_rts"' "$@" 2> /dev/null; then est+=(--est optimised-from-RTS=pos_opt_rts); fi
est+=(--est imutraj-objective=pos_opt_imutraj)
mkdir -p "$dir/figures"

# zupt's IMU-only verdict per task (docs/zupt.md, "Residual check"), one report per input.
zrep=()
for t in "$@"; do
  if [ -f "$(dirname "$t")/zupt.json" ]; then zrep+=(--zupt-report "$(dirname "$t")/zupt.json"); fi
done
if [ "${#zrep[@]}" != $((2 * $#)) ]; then zrep=(); fi
"$bin/score" --ref ref_task "${est[@]}" "${zrep[@]}" "$@" > "$dir/scores.ndjson" 2> "$dir/score.log"
# The thesis's plain ZUPT (mk/chapter3.mk, plain/) joins the rows, so the tables show it too.
rows=("$dir/scores.ndjson")
if [ -d "$dir/plain" ]; then
  mapfile -t -O 1 rows < <(ls "$dir"/plain/*.ndjson 2> /dev/null)
fi
"$bin/score" --from-rows --by subject "${rows[@]}" > "$dir/summary_by_subject.ndjson" 2>> "$dir/score.log"
"$bin/score" --from-rows --format table "${rows[@]}" > "$dir/table.md" 2>> "$dir/score.log"
"$bin/score" --from-rows --format table --metric final "${rows[@]}" > "$dir/table_final.md" 2>> "$dir/score.log"
diag=()
if [ -d "$dir/diagnosis" ]; then
  mapfile -t diag < <(ls "$dir"/diagnosis/*.ndjson 2> /dev/null)
fi
if [ ${#diag[@]} -gt 0 ]; then
  "$bin/score" --from-rows --by subject "${diag[@]}" \
    > "$dir/diagnosis_by_subject.ndjson" 2>> "$dir/score.log"
fi

floor=()
if [ -d "$dir/floor" ]; then
  mapfile -t floor < <(ls "$dir"/floor/*.ndjson 2> /dev/null)
fi
if [ ${#floor[@]} -gt 0 ]; then
  "$bin/score" --from-rows --by subject "${floor[@]}" > "$dir/floor_by_subject.ndjson" 2>> "$dir/score.log"
fi

first=$1
# Every figure says where its data come from; DDI (metres of drift) gets its own boxplot so
# it does not squash the other methods' boxes (issue 21 item 3).
if [ "$source" = real ]; then sub="IMU synthesised from real kinematics"; else sub="simulated"; fi
others=()
for e in "${est[@]}"; do case "$e" in --est|DDI=*) ;; *) others+=(--est "$e") ;; esac; done
for m in cm pct; do
  "$bin/score" plot errors --metric "mae-$m" "${others[@]}" --subtitle "$sub" \
    --out "$dir/figures/errors_$m.svg" "$dir/scores.ndjson"
  "$bin/score" plot errors --metric "mae-$m" --est DDI=pos_ddi --subtitle "$sub" \
    --out "$dir/figures/errors_${m}_ddi.svg" "$dir/scores.ndjson"
done
"$bin/score" plot task --task 3 "${est[@]}" --subtitle "$sub" --out "$dir/figures/task_trajectory.svg" "$first"
vel=(--est ZUPT=vel_zupt)
if [ "$rts" = 1 ]; then vel+=(--est RTS=vel_rts); fi
"$bin/score" plot velocity --task 3 "${vel[@]}" --subtitle "$sub" --out "$dir/figures/task_velocity.svg" "$first"

# The thesis's functional-selection experiment (§3.3.6, figs. 3.11–3.15): every functional of
# the mocap trajectory and of ZUPT per task, with each recording's own subject file.
: > "$dir/costs.ndjson"
for traj in "$@"; do
  name=$(basename "$(dirname "$traj")")
  subj=()
  if [ -f "$dir/subjects/$name.json" ] && grep -q '"h1"' "$dir/subjects/$name.json"; then
    subj=(--subject "$dir/subjects/$name.json")
  fi
  "$bin/trajopt" costs "${subj[@]}" "$traj" >> "$dir/costs.ndjson" 2>> "$dir/score.log"
done
python3 "$(dirname "$0")/costs_figure.py" "$dir/costs.ndjson" "$dir/figures/costs.svg" "$dir/costs_table.md"

# Clinical outcomes per task and phase (docs/outcomes.md), mocap and IMU side by side, per
# recording (NDJSON and CSV), and their Bland–Altman agreement over the cohort.
: > "$dir/outcomes.ndjson"
for traj in "$@"; do
  rdir=$(dirname "$traj") name=$(basename "$(dirname "$traj")")
  oest=(--est ZUPT=pos_zupt)
  if [ "$rts" = 1 ]; then oest+=(--est RTS=pos_rts); fi
  # A recording whose participant could not be measured has no trajopt fields.
  if grep -q '"pos_opt"' "$traj"; then oest+=(--est optimised=pos_opt); fi
  "$bin/score" outcomes --ref ref_task "${oest[@]}" --recording "$name" "$traj" > "$rdir/outcomes.ndjson" 2>> "$dir/score.log"
  "$bin/score" outcomes --ref ref_task "${oest[@]}" --recording "$name" --format csv "$traj" > "$rdir/outcomes.csv" 2>> "$dir/score.log"
  cat "$rdir/outcomes.ndjson" >> "$dir/outcomes.ndjson"
done
kind="simulated"
if [ "$source" = real ]; then kind="synthesised from real kinematics"; fi
"$bin/score" agreement --subtitle "IMU $kind" --plot "$dir/figures/outcomes_bland_altman.svg" \
  "$dir/outcomes.ndjson" > "$dir/outcomes_agreement.md" 2>> "$dir/score.log"

python3 "$(dirname "$0")/chapter3_readme.py" "$dir" "$source" "$noise" "$seed" "$#" "$tasks" "$participants"
echo "chapter3: wrote $dir/README.md" >&2
