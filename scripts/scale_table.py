#!/usr/bin/python3
"""How time and memory grow with the map: a table and a figure from experiment runs' timing.csv.

usage: scale_table.py RUN_DIR [RUN_DIR ...] [--at 150,500,1500] [--out DIR]

Each RUN_DIR is a `scenic experiment` output folder (summary.json, timing.csv). For each run and
each planner in it, at each pair count of --at that the run reached: the mean of each stage's time
per iteration over the iterations whose pairs lie within 10 % (at least 50 pairs) below that count (SMC goals, scene
update, planning, sensing, and the loop: their sum), the map's voxels (occupied + empty + frontier)
and the Embree scene's boxes and primitives there, and the process's peak RSS. Then, per run, the
growth exponent of the SMC time in the map's voxel count (the slope of log time against log voxels
over all iterations: under 1 is sub-linear). Writes scale.md (the table), scale.json and
scale.png (time per iteration and SMC time against the map's voxels) to --out (default: the first
RUN_DIR).
"""
import argparse
import csv
import json
import math
import os
import sys


def read_timing(run_dir):
    path = os.path.join(run_dir, "timing.csv")
    if not os.path.exists(path):
        sys.exit(f"scale_table: {path} is missing (a run of scenic experiment writes it)")
    rows = list(csv.DictReader(open(path)))
    for r in rows:
        for k, v in r.items():
            if k != "planner":
                r[k] = float(v)
        r["voxels"] = r["occupied_voxels"] + r["empty_voxels"] + r["frontier_voxels"]
        r["loop_seconds"] = r["smc_seconds"] + r["plan_seconds"] + r["sensor_seconds"]
    return rows


def window(rows, pairs):
    """The iterations whose pairs lie within 10 % below `pairs` (at least the last 50 pairs)."""
    low = pairs - max(50, 0.1 * pairs)
    chosen = [r for r in rows if low < r["pairs"] <= pairs]
    return chosen if chosen and max(r["pairs"] for r in rows) >= pairs else []


def mean(rows, key):
    return sum(r[key] for r in rows) / len(rows)


def slope(xs, ys):
    """Least-squares slope of log y against log x (points with x, y > 0)."""
    pts = [(math.log(x), math.log(y)) for x, y in zip(xs, ys) if x > 0 and y > 0]
    if len(pts) < 3:
        return None
    mx = sum(p[0] for p in pts) / len(pts)
    my = sum(p[1] for p in pts) / len(pts)
    sxx = sum((p[0] - mx) ** 2 for p in pts)
    return sum((p[0] - mx) * (p[1] - my) for p in pts) / sxx if sxx > 0 else None


def describe(run_dir):
    summary = json.load(open(os.path.join(run_dir, "summary.json")))
    params = summary["parameters"]
    scene = summary.get("scene") or os.path.basename(os.path.normpath(run_dir))
    return {
        "run": os.path.basename(os.path.normpath(run_dir)),
        "scene": scene,
        "voxel_size": params.get("voxel_size", summary.get("voxel_size")),
        "particles": params["particles"],
        "dataset_poses": summary["dataset"]["poses"],
        "world_seconds": summary["ground_truth"]["seconds"],
        "planners": summary["planners"],
    }


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", nargs="+")
    parser.add_argument("--at", default="150,500,1500")
    parser.add_argument("--out")
    args = parser.parse_args()
    at = [int(v) for v in args.at.split(",")]
    out = args.out or args.runs[0]
    table, curves = [], []
    for run_dir in args.runs:
        info = describe(run_dir)
        rows = read_timing(run_dir)
        for planner in sorted({r["planner"] for r in rows}):
            mine = [r for r in rows if r["planner"] == planner]
            exponent = slope([r["voxels"] for r in mine], [r["smc_seconds"] for r in mine])
            curves.append((f'{info["run"]} {planner}', mine))
            for pairs in at:
                w = window(mine, pairs)
                if not w:
                    continue
                table.append({
                    "run": info["run"], "planner": planner, "pairs": pairs, "voxel_size": info["voxel_size"],
                    "particles": info["particles"], "dataset_poses": info["dataset_poses"],
                    "map_voxels": int(w[-1]["voxels"]), "occupied": int(w[-1]["occupied_voxels"]),
                    "scene_boxes": int(w[-1]["scene_boxes"]), "scene_primitives": int(w[-1]["scene_primitives"]),
                    "smc_s": mean(w, "smc_seconds"), "scene_s": mean(w, "scene_seconds"),
                    "plan_s": mean(w, "plan_seconds"), "sensor_s": mean(w, "sensor_seconds"),
                    "loop_s": mean(w, "loop_seconds"), "iteration_s": mean(w, "iteration_seconds"),
                    "peak_rss_mb": max(r["peak_rss_mb"] for r in w), "smc_voxel_exponent": exponent,
                    "world_s": info["world_seconds"],
                })
    if not table:
        sys.exit("scale_table: no run reached any of the --at pair counts")
    lines = ["| run | planner | pairs | voxel | particles | map voxels | Embree boxes / prims | SMC s | scene s | "
             "plan s | sensing s | loop s/iter | peak RSS MB | SMC ~ voxels^k |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for t in table:
        k = "-" if t["smc_voxel_exponent"] is None else f'{t["smc_voxel_exponent"]:.2f}'
        lines.append(f'| {t["run"]} | {t["planner"]} | {t["pairs"]} | {t["voxel_size"]} | {t["particles"]} | '
                     f'{t["map_voxels"]:,} | {t["scene_boxes"]:,} / {t["scene_primitives"]:,} | {t["smc_s"]:.3f} | '
                     f'{t["scene_s"]:.3f} | {t["plan_s"]:.3f} | {t["sensor_s"]:.3f} | {t["loop_s"]:.3f} | '
                     f'{t["peak_rss_mb"]:.0f} | {k} |')
    os.makedirs(out, exist_ok=True)
    with open(os.path.join(out, "scale.md"), "w") as f:
        f.write("\n".join(lines) + "\n")
    with open(os.path.join(out, "scale.json"), "w") as f:
        json.dump(table, f, indent=1)
    print("\n".join(lines))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("scale_table: matplotlib missing, no figure", file=sys.stderr)
        return
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4))
    for name, rows in curves:
        a.plot([r["pairs"] for r in rows], [r["loop_seconds"] for r in rows], ".", ms=2, label=name)
        b.loglog([r["voxels"] for r in rows], [r["smc_seconds"] for r in rows], ".", ms=2, label=name)
    a.set_xlabel("pairs")
    a.set_ylabel("loop s / iteration (SMC + plan + sensing)")
    b.set_xlabel("map voxels (occupied + empty + frontier)")
    b.set_ylabel("SMC time per iteration (s)")
    for ax in (a, b):
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(out, "scale.png"), dpi=120)
    print(f"wrote {out}/scale.md, scale.json, scale.png")


if __name__ == "__main__":
    main()
