#!/usr/bin/env bash
# cogmesh info through the executable: the JSON and text reports of a
# generated stack, and for each bad input a non-zero exit, exactly one line
# "cogmesh: <sentence>" on stderr that names the input, and no file written.
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
rm -rf "$dir" && mkdir -p "$dir"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }

"$bin/cogmesh-synth" shells --size 40,30,20 --spacing 0.5,0.5,2 -o "$dir/shells.tif" >/dev/null || bad "synth failed"
json=$("$bin/cogmesh" info "$dir/shells.tif" --json) || bad "info --json failed"
echo "$json" | grep -q '"dims": \[40, 30, 20\]' && ok || bad "dims missing: $json"
echo "$json" | grep -q '"spacing": \[0.5, 0.5, 2\]' && ok || bad "spacing missing"
sum=$(echo "$json" | sed -n 's/.*"voxels": \([0-9]*\), "volume".*/\1/p' | awk '{s+=$1} END {print s}')
[ "$sum" = "24000" ] && ok || bad "label voxels sum to $sum, expected 24000"
nlabels=$(echo "$json" | grep -c '"label":')
[ "$nlabels" = "4" ] && ok || bad "expected 4 labels, found $nlabels"
echo "$json" | grep -q "{\"id\": 0, \"labels\": \\[0, " && ok || bad "face 0 does not start at label 0"
text=$("$bin/cogmesh" info "$dir/shells.tif" --spacing 1,1,1) || bad "info failed"
echo "$text" | grep -q '^spacing   1 1 1' && ok || bad "--spacing not applied"

printf 'not a tiff' > "$dir/text.tif"
"$bin/cogmesh-synth" profile --size 60,30,1 -o "$dir/profile.png" >/dev/null || bad "synth profile failed"
head -c 1000 "$dir/shells.tif" > "$dir/shells.raw"
: > "$dir/empty.tif"
printf '#ff0000 1\n#00ff00 two\n' > "$dir/bad.palette"
head -c 3000 "$dir/shells.tif" > "$dir/cut.tif"
before=$(ls -R "$dir" | md5sum)

expect_fail() {   # expected-code fragment args...
  local code=$1 frag=$2
  shift 2
  local err rc
  err=$("$bin/cogmesh" "$@" 2>&1 >/dev/null)
  rc=$?
  if [ "$rc" != "$code" ]; then bad "cogmesh $* exited $rc, expected $code ($err)"; return; fi
  if [ "$(printf '%s\n' "$err" | wc -l)" != 1 ]; then bad "cogmesh $*: expected one line, found: $err"; return; fi
  case "$err" in "cogmesh: "*"$frag"*) ok ;; *) bad "cogmesh $*: message '$err' lacks '$frag'" ;; esac
}
expect_fail 1 "$dir/none.tif: cannot open" info "$dir/none.tif"
expect_fail 1 "$dir/empty.tif: expected a TIFF file, found an empty file" info "$dir/empty.tif"
expect_fail 1 "$dir/text.tif: expected a TIFF file" info "$dir/text.tif"
expect_fail 1 "$dir/cut.tif" info "$dir/cut.tif"
expect_fail 1 "bad.palette:2: expected an integer label" info "$dir/profile.png" --palette "$dir/bad.palette"
expect_fail 1 "--dims" info "$dir/shells.raw"
expect_fail 2 "--spacing: expected 3 positive finite numbers" info "$dir/shells.tif" --spacing 1,-1,1
expect_fail 2 "--spacing: expected" info "$dir/shells.tif" --spacing nan
expect_fail 2 "--origin: expected 3 finite numbers" info "$dir/shells.tif" --origin 1,2
expect_fail 2 "--dims: expected 3 positive integers" info "$dir/shells.tif" --dims 0,5,5
expect_fail 2 "--type: expected uint8" info "$dir/shells.tif" --type float32
expect_fail 2 "unknown option \"--bogus\"" info "$dir/shells.tif" --bogus
expect_fail 2 "expected an input" info
expect_fail 2 "expected a value after it" info "$dir/shells.tif" --spacing
expect_fail 2 "expected an output mesh" frobnicate
expect_fail 1 "overflow" info "$dir/shells.tif" --dims 2000000000,2000000000,2000000000 --type uint32
after=$(ls -R "$dir" | md5sum)
[ "$before" = "$after" ] && ok || bad "a failing run left files behind"

echo "$passes passed, $fails failed"
[ "$fails" = 0 ]
