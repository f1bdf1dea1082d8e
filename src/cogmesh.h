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
    size_t memory_budget;           /* bytes a reader or cog_mesh_generate may add at its peak
                                       (beyond what the caller holds already): a request whose
                                       estimate exceeds it is refused before its work, with
                                       COG_ERR_LIMIT and the memory it would need; 0 = no budget */
} cog_context;

void cog_context_init(cog_context *ctx);

/* ------------------------------------------------------------------------ */
/* Label grid: the voxel image every reader fills.                            */

/* Sample type of the source image. Values are kept as they are in the
 * file; uint32 values above INT32_MAX are refused by readers. */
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

/* A labelled voxel grid. nz == 1 is a 2D image. Voxel (i,j,k) is number
 * i + nx*(j + ny*k). Each voxel's label is stored as a code of code_bytes
 * bytes (1, 2 or 4) in codes[]; read and write voxels through
 * cog_labelgrid_get/_set/_get_run/_set_run, which translate codes and
 * values. Before cog_labelgrid_analyze a code c stands for the value
 * c + code_base (storage as the sample type: uint8 and int8 in one byte,
 * int8 with base -128; 16-bit types in two; 32-bit types in four, base 0).
 * The analysis then stores the labels in the narrowest type that holds
 * their indices: with at most 256 labels one byte a voxel, with at most
 * 65,536 two bytes (indexed = 1: code c stands for label_value[c]); with
 * more, int32 values. The summary fields (labels present, counts, faces)
 * are filled by cog_labelgrid_analyze and are NULL/0 before. Owned by
 * cog_labelgrid_free. */
typedef struct cog_labelgrid {
    int32_t nx, ny, nz;
    double spacing[3];          /* physical voxel size, > 0 */
    double origin[3];           /* centre of voxel (0,0,0) */
    cog_sample_type type;       /* source sample type */
    char unit[16];              /* unit of spacing/origin ("mm", "micron"), "" if unknown */

    /* Voxel storage (see above). */
    int32_t code_bytes;         /* 1, 2 or 4 */
    int32_t indexed;            /* 1: code c is label_value[c]; 0: c + code_base */
    int32_t code_base;
    void *codes;                /* nx*ny*nz codes of code_bytes bytes */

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

/* Allocates a grid of nx*ny*nz labels set to 0, spacing 1, origin 0, with
 * storage for the values of sample type t (type = t). Fails with
 * COG_ERR_ARG for a non-positive dimension and COG_ERR_LIMIT if the voxel
 * count or byte size overflows or exceeds ctx->memory_limit. */
cog_status cog_labelgrid_create_typed(cog_context *ctx, int32_t nx, int32_t ny, int32_t nz,
                                      cog_sample_type t, cog_labelgrid **out);
/* The same with int32 storage (any value), type COG_SAMPLE_U8. */
cog_status cog_labelgrid_create(cog_context *ctx, int32_t nx, int32_t ny, int32_t nz,
                                cog_labelgrid **out);
void cog_labelgrid_free(cog_labelgrid *g);

/* Number of voxels (fits in size_t by construction). */
size_t cog_labelgrid_voxels(const cog_labelgrid *g);

/* The code of voxel i (no bounds check). */
static inline int32_t cog_labelgrid_code(const cog_labelgrid *g, size_t i)
{
    if (g->code_bytes == 1)
        return ((const uint8_t *)g->codes)[i];
    if (g->code_bytes == 2)
        return ((const uint16_t *)g->codes)[i];
    return ((const int32_t *)g->codes)[i];
}

/* The label value of voxel i (no bounds check). */
static inline int32_t cog_labelgrid_get(const cog_labelgrid *g, size_t i)
{
    int32_t c = cog_labelgrid_code(g, i);
    return g->indexed ? g->label_value[c] : c + g->code_base;
}

/* Values of voxels at .. at+n-1 into values[n]. */
void cog_labelgrid_get_run(const cog_labelgrid *g, size_t at, size_t n, int32_t *values);

/* Sets voxels at .. at+n-1 to values[n] (cog_labelgrid_set: one voxel).
 * A value the storage cannot hold (a label new to an analysed grid, or
 * out of the sample type's range) first widens the storage to int32
 * values (COG_ERR_NOMEM if that fails; nothing is written then). The
 * summary is not updated: call cog_labelgrid_analyze again. */
cog_status cog_labelgrid_set_run(cog_context *ctx, cog_labelgrid *g, size_t at, size_t n,
                                 const int32_t *values);
cog_status cog_labelgrid_set(cog_context *ctx, cog_labelgrid *g, size_t i, int32_t value);

/* Bytes the grid holds: its voxel storage and summary. */
size_t cog_labelgrid_bytes(const cog_labelgrid *g);

/* Peak bytes of reading an nx*ny*nz grid of sample type t and building its
 * voxel geometry (cog_voxel_geometry_create): the storage of the type
 * while it is read, then one byte a voxel (at most 256 labels) and the
 * geometry's summaries. SIZE_MAX if that overflows. */
size_t cog_labelgrid_estimate_bytes(int64_t nx, int64_t ny, int64_t nz, cog_sample_type t);

/* Checks spacing (finite, > 0) and origin (finite). */
cog_status cog_labelgrid_check(cog_context *ctx, const cog_labelgrid *g);

/* Fills the summary: labels present with voxel counts, and the face table,
 * and narrows the storage to the indices of the labels present (see
 * above). O(voxels), in place. May be called again after the labels
 * change. A label equal to COG_LABEL_OUTSIDE (INT32_MIN, which marks the
 * domain boundary beyond a mesh facet) is refused with COG_ERR_FORMAT and
 * the summary left empty. */
cog_status cog_labelgrid_analyze(cog_context *ctx, cog_labelgrid *g);

/* Index of label value v in label_value[], or COG_NONE. */
cog_index cog_labelgrid_label_index(const cog_labelgrid *g, int32_t v);
/* Face id of the pair {a, b}, or COG_NONE if they never meet. */
cog_index cog_labelgrid_face_id(const cog_labelgrid *g, int32_t a, int32_t b);

/* Connected components of the labels (islands.c). Two voxels of one label
 * are connected when they share a face (COG_CONNECT_FACE: 6 neighbours in
 * 3D, 4 in 2D, as 3D Slicer's Islands effect counts them) or also an edge
 * or a corner (COG_CONNECT_FULL: 26, 8). Every label counts, background
 * labels too. */
typedef enum cog_connectivity {
    COG_CONNECT_FACE = 0,
    COG_CONNECT_FULL = 1
} cog_connectivity;

/* The components of one label. */
typedef struct cog_label_components {
    int32_t label;              /* label value */
    int64_t components;         /* connected components */
    int64_t largest, smallest;  /* voxels of the largest and the smallest */
    int64_t under;              /* components of fewer than min_voxels voxels */
    int64_t under_voxels;       /* their voxels */
} cog_label_components;

/* Fills out[g->nlabel] (caller's; in the order of label_value) with the
 * components of each label. The grid must be analysed
 * (cog_labelgrid_analyze; COG_ERR_ARG otherwise). O(voxels + runs) time,
 * about 30 bytes of scratch memory per run of equal labels along x. */
cog_status cog_labelgrid_components(cog_context *ctx, const cog_labelgrid *g, cog_connectivity conn,
                                    int64_t min_voxels, cog_label_components *out);

/* What cog_labelgrid_remove_islands changed. */
typedef struct cog_island_stats {
    int64_t components;         /* connected components before, all labels */
    int64_t islands;            /* components of fewer than min_voxels voxels, relabelled */
    int64_t voxels;             /* voxels relabelled */
    int32_t labels_before;      /* labels present before */
    int32_t labels_after;       /* and after: a label all of whose components were
                                   islands is gone */
} cog_island_stats;

/* Removes the islands of an analysed grid: every connected component of
 * fewer than min_voxels (>= 1) voxels takes the label it borders most,
 * and the grid is analysed again. "Borders most": the label with which it
 * shares the most voxel faces (6-neighbour pairs, 4 in 2D, whatever conn
 * is), ties to the smallest label value. Islands next to islands are
 * decided in rounds: the first round decides at once every island that
 * touches a component of at least min_voxels, counting only those; each
 * later round every island that touches one decided before, counting the
 * kept components and the decided islands with their new labels. So an
 * island inside an island inside a region ends as that region, and the
 * result does not depend on any order of visiting. If no component has
 * min_voxels voxels, the largest (the first in voxel order of those of
 * that size) is kept. Background labels are labels like any other: a
 * speck of background inside an organ becomes organ, a speck of organ in
 * the background becomes background. A label whose components are all
 * islands disappears (stats->labels_after < labels_before). stats may be
 * NULL. COG_ERR_ARG for min_voxels < 1, an unknown conn or a grid not
 * analysed. On failure the grid is unchanged, unless it is the final
 * analysis that fails (its status is returned). O(voxels + runs). */
cog_status cog_labelgrid_remove_islands(cog_context *ctx, cog_labelgrid *g, int64_t min_voxels,
                                        cog_connectivity conn, cog_island_stats *stats);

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

/* ------------------------------------------------------------------------ */
/* Geometry: the cogeometry interface (Schmelzer, "3D anisotropic grid
 * generation with intersection-based geometry interface" §3-4; "Grid
 * generation and geometry description with COG" §2).
 *
 * A geometry is known to the mesher only through calls: the region of a
 * point, the first boundary crossing on a segment (face), the continuation
 * of a boundary across a triangle (line) and across a tetrahedron (vertex),
 * and coincidence tests. Only `region` is mandatory; cog_geometry_face,
 * _line and _vertex fall back to default algorithms built on the lower
 * calls, so any region function is a complete geometry.
 *
 * Thread safety: every call is re-entrant; the calls of one geometry may be
 * made from several threads at once (they write only into their node
 * arguments). */

/* Ids of faces, lines and vertices. 64 bits so that the default ids, which
 * encode region pairs (§3.7), are exact for every pair of int32 regions.
 * "none" is COG_NONE (-1). */
typedef int64_t cog_id;

/* The node record passed to every geometry call.
 *
 * Contract: a cog_node is a transient call record, not the mesher's storage.
 * The mesher keeps its nodes as flat arrays (coordinates, region, hint, ...)
 * and fills a cog_node on the stack for each call. The geometry reads x and
 * hint of its inputs and writes every field of its outputs except `value`
 * and `nvalue`, which describe caller storage: if value != NULL the geometry
 * writes min(nvalue, geometry->nvalue) geometry-based function values
 * (second paper §2.5, e.g. an intensity sampled at the node) into value[].
 * 2D geometries use x[2] = 0. */
typedef struct cog_node {
    double x[3];
    int64_t hint;        /* search hint written by the geometry (cell, voxel); -1 = none */
    cog_id face;         /* boundary face of an intersection node, else COG_NONE */
    cog_id line;         /* boundary line (triple line) of a line point, else COG_NONE */
    cog_id vertex;       /* boundary vertex of a vertex point, else COG_NONE */
    int32_t region;      /* region id of x; for a face intersection the region
                            just beyond the crossing (on the n2 side) */
    int32_t nvalue;      /* capacity of value[] (caller's) */
    double *value;       /* caller storage for function values, or NULL */
} cog_node;

/* Sets x, clears ids (COG_NONE), hint (-1), region (0) and the value storage. */
void cog_node_init(cog_node *n, double x, double y, double z);

/* Object kinds named by cog_geometry.test. */
typedef enum cog_kind {
    COG_KIND_REGION = 0,
    COG_KIND_FACE,
    COG_KIND_LINE,
    COG_KIND_VERTEX
} cog_kind;

/* Answers of cog_geometry.test (§3.7). */
#define COG_TEST_NO 0
#define COG_TEST_YES 1
#define COG_TEST_UNKNOWN 2

/* Results of the continuation calls line and vertex. */
typedef enum cog_hit {
    COG_HIT_NONE = 0,    /* nothing found (the input was not an intersection) */
    COG_HIT_BORDER,      /* the boundary leaves the simplex: nint is on its border
                            with nint->face (line) or nint->line (vertex) set */
    COG_HIT_INNER        /* the boundary ends inside: nint is a line point
                            (line, nint->line set) or a vertex (vertex, nint->vertex set) */
} cog_hit;

/* Accuracy of the default algorithms. Zero fields mean "auto". */
typedef struct cog_geometry_accuracy {
    double tolerance;    /* length to which defaults locate boundaries;
                            0 = 1e-9 of the bounding-box diagonal */
    int32_t face_steps;  /* bisection steps of the default face; 0 = from tolerance */
    int32_t face_samples;/* the default face probes the segment at this many
                            equal sub-segments before bisecting (finds thin
                            layers between equal ends); 0 = 1 */
    int32_t walk_limit;  /* loop bound of the line/vertex walks (§3.4); 0 = 64 */
    double line_tolerance; /* size of the smallest triangle/tetrahedron of the
                            default line/vertex; 0 = 1e-4 of the diagonal */
} cog_geometry_accuracy;

typedef struct cog_geometry cog_geometry;

/* The table of calls. `user` is passed first to each (§3.8). Every call
 * except region may be NULL; the cog_geometry_* wrappers then use the
 * defaults. Coordinates outside [lo, hi] may be answered by clamping (the
 * label grid does) and should be avoided by callers. */
struct cog_geometry {
    int32_t dim;         /* 2 or 3 */
    int32_t nvalue;      /* number of function values the calls write (may be 0) */
    double lo[3], hi[3]; /* bounding box of the domain (2D: lo[2] = hi[2] = 0) */
    void *user;
    cog_geometry_accuracy accuracy;

    /* Region id of nnew->x; writes nnew->region and nnew->hint and returns
     * the region. nold is an earlier node close to nnew, or NULL; a
     * searching realization may start from nold->hint. */
    int32_t (*region)(void *user, cog_node *nnew, const cog_node *nold);
    /* First boundary crossing on the segment n1 -> n2 (§3.3): returns 1 and
     * fills nint (x, face, region beyond the crossing, hint), or 0 if the
     * segment crosses none. §3.6: if region(n1) != region(n2), it returns 1. */
    int (*face)(void *user, cog_node *nint, const cog_node *n1, const cog_node *n2);
    /* Continuation across triangle n1 n2 n3 of the face intersection nface
     * found on edge n1 -> n2 (§3.4). Returns a cog_hit. */
    int (*line)(void *user, cog_node *nint, const cog_node *nface, const cog_node *n1,
                const cog_node *n2, const cog_node *n3);
    /* Continuation across tetrahedron n1..n4 of the line point nline found on
     * its side n1 n2 n3 (§3.5). Returns a cog_hit. */
    int (*vertex)(void *user, cog_node *nint, const cog_node *nline, const cog_node *n1,
                  const cog_node *n2, const cog_node *n3, const cog_node *n4);
    /* Coincidence test of §3.7: COG_TEST_NO / _YES / _UNKNOWN. For objects of
     * different kinds: does the lower-dimensional one lie in the closure of
     * the other (a face on the border of a region, a line on a face, ...)?
     * For equal kinds: do both ids name the same object? */
    int (*test)(void *user, cog_kind kind_a, cog_id id_a, cog_kind kind_b, cog_id id_b);
    /* Which regions occur in the closed box [lo, hi]? Writes up to max region
     * ids, ascending, into out and their total number into *count (which may
     * exceed max). A superset is allowed, a missing region is not. Optional. */
    cog_status (*labels_in_box)(void *user, const double lo[3], const double hi[3],
                                int32_t *out, int32_t max, int32_t *count);
    /* Releases user (and what it owns). May be NULL. */
    void (*free)(void *user);
};

/* Copies a caller-filled table into a new geometry (region must be set;
 * dim 2 or 3; lo <= hi). The geometry owns nothing but the copy unless the
 * table's free call releases user. */
cog_status cog_geometry_create(cog_context *ctx, const cog_geometry *table, cog_geometry **out);
/* Calls g->free(g->user) and releases g. NULL is allowed. */
void cog_geometry_free(cog_geometry *g);

/* Wrappers: call the geometry's own function, or the default if it is NULL.
 * Inputs are read-only; outputs as described at the table above. */
int32_t cog_geometry_region(const cog_geometry *g, cog_node *nnew, const cog_node *nold);
int cog_geometry_face(const cog_geometry *g, cog_node *nint, const cog_node *n1,
                      const cog_node *n2);
int cog_geometry_line(const cog_geometry *g, cog_node *nint, const cog_node *nface,
                      const cog_node *n1, const cog_node *n2, const cog_node *n3);
int cog_geometry_vertex(const cog_geometry *g, cog_node *nint, const cog_node *nline,
                        const cog_node *n1, const cog_node *n2, const cog_node *n3,
                        const cog_node *n4);
int cog_geometry_test(const cog_geometry *g, cog_kind kind_a, cog_id id_a, cog_kind kind_b,
                      cog_id id_b);
/* Without a labels_in_box call the answer is unknown: returns COG_ERR_ARG
 * with *count = -1 and no message (callers then refine by other criteria). */
cog_status cog_geometry_labels_in_box(const cog_geometry *g, const double lo[3],
                                      const double hi[3], int32_t *out, int32_t max,
                                      int32_t *count);

/* The default algorithms, callable directly (e.g. to compare with exact
 * calls): bisection on region (§3.3), the triangle walk with subdivision
 * (§3.4), the tetrahedron walk (§3.5) and the test from default ids. */
int cog_default_face(const cog_geometry *g, cog_node *nint, const cog_node *n1,
                     const cog_node *n2);
int cog_default_line(const cog_geometry *g, cog_node *nint, const cog_node *nface,
                     const cog_node *n1, const cog_node *n2, const cog_node *n3);
int cog_default_vertex(const cog_geometry *g, cog_node *nint, const cog_node *nline,
                       const cog_node *n1, const cog_node *n2, const cog_node *n3,
                       const cog_node *n4);
int cog_default_test(cog_kind kind_a, cog_id id_a, cog_kind kind_b, cog_id id_b);

/* Default ids (§3.7): a deterministic, injective id per unordered set of
 * distinct regions. Faces: every pair of int32 regions. Lines (triples):
 * regions in [-2^20, 2^20). Vertices (quadruples): regions in [-2^14, 2^14).
 * Returns COG_NONE for equal regions or values out of range. Decoding
 * writes the regions ascending and returns their number (0 if id is not a
 * default id of that kind). */
cog_id cog_default_face_id(int32_t a, int32_t b);
cog_id cog_default_line_id(int32_t a, int32_t b, int32_t c);
cog_id cog_default_vertex_id(int32_t a, int32_t b, int32_t c, int32_t d);
int cog_default_id_regions(cog_kind kind, cog_id id, int32_t regions[4]);

/* Label-grid geometry, trilinear (2D: bilinear) classification: in the cell
 * of the voxel lattice around x each label present at its 8 (4) corners
 * gets the sum of the trilinear weights of its corners; the region is the
 * label VALUE with the largest sum, ties to the smaller value. Points
 * outside the box of voxel centres are clamped to it. Faces, lines and
 * vertices are the label pairs, triples and quadruples that co-occur in a
 * cell; face ids are those of cog_labelgrid_face_id, line and vertex ids are
 * dense and sorted by label values (cog_voxel_geometry_line_labels). face is
 * exact (root of the per-cell cubic, refined to 1e-12 in the segment
 * parameter); test and labels_in_box are exact and fast. labels_in_box
 * returns the labels of all voxels whose trilinear hat function is non-zero
 * somewhere in the closed box: in each axis the voxel indices
 * floor(u_lo) .. ceil(u_hi) of the box in voxel coordinates u, clamped.
 *
 * The grid must be analyzed (cog_labelgrid_analyze), have nx, ny >= 2 and
 * nz == 1 or >= 2, and stay alive and unchanged while the geometry lives:
 * the geometry borrows it and reads its voxel storage directly (label
 * indices: one byte a voxel for up to 256 labels, where the 8 corner codes
 * of a cell are compared as one word). Building costs O(voxels) time;
 * memory is about 0.15 byte a voxel (cog_voxel_geometry_bytes): a bitmap
 * of uniform cells, a byte per run of 64 cells (byte codes) and the
 * per-block label lists, in the width of the codes. labels_in_box
 * allocates only for more than 4096 labels and then returns
 * COG_ERR_NOMEM (no message) if that fails. */
cog_status cog_voxel_geometry_create(cog_context *ctx, const cog_labelgrid *grid,
                                     cog_geometry **out);
/* Bytes a voxel geometry holds beyond its grid (0 if g is not one). */
size_t cog_voxel_geometry_bytes(const cog_geometry *g);
/* Number of line (triple) and vertex (quadruple) ids of a voxel geometry. */
cog_index cog_voxel_geometry_nline(const cog_geometry *g);
cog_index cog_voxel_geometry_nvertex(const cog_geometry *g);
/* Labels of line id / vertex id, ascending; COG_ERR_ARG for a bad id or a
 * geometry that is not a voxel geometry. */
cog_status cog_voxel_geometry_line_labels(const cog_geometry *g, cog_id line, int32_t labels[3]);
cog_status cog_voxel_geometry_vertex_labels(const cog_geometry *g, cog_id vertex,
                                            int32_t labels[4]);

/* Pixmap geometry: a 2D label grid made from width*height pixels of
 * `channels` 8-bit samples (row 0 at y = origin_y) through cog_palette_map
 * (pal may be NULL: colours enumerated; nearest: nearest palette colour).
 * The geometry owns the label grid it builds; spacing/origin are per pixel
 * (NULL = 1 and 0). Classification and calls as for the voxel geometry. */
cog_status cog_pixmap_geometry_create(cog_context *ctx, const uint8_t *pixels, int32_t width,
                                      int32_t height, int channels, const cog_palette *pal,
                                      int nearest, const double spacing[2],
                                      const double origin[2], cog_geometry **out);

/* Mesh geometry (COG §2.6, "the grid of the previous time step"): a
 * tetrahedral (dim 3) or triangle (dim 2) mesh with a label per cell as a
 * geometry, to remesh it or to carry its data onto another mesh.
 * xyz[3*npoint] are the points (2D: z ignored), cells[(dim+1)*ncell] the
 * 0-based vertices of each cell in either orientation, labels[ncell] the
 * label of each; everything is copied. Cells of zero volume (area) are
 * dropped (counted in info.flat_cells).
 *  - region: the label of the closed cell that holds x (exact orientation
 *    tests through a uniform grid of bins over the box of the points,
 *    bins half a mean cell wide); on a facet, edge or vertex of several cells
 *    the smallest of their labels; `outside` where no cell holds x.
 *  - face: exact crossings of the segment with the interface facets (the
 *    facets between cells of different labels, and the outer boundary
 *    facets of cells whose label is not `outside`); the region beyond a
 *    crossing is the region just after it, so segments through edges and
 *    vertices are answered like point location. Face ids are
 *    cog_default_face_id of the two regions; line, vertex and test are the
 *    defaults.
 *  - labels_in_box: the region at the box's centre and the two sides of
 *    each interface facet whose bounding box meets the box (a superset).
 * The box is the bounding box of the points. No function values
 * (nvalue = 0). Fails with COG_ERR_FORMAT for a vertex index out of range,
 * a non-finite coordinate, a cell label COG_LABEL_OUTSIDE, a facet shared
 * by more than two cells or no cell of non-zero volume; COG_ERR_ARG for a
 * bad dim or empty arrays. outside may be COG_LABEL_OUTSIDE. */
cog_status cog_mesh_geometry_create(cog_context *ctx, int32_t dim, cog_index npoint, const double *xyz,
                                    cog_index ncell, const cog_index *cells, const int32_t *labels,
                                    int32_t outside, cog_geometry **out);

/* What a mesh geometry was built from (arrays owned by the geometry). */
typedef struct cog_mesh_geometry_info {
    int32_t dim;
    cog_index cells;            /* cells kept */
    int64_t flat_cells;         /* cells of zero volume (area), dropped */
    int32_t outside;
    int32_t nlabel;             /* labels of the cells, ascending: */
    const int32_t *label_value; /* [nlabel] */
    const double *label_volume; /* [nlabel] volume (2D: area) of each label's cells */
    const int64_t *label_cells; /* [nlabel] */
    int64_t interface_facets;   /* facets between regions, outer boundary included */
    double interface_edge;      /* mean edge length of those facets (0 if none) */
    int32_t bins[3];            /* the point-location grid */
} cog_mesh_geometry_info;

/* The info of a mesh geometry, or NULL if g is not one. */
const cog_mesh_geometry_info *cog_mesh_geometry_get_info(const cog_geometry *g);

/* The cell of mesh geometry g that holds x (the tie rule of region; hint:
 * a cell returned before, or COG_NONE), with its dim+1 vertices (the
 * indices of the points given at creation) and barycentric weights (>= 0,
 * sum 1; unused entries COG_NONE and 0). Where no cell holds x: the cell
 * of the nearest bins whose smallest barycentric weight at x is largest,
 * its weights clamped to 0 and renormalised (x's value continued from the
 * nearest part of the mesh). *inside (may be NULL) is 1 where a cell holds
 * x or x is off that cell by at most 1e-6 in its barycentric weights (a
 * rounding error), else 0. COG_NONE only if g is not a mesh geometry. */
cog_index cog_mesh_geometry_locate(const cog_geometry *g, const double x[3], cog_index hint, cog_index vertex[4],
                                   double weight[4], int *inside);

/* Implicit geometry: region `inside` where f(x) < 0, `outside` elsewhere,
 * in the box [lo, hi]. f is a user callback, pure and thread-safe; fuser is
 * passed to it and released by ffree (may be NULL) when the geometry is
 * freed. face: linear interpolation of f then secant steps (§3.3), with a
 * bisection safeguard; the face id is cog_default_face_id(inside, outside).
 * Nodes get value[0] = f(x) (nvalue = 1). */
typedef double (*cog_implicit_fn)(void *fuser, const double x[3]);
cog_status cog_implicit_geometry_create(cog_context *ctx, int32_t dim, const double lo[3],
                                        const double hi[3], cog_implicit_fn f, void *fuser,
                                        void (*ffree)(void *), int32_t inside, int32_t outside,
                                        cog_geometry **out);

/* Trivial geometry: one region everywhere in the box [lo, hi] (§4); a start
 * for overrides. */
cog_status cog_trivial_geometry_create(cog_context *ctx, int32_t dim, const double lo[3],
                                       const double hi[3], int32_t region, cog_geometry **out);

/* Boolean compositions (§4) of geometries a and b of the same dimension.
 * Each operand has an "outside" region value; the result's regions are
 * operand region values (keeping them distinct is the caller's choice):
 *   UNION         a's region where a is inside, else b's region, else outside_a;
 *   INTERSECTION  a's region where both are inside, else outside_a;
 *   DIFFERENCE    a's region where a is inside and b is not, else outside_a;
 *   OVERRIDE      b pasted over a inside a's region `where` (outside_a is
 *                 used as `where`, outside_b is ignored): b's region where a
 *                 has region `where`, else a's region.
 * The box is a's. The result TAKES OWNERSHIP of a and b (also on failure:
 * they are freed then); free only the result. Face ids are the default ids
 * of the region pairs of the result; face walks the operands' own face
 * calls, so exact operands give an exact result. */
typedef enum cog_boolean_op {
    COG_BOOL_UNION = 0,
    COG_BOOL_INTERSECTION,
    COG_BOOL_DIFFERENCE,
    COG_BOOL_OVERRIDE
} cog_boolean_op;
cog_status cog_boolean_geometry_create(cog_context *ctx, cog_boolean_op op, cog_geometry *a,
                                       int32_t outside_a, cog_geometry *b, int32_t outside_b,
                                       cog_geometry **out);

/* ------------------------------------------------------------------------ */
/* The mesher (Schmelzer §7): anisotropic octree refinement on an integer
 * lattice, boundary shift, Delaunay triangulation with father hints,
 * tagging by centroid, boundary correction, extraction. It talks to the
 * geometry through the calls above only. 3D geometries give tetrahedra,
 * 2D ones triangles.                                                        */

/* The octree's largest cell aspect when a 3D mesh is optimised and no
 * max_aspect is given: cells up to 3:1 leave the optimiser cells it can
 * make good, where the edge refinement's long flat cells next to flat
 * interfaces (8:1 and more) become slivers it cannot all repair. Measured
 * on folded layers, 48^3 voxels of 1 mm: 9150 -> 15718 nodes, cells under
 * 20 degrees 6.3 % -> 0.002 %, the optimiser 3.8x faster; anisotropic
 * refinement keeps its economy (layers in 1 x 1 x 4 voxels: 14521 nodes,
 * 13 % of the isotropic run's). */
#define COG_OPTIMIZE_MAX_ASPECT 3.0

/* The approximation distance the command line takes unless told otherwise
 * (3D images, no --delaunay), in units of the smallest voxel spacing: half
 * a voxel. Below it the classification boundary's own steps between voxels
 * keep nearly every interface fine; above it small round parts lose
 * volume. On data-synth's abdomen (220 x 175 x 83 voxels of 1.24 x 1.24 x
 * 2.66 mm, optimised) 605k tetrahedra against 781k without a distance, the
 * label volumes as accurate (README.md has the table). Not the library's
 * default (distance 0 is none): on some small shapes the optimiser is left
 * with a few more cells under 15 degrees (touching balls 44 x 44 x 20: 7
 * against 3), where tests/test_optimize3.c wants none. */
#define COG_DISTANCE_AUTO 0.5

/* The label beyond a facet on the boundary of the domain box. */
#define COG_LABEL_OUTSIDE INT32_MIN

typedef struct cog_mesh_options {
    double size;                /* maximal edge length (physical); 0 = 8 x the largest interface size */
    double boundary_size;       /* interface edge length; 0 = boundary_axis */
    double boundary_axis[3];    /* per-axis interface size (e.g. the voxel spacing): interfaces
                                   are refined along axis d to max(boundary_size,
                                   boundary_axis[d]); with isotropic to the smallest of these
                                   over the axes. All 0 = 1/64 of the largest box extent */
    double distance;            /* approximation distance (physical): an interface cell is
                                   split (down to the interface size at most) only where the
                                   mesh's boundary through the crossings on its edges would
                                   lie farther than this from the boundary, so flat and gently
                                   curved interfaces stay coarse while curved and thin parts
                                   get fine (the topology guard keeps every component and
                                   voxel-thick layer regardless); 0 = none: every interface
                                   down to its interface size. Not with delaunay (COG_ERR_ARG) */
    const struct cog_scalar_grid *size_field; /* desired maximal edge lengths per point, or
                                   NULL: a grid (caller's, in the geometry's coordinates) of
                                   lengths > 0, trilinear between its samples; the maximal edge
                                   length at x is the smallest of size, the label's size and
                                   the field at x, where x lies within the box of the field's
                                   samples (beyond it the field sets no constraint). An octree
                                   cell is split until its edges are at most the smallest
                                   sample of the interpolation cells it meets (a lower bound
                                   of the field over the cell), down to the interface size at
                                   most; cells deep inside the background stay coarse as with
                                   size. Interface refinement is not changed: the field only
                                   adds nodes. A sample <= 0 or not finite: COG_ERR_ARG */
    int32_t nlabel_size;        /* per-label maximal edge lengths: */
    const int32_t *label_size_label; /* [nlabel_size] label values (caller's) */
    const double *label_size;   /* [nlabel_size] lengths (caller's) */
    double max_aspect;          /* largest ratio of the edge lengths of an octree cell; 0 = none,
                                   or COG_OPTIMIZE_MAX_ASPECT for a 3D mesh with optimize set
                                   (and delaunay not) */
    int32_t grading;            /* smoothness of the size transition: a cell is at most one level
                                   coarser than every cell within `grading` of its own edge lengths
                                   of it (0: than its face neighbours), so each size forms about
                                   grading + 1 layers around finer cells */
    int isotropic;              /* 1: refine every direction of an interface cell */
    int32_t nbackground;        /* background labels, not meshed; 0 = the label 0 */
    const int32_t *background;  /* [nbackground] (caller's) */
    int keep_background;        /* 1: mesh the background labels too */
    int full_background;        /* 1: refine the background everywhere like the labels
                                   meshed (slower; for comparisons). 0 (default): octree cells
                                   deep inside a background label are not refined by size
                                   (they stay root cells, one to two times the maximal edge
                                   length, unless the size grading next to finer cells splits
                                   them); where the geometry cannot say which labels a box
                                   holds, the background is refined everywhere */
    int64_t correction_budget;  /* points the correction may insert; 0 = nodes/4, < 0 = none */
    const cog_labelgrid *face_table; /* face ids from this grid's face table (labels never
                                   renumbered), or NULL: ids of the label pairs met, sorted */
    int quality;                /* 1 = compute the quality report (default) */
    int optimize;               /* 1 = finite-element quality (default): after tagging, flips,
                                   smoothing of interior nodes and sliding of boundary nodes
                                   along their interface (put back with the geometry's face
                                   call) remove slivers; labels, interfaces, triple lines and
                                   conformity are kept, the Delaunay property may be lost.
                                   0 = the raw pipeline result (--no-optimize) */
    int delaunay;               /* 1 = finite-volume contract instead of optimize: exact
                                   Delaunay and boundary conforming (every interface and
                                   domain-boundary facet with an empty diametral sphere),
                                   points added on interfaces and on the box as needed */
    int physical_delaunay;      /* 1 = triangulate in physical coordinates from the start
                                   (slower; by default lattice units, and physical
                                   coordinates only where those disagree in sign) */
    /* Optional progress report, called from the calling thread with the
     * stage ("refine", "shift", "delaunay", "correct", "tag", "conform", "extract",
     * "quality") and the fraction of it done (0 at its start, 1 at its end). */
    void (*progress)(void *user, const char *stage, double fraction);
    void *progress_user;
} cog_mesh_options;

void cog_mesh_options_init(cog_mesh_options *o);

/* Counters, per-stage seconds and the quality report (§5). Angles in
 * degrees: 3D dihedral angles, 2D triangle angles. */
typedef struct cog_mesh_stats {
    int64_t octree_cells, nodes, crossings, shifted, inserted, line_points, vertex_points;
    int64_t merged;             /* boundary points made one with a point a hair away */
    int64_t corrected;          /* points inserted by the correction */
    int64_t correction_left;    /* violations left when the budget ran out, plus the inserted
                                   points whose star (over 1024 cells) was too large to check
                                   (then COG_PARTIAL) */
    int32_t physical_delaunay;  /* 1: triangulated again in physical coordinates, where the
                                   lattice-unit triangulation had a cell of rounding-size
                                   volume with the other sign */
    int64_t retagged;           /* sliver cells retagged so that interfaces are manifold */
    int64_t region_calls, face_calls;
    double distance;            /* the approximation distance the refinement used (0: none) */
    double seconds_refine, seconds_shift, seconds_delaunay, seconds_correct, seconds_tag,
        seconds_extract, seconds_quality, seconds_total;
    int64_t non_delaunay;       /* interior facets (between two cells) whose opposite vertex is
                                   strictly inside the circumsphere (2D: circle), decided exactly
                                   on the output coordinates */
    int64_t non_delaunay_rounding; /* of those, violations under 1e-10 of the facet's scale:
                                   points cospherical in the Delaunay stage's lattice units whose
                                   physical coordinates were rounded apart */
    double min_angle, max_angle;
    double max_radius_edge, mean_radius_edge; /* circumradius / shortest edge */
    int64_t slivers;            /* tetrahedra with a dihedral angle below 5 degrees and a radius-edge
                                   ratio below 2 (flat without a short edge) */
    double circumcentre_inside; /* fraction of cells whose circumcentre lies in their own region */
    int64_t min_angle_histogram[18]; /* cells by their smallest angle, 10-degree bins */
    int64_t angle_under[3];     /* cells with an angle under 10, 15, 20 degrees */
    int64_t angle_over160;      /* cells with an angle over 160 degrees */
    int64_t boundary_facets;    /* interface and domain-boundary facets (2D: segments) */
    int64_t gabriel_facets;     /* of those, with no mesh vertex strictly inside the
                                   diametral sphere (2D: circle) */
    /* Optimisation (optimize): what it did and what it could not mend. */
    int64_t flips, smoothed, slid, opt_inserted;
    int64_t opt_collapsed;      /* vertices removed by edge contraction */
    int64_t opt_hair;           /* of those, hair edges contracted across the boundary's rules
                                   (where two interfaces run together: a pinched layer) */
    int64_t opt_left;           /* cells still under 15 degrees (or over 165) after it */
    double min_angle_raw, max_angle_raw; /* before the optimisation */
    double seconds_optimize;
    /* Boundary conforming (delaunay): points added on interfaces and the box,
     * encroached facets left when its budget ran out (then COG_PARTIAL). */
    int64_t conform_inserted, conform_left;
    double seconds_conform;
    /* The estimate the memory budget was checked against (cog_mesh_estimate;
     * 0 when ctx->memory_budget was not set). */
    double estimated_nodes, estimated_bytes;
} cog_mesh_stats;

/* The result: struct of arrays, owned by cog_mesh_free. Cells are
 * positively oriented; boundary facets are the facets between cells of
 * different labels and those on the domain boundary, oriented outward from
 * the cell of facet_labels[2f] (for two meshed labels the smaller one). */
typedef struct cog_mesh {
    int32_t dim;                /* 2 or 3 */
    cog_index nvertex;
    double *xyz;                /* [3*nvertex] (2D: z = 0) */
    cog_index ncell;
    cog_index *cells;           /* [(dim+1)*ncell] */
    int32_t *cell_label;        /* [ncell] original label values */
    cog_index nfacet;
    cog_index *facets;          /* [dim*nfacet] */
    int32_t *facet_face;        /* [nfacet] face id: 0..nface-1 a label pair of face_label;
                                   nface + i the domain boundary of label_value[i] */
    int32_t *facet_labels;      /* [2*nfacet] the label inside, the label beyond or COG_LABEL_OUTSIDE */
    int32_t nface;              /* the face table of facet_face: face f joins */
    int32_t *face_label;        /* [2*nface] face_label[2f] < face_label[2f+1] */
    int32_t nlabel;             /* labels meshed, ascending: */
    int32_t *label_value;       /* [nlabel] */
    double *label_volume;       /* [nlabel] volume (2D: area) of its cells */
    int64_t *label_cells;       /* [nlabel] */
    cog_index *vertex_raw;      /* a 3D optimised mesh's [nvertex]: the vertex of the mesh before the
                                   optimisation each one is (COG_NONE: one it inserted); else NULL */
    cog_mesh_stats stats;
} cog_mesh;

/* What a mesh of g with options o would cost, estimated before any work:
 * nodes, cells and the peak bytes cog_mesh_generate would allocate, and
 * the interface area (2D: length) they come from. From the sizes and
 * about 10^5 region calls along test lines (stereology), the same for the
 * same input. The nodes are those the pipeline triangulates (background
 * included); the outcome is typically within a factor 1.5 of the estimate,
 * from a tenth (flat layers) to four times (small blobs, structures thinner
 * than the voxel spacing). Not a 2D or 3D geometry: COG_ERR_ARG. */
typedef struct cog_mesh_cost {
    double nodes, cells, bytes;
    double interface;
} cog_mesh_cost;
cog_status cog_mesh_estimate(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *o,
                             cog_mesh_cost *cost);

/* Meshes geometry g. Returns COG_OK, COG_PARTIAL (a valid mesh, but the
 * correction budget ran out: stats.correction_left says how many boundary
 * crossings remain; ctx->message says so too), or an error with *out NULL.
 * With ctx->memory_budget set, a request whose cog_mesh_estimate exceeds
 * it is refused first (COG_ERR_LIMIT; the message gives the estimate).
 * Deterministic: the same geometry and options give the same mesh. */
cog_status cog_mesh_generate(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *o,
                             cog_mesh **out);
void cog_mesh_free(cog_mesh *m);

/* ------------------------------------------------------------------------ */
/* Geometry-based functions (Schmelzer, COG §2.5): a scalar image sampled    */
/* onto a mesh (sample.c).                                                   */

/* A scalar image (CT intensities, porosity, density) on an axis-aligned
 * grid in the coordinates of the mesh: value (i,j,k) at value[(k*ny + j)*nx
 * + i], placed at origin + (i*sx, j*sy, k*sz) as the voxels of a label
 * grid. nz = 1 for a 2D image. Owned by cog_scalar_grid_free (value is
 * malloc'ed; the struct itself is the caller's). */
typedef struct cog_scalar_grid {
    int32_t nx, ny, nz;
    double spacing[3];
    double origin[3];
    double *value;              /* [nx*ny*nz], finite */
} cog_scalar_grid;

void cog_scalar_grid_free(cog_scalar_grid *s);

/* The trilinear (nz = 1: bilinear) interpolation of s at x; x is clamped
 * to the box of the grid's sample positions first, so outside the grid
 * the value of the nearest border point is taken. */
double cog_scalar_grid_at(const cog_scalar_grid *s, const double x[3]);

/* What cog_mesh_sample did, cell by cell. */
typedef struct cog_sample_stats {
    int64_t cells_mean;         /* cells with voxel centres of their own label inside: their mean */
    int64_t cells_corner;       /* the rest: the same-label corners around the centroid */
    int64_t cells_near;         /* the rest: the nearest voxels of their label (within 2 voxels) */
    int64_t cells_free;         /* none of their label within 2 voxels: unrestricted value at the centroid */
    int64_t vertices_outside;   /* vertices more than half a sample spacing outside s (clamped) */
} cog_sample_stats;

/* Samples s onto mesh m made from the label grid `labels` (m in the
 * grid's coordinates, i.e. before any change of world frame):
 *  - point[nvertex] (NULL: not computed): cog_scalar_grid_at each vertex;
 *  - cell[ncell] (NULL: not computed): per region, so that values are
 *    discontinuous across interfaces (COG §2.5). For a cell of label L,
 *    the mean of s over the voxel centres of `labels` that have label L
 *    and lie in the closed cell (exact orientation tests). A cell that
 *    holds no such centre (small cells at interfaces) takes, at its
 *    centroid, the trilinear weights of the 4 (2D) or 8 voxel centres
 *    around it restricted to those of label L, renormalised; if none of
 *    them has label L, the mean over the voxels of label L in the
 *    smallest cube of (2r+1)^3 voxels (2D: squares), r = 0, 1, 2, around
 *    the voxel nearest the centroid that holds any; only if none lies
 *    that near, the unrestricted value at the centroid. A cell never
 *    takes a value from a voxel of another label while one of its own is
 *    within 2 voxels.
 * s at a voxel centre is the voxel's own value when s lies on the label
 * grid (same dimensions, spacing and origin), else cog_scalar_grid_at.
 * stats may be NULL. Deterministic; COG_ERR_ARG if m is neither 2D nor 3D
 * or s has no values. */
cog_status cog_mesh_sample(cog_context *ctx, const cog_mesh *m, const cog_labelgrid *labels,
                           const cog_scalar_grid *s, double *point, double *cell, cog_sample_stats *stats);

#ifdef __cplusplus
}
#endif
#endif /* COGMESH_H */
