/*
 * conform_private.h: the boundary-conforming Delaunay stage (conform.c),
 * run by the mesher under the finite-volume contract (options.delaunay):
 * interface and hull facets whose diametral sphere holds a vertex are split
 * until none is left or the budget is spent. The mesher owns the
 * triangulation and the tagging rule; the stage reaches them through the
 * two calls below. Not part of the public interface.
 */
#ifndef COG_CONFORM_PRIVATE_H
#define COG_CONFORM_PRIVATE_H

#include "delaunay_private.h"
#include "mesher_private.h"

typedef struct cog_conform_ops {
    void *user;
    /* Inserts the octree nodes [first, t->nnode) into the triangulation, in
     * the mesher's frame (their physical positions may be rounded to it). */
    cog_status (*insert)(cog_context *ctx, void *user, cog_index first);
    /* The label of finite cell c by the mesher's tagging rule. */
    int32_t (*tag)(void *user, cog_index c);
} cog_conform_ops;

typedef struct cog_conform_result {
    int64_t encroached_first; /* encroached facets when the stage began */
    int64_t inserted;         /* points added */
    int64_t left;             /* encroached facets at the end (budget or no split found) */
} cog_conform_result;

/* Makes the triangulation (d3 in 3D, d2 in 2D; the other NULL) boundary
 * conforming: every facet between cells of different labels in *lab (one
 * label per slot, grown with the slots) and every hull facet gets a
 * diametral sphere with no vertex strictly inside, by points on the
 * classification boundary (interfaces) or on the box (hull), at most
 * `budget` of them. New cells are tagged with ops->tag. Adds to *res. */
cog_status cog_conform(cog_context *ctx, cog_octree *t, cog_dt2 *d2, cog_dt3 *d3, int32_t **lab,
                       size_t *labcap, int64_t budget, const cog_conform_ops *ops, cog_conform_result *res);

#endif
