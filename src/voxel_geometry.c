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
 * crosses are visited in order (3D DDA, ended by wall counts on the
 * lattice); inside one cell each label's weight is a cubic in the segment
 * parameter, so the first change of the winner is the first sign change of
 * the cubic S_winner - S_other, found between the critical points and
 * refined by safeguarded Halley steps. Cells whose corners all carry the
 * current winner are passed without reading their corners: one bit per
 * cell (and one byte per run of 64 cells along x) says so. A cell of two
 * labels (nearly all mixed cells) takes its difference cubic from a table
 * of the monomial coefficients of the +1/-1 interpolant by corner mask,
 * exact for exact inputs, so that exact ties stay ties.
 *
 * The geometry reads the grid's own storage: after cog_labelgrid_analyze
 * a voxel's code is the index of its label, one byte a voxel for up to 256
 * labels (then a cell's 8 corner codes are compared as the bytes of one
 * word), two bytes up to 65,536 labels, int32 values beyond. What it adds
 * is about 0.15 byte a voxel: the bit per cell, the byte per run, the
 * block summary.
 *
 * line and vertex: the default walks (§3.4-3.5) on top of the exact face,
 * named from this grid's tables of label triples and quadruples that occur
 * together in a cell (§3.7); test answers from the same tables.
 *
 * labels_in_box: a per-block summary (8^3 voxels, a sorted list of label
 * indices per block, in the width of the codes) built once in O(voxels); a
 * query takes the lists of blocks inside the box and scans only partial
 * blocks that could add a label.
 */
#include "geometry_private.h"

#include <float.h>
#include <stdlib.h>
#include <string.h>

#define BLOCK 8
/* A run of 64 cells whose code is not known from its run byte. With 256
 * labels it is also the code of the last label: such runs are read cell
 * by cell, which is slower but right. */
#define MIXED 255
/* Largest label count with a dense table of face ids by label index. */
#define DENSE_FACES 128

typedef struct voxel_geom {
    const cog_labelgrid *grid;
    cog_labelgrid *owned;  /* freed with the geometry (pixmaps), or NULL */
    cog_geometry *self;
    int32_t n[3];
    int32_t ncell[3];
    int64_t stride[3];     /* voxel index step along each axis; 0 if the axis has one voxel */
    double org[3], inv[3];
    int64_t corner[8];     /* index offset of each cell corner */
    /* The grid's codes: label indices of width bytes (1, 2), or int32
     * label values (4). A cell is named by the index of its corner 0. */
    int width;
    const void *codes;
    const uint8_t *c8;     /* the codes when width == 1, else NULL */
    size_t nword;          /* words of umask: voxels / 64, rounded up */
    /* Bit s of umask[s >> 6]: the cell whose corner 0 is voxel s has one
     * label at all corners. Lets region and the face walk pass the (many)
     * uniform cells without reading their corners. */
    uint64_t *umask;
    /* With byte codes, per word of umask (64 cells in a row): their one
     * label code if all are uniform, else MIXED. */
    uint8_t *run_code;
    int32_t *face_of;      /* [nlabel^2] face id of two label indices, with byte codes and few labels */
    /* Per corner mask m: the coefficients of the trilinear interpolant of
     * -1 at the corners in m and +1 at the others, in the monomials
     * x^(k&1) y^((k>>1)&1) z^(k>>2), k = 0..7 (integers in [-8, 8]). */
    double sign_coef[256][8];
    /* Line (triple) and vertex (quadruple) tables, label values ascending. */
    cog_index nline, nvertex;
    int32_t *line_label;   /* [3*nline] */
    int32_t *vertex_label; /* [4*nvertex] */
    /* Block summary: the label indices of block b are entries
     * block_base[b >> 6] + block_off[b] .. (the same for b + 1) - 1 of
     * block_lab, ascending, stored in the width of the codes (label
     * indices, also for int32 codes). */
    int32_t nb[3];
    size_t nblock;
    uint64_t *block_base;  /* [nblock / 64 + 1] */
    uint16_t *block_off;   /* [nblock + 1] */
    void *block_lab;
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

static inline int beats(double sl, int32_t l, double sw, int32_t w)
{
    return sl > sw || (sl == sw && l < w);
}

/* Code of voxel s; w (the geometry's width) is a constant where inlined. */
static inline __attribute__((always_inline)) int32_t code_w(const voxel_geom *v, int w, int64_t s)
{
    if (w == 1)
        return v->c8[s];
    if (w == 2)
        return ((const uint16_t *)v->codes)[s];
    return ((const int32_t *)v->codes)[s];
}

static inline int32_t code_at(const voxel_geom *v, int64_t s)
{
    return v->width == 1 ? code_w(v, 1, s) : v->width == 2 ? code_w(v, 2, s) : code_w(v, 4, s);
}

/* A lattice cell c and the grid index of its corner 0. */
typedef struct cellpos {
    int32_t c[3];
    int64_t s0;
} cellpos;

static inline void place(const voxel_geom *v, cellpos *p)
{
    p->s0 = (int64_t)p->c[0] + (int64_t)v->n[0] * ((int64_t)p->c[1] + (int64_t)v->n[1] * p->c[2]);
}

/* 1 and the label code of the cell if all its corners carry one label. */
static inline int uniform_code(const voxel_geom *v, const cellpos *p, int32_t *code)
{
    int64_t s = p->s0;
    if (v->run_code) {
        int cb = v->run_code[s >> 6];
        if (cb != MIXED) {
            *code = cb;
            return 1;
        }
    }
    if (!((v->umask[s >> 6] >> (s & 63)) & 1))
        return 0;
    *code = code_at(v, s);
    return 1;
}

/* Label codes at the 8 corners of the cell. */
static inline void load_codes(const voxel_geom *v, const cellpos *p, int32_t out[8])
{
    for (int q = 0; q < 8; q++)
        out[q] = code_at(v, p->s0 + v->corner[q]);
}

static inline int32_t code_value(const voxel_geom *v, int32_t code)
{
    return v->width < 4 ? v->grid->label_value[code] : code;
}

/* Index of a code among the grid's labels. */
static inline int32_t code_index(const voxel_geom *v, int32_t code)
{
    return v->width < 4 ? code : cog_labelgrid_label_index(v->grid, code);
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

/* Bit q set where byte q of k equals code (< 256): zero bytes of the
 * difference found without carries between bytes, then gathered. */
static inline unsigned byte_mask(uint64_t k, int32_t code)
{
    const uint64_t low7 = 0x7f7f7f7f7f7f7f7fULL;
    uint64_t x = k ^ (0x0101010101010101ULL * (uint64_t)code);
    uint64_t z = ~(((x & low7) + low7) | x | low7);
    return (unsigned)(((z >> 7) * 0x0102040810204080ULL) >> 56);
}

/* The 8 corner codes of the cell whose corner 0 is voxel s as the bytes
 * of one word (byte codes): two adjacent bytes from each of 4 rows. */
static inline uint64_t corner_word(const voxel_geom *v, int64_t s)
{
    const uint8_t *b = v->c8 + s;
    uint64_t w = 0;
    for (int q = 0; q < 8; q++)
        w |= (uint64_t)b[v->corner[q]] << (8 * q);
    return w;
}

/* The labels of corner 0 (l[0]) and of the first corner without it (l[1])
 * with masks of the corners that carry them (m[1] = 0 if there is no
 * other); 1 if the two cover all corners. With byte codes the 8 codes are
 * compared as the bytes of one word. */
static inline int split_two(const voxel_geom *v, const cellpos *p, int32_t l[2], unsigned m[2])
{
    if (v->c8) {
        uint64_t k = corner_word(v, p->s0);
        l[0] = (int32_t)(k & 0xff);
        m[0] = byte_mask(k, l[0]);
        unsigned rest = ~m[0] & 0xffu;
        l[1] = rest ? (int32_t)((k >> (8 * __builtin_ctz(rest))) & 0xff) : l[0];
        m[1] = rest ? byte_mask(k, l[1]) : 0;
        return (m[0] | m[1]) == 0xffu;
    }
    int32_t vals[8];
    load_codes(v, p, vals);
    unsigned e0 = 0, e1 = 0;
    for (int q = 0; q < 8; q++)
        e0 |= (unsigned)(vals[q] == vals[0]) << q;
    unsigned rest = ~e0 & 0xffu;
    l[0] = vals[0];
    l[1] = rest ? vals[__builtin_ctz(rest)] : l[0];
    for (int q = 0; q < 8 && rest; q++)
        e1 |= (unsigned)(vals[q] == l[1]) << q;
    m[0] = e0;
    m[1] = e1;
    return (e0 | e1) == 0xffu;
}

/* The winning code of the cell at local coordinates f. */
static int32_t classify_cell(const voxel_geom *v, const cellpos *p, const double f[3])
{
    double px[2] = {1 - f[0], f[0]}, py[2] = {1 - f[1], f[1]}, pz[2] = {1 - f[2], f[2]};
    int32_t l[2];
    unsigned mk[2];
    if (split_two(v, p, l, mk)) {
        if (!mk[1])
            return l[0];
        /* Each sum in corner order, as in the general case. */
        double s0 = 0, s1 = 0;
        for (int q = 0; q < 8; q++) {
            /* Adding +0 leaves a sum of non-negative terms as it is. */
            double w = px[q & 1] * py[(q >> 1) & 1] * pz[q >> 2], in0 = (double)((mk[0] >> q) & 1);
            s0 += w * in0;
            s1 += w * (1 - in0);
        }
        return beats(s1, l[1], s0, l[0]) ? l[1] : l[0];
    }
    int32_t vals[8], lab[8];
    int slot[8];
    load_codes(v, p, vals);
    int m = cell_labels(vals, lab, slot);
    double s[8] = {0, 0, 0, 0, 0, 0, 0, 0};
    for (int q = 0; q < 8; q++)
        s[slot[q]] += px[q & 1] * py[(q >> 1) & 1] * pz[q >> 2];
    int best = 0;
    for (int r = 1; r < m; r++)
        if (beats(s[r], lab[r], s[best], lab[best]))
            best = r;
    return lab[best];
}

static inline int32_t classify_at(const voxel_geom *v, const cellpos *p, const double f[3])
{
    int32_t code;
    if (uniform_code(v, p, &code))
        return code;
    return classify_cell(v, p, f);
}

static int32_t voxel_region(void *user, cog_node *nnew, const cog_node *nold)
{
    (void)nold;
    const voxel_geom *v = user;
    double u[3], f[3];
    cellpos p;
    to_voxel(v, nnew->x, u);
    locate(v, u, p.c, f);
    place(v, &p);
    nnew->region = code_value(v, classify_at(v, &p, f));
    nnew->hint = p.s0;
    return nnew->region;
}

/* ------------------------------------------------------------------------ */
/* Exact face.                                                               */

typedef struct cubic {
    double c[4];
} cubic;

/* In two halves that do not wait for each other (a shorter chain than
 * Horner's: the root search is a sequence of these). */
static inline double cubic_eval(const cubic *p, double s)
{
    return (p->c[0] + p->c[1] * s) + (s * s) * (p->c[2] + p->c[3] * s);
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

/* d/ds of the cubic. */
static inline double cubic_slope(const cubic *p, double s)
{
    return (p->c[1] + 2 * p->c[2] * s) + (3 * p->c[3]) * (s * s);
}

/* Bernstein coefficients on [0, smax] bound the cubic from below: if all
 * are clearly positive the winner keeps winning (the common case for a
 * boundary cell that the segment only grazes). Inline: most mixed cells
 * end here. */
static inline int keeps_winning(const cubic *d, double smax)
{
    const double third = 1.0 / 3;
    double s2 = smax * smax;
    double a1 = d->c[1] * smax, a2 = d->c[2] * s2, a3 = d->c[3] * s2 * smax;
    double b1 = d->c[0] + a1 * third, b2 = d->c[0] + (2 * a1 + a2) * third, b3 = d->c[0] + a1 + a2 + a3;
    double mag = fabs(d->c[0]) + fabs(a1) + fabs(a2) + fabs(a3);
    double bmin = d->c[0] < b1 ? d->c[0] : b1;
    bmin = b2 < bmin ? b2 : bmin;
    bmin = b3 < bmin ? b3 : bmin;
    return bmin > 1e-13 * mag;
}

/* A Halley step from x, where d = fx, d' = df, d'' = d2 (|c3| the cubic's
 * third coefficient): sets *xn and returns 1 if the result is the root to
 * rounding level. The distance to the root is about the Newton step
 * a = |fx / df| (not the Halley step, which is short wherever d' is, as at
 * a bracket's critical point); Halley converges cubically, the error after
 * the step being about (M^2 + |c3 / d'|) a^3 with M = |d''| / (2 |d'|),
 * d'' bounded on the whole step; or a itself is below eps. */
static inline int halley(double x, double fx, double df, double d2, double c3, double eps,
                         double tiny, double *xn)
{
    double den = df * df - 0.5 * fx * d2;
    int ok = (df != 0) & (den > 0);
    double step = ok ? fx * df / den : 0.0, a = ok ? fabs(fx / df) : 1.0;
    *xn = x - step;
    double ad = fabs(df), k = fabs(d2) + 6 * c3 * a;
    /* 2 (M^2 + c3 / |d'|) a^3 <= tiny, without dividing. */
    return ok & ((a < eps) | ((k * k + 4 * c3 * ad) * a * a * a <= 2 * tiny * ad * ad));
}

/* The first point from xn (the root to rounding level) on in [lo, hi]
 * where d < thr, by steps that double, two points at a time: their
 * evaluations overlap. */
static inline double first_below(const cubic *d, double thr, double xn, double lo, double hi,
                                 double tiny)
{
    xn = xn < lo ? lo : xn;
    for (double h = tiny; xn < hi; xn += 2 * h, h *= 4) {
        double x2 = xn + h;
        int w1 = cubic_eval(d, xn) < thr, w2 = cubic_eval(d, x2) < thr;
        double pick[2] = {x2 < hi ? x2 : hi, xn};
        if (w1 | w2)
            return pick[w1];
    }
    return hi;
}

/* The first s in [lo, hi] where d < thr, given d monotone there, d(lo) =
 * flo >= thr > fhi = d(hi) and d'(lo) = dlo, d''(lo) = d2lo. Halley steps
 * kept inside the bracket (a bisection whenever a step leaves it): the
 * first from lo itself, which needs no evaluation and for a cubic of low
 * curvature (a linear one: exactly) is already the root; then from the
 * false-position estimate on. */
static double refine_root(const cubic *d, double thr, double lo, double hi, double flo,
                          double fhi, double dlo, double d2lo, double smax)
{
    double eps = 1e-13 * (1 + smax), tiny = 1e-16 * (1 + smax);
    double c3 = fabs(d->c[3]), xn;
    if (halley(lo, flo, dlo, d2lo, c3, eps, tiny, &xn) && xn > lo && xn < hi)
        return first_below(d, thr, xn, lo, hi, tiny);
    double x = (lo * fhi - hi * flo) / (fhi - flo);
    x = x > lo && x < hi ? x : 0.5 * (lo + hi);
    for (int it = 0; it < 100 && hi - lo > eps; it++) {
        double fx = cubic_eval(d, x);
        int win = fx < thr;
        lo = win ? lo : x;
        hi = win ? x : hi;
        double df = cubic_slope(d, x), d2 = 6 * d->c[3] * x + 2 * d->c[2];
        if (halley(x, fx, df, d2, c3, eps, tiny, &xn))
            return first_below(d, thr, xn, lo, hi, tiny);
        x = xn > lo && xn < hi ? xn : 0.5 * (lo + hi);
    }
    return hi;
}

/* First s in (0, smax] where label l beats the winner w, given the cubic
 * d = S_w - S_l (w wins at 0) that keeps_winning could not clear. Returns
 * -1 if there is none. */
static double first_change(const cubic *d, int32_t l, int32_t w, double smax)
{
    double s2 = smax * smax;
    double a1 = d->c[1] * smax, a2 = d->c[2] * s2, a3 = d->c[3] * s2 * smax;
    /* l wins where d < 0, and where d == 0 if it is the smaller label:
     * one comparison with a threshold, the least positive double in the
     * second case (nothing lies between it and 0). The comparisons below
     * feed selects, not branches: their outcomes are coin tosses to a
     * predictor. */
    const double thr = DBL_TRUE_MIN * (double)(l < w);
    /* One clear sign of the Bernstein coefficients of the derivative
     * (times smax), a1, a1 + a2, a1 + 2 a2 + 3 a3, means no critical point
     * in the cell: one bracket, and no square root. This is the common
     * case; d(0) is c[0], as cubic_eval has it. */
    double e1 = a1 + a2, e2 = a1 + 2 * a2 + 3 * a3, emag = 1e-12 * (fabs(a1) + fabs(a2) + fabs(a3));
    int monotone = (a1 > emag && e1 > emag && e2 > emag) || (a1 < -emag && e1 < -emag && e2 < -emag);
    if (monotone) {
        double fhi = cubic_eval(d, smax), flo = d->c[0];
        if (!(fhi < thr))
            return -1;
        if (flo < thr)
            return 0;
        return refine_root(d, thr, 0, smax, flo, fhi, d->c[1], 2 * d->c[2], smax);
    }
    double br[4], cp[2];
    int nb = 0;
    br[nb++] = 0;
    int nc = critical_points(d, 0, smax, cp);
    for (int i = 0; i < nc; i++)
        br[nb++] = cp[i];
    br[nb++] = smax;
    /* At a critical point where d is zero to rounding, d touches zero (a
     * double root, where its value is all rounding): there it is taken as
     * an exact tie, which the smaller label wins. */
    double noise = 1e-14 * (fabs(d->c[0]) + fabs(a1) + fabs(a2) + fabs(a3));
    for (int i = 1; i < nb; i++) {
        double hi = br[i], fhi = cubic_eval(d, hi);
        fhi = i < nb - 1 && fabs(fhi) <= noise ? 0.0 : fhi;
        if (!(fhi < thr))
            continue;
        double lo = br[i - 1], flo = cubic_eval(d, lo);
        flo = i > 1 && fabs(flo) <= noise ? 0.0 : flo;
        if (flo < thr)
            return lo;
        return refine_root(d, thr, lo, hi, flo, fhi, cubic_slope(d, lo),
                           6 * d->c[3] * lo + 2 * d->c[2], smax);
    }
    return -1;
}

static int face_between(const voxel_geom *v, int32_t from, int32_t to)
{
    if (v->face_of)
        return v->face_of[(size_t)from * (size_t)v->grid->nlabel + (size_t)to];
    return (int)cog_labelgrid_face_id(v->grid, code_value(v, from), code_value(v, to));
}

/* The bisection fallback for rounding-level disagreements between the walk
 * and region at the ends (§3.6), renamed into this grid's face ids. */
static int face_fallback(const voxel_geom *v, cog_node *nint, const cog_node *n1,
                         const cog_node *n2, int32_t r0)
{
    if (!cog_default_face(v->self, nint, n1, n2))
        return 0;
    nint->face = cog_labelgrid_face_id(v->grid, code_value(v, r0), nint->region);
    return 1;
}

/* The crossing at parameter t from code `from` (the start region r0) into
 * code `to`; the fallback if the grid's table lacks the pair. */
static int face_hit(const voxel_geom *v, cog_node *nint, const cog_node *n1, const cog_node *n2,
                    double t, int32_t from, int32_t to, int64_t hint)
{
    int face = face_between(v, from, to);
    if (face == COG_NONE)
        return face_fallback(v, nint, n1, n2, from);
    /* Every result field, as cog_node_init would clear them; the value
     * storage stays the caller's. */
    double x[3];
    cog_lerp3(n1->x, n2->x, t, x);
    nint->x[0] = x[0];
    nint->x[1] = x[1];
    nint->x[2] = v->n[2] == 1 ? 0.0 : x[2];
    nint->region = code_value(v, to);
    nint->hint = hint;
    nint->face = face;
    nint->line = COG_NONE;
    nint->vertex = COG_NONE;
    return 1;
}

/* Adds to o the cubic in s of the trilinear weight of corner q along the
 * local line: factor (f0[d][bit] + s f1[d][bit]) per axis, where bit 1 is
 * the line a0 + s b0 and bit 0 its complement 1 - a0 - s b0. Indexing
 * rather than choosing keeps the corner loop free of branches. */
static inline void add_corner(cubic *o, int q, double f0[3][2], double f1[3][2])
{
    double p0[3], p1[3];
    for (int d = 0; d < 3; d++) {
        int bit = (q >> d) & 1;
        p0[d] = f0[d][bit];
        p1[d] = f1[d][bit];
    }
    double q0 = p0[0] * p0[1], q1 = p0[0] * p1[1] + p1[0] * p0[1], q2 = p1[0] * p1[1];
    o->c[0] += q0 * p0[2];
    o->c[1] += q0 * p1[2] + q1 * p0[2];
    o->c[2] += q1 * p1[2] + q2 * p0[2];
    o->c[3] += q2 * p1[2];
}

/* A cell of the walk: per axis the index steps of its lower and upper
 * voxel layer, so that corner q lies at k[0][q & 1] + k[1][(q >> 1) & 1] +
 * k[2][q >> 2]; and s, the index of corner 0, for the uniform-cell bits. */
typedef struct walkcell {
    int32_t c[3];
    int64_t k[3][2];
    int64_t s;
} walkcell;

static inline void walk_layers(const voxel_geom *v, walkcell *wc, int d)
{
    wc->k[d][0] = wc->c[d] * v->stride[d];
    wc->k[d][1] = wc->k[d][0] + v->stride[d];
}

static inline void walk_slot(walkcell *wc)
{
    wc->s = wc->k[0][0] + wc->k[1][0] + wc->k[2][0];
}

/* The 8 corner codes of a cell (codes wider than a byte). */
static inline void corner_values(const voxel_geom *v, int w, const walkcell *wc, int32_t out[8])
{
    for (int q = 0; q < 8; q++)
        out[q] = code_w(v, w, wc->k[0][q & 1] + wc->k[1][(q >> 1) & 1] + wc->k[2][q >> 2]);
}

/* A cell with three or more labels, or without the winner w among its
 * two: every label's cubic S_l(s) along the local line g + s du; the
 * first s in [0, smax] where one beats w, ties to the smaller label (s = 0
 * if w does not win at the entry). Returns 0 if w keeps winning. */
static __attribute__((noinline)) int mixed_general(const int32_t vals[8], const double g[3],
                                                   const double du[3], double smax, int32_t w,
                                                   double *s_out, int32_t *to)
{
    double f0[3][2], f1[3][2];
    for (int d = 0; d < 3; d++) {
        f0[d][1] = g[d];
        f1[d][1] = du[d];
        f0[d][0] = 1 - f0[d][1];
        f1[d][0] = -f1[d][1];
    }
    int32_t lab[8];
    int slot[8];
    int m = cell_labels(vals, lab, slot);
    int wp = -1;
    for (int r = 0; r < m; r++)
        if (lab[r] == w)
            wp = r;
    /* The weights sum to 1, so the current winner's cubic follows from the
     * others' and its corners need no products. */
    cubic S[8];
    memset(S, 0, (size_t)m * sizeof *S);
    for (int q = 0; q < 8; q++)
        if (slot[q] != wp)
            add_corner(&S[slot[q]], q, f0, f1);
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
        *s_out = 0;
        *to = lab[wi];
        return 1;
    }
    double best = -1;
    int bi = -1;
    for (int r = 0; r < m; r++) {
        if (r == wi)
            continue;
        cubic dd;
        for (int k = 0; k < 4; k++)
            dd.c[k] = S[wi].c[k] - S[r].c[k];
        double s = keeps_winning(&dd, smax) ? -1 : first_change(&dd, lab[r], w, smax);
        if (s >= 0 && (bi < 0 || s < best || (s == best && lab[r] < lab[bi]))) {
            best = s;
            bi = r;
        }
    }
    if (bi < 0)
        return 0;
    *s_out = best;
    *to = lab[bi];
    return 1;
}

/* Two labels, w and l (l's corners in mask ml): d = S_w - S_l is the
 * trilinear interpolant of +1 at w's corners and -1 at l's, whose monomial
 * coefficients come from a table by the mask; along the local line g +
 * s du it is a cubic in s. The first s in [0, smax] where l wins (d < 0,
 * or d == 0 if l is the smaller label), or -1. */
static inline double two_label_change(const voxel_geom *v, unsigned ml, int32_t l, int32_t w,
                                      const double g[3], const double du[3], double smax)
{
    const double *a = v->sign_coef[ml];
    double fx = g[0], fy = g[1], fz = g[2], dx = du[0], dy = du[1], dz = du[2];
    double kxy = a[3] + a[7] * fz, kxz = a[5] + a[7] * fy, kyz = a[6] + a[7] * fx;
    double gx = a[1] + a[3] * fy + kxz * fz, gy = a[2] + a[6] * fz + kxy * fx;
    double gz = a[4] + a[5] * fx + kyz * fy;
    double dxy = dx * dy;
    cubic dd;
    dd.c[0] = a[0] + a[1] * fx + fy * (a[2] + a[3] * fx) + fz * gz;
    dd.c[1] = gx * dx + gy * dy + gz * dz;
    dd.c[2] = kxy * dxy + (kxz * dx + kyz * dy) * dz;
    dd.c[3] = a[7] * dxy * dz;
    if (dd.c[0] < 0 || (dd.c[0] == 0 && l < w))
        return 0;
    if (keeps_winning(&dd, smax))
        return -1;
    return first_change(&dd, l, w, smax);
}

/* Result of the walk in one mixed cell: the winner w (code) keeps winning
 * up to the cell's exit (0), or loses at local parameter *s to *to (1).
 * With general set every cell takes the general case (for the tests).
 * w8 is the width of the codes, a constant in each copy. */
static inline __attribute__((always_inline)) int
mixed_cell(const voxel_geom *v, int w8, int general, const walkcell *wc,
           const double ua[3], const double du[3], double t, double smax, int32_t w,
           double *s_out, int32_t *to)
{
    /* Local parameter s = t' - t keeps every factor O(1). */
    double g[3];
    for (int d = 0; d < 3; d++)
        g[d] = ua[d] + du[d] * t - wc->c[d];
    int32_t vals[8];
    int32_t l0, l1;
    unsigned m0, m1;
    uint64_t k = 0;
    if (w8 == 1) {
        k = corner_word(v, wc->s);
        l0 = (int32_t)(k & 0xff);
        m0 = byte_mask(k, l0);
        unsigned rest = ~m0 & 0xffu;
        l1 = (int32_t)((k >> (8 * __builtin_ctz(rest | 0x80u))) & 0xff);
        m1 = byte_mask(k, l1);
    } else {
        corner_values(v, w8, wc, vals);
        m0 = 0;
        l0 = vals[0];
        for (int q = 0; q < 8; q++)
            m0 |= (unsigned)(vals[q] == l0) << q;
        unsigned rest = ~m0 & 0xffu;
        l1 = rest ? vals[__builtin_ctz(rest)] : l0;
        m1 = 0;
        for (int q = 0; q < 8; q++)
            m1 |= (unsigned)(vals[q] == l1) << q;
    }
    /* Two labels, one of them w (a mixed cell has a second label, but the
     * masks are kept from reading all corners as one). */
    if (((m0 | m1) == 0xffu) & (m0 != 0xffu) & ((l0 == w) | (l1 == w)) & !general) {
        int li = l0 == w;
        int32_t l = li ? l1 : l0;
        double s = two_label_change(v, li ? m1 : m0, l, w, g, du, smax);
        *s_out = s;
        *to = l;
        return s >= 0;
    }
    if (w8 == 1)
        for (int q = 0; q < 8; q++)
            vals[q] = (int32_t)((k >> (8 * q)) & 0xff);
    return mixed_general(vals, g, du, smax, w, s_out, to);
}

/* The uniform-cell test for the walk: with byte codes all three reads
 * (run byte, cell bit, code) are combined without branches, leaving one
 * branch on uniform or mixed. */
static inline __attribute__((always_inline)) int walk_code(const voxel_geom *v, int w8,
                                                           const walkcell *wc, int32_t *code)
{
    int64_t s = wc->s;
    if (w8 != 1) {
        if (!((v->umask[s >> 6] >> (s & 63)) & 1))
            return 0;
        *code = code_w(v, w8, s);
        return 1;
    }
    int32_t cb = v->run_code[s >> 6];
    int32_t bit = (int32_t)((v->umask[s >> 6] >> (s & 63)) & 1);
    int32_t c = v->c8[s];
    int32_t u = (c & -bit) | (MIXED & (bit - 1)); /* c if the cell is uniform, else MIXED */
    int32_t inb = -(int32_t)(cb != MIXED); /* all ones if the run's cells are one label */
    *code = (cb & inb) | (u & ~inb);
    return *code != MIXED;
}

static inline int64_t grid_index(const voxel_geom *v, const int32_t c[3])
{
    return (int64_t)c[0] + (int64_t)v->n[0] * ((int64_t)c[1] + (int64_t)v->n[1] * c[2]);
}

/* The walk from the start's cell p (local coordinates f) to the end's;
 * w8 (the width of the codes) and general are constants in each copy. */
static inline __attribute__((always_inline)) int
face_walk(const voxel_geom *v, int w8, int general, cog_node *nint, const cog_node *n1,
          const cog_node *n2, const double ua[3], const double ub[3], const double du[3],
          const double f[3], const cellpos *p)
{
    const int32_t *c = p->c;
    /* Per axis: the step direction sg, the number of walls the segment
     * crosses before its end (counted on the lattice, so that the walk ends
     * in the end's cell and never leaves the grid), and the parameter of
     * the next one, tb (at least 3 when none is left, so that an axis with
     * walls left always comes first). Walls are at integer coordinates:
     * the first one's parameter is a product with 1 / du, the following
     * ones lie dt = 1 / |du| further each, so that a step of the walk
     * waits for one addition only. Choices are kept free of branches:
     * which axis comes next is a coin toss to a predictor. */
    walkcell wc;
    int32_t sg[3], cnt[3];
    double tb[3], dt[3];
    for (int d = 0; d < 3; d++) {
        int up = du[d] > 0, down = du[d] < 0;
        /* On a cell wall and moving down: the cell below holds the segment. */
        int32_t ci = c[d] - ((f[d] == 0) & down & (c[d] > 0));
        int32_t fl = (int32_t)ub[d];
        /* Up: the cell below ub's wall if ub lies on one; down: ub's cell. */
        int32_t ce = fl - (up & ((double)fl == ub[d]));
        int32_t k = (up - down) * (ce - ci);
        cnt[d] = k > 0 ? k : 0;
        sg[d] = up - down;
        double rdu = 1 / (du[d] + (double)!(up | down));
        dt[d] = fabs(rdu);
        tb[d] = (((double)ci + (double)up) - ua[d]) * rdu + (double)((cnt[d] - 1) >> 31 & 4);
        wc.c[d] = ci;
        walk_layers(v, &wc, d);
    }
    walk_slot(&wc);
    /* The start's region, exactly as region classifies it, once the work
     * above has overlapped the wait for its cell's data; with byte codes
     * its three reads are made at once. */
    int32_t w;
    if (w8 == 1) {
        int64_t s0 = p->s0;
        int32_t cb = v->run_code[s0 >> 6];
        int32_t bit = (int32_t)((v->umask[s0 >> 6] >> (s0 & 63)) & 1);
        int32_t c0 = v->c8[s0];
        int32_t u = (c0 & -bit) | (MIXED & (bit - 1));
        int32_t inb = -(int32_t)(cb != MIXED);
        w = (cb & inb) | (u & ~inb);
        if (w == MIXED)
            w = classify_cell(v, p, f);
    } else {
        w = classify_at(v, p, f);
    }
    double t = 0;
    for (;;) {
        /* The first axis of the smallest wall parameter. */
        int a1 = tb[1] < tb[0];
        int axis = tb[2] < tb[a1] ? 2 : a1;
        double m = tb[axis];
        double tnext = m < 1 ? m : 1;
        tnext = tnext < t ? t : tnext;
        int32_t code;
        if (walk_code(v, w8, &wc, &code)) {
            /* A uniform cell of another label: the crossing is its wall. */
            if (code != w)
                return face_hit(v, nint, n1, n2, t, w, code, grid_index(v, wc.c));
        } else {
            double s;
            int32_t to;
            if (mixed_cell(v, w8, general, &wc, ua, du, t, tnext - t, w, &s, &to))
                return face_hit(v, nint, n1, n2, t + s, w, to, grid_index(v, wc.c));
        }
        /* Counts, not parameters, end the walk: it cannot leave the grid. */
        if (!cnt[axis])
            break;
        t = tnext;
        wc.c[axis] += sg[axis];
        walk_layers(v, &wc, axis);
        walk_slot(&wc);
        int32_t k = --cnt[axis];
        tb[axis] += dt[axis] + (double)((k - 1) >> 31 & 4);
    }
    /* §3.6: different end regions must give a crossing. */
    cog_node e;
    cog_node_init(&e, n2->x[0], n2->x[1], n2->x[2]);
    if (voxel_region((void *)v, &e, NULL) != code_value(v, w))
        return face_fallback(v, nint, n1, n2, w);
    return 0;
}

static inline __attribute__((always_inline)) int
face_entry(const voxel_geom *v, int general, cog_node *nint, const cog_node *n1,
           const cog_node *n2)
{
    double ua[3], ub[3], du[3], f[3];
    cellpos p;
    to_voxel(v, n1->x, ua);
    to_voxel(v, n2->x, ub);
    for (int d = 0; d < 3; d++) {
        /* An axis without cells contributes +0 everywhere (no -0 from the
         * clamp), so the cell cubics need no case for it. */
        if (v->n[d] == 1)
            ua[d] = ub[d] = 0.0;
        du[d] = ub[d] - ua[d];
    }
    locate(v, ua, p.c, f);
    place(v, &p);
    if (v->width == 2)
        return face_walk(v, 2, general, nint, n1, n2, ua, ub, du, f, &p);
    if (v->width == 4)
        return face_walk(v, 4, general, nint, n1, n2, ua, ub, du, f, &p);
    /* The segment is short next to the grid: start fetching the data of
     * its end cell now, so that its cache misses overlap the start's
     * rather than follow them. */
    int32_t ce[3];
    for (int d = 0; d < 3; d++) {
        ce[d] = (int32_t)ub[d];
        ce[d] = ce[d] > v->ncell[d] - 1 ? v->ncell[d] - 1 : ce[d];
    }
    int64_t se = grid_index(v, ce), s0 = p.s0;
    __builtin_prefetch(v->c8 + se);
    __builtin_prefetch(v->c8 + se + v->corner[6]);
    __builtin_prefetch(v->umask + (se >> 6));
    __builtin_prefetch(v->run_code + (se >> 6));
    __builtin_prefetch(v->c8 + s0 + v->corner[6]);
    __builtin_prefetch(v->umask + (s0 >> 6));
    return face_walk(v, 1, general, nint, n1, n2, ua, ub, du, f, &p);
}

static int voxel_face(void *user, cog_node *nint, const cog_node *n1, const cog_node *n2)
{
    return face_entry(user, 0, nint, n1, n2);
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

/* The bitmap of uniform cells and the tables of label triples and
 * quadruples, in one pass over the cells. */
static inline __attribute__((always_inline)) cog_status build_tuples_w(cog_context *ctx, voxel_geom *v,
                                                                       int w, tuple_set *tri,
                                                                       tuple_set *quad)
{
    cog_status st = COG_OK;
    int32_t last[4] = {0, 0, 0, 0};
    int have_last = 0;
    const int64_t *cn = v->corner;
    for (int32_t k = 0; k < v->ncell[2] && !st; k++) {
        for (int32_t j = 0; j < v->ncell[1] && !st; j++) {
            int64_t base = (int64_t)v->n[0] * ((int64_t)j + (int64_t)v->n[1] * k);
            for (int32_t i = 0; i < v->ncell[0] && !st; i++, base++) {
                /* A uniform stretch of 16 cells (the 4 rows of their
                 * corners all one label) at once. */
                if (v->stride[0] && (i & 15) == 0 && i + 16 < v->n[0]) {
                    uint32_t c0 = (uint32_t)code_w(v, w, base), diff = 0;
                    for (int q = 0; q <= 16; q++)
                        diff |= ((uint32_t)code_w(v, w, base + q) ^ c0) |
                                ((uint32_t)code_w(v, w, base + cn[2] + q) ^ c0) |
                                ((uint32_t)code_w(v, w, base + cn[4] + q) ^ c0) |
                                ((uint32_t)code_w(v, w, base + cn[6] + q) ^ c0);
                    if (!diff) {
                        int off = (int)(base & 63);
                        v->umask[base >> 6] |= 0xffffULL << off;
                        if (off > 48)
                            v->umask[(base >> 6) + 1] |= 0xffffULL >> (64 - off);
                        i += 15;
                        base += 15;
                        continue;
                    }
                }
                int32_t first = code_w(v, w, base);
                int same = 1;
                for (int q = 1; q < 8; q++)
                    same &= code_w(v, w, base + cn[q]) == first;
                if (same) {
                    v->umask[base >> 6] |= 1ULL << (base & 63);
                    continue;
                }
                int32_t vals[8], lab[8];
                int slot[8];
                for (int q = 0; q < 8; q++)
                    vals[q] = code_w(v, w, base + cn[q]);
                int m = cell_labels(vals, lab, slot);
                if (m < 3)
                    continue;
                /* Codes are ordered as their values. */
                sort_i32(lab, m);
                for (int r = 0; r < m; r++)
                    lab[r] = code_value(v, lab[r]);
                /* Neighbouring cells usually repeat the same label set. */
                if (have_last && m <= 4 && !memcmp(last, lab, (size_t)m * sizeof *lab) &&
                    (m == 4 || last[3] == INT32_MIN))
                    continue;
                for (int a = 0; a < m && !st; a++)
                    for (int b = a + 1; b < m && !st; b++)
                        for (int d = b + 1; d < m && !st; d++) {
                            int32_t key[4] = {lab[a], lab[b], lab[d], INT32_MIN};
                            st = tuple_insert(ctx, tri, key);
                            for (int e = d + 1; e < m && !st; e++) {
                                int32_t k4[4] = {lab[a], lab[b], lab[d], lab[e]};
                                st = tuple_insert(ctx, quad, k4);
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
    return st;
}

static cog_status build_tuples(cog_context *ctx, voxel_geom *v)
{
    tuple_set tri = {0}, quad = {0};
    cog_status st = COG_OK;
    v->umask = cog_alloc_array(ctx, v->nword, sizeof *v->umask, true, "voxel geometry cell bitmap", &st);
    if (!v->umask)
        return st;
    cog_advise_huge(v->umask, v->nword * sizeof *v->umask);
    st = v->width == 1   ? build_tuples_w(ctx, v, 1, &tri, &quad)
         : v->width == 2 ? build_tuples_w(ctx, v, 2, &tri, &quad)
                         : build_tuples_w(ctx, v, 4, &tri, &quad);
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

static inline size_t block_entry(const voxel_geom *v, size_t b)
{
    return (size_t)v->block_base[b >> 6] + v->block_off[b];
}

static inline int32_t block_label(const voxel_geom *v, size_t e)
{
    if (v->width == 1)
        return ((const uint8_t *)v->block_lab)[e];
    if (v->width == 2)
        return ((const uint16_t *)v->block_lab)[e];
    return ((const int32_t *)v->block_lab)[e];
}

static int cmp_i32(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

/* Label indices of the voxels x0..x1 (inclusive) of one block into list
 * (ascending, each once); returns their number. stamp[nlabel] marks the
 * labels seen in block b (wider codes). */
static int block_labels(const voxel_geom *v, const int32_t x0[3], const int32_t x1[3], int32_t *stamp,
                        int32_t b, int32_t *list)
{
    const cog_labelgrid *g = v->grid;
    size_t len = (size_t)(x1[0] - x0[0] + 1);
    int m = 0;
    if (v->width == 1) {
        uint64_t seen[4] = {0, 0, 0, 0};
        for (int32_t z = x0[2]; z <= x1[2]; z++)
            for (int32_t y = x0[1]; y <= x1[1]; y++) {
                const uint8_t *row = v->c8 + (size_t)g->nx * (y + (size_t)g->ny * z) + x0[0];
                if (len == 8) {
                    uint64_t word;
                    memcpy(&word, row, 8);
                    if (byte_mask(word, row[0]) == 0xffu) {
                        seen[row[0] >> 6] |= 1ULL << (row[0] & 63);
                        continue;
                    }
                }
                for (size_t x = 0; x < len; x++)
                    seen[row[x] >> 6] |= 1ULL << (row[x] & 63);
            }
        for (int w = 0; w < 4; w++)
            for (uint64_t bits = seen[w]; bits; bits &= bits - 1)
                list[m++] = 64 * w + __builtin_ctzll(bits);
        return m;
    }
    int32_t last_code = 0, last_index = -1;
    for (int32_t z = x0[2]; z <= x1[2]; z++)
        for (int32_t y = x0[1]; y <= x1[1]; y++) {
            size_t row = (size_t)g->nx * (y + (size_t)g->ny * z) + x0[0];
            for (size_t x = 0; x < len; x++) {
                int32_t c = code_at(v, (int64_t)(row + x));
                if (c != last_code || last_index < 0) {
                    last_code = c;
                    last_index = code_index(v, c);
                }
                if (last_index >= 0 && stamp[last_index] != b) {
                    stamp[last_index] = b;
                    list[m++] = last_index;
                }
            }
        }
    if (m > 1)
        qsort(list, (size_t)m, sizeof *list, cmp_i32);
    return m;
}

/* Voxel range of block (bx, by, bz). */
static void block_range(const voxel_geom *v, int32_t bx, int32_t by, int32_t bz, int32_t x0[3], int32_t x1[3])
{
    int32_t bc[3] = {bx, by, bz};
    for (int d = 0; d < 3; d++) {
        x0[d] = bc[d] * BLOCK;
        x1[d] = x0[d] + BLOCK - 1 < v->n[d] - 1 ? x0[d] + BLOCK - 1 : v->n[d] - 1;
    }
}

static cog_status build_blocks(cog_context *ctx, voxel_geom *v)
{
    const cog_labelgrid *g = v->grid;
    cog_status st;
    v->nblock = 1;
    for (int d = 0; d < 3; d++) {
        v->nb[d] = (v->n[d] + BLOCK - 1) / BLOCK;
        v->nblock *= (size_t)v->nb[d];
    }
    v->block_base = cog_alloc_array(ctx, v->nblock / 64 + 1, sizeof *v->block_base, false,
                                    "voxel geometry block summary", &st);
    v->block_off = v->block_base ? cog_alloc_array(ctx, v->nblock + 1, sizeof *v->block_off, false,
                                                   "voxel geometry block summary", &st)
                                 : NULL;
    if (!v->block_off)
        return st;
    int32_t *stamp = NULL;
    if (v->width > 1) {
        stamp = cog_alloc_array(ctx, (size_t)g->nlabel, sizeof *stamp, false, "voxel geometry block summary",
                                &st);
        if (!stamp)
            return st;
        for (int32_t i = 0; i < g->nlabel; i++)
            stamp[i] = -1;
    }
    size_t cap = 0, used = 0, b = 0;
    int32_t list[BLOCK * BLOCK * BLOCK];
    for (int32_t bz = 0; bz < v->nb[2]; bz++)
        for (int32_t by = 0; by < v->nb[1]; by++)
            for (int32_t bx = 0; bx < v->nb[0]; bx++, b++) {
                if ((b & 63) == 0)
                    v->block_base[b >> 6] = used;
                v->block_off[b] = (uint16_t)(used - v->block_base[b >> 6]);
                int32_t x0[3], x1[3];
                block_range(v, bx, by, bz, x0, x1);
                int m = block_labels(v, x0, x1, stamp, (int32_t)b, list);
                st = cog_grow(ctx, &v->block_lab, &cap, used + (size_t)m, (size_t)v->width,
                              "voxel geometry block summary");
                if (st) {
                    free(stamp);
                    return st;
                }
                for (int q = 0; q < m; q++, used++) {
                    if (v->width == 1)
                        ((uint8_t *)v->block_lab)[used] = (uint8_t)list[q];
                    else if (v->width == 2)
                        ((uint16_t *)v->block_lab)[used] = (uint16_t)list[q];
                    else
                        ((int32_t *)v->block_lab)[used] = list[q];
                }
            }
    if ((b & 63) == 0)
        v->block_base[b >> 6] = used;
    v->block_off[b] = (uint16_t)(used - v->block_base[b >> 6]);
    free(stamp);
    return COG_OK;
}

/* Labels of the voxels x0..x1 (inclusive) set in bits; returns the number
 * of bits newly set. */
static int32_t scan_voxels(const voxel_geom *v, const int32_t x0[3], const int32_t x1[3], uint64_t *bits)
{
    const cog_labelgrid *g = v->grid;
    int32_t added = 0, last_code = 0, last_index = -1;
    for (int32_t z = x0[2]; z <= x1[2]; z++)
        for (int32_t y = x0[1]; y <= x1[1]; y++) {
            int64_t row = (int64_t)g->nx * (y + (int64_t)g->ny * z);
            for (int32_t x = x0[0]; x <= x1[0]; x++) {
                int32_t c = code_at(v, row + x);
                if (c == last_code && last_index >= 0)
                    continue;
                last_code = c;
                last_index = code_index(v, c);
                if (last_index < 0)
                    continue;
                uint64_t m = 1ULL << (last_index & 63);
                added += !(bits[last_index >> 6] & m);
                bits[last_index >> 6] |= m;
            }
        }
    return added;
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
                    int32_t x0[3], x1[3];
                    block_range(v, bx, by, bz, x0, x1);
                    int whole = 1;
                    for (int d = 0; d < 3; d++) {
                        int32_t s = x0[d], e = x1[d];
                        x0[d] = s > a[d] ? s : a[d];
                        x1[d] = e < b[d] ? e : b[d];
                        whole &= x0[d] == s && x1[d] == e;
                    }
                    if (whole != (pass == 0))
                        continue;
                    size_t bi = (size_t)bx + (size_t)v->nb[0] * ((size_t)by + (size_t)v->nb[1] * bz);
                    size_t s0 = block_entry(v, bi), s1 = block_entry(v, bi + 1);
                    int news = 0;
                    for (size_t s = s0; s < s1; s++) {
                        int32_t li = block_label(v, s);
                        news |= !((bits[li >> 6] >> (li & 63)) & 1);
                    }
                    if (!news)
                        continue;
                    if (whole) {
                        for (size_t s = s0; s < s1; s++) {
                            int32_t li = block_label(v, s);
                            uint64_t m = 1ULL << (li & 63);
                            if (!(bits[li >> 6] & m)) {
                                bits[li >> 6] |= m;
                                found++;
                            }
                        }
                        continue;
                    }
                    found += scan_voxels(v, x0, x1, bits);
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

/* Per word of the cell bitmap (64 cells in a row), the code of its cells
 * if all are uniform: adjacent cells of a row share the corners of their
 * common side, so they are all of one label; the bit of a row's last voxel
 * (no cell) is clear, so a word of ones never spans two rows. */
static cog_status build_run_codes(cog_context *ctx, voxel_geom *v)
{
    cog_status st;
    v->run_code = cog_alloc_array(ctx, v->nword, 1, false, "voxel geometry cell runs", &st);
    if (!v->run_code)
        return st;
    for (size_t b = 0; b < v->nword; b++)
        v->run_code[b] = v->umask[b] == ~0ULL ? v->c8[64 * b] : (uint8_t)MIXED;
    return COG_OK;
}

/* Face ids by pairs of label indices. */
static cog_status build_face_table(cog_context *ctx, voxel_geom *v)
{
    const cog_labelgrid *g = v->grid;
    size_t n = (size_t)g->nlabel;
    cog_status st;
    v->face_of = cog_alloc_array(ctx, n * n, sizeof *v->face_of, false, "voxel geometry face table",
                                 &st);
    if (!v->face_of)
        return st;
    for (size_t i = 0; i < n * n; i++)
        v->face_of[i] = COG_NONE;
    for (int32_t f = 0; f < g->nface; f++) {
        size_t a = (size_t)cog_labelgrid_label_index(g, g->face_label[2 * f]);
        size_t b = (size_t)cog_labelgrid_label_index(g, g->face_label[2 * f + 1]);
        v->face_of[a * n + b] = v->face_of[b * n + a] = f;
    }
    return COG_OK;
}

/* Moebius inversion on the cube: the coefficient of monomial k is the
 * alternating sum of the corner values at the subsets q of k. */
static void build_sign_coef(voxel_geom *v)
{
    for (int m = 0; m < 256; m++)
        for (int k = 0; k < 8; k++) {
            int sum = 0;
            for (int q = 0; q < 8; q++) {
                if ((q & k) != q)
                    continue;
                int val = (m >> q) & 1 ? -1 : 1;
                sum += __builtin_parity((unsigned)(k ^ q)) ? -val : val;
            }
            v->sign_coef[m][k] = sum;
        }
}

static void voxel_free(void *user)
{
    voxel_geom *v = user;
    if (!v)
        return;
    free(v->line_label);
    free(v->vertex_label);
    free(v->block_base);
    free(v->block_off);
    free(v->block_lab);
    free(v->umask);
    free(v->run_code);
    free(v->face_of);
    cog_labelgrid_free(v->owned);
    free(v);
}

/* Bytes of the summaries of a grid of nvox voxels in nblock blocks whose
 * codes are w bytes wide, with about one label a block. */
static size_t summary_bytes(size_t nvox, size_t nblock, int w)
{
    size_t nword = nvox / 64 + 1;
    return nword * (sizeof(uint64_t) + (w == 1)) + (nblock + 1) * (sizeof(uint16_t) + (size_t)w) +
           (nblock / 64 + 1) * sizeof(uint64_t) + sizeof(voxel_geom);
}

size_t cog_labelgrid_estimate_bytes(int64_t nx, int64_t ny, int64_t nz, cog_sample_type t)
{
    if (nx <= 0 || ny <= 0 || nz <= 0)
        return 0;
    uint64_t n;
    if (__builtin_mul_overflow((uint64_t)nx, (uint64_t)ny, &n) || __builtin_mul_overflow(n, (uint64_t)nz, &n) ||
        n > (uint64_t)SIZE_MAX / 8)
        return SIZE_MAX;
    size_t w = t == COG_SAMPLE_U8 || t == COG_SAMPLE_I8 ? 1 : t == COG_SAMPLE_U16 || t == COG_SAMPLE_I16 ? 2 : 4;
    size_t nblock = (size_t)(((uint64_t)nx + BLOCK - 1) / BLOCK * (((uint64_t)ny + BLOCK - 1) / BLOCK) *
                             (((uint64_t)nz + BLOCK - 1) / BLOCK));
    /* While read: the codes of the sample type; then the indices (one byte
     * for at most 256 labels) and the geometry's summaries. */
    size_t reading = (size_t)n * w, meshing = (size_t)n + summary_bytes((size_t)n, nblock, 1);
    /* And the label summary and tables, a few kilobytes for a few labels. */
    return (reading > meshing ? reading : meshing) + ((size_t)1 << 16);
}

size_t cog_voxel_geometry_bytes(const cog_geometry *g)
{
    const voxel_geom *v = g && g->free == voxel_free ? g->user : NULL;
    if (!v)
        return 0;
    size_t entries = block_entry(v, v->nblock);
    return v->nword * (sizeof *v->umask + (v->run_code ? 1 : 0)) +
           (v->nblock + 1) * sizeof *v->block_off + (v->nblock / 64 + 1) * sizeof *v->block_base +
           entries * (size_t)v->width + 4 * (size_t)v->nline * 3 + 4 * (size_t)v->nvertex * 4 +
           (v->face_of ? (size_t)v->grid->nlabel * (size_t)v->grid->nlabel * sizeof *v->face_of : 0) +
           sizeof *v;
}

cog_status cog_voxel_geometry_create(cog_context *ctx, const cog_labelgrid *grid,
                                     cog_geometry **out)
{
    *out = NULL;
    if (!grid || !grid->codes)
        return cog_fail(ctx, COG_ERR_ARG, "voxel geometry: a label grid is required");
    cog_status st = cog_labelgrid_check(ctx, grid);
    if (st)
        return st;
    if (!grid->label_value || grid->nlabel <= 0 || (grid->code_bytes < 4) != (grid->indexed != 0))
        return cog_fail(ctx, COG_ERR_ARG,
                        "voxel geometry: the label grid must be analyzed first (no labels summary found)");
    voxel_geom *v = cog_alloc_array(ctx, 1, sizeof *v, true, "voxel geometry", &st);
    if (!v)
        return st;
    v->grid = grid;
    v->width = grid->code_bytes;
    v->codes = grid->codes;
    v->c8 = v->width == 1 ? grid->codes : NULL;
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
    v->nword = cog_labelgrid_voxels(grid) / 64 + 1;
    for (int q = 0; q < 8; q++)
        v->corner[q] = ((q & 1) ? v->stride[0] : 0) + ((q & 2) ? v->stride[1] : 0) +
                       ((q & 4) ? v->stride[2] : 0);
    build_sign_coef(v);
    st = build_tuples(ctx, v);
    if (!st && v->width == 1)
        st = build_run_codes(ctx, v);
    if (!st)
        st = build_blocks(ctx, v);
    if (!st && v->width == 1 && grid->nlabel <= DENSE_FACES)
        st = build_face_table(ctx, v);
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

/* The exact face with the general per-cell search in every cell, the
 * reference against which the tests check the two-label case. Not part
 * of the interface; declared here and in the tests. */
int cog_voxel_geometry_face_general(const cog_geometry *g, cog_node *nint, const cog_node *n1,
                                    const cog_node *n2);

int cog_voxel_geometry_face_general(const cog_geometry *g, cog_node *nint, const cog_node *n1,
                                    const cog_node *n2)
{
    const voxel_geom *v = as_voxel(g);
    return v ? face_entry(v, 1, nint, n1, n2) : 0;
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
