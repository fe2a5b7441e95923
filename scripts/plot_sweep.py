#!/usr/bin/python3
"""Figures of `scenic sweep`: reads DIR/aggregate.csv and DIR/aggregate.json (the study's cells)
and writes, per cell, DIR/figure5_<cell>.png (coverage, mean error and outlier ratio against
stereo pairs with 95 % confidence bands), and per group of cells that differ only in gamma (and in
which planners ran beside scenic, which does not change scenic's run), DIR/figure7_<group>.png
(scenic's coverage per gamma, cf. the paper's figure 7), and likewise per group of cells that
differ only in the SMC goal's gain, DIR/figure_gain_<group>.png. Uses Debian's
python3-matplotlib.

usage: plot_sweep.py DIR
"""
import csv
import json
import os
import re
import sys
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import plot_experiment as plots  # noqa: E402


def file_part(cell):
    """A cell as a file-name part: key-value pairs joined with '_' (like the run folders)."""
    text = "_".join(f"{k}-{v}" for k, v in cell)
    return re.sub(r"[^A-Za-z0-9.+-]", "_", text) or "all"


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    out = sys.argv[1]
    with open(os.path.join(out, "aggregate.json")) as f:
        keys = json.load(f)["cell_keys"]
    rows_of_cell = defaultdict(list)
    with open(os.path.join(out, "aggregate.csv"), newline="") as f:
        for row in csv.DictReader(f):
            rows_of_cell[tuple((k, row[k]) for k in keys if row[k] != "")].append(row)
    written = []
    per_gamma = defaultdict(list)  # cell without gamma -> [(gamma, coverage points of scenic)]
    per_gain = defaultdict(list)  # cell without gain -> [(gain, coverage points of scenic, seeds)]
    for cell, rows in sorted(rows_of_cell.items()):
        series, seeds = plots.series_of(rows)
        title = ", ".join(f"{k} {v}" for k, v in cell)
        written += plots.draw_aggregate(series, seeds, out, "_" + file_part(cell), title)
        gamma = dict(cell).get("gamma")
        if gamma is not None and "scenic" in series:
            rest = tuple((k, v) for k, v in cell if k not in ("gamma", "planners"))
            per_gamma[rest].append((float(gamma), series["scenic"]["coverage"], seeds))
        gain = dict(cell).get("gain")
        if gain is not None and "scenic" in series:
            rest = tuple((k, v) for k, v in cell if k != "gain")
            per_gain[rest].append((gain, series["scenic"]["coverage"], seeds))
    for rest, curves in sorted(per_gamma.items()):
        if len(curves) < 2:
            continue
        name = f"figure7_{file_part(rest)}.png"
        seeds = min(c[2] for c in curves)
        title = "Scenic: coverage per γ" + (", " + ", ".join(f"{k} {v}" for k, v in rest) if rest else "")
        plots.coverage_per_gamma(curves, seeds, title, os.path.join(out, name))
        written.append(name)
    for rest, curves in sorted(per_gain.items()):
        if len(curves) < 2:
            continue
        name = f"figure_gain_{file_part(rest)}.png"
        title = "Scenic: coverage per SMC gain" + (", " + ", ".join(f"{k} {v}" for k, v in rest) if rest else "")
        plots.coverage_per_value(curves, "gain", title, os.path.join(out, name))
        written.append(name)
    print("plots: " + ", ".join(os.path.join(out, w) for w in written))


if __name__ == "__main__":
    main()
