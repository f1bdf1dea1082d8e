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

#include <math.h>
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

/* ------------------------------------------------------------------------ */
/* The first stage inline, for the kernels' inner loops. The filter below is
 * the one that cog_orient3d and cog_insphere apply (a bound on the rounding
 * error from the permanent of the expression, after Shewchuk); only the
 * calls it cannot decide leave the caller's loop, to the _adapt stages,
 * which receive the permanent so that they need not recompute it. The
 * results are those of the out-of-line predicates, call for call. */

#define COG_PRED_EPS 0x1p-53
#define COG_O2D_BOUND ((3.0 + 16.0 * COG_PRED_EPS) * COG_PRED_EPS)
#define COG_O3D_BOUND ((7.0 + 56.0 * COG_PRED_EPS) * COG_PRED_EPS)
#define COG_ICC_BOUND ((10.0 + 96.0 * COG_PRED_EPS) * COG_PRED_EPS)
#define COG_ISP_BOUND ((16.0 + 224.0 * COG_PRED_EPS) * COG_PRED_EPS)

int cog_orient2d_adapt(const double *a, const double *b, const double *c);
int cog_incircle_adapt(const double *a, const double *b, const double *c, const double *d);
int cog_orient3d_adapt(const double *a, const double *b, const double *c, const double *d,
                       double perm);
int cog_insphere_adapt(const double *a, const double *b, const double *c, const double *d,
                       const double *e, double perm);
/* The perturbation alone, for five points whose cog_insphere is 0
 * (cog_incircle for four). */
int cog_insphere_sos_tie(const double *a, const double *b, const double *c, const double *d,
                         const double *e, cog_index ia, cog_index ib, cog_index ic, cog_index id,
                         cog_index ie);
int cog_incircle_sos_tie(const double *a, const double *b, const double *c, const double *d,
                         cog_index ia, cog_index ib, cog_index ic, cog_index id);

static inline double cog_pred_abs(double x)
{
    return fabs(x);
}

/* The larger of two numbers that are not NaN (one instruction, unlike fmax). */
static inline double cog_pred_max(double x, double y)
{
    return x > y ? x : y;
}

static inline int cog_orient2d_inline(const double *a, const double *b, const double *c)
{
    double acx = a[0] - c[0], bcx = b[0] - c[0];
    double acy = a[1] - c[1], bcy = b[1] - c[1];
    double dl = acx * bcy, dr = acy * bcx;
    double det = dl - dr;
    double bound = COG_O2D_BOUND * (cog_pred_abs(dl) + cog_pred_abs(dr));
    /* One predictable branch; the sign itself is computed, not branched on. */
    if (cog_pred_abs(det) > bound)
        return (det > 0.0) - (det < 0.0);
    return cog_orient2d_adapt(a, b, c);
}

static inline int cog_orient3d_inline(const double *a, const double *b, const double *c,
                                      const double *d)
{
    double adx = a[0] - d[0], bdx = b[0] - d[0], cdx = c[0] - d[0];
    double ady = a[1] - d[1], bdy = b[1] - d[1], cdy = c[1] - d[1];
    double adz = a[2] - d[2], bdz = b[2] - d[2], cdz = c[2] - d[2];
    double bdxcdy = bdx * cdy, cdxbdy = cdx * bdy;
    double cdxady = cdx * ady, adxcdy = adx * cdy;
    double adxbdy = adx * bdy, bdxady = bdx * ady;
    /* det(a-d, b-d, c-d), the opposite sign of ours. */
    double det = adz * (bdxcdy - cdxbdy) + bdz * (cdxady - adxcdy) + cdz * (adxbdy - bdxady);
    double perm = (cog_pred_abs(bdxcdy) + cog_pred_abs(cdxbdy)) * cog_pred_abs(adz) +
                  (cog_pred_abs(cdxady) + cog_pred_abs(adxcdy)) * cog_pred_abs(bdz) +
                  (cog_pred_abs(adxbdy) + cog_pred_abs(bdxady)) * cog_pred_abs(cdz);
    double bound = COG_O3D_BOUND * perm;
    if (cog_pred_abs(det) > bound)
        return (det < 0.0) - (det > 0.0);
    return cog_orient3d_adapt(a, b, c, d, perm);
}

static inline int cog_incircle_inline(const double *a, const double *b, const double *c,
                                      const double *d)
{
    double adx = a[0] - d[0], bdx = b[0] - d[0], cdx = c[0] - d[0];
    double ady = a[1] - d[1], bdy = b[1] - d[1], cdy = c[1] - d[1];
    double bdxcdy = bdx * cdy, cdxbdy = cdx * bdy;
    double cdxady = cdx * ady, adxcdy = adx * cdy;
    double adxbdy = adx * bdy, bdxady = bdx * ady;
    double alift = adx * adx + ady * ady;
    double blift = bdx * bdx + bdy * bdy;
    double clift = cdx * cdx + cdy * cdy;
    double det = alift * (bdxcdy - cdxbdy) + blift * (cdxady - adxcdy) +
                 clift * (adxbdy - bdxady);
    double perm = (cog_pred_abs(bdxcdy) + cog_pred_abs(cdxbdy)) * alift +
                  (cog_pred_abs(cdxady) + cog_pred_abs(adxcdy)) * blift +
                  (cog_pred_abs(adxbdy) + cog_pred_abs(bdxady)) * clift;
    double bound = COG_ICC_BOUND * perm;
    if (cog_pred_abs(det) > bound)
        return (det > 0.0) - (det < 0.0);
    return cog_incircle_adapt(a, b, c, d);
}

static inline int cog_insphere_inline(const double *a, const double *b, const double *c,
                                      const double *d, const double *e)
{
    double aex = a[0] - e[0], bex = b[0] - e[0], cex = c[0] - e[0], dex = d[0] - e[0];
    double aey = a[1] - e[1], bey = b[1] - e[1], cey = c[1] - e[1], dey = d[1] - e[1];
    double aez = a[2] - e[2], bez = b[2] - e[2], cez = c[2] - e[2], dez = d[2] - e[2];
    double aexbey = aex * bey, bexaey = bex * aey, ab = aexbey - bexaey;
    double bexcey = bex * cey, cexbey = cex * bey, bc = bexcey - cexbey;
    double cexdey = cex * dey, dexcey = dex * cey, cd = cexdey - dexcey;
    double dexaey = dex * aey, aexdey = aex * dey, da = dexaey - aexdey;
    double aexcey = aex * cey, cexaey = cex * aey, ac = aexcey - cexaey;
    double bexdey = bex * dey, dexbey = dex * bey, bd = bexdey - dexbey;
    double abc = aez * bc - bez * ac + cez * ab;
    double bcd = bez * cd - cez * bd + dez * bc;
    double cda = cez * da + dez * ac + aez * cd;
    double dab = dez * ab + aez * bd + bez * da;
    double alift = aex * aex + aey * aey + aez * aez;
    double blift = bex * bex + bey * bey + bez * bez;
    double clift = cex * cex + cey * cey + cez * cez;
    double dlift = dex * dex + dey * dey + dez * dez;
    /* The classical form, whose sign is opposite to ours. */
    double det = (dlift * abc - clift * dab) + (blift * cda - alift * bcd);
    /* The bound is taken on a majorant of the permanent built with the
     * permanent's own expression tree (sum over i of lift_i times sums of
     * |z| (|x y| + |y x|)), each leaf replaced by the maximum over the four
     * points: rounding is monotonic, so the computed majorant is at least
     * the computed permanent, and it costs half the operations. */
    double mx = cog_pred_max(cog_pred_max(cog_pred_abs(aex), cog_pred_abs(bex)),
                             cog_pred_max(cog_pred_abs(cex), cog_pred_abs(dex)));
    double my = cog_pred_max(cog_pred_max(cog_pred_abs(aey), cog_pred_abs(bey)),
                             cog_pred_max(cog_pred_abs(cey), cog_pred_abs(dey)));
    double mz = cog_pred_max(cog_pred_max(cog_pred_abs(aez), cog_pred_abs(bez)),
                             cog_pred_max(cog_pred_abs(cez), cog_pred_abs(dez)));
    double mxy = mx * my;
    double pxy = mxy + mxy;
    double pz = pxy * mz;
    double inner = pz + pz + pz;
    double perm = inner * alift + inner * blift + inner * clift + inner * dlift;
    double bound = COG_ISP_BOUND * perm;
    if (cog_pred_abs(det) > bound)
        return (det < 0.0) - (det > 0.0);
    return cog_insphere_adapt(a, b, c, d, e, perm);
}

static inline int cog_insphere_sos_inline(const double *a, const double *b, const double *c,
                                          const double *d, const double *e, cog_index ia,
                                          cog_index ib, cog_index ic, cog_index id, cog_index ie)
{
    int s = cog_insphere_inline(a, b, c, d, e);
    return s != 0 ? s : cog_insphere_sos_tie(a, b, c, d, e, ia, ib, ic, id, ie);
}

static inline int cog_incircle_sos_inline(const double *a, const double *b, const double *c,
                                          const double *d, cog_index ia, cog_index ib,
                                          cog_index ic, cog_index id)
{
    int s = cog_incircle_inline(a, b, c, d);
    return s != 0 ? s : cog_incircle_sos_tie(a, b, c, d, ia, ib, ic, id);
}

/* Lattice forms, for points whose coordinates are all integers of
 * magnitude below 2^51 (so that every coordinate difference is exact).
 * When the differences are at most 2^9 (insphere), 2^16 (orient3d), 2^12
 * (incircle) or 2^25 (orient2d) in magnitude, every product and sum of the
 * double evaluation is an integer below 2^53, so the determinant is exact
 * and no filter is needed; otherwise they defer to the general forms. */
static inline int cog_orient3d_lattice(const double *a, const double *b, const double *c,
                                       const double *d)
{
    double adx = a[0] - d[0], bdx = b[0] - d[0], cdx = c[0] - d[0];
    double ady = a[1] - d[1], bdy = b[1] - d[1], cdy = c[1] - d[1];
    double adz = a[2] - d[2], bdz = b[2] - d[2], cdz = c[2] - d[2];
    double m = cog_pred_max(cog_pred_max(cog_pred_max(fabs(adx), fabs(bdx)), cog_pred_max(fabs(cdx), fabs(ady))),
                    cog_pred_max(cog_pred_max(fabs(bdy), fabs(cdy)), cog_pred_max(cog_pred_max(fabs(adz), fabs(bdz)), fabs(cdz))));
    if (m > 65536.0)
        return cog_orient3d_inline(a, b, c, d);
    double det = adz * (bdx * cdy - cdx * bdy) + bdz * (cdx * ady - adx * cdy) +
                 cdz * (adx * bdy - bdx * ady);
    return (det < 0.0) - (det > 0.0);
}

static inline int cog_insphere_lattice(const double *a, const double *b, const double *c,
                                       const double *d, const double *e)
{
    double aex = a[0] - e[0], bex = b[0] - e[0], cex = c[0] - e[0], dex = d[0] - e[0];
    double aey = a[1] - e[1], bey = b[1] - e[1], cey = c[1] - e[1], dey = d[1] - e[1];
    double aez = a[2] - e[2], bez = b[2] - e[2], cez = c[2] - e[2], dez = d[2] - e[2];
    double mx = cog_pred_max(cog_pred_max(fabs(aex), fabs(bex)), cog_pred_max(fabs(cex), fabs(dex)));
    double my = cog_pred_max(cog_pred_max(fabs(aey), fabs(bey)), cog_pred_max(fabs(cey), fabs(dey)));
    double mz = cog_pred_max(cog_pred_max(fabs(aez), fabs(bez)), cog_pred_max(fabs(cez), fabs(dez)));
    if (cog_pred_max(cog_pred_max(mx, my), mz) > 512.0)
        return cog_insphere_inline(a, b, c, d, e);
    double ab = aex * bey - bex * aey, bc = bex * cey - cex * bey;
    double cd = cex * dey - dex * cey, da = dex * aey - aex * dey;
    double ac = aex * cey - cex * aey, bd = bex * dey - dex * bey;
    double abc = aez * bc - bez * ac + cez * ab;
    double bcd = bez * cd - cez * bd + dez * bc;
    double cda = cez * da + dez * ac + aez * cd;
    double dab = dez * ab + aez * bd + bez * da;
    double alift = aex * aex + aey * aey + aez * aez;
    double blift = bex * bex + bey * bey + bez * bez;
    double clift = cex * cex + cey * cey + cez * cez;
    double dlift = dex * dex + dey * dey + dez * dez;
    double det = (dlift * abc - clift * dab) + (blift * cda - alift * bcd);
    return (det < 0.0) - (det > 0.0);
}

static inline int cog_orient2d_lattice(const double *a, const double *b, const double *c)
{
    double acx = a[0] - c[0], bcx = b[0] - c[0];
    double acy = a[1] - c[1], bcy = b[1] - c[1];
    if (cog_pred_max(cog_pred_max(fabs(acx), fabs(bcx)), cog_pred_max(fabs(acy), fabs(bcy))) > 33554432.0)
        return cog_orient2d_inline(a, b, c);
    double det = acx * bcy - acy * bcx;
    return (det > 0.0) - (det < 0.0);
}

static inline int cog_incircle_lattice(const double *a, const double *b, const double *c,
                                       const double *d)
{
    double adx = a[0] - d[0], bdx = b[0] - d[0], cdx = c[0] - d[0];
    double ady = a[1] - d[1], bdy = b[1] - d[1], cdy = c[1] - d[1];
    if (cog_pred_max(cog_pred_max(cog_pred_max(fabs(adx), fabs(bdx)), fabs(cdx)), cog_pred_max(cog_pred_max(fabs(ady), fabs(bdy)), fabs(cdy))) >
        4096.0)
        return cog_incircle_inline(a, b, c, d);
    double alift = adx * adx + ady * ady;
    double blift = bdx * bdx + bdy * bdy;
    double clift = cdx * cdx + cdy * cdy;
    double det = alift * (bdx * cdy - cdx * bdy) + blift * (cdx * ady - adx * cdy) +
                 clift * (adx * bdy - bdx * ady);
    return (det > 0.0) - (det < 0.0);
}

/* The double-double stage of the _adapt functions alone: the sign of the
 * determinant, or 0 where that stage cannot decide; perm is the filter's
 * permanent. Exposed so that tests can check it against the exact
 * reference. */
int cog_insphere_dd_stage(const double *a, const double *b, const double *c, const double *d,
                          const double *e, double perm);
int cog_orient3d_dd_stage(const double *a, const double *b, const double *c, const double *d,
                          double perm);

/* The fixed-point in-sphere stage alone: 1 with *sign the exact sign of
 * cog_insphere when the 15 coordinates lie on one binary grid 2^k Z with
 * magnitudes below 2^(k + 60), else 0 (*sign untouched). Exposed so that
 * tests can check it against the exact reference. */
int cog_insphere_fixed_stage(const double *a, const double *b, const double *c, const double *d,
                             const double *e, int *sign);

/* The exact evaluations without the filter, on the raw coordinates (no
 * translation shortcut). Slow; exposed so that tests can check the two
 * exact paths against each other and against an integer reference. */
int cog_orient3d_exact_raw(const double *a, const double *b, const double *c, const double *d);
int cog_insphere_exact_raw(const double *a, const double *b, const double *c, const double *d,
                           const double *e);
int cog_incircle_exact_raw(const double *a, const double *b, const double *c, const double *d);

#endif
