/*
 * predicates.c: orient2d, incircle, orient3d and insphere with exact signs,
 * and their symbolically perturbed forms, for the Delaunay step of
 * Schmelzer §7.3 (octree points are cospherical by construction, so exact
 * ties are the normal case).
 *
 * Method (after Shewchuk, "Adaptive precision floating-point arithmetic and
 * fast robust geometric predicates"), in stages that stop at the first
 * certain answer:
 *  1. the determinant in doubles with a bound on its rounding error from
 *     the permanent of the same expression (inline, predicates_private.h);
 *  2. if the coordinate differences are exact small integers (lattice
 *     points), the same expression in doubles, or in 128-bit integers, is
 *     exact;
 *  3. the determinant in double-double arithmetic on the exact differences,
 *     with a bound of order 2^-100 times the permanent: nearly cospherical
 *     or coplanar points, which defeat stage 1, end here;
 *  4. in-sphere only: if the coordinates lie on one binary grid of at most
 *     2^60 steps (physical coordinates of a lattice or of shifted nodes
 *     mostly do), the determinant in fixed-width integers of 320 bits,
 *     exact and about ten times faster than expansions on exact ties;
 *  5. exact floating-point expansions (sums of non-overlapping doubles built
 *     with error-free two-sum and two-product), on the translated points if
 *     their differences are exact, else first the expansion of the rounded
 *     differences with a second bound, and last the raw coordinates.
 * Only exact ties and constructed cases get to stages 4 and 5.
 *
 * The perturbation for ties treats the lifted point (p, |p|^2 + eps_i) with
 * eps_i infinitesimal and growing with the index i. The in-sphere
 * determinant is linear in each lift, so on a tie its perturbed sign is the
 * sign of the cofactor of the largest-index point whose cofactor is non-zero,
 * and each cofactor is an orientation of the other points.
 *
 * Products are split with Dekker's method (no fused multiply-add); the build
 * uses -ffp-contract=off so that every product is rounded by itself.
 */
#include "predicates_private.h"

#include <limits.h>
#include <math.h>
#include <stdbool.h>
#include <string.h>

#define EPS 0x1p-53
#define SPLITTER 134217729.0 /* 2^27 + 1 */

/* Second stage: the determinant of the rounded differences, evaluated
 * exactly, is within this factor of the permanent of the true one. */
static const double o3d_bound_b = (3.0 + 28.0 * EPS) * EPS;
static const double isp_bound_b = (5.0 + 72.0 * EPS) * EPS;

__extension__ typedef __int128 i128;
__extension__ typedef unsigned __int128 u128;

/* ------------------------------------------------------------------------ */
/* Error-free transformations and expansion arithmetic. An expansion is an  */
/* array of non-overlapping doubles in increasing magnitude without zeros; */
/* length 0 is the value zero, and the sign is that of the last component. */

static inline void two_sum(double a, double b, double *x, double *y)
{
    double s = a + b;
    double bv = s - a;
    double av = s - bv;
    *x = s;
    *y = (a - av) + (b - bv);
}

static inline void two_diff(double a, double b, double *x, double *y)
{
    double s = a - b;
    double bv = a - s;
    double av = s + bv;
    *x = s;
    *y = (a - av) + (bv - b);
}

static inline void split(double a, double *hi, double *lo)
{
    double c = SPLITTER * a;
    double big = c - a;
    *hi = c - big;
    *lo = a - *hi;
}

static inline void two_prod(double a, double b, double *x, double *y)
{
    double p = a * b;
    double ahi, alo, bhi, blo;
    split(a, &ahi, &alo);
    split(b, &bhi, &blo);
    double e1 = p - ahi * bhi;
    double e2 = e1 - alo * bhi;
    double e3 = e2 - ahi * blo;
    *x = p;
    *y = alo * blo - e3;
}

/* ------------------------------------------------------------------------ */
/* Double-double numbers (hi + lo, |lo| <= ulp(hi)/2): about 106 bits, for */
/* the stage between the double filter and the expansions. With u = 2^-53, */
/* the sum below has a relative error of at most 3u^2 + 13u^3 and the     */
/* product at most 7u^2 (Joldes, Muller, Popescu, "Tight and rigorous error */
/* bounds for basic building blocks of double-word arithmetic", 2017); both */
/* are taken as 8u^2 here.                                                  */

typedef struct ddn {
    double hi, lo;
} ddn;

static inline ddn fast_two_sum(double a, double b)
{
    double s = a + b;
    ddn r = {s, b - (s - a)};
    return r;
}

static inline ddn dd_add(ddn x, ddn y)
{
    double sh, sl, th, tl;
    two_sum(x.hi, y.hi, &sh, &sl);
    two_sum(x.lo, y.lo, &th, &tl);
    ddn v = fast_two_sum(sh, sl + th);
    return fast_two_sum(v.hi, tl + v.lo);
}

static inline ddn dd_neg(ddn x)
{
    ddn r = {-x.hi, -x.lo};
    return r;
}

static inline ddn dd_mul(ddn x, ddn y)
{
    double ph, pl;
    two_prod(x.hi, y.hi, &ph, &pl);
    double t = x.hi * y.lo + x.lo * y.hi;
    return fast_two_sum(ph, pl + t);
}

/* x_p y_q - x_q y_p */
static inline ddn dd_minor(const ddn *p, const ddn *q)
{
    return dd_add(dd_mul(p[0], q[1]), dd_neg(dd_mul(q[0], p[1])));
}

/* a*b as an expansion of at most 2 components. */
static inline int prod2(double a, double b, double *h)
{
    double x, y;
    int n = 0;
    two_prod(a, b, &x, &y);
    if (y != 0.0)
        h[n++] = y;
    if (x != 0.0)
        h[n++] = x;
    return n;
}

/* h = e + f; h must not alias e or f; at most elen + flen components. */
static int esum(int elen, const double *e, int flen, const double *f, double *h)
{
    int i = 0, j = 0, k = 0;
    while (i < elen && j < flen) {
        if (fabs(e[i]) <= fabs(f[j]))
            h[k++] = e[i++];
        else
            h[k++] = f[j++];
    }
    while (i < elen)
        h[k++] = e[i++];
    while (j < flen)
        h[k++] = f[j++];
    if (k < 2)
        return k;
    double q = h[0];
    int n = 0;
    for (int m = 1; m < k; m++) {
        double s, t;
        two_sum(q, h[m], &s, &t);
        if (t != 0.0)
            h[n++] = t;
        q = s;
    }
    if (q != 0.0)
        h[n++] = q;
    return n;
}

/* h = e * b; at most 2 * elen components. */
static int escale(int elen, const double *e, double b, double *h)
{
    if (elen == 0 || b == 0.0)
        return 0;
    double q, t;
    int n = 0;
    two_prod(e[0], b, &q, &t);
    if (t != 0.0)
        h[n++] = t;
    for (int i = 1; i < elen; i++) {
        double p1, p0, s;
        two_prod(e[i], b, &p1, &p0);
        two_sum(q, p0, &s, &t);
        if (t != 0.0)
            h[n++] = t;
        two_sum(p1, s, &q, &t);
        if (t != 0.0)
            h[n++] = t;
    }
    if (q != 0.0)
        h[n++] = q;
    return n;
}

static inline void eneg(int n, double *e)
{
    for (int i = 0; i < n; i++)
        e[i] = -e[i];
}

static inline int esign(int n, const double *e)
{
    return n == 0 ? 0 : (e[n - 1] > 0.0 ? 1 : -1);
}

/* acc (in *a, length *n) += e * f, where f is a short expansion. *a and *b
 * are swapped buffers large enough for the result; s holds 2*elen. */
static void eaddmul(double **a, double **b, int *n, int elen, const double *e, int flen,
                    const double *f, double *s)
{
    for (int j = 0; j < flen; j++) {
        int m = escale(elen, e, f[j], s);
        *n = esum(*n, *a, m, s, *b);
        double *t = *a;
        *a = *b;
        *b = t;
    }
}

/* p_x q_y - q_x p_y: at most 4 components. */
static int minor2(const double *p, const double *q, double *h)
{
    double e[2], f[2];
    int ne = prod2(p[0], q[1], e);
    int nf = prod2(-q[0], p[1], f);
    return esum(ne, e, nf, f, h);
}

/* x^2 + y^2 (+ z^2 if dim 3): at most 6 components. */
static int lift(const double *p, int dim, double *h)
{
    double x[2], y[2], z[2], t[4];
    int nx = prod2(p[0], p[0], x);
    int ny = prod2(p[1], p[1], y);
    if (dim == 2)
        return esum(nx, x, ny, y, h);
    int nt = esum(nx, x, ny, y, t);
    int nz = prod2(p[2], p[2], z);
    return esum(nt, t, nz, z, h);
}

/* u + v - w of three expansions of length <= 4 (a 3x3 determinant with a
 * column of ones): at most 12 components. */
static int sum3(int nu, const double *u, int nv, const double *v, int nw, const double *w,
                double *h)
{
    double t[8], mw[4] = {0.0, 0.0, 0.0, 0.0};
    int nt = esum(nu, u, nv, v, t);
    for (int i = 0; i < nw; i++)
        mw[i] = -w[i];
    return esum(nt, t, nw, mw, h);
}

/* p_z m(q,r) - q_z m(p,r) + r_z m(p,q) for minors of length <= 12 (raw) or
 * <= 4 (translated): at most 6 * len components. */
static int zcombine(double pz, int nqr, const double *qr, double qz, int npr, const double *pr,
                    double rz, int npq, const double *pq, double *h)
{
    double a[24], b[24], c[24], t[48];
    int na = escale(nqr, qr, pz, a);
    int nb = escale(npr, pr, -qz, b);
    int nc = escale(npq, pq, rz, c);
    int nt = esum(na, a, nb, b, t);
    return esum(nt, t, nc, c, h);
}

/* ------------------------------------------------------------------------ */
/* Exact evaluations.                                                       */

/* orient2d of translated points: det(a', b'). */
static int orient2d_exact_tr(const double *a, const double *b)
{
    double m[4];
    return esign(minor2(a, b, m), m);
}

static int orient2d_exact_raw(const double *a, const double *b, const double *c)
{
    double ab[4], bc[4], ca[4], t[8], h[12];
    int nab = minor2(a, b, ab), nbc = minor2(b, c, bc), nca = minor2(c, a, ca);
    int nt = esum(nab, ab, nbc, bc, t);
    int nh = esum(nt, t, nca, ca, h);
    return esign(nh, h);
}

/* det3 of the translated points a', b', c' (rows x y z). */
static int det3_tr(const double *a, const double *b, const double *c, double *h)
{
    double ab[4], ac[4], bc[4];
    int nab = minor2(a, b, ab), nac = minor2(a, c, ac), nbc = minor2(b, c, bc);
    return zcombine(a[2], nbc, bc, b[2], nac, ac, c[2], nab, ab, h);
}

int cog_orient3d_exact_raw(const double *a, const double *b, const double *c, const double *d)
{
    double ab[4], ac[4], ad[4], bc[4], bd[4], cd[4];
    int nab = minor2(a, b, ab), nac = minor2(a, c, ac), nad = minor2(a, d, ad);
    int nbc = minor2(b, c, bc), nbd = minor2(b, d, bd), ncd = minor2(c, d, cd);
    /* T(p,q,r) = m(p,q) + m(q,r) - m(p,r), the (x, y, 1) minors. */
    double tbcd[12], tacd[12], tabd[12], tabc[12];
    int n1 = sum3(nbc, bc, ncd, cd, nbd, bd, tbcd);
    int n2 = sum3(nac, ac, ncd, cd, nad, ad, tacd);
    int n3 = sum3(nab, ab, nbd, bd, nad, ad, tabd);
    int n4 = sum3(nab, ab, nbc, bc, nac, ac, tabc);
    /* D4 = a_z T(bcd) - b_z T(acd) + c_z T(abd) - d_z T(abc); orient = -D4. */
    double x[24], y[24], s[48], u[24], v[72], h[96];
    int nx = escale(n1, tbcd, a[2], x);
    int ny = escale(n2, tacd, -b[2], y);
    int ns = esum(nx, x, ny, y, s);
    int nu = escale(n3, tabd, c[2], u);
    int nv = esum(ns, s, nu, u, v);
    nx = escale(n4, tabc, -d[2], x);
    int nh = esum(nv, v, nx, x, h);
    return -esign(nh, h);
}

/* incircle of translated points (d at the origin): det of rows (x, y, l). */
static int incircle_exact_tr(const double *a, const double *b, const double *c)
{
    double ab[4], ac[4], bc[4], la[4], lb[4], lc[4];
    int nab = minor2(a, b, ab), nac = minor2(a, c, ac), nbc = minor2(b, c, bc);
    int nla = lift(a, 2, la), nlb = lift(b, 2, lb), nlc = lift(c, 2, lc);
    eneg(nac, ac);
    double buf1[96], buf2[96], s[8];
    double *pa = buf1, *pb = buf2;
    int n = 0;
    eaddmul(&pa, &pb, &n, nbc, bc, nla, la, s);
    eaddmul(&pa, &pb, &n, nac, ac, nlb, lb, s);
    eaddmul(&pa, &pb, &n, nab, ab, nlc, lc, s);
    return esign(n, pa);
}

int cog_incircle_exact_raw(const double *a, const double *b, const double *c, const double *d)
{
    double ab[4], ac[4], ad[4], bc[4], bd[4], cd[4];
    int nab = minor2(a, b, ab), nac = minor2(a, c, ac), nad = minor2(a, d, ad);
    int nbc = minor2(b, c, bc), nbd = minor2(b, d, bd), ncd = minor2(c, d, cd);
    double t[4][12];
    int nt[4];
    nt[0] = sum3(nbc, bc, ncd, cd, nbd, bd, t[0]); /* D3(b,c,d) */
    nt[1] = sum3(nac, ac, ncd, cd, nad, ad, t[1]); /* D3(a,c,d) */
    nt[2] = sum3(nab, ab, nbd, bd, nad, ad, t[2]); /* D3(a,b,d) */
    nt[3] = sum3(nab, ab, nbc, bc, nac, ac, t[3]); /* D3(a,b,c) */
    const double *p[4] = {a, b, c, d};
    double buf1[384], buf2[384], s[24];
    double *pa = buf1, *pb = buf2;
    int n = 0;
    for (int i = 0; i < 4; i++) {
        double l[4];
        int nl = lift(p[i], 2, l);
        if (i & 1)
            eneg(nl, l);
        eaddmul(&pa, &pb, &n, nt[i], t[i], nl, l, s);
    }
    return esign(n, pa);
}

/* insphere of translated points (e at the origin):
 * l_a det3(bcd) - l_b det3(acd) + l_c det3(abd) - l_d det3(abc). */
static int insphere_exact_tr(const double *a, const double *b, const double *c, const double *d,
                             double *estimate)
{
    double ab[4], ac[4], ad[4], bc[4], bd[4], cd[4];
    int nab = minor2(a, b, ab), nac = minor2(a, c, ac), nad = minor2(a, d, ad);
    int nbc = minor2(b, c, bc), nbd = minor2(b, d, bd), ncd = minor2(c, d, cd);
    double t[4][24];
    int nt[4];
    nt[0] = zcombine(b[2], ncd, cd, c[2], nbd, bd, d[2], nbc, bc, t[0]);
    nt[1] = zcombine(a[2], ncd, cd, c[2], nad, ad, d[2], nac, ac, t[1]);
    nt[2] = zcombine(a[2], nbd, bd, b[2], nad, ad, d[2], nab, ab, t[2]);
    nt[3] = zcombine(a[2], nbc, bc, b[2], nac, ac, c[2], nab, ab, t[3]);
    const double *p[4] = {a, b, c, d};
    double buf1[1152], buf2[1152], s[48];
    double *pa = buf1, *pb = buf2;
    int n = 0;
    for (int i = 0; i < 4; i++) {
        double l[6];
        int nl = lift(p[i], 3, l);
        if (i & 1)
            eneg(nl, l);
        eaddmul(&pa, &pb, &n, nt[i], t[i], nl, l, s);
    }
    double sum = 0.0;
    for (int i = 0; i < n; i++)
        sum += pa[i];
    *estimate = sum;
    return esign(n, pa);
}

/* Differences that are integers of magnitude at most lim. Below 2^16
 * (orient3d) or 2^9 (insphere) every product and sum of the double
 * evaluation is an integer below 2^53, so the filter's own expression is
 * exact; up to 2^20 the determinants are exact in 128-bit integers. Both
 * are far faster than expansions, and they are the lattice case. */
static bool small_integers(const double *v, int n, double lim)
{
    int ok = 1;
    for (int i = 0; i < n; i++) {
        double x = v[i];
        int in = fabs(x) <= lim;
        double y = in ? x : 0.0;
        ok &= in & (y == (double)(int64_t)y);
    }
    return ok;
}

static i128 det3_int(const int64_t *p, const int64_t *q, const int64_t *r)
{
    int64_t qr = q[0] * r[1] - r[0] * q[1];
    int64_t pr = p[0] * r[1] - r[0] * p[1];
    int64_t pq = p[0] * q[1] - q[0] * p[1];
    return (i128)p[2] * qr - (i128)q[2] * pr + (i128)r[2] * pq;
}

static int sign128(i128 x)
{
    return x > 0 ? 1 : x < 0 ? -1 : 0;
}

/* insphere of translated integer points (e at the origin). */
static int insphere_int(const double *v)
{
    int64_t p[4][3];
    i128 l[4];
    for (int i = 0; i < 4; i++) {
        for (int k = 0; k < 3; k++)
            p[i][k] = (int64_t)v[3 * i + k];
        l[i] = (i128)(p[i][0] * p[i][0] + p[i][1] * p[i][1] + p[i][2] * p[i][2]);
    }
    i128 det = l[0] * det3_int(p[1], p[2], p[3]) - l[1] * det3_int(p[0], p[2], p[3]) +
               l[2] * det3_int(p[0], p[1], p[3]) - l[3] * det3_int(p[0], p[1], p[2]);
    return sign128(det);
}

/* ---- fixed-width integers on a common binary grid (stage 4) ---- */

/* v = M 2^lo with M odd and |v| < 2^hi: returns 1, or 0 for zero, -1 for
 * a subnormal, infinite or NaN v. */
static int bit_range(double v, int *lo, int *hi)
{
    uint64_t u;
    memcpy(&u, &v, sizeof u);
    int ex = (int)((u >> 52) & 0x7ff);
    uint64_t man = u & ((UINT64_C(1) << 52) - 1);
    if (ex == 0)
        return man == 0 ? 0 : -1;
    if (ex == 0x7ff)
        return -1;
    man |= UINT64_C(1) << 52;
    int e = ex - 1075; /* |v| = man 2^e */
    *lo = e + __builtin_ctzll(man);
    *hi = e + 53;
    return 1;
}

/* A 320-bit two's complement integer, least significant word first. */
typedef struct wide {
    uint64_t w[5];
} wide;

/* acc += (neg ? -1 : 1) a b for magnitudes a[na], b[nb] whose product fits
 * in 320 bits. */
static void wide_addmul(wide *acc, bool neg, const uint64_t *a, int na, const uint64_t *b, int nb)
{
    uint64_t prod[5] = {0, 0, 0, 0, 0};
    for (int i = 0; i < na; i++) {
        u128 carry = 0;
        for (int j = 0; j < nb && i + j < 5; j++) {
            u128 t = (u128)a[i] * b[j] + prod[i + j] + carry;
            prod[i + j] = (uint64_t)t;
            carry = t >> 64;
        }
        if (i + nb < 5)
            prod[i + nb] = (uint64_t)carry;
    }
    uint64_t c = 0;
    for (int k = 0; k < 5; k++) {
        uint64_t x = acc->w[k], y = prod[k], r;
        if (!neg) {
            r = x + y;
            uint64_t c1 = r < x;
            r += c;
            c = c1 | (r < c);
        } else {
            r = x - y;
            uint64_t b1 = x < y;
            uint64_t r2 = r - c;
            c = b1 | (r < c);
            r = r2;
        }
        acc->w[k] = r;
    }
}

static bool wide_negative(const wide *x)
{
    return x->w[4] >> 63;
}

/* |x| as words; x > -2^319. */
static void wide_abs(const wide *x, uint64_t m[5])
{
    bool neg = wide_negative(x);
    uint64_t c = 1;
    for (int k = 0; k < 5; k++) {
        uint64_t v = neg ? ~x->w[k] : x->w[k];
        if (neg) {
            v += c;
            c = c && v == 0;
        }
        m[k] = v;
    }
}

static int wide_sign(const wide *x)
{
    if (wide_negative(x))
        return -1;
    return (x->w[0] | x->w[1] | x->w[2] | x->w[3] | x->w[4]) != 0;
}

/* acc += s x for a signed 128-bit x and a signed 64-bit s. */
static void wide_add_i128_i64(wide *acc, i128 x, int64_t s)
{
    bool neg = (x < 0) != (s < 0);
    u128 ax = x < 0 ? (u128)0 - (u128)x : (u128)x;
    uint64_t as = s < 0 ? (uint64_t)0 - (uint64_t)s : (uint64_t)s;
    uint64_t a[1] = {as}, b[2] = {(uint64_t)ax, (uint64_t)(ax >> 64)};
    if (as != 0 && ax != 0)
        wide_addmul(acc, neg, a, 1, b, 2);
}

/* The in-sphere sign of raw points whose 15 coordinates lie on one grid
 * 2^lo Z with magnitudes below 2^(lo + 60): *sign set and 1 returned; 0
 * when they do not. Scaled by 2^-lo the coordinates are integers below
 * 2^60, the differences below 2^61, the 2 x 2 minors below 2^123 (128-bit
 * integers), the 3 x 3 ones below 2^186, the lifts below 2^124 and the
 * determinant below 2^312: 320 bits hold every step. */
int cog_insphere_fixed_stage(const double *a, const double *b, const double *c, const double *d,
                             const double *e, int *sign)
{
    const double *p[5] = {a, b, c, d, e};
    int lo = INT_MAX, hi = INT_MIN;
    for (int i = 0; i < 5; i++)
        for (int k = 0; k < 3; k++) {
            int l, h, r = bit_range(p[i][k], &l, &h);
            if (r < 0)
                return 0;
            if (r > 0) {
                lo = l < lo ? l : lo;
                hi = h > hi ? h : hi;
            }
        }
    if (lo == INT_MAX) {
        *sign = 0;
        return 1;
    }
    if (hi - lo > 60)
        return 0;
    int64_t q[5][3];
    for (int i = 0; i < 5; i++)
        for (int k = 0; k < 3; k++)
            q[i][k] = (int64_t)ldexp(p[i][k], -lo);
    int64_t t[4][3];
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++)
            t[i][k] = q[i][k] - q[4][k];
    i128 m[4][4];
    for (int i = 0; i < 4; i++)
        for (int j = i + 1; j < 4; j++)
            m[i][j] = (i128)t[i][0] * t[j][1] - (i128)t[j][0] * t[i][1];
    /* det = l0 D(123) - l1 D(023) + l2 D(013) - l3 D(012), D(ijk) =
     * z_i m(jk) - z_j m(ik) + z_k m(ij): the form of insphere_int. */
    static const int tri[4][3] = {{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};
    wide det = {{0, 0, 0, 0, 0}};
    for (int r = 0; r < 4; r++) {
        int i = tri[r][0], j = tri[r][1], k = tri[r][2];
        wide D = {{0, 0, 0, 0, 0}};
        wide_add_i128_i64(&D, m[j][k], t[i][2]);
        wide_add_i128_i64(&D, m[i][k], -t[j][2]);
        wide_add_i128_i64(&D, m[i][j], t[k][2]);
        int ds = wide_sign(&D);
        if (ds == 0)
            continue;
        uint64_t dm[5];
        wide_abs(&D, dm);
        u128 l = 0;
        for (int k2 = 0; k2 < 3; k2++)
            l += (u128)((i128)t[r][k2] * t[r][k2]);
        uint64_t lw[2] = {(uint64_t)l, (uint64_t)(l >> 64)};
        bool neg = (ds < 0) != ((r & 1) != 0);
        wide_addmul(&det, neg, lw, 2, dm, 3);
    }
    *sign = wide_sign(&det);
    return 1;
}

/* insphere = sum_i (-1)^i l_i D4(others) (0-based i), D4 the (x,y,z,1)
 * determinant of the four other points. */
int cog_insphere_exact_raw(const double *a, const double *b, const double *c, const double *d,
                           const double *e)
{
    const double *p[5] = {a, b, c, d, e};
    double m[5][5][4];
    int nm[5][5];
    for (int i = 0; i < 5; i++)
        for (int j = i + 1; j < 5; j++)
            nm[i][j] = minor2(p[i], p[j], m[i][j]);
    /* T(i,j,k) = m(i,j) + m(j,k) - m(i,k) for i < j < k. */
    double t[10][12];
    int nt[10], tid[5][5][5];
    int ntri = 0;
    for (int i = 0; i < 5; i++)
        for (int j = i + 1; j < 5; j++)
            for (int k = j + 1; k < 5; k++) {
                tid[i][j][k] = ntri;
                nt[ntri] = sum3(nm[i][j], m[i][j], nm[j][k], m[j][k], nm[i][k], m[i][k], t[ntri]);
                ntri++;
            }
    double buf1[5760], buf2[5760], s[192];
    double *pa = buf1, *pb = buf2;
    int n = 0;
    for (int skip = 0; skip < 5; skip++) {
        int q[4], nq = 0;
        for (int i = 0; i < 5; i++)
            if (i != skip)
                q[nq++] = i;
        /* D4(q0..q3) = z0 T(123) - z1 T(023) + z2 T(013) - z3 T(012). */
        double x[24], y[24], w[48], u[24], v[72], d4[96];
        int t0 = tid[q[1]][q[2]][q[3]], t1 = tid[q[0]][q[2]][q[3]];
        int t2 = tid[q[0]][q[1]][q[3]], t3 = tid[q[0]][q[1]][q[2]];
        int nx = escale(nt[t0], t[t0], p[q[0]][2], x);
        int ny = escale(nt[t1], t[t1], -p[q[1]][2], y);
        int nw = esum(nx, x, ny, y, w);
        int nu = escale(nt[t2], t[t2], p[q[2]][2], u);
        int nv = esum(nw, w, nu, u, v);
        nx = escale(nt[t3], t[t3], -p[q[3]][2], x);
        int nd = esum(nv, v, nx, x, d4);
        double l[6];
        int nl = lift(p[skip], 3, l);
        if (skip & 1)
            eneg(nl, l);
        eaddmul(&pa, &pb, &n, nd, d4, nl, l, s);
    }
    return esign(n, pa);
}

/* ------------------------------------------------------------------------ */
/* Filtered predicates: the first stage is inline (predicates_private.h);   */
/* the _adapt functions take over where its bound does not decide.          */

int cog_orient2d(const double *a, const double *b, const double *c)
{
    return cog_orient2d_inline(a, b, c);
}

int cog_orient3d(const double *a, const double *b, const double *c, const double *d)
{
    return cog_orient3d_inline(a, b, c, d);
}

int cog_incircle(const double *a, const double *b, const double *c, const double *d)
{
    return cog_incircle_inline(a, b, c, d);
}

int cog_insphere(const double *a, const double *b, const double *c, const double *d,
                 const double *e)
{
    return cog_insphere_inline(a, b, c, d, e);
}

int cog_orient2d_adapt(const double *a, const double *b, const double *c)
{
    double acx, bcx, acy, bcy, t[4];
    two_diff(a[0], c[0], &acx, &t[0]);
    two_diff(b[0], c[0], &bcx, &t[1]);
    two_diff(a[1], c[1], &acy, &t[2]);
    two_diff(b[1], c[1], &bcy, &t[3]);
    if (t[0] == 0.0 && t[1] == 0.0 && t[2] == 0.0 && t[3] == 0.0) {
        double pa[2] = {acx, acy}, pb[2] = {bcx, bcy};
        return orient2d_exact_tr(pa, pb);
    }
    return orient2d_exact_raw(a, b, c);
}

int cog_orient3d_adapt(const double *a, const double *b, const double *c, const double *d,
                       double perm)
{
    double pv[9], t;
    int exact = 1;
    for (int k = 0; k < 3; k++) {
        two_diff(a[k], d[k], &pv[k], &t);
        exact &= t == 0.0;
        two_diff(b[k], d[k], &pv[3 + k], &t);
        exact &= t == 0.0;
        two_diff(c[k], d[k], &pv[6 + k], &t);
        exact &= t == 0.0;
    }
    if (exact && small_integers(pv, 9, 65536.0)) {
        const double *p = pv, *q = pv + 3, *r = pv + 6;
        double det = p[2] * (q[0] * r[1] - r[0] * q[1]) - q[2] * (p[0] * r[1] - r[0] * p[1]) +
                     r[2] * (p[0] * q[1] - q[0] * p[1]);
        return det > 0.0 ? -1 : det < 0.0 ? 1 : 0;
    }
    if (exact && small_integers(pv, 9, 1048576.0)) {
        int64_t p[3][3];
        for (int i = 0; i < 9; i++)
            p[i / 3][i % 3] = (int64_t)pv[i];
        return -sign128(det3_int(p[0], p[1], p[2]));
    }
    if (perm > 0x1p-800) {
        int sg = cog_orient3d_dd_stage(a, b, c, d, perm);
        if (sg != 0)
            return sg;
    }
    double h[24];
    int n = det3_tr(pv, pv + 3, pv + 6, h);
    if (exact)
        return -esign(n, h);
    double est = 0.0;
    for (int i = 0; i < n; i++)
        est += h[i];
    if (fabs(est) > o3d_bound_b * perm)
        return est > 0.0 ? -1 : 1;
    return cog_orient3d_exact_raw(a, b, c, d);
}

int cog_incircle_adapt(const double *a, const double *b, const double *c, const double *d)
{
    double pa[2], pb[2], pc[2], t;
    int exact = 1;
    for (int k = 0; k < 2; k++) {
        two_diff(a[k], d[k], &pa[k], &t);
        exact &= t == 0.0;
        two_diff(b[k], d[k], &pb[k], &t);
        exact &= t == 0.0;
        two_diff(c[k], d[k], &pc[k], &t);
        exact &= t == 0.0;
    }
    if (exact)
        return incircle_exact_tr(pa, pb, pc);
    return cog_incircle_exact_raw(a, b, c, d);
}

/* The in-sphere expression of the filter on translated points (e at the
 * origin), in the filter's order of operations. */
static double insphere_float(const double *pa, const double *pb, const double *pc,
                             const double *pd)
{
    double ab = pa[0] * pb[1] - pb[0] * pa[1], bc = pb[0] * pc[1] - pc[0] * pb[1];
    double cd = pc[0] * pd[1] - pd[0] * pc[1], da = pd[0] * pa[1] - pa[0] * pd[1];
    double ac = pa[0] * pc[1] - pc[0] * pa[1], bd = pb[0] * pd[1] - pd[0] * pb[1];
    double abc = pa[2] * bc - pb[2] * ac + pc[2] * ab;
    double bcd = pb[2] * cd - pc[2] * bd + pd[2] * bc;
    double cda = pc[2] * da + pd[2] * ac + pa[2] * cd;
    double dab = pd[2] * ab + pa[2] * bd + pb[2] * da;
    double al = pa[0] * pa[0] + pa[1] * pa[1] + pa[2] * pa[2];
    double bl = pb[0] * pb[0] + pb[1] * pb[1] + pb[2] * pb[2];
    double cl = pc[0] * pc[0] + pc[1] * pc[1] + pc[2] * pc[2];
    double dl = pd[0] * pd[0] + pd[1] * pd[1] + pd[2] * pd[2];
    return (dl * abc - cl * dab) + (bl * cda - al * bcd);
}

/* The in-sphere determinant (classical sign, e at the origin) in
 * double-double arithmetic on the exact differences p[4][3]. Each product
 * of the expansion passes through at most 8 operations, each with a
 * relative error of at most 8u^2, so the result is within
 * gamma_8 = 64u^2 / (1 - 64u^2) of the permanent of the exact differences;
 * that permanent exceeds the filter's `perm` (computed from the rounded
 * differences) by a factor below 1 + 64u. 128u^2 * perm covers both with
 * room to spare. */
static int insphere_dd(ddn p[4][3], double perm)
{
    ddn m[4][4];
    for (int i = 0; i < 4; i++)
        for (int j = i + 1; j < 4; j++)
            m[i][j] = dd_minor(p[i], p[j]);
    /* D3(i,j,k) = z_i m(j,k) - z_j m(i,k) + z_k m(i,j) */
    ddn d3[4];
    static const int tri[4][3] = {{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};
    for (int t = 0; t < 4; t++) {
        int i = tri[t][0], j = tri[t][1], k = tri[t][2];
        d3[t] = dd_add(dd_add(dd_mul(p[i][2], m[j][k]), dd_neg(dd_mul(p[j][2], m[i][k]))),
                       dd_mul(p[k][2], m[i][j]));
    }
    ddn l[4];
    for (int i = 0; i < 4; i++)
        l[i] = dd_add(dd_add(dd_mul(p[i][0], p[i][0]), dd_mul(p[i][1], p[i][1])),
                      dd_mul(p[i][2], p[i][2]));
    /* sum_i (-1)^i l_i D3(others) is the 4x4 determinant of rows
     * (x, y, z, l) up to the sign: det(x,y,z,l) = -l_a D3(bcd) + l_b D3(acd)
     * - l_c D3(abd) + l_d D3(abc), which is the classical form. */
    ddn det = dd_add(dd_add(dd_mul(l[3], d3[3]), dd_neg(dd_mul(l[2], d3[2]))),
                    dd_add(dd_mul(l[1], d3[1]), dd_neg(dd_mul(l[0], d3[0]))));
    double bound = 128.0 * EPS * EPS * perm;
    if (fabs(det.hi) > bound)
        return det.hi > 0.0 ? -1 : 1;
    return 0;
}

/* The same for orient3d (classical sign det(a-d, b-d, c-d)): at most 5
 * operations per product, so 64u^2 * perm. */
static int orient3d_dd(ddn p[3][3], double perm)
{
    ddn m01 = dd_minor(p[0], p[1]), m02 = dd_minor(p[0], p[2]), m12 = dd_minor(p[1], p[2]);
    ddn det = dd_add(dd_add(dd_mul(p[0][2], m12), dd_neg(dd_mul(p[1][2], m02))),
                    dd_mul(p[2][2], m01));
    double bound = 64.0 * EPS * EPS * perm;
    if (fabs(det.hi) > bound)
        return det.hi > 0.0 ? -1 : 1;
    return 0;
}

/* Exposed for the tests: the double-double stage alone on raw points, 0
 * when it cannot decide. */
int cog_insphere_dd_stage(const double *a, const double *b, const double *c, const double *d,
                          const double *e, double perm)
{
    const double *q[4] = {a, b, c, d};
    ddn p[4][3];
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++)
            two_diff(q[i][k], e[k], &p[i][k].hi, &p[i][k].lo);
    return insphere_dd(p, perm);
}

int cog_orient3d_dd_stage(const double *a, const double *b, const double *c, const double *d,
                          double perm)
{
    const double *q[3] = {a, b, c};
    ddn p[3][3];
    for (int i = 0; i < 3; i++)
        for (int k = 0; k < 3; k++)
            two_diff(q[i][k], d[k], &p[i][k].hi, &p[i][k].lo);
    return orient3d_dd(p, perm);
}

int cog_insphere_adapt(const double *a, const double *b, const double *c, const double *d,
                       const double *e, double perm)
{
    double pa[3], pb[3], pc[3], pd[3], t;
    int exact = 1;
    for (int k = 0; k < 3; k++) {
        two_diff(a[k], e[k], &pa[k], &t);
        exact &= t == 0.0;
        two_diff(b[k], e[k], &pb[k], &t);
        exact &= t == 0.0;
        two_diff(c[k], e[k], &pc[k], &t);
        exact &= t == 0.0;
        two_diff(d[k], e[k], &pd[k], &t);
        exact &= t == 0.0;
    }
    double pv[12];
    for (int k = 0; k < 3; k++) {
        pv[k] = pa[k];
        pv[3 + k] = pb[k];
        pv[6 + k] = pc[k];
        pv[9 + k] = pd[k];
    }
    if (exact && small_integers(pv, 12, 512.0)) {
        double det = insphere_float(pa, pb, pc, pd);
        return det > 0.0 ? -1 : det < 0.0 ? 1 : 0;
    }
    if (exact && small_integers(pv, 12, 1048576.0))
        return insphere_int(pv);
    /* Nearly cospherical points (the differences need not be exact): the
     * double-double stage decides all but the exact ties, which need the
     * expansions. Below 2^-800 products could underflow. */
    if (perm > 0x1p-800) {
        int sg = cog_insphere_dd_stage(a, b, c, d, e, perm);
        if (sg != 0)
            return sg;
    }
    int fs;
    if (cog_insphere_fixed_stage(a, b, c, d, e, &fs))
        return fs;
    double est;
    int sg = insphere_exact_tr(pa, pb, pc, pd, &est);
    if (exact || fabs(est) > isp_bound_b * perm)
        return sg;
    return cog_insphere_exact_raw(a, b, c, d, e);
}

/* ------------------------------------------------------------------------ */
/* Symbolic perturbation.                                                   */

/* Positions 0..n-1 ordered by decreasing index (n <= 5, distinct indices):
 * each position's rank is counted and scattered, which needs no branch
 * (an insertion sort's branches are coin tosses here). */
static void order_by_index(const cog_index *idx, int n, int *ord)
{
    for (int i = 0; i < n; i++) {
        int rank = 0;
        for (int j = 0; j < n; j++)
            rank += idx[j] > idx[i];
        ord[rank] = i;
    }
}

/* The positions other than k, in order. */
static const int others4[4][3] = {{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};
static const int others5[5][4] = {{1, 2, 3, 4}, {0, 2, 3, 4}, {0, 1, 3, 4}, {0, 1, 2, 4}, {0, 1, 2, 3}};

int cog_incircle_sos(const double *a, const double *b, const double *c, const double *d,
                     cog_index ia, cog_index ib, cog_index ic, cog_index id)
{
    return cog_incircle_sos_inline(a, b, c, d, ia, ib, ic, id);
}

int cog_incircle_sos_tie(const double *a, const double *b, const double *c, const double *d,
                         cog_index ia, cog_index ib, cog_index ic, cog_index id)
{
    const double *p[4] = {a, b, c, d};
    cog_index idx[4] = {ia, ib, ic, id};
    int ord[4];
    order_by_index(idx, 4, ord);
    for (int r = 0; r < 4; r++) {
        int k = ord[r];
        const int *q = others4[k];
        /* d(incircle)/d(lift_k) = (-1)^k orient2d(others). */
        int o = cog_orient2d_inline(p[q[0]], p[q[1]], p[q[2]]);
        if (o != 0)
            return (k & 1) ? -o : o;
    }
    return 0;
}

int cog_insphere_sos(const double *a, const double *b, const double *c, const double *d,
                     const double *e, cog_index ia, cog_index ib, cog_index ic, cog_index id,
                     cog_index ie)
{
    return cog_insphere_sos_inline(a, b, c, d, e, ia, ib, ic, id, ie);
}

int cog_insphere_sos_tie(const double *a, const double *b, const double *c, const double *d,
                         const double *e, cog_index ia, cog_index ib, cog_index ic, cog_index id,
                         cog_index ie)
{
    const double *p[5] = {a, b, c, d, e};
    cog_index idx[5] = {ia, ib, ic, id, ie};
    int ord[5];
    order_by_index(idx, 5, ord);
    for (int r = 0; r < 5; r++) {
        int k = ord[r];
        const int *q = others5[k];
        /* d(insphere)/d(lift_k) = (-1)^(k+1) orient3d(others). */
        int o = cog_orient3d_inline(p[q[0]], p[q[1]], p[q[2]], p[q[3]]);
        if (o != 0)
            return (k & 1) ? o : -o;
    }
    return 0;
}
