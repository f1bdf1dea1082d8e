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

/* A grid of nl distinct labels (values label * step + base, ascending with
 * the label) in random order, every label present; its values kept in
 * want[n] (caller frees). */
static cog_labelgrid *grid_of_labels(int32_t nl, int32_t step, int32_t base, cog_sample_type type, int32_t **want)
{
    int32_t side = 2;
    while ((int64_t)side * side * side < nl)
        side++;
    cog_labelgrid *g = NULL;
    assert_int_equal(cog_labelgrid_create_typed(NULL, side, side, side, type, &g), COG_OK);
    size_t n = cog_labelgrid_voxels(g);
    int32_t *v = malloc(n * sizeof *v);
    assert_non_null(v);
    for (size_t i = 0; i < n; i++)
        v[i] = (int32_t)(i < (size_t)nl ? i : rnd() % (uint32_t)nl) * step + base;
    /* Shuffled, so that the first voxels do not hold the labels in order. */
    for (size_t i = n - 1; i > 0; i--) {
        size_t j = rnd() % (i + 1);
        int32_t t = v[i];
        v[i] = v[j];
        v[j] = t;
    }
    assert_int_equal(cog_labelgrid_set_run(NULL, g, 0, n, v), COG_OK);
    *want = v;
    return g;
}

/* The analysis narrows the storage to the indices of the labels present:
 * one byte up to 256 labels, two up to 65,536, int32 values beyond; the
 * values read back unchanged and the summary counts them. */
static void test_storage_by_label_count(void **state)
{
    (void)state;
    static const struct {
        int32_t nl, step, base;
        cog_sample_type type;
        int bytes_before, bytes_after;
    } cases[] = {
        {1, 1, 7, COG_SAMPLE_U8, 1, 1},           {2, 200, 3, COG_SAMPLE_U16, 2, 1},
        {255, 1, 0, COG_SAMPLE_U8, 1, 1},         {256, 1, 0, COG_SAMPLE_U8, 1, 1},
        {256, 1, -128, COG_SAMPLE_I8, 1, 1},      {256, 200, -30000, COG_SAMPLE_I16, 2, 1},
        {256, 99991, -2000000000, COG_SAMPLE_I32, 4, 1}, {257, 1, 0, COG_SAMPLE_U16, 2, 2},
        {257, 3, -100, COG_SAMPLE_I32, 4, 2},     {65536, 1, 0, COG_SAMPLE_U16, 2, 2},
        {65536, 7, -5, COG_SAMPLE_I32, 4, 2},     {65537, 1, 0, COG_SAMPLE_U32, 4, 4},
        {65537, -3, 1000000, COG_SAMPLE_I32, 4, 4},
    };
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        int32_t *want;
        int32_t step = cases[c].step, base = cases[c].base;
        if (step < 0) {
            /* Descending values: the first label is the largest. */
            base += step * (cases[c].nl - 1);
            step = -step;
        }
        cog_labelgrid *g = grid_of_labels(cases[c].nl, step, base, cases[c].type, &want);
        assert_int_equal(g->code_bytes, cases[c].bytes_before);
        assert_int_equal(g->indexed, 0);
        size_t n = cog_labelgrid_voxels(g);
        assert_int_equal(cog_labelgrid_analyze(NULL, g), COG_OK);
        assert_int_equal(g->nlabel, cases[c].nl);
        if (g->code_bytes != cases[c].bytes_after)
            fail_msg("%d labels of %s: %d-byte codes, expected %d", (int)cases[c].nl,
                     cog_sample_type_name(cases[c].type), (int)g->code_bytes, cases[c].bytes_after);
        assert_int_equal(g->indexed, cases[c].bytes_after < 4);
        assert_true(cog_labelgrid_bytes(g) >= n * (size_t)g->code_bytes);
        assert_true(cog_labelgrid_bytes(g) < n * (size_t)g->code_bytes + 16 * (size_t)g->nlabel + 4096 +
                                                 8 * (size_t)g->nface);
        int32_t *got = malloc(n * sizeof *got);
        assert_non_null(got);
        cog_labelgrid_get_run(g, 0, n, got);
        assert_memory_equal(got, want, n * sizeof *got);
        int64_t total = 0;
        for (int32_t l = 0; l < g->nlabel; l++) {
            assert_int_equal(g->label_value[l], base + l * step);
            total += g->label_voxels[l];
        }
        assert_int_equal(total, (int64_t)n);
        /* Analysed again: the same summary and storage. */
        assert_int_equal(cog_labelgrid_analyze(NULL, g), COG_OK);
        assert_int_equal(g->code_bytes, cases[c].bytes_after);
        cog_labelgrid_get_run(g, 0, n, got);
        assert_memory_equal(got, want, n * sizeof *got);
        free(got);
        free(want);
        cog_labelgrid_free(g);
    }
}

/* Storage before the analysis follows the sample type, fresh voxels read
 * 0; a value a narrow grid cannot hold widens it to int32 values, keeping
 * every other voxel; a label new to an analysed grid too. */
static void test_set_and_widen(void **state)
{
    (void)state;
    static const cog_sample_type types[] = {COG_SAMPLE_U8, COG_SAMPLE_I8, COG_SAMPLE_U16, COG_SAMPLE_I16,
                                            COG_SAMPLE_U32, COG_SAMPLE_I32};
    static const int bytes[] = {1, 1, 2, 2, 4, 4};
    for (int t = 0; t < 6; t++) {
        cog_labelgrid *g = NULL;
        assert_int_equal(cog_labelgrid_create_typed(NULL, 5, 4, 3, types[t], &g), COG_OK);
        assert_int_equal(g->code_bytes, bytes[t]);
        assert_int_equal(g->type, types[t]);
        for (size_t i = 0; i < 60; i++)
            assert_int_equal(cog_labelgrid_get(g, i), 0);
        assert_int_equal(cog_labelgrid_set(NULL, g, 7, 100), COG_OK);
        assert_int_equal(g->code_bytes, bytes[t]);
        assert_int_equal(cog_labelgrid_set(NULL, g, 8, -70000), COG_OK);
        assert_int_equal(g->code_bytes, 4);
        assert_int_equal(cog_labelgrid_get(g, 7), 100);
        assert_int_equal(cog_labelgrid_get(g, 8), -70000);
        assert_int_equal(cog_labelgrid_get(g, 9), 0);
        assert_int_equal(cog_labelgrid_analyze(NULL, g), COG_OK);
        assert_int_equal(g->code_bytes, 1);
        assert_int_equal(g->nlabel, 3);
        /* A present label: stays a byte; a new one: widens. */
        assert_int_equal(cog_labelgrid_set(NULL, g, 9, 100), COG_OK);
        assert_int_equal(g->code_bytes, 1);
        assert_int_equal(cog_labelgrid_set(NULL, g, 10, 5), COG_OK);
        assert_int_equal(g->code_bytes, 4);
        assert_int_equal(cog_labelgrid_get(g, 8), -70000);
        assert_int_equal(cog_labelgrid_get(g, 9), 100);
        assert_int_equal(cog_labelgrid_get(g, 10), 5);
        assert_int_equal(cog_labelgrid_analyze(NULL, g), COG_OK);
        assert_int_equal(g->nlabel, 4);
        assert_int_equal(g->label_voxels[cog_labelgrid_label_index(g, 100)], 2);
        cog_labelgrid_free(g);
    }
}

/* The memory a reader and the geometry need: a uint8 volume about 1.15
 * bytes a voxel (its indices and the geometry's summaries), a 16-bit one
 * two bytes while it is read; overflow is SIZE_MAX. */
static void test_estimate_bytes(void **state)
{
    (void)state;
    double n = 2000.0 * 2000 * 1000;
    size_t u8 = cog_labelgrid_estimate_bytes(2000, 2000, 1000, COG_SAMPLE_U8);
    assert_true((double)u8 > 1.1 * n && (double)u8 < 1.2 * n);
    size_t u16 = cog_labelgrid_estimate_bytes(2000, 2000, 1000, COG_SAMPLE_U16);
    assert_true((double)u16 >= 2 * n && (double)u16 < 2.01 * n);
    assert_true(cog_labelgrid_estimate_bytes(2000, 2000, 1000, COG_SAMPLE_I32) >= (size_t)(4 * n));
    assert_int_equal(cog_labelgrid_estimate_bytes(INT32_MAX, INT32_MAX, INT32_MAX, COG_SAMPLE_U8), SIZE_MAX);
    /* A real grid and geometry hold no more than the estimate. */
    cog_labelgrid *g = NULL;
    assert_int_equal(cog_labelgrid_create_typed(NULL, 70, 60, 50, COG_SAMPLE_U8, &g), COG_OK);
    for (size_t i = 0; i < cog_labelgrid_voxels(g); i++)
        assert_int_equal(cog_labelgrid_set(NULL, g, i, (i / 70 / 60) % 9 < 4 ? 0 : 3), COG_OK);
    assert_int_equal(cog_labelgrid_analyze(NULL, g), COG_OK);
    cog_geometry *geo = NULL;
    assert_int_equal(cog_voxel_geometry_create(NULL, g, &geo), COG_OK);
    size_t held = cog_labelgrid_bytes(g) + cog_voxel_geometry_bytes(geo);
    size_t est = cog_labelgrid_estimate_bytes(70, 60, 50, COG_SAMPLE_U8);
    if (held > est)
        fail_msg("grid and geometry hold %zu bytes, estimated %zu", held, est);
    assert_true(held > cog_labelgrid_voxels(g));
    cog_geometry_free(geo);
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
        cmocka_unit_test(test_storage_by_label_count),
        cmocka_unit_test(test_set_and_widen),
        cmocka_unit_test(test_estimate_bytes),
        cmocka_unit_test(test_type_names),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
