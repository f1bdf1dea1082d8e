/*
 * synth_intensity.h: a smooth CT-like intensity volume with a known
 * thresholded form, for the threshold options of the readers.
 *
 * Two concentric balls about the centre of the box spanned by the voxel
 * centres: "tissue" of radius R1 = 0.35 * the smallest box extent at
 * intensity 1000 and "bone" of radius R2 = R1 / 2 adding another 1000, each
 * edge blurred by a Gaussian of width sigma (a planar-edge profile):
 *
 *   I(x) = 1000 * Q((r - R1) / sigma) + 1000 * Q((r - R2) / sigma),
 *   r = |x - c|,  Q(t) = erfc(t / sqrt 2) / 2,
 *
 * plus `offset` (e.g. -1000 for air at -1000 HU). I decreases with r, and
 * I(R1) = 500 + offset and I(R2) = 1500 + offset up to 1000 * Q((R1 -
 * R2) / sigma) (below 1e-12 for sigma <= R2 / 8), so thresholding at 500 +
 * offset yields the ball of radius R1 and at 1500 + offset the ball of
 * radius R2: labels 0 (outside), 1 (tissue), 2 (bone) with analytic
 * volumes 4/3 pi R^3. In 2D (nz == 1) the balls are discs.
 */
#ifndef COG_SYNTH_INTENSITY_H
#define COG_SYNTH_INTENSITY_H

#include "cogmesh.h"
#include "medical_write.h"
#include "synth.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef struct cog_synth_intensity {
    double centre[3];
    double r1, r2;     /* radii of tissue and bone */
    double sigma;      /* blur; 0 = one voxel of the largest spacing */
    double offset;     /* added to every value */
} cog_synth_intensity;

/* Fills the geometry for grid g (centre of its box, radii from its extent,
 * sigma = one voxel of the largest spacing, offset 0). */
void cog_synth_intensity_init(const cog_labelgrid *g, cog_synth_intensity *s);

/* Intensity at x (physical). */
double cog_synth_intensity_at(const cog_synth_intensity *s, const double x[3]);

/* Samples the intensity at g's voxel centres into a new array of
 * nx*ny*nz floats (grid order), owned by the caller (free). g's labels are
 * not touched. */
cog_status cog_synth_intensity_sample(cog_context *ctx, const cog_labelgrid *g, const cog_synth_intensity *s,
                                      float **values);

/* The ground truth of the thresholded phantom (thresholds 500 + offset and
 * 1500 + offset): labels 0 (outside, the box less the tissue ball), 1
 * (tissue shell), 2 (bone ball) with volumes, surfaces, components and
 * genus as in synth.h, and the touching pairs 0|1 and 1|2. */
void cog_synth_intensity_truth(const cog_labelgrid *g, const cog_synth_intensity *s, cog_synth_truth *t);

/* Writes a generated case as a volume file with a header (NIfTI, MetaImage,
 * NRRD or INR; medical_write.h) and the JSON sidecar path + ".json" (as
 * cog_synth_write's, with "format" nifti / metaimage / nrrd / inr and a
 * "volume" entry: sample type, compression, byte order). values == NULL
 * writes g's labels with its truth; otherwise values[nx*ny*nz] are the
 * phantom s (synth_intensity.h) and the sidecar holds its parameters, the
 * two thresholds and the thresholded truth. Implemented in synth_write.c. */
cog_status cog_synth_write_volume(cog_context *ctx, const char *path, const cog_synth_params *p,
                                  const cog_labelgrid *g, const cog_synth_truth *truth,
                                  const cog_volume_write_options *o, const float *values,
                                  const cog_synth_intensity *s);

#ifdef __cplusplus
}
#endif
#endif
