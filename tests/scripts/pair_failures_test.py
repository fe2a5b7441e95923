#!/usr/bin/python3
"""pair_failures.py on a hand-built study whose answer is known: the share of the failing co-visible
pairs whose views refuse windows even on the true planes, over seeds with and without the column."""
import os
import subprocess
import sys
import tempfile

SCRIPT = sys.argv[1]


def write_run(study, name, header, rows):
    run = os.path.join(study, "runs", name)
    os.makedirs(run)
    with open(os.path.join(run, "pairs.csv"), "w") as f:
        f.write(header + "".join(r + "\n" for r in rows))
    with open(os.path.join(run, "metrics.csv"), "w") as f:
        f.write("planner,pairs,coverage,outlier_ratio,mean_error\nscenic,4,0.3,0.05,0.01\n")


def cell(output, column):
    header = [c.strip() for c in output.splitlines()[0].strip("|").split("|")]
    lines = [l for l in output.splitlines() if l.startswith("| room | scenic |")]
    assert len(lines) == 1, output
    return [c.strip() for c in lines[0].strip("|").split("|")][header.index(column)]


def main():
    with tempfile.TemporaryDirectory() as study:
        header = "planner,gamma,pair,covisible_fraction,recall,kept,true_plane_passing_share\n"
        # Seed 1: four co-visible pairs; three keep under 1,000 points, of which two have true-plane
        # windows passing under 10 % (0.05, 0.02) and one has 0.6: refused 2 of 3. A pair without
        # overlap (0.1) that fails is not counted; nan (no window scored) is left out.
        write_run(study, "room_seed-1", header, [
            "scenic,0.7,1,0.5,0.1,50,0.05", "scenic,0.7,2,0.5,0.1,500,0.02", "scenic,0.7,3,0.5,0.1,900,0.6",
            "scenic,0.7,4,0.5,0.9,5000,0.01", "scenic,0.7,5,0.1,0.0,0,0.0", "scenic,0.7,6,0.5,0.0,10,nan"])
        # Seed 2 predates the column: no value, left out of the mean.
        write_run(study, "room_seed-2", header.replace(",true_plane_passing_share", ""), ["scenic,0.7,1,0.5,0.1,50"])
        out = subprocess.run([sys.executable, SCRIPT, study], check=True, capture_output=True, text=True).stdout
        assert cell(out, "refused_by_the_views") == "0.667 (0.667–0.667)", out
        assert cell(out, "covisible_under_1000").startswith("0.900 "), out  # (4 of 5 + 1 of 1) / 2
        assert cell(out, "seeds") == "2", out
    print("pair_failures_test: ok")


if __name__ == "__main__":
    main()
