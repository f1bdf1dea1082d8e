/*
 * test_sample.c: geometry-based functions (COG §2.5, sample.c): trilinear
 * interpolation of a scalar grid (exact on linear fields, clamped at the
 * border), per-region cell data on meshes of small label grids (3D and 2D:
 * a cell takes values of its own label only, also in the fallbacks), and
 * moving a scalar grid between anatomical frames (world_frame.c).
 */
#include "cogmesh_io.h"
#include "testlib_geometry.h"

#include <math.h>
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdlib.h>
#include <string.h>

#include <cmocka.h>

static double lin(const double x[3])
{
    return 10 + 2 * x[0] - 3 * x[1] + 0.5 * x[2];
}

/* A scalar grid of fn at its sample positions. */
static void fill(cog_scalar_grid *s, int32_t nx, int32_t ny, int32_t nz, const double sp[3], const double org[3],
                 double (*fn)(const double x[3]))
{
    s->nx = nx;
    s->ny = ny;
    s->nz = nz;
    memcpy(s->spacing, sp, sizeof s->spacing);
    memcpy(s->origin, org, sizeof s->origin);
    s->value = malloc(sizeof(double) * (size_t)nx * (size_t)ny * (size_t)nz);
    assert_non_null(s->value);
    for (int32_t k = 0; k < nz; k++)
        for (int32_t j = 0; j < ny; j++)
            for (int32_t i = 0; i < nx; i++) {
                double x[3] = {org[0] + i * sp[0], org[1] + j * sp[1], org[2] + k * sp[2]};
                s->value[((size_t)k * ny + j) * nx + i] = fn(x);
            }
}

static void linear_exact_and_clamped(void **state)
{
    (void)state;
    cog_scalar_grid s = {0};
    fill(&s, 7, 5, 6, (double[3]){0.5, 1.25, 2}, (double[3]){-1, 2, 3}, lin);
    tg_rng r = {42};
    for (int t = 0; t < 2000; t++) {
        double x[3] = {tg_range(&r, -1, 2), tg_range(&r, 2, 7), tg_range(&r, 3, 13)};
        assert_true(fabs(cog_scalar_grid_at(&s, x) - lin(x)) < 1e-12);
    }
    /* Outside: the value at the nearest point of the box. */
    double out[3] = {-5, 100, 12}, in[3] = {-1, 7, 12};
    assert_true(fabs(cog_scalar_grid_at(&s, out) - lin(in)) < 1e-12);
    /* At a sample position: the sample itself. */
    double at[3] = {0.5, 4.5, 7};
    assert_true(cog_scalar_grid_at(&s, at) == s.value[(2 * 5 + 2) * 7 + 3]);
    cog_scalar_grid_free(&s);
    assert_null(s.value);
}

/* A ball of label 2 in a box of label 1, and a thin slab of label 3. */
static int32_t ball_slab(void *user, int32_t i, int32_t j, int32_t k)
{
    (void)user;
    double dx = i - 7.3, dy = j - 6.8, dz = k - 7.1;
    if (k == 1)
        return 3;
    return dx * dx + dy * dy + dz * dz < 16 ? 2 : 1;
}

static int32_t profile(void *user, int32_t i, int32_t j, int32_t k)
{
    (void)user;
    (void)k;
    return j > 5 + 0.4 * i ? 4 : j == 3 ? 7 : 1;
}

/* Meshes g (every label meshed) and checks the per-region rule on a
 * sample that is 100 * label plus a small linear term: each cell's value
 * must come from its own label's voxels only. */
static void check_per_region(cog_labelgrid *g, int dim)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_geometry *geo = NULL;
    assert_int_equal(cog_voxel_geometry_create(&ctx, g, &geo), COG_OK);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    o.nbackground = 0;
    o.keep_background = 1;
    o.face_table = g;
    cog_mesh *m = NULL;
    assert_int_equal(cog_mesh_generate(&ctx, geo, &o, &m), COG_OK);
    assert_int_equal(m->dim, dim);
    size_t n = cog_labelgrid_voxels(g);
    cog_scalar_grid s = {.nx = g->nx, .ny = g->ny, .nz = g->nz};
    memcpy(s.spacing, g->spacing, sizeof s.spacing);
    memcpy(s.origin, g->origin, sizeof s.origin);
    s.value = malloc(n * sizeof *s.value);
    assert_non_null(s.value);
    /* Value 100 * label + a fraction (< 1) of the voxel index, so that a
     * value of another label is always off by at least 99. */
    for (size_t i = 0; i < n; i++)
        s.value[i] = 100.0 * cog_labelgrid_get(g, i) + (double)i / (double)n;
    double *point = malloc(sizeof(double) * (size_t)m->nvertex), *cell = malloc(sizeof(double) * (size_t)m->ncell);
    assert_non_null(point);
    assert_non_null(cell);
    cog_sample_stats st;
    assert_int_equal(cog_mesh_sample(&ctx, m, g, &s, point, cell, &st), COG_OK);
    assert_int_equal(st.cells_mean + st.cells_corner + st.cells_near + st.cells_free, m->ncell);
    assert_true(st.cells_mean > 0);
    assert_true(st.cells_corner > 0); /* the fallback is exercised */
    assert_int_equal(st.cells_free, 0);
    assert_int_equal(st.vertices_outside, 0);
    for (cog_index c = 0; c < m->ncell; c++) {
        double own = 100.0 * m->cell_label[c];
        assert_true(cell[c] >= own && cell[c] < own + 1);
    }
    /* Point data interpolates across labels: between the smallest and the
     * largest value of the grid. */
    for (cog_index v = 0; v < m->nvertex; v++)
        assert_true(point[v] >= 100 && point[v] < 701);
    /* Without point or cell buffers nothing is written and it still succeeds. */
    assert_int_equal(cog_mesh_sample(&ctx, m, g, &s, NULL, NULL, NULL), COG_OK);
    free(point);
    free(cell);
    cog_scalar_grid_free(&s);
    cog_mesh_free(m);
    cog_geometry_free(geo);
}

static void per_region_3d(void **state)
{
    (void)state;
    cog_labelgrid *g = tg_grid(15, 14, 15, ball_slab, NULL);
    assert_non_null(g);
    check_per_region(g, 3);
    cog_labelgrid_free(g);
}

static void per_region_2d(void **state)
{
    (void)state;
    cog_labelgrid *g = tg_grid(30, 24, 1, profile, NULL);
    assert_non_null(g);
    check_per_region(g, 2);
    cog_labelgrid_free(g);
}

static void refuses_empty(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh m = {.dim = 3};
    cog_labelgrid *g = tg_grid(3, 3, 3, ball_slab, NULL);
    cog_scalar_grid s = {.nx = 3, .ny = 3, .nz = 3};
    assert_int_equal(cog_mesh_sample(&ctx, &m, g, &s, NULL, NULL, NULL), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "expected a scalar image"));
    cog_labelgrid_free(g);
}

/* After the move, the value at the image of a point is the value at the point. */
static void frame_conversion(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_scalar_grid a = {0}, b = {0};
    const double sp[3] = {0.5, 0.75, 1}, org[3] = {-3, 2, 5};
    fill(&a, 6, 5, 4, sp, org, lin);
    fill(&b, 6, 5, 4, sp, org, lin);
    assert_int_equal(cog_scalar_grid_convert_frame(&ctx, &b, "LPS", "RAS"), COG_OK);
    assert_true(b.origin[0] == -(-3 + 5 * 0.5) && b.origin[1] == -(2 + 4 * 0.75) && b.origin[2] == 5);
    tg_rng r = {7};
    for (int t = 0; t < 500; t++) {
        double x[3] = {tg_range(&r, -3, -0.5), tg_range(&r, 2, 5), tg_range(&r, 5, 8)};
        double y[3] = {-x[0], -x[1], x[2]};
        assert_true(fabs(cog_scalar_grid_at(&a, x) - cog_scalar_grid_at(&b, y)) < 1e-12);
    }
    assert_int_equal(cog_scalar_grid_convert_frame(&ctx, &b, "RAS", "scanner-xyz"), COG_ERR_ARG);
    cog_scalar_grid_free(&a);
    cog_scalar_grid_free(&b);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(linear_exact_and_clamped),
        cmocka_unit_test(per_region_3d),
        cmocka_unit_test(per_region_2d),
        cmocka_unit_test(refuses_empty),
        cmocka_unit_test(frame_conversion),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
