#!/usr/bin/python3
"""What the browser viewer costs, as JSON (stdout, and --out FILE):

- results: for each planner of an experiment's results folder, the bytes the page reads and the
  seconds from opening the page in headless Chromium to its status "ready" (every file fetched and
  parsed, the scene drawn), the median of --repeats;
- live: a map (`scenic demo`'s room, saved and loaded into a `scenic serve --http-port` session):
  the `snapshot` reply's bytes and latency over WebSocket at several max_voxels limits, and the
  live page's time to ready.

usage: viewer_load.py SCENIC_BINARY RESULTS_DIR [--repeats 3] [--out FILE]
Chromium renders with SwiftShader (software GL) here, so the seconds are an upper bound of a
desktop browser's.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "tests", "server"))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "clients", "python"))
import websocket  # noqa: E402
from live_view_test import Browser  # noqa: E402  (the tests' DevTools driver)
from scenic_client import ScenicClient, pose  # noqa: E402


def time_to_ready(url, expect=None, timeout=300):
    start = time.time()
    browser = Browser(url)
    try:
        status = browser.wait_status(lambda s: s["data"].get("state") in ("ready", "error"), timeout)
        elapsed = time.time() - start
        if status["data"].get("state") != "ready" or (expect and expect not in status["text"]):
            raise RuntimeError(f"{url}: {status}")
        return elapsed
    finally:
        browser.close()


def results_load(scenic, results, repeats):
    view = subprocess.Popen([scenic, "view", results, "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    port = int(re.search(r":(\d+)/", view.stdout.readline()).group(1))
    try:
        labels = list(json.load(open(os.path.join(results, "summary.json")))["planners"])
        files = sorted(os.listdir(results))
        out = {}
        for label in labels:
            own = [f for f in files if f.startswith(label + "_") and f.endswith(".ply") and "_particles_iter" not in f]
            shared = [f for f in ["summary.json", "metrics.csv", "pairs.csv", "iterations.csv", "ground_truth.ply"] if f in files]
            seconds = [time_to_ready(f"http://127.0.0.1:{port}/?planner={label}", label) for _ in range(repeats)]
            out[label] = {"bytes": sum(os.path.getsize(os.path.join(results, f)) for f in own + shared),
                          "files": own + shared, "seconds_to_ready": statistics.median(seconds)}
        return out
    finally:
        view.terminate()
        view.wait(30)


def live_load(scenic, repeats):
    with tempfile.TemporaryDirectory(prefix="scenic-viewer-load-") as data:
        subprocess.run([scenic, "demo", "--out", data, "--scans", "24", "--rays", "200000"], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        server = subprocess.Popen([scenic, "serve", "--port", "0", "--http-port", "0", "--data-root", data],
                                  stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
        tcp = int(server.stdout.readline().strip().rsplit(":", 1)[1])
        http_port = int(re.search(r":(\d+)/", server.stdout.readline()).group(1))
        try:
            client = ScenicClient("127.0.0.1", tcp)
            client.call("configure", agents=[pose([3, 2.5, 1.2])], particles=1000, seed=1)
            client.call("load_map", file="demo.scmap")
            stats = client.call("map_stats")
            ws = websocket.create_connection(f"ws://127.0.0.1:{http_port}/ws", timeout=120)
            snapshots = {}
            for limit in [2000000, 200000, 150000, 50000, 10000]:
                times, size, level = [], 0, 0
                for i in range(repeats):
                    start = time.time()
                    ws.send(json.dumps({"id": i, "op": "snapshot", "max_voxels": limit}))
                    reply = ws.recv()
                    times.append(time.time() - start)
                    size = len(reply)
                    level = json.loads(reply)["result"]["level"]
                snapshots[str(limit)] = {"bytes": size, "level": level, "seconds": statistics.median(times)}
            ws.close()
            page = statistics.median(time_to_ready(f"http://127.0.0.1:{http_port}/", "live") for _ in range(repeats))
            client.close()
            return {"map": {k: stats[k] for k in ("occupied", "frontier", "points", "empty")}, "snapshot": snapshots,
                    "page_seconds_to_ready": page}
        finally:
            server.terminate()
            server.wait(60)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenic")
    parser.add_argument("results")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out")
    a = parser.parse_args()
    report = {"results": results_load(a.scenic, a.results, a.repeats), "live": live_load(a.scenic, a.repeats)}
    text = json.dumps(report, indent=2)
    print(text)
    if a.out:
        with open(a.out, "w") as f:
            f.write(text + "\n")


if __name__ == "__main__":
    main()
