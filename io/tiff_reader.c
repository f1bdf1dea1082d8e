/*
 * tiff_reader.c: multi-page TIFF label stacks through libtiff.
 *
 * The header of every page is read and checked against the first before any
 * pixel is decoded, so a stack with one odd page fails at once and cheaply.
 * Strips and tiles, 1/8/16/32-bit integers (and integral floats), every
 * codec libtiff was built with, classic and BigTIFF. Spacing comes from
 * X/YResolution + ResolutionUnit, or from ImageJ's ImageDescription
 * ("spacing=", "unit="), as Fiji writes it. libtiff's messages are caught per
 * file (TIFFOpenExt error handler) and single allocations are capped.
 */
#include "io_private.h"
#include "util_private.h"

#include <errno.h>
#include <math.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>

typedef struct tiff_handle {
    TIFF *tif;
    char error[512];    /* first message libtiff reported */
} tiff_handle;

static int on_error(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
    COG_PRINTF(4, 0);
static int on_error(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    (void)tif;
    (void)module;
    tiff_handle *h = user;
    if (!h->error[0])
        vsnprintf(h->error, sizeof h->error, fmt, ap);
    return 1;
}

static int on_warning(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    /* Unknown private tags (ImageJ, scanners) are common and harmless. */
    (void)tif;
    (void)user;
    (void)module;
    (void)fmt;
    (void)ap;
    return 1;
}

/* Checks that the file exists, is a regular non-empty file, then opens it. */
static cog_status tiff_open(cog_context *ctx, const char *path, tiff_handle *h)
{
    memset(h, 0, sizeof *h);
    struct stat sb;
    if (stat(path, &sb) != 0)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno));
    if (!S_ISREG(sb.st_mode))
        return cog_fail(ctx, COG_ERR_IO, "%s: expected a TIFF file, found a directory or special file", path);
    if (sb.st_size == 0)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a TIFF file, found an empty file", path);
    TIFFOpenOptions *o = TIFFOpenOptionsAlloc();
    if (!o)
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate TIFF options", path);
    TIFFOpenOptionsSetErrorHandlerExtR(o, on_error, h);
    TIFFOpenOptionsSetWarningHandlerExtR(o, on_warning, h);
    size_t cap = ctx && ctx->memory_limit ? ctx->memory_limit : (size_t)1 << 32;
    if (ctx && ctx->memory_budget && ctx->memory_budget < cap)
        cap = ctx->memory_budget;
    TIFFOpenOptionsSetMaxSingleMemAlloc(o, (tmsize_t)(cap > (size_t)INT64_MAX ? INT64_MAX : (int64_t)cap));
    /* 'm': no memory mapping, so a file truncated underneath cannot fault. */
    h->tif = TIFFOpenExt(path, "rm", o);
    TIFFOpenOptionsFree(o);
    if (!h->tif)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a TIFF file, found one libtiff cannot open (%s)",
                        path, h->error[0] ? h->error : "no TIFF header");
    return COG_OK;
}

static void tiff_close(tiff_handle *h)
{
    if (h->tif)
        TIFFClose(h->tif);
    h->tif = NULL;
}

typedef struct page_header {
    uint32_t w, h;
    uint16_t bps, spp, fmt, planar, compression;
    int tiled;
    uint64_t stored;     /* bytes of pixel data the strips or tiles hold */
} page_header;

static void read_page_header(TIFF *tif, page_header *p)
{
    memset(p, 0, sizeof *p);
    TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &p->w);
    TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &p->h);
    TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &p->bps);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &p->spp);
    TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &p->fmt);
    TIFFGetFieldDefaulted(tif, TIFFTAG_PLANARCONFIG, &p->planar);
    TIFFGetFieldDefaulted(tif, TIFFTAG_COMPRESSION, &p->compression);
    p->tiled = TIFFIsTiled(tif);
    uint32_t n = p->tiled ? TIFFNumberOfTiles(tif) : TIFFNumberOfStrips(tif);
    for (uint32_t i = 0; i < n && p->stored < UINT64_MAX / 2; i++)
        p->stored += TIFFGetStrileByteCount(tif, i);
}

/* The largest expansion of a codec (0: unknown): a page whose strips or
 * tiles hold too few bytes for its pixels is refused before the stack's
 * label grid is allocated. */
static double codec_ratio(uint16_t compression)
{
    switch (compression) {
    case COMPRESSION_NONE: return 1;
    case COMPRESSION_PACKBITS: return 64;     /* 2 bytes give a run of 128 */
    case COMPRESSION_ADOBE_DEFLATE:
    case COMPRESSION_DEFLATE: return 1032;    /* zlib's limit */
    case COMPRESSION_LZW: return 2731;        /* 12-bit codes of strings up to 4094 bytes */
    }
    return 0;
}

static const char *format_name(uint16_t fmt)
{
    switch (fmt) {
    case SAMPLEFORMAT_UINT: return "unsigned integer";
    case SAMPLEFORMAT_INT: return "signed integer";
    case SAMPLEFORMAT_IEEEFP: return "floating point";
    case SAMPLEFORMAT_COMPLEXINT: return "complex integer";
    case SAMPLEFORMAT_COMPLEXIEEEFP: return "complex floating point";
    }
    return "undefined";
}

/* Checks one page's header; describes it in *info when it is the first. */
static cog_status check_page(cog_context *ctx, const char *path, int32_t page, const page_header *p,
                             const page_header *first)
{
    if (p->w == 0 || p->h == 0)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: page %d: expected a positive image size, found %u x %u",
                        path, (int)page + 1, (unsigned)p->w, (unsigned)p->h);
    if (p->w > INT32_MAX || p->h > INT32_MAX)
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: page %d: expected at most %d pixels a side, found %u x %u",
                        path, (int)page + 1, INT32_MAX, (unsigned)p->w, (unsigned)p->h);
    if (!TIFFIsCODECConfigured(p->compression))
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: page %d: expected a compression libtiff supports, found scheme %u",
                        path, (int)page + 1, (unsigned)p->compression);
    bool integer = p->fmt == SAMPLEFORMAT_UINT || p->fmt == SAMPLEFORMAT_INT;
    bool ok_bits = integer ? (p->bps == 1 || p->bps == 8 || p->bps == 16 || p->bps == 32)
                           : (p->fmt == SAMPLEFORMAT_IEEEFP && (p->bps == 32 || p->bps == 64));
    if (!ok_bits || (p->bps == 1 && p->fmt != SAMPLEFORMAT_UINT))
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: page %d: expected 1/8/16/32-bit integer or 32/64-bit float samples, found %u-bit %s",
                        path, (int)page + 1, (unsigned)p->bps, format_name(p->fmt));
    if (p->spp != 1 && p->planar != PLANARCONFIG_CONTIG)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: page %d: expected interleaved samples, found %u planes (planar configuration 2)",
                        path, (int)page + 1, (unsigned)p->spp);
    double ratio = codec_ratio(p->compression);
    double need = (double)p->h * (double)(((uint64_t)p->w * p->spp * p->bps + 7) / 8);
    if (ratio > 0 && (double)p->stored * ratio + (ratio > 1 ? 64 : 0) < need)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: page %d: expected %.0f bytes of pixels (%u x %u), found %llu bytes stored, too few "
                        "to hold them (truncated file)",
                        path, (int)page + 1, need, (unsigned)p->w, (unsigned)p->h, (unsigned long long)p->stored);
    if (first && (p->w != first->w || p->h != first->h))
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: page %d is %u x %u, expected %u x %u like page 1",
                        path, (int)page + 1, (unsigned)p->w, (unsigned)p->h, (unsigned)first->w,
                        (unsigned)first->h);
    if (first && (p->bps != first->bps || p->fmt != first->fmt || p->spp != first->spp))
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: page %d has %u sample(s) of %u-bit %s, expected %u of %u-bit %s like page 1",
                        path, (int)page + 1, (unsigned)p->spp, (unsigned)p->bps, format_name(p->fmt),
                        (unsigned)first->spp, (unsigned)first->bps, format_name(first->fmt));
    return COG_OK;
}

/* "key=value" lookup in an ImageJ description; copies the value. */
static bool imagej_value(const char *desc, const char *key, char *val, size_t n)
{
    size_t kl = strlen(key);
    for (const char *line = desc; line && *line;) {
        const char *end = strchr(line, '\n');
        size_t len = end ? (size_t)(end - line) : strlen(line);
        if (len > kl && strncmp(line, key, kl) == 0 && line[kl] == '=') {
            size_t vl = len - kl - 1;
            if (vl >= n)
                vl = n - 1;
            memcpy(val, line + kl + 1, vl);
            val[vl] = 0;
            return true;
        }
        line = end ? end + 1 : NULL;
    }
    return false;
}

static void normalise_unit(const char *u, char out[16])
{
    /* Fiji writes "micron" or the micro sign (as UTF-8 or escaped). */
    if (strcmp(u, "micron") == 0 || strcmp(u, "um") == 0 || strcmp(u, "\xC2\xB5m") == 0 ||
        strcmp(u, "\\u00B5m") == 0 || strcmp(u, "microns") == 0)
        u = "micron";
    else if (strcmp(u, "pixel") == 0 || strcmp(u, "pixels") == 0)
        u = "";
    size_t n = strlen(u) < 15 ? strlen(u) : 15;
    memcpy(out, u, n);
    out[n] = 0;
}

static cog_status read_spacing(cog_context *ctx, const char *path, TIFF *tif, cog_image_info *info)
{
    float xr = 0, yr = 0;
    uint16_t unit = RESUNIT_NONE;
    bool has_res = TIFFGetField(tif, TIFFTAG_XRESOLUTION, &xr) && TIFFGetField(tif, TIFFTAG_YRESOLUTION, &yr);
    TIFFGetFieldDefaulted(tif, TIFFTAG_RESOLUTIONUNIT, &unit);
    char *desc = NULL;
    bool imagej = TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &desc) && desc &&
                  strncmp(desc, "ImageJ=", 7) == 0;
    double scale = 1.0;
    info->unit[0] = 0;
    if (imagej) {
        char v[64];
        if (imagej_value(desc, "unit", v, sizeof v))
            normalise_unit(v, info->unit);
        if (imagej_value(desc, "channels", v, sizeof v) && atoi(v) > 1)
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: expected a single-channel label stack, found an ImageJ hyperstack with %s channels",
                            path, v);
        if (imagej_value(desc, "frames", v, sizeof v) && atoi(v) > 1)
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: expected a single time point, found an ImageJ hyperstack with %s frames", path, v);
        if (imagej_value(desc, "spacing", v, sizeof v)) {
            char *end;
            double sz = strtod(v, &end);
            if (end == v || !isfinite(sz) || !(sz > 0))
                return cog_fail(ctx, COG_ERR_FORMAT,
                                "%s: expected a positive ImageJ slice spacing, found \"spacing=%s\"", path, v);
            info->spacing[2] = sz;
            info->have_spacing[2] = 1;
        }
    } else if (unit == RESUNIT_CENTIMETER) {
        scale = 10.0;
        snprintf(info->unit, sizeof info->unit, "mm");
    } else if (unit == RESUNIT_INCH) {
        scale = 25.4;
        snprintf(info->unit, sizeof info->unit, "mm");
    }
    if (has_res) {
        if (!isfinite(xr) || !isfinite(yr) || !(xr > 0) || !(yr > 0))
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: expected positive X/YResolution, found %g and %g (give --spacing)", path,
                            (double)xr, (double)yr);
        info->spacing[0] = scale / xr;
        info->spacing[1] = scale / yr;
        info->have_spacing[0] = info->have_spacing[1] = 1;
    }
    return COG_OK;
}

cog_status cog_tiff_info(cog_context *ctx, const char *path, cog_image_info *info)
{
    memset(info, 0, sizeof *info);
    tiff_handle h;
    cog_status st = tiff_open(ctx, path, &h);
    if (st != COG_OK)
        return st;
    page_header first, p;
    read_page_header(h.tif, &first);
    st = check_page(ctx, path, 0, &first, NULL);
    if (st == COG_OK)
        st = read_spacing(ctx, path, h.tif, info);
    int32_t pages = 1;
    while (st == COG_OK) {
        int r = TIFFReadDirectory(h.tif);
        if (!r) {
            if (h.error[0])
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected page %d to be readable, found a broken directory (%s)",
                              path, (int)pages + 1, h.error);
            break;
        }
        if (pages == INT32_MAX) {
            st = cog_fail(ctx, COG_ERR_LIMIT, "%s: more than %d pages", path, INT32_MAX);
            break;
        }
        read_page_header(h.tif, &p);
        st = check_page(ctx, path, pages, &p, &first);
        pages++;
    }
    tiff_close(&h);
    if (st != COG_OK)
        return st;
    info->w = (int32_t)first.w;
    info->h = (int32_t)first.h;
    info->pages = pages;
    info->channels = first.spp;
    info->bits = first.bps;
    if (first.fmt == SAMPLEFORMAT_IEEEFP) {
        info->kind = COG_PIXEL_FLOAT;
        info->type = COG_SAMPLE_I32;
    } else {
        bool s = first.fmt == SAMPLEFORMAT_INT;
        info->kind = COG_PIXEL_INT;
        info->type = first.bps <= 8 ? (s ? COG_SAMPLE_I8 : COG_SAMPLE_U8)
                   : first.bps == 16 ? (s ? COG_SAMPLE_I16 : COG_SAMPLE_U16)
                                     : (s ? COG_SAMPLE_I32 : COG_SAMPLE_U32);
    }
    return COG_OK;
}

cog_status cog_float_label(cog_context *ctx, const char *path, double v, size_t index, int32_t *out)
{
    if (!(v == floor(v)) || v < (double)INT32_MIN || v > (double)INT32_MAX)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected integral label values, found %g at sample %zu of a floating-point image "
                        "(use --threshold to turn intensities into labels)",
                        path, v, index);
    *out = (int32_t)v;
    return COG_OK;
}

/* Converts n samples of one row (already in host byte order) to labels. */
static cog_status convert_row(cog_context *ctx, const char *path, const cog_image_info *info,
                              const uint8_t *restrict src, int32_t *restrict dst, size_t n,
                              size_t first_index)
{
    switch (info->bits) {
    case 1:
        for (size_t i = 0; i < n; i++)
            dst[i] = (src[i >> 3] >> (7 - (i & 7))) & 1;
        return COG_OK;
    case 8:
        if (info->type == COG_SAMPLE_I8)
            for (size_t i = 0; i < n; i++)
                dst[i] = (int8_t)src[i];
        else
            for (size_t i = 0; i < n; i++)
                dst[i] = src[i];
        return COG_OK;
    case 16:
        if (info->type == COG_SAMPLE_I16) {
            for (size_t i = 0; i < n; i++) {
                int16_t v;
                memcpy(&v, src + 2 * i, 2);
                dst[i] = v;
            }
        } else {
            for (size_t i = 0; i < n; i++) {
                uint16_t v;
                memcpy(&v, src + 2 * i, 2);
                dst[i] = v;
            }
        }
        return COG_OK;
    case 32:
        if (info->kind == COG_PIXEL_FLOAT) {
            for (size_t i = 0; i < n; i++) {
                float v;
                memcpy(&v, src + 4 * i, 4);
                cog_status st = cog_float_label(ctx, path, v, first_index + i, &dst[i]);
                if (st != COG_OK)
                    return st;
            }
        } else if (info->type == COG_SAMPLE_U32) {
            for (size_t i = 0; i < n; i++) {
                uint32_t v;
                memcpy(&v, src + 4 * i, 4);
                if (v > INT32_MAX)
                    return cog_fail(ctx, COG_ERR_LIMIT,
                                    "%s: expected labels up to %d, found %u at sample %zu", path, INT32_MAX,
                                    (unsigned)v, first_index + i);
                dst[i] = (int32_t)v;
            }
        } else {
            memcpy(dst, src, 4 * n);
        }
        return COG_OK;
    case 64:
        for (size_t i = 0; i < n; i++) {
            double v;
            memcpy(&v, src + 8 * i, 8);
            cog_status st = cog_float_label(ctx, path, v, first_index + i, &dst[i]);
            if (st != COG_OK)
                return st;
        }
        return COG_OK;
    }
    return cog_fail(ctx, COG_ERR_INTERNAL, "%s: unexpected %d-bit samples", path, info->bits);
}

static size_t row_bytes(const cog_image_info *info, size_t w)
{
    return (w * (size_t)info->bits + 7) / 8;
}

/* Converts a row and stores it at voxel at of g. */
static cog_status store_row(cog_context *ctx, const char *path, const cog_image_info *info, const uint8_t *src,
                            int32_t *row, size_t n, cog_labelgrid *g, size_t at, size_t first_index)
{
    cog_status st = convert_row(ctx, path, info, src, row, n, first_index);
    if (st == COG_OK && !cog_labelgrid_store_run(g, at, n, row))
        st = cog_fail(ctx, COG_ERR_INTERNAL, "%s: a label outside the range of its %s samples", path,
                      cog_sample_type_name(info->type));
    return st;
}

/* Decodes the current page into the w*h voxels of g from dst; row holds
 * one converted row (w labels). */
static cog_status decode_page(cog_context *ctx, const char *path, tiff_handle *h, const cog_image_info *info,
                              int32_t page, uint8_t **buf, size_t *bufcap, int32_t *row, cog_labelgrid *g,
                              size_t dst)
{
    TIFF *tif = h->tif;
    size_t w = (size_t)info->w, hh = (size_t)info->h;
    size_t page_index = (size_t)page * w * hh;
    if (TIFFIsTiled(tif)) {
        uint32_t tw = 0, th = 0;
        TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw);
        TIFFGetField(tif, TIFFTAG_TILELENGTH, &th);
        tmsize_t ts = TIFFTileSize(tif);
        if (tw == 0 || th == 0 || ts <= 0)
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: page %d: expected a valid tile size, found %u x %u",
                            path, (int)page + 1, (unsigned)tw, (unsigned)th);
        cog_status st = cog_grow(ctx, (void **)buf, bufcap, (size_t)ts, 1, "TIFF tile buffer");
        if (st != COG_OK)
            return st;
        for (size_t y0 = 0; y0 < hh; y0 += th) {
            for (size_t x0 = 0; x0 < w; x0 += tw) {
                uint32_t tile = TIFFComputeTile(tif, (uint32_t)x0, (uint32_t)y0, 0, 0);
                if (TIFFReadEncodedTile(tif, tile, *buf, ts) < 0)
                    return cog_fail(ctx, COG_ERR_FORMAT, "%s: page %d: expected tile %u to decode, found %s",
                                    path, (int)page + 1, (unsigned)tile,
                                    h->error[0] ? h->error : "a decoding error");
                size_t nx = w - x0 < tw ? w - x0 : tw;
                size_t ny = hh - y0 < th ? hh - y0 : th;
                size_t tr = row_bytes(info, tw);
                for (size_t y = 0; y < ny; y++) {
                    size_t at = (y0 + y) * w + x0;
                    st = store_row(ctx, path, info, *buf + y * tr, row, nx, g, dst + at, page_index + at);
                    if (st != COG_OK)
                        return st;
                }
            }
        }
        return COG_OK;
    }
    uint32_t rps = 0;
    TIFFGetFieldDefaulted(tif, TIFFTAG_ROWSPERSTRIP, &rps);
    if (rps == 0 || rps > hh)
        rps = (uint32_t)hh;
    tmsize_t ss = TIFFStripSize(tif);
    if (ss <= 0)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: page %d: expected a valid strip size", path, (int)page + 1);
    cog_status st = cog_grow(ctx, (void **)buf, bufcap, (size_t)ss, 1, "TIFF strip buffer");
    if (st != COG_OK)
        return st;
    size_t rb = row_bytes(info, w);
    uint32_t nstrips = TIFFNumberOfStrips(tif);
    for (uint32_t s = 0; s < nstrips && (size_t)s * rps < hh; s++) {
        size_t y0 = (size_t)s * rps;
        size_t ny = hh - y0 < rps ? hh - y0 : rps;
        tmsize_t got = TIFFReadEncodedStrip(tif, s, *buf, (tmsize_t)(ny * rb));
        if (got < (tmsize_t)(ny * rb))
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: page %d: expected strip %u to hold %zu bytes, found %s", path, (int)page + 1,
                            (unsigned)s, ny * rb,
                            got < 0 ? (h->error[0] ? h->error : "a decoding error") : "fewer (truncated file)");
        for (size_t y = 0; y < ny; y++) {
            size_t at = (y0 + y) * w;
            st = store_row(ctx, path, info, *buf + y * rb, row, w, g, dst + at, page_index + at);
            if (st != COG_OK)
                return st;
        }
    }
    if ((size_t)nstrips * rps < hh)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: page %d: expected %zu rows in strips, found %zu", path,
                        (int)page + 1, hh, (size_t)nstrips * rps);
    return COG_OK;
}

typedef struct decode_job {
    const char *path;
    const cog_image_info *info;
    cog_labelgrid *g;
    size_t at;
    int32_t first, stride;   /* pages first, first+stride, ... */
    cog_context ctx;
    cog_status status;
    int32_t failed_page;
} decode_job;

static void *decode_pages(void *arg)
{
    decode_job *job = arg;
    job->status = COG_OK;
    job->failed_page = INT32_MAX;
    tiff_handle h;
    cog_status st = tiff_open(&job->ctx, job->path, &h);
    if (st != COG_OK) {
        job->status = st;
        job->failed_page = 0;
        return NULL;
    }
    uint8_t *buf = NULL;
    size_t cap = 0;
    size_t plane = (size_t)job->info->w * (size_t)job->info->h;
    int32_t *row = cog_alloc_array(&job->ctx, (size_t)job->info->w, sizeof *row, false, "TIFF row", &st);
    if (!row) {
        tiff_close(&h);
        job->status = st;
        job->failed_page = 0;
        return NULL;
    }
    for (int32_t p = 0; p < job->info->pages; p++) {
        if (p > 0 && !TIFFReadDirectory(h.tif)) {
            st = cog_fail(&job->ctx, COG_ERR_FORMAT, "%s: expected page %d to be readable, found %s", job->path,
                          (int)p + 1, h.error[0] ? h.error : "the directory chain ends early");
            job->failed_page = p;
            break;
        }
        if (p % job->stride != job->first)
            continue;
        st = decode_page(&job->ctx, job->path, &h, job->info, p, &buf, &cap, row, job->g,
                         job->at + (size_t)p * plane);
        if (st != COG_OK) {
            job->failed_page = p;
            break;
        }
    }
    free(buf);
    free(row);
    tiff_close(&h);
    job->status = st;
    return NULL;
}

cog_status cog_tiff_read_pages(cog_context *ctx, const char *path, const cog_image_info *info, int threads,
                               cog_labelgrid *g, size_t at)
{
    if (info->channels != 1)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected one sample per pixel (a grey or indexed label image), found %d",
                        path, info->channels);
    if (threads <= 0)
        threads = 2;
    if (threads > 16)
        threads = 16;
    if (threads > info->pages)
        threads = info->pages;
    decode_job jobs[16];
    pthread_t tid[16];
    int started = 0;
    for (int t = 0; t < threads; t++) {
        jobs[t] = (decode_job){.path = path, .info = info, .g = g, .at = at, .first = t, .stride = threads};
        cog_context_init(&jobs[t].ctx);
        if (ctx) {
            jobs[t].ctx.memory_limit = ctx->memory_limit;
            jobs[t].ctx.memory_budget = ctx->memory_budget;
        }
    }
    /* Job 0 runs on this thread; if a thread cannot start, fall back to one. */
    for (int t = 1; t < threads; t++) {
        if (pthread_create(&tid[t], NULL, decode_pages, &jobs[t]) != 0)
            break;
        started = t;
    }
    if (started + 1 < threads) {
        for (int t = 1; t <= started; t++)
            pthread_join(tid[t], NULL);
        jobs[0] = (decode_job){.path = path, .info = info, .g = g, .at = at, .first = 0, .stride = 1};
        cog_context_init(&jobs[0].ctx);
        decode_pages(&jobs[0]);
        started = 0;
        threads = 1;
    } else {
        decode_pages(&jobs[0]);
        for (int t = 1; t < threads; t++)
            pthread_join(tid[t], NULL);
    }
    /* Report the failure on the earliest page: the same message for any thread count. */
    int worst = -1;
    for (int t = 0; t < threads; t++)
        if (jobs[t].status != COG_OK && (worst < 0 || jobs[t].failed_page < jobs[worst].failed_page))
            worst = t;
    if (worst >= 0) {
        if (ctx)
            memcpy(ctx->message, jobs[worst].ctx.message, sizeof ctx->message);
        return jobs[worst].status;
    }
    return COG_OK;
}
