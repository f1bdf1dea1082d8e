/*
 * bench_delaunay.c: the Delaunay kernels of the §7.3 step on point files.
 *   cogmesh-bench delaunay FILE       raw little-endian float64 xyz triples
 *   cogmesh-bench delaunay2 FILE      raw little-endian float64 xy pairs
 *   cogmesh-bench delaunay-gen KIND N FILE
 *       KIND uniform | grid | sphere (3D), uniform2 | grid2 (2D); grid and
 *       grid2 take the nearest cube (square) of N lattice points with
 *       integer coordinates.
 * The last line of delaunay/delaunay2 is "points=N tets=M seconds=S cpu=C"
 * ("triangles=M" in 2D): M finite cells, S the wall-clock and C the
 * process CPU seconds of the triangulation alone (not the reading); on a
 * shared machine C is the steadier of the two. bench/delaunay.sh runs CGAL
 * on the same files beside it.
 */
#include "bench_util.h"
#include "delaunay_private.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int bench_delaunay(int argc, char **argv);
int bench_delaunay2(int argc, char **argv);
int bench_delaunay_gen(int argc, char **argv);

static double cpu_now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Reads the whole file as doubles; the count must be a multiple of dim. */
static double *read_points(const char *path, int dim, size_t *n)
{
    FILE *f = fopen(path, "rb");
    if (!f) {
        fprintf(stderr, "%s: cannot open\n", path);
        return NULL;
    }
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    size_t rec = (size_t)dim * sizeof(double);
    if (size <= 0 || (size_t)size % rec) {
        fprintf(stderr, "%s: %ld bytes, expected a positive multiple of %zu (float64 %s)\n", path,
                size, rec, dim == 3 ? "xyz triples" : "xy pairs");
        fclose(f);
        return NULL;
    }
    *n = (size_t)size / rec;
    double *p = malloc((size_t)size);
    if (!p || fread(p, rec, *n, f) != *n) {
        fprintf(stderr, "%s: cannot read %ld bytes\n", path, size);
        free(p);
        fclose(f);
        return NULL;
    }
    fclose(f);
    return p;
}

int bench_delaunay(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: cogmesh-bench delaunay FILE\n");
        return 2;
    }
    size_t n;
    double *p = read_points(argv[1], 3, &n);
    if (!p)
        return 1;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_dt3 *dt = NULL;
    double t0 = bench_wall_s(), c0 = cpu_now();
    cog_status st = cog_dt3_create(&ctx, &dt);
    if (st == COG_OK)
        st = cog_dt3_insert(&ctx, dt, n, p, NULL, NULL);
    double t1 = bench_wall_s(), c1 = cpu_now();
    if (st != COG_OK) {
        fprintf(stderr, "%s: %s\n", argv[1], ctx.message);
        cog_dt3_destroy(dt);
        free(p);
        return 1;
    }
    printf("duplicates=%d cell_slots=%d\n", (int)dt->nduplicate, (int)dt->nslot);
    printf("points=%zu tets=%d seconds=%.4f cpu=%.4f\n", n, (int)cog_dt3_ntet(dt), t1 - t0,
           c1 - c0);
    cog_dt3_destroy(dt);
    free(p);
    return 0;
}

int bench_delaunay2(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: cogmesh-bench delaunay2 FILE\n");
        return 2;
    }
    size_t n;
    double *p = read_points(argv[1], 2, &n);
    if (!p)
        return 1;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_dt2 *dt = NULL;
    double t0 = bench_wall_s(), c0 = cpu_now();
    cog_status st = cog_dt2_create(&ctx, &dt);
    if (st == COG_OK)
        st = cog_dt2_insert(&ctx, dt, n, p, NULL, NULL);
    double t1 = bench_wall_s(), c1 = cpu_now();
    if (st != COG_OK) {
        fprintf(stderr, "%s: %s\n", argv[1], ctx.message);
        cog_dt2_destroy(dt);
        free(p);
        return 1;
    }
    printf("duplicates=%d cell_slots=%d\n", (int)dt->nduplicate, (int)dt->nslot);
    printf("points=%zu triangles=%d seconds=%.4f cpu=%.4f\n", n, (int)cog_dt2_ntri(dt), t1 - t0,
           c1 - c0);
    cog_dt2_destroy(dt);
    free(p);
    return 0;
}

static uint64_t gen_state = 0x853c49e6748fea9bull;
static double urand(void)
{
    gen_state = gen_state * 6364136223846793005ull + 1442695040888963407ull;
    return (double)(gen_state >> 11) * 0x1p-53;
}

int bench_delaunay_gen(int argc, char **argv)
{
    if (argc != 4) {
        fprintf(stderr, "usage: cogmesh-bench delaunay-gen uniform|grid|sphere|uniform2|grid2 N FILE\n");
        return 2;
    }
    const char *kind = argv[1];
    char *end;
    unsigned long long req = strtoull(argv[2], &end, 10);
    if (*end || req == 0 || req > 2000000000ull) {
        fprintf(stderr, "delaunay-gen: N must be a positive count, got '%s'\n", argv[2]);
        return 2;
    }
    int dim = strchr(kind, '2') ? 2 : 3;
    size_t n = (size_t)req;
    long side = 0;
    if (strcmp(kind, "grid") == 0) {
        side = lround(cbrt((double)req));
        n = (size_t)side * side * side;
    } else if (strcmp(kind, "grid2") == 0) {
        side = lround(sqrt((double)req));
        n = (size_t)side * side;
    } else if (strcmp(kind, "uniform") && strcmp(kind, "sphere") && strcmp(kind, "uniform2")) {
        fprintf(stderr, "delaunay-gen: unknown kind '%s'\n", kind);
        return 2;
    }
    FILE *f = fopen(argv[3], "wb");
    if (!f) {
        fprintf(stderr, "%s: cannot create\n", argv[3]);
        return 1;
    }
    double buf[3 * 4096];
    size_t fill = 0;
    int ok = 1;
    for (size_t i = 0; i < n && ok; i++) {
        double *q = buf + fill;
        if (side > 0) {
            q[0] = (double)(i % (size_t)side);
            q[1] = (double)((i / (size_t)side) % (size_t)side);
            if (dim == 3)
                q[2] = (double)(i / ((size_t)side * (size_t)side));
        } else if (strcmp(kind, "sphere") == 0) {
            double r;
            do {
                for (int k = 0; k < 3; k++)
                    q[k] = 2 * urand() - 1;
                r = sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2]);
            } while (r < 0.1 || r > 1.0);
            for (int k = 0; k < 3; k++)
                q[k] /= r;
        } else {
            for (int k = 0; k < dim; k++)
                q[k] = urand();
        }
        fill += (size_t)dim;
        if (fill + 3 > sizeof buf / sizeof buf[0] || i + 1 == n) {
            ok = fwrite(buf, sizeof(double), fill, f) == fill;
            fill = 0;
        }
    }
    if (fclose(f) != 0 || !ok) {
        fprintf(stderr, "%s: write failed\n", argv[3]);
        return 1;
    }
    printf("kind=%s points=%zu file=%s\n", kind, n, argv[3]);
    return 0;
}
