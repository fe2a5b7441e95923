"""A small client for `scenic serve` (docs/protocol.md), standard library only.

    from scenic_client import ScenicClient, pose
    with ScenicClient("127.0.0.1", 7878) as c:
        c.call("configure", agents=[pose([1, 1, 1])])
        goal = c.call("goal", agent=0)

`call` returns the reply's result or raises ScenicError(code, message).
"""
import base64
import json
import socket

__all__ = ["ScenicClient", "ScenicError", "pose", "png_base64"]


class ScenicError(Exception):
    def __init__(self, code, message):
        super().__init__(f"{code}: {message}")
        self.code = code
        self.message = message


def pose(position, quaternion=(1.0, 0.0, 0.0, 0.0)):
    """A pose as the protocol writes it: camera to world, quaternion (w, x, y, z)."""
    return {"position": [float(v) for v in position], "quaternion": [float(v) for v in quaternion]}


def png_base64(path):
    """An image for observe_images, read from a PNG file."""
    with open(path, "rb") as f:
        return {"png_base64": base64.b64encode(f.read()).decode("ascii")}


class ScenicClient:
    def __init__(self, host="127.0.0.1", port=7878, token=None, timeout=60.0):
        self._socket = socket.create_connection((host, port), timeout=timeout)
        self._reader = self._socket.makefile("rb")
        self._next_id = 0
        if token is not None:
            self.call("auth", token=token)

    def close(self):
        try:
            self._reader.close()
        finally:
            self._socket.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def send_line(self, line):
        """Sends raw bytes plus a newline (for tests of malformed input)."""
        if isinstance(line, str):
            line = line.encode("utf-8")
        self._socket.sendall(line + b"\n")

    def read_reply(self):
        line = self._reader.readline()
        if not line:
            raise ConnectionError("the server closed the connection")
        return json.loads(line)

    def request(self, op, **fields):
        """Sends one request and returns the whole reply object."""
        self._next_id += 1
        message = {"id": self._next_id, "op": op}
        message.update(fields)
        self.send_line(json.dumps(message, allow_nan=False))
        reply = self.read_reply()
        if reply.get("id") != self._next_id:
            raise ConnectionError(f"reply id {reply.get('id')!r} does not match request {self._next_id}")
        return reply

    def call(self, op, **fields):
        """Sends one request and returns its result, or raises ScenicError."""
        reply = self.request(op, **fields)
        if not reply.get("ok"):
            error = reply.get("error", {})
            raise ScenicError(error.get("code", "?"), error.get("message", ""))
        return reply["result"]
