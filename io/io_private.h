/*
 * io_private.h: what the readers of libcogmesh-io share. Each format reader
 * first describes a file (cog_image_info) from its header alone, so that a
 * stack can be checked whole before any pixel is decoded.
 */
#ifndef COG_IO_PRIVATE_H
#define COG_IO_PRIVATE_H

#include "cogmesh_io.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum cog_pixel_kind {
    COG_PIXEL_INT = 0,   /* integer samples of cog_sample_type */
    COG_PIXEL_FLOAT      /* floating point: accepted only if every value is integral */
} cog_pixel_kind;

typedef struct cog_image_info {
    int32_t w, h, pages;
    int channels;            /* 1 grey, 3 RGB, 4 RGBA (2: grey + alpha) */
    cog_pixel_kind kind;
    cog_sample_type type;    /* for COG_PIXEL_INT */
    int bits;                /* bits per sample */
    int have_spacing[3];
    double spacing[3];
    char unit[16];
} cog_image_info;

/* TIFF (libtiff): every page's header is checked against the first. */
cog_status cog_tiff_info(cog_context *ctx, const char *path, cog_image_info *info);
/* Decodes all pages of a grey TIFF into dst[w*h*pages] as int32 labels,
 * using up to `threads` decoder threads. */
cog_status cog_tiff_read_pages(cog_context *ctx, const char *path, const cog_image_info *info,
                               int threads, int32_t *dst);

/* Other image formats (OpenImageIO), single page. */
cog_status cog_oiio_info(cog_context *ctx, const char *path, cog_image_info *info);
/* Grey (channels 1 or 2): labels into dst[w*h]. */
cog_status cog_oiio_read_grey(cog_context *ctx, const char *path, const cog_image_info *info,
                              int32_t *dst);
/* Colour: 8-bit RGB triples into dst[3*w*h]. */
cog_status cog_oiio_read_rgb(cog_context *ctx, const char *path, const cog_image_info *info,
                             uint8_t *dst);

/* Converts a float sample to a label; fails unless it is integral and in
 * int32 range. */
cog_status cog_float_label(cog_context *ctx, const char *path, double v, size_t index, int32_t *out);

/* Natural order of file names: digit runs compare as numbers
 * ("slice_2" < "slice_10"); ties fall back to strcmp. */
int cog_natural_compare(const char *a, const char *b);

#ifdef __cplusplus
}
#endif
#endif
