/*
 * fuzz_common.h: what the fuzz targets of tests/fuzz/ share. Each target is
 * one LLVMFuzzerTestOneInput; libFuzzer drives it in the fuzz build
 * (COG_FUZZ=ON, clang), and fuzz_replay.c drives it over the committed seeds
 * and regression inputs in the normal build, so every finding stays a CTest
 * test. A target checks properties and calls fuzz_fail (which aborts) when
 * one breaks: a crash, a sanitizer report or a fuzz_fail are all findings.
 *
 * Inputs become files in a private scratch folder (the readers take paths),
 * read under a memory cap (FUZZ_MEMORY_CAP), so that a header promising
 * gigabytes must be refused by a size check before anything is allocated;
 * the fuzz runs set libFuzzer's -malloc_limit_mb just above the cap.
 */
#ifndef COG_FUZZ_COMMON_H
#define COG_FUZZ_COMMON_H

#include "cogmesh.h"
#include "cogmesh_io.h"

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Bytes one object may allocate while a fuzz target reads or meshes. */
#define FUZZ_MEMORY_CAP ((size_t)64 << 20)

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

/* Prints "fuzz: " and the message to stderr and aborts. */
void fuzz_fail(const char *fmt, ...) __attribute__((format(printf, 1, 2), noreturn));

/* The process's scratch folder (created on first use, removed at exit). */
const char *fuzz_dir(void);
/* Writes the bytes to fuzz_dir()/name; returns the path (static storage,
 * overwritten by the next call). */
const char *fuzz_write(const char *name, const void *data, size_t size);
/* The same bytes gzip-compressed into fuzz_dir()/name. */
const char *fuzz_write_gz(const char *name, const void *data, size_t size);
/* Removes every file of fuzz_dir()/sub and creates it; returns its path. */
const char *fuzz_fresh_subdir(const char *sub);

/* A context with the fuzz memory cap. */
void fuzz_context(cog_context *ctx);

/* Checks a reader's outcome: on success a sane, analysed grid (positive
 * dimensions, finite positive spacing, finite origin, the label summary
 * and face table consistent with the voxels, no label equal to
 * COG_LABEL_OUTSIDE); on failure no grid and one sentence that names
 * `names` (the input), on one line. Returns st. */
cog_status fuzz_check_read(const char *names, cog_status st, const cog_context *ctx, const cog_labelgrid *g);

/* Reads path with the options and checks the outcome; the grid (or NULL)
 * is the caller's. */
cog_labelgrid *fuzz_read(const char *path, const cog_read_options *o, cog_status *st);

/* Fails unless a and b hold the same dimensions and labels. */
void fuzz_same_grid(const char *what, const cog_labelgrid *a, const cog_labelgrid *b);

/* A little-endian cursor over the fuzz input: bytes past the end read 0. */
typedef struct fuzz_bytes {
    const uint8_t *p;
    size_t n, at;
} fuzz_bytes;

uint8_t fuzz_u8(fuzz_bytes *b);
uint32_t fuzz_u32(fuzz_bytes *b);

/* A small label grid decoded from the input, for the mesher and the mesh
 * writers: nx, ny in [1, 16], nz in [1, 16] (1: a 2D image), spacings in
 * [1, 1000] times a common scale (ratios up to 1:1000), up to 20 distinct
 * label values (small, negative, near the int32 limits), each voxel one of
 * them; analysed. NULL (and *st the status) if the library refused it. */
cog_labelgrid *fuzz_grid(fuzz_bytes *b, cog_status *st, cog_context *ctx);

#ifdef __cplusplus
}
#endif
#endif
