"""Pieces of each region of a triangle or tetrahedral mesh: the connected
components of its cells, two cells joined when they share a facet (an
edge in 2D, a triangle in 3D). Prints "LABEL PIECES" a line, by label.

usage: python3 island_pieces.py MESH.vtu
"""
import sys

import meshio
import numpy as np


def pieces(path):
    m = meshio.read(path)
    kinds = [b.type for b in m.cells]
    cell_type = "tetra" if "tetra" in kinds else "triangle"
    cells, labels = [], []
    for block, lab in zip(m.cells, m.cell_data["label"]):
        if block.type == cell_type:
            cells.append(block.data)
            labels.append(np.asarray(lab).ravel())
    cells = np.concatenate(cells)
    labels = np.concatenate(labels)
    n, k = cells.shape
    parent = list(range(n))

    def find(a):
        while parent[a] != a:
            parent[a] = parent[parent[a]]
            a = parent[a]
        return a

    # Every facet as its sorted vertices; cells with one facet and one label join.
    owner = {}
    for c in range(n):
        for skip in range(k):
            facet = tuple(sorted(int(v) for i, v in enumerate(cells[c]) if i != skip))
            other = owner.get(facet)
            if other is None:
                owner[facet] = c
            elif labels[other] == labels[c]:
                a, b = find(other), find(c)
                if a != b:
                    parent[max(a, b)] = min(a, b)
    count = {}
    for c in range(n):
        if find(c) == c:
            count[int(labels[c])] = count.get(int(labels[c]), 0) + 1
    return count


if __name__ == "__main__":
    for label, k in sorted(pieces(sys.argv[1]).items()):
        print(label, k)
