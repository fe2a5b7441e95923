#!/usr/bin/python3
"""Figures of `scenic experiment`: reads DIR/metrics.csv, writes DIR/figure5.png (coverage, mean
error and outlier ratio against stereo pairs, every planner), when the run swept gamma
DIR/figure7_gamma.png (coverage against pairs per gamma), and from DIR/iterations.csv
DIR/trace.png (per active planner against the iteration: the goal's cost and the particles',
the share of the goal view's rays into unobserved space, the known and reachable free volume,
and the coverage the pairs brought first). For a --seeds run (DIR/aggregate.csv)
the same figures show the mean over seeds with its 95 % confidence band. Uses Debian's
python3-matplotlib.

usage: plot_experiment.py DIR
"""
import csv
import os
import sys
from collections import defaultdict

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

PANELS = [("coverage", "coverage (fraction of visible ground truth)", 1.0),
          ("mean_error", "mean error of inliers (mm)", 1000.0),
          ("outlier_ratio", "outlier ratio (fraction of points)", 1.0)]
COLOURS = {"scenic": "tab:red", "rrtstar": "tab:blue", "prm": "tab:green", "batch": "tab:gray",
           "nbv-direct": "tab:orange", "random": "tab:purple", "rhnbv": "tab:brown", "frontier": "tab:cyan"}
assert len(set(COLOURS.values())) == len(COLOURS), "every planner its own colour"


def read_runs(path):
    runs = defaultdict(list)  # (planner, gamma) -> rows
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            key = (row["planner"], float(row["gamma"]) if row.get("gamma") else None)
            runs[key].append({k: row[k] for k in row})
    for rows in runs.values():
        rows.sort(key=lambda r: int(r["pairs"]))
    return runs


def save(fig, path):
    temporary = path + ".tmp"
    fig.savefig(temporary, dpi=110, format="png")
    plt.close(fig)
    os.replace(temporary, path)


def finish_figure5(fig, axes, active_max, title, out, name="figure5.png"):
    for ax, (_, label, _) in zip(axes, PANELS):
        ax.set_xlabel("stereo pairs")
        ax.set_ylabel(label)
        if active_max:
            ax.set_xlim(0, active_max * 1.05)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle(title)
    fig.tight_layout()
    save(fig, os.path.join(out, name))


def figure5(runs, out):
    gammas = sorted({g for (_, g) in runs if g is not None})
    main_gamma = 0.7 if 0.7 in gammas else (gammas[0] if gammas else None)
    active_max = max((int(r["pairs"]) for (p, _), rows in runs.items() if p != "batch" for r in rows), default=0)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
    for ax, (column, label, scale) in zip(axes, PANELS):
        for (planner, gamma), rows in sorted(runs.items(), key=lambda kv: kv[0][0]):
            if planner != "batch" and gamma != main_gamma:
                continue
            x = [int(r["pairs"]) for r in rows]
            y = [float(r[column]) * scale for r in rows]
            colour = COLOURS.get(planner)
            if planner == "batch" and active_max:
                inside = [(a, b) for a, b in zip(x, y) if a <= active_max * 1.05]
                if inside:
                    ax.plot(*zip(*inside), color=colour, marker=".", label="batch")
                ax.axhline(y[-1], color=colour, linestyle="--", label=f"batch, final ({x[-1]} pairs)")
            else:
                ax.plot(x, y, color=colour, marker=".", label=planner)
    finish_figure5(fig, axes, active_max, "Reconstruction against stereo pairs (cf. paper fig. 5)", out)


def figure7(runs, out):
    gammas = sorted({g for (p, g) in runs if p == "scenic" and g is not None})
    if len(gammas) < 2:
        return False
    fig, ax = plt.subplots(figsize=(6, 4.3))
    for gamma in gammas:
        rows = runs[("scenic", gamma)]
        ax.plot([int(r["pairs"]) for r in rows], [float(r["coverage"]) for r in rows], marker=".", label=f"γ = {gamma:g}")
    ax.set_xlabel("stereo pairs")
    ax.set_ylabel("coverage (fraction of ground truth)")
    ax.set_title("Scenic planner: coverage per γ (cf. paper fig. 7)")
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save(fig, os.path.join(out, "figure7_gamma.png"))
    return True


TRACE_PANELS = [("cost of the goal (solid) and median particle (dotted)", ["goal_cost", "median_cost"]),
                ("goal view's rays into unobserved space", ["goal_rays_unobserved"]),
                ("free volume, m³: known (solid), reachable (dotted)", ["known_free_m3", "reachable_m3"]),
                ("coverage first brought (cumulative)", ["new_coverage"])]


def trace_figure(out):
    """trace.png from iterations.csv, the mean over agents per iteration; False without the file."""
    path = os.path.join(out, "iterations.csv")
    if not os.path.isfile(path):
        return False
    series = defaultdict(lambda: defaultdict(list))  # label -> iteration -> rows
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            series[f"{row['planner']}"][int(row["iteration"])].append(row)
    if not series:
        return False
    fig, axes = plt.subplots(1, 4, figsize=(19, 4.3))
    for ax, (label, columns) in zip(axes, TRACE_PANELS):
        for planner, by_iteration in sorted(series.items()):
            x = sorted(by_iteration)
            colour = COLOURS.get(planner.split("_gamma")[0])
            for column, style in zip(columns, ["-", ":"]):
                if column == "new_coverage":  # a sum over agents, accumulated
                    y, total = [], 0.0
                    for i in x:
                        total += sum(float(r[column]) for r in by_iteration[i])
                        y.append(total)
                else:
                    y = [sum(float(r[column]) for r in by_iteration[i]) / len(by_iteration[i]) for i in x]
                ax.plot(x, y, style, color=colour, label=planner if style == "-" else None)
        ax.set_xlabel("iteration")
        ax.set_title(label, fontsize=9)
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    fig.suptitle("The active loop's trace (iterations.csv)")
    fig.tight_layout()
    save(fig, os.path.join(out, "trace.png"))
    return True


def read_aggregate(path):
    """(label -> metric -> sorted [(pairs, mean, low, high)]) of the value rows, and the seed count."""
    with open(path, newline="") as f:
        return series_of(csv.DictReader(f))


def series_of(rows):
    """The value rows (no baseline) of aggregate rows as (label -> metric -> sorted points), seeds."""
    series = defaultdict(lambda: defaultdict(list))
    seeds = 0
    for row in rows:
        if row["baseline"]:
            continue
        series[row["planner"]][row["metric"]].append(
            (int(row["pairs"]), float(row["mean"]), float(row["ci_low"]), float(row["ci_high"])))
        seeds = max(seeds, int(row["seeds"]))
    for metrics in series.values():
        for points in metrics.values():
            points.sort()
    return series, seeds


def split_label(label):
    planner, _, gamma = label.partition("_gamma")
    return planner, (float(gamma) if gamma else None)


def band(ax, points, scale, colour, label):
    x = [p[0] for p in points]
    line, = ax.plot(x, [p[1] * scale for p in points], color=colour, marker=".", label=label)
    # The band in its line's colour (a planner without a fixed colour takes the next of the cycle).
    ax.fill_between(x, [p[2] * scale for p in points], [p[3] * scale for p in points], color=line.get_color(), alpha=0.2)


def aggregate_figures(path, out):
    series, seeds = read_aggregate(path)
    return draw_aggregate(series, seeds, out)


def coverage_bands(labelled, title, path):
    """Coverage bands of one planner, one per (label, colour, points) of `labelled`."""
    fig, ax = plt.subplots(figsize=(6, 4.3))
    for label, colour, points in labelled:
        band(ax, points, 1.0, colour, label)
    ax.set_xlabel("stereo pairs")
    ax.set_ylabel("coverage (fraction of visible ground truth)")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    save(fig, path)


def seeds_note(seeds):
    return f" ({seeds} seed{'s' if seeds != 1 else ''})"


def coverage_per_gamma(curves, seeds, title, path):
    """Coverage bands of one planner per gamma: curves = [(gamma, points)] or [(gamma, points, seeds)]
    (then each curve's legend names its seed count)."""
    colours = plt.cm.viridis([i / max(1, len(curves) - 1) for i in range(len(curves))])
    ordered = sorted(curves, key=lambda c: c[0])
    coverage_bands([(f"γ = {c[0]:g}" + (seeds_note(c[2]) if len(c) > 2 else ""), colour, c[1])
                    for colour, c in zip(colours, ordered)], title, path)


def coverage_per_value(curves, key, title, path):
    """Coverage bands of one planner per value of a study key (e.g. gain): curves =
    [(value, points, seeds)]; each curve's legend names its seed count."""
    colours = plt.cm.tab10(range(len(curves)))
    ordered = sorted(curves, key=lambda c: str(c[0]))
    coverage_bands([(f"{key} {value}" + seeds_note(seeds), colour, points)
                    for colour, (value, points, seeds) in zip(colours, ordered)], title, path)


def draw_aggregate(series, seeds, out, suffix="", title=""):
    """figure5<suffix>.png with bands, and figure7_gamma<suffix>.png when the runs swept gamma."""
    gammas = sorted({split_label(l)[1] for l in series if split_label(l)[1] is not None})
    main_gamma = 0.7 if 0.7 in gammas else (gammas[0] if gammas else None)
    active_max = max((p[0] for l, m in series.items() if l != "batch" for p in m["coverage"]), default=0)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.3))
    for ax, (metric, label, scale) in zip(axes, PANELS):
        for name in sorted(series):
            planner, gamma = split_label(name)
            if planner != "batch" and gamma != main_gamma:
                continue
            points = series[name][metric]
            if planner == "batch" and active_max:
                points = [p for p in points if p[0] <= active_max * 1.05] or points[-1:]
            band(ax, points, scale, COLOURS.get(planner), planner)
    heading = f"Mean over {seeds} seeds with 95 % confidence bands (cf. paper fig. 5)"
    finish_figure5(fig, axes, active_max, f"{title}: {heading}" if title else heading, out, f"figure5{suffix}.png")
    written = [f"figure5{suffix}.png"]
    scenic = [(split_label(l)[1], series[l]["coverage"]) for l in series
              if split_label(l)[0] == "scenic" and split_label(l)[1] is not None]
    if len(scenic) >= 2:
        coverage_per_gamma(scenic, seeds, f"Scenic: coverage per γ, {seeds} seeds (cf. paper fig. 7)",
                           os.path.join(out, f"figure7_gamma{suffix}.png"))
        written.append(f"figure7_gamma{suffix}.png")
    return written


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    aggregate = os.path.join(out, "aggregate.csv")
    if os.path.isfile(aggregate):
        written = aggregate_figures(aggregate, out)
        print("plots: " + ", ".join(os.path.join(out, w) for w in written))
        return
    path = os.path.join(out, "metrics.csv")
    if not os.path.isfile(path):
        sys.exit(f"plot_experiment: no {path} (run scenic experiment --out {out} first)")
    runs = read_runs(path)
    if not runs:
        sys.exit(f"plot_experiment: {path} has no rows")
    figure5(runs, out)
    written = ["figure5.png"] + (["figure7_gamma.png"] if figure7(runs, out) else [])
    written += ["trace.png"] if trace_figure(out) else []
    print("plots: " + ", ".join(os.path.join(out, w) for w in written))


if __name__ == "__main__":
    main()
