#!/bin/sh
# Chapter 2 reproduction (issue 9): the workbench cart, simulated, through the tools.
#   scripts/chapter2.sh OUT_DIR SEED NOISE [ACC_BIAS]
# ACC_BIAS: imu-calibrate fit's --acc-bias for the default rows, `six-mean` (the thesis's
# eq. 2.3, the default) or `norm`; the other one is measured beside it.
# Per run (+x, −x, +y, −y), the default (the thesis's reading): imu-calibrate apply | orient
# --fixed-frame 60 | slide-segment (each slide from rest to its impact, the collision
# excluded, §2.3.3) | zupt --plain (a slide ends at its impact, not at rest: no de-drift), integrated at the IMU's own rate, then vicon-align onto the mocap
# clock. The final displacement is scored against the simulator's truth (the cart's
# position) at the slide's own first and last instant (score slides --truth --clock).
# Measured beside it, one change each: the slide integrated through the collision's
# ring-down (slide-segment --end-at rest); the other accelerometer calibration; the
# thesis's order (vicon-align first, then integrate at the mocap rate, `resample-first`),
# to the impact and through the ring-down;
# the default's slides mapped onto the truth with the simulator's true clock instead of
# vicon-align's estimate; and the default's slides scored against the 6 Hz-filtered mocap
# on the mocap clock (vicon-align's `ref_pos`, the nearest IMU sample's `pos_zupt`).
set -eu
out=$1; seed=$2; noise=$3; bias=${4:-six-mean}
case $bias in
  six-mean) other=norm ;;
  norm) other=six-mean ;;
  *) echo "chapter2.sh: ACC_BIAS must be six-mean or norm, not $bias" >&2; exit 2 ;;
esac
bin=${RELEASE:-target/release}
sim=$out/sim
mkdir -p "$out/runs" "$out/figures"
start=$(date +%s)
"$bin/imu-sim" calib --out "$sim/calib" --seed "$seed" --noise "$noise" > /dev/null
"$bin/imu-calibrate" fit --acc-bias "$bias" --out "$out/cal.json" "$sim/calib/imu.ndjson"
"$bin/imu-calibrate" fit --acc-bias "$other" --out "$out/cal_other.json" "$sim/calib/imu.ndjson"
"$bin/imu-sim" bench --out "$sim/bench" --seed "$seed" --noise "$noise" > /dev/null
runs="x_pos x_neg y_pos y_neg"
# A slide ends at its impact, moving: zupt's residual check (docs/zupt.md) does not apply.
zcheck="--max-residual inf --max-rest-motion inf"
# One run through the IMU-clock pipe: CAL SLIDE_SEGMENT_FLAGS OUT_PREFIX (in the run's dir).
imu_pipe() {
  # shellcheck disable=SC2086
  "$bin/imu-calibrate" apply --cal "$1" "$sim/bench/$r/imu.ndjson" \
    | "$bin/orient" --fixed-frame 60 --report "$d/orient$3.json" \
    | "$bin/slide-segment" --count 30 $2 --template "$d/template$3.ndjson" --report "$d/slides$3.json" \
    | "$bin/zupt" --plain $zcheck --report "$d/zupt$3.json" > "$d/imu_clock$3.ndjson"
}
for r in $runs; do
  d=$out/runs/$r; mkdir -p "$d"
  (
    imu_pipe "$out/cal.json" "" ""
    "$bin/vicon-align" --mocap "$sim/bench/$r/mocap.ndjson" --report "$d/align.json" \
      < "$d/imu_clock.ndjson" > "$d/slides.ndjson"
    imu_pipe "$out/cal.json" "--end-at rest" "_rest"
    "$bin/vicon-align" --mocap "$sim/bench/$r/mocap.ndjson" --report "$d/align_rest.json" \
      < "$d/imu_clock_rest.ndjson" > "$d/slides_rest.ndjson"
    imu_pipe "$out/cal_other.json" "" "_other_cal"
    "$bin/imu-calibrate" apply --cal "$out/cal.json" "$sim/bench/$r/imu.ndjson" \
      | "$bin/vicon-align" --mocap "$sim/bench/$r/mocap.ndjson" --report "$d/align_first.json" \
      | "$bin/orient" --fixed-frame 60 \
      | "$bin/slide-segment" --count 30 --report "$d/slides_first.json" \
      | "$bin/zupt" --plain $zcheck > "$d/resample_first.ndjson"
    "$bin/imu-calibrate" apply --cal "$out/cal.json" "$sim/bench/$r/imu.ndjson" \
      | "$bin/vicon-align" --mocap "$sim/bench/$r/mocap.ndjson" \
      | "$bin/orient" --fixed-frame 60 \
      | "$bin/slide-segment" --count 30 --end-at rest --report "$d/slides_first_rest.json" \
      | "$bin/zupt" --plain $zcheck > "$d/resample_first_rest.ndjson"
  ) &
done
wait
for r in $runs; do
  for f in slides slides_rest imu_clock_other_cal resample_first resample_first_rest; do test -s "$out/runs/$r/$f.ndjson"; done
done
files() { for r in $runs; do printf '%s ' "$out/runs/$r/$1"; done; }
dirs="--direction +x --direction -x --direction +y --direction -y"
names="--name +x --name -x --name +y --name -y"
truths=""; clocks=""; true_clocks=""
for r in $runs; do
  truths="$truths --truth $sim/bench/$r/truth.ndjson"; clocks="$clocks --clock $out/runs/$r/align.json"
  # The simulator's clock relation (meta.json `clock`) in vicon-align's report keys.
  printf '{%s}\n' "$(sed -n '/"clock": {/,/}/s/.*\("delay_s"\|"drift_ppm"\): *\([-0-9.e]*\).*/\1: \2/p' \
    "$sim/bench/$r/meta.json" | paste -sd, -)" > "$out/runs/$r/true_clock.json"
  true_clocks="$true_clocks --clock $out/runs/$r/true_clock.json"
done
# score slides against the truth at the slides' instants: VARIANT INPUT [CLOCKS]
score_truth() {
  # shellcheck disable=SC2086
  "$bin/score" slides --ref true_pos --est pos_zupt $dirs $truths $3 $(files "$2") > "$out/slides_$1.ndjson" 2>> "$out/score.log"
  # shellcheck disable=SC2086
  "$bin/score" slides --ref true_pos --est pos_zupt --format table $dirs $truths $3 $(files "$2") > "$out/table2_1_$1.md" 2>> "$out/score.log"
}
: > "$out/score.log"
# shellcheck disable=SC2086
{
score_truth default imu_clock.ndjson "$clocks"
score_truth ring_down imu_clock_rest.ndjson "$(echo "$clocks" | sed 's/align\.json/align_rest.json/g')"
score_truth other_cal imu_clock_other_cal.ndjson "$clocks"
score_truth true_clock imu_clock.ndjson "$true_clocks"
score_truth resample_first resample_first.ndjson ""
score_truth resample_first_ring_down resample_first_rest.ndjson ""
"$bin/score" slides --ref ref_pos --est pos_zupt $dirs $(files slides.ndjson) > "$out/slides_mocap.ndjson" 2>> "$out/score.log"
"$bin/score" slides --ref ref_pos --est pos_zupt --format table $dirs $(files slides.ndjson) > "$out/table2_1_mocap.md" 2>> "$out/score.log"
rest_clocks=$(echo "$clocks" | sed 's/align\.json/align_rest.json/g')
"$bin/score" segments --format table $truths $rest_clocks $names $(files imu_clock_rest.ndjson) > "$out/segmentation_imu_clock.md"
"$bin/score" segments --format table $truths $names $(files slides_rest.ndjson) > "$out/segmentation_mocap_clock.md"
"$bin/score" segments $truths $rest_clocks $(files imu_clock_rest.ndjson) > "$out/segmentation.ndjson"
"$bin/score" plot template -o "$out/figures/template_x_pos.svg" \
  --point start="$(sed -n 's/.*"start_s": *\([-0-9.e]*\).*/\1/p' "$out/runs/x_pos/slides.json")" \
  --point impact="$(sed -n 's/.*"end_s": *\([-0-9.e]*\).*/\1/p' "$out/runs/x_pos/slides.json")" \
  --point ring-down="$(sed -n 's/.*"end_s": *\([-0-9.e]*\).*/\1/p' "$out/runs/x_pos/slides_rest.json")" \
  "$out/runs/x_pos/template.ndjson"
"$bin/score" plot slides $names -o "$out/figures/slides.svg" $(files slides.ndjson)
"$bin/score" plot slide-errors $names -o "$out/figures/slide_errors.svg" $(files slides.ndjson)
}
rm -f "$out"/runs/*/imu_clock*.ndjson "$out"/runs/*/resample_first*.ndjson "$out"/runs/*/slides_rest.ndjson
rm -f "$out"/runs/*/template_*.ndjson
secs=$(( $(date +%s) - start ))
scripts/chapter2_report.sh "$out" "$seed" "$noise" "$secs" "$bias" "$other"
