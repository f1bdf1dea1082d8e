/*
 * tiff_writer.c: multi-page TIFF stacks of label slices through libtiff,
 * in every layout a reader meets in practice: strips or tiles, 8/16/32-bit
 * signed or unsigned samples, no/deflate/LZW/PackBits compression with or
 * without the horizontal predictor, classic or BigTIFF, either byte order,
 * and the spacing either as an ImageJ (Fiji) description with resolution
 * tags or as plain resolution tags in pixels per centimetre.
 *
 * libtiff's messages go to per-file handlers (TIFFOpenExt), never to the
 * process-wide ones, so concurrent writers do not interfere and nothing is
 * printed; the first error becomes part of the one failure sentence.
 */
#define _POSIX_C_SOURCE 200809L
#include "image_write.h"

#include "util_private.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

void cog_tiff_write_options_init(cog_tiff_write_options *o)
{
    memset(o, 0, sizeof *o);
    o->type_from_grid = 1;
    o->type = COG_SAMPLE_U8;
    o->compression = COG_TIFF_DEFLATE;
    o->imagej = 1;
}

typedef struct tiff_log {
    char msg[512];
} tiff_log;

COG_PRINTF(4, 0)
static int on_error(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    (void)tif;
    tiff_log *log = user;
    if (log->msg[0] == '\0') {
        char text[400];
        vsnprintf(text, sizeof text, fmt, ap);
        snprintf(log->msg, sizeof log->msg, "%s%s%s", module ? module : "", module ? ": " : "", text);
    }
    return 1;
}

static int on_warning(TIFF *tif, void *user, const char *module, const char *fmt, va_list ap)
{
    (void)tif;
    (void)user;
    (void)module;
    (void)fmt;
    (void)ap;
    return 1;
}

static int sample_bytes(cog_sample_type t)
{
    switch (t) {
    case COG_SAMPLE_U8:
    case COG_SAMPLE_I8: return 1;
    case COG_SAMPLE_U16:
    case COG_SAMPLE_I16: return 2;
    case COG_SAMPLE_U32:
    case COG_SAMPLE_I32: return 4;
    }
    return 0;
}

static int sample_signed(cog_sample_type t)
{
    return t == COG_SAMPLE_I8 || t == COG_SAMPLE_I16 || t == COG_SAMPLE_I32;
}

/* Stores n labels as native-order samples of type t. */
static void pack(uint8_t *dst, const int32_t *src, size_t n, cog_sample_type t)
{
    switch (sample_bytes(t)) {
    case 1:
        for (size_t i = 0; i < n; i++)
            dst[i] = (uint8_t)(uint32_t)src[i];
        break;
    case 2:
        for (size_t i = 0; i < n; i++) {
            uint16_t v = (uint16_t)(uint32_t)src[i];
            memcpy(dst + 2 * i, &v, 2);
        }
        break;
    default:
        memcpy(dst, src, 4 * n);
        break;
    }
}

/* Pixels per centimetre for one voxel of size s in unit; 0 if the unit
 * has no metric meaning. */
static double per_cm(const char *unit, double s)
{
    if (unit[0] == '\0' || strcmp(unit, "mm") == 0)
        return 10.0 / s;
    if (strcmp(unit, "micron") == 0 || strcmp(unit, "um") == 0 || strcmp(unit, "\xC2\xB5m") == 0 ||
        strcmp(unit, "\xCE\xBCm") == 0)
        return 1e4 / s;
    if (strcmp(unit, "nm") == 0)
        return 1e7 / s;
    if (strcmp(unit, "cm") == 0)
        return 1.0 / s;
    if (strcmp(unit, "m") == 0)
        return 0.01 / s;
    return 0;
}

/* Fiji writes micrometres as "micron" or as the escaped "\u00B5m". */
static const char *imagej_unit(const char *unit)
{
    if (strcmp(unit, "um") == 0 || strcmp(unit, "\xC2\xB5m") == 0 || strcmp(unit, "\xCE\xBCm") == 0)
        return "\\u00B5m";
    return unit;
}

static void imagej_description(char *d, size_t size, const cog_labelgrid *g)
{
    size_t n = cog_labelgrid_voxels(g);
    int32_t mn = 0, mx = 0;
    for (size_t i = 0; i < n; i++) {
        int32_t v = cog_labelgrid_get(g, i);
        if (i == 0 || v < mn)
            mn = v;
        if (i == 0 || v > mx)
            mx = v;
    }
    int len = snprintf(d, size, "ImageJ=1.54f\n");
    if (g->nz > 1)
        len += snprintf(d + len, size - (size_t)len, "images=%d\nslices=%d\n", (int)g->nz, (int)g->nz);
    if (g->unit[0])
        len += snprintf(d + len, size - (size_t)len, "unit=%s\n", imagej_unit(g->unit));
    if (g->nz > 1)
        len += snprintf(d + len, size - (size_t)len, "spacing=%.17g\nloop=false\n", g->spacing[2]);
    for (int a = 0; a < 3; a++)
        if (g->origin[a] != 0)
            len += snprintf(d + len, size - (size_t)len, "%corigin=%.17g\n", "xyz"[a],
                            -g->origin[a] / g->spacing[a]);
    snprintf(d + len, size - (size_t)len, "min=%d.0\nmax=%d.0\n", (int)mn, (int)mx);
}

static cog_status check_options(cog_context *ctx, const char *path, const cog_tiff_write_options *o)
{
    if (o->tile < 0 || o->tile % 16 != 0)
        return cog_fail(ctx, COG_ERR_ARG, "%s: the tile size must be 0 (strips) or a positive multiple of 16, found %d",
                        path, (int)o->tile);
    if (o->rows_per_strip < 0)
        return cog_fail(ctx, COG_ERR_ARG, "%s: rows per strip must be 0 (default) or positive, found %d", path,
                        (int)o->rows_per_strip);
    if ((unsigned)o->compression > COG_TIFF_PACKBITS)
        return cog_fail(ctx, COG_ERR_ARG, "%s: unknown TIFF compression %d", path, (int)o->compression);
    if (o->predictor && o->compression != COG_TIFF_DEFLATE && o->compression != COG_TIFF_LZW)
        return cog_fail(ctx, COG_ERR_ARG, "%s: the predictor needs deflate or LZW compression", path);
    return COG_OK;
}

static int set_page_tags(TIFF *tif, const cog_labelgrid *g, const cog_tiff_write_options *o,
                         cog_sample_type type, int32_t k, const char *description)
{
    static const uint16_t codes[] = {COMPRESSION_NONE, COMPRESSION_ADOBE_DEFLATE, COMPRESSION_LZW,
                                     COMPRESSION_PACKBITS};
    int ok = 1;
    ok &= TIFFSetField(tif, TIFFTAG_SUBFILETYPE, (uint32_t)0);
    ok &= TIFFSetField(tif, TIFFTAG_IMAGEWIDTH, (uint32_t)g->nx);
    ok &= TIFFSetField(tif, TIFFTAG_IMAGELENGTH, (uint32_t)g->ny);
    ok &= TIFFSetField(tif, TIFFTAG_BITSPERSAMPLE, (uint16_t)(8 * sample_bytes(type)));
    ok &= TIFFSetField(tif, TIFFTAG_SAMPLESPERPIXEL, (uint16_t)1);
    ok &= TIFFSetField(tif, TIFFTAG_SAMPLEFORMAT,
                       (uint16_t)(sample_signed(type) ? SAMPLEFORMAT_INT : SAMPLEFORMAT_UINT));
    ok &= TIFFSetField(tif, TIFFTAG_PHOTOMETRIC, (uint16_t)PHOTOMETRIC_MINISBLACK);
    ok &= TIFFSetField(tif, TIFFTAG_PLANARCONFIG, (uint16_t)PLANARCONFIG_CONTIG);
    ok &= TIFFSetField(tif, TIFFTAG_COMPRESSION, codes[o->compression]);
    if (o->predictor)
        ok &= TIFFSetField(tif, TIFFTAG_PREDICTOR, (uint16_t)PREDICTOR_HORIZONTAL);
    ok &= TIFFSetField(tif, TIFFTAG_SOFTWARE, "cogmesh " COG_VERSION_STRING);
    if (g->nz > 1)
        ok &= TIFFSetField(tif, TIFFTAG_PAGENUMBER, (uint16_t)k, (uint16_t)g->nz);
    if (o->imagej) {
        ok &= TIFFSetField(tif, TIFFTAG_XRESOLUTION, 1.0 / g->spacing[0]);
        ok &= TIFFSetField(tif, TIFFTAG_YRESOLUTION, 1.0 / g->spacing[1]);
        ok &= TIFFSetField(tif, TIFFTAG_RESOLUTIONUNIT, (uint16_t)RESUNIT_NONE);
        if (k == 0)
            ok &= TIFFSetField(tif, TIFFTAG_IMAGEDESCRIPTION, description);
    } else if (o->resolution) {
        ok &= TIFFSetField(tif, TIFFTAG_XRESOLUTION, per_cm(g->unit, g->spacing[0]));
        ok &= TIFFSetField(tif, TIFFTAG_YRESOLUTION, per_cm(g->unit, g->spacing[1]));
        ok &= TIFFSetField(tif, TIFFTAG_RESOLUTIONUNIT, (uint16_t)RESUNIT_CENTIMETER);
    }
    if (o->tile) {
        ok &= TIFFSetField(tif, TIFFTAG_TILEWIDTH, (uint32_t)o->tile);
        ok &= TIFFSetField(tif, TIFFTAG_TILELENGTH, (uint32_t)o->tile);
    } else {
        uint32_t rps = o->rows_per_strip > 0 ? (uint32_t)o->rows_per_strip : TIFFDefaultStripSize(tif, 0);
        if (rps > (uint32_t)g->ny)
            rps = (uint32_t)g->ny;
        ok &= TIFFSetField(tif, TIFFTAG_ROWSPERSTRIP, rps);
    }
    return ok;
}

/* Page k from the label values of slice[nx*ny] (scratch for them). */
static int write_page(TIFF *tif, const cog_labelgrid *g, const cog_tiff_write_options *o,
                      cog_sample_type type, int32_t k, uint8_t *buf, int32_t *slice)
{
    size_t nx = (size_t)g->nx, ny = (size_t)g->ny, bytes = (size_t)sample_bytes(type);
    cog_labelgrid_get_run(g, nx * ny * (size_t)k, nx * ny, slice);
    if (o->tile) {
        size_t t = (size_t)o->tile;
        for (size_t ty = 0; ty < ny; ty += t) {
            for (size_t tx = 0; tx < nx; tx += t) {
                memset(buf, 0, t * t * bytes);
                size_t w = nx - tx < t ? nx - tx : t, h = ny - ty < t ? ny - ty : t;
                for (size_t r = 0; r < h; r++)
                    pack(buf + r * t * bytes, slice + (ty + r) * nx + tx, w, type);
                uint32_t tile = TIFFComputeTile(tif, (uint32_t)tx, (uint32_t)ty, 0, 0);
                if (TIFFWriteEncodedTile(tif, tile, buf, (tmsize_t)(t * t * bytes)) < 0)
                    return 0;
            }
        }
        return 1;
    }
    uint32_t rps = 0;
    TIFFGetField(tif, TIFFTAG_ROWSPERSTRIP, &rps);
    if (rps == 0)
        return 0;
    for (size_t y = 0, s = 0; y < ny; y += rps, s++) {
        size_t h = ny - y < rps ? ny - y : rps;
        pack(buf, slice + y * nx, h * nx, type);
        if (TIFFWriteEncodedStrip(tif, (uint32_t)s, buf, (tmsize_t)(h * nx * bytes)) < 0)
            return 0;
    }
    return 1;
}

cog_status cog_write_tiff_stack(cog_context *ctx, const char *path, const cog_labelgrid *g,
                                const cog_tiff_write_options *opt)
{
    cog_tiff_write_options defaults;
    cog_tiff_write_options_init(&defaults);
    const cog_tiff_write_options *o = opt ? opt : &defaults;
    cog_status st = check_options(ctx, path, o);
    if (st != COG_OK)
        return st;
    cog_sample_type type = o->type_from_grid ? g->type : o->type;
    st = cog_check_labels_fit(ctx, path, g, type);
    if (st != COG_OK)
        return st;
    if (!o->imagej && o->resolution && per_cm(g->unit, g->spacing[0]) == 0)
        return cog_fail(ctx, COG_ERR_ARG, "%s: the unit \"%s\" cannot be expressed as pixels per centimetre", path,
                        g->unit);

    size_t bytes = (size_t)sample_bytes(type), nbuf;
    if (o->tile)
        nbuf = (size_t)o->tile * (size_t)o->tile;
    else if (!cog_mul_size((size_t)g->nx, (size_t)g->ny, &nbuf))
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: a slice of %d x %d samples overflows", path, (int)g->nx,
                        (int)g->ny);
    uint8_t *buf = cog_alloc_array(ctx, nbuf, bytes, false, "TIFF writer buffer", &st);
    if (!buf)
        return st;
    int32_t *slice = cog_alloc_array(ctx, (size_t)g->nx * (size_t)g->ny, sizeof *slice, false, "TIFF writer buffer",
                                     &st);
    if (!slice) {
        free(buf);
        return st;
    }
    char *description = NULL;
    if (o->imagej) {
        description = cog_alloc_array(ctx, 1024, 1, true, "ImageJ description", &st);
        if (!description) {
            free(buf);
            free(slice);
            return st;
        }
        imagej_description(description, 1024, g);
    }

    char tmp[4096];
    int fd = -1;
    st = cog_temp_create(ctx, path, tmp, sizeof tmp, &fd);
    if (st != COG_OK) {
        free(buf);
        free(slice);
        free(description);
        return st;
    }
    tiff_log log = {{0}};
    TIFFOpenOptions *oo = TIFFOpenOptionsAlloc();
    TIFF *tif = NULL;
    if (oo) {
        TIFFOpenOptionsSetErrorHandlerExtR(oo, on_error, &log);
        TIFFOpenOptionsSetWarningHandlerExtR(oo, on_warning, &log);
        char mode[4] = {'w', o->big_endian ? 'b' : 'l', o->bigtiff ? '8' : '\0', '\0'};
        tif = TIFFFdOpenExt(fd, tmp, mode, oo);
        TIFFOpenOptionsFree(oo);
    }
    if (!tif) {
        close(fd);
        remove(tmp);
        free(buf);
        free(slice);
        free(description);
        return cog_fail(ctx, COG_ERR_IO, "%s: libtiff cannot open the temporary file %s for writing%s%s", path,
                        tmp, log.msg[0] ? ": " : "", log.msg);
    }
    for (int32_t k = 0; k < g->nz; k++) {
        if (!set_page_tags(tif, g, o, type, k, description) || !write_page(tif, g, o, type, k, buf, slice) ||
            !TIFFWriteDirectory(tif)) {
            st = cog_fail(ctx, COG_ERR_IO, "%s: writing page %d of %d failed: %s", path, (int)k, (int)g->nz,
                          log.msg[0] ? log.msg : "libtiff gave no reason");
            break;
        }
    }
    TIFFClose(tif);
    free(buf);
    free(slice);
    free(description);
    if (st == COG_OK && log.msg[0])
        st = cog_fail(ctx, COG_ERR_IO, "%s: libtiff reported: %s", path, log.msg);
    if (st != COG_OK) {
        remove(tmp);
        return st;
    }
    return cog_temp_commit(ctx, tmp, path);
}

cog_status cog_write_slice_folder(cog_context *ctx, const char *dir, const char *ext,
                                  const cog_labelgrid *g, cog_sample_type type, int zero_pad)
{
    if (!ext || !ext[0] || strchr(ext, '/') || strlen(ext) > 8)
        return cog_fail(ctx, COG_ERR_ARG, "%s: expected a file extension such as \"tif\" or \"png\" for the slices, found \"%s\"",
                        dir, ext ? ext : "(null)");
    if (mkdir(dir, 0777) != 0 && errno != EEXIST)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot create the folder: %s", dir, strerror(errno));
    struct stat sb;
    if (stat(dir, &sb) != 0 || !S_ISDIR(sb.st_mode))
        return cog_fail(ctx, COG_ERR_IO, "%s: exists and is not a folder", dir);
    int tiff = strcmp(ext, "tif") == 0 || strcmp(ext, "tiff") == 0 || strcmp(ext, "TIF") == 0 ||
               strcmp(ext, "TIFF") == 0;
    cog_tiff_write_options o;
    cog_tiff_write_options_init(&o);
    o.type_from_grid = 0;
    o.type = type;
    o.compression = COG_TIFF_NONE;
    o.imagej = 0;
    o.resolution = 1;
    if (per_cm(g->unit, g->spacing[0]) == 0)
        o.resolution = 0;
    size_t dlen = strlen(dir);
    const char *sep = dlen && dir[dlen - 1] == '/' ? "" : "/";
    for (int32_t k = 0; k < g->nz; k++) {
        /* A one-slice view of the grid: same spacing and unit, no summary. */
        cog_labelgrid view = *g;
        view.nz = 1;
        view.codes = (char *)g->codes + (size_t)g->nx * (size_t)g->ny * (size_t)k * (size_t)g->code_bytes;
        /* label_value stays: indexed codes are read through it. */
        view.label_voxels = NULL;
        view.nface = 0;
        view.face_label = NULL;
        char path[4096];
        int len = zero_pad ? snprintf(path, sizeof path, "%s%sslice_%04d.%s", dir, sep, (int)k, ext)
                           : snprintf(path, sizeof path, "%s%sslice_%d.%s", dir, sep, (int)k, ext);
        if (len < 0 || (size_t)len >= sizeof path)
            return cog_fail(ctx, COG_ERR_ARG, "%s: the folder name is too long", dir);
        cog_status st = tiff ? cog_write_tiff_stack(ctx, path, &view, &o) : cog_write_image_gray(ctx, path, &view, type);
        if (st != COG_OK)
            return st;
    }
    return COG_OK;
}
