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
/* Decodes all pages of a grey TIFF into the voxels at, at+1, ... of g
 * (w*h*pages of them, in storage that holds info->type), using up to
 * `threads` decoder threads. */
cog_status cog_tiff_read_pages(cog_context *ctx, const char *path, const cog_image_info *info,
                               int threads, cog_labelgrid *g, size_t at);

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

/* Refuses, before any pixel is read (COG_ERR_LIMIT, one sentence naming
 * path and the memory needed), an input of nx*ny*nz voxels of sample type
 * t whose reading and meshing would need more than ctx->memory_budget,
 * with extra bytes the reader holds while it fills the grid. */
cog_status cog_check_read_memory(cog_context *ctx, const char *path, int64_t nx, int64_t ny, int64_t nz,
                                 cog_sample_type t, size_t extra);

/* Natural order of file names: digit runs compare as numbers
 * ("slice_2" < "slice_10"); ties fall back to strcmp. */
int cog_natural_compare(const char *a, const char *b);


/* ---- volumes with a header (NIfTI, MetaImage, NRRD, INR) ----------------- */

/* Sample types a volume file may hold. */
typedef enum cog_value_type {
    COG_VALUE_U8 = 0,
    COG_VALUE_I8,
    COG_VALUE_U16,
    COG_VALUE_I16,
    COG_VALUE_U32,
    COG_VALUE_I32,
    COG_VALUE_F32,
    COG_VALUE_F64
} cog_value_type;

/* Bytes per sample; "uint8", ..., "float32", "float64". */
size_t cog_value_size(cog_value_type t);
const char *cog_value_type_name(cog_value_type t);

/* What a volume header says, in the file's own axis order: sample (i,j,k)
 * at byte offset ((k*n[1] + j)*n[0] + i) * size of the sample data, placed
 * at world position origin + i*spacing[0]*axis[0] + j*spacing[1]*axis[1] +
 * k*spacing[2]*axis[2]. axis[d] is the unit direction of file axis d.
 * Values are slope * sample + inter. */
typedef struct cog_volume_header {
    int64_t n[3];
    cog_value_type type;
    int big_endian;          /* byte order of the samples in the file */
    double spacing[3];
    double origin[3];
    double axis[3][3];
    double slope, inter;
    char unit[16];
} cog_volume_header;

/* Identity axes, spacing 1, origin 0, slope 1, inter 0, n = 1. */
void cog_volume_header_init(cog_volume_header *h);

/* Checks a header before any pixel is read: positive dimensions whose
 * product fits the index range and the sample buffer, positive finite
 * spacing, finite origin, axes that are a signed permutation of x, y, z
 * (each axis within 1e-4 of a coordinate direction; an oblique orientation
 * is refused), a finite non-zero slope; a float volume (or one scaled to
 * non-integers) without thresholds is accepted here and refused sample by
 * sample unless its values are integral. */
cog_status cog_volume_check(cog_context *ctx, const char *path, const cog_volume_header *h);

/* Bytes of the sample data (cog_volume_check makes it fit size_t). */
size_t cog_volume_bytes(const cog_volume_header *h);

/* How the samples are stored in the file. */
typedef enum cog_volume_encoding {
    COG_ENCODING_RAW = 0,   /* as they are */
    COG_ENCODING_DEFLATE,   /* zlib or gzip */
    COG_ENCODING_TEXT       /* numbers in ASCII */
} cog_volume_encoding;

/* Checks, before anything is allocated for them, that `avail` bytes of a
 * file can hold the samples h describes: at least their size when raw, a
 * 1032th of it when deflated (zlib's largest ratio), two bytes a sample as
 * text. COG_ERR_FORMAT with a sentence naming path otherwise. */
cog_status cog_volume_fits(cog_context *ctx, const char *path, const cog_volume_header *h, long long avail,
                           cog_volume_encoding enc);

/* Turns the samples (host byte order, file axis order) into a new label
 * grid on the axis-aligned world grid: file axes are permuted and flipped
 * so that grid axis d runs along +world axis d, the origin is the world
 * position of the voxel with the smallest coordinates. Each value becomes
 * a label through opt's thresholds if any, else it must be an integer (in
 * int32 range; floats integral). The grid's type is the file's integer
 * type, or the smallest unsigned type holding the labels of thresholds or
 * of integral floats. */
cog_status cog_volume_to_grid(cog_context *ctx, const char *path, const cog_volume_header *h,
                              const void *samples, const cog_read_options *opt, cog_labelgrid **out);

/* Reverses the bytes of n samples of `size` bytes in place. */
void cog_swap_bytes(void *data, size_t n, size_t size);
/* 1 on a big-endian host. */
int cog_host_big_endian(void);

/* Reads a NIfTI (.nii, .nii.gz), MetaImage (.mha, .mhd) or NRRD (.nrrd,
 * .nhdr) volume through VTK (vtk_reader.cpp). */
typedef enum cog_medical_format {
    COG_MEDICAL_NIFTI = 0,
    COG_MEDICAL_META,
    COG_MEDICAL_NRRD
} cog_medical_format;
/* A .vtu or .vtk unstructured grid as an input mesh (vtk_reader.cpp), with
 * the contract of cog_read_mesh; out is zeroed first and its arrays are
 * malloc'ed (released by cog_mesh_input_free). */
cog_status cog_vtk_read_mesh(cog_context *ctx, const char *path, const char *label_array, cog_mesh_input *out);
cog_status cog_vtk_read_volume(cog_context *ctx, const char *path, cog_medical_format fmt,
                               const cog_read_options *opt, cog_labelgrid **out);

/* Text headers of MetaImage and NRRD files (meta_header.c), read before
 * VTK sees the file: the volume header, the byte offset of the samples in
 * data_path (the file itself, or the detached data file) and whether they
 * are compressed. */
typedef struct cog_text_header {
    cog_volume_header vol;
    char data_path[4096];
    long long data_offset;   /* -1: unknown (the samples end the file) */
    int compressed;          /* 1: zlib/gzip encoded */
    int ascii;               /* 1: NRRD ascii encoding */
} cog_text_header;
cog_status cog_meta_header_read(cog_context *ctx, const char *path, cog_text_header *h);
cog_status cog_nrrd_header_read(cog_context *ctx, const char *path, cog_text_header *h);
/* The same, but a leading non-spatial axis (the layers of a 3D Slicer
 * segmentation, kinds "list") may hold up to 65536 values per voxel; their
 * number goes to *layers (1 without such an axis), and the data size check
 * counts them. */
cog_status cog_nrrd_header_read_layers(cog_context *ctx, const char *path, cog_text_header *h, int64_t *layers);

/* What a NRRD header says beyond the volume (seg_nrrd.c): the space (its
 * world frame) and the segments of a 3D Slicer segmentation
 * (SegmentN_ID, _Name, _LabelValue, _Layer key/value pairs; N from 0 up
 * while SegmentN_ID is there; LabelValue 1 and Layer N where they are
 * missing, as Slicer reads its older files). */
typedef struct cog_nrrd_segment {
    int32_t layer, value;
    char name[COG_LABEL_NAME_MAX + 1];   /* "" if the header has no SegmentN_Name */
} cog_nrrd_segment;
typedef struct cog_nrrd_meta {
    char space[64];                      /* "" without a space field */
    int32_t nsegment;
    cog_nrrd_segment *segment;           /* [nsegment], malloc'ed */
} cog_nrrd_meta;
cog_status cog_nrrd_meta_read(cog_context *ctx, const char *path, cog_nrrd_meta *m);
void cog_nrrd_meta_free(cog_nrrd_meta *m);
/* A multi-layer 3D Slicer segmentation (layers > 1, already checked by
 * cog_nrrd_header_read_layers into th) read without VTK and combined into
 * one label image: each voxel gets the label of the segment whose layer
 * holds its label value there. Labels are the segments' label values when
 * those are distinct, else the segments' numbers 1, 2, ... in file order
 * (said in note[note_size]). A voxel in two segments fails unless
 * opt->flatten_layers (then the later segment wins). */
cog_status cog_seg_layers_read(cog_context *ctx, const char *path, const cog_text_header *th, int64_t layers,
                               const cog_nrrd_meta *meta, const cog_read_options *opt, cog_labelgrid **out,
                               char *note, size_t note_size);

/* The world frame of a volume file from its header (world_frame.c), into
 * meta->frame and meta->frame_source (see cog_image_meta). */
void cog_nifti_frame(const char *path, cog_image_meta *meta);
void cog_nrrd_frame(const char *space, cog_image_meta *meta);

/* Checks a NIfTI-1 header (nifti_header.c) before VTK reads the file:
 * size 348 in either byte order, magic "n+1", dim[0] 1..7 and positive
 * dimensions, bitpix matching a known datatype, finite pixdim, vox_offset
 * a whole number of at least 352. */
cog_status cog_nifti_header_check(cog_context *ctx, const char *path);

/* CGAL's INR format (inr_reader.c), plain or gzip-compressed. */
cog_status cog_inr_read(cog_context *ctx, const char *path, const cog_read_options *opt,
                        cog_labelgrid **out);

/* ---- thresholds (volume_convert.c) ---------------------------------------- */

/* Checks opt's thresholds: at most COG_READ_MAX_THRESHOLDS, finite,
 * strictly ascending; the message names the input. */
cog_status cog_thresholds_check(cog_context *ctx, const char *input, const cog_read_options *opt);
/* Number of thresholds <= v (v not NaN). */
int32_t cog_threshold_label(const cog_read_options *opt, double v);
/* Replaces the labels of an integer grid by their threshold classes and
 * sets its type. */
void cog_threshold_grid(const cog_read_options *opt, cog_labelgrid *g);

/* Grey float (or integer) images through OpenImageIO as values, classed by
 * opt's thresholds into dst[w*h*pages]: the `pages` subimages of a TIFF
 * stack, or one 2D image (float_reader.cpp). */
cog_status cog_oiio_read_thresholded(cog_context *ctx, const char *path, const cog_image_info *info,
                                     const cog_read_options *opt, int32_t *dst);

/* Grey float images through OpenImageIO as values (cog_read_values): the
 * `pages` subimages into dst[w*h*pages] as they are stored. */
cog_status cog_oiio_read_values(cog_context *ctx, const char *path, const cog_image_info *info, double *dst);

#ifdef __cplusplus
}
#endif
#endif
