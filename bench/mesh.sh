#!/usr/bin/env bash
# The mesher side by side with CGAL Mesh_3 (Debian's python3-pygalmesh) on
# the same multi-label synthetic phantom and spacing, at two sizes:
#   bash bench/mesh.sh [BUILD_DIR] [N]        (N: voxels per axis, default 256)
# For each size: time, peak memory, per-label volume error against the
# analytic truth, agreement with the image at 200000 random points,
# tetrahedron count and smallest dihedral angle, then the ratios.
# Sizes: COG_BENCH_SIZES="cogmesh-boundary,cogmesh-size,peer-cell,peer-facet,peer-distance ..."
# (defaults: about 10^5 and 10^6 tetrahedra on both sides). Then the
# abdomen (data-synth's CT-like liver, vessel tree, tumours and capsule,
# 440x350x165 at 0.62,0.62,1.33; COG_BENCH_ABDOMEN=0 skips it): CGAL at
# facet distance 1 mm and cell radius 4 mm, and cogmesh at the settings of
# COG_BENCH_ABDOMEN_SETTINGS="boundary-size,distance,size ..."; of those
# that reach CGAL's accuracy (every label's volume error at most CGAL's for
# that label, a label CGAL lost counting as 100 %, and the agreement with
# the image at least CGAL's) the one with the fewest tetrahedra is named,
# with its ratios. The cogmesh runs are the library's default pipeline
# (quality optimisation on), as a first run would have it. cogmesh's time
# runs from the label array to the mesh (label analysis, the geometry's
# summaries, meshing), best of 3 runs; the peer's is generate_from_array,
# one run (it takes minutes at the larger size).
set -euo pipefail
build=${1:-build}
n=${2:-256}
sizes=${COG_BENCH_SIZES:-"7,32,8,5,1 2.2,16,3,2.5,0.4"}
work=$(mktemp -d "${TMPDIR:-/tmp}/cogmesh-bench-mesh.XXXXXX")
trap 'rm -rf "$work"' EXIT
[ -x /usr/bin/time ] || { echo "mesh.sh: /usr/bin/time not found (Debian package time)" >&2; exit 2; }
/usr/bin/python3 -c 'import pygalmesh' 2>/dev/null || {
  echo "mesh.sh: python3-pygalmesh not found (apt-get install python3-pygalmesh)" >&2; exit 2; }
here=$(cd "$(dirname "$0")" && pwd)
bench="$build/bench/cogmesh-bench"

dims=$("$bench" mesh --shape phantom --n "$n" --dump-raw "$work/phantom.raw" | sed -n 's/^dims=\([0-9,]*\).*/\1/p')
IFS=, read -r nx ny nz <<< "$dims"
echo "phantom ${nx}x${ny}x${nz}, spacing 1"

peak_mb() { awk '/Maximum resident set size/ {printf "%.1f", $6/1024}' "$1"; }
field() { echo "$1" | tr ' ' '\n' | sed -n "s/^$2=//p" | tr -d '%'; }

for s in $sizes; do
  IFS=, read -r cb cs pc pf pd <<< "$s"
  echo "== cogmesh --boundary-size $cb --size $cs | CGAL cell $pc facet $pf distance $pd"
  /usr/bin/time -v /usr/bin/python3 "$here/pygalmesh_peer.py" "$work/phantom.raw" "$nx" "$ny" "$nz" 1 1 1 \
      "$work/peer.bin" "$pc" "$pf" "$pd" > "$work/peer.out" 2> "$work/peer.time"
  psec=$(sed -n 's/^seconds=\([0-9.]*\).*/\1/p' "$work/peer.out")
  pmb=$(peak_mb "$work/peer.time")
  peer=$(COG_PEER_SECONDS=$psec COG_PEER_PEAK_MB=$pmb "$bench" meshstats --shape phantom --n "$n" "$work/peer.bin" | tail -1)
  /usr/bin/time -v "$bench" mesh --shape phantom --n "$n" --boundary-size "$cb" --size "$cs" --repeat 3 > "$work/cog.out" 2> "$work/cog.time"
  cog=$(tail -1 "$work/cog.out")
  cmb=$(peak_mb "$work/cog.time")
  echo "$peer (peak_mb: whole python process)"
  echo "$cog (peak_mb: growth during meshing; whole process $cmb MB)"
  awk -v ps="$(field "$peer" seconds)" -v cs="$(field "$cog" seconds)" \
      -v pt="$(field "$peer" tets)" -v ct="$(field "$cog" tets)" \
      -v pe="$(field "$peer" volume_err_max)" -v ce="$(field "$cog" volume_err_max)" \
      -v pm="$(field "$peer" volume_err_mean)" -v cm="$(field "$cog" volume_err_mean)" \
      -v pa="$(field "$peer" agreement)" -v ca="$(field "$cog" agreement)" \
      -v cb="$(field "$cog" bytes_per_tet)" -v cmb="$cmb" 'BEGIN {
    printf "speedup=%.1f tets_ratio=%.3f volume_err_max cogmesh/peer=%.3f%%/%.3f%% mean=%.3f%%/%.3f%% agreement=%.3f%%/%.3f%% bytes_per_tet=%.1f whole_process_bytes_per_tet=%.1f\n",
      ps / cs, ct / pt, ce, pe, cm, pm, ca, pa, cb, cmb * 1048576 / ct }'
done

[ "${COG_BENCH_ABDOMEN:-1}" = 0 ] && exit 0
if ! "$build/cogmesh-synth" --list | grep -q '^abdomen '; then
  echo "mesh.sh: this build has no abdomen shape: skipped"
  exit 0
fi
adims=440,350,165
asp=0.62,0.62,1.33
"$bench" mesh --shape abdomen --dims "$adims" --spacing "$asp" --dump-raw "$work/abdomen.raw" > /dev/null
echo "== abdomen ${adims//,/x}, spacing $asp | CGAL cell radius 4, facet distance 1"
/usr/bin/time -v /usr/bin/python3 "$here/pygalmesh_peer.py" "$work/abdomen.raw" ${adims//,/ } ${asp//,/ } \
    "$work/apeer.bin" 4 0 1 > "$work/apeer.out" 2> "$work/apeer.time"
psec=$(sed -n 's/^seconds=\([0-9.]*\).*/\1/p' "$work/apeer.out")
pmb=$(peak_mb "$work/apeer.time")
COG_PEER_SECONDS=$psec COG_PEER_PEAK_MB=$pmb "$bench" meshstats --shape abdomen --dims "$adims" --spacing "$asp" \
    "$work/apeer.bin" > "$work/apeer.stats"
grep -E '^peer (label|tets)' "$work/apeer.stats"
peer=$(tail -1 "$work/apeer.stats")
best=""
settings=${COG_BENCH_ABDOMEN_SETTINGS:-"2.5,0.31,6 3,0.31,6 3,0.62,6 3,0.62,10 4,0.62,10 4,1.24,10 5,1.24,12 6,1.24,16"}
for s in $settings; do
  IFS=, read -r cb cd cs <<< "$s"
  /usr/bin/time -v "$bench" mesh --shape abdomen --dims "$adims" --spacing "$asp" --boundary-size "$cb" \
      --distance "$cd" --size "$cs" > "$work/acog.out" 2> "$work/acog.time"
  cog=$(tail -1 "$work/acog.out")
  cmb=$(peak_mb "$work/acog.time")
  # Every label at most CGAL's error for it, and the agreement at least CGAL's.
  ok=$(awk 'FNR == NR { if ($1 == "peer" && $2 == "label") pe[$3] = $9 + 0; next }
            $1 == "cogmesh" && $2 == "label" { l = $3; e = $9 + 0; p = (l in pe) ? pe[l] : 100; if (e > p) bad = 1 }
            END { print bad ? 0 : 1 }' "$work/apeer.stats" "$work/acog.out")
  pa=$(field "$peer" agreement); ca=$(field "$cog" agreement)
  ok=$(awk -v ok="$ok" -v pa="$pa" -v ca="$ca" 'BEGIN { print (ok && ca >= pa) ? 1 : 0 }')
  echo "cogmesh --boundary-size $cb --distance $cd --size $cs: $cog whole_process_mb=$cmb reaches_cgal=$ok"
  grep -E '^cogmesh label' "$work/acog.out" | sed 's/^/  /'
  if [ "$ok" = 1 ]; then
    t=$(field "$cog" tets)
    if [ -z "$best" ] || [ "$t" -lt "$(field "$best" tets)" ]; then
      best="$cog"; bset="--boundary-size $cb --distance $cd --size $cs"
    fi
  fi
done
echo "$peer (peak_mb: whole python process)"
if [ -z "$best" ]; then
  echo "abdomen: no cogmesh setting tried reaches CGAL's accuracy"
else
  awk -v ps="$(field "$peer" seconds)" -v cs="$(field "$best" seconds)" \
      -v pt="$(field "$peer" tets)" -v ct="$(field "$best" tets)" -v set="$bset" 'BEGIN {
    printf "abdomen at CGAL accuracy, fewest tetrahedra: cogmesh %s: tets_ratio=%.3f speedup=%.1f (label array to mesh)\n",
      set, ct / pt, ps / cs }'
fi
