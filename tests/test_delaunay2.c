/*
 * test_delaunay2.c: the 2D Delaunay kernel (Schmelzer §7.3 in the plane)
 * on random, lattice, jittered-lattice, cocircular, collinear, duplicated
 * and incrementally grown point sets. Each triangulation is checked for:
 * every finite triangle counterclockwise (exact), symmetric adjacency over
 * the shared edge, locally Delaunay edges under the perturbed in-circle
 * (never strictly violated without perturbation), a convex hull, the Euler
 * characteristic of a disk, vertex->cell consistency and one vertex per
 * distinct point.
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

static uint64_t rng_state;
static double urand(void)
{
    rng_state = rng_state * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(rng_state >> 11) * 0x1p-53;
}

static int cmp_xy(const void *a, const void *b)
{
    const double *p = a, *q = b;
    for (int k = 0; k < 2; k++)
        if (p[k] != q[k])
            return p[k] < q[k] ? -1 : 1;
    return 0;
}

/* Distinct positions among n points, by sorting a copy: independent of the
 * triangulation's own duplicate detection. */
static size_t count_distinct(const double *p, size_t n)
{
    double *c = malloc(2 * n * sizeof *c + 1);
    memcpy(c, p, 2 * n * sizeof *c);
    qsort(c, n, 2 * sizeof *c, cmp_xy);
    size_t d = 0;
    for (size_t i = 0; i < n; i++)
        d += i == 0 || cmp_xy(c + 2 * i, c + 2 * (i - 1)) != 0;
    free(c);
    return d;
}

static const double *pt(const cog_dt2 *dt, cog_index v)
{
    return dt->xy + 2 * (size_t)v;
}

static bool has(const cog_index *v, cog_index x)
{
    return v[0] == x || v[1] == x || v[2] == x;
}

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return x < y ? -1 : x > y;
}

static cog_index check_dt2(const cog_dt2 *dt, size_t distinct)
{
    cog_index nfin = 0, ninf = 0;
    size_t bad_orient = 0, bad_adj = 0, bad_del = 0, bad_del_exact = 0, bad_hull = 0;
    for (cog_index c = 0; c < dt->nslot; c++) {
        const cog_index *v = cog_dt2_cell_vertices(dt, c);
        if (v[0] == COG_NONE)
            continue;
        bool fin = cog_dt2_cell_finite(dt, c);
        int k = -1;
        if (fin) {
            nfin++;
            if (cog_orient2d(pt(dt, v[0]), pt(dt, v[1]), pt(dt, v[2])) <= 0)
                bad_orient++;
        } else {
            ninf++;
            int m = 0;
            for (int i = 0; i < 3; i++)
                if (v[i] == COG_DT_INFINITE) {
                    m++;
                    k = i;
                }
            if (m != 1)
                bad_adj++;
        }
        for (int j = 0; j < 3; j++) {
            cog_index link = cog_dt2_cell_links(dt, c)[j];
            cog_index n = link / 3;
            int i = link % 3;
            const cog_index *w = cog_dt2_cell_vertices(dt, n);
            if (n < 0 || n >= dt->nslot || w[0] == COG_NONE || cog_dt2_cell_links(dt, n)[link % 3] != 3 * c + j) {
                bad_adj++;
                continue;
            }
            /* Shared edge: the two other vertices, in opposite order. */
            cog_index a = v[(j + 1) % 3], b = v[(j + 2) % 3];
            if (w[(i + 1) % 3] != b || w[(i + 2) % 3] != a || has(v, w[i]))
                bad_adj++;
            if (!fin || !cog_dt2_cell_finite(dt, n) || n < c)
                continue;
            const double *q = pt(dt, w[i]);
            if (cog_incircle_sos(pt(dt, v[0]), pt(dt, v[1]), pt(dt, v[2]), q, v[0], v[1], v[2],
                                 w[i]) >= 0)
                bad_del++;
            if (cog_incircle(pt(dt, v[0]), pt(dt, v[1]), pt(dt, v[2]), q) > 0)
                bad_del_exact++;
        }
        if (!fin) {
            /* The next hull edge turns the right way (or goes straight). */
            cog_index link = cog_dt2_cell_links(dt, c)[(k + 1) % 3];
            const cog_index *w = cog_dt2_cell_vertices(dt, link / 3);
            int kw = w[0] == COG_DT_INFINITE ? 0 : w[1] == COG_DT_INFINITE ? 1 : 2;
            cog_index a = v[(k + 1) % 3], b = v[(k + 2) % 3];
            cog_index far = w[(kw + 1) % 3] == a || w[(kw + 1) % 3] == b ? w[(kw + 2) % 3] : w[(kw + 1) % 3];
            if (far < 0 || cog_orient2d(pt(dt, a), pt(dt, b), pt(dt, far)) > 0)
                bad_hull++;
        }
    }
    assert_int_equal(bad_orient, 0);
    assert_int_equal(bad_adj, 0);
    assert_int_equal(bad_del, 0);
    assert_int_equal(bad_del_exact, 0);
    assert_int_equal(bad_hull, 0);
    assert_int_equal(nfin, cog_dt2_ntri(dt));

    size_t live = 0;
    for (cog_index v = 0; v < dt->nv; v++) {
        cog_index d = dt->vdup[v];
        if (d != v) {
            assert_true(d >= 0 && d < v && dt->vdup[d] == d);
            assert_int_equal(dt->vcell[v], COG_NONE);
            assert_memory_equal(pt(dt, v), pt(dt, d), 2 * sizeof(double));
            continue;
        }
        live++;
        cog_index c = dt->vcell[v];
        assert_true(c >= 0 && c < dt->nslot && has(cog_dt2_cell_vertices(dt, c), v));
        cog_index f = cog_dt2_vertex_cell(dt, v);
        assert_true(cog_dt2_cell_finite(dt, f) && has(cog_dt2_cell_vertices(dt, f), v));
    }
    assert_int_equal(live, distinct);

    /* No point beyond any hull edge (all pairs for small sets). */
    if ((size_t)ninf * (size_t)dt->nv <= 20000000u) {
        size_t beyond = 0;
        for (cog_index c = 0; c < dt->nslot; c++) {
            const cog_index *v = cog_dt2_cell_vertices(dt, c);
            if (v[0] == COG_NONE || cog_dt2_cell_finite(dt, c))
                continue;
            int k = v[0] == COG_DT_INFINITE ? 0 : v[1] == COG_DT_INFINITE ? 1 : 2;
            for (cog_index x = 0; x < dt->nv; x++)
                beyond += cog_orient2d(pt(dt, v[(k + 1) % 3]), pt(dt, v[(k + 2) % 3]), pt(dt, x)) > 0;
        }
        assert_int_equal(beyond, 0);
    }
    /* Euler characteristic of a disk: V - E + F = 1, E = (3F + H) / 2. */
    assert_int_equal((3LL * nfin + ninf) % 2, 0);
    long long edges = (3LL * nfin + ninf) / 2;
    assert_int_equal((long long)live - edges + nfin, 1);
    return nfin;
}

static uint64_t *tri_signature(const cog_dt2 *dt, size_t *n)
{
    cog_index nt = cog_dt2_ntri(dt);
    cog_index *tri = malloc(3 * (size_t)nt * sizeof *tri);
    cog_index *nb = malloc(3 * (size_t)nt * sizeof *nb);
    assert_int_equal(cog_dt2_export(NULL, dt, tri, nb), COG_OK);
    uint64_t *sig = malloc((size_t)nt * sizeof *sig);
    for (cog_index t = 0; t < nt; t++) {
        cog_index *v = tri + 3 * (size_t)t;
        assert_true(cog_orient2d(pt(dt, v[0]), pt(dt, v[1]), pt(dt, v[2])) > 0);
        for (int j = 0; j < 3; j++) {
            cog_index o = nb[3 * (size_t)t + j];
            if (o != COG_NONE)
                assert_true(nb[3 * (size_t)o] == t || nb[3 * (size_t)o + 1] == t ||
                            nb[3 * (size_t)o + 2] == t);
        }
        cog_index s[3] = {v[0], v[1], v[2]};
        for (int a = 1; a < 3; a++)
            for (int b = a; b > 0 && s[b - 1] > s[b]; b--) {
                cog_index x = s[b];
                s[b] = s[b - 1];
                s[b - 1] = x;
            }
        sig[t] = ((uint64_t)s[0] << 42) | ((uint64_t)s[1] << 21) | (uint64_t)s[2];
    }
    qsort(sig, (size_t)nt, sizeof *sig, cmp_u64);
    free(tri);
    free(nb);
    *n = (size_t)nt;
    return sig;
}

static cog_dt2 *build(const double *xy, size_t n, const cog_index *hint)
{
    cog_dt2 *dt;
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_dt2_create(&ctx, &dt), COG_OK);
    size_t dup = 0;
    cog_status st = cog_dt2_insert(&ctx, dt, n, xy, hint, &dup);
    if (st != COG_OK)
        fprintf(stderr, "insert: %s\n", ctx.message);
    assert_int_equal(st, COG_OK);
    assert_int_equal(dup, (size_t)dt->nduplicate);
    return dt;
}

static double *grid_points(int m, double h, double jitter, size_t *n)
{
    *n = (size_t)m * m;
    double *p = malloc(2 * *n * sizeof *p);
    size_t i = 0;
    for (int y = 0; y < m; y++)
        for (int x = 0; x < m; x++, i++) {
            p[2 * i] = x * h + jitter * (2 * urand() - 1);
            p[2 * i + 1] = y * h + jitter * (2 * urand() - 1);
        }
    return p;
}

static void test_uniform(void **state)
{
    (void)state;
    rng_state = 1;
    size_t n = SMALL_RUN ? 10000 : 100000;
    double *p = malloc(2 * n * sizeof *p);
    for (size_t i = 0; i < 2 * n; i++)
        p[i] = urand();
    cog_dt2 *dt = build(p, n, NULL);
    cog_index nt = check_dt2(dt, n);
    assert_true(nt > 2 * (cog_index)n - 200 && nt < 2 * (cog_index)n);
    cog_dt2_destroy(dt);
    free(p);
}

static void test_grid(void **state)
{
    (void)state;
    int m = SMALL_RUN ? 100 : 400;
    size_t n;
    double *p = grid_points(m, 1.0, 0.0, &n);
    cog_dt2 *dt = build(p, n, NULL);
    /* Two triangles per lattice square, exactly. */
    assert_int_equal(check_dt2(dt, n), 2 * (m - 1) * (m - 1));
    cog_dt2_destroy(dt);
    free(p);
}

static void test_grid_order(void **state)
{
    (void)state;
    int m = SMALL_RUN ? 30 : 100;
    size_t n;
    double *p = grid_points(m, 0.1, 0.0, &n);
    cog_index *hint = malloc(n * sizeof *hint);
    for (size_t i = 0; i < n; i++)
        hint[i] = (cog_index)i - 1;
    cog_dt2 *a = build(p, n, hint), *b = build(p, n, NULL);
    check_dt2(a, n);
    check_dt2(b, n);
    size_t na, nb;
    uint64_t *sa = tri_signature(a, &na), *sb = tri_signature(b, &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(sa, sb, na * sizeof *sa);
    free(sa);
    free(sb);
    free(hint);
    free(p);
    cog_dt2_destroy(a);
    cog_dt2_destroy(b);
}

static void test_grid_jitter(void **state)
{
    (void)state;
    rng_state = 7;
    int m = SMALL_RUN ? 60 : 200;
    size_t n;
    double *p = grid_points(m, 1.0, 1e-12, &n);
    cog_dt2 *dt = build(p, n, NULL);
    check_dt2(dt, n);
    cog_dt2_destroy(dt);
    free(p);
}

static void test_circle(void **state)
{
    (void)state;
    /* x^2 + y^2 = 5^2 * 13^2 * 17^2 has many integer solutions. */
    const long r2 = 5L * 5 * 13 * 13 * 17 * 17;
    size_t n = 0;
    double *p = malloc(2 * 4096 * sizeof *p);
    for (long x = -1105; x <= 1105; x++) {
        long y2 = r2 - x * x;
        long y = (long)sqrt((double)y2);
        while (y * y > y2)
            y--;
        while ((y + 1) * (y + 1) <= y2)
            y++;
        if (y * y != y2)
            continue;
        p[2 * n] = (double)x;
        p[2 * n + 1] = (double)y;
        n++;
        if (y != 0) {
            p[2 * n] = (double)x;
            p[2 * n + 1] = (double)-y;
            n++;
        }
    }
    assert_true(n > 50);
    cog_dt2 *dt = build(p, n, NULL);
    assert_int_equal(check_dt2(dt, n), (cog_index)n - 2);
    double centre[2] = {0, 0};
    assert_int_equal(cog_dt2_insert(NULL, dt, 1, centre, NULL, NULL), COG_OK);
    assert_int_equal(check_dt2(dt, n + 1), (cog_index)n);
    for (cog_index c = 0; c < dt->nslot; c++)
        if (cog_dt2_cell_finite(dt, c))
            assert_true(has(cog_dt2_cell_vertices(dt, c), (cog_index)n));
    cog_dt2_destroy(dt);
    free(p);
}

static void test_collinear_subsets(void **state)
{
    (void)state;
    rng_state = 5;
    size_t n = SMALL_RUN ? 4000 : 40000;
    double *p = malloc(2 * n * sizeof *p);
    for (size_t i = 0; i < n; i++) {
        double x = urand(), y = urand();
        if (i % 3 == 0)
            y = x; /* the diagonal */
        else if (i % 3 == 1)
            x = 0.0; /* a hull edge */
        p[2 * i] = x;
        p[2 * i + 1] = y;
    }
    cog_dt2 *dt = build(p, n, NULL);
    size_t distinct = count_distinct(p, n);
    check_dt2(dt, distinct);
    assert_int_equal((size_t)dt->nduplicate, n - distinct);
    assert_true(dt->nduplicate < 5);
    cog_dt2_destroy(dt);
    free(p);
}

static void test_degenerate_input(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_dt2 *dt;
    assert_int_equal(cog_dt2_create(&ctx, &dt), COG_OK);
    double line[2 * 30], same[2 * 4] = {1, 2, 1, 2, 1, 2, 1, 2};
    for (int i = 0; i < 30; i++) {
        line[2 * i] = 0.5 * i; /* exactly on y = 1 - 3x */
        line[2 * i + 1] = 1.0 - 1.5 * i;
    }
    assert_int_equal(cog_dt2_insert(&ctx, dt, 30, line, NULL, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "collinear"));
    assert_int_equal(cog_dt2_insert(&ctx, dt, 4, same, NULL, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "coincide"));
    double inf[4] = {0, 0, INFINITY, 1};
    assert_int_equal(cog_dt2_insert(&ctx, dt, 2, inf, NULL, NULL), COG_ERR_ARG);
    assert_int_equal(dt->nv, 0);
    double more[2 * 31];
    memcpy(more, line, sizeof line);
    more[60] = 5;
    more[61] = 5;
    assert_int_equal(cog_dt2_insert(&ctx, dt, 31, more, NULL, NULL), COG_OK);
    assert_int_equal(check_dt2(dt, 31), 29);
    cog_dt2_destroy(dt);
}

static void test_duplicates_incremental(void **state)
{
    (void)state;
    rng_state = 3;
    size_t n0 = 5, n1 = SMALL_RUN ? 3000 : 20000, n = n0 + n1;
    double *p = malloc(2 * n * sizeof *p);
    size_t expect_dup = 0;
    for (size_t i = 0; i < n; i++) {
        if (i >= 20 && i % 7 == 0) {
            size_t j = (size_t)(urand() * (double)i);
            p[2 * i] = p[2 * j];
            p[2 * i + 1] = p[2 * j + 1];
            expect_dup++;
        } else {
            p[2 * i] = 4 * urand() - 2;
            p[2 * i + 1] = 4 * urand() - 2;
        }
    }
    /* The copies are the only coincident points. */
    assert_int_equal(count_distinct(p, n), n - expect_dup);
    cog_dt2 *dt = build(p, n0, NULL);
    check_dt2(dt, n0);
    cog_index *hint = malloc(n1 * sizeof *hint);
    for (size_t i = 0; i < n1; i++)
        hint[i] = (cog_index)(n0 + i) - 1;
    size_t dup;
    assert_int_equal(cog_dt2_insert(NULL, dt, n1, p + 2 * n0, hint, &dup), COG_OK);
    assert_int_equal(dup, expect_dup);
    check_dt2(dt, n - expect_dup);
    for (size_t i = 0; i < n; i++)
        assert_memory_equal(pt(dt, (cog_index)i), p + 2 * i, 2 * sizeof(double));
    /* Hints given in creation order keep the earlier copy. */
    for (cog_index v = 0; v < dt->nv; v++)
        assert_true(dt->vdup[v] <= v);
    cog_dt2 *all = build(p, n, NULL);
    check_dt2(all, n - expect_dup);
    size_t na, nb;
    uint64_t *sa = tri_signature(dt, &na), *sb = tri_signature(all, &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(sa, sb, na * sizeof *sa);
    free(sa);
    free(sb);
    cog_dt2_destroy(all);
    cog_dt2_destroy(dt);
    free(hint);
    free(p);
}

/* Successive large calls without hints (internal renumbering on a
 * non-empty triangulation): integer points first, then repeats of some of
 * them and non-integer points; numbering, duplicates and the triangulation
 * match one call over all points. */
static const double *sort_xy;
static int cmp_xy_index(const void *a, const void *b)
{
    cog_index x = *(const cog_index *)a, y = *(const cog_index *)b;
    const double *p = sort_xy + 2 * (size_t)x, *q = sort_xy + 2 * (size_t)y;
    for (int k = 0; k < 2; k++)
        if (p[k] != q[k])
            return p[k] < q[k] ? -1 : 1;
    return x < y ? -1 : x > y;
}

static void test_bulk_calls(void **state)
{
    (void)state;
    rng_state = 17;
    size_t n0 = SMALL_RUN ? 2000 : 10000, n1 = SMALL_RUN ? 2000 : 10000, n = n0 + n1;
    double *p = malloc(2 * n * sizeof *p);
    for (size_t i = 0; i < n0; i++)
        for (int k = 0; k < 2; k++)
            p[2 * i + k] = (double)(int)(urand() * 150);
    for (size_t i = n0; i < n; i++) {
        if (i % 5 == 0) {
            memcpy(p + 2 * i, p + 2 * (size_t)(urand() * (double)n0), 2 * sizeof *p);
        } else {
            for (int k = 0; k < 2; k++)
                p[2 * i + k] = urand() * 150;
        }
    }
    /* The lowest-numbered vertex at each position, and the distinct count. */
    cog_index *idx = malloc(n * sizeof *idx), *low = malloc(n * sizeof *low);
    for (size_t i = 0; i < n; i++)
        idx[i] = (cog_index)i;
    sort_xy = p;
    qsort(idx, n, sizeof *idx, cmp_xy_index);
    size_t distinct = 0, distinct0 = 0;
    for (size_t i = 0; i < n; i++) {
        bool same = i > 0 && memcmp(p + 2 * (size_t)idx[i], p + 2 * (size_t)idx[i - 1], 2 * sizeof *p) == 0;
        low[idx[i]] = same ? low[idx[i - 1]] : idx[i];
        distinct += !same;
        distinct0 += !same && (size_t)idx[i] < n0;
    }
    cog_dt2 *dt = build(p, n0, NULL);
    check_dt2(dt, distinct0);
    assert_int_equal(cog_dt2_insert(NULL, dt, n1, p + 2 * n0, NULL, NULL), COG_OK);
    assert_memory_equal(dt->xy, p, 2 * n * sizeof *p);
    check_dt2(dt, distinct);
    for (size_t i = 0; i < n; i++)
        assert_int_equal(dt->vdup[i], low[i]);
    cog_dt2 *all = build(p, n, NULL);
    size_t na, nb;
    uint64_t *sa = tri_signature(dt, &na), *sb = tri_signature(all, &nb);
    assert_int_equal(na, nb);
    assert_memory_equal(sa, sb, na * sizeof *sa);
    free(sa);
    free(sb);
    free(idx);
    free(low);
    cog_dt2_destroy(all);
    cog_dt2_destroy(dt);
    free(p);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_uniform),
        cmocka_unit_test(test_grid),
        cmocka_unit_test(test_grid_order),
        cmocka_unit_test(test_grid_jitter),
        cmocka_unit_test(test_circle),
        cmocka_unit_test(test_collinear_subsets),
        cmocka_unit_test(test_degenerate_input),
        cmocka_unit_test(test_duplicates_incremental),
        cmocka_unit_test(test_bulk_calls),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
