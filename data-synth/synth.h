/*
 * synth.h: synthetic label volumes and images with analytic ground truth.
 *
 * Each shape is a label function defined in physical coordinates over the
 * box spanned by the voxel centres, [origin, origin + (n-1)*spacing]
 * (DESIGN.md, "Coordinates"). The shape is sized to that box with a margin
 * of two voxels in every axis (a quarter of the extent in grids of fewer
 * than nine voxels); it lives in physical coordinates, so anisotropic
 * spacing changes how it is sampled, not its form. A grid is sampled at
 * voxel centres: the label of a voxel is the analytic label of its centre.
 *
 * The ground truth is that of the continuous shape: exact closed forms
 * where they exist, otherwise composite Gauss-Legendre quadrature split at
 * every kink of the integrand (relative error below 1e-10). A mesher that
 * meshes the 0.5-isosurface of the interpolated indicator should match the
 * volumes within about 1% for structures at least ten voxels across.
 *
 * Measures in 2D (nz == 1): "volume" is an area, "surface" a length, and
 * "genus" is the number of holes of the region (its first Betti number).
 * In 3D "genus" is the sum of the genera of the components of the region's
 * boundary surface, the box boundary included (0 for a ball, 1 for a solid
 * torus and for the box around it).
 *
 * Shapes (cog_synth_shape_list prints the same):
 *   sphere    ball, label 1 in 0.                                      2D/3D
 *   shells    core 1, shell 2, shell 3 (concentric spheres) in 0.     2D/3D
 *   touching  two equal balls 1, 2 of radius R, centres c -+ 0.7 R e_x; the
 *             lens where they overlap is cut by the bisector plane x = c_x:
 *             a flat disc interface 1|2 of radius 0.714 R and a triple
 *             circle 0/1/2.                                            2D/3D
 *   torus     solid torus 1 in 0, axis z (genus 1).                        3D
 *   layers    L >= 4 folded layers 1..L filling the box (vertical axis z,
 *             y in 2D) cut by a planar normal fault with a throw.      2D/3D
 *   plate     axis-aligned plate exactly 2 voxels thick (z; y in 2D), its
 *             faces midway between voxel centres, label 1 in 0.        2D/3D
 *   blobs     50 separate balls of radius 2.5..3.5 voxels (of the largest
 *             spacing), gaps >= 2 voxels, placed from the seed; label 1,
 *             50 components.                                           2D/3D
 *   phantom   8 labels: a two-layer slab (1, 2) across the bottom, a body
 *             (3) with a skin (8), two touching organs (4, 5) inside it, a
 *             nested ball (6) in organ 4, a small ball (7) in the body;
 *             the slab's two planes are moved to the nearest plane midway
 *             between voxel centres.                                       3D
 *   profile   the layers shape as a 2D geological profile (nz must be 1),
 *             written as a colour image with a palette.                    2D
 *   abdomen   a CT-like liver case, meant for 440 x 350 x 165 voxels of
 *             0.62 x 0.62 x 1.33 mm: liver 1 (a rounded wedge, 12.6 % of
 *             the box there), a vessel tree 2 inside it, two tumours 3 (one
 *             label, two components), a thin capsule 4 around the liver;
 *             87 % background. See below.                                  3D
 *
 * Layers in detail (u = x, w = the vertical axis, box [ul,uh] x [wl,wh],
 * H = wh - wl, L layers): interface j = 1..L-1 is w = f_j(u) =
 * wl + H j/L + A sin(2 pi (u-ul)/lambda + 0.3 j) with A = 0.15 H/L and
 * lambda = (uh-ul)/1.5; the folds do not depend on y. The fault is the plane
 * w = wc + (u - uc) T through the box centre with T = tan(dip) =
 * max(tan 60 deg, 1.25 H/(uh-ul)). Above it (the hanging wall) the stack is
 * moved down by the throw t = 0.3 H/L: a point (u, w) there has the label
 * of (u, w + t) in the unfaulted stack. Layer l lies between f_{l-1} and
 * f_l (f_0 = -inf, f_L = +inf). Since t is less than the thinnest layer,
 * each layer is one connected region and only layers l, l+1 touch.
 *
 * Abdomen in detail. Lengths of two kinds: the organ and the tumours scale
 * with the box (m = its smallest half extent less the margin), the vessel
 * radii, the capsule and the gaps with the feature size F
 * (cog_synth_feature_size: the larger in-plane spacing unless p->feature
 * is set, so that a fixed F gives one continuous shape at every
 * resolution). The seed is not used.
 *   liver    P + rho B minus the tree and the tumours: P is a convex frustum
 *            of a triangular pyramid (six vertices placed in the box,
 *            oblique to the axes, the right end 2.5 times the left),
 *            rounded by a ball of radius rho = 0.38 m. Its signed distance
 *            is that of P minus rho; volume and area are Steiner
 *            polynomials V(r) = V + S r + M r^2/2 + 4 pi r^3/3, A(r) = S +
 *            M r + 4 pi r^2 of P (M: edge lengths times exterior angles).
 *   capsule  P + (rho + t) B minus P + rho B: a shell of exact thickness
 *            t = 1.75 F, thinner than a 1.33 mm slice at F = 0.62 mm, so
 *            that in such grids liver voxels meet background voxels (the
 *            grid's face table has a pair 0|1 the shape has not).
 *   vessels  15 capsules (segments with end balls) in four generations of
 *            radii 4, 2.52, 1.59, 1 F: each child leaves its parent's end
 *            at 45 degrees, siblings in a plane perpendicular to the
 *            parent's, lengths fixed fractions of m (siblings 1.08 and
 *            0.92 of it), cut where they would come within 4 F of the
 *            liver's surface. One component, no loops: genus 0.
 *   tumours  two balls of radii 0.13 m and 0.07 m.
 * The tree's union has closed forms because init checks, and fails with
 * COG_ERR_ARG where they do not hold (boxes with a side under about 87 F),
 * that a child meets only the end ball B of its parent (it turns by less
 * than acos(rc/rp)), siblings meet only inside B and cut disjoint caps from
 * it, and capsules that share no branch point, the tumours and the
 * liver's surface stay 3 F apart. Then each branch hides, of the child,
 * its volume inside B (a half ball plus discs of radius min(rc, sqrt(rp^2
 * - s^2))) and, of the surface, the child's back half sphere and side
 * inside B and the parent's cap cut by the child. All volumes and areas
 * are closed forms, exact to rounding (relative 1e-14); tests check them
 * against line integrals of exact chords (1e-5) and voxel counts.
 * The distance is exact except inside the tree's branch balls B, where
 * it is the deepest inscribed ball of any one capsule: a lower bound, zero
 * on the surface and 1-Lipschitz.
 */
#ifndef COG_SYNTH_H
#define COG_SYNTH_H

#include "cogmesh.h"

#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define COG_SYNTH_MAX_LABEL 16
#define COG_SYNTH_MAX_PAIR 32
#define COG_SYNTH_MAX_BALL 64
#define COG_SYNTH_BLOBS 50
#define COG_SYNTH_MAX_SEG 16

typedef struct cog_synth_params {
    char shape[32];             /* one of the names above */
    int32_t n[3];               /* grid dimensions; n[2] == 1 is 2D */
    double spacing[3];          /* > 0 */
    double origin[3];           /* centre of voxel (0,0,0) */
    char unit[16];              /* unit of spacing and origin ("mm", "micron") */
    uint64_t seed;              /* placement of the blobs */
    cog_sample_type type;       /* sample type of the grid (and of files written) */
    int32_t label_scale;        /* stored label = analytic label * label_scale (!= 0) */
    int32_t layers;             /* layers/profile: number of layers 4..12; 0 = 5 */
    double feature;             /* abdomen: the "voxel" of its vessel radii, capsule thickness
                                 * and gaps (physical); 0 = the larger in-plane spacing */
} cog_synth_params;

/* sphere, 64^3 voxels of 1 mm, origin 0, seed 1, uint8, scale 1. */
void cog_synth_params_init(cog_synth_params *p);

typedef struct cog_synth_label_truth {
    int32_t label;              /* stored label value (scaled) */
    double volume;              /* of the region inside the box (2D: area) */
    double surface;             /* interfaces with other labels inside the box (2D: length) */
    double box_surface;         /* the part of its boundary on the box boundary */
    int32_t components;         /* connected components of the region */
    int32_t genus;              /* see the file comment */
    char name[32];              /* "background", "core", "sandstone", ... */
    uint8_t rgb[3];             /* colour used for colour images and palettes */
} cog_synth_label_truth;

typedef struct cog_synth_pair_truth {
    int32_t a, b;               /* stored labels, a < b */
    double area;                /* measure of their common interface (2D: length) */
} cog_synth_pair_truth;

typedef struct cog_synth_truth {
    int dim;                    /* 2 or 3 */
    double box_lo[3], box_hi[3];/* the box spanned by the voxel centres */
    double box_volume;          /* its volume (2D: area) */
    int32_t nlabel;             /* labels, sorted by stored value */
    cog_synth_label_truth label[COG_SYNTH_MAX_LABEL];
    int32_t npair;              /* touching pairs, sorted by (a, b) */
    cog_synth_pair_truth pair[COG_SYNTH_MAX_PAIR];
} cog_synth_truth;

/* A shape compiled from its parameters: derived geometry plus the truth.
 * Plain data, no allocation, nothing to free; the fields after `truth` are
 * private to synth.c. */
typedef struct cog_synth_shape {
    cog_synth_params p;
    cog_synth_truth truth;
    int kind;
    int dim;
    double lo[3], hi[3], c[3];
    double r[4];                /* radii / lengths, meaning per shape */
    double plate_lo[3], plate_hi[3];
    int32_t nball;
    double ball[COG_SYNTH_MAX_BALL][4]; /* centre, radius */
    /* layers */
    int32_t nlayer;
    double lay_amp, lay_k, lay_t, lay_T, lay_uc, lay_wc;
    double lay_ua[COG_SYNTH_MAX_LABEL]; /* interface j meets the fault (footwall side) */
    double lay_ub[COG_SYNTH_MAX_LABEL]; /* ... and, moved down by the throw, hanging side */
    /* abdomen: frustum, its face planes and in-face edge planes, capsules */
    double ab_v[6][3];
    double ab_plane[5][4];      /* outward unit normal, offset */
    int8_t ab_fn[5], ab_fv[5][4];
    double ab_edge[5][4][4];    /* inward in-face normal of each face edge, offset */
    double ab_rho, ab_t, ab_f;
    double ab_lo[3], ab_hi[3];  /* bounding box of the capsule's outer surface */
    int32_t nseg;
    double seg[COG_SYNTH_MAX_SEG][7];   /* ends a, b, radius */
    double seg_lo[COG_SYNTH_MAX_SEG][3], seg_hi[COG_SYNTH_MAX_SEG][3];
    int32_t seg_parent[COG_SYNTH_MAX_SEG];
} cog_synth_shape;

/* The abdomen's feature size: p->feature, or the larger in-plane spacing
 * where that is 0. */
double cog_synth_feature_size(const cog_synth_params *p);

/* Validates the parameters and compiles the shape (truth included). Fails
 * with COG_ERR_ARG for an unknown shape, a grid too small for it, a shape of
 * the wrong dimension, non-positive spacing, or labels that do not fit the
 * sample type. */
cog_status cog_synth_shape_init(cog_context *ctx, const cog_synth_params *p, cog_synth_shape *s);

/* Stored label of the point x (physical; x[2] is ignored in 2D). */
int32_t cog_synth_shape_label(const cog_synth_shape *s, const double x[3]);

/* Euclidean distance from x to the nearest interface between two different
 * labels inside the box (the box boundary itself is no interface). */
double cog_synth_shape_distance(const cog_synth_shape *s, const double x[3]);

/* Samples the shape at the voxel centres into a new grid (spacing, origin,
 * unit and type from p) and analyses it (cog_labelgrid_analyze). *grid is
 * owned by the caller (cog_labelgrid_free); truth may be NULL. */
cog_status cog_synth_generate(cog_context *ctx, const cog_synth_params *p, cog_labelgrid **grid,
                              cog_synth_truth *truth);

/* Conveniences that compile the shape on each call (slow for blobs): the
 * label, INT32_MIN if p is invalid; the distance, NaN if p is invalid. */
int32_t cog_synth_label_at(const cog_synth_params *p, const double x[3]);
double cog_synth_surface_distance(const cog_synth_params *p, const double x[3]);

/* The shapes known: count, then name and one-line description of each;
 * NULL for an index out of range. */
int cog_synth_shape_count(void);
const char *cog_synth_shape_name(int i);
const char *cog_synth_shape_description(int i);

/* ------------------------------------------------------------------------ */
/* Writing a generated case (synth_write.c).                                  */

#include "image_write.h"

typedef enum cog_synth_format {
    COG_SYNTH_FORMAT_AUTO = 0,  /* from the path: .tif/.tiff, .raw, .png, else slices */
    COG_SYNTH_FORMAT_TIFF,
    COG_SYNTH_FORMAT_SLICES,
    COG_SYNTH_FORMAT_PNG,       /* 2D only; profile as colour + palette, others grey */
    COG_SYNTH_FORMAT_RAW
} cog_synth_format;

typedef struct cog_synth_write_options {
    cog_synth_format format;
    cog_tiff_write_options tiff; /* TIFF stacks and TIFF slices; tiff.type is ignored */
    char slice_ext[8];          /* "tif" (default), "png", "bmp" */
    int zero_pad;               /* slices: slice_0007 (1, default) or slice_7 (0) */
    int big_endian;             /* raw */
    int colour;                 /* png: -1 auto (profile only), 0 grey, 1 colour + palette */
    int32_t antialias;          /* colour png: k >= 2 paints each pixel with the mean colour of
                                 * the labels at k x k points spread evenly over it (as a drawing
                                 * program's anti-aliasing does), so that boundary pixels get
                                 * blended colours; 0 or 1 = the label of the pixel centre. The
                                 * grid and the truth are those of the pixel centres either way. */
} cog_synth_write_options;

void cog_synth_write_options_init(cog_synth_write_options *o);

/* The format the path implies: .tif/.tiff -> TIFF, .raw -> raw, .png ->
 * PNG, a path ending in '/' or without extension -> slices; otherwise
 * COG_SYNTH_FORMAT_AUTO (unknown). */
cog_synth_format cog_synth_format_from_path(const char *path);

/* Writes the grid to path in the chosen format, then path + ".json" (the
 * sidecar: shape, dims, spacing, origin, unit, type, the per-label truth and
 * the touching pairs; for raw also the byte order; for a colour PNG the
 * palette file). For a colour PNG the palette goes to path + ".palette",
 * one "#rrggbb LABEL name" a line. A slice folder's sidecar is the folder
 * name without trailing '/' + ".json". */
cog_status cog_synth_write(cog_context *ctx, const char *path, const cog_synth_params *p,
                           const cog_labelgrid *g, const cog_synth_truth *truth,
                           const cog_synth_write_options *o);

#ifdef __cplusplus
}
#endif
#endif
