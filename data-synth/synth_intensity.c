/*
 * synth_intensity.c: the blurred two-ball intensity phantom of
 * synth_intensity.h, sampled at voxel centres.
 */
#include "synth_intensity.h"

#include "util_private.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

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

void cog_synth_intensity_truth(const cog_labelgrid *g, const cog_synth_intensity *s, cog_synth_truth *t)
{
    memset(t, 0, sizeof *t);
    bool two = g->nz == 1;
    t->dim = two ? 2 : 3;
    const int32_t n[3] = {g->nx, g->ny, g->nz};
    t->box_volume = 1;
    for (int d = 0; d < 3; d++) {
        t->box_lo[d] = g->origin[d];
        t->box_hi[d] = g->origin[d] + (double)(n[d] - 1) * g->spacing[d];
        if (d < t->dim)
            t->box_volume *= t->box_hi[d] - t->box_lo[d];
    }
    double v1 = two ? M_PI * s->r1 * s->r1 : 4.0 / 3.0 * M_PI * s->r1 * s->r1 * s->r1;
    double v2 = two ? M_PI * s->r2 * s->r2 : 4.0 / 3.0 * M_PI * s->r2 * s->r2 * s->r2;
    double a1 = two ? 2 * M_PI * s->r1 : 4 * M_PI * s->r1 * s->r1;
    double a2 = two ? 2 * M_PI * s->r2 : 4 * M_PI * s->r2 * s->r2;
    double box_surface = 0;
    if (two)
        box_surface = 2 * (t->box_hi[0] - t->box_lo[0]) + 2 * (t->box_hi[1] - t->box_lo[1]);
    else
        for (int d = 0; d < 3; d++)
            box_surface += 2 * (t->box_hi[(d + 1) % 3] - t->box_lo[(d + 1) % 3]) *
                           (t->box_hi[(d + 2) % 3] - t->box_lo[(d + 2) % 3]);
    static const char *const names[] = {"outside", "tissue", "bone"};
    static const uint8_t rgb[3][3] = {{0, 0, 0}, {200, 120, 100}, {240, 240, 220}};
    const double vol[3] = {t->box_volume - v1, v1 - v2, v2};
    const double surf[3] = {a1, a1 + a2, a2};
    t->nlabel = 3;
    for (int l = 0; l < 3; l++) {
        cog_synth_label_truth *lt = &t->label[l];
        lt->label = l;
        lt->volume = vol[l];
        lt->surface = surf[l];
        lt->box_surface = l == 0 ? box_surface : 0;
        lt->components = 1;
        /* 2D: the outside and the tissue ring each have one hole. */
        lt->genus = two && l < 2 ? 1 : 0;
        snprintf(lt->name, sizeof lt->name, "%s", names[l]);
        memcpy(lt->rgb, rgb[l], 3);
    }
    t->npair = 2;
    t->pair[0] = (cog_synth_pair_truth){.a = 0, .b = 1, .area = a1};
    t->pair[1] = (cog_synth_pair_truth){.a = 1, .b = 2, .area = a2};
}
