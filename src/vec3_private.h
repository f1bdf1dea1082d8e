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

/* Circumcentre of a triangle (dim 2, in the plane z = 0) or tetrahedron
 * p[0..dim]; returns 0 for a degenerate cell. */
static inline int cog_circumcentre(int dim, const double *const p[4], double c[3])
{
    double a[3], b[3], d[3];
    cog_sub3(p[1], p[0], a);
    cog_sub3(p[2], p[0], b);
    if (dim == 2) {
        double den = 2 * (a[0] * b[1] - a[1] * b[0]);
        if (den == 0)
            return 0;
        double aa = a[0] * a[0] + a[1] * a[1], bb = b[0] * b[0] + b[1] * b[1];
        c[0] = p[0][0] + (b[1] * aa - a[1] * bb) / den;
        c[1] = p[0][1] + (a[0] * bb - b[0] * aa) / den;
        c[2] = 0;
        return 1;
    }
    cog_sub3(p[3], p[0], d);
    double bxd[3], dxa[3], axb[3];
    cog_cross3(b, d, bxd);
    cog_cross3(d, a, dxa);
    cog_cross3(a, b, axb);
    double den = 2 * cog_dot3(a, bxd);
    if (den == 0)
        return 0;
    double aa = cog_dot3(a, a), bb = cog_dot3(b, b), dd = cog_dot3(d, d);
    for (int k = 0; k < 3; k++)
        c[k] = p[0][k] + (aa * bxd[k] + bb * dxa[k] + dd * axb[k]) / den;
    return 1;
}

#endif
