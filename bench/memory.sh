#!/usr/bin/env bash
# Peak memory of whole cogmesh runs, per voxel and per tetrahedron, on
# data-synth's abdomen (uint8 TIFF stacks):
#   bash bench/memory.sh [BUILD_DIR]
# Cases: COG_MEMORY_CASES="NX,NY,NZ:SX,SY,SZ:OPTIONS;..." (default: the
# abdomen 440x350x165 at 0.62x0.62x1.33 mm with --size 6 --boundary-size 3
# and with the defaults, and 1000x1000x500 at 0.273x0.273x0.44 mm, the same
# body at 2.3x the resolution per axis, with --size 6 --boundary-size 3).
# For each: the peak resident memory of `cogmesh-bench voxels` (reading the
# stack and building the voxel geometry: the voxel part) and of the mesh
# run (/usr/bin/time), the bytes per voxel of the first, the bytes per
# tetrahedron of the difference, the peak against 1.5 bytes a voxel + 200
# bytes a tetrahedron, and the mesher's estimate against what it used.
# Figures only, no pass/fail.
set -euo pipefail
build=${1:-build}
cases=${COG_MEMORY_CASES:-"440,350,165:0.62,0.62,1.33:--size 6 --boundary-size 3;440,350,165:0.62,0.62,1.33:;1000,1000,500:0.273,0.273,0.44:--size 6 --boundary-size 3"}
work=$(mktemp -d "${TMPDIR:-/tmp}/cogmesh-bench-memory.XXXXXX")
trap 'rm -rf "$work"' EXIT
[ -x /usr/bin/time ] || { echo "memory.sh: /usr/bin/time not found (Debian package time)" >&2; exit 2; }

peak_bytes() { awk '/Maximum resident set size/ {printf "%.0f", $6 * 1024}' "$1"; }
json_num() { sed -n "s/.*\"$2\": \([0-9.e+-]*\).*/\1/p" "$1" | head -1; }

IFS=';' read -r -a list <<< "$cases"
for c in "${list[@]}"; do
  IFS=: read -r dims spacing opts <<< "$c"
  stack="$work/abdomen_${dims//,/x}.tif"
  [ -e "$stack" ] || "$build/cogmesh-synth" abdomen --size "$dims" --spacing "$spacing" -o "$stack" >/dev/null
  echo "== abdomen ${dims//,/ x } at ${spacing//,/ x } mm, uint8, cogmesh ${opts:-(defaults)}"
  /usr/bin/time -v "$build/bench/cogmesh-bench" voxels "$stack" > "$work/vox.out" 2> "$work/vox.time"
  vpeak=$(peak_bytes "$work/vox.time")
  line=$(tail -1 "$work/vox.out")
  echo "voxels: $line"
  voxels=$(echo "$line" | sed -n 's/.*voxels=\([0-9]*\).*/\1/p')
  # shellcheck disable=SC2086
  /usr/bin/time -v "$build/cogmesh" "$stack" -o "$work/mesh.msh" $opts --stats "$work/s.json" -q 2> "$work/mesh.time"
  mpeak=$(peak_bytes "$work/mesh.time")
  tets=$(json_num "$work/s.json" cells)
  nodes=$(json_num "$work/s.json" nodes)
  est=$(sed -n 's/.*"estimate": {"nodes": \([0-9]*\), "bytes": \([0-9]*\)}.*/\2/p' "$work/s.json")
  secs=$(json_num "$work/s.json" mesh_total)
  awk -v n="$voxels" -v t="$tets" -v nodes="$nodes" -v vp="$vpeak" -v mp="$mpeak" -v est="$est" -v s="$secs" 'BEGIN {
    target = 1.5 * n + 200 * t
    printf "mesh: %d nodes, %d tetrahedra, %.1f s meshing; peak %.1f MB (voxel part %.1f MB)\n",
           nodes, t, s, mp / 1e6, vp / 1e6
    printf "voxel_bytes_per_voxel=%.3f mesh_bytes_per_tet=%.1f peak_bytes_per_voxel=%.3f peak_mb=%.1f target_mb=%.1f peak_over_target=%.3f estimated_mesh_mb=%.1f used_mesh_mb=%.1f\n",
           vp / n, (mp - vp) / t, mp / n, mp / 1e6, target / 1e6, mp / target, est / 1e6, (mp - vp) / 1e6 }'
done
