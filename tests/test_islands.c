/*
 * test_islands.c: connected components of the labels and the removal of
 * islands (islands.c): exact counts on hand-built grids, 6- against
 * 26-connectivity and 4 against 8 in 2D, the tie rule, islands inside
 * islands, a label that disappears, and random grids of every storage
 * width against a breadth-first search written here.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"

#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static uint64_t rng_state = 0x2545f4914f6cdd1dULL;

static uint32_t rnd(void)
{
    rng_state ^= rng_state << 13;
    rng_state ^= rng_state >> 7;
    rng_state ^= rng_state << 17;
    return (uint32_t)(rng_state >> 11);
}

static cog_labelgrid *grid_of(int32_t nx, int32_t ny, int32_t nz, const int32_t *v)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = NULL;
    assert_int_equal(cog_labelgrid_create(&ctx, nx, ny, nz, &g), COG_OK);
    assert_int_equal(cog_labelgrid_set_run(&ctx, g, 0, cog_labelgrid_voxels(g), v), COG_OK);
    assert_int_equal(cog_labelgrid_analyze(&ctx, g), COG_OK);
    return g;
}

static int32_t at(const cog_labelgrid *g, int i, int j, int k)
{
    return cog_labelgrid_get(g, (size_t)i + (size_t)g->nx * ((size_t)j + (size_t)g->ny * (size_t)k));
}

/* Components by breadth-first search with an explicit queue: comp[v] is
 * the component of voxel v, numbered in voxel order; returns the count. */
static int64_t brute_components(const cog_labelgrid *g, bool full, int32_t *comp, int64_t *size)
{
    size_t n = cog_labelgrid_voxels(g);
    size_t *queue = malloc(n * sizeof *queue);
    assert_non_null(queue);
    for (size_t v = 0; v < n; v++)
        comp[v] = -1;
    int64_t nc = 0;
    int nx = g->nx, ny = g->ny, nz = g->nz;
    for (size_t s = 0; s < n; s++) {
        if (comp[s] >= 0)
            continue;
        int32_t label = cog_labelgrid_get(g, s);
        size_t head = 0, tail = 0;
        queue[tail++] = s;
        comp[s] = (int32_t)nc;
        size[nc] = 0;
        while (head < tail) {
            size_t v = queue[head++];
            size[nc]++;
            int i = (int)(v % (size_t)nx), j = (int)(v / (size_t)nx % (size_t)ny), k = (int)(v / ((size_t)nx * ny));
            for (int dk = -1; dk <= 1; dk++)
                for (int dj = -1; dj <= 1; dj++)
                    for (int di = -1; di <= 1; di++) {
                        int m = abs(di) + abs(dj) + abs(dk);
                        if (m == 0 || (!full && m > 1))
                            continue;
                        int a = i + di, b = j + dj, c = k + dk;
                        if (a < 0 || b < 0 || c < 0 || a >= nx || b >= ny || c >= nz)
                            continue;
                        size_t w = (size_t)a + (size_t)nx * ((size_t)b + (size_t)ny * (size_t)c);
                        if (comp[w] < 0 && cog_labelgrid_get(g, w) == label) {
                            comp[w] = (int32_t)nc;
                            queue[tail++] = w;
                        }
                    }
        }
        nc++;
    }
    free(queue);
    return nc;
}

/* cog_labelgrid_components against the search, every field. */
static void check_components(const cog_labelgrid *g, cog_connectivity conn, int64_t min)
{
    size_t n = cog_labelgrid_voxels(g);
    int32_t *comp = malloc(n * sizeof *comp);
    int64_t *size = malloc(n * sizeof *size);
    cog_label_components *got = calloc((size_t)g->nlabel, sizeof *got);
    cog_label_components *want = calloc((size_t)g->nlabel, sizeof *want);
    assert_true(comp && size && got && want);
    int64_t nc = brute_components(g, conn == COG_CONNECT_FULL, comp, size);
    /* Components are numbered in the order of their first voxels. */
    int32_t next = 0;
    for (size_t v = 0; v < n; v++) {
        if (comp[v] != next)
            continue;
        next++;
        cog_index l = cog_labelgrid_label_index(g, cog_labelgrid_get(g, v));
        assert_int_not_equal(l, COG_NONE);
        cog_label_components *w = &want[l];
        int64_t s = size[comp[v]];
        if (w->components == 0 || s > w->largest)
            w->largest = s;
        if (w->components == 0 || s < w->smallest)
            w->smallest = s;
        w->components++;
        w->under += s < min;
        w->under_voxels += s < min ? s : 0;
    }
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_labelgrid_components(&ctx, g, conn, min, got), COG_OK);
    int64_t total = 0;
    for (int32_t l = 0; l < g->nlabel; l++) {
        assert_int_equal(got[l].label, g->label_value[l]);
        assert_int_equal(got[l].components, want[l].components);
        assert_int_equal(got[l].largest, want[l].largest);
        assert_int_equal(got[l].smallest, want[l].smallest);
        assert_int_equal(got[l].under, want[l].under);
        assert_int_equal(got[l].under_voxels, want[l].under_voxels);
        total += got[l].components;
    }
    assert_int_equal(total, nc);
    free(comp);
    free(size);
    free(got);
    free(want);
}

static cog_label_components components_of(const cog_labelgrid *g, cog_connectivity conn, int32_t label,
                                          int64_t min)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_label_components *c = calloc((size_t)g->nlabel, sizeof *c);
    assert_non_null(c);
    assert_int_equal(cog_labelgrid_components(&ctx, g, conn, min, c), COG_OK);
    cog_index l = cog_labelgrid_label_index(g, label);
    assert_int_not_equal(l, COG_NONE);
    cog_label_components r = c[l];
    free(c);
    return r;
}

/* A 10 x 8 x 6 background with: a 2x2x2 cube of 1; three single voxels of
 * 2; two voxels of 3 that share an edge only; two of 4 that share a
 * corner only. */
static cog_labelgrid *constructed(void)
{
    enum { NX = 10, NY = 8, NZ = 6 };
    int32_t v[NX * NY * NZ] = {0};
#define V(i, j, k) v[(i) + NX * ((j) + NY * (k))]
    for (int k = 1; k < 3; k++)
        for (int j = 1; j < 3; j++)
            for (int i = 1; i < 3; i++)
                V(i, j, k) = 1;
    V(6, 1, 1) = 2;
    V(8, 6, 4) = 2;
    V(0, 7, 5) = 2;
    V(5, 5, 2) = 3;
    V(6, 6, 2) = 3; /* edge along z */
    V(2, 5, 4) = 4;
    V(3, 6, 5) = 4; /* corner */
#undef V
    return grid_of(NX, NY, NZ, v);
}

static void test_constructed_counts(void **state)
{
    (void)state;
    cog_labelgrid *g = constructed();
    cog_label_components c;
    c = components_of(g, COG_CONNECT_FACE, 1, 9);
    assert_int_equal(c.components, 1);
    assert_int_equal(c.largest, 8);
    assert_int_equal(c.under, 1);
    c = components_of(g, COG_CONNECT_FACE, 2, 2);
    assert_int_equal(c.components, 3);
    assert_int_equal(c.largest, 1);
    assert_int_equal(c.under, 3);
    assert_int_equal(c.under_voxels, 3);
    /* 6-connectivity parts what touches along an edge or at a corner,
     * 26-connectivity joins it. */
    assert_int_equal(components_of(g, COG_CONNECT_FACE, 3, 2).components, 2);
    assert_int_equal(components_of(g, COG_CONNECT_FULL, 3, 2).components, 1);
    assert_int_equal(components_of(g, COG_CONNECT_FULL, 3, 2).under, 0);
    assert_int_equal(components_of(g, COG_CONNECT_FACE, 4, 2).components, 2);
    assert_int_equal(components_of(g, COG_CONNECT_FULL, 4, 2).components, 1);
    c = components_of(g, COG_CONNECT_FACE, 0, 1);
    assert_int_equal(c.components, 1);
    assert_int_equal(c.largest, 10 * 8 * 6 - 8 - 3 - 2 - 2);
    assert_int_equal(c.under, 0);
    check_components(g, COG_CONNECT_FACE, 2);
    check_components(g, COG_CONNECT_FULL, 2);
    cog_labelgrid_free(g);
}

/* 2D: a 5 x 5 checkerboard is 25 components with 4 neighbours and two
 * with 8. */
static void test_2d_checkerboard(void **state)
{
    (void)state;
    int32_t v[25];
    for (int i = 0; i < 25; i++)
        v[i] = 1 + (i % 5 + i / 5) % 2;
    cog_labelgrid *g = grid_of(5, 5, 1, v);
    assert_int_equal(components_of(g, COG_CONNECT_FACE, 1, 1).components, 13);
    assert_int_equal(components_of(g, COG_CONNECT_FACE, 2, 1).components, 12);
    assert_int_equal(components_of(g, COG_CONNECT_FULL, 1, 1).components, 1);
    assert_int_equal(components_of(g, COG_CONNECT_FULL, 2, 1).components, 1);
    assert_int_equal(components_of(g, COG_CONNECT_FULL, 2, 1).largest, 12);
    check_components(g, COG_CONNECT_FACE, 1);
    check_components(g, COG_CONNECT_FULL, 1);
    cog_labelgrid_free(g);
}

static cog_island_stats remove_ok(cog_labelgrid *g, int64_t min, cog_connectivity conn)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_island_stats s;
    memset(&s, 0xff, sizeof s);
    assert_int_equal(cog_labelgrid_remove_islands(&ctx, g, min, conn, &s), COG_OK);
    return s;
}

/* The one component of label 7 is small: it takes the surrounding label
 * and label 7 is gone. */
static void test_label_disappears(void **state)
{
    (void)state;
    int32_t v[64];
    for (int i = 0; i < 64; i++)
        v[i] = 1;
    v[9] = v[10] = v[18] = 7;
    cog_labelgrid *g = grid_of(8, 8, 1, v);
    cog_island_stats s = remove_ok(g, 4, COG_CONNECT_FACE);
    assert_int_equal(s.components, 2);
    assert_int_equal(s.islands, 1);
    assert_int_equal(s.voxels, 3);
    assert_int_equal(s.labels_before, 2);
    assert_int_equal(s.labels_after, 1);
    assert_int_equal(g->nlabel, 1);
    assert_int_equal(g->label_value[0], 1);
    assert_int_equal(g->label_voxels[0], 64);
    assert_int_equal(cog_labelgrid_label_index(g, 7), COG_NONE);
    /* Three voxels are no island at --min-island 3. */
    v[9] = v[10] = v[18] = 7;
    cog_labelgrid *h = grid_of(8, 8, 1, v);
    s = remove_ok(h, 3, COG_CONNECT_FACE);
    assert_int_equal(s.islands, 0);
    assert_int_equal(s.labels_after, 2);
    assert_int_equal(at(h, 1, 1, 0), 7);
    cog_labelgrid_free(g);
    cog_labelgrid_free(h);
}

/* A voxel of 9 with two faces on 3 and two on 5 takes 3, the smaller,
 * however the sides lie; with three faces on 5 it takes 5. */
static void test_tie_rule(void **state)
{
    (void)state;
    static const int32_t a[21] = {3, 3, 3, 3, 3, 3, 3, 3, 3, 3, 9, 5, 5, 5, 5, 5, 5, 5, 5, 5, 5};
    static const int32_t b[21] = {5, 5, 5, 5, 5, 5, 5, 5, 5, 5, 9, 3, 3, 3, 3, 3, 3, 3, 3, 3, 3};
    static const int32_t c[21] = {3, 3, 3, 5, 5, 5, 5, 3, 3, 3, 9, 5, 5, 5, 3, 3, 3, 5, 5, 5, 5};
    cog_labelgrid *g = grid_of(7, 3, 1, a);
    cog_island_stats s = remove_ok(g, 2, COG_CONNECT_FACE);
    assert_int_equal(s.islands, 1);
    assert_int_equal(at(g, 3, 1, 0), 3);
    cog_labelgrid_free(g);
    g = grid_of(7, 3, 1, b);
    remove_ok(g, 2, COG_CONNECT_FACE);
    assert_int_equal(at(g, 3, 1, 0), 3);
    cog_labelgrid_free(g);
    /* Up 5, down 5, left 3, right 5. */
    g = grid_of(7, 3, 1, c);
    assert_int_equal(at(g, 3, 0, 0), 5);
    assert_int_equal(at(g, 3, 2, 0), 5);
    assert_int_equal(at(g, 2, 1, 0), 3);
    assert_int_equal(at(g, 4, 1, 0), 5);
    s = remove_ok(g, 2, COG_CONNECT_FACE);
    assert_int_equal(s.islands, 1);
    assert_int_equal(at(g, 3, 1, 0), 5);
    cog_labelgrid_free(g);
}

/* A ring of 2 around a voxel of 3, in a field of 1: both are islands at
 * 9; the ring touches 1 and takes it in the first round, the centre then
 * takes the ring's new label. */
static void test_islands_in_islands(void **state)
{
    (void)state;
    int32_t v[81];
    for (int i = 0; i < 81; i++)
        v[i] = 1;
    for (int j = 3; j <= 5; j++)
        for (int i = 3; i <= 5; i++)
            v[i + 9 * j] = 2;
    v[4 + 9 * 4] = 3;
    cog_labelgrid *g = grid_of(9, 9, 1, v);
    cog_island_stats s = remove_ok(g, 9, COG_CONNECT_FACE);
    assert_int_equal(s.components, 3);
    assert_int_equal(s.islands, 2);
    assert_int_equal(s.voxels, 9);
    assert_int_equal(s.labels_after, 1);
    assert_int_equal(at(g, 4, 4, 0), 1);
    cog_labelgrid_free(g);
    /* At 2 only the centre is an island: it takes the ring's 2. */
    g = grid_of(9, 9, 1, v);
    s = remove_ok(g, 2, COG_CONNECT_FACE);
    assert_int_equal(s.islands, 1);
    assert_int_equal(at(g, 4, 4, 0), 2);
    assert_int_equal(g->label_voxels[cog_labelgrid_label_index(g, 2)], 9);
    cog_labelgrid_free(g);
}

/* Two voxels of 2 that share an edge: one component of 2 with 26
 * neighbours (kept at 2), two of 1 with 6 (both removed). */
static void test_connectivity_in_removal(void **state)
{
    (void)state;
    int32_t v[4 * 4 * 4];
    for (int i = 0; i < 64; i++)
        v[i] = 0;
    v[1 + 4 * (1 + 4 * 1)] = 2;
    v[2 + 4 * (2 + 4 * 1)] = 2;
    cog_labelgrid *g = grid_of(4, 4, 4, v);
    cog_island_stats s = remove_ok(g, 2, COG_CONNECT_FULL);
    assert_int_equal(s.islands, 0);
    assert_int_equal(at(g, 1, 1, 1), 2);
    cog_labelgrid_free(g);
    g = grid_of(4, 4, 4, v);
    s = remove_ok(g, 2, COG_CONNECT_FACE);
    assert_int_equal(s.islands, 2);
    assert_int_equal(s.voxels, 2);
    assert_int_equal(g->nlabel, 1);
    assert_int_equal(g->label_value[0], 0);
    cog_labelgrid_free(g);
}

/* Random grids: the counts match the search, after the removal every
 * component has min voxels, the voxels of components that had them are
 * unchanged, and the result is the same from another sample type's
 * storage and on a second run. */
static void check_random_removal(int32_t nx, int32_t ny, int32_t nz, int32_t nlabel, int64_t min, cog_connectivity conn)
{
    size_t n = (size_t)nx * (size_t)ny * (size_t)nz;
    int32_t *v = malloc(n * sizeof *v);
    int32_t *comp = malloc(n * sizeof *comp);
    int64_t *size = malloc(n * sizeof *size);
    assert_true(v && comp && size);
    /* Blocky noise: runs along x with a few labels, so that components of
     * every size occur. */
    for (size_t i = 0; i < n; i++)
        v[i] = i > 0 && rnd() % 3 != 0 ? v[i - 1] : (int32_t)(rnd() % (uint32_t)nlabel) * 3 - 7;
    cog_labelgrid *g = grid_of(nx, ny, nz, v);
    check_components(g, conn, min);
    int64_t nc = brute_components(g, conn == COG_CONNECT_FULL, comp, size);
    int64_t islands = 0, voxels = 0;
    for (int64_t c = 0; c < nc; c++) {
        islands += size[c] < min;
        voxels += size[c] < min ? size[c] : 0;
    }
    cog_island_stats s = remove_ok(g, min, conn);
    assert_int_equal(s.components, nc);
    assert_int_equal(s.islands, islands);
    assert_int_equal(s.voxels, voxels);
    int64_t changed = 0;
    for (size_t i = 0; i < n; i++) {
        int32_t now = cog_labelgrid_get(g, i);
        if (size[comp[i]] >= min)
            assert_int_equal(now, v[i]);
        changed += now != v[i];
    }
    assert_true(changed <= voxels);
    int64_t *after = malloc(n * sizeof *after);
    assert_non_null(after);
    int64_t na = brute_components(g, conn == COG_CONNECT_FULL, comp, after);
    for (int64_t c = 0; c < na; c++)
        assert_true(after[c] >= min);
    free(after);
    /* The same labels read into int16 storage, and a second run. */
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *h = NULL, *h2 = NULL;
    assert_int_equal(cog_labelgrid_create_typed(&ctx, nx, ny, nz, COG_SAMPLE_I16, &h), COG_OK);
    assert_int_equal(cog_labelgrid_create(&ctx, nx, ny, nz, &h2), COG_OK);
    assert_int_equal(cog_labelgrid_set_run(&ctx, h, 0, n, v), COG_OK);
    assert_int_equal(cog_labelgrid_set_run(&ctx, h2, 0, n, v), COG_OK);
    assert_int_equal(cog_labelgrid_analyze(&ctx, h), COG_OK);
    assert_int_equal(cog_labelgrid_analyze(&ctx, h2), COG_OK);
    remove_ok(h, min, conn);
    remove_ok(h2, min, conn);
    for (size_t i = 0; i < n; i++) {
        assert_int_equal(cog_labelgrid_get(h, i), cog_labelgrid_get(g, i));
        assert_int_equal(cog_labelgrid_get(h2, i), cog_labelgrid_get(g, i));
    }
    cog_labelgrid_free(h);
    cog_labelgrid_free(h2);
    cog_labelgrid_free(g);
    free(v);
    free(comp);
    free(size);
}

static void test_random_grids(void **state)
{
    (void)state;
    for (int rep = 0; rep < 6; rep++) {
        check_random_removal(17, 11, 9, 3, 5, COG_CONNECT_FACE);
        check_random_removal(17, 11, 9, 3, 5, COG_CONNECT_FULL);
        check_random_removal(31, 23, 1, 4, 6, COG_CONNECT_FACE);
        check_random_removal(31, 23, 1, 4, 6, COG_CONNECT_FULL);
    }
    /* Two-byte indices (300 labels) and a grid of one row. */
    check_random_removal(40, 30, 6, 300, 3, COG_CONNECT_FACE);
    check_random_removal(64, 1, 1, 3, 4, COG_CONNECT_FACE);
}

/* Every voxel its own label (int32 values, more than 65,536 labels) and
 * no component of 2: the first voxel stays and everything takes it. */
static void test_no_component_large_enough(void **state)
{
    (void)state;
    enum { NX = 300, NY = 240 };
    int32_t *v = malloc(NX * NY * sizeof *v);
    assert_non_null(v);
    for (int i = 0; i < NX * NY; i++)
        v[i] = i * 7 - 1000;
    cog_labelgrid *g = grid_of(NX, NY, 1, v);
    assert_int_equal(g->code_bytes, 4);
    cog_island_stats s = remove_ok(g, 2, COG_CONNECT_FACE);
    assert_int_equal(s.components, NX * NY);
    assert_int_equal(s.islands, NX * NY - 1);
    assert_int_equal(s.labels_after, 1);
    assert_int_equal(g->nlabel, 1);
    assert_int_equal(g->label_value[0], -1000);
    free(v);
    cog_labelgrid_free(g);
}

static void test_bad_arguments(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    int32_t v[4] = {1, 2, 2, 2};
    cog_labelgrid *g = grid_of(2, 2, 1, v);
    assert_int_equal(cog_labelgrid_remove_islands(&ctx, g, 0, COG_CONNECT_FACE, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "at least 1"));
    assert_int_equal(cog_labelgrid_remove_islands(&ctx, g, 2, (cog_connectivity)5, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "connectivity"));
    assert_int_equal(at(g, 0, 0, 0), 1);
    cog_labelgrid *raw = NULL;
    assert_int_equal(cog_labelgrid_create(&ctx, 2, 2, 1, &raw), COG_OK);
    cog_label_components c[1];
    assert_int_equal(cog_labelgrid_components(&ctx, raw, COG_CONNECT_FACE, 1, c), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "analysed"));
    /* NULL stats are allowed. */
    assert_int_equal(cog_labelgrid_remove_islands(&ctx, g, 2, COG_CONNECT_FACE, NULL), COG_OK);
    assert_int_equal(at(g, 0, 0, 0), 2);
    cog_labelgrid_free(raw);
    cog_labelgrid_free(g);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_constructed_counts),
        cmocka_unit_test(test_2d_checkerboard),
        cmocka_unit_test(test_label_disappears),
        cmocka_unit_test(test_tie_rule),
        cmocka_unit_test(test_islands_in_islands),
        cmocka_unit_test(test_connectivity_in_removal),
        cmocka_unit_test(test_random_grids),
        cmocka_unit_test(test_no_component_large_enough),
        cmocka_unit_test(test_bad_arguments),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
