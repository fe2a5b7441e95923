#!/usr/bin/env bash
# End-to-end test of `scenic experiment --quick`: it exits 0, writes metrics.csv with the fixed
# leading columns and a row per planner, a summary.json naming every planner, well-formed PLY
# files, the figure; coverage grows over the run for the scenic planner; the ground preset and a
# JSON config run; bad options and bad configs are refused before anything is written.
set -u
scenic="$1"
plot="$2"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
py=/usr/bin/python3
"$scenic" experiment --quick --out "$dir/run" > "$dir/stdout" 2> "$dir/stderr" || { cat "$dir/stderr"; fail "experiment failed"; }
run="$dir/run"
[ -s "$run/metrics.csv" ] || fail "no metrics.csv"
head -1 "$run/metrics.csv" | grep -q '^planner,pairs,coverage,mean_error,outlier_ratio,points,path_length,seconds' || fail "bad header"
for p in scenic rrtstar prm batch; do
  grep -q "^$p," "$run/metrics.csv" || fail "no rows for $p"
  for f in "${p}_reconstruction.ply" "${p}_trajectories.ply"; do [ -s "$run/$f" ] || fail "no $f"; done
done
for f in ground_truth.ply dataset.ply scenic_particles_iter1.ply pairs.csv; do [ -s "$run/$f" ] || fail "no $f"; done
grep -q "pair 8 of 8" "$dir/stderr" || fail "no progress lines"
# summary.json parses and names every planner with its final metrics; every PLY's size matches its header.
$py - "$run" <<'PY' || fail "summary or PLY malformed"
import json, os, re, struct, sys
run = sys.argv[1]
s = json.load(open(os.path.join(run, "summary.json")))
for p in ("scenic", "rrtstar", "prm", "batch"):
    r = s["planners"][p]
    assert 0 <= r["coverage"] <= 1 and 0 <= r["outlier_ratio"] <= 1 and r["pairs"] >= 1, (p, r)
assert s["parameters"]["preset"] == "paper" and "seed" in s and "version" in s
sizes = {"float": 4, "uchar": 1, "int": 4}
for name in os.listdir(run):
    if not name.endswith(".ply"):
        continue
    data = open(os.path.join(run, name), "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    assert header[0] == "ply" and header[1] == "format binary_little_endian 1.0", name
    expected, count = 0, 0
    for line in header:
        if line.startswith("element"):
            count = int(line.split()[2])
        elif line.startswith("property"):
            expected += count * sizes[line.split()[1]]
    assert len(data) - end == expected, (name, len(data) - end, expected)
PY
# Coverage of the scenic planner: last row greater than the first.
first=$(grep '^scenic,' "$run/metrics.csv" | head -1 | cut -d, -f3)
last=$(grep '^scenic,' "$run/metrics.csv" | tail -1 | cut -d, -f3)
awk -v a="$first" -v b="$last" 'BEGIN { exit !(b > a) }' || fail "coverage did not grow ($first -> $last)"
# The figure: a PNG.
"$py" "$plot" "$run" > /dev/null || fail "plot script failed"
head -c 8 "$run/figure5.png" | od -An -tx1 | grep -q "89 50 4e 47 0d 0a 1a 0a" || fail "figure5.png is not a PNG"
# Ground preset with a JSON config (a gamma sweep of two values, scenic only): figure 7 appears.
cat > "$dir/config.json" <<'JSON'
{"planners": ["scenic"], "gamma": [0.3, 1], "pairs": 4}
JSON
"$scenic" experiment --preset ground --quick --config "$dir/config.json" --out "$dir/ground" > /dev/null 2> "$dir/ground.err" ||
  { cat "$dir/ground.err"; fail "ground preset with config failed"; }
$py -c "import json,sys; s=json.load(open(sys.argv[1])); p=s['parameters']; assert p['preset']=='ground' and p['goal_space']=='se2' and p['alpha']==7 and p['inlier_threshold']==0.1 and p['gammas']==[0.3,1], p; assert set(s['planners'])=={'scenic_gamma0.3','scenic_gamma1'}, s['planners'].keys()" "$dir/ground/summary.json" || fail "ground summary"
"$py" "$plot" "$dir/ground" > /dev/null && [ -s "$dir/ground/figure7_gamma.png" ] || fail "no figure 7"
# Refusals: nothing written.
echo '{"pairz": 3}' > "$dir/bad.json"
echo '{"pairs": ' > "$dir/broken.json"
for args in "--config $dir/bad.json" "--config $dir/broken.json" "--pairs 3x" "--gamma 2" "--preset moon" "--planners scenic,astar" "--alpha nan"; do
  if "$scenic" experiment --quick $args --out "$dir/refused" > /dev/null 2> "$dir/err"; then fail "accepted: $args"; fi
  [ -s "$dir/err" ] || fail "no message for: $args"
  [ ! -e "$dir/refused" ] || fail "wrote output for: $args"
done
echo PASS
