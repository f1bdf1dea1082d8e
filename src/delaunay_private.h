/*
 * delaunay_private.h: the internal interface of the 2D and 3D Delaunay
 * triangulations (Schmelzer §7.3: Watson's algorithm on the final point
 * set, each point located by a walk from the simplex of its father node).
 *
 * Both kernels are incremental Bowyer-Watson with an infinite vertex, so the
 * hull of the triangulation is exactly the convex hull of the points. Every
 * decision uses exact predicates with symbolic perturbation
 * (predicates_private.h): cospherical (cocircular) points are resolved as
 * if each point's lift |p|^2 had been raised by an infinitesimal growing
 * with its vertex index. The triangulation is therefore a function of the
 * point set and the vertex numbering only, never of the insertion order.
 *
 * Storage is flat and index based (cog_index = int32): one record of 2K
 * entries per cell (K = 4 in 3D, 3 in 2D), the cell's vertices followed by
 * its neighbour links, so that a cell's whole topology is one cache line
 * (3D: 32 bytes, records aligned to 64):
 *   vertex j     of cell c: cell[2K*c + j], or COG_DT_INFINITE;
 *                cell[2K*c] == COG_NONE marks a free slot;
 *   link j       of cell c: cell[2K*c + K + j] = K*n + i: cell n is the
 *                neighbour across the facet opposite vertex j, and that
 *                facet is opposite vertex i in n.
 * Go through cog_dt3_cell_vertices / cog_dt3_cell_links (and the 2D ones),
 * which return pointers to the K vertices and the K links of a slot.
 * Finite cells are positively oriented (cog_orient3d / cog_orient2d > 0).
 * An infinite cell is oriented as if the infinite vertex were a point far
 * beyond its finite facet. Slots 0 .. nslot-1 are live or free; iterate
 * over them with cog_dt3_cell_finite (cog_dt2_cell_finite).
 *
 * Vertices are numbered in the order the points were passed to the insert
 * calls (0, 1, 2, ... over all calls) whatever order the kernel inserts them
 * in; later insertions never renumber earlier vertices. A point equal to
 * an earlier one (all coordinates equal) becomes a duplicate vertex: vdup[v]
 * is the lowest-numbered vertex at that position, vcell[v] is COG_NONE, and
 * v belongs to no cell (with hints, points go in in their numbering order;
 * without, the spatial order keeps equal points in numbering order).
 *
 * Degenerate input: the first insert call on an empty triangulation must
 * contain 4 points not in one plane (2D: 3 points not on one line); if it
 * does not, it fails with COG_ERR_ARG ("points are all coplanar", ...) and
 * leaves the triangulation empty. After that, any points may be added.
 *
 * Coordinates must be finite with magnitudes below 2^150 (exactness of the
 * predicates). A failure other than COG_ERR_ARG (out of memory, limit)
 * leaves the triangulation in an unspecified state: destroy it.
 * Distinct objects may be used from different threads at the same time.
 */
#ifndef COG_DELAUNAY_PRIVATE_H
#define COG_DELAUNAY_PRIVATE_H

#include "cogmesh.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

/* The vertex index that stands for the infinite vertex in cell records. */
#define COG_DT_INFINITE ((cog_index)-2)

/* Scratch of the cavity computation; internal. */
typedef struct cog_dt_hslot {
    uint64_t key;             /* edge (3D) / vertex (2D); COG_DT_HASH_EMPTY if free */
    cog_index val[2];         /* the two facet links that share the key */
} cog_dt_hslot;

#define COG_DT_HASH_EMPTY UINT64_MAX

typedef struct cog_dt_scratch {
    cog_index *queue;         /* conflict cells of the current insertion */
    size_t queue_cap;
    cog_index *bface;         /* boundary facets: K-1 vertices + outer link each */
    size_t bface_cap;         /* in records */
    cog_dt_hslot *hash;       /* for linking the new cells to each other */
    cog_index *hused;         /* the slots filled since the last linking */
    size_t nhused;
    size_t hcap;              /* power of two */
    size_t hmask;             /* the current insertion's part: a power of two minus 1 */
    int hshift;               /* 64 - log2(hmask + 1): multiplicative hash from the top bits */
} cog_dt_scratch;

/* ------------------------------------------------------------------------ */
/* 3D                                                                        */

typedef struct cog_dt3 {
    /* Read-only for users. */
    cog_index nv;             /* vertices, duplicates included */
    double *xyz;              /* [3*nv] coordinates */
    cog_index *vcell;         /* [nv] a live cell incident to v; COG_NONE for duplicates */
    cog_index *vdup;          /* [nv] v, or the earlier vertex that v duplicates */
    cog_index nslot;          /* cell slots 0..nslot-1 (live or free) */
    cog_index *cell;          /* [8*nslot] records: 4 vertices, 4 links 4*cell + facet */
    cog_index nduplicate;     /* duplicate vertices so far */

    /* Internal. */
    size_t vcap, ccap;
    cog_index free_head;      /* free slots threaded through their link 0 */
    cog_index nlive, ninf;    /* live cells, infinite cells among them */
    cog_index last;           /* last inserted vertex, the default walk start */
    uint64_t rng;
    /* During a renumbered insert call: internal vertex ifirst + i is the
     * call's point imap[i] (user vertex ifirst + imap[i]); NULL otherwise. */
    const cog_index *imap;
    cog_index ifirst;
    /* All coordinates so far are integers below 2^51 in magnitude: the
     * predicates' lattice forms apply. */
    bool integral;
    cog_dt_scratch s;
} cog_dt3;

/* An empty triangulation. Free with cog_dt3_destroy. */
cog_status cog_dt3_create(cog_context *ctx, cog_dt3 **out);
void cog_dt3_destroy(cog_dt3 *dt);

/* Makes room for n more points (and the about 6.7 n cells they create) so
 * that the following inserts do not reallocate. Optional. */
cog_status cog_dt3_reserve(cog_context *ctx, cog_dt3 *dt, size_t n);

/* Inserts n points (xyz[3*i..3*i+2]); they become vertices dt->nv ..
 * dt->nv + n - 1 (the old dt->nv is the first new index). hint may be NULL:
 * the points are then inserted in a spatial order (biased randomized
 * insertion order over a Hilbert curve). Otherwise hint[i] names, for point
 * i, a vertex (an earlier one, or an earlier point of this call) close to
 * it: its walk starts from a cell incident to that vertex, and points are
 * inserted in the given order. A hint that is COG_NONE, out of range or not
 * yet inserted falls back to the last inserted vertex. If nduplicate is not
 * NULL it receives the number of points of this call that repeat an earlier
 * point. */
cog_status cog_dt3_insert(cog_context *ctx, cog_dt3 *dt, size_t n, const double *xyz,
                          const cog_index *hint, size_t *nduplicate);

/* Number of finite tetrahedra. */
cog_index cog_dt3_ntet(const cog_dt3 *dt);

static inline bool cog_dt3_cell_finite(const cog_dt3 *dt, cog_index c)
{
    const cog_index *v = dt->cell + 8 * (size_t)c;
    return (v[0] | v[1] | v[2] | v[3]) >= 0;
}

/* The 4 vertices and the 4 neighbour links (4*cell + facet) of slot c.
 * Users go through these two, not through dt->cell, so that the storage
 * layout may change. */
static inline const cog_index *cog_dt3_cell_vertices(const cog_dt3 *dt, cog_index c)
{
    return dt->cell + 8 * (size_t)c;
}

static inline const cog_index *cog_dt3_cell_links(const cog_dt3 *dt, cog_index c)
{
    return dt->cell + 8 * (size_t)c + 4;
}

/* A finite cell incident to vertex v (v itself, or the vertex it
 * duplicates), or COG_NONE if v is out of range. */
cog_index cog_dt3_vertex_cell(const cog_dt3 *dt, cog_index v);

/* Writes the finite tetrahedra as a plain mesh: tet[4*t + j] vertex j of
 * tetrahedron t (positively oriented), neigh[4*t + j] the tetrahedron across
 * the face opposite vertex j or COG_NONE on the hull. Both buffers are the
 * caller's and hold 4 * cog_dt3_ntet(dt) entries; neigh may be NULL.
 * Tetrahedra are numbered in slot order. */
cog_status cog_dt3_export(cog_context *ctx, const cog_dt3 *dt, cog_index *tet, cog_index *neigh);

/* ------------------------------------------------------------------------ */
/* 2D: the same with triangles (K = 3); xy coordinates.                      */

typedef struct cog_dt2 {
    cog_index nv;
    double *xy;               /* [2*nv] */
    cog_index *vcell;
    cog_index *vdup;
    cog_index nslot;
    cog_index *cell;          /* [6*nslot] records: 3 vertices, 3 links 3*cell + edge */
    cog_index nduplicate;

    size_t vcap, ccap;
    cog_index free_head;
    cog_index nlive, ninf;
    cog_index last;
    uint64_t rng;
    const cog_index *imap;
    cog_index ifirst;
    /* All coordinates so far are integers below 2^51 in magnitude: the
     * predicates' lattice forms apply. */
    bool integral;
    cog_dt_scratch s;
} cog_dt2;

cog_status cog_dt2_create(cog_context *ctx, cog_dt2 **out);
void cog_dt2_destroy(cog_dt2 *dt);
cog_status cog_dt2_reserve(cog_context *ctx, cog_dt2 *dt, size_t n);
cog_status cog_dt2_insert(cog_context *ctx, cog_dt2 *dt, size_t n, const double *xy,
                          const cog_index *hint, size_t *nduplicate);
cog_index cog_dt2_ntri(const cog_dt2 *dt);

static inline bool cog_dt2_cell_finite(const cog_dt2 *dt, cog_index c)
{
    const cog_index *v = dt->cell + 6 * (size_t)c;
    return (v[0] | v[1] | v[2]) >= 0;
}

static inline const cog_index *cog_dt2_cell_vertices(const cog_dt2 *dt, cog_index c)
{
    return dt->cell + 6 * (size_t)c;
}

static inline const cog_index *cog_dt2_cell_links(const cog_dt2 *dt, cog_index c)
{
    return dt->cell + 6 * (size_t)c + 3;
}

cog_index cog_dt2_vertex_cell(const cog_dt2 *dt, cog_index v);
cog_status cog_dt2_export(cog_context *ctx, const cog_dt2 *dt, cog_index *tri, cog_index *neigh);

/* ------------------------------------------------------------------------ */
/* Shared by both kernels.                                                    */

/* Spatial insertion order of n points of dimension dim (2 or 3): rounds
 * of growing size (a biased randomized insertion order drawn from a hash of
 * the coordinates), each sorted along a Hilbert curve; equal points come
 * out adjacent and in index order. order[] receives a permutation of
 * 0..n-1. */
cog_status cog_dt_spatial_order(cog_context *ctx, const double *pts, int dim, size_t n,
                                cog_index *order);

void cog_dt_scratch_free(cog_dt_scratch *s);

/* Makes room in the scratch hash for `entries` keys (all slots are empty
 * between insertions). */
cog_status cog_dt_hash_begin(cog_context *ctx, cog_dt_scratch *s, size_t entries);

/* Grows an array of cell records of rec bytes each from *cap to at least
 * need records (by half again, capped at max), keeping the first `used`
 * records; aligned to 64 bytes so that no record straddles a cache line. */
cog_status cog_dt_grow_records(cog_context *ctx, void **p, size_t *cap, size_t used, size_t need,
                               size_t max, size_t rec, const char *what);

#endif
