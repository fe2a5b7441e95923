#!/usr/bin/env bash
# End-to-end test of `scenic experiment --quick`: it exits 0, writes metrics.csv with the fixed
# leading columns and a row per planner, a summary.json naming every planner, and coverage grows
# over the run for the scenic planner.
set -u
scenic="$1"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
"$scenic" experiment --quick --out "$dir" > "$dir/stdout" 2> "$dir/stderr" || { cat "$dir/stderr"; fail "experiment failed"; }
[ -s "$dir/metrics.csv" ] || fail "no metrics.csv"
head -1 "$dir/metrics.csv" | grep -q '^planner,pairs,coverage,mean_error,outlier_ratio,points,path_length,seconds' || fail "bad header"
for p in scenic rrtstar prm batch; do
  grep -q "^$p," "$dir/metrics.csv" || fail "no rows for $p"
  grep -q "\"$p\"" "$dir/summary.json" || fail "summary lacks $p"
done
grep -q "pair 8 of 8" "$dir/stderr" || fail "no progress lines"
# Coverage of the scenic planner: last row greater than the first.
first=$(grep '^scenic,' "$dir/metrics.csv" | head -1 | cut -d, -f3)
last=$(grep '^scenic,' "$dir/metrics.csv" | tail -1 | cut -d, -f3)
awk -v a="$first" -v b="$last" 'BEGIN { exit !(b > a) }' || fail "coverage did not grow ($first -> $last)"
echo PASS
