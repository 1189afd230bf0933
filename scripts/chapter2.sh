#!/bin/sh
# Chapter 2 reproduction (issue 9): the workbench cart, simulated, through the tools.
#   scripts/chapter2.sh OUT_DIR SEED NOISE
# Per run (+x, −x, +y, −y): imu-calibrate apply | orient --fixed-frame 60 | slide-segment |
# zupt | vicon-align, i.e. the slides are found and integrated at the IMU's own rate and only
# the result is brought onto the mocap clock; the thesis's order (vicon-align first, then
# integrate at the mocap rate) runs beside it as `resample-first` for comparison.
set -eu
out=$1; seed=$2; noise=$3
bin=${RELEASE:-target/release}
sim=$out/sim
mkdir -p "$out/runs" "$out/figures"
start=$(date +%s)
"$bin/imu-sim" calib --out "$sim/calib" --seed "$seed" --noise "$noise" > /dev/null
"$bin/imu-calibrate" fit --acc-bias norm --out "$out/cal.json" "$sim/calib/imu.ndjson"
"$bin/imu-sim" bench --out "$sim/bench" --seed "$seed" --noise "$noise" > /dev/null
runs="x_pos x_neg y_pos y_neg"
for r in $runs; do
  d=$out/runs/$r; mkdir -p "$d"
  (
    "$bin/imu-calibrate" apply --cal "$out/cal.json" "$sim/bench/$r/imu.ndjson" \
      | "$bin/orient" --fixed-frame 60 --report "$d/orient.json" \
      | "$bin/slide-segment" --count 30 --template "$d/template.ndjson" --report "$d/slides.json" \
      | "$bin/zupt" --report "$d/zupt.json" \
      | tee "$d/imu_clock.ndjson" \
      | "$bin/vicon-align" --mocap "$sim/bench/$r/mocap.ndjson" --report "$d/align.json" > "$d/slides.ndjson"
    "$bin/imu-calibrate" apply --cal "$out/cal.json" "$sim/bench/$r/imu.ndjson" \
      | "$bin/vicon-align" --mocap "$sim/bench/$r/mocap.ndjson" --report "$d/align_first.json" \
      | "$bin/orient" --fixed-frame 60 \
      | "$bin/slide-segment" --count 30 --report "$d/slides_first.json" \
      | "$bin/zupt" > "$d/resample_first.ndjson"
  ) &
done
wait
for r in $runs; do test -s "$out/runs/$r/slides.ndjson" && test -s "$out/runs/$r/resample_first.ndjson"; done
files() { for r in $runs; do printf '%s ' "$out/runs/$r/$1"; done; }
dirs="--direction +x --direction -x --direction +y --direction -y"
names="--name +x --name -x --name +y --name -y"
truths=""; clocks=""
for r in $runs; do truths="$truths --truth $sim/bench/$r/truth.ndjson"; clocks="$clocks --clock $out/runs/$r/align.json"; done
# shellcheck disable=SC2086
{
"$bin/score" slides --ref ref_pos --est pos_zupt --format table $dirs $(files slides.ndjson) > "$out/table2_1.md" 2> "$out/score.log"
"$bin/score" slides --ref ref_pos --est pos_zupt $dirs $(files slides.ndjson) > "$out/slides_scored.ndjson" 2>> "$out/score.log"
"$bin/score" slides --ref ref_pos --est pos_zupt --format table $dirs $(files resample_first.ndjson) > "$out/table2_1_resample_first.md" 2>> "$out/score.log"
"$bin/score" segments --format table $truths $clocks $names $(files imu_clock.ndjson) > "$out/segmentation_imu_clock.md"
"$bin/score" segments --format table $truths $names $(files slides.ndjson) > "$out/segmentation_mocap_clock.md"
"$bin/score" segments $truths $clocks $(files imu_clock.ndjson) > "$out/segmentation.ndjson"
"$bin/score" plot template -o "$out/figures/template_x_pos.svg" \
  --point start="$(sed -n 's/.*"start_s": *\([-0-9.e]*\).*/\1/p' "$out/runs/x_pos/slides.json")" \
  --point end="$(sed -n 's/.*"end_s": *\([-0-9.e]*\).*/\1/p' "$out/runs/x_pos/slides.json")" \
  "$out/runs/x_pos/template.ndjson"
"$bin/score" plot slides $names -o "$out/figures/slides.svg" $(files slides.ndjson)
"$bin/score" plot slide-errors $names -o "$out/figures/slide_errors.svg" $(files slides.ndjson)
}
rm -f "$out"/runs/*/imu_clock.ndjson "$out"/runs/*/resample_first.ndjson
secs=$(( $(date +%s) - start ))
scripts/chapter2_report.sh "$out" "$seed" "$noise" "$secs"
