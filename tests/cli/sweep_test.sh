#!/usr/bin/env bash
# `scenic sweep` end to end: a small study (2 scenes x 2 seeds x 2 planners, --quick runs) through
# Snakemake's local executor and through a real single-node Slurm cluster started here
# (slurm_cluster.sh), checked against each other byte for byte, with the CI arithmetic checked
# against the runs' own metrics, Snakemake's bookkeeping (a deleted run is the only one re-run;
# another scenic binary re-runs nothing), a failed run that does not poison the aggregate, and
# refused studies that leave nothing behind.
# usage: sweep_test.sh SCENIC_BINARY
set -euo pipefail
SCENIC="$1"
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
WORK="$(mktemp -d)"
SLURM_DIR="$WORK/slurm"
cleanup() {
  [[ -f "$SLURM_DIR/slurm.conf" ]] && "$HERE/slurm_cluster.sh" stop "$SLURM_DIR" || true
  rm -rf "$WORK"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
step() { echo "== $*"; }

cat > "$WORK/small.json" <<'EOF'
{"name": "small",
 "base": {"quick": true, "planners": ["scenic", "rrtstar"]},
 "grid": {"scene": ["room", "gallery"], "seed": [1, 2]},
 "baseline": "rrtstar",
 "resources": {"cores": 1, "mem_mb": 2000, "runtime_min": 20}}
EOF

step "refused studies: a clear error, nothing written"
refused() {  # refused STUDY_TEXT EXPECTED_MESSAGE
  printf '%s' "$1" > "$WORK/bad.json"
  if "$SCENIC" sweep --config "$WORK/bad.json" --out "$WORK/bad" > "$WORK/bad.log" 2>&1; then fail "accepted: $1"; fi
  grep -q -- "$2" "$WORK/bad.log" || { cat "$WORK/bad.log"; fail "message '$2' missing for: $1"; }
  [[ ! -e "$WORK/bad" ]] || fail "a refused study wrote $WORK/bad"
}
refused '{"grid": {"seed": [1, 2]' "malformed JSON"
refused '{"base": {"pairz": 3}, "grid": {"seed": [1]}}' "study run seed-1: .*unknown option --pairz"
refused '{"base": {"quick": true}, "grid": {"pairs": [8, -1]}}' "study run pairs--1"
refused '{"grid": {"scene": "room"}}' "grid.scene: a non-empty list"
refused '{"grid": {"scene": ["room", "galery"]}}' "scene 'galery' is neither a built-in scene (room, gallery, house, house:SEED) nor an absolute mesh path"
refused '{"grid": {"scene": ["/no/such/mesh.obj"]}}' "scene '/no/such/mesh.obj' is neither a built-in scene (room, gallery, house, house:SEED) nor a mesh file"
refused '{"grid": {"seed": [1]}, "resources": {"cores": 0}}' "resources.cores"

step "local executor"
start=$(date +%s)
"$SCENIC" sweep --config "$WORK/small.json" --out "$WORK/local" --cores 2 > "$WORK/local.log" 2>&1 ||
  { tail -n 40 "$WORK/local.log"; fail "local sweep failed"; }
echo "   local sweep: $(( $(date +%s) - start )) s"
for f in aggregate.csv aggregate.json claims.md study.json figure5_scene-room.png figure5_scene-gallery.png; do
  [[ -s "$WORK/local/$f" ]] || fail "local: $f missing"
done
for run in scene-room_seed-1 scene-room_seed-2 scene-gallery_seed-1 scene-gallery_seed-2; do
  [[ -s "$WORK/local/runs/$run/metrics.csv" && -s "$WORK/local/runs/$run/log.txt" ]] || fail "run $run has no metrics or log"
done

step "every cell in the aggregate, its intervals recomputed from the runs' metrics"
/usr/bin/python3 - "$WORK/local" <<'EOF'
import csv, math, os, sys
out = sys.argv[1]
T975 = {1: 12.706204736174705}  # Student t, 0.975 quantile, 1 degree of freedom (two seeds)
def metrics(run):
    with open(os.path.join(out, "runs", run, "metrics.csv")) as f:
        return list(csv.DictReader(f))
with open(os.path.join(out, "aggregate.csv")) as f:
    rows = list(csv.DictReader(f))
assert list(rows[0].keys())[:2] == ["scene", "planner"], rows[0].keys()
checked = 0
for scene in ("room", "gallery"):
    runs = [metrics(f"scene-{scene}_seed-{s}") for s in (1, 2)]
    for planner in ("scenic", "rrtstar"):
        last = [max((r for r in run if r["planner"] == planner), key=lambda r: int(r["pairs"])) for run in runs]
        pairs = min(int(r["pairs"]) for r in last)
        at = [[r for r in run if r["planner"] == planner and int(r["pairs"]) == pairs] for run in runs]
        assert all(at), (scene, planner, pairs)
        for metric in ("coverage", "mean_error", "outlier_ratio"):
            values = [float(a[0][metric]) for a in at]
            mean = sum(values) / 2
            half = T975[1] * math.sqrt(sum((v - mean) ** 2 for v in values)) / math.sqrt(2)
            row = [r for r in rows if r["scene"] == scene and r["planner"] == planner and not r["baseline"]
                   and int(r["pairs"]) == pairs and r["metric"] == metric]
            assert len(row) == 1, (scene, planner, metric, pairs, len(row))
            row = row[0]
            assert row["seeds"] == "2"
            for key, want in (("mean", mean), ("ci_low", mean - half), ("ci_high", mean + half)):
                assert abs(float(row[key]) - want) <= 1e-8 * max(1, abs(want)), (scene, planner, metric, key, row[key], want)
            checked += 1
        if planner == "scenic":
            diffs = [float(a[0]["coverage"]) - float(b[0]["coverage"]) for a, b in zip(at, [[r for r in run if r["planner"] == "rrtstar" and int(r["pairs"]) == pairs] for run in runs])]
            row = [r for r in rows if r["scene"] == scene and r["planner"] == "scenic" and r["baseline"] == "rrtstar"
                   and int(r["pairs"]) == pairs and r["metric"] == "coverage"]
            assert len(row) == 1 and abs(float(row[0]["mean"]) - sum(diffs) / 2) < 1e-9, (scene, row, diffs)
print(f"   {checked} intervals match the runs' metrics")
EOF
grep -q "## scene = room" "$WORK/local/claims.md" || fail "claims.md has no room cell"
grep -q "scenic − rrtstar" "$WORK/local/claims.md" || fail "claims.md has no paired difference"

step "Snakemake's bookkeeping: nothing to do, then only a deleted run"
stamp() { for r in "$WORK/local/runs/"*/metrics.csv; do stat -c "%.9Y %n" "$r"; done; }
cp "$WORK/local/aggregate.csv" "$WORK/aggregate_before.csv"
before="$(stamp)"
"$SCENIC" sweep --config "$WORK/small.json" --out "$WORK/local" --cores 2 > "$WORK/again.log" 2>&1 || fail "second sweep failed"
[[ "$(stamp)" == "$before" ]] || fail "a sweep with nothing missing re-ran runs"
grep -q "Nothing to be done" "$WORK/again.log" || { cat "$WORK/again.log"; fail "Snakemake found work to do"; }
# The same study through another copy of scenic (a reinstall elsewhere): finished runs stay done.
mkdir -p "$WORK/reinstall/bin"
cp "$SCENIC" "$WORK/reinstall/bin/scenic"
ln -s "$(cd "$(dirname "$SCENIC")/../share" && pwd)" "$WORK/reinstall/share"
"$WORK/reinstall/bin/scenic" sweep --config "$WORK/small.json" --out "$WORK/local" --cores 2 > "$WORK/reinstall.log" 2>&1 ||
  { cat "$WORK/reinstall.log"; fail "the sweep through another scenic failed"; }
[[ "$(stamp)" == "$before" ]] || { cat "$WORK/reinstall.log"; fail "another scenic binary re-ran finished runs"; }
grep -q "Nothing to be done" "$WORK/reinstall.log" || { cat "$WORK/reinstall.log"; fail "another scenic binary found work to do"; }
before_others="$(stamp | grep -v scene-gallery_seed-2)"
rm -rf "$WORK/local/runs/scene-gallery_seed-2"
"$SCENIC" sweep --config "$WORK/small.json" --out "$WORK/local" --cores 2 > "$WORK/rerun.log" 2>&1 || fail "re-run failed"
[[ "$(stamp | grep -v scene-gallery_seed-2)" == "$before_others" ]] || fail "the re-run touched other runs"
[[ -s "$WORK/local/runs/scene-gallery_seed-2/metrics.csv" ]] || fail "the deleted run was not re-run"
grep -q "(from the world cache)" "$WORK/local/runs/scene-gallery_seed-2/log.txt" ||
  fail "the re-run computed its world again instead of loading the study's world cache"
[[ "$(ls "$WORK/local/world_cache"/world-*.bin | wc -l)" == 2 ]] || fail "the study's world cache does not hold one world per scene"
n_jobs=$(grep -cE "^rule experiment:|^localrule experiment:" "$WORK/rerun.log" || true)
[[ "$n_jobs" == 1 ]] || { cat "$WORK/rerun.log"; fail "the re-run ran $n_jobs experiment jobs, not 1"; }
cmp "$WORK/aggregate_before.csv" "$WORK/local/aggregate.csv" || fail "the re-run changed the aggregate (not reproducible)"

step "a failed run is reported with its log and does not poison the aggregate"
echo "not a mesh" > "$WORK/broken_mesh.obj"  # passes the study check (a file), fails when run
cat > "$WORK/failing.json" <<EOF
{"base": {"quick": true, "planners": ["rrtstar"]},
 "grid": {"scene": ["room", "$WORK/broken_mesh.obj"], "seed": [1]}}
EOF
if "$SCENIC" sweep --config "$WORK/failing.json" --out "$WORK/failing" --cores 2 > "$WORK/failing.log" 2>&1; then
  fail "a sweep with a failed run exited 0"
fi
grep -q "broken_mesh.obj_seed-1 FAILED; log: .*log.txt" "$WORK/failing.log" || { cat "$WORK/failing.log"; fail "the failed run is not named with its log"; }
grep -q "^room,rrtstar,," "$WORK/failing/aggregate.csv" || fail "the aggregate lacks the run that succeeded"
grep -q "broken_mesh" "$WORK/failing/aggregate.csv" && fail "the failed run is in the aggregate.csv"
/usr/bin/python3 -c "
import json, sys
cells = json.load(open('$WORK/failing/aggregate.json'))['cells']
missing = [m for c in cells for m in c['missing_runs']]
assert len(missing) == 1 and 'broken_mesh' in missing[0], missing
" || fail "aggregate.json does not list the failed run"

step "figure 7: cells that differ only in gamma (and in the planners beside scenic) give one figure"
mkdir -p "$WORK/gamma"
/usr/bin/python3 - "$WORK/gamma" <<'EOF'
import csv, json, os, sys
out = sys.argv[1]
json.dump({"cell_keys": ["gamma", "planners", "scene"]}, open(os.path.join(out, "aggregate.json"), "w"))
with open(os.path.join(out, "aggregate.csv"), "w", newline="") as f:
    w = csv.writer(f)
    w.writerow(["gamma", "planners", "scene", "planner", "baseline", "pairs", "metric", "seeds", "mean", "ci_low", "ci_high"])
    for gamma, planners in (("0.7", ""), ("0", "scenic"), ("1", "scenic")):
        for pairs in (10, 20):
            for metric in ("coverage", "mean_error", "outlier_ratio"):
                w.writerow([gamma, planners, "room", "scenic", "", pairs, metric, 2, 0.1 * pairs / 10, 0.05, 0.3])
EOF
/usr/bin/python3 "$(dirname "$SCENIC")/../share/scenic/plot_sweep.py" "$WORK/gamma" > "$WORK/gamma.log" || fail "plot_sweep failed"
for f in figure7_scene-room.png figure5_gamma-0.7_scene-room.png figure5_gamma-1_planners-scenic_scene-room.png; do
  [[ "$(head -c 4 "$WORK/gamma/$f" | od -An -c | tr -d ' ')" == "211PNG" ]] || { cat "$WORK/gamma.log"; fail "$f is not a PNG"; }
done

step "Slurm executor on a real single-node cluster"
set +e
cluster_env="$("$HERE/slurm_cluster.sh" start "$SLURM_DIR")"
status=$?
set -e
if [[ $status -eq 2 ]]; then
  echo "SKIPPED: the Slurm half (see the message above; scripts/setup --tests installs slurmctld, slurmd and munge)"
  exit 77  # ctest reports the test as skipped (SKIP_RETURN_CODE), not as passed
fi
[[ $status -eq 0 ]] || fail "the Slurm cluster did not start"
eval "$cluster_env"
start=$(date +%s)
# A bound of its own, so that a job Slurm never starts fails the test and the trap stops the cluster.
timeout 900 "$SCENIC" sweep --config "$WORK/small.json" --out "$WORK/slurm_out" --slurm > "$WORK/slurm.log" 2>&1 ||
  { tail -n 40 "$WORK/slurm.log"; tail -n 20 "$SLURM_DIR/log/"*.log; fail "Slurm sweep failed"; }
echo "   Slurm sweep: $(( $(date +%s) - start )) s"
submitted=$(scontrol show job -o | grep -c "JobName=[^ ]*experiment" || true)
completed=$(scontrol show job -o | grep "JobName=[^ ]*experiment" | grep -c "JobState=COMPLETED" || true)
[[ "$submitted" == 4 && "$completed" == 4 ]] || { scontrol show job -o; fail "expected 4 completed Slurm jobs, got $completed of $submitted"; }
# The study's resources reached sbatch: 1 CPU, 2000 MB, 20 minutes per run.
with_resources=$(scontrol show job -o | grep "JobName=[^ ]*experiment" | grep "NumCPUs=1 " | grep "TimeLimit=00:20:00" |
  grep -cE "(MinMemoryNode|mem)=2000M" || true)
[[ "$with_resources" == 4 ]] || { scontrol show job -o; fail "the study's resources did not reach sbatch ($with_resources of 4)"; }
for f in aggregate.csv aggregate.json claims.md; do
  cmp "$WORK/local/$f" "$WORK/slurm_out/$f" || fail "$f differs between the local and the Slurm executor"
done
echo "   4 Slurm jobs; aggregate.csv, aggregate.json and claims.md equal the local executor's byte for byte"
echo "PASS"
