/*
 * test_labelgrid.c: the label grid's summary against brute force: labels
 * present and their counts, the face table (pairs meeting in a cell), ids
 * sorted by label value, and the overflow and argument checks.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static uint64_t rng_state = 0x9e3779b97f4a7c15ULL;

static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 11);
}

/* Brute force: pair (a,b) meets iff some cell holds both. */
static int brute_pair(const cog_labelgrid *g, int32_t a, int32_t b)
{
    int cx = g->nx > 1 ? g->nx - 1 : 1, cy = g->ny > 1 ? g->ny - 1 : 1, cz = g->nz > 1 ? g->nz - 1 : 1;
    for (int k = 0; k < cz; k++)
        for (int j = 0; j < cy; j++)
            for (int i = 0; i < cx; i++) {
                int ha = 0, hb = 0;
                for (int c = 0; c < 8; c++) {
                    int ii = i + ((c & 1) && g->nx > 1), jj = j + ((c & 2) && g->ny > 1),
                        kk = k + ((c & 4) && g->nz > 1);
                    int32_t v = cog_labelgrid_get(g, ii + (size_t)g->nx * (jj + (size_t)g->ny * kk));
                    ha |= v == a;
                    hb |= v == b;
                }
                if (ha && hb)
                    return 1;
            }
    return 0;
}

static void check_summary(cog_labelgrid *g, const int32_t *values, int nvalues)
{
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_labelgrid_analyze(&ctx, g), COG_OK);
    size_t n = cog_labelgrid_voxels(g);
    int64_t total = 0;
    int present = 0;
    for (int v = 0; v < nvalues; v++) {
        int64_t count = 0;
        for (size_t i = 0; i < n; i++)
            count += cog_labelgrid_get(g, i) == values[v];
        cog_index li = cog_labelgrid_label_index(g, values[v]);
        if (count == 0) {
            assert_int_equal(li, COG_NONE);
            continue;
        }
        present++;
        assert_int_not_equal(li, COG_NONE);
        assert_int_equal(g->label_voxels[li], count);
        total += count;
    }
    assert_int_equal(g->nlabel, present);
    assert_int_equal(total, (int64_t)n);
    for (int32_t i = 1; i < g->nlabel; i++)
        assert_true(g->label_value[i - 1] < g->label_value[i]);
    /* Face table: sorted, exactly the brute-force pairs. */
    for (int32_t f = 1; f < g->nface; f++) {
        const int32_t *p = g->face_label + 2 * (f - 1), *q = g->face_label + 2 * f;
        assert_true(p[0] < q[0] || (p[0] == q[0] && p[1] < q[1]));
    }
    int expected = 0;
    for (int a = 0; a < nvalues; a++)
        for (int b = a + 1; b < nvalues; b++) {
            int32_t la = values[a] < values[b] ? values[a] : values[b];
            int32_t lb = values[a] < values[b] ? values[b] : values[a];
            int meets = brute_pair(g, la, lb);
            cog_index f = cog_labelgrid_face_id(g, la, lb);
            assert_int_equal(f == COG_NONE, !meets);
            assert_int_equal(cog_labelgrid_face_id(g, lb, la), f);
            if (meets) {
                assert_int_equal(g->face_label[2 * f], la);
                assert_int_equal(g->face_label[2 * f + 1], lb);
            }
            expected += meets;
        }
    assert_int_equal(g->nface, expected);
}

static void test_random_blocks(void **state)
{
    (void)state;
    /* Random blocks of labels, including negative and large values (int32). */
    static const int32_t values[] = {-7, 0, 3, 250, 70000, 2147483647};
    for (int trial = 0; trial < 20; trial++) {
        int nx = 2 + (int)(rnd() % 9), ny = 1 + (int)(rnd() % 9), nz = 1 + (int)(rnd() % 7);
        cog_labelgrid *g = NULL;
        assert_int_equal(cog_labelgrid_create(NULL, nx, ny, nz, &g), COG_OK);
        g->type = COG_SAMPLE_I32;
        size_t n = cog_labelgrid_voxels(g);
        for (size_t i = 0; i < n; i++)
            cog_labelgrid_set(NULL, g, i, (rnd() % 3 == 0 && i > 0) ? cog_labelgrid_get(g, i - 1) : values[rnd() % 6]);
        check_summary(g, values, 6);
        cog_labelgrid_free(g);
    }
}

static void test_long_runs(void **state)
{
    (void)state;
    /* Rows long enough for the block-wise skipping of uniform stretches
     * (runs and cells are passed 16 at a time): a uniform background with
     * lone voxels at random places, some on the first or last column of a
     * block, and short runs across block borders; narrow and wide types. */
    static const int32_t values[] = {0, 5, 9, 300};
    for (int trial = 0; trial < 24; trial++) {
        int nx = trial % 3 ? 17 + (int)(rnd() % 60) : 16 * (1 + (int)(rnd() % 4)) + 1, ny = 1 + (int)(rnd() % 5), nz = 1 + (int)(rnd() % 4);
        cog_labelgrid *g = NULL;
        assert_int_equal(cog_labelgrid_create(NULL, nx, ny, nz, &g), COG_OK);
        g->type = trial & 1 ? COG_SAMPLE_I32 : COG_SAMPLE_U16;
        size_t n = cog_labelgrid_voxels(g);
        for (size_t i = 0; i < n; i++)
            cog_labelgrid_set(NULL, g, i, 0);
        int islands = (int)(rnd() % 4);
        for (int k = 0; k < islands; k++) {
            size_t at = rnd() % n;
            size_t row = (at / (size_t)nx) * (size_t)nx;
            if (rnd() % 3 == 0)
                at = row + 16 * (rnd() % (size_t)(nx / 16 + 1)) + rnd() % 2;
            else if (rnd() % 2)
                at = row + (size_t)nx - 1;
            size_t len = rnd() % 3 ? 1 : 1 + rnd() % 20;
            int32_t v = values[1 + rnd() % 3];
            for (size_t q = at; q < at + len && q < n; q++)
                cog_labelgrid_set(NULL, g, q, v);
        }
        check_summary(g, values, 4);
        cog_labelgrid_free(g);
    }
}

static void test_narrow_types(void **state)
{
    (void)state;
    /* uint16 values above 32767 and int8 negatives go through the histogram. */
    static const int32_t u16[] = {0, 1, 40000, 65535};
    static const int32_t i8[] = {-128, -1, 0, 127};
    for (int t = 0; t < 2; t++) {
        cog_labelgrid *g = NULL;
        assert_int_equal(cog_labelgrid_create(NULL, 7, 6, 5, &g), COG_OK);
        g->type = t ? COG_SAMPLE_I8 : COG_SAMPLE_U16;
        const int32_t *v = t ? i8 : u16;
        for (size_t i = 0; i < cog_labelgrid_voxels(g); i++)
            cog_labelgrid_set(NULL, g, i, v[rnd() % 4]);
        check_summary(g, v, 4);
        cog_labelgrid_free(g);
    }
}

static void test_diagonal_contact(void **state)
{
    (void)state;
    /* Two labels touching only across a cell diagonal still share a face:
     * the trilinear classification gives each a corner of that cell. */
    cog_labelgrid *g = NULL;
    assert_int_equal(cog_labelgrid_create(NULL, 4, 4, 4, &g), COG_OK);
    cog_labelgrid_set(NULL, g, 1 + 4 * (1 + 4 * 1), 5);
    cog_labelgrid_set(NULL, g, 2 + 4 * (2 + 4 * 2), 9);
    assert_int_equal(cog_labelgrid_analyze(NULL, g), COG_OK);
    assert_int_equal(g->nlabel, 3);
    assert_int_equal(g->nface, 3);
    assert_int_not_equal(cog_labelgrid_face_id(g, 5, 9), COG_NONE);
    assert_int_equal(cog_labelgrid_face_id(g, 5, 5), COG_NONE);
    /* Moved one voxel further apart, they no longer meet. */
    cog_labelgrid_set(NULL, g, 2 + 4 * (2 + 4 * 2), 0);
    cog_labelgrid_set(NULL, g, 3 + 4 * (3 + 4 * 3), 9);
    assert_int_equal(cog_labelgrid_analyze(NULL, g), COG_OK);
    assert_int_equal(cog_labelgrid_face_id(g, 5, 9), COG_NONE);
    assert_int_equal(g->nface, 2);
    cog_labelgrid_free(g);
}

static void test_limits(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = (cog_labelgrid *)1;
    assert_int_equal(cog_labelgrid_create(&ctx, 0, 5, 5, &g), COG_ERR_ARG);
    assert_null(g);
    assert_non_null(strstr(ctx.message, "0 x 5 x 5"));
    assert_int_equal(cog_labelgrid_create(&ctx, INT32_MAX, INT32_MAX, INT32_MAX, &g), COG_ERR_LIMIT);
    assert_non_null(strstr(ctx.message, "overflow"));
    ctx.memory_limit = 1000;
    assert_int_equal(cog_labelgrid_create(&ctx, 100, 100, 1, &g), COG_ERR_LIMIT);
    assert_non_null(strstr(ctx.message, "memory cap"));
    ctx.memory_limit = 0;
    assert_int_equal(cog_labelgrid_create(&ctx, 3, 3, 3, &g), COG_OK);
    g->spacing[1] = -1;
    assert_int_equal(cog_labelgrid_check(&ctx, g), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "y spacing"));
    g->spacing[1] = 1;
    g->origin[2] = 1.0 / 0.0;
    assert_int_equal(cog_labelgrid_check(&ctx, g), COG_ERR_ARG);
    g->origin[2] = 0;
    assert_int_equal(cog_labelgrid_check(&ctx, g), COG_OK);
    cog_labelgrid_free(g);
}

static void test_type_names(void **state)
{
    (void)state;
    for (int t = COG_SAMPLE_U8; t <= COG_SAMPLE_I32; t++) {
        cog_sample_type back;
        assert_int_equal(cog_sample_type_parse(cog_sample_type_name((cog_sample_type)t), &back), 0);
        assert_int_equal(back, t);
    }
    cog_sample_type x;
    assert_int_equal(cog_sample_type_parse("float32", &x), -1);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_random_blocks),
        cmocka_unit_test(test_long_runs),
        cmocka_unit_test(test_narrow_types),
        cmocka_unit_test(test_diagonal_contact),
        cmocka_unit_test(test_limits),
        cmocka_unit_test(test_type_names),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
