/*
 * volume_convert.c: what the volume readers (NIfTI, MetaImage, NRRD, INR)
 * share once a header is read: the checks made before any pixel, the map
 * of the file's voxel axes onto the axis-aligned world grid of DESIGN.md
 * (voxel (i,j,k) at origin + (i*sx, j*sy, k*sz)), and the conversion of
 * samples into labels, either as they are (integers, integral floats) or
 * through intensity thresholds (label = number of thresholds <= value).
 */
#include "io_private.h"
#include "util_private.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

size_t cog_value_size(cog_value_type t)
{
    switch (t) {
    case COG_VALUE_U8:
    case COG_VALUE_I8: return 1;
    case COG_VALUE_U16:
    case COG_VALUE_I16: return 2;
    case COG_VALUE_U32:
    case COG_VALUE_I32:
    case COG_VALUE_F32: return 4;
    case COG_VALUE_F64: return 8;
    }
    return 1;
}

const char *cog_value_type_name(cog_value_type t)
{
    switch (t) {
    case COG_VALUE_U8: return "uint8";
    case COG_VALUE_I8: return "int8";
    case COG_VALUE_U16: return "uint16";
    case COG_VALUE_I16: return "int16";
    case COG_VALUE_U32: return "uint32";
    case COG_VALUE_I32: return "int32";
    case COG_VALUE_F32: return "float32";
    case COG_VALUE_F64: return "float64";
    }
    return "unknown";
}

void cog_volume_header_init(cog_volume_header *h)
{
    memset(h, 0, sizeof *h);
    for (int d = 0; d < 3; d++) {
        h->n[d] = 1;
        h->spacing[d] = 1.0;
        h->axis[d][d] = 1.0;
    }
    h->slope = 1.0;
}

int cog_host_big_endian(void)
{
    const uint16_t one = 1;
    uint8_t b;
    memcpy(&b, &one, 1);
    return b == 0;
}

void cog_swap_bytes(void *data, size_t n, size_t size)
{
    uint8_t *p = data;
    if (size < 2)
        return;
    for (size_t i = 0; i < n; i++, p += size)
        for (size_t a = 0, b = size - 1; a < b; a++, b--) {
            uint8_t t = p[a];
            p[a] = p[b];
            p[b] = t;
        }
}

/* World axis and sign of file axis d, if it lies along one. */
static bool axis_direction(const double v[3], int *world, int *sign)
{
    double len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    if (!(len > 0) || !isfinite(len))
        return false;
    int a = 0;
    for (int c = 1; c < 3; c++)
        if (fabs(v[c]) > fabs(v[a]))
            a = c;
    for (int c = 0; c < 3; c++)
        if (c != a && fabs(v[c]) > 1e-4 * len)
            return false;
    *world = a;
    *sign = v[a] > 0 ? 1 : -1;
    return true;
}

static const char *const axis_names = "ijk";

static cog_sample_type grid_type_of(cog_value_type t)
{
    switch (t) {
    case COG_VALUE_U8: return COG_SAMPLE_U8;
    case COG_VALUE_I8: return COG_SAMPLE_I8;
    case COG_VALUE_U16: return COG_SAMPLE_U16;
    case COG_VALUE_I16: return COG_SAMPLE_I16;
    case COG_VALUE_U32: return COG_SAMPLE_U32;
    default: return COG_SAMPLE_I32;
    }
}

cog_status cog_volume_check(cog_context *ctx, const char *path, const cog_volume_header *h)
{
    for (int d = 0; d < 3; d++)
        if (h->n[d] <= 0)
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected positive dimensions, found %lld x %lld x %lld",
                            path, (long long)h->n[0], (long long)h->n[1], (long long)h->n[2]);
    size_t n = 1, bytes;
    bool fits = true;
    for (int d = 0; d < 3; d++)
        fits = fits && h->n[d] <= INT32_MAX && cog_mul_size(n, (size_t)h->n[d], &n);
    if (!fits || !cog_mul_size(n, cog_value_size(h->type), &bytes) || !cog_mul_size(n, sizeof(int32_t), &bytes) ||
        n > (size_t)INT64_MAX / 8)
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: %lld x %lld x %lld voxels overflow the index range", path,
                        (long long)h->n[0], (long long)h->n[1], (long long)h->n[2]);
    /* The samples are allocated whole: a header asking for more than the
     * cap of one allocation is refused before they are. */
    size_t samples = n * cog_value_size(h->type);
    if (ctx && ctx->memory_limit && samples > ctx->memory_limit)
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: %lld x %lld x %lld voxels need %zu bytes, more than the memory cap of "
                        "%zu bytes", path, (long long)h->n[0], (long long)h->n[1], (long long)h->n[2], samples,
                        ctx->memory_limit);
    /* The samples are held while the grid is filled. */
    cog_status st = cog_check_read_memory(ctx, path, h->n[0], h->n[1], h->n[2], grid_type_of(h->type), samples);
    if (st != COG_OK)
        return st;
    for (int d = 0; d < 3; d++)
        if (!isfinite(h->spacing[d]) || !(h->spacing[d] > 0))
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: expected a positive voxel spacing, found %g along axis %c (give --spacing)", path,
                            h->spacing[d], axis_names[d]);
    for (int d = 0; d < 3; d++)
        if (!isfinite(h->origin[d]))
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a finite origin, found %g %g %g", path, h->origin[0],
                            h->origin[1], h->origin[2]);
    int used = 0;
    for (int d = 0; d < 3; d++) {
        int a, s;
        if (!axis_direction(h->axis[d], &a, &s) || (used & (1 << a)))
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: expected voxel axes along x, y and z (possibly flipped or permuted), found an "
                            "oblique orientation (axis %c points along %.6g %.6g %.6g); resample it onto an "
                            "axis-aligned grid first",
                            path, axis_names[d], h->axis[d][0], h->axis[d][1], h->axis[d][2]);
        used |= 1 << a;
    }
    if (!isfinite(h->slope) || h->slope == 0 || !isfinite(h->inter))
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a finite non-zero value scaling, found slope %g, intercept %g",
                        path, h->slope, h->inter);
    return COG_OK;
}

size_t cog_volume_bytes(const cog_volume_header *h)
{
    return (size_t)h->n[0] * (size_t)h->n[1] * (size_t)h->n[2] * cog_value_size(h->type);
}

cog_status cog_volume_fits(cog_context *ctx, const char *path, const cog_volume_header *h, long long avail,
                           cog_volume_encoding enc)
{
    size_t bytes = cog_volume_bytes(h), n = bytes / cog_value_size(h->type);
    double have = avail > 0 ? (double)avail : 0;
    /* Deflate (zlib, gzip) never expands more than 1032 times; a text
     * sample takes at least a digit and a separator. */
    bool fits = enc == COG_ENCODING_RAW     ? have >= (double)bytes
              : enc == COG_ENCODING_DEFLATE ? have * 1032.0 + 64.0 >= (double)bytes
                                            : have + 1.0 >= 2.0 * (double)n;
    if (fits)
        return COG_OK;
    return cog_fail(ctx, COG_ERR_FORMAT,
                    "%s: expected %zu bytes of samples for %lld x %lld x %lld %s voxels, found %s %lld bytes "
                    "(truncated file)",
                    path, bytes, (long long)h->n[0], (long long)h->n[1], (long long)h->n[2],
                    cog_value_type_name(h->type),
                    enc == COG_ENCODING_RAW ? "" : enc == COG_ENCODING_DEFLATE ? "compressed data of" : "text of",
                    avail > 0 ? avail : 0);
}

/* ---- thresholds ----------------------------------------------------------- */

cog_status cog_thresholds_check(cog_context *ctx, const char *input, const cog_read_options *opt)
{
    if (opt->nthreshold < 0 || opt->nthreshold > COG_READ_MAX_THRESHOLDS)
        return cog_fail(ctx, COG_ERR_ARG, "%s: thresholds: expected 0 to %d of them, found %d", input,
                        COG_READ_MAX_THRESHOLDS, (int)opt->nthreshold);
    for (int32_t i = 0; i < opt->nthreshold; i++) {
        if (!isfinite(opt->threshold[i]))
            return cog_fail(ctx, COG_ERR_ARG, "%s: thresholds: expected finite values, found %g", input,
                            opt->threshold[i]);
        if (i > 0 && !(opt->threshold[i] > opt->threshold[i - 1]))
            return cog_fail(ctx, COG_ERR_ARG, "%s: thresholds: expected strictly ascending values, found %g after %g",
                            input, opt->threshold[i], opt->threshold[i - 1]);
    }
    return COG_OK;
}

int32_t cog_threshold_label(const cog_read_options *opt, double v)
{
    int32_t lo = 0, hi = opt->nthreshold;
    while (lo < hi) {
        int32_t mid = lo + (hi - lo) / 2;
        if (opt->threshold[mid] <= v)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo;
}

void cog_threshold_grid(const cog_read_options *opt, cog_labelgrid *g)
{
    /* In place, a run at a time: the classes (0 .. 64) fit every storage. */
    enum { RUN = 4096 };
    int32_t run[RUN];
    size_t n = cog_labelgrid_voxels(g);
    for (size_t at = 0; at < n; at += RUN) {
        size_t m = n - at < RUN ? n - at : RUN;
        cog_labelgrid_get_run(g, at, m, run);
        for (size_t i = 0; i < m; i++)
            run[i] = cog_threshold_label(opt, (double)run[i]);
        cog_labelgrid_store_run(g, at, m, run);
    }
    g->type = COG_SAMPLE_U8;
}

/* ---- samples to labels ---------------------------------------------------- */

static double sample_value(const uint8_t *p, cog_value_type t)
{
    switch (t) {
    case COG_VALUE_U8: return p[0];
    case COG_VALUE_I8: return (int8_t)p[0];
    case COG_VALUE_U16: { uint16_t v; memcpy(&v, p, 2); return v; }
    case COG_VALUE_I16: { int16_t v; memcpy(&v, p, 2); return v; }
    case COG_VALUE_U32: { uint32_t v; memcpy(&v, p, 4); return v; }
    case COG_VALUE_I32: { int32_t v; memcpy(&v, p, 4); return v; }
    case COG_VALUE_F32: { float v; memcpy(&v, p, 4); return v; }
    case COG_VALUE_F64: { double v; memcpy(&v, p, 8); return v; }
    }
    return 0;
}

static cog_sample_type type_for_range(int32_t lo, int32_t hi)
{
    if (lo >= 0)
        return hi <= UINT8_MAX ? COG_SAMPLE_U8 : hi <= UINT16_MAX ? COG_SAMPLE_U16 : COG_SAMPLE_U32;
    if (lo >= INT8_MIN && hi <= INT8_MAX)
        return COG_SAMPLE_I8;
    if (lo >= INT16_MIN && hi <= INT16_MAX)
        return COG_SAMPLE_I16;
    return COG_SAMPLE_I32;
}

cog_status cog_volume_to_grid(cog_context *ctx, const char *path, const cog_volume_header *h,
                              const void *samples, const cog_read_options *opt, cog_labelgrid **out)
{
    *out = NULL;
    cog_status st = cog_volume_check(ctx, path, h);
    if (st != COG_OK)
        return st;
    int world[3], sign[3];
    int64_t dims[3];
    for (int d = 0; d < 3; d++) {
        axis_direction(h->axis[d], &world[d], &sign[d]);
        dims[world[d]] = h->n[d];
    }
    const bool floating = h->type == COG_VALUE_F32 || h->type == COG_VALUE_F64;
    const bool scaled = h->slope != 1.0 || h->inter != 0.0;
    const bool thresholds = opt && opt->nthreshold > 0;
    /* Storage for what the labels can be: classes, the file's integers, or
     * int32 for rescaled or floating-point values (narrowed by analysis). */
    cog_sample_type storage = thresholds ? COG_SAMPLE_U8 : floating || scaled ? COG_SAMPLE_I32 : grid_type_of(h->type);
    /* Values (cog_read_values) go to *opt->values; the labels stay 0. */
    double *values = NULL;
    if (opt && opt->values) {
        storage = COG_SAMPLE_U8;
        values = cog_alloc_array(ctx, (size_t)dims[0] * (size_t)dims[1] * (size_t)dims[2], sizeof *values, false,
                                 "scalar image", &st);
        if (!values) {
            char inner[COG_MESSAGE_SIZE];
            if (ctx) {
                memcpy(inner, ctx->message, sizeof inner);
                cog_fail(ctx, st, "%s: %s", path, inner);
            }
            return st;
        }
    }
    cog_labelgrid *g = NULL;
    st = cog_labelgrid_create_typed(ctx, (int32_t)dims[0], (int32_t)dims[1], (int32_t)dims[2], storage, &g);
    if (st != COG_OK) {
        free(values);
        char inner[COG_MESSAGE_SIZE];
        if (ctx) {
            memcpy(inner, ctx->message, sizeof inner);
            cog_fail(ctx, st, "%s: %s", path, inner);
        }
        return st;
    }
    /* Destination strides of the file axes; a flipped axis starts at its far end. */
    const int64_t gstride[3] = {1, dims[0], dims[0] * dims[1]};
    int64_t step[3], start = 0;
    for (int d = 0; d < 3; d++) {
        int a = world[d];
        step[d] = sign[d] * gstride[a];
        if (sign[d] < 0)
            start += (h->n[d] - 1) * gstride[a];
        g->spacing[a] = h->spacing[d];
        g->origin[a] = h->origin[a];
    }
    /* The origin of the grid is the world position of its first voxel; with
     * a flipped axis that is the file's last voxel along it. Off-axis
     * components of the origin stay as the file gives them. */
    for (int d = 0; d < 3; d++)
        if (sign[d] < 0)
            g->origin[world[d]] -= (double)(h->n[d] - 1) * h->spacing[d];
    memcpy(g->unit, h->unit, sizeof g->unit);

    const size_t bs = cog_value_size(h->type);
    const uint8_t *src = samples;
    int32_t lo = INT32_MAX, hi = INT32_MIN;
    size_t index = 0;
    for (int64_t k = 0; k < h->n[2] && st == COG_OK; k++) {
        for (int64_t j = 0; j < h->n[1] && st == COG_OK; j++) {
            int64_t at = start + k * step[2] + j * step[1];
            for (int64_t i = 0; i < h->n[0]; i++, at += step[0], index++, src += bs) {
                double v = sample_value(src, h->type);
                if (scaled)
                    v = h->slope * v + h->inter;
                int32_t label;
                if (values) {
                    if (!isfinite(v)) {
                        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected finite values, found %g at sample %zu", path,
                                      v, index);
                        break;
                    }
                    values[at] = v;
                    continue;
                } else if (thresholds) {
                    if (isnan(v)) {
                        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected numbers to threshold, found NaN at sample %zu",
                                      path, index);
                        break;
                    }
                    label = cog_threshold_label(opt, v);
                } else if (!(v == floor(v)) || v < (double)INT32_MIN || v > (double)INT32_MAX) {
                    if (!floating && !scaled && h->type == COG_VALUE_U32)
                        st = cog_fail(ctx, COG_ERR_LIMIT, "%s: expected labels up to %d, found %.0f at sample %zu",
                                      path, INT32_MAX, v, index);
                    else
                        st = cog_fail(ctx, COG_ERR_FORMAT,
                                      "%s: expected integral label values, found %.9g at sample %zu of %s%s samples "
                                      "(use --threshold T or --thresholds T1,T2,... to turn intensities into labels)",
                                      path, v, index, scaled ? "rescaled " : "", cog_value_type_name(h->type));
                    break;
                } else {
                    label = (int32_t)v;
                }
                cog_labelgrid_store_run(g, (size_t)at, 1, &label);
                lo = label < lo ? label : lo;
                hi = label > hi ? label : hi;
            }
        }
    }
    if (st != COG_OK) {
        free(values);
        cog_labelgrid_free(g);
        return st;
    }
    if (values) {
        *opt->values = values;
        g->type = COG_SAMPLE_U8;
    } else if (thresholds)
        g->type = COG_SAMPLE_U8;
    else if (floating || scaled)
        g->type = type_for_range(lo, hi);
    else
        g->type = grid_type_of(h->type);
    *out = g;
    return COG_OK;
}
