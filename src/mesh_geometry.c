/*
 * mesh_geometry.c: a tetrahedral (2D: triangle) mesh with a label per cell
 * as a cogeometry (Schmelzer, "Grid generation and geometry description
 * with COG" §2.6: the grid of the previous time step is a geometry
 * description of its own), so that a mesh can be remeshed and data carried
 * from it onto the new one.
 *
 * region: the label of the closed cell that holds x, found through a
 * uniform grid of bins over the mesh's box (each bin lists the cells and
 * interface facets whose bounding boxes meet it); containment is decided
 * with the exact orientation predicates. A point on a facet, edge or vertex
 * shared by several cells takes the smallest label among them, so the
 * answer is deterministic and independent of any hint. Outside every cell
 * the region is the `outside` label.
 *
 * face: the interface facets (between cells of different labels, and the
 * outer boundary facets where the label differs from `outside`) that the
 * segment meets, found through the bins and intersected exactly (the
 * orientation signs decide whether the closed facet meets the closed
 * segment; only the crossing's coordinates are rounded). The crossings are
 * visited in order along the segment and the region just beyond each is
 * asked of region at the middle of the gap to the next one, so a segment
 * through an edge or a vertex, or one that only grazes an interface, gives
 * the same answer as point location (§3.6). line, vertex and test are the
 * defaults built on these two calls (§3.4, §3.5).
 *
 * labels_in_box: the region at the box's centre and both sides of every
 * interface facet whose bounding box meets the box: a region present in a
 * box that holds two is left through one of its own facets inside the box.
 */
#include "geometry_private.h"
#include "predicates_private.h"

#include <stdlib.h>
#include <string.h>

typedef struct mesh_geom {
    int32_t dim, nv;            /* nv: vertices per cell (dim + 1) */
    cog_index npoint, ncell;
    double *xyz;                /* [3*npoint] */
    cog_index *cells;           /* [nv*ncell], positively oriented */
    int32_t *creg;              /* [ncell] region index of each cell */
    int32_t nregion;
    int32_t *region_value;      /* [nregion] ascending: the labels and outside */
    int32_t outside_index;
    cog_index nfacet;           /* interface facets */
    cog_index *facets;          /* [dim*nfacet] */
    int32_t *fside;             /* [2*nfacet] region indices of the two sides */
    double *fbox;               /* [6*nfacet] bounding boxes of the facets: lo, hi */
    double *cbox;               /* [6*ncell] bounding boxes of the cells */
    /* Bins. */
    int32_t n[3];
    double lo[3], hi[3], inv[3];
    int64_t *cell_start;        /* [nbin+1] */
    cog_index *cell_item;
    int64_t *facet_start;       /* [nbin+1] */
    cog_index *facet_item;
    cog_mesh_geometry_info info;
    double *label_volume;       /* [info.nlabel] */
    int64_t *label_cells;
    int32_t *label_value;
    cog_geometry *self;
} mesh_geom;

/* ---- bins ---------------------------------------------------------------- */

static int32_t bin_coord(const mesh_geom *m, int d, double x)
{
    double u = (x - m->lo[d]) * m->inv[d];
    if (!(u > 0))
        return 0;
    if (u >= m->n[d])
        return m->n[d] - 1;
    return (int32_t)u;
}

static int64_t bin_index(const mesh_geom *m, int32_t i, int32_t j, int32_t k)
{
    return (int64_t)i + (int64_t)m->n[0] * ((int64_t)j + (int64_t)m->n[1] * k);
}

/* The bins [b0, b1] (per axis) that the box [lo, hi] meets. */
static void bin_range(const mesh_geom *m, const double lo[3], const double hi[3], int32_t b0[3], int32_t b1[3])
{
    for (int d = 0; d < 3; d++) {
        b0[d] = bin_coord(m, d, lo[d]);
        b1[d] = bin_coord(m, d, hi[d]);
    }
}

static void simplex_box(const mesh_geom *m, const cog_index *v, int nv, double lo[3], double hi[3])
{
    for (int d = 0; d < 3; d++) {
        lo[d] = hi[d] = m->xyz[3 * (size_t)v[0] + d];
        for (int k = 1; k < nv; k++) {
            double x = m->xyz[3 * (size_t)v[k] + d];
            lo[d] = x < lo[d] ? x : lo[d];
            hi[d] = x > hi[d] ? x : hi[d];
        }
    }
}

/* CSR lists of the n simplices of nv vertices in v[] over the bins their
 * boxes meet (two passes: count, fill). */
static cog_status bin_fill(cog_context *ctx, mesh_geom *m, const cog_index *v, int nv, cog_index n,
                           int64_t **start_out, cog_index **item_out)
{
    cog_status st;
    int64_t nbin = (int64_t)m->n[0] * m->n[1] * m->n[2];
    int64_t *start = cog_alloc_array(ctx, (size_t)nbin + 1, sizeof *start, true, "mesh geometry bins", &st);
    if (!start)
        return st;
    for (int pass = 0; pass < 2; pass++) {
        for (cog_index s = 0; s < n; s++) {
            double lo[3], hi[3];
            int32_t b0[3], b1[3];
            simplex_box(m, v + (size_t)nv * s, nv, lo, hi);
            bin_range(m, lo, hi, b0, b1);
            for (int32_t k = b0[2]; k <= b1[2]; k++)
                for (int32_t j = b0[1]; j <= b1[1]; j++)
                    for (int32_t i = b0[0]; i <= b1[0]; i++) {
                        int64_t b = bin_index(m, i, j, k);
                        if (pass == 0)
                            start[b + 1]++;
                        else
                            (*item_out)[start[b]++] = s;
                    }
        }
        if (pass == 0) {
            for (int64_t b = 0; b < nbin; b++)
                start[b + 1] += start[b];
            *item_out = cog_alloc_array(ctx, (size_t)start[nbin] + 1, sizeof **item_out, false,
                                        "mesh geometry bins", &st);
            if (!*item_out) {
                free(start);
                return st;
            }
        }
    }
    /* The fill pass advanced every start to its successor's. */
    for (int64_t b = nbin; b > 0; b--)
        start[b] = start[b - 1];
    start[0] = 0;
    *start_out = start;
    return COG_OK;
}

/* ---- point location -------------------------------------------------------- */

/* 1: x in the open cell, 0: on its boundary, -1: outside. */
static int cell_contains(const mesh_geom *m, cog_index c, const double x[3])
{
    const double *b = m->cbox + 6 * (size_t)c;
    for (int d = 0; d < m->dim; d++)
        if (x[d] < b[d] || x[d] > b[3 + d])
            return -1;
    const cog_index *v = m->cells + (size_t)m->nv * c;
    const double *p[4];
    for (int k = 0; k < m->nv; k++)
        p[k] = m->xyz + 3 * (size_t)v[k];
    int zero = 0;
    for (int k = 0; k < m->nv; k++) {
        const double *q[4] = {p[0], p[1], p[2], p[3]};
        q[k] = x;
        int s = m->dim == 3 ? cog_orient3d_inline(q[0], q[1], q[2], q[3]) : cog_orient2d_inline(q[0], q[1], q[2]);
        if (s < 0)
            return -1;
        zero |= s == 0;
    }
    return zero ? 0 : 1;
}

static bool in_box(const mesh_geom *m, const double x[3])
{
    for (int d = 0; d < m->dim; d++)
        if (!(x[d] >= m->lo[d] && x[d] <= m->hi[d]))
            return false;
    return true;
}

/* The cell that holds x under the tie rule (smallest label, then smallest
 * index), or COG_NONE; hint is tried first. */
static cog_index locate(const mesh_geom *m, const double x[3], int64_t hint)
{
    if (hint >= 0 && hint < m->ncell && cell_contains(m, (cog_index)hint, x) > 0)
        return (cog_index)hint;
    if (!in_box(m, x))
        return COG_NONE;
    int64_t b = bin_index(m, bin_coord(m, 0, x[0]), bin_coord(m, 1, x[1]), bin_coord(m, 2, x[2]));
    cog_index best = COG_NONE;
    for (int64_t it = m->cell_start[b]; it < m->cell_start[b + 1]; it++) {
        cog_index c = m->cell_item[it];
        int in = cell_contains(m, c, x);
        if (in > 0)
            return c;
        if (in == 0 && (best == COG_NONE || m->creg[c] < m->creg[best] ||
                        (m->creg[c] == m->creg[best] && c < best)))
            best = c;
    }
    return best;
}

static int32_t region_of(const mesh_geom *m, const double x[3], int64_t hint, int64_t *cell)
{
    cog_index c = locate(m, x, hint);
    *cell = c;
    return m->region_value[c == COG_NONE ? m->outside_index : m->creg[c]];
}

static int32_t mesh_region(void *user, cog_node *nnew, const cog_node *nold)
{
    const mesh_geom *m = user;
    int64_t hint = nold ? nold->hint : nnew->hint, cell;
    nnew->region = region_of(m, nnew->x, hint, &cell);
    nnew->hint = cell;
    return nnew->region;
}

/* ---- face: segment against interface facets -------------------------------- */

typedef struct crossing {
    double t;
    cog_index facet;
} crossing;

static int crossing_cmp(const void *a, const void *b)
{
    const crossing *p = a, *q = b;
    if (p->t != q->t)
        return p->t < q->t ? -1 : 1;
    return p->facet < q->facet ? -1 : p->facet > q->facet;
}

static double det3(const double *a, const double *b, const double *c, const double *d)
{
    double b0 = b[0] - a[0], b1 = b[1] - a[1], b2 = b[2] - a[2];
    double c0 = c[0] - a[0], c1 = c[1] - a[1], c2 = c[2] - a[2];
    double d0 = d[0] - a[0], d1 = d[1] - a[1], d2 = d[2] - a[2];
    return b0 * (c1 * d2 - c2 * d1) - b1 * (c0 * d2 - c2 * d0) + b2 * (c0 * d1 - c1 * d0);
}

static double det2(const double *a, const double *b, const double *c)
{
    return (b[0] - a[0]) * (c[1] - a[1]) - (b[1] - a[1]) * (c[0] - a[0]);
}

/* Whether the closed facet f meets the closed segment pq (not lying in its
 * plane, 2D: line); *t the parameter of the crossing. */
static bool segment_meets(const mesh_geom *m, cog_index f, const double *p, const double *q, double *t)
{
    const cog_index *v = m->facets + (size_t)m->dim * f;
    const double *a = m->xyz + 3 * (size_t)v[0], *b = m->xyz + 3 * (size_t)v[1];
    int sp, sq;
    if (m->dim == 3) {
        const double *c = m->xyz + 3 * (size_t)v[2];
        sp = cog_orient3d_inline(a, b, c, p);
        sq = cog_orient3d_inline(a, b, c, q);
        if (sp == sq)
            return false; /* one side, or both in the plane */
        int s1 = cog_orient3d_inline(p, q, a, b), s2 = cog_orient3d_inline(p, q, b, c),
            s3 = cog_orient3d_inline(p, q, c, a);
        if (!((s1 >= 0 && s2 >= 0 && s3 >= 0) || (s1 <= 0 && s2 <= 0 && s3 <= 0)))
            return false;
        if (sp == 0)
            *t = 0;
        else if (sq == 0)
            *t = 1;
        else {
            double dp = det3(a, b, c, p), dq = det3(a, b, c, q);
            *t = dp / (dp - dq);
        }
    } else {
        sp = cog_orient2d(a, b, p);
        sq = cog_orient2d(a, b, q);
        if (sp == sq)
            return false;
        int sa = cog_orient2d(p, q, a), sb = cog_orient2d(p, q, b);
        if (sa * sb > 0)
            return false;
        if (sp == 0)
            *t = 0;
        else if (sq == 0)
            *t = 1;
        else {
            double dp = det2(a, b, p), dq = det2(a, b, q);
            *t = dp / (dp - dq);
        }
    }
    if (!(*t >= 0))
        *t = 0;
    if (!(*t <= 1))
        *t = 1;
    return true;
}

static bool boxes_meet(const double alo[3], const double ahi[3], const double blo[3], const double bhi[3], int dim)
{
    for (int d = 0; d < dim; d++)
        if (ahi[d] < blo[d] || bhi[d] < alo[d])
            return false;
    return true;
}

static void set_hit(const mesh_geom *m, cog_node *nint, const double x[3], int32_t r0, int32_t r, int64_t cell)
{
    double *vs = nint->value;
    int32_t nv = nint->nvalue;
    cog_node_init(nint, x[0], x[1], m->dim == 2 ? 0.0 : x[2]);
    nint->value = vs;
    nint->nvalue = nv;
    nint->region = r;
    nint->hint = cell;
    nint->face = cog_default_face_id(r0, r);
}

/* Crossings of interface facets with pq, sorted along it; *n their number.
 * Returns local[nlocal] while they fit, else a malloc'ed array; NULL with
 * *nomem set when memory runs out. */
static crossing *segment_crossings(const mesh_geom *m, const double *p, const double *q, crossing *local,
                                   size_t nlocal, size_t *n, bool *nomem)
{
    *n = 0;
    *nomem = false;
    double lo[3], hi[3];
    for (int d = 0; d < 3; d++) {
        lo[d] = p[d] < q[d] ? p[d] : q[d];
        hi[d] = p[d] < q[d] ? q[d] : p[d];
    }
    if (!boxes_meet(lo, hi, m->lo, m->hi, m->dim))
        return NULL;
    int32_t b0[3], b1[3];
    bin_range(m, lo, hi, b0, b1);
    crossing *list = local;
    size_t cap = nlocal;
    for (int32_t k = b0[2]; k <= b1[2]; k++)
        for (int32_t j = b0[1]; j <= b1[1]; j++)
            for (int32_t i = b0[0]; i <= b1[0]; i++) {
                int64_t b = bin_index(m, i, j, k);
                for (int64_t it = m->facet_start[b]; it < m->facet_start[b + 1]; it++) {
                    cog_index f = m->facet_item[it];
                    const double *flo = m->fbox + 6 * (size_t)f, *fhi = flo + 3;
                    double t;
                    if (!boxes_meet(lo, hi, flo, fhi, m->dim))
                        continue;
                    /* A facet in several bins is taken in the first of them the segment meets. */
                    int32_t c0[3], c1[3];
                    bin_range(m, flo, fhi, c0, c1);
                    if ((c0[0] > b0[0] ? c0[0] : b0[0]) != i || (c0[1] > b0[1] ? c0[1] : b0[1]) != j ||
                        (c0[2] > b0[2] ? c0[2] : b0[2]) != k)
                        continue;
                    if (!segment_meets(m, f, p, q, &t))
                        continue;
                    if (*n == cap) {
                        size_t nc = 2 * cap;
                        crossing *g = list == local ? malloc(nc * sizeof *g) : realloc(list, nc * sizeof *g);
                        if (g && list == local)
                            memcpy(g, local, cap * sizeof *g);
                        if (!g) {
                            if (list != local)
                                free(list);
                            *n = 0;
                            *nomem = true;
                            return NULL;
                        }
                        list = g;
                        cap = nc;
                    }
                    list[(*n)++] = (crossing){t, f};
                }
            }
    if (*n > 1)
        qsort(list, *n, sizeof *list, crossing_cmp);
    return list;
}

static int mesh_face(void *user, cog_node *nint, const cog_node *n1, const cog_node *n2)
{
    const mesh_geom *m = user;
    const double *p = n1->x, *q = n2->x;
    int64_t cell;
    int32_t r0 = region_of(m, p, n1->hint, &cell);
    size_t n;
    bool nomem;
    crossing local[32];
    crossing *list = segment_crossings(m, p, q, local, sizeof local / sizeof local[0], &n, &nomem);
    if (nomem)
        return cog_default_face(m->self, nint, n1, n2);
    /* Crossings closer than this (in the parameter) are one point: facets
     * around an edge or a vertex the segment passes through. */
    const double merge = 1e-12;
    int hit = 0;
    for (size_t k = 0; k < n && !hit;) {
        size_t e = k + 1;
        while (e < n && list[e].t - list[k].t <= merge)
            e++;
        double tk = list[k].t, tn = e < n ? list[e].t : 1.0, x[3];
        int32_t r;
        int64_t c;
        if (tk >= 1.0) {
            r = region_of(m, q, n2->hint, &c);
        } else {
            cog_lerp3(p, q, 0.5 * (tk + tn), x);
            r = region_of(m, x, -1, &c);
        }
        if (r != r0) {
            cog_lerp3(p, q, tk, x);
            if (tk <= 0)
                memcpy(x, p, sizeof x);
            else if (tk >= 1)
                memcpy(x, q, sizeof x);
            set_hit(m, nint, x, r0, r, c);
            hit = 1;
        }
        k = e;
    }
    if (list != local)
        free(list);
    if (hit)
        return 1;
    /* §3.6: different regions at the ends always give a crossing. The
     * exact tests leave none out; this guards against a facet that lies in
     * the segment's line (2D) or plane, which is not counted. */
    int32_t r2 = region_of(m, q, n2->hint, &cell);
    if (r2 != r0)
        return cog_default_face(m->self, nint, n1, n2);
    return 0;
}

/* ---- labels in a box ------------------------------------------------------- */

static cog_status mesh_labels(void *user, const double lo[3], const double hi[3], int32_t *out, int32_t max,
                              int32_t *count)
{
    const mesh_geom *m = user;
    uint8_t small[256];
    uint8_t *mark = m->nregion <= 256 ? small : calloc((size_t)m->nregion, 1);
    if (!mark) {
        *count = -1;
        return COG_ERR_NOMEM;
    }
    memset(mark, 0, (size_t)m->nregion < sizeof small ? (size_t)m->nregion : sizeof small);
    double c[3];
    for (int d = 0; d < 3; d++)
        c[d] = 0.5 * (lo[d] + hi[d]);
    if (m->dim == 2)
        c[2] = 0;
    cog_index cell = locate(m, c, -1);
    int32_t seen = 1;
    mark[cell == COG_NONE ? m->outside_index : m->creg[cell]] = 1;
    if (boxes_meet(lo, hi, m->lo, m->hi, m->dim)) {
        int32_t b0[3], b1[3];
        bin_range(m, lo, hi, b0, b1);
        for (int32_t k = b0[2]; k <= b1[2] && seen < m->nregion; k++)
            for (int32_t j = b0[1]; j <= b1[1] && seen < m->nregion; j++)
                for (int32_t i = b0[0]; i <= b1[0] && seen < m->nregion; i++) {
                    int64_t b = bin_index(m, i, j, k);
                    for (int64_t it = m->facet_start[b]; it < m->facet_start[b + 1]; it++) {
                        cog_index f = m->facet_item[it];
                        const int32_t *s = m->fside + 2 * (size_t)f;
                        if (mark[s[0]] && mark[s[1]])
                            continue;
                        const double *flo = m->fbox + 6 * (size_t)f, *fhi = flo + 3;
                        if (!boxes_meet(lo, hi, flo, fhi, m->dim))
                            continue;
                        for (int e = 0; e < 2; e++)
                            if (!mark[s[e]]) {
                                mark[s[e]] = 1;
                                seen++;
                            }
                    }
                }
    }
    int32_t w = 0;
    for (int32_t r = 0; r < m->nregion; r++)
        if (mark[r]) {
            if (w < max)
                out[w] = m->region_value[r];
            w++;
        }
    *count = w;
    if (mark != small)
        free(mark);
    return COG_OK;
}

/* ---- construction ---------------------------------------------------------- */

static void mesh_free(void *user)
{
    mesh_geom *m = user;
    if (!m)
        return;
    free(m->xyz);
    free(m->cells);
    free(m->creg);
    free(m->region_value);
    free(m->facets);
    free(m->fside);
    free(m->fbox);
    free(m->cbox);
    free(m->cell_start);
    free(m->cell_item);
    free(m->facet_start);
    free(m->facet_item);
    free(m->label_volume);
    free(m->label_cells);
    free(m->label_value);
    free(m);
}

/* A facet of a cell, its vertices sorted, for matching neighbours. */
typedef struct side_rec {
    cog_index v[3];
    cog_index cell;
} side_rec;

static int side_cmp(const void *a, const void *b)
{
    const side_rec *p = a, *q = b;
    for (int k = 0; k < 3; k++)
        if (p->v[k] != q->v[k])
            return p->v[k] < q->v[k] ? -1 : 1;
    return p->cell < q->cell ? -1 : p->cell > q->cell;
}

static int i32_cmp(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return x < y ? -1 : x > y;
}

static double simplex_volume(const mesh_geom *m, const cog_index *v)
{
    const double *a = m->xyz + 3 * (size_t)v[0], *b = m->xyz + 3 * (size_t)v[1], *c = m->xyz + 3 * (size_t)v[2];
    if (m->dim == 2)
        return 0.5 * det2(a, b, c);
    return det3(a, b, c, m->xyz + 3 * (size_t)v[3]) / 6.0;
}

/* Copies the cells, drops flat ones, orients the rest positively. */
static cog_status copy_cells(cog_context *ctx, mesh_geom *m, const cog_index *cells, const int32_t *labels)
{
    cog_status st;
    size_t nv = (size_t)m->nv;
    m->cells = cog_alloc_array(ctx, (size_t)m->ncell, nv * sizeof *m->cells, false, "mesh geometry cells", &st);
    int32_t *lab = m->cells ? cog_alloc_array(ctx, (size_t)m->ncell + 1, sizeof *lab, false,
                                              "mesh geometry cells", &st) : NULL;
    if (!lab)
        return st;
    cog_index w = 0;
    for (cog_index c = 0; c < m->ncell; c++) {
        cog_index *v = m->cells + nv * (size_t)w;
        for (size_t k = 0; k < nv; k++) {
            v[k] = cells[nv * (size_t)c + k];
            if (v[k] < 0 || v[k] >= m->npoint) {
                free(lab);
                return cog_fail(ctx, COG_ERR_FORMAT, "mesh geometry: expected vertex indices 0 to %lld in cell %lld, "
                                "found %lld", (long long)m->npoint - 1, (long long)c, (long long)v[k]);
            }
        }
        if (labels[c] == COG_LABEL_OUTSIDE) {
            free(lab);
            return cog_fail(ctx, COG_ERR_FORMAT, "mesh geometry: expected cell labels other than %d (the label that "
                            "marks the domain boundary), found it at cell %lld", (int)COG_LABEL_OUTSIDE, (long long)c);
        }
        const double *p[4];
        for (size_t k = 0; k < nv; k++)
            p[k] = m->xyz + 3 * (size_t)v[k];
        int s = m->dim == 3 ? cog_orient3d(p[0], p[1], p[2], p[3]) : cog_orient2d(p[0], p[1], p[2]);
        if (s == 0) {
            m->info.flat_cells++;
            continue;
        }
        if (s < 0) {
            cog_index t = v[0];
            v[0] = v[1];
            v[1] = t;
        }
        lab[w++] = labels[c];
    }
    m->ncell = w;
    m->creg = lab;
    return COG_OK;
}

/* The region table (labels present and outside), each cell's region index,
 * and the per-label summary. */
static cog_status build_regions(cog_context *ctx, mesh_geom *m, int32_t outside)
{
    cog_status st;
    int32_t *vals = cog_alloc_array(ctx, (size_t)m->ncell + 1, sizeof *vals, false, "mesh geometry labels", &st);
    if (!vals)
        return st;
    memcpy(vals, m->creg, (size_t)m->ncell * sizeof *vals);
    qsort(vals, (size_t)m->ncell, sizeof *vals, i32_cmp);
    int32_t nl = 0;
    for (cog_index c = 0; c < m->ncell; c++)
        if (nl == 0 || vals[c] != vals[nl - 1])
            vals[nl++] = vals[c];
    m->label_value = cog_alloc_array(ctx, (size_t)nl + 1, sizeof *m->label_value, false, "mesh geometry labels", &st);
    m->label_volume = cog_alloc_array(ctx, (size_t)nl + 1, sizeof *m->label_volume, true, "mesh geometry labels", &st);
    m->label_cells = cog_alloc_array(ctx, (size_t)nl + 1, sizeof *m->label_cells, true, "mesh geometry labels", &st);
    m->region_value = cog_alloc_array(ctx, (size_t)nl + 1, sizeof *m->region_value, false, "mesh geometry labels", &st);
    if (!m->label_value || !m->label_volume || !m->label_cells || !m->region_value) {
        free(vals);
        return st;
    }
    memcpy(m->label_value, vals, (size_t)nl * sizeof *vals);
    int32_t nr = 0;
    bool placed = false;
    for (int32_t i = 0; i < nl; i++) {
        if (!placed && outside <= vals[i]) {
            placed = true;
            if (outside < vals[i])
                m->region_value[nr++] = outside;
        }
        m->region_value[nr++] = vals[i];
    }
    if (!placed)
        m->region_value[nr++] = outside;
    free(vals);
    m->nregion = nr;
    m->outside_index = cog_sorted_find(m->region_value, nr, outside);
    for (cog_index c = 0; c < m->ncell; c++) {
        int32_t li = cog_sorted_find(m->label_value, nl, m->creg[c]);
        m->label_cells[li]++;
        m->label_volume[li] += fabs(simplex_volume(m, m->cells + (size_t)m->nv * c));
        m->creg[c] = cog_sorted_find(m->region_value, nr, m->creg[c]);
    }
    m->info.nlabel = nl;
    m->info.label_value = m->label_value;
    m->info.label_volume = m->label_volume;
    m->info.label_cells = m->label_cells;
    return COG_OK;
}

/* The interface facets: sides of cells matched by their sorted vertices;
 * a side shared by two cells of one region is inner, a side of one cell is
 * on the outer boundary (its other side is outside). */
static cog_status build_facets(cog_context *ctx, mesh_geom *m)
{
    cog_status st;
    int F = m->dim;
    size_t ns = (size_t)m->ncell * (size_t)m->nv;
    side_rec *s = cog_alloc_array(ctx, ns + 1, sizeof *s, false, "mesh geometry facets", &st);
    if (!s)
        return st;
    for (cog_index c = 0; c < m->ncell; c++)
        for (int o = 0; o < m->nv; o++) {
            side_rec *r = s + (size_t)c * m->nv + o;
            cog_index v[3] = {0, 0, 0};
            for (int k = 0, w = 0; k < m->nv; k++)
                if (k != o)
                    v[w++] = m->cells[(size_t)m->nv * c + k];
            /* sort F values */
            for (int a = 0; a < F; a++)
                for (int b = a + 1; b < F; b++)
                    if (v[b] < v[a]) {
                        cog_index t = v[a];
                        v[a] = v[b];
                        v[b] = t;
                    }
            r->v[0] = v[0];
            r->v[1] = v[1];
            r->v[2] = F == 3 ? v[2] : -1;
            r->cell = c;
        }
    qsort(s, ns, sizeof *s, side_cmp);
    size_t nf = 0, cap = 0;
    double edge_sum = 0;
    int64_t edge_n = 0;
    for (size_t i = 0; i < ns;) {
        size_t e = i + 1;
        while (e < ns && s[e].v[0] == s[i].v[0] && s[e].v[1] == s[i].v[1] && s[e].v[2] == s[i].v[2])
            e++;
        if (e - i > 2) {
            long long v0 = s[i].v[0], v1 = s[i].v[1];
            free(s);
            free(m->facets);
            free(m->fside);
            m->facets = NULL;
            m->fside = NULL;
            return cog_fail(ctx, COG_ERR_FORMAT, "mesh geometry: expected a conforming mesh in which a %s joins at "
                            "most two cells, found one (vertices %lld, %lld%s) shared by %zu cells",
                            F == 3 ? "triangle" : "segment", v0, v1,
                            F == 3 ? ", ..." : "", e - i);
        }
        int32_t ra = m->creg[s[i].cell];
        int32_t rb = e - i == 2 ? m->creg[s[i + 1].cell] : m->outside_index;
        if (ra != rb) {
            if (nf == cap) {
                size_t nc = cap ? 2 * cap : 1024;
                cog_index *fv = realloc(m->facets, nc * (size_t)F * sizeof *fv);
                if (fv)
                    m->facets = fv;
                int32_t *fs = realloc(m->fside, nc * 2 * sizeof *fs);
                if (fs)
                    m->fside = fs;
                if (!fv || !fs || nc > (size_t)COG_INDEX_MAX) {
                    free(s);
                    return cog_fail(ctx, COG_ERR_NOMEM, "mesh geometry: out of memory for %zu interface facets", nc);
                }
                cap = nc;
            }
            /* Vertices ascending: the crossings' rounding then depends on
             * the points alone, not on the order of the cells in the file. */
            const cog_index *v = s[i].v;
            memcpy(m->facets + (size_t)F * nf, v, (size_t)F * sizeof *v);
            m->fside[2 * nf] = ra;
            m->fside[2 * nf + 1] = rb;
            for (int a = 0; a < F; a++) {
                int b = (a + 1) % F;
                if (F == 2 && a == 1)
                    break;
                edge_sum += cog_dist3(m->xyz + 3 * (size_t)v[a], m->xyz + 3 * (size_t)v[b]);
                edge_n++;
            }
            nf++;
        }
        i = e;
    }
    free(s);
    m->nfacet = (cog_index)nf;
    m->info.interface_facets = (int64_t)nf;
    m->info.interface_edge = edge_n ? edge_sum / (double)edge_n : 0;
    return COG_OK;
}

/* Bounding boxes of n simplices of nv vertices, and the mean of their
 * largest extents. */
static cog_status boxes(cog_context *ctx, mesh_geom *m, const cog_index *v, int nv, cog_index n, double **out,
                        double *mean)
{
    cog_status st;
    *out = cog_alloc_array(ctx, (size_t)n + 1, 6 * sizeof **out, false, "mesh geometry boxes", &st);
    if (!*out)
        return st;
    double sum = 0;
    for (cog_index s = 0; s < n; s++) {
        double *b = *out + 6 * (size_t)s, e = 0;
        simplex_box(m, v + (size_t)nv * s, nv, b, b + 3);
        for (int d = 0; d < m->dim; d++)
            e = b[3 + d] - b[d] > e ? b[3 + d] - b[d] : e;
        sum += e;
    }
    if (mean)
        *mean = n ? sum / (double)n : 0;
    return COG_OK;
}

/* Bins about half the size of a cell (the mean of the cells' largest extents),
 * at most 8 a cell and 1024 along an axis, on the box of the points. */
static void choose_bins(mesh_geom *m, double cell_size)
{
    double ext[3], vol = 1;
    int dims = 0;
    for (int d = 0; d < 3; d++) {
        ext[d] = d < m->dim ? m->hi[d] - m->lo[d] : 0;
        if (ext[d] > 0) {
            vol *= ext[d];
            dims++;
        }
    }
    double cap = 8.0 * (double)(m->ncell > 1 ? m->ncell : 1);
    double h = dims ? pow(vol / cap, 1.0 / dims) : 1;
    if (0.5 * cell_size > h)
        h = 0.5 * cell_size;
    for (int d = 0; d < 3; d++) {
        double n = ext[d] > 0 && h > 0 ? ceil(ext[d] / h) : 1;
        if (n > 1024)
            n = 1024;
        m->n[d] = n < 1 ? 1 : (int32_t)n;
        m->inv[d] = ext[d] > 0 ? m->n[d] / ext[d] : 0;
    }
}

cog_status cog_mesh_geometry_create(cog_context *ctx, int32_t dim, cog_index npoint, const double *xyz,
                                    cog_index ncell, const cog_index *cells, const int32_t *labels,
                                    int32_t outside, cog_geometry **out)
{
    *out = NULL;
    if (dim != 2 && dim != 3)
        return cog_fail(ctx, COG_ERR_ARG, "mesh geometry: expected dimension 2 or 3, found %d", (int)dim);
    if (npoint < 1 || ncell < 1 || !xyz || !cells || !labels)
        return cog_fail(ctx, COG_ERR_ARG, "mesh geometry: expected points and cells, found %lld points and %lld cells",
                        (long long)npoint, (long long)ncell);
    cog_status st;
    mesh_geom *m = cog_alloc_array(ctx, 1, sizeof *m, true, "mesh geometry", &st);
    if (!m)
        return st;
    m->dim = dim;
    m->nv = dim + 1;
    m->npoint = npoint;
    m->ncell = ncell;
    m->xyz = cog_alloc_array(ctx, (size_t)npoint, 3 * sizeof *m->xyz, false, "mesh geometry points", &st);
    if (!m->xyz) {
        mesh_free(m);
        return st;
    }
    for (size_t i = 0; i < 3 * (size_t)npoint; i++) {
        double x = (dim == 2 && i % 3 == 2) ? 0.0 : xyz[i];
        if (!isfinite(x)) {
            mesh_free(m);
            return cog_fail(ctx, COG_ERR_FORMAT, "mesh geometry: expected finite coordinates, found %g at point %zu",
                            x, i / 3);
        }
        m->xyz[i] = x;
    }
    for (int d = 0; d < 3; d++) {
        m->lo[d] = m->hi[d] = m->xyz[d];
    }
    for (cog_index i = 1; i < npoint; i++)
        for (int d = 0; d < 3; d++) {
            double x = m->xyz[3 * (size_t)i + d];
            m->lo[d] = x < m->lo[d] ? x : m->lo[d];
            m->hi[d] = x > m->hi[d] ? x : m->hi[d];
        }
    if ((st = copy_cells(ctx, m, cells, labels)) != COG_OK) {
        mesh_free(m);
        return st;
    }
    if (m->ncell == 0) {
        mesh_free(m);
        return cog_fail(ctx, COG_ERR_FORMAT, "mesh geometry: expected cells of non-zero %s, found only flat ones",
                        dim == 3 ? "volume" : "area");
    }
    cog_geometry *g = NULL;
    if ((st = build_regions(ctx, m, outside)) != COG_OK || (st = build_facets(ctx, m)) != COG_OK) {
        mesh_free(m);
        return st;
    }
    double cell_size = 0;
    if ((st = boxes(ctx, m, m->cells, m->nv, m->ncell, &m->cbox, &cell_size)) != COG_OK ||
        (st = boxes(ctx, m, m->facets, m->dim, m->nfacet, &m->fbox, NULL)) != COG_OK) {
        mesh_free(m);
        return st;
    }
    choose_bins(m, cell_size);
    if ((st = bin_fill(ctx, m, m->cells, m->nv, m->ncell, &m->cell_start, &m->cell_item)) != COG_OK ||
        (st = bin_fill(ctx, m, m->facets, m->dim, m->nfacet, &m->facet_start, &m->facet_item)) != COG_OK ||
        (st = cog_geometry_alloc(ctx, &g)) != COG_OK) {
        mesh_free(m);
        return st;
    }
    m->info.dim = dim;
    m->info.cells = m->ncell;
    m->info.outside = outside;
    for (int d = 0; d < 3; d++)
        m->info.bins[d] = m->n[d];
    m->self = g;
    cog_geometry_set_box(g, dim, m->lo, m->hi);
    g->user = m;
    g->region = mesh_region;
    g->face = mesh_face;
    g->labels_in_box = mesh_labels;
    g->free = mesh_free;
    *out = g;
    return COG_OK;
}

const cog_mesh_geometry_info *cog_mesh_geometry_get_info(const cog_geometry *g)
{
    const mesh_geom *m = g && g->free == mesh_free ? g->user : NULL;
    return m ? &m->info : NULL;
}

/* Barycentric weights of x in cell c (signed: negative outside). */
static void weights(const mesh_geom *m, cog_index c, const double y[3], double weight[4])
{
    const cog_index *v = m->cells + (size_t)m->nv * c;
    double total = simplex_volume(m, v);
    for (int k = 0; k < m->nv; k++) {
        const double *p[4];
        for (int i = 0; i < m->nv; i++)
            p[i] = i == k ? y : m->xyz + 3 * (size_t)v[i];
        double part = m->dim == 3 ? det3(p[0], p[1], p[2], p[3]) / 6.0 : 0.5 * det2(p[0], p[1], p[2]);
        weight[k] = part / total;
    }
}

/* Outside every cell: the cell of the nearest bins (rings of bins around
 * x's own, clamped to the grid, until one holds cells) whose smallest
 * barycentric weight at x is largest. */
static cog_index nearest_cell(const mesh_geom *m, const double y[3])
{
    int32_t c[3];
    for (int d = 0; d < 3; d++)
        c[d] = bin_coord(m, d, y[d]);
    int32_t rmax = m->n[0] > m->n[1] ? m->n[0] : m->n[1];
    rmax = rmax > m->n[2] ? rmax : m->n[2];
    cog_index best = COG_NONE;
    double best_w = -HUGE_VAL;
    int32_t found_at = -1;
    for (int32_t r = 0; r <= rmax && (found_at < 0 || r <= found_at + 1); r++) {
        int32_t lo[3], hi[3];
        for (int d = 0; d < 3; d++) {
            lo[d] = c[d] - r < 0 ? 0 : c[d] - r;
            hi[d] = c[d] + r >= m->n[d] ? m->n[d] - 1 : c[d] + r;
        }
        for (int32_t k = lo[2]; k <= hi[2]; k++)
            for (int32_t j = lo[1]; j <= hi[1]; j++)
                for (int32_t i = lo[0]; i <= hi[0]; i++) {
                    int32_t ring = abs(i - c[0]);
                    ring = abs(j - c[1]) > ring ? abs(j - c[1]) : ring;
                    ring = abs(k - c[2]) > ring ? abs(k - c[2]) : ring;
                    if (ring != r)
                        continue;
                    int64_t b = bin_index(m, i, j, k);
                    for (int64_t it = m->cell_start[b]; it < m->cell_start[b + 1]; it++) {
                        cog_index cell = m->cell_item[it];
                        double w[4], mw = HUGE_VAL;
                        weights(m, cell, y, w);
                        for (int q = 0; q < m->nv; q++)
                            mw = w[q] < mw ? w[q] : mw;
                        if (mw > best_w || (mw == best_w && cell < best)) {
                            best_w = mw;
                            best = cell;
                        }
                        if (found_at < 0)
                            found_at = r;
                    }
                }
    }
    return best;
}

cog_index cog_mesh_geometry_locate(const cog_geometry *g, const double x[3], cog_index hint, cog_index vertex[4],
                                   double weight[4], int *inside)
{
    const mesh_geom *m = g && g->free == mesh_free ? g->user : NULL;
    if (inside)
        *inside = 0;
    if (!m)
        return COG_NONE;
    double y[3] = {x[0], x[1], m->dim == 2 ? 0.0 : x[2]};
    cog_index c = locate(m, y, hint);
    if (c != COG_NONE && inside)
        *inside = 1;
    if (c == COG_NONE)
        c = nearest_cell(m, y);
    if (c == COG_NONE)
        return COG_NONE;
    const cog_index *v = m->cells + (size_t)m->nv * c;
    double sum = 0;
    weights(m, c, y, weight);
    /* A point a rounding error off the mesh (a boundary vertex of a mesh
     * made from this one) counts as inside. */
    if (inside && !*inside) {
        double mw = HUGE_VAL;
        for (int k = 0; k < m->nv; k++)
            mw = weight[k] < mw ? weight[k] : mw;
        *inside = mw >= -1e-6;
    }
    for (int k = 0; k < m->nv; k++) {
        weight[k] = weight[k] > 0 ? weight[k] : 0;
        sum += weight[k];
        vertex[k] = v[k];
    }
    for (int k = 0; k < m->nv; k++)
        weight[k] = sum > 0 ? weight[k] / sum : 1.0 / m->nv;
    if (m->nv == 3) {
        vertex[3] = COG_NONE;
        weight[3] = 0;
    }
    return c;
}
