/*
 * cogmesh_io.h: libcogmesh-io, reading label images into a cog_labelgrid.
 *
 * One entry point, cog_read_labels, recognises the input:
 *  - a directory, or a pattern with * ? [ : a stack of single-page slices
 *    (TIFF through libtiff; PNG, JPEG, BMP, ... through OpenImageIO),
 *    ordered by the number in the name (natural sort), sizes checked equal;
 *  - .tif/.tiff/.btf: a (multi-page) TIFF stack through libtiff;
 *  - .nii/.nii.gz (NIfTI-1), .mha/.mhd (MetaImage), .nrrd/.nhdr (NRRD):
 *    volumes through VTK with spacing and origin from the header; their
 *    orientation is mapped onto the axis-aligned world grid (axes permuted
 *    and flipped so that grid axes run along +x, +y, +z of the file's world
 *    frame: RAS for NIfTI, the file's space for MetaImage and NRRD); an
 *    oblique orientation is refused;
 *  - .inr/.inr.gz: CGAL's INR volumes (VX/VY/VZ spacing, TX/TY/TZ origin);
 *  - raw samples when opt->raw_dims is set (any extension);
 *  - anything else: a 2D image through OpenImageIO. Grey values are labels;
 *    colour images map to labels through opt->palette_path, or without a
 *    palette by enumerating the colours present in ascending #rrggbb order
 *    (an RGB image whose pixels are all grey is read as grey values).
 * Extensions are matched without regard to case.
 * Thresholds (opt->nthreshold > 0) turn intensities (CT, MRI) into labels in
 * every grey reader: the label of value v is the number of thresholds <= v
 * (0 .. nthreshold); floating-point images are accepted only with them, or
 * when every value is integral.
 * Every header is checked before pixels are read, also against
 * ctx->memory_budget when it is set: an input whose voxels (in the storage
 * of their sample type) and voxel geometry would need more is refused
 * with COG_ERR_LIMIT and a sentence giving the memory needed, before any
 * allocation for it. The result is analysed
 * (cog_labelgrid_analyze) and its spacing/origin checked. On failure *out is
 * NULL and ctx->message names the file, what was expected and what was found.
 */
#ifndef COGMESH_IO_H
#define COGMESH_IO_H

#include "cogmesh.h"
#include "mesh_write.h"

#ifdef __cplusplus
extern "C" {
#endif

#define COG_READ_MAX_THRESHOLDS 64

typedef struct cog_read_options {
    int have_spacing;           /* 1: spacing[] overrides the file's */
    double spacing[3];
    int have_origin;            /* 1: origin[] overrides the file's */
    double origin[3];
    const char *palette_path;   /* palette file for colour images, or NULL */
    int palette_nearest;        /* 1: map unknown colours to the nearest entry */
    int32_t raw_dims[3];        /* all > 0: read the input as raw samples */
    cog_sample_type raw_type;
    int raw_big_endian;
    size_t raw_header;          /* bytes to skip at the start of a raw file */
    int threads;                /* decoder threads for TIFF stacks; 0 = auto */
    int skip_analysis;          /* 1: leave the summary empty (callers that
                                   call cog_labelgrid_analyze themselves) */
    int32_t nthreshold;         /* 0: values are labels; else thresholds */
    double threshold[COG_READ_MAX_THRESHOLDS]; /* [nthreshold], finite, strictly ascending */
} cog_read_options;

void cog_read_options_init(cog_read_options *o);

cog_status cog_read_labels(cog_context *ctx, const char *input, const cog_read_options *opt,
                           cog_labelgrid **out);

/* Reads a palette file: one entry a line, "#rrggbb LABEL [name]". Blank
 * lines and comment lines (a '#' not followed by a hex digit, e.g. "# ...")
 * are skipped. Colours must be distinct. Free with cog_palette_free. */
cog_status cog_palette_read(cog_context *ctx, const char *path, cog_palette *pal);

/* ---- mesh writers -------------------------------------------------------- */

/* Writes m as a VTK XML unstructured grid (binary, zlib): the volume cells,
 * then the boundary facets, with cell arrays "label", "label_beyond", "face"
 * and "dimension", and the face table as field data "face_labels". Written
 * under a temporary name in the target folder and renamed when complete. */
cog_status cog_write_vtu(cog_context *ctx, const char *path, const cog_mesh *m);

#ifdef __cplusplus
}
#endif
#endif
