/*
 * bench_mesh.c: the mesher against its peers on data-synth volumes.
 *
 *   cogmesh-bench mesh --shape S --n N [--spacing SX,SY,SZ] [--size H]
 *                      [--boundary-size H] [--isotropic] [--repeat K] [--dump-raw FILE]
 *       generates the shape, meshes it (timing cog_mesh_generate alone) and
 *       prints the figures below; --dump-raw writes the label image as raw
 *       uint8 (i fastest) for a peer and exits.
 *   cogmesh-bench meshstats --shape S --n N [--spacing ...] FILE
 *       the same figures for a peer's mesh in FILE: int64 npoints, int64
 *       ntets, float64 xyz[3*npoints], int32 tets[4*ntets], int32
 *       labels[ntets] (little-endian).
 *
 * Figures, last line: tets, nodes, seconds, peak resident megabytes and
 * bytes per tetrahedron, the worst and mean relative volume error over the
 * labels against the analytic truth, the share of 200000 random points of
 * the box whose mesh label equals the image label of the nearest voxel
 * (points outside every cell count as background), the smallest dihedral
 * angle.
 */
#include "bench_util.h"
#include "cogmesh.h"
#include "synth.h"

#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

int bench_mesh(int argc, char **argv);
int bench_meshstats(int argc, char **argv);

typedef struct bench_args {
    cog_synth_params p;
    double size, boundary, distance;
    int isotropic, dims;
    int repeat;
    const char *dump, *file;
} bench_args;

static int parse(int argc, char **argv, bench_args *a)
{
    memset(a, 0, sizeof *a);
    cog_synth_params_init(&a->p);
    snprintf(a->p.shape, sizeof a->p.shape, "phantom");
    a->p.n[0] = a->p.n[1] = a->p.n[2] = 128;
    for (int i = 1; i < argc; i++) {
        const char *o = argv[i];
        const char *v = i + 1 < argc ? argv[i + 1] : NULL;
        if (strcmp(o, "--shape") == 0 && v) {
            snprintf(a->p.shape, sizeof a->p.shape, "%s", v);
            i++;
        } else if (strcmp(o, "--n") == 0 && v) {
            a->p.n[0] = a->p.n[1] = a->p.n[2] = atoi(v);
            i++;
        } else if (strcmp(o, "--spacing") == 0 && v) {
            if (sscanf(v, "%lf,%lf,%lf", &a->p.spacing[0], &a->p.spacing[1], &a->p.spacing[2]) != 3)
                return -1;
            i++;
        } else if (strcmp(o, "--dims") == 0 && v) {
            if (sscanf(v, "%d,%d,%d", &a->p.n[0], &a->p.n[1], &a->p.n[2]) != 3)
                return -1;
            a->dims = 1;
            i++;
        } else if (strcmp(o, "--distance") == 0 && v) {
            a->distance = atof(v);
            i++;
        } else if (strcmp(o, "--size") == 0 && v) {
            a->size = atof(v);
            i++;
        } else if (strcmp(o, "--boundary-size") == 0 && v) {
            a->boundary = atof(v);
            i++;
        } else if (strcmp(o, "--isotropic") == 0) {
            a->isotropic = 1;
        } else if (strcmp(o, "--repeat") == 0 && v) {
            a->repeat = atoi(v);
            i++;
        } else if (strcmp(o, "--dump-raw") == 0 && v) {
            a->dump = v;
            i++;
        } else if (o[0] != '-') {
            a->file = o;
        } else {
            return -1;
        }
    }
    /* Same physical box whatever the spacing: n scales inversely (unless
     * --dims gives the voxels per axis). */
    for (int d = 0; d < 3 && !a->dims; d++)
        a->p.n[d] = (int32_t)lround(a->p.n[d] / a->p.spacing[d] * a->p.spacing[0]);
    return 0;
}

/* ---- figures of a tetrahedral mesh ---------------------------------------- */

typedef struct tet_mesh {
    int64_t np, nt;
    const double *xyz;
    const int32_t *tet;
    const int32_t *label;
} tet_mesh;

static double tet_volume(const double *a, const double *b, const double *c, const double *d)
{
    double u[3], v[3], w[3];
    for (int k = 0; k < 3; k++) {
        u[k] = b[k] - a[k];
        v[k] = c[k] - a[k];
        w[k] = d[k] - a[k];
    }
    return (u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) +
            u[2] * (v[0] * w[1] - v[1] * w[0])) / 6.0;
}

static double min_dihedral(const double *const p[4])
{
    static const int face[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
    double n[4][3], best = 180;
    double sgn = tet_volume(p[0], p[1], p[2], p[3]) < 0 ? -1 : 1;
    for (int f = 0; f < 4; f++) {
        double u[3], v[3];
        for (int k = 0; k < 3; k++) {
            u[k] = p[face[f][1]][k] - p[face[f][0]][k];
            v[k] = p[face[f][2]][k] - p[face[f][0]][k];
        }
        n[f][0] = sgn * (u[1] * v[2] - u[2] * v[1]);
        n[f][1] = sgn * (u[2] * v[0] - u[0] * v[2]);
        n[f][2] = sgn * (u[0] * v[1] - u[1] * v[0]);
        double l = sqrt(n[f][0] * n[f][0] + n[f][1] * n[f][1] + n[f][2] * n[f][2]);
        for (int k = 0; k < 3; k++)
            n[f][k] = l > 0 ? n[f][k] / l : 0;
    }
    for (int i = 0; i < 4; i++)
        for (int j = i + 1; j < 4; j++) {
            double c = -(n[i][0] * n[j][0] + n[i][1] * n[j][1] + n[i][2] * n[j][2]);
            double a = acos(fmax(-1.0, fmin(1.0, c))) * (180.0 / M_PI);
            best = fmin(best, a);
        }
    return best;
}

/* Point location through a bucket grid of tetrahedron bounding boxes. */
typedef struct buckets {
    int nb[3];
    double lo[3], h[3];
    int64_t *start, *items;
} buckets;

static void bucket_range(const buckets *b, const double *lo, const double *hi, int r0[3], int r1[3])
{
    for (int d = 0; d < 3; d++) {
        r0[d] = (int)floor((lo[d] - b->lo[d]) / b->h[d]);
        r1[d] = (int)floor((hi[d] - b->lo[d]) / b->h[d]);
        r0[d] = r0[d] < 0 ? 0 : r0[d] >= b->nb[d] ? b->nb[d] - 1 : r0[d];
        r1[d] = r1[d] < 0 ? 0 : r1[d] >= b->nb[d] ? b->nb[d] - 1 : r1[d];
    }
}

static void build_buckets(const tet_mesh *m, const double box_lo[3], const double box_hi[3], buckets *b)
{
    double vol = 1;
    for (int d = 0; d < 3; d++)
        vol *= box_hi[d] - box_lo[d];
    double cell = cbrt(vol / fmax(1.0, (double)m->nt / 2.0));
    for (int d = 0; d < 3; d++) {
        b->lo[d] = box_lo[d];
        b->nb[d] = (int)fmax(1, fmin(512, ceil((box_hi[d] - box_lo[d]) / cell)));
        b->h[d] = (box_hi[d] - box_lo[d]) / b->nb[d] * (1 + 1e-12);
    }
    size_t nbk = (size_t)b->nb[0] * b->nb[1] * b->nb[2];
    b->start = calloc(nbk + 1, sizeof *b->start);
    int64_t *cursor = NULL;
    for (int pass = 0; pass < 2; pass++) {
        if (pass == 1) {
            /* Counts in start[bi + 1] become offsets; cursors fill them. */
            for (size_t i = 1; i <= nbk; i++)
                b->start[i] += b->start[i - 1];
            b->items = malloc((size_t)b->start[nbk] * sizeof *b->items + 8);
            cursor = malloc((nbk + 1) * sizeof *cursor);
            memcpy(cursor, b->start, (nbk + 1) * sizeof *cursor);
        }
        for (int64_t t = 0; t < m->nt; t++) {
            double lo[3] = {1e300, 1e300, 1e300}, hi[3] = {-1e300, -1e300, -1e300};
            for (int i = 0; i < 4; i++)
                for (int d = 0; d < 3; d++) {
                    double x = m->xyz[3 * (size_t)m->tet[4 * t + i] + d];
                    lo[d] = fmin(lo[d], x);
                    hi[d] = fmax(hi[d], x);
                }
            int r0[3], r1[3];
            bucket_range(b, lo, hi, r0, r1);
            for (int k = r0[2]; k <= r1[2]; k++)
                for (int j = r0[1]; j <= r1[1]; j++)
                    for (int i = r0[0]; i <= r1[0]; i++) {
                        size_t bi = (size_t)i + (size_t)b->nb[0] * ((size_t)j + (size_t)b->nb[1] * k);
                        if (pass == 0)
                            b->start[bi + 1]++;
                        else
                            b->items[cursor[bi]++] = t;
                    }
        }
    }
    free(cursor);
}

static int32_t locate(const tet_mesh *m, const buckets *b, const double x[3])
{
    int r0[3], r1[3];
    bucket_range(b, x, x, r0, r1);
    size_t bi = (size_t)r0[0] + (size_t)b->nb[0] * ((size_t)r0[1] + (size_t)b->nb[1] * r0[2]);
    for (int64_t k = b->start[bi]; k < b->start[bi + 1]; k++) {
        int64_t t = b->items[k];
        const double *p[4];
        for (int i = 0; i < 4; i++)
            p[i] = m->xyz + 3 * (size_t)m->tet[4 * t + i];
        double v = tet_volume(p[0], p[1], p[2], p[3]);
        if (v == 0)
            continue;
        double s0 = tet_volume(x, p[1], p[2], p[3]) / v, s1 = tet_volume(p[0], x, p[2], p[3]) / v,
               s2 = tet_volume(p[0], p[1], x, p[3]) / v, s3 = tet_volume(p[0], p[1], p[2], x) / v;
        const double e = -1e-12;
        if (s0 >= e && s1 >= e && s2 >= e && s3 >= e)
            return m->label[t];
    }
    return 0;
}

static void figures(const char *who, const tet_mesh *m, const cog_synth_shape *shape, const cog_labelgrid *g,
                    double seconds, double mb)
{
    /* Volumes per label against the truth. */
    const cog_synth_truth *tr = &shape->truth;
    double vol[COG_SYNTH_MAX_LABEL] = {0};
    double mind = 180;
    for (int64_t t = 0; t < m->nt; t++) {
        const double *p[4];
        for (int i = 0; i < 4; i++)
            p[i] = m->xyz + 3 * (size_t)m->tet[4 * t + i];
        for (int32_t l = 0; l < tr->nlabel; l++)
            if (tr->label[l].label == m->label[t])
                vol[l] += fabs(tet_volume(p[0], p[1], p[2], p[3]));
        mind = fmin(mind, min_dihedral(p));
    }
    double worst = 0, mean = 0;
    int nl = 0;
    for (int32_t l = 0; l < tr->nlabel; l++) {
        if (tr->label[l].label == 0)
            continue;
        double err = fabs(vol[l] - tr->label[l].volume) / tr->label[l].volume;
        printf("%s label %d volume %.6g analytic %.6g error %.3f%%\n", who, (int)tr->label[l].label, vol[l],
               tr->label[l].volume, 100 * err);
        worst = fmax(worst, err);
        mean += err;
        nl++;
    }
    mean /= nl ? nl : 1;
    /* Agreement with the image at random points. */
    buckets b;
    memset(&b, 0, sizeof b);
    build_buckets(m, tr->box_lo, tr->box_hi, &b);
    uint64_t rng = 0x2545f4914f6cdd1dULL;
    int64_t agree = 0, N = 200000;
    for (int64_t s = 0; s < N; s++) {
        double x[3];
        int32_t ijk[3];
        for (int d = 0; d < 3; d++) {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            double u = (double)(rng >> 11) / 9007199254740992.0;
            x[d] = tr->box_lo[d] + u * (tr->box_hi[d] - tr->box_lo[d]);
            ijk[d] = (int32_t)lround((x[d] - g->origin[d]) / g->spacing[d]);
        }
        int32_t img = cog_labelgrid_get(g, ijk[0] + (size_t)g->nx * (ijk[1] + (size_t)g->ny * ijk[2]));
        agree += locate(m, &b, x) == img;
    }
    free(b.start);
    free(b.items);
    printf("%s tets=%lld nodes=%lld seconds=%.3f peak_mb=%.1f bytes_per_tet=%.1f volume_err_max=%.4f%% "
           "volume_err_mean=%.4f%% agreement=%.4f%% min_dihedral=%.3f\n",
           who, (long long)m->nt, (long long)m->np, seconds, mb, mb * 1048576.0 / (double)(m->nt ? m->nt : 1),
           100 * worst, 100 * mean, 100.0 * (double)agree / (double)N, mind);
}

/* The synthetic volume of the arguments and its shape (for the truth);
 * NULL after a message on stderr. */
static cog_labelgrid *synth_volume(cog_context *ctx, const bench_args *a, cog_synth_shape *shape)
{
    cog_labelgrid *g = NULL;
    if (cog_synth_shape_init(ctx, &a->p, shape) != COG_OK || cog_synth_generate(ctx, &a->p, &g, NULL) != COG_OK) {
        fprintf(stderr, "cogmesh-bench: %s\n", ctx->message);
        return NULL;
    }
    return g;
}

static cog_status mesh_once(cog_context *ctx, const cog_labelgrid *g, cog_geometry *geo, const bench_args *a,
                            cog_mesh **m)
{
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = g->spacing[d];
    o.boundary_size = a->boundary;
    o.size = a->size;
    o.distance = a->distance;
    o.isotropic = a->isotropic;
    o.face_table = g;
    o.quality = 0;
    return cog_mesh_generate(ctx, geo, &o, m);
}

int bench_mesh(int argc, char **argv)
{
    bench_args a;
    if (parse(argc, argv, &a) != 0) {
        fprintf(stderr, "usage: cogmesh-bench mesh --shape S (--n N | --dims NX,NY,NZ) [--spacing SX,SY,SZ] "
                        "[--size H] [--boundary-size H] [--distance D] [--isotropic] [--repeat K] "
                        "[--dump-raw FILE]\n");
        return 2;
    }
    cog_context ctx;
    cog_context_init(&ctx);
    cog_synth_shape shape;
    cog_labelgrid *g = synth_volume(&ctx, &a, &shape);
    if (!g)
        return 1;
    if (a.dump) {
        FILE *f = fopen(a.dump, "wb");
        size_t n = cog_labelgrid_voxels(g);
        uint8_t *buf = malloc(n);
        for (size_t i = 0; i < n; i++)
            buf[i] = (uint8_t)cog_labelgrid_get(g, i);
        int ok = f && fwrite(buf, 1, n, f) == n;
        if (f)
            fclose(f);
        free(buf);
        cog_labelgrid_free(g);
        printf("dims=%d,%d,%d spacing=%g,%g,%g\n", (int)a.p.n[0], (int)a.p.n[1], (int)a.p.n[2], a.p.spacing[0],
               a.p.spacing[1], a.p.spacing[2]);
        return ok ? 0 : 1;
    }
    /* Timed like the peer, from the label array to the mesh: the label
     * analysis (counts, face table), the geometry's summaries and the
     * meshing; the best of --repeat runs. Memory: the geometry's summaries
     * (a function of the image) and the growth while meshing, apart. */
    cog_geometry *geo = NULL;
    cog_mesh *m = NULL;
    double best = INFINITY, best_an = 0, best_geo = 0, geo_mb = 0, mb = 0;
    for (int rep = 0; rep < (a.repeat > 0 ? a.repeat : 1); rep++) {
        cog_mesh_free(m);
        cog_geometry_free(geo);
        m = NULL;
        geo = NULL;
        double mb0 = (bench_peak_bytes() / 1048576.0);
        double t0 = bench_wall_s();
        if (cog_labelgrid_analyze(&ctx, g) != COG_OK) {
            fprintf(stderr, "cogmesh-bench: %s\n", ctx.message);
            return 1;
        }
        double t1 = bench_wall_s();
        if (cog_voxel_geometry_create(&ctx, g, &geo) != COG_OK) {
            fprintf(stderr, "cogmesh-bench: %s\n", ctx.message);
            return 1;
        }
        double t2 = bench_wall_s(), mb1 = (bench_peak_bytes() / 1048576.0);
        cog_status st = mesh_once(&ctx, g, geo, &a, &m);
        double t3 = bench_wall_s();
        if (st != COG_OK && st != COG_PARTIAL) {
            fprintf(stderr, "cogmesh-bench: %s\n", ctx.message);
            return 1;
        }
        if (rep == 0) {
            geo_mb = mb1 - mb0;
            mb = (bench_peak_bytes() / 1048576.0) - mb1;
        }
        if (t3 - t0 < best) {
            best = t3 - t0;
            best_an = t1 - t0;
            best_geo = t2 - t1;
        }
    }
    const cog_mesh_stats *s = &m->stats;
    printf("stages analyze=%.3f geometry=%.3f refine=%.3f shift=%.3f delaunay=%.3f correct=%.3f tag=%.3f "
           "extract=%.3f lattice_nodes=%lld geometry_mb=%.1f physical_delaunay=%d\n",
           best_an, best_geo, s->seconds_refine, s->seconds_shift, s->seconds_delaunay, s->seconds_correct,
           s->seconds_tag, s->seconds_extract, (long long)s->nodes, geo_mb, (int)s->physical_delaunay);
    tet_mesh tm = {m->nvertex, m->ncell, m->xyz, m->cells, m->cell_label};
    figures("cogmesh", &tm, &shape, g, best, mb);
    cog_mesh_free(m);
    cog_geometry_free(geo);
    cog_labelgrid_free(g);
    return 0;
}

/* A peer may renumber the labels (pygalmesh numbers the subdomains it
 * meshed 1, 2, ...): each of its labels is mapped back to the image label
 * found most often at its cells' centroids. */
static void map_labels_back(int32_t *lab, int64_t nt, const double *xyz, const int32_t *tet, const cog_labelgrid *g)
{
    enum { MAXL = 256 };
    static int64_t votes[MAXL][MAXL];
    memset(votes, 0, sizeof votes);
    for (int64_t t = 0; t < nt; t++) {
        if (lab[t] < 0 || lab[t] >= MAXL)
            continue;
        int32_t ijk[3];
        for (int d = 0; d < 3; d++) {
            double c = 0;
            for (int i = 0; i < 4; i++)
                c += xyz[3 * (size_t)tet[4 * t + i] + d] / 4;
            int32_t n = d == 0 ? g->nx : d == 1 ? g->ny : g->nz;
            ijk[d] = (int32_t)lround((c - g->origin[d]) / g->spacing[d]);
            ijk[d] = ijk[d] < 0 ? 0 : ijk[d] >= n ? n - 1 : ijk[d];
        }
        int32_t img = cog_labelgrid_get(g, ijk[0] + (size_t)g->nx * (ijk[1] + (size_t)g->ny * ijk[2]));
        if (img >= 0 && img < MAXL)
            votes[lab[t]][img]++;
    }
    int32_t to[MAXL];
    for (int a = 0; a < MAXL; a++) {
        to[a] = a;
        int64_t best = 0;
        for (int b = 0; b < MAXL; b++)
            if (votes[a][b] > best) {
                best = votes[a][b];
                to[a] = b;
            }
        if (best && to[a] != a)
            printf("peer label %d is image label %d\n", a, (int)to[a]);
    }
    for (int64_t t = 0; t < nt; t++)
        if (lab[t] >= 0 && lab[t] < MAXL)
            lab[t] = to[lab[t]];
}

int bench_meshstats(int argc, char **argv)
{
    bench_args a;
    if (parse(argc, argv, &a) != 0 || !a.file) {
        fprintf(stderr, "usage: cogmesh-bench meshstats --shape S --n N [--spacing ...] MESHFILE [--seconds S] "
                        "[--peak-mb M]\n");
        return 2;
    }
    double secs = 0, mb = 0;
    const char *ss = getenv("COG_PEER_SECONDS"), *sm = getenv("COG_PEER_PEAK_MB");
    if (ss)
        secs = atof(ss);
    if (sm)
        mb = atof(sm);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_synth_shape shape;
    cog_labelgrid *g = synth_volume(&ctx, &a, &shape);
    if (!g)
        return 1;
    FILE *f = fopen(a.file, "rb");
    int64_t hdr[2];
    if (!f || fread(hdr, sizeof hdr, 1, f) != 1 || hdr[0] <= 0 || hdr[1] <= 0) {
        fprintf(stderr, "cogmesh-bench: %s: expected a mesh dump, found none\n", a.file);
        return 1;
    }
    double *xyz = malloc(3 * sizeof *xyz * (size_t)hdr[0]);
    int32_t *tet = malloc(4 * sizeof *tet * (size_t)hdr[1]);
    int32_t *lab = malloc(sizeof *lab * (size_t)hdr[1]);
    int ok = fread(xyz, sizeof *xyz, 3 * (size_t)hdr[0], f) == 3 * (size_t)hdr[0] &&
             fread(tet, sizeof *tet, 4 * (size_t)hdr[1], f) == 4 * (size_t)hdr[1] &&
             fread(lab, sizeof *lab, (size_t)hdr[1], f) == (size_t)hdr[1];
    fclose(f);
    if (!ok) {
        fprintf(stderr, "cogmesh-bench: %s: truncated mesh dump\n", a.file);
        return 1;
    }
    map_labels_back(lab, hdr[1], xyz, tet, g);
    tet_mesh tm = {hdr[0], hdr[1], xyz, tet, lab};
    figures("peer", &tm, &shape, g, secs, mb);
    free(xyz);
    free(tet);
    free(lab);
    cog_labelgrid_free(g);
    return 0;
}
