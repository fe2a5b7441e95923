#!/usr/bin/python3
"""The live view's own CPU cost: a headless Chromium keeps `scenic serve --http-port`'s page open
while a client observes a growing wall every 0.5 s; the CPU seconds of the browser's whole process
tree (from /proc) per window, for each page setting in turn, as JSON on stdout.

usage: live_page_cpu.py SCENIC_BINARY [--seconds 20] [--modes auto,on,auto,on]

A mode is the page's #antialias= value: auto (off on software WebGL, the default), on or off.
Alternate the modes, as the default does: this machine's speed drifts between windows.
"""
import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "clients", "python"))
from scenic_client import ScenicClient, pose  # noqa: E402

BROWSERS = ["/usr/bin/chromium-headless-shell", "/usr/bin/chromium"]


def tree_cpu_seconds(root):
    """User + system CPU seconds of `root` and every process below it."""
    stats = {}
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
            stats[int(pid)] = (int(fields[1]), int(fields[11]) + int(fields[12]))
        except OSError:
            pass
    tree, grew = {root}, True
    while grew:
        grew = False
        for pid, (parent, _) in stats.items():
            if parent in tree and pid not in tree:
                tree.add(pid)
                grew = True
    return sum(stats[p][1] for p in tree if p in stats) / os.sysconf("SC_CLK_TCK")


def window(client, url, mode, seconds, rng):
    browser = next((b for b in BROWSERS if os.path.exists(b)), None)
    if browser is None:
        raise RuntimeError("needs Chromium (apt-get install chromium-headless-shell)")
    profile = tempfile.mkdtemp(prefix="scenic-live-cpu-")
    page = subprocess.Popen([browser, "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                             f"--user-data-dir={profile}", f"{url}#antialias={mode}"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        time.sleep(4)  # the page loads and draws its first snapshot
        cpu, start, n = tree_cpu_seconds(page.pid), time.time(), 0
        while time.time() - start < seconds:
            x = 3 + 0.02 * n
            points = [[x + rng.uniform(-0.01, 0.01), 0.5 + 0.05 * i, 0.2 + 0.05 * j] for i in range(30) for j in range(30)]
            client.call("observe_points", points=points, covariances=[[1e-4, 0, 0, 1e-4, 0, 1e-4]] * len(points),
                        origin=[1, 1, 1])
            n += 1
            time.sleep(0.5)
        used, elapsed = tree_cpu_seconds(page.pid) - cpu, time.time() - start
    finally:
        os.killpg(page.pid, signal.SIGKILL)  # the whole group: its GPU and renderer processes outlive a killed parent
        page.wait(30)
        shutil.rmtree(profile, ignore_errors=True)
    return {"antialias": mode, "seconds": round(elapsed, 1), "browser_cpu_seconds": round(used, 2),
            "cores": round(used / elapsed, 3), "observations": n}


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenic")
    parser.add_argument("--seconds", type=float, default=20.0)
    parser.add_argument("--modes", default="auto,on,auto,on")
    args = parser.parse_args()
    server = subprocess.Popen([args.scenic, "serve", "--port", "0", "--http-port", "0"],
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        port = int(server.stdout.readline().strip().rsplit(":", 1)[1])
        url = server.stdout.readline().split(" at ")[1].split()[0]
        rng = random.Random(1)
        with ScenicClient(port=port) as client:
            client.call("configure", agents=[pose([1, 1, 1]), pose([1.3, 1, 1])], particles=300)
            results = [window(client, url, mode, args.seconds, rng) for mode in args.modes.split(",")]
    finally:
        server.terminate()
        server.wait(30)
    print(json.dumps({"benchmark": "live_page_cpu", "cpus": os.cpu_count(), "windows": results}, indent=1))


if __name__ == "__main__":
    main()
