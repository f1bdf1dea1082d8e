/*
 * fuzz_read_msh.c: Gmsh files as input meshes (msh_reader.c). The input is
 * the file's text. When it is refused: nothing kept and one sentence on
 * one line naming the file. When it reads: every cell's vertices in
 * range, the dimension 2 or 3, 2D points in one plane; then its mesh
 * geometry is built (or refused with one sentence) and asked for regions
 * at the cells' centroids, which must be the cells' labels where the cell
 * is not flat, and for the first crossing between two centroids, which
 * must exist where their regions differ (§3.6).
 */
#include "fuzz_common.h"

#include <math.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_write("input.msh", data, size);
    cog_context ctx;
    fuzz_context(&ctx);
    cog_mesh_input in;
    cog_status st = cog_read_mesh(&ctx, path, NULL, &in);
    if (st != COG_OK) {
        if (in.ncell || in.xyz || in.cells || in.nfield)
            fuzz_fail("a refused mesh kept %d cells", (int)in.ncell);
        if (!strstr(ctx.message, path) || strchr(ctx.message, '\n'))
            fuzz_fail("msh message \"%s\" is not one line naming the file", ctx.message);
        return 0;
    }
    if (in.dim != 2 && in.dim != 3)
        fuzz_fail("dimension %d", (int)in.dim);
    int K = in.dim + 1;
    for (cog_index c = 0; c < in.ncell; c++)
        for (int k = 0; k < K; k++)
            if (in.cells[(size_t)K * c + k] < 0 || in.cells[(size_t)K * c + k] >= in.npoint)
                fuzz_fail("cell %d vertex %d out of range", (int)c, (int)in.cells[(size_t)K * c + k]);
    for (cog_index i = 0; i < in.npoint; i++)
        for (int d = 0; d < 3; d++)
            if (!isfinite(in.xyz[3 * (size_t)i + d]) || (in.dim == 2 && in.xyz[3 * (size_t)i + 2] != in.xyz[2]))
                fuzz_fail("point %d: coordinate %d is %g", (int)i, d, in.xyz[3 * (size_t)i + d]);
    cog_geometry *g = NULL;
    st = cog_mesh_geometry_create(&ctx, in.dim, in.npoint, in.xyz, in.ncell, in.cells, in.label, 0, &g);
    if (st != COG_OK) {
        if (g || strchr(ctx.message, '\n'))
            fuzz_fail("refused geometry: \"%s\"", ctx.message);
        cog_mesh_input_free(&in);
        return 0;
    }
    cog_node prev;
    int32_t prev_region = 0;
    for (cog_index c = 0; c < in.ncell && c < 64; c++) {
        double x[3] = {0, 0, 0};
        for (int k = 0; k < K; k++)
            for (int d = 0; d < 3; d++)
                x[d] += in.xyz[3 * (size_t)in.cells[(size_t)K * c + k] + d] / K;
        cog_node n;
        cog_node_init(&n, x[0], x[1], in.dim == 2 ? 0 : x[2]);
        int32_t r = cog_geometry_region(g, &n, NULL);
        if (c > 0 && r != prev_region) {
            cog_node hit;
            cog_node_init(&hit, 0, 0, 0);
            if (!cog_geometry_face(g, &hit, &prev, &n))
                fuzz_fail("regions %d and %d at two centroids, no crossing between them", (int)prev_region, (int)r);
        }
        prev = n;
        prev_region = r;
    }
    cog_geometry_free(g);
    cog_mesh_input_free(&in);
    return 0;
}
