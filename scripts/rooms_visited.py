#!/usr/bin/python3
"""Which rooms of the house the agents passed through, and when: from an experiment on the built-in
house (house_plan.json, iterations.csv).

usage: rooms_visited.py RUN_DIR [--planner P]

For each planner (or --planner), each agent's position at every iteration is placed in a room,
the corridor or a doorway (inside a door opening, or within 0.3 m of one where no room or corridor
box holds it); prints, per planner, the pair count at which each space was first entered, the
rooms entered by 50, 150, 500 and 1500 pairs, and the door crossings (a change of space). Writes
rooms_visited.json beside the inputs.
"""
import argparse
import csv
import json
import os
import sys


def inside(box, p, margin=0.0):
    return all(box[a] - margin <= p[a] <= box[a + 3] + margin for a in range(3))


def space_of(plan, p):
    for i, room in enumerate(plan["rooms"]):
        if inside(room, p):
            return f"room {i}"
    if inside(plan["corridor"], p):
        return "corridor"
    for door in plan["doors"]:
        if inside(door["opening"], p, 0.3):
            return "door"
    return "outside"


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("run")
    parser.add_argument("--planner")
    args = parser.parse_args()
    plan_path = os.path.join(args.run, "house_plan.json")
    if not os.path.exists(plan_path):
        sys.exit(f"rooms_visited: {plan_path} is missing (written by scenic experiment --scene house)")
    plan = json.load(open(plan_path))
    rows = list(csv.DictReader(open(os.path.join(args.run, "iterations.csv"))))
    report = {}
    for planner in sorted({r["planner"] for r in rows}):
        if args.planner and planner != args.planner:
            continue
        mine = [r for r in rows if r["planner"] == planner]
        first, last_space, crossings = {}, {}, 0
        for r in mine:
            p = (float(r["x"]), float(r["y"]), float(r["z"]))
            space = space_of(plan, p)
            pairs = int(r["pairs_before"])
            if space.startswith("room") or space == "corridor":
                first.setdefault(space, pairs)
                agent = r["agent"]
                if agent in last_space and last_space[agent] != space:
                    crossings += 1
                last_space[agent] = space
        rooms = {k: v for k, v in first.items() if k.startswith("room")}
        by = {str(n): sum(1 for v in rooms.values() if v <= n) for n in (50, 150, 500, 1500)}
        report[planner] = {"first_entered_at_pairs": dict(sorted(first.items(), key=lambda kv: kv[1])),
                           "rooms_entered_by_pairs": by, "rooms": len(plan["rooms"]), "space_changes": crossings}
        print(f"{planner}: {len(rooms)} of {len(plan['rooms'])} rooms entered; by pairs {by}; "
              f"{crossings} changes of space; first entries {report[planner]['first_entered_at_pairs']}")
    out = os.path.join(args.run, "rooms_visited.json")
    with open(out + ".tmp", "w") as f:
        json.dump(report, f, indent=1)
    os.replace(out + ".tmp", out)


if __name__ == "__main__":
    main()
