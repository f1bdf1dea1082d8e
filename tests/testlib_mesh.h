/*
 * testlib_mesh.h: property checkers for meshes, shared by the mesher tests:
 * orientation, conformity and boundary facets, connected components per
 * label, genus of each label's boundary surface, triple lines.
 */
#ifndef COG_TESTLIB_MESH_H
#define COG_TESTLIB_MESH_H

#include "cogmesh.h"

#include <stdint.h>

/* Every cell positively oriented by the exact predicate; returns the number
 * of cells that are not. */
int64_t mesh_count_inverted(const cog_mesh *m);

/* Conformity: every facet of a cell is shared by at most two cells, and the
 * facets of the boundary list are exactly those with cells of different
 * labels on their sides or only one cell. Returns a description of the
 * first problem, or NULL. */
const char *mesh_check_conforming(const cog_mesh *m);

/* Connected components of the cells of label L (cells joined by facets). */
int32_t mesh_label_components(const cog_mesh *m, int32_t label);

/* Sum over the components of label L's boundary surface of their genus
 * (from V - E + F); -1 if the surface is not a closed 2-manifold. */
int32_t mesh_label_genus(const cog_mesh *m, int32_t label);

/* Edges (pairs of vertices, v[2*i], v[2*i+1]) that lie on facets of all
 * three pairs {a,b}, {a,c}, {b,c} (labels or COG_LABEL_OUTSIDE ... as in
 * facet_labels, with unmeshed labels as they appear there). Caller frees. */
int64_t mesh_triple_edges(const cog_mesh *m, int32_t a, int32_t b, int32_t c, cog_index **edges);

#endif
