/*
 * bench_load.c: `cogmesh-bench load FILE [--threads N] [--repeat R]`: times
 * cog_read_labels on a label stack (decoding into the label grid, without
 * the label analysis) and, separately, cog_labelgrid_analyze. The best of R
 * runs is reported.
 */
#include "bench_util.h"
#include "cogmesh.h"
#include "cogmesh_io.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int bench_load(int argc, char **argv);

int bench_load(int argc, char **argv)
{
    const char *path = NULL;
    int threads = 0, repeat = 3;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--threads") == 0 && i + 1 < argc)
            threads = atoi(argv[++i]);
        else if (strcmp(argv[i], "--repeat") == 0 && i + 1 < argc)
            repeat = atoi(argv[++i]);
        else
            path = argv[i];
    }
    if (!path || repeat < 1) {
        fprintf(stderr, "usage: cogmesh-bench load FILE [--threads N] [--repeat R]\n");
        return 2;
    }
    double best_read = 1e300, best_an = 1e300;
    size_t voxels = 0;
    int32_t nlabel = 0;
    for (int r = 0; r < repeat; r++) {
        cog_context ctx;
        cog_context_init(&ctx);
        cog_read_options o;
        cog_read_options_init(&o);
        o.threads = threads;
        o.skip_analysis = 1;
        cog_labelgrid *g = NULL;
        double t0 = bench_wall_s();
        if (cog_read_labels(&ctx, path, &o, &g) != COG_OK) {
            fprintf(stderr, "cogmesh-bench: %s\n", ctx.message);
            return 1;
        }
        double t1 = bench_wall_s();
        if (cog_labelgrid_analyze(&ctx, g) != COG_OK) {
            fprintf(stderr, "cogmesh-bench: %s\n", ctx.message);
            cog_labelgrid_free(g);
            return 1;
        }
        double t2 = bench_wall_s();
        voxels = cog_labelgrid_voxels(g);
        nlabel = g->nlabel;
        cog_labelgrid_free(g);
        if (t1 - t0 < best_read)
            best_read = t1 - t0;
        if (t2 - t1 < best_an)
            best_an = t2 - t1;
    }
    printf("voxels=%zu labels=%d read_seconds=%.4f analyze_seconds=%.4f read_voxels_per_s=%.4g\n", voxels,
           (int)nlabel, best_read, best_an, (double)voxels / best_read);
    return 0;
}
