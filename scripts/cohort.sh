#!/usr/bin/env bash
# cohort.sh — run scripts/reconstruct.sh on every recording of a cohort, in parallel, resumably
# (issue 21 item 7).
#
# Usage:
#   scripts/cohort.sh --manifest COHORT.csv --out DIR [--jobs N] [--bin DIR] [--title TEXT]
#       [-- reconstruct.sh flags for every recording, e.g. --segment-flags "..."]
#
# COHORT.csv has a header row and one row per recording; columns (any order; paths relative to
# the manifest's folder):
#   name     the recording's name (its folder under DIR), unique
#   imu      IMU stream (imutraj schema: convert lab files with imu-import first)
#   mocap    mocap stream (mocap-import)
#   subject  subject label, for the per-subject summary
#   trial    trial label
#   tasks    number of drinking tasks K in the recording
#   cal      imu-calibrate fit output, or `none` for a factory-calibrated sensor
#   body     SUBJECT.json with h1, h2, h3 (m) from a tape measure (never the scored trial's mocap)
#
# Writes DIR/cohort.mk (one make rule per recording) and runs it with `make -j N`. Each
# recording is done when DIR/NAME/.done exists (written after reconstruct.sh succeeds), so a
# second run after an interruption or a failure redoes only what is not done. Then
# DIR/scores.ndjson (every task row), DIR/summary_by_subject.ndjson, DIR/table.md and
# DIR/index.html (imutraj-report index of the per-recording report.html). A failed recording
# is named with its log (DIR/NAME.log); the others go on (make -k) and the run exits 1.
# The same steps are stateless per recording, so a larger cohort runs as a GNU parallel job or
# a Slurm array (README, "A cohort").
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
bin="$here/../target/release"
jobs=$(nproc 2>/dev/null || echo 2)
manifest="" out="" title="cohort"
while [ $# -gt 0 ]; do
  case "$1" in
    --manifest) manifest=$2; shift 2 ;;
    --out) out=$2; shift 2 ;;
    --jobs) jobs=$2; shift 2 ;;
    --bin) bin=$2; shift 2 ;;
    --title) title=$2; shift 2 ;;
    --) shift; break ;;
    -h|--help) sed -n '2,29p' "$0"; exit 0 ;;
    *) echo "cohort.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
for v in manifest out; do
  if [ -z "${!v}" ]; then echo "cohort.sh: --$v is required (see --help)" >&2; exit 2; fi
done
[ -f "$manifest" ] || { echo "cohort.sh: $manifest: no such file" >&2; exit 2; }
mkdir -p "$out"
out=$(cd "$out" && pwd)
python3 "$here/cohort_make.py" "$manifest" "$out" "$bin" "$here" "$@" > "$out/cohort.mk.tmp"
mv "$out/cohort.mk.tmp" "$out/cohort.mk"
status=0
make --no-print-directory -k -j "$jobs" -f "$out/cohort.mk" recordings || status=1
make --no-print-directory -f "$out/cohort.mk" TITLE="$title" summary || status=1
exit $status
