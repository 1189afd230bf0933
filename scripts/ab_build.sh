#!/usr/bin/env bash
# ab_build.sh OLD_BIN [N]: the streaming tools of another build (OLD_BIN, e.g. a clone's
# target/release) against this one's, N alternating runs each (scripts/ab.sh, default 7),
# on the 1 M-sample inputs `make bench` leaves in bench/tmp (run it first).
set -euo pipefail
cd "$(dirname "$0")/.."
old=$1 n=${2:-7} new=target/release t=bench/tmp
[ -s "$t/zupt_in_1M.ndjson" ] || { echo "ab_build: run make bench first (bench/tmp inputs)" >&2; exit 2; }
ab() {
  local name=$1 cmd=$2
  echo "== $name"
  scripts/ab.sh "$n" old "${cmd//BIN/$old}" new "${cmd//BIN/$new}"
}
ab imutraj-stream "BIN/imutraj-stream cat $t/imu_sim_1M.ndjson"
ab orient "BIN/orient $t/orient_in_1M.ndjson"
ab zupt "BIN/zupt $t/zupt_in_1M.ndjson"
ab imu-calibrate "BIN/imu-calibrate apply --cal testdata/cli/imu-calibrate/apply.in/cal.json $t/imu_1M.ndjson"
ab vicon-align "BIN/vicon-align --mocap $t/align_mocap.ndjson $t/align_imu_1M.ndjson"
ab dynamos-segment "BIN/dynamos-segment --tasks 330 $t/segment_src/s01_t1/imu.ndjson"
