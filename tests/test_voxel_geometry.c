/*
 * test_voxel_geometry.c: the label-grid geometry (DESIGN.md "Label grid,
 * trilinear classification"; Schmelzer §3.3-3.7) on hand-built grids with
 * known answers: classification against a brute-force reference, the exact
 * face against closed-form roots and dense bisection, the §3.6 rule on many
 * random segments, the line and vertex tables, test, the triple line of two
 * touching balls, labels_in_box against brute force, the summaries on
 * widths around the stretch and run sizes, every storage width of the
 * codes (one byte up to 256 labels, two up to 65,536, int32 values) with
 * the same answers, and the walk's two-label case against its general per-cell search, exact ties included.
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

/* ------------------------------------------------------------------------ */
/* Grids.                                                                    */

typedef struct balls {
    int n;
    double c[8][3], r[8];
    int32_t lab[8];
    int32_t background;
} balls;

static int32_t balls_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    const balls *b = user;
    for (int q = 0; q < b->n; q++) {
        double dx = i - b->c[q][0], dy = j - b->c[q][1], dz = k - b->c[q][2];
        if (dx * dx + dy * dy + dz * dz <= b->r[q] * b->r[q])
            return b->lab[q];
    }
    return b->background;
}

/* Two balls of labels 1 and 2 in background 0, overlapping slightly: ball 1
 * wins the overlap, so they share a flat-ish interface and a triple line. */
static balls touching_balls(void)
{
    balls b = {2, {{10, 12, 12}, {19, 12, 12}}, {5.5, 5.5}, {1, 2}, 0};
    return b;
}

static balls many_balls(void)
{
    balls b = {6,
               {{8, 8, 8}, {16, 9, 10}, {11, 17, 12}, {18, 18, 16}, {7, 14, 18}, {15, 12, 15}},
               {5, 4.2, 4.5, 4, 3.6, 3},
               {3, -7, 12, 5, 40000, 9},
               1};
    return b;
}

static int32_t single_voxel_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    (void)user;
    return (i == 2 && j == 2 && k == 2) ? 2 : 1;
}

static int32_t random_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    const uint64_t *p = user;
    tg_rng r = {(uint64_t)i * 73856093u ^ (uint64_t)j * 19349663u ^ (uint64_t)k * 83492791u ^ p[0]};
    return (int32_t)(tg_next(&r) % p[1]);
}

static cog_geometry *voxel(const cog_labelgrid *grid)
{
    cog_geometry *g = NULL;
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_voxel_geometry_create(&ctx, grid, &g), COG_OK);
    assert_non_null(g);
    return g;
}

static int32_t region_at(const cog_geometry *g, const double x[3])
{
    cog_node n;
    cog_node_init(&n, x[0], x[1], x[2]);
    return cog_geometry_region(g, &n, NULL);
}

/* Trilinear weight sum of label l at voxel coordinates u (reference). */
static double weight_of(const cog_labelgrid *g, const double uin[3], int32_t l)
{
    int32_t n[3] = {g->nx, g->ny, g->nz}, c[3];
    double f[3], s = 0;
    for (int d = 0; d < 3; d++) {
        double u = uin[d] < 0 ? 0 : (uin[d] > n[d] - 1 ? n[d] - 1 : uin[d]);
        c[d] = (int32_t)floor(u);
        if (c[d] > n[d] - 2)
            c[d] = n[d] - 2 < 0 ? 0 : n[d] - 2;
        f[d] = u - c[d];
    }
    for (int q = 0; q < 8; q++) {
        double w = 1;
        int32_t idx[3];
        for (int d = 0; d < 3; d++) {
            int bit = (q >> d) & 1;
            idx[d] = c[d] + bit > n[d] - 1 ? n[d] - 1 : c[d] + bit;
            w *= bit ? f[d] : 1 - f[d];
        }
        if (cog_labelgrid_get(g, idx[0] + (size_t)g->nx * (idx[1] + (size_t)g->ny * idx[2])) == l)
            s += w;
    }
    return s;
}

/* ------------------------------------------------------------------------ */

static void test_region_matches_reference(void **state)
{
    (void)state;
    balls b = many_balls();
    cog_labelgrid *grid = tg_grid(24, 26, 25, balls_fn, &b);
    assert_non_null(grid);
    /* Powers of two keep physical -> voxel coordinates exact. */
    grid->spacing[0] = 0.5;
    grid->spacing[1] = 2;
    grid->spacing[2] = 4;
    grid->origin[0] = -3;
    grid->origin[1] = 8;
    grid->origin[2] = 1;
    cog_geometry *g = voxel(grid);
    assert_int_equal(g->dim, 3);
    assert_true(fabs(g->hi[0] - (-3 + 23 * 0.5)) < 1e-12);
    tg_rng r = {1};
    int mismatch = 0;
    for (int it = 0; it < 100000; it++) {
        double u[3] = {tg_range(&r, 0, 23), tg_range(&r, 0, 25), tg_range(&r, 0, 24)};
        if (it % 10 == 0)
            u[it % 3] = floor(u[it % 3]); /* on cell walls too */
        double x[3];
        for (int d = 0; d < 3; d++)
            x[d] = grid->origin[d] + u[d] * grid->spacing[d];
        mismatch += region_at(g, x) != tg_classify(grid, u);
    }
    assert_int_equal(mismatch, 0);
    /* Voxel centres have their own label; outside points are clamped. */
    for (int it = 0; it < 1000; it++) {
        int32_t i = (int32_t)(tg_next(&r) % 24), j = (int32_t)(tg_next(&r) % 26),
                k = (int32_t)(tg_next(&r) % 25);
        double x[3] = {-3 + i * 0.5, 8 + j * 2.0, 1 + k * 4.0};
        assert_int_equal(region_at(g, x), cog_labelgrid_get(grid, i + 24 * (j + 26 * (size_t)k)));
    }
    double far[3] = {-100, 8, 1};
    assert_int_equal(region_at(g, far), cog_labelgrid_get(grid, 0));
    cog_geometry_free(g);
    cog_labelgrid_free(grid);
}

/* A single voxel of label 2 in label 1: along u_y = 2 + a, u_z = 2 + b the
 * weight of label 2 is (1-|u_x-2|)(1-|a|)(1-|b|), so the crossings are at
 * |u_x - 2| = 1 - 0.5 / ((1-|a|)(1-|b|)). */
static void test_face_closed_form(void **state)
{
    (void)state;
    cog_labelgrid *grid = tg_grid(5, 5, 5, single_voxel_fn, NULL);
    assert_non_null(grid);
    cog_geometry *g = voxel(grid);
    cog_index f12 = cog_labelgrid_face_id(grid, 1, 2);
    assert_true(f12 >= 0);
    tg_rng r = {7};
    for (int it = 0; it < 2000; it++) {
        double a = tg_range(&r, -0.25, 0.25), b = tg_range(&r, -0.25, 0.25);
        double root = 1 - 0.5 / ((1 - fabs(a)) * (1 - fabs(b)));
        double x0 = tg_range(&r, 0, 1.4), x1 = tg_range(&r, 2.6, 4);
        int rev = it & 1;
        cog_node n1, n2, ni;
        cog_node_init(&n1, rev ? x1 : x0, 2 + a, 2 + b);
        cog_node_init(&n2, 2 + (rev ? -0.01 : 0.01) * tg_uniform(&r), 2 + a, 2 + b);
        cog_node_init(&ni, 0, 0, 0);
        assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 1);
        double expect = rev ? 2 + root : 2 - root;
        assert_true(fabs(ni.x[0] - expect) < 1e-9);
        assert_true(fabs(ni.x[1] - (2 + a)) < 1e-12);
        assert_int_equal(ni.face, f12);
        assert_int_equal(ni.region, 2);
        /* And out again: from inside, the first crossing is on the far side. */
        cog_node_init(&n1, 2 + 0.1 * (tg_uniform(&r) - 0.5) * root, 2 + a, 2 + b);
        cog_node_init(&n2, rev ? x0 : x1, 2 + a, 2 + b);
        assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 1);
        expect = rev ? 2 - root : 2 + root;
        assert_true(fabs(ni.x[0] - expect) < 1e-9);
        assert_int_equal(ni.region, 1);
    }
    /* A segment that stays in label 1 between its ends finds nothing. */
    cog_node n1, n2, ni;
    cog_node_init(&n1, 0.2, 0.5, 0.5);
    cog_node_init(&n2, 3.8, 0.5, 3.9);
    cog_node_init(&ni, 0, 0, 0);
    assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 0);
    cog_geometry_free(g);
    cog_labelgrid_free(grid);
}

/* First crossing by dense sampling and 80 bisection steps. Returns -1 if
 * the samples see no change. */
static double reference_root(const cog_geometry *g, const double a[3], const double b[3])
{
    int32_t r0 = region_at(g, a);
    const int ns = 400;
    for (int k = 1; k <= ns; k++) {
        double x[3], t = (double)k / ns;
        for (int d = 0; d < 3; d++)
            x[d] = a[d] + t * (b[d] - a[d]);
        if (region_at(g, x) == r0)
            continue;
        double lo = (double)(k - 1) / ns, hi = t;
        for (int s = 0; s < 80; s++) {
            double m = 0.5 * (lo + hi);
            for (int d = 0; d < 3; d++)
                x[d] = a[d] + m * (b[d] - a[d]);
            if (region_at(g, x) == r0)
                lo = m;
            else
                hi = m;
        }
        return hi;
    }
    return -1;
}

static void random_segment(tg_rng *r, const cog_labelgrid *grid, double len, double a[3],
                           double b[3])
{
    int32_t n[3] = {grid->nx, grid->ny, grid->nz};
    for (;;) {
        double dir[3], nn = 0;
        for (int d = 0; d < 3; d++) {
            a[d] = tg_range(r, 0, n[d] - 1);
            dir[d] = tg_range(r, -1, 1);
            nn += dir[d] * dir[d];
        }
        if (n[2] == 1) {
            a[2] = 0;
            nn -= dir[2] * dir[2];
            dir[2] = 0;
        }
        nn = sqrt(nn);
        if (nn < 0.1)
            continue;
        int ok = 1;
        for (int d = 0; d < 3; d++) {
            b[d] = a[d] + dir[d] / nn * len;
            ok &= b[d] >= 0 && b[d] <= n[d] - 1;
        }
        if (ok)
            return;
    }
}

static void test_face_matches_dense_bisection(void **state)
{
    (void)state;
    balls b = many_balls();
    cog_labelgrid *grid = tg_grid(24, 26, 25, balls_fn, &b);
    cog_geometry *g = voxel(grid);
    tg_rng r = {11};
    int compared = 0;
    for (int it = 0; it < 3000; it++) {
        double a[3], e[3];
        random_segment(&r, grid, tg_range(&r, 1, 8), a, e);
        double tr = reference_root(g, a, e);
        cog_node n1, n2, ni;
        cog_node_init(&n1, a[0], a[1], a[2]);
        cog_node_init(&n2, e[0], e[1], e[2]);
        cog_node_init(&ni, 0, 0, 0);
        int hit = cog_geometry_face(g, &ni, &n1, &n2);
        if (tr < 0)
            continue; /* the samples may miss a thin sliver the exact walk sees */
        assert_int_equal(hit, 1);
        double len = sqrt((e[0] - a[0]) * (e[0] - a[0]) + (e[1] - a[1]) * (e[1] - a[1]) +
                          (e[2] - a[2]) * (e[2] - a[2]));
        double x[3];
        for (int d = 0; d < 3; d++)
            x[d] = a[d] + tr * (e[d] - a[d]);
        double dist = sqrt((x[0] - ni.x[0]) * (x[0] - ni.x[0]) + (x[1] - ni.x[1]) * (x[1] - ni.x[1]) +
                           (x[2] - ni.x[2]) * (x[2] - ni.x[2]));
        /* The exact walk may find an earlier crossing that the samples
         * skipped; it never finds a later one. */
        double tn = 0;
        for (int d = 0; d < 3; d++)
            if (fabs(e[d] - a[d]) > 1e-12) {
                tn = (ni.x[d] - a[d]) / (e[d] - a[d]);
                break;
            }
        assert_true(tn <= tr + 1e-9 / len);
        if (dist < 1e-6 || tr - tn > 1.0 / 400) {
            if (dist < 1e-6)
                assert_true(dist < 1e-9);
            compared += dist < 1e-6;
        } else {
            fail_msg("exact face at t=%.15g, dense bisection at t=%.15g", tn, tr);
        }
    }
    if (compared <= 600)
        fail_msg("only %d segments compared", compared);
    cog_geometry_free(g);
    cog_labelgrid_free(grid);
}

/* §3.6 on many random segments of a noisy five-label grid and of balls:
 * different end regions imply a crossing whose face names a pair with the
 * start region, and whose far side is another region. */
static void check_rule_36(const cog_labelgrid *grid, int nseg, double maxlen, uint64_t seed)
{
    cog_geometry *g = voxel(grid);
    tg_rng r = {seed};
    int differing = 0;
    for (int it = 0; it < nseg; it++) {
        double a[3], e[3];
        random_segment(&r, grid, tg_range(&r, 0.01, maxlen), a, e);
        cog_node n1, n2, ni;
        cog_node_init(&n1, a[0], a[1], a[2]);
        cog_node_init(&n2, e[0], e[1], e[2]);
        int32_t ra = cog_geometry_region(g, &n1, NULL), rb = cog_geometry_region(g, &n2, &n1);
        cog_node_init(&ni, 0, 0, 0);
        int hit = cog_geometry_face(g, &ni, &n1, &n2);
        if (ra != rb) {
            differing++;
            assert_int_equal(hit, 1);
        }
        if (hit) {
            assert_true(ni.face >= 0 && ni.face < grid->nface);
            int32_t fa = grid->face_label[2 * ni.face], fb = grid->face_label[2 * ni.face + 1];
            assert_true(fa == ra || fb == ra);
            assert_true(ni.region == (fa == ra ? fb : fa));
            assert_int_equal(cog_geometry_test(g, COG_KIND_REGION, ra, COG_KIND_FACE, ni.face),
                             COG_TEST_YES);
        }
    }
    assert_true(differing > nseg / 10);
    cog_geometry_free(g);
}

static void test_rule_36_random_segments(void **state)
{
    (void)state;
    uint64_t seed[2] = {5, 5};
    cog_labelgrid *noisy = tg_grid(20, 20, 20, random_fn, seed);
    check_rule_36(noisy, 100000, 4, 3);
    cog_labelgrid_free(noisy);
    balls b = many_balls();
    cog_labelgrid *grid = tg_grid(24, 26, 25, balls_fn, &b);
    check_rule_36(grid, 50000, 6, 4);
    cog_labelgrid_free(grid);
    /* More than 256 labels: two-byte codes, read without the byte paths. */
    uint64_t wide[2] = {6, 400};
    cog_labelgrid *many = tg_grid(16, 17, 15, random_fn, wide);
    assert_true(many->nlabel > 256);
    assert_int_equal(many->code_bytes, 2);
    check_rule_36(many, 30000, 3, 5);
    tg_rng r = {8};
    int mismatch = 0;
    cog_geometry *g = voxel(many);
    for (int it = 0; it < 20000; it++) {
        double u[3] = {tg_range(&r, 0, 15), tg_range(&r, 0, 16), tg_range(&r, 0, 14)};
        mismatch += region_at(g, u) != tg_classify(many, u);
    }
    assert_int_equal(mismatch, 0);
    cog_geometry_free(g);
    cog_labelgrid_free(many);
}

/* Line and vertex tables equal the brute-force triples and quadruples of
 * cell corner labels; test answers from them. */
static void test_tables_and_test(void **state)
{
    (void)state;
    uint64_t seed[2] = {9, 5};
    cog_labelgrid *grid = tg_grid(9, 8, 7, random_fn, seed);
    cog_geometry *g = voxel(grid);
    int tri[5][5][5], quad[5][5][5][5];
    memset(tri, 0, sizeof tri);
    memset(quad, 0, sizeof quad);
    for (int k = 0; k < 6; k++)
        for (int j = 0; j < 7; j++)
            for (int i = 0; i < 8; i++) {
                int has[5] = {0};
                for (int q = 0; q < 8; q++)
                    has[cog_labelgrid_get(grid, (i + (q & 1)) + 9 * ((j + ((q >> 1) & 1)) + 8 * (size_t)(k + (q >> 2))))] = 1;
                for (int a = 0; a < 5; a++)
                    for (int b = a + 1; b < 5; b++)
                        for (int c = b + 1; c < 5; c++) {
                            tri[a][b][c] |= has[a] && has[b] && has[c];
                            for (int d = c + 1; d < 5; d++)
                                quad[a][b][c][d] |= has[a] && has[b] && has[c] && has[d];
                        }
            }
    int ntri = 0, nquad = 0;
    for (int a = 0; a < 5; a++)
        for (int b = a + 1; b < 5; b++)
            for (int c = b + 1; c < 5; c++) {
                ntri += tri[a][b][c];
                for (int d = c + 1; d < 5; d++)
                    nquad += quad[a][b][c][d];
            }
    assert_int_equal(cog_voxel_geometry_nline(g), ntri);
    assert_int_equal(cog_voxel_geometry_nvertex(g), nquad);
    int32_t prev[3] = {-1, -1, -1};
    for (cog_index l = 0; l < ntri; l++) {
        int32_t lab[3];
        assert_int_equal(cog_voxel_geometry_line_labels(g, l, lab), COG_OK);
        assert_true(lab[0] < lab[1] && lab[1] < lab[2]);
        assert_true(tri[lab[0]][lab[1]][lab[2]]);
        assert_true(memcmp(prev, lab, sizeof lab) < 0 || prev[0] < lab[0] ||
                    (prev[0] == lab[0] && (prev[1] < lab[1] || (prev[1] == lab[1] && prev[2] < lab[2]))));
        memcpy(prev, lab, sizeof lab);
        for (int32_t reg = 0; reg < 5; reg++) {
            int in = reg == lab[0] || reg == lab[1] || reg == lab[2];
            assert_int_equal(cog_geometry_test(g, COG_KIND_REGION, reg, COG_KIND_LINE, l),
                             in ? COG_TEST_YES : COG_TEST_NO);
            assert_int_equal(cog_geometry_test(g, COG_KIND_LINE, l, COG_KIND_REGION, reg),
                             in ? COG_TEST_YES : COG_TEST_NO);
        }
        for (cog_index f = 0; f < grid->nface; f++) {
            int32_t a = grid->face_label[2 * f], b = grid->face_label[2 * f + 1];
            int ina = a == lab[0] || a == lab[1] || a == lab[2];
            int inb = b == lab[0] || b == lab[1] || b == lab[2];
            assert_int_equal(cog_geometry_test(g, COG_KIND_FACE, f, COG_KIND_LINE, l),
                             ina && inb ? COG_TEST_YES : COG_TEST_NO);
        }
    }
    for (cog_index v = 0; v < nquad; v++) {
        int32_t lab[4];
        assert_int_equal(cog_voxel_geometry_vertex_labels(g, v, lab), COG_OK);
        assert_true(quad[lab[0]][lab[1]][lab[2]][lab[3]]);
        assert_int_equal(cog_geometry_test(g, COG_KIND_VERTEX, v, COG_KIND_VERTEX, v), COG_TEST_YES);
    }
    assert_int_equal(cog_geometry_test(g, COG_KIND_FACE, 0, COG_KIND_FACE, 1), COG_TEST_NO);
    assert_int_equal(cog_geometry_test(g, COG_KIND_FACE, 0, COG_KIND_FACE, 0), COG_TEST_YES);
    assert_int_equal(cog_geometry_test(g, COG_KIND_REGION, 77, COG_KIND_FACE, 0), COG_TEST_UNKNOWN);
    assert_int_equal(cog_geometry_test(g, COG_KIND_LINE, ntri, COG_KIND_FACE, 0), COG_TEST_UNKNOWN);
    cog_geometry_free(g);
    cog_labelgrid_free(grid);
}

/* Solves S0 = S1 = S2 on the plane of the triangle near p by Newton steps in
 * the plane (finite differences): the true trilinear triple line point. */
static int triple_point(const cog_labelgrid *grid, const double tri[3][3], const double p[3],
                        double out[3])
{
    double e1[3], e2[3], x[3];
    for (int d = 0; d < 3; d++) {
        e1[d] = tri[1][d] - tri[0][d];
        e2[d] = tri[2][d] - tri[0][d];
        x[d] = p[d];
    }
    double n1 = sqrt(e1[0] * e1[0] + e1[1] * e1[1] + e1[2] * e1[2]);
    for (int d = 0; d < 3; d++)
        e1[d] /= n1;
    double dot = e1[0] * e2[0] + e1[1] * e2[1] + e1[2] * e2[2];
    for (int d = 0; d < 3; d++)
        e2[d] -= dot * e1[d];
    double n2 = sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
    for (int d = 0; d < 3; d++)
        e2[d] /= n2;
    for (int it = 0; it < 50; it++) {
        double F[2], J[2][2], h = 1e-7;
        double s0 = weight_of(grid, x, 0), s1 = weight_of(grid, x, 1), s2 = weight_of(grid, x, 2);
        F[0] = s0 - s1;
        F[1] = s1 - s2;
        for (int c = 0; c < 2; c++) {
            double y[3];
            for (int d = 0; d < 3; d++)
                y[d] = x[d] + h * (c ? e2[d] : e1[d]);
            double t0 = weight_of(grid, y, 0), t1 = weight_of(grid, y, 1), t2 = weight_of(grid, y, 2);
            J[0][c] = ((t0 - t1) - F[0]) / h;
            J[1][c] = ((t1 - t2) - F[1]) / h;
        }
        double det = J[0][0] * J[1][1] - J[0][1] * J[1][0];
        if (fabs(det) < 1e-14)
            return 0;
        double da = (F[0] * J[1][1] - F[1] * J[0][1]) / det;
        double db = (J[0][0] * F[1] - J[1][0] * F[0]) / det;
        for (int d = 0; d < 3; d++)
            x[d] -= da * e1[d] + db * e2[d];
        if (fabs(da) + fabs(db) < 1e-13)
            break;
    }
    memcpy(out, x, sizeof x);
    return fabs(weight_of(grid, x, 0) - weight_of(grid, x, 1)) < 1e-9 &&
           fabs(weight_of(grid, x, 1) - weight_of(grid, x, 2)) < 1e-9;
}

static void test_triple_line_of_touching_balls(void **state)
{
    (void)state;
    balls b = touching_balls();
    cog_labelgrid *grid = tg_grid(30, 25, 25, balls_fn, &b);
    cog_geometry *g = voxel(grid);
    g->accuracy.line_tolerance = 1e-4;
    /* The interface between the balls is near x = 14.5; its rim, the triple
     * line, is a circle of radius about 3.3 around the x axis there. */
    tg_rng r = {21};
    int found = 0;
    for (int it = 0; it < 40; it++) {
        double ang = tg_range(&r, 0, 6.283185307179586);
        double rad = 3.3 + tg_range(&r, -0.3, 0.3);
        double cy = 12 + rad * cos(ang), cz = 12 + rad * sin(ang);
        double oy = cos(ang), oz = sin(ang);
        /* A triangle in the plane holding the axis direction and the radial
         * direction: edge 0 runs from ball 1 into ball 2 inside the balls. */
        double tri[3][3] = {{13.2, cy - 1.2 * oy, cz - 1.2 * oz},
                            {16.0, cy - 1.0 * oy, cz - 1.0 * oz},
                            {14.6, cy + 1.6 * oy, cz + 1.6 * oz}};
        cog_node n1, n2, n3, nf, nl;
        cog_node_init(&n1, tri[0][0], tri[0][1], tri[0][2]);
        cog_node_init(&n2, tri[1][0], tri[1][1], tri[1][2]);
        cog_node_init(&n3, tri[2][0], tri[2][1], tri[2][2]);
        cog_node_init(&nf, 0, 0, 0);
        if (cog_geometry_region(g, &n1, NULL) != 1 || cog_geometry_region(g, &n2, NULL) != 2 ||
            cog_geometry_region(g, &n3, NULL) != 0)
            continue;
        assert_int_equal(cog_geometry_face(g, &nf, &n1, &n2), 1);
        assert_int_equal(nf.face, cog_labelgrid_face_id(grid, 1, 2));
        cog_node_init(&nl, 0, 0, 0);
        int h = cog_geometry_line(g, &nl, &nf, &n1, &n2, &n3);
        assert_int_equal(h, COG_HIT_INNER);
        int32_t lab[3];
        assert_int_equal(cog_voxel_geometry_line_labels(g, nl.line, lab), COG_OK);
        assert_int_equal(lab[0], 0);
        assert_int_equal(lab[1], 1);
        assert_int_equal(lab[2], 2);
        double q[3] = {0, 0, 0};
        assert_true(triple_point(grid, (const double (*)[3])tri, nl.x, q));
        double dist = sqrt((q[0] - nl.x[0]) * (q[0] - nl.x[0]) + (q[1] - nl.x[1]) * (q[1] - nl.x[1]) +
                           (q[2] - nl.x[2]) * (q[2] - nl.x[2]));
        assert_true(dist < 1e-3);
        found++;
    }
    assert_true(found >= 20);
    cog_geometry_free(g);
    cog_labelgrid_free(grid);
}

static int32_t many_labels_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    (void)user;
    /* 5000 distinct labels (more than 64 bitset words), in runs. */
    return ((i / 2) + 35 * (j / 2) + 35 * 21 * k) * 3 - 2000;
}

static void check_box_queries(const cog_labelgrid *grid, int nq, uint64_t seed)
{
    cog_geometry *g = voxel(grid);
    tg_rng r = {seed};
    int *has = calloc((size_t)grid->nlabel, sizeof *has);
    int32_t *out = calloc((size_t)grid->nlabel, sizeof *out);
    int32_t n[3] = {grid->nx, grid->ny, grid->nz};
    for (int it = 0; it < nq; it++) {
        double lo[3], hi[3];
        for (int d = 0; d < 3; d++) {
            double ext = n[d] - 1;
            double s = tg_range(&r, -2, ext + 1), w = tg_range(&r, 0, it % 4 == 0 ? ext : 6);
            if (it % 7 == 0)
                s = floor(s); /* exactly on voxel centres */
            lo[d] = grid->origin[d] + s * grid->spacing[d];
            hi[d] = grid->origin[d] + (s + (it % 9 == 0 ? 0 : w)) * grid->spacing[d];
        }
        if (n[2] == 1)
            lo[2] = hi[2] = 0;
        memset(has, 0, (size_t)grid->nlabel * sizeof *has);
        tg_box_labels(grid, lo, hi, has);
        int32_t count = -5;
        assert_int_equal(cog_geometry_labels_in_box(g, lo, hi, out, grid->nlabel, &count), COG_OK);
        int expect = 0;
        for (int32_t l = 0; l < grid->nlabel; l++)
            expect += has[l];
        assert_int_equal(count, expect);
        for (int32_t q = 0; q < count; q++) {
            assert_true(has[cog_labelgrid_label_index(grid, out[q])]);
            if (q)
                assert_true(out[q - 1] < out[q]);
        }
        /* A short output array still reports the total. */
        int32_t small[2];
        assert_int_equal(cog_geometry_labels_in_box(g, lo, hi, small, 2, &count), COG_OK);
        assert_int_equal(count, expect);
        if (expect >= 1)
            assert_int_equal(small[0], out[0]);
    }
    free(has);
    free(out);
    cog_geometry_free(g);
}

typedef struct sparse {
    int32_t n[3];
    int nblob;
    double c[8][3], r[8];
    int32_t lab[8];
    int nlone;
    int32_t lone[16][3], lone_lab[16];
} sparse;

static int32_t sparse_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    const sparse *s = user;
    for (int q = 0; q < s->nlone; q++)
        if (s->lone[q][0] == i && s->lone[q][1] == j && s->lone[q][2] == k)
            return s->lone_lab[q];
    for (int b = 0; b < s->nblob; b++) {
        double d2 = (i - s->c[b][0]) * (i - s->c[b][0]) + (j - s->c[b][1]) * (j - s->c[b][1]) +
                    (k - s->c[b][2]) * (k - s->c[b][2]);
        if (d2 < s->r[b] * s->r[b])
            return s->lab[b];
    }
    return 7;
}

static void make_sparse(sparse *s, tg_rng *r, int32_t nx, int32_t ny, int32_t nz)
{
    memset(s, 0, sizeof *s);
    s->n[0] = nx;
    s->n[1] = ny;
    s->n[2] = nz;
    s->nblob = 1 + (int)(tg_next(r) % 4);
    for (int b = 0; b < s->nblob; b++) {
        for (int d = 0; d < 3; d++)
            s->c[b][d] = tg_range(r, 0, s->n[d] - 1);
        s->r[b] = tg_range(r, 0.8, 4);
        s->lab[b] = (int32_t)(tg_next(r) % 5);
    }
    s->nlone = (int)(tg_next(r) % 12);
    for (int q = 0; q < s->nlone; q++) {
        for (int d = 0; d < 3; d++)
            s->lone[q][d] = (int32_t)(tg_next(r) % (uint64_t)s->n[d]);
        /* Ends of rows and starts of 16-voxel stretches. */
        if (q % 3 == 0)
            s->lone[q][0] = nx - 1 - (int32_t)(tg_next(r) % 2);
        else if (q % 3 == 1)
            s->lone[q][0] = (int32_t)(16 * (tg_next(r) % (uint64_t)(nx / 16 + 1)) % (uint64_t)nx);
        s->lone_lab[q] = 10 + (int32_t)(tg_next(r) % 3);
    }
}

static void check_sparse_grid(const cog_labelgrid *g, tg_rng *r)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_geometry *geo = NULL;
    assert_int_equal(cog_voxel_geometry_create(&ctx, g, &geo), COG_OK);
    int32_t n[3] = {g->nx, g->ny, g->nz};
    /* Classification: random points, and every cell corner and centre. */
    for (int it = 0; it < 4000; it++) {
        double u[3];
        for (int d = 0; d < 3; d++)
            u[d] = n[d] > 1 ? tg_range(r, 0, n[d] - 1) : 0;
        cog_node nd;
        cog_node_init(&nd, u[0], u[1], u[2]);
        int32_t got = cog_geometry_region(geo, &nd, NULL), want = tg_classify(g, u);
        if (got != want)
            fail_msg("%dx%dx%d: region %d at (%g, %g, %g), reference %d", (int)n[0], (int)n[1], (int)n[2],
                     (int)got, u[0], u[1], u[2], (int)want);
    }
    for (int32_t k = 0; k < n[2]; k++)
        for (int32_t j = 0; j < n[1]; j++)
            for (int32_t i = 0; i < n[0]; i++)
                for (int half = 0; half < 2; half++) {
                    double u[3] = {i + 0.5 * half, j + 0.5 * half, k + 0.5 * half};
                    if (u[0] > n[0] - 1 || u[1] > n[1] - 1 || u[2] > n[2] - 1)
                        continue;
                    cog_node nd;
                    cog_node_init(&nd, u[0], u[1], u[2]);
                    assert_int_equal(cog_geometry_region(geo, &nd, NULL), tg_classify(g, u));
                }
    cog_geometry_free(geo);
}

/* The summaries built once in O(voxels) with shortcuts for uniform
 * stretches (the bitmap of uniform cells, the byte per run of 64 cells,
 * the block lists), on grids whose widths sit around the stretch and run
 * sizes: mostly one
 * label with small blobs and lone voxels, some at the ends of rows.
 * Classification at random points and at cell corners and centres equals
 * the reference; labels in boxes equal brute force. */
static void test_widths_around_strides(void **state)
{
    (void)state;
    static const int32_t widths[] = {15, 16, 17, 31, 32, 33, 47, 64, 65, 66};
    tg_rng r = {0x5eed};
    for (size_t w = 0; w < sizeof widths / sizeof widths[0]; w++) {
        for (int rep = 0; rep < 3; rep++) {
            int32_t ny = 5 + (int32_t)(tg_next(&r) % 8), nz = rep == 2 ? 1 : 5 + (int32_t)(tg_next(&r) % 6);
            sparse s;
            make_sparse(&s, &r, widths[w], ny, nz);
            cog_labelgrid *g = tg_grid(widths[w], ny, nz, sparse_fn, &s);
            assert_non_null(g);
            check_sparse_grid(g, &r);
            check_box_queries(g, 3000, tg_next(&r));
            cog_labelgrid_free(g);
        }
    }
}

static void test_labels_in_box(void **state)
{
    (void)state;
    balls b = many_balls();
    cog_labelgrid *grid = tg_grid(27, 26, 25, balls_fn, &b);
    grid->spacing[0] = 0.7;
    grid->spacing[2] = 1.9;
    grid->origin[1] = -4.25;
    check_box_queries(grid, 3000, 31);
    cog_labelgrid_free(grid);
    cog_labelgrid *many = tg_grid(70, 41, 9, many_labels_fn, NULL);
    assert_true(many->nlabel > 4096);
    check_box_queries(many, 300, 32);
    cog_labelgrid_free(many);
    uint64_t seed[2] = {13, 5};
    cog_labelgrid *flat = tg_grid(37, 29, 1, random_fn, seed);
    check_box_queries(flat, 2000, 33);
    cog_labelgrid_free(flat);
}

static int32_t half_plane_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    (void)user;
    (void)k;
    return j >= 6 ? 8 : (i >= 5 ? 3 : 1);
}

/* 2D (nz == 1): bilinear classification and face; three labels meeting. */
static void test_2d_grid(void **state)
{
    (void)state;
    cog_labelgrid *grid = tg_grid(11, 12, 1, half_plane_fn, NULL);
    cog_geometry *g = voxel(grid);
    assert_int_equal(g->dim, 2);
    assert_null(g->vertex);
    /* Far from the other labels the boundary between 1 and 3 is x = 4.5
     * (label 1 wins the tie there as the smaller value). */
    cog_node n1, n2, ni;
    cog_node_init(&n1, 1.3, 2.2, 0);
    cog_node_init(&n2, 8.1, 2.9, 0);
    cog_node_init(&ni, 0, 0, 0);
    assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 1);
    assert_true(fabs(ni.x[0] - 4.5) < 1e-12);
    assert_true(ni.x[2] == 0);
    assert_int_equal(ni.region, 3);
    assert_int_equal(ni.face, cog_labelgrid_face_id(grid, 1, 3));
    assert_int_equal(cog_voxel_geometry_nline(g), 1);
    assert_int_equal(cog_voxel_geometry_nvertex(g), 0);
    /* Bilinear in the cell [4,5]x[5,6] around the triple point: label 8 has
     * weight fy, 1 has (1-fx)(1-fy), 3 has fx(1-fy); the triple point is
     * where all three equal 1/3: fy = 1/3, fx = 1/2. */
    double tri[3][3] = {{3.6, 5.0, 0}, {5.4, 5.1, 0}, {4.5, 6.0, 0}};
    cog_node a, b, c, nl;
    cog_node_init(&a, tri[0][0], tri[0][1], 0);
    cog_node_init(&b, tri[1][0], tri[1][1], 0);
    cog_node_init(&c, tri[2][0], tri[2][1], 0);
    assert_int_equal(cog_geometry_face(g, &ni, &a, &b), 1);
    g->accuracy.line_tolerance = 1e-5;
    cog_node_init(&nl, 0, 0, 0);
    assert_int_equal(cog_geometry_line(g, &nl, &ni, &a, &b, &c), COG_HIT_INNER);
    assert_int_equal(nl.line, 0);
    assert_true(fabs(nl.x[0] - 4.5) < 1e-4);
    assert_true(fabs(nl.x[1] - (5 + 1.0 / 3)) < 1e-4);
    check_rule_36(grid, 20000, 5, 41);
    cog_geometry_free(g);
    cog_labelgrid_free(grid);
}

/* ------------------------------------------------------------------------ */
/* The fast paths of the walk against a brute-force oracle.                  */

typedef struct plane {
    int axis;
    int32_t at; /* voxels with coordinate >= at along axis get label 2 */
} plane;

static int32_t plane_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    const plane *p = user;
    int32_t u[3] = {i, j, k};
    return u[p->axis] >= p->at ? 2 : 1;
}

/* A plane label change along each axis, along x at every offset around
 * the ends of the runs of 64 cells whose code one byte gives (a run just
 * before the change is uniform in its own voxels but its last cell is not:
 * neither the run's byte nor a block's list may stand for it), along y
 * and z around the 8-voxel blocks of the box summary. The boundary is
 * u = at - 0.5, label 1 winning the tie there. */
static void test_run_phases(void **state)
{
    (void)state;
    static const int32_t ats[3][8] = {{62, 63, 64, 65, 66, 127, 128, 129}, {4, 5, 6, 7, 8, 9, 4, 5},
                                      {4, 5, 6, 7, 8, 9, 4, 5}};
    tg_rng r = {77};
    for (int axis = 0; axis < 3; axis++) {
        int32_t n[3] = {17, 15, 13};
        if (axis == 0) {
            n[0] = 150;
            n[1] = 6;
            n[2] = 5;
        }
        for (int q = 0; q < 8; q++) {
            int32_t at = ats[axis][q];
            plane pl = {axis, at};
            cog_labelgrid *grid = tg_grid(n[0], n[1], n[2], plane_fn, &pl);
            cog_geometry *g = voxel(grid);
            double b = at - 0.5;
            for (int it = 0; it < 300; it++) {
                double x[3];
                for (int d = 0; d < 3; d++)
                    x[d] = tg_range(&r, 0, n[d] - 1);
                x[axis] = b + tg_range(&r, -1e-9, 1e-9);
                assert_int_equal(region_at(g, x), x[axis] > b ? 2 : 1);
                x[axis] = b;
                assert_int_equal(region_at(g, x), 1);
                x[axis] = tg_range(&r, 0, n[axis] - 1);
                assert_int_equal(region_at(g, x), tg_classify(grid, x));
            }
            for (int it = 0; it < 300; it++) {
                /* From well inside label 1 (across uniform runs) to label
                 * 2, and back. */
                double a[3], e[3];
                for (int d = 0; d < 3; d++) {
                    a[d] = tg_range(&r, 0, n[d] - 1);
                    e[d] = tg_range(&r, 0, n[d] - 1);
                }
                a[axis] = tg_range(&r, 0, b - 0.7);
                e[axis] = tg_range(&r, b + 0.7, n[axis] - 1);
                for (int dir = 0; dir < 2; dir++) {
                    const double *s = dir ? e : a, *t = dir ? a : e;
                    cog_node n1, n2, ni;
                    cog_node_init(&n1, s[0], s[1], s[2]);
                    cog_node_init(&n2, t[0], t[1], t[2]);
                    cog_node_init(&ni, 0, 0, 0);
                    assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 1);
                    assert_true(fabs(ni.x[axis] - b) < 1e-9);
                    assert_int_equal(ni.region, dir ? 1 : 2);
                    assert_int_equal(ni.face, cog_labelgrid_face_id(grid, 1, 2));
                }
                /* Up to the last uniform cell before the boundary: none. */
                double c[3] = {a[0], a[1], a[2]};
                c[axis] = at - 1;
                cog_node n1, n2, ni;
                cog_node_init(&n1, a[0], a[1], a[2]);
                cog_node_init(&n2, c[0], c[1], c[2]);
                cog_node_init(&ni, 0, 0, 0);
                assert_int_equal(cog_geometry_face(g, &ni, &n1, &n2), 0);
            }
            cog_geometry_free(g);
            cog_labelgrid_free(grid);
        }
    }
}

/* Large uniform regions (so that the walk passes whole runs of uniform
 * cells) with curved interfaces, in a grid whose sizes are not multiples of
 * the block size. */
static int32_t big_balls_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    (void)user;
    double dx = i - 14.3, dy = j - 12.1, dz = k - 15.7, ex = i - 25.2, ey = j - 17.9, ez = k - 9.4;
    if (ex * ex + ey * ey + ez * ez < 7.3 * 7.3)
        return 4;
    if (dx * dx + dy * dy + dz * dz < 9.6 * 9.6)
        return dx > 2.5 ? 9 : 2;
    return 0;
}

/* random_segment for grids with an axis of one voxel anywhere. */
static void oracle_segment(tg_rng *r, const cog_labelgrid *grid, double len, double a[3],
                           double b[3])
{
    int32_t n[3] = {grid->nx, grid->ny, grid->nz};
    for (;;) {
        double dir[3], nn = 0;
        for (int d = 0; d < 3; d++) {
            a[d] = tg_range(r, 0, n[d] - 1);
            dir[d] = n[d] > 1 ? tg_range(r, -1, 1) : 0;
            nn += dir[d] * dir[d];
        }
        nn = sqrt(nn);
        if (nn < 0.1)
            continue;
        int ok = 1;
        for (int d = 0; d < 3; d++) {
            b[d] = a[d] + dir[d] / nn * len;
            ok &= b[d] >= 0 && b[d] <= n[d] - 1;
        }
        if (ok)
            return;
    }
}

static int32_t thin_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    (void)j;
    return big_balls_fn(user, i, 12, k);
}

/* The oracle: the first change of tg_classify along a -> b by 1000 samples
 * and 80 bisection steps; -1 if the samples see none. *beyond gets the
 * class just past it. */
static double oracle_root(const cog_labelgrid *grid, const double a[3], const double b[3],
                          int32_t *beyond)
{
    int32_t r0 = tg_classify(grid, a);
    const int ns = 1000;
    for (int k = 1; k <= ns; k++) {
        double x[3], t = (double)k / ns;
        for (int d = 0; d < 3; d++)
            x[d] = a[d] + t * (b[d] - a[d]);
        if (tg_classify(grid, x) == r0)
            continue;
        double lo = (double)(k - 1) / ns, hi = t;
        for (int s = 0; s < 80; s++) {
            double m = 0.5 * (lo + hi);
            for (int d = 0; d < 3; d++)
                x[d] = a[d] + m * (b[d] - a[d]);
            if (tg_classify(grid, x) == r0)
                lo = m;
            else
                hi = m;
        }
        for (int d = 0; d < 3; d++)
            x[d] = a[d] + hi * (b[d] - a[d]);
        *beyond = tg_classify(grid, x);
        return hi;
    }
    return -1;
}

/* The exact face on random segments (from lattice points and cell walls
 * too) against the oracle, which reads the grid in the plainest way and so
 * shares none of the walk's shortcuts: uniform-cell bits, per-run labels,
 * the corner codes as one word, the two-label case, the face table by
 * index. */
static void check_against_oracle(const cog_labelgrid *grid, int nseg, double maxlen,
                                 uint64_t seed)
{
    cog_geometry *g = voxel(grid);
    tg_rng r = {seed};
    int compared = 0, crossings = 0;
    for (int it = 0; it < nseg; it++) {
        double a[3], e[3];
        oracle_segment(&r, grid, tg_range(&r, 0.3, maxlen), a, e);
        if (it % 4 == 1)
            for (int d = 0; d < 3; d++)
                a[d] = floor(a[d] + 0.5);
        else if (it % 4 == 2)
            a[it % 3] = floor(a[it % 3]);
        assert_int_equal(region_at(g, a), tg_classify(grid, a));
        int32_t beyond = 0;
        double tr = oracle_root(grid, a, e, &beyond);
        cog_node n1, n2, ni;
        cog_node_init(&n1, a[0], a[1], a[2]);
        cog_node_init(&n2, e[0], e[1], e[2]);
        cog_node_init(&ni, 0, 0, 0);
        int hit = cog_geometry_face(g, &ni, &n1, &n2);
        int32_t r0 = tg_classify(grid, a);
        if (tg_classify(grid, e) != r0)
            assert_int_equal(hit, 1);
        if (hit) {
            int32_t fa = grid->face_label[2 * ni.face], fb = grid->face_label[2 * ni.face + 1];
            assert_true(fa == r0 || fb == r0);
            assert_int_equal(ni.region, fa == r0 ? fb : fa);
        }
        if (tr < 0)
            continue; /* a sliver between samples; the rules above still hold */
        crossings++;
        assert_int_equal(hit, 1);
        double len = 0, tn = 0, big = 0;
        for (int d = 0; d < 3; d++) {
            len += (e[d] - a[d]) * (e[d] - a[d]);
            if (fabs(e[d] - a[d]) > big) {
                big = fabs(e[d] - a[d]);
                tn = (ni.x[d] - a[d]) / (e[d] - a[d]);
            }
        }
        len = sqrt(len);
        /* Never later than the oracle; an earlier crossing only where the
         * samples can have skipped it. */
        assert_true(tn <= tr + 1e-9 / len);
        if (tr - tn < 1.0 / 1000) {
            assert_true(fabs(tn - tr) * len < 1e-9);
            assert_int_equal(ni.region, beyond);
            compared++;
        }
    }
    print_message("oracle: %d segments, %d crossings, %d compared\n", nseg, crossings, compared);
    assert_true(compared > crossings * 9 / 10);
    assert_true(crossings > nseg / 10);
    cog_geometry_free(g);
}

static void test_face_against_oracle(void **state)
{
    (void)state;
    cog_labelgrid *big = tg_grid(37, 29, 33, big_balls_fn, NULL);
    check_against_oracle(big, 3000, 9, 101);
    cog_labelgrid_free(big);
    uint64_t seed[2] = {21, 3};
    cog_labelgrid *noisy = tg_grid(13, 11, 10, random_fn, seed);
    check_against_oracle(noisy, 2000, 4, 102);
    cog_labelgrid_free(noisy);
    balls b = many_balls();
    cog_labelgrid *six = tg_grid(24, 26, 25, balls_fn, &b);
    check_against_oracle(six, 2000, 8, 103);
    cog_labelgrid_free(six);
    /* 255 labels or more: the walk reads the grid itself. */
    uint64_t wide[2] = {22, 300};
    cog_labelgrid *many = tg_grid(11, 10, 9, random_fn, wide);
    assert_true(many->nlabel >= 255);
    check_against_oracle(many, 1000, 3, 104);
    cog_labelgrid_free(many);
    /* 2D, and an axis of one voxel that is not z. */
    cog_labelgrid *flat = tg_grid(23, 18, 1, half_plane_fn, NULL);
    check_against_oracle(flat, 1000, 6, 105);
    cog_labelgrid_free(flat);
    cog_labelgrid *thin = tg_grid(21, 1, 19, thin_fn, NULL);
    check_against_oracle(thin, 1000, 6, 106);
    cog_labelgrid_free(thin);
}

/* The exact face with the general per-cell search everywhere (a testing
 * entry of voxel_geometry.c, not part of the interface). */
int cog_voxel_geometry_face_general(const cog_geometry *g, cog_node *nint, const cog_node *n1,
                                    const cog_node *n2);

/* Labels by the parity of i + j + k: at every cell centre and along the
 * cell's axes through it the two labels tie exactly. */
static int32_t checker_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    const int32_t *lab = user;
    return lab[(i + j + k) & 1];
}

/* Segment ends on a lattice of quarter voxels (exactly representable):
 * starts on tie points and walls, segments inside tie planes. */
static void dyadic_segment(tg_rng *r, const cog_labelgrid *grid, double a[3], double b[3])
{
    int32_t n[3] = {grid->nx, grid->ny, grid->nz};
    for (;;) {
        int ok = 1, moving = 0;
        for (int d = 0; d < 3; d++) {
            a[d] = floor(tg_range(r, 0, 4.0 * (n[d] - 1))) / 4;
            b[d] = (tg_next(r) & 3) == 0 ? a[d] : floor(tg_range(r, 0, 4.0 * (n[d] - 1))) / 4;
            ok &= fabs(b[d] - a[d]) <= 5;
            moving |= b[d] != a[d];
        }
        if (ok && moving)
            return;
    }
}

/* The two-label case of the walk (the sign interpolant's coefficients and
 * the Halley search) against the general search (every label's cubic from
 * its corner products) on the same segments. From random points both give
 * the same answer: crossing (to 1e-12, or tol where crossings are
 * ill-conditioned), far region and face. From quarter-voxel points, where
 * labels tie exactly, rounding decides for the general search (and for a
 * floating-point oracle); there the two-label case is held to the tie rule
 * exactly: at the points t = k / 256 of the segment, whose classification
 * is exact in doubles, no change before its crossing, and a crossing if
 * the end's class differs. */
static void check_fast_against_general(const cog_labelgrid *grid, int nseg, double maxlen,
                                       double tol, uint64_t seed, int *hits, int *ties,
                                       int *disagree, int *dyadic_segments)
{
    cog_geometry *g = voxel(grid);
    tg_rng r = {seed};
    for (int it = 0; it < nseg; it++) {
        double a[3], e[3];
        int dyadic = it & 1;
        if (dyadic)
            dyadic_segment(&r, grid, a, e);
        else
            oracle_segment(&r, grid, tg_range(&r, 0.3, maxlen), a, e);
        cog_node n1, n2, nf, ng;
        cog_node_init(&n1, a[0], a[1], a[2]);
        cog_node_init(&n2, e[0], e[1], e[2]);
        cog_node_init(&nf, 0, 0, 0);
        cog_node_init(&ng, 0, 0, 0);
        int hf = cog_geometry_face(g, &nf, &n1, &n2);
        int hg = cog_voxel_geometry_face_general(g, &ng, &n1, &n2);
        int32_t r0 = tg_classify(grid, a);
        /* A start where two labels tie exactly: the smaller one is its
         * region. */
        for (int32_t l = 0; l < grid->nlabel; l++)
            for (int32_t m = l + 1; m < grid->nlabel; m++) {
                int32_t la = grid->label_value[l], lb = grid->label_value[m];
                double wa = weight_of(grid, a, la), wb = weight_of(grid, a, lb);
                if (wa == wb && wa > 0 && wa + wb == 1) {
                    (*ties)++;
                    assert_int_equal(region_at(g, a), la < lb ? la : lb);
                }
            }
        *hits += hf;
        if (!dyadic) {
            assert_int_equal(hf, hg);
            if (!hf)
                continue;
            assert_int_equal(nf.region, ng.region);
            assert_int_equal(nf.face, ng.face);
            for (int d = 0; d < 3; d++)
                assert_true(fabs(nf.x[d] - ng.x[d]) < tol);
            continue;
        }
        (*dyadic_segments)++;
        *disagree += !(hf == hg && (!hf || (nf.region == ng.region && fabs(nf.x[0] - ng.x[0]) < tol &&
                                             fabs(nf.x[1] - ng.x[1]) < tol &&
                                             fabs(nf.x[2] - ng.x[2]) < tol)));
        if (tg_classify(grid, e) != r0)
            assert_int_equal(hf, 1);
        double tn = 1, big = 0;
        if (hf) {
            assert_true(nf.region != r0);
            int32_t fa = grid->face_label[2 * nf.face], fb = grid->face_label[2 * nf.face + 1];
            assert_true((fa == r0 && fb == nf.region) || (fb == r0 && fa == nf.region));
            for (int d = 0; d < 3; d++)
                if (fabs(e[d] - a[d]) > big) {
                    big = fabs(e[d] - a[d]);
                    tn = (nf.x[d] - a[d]) / (e[d] - a[d]);
                }
        }
        for (int k = 1; k <= 256 && k < tn * 256 - 1e-6; k++) {
            double x[3];
            for (int d = 0; d < 3; d++)
                x[d] = a[d] + (k / 256.0) * (e[d] - a[d]);
            assert_int_equal(tg_classify(grid, x), r0);
        }
    }
    cog_geometry_free(g);
}

static void test_two_label_case_matches_general(void **state)
{
    (void)state;
    int hits = 0, ties = 0, disagree = 0, dyadic = 0;
    /* Two labels in noise: every corner mask occurs. */
    uint64_t two[2] = {31, 2};
    cog_labelgrid *noisy2 = tg_grid(12, 11, 10, random_fn, two);
    check_fast_against_general(noisy2, 20000, 4, 1e-12, 201, &hits, &ties, &disagree, &dyadic);
    cog_labelgrid_free(noisy2);
    /* Three labels: cells of two labels next to cells of three. */
    uint64_t three[2] = {32, 3};
    cog_labelgrid *noisy3 = tg_grid(11, 12, 10, random_fn, three);
    check_fast_against_general(noisy3, 20000, 4, 1e-12, 202, &hits, &ties, &disagree, &dyadic);
    cog_labelgrid_free(noisy3);
    /* Smooth interfaces of two, and where the balls meet, three labels. */
    cog_labelgrid *big = tg_grid(37, 29, 33, big_balls_fn, NULL);
    check_fast_against_general(big, 10000, 9, 1e-12, 203, &hits, &ties, &disagree, &dyadic);
    cog_labelgrid_free(big);
    /* Exact ties: planes at half voxels and the checker's cell centres,
     * with the smaller label first and second; the checker's crossings
     * run near saddles, where they are known to 1e-9 only. */
    for (int axis = 0; axis < 3; axis++) {
        plane pl = {axis, 5};
        cog_labelgrid *grid = tg_grid(10, 9, 11, plane_fn, &pl);
        check_fast_against_general(grid, 4000, 6, 1e-12, 204 + (uint64_t)axis, &hits, &ties,
                                   &disagree, &dyadic);
        cog_labelgrid_free(grid);
    }
    int32_t lab[2][2] = {{3, 7}, {7, 3}};
    for (int o = 0; o < 2; o++) {
        cog_labelgrid *grid = tg_grid(9, 10, 8, checker_fn, lab[o]);
        check_fast_against_general(grid, 6000, 4, 1e-9, 210 + (uint64_t)o, &hits, &ties, &disagree, &dyadic);
        cog_labelgrid_free(grid);
    }
    print_message("two-label case against the general one: %d crossings, %d exact ties at "
                  "starts, %d segments from quarter voxels where rounding decided otherwise "
                  "for the general search (of %d such segments)\n",
                  hits, ties, disagree, dyadic);
    assert_true(hits > 40000);
    assert_true(ties > 1000);
    /* The general search is a floating-point oracle: at exact ties its
     * rounding may decide either way (the two-label case was held to the
     * tie rule above), but only on a small share of the segments from
     * quarter voxels (measured: 210 of 37000). More means that one of the
     * two searches lost its exactness away from ties. */
    assert_int_equal(dyadic, 37000);
    assert_true(disagree * 100 < dyadic);
}

/* ------------------------------------------------------------------------ */
/* Storage widths: the same labels through every width of the codes.        */

/* Exactly nl labels (values spread over a wide range, negatives too), in
 * blobs of a few voxels with single voxels among them. */
static int32_t nlabel_fn(void *user, int32_t i, int32_t j, int32_t k)
{
    const int32_t *nl = user;
    int32_t id = i + 23 * (j + 19 * k);
    /* The first nl voxels carry every label once, the rest repeat them. */
    int32_t c = id < nl[0] ? id : (int32_t)((uint32_t)((i / 2) * 7919 + (j / 2) * 104729 + k * 1299709) % (uint32_t)nl[0]);
    return c * 4099 - 500000;
}

/* A copy of g whose storage is int32 label values (as for more than
 * 65,536 labels): a label new to the grid widens it, and putting the old
 * value back leaves the labels, and so the summary, as they were. */
static cog_labelgrid *widened(const cog_labelgrid *g, tg_label_fn fn, void *user)
{
    cog_labelgrid *w = tg_grid(g->nx, g->ny, g->nz, fn, user);
    assert_non_null(w);
    int32_t v0 = cog_labelgrid_get(w, 0);
    assert_int_equal(cog_labelgrid_set(NULL, w, 0, INT32_MAX), COG_OK);
    assert_int_equal(cog_labelgrid_set(NULL, w, 0, v0), COG_OK);
    assert_int_equal(w->code_bytes, 4);
    assert_int_equal(w->indexed, 0);
    return w;
}

/* Region at random points and at cell corners, face on random segments
 * (point, face, region beyond) and labels in random boxes: the same
 * answers from both grids, and region as the reference. */
static void check_same_answers(const cog_labelgrid *a, const cog_labelgrid *b, uint64_t seed)
{
    cog_geometry *ga = voxel(a), *gb = voxel(b);
    tg_rng r = {seed};
    int32_t n[3] = {a->nx, a->ny, a->nz};
    for (int it = 0; it < 20000; it++) {
        double x[3];
        for (int d = 0; d < 3; d++)
            x[d] = it % 4 ? tg_range(&r, 0, n[d] - 1) : (double)(tg_next(&r) % (uint64_t)n[d]);
        int32_t ra = region_at(ga, x);
        assert_int_equal(ra, region_at(gb, x));
        assert_int_equal(ra, tg_classify(a, x));
    }
    for (int it = 0; it < 5000; it++) {
        double p[3], e[3];
        random_segment(&r, a, tg_range(&r, 0.2, 6), p, e);
        cog_node n1, n2, ia, ib;
        cog_node_init(&n1, p[0], p[1], p[2]);
        cog_node_init(&n2, e[0], e[1], e[2]);
        cog_node_init(&ia, 0, 0, 0);
        cog_node_init(&ib, 0, 0, 0);
        int ha = cog_geometry_face(ga, &ia, &n1, &n2), hb = cog_geometry_face(gb, &ib, &n1, &n2);
        assert_int_equal(ha, hb);
        if (!ha)
            continue;
        assert_memory_equal(ia.x, ib.x, sizeof ia.x);
        assert_int_equal(ia.face, ib.face);
        assert_int_equal(ia.region, ib.region);
    }
    int32_t *oa = malloc((size_t)a->nlabel * sizeof *oa), *ob = malloc((size_t)a->nlabel * sizeof *ob);
    int *has = malloc((size_t)a->nlabel * sizeof *has);
    assert_non_null(oa);
    assert_non_null(ob);
    assert_non_null(has);
    for (int it = 0; it < 2000; it++) {
        double lo[3], hi[3];
        for (int d = 0; d < 3; d++) {
            lo[d] = tg_range(&r, -1, n[d]);
            hi[d] = lo[d] + tg_range(&r, 0, 9);
        }
        int32_t ca = -1, cb = -1;
        assert_int_equal(cog_geometry_labels_in_box(ga, lo, hi, oa, a->nlabel, &ca), COG_OK);
        assert_int_equal(cog_geometry_labels_in_box(gb, lo, hi, ob, a->nlabel, &cb), COG_OK);
        assert_int_equal(ca, cb);
        assert_memory_equal(oa, ob, (size_t)ca * sizeof *oa);
        memset(has, 0, (size_t)a->nlabel * sizeof *has);
        tg_box_labels(a, lo, hi, has);
        int expected = 0;
        for (int32_t l = 0; l < a->nlabel; l++)
            expected += has[l];
        assert_int_equal(ca, expected);
    }
    free(oa);
    free(ob);
    free(has);
    cog_geometry_free(ga);
    cog_geometry_free(gb);
}

/* 255, 256 and 257 labels (256 is the last one-byte count, and its last
 * label's code also marks runs of cells not known to be uniform), and a
 * plain phantom: byte or two-byte codes against int32 values, identical;
 * the geometry's own summaries in the width of the codes. */
static void test_storage_widths(void **state)
{
    (void)state;
    static const int32_t counts[] = {255, 256, 257};
    for (int c = 0; c < 3; c++) {
        int32_t nl[1] = {counts[c]};
        cog_labelgrid *g = tg_grid(23, 19, 11, nlabel_fn, nl);
        assert_non_null(g);
        assert_int_equal(g->nlabel, counts[c]);
        assert_int_equal(g->code_bytes, counts[c] <= 256 ? 1 : 2);
        assert_int_equal(g->indexed, 1);
        cog_labelgrid *w = widened(g, nlabel_fn, nl);
        check_same_answers(g, w, 100 + (uint64_t)c);
        /* What the geometry adds grows with the width of its codes. */
        cog_geometry *gg = voxel(g), *gw = voxel(w);
        assert_true(cog_voxel_geometry_bytes(gg) > 0);
        assert_true(cog_voxel_geometry_bytes(gg) < cog_voxel_geometry_bytes(gw));
        cog_geometry_free(gg);
        cog_geometry_free(gw);
        cog_labelgrid_free(w);
        cog_labelgrid_free(g);
    }
    balls b = many_balls();
    cog_labelgrid *g = tg_grid(24, 26, 25, balls_fn, &b);
    assert_int_equal(g->code_bytes, 1);
    cog_labelgrid *w = widened(g, balls_fn, &b);
    check_same_answers(g, w, 7);
    cog_labelgrid_free(w);
    cog_labelgrid_free(g);
}

static void test_bad_input(void **state)
{
    (void)state;
    cog_labelgrid *grid = NULL;
    assert_int_equal(cog_labelgrid_create(NULL, 4, 4, 4, &grid), COG_OK);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_geometry *g = (cog_geometry *)&ctx;
    assert_int_equal(cog_voxel_geometry_create(&ctx, grid, &g), COG_ERR_ARG);
    assert_null(g);
    assert_true(strstr(ctx.message, "analyzed") != NULL);
    assert_int_equal(cog_voxel_geometry_create(&ctx, NULL, &g), COG_ERR_ARG);
    cog_labelgrid_free(grid);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_region_matches_reference),
        cmocka_unit_test(test_face_closed_form),
        cmocka_unit_test(test_face_matches_dense_bisection),
        cmocka_unit_test(test_rule_36_random_segments),
        cmocka_unit_test(test_tables_and_test),
        cmocka_unit_test(test_triple_line_of_touching_balls),
        cmocka_unit_test(test_labels_in_box),
        cmocka_unit_test(test_widths_around_strides),
        cmocka_unit_test(test_2d_grid),
        cmocka_unit_test(test_run_phases),
        cmocka_unit_test(test_face_against_oracle),
        cmocka_unit_test(test_two_label_case_matches_general),
        cmocka_unit_test(test_storage_widths),
        cmocka_unit_test(test_bad_input),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
