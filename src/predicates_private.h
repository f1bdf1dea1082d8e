/*
 * predicates_private.h: robust geometric predicates for the Delaunay
 * kernels (Schmelzer §7.3: the Delaunay step must never fail on the
 * massively cospherical octree point sets).
 *
 * Every predicate returns the exact sign (-1, 0, +1) of its determinant for
 * any finite double input whose magnitudes stay below about 2^150 (so that
 * no product of five coordinates overflows). A semi-static floating-point
 * filter answers almost all calls; the rest are decided with exact
 * expansion arithmetic. The _sos variants resolve exact ties by a symbolic
 * perturbation of the points lifted to the paraboloid (each point's lift
 * |p|^2 is raised by an infinitesimal that grows with the point's index),
 * so they return 0 only in the truly degenerate case stated below.
 *
 * Conventions (all are right-handed, "positive" = counterclockwise):
 *  - cog_orient2d(a,b,c)   > 0 iff a,b,c turn counterclockwise:
 *                          sign of det(b-a, c-a).
 *  - cog_incircle(a,b,c,d) > 0 iff d is strictly inside the circle through
 *                          a,b,c, given cog_orient2d(a,b,c) > 0.
 *  - cog_orient3d(a,b,c,d) > 0 iff the tetrahedron abcd has positive volume:
 *                          sign of det(b-a, c-a, d-a); d lies on the side of
 *                          plane abc towards which (b-a) x (c-a) points.
 *  - cog_insphere(a,b,c,d,e) > 0 iff e is strictly inside the sphere
 *                          through a,b,c,d, given cog_orient3d(a,b,c,d) > 0.
 *
 * No global state, no initialisation: every call is thread-safe. The file
 * must be compiled without contraction of multiply-adds (-ffp-contract=off).
 */
#ifndef COG_PREDICATES_PRIVATE_H
#define COG_PREDICATES_PRIVATE_H

#include "cogmesh.h"

#include <stdint.h>

int cog_orient2d(const double *a, const double *b, const double *c);
int cog_incircle(const double *a, const double *b, const double *c, const double *d);
int cog_orient3d(const double *a, const double *b, const double *c, const double *d);
int cog_insphere(const double *a, const double *b, const double *c, const double *d,
                 const double *e);

/* Perturbed in-circle: the points carry distinct indices ia..id. Returns the
 * sign of cog_incircle when it is non-zero; on a tie, the sign obtained when
 * each lift is raised by eps^(N - index) (a larger index gets a larger
 * perturbation, which moves its point outwards). Returns 0 only when all
 * four points are collinear. */
int cog_incircle_sos(const double *a, const double *b, const double *c, const double *d,
                     cog_index ia, cog_index ib, cog_index ic, cog_index id);

/* Perturbed in-sphere, same rule one dimension up. Returns 0 only when all
 * five points are coplanar. */
int cog_insphere_sos(const double *a, const double *b, const double *c, const double *d,
                     const double *e, cog_index ia, cog_index ib, cog_index ic, cog_index id,
                     cog_index ie);

/* The exact evaluations without the filter, on the raw coordinates (no
 * translation shortcut). Slow; exposed so that tests can check the two
 * exact paths against each other and against an integer reference. */
int cog_orient3d_exact_raw(const double *a, const double *b, const double *c, const double *d);
int cog_insphere_exact_raw(const double *a, const double *b, const double *c, const double *d,
                           const double *e);
int cog_incircle_exact_raw(const double *a, const double *b, const double *c, const double *d);

#endif
