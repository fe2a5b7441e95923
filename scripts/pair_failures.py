#!/usr/bin/python3
"""Why pairs fail, per planner, over a study's runs (issue 13's experiment re-run): for each cell of
the study (its runs without the seed) and planner, over the seeds: the share of pairs keeping under
100 points, the median recall on co-visible textured pixels, the share of pairs with a co-visible
fraction of at least 30 % that keep under 1,000 points (the issue's target: at most 10 %), of
those the share whose views refuse windows even on the true planes (true_plane_passing_share under
REFUSED_BY_THE_VIEWS: no window matcher at the photometric check could serve them; NaN where
pairs.csv predates the column or no pair failed), and the final coverage and outlier ratio. Mean
over the seeds (of the seeds with a value), with the smallest and largest seed's value.

usage: pair_failures.py STUDY_DIR            (reads STUDY_DIR/runs/*/pairs.csv and metrics.csv)
"""
import csv
import glob
import os
import re
import statistics
import sys

# A pair whose windows pass the photometric check on under 10 % of the true planes' windows
# (MeasureTruePlaneWindows) could give a window matcher at most a tenth of its co-visible pixels.
REFUSED_BY_THE_VIEWS = 0.1


def refused_by_the_views(failing):
    """The share of the failing pairs whose true-plane windows mostly fail; NaN without data."""
    known = [p for p in failing if p.get("true_plane_passing_share") not in (None, "", "nan")]
    if not known:
        return float("nan")
    return sum(float(p["true_plane_passing_share"]) < REFUSED_BY_THE_VIEWS for p in known) / len(known)


def run_values(run_dir):
    """Per planner of one run: the pair statistics and the last metrics row."""
    out = {}
    with open(os.path.join(run_dir, "pairs.csv")) as f:
        pairs = list(csv.DictReader(f))
    with open(os.path.join(run_dir, "metrics.csv")) as f:
        metrics = list(csv.DictReader(f))
    for planner in sorted({p["planner"] for p in pairs}):
        mine = [p for p in pairs if p["planner"] == planner]
        overlapping = [p for p in mine if float(p["covisible_fraction"]) >= 0.3]
        failing = [p for p in overlapping if int(p["kept"]) < 1000]
        last = [m for m in metrics if m["planner"] == planner][-1]
        out[planner] = {
            "pairs": len(mine),
            "under_100": sum(int(p["kept"]) < 100 for p in mine) / len(mine),
            "median_recall": statistics.median(float(p["recall"]) for p in mine),
            "covisible_under_1000": (len(failing) / len(overlapping)) if overlapping else 0.0,
            "refused_by_the_views": refused_by_the_views(failing),
            "coverage": float(last["coverage"]),
            "outlier_ratio": float(last["outlier_ratio"]),
            "mean_error": float(last["mean_error"]),
        }
    return out


def main(argv):
    if len(argv) != 2:
        print(__doc__)
        return 2
    cells = {}
    for run_dir in sorted(glob.glob(os.path.join(argv[1], "runs", "*"))):
        if not os.path.exists(os.path.join(run_dir, "pairs.csv")):
            continue
        cell = re.sub(r"_?seed-\d+", "", os.path.basename(run_dir))
        for planner, values in run_values(run_dir).items():
            cells.setdefault((cell, planner), []).append(values)
    keys = ["pairs", "under_100", "median_recall", "covisible_under_1000", "refused_by_the_views", "coverage",
            "outlier_ratio"]
    print("| cell | planner | seeds | " + " | ".join(keys) + " |")
    print("|---|---|---|" + "---|" * len(keys))
    for (cell, planner), runs in sorted(cells.items()):
        row = []
        for key in keys:
            values = [r[key] for r in runs if r[key] == r[key]]  # NaN: no value in that seed
            if not values:
                row.append("–")
                continue
            fmt = "%.0f" if key == "pairs" else "%.3f"
            row.append((fmt + " (" + fmt + "–" + fmt + ")") % (statistics.mean(values), min(values), max(values)))
        print("| %s | %s | %d | %s |" % (cell, planner, len(runs), " | ".join(row)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
