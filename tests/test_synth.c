/*
 * test_synth.c: the synthetic shapes against their own ground truth, and
 * the image writers against libtiff and OpenImageIO read-back.
 *
 * Truth checks are independent of the closed forms they check: volumes
 * against box-clipped voxel counts (trapezoid weights on the box faces),
 * interface areas against the volume of the thin tube {distance < eps}
 * (2 eps S to third order, so areas and distance functions check each
 * other), 2D lengths against a Cauchy-Crofton line count, components by
 * flood fill, genus by the Euler characteristic of the voxel complex; the
 * abdomen's volumes and areas against line integrals of exact chords.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>

#include <cmocka.h>

#include "image_write.h"
#include "io_private.h"
#include "synth.h"
#include "testlib_geometry.h"
#include "testlib_scratch.h"

#include <dirent.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <tiffio.h>

static const char *const shapes3d[] = {"sphere", "shells", "touching", "torus", "layers", "plate", "blobs", "phantom"};
static const char *const shapes2d[] = {"sphere", "shells", "touching", "layers", "plate", "blobs", "profile"};

static void params(cog_synth_params *p, const char *shape, int nx, int ny, int nz)
{
    cog_synth_params_init(p);
    snprintf(p->shape, sizeof p->shape, "%s", shape);
    p->n[0] = nx;
    p->n[1] = ny;
    p->n[2] = nz;
}

static cog_labelgrid *generate(const cog_synth_params *p, cog_synth_truth *t)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = NULL;
    if (cog_synth_generate(&ctx, p, &g, t) != COG_OK)
        fail_msg("generating %s: %s", p->shape, ctx.message);
    return g;
}

static size_t vidx(const cog_labelgrid *g, int i, int j, int k)
{
    return (size_t)i + (size_t)g->nx * ((size_t)j + (size_t)g->ny * (size_t)k);
}

/* Volume of label v inside the box spanned by the voxel centres: voxels
 * on the box faces count half, on edges a quarter, at corners an eighth. */
static double clipped_volume(const cog_labelgrid *g, int32_t v)
{
    double sum = 0;
    for (int k = 0; k < g->nz; k++)
        for (int j = 0; j < g->ny; j++)
            for (int i = 0; i < g->nx; i++) {
                if (cog_labelgrid_get(g, vidx(g, i, j, k)) != v)
                    continue;
                double w = (i == 0 || i == g->nx - 1 ? 0.5 : 1.0) * (j == 0 || j == g->ny - 1 ? 0.5 : 1.0);
                if (g->nz > 1)
                    w *= k == 0 || k == g->nz - 1 ? 0.5 : 1.0;
                sum += w;
            }
    return sum * g->spacing[0] * g->spacing[1] * (g->nz > 1 ? g->spacing[2] : 1.0);
}

static void test_volumes(void **state)
{
    (void)state;
    for (int dim = 2; dim <= 3; dim++) {
        int ns = dim == 3 ? 8 : 7;
        for (int s = 0; s < ns; s++) {
            cog_synth_params p;
            if (dim == 3)
                params(&p, shapes3d[s], 64, 60, 56);
            else
                params(&p, shapes2d[s], 300, 220, 1);
            cog_synth_truth t;
            cog_labelgrid *g = generate(&p, &t);
            double h = fmax(p.spacing[0], p.spacing[1]);
            double total = 0;
            assert_int_equal(g->nlabel, t.nlabel);
            for (int l = 0; l < t.nlabel; l++) {
                const cog_synth_label_truth *e = &t.label[l];
                total += e->volume;
                double got = clipped_volume(g, e->label);
                /* The sampling error of a smooth boundary is far below a
                 * tenth of a voxel layer over the whole surface. */
                double bound = 0.1 * h * e->surface;
                if (fabs(got - e->volume) > bound)
                    fail_msg("%s %dD label %d: voxel volume %g, analytic %g, allowed error %g", p.shape, dim,
                             (int)e->label, got, e->volume, bound);
                assert_true(e->components >= 1);
            }
            assert_float_equal(total, t.box_volume, 1e-9 * t.box_volume);
            /* Every touching pair is a face of the voxel grid and back. */
            assert_int_equal(g->nface, t.npair);
            for (int k = 0; k < t.npair; k++)
                assert_int_not_equal(cog_labelgrid_face_id(g, t.pair[k].a, t.pair[k].b), COG_NONE);
            cog_labelgrid_free(g);
        }
    }
}

static void test_volume_convergence(void **state)
{
    (void)state;
    static const char *const conv[] = {"sphere", "torus", "shells", "phantom"};
    for (int s = 0; s < 4; s++) {
        double err[2];
        for (int r = 0; r < 2; r++) {
            int n = r == 0 ? 32 : 128;
            cog_synth_params p;
            params(&p, conv[s], n, n, n);
            /* Same physical box at both resolutions. */
            for (int d = 0; d < 3; d++)
                p.spacing[d] = 127.0 / (n - 1);
            cog_synth_truth t;
            cog_labelgrid *g = generate(&p, &t);
            double worst = 0;
            for (int l = 0; l < t.nlabel; l++) {
                if (t.label[l].label == 0)
                    continue;
                double got = clipped_volume(g, t.label[l].label);
                worst = fmax(worst, fabs(got - t.label[l].volume) / t.label[l].volume);
            }
            err[r] = worst;
            cog_labelgrid_free(g);
        }
        if (!(err[1] < 0.01 && err[1] < err[0]))
            fail_msg("%s: worst relative volume error %g at 32^3, %g at 128^3", conv[s], err[0], err[1]);
    }
}

static void test_anisotropic(void **state)
{
    (void)state;
    /* CT-like slices four times thicker than the pixels. */
    static const char *const an[] = {"sphere", "torus", "touching", "layers", "phantom", "plate"};
    for (int s = 0; s < 6; s++) {
        cog_synth_params p;
        params(&p, an[s], 120, 110, 40);
        p.spacing[0] = 0.5;
        p.spacing[1] = 0.5;
        p.spacing[2] = 2.0;
        cog_synth_truth t;
        cog_labelgrid *g = generate(&p, &t);
        for (int l = 0; l < t.nlabel; l++) {
            double got = clipped_volume(g, t.label[l].label);
            double bound = 0.1 * 2.0 * t.label[l].surface;
            if (fabs(got - t.label[l].volume) > bound)
                fail_msg("%s label %d: voxel volume %g, analytic %g", p.shape, (int)t.label[l].label, got,
                         t.label[l].volume);
        }
        if (strcmp(an[s], "plate") == 0) {
            /* Exactly two voxel layers thick, and no voxel of it missing. */
            assert_float_equal(clipped_volume(g, 1), t.label[1].volume, 1e-9 * t.label[1].volume);
        }
        cog_labelgrid_free(g);
    }
}

/* Connected components of label v, 6-connected (4 in 2D). */
static int count_components(const cog_labelgrid *g, int32_t v)
{
    size_t n = cog_labelgrid_voxels(g);
    uint8_t *seen = calloc(n, 1);
    size_t *stack = malloc(n * sizeof *stack);
    assert_non_null(seen);
    assert_non_null(stack);
    int comps = 0;
    for (size_t start = 0; start < n; start++) {
        if (seen[start] || cog_labelgrid_get(g, start) != v)
            continue;
        comps++;
        size_t top = 0;
        stack[top++] = start;
        seen[start] = 1;
        while (top) {
            size_t c = stack[--top];
            int i = (int)(c % (size_t)g->nx), j = (int)(c / (size_t)g->nx % (size_t)g->ny);
            int k = (int)(c / ((size_t)g->nx * (size_t)g->ny));
            const int off[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
            for (int d = 0; d < 6; d++) {
                int a = i + off[d][0], b = j + off[d][1], e = k + off[d][2];
                if (a < 0 || b < 0 || e < 0 || a >= g->nx || b >= g->ny || e >= g->nz)
                    continue;
                size_t q = vidx(g, a, b, e);
                if (!seen[q] && cog_labelgrid_get(g, q) == v) {
                    seen[q] = 1;
                    stack[top++] = q;
                }
            }
        }
    }
    free(seen);
    free(stack);
    return comps;
}

static void test_components(void **state)
{
    (void)state;
    for (int dim = 2; dim <= 3; dim++) {
        int ns = dim == 3 ? 8 : 7;
        for (int s = 0; s < ns; s++) {
            cog_synth_params p;
            if (dim == 3)
                params(&p, shapes3d[s], 64, 64, 64);
            else
                params(&p, shapes2d[s], 256, 200, 1);
            cog_synth_truth t;
            cog_labelgrid *g = generate(&p, &t);
            for (int l = 0; l < t.nlabel; l++) {
                int c = count_components(g, t.label[l].label);
                if (c != t.label[l].components)
                    fail_msg("%s %dD label %d: %d components in the grid, %d in the truth", p.shape, dim,
                             (int)t.label[l].label, c, (int)t.label[l].components);
            }
            cog_labelgrid_free(g);
        }
    }
    /* The blobs are really 50, whatever the seed, and the seed matters. */
    cog_synth_params p;
    params(&p, "blobs", 64, 64, 64);
    cog_synth_truth t;
    cog_labelgrid *a = generate(&p, &t);
    p.seed = 12345;
    cog_labelgrid *b = generate(&p, &t);
    assert_int_equal(count_components(b, 1), 50);
    assert_int_equal(t.label[1].components, 50);
    size_t n = cog_labelgrid_voxels(a), diff = 0;
    for (size_t i = 0; i < n; i++)
        diff += cog_labelgrid_get(a, i) != cog_labelgrid_get(b, i);
    assert_true(diff > 100);
    cog_labelgrid_free(b);
    p.seed = 1;
    b = generate(&p, &t);
    int32_t *va = tg_values(a, 0, n), *vb = tg_values(b, 0, n);
    assert_memory_equal(va, vb, n * sizeof(int32_t));
    free(va);
    free(vb);
    cog_labelgrid_free(a);
    cog_labelgrid_free(b);
}

/* Euler characteristic of the union of the closed voxel cubes of label v:
 * every vertex, edge, face and cube of the complex counted once with sign
 * (-1)^dimension, on the doubled lattice where a cell's dimension is the
 * number of its odd coordinates. */
static long euler_voxels(const cog_labelgrid *g, int32_t v)
{
    size_t X = 2 * (size_t)g->nx + 1, Y = 2 * (size_t)g->ny + 1, Z = 2 * (size_t)g->nz + 1;
    uint8_t *cell = calloc(X * Y * Z, 1);
    assert_non_null(cell);
    for (int k = 0; k < g->nz; k++)
        for (int j = 0; j < g->ny; j++)
            for (int i = 0; i < g->nx; i++)
                if (cog_labelgrid_get(g, vidx(g, i, j, k)) == v)
                    for (int c = 0; c < 3; c++)
                        for (int b = 0; b < 3; b++)
                            for (int a = 0; a < 3; a++)
                                cell[(2 * (size_t)i + a) + X * ((2 * (size_t)j + b) + Y * (2 * (size_t)k + c))] = 1;
    long chi = 0;
    for (size_t z = 0; z < Z; z++)
        for (size_t y = 0; y < Y; y++)
            for (size_t x = 0; x < X; x++)
                if (cell[x + X * (y + Y * z)])
                    chi += ((x & 1) + (y & 1) + (z & 1)) % 2 ? -1 : 1;
    free(cell);
    return chi;
}

static void test_genus(void **state)
{
    (void)state;
    /* Solids without cavities: the boundary of each component is one
     * surface of genus 1 - chi(component). */
    static const struct {
        const char *shape;
        int32_t label;
    } cases[] = {{"torus", 1}, {"sphere", 1}, {"touching", 1}, {"touching", 2}, {"blobs", 1},
                 {"plate", 1}, {"shells", 1}, {"shells", 3}, {"phantom", 5}, {"phantom", 7}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        cog_synth_params p;
        params(&p, cases[c].shape, 64, 64, 48);
        cog_synth_truth t;
        cog_labelgrid *g = generate(&p, &t);
        const cog_synth_label_truth *e = NULL;
        for (int l = 0; l < t.nlabel; l++)
            if (t.label[l].label == cases[c].label)
                e = &t.label[l];
        assert_non_null(e);
        long chi = euler_voxels(g, cases[c].label);
        long genus = e->components - chi;
        if (strcmp(cases[c].shape, "shells") == 0 && cases[c].label == 3) {
            /* A spherical shell: chi = 2, two boundary spheres of genus 0. */
            assert_int_equal(chi, 2);
            genus = 2 - chi;
        }
        if (genus != e->genus)
            fail_msg("%s label %d: Euler characteristic %ld gives genus %ld, truth says %d", p.shape,
                     (int)cases[c].label, chi, genus, (int)e->genus);
        cog_labelgrid_free(g);
    }
    cog_synth_params p;
    params(&p, "torus", 64, 64, 48);
    cog_synth_truth t;
    cog_labelgrid *g = generate(&p, &t);
    assert_int_equal(t.label[1].genus, 1);
    assert_int_equal(euler_voxels(g, 1), 0);
    cog_labelgrid_free(g);
}

static void test_label_at(void **state)
{
    (void)state;
    for (int s = 0; s < 8; s++) {
        cog_synth_params p;
        params(&p, shapes3d[s], 72, 66, 40);
        p.spacing[2] = 1.5;
        p.origin[0] = -7.25;
        p.origin[2] = 3.5;
        p.type = COG_SAMPLE_I16;
        p.label_scale = -300;
        cog_synth_truth t;
        cog_labelgrid *g = generate(&p, &t);
        assert_float_equal(g->origin[0], -7.25, 0);
        assert_float_equal(g->spacing[2], 1.5, 0);
        assert_int_equal(g->type, COG_SAMPLE_I16);
        for (int l = 0; l + 1 < t.nlabel; l++)
            assert_true(t.label[l].label < t.label[l + 1].label);
        for (int q = 0; q < 40; q++) {
            int i = (q * 7919) % g->nx, j = (q * 104729) % g->ny, k = (q * 1299709) % g->nz;
            double x[3] = {p.origin[0] + i * p.spacing[0], p.origin[1] + j * p.spacing[1],
                           p.origin[2] + k * p.spacing[2]};
            assert_int_equal(cog_synth_label_at(&p, x), cog_labelgrid_get(g, vidx(g, i, j, k)));
        }
        cog_labelgrid_free(g);
    }
    cog_synth_params p;
    params(&p, "nosuchshape", 10, 10, 10);
    double x[3] = {0, 0, 0};
    assert_int_equal(cog_synth_label_at(&p, x), INT32_MIN);
    assert_true(isnan(cog_synth_surface_distance(&p, x)));
}

static void test_bad_params(void **state)
{
    (void)state;
    static const struct {
        const char *shape;
        int n[3];
        cog_sample_type type;
        int scale;
        const char *needle;
    } cases[] = {{"nosuch", {32, 32, 32}, COG_SAMPLE_U8, 1, "unknown"},
                 {"torus", {32, 32, 1}, COG_SAMPLE_U8, 1, "3D only"},
                 {"profile", {32, 32, 32}, COG_SAMPLE_U8, 1, "2D only"},
                 {"sphere", {2, 32, 32}, COG_SAMPLE_U8, 1, "at least 3 voxels"},
                 {"shells", {32, 32, 32}, COG_SAMPLE_U8, 100, "does not fit"},
                 {"phantom", {32, 32, 32}, COG_SAMPLE_I8, 20, "does not fit"},
                 {"sphere", {32, 32, 32}, COG_SAMPLE_U8, 0, "must not be 0"},
                 {"blobs", {20, 20, 20}, COG_SAMPLE_U8, 1, "could place only"},
                 {"abdomen", {64, 64, 64}, COG_SAMPLE_U8, 1, "too small for its vessel tree"},
                 {"abdomen", {200, 160, 1}, COG_SAMPLE_U8, 1, "3D only"},
                 {"abdomen", {132, 106, 106}, COG_SAMPLE_U8, 64, "does not fit"}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        cog_synth_params p;
        params(&p, cases[c].shape, cases[c].n[0], cases[c].n[1], cases[c].n[2]);
        p.type = cases[c].type;
        p.label_scale = cases[c].scale;
        cog_context ctx;
        cog_context_init(&ctx);
        cog_labelgrid *g = (cog_labelgrid *)&ctx;
        assert_int_equal(cog_synth_generate(&ctx, &p, &g, NULL), COG_ERR_ARG);
        assert_null(g);
        if (!strstr(ctx.message, cases[c].needle))
            fail_msg("case %zu: message \"%s\" lacks \"%s\"", c, ctx.message, cases[c].needle);
    }
}

/* Interface points found by bisection between voxel centres of different
 * labels must have distance ~0; the distance is 1-Lipschitz; and the tube
 * {distance < eps} has volume 2 eps S (its curvature terms cancel between
 * the two sides), which checks the analytic areas. */
static void test_distance(void **state)
{
    (void)state;
    for (int dim = 2; dim <= 3; dim++) {
        int ns = dim == 3 ? 8 : 7;
        for (int s = 0; s < ns; s++) {
            const char *shape = dim == 3 ? shapes3d[s] : shapes2d[s];
            cog_synth_params p;
            int slow = strcmp(shape, "layers") == 0 || strcmp(shape, "profile") == 0;
            if (dim == 3)
                params(&p, shape, 64, 64, 64);
            else
                params(&p, shape, 400, 300, 1);
            cog_synth_shape *sh = malloc(sizeof *sh);
            assert_non_null(sh);
            assert_int_equal(cog_synth_shape_init(NULL, &p, sh), COG_OK);
            const cog_synth_truth *t = &sh->truth;

            /* Bisection along x between neighbouring samples. */
            int found = 0;
            uint64_t rng = 88172645463325252ull;
            for (int q = 0; q < 40000 && found < 60; q++) {
                double x[3], y[3];
                for (int d = 0; d < 3; d++) {
                    rng ^= rng << 13;
                    rng ^= rng >> 7;
                    rng ^= rng << 17;
                    double u = (double)(rng >> 11) * 0x1.0p-53;
                    x[d] = t->box_lo[d] + u * (t->box_hi[d] - t->box_lo[d]);
                    y[d] = x[d];
                }
                int ax = q % dim;
                y[ax] += p.spacing[ax];
                int32_t la = cog_synth_shape_label(sh, x), lb = cog_synth_shape_label(sh, y);
                if (la == lb || y[ax] > t->box_hi[ax])
                    continue;
                double a = 0, b = 1, z[3];
                for (int it = 0; it < 60; it++) {
                    double m = 0.5 * (a + b);
                    memcpy(z, x, sizeof z);
                    z[ax] += m * p.spacing[ax];
                    if (cog_synth_shape_label(sh, z) == la)
                        a = m;
                    else
                        b = m;
                }
                memcpy(z, x, sizeof z);
                z[ax] += a * p.spacing[ax];
                double dz = cog_synth_shape_distance(sh, z);
                if (!(dz < 1e-7 * p.spacing[ax]))
                    fail_msg("%s %dD: interface point (%g, %g, %g) between labels %d and %d has distance %g", shape,
                             dim, z[0], z[1], z[2], (int)la, (int)lb, dz);
                assert_true(cog_synth_shape_distance(sh, x) <= p.spacing[0] * (1 + 1e-9));
                found++;
            }
            if (found < 20)
                fail_msg("%s %dD: only %d interface crossings found", shape, dim, found);

            /* Lipschitz and tube volume on a sampling lattice. */
            int m = dim == 3 ? (slow ? 40 : 96) : (slow ? 300 : 600);
            int mz = dim == 3 ? m : 1;
            double step[3], eps, tube = 0, prev = -1, prevx[3] = {0, 0, 0};
            for (int d = 0; d < 3; d++)
                step[d] = d < dim ? (t->box_hi[d] - t->box_lo[d]) / m : 0;
            eps = 1.5 * fmax(step[0], step[1]);
            double cellv = step[0] * step[1] * (dim == 3 ? step[2] : 1.0);
            for (int k = 0; k < mz; k++)
                for (int j = 0; j < m; j++)
                    for (int i = 0; i < m; i++) {
                        /* Jittered (stratified) samples: a plain lattice
                         * aliases with axis-aligned interfaces. */
                        double x[3];
                        for (int d = 0; d < 3; d++) {
                            rng ^= rng << 13;
                            rng ^= rng >> 7;
                            rng ^= rng << 17;
                            double u = (double)(rng >> 11) * 0x1.0p-53;
                            int c = d == 0 ? i : d == 1 ? j : k;
                            x[d] = t->box_lo[d] + (c + u) * step[d];
                        }
                        double d = cog_synth_shape_distance(sh, x);
                        if (d < eps)
                            tube += cellv;
                        if (prev >= 0) {
                            double len = sqrt((x[0] - prevx[0]) * (x[0] - prevx[0]) +
                                              (x[1] - prevx[1]) * (x[1] - prevx[1]) +
                                              (x[2] - prevx[2]) * (x[2] - prevx[2]));
                            if (fabs(d - prev) > len * (1 + 1e-9) + 1e-12)
                                fail_msg("%s %dD: distance jumps by %g over %g", shape, dim, fabs(d - prev), len);
                        }
                        prev = d;
                        memcpy(prevx, x, sizeof x);
                    }
            double area = 0;
            for (int k = 0; k < t->npair; k++)
                area += t->pair[k].area;
            double est = tube / (2 * eps);
            /* Junction lines (triple lines, the box faces where layers
             * end) and lattice noise make the estimate good to a few %. */
            double tol = strcmp(shape, "blobs") == 0 ? 0.08 : 0.04;
            if (getenv("COG_SYNTH_VERBOSE"))
                fprintf(stderr, "%s %dD tube %g truth %g (%+.3f%%)\n", shape, dim, est, area, 100 * (est - area) / area);
            if (fabs(est - area) > tol * area && !getenv("COG_SYNTH_VERBOSE"))
                fail_msg("%s %dD: tube estimate of the interface measure %g, truth %g (%.2f%%)", shape, dim, est, area,
                         100 * (est - area) / area);
            free(sh);
        }
    }
}

/* Cauchy-Crofton: the length of a plane curve is pi/2 times the mean over
 * directions of the measure of the lines that cross it, counted with
 * multiplicity. Checked per label pair on the 2D shapes. */
static void test_crofton_2d(void **state)
{
    (void)state;
    static const char *const cs[] = {"profile", "touching", "shells", "plate"};
    for (int s = 0; s < 4; s++) {
        cog_synth_params p;
        params(&p, cs[s], 301, 201, 1);
        cog_synth_shape *sh = malloc(sizeof *sh);
        assert_non_null(sh);
        assert_int_equal(cog_synth_shape_init(NULL, &p, sh), COG_OK);
        const cog_synth_truth *t = &sh->truth;
        double cx = 0.5 * (t->box_lo[0] + t->box_hi[0]), cy = 0.5 * (t->box_lo[1] + t->box_hi[1]);
        double half = 0.5 * hypot(t->box_hi[0] - t->box_lo[0], t->box_hi[1] - t->box_lo[1]);
        const int ndir = 24, nline = 600;
        const double ds = 0.25;
        double count[COG_SYNTH_MAX_PAIR] = {0};
        for (int a = 0; a < ndir; a++) {
            double th = M_PI * (a + 0.5) / ndir, ux = cos(th), uy = sin(th);
            for (int l = 0; l < nline; l++) {
                double off = -half + 2 * half * (l + 0.5) / nline;
                int32_t prev = INT32_MIN;
                for (double r = -half; r <= half; r += ds) {
                    double x[3] = {cx + r * ux - off * uy, cy + r * uy + off * ux, 0};
                    if (x[0] < t->box_lo[0] || x[0] > t->box_hi[0] || x[1] < t->box_lo[1] || x[1] > t->box_hi[1]) {
                        prev = INT32_MIN;
                        continue;
                    }
                    int32_t v = cog_synth_shape_label(sh, x);
                    if (prev != INT32_MIN && v != prev)
                        for (int k = 0; k < t->npair; k++)
                            if ((t->pair[k].a == v && t->pair[k].b == prev) || (t->pair[k].b == v && t->pair[k].a == prev))
                                count[k] += 1;
                    prev = v;
                }
            }
        }
        for (int k = 0; k < t->npair; k++) {
            double est = M_PI / 2 * count[k] * (2 * half / nline) / ndir;
            if (getenv("COG_SYNTH_VERBOSE"))
                fprintf(stderr, "%s pair %d|%d crofton %g truth %g (%+.3f%%)\n", cs[s], (int)t->pair[k].a,
                        (int)t->pair[k].b, est, t->pair[k].area, 100 * (est - t->pair[k].area) / t->pair[k].area);
            if (fabs(est - t->pair[k].area) > 0.01 * t->pair[k].area)
                fail_msg("%s pair %d|%d: Crofton length %g, truth %g", cs[s], (int)t->pair[k].a, (int)t->pair[k].b,
                         est, t->pair[k].area);
        }
        free(sh);
    }
}

/* ------------------------------------------------------------------------ */
/* Abdomen. Its closed forms are checked against line integrals: along each
 * x-line the shape's convex pieces have exact chords (capsules: two balls
 * and a clipped cylinder; the rounded frustum: the frustum, a slab over
 * each face and a capsule along each edge, its hull found here by brute
 * force from the six vertices), the union of the tree's chords is exact,
 * and the midpoint rule over the lines converges like h^1.5 (the chords
 * have square-root edges at the silhouettes). Areas are the derivative of
 * the volume of the union inflated by +-delta.                              */

static const double ct_spacing[3] = {0.62, 0.62, 1.33};

static void abdomen_params(cog_synth_params *p, int nx, int ny, int nz, const double sp[3], double feature)
{
    params(p, "abdomen", nx, ny, nz);
    memcpy(p->spacing, sp, sizeof p->spacing);
    p->feature = feature;
}

static cog_synth_shape *abdomen_shape(int nx, int ny, int nz, const double sp[3], double feature)
{
    cog_synth_params p;
    abdomen_params(&p, nx, ny, nz, sp, feature);
    cog_synth_shape *sh = malloc(sizeof *sh);
    assert_non_null(sh);
    cog_context ctx;
    cog_context_init(&ctx);
    if (cog_synth_shape_init(&ctx, &p, sh) != COG_OK)
        fail_msg("abdomen %d x %d x %d: %s", nx, ny, nz, ctx.message);
    return sh;
}

typedef struct chord {
    double lo, hi;
} chord;

static void chord_join(chord *acc, chord c)
{
    if (c.hi > c.lo) {
        acc->lo = fmin(acc->lo, c.lo);
        acc->hi = fmax(acc->hi, c.hi);
    }
}

/* The x-line through (y, z) against the half-spaces n.x <= h, four
 * numbers (n, h) each. */
static chord clip_chord(const double *pl, int n, double y, double z)
{
    chord c = {-HUGE_VAL, HUGE_VAL};
    for (int i = 0; i < n && c.hi > c.lo; i++, pl += 4) {
        double rest = pl[3] - pl[1] * y - pl[2] * z;
        if (pl[0] > 0)
            c.hi = fmin(c.hi, rest / pl[0]);
        else if (pl[0] < 0)
            c.lo = fmax(c.lo, rest / pl[0]);
        else if (rest < 0)
            c.hi = c.lo;
    }
    return c;
}

static chord ball_chord(const double c[3], double r, double y, double z)
{
    double q = r * r - (y - c[1]) * (y - c[1]) - (z - c[2]) * (z - c[2]);
    chord out = {HUGE_VAL, -HUGE_VAL};
    if (q > 0) {
        out.lo = c[0] - sqrt(q);
        out.hi = c[0] + sqrt(q);
    }
    return out;
}

/* Capsule a b radius r: the end balls and the cylinder between the end
 * planes; the capsule is convex, so the hull of the three chords. */
static chord capsule_chord(const double a[3], const double b[3], double r, double y, double z)
{
    chord acc = {HUGE_VAL, -HUGE_VAL};
    chord_join(&acc, ball_chord(a, r, y, z));
    chord_join(&acc, ball_chord(b, r, y, z));
    double d[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2];
    /* w(t) = (t, y, z) - a; its part across the axis is P0 + t P1. */
    double w0[3] = {-a[0], y - a[1], z - a[2]}, wd0 = w0[0] * d[0] + w0[1] * d[1] + w0[2] * d[2];
    double P0[3], P1[3];
    for (int k = 0; k < 3; k++) {
        P0[k] = w0[k] - wd0 * d[k] / dd;
        P1[k] = (k == 0) - d[0] * d[k] / dd;
    }
    double A = P1[0] * P1[0] + P1[1] * P1[1] + P1[2] * P1[2];
    double B = 2 * (P0[0] * P1[0] + P0[1] * P1[1] + P0[2] * P1[2]);
    double C = P0[0] * P0[0] + P0[1] * P0[1] + P0[2] * P0[2] - r * r, disc = B * B - 4 * A * C;
    if (A > 0 && disc > 0 && d[0] != 0) {
        chord cyl = {(-B - sqrt(disc)) / (2 * A), (-B + sqrt(disc)) / (2 * A)};
        double t0 = -wd0 / d[0], t1 = (dd - wd0) / d[0];
        cyl.lo = fmax(cyl.lo, fmin(t0, t1));
        cyl.hi = fmin(cyl.hi, fmax(t0, t1));
        chord_join(&acc, cyl);
    }
    return acc;
}

/* The hull of six points: its face planes (outward), the vertices on each,
 * and the edges (pairs of vertices on two common planes). */
typedef struct hull6 {
    int nplane, nedge;
    double plane[16][4];
    int on[16][6];
    int edge[24][2];
} hull6;

static void hull_of(double v[6][3], double tol, hull6 *H)
{
    H->nplane = H->nedge = 0;
    for (int i = 0; i < 6; i++)
        for (int j = i + 1; j < 6; j++)
            for (int k = j + 1; k < 6; k++) {
                double u[3], w[3], n[3];
                for (int d = 0; d < 3; d++) {
                    u[d] = v[j][d] - v[i][d];
                    w[d] = v[k][d] - v[i][d];
                }
                n[0] = u[1] * w[2] - u[2] * w[1];
                n[1] = u[2] * w[0] - u[0] * w[2];
                n[2] = u[0] * w[1] - u[1] * w[0];
                double len = sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
                for (int d = 0; d < 3; d++)
                    n[d] /= len;
                double h = n[0] * v[i][0] + n[1] * v[i][1] + n[2] * v[i][2];
                int above = 0, below = 0;
                for (int l = 0; l < 6; l++) {
                    double e = n[0] * v[l][0] + n[1] * v[l][1] + n[2] * v[l][2] - h;
                    above += e > tol;
                    below += e < -tol;
                }
                if (above && below)
                    continue;
                if (above) {
                    for (int d = 0; d < 3; d++)
                        n[d] = -n[d];
                    h = -h;
                }
                int dup = 0;
                for (int q = 0; q < H->nplane; q++)
                    dup |= fabs(H->plane[q][0] - n[0]) + fabs(H->plane[q][1] - n[1]) +
                               fabs(H->plane[q][2] - n[2]) < 1e-9;
                if (dup)
                    continue;
                assert_true(H->nplane < 16);
                double *P = H->plane[H->nplane];
                memcpy(P, n, sizeof n);
                P[3] = h;
                for (int l = 0; l < 6; l++)
                    H->on[H->nplane][l] = fabs(n[0] * v[l][0] + n[1] * v[l][1] + n[2] * v[l][2] - h) <= tol;
                H->nplane++;
            }
    for (int i = 0; i < 6; i++)
        for (int j = i + 1; j < 6; j++) {
            int common = 0;
            for (int q = 0; q < H->nplane; q++)
                common += H->on[q][i] && H->on[q][j];
            if (common == 2) {
                H->edge[H->nedge][0] = i;
                H->edge[H->nedge][1] = j;
                H->nedge++;
            }
        }
}

/* P + r B along the x-line: P, the slab over each face, the capsule along
 * each edge (points whose nearest point of P is inside P, on a face, on an
 * edge or vertex). */
static chord rounded_chord(const hull6 *H, const double v[6][3], double r, double y, double z)
{
    chord acc = {HUGE_VAL, -HUGE_VAL};
    chord_join(&acc, clip_chord(H->plane[0], H->nplane, y, z));
    for (int q = 0; q < H->nplane; q++) {
        double pl[16][4];
        int n = 0;
        const double *F = H->plane[q];
        memcpy(pl[n], F, 4 * sizeof(double));
        pl[n++][3] = F[3] + r;
        for (int d = 0; d < 3; d++)
            pl[n][d] = -F[d];
        pl[n++][3] = -F[3] + r;
        for (int e = 0; e < H->nedge; e++) {
            int a = H->edge[e][0], b = H->edge[e][1];
            if (!H->on[q][a] || !H->on[q][b])
                continue;
            double ed[3] = {v[b][0] - v[a][0], v[b][1] - v[a][1], v[b][2] - v[a][2]};
            double m[3] = {ed[1] * F[2] - ed[2] * F[1], ed[2] * F[0] - ed[0] * F[2], ed[0] * F[1] - ed[1] * F[0]};
            double h = m[0] * v[a][0] + m[1] * v[a][1] + m[2] * v[a][2];
            /* Orient it away from the face's other vertices. */
            for (int l = 0; l < 6; l++)
                if (H->on[q][l] && m[0] * v[l][0] + m[1] * v[l][1] + m[2] * v[l][2] > h + 1e-9 * fabs(h) + 1e-12) {
                    for (int d = 0; d < 3; d++)
                        m[d] = -m[d];
                    h = -h;
                    break;
                }
            memcpy(pl[n], m, sizeof m);
            pl[n++][3] = h;
        }
        chord_join(&acc, clip_chord(pl[0], n, y, z));
    }
    for (int e = 0; e < H->nedge; e++)
        chord_join(&acc, capsule_chord(v[H->edge[e][0]], v[H->edge[e][1]], r, y, z));
    return acc;
}

static int cmp_chord(const void *a, const void *b)
{
    double x = ((const chord *)a)->lo, y = ((const chord *)b)->lo;
    return (x > y) - (x < y);
}

/* Length of the union of the tree's chords, radii grown by dr. */
static double tree_length(const cog_synth_shape *sh, double dr, double y, double z)
{
    chord c[COG_SYNTH_MAX_SEG];
    int m = 0;
    for (int i = 0; i < sh->nseg; i++) {
        const double *a = sh->seg[i], *b = a + 3;
        double r = a[6] + dr;
        if (y < fmin(a[1], b[1]) - r || y > fmax(a[1], b[1]) + r || z < fmin(a[2], b[2]) - r ||
            z > fmax(a[2], b[2]) + r)
            continue;
        c[m] = capsule_chord(a, b, r, y, z);
        m += c[m].hi > c[m].lo;
    }
    if (!m)
        return 0;
    qsort(c, (size_t)m, sizeof c[0], cmp_chord);
    double len = 0, lo = c[0].lo, hi = c[0].hi;
    for (int i = 1; i < m; i++) {
        if (c[i].lo > hi) {
            len += hi - lo;
            lo = c[i].lo;
        }
        hi = fmax(hi, c[i].hi);
    }
    return len + hi - lo;
}

/* Volumes by the midpoint rule on n x n x-lines over a y-z extent: of the
 * tree with radii grown by dr, and of P + (rho + dr) B and P + (rho + t +
 * dr) B. */
static double tree_volume(const cog_synth_shape *sh, double dr, int n)
{
    double lo[3] = {0, HUGE_VAL, HUGE_VAL}, hi[3] = {0, -HUGE_VAL, -HUGE_VAL};
    for (int i = 0; i < sh->nseg; i++)
        for (int d = 1; d < 3; d++)
            for (int e = 0; e < 2; e++) {
                lo[d] = fmin(lo[d], sh->seg[i][3 * e + d] - sh->seg[i][6] - dr);
                hi[d] = fmax(hi[d], sh->seg[i][3 * e + d] + sh->seg[i][6] + dr);
            }
    double hy = (hi[1] - lo[1]) / n, hz = (hi[2] - lo[2]) / n, sum = 0;
    for (int j = 0; j < n; j++)
        for (int k = 0; k < n; k++)
            sum += tree_length(sh, dr, lo[1] + (j + 0.5) * hy, lo[2] + (k + 0.5) * hz);
    return sum * hy * hz;
}

static void rounded_volumes(const cog_synth_shape *sh, const hull6 *H, double dr, int n, double out[2])
{
    double r2 = sh->ab_rho + sh->ab_t + dr, lo[3], hi[3];
    for (int d = 1; d < 3; d++) {
        lo[d] = HUGE_VAL;
        hi[d] = -HUGE_VAL;
        for (int i = 0; i < 6; i++) {
            lo[d] = fmin(lo[d], sh->ab_v[i][d] - r2);
            hi[d] = fmax(hi[d], sh->ab_v[i][d] + r2);
        }
    }
    double hy = (hi[1] - lo[1]) / n, hz = (hi[2] - lo[2]) / n;
    double sum[2] = {0, 0};
    for (int j = 0; j < n; j++)
        for (int k = 0; k < n; k++) {
            double y = lo[1] + (j + 0.5) * hy, z = lo[2] + (k + 0.5) * hz;
            chord c2 = rounded_chord(H, sh->ab_v, r2, y, z);
            if (!(c2.hi > c2.lo))
                continue;
            chord c1 = rounded_chord(H, sh->ab_v, sh->ab_rho + dr, y, z);
            sum[0] += c1.hi > c1.lo ? c1.hi - c1.lo : 0;
            sum[1] += c2.hi - c2.lo;
        }
    for (int q = 0; q < 2; q++)
        out[q] = sum[q] * hy * hz;
}

static const cog_synth_label_truth *label_truth(const cog_synth_truth *t, int32_t label)
{
    for (int l = 0; l < t->nlabel; l++)
        if (t->label[l].label == label)
            return &t->label[l];
    fail_msg("label %d is not in the truth", (int)label);
    return NULL;
}

static double pair_area(const cog_synth_truth *t, int32_t a, int32_t b)
{
    for (int k = 0; k < t->npair; k++)
        if (t->pair[k].a == a && t->pair[k].b == b)
            return t->pair[k].area;
    fail_msg("pair %d|%d is not in the truth", (int)a, (int)b);
    return 0;
}

static void test_abdomen_truth(void **state)
{
    (void)state;
    cog_synth_shape *sh = abdomen_shape(440, 350, 165, ct_spacing, 0);
    const cog_synth_truth *t = &sh->truth;
    static const char *const names[] = {"background", "liver", "vessels", "tumour", "capsule"};
    static const int comps[] = {1, 1, 1, 2, 1};
    assert_int_equal(t->nlabel, 5);
    double total = 0;
    for (int l = 0; l < 5; l++) {
        assert_int_equal(t->label[l].label, l);
        assert_string_equal(t->label[l].name, names[l]);
        assert_int_equal(t->label[l].components, comps[l]);
        assert_int_equal(t->label[l].genus, 0);
        assert_true(t->label[l].volume > 0);
        total += t->label[l].volume;
    }
    assert_float_equal(total, t->box_volume, 1e-12 * t->box_volume);
    assert_true(t->label[0].volume >= 0.8 * t->box_volume);
    double liver = t->label[1].volume / t->box_volume;
    if (!(liver > 0.11 && liver < 0.14))
        fail_msg("the liver is %.2f %% of the box, expected about 12 %%", 100 * liver);
    /* The touching pairs: the capsule parts liver and background; vessels
     * and tumours touch only the liver. */
    static const int pairs[4][2] = {{0, 4}, {1, 2}, {1, 3}, {1, 4}};
    assert_int_equal(t->npair, 4);
    for (int k = 0; k < 4; k++) {
        assert_int_equal(t->pair[k].a, pairs[k][0]);
        assert_int_equal(t->pair[k].b, pairs[k][1]);
    }
    for (int l = 0; l < 5; l++) {
        double s = 0;
        for (int k = 0; k < 4; k++)
            if (t->pair[k].a == l || t->pair[k].b == l)
                s += t->pair[k].area;
        assert_float_equal(t->label[l].surface, s, 1e-12 * s);
    }

    /* The tumours are balls; all else against line integrals. */
    double f = sh->ab_f, rt = sh->ball[0][3], rs = sh->ball[1][3];
    assert_float_equal(label_truth(t, 3)->volume, 4.0 / 3.0 * M_PI * (rt * rt * rt + rs * rs * rs), 1e-12);
    hull6 H;
    hull_of(sh->ab_v, 1e-9 * (t->box_hi[0] - t->box_lo[0]), &H);
    assert_int_equal(H.nplane, 5);
    assert_int_equal(H.nedge, 9);
    double v[3], vp[3], vm[3];
    v[0] = tree_volume(sh, 0, 2000);
    rounded_volumes(sh, &H, 0, 800, v + 1);
    double vt = label_truth(t, 2)->volume, v1 = vt + label_truth(t, 1)->volume + label_truth(t, 3)->volume;
    double v2 = v1 + label_truth(t, 4)->volume;
    const double want[3] = {vt, v1, v2};
    for (int q = 0; q < 3; q++)
        if (fabs(v[q] - want[q]) > 2e-5 * want[q])
            fail_msg("abdomen volume %d: line integral %.12g, closed form %.12g (%.2e)", q, v[q], want[q],
                     (v[q] - want[q]) / want[q]);
    if (fabs((v[2] - v[1]) - label_truth(t, 4)->volume) > 1e-4 * label_truth(t, 4)->volume)
        fail_msg("capsule volume: line integral %.10g, closed form %.10g", v[2] - v[1], label_truth(t, 4)->volume);
    /* The volume of a convex body grown by r is a cubic in r whose r^3
     * coefficient is that of the ball (Steiner), so the central difference
     * over +-de is the area plus 4 pi de^2 / 3; the tree's is the area to
     * second order in the small dt. */
    double dt = 0.1 * f, de = 1.0 * f;
    vp[0] = tree_volume(sh, dt, 2000);
    vm[0] = tree_volume(sh, -dt, 2000);
    rounded_volumes(sh, &H, de, 800, vp + 1);
    rounded_volumes(sh, &H, -de, 800, vm + 1);
    const double area[3] = {pair_area(t, 1, 2), pair_area(t, 1, 4), pair_area(t, 0, 4)};
    for (int q = 0; q < 3; q++) {
        double a = q == 0 ? (vp[0] - vm[0]) / (2 * dt) : (vp[q] - vm[q]) / (2 * de) - 4.0 * M_PI * de * de / 3.0;
        if (getenv("COG_SYNTH_VERBOSE"))
            fprintf(stderr, "abdomen area %d: %.10g vs %.10g (%.2e); volume %.10g vs %.10g (%.2e)\n", q, a, area[q],
                    (a - area[q]) / area[q], v[q], want[q], (v[q] - want[q]) / want[q]);
        if (fabs(a - area[q]) > 1e-4 * area[q])
            fail_msg("abdomen area %d: dV/dr of the line integrals %.10g, closed form %.10g (%.2e)", q, a, area[q],
                     (a - area[q]) / area[q]);
    }
    free(sh);
}

/* Box-clipped voxel volume error of every label, relative. */
static void voxel_errors(const cog_labelgrid *g, const cog_synth_truth *t, double err[COG_SYNTH_MAX_LABEL])
{
    for (int l = 0; l < t->nlabel; l++)
        err[l] = (clipped_volume(g, t->label[l].label) - t->label[l].volume) / t->label[l].volume;
}

static void test_abdomen_grids(void **state)
{
    (void)state;
    /* The intended use: a CT-like grid of 25 M voxels. */
    cog_synth_params p;
    abdomen_params(&p, 440, 350, 165, ct_spacing, 0);
    cog_synth_truth t;
    cog_labelgrid *g = generate(&p, &t);
    double err[COG_SYNTH_MAX_LABEL];
    voxel_errors(g, &t, err);
    assert_true(clipped_volume(g, 0) >= 0.8 * t.box_volume);
    double liver = clipped_volume(g, 1) / t.box_volume;
    assert_true(liver > 0.11 && liver < 0.14);
    for (int l = 0; l < t.nlabel; l++) {
        /* Liver, tumours and background are ten and more voxels across:
         * 1 %; the thin vessels and capsule: a tenth of a slice over their
         * surface. */
        int thin = l == 2 || l == 4;
        double bound = thin ? 0.1 * p.spacing[2] * t.label[l].surface / t.label[l].volume : 0.01;
        if (getenv("COG_SYNTH_VERBOSE"))
            fprintf(stderr, "abdomen 440x350x165 label %d: voxel volume error %+.4f %%\n", l, 100 * err[l]);
        if (!(fabs(err[l]) <= bound))
            fail_msg("abdomen label %d: voxel volume off by %.3g, allowed %.3g", l, err[l], bound);
    }
    /* The capsule (1.085 mm) is thinner than a slice (1.33 mm): somewhere
     * liver voxels touch background voxels, so the grid has the pair 0|1
     * that the shape has not; no other pair is new, and tumours never
     * touch vessels. */
    for (int k = 0; k < t.npair; k++)
        assert_int_not_equal(cog_labelgrid_face_id(g, t.pair[k].a, t.pair[k].b), COG_NONE);
    assert_int_equal(g->nface, t.npair + 1);
    assert_int_not_equal(cog_labelgrid_face_id(g, 0, 1), COG_NONE);
    assert_int_equal(cog_labelgrid_face_id(g, 2, 3), COG_NONE);
    cog_synth_shape *sh = malloc(sizeof *sh);
    assert_non_null(sh);
    assert_int_equal(cog_synth_shape_init(NULL, &p, sh), COG_OK);
    uint64_t rng = 0x9E3779B97F4A7C15ull;
    for (int q = 0; q < 20000; q++) {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        int i = (int)(rng % 440), j = (int)((rng >> 20) % 350), k = (int)((rng >> 40) % 165);
        double x[3] = {i * p.spacing[0], j * p.spacing[1], k * p.spacing[2]};
        assert_int_equal(cog_synth_shape_label(sh, x), cog_labelgrid_get(g, vidx(g, i, j, k)));
    }
    free(sh);
    cog_labelgrid_free(g);

    /* One continuous shape (the same box, a fixed feature size) at two
     * resolutions: the voxel volumes converge. */
    const double box[3] = {439 * 0.62, 349 * 0.62, 164 * 1.33};
    double e2[2][COG_SYNTH_MAX_LABEL];
    for (int r = 0; r < 2; r++) {
        int n[3] = {r ? 240 : 120, r ? 192 : 96, r ? 92 : 46};
        double sp[3];
        for (int d = 0; d < 3; d++)
            sp[d] = box[d] / (n[d] - 1);
        abdomen_params(&p, n[0], n[1], n[2], sp, box[0] / 119);
        g = generate(&p, &t);
        voxel_errors(g, &t, e2[r]);
        cog_labelgrid_free(g);
    }
    /* The liver's error is lattice noise far below 0.1 % at both; the
     * small and thin labels' at least halves with the voxel size. */
    for (int l = 1; l < t.nlabel; l++) {
        if (getenv("COG_SYNTH_VERBOSE"))
            fprintf(stderr, "abdomen label %d: voxel volume error %+.4f %% at 120x96x46, %+.4f %% at 240x192x92\n", l,
                    100 * e2[0][l], 100 * e2[1][l]);
        int ok = l == 1 ? fabs(e2[0][l]) < 1e-3 && fabs(e2[1][l]) < 1e-3 : fabs(e2[1][l]) < 0.5 * fabs(e2[0][l]);
        if (!ok)
            fail_msg("abdomen label %d: voxel volume error %g at 120x96x46, %g at 240x192x92", l, e2[0][l], e2[1][l]);
    }
}

/* At isotropic spacing every structure is thicker than a cell diagonal
 * (capsule 1.75 voxels, gaps 3): the grid has exactly the shape's pairs,
 * its components, and the Euler characteristics of its regions (a ball
 * 1, two balls 2, a shell 2, a ball with three cavities 4, the box
 * around a ball 2). */
static void test_abdomen_topology(void **state)
{
    (void)state;
    const double iso[3] = {1, 1, 1};
    cog_synth_params p;
    abdomen_params(&p, 132, 106, 106, iso, 0);
    cog_synth_truth t;
    cog_labelgrid *g = generate(&p, &t);
    assert_int_equal(g->nface, t.npair);
    for (int k = 0; k < t.npair; k++)
        assert_int_not_equal(cog_labelgrid_face_id(g, t.pair[k].a, t.pair[k].b), COG_NONE);
    static const long chi[5] = {2, 4, 1, 2, 2};
    for (int l = 0; l < t.nlabel; l++) {
        int c = count_components(g, t.label[l].label);
        if (c != t.label[l].components)
            fail_msg("abdomen label %d: %d components in the grid, %d in the truth", l, c, (int)t.label[l].components);
        long e = euler_voxels(g, t.label[l].label);
        if (e != chi[l])
            fail_msg("abdomen label %d: Euler characteristic %ld, expected %ld", l, e, chi[l]);
    }
    /* Deterministic: the same grid again, bit for bit. */
    cog_labelgrid *b = generate(&p, &t);
    int32_t *va = tg_values(g, 0, cog_labelgrid_voxels(g)), *vb = tg_values(b, 0, cog_labelgrid_voxels(b));
    assert_memory_equal(va, vb, cog_labelgrid_voxels(g) * sizeof(int32_t));
    free(va);
    free(vb);
    cog_labelgrid_free(b);
    cog_labelgrid_free(g);
}

/* Crossing of the x-line from x0 by bisection: the last point with label la. */
static double bisect_x(const cog_synth_shape *sh, double y, double z, double a, double b, int32_t la)
{
    for (int it = 0; it < 60; it++) {
        double m = 0.5 * (a + b), x[3] = {m, y, z};
        if (cog_synth_shape_label(sh, x) == la)
            a = m;
        else
            b = m;
    }
    return a;
}

static double xorshift_unit(uint64_t *rng)
{
    *rng ^= *rng << 13;
    *rng ^= *rng >> 7;
    *rng ^= *rng << 17;
    return (double)(*rng >> 11) * 0x1.0p-53;
}

static void test_abdomen_distance(void **state)
{
    (void)state;
    cog_synth_shape *sh = abdomen_shape(110, 88, 42, ct_spacing, 0);
    const cog_synth_truth *t = &sh->truth;
    double f = sh->ab_f, step = 0.25 * f;
    uint64_t rng = 88172645463325252ull;
    int crossings[5][5] = {{0}};
    double sum = 0, thin = HUGE_VAL;
    int nsum = 0;
    for (int line = 0; line < 600; line++) {
        double y = t->box_lo[1] + xorshift_unit(&rng) * (t->box_hi[1] - t->box_lo[1]);
        double z = t->box_lo[2] + xorshift_unit(&rng) * (t->box_hi[2] - t->box_lo[2]);
        double x0 = t->box_lo[0], in4 = NAN;
        int32_t prev = 0;
        for (double x = x0 + step; x <= t->box_hi[0]; x += step) {
            double q[3] = {x, y, z};
            int32_t l = cog_synth_shape_label(sh, q);
            if (l != prev) {
                double c = bisect_x(sh, y, z, x - step, x, prev), zq[3] = {c, y, z};
                double dz = cog_synth_shape_distance(sh, zq);
                if (!(dz < 1e-7 * f))
                    fail_msg("abdomen: interface point (%g, %g, %g) between %d and %d has distance %g", c, y, z,
                             (int)prev, (int)l, dz);
                crossings[prev][l]++;
                /* Capsule chords are at least its thickness long. */
                if (l == 4)
                    in4 = c;
                if (prev == 4 && !isnan(in4)) {
                    assert_true(c - in4 >= sh->ab_t * (1 - 1e-9));
                    thin = fmin(thin, c - in4);
                    in4 = NAN;
                }
                /* Near an interface the distance is at most the distance to
                 * this point of it, and tight: over random directions its
                 * mean is the mean of |u.n|, 1/2. */
                for (int k = 0; k < 4; k++) {
                    double u[3], len = 0;
                    do {
                        len = 0;
                        for (int d = 0; d < 3; d++) {
                            u[d] = 2 * xorshift_unit(&rng) - 1;
                            len += u[d] * u[d];
                        }
                    } while (len > 1 || len < 1e-6);
                    len = sqrt(len);
                    double delta = 0.05 * f, xq[3];
                    for (int d = 0; d < 3; d++)
                        xq[d] = zq[d] + delta * u[d] / len;
                    double dq = cog_synth_shape_distance(sh, xq);
                    assert_true(dq <= delta * (1 + 1e-9));
                    sum += dq / delta;
                    nsum++;
                }
                prev = l;
            }
        }
    }
    /* Every interface was crossed, and only those. */
    for (int a = 0; a < 5; a++)
        for (int b = 0; b < 5; b++) {
            int is_pair = 0;
            for (int k = 0; k < t->npair; k++)
                is_pair |= (t->pair[k].a == a && t->pair[k].b == b) || (t->pair[k].a == b && t->pair[k].b == a);
            if (crossings[a][b] && !is_pair)
                fail_msg("abdomen: an x-line crosses from %d to %d, which do not touch", a, b);
        }
    for (int k = 0; k < t->npair; k++)
        assert_true(crossings[t->pair[k].a][t->pair[k].b] + crossings[t->pair[k].b][t->pair[k].a] > 0);
    assert_true(thin < 1.05 * sh->ab_t);
    double mean = sum / nsum;
    if (getenv("COG_SYNTH_VERBOSE"))
        fprintf(stderr, "abdomen: %d near-interface samples, mean distance / offset %.4f; thinnest capsule chord %.4g "
                        "(t = %.4g)\n", nsum, mean, thin, sh->ab_t);
    if (fabs(mean - 0.5) > 0.03)
        fail_msg("abdomen: mean distance / offset near interfaces %.4f over %d samples, expected 0.5", mean, nsum);

    /* The distance is 1-Lipschitz, and the ball it gives holds one label. */
    double prevd = -1, prevx[3] = {0, 0, 0};
    for (int q = 0; q < 20000; q++) {
        double x[3];
        for (int d = 0; d < 3; d++)
            x[d] = sh->ab_lo[d] + xorshift_unit(&rng) * (sh->ab_hi[d] - sh->ab_lo[d]);
        if (q % 2)
            for (int d = 0; d < 3; d++)
                x[d] = prevx[d] + (xorshift_unit(&rng) - 0.5) * f;
        double d = cog_synth_shape_distance(sh, x);
        if (prevd >= 0) {
            double len = sqrt((x[0] - prevx[0]) * (x[0] - prevx[0]) + (x[1] - prevx[1]) * (x[1] - prevx[1]) +
                              (x[2] - prevx[2]) * (x[2] - prevx[2]));
            if (fabs(d - prevd) > len * (1 + 1e-9) + 1e-12)
                fail_msg("abdomen: distance jumps by %g over %g", fabs(d - prevd), len);
        }
        int32_t l = cog_synth_shape_label(sh, x);
        for (int k = 0; k < 8; k++) {
            double u[3], len = 0;
            for (int e = 0; e < 3; e++) {
                u[e] = 2 * xorshift_unit(&rng) - 1;
                len += u[e] * u[e];
            }
            len = sqrt(len);
            double r = 0.999 * d * xorshift_unit(&rng), y[3];
            for (int e = 0; e < 3; e++)
                y[e] = x[e] + r * u[e] / len;
            if (cog_synth_shape_label(sh, y) != l)
                fail_msg("abdomen: label changes at %g from (%g, %g, %g), within its distance %g", r, x[0], x[1], x[2],
                         d);
        }
        prevd = d;
        memcpy(prevx, x, sizeof x);
    }
    free(sh);
}

/* ------------------------------------------------------------------------ */
/* Writers.                                                                   */

static cog_labelgrid *small_grid(cog_sample_type type, int scale, int nx, int ny, int nz)
{
    cog_synth_params p;
    params(&p, "shells", nx, ny, nz);
    p.type = type;
    p.label_scale = scale;
    return generate(&p, NULL);
}

static int no_temp_files(void)
{
    DIR *d = opendir(test_scratch_dir());
    assert_non_null(d);
    struct dirent *e;
    int clean = 1;
    while ((e = readdir(d)))
        if (strstr(e->d_name, ".part"))
            clean = 0;
    closedir(d);
    return clean;
}

static int32_t get_sample(const uint8_t *b, size_t i, int bits, int is_signed)
{
    switch (bits) {
    case 8: return is_signed ? (int32_t)(int8_t)b[i] : (int32_t)b[i];
    case 16: {
        uint16_t v;
        memcpy(&v, b + 2 * i, 2);
        return is_signed ? (int32_t)(int16_t)v : (int32_t)v;
    }
    default: {
        uint32_t v;
        memcpy(&v, b + 4 * i, 4);
        return (int32_t)v;
    }
    }
}

/* Reads every page back with libtiff and compares samples and tags. */
static void check_tiff(const char *path, const cog_labelgrid *g, cog_sample_type type, const cog_tiff_write_options *o)
{
    static const uint16_t codes[] = {COMPRESSION_NONE, COMPRESSION_ADOBE_DEFLATE, COMPRESSION_LZW, COMPRESSION_PACKBITS};
    static const int bits_of[] = {8, 8, 16, 16, 32, 32};
    TIFF *tif = TIFFOpen(path, "r");
    assert_non_null(tif);
    assert_int_equal(TIFFNumberOfDirectories(tif), g->nz);
    assert_int_equal(TIFFIsBigTIFF(tif) != 0, o->bigtiff != 0);
    assert_int_equal(TIFFIsBigEndian(tif) != 0, o->big_endian != 0);
    int is_signed = type == COG_SAMPLE_I8 || type == COG_SAMPLE_I16 || type == COG_SAMPLE_I32;
    for (int k = 0; k < g->nz; k++) {
        assert_true(TIFFSetDirectory(tif, (tdir_t)k));
        uint32_t w = 0, h = 0;
        uint16_t bits = 0, fmt = 0, comp = 0, spp = 0, pred = 1;
        TIFFGetField(tif, TIFFTAG_IMAGEWIDTH, &w);
        TIFFGetField(tif, TIFFTAG_IMAGELENGTH, &h);
        TIFFGetFieldDefaulted(tif, TIFFTAG_BITSPERSAMPLE, &bits);
        TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLEFORMAT, &fmt);
        TIFFGetFieldDefaulted(tif, TIFFTAG_SAMPLESPERPIXEL, &spp);
        TIFFGetField(tif, TIFFTAG_COMPRESSION, &comp);
        if (comp == COMPRESSION_ADOBE_DEFLATE || comp == COMPRESSION_LZW)
            TIFFGetFieldDefaulted(tif, TIFFTAG_PREDICTOR, &pred);
        assert_int_equal(w, g->nx);
        assert_int_equal(h, g->ny);
        assert_int_equal(spp, 1);
        assert_int_equal(bits, bits_of[type]);
        assert_int_equal(fmt, is_signed ? SAMPLEFORMAT_INT : SAMPLEFORMAT_UINT);
        assert_int_equal(comp, codes[o->compression]);
        assert_int_equal(pred, o->predictor ? PREDICTOR_HORIZONTAL : PREDICTOR_NONE);
        assert_int_equal(TIFFIsTiled(tif) != 0, o->tile != 0);
        char *desc = NULL;
        int has_desc = TIFFGetField(tif, TIFFTAG_IMAGEDESCRIPTION, &desc);
        if (o->imagej && k == 0) {
            assert_true(has_desc);
            char want[64];
            assert_non_null(strstr(desc, "ImageJ=1.54f\n"));
            snprintf(want, sizeof want, "images=%d\nslices=%d\n", (int)g->nz, (int)g->nz);
            assert_non_null(strstr(desc, want));
            snprintf(want, sizeof want, "spacing=%.17g\n", g->spacing[2]);
            assert_non_null(strstr(desc, want));
            snprintf(want, sizeof want, "unit=%s\n", g->unit);
            if (strcmp(g->unit, "um") == 0)
                snprintf(want, sizeof want, "unit=\\u00B5m\n");
            assert_non_null(strstr(desc, want));
        } else {
            assert_false(has_desc);
        }
        float xres = 0, yres = 0;
        uint16_t resunit = 0;
        int has_res = TIFFGetField(tif, TIFFTAG_XRESOLUTION, &xres) && TIFFGetField(tif, TIFFTAG_YRESOLUTION, &yres);
        TIFFGetFieldDefaulted(tif, TIFFTAG_RESOLUTIONUNIT, &resunit);
        if (o->imagej) {
            assert_true(has_res);
            assert_int_equal(resunit, RESUNIT_NONE);
            assert_float_equal(xres, 1.0 / g->spacing[0], 1e-6 / g->spacing[0]);
            assert_float_equal(yres, 1.0 / g->spacing[1], 1e-6 / g->spacing[1]);
        } else if (o->resolution) {
            assert_true(has_res);
            assert_int_equal(resunit, RESUNIT_CENTIMETER);
            double scale = strcmp(g->unit, "micron") == 0 ? 1e4 : 10.0;
            assert_float_equal(xres, scale / g->spacing[0], 1e-6 * scale / g->spacing[0]);
        }
        size_t bytes = (size_t)bits / 8;
        int32_t *slice = tg_values(g, (size_t)g->nx * g->ny * k, (size_t)g->nx * g->ny);
        if (o->tile) {
            uint32_t tw = 0, th = 0;
            TIFFGetField(tif, TIFFTAG_TILEWIDTH, &tw);
            TIFFGetField(tif, TIFFTAG_TILELENGTH, &th);
            assert_int_equal(tw, o->tile);
            assert_int_equal(th, o->tile);
            uint8_t *buf = malloc((size_t)TIFFTileSize(tif));
            assert_non_null(buf);
            for (uint32_t ty = 0; ty < h; ty += th)
                for (uint32_t tx = 0; tx < w; tx += tw) {
                    assert_true(TIFFReadTile(tif, buf, tx, ty, 0, 0) > 0);
                    for (uint32_t y = ty; y < ty + th && y < h; y++)
                        for (uint32_t x = tx; x < tx + tw && x < w; x++)
                            assert_int_equal(get_sample(buf, (size_t)(y - ty) * tw + (x - tx), bits, is_signed),
                                             slice[(size_t)y * w + x]);
                }
            free(buf);
        } else {
            uint32_t rps = 0;
            TIFFGetFieldDefaulted(tif, TIFFTAG_ROWSPERSTRIP, &rps);
            if (o->rows_per_strip)
                assert_int_equal(rps, o->rows_per_strip);
            uint8_t *buf = malloc((size_t)TIFFStripSize(tif));
            assert_non_null(buf);
            for (uint32_t s = 0; s < TIFFNumberOfStrips(tif); s++) {
                tmsize_t got = TIFFReadEncodedStrip(tif, s, buf, (tmsize_t)-1);
                assert_true(got > 0);
                for (size_t i = 0; i < (size_t)got / bytes; i++)
                    assert_int_equal(get_sample(buf, i, bits, is_signed), slice[(size_t)s * rps * w + i]);
            }
            free(buf);
        }
        free(slice);
    }
    TIFFClose(tif);
}

static void test_tiff_writer(void **state)
{
    (void)state;
    static const cog_sample_type types[] = {COG_SAMPLE_U8, COG_SAMPLE_I8, COG_SAMPLE_U16, COG_SAMPLE_I16, COG_SAMPLE_U32,
                                            COG_SAMPLE_I32};
    static const int scales[] = {85, -42, 21000, -10900, 700000000, -715000000};
    char path[4096];
    int n = 0;
    for (int t = 0; t < 6; t++) {
        cog_labelgrid *g = small_grid(types[t], scales[t], 37, 23, 7);
        g->spacing[0] = 0.25;
        g->spacing[1] = 0.5;
        g->spacing[2] = 2.0;
        snprintf(g->unit, sizeof g->unit, "%s", t % 3 == 0 ? "micron" : t % 3 == 1 ? "mm" : "um");
        for (int c = 0; c < 4; c++)
            for (int layout = 0; layout < 3; layout++)
                for (int variant = 0; variant < 4; variant++) {
                    cog_tiff_write_options o;
                    cog_tiff_write_options_init(&o);
                    o.compression = (cog_tiff_compression)c;
                    o.tile = layout == 2 ? 16 : 0;
                    o.rows_per_strip = layout == 1 ? 5 : 0;
                    o.bigtiff = variant & 1;
                    o.big_endian = (variant >> 1) & 1;
                    o.predictor = (c == COG_TIFF_DEFLATE || c == COG_TIFF_LZW) && variant >= 2;
                    o.imagej = variant != 1;
                    o.resolution = variant == 1 && strcmp(g->unit, "um") != 0;
                    if (t == 0 && variant == 0) {
                        o.type_from_grid = 0;
                        o.type = COG_SAMPLE_U16; /* widening is allowed */
                    }
                    cog_sample_type written = o.type_from_grid ? g->type : o.type;
                    snprintf(path, sizeof path, "%s/w_%d_%d_%d_%d.tif", test_scratch_dir(), t, c, layout, variant);
                    cog_context ctx;
                    cog_context_init(&ctx);
                    if (cog_write_tiff_stack(&ctx, path, g, &o) != COG_OK)
                        fail_msg("writing %s: %s", path, ctx.message);
                    check_tiff(path, g, written, &o);
                    remove(path);
                    n++;
                }
        cog_labelgrid_free(g);
    }
    assert_int_equal(n, 6 * 4 * 3 * 4);
    assert_true(no_temp_files());
}

static void test_tiff_writer_errors(void **state)
{
    (void)state;
    char path[4096];
    cog_labelgrid *g = small_grid(COG_SAMPLE_U16, 1000, 20, 20, 9);
    test_scratch_path("refused.tif", path, sizeof path);
    cog_tiff_write_options o;
    cog_tiff_write_options_init(&o);
    cog_context ctx;
    cog_context_init(&ctx);
    /* Labels up to 3000 do not fit uint8. */
    o.type_from_grid = 0;
    o.type = COG_SAMPLE_U8;
    assert_int_equal(cog_write_tiff_stack(&ctx, path, g, &o), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "does not fit the sample type uint8"));
    o.type = COG_SAMPLE_I16;
    assert_int_equal(cog_write_tiff_stack(&ctx, path, g, &o), COG_OK);
    remove(path);
    o.type_from_grid = 1;
    o.tile = 24;
    assert_int_equal(cog_write_tiff_stack(&ctx, path, g, &o), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "multiple of 16"));
    o.tile = 0;
    o.compression = COG_TIFF_PACKBITS;
    o.predictor = 1;
    assert_int_equal(cog_write_tiff_stack(&ctx, path, g, &o), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "predictor"));
    assert_int_equal(test_file_size(path), -1);
    o.predictor = 0;
    assert_int_equal(cog_write_tiff_stack(&ctx, "/nonexistent-dir/x.tif", g, &o), COG_ERR_IO);
    assert_non_null(strstr(ctx.message, "/nonexistent-dir/x.tif"));
    /* An existing file is replaced whole, not appended to. */
    test_write_text(path, "old content that is not a TIFF\n");
    assert_int_equal(cog_write_tiff_stack(&ctx, path, g, NULL), COG_OK);
    cog_tiff_write_options d;
    cog_tiff_write_options_init(&d);
    check_tiff(path, g, COG_SAMPLE_U16, &d);
    remove(path);
    assert_true(no_temp_files());
    cog_labelgrid_free(g);
}

static void test_raw_writer(void **state)
{
    (void)state;
    static const cog_sample_type types[] = {COG_SAMPLE_U8, COG_SAMPLE_I8, COG_SAMPLE_U16, COG_SAMPLE_I16, COG_SAMPLE_U32,
                                            COG_SAMPLE_I32};
    static const int bytes[] = {1, 1, 2, 2, 4, 4};
    static const int scales[] = {70, -40, 20000, -10000, 600000000, -700000000};
    char path[4096];
    for (int t = 0; t < 6; t++)
        for (int be = 0; be < 2; be++) {
            cog_labelgrid *g = small_grid(types[t], scales[t], 17, 13, 11);
            test_scratch_path("v.raw", path, sizeof path);
            assert_int_equal(cog_write_raw(NULL, path, g, types[t], be), COG_OK);
            size_t n = cog_labelgrid_voxels(g);
            assert_int_equal(test_file_size(path), (long long)(n * (size_t)bytes[t]));
            FILE *f = fopen(path, "rb");
            assert_non_null(f);
            for (size_t i = 0; i < n; i++) {
                uint8_t b[4];
                assert_int_equal(fread(b, 1, (size_t)bytes[t], f), (size_t)bytes[t]);
                uint32_t u = 0;
                for (int k = 0; k < bytes[t]; k++)
                    u |= (uint32_t)b[be ? k : bytes[t] - 1 - k] << (8 * (bytes[t] - 1 - k));
                int32_t v = bytes[t] == 1 ? (types[t] == COG_SAMPLE_I8 ? (int8_t)u : (int32_t)u)
                            : bytes[t] == 2 ? (types[t] == COG_SAMPLE_I16 ? (int16_t)u : (int32_t)u)
                                            : (int32_t)u;
                assert_int_equal(v, cog_labelgrid_get(g, i));
            }
            fclose(f);
            cog_labelgrid_free(g);
        }
    cog_labelgrid *g = small_grid(COG_SAMPLE_I16, -100, 17, 13, 11);
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_write_raw(&ctx, path, g, COG_SAMPLE_U16, 0), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "does not fit"));
    cog_labelgrid_free(g);
    assert_true(no_temp_files());
}

static void read_grey_oiio(const char *path, cog_image_info *info, int32_t **px)
{
    cog_context ctx;
    cog_context_init(&ctx);
    if (cog_oiio_info(&ctx, path, info) != COG_OK)
        fail_msg("%s: %s", path, ctx.message);
    *px = malloc((size_t)info->w * (size_t)info->h * sizeof **px);
    assert_non_null(*px);
    if (cog_oiio_read_grey(&ctx, path, info, *px) != COG_OK)
        fail_msg("%s: %s", path, ctx.message);
}

static void test_png_and_slices(void **state)
{
    (void)state;
    char path[4096];
    /* Grey PNG, 8 and 16 bit, and BMP. */
    static const struct {
        const char *name;
        cog_sample_type type;
        int scale;
    } grey[] = {{"g8.png", COG_SAMPLE_U8, 60}, {"g16.png", COG_SAMPLE_U16, 20000}, {"g8.bmp", COG_SAMPLE_U8, 80}};
    for (int c = 0; c < 3; c++) {
        cog_labelgrid *g = small_grid(grey[c].type, grey[c].scale, 45, 31, 1);
        test_scratch_path(grey[c].name, path, sizeof path);
        assert_int_equal(cog_write_image_gray(NULL, path, g, grey[c].type), COG_OK);
        cog_image_info info;
        int32_t *px;
        read_grey_oiio(path, &info, &px);
        assert_int_equal(info.w, 45);
        assert_int_equal(info.h, 31);
        assert_int_equal(info.channels, 1);
        assert_int_equal(info.bits, grey[c].type == COG_SAMPLE_U16 ? 16 : 8);
        int32_t *vals = tg_values(g, 0, 45 * 31);
        assert_memory_equal(px, vals, 45 * 31 * sizeof(int32_t));
        free(vals);
        free(px);
        cog_labelgrid_free(g);
    }
    cog_labelgrid *g = small_grid(COG_SAMPLE_U16, 20000, 45, 31, 1);
    cog_context ctx;
    cog_context_init(&ctx);
    test_scratch_path("g16.bmp", path, sizeof path);
    assert_int_equal(cog_write_image_gray(&ctx, path, g, COG_SAMPLE_U16), COG_ERR_ARG);
    assert_int_equal(cog_write_image_gray(&ctx, path, g, COG_SAMPLE_U8), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "does not fit"));
    test_scratch_path("x.nosuchformat", path, sizeof path);
    assert_int_equal(cog_write_image_gray(&ctx, path, g, COG_SAMPLE_U16), COG_ERR_ARG);
    cog_labelgrid_free(g);

    /* Colour profile + palette through the case writer. */
    cog_synth_params p;
    params(&p, "profile", 160, 90, 1);
    cog_synth_truth t;
    g = generate(&p, &t);
    cog_synth_write_options wo;
    cog_synth_write_options_init(&wo);
    test_scratch_path("profile.png", path, sizeof path);
    assert_int_equal(cog_synth_write(NULL, path, &p, g, &t, &wo), COG_OK);
    cog_image_info info;
    assert_int_equal(cog_oiio_info(NULL, path, &info), COG_OK);
    assert_int_equal(info.channels, 3);
    uint8_t *rgb = malloc((size_t)160 * 90 * 3);
    assert_non_null(rgb);
    assert_int_equal(cog_oiio_read_rgb(NULL, path, &info, rgb), COG_OK);
    for (size_t i = 0; i < (size_t)160 * 90; i++) {
        int l = cog_labelgrid_get(g, i);
        assert_true(l >= 1 && l <= t.nlabel);
        assert_memory_equal(rgb + 3 * i, t.label[l - 1].rgb, 3);
    }
    free(rgb);
    char pal[4200];
    snprintf(pal, sizeof pal, "%s.palette", path);
    cog_palette palette = {0, NULL};
    assert_int_equal(cog_palette_read(NULL, pal, &palette), COG_OK);
    assert_int_equal(palette.n, t.nlabel);
    for (int i = 0; i < palette.n; i++) {
        assert_int_equal(palette.entry[i].label, t.label[i].label);
        assert_memory_equal(palette.entry[i].rgb, t.label[i].rgb, 3);
        assert_string_equal(palette.entry[i].name, t.label[i].name);
    }
    cog_palette_free(&palette);
    cog_labelgrid_free(g);

    /* Slice folders: count and names, padded and not, TIFF and PNG. */
    for (int c = 0; c < 3; c++) {
        g = small_grid(COG_SAMPLE_U16, c == 2 ? 1 : 1000, 21, 19, 12);
        char dir[4096];
        snprintf(dir, sizeof dir, "%s/slices_%d", test_scratch_dir(), c);
        const char *ext = c == 1 ? "png" : "tif";
        int pad = c != 0;
        assert_int_equal(cog_write_slice_folder(NULL, dir, ext, g, c == 2 ? COG_SAMPLE_U8 : COG_SAMPLE_U16, pad), COG_OK);
        int files = 0;
        DIR *d = opendir(dir);
        assert_non_null(d);
        struct dirent *e;
        while ((e = readdir(d)))
            files += e->d_name[0] != '.';
        closedir(d);
        assert_int_equal(files, 12);
        for (int k = 0; k < 12; k++) {
            char name[4300];
            snprintf(name, sizeof name, pad ? "%s/slice_%04d.%s" : "%s/slice_%d.%s", dir, k, ext);
            int32_t *slice = tg_values(g, (size_t)21 * 19 * k, 21 * 19);
            cog_labelgrid view = *g;
            view.nz = 1;
            view.codes = (char *)g->codes + (size_t)21 * 19 * k * (size_t)g->code_bytes;
            if (c == 1) {
                int32_t *px;
                read_grey_oiio(name, &info, &px);
                assert_memory_equal(px, slice, 21 * 19 * sizeof(int32_t));
                free(px);
            } else {
                cog_tiff_write_options o;
                cog_tiff_write_options_init(&o);
                o.compression = COG_TIFF_NONE;
                o.imagej = 0;
                o.resolution = 1;
                check_tiff(name, &view, c == 2 ? COG_SAMPLE_U8 : COG_SAMPLE_U16, &o);
            }
            free(slice);
        }
        cog_labelgrid_free(g);
    }
}

static void test_sidecar_and_cli(void **state)
{
    (void)state;
    char path[4096], cmd[9000], json[4200];
    /* The sidecar carries the truth bit for bit (%.17g). */
    cog_synth_params p;
    params(&p, "touching", 40, 36, 32);
    p.spacing[2] = 1.25;
    cog_synth_truth t;
    cog_labelgrid *g = generate(&p, &t);
    cog_synth_write_options wo;
    cog_synth_write_options_init(&wo);
    wo.big_endian = 1;
    test_scratch_path("touch.raw", path, sizeof path);
    assert_int_equal(cog_synth_write(NULL, path, &p, g, &t, &wo), COG_OK);
    snprintf(json, sizeof json, "%s.json", path);
    FILE *f = fopen(json, "rb");
    assert_non_null(f);
    static char text[65536];
    size_t len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = 0;
    char want[256];
    for (int l = 0; l < t.nlabel; l++) {
        snprintf(want, sizeof want, "{\"label\": %d, \"name\": \"%s\", \"volume\": %.17g, \"surface\": %.17g,",
                 (int)t.label[l].label, t.label[l].name, t.label[l].volume, t.label[l].surface);
        if (!strstr(text, want))
            fail_msg("sidecar lacks %s", want);
    }
    snprintf(want, sizeof want, "{\"labels\": [1, 2], \"area\": %.17g}", t.pair[2].area);
    assert_non_null(strstr(text, want));
    assert_non_null(strstr(text, "\"raw\": {\"dims\": [40, 36, 32], \"type\": \"uint8\", \"endian\": \"big\""));
    assert_non_null(strstr(text, "\"spacing\": [1, 1, 1.25]"));
    cog_labelgrid_free(g);

    /* The command: good runs write the file and the sidecar. */
    const char *bin = test_bin_dir();
    snprintf(cmd, sizeof cmd, "%s/cogmesh-synth --list > %s/list.txt", bin, test_scratch_dir());
    assert_int_equal(test_run(cmd), 0);
    test_scratch_path("cli.tif", path, sizeof path);
    snprintf(cmd, sizeof cmd,
             "%s/cogmesh-synth torus --size 40,36,30 --spacing 0.5,0.5,1.5 --type uint16 --compression lzw "
             "--tile 16 --bigtiff -o %s > /dev/null",
             bin, path);
    assert_int_equal(test_run(cmd), 0);
    assert_true(test_file_size(path) > 0);
    snprintf(json, sizeof json, "%s.json", path);
    assert_true(test_file_size(json) > 0);
    TIFF *tif = TIFFOpen(path, "r");
    assert_non_null(tif);
    assert_true(TIFFIsTiled(tif));
    assert_true(TIFFIsBigTIFF(tif));
    assert_int_equal(TIFFNumberOfDirectories(tif), 30);
    TIFFClose(tif);
    char dir[4096];
    snprintf(dir, sizeof dir, "%s/cli_slices/", test_scratch_dir());
    snprintf(cmd, sizeof cmd, "%s/cogmesh-synth sphere --size 20 --slice-ext png --no-zero-pad -o %s > /dev/null", bin, dir);
    assert_int_equal(test_run(cmd), 0);
    char one[4300];
    snprintf(one, sizeof one, "%sslice_19.png", dir);
    assert_true(test_file_size(one) > 0);
    snprintf(one, sizeof one, "%s/cli_slices.json", test_scratch_dir());
    assert_true(test_file_size(one) > 0);
    test_scratch_path("cli_profile.png", path, sizeof path);
    snprintf(cmd, sizeof cmd, "%s/cogmesh-synth profile -o %s > /dev/null", bin, path);
    assert_int_equal(test_run(cmd), 0);
    snprintf(one, sizeof one, "%s.palette", path);
    assert_true(test_file_size(one) > 0);
    /* The abdomen at the CT spacing, at a quarter of its intended size. */
    test_scratch_path("cli_abdomen.tif", path, sizeof path);
    snprintf(cmd, sizeof cmd, "%s/cogmesh-synth abdomen --size 110,88,42 --spacing 0.62,0.62,1.33 -o %s > /dev/null",
             bin, path);
    assert_int_equal(test_run(cmd), 0);
    snprintf(json, sizeof json, "%s.json", path);
    f = fopen(json, "rb");
    assert_non_null(f);
    len = fread(text, 1, sizeof text - 1, f);
    fclose(f);
    text[len] = 0;
    assert_non_null(strstr(text, "\"shape\": \"abdomen\""));
    assert_non_null(strstr(text, "\"feature\": 0.62,"));
    assert_non_null(strstr(text, "\"dims\": [110, 88, 42]"));
    static const char *const organ[] = {"background", "liver", "vessels", "tumour", "capsule"};
    for (int l = 0; l < 5; l++) {
        snprintf(want, sizeof want, "{\"label\": %d, \"name\": \"%s\"", l, organ[l]);
        assert_non_null(strstr(text, want));
    }
    tif = TIFFOpen(path, "r");
    assert_non_null(tif);
    assert_int_equal(TIFFNumberOfDirectories(tif), 42);
    TIFFClose(tif);

    /* Bad arguments: exit 2, one line on stderr, nothing written. */
    static const char *const bad[] = {
        "nosuchshape", "sphere --size 0", "sphere --size 10,x", "sphere --type float32", "sphere --format jpeg",
        "sphere --compression zstd", "sphere --tile 20", "sphere --spacing -1", "sphere --origin 1,2",
        "torus --size 30,30,1", "sphere --predictor --compression packbits", "sphere --bogus",
        "shells --label-scale 100", "profile --size 64,64,64", "sphere --seed -3", "sphere --layers 2",
        "sphere --size 16 --slice-ext gif", "abdomen --size 40", "abdomen --size 132,106,106 --feature 0",
        "abdomen --size 132,106,106 --feature 5"};
    for (size_t c = 0; c < sizeof bad / sizeof bad[0]; c++) {
        test_scratch_path("bad.tif", path, sizeof path);
        snprintf(cmd, sizeof cmd, "%s/cogmesh-synth %s -o %s 2> %s/bad.err", bin, bad[c], path, test_scratch_dir());
        int rc = test_run(cmd);
        if (rc != 2)
            fail_msg("\"cogmesh-synth %s\" exited with %d, expected 2", bad[c], rc);
        assert_int_equal(test_file_size(path), -1);
        snprintf(json, sizeof json, "%s.json", path);
        assert_int_equal(test_file_size(json), -1);
        snprintf(one, sizeof one, "%s/bad.err", test_scratch_dir());
        f = fopen(one, "rb");
        assert_non_null(f);
        len = fread(text, 1, sizeof text - 1, f);
        fclose(f);
        text[len] = 0;
        assert_true(len > 10);
        assert_non_null(strstr(text, "cogmesh-synth: "));
        assert_ptr_equal(strchr(text, '\n'), text + len - 1);
    }
    snprintf(cmd, sizeof cmd, "%s/cogmesh-synth sphere -o %s/x.png 2> /dev/null", bin, test_scratch_dir());
    assert_int_equal(test_run(cmd), 2);
    assert_true(no_temp_files());
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_volumes),
        cmocka_unit_test(test_volume_convergence),
        cmocka_unit_test(test_anisotropic),
        cmocka_unit_test(test_components),
        cmocka_unit_test(test_genus),
        cmocka_unit_test(test_label_at),
        cmocka_unit_test(test_bad_params),
        cmocka_unit_test(test_distance),
        cmocka_unit_test(test_crofton_2d),
        cmocka_unit_test(test_abdomen_truth),
        cmocka_unit_test(test_abdomen_grids),
        cmocka_unit_test(test_abdomen_topology),
        cmocka_unit_test(test_abdomen_distance),
        cmocka_unit_test(test_tiff_writer),
        cmocka_unit_test(test_tiff_writer_errors),
        cmocka_unit_test(test_raw_writer),
        cmocka_unit_test(test_png_and_slices),
        cmocka_unit_test(test_sidecar_and_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
