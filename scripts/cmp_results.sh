#!/usr/bin/env bash
# cmp_results.sh OLD NEW: compare two results folders (e.g. `make chapter3 CH3=OLD` on one
# build and `CH3=NEW` on another) file by file, after writing NEW's own path as OLD's and
# dropping the wall-clock lines ("solve_ms"). Prints each file that differs and a closing
# `cmp_results: N passed, M failed`; exits 1 when any file differs or is missing.
set -euo pipefail
[ $# -eq 2 ] || { echo "usage: $0 OLD NEW" >&2; exit 2; }
old=${1%/} new=${2%/}
pass=0 fail=0
clock='/"solve_ms"/d; / s wall on this machine/d'
norm() { sed -e "s|$new|$old|g" -e "$clock" "$1"; }
while IFS= read -r f; do
  if [ ! -f "$new/$f" ]; then echo "missing in $new: $f"; fail=$((fail + 1)); continue; fi
  if cmp -s <(norm "$new/$f") <(sed -e "$clock" "$old/$f"); then pass=$((pass + 1))
  else echo "differs: $f"; fail=$((fail + 1)); fi
done < <(cd "$old" && find . -type f | sort)
extra=$(comm -13 <(cd "$old" && find . -type f | sort) <(cd "$new" && find . -type f | sort) | wc -l)
[ "$extra" -eq 0 ] || { echo "$extra files only in $new"; fail=$((fail + extra)); }
echo "cmp_results: $pass passed, $fail failed"
[ "$fail" -eq 0 ]
