#!/usr/bin/python3
"""benchmarks/loop_time.py with one binary as both sides: it reports each round's loop time per
iteration from timing.csv, the candidate's median over the baseline's, identical pairs (the same
binary and seed must give the same pairs.csv), and whether the target is met; a bad argument is
refused."""
import json
import subprocess
import sys

SCENIC, SCRIPT = sys.argv[1], sys.argv[2]


def main():
    done = subprocess.run([sys.executable, SCRIPT, SCENIC, SCENIC, "--pairs", "4", "--rounds", "2", "--args=--quick"],
                          capture_output=True, text=True, check=True)
    report = json.loads(done.stdout)
    assert report["benchmark"] == "loop_time" and report["pairs"] == 4, report
    for side in ("baseline", "candidate"):
        runs = report["rounds"][side]
        assert len(runs) == 2, runs
        for r in runs:
            assert r["iterations"] >= 1 and r["loop_s"] > 0 and r["smc_s"] >= 0 and r["sensor_s"] >= 0, r
        assert min(r["loop_s"] for r in runs) <= report["median"][side]["loop_s"] <= max(r["loop_s"] for r in runs)
    ratio = report["candidate_over_baseline"]["loop_s"]
    assert abs(ratio - report["median"]["candidate"]["loop_s"] / report["median"]["baseline"]["loop_s"]) < 0.01, report
    assert report["identical_pairs"] is True and report["columns_not_compared"] == [], report
    assert report["candidate_meets_target"] == (report["median"]["candidate"]["loop_s"] <= report["target_s"]), report
    assert "round 2 of 2: candidate" in done.stderr, done.stderr
    bad = subprocess.run([sys.executable, SCRIPT, SCENIC, SCENIC, "--rounds", "0"], capture_output=True, text=True)
    assert bad.returncode != 0 and "--rounds" in bad.stderr, bad
    print("loop_time_test: ok")


if __name__ == "__main__":
    main()
