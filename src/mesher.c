/*
 * mesher.c: the pipeline of Schmelzer §7 from a geometry to a region-tagged
 * mesh: refinement (refine.c, §7.1), boundary shift (shift.c, §7.2), the
 * Delaunay mesh of the resulting points inserted in creation order with
 * their father nodes as walk starts (§7.3), the boundary correction (§7.4:
 * an edge between two unshifted nodes of different regions crosses a
 * boundary without a node on it, so its face intersection is inserted,
 * until none is left or the budget is spent), tagging of every simplex by
 * the region of its centroid, and extraction of the cells of the meshed
 * labels with their boundary facets and face ids; the quality report of
 * the result (mesh_quality.c) comes last.
 */
#include "conform_private.h"
#include "delaunay_private.h"
#include "mesh_quality_private.h"
#include "mesher_private.h"
#include "optimize_private.h"
#include "predicates_private.h"
#include "vec3_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

void cog_mesh_options_init(cog_mesh_options *o)
{
    memset(o, 0, sizeof *o);
    o->quality = 1;
    o->optimize = 1;
}

void cog_mesh_free(cog_mesh *m)
{
    if (!m)
        return;
    free(m->xyz);
    free(m->cells);
    free(m->cell_label);
    free(m->facets);
    free(m->facet_face);
    free(m->facet_labels);
    free(m->face_label);
    free(m->label_value);
    free(m->label_volume);
    free(m->label_cells);
    free(m->vertex_raw);
    free(m);
}

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The Delaunay triangulation of either dimension, seen as flat arrays. */
typedef struct dt_any {
    int dim, K;
    bool physical; /* points in physical coordinates, not lattice units */
    cog_dt2 *d2;
    cog_dt3 *d3;
} dt_any;

static cog_index dt_nslot(const dt_any *t)
{
    return t->dim == 3 ? t->d3->nslot : t->d2->nslot;
}

/* The K vertices and K neighbour links (K*cell + facet) of slot c. */
static inline const cog_index *cell_v(const dt_any *t, cog_index c)
{
    return t->dim == 3 ? cog_dt3_cell_vertices(t->d3, c) : cog_dt2_cell_vertices(t->d2, c);
}

static inline const cog_index *cell_n(const dt_any *t, cog_index c)
{
    return t->dim == 3 ? cog_dt3_cell_links(t->d3, c) : cog_dt2_cell_links(t->d2, c);
}

/* Live and finite: no free slot, no infinite vertex. */
static bool dt_finite(const dt_any *t, cog_index c)
{
    return t->dim == 3 ? cog_dt3_cell_finite(t->d3, c) : cog_dt2_cell_finite(t->d2, c);
}

/* Fixed-point resolution of boundary points in the Delaunay stage: 2^-24
 * units of its frame, far below the accuracy of any boundary position. */
#define FIX_BITS 24

static double physical_to_units(const cog_lattice *L, int d, double x)
{
    return (x - L->lo[d]) / L->frame[d];
}

/* Inserts nodes [first, t->nnode) of the octree: in a spatial order, or in
 * creation order walking from each node's father (a few boundary points
 * added to a triangulation are found faster from there). The lattice nodes
 * go in spatial order: on the octree point sets here that measured faster
 * than creation order with father hints (DESIGN: whichever is faster). */
static cog_status dt_insert_nodes(cog_context *ctx, dt_any *dt, cog_octree *t, cog_index first,
                                  bool use_hints)
{
    size_t n = (size_t)(t->nnode - first);
    if (n == 0)
        return COG_OK;
    const cog_index *hint = use_hints ? t->node_father + first : NULL;
    int D = dt->dim;
    cog_status st;
    double *p = cog_alloc_array(ctx, (size_t)D * n, sizeof *p, false, "Delaunay points", &st);
    if (!p)
        return st;
    /* In the lattice frame (units of L->frame): a similarity, so the same
     * triangulation, and the lattice points are exact integers (the far
     * faces of the box aside). */
    const cog_lattice *L = &t->lat;
    for (size_t i = 0; i < n; i++) {
        size_t v = first + i;
        double *x = t->node_xyz + 3 * v;
        for (int d = 0; d < D; d++) {
            double *q = p + D * i + d;
            /* From the position alone: points at one place get one
             * position in lattice units too. */
            double k = nearbyint(physical_to_units(L, d, x[d]));
            bool on_plane = k >= 0 && k * L->frame[d] < L->n[d] * L->unit[d] &&
                            x[d] == L->lo[d] + L->frame[d] * (int32_t)k;
            if (dt->physical) {
                *q = x[d];
            } else if (on_plane || x[d] == L->hi[d]) {
                /* A coordinate on a lattice plane (one a shift left alone,
                 * or that of a point found on an edge within the plane)
                 * keeps its lattice value: points of one plane stay
                 * exactly on it. */
                *q = on_plane ? k : physical_to_units(L, d, L->hi[d]);
            } else {
                /* Elsewhere the point moves to the nearest multiple of
                 * 2^-FIX_BITS units, in both frames: boundary points that
                 * coincide in exact arithmetic (symmetric lattice edges
                 * crossing one flat interface) but not in rounding then
                 * coincide exactly, so the kernel sees the degeneracy in
                 * either frame instead of a cell of rounding-size volume
                 * whose sign the two frames may disagree on. */
                double u = nearbyint(ldexp(physical_to_units(L, d, x[d]), FIX_BITS));
                *q = ldexp(u, -FIX_BITS);
                double xs = L->lo[d] + *q * L->frame[d];
                x[d] = xs < L->lo[d] ? L->lo[d] : xs > L->hi[d] ? L->hi[d] : xs;
            }
        }
    }
    st = D == 3 ? cog_dt3_insert(ctx, dt->d3, n, p, hint, NULL) : cog_dt2_insert(ctx, dt->d2, n, p, hint, NULL);
    free(p);
    return st;
}

/* Every finite cell positively oriented in physical coordinates too? In
 * lattice units the scaled coordinates of boundary points are rounded
 * anew; where points that are exactly coplanar in space (a flat interface
 * crossed by correction points) come out off the plane by a rounding, the
 * kernel builds a cell of rounding-size volume whose sign may differ in
 * physical coordinates. Checked exactly, cell by cell. */
static bool physically_oriented(const cog_octree *t, const dt_any *dt)
{
    cog_index nslot = dt_nslot(dt);
    for (cog_index c = 0; c < nslot; c++) {
        if (!dt_finite(dt, c))
            continue;
        const cog_index *v = cell_v(dt, c);
        const double *x[4] = {NULL, NULL, NULL, NULL};
        for (int i = 0; i < 4; i++)
            x[i] = t->node_xyz + 3 * (size_t)v[i < dt->K ? i : 0];
        int o;
        if (dt->dim == 3) {
            o = cog_orient3d(x[0], x[1], x[2], x[3]);
        } else {
            double q[3][2] = {{x[0][0], x[0][1]}, {x[1][0], x[1][1]}, {x[2][0], x[2][1]}};
            o = cog_orient2d(q[0], q[1], q[2]);
        }
        if (o <= 0)
            return false;
    }
    return true;
}

static cog_status dt_start(cog_context *ctx, dt_any *dt, size_t reserve)
{
    cog_dt3_destroy(dt->d3);
    cog_dt2_destroy(dt->d2);
    dt->d3 = NULL;
    dt->d2 = NULL;
    cog_status st;
    if (dt->dim == 3) {
        if ((st = cog_dt3_create(ctx, &dt->d3)) == COG_OK)
            st = cog_dt3_reserve(ctx, dt->d3, reserve);
    } else {
        if ((st = cog_dt2_create(ctx, &dt->d2)) == COG_OK)
            st = cog_dt2_reserve(ctx, dt->d2, reserve);
    }
    return st;
}

/* The geometry's resolution per axis, res[], which the lattice unit and
 * the choice among axes are taken from: the interface sizes the options
 * give before boundary_size (the voxel spacing), or 1/64 of the largest box
 * extent; with the isotropic switch the smallest of these in every axis.
 * Returns the smallest. */
double cog_mesh_resolution(const cog_geometry *g, const cog_mesh_options *o, double res[3])
{
    double ext = 0, r = INFINITY;
    for (int d = 0; d < g->dim; d++)
        ext = fmax(ext, g->hi[d] - g->lo[d]);
    bool any = false;
    for (int d = 0; d < g->dim; d++)
        any |= o->boundary_axis[d] > 0;
    for (int d = 0; d < 3; d++) {
        double a = any ? o->boundary_axis[d] : ext / 64;
        res[d] = a > 0 ? a : ext / 64;
        if (d < g->dim)
            r = fmin(r, res[d]);
    }
    if (o->isotropic)
        for (int d = 0; d < 3; d++)
            res[d] = r;
    return r;
}

/* Sizes of the lattice from the options. */
void cog_mesh_sizes(const cog_geometry *g, const cog_mesh_options *o, double hb[3], double *size)
{
    double ext = 0;
    for (int d = 0; d < g->dim; d++)
        ext = fmax(ext, g->hi[d] - g->lo[d]);
    bool any = false;
    for (int d = 0; d < g->dim; d++)
        any |= o->boundary_axis[d] > 0;
    double hmin = INFINITY, hmax = 0;
    for (int d = 0; d < 3; d++) {
        double a = any ? o->boundary_axis[d] : ext / 64;
        if (!(a > 0))
            a = ext / 64;
        hb[d] = fmax(o->boundary_size, a);
        if (d < g->dim) {
            hmin = fmin(hmin, hb[d]);
            hmax = fmax(hmax, hb[d]);
        }
    }
    if (o->isotropic)
        for (int d = 0; d < 3; d++)
            hb[d] = hmin;
    *size = o->size > 0 ? o->size : 8 * hmax;
}

/* ---- tagging and correction (§7.4) ------------------------------------------ */

static int32_t region_at(const cog_octree *t, const double x[3], cog_index near)
{
    cog_node n, h;
    cog_node_init(&n, x[0], x[1], x[2]);
    const double *y = t->node_xyz + 3 * (size_t)near;
    cog_node_init(&h, y[0], y[1], y[2]);
    h.hint = t->node_hint[near];
    h.region = t->node_region[near];
    return cog_geometry_region(t->geo, &n, &h);
}

static void centroid(const cog_octree *t, const cog_index *v, int K, double x[3])
{
    x[0] = x[1] = x[2] = 0;
    for (int i = 0; i < K; i++)
        for (int d = 0; d < 3; d++)
            x[d] += t->node_xyz[3 * (size_t)v[i] + d] / K;
}


/* The tag of finite cell c (§7.4): a cell with unshifted vertices lies on
 * their side of the boundary, so it takes their region; only a cell whose
 * vertices all lie on boundaries is tagged by a point inside it. Then a
 * facet between cells of different tags never has an unshifted vertex: the
 * interfaces of the mesh are made of boundary points only. (Unshifted
 * vertices of different regions in one cell are what the correction
 * removes; if any is left, the centroid decides.) */
static int32_t tag_cell(cog_octree *t, const dt_any *dt, cog_index c)
{
    int K = dt->K;
    const cog_index *v = cell_v(dt, c);
    int32_t r = 0;
    int state = 0; /* 0: no unshifted vertex, 1: one region, 2: conflict */
    for (int i = 0; i < K; i++) {
        if (t->node_flags[v[i]])
            continue;
        if (state == 0) {
            r = t->node_region[v[i]];
            state = 1;
        } else if (t->node_region[v[i]] != r) {
            state = 2;
        }
    }
    if (state == 1)
        return r;
    /* The circumcentre, a vertex of the Voronoi diagram, decides like
     * in a restricted Delaunay triangulation: the interface facets are
     * then those whose dual Voronoi edge crosses the boundary, which
     * keeps the interface a manifold where centroids would flip from
     * side to side along a curved boundary. Outside the box: the
     * centroid. */
    double x[3];
    centroid(t, v, K, x);
    {
        const double *p[4];
        for (int i = 0; i < K; i++)
            p[i] = t->node_xyz + 3 * (size_t)v[i];
        double cc[3];
        bool ok = cog_circumcentre(t->lat.dim, p, cc);
        for (int d = 0; d < t->lat.dim && ok; d++) {
            double lo = p[0][d], hi = p[0][d];
            for (int i = 1; i < K; i++) {
                lo = fmin(lo, p[i][d]);
                hi = fmax(hi, p[i][d]);
            }
            ok = cc[d] >= lo && cc[d] <= hi;
        }
        if (ok)
            memcpy(x, cc, sizeof x);
    }
    t->region_calls++;
    int32_t got = region_at(t, x, v[0]);
    /* The regions the vertices allow: a boundary point of a face lies
     * between its two regions, an unshifted node in its own. A cell
     * spanning a layer thinner than itself (all its vertices on the
     * layer's two faces) can have its circumcentre beyond the layer; the
     * only region all its vertices border is the layer's, and the centroid
     * or, failing that, that region is taken. */
    int32_t allow[2];
    int nallow = -1;
    for (int i = 0; i < K && nallow != 0; i++) {
        int32_t side[2] = {t->node_region[v[i]], t->node_beyond[v[i]]};
        int nside = t->node_flags[v[i]] ? 2 : 1;
        if (nside == 2 && side[1] == COG_NONE)
            continue;
        if (nallow < 0) {
            nallow = 0;
            for (int k = 0; k < nside; k++)
                allow[nallow++] = side[k];
            continue;
        }
        int keep = 0;
        for (int j = 0; j < nallow; j++)
            for (int k = 0; k < nside; k++)
                if (allow[j] == side[k]) {
                    allow[keep++] = allow[j];
                    break;
                }
        nallow = keep;
    }
    bool fits = nallow <= 0;
    for (int j = 0; j < nallow; j++)
        fits |= allow[j] == got;
    if (fits)
        return got;
    centroid(t, v, K, x);
    t->region_calls++;
    int32_t mid = region_at(t, x, v[0]);
    for (int j = 0; j < nallow; j++)
        if (allow[j] == mid)
            return mid;
    return nallow == 1 ? allow[0] : got;
}

static cog_status tag(cog_context *ctx, cog_octree *t, dt_any *dt, int32_t **lab, size_t *cap)
{
    cog_index nslot = dt_nslot(dt);
    cog_status st = cog_grow(ctx, (void **)lab, cap, (size_t)nslot, sizeof **lab, "cell labels");
    if (st != COG_OK)
        return st;
    for (cog_index c = 0; c < nslot; c++)
        (*lab)[c] = dt_finite(dt, c) ? tag_cell(t, dt, c) : 0;
    return COG_OK;
}

/* ---- pinched interfaces ------------------------------------------------------ */

/* Cells around the edge (a, b) of cell c in rotation order, into ring[];
 * returns their number, or -1 if the edge reaches the hull or the ring is
 * longer than max. */
static int edge_ring(const dt_any *dt, cog_index c, cog_index a, cog_index b, cog_index *ring, int max)
{
    int n = 0;
    cog_index x = c;
    /* s: the vertex of x whose opposite facet leads on. */
    cog_index s = COG_NONE;
    for (int i = 0; i < 4; i++) {
        cog_index v = cell_v(dt, c)[i];
        if (v != a && v != b) {
            s = v;
            break;
        }
    }
    do {
        if (n == max)
            return -1;
        ring[n++] = x;
        int is = -1;
        for (int i = 0; i < 4; i++)
            if (cell_v(dt, x)[i] == s)
                is = i;
        if (is < 0)
            return -1;
        cog_index nx = cell_n(dt, x)[is] / 4;
        if (!dt_finite(dt, nx))
            return -1;
        /* The next s: the vertex of nx on the facet shared with x that is
         * neither a nor b... that is, the vertex of x not in nx's facet: the
         * vertex of x other than a, b, s. */
        cog_index other = COG_NONE;
        for (int i = 0; i < 4; i++) {
            cog_index v = cell_v(dt, x)[i];
            if (v != a && v != b && v != s)
                other = v;
        }
        s = other;
        x = nx;
    } while (x != c);
    return n;
}

static bool all_on_boundary(const cog_octree *t, const cog_index *v, int K)
{
    for (int i = 0; i < K; i++)
        if (!t->node_flags[v[i]])
            return false;
    return true;
}

/* Interface facets, each once (from its lower-numbered cell): the cell and
 * the facet's three vertices. Both repairs below look only at the edges and
 * vertices these touch, and only at those that can be pinched at all. */
typedef struct iface_rec {
    uint64_t key;   /* what the records are sorted by */
    cog_index cell; /* a cell of the interface facet */
    cog_index p, q; /* vertex pinches: the facet's other two vertices */
} iface_rec;

static int cmp_iface_cell(const void *a, const void *b)
{
    const iface_rec *x = a, *y = b;
    if (x->cell != y->cell)
        return x->cell < y->cell ? -1 : 1;
    return x->key < y->key ? -1 : x->key > y->key;
}

/* Stable radix sort of the records by key, 11 bits a pass, as many passes
 * as the largest key needs (records come in cell order, and stay so within
 * a key). */
static bool sort_records(cog_context *ctx, iface_rec *r, size_t n)
{
    enum { BITS = 11, BUCKETS = 1 << BITS };
    uint64_t top = 0;
    for (size_t i = 0; i < n; i++)
        top |= r[i].key;
    cog_status st;
    iface_rec *tmp = cog_alloc_array(ctx, n, sizeof *tmp, false, "retagging", &st);
    if (!tmp)
        return false;
    iface_rec *src = r, *dst = tmp;
    for (int shift = 0; shift < 64 && (top >> shift) != 0; shift += BITS) {
        size_t count[BUCKETS + 1] = {0};
        for (size_t i = 0; i < n; i++)
            count[((src[i].key >> shift) & (BUCKETS - 1)) + 1]++;
        for (int b = 0; b < BUCKETS; b++)
            count[b + 1] += count[b];
        for (size_t i = 0; i < n; i++)
            dst[count[(src[i].key >> shift) & (BUCKETS - 1)]++] = src[i];
        iface_rec *x = src;
        src = dst;
        dst = x;
    }
    if (src != r)
        memcpy(r, src, n * sizeof *r);
    free(tmp);
    return true;
}

/* Records of the interface facets: per facet its three edges (edges) or its
 * three vertices with the opposite edge (vertices), sorted by key; NULL if
 * memory ran out (the repairs are then skipped). */
static iface_rec *interface_records(cog_context *ctx, const dt_any *dt, const int32_t *lab, bool vertices,
                                    size_t *count)
{
    cog_index nslot = dt_nslot(dt);
    size_t n = 0, cap = 0;
    iface_rec *r = NULL;
    /* Never NULL on success, even without an interface. */
    if (cog_grow(ctx, (void **)&r, &cap, 64, sizeof *r, "retagging") != COG_OK)
        return NULL;
    for (cog_index c = 0; c < nslot; c++) {
        if (!dt_finite(dt, c))
            continue;
        const cog_index *v = cell_v(dt, c);
        for (int j = 0; j < 4; j++) {
            cog_index nb = cell_n(dt, c)[j] / 4;
            if (nb < c || !dt_finite(dt, nb) || lab[nb] == lab[c])
                continue;
            if (n + 3 > cap && cog_grow(ctx, (void **)&r, &cap, n + 3, sizeof *r, "retagging") != COG_OK) {
                free(r);
                return NULL;
            }
            cog_index f[3];
            for (int i = 0, k = 0; i < 4; i++)
                if (i != j)
                    f[k++] = v[i];
            for (int e = 0; e < 3; e++) {
                cog_index a = f[e], b = f[(e + 1) % 3], o = f[(e + 2) % 3];
                iface_rec *x = r + n++;
                x->cell = c;
                if (vertices) {
                    x->key = (uint64_t)(uint32_t)o;
                    x->p = a;
                    x->q = b;
                } else {
                    x->key = a < b ? ((uint64_t)(uint32_t)a << 32) | (uint32_t)b
                                   : ((uint64_t)(uint32_t)b << 32) | (uint32_t)a;
                    x->p = x->q = COG_NONE;
                }
            }
        }
    }
    if (n > 1 && !sort_records(ctx, r, n)) {
        free(r);
        return NULL;
    }
    *count = n;
    return r;
}

/* Interfaces of the mesh must be 2-manifolds: around an edge, the cells of
 * one label form one fan. Cells of boundary points only (slivers along a
 * curved interface, tagged by their centroid) can split a fan; then the
 * shortest run of such cells between two runs of one label takes that
 * label. A split fan has at least four label changes around the edge, so
 * only edges on four or more interface facets are walked. Returns the
 * number of cells retagged. */
/* May cells[0..n) take label `to`? Not if that makes it touch, across a
 * facet, a label it never meets in the face table ft (NULL: any pair may
 * meet): a thin layer a pinch runs through (a skin between a body and the
 * background) would get a hole, a contact of two labels the image does not
 * have. */
static bool retag_keeps_pairs(const dt_any *dt, const int32_t *lab, const cog_index *cells, int n, int32_t to,
                              const cog_labelgrid *ft)
{
    if (!ft)
        return true;
    int K = dt->K;
    for (int i = 0; i < n; i++) {
        for (int j = 0; j < K; j++) {
            cog_index nb = cell_n(dt, cells[i])[j] / K;
            if (!dt_finite(dt, nb) || lab[nb] == to)
                continue;
            bool inside = false;
            for (int k = 0; k < n && !inside; k++)
                inside = cells[k] == nb;
            if (!inside && cog_labelgrid_face_id(ft, to, lab[nb]) == COG_NONE)
                return false;
        }
    }
    return true;
}

static int64_t repair_pinches(cog_context *ctx, const cog_octree *t, const dt_any *dt, int32_t *lab,
                              const cog_labelgrid *ft)
{
    enum { MAXRING = 256 };
    /* A retagged cell is not retagged again: two pinches sharing cells would
     * otherwise trade them back and forth. */
    cog_status st;
    uint8_t *frozen = cog_alloc_array(ctx, (size_t)dt_nslot(dt), 1, true, "retagging", &st);
    if (!frozen)
        return 0;
    int64_t changed = 0;
    cog_index ring[MAXRING];
    for (int pass = 0; pass < 4; pass++) {
        int64_t before = changed;
        size_t nrec = 0;
        iface_rec *rec = interface_records(ctx, dt, lab, false, &nrec);
        if (!rec)
            break;
        /* Candidate edges, in the order of their first cell. */
        size_t ncand = 0;
        for (size_t i = 0; i < nrec;) {
            size_t j = i + 1;
            while (j < nrec && rec[j].key == rec[i].key)
                j++;
            if (j - i >= 4)
                rec[ncand++] = rec[i];
            i = j;
        }
        qsort(rec, ncand, sizeof *rec, cmp_iface_cell);
        for (size_t k0 = 0; k0 < ncand; k0++) {
            cog_index a = (cog_index)(rec[k0].key >> 32), b = (cog_index)(uint32_t)rec[k0].key;
            int n = edge_ring(dt, rec[k0].cell, a, b, ring, MAXRING);
            if (n < 4)
                continue;
            /* Runs of equal labels, cyclically; start after a change. */
            int start = -1;
            for (int k = 0; k < n && start < 0; k++)
                if (lab[ring[k]] != lab[ring[(k + n - 1) % n]])
                    start = k;
            if (start < 0)
                continue;
            int32_t rl[MAXRING];
            int rs[MAXRING], rn[MAXRING], nr = 0;
            for (int k = 0; k < n; k++) {
                int idx = (start + k) % n;
                if (k == 0 || lab[ring[idx]] != rl[nr - 1]) {
                    rl[nr] = lab[ring[idx]];
                    rs[nr] = idx;
                    rn[nr] = 0;
                    nr++;
                }
                rn[nr - 1]++;
            }
            /* The shortest run of boundary-only cells flanked by one label
             * on both sides, if that label has two runs; failing that, the
             * shortest such run of any cells not yet retagged. */
            int best = -1;
            for (int strict = 1; strict >= 0 && best < 0; strict--) {
                for (int r = 0; r < nr; r++) {
                    int32_t left = rl[(r + nr - 1) % nr], right = rl[(r + 1) % nr];
                    if (nr < 4 || left != right)
                        continue;
                    bool eligible = true;
                    for (int k = 0; k < rn[r] && eligible; k++) {
                        cog_index x = ring[(rs[r] + k) % n];
                        eligible = !frozen[x] && (!strict || all_on_boundary(t, cell_v(dt, x), 4));
                    }
                    if (eligible && (best < 0 || rn[r] < rn[best]))
                        best = r;
                }
            }
            if (best < 0)
                continue;
            int32_t to = rl[(best + nr - 1) % nr];
            cog_index run[MAXRING];
            for (int k = 0; k < rn[best]; k++)
                run[k] = ring[(rs[best] + k) % n];
            if (!retag_keeps_pairs(dt, lab, run, rn[best], to, ft))
                continue;
            for (int k = 0; k < rn[best]; k++) {
                lab[ring[(rs[best] + k) % n]] = to;
                frozen[ring[(rs[best] + k) % n]] = 1;
            }
            changed += rn[best];
        }
        free(rec);
        if (changed == before)
            break;
    }
    free(frozen);
    return changed;
}

/* Could the star of vertex v, whose interface facets give the link edges
 * e[0..m) (pairs of vertices), hold a label in two groups? Its link is a
 * sphere cut by these edges; if they form one simple cycle (every link
 * vertex on two of them, one component), or none, each side is one label
 * and nothing is pinched. */
static bool star_may_pinch(const iface_rec *e, size_t m)
{
    enum { MAXLINK = 128 };
    if (m > MAXLINK / 2)
        return true;
    cog_index id[MAXLINK];
    int deg[MAXLINK], up[MAXLINK], nv = 0;
    for (size_t i = 0; i < m; i++) {
        int ends[2];
        for (int s = 0; s < 2; s++) {
            cog_index w = s ? e[i].q : e[i].p;
            int k = 0;
            while (k < nv && id[k] != w)
                k++;
            if (k == nv) {
                id[nv] = w;
                deg[nv] = 0;
                up[nv] = nv;
                nv++;
            }
            deg[k]++;
            ends[s] = k;
        }
        int x = ends[0], y = ends[1];
        while (up[x] != x)
            x = up[x];
        while (up[y] != y)
            y = up[y];
        up[x] = y;
    }
    int roots = 0;
    for (int k = 0; k < nv; k++) {
        if (deg[k] != 2)
            return true;
        roots += up[k] == k;
    }
    return roots > 1;
}

/* The same around a vertex: the cells of one label in its star must be one
 * face-connected group, else two cones of the label touch at the vertex.
 * The smallest group takes the label around it. Only vertices whose
 * interface facets do not form one simple cycle around them are looked at,
 * and the vertices of retagged cells again. */
static int64_t repair_vertex_pinches(cog_context *ctx, const cog_octree *t, const dt_any *dt, int32_t *lab,
                                     const cog_labelgrid *ft)
{
    enum { MAXSTAR = 512 };
    cog_index nslot = dt_nslot(dt);
    cog_status st;
    size_t nrec = 0;
    iface_rec *rec = interface_records(ctx, dt, lab, true, &nrec);
    /* Per vertex: 0 untouched, 1 queued, 2 done (once more allowed: 3). */
    uint8_t *state = rec ? cog_alloc_array(ctx, (size_t)t->nnode, 1, true, "retagging", &st) : NULL;
    /* Per slot: the vertex whose star it was last put in (+1), and its
     * place there; a cell of each queued vertex to start from. */
    cog_index *mark = state ? cog_alloc_array(ctx, (size_t)nslot, sizeof *mark, true, "retagging", &st) : NULL;
    int16_t *place = mark ? cog_alloc_array(ctx, (size_t)nslot, sizeof *place, false, "retagging", &st) : NULL;
    cog_index *queue_v = NULL, *queue_c = NULL;
    size_t nq = 0, qcap = 0, qcap2 = 0;
    int64_t changed = 0;
    if (!place)
        goto out;
    for (size_t i = 0; i < nrec;) {
        size_t j = i + 1;
        while (j < nrec && rec[j].key == rec[i].key)
            j++;
        if (star_may_pinch(rec + i, j - i)) {
            if (cog_grow(ctx, (void **)&queue_v, &qcap, nq + 1, sizeof *queue_v, "retagging") != COG_OK ||
                cog_grow(ctx, (void **)&queue_c, &qcap2, nq + 1, sizeof *queue_c, "retagging") != COG_OK)
                goto out;
            queue_v[nq] = (cog_index)rec[i].key;
            queue_c[nq++] = rec[i].cell;
            state[rec[i].key] = 1;
        }
        i = j;
    }
    cog_index star[MAXSTAR], group[MAXSTAR];
    int comp[MAXSTAR], queue[MAXSTAR], group_size[MAXSTAR];
    int32_t group_label[MAXSTAR];
    for (size_t qi = 0; qi < nq; qi++) {
        cog_index v = queue_v[qi], c = queue_c[qi];
        state[v] = state[v] == 1 ? 2 : 3;
        /* The star of v: cells through facets containing v. */
        int ns = 0;
        bool open = false;
        star[ns] = c;
        mark[c] = v + 1;
        place[c] = (int16_t)ns++;
        for (int h = 0; h < ns && !open; h++) {
            cog_index x = star[h];
            for (int j = 0; j < 4; j++) {
                if (cell_v(dt, x)[j] == v)
                    continue;
                cog_index nb = cell_n(dt, x)[j] / 4;
                if (!dt_finite(dt, nb) || ns == MAXSTAR) {
                    open = true;
                    break;
                }
                if (mark[nb] != v + 1) {
                    mark[nb] = v + 1;
                    place[nb] = (int16_t)ns;
                    star[ns++] = nb;
                }
            }
        }
        if (open)
            continue;
        /* Groups of equal labels within the star. */
        for (int k = 0; k < ns; k++)
            comp[k] = -1;
        int ngroup = 0;
        for (int k = 0; k < ns; k++) {
            if (comp[k] >= 0)
                continue;
            int qh = 0, qt = 0;
            queue[qt++] = k;
            comp[k] = ngroup;
            while (qh < qt) {
                cog_index x = star[queue[qh++]];
                for (int j = 0; j < 4; j++) {
                    if (cell_v(dt, x)[j] == v)
                        continue;
                    cog_index nb = cell_n(dt, x)[j] / 4;
                    int m = place[nb];
                    if (comp[m] < 0 && lab[nb] == lab[star[k]]) {
                        comp[m] = ngroup;
                        queue[qt++] = m;
                    }
                }
            }
            group_label[ngroup] = lab[star[k]];
            group_size[ngroup] = qt;
            ngroup++;
        }
        /* A label split into several groups: retag its smallest group. */
        int victim = -1;
        for (int gi = 0; gi < ngroup; gi++)
            for (int gj = 0; gj < ngroup; gj++)
                if (gi != gj && group_label[gi] == group_label[gj] &&
                    (victim < 0 || group_size[gi] < group_size[victim]))
                    victim = gi;
        if (victim < 0)
            continue;
        /* Its new label: that of the largest group next to it. */
        int32_t best = group_label[victim];
        int best_size = 0;
        for (int k = 0; k < ns; k++) {
            if (comp[k] != victim)
                continue;
            for (int j = 0; j < 4; j++) {
                if (cell_v(dt, star[k])[j] == v)
                    continue;
                int m = place[cell_n(dt, star[k])[j] / 4];
                int gsz = group_size[comp[m]];
                if (comp[m] != victim && gsz > best_size) {
                    best_size = gsz;
                    best = group_label[comp[m]];
                }
            }
        }
        int nv = 0;
        for (int k = 0; k < ns; k++)
            if (comp[k] == victim)
                group[nv++] = star[k];
        if (!retag_keeps_pairs(dt, lab, group, nv, best, ft))
            continue;
        for (int k = 0; k < ns; k++) {
            if (comp[k] != victim)
                continue;
            lab[star[k]] = best;
            changed++;
            /* The other vertices of a retagged cell are looked at (again). */
            for (int i = 0; i < 4; i++) {
                cog_index w = cell_v(dt, star[k])[i];
                if (w == v || state[w] == 1 || state[w] == 3)
                    continue;
                if (cog_grow(ctx, (void **)&queue_v, &qcap, nq + 1, sizeof *queue_v, "retagging") != COG_OK ||
                    cog_grow(ctx, (void **)&queue_c, &qcap2, nq + 1, sizeof *queue_c, "retagging") != COG_OK)
                    goto out;
                state[w] = state[w] == 0 ? 1 : 3;
                queue_v[nq] = w;
                queue_c[nq++] = star[k];
            }
        }
    }
out:
    free(rec);
    free(state);
    free(mark);
    free(place);
    free(queue_v);
    free(queue_c);
    return changed;
}

typedef struct fix_list {
    double *pts;
    cog_index *father;
    int32_t *sides;    /* [2n] the regions on either side of each point */
    size_t n, pcap, fcap, scap;
} fix_list;

/* The first boundary crossing from node a towards x, unless a vertex of the
 * cell v[K] is already there (within a hundredth of the shortest finest
 * cell edge: the boundary passes through that vertex). */
static cog_status add_fix(cog_context *ctx, cog_octree *t, fix_list *f, cog_index a, const double x[3],
                          int32_t xregion, const cog_index *v, int K)
{
    cog_node na, nb, ni;
    const double *xa = t->node_xyz + 3 * (size_t)a;
    cog_node_init(&na, xa[0], xa[1], xa[2]);
    na.region = t->node_region[a];
    na.hint = t->node_hint[a];
    cog_node_init(&nb, x[0], x[1], x[2]);
    nb.region = xregion;
    if (xregion < 0) {
        /* A boundary point: its region where it lies. */
        t->region_calls++;
        cog_geometry_region(t->geo, &nb, &na);
    }
    cog_node_init(&ni, 0, 0, 0);
    t->face_calls++;
    if (!cog_geometry_face(t->geo, &ni, &na, &nb))
        return COG_OK;
    const cog_node *on[2] = {&na, &nb};
    cog_keep_planes(on, 2, ni.x);
    double unit = t->lat.fine;
    double len2 = 1e-4 * unit * unit / 0.0025;
    for (int i = 0; i < K; i++) {
        const double *y = t->node_xyz + 3 * (size_t)v[i];
        double d2 = 0;
        for (int d = 0; d < 3; d++)
            d2 += (ni.x[d] - y[d]) * (ni.x[d] - y[d]);
        if (d2 < 0.0025 * len2)
            return COG_OK;
    }
    cog_status st;
    if ((st = cog_grow(ctx, (void **)&f->pts, &f->pcap, 3 * (f->n + 1), sizeof *f->pts, "correction")) != COG_OK ||
        (st = cog_grow(ctx, (void **)&f->father, &f->fcap, f->n + 1, sizeof *f->father, "correction")) != COG_OK ||
        (st = cog_grow(ctx, (void **)&f->sides, &f->scap, 2 * (f->n + 1), sizeof *f->sides, "correction")) != COG_OK)
        return st;
    memcpy(f->pts + 3 * f->n, ni.x, sizeof ni.x);
    f->sides[2 * f->n] = na.region;
    f->sides[2 * f->n + 1] = ni.region;
    f->father[f->n++] = a;
    return COG_OK;
}

/* Boundary correction: an edge between two unshifted nodes of different
 * regions crosses a boundary without a node on it; its crossing is inserted
 * (Delaunay insertion is incremental), until no such edge is left or the
 * budget is spent. */
/* One edge (a, b) of cell v[K] for the correction: a violation if it joins
 * unshifted nodes of different regions, or if it runs from an unshifted
 * node to a boundary point that did not come from that node's region and
 * crosses another boundary before it (a layer thinner than the cell between
 * them). Fixes go into f while the budget lasts; *violations counts. */
static cog_status correct_edge(cog_context *ctx, cog_octree *t, fix_list *f, cog_index a, cog_index b,
                               const cog_index *v, int K, int64_t budget, const cog_mesh_stats *ms,
                               int64_t *violations)
{
    bool sa = t->node_flags[a] != 0, sb = t->node_flags[b] != 0;
    if (!sa && !sb) {
        (*violations)++;
        if ((int64_t)f->n + ms->corrected < budget)
            return add_fix(ctx, t, f, a, t->node_xyz + 3 * (size_t)b, t->node_region[b], v, K);
        return COG_OK;
    }
    if ((int64_t)f->n + ms->corrected >= budget)
        return COG_OK;
    cog_index u = sa ? b : a, w = sa ? a : b;
    size_t before = f->n;
    cog_status st = add_fix(ctx, t, f, u, t->node_xyz + 3 * (size_t)w, -1, v, K);
    *violations += f->n > before;
    return st;
}

/* Needs the edge (a, b) a look at all? */
static bool edge_suspect(const cog_octree *t, cog_index a, cog_index b)
{
    bool sa = t->node_flags[a] != 0, sb = t->node_flags[b] != 0;
    if ((sa && sb) || t->node_region[a] == t->node_region[b])
        return false;
    /* A node shifted onto a face of the unshifted end's region needs no
     * check (inserted points are always checked). */
    cog_index s = sa ? a : b;
    return sa == sb || (t->node_flags[s] & COG_NODE_INSERTED) || t->node_beyond[s] != t->node_region[sa ? b : a];
}

static cog_index dt_vertex_cell(const dt_any *dt, cog_index v)
{
    return dt->dim == 3 ? dt->d3->vcell[v] : dt->d2->vcell[v];
}

/* Boundary correction: an edge between two unshifted nodes of different
 * regions crosses a boundary without a node on it; its crossing is inserted
 * (Delaunay insertion is incremental), until no such edge is left or the
 * budget is spent. The first round looks at every edge; an insertion makes
 * new edges only at the inserted point, so later rounds look at the stars
 * of the points inserted by the round before. */
static cog_status correct(cog_context *ctx, cog_octree *t, dt_any *dt, int64_t budget, cog_mesh_stats *ms)
{
    enum { MAXSTAR = 1024 };
    int K = dt->K;
    fix_list f = {0};
    cog_status st = COG_OK;
    cog_index *stamp = NULL, star[MAXSTAR];
    cog_index fresh = t->nnode, fresh_end = t->nnode;
    /* Points whose star had more than MAXSTAR cells: the edges of the
     * cells left out were not checked, and count as left. */
    int64_t cut = 0, left = 0;
    for (int round = 0; round < 32 && st == COG_OK; round++) {
        f.n = 0;
        int64_t violations = 0;
        if (round == 0) {
            cog_u64set seen = {0};
            cog_index nslot = dt_nslot(dt);
            for (cog_index c = 0; c < nslot && st == COG_OK; c++) {
                if (!dt_finite(dt, c))
                    continue;
                const cog_index *v = cell_v(dt, c);
                for (int i = 0; i < K && st == COG_OK; i++) {
                    for (int j = i + 1; j < K && st == COG_OK; j++) {
                        cog_index a = v[i] < v[j] ? v[i] : v[j], b = v[i] < v[j] ? v[j] : v[i];
                        if (!edge_suspect(t, a, b))
                            continue;
                        bool added;
                        st = cog_u64set_insert(ctx, &seen, ((uint64_t)(uint32_t)a << 32) | (uint32_t)b, &added);
                        if (st == COG_OK && added)
                            st = correct_edge(ctx, t, &f, a, b, v, K, budget, ms, &violations);
                    }
                }
            }
            cog_u64set_free(&seen);
        } else {
            for (cog_index p = fresh; p < fresh_end && st == COG_OK; p++) {
                cog_index c0 = dt_vertex_cell(dt, p);
                if (c0 == COG_NONE)
                    continue;
                /* The star of p, breadth first over facets through p. */
                int ns = 0;
                bool full = false;
                star[ns++] = c0;
                for (int h = 0; h < ns && st == COG_OK; h++) {
                    cog_index x = star[h];
                    const cog_index *v = cell_v(dt, x);
                    for (int j = 0; j < K; j++) {
                        if (v[j] == p)
                            continue;
                        cog_index nb = cell_n(dt, x)[j] / K;
                        if (dt_finite(dt, nb)) {
                            bool in = false;
                            for (int q = 0; q < ns && !in; q++)
                                in = star[q] == nb;
                            if (!in && ns < MAXSTAR)
                                star[ns++] = nb;
                            else if (!in)
                                full = true;
                        }
                    }
                    if (!dt_finite(dt, x))
                        continue;
                    for (int j = 0; j < K && st == COG_OK; j++) {
                        cog_index u = v[j];
                        if (u == p || stamp[u] == p + 1 || !edge_suspect(t, p, u))
                            continue;
                        stamp[u] = p + 1;
                        st = correct_edge(ctx, t, &f, u < p ? u : p, u < p ? p : u, v, K, budget, ms, &violations);
                    }
                }
                cut += full;
            }
        }
        if (st != COG_OK || violations == 0)
            break;
        /* With the budget spent, what this round found and could not fix
         * stays: later rounds look only at the stars of new points. */
        if ((int64_t)f.n + ms->corrected >= budget && violations > (int64_t)f.n)
            left += violations - (int64_t)f.n;
        if (f.n == 0)
            break;
        cog_index first = t->nnode;
        for (size_t i = 0; i < f.n && st == COG_OK; i++) {
            cog_index v;
            st = cog_octree_add_point(ctx, t, f.pts + 3 * i, f.father[i], &v);
            /* The region across the face it lies on, for the tagging. */
            if (st == COG_OK && t->node_region[v] == f.sides[2 * i])
                t->node_beyond[v] = f.sides[2 * i + 1];
            else if (st == COG_OK && t->node_region[v] == f.sides[2 * i + 1])
                t->node_beyond[v] = f.sides[2 * i];
        }
        if (st == COG_OK)
            st = dt_insert_nodes(ctx, dt, t, first, true);
        ms->corrected += (int64_t)f.n;
        fresh = first;
        fresh_end = t->nnode;
        free(stamp);
        stamp = st == COG_OK ? cog_alloc_array(ctx, (size_t)t->nnode, sizeof *stamp, true, "correction", &st) : NULL;
    }
    /* Of the last triangulation corrected (a redone one replaces it). */
    ms->correction_left = left + cut;
    free(stamp);
    free(f.pts);
    free(f.father);
    free(f.sides);
    return st;
}

/* ---- geometry of simplices ------------------------------------------------- */


static double simplex_measure(int dim, const double *const p[4])
{
    double u[3], v[3], w[3], n[3];
    cog_sub3(p[1], p[0], u);
    cog_sub3(p[2], p[0], v);
    if (dim == 2)
        return 0.5 * fabs(u[0] * v[1] - u[1] * v[0]);
    cog_sub3(p[3], p[0], w);
    cog_cross3(u, v, n);
    return fabs(cog_dot3(n, w)) / 6.0;
}

/* ---- tagging, extraction, quality ------------------------------------------ */

typedef struct extract_state {
    const cog_geometry *geo;
    cog_octree *t;
    dt_any *dt;
    int32_t *slot_label;        /* [nslot] */
    const cog_mesh_options *o;
    bool want_links;            /* 3D: give the cells' neighbour links */
    cog_index *links;           /* out: [4*ncell] the cell across the face opposite vertex j,
                                   or COG_NONE (caller frees) */
} extract_state;

static bool is_background(const cog_mesh_options *o, int32_t label)
{
    if (o->keep_background)
        return false;
    if (o->nbackground <= 0 || !o->background)
        return label == 0;
    for (int32_t i = 0; i < o->nbackground; i++)
        if (o->background[i] == label)
            return true;
    return false;
}

static uint64_t pair_key(int32_t a, int32_t b)
{
    return ((uint64_t)((uint32_t)a ^ 0x80000000u) << 32) | ((uint32_t)b ^ 0x80000000u);
}

static int cmp_i32(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

static cog_status extract(cog_context *ctx, extract_state *s, cog_mesh *m)
{
    cog_octree *t = s->t;
    dt_any *dt = s->dt;
    int K = dt->K, dim = dt->dim;
    cog_index nslot = dt_nslot(dt);
    const int32_t *lab = s->slot_label;
    cog_status st = COG_OK;
    cog_index *vmap = NULL, *cmap = NULL;
    cog_keymap faces = {0};

    vmap = cog_alloc_array(ctx, (size_t)t->nnode, sizeof *vmap, false, "vertex map", &st);
    cmap = vmap ? cog_alloc_array(ctx, (size_t)nslot, sizeof *cmap, false, "cell map", &st) : NULL;
    if (!cmap)
        goto fail;
    for (cog_index v = 0; v < t->nnode; v++)
        vmap[v] = COG_NONE;
    cog_index ncell = 0;
    for (cog_index c = 0; c < nslot; c++) {
        cmap[c] = COG_NONE;
        if (!dt_finite(dt, c) || is_background(s->o, lab[c]))
            continue;
        cmap[c] = ncell++;
        for (int i = 0; i < K; i++)
            vmap[cell_v(dt, c)[i]] = 0;
    }
    if (ncell == 0) {
        st = cog_fail(ctx, COG_ERR_ARG,
                      "mesher: expected cells of labels other than the background, found none "
                      "(everything is background; see --background and --keep-background)");
        goto fail;
    }
    cog_index nv = 0;
    for (cog_index v = 0; v < t->nnode; v++)
        if (vmap[v] == 0)
            vmap[v] = nv++;
    m->nvertex = nv;
    m->ncell = ncell;
    m->xyz = cog_alloc_array(ctx, 3 * (size_t)nv, sizeof *m->xyz, false, "mesh vertices", &st);
    m->cells = m->xyz ? cog_alloc_array(ctx, (size_t)K * ncell, sizeof *m->cells, false, "mesh cells", &st) : NULL;
    m->cell_label = m->cells ? cog_alloc_array(ctx, (size_t)ncell, sizeof *m->cell_label, false, "mesh cells", &st) : NULL;
    if (!m->cell_label)
        goto fail;
    for (cog_index v = 0; v < t->nnode; v++) {
        if (vmap[v] == COG_NONE)
            continue;
        memcpy(m->xyz + 3 * (size_t)vmap[v], t->node_xyz + 3 * (size_t)v, 3 * sizeof(double));
        if (dim == 2)
            m->xyz[3 * (size_t)vmap[v] + 2] = 0;
    }
    if (s->want_links && dim == 3) {
        s->links = cog_alloc_array(ctx, 4 * (size_t)ncell, sizeof *s->links, false, "mesh links", &st);
        if (!s->links)
            goto fail;
        for (cog_index c = 0; c < nslot; c++)
            if (cmap[c] != COG_NONE)
                for (int j = 0; j < 4; j++)
                    s->links[4 * (size_t)cmap[c] + j] = cmap[cell_n(dt, c)[j] / 4];
    }
    for (cog_index c = 0; c < nslot; c++) {
        if (cmap[c] == COG_NONE)
            continue;
        for (int i = 0; i < K; i++)
            m->cells[(size_t)K * cmap[c] + i] = vmap[cell_v(dt, c)[i]];
        m->cell_label[cmap[c]] = lab[c];
    }

    /* Face table: the grid's pairs first (their ids kept), then any other. */
    size_t fcap = 0;
    if (s->o->face_table) {
        const cog_labelgrid *ft = s->o->face_table;
        st = cog_grow(ctx, (void **)&m->face_label, &fcap, 2 * (size_t)ft->nface + 2, sizeof(int32_t), "face table");
        if (st != COG_OK)
            goto fail;
        for (int32_t f = 0; f < ft->nface; f++) {
            cog_index stored;
            m->face_label[2 * f] = ft->face_label[2 * f];
            m->face_label[2 * f + 1] = ft->face_label[2 * f + 1];
            if ((st = cog_keymap_put(ctx, &faces, pair_key(ft->face_label[2 * f], ft->face_label[2 * f + 1]), f,
                                     &stored)) != COG_OK)
                goto fail;
        }
        m->nface = ft->nface;
    }

    /* Boundary facets: between different labels and on the hull. */
    static const int f3[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
    static const int f2[3][2] = {{1, 2}, {2, 0}, {0, 1}};
    size_t cap_f = 0, cap_ff = 0, cap_fl = 0;
    cog_index nf = 0;
    for (cog_index c = 0; c < nslot; c++) {
        if (cmap[c] == COG_NONE)
            continue;
        for (int j = 0; j < K; j++) {
            cog_index link = cell_n(dt, c)[j], n = link / K;
            int32_t la = lab[c], lb;
            if (!dt_finite(dt, n)) {
                lb = COG_LABEL_OUTSIDE;
            } else {
                lb = lab[n];
                if (lb == la || (cmap[n] != COG_NONE && lb < la))
                    continue;
            }
            if ((st = cog_grow(ctx, (void **)&m->facets, &cap_f, (size_t)dim * (nf + 1), sizeof *m->facets, "facets")) != COG_OK ||
                (st = cog_grow(ctx, (void **)&m->facet_face, &cap_ff, (size_t)nf + 1, sizeof *m->facet_face, "facets")) != COG_OK ||
                (st = cog_grow(ctx, (void **)&m->facet_labels, &cap_fl, 2 * ((size_t)nf + 1), sizeof *m->facet_labels, "facets")) != COG_OK)
                goto fail;
            for (int i = 0; i < dim; i++)
                m->facets[(size_t)dim * nf + i] = vmap[cell_v(dt, c)[(dim == 3 ? f3[j][i] : f2[j][i])]];
            m->facet_labels[2 * (size_t)nf] = la;
            m->facet_labels[2 * (size_t)nf + 1] = lb;
            int32_t face = COG_NONE;
            if (lb != COG_LABEL_OUTSIDE) {
                int32_t a = la < lb ? la : lb, b = la < lb ? lb : la;
                cog_index id = cog_keymap_get(&faces, pair_key(a, b));
                if (id == COG_NONE) {
                    if ((st = cog_keymap_put(ctx, &faces, pair_key(a, b), m->nface, &id)) != COG_OK ||
                        (st = cog_grow(ctx, (void **)&m->face_label, &fcap, 2 * ((size_t)m->nface + 1), sizeof(int32_t),
                                       "face table")) != COG_OK)
                        goto fail;
                    m->face_label[2 * m->nface] = a;
                    m->face_label[2 * m->nface + 1] = b;
                    m->nface++;
                }
                face = id;
            }
            m->facet_face[nf] = face;
            nf++;
        }
    }
    m->nfacet = nf;
    if (!s->o->face_table && m->nface > 1) {
        /* Own table: renumber the pairs in sorted order, for determinism
         * that does not depend on the order facets were met. */
        int32_t nface = m->nface;
        int32_t *newid = cog_alloc_array(ctx, (size_t)nface, sizeof *newid, false, "face table", &st);
        if (!newid)
            goto fail;
        /* Sort pair keys with their old ids packed alongside. */
        uint64_t *order = cog_alloc_array(ctx, (size_t)nface, 2 * sizeof *order, false, "face table", &st);
        if (!order) {
            free(newid);
            goto fail;
        }
        for (int32_t f = 0; f < nface; f++) {
            order[2 * f] = pair_key(m->face_label[2 * f], m->face_label[2 * f + 1]);
            order[2 * f + 1] = (uint64_t)f;
        }
        for (int32_t i = 1; i < nface; i++) {
            uint64_t k0 = order[2 * i], k1 = order[2 * i + 1];
            int32_t j = i - 1;
            while (j >= 0 && order[2 * j] > k0) {
                order[2 * (j + 1)] = order[2 * j];
                order[2 * (j + 1) + 1] = order[2 * j + 1];
                j--;
            }
            order[2 * (j + 1)] = k0;
            order[2 * (j + 1) + 1] = k1;
        }
        for (int32_t f = 0; f < nface; f++) {
            newid[order[2 * f + 1]] = f;
            m->face_label[2 * f] = (int32_t)((uint32_t)(order[2 * f] >> 32) ^ 0x80000000u);
            m->face_label[2 * f + 1] = (int32_t)((uint32_t)order[2 * f] ^ 0x80000000u);
        }
        for (cog_index f = 0; f < nf; f++)
            if (m->facet_face[f] != COG_NONE)
                m->facet_face[f] = newid[m->facet_face[f]];
        free(order);
        free(newid);
    }

    /* Labels meshed, with volumes. */
    int32_t *vals = cog_alloc_array(ctx, (size_t)ncell, sizeof *vals, false, "labels", &st);
    if (!vals)
        goto fail;
    memcpy(vals, m->cell_label, (size_t)ncell * sizeof *vals);
    qsort(vals, (size_t)ncell, sizeof *vals, cmp_i32);
    int32_t nl = 0;
    for (cog_index i = 0; i < ncell; i++)
        if (i == 0 || vals[i] != vals[i - 1])
            vals[nl++] = vals[i];
    m->nlabel = nl;
    m->label_value = vals;
    m->label_volume = cog_alloc_array(ctx, (size_t)nl, sizeof *m->label_volume, true, "labels", &st);
    m->label_cells = m->label_volume ? cog_alloc_array(ctx, (size_t)nl, sizeof *m->label_cells, true, "labels", &st) : NULL;
    if (!m->label_cells)
        goto fail;
    for (cog_index c = 0; c < ncell; c++) {
        const double *p[4];
        for (int i = 0; i < K; i++)
            p[i] = m->xyz + 3 * (size_t)m->cells[(size_t)K * c + i];
        int32_t i = cog_sorted_find(vals, nl, m->cell_label[c]);
        m->label_volume[i] += simplex_measure(dim, p);
        m->label_cells[i]++;
    }
    for (cog_index f = 0; f < nf; f++) {
        if (m->facet_labels[2 * (size_t)f + 1] != COG_LABEL_OUTSIDE)
            continue;
        m->facet_face[f] = m->nface + cog_sorted_find(vals, nl, m->facet_labels[2 * (size_t)f]);
    }
fail:
    free(vmap);
    free(cmap);
    cog_keymap_free(&faces);
    return st;
}

static void stage(const cog_mesh_options *o, const char *name, double fraction)
{
    if (o->progress)
        o->progress(o->progress_user, name, fraction);
}

/* ---- boundary conforming (delaunay; conform.c) ------------------------------ */

typedef struct conform_user {
    cog_octree *t;
    dt_any *dt;
} conform_user;

static cog_status conform_insert(cog_context *ctx, void *user, cog_index first)
{
    conform_user *u = user;
    return dt_insert_nodes(ctx, u->dt, u->t, first, true);
}

static int32_t conform_tag(void *user, cog_index c)
{
    conform_user *u = user;
    return tag_cell(u->t, u->dt, c);
}

/* The finite-volume contract: the interface and hull facets made Gabriel
 * by conform.c, at most one point per node so far (and a thousand) added.
 * Its points go in like the correction's, in lattice units rounded to the
 * fixed-point grid in both frames; if the two frames then disagree on the
 * sign of a cell, everything is triangulated again in physical coordinates
 * and corrected, tagged and made conforming again. */
static cog_status conform_stage(cog_context *ctx, cog_octree *t, dt_any *dt, int32_t **labels, size_t *cap,
                                int64_t correction_budget, const cog_labelgrid *ft, cog_mesh_stats *ms)
{
    conform_user u = {t, dt};
    cog_conform_ops ops = {.user = &u, .insert = conform_insert, .tag = conform_tag};
    cog_conform_result r = {0};
    cog_status st = cog_conform(ctx, t, dt->d2, dt->d3, labels, cap, (int64_t)t->nnode + 1000, &ops, &r);
    if (st == COG_OK && !physically_oriented(t, dt)) {
        dt->physical = true;
        ms->physical_delaunay = 1;
        int64_t inserted = r.inserted;
        r = (cog_conform_result){0};
        if ((st = dt_start(ctx, dt, (size_t)t->nnode * 5 / 4)) != COG_OK ||
            (st = dt_insert_nodes(ctx, dt, t, 0, false)) != COG_OK ||
            (st = correct(ctx, t, dt, correction_budget, ms)) != COG_OK ||
            (st = tag(ctx, t, dt, labels, cap)) != COG_OK)
            return st;
        if (dt->dim == 3) {
            ms->retagged += repair_pinches(ctx, t, dt, *labels, ft);
            ms->retagged += repair_vertex_pinches(ctx, t, dt, *labels, ft);
        }
        st = cog_conform(ctx, t, dt->d2, dt->d3, labels, cap, (int64_t)t->nnode + 1000, &ops, &r);
        r.inserted += inserted;
        if (st == COG_OK && !physically_oriented(t, dt))
            st = cog_fail(ctx, COG_ERR_INTERNAL, "mesher: a cell of the physical triangulation is not positive");
    }
    ms->conform_inserted = r.inserted;
    ms->conform_left = r.left;
    return st;
}

cog_status cog_mesh_generate(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *opt,
                             cog_mesh **out)
{
    *out = NULL;
    cog_mesh_options defaults;
    if (!opt) {
        cog_mesh_options_init(&defaults);
        opt = &defaults;
    }
    if (!g || (g->dim != 2 && g->dim != 3))
        return cog_fail(ctx, COG_ERR_ARG, "mesher: expected a 2D or 3D geometry");
    /* Boundary conforming needs interface cells of the interface size:
     * with coarse ones it leaves encroached facets it cannot split away
     * (folded layers 56^3 at 0.5: 80 against 25) and pinches interfaces. */
    double distance = opt->distance > 0 ? opt->distance : 0;
    if (!isfinite(distance))
        return cog_fail(ctx, COG_ERR_ARG, "mesher: expected a finite approximation distance, found %g",
                        opt->distance);
    if (distance > 0 && opt->delaunay)
        return cog_fail(ctx, COG_ERR_ARG,
                        "mesher: expected no approximation distance with delaunay (boundary conforming needs "
                        "interfaces at the interface size), found %g",
                        distance);
    double t0 = now(), t1;
    cog_mesh_cost cost;
    cog_status st = cog_mesh_check_budget(ctx, g, opt, &cost);
    if (st != COG_OK)
        return st;
    cog_mesh *m = cog_alloc_array(ctx, 1, sizeof *m, true, "mesh", &st);
    if (!m)
        return st;
    m->stats.estimated_nodes = cost.nodes;
    m->stats.estimated_bytes = cost.bytes;
    m->dim = g->dim;
    cog_mesh_stats *ms = &m->stats;
    cog_octree t;
    extract_state es = {0};
    memset(&t, 0, sizeof t);
    dt_any dt = {.dim = g->dim, .K = g->dim + 1, .physical = opt->physical_delaunay != 0};
    int32_t *labels = NULL;
    cog_size_pyramid field;
    memset(&field, 0, sizeof field);

    double hb[3], size;
    cog_mesh_sizes(g, opt, hb, &size);
    /* The labels dropped from the output, whose deep insides may stay
     * coarse; only where the geometry can say which labels a box holds.
     * Not for --delaunay: coarse background nodes next to an interface
     * encroach on its facets (64^3 CT phantom: 55 facets left encroached
     * instead of 1, the conforming 3.5 times slower). */
    int32_t zero = 0;
    int32_t ndrop = opt->keep_background || opt->full_background || opt->delaunay ? 0
                  : opt->nbackground > 0 && opt->background ? opt->nbackground : 1;
    const int32_t *drop = opt->nbackground > 0 && opt->background ? opt->background : &zero;
    {
        int32_t probe = -1;
        double at[3] = {g->lo[0], g->lo[1], g->lo[2]};
        if (cog_geometry_labels_in_box(g, at, at, NULL, 0, &probe) != COG_OK)
            ndrop = 0;
    }
    cog_lattice lat;
    double res[3];
    cog_mesh_resolution(g, opt, res);
    if ((st = cog_lattice_init(ctx, &lat, g, hb, size, res)) != COG_OK)
        goto done;
    if ((st = cog_octree_init(ctx, &t, &lat, g)) != COG_OK)
        goto done;
    ms->distance = distance;
    if (opt->size_field && (st = cog_size_pyramid_build(ctx, &field, opt->size_field)) != COG_OK)
        goto done;
    cog_refine_params rp = {.size = size,
                            .size_field = opt->size_field ? &field : NULL,
                            .distance = distance,
                            .nlabel_size = opt->nlabel_size,
                            .label_size_label = opt->label_size_label,
                            .label_size = opt->label_size,
                            .max_aspect = opt->max_aspect > 0 ? opt->max_aspect
                                          : opt->optimize && !opt->delaunay && g->dim == 3 ? COG_OPTIMIZE_MAX_ASPECT
                                                                                           : 0,
                            .grading = opt->grading < 0 ? 0 : opt->grading > 8 ? 8 : opt->grading,
                            .isotropic = opt->isotropic,
                            .ndrop = ndrop,
                            .drop = drop,
                            .progress = opt->progress,
                            .progress_user = opt->progress_user};
    for (int d = 0; d < 3; d++)
        rp.guard_shrink[d] = 0.999 * opt->boundary_axis[d];
    stage(opt, "refine", 0);
    if ((st = cog_refine(ctx, &t, &rp)) != COG_OK)
        goto done;
    stage(opt, "refine", 1);
    cog_size_pyramid_free(&field);
    t1 = now();
    ms->seconds_refine = t1 - t0;
    ms->octree_cells = t.ncell;
    cog_index lattice_nodes = t.nnode;

    cog_shift_stats ss;
    stage(opt, "shift", 0);
    if ((st = cog_shift(ctx, &t, &ss)) != COG_OK)
        goto done;
    stage(opt, "shift", 1);
    ms->crossings = ss.crossings;
    ms->shifted = ss.shifted;
    ms->inserted = ss.inserted;
    ms->line_points = ss.line_points;
    ms->vertex_points = ss.vertex_points;
    ms->merged = ss.merged;
    ms->seconds_shift = now() - t1;
    t1 = now();
    /* The octree's cells and lattice map are done with: only its nodes go on. */
    cog_octree_drop_cells(&t);

    if ((st = dt_start(ctx, &dt, (size_t)t.nnode * 5 / 4)) != COG_OK)
        goto done;
    stage(opt, "delaunay", 0);
    if ((st = dt_insert_nodes(ctx, &dt, &t, 0, false)) != COG_OK)
        goto done;
    stage(opt, "delaunay", 1);
    ms->seconds_delaunay = now() - t1;
    t1 = now();

    int64_t budget = opt->correction_budget > 0 ? opt->correction_budget
                   : opt->correction_budget < 0 ? 0 : (int64_t)lattice_nodes + 1000;
    stage(opt, "correct", 0);
    if ((st = correct(ctx, &t, &dt, budget, ms)) != COG_OK)
        goto done;
    ms->physical_delaunay = dt.physical;
    if (!physically_oriented(&t, &dt)) {
        /* Rare: the triangulation again, in physical coordinates (slower:
         * no integer lattice), then the correction of what changed. */
        dt.physical = true;
        ms->physical_delaunay = 1;
        if ((st = dt_start(ctx, &dt, (size_t)t.nnode * 5 / 4)) != COG_OK ||
            (st = dt_insert_nodes(ctx, &dt, &t, 0, false)) != COG_OK ||
            (st = correct(ctx, &t, &dt, budget, ms)) != COG_OK)
            goto done;
        if (!physically_oriented(&t, &dt)) {
            st = cog_fail(ctx, COG_ERR_INTERNAL, "mesher: a cell of the physical triangulation is not positive");
            goto done;
        }
    }
    stage(opt, "correct", 1);
    ms->seconds_correct = now() - t1;
    t1 = now();
    size_t labels_cap = 0;
    stage(opt, "tag", 0);
    if ((st = tag(ctx, &t, &dt, &labels, &labels_cap)) != COG_OK)
        goto done;
    if (g->dim == 3)
        ms->retagged = repair_pinches(ctx, &t, &dt, labels, opt->face_table);
    if (g->dim == 3)
        ms->retagged += repair_vertex_pinches(ctx, &t, &dt, labels, opt->face_table);
    ms->seconds_tag = now() - t1;
    t1 = now();
    if (opt->delaunay) {
        stage(opt, "conform", 0);
        if ((st = conform_stage(ctx, &t, &dt, &labels, &labels_cap, budget, opt->face_table, ms)) != COG_OK)
            goto done;
        stage(opt, "conform", 1);
        ms->seconds_conform = now() - t1;
        t1 = now();
    }

    stage(opt, "tag", 1);
    es = (extract_state){.geo = g, .t = &t, .dt = &dt, .slot_label = labels, .o = opt,
                         .want_links = opt->optimize && !opt->delaunay};
    stage(opt, "extract", 0);
    if ((st = extract(ctx, &es, m)) != COG_OK)
        goto done;
    stage(opt, "extract", 1);
    ms->seconds_extract = now() - t1;
    ms->nodes = t.nnode;
    ms->region_calls = t.region_calls;
    ms->face_calls = t.face_calls;
    /* Only the mesh goes on: the triangulation, the octree's nodes and the
     * slot labels are released before the optimiser's arrays exist, so
     * that the peak holds one copy of the cells. */
    free(labels);
    labels = NULL;
    cog_octree_free(&t);
    cog_dt3_destroy(dt.d3);
    cog_dt2_destroy(dt.d2);
    dt.d3 = NULL;
    dt.d2 = NULL;
    if (opt->optimize && !opt->delaunay) {
        /* The finite-element contract: the mesh is worked on as a mesh, the
         * Delaunay structure is done with. */
        st = g->dim == 3 ? cog_optimize3(ctx, g, opt, es.links, m) : cog_optimize2(ctx, g, opt, m);
        if (st != COG_OK)
            goto done;
    }
    t1 = now();
    if (opt->quality) {
        stage(opt, "quality", 0);
        if ((st = cog_mesh_quality_report(ctx, g, m)) != COG_OK)
            goto done;
        stage(opt, "quality", 1);
    }
    ms->seconds_quality = now() - t1;
    ms->seconds_total = now() - t0;
    if (ms->correction_left > 0)
        st = cog_fail(ctx, COG_PARTIAL,
                      "mesher: the correction left %lld boundary crossings without a node (its budget ran out, "
                      "or a point had more cells around it than the correction checks)",
                      (long long)ms->correction_left);
    else if (ms->conform_left > 0)
        st = cog_fail(ctx, COG_PARTIAL,
                      "mesher: boundary conforming stopped with %lld interface or box facets whose diametral "
                      "sphere holds a vertex",
                      (long long)ms->conform_left);
done:
    cog_size_pyramid_free(&field);
    free(labels);
    free(es.links);
    cog_octree_free(&t);
    cog_dt3_destroy(dt.d3);
    cog_dt2_destroy(dt.d2);
    if (st != COG_OK && st != COG_PARTIAL) {
        cog_mesh_free(m);
        return st;
    }
    *out = m;
    return st;
}
