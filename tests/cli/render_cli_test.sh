#!/usr/bin/env bash
# End-to-end test of `scenic render`: a good request writes a PNG and a depth TIFF; bad input
# (non-unit quaternion, NaN-free but impossible camera, missing file, broken JSON) exits
# non-zero with a message naming the field or file, and writes nothing.
set -u
scenic="$1"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
echo '{"fx":300,"fy":300,"cx":159.5,"cy":119.5,"width":320,"height":240,"near":0.1,"far":8}' > "$dir/cam.json"
echo '{"position":[1.0,1.0,1.4],"quaternion":[1,0,0,0]}' > "$dir/pose.json"
"$scenic" render --camera "$dir/cam.json" --pose "$dir/pose.json" --out "$dir/img.png" --depth "$dir/depth.tiff" || fail "good render"
[ -s "$dir/img.png" ] && [ -s "$dir/depth.tiff" ] || fail "outputs missing"
head -c 8 "$dir/img.png" | od -An -c | grep -q "P   N   G" || fail "not a PNG"

expect_error() {  # expect_error PHRASE ARGS...
  local phrase="$1"; shift
  local out
  if out=$("$scenic" render "$@" 2>&1); then fail "accepted: $*"; fi
  echo "$out" | grep -q -- "$phrase" || fail "message '$out' lacks '$phrase'"
  [ ! -e "$dir/bad.png" ] || fail "wrote an image on error"
  ls "$dir" | grep -q tmp && fail "left a temporary file"
  return 0
}
echo '{"position":[1.0,1.0,1.4],"quaternion":[1,0,0,0.1]}' > "$dir/q.json"
expect_error quaternion --camera "$dir/cam.json" --pose "$dir/q.json" --out "$dir/bad.png"
echo '{"fx":-300,"fy":300,"cx":159.5,"cy":119.5,"width":320,"height":240,"near":0.1,"far":8}' > "$dir/c.json"
expect_error fx --camera "$dir/c.json" --pose "$dir/pose.json" --out "$dir/bad.png"
echo '{"position":[1.0,1.0],"quaternion":[1,0,0,0]}' > "$dir/p2.json"
expect_error position --camera "$dir/cam.json" --pose "$dir/p2.json" --out "$dir/bad.png"
echo '{"position":' > "$dir/broken.json"
expect_error "malformed JSON" --camera "$dir/cam.json" --pose "$dir/broken.json" --out "$dir/bad.png"
expect_error "no such mesh" --scene "$dir/none.obj" --camera "$dir/cam.json" --pose "$dir/pose.json" --out "$dir/bad.png"
expect_error "cannot open" --camera "$dir/missing.json" --pose "$dir/pose.json" --out "$dir/bad.png"
expect_error "--scale: 'abc' is not a number" --scale abc --camera "$dir/cam.json" --pose "$dir/pose.json" --out "$dir/bad.png"
expect_error "--seed: '-1' is not a non-negative whole number" --seed -1 --camera "$dir/cam.json" --pose "$dir/pose.json" --out "$dir/bad.png"
# --up takes one value: the option after it is still read (it once consumed two).
"$scenic" render --up y --help | grep -q "^usage: scenic render" || fail "--up consumed the next option"
echo "PASS"
