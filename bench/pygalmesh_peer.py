#!/usr/bin/python3
"""The peer of bench/mesh.sh: CGAL Mesh_3 through Debian's python3-pygalmesh
on the same label volume (raw uint8, x fastest) and spacing, with CGAL's
default optimisers (perturb and exude, as generate_from_array has them).
Writes the tetrahedra in the dump format of `cogmesh-bench meshstats` and
prints the meshing seconds (generate_from_array alone) as its last line;
with MESH_FILE (bench/quality.sh) it also writes the mesh as CGAL gives it,
through meshio (.mesh: Medit, refs = labels), for bench/meshstats.py.

usage: pygalmesh_peer.py RAW NX NY NZ SX SY SZ OUT CELL_SIZE FACET_SIZE FACET_DISTANCE [MESH_FILE]
"""
import os
import sys
import time

import numpy as np
import pygalmesh

raw, nx, ny, nz, sx, sy, sz, out, cell, facet, distance = sys.argv[1:12]
mesh_file = sys.argv[12] if len(sys.argv) > 12 else None
nx, ny, nz = int(nx), int(ny), int(nz)
vol = np.fromfile(raw, dtype=np.uint8).reshape((nz, ny, nx))
vol = np.ascontiguousarray(vol.transpose(2, 1, 0))  # index [i, j, k]

# CGAL reports progress on the C++ streams: silence them.
devnull = os.open(os.devnull, os.O_WRONLY)
saved = os.dup(1), os.dup(2)
os.dup2(devnull, 1)
os.dup2(devnull, 2)
t0 = time.time()
mesh = pygalmesh.generate_from_array(
    vol, (float(sx), float(sy), float(sz)),
    max_cell_circumradius=float(cell),
    max_radius_surface_delaunay_ball=float(facet),
    max_facet_distance=float(distance),
    verbose=False)
seconds = time.time() - t0
os.dup2(saved[0], 1)
os.dup2(saved[1], 2)

tets = mesh.cells_dict["tetra"].astype(np.int32)
labels = mesh.cell_data_dict["medit:ref"]["tetra"].astype(np.int32)
points = mesh.points.astype(np.float64)
with open(out, "wb") as f:
    np.array([len(points), len(tets)], dtype=np.int64).tofile(f)
    points.tofile(f)
    tets.tofile(f)
    labels.tofile(f)
if mesh_file:
    mesh.write(mesh_file)
lo, hi = points.min(axis=0), points.max(axis=0)
print(f"bbox {lo} {hi}")
print(f"seconds={seconds:.3f} tets={len(tets)}")
