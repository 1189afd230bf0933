#!/bin/sh
# Writes results/chapter2/README.md from the files scripts/chapter2.sh made.
#   scripts/chapter2_report.sh OUT_DIR SEED NOISE SECONDS
set -eu
out=$1; seed=$2; noise=$3; secs=$4
{
cat <<HEAD
# Chapter 2 reproduction: the workbench cart (simulated data)

Produced by \`make chapter2\` (\`scripts/chapter2.sh\`, ${secs} s wall on this machine): \`imu-sim bench\`
simulates four runs of 30 slides of ≈ 15 cm (seed ${seed}, noise preset \`${noise}\`; sensor +x, −x, +y, −y
along the rail), \`imu-sim calib\` a calibration session of the same sensor. Every run goes through one
shell pipe of the tools:

    imu-calibrate apply | orient --fixed-frame 60 | slide-segment --count 30 | zupt | vicon-align --mocap …

gravity removed by the mean of the first static minute in the sensor frame (the cart does not rotate),
slides found by template matching (thesis §2.3.3, points placed by the documented rule of
docs/slide-segment.md, each slide's start refined on its own signal), each slide double-integrated from rest, and only then brought onto the mocap
clock, where \`score slides\` compares the final displacement with the mocap's between the same instants.

**These are results on simulated data**, not the thesis's workbench recordings (not public). They are
set beside the thesis's numbers for orientation, not as a reproduction of them.

## Table 2.1 (final displacement per slide)

HEAD
cat "$out/table2_1.md"
cat <<MID

## Beside the thesis

| | thesis (real cart, Table 2.1) | this run (simulated) |
|---|---|---|
| final-displacement error | 1.0–1.2 cm, 6.4–6.9 % of the movement | see the table above (\`error (cm)\`, \`error (%)\`) |
| IMU vs Vicon, paired t-test | no significant difference | see \`p (t-test)\` above |

The simulated sensor is better than a real one in the ways that matter here: its accelerometer is an
ideal integrating sensor with calibrated scale and white noise only, the cart runs on perfectly
straight rails and the simulated markers have sub-millimetre noise, so the remaining error is
millimetres. With a spread that small, a systematic offset of a fraction of a millimetre (the start
point one sample early at rest, the residual ring-down at the end point) is enough to make the paired t-test
significant even though the error is ten times below the thesis's: significance here measures
the spread, not the size of the error.

## The order of the steps matters

The thesis resampled the IMU onto the Vicon clock first (linear interpolation, MATLAB \`interp1\`) and
integrated at the mocap rate. The same slides processed in that order
(\`imu-calibrate apply | vicon-align | orient --fixed-frame 60 | slide-segment | zupt\`):

MID
cat "$out/table2_1_resample_first.md"
cat <<TAIL

Linear interpolation of the collision (a jump of ≈ 20 m/s² and a 12–18 Hz ring-down with peaks of
≈ 70 m/s²) from 115 Hz onto 100 Hz does not preserve its integral: the velocity left after the impact
is several cm/s and the slide's displacement is off by centimetres. Integrating at the sensor's own
rate and resampling the integrated position, which is at rest at both ends of a slide, avoids it.

## Segmentation against the truth

Start and end of every slide against the simulator's true slide (first and last sample of
\`task\` = k in truth.ndjson; a slide ends when its collision envelope has decayed to 1 %),
on the IMU clock where \`slide-segment\` runs (errors in IMU samples, 8.7 ms; truth mapped with
vicon-align's delay and drift):

TAIL
cat "$out/segmentation_imu_clock.md"
cat <<TAIL2

and after vicon-align on the mocap clock (errors in mocap frames, 10 ms; the labels of a frame are
those of the nearest IMU sample):

TAIL2
cat "$out/segmentation_mocap_clock.md"
cat <<FIG

## Figures

- [template_x_pos.svg](figures/template_x_pos.svg): the +x run's template with its start and end points
- [slides.svg](figures/slides.svg): ‖p(t) − p(start)‖ of every slide, mocap (grey) and IMU, per run
- [slide_errors.svg](figures/slide_errors.svg): ‖IMU‖ − ‖mocap‖ over time within every slide

Files: \`slides_scored.ndjson\` (one row per slide, summaries with the Lilliefors and t-test details),
\`segmentation.ndjson\` (every slide's start and end error), \`runs/<run>/\` (the aligned slides, the
template and every stage's report), \`score.log\`.
FIG
} > "$out/README.md"
echo "wrote $out/README.md"
