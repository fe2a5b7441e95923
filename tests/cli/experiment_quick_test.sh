#!/usr/bin/env bash
# End-to-end test of `scenic experiment --quick`: it exits 0, writes metrics.csv with the fixed
# leading columns and a row per planner, a summary.json naming every planner, well-formed PLY
# files, the figure; coverage grows over the run for the scenic planner; the ground preset and a
# JSON config run; bad options and bad configs are refused before anything is written; the world
# cache gives the same results as a computed world, and a corrupt cache file is rebuilt.
set -u
scenic="$1"
plot="$2"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
export XDG_CACHE_HOME="$dir/xdg"  # the default world cache, this test's own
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
# pairs.csv tells a pair without overlap from a failed match: co-visible fraction in [0, 1], recall >= 0.
$py - "$run/pairs.csv" <<'PY' || fail "pairs.csv lacks matcher/covisible_fraction/recall"
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
assert rows and all(r["matcher"] == "synthetic" for r in rows), rows[:1]
assert all(0 <= float(r["covisible_fraction"]) <= 1 and float(r["recall"]) >= 0 for r in rows)
assert any(float(r["covisible_fraction"]) > 0.3 for r in rows)
PY
# iterations.csv: one row per agent and iteration of every active run; each agent's new pairs and
# new coverage add up to pairs.csv's (the initial pair aside); shares in [0, 1] summing to 1 when a
# goal exists; the particle costs ordered (I_p keeps the goal: none worse than the best); I_p + I_q + I_u the particle count.
$py - "$run" <<'PY' || fail "iterations.csv malformed or inconsistent with pairs.csv"
import csv, os, sys
run = sys.argv[1]
its = list(csv.DictReader(open(os.path.join(run, "iterations.csv"))))
pairs = list(csv.DictReader(open(os.path.join(run, "pairs.csv"))))
for planner in ("scenic", "rrtstar", "prm"):
    rows = [r for r in its if r["planner"] == planner]
    assert rows, planner
    assert {r["agent"] for r in rows} == {"0", "1"}, planner
    ps = [p for p in pairs if p["planner"] == planner]
    assert ps[0]["kind"] == "initial" and all(p["kind"] in ("sfm", "stereo") for p in ps[1:]), planner
    assert sum(int(r["new_pairs"]) for r in rows) == len(ps) - 1, planner
    fresh = sum(float(r["new_coverage"]) for r in rows) + float(ps[0]["new_coverage"])
    assert abs(fresh - sum(float(p["new_coverage"]) for p in ps)) < 1e-4, (planner, fresh)
    for r in rows:
        assert r["smc_status"] == "ok" and r["has_goal"] == "1", r
        shares = [float(r[k]) for k in ("goal_rays_unobserved", "goal_rays_occupied", "goal_rays_none")]
        assert all(0 <= x <= 1 for x in shares) and abs(sum(shares) - 1) < 1e-9, r
        assert float(r["best_cost"]) <= float(r["median_cost"]) <= float(r["worst_cost"]) and float(r["best_cost"]) <= float(r["goal_cost"]), r
        assert int(r["from_kept"]) + int(r["from_resampled"]) + int(r["from_uniform"]) == 200, r
        assert 0 < float(r["reachable_m3"]) <= float(r["known_free_m3"]), r
        assert float(r["move_m"]) >= 0 and r["role"] in ("independent", "mover", "partner"), r
b = [p for p in pairs if p["planner"] == "batch"]
assert b and all(p["kind"] == "batch" for p in b) and not [r for r in its if r["planner"] == "batch"]
PY
# summary.json parses and names every planner with its final metrics; every PLY's size matches its header.
$py - "$run" <<'PY' || fail "summary or PLY malformed"
import json, os, re, struct, sys
run = sys.argv[1]
s = json.load(open(os.path.join(run, "summary.json")))
for p in ("scenic", "rrtstar", "prm", "batch"):
    r = s["planners"][p]
    assert 0 <= r["coverage"] <= 1 and 0 <= r["outlier_ratio"] <= 1 and r["pairs"] >= 1, (p, r)
    if p != "batch":  # every agent-iteration's plan status, counted
        assert sum(r["plans"].values()) == 2 * len({(row.split(",")[0], row.split(",")[2]) for row in open(os.path.join(run, "iterations.csv")) if row.startswith(p + ",")}), (p, r["plans"])
assert s["parameters"]["preset"] == "paper" and "seed" in s and "version" in s
assert s["parameters"]["feature_families"] == 2, s["parameters"]  # the sweep's default, recorded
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
# The visible ground truth: no sample outside the room (6 x 5 x 2.7 m, inner corner at the origin);
# every reconstructed point farther than d_i outside the room is an outlier (error -1: its closest
# surface is unseen, or an error over d_i); summary.json reports the visible fraction, the random
# and per-planner snapping errors and the short-baseline pairs.
$py - "$run" <<'PY' || fail "visible ground truth or outliers wrong"
import json, os, sys
import numpy as np
run = sys.argv[1]
def read_ply(name):
    data = open(os.path.join(run, name), "rb").read()
    end = data.index(b"end_header\n") + len(b"end_header\n")
    header = data[:end].decode().splitlines()
    props, count, elements = [], 0, []
    for line in header:
        if line.startswith("element"):
            elements.append((line.split()[1], int(line.split()[2]), []))
        elif line.startswith("property"):
            elements[-1][2].append((line.split()[2], {"float": "<f4", "uchar": "u1", "int": "<i4"}[line.split()[1]]))
    name, count, fields = elements[0]
    return np.frombuffer(data[end:end + count * np.dtype(fields).itemsize], dtype=np.dtype(fields), count=count)
truth = read_ply("ground_truth.ply")
e = 1e-4
assert ((truth["x"] >= -e) & (truth["x"] <= 6 + e) & (truth["y"] >= -e) & (truth["y"] <= 5 + e) &
        (truth["z"] >= -e) & (truth["z"] <= 2.7 + e)).all(), "a ground-truth sample outside the room"
s = json.load(open(os.path.join(run, "summary.json")))
d_i = s["parameters"]["inlier_threshold"]
for p in ("scenic", "rrtstar", "prm", "batch"):
    pts = read_ply(p + "_reconstruction.ply")
    outside = ((pts["x"] < -d_i) | (pts["x"] > 6 + d_i) | (pts["y"] < -d_i) | (pts["y"] > 5 + d_i) |
               (pts["z"] < -d_i) | (pts["z"] > 2.7 + d_i))
    err = pts["error"][outside]
    assert ((err < 0) | (err > d_i)).all(), (p, "a point beyond d_i outside the room scored as an inlier")
    r = s["planners"][p]
    assert r["outlier_ratio"] >= outside.mean() - 1e-9, (p, r["outlier_ratio"], outside.mean())
    assert 0 <= r["short_baseline_fraction"] <= 1 and "time_capped_plans" in r, r
    if p != "batch":
        assert r["snapping"]["moves"] >= 1 and r["snapping"]["position_median_m"] >= 0, r
g = s["ground_truth"]
assert 0.3 < g["visible_fraction"] < 0.7 and g["visible_samples"] == len(truth), g
assert s["dataset"]["random_snapping"]["poses"] == 10000, s["dataset"]
PY
# The image sensor: pairs.csv counts the plane sweep's families per pair; with --sweep-families
# fronto-parallel every sweep takes that family alone, while the default takes more on some pairs.
for v in all fronto-parallel; do
  "$scenic" experiment --quick --sensor images --pairs 6 --planners scenic --sweep-families $v --out "$dir/families_$v" > /dev/null 2>&1 || fail "--sweep-families $v failed"
done
if "$scenic" experiment --quick --sweep-families some --out "$dir/bad" > /dev/null 2> "$dir/bad.err"; then fail "--sweep-families some accepted"; fi
grep -q -- "--sweep-families: must be all, found or fronto-parallel, got 'some'" "$dir/bad.err" || fail "the error does not name --sweep-families: $(cat "$dir/bad.err")"
$py - "$dir/families_all" "$dir/families_fronto-parallel" <<'PY' || fail "--sweep-families fronto-parallel swept other families"
import csv, json, os, sys
def families(run):
    rows = list(csv.DictReader(open(os.path.join(run, "pairs.csv"))))
    assert rows and all((int(r["sweep_families"]) >= 1) == (r["matcher"] == "sweep") for r in rows), rows
    return [int(r["sweep_families"]) for r in rows if r["matcher"] == "sweep"], json.load(open(os.path.join(run, "summary.json")))["parameters"]
on, p_on = families(sys.argv[1])
off, p_off = families(sys.argv[2])
assert max(on) > 1 and p_on["sweep_families"] == "all", (on, p_on)
assert off and set(off) == {1} and p_off["sweep_families"] == "fronto-parallel", (off, p_off)
# timing.csv splits the sensing: the matchers' and the triangulation's seconds lie within it.
timing = list(csv.DictReader(open(os.path.join(sys.argv[1], "timing.csv"))))
assert timing and any(float(t["matching_seconds"]) > 0 for t in timing), timing
for t in timing:
    assert 0 <= float(t["matching_seconds"]) + float(t["triangulation_seconds"]) <= float(t["sensor_seconds"]) + 1e-3, t
PY
# Reproducible: the same seed gives the same pairs byte for byte and the same metrics (but the
# timing columns), for every planner, whatever ran before it in the process.
# An impossible option: a clear error naming the field, and no output folder.
if "$scenic" experiment --quick --feature-families -1 --out "$dir/bad" > /dev/null 2> "$dir/bad.err"; then fail "--feature-families -1 accepted"; fi
grep -q -- "--feature-families: must be >= 0, got -1" "$dir/bad.err" || fail "the error does not name --feature-families: $(cat "$dir/bad.err")"
[ ! -e "$dir/bad" ] || fail "a rejected run wrote $dir/bad"
# A renamed option is refused with its new name; a value out of its declared range names the option, the range and the value.
if "$scenic" experiment --quick --voxel-size 0.1 --out "$dir/bad" > /dev/null 2> "$dir/bad.err"; then fail "--voxel-size accepted"; fi
grep -q -- "--voxel-size is now --resolution" "$dir/bad.err" || fail "the old name's error does not give the new one"
if "$scenic" experiment --quick --particles 5 --out "$dir/bad" > /dev/null 2> "$dir/bad.err"; then fail "--particles 5 accepted"; fi
grep -q -- "--particles: must be in \[10, 100000\], got 5" "$dir/bad.err" || fail "the range error does not name --particles: $(cat "$dir/bad.err")"
[ ! -e "$dir/bad" ] || fail "a rejected run wrote $dir/bad"
"$scenic" experiment --quick --planners prm --out "$dir/prm_alone" > /dev/null 2>&1 || fail "prm alone failed"
"$scenic" experiment --quick --planners prm --out "$dir/prm_again" > /dev/null 2>&1 || fail "prm again failed"
cmp -s "$dir/prm_alone/pairs.csv" "$dir/prm_again/pairs.csv" || fail "PRM pairs differ between two runs of one seed"
untimed() { cut -d, -f1-7,9 "$1" | grep "^$2,"; }
[ "$(untimed "$dir/prm_alone/metrics.csv" prm)" = "$(untimed "$dir/prm_again/metrics.csv" prm)" ] || fail "PRM metrics differ between two runs"
[ "$(untimed "$dir/prm_alone/metrics.csv" prm)" = "$(untimed "$run/metrics.csv" prm)" ] || fail "PRM metrics depend on the planners run before it"
[ "$(grep '^prm,' "$dir/prm_alone/pairs.csv")" = "$(grep '^prm,' "$run/pairs.csv")" ] || fail "PRM pairs depend on the planners run before it"
# The world cache: the first run computed the room's world and stored it, the runs after it load
# it, and a loaded world gives the results of a computed one.
grep -q '"cache": "built"' "$run/summary.json" || fail "the first run did not store its world"
ls "$XDG_CACHE_HOME/scenic"/world-*.bin > /dev/null 2>&1 || fail "no world cache file in $XDG_CACHE_HOME/scenic"
grep -q '"cache": "hit"' "$dir/prm_alone/summary.json" || fail "a later run of the same world did not load it"
"$scenic" experiment --quick --planners scenic --cache off --out "$dir/uncached" > /dev/null 2>&1 || fail "--cache off failed"
grep -q '"cache": "off"' "$dir/uncached/summary.json" || fail "--cache off: the summary does not say off"
"$scenic" experiment --quick --planners scenic --out "$dir/cached" > /dev/null 2>&1 || fail "the cached run failed"
grep -q '"cache": "hit"' "$dir/cached/summary.json" || fail "the cached run did not load the world"
for f in pairs.csv iterations.csv ground_truth.ply dataset.ply scenic_reconstruction.ply; do
  cmp -s "$dir/uncached/$f" "$dir/cached/$f" || fail "$f differs between a computed and a loaded world"
done
[ "$(untimed "$dir/uncached/metrics.csv" scenic)" = "$(untimed "$dir/cached/metrics.csv" scenic)" ] || fail "metrics differ with the cache"
for f in "$XDG_CACHE_HOME/scenic"/world-*.bin; do printf 'not a world' > "$f"; done
"$scenic" experiment --quick --planners scenic --out "$dir/recached" > /dev/null 2> "$dir/recached.err" || fail "run on a corrupt cache failed"
grep -q "world cache: .* not used: corrupt" "$dir/recached.err" || fail "a corrupt cache file was not reported: $(grep cache "$dir/recached.err")"
grep -q '"cache": "built"' "$dir/recached/summary.json" || fail "a corrupt cache file was not rebuilt"
cmp -s "$dir/uncached/pairs.csv" "$dir/recached/pairs.csv" || fail "pairs differ after rebuilding a corrupt cache"
# Coverage of the scenic planner: last row greater than the first.
first=$(grep '^scenic,' "$run/metrics.csv" | head -1 | cut -d, -f3)
last=$(grep '^scenic,' "$run/metrics.csv" | tail -1 | cut -d, -f3)
awk -v a="$first" -v b="$last" 'BEGIN { exit !(b > a) }' || fail "coverage did not grow ($first -> $last)"
# The figure: a PNG.
"$py" "$plot" "$run" > /dev/null || fail "plot script failed"
head -c 8 "$run/figure5.png" | od -An -tx1 | grep -q "89 50 4e 47 0d 0a 1a 0a" || fail "figure5.png is not a PNG"
head -c 8 "$run/trace.png" | od -An -tx1 | grep -q "89 50 4e 47 0d 0a 1a 0a" || fail "trace.png (iterations.csv) is not a PNG"
# Ground preset with a JSON config (a gamma sweep of two values, scenic only): figure 7 appears.
cat > "$dir/config.json" <<'JSON'
{"planners": ["scenic"], "gamma": [0.3, 1], "pairs": 4}
JSON
"$scenic" experiment --preset ground --quick --config "$dir/config.json" --out "$dir/ground" > /dev/null 2> "$dir/ground.err" ||
  { cat "$dir/ground.err"; fail "ground preset with config failed"; }
$py -c "import json,sys; s=json.load(open(sys.argv[1])); p=s['parameters']; assert p['preset']=='ground' and p['goal_space']=='se2' and p['alpha']==7 and p['inlier_threshold']==0.1 and p['gammas']==[0.3,1], p; assert set(s['planners'])=={'scenic_gamma0.3','scenic_gamma1'}, s['planners'].keys()" "$dir/ground/summary.json" || fail "ground summary"
"$py" "$plot" "$dir/ground" > /dev/null && [ -s "$dir/ground/figure7_gamma.png" ] || fail "no figure 7"
# Seeds: two processes, their folders, aggregate.csv/json whose means and intervals are those of
# the seeds' own metrics.csv, and the figure with bands.
# (the seeds from a JSON config: a config key like every option; each process's --seed wins over it).
echo '{"seeds": [3, 4], "jobs": 2, "pairs": 4}' > "$dir/seeds.json"
"$scenic" experiment --quick --planners scenic,rrtstar --config "$dir/seeds.json" --out "$dir/seeds" > "$dir/seeds.out" 2> "$dir/seeds.err" ||
  { cat "$dir/seeds.err"; fail "--seeds failed"; }
$py - "$dir/seeds" <<'PY' || fail "aggregate wrong"
import csv, json, math, os, sys
d = sys.argv[1]
rows = list(csv.DictReader(open(os.path.join(d, "aggregate.csv"))))
agg = json.load(open(os.path.join(d, "aggregate.json")))
assert agg["seeds"] == [3, 4] and len(agg["rows"]) == len(rows), agg["seeds"]
def final(seed, planner):
    last = [r for r in csv.DictReader(open(os.path.join(d, f"seed{seed}", "metrics.csv"))) if r["planner"] == planner][-1]
    return int(last["pairs"]), float(last["coverage"])
for planner in ("scenic", "rrtstar"):
    (p3, c3), (p4, c4) = final(3, planner), final(4, planner)
    assert p3 == p4 == 4
    r = [r for r in rows if r["planner"] == planner and not r["baseline"] and r["pairs"] == "4" and r["metric"] == "coverage"][0]
    mean, half = (c3 + c4) / 2, 12.706204736 * abs(c3 - c4) / math.sqrt(2) / math.sqrt(2)
    assert abs(float(r["mean"]) - mean) < 1e-6 and abs(float(r["ci_high"]) - mean - half) < 1e-6, (r, mean, half)
diff = [r for r in rows if r["planner"] == "scenic" and r["baseline"] == "rrtstar" and r["pairs"] == "4" and r["metric"] == "coverage"]
assert len(diff) == 1 and abs(float(diff[0]["mean"]) - ((final(3, "scenic")[1] - final(3, "rrtstar")[1]) + (final(4, "scenic")[1] - final(4, "rrtstar")[1])) / 2) < 1e-6
PY
# --aggregate-only recomputes the same aggregate from the folders, running nothing.
mv "$dir/seeds/aggregate.csv" "$dir/aggregate.first.csv"
"$scenic" experiment --seeds 3-4 --aggregate-only --out "$dir/seeds" > /dev/null 2>&1 || fail "--aggregate-only failed"
cmp -s "$dir/seeds/aggregate.csv" "$dir/aggregate.first.csv" || fail "--aggregate-only gave another aggregate"
[ ! -e "$dir/seeds/seed5" ] || fail "--aggregate-only ran something"
"$py" "$plot" "$dir/seeds" > /dev/null && head -c 8 "$dir/seeds/figure5.png" | od -An -tx1 | grep -q "89 50 4e 47" || fail "no banded figure 5"
# Refusals: nothing written.
echo '{"pairz": 3}' > "$dir/bad.json"
echo '{"pairs": ' > "$dir/broken.json"
for args in "--config $dir/bad.json" "--config $dir/broken.json" "--pairs 3x" "--gamma 2" "--preset moon" "--planners scenic,astar" "--alpha nan" "--seeds 5-2" "--seeds 1,1" "--seeds 1-3 --seed 2" "--jobs 0 --seeds 1-2" "--dataset-poses 5" "--snap-rotation-weight -1" "--aggregate-only" \
    "--bounds 1,2,3" "--bounds 0,0,0,-1,1,1" "--bounds 10,10,0,12,12,2" "--start 1,2,3" "--start 1,1,1,0" \
    "--start 4.5,2.4,1,0;3,3,1,0" "--scene house:0" "--dataset-scaling maybe"; do
  if "$scenic" experiment --quick $args --out "$dir/refused" > /dev/null 2> "$dir/err"; then fail "accepted: $args"; fi
  [ -s "$dir/err" ] || fail "no message for: $args"
  [ ! -e "$dir/refused" ] || fail "wrote output for: $args"
done
# A run that would fail (a dataset too sparse for the batch's pairs) fails before the first
# planner spends its time: no planner's results, and the reason named.
if "$scenic" experiment --quick --planners scenic,batch --dataset-poses 10 --dataset-scaling off --out "$dir/sparse" > /dev/null 2> "$dir/err"; then
  fail "a dataset without a batch pair was accepted"
fi
grep -q "batch: the dataset has no pair 0.25 m apart" "$dir/err" || fail "the batch check's message: $(tail -2 "$dir/err")"
[ ! -e "$dir/sparse/scenic_reconstruction.ply" ] && [ ! -e "$dir/sparse/metrics.csv" ] || fail "scenic ran before the batch's check"
# A region and start poses: the initial pair is the start, the summary records both, the ground
# truth stays in the region.
"$scenic" experiment --quick --planners scenic --bounds -1,-1,-1,3.5,5.5,3.5 --start "1.5,1.5,1.2,0;1.5,2,1.2,90" \
  --out "$dir/bounded" > /dev/null 2> "$dir/bounded.err" || { tail -3 "$dir/bounded.err"; fail "--bounds/--start run failed"; }
$py - "$dir/bounded" <<'PY' || fail "the bounded run's summary, first pair or ground truth"
import csv, json, sys
d = sys.argv[1]
s = json.load(open(d + "/summary.json"))
assert s["region"]["given"] and abs(s["region"]["max"][0] - 3.5) < 1e-9, s["region"]
assert [round(v, 6) for v in s["parameters"]["start"][1]] == [1.5, 2.0, 1.2, 90.0], s["parameters"]["start"]
assert s["texture"] == "procedural" and s["dataset"]["meets_snap_targets"] in (True, False)
first = next(csv.DictReader(open(d + "/pairs.csv")))
assert abs(float(first["left_x"]) - 1.5) < 1e-9 and abs(float(first["right_y"]) - 2.0) < 1e-9, first
import numpy as np
with open(d + "/ground_truth.ply", "rb") as f:
    header = b""
    while not header.endswith(b"end_header\n"):
        header += f.readline()
    assert b"property uchar" not in header  # three floats per vertex
    xyz = np.frombuffer(f.read(), dtype="<f4").reshape(-1, 3)
assert len(xyz) > 1000 and xyz[:, 0].max() <= 3.5 + 1e-5 and xyz[:, 1].max() <= 5.1, xyz.max(axis=0)
PY
echo PASS
