#!/usr/bin/python3
"""The server with a large map: load_map / save_map time and file size, map_stats, and `goal`
latency on it (each goal after a small observation, so that every one runs an SMC iteration).

usage: server_map_scale.py SCENIC_BINARY MAP.scmap --agents "x,y,z;x,y,z" [--goals 20]
                           [--particles 1000] [--out FILE.json]

MAP.scmap is a map the server's save_map or the experiment (<label>_map.scmap) wrote, at the
session's resolution (0.05 m unless --resolution). The agents must stand in free space of that
map (the experiment's start poses, or a pose from its trajectories PLY). Starts its own server on
a free loopback port with a temporary --data-root, and stops it. Prints one JSON object.
"""
import argparse
import json
import os
import random
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "clients", "python"))
from scenic_client import ScenicClient, pose  # noqa: E402


def percentile(values, q):
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def timed(client, op, **fields):
    t0 = time.perf_counter()
    result = client.call(op, **fields)
    return result, time.perf_counter() - t0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("scenic")
    parser.add_argument("map")
    parser.add_argument("--agents", required=True, help="x,y,z;x,y,z: the agents' positions (metres)")
    parser.add_argument("--goals", type=int, default=20)
    parser.add_argument("--particles", type=int, default=1000)
    parser.add_argument("--resolution", type=float, default=0.05)
    parser.add_argument("--out")
    args = parser.parse_args()
    agents = [[float(v) for v in a.split(",")] for a in args.agents.split(";")]
    if len(agents) < 1 or any(len(a) != 3 for a in agents):
        sys.exit("server_map_scale: --agents must be x,y,z;x,y,z")
    root = tempfile.mkdtemp(prefix="scenic-map-scale-")
    shutil.copy(args.map, os.path.join(root, "in.scmap"))
    server = subprocess.Popen([args.scenic, "serve", "--port", "0", "--data-root", root, "--max-request-budget", "600",
                               "--request-budget", "600"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        port = int(server.stdout.readline().strip().rsplit(":", 1)[1])
        client = ScenicClient("127.0.0.1", port, timeout=600)
        client.call("configure", agents=[pose(a) for a in agents], particles=args.particles, resolution=args.resolution,
                    seed=1)
        loaded, load_s = timed(client, "load_map", file="in.scmap")
        stats, stats_s = timed(client, "map_stats")
        saved, save_s = timed(client, "save_map", file="out.scmap")
        rng = random.Random(3)
        latencies, iterated = [], 0
        for k in range(args.goals):
            # A few points near the first agent: the map changes, so the goal runs an SMC iteration.
            a = agents[0]
            pts = [[a[0] + rng.uniform(1.5, 2.0), a[1] + rng.uniform(-0.5, 0.5), a[2] + rng.uniform(-0.3, 0.3)] for _ in range(20)]
            client.call("observe_points", points=pts, covariances=[[1e-4, 0, 0, 1e-4, 0, 1e-4]] * len(pts), origin=a)
            result, seconds = timed(client, "goal", agent=k % len(agents))
            latencies.append(seconds)
            iterated += bool(result.get("iterated"))
        summary = {
            "benchmark": "server_map_scale", "map": os.path.abspath(args.map), "map_bytes": os.path.getsize(args.map),
            "map_stats": stats, "load_map_s": load_s, "save_map_s": save_s, "saved_bytes": saved.get("bytes"),
            "map_stats_s": stats_s, "particles": args.particles, "goals": args.goals, "goals_iterated": iterated,
            "goal_p50_ms": 1000 * percentile(latencies, 0.5), "goal_p99_ms": 1000 * percentile(latencies, 0.99),
            "goal_max_ms": 1000 * max(latencies), "loaded": loaded,
        }
        text = json.dumps(summary, indent=2)
        print(text)
        if args.out:
            with open(args.out + ".tmp", "w") as f:
                f.write(text + "\n")
            os.replace(args.out + ".tmp", args.out)
    finally:
        server.terminate()
        server.wait(30)
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
