#!/usr/bin/env bash
# single_task_batch.sh [BIN] [OUT] — issue 20 item 6's batch: every real UE-ADL drinking trial
# of testdata/ue_adl as the common lab export, one task per file (imu-sim from-mocap --hold 1:
# the trial with 1-s holds at its speed minima, no alignment wave), through
# scripts/reconstruct.sh --tasks 1 with a typed-in body (never the trial's own mocap).
# Prints one line per trial (ok, or the stage that failed) and the count; exit 1 if any failed.
set -uo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin=${1:-$here/../target/release}
out=${2:-$(mktemp -d)}
mkdir -p "$out"
"$bin/imu-sim" calib --out "$out/calib" --seed 1 --noise bluebuddy > /dev/null
"$bin/imu-calibrate" fit --out "$out/cal.json" "$out/calib/imu.ndjson"
echo '{"h1": 0.33, "h2": 0.26, "h3": 0.10}' > "$out/body.json"
ok=0 bad=0
for f in "$here"/../testdata/ue_adl/ADL*.ndjson.gz; do
  r=$(basename "$f" .ndjson.gz)
  gzip -dc "$f" > "$out/src.ndjson"
  "$bin/imu-sim" from-mocap --out "$out/$r/sim" --mocap "$out/src.ndjson" --markers O=O,X=X,Y=Y \
    --hold 1 --seed 1 --noise bluebuddy > /dev/null 2> "$out/$r.sim.log" || { echo "$r: imu-sim failed"; bad=$((bad + 1)); continue; }
  if "$here/reconstruct.sh" --bin "$bin" --imu "$out/$r/sim/imu.ndjson" --mocap "$out/$r/sim/mocap.ndjson" \
      --cal "$out/cal.json" --subject "$out/body.json" --tasks 1 --out "$out/$r/run" --label "$r" 2> "$out/$r.log" \
      && [ -s "$out/$r/run/scores.ndjson" ]; then
    ok=$((ok + 1))
    echo "$r: ok $(python3 -c "import json,sys; s=json.load(open(sys.argv[1])); t=s['tasks']; print(len(t), 'task(s),', sum(1 for x in t if x.get('complete', True)), 'complete')" "$out/$r/run/segment.json" 2>/dev/null)"
  else
    bad=$((bad + 1)); echo "$r: FAILED: $(grep -v '^reconstruct:' "$out/$r.log" | tail -1)"
  fi
  rm -f "$out/$r/sim/"*.ndjson "$out/$r/run/"*.ndjson.tmp
done
echo "single-task batch: $ok of $((ok + bad)) trials reconstructed end to end ($out)"
# Their errors together (every participant: a check, not a held-out result).
cat "$out"/*/run/scores.ndjson > "$out/scores.ndjson" 2> /dev/null
"$bin/score" --from-rows --format table "$out/scores.ndjson" 2> /dev/null | sed -n '/^| method/,/^$/p' 
[ "$bad" -eq 0 ]
