#!/usr/bin/python3
"""Two settings of the experiment side by side over the same seeds: for each planner, each metric of
pair_failures.py (the share of pairs under 100 points, the median recall, the share of co-visible
>= 30 % pairs under 1,000 points, the final coverage, outlier ratio and mean inlier error in metres) as the mean over the seeds
of A and of B, and the paired difference B - A with its 95 % confidence interval (Student t, seed
by seed). A difference whose interval excludes 0 is marked *. Then, per seed, the first pair at
which the two runs differ (its points kept, or its baseline): before it the runs are the same.

usage: compare_seeds.py A_DIR B_DIR [LABEL]   (each the --out of `scenic experiment --seeds ...`,
                                              holding seed<k>/pairs.csv and metrics.csv)
"""
import csv
import glob
import math
import os
import re
import statistics
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pair_failures import run_values  # noqa: E402  (one definition of the per-run statistics)

# Two-sided 95 % quantiles of Student's t for 1..30 degrees of freedom; beyond 30 the 30's is used
# (2.042 against 1.96 in the limit: an interval a little too wide, never too narrow).
T_975 = [12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160, 2.145,
         2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056, 2.052, 2.048,
         2.045, 2.042]
KEYS = ["under_100", "median_recall", "covisible_under_1000", "coverage", "outlier_ratio", "mean_error"]


def seeds(folder):
    """seed -> per-planner values of the runs under folder/seed<k>/."""
    out = {}
    for run_dir in glob.glob(os.path.join(folder, "seed*")):
        match = re.fullmatch(r"seed(\d+)", os.path.basename(run_dir))
        if match and os.path.isdir(run_dir) and os.path.exists(os.path.join(run_dir, "pairs.csv")):
            out[int(match.group(1))] = run_values(run_dir)
    return out


def first_difference(run_a, run_b, planner):
    """The first pair (1-based) whose row differs between two runs of one planner, or None."""
    def rows(run):
        with open(os.path.join(run, "pairs.csv")) as f:
            return [(r["pair"], r["baseline_m"], r["kept"]) for r in csv.DictReader(f) if r["planner"] == planner]
    a, b = rows(run_a), rows(run_b)
    for i, (x, y) in enumerate(zip(a, b)):
        if x != y:
            return i + 1
    return None if len(a) == len(b) else min(len(a), len(b)) + 1


def interval(differences):
    """Mean and 95 % interval of the paired differences (the mean alone with one seed)."""
    mean = statistics.mean(differences)
    if len(differences) < 2:
        return mean, mean, mean
    half = T_975[min(len(differences) - 1, len(T_975)) - 1] * statistics.stdev(differences) / math.sqrt(len(differences))
    return mean, mean - half, mean + half


def main(argv):
    if len(argv) not in (3, 4):
        print(__doc__)
        return 2
    a, b = seeds(argv[1]), seeds(argv[2])
    common = sorted(set(a) & set(b))
    if not common:
        print("no seed in both folders", file=sys.stderr)
        return 1
    label = argv[3] if len(argv) == 4 else ""
    print("| %splanner | seeds | metric | A | B | B - A [95 %% CI] |" % ("cell | " if label else ""))
    print("|%s---|---|---|---|---|---|" % ("---|" if label else ""))
    planners = sorted(set.intersection(*(set(a[s]) & set(b[s]) for s in common)))
    for planner in planners:
        for key in KEYS:
            va = [a[s][planner][key] for s in common]
            vb = [b[s][planner][key] for s in common]
            mean, low, high = interval([y - x for x, y in zip(va, vb)])
            mark = " *" if low > 0 or high < 0 else ""
            print("| %s%s | %d | %s | %.3f | %.3f | %+.3f [%+.3f, %+.3f]%s |" % (
                label + " | " if label else "", planner, len(common), key, statistics.mean(va), statistics.mean(vb),
                mean, low, high, mark))
    print()
    for planner in planners:
        for seed in common:
            first = first_difference(os.path.join(argv[1], "seed%d" % seed), os.path.join(argv[2], "seed%d" % seed), planner)
            print("%s seed %d: %s" % (planner, seed, "identical runs" if first is None else "the runs differ from pair %d" % first))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
