/*
 * bench_voxels.c: `cogmesh-bench voxels FILE`: what a label image costs
 * before any meshing: read it (cog_read_labels: the labels in the
 * narrowest type that holds their indices), build its voxel geometry, and
 * print the bytes both hold and the process's peak resident memory, per
 * voxel. bench/memory.sh takes the voxel part of a mesh run's peak from it.
 * The last line is
 *   voxels=N code_bytes=W grid_bytes=G geometry_bytes=S held_per_voxel=H peak_bytes=P peak_per_voxel=Q
 */
#include "bench_util.h"
#include "cogmesh.h"
#include "cogmesh_io.h"

#include <stdio.h>

int bench_voxels(int argc, char **argv);

int bench_voxels(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: cogmesh-bench voxels FILE\n");
        return 2;
    }
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = NULL;
    cog_geometry *geo = NULL;
    if (cog_read_labels(&ctx, argv[1], NULL, &g) != COG_OK || cog_voxel_geometry_create(&ctx, g, &geo) != COG_OK) {
        fprintf(stderr, "cogmesh-bench voxels: %s\n", ctx.message);
        cog_labelgrid_free(g);
        return 1;
    }
    double n = (double)cog_labelgrid_voxels(g), peak = bench_peak_bytes();
    size_t grid = cog_labelgrid_bytes(g), summ = cog_voxel_geometry_bytes(geo);
    printf("%d x %d x %d voxels, %d labels in %d-byte codes\n", (int)g->nx, (int)g->ny, (int)g->nz, (int)g->nlabel,
           (int)g->code_bytes);
    printf("voxels=%.0f code_bytes=%d grid_bytes=%zu geometry_bytes=%zu held_per_voxel=%.4f peak_bytes=%.0f "
           "peak_per_voxel=%.4f\n",
           n, (int)g->code_bytes, grid, summ, (double)(grid + summ) / n, peak, peak / n);
    cog_geometry_free(geo);
    cog_labelgrid_free(g);
    return 0;
}
