/*
 * geometry.c: the cogeometry interface (Schmelzer, intersection-based
 * geometry interface §3; cogeometry §2): dispatch from the public wrappers to
 * a geometry's own calls, and the default algorithms that make a region
 * function alone a complete geometry:
 *  - face by bisection on region (§3.3), optionally after probing the
 *    segment at equal sub-segments;
 *  - line by going around the triangle with face calls, then regular
 *    subdivision into four and a bounded walk through the small triangles
 *    (§3.4, cogeometry §2.4);
 *  - vertex the same one dimension up, subdividing a tetrahedron into eight
 *    (§3.5);
 *  - default ids per unordered set of regions and the coincidence test
 *    answered from them (§3.7).
 */
#include "geometry_private.h"

#include <stdlib.h>
#include <string.h>

/* ------------------------------------------------------------------------ */
/* Nodes, allocation, accuracy.                                              */

void cog_node_init(cog_node *n, double x, double y, double z)
{
    memset(n, 0, sizeof *n);
    n->x[0] = x;
    n->x[1] = y;
    n->x[2] = z;
    n->hint = -1;
    n->face = COG_NONE;
    n->line = COG_NONE;
    n->vertex = COG_NONE;
}

cog_status cog_geometry_alloc(cog_context *ctx, cog_geometry **out)
{
    cog_status st;
    *out = NULL;
    cog_geometry *g = cog_alloc_array(ctx, 1, sizeof *g, true, "geometry", &st);
    if (!g)
        return st;
    g->dim = 3;
    *out = g;
    return COG_OK;
}

cog_status cog_geometry_create(cog_context *ctx, const cog_geometry *table, cog_geometry **out)
{
    *out = NULL;
    if (!table || !table->region)
        return cog_fail(ctx, COG_ERR_ARG, "geometry: a region call is required, none was given");
    if (table->dim != 2 && table->dim != 3)
        return cog_fail(ctx, COG_ERR_ARG, "geometry: dimension must be 2 or 3, found %d",
                        (int)table->dim);
    for (int k = 0; k < 3; k++) {
        if (!isfinite(table->lo[k]) || !isfinite(table->hi[k]) || table->lo[k] > table->hi[k])
            return cog_fail(ctx, COG_ERR_ARG,
                            "geometry: bounding box axis %d must satisfy lo <= hi (finite), found [%g, %g]",
                            k, table->lo[k], table->hi[k]);
    }
    if (table->nvalue < 0)
        return cog_fail(ctx, COG_ERR_ARG, "geometry: nvalue must be >= 0, found %d",
                        (int)table->nvalue);
    cog_geometry *g;
    cog_status st = cog_geometry_alloc(ctx, &g);
    if (st)
        return st;
    *g = *table;
    *out = g;
    return COG_OK;
}

void cog_geometry_free(cog_geometry *g)
{
    if (!g)
        return;
    if (g->free)
        g->free(g->user);
    free(g);
}

cog_status cog_geometry_check_box(cog_context *ctx, const char *what, int32_t dim, const double lo[3],
                            const double hi[3])
{
    if (dim != 2 && dim != 3)
        return cog_fail(ctx, COG_ERR_ARG, "%s: dimension must be 2 or 3, found %d", what, (int)dim);
    for (int k = 0; k < dim; k++)
        if (!isfinite(lo[k]) || !isfinite(hi[k]) || lo[k] > hi[k])
            return cog_fail(ctx, COG_ERR_ARG,
                            "%s: box axis %d must satisfy lo <= hi (finite), found [%g, %g]", what, k,
                            lo[k], hi[k]);
    return COG_OK;
}

void cog_geometry_set_box(cog_geometry *g, int32_t dim, const double lo[3], const double hi[3])
{
    g->dim = dim;
    for (int k = 0; k < 3; k++) {
        g->lo[k] = (k < dim) ? lo[k] : 0;
        g->hi[k] = (k < dim) ? hi[k] : 0;
    }
}

static double box_diagonal(const cog_geometry *g)
{
    double d = cog_dist3(g->lo, g->hi);
    return d > 0 ? d : 1.0;
}

double cog_geometry_tolerance(const cog_geometry *g)
{
    double t = g->accuracy.tolerance;
    return t > 0 ? t : 1e-9 * box_diagonal(g);
}

double cog_geometry_line_tolerance(const cog_geometry *g)
{
    double t = g->accuracy.line_tolerance;
    return t > 0 ? t : 1e-6 * box_diagonal(g);
}

int32_t cog_geometry_walk_limit(const cog_geometry *g)
{
    return g->accuracy.walk_limit > 0 ? g->accuracy.walk_limit : 64;
}

int32_t cog_geometry_probe(const cog_geometry *g, cog_node *n, const double x[3],
                           const cog_node *near)
{
    cog_node_init(n, x[0], x[1], g->dim == 2 ? 0.0 : x[2]);
    return g->region(g->user, n, near);
}

/* ------------------------------------------------------------------------ */
/* Default ids (§3.7).                                                       */

static uint64_t bias32(int32_t v)
{
    return (uint64_t)((int64_t)v + 2147483648LL);
}

static void sort_small(int32_t *v, int n)
{
    for (int i = 1; i < n; i++) {
        int32_t x = v[i];
        int j = i - 1;
        while (j >= 0 && v[j] > x) {
            v[j + 1] = v[j];
            j--;
        }
        v[j + 1] = x;
    }
}

cog_id cog_default_face_id(int32_t a, int32_t b)
{
    if (a == b)
        return COG_NONE;
    uint64_t p = bias32(a < b ? a : b), q = bias32(a < b ? b : a);
    /* Triangular numbering of pairs p < q: injective and below 2^63. */
    return (cog_id)(q * (q - 1) / 2 + p);
}

cog_id cog_default_line_id(int32_t a, int32_t b, int32_t c)
{
    int32_t v[3] = {a, b, c};
    sort_small(v, 3);
    if (v[0] == v[1] || v[1] == v[2])
        return COG_NONE;
    const int32_t lim = 1 << 20;
    if (v[0] < -lim || v[2] >= lim)
        return COG_NONE;
    uint64_t id = 0;
    for (int i = 0; i < 3; i++)
        id = (id << 21) | (uint64_t)(v[i] + lim);
    return (cog_id)id;
}

cog_id cog_default_vertex_id(int32_t a, int32_t b, int32_t c, int32_t d)
{
    int32_t v[4] = {a, b, c, d};
    sort_small(v, 4);
    if (v[0] == v[1] || v[1] == v[2] || v[2] == v[3])
        return COG_NONE;
    const int32_t lim = 1 << 14;
    if (v[0] < -lim || v[3] >= lim)
        return COG_NONE;
    uint64_t id = 0;
    for (int i = 0; i < 4; i++)
        id = (id << 15) | (uint64_t)(v[i] + lim);
    return (cog_id)id;
}

int cog_default_id_regions(cog_kind kind, cog_id id, int32_t regions[4])
{
    if (kind == COG_KIND_REGION) {
        if (id < INT32_MIN || id > INT32_MAX)
            return 0;
        regions[0] = (int32_t)id;
        return 1;
    }
    if (id < 0)
        return 0;
    uint64_t u = (uint64_t)id;
    if (kind == COG_KIND_FACE) {
        /* Invert q(q-1)/2 + p with p < q: estimate q in floating point, then
         * correct it with exact integer arithmetic. */
        uint64_t q = (uint64_t)((1.0 + sqrt(1.0 + 8.0 * (double)u)) / 2.0);
        if (q < 1)
            q = 1;
        while (q > 1 && q * (q - 1) / 2 > u)
            q--;
        while (q < 4294967296ULL && (q + 1) * q / 2 <= u)
            q++;
        uint64_t p = u - q * (q - 1) / 2;
        if (p >= q || q > 4294967295ULL)
            return 0;
        regions[0] = (int32_t)((int64_t)p - 2147483648LL);
        regions[1] = (int32_t)((int64_t)q - 2147483648LL);
        return 2;
    }
    int n = kind == COG_KIND_LINE ? 3 : 4;
    int bits = kind == COG_KIND_LINE ? 21 : 15;
    int32_t lim = (int32_t)1 << (bits - 1);
    if (u >> (bits * n))
        return 0;
    for (int i = n - 1; i >= 0; i--) {
        regions[i] = (int32_t)(u & ((1ULL << bits) - 1)) - lim;
        u >>= bits;
    }
    for (int i = 1; i < n; i++)
        if (regions[i - 1] >= regions[i])
            return 0;
    return n;
}

static int kind_dim(cog_kind k)
{
    return (int)k;
}

int cog_default_test(cog_kind kind_a, cog_id id_a, cog_kind kind_b, cog_id id_b)
{
    if (kind_a == kind_b)
        return id_a == id_b && id_a != COG_NONE ? COG_TEST_YES : COG_TEST_NO;
    int32_t ra[4], rb[4];
    int na = cog_default_id_regions(kind_a, id_a, ra);
    int nb = cog_default_id_regions(kind_b, id_b, rb);
    if (!na || !nb)
        return COG_TEST_UNKNOWN;
    /* The higher-dimensional object has fewer regions; it is incident when
     * its regions are among those around the lower-dimensional one. */
    const int32_t *small = kind_dim(kind_a) < kind_dim(kind_b) ? ra : rb;
    const int32_t *big = kind_dim(kind_a) < kind_dim(kind_b) ? rb : ra;
    int ns = kind_dim(kind_a) < kind_dim(kind_b) ? na : nb;
    int nbg = kind_dim(kind_a) < kind_dim(kind_b) ? nb : na;
    for (int i = 0; i < ns; i++) {
        int found = 0;
        for (int j = 0; j < nbg; j++)
            found |= small[i] == big[j];
        if (!found)
            return COG_TEST_NO;
    }
    return COG_TEST_YES;
}

/* ------------------------------------------------------------------------ */
/* Default face: bisection on region (§3.3).                                 */

static int bisect_steps(const cog_geometry *g, double len)
{
    if (g->accuracy.face_steps > 0)
        return g->accuracy.face_steps;
    double tol = cog_geometry_tolerance(g);
    if (len <= tol)
        return 1;
    int s = (int)ceil(log2(len / tol));
    return s < 1 ? 1 : (s > 200 ? 200 : s);
}

int cog_default_face(const cog_geometry *g, cog_node *nint, const cog_node *n1,
                     const cog_node *n2)
{
    cog_node a, p;
    int32_t r0 = cog_geometry_probe(g, &a, n1->x, n1);
    int m = g->accuracy.face_samples > 0 ? g->accuracy.face_samples : 1;
    double tlo = 0, thi = -1;
    int32_t rhi = r0;
    cog_node near = a;
    for (int k = 1; k <= m; k++) {
        double t = (double)k / m, x[3];
        cog_lerp3(n1->x, n2->x, t, x);
        int32_t r = cog_geometry_probe(g, &p, x, &near);
        near = p;
        if (r != r0) {
            thi = t;
            rhi = r;
            break;
        }
        tlo = t;
    }
    if (thi < 0)
        return 0;
    int steps = bisect_steps(g, cog_dist3(n1->x, n2->x) / m);
    /* Invariant: region(tlo) == r0 != region(thi). The result is the thi
     * end, so that its region is the one beyond the crossing and the pair
     * (r0, rhi) always contains the region of n1. */
    for (int s = 0; s < steps; s++) {
        double t = 0.5 * (tlo + thi), x[3];
        if (!(t > tlo && t < thi))
            break;
        cog_lerp3(n1->x, n2->x, t, x);
        int32_t r = cog_geometry_probe(g, &p, x, &near);
        near = p;
        if (r == r0) {
            tlo = t;
        } else {
            thi = t;
            rhi = r;
        }
    }
    double *v = nint->value;
    int32_t nv = nint->nvalue;
    double x[3];
    cog_lerp3(n1->x, n2->x, thi, x);
    cog_node_init(nint, x[0], x[1], g->dim == 2 ? 0.0 : x[2]);
    nint->value = v;
    nint->nvalue = nv;
    int32_t r = g->region(g->user, nint, &near);
    if (r != rhi)
        nint->region = rhi; /* a region call that is not deterministic; keep the bracket */
    nint->face = cog_default_face_id(r0, rhi);
    return 1;
}

/* ------------------------------------------------------------------------ */
/* Default line: go around, subdivide, walk (§3.4).                          */

/* Regions seen near a boundary line, in the order met, distinct. */
typedef struct region_list {
    int n;
    int32_t r[8];
} region_list;

static void regions_add(region_list *l, int32_t r)
{
    for (int i = 0; i < l->n; i++)
        if (l->r[i] == r)
            return;
    if (l->n < 8)
        l->r[l->n++] = r;
}

/* Subdivision points sit at this fraction of each edge rather than at its
 * middle: boundaries of hand-made or symmetric inputs often pass exactly
 * through edge midpoints, which would make a walk step through a
 * subdivision vertex (a degenerate case of §3.6). */
#define SPLIT 0.4609375

/* First crossing of face F on the part [t0, t1] of segment s -> e, found by
 * repeated face calls that step past crossings of other faces. Crossings
 * within `excl` of the point `avoid` (the entry point) do not count. */
static int scan_segment(const cog_geometry *g, const double s[3], const double e[3], double t0,
                        double t1, cog_id F, const double *avoid, double excl, cog_node *out,
                        region_list *seen)
{
    double len = cog_dist3(s, e);
    if (!(len > 0) || t0 >= t1)
        return 0;
    double step = 4 * cog_geometry_tolerance(g) / len;
    int32_t limit = cog_geometry_walk_limit(g);
    for (int32_t it = 0; it < limit && t0 < t1; it++) {
        cog_node a, b, q;
        cog_node_init(&a, 0, 0, 0);
        cog_node_init(&b, 0, 0, 0);
        cog_lerp3(s, e, t0, a.x);
        cog_lerp3(s, e, t1, b.x);
        a.hint = b.hint = -1;
        cog_node_init(&q, 0, 0, 0);
        if (!cog_geometry_face(g, &q, &a, &b))
            return 0;
        regions_add(seen, q.region);
        if (q.face == F && !(avoid && cog_dist3(q.x, avoid) <= excl)) {
            cog_node_copy_result(out, &q);
            return 1;
        }
        double d[3] = {q.x[0] - s[0], q.x[1] - s[1], q.x[2] - s[2]};
        double tq = (d[0] * (e[0] - s[0]) + d[1] * (e[1] - s[1]) + d[2] * (e[2] - s[2])) / (len * len);
        t0 = (tq > t0 ? tq : t0) + step;
    }
    return 0;
}

static double max_edge3(const double (*v)[3], int n)
{
    double m = 0;
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++) {
            double d = cog_dist3(v[i], v[j]);
            m = d > m ? d : m;
        }
    return m;
}

/* Parameter of p along a -> b. */
static double seg_param(const double a[3], const double b[3], const double p[3])
{
    double num = 0, den = 0;
    for (int k = 0; k < 3; k++) {
        num += (p[k] - a[k]) * (b[k] - a[k]);
        den += (b[k] - a[k]) * (b[k] - a[k]);
    }
    return den > 0 ? num / den : 0;
}

/* Goes around triangle v from p (on edge 0) looking for face F. Edge e joins
 * v[e] and v[(e+1)%3]. */
static int tri_go_around(const cog_geometry *g, const double (*v)[3], const cog_node *p, cog_id F,
                         cog_node *out, int *edge, region_list *seen)
{
    double len0 = cog_dist3(v[0], v[1]);
    double tp = seg_param(v[0], v[1], p->x);
    double excl = 4 * cog_geometry_tolerance(g);
    double off = len0 > 0 ? excl / len0 : 1;
    if (scan_segment(g, v[0], v[1], tp + off, 1, F, p->x, excl, out, seen)) {
        *edge = 0;
        return 1;
    }
    for (int e = 1; e <= 2; e++) {
        if (scan_segment(g, v[e], v[(e + 1) % 3], 0, 1, F, p->x, excl, out, seen)) {
            *edge = e;
            return 1;
        }
    }
    if (scan_segment(g, v[0], v[1], 0, tp - off, F, p->x, excl, out, seen)) {
        *edge = 0;
        return 1;
    }
    return 0;
}

static void inner_line_point(const cog_geometry *g, cog_node *out, const double x[3],
                             const region_list *seen, cog_id F, region_list *found)
{
    *found = *seen;
    double *vs = out->value;
    int32_t nv = out->nvalue;
    cog_node_init(out, x[0], x[1], g->dim == 2 ? 0.0 : x[2]);
    out->value = vs;
    out->nvalue = nv;
    g->region(g->user, out, NULL);
    out->face = F;
    out->line = seen->n >= 3 ? cog_default_line_id(seen->r[0], seen->r[1], seen->r[2]) : COG_NONE;
}

static const int tri_child[4][3] = {{0, 3, 5}, {3, 1, 4}, {5, 4, 2}, {4, 5, 3}};
static const int tri_outer[3][3] = {{0, 3, 1}, {1, 4, 2}, {2, 5, 0}};

static int in3(const int *set, int x)
{
    return set[0] == x || set[1] == x || set[2] == x;
}

static int line_rec(const cog_geometry *g, const double (*v)[3], const cog_node *p, cog_id F,
                    double tol, int depth, cog_node *out, int *edge, region_list *seen,
                    region_list *found)
{
    region_list local = *seen;
    if (tri_go_around(g, v, p, F, out, edge, &local))
        return COG_HIT_BORDER;
    if (max_edge3(v, 3) <= tol || depth > 60) {
        region_list r = *seen;
        cog_node c;
        for (int i = 0; i < 3; i++)
            regions_add(&r, cog_geometry_probe(g, &c, v[i], NULL));
        for (int i = 0; i < local.n; i++)
            regions_add(&r, local.r[i]);
        double x[3];
        for (int k = 0; k < 3; k++)
            x[k] = (v[0][k] + v[1][k] + v[2][k]) / 3;
        /* The smallest triangle may hold the end of the line without a
         * corner in the third region: look around it at growing scales
         * (around the centre, so that every direction is probed). */
        for (double sc = 2; r.n < 3 && sc <= 64; sc *= 2)
            for (int i = 0; i < 6; i++) {
                double y[3], sg = i < 3 ? sc : -sc;
                for (int k = 0; k < 3; k++)
                    y[k] = x[k] + sg * (v[i % 3][k] - x[k]);
                regions_add(&r, cog_geometry_probe(g, &c, y, NULL));
            }
        /* The paper takes the centre of the smallest triangle; its entry
         * point is as close to the line's end and lies exactly on the face,
         * so the result stays on the boundary of the classification. */
        inner_line_point(g, out, p->x, &r, F, found);
        return COG_HIT_INNER;
    }
    double w[6][3];
    for (int k = 0; k < 3; k++) {
        w[0][k] = v[0][k];
        w[1][k] = v[1][k];
        w[2][k] = v[2][k];
        w[3][k] = v[0][k] + SPLIT * (v[1][k] - v[0][k]);
        w[4][k] = v[1][k] + SPLIT * (v[2][k] - v[1][k]);
        w[5][k] = v[2][k] + SPLIT * (v[0][k] - v[2][k]);
    }
    int cur[3];
    int child = seg_param(v[0], v[1], p->x) < SPLIT ? 0 : 1;
    memcpy(cur, tri_child[child], sizeof cur);
    cog_node entry = *p;
    entry.value = NULL;
    entry.nvalue = 0;
    int32_t limit = cog_geometry_walk_limit(g);
    for (int32_t it = 0; it < limit; it++) {
        double cv[3][3];
        for (int i = 0; i < 3; i++)
            memcpy(cv[i], w[cur[i]], sizeof cv[i]);
        cog_node res;
        cog_node_init(&res, 0, 0, 0);
        int e = 0;
        int h = line_rec(g, (const double (*)[3])cv, &entry, F, tol, depth + 1, &res, &e, seen,
                         found);
        if (h == COG_HIT_NONE)
            return COG_HIT_NONE;
        if (h == COG_HIT_INNER) {
            cog_node_copy_result(out, &res);
            return COG_HIT_INNER;
        }
        int u = cur[e], x = cur[(e + 1) % 3];
        for (int pe = 0; pe < 3; pe++) {
            if (in3(tri_outer[pe], u) && in3(tri_outer[pe], x)) {
                cog_node_copy_result(out, &res);
                *edge = pe;
                return COG_HIT_BORDER;
            }
        }
        /* An inner edge: continue in the neighbour, rotated so that the
         * shared edge comes first. */
        int next = -1;
        for (int c = 0; c < 4; c++) {
            const int *t = tri_child[c];
            if (in3(t, u) && in3(t, x) && !(in3(cur, t[0]) && in3(cur, t[1]) && in3(cur, t[2])))
                next = c;
        }
        if (next < 0)
            return COG_HIT_NONE;
        const int *t = tri_child[next];
        for (int r = 0; r < 3; r++) {
            if (in3((int[3]){u, x, -1}, t[r]) && in3((int[3]){u, x, -1}, t[(r + 1) % 3])) {
                cur[0] = t[r];
                cur[1] = t[(r + 1) % 3];
                cur[2] = t[(r + 2) % 3];
                break;
            }
        }
        entry = res;
    }
    /* Loop bound reached (§3.4): the last border crossing stands in for the
     * end of the line. */
    cog_node_copy_result(out, &entry);
    found->n = 0;
    out->line = COG_NONE; /* an end of unknown line: it must not pass for a known one */
    return COG_HIT_INNER;
}

int cog_default_line_regions(const cog_geometry *g, cog_node *nint, const cog_node *nface,
                             const cog_node *n1, const cog_node *n2, const cog_node *n3,
                             int32_t regions[3], int *nregions)
{
    *nregions = 0;
    if (nface->face == COG_NONE)
        return COG_HIT_NONE;
    double v[3][3];
    memcpy(v[0], n1->x, sizeof v[0]);
    memcpy(v[1], n2->x, sizeof v[1]);
    memcpy(v[2], n3->x, sizeof v[2]);
    region_list seen = {0, {0}};
    /* The two sides of the entering face come first in the line's region
     * triple: beyond the crossing, then just before it on the edge. */
    regions_add(&seen, nface->region);
    cog_node c;
    double len = cog_dist3(n1->x, n2->x), back[3];
    double tb = seg_param(n1->x, n2->x, nface->x) - (len > 0 ? 16 * cog_geometry_tolerance(g) / len : 0);
    cog_lerp3(n1->x, n2->x, tb > 0 ? tb : 0, back);
    regions_add(&seen, cog_geometry_probe(g, &c, back, nface));
    int edge = 0;
    double tol = cog_geometry_line_tolerance(g);
    region_list found = {0, {0}};
    int h = line_rec(g, (const double (*)[3])v, nface, nface->face, tol, 0, nint, &edge, &seen,
                     &found);
    if (h == COG_HIT_BORDER)
        nint->line = COG_NONE;
    if (h == COG_HIT_INNER) {
        *nregions = found.n < 3 ? found.n : 3;
        memcpy(regions, found.r, (size_t)*nregions * sizeof *regions);
    }
    return h;
}

int cog_default_line(const cog_geometry *g, cog_node *nint, const cog_node *nface,
                     const cog_node *n1, const cog_node *n2, const cog_node *n3)
{
    int32_t r[3];
    int n;
    return cog_default_line_regions(g, nint, nface, n1, n2, n3, r, &n);
}

/* ------------------------------------------------------------------------ */
/* Default vertex: the same one dimension up (§3.5).                        */

/* Side s of a tetrahedron: vertices tet_side[s][0..2]; the remaining vertex
 * is tet_side[s][3]. */
static const int tet_side[4][4] = {{0, 1, 2, 3}, {0, 1, 3, 2}, {1, 2, 3, 0}, {2, 0, 3, 1}};

/* A point of line L on the triangle (a, b, c): a face crossing on its border
 * continued with line calls. */
static int find_line_on_tri(const cog_geometry *g, const double (*t)[3], cog_id L,
                            const double *avoid, cog_node *out, region_list *seen)
{
    double tol = cog_geometry_tolerance(g);
    int32_t limit = cog_geometry_walk_limit(g);
    for (int e = 0; e < 3; e++) {
        const double *s = t[e], *f = t[(e + 1) % 3], *o = t[(e + 2) % 3];
        double len = cog_dist3(s, f);
        if (!(len > 0))
            continue;
        double t0 = 0;
        for (int32_t it = 0; it < limit && t0 < 1; it++) {
            cog_node a, b, q, r, n3;
            cog_node_init(&a, 0, 0, 0);
            cog_node_init(&b, 0, 0, 0);
            cog_node_init(&q, 0, 0, 0);
            cog_lerp3(s, f, t0, a.x);
            memcpy(b.x, f, sizeof b.x);
            if (!cog_geometry_face(g, &q, &a, &b))
                break;
            regions_add(seen, q.region);
            cog_node_init(&n3, o[0], o[1], o[2]);
            cog_node_init(&r, 0, 0, 0);
            cog_node_init(&a, s[0], s[1], s[2]);
            if (cog_geometry_line(g, &r, &q, &a, &b, &n3) == COG_HIT_INNER && r.line == L &&
                L != COG_NONE && !(avoid && cog_dist3(r.x, avoid) <= 4 * cog_geometry_line_tolerance(g))) {
                cog_node_copy_result(out, &r);
                return 1;
            }
            double tq = seg_param(s, f, q.x);
            t0 = (tq > t0 ? tq : t0) + 4 * tol / len;
        }
    }
    return 0;
}

static const int tet_child[8][4] = {{0, 4, 5, 6}, {4, 1, 7, 8}, {5, 7, 2, 9}, {6, 8, 9, 3},
                                    {5, 8, 4, 6}, {5, 8, 6, 9}, {5, 8, 9, 7}, {5, 8, 7, 4}};
static const int tet_outer[4][6] = {{0, 1, 2, 4, 5, 7},
                                    {0, 1, 3, 4, 6, 8},
                                    {1, 2, 3, 7, 8, 9},
                                    {2, 0, 3, 5, 6, 9}};

static int in_n(const int *set, int n, int x)
{
    for (int i = 0; i < n; i++)
        if (set[i] == x)
            return 1;
    return 0;
}

/* Reorders child c so that its first three vertices are the triple tri. */
static int tet_orient(int c, const int tri[3], int out[4])
{
    const int *t = tet_child[c];
    int k = 0, rest = -1;
    for (int i = 0; i < 4; i++) {
        if (in_n(tri, 3, t[i]))
            k++;
        else
            rest = t[i];
    }
    if (k != 3)
        return 0;
    out[0] = tri[0];
    out[1] = tri[1];
    out[2] = tri[2];
    out[3] = rest;
    return 1;
}

/* Smallest barycentric coordinate of p in triangle (a, b, c), p projected
 * onto its plane. */
static double tri_min_bary(const double a[3], const double b[3], const double c[3],
                           const double p[3])
{
    double e1[3], e2[3], q[3];
    for (int k = 0; k < 3; k++) {
        e1[k] = b[k] - a[k];
        e2[k] = c[k] - a[k];
        q[k] = p[k] - a[k];
    }
    double d11 = 0, d12 = 0, d22 = 0, q1 = 0, q2 = 0;
    for (int k = 0; k < 3; k++) {
        d11 += e1[k] * e1[k];
        d12 += e1[k] * e2[k];
        d22 += e2[k] * e2[k];
        q1 += q[k] * e1[k];
        q2 += q[k] * e2[k];
    }
    double det = d11 * d22 - d12 * d12;
    if (det == 0)
        return -INFINITY;
    double b1 = (d22 * q1 - d12 * q2) / det, b2 = (d11 * q2 - d12 * q1) / det;
    double b0 = 1 - b1 - b2;
    double m = b0 < b1 ? b0 : b1;
    return m < b2 ? m : b2;
}

static int vertex_rec(const cog_geometry *g, const double (*v)[3], const cog_node *p, cog_id L,
                      double tol, int depth, cog_node *out, int *side, region_list *seen,
                      region_list *found)
{
    region_list local = *seen;
    for (int s = 1; s < 4; s++) {
        double t[3][3];
        for (int i = 0; i < 3; i++)
            memcpy(t[i], v[tet_side[s][i]], sizeof t[i]);
        if (find_line_on_tri(g, (const double (*)[3])t, L, p->x, out, &local)) {
            *side = s;
            return COG_HIT_BORDER;
        }
    }
    if (max_edge3(v, 4) <= tol || depth > 60) {
        region_list r = *seen;
        cog_node c;
        for (int i = 0; i < 4; i++)
            regions_add(&r, cog_geometry_probe(g, &c, v[i], NULL));
        for (int i = 0; i < local.n; i++)
            regions_add(&r, local.r[i]);
        double x[3];
        for (int k = 0; k < 3; k++)
            x[k] = 0.25 * (v[0][k] + v[1][k] + v[2][k] + v[3][k]);
        for (double sc = 2; r.n < 4 && sc <= 64; sc *= 2)
            for (int i = 0; i < 8; i++) {
                double y[3], sg = i < 4 ? sc : -sc;
                for (int k = 0; k < 3; k++)
                    y[k] = x[k] + sg * (v[i % 4][k] - x[k]);
                regions_add(&r, cog_geometry_probe(g, &c, y, NULL));
            }
        /* As for lines: the entry point, on the line, rather than the
         * centre of the smallest tetrahedron. */
        double *vs = out->value;
        int32_t nv = out->nvalue;
        cog_node_init(out, p->x[0], p->x[1], p->x[2]);
        out->value = vs;
        out->nvalue = nv;
        g->region(g->user, out, NULL);
        out->line = L;
        out->vertex = r.n >= 4 ? cog_default_vertex_id(r.r[0], r.r[1], r.r[2], r.r[3]) : COG_NONE;
        *found = r;
        return COG_HIT_INNER;
    }
    static const int pairs[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
    double w[10][3];
    for (int i = 0; i < 4; i++)
        memcpy(w[i], v[i], sizeof w[i]);
    for (int m = 0; m < 6; m++)
        for (int k = 0; k < 3; k++)
            w[4 + m][k] = v[pairs[m][0]][k] + SPLIT * (v[pairs[m][1]][k] - v[pairs[m][0]][k]);
    /* Which quarter of side 0 holds p: the one where p's smallest
     * barycentric coordinate is largest. */
    static const int quarters[4][3] = {{0, 4, 5}, {4, 1, 7}, {5, 7, 2}, {4, 7, 5}};
    int tri[3] = {0, 4, 5};
    double best = -INFINITY;
    for (int qi = 0; qi < 4; qi++) {
        double sc = tri_min_bary(w[quarters[qi][0]], w[quarters[qi][1]], w[quarters[qi][2]], p->x);
        if (sc > best) {
            best = sc;
            memcpy(tri, quarters[qi], sizeof tri);
        }
    }
    int cur = -1, ord[4] = {0, 0, 0, 0};
    for (int c = 0; c < 8 && cur < 0; c++)
        if (tet_orient(c, tri, ord))
            cur = c;
    if (cur < 0)
        return COG_HIT_NONE;
    cog_node entry = *p;
    entry.value = NULL;
    entry.nvalue = 0;
    int32_t limit = cog_geometry_walk_limit(g);
    for (int32_t it = 0; it < limit; it++) {
        double cv[4][3];
        for (int i = 0; i < 4; i++)
            memcpy(cv[i], w[ord[i]], sizeof cv[i]);
        cog_node res;
        cog_node_init(&res, 0, 0, 0);
        int s = 0;
        int h = vertex_rec(g, (const double (*)[3])cv, &entry, L, tol, depth + 1, &res, &s, seen,
                           found);
        if (h == COG_HIT_NONE)
            return COG_HIT_NONE;
        if (h == COG_HIT_INNER) {
            cog_node_copy_result(out, &res);
            return COG_HIT_INNER;
        }
        int st[3] = {ord[tet_side[s][0]], ord[tet_side[s][1]], ord[tet_side[s][2]]};
        for (int ps = 0; ps < 4; ps++) {
            if (in_n(tet_outer[ps], 6, st[0]) && in_n(tet_outer[ps], 6, st[1]) &&
                in_n(tet_outer[ps], 6, st[2])) {
                cog_node_copy_result(out, &res);
                *side = ps;
                return COG_HIT_BORDER;
            }
        }
        int next = -1;
        for (int c = 0; c < 8; c++)
            if (c != cur && tet_orient(c, st, ord))
                next = c;
        if (next < 0)
            return COG_HIT_NONE;
        tet_orient(next, st, ord);
        cur = next;
        entry = res;
    }
    cog_node_copy_result(out, &entry);
    out->vertex = COG_NONE;
    found->n = 0;
    return COG_HIT_INNER;
}

int cog_default_vertex_regions(const cog_geometry *g, cog_node *nint, const cog_node *nline,
                               const int32_t *line_regions, int nline_regions,
                               const cog_node *n1, const cog_node *n2, const cog_node *n3,
                               const cog_node *n4, int32_t regions[4], int *nregions)
{
    *nregions = 0;
    if (g->dim != 3 || nline->line == COG_NONE)
        return COG_HIT_NONE;
    double v[4][3];
    memcpy(v[0], n1->x, sizeof v[0]);
    memcpy(v[1], n2->x, sizeof v[1]);
    memcpy(v[2], n3->x, sizeof v[2]);
    memcpy(v[3], n4->x, sizeof v[3]);
    region_list seen = {0, {0}};
    for (int i = 0; i < nline_regions; i++)
        regions_add(&seen, line_regions[i]);
    int side = 0;
    double tol = cog_geometry_line_tolerance(g);
    region_list found = {0, {0}};
    int h = vertex_rec(g, (const double (*)[3])v, nline, nline->line, tol, 0, nint, &side, &seen,
                       &found);
    if (h == COG_HIT_BORDER)
        nint->vertex = COG_NONE;
    if (h == COG_HIT_INNER) {
        *nregions = found.n < 4 ? found.n : 4;
        memcpy(regions, found.r, (size_t)*nregions * sizeof *regions);
    }
    return h;
}

int cog_default_vertex(const cog_geometry *g, cog_node *nint, const cog_node *nline,
                       const cog_node *n1, const cog_node *n2, const cog_node *n3,
                       const cog_node *n4)
{
    int32_t lr[4], r[4];
    int nl = cog_default_id_regions(COG_KIND_LINE, nline->line, lr), n;
    return cog_default_vertex_regions(g, nint, nline, lr, nl, n1, n2, n3, n4, r, &n);
}

/* ------------------------------------------------------------------------ */
/* Wrappers.                                                                 */

int32_t cog_geometry_region(const cog_geometry *g, cog_node *nnew, const cog_node *nold)
{
    return g->region(g->user, nnew, nold);
}

int cog_geometry_face(const cog_geometry *g, cog_node *nint, const cog_node *n1,
                      const cog_node *n2)
{
    if (g->face)
        return g->face(g->user, nint, n1, n2);
    return cog_default_face(g, nint, n1, n2);
}

int cog_geometry_line(const cog_geometry *g, cog_node *nint, const cog_node *nface,
                      const cog_node *n1, const cog_node *n2, const cog_node *n3)
{
    if (g->line)
        return g->line(g->user, nint, nface, n1, n2, n3);
    return cog_default_line(g, nint, nface, n1, n2, n3);
}

int cog_geometry_vertex(const cog_geometry *g, cog_node *nint, const cog_node *nline,
                        const cog_node *n1, const cog_node *n2, const cog_node *n3,
                        const cog_node *n4)
{
    if (g->vertex)
        return g->vertex(g->user, nint, nline, n1, n2, n3, n4);
    return cog_default_vertex(g, nint, nline, n1, n2, n3, n4);
}

int cog_geometry_test(const cog_geometry *g, cog_kind kind_a, cog_id id_a, cog_kind kind_b,
                      cog_id id_b)
{
    if (g->test)
        return g->test(g->user, kind_a, id_a, kind_b, id_b);
    return cog_default_test(kind_a, id_a, kind_b, id_b);
}

cog_status cog_geometry_labels_in_box(const cog_geometry *g, const double lo[3],
                                      const double hi[3], int32_t *out, int32_t max,
                                      int32_t *count)
{
    if (!g->labels_in_box) {
        *count = -1;
        return COG_ERR_ARG;
    }
    return g->labels_in_box(g->user, lo, hi, out, max, count);
}
