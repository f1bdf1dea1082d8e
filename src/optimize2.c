/*
 * optimize2.c: finite-element quality for triangle meshes (DESIGN
 * "Optimisation, two contracts"), run on the extracted 2D mesh.
 *
 * The method is Delaunay refinement after Ruppert ("A Delaunay refinement
 * algorithm for quality 2-dimensional mesh generation", J. Algorithms 18,
 * 1995) in the form Shewchuk gives it ("Delaunay refinement algorithms for
 * triangular mesh generation", CGTA 22, 2002): the interfaces (segments
 * between cells of different labels) and the box sides are the
 * constraints. Lawson flips that never cross a segment first make the mesh
 * the constrained Delaunay triangulation in the metric the cells are judged
 * in (the pipeline's is Delaunay in lattice units). Then every triangle whose
 * smallest angle is under the target gets its circumcentre inserted, unless
 * the circumcentre lies beyond a segment or encroaches one (lies inside its
 * diametral circle): that segment is split instead. A box segment is split
 * at its midpoint (exact on the box side). An interface segment is split
 * where the geometry's face call along the normal through its midpoint
 * crosses the classification boundary, so that every interface vertex stays
 * on the boundary (Schmelzer's face call, §3.3); a split whose point would
 * leave the two triangles beside the segment is refused. After each
 * insertion Lawson flips restore the constrained Delaunay property.
 *
 * Anisotropy made on purpose is kept (DESIGN: a cell 8 long and 1 high in
 * an octree of such cells is well shaped): every test (angles, circles,
 * circumcentres, encroachment, flips) is made in the local metric of the
 * octree sizes, an axis scaling per cell, in which Delaunay refinement is
 * the plain one of the scaled points. With equal per-axis interface sizes
 * the metric is the physical one (see stretch_of).
 *
 * Ruppert's algorithm does not terminate near small input angles; here
 * those are where interfaces meet each other or the box at a junction. A
 * triangle whose small angle lies between two segments is left alone (no
 * insertion can mend it), and the insertions are bounded by a budget
 * proportional to the vertex count. Smoothing and sliding of vertices are
 * not needed here: on the label images measured, refinement alone reaches
 * the target wherever no input angle forbids it, and at an input angle the
 * corner vertices are fixed anyway.
 *
 * Labels, segments (interfaces and their junctions), components and
 * conformity are kept by construction: a flip joins and re-cuts two
 * triangles of one label, an insertion splits triangles of one label, a
 * segment split keeps the label on each side. Every operation is checked
 * with the exact orientation predicate. Deterministic: triangles are
 * visited in a fixed order, new cells are appended.
 */
#include "mesher_private.h"
#include "optimize_private.h"
#include "predicates_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* The angle the refinement aims at, with a margin over the promised 25
 * degrees so that rounding in anyone's angle computation stays above it. */
#define TARGET_DEG 25.3
/* Insertions allowed per vertex of the input mesh. */
#define BUDGET_PER_VERTEX 4
/* Flips allowed per cell (a guard: Lawson's flips in a varying metric). */
#define FLIPS_PER_CELL 64

typedef struct tri2 {
    cog_context *ctx;
    const cog_geometry *g;
    cog_mesh *m;      /* its xyz, cells and cell_label arrays are worked on in place */
    cog_index nv;
    size_t cap_v;
    double *xyz;      /* [3*nv] physical, z = 0 (m->xyz) */
    cog_index nt;
    size_t cap_t;
    cog_index *tv;    /* [3*nt] counter-clockwise; half-edge e joins tv[e+1], tv[e+2] (m->cells) */
    cog_index *tn;    /* [3*nt] half-edge across (3*t + e), or COG_NONE on the hull */
    int32_t *tf;      /* [3*nt] face id of a segment (as m->facet_face) */
    int32_t *tl;      /* [nt] label (m->cell_label) */
    int32_t nface;    /* the mesh's face table, for the label beyond a hull segment */
    const int32_t *face_label;
    uint8_t *inq;     /* [nt] bit 1: queued for refinement; bit 2: in the cavity being searched */
    cog_index *queue; /* bad triangles, FIFO */
    size_t nq, headq, cap_q;
    cog_index *stack; /* half-edges to test for a flip */
    size_t ns, cap_s;
    double cos_target, tan_half_target;
    int64_t flips, inserted, flip_cap;
    /* The metric (see stretch): without one, every stretch is 1. */
    bool aniso;
    double r_lo, r_hi; /* bounds of a stretch */
} tri2;

typedef struct half {
    cog_index nb;
    int32_t face;
} half;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

static inline const double *P(const tri2 *s, cog_index v)
{
    return s->xyz + 3 * (size_t)v;
}

static inline cog_index V(const tri2 *s, cog_index t, int i)
{
    return s->tv[3 * (size_t)t + (size_t)(i % 3)];
}

/* A segment: the hull, or cells of different labels on its sides. */
static inline bool constrained(const tri2 *s, cog_index h)
{
    cog_index n = s->tn[h];
    return n == COG_NONE || s->tl[n / 3] != s->tl[h / 3];
}

/* The label beyond half-edge h: the neighbour's, or on the hull the other
 * label of its face (an unmeshed background label), or outside the box. */
static int32_t beyond(const tri2 *s, cog_index h)
{
    if (s->tn[h] != COG_NONE)
        return s->tl[s->tn[h] / 3];
    int32_t f = s->tf[h];
    if (f < 0 || f >= s->nface)
        return COG_LABEL_OUTSIDE;
    return s->face_label[2 * f] == s->tl[h / 3] ? s->face_label[2 * f + 1] : s->face_label[2 * f];
}

static inline int orient(const tri2 *s, cog_index a, cog_index b, const double *c)
{
    return cog_orient2d(P(s, a), P(s, b), c);
}

static half save(const tri2 *s, cog_index h)
{
    half r = {s->tn[h], s->tf[h]};
    return r;
}

/* Gives half-edge h the outer side r, and r's neighbour the way back. */
static void attach(tri2 *s, cog_index h, half r)
{
    s->tn[h] = r.nb;
    s->tf[h] = r.face;
    if (r.nb != COG_NONE)
        s->tn[r.nb] = h;
}

static void join(tri2 *s, cog_index h, cog_index k)
{
    s->tn[h] = k;
    s->tn[k] = h;
    s->tf[h] = s->tf[k] = COG_NONE;
}

/* Joins two new half-edges that are the two sides of a piece of a split
 * segment with the attributes r of the segment. */
static void join_segment(tri2 *s, cog_index h, cog_index k, half r)
{
    s->tn[h] = k;
    s->tn[k] = h;
    s->tf[h] = s->tf[k] = r.face;
}

static void set_tri(tri2 *s, cog_index t, cog_index a, cog_index b, cog_index c, int32_t label)
{
    s->tv[3 * (size_t)t] = a;
    s->tv[3 * (size_t)t + 1] = b;
    s->tv[3 * (size_t)t + 2] = c;
    s->tl[t] = label;
}

static cog_status grow_tris(tri2 *s, size_t need)
{
    if (need <= s->cap_t)
        return COG_OK;
    size_t c = s->cap_t, c0 = s->cap_t;
    cog_status st;
    st = cog_grow(s->ctx, (void **)&s->tv, &c, need, 3 * sizeof *s->tv, "optimiser cells");
    s->m->cells = s->tv;
    if (st != COG_OK)
        return st;
    c = c0;
    if ((st = cog_grow(s->ctx, (void **)&s->tn, &c, need, 3 * sizeof *s->tn, "optimiser cells")) != COG_OK)
        return st;
    c = c0;
    if ((st = cog_grow(s->ctx, (void **)&s->tf, &c, need, 3 * sizeof *s->tf, "optimiser cells")) != COG_OK)
        return st;
    c = c0;
    st = cog_grow(s->ctx, (void **)&s->tl, &c, need, sizeof *s->tl, "optimiser cells");
    s->m->cell_label = s->tl;
    if (st != COG_OK)
        return st;
    c = c0;
    if ((st = cog_grow(s->ctx, (void **)&s->inq, &c, need, sizeof *s->inq, "optimiser cells")) != COG_OK)
        return st;
    memset(s->inq + c0, 0, c - c0);
    s->cap_t = c;
    return COG_OK;
}

static cog_status grow_vertices(tri2 *s, size_t need)
{
    if (need <= s->cap_v)
        return COG_OK;
    size_t c = s->cap_v;
    cog_status st = cog_grow(s->ctx, (void **)&s->xyz, &c, need, 3 * sizeof *s->xyz, "optimiser vertices");
    s->m->xyz = s->xyz;
    if (st != COG_OK)
        return st;
    s->cap_v = c;
    return COG_OK;
}

static cog_status add_vertex(tri2 *s, const double x[2], cog_index *out)
{
    if (s->nv == COG_INDEX_MAX)
        return cog_fail(s->ctx, COG_ERR_LIMIT, "optimiser: more vertices than an index can count");
    cog_status st = grow_vertices(s, (size_t)s->nv + 1);
    if (st != COG_OK)
        return st;
    cog_index v = s->nv++;
    s->xyz[3 * (size_t)v] = x[0];
    s->xyz[3 * (size_t)v + 1] = x[1];
    s->xyz[3 * (size_t)v + 2] = 0;
    *out = v;
    return COG_OK;
}

static cog_status new_tris(tri2 *s, int k, cog_index *first)
{
    if ((size_t)s->nt + (size_t)k > (size_t)COG_INDEX_MAX / 3)
        return cog_fail(s->ctx, COG_ERR_LIMIT, "optimiser: more cells than an index can count");
    cog_status st = grow_tris(s, (size_t)s->nt + (size_t)k);
    if (st != COG_OK)
        return st;
    *first = s->nt;
    s->nt += k;
    return COG_OK;
}

/* ---- the metric --------------------------------------------------------------- */

/* A cell is judged in the coordinates (x / hx, y / hy) of the octree sizes
 * hx, hy where it lies, or, up to a common factor that changes no angle and
 * no circle test, in (x, r y) with the stretch r = hx / hy. Orientation is
 * the same in every such scaling, so the exact predicates still work on the
 * physical coordinates.
 *
 * The mesh no longer carries the octree, but its cells are the octree's
 * rectangles cut in two, or fans of them at hanging nodes, whose bounding
 * boxes are the octree cells there: hx, hy are the extents of the bounding
 * box of the cell (of the quadrilateral, for a flip). So that no axis-thin
 * sliver can pass for a rectangle, the stretch is kept between 1 and the
 * ratio rho of the per-axis interface sizes: the anisotropy asked for
 * through them (oblong pixels) is respected, up to the finest cells' shape
 * hb_x by hb_y, and where the sizes are equal (square pixels, the isotropic
 * switch) the metric is the physical one and plain angles are judged. Near
 * interfaces, where the octree is at its finest and cells hb_x by hb_y or
 * longer, this is the octree's metric; a cell thin across the diagonal of
 * its box stays thin in it. */
static double stretch_of(const tri2 *s, const cog_index *v, int n)
{
    if (!s->aniso)
        return 1;
    double lo[2] = {INFINITY, INFINITY}, hi[2] = {-INFINITY, -INFINITY};
    for (int i = 0; i < n; i++)
        for (int d = 0; d < 2; d++) {
            lo[d] = fmin(lo[d], P(s, v[i])[d]);
            hi[d] = fmax(hi[d], P(s, v[i])[d]);
        }
    double r = (hi[0] - lo[0]) / (hi[1] - lo[1]);
    if (isnan(r))
        r = 1;
    return fmin(s->r_hi, fmax(s->r_lo, r));
}

static inline double stretch(const tri2 *s, cog_index t)
{
    return stretch_of(s, s->tv + 3 * (size_t)t, 3);
}

static inline void scaled(const double *p, double r, double q[2])
{
    q[0] = p[0];
    q[1] = p[1] * r;
}

/* ---- quality ---------------------------------------------------------------- */

/* Cosine of the smallest angle (the one opposite the shortest edge) and
 * its corner, in the metric of stretch r. Degenerate triangles give 1. */
static double min_angle_cos(const tri2 *s, cog_index t, double r, int *corner)
{
    double l2[3];
    for (int i = 0; i < 3; i++) {
        const double *p = P(s, V(s, t, i + 1)), *q = P(s, V(s, t, i + 2));
        double dx = q[0] - p[0], dy = (q[1] - p[1]) * r;
        l2[i] = dx * dx + dy * dy;
    }
    int i = 0;
    if (l2[1] < l2[i])
        i = 1;
    if (l2[2] < l2[i])
        i = 2;
    *corner = i;
    double b2 = l2[(i + 1) % 3], c2 = l2[(i + 2) % 3];
    if (!(b2 > 0 && c2 > 0))
        return 1;
    return (b2 + c2 - l2[i]) / (2 * sqrt(b2 * c2));
}

/* Cosine of the largest angle (opposite the longest edge). */
static double max_angle_cos(const tri2 *s, cog_index t)
{
    double l2[3];
    for (int i = 0; i < 3; i++) {
        const double *p = P(s, V(s, t, i + 1)), *q = P(s, V(s, t, i + 2));
        double dx = q[0] - p[0], dy = q[1] - p[1];
        l2[i] = dx * dx + dy * dy;
    }
    int i = 0;
    if (l2[1] > l2[i])
        i = 1;
    if (l2[2] > l2[i])
        i = 2;
    double b2 = l2[(i + 1) % 3], c2 = l2[(i + 2) % 3];
    if (!(b2 > 0 && c2 > 0))
        return -1;
    return (b2 + c2 - l2[i]) / (2 * sqrt(b2 * c2));
}

static bool bad(const tri2 *s, cog_index t)
{
    int corner;
    return min_angle_cos(s, t, stretch(s, t), &corner) > s->cos_target;
}

/* Bad, and its small angle does not lie between two segments (an input
 * angle that no insertion can open: such a cell stays as it is). */
static bool refinable(const tri2 *s, cog_index t)
{
    int i;
    if (min_angle_cos(s, t, stretch(s, t), &i) <= s->cos_target)
        return false;
    return !(constrained(s, 3 * t + (i + 1) % 3) && constrained(s, 3 * t + (i + 2) % 3));
}

static cog_status enqueue(tri2 *s, cog_index t)
{
    if ((s->inq[t] & 1) || !bad(s, t))
        return COG_OK;
    cog_status st = cog_grow(s->ctx, (void **)&s->queue, &s->cap_q, s->nq + 1, sizeof *s->queue, "optimiser queue");
    if (st != COG_OK)
        return st;
    s->queue[s->nq++] = t;
    s->inq[t] = 1;
    return COG_OK;
}

/* ---- flips -------------------------------------------------------------------- */

/* d lies inside the circle through the counter-clockwise a b c by more than
 * the rounding error of the determinant can explain. Ties and near-ties
 * (the cocircular lattice squares of the octree) count as outside: a flip
 * there gains nothing, and the exact predicate would be slow on them. */
static bool surely_inside(const double *a, const double *b, const double *c, const double *d)
{
    double adx = a[0] - d[0], ady = a[1] - d[1], bdx = b[0] - d[0], bdy = b[1] - d[1];
    double cdx = c[0] - d[0], cdy = c[1] - d[1];
    double bc = bdx * cdy - cdx * bdy, ca = cdx * ady - adx * cdy, ab = adx * bdy - bdx * ady;
    double al = adx * adx + ady * ady, bl = bdx * bdx + bdy * bdy, cl = cdx * cdx + cdy * cdy;
    double det = al * bc + bl * ca + cl * ab;
    double perm = al * (fabs(bdx * cdy) + fabs(cdx * bdy)) + bl * (fabs(cdx * ady) + fabs(adx * cdy)) +
                  cl * (fabs(adx * bdy) + fabs(bdx * ady));
    /* Shewchuk's bound on the rounding error of this evaluation,
     * (10 + 96 eps) eps times the permanent, rounded up. */
    return det > 2.5e-15 * perm;
}

/* The same in the metric of stretch r. */
static bool surely_inside_in(const double *a, const double *b, const double *c, const double *d, double r)
{
    if (r == 1)
        return surely_inside(a, b, c, d);
    double as[2], bs[2], cs[2], ds[2];
    scaled(a, r, as);
    scaled(b, r, bs);
    scaled(c, r, cs);
    scaled(d, r, ds);
    return surely_inside(as, bs, cs, ds);
}

static cog_status push_edge(tri2 *s, cog_index h)
{
    cog_status st = cog_grow(s->ctx, (void **)&s->stack, &s->cap_s, s->ns + 1, sizeof *s->stack, "optimiser stack");
    if (st == COG_OK)
        s->stack[s->ns++] = h;
    return st;
}

/* Flips half-edge h = 3t + j (a = corner j of t, edge b c) with the cell u
 * beyond it (corner d): t becomes a b d, u becomes a d c. */
static void flip(tri2 *s, cog_index h)
{
    cog_index t = h / 3, j = h % 3, k = s->tn[h], u = k / 3, kk = k % 3;
    cog_index a = V(s, t, j), b = V(s, t, j + 1), c = V(s, t, j + 2), d = V(s, u, kk);
    half ca = save(s, 3 * t + (j + 1) % 3), ab = save(s, 3 * t + (j + 2) % 3);
    half bd = save(s, 3 * u + (kk + 1) % 3), dc = save(s, 3 * u + (kk + 2) % 3);
    int32_t label = s->tl[t];
    set_tri(s, t, a, b, d, label);
    set_tri(s, u, a, d, c, label);
    attach(s, 3 * t, bd);
    join(s, 3 * t + 1, 3 * u + 2);
    attach(s, 3 * t + 2, ab);
    attach(s, 3 * u, dc);
    attach(s, 3 * u + 1, ca);
    s->flips++;
}

/* Lawson's flips on the stacked half-edges until every tested edge that is
 * no segment is locally Delaunay; changed cells are queued if bad. An edge
 * is tested in the metric of its quadrilateral (from the bounding box of
 * its four vertices), which both diagonals share, so a flip is never undone
 * by the test of the edge it made. In a metric that varies from cell to
 * cell Lawson's flips need not end, hence the cap (far from reached on the
 * meshes measured). */
static cog_status legalize(tri2 *s)
{
    cog_status st;
    while (s->ns > 0) {
        cog_index h = s->stack[--s->ns];
        if (constrained(s, h))
            continue;
        if (s->flips >= s->flip_cap) {
            s->ns = 0;
            break;
        }
        cog_index t = h / 3, k = s->tn[h], u = k / 3;
        cog_index d = V(s, u, k % 3);
        cog_index a = V(s, t, h % 3), b = V(s, t, h % 3 + 1), c = V(s, t, h % 3 + 2);
        cog_index quad[4] = {a, b, c, d};
        double r = stretch_of(s, quad, 4);
        if (!surely_inside_in(P(s, V(s, t, 0)), P(s, V(s, t, 1)), P(s, V(s, t, 2)), P(s, d), r))
            continue;
        if (orient(s, a, b, P(s, d)) <= 0 || orient(s, a, d, P(s, c)) <= 0)
            continue;
        flip(s, h);
        if ((st = push_edge(s, 3 * t)) != COG_OK || (st = push_edge(s, 3 * t + 2)) != COG_OK ||
            (st = push_edge(s, 3 * u)) != COG_OK || (st = push_edge(s, 3 * u + 1)) != COG_OK ||
            (st = enqueue(s, t)) != COG_OK || (st = enqueue(s, u)) != COG_OK)
            return st;
    }
    return COG_OK;
}

/* ---- insertion ------------------------------------------------------------- */

/* Splits cell t (3t + 0..2) at the point p strictly inside it. */
static cog_status split_cell(tri2 *s, cog_index t, cog_index p)
{
    cog_index f = COG_NONE;
    cog_status st = new_tris(s, 2, &f);
    if (st != COG_OK)
        return st;
    cog_index a = V(s, t, 0), b = V(s, t, 1), c = V(s, t, 2);
    half bc = save(s, 3 * t), ca = save(s, 3 * t + 1), ab = save(s, 3 * t + 2);
    int32_t label = s->tl[t];
    cog_index t1 = f, t2 = f + 1;
    set_tri(s, t, p, b, c, label);
    set_tri(s, t1, a, p, c, label);
    set_tri(s, t2, a, b, p, label);
    attach(s, 3 * t, bc);
    attach(s, 3 * t1 + 1, ca);
    attach(s, 3 * t2 + 2, ab);
    join(s, 3 * t + 1, 3 * t1);
    join(s, 3 * t + 2, 3 * t2);
    join(s, 3 * t1 + 2, 3 * t2 + 1);
    cog_index opp[3] = {3 * t, 3 * t1 + 1, 3 * t2 + 2}, cell[3] = {t, t1, t2};
    for (int i = 0; i < 3; i++)
        if ((st = push_edge(s, opp[i])) != COG_OK || (st = enqueue(s, cell[i])) != COG_OK)
            return st;
    return legalize(s);
}

/* Splits half-edge h = 3t + j (edge b c, corner a) at the point p on or
 * near it, and the cell beyond (corner d) if there is one. A segment stays
 * a segment in both pieces. */
static cog_status split_edge(tri2 *s, cog_index h, cog_index p)
{
    cog_index t = h / 3, j = h % 3, k = s->tn[h];
    int n = k == COG_NONE ? 1 : 2;
    cog_index f = COG_NONE;
    cog_status st = new_tris(s, n, &f);
    if (st != COG_OK)
        return st;
    cog_index a = V(s, t, j), b = V(s, t, j + 1), c = V(s, t, j + 2);
    half seg = save(s, h), ca = save(s, 3 * t + (j + 1) % 3), ab = save(s, 3 * t + (j + 2) % 3);
    int32_t lt = s->tl[t];
    cog_index t1 = t, t2 = f;
    /* t1 = a b p, t2 = a p c */
    set_tri(s, t1, a, b, p, lt);
    set_tri(s, t2, a, p, c, lt);
    attach(s, 3 * t1 + 2, ab);
    attach(s, 3 * t2 + 1, ca);
    join(s, 3 * t1 + 1, 3 * t2 + 2);
    cog_index cells[4] = {t1, t2, COG_NONE, COG_NONE};
    cog_index opp[4] = {3 * t1 + 2, 3 * t2 + 1, COG_NONE, COG_NONE};
    if (n == 1) {
        s->tn[3 * t1] = s->tn[3 * t2] = COG_NONE;
        s->tf[3 * t1] = s->tf[3 * t2] = seg.face;
    } else {
        cog_index u = k / 3, kk = k % 3;
        cog_index d = V(s, u, kk);
        half bd = save(s, 3 * u + (kk + 1) % 3), dc = save(s, 3 * u + (kk + 2) % 3);
        int32_t lu = s->tl[u];
        cog_index u1 = u, u2 = f + 1;
        /* u1 = d c p, u2 = d p b */
        set_tri(s, u1, d, c, p, lu);
        set_tri(s, u2, d, p, b, lu);
        attach(s, 3 * u1 + 2, dc);
        attach(s, 3 * u2 + 1, bd);
        join(s, 3 * u1 + 1, 3 * u2 + 2);
        half piece = {COG_NONE, seg.face};
        join_segment(s, 3 * t1, 3 * u2, piece);
        join_segment(s, 3 * t2, 3 * u1, piece);
        cells[2] = u1;
        cells[3] = u2;
        opp[2] = 3 * u1 + 2;
        opp[3] = 3 * u2 + 1;
    }
    for (int i = 0; i < 2 * n; i++)
        if ((st = push_edge(s, opp[i])) != COG_OK || (st = enqueue(s, cells[i])) != COG_OK)
            return st;
    return legalize(s);
}

/* Would p on half-edge h (edge b c, corner a; corner d beyond) give
 * positive cells in split_edge? */
static bool split_fits(const tri2 *s, cog_index h, const double p[2])
{
    cog_index t = h / 3, j = h % 3, k = s->tn[h];
    cog_index a = V(s, t, j), b = V(s, t, j + 1), c = V(s, t, j + 2);
    if (orient(s, a, b, p) <= 0 || orient(s, c, a, p) <= 0)
        return false;
    if (k == COG_NONE)
        return true;
    cog_index d = V(s, k / 3, k % 3);
    return orient(s, d, c, p) > 0 && orient(s, b, d, p) > 0;
}

/* Splits the segment of half-edge h: a box side at its midpoint, an
 * interface where the classification boundary crosses the normal through
 * its midpoint. *done tells whether it was split (1) or refused (0). */
static cog_status split_segment(tri2 *s, cog_index h, int *done)
{
    *done = 0;
    cog_index t = h / 3;
    cog_index b = V(s, t, h % 3 + 1), c = V(s, t, h % 3 + 2);
    const double *pb = P(s, b), *pc = P(s, c);
    double mid[2] = {0.5 * (pb[0] + pc[0]), 0.5 * (pb[1] + pc[1])}, x[2];
    int32_t la = s->tl[t], lb = beyond(s, h);
    bool found = false;
    if (lb == COG_LABEL_OUTSIDE) {
        x[0] = mid[0];
        x[1] = mid[1];
        found = split_fits(s, h, x);
    } else {
        double dx = pc[0] - pb[0], dy = pc[1] - pb[1];
        /* The normal pointing beyond (to the right of b -> c). */
        double nx = dy, ny = -dx;
        for (int trial = 0; trial < 2 && !found; trial++) {
            double reach = trial == 0 ? 0.5 : 0.125, ta = -reach, tb = reach;
            /* Clipped to the box: outside it the geometry answers for
             * clamped points, and its face call walks the clamped segment. */
            double nn[2] = {nx, ny};
            for (int d = 0; d < 2; d++) {
                if (nn[d] == 0)
                    continue;
                double t1 = (s->g->lo[d] - mid[d]) / nn[d], t2 = (s->g->hi[d] - mid[d]) / nn[d];
                ta = fmax(ta, fmin(t1, t2));
                tb = fmin(tb, fmax(t1, t2));
            }
            if (!(ta < 0 && tb > 0))
                continue;
            cog_node n1, n2, ni;
            cog_node_init(&n1, mid[0] + ta * nx, mid[1] + ta * ny, 0);
            cog_node_init(&n2, mid[0] + tb * nx, mid[1] + tb * ny, 0);
            cog_node_init(&ni, mid[0], mid[1], 0);
            if (cog_geometry_region(s->g, &n1, NULL) != la)
                continue;
            if (!cog_geometry_face(s->g, &ni, &n1, &n2) || ni.region != lb)
                continue;
            x[0] = ni.x[0];
            x[1] = ni.x[1];
            found = x[0] >= s->g->lo[0] && x[0] <= s->g->hi[0] && x[1] >= s->g->lo[1] && x[1] <= s->g->hi[1] &&
                    split_fits(s, h, x);
        }
    }
    if (!found)
        return COG_OK;
    cog_index p = COG_NONE;
    cog_status st = add_vertex(s, x, &p);
    if (st != COG_OK)
        return st;
    *done = 1;
    s->inserted++;
    return split_edge(s, h, p);
}

/* Segments that the point x encroaches (strictly inside their diametral
 * circle) on the border of its Delaunay cavity, searched from cell w
 * across edges that are no segment, all in the metric of stretch r.
 * Returns a half-edge, or COG_NONE. */
static cog_index encroached(tri2 *s, cog_index w, const double x[2], double r, cog_index *seen, size_t cap)
{
    size_t n = 0, head = 0;
    seen[n++] = w;
    s->inq[w] |= 2;
    cog_index hit = COG_NONE;
    while (head < n && hit == COG_NONE) {
        cog_index t = seen[head++];
        for (int e = 0; e < 3 && hit == COG_NONE; e++) {
            cog_index h = 3 * t + e;
            if (constrained(s, h)) {
                const double *p = P(s, V(s, t, e + 1)), *q = P(s, V(s, t, e + 2));
                if ((p[0] - x[0]) * (q[0] - x[0]) + (p[1] - x[1]) * (q[1] - x[1]) * (r * r) < 0)
                    hit = h;
                continue;
            }
            cog_index u = s->tn[h] / 3;
            if (s->inq[u] & 2 || n == cap)
                continue;
            if (surely_inside_in(P(s, V(s, u, 0)), P(s, V(s, u, 1)), P(s, V(s, u, 2)), x, r)) {
                seen[n++] = u;
                s->inq[u] |= 2;
            }
        }
    }
    for (size_t i = 0; i < n; i++)
        s->inq[seen[i]] &= (uint8_t)~2u;
    return hit;
}

/* Circumcentre of cell t in the metric of stretch r, in that metric's
 * coordinates; 0 if degenerate. */
static int circumcentre(const tri2 *s, cog_index t, double r, double c[2])
{
    double p0[2], p1[2], p2[2];
    scaled(P(s, V(s, t, 0)), r, p0);
    scaled(P(s, V(s, t, 1)), r, p1);
    scaled(P(s, V(s, t, 2)), r, p2);
    double ax = p1[0] - p0[0], ay = p1[1] - p0[1], bx = p2[0] - p0[0], by = p2[1] - p0[1];
    double den = 2 * (ax * by - ay * bx);
    if (!(den > 0))
        return 0;
    double aa = ax * ax + ay * ay, bb = bx * bx + by * by;
    c[0] = p0[0] + (by * aa - ay * bb) / den;
    c[1] = p0[1] + (ax * bb - bx * aa) / den;
    return isfinite(c[0]) && isfinite(c[1]);
}

#define CAVITY_CAP 256

/* One refinement step for the bad cell t: its circumcentre, or the
 * segment that blocks or is encroached by it. */
static cog_status refine_cell(tri2 *s, cog_index t, cog_index *seen)
{
    /* All in the cell's metric; the point is taken back to physical
     * coordinates for the walk and the insertion. */
    double r = stretch(s, t), c[2];
    if (!circumcentre(s, t, r, c))
        return COG_OK;
    /* Ungor's off-centre ("Off-centers: a new type of Steiner points for
     * computing size-optimal quality-guaranteed Delaunay triangulations",
     * 2004): on the bisector of the shortest edge no farther from it than
     * the apex of a triangle on that edge with the target angle; fewer
     * points than circumcentres for very flat cells. */
    int i;
    min_angle_cos(s, t, r, &i);
    double q1[2], q2[2];
    scaled(P(s, V(s, t, i + 1)), r, q1);
    scaled(P(s, V(s, t, i + 2)), r, q2);
    double mx = 0.5 * (q1[0] + q2[0]), my = 0.5 * (q1[1] + q2[1]);
    double half_len = 0.5 * hypot(q2[0] - q1[0], q2[1] - q1[1]), dc = hypot(c[0] - mx, c[1] - my);
    double off = half_len / s->tan_half_target;
    if (dc > off && dc > 0) {
        c[0] = mx + (c[0] - mx) * (off / dc);
        c[1] = my + (c[1] - my) * (off / dc);
    }
    c[1] /= r;
    const double *p0 = P(s, V(s, t, 0)), *p1 = P(s, V(s, t, 1)), *p2 = P(s, V(s, t, 2));
    double g[2] = {(p0[0] + p1[0] + p2[0]) / 3, (p0[1] + p1[1] + p2[1]) / 3};
    cog_index cur = t, entry = COG_NONE, on_edge = COG_NONE;
    int done = 0;
    /* Walk along the segment from the centroid to the circumcentre. */
    for (int steps = 0;; steps++) {
        if (steps > 100000)
            return COG_OK;
        cog_index next = COG_NONE;
        on_edge = COG_NONE;
        int zeros = 0;
        for (int e = 0; e < 3; e++) {
            cog_index h = 3 * cur + e;
            if (h == entry)
                continue;
            cog_index a = V(s, cur, e + 1), b = V(s, cur, e + 2);
            int o = orient(s, a, b, c);
            if (o == 0) {
                on_edge = h;
                zeros++;
                continue;
            }
            if (o > 0)
                continue;
            int oa = cog_orient2d(g, c, P(s, a)), ob = cog_orient2d(g, c, P(s, b));
            if (next == COG_NONE || (oa <= 0 && ob >= 0))
                next = h;
        }
        if (next == COG_NONE) {
            if (zeros > 1)
                return COG_OK; /* on a vertex */
            break;
        }
        if (constrained(s, next))
            return split_segment(s, next, &done);
        entry = s->tn[next];
        cur = entry / 3;
    }
    cog_index enc = encroached(s, cur, c, r, seen, CAVITY_CAP);
    if (enc == COG_NONE && on_edge != COG_NONE && !constrained(s, on_edge))
        enc = encroached(s, s->tn[on_edge] / 3, c, r, seen, CAVITY_CAP);
    if (enc != COG_NONE)
        return split_segment(s, enc, &done);
    if (on_edge != COG_NONE && constrained(s, on_edge))
        return split_segment(s, on_edge, &done);
    cog_index p = COG_NONE;
    cog_status st = add_vertex(s, c, &p);
    if (st != COG_OK)
        return st;
    s->inserted++;
    return on_edge != COG_NONE ? split_edge(s, on_edge, p) : split_cell(s, cur, p);
}

/* The bounds of the stretch, from the options as the mesher reads them. */
static void metric_init(tri2 *s, const cog_geometry *g, const cog_mesh_options *o)
{
    double hb[3], size;
    cog_mesh_sizes(g, o, hb, &size);
    double rho = hb[0] / hb[1];
    s->aniso = isfinite(rho) && rho > 0 && rho != 1;
    s->r_lo = s->aniso ? fmin(1, rho) : 1;
    s->r_hi = s->aniso ? fmax(1, rho) : 1;
}

/* ---- from and to cog_mesh -------------------------------------------------- */

static cog_status load(tri2 *s, cog_mesh *m)
{
    cog_status st = COG_OK;
    cog_index nv = m->nvertex, nt = m->ncell;
    /* The mesh's own arrays, grown in place: no copy, no fresh pages. */
    s->m = m;
    s->xyz = m->xyz;
    s->tv = m->cells;
    s->tl = m->cell_label;
    s->cap_v = (size_t)nv;
    s->nv = nv;
    s->nt = nt;
    size_t cv = (size_t)nv + (size_t)nv / 2 + 16, ct = (size_t)nt + (size_t)nt / 2 + 16;
    s->tn = cog_alloc_array(s->ctx, 3 * (size_t)nt, sizeof *s->tn, false, "optimiser cells", &st);
    s->tf = s->tn ? cog_alloc_array(s->ctx, 3 * (size_t)nt, sizeof *s->tf, false, "optimiser cells", &st) : NULL;
    s->inq = s->tf ? cog_alloc_array(s->ctx, (size_t)nt, sizeof *s->inq, true, "optimiser cells", &st) : NULL;
    if (!s->inq)
        return st;
    s->cap_t = (size_t)nt;
    if ((st = grow_vertices(s, cv)) != COG_OK || (st = grow_tris(s, ct)) != COG_OK)
        return st;
    for (size_t h = 0; h < 3 * (size_t)nt; h++) {
        s->tn[h] = COG_NONE;
        s->tf[h] = COG_NONE;
    }
    /* Half-edges out of each vertex (CSR), to pair each with its twin. */
    cog_index *start = cog_alloc_array(s->ctx, (size_t)nv + 1, sizeof *start, true, "optimiser adjacency", &st);
    cog_index *out = start ? cog_alloc_array(s->ctx, 3 * (size_t)nt, sizeof *out, false, "optimiser adjacency", &st) : NULL;
    if (!out) {
        free(start);
        return st;
    }
    for (cog_index h = 0; h < 3 * nt; h++)
        start[V(s, h / 3, h % 3 + 1) + 1]++;
    for (cog_index v = 0; v < nv; v++)
        start[v + 1] += start[v];
    for (cog_index h = 0; h < 3 * nt; h++)
        out[start[V(s, h / 3, h % 3 + 1)]++] = h;
    for (cog_index v = nv; v > 0; v--)
        start[v] = start[v - 1];
    start[0] = 0;
    /* Half-edge h runs from V(h%3+1) to V(h%3+2); its twin runs back. */
    for (cog_index h = 0; h < 3 * nt; h++) {
        if (s->tn[h] != COG_NONE)
            continue;
        cog_index a = V(s, h / 3, h % 3 + 1), b = V(s, h / 3, h % 3 + 2);
        for (cog_index i = start[b]; i < start[b + 1]; i++) {
            cog_index k = out[i];
            if (V(s, k / 3, k % 3 + 2) == a) {
                s->tn[h] = k;
                s->tn[k] = h;
                break;
            }
        }
    }
    for (cog_index f = 0; f < m->nfacet && st == COG_OK; f++) {
        cog_index a = m->facets[2 * (size_t)f], b = m->facets[2 * (size_t)f + 1];
        cog_index found = COG_NONE;
        for (cog_index i = start[a]; i < start[a + 1]; i++)
            if (V(s, out[i] / 3, out[i] % 3 + 2) == b)
                found = out[i];
        if (found != COG_NONE)
            s->tf[found] = m->facet_face[f];
        if (found == COG_NONE || s->tl[found / 3] != m->facet_labels[2 * (size_t)f] ||
            beyond(s, found) != m->facet_labels[2 * (size_t)f + 1]) {
            st = cog_fail(s->ctx, COG_ERR_INTERNAL,
                          "optimiser: boundary segment %d is no edge of a cell of its label with its labels", (int)f);
            break;
        }
        if (s->tn[found] != COG_NONE)
            s->tf[s->tn[found]] = m->facet_face[f];
    }
    free(start);
    free(out);
    if (st != COG_OK)
        return st;
    for (cog_index h = 0; h < 3 * nt; h++)
        if (constrained(s, h) && s->tf[h] == COG_NONE)
            return cog_fail(s->ctx, COG_ERR_INTERNAL, "optimiser: an edge between labels is no boundary segment");
    return COG_OK;
}

static cog_status store(tri2 *s, cog_mesh *m)
{
    cog_status st = COG_OK;
    cog_index nf = 0;
    for (cog_index h = 0; h < 3 * s->nt; h++) {
        cog_index k = s->tn[h];
        nf += k == COG_NONE || (s->tl[k / 3] != s->tl[h / 3] && s->tl[h / 3] < s->tl[k / 3]);
    }
    cog_index *facets = cog_alloc_array(s->ctx, 2 * (size_t)nf, sizeof *facets, false, "facets", &st);
    int32_t *fface = facets ? cog_alloc_array(s->ctx, (size_t)nf, sizeof *fface, false, "facets", &st) : NULL;
    int32_t *flab = fface ? cog_alloc_array(s->ctx, 2 * (size_t)nf, sizeof *flab, false, "facets", &st) : NULL;
    if (!flab) {
        free(facets);
        free(fface);
        return st;
    }
    cog_index f = 0;
    for (cog_index h = 0; h < 3 * s->nt; h++) {
        cog_index k = s->tn[h];
        int32_t la = s->tl[h / 3];
        if (!(k == COG_NONE || (s->tl[k / 3] != la && la < s->tl[k / 3])))
            continue;
        facets[2 * (size_t)f] = V(s, h / 3, h % 3 + 1);
        facets[2 * (size_t)f + 1] = V(s, h / 3, h % 3 + 2);
        fface[f] = s->tf[h];
        flab[2 * (size_t)f] = la;
        flab[2 * (size_t)f + 1] = beyond(s, h);
        f++;
    }
    free(m->facets);
    free(m->facet_face);
    free(m->facet_labels);
    m->facets = facets;
    m->facet_face = fface;
    m->facet_labels = flab;
    m->nvertex = s->nv;
    m->ncell = s->nt;
    m->nfacet = nf;
    for (int32_t i = 0; i < m->nlabel; i++) {
        m->label_volume[i] = 0;
        m->label_cells[i] = 0;
    }
    for (cog_index t = 0; t < s->nt; t++) {
        const double *p0 = P(s, V(s, t, 0)), *p1 = P(s, V(s, t, 1)), *p2 = P(s, V(s, t, 2));
        double area = 0.5 * ((p1[0] - p0[0]) * (p2[1] - p0[1]) - (p1[1] - p0[1]) * (p2[0] - p0[0]));
        int i = cog_sorted_find(m->label_value, m->nlabel, s->tl[t]);
        m->label_volume[i] += area;
        m->label_cells[i]++;
    }
    return COG_OK;
}

static void release(tri2 *s)
{
    free(s->tn);
    free(s->tf);
    free(s->inq);
    free(s->queue);
    free(s->stack);
}

/* Smallest and largest physical angle of the mesh in degrees. */
static void mesh_angles(const tri2 *s, double *amin, double *amax)
{
    double cmin = -1, cmax = 1;
    for (cog_index t = 0; t < s->nt; t++) {
        int corner;
        double c = min_angle_cos(s, t, 1, &corner);
        cmin = fmax(cmin, c);
        cmax = fmin(cmax, max_angle_cos(s, t));
    }
    *amin = acos(fmax(-1.0, fmin(1.0, cmin))) * (180.0 / M_PI);
    *amax = acos(fmax(-1.0, fmin(1.0, cmax))) * (180.0 / M_PI);
}

cog_status cog_optimize2(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *o, cog_mesh *m)
{
    double t0 = now();
    if (m->dim != 2)
        return cog_fail(ctx, COG_ERR_ARG, "optimiser: expected a triangle mesh, found dimension %d", (int)m->dim);
    tri2 s;
    memset(&s, 0, sizeof s);
    s.ctx = ctx;
    s.g = g;
    s.nface = m->nface;
    s.face_label = m->face_label;
    s.cos_target = cos(TARGET_DEG * M_PI / 180.0);
    s.tan_half_target = tan(0.5 * TARGET_DEG * M_PI / 180.0);
    cog_index *seen = NULL;
    cog_status st = load(&s, m);
    if (st != COG_OK)
        goto done;
    mesh_angles(&s, &m->stats.min_angle_raw, &m->stats.max_angle_raw);
    metric_init(&s, g, o);
    seen = cog_alloc_array(ctx, CAVITY_CAP, sizeof *seen, false, "optimiser cavity", &st);
    if (!seen)
        goto done;

    /* Constrained Delaunay in the metric. */
    s.flip_cap = FLIPS_PER_CELL * (int64_t)s.nt;
    for (cog_index h = 0; h < 3 * s.nt; h++)
        if (!constrained(&s, h) && s.tn[h] > h && (st = push_edge(&s, h)) != COG_OK)
            goto done;
    if ((st = legalize(&s)) != COG_OK)
        goto done;

    for (cog_index t = 0; t < s.nt; t++)
        if ((st = enqueue(&s, t)) != COG_OK)
            goto done;
    int64_t budget = (int64_t)BUDGET_PER_VERTEX * m->nvertex + 64;
    s.flip_cap = FLIPS_PER_CELL * ((int64_t)s.nt + 2 * budget);
    while (s.headq < s.nq && s.inserted < budget) {
        cog_index t = s.queue[s.headq++];
        s.inq[t] = 0;
        if (!refinable(&s, t))
            continue;
        int64_t before = s.inserted;
        if ((st = refine_cell(&s, t, seen)) != COG_OK)
            goto done;
        /* A split segment elsewhere may leave t as it was: look again. */
        if (s.inserted > before && (st = enqueue(&s, t)) != COG_OK)
            goto done;
    }
    /* The cells under the promise, in the metric it is made in. */
    int64_t under = 0;
    double cos_promise = cos((TARGET_DEG - 0.3) * M_PI / 180.0);
    for (cog_index t = 0; t < s.nt; t++) {
        int corner;
        under += min_angle_cos(&s, t, stretch(&s, t), &corner) > cos_promise;
    }
    if ((st = store(&s, m)) != COG_OK)
        goto done;
    m->stats.flips = s.flips;
    m->stats.smoothed = 0;
    m->stats.slid = 0;
    m->stats.opt_inserted = s.inserted;
    m->stats.opt_left = under;
done:
    free(seen);
    release(&s);
    m->stats.seconds_optimize = now() - t0;
    return st;
}
