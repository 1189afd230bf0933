#!/bin/sh
# Writes results/chapter2/README.md from the files scripts/chapter2.sh made.
#   scripts/chapter2_report.sh OUT_DIR SEED NOISE SECONDS ACC_BIAS OTHER_ACC_BIAS
set -eu
out=$1; seed=$2; noise=$3; secs=$4; bias=${5:-six-mean}; other=${6:-norm}
# One row of the summary table: LABEL FILE (score slides NDJSON, summaries in +x −x +y −y order).
row() {
  printf '| %s |' "$1"
  sed -n 's/.*"row":"summary","direction":"[^"]*".*"abs_err_cm_mean":\([^,]*\),"abs_err_cm_std":\([^,]*\),"err_pct_mean":\([^,]*\),"err_pct_std":\([^,]*\),.*/\1 \2 \3 \4/p' "$2" \
    | awk '{ printf " %.2f ± %.2f cm, %.1f ± %.1f %% |", $1, $2, $3, $4 }'
  echo
}
{
cat <<HEAD
# Chapter 2 reproduction: the workbench cart (simulated data)

Produced by \`make chapter2\` (\`scripts/chapter2.sh\`, ${secs} s wall on this machine): \`imu-sim bench\`
simulates four runs of 30 slides of ≈ 15 cm (seed ${seed}, noise preset \`${noise}\`; sensor +x, −x, +y, −y
along the rail), \`imu-sim calib\` a calibration session of the same sensor, fitted with
\`imu-calibrate fit --acc-bias ${bias}\` (\`six-mean\` is the thesis's eq. 2.3). Every run goes through one
shell pipe of the tools:

    imu-calibrate apply | orient --fixed-frame 60 | slide-segment --count 30 | zupt --plain | vicon-align --mocap …

gravity removed by the mean of the first static minute in the sensor frame (the cart does not rotate),
slides found by template matching (thesis §2.3.3, points placed by the documented rule of
docs/slide-segment.md, each slide's start refined on its own signal). Each slide is integrated from
rest **to its impact on the end stop**: the thesis extracts "the second phase only, relative to the
slide movement", and the template's damped oscillation is the collision phase, not the slide
(\`slide-segment --end-at impact\`, the default). The final displacement is scored against the
simulator's truth, the cart's position interpolated at the slide's own first and last instant
(mapped onto the truth's clock with vicon-align's estimated delay and drift): \`score slides --truth
truth.ndjson --clock align.json --ref true_pos\`. At the impact the cart moves at ≈ 0.8 m/s, so the
comparison must be at the same instant: 1 ms is 0.8 mm.

**These are results on simulated data**, not the thesis's workbench recordings (not public). They are
set beside the thesis's numbers for orientation, not as a reproduction of them.

## Table 2.1 (final displacement per slide, simulated)

HEAD
cat "$out/table2_1_default.md"
cat <<MID

## Beside the thesis, and each alternative (simulated)

Mean absolute final-displacement error ± std over the 30 slides of a direction, in cm and in % of the
reference displacement. Each alternative row changes one thing against the default row; every row
except the thesis's is measured on this simulated run.

| | +x | −x | +y | −y |
|---|---|---|---|---|
| thesis Table 2.1 (real cart, Vicon) | 1.17 ± 0.92 cm, 6.8 ± 4.2 % | 1.22 ± 0.84 cm, 6.4 ± 3.9 % | 1.24 ± 0.81 cm, 6.9 ± 4.2 % | 1.01 ± 0.63 cm, 6.4 ± 4.3 % |
MID
row "default: end at the impact, \`--acc-bias ${bias}\`, integrated at the IMU rate, vs truth (simulated)" "$out/slides_default.ndjson"
row "end after the ring-down (\`slide-segment --end-at rest\`) (simulated)" "$out/slides_ring_down.ndjson"
row "calibration \`--acc-bias ${other}\` (simulated)" "$out/slides_other_cal.ndjson"
row "resample first (the thesis's order: vicon-align, then integrate at 100 Hz) (simulated)" "$out/slides_resample_first.ndjson"
row "resample first, end after the ring-down (both alternatives at once) (simulated)" "$out/slides_resample_first_ring_down.ndjson"
row "default, mapped with the simulator's true clock instead of vicon-align's estimate (simulated)" "$out/slides_true_clock.ndjson"
row "default, scored against the 6 Hz-filtered mocap (\`ref_pos\`, mocap clock) (simulated)" "$out/slides_mocap.ndjson"
cat <<MID2

How to read it (what the rows measure, not a claim beyond them):

- The simulated sensor is better than a real one in the ways that matter here: its accelerometer is
  an ideal integrating sensor with calibrated scale and white noise only, the cart runs on perfectly
  straight rails and the simulated markers have sub-millimetre noise, so every simulated error is far
  below the thesis's centimetre. With a spread that small a systematic offset of a fraction of a
  millimetre makes the paired t-test significant: significance here measures the spread, not the size
  of the error.
- The *true clock* row against the default separates the integration from the alignment: what is
  left of the default's error once the IMU's instants are mapped with the simulator's exact clock
  relation is the integration's; the rest is vicon-align's delay and drift estimate, multiplied by
  the cart's speed at the impact.
- The *calibration* row: the two fits differ in the accelerometer bias only (compare \`cal.json\` and
  \`cal_other.json\`), and \`orient --fixed-frame 60\` removes the mean of the first static minute in
  the sensor frame, bias included (the cart does not rotate), so on the bench the two rows can differ
  by rounding only.
- The two *resample first* rows: linear interpolation from 115 Hz onto 100 Hz does not preserve the
  integral of the collision (a jump of ≈ 20 m/s², then a 12–18 Hz ring-down with peaks of ≈ 70 m/s²),
  so the thesis's order costs what the second row shows when the integral runs through the collision;
  up to the impact the integrand is a step, and the first row shows what the order costs there.
- The *mocap* row scores the same slides against vicon-align's \`ref_pos\` on the mocap clock: the
  markers are low-passed at 6 Hz (zero phase), which rounds off the position's kink at the impact,
  and each mocap frame carries the nearest IMU sample's \`pos_zupt\` (up to ±4.3 ms away). After the
  ring-down, at rest, neither matters; at the impact both do.

### Integrated through the collision's ring-down (\`slide-segment --end-at rest\`, simulated)

MID2
cat "$out/table2_1_ring_down.md"
cat <<MID3

### Calibration \`imu-calibrate fit --acc-bias ${other}\` (simulated)

MID3
cat "$out/table2_1_other_cal.md"
cat <<MID4

### The thesis's order: resampled onto the mocap clock first (simulated)

The thesis resampled the IMU onto the Vicon clock first (linear interpolation, MATLAB \`interp1\`) and
integrated at the mocap rate. The same slides processed in that order
(\`imu-calibrate apply | vicon-align | orient --fixed-frame 60 | slide-segment | zupt --plain\`, scored against
the truth at the mocap frames):

MID4
cat "$out/table2_1_resample_first.md"
cat <<MID45

and the same order with \`slide-segment --end-at rest\` (through the collision):

MID45
cat "$out/table2_1_resample_first_ring_down.md"
cat <<MID5

### The default mapped with the simulator's true clock (simulated)

MID5
cat "$out/table2_1_true_clock.md"
cat <<MID6

### The default scored against the mocap (\`--ref ref_pos\` after vicon-align, simulated)

MID6
cat "$out/table2_1_mocap.md"
cat <<TAIL

## Segmentation against the truth

Start and end of every slide of the \`--end-at rest\` run against the simulator's true slide (first and
last sample of \`task\` = k in truth.ndjson; the truth labels a slide until its collision envelope has
decayed to 1 %; the default's slides have the same starts and end at the impact instead, which
\`tools/slide-segment/tests/impact.rs\` checks against the simulator's \`impact\` times), on the IMU
clock where \`slide-segment\` runs (errors in IMU samples, 8.7 ms; truth mapped with vicon-align's
delay and drift):

TAIL
cat "$out/segmentation_imu_clock.md"
cat <<TAIL2

and after vicon-align on the mocap clock (errors in mocap frames, 10 ms; the labels of a frame are
those of the nearest IMU sample):

TAIL2
cat "$out/segmentation_mocap_clock.md"
cat <<FIG

## Figures

- [template_x_pos.svg](figures/template_x_pos.svg): the +x run's template with its start, impact
  (the default end) and ring-down (\`--end-at rest\`) points
- [slides.svg](figures/slides.svg): ‖p(t) − p(start)‖ of every slide (default, to the impact), mocap
  (grey) and IMU, per run
- [slide_errors.svg](figures/slide_errors.svg): ‖IMU‖ − ‖mocap‖ over time within every slide

Files: \`slides_<variant>.ndjson\` (one row per slide, summaries with the Lilliefors and t-test details;
variants \`default\`, \`ring_down\`, \`other_cal\`, \`resample_first\`, \`resample_first_ring_down\`,
\`true_clock\`, \`mocap\`) and the
matching \`table2_1_<variant>.md\`, \`segmentation.ndjson\` (every \`--end-at rest\` slide's start and end
error), \`runs/<run>/\` (the aligned slides, the templates and every stage's report), \`score.log\`.
FIG
} > "$out/README.md"
echo "wrote $out/README.md"
