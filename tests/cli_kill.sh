#!/usr/bin/env bash
# A run killed with SIGKILL at any moment, writing included, leaves either
# no output or the complete one (byte for byte the output of an undisturbed
# run: meshing is deterministic), and no temporary file behind.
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
echo "$passes passed, $fails failed"
[ "$fails" = 0 ]
