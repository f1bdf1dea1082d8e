#!/usr/bin/env bash
# A run killed with SIGKILL at any moment, writing included, leaves either
# no output or the complete one (byte for byte the output of an undisturbed
# run: meshing is deterministic), and no temporary file behind. The same for
# the --stats JSON (equal to an undisturbed run's but for its seconds), and
# a stats file that existed stays the old one or becomes the complete new one.
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
rm -rf "$dir" && mkdir -p "$dir/out"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }

"$bin/cogmesh-synth" phantom --size 72 -o "$dir/phantom.tif" >/dev/null || bad "synth"
for fmt in vtu msh; do
  t0=$(date +%s%N)
  "$bin/cogmesh" "$dir/phantom.tif" -o "$dir/full.$fmt" -q || bad "undisturbed run ($fmt)"
  t1=$(date +%s%N)
  total=$(( (t1 - t0) / 1000000 ))   # milliseconds
  for pct in 20 50 70 80 85 90 93 96 98 99; do
    rm -f "$dir/out/"*
    "$bin/cogmesh" "$dir/phantom.tif" -o "$dir/out/k.$fmt" -q &
    pid=$!
    sleep "$(awk -v t="$total" -v p="$pct" 'BEGIN { printf "%.3f", t * p / 100000 }')"
    kill -9 "$pid" 2>/dev/null
    wait "$pid" 2>/dev/null
    left=$(ls -A "$dir/out")
    if [ -z "$left" ]; then
      ok
    elif [ "$left" = "k.$fmt" ] && cmp -s "$dir/out/k.$fmt" "$dir/full.$fmt"; then
      ok
    else
      bad "killed at ${pct}% of ${total} ms ($fmt): left '$left'"
    fi
  done
done
# --stats next to the mesh. The reference run writes the same paths, so the
# JSON differs from it only in the seconds it measured.
untimed() {
  sed -E 's/"(seconds|read|refine|shift|delaunay|correct|tag|extract|quality|mesh_total|write|seconds_optimize)": [0-9.]+/"\1": T/g' "$1"
}
rm -f "$dir/out/"*
old='{"old": "a stats file from an earlier run"}'
# A reader that holds the old stats file open keeps reading the old bytes:
# the new file replaces it whole, it is never rewritten in place.
printf '%s\n' "$old" > "$dir/out/k.json"
exec 3< "$dir/out/k.json"
t0=$(date +%s%N)
"$bin/cogmesh" "$dir/phantom.tif" -o "$dir/out/k.vtu" --stats "$dir/out/k.json" -q || bad "undisturbed run (stats)"
t1=$(date +%s%N)
total=$(( (t1 - t0) / 1000000 ))
[ "$(cat <&3)" = "$old" ] && ok || bad "the old stats file was rewritten in place"
exec 3<&-
[ "$(ls -A "$dir/out" | tr '\n' ' ')" = "k.json k.vtu " ] && ok || bad "undisturbed run left $(ls -A "$dir/out")"
mv "$dir/out/k.vtu" "$dir/full-s.vtu" && mv "$dir/out/k.json" "$dir/full-s.json" || bad "no stats reference"
grep -q '"cells": [1-9]' "$dir/full-s.json" && ok || bad "reference stats without cells"
untimed "$dir/full-s.json" > "$dir/full-s.untimed"
n=0
# "mesh": killed the moment the mesh appears, i.e. while the stats are
# being written.
for pct in 50 80 90 93 95 96 97 98 99 99.5 99.8 100.5 mesh mesh mesh mesh; do
  n=$((n + 1))
  rm -f "$dir/out/"*
  # Every other run starts with an old stats file in place.
  [ $((n % 2)) = 0 ] && printf '%s\n' "$old" > "$dir/out/k.json"
  "$bin/cogmesh" "$dir/phantom.tif" -o "$dir/out/k.vtu" --stats "$dir/out/k.json" -q &
  pid=$!
  if [ "$pct" = mesh ]; then
    while [ ! -e "$dir/out/k.vtu" ] && kill -0 "$pid" 2>/dev/null; do :; done
  else
    sleep "$(awk -v t="$total" -v p="$pct" 'BEGIN { printf "%.3f", t * p / 100000 }')"
  fi
  kill -9 "$pid" 2>/dev/null
  wait "$pid" 2>/dev/null
  what="killed at $pct ($total ms run; stats, $([ $((n % 2)) = 0 ] && echo "old file" || echo "none before"))"
  for f in $(ls -A "$dir/out"); do
    case "$f" in
      k.vtu) cmp -s "$dir/out/k.vtu" "$dir/full-s.vtu" && ok || bad "$what: k.vtu differs from the complete one" ;;
      k.json)
        if [ "$(cat "$dir/out/k.json")" = "$old" ]; then
          [ $((n % 2)) = 0 ] && ok || bad "$what: an old stats file appeared from nowhere"
        else
          untimed "$dir/out/k.json" | cmp -s - "$dir/full-s.untimed" && ok \
            || bad "$what: k.json is neither the old file nor the complete new one"
        fi ;;
      k.json.part*)
        # Replacing a file takes a link under a temporary name, then a
        # rename: killed between the two, the old file stays and the
        # complete new one sits under the temporary name.
        if [ $((n % 2)) = 0 ] && [ "$(cat "$dir/out/k.json")" = "$old" ] &&
           untimed "$dir/out/$f" | cmp -s - "$dir/full-s.untimed"; then ok
        else bad "$what: left '$f', not the complete new stats beside the old file"; fi ;;
      *) bad "$what: left '$f'" ;;
    esac
  done
  if [ $((n % 2)) = 0 ]; then
    [ -e "$dir/out/k.json" ] && ok || bad "$what: the old stats file is gone and no new one took its place"
  fi
done

echo "$passes passed, $fails failed"
[ "$fails" = 0 ]
