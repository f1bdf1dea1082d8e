/*
 * fuzz_mesher.c: label analysis, the voxel geometry and the mesher on tiny
 * random label grids (fuzz_grid: 1 to 16 voxels per axis, spacing ratios
 * up to 1:1000, up to 20 labels), with the settings the command line would
 * use, the contract chosen by the input (finite elements, --delaunay,
 * --no-optimize) and a few of its options. Asserted: a grid narrower than
 * two voxels in x or y (an empty box) is meshed or refused with a
 * sentence; otherwise a mesh (or a partial one) comes back, every cell positively oriented (exact
 * predicate), conforming with the boundary facets exactly those between
 * labels and on the box, every cell's label meshed, and every label of the
 * image that is meshed present in the mesh with cells (but for a label held
 * by voxels on box edges and corners only: a known gap, see corners_only).
 */
#include "fuzz_common.h"
#include "testlib_mesh.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <string.h>

/* Known gap, not asserted: a label held only by voxels on edges or at
 * corners of the box has a quarter or an eighth of a voxel's region
 * inside the domain, and the mesher may lose it (the box's edge and corner
 * nodes move along the edge or not at all). */
static bool corners_only(const cog_labelgrid *g, int32_t v)
{
    size_t nx = (size_t)g->nx, ny = (size_t)g->ny, nz = (size_t)g->nz;
    for (size_t at = 0, n = nx * ny * nz; at < n; at++) {
        if (cog_labelgrid_get(g, at) != v)
            continue;
        size_t i = at % nx, j = at / nx % ny, k = at / (nx * ny);
        /* 3D: on an edge or a corner of the box; 2D: at a corner. */
        int ends = (i == 0 || i == nx - 1) + (j == 0 || j == ny - 1) + (nz > 1 && (k == 0 || k == nz - 1));
        if (ends < 2)
            return false;
    }
    return true;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_bytes b = {data, size, 0};
    uint8_t mode = fuzz_u8(&b);
    cog_context ctx;
    fuzz_context(&ctx);
    cog_status st;
    cog_labelgrid *g = fuzz_grid(&b, &st, &ctx);
    if (!g)
        fuzz_fail("a grid of distinct labels above INT32_MIN was refused: %s", ctx.message);
    cog_geometry *geo = NULL;
    st = cog_voxel_geometry_create(&ctx, g, &geo);
    if (st != COG_OK)
        fuzz_fail("voxel geometry of a %d x %d x %d grid: %s", (int)g->nx, (int)g->ny, (int)g->nz, ctx.message);
    /* A grid one voxel wide in x or y has an empty box (the command line
     * refuses it before meshing): the mesher may refuse it, with a sentence. */
    bool flat = g->nx < 2 || g->ny < 2;
    cog_mesh_options mo;
    cog_mesh_options_init(&mo);
    int contract = mode % 3;
    mo.optimize = contract == 0;
    mo.delaunay = contract == 1;
    mo.keep_background = (mode >> 2) & 1;
    /* --isotropic refines every axis to the finest spacing: on voxels of
     * 1:1000 that is a request for millions of nodes, not a tiny mesh. */
    double smin = fmin(g->spacing[0], fmin(g->spacing[1], g->spacing[2]));
    double smax = fmax(g->spacing[0], fmax(g->spacing[1], g->spacing[2]));
    mo.isotropic = ((mode >> 3) & 1) && smax <= 4 * smin;
    if ((mode >> 4) & 1)
        mo.max_aspect = 2.0 + (mode >> 5);
    for (int d = 0; d < 3; d++)
        mo.boundary_axis[d] = g->spacing[d];
    if (g->nz > 1 && !mo.delaunay)
        mo.distance = COG_DISTANCE_AUTO * fmin(g->spacing[0], fmin(g->spacing[1], g->spacing[2]));
    mo.face_table = g;
    cog_mesh *m = NULL;
    st = cog_mesh_generate(&ctx, geo, &mo, &m);
    if (st != COG_OK && st != COG_PARTIAL && flat && st != COG_ERR_INTERNAL && ctx.message[0] && !m &&
        !strchr(ctx.message, '\n')) {
        cog_geometry_free(geo);
        cog_labelgrid_free(g);
        return 0;
    }
    /* Nothing but background: refused (the command line says so too). */
    bool meshed_label = mo.keep_background;
    for (int32_t i = 0; i < g->nlabel; i++)
        meshed_label = meshed_label || (g->label_value[i] != 0 && !corners_only(g, g->label_value[i]));
    if (!meshed_label && st == COG_ERR_ARG && strstr(ctx.message, "everything is background")) {
        cog_geometry_free(geo);
        cog_labelgrid_free(g);
        return 0;
    }
    if (st != COG_OK && st != COG_PARTIAL) {
        for (int32_t i = 0; i < g->nlabel; i++) {
            size_t at = 0;
            while (cog_labelgrid_get(g, at) != g->label_value[i])
                at++;
            fprintf(stderr, "fuzz: label %d: %lld voxels, the first at (%zu, %zu, %zu)\n", (int)g->label_value[i],
                    (long long)g->label_voxels[i], at % (size_t)g->nx, at / (size_t)g->nx % (size_t)g->ny,
                    at / ((size_t)g->nx * (size_t)g->ny));
        }
    }
    if (st != COG_OK && st != COG_PARTIAL)
        fuzz_fail("meshing a %d x %d x %d grid (spacing %g %g %g, %d labels, mode %d): %s: %s", (int)g->nx,
                  (int)g->ny, (int)g->nz, g->spacing[0], g->spacing[1], g->spacing[2], (int)g->nlabel, (int)mode,
                  cog_status_string(st), ctx.message);
    if (m->dim != (g->nz > 1 ? 3 : 2))
        fuzz_fail("a %dD mesh of a grid with %d slices", (int)m->dim, (int)g->nz);
    int64_t inverted = mesh_count_inverted(m);
    if (inverted)
        fuzz_fail("%lld of %d cells not positively oriented (mode %d)", (long long)inverted, (int)m->ncell,
                  (int)mode);
    const char *why = mesh_check_conforming(m);
    if (why)
        fuzz_fail("not conforming (mode %d): %s", (int)mode, why);
    for (cog_index c = 0; c < m->ncell; c++)
        if (cog_labelgrid_label_index(g, m->cell_label[c]) == COG_NONE)
            fuzz_fail("cell %d has label %d, which is not in the image", (int)c, (int)m->cell_label[c]);
    for (int32_t i = 0; i < g->nlabel; i++) {
        int32_t v = g->label_value[i];
        if ((v == 0 && !mo.keep_background) || corners_only(g, v))
            continue;
        bool found = false;
        for (int32_t j = 0; j < m->nlabel; j++)
            found = found || (m->label_value[j] == v && m->label_cells[j] > 0);
        if (!found) {
            size_t at = 0;
            while (cog_labelgrid_get(g, at) != v)
                at++;
            fuzz_fail("label %d (%lld voxels, the first at (%zu, %zu, %zu)) of a %d x %d x %d grid (spacing %g %g "
                      "%g, mode %d) is not in the mesh",
                      (int)v, (long long)g->label_voxels[i], at % (size_t)g->nx, at / (size_t)g->nx % (size_t)g->ny,
                      at / ((size_t)g->nx * (size_t)g->ny), (int)g->nx, (int)g->ny, (int)g->nz, g->spacing[0],
                      g->spacing[1], g->spacing[2], (int)mode);
        }
    }
    cog_mesh_free(m);
    cog_geometry_free(geo);
    cog_labelgrid_free(g);
    return 0;
}
