#!/usr/bin/env bash
# cohort_test.sh [BIN] — scripts/cohort.sh end to end on two short sessions synthesised from
# real trials (testdata/ue_adl ADL003DL1, ADL003DL2; imu-sim session, 2 tasks, bluebuddy): the
# first run does both, a second does nothing, a removed .done redoes that recording only, and a
# bad manifest is refused naming its line. Prints `cohort-test: N passed, M failed`.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=${1:-$here/../target/debug}
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
pass=0 fail=0
check() { if eval "$2"; then pass=$((pass + 1)); else fail=$((fail + 1)); echo "cohort-test: FAILED: $1" >&2; fi; }
"$bin/imu-sim" calib --out "$work/calib" --seed 1 --noise bluebuddy > /dev/null
"$bin/imu-calibrate" fit --out "$work/cal.json" "$work/calib/imu.ndjson"
for r in ADL003DL1 ADL003DL2; do
  gzip -dc "$here/../testdata/ue_adl/$r.ndjson.gz" > "$work/src.ndjson"
  "$bin/imu-sim" session --out "$work/$r" --mocap "$work/src.ndjson" --markers O=O,X=X,Y=Y \
    --x-toward H1,H2,H3,H4 --tasks 2 --seed 1 --noise bluebuddy --subject 3 --trial "${r:6}" > /dev/null
done
# Tape-measure values of the kind a lab types (m); not taken from these recordings' mocap.
echo '{"h1": 0.33, "h2": 0.26, "h3": 0.10}' > "$work/body_3.json"
cat > "$work/cohort.csv" <<CSV
name,imu,mocap,subject,trial,tasks,cal,body
S3_L1,ADL003DL1/imu.ndjson,ADL003DL1/mocap.ndjson,3,L1,2,cal.json,body_3.json
S3_L2,ADL003DL2/imu.ndjson,ADL003DL2/mocap.ndjson,3,L2,2,cal.json,body_3.json
CSV
out="$work/out"
"$here/cohort.sh" --manifest "$work/cohort.csv" --out "$out" --jobs 2 --bin "$bin" > "$work/run1.log" 2>&1; st=$?
check "first run succeeds" "[ $st -eq 0 ] || { cat $work/run1.log >&2; false; }"
check "both recordings done" '[ -f "$out/S3_L1/.done" ] && [ -f "$out/S3_L2/.done" ]'
check "reports and index" '[ -f "$out/S3_L1/report.html" ] && grep -q S3_L2/report.html "$out/index.html"'
check "per-subject summary" 'grep -q "\"by\":\"subject\"" "$out/summary_by_subject.ndjson"'
check "cohort table names 4 tasks" 'grep -q "4 tasks scored" "$out/table.md"'
before=$(stat -c %Y "$out/S3_L1/scores.ndjson")
rm "$out/S3_L2/.done"
"$here/cohort.sh" --manifest "$work/cohort.csv" --out "$out" --jobs 2 --bin "$bin" > "$work/run2.log" 2>&1; st=$?
check "resume succeeds" "[ $st -eq 0 ]"
check "resume leaves a done recording alone" '[ "$(stat -c %Y "$out/S3_L1/scores.ndjson")" = "$before" ]'
check "resume redoes the undone one" '[ -f "$out/S3_L2/.done" ]'
printf 'name,imu\nS1,x.ndjson\n' > "$work/bad.csv"
"$here/cohort.sh" --manifest "$work/bad.csv" --out "$work/bad" --bin "$bin" > "$work/bad.log" 2>&1; st=$?
check "bad manifest refused" '[ '$st' -ne 0 ] && grep -q "bad.csv:1: missing column" "$work/bad.log"'
echo "cohort-test: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
