#!/usr/bin/python3
"""Integration tests of `scenic serve`: the real server process on a free loopback port, driven by
the Python client (clients/python) from this separate process.

usage: server_test.py SCENIC_BINARY [--only NAME]
"""
import json
import os
import random
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "clients", "python"))
from scenic_client import ScenicClient, ScenicError, pose  # noqa: E402

SCENIC = sys.argv[1]
# Under ThreadSanitizer (SCENIC_TSAN=1) TBB runs inside the calling thread: its scheduler is not
# instrumented and would report its own work stealing; the server's threads are what is tested.
EXTRA = ["--compute-threads", "1"] if os.environ.get("SCENIC_TSAN") or os.environ.get("SCENIC_ONE_THREAD") else []
SLOW = 10 if os.environ.get("SCENIC_TSAN") else 1  # time budgets scale with the sanitizer's slowdown
FAILURES = []


class Server:
    def __init__(self, *args):
        self.root = tempfile.mkdtemp(prefix="scenic-serve-")
        # stderr to a file: a pipe nobody reads fills up (sanitizer reports) and blocks the server.
        self.stderr_file = tempfile.TemporaryFile(mode="w+")
        self.process = subprocess.Popen([SCENIC, "serve", "--port", "0", "--data-root", self.root, *EXTRA, *args],
                                        stdout=subprocess.PIPE, stderr=self.stderr_file, text=True)
        line = self.process.stdout.readline()
        if "listening on" not in line:
            self.stderr_file.seek(0)
            raise RuntimeError("server did not start: " + line + self.stderr_file.read())
        self.port = int(line.strip().rsplit(":", 1)[1])

    def client(self, **kw):
        return ScenicClient("127.0.0.1", self.port, **kw)

    def stop(self, sig=signal.SIGTERM, timeout=120):
        self.process.send_signal(sig)
        code = self.process.wait(timeout)
        self.stderr_file.seek(0)
        self.stderr = self.stderr_file.read()
        return code


def check(condition, message):
    if not condition:
        FAILURES.append(message)
        print("  FAIL:", message)


def expect_error(client, code, op, **fields):
    reply = client.request(op, **fields)
    check(reply.get("ok") is False and reply.get("error", {}).get("code") == code,
          f"{op} {list(fields)} should fail with {code}, got {reply}")
    return reply


def wall_points(x=5.0, n=40, seed=0):
    """A textured wall of points at x with small isotropic covariances."""
    rng = random.Random(seed)
    points = [[x + rng.uniform(-0.01, 0.01), 1 + 0.05 * i, 0.2 + 0.05 * j] for i in range(n) for j in range(30)]
    return points, [[1e-4, 0, 0, 1e-4, 0, 1e-4]] * len(points)


def configure(c, **extra):
    fields = dict(agents=[pose([3, 2.5, 1.2]), pose([3.3, 2.5, 1.2])], particles=300, seed=3)
    fields.update(extra)
    return c.call("configure", **fields)


def test_every_op(server):
    c = server.client()
    h = c.call("health")
    check(h["version"] and h["uptime"] >= 0 and h["sessions"] == 0, f"health {h}")
    expect_error(c, "not_configured", "goal", agent=0)
    r = configure(c)
    check(r["agents"] == 2 and r["session"] == "default", f"configure {r}")
    check(r["lambda_unit"] == 1 and r["min_covisible_share"] == 0.3 and r["never_sit"] is True
          and r["look_through"] == 0 and r["nearest_tie"] is False and r["camera_height"] == 1.0, f"configure's defaults {r}")
    # One name per option: every mission option configure returns is the experiment's option of the
    # same name with dashes (both surfaces read mission/mission_option_table.h), and its default
    # there is the default here (the session's spaces aside, a controller names one for both; and
    # what configure() above sets).
    usage = subprocess.run([SCENIC, "experiment", "--help"], capture_output=True, text=True, timeout=30).stdout
    options = {}
    for line in usage.splitlines():
        words = line.split()
        if words and words[0].startswith("--") and line.rstrip().endswith(")"):
            options[words[0][2:]] = line.rstrip().rsplit("(", 1)[1][:-1]
    for key, value in r.items():
        if key in ("session", "agents", "state_space", "goal_space", "plan_space", "particles", "seed"):
            continue
        dashed = key.replace("_", "-")
        check(dashed in options, f"configure's {key} is not the experiment's --{dashed}")
        shown = {True: "on", False: "off"}.get(value, value) if isinstance(value, bool) else value
        if isinstance(shown, (int, float)) and not isinstance(shown, bool):
            check(float(options[dashed]) == float(shown), f"--{dashed} defaults to {options[dashed]}, configure's {key} to {value}")
        else:
            check(options[dashed] == str(shown), f"--{dashed} defaults to {options[dashed]}, configure's {key} to {value}")
    points, covs = wall_points()
    o = c.call("observe_points", points=points, covariances=covs, origin=[3, 2.5, 1.2])
    check(o["points_accepted"] == len(points) and o["voxels_changed"] > 1000, f"observe_points {o}")
    g = c.call("goal", agent=0)
    check(0 <= g["cost"] <= 1 and g["iterated"] and g["particles"]["count"] == 300, f"goal {g}")
    g2 = c.call("goal", agent=0)
    check(not g2["iterated"] and g2["pose"] == g["pose"], "goal without a map change returns the same goal")
    # The reply's timing: every part present and non-negative, an iteration's SMC time inside the
    # handler's, none when it did not iterate.
    t, t2 = g["timing"], g2["timing"]
    check(all(t[k] >= 0 and t2[k] >= 0 for k in ("queued_ms", "lock_ms", "scene_ms", "smc_ms", "handler_ms"))
          and 0 < t["smc_ms"] <= t["handler_ms"] and t2["smc_ms"] == 0, f"goal timing {t}, {t2}")
    c.call("goal", agent=1)
    for planner in ("scenic", "rrtstar", "prm"):
        p = c.call("path", agent=0, planner=planner, time_budget=2 * SLOW)
        check(p["status"] in ("reached_goal", "partial") and len(p["path"]) >= 2, f"path {planner}: {p['status']}")
    p = c.call("path", agent=0, mode="collaborative")
    check(p["mode"] == "collaborative" and len(p["path"]) >= 1, f"collaborative path {p['status']}")
    given = c.call("path", agent=1, goal=pose([3.3, 3.2, 1.2]), planner="rrtstar")
    end = given["path"][-1]["position"]
    check(abs(end[1] - 3.2) < 0.35, f"path to a given goal ends near it: {end}")
    j = c.call("plan_joint")
    check(j["mode"] in ("sfm", "collaborative") and len(j["next_poses"]) == 2, f"plan_joint {j}")
    costs = c.call("cost", poses=[pose([3, 2.5, 1.2])] * 100)["costs"]
    check(len(costs) == 100 and all(0 <= x <= 1 for x in costs) and len(set(costs)) == 1, "cost of 100 equal poses")
    looking_at_wall = c.call("cost", poses=[pose([3, 2.5, 1.2], [0.5, -0.5, 0.5, -0.5])])["costs"][0]
    check(0 <= looking_at_wall <= 1, "cost in [0, 1]")
    s = c.call("map_stats")
    check(s["occupied"] > 0 and s["points"] == len(points) and s["version"] >= 2, f"map_stats {s}")
    saved = c.call("save_map", file="a.scmap")
    check(saved["bytes"] > 0 and os.path.isfile(os.path.join(server.root, "a.scmap")), "save_map writes the file")
    c.call("observe_points", points=[[5.5, 4.0, 2.0]], covariances=[[1e-4, 0, 0, 1e-4, 0, 1e-4]], origin=[3, 2.5, 1.2])
    loaded = c.call("load_map", file="a.scmap")
    check(loaded["points"] == len(points), f"load_map restores the saved map {loaded}")
    # observe_images: a rendered pair as base64 PNG, and as paths inside the data root.
    camera = {"fx": 277.1, "fy": 277.1, "cx": 159.5, "cy": 119.5, "width": 320, "height": 240, "near": 0.1, "far": 8}
    configure(c, session="images", camera=camera)
    views = []
    for k, y in enumerate((2.4, 2.7)):
        cam_path = os.path.join(server.root, "camera.json")
        pose_path = os.path.join(server.root, f"pose{k}.json")
        json.dump(camera, open(cam_path, "w"))
        view = pose([3, y, 1.3], [0.5, -0.5, 0.5, -0.5])  # looking along +x
        json.dump(view, open(pose_path, "w"))
        # (The renderer is not under test here: under TSan its TBB/Embree internals are not reported.)
        subprocess.run([SCENIC, "render", "--camera", cam_path, "--pose", pose_path, "--out",
                        os.path.join(server.root, f"view{k}.png")], check=True, capture_output=True,
                       env=dict(os.environ, TSAN_OPTIONS="report_bugs=0"))
        views.append(view)
    import base64
    b64 = [base64.b64encode(open(os.path.join(server.root, f"view{k}.png"), "rb").read()).decode() for k in (0, 1)]
    o = c.call("observe_images", session="images", agents=[0, 1],
               left={"pose": views[0], "image": {"png_base64": b64[0]}},
               right={"pose": views[1], "image": {"png_base64": b64[1]}})
    check(o["reconstruction"]["kept"] > 1000 and o["points_accepted"] > 1000, f"observe_images base64 {o}")
    check(o["reconstruction"]["matcher"] in ("dis", "both", "sweep") and o["reconstruction"]["matcher_reason"], f"observe_images names its matcher {o}")
    o = c.call("observe_images", session="images",
               left={"pose": views[0], "image": {"path": "view0.png"}}, right={"pose": views[1], "image": {"path": "view1.png"}})
    check(o["points_in"] > 1000, f"observe_images by path {o}")
    expect_error(c, "invalid_image", "observe_images", session="images",
                 left={"pose": views[0], "image": {"png_base64": "bm90IGFuIGltYWdl"}}, right={"pose": views[1], "image": {"path": "view1.png"}})
    c.close()


def test_error_codes(server):
    c = server.client()
    configure(c)
    before = c.call("map_stats")
    raw = [
        ("garbage", "parse_error"), ("[1, 2]", "invalid_request"), ('{"id": 5}', "missing_field"),
        ('{"op": 7}', "invalid_field"), ('{"op": "fly"}', "unknown_op"),
        ('{"op": "goal", "agent": "zero"}', "invalid_field"), ('{"op": "goal", "agent": 9}', "invalid_field"),
        ('{"op": "cost"}', "missing_field"), ('{"op": "cost", "poses": 3}', "invalid_field"),
        ('{"op": "cost", "poses": [{"position": [0, 0, 1e999], "quaternion": [1, 0, 0, 0]}]}', "parse_error"),
        ('{"op": "cost", "poses": [{"position": [0, 0, NaN], "quaternion": [1, 0, 0, 0]}]}', "parse_error"),
        ('{"op": "cost", "poses": [{"position": [0, 0, 0], "quaternion": [1, 0, 0, 0.01]}]}', "invalid_pose"),
        ('{"op": "observe_points", "points": [[0, 0, 0]], "covariances": [[1, 0, 0, 1, 0, -1]]}', "invalid_field"),
        ('{"op": "observe_points", "points": [[0, 0, 0], [1, 1, 1]], "covariances": [[1, 0, 0, 1, 0, 1]]}', "invalid_field"),
        ('{"op": "path", "planner": "astar"}', "invalid_field"), ('{"op": "path", "mode": "both"}', "invalid_field"),
        ('{"op": "configure", "agents": []}', "invalid_field"), ('{"op": "configure"}', "missing_field"),
        ('{"op": "configure", "agents": [{"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}], "gamma": 3}', "invalid_field"),
        ('{"op": "configure", "agents": [{"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}], "lambda_unit": -1}', "invalid_field"),
        ('{"op": "configure", "agents": [{"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}], "min_covisible_share": 2}', "invalid_field"),
        ('{"op": "configure", "agents": [{"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}], "never_sit": 1}', "invalid_field"),
        ('{"op": "configure", "agents": [{"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}], "look_through": -1}', "invalid_field"),
        ('{"op": "configure", "agents": [{"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}], "nearest_tie": "yes"}', "invalid_field"),
        ('{"op": "configure", "agents": [{"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}], "se2_height": 1.2}', "invalid_field"),
        ('{"op": "configure", "agents": [{"position": [0, 0, 0], "quaternion": [1, 0, 0, 0]}], "baseline_budget_rounds": 0}', "invalid_field"),
        ('{"op": "map_stats", "session": "nobody"}', "not_configured"),
        ('{"op": "cost", "poses": [], "time_budget": -1}', "invalid_field"),
        ('{"op": "load_map", "file": "missing.scmap"}', "not_found"),
    ]
    for line, code in raw:
        c.send_line(line)
        reply = c.read_reply()
        check(reply.get("ok") is False and reply["error"]["code"] == code, f"{line} -> {code}, got {reply}")
        check(isinstance(reply["error"].get("message"), str) and reply["error"]["message"], f"{line}: message")
    # id echoed; a path without a goal is a precondition failure.
    c.send_line('{"id": {"k": [1]}, "op": "fly"}')
    check(c.read_reply()["id"] == {"k": [1]}, "id echoed in an error reply")
    expect_error(c, "precondition_failed", "path", agent=0)
    with open(os.path.join(server.root, "broken.scmap"), "wb") as f:
        f.write(b"SCENICMP" + os.urandom(100))
    expect_error(c, "invalid_file", "load_map", file="broken.scmap")
    # timeout: a budget that has run out before the request starts; io_error: saving over a
    # directory.
    expect_error(c, "timeout", "cost", poses=[pose([3, 2.5, 1.2])], time_budget=1e-9)
    os.mkdir(os.path.join(server.root, "a_directory"))
    expect_error(c, "io_error", "save_map", file="a_directory")
    check(c.call("map_stats") == before, "rejected requests changed nothing")
    c.close()


def test_limits():
    server = Server("--max-line-bytes", "4096", "--idle-timeout", "1", "--max-connections", "3", "--max-poses", "10")
    try:
        c = server.client()
        c.send_line("{" + " " * 10000 + "}")
        reply = c.read_reply()
        check(reply["error"]["code"] == "line_too_long", f"oversized line: {reply}")
        try:
            c.read_reply()
            check(False, "connection stays open after an oversized line")
        except (ConnectionError, OSError):
            pass
        # Half a line, then silence: the server closes the connection after the idle timeout.
        s = socket.create_connection(("127.0.0.1", server.port), timeout=5)
        s.sendall(b'{"op": "hea')
        s.settimeout(5)
        t0 = time.time()
        check(s.recv(100) == b"" and time.time() - t0 < 4, "stalled half line closed by the idle timeout")
        s.close()
        # Disconnect mid-request.
        s = socket.create_connection(("127.0.0.1", server.port))
        s.sendall(b'{"op": "health"}\n{"op": "health"}\n')
        s.close()
        # too_large: more poses than --max-poses.
        c3 = server.client()
        configure(c3, particles=10)
        expect_error(c3, "too_large", "cost", poses=[pose([3, 2.5, 1.2])] * 11)
        check(len(c3.call("cost", poses=[pose([3, 2.5, 1.2])] * 10)["costs"]) == 10, "10 poses allowed")
        # resource_exhausted: a 65th session (this server's own).
        for k in range(64 - c3.call("health")["sessions"]):
            configure(c3, session=f"extra{k}", particles=10)
        expect_error(c3, "resource_exhausted", "configure", session="one-too-many",
                     agents=[pose([3, 2.5, 1.2])], particles=10)
        c3.close()
        # Connection limit: the 4th connection gets "busy".
        held = [server.client() for _ in range(3)]
        extra = server.client()
        check(extra.read_reply()["error"]["code"] == "busy", "connection over the limit refused with busy")
        for h in held:
            h.close()
        time.sleep(0.2)
        check(server.client().call("health")["version"], "health after the limit tests")
    finally:
        check(server.stop() == 0, "server exits 0")


def test_concurrent(server):
    c = server.client()
    configure(c, session="busy")
    points, covs = wall_points()
    c.call("observe_points", session="busy", points=points, covariances=covs, origin=[3, 2.5, 1.2])
    c.call("goal", session="busy", agent=0)
    c.call("goal", session="busy", agent=1)
    errors = []
    versions = []

    def querier(k):
        try:
            with server.client() as q:
                for i in range(12):
                    op = ("cost", "goal", "map_stats", "path")[(i + k) % 4]
                    if op == "cost":
                        costs = q.call("cost", session="busy", poses=[pose([3, 2.5, 1.2])] * 50)["costs"]
                        if len(set(costs)) != 1:
                            errors.append("costs of equal poses differ inside one reply: a half-applied map")
                    elif op == "goal":
                        q.call("goal", session="busy", agent=k % 2)
                    elif op == "map_stats":
                        s = q.call("map_stats", session="busy")
                        versions.append(s["version"])
                    else:
                        q.call("path", session="busy", agent=k % 2, planner=("scenic", "rrtstar")[k % 2], time_budget=1)
        except Exception as e:  # noqa: BLE001
            errors.append(f"querier {k}: {e!r}")

    def observer():
        try:
            with server.client() as o:
                for i in range(10):
                    p, cv = wall_points(x=5.2 + 0.02 * i, n=10, seed=i)
                    o.call("observe_points", session="busy", points=p, covariances=cv, origin=[3, 2.5, 1.2])
        except Exception as e:  # noqa: BLE001
            errors.append(f"observer: {e!r}")

    threads = [threading.Thread(target=querier, args=(k,)) for k in range(7)] + [threading.Thread(target=observer)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(120)
    check(not errors, f"concurrent clients: {errors[:3]}")
    final = c.call("map_stats", session="busy")
    check(final["version"] == 2 + 10, f"every observation applied once: version {final['version']}")
    check(all(v <= final["version"] for v in versions), "versions seen never exceed the final one")
    c.close()


def test_fuzz(server, lines=10000):
    c = server.client()
    configure(c, session="fuzz")
    points, covs = wall_points()
    c.call("observe_points", session="fuzz", points=points, covariances=covs, origin=[3, 2.5, 1.2])
    before = c.call("map_stats", session="fuzz")
    rng = random.Random(11)
    ops = ["health", "configure", "observe_points", "observe_images", "goal", "path", "plan_joint", "cost",
           "map_stats", "save_map", "load_map", "auth", "", "x" * 20]
    values = [None, True, 0, -1, 1e308, -1e308, 3.5, "", "a", [], {}, [1, 2, 3], [[0, 0]], {"position": [0, 0]},
              {"position": [0, 0, 0], "quaternion": [0, 0, 0, 0]}, "../../etc/passwd", "/etc/passwd", [[1e9, 0, 0]]]
    sock = socket.create_connection(("127.0.0.1", server.port))
    reader = sock.makefile("rb")
    sent = 0
    for i in range(lines):
        kind = rng.random()
        if kind < 0.3:  # random bytes (no newline inside)
            line = bytes(rng.randrange(1, 256) for _ in range(rng.randrange(1, 80))).replace(b"\n", b" ")
        elif kind < 0.5:  # truncated JSON
            text = json.dumps({"op": rng.choice(ops), "agent": rng.choice(values)})
            line = text[: rng.randrange(1, len(text))].encode()
        else:  # well-formed JSON with random fields, never a mutating op on this session
            op = rng.choice(ops)
            if op in ("configure", "observe_points", "observe_images", "load_map"):
                # Mutating ops go to a scratch session: a random line may well be a valid request.
                fields = {"session": "fuzz-scratch", "points": rng.choice(values), "covariances": rng.choice(values),
                          "agents": rng.choice(values), "file": rng.choice(values), "left": rng.choice(values)}
            else:
                fields = {"session": rng.choice(["fuzz", "nobody", 5]), "agent": rng.choice(values),
                          "poses": rng.choice(values), "goal": rng.choice(values), "planner": rng.choice(values),
                          "time_budget": 0.05, "file": rng.choice(values)}
            for key in list(fields):
                if rng.random() < 0.5:
                    del fields[key]
            fields["op"] = op
            line = json.dumps(fields).encode()
        if line.strip() == b"":
            continue
        sock.sendall(line + b"\n")
        sent += 1
        reply = reader.readline()
        if not reply:
            check(False, f"server closed the connection at fuzz line {i}: {line[:80]!r}")
            break
        try:
            json.loads(reply)
        except ValueError:
            check(False, f"reply is not JSON: {reply[:80]!r}")
    sock.close()
    check(sent >= lines * 0.99, f"fuzz sent {sent} lines")
    check(c.call("health")["version"], "health answers after the fuzz run")
    after = c.call("map_stats", session="fuzz")
    check(after == before, f"the fuzz run changed the map: {before} -> {after}")
    c.close()


def test_auth_and_paths():
    server = Server("--token", "s3cret")
    try:
        c = server.client()
        expect_error(c, "unauthorized", "health")
        expect_error(c, "unauthorized", "auth", token="wrong")
        expect_error(c, "unauthorized", "health")
        check(c.call("auth", token="s3cret")["authenticated"], "auth with the token")
        check(c.call("health")["version"], "health after auth")
        configure(c)
        outside = tempfile.mkdtemp(prefix="scenic-outside-")
        os.symlink(outside, os.path.join(server.root, "escape"))
        for name, code in (("../x.scmap", "forbidden_path"), ("/tmp/x.scmap", "forbidden_path"),
                           ("escape/x.scmap", "forbidden_path"), ("sub/../../x.scmap", "forbidden_path")):
            expect_error(c, code, "save_map", file=name)
        check(not os.listdir(outside), "nothing written outside the data root")
        expect_error(c, "forbidden_path", "load_map", file="escape/x.scmap")
        c.close()
    finally:
        check(server.stop() == 0, "server with a token exits 0")


def test_shutdown_autosave():
    root = tempfile.mkdtemp(prefix="scenic-autosave-")
    target = os.path.join(root, "auto.scmap")
    server = Server("--autosave", target)
    c = server.client()
    configure(c)
    points, covs = wall_points()
    c.call("observe_points", points=points, covariances=covs, origin=[3, 2.5, 1.2])
    c.call("goal", agent=0)
    # A request in flight when the signal arrives is finished and answered.
    c.send_line(json.dumps({"id": 99, "op": "path", "agent": 0, "time_budget": 1.5}))
    time.sleep(0.1)
    server.process.send_signal(signal.SIGINT)
    reply = c.read_reply()
    check(reply.get("id") == 99 and reply.get("ok"), f"in-flight request answered during shutdown: {reply}")
    code = server.process.wait(30)
    check(code == 0, f"SIGINT exit status {code}")
    check(os.path.getsize(target) > 1000, "autosave wrote the map")
    # The autosaved map loads into a new server.
    again = Server()
    c2 = again.client()
    configure(c2)
    os.replace(target, os.path.join(again.root, "auto.scmap"))
    check(c2.call("load_map", file="auto.scmap")["points"] == len(points), "autosaved map loads")
    c2.close()
    check(again.stop(signal.SIGTERM) == 0, "SIGTERM exit status 0")


def test_bad_options():
    # Options are checked before the server binds: a clear message and a non-zero exit.
    for args, message in ((["--port", "1e20"], "--port: '1e20' is not an integer"),
                          (["--threads", "2x"], "--threads: '2x' is not a number"),
                          (["--max-poses", "-3"], "--max-poses: '-3' is not a non-negative whole number"),
                          (["--port"], "--port needs a value"),
                          (["--colour", "red"], "unknown option --colour")):
        done = subprocess.run([SCENIC, "serve", *args], capture_output=True, text=True, timeout=30)
        check(done.returncode != 0 and message in done.stderr, f"serve {args}: rc {done.returncode}, stderr {done.stderr!r}")


def main():
    only = sys.argv[3] if len(sys.argv) > 3 and sys.argv[2] == "--only" else None
    tests = {"every_op": test_every_op, "errors": test_error_codes, "concurrent": test_concurrent, "fuzz": test_fuzz}
    server = Server()
    try:
        for name, test in tests.items():
            if only and name != only:
                continue
            t0 = time.time()
            test(server)
            print(f"{name}: {time.time() - t0:.1f} s")
    finally:
        check(server.stop() == 0, "server exits 0 on SIGTERM")
        check("ThreadSanitizer" not in server.stderr, "ThreadSanitizer report: " + server.stderr[-3000:])
    for name, test in {"options": test_bad_options, "limits": test_limits, "auth": test_auth_and_paths, "shutdown": test_shutdown_autosave}.items():
        if only and name != only:
            continue
        t0 = time.time()
        test()
        print(f"{name}: {time.time() - t0:.1f} s")
    if FAILURES:
        print(f"{len(FAILURES)} failures")
        sys.exit(1)
    print("PASS")


if __name__ == "__main__":
    main()
