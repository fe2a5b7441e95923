#!/usr/bin/python3
"""The active loop's time per two-agent iteration, one binary against another in the same run.

usage: loop_time.py BASELINE CANDIDATE [--pairs 150] [--seed 1] [--rounds 2] [--planner scenic]
                    [--scene room] [--args="..."] [--out FILE]

Runs `scenic experiment --planners PLANNER --pairs N --seed S` with each binary, alternated
(baseline, candidate, baseline, ...) for --rounds rounds, each into its own folder, every run with
the same world cache (computed by the first, so no run times the world). From each run's
timing.csv: the loop per iteration (the mean of its `iteration_seconds`: the SMC goals, planning,
sensing and integration of one iteration of both agents, the evaluation excluded), and the
stages apart (the first iteration's sensing also holds the initial pair's). Reports JSON (stdout, and --out FILE): per
binary the rounds' values and their median; the candidate's median over the baseline's (a ratio:
these machines' speed varies by up to 2x from day to day, only same-run ratios compare); whether
every run of both gave the same pairs.csv rows (on the columns all runs have; a refactor must;
a change that moves results then needs scripts/compare_seeds.py); and whether the candidate meets the 0.5 s target.
Progress on stderr.
"""
import argparse
import csv
import json
import os
import shlex
import statistics
import subprocess
import sys
import tempfile
import time

TARGET_SECONDS = 0.5  # issue 38: one two-agent iteration of the room, scenic, seed 1, 150 pairs
STAGES = ["iteration_seconds", "smc_seconds", "plan_seconds", "sensor_seconds", "scene_seconds"]
SENSING_PARTS = ["matching_seconds", "triangulation_seconds"]  # where a build's timing.csv has them


def run_once(binary, folder, options, cache):
    command = [binary, "experiment", "--planners", options.planner, "--pairs", str(options.pairs), "--seed",
               str(options.seed), "--scene", options.scene, "--cache", cache, "--out", folder] + shlex.split(options.args)
    started = time.perf_counter()
    done = subprocess.run(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - started
    if done.returncode != 0:
        sys.exit("loop_time: %s failed (%d):\n%s" % (" ".join(command), done.returncode, done.stderr[-2000:]))
    with open(os.path.join(folder, "timing.csv")) as f:
        rows = [r for r in csv.DictReader(f) if r["planner"] == options.planner]
    if not rows:
        sys.exit("loop_time: %s wrote no timing rows for %s" % (folder, options.planner))
    stages = STAGES + [part for part in SENSING_PARTS if part in rows[0]]
    per_iteration = {stage: sum(float(r[stage]) for r in rows) / len(rows) for stage in stages}
    return {"iterations": len(rows), "loop_s": round(per_iteration.pop("iteration_seconds"), 4),
            **{stage.replace("_seconds", "_s"): round(v, 4) for stage, v in per_iteration.items()},
            "wall_s": round(wall, 1)}


def SamePairs(folders):
    """Whether every run's pairs.csv holds the same rows, compared on the columns all of them have (a
    newer build may add one), and the columns some lack."""
    tables = []
    for folder in folders:
        with open(os.path.join(folder, "pairs.csv")) as f:
            tables.append(list(csv.DictReader(f)))
    columns = [set(t[0]) if t else set() for t in tables]
    shared = set.intersection(*columns)
    rows = [[tuple(r[c] for c in sorted(shared)) for r in t] for t in tables]
    return all(r == rows[0] for r in rows[1:]), sorted(set.union(*columns) - shared)


def main(argv):
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("baseline")
    parser.add_argument("candidate")
    parser.add_argument("--pairs", type=int, default=150)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--planner", default="scenic")
    parser.add_argument("--scene", default="room")
    parser.add_argument("--args", default="", help="more arguments for both binaries' experiment")
    parser.add_argument("--out")
    options = parser.parse_args(argv[1:])
    if options.rounds < 1 or options.pairs < 1:
        parser.error("--rounds and --pairs must be at least 1")
    binaries = {"baseline": options.baseline, "candidate": options.candidate}
    results = {name: [] for name in binaries}
    with tempfile.TemporaryDirectory(prefix="loop_time_") as work:
        cache = os.path.join(work, "cache")
        folders = []
        for round_index in range(options.rounds):
            for name, binary in binaries.items():
                folder = os.path.join(work, "%s_%d" % (name, round_index))
                print("[loop_time] round %d of %d: %s" % (round_index + 1, options.rounds, name), file=sys.stderr)
                results[name].append(run_once(binary, folder, options, cache))
                print("[loop_time]   %.3f s per iteration" % results[name][-1]["loop_s"], file=sys.stderr)
                folders.append(folder)
        identical, columns_only_in_one = SamePairs(folders)
    medians = {name: {key: statistics.median(r[key] for r in runs) for key in runs[0]} for name, runs in results.items()}
    timed = [key for key in medians["baseline"]  # every stage both builds report, but the counts
             if key not in ("iterations", "wall_s") and key in medians["candidate"] and medians["baseline"][key] > 0]
    report = {
        "benchmark": "loop_time", "planner": options.planner, "scene": options.scene, "pairs": options.pairs,
        "seed": options.seed, "args": options.args, "cpus": os.cpu_count(),
        "rounds": results, "median": medians,
        "candidate_over_baseline": {key: round(medians["candidate"][key] / medians["baseline"][key], 3) for key in timed},
        "identical_pairs": identical, "columns_not_compared": columns_only_in_one,
        "target_s": TARGET_SECONDS, "candidate_meets_target": medians["candidate"]["loop_s"] <= TARGET_SECONDS,
    }
    text = json.dumps(report, indent=1)
    print(text)
    if options.out:
        with open(options.out, "w") as f:
            f.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
