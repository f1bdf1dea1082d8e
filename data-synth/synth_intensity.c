/*
 * synth_intensity.c: the blurred two-ball intensity phantom of
 * synth_intensity.h, sampled at voxel centres.
 */
#include "synth_intensity.h"

#include "util_private.h"

#include <math.h>
#include <stdlib.h>

void cog_synth_intensity_init(const cog_labelgrid *g, cog_synth_intensity *s)
{
    const int32_t n[3] = {g->nx, g->ny, g->nz};
    double extent = INFINITY, hmax = 0;
    int dims = g->nz > 1 ? 3 : 2;
    for (int d = 0; d < 3; d++) {
        double e = (double)(n[d] - 1) * g->spacing[d];
        s->centre[d] = g->origin[d] + 0.5 * e;
        if (d < dims) {
            extent = e < extent ? e : extent;
            hmax = g->spacing[d] > hmax ? g->spacing[d] : hmax;
        }
    }
    s->r1 = 0.35 * extent;
    s->r2 = 0.5 * s->r1;
    s->sigma = hmax;
    s->offset = 0;
}

static double q(double t)
{
    return 0.5 * erfc(t / sqrt(2.0));
}

double cog_synth_intensity_at(const cog_synth_intensity *s, const double x[3])
{
    double d2 = 0;
    for (int d = 0; d < 3; d++)
        d2 += (x[d] - s->centre[d]) * (x[d] - s->centre[d]);
    double r = sqrt(d2), sg = s->sigma > 0 ? s->sigma : 1.0;
    return 1000.0 * q((r - s->r1) / sg) + 1000.0 * q((r - s->r2) / sg) + s->offset;
}

cog_status cog_synth_intensity_sample(cog_context *ctx, const cog_labelgrid *g, const cog_synth_intensity *s,
                                      float **values)
{
    cog_status st;
    *values = cog_alloc_array(ctx, cog_labelgrid_voxels(g), sizeof(float), false, "intensity volume", &st);
    if (!*values)
        return st;
    float *v = *values;
    for (int32_t k = 0; k < g->nz; k++)
        for (int32_t j = 0; j < g->ny; j++)
            for (int32_t i = 0; i < g->nx; i++) {
                double x[3] = {g->origin[0] + i * g->spacing[0], g->origin[1] + j * g->spacing[1],
                               g->origin[2] + k * g->spacing[2]};
                *v++ = (float)cog_synth_intensity_at(s, x);
            }
    return COG_OK;
}
