#!/usr/bin/python3
"""Heat maps and the target table of a stereo grid run (benchmarks/stereo_grid).

usage: plot_stereo_grid.py DIR [--figures FIGDIR] [--matchers dis,sgbm,both,sweep,auto] [--along]

--along: a grid run with --geometry along (the vergence column is the baseline's angle off the
optical axis; figures stereo_grid_along_<scene>.png).

Reads DIR/stereo_grid.csv; writes FIGDIR (default DIR)/stereo_grid_<scene>.png: per matcher (rows)
and surface depth (columns), baseline x vergence cells coloured by the median points per pair,
each annotated with its pooled gross-error rate and, below it, the share of points beyond 4 sigma
of their covariance. Prints a markdown table of the issue-13 targets per scene and matcher.
"""
import collections
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

MATCHERS = ["dis", "sgbm", "both", "sweep", "auto"]


def load(directory):
    with open(os.path.join(directory, "stereo_grid.csv")) as f:
        return list(csv.DictReader(f))


def cells(rows):
    grouped = collections.defaultdict(list)
    for r in rows:
        grouped[(r["scene"], r["matcher"], float(r["depth"]), float(r["baseline"]), float(r["vergence"]))].append(r)
    return grouped


def pooled(rows, column):
    points = sum(float(r["points"]) for r in rows)
    return sum(float(r[column]) * float(r["points"]) for r in rows) / points if points else 0.0


def plot_scene(grouped, scene, out, column_label="vergence (deg)"):
    depths = sorted({k[2] for k in grouped if k[0] == scene})
    baselines = sorted({k[3] for k in grouped if k[0] == scene})
    vergences = sorted({k[4] for k in grouped if k[0] == scene})
    matchers = [m for m in MATCHERS if any(k[0] == scene and k[1] == m for k in grouped)]
    fig, axes = plt.subplots(len(matchers), len(depths), figsize=(4.2 * len(depths), 3.2 * len(matchers)), squeeze=False)
    for i, matcher in enumerate(matchers):
        for j, depth in enumerate(depths):
            ax = axes[i][j]
            grid = np.full((len(baselines), len(vergences)), np.nan)
            for a, b in enumerate(baselines):
                for c, v in enumerate(vergences):
                    rows = grouped.get((scene, matcher, depth, b, v), [])
                    if not rows:
                        continue
                    grid[a, c] = np.median([float(r["points"]) for r in rows])
                    ax.text(c, a, "%.1f%%\n%.2f%%" % (100 * pooled(rows, "gross_rate"), 100 * pooled(rows, "confident_gross_rate")),
                            ha="center", va="center", fontsize=6.5, color="white" if grid[a, c] < 12000 else "black")
            image = ax.imshow(grid, origin="lower", cmap="viridis", vmin=0, vmax=20000, aspect="auto")
            ax.set_xticks(range(len(vergences)), ["%g" % v for v in vergences])
            ax.set_yticks(range(len(baselines)), ["%g" % b for b in baselines])
            ax.set_title("%s, surface at %g m" % (matcher, depth), fontsize=9)
            if i == len(matchers) - 1:
                ax.set_xlabel(column_label)
            if j == 0:
                ax.set_ylabel("baseline (m)")
    fig.colorbar(image, ax=axes, shrink=0.6, label="median points per pair (of 20000)")
    fig.suptitle("%s: points per pair; text: gross errors (> 5 cm) / beyond 4 sigma, share of points" % scene, fontsize=10)
    fig.savefig(out, dpi=90)
    plt.close(fig)


def cells_at_least(rows, column, rate):
    """The cells (of one scene and matcher) whose pooled `column` reaches `rate`."""
    return sum(pooled(members, column) >= rate for members in cells(rows).values())


def targets(rows, scene, matcher):
    """The issue-13 targets: cells with vergence <= 45 and baseline >= d/6."""
    mine = [r for r in rows if r["scene"] == scene and r["matcher"] == matcher]
    target = [r for r in mine if float(r["baseline"]) >= float(r["depth"]) / 6 and float(r["vergence"]) <= 45]
    overlapping = [r for r in target if float(r["covisible_fraction"]) >= 0.5]
    low = [r for r in target if float(r["points"]) < 10000]
    low_overlapping = [r for r in overlapping if float(r["points"]) < 10000]
    return {
        "pairs": len(mine),
        "median_points": np.median([float(r["points"]) for r in mine]) if mine else 0,
        "median_recall": np.median([float(r["recall"]) for r in mine]) if mine else 0,
        "target_pairs_under_10k": "%d of %d" % (len(low), len(target)),
        "of_them_covisible_50": "%d of %d" % (len(low_overlapping), len(overlapping)),
        "target_gross": pooled(target, "gross_rate"),
        "target_cells_gross_2": "%d" % cells_at_least(target, "gross_rate", 0.02),
        "cells_confident_02": "%d of %d" % (cells_at_least(mine, "confident_gross_rate", 0.002), len(cells(mine))),
        "all_confident": pooled(mine, "confident_gross_rate"),
        "median_seconds": np.median([float(r["seconds"]) for r in mine]) if mine else 0,
    }


def auto_versus_best(grouped, scene):
    """Cells where auto keeps more than 10 % fewer points than the best of dis, sgbm and sweep."""
    worse, total = 0, 0
    for key, rows in grouped.items():
        if key[0] != scene or key[1] != "auto":
            continue
        best = max(np.median([float(r["points"]) for r in grouped.get((scene, m) + key[2:], [{"points": 0}])]) for m in ("dis", "sgbm", "sweep"))
        total += 1
        worse += np.median([float(r["points"]) for r in rows]) < 0.9 * best
    return worse, total


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    directory = argv[1]
    figures = argv[argv.index("--figures") + 1] if "--figures" in argv else directory
    os.makedirs(figures, exist_ok=True)
    rows = load(directory)
    if "--matchers" in argv:
        keep = argv[argv.index("--matchers") + 1].split(",")
        rows = [r for r in rows if r["matcher"] in keep]
    grouped = cells(rows)
    print("| scene | matcher | pairs | median points | median recall | target cells: pairs < 10 k points | ... of those with co-visible >= 50 % | gross, target cells | target cells gross >= 2 % | cells beyond 4 sigma >= 0.2 % | beyond 4 sigma, all | median s |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for scene in sorted({r["scene"] for r in rows}):
        if "--along" in argv:
            plot_scene(grouped, scene, os.path.join(figures, "stereo_grid_along_%s.png" % scene), "baseline off the optical axis (deg)")
        else:
            plot_scene(grouped, scene, os.path.join(figures, "stereo_grid_%s.png" % scene))
        for matcher in MATCHERS:
            t = targets(rows, scene, matcher)
            if not t["pairs"]:
                continue
            print("| %s | %s | %d | %.0f | %.2f | %s | %s | %.2f %% | %s | %s | %.3f %% | %.3f |" % (
                scene, matcher, t["pairs"], t["median_points"], t["median_recall"], t["target_pairs_under_10k"],
                t["of_them_covisible_50"], 100 * t["target_gross"], t["target_cells_gross_2"], t["cells_confident_02"],
                100 * t["all_confident"], t["median_seconds"]))
        worse, total = auto_versus_best(grouped, scene)
        print("| %s | auto vs best of dis/sgbm/sweep | | cells > 10 %% fewer points: %d of %d | | | | | | | | |" % (scene, worse, total))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
