#!/usr/bin/env bash
# cogmesh OLD.vtu|.vtk|.msh -o NEW: a mesh as the geometry (COG §2.6).
# data-synth volumes meshed to .vtu and .msh are remeshed; per-label
# volumes computed here from the output .msh files (plain Python) agree
# with cogmesh info and stay within the approximation of the input's; the
# .vtu and .msh inputs give the same mesh; 2D too; point data carried over
# by --sample OLD.vtu:NAME (values inside the old range, the same from
# .vtu and .msh); corrupt, truncated and foreign inputs refused with one
# sentence, exit 1, no output.
set -u
bin=${COG_BIN:?COG_BIN must point at the build folder}
dir=${COG_SCRATCH:-$(mktemp -d)}
rm -rf "$dir" && mkdir -p "$dir"
fails=0
passes=0
ok() { passes=$((passes + 1)); }
bad() { echo "FAIL: $*"; fails=$((fails + 1)); }

# Per-label volumes (2D: areas) of the cells of a Gmsh 4.1 or 2.2 ASCII file,
# and the range of a $NodeData, computed without cogmesh.
cat > "$dir/msh_volumes.py" <<'EOF'
import sys

def read(path):
    tok = open(path).read().split('\n')
    i = 0
    nodes, cells, data, ver, names = {}, [], {}, None, {}
    ent = {}
    while i < len(tok):
        line = tok[i].strip()
        i += 1
        if line == '$MeshFormat':
            ver = tok[i].split()[0]
            i += 1
        elif line == '$PhysicalNames':
            n = int(tok[i]); i += 1
            for k in range(n):
                d, t, nm = tok[i].split(None, 2); i += 1
                names[(int(d), int(t))] = nm.strip('"')
        elif line == '$Entities' and ver.startswith('4'):
            counts = [int(x) for x in tok[i].split()]; i += 1
            for d in range(4):
                for k in range(counts[d]):
                    f = tok[i].split(); i += 1
                    np_at = 4 if d == 0 else 7
                    nphys = int(f[np_at])
                    ent[(d, int(f[0]))] = int(f[np_at + 1]) if nphys else int(f[0])
        elif line == '$Nodes':
            if ver.startswith('2'):
                n = int(tok[i]); i += 1
                for k in range(n):
                    f = tok[i].split(); i += 1
                    nodes[int(f[0])] = tuple(float(x) for x in f[1:4])
            else:
                nb = int(tok[i].split()[0]); i += 1
                for b in range(nb):
                    f = tok[i].split(); i += 1
                    k = int(f[3])
                    tags = [int(tok[i + j]) for j in range(k)]; i += k
                    for j in range(k):
                        nodes[tags[j]] = tuple(float(x) for x in tok[i + j].split()[:3])
                    i += k
        elif line == '$Elements':
            if ver.startswith('2'):
                n = int(tok[i]); i += 1
                for k in range(n):
                    f = [int(x) for x in tok[i].split()]; i += 1
                    typ, nt = f[1], f[2]
                    if typ in (2, 4):
                        cells.append((typ, f[3], (f[1] == 4 and 3) or 2, f[3 + nt:]))
            else:
                nb = int(tok[i].split()[0]); i += 1
                for b in range(nb):
                    d, et, typ, k = [int(x) for x in tok[i].split()]; i += 1
                    for j in range(k):
                        f = [int(x) for x in tok[i + j].split()]
                        if typ in (2, 4):
                            cells.append((typ, ent.get((d, et), et), d, f[1:]))
                    i += k
        elif line == '$NodeData':
            ns = int(tok[i]); name = tok[i + 1].strip('"'); i += 1 + ns
            nr = int(tok[i]); i += 1 + nr
            ni = int(tok[i]); ints = [int(tok[i + 1 + j]) for j in range(ni)]; i += 1 + ni
            vals = []
            for j in range(ints[2]):
                vals.append(float(tok[i + j].split()[1]))
            i += ints[2]
            data[name] = vals
    top = 4 if any(c[0] == 4 for c in cells) else 2
    area = {}
    for typ, tag, d, v in cells:
        if typ != 2 or top != 4:
            continue
        nm = names.get((d, tag), '')
        p = [nodes[t] for t in v]
        a = [p[1][k] - p[0][k] for k in range(3)]
        b = [p[2][k] - p[0][k] for k in range(3)]
        c = [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
        w = 0.5 * (c[0] ** 2 + c[1] ** 2 + c[2] ** 2) ** 0.5
        f = nm.split('_')
        labs = [int(f[1]), int(f[2])] if f[0] == 'face' else [int(f[1])] if f[0] == 'boundary' else []
        for lab in labs:
            area[lab] = area.get(lab, 0) + w
    vol = {}
    for typ, tag, d, v in cells:
        if typ != top:
            continue
        nm = names.get((d, tag), '')
        lab = int(nm[6:]) if nm.startswith('label_') and nm[6:].lstrip('-').isdigit() else tag
        p = [nodes[t] for t in v]
        if top == 4:
            a = [p[1][k] - p[0][k] for k in range(3)]
            b = [p[2][k] - p[0][k] for k in range(3)]
            c = [p[3][k] - p[0][k] for k in range(3)]
            det = a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) + a[2] * (b[0] * c[1] - b[1] * c[0])
            w = abs(det) / 6
        else:
            w = abs((p[1][0] - p[0][0]) * (p[2][1] - p[0][1]) - (p[1][1] - p[0][1]) * (p[2][0] - p[0][0])) / 2
        vol[lab] = vol.get(lab, 0) + w
    return vol, data, area

vol, data, area = read(sys.argv[1])
if len(sys.argv) > 2 and sys.argv[2] == '--areas':
    for lab in sorted(area):
        print(lab, repr(area[lab]))
elif len(sys.argv) > 2:
    v = data.get(sys.argv[2])
    if v is None:
        sys.exit(1)
    print(len(v), min(v), max(v))
else:
    for lab in sorted(vol):
        print(lab, repr(vol[lab]))
EOF
py() { /usr/bin/python3 "$dir/msh_volumes.py" "$@"; }
# Volumes of `cogmesh info MESH --json`, as "label volume" lines.
info_volumes() {
  "$bin/cogmesh" info "$1" --json | sed -n 's/.*{"label": \(-\{0,1\}[0-9]*\), "cells": [0-9]*, "volume": \([^,]*\),.*/\1 \2/p'
}
# Compares two "label volume" lists: same labels, |a - b| <= rel * b.
compare() {
  /usr/bin/python3 - "$1" "$2" "$3" <<'EOF'
import sys
a = dict(l.split() for l in open(sys.argv[1]) if l.strip())
b = dict(l.split() for l in open(sys.argv[2]) if l.strip())
rel = float(sys.argv[3])
if sorted(a) != sorted(b):
    print("labels differ:", sorted(a), sorted(b)); sys.exit(1)
for k in a:
    x, y = float(a[k]), float(b[k])
    if abs(x - y) > rel * abs(y):
        print("label", k, x, "against", y); sys.exit(1)
EOF
}

"$bin/cogmesh-synth" shells --size 32,30,28 --spacing 1,1,1.5 -o "$dir/shells.nii" >/dev/null || bad "synth shells"
"$bin/cogmesh-synth" --intensity --size 32,30,28 --spacing 1,1,1.5 -o "$dir/ct.nii" >/dev/null || bad "synth intensity"
"$bin/cogmesh" "$dir/shells.nii" -o "$dir/a.vtu" --sample "$dir/ct.nii:ct" -q || bad "mesh to vtu"
"$bin/cogmesh" "$dir/shells.nii" -o "$dir/a.msh" --sample "$dir/ct.nii:ct" -q || bad "mesh to msh"
"$bin/cogmesh" "$dir/shells.nii" -o "$dir/a2.msh" --format msh2 -q || bad "mesh to msh2"

# The input mesh's own volumes, three ways: read by cogmesh from .vtu and
# from .msh, and summed here from the .msh.
info_volumes "$dir/a.vtu" > "$dir/a_info_vtu.txt"
info_volumes "$dir/a.msh" > "$dir/a_info_msh.txt"
py "$dir/a.msh" > "$dir/a_py.txt"
[ "$(wc -l < "$dir/a_py.txt")" = 3 ] && ok || bad "a.msh: expected 3 labels, found $(cat "$dir/a_py.txt")"
compare "$dir/a_info_msh.txt" "$dir/a_py.txt" 1e-12 && ok || bad "cogmesh info a.msh against the volumes summed here"
compare "$dir/a_info_vtu.txt" "$dir/a_py.txt" 1e-5 && ok || bad "cogmesh info a.vtu against a.msh"

# Remesh each input: the report names the input mesh; outputs of .vtu and
# .msh inputs are the same mesh; volumes within the approximation (a few
# per cent for these labels, whose boundaries are about a tenth of their
# volume over the interface size).
out=$("$bin/cogmesh" "$dir/a.vtu" -o "$dir/r_vtu.msh" --stats "$dir/r_vtu.json") || bad "remesh a.vtu failed"
echo "$out" | grep -q "input mesh: [0-9]* tetrahedra" && ok || bad "report does not describe the input mesh"
grep -q '"input_mesh": {"cells": [1-9]' "$dir/r_vtu.json" && ok || bad "stats without input_mesh"
grep -q '"input_volume": ' "$dir/r_vtu.json" && ok || bad "stats without input_volume"
"$bin/cogmesh" "$dir/a.msh" -o "$dir/r_msh.msh" -q || bad "remesh a.msh failed"
"$bin/cogmesh" "$dir/a2.msh" -o "$dir/r_msh2.msh" -q || bad "remesh a2.msh failed"
"$bin/cogmesh" "$dir/a.msh" -o "$dir/r_msh.vtu" -q || bad "remesh a.msh to vtu failed"
cmp -s "$dir/r_msh.msh" "$dir/r_msh2.msh" && ok || bad "msh 4.1 and 2.2 inputs give different meshes"
py "$dir/r_vtu.msh" > "$dir/r_vtu_py.txt"
py "$dir/r_msh.msh" > "$dir/r_msh_py.txt"
# .vtu stores float32 points: the same mesh up to that rounding.
compare "$dir/r_vtu_py.txt" "$dir/r_msh_py.txt" 1e-4 && ok || bad "vtu and msh inputs remesh differently"
# Within the approximation: a label's volume moves by at most its boundary
# area times the approximation distance the remeshing used.
py "$dir/a.msh" --areas > "$dir/a_areas.txt"
dist=$(sed -n 's/^  "distance": \(.*\),$/\1/p' "$dir/r_vtu.json")
/usr/bin/python3 - "$dir/r_msh_py.txt" "$dir/a_py.txt" "$dir/a_areas.txt" "$dist" <<'EOF' && ok || bad "remeshed volumes off the input's by more than area x distance ($dist)"
import sys
r, a, s = [dict(l.split() for l in open(f) if l.strip()) for f in sys.argv[1:4]]
d = float(sys.argv[4])
bad = [k for k in a if not (d > 0 and abs(float(r[k]) - float(a[k])) <= float(s[k]) * d)]
for k in bad:
    print("label", k, r.get(k), "against", a[k], "bound", float(s.get(k, 0)) * d)
sys.exit(1 if bad or sorted(r) != sorted(a) else 0)
EOF
info_volumes "$dir/r_msh.vtu" > "$dir/r_msh_vtu_info.txt"
compare "$dir/r_msh_vtu_info.txt" "$dir/r_msh_py.txt" 1e-5 && ok || bad "remeshed .vtu and .msh differ"
# Remeshing is deterministic.
"$bin/cogmesh" "$dir/a.msh" -o "$dir/r_again.msh" -q && cmp -s "$dir/r_msh.msh" "$dir/r_again.msh" && ok \
  || bad "remeshing twice differs"
# A legacy .vtk input.
"$bin/cogmesh" "$dir/shells.nii" -o "$dir/a.vtk" -q && "$bin/cogmesh" "$dir/a.vtk" -o "$dir/r_vtk.msh" -q && ok \
  || bad "vtk input"
py "$dir/r_vtk.msh" > "$dir/r_vtk_py.txt"
compare "$dir/r_vtk_py.txt" "$dir/r_msh_py.txt" 1e-4 && ok || bad "vtk input remeshes differently"

# 2D: a profile's triangles remeshed, areas kept.
"$bin/cogmesh-synth" profile --size 90,50 -o "$dir/prof.png" >/dev/null || bad "synth profile"
"$bin/cogmesh" "$dir/prof.png" --palette "$dir/prof.png.palette" -o "$dir/prof.msh" -q || bad "mesh profile"
"$bin/cogmesh" "$dir/prof.msh" -o "$dir/prof_re.msh" -q || bad "remesh profile"
py "$dir/prof.msh" > "$dir/prof_py.txt"
py "$dir/prof_re.msh" > "$dir/prof_re_py.txt"
[ "$(wc -l < "$dir/prof_py.txt")" -ge 4 ] && ok || bad "profile: too few labels"
compare "$dir/prof_re_py.txt" "$dir/prof_py.txt" 0.01 && ok || bad "remeshed profile areas off by more than 1 %"
"$bin/cogmesh" "$dir/prof.msh" -o "$dir/prof.stl" 2> "$dir/err.txt"
[ $? -eq 1 ] && grep -q "expected a 3D input" "$dir/err.txt" && [ ! -e "$dir/prof.stl" ] && ok || bad "2D mesh to stl not refused"

# --sample OLD:NAME: point data of the old mesh on the new vertices,
# barycentric, so inside the old values' range; from .vtu and .msh alike.
"$bin/cogmesh" "$dir/a.vtu" -o "$dir/s_vtu.msh" --sample "$dir/a.vtu:ct" -q || bad "sample from vtu failed"
"$bin/cogmesh" "$dir/a.msh" -o "$dir/s_msh.msh" --sample "$dir/a.msh:ct" -q || bad "sample from msh failed"
old=$(py "$dir/a.msh" ct) || bad "a.msh has no point data ct"
new=$(py "$dir/s_msh.msh" ct) || bad "s_msh.msh has no point data ct"
newv=$(py "$dir/s_vtu.msh" ct) || bad "s_vtu.msh has no point data ct"
/usr/bin/python3 -c "
import sys
o, n, m = [list(map(float, s.split())) for s in sys.argv[1:4]]
ok = n[1] >= o[1] - 1e-9 * abs(o[1]) and n[2] <= o[2] + 1e-9 * abs(o[2]) and n[2] > n[1]
ok = ok and abs(n[1] - m[1]) <= 1e-4 * (1 + abs(n[1])) and abs(n[2] - m[2]) <= 1e-4 * (1 + abs(n[2]))
sys.exit(0 if ok else 1)" "$old" "$new" "$newv" && ok || bad "sampled ct out of the old range or differing: old $old, new $new, from vtu $newv"
# A sample mesh's point array by default when it has only one; the chain
# of remeshes keeps it.
"$bin/cogmesh" "$dir/s_msh.msh" -o "$dir/s2.vtu" --sample "$dir/s_msh.msh" -q && ok || bad "default point array"
"$bin/cogmesh" info "$dir/s2.vtu" | grep -q "point data s_msh" && ok || bad "s2.vtu lacks point data s_msh"
# Refusals: one sentence, exit 1, no output.
refused() {
  local what=$1 phrase=$2 outp=$3
  shift 3
  "$bin/cogmesh" "$@" > /dev/null 2> "$dir/err.txt"
  local rc=$?
  if [ $rc -eq 1 ] && [ "$(wc -l < "$dir/err.txt")" = 1 ] && grep -q -- "$phrase" "$dir/err.txt" && [ ! -e "$outp" ]; then
    ok
  else
    bad "$what: exit $rc, $(cat "$dir/err.txt")"
  fi
}
refused "missing point array" 'expected point data "nope"' "$dir/x1.vtu" "$dir/a.vtu" -o "$dir/x1.vtu" --sample "$dir/a.vtu:nope"
refused "image sample onto a mesh input" "expected a mesh" "$dir/x2.vtu" "$dir/a.vtu" -o "$dir/x2.vtu" --sample "$dir/ct.nii:ct"
refused "missing label array" 'expected a cell array "material"' "$dir/x3.msh" "$dir/a.vtu" -o "$dir/x3.msh" --label-array material
size=$(stat -c %s "$dir/a.msh")
head -c $((size / 2)) "$dir/a.msh" > "$dir/cut.msh"
refused "truncated msh" "cut.msh: expected" "$dir/x4.vtu" "$dir/cut.msh" -o "$dir/x4.vtu"
sed 's/^\$EndNodes$/$EndNode/' "$dir/a.msh" > "$dir/corrupt.msh"
refused "corrupt msh" 'corrupt.msh: expected \$EndNodes' "$dir/x5.vtu" "$dir/corrupt.msh" -o "$dir/x5.vtu"
printf 'not xml\n' > "$dir/text.vtu"
refused "text vtu" "expected a VTK XML" "$dir/x6.msh" "$dir/text.vtu" -o "$dir/x6.msh"
printf '$MeshFormat\n4.1 1 8\n$EndMeshFormat\n' > "$dir/bin.msh"
refused "binary msh" "binary" "$dir/x7.vtu" "$dir/bin.msh" -o "$dir/x7.vtu"
refused "world frame of a mesh" "carries none" "$dir/x8.vtu" "$dir/a.msh" -o "$dir/x8.vtu" --world ras
refused "islands of a mesh" "expected a label image for --min-island" "$dir/x9.vtu" "$dir/a.vtu" -o "$dir/x9.vtu" --min-island 5
refused "threshold of a mesh" "expected a label image for --threshold" "$dir/x11.vtu" "$dir/a.vtu" -o "$dir/x11.vtu" --threshold 2
refused "size field on a mesh" "expected a label image to place the size field" "$dir/x10.vtu" "$dir/a.msh" -o "$dir/x10.vtu" --size-field "$dir/ct.nii"
"$bin/cogmesh" info "$dir/a.vtu" --min-island 5 > /dev/null 2> "$dir/err.txt"
[ $? -eq 1 ] && grep -q "expected a label image for --min-island" "$dir/err.txt" && ok || bad "info of a mesh with --min-island: $(cat "$dir/err.txt")"
"$bin/cogmesh" info "$dir/cut.msh" > /dev/null 2> "$dir/err.txt"
[ $? -eq 1 ] && grep -q "cut.msh: expected" "$dir/err.txt" && ok || bad "info of a truncated msh: $(cat "$dir/err.txt")"

echo "$passes passed, $fails failed"
[ $fails -eq 0 ]
