#!/usr/bin/python3
"""The WebSocket transport of `scenic serve --http-port`: the JSON-lines protocol at /ws (the same
sessions, authentication, limits and error codes as TCP), `watch` events and `snapshot`. The page
at / is tested in a real browser by viewer/test/browser_test.js.

usage: live_view_test.py SCENIC_BINARY
"""
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time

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


def main():
    process, tcp_port, http_port = start_server("--max-line-bytes", "1000000")
    try:
        test_protocol_over_websocket(tcp_port, http_port)
        test_limits(http_port)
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
