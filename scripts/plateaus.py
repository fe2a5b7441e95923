#!/usr/bin/python3
"""The flat stretches of the active runs and what caused them, from pairs.csv and iterations.csv.

A flat stretch is a run of >= MIN_PAIRS consecutive pairs that together cover less than
MAX_NEW of the visible ground truth for the first time (pairs.csv's new_coverage). Each agent's
iterations inside it are put down to the first cause that holds, in this order:

  unmatchable pair    its move made a pair that kept < 100 points with < 5 % of its pixels co-visible:
                      a pair was chosen that cannot be matched (stereo: the collaboration's choice)
  failed pair         it made such a pair although >= 5 % was co-visible: the matcher failed
  partner             it held still as the collaborative partner (no pair of its own)
  no better goal      its goal view sees < 5 % unobserved rays: the particles do not reach the unknown
  not reached         its goal is > 2 Delta_q away and the move was not towards it by >= half a step
                      (planner or known free space)
  on its way          its goal is > 2 Delta_q away and it moved towards it
  nothing new         it is near a goal that sees unobserved space, made a pair, and the pair covered
                      < 0.1 % new: the cost's prediction is wrong (the view sees what the map holds)
  sits                it did not move
  other               none of these

usage: plateaus.py DIR [DIR...]   (a run's --out, or a --seeds --out with seed<k>/ folders)
Prints one table per planner: the stretches, their pairs (and the coverage where each began), the
longest that began below 70 % coverage, the share of agent-iterations per cause, and (where
iterations.csv has goal_unobserved_depth_m) the median depth at which the goal views of those
iterations meet unobserved space; with --json, the same as JSON.
"""
import csv
import glob
import json
import os
import statistics
import sys
from collections import Counter, defaultdict

MIN_PAIRS = 10
MAX_NEW = 0.01
STEP = 0.3  # Delta_q when the run's summary.json does not give its "step"
CAUSES = ["unmatchable pair", "failed pair", "partner", "no better goal", "not reached", "on its way",
          "nothing new", "sits", "other"]


def read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def flat_stretches(pairs, min_pairs=MIN_PAIRS, max_new=MAX_NEW):
    """(first, last) pair numbers (1-based, inclusive) of the maximal flat stretches: the longest
    windows of >= min_pairs pairs whose new coverage sums below max_new, merged where they overlap."""
    new = [float(p["new_coverage"]) for p in pairs]
    stretches = []
    start = 0
    total = 0.0
    for end in range(len(new)):  # two pointers: the longest window ending at `end` under max_new
        total += new[end]
        while total >= max_new and start <= end:
            total -= new[start]
            start += 1
        if end - start + 1 >= min_pairs:
            if stretches and start <= stretches[-1][1]:
                stretches[-1] = (stretches[-1][0], end + 1)
            else:
                stretches.append((start + 1, end + 1))
    return stretches


def pair_of_iteration(iterations, pairs):
    """For each iteration row: the pairs.csv rows its agent's move made (in the loop's order)."""
    made = {}
    by_iteration = defaultdict(list)
    for row in iterations:
        by_iteration[int(row["iteration"])].append(row)
    for it in sorted(by_iteration):
        rows = sorted(by_iteration[it], key=lambda r: int(r["agent"]))
        number = int(rows[0]["pairs_before"])
        for row in rows:
            k = int(row["new_pairs"])
            made[(it, int(row["agent"]))] = pairs[number:number + k]
            number += k
    return made


def run_step(run_dir):
    """Delta_q of the run (summary.json's parameters.step), else STEP."""
    try:
        with open(os.path.join(run_dir, "summary.json")) as f:
            return float(json.load(f)["parameters"]["step"])
    except (OSError, KeyError, ValueError):
        return STEP


def cause(row, made, step=STEP):
    for p in made:
        if int(p["kept"]) < 100:
            return "unmatchable pair" if float(p["covisible_fraction"]) < 0.05 else "failed pair"
    if row["role"] == "partner":
        return "partner"
    if row["has_goal"] != "1" or float(row["goal_rays_unobserved"]) < 0.05:
        return "no better goal"
    distance = float(row["goal_distance_m"])
    if distance > 2 * step:
        return "on its way" if float(row["move_m"]) >= step / 2 else "not reached"
    if made and sum(float(p["new_coverage"]) for p in made) < 0.001:
        return "nothing new"
    if float(row["move_m"]) < 1e-6:
        return "sits"
    return "other"


def coverage_at(metrics, pair):
    """The coverage of the last metrics row at or before `pair` (0 before the first)."""
    before = [float(r["coverage"]) for r in metrics if int(r["pairs"]) <= pair]
    return before[-1] if before else 0.0


def analyse_run(run_dir):
    """planner -> list of stretches, each {first, last, coverage (at its first pair), causes:
    Counter} for one run folder."""
    pairs_all = read(os.path.join(run_dir, "pairs.csv"))
    iterations_all = read(os.path.join(run_dir, "iterations.csv"))
    metrics_all = read(os.path.join(run_dir, "metrics.csv"))
    step = run_step(run_dir)
    out = {}
    for planner in sorted({r["planner"] for r in iterations_all}):
        pairs = [p for p in pairs_all if p["planner"] == planner]
        iterations = [r for r in iterations_all if r["planner"] == planner]
        made = pair_of_iteration(iterations, pairs)
        stretches = []
        for first, last in flat_stretches(pairs):
            causes = Counter()
            depths = []
            for row in iterations:
                before = int(row["pairs_before"])
                if first - 1 <= before < last:
                    causes[cause(row, made.get((int(row["iteration"]), int(row["agent"])), []), step)] += 1
                    depth = float(row.get("goal_unobserved_depth_m", -1))
                    if depth >= 0:
                        depths.append(depth)
            metrics = [r for r in metrics_all if r["planner"] == planner.split("_gamma")[0]]
            stretches.append({"first": first, "last": last, "causes": causes, "coverage": coverage_at(metrics, first),
                              "depths": depths})
        out[planner] = stretches
    return out


def run_folders(paths):
    folders = []
    for path in paths:
        seeds = sorted(glob.glob(os.path.join(path, "seed*")))
        candidates = seeds if seeds else [path]
        folders += [f for f in candidates if os.path.exists(os.path.join(f, "iterations.csv"))]
    return folders


def main():
    args = [a for a in sys.argv[1:] if a != "--json"]
    if not args:
        sys.exit(__doc__)
    summary = defaultdict(lambda: {"runs": 0, "stretches": [], "causes": Counter(), "flat_pairs": 0, "longest": 0,
                                   "longest_below_70": 0, "depths": []})
    for folder in run_folders(args):
        for planner, stretches in analyse_run(folder).items():
            s = summary[planner]
            s["runs"] += 1
            for st in stretches:
                length = st["last"] - st["first"] + 1
                s["stretches"].append((folder, st["first"], st["last"], st["coverage"]))
                s["flat_pairs"] += length
                s["longest"] = max(s["longest"], length)
                if st["coverage"] < 0.7:
                    s["longest_below_70"] = max(s["longest_below_70"], length)
                s["causes"].update(st["causes"])
                s["depths"] += st["depths"]
    for s in summary.values():
        depths = s.pop("depths")
        s["median_goal_unobserved_depth_m"] = statistics.median(depths) if depths else None
    if "--json" in sys.argv:
        print(json.dumps({p: {**v, "causes": dict(v["causes"])} for p, v in summary.items()}, indent=1))
        return
    for planner, s in sorted(summary.items()):
        total = sum(s["causes"].values())
        print(f"{planner}: {s['runs']} runs, {len(s['stretches'])} flat stretches (>= {MIN_PAIRS} pairs, "
              f"< {MAX_NEW:.0%} new coverage), {s['flat_pairs']} pairs in them, longest {s['longest']}, "
              f"longest beginning below 70 % coverage {s['longest_below_70']}")
        for c in CAUSES:
            if s["causes"][c]:
                print(f"  {c:18s} {s['causes'][c]:5d} agent-iterations  {s['causes'][c] / total:6.1%}")
        if s["median_goal_unobserved_depth_m"] is not None:
            print(f"  their goal views meet unobserved space at a median depth of {s['median_goal_unobserved_depth_m']:.2f} m")
        for folder, first, last, coverage in s["stretches"]:
            print(f"    {os.path.basename(folder) or folder}: pairs {first}-{last} (coverage {coverage:.3f} at its start)")


if __name__ == "__main__":
    main()
