#!/usr/bin/python3
"""`scenic view` end to end on a quick experiment's results: the viewer files the experiment writes,
what the server serves and refuses, and pictures drawn by a real headless Chromium
(`--screenshot`): their size, that they show something, that the state after pair k grows with k,
and the errors of bad requests.

usage: view_test.py SCENIC_BINARY
"""
import http.client
import json
import math
import os
import re
import signal
import subprocess
import sys
import tempfile

import numpy as np
from matplotlib import image as mpimg

SCENIC = sys.argv[1]
FAILURES = []
BACKGROUND = np.array([0x15, 0x17, 0x1A]) / 255.0  # the page's background (viewer/scene.js)


def check(condition, message):
    if not condition:
        FAILURES.append(message)
        print("  FAIL:", message)


def read_ply_vertices(path):
    """A scenic PLY's vertex properties (binary little-endian floats and uchars) as numpy arrays."""
    with open(path, "rb") as f:
        header = []
        while True:
            line = f.readline().decode("ascii").strip()
            header.append(line)
            if line == "end_header":
                break
        count = int(next(h for h in header if h.startswith("element vertex")).split()[2])
        vertex_props = []
        for h in header:
            if h.startswith("element") and not h.startswith("element vertex"):
                break
            if h.startswith("property"):
                vertex_props.append(h.split()[1:])
        dtype = np.dtype([(name, "<f4" if kind == "float" else "u1") for kind, name in vertex_props])
        return np.frombuffer(f.read(count * dtype.itemsize), dtype=dtype, count=count)


def csv_rows(path):
    import csv
    with open(path) as f:
        return list(csv.DictReader(f))


def test_experiment_files(out):
    print("the experiment writes what the viewer reads")
    voxels = read_ply_vertices(os.path.join(out, "scenic_voxels.ply"))
    states = set(np.unique(voxels["state"]).tolist())
    check(states == {1.0, 2.0}, f"voxel states are {states}, not occupied (1) and frontier (2)")
    samples = read_ply_vertices(os.path.join(out, "scenic_pairs.ply"))
    pairs = [r for r in csv_rows(os.path.join(out, "pairs.csv")) if r["planner"] == "scenic"]
    check(np.all(np.diff(samples["pair"]) >= 0), "the pair samples are not in pair order")
    check(int(samples["pair"].max()) == len(pairs), f"the samples' last pair {samples['pair'].max()} is not {len(pairs)}")
    per_pair = np.bincount(samples["pair"].astype(int))
    check(per_pair.max() <= 500, f"a pair has {per_pair.max()} samples, more than 500")
    for r in pairs:
        q = [float(r[f"left_q{c}"]) for c in "wxyz"]
        check(abs(math.sqrt(sum(v * v for v in q)) - 1) < 1e-6, f"pair {r['pair']}: left quaternion {q} is not unit")
        baseline = math.dist([float(r[f"left_{c}"]) for c in "xyz"], [float(r[f"right_{c}"]) for c in "xyz"])
        check(abs(baseline - float(r["baseline_m"])) < 1e-4, f"pair {r['pair']}: the poses' baseline {baseline} is not baseline_m")
    summary = json.load(open(os.path.join(out, "summary.json")))
    check(summary["camera"]["width"] == 640 and summary["voxel_size"] > 0, "summary.json lacks the camera or the voxel size")


def get(port, path, method="GET"):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.request(method, path)  # sent as given: no client-side normalisation of ".."
    r = c.getresponse()
    body = r.read()
    c.close()
    return r.status, body


def test_server(out):
    print("scenic view serves the page and the results' own files, and nothing else")
    process = subprocess.Popen([SCENIC, "view", out, "--port", "0"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    line = process.stdout.readline()
    m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
    check(m is not None, f"no URL printed: {line!r}")
    if not m:
        process.kill()
        return
    port = int(m.group(1))
    status, body = get(port, "/")
    check(status == 200 and b"Scenic viewer" in body, f"/ gave {status}")
    status, body = get(port, "/api/manifest")
    manifest = json.loads(body)
    expected = sorted(f for f in os.listdir(out)
                      if re.fullmatch(r"summary\.json|metrics\.csv|pairs\.csv|iterations\.csv|ground_truth\.ply|"
                                      r"[A-Za-z0-9_.-]+_(reconstruction|trajectories|voxels|pairs|particles_iter[0-9]+)\.ply", f))
    check(manifest["mode"] == "results" and manifest["files"] == expected, f"the manifest lists {manifest.get('files')}")
    check("dataset.ply" not in manifest["files"], "the manifest lists a file the page does not read")
    check(get(port, "/results/scenic_voxels.ply")[0] == 200, "a results file was not served")
    check(get(port, "/vendor/three.module.js")[0] == 200, "three.js was not served")
    for path in ["/results/dataset.ply", "/results/../summary.json", "/results/%2e%2e/summary.json", "/../README.md",
                 "/results/", "/results", "/etc/passwd", "//etc/passwd", "/ws"]:
        check(get(port, path)[0] == 404, f"{path} was not refused")
    check(get(port, "/results/metrics.csv", "POST")[0] == 405, "a POST was accepted")
    check(get(port, "/results/metrics.csv", "DELETE")[0] == 405, "a DELETE was accepted")
    process.send_signal(signal.SIGINT)
    check(process.wait(30) == 0, "scenic view did not stop cleanly on SIGINT")


def screenshot(out, png, *args):
    return subprocess.run([SCENIC, "view", out, "--screenshot", png, "--size", "640x400", *args],
                          capture_output=True, text=True, timeout=300)


def drawn_share(png):
    """The share of pixels that are not the background."""
    image = mpimg.imread(png)[:, :, :3]
    return float(np.mean(np.abs(image - BACKGROUND).sum(axis=2) > 0.05)), image.shape


def test_screenshots(out, tmp):
    print("scenic view --screenshot: pictures by a headless Chromium")
    pairs = [r for r in csv_rows(os.path.join(out, "pairs.csv")) if r["planner"] == "scenic"]
    shares = {}
    for k in [1, len(pairs)]:
        png = os.path.join(tmp, f"scenic_{k}.png")
        r = screenshot(out, png, "--planner", "scenic", "--pair", str(k), "--layers", "pairs")
        check(r.returncode == 0 and os.path.exists(png), f"pair {k}: {r.returncode} {r.stderr[-500:]}")
        if os.path.exists(png):
            shares[k], shape = drawn_share(png)
            check(shape[:2] == (400, 640), f"the picture is {shape}, not 400 x 640")
    if len(shares) == 2:
        check(0 < shares[1] < shares[len(pairs)], f"the points of pairs <= k do not grow with k: {shares}")
    png = os.path.join(tmp, "voxels.png")
    r = screenshot(out, png, "--layers", "occupied,frontier")
    check(r.returncode == 0 and drawn_share(png)[0] > 0.05, f"the voxels' picture is (nearly) empty: {r.stderr[-300:]}")
    cut = os.path.join(tmp, "voxels_cut.png")
    r = screenshot(out, cut, "--layers", "occupied,frontier", "--cut", "1.0")
    if r.returncode == 0 and os.path.exists(png):
        check(not np.array_equal(mpimg.imread(png), mpimg.imread(cut)), "--cut 1.0 did not change the voxels' picture")
    else:
        check(False, f"--cut 1.0: {r.stderr[-300:]}")
    for args, phrase in [(["--planner", "nope"], "the results hold"), (["--pair", "999"], "has pairs 0 to"),
                         (["--layers", "a;b"], "--layers"), (["--size", "10x10"], "--size"),
                         (["--cut", "high"], "--cut")]:
        bad = os.path.join(tmp, "bad.png")
        r = screenshot(out, bad, *args)
        check(r.returncode != 0 and phrase in r.stderr, f"{args}: exit {r.returncode}, {r.stderr[-300:]!r}")
        check(not os.path.exists(bad), f"{args}: a picture was written")
    r = subprocess.run([SCENIC, "view", tmp, "--port", "0"], capture_output=True, text=True, timeout=30)
    check(r.returncode != 0 and "no summary.json" in r.stderr, f"a folder without results: {r.stderr!r}")


def main():
    with tempfile.TemporaryDirectory(prefix="scenic-view-") as tmp:
        out = os.path.join(tmp, "results")
        r = subprocess.run([SCENIC, "experiment", "--quick", "--planners", "scenic,rrtstar", "--out", out],
                           capture_output=True, text=True, timeout=600)
        if r.returncode != 0:
            print(r.stderr[-2000:])
            sys.exit(1)
        test_experiment_files(out)
        test_server(out)
        test_screenshots(out, tmp)
    if FAILURES:
        print(f"{len(FAILURES)} failed")
        sys.exit(1)
    print("all view tests passed")


if __name__ == "__main__":
    main()
