/*
 * test_geometry_compose.c: the implicit, trivial, boolean/override and
 * pixmap geometries (Schmelzer §3.3, §3.8, §4; cogeometry §2.5): faces
 * against analytic sphere roots, function values carried by nodes, the §3.6
 * rule through compositions, ownership of operands, and colour images
 * through a palette.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cogmesh.h"
#include "testlib_geometry.h"

typedef struct sphere {
    double c[3], r;
    int calls_freed;
} sphere;

static double sphere_f(void *user, const double x[3])
{
    const sphere *s = user;
    double dx = x[0] - s->c[0], dy = x[1] - s->c[1], dz = x[2] - s->c[2];
    return dx * dx + dy * dy + dz * dz - s->r * s->r;
}

static void sphere_free(void *user)
{
    free(user);
}

static const double LO[3] = {0, 0, 0}, HI[3] = {10, 10, 10};

static cog_geometry *ball(double cx, double cy, double cz, double r, int32_t in, int32_t out)
{
    sphere *s = calloc(1, sizeof *s);
    assert_non_null(s);
    s->c[0] = cx;
    s->c[1] = cy;
    s->c[2] = cz;
    s->r = r;
    cog_geometry *g = NULL;
    assert_int_equal(cog_implicit_geometry_create(NULL, 3, LO, HI, sphere_f, s, sphere_free, in, out, &g),
                     COG_OK);
    g->accuracy.tolerance = 1e-12;
    return g;
}

/* Parameters in [0, 1] where segment a -> b meets sphere (c, r), ascending;
 * returns their number. */
static int sphere_roots(const double a[3], const double b[3], const double c[3], double r,
                        double t[2])
{
    double d[3], p[3], A = 0, B = 0, C = -r * r;
    for (int k = 0; k < 3; k++) {
        d[k] = b[k] - a[k];
        p[k] = a[k] - c[k];
        A += d[k] * d[k];
        B += 2 * d[k] * p[k];
        C += p[k] * p[k];
    }
    double disc = B * B - 4 * A * C;
    if (disc <= 0 || A == 0)
        return 0;
    double s = sqrt(disc), t0 = (-B - s) / (2 * A), t1 = (-B + s) / (2 * A);
    int n = 0;
    if (t0 >= 0 && t0 <= 1)
        t[n++] = t0;
    if (t1 >= 0 && t1 <= 1)
        t[n++] = t1;
    return n;
}

static double dist3(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

static void test_implicit_ball(void **state)
{
    (void)state;
    cog_geometry *g = ball(5, 5, 5, 3, 1, 0);
    double c[3] = {5, 5, 5};
    tg_rng r = {41};
    int crossings = 0;
    for (int it = 0; it < 20000; it++) {
        double a[3], b[3];
        for (int k = 0; k < 3; k++) {
            a[k] = tg_range(&r, 0, 10);
            b[k] = tg_range(&r, 0, 10);
        }
        double val = -1;
        cog_node n1, n2, ni;
        cog_node_init(&n1, a[0], a[1], a[2]);
        cog_node_init(&n2, b[0], b[1], b[2]);
        n1.value = &val;
        n1.nvalue = 1;
        int32_t ra = cog_geometry_region(g, &n1, NULL);
        /* The node carries f(x) as its function value. */
        assert_true(fabs(val - sphere_f(&(sphere){{5, 5, 5}, 3, 0}, a)) < 1e-12);
        assert_int_equal(ra, val < 0 ? 1 : 0);
        double t[2];
        int nr = sphere_roots(a, b, c, 3, t);
        double fi = 7;
        cog_node_init(&ni, 0, 0, 0);
        ni.value = &fi;
        ni.nvalue = 1;
        int32_t rb = cog_geometry_region(g, &n2, NULL);
        int hit = cog_geometry_face(g, &ni, &n1, &n2);
        /* Only the ends are probed by default: a chord between two outside
         * ends may be missed, a change of region never. */
        if (ra != rb)
            assert_int_equal(hit, 1);
        if (!hit)
            continue;
        assert_true(nr > 0);
        double x[3];
        for (int k = 0; k < 3; k++)
            x[k] = a[k] + t[0] * (b[k] - a[k]);
        assert_true(dist3(x, ni.x) < 1e-9);
        assert_true(fabs(fi) < 1e-8);
        assert_int_equal(ni.region, 1 - ra);
        assert_int_equal(ni.face, cog_default_face_id(0, 1));
        crossings++;
    }
    if (crossings <= 3000)
        fail_msg("%d crossings", crossings);
    cog_geometry_free(g);
}

static void test_implicit_2d_and_checks(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_geometry *g = NULL;
    sphere *s = calloc(1, sizeof *s);
    s->c[0] = 2;
    s->c[1] = 3;
    s->r = 1;
    assert_int_equal(cog_implicit_geometry_create(&ctx, 2, LO, HI, sphere_f, s, sphere_free, 4, 4, &g),
                     COG_ERR_ARG); /* inside == outside; s freed by the call */
    assert_null(g);
    s = calloc(1, sizeof *s);
    s->c[0] = 2;
    s->c[1] = 3;
    s->r = 1;
    assert_int_equal(cog_implicit_geometry_create(&ctx, 2, LO, HI, sphere_f, s, sphere_free, 4, 9, &g),
                     COG_OK);
    assert_int_equal(g->dim, 2);
    assert_true(g->lo[2] == 0 && g->hi[2] == 0);
    cog_node n1, n2, ni;
    cog_node_init(&n1, 0.5, 3, 0);
    cog_node_init(&n2, 2, 3, 0);
    cog_node_init(&ni, 0, 0, 0);
    assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 1);
    assert_true(fabs(ni.x[0] - 1) < 1e-8);
    assert_int_equal(ni.region, 4);
    assert_true(ni.x[2] == 0);
    cog_geometry_free(g);
}

static void test_trivial(void **state)
{
    (void)state;
    cog_geometry *g = NULL;
    assert_int_equal(cog_trivial_geometry_create(NULL, 3, LO, HI, 17, &g), COG_OK);
    cog_node n1, n2, ni;
    cog_node_init(&n1, 1, 2, 3);
    cog_node_init(&n2, 9, 8, 7);
    assert_int_equal(cog_geometry_region(g, &n1, NULL), 17);
    assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 0);
    int32_t out[2], count = 0;
    assert_int_equal(cog_geometry_labels_in_box(g, LO, HI, out, 2, &count), COG_OK);
    assert_int_equal(count, 1);
    assert_int_equal(out[0], 17);
    cog_geometry_free(g);
    double bad[3] = {0, 20, 0};
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_trivial_geometry_create(&ctx, 3, HI, bad, 1, &g), COG_ERR_ARG);
    assert_true(ctx.message[0] != 0);
}

/* Reference for compositions of two balls: the first sphere root where the
 * combined region changes, from the analytic roots of both spheres. */
typedef int32_t (*combine_fn)(int in_a, int in_b);

static int32_t region_ref(combine_fn f, const double x[3], const double ca[3], double ra,
                          const double cb[3], double rb)
{
    int ia = dist3(x, ca) < ra, ib = dist3(x, cb) < rb;
    return f(ia, ib);
}

static int32_t u_fn(int ia, int ib) { return ia ? 1 : (ib ? 2 : 0); }
static int32_t i_fn(int ia, int ib) { return ia && ib ? 1 : 0; }
static int32_t d_fn(int ia, int ib) { return ia && !ib ? 1 : 0; }

static void check_boolean(cog_boolean_op op, combine_fn f, uint64_t seed)
{
    double ca[3] = {4.2, 5, 5}, cb[3] = {6.1, 5.3, 4.8};
    double rA = 2.5, rB = 2.2;
    cog_geometry *a = ball(ca[0], ca[1], ca[2], rA, 1, 0);
    cog_geometry *b = ball(cb[0], cb[1], cb[2], rB, 2, 0);
    cog_geometry *g = NULL;
    assert_int_equal(cog_boolean_geometry_create(NULL, op, a, 0, b, 0, &g), COG_OK);
    g->accuracy.tolerance = 1e-12;
    tg_rng r = {seed};
    int crossings = 0;
    for (int it = 0; it < 20000; it++) {
        double p[3], q[3];
        for (int k = 0; k < 3; k++) {
            p[k] = tg_range(&r, 0.5, 9.5);
            q[k] = p[k] + tg_range(&r, -4, 4);
        }
        /* The implicit operands probe only the ends of what they are given:
         * keep segments that meet each sphere at most once, so that every
         * operand crossing is seen. */
        double tt0[2];
        if (sphere_roots(p, q, ca, rA, tt0) > 1 || sphere_roots(p, q, cb, rB, tt0) > 1)
            continue;
        cog_node n1, n2, ni;
        cog_node_init(&n1, p[0], p[1], p[2]);
        cog_node_init(&n2, q[0], q[1], q[2]);
        int32_t r0 = cog_geometry_region(g, &n1, NULL);
        assert_int_equal(r0, region_ref(f, p, ca, rA, cb, rB));
        int32_t r1 = cog_geometry_region(g, &n2, NULL);
        double ts[4], tt[2];
        int nt = 0, k;
        k = sphere_roots(p, q, ca, rA, tt);
        for (int i = 0; i < k; i++)
            ts[nt++] = tt[i];
        k = sphere_roots(p, q, cb, rB, tt);
        for (int i = 0; i < k; i++)
            ts[nt++] = tt[i];
        for (int i = 1; i < nt; i++)
            for (int j = i; j > 0 && ts[j - 1] > ts[j]; j--) {
                double s = ts[j];
                ts[j] = ts[j - 1];
                ts[j - 1] = s;
            }
        double expect = -1;
        for (int i = 0; i < nt && expect < 0; i++) {
            double y[3];
            for (int d = 0; d < 3; d++)
                y[d] = p[d] + (ts[i] + 1e-9) * (q[d] - p[d]);
            if (region_ref(f, y, ca, rA, cb, rB) != r0)
                expect = ts[i];
        }
        cog_node_init(&ni, 0, 0, 0);
        int hit = cog_geometry_face(g, &ni, &n1, &n2);
        if (r0 != r1)
            assert_int_equal(hit, 1);
        if (expect < 0) {
            assert_int_equal(hit, 0);
            continue;
        }
        assert_int_equal(hit, 1);
        double x[3];
        for (int d = 0; d < 3; d++)
            x[d] = p[d] + expect * (q[d] - p[d]);
        assert_true(dist3(x, ni.x) < 1e-9);
        assert_true(ni.region != r0);
        assert_int_equal(ni.face, cog_default_face_id(r0, ni.region));
        crossings++;
    }
    if (crossings <= 1000)
        fail_msg("%d crossings", crossings);
    int32_t out[8], count = 0;
    assert_int_equal(cog_geometry_labels_in_box(g, LO, HI, out, 8, &count), COG_OK);
    assert_true(count >= 2);
    cog_geometry_free(g); /* frees both operands (checked under ASan) */
}

static void test_boolean_union(void **state)
{
    (void)state;
    check_boolean(COG_BOOL_UNION, u_fn, 51);
}

static void test_boolean_intersection(void **state)
{
    (void)state;
    check_boolean(COG_BOOL_INTERSECTION, i_fn, 52);
}

static void test_boolean_difference(void **state)
{
    (void)state;
    check_boolean(COG_BOOL_DIFFERENCE, d_fn, 53);
}

typedef struct ball_grid {
    double c[3], r;
} ball_grid;

static int32_t grid_ball_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    const ball_grid *b = user;
    double dx = i - b->c[0], dy = j - b->c[1], dz = k - b->c[2];
    return dx * dx + dy * dy + dz * dz <= b->r * b->r ? 3 : 1;
}

/* Override: an implicit ball (region 7 in 8) pasted into region 1 of a
 * voxel geometry; region 3 of the grid stays. */
static void test_override_on_voxels(void **state)
{
    (void)state;
    ball_grid bg = {{4, 4.5, 5}, 2.6};
    cog_labelgrid *grid = tg_grid(11, 11, 11, grid_ball_fn, &bg);
    cog_geometry *v = NULL;
    assert_int_equal(cog_voxel_geometry_create(NULL, grid, &v), COG_OK);
    cog_geometry *cut = ball(6.5, 5, 5, 2.0, 7, 8);
    cog_geometry *g = NULL;
    assert_int_equal(cog_boolean_geometry_create(NULL, COG_BOOL_OVERRIDE, v, 1, cut, 0, &g), COG_OK);
    tg_rng r = {61};
    int differing = 0;
    for (int it = 0; it < 30000; it++) {
        double p[3], q[3];
        for (int k = 0; k < 3; k++) {
            p[k] = tg_range(&r, 0, 10);
            q[k] = fmin(10, fmax(0, p[k] + tg_range(&r, -3, 3)));
        }
        double tt0[2];
        if (sphere_roots(p, q, (double[3]){6.5, 5, 5}, 2.0, tt0) > 1)
            continue; /* a chord the implicit operand's ends do not see */
        cog_node n1, n2, ni, t;
        cog_node_init(&n1, p[0], p[1], p[2]);
        cog_node_init(&n2, q[0], q[1], q[2]);
        cog_node_init(&t, p[0], p[1], p[2]);
        int32_t rv = cog_geometry_region(v, &t, NULL);
        int32_t r0 = cog_geometry_region(g, &n1, NULL);
        int32_t expect = rv == 1 ? (dist3(p, (double[3]){6.5, 5, 5}) < 2.0 ? 7 : 8) : rv;
        if (r0 != expect)
            fail_msg("at %g %g %g: %d, expected %d (grid %d)", p[0], p[1], p[2], r0, expect, rv);
        int32_t r1 = cog_geometry_region(g, &n2, NULL);
        cog_node_init(&ni, 0, 0, 0);
        int hit = cog_geometry_face(g, &ni, &n1, &n2);
        if (r0 != r1) {
            differing++;
            assert_int_equal(hit, 1);
        }
        if (hit) {
            int32_t pr[4];
            assert_int_equal(cog_default_id_regions(COG_KIND_FACE, ni.face, pr), 2);
            assert_true(pr[0] == r0 || pr[1] == r0);
            assert_true(ni.region != r0);
            /* The crossing is a real change: just before it the region is r0. */
            double len = dist3(p, q), y[3];
            for (int d = 0; d < 3; d++)
                y[d] = ni.x[d] - 1e-7 * (q[d] - p[d]) / len;
            cog_node_init(&t, y[0], y[1], y[2]);
            assert_int_equal(cog_geometry_region(g, &t, NULL), r0);
        }
    }
    if (differing <= 2000)
        fail_msg("%d differing", differing);
    cog_geometry_free(g);
    cog_labelgrid_free(grid);
}

static void test_boolean_checks(void **state)
{
    (void)state;
    cog_geometry *a = NULL, *b = NULL, *g = (cog_geometry *)1;
    double lo2[3] = {0, 0, 0}, hi2[3] = {1, 1, 0};
    assert_int_equal(cog_trivial_geometry_create(NULL, 3, LO, HI, 1, &a), COG_OK);
    assert_int_equal(cog_trivial_geometry_create(NULL, 2, lo2, hi2, 2, &b), COG_OK);
    cog_context ctx;
    cog_context_init(&ctx);
    /* Mismatched dimensions: refused, and both operands freed (ASan). */
    assert_int_equal(cog_boolean_geometry_create(&ctx, COG_BOOL_UNION, a, 0, b, 0, &g), COG_ERR_ARG);
    assert_null(g);
    assert_true(strstr(ctx.message, "dimension") != NULL);
}

/* A 12x8 RGB image: left third red, middle green, right blue; a palette
 * maps them to labels 10, 20, 30. */
static void make_image(uint8_t *px, int channels, int noise)
{
    for (int j = 0; j < 8; j++)
        for (int i = 0; i < 12; i++) {
            uint8_t *p = px + channels * (i + 12 * j);
            int c = i < 4 ? 0 : (i < 8 ? 1 : 2);
            p[0] = c == 0 ? 255 : 0;
            p[1] = c == 1 ? 255 : 0;
            p[2] = c == 2 ? 255 : 0;
            if (noise) {
                p[0] = (uint8_t)(p[0] ? p[0] - (i + j) % 7 : (i * j) % 9);
                p[2] = (uint8_t)(p[2] ? p[2] - (i * 3 + j) % 5 : (i + 2 * j) % 6);
            }
            if (channels == 4)
                p[3] = 128;
        }
}

static void test_pixmap(void **state)
{
    (void)state;
    cog_palette_entry e[3] = {{{255, 0, 0}, 10, "red"}, {{0, 255, 0}, 20, "green"}, {{0, 0, 255}, 30, "blue"}};
    cog_palette pal = {3, e};
    uint8_t px[12 * 8 * 4];
    double sp[2] = {0.5, 2}, org[2] = {1, -3};
    for (int variant = 0; variant < 3; variant++) {
        int channels = variant == 1 ? 4 : 3;
        make_image(px, channels, variant == 2);
        cog_geometry *g = NULL;
        cog_context ctx;
        cog_context_init(&ctx);
        assert_int_equal(cog_pixmap_geometry_create(&ctx, px, 12, 8, channels, &pal, variant == 2, sp, org, &g),
                         COG_OK);
        assert_int_equal(g->dim, 2);
        assert_true(fabs(g->hi[0] - (1 + 11 * 0.5)) < 1e-12);
        for (int j = 0; j < 8; j++)
            for (int i = 0; i < 12; i++) {
                cog_node n;
                cog_node_init(&n, 1 + 0.5 * i, -3 + 2.0 * j, 0);
                assert_int_equal(cog_geometry_region(g, &n, NULL), i < 4 ? 10 : (i < 8 ? 20 : 30));
            }
        /* The boundary between pixel columns 3 and 4 is at column 3.5. */
        cog_node n1, n2, ni;
        cog_node_init(&n1, 1.2, 2.0, 0);
        cog_node_init(&n2, 6.3, 5.1, 0);
        cog_node_init(&ni, 0, 0, 0);
        assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 1);
        assert_true(fabs(ni.x[0] - (1 + 3.5 * 0.5)) < 1e-12);
        assert_int_equal(ni.region, 20);
        cog_geometry_free(g);
    }
    /* A colour not in the palette, without nearest matching: refused. */
    make_image(px, 3, 1);
    cog_geometry *g = (cog_geometry *)1;
    cog_context ctx;
    cog_context_init(&ctx);
    assert_true(cog_pixmap_geometry_create(&ctx, px, 12, 8, 3, &pal, 0, NULL, NULL, &g) != COG_OK);
    assert_null(g);
    assert_true(ctx.message[0] != 0);
    assert_int_equal(cog_pixmap_geometry_create(&ctx, px, 12, 8, 2, &pal, 0, NULL, NULL, &g), COG_ERR_ARG);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_implicit_ball),
        cmocka_unit_test(test_implicit_2d_and_checks),
        cmocka_unit_test(test_trivial),
        cmocka_unit_test(test_boolean_union),
        cmocka_unit_test(test_boolean_intersection),
        cmocka_unit_test(test_boolean_difference),
        cmocka_unit_test(test_override_on_voxels),
        cmocka_unit_test(test_boolean_checks),
        cmocka_unit_test(test_pixmap),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
