/*
 * test_sizes.c: sizes behave. With every other option fixed, a coarser
 * request never gives a finer mesh: the node count does not grow when the
 * interface size (boundary_size), the maximal edge length (size) or the
 * approximation distance (distance) grows. Three data-synth shapes at
 * anisotropic spacing (slices thicker than the pixels: the abdomen at a
 * small size, the phantom, the shells), each option swept over five values
 * that cross the spacings (interface sizes between the pixel and the slice
 * spacing are where rounding sizes to the lattice once made z finer when x
 * got coarser); the interface size and the maximal edge length both without
 * a distance (the library's default) and with the command line's default
 * one (COG_DISTANCE_AUTO voxels).
 *
 * The counts are the mesher's own, not the optimiser's: the raw pipeline
 * (optimize = 0) with the octree's aspect bound of the optimised default
 * (COG_OPTIMIZE_MAX_ASPECT, the octree a default run optimises). Asserted:
 * the pipeline's nodes (stats.nodes: the octree's lattice nodes, background
 * included, and the boundary points of the shift and the correction) never
 * grow along a sweep by more than NODE_SLACK of their number, and are
 * fewer at its end than at its start (the option acts at all; for the
 * maximal edge length without a distance only: it no longer refines the
 * deep background, and the shells, all interface, have nothing left that a
 * larger size makes coarser once the distance has coarsened their
 * interfaces). The mesh's vertices (m->nvertex: the nodes of cells
 * of meshed labels) are printed, not asserted step by step: a coarser
 * octree is not always a coarsening of the finer one (a cell may be split
 * along another axis first), and a few more boundary points where its
 * edges are longer can outnumber the interior nodes saved (size 8 to 12 on
 * the abdomen: 7 more vertices, 1.3 % fewer nodes).
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "synth.h"
#include "testlib_geometry.h"

#include <stdbool.h>
#include <stdio.h>
#include <string.h>

enum { NVALUE = 5 };

/* A step may add at most this share of the nodes: where a larger size
 * leaves a cell big enough to hold a whole thin shell piece at none of its
 * corners, the topology guard splits it, and the boundary points of the
 * shift change with the cells (shells 48 x 48 x 22, size 7.8 to 11.7, the
 * command line's distance: 16 nodes more of 8774, 0.18 %, 18 more mesh
 * vertices; while the size still refined the background, its 14 nodes
 * fewer hid all but 2 of them). The jumps this test exists for were 50 %
 * (35k to 53k nodes at a coarser interface). */
#define NODE_SLACK 2.5e-3

typedef enum swept { BOUNDARY, SIZE, DISTANCE } swept;

typedef struct volume {
    const char *shape;
    int n[3];
    double spacing[3];
} volume;

static const volume volumes[] = {
    {"abdomen", {110, 88, 42}, {0.62, 0.62, 1.33}},
    {"phantom", {56, 56, 26}, {0.6, 0.6, 1.3}},
    {"shells", {48, 48, 22}, {0.6, 0.6, 1.3}},
};

/* The swept values in units of the spacing: the smallest for the
 * interface size (0 = the default) and the distance (0 = none), the
 * largest for the maximal edge length. */
static const double factors[3][NVALUE] = {
    {0, 1.2, 1.6, 2.2, 3.0},   /* boundary_size: the default (the spacing), then coarser */
    {3, 4.5, 6, 9, 13},        /* size */
    {0, 0.25, 0.5, 1, 2},      /* distance: none (every interface down to its size), then larger */
};

static const char *names[3] = {"boundary_size", "size", "distance"};

static void mesh_once(const cog_geometry *geo, const cog_labelgrid *grid, swept what, double value,
                      double distance, int64_t *vertices, int64_t *nodes)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = grid->spacing[d];
    o.face_table = grid;
    o.optimize = 0;
    o.quality = 0;
    o.max_aspect = COG_OPTIMIZE_MAX_ASPECT;
    o.distance = distance;
    if (what == BOUNDARY)
        o.boundary_size = value;
    else if (what == SIZE)
        o.size = value;
    else
        o.distance = value;
    cog_mesh *m = NULL;
    cog_status st = cog_mesh_generate(&ctx, geo, &o, &m);
    if (st != COG_OK)
        fail_msg("%s = %g: %s: %s", names[what], value, cog_status_string(st), ctx.message);
    *vertices = m->nvertex;
    *nodes = m->stats.nodes;
    cog_mesh_free(m);
}

/* Meshes volume v at the five values of option `what`, the distance at
 * `distance` voxels (0: none) unless it is what is swept; returns the
 * number of steps at which the nodes grew (each reported) plus 1 if the
 * sweep left them where they were (where it must act at all). */
static int sweep(const volume *v, swept what, double distance)
{
    cog_labelgrid *grid = NULL;
    cog_geometry *geo = NULL;
    tg_synth(v->shape, v->n[0], v->n[1], v->n[2], v->spacing, NULL, NULL, &grid, &geo);
    double lo = v->spacing[0], hi = v->spacing[0];
    for (int d = 1; d < 3; d++) {
        lo = v->spacing[d] < lo ? v->spacing[d] : lo;
        hi = v->spacing[d] > hi ? v->spacing[d] : hi;
    }
    int64_t vert[NVALUE], node[NVALUE];
    double value[NVALUE];
    char line[512];
    int len = what == DISTANCE ? snprintf(line, sizeof line, "%s %s:", v->shape, names[what])
                               : snprintf(line, sizeof line, "%s %s (distance %g):", v->shape, names[what],
                                          distance * lo);
    for (int i = 0; i < NVALUE; i++) {
        double f = factors[what][i];
        value[i] = f * (what == SIZE ? hi : lo);
        mesh_once(geo, grid, what, value[i], distance * lo, &vert[i], &node[i]);
        if (len < (int)sizeof line)
            len += snprintf(line + len, sizeof line - (size_t)len, " %g -> %lld (%lld)", value[i],
                            (long long)vert[i], (long long)node[i]);
    }
    print_message("%s\n", line);
    int bad = 0;
    for (int i = 1; i < NVALUE; i++) {
        if ((double)node[i] > (double)node[i - 1] * (1 + NODE_SLACK) && ++bad)
            print_error("%s: %s %g gives %lld nodes, more than %lld at %g\n", v->shape, names[what], value[i],
                        (long long)node[i], (long long)node[i - 1], value[i - 1]);
    }
    bool must_act = what != SIZE || distance == 0;
    if (must_act && !(node[NVALUE - 1] < node[0]) && ++bad)
        print_error("%s: %s from %g to %g leaves the pipeline at %lld nodes\n", v->shape, names[what], value[0],
                    value[NVALUE - 1], (long long)node[0]);
    cog_geometry_free(geo);
    cog_labelgrid_free(grid);
    return bad;
}

static void test_boundary_size(void **state)
{
    (void)state;
    int bad = 0;
    for (size_t i = 0; i < sizeof volumes / sizeof volumes[0]; i++) {
        bad += sweep(&volumes[i], BOUNDARY, 0);
        bad += sweep(&volumes[i], BOUNDARY, COG_DISTANCE_AUTO);
    }
    assert_int_equal(bad, 0);
}

static void test_size(void **state)
{
    (void)state;
    int bad = 0;
    for (size_t i = 0; i < sizeof volumes / sizeof volumes[0]; i++) {
        bad += sweep(&volumes[i], SIZE, 0);
        bad += sweep(&volumes[i], SIZE, COG_DISTANCE_AUTO);
    }
    assert_int_equal(bad, 0);
}

static void test_distance(void **state)
{
    (void)state;
    int bad = 0;
    for (size_t i = 0; i < sizeof volumes / sizeof volumes[0]; i++)
        bad += sweep(&volumes[i], DISTANCE, 0);
    assert_int_equal(bad, 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_boundary_size),
        cmocka_unit_test(test_size),
        cmocka_unit_test(test_distance),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
