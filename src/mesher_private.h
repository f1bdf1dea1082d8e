/*
 * mesher_private.h: the data the mesher's stages share (Schmelzer §7):
 * the anisotropic octree on an integer lattice (refine.c), its nodes with
 * their regions and shifts (shift.c), and the pipeline that turns them into
 * a Delaunay mesh (mesher.c). Not part of the public interface.
 *
 * The lattice: one unit u in every axis, so that lattice points are
 * integers in units of u and the Delaunay kernel, which sees the points
 * scaled by 1/u (a similarity: the same triangulation), decides the
 * massively cospherical octree configurations on its exact integer path.
 * The unit comes from the geometry's resolution alone (a quarter of the
 * smallest voxel spacing), not from the sizes asked for: the finest cells
 * of axis d are b_d units long, the largest whole number of units within
 * the interface size of that axis, so each axis gets its own interface
 * size to within a quarter voxel, and a coarser size never makes any axis
 * finer (with a unit taken from the sizes, rounding them to powers of two
 * of it did: a larger interface size in x could halve the cells in z).
 * Lattice point i along axis d sits at lo_d + i u, except i = n_d, the
 * last one, which is hi_d: the box is not a whole number of units long,
 * and the last interval is shorter. Cells of axis d are b_d 2^e units long
 * (e >= 0, the exponent of the cell); root cells have e = K_d (m_d of them
 * cover the box; those reaching past hi_d are clamped to it), and a cell
 * is split in one axis at a time into two halves (edges, not cells, are
 * refined: a cell can be fine in z and coarse in x) down to e = 0. A half
 * that lies beyond hi_d is absent. Nodes are lattice points, deduplicated
 * exactly through a hash of their (clamped) coordinates.
 */
#ifndef COG_MESHER_PRIVATE_H
#define COG_MESHER_PRIVATE_H

#include "util_private.h"

#include <stdbool.h>
#include <stdint.h>

#define COG_CELL_ABSENT ((cog_index)-2)

/* Node flags. */
#define COG_NODE_SHIFTED 1u   /* moved onto a boundary (face, line or vertex) */
#define COG_NODE_INSERTED 2u  /* not a lattice point: a boundary point added */

typedef struct cog_lattice {
    int dim;
    double lo[3], hi[3];
    double unit[3];           /* physical length of one lattice unit (u, all axes) */
    double frame[3];          /* the Delaunay stage's unit: u times the largest power of
                                 two that divides every base (lattice points stay
                                 integers, in as few units as that allows) */
    double weight[3];         /* the resolution per axis: a cell splits first where it
                                 is longest in these units */
    double fine;              /* the shortest finest cell edge, u min_d base[d]: the
                                 length scale of "a hair away" at boundaries */
    int32_t m[3];             /* root cells per axis */
    int32_t K[3];             /* root cells have exponent K */
    int32_t base[3];          /* the finest cells are base units long; a cell of
                                 exponent e is base 2^e */
    int32_t n[3];             /* index of the last lattice point, at hi */
} cog_lattice;

/* A growable open-addressing map from 64-bit keys to indices. */
typedef struct cog_keymap {
    uint64_t *key;
    cog_index *val;           /* COG_NONE marks an empty slot */
    size_t cap, count;
} cog_keymap;

/* The value of k, or COG_NONE. */
cog_index cog_keymap_get(const cog_keymap *m, uint64_t k);
/* Inserts k -> v unless k is present; returns the value now stored in *out. */
cog_status cog_keymap_put(cog_context *ctx, cog_keymap *m, uint64_t k, cog_index v, cog_index *out);
void cog_keymap_free(cog_keymap *m);

/* The octree and its nodes, struct of arrays. */
typedef struct cog_octree {
    cog_lattice lat;
    const cog_geometry *geo;

    /* Cells. Children of a split cell are child[c] and child[c] + 1. */
    cog_index ncell;
    size_t cell_cap;
    int32_t *cell_lo;         /* [3*cap] lattice corner */
    int8_t *cell_ex;          /* [3*cap] size exponents */
    cog_index *cell_child;    /* [cap] first child, COG_NONE for a leaf,
                                 COG_CELL_ABSENT for a half beyond the box */
    uint8_t *cell_deep;       /* [cap] 1: a leaf deep inside one dropped label (its corners
                                 and every voxel it sees are of that label), set when the
                                 refinement decides the leaf */

    /* Nodes: lattice points in creation order (coarse before fine). */
    cog_index nnode;
    size_t node_cap;
    int32_t *node_ijk;        /* [3*cap] lattice coordinates (inserted: nearest) */
    double *node_xyz;         /* [3*cap] physical position (after shifts) */
    int32_t *node_region;     /* [cap] region of the lattice position */
    int64_t *node_hint;       /* [cap] search hint of the geometry */
    cog_index *node_father;   /* [cap] an earlier node close by, or COG_NONE */
    uint8_t *node_flags;      /* [cap] COG_NODE_* */
    int32_t *node_beyond;     /* [cap] a boundary point's region on the far side of
                                 the face it was placed on, or COG_NONE (unknown,
                                 or several: line and vertex points) */
    cog_keymap node_of;       /* lattice key -> node */

    int64_t region_calls, box_calls, face_calls, line_calls, vertex_calls;
} cog_octree;

/* A boundary point found on a segment, lattice rectangle or triangle lies
 * in the axis planes its n corner nodes share; the geometry's answer may be
 * off by rounding there. Those coordinates of x are set to the nodes' own,
 * bit for bit: points of one flat interface then stay exactly coplanar, so
 * the Delaunay stage (in lattice units) and the physical mesh see the same
 * degeneracies and no cell is flat in one and not in the other. */
static inline void cog_keep_planes(const cog_node *const *on, int n, double x[3])
{
    for (int d = 0; d < 3; d++) {
        bool same = true;
        for (int i = 1; i < n && same; i++)
            same = on[i]->x[d] == on[0]->x[d];
        if (same)
            x[d] = on[0]->x[d];
    }
}

/* Refinement parameters, already resolved to physical sizes. */
/* The min-pyramid of a size field (size_field.c): level 0 is the field's
 * own samples (not owned), level l the minimum over blocks of 2^l samples
 * a side; the top level is one block. */
#define COG_SIZE_LEVELS 33
typedef struct cog_size_pyramid {
    const cog_scalar_grid *grid;
    int nlevel;
    int32_t n[COG_SIZE_LEVELS][3];
    double *level[COG_SIZE_LEVELS]; /* [0] is the grid's, not owned */
    double vmin, vmax;        /* the field's smallest and largest sample */
} cog_size_pyramid;

/* Builds p over s (which must outlive it): COG_ERR_ARG with one sentence
 * naming the voxel if a sample is not a finite length > 0 or the spacing
 * is not positive. */
cog_status cog_size_pyramid_build(cog_context *ctx, cog_size_pyramid *p, const cog_scalar_grid *s);
void cog_size_pyramid_free(cog_size_pyramid *p);
/* Bytes of the levels above the field (what the build allocates). */
size_t cog_size_pyramid_bytes(const cog_scalar_grid *s);
/* min(cap, the smallest sample of the interpolation cells that the
 * physical box [lo, hi] meets): a lower bound of the field anywhere in
 * the box. A box beyond the field's samples along an axis gets cap (no
 * constraint); an axis of one sample is constant. */
double cog_size_pyramid_min(const cog_size_pyramid *p, const double lo[3], const double hi[3], double cap);

typedef struct cog_refine_params {
    double size;              /* maximal edge length */
    const cog_size_pyramid *size_field; /* desired maximal edge lengths per point, or NULL */
    int32_t nlabel_size;
    const int32_t *label_size_label;
    const double *label_size;
    double distance;          /* the distance criterion: an interface cell is split only
                                 where that moves the boundary by more (0: none, every
                                 interface down to its size) */
    double max_aspect;        /* 0: none */
    int32_t grading;          /* balance reach in own edge lengths (0: face neighbours) */
    int isotropic;
    void (*progress)(void *user, const char *stage, double fraction);
    void *progress_user;
    int32_t ndrop;            /* labels not meshed (dropped from the output): a cell deep */
    const int32_t *drop;      /* inside one of them is not refined by size (only the
                                 regularization grades it next to finer cells); none with
                                 ndrop 0 */
    double guard_shrink[3];   /* the topology guard looks for labels in the cell
                                 shrunk by this much per side (the geometry's
                                 resolution: then it sees the labels whose voxel
                                 centres lie in the cell, not those of neighbours) */
} cog_refine_params;

static inline uint64_t cog_lattice_key(int32_t i, int32_t j, int32_t k)
{
    return ((uint64_t)(uint32_t)i << 42) | ((uint64_t)(uint32_t)j << 21) | (uint64_t)(uint32_t)k;
}

/* Length in lattice units of a cell edge of exponent e along axis d. */
static inline int32_t cog_lattice_len(const cog_lattice *lat, int d, int e)
{
    return lat->base[d] << e;
}

/* Clamps lattice coordinates to the box. */
static inline void cog_lattice_clamp(const cog_lattice *lat, int32_t ijk[3])
{
    for (int d = 0; d < 3; d++)
        if (ijk[d] > lat->n[d])
            ijk[d] = lat->n[d];
}

static inline void cog_lattice_point(const cog_lattice *lat, const int32_t ijk[3], double x[3])
{
    for (int d = 0; d < 3; d++)
        x[d] = d >= lat->dim ? 0.0 : ijk[d] >= lat->n[d] ? lat->hi[d] : lat->lo[d] + lat->unit[d] * ijk[d];
}

/* Sets up the lattice for the geometry's box: interface sizes hb[] per axis,
 * the maximal edge length, and the geometry's resolution per axis (the
 * voxel spacing: the unit comes from the smallest, at most min hb; and a
 * cell is split first along its longest edge in units of it). */
cog_status cog_lattice_init(cog_context *ctx, cog_lattice *lat, const cog_geometry *geo,
                            const double hb[3], double size, const double res[3]);

cog_status cog_octree_init(cog_context *ctx, cog_octree *t, const cog_lattice *lat,
                           const cog_geometry *geo);
/* Frees the cells and the lattice map, keeping the nodes (after the shift,
 * points are only added with cog_octree_add_point). */
void cog_octree_drop_cells(cog_octree *t);
void cog_octree_free(cog_octree *t);

/* The node at lattice point ijk, created (and classified, with father as the
 * search start) if new. */
cog_status cog_octree_node(cog_context *ctx, cog_octree *t, const int32_t ijk[3], cog_index father,
                           cog_index *out);

/* Appends a node that is not a lattice point (a boundary point). */
cog_status cog_octree_add_point(cog_context *ctx, cog_octree *t, const double x[3], cog_index father,
                                cog_index *out);

/* Refinement (§7.1): criteria, regularization, topology guard. */
cog_status cog_refine(cog_context *ctx, cog_octree *t, const cog_refine_params *p);

/* COG_ERR_LIMIT with one sentence if cog_mesh_estimate exceeds
 * ctx->memory_budget, else COG_OK; *cost is the estimate (zeros when no
 * budget is set: then nothing is estimated). estimate.c. */
cog_status cog_mesh_check_budget(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *o,
                                 cog_mesh_cost *cost);

/* Leaves overlapping the half-open lattice box [lo, hi), appended to *out. */
cog_status cog_octree_leaves_in_box(cog_context *ctx, const cog_octree *t, const int32_t lo[3],
                                    const int32_t hi[3], cog_index **out, size_t *n, size_t *cap);

/* Boundary shift (§7.2): faces, then triple lines, then quadruple points. */
typedef struct cog_shift_stats {
    int64_t crossings, shifted, inserted, line_points, vertex_points;
    int64_t merged; /* boundary points made one with a point a hair away */
} cog_shift_stats;
cog_status cog_shift(cog_context *ctx, cog_octree *t, cog_shift_stats *st);

/* The per-axis interface sizes hb (equal with the isotropic switch) and the
 * maximal edge length the options give for geometry g (mesher.c). */
void cog_mesh_sizes(const cog_geometry *g, const cog_mesh_options *o, double hb[3], double *size);
/* The geometry's resolution per axis for the lattice (mesher.c): the voxel
 * spacing of boundary_axis, whatever the sizes asked for; returns the
 * smallest. */
double cog_mesh_resolution(const cog_geometry *g, const cog_mesh_options *o, double res[3]);

#endif
