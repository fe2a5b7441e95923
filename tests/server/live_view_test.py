#!/usr/bin/python3
"""The live view of `scenic serve --http-port`: the JSON-lines protocol over the WebSocket at /ws
(the same sessions, authentication, limits and error codes as TCP), `watch` events and `snapshot`,
and the viewer's page at / in a real headless Chromium showing the session's map while a
controller observes.

usage: live_view_test.py SCENIC_BINARY
"""
import json
import os
import re
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import urllib.request

import websocket  # Debian's python3-websocket

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "..", "clients", "python"))
from scenic_client import ScenicClient, ScenicError  # noqa: E402

SCENIC = sys.argv[1]
TOKEN = "s3cret"
FAILURES = []


def check(condition, message):
    if not condition:
        FAILURES.append(message)
        print("  FAIL:", message)


def start_server(*args):
    stderr = tempfile.TemporaryFile(mode="w+")
    process = subprocess.Popen([SCENIC, "serve", "--port", "0", "--http-port", "0", "--token", TOKEN, *args],
                               stdout=subprocess.PIPE, stderr=stderr, text=True)
    lines = [process.stdout.readline(), process.stdout.readline()]
    if "live view at" not in lines[1]:
        stderr.seek(0)
        raise RuntimeError("server did not start: " + "".join(lines) + stderr.read())
    tcp_port = int(lines[0].strip().rsplit(":", 1)[1])
    http_port = int(re.search(r":(\d+)/", lines[1]).group(1))
    return process, tcp_port, http_port


def room_points(offset=0.0, step=0.1):
    """The walls of a 4 x 3 m room, every `step` m (shifted inwards by `offset`)."""
    points = []
    heights = [0.05 + step * i for i in range(int(2.4 / step))]
    for b in heights:
        for a in [0.05 + step * i for i in range(int(3.9 / step))]:
            points += [[a, 0.02 + offset, b], [a, 2.98 - offset, b]]
        for a in [0.05 + step * i for i in range(int(2.9 / step))]:
            points += [[0.02 + offset, a, b], [3.98 - offset, a, b]]
    return points


def observe(points):
    return {"op": "observe_points", "points": points, "covariances": [[1e-4, 0, 0, 1e-4, 0, 1e-4]] * len(points),
            "origin": [2.0, 1.5, 1.2]}


class Ws:
    """A WebSocket connection: requests with ids, replies matched to them, events kept aside."""

    def __init__(self, port):
        self.ws = websocket.create_connection(f"ws://127.0.0.1:{port}/ws", timeout=30)
        self.next_id = 1
        self.events = []

    def request(self, **fields):
        fields.setdefault("id", self.next_id)
        self.next_id += 1
        self.ws.send(json.dumps(fields))
        while True:
            message = json.loads(self.ws.recv())
            if "event" in message:
                self.events.append(message)
            elif message.get("id") == fields["id"] or message.get("id") is None:
                return message

    def wait_event(self, name, seconds=5):
        deadline = time.time() + seconds
        while time.time() < deadline:
            for e in self.events:
                if e["event"] == name:
                    self.events.remove(e)
                    return e
            self.ws.settimeout(max(0.05, deadline - time.time()))
            try:
                self.events.append(json.loads(self.ws.recv()))
            except websocket.WebSocketTimeoutException:
                break
        return None


def test_protocol_over_websocket(tcp_port, http_port):
    print("websocket transport: the same protocol as TCP")
    ws = Ws(http_port)
    check(ws.request(op="health")["error"]["code"] == "unauthorized", "an unauthenticated WebSocket request was answered")
    check(ws.request(op="auth", token="wrong")["error"]["code"] == "unauthorized", "a wrong token was accepted")
    check(ws.request(op="auth", token=TOKEN)["ok"], "the right token was refused")
    ws.ws.send("{not json")
    check(json.loads(ws.ws.recv())["error"]["code"] == "parse_error", "malformed JSON over WebSocket: no parse_error")
    check(ws.request(op="fly")["error"]["code"] == "unknown_op", "an unknown op over WebSocket: no unknown_op")
    agents = [{"position": [1.4, 1.5, 1.2], "quaternion": [1, 0, 0, 0]},
              {"position": [2.6, 1.5, 1.2], "quaternion": [0, 0, 0, 1]}]
    check(ws.request(op="configure", agents=agents, particles=300)["ok"], "configure over WebSocket failed")
    watching = ws.request(op="watch")
    check(watching.get("ok") and watching["result"]["version"] == 1, f"watch: {watching}")
    # A controller on TCP observes; the watcher on WebSocket is told, the same session on both.
    controller = ScenicClient("127.0.0.1", tcp_port, token=TOKEN)
    try:
        controller.call("watch")
        check(False, "watch over TCP was accepted")
    except ScenicError as e:
        check(e.code == "unsupported", f"watch over TCP: {e.code}")
    version = controller.call("observe_points", **{k: v for k, v in observe(room_points()).items() if k != "op"})["map_version"]
    event = ws.wait_event("map_changed")
    check(event is not None and event["version"] == version, f"no map_changed event for version {version}: {event}")
    controller.call("goal", agent=0)
    check(ws.wait_event("agents_changed") is not None, "no agents_changed event after a goal")
    stats = controller.call("map_stats")
    snap = ws.request(op="snapshot")
    check(snap["ok"], f"snapshot failed: {snap}")
    s = snap["result"]
    check(s["version"] == stats["version"], "the snapshot's version is not the map's")
    check(s["totals"]["occupied"] == stats["occupied"] and len(s["occupied"]) == 3 * stats["occupied"],
          "the snapshot's occupied voxels are not the map's")
    check(s["goals"][0] is not None and s["goals"][1] is None, "the snapshot's goals are not the session's")
    small = ws.request(op="snapshot", max_voxels=200)["result"]
    check(small["level"] >= 1 and len(small["occupied"]) + len(small["frontier"]) <= 3 * 200,
          "a snapshot past its voxel limit was not coarsened within it")
    check(ws.request(op="snapshot", max_voxels=0)["error"]["code"] == "invalid_field", "max_voxels 0 was accepted")
    # Rate limit: a burst of observations gives at most one map_changed per poll interval.
    ws.events.clear()
    for i in range(10):
        controller.call("observe_points", **{k: v for k, v in observe(room_points(0.01 * (i + 1), 0.3)).items() if k != "op"})
    time.sleep(0.6)
    ws.wait_event("none", 0.3)
    changed = [e for e in ws.events if e["event"] == "map_changed"]
    check(1 <= len(changed) <= 5, f"{len(changed)} map_changed events for a burst of 10 observations in ~1 s")
    check(changed and changed[-1]["version"] == version + 10, "the last event does not carry the last version")
    controller.close()
    ws.ws.close()


def test_limits(http_port):
    print("websocket limits: an oversized message is refused and the connection closed")
    ws = Ws(http_port)
    ws.request(op="auth", token=TOKEN)
    ws.ws.send(json.dumps({"op": "health", "pad": "x" * 1200000}))
    try:
        reply = json.loads(ws.ws.recv())
        check(reply["error"]["code"] == "line_too_long", f"oversized message: {reply}")
    except (websocket.WebSocketConnectionClosedException, ConnectionError):
        check(False, "oversized message: closed without the error reply")
    try:
        ws.ws.recv()
        closed = False
    except (websocket.WebSocketConnectionClosedException, ConnectionError, websocket.WebSocketTimeoutException):
        closed = True
    check(closed, "the connection stayed open after an oversized message")


class Browser:
    """A real headless Chromium on `url`, read through its DevTools protocol (a WebSocket)."""

    def __init__(self, url):
        self.profile = tempfile.mkdtemp(prefix="scenic-chromium-")
        self.process = subprocess.Popen(
            [shutil.which("chromium") or "chromium", "--headless=new", "--no-sandbox", "--no-first-run",
             "--use-angle=swiftshader", "--enable-unsafe-swiftshader", f"--user-data-dir={self.profile}",
             "--remote-debugging-port=0", "--remote-allow-origins=*", url],
            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
        port = None
        deadline = time.time() + 60
        while port is None and time.time() < deadline:
            line = self.process.stderr.readline()
            if not line:
                break
            m = re.search(r"DevTools listening on ws://127\.0\.0\.1:(\d+)/", line)
            port = int(m.group(1)) if m else None
        if port is None:
            raise RuntimeError("Chromium did not start its DevTools endpoint")
        threading.Thread(target=lambda: [None for _ in self.process.stderr], daemon=True).start()  # drain
        target = None
        while target is None and time.time() < deadline:
            with urllib.request.urlopen(f"http://127.0.0.1:{port}/json/list", timeout=10) as r:
                pages = [t for t in json.load(r) if t.get("type") == "page"]
            target = pages[0]["webSocketDebuggerUrl"] if pages else None
            time.sleep(0.1)
        self.ws = websocket.create_connection(target, timeout=30, suppress_origin=True)
        self.next_id = 0

    def evaluate(self, expression):
        self.next_id += 1
        self.ws.send(json.dumps({"id": self.next_id, "method": "Runtime.evaluate",
                                 "params": {"expression": expression, "returnByValue": True}}))
        while True:
            reply = json.loads(self.ws.recv())
            if reply.get("id") == self.next_id:
                return reply.get("result", {}).get("result", {}).get("value")

    def status(self):
        """The page's status line: its data attributes and its text."""
        return self.evaluate("(() => { const s = document.getElementById('status');"
                             " return s ? {data: {...s.dataset}, text: s.textContent} : null; })()") or {"data": {}, "text": ""}

    def wait_status(self, predicate, seconds=60):
        deadline = time.time() + seconds
        status = self.status()
        while not predicate(status) and time.time() < deadline:
            time.sleep(0.2)
            status = self.status()
        return status

    def close(self):
        try:
            self.ws.close()
        finally:
            self.process.kill()
            self.process.wait(30)
            shutil.rmtree(self.profile, ignore_errors=True)


def test_page(tcp_port, http_port):
    print("the live page in headless Chromium: the session's map while a controller observes")
    controller = ScenicClient("127.0.0.1", tcp_port, token=TOKEN)
    browser = Browser(f"http://127.0.0.1:{http_port}/#token={TOKEN}")
    try:
        first = browser.wait_status(lambda s: s["data"].get("state") == "ready")
        check(first["data"].get("state") == "ready", f"the live page is not ready: {first}")
        stats = controller.call("map_stats")
        check(int(first["data"].get("version", 0)) == stats["version"], f"the page shows {first}, the map is at {stats['version']}")
        check(int(first["data"].get("occupied", 0)) == stats["occupied"], f"the page shows {first}, the map has {stats['occupied']}")
        # The controller goes on observing: the page follows, without being reloaded.
        for i in range(5):
            version = controller.call("observe_points", **{k: v for k, v in observe(room_points(0.1 + 0.05 * i, 0.2)).items()
                                                           if k != "op"})["map_version"]
            time.sleep(0.1)
        later = browser.wait_status(lambda s: s["data"].get("version") == str(version), 30)
        check(later["data"].get("version") == str(version), f"the page did not follow to version {version}: {later}")
        check(int(later["data"].get("occupied", 0)) == controller.call("map_stats")["occupied"],
              f"the page's occupied count is not the map's: {later}")
        drawn = browser.evaluate("window.scenicView.layers.get('occupied').object.count")
        check(drawn == int(later["data"]["occupied"]), f"the page drew {drawn} occupied boxes, not {later['data']['occupied']}")
        # The example controller (a new session under the same name, rendered pairs, goals, joint
        # plans): the page follows it to its last version, with both agents' goals and paths.
        example = subprocess.run([sys.executable, os.path.join(HERE, "..", "..", "clients", "python", "example_two_agents.py"),
                                  "--port", str(tcp_port), "--token", TOKEN, "--scenic", SCENIC, "--iterations", "3"],
                                 capture_output=True, text=True, timeout=240)
        check(example.returncode == 0, f"the example client failed: {example.stderr[-500:]}")
        final = controller.call("map_stats")["version"]
        shown = browser.wait_status(lambda s: s["data"].get("version") == str(final), 30)
        check(shown["data"].get("version") == str(final), f"the page did not follow the example to version {final}: {shown}")
        goals = browser.evaluate("window.scenicView.layers.get('goals').object.children.length")
        check(goals == 2, f"the page shows {goals} goals, not both agents'")
        path_vertices = browser.evaluate("window.scenicView.layers.get('paths').object.geometry.attributes.position.count")
        check(path_vertices and path_vertices >= 2, f"the page shows no planned path ({path_vertices} vertices)")
    finally:
        browser.close()
    wrong = Browser(f"http://127.0.0.1:{http_port}/#token=nope")
    try:
        status = wrong.wait_status(lambda s: s["data"].get("state") == "error", 30)
        check(status["data"].get("state") == "error" and "unauthorized" in status["text"], f"a wrong token on the page: {status}")
    finally:
        wrong.close()
    controller.close()


def main():
    process, tcp_port, http_port = start_server("--max-line-bytes", "1000000")
    try:
        test_protocol_over_websocket(tcp_port, http_port)
        test_limits(http_port)
        test_page(tcp_port, http_port)
    finally:
        process.send_signal(signal.SIGTERM)
        code = process.wait(60)
        check(code == 0, f"the server exited {code} on SIGTERM")
    if FAILURES:
        print(f"{len(FAILURES)} failed")
        sys.exit(1)
    print("all live view tests passed")


if __name__ == "__main__":
    main()
