/*
 * test_estimate.c: the mesher's estimate of its nodes and memory
 * (cog_mesh_estimate) and the memory budget it is checked against before
 * any refinement. The estimate lies within a factor of four of the nodes
 * the pipeline then makes on data-synth shapes (3D at anisotropic spacing,
 * 2D), is the same on every call, and grows when the sizes shrink; a
 * budget below it refuses the request with one sentence and no mesh, a
 * budget above it meshes and records the estimate in the statistics.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "synth.h"
#include "testlib_geometry.h"

#include <math.h>
#include <stdio.h>
#include <string.h>

static void options_for(const cog_labelgrid *grid, cog_mesh_options *o)
{
    cog_mesh_options_init(o);
    for (int d = 0; d < 3; d++)
        o->boundary_axis[d] = grid->spacing[d];
    o->quality = 0;
}

static void check_shape(const char *name, int nx, int ny, int nz, const double spacing[3])
{
    cog_labelgrid *grid = NULL;
    cog_geometry *geo = NULL;
    tg_synth(name, nx, ny, nz, spacing, NULL, NULL, &grid, &geo);
    cog_mesh_options o;
    options_for(grid, &o);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_cost c, again;
    assert_int_equal(cog_mesh_estimate(&ctx, geo, &o, &c), COG_OK);
    assert_int_equal(cog_mesh_estimate(&ctx, geo, &o, &again), COG_OK);
    assert_memory_equal(&c, &again, sizeof c);
    assert_true(c.nodes > 0 && c.cells > c.nodes && c.bytes > 100 * c.nodes && c.interface > 0);
    cog_mesh *m = NULL;
    cog_status st = cog_mesh_generate(&ctx, geo, &o, &m);
    if (st != COG_OK && st != COG_PARTIAL)
        fail_msg("%s: %s", name, ctx.message);
    /* Nothing estimated without a budget. */
    assert_true(m->stats.estimated_nodes == 0 && m->stats.estimated_bytes == 0);
    double ratio = (double)m->stats.nodes / c.nodes;
    printf("%s %dx%dx%d: estimated %.0f nodes, %.0f bytes; made %lld nodes (%.2f x), %d cells\n", name, nx, ny, nz,
           c.nodes, c.bytes, (long long)m->stats.nodes, ratio, (int)m->ncell);
    if (ratio < 0.25 || ratio > 4)
        fail_msg("%s: %lld nodes against an estimate of %.0f", name, (long long)m->stats.nodes, c.nodes);
    cog_mesh_free(m);

    /* Finer sizes, a larger estimate. */
    cog_mesh_options fine = o;
    fine.boundary_size = 0;
    double smax = nz > 1 ? fmax(spacing[0], fmax(spacing[1], spacing[2])) : fmax(spacing[0], spacing[1]);
    fine.size = 0.5 * 8 * smax;
    cog_mesh_cost cf;
    assert_int_equal(cog_mesh_estimate(&ctx, geo, &fine, &cf), COG_OK);
    assert_true(cf.nodes > c.nodes);

    /* A budget below the estimate: refused before any work, no mesh. */
    ctx.memory_budget = (size_t)(0.5 * c.bytes);
    m = (cog_mesh *)&ctx;
    assert_int_equal(cog_mesh_generate(&ctx, geo, &o, &m), COG_ERR_LIMIT);
    assert_null(m);
    assert_non_null(strstr(ctx.message, "mesher: these sizes would make about "));
    assert_non_null(strstr(ctx.message, ", more than the memory budget of "));
    assert_null(strchr(ctx.message, '\n'));
    /* Above it: meshed, with the estimate in the statistics. */
    ctx.memory_budget = (size_t)(2 * c.bytes);
    st = cog_mesh_generate(&ctx, geo, &o, &m);
    assert_true(st == COG_OK || st == COG_PARTIAL);
    assert_true(m->stats.estimated_nodes == c.nodes && m->stats.estimated_bytes == c.bytes);
    cog_mesh_free(m);
    cog_geometry_free(geo);
    cog_labelgrid_free(grid);
}

static void test_estimate_3d(void **state)
{
    (void)state;
    const double abdomen[3] = {2.48, 2.48, 5.32}, thick[3] = {1, 1, 3};
    check_shape("abdomen", 110, 88, 42, abdomen);
    check_shape("phantom", 48, 48, 40, thick);
    check_shape("shells", 40, 40, 16, thick);
}

static void test_estimate_2d(void **state)
{
    (void)state;
    const double sp[3] = {1, 1, 1};
    check_shape("profile", 160, 80, 1, sp);
}

/* Not a 2D or 3D geometry: an argument error with a sentence. */
static void test_estimate_bad(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_cost c;
    assert_int_equal(cog_mesh_estimate(&ctx, NULL, NULL, &c), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "2D or 3D geometry"));
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_estimate_3d),
        cmocka_unit_test(test_estimate_2d),
        cmocka_unit_test(test_estimate_bad),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
