#!/usr/bin/python3
"""Bounded load test of `scenic serve`: N concurrent clients issue `cost` (100 poses each) and
`goal` requests while one client streams `observe_points`; reports throughput and p50/p99 latency
per op as JSON (stdout, and --out FILE).

usage: server_load.py SCENIC_BINARY [--clients 8,32] [--seconds 12] [--out FILE] [--server-args "--threads 8"]
                      [--live-page]
Starts its own server on a free loopback port; at most 30 s of load in total by default.
--live-page: the server also serves the live view (--http-port), and a headless Chromium keeps the
viewer's page open on it during each load run (the page watches the session and takes a snapshot
after each change, at most one a second): what a person watching costs the controllers, the
browser's own drawing included when it runs on the server's machine.
--watcher: the same without a browser: a WebSocket client that does what the page does (watch,
then a snapshot after each event, at most one a second): the server's side of a viewer elsewhere.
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
import threading
import time

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "clients", "python"))
from scenic_client import ScenicClient, pose  # noqa: E402


def percentile(values, q):
    if not values:
        return None
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, int(round(q * (len(ordered) - 1))))]


def wall(x, n, seed):
    rng = random.Random(seed)
    pts = [[x + rng.uniform(-0.01, 0.01), 1 + 0.05 * i, 0.2 + 0.05 * j] for i in range(n) for j in range(30)]
    return pts, [[1e-4, 0, 0, 1e-4, 0, 1e-4]] * len(pts)


def run_load(port, clients, seconds):
    setup = ScenicClient("127.0.0.1", port)
    setup.call("configure", agents=[pose([3, 2.5, 1.2]), pose([3.3, 2.5, 1.2])], particles=1000, seed=1)
    pts, covs = wall(5.0, 60, 0)
    setup.call("observe_points", points=pts, covariances=covs, origin=[3, 2.5, 1.2])
    setup.call("goal", agent=0)
    setup.call("goal", agent=1)
    latencies = {"cost": [], "goal": [], "observe_points": []}
    goals_iterated = [0]
    goal_timings = []  # (client-side latency, the reply's own timing)
    errors = []
    stop = time.time() + seconds
    lock = threading.Lock()
    rng = random.Random(5)
    poses = [pose([rng.uniform(2.5, 3.5), rng.uniform(2, 3), rng.uniform(1, 1.4)]) for _ in range(100)]

    def worker(k):
        try:
            with ScenicClient("127.0.0.1", port) as c:
                i = 0
                while time.time() < stop:
                    op = "goal" if (i + k) % 4 == 0 else "cost"
                    t0 = time.perf_counter()
                    reply = c.request(op, agent=k % 2) if op == "goal" else c.request("cost", poses=poses)
                    dt = time.perf_counter() - t0
                    with lock:
                        latencies[op].append(dt)
                        if not reply.get("ok"):
                            errors.append(reply.get("error"))
                        elif op == "goal":
                            goals_iterated[0] += bool(reply["result"]["iterated"])
                            goal_timings.append((dt, reply["result"].get("timing", {})))
                    i += 1
        except Exception as e:  # noqa: BLE001
            with lock:
                errors.append(repr(e))

    def streamer():
        try:
            with ScenicClient("127.0.0.1", port) as c:
                i = 0
                while time.time() < stop:
                    p, cv = wall(5.1 + 0.01 * (i % 20), 5, i)
                    t0 = time.perf_counter()
                    reply = c.request("observe_points", points=p, covariances=cv, origin=[3, 2.5, 1.2])
                    with lock:
                        latencies["observe_points"].append(time.perf_counter() - t0)
                        if not reply.get("ok"):
                            errors.append(reply.get("error"))
                    i += 1
                    time.sleep(0.05)
        except Exception as e:  # noqa: BLE001
            with lock:
                errors.append(repr(e))

    threads = [threading.Thread(target=worker, args=(k,)) for k in range(clients)] + [threading.Thread(target=streamer)]
    t_start = time.time()
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    elapsed = time.time() - t_start
    setup.close()
    result = {"clients": clients, "seconds": round(elapsed, 2), "errors": len(errors), "first_errors": errors[:3],
              "goal_iterated_fraction": round(goals_iterated[0] / max(1, len(latencies["goal"])), 3)}
    result["goal_decomposition"] = decompose(goal_timings)
    for op, values in latencies.items():
        result[op] = {"requests": len(values), "per_second": round(len(values) / elapsed, 1),
                      "p50_ms": round(1000 * percentile(values, 0.5), 1) if values else None,
                      "p99_ms": round(1000 * percentile(values, 0.99), 1) if values else None}
    return result


def decompose(timings):
    """Where the goal latency went, from the replies' own timing: the mean of each part over the
    slowest 1 % of goals (at least 5) and over the middle ones (p40-p60). 'outside' is the client's
    latency less the server's handler and its queue: the socket, the line read and the reply."""
    if not timings:
        return None
    ordered = sorted(timings, key=lambda t: t[0])
    parts = ["queued_ms", "lock_ms", "scene_ms", "smc_ms", "handler_ms"]

    def mean_of(group):
        out = {"goals": len(group), "latency_ms": round(1000 * sum(t[0] for t in group) / len(group), 1)}
        for part in parts:
            out[part] = round(sum(t[1].get(part, 0) for t in group) / len(group), 1)
        out["outside_ms"] = round(out["latency_ms"] - out["handler_ms"] - out["queued_ms"], 1)
        out["iterated_share"] = round(sum(1 for t in group if t[1].get("smc_ms", 0) > 0) / len(group), 3)
        return out

    slowest = ordered[-max(5, len(ordered) // 100):]
    middle = ordered[int(0.4 * len(ordered)):max(int(0.4 * len(ordered)) + 1, int(0.6 * len(ordered)))]
    return {"slowest_1pct": mean_of(slowest), "median_band": mean_of(middle)}


class Watcher(threading.Thread):
    """What the live page does, without a browser: watch, then a snapshot after each event, at most
    one a second (viewer/live.js)."""

    def __init__(self, url):
        super().__init__(daemon=True)
        self.url = url.replace("http://", "ws://") + "ws"
        self.done = threading.Event()
        self.snapshots = 0
        self.start()

    def run(self):
        import websocket  # Debian's python3-websocket
        ws = websocket.create_connection(self.url, timeout=5)
        while not self.done.is_set():  # the session is configured by the load run: retry until then
            ws.send(json.dumps({"op": "watch"}))
            if json.loads(ws.recv()).get("ok"):
                break
            time.sleep(1)
        last = 0.0
        while not self.done.is_set():
            try:
                message = json.loads(ws.recv())
            except websocket.WebSocketTimeoutException:
                continue
            if "event" not in message:
                continue
            time.sleep(max(0.0, last + 1.0 - time.time()))
            last = time.time()
            ws.send(json.dumps({"op": "snapshot", "max_voxels": 150000, "max_points": 100000, "max_particles": 3000}))
            while "event" in json.loads(ws.recv()):
                pass
            self.snapshots += 1
        ws.close()

    def stop(self):
        self.done.set()
        self.join(10)
        return self.snapshots


def open_page(url):
    """A headless Chromium on the live view: the page runs by itself (watch, then snapshots)."""
    browser = next((b for b in ["/usr/bin/chromium-headless-shell", "/usr/bin/chromium"] if os.path.exists(b)), None)
    if browser is None:
        raise RuntimeError("--live-page needs Chromium (apt-get install chromium-headless-shell)")
    profile = tempfile.mkdtemp(prefix="scenic-load-page-")
    page = subprocess.Popen([browser, "--headless=new", "--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
                             f"--user-data-dir={profile}", url], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    page.profile = profile  # removed with the page (close_page)
    return page


def close_page(page):
    os.killpg(page.pid, signal.SIGKILL)  # the whole group: its GPU and renderer processes outlive a killed parent
    page.wait(30)
    shutil.rmtree(page.profile, ignore_errors=True)


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("scenic")
    parser.add_argument("--clients", default="8,32")
    parser.add_argument("--seconds", type=float, default=12.0)
    parser.add_argument("--out")
    parser.add_argument("--server-args", default="", help="more arguments for scenic serve, e.g. \"--threads 8\"")
    parser.add_argument("--live-page", action="store_true", help="keep the live view open in a headless Chromium")
    parser.add_argument("--watcher", action="store_true", help="a WebSocket client that watches and snapshots as the page does")
    parser.add_argument("--live-page-session", default="default",
                        help="the session the page watches (one that does not exist: the browser's own cost alone)")
    args = parser.parse_args()
    live = ["--http-port", "0"] if args.live_page or args.watcher else []
    server = subprocess.Popen([args.scenic, "serve", "--port", "0", "--max-connections", "128"] + live + args.server_args.split(),
                              stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        line = server.stdout.readline()
        port = int(line.strip().rsplit(":", 1)[1])
        page_url = server.stdout.readline().split(" at ")[1].split()[0] if live else None
        results = []
        for n in [int(x) for x in args.clients.split(",")]:
            page = open_page(f"{page_url}#session={args.live_page_session}") if args.live_page else None
            watcher = Watcher(page_url) if args.watcher else None
            try:
                r = run_load(port, n, args.seconds)
            finally:
                if page:
                    close_page(page)
                snapshots = watcher.stop() if watcher else None
            r["live_page"] = args.live_page
            if watcher:
                r["watcher_snapshots"] = snapshots
            results.append(r)
            print(f"{n} clients: goal p50 {r['goal']['p50_ms']} ms p99 {r['goal']['p99_ms']} ms "
                  f"({r['goal']['per_second']}/s); cost p50 {r['cost']['p50_ms']} ms p99 {r['cost']['p99_ms']} ms "
                  f"({r['cost']['per_second']}/s); observe_points p99 {r['observe_points']['p99_ms']} ms; "
                  f"goals that ran an SMC iteration {r['goal_iterated_fraction']:.0%}; errors {r['errors']}", file=sys.stderr)
            slow = (r["goal_decomposition"] or {}).get("slowest_1pct")
            if slow:
                print(f"  slowest 1 % of goals ({slow['goals']}, mean {slow['latency_ms']} ms): queued {slow['queued_ms']}, "
                      f"locks {slow['lock_ms']}, scene {slow['scene_ms']}, SMC {slow['smc_ms']}, "
                      f"handler {slow['handler_ms']}, outside the handler {slow['outside_ms']} ms; "
                      f"{slow['iterated_share']:.0%} iterated", file=sys.stderr)
        summary = {"benchmark": "server_load", "cpus": os.cpu_count(), "server_args": args.server_args,
                   "live_page": args.live_page, "watcher": args.watcher, "live_page_session": args.live_page_session if args.live_page else None,
                   "results": results}
        text = json.dumps(summary, indent=2)
        print(text)
        if args.out:
            with open(args.out + ".tmp", "w") as f:
                f.write(text + "\n")
            os.replace(args.out + ".tmp", args.out)
    finally:
        server.terminate()
        server.wait(30)


if __name__ == "__main__":
    main()
