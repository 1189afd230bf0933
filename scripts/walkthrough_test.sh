#!/usr/bin/env bash
# walkthrough_test.sh [BIN] — the README's "Your own recordings" walk-through, run as a test
# (issue 20 item 7). Each step is the README's command; the lab's files are stood in for by
# a real Vicon Nexus CSV excerpt (testdata/import/ue_adl), imucal's raw-count calibration
# session (testdata/calib) and one drinking task synthesised from a real trial, written as a
# device CSV. Prints `walkthrough-test: N passed, M failed`.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root="$here/.."
bin=${1:-$root/target/debug}
PATH="$bin:$PATH"
w=$(mktemp -d); trap 'rm -rf "$w"' EXIT
pass=0 fail=0
check() { if eval "$2"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "walkthrough-test: FAILED: $1" >&2; fi; }

# 1. Mocap: list the file's markers, then convert with the cluster named (README step 1).
mocap-import --list "$root/testdata/import/ue_adl/ADL001DR1_head.csv" > "$w/markers.txt"
check "mocap-import --list names the cluster markers" 'grep -qx RLAR1 "$w/markers.txt" && grep -qx RLAR4 "$w/markers.txt"'
mocap-import --markers O=RLAR1,X=RLAR2,Y=RLAR4 "$root/testdata/import/ue_adl/ADL001DR1_head.csv" > "$w/head_mocap.ndjson"
check "mocap-import --markers writes O, X, Y" 'head -n 1 "$w/head_mocap.ndjson" | grep -q "\"markers\":{\"O\":"'

# The stand-in recording: one task from real kinematics (its mocap is the converted stream).
gzip -dc "$root/testdata/ue_adl/ADL003DL1.ndjson.gz" > "$w/src.ndjson"
imu-sim from-mocap --out "$w/sim" --mocap "$w/src.ndjson" --markers O=O,X=X,Y=Y --hold 1 --seed 1 --noise bluebuddy > /dev/null
imutraj-stream to-csv "$w/sim/imu.ndjson" | cut -d, -f1-10 > "$w/device.csv"

# 2. IMU: the device's CSV into a stream (README step 2).
imu-import "$w/device.csv" > "$w/imu.ndjson"
check "imu-import reads the device CSV" '[ "$(grep -c . "$w/imu.ndjson")" = "$(($(grep -c . "$w/device.csv") - 1))" ]'

# 3. Calibration: SI session, raw-count session (--raw), or none (README step 3).
imu-sim calib --out "$w/calib" --seed 1 --noise bluebuddy > /dev/null
imu-calibrate fit --out "$w/cal.json" "$w/calib/imu.ndjson" 2> /dev/null
check "imu-calibrate fit" '[ -s "$w/cal.json" ]'
imu-import --acc-unit counts --gyr-unit counts --rate 204.8 "$root/testdata/calib/annotated_session_compact.csv" > "$w/raw.ndjson"
imu-calibrate fit --raw --method ferraris --angle -360 --rate 204.8 --out "$w/raw_cal.json" "$w/raw.ndjson" 2> /dev/null
check "raw-count session fits and equals imucal's snapshot" 'python3 - "$w/raw_cal.json" "$root/testdata/calib/expected_cal_of_annotated_session.json" <<PY
import json, sys
a, e = (json.load(open(p)) for p in sys.argv[1:3])
def flat(x):
    return [v for r in x for v in (r if isinstance(r, list) else [r])]
worst = max(abs(u - v) / max(1.0, abs(v)) for k in ["K_a", "R_a", "b_a", "K_g", "R_g", "K_ga", "b_g"]
            for u, v in zip(flat(a[k]), flat(e[k])))
sys.exit(0 if worst < 1e-9 else f"relative difference {worst}")
PY'
imu-calibrate apply --cal "$w/raw_cal.json" "$w/raw.ndjson" > "$w/raw_applied.ndjson"
check "raw-count calibration applies to counts" 'python3 -c "
import json, math, sys
n = [math.dist(json.loads(l)[\"acc\"], [0, 0, 0]) for l in open(sys.argv[1]) if json.loads(l).get(\"pose\") in (\"x+\", \"x-\", \"y+\", \"y-\", \"z+\", \"z-\")]
sys.exit(0 if abs(sum(n) / len(n) - 9.81) < 0.05 else sum(n) / len(n))" "$w/raw_applied.ndjson"'

# 4. The whole pipe on one task, with its report (README step 4).
echo '{"h1": 0.33, "h2": 0.26, "h3": 0.10}' > "$w/subject.json"
"$here/reconstruct.sh" --bin "$bin" --imu "$w/imu.ndjson" --mocap "$w/sim/mocap.ndjson" --cal "$w/cal.json" \
  --subject "$w/subject.json" --tasks 1 --subject-label 3 --trial-label L1 --out "$w/out" --report 2> "$w/run.log"
check "reconstruct.sh --tasks 1 scores the task" 'grep -q "\"method\":\"pos_opt\"" "$w/out/scores.ndjson"'
check "the report is written" 'grep -q "<svg" "$w/out/report.html"'
check "labels reach the scores" 'grep -q "\"subject\":3,\"trial\":\"L1\"" "$w/out/scores.ndjson"'
# A factory-calibrated sensor (here: this one, calibrated once beforehand) skips the step.
imu-calibrate apply --cal "$w/cal.json" "$w/imu.ndjson" > "$w/imu_factory.ndjson"
"$here/reconstruct.sh" --bin "$bin" --imu "$w/imu_factory.ndjson" --mocap "$w/sim/mocap.ndjson" --cal none \
  --subject "$w/subject.json" --tasks 1 --out "$w/out_none" 2> /dev/null
check "--cal none runs" '[ -s "$w/out_none/scores.ndjson" ] && grep -q "\"cal\": \"none\"" "$w/out_none/calibrate.json"'

# 5. What goes wrong is named, and leaves nothing behind (README step 5).
"$here/reconstruct.sh" --bin "$bin" --imu "$w/device.csv" --mocap "$w/sim/mocap.ndjson" --cal "$w/cal.json" \
  --subject "$w/subject.json" --tasks 1 --out "$w/bad" 2> "$w/bad.log"; st=$?
check "a CSV given as the stream is refused, naming imu-import" '[ '$st' = 1 ] && grep -q "convert it with imu-import" "$w/bad.log"'
"$here/reconstruct.sh" --bin "$bin" --imu "$w/imu.ndjson" --mocap "$w/head_mocap.ndjson" --cal "$w/cal.json" \
  --subject "$w/subject.json" --tasks 1 --out "$w/bad2" 2> "$w/bad2.log"; st=$?
check "a mocap from another trial fails, naming the stage" '[ '$st' != 0 ] && grep -q "^vicon-align: " "$w/bad2.log"'
check "no temporary file is left" '[ -z "$(ls "$w"/bad2/*.tmp 2> /dev/null)" ]'
echo "walkthrough-test: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
