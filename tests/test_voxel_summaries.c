/*
 * test_voxel_summaries.c: the label-grid geometry's summaries, built once
 * in O(voxels) with shortcuts for uniform stretches (the bitmap of uniform
 * cells, the compact brick copy, the per-block label lists), against brute
 * force on grids whose widths sit around the stretch and brick sizes (15,
 * 16, 17, 31, 32, 33, 47 voxels): mostly one label with small blobs and lone
 * voxels, some at the ends of rows. Classification at random points and at
 * cell corners equals the trilinear reference, and "labels in box" equals
 * the voxels in the box.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "testlib_geometry.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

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

static void check_grid(const cog_labelgrid *g, tg_rng *r)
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
    /* Labels in boxes of every size. */
    int *has = calloc((size_t)g->nlabel, sizeof *has);
    int32_t *out = calloc((size_t)g->nlabel, sizeof *out);
    assert_non_null(has);
    assert_non_null(out);
    for (int it = 0; it < 3000; it++) {
        double lo[3], hi[3];
        for (int d = 0; d < 3; d++) {
            double s0 = tg_range(r, -1, n[d]), w = tg_range(r, 0, it % 3 ? 4 : n[d]);
            if (it % 5 == 0)
                s0 = floor(s0);
            lo[d] = s0;
            hi[d] = s0 + w;
        }
        if (n[2] == 1)
            lo[2] = hi[2] = 0;
        memset(has, 0, (size_t)g->nlabel * sizeof *has);
        tg_box_labels(g, lo, hi, has);
        int32_t count = -1;
        assert_int_equal(cog_geometry_labels_in_box(geo, lo, hi, out, g->nlabel, &count), COG_OK);
        int expect = 0;
        for (int32_t l = 0; l < g->nlabel; l++)
            expect += has[l];
        if (count != expect)
            fail_msg("%dx%dx%d: %d labels in box (%g..%g, %g..%g, %g..%g), brute force %d", (int)n[0], (int)n[1],
                     (int)n[2], (int)count, lo[0], hi[0], lo[1], hi[1], lo[2], hi[2], expect);
        for (int32_t q = 0; q < count; q++)
            assert_true(has[cog_labelgrid_label_index(g, out[q])]);
    }
    free(has);
    free(out);
    cog_geometry_free(geo);
}

static void test_widths_around_strides(void **state)
{
    (void)state;
    static const int32_t widths[] = {15, 16, 17, 31, 32, 33, 47};
    tg_rng r = {0x5eed};
    for (size_t w = 0; w < sizeof widths / sizeof widths[0]; w++) {
        for (int rep = 0; rep < 3; rep++) {
            int32_t ny = 5 + (int32_t)(tg_next(&r) % 8), nz = rep == 2 ? 1 : 5 + (int32_t)(tg_next(&r) % 6);
            sparse s;
            make_sparse(&s, &r, widths[w], ny, nz);
            cog_labelgrid *g = tg_grid(widths[w], ny, nz, sparse_fn, &s);
            assert_non_null(g);
            check_grid(g, &r);
            cog_labelgrid_free(g);
        }
    }
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_widths_around_strides),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
