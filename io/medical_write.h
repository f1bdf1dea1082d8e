/*
 * medical_write.h: writers of volume files with a header (libcogmesh-io),
 * written by hand so that every field is under control: NIfTI-1 (.nii,
 * .nii.gz), MetaImage (.mha, or .mhd + .raw), NRRD (.nrrd raw or gzip, or
 * .nhdr + .raw) and CGAL's INR (.inr, .inr.gz). They make the test data of
 * the volume readers and the files cogmesh-synth writes.
 *
 * The grid is written in world terms: it gives dimensions, spacing, origin
 * and unit; `axis` may put the file's voxel axes along other (flipped or
 * permuted) world directions, and then the samples are reordered so that a
 * reader which maps the file back onto the axis-aligned world grid gets the
 * grid back exactly, origin included. Directions that are no signed
 * permutation (oblique) are written as given with the samples unchanged.
 * Every writer writes a temporary file next to the target and renames it.
 */
#ifndef COG_MEDICAL_WRITE_H
#define COG_MEDICAL_WRITE_H

#include "cogmesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum cog_volume_format {
    COG_VOLUME_NONE = 0,
    COG_VOLUME_NIFTI,
    COG_VOLUME_META,
    COG_VOLUME_NRRD,
    COG_VOLUME_INR
} cog_volume_format;

/* Sample types of the written file (the same order as io_private.h's
 * cog_value_type). */
typedef enum cog_volume_sample {
    COG_VOLUME_U8 = 0,
    COG_VOLUME_I8,
    COG_VOLUME_U16,
    COG_VOLUME_I16,
    COG_VOLUME_U32,
    COG_VOLUME_I32,
    COG_VOLUME_F32,
    COG_VOLUME_F64
} cog_volume_sample;

typedef struct cog_volume_write_options {
    cog_volume_format format;   /* NONE: from the path */
    cog_volume_sample type;     /* sample type written */
    int gzip;                   /* -1: from the path (.nii.gz, .inr.gz); 1: compress
                                   (NIfTI/INR: the whole file; NRRD: gzip encoding;
                                   MetaImage: CompressedData) */
    int big_endian;             /* byte order of the samples (and of the NIfTI header) */
    int detached;               /* MetaImage/NRRD: header + path-less-extension.raw */
    double axis[3][3];          /* axis[d]: world direction of file axis d; all 0 = identity */
    int nifti_form;             /* NIfTI: 0 qform and sform, 1 qform only, 2 sform only, 3 none */
    double nifti_slope, nifti_inter; /* scl_slope, scl_inter written (0, 0 = none) */
} cog_volume_write_options;

/* uint8, no compression from the options (only from the path), little
 * endian, attached data, identity axes, qform and sform. */
void cog_volume_write_options_init(cog_volume_write_options *o);

/* Format and compression an extension implies (case-insensitive); NONE if
 * unknown. *gzip (may be NULL) is 1 for .nii.gz and .inr.gz. */
cog_volume_format cog_volume_format_from_path(const char *path, int *gzip);

/* Writes g's labels, or values[nx*ny*nz] (grid order) when values != NULL,
 * as samples of o->type: integer types take labels as they are (COG_ERR_ARG
 * if one does not fit) and values rounded to the nearest integer. */
cog_status cog_write_volume(cog_context *ctx, const char *path, const cog_labelgrid *g, const float *values,
                            const cog_volume_write_options *o);

#ifdef __cplusplus
}
#endif
#endif
