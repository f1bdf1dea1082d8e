#!/usr/bin/python3
"""The independent checker of bench/quality.sh: the quality figures of a
tetrahedral mesh computed from the output file alone, the same way for every
tool, without the tool's own report.

It reads the file with python3-meshio (.vtu, .vtk, .mesh, .msh, ...), keeps
the tetrahedra and their labels (cell array `label`, else `medit:ref`, else
`gmsh:physical`) and the vertices they use, and prints one line of
key=value pairs:

  tets, vertices, inverted     cells and their signed volumes (inverted: <= 0)
  min_angle, max_angle         dihedral angles over all cells, degrees
  under10, under15, under20    percent of cells whose smallest dihedral is under 10/15/20
  over160                      percent of cells whose largest dihedral is over 160
  boundary_facets, gabriel     facets between different labels or on the hull of the
                               meshed cells (found from the cells, not from the file's
                               triangles), and the percent of them whose diametral
                               sphere holds no vertex strictly inside
  interior_facets, non_delaunay, delaunay_undecided
                               facets between two cells; how many fail the local
                               Delaunay test beyond any doubt, and how many are within
                               the rounding error bound of the in-sphere determinant
                               (cospherical points, the normal case on lattices)
  nonmanifold                  facets shared by more than two cells
  volume_L                     the volume of label L

Dihedral angles: at edge ab of tetrahedron abcd, the angle between the
normals (b-a)x(c-a) and (b-a)x(d-a) is the angle between the projections of
c and d on the plane normal to ab, which is the interior dihedral angle; it
is taken with atan2(|n1 x n2|, n1.n2), accurate near 0 and 180 degrees.
Diametral sphere of a triangle: the smallest sphere through its vertices,
centred on its circumcentre. "Strictly inside" means closer than
r (1 - 1e-9): octree meshes have vertices exactly on such spheres, and
their computed distances differ from r by rounding only.
Local Delaunay test of the facet between cells T and U: the vertex of U
opposite the facet against the circumsphere of T, with the lifted 4x4
determinant in doubles and the error bound of Shewchuk's filtered in-sphere
test ("Adaptive precision floating-point arithmetic and fast robust
geometric predicates", 1997); what the bound cannot decide is counted as
undecided, not guessed.

usage: meshstats.py MESH [--label-array NAME]
       meshstats.py --self-test    (closed-form cases; exit 1 if one fails)
"""
import sys

import numpy as np


def die(msg):
    print(f"meshstats.py: {msg}", file=sys.stderr)
    sys.exit(2)


try:
    import meshio
    from scipy.spatial import cKDTree
except ImportError as e:
    die(f"{e.name} not found (apt-get install python3-meshio python3-scipy)")

EPS = np.finfo(np.float64).eps / 2
INSPHERE_BOUND = (16 + 224 * EPS) * EPS  # Shewchuk's isperrboundA


def read(path, label_array):
    m = meshio.read(path)
    tets, labels = [], []
    for i, block in enumerate(m.cells):
        if block.type != "tetra":
            continue
        names = [label_array] if label_array else ["label", "medit:ref", "gmsh:physical"]
        lab = None
        for n in names:
            if n in m.cell_data:
                lab = np.asarray(m.cell_data[n][i]).reshape(-1)
                break
        if lab is None:
            die(f"{path}: expected a cell array {' or '.join(names)} on the tetrahedra, found "
                f"{', '.join(m.cell_data) or 'none'}")
        tets.append(np.asarray(block.data, dtype=np.int64))
        labels.append(lab.astype(np.int64))
    if not tets:
        die(f"{path}: expected tetrahedra, found {', '.join(b.type for b in m.cells) or 'no cells'}")
    tets = np.concatenate(tets)
    labels = np.concatenate(labels)
    pts = np.asarray(m.points, dtype=np.float64)[:, :3]
    used, tets = np.unique(tets, return_inverse=True)
    return pts[used], tets.reshape(-1, 4), labels


def det3(a, b, c):
    return (a[:, 0] * (b[:, 1] * c[:, 2] - b[:, 2] * c[:, 1])
            - a[:, 1] * (b[:, 0] * c[:, 2] - b[:, 2] * c[:, 0])
            + a[:, 2] * (b[:, 0] * c[:, 1] - b[:, 1] * c[:, 0]))


def dihedrals(p, t):
    """Per cell, its smallest and largest dihedral angle in degrees."""
    edges = [(0, 1, 2, 3), (0, 2, 1, 3), (0, 3, 1, 2), (1, 2, 0, 3), (1, 3, 0, 2), (2, 3, 0, 1)]
    lo = np.full(len(t), 180.0)
    hi = np.zeros(len(t))
    for a, b, c, d in edges:
        pa = p[t[:, a]]
        e = p[t[:, b]] - pa
        n1 = np.cross(e, p[t[:, c]] - pa)
        n2 = np.cross(e, p[t[:, d]] - pa)
        ang = np.degrees(np.arctan2(np.linalg.norm(np.cross(n1, n2), axis=1), np.einsum("ij,ij->i", n1, n2)))
        lo = np.minimum(lo, ang)
        hi = np.maximum(hi, ang)
    return lo, hi


def facets(t):
    """Unique facets (sorted vertex triples), and for each the cells on
    either side and the vertex of each opposite it (-1: none)."""
    faces = np.concatenate([t[:, [1, 2, 3]], t[:, [0, 2, 3]], t[:, [0, 1, 3]], t[:, [0, 1, 2]]])
    opp = np.concatenate([t[:, 0], t[:, 1], t[:, 2], t[:, 3]])
    cell = np.tile(np.arange(len(t)), 4)
    key = np.sort(faces, axis=1)
    order = np.lexsort((key[:, 2], key[:, 1], key[:, 0]))
    key, opp, cell = key[order], opp[order], cell[order]
    new = np.ones(len(key), dtype=bool)
    new[1:] = np.any(key[1:] != key[:-1], axis=1)
    start = np.flatnonzero(new)
    count = np.diff(np.append(start, len(key)))
    second = np.where(count >= 2, start + 1, start)
    c1, c2 = cell[start], np.where(count >= 2, cell[second], -1)
    o1, o2 = opp[start], np.where(count >= 2, opp[second], -1)
    return key[start], c1, c2, o1, o2, int(np.count_nonzero(count > 2))


def circumcentres(a, b, c):
    ab, ac = b - a, c - a
    n = np.cross(ab, ac)
    n2 = np.einsum("ij,ij->i", n, n)
    off = (np.einsum("ij,ij->i", ac, ac)[:, None] * np.cross(n, ab)
           + np.einsum("ij,ij->i", ab, ab)[:, None] * np.cross(ac, n)) / (2 * n2[:, None])
    return a + off, np.linalg.norm(off, axis=1), n2 > 0


def insphere(p, t, e):
    """Lifted determinant of cell t's vertices against point e, signed so
    that > 0 means inside, and its error bound."""
    rows = [p[t[:, i]] - e for i in range(4)]
    lift = [np.einsum("ij,ij->i", r, r) for r in rows]
    a, b, c, d = rows
    det = (lift[3] * det3(a, b, c) - lift[2] * det3(a, b, d) + lift[1] * det3(a, c, d) - lift[0] * det3(b, c, d))
    ab = [np.abs(r) for r in rows]
    perm = (lift[3] * det3p(ab[0], ab[1], ab[2]) + lift[2] * det3p(ab[0], ab[1], ab[3])
            + lift[1] * det3p(ab[0], ab[2], ab[3]) + lift[0] * det3p(ab[1], ab[2], ab[3]))
    orient = np.sign(det3(rows[1] - rows[0], rows[2] - rows[0], rows[3] - rows[0]))
    return det * orient * INSIDE_SIGN, perm * INSPHERE_BOUND


def det3p(a, b, c):
    """The permanent of |a| |b| |c| (all entries non-negative)."""
    return (a[:, 0] * (b[:, 1] * c[:, 2] + b[:, 2] * c[:, 1])
            + a[:, 1] * (b[:, 0] * c[:, 2] + b[:, 2] * c[:, 0])
            + a[:, 2] * (b[:, 0] * c[:, 1] + b[:, 1] * c[:, 0]))


# The sign convention, fixed once on a regular tetrahedron and its centroid.
INSIDE_SIGN = 1.0
_p = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1], [0, 0, 0.1]], dtype=np.float64)
INSIDE_SIGN = float(np.sign(insphere(_p, np.array([[0, 1, 2, 3]]), _p[4])[0][0]))


def self_test():
    """Closed-form answers: the regular tetrahedron (every dihedral
    arccos 1/3, Gabriel, volume 8/3), the cube cut into the six Kuhn
    tetrahedra (dihedrals 45, 60 and 90; every facet right-angled and
    Gabriel; all 8 corners cospherical, so every interior facet undecided)
    and two cells whose shared facet is not locally Delaunay."""
    import itertools
    import os
    import tempfile
    cube = np.array([[i, j, k] for k in (0, 1) for j in (0, 1) for i in (0, 1)], dtype=np.float64)
    kuhn = []
    for perm in itertools.permutations(range(3)):
        v, s = [0, 0, 0], [0]
        for a in perm:
            v[a] = 1
            s.append(v[0] + 2 * v[1] + 4 * v[2])
        a, b, c, d = cube[s]
        if np.linalg.det(np.array([b - a, c - a, d - a])) < 0:
            s[2], s[3] = s[3], s[2]
        kuhn.append(s)
    cases = [
        (np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1], [-1, -1, 1]], dtype=np.float64), [[0, 1, 2, 3]], [7],
         {"tets": "1", "min_angle": "70.529", "max_angle": "70.529", "gabriel": "100.000", "volume_7": "2.66667",
          "boundary_facets": "4", "interior_facets": "0"}),
        (cube, kuhn, [1] * 6,
         {"min_angle": "45.000", "max_angle": "90.000", "boundary_facets": "12", "gabriel": "100.000",
          "interior_facets": "6", "non_delaunay": "0", "delaunay_undecided": "6", "volume_1": "1", "inverted": "0"}),
        (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [.6, .6, .6]]), [[0, 1, 2, 3], [4, 1, 3, 2]], [1, 1],
         {"interior_facets": "1", "non_delaunay": "1", "delaunay_undecided": "0", "volume_1": "0.3"}),
    ]
    failed = 0
    with tempfile.TemporaryDirectory() as d:
        for i, (pts, cells, labels, want) in enumerate(cases):
            path = os.path.join(d, f"case{i}.vtu")
            meshio.write(path, meshio.Mesh(pts, [("tetra", np.array(cells))],
                                           cell_data={"label": [np.array(labels)]}))
            got = figures(*read(path, None))
            for k, v in want.items():
                if str(got[k]) != v:
                    print(f"meshstats.py self-test: case {i}: {k}={got[k]}, expected {v}", file=sys.stderr)
                    failed += 1
    print("meshstats.py self-test:", "failed" if failed else "passed")
    return 1 if failed else 0


def main():
    args = sys.argv[1:]
    if args == ["--self-test"]:
        sys.exit(self_test())
    label_array = None
    if "--label-array" in args:
        i = args.index("--label-array")
        label_array = args[i + 1]
        del args[i:i + 2]
    if len(args) != 1:
        die("usage: meshstats.py MESH [--label-array NAME]")
    out = figures(*read(args[0], label_array))
    print(" ".join(f"{k}={v}" for k, v in out.items()))


def figures(p, t, lab):
    p0, p1, p2, p3 = (p[t[:, i]] for i in range(4))
    vol = det3(p1 - p0, p2 - p0, p3 - p0) / 6
    # The file's orientation convention is the tool's; the checker takes the
    # majority sign as positive and counts the rest as inverted.
    if np.count_nonzero(vol < 0) > len(vol) // 2:
        vol = -vol
    lo, hi = dihedrals(p, t)
    n = len(t)
    out = {"tets": n, "vertices": len(p), "inverted": int(np.count_nonzero(vol <= 0)),
           "min_angle": f"{lo.min():.3f}", "max_angle": f"{hi.max():.3f}"}
    for k in (10, 15, 20):
        out[f"under{k}"] = f"{100 * np.count_nonzero(lo < k) / n:.3f}"
    out["over160"] = f"{100 * np.count_nonzero(hi > 160) / n:.3f}"

    key, c1, c2, o1, o2, nonmanifold = facets(t)
    bnd = (c2 < 0) | (lab[c1] != lab[np.maximum(c2, 0)])
    fk = key[bnd]
    cc, r, ok = circumcentres(p[fk[:, 0]], p[fk[:, 1]], p[fk[:, 2]])
    inside = cKDTree(p).query_ball_point(cc[ok], r[ok] * (1 - 1e-9), return_length=True)
    gabriel = int(np.count_nonzero(inside == 0))
    out["boundary_facets"] = len(fk)
    out["gabriel"] = f"{100 * gabriel / max(len(fk), 1):.3f}"

    inner = c2 >= 0
    d, bound = insphere(p, t[c1[inner]], p[o2[inner]])
    out["interior_facets"] = int(np.count_nonzero(inner))
    out["non_delaunay"] = int(np.count_nonzero(d > bound))
    out["delaunay_undecided"] = int(np.count_nonzero(np.abs(d) <= bound))
    out["nonmanifold"] = nonmanifold
    for L in np.unique(lab):
        out[f"volume_{L}"] = f"{vol[lab == L].sum():.6g}"
    return out


if __name__ == "__main__":
    main()
