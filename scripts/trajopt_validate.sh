#!/usr/bin/env bash
# Validation of trajopt on a cohort: per-subject measurements from the mocap displacement
# (trajopt measure, as the thesis did), trajopt run on every recording, then the error table
# of pos_zupt, pos_mj and pos_opt against ref_task (trajopt eval --require-best pos_opt).
#
# Usage: scripts/trajopt_validate.sh DIR [run flags...]
#   DIR holds sNN_tM/input.ndjson (from `trajopt synth` or `trajopt from-truth`).
#   Writes DIR/sNN_tM/out.ndjson, DIR/sNN/subject.json, DIR/table.json; prints the table.
# Usage: scripts/trajopt_validate.sh --chapter3 DIR [run flags...]
#   DIR is a `make chapter3` directory (recordings/sNN_tM/zupt.ndjson, subjects/sNN.json):
#   trajopt runs on every recording's zupt.ndjson with the subject's file into DIR/opt/
#   (removed afterwards), then `trajopt eval` writes DIR/trajopt_table.json: flags can be
#   tried without re-running the front of the pipeline.
set -euo pipefail
BIN=${BIN:-target/release/trajopt}
if [ "${1:-}" = --chapter3 ]; then
  dir=$2
  shift 2
  mkdir -p "$dir/opt"
  trap 'rm -rf "$dir/opt"' EXIT
  for r in "$dir"/recordings/s*_t*; do
    s=$(basename "$r" | sed 's/_t[0-9]*$//')
    "$BIN" "$r/zupt.ndjson" --subject "$dir/subjects/$s.json" "$@" > "$dir/opt/$(basename "$r").ndjson"
  done
  "$BIN" eval "$dir"/opt/*.ndjson --json "$dir/trajopt_table.json" --require-best pos_opt
  exit
fi
dir=$1
shift
for s in $(ls -d "$dir"/s*_t* | sed 's/_t[0-9]*$//' | sort -u); do
  "$BIN" measure "$s"_t*/input.ndjson > "$s.subject.json"
  for r in "$s"_t*; do
    "$BIN" "$r/input.ndjson" --subject "$s.subject.json" --report "$r/report.json" "$@" > "$r/out.ndjson"
  done
done
"$BIN" eval "$dir"/s*_t*/out.ndjson --json "$dir/table.json" --require-best pos_opt
