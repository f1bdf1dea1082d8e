/*
 * optimize_private.h: mesh optimisation after tagging and extraction
 * (DESIGN "Optimisation, two contracts"): the finite-element contract. It
 * works on the extracted mesh and keeps every cell's label, every interface
 * (a vertex on an interface stays on the classification boundary: moved only
 * along it and put back with the geometry's face call), every triple line
 * and quadruple point, conformity and positive orientation. It records what
 * it did in m->stats (flips, smoothed, slid, opt_inserted, opt_left,
 * min/max_angle_raw, seconds_optimize); facets, face ids and label volumes
 * are brought up to date. Deterministic.
 */
#ifndef COG_OPTIMIZE_PRIVATE_H
#define COG_OPTIMIZE_PRIVATE_H

#include "util_private.h"

/* Tetrahedral meshes (m->dim == 3). links ([4*m->ncell], or NULL to find
 * them) gives each cell's neighbour across the face opposite its vertex j,
 * COG_NONE on the hull, as extraction knows them from the Delaunay
 * structure; it is read only. */
cog_status cog_optimize3(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *o, const cog_index *links,
                         cog_mesh *m);
/* Triangle meshes (m->dim == 2). */
cog_status cog_optimize2(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *o, cog_mesh *m);

#endif
