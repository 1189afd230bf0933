#!/usr/bin/env bash
# ab.sh N NAME_A CMD_A NAME_B CMD_B: run the two commands alternately N times each (output to
# /dev/null) and print the best and median wall time of each. On a shared VM whose speed moves
# from minute to minute, alternating runs compare two builds fairly; make bench's best of 3 is
# one sample of a moving target.
set -euo pipefail
[ $# -eq 5 ] || { echo "usage: $0 N NAME_A CMD_A NAME_B CMD_B" >&2; exit 2; }
n=$1
for _ in $(seq "$n"); do
  for pair in "$2|$3" "$4|$5"; do
    name=${pair%%|*}
    cmd=${pair#*|}
    s=$(date +%s.%N)
    bash -c "$cmd" > /dev/null
    e=$(date +%s.%N)
    echo "$name $(awk -v a="$s" -v b="$e" 'BEGIN { printf "%.3f", b - a }')"
  done
done | sort -k1,1 -k2,2n | awk '
  { t[$1, ++n[$1]] = $2 }
  END { for (k in n) { m = n[k]; med = (m % 2) ? t[k, (m + 1) / 2] : (t[k, m / 2] + t[k, m / 2 + 1]) / 2;
        printf "%-16s best %.3f s  median %.3f s  (%d runs)\n", k, t[k, 1], med, m } }'
