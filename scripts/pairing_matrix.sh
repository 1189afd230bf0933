#!/usr/bin/env bash
# pairing_matrix.sh DIR... — the margin of vicon-align's pairing check (docs/vicon-align.md,
# "Pairing") on simulated chapter-3 cohorts. Each DIR is a `make chapter3` / `chapter3-tune`
# output (DIR/cal.json, DIR/sim/<rec>/{imu,mocap}.ndjson). Every IMU is aligned against its
# own mocap, every other trial of its participant and every ninth trial of the others, with
# --max-residual inf; prints the residual ratio ρ of the right pairings and of the wrong ones
# that pass the clock search (most are refused by it already).
set -euo pipefail
bin=${IMUTRAJ_BIN:-target/release}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
recs=()
for d in "$@"; do for s in "$d"/sim/ADL*/; do [ -f "$s/imu.ndjson" ] && recs+=("${s%/}"); done; done
for a in "${recs[@]}"; do
  n=$(basename "$a")
  "$bin/imu-calibrate" apply --cal "$(dirname "$(dirname "$a")")/cal.json" < "$a/imu.ndjson" > "$tmp/imu.ndjson"
  i=0
  for b in "${recs[@]}"; do
    m=$(basename "$b")
    if [ "${n:0:6}" != "${m:0:6}" ]; then i=$((i + 1)); [ $((i % 9)) -ne 0 ] && continue; fi
    kind=wrong; [ "$n" = "$m" ] && kind=right
    if "$bin/vicon-align" --mocap "$b/mocap.ndjson" --max-residual inf --report "$tmp/r.json" \
        < "$tmp/imu.ndjson" > /dev/null 2> /dev/null; then
      python3 -c 'import json,sys; print(sys.argv[1], json.load(open(sys.argv[2]))["pairing"]["residual_ratio"])' \
        "$kind" "$tmp/r.json"
    else
      echo "$kind refused-by-clock"
    fi
  done
done | python3 -c '
import sys
rows = [l.split() for l in sys.stdin]
for kind in ("right", "wrong"):
    rho = sorted(float(r[1]) for r in rows if r[0] == kind and r[1] != "refused-by-clock")
    n = sum(1 for r in rows if r[0] == kind)
    span = f"rho {rho[0]:.3f}-{rho[-1]:.3f}" if rho else "none"
    print(f"{kind}: {n} pairings, {n - len(rho)} refused by the clock search, the rest {span}")
'
