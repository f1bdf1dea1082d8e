#!/usr/bin/env bash
# Loading a 512^3 uint8 deflate TIFF stack: cogmesh's reader against
# libtiff's own tiffcp decompressing the same file, in the same run.
#   bash bench/load.sh [BUILD_DIR] [SIZE]
# Prints the best of 3 runs of each and the ratio cogmesh / tiffcp.
set -euo pipefail
build=${1:-build}
size=${2:-512}
work=$(mktemp -d "${TMPDIR:-/tmp}/cogmesh-bench-load.XXXXXX")
trap 'rm -rf "$work"' EXIT
command -v tiffcp >/dev/null || { echo "load.sh: tiffcp not found (Debian package libtiff-tools)" >&2; exit 2; }

"$build/cogmesh-synth" phantom --size "$size" --compression deflate -o "$work/stack.tif" >/dev/null
ls -l "$work/stack.tif" | awk '{printf "input: %s bytes (%s^3 uint8, deflate)\n", $5, '"$size"'}'

best() { sort -g | head -1; }
tiffcp_times=()
for r in 1 2 3; do
  t0=$(date +%s.%N)
  tiffcp -c none "$work/stack.tif" "$work/plain.tif"
  t1=$(date +%s.%N)
  tiffcp_times+=("$(awk -v a="$t0" -v b="$t1" 'BEGIN{print b-a}')")
  rm -f "$work/plain.tif"
done
tiffcp_s=$(printf '%s\n' "${tiffcp_times[@]}" | best)

line=$("$build/bench/cogmesh-bench" load "$work/stack.tif" --repeat 3 | tail -1)
echo "cogmesh: $line"
read_s=$(echo "$line" | sed -n 's/.*read_seconds=\([0-9.e+-]*\).*/\1/p')
line1=$("$build/bench/cogmesh-bench" load "$work/stack.tif" --repeat 3 --threads 1 | tail -1)
read1_s=$(echo "$line1" | sed -n 's/.*read_seconds=\([0-9.e+-]*\).*/\1/p')
echo "cogmesh (1 thread): $line1"
awk -v t="$tiffcp_s" -v c="$read_s" -v c1="$read1_s" 'BEGIN{
  printf "tiffcp_seconds=%.4f cogmesh_seconds=%.4f cogmesh_1thread_seconds=%.4f ratio=%.3f ratio_1thread=%.3f\n",
         t, c, c1, c/t, c1/t }'
