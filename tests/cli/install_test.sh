#!/usr/bin/env bash
# `cmake --install` into a fresh prefix: the installed scenic finds its share/scenic files (the
# viewer's page and three.js, the sweep's workflow) away from the build tree.
set -u
build="$1"
dir=$(mktemp -d)
server_pid=""
trap '[ -n "$server_pid" ] && kill "$server_pid" 2>/dev/null; rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cmake --install "$build" --prefix "$dir/prefix" > "$dir/install.log" 2>&1 || fail "cmake --install: $(tail -5 "$dir/install.log")"
for f in bin/scenic share/scenic/Snakefile share/scenic/viewer/index.html share/scenic/viewer/vendor/three.module.js; do
  [ -e "$dir/prefix/$f" ] || fail "not installed: $f"
done
"$dir/prefix/bin/scenic" serve --port 0 --http-port 0 > "$dir/serve.out" 2>&1 &
server_pid=$!
for _ in $(seq 50); do grep -q "live view at" "$dir/serve.out" && break; sleep 0.1; done
url=$(grep -o "http://127.0.0.1:[0-9]*/" "$dir/serve.out") || fail "the installed server printed no live view: $(cat "$dir/serve.out")"
/usr/bin/python3 - "$url" <<'PY' || fail "the installed server does not serve the viewer"
import sys, urllib.request
for path in ["", "vendor/three.module.js", "viewer.js"]:
    with urllib.request.urlopen(sys.argv[1] + path, timeout=10) as r:
        assert r.status == 200 and len(r.read()) > 100, path
PY
echo "install test passed"
