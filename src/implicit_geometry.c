/*
 * implicit_geometry.c: a region given by a characteristic function,
 * f(x) < 0 inside (Schmelzer §3.3 and §4; cogeometry §2). face finds the
 * zero of f on the segment by linear interpolation refined with secant
 * steps (the Illinois variant of false position, so the bracket always
 * shrinks), which is exact for nearly linear f; nodes carry f(x) as their
 * geometry-based function value (cogeometry §2.5).
 */
#include "geometry_private.h"

#include <stdlib.h>
#include <string.h>

typedef struct implicit_geom {
    cog_implicit_fn f;
    void *fuser;
    void (*ffree)(void *);
    int32_t inside, outside;
    int32_t dim;
    cog_geometry *self;
} implicit_geom;

static double eval(const implicit_geom *m, const double x[3])
{
    double y[3] = {x[0], x[1], m->dim == 2 ? 0.0 : x[2]};
    return m->f(m->fuser, y);
}

static void put_value(cog_node *n, double v)
{
    if (n->value && n->nvalue >= 1)
        n->value[0] = v;
}

static int32_t implicit_region(void *user, cog_node *nnew, const cog_node *nold)
{
    (void)nold;
    const implicit_geom *m = user;
    double v = eval(m, nnew->x);
    put_value(nnew, v);
    nnew->region = v < 0 ? m->inside : m->outside;
    return nnew->region;
}

static int implicit_face(void *user, cog_node *nint, const cog_node *n1, const cog_node *n2)
{
    const implicit_geom *m = user;
    const cog_geometry *g = m->self;
    double fa = eval(m, n1->x);
    int ina = fa < 0;
    int ms = g->accuracy.face_samples > 0 ? g->accuracy.face_samples : 1;
    double tlo = 0, thi = -1, flo = fa, fhi = 0;
    for (int k = 1; k <= ms; k++) {
        double t = (double)k / ms, x[3];
        cog_lerp3(n1->x, n2->x, t, x);
        double fx = eval(m, x);
        if ((fx < 0) != ina) {
            thi = t;
            fhi = fx;
            break;
        }
        tlo = t;
        flo = fx;
    }
    if (thi < 0)
        return 0;
    double len = cog_dist3(n1->x, n2->x);
    double eps = len > 0 ? cog_geometry_tolerance(g) / len : 1;
    if (eps > 1e-3)
        eps = 1e-3;
    if (eps < 1e-15)
        eps = 1e-15;
    int side = 0;
    for (int it = 0; it < 200 && thi - tlo > eps; it++) {
        double t = (it % 4 == 3) ? 0.5 * (tlo + thi) : (tlo * fhi - thi * flo) / (fhi - flo);
        if (!(t > tlo && t < thi))
            t = 0.5 * (tlo + thi);
        double x[3];
        cog_lerp3(n1->x, n2->x, t, x);
        double fx = eval(m, x);
        if ((fx < 0) == ina) {
            tlo = t;
            flo = fx;
            if (side == 1)
                fhi *= 0.5;
            side = 1;
        } else {
            thi = t;
            fhi = fx;
            if (side == -1)
                flo *= 0.5;
            side = -1;
        }
    }
    double *vs = nint->value;
    int32_t nv = nint->nvalue;
    double x[3];
    cog_lerp3(n1->x, n2->x, thi, x);
    cog_node_init(nint, x[0], x[1], m->dim == 2 ? 0.0 : x[2]);
    nint->value = vs;
    nint->nvalue = nv;
    put_value(nint, eval(m, nint->x));
    nint->region = ina ? m->outside : m->inside;
    nint->face = cog_default_face_id(m->inside, m->outside);
    return 1;
}

static cog_status implicit_labels(void *user, const double lo[3], const double hi[3], int32_t *out,
                                  int32_t max, int32_t *count)
{
    (void)lo;
    (void)hi;
    const implicit_geom *m = user;
    int32_t a = m->inside < m->outside ? m->inside : m->outside;
    int32_t b = m->inside < m->outside ? m->outside : m->inside;
    /* Without bounds on f only "both may occur" can be said. */
    if (max > 0)
        out[0] = a;
    if (max > 1)
        out[1] = b;
    *count = 2;
    return COG_OK;
}

static void implicit_free(void *user)
{
    implicit_geom *m = user;
    if (!m)
        return;
    if (m->ffree)
        m->ffree(m->fuser);
    free(m);
}

cog_status cog_implicit_geometry_create(cog_context *ctx, int32_t dim, const double lo[3],
                                        const double hi[3], cog_implicit_fn f, void *fuser,
                                        void (*ffree)(void *), int32_t inside, int32_t outside,
                                        cog_geometry **out)
{
    *out = NULL;
    cog_status st;
    if (!f)
        st = cog_fail(ctx, COG_ERR_ARG, "implicit geometry: a function is required");
    else if (inside == outside)
        st = cog_fail(ctx, COG_ERR_ARG,
                      "implicit geometry: inside and outside regions must differ, both are %d",
                      (int)inside);
    else
        st = cog_geometry_check_box(ctx, "implicit geometry", dim, lo, hi);
    implicit_geom *m = NULL;
    if (!st)
        m = cog_alloc_array(ctx, 1, sizeof *m, true, "implicit geometry", &st);
    cog_geometry *g = NULL;
    if (!st)
        st = cog_geometry_alloc(ctx, &g);
    if (st) {
        free(m);
        if (ffree)
            ffree(fuser);
        return st;
    }
    *m = (implicit_geom){f, fuser, ffree, inside, outside, dim, g};
    cog_geometry_set_box(g, dim, lo, hi);
    g->nvalue = 1;
    g->user = m;
    g->region = implicit_region;
    g->face = implicit_face;
    g->labels_in_box = implicit_labels;
    g->free = implicit_free;
    *out = g;
    return COG_OK;
}
