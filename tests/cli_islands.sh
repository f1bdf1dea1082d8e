#!/usr/bin/env bash
# --min-island through the executables: an anti-aliased profile mapped
# with --palette-nearest has specks of middle colours along its boundaries,
# so its mesh has many pieces per layer; with --min-island 20 it has
# exactly one per layer, counted on the output mesh (cells joined across
# shared edges, island_pieces.py). cogmesh info counts the same
# components; the report and --stats say what was relabelled, also in a
# batch; a label whose every component is small is reported gone; bad
# values exit 2 with one sentence and write nothing. The anti-aliased
# image's sidecar carries the same truth as the plain one.
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
rm -rf "$dir" && mkdir -p "$dir/in" "$dir/batch" "$dir/stats"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
here=$(dirname "$0")
py=/usr/bin/python3
$py -c "import meshio, numpy" 2>/dev/null || { echo "FAIL: python3 cannot import meshio and numpy: install python3-meshio python3-numpy (.ci/setup does)"; exit 1; }
# "LABEL PIECES" lines of a mesh, joined into one line: "1:1 2:49 ...".
pieces() { $py "$here/island_pieces.py" "$1" | awk '{printf "%s%s:%s", (NR > 1 ? " " : ""), $1, $2}'; }

"$bin/cogmesh-synth" profile --antialias --size 256,128 -o "$dir/in/aa.png" >/dev/null || bad "synth --antialias"
"$bin/cogmesh-synth" profile --size 256,128 -o "$dir/in/plain.png" >/dev/null || bad "synth plain profile"
"$bin/cogmesh-synth" profile --antialias --size 200,120 --layers 6 -o "$dir/in/aa6.png" >/dev/null \
  || bad "synth --antialias --layers 6"
pal=(--palette "$dir/in/aa.png.palette" --palette-nearest)

# The truth is that of the pixel centres either way: the sidecars differ
# only in the file names and the antialias entry.
strip() { grep -v '"file"\|"palette"\|"antialias"' "$1"; }
[ "$(strip "$dir/in/aa.png.json")" = "$(strip "$dir/in/plain.png.json")" ] && ok || bad "anti-aliased sidecar truth differs"
grep -q '"antialias": 4,' "$dir/in/aa.png.json" && ok || bad "no antialias entry in the sidecar"
cmp -s "$dir/in/aa.png" "$dir/in/plain.png" && bad "anti-aliased image equals the plain one" || ok

# Without the option: the specks are meshed, several pieces in some layer.
"$bin/cogmesh" "$dir/in/aa.png" "${pal[@]}" -o "$dir/raw.vtu" -q || bad "mesh without --min-island"
raw=$(pieces "$dir/raw.vtu")
nraw=$(echo "$raw" | tr ' ' '\n' | awk -F: '{s += $2} END {print s + 0}')
[ "$nraw" -gt 20 ] && ok || bad "expected many pieces without --min-island, found $nraw ($raw)"
[ "$(echo "$raw" | tr ' ' '\n' | wc -l)" = 5 ] && ok || bad "expected 5 layers meshed, found: $raw"

# cogmesh info counts the components the mesh had, and how many are small.
info=$("$bin/cogmesh" info "$dir/in/aa.png" "${pal[@]}" --min-island 20 --json) || bad "info --min-island failed"
comps=$(echo "$info" | sed -n 's/^  "components": \([0-9]*\),/\1/p')
islands=$(echo "$info" | sed -n 's/^  "islands": \([0-9]*\),/\1/p')
[ "$comps" = "$nraw" ] && ok || bad "info counts $comps components, the mesh has $nraw pieces"
[ -n "$islands" ] && [ "$islands" = $((comps - 5)) ] && ok || bad "info: expected $((comps - 5)) islands under 20, found '$islands'"
echo "$info" | grep -q '"label": 2, "voxels": [0-9]*, "volume": [0-9.e+]*, "components": [0-9]*, "largest": [0-9]*, "smallest": 1, "islands": [0-9]*, "island_voxels": [0-9]*, "name": "sandstone"}' \
  && ok || bad "info --json label 2 lacks its components: $(echo "$info" | grep '"label": 2')"
text=$("$bin/cogmesh" info "$dir/in/aa.png" "${pal[@]}" --min-island 20) || bad "info text failed"
echo "$text" | grep -q "^islands   $islands of $comps components under 20 pixels" && ok || bad "info text lacks the islands line"
"$bin/cogmesh" info "$dir/in/plain.png" --palette "$dir/in/plain.png.palette" | grep -q '^components 5$' && ok \
  || bad "plain profile: expected 5 components"

# With --min-island 20: exactly one piece per layer.
out=$("$bin/cogmesh" "$dir/in/aa.png" "${pal[@]}" --min-island 20 -o "$dir/clean.vtu" --stats "$dir/clean.json") \
  || bad "mesh with --min-island 20"
clean=$(pieces "$dir/clean.vtu")
[ "$clean" = "1:1 2:1 3:1 4:1 5:1" ] && ok || bad "expected one piece per layer with --min-island 20, found: $clean"
echo "$out" | grep -q "islands: $islands of $comps components under 20 pixels given the label they border most" && ok \
  || bad "report lacks the islands line: $(echo "$out" | grep islands)"
grep -q "\"islands\": {\"min_island\": 20, \"components\": $comps, \"relabelled\": $islands, \"voxels\": [1-9][0-9]*, \"labels_before\": 5, \"labels_after\": 5, \"labels_removed\": \[\]" \
  "$dir/clean.json" && ok || bad "stats lack the islands: $(grep islands "$dir/clean.json")"
"$bin/cogmesh" "$dir/in/aa.png" "${pal[@]}" -o "$dir/raw2.vtu" -q --stats "$dir/raw2.json" || bad "raw2"
grep -q '"islands": null' "$dir/raw2.json" && ok || bad "stats without --min-island: expected \"islands\": null"
# The same twice: byte-identical.
"$bin/cogmesh" "$dir/in/aa.png" "${pal[@]}" --min-island 20 -o "$dir/clean2.vtu" -q || bad "second run"
cmp -s "$dir/clean.vtu" "$dir/clean2.vtu" && ok || bad "two runs with --min-island differ"

# A batch: every input cleaned, stats per input.
# (The six-layer palette holds the five layers' colours too.)
"$bin/cogmesh" -o "$dir/batch/" "$dir/in/aa.png" "$dir/in/aa6.png" --palette-nearest --min-island 20 -q \
  --palette "$dir/in/aa6.png.palette" --stats "$dir/stats/"
rc=$?
[ "$rc" = 0 ] && ok || bad "batch exited $rc"
[ "$(pieces "$dir/batch/aa.vtu")" = "1:1 2:1 3:1 4:1 5:1" ] && ok || bad "batch aa: $(pieces "$dir/batch/aa.vtu")"
grep -q '"relabelled": [1-9]' "$dir/stats/aa6.json" && ok || bad "batch aa6 stats lack the islands"
"$bin/cogmesh" "$dir/in/aa6.png" --palette "$dir/in/aa6.png.palette" --palette-nearest -o "$dir/aa6raw.vtu" -q \
  || bad "aa6 raw"
"$bin/cogmesh" "$dir/in/aa6.png" --palette "$dir/in/aa6.png.palette" --palette-nearest --min-island 20 \
  -o "$dir/aa6.vtu" -q || bad "aa6 clean"
[ "$(pieces "$dir/aa6.vtu")" = "1:1 2:1 3:1 4:1 5:1 6:1" ] && ok || bad "aa6: $(pieces "$dir/aa6.vtu")"
[ "$(pieces "$dir/aa6raw.vtu")" != "1:1 2:1 3:1 4:1 5:1 6:1" ] && ok || bad "aa6 has no specks without the option"

# Every component of labels 1-4 is under 6400 pixels: they are gone, and
# the report and the stats say so.
out=$("$bin/cogmesh" "$dir/in/aa.png" "${pal[@]}" --min-island 6400 -o "$dir/one.vtu" --stats "$dir/one.json") \
  || bad "mesh with --min-island 6400"
echo "$out" | grep -q "labels gone (every component under 6400): 1 2 3 4$" && ok || bad "report lacks the labels gone"
grep -q '"labels_before": 5, "labels_after": 1, "labels_removed": \[1, 2, 3, 4\]' "$dir/one.json" && ok \
  || bad "stats lack the labels removed"

# Bad values: exit 2, one sentence naming the option, expected and found, nothing written.
before=$(ls -R "$dir" | md5sum)
expect_usage() {   # value...
  local err rc
  err=$("$bin/cogmesh" "$@" 2>&1 >/dev/null)
  rc=$?
  [ "$rc" = 2 ] || { bad "cogmesh $* exited $rc, expected 2 ($err)"; return; }
  [ "$(printf '%s\n' "$err" | wc -l)" = 1 ] || { bad "cogmesh $*: expected one line, found: $err"; return; }
  case "$err" in "cogmesh: --min-island: expected "*) ok ;; *) bad "cogmesh $*: message '$err'" ;; esac
}
for v in 0 -3 2.5 abc 20x "" " 5" +5 99999999999999999999999; do
  expect_usage "$dir/in/aa.png" "${pal[@]}" --min-island "$v" -o "$dir/bad.vtu"
  expect_usage info "$dir/in/aa.png" "${pal[@]}" --min-island "$v"
done
err=$("$bin/cogmesh" "$dir/in/aa.png" -o "$dir/bad.vtu" --min-island 0 2>&1)
[ "$err" = 'cogmesh: --min-island: expected a whole number of voxels of at least 1, found "0"' ] && ok \
  || bad "message for 0: $err"
expect_usage "$dir/in/aa.png" -o "$dir/bad.vtu" --min-island
after=$(ls -R "$dir" | md5sum)
[ "$before" = "$after" ] && ok || bad "a refused command line wrote files"
"$bin/cogmesh" --help | grep -q -- "--min-island N" && ok || bad "--help lacks --min-island"
"$bin/cogmesh" info --help | grep -q -- "--min-island N" && ok || bad "info --help lacks --min-island"
err=$("$bin/cogmesh-synth" sphere --antialias -o "$dir/s.tif" 2>&1)
[ $? = 2 ] && case "$err" in *"--antialias: expected a colour PNG"*) true ;; *) false ;; esac && ok \
  || bad "synth --antialias on a TIFF: $err"
[ ! -e "$dir/s.tif" ] && ok || bad "synth wrote s.tif"

echo "cli_islands: $passes passed, $fails failed"
[ "$fails" = 0 ]
