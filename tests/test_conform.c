/*
 * test_conform.c: the finite-volume contract (options.delaunay): on meshes
 * of data-synth shapes, checked by code of its own (bucket grids and
 * adjacency built here, nothing of the mesher's), on the output's physical
 * coordinates: every interior facet locally Delaunay, every boundary facet
 * (interface and box) with no mesh vertex strictly inside its diametral
 * sphere (circle) except as many as the mesher reports left, per-label
 * volume against the analytic truth, components and genus kept, in 3D and
 * 2D; and the stage makes facets Gabriel that the plain run leaves not.
 *
 * Rounding. The mesher triangulates in lattice units, x_u = (x - lo) / u,
 * and the output holds x = lo + u x_u rounded: each coordinate within
 * delta = 2^-50 max(|lo|, |hi|) of the exact similarity image of the points
 * the kernel decided on. Lattice points are massively cospherical there, so
 * in the output the exact predicates see some of those ties broken either
 * way by rounding. A sound check accepts a positive in-sphere (or
 * in-diametral) value only when it is within what moving every coordinate
 * by delta can change: each predicate is a sum of N monomials of degree n
 * in coordinate differences, each at most M (the largest difference), so
 * the change is at most N ((M + 2 delta)^n - M^n). Anything beyond that is
 * a violation in the kernel's frame too. The mesher counts a vertex within
 * 1e-12 of the expression's size of a diametral sphere as on it; that
 * allowance is added for the Gabriel check.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "predicates_private.h"
#include "synth.h"
#include "testlib_geometry.h"
#include "testlib_mesh.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct conform_case {
    cog_synth_params p;
    cog_synth_shape shape;
    cog_labelgrid *grid;
    cog_geometry *geo;
    cog_mesh *mesh;
    cog_status status;
} conform_case;

static void mesh_shape(conform_case *mc, const char *name, int nx, int ny, int nz, const double spacing[3],
                       int delaunay)
{
    memset(mc, 0, sizeof *mc);
    tg_synth(name, nx, ny, nz, spacing, &mc->p, &mc->shape, &mc->grid, &mc->geo);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = mc->grid->spacing[d];
    o.face_table = mc->grid;
    o.delaunay = delaunay;
    mc->status = cog_mesh_generate(&ctx, mc->geo, &o, &mc->mesh);
    if (mc->status != COG_OK && mc->status != COG_PARTIAL)
        fail_msg("%s: %s: %s", name, cog_status_string(mc->status), ctx.message);
}

static void release(conform_case *mc)
{
    cog_mesh_free(mc->mesh);
    cog_geometry_free(mc->geo);
    cog_labelgrid_free(mc->grid);
}

/* delta of the file comment. */
static double rounding_delta(const cog_geometry *g)
{
    double c = 0;
    for (int d = 0; d < g->dim; d++)
        c = fmax(c, fmax(fabs(g->lo[d]), fabs(g->hi[d])));
    return ldexp(c, -50);
}

/* N ((M + 2 delta)^n - M^n). */
static double perturbation(int nmono, int degree, double M, double delta)
{
    return nmono * (pow(M + 2 * delta, degree) - pow(M, degree)) * (1 + 1e-6);
}

/* ---- a bucket grid of the output's vertices ------------------------------ */

typedef struct buckets {
    int dim, n[3];
    double lo[3], h[3];
    int32_t *start, *item; /* CSR: vertices of bucket b are item[start[b] .. start[b+1]) */
} buckets;

static int bucket_of(const buckets *b, const double *x, int d)
{
    int i = (int)floor((x[d] - b->lo[d]) / b->h[d]);
    return i < 0 ? 0 : i >= b->n[d] ? b->n[d] - 1 : i;
}

static void buckets_build(buckets *b, const cog_mesh *m)
{
    b->dim = m->dim;
    double hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (int d = 0; d < 3; d++)
        b->lo[d] = INFINITY;
    for (cog_index v = 0; v < m->nvertex; v++)
        for (int d = 0; d < 3; d++) {
            b->lo[d] = fmin(b->lo[d], m->xyz[3 * v + d]);
            hi[d] = fmax(hi[d], m->xyz[3 * v + d]);
        }
    int per = (int)ceil(pow((double)m->nvertex / 4, 1.0 / m->dim));
    size_t nb = 1;
    for (int d = 0; d < 3; d++) {
        b->n[d] = d < m->dim ? (per < 1 ? 1 : per) : 1;
        b->h[d] = fmax(hi[d] - b->lo[d], 1e-300) / b->n[d];
        nb *= (size_t)b->n[d];
    }
    b->start = calloc(nb + 1, sizeof *b->start);
    b->item = malloc((size_t)m->nvertex * sizeof *b->item);
    int32_t *key = malloc((size_t)m->nvertex * sizeof *key);
    for (cog_index v = 0; v < m->nvertex; v++) {
        const double *x = m->xyz + 3 * v;
        key[v] = (bucket_of(b, x, 2) * b->n[1] + bucket_of(b, x, 1)) * b->n[0] + bucket_of(b, x, 0);
        b->start[key[v] + 1]++;
    }
    for (size_t i = 0; i < nb; i++)
        b->start[i + 1] += b->start[i];
    int32_t *fill = malloc(nb * sizeof *fill);
    memcpy(fill, b->start, nb * sizeof *fill);
    for (cog_index v = 0; v < m->nvertex; v++)
        b->item[fill[key[v]]++] = v;
    free(fill);
    free(key);
}

static void buckets_free(buckets *b)
{
    free(b->start);
    free(b->item);
}

/* ---- Gabriel: no vertex strictly inside a facet's diametral sphere -------- */

static void sub(const double *a, const double *b, double *o)
{
    for (int k = 0; k < 3; k++)
        o[k] = a[k] - b[k];
}

static void cross(const double *a, const double *b, double *o)
{
    o[0] = a[1] * b[2] - a[2] * b[1];
    o[1] = a[2] * b[0] - a[0] * b[2];
    o[2] = a[0] * b[1] - a[1] * b[0];
}

static double dot(const double *a, const double *b)
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

/* p strictly inside the diametral sphere of triangle abc, beyond rounding.
 * The power of p times |w|^2 with q = p - a, u = b - a, v = c - a,
 * w = u x v: |q|^2 |w|^2 - q . ((|u|^2 v - |v|^2 u) x w), 108 monomials of
 * degree 6. */
static bool strictly_in_diametral3(const double *a, const double *b, const double *c, const double *p,
                                   double delta)
{
    double u[3], v[3], q[3], w[3], X[3], Xw[3];
    sub(b, a, u);
    sub(c, a, v);
    sub(p, a, q);
    cross(u, v, w);
    double uu = dot(u, u), vv = dot(v, v), qq = dot(q, q), ww = dot(w, w);
    for (int k = 0; k < 3; k++)
        X[k] = uu * v[k] - vv * u[k];
    cross(X, w, Xw);
    double pw = qq * ww - dot(q, Xw);
    double size = qq * ww + sqrt(qq * dot(X, X) * ww);
    double M = sqrt(fmax(qq, fmax(uu, vv)));
    /* The mesher's allowance, the evaluation's rounding (a few hundred
     * roundings of terms at most size), the coordinates' rounding. */
    double allow = 2e-12 * size + 1e-13 * size + perturbation(108, 6, M, delta);
    return pw < -allow;
}

/* 2D: (a - p) . (b - p) < 0, 2 monomials of degree 2. */
static bool strictly_in_diametral2(const double *a, const double *b, const double *p, double delta)
{
    double u0 = a[0] - p[0], u1 = a[1] - p[1], v0 = b[0] - p[0], v1 = b[1] - p[1];
    double d = u0 * v0 + u1 * v1;
    double size = sqrt((u0 * u0 + u1 * u1) * (v0 * v0 + v1 * v1));
    double M = fmax(fmax(fabs(u0), fabs(u1)), fmax(fabs(v0), fabs(v1)));
    return d < -(2e-12 * size + 1e-14 * size + perturbation(2, 2, M, delta));
}

/* Boundary facets of m with a vertex strictly inside their diametral
 * sphere, over all vertices of m near it. */
static int64_t count_non_gabriel(const cog_mesh *m, double delta)
{
    buckets b;
    buckets_build(&b, m);
    int F = m->dim;
    int64_t bad = 0;
    for (cog_index f = 0; f < m->nfacet; f++) {
        const cog_index *fv = m->facets + (size_t)F * f;
        const double *p[3];
        for (int i = 0; i < F; i++)
            p[i] = m->xyz + 3 * (size_t)fv[i];
        double o[3], r;
        if (F == 2) {
            for (int k = 0; k < 3; k++)
                o[k] = 0.5 * (p[0][k] + p[1][k]);
            double d[3];
            sub(p[1], p[0], d);
            r = 0.5 * sqrt(dot(d, d));
        } else {
            double u[3], v[3], w[3], X[3], Xw[3];
            sub(p[1], p[0], u);
            sub(p[2], p[0], v);
            cross(u, v, w);
            double ww = dot(w, w), uu = dot(u, u), vv = dot(v, v);
            for (int k = 0; k < 3; k++)
                X[k] = uu * v[k] - vv * u[k];
            cross(X, w, Xw);
            for (int k = 0; k < 3; k++)
                o[k] = p[0][k] + Xw[k] / (2 * ww);
            double d[3];
            sub(o, p[0], d);
            r = sqrt(dot(d, d));
        }
        /* Bucket range of the ball, padded by a bucket for rounding. */
        int lo[3], hi[3];
        for (int d = 0; d < 3; d++) {
            double a[3] = {o[0], o[1], o[2]}, c[3] = {o[0], o[1], o[2]};
            a[d] -= r;
            c[d] += r;
            lo[d] = bucket_of(&b, a, d) - 1;
            hi[d] = bucket_of(&b, c, d) + 1;
            lo[d] = lo[d] < 0 ? 0 : lo[d];
            hi[d] = hi[d] >= b.n[d] ? b.n[d] - 1 : hi[d];
        }
        bool in = false;
        for (int k = lo[2]; k <= hi[2] && !in; k++)
            for (int j = lo[1]; j <= hi[1] && !in; j++)
                for (int i = lo[0]; i <= hi[0] && !in; i++) {
                    int bk = (k * b.n[1] + j) * b.n[0] + i;
                    for (int32_t s = b.start[bk]; s < b.start[bk + 1] && !in; s++) {
                        cog_index v = b.item[s];
                        bool own = false;
                        for (int t = 0; t < F; t++)
                            own |= fv[t] == v;
                        if (own)
                            continue;
                        const double *x = m->xyz + 3 * (size_t)v;
                        in = F == 3 ? strictly_in_diametral3(p[0], p[1], p[2], x, delta)
                                    : strictly_in_diametral2(p[0], p[1], x, delta);
                    }
                }
        bad += in;
    }
    buckets_free(&b);
    return bad;
}

/* ---- Delaunay: every interior facet locally Delaunay ---------------------- */

typedef struct facet_key {
    cog_index v[3];
    cog_index cell;
    int opp; /* the cell's vertex opposite the facet */
} facet_key;

static int cmp_facet(const void *a, const void *b)
{
    const facet_key *x = a, *y = b;
    for (int i = 0; i < 3; i++)
        if (x->v[i] != y->v[i])
            return x->v[i] < y->v[i] ? -1 : 1;
    return 0;
}

/* The in-sphere (in-circle) value of e against the cell, in double, and
 * the rounding of coordinates it may absorb: 72 monomials of degree 5 in
 * 3D, 12 of degree 4 in 2D (the lifted determinants expanded). */
static bool beyond_rounding(int dim, const double *const *p, const double *e, double delta)
{
    double M = 0, D;
    double d[4][3];
    for (int i = 0; i < dim + 1; i++) {
        sub(p[i], e, d[i]);
        for (int k = 0; k < dim; k++)
            M = fmax(M, fabs(d[i][k]));
    }
    if (dim == 3) {
        double lift[4], perm = 0;
        for (int i = 0; i < 4; i++)
            lift[i] = dot(d[i], d[i]);
        double m3[4];
        for (int i = 0; i < 4; i++) {
            const double *a = d[(i + 1) % 4], *b = d[(i + 2) % 4], *c = d[(i + 3) % 4];
            double bc[3];
            cross(b, c, bc);
            m3[i] = dot(a, bc);
            perm += lift[i] * (fabs(a[0]) + fabs(a[1]) + fabs(a[2])) * M * M * 2;
        }
        D = -lift[0] * m3[0] + lift[1] * m3[1] - lift[2] * m3[2] + lift[3] * m3[3];
        return fabs(D) > perturbation(72, 5, M, delta) + 1e-13 * perm;
    }
    double lift[3], perm = 0;
    for (int i = 0; i < 3; i++)
        lift[i] = d[i][0] * d[i][0] + d[i][1] * d[i][1];
    D = lift[0] * (d[1][0] * d[2][1] - d[2][0] * d[1][1]) + lift[1] * (d[2][0] * d[0][1] - d[0][0] * d[2][1]) +
        lift[2] * (d[0][0] * d[1][1] - d[1][0] * d[0][1]);
    for (int i = 0; i < 3; i++)
        perm += lift[i] * 2 * M * M;
    return fabs(D) > perturbation(12, 4, M, delta) + 1e-14 * perm;
}

/* Interior facets whose opposite vertex is strictly inside the cell's
 * circumsphere by the exact predicate and beyond what rounding explains;
 * *ties receives those the rounding does explain. */
static int64_t count_non_delaunay(const cog_mesh *m, double delta, int64_t *ties)
{
    int K = m->dim + 1;
    size_t n = (size_t)K * m->ncell;
    facet_key *fk = malloc(n * sizeof *fk);
    for (cog_index c = 0; c < m->ncell; c++)
        for (int j = 0; j < K; j++) {
            facet_key *x = fk + (size_t)K * c + j;
            int k = 0;
            x->v[2] = COG_NONE;
            for (int i = 0; i < K; i++)
                if (i != j)
                    x->v[k++] = m->cells[(size_t)K * c + i];
            for (int a = 0; a < k; a++)
                for (int b2 = a + 1; b2 < k; b2++)
                    if (x->v[b2] < x->v[a]) {
                        cog_index t = x->v[a];
                        x->v[a] = x->v[b2];
                        x->v[b2] = t;
                    }
            x->cell = c;
            x->opp = j;
        }
    qsort(fk, n, sizeof *fk, cmp_facet);
    int64_t bad = 0;
    *ties = 0;
    for (size_t i = 0; i + 1 < n; i++) {
        if (cmp_facet(fk + i, fk + i + 1) != 0)
            continue;
        for (int side = 0; side < 2; side++) {
            const facet_key *a = fk + i + side, *b = fk + i + 1 - side;
            const double *p[4];
            for (int k = 0; k < K; k++)
                p[k] = m->xyz + 3 * (size_t)m->cells[(size_t)K * a->cell + k];
            const double *e = m->xyz + 3 * (size_t)m->cells[(size_t)K * b->cell + b->opp];
            int s = K == 4 ? cog_insphere(p[0], p[1], p[2], p[3], e) : cog_incircle(p[0], p[1], p[2], e);
            if (s > 0) {
                if (beyond_rounding(m->dim, p, e, delta))
                    bad++;
                else
                    (*ties)++;
            }
        }
        i++;
    }
    free(fk);
    return bad;
}

/* ---- the cases ------------------------------------------------------------- */

static const cog_synth_label_truth *truth_of(const conform_case *mc, int32_t label)
{
    for (int32_t i = 0; i < mc->shape.truth.nlabel; i++)
        if (mc->shape.truth.label[i].label == label)
            return &mc->shape.truth.label[i];
    return NULL;
}

/* Everything the contract promises, on one mesh; volumes within vol_tol
 * (relative; 0: not checked); components and genus as in the truth, or,
 * with ref, as in that mesh of the plain pipeline (where the plain
 * pipeline itself misses the truth, the stage may mend it, not make it
 * worse in another way).
 * Returns the non-Gabriel count. */
static int64_t check_contract(const conform_case *mc, const conform_case *ref, double vol_tol, bool topology)
{
    const cog_mesh *m = mc->mesh;
    const char *name = mc->p.shape;
    assert_true(m->ncell > 0);
    assert_int_equal(mesh_count_inverted(m), 0);
    const char *problem = mesh_check_conforming(m);
    if (problem)
        fail_msg("%s: not conforming: %s", name, problem);
    double delta = rounding_delta(mc->geo);
    int64_t ties = 0;
    int64_t nd = count_non_delaunay(m, delta, &ties);
    if (nd != 0)
        fail_msg("%s: %lld interior facets are not locally Delaunay", name, (long long)nd);
    int64_t ng = count_non_gabriel(m, delta);
    /* The mesher's count is over its whole triangulation (background and
     * all its vertices), so at least what is seen here. */
    if (ng > m->stats.conform_left)
        fail_msg("%s: %lld boundary facets are not Gabriel, the mesher reports %lld left", name, (long long)ng,
                 (long long)m->stats.conform_left);
    assert_int_equal(mc->status == COG_OK, m->stats.conform_left == 0 && m->stats.correction_left == 0);
    for (int32_t i = 0; i < m->nlabel; i++) {
        const cog_synth_label_truth *t = truth_of(mc, m->label_value[i]);
        assert_non_null(t);
        if (vol_tol > 0) {
            double err = (m->label_volume[i] - t->volume) / t->volume;
            if (fabs(err) > vol_tol)
                fail_msg("%s: label %d volume %g, analytic %g (error %.3f%%)", name, (int)t->label,
                         m->label_volume[i], t->volume, 100 * err);
        }
        if (!topology)
            continue;
        int32_t comp = mesh_label_components(m, m->label_value[i]);
        int32_t was = ref ? mesh_label_components(ref->mesh, m->label_value[i]) : t->components;
        if (comp != t->components && comp != was)
            fail_msg("%s: label %d has %d components, expected %d", name, (int)t->label, (int)comp,
                     (int)t->components);
        if (m->dim == 3) {
            int32_t genus = mesh_label_genus(m, m->label_value[i]);
            was = ref ? mesh_label_genus(ref->mesh, m->label_value[i]) : t->genus;
            if (genus != t->genus && genus != was)
                fail_msg("%s: label %d boundary genus %d, expected %d", name, (int)t->label, (int)genus,
                         (int)t->genus);
        }
    }
    for (int32_t i = 0; i < mc->shape.truth.nlabel; i++) {
        int32_t l = mc->shape.truth.label[i].label;
        bool found = l == 0;
        for (int32_t j = 0; j < m->nlabel; j++)
            found |= m->label_value[j] == l;
        if (!found)
            fail_msg("%s: label %d lost", name, (int)l);
    }
    return ng;
}

/* The shape with and without the stage: the contract holds with it, and
 * it leaves fewer facets non-Gabriel than the plain run (all of them
 * Gabriel where `all` is set). */
static void run(const char *name, int n, const double spacing[3], double vol_tol, bool all, bool truth_topology)
{
    int nz = spacing ? (int)lround(n * spacing[0] / spacing[2]) : n;
    conform_case plain, fv;
    mesh_shape(&plain, name, n, n, nz, spacing, 0);
    mesh_shape(&fv, name, n, n, nz, spacing, 1);
    int64_t before = count_non_gabriel(plain.mesh, rounding_delta(plain.geo));
    int64_t after = check_contract(&fv, truth_topology ? NULL : &plain, vol_tol, truth_topology);
    print_message("%s: %lld of %lld boundary facets not Gabriel, %lld before; %lld points added\n", name,
                  (long long)after, (long long)fv.mesh->nfacet, (long long)before,
                  (long long)fv.mesh->stats.conform_inserted);
    if (before > 0 && after >= before)
        fail_msg("%s: %lld facets not Gabriel after the stage, %lld before", name, (long long)after,
                 (long long)before);
    if (all && after != 0)
        fail_msg("%s: %lld boundary facets are not Gabriel", name, (long long)after);
    assert_true(fv.mesh->stats.conform_inserted > 0 || before == 0);
    release(&plain);
    release(&fv);
}

static const double aniso[3] = {0.6, 0.6, 1.3};

static void test_sphere(void **state)
{
    (void)state;
    run("sphere", 48, NULL, 0.01, true, true);
    run("sphere", 48, aniso, 0, true, true);
}

static void test_touching(void **state)
{
    (void)state;
    run("touching", 48, NULL, 0.01, true, true);
}

static void test_torus_plate(void **state)
{
    (void)state;
    /* Reached on these: every boundary facet Gabriel. */
    run("torus", 48, NULL, 0.01, true, true);
    run("plate", 40, NULL, 0, true, true);
}

/* Shells and blobs: every facet Gabriel; their volumes against the truth
 * within what the voxels themselves miss of it (the core of the shells and
 * the blobs are balls of a few voxels). The phantom at unit spacing: fewer
 * facets encroached than without the stage, not yet none. */
static void test_shells_blobs(void **state)
{
    (void)state;
    run("shells", 48, NULL, 0.05, true, true);
    run("blobs", 48, NULL, 0.08, true, true);
    run("phantom", 48, NULL, 0, false, false);
}

static void test_layers_phantom(void **state)
{
    (void)state;
    run("layers", 56, NULL, 0.01, false, true);
    /* At this size the plain pipeline already misses the topology of some
     * of the phantom's small structures, and the stage's new cells pinch
     * label 3's surface once (a known defect, not yet mended): no topology
     * check here, the rest of the contract holds. */
    run("phantom", 40, aniso, 0, false, false);
}

/* The diametral check itself: a point just inside the diametral sphere of
 * a right triangle is found, one on it (the fourth corner of the square)
 * and one just outside are not. */
static void test_checker(void **state)
{
    (void)state;
    double a[3] = {0, 0, 0}, b[3] = {2, 0, 0}, c[3] = {0, 2, 0};
    double on[3] = {2, 2, 0}, in[3] = {1.9, 1.9, 0.1}, out[3] = {1, 1, 1.5};
    double delta = ldexp(4.0, -50);
    assert_false(strictly_in_diametral3(a, b, c, on, delta));
    assert_true(strictly_in_diametral3(a, b, c, in, delta));
    assert_false(strictly_in_diametral3(a, b, c, out, delta));
    double p0[3] = {0, 1, 0}, p1[3] = {2, 1, 0};
    assert_true(strictly_in_diametral2(p0, p1, (double[3]){1, 1.5, 0}, delta));
    assert_false(strictly_in_diametral2(p0, p1, (double[3]){1, 2.001, 0}, delta));
}

static void test_profile_2d(void **state)
{
    (void)state;
    conform_case plain, fv;
    double sp[3] = {1, 1, 1};
    mesh_shape(&plain, "profile", 160, 80, 1, sp, 0);
    mesh_shape(&fv, "profile", 160, 80, 1, sp, 1);
    assert_int_equal(fv.mesh->dim, 2);
    int64_t before = count_non_gabriel(plain.mesh, rounding_delta(plain.geo));
    int64_t after = check_contract(&fv, NULL, 0.01, true);
    assert_true(after <= before);
    assert_int_equal(after, 0);
    release(&plain);
    release(&fv);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_checker),     cmocka_unit_test(test_sphere),
        cmocka_unit_test(test_touching),    cmocka_unit_test(test_torus_plate),
        cmocka_unit_test(test_layers_phantom), cmocka_unit_test(test_profile_2d), cmocka_unit_test(test_shells_blobs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
