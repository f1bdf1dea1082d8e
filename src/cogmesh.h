/*
 * cogmesh.h: the public interface of libcogmesh.
 *
 * cogmesh turns labelled images into region-tagged Delaunay meshes with the
 * COG/IBG method of I. Schmelzer ("3D anisotropic grid generation with
 * intersection-based geometry interface"; "cogeometry").
 *
 * Conventions used by every call below:
 *  - Coordinates are physical. Voxel (i,j,k) has its centre at
 *    origin + (i*sx, j*sy, k*sz); i is fastest in memory, k is the slice.
 *  - Indices are 0-based cog_index (int32_t); "none" is COG_NONE.
 *  - Calls return cog_status. On failure the call that detected the problem
 *    writes one sentence into ctx->message; callers only propagate. A NULL
 *    context is allowed everywhere; the message is then lost.
 *  - Every _create/_read has exactly one _destroy/_free, which accepts NULL.
 *  - No globals: every call is thread-safe for distinct objects.
 */
#ifndef COGMESH_H
#define COGMESH_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define COG_VERSION_STRING "0.1.0"

typedef int32_t cog_index;
#define COG_NONE ((cog_index)-1)
#define COG_INDEX_MAX INT32_MAX

/* Graded results: COG_OK, then COG_PARTIAL (a valid result that missed a
 * target), then hard errors. */
typedef enum cog_status {
    COG_OK = 0,
    COG_PARTIAL,        /* valid result, a target was missed (see message) */
    COG_ERR_NOMEM,      /* an allocation failed */
    COG_ERR_IO,         /* a file could not be opened, read or written */
    COG_ERR_FORMAT,     /* a file's content is not what was expected */
    COG_ERR_ARG,        /* a bad argument or option value */
    COG_ERR_LIMIT,      /* a size limit or the memory cap was exceeded */
    COG_ERR_INTERNAL    /* an invariant broke: a bug */
} cog_status;

/* Short stable name of a status ("ok", "partial", "no memory", ...). */
const char *cog_status_string(cog_status s);

#define COG_MESSAGE_SIZE 1024

/* Caller-owned context: the message of the last failure and the limits
 * that calls honour. Initialise with cog_context_init. */
typedef struct cog_context {
    char message[COG_MESSAGE_SIZE]; /* "" when nothing failed */
    size_t memory_limit;            /* bytes one object may allocate; 0 = no cap */
} cog_context;

void cog_context_init(cog_context *ctx);

/* ------------------------------------------------------------------------ */
/* Label grid: the voxel image every reader fills.                            */

/* Sample type of the source image. Values are kept as they are in the file
 * and stored as int32; uint32 values above INT32_MAX are refused by readers. */
typedef enum cog_sample_type {
    COG_SAMPLE_U8 = 0,
    COG_SAMPLE_I8,
    COG_SAMPLE_U16,
    COG_SAMPLE_I16,
    COG_SAMPLE_U32,
    COG_SAMPLE_I32
} cog_sample_type;

/* "uint8", "int16", ... */
const char *cog_sample_type_name(cog_sample_type t);
/* Parses a name as printed by cog_sample_type_name; returns 0 on success. */
int cog_sample_type_parse(const char *name, cog_sample_type *t);

/* A labelled voxel grid. nz == 1 is a 2D image. The labels array holds
 * nx*ny*nz values, index i + nx*(j + ny*k). The summary fields (labels
 * present, counts, faces) are filled by cog_labelgrid_analyze and are
 * NULL/0 before. Owned by cog_labelgrid_free. */
typedef struct cog_labelgrid {
    int32_t nx, ny, nz;
    double spacing[3];          /* physical voxel size, > 0 */
    double origin[3];           /* centre of voxel (0,0,0) */
    cog_sample_type type;       /* source sample type */
    char unit[16];              /* unit of spacing/origin ("mm", "micron"), "" if unknown */
    int32_t *labels;            /* nx*ny*nz label values */

    /* Summary (cog_labelgrid_analyze). */
    int32_t nlabel;             /* labels present */
    int32_t *label_value;       /* [nlabel], sorted ascending */
    int64_t *label_voxels;      /* [nlabel], voxel count per label */
    /* Face table: every unordered pair of labels that meet in some cell of
     * the voxel lattice (a 2x2x2 block of voxel centres, 2x2 in 2D), i.e.
     * every pair that can share a boundary under the trilinear (bilinear)
     * classification. Face id f joins face_label[2f] < face_label[2f+1];
     * ids are sorted by (first, second) label value. */
    int32_t nface;
    int32_t *face_label;        /* [2*nface] */
} cog_labelgrid;

/* Allocates a grid of nx*ny*nz labels set to 0, spacing 1, origin 0.
 * Fails with COG_ERR_ARG for a non-positive dimension and COG_ERR_LIMIT if
 * the voxel count or byte size overflows or exceeds ctx->memory_limit. */
cog_status cog_labelgrid_create(cog_context *ctx, int32_t nx, int32_t ny, int32_t nz,
                                cog_labelgrid **out);
void cog_labelgrid_free(cog_labelgrid *g);

/* Number of voxels (fits in size_t by construction). */
size_t cog_labelgrid_voxels(const cog_labelgrid *g);

/* Checks spacing (finite, > 0) and origin (finite). */
cog_status cog_labelgrid_check(cog_context *ctx, const cog_labelgrid *g);

/* Fills the summary: labels present with voxel counts, and the face table.
 * O(voxels). May be called again after the labels change. */
cog_status cog_labelgrid_analyze(cog_context *ctx, cog_labelgrid *g);

/* Index of label value v in label_value[], or COG_NONE. */
cog_index cog_labelgrid_label_index(const cog_labelgrid *g, int32_t v);
/* Face id of the pair {a, b}, or COG_NONE if they never meet. */
cog_index cog_labelgrid_face_id(const cog_labelgrid *g, int32_t a, int32_t b);

/* ------------------------------------------------------------------------ */
/* Palettes: colour -> label maps for colour-coded images (geological
 * profiles, atlases). Pure computation; io/ reads palette files.            */

typedef struct cog_palette_entry {
    uint8_t rgb[3];
    int32_t label;
    char name[48];              /* "" if none */
} cog_palette_entry;

typedef struct cog_palette {
    int32_t n;
    cog_palette_entry *entry;   /* [n], owned by cog_palette_free */
} cog_palette;

void cog_palette_free(cog_palette *p); /* frees entries; p itself is caller's */

/* Maps npix pixels of `channels` interleaved 8-bit samples (3 = RGB,
 * 4 = RGBA with alpha ignored) to labels. With a palette (pal != NULL) a
 * colour must be in it, or with nearest != 0 the nearest palette colour
 * (Euclidean in RGB) is taken. Without a palette the distinct colours are
 * enumerated in ascending 0xRRGGBB order and numbered 0, 1, 2, ...; that
 * enumeration is returned in *found if found != NULL (caller frees with
 * cog_palette_free). `what` names the source in messages (a file name). */
cog_status cog_palette_map(cog_context *ctx, const cog_palette *pal, int nearest,
                           const uint8_t *pixels, size_t npix, int channels,
                           int32_t *labels, cog_palette *found, const char *what);

#ifdef __cplusplus
}
#endif
#endif /* COGMESH_H */
