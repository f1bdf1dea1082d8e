/*
 * test_delaunay3.c: the 3D Delaunay kernel (Schmelzer §7.3) on random,
 * lattice, jittered-lattice, cospherical, coplanar, duplicated and
 * incrementally grown point sets. Each triangulation is checked for: every
 * finite tetrahedron positively oriented (exact), symmetric adjacency over
 * exactly the shared facet, locally Delaunay facets under the perturbed
 * in-sphere (and never strictly violated without perturbation), a locally
 * convex hull (and globally for small sets), the Euler characteristic of a
 * ball, vertex->cell consistency, and one vertex per distinct point.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "delaunay_private.h"
#include "predicates_private.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#if defined(__SANITIZE_ADDRESS__)
#define SMALL_RUN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define SMALL_RUN 1
#endif
#endif
#ifndef SMALL_RUN
#define SMALL_RUN 0
#endif

static const int facet[4][3] = {{1, 3, 2}, {0, 2, 3}, {0, 3, 1}, {0, 1, 2}};

static uint64_t rng_state;
static double urand(void)
{
    rng_state = rng_state * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(rng_state >> 11) * 0x1p-53;
}

static const double *pt(const cog_dt3 *dt, cog_index v)
{
    return dt->xyz + 3 * (size_t)v;
}

/* ------------------------------------------------------------------------ */
/* Checkers.                                                                */

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static const double *sort_pts;
static int cmp_pt(const void *a, const void *b)
{
    const double *p = sort_pts + 3 * (size_t)*(const cog_index *)a;
    const double *q = sort_pts + 3 * (size_t)*(const cog_index *)b;
    for (int k = 0; k < 3; k++)
        if (p[k] != q[k])
            return p[k] < q[k] ? -1 : 1;
    return 0;
}

static int cmp_pt_index(const void *a, const void *b)
{
    int c = cmp_pt(a, b);
    if (c)
        return c;
    cog_index x = *(const cog_index *)a, y = *(const cog_index *)b;
    return x < y ? -1 : x > y;
}

static size_t count_distinct(const double *xyz, size_t n)
{
    cog_index *idx = malloc(n * sizeof *idx);
    for (size_t i = 0; i < n; i++)
        idx[i] = (cog_index)i;
    sort_pts = xyz;
    qsort(idx, n, sizeof *idx, cmp_pt);
    size_t d = n ? 1 : 0;
    for (size_t i = 1; i < n; i++)
        d += cmp_pt(&idx[i - 1], &idx[i]) != 0;
    free(idx);
    return d;
}

static bool cell_has(const cog_index *v, cog_index x)
{
    return v[0] == x || v[1] == x || v[2] == x || v[3] == x;
}

/* Checks every property; returns the number of finite tetrahedra. */
static cog_index check_dt3(const cog_dt3 *dt, size_t distinct)
{
    cog_index nfin = 0, ninf = 0;
    size_t bad_orient = 0, bad_adj = 0, bad_del = 0, bad_del_exact = 0, bad_hull = 0;
    for (cog_index c = 0; c < dt->nslot; c++) {
        const cog_index *v = cog_dt3_cell_vertices(dt, c);
        if (v[0] == COG_NONE)
            continue;
        bool fin = cog_dt3_cell_finite(dt, c);
        if (fin) {
            nfin++;
            if (cog_orient3d(pt(dt, v[0]), pt(dt, v[1]), pt(dt, v[2]), pt(dt, v[3])) <= 0)
                bad_orient++;
        } else {
            ninf++;
            int k = 0;
            for (int i = 0; i < 4; i++)
                k += v[i] == COG_DT_INFINITE;
            if (k != 1)
                bad_adj++;
        }
        for (int j = 0; j < 4; j++) {
            cog_index link = cog_dt3_cell_links(dt, c)[j];
            cog_index n = link >> 2;
            int i = link & 3;
            const cog_index *w = cog_dt3_cell_vertices(dt, n);
            if (n < 0 || n >= dt->nslot || w[0] == COG_NONE || cog_dt3_cell_links(dt, n)[i] != 4 * c + j) {
                bad_adj++;
                continue;
            }
            /* The shared facet: the three other vertices of c are in n, the
             * opposite ones are not shared. */
            for (int t = 0; t < 3; t++)
                if (!cell_has(w, v[facet[j][t]]))
                    bad_adj++;
            if (cell_has(v, w[i]) || cell_has(w, v[j]))
                bad_adj++;
            if (!fin || !cog_dt3_cell_finite(dt, n) || n < c)
                continue;
            const double *q = pt(dt, w[i]);
            if (cog_insphere_sos(pt(dt, v[0]), pt(dt, v[1]), pt(dt, v[2]), pt(dt, v[3]), q, v[0],
                                 v[1], v[2], v[3], w[i]) >= 0)
                bad_del++;
            if (cog_insphere(pt(dt, v[0]), pt(dt, v[1]), pt(dt, v[2]), pt(dt, v[3]), q) > 0)
                bad_del_exact++;
        }
        if (!fin) {
            /* Local convexity: the far vertex of each neighbouring hull
             * facet is not beyond this hull facet. */
            int k = v[0] == COG_DT_INFINITE ? 0 : v[1] == COG_DT_INFINITE ? 1 : v[2] == COG_DT_INFINITE ? 2 : 3;
            for (int j = 0; j < 4; j++) {
                if (j == k)
                    continue;
                cog_index link = cog_dt3_cell_links(dt, c)[j];
                const cog_index *w = cog_dt3_cell_vertices(dt, link >> 2);
                cog_index far = w[link & 3];
                if (far < 0) {
                    bad_hull++;
                    continue;
                }
                const double *q[4];
                for (int t = 0; t < 4; t++)
                    q[t] = t == k ? pt(dt, far) : pt(dt, v[t]);
                if (cog_orient3d(q[0], q[1], q[2], q[3]) > 0)
                    bad_hull++;
            }
        }
    }
    assert_int_equal(bad_orient, 0);
    assert_int_equal(bad_adj, 0);
    assert_int_equal(bad_del, 0);
    assert_int_equal(bad_del_exact, 0);
    assert_int_equal(bad_hull, 0);
    assert_int_equal(nfin, cog_dt3_ntet(dt));

    /* Vertices: one per distinct point, each cell map valid. */
    size_t live = 0;
    for (cog_index v = 0; v < dt->nv; v++) {
        cog_index d = dt->vdup[v];
        if (d != v) {
            assert_true(d >= 0 && d < v);
            assert_int_equal(dt->vcell[v], COG_NONE);
            assert_int_equal(dt->vdup[d], d);
            assert_memory_equal(pt(dt, v), pt(dt, d), 3 * sizeof(double));
            continue;
        }
        live++;
        cog_index c = dt->vcell[v];
        assert_true(c >= 0 && c < dt->nslot);
        assert_true(cell_has(cog_dt3_cell_vertices(dt, c), v));
        cog_index f = cog_dt3_vertex_cell(dt, v);
        assert_true(cog_dt3_cell_finite(dt, f));
        assert_true(cell_has(cog_dt3_cell_vertices(dt, f), v));
    }
    assert_int_equal(live, distinct);
    assert_int_equal((size_t)dt->nv - live, (size_t)dt->nduplicate);

    /* Global hull check for small sets: no point beyond any hull facet. */
    if ((size_t)ninf * (size_t)dt->nv <= 20000000u) {
        size_t beyond = 0;
        for (cog_index c = 0; c < dt->nslot; c++) {
            const cog_index *v = cog_dt3_cell_vertices(dt, c);
            if (v[0] == COG_NONE || cog_dt3_cell_finite(dt, c))
                continue;
            for (cog_index x = 0; x < dt->nv; x++) {
                const double *q[4];
                for (int t = 0; t < 4; t++)
                    q[t] = v[t] == COG_DT_INFINITE ? pt(dt, x) : pt(dt, v[t]);
                beyond += cog_orient3d(q[0], q[1], q[2], q[3]) > 0;
            }
        }
        assert_int_equal(beyond, 0);
    }

    /* Euler characteristic of a triangulated ball: V - E + F - T = 1. */
    if (nfin <= 1500000) {
        size_t ne = 6 * (size_t)nfin;
        uint64_t *e = malloc(ne * sizeof *e);
        size_t m = 0;
        for (cog_index c = 0; c < dt->nslot; c++) {
            if (!cog_dt3_cell_finite(dt, c))
                continue;
            const cog_index *v = cog_dt3_cell_vertices(dt, c);
            for (int a = 0; a < 4; a++)
                for (int b = a + 1; b < 4; b++) {
                    uint64_t x = (uint64_t)v[a], y = (uint64_t)v[b];
                    e[m++] = x < y ? (x << 32) | y : (y << 32) | x;
                }
        }
        qsort(e, m, sizeof *e, cmp_u64);
        size_t nedge = m ? 1 : 0;
        for (size_t i = 1; i < m; i++)
            nedge += e[i] != e[i - 1];
        free(e);
        long long nface = (4LL * nfin + ninf) / 2;
        assert_int_equal((4LL * nfin + ninf) % 2, 0);
        long long chi = (long long)live - (long long)nedge + nface - nfin;
        assert_int_equal(chi, 1);
        /* The hull is a triangulated sphere: H = 2 Vh - 4 is implied by the
         * closed adjacency above; the count of hull facets is even. */
        assert_int_equal(ninf % 2, 0);
    }
    return nfin;
}

/* Canonical sorted list of the finite tetrahedra as vertex sets. */
static uint64_t *tet_signature(const cog_dt3 *dt, size_t *n)
{
    cog_index nt = cog_dt3_ntet(dt);
    cog_index *tet = malloc(4 * (size_t)nt * sizeof *tet);
    cog_index *nb = malloc(4 * (size_t)nt * sizeof *nb);
    assert_int_equal(cog_dt3_export(NULL, dt, tet, nb), COG_OK);
    uint64_t *sig = malloc((size_t)nt * sizeof *sig);
    for (cog_index t = 0; t < nt; t++) {
        cog_index *v = tet + 4 * (size_t)t;
        assert_true(cog_orient3d(pt(dt, v[0]), pt(dt, v[1]), pt(dt, v[2]), pt(dt, v[3])) > 0);
        for (int j = 0; j < 4; j++) {
            cog_index o = nb[4 * (size_t)t + j];
            if (o == COG_NONE)
                continue;
            int back = 0;
            for (int i = 0; i < 4; i++)
                back += nb[4 * (size_t)o + i] == t;
            assert_int_equal(back, 1);
        }
        cog_index s[4] = {v[0], v[1], v[2], v[3]};
        for (int a = 1; a < 4; a++)
            for (int b = a; b > 0 && s[b - 1] > s[b]; b--) {
                cog_index x = s[b];
                s[b] = s[b - 1];
                s[b - 1] = x;
            }
        /* 16 bits per vertex suffice for the small sets compared here. */
        sig[t] = ((uint64_t)s[0] << 48) | ((uint64_t)s[1] << 32) | ((uint64_t)s[2] << 16) | (uint64_t)s[3];
    }
    qsort(sig, (size_t)nt, sizeof *sig, cmp_u64);
    free(tet);
    free(nb);
    *n = (size_t)nt;
    return sig;
}

static cog_dt3 *build(const double *xyz, size_t n, const cog_index *hint)
{
    cog_dt3 *dt;
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_dt3_create(&ctx, &dt), COG_OK);
    size_t dup = 0;
    cog_status st = cog_dt3_insert(&ctx, dt, n, xyz, hint, &dup);
    if (st != COG_OK)
        fprintf(stderr, "insert: %s\n", ctx.message);
    assert_int_equal(st, COG_OK);
    assert_int_equal(dup, (size_t)dt->nduplicate);
    return dt;
}

static double *grid_points(int m, double h, double jitter, size_t *n)
{
    *n = (size_t)m * m * m;
    double *p = malloc(3 * *n * sizeof *p);
    size_t i = 0;
    for (int z = 0; z < m; z++)
        for (int y = 0; y < m; y++)
            for (int x = 0; x < m; x++, i++) {
                p[3 * i + 0] = x * h + jitter * (2 * urand() - 1);
                p[3 * i + 1] = y * h + jitter * (2 * urand() - 1);
                p[3 * i + 2] = z * h + jitter * (2 * urand() - 1);
            }
    return p;
}

/* ------------------------------------------------------------------------ */
/* Tests.                                                                   */

static void test_uniform(void **state)
{
    (void)state;
    rng_state = 1;
    size_t n = SMALL_RUN ? 4000 : 30000;
    double *p = malloc(3 * n * sizeof *p);
    for (size_t i = 0; i < 3 * n; i++)
        p[i] = urand();
    cog_dt3 *dt = build(p, n, NULL);
    cog_index nt = check_dt3(dt, n);
    /* Random points: about 6.7 tetrahedra per point. */
    assert_true(nt > 6 * (cog_index)n && nt < 7 * (cog_index)n);
    cog_dt3_destroy(dt);
    free(p);
}

static void test_grid(void **state)
{
    (void)state;
    int m = SMALL_RUN ? 30 : 100;
    size_t n;
    double *p = grid_points(m, 1.0, 0.0, &n);
    cog_dt3 *dt = build(p, n, NULL);
    cog_index nt = check_dt3(dt, n);
    /* Any triangulation of the lattice box has volume (m-1)^3 and, with no
     * flat tetrahedra and all lattice points as vertices, every tetrahedron
     * is unimodular up to a factor: at least 5 per cube, at most 6. */
    long long cubes = (long long)(m - 1) * (m - 1) * (m - 1);
    assert_true(nt >= 5 * cubes && nt <= 6 * cubes);
    cog_dt3_destroy(dt);
    free(p);
}

static void test_grid_scaled_hinted(void **state)
{
    (void)state;
    /* Lattice with an inexact spacing, inserted in creation order with
     * the previous point as hint, as the mesher does. */
    int m = SMALL_RUN ? 12 : 30;
    size_t n;
    double *p = grid_points(m, 0.1, 0.0, &n);
    cog_index *hint = malloc(n * sizeof *hint);
    for (size_t i = 0; i < n; i++)
        hint[i] = (cog_index)i - 1;
    cog_dt3 *a = build(p, n, hint);
    check_dt3(a, n);
    cog_dt3 *b = build(p, n, NULL);
    check_dt3(b, n);
    /* The perturbation makes the triangulation independent of the order. */
    size_t na, nb;
    uint64_t *sa = tet_signature(a, &na), *sb = tet_signature(b, &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(sa, sb, na * sizeof *sa);
    free(sa);
    free(sb);
    free(hint);
    free(p);
    cog_dt3_destroy(a);
    cog_dt3_destroy(b);
}

static void test_grid_jitter(void **state)
{
    (void)state;
    rng_state = 7;
    int m = SMALL_RUN ? 12 : 40;
    size_t n;
    double *p = grid_points(m, 1.0, 1e-12, &n);
    cog_dt3 *dt = build(p, n, NULL);
    check_dt3(dt, n);
    cog_dt3_destroy(dt);
    free(p);
}

static void test_sphere(void **state)
{
    (void)state;
    /* Exactly cospherical: all integer points with x^2+y^2+z^2 = 2025, plus
     * the centre, inserted last so that every cell conflicts with it. */
    size_t cap = 4096, n = 0;
    double *p = malloc(3 * cap * sizeof *p);
    for (int x = -45; x <= 45; x++)
        for (int y = -45; y <= 45; y++)
            for (int z = -45; z <= 45; z++)
                if (x * x + y * y + z * z == 2025) {
                    p[3 * n] = x;
                    p[3 * n + 1] = y;
                    p[3 * n + 2] = z;
                    n++;
                }
    assert_true(n > 100);
    cog_dt3 *dt = build(p, n, NULL);
    check_dt3(dt, n);
    double centre[3] = {0, 0, 0};
    assert_int_equal(cog_dt3_insert(NULL, dt, 1, centre, NULL, NULL), COG_OK);
    check_dt3(dt, n + 1);
    /* With the centre present, every tetrahedron has it as a vertex. */
    for (cog_index c = 0; c < dt->nslot; c++)
        if (cog_dt3_cell_finite(dt, c))
            assert_true(cell_has(cog_dt3_cell_vertices(dt, c), (cog_index)n));
    cog_dt3_destroy(dt);

    /* Nearly cospherical random points on the unit sphere. */
    rng_state = 11;
    size_t m = SMALL_RUN ? 2000 : 10000;
    double *q = malloc(3 * m * sizeof *q);
    for (size_t i = 0; i < m; i++) {
        double v[3], r;
        do {
            for (int k = 0; k < 3; k++)
                v[k] = 2 * urand() - 1;
            r = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
        } while (r < 0.1 || r > 1);
        for (int k = 0; k < 3; k++)
            q[3 * i + k] = v[k] / r;
    }
    dt = build(q, m, NULL);
    check_dt3(dt, m);
    cog_dt3_destroy(dt);
    free(q);
    free(p);
}

static void test_coplanar_subsets(void **state)
{
    (void)state;
    rng_state = 5;
    size_t n = SMALL_RUN ? 3000 : 12000;
    double *p = malloc(3 * n * sizeof *p);
    for (size_t i = 0; i < n; i++) {
        double x = urand(), y = urand(), z = urand();
        switch (i % 4) {
        case 0: /* on the plane z = 0.5 */
            z = 0.5;
            break;
        case 1: /* on the line x = y = z */
            y = z = x;
            break;
        case 2: /* on the hull plane x = 0 */
            x = 0.0;
            break;
        default:
            break;
        }
        p[3 * i] = x;
        p[3 * i + 1] = y;
        p[3 * i + 2] = z;
    }
    cog_dt3 *dt = build(p, n, NULL);
    check_dt3(dt, count_distinct(p, n));
    cog_dt3_destroy(dt);
    free(p);
}

static void test_degenerate_input(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_dt3 *dt;
    assert_int_equal(cog_dt3_create(&ctx, &dt), COG_OK);
    double plane[3 * 50], line[3 * 20], same[3 * 5];
    for (int i = 0; i < 50; i++) {
        plane[3 * i] = i % 7;
        plane[3 * i + 1] = i / 7;
        plane[3 * i + 2] = 2.0 * (i % 7) - (i / 7); /* the plane z = 2x - y */
    }
    assert_int_equal(cog_dt3_insert(&ctx, dt, 50, plane, NULL, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "coplanar"));
    assert_int_equal(dt->nv, 0);
    for (int i = 0; i < 20; i++)
        line[3 * i] = line[3 * i + 1] = line[3 * i + 2] = 0.1 * i;
    assert_int_equal(cog_dt3_insert(&ctx, dt, 20, line, NULL, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "collinear"));
    for (int i = 0; i < 15; i++)
        same[i] = 3.0;
    assert_int_equal(cog_dt3_insert(&ctx, dt, 5, same, NULL, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "coincide"));
    double bad[6] = {0, 0, 0, NAN, 1, 1};
    assert_int_equal(cog_dt3_insert(&ctx, dt, 2, bad, NULL, NULL), COG_ERR_ARG);
    assert_int_equal(dt->nv, 0);
    /* The same object still works after refusals; the plane plus one point
     * off it then triangulates, with the plane on the hull. */
    double apex[3] = {1, 1, 5};
    assert_int_equal(cog_dt3_insert(&ctx, dt, 1, apex, NULL, NULL), COG_ERR_ARG);
    double both[3 * 51];
    memcpy(both, plane, sizeof plane);
    memcpy(both + 150, apex, sizeof apex);
    assert_int_equal(cog_dt3_insert(&ctx, dt, 51, both, NULL, NULL), COG_OK);
    check_dt3(dt, 51);
    cog_dt3_destroy(dt);
}

static void test_duplicates(void **state)
{
    (void)state;
    rng_state = 3;
    size_t n = SMALL_RUN ? 2000 : 10000;
    double *p = malloc(3 * n * sizeof *p);
    size_t expect_dup = 0;
    for (size_t i = 0; i < n; i++) {
        if (i >= 10 && i % 10 == 0) {
            size_t j = (size_t)(urand() * (double)i);
            memcpy(p + 3 * i, p + 3 * j, 3 * sizeof *p);
            expect_dup++;
        } else {
            for (int k = 0; k < 3; k++)
                p[3 * i + k] = urand();
        }
    }
    cog_context ctx;
    cog_context_init(&ctx);
    cog_dt3 *dt;
    assert_int_equal(cog_dt3_create(&ctx, &dt), COG_OK);
    size_t dup = 0;
    assert_int_equal(cog_dt3_insert(&ctx, dt, n, p, NULL, &dup), COG_OK);
    assert_int_equal(dup, expect_dup);
    check_dt3(dt, n - expect_dup);
    /* Inserting the whole set again adds only duplicates, found from hints. */
    cog_index *hint = malloc(n * sizeof *hint);
    for (size_t i = 0; i < n; i++)
        hint[i] = (cog_index)i;
    cog_index nt = cog_dt3_ntet(dt);
    assert_int_equal(cog_dt3_insert(&ctx, dt, n, p, hint, &dup), COG_OK);
    assert_int_equal(dup, n);
    assert_int_equal(cog_dt3_ntet(dt), nt);
    for (size_t i = 0; i < n; i++) {
        cog_index v = (cog_index)(n + i);
        cog_index d = dt->vdup[v];
        assert_true(d < (cog_index)n && dt->vdup[d] == d);
        assert_memory_equal(pt(dt, d), p + 3 * i, 3 * sizeof(double));
    }
    check_dt3(dt, n - expect_dup);
    free(hint);
    free(p);
    cog_dt3_destroy(dt);
}

static void test_incremental(void **state)
{
    (void)state;
    rng_state = 9;
    size_t n0 = 10, n1 = SMALL_RUN ? 1500 : 8000, n2 = SMALL_RUN ? 500 : 3000;
    size_t n = n0 + n1 + n2;
    double *p = malloc(3 * n * sizeof *p);
    for (size_t i = 0; i < 3 * n; i++)
        p[i] = urand();
    /* The later points reach outside the first hull. */
    for (size_t i = n0 + n1; i < n; i++)
        for (int k = 0; k < 3; k++)
            p[3 * i + k] = 3 * p[3 * i + k] - 1;
    cog_dt3 *dt = build(p, n0, NULL);
    check_dt3(dt, n0);
    double keep[30];
    memcpy(keep, dt->xyz, sizeof keep);
    /* Second batch: hints name a nearby earlier vertex (the one before). */
    cog_index *hint = malloc(n1 * sizeof *hint);
    for (size_t i = 0; i < n1; i++)
        hint[i] = (cog_index)(n0 + i) - 1;
    assert_int_equal(dt->nv, (cog_index)n0);
    assert_int_equal(cog_dt3_insert(NULL, dt, n1, p + 3 * n0, hint, NULL), COG_OK);
    check_dt3(dt, n0 + n1);
    for (size_t i = n0 + n1; i < n; i++) {
        cog_index first = dt->nv;
        assert_int_equal(cog_dt3_insert(NULL, dt, 1, p + 3 * i, NULL, NULL), COG_OK);
        assert_int_equal(first, (cog_index)i);
        assert_memory_equal(pt(dt, first), p + 3 * i, 3 * sizeof(double));
    }
    assert_memory_equal(keep, dt->xyz, sizeof keep);
    check_dt3(dt, n);
    /* The result equals the triangulation built at once. */
    cog_dt3 *all = build(p, n, NULL);
    size_t na, nb;
    uint64_t *sa = tet_signature(dt, &na), *sb = tet_signature(all, &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(sa, sb, na * sizeof *sa);
    free(sa);
    free(sb);
    cog_dt3_destroy(all);
    cog_dt3_destroy(dt);
    free(hint);
    free(p);
}

/* Successive large calls without hints (internal renumbering on a
 * non-empty triangulation): integer points first, then points that repeat
 * some of them and add non-integers; the numbering, the duplicates and the
 * triangulation match one call over all points. */
static void test_bulk_calls(void **state)
{
    (void)state;
    rng_state = 13;
    size_t n0 = SMALL_RUN ? 1500 : 6000, n1 = SMALL_RUN ? 1500 : 6000, n = n0 + n1;
    double *p = malloc(3 * n * sizeof *p);
    for (size_t i = 0; i < n0; i++)
        for (int k = 0; k < 3; k++)
            p[3 * i + k] = (double)(int)(urand() * 40);
    size_t repeats = 0;
    for (size_t i = n0; i < n; i++) {
        if (i % 7 == 0) {
            memcpy(p + 3 * i, p + 3 * (size_t)(urand() * (double)n0), 3 * sizeof *p);
            repeats++;
        } else {
            for (int k = 0; k < 3; k++)
                p[3 * i + k] = urand() * 40;
        }
    }
    size_t distinct = count_distinct(p, n);
    cog_dt3 *dt = build(p, n0, NULL);
    check_dt3(dt, count_distinct(p, n0));
    size_t dup = 0;
    assert_int_equal(cog_dt3_insert(NULL, dt, n1, p + 3 * n0, NULL, &dup), COG_OK);
    assert_int_equal(dt->nv, (cog_index)n);
    assert_true(dup >= repeats);
    assert_memory_equal(dt->xyz, p, 3 * n * sizeof *p);
    check_dt3(dt, distinct);
    /* Every duplicate names the lowest-numbered vertex at its position:
     * sorted by position, then number, each run starts with that vertex. */
    cog_index *idx = malloc(n * sizeof *idx);
    for (size_t i = 0; i < n; i++)
        idx[i] = (cog_index)i;
    sort_pts = p;
    qsort(idx, n, sizeof *idx, cmp_pt_index);
    for (size_t i = 0; i < n; i++) {
        size_t first = i;
        while (first > 0 && cmp_pt(&idx[first - 1], &idx[i]) == 0)
            first--;
        assert_int_equal(dt->vdup[idx[i]], idx[first]);
    }
    free(idx);
    cog_dt3 *all = build(p, n, NULL);
    size_t na, nb;
    uint64_t *sa = tet_signature(dt, &na), *sb = tet_signature(all, &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(sa, sb, na * sizeof *sa);
    free(sa);
    free(sb);
    cog_dt3_destroy(all);
    cog_dt3_destroy(dt);
    free(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_uniform),
        cmocka_unit_test(test_grid),
        cmocka_unit_test(test_grid_scaled_hinted),
        cmocka_unit_test(test_grid_jitter),
        cmocka_unit_test(test_sphere),
        cmocka_unit_test(test_coplanar_subsets),
        cmocka_unit_test(test_degenerate_input),
        cmocka_unit_test(test_duplicates),
        cmocka_unit_test(test_incremental),
        cmocka_unit_test(test_bulk_calls),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
