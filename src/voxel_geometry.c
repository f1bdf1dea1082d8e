/*
 * voxel_geometry.c: the label grid as a cogeometry (Schmelzer §3.2-3.3 and
 * §4, "a complete grid"; DESIGN.md, "Label grid, trilinear classification").
 *
 * region: in the lattice cell around x (a 2x2x2 block of voxel centres)
 * every label present at the corners gets the sum of the trilinear weights
 * of its corners; the largest sum wins, ties to the smaller label value.
 * Coordinates are clamped to the box of voxel centres. An axis with a single
 * voxel (2D images: z) has no cells along it; its corners coincide.
 *
 * face: the walk along the edge of §3.3, exact: the cells the segment
 * crosses are visited in order (3D DDA); inside one cell each label's
 * weight is a cubic in the segment parameter, so the first change of the
 * winner is the first sign change of the cubic S_winner - S_other, found
 * between the critical points and refined by safeguarded false position.
 *
 * line and vertex: the default walks (§3.4-3.5) on top of the exact face,
 * named from this grid's tables of label triples and quadruples that occur
 * together in a cell (§3.7); test answers from the same tables.
 *
 * labels_in_box: a per-block summary (8^3 voxels, a sorted list of label
 * indices per block) built once in O(voxels); a query takes the lists of
 * blocks inside the box and scans only partial blocks that could add a label.
 */
#include "geometry_private.h"

#include <stdlib.h>
#include <string.h>

#define BLOCK 8
#define MIXED 255

typedef struct voxel_geom {
    const cog_labelgrid *grid;
    cog_labelgrid *owned;  /* freed with the geometry (pixmaps), or NULL */
    cog_geometry *self;
    int32_t n[3];
    int32_t ncell[3];
    int64_t stride[3];     /* voxel index step along each axis; 0 if the axis has one voxel */
    double org[3], inv[3];
    int64_t corner[8];     /* index offset of each cell corner */
    /* Bit b set: the cell whose corner 0 is voxel b has one label at all
     * corners. Lets region and the face walk skip the corner loads of the
     * (many) uniform cells: one bit instead of four rows of labels. */
    uint64_t *uniform;
    /* With at most 256 labels, a copy of the label indices in bricks of
     * 4x4x4 voxels (64 bytes, one cache line): the 8 corners of a cell then
     * mostly share one line instead of four rows of the grid. */
    uint8_t *brick;
    uint8_t *brick_label;  /* per brick: its one label index, or MIXED */
    int64_t bstride[3];
    /* Line (triple) and vertex (quadruple) tables, label values ascending. */
    cog_index nline, nvertex;
    int32_t *line_label;   /* [3*nline] */
    int32_t *vertex_label; /* [4*nvertex] */
    /* Block summary. */
    int32_t nb[3];
    size_t *block_start;   /* [nblocks+1] */
    int32_t *block_lab;    /* label indices, ascending within a block */
} voxel_geom;

/* ------------------------------------------------------------------------ */
/* Classification.                                                           */

static inline double clampd(double u, double hi)
{
    return u < 0 ? 0 : (u > hi ? hi : u);
}

static inline void to_voxel(const voxel_geom *v, const double x[3], double u[3])
{
    for (int d = 0; d < 3; d++)
        u[d] = clampd((x[d] - v->org[d]) * v->inv[d], (double)(v->n[d] - 1));
    if (v->n[2] == 1)
        u[2] = 0;
}

/* Cell of u (clamped voxel coordinates) and the local coordinates in it. */
static inline void locate(const voxel_geom *v, const double u[3], int32_t c[3], double f[3])
{
    for (int d = 0; d < 3; d++) {
        int32_t ci = (int32_t)u[d];
        if (ci > v->ncell[d] - 1)
            ci = v->ncell[d] - 1;
        c[d] = ci;
        f[d] = v->n[d] > 1 ? u[d] - ci : 0.0;
    }
}

static inline int64_t cell_base(const voxel_geom *v, const int32_t c[3])
{
    return (int64_t)c[0] + (int64_t)v->n[0] * ((int64_t)c[1] + (int64_t)v->n[1] * c[2]);
}

static inline int beats(double sl, int32_t l, double sw, int32_t w)
{
    return sl > sw || (sl == sw && l < w);
}

/* Brick addresses of the two layers of cell c along each axis. */
static inline void brick_axes(const voxel_geom *v, const int32_t c[3], int64_t a[3][2])
{
    static const int inner[3] = {1, 4, 16};
    for (int d = 0; d < 3; d++) {
        int32_t i0 = c[d], i1 = v->n[d] > 1 ? c[d] + 1 : c[d];
        a[d][0] = (int64_t)(i0 >> 2) * v->bstride[d] + (i0 & 3) * inner[d];
        a[d][1] = (int64_t)(i1 >> 2) * v->bstride[d] + (i1 & 3) * inner[d];
    }
}

/* The one label index of the brick holding all corners of cell c, or MIXED
 * (also when the corners span bricks). */
static inline int cell_brick_label(const voxel_geom *v, const int32_t c[3])
{
    for (int d = 0; d < 3; d++)
        if (v->n[d] > 1 && (c[d] & 3) == 3)
            return MIXED;
    int64_t b = (int64_t)(c[0] >> 2) + (v->bstride[1] >> 6) * (c[1] >> 2) + (v->bstride[2] >> 6) * (c[2] >> 2);
    return v->brick_label[b];
}

/* Label values at the 8 corners of cell c (corner 0 at voxel index base). */
static inline void load_corners(const voxel_geom *v, const int32_t c[3], int64_t base,
                                int32_t out[8])
{
    if (v->brick) {
        int64_t a[3][2];
        brick_axes(v, c, a);
        const int32_t *val = v->grid->label_value;
        for (int q = 0; q < 8; q++)
            out[q] = val[v->brick[a[0][q & 1] + a[1][(q >> 1) & 1] + a[2][q >> 2]]];
    } else {
        const int32_t *L = v->grid->labels;
        for (int q = 0; q < 8; q++)
            out[q] = L[base + v->corner[q]];
    }
}

static inline int32_t corner_label(const voxel_geom *v, const int32_t c[3], int64_t base, int q)
{
    if (v->brick) {
        int64_t a[3][2];
        brick_axes(v, c, a);
        return v->grid->label_value[v->brick[a[0][q & 1] + a[1][(q >> 1) & 1] + a[2][q >> 2]]];
    }
    return v->grid->labels[base + v->corner[q]];
}

/* Distinct labels among the 8 corner values; returns their number. */
static inline int cell_labels(const int32_t vals[8], int32_t lab[8], int slot[8])
{
    int m = 0;
    for (int q = 0; q < 8; q++) {
        int32_t x = vals[q];
        int r = 0;
        while (r < m && lab[r] != x)
            r++;
        if (r == m)
            lab[m++] = x;
        slot[q] = r;
    }
    return m;
}

static inline int is_uniform(const voxel_geom *v, int64_t base)
{
    return (int)((v->uniform[base >> 6] >> (base & 63)) & 1);
}

static int32_t classify_cell(const voxel_geom *v, const int32_t c[3], int64_t base,
                             const double f[3])
{
    /* With bricks the corners are one cache line away, closer than the
     * bitmap. */
    if (!v->brick && is_uniform(v, base))
        return corner_label(v, c, base, 0);
    if (v->brick) {
        int bl = cell_brick_label(v, c);
        if (bl != MIXED)
            return v->grid->label_value[bl];
    }
    int32_t vals[8], lab[8];
    int slot[8];
    load_corners(v, c, base, vals);
    int same = 1;
    for (int q = 1; q < 8; q++)
        same &= vals[q] == vals[0];
    if (same)
        return vals[0];
    int m = cell_labels(vals, lab, slot);
    double s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int q = 0; q < 8; q++) {
        double w = 1;
        w *= (q & 1) ? f[0] : 1 - f[0];
        w *= (q & 2) ? f[1] : 1 - f[1];
        w *= (q & 4) ? f[2] : 1 - f[2];
        s[slot[q]] += w;
    }
    int best = 0;
    for (int r = 1; r < m; r++)
        if (beats(s[r], lab[r], s[best], lab[best]))
            best = r;
    return lab[best];
}

static int32_t voxel_region(void *user, cog_node *nnew, const cog_node *nold)
{
    (void)nold;
    const voxel_geom *v = user;
    double u[3], f[3];
    int32_t c[3];
    to_voxel(v, nnew->x, u);
    locate(v, u, c, f);
    int64_t base = cell_base(v, c);
    nnew->region = classify_cell(v, c, base, f);
    nnew->hint = base;
    return nnew->region;
}

/* ------------------------------------------------------------------------ */
/* Exact face.                                                               */

typedef struct cubic {
    double c[4];
} cubic;

static inline double cubic_eval(const cubic *p, double s)
{
    return ((p->c[3] * s + p->c[2]) * s + p->c[1]) * s + p->c[0];
}

/* Sorted roots of p' in (lo, hi); returns their number. */
static int critical_points(const cubic *p, double lo, double hi, double out[2])
{
    double a = 3 * p->c[3], b = 2 * p->c[2], c = p->c[1];
    double r[2];
    int n = 0;
    double scale = fabs(a) + fabs(b) + fabs(c);
    if (scale == 0)
        return 0;
    if (fabs(a) <= 1e-14 * scale) {
        if (b != 0)
            r[n++] = -c / b;
    } else {
        double disc = b * b - 4 * a * c;
        if (disc >= 0) {
            double sq = sqrt(disc);
            double qv = -0.5 * (b + (b >= 0 ? sq : -sq));
            if (qv != 0) {
                r[n++] = qv / a;
                r[n++] = c / qv;
            } else {
                r[n++] = 0;
            }
        }
    }
    int m = 0;
    for (int i = 0; i < n; i++)
        if (r[i] > lo && r[i] < hi)
            out[m++] = r[i];
    if (m == 2 && out[0] > out[1]) {
        double t = out[0];
        out[0] = out[1];
        out[1] = t;
    }
    return m;
}

/* First s in (0, smax] where label l beats the winner w, given the cubic
 * d = S_w - S_l (w wins at 0). Returns -1 if there is none. */
static inline double cubic_slope(const cubic *p, double s)
{
    return (3 * p->c[3] * s + 2 * p->c[2]) * s + p->c[1];
}

static double first_change(const cubic *d, int32_t l, int32_t w, double smax)
{
    /* Bernstein coefficients on [0, smax] bound the cubic from below: if
     * all are clearly positive the winner keeps winning (the common case
     * for a boundary cell that the segment only grazes). */
    double a1 = d->c[1] * smax, a2 = d->c[2] * smax * smax, a3 = d->c[3] * smax * smax * smax;
    double b1 = d->c[0] + a1 / 3, b2 = d->c[0] + (2 * a1 + a2) / 3, b3 = d->c[0] + a1 + a2 + a3;
    double mag = fabs(d->c[0]) + fabs(a1) + fabs(a2) + fabs(a3);
    double bmin = d->c[0] < b1 ? d->c[0] : b1;
    bmin = b2 < bmin ? b2 : bmin;
    bmin = b3 < bmin ? b3 : bmin;
    if (bmin > 1e-13 * mag)
        return -1;
    double br[4];
    int nb = 0;
    br[nb++] = 0;
    double cp[2];
    int nc = critical_points(d, 0, smax, cp);
    for (int i = 0; i < nc; i++)
        br[nb++] = cp[i];
    br[nb++] = smax;
    for (int i = 1; i < nb; i++) {
        double hi = br[i], fhi = cubic_eval(d, hi);
        if (!beats(-fhi, l, 0.0, w)) {
            continue;
        }
        double lo = br[i - 1], flo = cubic_eval(d, lo);
        if (beats(-flo, l, 0.0, w))
            return lo;
        /* d is monotone on [lo, hi]: !beats(lo), beats(hi). Newton steps
         * from the false-position estimate, kept inside the bracket (a
         * bisection whenever a step leaves it). */
        /* Newton converges quadratically: a step below 1e-13 means the root
         * is known to rounding level. */
        double eps = 1e-13 * (1 + smax);
        double x = (lo * fhi - hi * flo) / (fhi - flo);
        if (!(x > lo && x < hi))
            x = 0.5 * (lo + hi);
        for (int it = 0; it < 100 && hi - lo > eps; it++) {
            double fx = cubic_eval(d, x);
            if (beats(-fx, l, 0.0, w))
                hi = x;
            else
                lo = x;
            double df = cubic_slope(d, x), xn = df != 0 ? x - fx / df : 0.5 * (lo + hi);
            if (df != 0 && fabs(xn - x) < eps) {
                /* Converged: the first point from the root on where l wins. */
                xn = xn < lo ? lo : xn;
                for (double step = 1e-16 * (1 + smax); xn < hi; xn += step, step *= 2)
                    if (beats(-cubic_eval(d, xn), l, 0.0, w))
                        return xn;
                return hi;
            }
            if (!(xn > lo && xn < hi))
                xn = 0.5 * (lo + hi);
            x = xn;
        }
        return hi;
    }
    return -1;
}

static void fill_face_node(const voxel_geom *v, cog_node *nint, const cog_node *n1,
                           const cog_node *n2, double t, int32_t from, int32_t to, int64_t hint)
{
    double *vs = nint->value;
    int32_t nv = nint->nvalue;
    double x[3];
    cog_lerp3(n1->x, n2->x, t, x);
    cog_node_init(nint, x[0], x[1], v->n[2] == 1 ? 0.0 : x[2]);
    nint->value = vs;
    nint->nvalue = nv;
    nint->region = to;
    nint->hint = hint;
    nint->face = cog_labelgrid_face_id(v->grid, from, to);
}

/* The bisection fallback for rounding-level disagreements between the walk
 * and region at the ends (§3.6), renamed into this grid's face ids. */
static int face_fallback(const voxel_geom *v, cog_node *nint, const cog_node *n1,
                         const cog_node *n2, int32_t r0)
{
    if (!cog_default_face(v->self, nint, n1, n2))
        return 0;
    nint->face = cog_labelgrid_face_id(v->grid, r0, nint->region);
    return 1;
}

/* Segment parameter where the segment leaves cell c through its wall
 * across axis d; 2 (never) if it does not or the wall is the domain's. */
static inline double wall_param(const voxel_geom *v, const int32_t c[3], const double ua[3],
                                const double du[3], int d)
{
    if (du[d] > 0 && c[d] < v->ncell[d] - 1)
        return ((double)c[d] + 1 - ua[d]) / du[d];
    if (du[d] < 0 && c[d] > 0)
        return ((double)c[d] - ua[d]) / du[d];
    return 2;
}

static int voxel_face(void *user, cog_node *nint, const cog_node *n1, const cog_node *n2)
{
    const voxel_geom *v = user;
    double ua[3], ub[3], du[3], f[3];
    int32_t c[3];
    to_voxel(v, n1->x, ua);
    to_voxel(v, n2->x, ub);
    for (int d = 0; d < 3; d++)
        du[d] = ub[d] - ua[d];
    locate(v, ua, c, f);
    int64_t base = cell_base(v, c);
    int32_t r0 = classify_cell(v, c, base, f);
    /* On a cell wall and moving down: the cell below holds the segment. */
    for (int d = 0; d < 3; d++)
        if (du[d] < 0 && f[d] == 0 && c[d] > 0)
            c[d]--;
    int32_t w = r0;
    int widx = v->brick ? (int)cog_labelgrid_label_index(v->grid, r0) : -1;
    double t = 0;
    int entry_corner = 0;
    int64_t guard = (int64_t)v->ncell[0] + v->ncell[1] + v->ncell[2] + 8;
    double tb[3];
    for (int d = 0; d < 3; d++)
        tb[d] = wall_param(v, c, ua, du, d);
    for (int64_t step = 0; step < guard; step++) {
        double tnext = 1;
        int axis = -1;
        for (int d = 0; d < 3; d++) {
            if (tb[d] < tnext) {
                tnext = tb[d];
                axis = d;
            }
        }
        if (tnext < t)
            tnext = t;
        base = cell_base(v, c);
        int same = 0;
        int32_t vals[8];
        int loaded = 0;
        if (v->brick) {
            if (cell_brick_label(v, c) == widx) {
                same = 1;
            } else if (is_uniform(v, base)) {
                same = corner_label(v, c, base, entry_corner) == w;
            } else {
                load_corners(v, c, base, vals);
                loaded = 1;
                same = 1;
                for (int q = 0; q < 8; q++)
                    same &= vals[q] == w;
            }
        } else if (is_uniform(v, base)) {
            /* Read the label at a corner shared with the previous cell: its
             * row is already in cache. */
            same = corner_label(v, c, base, entry_corner) == w;
        }
        if (!same) {
            int32_t lab[8];
            int slot[8];
            if (!loaded)
                load_corners(v, c, base, vals);
            int m = cell_labels(vals, lab, slot);
            /* Local parameter s = t' - t keeps every factor O(1). */
            double a0[3], b0[3];
            for (int d = 0; d < 3; d++) {
                a0[d] = v->n[d] > 1 ? ua[d] + du[d] * t - c[d] : 0.0;
                b0[d] = v->n[d] > 1 ? du[d] : 0.0;
            }
            /* The weights sum to 1, so the current winner's cubic follows
             * from the others' and its corners need no products. */
            int wp = -1;
            for (int r = 0; r < m; r++)
                if (lab[r] == w)
                    wp = r;
            cubic S[8];
            memset(S, 0, (size_t)m * sizeof *S);
            for (int q = 0; q < 8; q++) {
                if (slot[q] == wp)
                    continue;
                double p0[3], p1[3];
                for (int d = 0; d < 3; d++) {
                    int bit = (q >> d) & 1;
                    p0[d] = bit ? a0[d] : 1 - a0[d];
                    p1[d] = bit ? b0[d] : -b0[d];
                }
                double q0 = p0[0] * p0[1], q1 = p0[0] * p1[1] + p1[0] * p0[1], q2 = p1[0] * p1[1];
                cubic *o = &S[slot[q]];
                o->c[0] += q0 * p0[2];
                o->c[1] += q0 * p1[2] + q1 * p0[2];
                o->c[2] += q1 * p1[2] + q2 * p0[2];
                o->c[3] += q2 * p1[2];
            }
            if (wp >= 0) {
                S[wp].c[0] = 1;
                for (int r = 0; r < m; r++)
                    if (r != wp)
                        for (int k = 0; k < 4; k++)
                            S[wp].c[k] -= S[r].c[k];
            }
            /* Winner at the entry of this cell, from the same polynomials. */
            int wi = 0;
            for (int r = 1; r < m; r++)
                if (beats(S[r].c[0], lab[r], S[wi].c[0], lab[wi]))
                    wi = r;
            if (lab[wi] != w) {
                fill_face_node(v, nint, n1, n2, t, w, lab[wi], base);
                if (nint->face == COG_NONE)
                    return face_fallback(v, nint, n1, n2, r0);
                return 1;
            }
            double smax = tnext - t, best = -1;
            int bi = -1;
            for (int r = 0; r < m; r++) {
                if (r == wi)
                    continue;
                cubic dd;
                for (int k = 0; k < 4; k++)
                    dd.c[k] = S[wi].c[k] - S[r].c[k];
                double s = first_change(&dd, lab[r], w, smax);
                if (s >= 0 && (bi < 0 || s < best || (s == best && lab[r] < lab[bi]))) {
                    best = s;
                    bi = r;
                }
            }
            if (bi >= 0) {
                fill_face_node(v, nint, n1, n2, t + best, w, lab[bi], base);
                if (nint->face == COG_NONE)
                    return face_fallback(v, nint, n1, n2, r0);
                return 1;
            }
        }
        if (axis < 0 || tnext >= 1)
            break;
        t = tnext;
        c[axis] += du[axis] > 0 ? 1 : -1;
        entry_corner = du[axis] > 0 ? 0 : 1 << axis;
        tb[axis] = wall_param(v, c, ua, du, axis);
    }
    /* §3.6: different end regions must give a crossing. */
    cog_node e;
    cog_node_init(&e, n2->x[0], n2->x[1], n2->x[2]);
    if (voxel_region(user, &e, NULL) != r0)
        return face_fallback(v, nint, n1, n2, r0);
    return 0;
}

/* ------------------------------------------------------------------------ */
/* Line and vertex tables, line and vertex calls, test.                      */

static cog_index find_tuple(const int32_t *tab, cog_index n, int k, const int32_t *key)
{
    cog_index lo = 0, hi = n;
    while (lo < hi) {
        cog_index mid = lo + (hi - lo) / 2;
        int cmp = 0;
        for (int i = 0; i < k && !cmp; i++)
            cmp = tab[(size_t)k * mid + i] < key[i] ? -1 : (tab[(size_t)k * mid + i] > key[i] ? 1 : 0);
        if (cmp < 0)
            lo = mid + 1;
        else
            hi = mid;
    }
    if (lo < n && !memcmp(tab + (size_t)k * lo, key, (size_t)k * sizeof *key))
        return lo;
    return COG_NONE;
}

static void sort_i32(int32_t *a, int n)
{
    for (int i = 1; i < n; i++) {
        int32_t x = a[i];
        int j = i - 1;
        while (j >= 0 && a[j] > x) {
            a[j + 1] = a[j];
            j--;
        }
        a[j + 1] = x;
    }
}

static cog_id line_id_of(const voxel_geom *v, const int32_t *r, int n)
{
    if (n < 3)
        return COG_NONE;
    int32_t k[3] = {r[0], r[1], r[2]};
    sort_i32(k, 3);
    return find_tuple(v->line_label, v->nline, 3, k);
}

static int voxel_line(void *user, cog_node *nint, const cog_node *nface, const cog_node *n1,
                      const cog_node *n2, const cog_node *n3)
{
    const voxel_geom *v = user;
    int32_t r[3];
    int nr;
    int h = cog_default_line_regions(v->self, nint, nface, n1, n2, n3, r, &nr);
    if (h == COG_HIT_INNER)
        nint->line = line_id_of(v, r, nr);
    return h;
}

static int voxel_vertex(void *user, cog_node *nint, const cog_node *nline, const cog_node *n1,
                        const cog_node *n2, const cog_node *n3, const cog_node *n4)
{
    const voxel_geom *v = user;
    if (nline->line < 0 || nline->line >= v->nline)
        return COG_HIT_NONE;
    int32_t r[4];
    int nr;
    int h = cog_default_vertex_regions(v->self, nint, nline, v->line_label + 3 * nline->line, 3,
                                       n1, n2, n3, n4, r, &nr);
    if (h == COG_HIT_INNER) {
        nint->line = nline->line;
        nint->vertex = COG_NONE;
        if (nr >= 4) {
            int32_t k[4] = {r[0], r[1], r[2], r[3]};
            sort_i32(k, 4);
            nint->vertex = find_tuple(v->vertex_label, v->nvertex, 4, k);
        }
    }
    return h;
}

/* Labels of an object of the given kind; returns their number, 0 if the id
 * names nothing in this grid. */
static int object_labels(const voxel_geom *v, cog_kind kind, cog_id id, int32_t out[4])
{
    const cog_labelgrid *g = v->grid;
    switch (kind) {
    case COG_KIND_REGION:
        if (id < INT32_MIN || id > INT32_MAX || cog_labelgrid_label_index(g, (int32_t)id) == COG_NONE)
            return 0;
        out[0] = (int32_t)id;
        return 1;
    case COG_KIND_FACE:
        if (id < 0 || id >= g->nface)
            return 0;
        memcpy(out, g->face_label + 2 * id, 2 * sizeof *out);
        return 2;
    case COG_KIND_LINE:
        if (id < 0 || id >= v->nline)
            return 0;
        memcpy(out, v->line_label + 3 * id, 3 * sizeof *out);
        return 3;
    case COG_KIND_VERTEX:
        if (id < 0 || id >= v->nvertex)
            return 0;
        memcpy(out, v->vertex_label + 4 * id, 4 * sizeof *out);
        return 4;
    }
    return 0;
}

static int voxel_test(void *user, cog_kind ka, cog_id ia, cog_kind kb, cog_id ib)
{
    const voxel_geom *v = user;
    int32_t la[4], lb[4];
    int na = object_labels(v, ka, ia, la), nb = object_labels(v, kb, ib, lb);
    if (!na || !nb)
        return COG_TEST_UNKNOWN;
    if (ka == kb)
        return ia == ib ? COG_TEST_YES : COG_TEST_NO;
    const int32_t *s = na < nb ? la : lb, *b = na < nb ? lb : la;
    int ns = na < nb ? na : nb, nbg = na < nb ? nb : na;
    for (int i = 0; i < ns; i++) {
        int found = 0;
        for (int j = 0; j < nbg; j++)
            found |= s[i] == b[j];
        if (!found)
            return COG_TEST_NO;
    }
    return COG_TEST_YES;
}

/* A growing open-addressing set of label-value tuples (up to four; unused
 * slots INT32_MIN), kept only while the tables are built. */
typedef struct tuple_set {
    int32_t *key; /* [4*cap] */
    uint8_t *used;
    size_t cap, count;
} tuple_set;

static uint64_t tuple_hash(const int32_t *k)
{
    uint64_t h = 0x9E3779B97F4A7C15ULL;
    for (int i = 0; i < 4; i++) {
        h ^= (uint32_t)k[i];
        h *= 0xBF58476D1CE4E5B9ULL;
        h ^= h >> 29;
    }
    return h;
}

static cog_status tuple_insert(cog_context *ctx, tuple_set *s, const int32_t *k)
{
    if (2 * (s->count + 1) > s->cap) {
        size_t ncap = s->cap ? 2 * s->cap : 256;
        cog_status st;
        int32_t *nk = cog_alloc_array(ctx, ncap, 4 * sizeof *nk, false, "label tuple table", &st);
        if (!nk)
            return st;
        uint8_t *nu = cog_alloc_array(ctx, ncap, 1, true, "label tuple table", &st);
        if (!nu) {
            free(nk);
            return st;
        }
        for (size_t i = 0; i < s->cap; i++) {
            if (!s->used[i])
                continue;
            size_t h = (size_t)tuple_hash(s->key + 4 * i) & (ncap - 1);
            while (nu[h])
                h = (h + 1) & (ncap - 1);
            nu[h] = 1;
            memcpy(nk + 4 * h, s->key + 4 * i, 4 * sizeof *nk);
        }
        free(s->key);
        free(s->used);
        s->key = nk;
        s->used = nu;
        s->cap = ncap;
    }
    size_t h = (size_t)tuple_hash(k) & (s->cap - 1);
    while (s->used[h]) {
        if (!memcmp(s->key + 4 * h, k, 4 * sizeof *k))
            return COG_OK;
        h = (h + 1) & (s->cap - 1);
    }
    s->used[h] = 1;
    memcpy(s->key + 4 * h, k, 4 * sizeof *k);
    s->count++;
    return COG_OK;
}

static int cmp_tuple(const void *a, const void *b)
{
    const int32_t *x = a, *y = b;
    for (int i = 0; i < 4; i++)
        if (x[i] != y[i])
            return x[i] < y[i] ? -1 : 1;
    return 0;
}

/* Sorted k-tuples of the set into a new [k*count] array. */
static cog_status tuple_table(cog_context *ctx, const tuple_set *s, int k, int32_t **out,
                              cog_index *n)
{
    *out = NULL;
    *n = 0;
    if (s->count > (size_t)COG_INDEX_MAX)
        return cog_fail(ctx, COG_ERR_LIMIT, "voxel geometry: %zu label tuples exceed the index range",
                        s->count);
    cog_status st;
    int32_t *all = cog_alloc_array(ctx, s->count ? s->count : 1, 4 * sizeof *all, false,
                                   "label tuple table", &st);
    if (!all)
        return st;
    size_t m = 0;
    for (size_t i = 0; i < s->cap; i++)
        if (s->used[i])
            memcpy(all + 4 * m++, s->key + 4 * i, 4 * sizeof *all);
    qsort(all, m, 4 * sizeof *all, cmp_tuple);
    int32_t *t = cog_alloc_array(ctx, m ? m : 1, (size_t)k * sizeof *t, false, "label tuple table", &st);
    if (!t) {
        free(all);
        return st;
    }
    for (size_t i = 0; i < m; i++)
        memcpy(t + (size_t)k * i, all + 4 * i, (size_t)k * sizeof *t);
    free(all);
    *out = t;
    *n = (cog_index)m;
    return COG_OK;
}

static cog_status build_tuples(cog_context *ctx, voxel_geom *v)
{
    tuple_set tri = {0}, quad = {0};
    cog_status st = COG_OK;
    size_t nvox = cog_labelgrid_voxels(v->grid);
    v->uniform = cog_alloc_array(ctx, nvox / 64 + 1, sizeof *v->uniform, true,
                                 "voxel geometry cell bitmap", &st);
    if (!v->uniform)
        return st;
    const int32_t *L = v->grid->labels;
    int32_t last[4] = {0, 0, 0, 0};
    int have_last = 0;
    for (int32_t k = 0; k < v->ncell[2] && !st; k++) {
        for (int32_t j = 0; j < v->ncell[1] && !st; j++) {
            int32_t c[3] = {0, j, k};
            int64_t base = cell_base(v, c);
            for (int32_t i = 0; i < v->ncell[0] && !st; i++, base++) {
                int32_t first = L[base];
                int same = 1;
                for (int q = 1; q < 8; q++)
                    same &= L[base + v->corner[q]] == first;
                if (same) {
                    v->uniform[base >> 6] |= 1ULL << (base & 63);
                    continue;
                }
                int32_t vals[8], lab[8];
                int slot[8];
                for (int q = 0; q < 8; q++)
                    vals[q] = L[base + v->corner[q]];
                int m = cell_labels(vals, lab, slot);
                if (m < 3)
                    continue;
                sort_i32(lab, m);
                /* Neighbouring cells usually repeat the same label set. */
                if (have_last && m <= 4 && !memcmp(last, lab, (size_t)m * sizeof *lab) &&
                    (m == 4 || last[3] == INT32_MIN))
                    continue;
                for (int a = 0; a < m && !st; a++)
                    for (int b = a + 1; b < m && !st; b++)
                        for (int d = b + 1; d < m && !st; d++) {
                            int32_t key[4] = {lab[a], lab[b], lab[d], INT32_MIN};
                            st = tuple_insert(ctx, &tri, key);
                            for (int e = d + 1; e < m && !st; e++) {
                                int32_t k4[4] = {lab[a], lab[b], lab[d], lab[e]};
                                st = tuple_insert(ctx, &quad, k4);
                            }
                        }
                if (m <= 4) {
                    memcpy(last, lab, (size_t)m * sizeof *lab);
                    if (m == 3)
                        last[3] = INT32_MIN;
                    have_last = 1;
                }
            }
        }
    }
    if (!st)
        st = tuple_table(ctx, &tri, 3, &v->line_label, &v->nline);
    if (!st && v->n[2] > 1)
        st = tuple_table(ctx, &quad, 4, &v->vertex_label, &v->nvertex);
    free(tri.key);
    free(tri.used);
    free(quad.key);
    free(quad.used);
    return st;
}

/* ------------------------------------------------------------------------ */
/* Labels in a box.                                                          */

static cog_status build_blocks(cog_context *ctx, voxel_geom *v)
{
    const cog_labelgrid *g = v->grid;
    cog_status st;
    size_t nblocks = 1;
    for (int d = 0; d < 3; d++) {
        v->nb[d] = (v->n[d] + BLOCK - 1) / BLOCK;
        nblocks *= (size_t)v->nb[d];
    }
    v->block_start = cog_alloc_array(ctx, nblocks + 1, sizeof *v->block_start, false,
                                     "voxel geometry block summary", &st);
    if (!v->block_start)
        return st;
    int32_t *stamp = cog_alloc_array(ctx, (size_t)g->nlabel, sizeof *stamp, false,
                                     "voxel geometry block summary", &st);
    if (!stamp)
        return st;
    for (int32_t i = 0; i < g->nlabel; i++)
        stamp[i] = -1;
    size_t cap = 0, used = 0;
    int32_t list[BLOCK * BLOCK * BLOCK];
    int32_t last_value = 0, last_index = -1;
    size_t b = 0;
    for (int32_t bz = 0; bz < v->nb[2]; bz++)
        for (int32_t by = 0; by < v->nb[1]; by++)
            for (int32_t bx = 0; bx < v->nb[0]; bx++, b++) {
                v->block_start[b] = used;
                int m = 0;
                int32_t z1 = (bz + 1) * BLOCK < v->n[2] ? (bz + 1) * BLOCK : v->n[2];
                int32_t y1 = (by + 1) * BLOCK < v->n[1] ? (by + 1) * BLOCK : v->n[1];
                int32_t x1 = (bx + 1) * BLOCK < v->n[0] ? (bx + 1) * BLOCK : v->n[0];
                for (int32_t z = bz * BLOCK; z < z1; z++)
                    for (int32_t y = by * BLOCK; y < y1; y++) {
                        const int32_t *row = g->labels + (size_t)g->nx * (y + (size_t)g->ny * z);
                        for (int32_t x = bx * BLOCK; x < x1; x++) {
                            if (row[x] != last_value || last_index < 0) {
                                last_value = row[x];
                                last_index = cog_labelgrid_label_index(g, last_value);
                            }
                            if (last_index >= 0 && stamp[last_index] != (int32_t)b) {
                                stamp[last_index] = (int32_t)b;
                                list[m++] = last_index;
                            }
                        }
                    }
                sort_i32(list, m);
                st = cog_grow(ctx, (void **)&v->block_lab, &cap, used + (size_t)m,
                              sizeof *v->block_lab, "voxel geometry block summary");
                if (st) {
                    free(stamp);
                    return st;
                }
                memcpy(v->block_lab + used, list, (size_t)m * sizeof *list);
                used += (size_t)m;
            }
    v->block_start[nblocks] = used;
    free(stamp);
    return COG_OK;
}

static cog_status voxel_labels_in_box(void *user, const double lo[3], const double hi[3],
                                      int32_t *out, int32_t max, int32_t *count)
{
    const voxel_geom *v = user;
    const cog_labelgrid *g = v->grid;
    int32_t a[3], b[3];
    for (int d = 0; d < 3; d++) {
        double sp = v->grid->spacing[d];
        double ul = (lo[d] - v->org[d]) / sp, uh = (hi[d] - v->org[d]) / sp;
        if (!(ul <= uh)) {
            *count = 0;
            return COG_OK;
        }
        double fl = floor(ul), ch = ceil(uh);
        a[d] = fl < 0 ? 0 : (fl > v->n[d] - 1 ? v->n[d] - 1 : (int32_t)fl);
        b[d] = ch < 0 ? 0 : (ch > v->n[d] - 1 ? v->n[d] - 1 : (int32_t)ch);
    }
    size_t words = ((size_t)g->nlabel + 63) / 64;
    uint64_t local[64];
    uint64_t *bits = local;
    if (words > 64) {
        bits = calloc(words, sizeof *bits);
        if (!bits)
            return COG_ERR_NOMEM;
    } else {
        memset(local, 0, sizeof local);
    }
    int32_t found = 0;
    int32_t ba[3], bb[3];
    for (int d = 0; d < 3; d++) {
        ba[d] = a[d] / BLOCK;
        bb[d] = b[d] / BLOCK;
    }
    /* Whole blocks first, then partial blocks only if their list has a label
     * not yet found. */
    for (int pass = 0; pass < 2; pass++) {
        for (int32_t bz = ba[2]; bz <= bb[2]; bz++)
            for (int32_t by = ba[1]; by <= bb[1]; by++)
                for (int32_t bx = ba[0]; bx <= bb[0]; bx++) {
                    int32_t bc[3] = {bx, by, bz}, x0[3], x1[3];
                    int whole = 1;
                    for (int d = 0; d < 3; d++) {
                        int32_t s = bc[d] * BLOCK, e = s + BLOCK - 1;
                        if (e > v->n[d] - 1)
                            e = v->n[d] - 1;
                        x0[d] = s > a[d] ? s : a[d];
                        x1[d] = e < b[d] ? e : b[d];
                        whole &= x0[d] == s && x1[d] == e;
                    }
                    if (whole != (pass == 0))
                        continue;
                    size_t bi = (size_t)bx + (size_t)v->nb[0] * ((size_t)by + (size_t)v->nb[1] * bz);
                    size_t s0 = v->block_start[bi], s1 = v->block_start[bi + 1];
                    int news = 0;
                    for (size_t s = s0; s < s1; s++) {
                        int32_t li = v->block_lab[s];
                        news |= !((bits[li >> 6] >> (li & 63)) & 1);
                    }
                    if (!news)
                        continue;
                    if (whole) {
                        for (size_t s = s0; s < s1; s++) {
                            int32_t li = v->block_lab[s];
                            uint64_t m = 1ULL << (li & 63);
                            if (!(bits[li >> 6] & m)) {
                                bits[li >> 6] |= m;
                                found++;
                            }
                        }
                        continue;
                    }
                    int32_t last_value = 0, last_index = -1;
                    for (int32_t z = x0[2]; z <= x1[2]; z++)
                        for (int32_t y = x0[1]; y <= x1[1]; y++) {
                            const int32_t *row = g->labels + (size_t)g->nx * (y + (size_t)g->ny * z);
                            for (int32_t x = x0[0]; x <= x1[0]; x++) {
                                if (row[x] == last_value && last_index >= 0)
                                    continue;
                                last_value = row[x];
                                last_index = cog_labelgrid_label_index(g, last_value);
                                if (last_index < 0)
                                    continue;
                                uint64_t m = 1ULL << (last_index & 63);
                                if (!(bits[last_index >> 6] & m)) {
                                    bits[last_index >> 6] |= m;
                                    found++;
                                }
                            }
                        }
                }
    }
    int32_t k = 0;
    for (size_t w = 0; w < words && k < found; w++) {
        uint64_t x = bits[w];
        while (x) {
            int bit = __builtin_ctzll(x);
            x &= x - 1;
            if (k < max)
                out[k] = g->label_value[w * 64 + (size_t)bit];
            k++;
        }
    }
    *count = found;
    if (bits != local)
        free(bits);
    return COG_OK;
}

/* ------------------------------------------------------------------------ */
/* Creation.                                                                 */

static cog_status build_bricks(cog_context *ctx, voxel_geom *v)
{
    const cog_labelgrid *g = v->grid;
    int64_t nb[3];
    size_t nbricks = 1;
    for (int d = 0; d < 3; d++) {
        nb[d] = (v->n[d] + 3) / 4;
        nbricks *= (size_t)nb[d];
    }
    v->bstride[0] = 64;
    v->bstride[1] = 64 * nb[0];
    v->bstride[2] = 64 * nb[0] * nb[1];
    cog_status st;
    v->brick = cog_alloc_array(ctx, nbricks, 64, true, "voxel geometry bricks", &st);
    if (!v->brick)
        return st;
    int32_t last_value = 0, last_index = -1;
    for (int32_t k = 0; k < v->n[2]; k++)
        for (int32_t j = 0; j < v->n[1]; j++) {
            const int32_t *row = g->labels + (size_t)v->n[0] * (j + (size_t)v->n[1] * k);
            int64_t bjk = (int64_t)(j >> 2) * v->bstride[1] + (j & 3) * 4 +
                          (int64_t)(k >> 2) * v->bstride[2] + (k & 3) * 16;
            for (int32_t i = 0; i < v->n[0]; i++) {
                if (row[i] != last_value || last_index < 0) {
                    last_value = row[i];
                    last_index = cog_labelgrid_label_index(g, last_value);
                }
                v->brick[bjk + (int64_t)(i >> 2) * 64 + (i & 3)] = (uint8_t)last_index;
            }
        }
    v->brick_label = cog_alloc_array(ctx, nbricks, 1, false, "voxel geometry bricks", &st);
    if (!v->brick_label)
        return st;
    /* Voxels of a brick beyond the grid's end stay 0 and are never read as
     * corners; they must not make a brick look mixed either. */
    for (size_t b = 0; b < nbricks; b++) {
        int64_t bx = (int64_t)(b % (size_t)nb[0]), by = (int64_t)((b / (size_t)nb[0]) % (size_t)nb[1]),
                bz = (int64_t)(b / ((size_t)nb[0] * (size_t)nb[1]));
        const uint8_t *p = v->brick + 64 * b;
        int lab = -1, mixed = 0;
        for (int q = 0; q < 64 && !mixed; q++) {
            int64_t x = 4 * bx + (q & 3), y = 4 * by + ((q >> 2) & 3), z = 4 * bz + (q >> 4);
            if (x >= v->n[0] || y >= v->n[1] || z >= v->n[2])
                continue;
            if (lab < 0)
                lab = p[q];
            else if (p[q] != lab)
                mixed = 1;
        }
        v->brick_label[b] = (uint8_t)(mixed || lab < 0 ? MIXED : lab);
    }
    return COG_OK;
}

static void voxel_free(void *user)
{
    voxel_geom *v = user;
    if (!v)
        return;
    free(v->line_label);
    free(v->vertex_label);
    free(v->block_start);
    free(v->block_lab);
    free(v->uniform);
    free(v->brick);
    free(v->brick_label);
    cog_labelgrid_free(v->owned);
    free(v);
}

cog_status cog_voxel_geometry_create(cog_context *ctx, const cog_labelgrid *grid,
                                     cog_geometry **out)
{
    *out = NULL;
    if (!grid || !grid->labels)
        return cog_fail(ctx, COG_ERR_ARG, "voxel geometry: a label grid is required");
    cog_status st = cog_labelgrid_check(ctx, grid);
    if (st)
        return st;
    if (!grid->label_value || grid->nlabel <= 0)
        return cog_fail(ctx, COG_ERR_ARG,
                        "voxel geometry: the label grid must be analyzed first (no labels summary found)");
    voxel_geom *v = cog_alloc_array(ctx, 1, sizeof *v, true, "voxel geometry", &st);
    if (!v)
        return st;
    v->grid = grid;
    int32_t n[3] = {grid->nx, grid->ny, grid->nz};
    int64_t stride = 1;
    for (int d = 0; d < 3; d++) {
        v->n[d] = n[d];
        v->ncell[d] = n[d] > 1 ? n[d] - 1 : 1;
        v->stride[d] = n[d] > 1 ? stride : 0;
        stride *= n[d];
        v->org[d] = grid->origin[d];
        v->inv[d] = 1.0 / grid->spacing[d];
    }
    for (int q = 0; q < 8; q++)
        v->corner[q] = ((q & 1) ? v->stride[0] : 0) + ((q & 2) ? v->stride[1] : 0) +
                       ((q & 4) ? v->stride[2] : 0);
    st = build_tuples(ctx, v);
    if (!st)
        st = build_blocks(ctx, v);
    if (!st && grid->nlabel < MIXED)
        st = build_bricks(ctx, v);
    cog_geometry *g = NULL;
    if (!st)
        st = cog_geometry_alloc(ctx, &g);
    if (st) {
        voxel_free(v);
        return st;
    }
    v->self = g;
    g->dim = n[2] > 1 ? 3 : 2;
    g->nvalue = 0;
    for (int d = 0; d < 3; d++) {
        g->lo[d] = grid->origin[d];
        g->hi[d] = grid->origin[d] + (n[d] - 1) * grid->spacing[d];
    }
    if (g->dim == 2)
        g->lo[2] = g->hi[2] = 0;
    g->user = v;
    g->region = voxel_region;
    g->face = voxel_face;
    g->line = voxel_line;
    g->vertex = g->dim == 3 ? voxel_vertex : NULL;
    g->test = voxel_test;
    g->labels_in_box = voxel_labels_in_box;
    g->free = voxel_free;
    *out = g;
    return COG_OK;
}

static const voxel_geom *as_voxel(const cog_geometry *g)
{
    return g && g->region == voxel_region ? g->user : NULL;
}

void cog_voxel_geometry_own_grid(cog_geometry *g, cog_labelgrid *grid)
{
    if (g && g->region == voxel_region)
        ((voxel_geom *)g->user)->owned = grid;
}

cog_index cog_voxel_geometry_nline(const cog_geometry *g)
{
    const voxel_geom *v = as_voxel(g);
    return v ? v->nline : 0;
}

cog_index cog_voxel_geometry_nvertex(const cog_geometry *g)
{
    const voxel_geom *v = as_voxel(g);
    return v ? v->nvertex : 0;
}

cog_status cog_voxel_geometry_line_labels(const cog_geometry *g, cog_id line, int32_t labels[3])
{
    const voxel_geom *v = as_voxel(g);
    if (!v || line < 0 || line >= v->nline)
        return COG_ERR_ARG;
    memcpy(labels, v->line_label + 3 * line, 3 * sizeof *labels);
    return COG_OK;
}

cog_status cog_voxel_geometry_vertex_labels(const cog_geometry *g, cog_id vertex,
                                            int32_t labels[4])
{
    const voxel_geom *v = as_voxel(g);
    if (!v || vertex < 0 || vertex >= v->nvertex)
        return COG_ERR_ARG;
    memcpy(labels, v->vertex_label + 4 * vertex, 4 * sizeof *labels);
    return COG_OK;
}
