/*
 * image_write.h: writers of label images (libcogmesh-io): multi-page TIFF
 * stacks through libtiff with every layout the readers must accept (strips
 * and tiles, 8/16/32-bit signed and unsigned samples, deflate/LZW/PackBits,
 * BigTIFF, ImageJ description and resolution tags), folders of single-slice
 * images, 2D PNG/BMP/JPEG through OpenImageIO, and raw samples.
 *
 * Every writer writes to a temporary file in the target folder and renames
 * it over the target when complete, so a failed run leaves no partial file.
 * Label values are written as they are; a value that does not fit the
 * requested sample type fails with COG_ERR_ARG before anything is written.
 */
#ifndef COG_IMAGE_WRITE_H
#define COG_IMAGE_WRITE_H

#include "cogmesh.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef enum cog_tiff_compression {
    COG_TIFF_NONE = 0,
    COG_TIFF_DEFLATE,
    COG_TIFF_LZW,
    COG_TIFF_PACKBITS
} cog_tiff_compression;

typedef struct cog_tiff_write_options {
    int type_from_grid;         /* 1: write g->type and ignore `type` */
    cog_sample_type type;       /* sample type written when type_from_grid == 0 */
    cog_tiff_compression compression;
    int32_t tile;               /* 0 = strips, else square tiles of this size (multiple of 16) */
    int32_t rows_per_strip;     /* strips: 0 = libtiff's default */
    int bigtiff;                /* 1 = BigTIFF */
    int imagej;                 /* 1 = ImageJ description on page 0 ("ImageJ=1.54f\nimages=N\n
                                   slices=N\nunit=U\nspacing=SZ\n..."), X/YResolution = 1/sx,
                                   1/sy, ResolutionUnit NONE */
    int resolution;             /* imagej == 0: X/YResolution in pixels per cm from the
                                   spacing (unit "mm", "micron"/"um" or "" = mm),
                                   ResolutionUnit CENTIMETER */
    int predictor;              /* 1 = horizontal differencing (deflate and LZW only) */
    int big_endian;             /* 1 = big-endian ("MM") file, 0 = little-endian ("II") */
} cog_tiff_write_options;

/* Grid's type, deflate, strips of libtiff's default height, classic
 * little-endian TIFF, ImageJ description, no predictor. */
void cog_tiff_write_options_init(cog_tiff_write_options *o);

/* Writes one page per slice k (page k holds labels[nx*ny*k ...]). The
 * ImageJ unit is g->unit, except that "um" and UTF-8 "µm" are written as
 * Fiji's escaped "\u00B5m" and "" as "pixel". o == NULL means defaults. */
cog_status cog_write_tiff_stack(cog_context *ctx, const char *path, const cog_labelgrid *g,
                                const cog_tiff_write_options *o);

/* Creates dir (and accepts an existing one) and writes one 2D file per
 * slice: dir/slice_0000.ext, ... (zero_pad != 0) or dir/slice_0.ext, ...
 * (zero_pad == 0, to exercise natural sorting). ext "tif"/"tiff" goes through
 * libtiff (uncompressed strips, no ImageJ description); others through
 * OpenImageIO ("png": uint8/uint16, "bmp": uint8). */
cog_status cog_write_slice_folder(cog_context *ctx, const char *dir, const char *ext,
                                  const cog_labelgrid *g, cog_sample_type type, int zero_pad);

/* A w x h image of `channels` (1, 3 or 4) interleaved 8-bit samples, row
 * by row from the top; format from the extension (.png, .jpg, .bmp, ...). */
cog_status cog_write_image_rgb(cog_context *ctx, const char *path, int32_t w, int32_t h,
                               int channels, const uint8_t *pixels);

/* A 2D grid (nz == 1) as a grey image of uint8 or uint16 samples (by
 * extension; BMP is uint8 only). Row j of the image is j of the grid. */
cog_status cog_write_image_gray(cog_context *ctx, const char *path, const cog_labelgrid *g,
                                cog_sample_type type);

/* nx*ny*nz samples of `type`, i fastest, no header; big_endian selects the
 * byte order. */
cog_status cog_write_raw(cog_context *ctx, const char *path, const cog_labelgrid *g,
                         cog_sample_type type, int big_endian);

/* ------------------------------------------------------------------------ */
/* Shared by the writers (raw_writer.c).                                      */

/* Fails with COG_ERR_ARG unless every label of g fits `type`. */
cog_status cog_check_labels_fit(cog_context *ctx, const char *path, const cog_labelgrid *g,
                                cog_sample_type type);

/* Creates an empty temporary file next to path ("path.partXXXXXX", mode
 * 0666 less the umask) and returns its name in tmp (tmp_size bytes) and a
 * descriptor open for reading and writing (libtiff reads back) in *fd. */
cog_status cog_temp_create(cog_context *ctx, const char *path, char *tmp, size_t tmp_size, int *fd);

/* Renames tmp over path; on failure removes tmp. */
cog_status cog_temp_commit(cog_context *ctx, const char *tmp, const char *path);

#ifdef __cplusplus
}
#endif
#endif
