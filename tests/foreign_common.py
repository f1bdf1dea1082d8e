"""What the tests of files written by other software share (tests/foreign_*.py).

Each test writes its fixtures at run time with the software named (nibabel,
tifffile, VTK, ImageMagick), knows from that software's own definition where
each voxel lies in its world, meshes the file with cogmesh and checks that
each label's cells land there: the bounding box of a label's cells is the
block of voxels it fills, half a voxel beyond its outer voxel centres (the
trilinear classification puts the interface half-way between a voxel of the
label and one outside, exactly so at the middle of a block's faces), and the
volume-weighted centroid of its cells is the centre of the block. Both are
compared per axis in units of that axis' voxel size.

Run with COG_BIN (the build folder) and COG_SCRATCH (a folder of its own) set,
as CTest does; the Python modules come from Debian's packages, which .ci/setup
installs. A missing module is a failure, not a skip: the fixtures are the test.
"""
import json
import os
import shutil
import subprocess
import sys

import numpy as np

BIN = os.environ.get("COG_BIN")
if not BIN:
    sys.exit("COG_BIN must point at the build folder")
COGMESH = os.path.join(BIN, "cogmesh")
os.environ.setdefault("COGMESH_PLUGIN_DIR", BIN)

# The tolerances, in voxels of the axis: the box of a label's cells is exact
# up to rounding (the boundary nodes lie on the interface); the centroid of a
# block of a few voxels a side, meshed at the default sizes, is off by up
# to a tenth of a voxel.
BOX_TOL = 0.02
CENTROID_TOL = 0.15


def scratch(name):
    """A fresh folder for the fixtures of this test."""
    d = os.environ.get("COG_SCRATCH") or os.path.join("/tmp", name)
    shutil.rmtree(d, ignore_errors=True)
    os.makedirs(d)
    return d


def require(module_names, package_names):
    """Imports the modules or fails the test naming the Debian packages."""
    import importlib
    mods = []
    for m in module_names:
        try:
            mods.append(importlib.import_module(m))
        except ImportError:
            print("FAIL: %s cannot import %s: install %s (.ci/setup does)"
                  % (sys.executable, m, " ".join(package_names)))
            sys.exit(1)
    return mods


class Checks:
    """Counts passed and failed checks; every failure is printed."""

    def __init__(self):
        self.passes = 0
        self.fails = 0
        self.worst = {"centroid": 0.0, "box": 0.0}   # largest errors, in voxels

    def ok(self, cond, what):
        if cond:
            self.passes += 1
        else:
            self.fails += 1
            print("FAIL: " + what)
        return cond

    def finish(self):
        print("largest errors in voxels: centroid %.4f, box %.4f" % (self.worst["centroid"], self.worst["box"]))
        print("%d passed, %d failed" % (self.passes, self.fails))
        sys.exit(0 if self.fails == 0 and self.passes > 0 else 1)


def run(args):
    """Runs cogmesh with args; returns (exit status, stdout, stderr)."""
    p = subprocess.run([COGMESH] + list(args), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                       stdin=subprocess.DEVNULL, text=True)
    return p.returncode, p.stdout, p.stderr


def info(path, *opts):
    """cogmesh info --json of path, or None (with the failure printed)."""
    rc, out, err = run(["info", path, "--json"] + list(opts))
    if rc != 0:
        print("cogmesh info %s failed (%d): %s" % (path, rc, err.strip()))
        return None
    return json.loads(out)


def mesh_labels(path, out, *opts):
    """Meshes path into out (.vtu) and returns {label: (centroid, lo, hi)}
    over the label's cells (tetrahedra, or triangles for a 2D image), or
    None with the failure printed."""
    import meshio
    rc, _, err = run([path, "-o", out, "-q"] + list(opts))
    if rc != 0:
        print("cogmesh %s -o %s failed (%d): %s" % (path, out, rc, err.strip()))
        return None
    m = meshio.read(out)
    res = {}
    kinds = [b.type for b in m.cells]
    cell_type = "tetra" if "tetra" in kinds else "triangle"
    for block, labels in zip(m.cells, m.cell_data["label"]):
        if block.type != cell_type:
            continue
        p = m.points[block.data]
        if cell_type == "tetra":
            vol = np.einsum("ij,ij->i", np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]), p[:, 3] - p[:, 0]) / 6
        else:
            e1, e2 = p[:, 1] - p[:, 0], p[:, 2] - p[:, 0]
            vol = 0.5 * np.abs(e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0])
        centre = p.mean(axis=1)
        for label in np.unique(labels):
            s = labels == label
            c = (centre[s] * vol[s, None]).sum(axis=0) / vol[s].sum()
            pts = p[s].reshape(-1, 3)
            res[int(label)] = (c, pts.min(axis=0), pts.max(axis=0))
    return res


def block_truth(to_world, lo, hi):
    """World centroid and box of the voxel block lo..hi (inclusive file
    indices) under to_world (4 x 4, file index -> world), the box reaching
    half a voxel beyond the outer voxel centres."""
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    centre = to_world @ np.append((lo + hi) / 2, 1.0)
    corners = []
    for c in range(8):
        idx = [(hi[d] + 0.5) if c >> d & 1 else (lo[d] - 0.5) for d in range(3)]
        corners.append((to_world @ np.append(idx, 1.0))[:3])
    corners = np.array(corners)
    return centre[:3], corners.min(axis=0), corners.max(axis=0)


def voxel_sizes(to_world):
    """The voxel size along each world axis (the axes are not oblique)."""
    a = np.abs(np.asarray(to_world)[:3, :3])
    return a.max(axis=1)


def check_blocks(checks, what, got, to_world, blocks, dims2=False):
    """Checks that each label of blocks ({label: (lo, hi)}) lands where
    to_world puts its voxel block; in a 2D mesh only x and y count."""
    if got is None:
        checks.ok(False, "%s: no mesh to check" % what)
        return
    size = voxel_sizes(to_world)
    axes = 2 if dims2 else 3
    checks.ok(sorted(got) == sorted(blocks), "%s: labels %s in the mesh, expected %s"
              % (what, sorted(got), sorted(blocks)))
    for label, (lo, hi) in blocks.items():
        if label not in got:
            continue
        c, blo, bhi = block_truth(to_world, lo, hi)
        gc, glo, ghi = got[label]
        for d in range(axes):
            checks.worst["centroid"] = max(checks.worst["centroid"], abs(gc[d] - c[d]) / size[d])
            checks.worst["box"] = max(checks.worst["box"], abs(glo[d] - blo[d]) / size[d], abs(ghi[d] - bhi[d]) / size[d])
            checks.ok(abs(gc[d] - c[d]) <= CENTROID_TOL * size[d],
                      "%s: label %d centroid %s = %.6g, expected %.6g (voxel %.4g)"
                      % (what, label, "xyz"[d], gc[d], c[d], size[d]))
            checks.ok(abs(glo[d] - blo[d]) <= BOX_TOL * size[d] and abs(ghi[d] - bhi[d]) <= BOX_TOL * size[d],
                      "%s: label %d spans %s %.6g .. %.6g, expected %.6g .. %.6g"
                      % (what, label, "xyz"[d], glo[d], ghi[d], blo[d], bhi[d]))


def check_info(checks, what, js, to_world, dims, unit=None, frame=None, counts=None):
    """Checks cogmesh info's box (the voxel centres' corners), spacing,
    unit, world frame and the voxel count of each label against the
    writer's definition."""
    if js is None:
        checks.ok(False, "%s: no info to check" % what)
        return
    size = voxel_sizes(to_world)
    corners = []
    for c in range(8):
        idx = [(dims[d] - 1) if c >> d & 1 else 0 for d in range(3)]
        corners.append((to_world @ np.append(np.array(idx, float), 1.0))[:3])
    corners = np.array(corners)
    box = np.array(js["box"], float)
    for d in range(3):
        checks.ok(abs(box[0][d] - corners[:, d].min()) <= 1e-5 * size[d] + 1e-9 and
                  abs(box[1][d] - corners[:, d].max()) <= 1e-5 * size[d] + 1e-9,
                  "%s: box along %s is %.9g .. %.9g, expected %.9g .. %.9g" %
                  (what, "xyz"[d], box[0][d], box[1][d], corners[:, d].min(), corners[:, d].max()))
        checks.ok(abs(js["spacing"][d] - size[d]) <= 1e-6 * size[d],
                  "%s: spacing along %s is %.9g, expected %.9g" % (what, "xyz"[d], js["spacing"][d], size[d]))
    if unit is not None:
        checks.ok(js["unit"] == unit, "%s: unit \"%s\", expected \"%s\"" % (what, js["unit"], unit))
    if frame is not None:
        checks.ok(js["world_frame"]["frame"] == frame,
                  "%s: world frame %s, expected %s" % (what, js["world_frame"]["frame"], frame))
    if counts is not None:
        got = {e["label"]: e["voxels"] for e in js["labels"]}
        checks.ok(got == counts, "%s: label voxel counts %s, expected %s" % (what, got, counts))


def expect_refusal(checks, what, args, fragment):
    """cogmesh args must exit 1 with one line "cogmesh: ..." holding
    fragment, and write nothing."""
    rc, out, err = run(args)
    lines = err.strip().splitlines()
    checks.ok(rc == 1 and len(lines) == 1 and lines[0].startswith("cogmesh: ") and fragment in lines[0],
              "%s: expected exit 1 and one line with \"%s\", found exit %d and %s" % (what, fragment, rc, err.strip()))
