#!/usr/bin/env bash
# cogmesh --size-field FILE: a scalar image of desired maximal edge lengths.
# Fields are written here as float MetaImage by a few lines of NumPy, and
# one by cogmesh-synth --intensity. Checked through the executable:
#  - a field fine in the half x < 14 mm of a frameless TIFF stack (placed
#    voxel by voxel) gives more nodes than none, most of the added ones in
#    that half, and the stats file names the field with its minimum and
#    maximum; the report says so;
#  - scaling the field by 2 and 4 never gives more nodes;
#  - a field coarser than --size everywhere gives the mesh without it;
#  - with world frames (MetaImage labels), a field over part of the box is
#    reported as such, and one apart from the box is refused;
#  - refused with one sentence, a non-zero exit and no output: a frameless
#    field of other dimensions, one with values <= 0 (cogmesh-synth's
#    intensity phantom with a negative offset), a colour image, a second
#    --size-field, a field that does not fit the memory budget beside the
#    labels (from its header), and one whose values leave the mesh no room.
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
rm -rf "$dir" && mkdir -p "$dir"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }
num() { sed -n "s/.*\"$2\": \(-\{0,1\}[0-9.e+-]*\).*/\1/p" "$1" | head -1; }

# field OUT NX,NY,NZ SX,SY,SZ OX,OY,OZ EXPR: a float32 MetaImage whose voxel
# (i, j, k) holds EXPR of x, y, z (its centre, mm) as NumPy evaluates it.
field() {
  /usr/bin/python3 - "$@" <<'EOF' || bad "writing $1"
import sys
import numpy as np
out, n, sp, org, expr = sys.argv[1], *[tuple(float(v) for v in a.split(",")) for a in sys.argv[2:5]], sys.argv[5]
n = tuple(int(v) for v in n)
i, j, k = np.meshgrid(*[np.arange(m) for m in n], indexing="ij")
x, y, z = org[0] + i * sp[0], org[1] + j * sp[1], org[2] + k * sp[2]
v = np.broadcast_to(np.asarray(eval(expr, {"np": np, "x": x, "y": y, "z": z}), np.float64), n)
with open(out, "wb") as fh:
    fh.write(("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
              "TransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = %g %g %g\nElementSpacing = %g %g %g\n"
              "DimSize = %d %d %d\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n" % (org + sp + n)).encode())
    fh.write(v.astype("<f4").transpose(2, 1, 0).tobytes())
EOF
}

n=48,40,20 sp=0.6,0.6,1.3
"$bin/cogmesh-synth" phantom --size $n --spacing $sp -o "$dir/lab.tif" >/dev/null || bad "synth phantom"
field "$dir/half.mha" $n $sp 0,0,0 "np.where(x < 14, 0.8, 8.0)"
field "$dir/half2.mha" $n $sp 0,0,0 "np.where(x < 14, 1.6, 16.0)"
field "$dir/half4.mha" $n $sp 0,0,0 "np.where(x < 14, 3.2, 32.0)"
field "$dir/coarse.mha" $n $sp 0,0,0 "50.0"

# Vertices of a .vtu mesh left and right of x = 14, read back with VTK.
halves() {
  /usr/bin/python3 - "$1" <<'EOF'
import sys
import vtk
from vtk.util.numpy_support import vtk_to_numpy
r = vtk.vtkXMLUnstructuredGridReader()
r.SetFileName(sys.argv[1])
r.Update()
x = vtk_to_numpy(r.GetOutput().GetPoints().GetData())[:, 0]
print((x < 14).sum(), (x >= 14).sum())
EOF
}

"$bin/cogmesh" "$dir/lab.tif" -o "$dir/none.vtu" --size 8 --stats "$dir/none.json" -q || bad "no field"
out=$("$bin/cogmesh" "$dir/lab.tif" -o "$dir/half.vtu" --size 8 --size-field "$dir/half.mha" \
  --stats "$dir/half.json" 2>&1) || bad "--size-field half.mha: $out"
echo "$out" | grep -q "size field .*half.mha: edge lengths 0.8 to 8$" && ok || bad "report: $out"
grep -q '"size_field": {"file": ".*half.mha", "min": 0.80000001192092896, "max": 8}' "$dir/half.json" && ok \
  || bad "stats: $(grep size_field "$dir/half.json")"
grep -q '"size_field": null' "$dir/none.json" && ok || bad "stats without a field: $(grep size_field "$dir/none.json")"
n0=$(num "$dir/none.json" nodes) n1=$(num "$dir/half.json" nodes)
read -r l0 r0 < <(halves "$dir/none.vtu")
read -r l1 r1 < <(halves "$dir/half.vtu")
echo "nodes: none $n0 ($l0 | $r0), half.mha $n1 ($l1 | $r1)"
[ "$n1" -gt $((n0 + n0 / 4)) ] && ok || bad "the fine half added too few nodes: $n0 -> $n1"
[ $((l1 - l0)) -gt $((4 * (r1 - r0))) ] && ok || bad "nodes added left $((l1 - l0)), right $((r1 - r0))"

# Scaled up, never more nodes.
prev=$n1
for s in 2 4; do
  "$bin/cogmesh" "$dir/lab.tif" -o "$dir/s.vtu" --size 8 --size-field "$dir/half$s.mha" --stats "$dir/s.json" -q \
    || bad "half$s.mha"
  k=$(num "$dir/s.json" nodes)
  echo "nodes: field x $s: $k"
  [ "$k" -le "$prev" ] && ok || bad "field x $s gives $k nodes, more than $prev"
  prev=$k
done
[ "$prev" -lt "$n1" ] && ok || bad "scaling the field by 4 left $n1 nodes"

# A field coarser than --size everywhere changes nothing.
"$bin/cogmesh" "$dir/lab.tif" -o "$dir/coarse.vtu" --size 8 --size-field "$dir/coarse.mha" --stats "$dir/c.json" -q \
  || bad "coarse.mha"
[ "$(num "$dir/c.json" nodes)" = "$n0" ] && [ "$(num "$dir/c.json" cells)" = "$(num "$dir/none.json" cells)" ] && ok \
  || bad "a field coarser than --size: $(num "$dir/c.json" nodes) nodes, $n0 without"

# World frames: MetaImage labels (LPS), fields placed by coordinates.
"$bin/cogmesh-synth" phantom --size $n --spacing $sp --format mha -o "$dir/lab.mha" >/dev/null || bad "synth mha"
field "$dir/part.mha" 20,40,20 $sp 0,0,0 "1.0"
out=$("$bin/cogmesh" "$dir/lab.mha" -o "$dir/part.vtu" --size 8 --size-field "$dir/part.mha" 2>&1) \
  || bad "part.mha: $out"
echo "$out" | grep -q "part.mha: edge lengths 1 to 1, over part of the labels' box only" && ok || bad "part: $out"

# refused ARGS... -- WORDS...: fails, no output, one line naming each word.
refused() {
  local args=() words=()
  while [ "$1" != -- ]; do args+=("$1"); shift; done
  shift
  words=("$@")
  rm -f "$dir/r.vtu"
  local err
  err=$("$bin/cogmesh" "${args[@]}" -o "$dir/r.vtu" -q 2>&1)
  local rc=$?
  [ $rc != 0 ] && [ ! -e "$dir/r.vtu" ] && [ "$(echo "$err" | wc -l)" = 1 ] && ok \
    || { bad "${args[*]}: exit $rc, '$err'"; return; }
  for w in "${words[@]}"; do
    echo "$err" | grep -qF -- "$w" && ok || bad "${args[*]}: '$err' lacks '$w'"
  done
}
field "$dir/apart.mha" 20,40,20 $sp 100,0,0 "1.0"
refused "$dir/lab.mha" --size-field "$dir/apart.mha" -- "apart.mha: expected a size field overlapping the labels"
field "$dir/small.mha" 47,40,20 $sp 0,0,0 "1.0"
refused "$dir/lab.tif" --size-field "$dir/small.mha" -- "small.mha" "expected 48 x 40 x 20 voxels" "found 47 x 40 x 20"
field "$dir/zero.mha" $n $sp 0,0,0 "np.where((x > 3) & (y > 4), 2.0, 0.0)"
refused "$dir/lab.tif" --size-field "$dir/zero.mha" -- "zero.mha: expected edge lengths greater than 0" \
  "found 0 at voxel (0, 0, 0)"
"$bin/cogmesh-synth" --intensity --intensity-offset -500 --size $n --spacing $sp --format mha -o "$dir/ct.mha" \
  >/dev/null || bad "synth intensity"
refused "$dir/lab.tif" --size-field "$dir/ct.mha" -- "ct.mha: expected edge lengths greater than 0" "found -500"
/usr/bin/python3 -c "
import numpy as np, tifffile
tifffile.imwrite('$dir/rgb.tif', np.zeros((20, 40, 48, 3), np.uint8), photometric='rgb')" || bad "writing rgb.tif"
refused "$dir/lab.tif" --size-field "$dir/rgb.tif" -- "rgb.tif" "colour"
# The memory budget: a field (2 million voxels, by world coordinates) that
# cannot fit beside the labels is refused from its header; with room to
# read it, its values still count, and the mesher's estimate no longer fits.
field "$dir/big.mha" 160,160,80 0.2,0.2,0.4 0,0,0 "2.0"
"$bin/cogmesh" "$dir/lab.mha" -o "$dir/m.vtu" --size 8 --max-memory 12 -q && ok || bad "--max-memory 12 without a field"
refused "$dir/lab.mha" --size 8 --max-memory 12 --size-field "$dir/big.mha" -- "big.mha: 160 x 160 x 80" \
  "more than the memory budget"
refused "$dir/lab.mha" --size 8 --max-memory 16 --size-field "$dir/big.mha" -- "mesher: these sizes would make" \
  "more than the memory budget"
"$bin/cogmesh" "$dir/lab.mha" -o "$dir/m.vtu" --size 8 --max-memory 40 --size-field "$dir/big.mha" -q && ok \
  || bad "--max-memory 40 with big.mha"
err=$("$bin/cogmesh" "$dir/lab.tif" -o "$dir/r.vtu" --size-field "$dir/half.mha" --size-field "$dir/coarse.mha" 2>&1)
[ $? = 2 ] && echo "$err" | grep -q -- "--size-field: expected one size field" && ok || bad "two fields: '$err'"

echo "$passes passed, $fails failed"
[ $fails = 0 ]
