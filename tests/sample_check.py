"""cogmesh --sample: scalar images sampled onto the mesh (COG §2.5), read
back with the readers users have (VTK for .vtu and legacy .vtk, the Gmsh
Python API for .msh 4.1 and 2.2).

Fixtures, written here with nibabel, tifffile and by hand (MetaImage):
 - labels: a ball (label 2) in a box (label 1) on an anisotropic grid with
   an origin, NIfTI (RAS);
 - a linear field f = 10 + 2x - 3y + 0.5z, whose voxel values are exact in
   float32: trilinear interpolation reproduces it at every vertex up to
   rounding, on the label grid, on a finer shifted grid and, written as
   MetaImage in LPS, after the change of frame;
 - a field constant per label (100 * label): every cell must hold exactly
   the value of its own label (values jump across the interface), and the
   vertices of the interface the value half-way, 150 (the interface is the
   0.5 level of the trilinear indicator, which is what the interpolated
   field is at 150);
 - refusals: a frameless image of other dimensions, a colour image, a
   missing file and a geometry-only output, each with one sentence, a
   non-zero exit and no output file.
And a 2D profile (PNG labels, float TIFF values): the same properties on
triangles.
"""
import json
import os
import subprocess
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from foreign_common import COGMESH, require, scratch  # noqa: E402

nib, tifffile, vtk, gmsh = require(
    ["nibabel", "tifffile", "vtk", "gmsh"],
    ["python3-nibabel", "python3-tifffile", "python3-vtk9", "python3-gmsh"])
from vtk.util.numpy_support import vtk_to_numpy  # noqa: E402

D = scratch("cli_sample")
failures = []


def check(ok, what):
    if not ok:
        failures.append(what)
        print("FAIL:", what)


def linear(x, y, z):
    return 10 + 2 * x - 3 * y + 0.5 * z


N = (20, 18, 16)
SP = (1.0, 1.5, 2.0)
ORG = (-5.0, 3.0, 10.0)


def coords(n, sp, org):
    i, j, k = np.meshgrid(*[np.arange(m) for m in n], indexing="ij")
    return org[0] + i * sp[0], org[1] + j * sp[1], org[2] + k * sp[2]


def affine(sp, org):
    a = np.diag(list(sp) + [1.0])
    a[:3, 3] = org
    return a


x, y, z = coords(N, SP, ORG)
c = [ORG[d] + (N[d] - 1) * SP[d] / 2 for d in range(3)]
lab = np.where(np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2 + (z - c[2]) ** 2) < 6, 2, 1).astype(np.uint8)
nib.save(nib.Nifti1Image(lab, affine(SP, ORG)), os.path.join(D, "lab.nii"))
nib.save(nib.Nifti1Image(linear(x, y, z).astype(np.float32), affine(SP, ORG)), os.path.join(D, "lin.nii"))
nib.save(nib.Nifti1Image((100.0 * lab).astype(np.float32), affine(SP, ORG)), os.path.join(D, "const.nii"))
# A finer grid beyond the labels' box on every side, shifted.
FN, FSP, FORG = (50, 45, 40), (0.5, 0.75, 1.0), (-7.0, 1.0, 7.5)
fx, fy, fz = coords(FN, FSP, FORG)
nib.save(nib.Nifti1Image(linear(fx, fy, fz).astype(np.float32), affine(FSP, FORG)), os.path.join(D, "fine.nii.gz"))
# The same field in LPS: the voxel at LPS (X, Y, Z) is RAS (-X, -Y, Z) and
# holds f(-X, -Y, Z). MetaImage (ITK's world is LPS) with identity axes.
LORG = (-16.0, -35.0, 8.0)
lx, ly, lz = coords(FN, FSP, LORG)
with open(os.path.join(D, "lps.mha"), "wb") as fh:
    fh.write(("ObjectType = Image\nNDims = 3\nBinaryData = True\nBinaryDataByteOrderMSB = False\n"
              "TransformMatrix = 1 0 0 0 1 0 0 0 1\nOffset = %g %g %g\nElementSpacing = %g %g %g\n"
              "DimSize = %d %d %d\nElementType = MET_FLOAT\nElementDataFile = LOCAL\n"
              % (LORG + FSP + FN)).encode())
    fh.write(linear(-lx, -ly, lz).astype("<f4").transpose(2, 1, 0).tobytes())
# Frameless float TIFF stacks (pages = z): one on the label grid, one not.
tifffile.imwrite(os.path.join(D, "lin.tif"), linear(x, y, z).astype(np.float32).transpose(2, 1, 0),
                 photometric="minisblack")
tifffile.imwrite(os.path.join(D, "small.tif"), np.zeros((6, 5, 7), np.float32), photometric="minisblack")
tifffile.imwrite(os.path.join(D, "rgb.tif"), np.zeros((8, 9, 3), np.uint8), photometric="rgb")


def run(args, expect_ok=True):
    p = subprocess.run([COGMESH] + args, capture_output=True, text=True)
    if expect_ok and p.returncode != 0:
        print(p.stderr)
    return p


def read_vtk(path):
    r = vtk.vtkXMLUnstructuredGridReader() if path.endswith(".vtu") else vtk.vtkUnstructuredGridReader()
    r.SetFileName(path)
    if not path.endswith(".vtu"):
        r.ReadAllScalarsOn()
    r.Update()
    g = r.GetOutput()
    pts = vtk_to_numpy(g.GetPoints().GetData()).astype(float)
    pd = {g.GetPointData().GetArrayName(i): vtk_to_numpy(g.GetPointData().GetArray(i))
          for i in range(g.GetPointData().GetNumberOfArrays())}
    cd = {g.GetCellData().GetArrayName(i): vtk_to_numpy(g.GetCellData().GetArray(i))
          for i in range(g.GetCellData().GetNumberOfArrays())}
    conn = [[g.GetCell(i).GetPointId(k) for k in range(g.GetCell(i).GetNumberOfPoints())]
            for i in range(g.GetNumberOfCells())]
    return pts, pd, cd, conn


def interface_vertices(cd, conn, a, b, dim):
    v = set()
    for i, ids in enumerate(conn):
        if cd["dimension"][i] == dim - 1 and {cd["label"][i], cd["label_beyond"][i]} == {a, b}:
            v.update(ids)
    return np.array(sorted(v), dtype=int)


def check_fields(tag, pts, point, cell, labels, iface, const_point, lin_name="lin"):
    f = linear(pts[:, 0], pts[:, 1], pts[:, 2])
    err = np.abs(point[lin_name] - f).max()
    check(err < 1e-9, "%s: linear field reproduced at every vertex (max error %g)" % (tag, err))
    cerr = np.abs(cell["const"] - 100.0 * labels).max()
    check(cerr < 1e-9, "%s: every cell holds 100 x its own label (max deviation %g)" % (tag, cerr))
    d = const_point[iface]
    check(len(iface) > 20 and np.all(d > 100) and np.all(d < 200),
          "%s: %d interface vertices between the labels' values 100 and 200" % (tag, len(iface)))
    check(np.abs(d - 150).max() < 1e-6, "%s: interface vertices at the half-way value 150 (max deviation %g)"
          % (tag, np.abs(d - 150).max() if len(d) else -1))


# ---- vtu: same grid (NIfTI), TIFF voxel by voxel, finer grid, LPS -------
out = os.path.join(D, "m.vtu")
p = run([os.path.join(D, "lab.nii"), "--background", "0", "-o", out,
         "--sample", os.path.join(D, "lin.nii"), "--sample", os.path.join(D, "const.nii"),
         "--sample", os.path.join(D, "lin.tif") + ":tif", "--sample", os.path.join(D, "fine.nii.gz"),
         "--sample", os.path.join(D, "lps.mha"), "--stats", os.path.join(D, "m.json")])
check(p.returncode == 0, "vtu: cogmesh with five --sample succeeded")
if p.returncode == 0:
    pts, pd, cd, conn = read_vtk(out)
    ncell = int(np.sum(cd["dimension"] == 3))
    # The stats list the samples in order, each cell counted by one rule.
    with open(os.path.join(D, "m.json")) as f:
        sm = json.load(f)["samples"]
    check([x["name"] for x in sm] == ["lin", "const", "tif", "fine", "lps"] and
          all(x["from"] == "image" for x in sm), "stats: the five samples by name, from images")
    check(all(x["cells_mean"] + x["cells_corner"] + x["cells_near"] + x["cells_free"] == ncell and
              x["vertices_outside"] >= 0 for x in sm),
          "stats: each sample's cells counted once by the per-region rules (%d cells)" % ncell)
    vol = cd["dimension"] == 3
    for name in ["lin", "const", "tif", "fine", "lps"]:
        check(name in pd and pd[name].dtype == np.float64, "vtu: Float64 point array %s" % name)
        check(name in cd and cd[name].dtype == np.float64, "vtu: Float64 cell array %s" % name)
    iface = interface_vertices(cd, conn, 1, 2, 3)
    cells = {k: v[vol] for k, v in cd.items()}
    check_fields("vtu", pts, pd, cells, cells["label"], iface, pd["const"])
    for name in ["tif", "fine", "lps"]:
        e = np.abs(pd[name] - linear(pts[:, 0], pts[:, 1], pts[:, 2])).max()
        check(e < 1e-9, "vtu: %s (placed %s) reproduces the linear field (max error %g)"
              % (name, {"tif": "voxel by voxel", "fine": "by world coordinates",
                        "lps": "from LPS"}[name], e))
    check(np.all(np.isnan(cd["const"][~vol])), "vtu: boundary facets carry NaN as cell data")
    check(np.abs(cd["tif"][vol] - cd["lin"][vol]).max() < 1e-9,
          "vtu: the TIFF on the label grid gives the cell data of the NIfTI")

# ---- legacy vtk ----------------------------------------------------------
out = os.path.join(D, "m.vtk")
p = run([os.path.join(D, "lab.nii"), "--background", "0", "-o", out,
         "--sample", os.path.join(D, "lin.nii"), "--sample", os.path.join(D, "const.nii")])
check(p.returncode == 0, "vtk: cogmesh succeeded")
if p.returncode == 0:
    pts, pd, cd, conn = read_vtk(out)
    vol = cd["dimension"] == 3
    cells = {k: v[vol] for k, v in cd.items()}
    check_fields("vtk", pts, pd, cells, cells["label"], interface_vertices(cd, conn, 1, 2, 3), pd["const"])

# ---- msh 4.1 and 2.2 through the Gmsh API -------------------------------
# (meshio 5.0's 2.2 reader splits $ElementData wrongly, so Gmsh reads both.)
def read_msh(path):
    gmsh.initialize(["-noenv"])
    gmsh.option.setNumber("General.Terminal", 0)
    gmsh.open(path)
    tags, xyz, _ = gmsh.model.mesh.getNodes()
    pts = np.zeros((int(tags.max()), 3))
    pts[tags.astype(int) - 1] = xyz.reshape(-1, 3)
    views = {}
    for i, vt in enumerate(gmsh.view.getTags()):
        name = gmsh.option.getString("View[%d].Name" % i)
        kind, t, data, _, _ = gmsh.view.getModelData(vt, 0)
        views[(name, kind)] = (np.array(t, dtype=int), np.array([d[0] for d in data]))
    tet_tags = np.concatenate(gmsh.model.mesh.getElements(3)[1]).astype(int)
    label = np.zeros(int(tet_tags.max()) + 1, dtype=int)
    for dim, ptag in gmsh.model.getPhysicalGroups(3):
        for ent in gmsh.model.getEntitiesForPhysicalGroup(dim, ptag):
            for et in gmsh.model.mesh.getElements(dim, ent)[1]:
                label[et.astype(int)] = int(gmsh.model.getPhysicalName(dim, ptag).split("_")[-1])
    iface = set()
    for dim, ptag in gmsh.model.getPhysicalGroups(2):
        if gmsh.model.getPhysicalName(dim, ptag) == "face_1_2":
            for ent in gmsh.model.getEntitiesForPhysicalGroup(dim, ptag):
                for nodes in gmsh.model.mesh.getElements(dim, ent)[2]:
                    iface.update(int(n) - 1 for n in nodes)
    gmsh.finalize()
    return pts, views, tet_tags, label, np.array(sorted(iface), dtype=int)


for tag, fmt in [("msh4", "msh4"), ("msh2", "msh2")]:
    out = os.path.join(D, tag + ".msh")
    p = run([os.path.join(D, "lab.nii"), "--background", "0", "-o", out, "--format", fmt,
             "--sample", os.path.join(D, "lin.nii"), "--sample", os.path.join(D, "const.nii")])
    check(p.returncode == 0, "%s: cogmesh succeeded" % tag)
    if p.returncode != 0:
        continue
    pts, views, tet_tags, label, iface = read_msh(out)
    need = [("lin", "NodeData"), ("const", "NodeData"), ("const", "ElementData")]
    check(all(k in views for k in need), "%s: $NodeData and $ElementData named after the samples (found %s)"
          % (tag, sorted(views)))
    if not all(k in views for k in need):
        continue
    t, v = views[("lin", "NodeData")]
    point = {"lin": np.zeros(len(pts))}
    point["lin"][t - 1] = v
    t, v = views[("const", "NodeData")]
    cpoint = np.zeros(len(pts))
    cpoint[t - 1] = v
    t, v = views[("const", "ElementData")]
    tet = np.isin(t, tet_tags)
    check(np.all(np.isin(tet_tags, t)), "%s: element data on every tetrahedron" % tag)
    check(np.count_nonzero(~tet) > 0 and np.all(np.isnan(v[~tet])), "%s: nan on the boundary facets" % tag)
    check_fields(tag, pts, point, {"const": v[tet]}, label[t[tet]], iface, cpoint)

# ---- refusals: one sentence, non-zero exit, no output ---------------------
def refused(args, out, words, what, code=None):
    if os.path.exists(out):
        os.remove(out)
    p = run(args, expect_ok=False)
    msg = p.stderr.strip()
    ok = p.returncode != 0 and (code is None or p.returncode == code) and not os.path.exists(out)
    ok = ok and msg.count("\n") == 0 and all(w in msg for w in words)
    check(ok, "%s refused with one sentence naming %s (exit %d: %s)" % (what, words, p.returncode, msg))


out = os.path.join(D, "r.vtu")
small = os.path.join(D, "small.tif")
refused([os.path.join(D, "lab.nii"), "-o", out, "--sample", small], out, [small, "20 x 18 x 16", "7 x 5 x 6"],
        "a frameless image of other dimensions")
refused([os.path.join(D, "lab.nii"), "-o", out, "--sample", os.path.join(D, "rgb.tif")], out,
        ["rgb.tif", "3-channel colour"], "a colour image")
refused([os.path.join(D, "lab.nii"), "-o", out, "--sample", os.path.join(D, "none.nii")], out,
        ["none.nii", "cannot open"], "a missing file")
stl = os.path.join(D, "r.stl")
refused([os.path.join(D, "lab.nii"), "-o", stl, "--sample", os.path.join(D, "lin.nii")], stl,
        ["--sample", "stl", "geometry only"], "a geometry-only output", code=2)
refused([os.path.join(D, "lab.nii"), "-o", out, "--sample", os.path.join(D, "lin.nii"),
         "--sample", os.path.join(D, "lin.tif") + ":lin"], out, ["distinct names", "lin"], "two samples of one name",
        code=2)

# ---- names: the stem by default, sanitised ---------------------------------
out = os.path.join(D, "n.vtu")
p = run([os.path.join(D, "lab.nii"), "-o", out, "--sample", os.path.join(D, "fine.nii.gz"),
         "--sample", os.path.join(D, "lin.nii") + ":bone density (HU)"])
check(p.returncode == 0, "names: cogmesh succeeded")
if p.returncode == 0:
    pts, pd, cd, conn = read_vtk(out)
    check(sorted(pd) == ["bone_density__HU_", "fine"], "names: stem and sanitised name (found %s)" % sorted(pd))

# ---- 2D: a profile of grey labels, a float image of values (TIFF) --------
W, H = 40, 30
jj, ii = np.mgrid[0:H, 0:W]
lab2 = np.where(jj > 12 + 0.3 * ii, 3, 1).astype(np.uint8)
tifffile.imwrite(os.path.join(D, "profile.tif"), lab2)
tifffile.imwrite(os.path.join(D, "lin2.tif"), (10 + 2 * ii - 3 * jj).astype(np.float32))
tifffile.imwrite(os.path.join(D, "const2.tif"), (100.0 * lab2).astype(np.float32))
out = os.path.join(D, "p.vtu")
p = run([os.path.join(D, "profile.tif"), "--background", "0", "-o", out,
         "--sample", os.path.join(D, "lin2.tif") + ":lin", "--sample", os.path.join(D, "const2.tif") + ":const"])
check(p.returncode == 0, "2D: cogmesh succeeded")
if p.returncode == 0:
    pts, pd, cd, conn = read_vtk(out)
    vol = cd["dimension"] == 2
    cells = {k: v[vol] for k, v in cd.items()}
    f = 10 + 2 * pts[:, 0] - 3 * pts[:, 1]
    check(np.abs(pd["lin"] - f).max() < 1e-9, "2D: linear field reproduced at every vertex (max error %g)"
          % np.abs(pd["lin"] - f).max())
    check(np.abs(cells["const"] - 100.0 * cells["label"]).max() < 1e-9, "2D: every triangle holds 100 x its label")
    iface = interface_vertices(cd, conn, 1, 3, 2)
    d = pd["const"][iface]
    check(len(iface) > 10 and np.abs(d - 200).max() < 1e-6,
          "2D: %d interface vertices at the half-way value 200" % len(iface))
refused([os.path.join(D, "profile.tif"), "-o", os.path.join(D, "q.vtu"), "--sample", os.path.join(D, "lin.nii")],
        os.path.join(D, "q.vtu"), ["lin.nii", "2D"], "a 3D image for a 2D profile")

if failures:
    print("%d check(s) failed" % len(failures))
    sys.exit(1)
print("all --sample checks passed")
