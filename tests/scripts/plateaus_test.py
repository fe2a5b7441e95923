#!/usr/bin/python3
"""plateaus.py on a hand-built run whose answer is known: one flat stretch of 12 pairs (a window of
< 1 % new coverage), its agent-iterations put down to the causes the docstring gives."""
import json
import os
import subprocess
import sys
import tempfile

SCRIPT = sys.argv[1]
PAIRS = "planner,gamma,pair,kept,covisible_fraction,new_coverage\n"
ITERATIONS = ("planner,gamma,iteration,agent,pairs_before,has_goal,goal_rays_unobserved,goal_distance_m,role,"
              "move_m,new_pairs,goal_unobserved_depth_m\n")


def main():
    with tempfile.TemporaryDirectory() as run:
        # Pairs 1-2 bring 10 % each; pairs 3-14 bring 0.05 % each (0.6 % in all: flat); pair 15 5 %.
        # One pair per iteration, agent 0 making it, agent 1 holding still as the partner; made by
        # iterations 1..14 (pair k+1 by iteration k, the initial pair first).
        new = [0.1, 0.1] + [0.0005] * 12 + [0.05]
        pairs = [f"scenic,0.7,{k + 1},{5000 if k != 5 else 10},{0.5 if k != 5 else 0.01},{c}" for k, c in enumerate(new)]
        rows = []
        for it in range(1, 15):
            before = it  # the initial pair, then one per iteration
            # agent 0: iteration 5 makes pair 6, unmatchable (10 points, 1 % co-visible); iterations
            # 2-4 see no unobserved ray; 6-9 travel to a far goal; 10-14 are near a goal that sees the
            # unknown but bring nothing new.
            unobserved = 0.0 if it in (2, 3, 4) else 0.5
            distance = 2.0 if it in (6, 7, 8, 9) else 0.2
            # The depth at which the goal view meets the unknown: agent 0 at 0.1 it m, agent 1 none (-1).
            rows.append(f"scenic,0.7,{it},0,{before},1,{unobserved},{distance},mover,0.3,1,{0.1 * it}")
            rows.append(f"scenic,0.7,{it},1,{before},1,0.5,0.2,partner,0,0,-1")
        with open(os.path.join(run, "pairs.csv"), "w") as f:
            f.write(PAIRS + "".join(p + "\n" for p in pairs))
        with open(os.path.join(run, "iterations.csv"), "w") as f:
            f.write(ITERATIONS + "".join(r + "\n" for r in rows))
        with open(os.path.join(run, "metrics.csv"), "w") as f:
            f.write("planner,pairs,coverage\nscenic,2,0.2\nscenic,10,0.204\n")
        out = json.loads(subprocess.run([sys.executable, SCRIPT, run, "--json"], check=True, capture_output=True,
                                        text=True).stdout)
        s = out["scenic"]
        # The flat window: pairs 3-14 (12 pairs, 0.6 %); with pair 2 it would hold 10.6 %.
        assert [st[1:3] for st in s["stretches"]] == [[3, 14]], s["stretches"]
        assert s["stretches"][0][3] == 0.2 and s["longest_below_70"] == 12, s
        # Iterations with pairs_before in [2, 14): 2..13, both agents: 24 agent-iterations.
        expected = {"partner": 12, "no better goal": 3, "unmatchable pair": 1, "on its way": 4, "nothing new": 4}
        assert s["causes"] == expected, s["causes"]
        # Agent 0's depths over iterations 2..13 (0.2..1.3 m; agent 1's -1 are not counted): median 0.75.
        assert abs(s["median_goal_unobserved_depth_m"] - 0.75) < 1e-9, s["median_goal_unobserved_depth_m"]
    print("PASS")


if __name__ == "__main__":
    main()
