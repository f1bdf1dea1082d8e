/*
 * testlib_geometry.h: helpers for the geometry tests: a seeded random
 * generator, small label grids with known analytic answers, and a
 * brute-force reference of the trilinear classification.
 */
#ifndef COG_TESTLIB_GEOMETRY_H
#define COG_TESTLIB_GEOMETRY_H

#include "cogmesh.h"
#include "synth.h"

#include <stdint.h>

/* splitmix64: deterministic, no global state. */
typedef struct tg_rng {
    uint64_t s;
} tg_rng;

uint64_t tg_next(tg_rng *r);
/* Uniform in [0, 1). */
double tg_uniform(tg_rng *r);
/* Uniform in [a, b). */
double tg_range(tg_rng *r, double a, double b);

/* A grid nx*ny*nz (spacing 1, origin 0) whose voxel (i,j,k) gets
 * fn(user, i, j, k); analyzed. NULL on failure. */
typedef int32_t (*tg_label_fn)(void *user, int32_t i, int32_t j, int32_t k);
cog_labelgrid *tg_grid(int32_t nx, int32_t ny, int32_t nz, tg_label_fn fn, void *user);

/* The label values of voxels at .. at+n-1 of g in a new array (free()). */
int32_t *tg_values(const cog_labelgrid *g, size_t at, size_t n);

/* Reference classification of voxel coordinates u (clamped) by summing the
 * trilinear weights per label over the 8 corners in the plainest way. */
int32_t tg_classify(const cog_labelgrid *g, const double u[3]);
/* Sets has[label index] for every voxel in the box [lo, hi] (physical,
 * rounded outwards to voxel centres, clamped to the grid): what
 * labels_in_box must report. */
void tg_box_labels(const cog_labelgrid *g, const double lo[3], const double hi[3], int *has);

/* data-synth's shape `name` at nx x ny x nz voxels of the given spacing
 * (NULL: 1 in every axis) with its voxel geometry, for the mesher tests.
 * p (the parameters) and truth (the analytic shape) may be NULL; the grid
 * and the geometry are the caller's to free. Fails the running test with
 * the library's message. */
void tg_synth(const char *name, int nx, int ny, int nz, const double spacing[3], cog_synth_params *p,
              cog_synth_shape *truth, cog_labelgrid **grid, cog_geometry **geo);

#endif
