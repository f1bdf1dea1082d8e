/*
 * test_size_field.c: refinement from a size field (cog_mesh_options
 * size_field, src/size_field.c). Measured on the meshes made, raw
 * (optimize = 0: the octree's own cells, no contraction or smoothing):
 *  - halves: one label filling an anisotropic box, a field fine in the
 *    half x < 19 and coarse beyond; every tetrahedron with all its
 *    vertices in the fine half has edges of at most sqrt(3) times the
 *    fine length (the octree's cells there have edges of at most it, and
 *    Delaunay edges of a graded octree of cubes are at most their
 *    diagonals), the coarse half has far fewer vertices, and without the
 *    field the fine half is as coarse as the other;
 *  - minimum: the field together with size and per-label sizes gives the
 *    mesh of the smallest of them (a field coarser than the size changes
 *    nothing; a field finer everywhere equals the same per-label sizes);
 *  - monotone: scaling the field up (1, 2, 4) never gives more nodes, on
 *    two data-synth volumes of anisotropic spacing;
 *  - edges: a field beyond the box changes nothing, one over part of it
 *    refines that part only (no constraint beyond its samples), one of a
 *    sample <= 0 is refused, and the same input gives the same mesh.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "synth.h"
#include "testlib_geometry.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

enum { NX = 40, NY = 24, NZ = 16 };
static const double SPACING[3] = {1.0, 1.0, 2.0};
#define FINE 2.0
#define COARSE 16.0
#define MID 19 /* samples i <= MID are fine */

static int32_t one_label(void *user, int32_t i, int32_t j, int32_t k)
{
    (void)user;
    (void)i;
    (void)j;
    (void)k;
    return 1;
}

/* A field on grid g's voxels (same dimensions, spacing and origin),
 * value f(i, j, k, user). */
typedef double (*field_fn)(const cog_labelgrid *g, int32_t i, int32_t j, int32_t k, void *user);

static cog_scalar_grid make_field(const cog_labelgrid *g, field_fn f, void *user)
{
    cog_scalar_grid s;
    memset(&s, 0, sizeof s);
    s.nx = g->nx;
    s.ny = g->ny;
    s.nz = g->nz;
    memcpy(s.spacing, g->spacing, sizeof s.spacing);
    memcpy(s.origin, g->origin, sizeof s.origin);
    s.value = malloc((size_t)g->nx * (size_t)g->ny * (size_t)g->nz * sizeof *s.value);
    assert_non_null(s.value);
    for (int32_t k = 0; k < g->nz; k++)
        for (int32_t j = 0; j < g->ny; j++)
            for (int32_t i = 0; i < g->nx; i++)
                s.value[((size_t)k * (size_t)g->ny + (size_t)j) * (size_t)g->nx + (size_t)i] = f(g, i, j, k, user);
    return s;
}

static double halves(const cog_labelgrid *g, int32_t i, int32_t j, int32_t k, void *user)
{
    (void)g;
    (void)j;
    (void)k;
    (void)user;
    return i <= MID ? FINE : COARSE;
}

static double constant(const cog_labelgrid *g, int32_t i, int32_t j, int32_t k, void *user)
{
    (void)g;
    (void)i;
    (void)j;
    (void)k;
    return *(const double *)user;
}

/* Fine (a voxel) at the centre of the box, growing linearly
 * with the distance from it, times *user. */
static double distance_map(const cog_labelgrid *g, int32_t i, int32_t j, int32_t k, void *user)
{
    double x[3] = {(double)i, (double)j, (double)k}, n[3] = {(double)g->nx, (double)g->ny, (double)g->nz};
    double r2 = 0, h = fmin(g->spacing[0], fmin(g->spacing[1], g->spacing[2]));
    for (int d = 0; d < 3; d++) {
        double t = (x[d] - 0.5 * (n[d] - 1)) * g->spacing[d];
        r2 += t * t;
    }
    return *(const double *)user * (h + 0.2 * sqrt(r2));
}

typedef struct run {
    double size;
    double distance;
    const cog_scalar_grid *field;
    int32_t nlabel_size;
    const int32_t *label_size_label;
    const double *label_size;
} run;

static cog_mesh *mesh(const cog_geometry *geo, const cog_labelgrid *g, const run *r, cog_status want)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = g->spacing[d];
    o.face_table = g;
    o.optimize = 0;
    o.quality = 0;
    o.size = r->size;
    o.distance = r->distance;
    o.size_field = r->field;
    o.nlabel_size = r->nlabel_size;
    o.label_size_label = r->label_size_label;
    o.label_size = r->label_size;
    cog_mesh *m = NULL;
    cog_status st = cog_mesh_generate(&ctx, geo, &o, &m);
    if (st != want)
        fail_msg("size %g: expected %s, found %s: %s", r->size, cog_status_string(want), cog_status_string(st),
                 ctx.message);
    if (want != COG_OK) {
        assert_null(m);
        print_message("refused as expected: %s\n", ctx.message);
    }
    return m;
}

static double edge(const cog_mesh *m, cog_index a, cog_index b)
{
    double s = 0;
    for (int d = 0; d < 3; d++) {
        double t = m->xyz[3 * (size_t)a + d] - m->xyz[3 * (size_t)b + d];
        s += t * t;
    }
    return sqrt(s);
}

/* Longest edge of the tetrahedra with every vertex at x <= xmax; the
 * vertices at x <= xmax and those at x >= xmin. */
static double measure(const cog_mesh *m, double xmax, double xmin, int64_t *below, int64_t *above)
{
    double longest = 0;
    for (cog_index c = 0; c < m->ncell; c++) {
        const cog_index *v = m->cells + 4 * (size_t)c;
        bool in = true;
        for (int q = 0; q < 4; q++)
            in &= m->xyz[3 * (size_t)v[q]] <= xmax;
        if (!in)
            continue;
        for (int p = 0; p < 4; p++)
            for (int q = p + 1; q < 4; q++)
                longest = fmax(longest, edge(m, v[p], v[q]));
    }
    *below = *above = 0;
    for (cog_index v = 0; v < m->nvertex; v++) {
        *below += m->xyz[3 * (size_t)v] <= xmax;
        *above += m->xyz[3 * (size_t)v] >= xmin;
    }
    return longest;
}

/* The box of one label, NX x NY x NZ voxels of SPACING, its geometry, and
 * the field fine in its half x <= MID. */
static cog_scalar_grid one_label_box(cog_labelgrid **g, cog_geometry **geo)
{
    *g = tg_grid(NX, NY, NZ, one_label, NULL);
    memcpy((*g)->spacing, SPACING, sizeof (*g)->spacing);
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_voxel_geometry_create(&ctx, *g, geo), COG_OK);
    return make_field(*g, halves, NULL);
}

static void test_halves(void **state)
{
    (void)state;
    cog_labelgrid *g = NULL;
    cog_geometry *geo = NULL;
    cog_scalar_grid f = one_label_box(&g, &geo);
    /* The middle of the fine half's last interpolation cell, and the
     * coarse half beyond the coarse cells that grade into the fine ones. */
    double xmax = MID * SPACING[0], xmin = (MID + 1) * SPACING[0] + COARSE / 2;
    run with = {.size = COARSE, .field = &f}, without = {.size = COARSE};
    cog_mesh *m = mesh(geo, g, &with, COG_OK), *m0 = mesh(geo, g, &without, COG_OK);
    int64_t fine_v, coarse_v, fine0, coarse0;
    double longest = measure(m, xmax, xmin, &fine_v, &coarse_v);
    double longest0 = measure(m0, xmax, xmin, &fine0, &coarse0);
    print_message("field: %lld vertices, longest edge in the fine half %g (bound %g); vertices fine half %lld, "
                  "coarse half %lld; without: longest %g, %lld and %lld\n",
                  (long long)m->nvertex, longest, sqrt(3) * FINE, (long long)fine_v, (long long)coarse_v, longest0,
                  (long long)fine0, (long long)coarse0);
    assert_true(longest > 0);
    assert_true(longest <= sqrt(3) * FINE * (1 + 1e-9));
    /* The coarse half (a little smaller than the fine one) holds far fewer. */
    assert_true(coarse_v * 8 < fine_v);
    /* Without the field, both halves are coarse. */
    assert_true(longest0 > 2 * FINE);
    assert_true(fine0 * 8 < fine_v);
    cog_mesh_free(m);
    cog_mesh_free(m0);
    cog_scalar_grid_free(&f);
    cog_geometry_free(geo);
    cog_labelgrid_free(g);
}

static bool same_mesh(const cog_mesh *a, const cog_mesh *b)
{
    return a->nvertex == b->nvertex && a->ncell == b->ncell &&
           memcmp(a->xyz, b->xyz, 3 * sizeof(double) * (size_t)a->nvertex) == 0 &&
           memcmp(a->cells, b->cells, 4 * sizeof(cog_index) * (size_t)a->ncell) == 0;
}

static void test_minimum(void **state)
{
    (void)state;
    const double sp[3] = {0.6, 0.6, 1.3};
    cog_labelgrid *g = NULL;
    cog_geometry *geo = NULL;
    tg_synth("phantom", 56, 56, 26, sp, NULL, NULL, &g, &geo);
    double four = 4.0, eight = 8.0, two = 2.0;
    cog_scalar_grid f4 = make_field(g, constant, &four), f8 = make_field(g, constant, &eight),
                    f2 = make_field(g, constant, &two);
    /* Every label at one size. */
    int32_t lab[64];
    double at4[64], at2[64];
    int32_t nl = g->nlabel < 64 ? g->nlabel : 64;
    for (int32_t i = 0; i < nl; i++) {
        lab[i] = g->label_value[i];
        at4[i] = 4.0;
        at2[i] = 2.0;
    }
    /* A field coarser than the size: the size's mesh. */
    run size4 = {.size = 4}, size4_f8 = {.size = 4, .field = &f8};
    cog_mesh *a = mesh(geo, g, &size4, COG_OK), *b = mesh(geo, g, &size4_f8, COG_OK);
    print_message("size 4: %lld vertices; with a field of 8: %lld\n", (long long)a->nvertex, (long long)b->nvertex);
    assert_true(same_mesh(a, b));
    /* A field finer than the size: the mesh of the per-label sizes of its value. */
    run size8_f4 = {.size = 8, .field = &f4}, size8_l4 = {.size = 8, .nlabel_size = nl, .label_size_label = lab,
                                                          .label_size = at4};
    cog_mesh *c = mesh(geo, g, &size8_f4, COG_OK), *d = mesh(geo, g, &size8_l4, COG_OK);
    print_message("size 8, field 4: %lld vertices; size 8, labels 4: %lld\n", (long long)c->nvertex,
                  (long long)d->nvertex);
    assert_true(same_mesh(c, d));
    assert_true(c->stats.nodes > a->stats.nodes / 2); /* the field acted: not the size-8 mesh */
    run size8 = {.size = 8};
    cog_mesh *e8 = mesh(geo, g, &size8, COG_OK);
    assert_true(c->stats.nodes > e8->stats.nodes);
    /* Per-label sizes finer than the field win; a finer field wins over them. */
    run l2_f4 = {.size = 8, .field = &f4, .nlabel_size = nl, .label_size_label = lab, .label_size = at2};
    run l4_f2 = {.size = 8, .field = &f2, .nlabel_size = nl, .label_size_label = lab, .label_size = at4};
    run l2 = {.size = 8, .nlabel_size = nl, .label_size_label = lab, .label_size = at2};
    cog_mesh *p = mesh(geo, g, &l2_f4, COG_OK), *q = mesh(geo, g, &l4_f2, COG_OK), *r = mesh(geo, g, &l2, COG_OK);
    print_message("labels 2 field 4: %lld; labels 4 field 2: %lld; labels 2: %lld vertices\n",
                  (long long)p->nvertex, (long long)q->nvertex, (long long)r->nvertex);
    assert_true(same_mesh(p, r));
    assert_true(same_mesh(q, r));
    assert_true(r->stats.nodes > c->stats.nodes);
    cog_mesh_free(a);
    cog_mesh_free(b);
    cog_mesh_free(c);
    cog_mesh_free(d);
    cog_mesh_free(e8);
    cog_mesh_free(p);
    cog_mesh_free(q);
    cog_mesh_free(r);
    cog_scalar_grid_free(&f4);
    cog_scalar_grid_free(&f8);
    cog_scalar_grid_free(&f2);
    cog_geometry_free(geo);
    cog_labelgrid_free(g);
}

typedef struct volume {
    const char *shape;
    int n[3];
    double spacing[3];
} volume;

static void test_monotone(void **state)
{
    (void)state;
    static const volume volumes[] = {
        {"abdomen", {110, 88, 42}, {0.62, 0.62, 1.33}},
        {"phantom", {56, 56, 26}, {0.6, 0.6, 1.3}},
    };
    static const double scales[] = {1, 2, 4};
    int bad = 0;
    for (size_t v = 0; v < sizeof volumes / sizeof volumes[0]; v++) {
        const volume *vol = &volumes[v];
        cog_labelgrid *g = NULL;
        cog_geometry *geo = NULL;
        tg_synth(vol->shape, vol->n[0], vol->n[1], vol->n[2], vol->spacing, NULL, NULL, &g, &geo);
        int64_t prev = 0, first = 0;
        for (size_t i = 0; i < sizeof scales / sizeof scales[0]; i++) {
            double s = scales[i];
            cog_scalar_grid f = make_field(g, distance_map, &s);
            run r = {.size = 12 * vol->spacing[2], .distance = COG_DISTANCE_AUTO * vol->spacing[0], .field = &f};
            cog_mesh *m = mesh(geo, g, &r, COG_OK);
            print_message("%s, field x %g: %lld nodes, %lld octree cells, %lld shifted, %lld inserted, %lld corrected, %lld vertices, %lld tetrahedra\n", vol->shape, s, (long long)m->stats.nodes, (long long)m->stats.octree_cells, (long long)m->stats.shifted, (long long)m->stats.inserted, (long long)m->stats.corrected, (long long)m->nvertex, (long long)m->ncell);
            if (i > 0 && m->stats.nodes > prev && ++bad)
                print_error("%s: the field x %g gives %lld nodes, more than %lld at x %g\n", vol->shape, s,
                            (long long)m->stats.nodes, (long long)prev, scales[i - 1]);
            if (i == 0)
                first = m->stats.nodes;
            prev = m->stats.nodes;
            cog_mesh_free(m);
            cog_scalar_grid_free(&f);
        }
        /* The field acts: the finest scale has markedly more nodes than the coarsest. */
        if (!(first > prev + prev / 20) && ++bad)
            print_error("%s: the field x 1 gives %lld nodes, not markedly more than %lld at x 4\n", vol->shape,
                        (long long)first, (long long)prev);
        cog_geometry_free(geo);
        cog_labelgrid_free(g);
    }
    assert_int_equal(bad, 0);
}

static void test_edges(void **state)
{
    (void)state;
    cog_labelgrid *g = NULL;
    cog_geometry *geo = NULL;
    cog_scalar_grid f = one_label_box(&g, &geo);
    run plain = {.size = COARSE}, with = {.size = COARSE, .field = &f};
    cog_mesh *m0 = mesh(geo, g, &plain, COG_OK);
    /* Deterministic. */
    cog_mesh *a = mesh(geo, g, &with, COG_OK), *b = mesh(geo, g, &with, COG_OK);
    assert_true(same_mesh(a, b));
    assert_false(same_mesh(a, m0));
    /* A fine field wholly beyond the box (x past its far face): no constraint. */
    f.origin[0] = g->origin[0] + (double)NX * SPACING[0];
    cog_mesh *c = mesh(geo, g, &with, COG_OK);
    assert_true(same_mesh(c, m0));
    /* Moved to begin at three quarters of the box along x, its fine half
     * covers the last quarter: fine there, and the first quarter, beyond
     * the field, not (clamped to its border, it would be fine too). */
    f.origin[0] = g->origin[0] + 0.75 * (double)(NX - 1) * SPACING[0];
    cog_mesh *d = mesh(geo, g, &with, COG_OK);
    int64_t first, last, first0, last0;
    measure(d, 0.25 * (NX - 1) * SPACING[0], f.origin[0], &first, &last);
    measure(m0, 0.25 * (NX - 1) * SPACING[0], f.origin[0], &first0, &last0);
    print_message("field beyond the box: %lld vertices as %lld without; over the last quarter: %lld vertices "
                  "there, %lld in the first (without: %lld and %lld)\n",
                  (long long)c->nvertex, (long long)m0->nvertex, (long long)last, (long long)first,
                  (long long)last0, (long long)first0);
    assert_true(last > 8 * last0);
    assert_true(first * 4 < last);
    /* A sample that is no length is refused. */
    f.origin[0] = g->origin[0];
    f.value[5] = 0;
    assert_null(mesh(geo, g, &with, COG_ERR_ARG));
    f.value[5] = -1;
    assert_null(mesh(geo, g, &with, COG_ERR_ARG));
    cog_mesh_free(m0);
    cog_mesh_free(a);
    cog_mesh_free(b);
    cog_mesh_free(c);
    cog_mesh_free(d);
    cog_scalar_grid_free(&f);
    cog_geometry_free(geo);
    cog_labelgrid_free(g);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_halves),
        cmocka_unit_test(test_minimum),
        cmocka_unit_test(test_monotone),
        cmocka_unit_test(test_edges),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
