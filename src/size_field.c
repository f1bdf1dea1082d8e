/*
 * size_field.c: refinement from a function (Schmelzer, COG §2.5: criteria
 * as geometry-based functions): a grid of desired maximal edge lengths (a
 * distance map, an error estimate of an earlier solve) that the octree
 * refinement (§7.1) meets beside the global and per-label sizes.
 *
 * The field between samples is their trilinear interpolation, which over
 * any box is bounded below by the samples of the interpolation cells the
 * box meets. The refinement asks for that bound once per leaf, so it is
 * answered from a min-pyramid: level l holds the minimum of each block of
 * 2^l samples a side, and a query descends only into blocks that straddle
 * the box and could still lower the answer (branch and bound), so a query
 * costs about the surface of the box in blocks of its own size and stops
 * at once where the field is coarser than the cell. Level 0 is the field
 * itself; the levels above add a seventh of it.
 */
#include "mesher_private.h"
#include "util_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static size_t level_count(const int32_t n[3])
{
    return (size_t)n[0] * (size_t)n[1] * (size_t)n[2];
}

/* Dimensions of the level above n (halved, rounded up); false at the top. */
static bool halve(const int32_t n[3], int32_t up[3])
{
    bool more = false;
    for (int d = 0; d < 3; d++) {
        up[d] = n[d] / 2 + n[d] % 2;
        more |= n[d] > 1;
    }
    return more;
}

size_t cog_size_pyramid_bytes(const cog_scalar_grid *s)
{
    int32_t n[3] = {s->nx, s->ny, s->nz}, up[3];
    size_t bytes = 0;
    while (halve(n, up)) {
        bytes += level_count(up) * sizeof(double);
        memcpy(n, up, sizeof n);
    }
    return bytes;
}

void cog_size_pyramid_free(cog_size_pyramid *p)
{
    for (int l = 1; l < p->nlevel; l++)
        free(p->level[l]);
    memset(p, 0, sizeof *p);
}

cog_status cog_size_pyramid_build(cog_context *ctx, cog_size_pyramid *p, const cog_scalar_grid *s)
{
    memset(p, 0, sizeof *p);
    if (!s->value || s->nx < 1 || s->ny < 1 || s->nz < 1)
        return cog_fail(ctx, COG_ERR_ARG, "mesher: expected a size field with values, found none");
    for (int d = 0; d < 3; d++)
        if (!(s->spacing[d] > 0) || !isfinite(s->spacing[d]) || !isfinite(s->origin[d]))
            return cog_fail(ctx, COG_ERR_ARG,
                            "mesher: expected a size field of positive finite spacing and a finite origin, found "
                            "spacing %g and origin %g along axis %d",
                            s->spacing[d], s->origin[d], d);
    p->grid = s;
    p->n[0][0] = s->nx;
    p->n[0][1] = s->ny;
    p->n[0][2] = s->nz;
    p->level[0] = s->value;
    p->nlevel = 1;
    size_t n0 = level_count(p->n[0]);
    p->vmin = INFINITY;
    p->vmax = 0;
    for (size_t i = 0; i < n0; i++) {
        double v = s->value[i];
        if (!(v > 0) || !isfinite(v)) {
            size_t nx = (size_t)s->nx, ny = (size_t)s->ny;
            return cog_fail(ctx, COG_ERR_ARG,
                            "mesher: expected edge lengths greater than 0 and finite in the size field, found %g "
                            "at voxel (%zu, %zu, %zu)",
                            v, i % nx, i / nx % ny, i / (nx * ny));
        }
        p->vmin = fmin(p->vmin, v);
        p->vmax = fmax(p->vmax, v);
    }
    int32_t up[3];
    while (p->nlevel < COG_SIZE_LEVELS && halve(p->n[p->nlevel - 1], up)) {
        int l = p->nlevel;
        cog_status st;
        double *dst = cog_alloc_array(ctx, level_count(up), sizeof *dst, false, "size field summary", &st);
        if (!dst) {
            cog_size_pyramid_free(p);
            return st;
        }
        memcpy(p->n[l], up, sizeof up);
        p->level[l] = dst;
        p->nlevel++;
        const int32_t *n = p->n[l - 1];
        const double *src = p->level[l - 1];
        for (int32_t k = 0; k < up[2]; k++)
            for (int32_t j = 0; j < up[1]; j++)
                for (int32_t i = 0; i < up[0]; i++) {
                    double m = INFINITY;
                    for (int32_t c = 0; c < 8; c++) {
                        int32_t x = 2 * i + (c & 1), y = 2 * j + (c >> 1 & 1), z = 2 * k + (c >> 2 & 1);
                        if (x < n[0] && y < n[1] && z < n[2])
                            m = fmin(m, src[((size_t)z * (size_t)n[1] + (size_t)y) * (size_t)n[0] + (size_t)x]);
                    }
                    dst[((size_t)k * (size_t)up[1] + (size_t)j) * (size_t)up[0] + (size_t)i] = m;
                }
    }
    return COG_OK;
}

/* Lowers *best to the minimum of the samples in [a, b] within block blk of
 * level l, where that is below *best. */
static void visit(const cog_size_pyramid *p, int l, const int64_t blk[3], const int64_t a[3], const int64_t b[3],
                  double *best)
{
    const int32_t *n = p->n[l];
    double v = p->level[l][((size_t)blk[2] * (size_t)n[1] + (size_t)blk[1]) * (size_t)n[0] + (size_t)blk[0]];
    if (v >= *best)
        return;
    bool inside = true;
    for (int d = 0; d < 3; d++) {
        int64_t lo = blk[d] << l, hi = ((blk[d] + 1) << l) - 1;
        if (hi > p->n[0][d] - 1)
            hi = p->n[0][d] - 1;
        inside &= lo >= a[d] && hi <= b[d];
    }
    if (inside || l == 0) {
        *best = v;
        return;
    }
    const int32_t *nc = p->n[l - 1];
    for (int c = 0; c < 8; c++) {
        int64_t ch[3];
        bool meets = true;
        for (int d = 0; d < 3; d++) {
            ch[d] = 2 * blk[d] + (c >> d & 1);
            int64_t lo = ch[d] << (l - 1), hi = ((ch[d] + 1) << (l - 1)) - 1;
            meets &= ch[d] < nc[d] && lo <= b[d] && hi >= a[d];
        }
        if (meets)
            visit(p, l - 1, ch, a, b, best);
    }
}

double cog_size_pyramid_min(const cog_size_pyramid *p, const double lo[3], const double hi[3], double cap)
{
    const cog_scalar_grid *s = p->grid;
    int64_t a[3], b[3];
    for (int d = 0; d < 3; d++) {
        int32_t n = p->n[0][d];
        if (n == 1) {
            a[d] = b[d] = 0;
            continue;
        }
        double ta = (lo[d] - s->origin[d]) / s->spacing[d], tb = (hi[d] - s->origin[d]) / s->spacing[d];
        /* Beyond the field's samples: no constraint. */
        if (tb < 0 || ta > (double)(n - 1))
            return cap;
        a[d] = ta <= 0 ? 0 : (int64_t)floor(ta);
        b[d] = tb >= (double)(n - 1) ? n - 1 : (int64_t)ceil(tb);
    }
    double best = cap;
    const int64_t top[3] = {0, 0, 0};
    visit(p, p->nlevel - 1, top, a, b, &best);
    return best;
}
