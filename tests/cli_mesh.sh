#!/usr/bin/env bash
# cogmesh INPUT -o OUT through the executable: one file with report and
# stats; a batch with a bad file in it (reported, skipped, exit 1), the same
# under -q (every failure still one sentence on stderr, stdout empty),
# resumed with --skip-existing, split with --shard, read from --list, run
# with --jobs 2 giving byte-identical outputs; bad command lines exit 2 with
# one sentence and leave nothing behind, and no output replaces an input.
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
rm -rf "$dir" && mkdir -p "$dir/in"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }

"$bin/cogmesh-synth" sphere --size 36 -o "$dir/in/sphere.tif" >/dev/null || bad "synth sphere"
"$bin/cogmesh-synth" shells --size 40,40,24 --spacing 0.5,0.5,1 -o "$dir/in/shells.tif" >/dev/null || bad "synth shells"
"$bin/cogmesh-synth" profile --size 80,40,1 -o "$dir/in/profile.png" >/dev/null || bad "synth profile"
printf 'not an image' > "$dir/in/broken.tif"
# A TIFF stack cut short, and a gzip file named .nii.gz that holds no NIfTI.
head -c $(( $(stat -c %s "$dir/in/sphere.tif") / 2 )) "$dir/in/sphere.tif" > "$dir/in/cut.tif"
printf 'not a NIfTI header, only some text\n' | gzip > "$dir/in/noise.nii.gz"

# One file: report on stdout, stats JSON with the same cell count.
out=$("$bin/cogmesh" "$dir/in/sphere.tif" -o "$dir/sphere.vtu" --stats "$dir/sphere.json") || bad "single mesh failed"
echo "$out" | grep -q "tetrahedra" && ok || bad "no report"
[ -s "$dir/sphere.vtu" ] && ok || bad "no sphere.vtu"
cells=$(sed -n 's/^  "cells": \([0-9]*\),/\1/p' "$dir/sphere.json")
echo "$out" | grep -q " $cells tetrahedra" && ok || bad "stats cells $cells not in report"
# The stats file is made like the mesh: the permissions any new file gets.
[ "$(stat -c %a "$dir/sphere.json")" = "$(stat -c %a "$dir/sphere.vtu")" ] && ok \
  || bad "stats file mode $(stat -c %a "$dir/sphere.json"), mesh $(stat -c %a "$dir/sphere.vtu")"
# The default run is optimised for finite elements: flips were made and the
# smallest angle is no smaller than the raw one.
grep -q '"optimize": {"mode": "fem", "flips": [1-9]' "$dir/sphere.json" && ok || bad "stats: default run not optimised"
amin=$(sed -n 's/.*"min_angle": \([0-9.]*\),.*/\1/p' "$dir/sphere.json" | head -1)
araw=$(sed -n 's/.*"min_angle_raw": \([0-9.]*\),.*/\1/p' "$dir/sphere.json" | head -1)
awk -v a="$amin" -v r="$araw" 'BEGIN { exit !(a != "" && r != "" && a + 0 >= r + 0) }' && ok || bad "stats: optimised min angle $amin below raw $araw"

# The quality figures in the JSON agree with the mesh counts, and the
# report shows them: the raw pipeline at an anisotropic spacing.
"$bin/cogmesh" "$dir/in/shells.tif" -o "$dir/shells.vtu" --stats "$dir/shells.json" --no-optimize > "$dir/shells.txt" \
  || bad "shells mesh failed"
num() { sed -n "s/.*\"$1\": \(-\{0,1\}[0-9.]*\).*/\1/p" "$dir/shells.json" | head -1; }
cells=$(num cells); facets=$(num facets)
u10=$(num angle_under_10); u15=$(num angle_under_15); u20=$(num angle_under_20); o160=$(num angle_over_160)
bf=$(num boundary_facets); gf=$(num gabriel_facets); nd=$(num non_delaunay_facets); ndr=$(num non_delaunay_rounding)
hist=$(sed -n 's/.*"min_angle_histogram": \[\([0-9, ]*\)\].*/\1/p' "$dir/shells.json")
h0=${hist%%,*}
hsum=$(echo "$hist" | tr -d ' ' | tr ',' '\n' | awk '{s += $1} END {print s}')
for v in "$cells" "$facets" "$u10" "$u15" "$u20" "$o160" "$bf" "$gf" "$nd" "$ndr" "$h0"; do
  [ -n "$v" ] || bad "stats: a quality key is missing"
done
[ "$hsum" = "$cells" ] && ok || bad "stats: histogram sums to $hsum, expected $cells cells"
[ "$u10" = "$h0" ] && ok || bad "stats: $u10 cells under 10 degrees, histogram's first bin $h0"
[ "$u10" -le "$u15" ] && [ "$u15" -le "$u20" ] && [ "$u20" -le "$cells" ] && [ "$o160" -le "$cells" ] \
  && ok || bad "stats: angle counts $u10 $u15 $u20 $o160 of $cells not nested"
[ "$bf" = "$facets" ] && [ "$gf" -le "$bf" ] && [ "$gf" -gt 0 ] && ok || bad "stats: $gf Gabriel of $bf, facets $facets"
[ "$ndr" -le "$nd" ] && ok || bad "stats: $ndr rounding-size of $nd non-Delaunay facets"
grep -q '"angles": "dihedral"' "$dir/shells.json" && ok || bad "stats: angle kind missing"
grep -q '"optimize": {"mode": "off", "flips": 0, .*"min_angle_raw": null, "max_angle_raw": null, "seconds_optimize"' \
  "$dir/shells.json" && ok || bad "stats: optimize object of a raw run"
grep -q "dihedral angles: $u10 cells (.*%) under 10 deg, $u15 (.*%) under 15, $u20 (.*%) under 20, $o160 (.*%) over 160" \
  "$dir/shells.txt" && ok || bad "report: angle counts"
grep -q "Gabriel: $gf of $bf boundary triangles" "$dir/shells.txt" && ok || bad "report: Gabriel line"
grep -q "Delaunay: $nd non-Delaunay facets" "$dir/shells.txt" && ok || bad "report: Delaunay line"
# The default approximation distance of a 3D image is half its smallest
# spacing, in the report and the stats; --distance 0 is none, and fewer
# tetrahedra are the point of having one.
sp=$(sed -n 's/.*"spacing": \[\([0-9.e+-]*\),.*/\1/p' "$dir/shells.json")
dist=$(num distance)
awk -v d="$dist" -v s="$sp" 'BEGIN { exit !(d > 0 && (d - s / 2) < 1e-6 * s && (s / 2 - d) < 1e-6 * s) }' \
  && ok || bad "stats: default distance $dist, spacing $sp"
grep -q "approximation distance $dist: interfaces refined only where" "$dir/shells.txt" && ok || bad "report: distance line"
"$bin/cogmesh" "$dir/in/shells.tif" -o "$dir/shells0.vtu" --stats "$dir/shells0.json" --no-optimize --distance 0 -q \
  || bad "shells mesh without a distance failed"
d0=$(sed -n 's/.*"distance": \([0-9.e+-]*\),.*/\1/p' "$dir/shells0.json"); c0=$(sed -n 's/.*"cells": \([0-9]*\),.*/\1/p' "$dir/shells0.json" | head -1)
[ "$d0" = 0 ] && [ "$c0" -gt "$cells" ] && ok || bad "--distance 0: distance $d0, $c0 cells against $cells"
grep -q "optimisation: off" "$dir/shells.txt" && ok || bad "report: optimisation line"
grep -q '"optimize": {"mode": "fem", "flips": [0-9]*, "smoothed": [0-9]*, "slid": [0-9]*, "opt_inserted": [0-9]*, "opt_collapsed": [0-9]*, "opt_hair": [0-9]*, "opt_left": [0-9]*, "min_angle_raw": [0-9.]*, "max_angle_raw": [0-9.]*, "seconds_optimize": [0-9.]*}' \
  "$dir/sphere.json" && ok || bad "stats: optimize object of a default run"

# 2D profile with its palette.
"$bin/cogmesh" "$dir/in/profile.png" --palette "$dir/in/profile.png.palette" -o "$dir/profile.vtu" -q \
  && [ -s "$dir/profile.vtu" ] && ok || bad "2D profile failed"

# Every format by extension, and by --format in a batch.
for ext in vtk msh mesh inp stl ply obj; do
  "$bin/cogmesh" "$dir/in/sphere.tif" -o "$dir/fmt.$ext" -q && [ -s "$dir/fmt.$ext" ] && ok || bad "cannot write .$ext"
done
"$bin/cogmesh" "$dir/in/profile.png" --palette "$dir/in/profile.png.palette" -o "$dir/profile.svg" -q \
  && grep -q "<svg" "$dir/profile.svg" && ok || bad "cannot write the 2D profile as SVG"
"$bin/cogmesh" -o "$dir/m2/" "$dir/in/sphere.tif" --format msh2 -q && head -3 "$dir/m2/sphere.msh" | grep -q "^2.2" \
  && ok || bad "--format msh2 in a batch"

# Batch with a broken file: the others convert, exit 1, summary names it.
"$bin/cogmesh" -o "$dir/out/" "$dir/in/sphere.tif" "$dir/in/broken.tif" "$dir/in/shells.tif" > "$dir/batch.txt" 2>/dev/null
[ $? = 1 ] && ok || bad "batch with a broken file did not exit 1"
[ -s "$dir/out/sphere.vtu" ] && [ -s "$dir/out/shells.vtu" ] && ok || bad "batch outputs missing"
[ ! -e "$dir/out/broken.vtu" ] && ok || bad "broken input left an output"
grep -q "FAILED.*broken.tif" "$dir/batch.txt" && ok || bad "summary does not name the broken file"
grep -q "2 converted, 0 skipped, 1 failed" "$dir/batch.txt" && ok || bad "summary counts wrong"

# -q silences progress and the report, never a failure: each bad input is
# one sentence on stderr naming it (what was expected, what was found), then
# the count; stdout stays empty, the exit status is 1, the good input's mesh
# and stats are written and the bad ones' are not. One worker and two.
sentence() {   # stderr-file input: a line "cogmesh: INPUT: expected ..., found ..."
  grep -F "cogmesh: $2: expected " "$1" | grep -q ", found "
}
for jobs in 1 2; do
  q=$dir/q$jobs
  "$bin/cogmesh" -o "$q/" "$dir/in/sphere.tif" "$dir/in/cut.tif" "$dir/in/noise.nii.gz" -q --jobs $jobs \
    --stats "$q/stats/" > "$q.out" 2> "$q.err"
  rc=$?
  [ "$rc" = 1 ] && ok || bad "-q batch ($jobs jobs) with two bad inputs exited $rc, expected 1"
  [ ! -s "$q.out" ] && ok || bad "-q batch ($jobs jobs) wrote to stdout: $(cat "$q.out")"
  sentence "$q.err" "$dir/in/cut.tif" && ok || bad "-q batch ($jobs jobs): no sentence on the cut TIFF: $(cat "$q.err")"
  sentence "$q.err" "$dir/in/noise.nii.gz" && ok \
    || bad "-q batch ($jobs jobs): no sentence on the bad .nii.gz: $(cat "$q.err")"
  [ "$(tail -1 "$q.err")" = "cogmesh: 2 of 3 inputs failed (1 converted, 0 skipped)" ] && ok \
    || bad "-q batch ($jobs jobs): last line '$(tail -1 "$q.err")'"
  [ "$(wc -l < "$q.err")" = 3 ] && ok || bad "-q batch ($jobs jobs): expected 3 lines on stderr: $(cat "$q.err")"
  [ -s "$q/sphere.vtu" ] && [ -s "$q/stats/sphere.json" ] && ok || bad "-q batch ($jobs jobs): good input not written"
  [ "$(ls -A "$q" | tr '\n' ' ')" = "sphere.vtu stats " ] && [ "$(ls -A "$q/stats")" = sphere.json ] && ok \
    || bad "-q batch ($jobs jobs): left $(ls -A "$q" "$q/stats" | tr '\n' ' ')"
done
# One file under -q: the same sentence, nothing on stdout, exit 1.
for input in "$dir/in/cut.tif" "$dir/in/noise.nii.gz"; do
  "$bin/cogmesh" "$input" -o "$dir/q1.vtu" -q > "$dir/q1.out" 2> "$dir/q1.err"
  rc=$?
  [ "$rc" = 1 ] && [ ! -s "$dir/q1.out" ] && [ ! -e "$dir/q1.vtu" ] && ok || bad "-q $input: exit $rc or output"
  sentence "$dir/q1.err" "$input" && [ "$(wc -l < "$dir/q1.err")" = 1 ] && ok \
    || bad "-q $input: stderr '$(cat "$dir/q1.err")'"
done

# Resume: existing outputs are kept.
before=$(stat -c %Y "$dir/out/sphere.vtu")
"$bin/cogmesh" -o "$dir/out/" "$dir/in/sphere.tif" "$dir/in/shells.tif" --skip-existing > "$dir/resume.txt" \
  && ok || bad "resume failed"
grep -q "0 converted, 2 skipped, 0 failed" "$dir/resume.txt" && ok || bad "resume did not skip"
[ "$(stat -c %Y "$dir/out/sphere.vtu")" = "$before" ] && ok || bad "resume rewrote an output"

# --list with comments, --jobs 2 against --jobs 1: identical bytes.
printf '# inputs\n%s\n\n%s\n' "$dir/in/sphere.tif" "$dir/in/shells.tif" > "$dir/list.txt"
"$bin/cogmesh" -o "$dir/j1/" --list "$dir/list.txt" --jobs 1 -q && ok || bad "--list --jobs 1 failed"
"$bin/cogmesh" -o "$dir/j2/" --list "$dir/list.txt" --jobs 2 -q && ok || bad "--list --jobs 2 failed"
cmp -s "$dir/j1/sphere.vtu" "$dir/j2/sphere.vtu" && cmp -s "$dir/j1/shells.vtu" "$dir/j2/shells.vtu" \
  && ok || bad "--jobs 2 output differs from --jobs 1"

# Shards: disjoint, together all inputs.
"$bin/cogmesh" -o "$dir/s/" --list "$dir/list.txt" --shard 1/2 -q && ok || bad "shard 1/2 failed"
n1=$(ls "$dir/s" | wc -l)
"$bin/cogmesh" -o "$dir/s/" --list "$dir/list.txt" --shard 2/2 -q && ok || bad "shard 2/2 failed"
n2=$(ls "$dir/s" | wc -l)
[ "$n1" = 1 ] && [ "$n2" = 2 ] && ok || bad "shards wrote $n1 then $n2 files, expected 1 then 2"

# An input that a batch output or statistics file would replace, named
# through a symbolic link.
mkdir -p "$dir/ow"
printf 'old mesh\n' > "$dir/ow/sphere.vtk" && ln -s ../ow/sphere.vtk "$dir/in/linked.vtk"
printf 'old stats\n' > "$dir/ow/sphere.json" && ln -s ../ow/sphere.json "$dir/in/linked.json"

# Bad command lines: exit 2, one sentence, nothing written.
snapshot=$(cd "$dir" && find . | sort | md5sum)
expect_fail() {   # code fragment args...
  local code=$1 frag=$2
  shift 2
  local err rc
  err=$("$bin/cogmesh" "$@" 2>&1 >/dev/null)
  rc=$?
  if [ "$rc" != "$code" ]; then bad "cogmesh $* exited $rc, expected $code ($err)"; return; fi
  if [ "$(printf '%s\n' "$err" | wc -l)" != 1 ]; then bad "cogmesh $*: expected one line, found: $err"; return; fi
  case "$err" in "cogmesh: "*"$frag"*) ok ;; *) bad "cogmesh $*: message '$err' lacks '$frag'" ;; esac
}
expect_fail 2 "expected an output other than the input" "$dir/in/sphere.tif" -o "$dir/in/sphere.tif"
expect_fail 2 "$dir/in/sphere.tif: expected a --stats file other than the input" "$dir/in/sphere.tif" \
  -o "$dir/x.vtu" --stats "$dir/in/sphere.tif"
expect_fail 2 "$dir/in/sphere.tif: expected a --stats file other than the input" "$dir/in/sphere.tif" \
  -o "$dir/x.vtu" --stats "$dir/in/sphere.tif" -q
expect_fail 2 "expected different files for --stats and -o" "$dir/in/sphere.tif" -o "$dir/x.vtu" \
  --stats "$dir/./x.vtu"
expect_fail 2 "$dir/ow/sphere.vtk: expected the output of $dir/in/sphere.tif that is not an input, found the input $dir/in/linked.vtk" \
  -o "$dir/ow/" --format vtk "$dir/in/sphere.tif" "$dir/in/linked.vtk" -q
expect_fail 2 "$dir/ow/sphere.json: expected the statistics file of $dir/in/sphere.tif that is not an input, found the input $dir/in/linked.json" \
  -o "$dir/ow2/" --stats "$dir/ow/" "$dir/in/sphere.tif" "$dir/in/linked.json" -q
expect_fail 2 "expected an output ending in .vtu, .vtk, .msh" "$dir/in/sphere.tif" -o "$dir/sphere.xyz"
expect_fail 2 "--format: expected vtu, vtk" "$dir/in/sphere.tif" -o "$dir/sphere.vtu" --format off
expect_fail 1 "expected a 2D input for an SVG picture" "$dir/in/sphere.tif" -o "$dir/sphere.svg"
expect_fail 1 "expected a 3D input for stl" "$dir/in/profile.png" --palette "$dir/in/profile.png.palette" -o "$dir/p.stl"
expect_fail 2 "--shard: expected K/N" "$dir/in/sphere.tif" -o "$dir/x/" --shard 3/2
expect_fail 2 "--shard: expected K/N" "$dir/in/sphere.tif" -o "$dir/x/" --shard 0/2
expect_fail 2 "--jobs: expected 1 positive integers" "$dir/in/sphere.tif" -o "$dir/x/" --jobs 0
expect_fail 2 "--size: expected 1 positive finite number" "$dir/in/sphere.tif" -o "$dir/x.vtu" --size -1
expect_fail 2 "--boundary-size: expected" "$dir/in/sphere.tif" -o "$dir/x.vtu" --boundary-size nan
expect_fail 2 "--label-size: expected LABEL=LENGTH" "$dir/in/sphere.tif" -o "$dir/x.vtu" --label-size 1:2
expect_fail 2 "--background: expected labels" "$dir/in/sphere.tif" -o "$dir/x.vtu" --background 1,,2
expect_fail 2 "--max-aspect: expected a ratio of at least 1" "$dir/in/sphere.tif" -o "$dir/x.vtu" --max-aspect 0.5
expect_fail 2 "--grading: expected an integer from 0 to 8" "$dir/in/sphere.tif" -o "$dir/x.vtu" --grading 9
expect_fail 2 "--distance: expected a distance of at least 0" "$dir/in/sphere.tif" -o "$dir/x.vtu" --distance -0.5
expect_fail 2 "--distance: expected a distance of at least 0" "$dir/in/sphere.tif" -o "$dir/x.vtu" --distance 1mm
expect_fail 2 "--distance: expected a distance of at least 0" "$dir/in/sphere.tif" -o "$dir/x.vtu" --distance inf
expect_fail 2 "--distance: expected 0 with --delaunay" "$dir/in/sphere.tif" -o "$dir/x.vtu" --distance 0.5 --delaunay
expect_fail 2 "expected an output mesh" "$dir/in/sphere.tif"
expect_fail 2 "unknown option" "$dir/in/sphere.tif" -o "$dir/x.vtu" --frobnicate
expect_fail 2 "cannot open the list of inputs" -o "$dir/x/" --list "$dir/none.txt"
expect_fail 1 "expected cells of labels other than the background" "$dir/in/sphere.tif" -o "$dir/x.vtu" --background 0,1
expect_fail 1 "cannot open the file" "$dir/in/none.tif" -o "$dir/x.vtu"
expect_fail 1 "$dir/in/broken.tif" "$dir/in/broken.tif" -o "$dir/x.vtu"
expect_fail 1 "$dir/in/broken.tif" "$dir/in/broken.tif" -o "$dir/x.vtu" -q
expect_fail 1 "cannot" "$dir/in/sphere.tif" -o "$dir/no/such/folder/x.vtu"
[ "$(cd "$dir" && find . | sort | md5sum)" = "$snapshot" ] && ok || bad "a failing run left files behind"
printf 'old mesh\n' | cmp -s - "$dir/in/linked.vtk" && printf 'old stats\n' | cmp -s - "$dir/in/linked.json" && ok \
  || bad "a batch replaced an input"

echo "$passes passed, $fails failed"
[ "$fails" = 0 ]
