#!/usr/bin/env bash
# End-to-end test of `scenic recon` on a pair rendered by `scenic render` from the built-in room:
# a good pair writes a PLY with covariances and integrates into a map; each --matcher runs and
# the report names it; bad input (an unknown matcher, missing image,
# sizes that differ, non-unit quaternion, non-positive focal length) exits non-zero naming the
# field and writes nothing.
set -u
scenic="$1"
dir=$(mktemp -d)
trap 'rm -rf "$dir"' EXIT
fail() { echo "FAIL: $*"; exit 1; }
cam='{"fx":554.2562584220407,"fy":554.2562584220407,"cx":319.5,"cy":239.5,"width":640,"height":480,"near":0.1,"far":8}'
echo "$cam" > "$dir/cam.json"
# Looking along +x (yaw 0) from (1.2, 2.0, 1.4) and 0.25 m to the camera's right (world -y).
echo '{"position":[1.2,2.0,1.4],"quaternion":[0.5,-0.5,0.5,-0.5]}' > "$dir/l.json"
echo '{"position":[1.2,1.75,1.4],"quaternion":[0.5,-0.5,0.5,-0.5]}' > "$dir/r.json"
"$scenic" render --camera "$dir/cam.json" --pose "$dir/l.json" --out "$dir/l.png" > /dev/null || fail "render left"
"$scenic" render --camera "$dir/cam.json" --pose "$dir/r.json" --out "$dir/r.png" > /dev/null || fail "render right"
pair() {  # pair LEFT_IMAGE RIGHT_QUATERNION FX
  echo "{\"camera\": {\"fx\":$3,\"fy\":554.26,\"cx\":319.5,\"cy\":239.5,\"width\":640,\"height\":480,\"near\":0.1,\"far\":8},
         \"left\": {\"image\": \"$1\", \"pose\": {\"position\":[1.2,2.0,1.4],\"quaternion\":[0.5,-0.5,0.5,-0.5]}},
         \"right\": {\"image\": \"r.png\", \"pose\": {\"position\":[1.2,1.75,1.4],\"quaternion\":$2}}}"
}
pair l.png '[0.5,-0.5,0.5,-0.5]' 554.26 > "$dir/pair.json"
out=$("$scenic" recon --pair "$dir/pair.json" --out "$dir/points.ply" --map "$dir/map.scmap") || fail "good pair: $out"
echo "$out" | grep -q "kept" || fail "no report"
head -c 400 "$dir/points.ply" | grep -q "property float czz" || fail "PLY lacks covariance"
n=$(head -c 400 "$dir/points.ply" | grep -a "element vertex" | awk '{print $3}')
[ "$n" -gt 5000 ] || fail "only $n points"
[ -s "$dir/map.scmap" ] || fail "no map"
for m in dis sgbm both; do
  out=$("$scenic" recon --pair "$dir/pair.json" --out "$dir/points_$m.ply" --matcher $m) || fail "--matcher $m: $out"
  echo "$out" | grep -q "matcher $m (requested)" || fail "--matcher $m: report does not name it: $out"
done
if msg=$("$scenic" recon --pair "$dir/pair.json" --out "$dir/x.ply" --matcher census 2>&1); then fail "accepted --matcher census"; fi
echo "$msg" | grep -q "unknown matcher" || fail "bad matcher message: $msg"
[ ! -e "$dir/x.ply" ] || fail "wrote a PLY for a bad matcher"

expect_error() {  # expect_error PHRASE PAIR_JSON
  local phrase="$1"
  echo "$2" > "$dir/bad.json"
  local msg
  if msg=$("$scenic" recon --pair "$dir/bad.json" --out "$dir/bad.ply" 2>&1); then fail "accepted: $2"; fi
  echo "$msg" | grep -q -- "$phrase" || fail "message '$msg' lacks '$phrase'"
  [ ! -e "$dir/bad.ply" ] || fail "wrote a PLY on error"
  return 0
}
expect_error "left.image" "$(pair missing.png '[0.5,-0.5,0.5,-0.5]' 554.26)"
expect_error "quaternion" "$(pair l.png '[0.5,-0.5,0.5,-0.6]' 554.26)"
expect_error "fx" "$(pair l.png '[0.5,-0.5,0.5,-0.5]' -1)"
"$scenic" render --camera <(echo '{"fx":300,"fy":300,"cx":159.5,"cy":119.5,"width":320,"height":240,"near":0.1,"far":8}') \
  --pose "$dir/l.json" --out "$dir/small.png" > /dev/null || fail "render small"
expect_error "differ in size" "$(pair small.png '[0.5,-0.5,0.5,-0.5]' 554.26)"
ls "$dir" | grep -q tmp && fail "left a temporary file"
echo PASS
