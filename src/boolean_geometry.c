/*
 * boolean_geometry.c: compositions of geometries (Schmelzer §3.8 and §4):
 * union, intersection, difference and override (one geometry pasted over
 * another inside one of its regions), and the trivial geometry, a start for
 * such changes. The calls of the operands are called recursively through
 * the user pointer, so operands may themselves be compositions.
 *
 * face walks the segment from crossing to crossing of the operands (their
 * own, possibly exact, face calls) and stops at the first one where the
 * combined region changes; regions stay operand region values and face ids
 * are the default ids of the combined region pairs (§3.7).
 */
#include "geometry_private.h"

#include <stdlib.h>
#include <string.h>

typedef struct boolean_geom {
    cog_boolean_op op;
    cog_geometry *a, *b;
    int32_t out_a, out_b;
    cog_geometry *self;
} boolean_geom;

static int32_t combine(const boolean_geom *m, int32_t ra, int32_t rb)
{
    int ina = ra != m->out_a, inb = rb != m->out_b;
    switch (m->op) {
    case COG_BOOL_UNION:
        return ina ? ra : (inb ? rb : m->out_a);
    case COG_BOOL_INTERSECTION:
        return ina && inb ? ra : m->out_a;
    case COG_BOOL_DIFFERENCE:
        return ina && !inb ? ra : m->out_a;
    case COG_BOOL_OVERRIDE:
        return ra == m->out_a ? rb : ra;
    }
    return ra;
}

/* Regions of both operands at x; the node keeps operand a's hint. */
static int32_t both(const boolean_geom *m, cog_node *n, const cog_node *nold, int32_t *ra,
                    int32_t *rb)
{
    cog_node t = *n;
    t.value = NULL;
    t.nvalue = 0;
    *rb = cog_geometry_region(m->b, &t, NULL);
    *ra = cog_geometry_region(m->a, n, nold);
    n->region = combine(m, *ra, *rb);
    return n->region;
}

static int32_t boolean_region(void *user, cog_node *nnew, const cog_node *nold)
{
    int32_t ra, rb;
    return both(user, nnew, nold, &ra, &rb);
}

static int boolean_face(void *user, cog_node *nint, const cog_node *n1, const cog_node *n2)
{
    const boolean_geom *m = user;
    const cog_geometry *g = m->self;
    double len = cog_dist3(n1->x, n2->x);
    if (!(len > 0))
        return 0;
    cog_node s, e;
    cog_node_init(&s, n1->x[0], n1->x[1], n1->x[2]);
    cog_node_init(&e, n2->x[0], n2->x[1], n2->x[2]);
    int32_t ra, rb;
    int32_t r0 = both(m, &s, NULL, &ra, &rb);
    double step = 4 * cog_geometry_tolerance(g) / len;
    double t = 0;
    int32_t limit = 4 * cog_geometry_walk_limit(g);
    for (int32_t it = 0; it < limit && t < 1; it++) {
        cog_node cur, qa, qb;
        cog_node_init(&cur, 0, 0, 0);
        cog_lerp3(n1->x, n2->x, t, cur.x);
        cog_node_init(&qa, 0, 0, 0);
        cog_node_init(&qb, 0, 0, 0);
        int ha = cog_geometry_face(m->a, &qa, &cur, &e);
        int hb = cog_geometry_face(m->b, &qb, &cur, &e);
        if (!ha && !hb)
            break;
        double ta = ha ? t + (1 - t) * cog_dist3(cur.x, qa.x) / cog_dist3(cur.x, e.x) : 2;
        double tb = hb ? t + (1 - t) * cog_dist3(cur.x, qb.x) / cog_dist3(cur.x, e.x) : 2;
        const cog_node *q = ta <= tb ? &qa : &qb;
        double tq = ta <= tb ? ta : tb;
        /* The operand that crossed gives its region beyond; the other one is
         * asked at the crossing. */
        cog_node o;
        cog_node_init(&o, q->x[0], q->x[1], q->x[2]);
        int32_t na, nb;
        if (ta <= tb) {
            na = qa.region;
            nb = (hb && tb == ta) ? qb.region : cog_geometry_region(m->b, &o, NULL);
        } else {
            nb = qb.region;
            na = cog_geometry_region(m->a, &o, NULL);
        }
        int32_t r = combine(m, na, nb);
        if (r != r0) {
            double *vs = nint->value;
            int32_t nv = nint->nvalue;
            cog_node_init(nint, q->x[0], q->x[1], q->x[2]);
            nint->value = vs;
            nint->nvalue = nv;
            nint->hint = ta <= tb ? qa.hint : -1;
            nint->region = r;
            nint->face = cog_default_face_id(r0, r);
            return 1;
        }
        t = (tq > t ? tq : t) + step;
    }
    /* §3.6: a change between the ends must be reported; bisection finds it
     * where the walk stepped over it. */
    int32_t ea, eb;
    if (both(m, &e, NULL, &ea, &eb) != r0)
        return cog_default_face(g, nint, n1, n2);
    return 0;
}

static int cmp_i32(const void *x, const void *y)
{
    int32_t a = *(const int32_t *)x, b = *(const int32_t *)y;
    return (a > b) - (a < b);
}

static cog_status boolean_labels(void *user, const double lo[3], const double hi[3], int32_t *out,
                                 int32_t max, int32_t *count)
{
    const boolean_geom *m = user;
    int32_t na = 0, nb = 0;
    cog_status st = cog_geometry_labels_in_box(m->a, lo, hi, NULL, 0, &na);
    if (!st)
        st = cog_geometry_labels_in_box(m->b, lo, hi, NULL, 0, &nb);
    if (st) {
        *count = -1;
        return st;
    }
    size_t n = (size_t)na + (size_t)nb + 1;
    int32_t *all = malloc(n * sizeof *all);
    if (!all) {
        *count = -1;
        return COG_ERR_NOMEM;
    }
    st = cog_geometry_labels_in_box(m->a, lo, hi, all, na, &na);
    if (!st)
        st = cog_geometry_labels_in_box(m->b, lo, hi, all + na, nb, &nb);
    if (st) {
        free(all);
        *count = -1;
        return st;
    }
    /* A superset: every region of either operand, and outside_a, which
     * union, intersection and difference produce. */
    size_t k = (size_t)na + (size_t)nb;
    if (m->op != COG_BOOL_OVERRIDE)
        all[k++] = m->out_a;
    qsort(all, k, sizeof *all, cmp_i32);
    int32_t c = 0;
    for (size_t i = 0; i < k; i++) {
        if (i && all[i] == all[i - 1])
            continue;
        if (c < max)
            out[c] = all[i];
        c++;
    }
    free(all);
    *count = c;
    return COG_OK;
}

static void boolean_free(void *user)
{
    boolean_geom *m = user;
    if (!m)
        return;
    cog_geometry_free(m->a);
    cog_geometry_free(m->b);
    free(m);
}

cog_status cog_boolean_geometry_create(cog_context *ctx, cog_boolean_op op, cog_geometry *a,
                                       int32_t outside_a, cog_geometry *b, int32_t outside_b,
                                       cog_geometry **out)
{
    *out = NULL;
    cog_status st = COG_OK;
    if (!a || !b)
        st = cog_fail(ctx, COG_ERR_ARG, "boolean geometry: two operands are required");
    else if (a->dim != b->dim)
        st = cog_fail(ctx, COG_ERR_ARG,
                      "boolean geometry: operands must have the same dimension, found %d and %d",
                      (int)a->dim, (int)b->dim);
    else if (op < COG_BOOL_UNION || op > COG_BOOL_OVERRIDE)
        st = cog_fail(ctx, COG_ERR_ARG, "boolean geometry: unknown operation %d", (int)op);
    boolean_geom *m = NULL;
    if (!st)
        m = cog_alloc_array(ctx, 1, sizeof *m, true, "boolean geometry", &st);
    cog_geometry *g = NULL;
    if (!st)
        st = cog_geometry_alloc(ctx, &g);
    if (st) {
        free(m);
        cog_geometry_free(a);
        cog_geometry_free(b);
        return st;
    }
    *m = (boolean_geom){op, a, b, outside_a, outside_b, g};
    *g = *a;
    g->nvalue = a->nvalue;
    g->user = m;
    g->region = boolean_region;
    g->face = boolean_face;
    g->line = NULL;
    g->vertex = NULL;
    g->test = NULL;
    g->labels_in_box = (a->labels_in_box && b->labels_in_box) ? boolean_labels : NULL;
    g->free = boolean_free;
    *out = g;
    return COG_OK;
}

/* ------------------------------------------------------------------------ */
/* Trivial geometry (§4): one region, no boundary.                           */

static int32_t trivial_region(void *user, cog_node *nnew, const cog_node *nold)
{
    (void)nold;
    nnew->region = *(const int32_t *)user;
    return nnew->region;
}

static int trivial_face(void *user, cog_node *nint, const cog_node *n1, const cog_node *n2)
{
    (void)user;
    (void)nint;
    (void)n1;
    (void)n2;
    return 0;
}

static cog_status trivial_labels(void *user, const double lo[3], const double hi[3], int32_t *out,
                                 int32_t max, int32_t *count)
{
    (void)lo;
    (void)hi;
    if (max > 0)
        out[0] = *(const int32_t *)user;
    *count = 1;
    return COG_OK;
}

cog_status cog_trivial_geometry_create(cog_context *ctx, int32_t dim, const double lo[3],
                                       const double hi[3], int32_t region, cog_geometry **out)
{
    *out = NULL;
    cog_status st = cog_geometry_check_box(ctx, "trivial geometry", dim, lo, hi);
    if (st)
        return st;
    int32_t *r = cog_alloc_array(ctx, 1, sizeof *r, false, "trivial geometry", &st);
    if (!r)
        return st;
    *r = region;
    cog_geometry *g;
    st = cog_geometry_alloc(ctx, &g);
    if (st) {
        free(r);
        return st;
    }
    cog_geometry_set_box(g, dim, lo, hi);
    g->user = r;
    g->region = trivial_region;
    g->face = trivial_face;
    g->labels_in_box = trivial_labels;
    g->free = free;
    *out = g;
    return COG_OK;
}
