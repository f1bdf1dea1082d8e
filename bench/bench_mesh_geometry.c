/*
 * bench_mesh_geometry.c: `cogmesh-bench mesh-geometry MESH [--points N]
 * [--repeat R]`: speed of the mesh geometry (COG §2.6) on an input mesh
 * (.vtu, .vtk, .msh): the time to build it (facets, bins), region at N
 * random points of its box (no hint), region at N points of a random walk
 * of steps of about an interface edge, each call hinted by the one before
 * (the mesher's order), and the exact face on N random segments of two
 * interface edges (process CPU time; each figure the best of R passes).
 * The last line is
 *   build_s=B region_per_s=R region_walk_per_s=W face_per_s=F
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */

#include "bench_util.h"
#include "cogmesh.h"
#include "cogmesh_io.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int bench_mesh_geometry(int argc, char **argv);

int bench_mesh_geometry(int argc, char **argv)
{
    const char *path = NULL;
    long n = 1000000, repeat = 3;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--points") == 0 && i + 1 < argc)
            n = strtol(argv[++i], NULL, 10);
        else if (strcmp(argv[i], "--repeat") == 0 && i + 1 < argc)
            repeat = strtol(argv[++i], NULL, 10);
        else
            path = argv[i];
    }
    if (!path || n < 1 || repeat < 1) {
        fprintf(stderr, "usage: cogmesh-bench mesh-geometry MESH [--points N] [--repeat R]\n");
        return 2;
    }
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_input mi;
    if (cog_read_mesh(&ctx, path, NULL, &mi) != COG_OK) {
        fprintf(stderr, "cogmesh-bench: %s\n", ctx.message);
        return 1;
    }
    double t0 = bench_cpu_s();
    cog_geometry *g = NULL;
    if (cog_mesh_geometry_create(&ctx, mi.dim, mi.npoint, mi.xyz, mi.ncell, mi.cells, mi.label, 0, &g) != COG_OK) {
        fprintf(stderr, "cogmesh-bench: %s\n", ctx.message);
        cog_mesh_input_free(&mi);
        return 1;
    }
    double build = bench_cpu_s() - t0;
    const cog_mesh_geometry_info *info = cog_mesh_geometry_get_info(g);
    double h = info->interface_edge > 0 ? info->interface_edge : 1;
    int dim = mi.dim;
    double *pts = malloc(sizeof *pts * 3 * (size_t)n), *walk = malloc(sizeof *walk * 3 * (size_t)n);
    double *seg = malloc(sizeof *seg * 6 * (size_t)n);
    if (!pts || !walk || !seg) {
        fprintf(stderr, "cogmesh-bench: out of memory for %ld points\n", n);
        return 1;
    }
    uint64_t s = 1;
    double x[3] = {0, 0, 0};
    for (int d = 0; d < dim; d++)
        x[d] = 0.5 * (g->lo[d] + g->hi[d]);
    for (long i = 0; i < n; i++)
        for (int d = 0; d < 3; d++) {
            double lo = g->lo[d], hi = g->hi[d];
            pts[3 * i + d] = d < dim ? lo + bench_uniform(&s) * (hi - lo) : 0;
            if (d < dim) {
                x[d] += (2 * bench_uniform(&s) - 1) * h;
                x[d] = x[d] < lo ? lo : x[d] > hi ? hi : x[d];
            }
            walk[3 * i + d] = x[d];
            seg[6 * i + d] = pts[3 * i + d];
            seg[6 * i + 3 + d] = d < dim ? pts[3 * i + d] + (2 * bench_uniform(&s) - 1) * 2 * h : 0;
        }
    double best[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL};
    int64_t sum = 0, hits = 0;
    for (long r = 0; r < repeat; r++) {
        double t = bench_cpu_s();
        for (long i = 0; i < n; i++) {
            cog_node a;
            cog_node_init(&a, pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
            sum += cog_geometry_region(g, &a, NULL);
        }
        best[0] = fmin(best[0], bench_cpu_s() - t);
        t = bench_cpu_s();
        cog_node prev;
        cog_node_init(&prev, walk[0], walk[1], walk[2]);
        for (long i = 0; i < n; i++) {
            cog_node a;
            cog_node_init(&a, walk[3 * i], walk[3 * i + 1], walk[3 * i + 2]);
            sum += cog_geometry_region(g, &a, &prev);
            prev = a;
        }
        best[1] = fmin(best[1], bench_cpu_s() - t);
        t = bench_cpu_s();
        for (long i = 0; i < n; i++) {
            cog_node a, b, c;
            cog_node_init(&a, seg[6 * i], seg[6 * i + 1], seg[6 * i + 2]);
            cog_node_init(&b, seg[6 * i + 3], seg[6 * i + 4], seg[6 * i + 5]);
            cog_node_init(&c, 0, 0, 0);
            hits += cog_geometry_face(g, &c, &a, &b);
        }
        best[2] = fmin(best[2], bench_cpu_s() - t);
    }
    printf("%s: %lld cells, %lld interface facets, bins %d x %d x %d\n", path, (long long)info->cells,
           (long long)info->interface_facets, (int)info->bins[0], (int)info->bins[1], (int)info->bins[2]);
    printf("build %.3f s; %ld random points, walk and segments (%lld crossings), checksum %lld\n", build, n,
           (long long)(hits / repeat), (long long)sum);
    printf("build_s=%.4f region_per_s=%.0f region_walk_per_s=%.0f face_per_s=%.0f\n", build, (double)n / best[0],
           (double)n / best[1], (double)n / best[2]);
    free(pts);
    free(walk);
    free(seg);
    cog_geometry_free(g);
    cog_mesh_input_free(&mi);
    return 0;
}
