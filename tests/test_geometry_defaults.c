/*
 * test_geometry_defaults.c: the default algorithms of the geometry
 * interface (Schmelzer §3.3-3.7; cogeometry §2.4) on geometries given only
 * by a region function: default ids and test, bisection face against
 * analytic roots, the §3.6 rule on random segments, the triangle walk
 * finding a triple line, the tetrahedron walk finding a quadruple point,
 * and agreement of the defaults with the exact label-grid calls.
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

#define TWO_PI 6.283185307179586

/* Three sectors of 120 degrees around the axis x = y = 5 (parallel to z):
 * convex regions 0, 1, 2 meeting in a triple line. */
static int32_t sector_of(double x, double y)
{
    double a = atan2(y - 5, x - 5);
    if (a < 0)
        a += TWO_PI;
    return a < TWO_PI / 3 ? 0 : (a < 2 * TWO_PI / 3 ? 1 : 2);
}

static int32_t sectors_region(void *user, cog_node *n, const cog_node *nold)
{
    (void)user;
    (void)nold;
    n->region = sector_of(n->x[0], n->x[1]);
    n->hint = 7;
    return n->region;
}

/* Four regions meeting at (5,5,5): x < 5 split by y = 5 into 0 | 1, x >= 5
 * split by z = 5 into 2 | 3. */
static int32_t quad_region(void *user, cog_node *n, const cog_node *nold)
{
    (void)user;
    (void)nold;
    n->region = n->x[0] < 5 ? (n->x[1] < 5 ? 0 : 1) : (n->x[2] < 5 ? 2 : 3);
    return n->region;
}

static cog_geometry *custom(int32_t (*region)(void *, cog_node *, const cog_node *))
{
    cog_geometry t;
    memset(&t, 0, sizeof t);
    t.dim = 3;
    t.hi[0] = t.hi[1] = t.hi[2] = 10;
    t.region = region;
    cog_geometry *g = NULL;
    assert_int_equal(cog_geometry_create(NULL, &t, &g), COG_OK);
    return g;
}

static void test_default_ids(void **state)
{
    (void)state;
    int32_t vals[] = {INT32_MIN, INT32_MIN + 1, -70000, -3, -1, 0, 1, 2, 65535, 1 << 20, INT32_MAX - 1,
                      INT32_MAX};
    int nv = (int)(sizeof vals / sizeof vals[0]);
    cog_id ids[200];
    int nid = 0;
    for (int i = 0; i < nv; i++) {
        assert_int_equal(cog_default_face_id(vals[i], vals[i]), COG_NONE);
        for (int j = i + 1; j < nv; j++) {
            cog_id f = cog_default_face_id(vals[i], vals[j]);
            assert_true(f >= 0);
            assert_int_equal(f, cog_default_face_id(vals[j], vals[i]));
            int32_t r[4];
            assert_int_equal(cog_default_id_regions(COG_KIND_FACE, f, r), 2);
            assert_int_equal(r[0], vals[i]);
            assert_int_equal(r[1], vals[j]);
            for (int k = 0; k < nid; k++)
                assert_true(ids[k] != f);
            ids[nid++] = f;
        }
    }
    tg_rng rng = {3};
    for (int it = 0; it < 20000; it++) {
        int32_t a = (int32_t)(tg_next(&rng) >> 32), b = (int32_t)(tg_next(&rng) >> 32);
        if (a == b)
            continue;
        int32_t r[4];
        assert_int_equal(cog_default_id_regions(COG_KIND_FACE, cog_default_face_id(a, b), r), 2);
        assert_int_equal(r[0], a < b ? a : b);
        assert_int_equal(r[1], a < b ? b : a);
        int32_t t3[3] = {(int32_t)(tg_next(&rng) % 2000000) - 1000000,
                         (int32_t)(tg_next(&rng) % 2000000) - 1000000,
                         (int32_t)(tg_next(&rng) % 2000000) - 1000000};
        cog_id l = cog_default_line_id(t3[2], t3[0], t3[1]);
        if (t3[0] == t3[1] || t3[1] == t3[2] || t3[0] == t3[2]) {
            assert_int_equal(l, COG_NONE);
            continue;
        }
        assert_true(l >= 0);
        assert_int_equal(cog_default_id_regions(COG_KIND_LINE, l, r), 3);
        assert_true(r[0] < r[1] && r[1] < r[2]);
        assert_true((r[0] == t3[0] || r[0] == t3[1] || r[0] == t3[2]) &&
                    (r[1] == t3[0] || r[1] == t3[1] || r[1] == t3[2]) &&
                    (r[2] == t3[0] || r[2] == t3[1] || r[2] == t3[2]));
    }
    assert_int_equal(cog_default_line_id(0, 1, 1 << 20), COG_NONE);
    assert_int_equal(cog_default_vertex_id(0, 1, 2, 1 << 14), COG_NONE);
    cog_id v = cog_default_vertex_id(3, -2, 9, 0);
    int32_t r[4];
    assert_int_equal(cog_default_id_regions(COG_KIND_VERTEX, v, r), 4);
    assert_int_equal(r[0], -2);
    assert_int_equal(r[1], 0);
    assert_int_equal(r[2], 3);
    assert_int_equal(r[3], 9);
    /* Coincidence tests from the ids. */
    cog_id f01 = cog_default_face_id(0, 1), l012 = cog_default_line_id(0, 1, 2);
    assert_int_equal(cog_default_test(COG_KIND_REGION, 1, COG_KIND_FACE, f01), COG_TEST_YES);
    assert_int_equal(cog_default_test(COG_KIND_FACE, f01, COG_KIND_REGION, 2), COG_TEST_NO);
    assert_int_equal(cog_default_test(COG_KIND_FACE, f01, COG_KIND_LINE, l012), COG_TEST_YES);
    assert_int_equal(cog_default_test(COG_KIND_FACE, cog_default_face_id(0, 3), COG_KIND_LINE, l012),
                     COG_TEST_NO);
    assert_int_equal(cog_default_test(COG_KIND_LINE, l012, COG_KIND_VERTEX, cog_default_vertex_id(0, 1, 2, 3)),
                     COG_TEST_YES);
    assert_int_equal(cog_default_test(COG_KIND_FACE, f01, COG_KIND_FACE, f01), COG_TEST_YES);
    assert_int_equal(cog_default_test(COG_KIND_FACE, f01, COG_KIND_FACE, cog_default_face_id(0, 2)),
                     COG_TEST_NO);
    assert_int_equal(cog_default_test(COG_KIND_LINE, (cog_id)1 << 62, COG_KIND_REGION, 0),
                     COG_TEST_UNKNOWN);
}

/* First crossing of the sector boundaries by a segment, analytically: the
 * half-planes from the axis at 0, 120 and 240 degrees. */
static double sector_root(const double a[3], const double b[3])
{
    double best = 2;
    for (int k = 0; k < 3; k++) {
        double phi = k * TWO_PI / 3, dx = cos(phi), dy = sin(phi);
        double px = a[0] - 5, py = a[1] - 5, ex = b[0] - a[0], ey = b[1] - a[1];
        double den = ex * dy - ey * dx;
        if (den == 0)
            continue;
        double t = -(px * dy - py * dx) / den;
        double s = (px + t * ex) * dx + (py + t * ey) * dy;
        if (t >= 0 && t <= 1 && s > 0 && t < best)
            best = t;
    }
    return best;
}

static void test_bisection_face_analytic(void **state)
{
    (void)state;
    cog_geometry *g = custom(sectors_region);
    g->accuracy.tolerance = 1e-12;
    tg_rng r = {17};
    int checked = 0;
    for (int it = 0; it < 20000; it++) {
        double a[3] = {tg_range(&r, 0, 10), tg_range(&r, 0, 10), tg_range(&r, 0, 10)};
        double b[3] = {tg_range(&r, 0, 10), tg_range(&r, 0, 10), tg_range(&r, 0, 10)};
        cog_node n1, n2, ni;
        cog_node_init(&n1, a[0], a[1], a[2]);
        cog_node_init(&n2, b[0], b[1], b[2]);
        int32_t ra = cog_geometry_region(g, &n1, NULL), rb = cog_geometry_region(g, &n2, NULL);
        cog_node_init(&ni, 0, 0, 0);
        int hit = cog_geometry_face(g, &ni, &n1, &n2);
        assert_int_equal(hit, ra != rb);
        if (!hit)
            continue;
        /* Sectors are convex: the region of a is left exactly once. */
        double t = sector_root(a, b), x[3];
        assert_true(t <= 1);
        for (int d = 0; d < 3; d++)
            x[d] = a[d] + t * (b[d] - a[d]);
        double dist = sqrt((x[0] - ni.x[0]) * (x[0] - ni.x[0]) + (x[1] - ni.x[1]) * (x[1] - ni.x[1]) +
                           (x[2] - ni.x[2]) * (x[2] - ni.x[2]));
        assert_true(dist < 1e-9);
        int32_t pr[4];
        assert_int_equal(cog_default_id_regions(COG_KIND_FACE, ni.face, pr), 2);
        assert_true(pr[0] == ra || pr[1] == ra);
        assert_true(ni.region != ra && (pr[0] == ni.region || pr[1] == ni.region));
        assert_int_equal(ni.hint, 7);
        checked++;
    }
    assert_true(checked > 5000);
    cog_geometry_free(g);
}

/* §3.6 with the default face on 1e5 random segments, and the probing of
 * sub-segments finding a thin layer between equal ends. */
static int32_t layer_region(void *user, cog_node *n, const cog_node *nold)
{
    (void)user;
    (void)nold;
    double s = n->x[0] + 0.3 * n->x[1];
    n->region = (s > 4 && s < 4.2) ? 9 : (n->x[2] > 6 ? 2 : 1);
    return n->region;
}

static void test_rule_36_default(void **state)
{
    (void)state;
    cog_geometry *g = custom(layer_region);
    tg_rng r = {19};
    int differing = 0;
    for (int it = 0; it < 100000; it++) {
        cog_node n1, n2, ni;
        cog_node_init(&n1, tg_range(&r, 0, 10), tg_range(&r, 0, 10), tg_range(&r, 0, 10));
        cog_node_init(&n2, n1.x[0] + tg_range(&r, -2, 2), n1.x[1] + tg_range(&r, -2, 2),
                      n1.x[2] + tg_range(&r, -2, 2));
        int32_t ra = cog_geometry_region(g, &n1, NULL), rb = cog_geometry_region(g, &n2, NULL);
        cog_node_init(&ni, 0, 0, 0);
        int hit = cog_geometry_face(g, &ni, &n1, &n2);
        if (ra != rb) {
            differing++;
            assert_int_equal(hit, 1);
            int32_t pr[4];
            assert_int_equal(cog_default_id_regions(COG_KIND_FACE, ni.face, pr), 2);
            assert_true(pr[0] == ra || pr[1] == ra);
            assert_int_equal(cog_geometry_test(g, COG_KIND_REGION, ra, COG_KIND_FACE, ni.face),
                             COG_TEST_YES);
        }
    }
    assert_true(differing > 10000);
    /* Both ends in region 1, a layer of 9 in between. */
    cog_node n1, n2, ni;
    cog_node_init(&n1, 3.0, 0, 1);
    cog_node_init(&n2, 5.0, 0, 1);
    cog_node_init(&ni, 0, 0, 0);
    assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 0);
    g->accuracy.face_samples = 16;
    assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 1);
    assert_true(fabs(ni.x[0] - 4.0) < 1e-7);
    assert_int_equal(ni.region, 9);
    cog_geometry_free(g);
}

static void test_default_line_sectors(void **state)
{
    (void)state;
    cog_geometry *g = custom(sectors_region);
    g->accuracy.line_tolerance = 1e-5;
    tg_rng r = {23};
    cog_id l012 = cog_default_line_id(0, 1, 2);
    int inner = 0, border = 0;
    for (int it = 0; it < 200; it++) {
        /* A random triangle in the plane z = z0 whose edge n1 -> n2 leaves
         * sector 0 into sector 1 (or 2). */
        double z0 = tg_range(&r, 1, 9);
        double ang = tg_range(&r, 0.2, 1.9), rad = tg_range(&r, 0.5, 3);
        cog_node n1, n2, n3, nf, nl;
        cog_node_init(&n1, 5 + rad * cos(ang - 1.2), 5 + rad * sin(ang - 1.2), z0);
        cog_node_init(&n2, 5 + rad * cos(ang + 1.0), 5 + rad * sin(ang + 1.0), z0);
        double a3 = ang + tg_range(&r, 2.0, 4.0), r3 = tg_range(&r, 0.3, 3);
        cog_node_init(&n3, 5 + r3 * cos(a3), 5 + r3 * sin(a3), z0);
        if (it & 1) {
            /* Third corner beyond the edge, away from the axis. */
            double mx = 0.5 * (n1.x[0] + n2.x[0]) - 5, my = 0.5 * (n1.x[1] + n2.x[1]) - 5;
            double sc = 1 + tg_range(&r, 0.3, 2) / hypot(mx, my);
            cog_node_init(&n3, 5 + sc * mx, 5 + sc * my, z0);
        }
        if (cog_geometry_region(g, &n1, NULL) == cog_geometry_region(g, &n2, NULL))
            continue;
        cog_node_init(&nf, 0, 0, 0);
        assert_int_equal(cog_geometry_face(g, &nf, &n1, &n2), 1);
        cog_node_init(&nl, 0, 0, 0);
        int h = cog_geometry_line(g, &nl, &nf, &n1, &n2, &n3);
        /* Does the triangle hold the axis point (5, 5)? */
        double s[3];
        const cog_node *v[3] = {&n1, &n2, &n3};
        for (int i = 0; i < 3; i++) {
            const cog_node *p = v[i], *q = v[(i + 1) % 3];
            s[i] = (q->x[0] - p->x[0]) * (5 - p->x[1]) - (q->x[1] - p->x[1]) * (5 - p->x[0]);
        }
        int holds = (s[0] > 0 && s[1] > 0 && s[2] > 0) || (s[0] < 0 && s[1] < 0 && s[2] < 0);
        double margin = fmin(fabs(s[0]), fmin(fabs(s[1]), fabs(s[2])));
        if (margin < 0.05)
            continue; /* axis too close to the border to tell */
        if (holds) {
            assert_int_equal(h, COG_HIT_INNER);
            assert_int_equal(nl.line, l012);
            assert_true(hypot(nl.x[0] - 5, nl.x[1] - 5) < 1e-4);
            assert_true(fabs(nl.x[2] - z0) < 1e-12);
            inner++;
        } else {
            assert_int_equal(h, COG_HIT_BORDER);
            assert_int_equal(nl.face, nf.face);
            /* The exit is on the same half-plane: same sector pair, and on
             * the border of the triangle. */
            assert_int_equal(nl.line, COG_NONE);
            border++;
        }
    }
    if (!(inner > 10 && border > 10))
        fail_msg("inner %d border %d", inner, border);
    cog_geometry_free(g);
}

static void test_default_vertex_quad(void **state)
{
    (void)state;
    cog_geometry *g = custom(quad_region);
    g->accuracy.line_tolerance = 2e-3;
    g->accuracy.tolerance = 1e-10;
    cog_node n1, n2, n3, n4, nf, nl, nv;
    cog_node_init(&n1, 3.6, 4.1, 4);
    cog_node_init(&n2, 6.3, 4.4, 4);
    cog_node_init(&n3, 4.9, 6.5, 4);
    cog_node_init(&n4, 5.1, 5.2, 6.5);
    cog_node_init(&nf, 0, 0, 0);
    assert_int_equal(cog_geometry_face(g, &nf, &n1, &n2), 1);
    assert_true(fabs(nf.x[0] - 5) < 1e-9);
    assert_int_equal(nf.face, cog_default_face_id(0, 2));
    cog_node_init(&nl, 0, 0, 0);
    assert_int_equal(cog_geometry_line(g, &nl, &nf, &n1, &n2, &n3), COG_HIT_INNER);
    assert_int_equal(nl.line, cog_default_line_id(0, 1, 2));
    assert_true(hypot(nl.x[0] - 5, nl.x[1] - 5) < 1e-2);
    cog_node_init(&nv, 0, 0, 0);
    assert_int_equal(cog_geometry_vertex(g, &nv, &nl, &n1, &n2, &n3, &n4), COG_HIT_INNER);
    assert_int_equal(nv.vertex, cog_default_vertex_id(0, 1, 2, 3));
    double d = sqrt((nv.x[0] - 5) * (nv.x[0] - 5) + (nv.x[1] - 5) * (nv.x[1] - 5) +
                    (nv.x[2] - 5) * (nv.x[2] - 5));
    if (!(d < 1e-2))
        fail_msg("vertex at %g %g %g", nv.x[0], nv.x[1], nv.x[2]);
    /* A tetrahedron that the line crosses without its end: the line leaves
     * through another side. */
    cog_node m4;
    cog_node_init(&m4, 5.1, 5.2, 4.8);
    cog_node_init(&nv, 0, 0, 0);
    assert_int_equal(cog_geometry_vertex(g, &nv, &nl, &n1, &n2, &n3, &m4), COG_HIT_BORDER);
    assert_int_equal(nv.line, nl.line);
    assert_int_equal(nv.vertex, COG_NONE);
    assert_true(hypot(nv.x[0] - 5, nv.x[1] - 5) < 1e-2 && nv.x[2] > 4.5);
    cog_geometry_free(g);
}

typedef struct ball {
    double c[3], r;
} ball;

static int32_t ball_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    const ball *b = user;
    double dx = i - b->c[0], dy = j - b->c[1], dz = k - b->c[2];
    return dx * dx + dy * dy + dz * dz <= b->r * b->r ? 4 : 1;
}

/* The default face on the voxel geometry's region agrees with its exact
 * face to the bisection tolerance wherever the segment leaves the start
 * region once. */
static void test_defaults_agree_with_exact(void **state)
{
    (void)state;
    ball b = {{9.3, 10.1, 8.7}, 6.2};
    cog_labelgrid *grid = tg_grid(20, 21, 19, ball_fn, &b);
    cog_geometry *g = NULL;
    assert_int_equal(cog_voxel_geometry_create(NULL, grid, &g), COG_OK);
    g->accuracy.tolerance = 1e-11;
    tg_rng r = {29};
    int compared = 0;
    for (int it = 0; it < 4000; it++) {
        cog_node n1, n2, ne, nd;
        cog_node_init(&n1, tg_range(&r, 0, 19), tg_range(&r, 0, 20), tg_range(&r, 0, 18));
        cog_node_init(&n2, tg_range(&r, 0, 19), tg_range(&r, 0, 20), tg_range(&r, 0, 18));
        int32_t ra = cog_geometry_region(g, &n1, NULL);
        if (ra == cog_geometry_region(g, &n2, NULL))
            continue;
        cog_node_init(&ne, 0, 0, 0);
        cog_node_init(&nd, 0, 0, 0);
        assert_int_equal(cog_geometry_face(g, &ne, &n1, &n2), 1);
        assert_int_equal(cog_default_face(g, &nd, &n1, &n2), 1);
        /* One change along the segment (dense samples). */
        int changes = 0;
        int32_t prev = ra;
        for (int k = 1; k <= 400; k++) {
            cog_node p;
            double t = k / 400.0;
            cog_node_init(&p, n1.x[0] + t * (n2.x[0] - n1.x[0]), n1.x[1] + t * (n2.x[1] - n1.x[1]),
                          n1.x[2] + t * (n2.x[2] - n1.x[2]));
            int32_t q = cog_geometry_region(g, &p, NULL);
            changes += q != prev;
            prev = q;
        }
        if (changes != 1)
            continue;
        double d = sqrt((ne.x[0] - nd.x[0]) * (ne.x[0] - nd.x[0]) + (ne.x[1] - nd.x[1]) * (ne.x[1] - nd.x[1]) +
                        (ne.x[2] - nd.x[2]) * (ne.x[2] - nd.x[2]));
        assert_true(d < 1e-9);
        assert_int_equal(ne.region, nd.region);
        compared++;
    }
    if (compared <= 800)
        fail_msg("compared %d", compared);
    cog_geometry_free(g);
    cog_labelgrid_free(grid);
}

static void test_create_checks(void **state)
{
    (void)state;
    cog_geometry t;
    memset(&t, 0, sizeof t);
    t.dim = 3;
    cog_geometry *g = NULL;
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_geometry_create(&ctx, &t, &g), COG_ERR_ARG);
    assert_true(strstr(ctx.message, "region") != NULL);
    t.region = sectors_region;
    t.dim = 4;
    assert_int_equal(cog_geometry_create(&ctx, &t, &g), COG_ERR_ARG);
    t.dim = 3;
    t.lo[1] = 2;
    assert_int_equal(cog_geometry_create(&ctx, &t, &g), COG_ERR_ARG);
    assert_null(g);
    t.lo[1] = 0;
    assert_int_equal(cog_geometry_create(&ctx, &t, &g), COG_OK);
    int32_t out[4], count = 0;
    assert_int_equal(cog_geometry_labels_in_box(g, t.lo, t.hi, out, 4, &count), COG_ERR_ARG);
    assert_int_equal(count, -1);
    cog_geometry_free(g);
    cog_geometry_free(NULL);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_default_ids),
        cmocka_unit_test(test_bisection_face_analytic),
        cmocka_unit_test(test_rule_36_default),
        cmocka_unit_test(test_default_line_sectors),
        cmocka_unit_test(test_default_vertex_quad),
        cmocka_unit_test(test_defaults_agree_with_exact),
        cmocka_unit_test(test_create_checks),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
