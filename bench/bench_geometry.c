/*
 * bench_geometry.c: `cogmesh-bench geometry`: speed of the label-grid
 * geometry calls the mesher's inner loop makes (Schmelzer §3.2-3.3): region
 * at random points, the exact face against the default bisection face (30
 * steps) on the same random segments of a few voxels that cross at least
 * one boundary, and labels_in_box on random boxes (process CPU time, so
 * that other load on the machine matters less; each figure the best of
 * --repeat passes, exact and bisection passes alternating, so that neither
 * inherits caches the other warmed). The volume is a
 * synthetic multi-label phantom (data-synth). Segments are timed in random
 * order and stored in spatial (Morton) order, the order of the mesher's
 * calls. The last line is
 *   region_per_s=R face_exact_per_s=E face_bisect_per_s=B
 *   face_exact_random_per_s=ER face_bisect_random_per_s=BR
 * with E and B in spatial order.
 */
#define _POSIX_C_SOURCE 199309L /* clock_gettime */

#include "bench_util.h"
#include "cogmesh.h"
#include "synth.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int bench_geometry(int argc, char **argv);

/* Interleaved bits of the voxel cell of a segment's start: segments sorted
 * by it come in the spatial order in which the mesher walks its octree. */
static uint64_t morton(const double x[3], const double lo[3], const double sp[3])
{
    uint64_t key = 0;
    uint32_t c[3];
    for (int d = 0; d < 3; d++)
        c[d] = (uint32_t)((x[d] - lo[d]) / sp[d]);
    for (int b = 20; b >= 0; b--)
        for (int d = 2; d >= 0; d--)
            key = (key << 1) | ((c[d] >> b) & 1u);
    return key;
}

typedef struct keyed {
    uint64_t key;
    long i;
} keyed;

static int cmp_keyed(const void *a, const void *b)
{
    const keyed *x = a, *y = b;
    return x->key < y->key ? -1 : (x->key > y->key ? 1 : (x->i > y->i) - (x->i < y->i));
}

/* Seconds for one pass of the exact and one of the bisection face over the
 * segments in the order given by idx (NULL: as stored); the exact hits go
 * into hit. */
static void time_faces_once(cog_geometry *g, const double *seg, long nseg, const long *idx,
                            double *hit, double *t_exact, double *t_bisect, long *found_exact,
                            long *found_bisect)
{
    int32_t steps = g->accuracy.face_steps;
    *found_exact = *found_bisect = 0;
    double t0 = bench_cpu_s();
    for (long k = 0; k < nseg; k++) {
        long i = idx ? idx[k] : k;
        cog_node n1, n2, ni;
        cog_node_init(&n1, seg[6 * i], seg[6 * i + 1], seg[6 * i + 2]);
        cog_node_init(&n2, seg[6 * i + 3], seg[6 * i + 4], seg[6 * i + 5]);
        cog_node_init(&ni, 0, 0, 0);
        *found_exact += cog_geometry_face(g, &ni, &n1, &n2);
        if (hit)
            memcpy(hit + 3 * i, ni.x, sizeof ni.x);
    }
    double t1 = bench_cpu_s();
    g->accuracy.face_steps = 30;
    for (long k = 0; k < nseg; k++) {
        long i = idx ? idx[k] : k;
        cog_node n1, n2, ni;
        cog_node_init(&n1, seg[6 * i], seg[6 * i + 1], seg[6 * i + 2]);
        cog_node_init(&n2, seg[6 * i + 3], seg[6 * i + 4], seg[6 * i + 5]);
        cog_node_init(&ni, 0, 0, 0);
        *found_bisect += cog_default_face(g, &ni, &n1, &n2);
    }
    double t2 = bench_cpu_s();
    g->accuracy.face_steps = steps;
    *t_exact = t1 - t0;
    *t_bisect = t2 - t1;
}

/* The best of `repeat` alternating passes of each: the first pass of the
 * exact face would otherwise pay the cold caches that the bisection after
 * it finds warm, and a shared machine's noise only ever adds time. */
static void time_faces(cog_geometry *g, const double *seg, long nseg, const long *idx, double *hit,
                       int repeat, double *t_exact, double *t_bisect, long *found_exact,
                       long *found_bisect)
{
    for (int r = 0; r < repeat; r++) {
        double te, tb;
        time_faces_once(g, seg, nseg, idx, r == 0 ? hit : NULL, &te, &tb, found_exact, found_bisect);
        *t_exact = r == 0 || te < *t_exact ? te : *t_exact;
        *t_bisect = r == 0 || tb < *t_bisect ? tb : *t_bisect;
    }
}

static void usage(void)
{
    fprintf(stderr, "usage: cogmesh-bench geometry [--n N] [--shape NAME] [--points P]\n"
                    "       [--segments S] [--seed X] [--repeat R]\n"
                    "  defaults: --n 256 --shape phantom --points 4000000 --segments 200000\n"
                    "            --repeat 3 (timings are the best of R passes)\n");
}

int bench_geometry(int argc, char **argv)
{
    int32_t n = 256;
    long npoints = 4000000, nseg = 200000;
    uint64_t seed = 1;
    int repeat = 3;
    char shape[32] = "phantom";
    for (int i = 1; i < argc; i++) {
        if (i + 1 < argc && !strcmp(argv[i], "--n"))
            n = (int32_t)atoi(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--shape"))
            snprintf(shape, sizeof shape, "%s", argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--points"))
            npoints = atol(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--segments"))
            nseg = atol(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--seed"))
            seed = (uint64_t)atoll(argv[++i]);
        else if (i + 1 < argc && !strcmp(argv[i], "--repeat"))
            repeat = atoi(argv[++i]);
        else {
            usage();
            return 2;
        }
    }
    if (n < 8 || npoints < 1 || nseg < 1 || repeat < 1) {
        usage();
        return 2;
    }
    cog_context ctx;
    cog_context_init(&ctx);
    cog_synth_params p;
    cog_synth_params_init(&p);
    snprintf(p.shape, sizeof p.shape, "%s", shape);
    p.n[0] = p.n[1] = p.n[2] = n;
    p.type = COG_SAMPLE_U16;
    cog_labelgrid *grid = NULL;
    double t0 = bench_cpu_s();
    cog_status st = cog_synth_generate(&ctx, &p, &grid, NULL);
    if (st) {
        fprintf(stderr, "cogmesh-bench geometry: %s\n", ctx.message);
        return 1;
    }
    double t1 = bench_cpu_s();
    cog_geometry *g = NULL;
    st = cog_voxel_geometry_create(&ctx, grid, &g);
    if (st) {
        fprintf(stderr, "cogmesh-bench geometry: %s\n", ctx.message);
        cog_labelgrid_free(grid);
        return 1;
    }
    double t2 = bench_cpu_s();
    printf("volume: %s %d^3, %d labels, %d faces, %d lines, %d vertices\n", shape, (int)n,
           (int)grid->nlabel, (int)grid->nface, (int)cog_voxel_geometry_nline(g),
           (int)cog_voxel_geometry_nvertex(g));
    printf("synthesis %.3f s, geometry build (tables + block summary) %.3f s\n", t1 - t0, t2 - t1);

    double ext[3];
    for (int d = 0; d < 3; d++)
        ext[d] = g->hi[d] - g->lo[d];

    /* region at random points. */
    double *pts = malloc((size_t)npoints * 3 * sizeof *pts);
    if (!pts) {
        fprintf(stderr, "cogmesh-bench geometry: cannot allocate %ld points\n", npoints);
        cog_geometry_free(g);
        cog_labelgrid_free(grid);
        return 1;
    }
    for (long i = 0; i < npoints; i++)
        for (int d = 0; d < 3; d++)
            pts[3 * i + d] = g->lo[d] + bench_uniform(&seed) * ext[d];
    int64_t checksum = 0;
    double t_region = 0;
    for (int r = 0; r < repeat; r++) {
        checksum = 0;
        double ta = bench_cpu_s();
        for (long i = 0; i < npoints; i++) {
            cog_node nd;
            cog_node_init(&nd, pts[3 * i], pts[3 * i + 1], pts[3 * i + 2]);
            checksum += cog_geometry_region(g, &nd, NULL);
        }
        double tb = bench_cpu_s();
        t_region = r == 0 || tb - ta < t_region ? tb - ta : t_region;
    }
    double region_rate = (double)npoints / t_region;
    free(pts);

    /* Segments of 2..6 voxels whose ends lie in different regions. */
    double *seg = malloc((size_t)nseg * 6 * sizeof *seg);
    if (!seg) {
        fprintf(stderr, "cogmesh-bench geometry: cannot allocate %ld segments\n", nseg);
        cog_geometry_free(g);
        cog_labelgrid_free(grid);
        return 1;
    }
    long have = 0, tries = 0;
    while (have < nseg && tries < 2000 * nseg) {
        tries++;
        double a[3], b[3], dir[3], nn = 0, len = 2 + 4 * bench_uniform(&seed);
        for (int d = 0; d < 3; d++) {
            a[d] = g->lo[d] + bench_uniform(&seed) * ext[d];
            dir[d] = 2 * bench_uniform(&seed) - 1;
            nn += dir[d] * dir[d];
        }
        if (nn < 1e-3)
            continue;
        int inside = 1;
        for (int d = 0; d < 3; d++) {
            b[d] = a[d] + dir[d] / sqrt(nn) * len * grid->spacing[d];
            inside &= b[d] >= g->lo[d] && b[d] <= g->hi[d];
        }
        if (!inside)
            continue;
        cog_node na, nb;
        cog_node_init(&na, a[0], a[1], a[2]);
        cog_node_init(&nb, b[0], b[1], b[2]);
        if (cog_geometry_region(g, &na, NULL) == cog_geometry_region(g, &nb, NULL))
            continue;
        memcpy(seg + 6 * have, a, sizeof a);
        memcpy(seg + 6 * have + 3, b, sizeof b);
        have++;
    }
    nseg = have;
    if (nseg == 0) {
        fprintf(stderr, "cogmesh-bench geometry: no segment crosses a boundary\n");
        free(seg);
        cog_geometry_free(g);
        cog_labelgrid_free(grid);
        return 1;
    }
    double *hit = malloc((size_t)nseg * 3 * sizeof *hit);
    long *order = malloc((size_t)nseg * sizeof *order);
    keyed *keys = malloc((size_t)nseg * sizeof *keys);
    if (!hit || !order || !keys) {
        fprintf(stderr, "cogmesh-bench geometry: cannot allocate %ld segments\n", nseg);
        free(hit);
        free(order);
        free(keys);
        free(seg);
        cog_geometry_free(g);
        cog_labelgrid_free(grid);
        return 1;
    }
    for (long i = 0; i < nseg; i++) {
        keys[i].key = morton(seg + 6 * i, g->lo, grid->spacing);
        keys[i].i = i;
    }
    qsort(keys, (size_t)nseg, sizeof *keys, cmp_keyed);
    for (long i = 0; i < nseg; i++)
        order[i] = keys[i].i;
    free(keys);
    double te_r, tb_r, te_s, tb_s;
    long found_exact, found_bisect, fe2, fb2;
    time_faces(g, seg, nseg, NULL, hit, repeat, &te_r, &tb_r, &found_exact, &found_bisect);
    /* The same segments stored in that order: the walk's own locality is
     * measured, not the bench's jumps through a list. */
    double *sorted = malloc((size_t)nseg * 6 * sizeof *sorted);
    if (!sorted) {
        fprintf(stderr, "cogmesh-bench geometry: cannot allocate %ld segments\n", nseg);
        return 1;
    }
    for (long k = 0; k < nseg; k++)
        memcpy(sorted + 6 * k, seg + 6 * order[k], 6 * sizeof *sorted);
    time_faces(g, sorted, nseg, NULL, NULL, repeat, &te_s, &tb_s, &fe2, &fb2);
    free(sorted);
    /* Accuracy of bisection against the exact crossing (untimed). */
    double maxdiff = 0, sumdiff = 0;
    long ndiff = 0;
    g->accuracy.face_steps = 30;
    for (long i = 0; i < nseg; i++) {
        cog_node n1, n2, ni;
        cog_node_init(&n1, seg[6 * i], seg[6 * i + 1], seg[6 * i + 2]);
        cog_node_init(&n2, seg[6 * i + 3], seg[6 * i + 4], seg[6 * i + 5]);
        cog_node_init(&ni, 0, 0, 0);
        cog_default_face(g, &ni, &n1, &n2);
        double dx = ni.x[0] - hit[3 * i], dy = ni.x[1] - hit[3 * i + 1], dz = ni.x[2] - hit[3 * i + 2];
        double dd = sqrt(dx * dx + dy * dy + dz * dz);
        /* Bisection may land on a later crossing; those are counted apart. */
        if (dd < 1e-3 * grid->spacing[0]) {
            maxdiff = dd > maxdiff ? dd : maxdiff;
            sumdiff += dd;
            ndiff++;
        }
    }
    g->accuracy.face_steps = 0;
    free(hit);
    free(order);
    free(seg);
    /* The last line's face rates are those of the spatial order, the order
     * in which the mesher makes its calls; the random order's follow. */
    double exact_rate = (double)nseg / te_s, bisect_rate = (double)nseg / tb_s;

    /* labels_in_box on random boxes of 1..16 voxels per side. */
    long nbox = 200000;
    double *box = malloc((size_t)nbox * 6 * sizeof *box);
    if (!box) {
        fprintf(stderr, "cogmesh-bench geometry: cannot allocate %ld boxes\n", nbox);
        cog_geometry_free(g);
        cog_labelgrid_free(grid);
        return 1;
    }
    for (long i = 0; i < nbox; i++)
        for (int d = 0; d < 3; d++) {
            double w = (1 + 15 * bench_uniform(&seed)) * grid->spacing[d];
            box[6 * i + d] = g->lo[d] + bench_uniform(&seed) * (ext[d] - w);
            box[6 * i + 3 + d] = box[6 * i + d] + w;
        }
    int32_t out[64], count;
    int64_t labsum = 0;
    double t_box = 0;
    for (int r = 0; r < repeat; r++) {
        labsum = 0;
        double tg = bench_cpu_s();
        for (long i = 0; i < nbox; i++) {
            cog_geometry_labels_in_box(g, box + 6 * i, box + 6 * i + 3, out, 64, &count);
            labsum += count;
        }
        double th = bench_cpu_s();
        t_box = r == 0 || th - tg < t_box ? th - tg : t_box;
    }
    free(box);

    printf("region: %ld random points, %.3f s (checksum %lld)\n", npoints, t_region, (long long)checksum);
    printf("face: %ld segments of 2-6 voxels with different end regions (%ld tries)\n", nseg, tries);
    printf("  random order:  exact %.3f s (%ld found), bisection 30 steps %.3f s (%ld found): %.2fx\n",
           te_r, found_exact, tb_r, found_bisect, tb_r / te_r);
    printf("  spatial order: exact %.3f s (%ld found), bisection 30 steps %.3f s (%ld found): %.2fx\n",
           te_s, fe2, tb_s, fb2, tb_s / te_s);
    printf("  same crossing in %ld segments: mean |exact - bisection| %.3g, max %.3g (units of spacing)\n",
           ndiff, ndiff ? sumdiff / ndiff / grid->spacing[0] : 0.0, maxdiff / grid->spacing[0]);
    printf("labels_in_box: %ld random boxes of 1-16 voxels per side, %.3f s, %.3g per s, mean %.2f labels\n",
           nbox, t_box, (double)nbox / t_box, (double)labsum / (double)nbox);
    printf("region_per_s=%.4g face_exact_per_s=%.4g face_bisect_per_s=%.4g face_exact_random_per_s=%.4g "
           "face_bisect_random_per_s=%.4g\n",
           region_rate, exact_rate, bisect_rate, (double)nseg / te_r, (double)nseg / tb_r);
    cog_geometry_free(g);
    cog_labelgrid_free(grid);
    return 0;
}
