#!/usr/bin/env bash
# Mesh quality side by side: cogmesh (default: optimised for finite
# elements; --no-optimize: the raw Delaunay mesh; --delaunay: boundary-
# conforming Delaunay) and CGAL Mesh_3 with its defaults (perturb + exude,
# Debian's python3-pygalmesh through bench/pygalmesh_peer.py) on the same
# label volume, at sizes that give a similar number of tetrahedra:
#   bash bench/quality.sh [BUILD_DIR]
# Every figure of the table is computed from the tool's OUTPUT FILE by one
# checker, bench/meshstats.py (dihedral angles, the shares of cells under
# 10/15/20 and over 160 degrees, Gabriel interface and boundary facets, the
# local Delaunay test, per-label volumes); cogmesh's own report (--stats) is
# printed beside as a cross-check, never used for the comparison.
# Seconds: "whole" is the process (reading, meshing, cogmesh's quality
# report, writing; for CGAL the Python process), "mesh" is cogmesh's
# mesh_total without its quality report, and CGAL's generate_from_array.
# Volumes: the synthetic phantom 128^3 at spacing 1, and 128x128x59 at
# 0.6,0.6,1.3 (CT-like slices, about the same physical cube); the abdomen
# shape (liver, vessel tree, tumours, a capsule thinner than a slice) at
# 220x175x83, spacing 1.24,1.24,2.66.
# Cases: COG_QUALITY_CASES="name,shape,nx,ny,nz,sx,sy,sz,boundary-size,size,cgal-cell,cgal-facet,cgal-distance ..."
# Needs (Debian 12): python3-pygalmesh python3-meshio python3-scipy python3-numpy time.
# Measures only: no pass/fail.
set -euo pipefail
build=${1:-build}
cases=${COG_QUALITY_CASES:-"phantom-iso,phantom,128,128,128,1,1,1,2.5,16,3.5,2,0.5 phantom-ct,phantom,128,128,59,0.6,0.6,1.3,1.5,10,2.1,1.2,0.3"}
py=/usr/bin/python3
missing=()
[ -x /usr/bin/time ] || missing+=(time)
[ -x "$py" ] || missing+=(python3)
for m in pygalmesh:python3-pygalmesh meshio:python3-meshio scipy:python3-scipy numpy:python3-numpy; do
  "$py" -c "import ${m%%:*}" 2>/dev/null || missing+=("${m#*:}")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "quality.sh: missing Debian packages: ${missing[*]} (apt-get install ${missing[*]})" >&2
  exit 2
fi
here=$(cd "$(dirname "$0")" && pwd)
for x in cogmesh cogmesh-synth; do
  [ -x "$build/$x" ] || { echo "quality.sh: $build/$x not found: build first (see README.md) or name the build folder" >&2; exit 2; }
done
# The checker on closed-form cases first, so that its figures can be trusted.
"$py" "$here/meshstats.py" --self-test || exit 1
# The abdomen at half the CT resolution (same physical box as 440x350x165
# at 0.62,0.62,1.33), cogmesh at --size 6 --boundary-size 3 and CGAL at
# facet distance 1 / cell radius 4, the settings of a first clinical run.
if [ -z "${COG_QUALITY_CASES:-}" ] && "$build/cogmesh-synth" --list | grep -q '^abdomen '; then
  cases="$cases abdomen-ct,abdomen,220,175,83,1.24,1.24,2.66,3,6,4,3,1"
fi
work=$(mktemp -d "${TMPDIR:-/tmp}/cogmesh-bench-quality.XXXXXX")
trap 'rm -rf "$work"' EXIT

# One line per tool: name, seconds (whole, mesh), the checker's figures;
# for cogmesh a second line with its own report.
run_cogmesh() {  # tag options...
  local tag=$1; shift
  local t0 t1 rc=0
  t0=$(date +%s.%N)
  "$build/cogmesh" "$work/vol.raw" --dims "$nx,$ny,$nz" --type uint8 --spacing "$sx,$sy,$sz" \
      --boundary-size "$cb" --size "$cs" "$@" -o "$work/$tag.vtu" --stats "$work/$tag.json" -q \
      2> "$work/$tag.err" || rc=$?
  t1=$(date +%s.%N)
  if [ "$rc" -ne 0 ] || [ ! -s "$work/$tag.vtu" ]; then
    echo "quality.sh: cogmesh $* failed (exit $rc): $(cat "$work/$tag.err")" >&2
    return 1
  fi
  [ -s "$work/$tag.err" ] && sed "s/^/  note ($tag): /" "$work/$tag.err"
  "$py" - "$work/$tag.json" "$tag" "$t0" "$t1" <<'EOF' >> "$work/rows"
import json, sys
d = json.load(open(sys.argv[1]))
q, s, n = d["quality"], d["seconds"], d["cells"]
whole = float(sys.argv[4]) - float(sys.argv[3])
print(f"{sys.argv[2]} whole={whole:.2f} mesh={s['mesh_total'] - s['quality']:.2f}")
print(f"{sys.argv[2]}(own) tets={n} min_angle={q['min_angle']:.3f} max_angle={q['max_angle']:.3f} "
      f"under10={100 * q['angle_under_10'] / n:.3f} under15={100 * q['angle_under_15'] / n:.3f} "
      f"under20={100 * q['angle_under_20'] / n:.3f} over160={100 * q['angle_over_160'] / n:.3f} "
      f"boundary_facets={q['boundary_facets']} "
      f"gabriel={100 * q['gabriel_facets'] / max(q['boundary_facets'], 1):.3f} "
      f"non_delaunay={q['non_delaunay_facets']} rounding={q['non_delaunay_rounding']} "
      f"conform_left={d['conform']['left']}")
EOF
  # The checker's figures go on the tool's first line.
  local fig
  fig=$("$py" "$here/meshstats.py" "$work/$tag.vtu")
  sed -i "s|^$tag whole=\(.*\)\$|$tag whole=\1 $fig|" "$work/rows"
}

for c in $cases; do
  IFS=, read -r name shape nx ny nz sx sy sz cb cs pc pf pd <<< "$c"
  : > "$work/rows"
  "$build/cogmesh-synth" "$shape" --size "$nx,$ny,$nz" --spacing "$sx,$sy,$sz" -o "$work/vol.raw" > /dev/null
  echo "== $name: $shape ${nx}x${ny}x${nz}, spacing $sx,$sy,$sz | cogmesh --boundary-size $cb --size $cs | CGAL Mesh_3 max_cell_circumradius $pc max_radius_surface_delaunay_ball $pf max_facet_distance $pd, perturb + exude"
  run_cogmesh default
  run_cogmesh raw --no-optimize
  run_cogmesh delaunay --delaunay
  t0=$(date +%s.%N)
  "$py" "$here/pygalmesh_peer.py" "$work/vol.raw" "$nx" "$ny" "$nz" "$sx" "$sy" "$sz" \
      "$work/peer.bin" "$pc" "$pf" "$pd" "$work/cgal.mesh" > "$work/peer.out"
  t1=$(date +%s.%N)
  psec=$(sed -n 's/^seconds=\([0-9.]*\).*/\1/p' "$work/peer.out")
  echo "cgal whole=$(awk -v a="$t0" -v b="$t1" 'BEGIN {printf "%.2f", b - a}') mesh=$psec $("$py" "$here/meshstats.py" "$work/cgal.mesh")" >> "$work/rows"

  "$py" - "$work/rows" <<'EOF'
import sys
rows = {}
for line in open(sys.argv[1]):
    tag, *kv = line.split()
    rows[tag] = dict(x.split("=", 1) for x in kv)
cols = [("tets", "tets"), ("min_angle", "min deg"), ("max_angle", "max deg"), ("under10", "<10 %"),
        ("under15", "<15 %"), ("under20", "<20 %"), ("over160", ">160 %"), ("gabriel", "Gabriel %"),
        ("non_delaunay", "non-Del"), ("delaunay_undecided", "cosph."), ("whole", "whole s"), ("mesh", "mesh s")]
print(f"{'':16}" + "".join(f"{h:>10}" for _, h in cols))
names = {"default": "cogmesh", "raw": "--no-optimize", "delaunay": "--delaunay", "cgal": "CGAL Mesh_3"}
for tag in ("default", "raw", "delaunay", "cgal"):
    for t in (tag, tag + "(own)"):
        if t in rows:
            label = names[tag] if t == tag else "  own report"
            print(f"{label:16}" + "".join(f"{rows[t].get(k, ''):>10}" for k, _ in cols))
for tag in ("default", "raw", "delaunay"):
    r = rows[tag]
    if r["inverted"] != "0" or r["nonmanifold"] != "0":
        print(f"  {names[tag]}: {r['inverted']} inverted cells, {r['nonmanifold']} non-manifold facets")
    own = rows[tag + "(own)"]
    print(f"  {names[tag]}, own report: {own['non_delaunay']} non-Delaunay facets (exact, on the written "
          f"coordinates), {own['rounding']} of them rounding-size; {own['conform_left']} encroached facets left")
c = rows["cgal"]
print("  checker: non-Del = interior facets failing the local Delaunay test beyond the rounding bound, "
      "cosph. = within it (cospherical or nearly)")
for tag in ("default", "raw", "delaunay"):
    r = rows[tag]
    f = lambda k: float(r[k]) / float(c[k]) if float(c[k]) else float("nan")
    print(f"  {names[tag]} / CGAL: tets {f('tets'):.2f}, whole seconds {f('whole'):.2f}, meshing seconds "
          f"{f('mesh'):.2f}, min angle {f('min_angle'):.2f}, cells under 10 deg {f('under10'):.2f}, "
          f"Gabriel share {f('gabriel'):.2f}")
# Each label's volume, optimised against raw, in percent of the raw volume
# (the optimiser's bound is 0.05).
def volumes(r):
    return {k[7:]: float(x) for k, x in r.items() if k.startswith("volume_")}
a, b = volumes(rows["default"]), volumes(rows["raw"])
drift = max(abs(a.get(k, 0) - x) / x * 100 for k, x in b.items())
print(f"  label volumes, cogmesh default vs --no-optimize: largest change {drift:.4f} % of the label's volume "
      f"over {len(b)} labels")
print(f"  labels in the output: cogmesh {len(a)}, CGAL {len(volumes(c))}; volumes cogmesh "
      + " ".join(f"{k}:{x:.0f}" for k, x in a.items()) + " | CGAL "
      + " ".join(f"{k}:{x:.0f}" for k, x in volumes(c).items()))
EOF
done
