/*
 * test_predicates.c: the filtered exact predicates and their symbolic
 * perturbation (used by the Delaunay step, Schmelzer §7.3), checked against
 * an exact integer reference (__int128) on random inputs, on constructed
 * ties (lattice points: cospherical cube corners, collinear, coplanar), on
 * points one ulp apart, and on exact ties whose coordinate differences are
 * not representable (the raw exact path); the lattice forms on integer
 * points near and far from the origin, inside and beyond their exact range;
 * the double-double stage on nearly cospherical and coplanar points; the
 * fixed-point in-sphere stage on physical lattice points, ties and ulps.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "predicates_private.h"

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdlib.h>

__extension__ typedef __int128 i128;

static uint64_t rng_state = 12345;
static uint64_t next_u64(void)
{
    rng_state = rng_state * 6364136223846793005ull + 1442695040888963407ull;
    return rng_state ^ (rng_state >> 29);
}
/* Uniform integer in [-r, r]. */
static int64_t irand(int64_t r)
{
    return (int64_t)(next_u64() % (uint64_t)(2 * r + 1)) - r;
}
static double urand(void)
{
    return (double)(next_u64() >> 11) * 0x1p-53;
}

static int sgn(i128 x)
{
    return x > 0 ? 1 : x < 0 ? -1 : 0;
}

/* ------------------------------------------------------------------------ */
/* Integer references from the definitions (coordinates below 2^21).         */

static int ref_orient2d(const int64_t *a, const int64_t *b, const int64_t *c)
{
    i128 ux = b[0] - a[0], uy = b[1] - a[1], vx = c[0] - a[0], vy = c[1] - a[1];
    return sgn(ux * vy - uy * vx);
}

static i128 det3(const i128 *u, const i128 *v, const i128 *w)
{
    return u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) +
           u[2] * (v[0] * w[1] - v[1] * w[0]);
}

static int ref_orient3d(const int64_t *a, const int64_t *b, const int64_t *c, const int64_t *d)
{
    i128 u[3], v[3], w[3];
    for (int k = 0; k < 3; k++) {
        u[k] = b[k] - a[k];
        v[k] = c[k] - a[k];
        w[k] = d[k] - a[k];
    }
    return sgn(det3(u, v, w));
}

/* e inside the circle (a,b,c counterclockwise) from the lifted determinant
 * with d at the origin; its sign is checked on a hand case below. */
static int ref_incircle(const int64_t *a, const int64_t *b, const int64_t *c, const int64_t *d)
{
    i128 r[3][3];
    const int64_t *p[3] = {a, b, c};
    for (int i = 0; i < 3; i++) {
        i128 x = p[i][0] - d[0], y = p[i][1] - d[1];
        r[i][0] = x;
        r[i][1] = y;
        r[i][2] = x * x + y * y;
    }
    return sgn(det3(r[0], r[1], r[2]));
}

static int ref_insphere(const int64_t *a, const int64_t *b, const int64_t *c, const int64_t *d,
                        const int64_t *e)
{
    const int64_t *p[4] = {a, b, c, d};
    i128 r[4][4];
    for (int i = 0; i < 4; i++) {
        for (int k = 0; k < 3; k++)
            r[i][k] = p[i][k] - e[k];
        r[i][3] = r[i][0] * r[i][0] + r[i][1] * r[i][1] + r[i][2] * r[i][2];
    }
    /* 4x4 determinant along the lift column. */
    i128 det = 0;
    for (int i = 0; i < 4; i++) {
        i128 m[3][3];
        int t = 0;
        for (int j = 0; j < 4; j++) {
            if (j == i)
                continue;
            for (int k = 0; k < 3; k++)
                m[t][k] = r[j][k];
            t++;
        }
        i128 s = ((i + 3) & 1) ? -1 : 1;
        det += s * r[i][3] * det3(m[0], m[1], m[2]);
    }
    /* The in-sphere of a positive tetrahedron is minus this determinant. */
    return -sgn(det);
}

/* Sign of an n x n determinant (n <= 5) by fraction-free elimination; the
 * caller keeps the entries small enough for __int128. */
static int det_sign(i128 m[5][5], int n)
{
    i128 prev = 1;
    int s = 1;
    for (int k = 0; k < n - 1; k++) {
        if (m[k][k] == 0) {
            int r = k + 1;
            while (r < n && m[r][k] == 0)
                r++;
            if (r == n)
                return 0;
            for (int j = 0; j < n; j++) {
                i128 t = m[k][j];
                m[k][j] = m[r][j];
                m[r][j] = t;
            }
            s = -s;
        }
        for (int i = k + 1; i < n; i++)
            for (int j = k + 1; j < n; j++)
                m[i][j] = (m[i][j] * m[k][k] - m[i][k] * m[k][j]) / prev;
        prev = m[k][k];
    }
    return s * sgn(m[n - 1][n - 1]);
}

static void to_double(const int64_t *p, double *q, int dim)
{
    for (int k = 0; k < dim; k++)
        q[k] = (double)p[k];
}

/* ------------------------------------------------------------------------ */

/* The lattice forms (integer coordinates, exact double evaluation for
 * small differences, the general path beyond) against the reference: small
 * lattices full of ties, far from the origin, and differences around the
 * limits of the exact range. */
static void check_lattice(int64_t base, int64_t range, int rounds)
{
    for (int r = 0; r < rounds; r++) {
        int64_t p[5][3];
        double q[5][3];
        for (int i = 0; i < 5; i++) {
            for (int k = 0; k < 3; k++)
                p[i][k] = base + irand(range);
            to_double(p[i], q[i], 3);
        }
        assert_int_equal(cog_orient3d_lattice(q[0], q[1], q[2], q[3]),
                         ref_orient3d(p[0], p[1], p[2], p[3]));
        assert_int_equal(cog_insphere_lattice(q[0], q[1], q[2], q[3], q[4]),
                         ref_insphere(p[0], p[1], p[2], p[3], p[4]));
        assert_int_equal(cog_orient2d_lattice(q[0], q[1], q[2]), ref_orient2d(p[0], p[1], p[2]));
        assert_int_equal(cog_incircle_lattice(q[0], q[1], q[2], q[3]),
                         ref_incircle(p[0], p[1], p[2], p[3]));
    }
}

static void test_lattice_forms(void **state)
{
    (void)state;
    check_lattice(0, 1, 20000);
    check_lattice(0, 3, 20000);
    check_lattice((int64_t)1 << 40, 2, 20000);
    check_lattice(-((int64_t)1 << 45), 256, 20000); /* differences up to 512 */
    check_lattice(0, 300, 20000);                   /* some beyond 512: general path */
    check_lattice(12345, 1 << 15, 20000);           /* orient3d up to 2^16 */
    check_lattice(0, 1 << 20, 20000);
}

/* The filter's permanents (predicates_private.h), for the stage tests. */
static double perm_insphere(const double *a, const double *b, const double *c, const double *d,
                            const double *e)
{
    const double *p[4] = {a, b, c, d};
    double x[4], y[4], z[4], l[4];
    for (int i = 0; i < 4; i++) {
        x[i] = p[i][0] - e[0];
        y[i] = p[i][1] - e[1];
        z[i] = p[i][2] - e[2];
        l[i] = x[i] * x[i] + y[i] * y[i] + z[i] * z[i];
    }
    double perm = 0;
    for (int i = 0; i < 4; i++) {
        double s3 = 0;
        for (int j = 0; j < 4; j++)
            for (int k = 0; k < 4; k++) {
                if (j == i || k == i || k == j)
                    continue;
                for (int m = 0; m < 4; m++)
                    if (m != i && m != j && m != k)
                        s3 += fabs(z[m]) * fabs(x[j] * y[k]);
            }
        perm += l[i] * s3;
    }
    return perm;
}

static double perm_orient3d(const double *a, const double *b, const double *c, const double *d)
{
    const double *p[3] = {a, b, c};
    double perm = 0;
    for (int i = 0; i < 3; i++)
        for (int j = 0; j < 3; j++)
            for (int k = 0; k < 3; k++)
                if (i != j && j != k && i != k)
                    perm += fabs(p[i][2] - d[2]) * fabs((p[j][0] - d[0]) * (p[k][1] - d[1]));
    return perm;
}

/* The in-sphere determinant in plain doubles, classical sign. */
static double det_insphere(const double *a, const double *b, const double *c, const double *d,
                           const double *e)
{
    const double *p[4] = {a, b, c, d};
    double m[4][4];
    for (int i = 0; i < 4; i++)
        for (int k = 0; k < 3; k++)
            m[i][k] = p[i][k] - e[k];
    for (int i = 0; i < 4; i++)
        m[i][3] = m[i][0] * m[i][0] + m[i][1] * m[i][1] + m[i][2] * m[i][2];
    double det = 0;
    for (int i = 0; i < 4; i++) {
        const double *r[3];
        int t = 0;
        for (int j = 0; j < 4; j++)
            if (j != i)
                r[t++] = m[j];
        double d3 = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) -
                    r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
                    r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
        det += ((i & 1) ? 1 : -1) * m[i][3] * d3;
    }
    return det;
}

/* The double-double stage on nearly cospherical and nearly coplanar
 * points, where the double filter gives up: whenever it decides, it must
 * agree with the exact expansion, and it must decide almost always. */
static void test_double_double_stage(void **state)
{
    (void)state;
    int decided_s = 0, decided_o = 0, hard = 0, rounds = 20000;
    for (int r = 0; r < rounds; r++) {
        double q[5][3];
        double scale = r % 3 == 0 ? 1.0 : r % 3 == 1 ? 1e-7 : 3e5;
        for (int i = 0; i < 5; i++) {
            double v[3], len;
            do {
                for (int k = 0; k < 3; k++)
                    v[k] = 2 * urand() - 1;
                len = sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
            } while (len < 0.1 || len > 1);
            for (int k = 0; k < 3; k++)
                q[i][k] = scale * (v[k] / len) + 0.25 * scale;
        }
        double perm = perm_insphere(q[0], q[1], q[2], q[3], q[4]);
        /* A tenth of the double filter's bound: the filter cannot decide. */
        hard += fabs(det_insphere(q[0], q[1], q[2], q[3], q[4])) < 0.1 * COG_ISP_BOUND * perm;
        int exact = cog_insphere_exact_raw(q[0], q[1], q[2], q[3], q[4]);
        int s = cog_insphere_dd_stage(q[0], q[1], q[2], q[3], q[4], perm);
        if (s != 0) {
            assert_int_equal(s, exact);
            decided_s++;
        }
        assert_int_equal(cog_insphere(q[0], q[1], q[2], q[3], q[4]), exact);
        /* Nearly coplanar: the fourth point on the plane of the first three,
         * up to the rounding of its construction. */
        double u = urand(), w = urand();
        double pd[3];
        for (int k = 0; k < 3; k++)
            pd[k] = q[0][k] + u * (q[1][k] - q[0][k]) + w * (q[2][k] - q[0][k]);
        double po = perm_orient3d(q[0], q[1], q[2], pd);
        int oexact = cog_orient3d_exact_raw(q[0], q[1], q[2], pd);
        int o = cog_orient3d_dd_stage(q[0], q[1], q[2], pd, po);
        if (o != 0) {
            assert_int_equal(o, oexact);
            decided_o++;
        }
        assert_int_equal(cog_orient3d(q[0], q[1], q[2], pd), oexact);
    }
    assert_true(hard > rounds / 2);
    assert_true(decided_s > rounds * 9 / 10);
    assert_true(decided_o > rounds * 8 / 10);
}

static void test_conventions(void **state)
{
    (void)state;
    double o[3] = {0, 0, 0}, x[3] = {1, 0, 0}, y[3] = {0, 1, 0}, z[3] = {0, 0, 1};
    double in[3] = {0.25, 0.25, 0.25}, out[3] = {2, 2, 2};
    assert_int_equal(cog_orient3d(o, x, y, z), 1);
    assert_int_equal(cog_orient3d(o, y, x, z), -1);
    assert_int_equal(cog_insphere(o, x, y, z, in), 1);
    assert_int_equal(cog_insphere(o, x, y, z, out), -1);
    assert_int_equal(cog_orient2d(o, x, y), 1);
    assert_int_equal(cog_orient2d(o, y, x), -1);
    assert_int_equal(cog_incircle(o, x, y, in), 1);
    assert_int_equal(cog_incircle(o, x, y, out), -1);
    int64_t io[3] = {0, 0, 0}, ix[3] = {4, 0, 0}, iy[3] = {0, 4, 0}, iz[3] = {0, 0, 4};
    int64_t ii[3] = {1, 1, 1}, iu[3] = {8, 8, 8};
    assert_int_equal(ref_orient3d(io, ix, iy, iz), 1);
    assert_int_equal(ref_insphere(io, ix, iy, iz, ii), 1);
    assert_int_equal(ref_insphere(io, ix, iy, iz, iu), -1);
    assert_int_equal(ref_incircle(io, ix, iy, ii), 1);
    assert_int_equal(ref_incircle(io, ix, iy, iu), -1);
}

static void check_random(int64_t range, int rounds)
{
    for (int r = 0; r < rounds; r++) {
        int64_t p[5][3];
        double q[5][3];
        for (int i = 0; i < 5; i++) {
            for (int k = 0; k < 3; k++)
                p[i][k] = irand(range);
            to_double(p[i], q[i], 3);
        }
        int o2 = ref_orient2d(p[0], p[1], p[2]);
        assert_int_equal(cog_orient2d(q[0], q[1], q[2]), o2);
        int ic = ref_incircle(p[0], p[1], p[2], p[3]);
        assert_int_equal(cog_incircle(q[0], q[1], q[2], q[3]), ic);
        assert_int_equal(cog_incircle_exact_raw(q[0], q[1], q[2], q[3]), ic);
        int o3 = ref_orient3d(p[0], p[1], p[2], p[3]);
        assert_int_equal(cog_orient3d(q[0], q[1], q[2], q[3]), o3);
        assert_int_equal(cog_orient3d_exact_raw(q[0], q[1], q[2], q[3]), o3);
        int is = ref_insphere(p[0], p[1], p[2], p[3], p[4]);
        assert_int_equal(cog_insphere(q[0], q[1], q[2], q[3], q[4]), is);
        assert_int_equal(cog_insphere_exact_raw(q[0], q[1], q[2], q[3], q[4]), is);
    }
}

static void test_random_integer(void **state)
{
    (void)state;
    check_random(1 << 20, 20000); /* mostly decided by the filter */
    check_random(3, 20000);       /* many exact ties */
    check_random(1, 20000);
}

static void test_ulp_apart(void **state)
{
    (void)state;
    /* Points 1 + m * 2^-52: neighbours one ulp apart near 1.0. The filter
     * cannot decide; the reference works on the integers m (translation and
     * scaling by 2^-52 keep every sign). */
    for (int r = 0; r < 20000; r++) {
        int64_t p[5][3];
        double q[5][3];
        for (int i = 0; i < 5; i++)
            for (int k = 0; k < 3; k++) {
                p[i][k] = irand(4);
                q[i][k] = 1.0 + (double)p[i][k] * 0x1p-52;
            }
        assert_int_equal(cog_orient2d(q[0], q[1], q[2]), ref_orient2d(p[0], p[1], p[2]));
        assert_int_equal(cog_incircle(q[0], q[1], q[2], q[3]), ref_incircle(p[0], p[1], p[2], p[3]));
        assert_int_equal(cog_orient3d(q[0], q[1], q[2], q[3]), ref_orient3d(p[0], p[1], p[2], p[3]));
        assert_int_equal(cog_insphere(q[0], q[1], q[2], q[3], q[4]),
                         ref_insphere(p[0], p[1], p[2], p[3], p[4]));
    }
}

static void test_inexact_differences(void **state)
{
    (void)state;
    for (int r = 0; r < 2000; r++) {
        double u = urand() * 3.0 + 0.1, v = urand() * 1e-3 + 1e-9, w = urand() * 7e5;
        /* Sign changes and permutations of (u, v, w) are exactly cospherical
         * about the origin, while their differences need more than 53 bits. */
        double a[3] = {u, v, w}, b[3] = {v, w, u}, c[3] = {w, u, v}, d[3] = {-u, v, w};
        double e[3] = {u, -w, v};
        int o = cog_orient3d(a, b, c, d);
        assert_int_not_equal(o, 0);
        assert_int_equal(cog_insphere(a, b, c, d, e), 0);
        assert_int_equal(cog_insphere_exact_raw(a, b, c, d, e), 0);
        /* Moving e outwards by one ulp per coordinate puts it outside. */
        double f[3] = {nextafter(e[0], 1e300), nextafter(e[1], -1e300), nextafter(e[2], 1e300)};
        assert_int_equal(cog_insphere(a, b, c, d, f), -o);
        double g[3] = {nextafter(e[0], 0), nextafter(e[1], 0), nextafter(e[2], 0)};
        assert_int_equal(cog_insphere(a, b, c, d, g), o);
        /* Points on the plane x = z are exactly coplanar. */
        double pa[3] = {u, v, u}, pb[3] = {w, -u, w}, pc[3] = {v, w, v}, pd[3] = {-w, u * v, -w};
        assert_int_equal(cog_orient3d(pa, pb, pc, pd), 0);
        assert_int_equal(cog_orient3d_exact_raw(pa, pb, pc, pd), 0);
        pd[2] = nextafter(pd[2], 1e300);
        assert_int_not_equal(cog_orient3d(pa, pb, pc, pd), 0);
        /* 2D: (u,v), (v,u), (-u,v), (-v,-u) on one circle; the line y = x. */
        double s[2] = {u, v}, t[2] = {v, u}, x2[2] = {-u, v}, y2[2] = {-v, -u};
        int o2 = cog_orient2d(s, t, x2);
        assert_int_not_equal(o2, 0);
        assert_int_equal(cog_incircle(s, t, x2, y2), 0);
        assert_int_equal(cog_incircle_exact_raw(s, t, x2, y2), 0);
        double y3[2] = {nextafter(-v, -1e300), nextafter(-u, -1e300)};
        assert_int_equal(cog_incircle(s, t, x2, y3), -o2);
        double l1[2] = {u, u}, l2[2] = {w, w}, l3[2] = {-v, -v};
        assert_int_equal(cog_orient2d(l1, l2, l3), 0);
        l3[1] = nextafter(l3[1], 0);
        assert_int_equal(cog_orient2d(l1, l2, l3), 1);
    }
}

/* The perturbed in-sphere against the determinant with explicitly
 * perturbed integer lifts K*|p|^2 + B^rank (rank by index), on all 5-point
 * subsets of the 3x3x3 lattice: cube corners are cospherical, many subsets
 * are coplanar or have four coplanar points. */
/* The fixed-point in-sphere stage against the expansions: random points on
 * physical lattices (a float spacing times integers, as the mesher's
 * output coordinates are, and full-mantissa shifted coordinates), exact
 * ties from box corners and from sign changes and permutations of the
 * coordinates, and the ties moved by one ulp; points beyond its range
 * (more than 60 bits between the lowest and the highest bit) must be
 * declined. */
static void test_fixed_stage(void **state)
{
    (void)state;
    int taken = 0, ties = 0, signs[3] = {0, 0, 0};
    const double h[3] = {(double)0.6f, 0.6, 1.3};
    for (int r = 0; r < 20000; r++) {
        double p[5][3];
        int kind = r % 4;
        for (int i = 0; i < 5; i++)
            for (int k = 0; k < 3; k++) {
                double x = (double)irand(100) * h[k];
                if (kind == 1 && urand() < 0.3)
                    x += urand() * h[k]; /* a shifted node */
                p[i][k] = x;
            }
        if (kind == 2) {
            /* Five corners of one box: exactly cospherical. */
            double lo[3], hi[3];
            for (int k = 0; k < 3; k++) {
                lo[k] = (double)irand(50) * h[k] + urand();
                hi[k] = lo[k] + (double)(1 + irand(3) + 3) * h[k];
            }
            static const int corner[5] = {0, 3, 5, 6, 7};
            for (int i = 0; i < 5; i++)
                for (int k = 0; k < 3; k++)
                    p[i][k] = (corner[i] >> k) & 1 ? hi[k] : lo[k];
            if (r % 8 == 6)
                p[4][r % 3] = nextafter(p[4][r % 3], r % 16 < 8 ? 1e300 : -1e300);
        }
        if (kind == 3) {
            /* Sign changes and permutations of (u, v, w): on a sphere about
             * the origin. */
            double u = (double)irand(200) * h[0], v = (double)irand(200) * h[1] + urand(), w = (double)irand(90) * h[2];
            double q[5][3] = {{u, v, w}, {v, w, u}, {w, u, v}, {-u, v, w}, {u, -w, v}};
            for (int i = 0; i < 5; i++)
                for (int k = 0; k < 3; k++)
                    p[i][k] = q[i][k];
            if (r % 8 == 7)
                p[4][0] = nextafter(p[4][0], r % 16 < 8 ? 1e300 : -1e300);
        }
        int want = cog_insphere_exact_raw(p[0], p[1], p[2], p[3], p[4]);
        int got = 7;
        if (cog_insphere_fixed_stage(p[0], p[1], p[2], p[3], p[4], &got)) {
            taken++;
            if (got != want)
                fail_msg("fixed stage: %d, expected %d (case %d)", got, want, r);
            ties += want == 0;
            signs[want + 1]++;
        }
        assert_int_equal(cog_insphere(p[0], p[1], p[2], p[3], p[4]), want);
    }
    /* Most cases are on a grid of at most 60 bits, with ties and both signs. */
    assert_true(taken > 15000);
    assert_true(ties > 1000);
    assert_true(signs[0] > 1000 && signs[2] > 1000);

    /* 2^-40 next to 2^30: 70 bits apart, declined; zero coordinates do not
     * count. */
    double a[3] = {0x1p30, 0, 0}, b[3] = {0, 0x1p-40, 0}, c[3] = {0, 0, 1}, d[3] = {1, 1, 0}, e[3] = {0, 1, 1};
    int sg = 7;
    assert_int_equal(cog_insphere_fixed_stage(a, b, c, d, e, &sg), 0);
    assert_int_equal(sg, 7);
    b[1] = 0x1p-29;
    assert_int_equal(cog_insphere_fixed_stage(a, b, c, d, e, &sg), 1);
    assert_int_equal(sg, cog_insphere_exact_raw(a, b, c, d, e));
    /* Subnormal, infinite: declined. */
    b[1] = 0x1p-1070;
    assert_int_equal(cog_insphere_fixed_stage(a, b, c, d, e, &sg), 0);
    b[1] = INFINITY;
    assert_int_equal(cog_insphere_fixed_stage(a, b, c, d, e, &sg), 0);
    /* The ends of the range: odd integers next to magnitudes just below
     * 2^60, so that differences and every intermediate come near their
     * bounds. */
    int wide_taken = 0;
    for (int r = 0; r < 4000; r++) {
        double p[5][3];
        for (int i = 0; i < 5; i++)
            for (int k = 0; k < 3; k++) {
                double x = urand() < 0.7 ? 0x1p60 - 256.0 * (double)(1 + irand(1000) + 1000)
                                         : (double)(2 * irand(1 << 20) + 1);
                p[i][k] = urand() < 0.5 ? -x : x;
            }
        int want = cog_insphere_exact_raw(p[0], p[1], p[2], p[3], p[4]);
        if (cog_insphere_fixed_stage(p[0], p[1], p[2], p[3], p[4], &sg)) {
            wide_taken++;
            assert_int_equal(sg, want);
        }
    }
    assert_true(wide_taken > 3000);
}

static void test_insphere_sos(void **state)
{
    (void)state;
    int64_t g[27][3];
    for (int i = 0; i < 27; i++) {
        g[i][0] = i % 3;
        g[i][1] = (i / 3) % 3;
        g[i][2] = i / 9;
    }
    const i128 B = (i128)1 << 10, K = (i128)1 << 48;
    long ties = 0, checked = 0;
    int s[5];
    for (s[0] = 0; s[0] < 27; s[0]++)
        for (s[1] = s[0] + 1; s[1] < 27; s[1]++)
            for (s[2] = s[1] + 1; s[2] < 27; s[2]++)
                for (s[3] = s[2] + 1; s[3] < 27; s[3]++)
                    for (s[4] = s[3] + 1; s[4] < 27; s[4]++) {
                        if (next_u64() % 4)
                            continue;
                        double q[5][3];
                        cog_index idx[5];
                        for (int i = 0; i < 5; i++) {
                            to_double(g[s[i]], q[i], 3);
                            idx[i] = (cog_index)(next_u64() % 1000) * 5 + i;
                        }
                        int rank[5];
                        for (int i = 0; i < 5; i++) {
                            rank[i] = 0;
                            for (int j = 0; j < 5; j++)
                                rank[i] += idx[j] < idx[i];
                        }
                        i128 m[5][5];
                        for (int i = 0; i < 5; i++) {
                            const int64_t *p = g[s[i]];
                            i128 w = 1;
                            for (int t = 0; t < rank[i]; t++)
                                w *= B;
                            m[i][0] = p[0];
                            m[i][1] = p[1];
                            m[i][2] = p[2];
                            m[i][3] = 1;
                            m[i][4] = K * (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]) + w;
                        }
                        /* rows (x y z 1 l): moving the lift column last
                         * flips the sign of (x y z l 1); in-sphere = -that. */
                        int ref = det_sign(m, 5);
                        int plain = ref_insphere(g[s[0]], g[s[1]], g[s[2]], g[s[3]], g[s[4]]);
                        int got = cog_insphere_sos(q[0], q[1], q[2], q[3], q[4], idx[0], idx[1],
                                                   idx[2], idx[3], idx[4]);
                        int coplanar = ref_orient3d(g[s[0]], g[s[1]], g[s[2]], g[s[3]]) == 0 &&
                                       ref_orient3d(g[s[0]], g[s[1]], g[s[2]], g[s[4]]) == 0 &&
                                       ref_orient3d(g[s[0]], g[s[1]], g[s[3]], g[s[4]]) == 0 &&
                                       ref_orient3d(g[s[0]], g[s[2]], g[s[3]], g[s[4]]) == 0;
                        if (coplanar) {
                            assert_int_equal(got, 0);
                            continue;
                        }
                        if (plain == 0)
                            ties++;
                        else
                            assert_int_equal(got, plain);
                        assert_int_equal(got, ref);
                        checked++;
                    }
    assert_true(ties > 1000);
    assert_true(checked > 5000);
}

static void test_incircle_sos(void **state)
{
    (void)state;
    int64_t g[16][2];
    for (int i = 0; i < 16; i++) {
        g[i][0] = i % 4;
        g[i][1] = i / 4;
    }
    const i128 B = (i128)1 << 10, K = (i128)1 << 40;
    long ties = 0;
    for (int rep = 0; rep < 4; rep++) {
        int s[4];
        for (s[0] = 0; s[0] < 16; s[0]++)
            for (s[1] = s[0] + 1; s[1] < 16; s[1]++)
                for (s[2] = s[1] + 1; s[2] < 16; s[2]++)
                    for (s[3] = s[2] + 1; s[3] < 16; s[3]++) {
                        double q[4][3];
                        cog_index idx[4];
                        int rank[4];
                        for (int i = 0; i < 4; i++) {
                            to_double(g[s[i]], q[i], 2);
                            idx[i] = (cog_index)(next_u64() % 1000) * 4 + i;
                        }
                        for (int i = 0; i < 4; i++) {
                            rank[i] = 0;
                            for (int j = 0; j < 4; j++)
                                rank[i] += idx[j] < idx[i];
                        }
                        i128 m[5][5];
                        for (int i = 0; i < 4; i++) {
                            const int64_t *p = g[s[i]];
                            i128 w = 1;
                            for (int t = 0; t < rank[i]; t++)
                                w *= B;
                            m[i][0] = p[0];
                            m[i][1] = p[1];
                            m[i][2] = 1;
                            m[i][3] = K * (p[0] * p[0] + p[1] * p[1]) + w;
                        }
                        /* rows (x y 1 l) = -(x y l 1), and in-circle = +(x y l 1). */
                        int ref = -det_sign(m, 4);
                        int got = cog_incircle_sos(q[0], q[1], q[2], q[3], idx[0], idx[1], idx[2],
                                                   idx[3]);
                        bool collinear = ref_orient2d(g[s[0]], g[s[1]], g[s[2]]) == 0 &&
                                         ref_orient2d(g[s[0]], g[s[1]], g[s[3]]) == 0;
                        if (collinear) {
                            assert_int_equal(got, 0);
                            continue;
                        }
                        ties += ref_incircle(g[s[0]], g[s[1]], g[s[2]], g[s[3]]) == 0;
                        assert_int_equal(got, ref);
                    }
    }
    assert_true(ties > 100);
}

static void test_sos_cube(void **state)
{
    (void)state;
    /* The eight corners of a cube are cospherical; the perturbation must
     * decide every tie the same way whatever the order of the arguments. */
    double c[8][3];
    for (int i = 0; i < 8; i++) {
        c[i][0] = i & 1;
        c[i][1] = (i >> 1) & 1;
        c[i][2] = (i >> 2) & 1;
    }
    int perm[5] = {0, 1, 2, 4, 7};
    const double *p[5];
    cog_index id[5];
    for (int i = 0; i < 5; i++) {
        p[i] = c[perm[i]];
        id[i] = perm[i];
    }
    assert_int_equal(cog_insphere(p[0], p[1], p[2], p[3], p[4]), 0);
    int base = cog_insphere_sos(p[0], p[1], p[2], p[3], p[4], id[0], id[1], id[2], id[3], id[4]);
    assert_int_not_equal(base, 0);
    /* Swapping two of the first four flips the orientation and the sign. */
    int sw = cog_insphere_sos(p[1], p[0], p[2], p[3], p[4], id[1], id[0], id[2], id[3], id[4]);
    assert_int_equal(sw, -base);
    /* The alternating property across all positions. */
    int sw2 = cog_insphere_sos(p[4], p[1], p[2], p[3], p[0], id[4], id[1], id[2], id[3], id[0]);
    assert_int_equal(sw2, -base);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_conventions),
        cmocka_unit_test(test_random_integer),
        cmocka_unit_test(test_lattice_forms),
        cmocka_unit_test(test_double_double_stage),
        cmocka_unit_test(test_ulp_apart),
        cmocka_unit_test(test_inexact_differences),
        cmocka_unit_test(test_fixed_stage),
        cmocka_unit_test(test_insphere_sos),
        cmocka_unit_test(test_incircle_sos),
        cmocka_unit_test(test_sos_cube),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
