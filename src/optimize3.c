/*
 * optimize3.c: finite-element quality for tetrahedral meshes, after
 * tagging and extraction (DESIGN "Optimisation, two contracts"). The raw
 * pipeline gives a Delaunay mesh of octree nodes and boundary points; the
 * points a shift puts close to lattice nodes, and the points of one
 * interface that lie nearly on a plane, make slivers (dihedral angles near
 * 0 and 180 degrees) that finite-element solvers refuse. This pass removes
 * them by the methods of Klingner & Shewchuk ("Aggressive tetrahedral mesh
 * improvement", 2007), restricted so that nothing the user asked for
 * changes:
 *  - topological flips inside one label: edge removal (the n cells around
 *    an edge replaced by the 2n - 4 cells of the best triangulation of
 *    their ring, found by dynamic programming; n = 3 is the 3-2 flip, 4 the
 *    4-4 flip) and the 2-3 flip of a facet between two cells of one label.
 *    A facet between labels is touched only by the surface flip: a flat
 *    cell lying on an interface by two faces changes sides (the 2-2 flip
 *    of the interface's edge, its four vertices staying on the boundary);
 *  - smoothing: a vertex inside one label moves freely, a vertex on exactly
 *    one interface slides in its tangent plane and is put back onto the
 *    classification boundary with the geometry's face call (so it stays on
 *    the interface), a vertex on one face of the box slides in that plane
 *    (its coordinate kept bit for bit); vertices on triple lines, box edges
 *    and where an interface meets the box stay. A move is taken only when
 *    it raises the smallest quality of the vertex's cells and leaves every
 *    one of them positive (exact orientation).
 * The quality of a cell is the smallest sine of its six dihedral angles
 * (Klingner & Shewchuk's measure: 0 for a sliver or a needle, and the same
 * for an angle near 0 and one near 180 degrees). Cells are visited in index
 * order and every choice is a deterministic function of the mesh: the same
 * input gives the same output.
 */
#include "optimize_private.h"
#include "predicates_private.h"
#include "vec3_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* Cells whose quality is below sin 22 degrees get flips, and vertices of
 * cells below sin 20 degrees are smoothed: a margin above the 15-degree
 * target, since improving a cell's neighbourhood is what lifts the worst
 * ones. Measured with vertex insertion and triple-line sliding (64^3
 * CT-like phantom, abdomen, phantom 48^3): flips from 25 degrees cost 15
 * to 25 % more time for the same cells under 20 degrees, from 20 degrees
 * leave more cells under 10. */
#define Q_WORK 0.37460659341591201
#define Q_SMOOTH 0.34202014332566871
/* Surface flips only for true slivers (under 5 degrees): measured, a
 * wider use trades the interface's shape for little and spends the
 * volume budget that sliding needs. */
#define Q_SURFACE_FLIP 0.087155742747658166
/* The target the report counts against: sin 15 degrees. */
#define Q_TARGET 0.25881904510252074
#define MAX_RING 8
/* A flip must raise the worst quality by more than rounding: the same
 * cells in another vertex order differ in the last bits, and such a
 * "gain" would only churn. */
#define FLIP_GAIN 1e-9
#define COG_CELL_UNSET ((cog_index)-3)
/* Passes of flips then smoothing; each smoothing pass takes one step per
 * vertex, which measured cheaper than several steps in fewer passes. On
 * the 64^3 phantom at 0.6 x 0.6 x 1.3, 8 passes leave 578 cells under 20
 * degrees, 12 leave 353 for 3 % more time, 20 leave 280 for 40 % more. */
#define PASSES 12
_Static_assert(PASSES < 255, "efail stores pass + 1 in a byte");
/* The largest change of a label's volume that sliding may make, as a
 * fraction of it: 0.05 percentage points of accuracy. */
#define VOLUME_DRIFT 5e-4
/* Vertex insertion from this pass on, once flips and smoothing have done
 * what they can. */
#define INSERT_FROM 4
/* Edge contraction from this pass on. */
#define COLLAPSE_FROM 2


/* Vertex kinds: inside one label; on one interface; on the box only (a
 * face or an edge of it); on one triple line of three labels inside the
 * box; on none of these alone (quadruple points, box corners, interfaces
 * meeting the box on an edge or with other labels...). */
enum { V_FREE = 0, V_SURFACE, V_BOX, V_LINE, V_FIXED };

typedef struct opt3 {
    cog_context *ctx;
    const cog_geometry *g;
    cog_mesh *m;
    double *x;              /* m->xyz */
    cog_index nv;
    cog_index nv0;          /* vertices of the mesh handed in */
    /* Cells, with free slots (dead) reused. */
    cog_index nc;
    size_t cap;
    cog_index *cv;          /* [4*cap] */
    cog_index *cn;          /* [4*cap] neighbour across the face opposite vertex j, or COG_NONE */
    int32_t *lab;           /* [cap] */
    uint8_t *dead;          /* [cap] */
    double *cq;             /* [cap] quality of each live cell */
    int32_t *tried;         /* [cap] the pass in which flips last failed on the cell, or -1 */
    int32_t *itried;        /* [cap] the same for vertex insertion */
    uint8_t *efail;         /* [6*cap] per edge of the cell: 1 + the pass in which removing
                               it failed, or 0 (the same ring fails again as long as none
                               of its vertices moved) */
    int32_t *vmoved;        /* [nv] the pass in which the vertex last moved, or -1 */
    int32_t pass;
    double *drift;          /* [nlabel] volume gained by each label through sliding */
    cog_index *freelist;    /* [cap] dead slots */
    size_t nfree;
    /* Vertices. */
    uint8_t *vkind;         /* V_* */
    uint8_t *vfix;          /* V_BOX, V_SURFACE: bit d set where the vertex lies on a box
                               plane of axis d (that coordinate is kept bit for bit) */
    int32_t *vla, *vlb;     /* V_SURFACE: the label pair of its interface, vla < vlb */
    int32_t *vlc;           /* V_LINE: vla < vlb < vlc, the three labels of its line */
    cog_index *vf_off, *vf; /* vertex -> boundary facets (CSR) */
    cog_index *vs_off, *vs; /* vertex -> cells (CSR), rebuilt before each smoothing pass */
    size_t vs_cap;
    size_t vcap;            /* room in the per-vertex arrays */
    int64_t flips, smoothed, slid, inserted, collapsed, hair;
} opt3;

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}


/* Smallest sine of the dihedral angles, negative for an inverted or flat
 * cell. The sine at edge ij is 6V l_ij / (4 A_k A_l) with A_k, A_l the two
 * faces that share the edge; with doubled areas it is V6 l_ij / (a_k a_l). */
static inline double min2(double a, double b)
{
    return a < b ? a : b;
}

static double tet_quality(const double *a, const double *b, const double *c, const double *d)
{
    double ab[3], ac[3], ad[3], bc[3], bd[3], cd[3], n[3];
    cog_sub3(b, a, ab);
    cog_sub3(c, a, ac);
    cog_sub3(d, a, ad);
    cog_sub3(c, b, bc);
    cog_sub3(d, b, bd);
    cog_sub3(d, c, cd);
    cog_cross3(ac, ad, n);
    double v6 = cog_dot3(ab, n);
    if (!(v6 > 0))
        return -1;
    /* Squared doubled areas; the sines squared compared, one root taken. */
    double A[4], t[3];
    cog_cross3(bc, bd, t);
    A[0] = cog_dot3(t, t);
    A[1] = cog_dot3(n, n);
    cog_cross3(ab, ad, t);
    A[2] = cog_dot3(t, t);
    cog_cross3(ab, ac, t);
    A[3] = cog_dot3(t, t);
    double q = cog_dot3(ab, ab) / (A[2] * A[3]);
    q = min2(q, cog_dot3(ac, ac) / (A[1] * A[3]));
    q = min2(q, cog_dot3(ad, ad) / (A[1] * A[2]));
    q = min2(q, cog_dot3(bc, bc) / (A[0] * A[3]));
    q = min2(q, cog_dot3(bd, bd) / (A[0] * A[2]));
    q = min2(q, cog_dot3(cd, cd) / (A[0] * A[1]));
    return v6 * sqrt(q);
}

/* Signed volume, positive for a positively oriented cell. */
static double tet_volume(const double *a, const double *b, const double *c, const double *d)
{
    double ab[3], ac[3], ad[3], t[3];
    cog_sub3(b, a, ab);
    cog_sub3(c, a, ac);
    cog_sub3(d, a, ad);
    cog_cross3(ac, ad, t);
    return cog_dot3(ab, t) / 6;
}

static inline const double *P(const opt3 *o, cog_index v)
{
    return o->x + 3 * (size_t)v;
}

static double cell_quality(const opt3 *o, cog_index c);
static double cached(const opt3 *o, cog_index c)
{
    return o->cq[c];
}

static double cell_quality(const opt3 *o, cog_index c)
{
    const cog_index *v = o->cv + 4 * (size_t)c;
    return tet_quality(P(o, v[0]), P(o, v[1]), P(o, v[2]), P(o, v[3]));
}

static bool positive(const opt3 *o, const cog_index v[4])
{
    return cog_orient3d(P(o, v[0]), P(o, v[1]), P(o, v[2]), P(o, v[3])) > 0;
}

/* ------------------------------------------------------------------------ */
/* Adjacency.                                                               */

/* Vertex -> cells, for the vertices with want[v] set (all if want is
 * NULL); the others get empty stars. */
static cog_status build_stars(opt3 *o, const uint8_t *want)
{
    cog_status st = COG_OK;
    free(o->vs_off);
    o->vs_off = cog_alloc_array(o->ctx, (size_t)o->nv + 1, sizeof *o->vs_off, true, "optimiser stars", &st);
    if (!o->vs_off)
        return st;
    size_t total = 0;
    for (cog_index c = 0; c < o->nc; c++) {
        if (o->dead[c])
            continue;
        for (int i = 0; i < 4; i++) {
            cog_index v = o->cv[4 * (size_t)c + i];
            if (!want || want[v]) {
                o->vs_off[v + 1]++;
                total++;
            }
        }
    }
    for (cog_index v = 0; v < o->nv; v++)
        o->vs_off[v + 1] += o->vs_off[v];
    if (total > o->vs_cap) {
        free(o->vs);
        o->vs_cap = total;
        o->vs = cog_alloc_array(o->ctx, total, sizeof *o->vs, false, "optimiser stars", &st);
        if (!o->vs)
            return st;
    }
    cog_index *fill = cog_alloc_array(o->ctx, (size_t)o->nv, sizeof *fill, false, "optimiser stars", &st);
    if (!fill)
        return st;
    memcpy(fill, o->vs_off, (size_t)o->nv * sizeof *fill);
    for (cog_index c = 0; c < o->nc; c++) {
        if (o->dead[c])
            continue;
        for (int i = 0; i < 4; i++) {
            cog_index v = o->cv[4 * (size_t)c + i];
            if (!want || want[v])
                o->vs[fill[v]++] = c;
        }
    }
    free(fill);
    return COG_OK;
}

static bool has_vertex(const cog_index *v, cog_index w)
{
    return v[0] == w || v[1] == w || v[2] == w || v[3] == w;
}

/* Neighbour links from the stars: the cell across the face opposite
 * vertex j is the other cell in the star of the face's vertex with the
 * smallest star that holds all three; each pair is linked from both sides
 * at once. */
static void build_links(opt3 *o)
{
    for (size_t i = 0; i < 4 * (size_t)o->nc; i++)
        o->cn[i] = COG_CELL_UNSET;
    for (cog_index c = 0; c < o->nc; c++) {
        const cog_index *v = o->cv + 4 * (size_t)c;
        for (int j = 0; j < 4; j++) {
            if (o->cn[4 * (size_t)c + j] != COG_CELL_UNSET)
                continue;
            cog_index f[3] = {v[(j + 1) & 3], v[(j + 2) & 3], v[(j + 3) & 3]}, a = f[0], found = COG_NONE;
            for (int i = 1; i < 3; i++)
                if (o->vs_off[f[i] + 1] - o->vs_off[f[i]] < o->vs_off[a + 1] - o->vs_off[a])
                    a = f[i];
            for (cog_index s = o->vs_off[a]; s < o->vs_off[a + 1] && found == COG_NONE; s++) {
                cog_index e = o->vs[s];
                const cog_index *w = o->cv + 4 * (size_t)e;
                if (e != c && has_vertex(w, f[0]) && has_vertex(w, f[1]) && has_vertex(w, f[2]))
                    found = e;
            }
            o->cn[4 * (size_t)c + j] = found;
            if (found != COG_NONE) {
                const cog_index *w = o->cv + 4 * (size_t)found;
                for (int k = 0; k < 4; k++)
                    if (w[k] != f[0] && w[k] != f[1] && w[k] != f[2])
                        o->cn[4 * (size_t)found + k] = c;
            }
        }
    }
}

/* ------------------------------------------------------------------------ */
/* Vertex kinds, from the boundary facets (which the optimiser never
 * changes: every label change and every box face is one).                  */

/* Vertex -> boundary facets, anew (the facets' count never changes, their
 * vertices do where a surface flip moves an interface edge). */
static cog_status build_vertex_facets(opt3 *o)
{
    cog_mesh *m = o->m;
    cog_status st = COG_OK;
    size_t nv = (size_t)o->nv;
    if (!o->vf_off) {
        o->vf_off = cog_alloc_array(o->ctx, nv + 1, sizeof *o->vf_off, false, "optimiser vertices", &st);
        o->vf = o->vf_off ? cog_alloc_array(o->ctx, 3 * (size_t)m->nfacet + 1, sizeof *o->vf, false,
                                            "optimiser vertices", &st)
                          : NULL;
        if (!o->vf)
            return st;
    }
    memset(o->vf_off, 0, (nv + 1) * sizeof *o->vf_off);
    for (cog_index f = 0; f < m->nfacet; f++)
        for (int i = 0; i < 3; i++)
            o->vf_off[m->facets[3 * (size_t)f + i] + 1]++;
    for (size_t v = 0; v < nv; v++)
        o->vf_off[v + 1] += o->vf_off[v];
    cog_index *fill = cog_alloc_array(o->ctx, nv, sizeof *fill, false, "optimiser vertices", &st);
    if (!fill)
        return st;
    memcpy(fill, o->vf_off, nv * sizeof *fill);
    for (cog_index f = 0; f < m->nfacet; f++)
        for (int i = 0; i < 3; i++)
            o->vf[fill[m->facets[3 * (size_t)f + i]]++] = f;
    free(fill);
    return COG_OK;
}

/* True if v's interface facets are of exactly the three pairs of three
 * labels (a triple line, no fourth label near); sets vla < vlb < vlc. */
static bool triple_line(opt3 *o, cog_index v)
{
    const cog_mesh *m = o->m;
    int32_t lab[4];
    int n = 0;
    for (cog_index s = o->vf_off[v]; s < o->vf_off[v + 1]; s++)
        for (int k = 0; k < 2; k++) {
            int32_t l = m->facet_labels[2 * (size_t)o->vf[s] + k];
            bool seen = false;
            for (int i = 0; i < n; i++)
                seen |= lab[i] == l;
            if (!seen) {
                if (n == 3)
                    return false;
                lab[n++] = l;
            }
        }
    if (n != 3)
        return false;
    /* All three pairs present. */
    bool pair[3] = {false, false, false};
    for (cog_index s = o->vf_off[v]; s < o->vf_off[v + 1]; s++) {
        int32_t a = m->facet_labels[2 * (size_t)o->vf[s]], b = m->facet_labels[2 * (size_t)o->vf[s] + 1];
        for (int i = 0; i < 3; i++)
            if (a != lab[i] && b != lab[i])
                pair[i] = true;
    }
    if (!pair[0] || !pair[1] || !pair[2])
        return false;
    for (int i = 0; i < 3; i++)
        for (int j = i + 1; j < 3; j++)
            if (lab[j] < lab[i]) {
                int32_t t = lab[i];
                lab[i] = lab[j];
                lab[j] = t;
            }
    o->vla[v] = lab[0];
    o->vlb[v] = lab[1];
    o->vlc[v] = lab[2];
    return true;
}

/* The kind of vertex v from its boundary facets (vf lists current). */
static void classify_vertex(opt3 *o, cog_index v)
{
    const cog_mesh *m = o->m;
    const double *lo = o->g->lo, *hi = o->g->hi;
    cog_index f0 = o->vf_off[v], f1 = o->vf_off[v + 1];
    o->vkind[v] = V_FREE;
    o->vfix[v] = 0;
    if (f0 == f1)
        return; /* V_FREE: inside one label */
    const double *p = o->x + 3 * v;
    int on_box = 0;
    uint8_t fix = 0;
    for (int d = 0; d < 3; d++)
        if (p[d] == lo[d] || p[d] == hi[d]) {
            on_box++;
            fix |= (uint8_t)(1u << d);
        }
    bool hull = false, iface = false, one_pair = true, one_label = true;
    int32_t a0 = 0, b0 = 0, in0 = m->facet_labels[2 * (size_t)o->vf[f0]];
    for (cog_index s = f0; s < f1; s++) {
        cog_index f = o->vf[s];
        int32_t la = m->facet_labels[2 * (size_t)f], lb = m->facet_labels[2 * (size_t)f + 1];
        one_label &= la == in0;
        if (lb == COG_LABEL_OUTSIDE) {
            hull = true;
            continue;
        }
        int32_t a = la < lb ? la : lb, b = la < lb ? lb : la;
        if (!iface) {
            a0 = a;
            b0 = b;
            iface = true;
        } else if (a != a0 || b != b0) {
            one_pair = false;
        }
    }
    /* Where an interface meets one box face, the hull facets must be
     * those of the interface's two labels. */
    bool hull_of_pair = true;
    for (cog_index s = f0; s < f1 && iface && one_pair; s++) {
        cog_index f = o->vf[s];
        int32_t la = m->facet_labels[2 * (size_t)f];
        if (m->facet_labels[2 * (size_t)f + 1] == COG_LABEL_OUTSIDE)
            hull_of_pair &= la == a0 || la == b0;
    }
    o->vfix[v] = fix;
    if (hull && !iface && one_label && (on_box == 1 || on_box == 2)) {
        o->vkind[v] = V_BOX;
    } else if (iface && one_pair && ((!hull && on_box == 0) || (hull && on_box == 1 && hull_of_pair))) {
        o->vkind[v] = V_SURFACE;
        o->vla[v] = a0;
        o->vlb[v] = b0;
    } else if (!hull && on_box == 0 && triple_line(o, v)) {
        o->vkind[v] = V_LINE;
    } else {
        o->vkind[v] = V_FIXED;
    }
}

static cog_status classify_vertices(opt3 *o)
{
    cog_status st = COG_OK;
    size_t nv = (size_t)o->nv;
    o->vkind = cog_alloc_array(o->ctx, nv, 1, true, "optimiser vertices", &st);
    o->vfix = o->vkind ? cog_alloc_array(o->ctx, nv, 1, true, "optimiser vertices", &st) : NULL;
    o->vla = o->vfix ? cog_alloc_array(o->ctx, nv, sizeof *o->vla, false, "optimiser vertices", &st) : NULL;
    o->vlb = o->vla ? cog_alloc_array(o->ctx, nv, sizeof *o->vlb, false, "optimiser vertices", &st) : NULL;
    o->vlc = o->vlb ? cog_alloc_array(o->ctx, nv, sizeof *o->vlc, false, "optimiser vertices", &st) : NULL;
    if (!o->vlc || (st = build_vertex_facets(o)) != COG_OK)
        return st;

    for (size_t v = 0; v < nv; v++)
        classify_vertex(o, (cog_index)v);
    return COG_OK;
}

/* ------------------------------------------------------------------------ */
/* Replacing a cavity of cells by new ones that fill it.                    */

typedef struct ext_face {
    cog_index key[3]; /* sorted vertices */
    cog_index cell;   /* the cell outside the cavity, or COG_NONE */
} ext_face;

static void sort3(cog_index *k)
{
    cog_index t;
    if (k[0] > k[1]) { t = k[0]; k[0] = k[1]; k[1] = t; }
    if (k[1] > k[2]) { t = k[1]; k[1] = k[2]; k[2] = t; }
    if (k[0] > k[1]) { t = k[0]; k[0] = k[1]; k[1] = t; }
}

static void face_key(const cog_index *v, int j, cog_index k[3])
{
    k[0] = v[(j + 1) & 3];
    k[1] = v[(j + 2) & 3];
    k[2] = v[(j + 3) & 3];
    sort3(k);
}

/* Grows n arrays that share one capacity: array i, of elements of size[i]
 * bytes, to hold need elements (cog_grow: doubling, overflow checks, the
 * context's memory cap). Every array starts from *cap and so ends with the
 * same capacity, which goes back into *cap. */
static cog_status grow_together(opt3 *o, void **const *arr, const size_t *size, int n, size_t *cap, size_t need,
                                const char *what)
{
    size_t got = *cap;
    for (int i = 0; i < n; i++) {
        size_t k = *cap;
        cog_status st = cog_grow(o->ctx, arr[i], &k, need, size[i], what);
        if (st != COG_OK)
            return st;
        got = k;
    }
    *cap = got;
    return COG_OK;
}

/* Room for more cells: every per-cell array (and the free list, which can
 * hold every cell) grows to the same capacity. */
static cog_status grow_cells(opt3 *o)
{
    void **const arr[] = {(void **)&o->cv,     (void **)&o->cn,    (void **)&o->lab,
                          (void **)&o->dead,   (void **)&o->cq,    (void **)&o->tried,
                          (void **)&o->itried, (void **)&o->efail, (void **)&o->freelist};
    const size_t size[] = {4 * sizeof *o->cv,  4 * sizeof *o->cn, sizeof *o->lab, 1, sizeof *o->cq,
                           sizeof *o->tried, sizeof *o->itried, 6, sizeof *o->freelist};
    return grow_together(o, arr, size, 9, &o->cap, o->cap + 1, "optimiser cells");
}

static cog_status new_slot(opt3 *o, cog_index *out)
{
    if (o->nfree) {
        *out = o->freelist[--o->nfree];
        return COG_OK;
    }
    if ((size_t)o->nc == o->cap) {
        cog_status st = grow_cells(o);
        if (st != COG_OK)
            return st;
    }
    o->dead[o->nc] = 0;
    *out = o->nc++;
    return COG_OK;
}

/* Replaces the nold cells old[] by the nnew cells nv4[4*i] (positive, of
 * label lab, filling the same region), relinking them to each other and to
 * the cells around the cavity. */
static cog_status replace_cells(opt3 *o, const cog_index *old, int nold, const cog_index *nv4, int nnew, int32_t lab)
{
    ext_face ext[4 * MAX_RING];
    int next = 0;
    for (int i = 0; i < nold; i++) {
        cog_index c = old[i];
        for (int j = 0; j < 4; j++) {
            cog_index n = o->cn[4 * (size_t)c + j];
            bool inside = false;
            for (int k = 0; k < nold; k++)
                inside |= n == old[k];
            if (inside)
                continue;
            face_key(o->cv + 4 * (size_t)c, j, ext[next].key);
            ext[next].cell = n;
            next++;
        }
    }
    cog_index slot[2 * MAX_RING];
    for (int i = 0; i < nnew; i++) {
        if (i < nold) {
            slot[i] = old[i];
        } else {
            cog_status st = new_slot(o, &slot[i]);
            if (st != COG_OK)
                return st;
        }
        memcpy(o->cv + 4 * (size_t)slot[i], nv4 + 4 * i, 4 * sizeof(cog_index));
        o->lab[slot[i]] = lab;
        o->dead[slot[i]] = 0;
        o->cq[slot[i]] = cell_quality(o, slot[i]);
        o->tried[slot[i]] = -1;
        o->itried[slot[i]] = -1;
        memset(o->efail + 6 * (size_t)slot[i], 0, 6);
    }
    for (int i = nnew; i < nold; i++) {
        o->dead[old[i]] = 1;
        o->freelist[o->nfree++] = old[i];
    }
    for (int i = 0; i < nnew; i++) {
        cog_index c = slot[i];
        for (int j = 0; j < 4; j++) {
            cog_index k[3], link = COG_NONE;
            face_key(o->cv + 4 * (size_t)c, j, k);
            bool done = false;
            for (int e = 0; e < next && !done; e++)
                if (ext[e].key[0] == k[0] && ext[e].key[1] == k[1] && ext[e].key[2] == k[2]) {
                    link = ext[e].cell;
                    done = true;
                    if (link != COG_NONE)
                        for (int jj = 0; jj < 4; jj++) {
                            cog_index kk[3];
                            face_key(o->cv + 4 * (size_t)link, jj, kk);
                            if (kk[0] == k[0] && kk[1] == k[1] && kk[2] == k[2])
                                o->cn[4 * (size_t)link + jj] = c;
                        }
                }
            for (int i2 = 0; i2 < nnew && !done; i2++) {
                if (i2 == i)
                    continue;
                for (int jj = 0; jj < 4 && !done; jj++) {
                    cog_index kk[3];
                    face_key(nv4 + 4 * i2, jj, kk);
                    if (kk[0] == k[0] && kk[1] == k[1] && kk[2] == k[2]) {
                        link = slot[i2];
                        done = true;
                    }
                }
            }
            o->cn[4 * (size_t)c + j] = link;
        }
    }
    return COG_OK;
}

/* ------------------------------------------------------------------------ */
/* Flips.                                                                   */

/* True if (a, b, c, d), a permutation of the vertices of cell v (which is
 * positive), is an even permutation of them: then it is positive too. */
static bool even_order(const cog_index *v, cog_index a, cog_index b, cog_index c, cog_index d)
{
    cog_index p[4] = {a, b, c, d};
    int idx[4];
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 4; k++)
            if (v[k] == p[i])
                idx[i] = k;
    int inv = 0;
    for (int i = 0; i < 4; i++)
        for (int k = i + 1; k < 4; k++)
            inv += idx[i] > idx[k];
    return inv % 2 == 0;
}

/* The ring of cells around edge ab, starting at c, in the direction in
 * which (a, b, r_i, r_i+1) is positive. Returns its length, or 0 if the
 * ring is open (the edge lies on a boundary), changes label or is too long. */
static int edge_ring(const opt3 *o, cog_index c, cog_index a, cog_index b, cog_index *cells, cog_index *ring)
{
    int32_t lab = o->lab[c];
    const cog_index *v = o->cv + 4 * (size_t)c;
    cog_index u = COG_NONE, w = COG_NONE;
    for (int i = 0; i < 4; i++)
        if (v[i] != a && v[i] != b) {
            if (u == COG_NONE)
                u = v[i];
            else
                w = v[i];
        }
    if (!even_order(v, a, b, u, w)) {
        cog_index t = u;
        u = w;
        w = t;
    }
    /* Now (a, b, u, w) is positive: ring r0 = u, r1 = w, and the next cell
     * is across the face (a, b, w), opposite u. */
    int n = 0;
    cog_index cur = c, prev = u, at = w;
    ring[n] = u;
    cells[n++] = c;
    for (;;) {
        const cog_index *cvv = o->cv + 4 * (size_t)cur;
        int j = 0;
        while (cvv[j] != prev)
            j++;
        cog_index nx = o->cn[4 * (size_t)cur + j];
        if (nx == COG_NONE || o->lab[nx] != lab)
            return 0;
        if (nx == c)
            break;
        if (n >= MAX_RING)
            return 0;
        const cog_index *nv = o->cv + 4 * (size_t)nx;
        cog_index next = COG_NONE;
        for (int i = 0; i < 4; i++)
            if (nv[i] != a && nv[i] != b && nv[i] != at)
                next = nv[i];
        ring[n] = at;
        cells[n++] = nx;
        prev = at;
        at = next;
        cur = nx;
    }
    return n;
}

/* The index of edge ab among the six edges of cell c. */
static int edge_index(const opt3 *o, cog_index c, cog_index a, cog_index b)
{
    const cog_index *v = o->cv + 4 * (size_t)c;
    int i = 0, j = 0;
    while (v[i] != a)
        i++;
    while (v[j] != b)
        j++;
    int lo = i < j ? i : j, hi = i < j ? j : i;
    static const int idx[4][4] = {{-1, 0, 1, 2}, {0, -1, 3, 4}, {1, 3, -1, 5}, {2, 4, 5, -1}};
    return idx[lo][hi];
}

/* Edge removal: the best triangulation of the ring (Klingner & Shewchuk's
 * dynamic programme). Returns true if it beats qold and was applied. */
static cog_status remove_edge(opt3 *o, cog_index c, cog_index a, cog_index b, bool *done)
{
    *done = false;
    cog_index cells[MAX_RING], r[MAX_RING];
    int n = edge_ring(o, c, a, b, cells, r);
    if (n < 3)
        return COG_OK;
    /* The same ring failed before, and none of its vertices moved since: it
     * would fail again. */
    int32_t moved = o->vmoved[a] > o->vmoved[b] ? o->vmoved[a] : o->vmoved[b];
    for (int i = 0; i < n; i++)
        moved = o->vmoved[r[i]] > moved ? o->vmoved[r[i]] : moved;
    bool known = true;
    for (int i = 0; i < n && known; i++)
        known = o->efail[6 * (size_t)cells[i] + edge_index(o, cells[i], a, b)] > moved + 1;
    if (known)
        return COG_OK;
    double qold = INFINITY;
    for (int i = 0; i < n; i++)
        qold = min2(qold, cached(o, cells[i]));
    qold += FLIP_GAIN * fabs(qold);
    double Q[MAX_RING][MAX_RING];
    int K[MAX_RING][MAX_RING];
    for (int i = 0; i + 1 < n; i++)
        Q[i][i + 1] = INFINITY;
    for (int len = 2; len < n; len++)
        for (int i = 0; i + len < n; i++) {
            int k = i + len;
            Q[i][k] = -INFINITY;
            K[i][k] = -1;
            for (int j = i + 1; j < k; j++) {
                double q = min2(Q[i][j], Q[j][k]);
                if (q <= Q[i][k] || q <= qold)
                    continue;
                q = min2(q, tet_quality(P(o, a), P(o, r[i]), P(o, r[j]), P(o, r[k])));
                if (q <= Q[i][k] || q <= qold)
                    continue;
                q = min2(q, tet_quality(P(o, b), P(o, r[i]), P(o, r[k]), P(o, r[j])));
                if (q > Q[i][k]) {
                    Q[i][k] = q;
                    K[i][k] = j;
                }
            }
        }
    if (!(Q[0][n - 1] > qold)) {
        for (int i = 0; i < n; i++)
            o->efail[6 * (size_t)cells[i] + edge_index(o, cells[i], a, b)] = (uint8_t)(o->pass + 1);
        return COG_OK;
    }
    cog_index nv4[4 * 2 * MAX_RING];
    int nnew = 0, stack[MAX_RING][2], sp = 0;
    stack[sp][0] = 0;
    stack[sp++][1] = n - 1;
    while (sp) {
        sp--;
        int i = stack[sp][0], k = stack[sp][1];
        if (k - i < 2)
            continue;
        int j = K[i][k];
        cog_index *t1 = nv4 + 4 * nnew++, *t2 = nv4 + 4 * nnew++;
        t1[0] = a, t1[1] = r[i], t1[2] = r[j], t1[3] = r[k];
        t2[0] = b, t2[1] = r[i], t2[2] = r[k], t2[3] = r[j];
        if (!positive(o, t1) || !positive(o, t2))
            return COG_OK;
        stack[sp][0] = i;
        stack[sp++][1] = j;
        stack[sp][0] = j;
        stack[sp++][1] = k;
    }
    cog_status st = replace_cells(o, cells, n, nv4, nnew, o->lab[c]);
    if (st == COG_OK) {
        *done = true;
        o->flips++;
    }
    return st;
}

/* The 2-3 flip of the face of c opposite its vertex j. */
static cog_status flip23(opt3 *o, cog_index c, int j, bool *done)
{
    *done = false;
    cog_index d = o->cn[4 * (size_t)c + j];
    if (d == COG_NONE || o->lab[d] != o->lab[c])
        return COG_OK;
    const cog_index *v = o->cv + 4 * (size_t)c, *w = o->cv + 4 * (size_t)d;
    cog_index p = v[j], f[3] = {v[(j + 1) & 3], v[(j + 2) & 3], v[(j + 3) & 3]}, q = COG_NONE;
    for (int i = 0; i < 4; i++)
        if (w[i] != f[0] && w[i] != f[1] && w[i] != f[2])
            q = w[i];
    if (!even_order(v, p, f[0], f[1], f[2])) {
        cog_index t = f[1];
        f[1] = f[2];
        f[2] = t;
    }
    double qold = min2(cached(o, c), cached(o, d));
    qold += FLIP_GAIN * fabs(qold);
    cog_index nv4[12];
    double qnew = INFINITY;
    for (int i = 0; i < 3; i++) {
        cog_index *t = nv4 + 4 * i;
        t[0] = p, t[1] = q, t[2] = f[i], t[3] = f[(i + 1) % 3];
        qnew = min2(qnew, tet_quality(P(o, t[0]), P(o, t[1]), P(o, t[2]), P(o, t[3])));
        if (!(qnew > qold))
            return COG_OK;
    }
    for (int i = 0; i < 3; i++)
        if (!positive(o, nv4 + 4 * i))
            return COG_OK;
    cog_index old[2] = {c, d};
    cog_status st = replace_cells(o, old, 2, nv4, 3, o->lab[c]);
    if (st == COG_OK) {
        *done = true;
        o->flips++;
    }
    return st;
}

/* The boundary facet with vertices a, b, c, or COG_NONE. */
static cog_index facet_of(const opt3 *o, cog_index a, cog_index b, cog_index c)
{
    const cog_index *F = o->m->facets;
    for (cog_index s = o->vf_off[a]; s < o->vf_off[a + 1]; s++) {
        const cog_index *t = F + 3 * (size_t)o->vf[s];
        if ((t[0] == b || t[1] == b || t[2] == b) && (t[0] == c || t[1] == c || t[2] == c))
            return o->vf[s];
    }
    return COG_NONE;
}

static bool interface_edge(const opt3 *o, cog_index a, cog_index b)
{
    const cog_index *F = o->m->facets;
    for (cog_index s = o->vf_off[a]; s < o->vf_off[a + 1]; s++) {
        const cog_index *t = F + 3 * (size_t)o->vf[s];
        if (t[0] == b || t[1] == b || t[2] == b)
            return true;
    }
    return false;
}

/* Writes the face of cell c opposite its vertex j into facet f, oriented
 * outward from c, with labels (inside, beyond). */
static void set_facet(opt3 *o, cog_index f, cog_index c, int j, int32_t inside, int32_t beyond)
{
    static const int F3[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
    cog_mesh *m = o->m;
    for (int i = 0; i < 3; i++)
        m->facets[3 * (size_t)f + i] = o->cv[4 * (size_t)c + F3[j][i]];
    m->facet_labels[2 * (size_t)f] = inside;
    m->facet_labels[2 * (size_t)f + 1] = beyond;
}

static double cell_volume(const opt3 *o, cog_index c);
static int32_t label_index(const cog_mesh *m, int32_t label);

/* Surface flips: a flat cell lying on an interface by two of its faces
 * (all four vertices on that interface) changes sides, and its two other
 * faces become the interface: the 2-2 flip of the interface's edge; the
 * vertices stay where they are, on the classification boundary. Beyond an
 * unmeshed label the cell is dropped. Beyond a meshed label it is handed
 * over and the old interface edge, now inside that label with the cell in
 * its ring, is removed at once (edge removal): the flip is kept only if
 * that removal beats the ring's worst cell, the cell itself among them, so
 * the sliver goes (handed over alone, it stays, only in the other label).
 * Taken where the new interface edge is not one already (the surface
 * stays a manifold) and the volumes moved stay within the labels' drift
 * budgets. One flip per vertex in a pass; the vertex-facet lists are
 * rebuilt after it. */
static cog_status surface_flip_pass(opt3 *o, int64_t *changed)
{
    *changed = 0;
    cog_mesh *m = o->m;
    uint8_t *used = calloc((size_t)o->nv, 1);
    if (!used)
        return cog_fail(o->ctx, COG_ERR_NOMEM, "optimiser: out of memory for the surface flips");
    cog_index end = o->nc;
    for (cog_index c = 0; c < end; c++) {
        if (o->dead[c] || o->cq[c] >= Q_WORK)
            continue;
        const cog_index *v = o->cv + 4 * (size_t)c;
        bool ok = true;
        for (int i = 0; i < 4 && ok; i++)
            ok = o->vkind[v[i]] == V_SURFACE && !o->vfix[v[i]] && !used[v[i]] && o->vla[v[i]] == o->vla[v[0]] &&
                 o->vlb[v[i]] == o->vlb[v[0]];
        if (!ok)
            continue;
        int32_t L = o->lab[c], M = L == o->vla[v[0]] ? o->vlb[v[0]] : o->vla[v[0]];
        /* Faces on the interface (j: the face opposite v[j]) and the others. */
        int on[4], non = 0, off[4], noff = 0;
        cog_index fid[4];
        for (int j = 0; j < 4; j++) {
            cog_index n = o->cn[4 * (size_t)c + j];
            fid[j] = facet_of(o, v[(j + 1) & 3], v[(j + 2) & 3], v[(j + 3) & 3]);
            if (fid[j] != COG_NONE && m->facet_labels[2 * (size_t)fid[j] + 1] != COG_LABEL_OUTSIDE)
                on[non++] = j;
            else if (fid[j] != COG_NONE)
                ok = false;
            else if (n != COG_NONE && o->lab[n] == L)
                off[noff++] = j;
        }
        if (!ok || non != 2 || noff != 2)
            continue;
        /* The two faces on the interface share the edge v[off0] v[off1];
         * the new interface edge is v[on0] v[on1]. */
        cog_index p = v[on[0]], q = v[on[1]];
        if (interface_edge(o, p, q))
            continue;
        int32_t iL = label_index(m, L), iM = label_index(m, M);
        if (iM < 0 && o->cq[c] >= Q_SURFACE_FLIP)
            continue;
        double vol = cell_volume(o, c);
        if (iL >= 0 && fabs(o->drift[iL] - vol) > VOLUME_DRIFT * m->label_volume[iL] &&
            fabs(o->drift[iL] - vol) >= fabs(o->drift[iL]))
            continue;
        if (iM >= 0 && fabs(o->drift[iM] + vol) > VOLUME_DRIFT * m->label_volume[iM] &&
            fabs(o->drift[iM] + vol) >= fabs(o->drift[iM]))
            continue;
        int32_t beyond = m->facet_labels[2 * (size_t)fid[on[0]]] == L ? m->facet_labels[2 * (size_t)fid[on[0]] + 1]
                                                                       : m->facet_labels[2 * (size_t)fid[on[0]]];
        cog_index n3 = o->cn[4 * (size_t)c + off[0]], n4 = o->cn[4 * (size_t)c + off[1]];
        int32_t face0 = m->facet_face[fid[on[0]]], face1 = m->facet_face[fid[on[1]]];
        /* The old facets' slots take the new ones. */
        cog_index nf[2] = {n3, n4};
        cog_index saved_v[2][3];
        int32_t saved_l[2][2];
        for (int k = 0; k < 2; k++) {
            memcpy(saved_v[k], m->facets + 3 * (size_t)fid[on[k]], sizeof saved_v[k]);
            memcpy(saved_l[k], m->facet_labels + 2 * (size_t)fid[on[k]], sizeof saved_l[k]);
        }
        for (int k = 0; k < 2; k++) {
            cog_index f = fid[on[k]], n = nf[k];
            int jn = -1;
            for (int jj = 0; jj < 4; jj++)
                if (o->cn[4 * (size_t)n + jj] == c)
                    jn = jj;
            /* A face keeps its inside label (its facets' orientation). */
            if (iM >= 0 && saved_l[k][0] == M)
                set_facet(o, f, c, off[k], M, L);
            else
                set_facet(o, f, n, jn, L, beyond);
            m->facet_face[f] = k == 0 ? face0 : face1;
        }
        cog_index vv[4] = {v[0], v[1], v[2], v[3]};
        if (iM >= 0) {
            o->lab[c] = M;
            bool done = false;
            cog_status st = remove_edge(o, c, vv[off[0]], vv[off[1]], &done);
            if (st != COG_OK) {
                free(used);
                return st;
            }
            if (!done) {
                o->lab[c] = L;
                for (int k = 0; k < 2; k++) {
                    memcpy(m->facets + 3 * (size_t)fid[on[k]], saved_v[k], sizeof saved_v[k]);
                    memcpy(m->facet_labels + 2 * (size_t)fid[on[k]], saved_l[k], sizeof saved_l[k]);
                    m->facet_face[fid[on[k]]] = k == 0 ? face0 : face1;
                }
                continue;
            }
            o->drift[iM] += vol;
        } else {
            for (int k = 0; k < 2; k++) {
                cog_index n = nf[k];
                for (int jj = 0; jj < 4; jj++)
                    if (o->cn[4 * (size_t)n + jj] == c)
                        o->cn[4 * (size_t)n + jj] = COG_NONE;
            }
            o->dead[c] = 1;
            o->freelist[o->nfree++] = c;
        }
        if (iL >= 0)
            o->drift[iL] -= vol;
        for (int i = 0; i < 4; i++)
            used[vv[i]] = 1;
        (*changed)++;
        o->flips++;
    }
    free(used);
    return *changed ? build_vertex_facets(o) : COG_OK;
}

/* A cell on which an operation failed in pass `failed` (-1: never) is
 * worth a new try only where one of its vertices moved since: nothing
 * else changes the answer. */
static bool worth_retry(const opt3 *o, cog_index c, int32_t failed)
{
    if (failed < 0)
        return true;
    const cog_index *v = o->cv + 4 * (size_t)c;
    for (int i = 0; i < 4; i++)
        if (o->vmoved[v[i]] >= failed)
            return true;
    return false;
}

static cog_status flip_pass(opt3 *o, int64_t *changed)
{
    static const int E[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
    *changed = 0;
    cog_index end = o->nc;
    for (cog_index c = 0; c < end; c++) {
        if (o->dead[c] || cached(o, c) >= Q_WORK)
            continue;
        if (!worth_retry(o, c, o->tried[c]))
            continue;
        bool done = false;
        for (int e = 0; e < 6 && !done; e++) {
            const cog_index *v = o->cv + 4 * (size_t)c;
            cog_status st = remove_edge(o, c, v[E[e][0]], v[E[e][1]], &done);
            if (st != COG_OK)
                return st;
        }
        for (int j = 0; j < 4 && !done; j++) {
            cog_status st = flip23(o, c, j, &done);
            if (st != COG_OK)
                return st;
        }
        *changed += done;
        if (!done)
            o->tried[c] = o->pass;
    }
    return COG_OK;
}

/* ------------------------------------------------------------------------ */
/* Smoothing.                                                               */

/* The smallest cached quality of v's cells, and the cell that has it. */
static double star_quality(const opt3 *o, cog_index v, cog_index *worst)
{
    double q = INFINITY;
    for (cog_index s = o->vs_off[v]; s < o->vs_off[v + 1]; s++) {
        double qc = cached(o, o->vs[s]);
        if (qc < q) {
            q = qc;
            *worst = o->vs[s];
        }
    }
    return q;
}

/* The smallest quality of v's cells at v's present place, or -1 as soon as
 * one is no better than floor. */
static double star_quality_above(const opt3 *o, cog_index v, double floor, cog_index *worst)
{
    double q = INFINITY;
    for (cog_index s = o->vs_off[v]; s < o->vs_off[v + 1]; s++) {
        double qc = cell_quality(o, o->vs[s]);
        if (qc <= floor)
            return -1;
        if (qc < q) {
            q = qc;
            *worst = o->vs[s];
        }
    }
    return q;
}

static bool star_positive(const opt3 *o, cog_index v)
{
    for (cog_index s = o->vs_off[v]; s < o->vs_off[v + 1]; s++)
        if (!positive(o, o->cv + 4 * (size_t)o->vs[s]))
            return false;
    return true;
}

/* The doubled area vector of boundary facet f, along its orientation. */
static void facet_normal(const opt3 *o, cog_index f, double n[3])
{
    const cog_index *t = o->m->facets + 3 * (size_t)f;
    double e1[3], e2[3];
    cog_sub3(P(o, t[1]), P(o, t[0]), e1);
    cog_sub3(P(o, t[2]), P(o, t[0]), e2);
    cog_cross3(e1, e2, n);
}

/* The doubled area vector of interface facet f oriented from v's label vla
 * to vlb; false for a facet on the box. */
static bool interface_normal(const opt3 *o, cog_index v, cog_index f, double n[3])
{
    const cog_mesh *m = o->m;
    if (m->facet_labels[2 * (size_t)f + 1] == COG_LABEL_OUTSIDE)
        return false;
    facet_normal(o, f, n);
    if (m->facet_labels[2 * (size_t)f] != o->vla[v])
        for (int d = 0; d < 3; d++)
            n[d] = -n[d];
    return true;
}

/* The interface normal at v (from label vla to vlb), area weighted. */
static bool surface_normal(const opt3 *o, cog_index v, double nrm[3])
{
    nrm[0] = nrm[1] = nrm[2] = 0;
    for (cog_index s = o->vf_off[v]; s < o->vf_off[v + 1]; s++) {
        double n[3];
        if (interface_normal(o, v, o->vf[s], n))
            for (int d = 0; d < 3; d++)
                nrm[d] += n[d];
    }
    /* On a box face the interface is a curve in it: its normal there. */
    for (int d = 0; d < 3; d++)
        if (o->vfix[v] >> d & 1)
            nrm[d] = 0;
    double l = sqrt(cog_dot3(nrm, nrm));
    if (!(l > 0))
        return false;
    for (int d = 0; d < 3; d++)
        nrm[d] /= l;
    return true;
}

/* No incident interface facet turns over (a fold of the surface). */
static bool facets_keep_side(const opt3 *o, cog_index v, const double nrm[3])
{
    for (cog_index s = o->vf_off[v]; s < o->vf_off[v + 1]; s++) {
        double n[3];
        if (interface_normal(o, v, o->vf[s], n) && !(cog_dot3(n, nrm) > 0.2 * sqrt(cog_dot3(n, n))))
            return false;
    }
    return true;
}

static bool in_box(const opt3 *o, const double *y)
{
    for (int d = 0; d < 3; d++)
        if (!(y[d] >= o->g->lo[d] && y[d] <= o->g->hi[d]))
            return false;
    return true;
}

/* Puts y onto the interface (vla | vlb) of v along nrm; false if the face
 * call finds no crossing of that interface within h. */
static bool project_to_interface(const opt3 *o, cog_index v, const double nrm[3], double h, double y[3])
{
    cog_node n1, n2, ni;
    cog_node_init(&n1, y[0] - h * nrm[0], y[1] - h * nrm[1], y[2] - h * nrm[2]);
    cog_node_init(&n2, y[0] + h * nrm[0], y[1] + h * nrm[1], y[2] + h * nrm[2]);
    if (!in_box(o, n1.x) || !in_box(o, n2.x))
        return false;
    n1.region = cog_geometry_region(o->g, &n1, NULL);
    n2.region = cog_geometry_region(o->g, &n2, &n1);
    if (n1.region != o->vla[v] || n2.region != o->vlb[v])
        return false;
    cog_node_init(&ni, 0, 0, 0);
    if (!cog_geometry_face(o->g, &ni, &n1, &n2) || ni.region != o->vlb[v])
        return false;
    memcpy(y, ni.x, sizeof ni.x);
    return true;
}

static double cell_volume(const opt3 *o, cog_index c)
{
    const cog_index *v = o->cv + 4 * (size_t)c;
    return tet_volume(P(o, v[0]), P(o, v[1]), P(o, v[2]), P(o, v[3]));
}

static int32_t label_index(const cog_mesh *m, int32_t label)
{
    return cog_sorted_find(m->label_value, m->nlabel, label);
}

/* Sliding v (now at its new place, formerly at old) along its interface
 * moves volume between the two labels. Each label's volume may drift from
 * the raw mesh's by at most VOLUME_DRIFT of it, so that the optimised mesh
 * is as accurate as the raw one; a move that brings a drift back is always
 * taken. On acceptance the drift is booked. */
static bool volume_kept(opt3 *o, cog_index v, const double old[3])
{
    double *x = o->x + 3 * (size_t)v, now_x[3] = {x[0], x[1], x[2]}, dv[3] = {0, 0, 0};
    int32_t lab[3] = {o->vla[v], o->vlb[v], o->vkind[v] == V_LINE ? o->vlc[v] : o->vlb[v]};
    int nl = o->vkind[v] == V_LINE ? 3 : 2;
    for (int side = 0; side < nl; side++) {
        for (cog_index s = o->vs_off[v]; s < o->vs_off[v + 1]; s++)
            if (o->lab[o->vs[s]] == lab[side])
                dv[side] += cell_volume(o, o->vs[s]);
        memcpy(x, old, sizeof now_x);
        for (cog_index s = o->vs_off[v]; s < o->vs_off[v + 1]; s++)
            if (o->lab[o->vs[s]] == lab[side])
                dv[side] -= cell_volume(o, o->vs[s]);
        memcpy(x, now_x, sizeof now_x);
    }
    /* A label may be unmeshed (the background): each meshed one is judged
     * by its own cells. */
    int32_t idx[3];
    double drift[3] = {0, 0, 0};
    for (int side = 0; side < nl; side++) {
        idx[side] = label_index(o->m, lab[side]);
        if (idx[side] < 0)
            continue;
        drift[side] = o->drift[idx[side]] + dv[side];
        if (fabs(drift[side]) > VOLUME_DRIFT * o->m->label_volume[idx[side]] &&
            fabs(drift[side]) >= fabs(o->drift[idx[side]]))
            return false;
    }
    for (int side = 0; side < nl; side++)
        if (idx[side] >= 0)
            o->drift[idx[side]] = drift[side];
    return true;
}

/* ---- Triple lines ----------------------------------------------------------
 * A node where three labels meet along a line moves along it: the tangent
 * is the cross product of two of its interfaces' normals, and the moved
 * point is put back onto the line with the geometry's line call (COG §3.4)
 * across a small triangle normal to the tangent whose corners lie in the
 * three labels, one each (in the directions of the labels' sectors around
 * the line). */

/* The area-weighted normal of v's facets between labels a and b, oriented
 * from a to b. */
static void pair_normal(const opt3 *o, cog_index v, int32_t a, int32_t b, double nrm[3])
{
    const cog_mesh *m = o->m;
    nrm[0] = nrm[1] = nrm[2] = 0;
    for (cog_index s = o->vf_off[v]; s < o->vf_off[v + 1]; s++) {
        cog_index f = o->vf[s];
        int32_t la = m->facet_labels[2 * (size_t)f], lb = m->facet_labels[2 * (size_t)f + 1];
        if (!((la == a && lb == b) || (la == b && lb == a)))
            continue;
        double n[3];
        facet_normal(o, f, n);
        double sg = la == a ? 1 : -1;
        for (int d = 0; d < 3; d++)
            nrm[d] += sg * n[d];
    }
}

/* The line's tangent at v and, in the plane normal to it, the unit
 * directions u[k] into the sectors of the labels vla, vlb, vlc; false if
 * the line has no clear direction there. */
static bool line_frame(const opt3 *o, cog_index v, double t[3], double u[3][3])
{
    double n1[3], n2[3];
    pair_normal(o, v, o->vla[v], o->vlb[v], n1);
    pair_normal(o, v, o->vla[v], o->vlc[v], n2);
    cog_cross3(n1, n2, t);
    double l = sqrt(cog_dot3(t, t)), l1 = sqrt(cog_dot3(n1, n1)), l2 = sqrt(cog_dot3(n2, n2));
    /* Interfaces meeting at less than about 10 degrees: no reliable line. */
    if (!(l > 0.17 * l1 * l2))
        return false;
    for (int d = 0; d < 3; d++)
        t[d] /= l;
    const int32_t lab[3] = {o->vla[v], o->vlb[v], o->vlc[v]};
    const double *x = P(o, v);
    bool have[3] = {false, false, false};
    for (int k = 0; k < 3; k++) {
        double c[3] = {0, 0, 0};
        for (cog_index s = o->vs_off[v]; s < o->vs_off[v + 1]; s++) {
            cog_index cell = o->vs[s];
            if (o->lab[cell] != lab[k])
                continue;
            const cog_index *w = o->cv + 4 * (size_t)cell;
            for (int i = 0; i < 4; i++)
                for (int d = 0; d < 3; d++)
                    c[d] += P(o, w[i])[d] - x[d];
        }
        double ct = cog_dot3(c, t);
        for (int d = 0; d < 3; d++)
            c[d] -= ct * t[d];
        double lc = sqrt(cog_dot3(c, c));
        if (lc > 0) {
            for (int d = 0; d < 3; d++)
                u[k][d] = c[d] / lc;
            have[k] = true;
        }
    }
    /* An unmeshed label (the background) has no cells: its sector is the
     * one the others leave. */
    int missing = -1;
    for (int k = 0; k < 3; k++)
        if (!have[k]) {
            if (missing >= 0)
                return false;
            missing = k;
        }
    if (missing >= 0) {
        double c[3] = {0, 0, 0};
        for (int k = 0; k < 3; k++)
            if (k != missing)
                for (int d = 0; d < 3; d++)
                    c[d] -= u[k][d];
        double lc = sqrt(cog_dot3(c, c));
        if (!(lc > 1e-3))
            return false;
        for (int d = 0; d < 3; d++)
            u[missing][d] = c[d] / lc;
    }
    return true;
}

/* Puts y onto v's triple line: the line call across the triangle with
 * corners y + h u[k]; false unless the corners lie in their labels and
 * the call finds the line inside the triangle, with the three labels
 * around the point it returns. */
static bool project_to_line(const opt3 *o, cog_index v, double u[3][3], double h, double y[3])
{
    const int32_t lab[3] = {o->vla[v], o->vlb[v], o->vlc[v]};
    cog_node n[3], nf, nl;
    for (int k = 0; k < 3; k++) {
        cog_node_init(&n[k], y[0] + h * u[k][0], y[1] + h * u[k][1], y[2] + h * u[k][2]);
        if (!in_box(o, n[k].x))
            return false;
        if (cog_geometry_region(o->g, &n[k], k ? &n[k - 1] : NULL) != lab[k])
            return false;
    }
    cog_node_init(&nf, 0, 0, 0);
    if (!cog_geometry_face(o->g, &nf, &n[0], &n[1]))
        return false;
    cog_node_init(&nl, 0, 0, 0);
    if (cog_geometry_line(o->g, &nl, &nf, &n[0], &n[1], &n[2]) != COG_HIT_INNER || !in_box(o, nl.x))
        return false;
    /* The three labels close around the point. */
    double eps = 1e-3 * h;
    for (int k = 0; k < 3; k++) {
        cog_node q;
        cog_node_init(&q, nl.x[0] + eps * u[k][0], nl.x[1] + eps * u[k][1], nl.x[2] + eps * u[k][2]);
        if (!in_box(o, q.x) || cog_geometry_region(o->g, &q, &nl) != lab[k])
            return false;
    }
    memcpy(y, nl.x, sizeof nl.x);
    return true;
}

/* No incident interface facet turns over: each keeps its orientation
 * within 78 degrees of where it was with v at old. */
static bool facets_keep_orientation(opt3 *o, cog_index v, const double old[3])
{
    double *x = o->x + 3 * (size_t)v, now_x[3] = {x[0], x[1], x[2]};
    bool ok = true;
    for (cog_index s = o->vf_off[v]; s < o->vf_off[v + 1] && ok; s++) {
        cog_index f = o->vf[s];
        if (o->m->facet_labels[2 * (size_t)f + 1] == COG_LABEL_OUTSIDE)
            continue;
        double a[3], b[3];
        facet_normal(o, f, a);
        memcpy(x, old, sizeof now_x);
        facet_normal(o, f, b);
        memcpy(x, now_x, sizeof now_x);
        ok = cog_dot3(a, b) > 0.2 * sqrt(cog_dot3(a, a) * cog_dot3(b, b));
    }
    return ok;
}

/* Tries to move v to a better place; true if it moved. */
static bool smooth_vertex(opt3 *o, cog_index v)
{
    int kind = o->vkind[v];
    if (kind == V_FIXED)
        return false;
    cog_index worst = COG_NONE;
    double q0 = star_quality(o, v, &worst);
    if (q0 >= Q_SMOOTH || worst == COG_NONE)
        return false;
    double *x = o->x + 3 * (size_t)v, x0[3] = {x[0], x[1], x[2]};
    double nrm[3] = {0, 0, 0}, tan[3] = {0, 0, 0}, sector[3][3];
    if (kind == V_SURFACE && !surface_normal(o, v, nrm))
        return false;
    if (kind == V_LINE && !line_frame(o, v, tan, sector))
        return false;
    /* Length scale: the mean distance to the star's other vertices. */
    double L = 0, cen[3] = {0, 0, 0};
    int cnt = 0;
    for (cog_index s = o->vs_off[v]; s < o->vs_off[v + 1]; s++) {
        const cog_index *cv = o->cv + 4 * (size_t)o->vs[s];
        for (int i = 0; i < 4; i++)
            if (cv[i] != v) {
                double d[3];
                cog_sub3(P(o, cv[i]), x, d);
                L += sqrt(cog_dot3(d, d));
                for (int k = 0; k < 3; k++)
                    cen[k] += P(o, cv[i])[k];
                cnt++;
            }
    }
    if (!cnt)
        return false;
    L /= cnt;
    for (int k = 0; k < 3; k++)
        cen[k] /= cnt;
    /* Direction: the gradient of the worst cell's quality in v (central
     * differences), turned toward the star's centroid where both agree. */
    double grad[3], h = 1e-4 * L, lap[3];
    for (int k = 0; k < 3; k++) {
        double keep = x[k];
        x[k] = keep + h;
        double qp = cell_quality(o, worst);
        x[k] = keep - h;
        double qm = cell_quality(o, worst);
        x[k] = keep;
        grad[k] = (qp - qm) / (2 * h);
    }
    cog_sub3(cen, x, lap);
    double gl = sqrt(cog_dot3(grad, grad)), ll = sqrt(cog_dot3(lap, lap));
    if (gl > 0 && ll > 0 && cog_dot3(grad, lap) > 0)
        for (int k = 0; k < 3; k++)
            grad[k] = grad[k] / gl + lap[k] / ll;
    for (int k = 0; k < 3; k++)
        if (o->vfix[v] >> k & 1)
            grad[k] = 0;
    if (kind == V_SURFACE) {
        double gn = cog_dot3(grad, nrm);
        for (int k = 0; k < 3; k++)
            grad[k] -= gn * nrm[k];
    } else if (kind == V_LINE) {
        double gt = cog_dot3(grad, tan);
        for (int k = 0; k < 3; k++)
            grad[k] = gt * tan[k];
    }
    gl = sqrt(cog_dot3(grad, grad));
    if (!(gl > 0))
        return false;
    /* Backtracking line search: the longest step that improves. */
    bool moved = false;
    for (double step = 0.25 * L; step > 0.004 * L && !moved; step *= 0.5) {
        double y[3];
        for (int k = 0; k < 3; k++)
            y[k] = x0[k] + step * grad[k] / gl;
        if (kind == V_SURFACE && !project_to_interface(o, v, nrm, 0.5 * L, y))
            continue;
        if (kind == V_LINE && !project_to_line(o, v, sector, 0.5 * L, y) &&
            !project_to_line(o, v, sector, 0.15 * L, y))
            continue;
        for (int k = 0; k < 3; k++)
            if (o->vfix[v] >> k & 1)
                y[k] = x0[k];
        if (!in_box(o, y))
            continue;
        memcpy(x, y, sizeof y);
        cog_index w2 = COG_NONE;
        moved = star_quality_above(o, v, q0, &w2) > q0 && star_positive(o, v) &&
                (kind != V_SURFACE || (facets_keep_side(o, v, nrm) && volume_kept(o, v, x0))) &&
                (kind != V_LINE || (facets_keep_orientation(o, v, x0) && volume_kept(o, v, x0)));
    }
    if (!moved) {
        memcpy(x, x0, sizeof x0);
        return false;
    }
    for (cog_index s = o->vs_off[v]; s < o->vs_off[v + 1]; s++)
        o->cq[o->vs[s]] = cell_quality(o, o->vs[s]);
    return true;
}

static cog_status smooth_pass(opt3 *o, int64_t *changed)
{
    *changed = 0;
    /* Only vertices of cells under the smoothing threshold may move: only
     * their stars are needed. */
    uint8_t *want = calloc((size_t)o->nv, 1);
    if (!want)
        return cog_fail(o->ctx, COG_ERR_NOMEM, "optimiser: out of memory for the smoothing");
    for (cog_index c = 0; c < o->nc; c++)
        if (!o->dead[c] && cached(o, c) < Q_SMOOTH)
            for (int i = 0; i < 4; i++)
                want[o->cv[4 * (size_t)c + i]] = o->vkind[o->cv[4 * (size_t)c + i]] != V_FIXED;
    cog_status st = build_stars(o, want);
    if (st != COG_OK) {
        free(want);
        return st;
    }
    for (cog_index v = 0; v < o->nv; v++) {
        if (!want[v])
            continue;
        if (smooth_vertex(o, v)) {
            (*changed)++;
            o->vmoved[v] = o->pass;
            if (o->vkind[v] == V_FREE || o->vkind[v] == V_BOX)
                o->smoothed++;
            else
                o->slid++;
        }
    }
    free(want);
    return COG_OK;
}

/* ------------------------------------------------------------------------ */
/* Edge contraction.                                                        */

/* Points of the pipeline a hair apart (a correction point next to a triple
 * point, two crossings of one interface close together) make cells with
 * one short edge that no flip or move mends: every cell around the edge
 * keeps it. Contracting the edge removes it: vertex u goes, and each of its
 * cells without w takes w in its place (Klingner & Shewchuk list the
 * contraction among their operations). Allowed where the boundary stays
 * what it was: u inside one label goes to any neighbour; u on one
 * interface only along an edge of that interface; u on a triple line only
 * along the line (an edge of all three of its interfaces); vertices on the
 * box, at quadruple points or where an interface meets the box stay. The
 * cells around the edge vanish: their two faces without u or w become one,
 * which must not join two interfaces (the cell's label would vanish
 * there). Taken only if the new cells are positive (exact orientation), the
 * vertex links agree (the link condition, for the cells and for each
 * interface), the labels' volume budgets hold, and the worst cell of u's
 * star gets better. */

#define MAX_STAR 256
/* A hair edge: shorter than this times its cell's longest edge. Where two
 * interfaces run together (a layer thinner than a voxel pinched out at the
 * rim of a hole in it, the abdomen's capsule) the pipeline leaves points
 * of both a hair apart, and the cells between them have angles of 1 or 2
 * degrees that the kinds' rules above keep: such an edge may be contracted
 * whatever its ends lie on (not off the box), moving the boundary by less
 * than this fraction of the local size. */
#define HAIR 0.05

typedef struct collapse_work {
    int32_t *mark;   /* [nv] token: a vertex of w's cells without u */
    int32_t *amark;  /* [nv] token: a vertex of the cells around edge uw */
    int32_t token;
    uint8_t *locked; /* [nv] a vertex whose star changed in this pass */
    uint8_t *fdead;  /* [nfacet] facets that vanished in this pass */
    uint8_t *reclass; /* [nv] a vertex whose boundary changed kind: classified anew */
    int64_t nreclass; /* contractions that set some */
    int64_t gone;
} collapse_work;

/* Is the boundary kept if u goes to w? Checks the vertex kinds and that
 * edge uw lies on u's interfaces (on none of the box's facets). A hair
 * edge (see HAIR) may go across interfaces: u only must not be on the
 * box. */
static bool collapse_kinds(const opt3 *o, cog_index u, cog_index w, bool hair)
{
    const cog_mesh *m = o->m;
    int kind = o->vkind[u];
    if (hair) {
        /* A hair edge goes whatever u lies on, but not off the box. */
        if (o->vfix[u])
            return false;
        for (cog_index s = o->vf_off[u]; s < o->vf_off[u + 1]; s++)
            if (m->facet_labels[2 * (size_t)o->vf[s] + 1] == COG_LABEL_OUTSIDE)
                return false;
        return true;
    }
    if (kind == V_FREE)
        return true;
    if ((kind != V_SURFACE && kind != V_LINE) || o->vfix[u])
        return false;
    int32_t want[3][2] = {{o->vla[u], o->vlb[u]}, {0, 0}, {0, 0}};
    int nwant = 1;
    if (kind == V_LINE) {
        int32_t a = o->vla[u], b = o->vlb[u], c = o->vlc[u];
        int32_t p[3][2] = {{a, b}, {a, c}, {b, c}};
        memcpy(want, p, sizeof p);
        nwant = 3;
    }
    bool seen[3] = {false, false, false};
    for (cog_index s = o->vf_off[u]; s < o->vf_off[u + 1]; s++) {
        cog_index f = o->vf[s];
        const cog_index *t = m->facets + 3 * (size_t)f;
        if (t[0] != w && t[1] != w && t[2] != w)
            continue;
        int32_t la = m->facet_labels[2 * (size_t)f], lb = m->facet_labels[2 * (size_t)f + 1];
        if (lb == COG_LABEL_OUTSIDE)
            return false;
        int32_t x = la < lb ? la : lb, y = la < lb ? lb : la;
        for (int i = 0; i < nwant; i++)
            seen[i] |= want[i][0] == x && want[i][1] == y;
    }
    for (int i = 0; i < nwant; i++)
        if (!seen[i])
            return false;
    return true;
}

static bool facet_has(const cog_index *t, cog_index v)
{
    return t[0] == v || t[1] == v || t[2] == v;
}

/* Every interface stays a manifold: where a facet of u (without w) and a
 * facet of w (without u) of one face share a vertex x, the facet (u, w, x)
 * of that face must exist. */
static bool collapse_facets_ok(const opt3 *o, cog_index u, cog_index w)
{
    const cog_mesh *m = o->m;
    for (cog_index s = o->vf_off[u]; s < o->vf_off[u + 1]; s++) {
        const cog_index *t = m->facets + 3 * (size_t)o->vf[s];
        if (facet_has(t, w))
            continue;
        int32_t face = m->facet_face[o->vf[s]];
        for (int i = 0; i < 3; i++) {
            cog_index x = t[i];
            if (x == u)
                continue;
            bool near_w = false, joined = false;
            for (cog_index r = o->vf_off[w]; r < o->vf_off[w + 1]; r++) {
                cog_index g = o->vf[r];
                const cog_index *q = m->facets + 3 * (size_t)g;
                if (m->facet_face[g] != face || !facet_has(q, x))
                    continue;
                if (facet_has(q, u))
                    joined = true;
                else
                    near_w = true;
            }
            if (near_w && !joined)
                return false;
        }
    }
    return true;
}

/* Cell c holds edge uw: the places of u and w in it, its other two
 * vertices ab, and its neighbours across the face without w (X, holding
 * u) and the face without u (Y). */
static void edge_sides(const opt3 *o, cog_index c, cog_index u, cog_index w, int *iu, int *iw, cog_index ab[2],
                       cog_index *X, cog_index *Y)
{
    const cog_index *v = o->cv + 4 * (size_t)c;
    *iu = *iw = 0;
    int k = 0;
    for (int i = 0; i < 4; i++) {
        if (v[i] == u)
            *iu = i;
        else if (v[i] == w)
            *iw = i;
        else
            ab[k++] = v[i];
    }
    *X = o->cn[4 * (size_t)c + *iw];
    *Y = o->cn[4 * (size_t)c + *iu];
}

/* The face id of label pair (a, b), or -1 if the two never meet. */
static int32_t pair_face(const cog_mesh *m, int32_t a, int32_t b)
{
    int32_t x = a < b ? a : b, y = a < b ? b : a;
    for (int32_t f = 0; f < m->nface; f++)
        if (m->face_label[2 * (size_t)f] == x && m->face_label[2 * (size_t)f + 1] == y)
            return f;
    return -1;
}

/* The label beyond facet f seen from label L. */
static int32_t facet_other(const cog_mesh *m, cog_index f, int32_t L)
{
    int32_t a = m->facet_labels[2 * (size_t)f], b = m->facet_labels[2 * (size_t)f + 1];
    return a == L ? b : a;
}

/* A cell around a hair edge uw of label L whose faces without u and
 * without w both lie on interfaces (a layer pinched to a hair, where two
 * interfaces run together): after the contraction the labels beyond the
 * two faces, lx beyond (u, a, b) and ly beyond (w, a, b), meet at (w, a,
 * b). Possible where they are one label (both facets go) or a pair that
 * meets elsewhere (its face id), and at least one of them is meshed. */
static bool pinch_ok(const opt3 *o, cog_index c, cog_index u, cog_index w, const cog_index ab[2], cog_index X,
                     cog_index Y)
{
    const cog_mesh *m = o->m;
    int32_t L = o->lab[c];
    cog_index f1 = facet_of(o, u, ab[0], ab[1]), f2 = facet_of(o, w, ab[0], ab[1]);
    if (f1 == COG_NONE || f2 == COG_NONE || (X == COG_NONE && Y == COG_NONE))
        return false;
    int32_t lx = facet_other(m, f1, L), ly = facet_other(m, f2, L);
    if (lx == COG_LABEL_OUTSIDE || ly == COG_LABEL_OUTSIDE)
        return false;
    return lx == ly || pair_face(m, lx, ly) >= 0;
}

/* Could u go to w? If so, *q is the worst quality of u's cells after it
 * (it must beat floor, their worst before). */
static bool collapse_eval(opt3 *o, collapse_work *cw, cog_index u, cog_index w, double floor, bool hair, double *q)
{
    const cog_mesh *m = o->m;
    cog_index s0 = o->vs_off[u], s1 = o->vs_off[u + 1];
    if (s1 - s0 > MAX_STAR || cw->locked[u] || cw->locked[w] || !collapse_kinds(o, u, w, hair))
        return false;
    /* The new cells: positive and better than the floor. */
    double worst = INFINITY;
    int nd = 0;
    for (cog_index s = s0; s < s1; s++) {
        cog_index c = o->vs[s];
        const cog_index *v = o->cv + 4 * (size_t)c;
        if (has_vertex(v, w)) {
            nd++;
            continue;
        }
        cog_index nv4[4];
        for (int i = 0; i < 4; i++)
            nv4[i] = v[i] == u ? w : v[i];
        double qc = tet_quality(P(o, nv4[0]), P(o, nv4[1]), P(o, nv4[2]), P(o, nv4[3]));
        if (!(qc > floor + FLIP_GAIN) || !positive(o, nv4))
            return false;
        worst = min2(worst, qc);
    }
    if (nd == 0)
        return false;
    /* The cells around the edge: their faces without u and without w
     * become one face, which may be an interface on one side only (or,
     * for a hair edge, on both: pinch_ok). */
    bool reshaped = false;
    cw->token++;
    for (cog_index s = s0; s < s1; s++) {
        cog_index c = o->vs[s];
        const cog_index *v = o->cv + 4 * (size_t)c;
        if (!has_vertex(v, w))
            continue;
        int iu, iw;
        cog_index X, Y, ab[2];
        edge_sides(o, c, u, w, &iu, &iw, ab, &X, &Y);
        cw->amark[ab[0]] = cw->amark[ab[1]] = cw->token;
        int32_t L = o->lab[c];
        bool iu_face = X == COG_NONE || o->lab[X] != L, iw_face = Y == COG_NONE || o->lab[Y] != L;
        if (iu_face && iw_face) {
            if (!hair || !pinch_ok(o, c, u, w, ab, X, Y))
                return false;
            reshaped = true;
        } else if (iu_face && facet_of(o, u, ab[0], ab[1]) == COG_NONE) {
            /* Face (u, a, b) must be a facet, to become (w, a, b). */
            return false;
        }
    }
    /* The link condition: a vertex next to u and to w (outside u's star)
     * lies on a cell around the edge; an edge next to both spans one. */
    for (cog_index s = o->vs_off[w]; s < o->vs_off[w + 1]; s++) {
        const cog_index *v = o->cv + 4 * (size_t)o->vs[s];
        if (has_vertex(v, u))
            continue;
        for (int i = 0; i < 4; i++)
            cw->mark[v[i]] = cw->token;
    }
    for (cog_index s = s0; s < s1; s++) {
        const cog_index *v = o->cv + 4 * (size_t)o->vs[s];
        if (has_vertex(v, w))
            continue;
        for (int i = 0; i < 4; i++)
            if (v[i] != u && cw->mark[v[i]] == cw->token && cw->amark[v[i]] != cw->token)
                return false;
        for (int i = 0; i < 4; i++)
            for (int k = i + 1; k < 4; k++) {
                cog_index x = v[i], y = v[k];
                if (x == u || y == u || cw->amark[x] != cw->token || cw->amark[y] != cw->token)
                    continue;
                /* Triangle (u, x, y) exists; (w, x, y) outside u's star
                 * would be a second copy unless (u, w, x, y) is a cell. */
                bool twin = false;
                for (cog_index r = o->vs_off[w]; r < o->vs_off[w + 1] && !twin; r++) {
                    const cog_index *t = o->cv + 4 * (size_t)o->vs[r];
                    twin = !has_vertex(t, u) && has_vertex(t, x) && has_vertex(t, y);
                }
                bool around = false;
                for (cog_index r = s0; r < s1 && twin && !around; r++) {
                    const cog_index *t = o->cv + 4 * (size_t)o->vs[r];
                    around = has_vertex(t, w) && has_vertex(t, x) && has_vertex(t, y);
                }
                if (twin && !around)
                    return false;
            }
    }
    if (!collapse_facets_ok(o, u, w))
        return false;
    /* The labels' volume budgets. */
    int32_t lab[8];
    double dv[8];
    int nl = 0;
    for (cog_index s = s0; s < s1; s++) {
        cog_index c = o->vs[s];
        const cog_index *v = o->cv + 4 * (size_t)c;
        double before = cell_volume(o, c), after = 0;
        if (!has_vertex(v, w)) {
            const double *p[4];
            for (int i = 0; i < 4; i++)
                p[i] = P(o, v[i] == u ? w : v[i]);
            after = tet_volume(p[0], p[1], p[2], p[3]);
        }
        int i = 0;
        while (i < nl && lab[i] != o->lab[c])
            i++;
        if (i == nl) {
            if (nl == 8)
                return false;
            lab[nl] = o->lab[c];
            dv[nl++] = 0;
        }
        dv[i] += after - before;
    }
    for (int i = 0; i < nl; i++) {
        int32_t idx = label_index(m, lab[i]);
        if (idx < 0)
            continue;
        double drift = o->drift[idx] + dv[i];
        if (fabs(drift) > VOLUME_DRIFT * m->label_volume[idx] && fabs(drift) >= fabs(o->drift[idx]))
            return false;
    }
    /* Where a pinch changes the boundary's shape, w may become a vertex
     * that stays (a junction of lines): w's other cells must beat the
     * floor too, or the worst of them would be left for good. */
    if (reshaped)
        for (cog_index s = o->vs_off[w]; s < o->vs_off[w + 1]; s++) {
            cog_index c = o->vs[s];
            if (!has_vertex(o->cv + 4 * (size_t)c, u)) {
                if (!(cached(o, c) > floor))
                    return false;
                worst = min2(worst, cached(o, c));
            }
        }
    *q = worst;
    return true;
}

/* Contracts u into w (collapse_eval said yes); true if a cell around the
 * edge was pinched (pinch_ok). */
static bool collapse_apply(opt3 *o, collapse_work *cw, cog_index u, cog_index w)
{
    cog_mesh *m = o->m;
    cog_index s0 = o->vs_off[u], s1 = o->vs_off[u + 1];
    /* Volumes first, while the cells are as they were. */
    for (cog_index s = s0; s < s1; s++) {
        cog_index c = o->vs[s];
        int32_t idx = label_index(m, o->lab[c]);
        if (idx >= 0)
            o->drift[idx] -= cell_volume(o, c);
    }
    /* The cells around the edge go, their neighbours X and Y joined. A
     * pinched one (pinch_ok) takes its facet (u, a, b) along; (w, a, b)
     * goes too or becomes the facet between the labels beyond. */
    cog_index pf[MAX_STAR], pcell[MAX_STAR][2];
    int32_t pl[MAX_STAR][2];
    int np = 0;
    bool pinched = false;
    for (cog_index s = s0; s < s1; s++) {
        cog_index c = o->vs[s];
        cog_index *v = o->cv + 4 * (size_t)c;
        for (int i = 0; i < 4; i++)
            cw->locked[v[i]] = 1;
        if (!has_vertex(v, w))
            continue;
        int iu, iw;
        cog_index X, Y, ab[2];
        edge_sides(o, c, u, w, &iu, &iw, ab, &X, &Y);
        int32_t L = o->lab[c];
        if ((X == COG_NONE || o->lab[X] != L) && (Y == COG_NONE || o->lab[Y] != L)) {
            cog_index f1 = facet_of(o, u, ab[0], ab[1]), f2 = facet_of(o, w, ab[0], ab[1]);
            int32_t lx = facet_other(m, f1, L), ly = facet_other(m, f2, L);
            cw->fdead[f1] = 1;
            pinched = true;
            if (lx == ly) {
                cw->fdead[f2] = 1;
            } else {
                pf[np] = f2;
                pcell[np][0] = X;
                pcell[np][1] = Y;
                pl[np][0] = lx;
                pl[np][1] = ly;
                np++;
            }
            cw->reclass[ab[0]] = cw->reclass[ab[1]] = cw->reclass[w] = 1;
        }
        cw->nreclass += pinched;
        for (int j = 0; j < 4 && X != COG_NONE; j++)
            if (o->cn[4 * (size_t)X + j] == c)
                o->cn[4 * (size_t)X + j] = Y;
        for (int j = 0; j < 4 && Y != COG_NONE; j++)
            if (o->cn[4 * (size_t)Y + j] == c)
                o->cn[4 * (size_t)Y + j] = X;
        o->dead[c] = 1;
        o->freelist[o->nfree++] = c;
    }
    for (cog_index s = o->vs_off[w]; s < o->vs_off[w + 1]; s++) {
        const cog_index *v = o->cv + 4 * (size_t)o->vs[s];
        for (int i = 0; i < 4; i++)
            cw->locked[v[i]] = 1;
    }
    for (cog_index s = s0; s < s1; s++) {
        cog_index c = o->vs[s];
        if (o->dead[c])
            continue;
        cog_index *v = o->cv + 4 * (size_t)c;
        for (int i = 0; i < 4; i++)
            if (v[i] == u)
                v[i] = w;
        o->cq[c] = cell_quality(o, c);
        o->tried[c] = -1;
        o->itried[c] = -1;
        memset(o->efail + 6 * (size_t)c, 0, 6);
        int32_t idx = label_index(m, o->lab[c]);
        if (idx >= 0)
            o->drift[idx] += cell_volume(o, c);
        for (int i = 0; i < 4; i++)
            o->vmoved[v[i]] = o->pass;
    }
    /* Facets: those of the edge vanish, the others of u take w. */
    for (cog_index s = o->vf_off[u]; s < o->vf_off[u + 1]; s++) {
        cog_index f = o->vf[s];
        cog_index *t = m->facets + 3 * (size_t)f;
        if (facet_has(t, w)) {
            cw->fdead[f] = 1;
            continue;
        }
        for (int i = 0; i < 3; i++)
            if (t[i] == u)
                t[i] = w;
    }
    /* The pinched facets join the labels beyond, oriented out of the
     * meshed one (the smaller if both are). */
    for (int i = 0; i < np; i++) {
        int k = pcell[i][0] == COG_NONE ? 1 : pcell[i][1] == COG_NONE ? 0 : pl[i][0] < pl[i][1] ? 0 : 1;
        cog_index C = pcell[i][k];
        const cog_index *t = m->facets + 3 * (size_t)pf[i];
        int j = 0; /* C's vertex off the facet */
        while (facet_has(t, o->cv[4 * (size_t)C + j]))
            j++;
        set_facet(o, pf[i], C, j, pl[i][k], pl[i][1 - k]);
        m->facet_face[pf[i]] = pair_face(m, pl[i][0], pl[i][1]);
    }
    o->vkind[u] = V_FIXED;
    cw->gone++;
    return pinched;
}

/* Drops the facets that vanished; the vertex-facet lists anew. */
static cog_status compact_facets(opt3 *o, const uint8_t *fdead)
{
    cog_mesh *m = o->m;
    cog_index k = 0;
    for (cog_index f = 0; f < m->nfacet; f++) {
        if (fdead[f])
            continue;
        if (k != f) {
            memcpy(m->facets + 3 * (size_t)k, m->facets + 3 * (size_t)f, 3 * sizeof *m->facets);
            m->facet_face[k] = m->facet_face[f];
            m->facet_labels[2 * (size_t)k] = m->facet_labels[2 * (size_t)f];
            m->facet_labels[2 * (size_t)k + 1] = m->facet_labels[2 * (size_t)f + 1];
        }
        k++;
    }
    m->nfacet = k;
    return build_vertex_facets(o);
}

static cog_status collapse_pass(opt3 *o, int64_t *changed)
{
    static const int E[6][2] = {{0, 1}, {0, 2}, {0, 3}, {1, 2}, {1, 3}, {2, 3}};
    *changed = 0;
    cog_status st = build_stars(o, NULL);
    if (st != COG_OK)
        return st;
    collapse_work cw = {0};
    cw.mark = calloc((size_t)o->nv, sizeof *cw.mark);
    cw.amark = calloc((size_t)o->nv, sizeof *cw.amark);
    cw.locked = calloc((size_t)o->nv, 1);
    cw.fdead = calloc((size_t)o->m->nfacet + 1, 1);
    cw.reclass = calloc((size_t)o->nv, 1);
    if (!cw.mark || !cw.amark || !cw.locked || !cw.fdead || !cw.reclass) {
        st = cog_fail(o->ctx, COG_ERR_NOMEM, "optimiser: out of memory for the edge contraction");
        goto done;
    }
    cog_index end = o->nc;
    for (cog_index c = 0; c < end; c++) {
        if (o->dead[c] || cached(o, c) >= Q_SMOOTH)
            continue;
        const cog_index *v = o->cv + 4 * (size_t)c;
        cog_index bu = COG_NONE, bw = COG_NONE;
        double best = -INFINITY, lmax2 = 0;
        bool across = false;
        for (int e = 0; e < 6; e++) {
            double d[3];
            cog_sub3(P(o, v[E[e][0]]), P(o, v[E[e][1]]), d);
            lmax2 = fmax(lmax2, cog_dot3(d, d));
        }
        for (int e = 0; e < 6; e++)
            for (int dir = 0; dir < 2; dir++) {
                cog_index u = v[E[e][dir]], w = v[E[e][1 - dir]];
                /* The worst of u's cells before: the new ones must beat it. */
                double floor = INFINITY;
                for (cog_index s = o->vs_off[u]; s < o->vs_off[u + 1]; s++)
                    floor = min2(floor, cached(o, o->vs[s]));
                double q, d[3];
                cog_sub3(P(o, u), P(o, w), d);
                bool hair = cog_dot3(d, d) < HAIR * HAIR * lmax2;
                if (collapse_eval(o, &cw, u, w, fmax(floor, best), hair, &q) && q > best) {
                    best = q;
                    bu = u;
                    bw = w;
                    across = hair && !collapse_kinds(o, u, w, false);
                }
            }
        if (bu != COG_NONE) {
            bool pinched = collapse_apply(o, &cw, bu, bw);
            o->hair += across || pinched;
            /* Across its kinds' rules, w now has u's boundary too. */
            if (across)
                cw.reclass[bw] = 1;
            cw.nreclass += across;
            (*changed)++;
        }
    }
    if (cw.gone > 0)
        st = compact_facets(o, cw.fdead);
    for (cog_index v = 0; v < o->nv && st == COG_OK && cw.nreclass > 0; v++)
        if (cw.reclass[v] && o->vkind[v] != V_FIXED)
            classify_vertex(o, v);
    o->collapsed += cw.gone;
done:
    free(cw.mark);
    free(cw.amark);
    free(cw.locked);
    free(cw.fdead);
    free(cw.reclass);
    return st;
}

/* ------------------------------------------------------------------------ */
/* Vertex insertion.                                                        */

/* Room for one more vertex in every per-vertex array. */
static cog_status grow_vertices(opt3 *o)
{
    if ((size_t)o->nv < o->vcap)
        return COG_OK;
    void **const arr[] = {(void **)&o->m->xyz, (void **)&o->vkind, (void **)&o->vfix,  (void **)&o->vla,
                          (void **)&o->vlb,    (void **)&o->vlc,   (void **)&o->vmoved};
    const size_t size[] = {3 * sizeof *o->m->xyz, 1, 1, sizeof *o->vla, sizeof *o->vlb, sizeof *o->vlc,
                           sizeof *o->vmoved};
    size_t off_cap = o->vcap + 1;
    cog_status st = grow_together(o, arr, size, 7, &o->vcap, (size_t)o->nv + 1, "optimiser vertices");
    o->x = o->m->xyz;
    if (st != COG_OK)
        return st;
    return cog_grow(o->ctx, (void **)&o->vf_off, &off_cap, o->vcap + 1, sizeof *o->vf_off, "optimiser vertices");
}

/* The worst quality of the cells that join p to the cavity's outer faces
 * (face j of cell cav[k] for each (k, j) in out), -1 if one is flat or
 * inverted. */
static double fan_quality(const opt3 *o, const cog_index *cav, const uint8_t (*out)[2], int nout, const double *p)
{
    double q = INFINITY;
    for (int i = 0; i < nout && q > 0; i++) {
        const cog_index *v = o->cv + 4 * (size_t)cav[out[i][0]];
        const double *w[4] = {P(o, v[0]), P(o, v[1]), P(o, v[2]), P(o, v[3])};
        w[out[i][1]] = p;
        q = min2(q, tet_quality(w[0], w[1], w[2], w[3]));
    }
    return q;
}

static bool in_cavity(const cog_index *cav, int ncav, cog_index c)
{
    for (int i = 0; i < ncav; i++)
        if (cav[i] == c)
            return true;
    return false;
}

#define MAX_CAVITY 7

/* Klingner & Shewchuk's vertex insertion, inside one label: the cavity
 * grows from bad cell c over the same-label neighbours whose outer face
 * would make a cell no better than the worst one now, a new vertex is put
 * where the worst cell of its fan is best (hill climbing from the
 * cavity's centroid), and the fan replaces the cavity if its worst cell
 * beats the cavity's. The new vertex lies inside the label, so no
 * interface, box face or label changes. */
static cog_status insert_vertex(opt3 *o, cog_index c, bool *done)
{
    *done = false;
    int32_t lab = o->lab[c];
    cog_index cav[MAX_CAVITY] = {c};
    int ncav = 1;
    double q_old = cached(o, c), p[3] = {0, 0, 0};
    const cog_index *v = o->cv + 4 * (size_t)c;
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++)
            p[k] += 0.25 * P(o, v[i])[k];
    for (bool grew = true; grew;) {
        grew = false;
        for (int i = 0; i < ncav && !grew; i++)
            for (int j = 0; j < 4 && !grew; j++) {
                cog_index n = o->cn[4 * (size_t)cav[i] + j];
                if (n == COG_NONE || o->lab[n] != lab || in_cavity(cav, ncav, n) || ncav == MAX_CAVITY)
                    continue;
                uint8_t f[1][2] = {{(uint8_t)i, (uint8_t)j}};
                if (fan_quality(o, cav, (const uint8_t(*)[2])f, 1, p) > q_old)
                    continue;
                cav[ncav++] = n;
                q_old = min2(q_old, cached(o, n));
                grew = true;
            }
    }
    /* The outer faces, and the cavity's vertices (each must be on one). */
    uint8_t out[4 * MAX_CAVITY][2];
    int nout = 0;
    for (int i = 0; i < ncav; i++)
        for (int j = 0; j < 4; j++)
            if (!in_cavity(cav, ncav, o->cn[4 * (size_t)cav[i] + j]) || o->cn[4 * (size_t)cav[i] + j] == COG_NONE) {
                out[nout][0] = (uint8_t)i;
                out[nout][1] = (uint8_t)j;
                nout++;
            }
    if (nout > 2 * MAX_RING)
        return COG_OK;
    for (int i = 0; i < ncav; i++)
        for (int a = 0; a < 4; a++) {
            cog_index w = o->cv[4 * (size_t)cav[i] + a];
            bool seen = false;
            for (int f = 0; f < nout && !seen; f++)
                seen = o->cv[4 * (size_t)cav[out[f][0]] + out[f][1]] != w &&
                       has_vertex(o->cv + 4 * (size_t)cav[out[f][0]], w);
            if (!seen)
                return COG_OK;
        }
    /* Start at the better of the bad cell's centroid and the centroid of
     * the outer faces' corners; then climb along the gradient of the
     * worst fan cell's quality. */
    double cen[3] = {0, 0, 0}, L = 0;
    for (int f = 0; f < nout; f++) {
        const cog_index *w = o->cv + 4 * (size_t)cav[out[f][0]];
        for (int a = 0; a < 4; a++)
            if (a != out[f][1])
                for (int k = 0; k < 3; k++)
                    cen[k] += P(o, w[a])[k] / (3.0 * nout);
    }
    double qp = fan_quality(o, cav, (const uint8_t(*)[2])out, nout, p);
    double qc = fan_quality(o, cav, (const uint8_t(*)[2])out, nout, cen);
    if (qc > qp) {
        memcpy(p, cen, sizeof p);
        qp = qc;
    }
    for (int f = 0; f < nout; f++) {
        const cog_index *w = o->cv + 4 * (size_t)cav[out[f][0]];
        for (int a = 0; a < 4; a++)
            if (a != out[f][1]) {
                double d[3];
                cog_sub3(P(o, w[a]), p, d);
                L += sqrt(cog_dot3(d, d)) / (3.0 * nout);
            }
    }
    for (int it = 0; it < 24; it++) {
        /* The worst fan cell and the gradient of its quality in p. */
        double g[3], h = 1e-4 * L;
        for (int k = 0; k < 3; k++) {
            double keep = p[k];
            p[k] = keep + h;
            double a = fan_quality(o, cav, (const uint8_t(*)[2])out, nout, p);
            p[k] = keep - h;
            double b = fan_quality(o, cav, (const uint8_t(*)[2])out, nout, p);
            p[k] = keep;
            g[k] = (a - b) / (2 * h);
        }
        double gl = sqrt(cog_dot3(g, g));
        if (!(gl > 0))
            break;
        bool better = false;
        for (double step = 0.25 * L; step > 0.002 * L && !better; step *= 0.5) {
            double y[3] = {p[0] + step * g[0] / gl, p[1] + step * g[1] / gl, p[2] + step * g[2] / gl};
            double qy = fan_quality(o, cav, (const uint8_t(*)[2])out, nout, y);
            if (qy > qp) {
                memcpy(p, y, sizeof p);
                qp = qy;
                better = true;
            }
        }
        if (!better)
            break;
    }
    /* Worth it, exactly positive, and a tiling of the cavity. */
    if (!(qp > q_old + 0.01))
        return COG_OK;
    cog_index nv4[4 * 2 * MAX_RING];
    double vol_old = 0, vol_new = 0;
    for (int i = 0; i < ncav; i++)
        vol_old += cell_volume(o, cav[i]);
    for (int f = 0; f < nout; f++) {
        const cog_index *w = o->cv + 4 * (size_t)cav[out[f][0]];
        const double *x[4] = {P(o, w[0]), P(o, w[1]), P(o, w[2]), P(o, w[3])};
        x[out[f][1]] = p;
        if (cog_orient3d(x[0], x[1], x[2], x[3]) <= 0)
            return COG_OK;
        double ab[3], ac[3], ad[3], t[3];
        cog_sub3(x[1], x[0], ab);
        cog_sub3(x[2], x[0], ac);
        cog_sub3(x[3], x[0], ad);
        cog_cross3(ac, ad, t);
        vol_new += cog_dot3(ab, t) / 6;
    }
    if (!(fabs(vol_new - vol_old) <= 1e-9 * vol_old))
        return COG_OK;
    cog_status st = grow_vertices(o);
    if (st != COG_OK)
        return st;
    cog_index nvx = o->nv++;
    memcpy(o->x + 3 * (size_t)nvx, p, sizeof p);
    o->vkind[nvx] = V_FREE;
    o->vfix[nvx] = 0;
    o->vla[nvx] = o->vlb[nvx] = o->vlc[nvx] = 0;
    o->vmoved[nvx] = o->pass;
    o->vf_off[nvx + 1] = o->vf_off[nvx];
    for (int f = 0; f < nout; f++) {
        memcpy(nv4 + 4 * f, o->cv + 4 * (size_t)cav[out[f][0]], 4 * sizeof *nv4);
        nv4[4 * f + out[f][1]] = nvx;
    }
    if ((st = replace_cells(o, cav, ncav, nv4, nout, lab)) != COG_OK)
        return st;
    o->inserted++;
    *done = true;
    return COG_OK;
}

static cog_status insert_pass(opt3 *o, int64_t *changed)
{
    *changed = 0;
    cog_index end = o->nc;
    for (cog_index c = 0; c < end; c++) {
        if (o->dead[c] || cached(o, c) >= Q_SMOOTH)
            continue;
        if (!worth_retry(o, c, o->itried[c]))
            continue;
        bool done = false;
        cog_status st = insert_vertex(o, c, &done);
        if (st != COG_OK)
            return st;
        *changed += done;
        if (!done)
            o->itried[c] = o->pass;
    }
    return COG_OK;
}

/* ------------------------------------------------------------------------ */

static void angle_range(const opt3 *o, double *amin, double *amax)
{
    /* Smallest and largest dihedral angle: the largest and smallest cosine
     * over all edges, from the faces' outward normals (the cosine of the
     * dihedral angle at the edge two faces share is minus the cosine of
     * the angle between their normals); two inverse cosines at the end. */
    static const int F[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
    double cmax = -2, cmin = 2;
    cog_index at_max = COG_NONE, at_min = COG_NONE;
    for (cog_index c = 0; c < o->nc; c++) {
        if (o->dead[c])
            continue;
        const cog_index *v = o->cv + 4 * (size_t)c;
        double n[4][3];
        for (int f = 0; f < 4; f++) {
            double e1[3], e2[3];
            cog_sub3(P(o, v[F[f][1]]), P(o, v[F[f][0]]), e1);
            cog_sub3(P(o, v[F[f][2]]), P(o, v[F[f][0]]), e2);
            cog_cross3(e1, e2, n[f]);
            double l = sqrt(cog_dot3(n[f], n[f]));
            for (int k = 0; k < 3; k++)
                n[f][k] = l > 0 ? n[f][k] / l : 0;
        }
        for (int f = 0; f < 4; f++)
            for (int g = f + 1; g < 4; g++) {
                double cs = -cog_dot3(n[f], n[g]);
                if (cs > cmax) {
                    cmax = cs;
                    at_max = c;
                }
                if (cs < cmin) {
                    cmin = cs;
                    at_min = c;
                }
            }
    }
    /* The two cells found, their angles accurately (an inverse cosine
     * loses the small ones). */
    *amin = 180;
    *amax = 0;
    cog_index which[2] = {at_max, at_min};
    static const int E[6][4] = {{0, 1, 2, 3}, {0, 2, 1, 3}, {0, 3, 1, 2}, {1, 2, 0, 3}, {1, 3, 0, 2}, {2, 3, 0, 1}};
    for (int w = 0; w < 2; w++) {
        if (which[w] == COG_NONE)
            continue;
        const cog_index *v = o->cv + 4 * (size_t)which[w];
        for (int e = 0; e < 6; e++) {
            double ab[3], ap[3], aq[3], n1[3], n2[3], t[3];
            cog_sub3(P(o, v[E[e][1]]), P(o, v[E[e][0]]), ab);
            cog_sub3(P(o, v[E[e][2]]), P(o, v[E[e][0]]), ap);
            cog_sub3(P(o, v[E[e][3]]), P(o, v[E[e][0]]), aq);
            cog_cross3(ab, ap, n1);
            cog_cross3(ab, aq, n2);
            cog_cross3(n1, n2, t);
            double ang = atan2(sqrt(cog_dot3(t, t)), cog_dot3(n1, n2)) * (180 / M_PI);
            *amin = min2(*amin, ang);
            *amax = ang > *amax ? ang : *amax;
        }
    }
}

static int64_t count_bad(const opt3 *o)
{
    int64_t n = 0;
    for (cog_index c = 0; c < o->nc; c++)
        n += !o->dead[c] && cached(o, c) < Q_TARGET;
    return n;
}

/* Back into the mesh: live cells compacted in order, label volumes anew. */
static cog_status write_back(opt3 *o)
{
    cog_mesh *m = o->m;
    cog_status st = COG_OK;
    cog_index n = 0;
    for (cog_index c = 0; c < o->nc; c++)
        n += !o->dead[c];
    cog_index *cells = cog_alloc_array(o->ctx, 4 * (size_t)n, sizeof *cells, false, "mesh cells", &st);
    int32_t *lab = cells ? cog_alloc_array(o->ctx, (size_t)n, sizeof *lab, false, "mesh cells", &st) : NULL;
    if (!lab) {
        free(cells);
        return st;
    }
    /* Vertices: those of live cells, in order (a contraction leaves one
     * in none). */
    cog_index *map = cog_alloc_array(o->ctx, (size_t)o->nv + 1, sizeof *map, false, "mesh vertices", &st);
    cog_index *raw = map ? cog_alloc_array(o->ctx, (size_t)o->nv + 1, sizeof *raw, false, "mesh vertices", &st) : NULL;
    if (!raw) {
        free(map);
        free(cells);
        free(lab);
        return st;
    }
    for (cog_index v = 0; v < o->nv; v++)
        map[v] = COG_NONE;
    for (cog_index c = 0; c < o->nc; c++)
        if (!o->dead[c])
            for (int i = 0; i < 4; i++)
                map[o->cv[4 * (size_t)c + i]] = 0;
    cog_index nv = 0;
    for (cog_index v = 0; v < o->nv; v++) {
        if (map[v] == COG_NONE)
            continue;
        memmove(m->xyz + 3 * (size_t)nv, m->xyz + 3 * (size_t)v, 3 * sizeof *m->xyz);
        raw[nv] = v < o->nv0 ? v : COG_NONE;
        map[v] = nv++;
    }
    o->nv = nv;
    m->nvertex = nv;
    for (cog_index f = 0; f < 3 * m->nfacet; f++)
        m->facets[f] = map[m->facets[f]];
    free(m->vertex_raw);
    m->vertex_raw = raw;
    cog_index k = 0;
    for (cog_index c = 0; c < o->nc; c++) {
        if (o->dead[c])
            continue;
        for (int i = 0; i < 4; i++)
            cells[4 * (size_t)k + i] = map[o->cv[4 * (size_t)c + i]];
        lab[k++] = o->lab[c];
    }
    free(map);
    free(m->cells);
    free(m->cell_label);
    m->cells = cells;
    m->cell_label = lab;
    m->ncell = n;
    for (int32_t l = 0; l < m->nlabel; l++) {
        m->label_volume[l] = 0;
        m->label_cells[l] = 0;
    }
    for (cog_index c = 0; c < n; c++) {
        int32_t i = label_index(m, lab[c]);
        const cog_index *v = cells + 4 * (size_t)c;
        m->label_volume[i] += tet_volume(m->xyz + 3 * (size_t)v[0], m->xyz + 3 * (size_t)v[1],
                                         m->xyz + 3 * (size_t)v[2], m->xyz + 3 * (size_t)v[3]);
        m->label_cells[i]++;
    }
    return COG_OK;
}

cog_status cog_optimize3(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *opt, const cog_index *links,
                         cog_mesh *m)
{
    (void)opt;
    double t0 = now();
    cog_status st = COG_OK;
    opt3 o;
    memset(&o, 0, sizeof o);
    o.ctx = ctx;
    o.g = g;
    o.m = m;
    o.x = m->xyz;
    o.nv = m->nvertex;
    o.nv0 = m->nvertex;
    o.vcap = (size_t)m->nvertex;
    o.nc = m->ncell;
    o.cap = (size_t)m->ncell + (size_t)m->ncell / 8 + 16;
    o.cv = cog_alloc_array(ctx, 4 * o.cap, sizeof *o.cv, false, "optimiser cells", &st);
    o.cn = o.cv ? cog_alloc_array(ctx, 4 * o.cap, sizeof *o.cn, false, "optimiser cells", &st) : NULL;
    o.lab = o.cn ? cog_alloc_array(ctx, o.cap, sizeof *o.lab, false, "optimiser cells", &st) : NULL;
    o.dead = o.lab ? cog_alloc_array(ctx, o.cap, 1, true, "optimiser cells", &st) : NULL;
    o.freelist = o.dead ? cog_alloc_array(ctx, o.cap, sizeof *o.freelist, false, "optimiser cells", &st) : NULL;
    o.cq = o.freelist ? cog_alloc_array(ctx, o.cap, sizeof *o.cq, false, "optimiser cells", &st) : NULL;
    o.tried = o.cq ? cog_alloc_array(ctx, o.cap, sizeof *o.tried, false, "optimiser cells", &st) : NULL;
    o.itried = o.tried ? cog_alloc_array(ctx, o.cap, sizeof *o.itried, false, "optimiser cells", &st) : NULL;
    o.efail = o.itried ? cog_alloc_array(ctx, 6 * o.cap, 1, true, "optimiser cells", &st) : NULL;
    o.vmoved = o.efail ? cog_alloc_array(ctx, (size_t)o.nv, sizeof *o.vmoved, false, "optimiser vertices", &st) : NULL;
    o.drift = o.vmoved ? cog_alloc_array(ctx, (size_t)m->nlabel + 1, sizeof *o.drift, true, "optimiser labels", &st) : NULL;
    if (!o.drift)
        goto done;
    memcpy(o.cv, m->cells, 4 * (size_t)m->ncell * sizeof *o.cv);
    memcpy(o.lab, m->cell_label, (size_t)m->ncell * sizeof *o.lab);
    if ((st = classify_vertices(&o)) != COG_OK)
        goto done;
    if (links) {
        memcpy(o.cn, links, 4 * (size_t)m->ncell * sizeof *o.cn);
    } else {
        if ((st = build_stars(&o, NULL)) != COG_OK)
            goto done;
        build_links(&o);
    }
    for (cog_index c = 0; c < o.nc; c++) {
        o.cq[c] = cell_quality(&o, c);
        o.tried[c] = -1;
        o.itried[c] = -1;
    }
    for (cog_index v = 0; v < o.nv; v++)
        o.vmoved[v] = -1;
    angle_range(&o, &m->stats.min_angle_raw, &m->stats.max_angle_raw);
    for (int pass = 0; pass < PASSES; pass++) {
        int64_t nf = 0, ns = 0;
        o.pass = pass;
        int64_t nsf = 0;
        if ((st = surface_flip_pass(&o, &nsf)) != COG_OK || (st = flip_pass(&o, &nf)) != COG_OK)
            goto done;
        nf += nsf;
        if (pass >= COLLAPSE_FROM) {
            int64_t nc = 0;
            if ((st = collapse_pass(&o, &nc)) != COG_OK)
                goto done;
            nf += nc;
        }
        if (pass >= INSERT_FROM) {
            int64_t ni = 0;
            if ((st = insert_pass(&o, &ni)) != COG_OK)
                goto done;
            nf += ni;
        }
        if ((st = smooth_pass(&o, &ns)) != COG_OK)
            goto done;
        if (nf + ns == 0)
            break;
    }
    m->stats.flips = o.flips;
    m->stats.smoothed = o.smoothed;
    m->stats.slid = o.slid;
    m->stats.opt_inserted = o.inserted;
    m->stats.opt_collapsed = o.collapsed;
    m->stats.opt_hair = o.hair;
    m->nvertex = o.nv;
    m->stats.opt_left = count_bad(&o);
    st = write_back(&o);
done:
    free(o.cv);
    free(o.cn);
    free(o.lab);
    free(o.dead);
    free(o.cq);
    free(o.tried);
    free(o.itried);
    free(o.efail);
    free(o.vmoved);
    free(o.drift);
    free(o.freelist);
    free(o.vkind);
    free(o.vfix);
    free(o.vla);
    free(o.vlb);
    free(o.vlc);
    free(o.vf_off);
    free(o.vf);
    free(o.vs_off);
    free(o.vs);
    m->stats.seconds_optimize = now() - t0;
    return st;
}
