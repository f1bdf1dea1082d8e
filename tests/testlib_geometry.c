/*
 * testlib_geometry.c: random numbers, hand-built label grids and the
 * brute-force trilinear classification that the geometry tests compare
 * against (DESIGN.md, "Label grid, trilinear classification").
 */
#include "testlib_geometry.h"

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>
#include <stdio.h>

#include <math.h>
#include <stdlib.h>
#include <stddef.h>

uint64_t tg_next(tg_rng *r)
{
    uint64_t z = (r->s += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
}

double tg_uniform(tg_rng *r)
{
    return (double)(tg_next(r) >> 11) * (1.0 / 9007199254740992.0);
}

double tg_range(tg_rng *r, double a, double b)
{
    return a + (b - a) * tg_uniform(r);
}

cog_labelgrid *tg_grid(int32_t nx, int32_t ny, int32_t nz, tg_label_fn fn, void *user)
{
    cog_labelgrid *g = NULL;
    if (cog_labelgrid_create(NULL, nx, ny, nz, &g) != COG_OK)
        return NULL;
    for (int32_t k = 0; k < nz; k++)
        for (int32_t j = 0; j < ny; j++)
            for (int32_t i = 0; i < nx; i++)
                cog_labelgrid_set(NULL, g, i + (size_t)nx * (j + (size_t)ny * k), fn(user, i, j, k));
    if (cog_labelgrid_analyze(NULL, g) != COG_OK) {
        cog_labelgrid_free(g);
        return NULL;
    }
    return g;
}

int32_t *tg_values(const cog_labelgrid *g, size_t at, size_t n)
{
    int32_t *v = malloc((n ? n : 1) * sizeof *v);
    if (v)
        cog_labelgrid_get_run(g, at, n, v);
    return v;
}

int32_t tg_classify(const cog_labelgrid *g, const double uin[3])
{
    int32_t n[3] = {g->nx, g->ny, g->nz};
    int32_t c[3];
    double f[3];
    for (int d = 0; d < 3; d++) {
        double u = uin[d];
        if (u < 0)
            u = 0;
        if (u > n[d] - 1)
            u = n[d] - 1;
        c[d] = (int32_t)floor(u);
        if (c[d] > n[d] - 2)
            c[d] = n[d] - 2;
        if (c[d] < 0)
            c[d] = 0;
        f[d] = u - c[d];
    }
    int32_t lab[8];
    double w[8];
    int m = 0;
    for (int q = 0; q < 8; q++) {
        int32_t idx[3];
        double wt = 1;
        for (int d = 0; d < 3; d++) {
            int bit = (q >> d) & 1;
            idx[d] = c[d] + bit;
            if (idx[d] > n[d] - 1)
                idx[d] = n[d] - 1;
            wt *= bit ? f[d] : 1 - f[d];
        }
        int32_t v = cog_labelgrid_get(g, idx[0] + (size_t)g->nx * (idx[1] + (size_t)g->ny * idx[2]));
        int r = 0;
        while (r < m && lab[r] != v)
            r++;
        if (r == m) {
            lab[m] = v;
            w[m] = 0;
            m++;
        }
        w[r] += wt;
    }
    int best = 0;
    for (int r = 1; r < m; r++)
        if (w[r] > w[best] || (w[r] == w[best] && lab[r] < lab[best]))
            best = r;
    return lab[best];
}

void tg_box_labels(const cog_labelgrid *g, const double lo[3], const double hi[3], int *has)
{
    int32_t n[3] = {g->nx, g->ny, g->nz}, a[3], b[3];
    for (int d = 0; d < 3; d++) {
        double ul = (lo[d] - g->origin[d]) / g->spacing[d], uh = (hi[d] - g->origin[d]) / g->spacing[d];
        a[d] = (int32_t)fmax(0, fmin(n[d] - 1, floor(ul)));
        b[d] = (int32_t)fmax(0, fmin(n[d] - 1, ceil(uh)));
    }
    for (int32_t k = a[2]; k <= b[2]; k++)
        for (int32_t j = a[1]; j <= b[1]; j++)
            for (int32_t i = a[0]; i <= b[0]; i++)
                has[cog_labelgrid_label_index(g, cog_labelgrid_get(g, i + (size_t)n[0] * (j + (size_t)n[1] * k)))] = 1;
}

void tg_synth(const char *name, int nx, int ny, int nz, const double spacing[3], cog_synth_params *p,
              cog_synth_shape *truth, cog_labelgrid **grid, cog_geometry **geo)
{
    cog_synth_params own;
    if (!p)
        p = &own;
    cog_synth_params_init(p);
    snprintf(p->shape, sizeof p->shape, "%s", name);
    p->n[0] = nx;
    p->n[1] = ny;
    p->n[2] = nz;
    for (int d = 0; d < 3; d++)
        p->spacing[d] = spacing ? spacing[d] : 1.0;
    cog_context ctx;
    cog_context_init(&ctx);
    *grid = NULL;
    *geo = NULL;
    if ((truth && cog_synth_shape_init(&ctx, p, truth) != COG_OK) || cog_synth_generate(&ctx, p, grid, NULL) != COG_OK ||
        cog_voxel_geometry_create(&ctx, *grid, geo) != COG_OK)
        fail_msg("%s: %s", name, ctx.message);
}
