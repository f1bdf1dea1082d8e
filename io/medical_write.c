/*
 * medical_write.c: NIfTI-1, MetaImage, NRRD and INR writers (see
 * medical_write.h). Headers are composed byte by byte (NIfTI's 348-byte
 * binary header, the text headers of the others) so that tests control
 * every field; gzip and zlib streams come from zlib.
 */
#define _POSIX_C_SOURCE 200809L
#include "medical_write.h"

#include "image_write.h"
#include "util_private.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>
#include <zlib.h>

void cog_volume_write_options_init(cog_volume_write_options *o)
{
    memset(o, 0, sizeof *o);
    o->type = COG_VOLUME_U8;
    o->gzip = -1;
}

static bool ends_with(const char *s, const char *suffix)
{
    size_t n = strlen(s), m = strlen(suffix);
    return n >= m && strcasecmp(s + n - m, suffix) == 0;
}

cog_volume_format cog_volume_format_from_path(const char *path, int *gzip)
{
    int gz = ends_with(path, ".nii.gz") || ends_with(path, ".inr.gz");
    if (gzip)
        *gzip = gz;
    if (ends_with(path, ".nii") || ends_with(path, ".nii.gz"))
        return COG_VOLUME_NIFTI;
    if (ends_with(path, ".mha") || ends_with(path, ".mhd"))
        return COG_VOLUME_META;
    if (ends_with(path, ".nrrd") || ends_with(path, ".nhdr"))
        return COG_VOLUME_NRRD;
    if (ends_with(path, ".inr") || ends_with(path, ".inr.gz"))
        return COG_VOLUME_INR;
    return COG_VOLUME_NONE;
}

static size_t sample_size(cog_volume_sample t)
{
    static const size_t sz[] = {1, 1, 2, 2, 4, 4, 4, 8};
    return (unsigned)t < 8 ? sz[t] : 0;
}

static void put_le_be(uint8_t *dst, const void *src, size_t n, int big_endian)
{
    const uint8_t *s = src;
    int host_big = 0;
    {
        const uint16_t one = 1;
        uint8_t b;
        memcpy(&b, &one, 1);
        host_big = b == 0;
    }
    for (size_t i = 0; i < n; i++)
        dst[i] = s[host_big == big_endian ? i : n - 1 - i];
}

/* One sample in the file's type and byte order. */
static bool encode(uint8_t *dst, double v, cog_volume_sample t, int big_endian)
{
    static const double lo[] = {0, INT8_MIN, 0, INT16_MIN, 0, INT32_MIN};
    static const double hi[] = {UINT8_MAX, INT8_MAX, UINT16_MAX, INT16_MAX, UINT32_MAX, INT32_MAX};
    if (t <= COG_VOLUME_I32) {
        v = nearbyint(v);
        if (!(v >= lo[t] && v <= hi[t]))
            return false;
    }
    switch (t) {
    case COG_VOLUME_U8: dst[0] = (uint8_t)v; return true;
    case COG_VOLUME_I8: { int8_t x = (int8_t)v; memcpy(dst, &x, 1); return true; }
    case COG_VOLUME_U16: { uint16_t x = (uint16_t)v; put_le_be(dst, &x, 2, big_endian); return true; }
    case COG_VOLUME_I16: { int16_t x = (int16_t)v; put_le_be(dst, &x, 2, big_endian); return true; }
    case COG_VOLUME_U32: { uint32_t x = (uint32_t)v; put_le_be(dst, &x, 4, big_endian); return true; }
    case COG_VOLUME_I32: { int32_t x = (int32_t)v; put_le_be(dst, &x, 4, big_endian); return true; }
    case COG_VOLUME_F32: { float x = (float)v; put_le_be(dst, &x, 4, big_endian); return true; }
    case COG_VOLUME_F64: put_le_be(dst, &v, 8, big_endian); return true;
    }
    return false;
}

/* The file layout of a grid: dims, spacing and origin along the file's
 * axes, and where each file sample comes from in the grid. */
typedef struct layout {
    int32_t n[3];
    double spacing[3], origin[3], axis[3][3];
    int64_t start, step[3];   /* grid index of file sample (i,j,k) = start + i*step0 + ... */
} layout;

static void make_layout(const cog_labelgrid *g, const cog_volume_write_options *o, layout *L)
{
    bool identity = true;
    for (int a = 0; a < 3; a++)
        for (int c = 0; c < 3; c++)
            identity = identity && o->axis[a][c] == 0;
    const int32_t gn[3] = {g->nx, g->ny, g->nz};
    const int64_t gstride[3] = {1, g->nx, (int64_t)g->nx * g->ny};
    memcpy(L->origin, g->origin, sizeof L->origin);
    L->start = 0;
    int world[3] = {0, 1, 2}, sign[3] = {1, 1, 1};
    bool perm = true;
    if (!identity) {
        int used = 0;
        for (int d = 0; d < 3; d++) {
            int nz = 0;
            for (int c = 0; c < 3; c++)
                if (o->axis[d][c] != 0) {
                    nz++;
                    world[d] = c;
                    sign[d] = o->axis[d][c] > 0 ? 1 : -1;
                }
            perm = perm && nz == 1 && !(used & (1 << world[d]));
            used |= 1 << world[d];
        }
    }
    for (int d = 0; d < 3; d++) {
        if (!perm) {
            world[d] = d;
            sign[d] = 1;
        }
        int a = world[d];
        L->n[d] = gn[a];
        L->spacing[d] = g->spacing[a];
        L->step[d] = sign[d] * gstride[a];
        if (sign[d] < 0) {
            L->start += (int64_t)(gn[a] - 1) * gstride[a];
            L->origin[a] += (double)(gn[a] - 1) * g->spacing[a];
        }
        for (int c = 0; c < 3; c++)
            L->axis[d][c] = identity ? (c == d) : o->axis[d][c];
        double len = sqrt(L->axis[d][0] * L->axis[d][0] + L->axis[d][1] * L->axis[d][1] + L->axis[d][2] * L->axis[d][2]);
        for (int c = 0; c < 3; c++)
            L->axis[d][c] /= len;
    }
}

/* The samples in file order, type and byte order. */
static uint8_t *encode_samples(cog_context *ctx, const char *path, const cog_labelgrid *g, const float *values,
                               const layout *L, const cog_volume_write_options *o, size_t *bytes, cog_status *st)
{
    size_t n = cog_labelgrid_voxels(g), bs = sample_size(o->type);
    if (bs == 0) {
        *st = cog_fail(ctx, COG_ERR_ARG, "%s: sample type %d is unknown", path, (int)o->type);
        return NULL;
    }
    uint8_t *buf = cog_alloc_array(ctx, n, bs, false, "volume samples", st);
    if (!buf)
        return NULL;
    uint8_t *p = buf;
    for (int32_t k = 0; k < L->n[2]; k++)
        for (int32_t j = 0; j < L->n[1]; j++) {
            int64_t at = L->start + k * L->step[2] + j * L->step[1];
            for (int32_t i = 0; i < L->n[0]; i++, at += L->step[0], p += bs) {
                double v = values ? (double)values[at] : (double)cog_labelgrid_get(g, (size_t)at);
                if (!encode(p, v, o->type, o->big_endian)) {
                    *st = cog_fail(ctx, COG_ERR_ARG, "%s: value %g at voxel %lld does not fit the sample type", path, v,
                                   (long long)at);
                    free(buf);
                    return NULL;
                }
            }
        }
    *bytes = n * bs;
    return buf;
}

/* ---- output through a temporary file -------------------------------------- */

typedef struct sink {
    char tmp[4096];
    int fd;
    gzFile gz;       /* whole-file gzip, else NULL */
    cog_status st;
} sink;

static cog_status sink_open(cog_context *ctx, const char *path, int gzip, sink *s)
{
    memset(s, 0, sizeof *s);
    s->fd = -1;
    cog_status st = cog_temp_create(ctx, path, s->tmp, sizeof s->tmp, &s->fd);
    if (st != COG_OK)
        return st;
    if (gzip) {
        s->gz = gzdopen(s->fd, "wb6");
        if (!s->gz) {
            close(s->fd);
            remove(s->tmp);
            return cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot start the gzip stream", path);
        }
    }
    return COG_OK;
}

static void sink_write(cog_context *ctx, sink *s, const void *data, size_t n)
{
    if (s->st != COG_OK)
        return;
    const uint8_t *p = data;
    while (n > 0) {
        size_t chunk = n < (1u << 30) ? n : (1u << 30);
        long long w = s->gz ? (long long)gzwrite(s->gz, p, (unsigned)chunk) : (long long)write(s->fd, p, chunk);
        if (w <= 0) {
            s->st = cog_fail(ctx, COG_ERR_IO, "%s: writing failed: %s", s->tmp, strerror(errno ? errno : EIO));
            return;
        }
        p += w;
        n -= (size_t)w;
    }
}

/* Data in gzip format after a plain header (NRRD's gzip encoding). */
static void sink_write_gzip(cog_context *ctx, sink *s, const void *data, size_t n)
{
    if (s->st != COG_OK)
        return;
    int fd2 = dup(s->fd);
    gzFile gz = fd2 >= 0 ? gzdopen(fd2, "ab6") : NULL;
    if (!gz) {
        if (fd2 >= 0)
            close(fd2);
        s->st = cog_fail(ctx, COG_ERR_IO, "%s: cannot start the gzip stream", s->tmp);
        return;
    }
    lseek(s->fd, 0, SEEK_END);
    s->gz = gz;
    sink_write(ctx, s, data, n);
    s->gz = NULL;
    if (gzclose(gz) != Z_OK && s->st == COG_OK)
        s->st = cog_fail(ctx, COG_ERR_IO, "%s: finishing the gzip stream failed", s->tmp);
}

static cog_status sink_close(cog_context *ctx, const char *path, sink *s)
{
    if (s->gz) {
        if (gzclose(s->gz) != Z_OK && s->st == COG_OK)
            s->st = cog_fail(ctx, COG_ERR_IO, "%s: finishing the gzip stream failed", s->tmp);
    } else if (close(s->fd) != 0 && s->st == COG_OK) {
        s->st = cog_fail(ctx, COG_ERR_IO, "%s: closing failed: %s", s->tmp, strerror(errno));
    }
    if (s->st != COG_OK) {
        remove(s->tmp);
        return s->st;
    }
    return cog_temp_commit(ctx, s->tmp, path);
}

/* ---- NIfTI-1 -------------------------------------------------------------- */

static void put16(uint8_t *h, size_t at, int v, int be)
{
    int16_t x = (int16_t)v;
    put_le_be(h + at, &x, 2, be);
}

static void put32(uint8_t *h, size_t at, int32_t v, int be)
{
    put_le_be(h + at, &v, 4, be);
}

static void putf(uint8_t *h, size_t at, double v, int be)
{
    float x = (float)v;
    put_le_be(h + at, &x, 4, be);
}

/* Quaternion (b, c, d) and qfac of the rotation whose columns are the axes. */
static void quaternion(const double ax[3][3], double q[3], double *qfac)
{
    double R[3][3];
    for (int r = 0; r < 3; r++)
        for (int c = 0; c < 3; c++)
            R[r][c] = ax[c][r];
    double det = R[0][0] * (R[1][1] * R[2][2] - R[1][2] * R[2][1]) - R[0][1] * (R[1][0] * R[2][2] - R[1][2] * R[2][0]) +
                 R[0][2] * (R[1][0] * R[2][1] - R[1][1] * R[2][0]);
    *qfac = 1;
    if (det < 0) {
        *qfac = -1;
        for (int r = 0; r < 3; r++)
            R[r][2] = -R[r][2];
    }
    double a, b, c, d, tr = R[0][0] + R[1][1] + R[2][2];
    if (tr > 0) {
        double s = 2 * sqrt(tr + 1);
        a = s / 4, b = (R[2][1] - R[1][2]) / s, c = (R[0][2] - R[2][0]) / s, d = (R[1][0] - R[0][1]) / s;
    } else if (R[0][0] > R[1][1] && R[0][0] > R[2][2]) {
        double s = 2 * sqrt(1 + R[0][0] - R[1][1] - R[2][2]);
        b = s / 4, a = (R[2][1] - R[1][2]) / s, c = (R[0][1] + R[1][0]) / s, d = (R[0][2] + R[2][0]) / s;
    } else if (R[1][1] > R[2][2]) {
        double s = 2 * sqrt(1 + R[1][1] - R[0][0] - R[2][2]);
        c = s / 4, a = (R[0][2] - R[2][0]) / s, b = (R[0][1] + R[1][0]) / s, d = (R[1][2] + R[2][1]) / s;
    } else {
        double s = 2 * sqrt(1 + R[2][2] - R[0][0] - R[1][1]);
        d = s / 4, a = (R[1][0] - R[0][1]) / s, b = (R[0][2] + R[2][0]) / s, c = (R[1][2] + R[2][1]) / s;
    }
    if (a < 0)
        b = -b, c = -c, d = -d;
    q[0] = b;
    q[1] = c;
    q[2] = d;
}

static void nifti_header(uint8_t h[352], const cog_labelgrid *g, const layout *L, const cog_volume_write_options *o)
{
    static const int codes[] = {2, 256, 512, 4, 768, 8, 16, 64};
    int be = o->big_endian;
    memset(h, 0, 352);
    put32(h, 0, 348, be);
    h[38] = 'r';
    put16(h, 40, g->nz > 1 ? 3 : 2, be);
    for (int d = 0; d < 3; d++)
        put16(h, 42 + 2 * d, L->n[d], be);
    for (int d = 3; d < 7; d++)
        put16(h, 42 + 2 * d, 1, be);
    put16(h, 70, codes[o->type], be);
    put16(h, 72, (int)(8 * sample_size(o->type)), be);
    double q[3], qfac;
    quaternion(L->axis, q, &qfac);
    putf(h, 76, qfac, be);
    for (int d = 0; d < 3; d++)
        putf(h, 80 + 4 * d, L->spacing[d], be);
    putf(h, 108, 352, be);
    putf(h, 112, o->nifti_slope, be);
    putf(h, 116, o->nifti_inter, be);
    /* xyzt_units: millimetres unless the grid says microns. */
    h[123] = (char)(strcmp(g->unit, "micron") == 0 || strcmp(g->unit, "um") == 0 ? 3 : 2);
    snprintf((char *)h + 148, 80, "cogmesh-synth");
    bool qform = o->nifti_form == 0 || o->nifti_form == 1;
    bool sform = o->nifti_form == 0 || o->nifti_form == 2;
    put16(h, 252, qform ? 1 : 0, be);
    put16(h, 254, sform ? 1 : 0, be);
    if (qform) {
        for (int c = 0; c < 3; c++) {
            putf(h, 256 + 4 * c, q[c], be);
            putf(h, 268 + 4 * c, L->origin[c], be);
        }
    }
    if (sform)
        for (int r = 0; r < 3; r++) {
            for (int c = 0; c < 3; c++)
                putf(h, 280 + 16 * r + 4 * c, L->axis[c][r] * L->spacing[c], be);
            putf(h, 280 + 16 * r + 12, L->origin[r], be);
        }
    memcpy(h + 344, "n+1", 4);
}

/* ---- text headers --------------------------------------------------------- */

typedef struct text {
    char buf[4096];
    size_t n;
} text;

static void addf(text *t, const char *fmt, ...) COG_PRINTF(2, 3);

#include <stdarg.h>
static void addf(text *t, const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    int w = vsnprintf(t->buf + t->n, sizeof t->buf - t->n, fmt, ap);
    va_end(ap);
    if (w > 0)
        t->n = t->n + (size_t)w < sizeof t->buf ? t->n + (size_t)w : sizeof t->buf - 1;
}

static const char *base_name(const char *p)
{
    const char *s = strrchr(p, '/');
    return s ? s + 1 : p;
}

/* path with its extension replaced by ".raw". */
static cog_status raw_name(cog_context *ctx, const char *path, char *out, size_t n)
{
    const char *dot = strrchr(base_name(path), '.');
    size_t stem = dot ? (size_t)(dot - path) : strlen(path);
    if (stem + 5 > n)
        return cog_fail(ctx, COG_ERR_ARG, "%s: the path is too long", path);
    memcpy(out, path, stem);
    memcpy(out + stem, ".raw", 5);
    return COG_OK;
}

static cog_status write_raw_file(cog_context *ctx, const char *path, const uint8_t *data, size_t bytes)
{
    sink s;
    cog_status st = sink_open(ctx, path, 0, &s);
    if (st != COG_OK)
        return st;
    sink_write(ctx, &s, data, bytes);
    return sink_close(ctx, path, &s);
}

static void meta_header(text *t, const cog_labelgrid *g, const layout *L, const cog_volume_write_options *o,
                        size_t compressed, const char *data_file)
{
    static const char *const types[] = {"MET_UCHAR", "MET_CHAR", "MET_USHORT", "MET_SHORT",
                                        "MET_UINT", "MET_INT", "MET_FLOAT", "MET_DOUBLE"};
    int nd = g->nz > 1 ? 3 : 2;
    addf(t, "ObjectType = Image\nNDims = %d\nBinaryData = True\nBinaryDataByteOrderMSB = %s\n", nd,
         o->big_endian ? "True" : "False");
    addf(t, "CompressedData = %s\n", compressed ? "True" : "False");
    if (compressed)
        addf(t, "CompressedDataSize = %zu\n", compressed);
    addf(t, "TransformMatrix =");
    for (int a = 0; a < nd; a++)
        for (int c = 0; c < nd; c++)
            addf(t, " %.17g", L->axis[a][c]);
    addf(t, "\nOffset =");
    for (int d = 0; d < nd; d++)
        addf(t, " %.17g", L->origin[d]);
    addf(t, "\nElementSpacing =");
    for (int d = 0; d < nd; d++)
        addf(t, " %.17g", L->spacing[d]);
    addf(t, "\nDimSize =");
    for (int d = 0; d < nd; d++)
        addf(t, " %d", (int)L->n[d]);
    addf(t, "\nElementType = %s\nElementDataFile = %s\n", types[o->type], data_file);
}

static void nrrd_header(text *t, const cog_labelgrid *g, const layout *L, const cog_volume_write_options *o,
                        const char *data_file)
{
    static const char *const types[] = {"uint8", "int8", "uint16", "int16", "uint32", "int32", "float", "double"};
    int nd = g->nz > 1 ? 3 : 2;
    addf(t, "NRRD0004\n# written by cogmesh-synth\ntype: %s\ndimension: %d\nspace dimension: %d\nsizes:", types[o->type],
         nd, nd);
    for (int d = 0; d < nd; d++)
        addf(t, " %d", (int)L->n[d]);
    addf(t, "\nspace directions:");
    for (int a = 0; a < nd; a++) {
        addf(t, " (");
        for (int c = 0; c < nd; c++)
            addf(t, "%s%.17g", c ? "," : "", L->axis[a][c] * L->spacing[a]);
        addf(t, ")");
    }
    addf(t, "\nspace origin: (");
    for (int c = 0; c < nd; c++)
        addf(t, "%s%.17g", c ? "," : "", L->origin[c]);
    addf(t, ")\n");
    if (g->unit[0]) {
        addf(t, "space units:");
        for (int c = 0; c < nd; c++)
            addf(t, " \"%s\"", g->unit);
        addf(t, "\n");
    }
    if (sample_size(o->type) > 1)
        addf(t, "endian: %s\n", o->big_endian ? "big" : "little");
    addf(t, "encoding: %s\n", o->gzip == 1 ? "gzip" : "raw");
    if (data_file)
        addf(t, "data file: %s\n", data_file);
    else
        addf(t, "\n");
}

static void inr_header(text *t, const layout *L, const cog_volume_write_options *o)
{
    bool flt = o->type == COG_VOLUME_F32 || o->type == COG_VOLUME_F64;
    bool sgn = o->type == COG_VOLUME_I8 || o->type == COG_VOLUME_I16 || o->type == COG_VOLUME_I32;
    addf(t, "#INRIMAGE-4#{\nXDIM=%d\nYDIM=%d\nZDIM=%d\nVDIM=1\nTYPE=%s\nPIXSIZE=%d bits\n", (int)L->n[0],
         (int)L->n[1], (int)L->n[2], flt ? "float" : sgn ? "signed fixed" : "unsigned fixed",
         (int)(8 * sample_size(o->type)));
    if (!flt)
        addf(t, "SCALE=2**0\n");
    addf(t, "CPU=%s\nVX=%.17g\nVY=%.17g\nVZ=%.17g\n", o->big_endian ? "sun" : "decm", L->spacing[0], L->spacing[1],
         L->spacing[2]);
    for (int d = 0; d < 3; d++)
        if (L->origin[d] != 0)
            addf(t, "T%c=%.17g\n", "XYZ"[d], L->origin[d]);
    /* Newlines up to 4 bytes before a block end, then the closing mark. */
    size_t pos = t->n % 256;
    if (pos > 252) {
        while (t->n % 256)
            addf(t, "\n");
        pos = 0;
    }
    for (; pos < 252; pos++)
        addf(t, "\n");
    addf(t, "##}\n");
}

cog_status cog_write_volume(cog_context *ctx, const char *path, const cog_labelgrid *g, const float *values,
                            const cog_volume_write_options *o)
{
    int path_gz = 0;
    cog_volume_format fmt = o->format != COG_VOLUME_NONE ? o->format : cog_volume_format_from_path(path, &path_gz);
    if (fmt == COG_VOLUME_NONE)
        return cog_fail(ctx, COG_ERR_ARG,
                        "%s: expected .nii, .nii.gz, .mha, .mhd, .nrrd, .nhdr, .inr or .inr.gz, found another name",
                        path);
    cog_volume_write_options opt = *o;
    if (opt.gzip < 0)
        opt.gzip = path_gz;
    if (ends_with(path, ".mhd") || ends_with(path, ".nhdr"))
        opt.detached = 1;
    layout L;
    make_layout(g, &opt, &L);
    if (fmt == COG_VOLUME_INR)
        for (int d = 0; d < 3; d++)
            for (int c = 0; c < 3; c++)
                if (L.axis[d][c] != (c == d))
                    return cog_fail(ctx, COG_ERR_ARG, "%s: INR holds axis-aligned volumes only", path);
    cog_status st;
    size_t bytes = 0;
    uint8_t *data = encode_samples(ctx, path, g, values, &L, &opt, &bytes, &st);
    if (!data)
        return st;
    sink s;
    text t = {.n = 0};
    char raw[4096];
    st = COG_OK;
    switch (fmt) {
    case COG_VOLUME_NIFTI: {
        uint8_t h[352];
        nifti_header(h, g, &L, &opt);
        st = sink_open(ctx, path, opt.gzip, &s);
        if (st == COG_OK) {
            sink_write(ctx, &s, h, sizeof h);
            sink_write(ctx, &s, data, bytes);
            st = sink_close(ctx, path, &s);
        }
        break;
    }
    case COG_VOLUME_META: {
        uint8_t *z = NULL;
        size_t zn = 0;
        if (opt.gzip == 1) {
            uLongf cap = compressBound((uLong)bytes);
            z = cog_alloc_array(ctx, cap, 1, false, "compressed samples", &st);
            if (z && compress2(z, &cap, data, (uLong)bytes, 6) != Z_OK)
                st = cog_fail(ctx, COG_ERR_NOMEM, "%s: compressing the samples failed", path);
            zn = cap;
        }
        if (st == COG_OK && opt.detached)
            st = raw_name(ctx, path, raw, sizeof raw);
        if (st == COG_OK) {
            meta_header(&t, g, &L, &opt, zn, opt.detached ? base_name(raw) : "LOCAL");
            if (opt.detached)
                st = write_raw_file(ctx, raw, z ? z : data, z ? zn : bytes);
        }
        if (st == COG_OK)
            st = sink_open(ctx, path, 0, &s);
        if (st == COG_OK) {
            sink_write(ctx, &s, t.buf, t.n);
            if (!opt.detached)
                sink_write(ctx, &s, z ? z : data, z ? zn : bytes);
            st = sink_close(ctx, path, &s);
        }
        free(z);
        break;
    }
    case COG_VOLUME_NRRD:
        if (opt.detached) {
            st = raw_name(ctx, path, raw, sizeof raw);
            opt.gzip = 0;
            if (st == COG_OK)
                st = write_raw_file(ctx, raw, data, bytes);
        }
        if (st == COG_OK) {
            nrrd_header(&t, g, &L, &opt, opt.detached ? base_name(raw) : NULL);
            st = sink_open(ctx, path, 0, &s);
        }
        if (st == COG_OK) {
            sink_write(ctx, &s, t.buf, t.n);
            if (!opt.detached) {
                if (opt.gzip == 1)
                    sink_write_gzip(ctx, &s, data, bytes);
                else
                    sink_write(ctx, &s, data, bytes);
            }
            st = sink_close(ctx, path, &s);
        }
        break;
    case COG_VOLUME_INR:
        inr_header(&t, &L, &opt);
        st = sink_open(ctx, path, opt.gzip, &s);
        if (st == COG_OK) {
            sink_write(ctx, &s, t.buf, t.n);
            sink_write(ctx, &s, data, bytes);
            st = sink_close(ctx, path, &s);
        }
        break;
    case COG_VOLUME_NONE:
        break;
    }
    free(data);
    return st;
}
