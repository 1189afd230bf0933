#!/usr/bin/env bash
# real_kinematics.sh OUT [BIN]: the pipeline on IMU synthesised from real human drinking
# kinematics (../shared/data/ue_adl, Vicon Nexus CSV), report participants only (ADL005,
# ADL007, ADL008; ADL001, 003 and 004 are kept for tuning). Each drinking trial's forearm
# cluster (RLAR/LLAR) becomes a one-task session (`imu-sim from-mocap --hold 1`, typical
# sensor, seed 1), run through scripts/reconstruct.sh; the body measurements of a trial
# come from the participant's *other* trials (`trajopt measure`), never from the scored
# one (a participant none of whose other trials segments into four phases gets no optimised
# estimate). Writes OUT/table.md (score's Table 3.1 layout, cm and % ROM). BIN defaults to
# target/release; give another build's to compare two builds on the same sessions.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
out=$1 bin=${2:-$root/target/release}
data=$root/../shared/data/ue_adl
[ -d "$data" ] || { echo "real_kinematics: $data absent" >&2; exit 1; }
mkdir -p "$out"
"$bin/imu-sim" calib --out "$out/calib" --seed 1 > /dev/null
"$bin/imu-calibrate" fit --acc-bias norm --out "$out/cal.json" "$out/calib/imu.ndjson"
recs=()
for csv in "$data"/ADL00[578]D[LR][0-9].csv; do
  name=$(basename "$csv" .csv) side=${name:7:1} p=$((10#${name:3:3})) trial=${name:8}
  r=$out/$name
  "$bin/mocap-import" --markers "O=${side}LAR1,X=${side}LAR2,Y=${side}LAR4,A=${side}LAR3" "$csv" > "$out/$name.mocap.ndjson"
  "$bin/imu-sim" from-mocap --out "$r/sim" --mocap "$out/$name.mocap.ndjson" --markers O=O,X=X,Y=Y \
    --hold 1 --subject "$p" --trial "$side$trial" --seed 1 > /dev/null
  "$root/scripts/reconstruct.sh" --bin "$bin" --stage front --imu "$r/sim/imu.ndjson" --mocap "$r/sim/mocap.ndjson" \
    --cal "$out/cal.json" --tasks 1 --out "$r" --label "$name" 2> "$r.log"
  recs+=("$name")
done
zupts=() trajs=() nomeasure=()
for name in "${recs[@]}"; do
  zupts+=("$out/$name/zupt.ndjson")
  others=()
  for o in "${recs[@]}"; do [ "${o:0:6}" = "${name:0:6}" ] && [ "$o" != "$name" ] && others+=("$out/$o/zupt.ndjson"); done
  # No other trial with its four phases segmented: no measurements, so no optimised estimate.
  if ! "$bin/trajopt" measure "${others[@]}" > "$out/$name/subject.json" 2>> "$out/$name.log"; then
    nomeasure+=("$name"); continue
  fi
  "$root/scripts/reconstruct.sh" --bin "$bin" --stage back --subject "$out/$name/subject.json" --out "$out/$name" \
    --label "$name" 2>> "$out/$name.log"
  trajs+=("$out/$name/trajectories.ndjson")
done
{
  echo "ZUPT, all ${#recs[@]} trials:"
  "$bin/score" --ref ref_task --est ZUPT=pos_zupt --format table "${zupts[@]}"
  echo
  echo "ZUPT and optimised, the ${#trajs[@]} trials with measurements (none for: ${nomeasure[*]:-})"
  "$bin/score" --ref ref_task --est ZUPT=pos_zupt --est optimised=pos_opt --format table "${trajs[@]}"
} > "$out/table.md" 2> "$out/score.log"
echo "real_kinematics: ${#recs[@]} trials -> $out/table.md"
