/*
 * mesh_quality_private.h: the quality report of an output mesh (Schmelzer
 * §5; DESIGN "Quality"), computed from the cog_mesh arrays alone so that it
 * describes the mesh as written, whatever changed it after the Delaunay
 * stage. Not part of the public interface.
 */
#ifndef COG_MESH_QUALITY_PRIVATE_H
#define COG_MESH_QUALITY_PRIVATE_H

#include "util_private.h"

/* Fills the quality fields of m->stats (non_delaunay and
 * non_delaunay_rounding, min/max_angle,
 * min_angle_histogram, angle_under, angle_over160, max/mean_radius_edge,
 * slivers, circumcentre_inside, boundary_facets, gabriel_facets) from
 * m->xyz, m->cells, m->cell_label and m->facets; the other counters are
 * left alone. g answers the region of circumcentres (it may be NULL: then
 * circumcentre_inside is 0). Cells need not be positively oriented. Scratch
 * memory is about 48 bytes per cell (2D: 36) plus 8 per vertex and is freed before
 * returning. COG_OK, or COG_ERR_NOMEM / COG_ERR_LIMIT with a message (the
 * quality fields are then incomplete). Deterministic. */
cog_status cog_mesh_quality_report(cog_context *ctx, const cog_geometry *g, cog_mesh *m);

#endif
