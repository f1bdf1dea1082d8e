#!/usr/bin/env bash
# The effect of command-line options that change what is read or meshed,
# through the executable: --header-bytes and --big-endian on raw volumes
# (labels read back as the TIFF of the same volume holds them, and wrong
# settings refused or read differently), --max-aspect (a tighter bound
# gives more nodes, never fewer), --correction-budget (the correction
# inserts at most that many points, an exhausted budget is reported and
# the mesh still written, 0 switches it off), and a batch with --stats
# DIR/ (one stats file per input, each describing its own input's mesh).
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
rm -rf "$dir" && mkdir -p "$dir/in"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
# The "labels" lines of cogmesh info --json: values and voxel counts.
labels() { "$bin/cogmesh" info "$@" --json 2>&1 | grep '"label":' | tr -d ' '; }
num() { sed -n "s/.*\"$2\": \(-\{0,1\}[0-9.]*\).*/\1/p" "$1" | head -1; }

# Raw volumes: the same shells as a TIFF stack, little- and big-endian
# uint16 with labels above 255 (both bytes matter), and behind a header.
"$bin/cogmesh-synth" shells --size 20,16,12 --type uint16 --label-scale 300 -o "$dir/in/shells.tif" >/dev/null \
  || bad "synth shells.tif"
"$bin/cogmesh-synth" shells --size 20,16,12 --type uint16 --label-scale 300 --format raw -o "$dir/in/le.raw" \
  >/dev/null || bad "synth le.raw"
"$bin/cogmesh-synth" shells --size 20,16,12 --type uint16 --label-scale 300 --format raw --big-endian \
  -o "$dir/in/be.raw" >/dev/null || bad "synth be.raw"
{ printf 'RAWHEAD'; cat "$dir/in/be.raw"; } > "$dir/in/be7.raw"
want=$(labels "$dir/in/shells.tif")
[ "$(echo "$want" | wc -l)" -ge 3 ] && ok || bad "shells.tif: expected 3 labels or more, found: $want"
raw=(--dims 20,16,12 --type uint16)
[ "$(labels "$dir/in/le.raw" "${raw[@]}")" = "$want" ] && ok || bad "little-endian raw: labels differ from the TIFF's"
[ "$(labels "$dir/in/be.raw" "${raw[@]}" --big-endian)" = "$want" ] && ok || bad "--big-endian: labels differ"
[ "$(labels "$dir/in/be.raw" "${raw[@]}")" != "$want" ] && ok || bad "big-endian samples read as little-endian agree"
[ "$(labels "$dir/in/be7.raw" "${raw[@]}" --big-endian --header-bytes 7)" = "$want" ] && ok \
  || bad "--header-bytes 7: labels differ"
err=$("$bin/cogmesh" info "$dir/in/be7.raw" "${raw[@]}" --big-endian 2>&1 >/dev/null)
[ $? != 0 ] && echo "$err" | grep -q "be7.raw: expected 7680 bytes .* after a 0-byte header, found 7687" && ok \
  || bad "a header without --header-bytes: '$err'"
err=$("$bin/cogmesh" info "$dir/in/be7.raw" "${raw[@]}" --big-endian --header-bytes 9 2>&1 >/dev/null)
[ $? != 0 ] && echo "$err" | grep -q "expected 7689 bytes .* after a 9-byte header, found 7687" && ok \
  || bad "a wrong --header-bytes: '$err'"
# Meshed, the big-endian file behind its header gives the TIFF's mesh
# (but for the comment that names the input's world frame, or its lack).
nocomment() { sed '/^\$Comments/,/^\$EndComments/d' "$1"; }
"$bin/cogmesh" "$dir/in/shells.tif" -o "$dir/tif.msh" -q && \
  "$bin/cogmesh" "$dir/in/be7.raw" "${raw[@]}" --big-endian --header-bytes 7 -o "$dir/raw.msh" -q \
  && cmp -s <(nocomment "$dir/tif.msh") <(nocomment "$dir/raw.msh") && ok \
  || bad "the raw volume's mesh differs from the TIFF's"

# --max-aspect: on thick slices (edge refinement makes long flat cells)
# a tighter bound on the octree's cells costs nodes, never saves them.
"$bin/cogmesh-synth" layers --size 32,32,10 --spacing 1,1,4 -o "$dir/in/layers.tif" >/dev/null || bad "synth layers"
prev=0
for a in none 8 3 1.5 1; do
  opt=(); [ "$a" = none ] || opt=(--max-aspect "$a")
  "$bin/cogmesh" "$dir/in/layers.tif" --no-optimize "${opt[@]}" -o "$dir/a.msh" --stats "$dir/a.json" -q \
    || bad "--max-aspect $a failed"
  n=$(num "$dir/a.json" nodes)
  [ -n "$n" ] && [ "$n" -ge "$prev" ] && ok || bad "--max-aspect $a: $n nodes, fewer than $prev with a looser bound"
  [ "$a" = none ] && free=$n
  prev=$n
done
[ "$prev" -gt $(( free + free / 10 )) ] && ok || bad "--max-aspect 1: $prev nodes, hardly more than $free without"

# --correction-budget: shells without optimisation need corrections.
"$bin/cogmesh" "$dir/in/shells.tif" --no-optimize -o "$dir/c.msh" --stats "$dir/c.json" -q || bad "shells mesh"
c=$(num "$dir/c.json" corrected); l=$(num "$dir/c.json" correction_left)
[ "$c" -gt 1 ] && [ "$l" = 0 ] && ok || bad "default budget: $c corrected, $l left"
"$bin/cogmesh" "$dir/in/shells.tif" --no-optimize --correction-budget 1 -o "$dir/c1.msh" --stats "$dir/c1.json" \
  > "$dir/c1.out" 2> "$dir/c1.err"
rc=$?
c1=$(num "$dir/c1.json" corrected); l1=$(num "$dir/c1.json" correction_left)
[ "$rc" = 0 ] && [ -s "$dir/c1.msh" ] && [ "$c1" -le 1 ] && [ "$l1" -gt 0 ] && ok \
  || bad "--correction-budget 1: exit $rc, $c1 corrected, $l1 left"
grep -q "shells.tif: mesher: the correction left $l1 boundary crossings without a node" "$dir/c1.err" && ok \
  || bad "--correction-budget 1: no note on stderr: $(cat "$dir/c1.err")"
"$bin/cogmesh" "$dir/in/shells.tif" --no-optimize --correction-budget 0 -o "$dir/c0.msh" --stats "$dir/c0.json" -q
c0=$(num "$dir/c0.json" corrected)
[ "$c0" = 0 ] && ok || bad "--correction-budget 0: $c0 corrected"

# A batch with --stats DIR/: DIR/NAME.json per input, naming its input
# and output, with the cell count of that input's own mesh.
"$bin/cogmesh-synth" sphere --size 24 -o "$dir/in/sphere.tif" >/dev/null || bad "synth sphere"
"$bin/cogmesh" -o "$dir/b/" "$dir/in/sphere.tif" "$dir/in/shells.tif" --stats "$dir/b/st/" --format msh -q \
  || bad "batch with --stats DIR/ failed"
for name in sphere shells; do
  s=$dir/b/st/$name.json
  [ -s "$s" ] && grep -q "\"input\": \"$dir/in/$name.tif\"" "$s" && grep -q "\"output\": \"$dir/b/$name.msh\"" "$s" \
    && ok || bad "batch --stats: $s missing or about another input"
  "$bin/cogmesh" "$dir/in/$name.tif" -o "$dir/one_$name.msh" --stats "$dir/one_$name.json" -q
  [ "$(num "$s" cells)" = "$(num "$dir/one_$name.json" cells)" ] && [ -n "$(num "$s" cells)" ] && ok \
    || bad "batch --stats: $name has $(num "$s" cells) cells, $(num "$dir/one_$name.json" cells) alone"
done
[ "$(ls "$dir/b/st" | tr '\n' ' ')" = "shells.json sphere.json " ] && ok || bad "batch --stats: $(ls "$dir/b/st")"

echo "$passes passed, $fails failed"
[ "$fails" = 0 ]
