/*
 * test_quality.c: the quality report (mesh_quality.c) against known answers
 * and against an independent recomputation.
 *
 * Hand-built meshes with answers known in closed form: the regular
 * tetrahedron (every dihedral angle acos(1/3)), a cube cut into the six
 * Kuhn tetrahedra (45, 60, 90 degrees; all eight corners cospherical, so
 * every interior facet is exactly on the Delaunay tie and every face
 * diagonal triangle has the fourth corner of its square on its diametral
 * sphere), a sliver, right and obtuse triangles, a vertex just inside and
 * just outside a facet's diametral sphere, and two cells whose shared
 * facet is, is just not, or is exactly on the edge of being locally
 * Delaunay; many disjoint cells with angles next to every multiple of 5
 * degrees (the report's thresholds) or random, against long-double angles.
 *
 * Meshes from the mesher (phantom at anisotropic spacing, two touching
 * balls, the 2D profile; with and without the optimisation): every figure
 * recomputed here by other methods, sharing no code with src/: dihedral
 * angles from the edge-perpendicular projections of the two opposite
 * vertices, triangle angles from the half-angle formula of the side
 * lengths, circumradii from the edge lengths (Crelle's formula for
 * tetrahedra, abc/4K for triangles), facet neighbours from vertex-to-cell
 * lists, in-sphere determinants exactly, in big integers on a common binary
 * exponent by a 24-term (6-term) permutation expansion, Gabriel by brute force over all
 * vertices. Where rounding can decide a figure either way (an angle within
 * 1e-7 degrees of a threshold, a distance within a relative 1e-10 of a
 * radius), the report must lie in
 * the interval the undecided cases span, and those must be few.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "mesh_quality_private.h"
#include "synth.h"
#include "testlib_geometry.h"

#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define DEG (180.0L / 3.141592653589793238462643383279502884L)

/* ---- hand-built meshes ----------------------------------------------------- */

static long double orient_ld(int dim, const double *const p[4])
{
    long double u[3], v[3], w[3];
    for (int d = 0; d < 3; d++) {
        u[d] = (long double)p[1][d] - p[0][d];
        v[d] = (long double)p[2][d] - p[0][d];
        w[d] = dim == 3 ? (long double)p[3][d] - p[0][d] : 0;
    }
    if (dim == 2)
        return u[0] * v[1] - u[1] * v[0];
    return u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) + u[2] * (v[0] * w[1] - v[1] * w[0]);
}

/* A mesh of label-1 cells (made positive) and the given facets; owned by
 * cog_mesh_free. */
static cog_mesh *hand_mesh(int dim, int nv, const double *xyz, int nc, const cog_index *cells, int nf,
                           const cog_index *facets)
{
    int K = dim + 1;
    cog_mesh *m = calloc(1, sizeof *m);
    assert_non_null(m);
    m->dim = dim;
    m->nvertex = nv;
    m->ncell = nc;
    m->nfacet = nf;
    m->xyz = calloc(3 * (size_t)nv + 1, sizeof *m->xyz);
    m->cells = calloc((size_t)K * nc + 1, sizeof *m->cells);
    m->cell_label = calloc((size_t)nc + 1, sizeof *m->cell_label);
    m->facets = calloc((size_t)dim * nf + 1, sizeof *m->facets);
    m->facet_face = calloc((size_t)nf + 1, sizeof *m->facet_face);
    m->facet_labels = calloc(2 * (size_t)nf + 1, sizeof *m->facet_labels);
    assert_true(m->xyz && m->cells && m->cell_label && m->facets && m->facet_face && m->facet_labels);
    memcpy(m->xyz, xyz, 3 * (size_t)nv * sizeof *xyz);
    memcpy(m->cells, cells, (size_t)K * nc * sizeof *cells);
    if (nf)
        memcpy(m->facets, facets, (size_t)dim * nf * sizeof *facets);
    for (int c = 0; c < nc; c++) {
        m->cell_label[c] = 1;
        cog_index *v = m->cells + (size_t)K * c;
        const double *p[4] = {m->xyz + 3 * (size_t)v[0], m->xyz + 3 * (size_t)v[1], m->xyz + 3 * (size_t)v[2],
                              m->xyz + 3 * (size_t)v[dim == 3 ? 3 : 0]};
        if (orient_ld(dim, p) < 0) {
            cog_index t = v[0];
            v[0] = v[1];
            v[1] = t;
        }
    }
    return m;
}

/* The report with a one-region geometry (label 1) on the box [lo, hi]. */
static void report(cog_mesh *m, double lo, double hi)
{
    cog_context ctx;
    cog_context_init(&ctx);
    double l[3] = {lo, lo, m->dim == 3 ? lo : 0}, h[3] = {hi, hi, m->dim == 3 ? hi : 0};
    cog_geometry *g = NULL;
    assert_int_equal(cog_trivial_geometry_create(&ctx, m->dim, l, h, 1, &g), COG_OK);
    cog_status st = cog_mesh_quality_report(&ctx, g, m);
    if (st != COG_OK)
        fail_msg("quality report: %s", ctx.message);
    cog_geometry_free(g);
}

static void expect_near(double got, double want, double tol, const char *what)
{
    if (!(fabs(got - want) <= tol))
        fail_msg("%s: %.12g, expected %.12g (within %g)", what, got, want, tol);
}

static void test_regular_tetrahedron(void **state)
{
    (void)state;
    const double x[] = {1, 1, 1, 1, -1, -1, -1, 1, -1, -1, -1, 1};
    const cog_index c[] = {0, 1, 2, 3};
    const cog_index f[] = {1, 2, 3, 0, 3, 2, 0, 1, 3, 0, 2, 1};
    cog_mesh *m = hand_mesh(3, 4, x, 1, c, 4, f);
    report(m, -2, 2);
    const cog_mesh_stats *s = &m->stats;
    double want = acos(1.0 / 3.0) * 180 / M_PI; /* 70.528779... */
    expect_near(s->min_angle, want, 1e-9, "min dihedral");
    expect_near(s->max_angle, want, 1e-9, "max dihedral");
    expect_near(want, 70.5287793655, 1e-9, "acos(1/3)");
    assert_int_equal(s->min_angle_histogram[7], 1);
    assert_int_equal(s->angle_under[0] + s->angle_under[1] + s->angle_under[2] + s->angle_over160, 0);
    /* R = sqrt(3), edges 2 sqrt(2). */
    expect_near(s->max_radius_edge, sqrt(6.0) / 4, 1e-12, "radius-edge");
    expect_near(s->mean_radius_edge, sqrt(6.0) / 4, 1e-12, "mean radius-edge");
    assert_int_equal(s->slivers, 0);
    expect_near(s->circumcentre_inside, 1, 0, "circumcentre inside");
    /* Each face's diametral sphere (radius 1.633) misses the fourth vertex
     * (2.309 away from the face). */
    assert_int_equal(s->boundary_facets, 4);
    assert_int_equal(s->gabriel_facets, 4);
    assert_int_equal(s->non_delaunay, 0);
    cog_mesh_free(m);
}

/* The cube [o, o+s]^3 cut into the six Kuhn tetrahedra along its diagonal
 * from corner 0 to corner 7 (corner index x + 2y + 4z). */
static cog_mesh *kuhn_cube(double o, double s)
{
    double x[24];
    for (int v = 0; v < 8; v++)
        for (int d = 0; d < 3; d++)
            x[3 * v + d] = (v >> d & 1) ? o + s : o;
    static const int perm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2}, {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
    cog_index c[24], f[36];
    int nf = 0;
    for (int t = 0; t < 6; t++) {
        int a = 1 << perm[t][0], b = a | 1 << perm[t][1];
        cog_index v[4] = {0, a, b, 7};
        memcpy(c + 4 * t, v, sizeof v);
        /* Facets on the cube's faces: all three corners share a bit. */
        for (int j = 0; j < 4; j++) {
            cog_index w[3];
            int n = 0;
            for (int i = 0; i < 4; i++)
                if (i != j)
                    w[n++] = v[i];
            for (int d = 0; d < 3; d++) {
                int b0 = w[0] >> d & 1;
                if ((w[1] >> d & 1) == b0 && (w[2] >> d & 1) == b0) {
                    memcpy(f + 3 * nf++, w, sizeof w);
                    break;
                }
            }
        }
    }
    assert_int_equal(nf, 12);
    return hand_mesh(3, 8, x, 6, c, nf, f);
}

static void test_kuhn_cube(void **state)
{
    (void)state;
    /* A side and corner that are not binary fractions: the corners are
     * still exactly cospherical (a box's eight corners always are), the
     * computed centres of the face spheres are not exact. */
    cog_mesh *m = kuhn_cube(0.3, 0.6);
    report(m, 0, 1);
    const cog_mesh_stats *s = &m->stats;
    expect_near(s->min_angle, 45, 1e-9, "min dihedral");
    expect_near(s->max_angle, 90, 1e-9, "max dihedral");
    assert_int_equal(s->min_angle_histogram[4], 6);
    assert_int_equal(s->angle_under[2] + s->angle_over160, 0);
    /* R = half the space diagonal, shortest edge the side. */
    expect_near(s->max_radius_edge, sqrt(3.0) / 2, 1e-12, "radius-edge");
    expect_near(s->mean_radius_edge, sqrt(3.0) / 2, 1e-12, "mean radius-edge");
    expect_near(s->circumcentre_inside, 1, 0, "circumcentre inside");
    /* The six interior facets are exact ties: not violations. */
    assert_int_equal(s->non_delaunay, 0);
    /* Every boundary triangle is half a square face; the square's fourth
     * corner is ON its diametral sphere, not inside. */
    assert_int_equal(s->boundary_facets, 12);
    assert_int_equal(s->gabriel_facets, 12);
    cog_mesh_free(m);
}

static void test_sliver(void **state)
{
    (void)state;
    /* A unit square with two opposite corners raised by h. */
    const double h = 1.0 / 64;
    const double x[] = {0, 0, 0, 1, 0, h, 1, 1, 0, 0, 1, h};
    const cog_index c[] = {0, 1, 2, 3};
    cog_mesh *m = hand_mesh(3, 4, x, 1, c, 0, NULL);
    report(m, 0, 1);
    const cog_mesh_stats *s = &m->stats;
    /* At the two diagonals: 180 - 2 atan(sqrt(2) h). */
    expect_near(s->max_angle, 180 - 2 * atan(sqrt(2.0) * h) * 180 / M_PI, 1e-9, "max dihedral");
    assert_true(s->max_angle > 177);
    assert_true(s->min_angle < 3);
    assert_int_equal(s->min_angle_histogram[0], 1);
    assert_int_equal(s->angle_under[0], 1);
    assert_int_equal(s->angle_under[1], 1);
    assert_int_equal(s->angle_under[2], 1);
    assert_int_equal(s->angle_over160, 1);
    /* Flat without a short edge: radius about sqrt(2)/2 over side 1. */
    assert_true(s->max_radius_edge > 0.7 && s->max_radius_edge < 0.72);
    assert_int_equal(s->slivers, 1);
    cog_mesh_free(m);
}

/* Flat with a short edge (a cap, not a sliver): tiny angles, a large
 * radius-edge ratio. */
static void test_flat_with_short_edge(void **state)
{
    (void)state;
    const double x[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0.01, 0.01, 0.001};
    const cog_index c[] = {0, 1, 2, 3};
    cog_mesh *m = hand_mesh(3, 4, x, 1, c, 0, NULL);
    report(m, 0, 1);
    assert_true(m->stats.min_angle < 1);
    assert_true(m->stats.max_radius_edge > 2);
    assert_int_equal(m->stats.angle_under[0], 1);
    assert_int_equal(m->stats.slivers, 0);
    cog_mesh_free(m);
}

static void test_triangles(void **state)
{
    (void)state;
    const double x[] = {0, 0, 0, 1, 0, 0, 0, 1, 0};
    const cog_index c[] = {0, 1, 2}, f[] = {0, 1, 1, 2, 2, 0};
    cog_mesh *m = hand_mesh(2, 3, x, 1, c, 3, f);
    report(m, 0, 1);
    const cog_mesh_stats *s = &m->stats;
    expect_near(s->min_angle, 45, 1e-9, "min angle");
    expect_near(s->max_angle, 90, 1e-9, "max angle");
    assert_int_equal(s->min_angle_histogram[4], 1);
    expect_near(s->max_radius_edge, sqrt(0.5), 1e-12, "radius-edge");
    /* The circumcentre is the hypotenuse's midpoint, in the box. */
    expect_near(s->circumcentre_inside, 1, 0, "circumcentre inside");
    assert_int_equal(s->slivers, 0);
    /* The right angle's vertex is ON the hypotenuse's diametral circle. */
    assert_int_equal(s->boundary_facets, 3);
    assert_int_equal(s->gabriel_facets, 3);
    cog_mesh_free(m);

    /* Obtuse: the apex is inside the long side's circle. */
    const double y[] = {0, 0, 0, 2, 0, 0, 1, 0.25, 0};
    m = hand_mesh(2, 3, y, 1, c, 3, f);
    report(m, 0, 2);
    expect_near(m->stats.max_angle, 2 * atan(4.0) * 180 / M_PI, 1e-9, "obtuse angle");
    expect_near(m->stats.min_angle, atan(0.25) * 180 / M_PI, 1e-9, "acute angle");
    assert_int_equal(m->stats.angle_under[0], 0);
    assert_int_equal(m->stats.angle_under[1], 1);
    assert_int_equal(m->stats.angle_over160, 0);
    assert_int_equal(m->stats.gabriel_facets, 2);
    cog_mesh_free(m);
}

/* Angles of a cell in long double, with atan2l: 2D the interior angles,
 * 3D the dihedral angle at each edge from the projections of the two
 * other vertices on the plane normal to it. */
static void angles_ld(int dim, const double *const p[4], long double *lo, long double *hi)
{
    *lo = 180;
    *hi = 0;
    if (dim == 2) {
        for (int i = 0; i < 3; i++) {
            const double *a = p[i], *b = p[(i + 1) % 3], *c = p[(i + 2) % 3];
            long double ux = (long double)b[0] - a[0], uy = (long double)b[1] - a[1];
            long double vx = (long double)c[0] - a[0], vy = (long double)c[1] - a[1];
            long double t = atan2l(fabsl(ux * vy - uy * vx), ux * vx + uy * vy) * DEG;
            *lo = fminl(*lo, t);
            *hi = fmaxl(*hi, t);
        }
        return;
    }
    for (int i = 0; i < 4; i++)
        for (int j = i + 1; j < 4; j++) {
            int k = -1, l = -1;
            for (int q = 0; q < 4; q++)
                if (q != i && q != j) {
                    if (k < 0)
                        k = q;
                    else
                        l = q;
                }
            long double e[3], u[3], v[3], ee = 0, ue = 0, ve = 0;
            for (int d = 0; d < 3; d++) {
                e[d] = (long double)p[j][d] - p[i][d];
                u[d] = (long double)p[k][d] - p[i][d];
                v[d] = (long double)p[l][d] - p[i][d];
                ee += e[d] * e[d];
                ue += u[d] * e[d];
                ve += v[d] * e[d];
            }
            long double dot = 0, cr[3];
            for (int d = 0; d < 3; d++) {
                u[d] -= ue / ee * e[d];
                v[d] -= ve / ee * e[d];
            }
            cr[0] = u[1] * v[2] - u[2] * v[1];
            cr[1] = u[2] * v[0] - u[0] * v[2];
            cr[2] = u[0] * v[1] - u[1] * v[0];
            for (int d = 0; d < 3; d++)
                dot += u[d] * v[d];
            long double t = atan2l(sqrtl(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]), dot) * DEG;
            *lo = fminl(*lo, t);
            *hi = fmaxl(*hi, t);
        }
}

/* Distance in degrees to the nearest multiple of 5. */
static long double off_threshold(long double a)
{
    long double r = fmodl(a, 5);
    return fminl(r, 5 - r);
}

/* The extremes and counts of many disjoint cells, each angle near one of
 * the report's thresholds (multiples of 5 degrees) or anywhere, against
 * the long-double angles: the counts are taken from cheap pseudo-angles
 * away from thresholds and from atan2 next to them, and both must agree
 * with the truth; so must the extremes. */
static void test_angle_thresholds(void **state)
{
    (void)state;
    for (int dim = 2; dim <= 3; dim++) {
        int K = dim + 1, nc = 0;
        double *x = calloc(3 * 4 * 2000, sizeof *x);
        cog_index *cells = calloc(4 * 2000, sizeof *cells);
        assert_true(x && cells);
        long double lo = 180, hi = 0;
        int64_t hist[18] = {0}, under[3] = {0}, over = 0;
        uint64_t seed = 99;
        for (int t = 0; t < 2000 && nc < 1500; t++) {
            double *q = x + 3 * (size_t)K * nc;
            if (dim == 2) {
                /* Isosceles, apex angle a degrees near k 5 + d. */
                static const double d[4] = {-1e-7, 1e-7, -3e-5, 3e-5};
                double a = 5.0 * (1 + t / 4 % 35) + d[t % 4], h = a / 2 / (180 / M_PI);
                double o = 3.0 * t;
                double v[9] = {o, 0, 0, o + cos(h), sin(h), 0, o + cos(h), -sin(h), 0};
                memcpy(q, v, sizeof v);
            } else {
                /* Random tetrahedra, some flat, some with a vertex near a face. */
                for (int i = 0; i < 12; i++) {
                    seed = seed * 6364136223846793005ull + 1442695040888963407ull;
                    q[i] = (double)(seed >> 11) * 0x1p-53 + (i % 3 == 0 ? 3.0 * t : 0);
                }
                if (t % 3 == 0)
                    for (int k = 0; k < 3; k++)
                        q[9 + k] = (q[k] + q[3 + k] + q[6 + k]) / 3 + (k == 2 ? 0.02 : 0);
            }
            const double *p[4] = {q, q + 3, q + 6, q + 9};
            long double a0, a1;
            angles_ld(dim, p, &a0, &a1);
            /* Rounding of the coordinates' angles, far below the 1e-7
             * offsets, may still put a triangle on a threshold exactly. */
            if (off_threshold(a0) < 1e-9L || off_threshold(a1) < 1e-9L || a0 < 1e-3L)
                continue;
            for (int i = 0; i < K; i++)
                cells[(size_t)K * nc + i] = K * nc + i;
            lo = fminl(lo, a0);
            hi = fmaxl(hi, a1);
            int bin = (int)(a0 / 10);
            hist[bin > 17 ? 17 : bin]++;
            under[0] += a0 < 10;
            under[1] += a0 < 15;
            under[2] += a0 < 20;
            over += a1 > 160;
            nc++;
        }
        assert_true(nc > 1000);
        cog_mesh *m = hand_mesh(dim, K * nc, x, nc, cells, 0, NULL);
        report(m, -1, 3 * 2000 + 2);
        const cog_mesh_stats *s = &m->stats;
        expect_near(s->min_angle, (double)lo, 1e-9, "least angle");
        expect_near(s->max_angle, (double)hi, 1e-9, "largest angle");
        for (int b = 0; b < 18; b++)
            assert_int_equal(s->min_angle_histogram[b], hist[b]);
        for (int k = 0; k < 3; k++)
            assert_int_equal(s->angle_under[k], under[k]);
        assert_int_equal(s->angle_over160, over);
        cog_mesh_free(m);
        free(x);
        free(cells);
    }
}

/* The base triangle (0,0,0) (1,0,0) (0,1,0) has its diametral sphere around
 * (1/2, 1/2, 0) with r^2 = 1/2; the apex above its centre at height z. */
static int64_t gabriel_base(double z)
{
    const double x[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0.5, 0.5, z};
    const cog_index c[] = {0, 1, 2, 3}, f[] = {0, 2, 1};
    cog_mesh *m = hand_mesh(3, 4, x, 1, c, 1, f);
    report(m, -1, 2);
    int64_t g = m->stats.gabriel_facets;
    assert_int_equal(m->stats.boundary_facets, 1);
    cog_mesh_free(m);
    return g;
}

static int64_t gabriel_segment(double y)
{
    const double x[] = {0, 0, 0, 2, 0, 0, 1, y, 0};
    const cog_index c[] = {0, 1, 2}, f[] = {0, 1};
    cog_mesh *m = hand_mesh(2, 3, x, 1, c, 1, f);
    report(m, -1, 3);
    int64_t g = m->stats.gabriel_facets;
    cog_mesh_free(m);
    return g;
}

static void test_gabriel_near_sphere(void **state)
{
    (void)state;
    double r = sqrt(0.5);
    assert_int_equal(gabriel_base(r * (1 - 1e-6)), 0);
    assert_int_equal(gabriel_base(r * (1 + 1e-6)), 1);
    /* Inside by 1e-9 of r^2: far more than rounding, so inside. */
    assert_int_equal(gabriel_base(sqrt(0.5 * (1 - 1e-9))), 0);
    assert_int_equal(gabriel_base(0.3), 0);
    assert_int_equal(gabriel_base(2), 1);
    /* Inside by less than the documented margin (1e-12 of r^2): on it. */
    assert_int_equal(gabriel_base(sqrt(0.5 * (1 - 1e-14))), 1);
    assert_int_equal(gabriel_segment(1 - 1e-6), 0);
    assert_int_equal(gabriel_segment(1 + 1e-6), 1);
    assert_int_equal(gabriel_segment(1), 1);
}

/* Two tetrahedra on the facet (0,0,0) (25,0,0) (0,25,0): apex (5,5,25)
 * above, (5,5,-z) below. The sphere of the upper one has centre
 * (12.5, 12.5, 8.5) and r^2 = 384.75: (5,5,-8) is on it exactly. */
static int64_t delaunay_pair(double z, bool negative)
{
    const double x[] = {0, 0, 0, 25, 0, 0, 0, 25, 0, 5, 5, 25, 5, 5, -z};
    const cog_index c[] = {0, 1, 2, 3, 0, 2, 1, 4};
    cog_mesh *m = hand_mesh(3, 5, x, 2, c, 0, NULL);
    if (negative) {
        /* The report does not rely on the orientation of cells. */
        for (int k = 0; k < 2; k++) {
            cog_index t = m->cells[4 * k];
            m->cells[4 * k] = m->cells[4 * k + 1];
            m->cells[4 * k + 1] = t;
        }
    }
    report(m, -30, 30);
    int64_t n = m->stats.non_delaunay;
    assert_int_equal(m->stats.non_delaunay_rounding, 0);
    cog_mesh_free(m);
    return n;
}

/* Triangles (0,0) (2,0) (1,1) and (0,0) (1,-w) (2,0); the circle of the
 * first is the unit circle around (1,0). */
static int64_t delaunay_pair2(double w)
{
    const double x[] = {0, 0, 0, 2, 0, 0, 1, 1, 0, 1, -w, 0};
    const cog_index c[] = {0, 1, 2, 0, 3, 1};
    cog_mesh *m = hand_mesh(2, 4, x, 2, c, 0, NULL);
    report(m, -3, 3);
    int64_t n = m->stats.non_delaunay;
    cog_mesh_free(m);
    return n;
}

static void test_delaunay_pairs(void **state)
{
    (void)state;
    for (int negative = 0; negative < 2; negative++) {
        assert_int_equal(delaunay_pair(7, negative), 1);
        assert_int_equal(delaunay_pair(8, negative), 0);
        assert_int_equal(delaunay_pair(9, negative), 0);
    }
    assert_int_equal(delaunay_pair2(0.75), 1);
    assert_int_equal(delaunay_pair2(1), 0);
    assert_int_equal(delaunay_pair2(1.25), 0);
}

/* ---- independent recomputation on meshes from the mesher ------------------- */

/* A figure that rounding may decide either way: the report must lie in
 * [sure, sure + unsure]. */
typedef struct window {
    int64_t sure, unsure;
} window;

static void count(window *w, long double x, long double limit, long double tol, bool below)
{
    if (fabsl(x - limit) <= tol)
        w->unsure++;
    else
        w->sure += below ? x < limit : x > limit;
}

static void expect_in(int64_t got, window w, const char *what, int64_t total)
{
    if (got < w.sure || got > w.sure + w.unsure)
        fail_msg("%s: report %lld, independent %lld (+ %lld undecided)", what, (long long)got, (long long)w.sure,
                 (long long)w.unsure);
    /* Exact ties are the normal case on lattice meshes (dihedral angles of
     * exactly 30 and 60 degrees, circumcentres exactly on a flat interface
     * halfway between voxel planes or on the box), and rounding decides
     * them either way, in the report as here. The window they open must
     * stay narrow, or the check says little. */
    if (w.unsure > 10 + total / 50)
        fail_msg("%s: %lld of %lld cases undecided", what, (long long)w.unsure, (long long)total);
}

static long double dist_ld(const double *a, const double *b, int dim)
{
    long double s = 0;
    for (int d = 0; d < dim; d++) {
        long double t = (long double)a[d] - b[d];
        s += t * t;
    }
    return sqrtl(s);
}

/* Angles of a cell, in degrees (6 dihedral or 3 interior): the dihedral at
 * edge ij from the two other vertices projected onto the plane
 * perpendicular to it; a triangle's from tan(A/2) = sqrt((s-b)(s-c) / (s(s-a))). */
static int angles_of(int dim, const double *const p[4], long double *ang)
{
    if (dim == 2) {
        long double e[3];
        for (int i = 0; i < 3; i++)
            e[i] = dist_ld(p[(i + 1) % 3], p[(i + 2) % 3], 2); /* opposite vertex i */
        long double s = (e[0] + e[1] + e[2]) / 2;
        for (int i = 0; i < 3; i++) {
            long double num = (s - e[(i + 1) % 3]) * (s - e[(i + 2) % 3]), den = s * (s - e[i]);
            ang[i] = 2 * atan2l(sqrtl(fmaxl(num, 0)), sqrtl(fmaxl(den, 0))) * DEG;
        }
        return 3;
    }
    int n = 0;
    for (int i = 0; i < 4; i++)
        for (int j = i + 1; j < 4; j++) {
            int k = 0, l;
            while (k == i || k == j)
                k++;
            l = 6 - i - j - k;
            long double e[3], u[3], v[3], ee = 0, ue = 0, ve = 0;
            for (int d = 0; d < 3; d++) {
                e[d] = (long double)p[j][d] - p[i][d];
                u[d] = (long double)p[k][d] - p[i][d];
                v[d] = (long double)p[l][d] - p[i][d];
                ee += e[d] * e[d];
            }
            for (int d = 0; d < 3; d++) {
                ue += u[d] * e[d];
                ve += v[d] * e[d];
            }
            for (int d = 0; d < 3; d++) {
                u[d] -= ue / ee * e[d];
                v[d] -= ve / ee * e[d];
            }
            long double cx = u[1] * v[2] - u[2] * v[1], cy = u[2] * v[0] - u[0] * v[2], cz = u[0] * v[1] - u[1] * v[0];
            long double dt = u[0] * v[0] + u[1] * v[1] + u[2] * v[2];
            ang[n++] = atan2l(sqrtl(cx * cx + cy * cy + cz * cz), dt) * DEG;
        }
    return 6;
}

/* Circumradius from the edge lengths: a triangle's abc / 4K; a
 * tetrahedron's sqrt(P) / 24V with P the product of (aA + bB + cC) and its
 * three sign changes, aA... the products of opposite edges (Crelle). */
static long double circumradius(int dim, const double *const p[4])
{
    if (dim == 2) {
        long double a = dist_ld(p[1], p[2], 2), b = dist_ld(p[0], p[2], 2), c = dist_ld(p[0], p[1], 2);
        long double k = fabsl(orient_ld(2, p)) / 2;
        return k > 0 ? a * b * c / (4 * k) : INFINITY;
    }
    long double x = dist_ld(p[0], p[1], 3) * dist_ld(p[2], p[3], 3);
    long double y = dist_ld(p[0], p[2], 3) * dist_ld(p[1], p[3], 3);
    long double z = dist_ld(p[0], p[3], 3) * dist_ld(p[1], p[2], 3);
    long double prod = (x + y + z) * (x + y - z) * (x - y + z) * (-x + y + z);
    long double vol = fabsl(orient_ld(3, p)) / 6;
    return vol > 0 ? sqrtl(fmaxl(prod, 0)) / (24 * vol) : INFINITY;
}

/* Circumcentre by Gaussian elimination with partial pivoting on
 * 2 (p_i - p_0) . c = |p_i|^2 - |p_0|^2. */
static bool circumcentre_ge(int dim, const double *const p[4], long double c[3])
{
    long double A[3][4];
    for (int i = 0; i < dim; i++) {
        long double rhs = 0;
        for (int d = 0; d < dim; d++) {
            A[i][d] = 2 * ((long double)p[i + 1][d] - p[0][d]);
            rhs += (long double)p[i + 1][d] * p[i + 1][d] - (long double)p[0][d] * p[0][d];
        }
        A[i][dim] = rhs;
    }
    for (int col = 0; col < dim; col++) {
        int piv = col;
        for (int r = col + 1; r < dim; r++)
            if (fabsl(A[r][col]) > fabsl(A[piv][col]))
                piv = r;
        if (A[piv][col] == 0)
            return false;
        for (int k = 0; k <= dim; k++) {
            long double t = A[col][k];
            A[col][k] = A[piv][k];
            A[piv][k] = t;
        }
        for (int r = 0; r < dim; r++) {
            if (r == col)
                continue;
            long double f = A[r][col] / A[col][col];
            for (int k = col; k <= dim; k++)
                A[r][k] -= f * A[col][k];
        }
    }
    for (int d = 0; d < 3; d++)
        c[d] = d < dim ? A[d][dim] / A[d][d] : 0;
    return true;
}

/* Exact integers, little-endian 32-bit limbs with a sign: enough for the
 * in-sphere determinant of doubles put on a common binary exponent. */
#define BIG_LIMBS 96
typedef struct big {
    int n, neg;
    uint32_t d[BIG_LIMBS];
} big;

static void big_norm(big *a)
{
    while (a->n > 0 && a->d[a->n - 1] == 0)
        a->n--;
    if (a->n == 0)
        a->neg = 0;
}

static int big_cmp_mag(const big *a, const big *b)
{
    if (a->n != b->n)
        return a->n < b->n ? -1 : 1;
    for (int i = a->n - 1; i >= 0; i--)
        if (a->d[i] != b->d[i])
            return a->d[i] < b->d[i] ? -1 : 1;
    return 0;
}

/* r = a + b (signed); r may be a or b. */
static void big_add(const big *a, const big *b, big *r)
{
    big t;
    memset(&t, 0, sizeof t);
    if (a->neg == b->neg) {
        uint64_t carry = 0;
        int n = a->n > b->n ? a->n : b->n;
        assert_true(n < BIG_LIMBS);
        for (int i = 0; i < n; i++) {
            uint64_t x = (uint64_t)(i < a->n ? a->d[i] : 0) + (i < b->n ? b->d[i] : 0) + carry;
            t.d[i] = (uint32_t)x;
            carry = x >> 32;
        }
        t.d[n] = (uint32_t)carry;
        t.n = n + 1;
        t.neg = a->neg;
    } else {
        const big *x = a, *y = b;
        if (big_cmp_mag(a, b) < 0) {
            x = b;
            y = a;
        }
        int64_t borrow = 0;
        for (int i = 0; i < x->n; i++) {
            int64_t v = (int64_t)x->d[i] - (i < y->n ? y->d[i] : 0) - borrow;
            borrow = v < 0;
            t.d[i] = (uint32_t)(v + (borrow ? ((int64_t)1 << 32) : 0));
        }
        t.n = x->n;
        t.neg = x->neg;
    }
    big_norm(&t);
    *r = t;
}

static void big_mul(const big *a, const big *b, big *r)
{
    big t;
    memset(&t, 0, sizeof t);
    assert_true(a->n + b->n <= BIG_LIMBS);
    for (int i = 0; i < a->n; i++) {
        uint64_t carry = 0;
        for (int j = 0; j < b->n; j++) {
            uint64_t x = (uint64_t)a->d[i] * b->d[j] + t.d[i + j] + carry;
            t.d[i + j] = (uint32_t)x;
            carry = x >> 32;
        }
        t.d[i + b->n] = (uint32_t)carry;
    }
    t.n = a->n + b->n;
    t.neg = a->neg ^ b->neg;
    big_norm(&t);
    *r = t;
}

/* The lowest binary exponent of x's mantissa (x = m 2^e, m < 2^53). */
static int low_exponent(double x)
{
    int ex;
    frexp(x, &ex);
    return ex - 53;
}

/* x / 2^E as an integer (exact: E is at most x's lowest exponent). */
static void big_from_double(double x, int E, big *r)
{
    memset(r, 0, sizeof *r);
    if (x == 0)
        return;
    int ex;
    double f = frexp(fabs(x), &ex);
    uint64_t m = (uint64_t)ldexp(f, 53);
    int shift = ex - 53 - E;
    assert_true(shift >= 0 && shift / 32 + 3 <= BIG_LIMBS);
    int w = shift / 32, b = shift % 32;
    /* m < 2^53 shifted by b < 32 bits spans at most three limbs. */
    uint64_t lo = (m & 0xffffffffu) << b, hi = (m >> 32) << b;
    r->d[w] = (uint32_t)lo;
    hi += lo >> 32;
    r->d[w + 1] = (uint32_t)hi;
    r->d[w + 2] = (uint32_t)(hi >> 32);
    r->n = w + 3;
    r->neg = x < 0;
    big_norm(r);
}

/* Sign of the determinant of the n x n matrix M, by the permutation
 * expansion (Heap's algorithm for the permutations, with their parity). */
static int big_det_sign(int n, big M[4][4])
{
    big det;
    memset(&det, 0, sizeof det);
    int idx[4] = {0, 1, 2, 3}, cnt[4] = {0, 0, 0, 0}, sign = 1, i = 0;
    for (;;) {
        big t = M[0][idx[0]];
        for (int r = 1; r < n; r++)
            big_mul(&t, &M[r][idx[r]], &t);
        if (sign < 0 && t.n)
            t.neg ^= 1;
        big_add(&det, &t, &det);
        while (i < n && cnt[i] >= i) {
            cnt[i] = 0;
            i++;
        }
        if (i >= n)
            break;
        int j = i % 2 ? cnt[i] : 0;
        int tmp = idx[j];
        idx[j] = idx[i];
        idx[i] = tmp;
        sign = -sign;
        cnt[i]++;
        i = 1;
    }
    return det.n == 0 ? 0 : det.neg ? -1 : 1;
}

/* Exactly: is e strictly inside the circumsphere (2D: circle) of cell p?
 * +1 inside, -1 outside, 0 on it or a flat cell. *rel gets |det| / L^(dim+2)
 * in long double, L the largest distance of p from e. */
static int insphere_exact(int dim, const double *const p[4], const double *e, long double *rel)
{
    int n = dim + 1, E = INT32_MAX;
    for (int i = 0; i < n; i++)
        for (int d = 0; d < dim; d++) {
            if (p[i][d] != 0 && low_exponent(p[i][d]) < E)
                E = low_exponent(p[i][d]);
            if (e[d] != 0 && low_exponent(e[d]) < E)
                E = low_exponent(e[d]);
        }
    big M[4][4], O[4][4], pe[4][3];
    long double L = 0, Ml[4][4];
    for (int i = 0; i < n; i++) {
        big lift, ev;
        memset(&lift, 0, sizeof lift);
        long double s = 0;
        for (int d = 0; d < dim; d++) {
            big x;
            big_from_double(p[i][d], E, &x);
            big_from_double(e[d], E, &ev);
            ev.neg ^= ev.n != 0;
            big_add(&x, &ev, &M[i][d]);
            pe[i][d] = x;
            big sq;
            big_mul(&M[i][d], &M[i][d], &sq);
            big_add(&lift, &sq, &lift);
            Ml[i][d] = (long double)p[i][d] - e[d];
            s += Ml[i][d] * Ml[i][d];
        }
        M[i][dim] = lift;
        Ml[i][dim] = s;
        L = fmaxl(L, sqrtl(s));
    }
    /* The cell's orientation: det(p_i - p_0), i = 1..dim. */
    for (int i = 1; i < n; i++)
        for (int d = 0; d < dim; d++) {
            big neg0 = pe[0][d];
            neg0.neg ^= neg0.n != 0;
            big_add(&pe[i][d], &neg0, &O[i - 1][d]);
        }
    int o = big_det_sign(dim, O), det = big_det_sign(n, M);
    /* Size in long double by cofactors of the lifted matrix (a rough
     * figure, only compared with 1e-10). */
    long double dl;
    if (dim == 2)
        dl = Ml[0][0] * (Ml[1][1] * Ml[2][2] - Ml[1][2] * Ml[2][1]) -
             Ml[0][1] * (Ml[1][0] * Ml[2][2] - Ml[1][2] * Ml[2][0]) +
             Ml[0][2] * (Ml[1][0] * Ml[2][1] - Ml[1][1] * Ml[2][0]);
    else {
        dl = 0;
        for (int c = 0; c < 4; c++) {
            int k[3], m = 0;
            for (int j = 0; j < 4; j++)
                if (j != c)
                    k[m++] = j;
            long double minor = Ml[1][k[0]] * (Ml[2][k[1]] * Ml[3][k[2]] - Ml[2][k[2]] * Ml[3][k[1]]) -
                                Ml[1][k[1]] * (Ml[2][k[0]] * Ml[3][k[2]] - Ml[2][k[2]] * Ml[3][k[0]]) +
                                Ml[1][k[2]] * (Ml[2][k[0]] * Ml[3][k[1]] - Ml[2][k[1]] * Ml[3][k[0]]);
            dl += (c & 1 ? -1 : 1) * Ml[0][c] * minor;
        }
    }
    *rel = fabsl(dl) / powl(L, dim + 2);
    if (o == 0 || det == 0)
        return 0;
    /* The lifted determinant is positive for e inside a positive triangle,
     * negative for e inside a positive tetrahedron. */
    return (dim == 2 ? det * o : -det * o) > 0 ? 1 : -1;
}

typedef struct incident {
    cog_index *start, *cell;
} incident;

static void incident_build(const cog_mesh *m, incident *in)
{
    int K = m->dim + 1;
    in->start = calloc((size_t)m->nvertex + 2, sizeof *in->start);
    in->cell = malloc((size_t)K * m->ncell * sizeof *in->cell);
    assert_true(in->start && in->cell);
    for (size_t i = 0; i < (size_t)K * m->ncell; i++)
        in->start[m->cells[i] + 2]++;
    for (cog_index v = 0; v < m->nvertex; v++)
        in->start[v + 2] += in->start[v + 1];
    for (cog_index c = 0; c < m->ncell; c++)
        for (int i = 0; i < K; i++)
            in->cell[in->start[m->cells[(size_t)K * c + i] + 1]++] = c;
}

static bool has_vertex(const cog_mesh *m, cog_index c, cog_index v)
{
    int K = m->dim + 1;
    for (int i = 0; i < K; i++)
        if (m->cells[(size_t)K * c + i] == v)
            return true;
    return false;
}

static void check_against_independent(const cog_mesh *m, const cog_geometry *g, const char *what)
{
    const cog_mesh_stats *s = &m->stats;
    int dim = m->dim, K = dim + 1;
    const long double atol = 1e-7L;
    window under[3] = {{0, 0}, {0, 0}, {0, 0}}, over = {0, 0}, sliver = {0, 0}, inside = {0, 0};
    window hist[18];
    memset(hist, 0, sizeof hist);
    long double amin_all = 180, amax_all = 0, re_max = 0, re_sum = 0;
    for (cog_index c = 0; c < m->ncell; c++) {
        const double *p[4];
        for (int i = 0; i < 4; i++)
            p[i] = m->xyz + 3 * (size_t)m->cells[(size_t)K * c + (i < K ? i : 0)];
        long double a[6];
        int na = angles_of(dim, p, a);
        long double lo = 180, hi = 0;
        for (int i = 0; i < na; i++) {
            lo = fminl(lo, a[i]);
            hi = fmaxl(hi, a[i]);
        }
        amin_all = fminl(amin_all, lo);
        amax_all = fmaxl(amax_all, hi);
        count(&under[0], lo, 10, atol, true);
        count(&under[1], lo, 15, atol, true);
        count(&under[2], lo, 20, atol, true);
        count(&over, hi, 160, atol, false);
        for (int b = 0; b < 18; b++) {
            bool in_bin = lo >= 10 * b && (lo < 10 * (b + 1) || b == 17);
            bool near = fabsl(lo - 10 * b) <= atol || fabsl(lo - 10 * (b + 1)) <= atol;
            if (near)
                hist[b].unsure++;
            else
                hist[b].sure += in_bin;
        }
        long double shortest = INFINITY;
        for (int i = 0; i < K; i++)
            for (int j = i + 1; j < K; j++)
                shortest = fminl(shortest, dist_ld(p[i], p[j], dim));
        long double re = circumradius(dim, p) / shortest;
        re_max = fmaxl(re_max, re);
        re_sum += isfinite(re) ? re : 0;
        if (dim == 3) {
            bool small = fabsl(lo - 5) <= atol, ratio = fabsl(re - 2) <= 1e-9L;
            if (small || ratio)
                sliver.unsure += (lo < 5 + atol) && (re < 2 + 1e-9L);
            else
                sliver.sure += lo < 5 && re < 2;
        }
        /* Circumcentre in the cell's own region: decided where the centre
         * and small moves of it all agree. */
        long double cc[3];
        if (circumcentre_ge(dim, p, cc)) {
            long double scale = circumradius(dim, p);
            int votes = 0, tries = 0;
            for (int t = 0; t < 2 * dim + 1; t++) {
                double x[3] = {(double)cc[0], (double)cc[1], (double)cc[2]};
                if (t > 0)
                    x[(t - 1) / 2] += (double)((t % 2 ? 1e-9L : -1e-9L) * scale);
                bool in_box = true;
                for (int d = 0; d < dim; d++)
                    in_box &= x[d] >= g->lo[d] && x[d] <= g->hi[d];
                int yes = 0;
                if (in_box) {
                    cog_node n;
                    cog_node_init(&n, x[0], x[1], dim == 3 ? x[2] : 0);
                    yes = cog_geometry_region(g, &n, NULL) == m->cell_label[c];
                }
                votes += yes;
                tries++;
            }
            if (votes == 0 || votes == tries)
                inside.sure += votes == tries;
            else
                inside.unsure++;
        }
    }
    char name[160];
    snprintf(name, sizeof name, "%s: min angle", what);
    expect_near(s->min_angle, (double)amin_all, 1e-6, name);
    snprintf(name, sizeof name, "%s: max angle", what);
    expect_near(s->max_angle, (double)amax_all, 1e-6, name);
    const char *names[3] = {"under 10", "under 15", "under 20"};
    for (int k = 0; k < 3; k++) {
        snprintf(name, sizeof name, "%s: cells %s", what, names[k]);
        expect_in(s->angle_under[k], under[k], name, m->ncell);
    }
    snprintf(name, sizeof name, "%s: cells over 160", what);
    expect_in(s->angle_over160, over, name, m->ncell);
    for (int b = 0; b < 18; b++) {
        snprintf(name, sizeof name, "%s: histogram bin %d", what, b);
        expect_in(s->min_angle_histogram[b], hist[b], name, m->ncell);
    }
    snprintf(name, sizeof name, "%s: slivers", what);
    expect_in(s->slivers, sliver, name, m->ncell);
    snprintf(name, sizeof name, "%s: circumcentres inside", what);
    expect_in((int64_t)llround(s->circumcentre_inside * (double)m->ncell), inside, name, m->ncell);
    /* Both circumradius formulas lose digits as the cell flattens, about
     * in proportion to the radius-edge ratio; the meshes here stay below
     * 10^3, so a relative 1e-6 is far above either's error. */
    assert_true(re_max < 1e3);
    snprintf(name, sizeof name, "%s: max radius-edge", what);
    expect_near(s->max_radius_edge, (double)re_max, 1e-6 * (double)re_max, name);
    snprintf(name, sizeof name, "%s: mean radius-edge", what);
    long double re_mean = re_sum / m->ncell;
    expect_near(s->mean_radius_edge, (double)re_mean, 1e-6 * (double)re_mean, name);

    /* Delaunay: neighbours across each facet from vertex-to-cell lists. */
    incident in;
    incident_build(m, &in);
    window bad = {0, 0}, rounding = {0, 0};
    int64_t interior = 0;
    for (cog_index c = 0; c < m->ncell; c++) {
        const cog_index *v = m->cells + (size_t)K * c;
        for (int j = 0; j < K; j++) {
            cog_index f0 = v[(j + 1) % K];
            cog_index other = COG_NONE;
            for (cog_index e = in.start[f0]; e < in.start[f0 + 1]; e++) {
                cog_index d = in.cell[e];
                if (d == c)
                    continue;
                bool all = true;
                for (int i = 0; i < K && all; i++)
                    if (i != j)
                        all = has_vertex(m, d, v[i]);
                if (all) {
                    other = d;
                    break;
                }
            }
            if (other == COG_NONE || other < c)
                continue;
            interior++;
            cog_index w = COG_NONE;
            for (int i = 0; i < K; i++)
                if (!has_vertex(m, c, m->cells[(size_t)K * other + i]))
                    w = m->cells[(size_t)K * other + i];
            const double *p[4];
            for (int i = 0; i < 4; i++)
                p[i] = m->xyz + 3 * (size_t)v[i < K ? i : 0];
            long double rel;
            int r = insphere_exact(dim, p, m->xyz + 3 * (size_t)w, &rel);
            if (r > 0) {
                bad.sure++;
                count(&rounding, rel, 1e-10L, 1e-11L, true);
            }
        }
    }
    free(in.start);
    free(in.cell);
    snprintf(name, sizeof name, "%s: non-Delaunay facets", what);
    expect_in(s->non_delaunay, bad, name, interior);
    snprintf(name, sizeof name, "%s: rounding-size violations", what);
    expect_in(s->non_delaunay_rounding, rounding, name, interior);

    /* Gabriel by brute force; the centre of a triangle's diametral sphere
     * from barycentric weights a^2 (b^2 + c^2 - a^2), ... */
    window gab = {0, 0};
    for (cog_index f = 0; f < m->nfacet; f++) {
        const cog_index *fv = m->facets + (size_t)dim * f;
        long double c[3] = {0, 0, 0}, r2;
        if (dim == 2) {
            for (int d = 0; d < 2; d++)
                c[d] = ((long double)m->xyz[3 * (size_t)fv[0] + d] + m->xyz[3 * (size_t)fv[1] + d]) / 2;
        } else {
            const double *q[3] = {m->xyz + 3 * (size_t)fv[0], m->xyz + 3 * (size_t)fv[1], m->xyz + 3 * (size_t)fv[2]};
            long double l2[3], wsum = 0, wt[3];
            for (int i = 0; i < 3; i++) {
                long double t = dist_ld(q[(i + 1) % 3], q[(i + 2) % 3], 3);
                l2[i] = t * t;
            }
            for (int i = 0; i < 3; i++) {
                wt[i] = l2[i] * (l2[(i + 1) % 3] + l2[(i + 2) % 3] - l2[i]);
                wsum += wt[i];
            }
            assert_true(wsum > 0);
            for (int i = 0; i < 3; i++)
                for (int d = 0; d < 3; d++)
                    c[d] += wt[i] / wsum * q[i][d];
        }
        r2 = 0;
        for (int d = 0; d < dim; d++) {
            long double t = m->xyz[3 * (size_t)fv[0] + d] - c[d];
            r2 += t * t;
        }
        int state = 1; /* 1 Gabriel, 0 undecided, -1 not */
        for (cog_index v = 0; v < m->nvertex && state != -1; v++) {
            if (v == fv[0] || v == fv[1] || (dim == 3 && v == fv[2]))
                continue;
            long double d2 = 0;
            for (int d = 0; d < dim; d++) {
                long double t = m->xyz[3 * (size_t)v + d] - c[d];
                d2 += t * t;
            }
            if (d2 < r2 * (1 - 1e-10L))
                state = -1;
            else if (d2 < r2 * (1 - 1e-14L))
                state = 0;
        }
        if (state == 0)
            gab.unsure++;
        else
            gab.sure += state == 1;
    }
    snprintf(name, sizeof name, "%s: Gabriel facets", what);
    assert_int_equal(s->boundary_facets, m->nfacet);
    expect_in(s->gabriel_facets, gab, name, m->nfacet);
    print_message("%s: %d cells, angles %.3f-%.3f, under 10/15/20: %lld/%lld/%lld, over 160: %lld, %lld of %lld "
                  "facets non-Delaunay (%lld rounding-size), %lld of %lld Gabriel (%lld undecided here)\n",
                  what, (int)m->ncell, s->min_angle, s->max_angle, (long long)s->angle_under[0],
                  (long long)s->angle_under[1], (long long)s->angle_under[2], (long long)s->angle_over160,
                  (long long)s->non_delaunay, (long long)interior, (long long)s->non_delaunay_rounding,
                  (long long)s->gabriel_facets, (long long)s->boundary_facets, (long long)gab.unsure);
}

static void mesh_and_check(const char *shape, int nx, int ny, int nz, const double spacing[3])
{
    cog_labelgrid *grid = NULL;
    cog_geometry *geo = NULL;
    tg_synth(shape, nx, ny, nz, spacing, NULL, NULL, &grid, &geo);
    cog_context ctx;
    cog_context_init(&ctx);
    for (int optimize = 0; optimize <= 1; optimize++) {
        cog_mesh_options o;
        cog_mesh_options_init(&o);
        for (int d = 0; d < 3; d++)
            o.boundary_axis[d] = grid->spacing[d];
        o.face_table = grid;
        o.optimize = optimize;
        cog_mesh *m = NULL;
        cog_status st = cog_mesh_generate(&ctx, geo, &o, &m);
        if (st != COG_OK)
            fail_msg("%s: %s: %s", shape, cog_status_string(st), ctx.message);
        char what[64];
        snprintf(what, sizeof what, "%s%s", shape, optimize ? " optimised" : " raw");
        check_against_independent(m, geo, what);
        cog_mesh_free(m);
    }
    cog_geometry_free(geo);
    cog_labelgrid_free(grid);
}

static void test_phantom_anisotropic(void **state)
{
    (void)state;
    const double sp[3] = {0.6, 0.6, 1.3};
    mesh_and_check("phantom", 32, 32, 24, sp);
}

static void test_touching(void **state)
{
    (void)state;
    const double sp[3] = {1, 1, 1};
    mesh_and_check("touching", 28, 28, 28, sp);
}

static void test_profile(void **state)
{
    (void)state;
    const double sp[3] = {0.7, 0.3, 1};
    mesh_and_check("profile", 100, 60, 1, sp);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_regular_tetrahedron),
        cmocka_unit_test(test_kuhn_cube),
        cmocka_unit_test(test_sliver),
        cmocka_unit_test(test_flat_with_short_edge),
        cmocka_unit_test(test_triangles),
        cmocka_unit_test(test_angle_thresholds),
        cmocka_unit_test(test_gabriel_near_sphere),
        cmocka_unit_test(test_delaunay_pairs),
        cmocka_unit_test(test_phantom_anisotropic),
        cmocka_unit_test(test_touching),
        cmocka_unit_test(test_profile),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
