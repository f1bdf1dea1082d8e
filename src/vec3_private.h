/*
 * vec3_private.h: the small vector operations every stage that measures
 * simplices needs (the mesher's volumes and circumcentres, the
 * boundary-conforming stage, the optimiser, the quality report). Inline,
 * so that the hot loops keep them in registers.
 */
#ifndef COG_VEC3_PRIVATE_H
#define COG_VEC3_PRIVATE_H

static inline void cog_sub3(const double *a, const double *b, double *o)
{
    o[0] = a[0] - b[0];
    o[1] = a[1] - b[1];
    o[2] = a[2] - b[2];
}

static inline void cog_cross3(const double *a, const double *b, double *o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static inline double cog_dot3(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

#endif
