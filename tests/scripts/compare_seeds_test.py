#!/usr/bin/python3
"""compare_seeds.py on hand-built seed folders whose answer is known: the paired difference of the
coverage, its Student-t interval and its mark, and the pair statistics it takes from pair_failures.py."""
import os
import subprocess
import sys
import tempfile

SCRIPT = sys.argv[1]
PAIRS_HEADER = "planner,gamma,pair,baseline_m,covisible_fraction,recall,kept\n"
METRICS_HEADER = "planner,pairs,coverage,outlier_ratio,mean_error\n"


def write_seed(folder, seed, coverage, kept, mean_error=0.01):
    """One seed's run: scenic with the given final coverage and mean error, four pairs (all co-visible 50 %) keeping `kept` points."""
    run = os.path.join(folder, "seed%d" % seed)
    os.makedirs(run)
    with open(os.path.join(run, "pairs.csv"), "w") as f:
        f.write(PAIRS_HEADER)
        for i, k in enumerate(kept):
            f.write("scenic,0.7,%d,0.3,0.5,0.4,%d\n" % (i + 1, k))
    with open(os.path.join(run, "metrics.csv"), "w") as f:
        f.write(METRICS_HEADER + "scenic,2,0.1,0.05,0.02\nscenic,4,%g,0.04,%g\n" % (coverage, mean_error))


def row(output, metric):
    lines = [l for l in output.splitlines() if "| %s |" % metric in l]
    assert len(lines) == 1, output
    return [c.strip() for c in lines[0].strip("|").split("|")]


def main():
    with tempfile.TemporaryDirectory() as work:
        a, b = os.path.join(work, "a"), os.path.join(work, "b")
        # Coverage B - A = +0.10, +0.12, +0.14 over seeds 1-3: mean 0.12, s = 0.02, t_2 = 4.303,
        # half width 4.303 * 0.02 / sqrt(3) = 0.0497 -> [0.070, 0.170], which excludes 0.
        for seed, (ca, cb) in enumerate([(0.5, 0.6), (0.4, 0.52), (0.3, 0.44)], start=1):
            write_seed(a, seed, ca, [50, 500, 5000, 5000])    # under 100: 1 of 4; under 1000: 2 of 4
            write_seed(b, seed, cb, [5000, 5000, 5000, 900], 0.01 + 0.001 * seed)  # under 100: 0; under 1000: 1 of 4
        write_seed(a, 4, 0.9, [5000] * 4)  # a seed only A has is left out
        out = subprocess.run([sys.executable, SCRIPT, a, b], check=True, capture_output=True, text=True).stdout
        coverage = row(out, "coverage")
        assert coverage[1] == "3", out
        assert coverage[3:5] == ["0.400", "0.520"], coverage
        assert coverage[5] == "+0.120 [+0.070, +0.170] *", coverage
        assert row(out, "under_100")[3:6] == ["0.250", "0.000", "-0.250 [-0.250, -0.250] *"], out
        assert row(out, "covisible_under_1000")[3:5] == ["0.500", "0.250"], out
        # Mean error B - A = +0.001, +0.002, +0.003 m (the last metrics row's): mean +0.002, s = 0.001,
        # half width 4.303 * 0.001 / sqrt(3) = 0.0025 -> [-0.000, +0.004], which includes 0.
        assert row(out, "mean_error")[3:6] == ["0.010", "0.012", "+0.002 [-0.000, +0.004]"], out
        assert "scenic seed 1: the runs differ from pair 1" in out, out  # 50 against 5000 points
        # The same folder against itself: no difference, no mark.
        same = subprocess.run([sys.executable, SCRIPT, a, a], check=True, capture_output=True, text=True).stdout
        assert row(same, "coverage")[5] == "+0.000 [+0.000, +0.000]", same
        assert "scenic seed 2: identical runs" in same, same
        # Runs equal up to their third pair.
        c, d = os.path.join(work, "c"), os.path.join(work, "d")
        write_seed(c, 1, 0.5, [50, 500, 5000, 5000])
        write_seed(d, 1, 0.5, [50, 500, 4999, 5000])
        third = subprocess.run([sys.executable, SCRIPT, c, d], check=True, capture_output=True, text=True).stdout
        assert "scenic seed 1: the runs differ from pair 3" in third, third
        # No common seed: an error, not an empty table.
        empty = os.path.join(work, "empty")
        os.makedirs(empty)
        failed = subprocess.run([sys.executable, SCRIPT, a, empty], capture_output=True, text=True)
        assert failed.returncode != 0 and "no seed" in failed.stderr, failed
    print("compare_seeds_test: ok")


if __name__ == "__main__":
    main()
