/*
 * test_medical_readers.c: the volume readers (NIfTI through VTK, MetaImage
 * and NRRD with our header checks and VTK decoding, INR by hand) against
 * the hand-written writers of io/medical_write.c: round trips in every
 * format, compression and sample type with spacing and origin from the
 * header, flipped and permuted orientations mapped back onto the world
 * grid, intensity thresholds on float and integer data of every reader
 * (labels checked voxel by voxel against the phantom's formula and volumes
 * against the analytic balls), and the bad-input matrix: each case one
 * sentence naming the file, also through the CLI.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "cogmesh_io.h"
#include "image_write.h"
#include "io_private.h"
#include "medical_write.h"
#include "synth.h"
#include "synth_intensity.h"
#include "testlib_scratch.h"

#include <math.h>
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>

static cog_labelgrid *make_grid(const char *shape, int nx, int ny, int nz, cog_sample_type type, int scale)
{
    cog_synth_params p;
    cog_synth_params_init(&p);
    snprintf(p.shape, sizeof p.shape, "%s", shape);
    p.n[0] = nx;
    p.n[1] = ny;
    p.n[2] = nz;
    p.type = type;
    p.label_scale = scale;
    p.spacing[0] = 0.5;
    p.spacing[1] = 0.75;
    p.spacing[2] = 2.0;
    p.origin[0] = -10.0;
    p.origin[1] = 5.5;
    p.origin[2] = 3.25;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = NULL;
    if (cog_synth_generate(&ctx, &p, &g, NULL) != COG_OK)
        fail_msg("synth %s: %s", shape, ctx.message);
    return g;
}

static cog_labelgrid *read_ok(const char *path, const cog_read_options *o)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = NULL;
    if (cog_read_labels(&ctx, path, o, &g) != COG_OK)
        fail_msg("reading %s: %s", path, ctx.message);
    return g;
}

static void write_ok(const char *path, const cog_labelgrid *g, const float *values, const cog_volume_write_options *o)
{
    cog_context ctx;
    cog_context_init(&ctx);
    if (cog_write_volume(&ctx, path, g, values, o) != COG_OK)
        fail_msg("writing %s: %s", path, ctx.message);
}

/* Same voxels, spacing and origin (NIfTI keeps them as float32). */
static void assert_same_grid(const char *path, const cog_labelgrid *a, const cog_labelgrid *b)
{
    if (a->nx != b->nx || a->ny != b->ny || a->nz != b->nz)
        fail_msg("%s: %d x %d x %d read back as %d x %d x %d", path, (int)a->nx, (int)a->ny, (int)a->nz, (int)b->nx,
                 (int)b->ny, (int)b->nz);
    size_t n = cog_labelgrid_voxels(a);
    for (size_t i = 0; i < n; i++)
        if (cog_labelgrid_get(a, i) != cog_labelgrid_get(b, i))
            fail_msg("%s: voxel %zu: %d read back as %d", path, i, (int)cog_labelgrid_get(a, i), (int)cog_labelgrid_get(b, i));
    for (int d = 0; d < 3; d++) {
        if (fabs(a->spacing[d] - b->spacing[d]) > 1e-6 * a->spacing[d])
            fail_msg("%s: spacing[%d] %g read back as %g", path, d, a->spacing[d], b->spacing[d]);
        if (fabs(a->origin[d] - b->origin[d]) > 1e-5 * (1 + fabs(a->origin[d])))
            fail_msg("%s: origin[%d] %g read back as %g", path, d, a->origin[d], b->origin[d]);
    }
}

/* ---- round trips -------------------------------------------------------- */

static const char *const names[] = {"v.nii", "v.nii.gz", "v.mha", "vz.mha", "v.mhd", "v.nrrd", "vz.nrrd", "v.nhdr",
                                    "v.inr", "v.inr.gz", "V.NII", "V.Inr.Gz"};

static void test_round_trips(void **state)
{
    (void)state;
    static const struct {
        cog_volume_sample file;
        cog_sample_type grid;
        int scale;
        cog_sample_type expect;
    } types[] = {
        {COG_VOLUME_U8, COG_SAMPLE_U8, 80, COG_SAMPLE_U8},
        {COG_VOLUME_I8, COG_SAMPLE_I8, -40, COG_SAMPLE_I8},
        {COG_VOLUME_U16, COG_SAMPLE_U16, 20000, COG_SAMPLE_U16},
        {COG_VOLUME_I16, COG_SAMPLE_I16, -10000, COG_SAMPLE_I16},
        {COG_VOLUME_U32, COG_SAMPLE_U32, 700000000, COG_SAMPLE_U32},
        {COG_VOLUME_I32, COG_SAMPLE_I32, -700000000, COG_SAMPLE_I32},
        /* Integral floats are labels; the type is the smallest that holds them. */
        {COG_VOLUME_F32, COG_SAMPLE_I32, -3000, COG_SAMPLE_I16},
        {COG_VOLUME_F64, COG_SAMPLE_I32, 100000, COG_SAMPLE_U32},
    };
    char path[4096];
    int cases = 0;
    for (size_t t = 0; t < sizeof types / sizeof types[0]; t++) {
        /* Odd, unequal sizes: a swapped or flipped axis cannot go unnoticed. */
        cog_labelgrid *g = make_grid("shells", 23, 17, 9, types[t].grid, types[t].scale);
        for (size_t f = 0; f < sizeof names / sizeof names[0]; f++) {
            for (int be = 0; be < 2; be++) {
                cog_volume_write_options o;
                cog_volume_write_options_init(&o);
                o.type = types[t].file;
                o.big_endian = be;
                o.gzip = strncmp(names[f], "vz", 2) == 0 ? 1 : -1;
                test_scratch_path(names[f], path, sizeof path);
                write_ok(path, g, NULL, &o);
                cog_labelgrid *r = read_ok(path, NULL);
                assert_same_grid(path, g, r);
                if (r->type != types[t].expect)
                    fail_msg("%s: type %s, expected %s", path, cog_sample_type_name(r->type),
                             cog_sample_type_name(types[t].expect));
                assert_int_equal(r->nlabel, g->nlabel);
                assert_int_equal(r->nface, g->nface);
                cog_labelgrid_free(r);
                cases++;
            }
        }
        cog_labelgrid_free(g);
    }
    assert_int_equal(cases, 8 * 12 * 2);

    /* A 2D image in every format: nz = 1, spacing z 1 (2D headers hold no z origin). */
    cog_labelgrid *g = make_grid("shells", 31, 20, 1, COG_SAMPLE_U8, 1);
    g->origin[2] = 0;
    for (size_t f = 0; f < sizeof names / sizeof names[0]; f++) {
        cog_volume_write_options o;
        cog_volume_write_options_init(&o);
        test_scratch_path(names[f], path, sizeof path);
        write_ok(path, g, NULL, &o);
        cog_labelgrid *r = read_ok(path, NULL);
        assert_int_equal(r->nz, 1);
        g->spacing[2] = r->spacing[2];
        assert_same_grid(path, g, r);
        assert_float_equal(r->spacing[2], 1.0, 0);
        cog_labelgrid_free(r);
    }
    cog_labelgrid_free(g);

    /* Narrow volumes (VTK's NRRD reader takes a first axis of up to 9
     * samples for vector components): 1 to 9 voxels along x, 2D and 3D. */
    for (int nx = 1; nx <= 9; nx++) {
        for (int nz = 1; nz <= 3; nz += 2) {
            cog_labelgrid *n = NULL;
            assert_int_equal(cog_labelgrid_create(NULL, nx, 5, nz, &n), COG_OK);
            for (size_t i = 0; i < cog_labelgrid_voxels(n); i++)
                cog_labelgrid_set(NULL, n, i, (int32_t)(i * 7 % 5));
            n->type = COG_SAMPLE_I16;
            n->spacing[0] = 0.5;
            n->origin[1] = -2;
            assert_int_equal(cog_labelgrid_analyze(NULL, n), COG_OK);
            for (size_t f = 0; f < sizeof names / sizeof names[0]; f++) {
                cog_volume_write_options o;
                cog_volume_write_options_init(&o);
                o.type = COG_VOLUME_I16;
                test_scratch_path(names[f], path, sizeof path);
                write_ok(path, n, NULL, &o);
                bool nrrd = strstr(names[f], ".nrrd") || strstr(names[f], ".nhdr");
                if (nrrd && nz == 1) {
                    /* VTK's reader faults on these: refused with a sentence. */
                    cog_context ctx;
                    cog_context_init(&ctx);
                    cog_labelgrid *r = NULL;
                    assert_int_equal(cog_read_labels(&ctx, path, NULL, &r), COG_ERR_FORMAT);
                    assert_null(r);
                    assert_non_null(strstr(ctx.message, "expected a 2D NRRD image more than 9 samples wide"));
                    continue;
                }
                cog_labelgrid *r = read_ok(path, NULL);
                if (nz == 1)
                    n->spacing[2] = r->spacing[2];
                assert_same_grid(path, n, r);
                cog_labelgrid_free(r);
            }
            cog_labelgrid_free(n);
        }
    }
}

/* Spacing and origin come from the header; the command line overrides them. */
static void test_header_geometry(void **state)
{
    (void)state;
    char path[4096];
    cog_labelgrid *g = make_grid("sphere", 12, 10, 8, COG_SAMPLE_U8, 1);
    g->spacing[0] = 0.3125;
    g->spacing[1] = 0.4;
    g->spacing[2] = 2.5;
    g->origin[0] = -120.5;
    g->origin[1] = 33.0;
    g->origin[2] = -7.75;
    for (size_t f = 0; f < sizeof names / sizeof names[0]; f++) {
        cog_volume_write_options o;
        cog_volume_write_options_init(&o);
        test_scratch_path(names[f], path, sizeof path);
        write_ok(path, g, NULL, &o);
        cog_labelgrid *r = read_ok(path, NULL);
        for (int d = 0; d < 3; d++) {
            assert_float_equal(r->spacing[d], g->spacing[d], 1e-6);
            assert_float_equal(r->origin[d], g->origin[d], 1e-4);
        }
        cog_labelgrid_free(r);
        cog_read_options ro;
        cog_read_options_init(&ro);
        ro.have_spacing = 1;
        ro.spacing[0] = ro.spacing[1] = ro.spacing[2] = 1.5;
        ro.have_origin = 1;
        r = read_ok(path, &ro);
        assert_float_equal(r->spacing[2], 1.5, 0);
        assert_float_equal(r->origin[0], 0, 0);
        cog_labelgrid_free(r);
    }
    /* NIfTI units: millimetres. */
    test_scratch_path("units.nii", path, sizeof path);
    cog_volume_write_options o;
    cog_volume_write_options_init(&o);
    write_ok(path, g, NULL, &o);
    cog_labelgrid *r = read_ok(path, NULL);
    assert_string_equal(r->unit, "mm");
    cog_labelgrid_free(r);
    cog_labelgrid_free(g);
}

/* Flipped and permuted voxel axes come back as the same world grid. */
static void test_orientation(void **state)
{
    (void)state;
    static const double axes[][3][3] = {
        {{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}},   /* LAS-like: x flipped (det < 0: NIfTI qfac = -1) */
        {{-1, 0, 0}, {0, -1, 0}, {0, 0, 1}},  /* LPS-like: a rotation by pi */
        {{1, 0, 0}, {0, 1, 0}, {0, 0, -1}},   /* slices stored top down */
        {{0, 1, 0}, {1, 0, 0}, {0, 0, 1}},    /* file axes i, j along world y, x */
        {{0, 0, -1}, {1, 0, 0}, {0, -1, 0}},  /* a sagittal-like permutation with flips */
    };
    static const char *const files[] = {"o.nii", "o.nii.gz", "o.mha", "o.nrrd"};
    char path[4096];
    cog_labelgrid *g = make_grid("touching", 21, 16, 11, COG_SAMPLE_U8, 1);
    /* Labels without any mirror symmetry, so that every lost flip shows. */
    for (int32_t k = 0; k < g->nz; k++)
        for (int32_t j = 0; j < g->ny; j++)
            for (int32_t i = 0; i < g->nx; i++)
                cog_labelgrid_set(NULL, g, i + g->nx * (j + g->ny * k), (i + 3 * j + 7 * k + i * j * k) % 13);
    assert_int_equal(cog_labelgrid_analyze(NULL, g), COG_OK);
    int cases = 0;
    for (size_t a = 0; a < sizeof axes / sizeof axes[0]; a++) {
        for (size_t f = 0; f < sizeof files / sizeof files[0]; f++) {
            int forms = strstr(files[f], ".nii") ? 3 : 1;
            for (int form = 0; form < forms; form++) {
                cog_volume_write_options o;
                cog_volume_write_options_init(&o);
                memcpy(o.axis, axes[a], sizeof o.axis);
                o.nifti_form = form;
                test_scratch_path(files[f], path, sizeof path);
                write_ok(path, g, NULL, &o);
                cog_labelgrid *r = read_ok(path, NULL);
                assert_same_grid(path, g, r);
                cog_labelgrid_free(r);
                cases++;
            }
        }
    }
    assert_int_equal(cases, 5 * (3 + 3 + 1 + 1));

    /* The file really is stored flipped: voxel 0 of the file is the grid's last along x. */
    cog_labelgrid *h = make_grid("touching", 21, 16, 11, COG_SAMPLE_U8, 1);
    for (size_t i = 0; i < cog_labelgrid_voxels(h); i++)
        cog_labelgrid_set(NULL, h, i, (int32_t)(i % 21));
    cog_volume_write_options o;
    cog_volume_write_options_init(&o);
    memcpy(o.axis, axes[0], sizeof o.axis);
    test_scratch_path("flip.nrrd", path, sizeof path);
    write_ok(path, h, NULL, &o);
    cog_read_options ro;
    cog_read_options_init(&ro);
    cog_text_header th;
    assert_int_equal(cog_nrrd_header_read(NULL, path, &th), COG_OK);
    assert_float_equal(th.vol.axis[0][0], -1, 0);
    assert_float_equal(th.vol.origin[0], h->origin[0] + 20 * h->spacing[0], 1e-12);
    cog_labelgrid *r = read_ok(path, &ro);
    assert_same_grid(path, h, r);
    cog_labelgrid_free(r);
    cog_labelgrid_free(h);

    /* Oblique: 30 degrees about z is refused with a sentence. */
    const double c = cos(M_PI / 6), s = sin(M_PI / 6);
    const double oblique[3][3] = {{c, s, 0}, {-s, c, 0}, {0, 0, 1}};
    for (size_t f = 0; f < sizeof files / sizeof files[0]; f++) {
        cog_volume_write_options_init(&o);
        memcpy(o.axis, oblique, sizeof o.axis);
        test_scratch_path(files[f], path, sizeof path);
        write_ok(path, g, NULL, &o);
        cog_context ctx;
        cog_context_init(&ctx);
        r = (cog_labelgrid *)&ctx;
        assert_int_equal(cog_read_labels(&ctx, path, NULL, &r), COG_ERR_FORMAT);
        assert_null(r);
        assert_non_null(strstr(ctx.message, path));
        assert_non_null(strstr(ctx.message, "oblique"));
    }
    cog_labelgrid_free(g);
}

/* ---- thresholds --------------------------------------------------------- */

static void write_float_tiff(const char *path, const cog_labelgrid *g, const float *v, int first, int count)
{
    TIFF *t = TIFFOpen(path, "w");
    assert_non_null(t);
    for (int k = first; k < first + count; k++) {
        TIFFSetField(t, TIFFTAG_IMAGEWIDTH, (uint32_t)g->nx);
        TIFFSetField(t, TIFFTAG_IMAGELENGTH, (uint32_t)g->ny);
        TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 32);
        TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
        TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, SAMPLEFORMAT_IEEEFP);
        TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
        TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
        TIFFSetField(t, TIFFTAG_COMPRESSION, COMPRESSION_ADOBE_DEFLATE);
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 8);
        for (int32_t y = 0; y < g->ny; y++) {
            float row[256];
            memcpy(row, v + ((size_t)k * g->ny + y) * g->nx, sizeof(float) * g->nx);
            assert_true(TIFFWriteScanline(t, row, (uint32_t)y, 0) >= 0);
        }
        TIFFWriteDirectory(t);
    }
    TIFFClose(t);
}

/* Labels of the values under the thresholds, by the definition. */
static int32_t classify(const double *t, int n, double v)
{
    int32_t l = 0;
    for (int i = 0; i < n; i++)
        l += t[i] <= v;
    return l;
}

static void check_classes(const char *path, const cog_labelgrid *r, const float *v, const double *t, int nt)
{
    size_t n = cog_labelgrid_voxels(r);
    for (size_t i = 0; i < n; i++)
        if (cog_labelgrid_get(r, i) != classify(t, nt, v[i]))
            fail_msg("%s: voxel %zu of value %.9g has label %d, expected %d", path, i, (double)v[i], (int)cog_labelgrid_get(r, i),
                     (int)classify(t, nt, v[i]));
    assert_int_equal(r->type, COG_SAMPLE_U8);
}

static double label_volume(const cog_labelgrid *r, int32_t label)
{
    cog_index li = cog_labelgrid_label_index(r, label);
    return li == COG_NONE ? 0 : (double)r->label_voxels[li] * r->spacing[0] * r->spacing[1] * r->spacing[2];
}

static void test_thresholds_float(void **state)
{
    (void)state;
    char path[4096];
    cog_labelgrid *g = make_grid("sphere", 40, 44, 36, COG_SAMPLE_U8, 1);
    g->spacing[0] = g->spacing[1] = 1.0;
    g->spacing[2] = 1.25;
    cog_synth_intensity si;
    cog_synth_intensity_init(g, &si);
    float *v = NULL;
    assert_int_equal(cog_synth_intensity_sample(NULL, g, &si, &v), COG_OK);
    /* The phantom is what its header comment says. */
    assert_float_equal(cog_synth_intensity_at(&si, si.centre), 2000.0, 1e-6);
    double edge[3] = {si.centre[0] + si.r1, si.centre[1], si.centre[2]};
    assert_float_equal(cog_synth_intensity_at(&si, edge), 500.0, 1e-6);

    static const char *const files[] = {"ct.nii", "ct.nii.gz", "ct.mha", "ctz.mha", "ct.nrrd", "ctz.nrrd", "ct.inr",
                                        "ct.inr.gz", "ct.tif", "ct_slices"};
    const double one[1] = {500}, two[2] = {500, 1500};
    double ball1 = 4.0 / 3.0 * M_PI * si.r1 * si.r1 * si.r1, ball2 = 4.0 / 3.0 * M_PI * si.r2 * si.r2 * si.r2;
    for (size_t f = 0; f < sizeof files / sizeof files[0]; f++) {
        test_scratch_path(files[f], path, sizeof path);
        if (strcmp(files[f], "ct.tif") == 0) {
            write_float_tiff(path, g, v, 0, g->nz);
        } else if (strcmp(files[f], "ct_slices") == 0) {
            mkdir(path, 0777);
            for (int k = 0; k < g->nz; k++) {
                char slice[4200];
                snprintf(slice, sizeof slice, "%s/slice_%d.tif", path, k);
                write_float_tiff(slice, g, v, k, 1);
            }
        } else {
            cog_volume_write_options o;
            cog_volume_write_options_init(&o);
            o.type = COG_VOLUME_F32;
            o.gzip = strncmp(files[f], "ctz", 3) == 0 ? 1 : -1;
            write_ok(path, g, v, &o);
        }
        /* Without thresholds the intensities are no labels: the message says what to do. */
        cog_context ctx;
        cog_context_init(&ctx);
        cog_labelgrid *r = NULL;
        assert_int_equal(cog_read_labels(&ctx, path, NULL, &r), COG_ERR_FORMAT);
        assert_null(r);
        assert_non_null(strstr(ctx.message, "--threshold"));
        assert_non_null(strstr(ctx.message, path));

        cog_read_options ro;
        cog_read_options_init(&ro);
        /* Hand-made TIFFs carry no spacing. */
        if (strstr(files[f], "ct.tif") || strstr(files[f], "slices")) {
            ro.have_spacing = 1;
            memcpy(ro.spacing, g->spacing, sizeof ro.spacing);
        }
        ro.nthreshold = 1;
        ro.threshold[0] = one[0];
        r = read_ok(path, &ro);
        check_classes(path, r, v, one, 1);
        assert_int_equal(r->nlabel, 2);
        /* The thresholded ball against its analytic volume (voxelised). */
        assert_true(fabs(label_volume(r, 1) - ball1) < 0.03 * ball1);
        cog_labelgrid_free(r);

        ro.nthreshold = 2;
        memcpy(ro.threshold, two, sizeof two);
        r = read_ok(path, &ro);
        check_classes(path, r, v, two, 2);
        assert_int_equal(r->nlabel, 3);
        assert_true(fabs(label_volume(r, 2) - ball2) < 0.06 * ball2);
        assert_true(fabs(label_volume(r, 1) - (ball1 - ball2)) < 0.04 * (ball1 - ball2));
        /* Tissue touches air and bone, bone never touches air. */
        assert_int_equal(r->nface, 2);
        assert_int_not_equal(cog_labelgrid_face_id(r, 0, 1), COG_NONE);
        assert_int_equal(cog_labelgrid_face_id(r, 0, 2), COG_NONE);
        cog_labelgrid_free(r);
    }
    free(v);
    cog_labelgrid_free(g);
}

/* Integer CT-like data (int16, air at -1000): every reader classes it too. */
static void test_thresholds_integer(void **state)
{
    (void)state;
    char path[4096];
    cog_labelgrid *g = make_grid("sphere", 30, 26, 20, COG_SAMPLE_I16, 1);
    cog_synth_intensity si;
    cog_synth_intensity_init(g, &si);
    si.offset = -1000;
    float *v = NULL;
    assert_int_equal(cog_synth_intensity_sample(NULL, g, &si, &v), COG_OK);
    size_t n = cog_labelgrid_voxels(g);
    for (size_t i = 0; i < n; i++) {
        v[i] = nearbyintf(v[i]);
        cog_labelgrid_set(NULL, g, i, (int32_t)v[i]);
    }
    g->type = COG_SAMPLE_I16;
    /* Thresholds at values that occur: the centre's (bone) and the corner's (air) plus one. */
    const double t[3] = {-999, 0, v[(size_t)g->nx * (g->ny * (g->nz / 2) + g->ny / 2) + g->nx / 2]};
    assert_true(t[2] > 500);
    static const char *const files[] = {"hu.nii", "hu.mha", "hu.nrrd", "hu.inr.gz", "hu.tif", "hu.raw"};
    for (size_t f = 0; f < sizeof files / sizeof files[0]; f++) {
        test_scratch_path(files[f], path, sizeof path);
        cog_read_options ro;
        cog_read_options_init(&ro);
        if (strstr(files[f], ".tif")) {
            cog_tiff_write_options to;
            cog_tiff_write_options_init(&to);
            assert_int_equal(cog_write_tiff_stack(NULL, path, g, &to), COG_OK);
        } else if (strstr(files[f], ".raw")) {
            assert_int_equal(cog_write_raw(NULL, path, g, COG_SAMPLE_I16, 1), COG_OK);
            ro.raw_dims[0] = g->nx;
            ro.raw_dims[1] = g->ny;
            ro.raw_dims[2] = g->nz;
            ro.raw_type = COG_SAMPLE_I16;
            ro.raw_big_endian = 1;
        } else {
            cog_volume_write_options o;
            cog_volume_write_options_init(&o);
            o.type = COG_VOLUME_I16;
            write_ok(path, g, NULL, &o);
        }
        /* As labels they are kept as they are... */
        cog_labelgrid *r = read_ok(path, &ro);
        assert_int_equal(r->type, COG_SAMPLE_I16);
        assert_int_equal(r->label_value[0], -1000);
        cog_labelgrid_free(r);
        /* ...and classed with thresholds. */
        ro.nthreshold = 3;
        memcpy(ro.threshold, t, sizeof t);
        r = read_ok(path, &ro);
        check_classes(path, r, v, t, 3);
        assert_int_equal(r->nlabel, 4);
        cog_labelgrid_free(r);
    }
    /* A folder of 16-bit PNG slices (unsigned: air shifted to 0). */
    for (size_t i = 0; i < n; i++) {
        v[i] += 1000;
        cog_labelgrid_set(NULL, g, i, cog_labelgrid_get(g, i) + 1000);
    }
    test_scratch_path("hu_png", path, sizeof path);
    assert_int_equal(cog_write_slice_folder(NULL, path, "png", g, COG_SAMPLE_U16, 0), COG_OK);
    cog_read_options ro;
    cog_read_options_init(&ro);
    const double tp[3] = {500, 1000, 1500};
    ro.nthreshold = 3;
    memcpy(ro.threshold, tp, sizeof tp);
    cog_labelgrid *r = read_ok(path, &ro);
    check_classes(path, r, v, tp, 3);
    assert_int_equal(r->nlabel, 4);
    cog_labelgrid_free(r);
    free(v);
    cog_labelgrid_free(g);
}

static void expect_fail(const char *path, const cog_read_options *o, cog_status want, const char *fragment)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = (cog_labelgrid *)&ctx;
    cog_status st = cog_read_labels(&ctx, path, o, &g);
    if (st != want)
        fail_msg("%s: status %s, expected %s (%s)", path, cog_status_string(st), cog_status_string(want), ctx.message);
    assert_null(g);
    if (!strstr(ctx.message, fragment))
        fail_msg("message \"%s\" lacks \"%s\"", ctx.message, fragment);
    if (!strstr(ctx.message, path))
        fail_msg("message \"%s\" does not name %s", ctx.message, path);
    assert_null(strchr(ctx.message, '\n'));
}

static void test_threshold_options(void **state)
{
    (void)state;
    char path[4096];
    cog_labelgrid *g = make_grid("shells", 24, 22, 12, COG_SAMPLE_U8, 1);
    assert_int_equal(g->nlabel, 4);
    test_scratch_path("t.nii", path, sizeof path);
    cog_volume_write_options o;
    cog_volume_write_options_init(&o);
    write_ok(path, g, NULL, &o);
    cog_read_options ro;
    cog_read_options_init(&ro);
    ro.nthreshold = 2;
    ro.threshold[0] = 5;
    ro.threshold[1] = 2;
    expect_fail(path, &ro, COG_ERR_ARG, "thresholds: expected strictly ascending values, found 2 after 5");
    ro.threshold[1] = 5;
    expect_fail(path, &ro, COG_ERR_ARG, "ascending");
    ro.threshold[1] = NAN;
    expect_fail(path, &ro, COG_ERR_ARG, "finite");
    ro.nthreshold = COG_READ_MAX_THRESHOLDS + 1;
    expect_fail(path, &ro, COG_ERR_ARG, "thresholds: expected 0 to");
    /* Thresholds equal to values present: a value at a threshold is above it. */
    ro.nthreshold = 1;
    ro.threshold[0] = 1;
    cog_labelgrid *r = read_ok(path, &ro);
    for (size_t i = 0; i < cog_labelgrid_voxels(g); i++)
        assert_int_equal(cog_labelgrid_get(r, i), cog_labelgrid_get(g, i) >= 1);
    assert_int_equal(r->nlabel, 2);
    cog_labelgrid_free(r);
    ro.nthreshold = 2;
    ro.threshold[0] = 1;
    ro.threshold[1] = 3;
    r = read_ok(path, &ro);
    for (size_t i = 0; i < cog_labelgrid_voxels(g); i++)
        assert_int_equal(cog_labelgrid_get(r, i), (cog_labelgrid_get(g, i) >= 1) + (cog_labelgrid_get(g, i) >= 3));
    assert_int_equal(r->nlabel, 3);
    cog_labelgrid_free(r);
    /* Colour images have no intensity to threshold. */
    uint8_t rgb[3 * 64];
    for (int i = 0; i < 64; i++) {
        rgb[3 * i] = (uint8_t)(4 * i);
        rgb[3 * i + 1] = 7;
        rgb[3 * i + 2] = 200;
    }
    test_scratch_path("colour.png", path, sizeof path);
    assert_int_equal(cog_write_image_rgb(NULL, path, 8, 8, 3, rgb), COG_OK);
    expect_fail(path, &ro, COG_ERR_ARG, "expected a grey image to threshold");
    cog_labelgrid_free(g);
}

/* ---- bad input ---------------------------------------------------------- */

static void cut_file(const char *src, const char *dst, double fraction)
{
    FILE *in = fopen(src, "rb");
    assert_non_null(in);
    fseek(in, 0, SEEK_END);
    long size = ftell(in);
    fseek(in, 0, SEEK_SET);
    char *buf = malloc((size_t)size);
    assert_int_equal(fread(buf, 1, (size_t)size, in), (size_t)size);
    fclose(in);
    FILE *out = fopen(dst, "wb");
    assert_non_null(out);
    fwrite(buf, 1, (size_t)((double)size * fraction), out);
    fclose(out);
    free(buf);
}

/* Overwrites bytes of a file at an offset. */
static void patch(const char *path, long at, const void *bytes, size_t n)
{
    FILE *f = fopen(path, "r+b");
    assert_non_null(f);
    fseek(f, at, SEEK_SET);
    assert_int_equal(fwrite(bytes, 1, n, f), n);
    fclose(f);
}

static void patch16(const char *path, long at, int16_t v)
{
    patch(path, at, &v, 2);
}

static void patchf(const char *path, long at, float v)
{
    patch(path, at, &v, 4);
}

/* Replaces the first occurrence of `from` in a text header by `to`. */
static void edit_text(const char *src, const char *dst, const char *from, const char *to)
{
    FILE *in = fopen(src, "rb");
    assert_non_null(in);
    fseek(in, 0, SEEK_END);
    long size = ftell(in);
    fseek(in, 0, SEEK_SET);
    char *buf = malloc((size_t)size + 1);
    assert_int_equal(fread(buf, 1, (size_t)size, in), (size_t)size);
    buf[size] = 0;
    fclose(in);
    char *at = strstr(buf, from);
    if (!at)
        fail_msg("%s: no \"%s\" to replace", src, from);
    FILE *out = fopen(dst, "wb");
    assert_non_null(out);
    fwrite(buf, 1, (size_t)(at - buf), out);
    fputs(to, out);
    size_t rest = (size_t)(size - (at - buf) - (long)strlen(from));
    fwrite(at + strlen(from), 1, rest, out);
    fclose(out);
    free(buf);
}

static void test_bad_inputs(void **state)
{
    (void)state;
    char path[4096], bad[4096];
    cog_labelgrid *g = make_grid("sphere", 32, 30, 20, COG_SAMPLE_U8, 1);
    cog_volume_write_options o;
    cog_volume_write_options_init(&o);
    o.type = COG_VOLUME_I16;

    /* Truncated: half of each file. */
    static const struct { const char *name; const char *fragment; } cuts[] = {
        {"c.nii", "truncated file"},   {"c.mha", "truncated file"},       {"c.nrrd", "truncated file"},
        {"c.inr", "truncated file"},   {"c.nii.gz", "expected readable samples"},
        {"c.inr.gz", "expected"},      {"cz.mha", "expected"},           {"cz.nrrd", "expected"}};
    for (size_t c = 0; c < sizeof cuts / sizeof cuts[0]; c++) {
        test_scratch_path(cuts[c].name, path, sizeof path);
        o.gzip = strncmp(cuts[c].name, "cz", 2) == 0 ? 1 : -1;
        write_ok(path, g, NULL, &o);
        snprintf(bad, sizeof bad, "%s/cut_%s", test_scratch_dir(), cuts[c].name);
        cut_file(path, bad, 0.5);
        expect_fail(bad, NULL, COG_ERR_FORMAT, cuts[c].fragment);
        /* Cut inside the header. */
        cut_file(path, bad, strstr(cuts[c].name, ".gz") ? 0.01 : 0.0);
        cog_context ctx;
        cog_context_init(&ctx);
        cog_labelgrid *r = NULL;
        assert_int_not_equal(cog_read_labels(&ctx, bad, NULL, &r), COG_OK);
        assert_null(r);
        assert_non_null(strstr(ctx.message, bad));
        assert_null(strchr(ctx.message, '\n'));
    }
    o.gzip = -1;

    /* Wrong magic / not the format at all. */
    static const struct { const char *name; const char *fragment; } junk[] = {
        {"junk.nii", "expected a NIfTI-1 file"}, {"junk.nii.gz", "expected a NIfTI-1 file"},
        {"junk.mha", "expected a MetaImage header"}, {"junk.nrrd", "expected a NRRD file starting with"},
        {"junk.inr", "expected an INR file starting with"}, {"junk.inr.gz", "expected an INR file"}};
    for (size_t j = 0; j < sizeof junk / sizeof junk[0]; j++) {
        test_scratch_path(junk[j].name, path, sizeof path);
        char text[600];
        memset(text, 'x', sizeof text - 1);
        text[sizeof text - 1] = 0;
        test_write_text(path, text);
        expect_fail(path, NULL, COG_ERR_FORMAT, junk[j].fragment);
    }
    test_scratch_path("empty.nii", path, sizeof path);
    test_write_text(path, "");
    expect_fail(path, NULL, COG_ERR_FORMAT, "found an empty file");
    test_scratch_path("empty.inr", path, sizeof path);
    test_write_text(path, "");
    expect_fail(path, NULL, COG_ERR_FORMAT, "found an empty file");
    expect_fail("/nonexistent/x.nii.gz", NULL, COG_ERR_IO, "cannot open the file");
    expect_fail("/nonexistent/x.inr", NULL, COG_ERR_IO, "cannot open the file");

    /* NIfTI header fields (little-endian .nii: offsets of the NIfTI-1 header). */
    test_scratch_path("n.nii", path, sizeof path);
    write_ok(path, g, NULL, &o);
    static const struct { int16_t code, bits; const char *fragment; } types[] = {
        {32, 64, "complex64"}, {128, 24, "RGB24"}, {1024, 64, "int64"}, {2304, 32, "RGBA32"}};
    for (size_t t = 0; t < sizeof types / sizeof types[0]; t++) {
        test_scratch_path("type.nii", bad, sizeof bad);
        cut_file(path, bad, 1.0);
        patch16(bad, 70, types[t].code);
        patch16(bad, 72, types[t].bits);
        expect_fail(bad, NULL, COG_ERR_FORMAT, types[t].fragment);
    }
    test_scratch_path("time.nii", bad, sizeof bad);
    cut_file(path, bad, 1.0);
    patch16(bad, 40, 4);
    patch16(bad, 48, 3);
    expect_fail(bad, NULL, COG_ERR_FORMAT, "3 time points");
    test_scratch_path("vector.nii", bad, sizeof bad);
    cut_file(path, bad, 1.0);
    patch16(bad, 40, 5);
    patch16(bad, 50, 3);
    expect_fail(bad, NULL, COG_ERR_FORMAT, "3 values per voxel");
    test_scratch_path("huge.nii", bad, sizeof bad);
    cut_file(path, bad, 1.0);
    for (int d = 0; d < 3; d++)
        patch16(bad, 42 + 2 * d, 32767);
    expect_fail(bad, NULL, COG_ERR_FORMAT, "truncated file");
    test_scratch_path("negdim.nii", bad, sizeof bad);
    cut_file(path, bad, 1.0);
    patch16(bad, 44, -5);
    {
        cog_context ctx;
        cog_context_init(&ctx);
        cog_labelgrid *r = NULL;
        assert_int_not_equal(cog_read_labels(&ctx, bad, NULL, &r), COG_OK);
        assert_null(r);
        assert_non_null(strstr(ctx.message, bad));
    }
    /* Negative and zero spacing, no sform or qform to take it from. */
    test_scratch_path("negspacing.nii", bad, sizeof bad);
    cut_file(path, bad, 1.0);
    patch16(bad, 252, 0);
    patch16(bad, 254, 0);
    patchf(bad, 84, -0.75f);
    expect_fail(bad, NULL, COG_ERR_FORMAT, "expected a positive voxel spacing, found -0.75 along axis j");
    patchf(bad, 84, 0.0f);
    expect_fail(bad, NULL, COG_ERR_FORMAT, "expected a positive voxel spacing, found 0 along axis j");
    /* A float NIfTI with fractional values and no threshold. */
    float *fv = malloc(sizeof(float) * cog_labelgrid_voxels(g));
    for (size_t i = 0; i < cog_labelgrid_voxels(g); i++)
        fv[i] = (float)cog_labelgrid_get(g, i) * 0.5f;
    cog_volume_write_options fo;
    cog_volume_write_options_init(&fo);
    fo.type = COG_VOLUME_F32;
    test_scratch_path("half.nii", bad, sizeof bad);
    write_ok(bad, g, fv, &fo);
    expect_fail(bad, NULL, COG_ERR_FORMAT, "use --threshold T or --thresholds");
    /* Rescaled integers that are no longer integral. */
    cog_volume_write_options so;
    cog_volume_write_options_init(&so);
    so.nifti_slope = 0.5;
    test_scratch_path("scaled.nii", bad, sizeof bad);
    write_ok(bad, g, NULL, &so);
    expect_fail(bad, NULL, COG_ERR_FORMAT, "rescaled uint8");
    free(fv);

    /* MetaImage header fields. */
    test_scratch_path("m.mha", path, sizeof path);
    write_ok(path, g, NULL, &o);
    static const struct { const char *from, *to, *fragment; cog_status st; } meta[] = {
        {"ElementType = MET_SHORT", "ElementType = MET_LONG_LONG", "expected ElementType MET_UCHAR", COG_ERR_FORMAT},
        {"ElementType = MET_SHORT", "ElementNumberOfChannels = 3\nElementType = MET_SHORT",
         "found ElementNumberOfChannels = 3", COG_ERR_FORMAT},
        {"ElementSpacing = 0.5", "ElementSpacing = -0.5", "found -0.5 along axis i", COG_ERR_FORMAT},
        {"ElementSpacing = 0.5 0.75", "ElementSpacing = 0.5 0", "found 0 along axis j", COG_ERR_FORMAT},
        {"DimSize = 32 30 20", "DimSize = 4000000000 4000000000 20", "overflow", COG_ERR_LIMIT},
        {"DimSize = 32 30 20", "DimSize = 32 -30 20", "expected positive dimensions", COG_ERR_FORMAT},
        {"ObjectType = Image", "ObjectType = Tube", "expected ObjectType = Image", COG_ERR_FORMAT},
        {"ElementDataFile = LOCAL", "ElementDataFile = LIST", "found a list of slices", COG_ERR_FORMAT},
        {"NDims = 3", "NDims = 4", "expected NDims = 2 or 3", COG_ERR_FORMAT},
        {"NDims = 3", "NDims = 2", "expected 2 sizes in DimSize (NDims), found 3", COG_ERR_FORMAT},
    };
    for (size_t m = 0; m < sizeof meta / sizeof meta[0]; m++) {
        test_scratch_path("bad.mha", bad, sizeof bad);
        edit_text(path, bad, meta[m].from, meta[m].to);
        expect_fail(bad, NULL, meta[m].st, meta[m].fragment);
    }
    test_scratch_path("lost.mhd", bad, sizeof bad);
    write_ok(bad, g, NULL, &o);
    char raw[4096];
    test_scratch_path("lost.raw", raw, sizeof raw);
    remove(raw);
    expect_fail(bad, NULL, COG_ERR_IO, "cannot open its data file");

    /* NRRD header fields. */
    test_scratch_path("r.nrrd", path, sizeof path);
    write_ok(path, g, NULL, &o);
    static const struct { const char *from, *to, *fragment; cog_status st; } nrrd[] = {
        {"NRRD0004", "NRRX0004", "expected a NRRD file starting with", COG_ERR_FORMAT},
        {"type: int16", "type: int64", "found \"type: int64\"", COG_ERR_FORMAT},
        {"encoding: raw", "encoding: hex", "expected raw, gzip or ascii encoding", COG_ERR_FORMAT},
        {"dimension: 3", "dimension: 4", "expected 4 sizes (the dimension), found 3", COG_ERR_FORMAT},
        {"sizes: 32 30 20", "sizes: 4000000000 4000000000 4000000000", "overflow", COG_ERR_LIMIT},
        {"space directions: (0.5,0,0)", "space directions: (0,0,0)", "found 0 along axis i", COG_ERR_FORMAT},
    };
    for (size_t m = 0; m < sizeof nrrd / sizeof nrrd[0]; m++) {
        test_scratch_path("bad.nrrd", bad, sizeof bad);
        edit_text(path, bad, nrrd[m].from, nrrd[m].to);
        expect_fail(bad, NULL, nrrd[m].st, nrrd[m].fragment);
    }
    /* An RGB vector NRRD: a leading axis of three values. */
    test_scratch_path("rgb.nrrd", bad, sizeof bad);
    test_write_text(bad, "NRRD0004\ntype: uint8\ndimension: 3\nsizes: 3 4 4\nkinds: RGB-color domain domain\n"
                         "encoding: raw\n\n012345678901234567890123456789012345678901234567");
    expect_fail(bad, NULL, COG_ERR_FORMAT, "found 3 per voxel");
    test_scratch_path("rgb4.nrrd", bad, sizeof bad);
    test_write_text(bad, "NRRD0004\ntype: uint8\ndimension: 4\nsizes: 3 2 2 2\nencoding: raw\n\n"
                         "012345678901234567890123");
    expect_fail(bad, NULL, COG_ERR_FORMAT, "one value per voxel");

    /* INR header fields. */
    test_scratch_path("i.inr", path, sizeof path);
    write_ok(path, g, NULL, &o);
    static const struct { const char *from, *to, *fragment; cog_status st; } inr[] = {
        {"VDIM=1", "VDIM=3", "expected one value per voxel (VDIM=1), found VDIM=3", COG_ERR_FORMAT},
        {"TYPE=signed fixed", "TYPE=complex", "found TYPE=complex", COG_ERR_FORMAT},
        {"PIXSIZE=16 bits", "PIXSIZE=64 bits", "found 64-bit signed fixed", COG_ERR_FORMAT},
        {"CPU=decm", "CPU=vax1", "expected CPU=decm", COG_ERR_FORMAT},
        {"VX=0.5\n", "VX=-2.\n", "found -2 along axis i", COG_ERR_FORMAT},
        {"VY=0.75\n", "VY=0.0\n", "found 0 along axis j", COG_ERR_FORMAT},
        {"XDIM=32\n", "XDIM=9000000000\n", "overflow", COG_ERR_LIMIT},
        {"XDIM=32\n", "XDIM=x2\n", "expected a number for XDIM", COG_ERR_FORMAT},
        {"##}", "#}}", "end with \"##}\"", COG_ERR_FORMAT},
    };
    for (size_t m = 0; m < sizeof inr / sizeof inr[0]; m++) {
        test_scratch_path("bad.inr", bad, sizeof bad);
        edit_text(path, bad, inr[m].from, inr[m].to);
        expect_fail(bad, NULL, inr[m].st, inr[m].fragment);
    }
    cog_labelgrid_free(g);
}

/* The byte order of INR: both CPUs give the same volume. */
static void test_inr_endianness(void **state)
{
    (void)state;
    char le[4096], be[4096];
    cog_labelgrid *g = make_grid("shells", 19, 13, 7, COG_SAMPLE_I32, -70000);
    cog_volume_write_options o;
    cog_volume_write_options_init(&o);
    o.type = COG_VOLUME_I32;
    test_scratch_path("le.inr", le, sizeof le);
    write_ok(le, g, NULL, &o);
    o.big_endian = 1;
    test_scratch_path("be.inr", be, sizeof be);
    write_ok(be, g, NULL, &o);
    /* Same header length, different bytes: the samples really are swapped. */
    assert_int_equal(test_file_size(le), test_file_size(be));
    assert_int_equal(test_file_size(le) % 256, (long long)(19 * 13 * 7 * 4) % 256);
    cog_labelgrid *a = read_ok(le, NULL), *b = read_ok(be, NULL);
    assert_same_grid(be, a, b);
    assert_same_grid(le, g, a);
    cog_labelgrid_free(a);
    cog_labelgrid_free(b);
    cog_labelgrid_free(g);
}

/* ---- the CLI -------------------------------------------------------------- */

static int run_info(const char *args, char *err, size_t n, int *lines)
{
    char cmd[24576], errfile[2048], outfile[2048];
    test_scratch_path("cli.err", errfile, sizeof errfile);
    test_scratch_path("cli.out", outfile, sizeof outfile);
    snprintf(cmd, sizeof cmd, "%s/cogmesh info %s >%s 2>%s", test_bin_dir(), args, outfile, errfile);
    int rc = test_run(cmd);
    FILE *f = fopen(errfile, "r");
    err[0] = 0;
    *lines = 0;
    if (f) {
        size_t got = fread(err, 1, n - 1, f);
        err[got] = 0;
        fclose(f);
        for (size_t i = 0; i < got; i++)
            *lines += err[i] == '\n';
    }
    return rc;
}

static void test_cli(void **state)
{
    (void)state;
    char dir[1024], path[2048], bad[2048], args[16384], err[8192];
    int lines;
    char exe[4096];
    snprintf(exe, sizeof exe, "%s/cogmesh", test_bin_dir());
    if (test_file_size(exe) < 0)
        fail_msg("%s is missing (build the cogmesh-cli target)", exe);
    test_scratch_path("cli", dir, sizeof dir);
    mkdir(dir, 0777);
    cog_labelgrid *g = make_grid("shells", 20, 18, 12, COG_SAMPLE_U8, 1);
    snprintf(path, sizeof path, "%s/ok.nii.gz", dir);
    cog_volume_write_options o;
    cog_volume_write_options_init(&o);
    write_ok(path, g, NULL, &o);
    snprintf(args, sizeof args, "%s --json", path);
    assert_int_equal(run_info(args, err, sizeof err, &lines), 0);
    assert_int_equal(lines, 0);
    /* Thresholds through the command line: shells 0..3 at >= 2 are 1. */
    snprintf(args, sizeof args, "%s --threshold 2", path);
    assert_int_equal(run_info(args, err, sizeof err, &lines), 0);
    snprintf(args, sizeof args, "%s --thresholds 1,2.5", path);
    assert_int_equal(run_info(args, err, sizeof err, &lines), 0);

    /* Bad inputs: exit 1, one line naming the file, nothing written. */
    static const char *const cases[][2] = {{"cut.nii", "truncated"}, {"cut.inr.gz", "expected"}, {"junk.mha", "MetaImage"},
                                           {"junk.nrrd", "NRRD"}, {"float.nii", "--threshold"}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        snprintf(bad, sizeof bad, "%s/%s", dir, cases[c][0]);
        if (strstr(cases[c][0], "cut")) {
            write_ok(bad, g, NULL, &o);
            cut_file(bad, bad, 0.4);
        } else if (strstr(cases[c][0], "float")) {
            float *v = malloc(sizeof(float) * cog_labelgrid_voxels(g));
            for (size_t i = 0; i < cog_labelgrid_voxels(g); i++)
                v[i] = 0.25f + (float)cog_labelgrid_get(g, i);
            cog_volume_write_options fo;
            cog_volume_write_options_init(&fo);
            fo.type = COG_VOLUME_F32;
            write_ok(bad, g, v, &fo);
            free(v);
        } else {
            test_write_text(bad, "garbage garbage garbage\n");
        }
    }
    char listing[2048], listing2[2048];
    snprintf(args, sizeof args, "ls -l %s | md5sum > %s/../cli_before", dir, dir);
    test_run(args);
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        snprintf(bad, sizeof bad, "%s/%s", dir, cases[c][0]);
        int rc = run_info(bad, err, sizeof err, &lines);
        if (rc != 1 || lines != 1 || !strstr(err, bad) || !strstr(err, cases[c][1]) || strncmp(err, "cogmesh: ", 9) != 0)
            fail_msg("cogmesh info %s: exit %d, %d lines: %s", bad, rc, lines, err);
    }
    /* Bad threshold options: usage errors, exit 2. */
    static const char *const usage[][2] = {{"--thresholds 500,100", "ascending"},
                                           {"--thresholds 1,1", "ascending"},
                                           {"--threshold abc", "--threshold"},
                                           {"--threshold nan", "--threshold"},
                                           {"--thresholds 1,,2", "--thresholds"},
                                           {"--threshold 1 --thresholds 2,3", "one of"}};
    for (size_t u = 0; u < sizeof usage / sizeof usage[0]; u++) {
        snprintf(args, sizeof args, "%s %s", path, usage[u][0]);
        int rc = run_info(args, err, sizeof err, &lines);
        if (rc != 2 || lines != 1 || !strstr(err, usage[u][1]))
            fail_msg("cogmesh info %s: exit %d, %d lines: %s", args, rc, lines, err);
    }
    /* cogmesh-synth writes the volumes and the phantom; the sidecar tells the format. */
    snprintf(args, sizeof args,
             "%s/cogmesh-synth --intensity --intensity-offset -1000 --size 30,28,24 --spacing 1,1,1.5 --gzip "
             "-o %s/../phantom.nrrd >/dev/null",
             test_bin_dir(), dir);
    assert_int_equal(test_run(args), 0);
    snprintf(bad, sizeof bad, "%s/../phantom.nrrd", dir);
    cog_read_options ro;
    cog_read_options_init(&ro);
    ro.nthreshold = 2;
    ro.threshold[0] = -500;
    ro.threshold[1] = 500;
    cog_labelgrid *r = read_ok(bad, &ro);
    assert_int_equal(r->nlabel, 3);
    assert_float_equal(r->spacing[2], 1.5, 0);
    cog_synth_intensity si;
    cog_synth_intensity_init(r, &si);
    double v2 = 4.0 / 3.0 * M_PI * si.r2 * si.r2 * si.r2;
    assert_true(fabs(label_volume(r, 2) - v2) < 0.1 * v2);
    cog_labelgrid_free(r);
    snprintf(args, sizeof args, "grep -q '\"format\": \"nrrd\"' %s/../phantom.nrrd.json && "
             "grep -q '\"compressed\": true' %s/../phantom.nrrd.json", dir, dir);
    assert_int_equal(test_run(args), 0);
    snprintf(args, sizeof args, "%s/cogmesh-synth torus --size 24,20,16 --type int16 --label-scale -7 -o %s/../t.INR.GZ "
             ">/dev/null && %s/cogmesh-synth torus --size 24,20,16 --type int16 --label-scale -7 --format tiff "
             "-o %s/../t.tif >/dev/null", test_bin_dir(), dir, test_bin_dir(), dir);
    assert_int_equal(test_run(args), 0);
    snprintf(bad, sizeof bad, "%s/../t.INR.GZ", dir);
    r = read_ok(bad, NULL);
    snprintf(bad, sizeof bad, "%s/../t.tif", dir);
    cog_labelgrid *r2 = read_ok(bad, NULL);
    assert_same_grid(bad, r2, r);
    assert_int_equal(r->label_value[0], -7);
    cog_labelgrid_free(r);
    cog_labelgrid_free(r2);
    snprintf(args, sizeof args, "%s/cogmesh-synth sphere --intensity -o %s/../x.nii 2>/dev/null", test_bin_dir(), dir);
    assert_int_equal(test_run(args), 2);
    snprintf(args, sizeof args, "%s/cogmesh-synth --intensity -o %s/../x.tif 2>/dev/null", test_bin_dir(), dir);
    assert_int_equal(test_run(args), 2);

    snprintf(args, sizeof args, "ls -l %s | md5sum > %s/../cli_after", dir, dir);
    test_run(args);
    snprintf(listing, sizeof listing, "%s/../cli_before", dir);
    snprintf(listing2, sizeof listing2, "%s/../cli_after", dir);
    snprintf(args, sizeof args, "cmp -s %s %s", listing, listing2);
    assert_int_equal(test_run(args), 0);
    cog_labelgrid_free(g);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trips),
        cmocka_unit_test(test_header_geometry),
        cmocka_unit_test(test_orientation),
        cmocka_unit_test(test_thresholds_float),
        cmocka_unit_test(test_thresholds_integer),
        cmocka_unit_test(test_threshold_options),
        cmocka_unit_test(test_bad_inputs),
        cmocka_unit_test(test_inr_endianness),
        cmocka_unit_test(test_cli),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
