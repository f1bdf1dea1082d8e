/*
 * geometry_private.h: helpers shared by the geometry realizations
 * (geometry.c, voxel_geometry.c, pixmap_geometry.c, implicit_geometry.c,
 * boolean_geometry.c). Not part of the public interface.
 */
#ifndef COG_GEOMETRY_PRIVATE_H
#define COG_GEOMETRY_PRIVATE_H

#include "util_private.h"

#include <math.h>

/* A zeroed geometry with defaults for the box and accuracy; the caller fills
 * the calls and user. */
cog_status cog_geometry_alloc(cog_context *ctx, cog_geometry **out);

/* Checks dim (2 or 3) and a finite box lo <= hi in the first dim axes;
 * what names the geometry in the message. set_box stores them (unused axes
 * 0). */
cog_status cog_geometry_check_box(cog_context *ctx, const char *what, int32_t dim,
                                  const double lo[3], const double hi[3]);
void cog_geometry_set_box(cog_geometry *g, int32_t dim, const double lo[3], const double hi[3]);

/* Hands the grid of voxel geometry g to it: freed with g. */
void cog_voxel_geometry_own_grid(cog_geometry *g, cog_labelgrid *grid);

/* The default accuracy values after "auto" has been resolved. */
double cog_geometry_tolerance(const cog_geometry *g);
double cog_geometry_line_tolerance(const cog_geometry *g);
int32_t cog_geometry_walk_limit(const cog_geometry *g);

/* A probe node at x (no value storage), classified by g with hint from near. */
int32_t cog_geometry_probe(const cog_geometry *g, cog_node *n, const double x[3],
                           const cog_node *near);

/* The default line and vertex calls, also reporting the regions around the
 * inner point they found (the first 3 or 4 distinct regions met, the sides
 * of the entering face or line first), so that realizations with their own
 * id tables can name the result. line_regions are the regions of nline. */
int cog_default_line_regions(const cog_geometry *g, cog_node *nint, const cog_node *nface,
                             const cog_node *n1, const cog_node *n2, const cog_node *n3,
                             int32_t regions[3], int *nregions);
int cog_default_vertex_regions(const cog_geometry *g, cog_node *nint, const cog_node *nline,
                               const int32_t *line_regions, int nline_regions,
                               const cog_node *n1, const cog_node *n2, const cog_node *n3,
                               const cog_node *n4, int32_t regions[4], int *nregions);

static inline void cog_lerp3(const double a[3], const double b[3], double t, double out[3])
{
    for (int k = 0; k < 3; k++)
        out[k] = a[k] + t * (b[k] - a[k]);
}

static inline double cog_dist3(const double a[3], const double b[3])
{
    double dx = a[0] - b[0], dy = a[1] - b[1], dz = a[2] - b[2];
    return sqrt(dx * dx + dy * dy + dz * dz);
}

/* Copies the result fields of src into dst, keeping dst's value storage. */
static inline void cog_node_copy_result(cog_node *dst, const cog_node *src)
{
    double *v = dst->value;
    int32_t nv = dst->nvalue;
    *dst = *src;
    dst->value = v;
    dst->nvalue = nv;
}

#endif
