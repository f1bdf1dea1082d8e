#!/usr/bin/env bash
# Delaunay kernels (Schmelzer §7.3) side by side with CGAL's
# Delaunay_triangulation_3/_2 (Epick, range insert) on the same point files
# in the same run:
#   bash bench/delaunay.sh BUILD_DIR
# Inputs: 1M uniform random points, the 100^3 integer lattice, points on a
# sphere, 1e5/1e6/1e7 uniform points for linearity (COG_BENCH_SKIP_1E7=1
# skips 1e7), and in 2D 1M uniform points and the 1000^2 lattice.
# COG_BENCH_ONLY=REGEX runs only the cases whose names match.
# Prints per case: CPU seconds of both (triangulation only, the best of
# COG_BENCH_REPEAT runs, default 3, the two programs alternating), the speed
# ratio cgal / cogmesh of those, the same ratio of wall-clock seconds,
# whether the cell counts are equal, and peak resident memory per cell of
# both (/usr/bin/time -v, whole process), and the same net of each
# program's resident size on a 1000-point input (cogmesh-bench links the
# I/O libraries, about 130 MB before any work). CPU time is the measure on
# a shared machine: other jobs stretch the wall clock of both programs, but
# not evenly.
# Needs build BUILD_DIR/bench/cgal-delaunay (Debian libcgal-dev) and GNU time.
set -euo pipefail
build=${1:?usage: bash bench/delaunay.sh BUILD_DIR}
bench="$build/bench/cogmesh-bench"
cgal="$build/bench/cgal-delaunay"
[ -x "$bench" ] || { echo "delaunay.sh: $bench not built" >&2; exit 2; }
[ -x "$cgal" ] || { echo "delaunay.sh: $cgal not built (install libcgal-dev and reconfigure)" >&2; exit 2; }
[ -x /usr/bin/time ] || { echo "delaunay.sh: /usr/bin/time not found (Debian package time)" >&2; exit 2; }
work=$(mktemp -d "${TMPDIR:-/tmp}/cogmesh-bench-delaunay.XXXXXX")
trap 'rm -rf "$work"' EXIT

repeat=${COG_BENCH_REPEAT:-3}

# run CMD...: sets run_s (wall seconds), run_c (CPU seconds), run_n
# (cells), run_kb (peak RSS).
run() {
  local out="$work/out" tv="$work/time"
  /usr/bin/time -v -o "$tv" "$@" > "$out"
  local line
  line=$(tail -1 "$out")
  run_s=$(echo "$line" | sed -n 's/.* seconds=\([0-9.e+-]*\).*/\1/p')
  run_c=$(echo "$line" | sed -n 's/.* cpu=\([0-9.e+-]*\).*/\1/p')
  run_n=$(echo "$line" | sed -n 's/.*\(tets\|triangles\)=\([0-9]*\).*/\2/p')
  run_kb=$(sed -n 's/.*Maximum resident set size (kbytes): *\([0-9]*\).*/\1/p' "$tv")
}

# min A B: the smaller of two decimals.
min() { awk -v a="$1" -v b="$2" 'BEGIN{print (a < b ? a : b)}'; }

# Resident size of each program on a tiny input, per dimension.
"$bench" delaunay-gen uniform 1000 "$work/base3.bin" > /dev/null
"$bench" delaunay-gen uniform2 1000 "$work/base2.bin" > /dev/null
run "$bench" delaunay "$work/base3.bin"; base_c3=$run_kb
run "$cgal" "$work/base3.bin"; base_g3=$run_kb
run "$bench" delaunay2 "$work/base2.bin"; base_c2=$run_kb
run "$cgal" "$work/base2.bin" 2; base_g2=$run_kb
echo "baseline_rss_kb: cogmesh_3d=$base_c3 cgal_3d=$base_g3 cogmesh_2d=$base_c2 cgal_2d=$base_g2"

# case NAME KIND N DIM
case_() {
  local name=$1 kind=$2 n=$3 dim=$4 file="$work/$1.bin"
  if [ -n "${COG_BENCH_ONLY:-}" ] && ! [[ $name =~ $COG_BENCH_ONLY ]]; then return 0; fi
  "$bench" delaunay-gen "$kind" "$n" "$file" > /dev/null
  local sub=delaunay cgal_arg="" bc=$base_c3 bg=$base_g3
  if [ "$dim" = 2 ]; then sub=delaunay2; cgal_arg=2; bc=$base_c2; bg=$base_g2; fi
  local cs=1e9 cc=1e9 gs=1e9 gc=1e9 cn gn ckb gkb
  for ((r = 0; r < repeat; r++)); do
    run "$bench" "$sub" "$file"
    cs=$(min "$cs" "$run_s"); cc=$(min "$cc" "$run_c"); cn=$run_n; ckb=$run_kb
    run "$cgal" "$file" $cgal_arg
    gs=$(min "$gs" "$run_s"); gc=$(min "$gc" "$run_c"); gn=$run_n; gkb=$run_kb
  done
  local points=$(( $(stat -c %s "$file") / (8 * dim) ))
  awk -v name="$name" -v p="$points" -v cs="$cs" -v gs="$gs" -v cc="$cc" -v gc="$gc" \
      -v cn="$cn" -v gn="$gn" -v ckb="$ckb" -v gkb="$gkb" -v bc="$bc" -v bg="$bg" 'BEGIN{
    printf "%-12s points=%-9d cogmesh_cpu=%-7.3f cgal_cpu=%-7.3f ratio=%-5.2f wall_ratio=%-5.2f cells=%d cgal_cells=%d equal=%s B_per_cell: cogmesh=%.1f cgal=%.1f net: cogmesh=%.1f cgal=%.1f us_per_point: cogmesh=%.3f cgal=%.3f\n",
      name, p, cc, gc, gc / cc, gs / cs, cn, gn, (cn == gn ? "yes" : "no"), ckb * 1024 / cn, gkb * 1024 / gn,
      (ckb - bc) * 1024 / cn, (gkb - bg) * 1024 / gn, cc * 1e6 / p, gc * 1e6 / p }'
  rm -f "$file"
}

echo "# 3D"
case_ uniform-1M uniform 1000000 3
case_ grid-100^3 grid 1000000 3
case_ sphere-1M sphere 1000000 3
echo "# 3D linearity (us per point should stay flat)"
case_ uniform-1e5 uniform 100000 3
case_ uniform-1e6 uniform 1000000 3
if [ "${COG_BENCH_SKIP_1E7:-0}" != 1 ]; then
  case_ uniform-1e7 uniform 10000000 3
fi
echo "# 2D"
case_ uniform2-1M uniform2 1000000 2
case_ grid2-1000^2 grid2 1000000 2
