/*
 * test_readers.c: every reader against data-synth: TIFF stacks in every
 * sample type, codec and layout (strips, tiles, BigTIFF), spacing from
 * ImageJ descriptions and resolution tags, slice folders and globs in
 * natural order, raw volumes in both byte orders, grey and colour 2D images
 * with palettes; then the bad-input matrix, each case one clear sentence.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "cogmesh_io.h"
#include "image_write.h"
#include "io_private.h"
#include "synth.h"
#include "testlib_scratch.h"

#include <math.h>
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
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = NULL;
    if (cog_synth_generate(&ctx, &p, &g, NULL) != COG_OK)
        fail_msg("synth %s: %s", shape, ctx.message);
    return g;
}

static void assert_same_labels(const cog_labelgrid *a, const cog_labelgrid *b)
{
    assert_int_equal(a->nx, b->nx);
    assert_int_equal(a->ny, b->ny);
    assert_int_equal(a->nz, b->nz);
    size_t n = cog_labelgrid_voxels(a);
    for (size_t i = 0; i < n; i++)
        if (cog_labelgrid_get(a, i) != cog_labelgrid_get(b, i))
            fail_msg("voxel %zu: %d read back as %d", i, (int)cog_labelgrid_get(a, i), (int)cog_labelgrid_get(b, i));
    assert_int_equal(a->nlabel, b->nlabel);
    assert_int_equal(a->nface, b->nface);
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

static void test_tiff_matrix(void **state)
{
    (void)state;
    static const cog_sample_type types[] = {COG_SAMPLE_U8, COG_SAMPLE_I8, COG_SAMPLE_U16,
                                            COG_SAMPLE_I16, COG_SAMPLE_U32, COG_SAMPLE_I32};
    /* Scales push the stored labels to the top of each type's range. */
    static const int scales[] = {80, -40, 20000, -10000, 700000000, -700000000};
    static const cog_tiff_compression codecs[] = {COG_TIFF_NONE, COG_TIFF_DEFLATE, COG_TIFF_LZW,
                                                  COG_TIFF_PACKBITS};
    char path[4096];
    int cases = 0;
    for (int t = 0; t < 6; t++) {
        cog_labelgrid *g = make_grid("shells", 37, 21, 9, types[t], scales[t]);
        for (int c = 0; c < 4; c++) {
            for (int layout = 0; layout < 3; layout++) {
                for (int big = 0; big < 2; big++) {
                    cog_tiff_write_options o;
                    cog_tiff_write_options_init(&o);
                    o.compression = codecs[c];
                    o.tile = layout == 2 ? 16 : 0;
                    o.rows_per_strip = layout == 1 ? 4 : 0;
                    o.bigtiff = big;
                    o.predictor = (c == 1 || c == 2) && layout == 1;
                    snprintf(path, sizeof path, "%s/m_%d_%d_%d_%d.tif", test_scratch_dir(), t, c, layout, big);
                    cog_context ctx;
                    cog_context_init(&ctx);
                    if (cog_write_tiff_stack(&ctx, path, g, &o) != COG_OK)
                        fail_msg("writing %s: %s", path, ctx.message);
                    for (int threads = 1; threads <= 3; threads += 2) {
                        cog_read_options ro;
                        cog_read_options_init(&ro);
                        ro.threads = threads;
                        cog_labelgrid *r = read_ok(path, &ro);
                        assert_same_labels(g, r);
                        assert_int_equal(r->type, types[t]);
                        cog_labelgrid_free(r);
                    }
                    remove(path);
                    cases++;
                }
            }
        }
        cog_labelgrid_free(g);
    }
    assert_int_equal(cases, 6 * 4 * 3 * 2);
}

static void test_tiff_spacing(void **state)
{
    (void)state;
    char path[4096];
    cog_labelgrid *g = make_grid("sphere", 24, 20, 12, COG_SAMPLE_U8, 1);
    g->spacing[0] = 0.3;
    g->spacing[1] = 0.45;
    g->spacing[2] = 2.5;
    snprintf(g->unit, sizeof g->unit, "micron");
    /* ImageJ description: x/y from the resolution, z from spacing=, the unit. */
    cog_tiff_write_options o;
    cog_tiff_write_options_init(&o);
    test_scratch_path("imagej.tif", path, sizeof path);
    assert_int_equal(cog_write_tiff_stack(NULL, path, g, &o), COG_OK);
    cog_labelgrid *r = read_ok(path, NULL);
    assert_float_equal(r->spacing[0], 0.3, 0.3 * 1e-6);
    assert_float_equal(r->spacing[1], 0.45, 0.45 * 1e-6);
    assert_float_equal(r->spacing[2], 2.5, 1e-12);
    assert_string_equal(r->unit, "micron");
    cog_labelgrid_free(r);
    /* Resolution tags in pixels per centimetre: spacing in mm. */
    snprintf(g->unit, sizeof g->unit, "mm");
    o.imagej = 0;
    o.resolution = 1;
    test_scratch_path("res.tif", path, sizeof path);
    assert_int_equal(cog_write_tiff_stack(NULL, path, g, &o), COG_OK);
    r = read_ok(path, NULL);
    assert_float_equal(r->spacing[0], 0.3, 0.3 * 1e-6);
    assert_float_equal(r->spacing[1], 0.45, 0.45 * 1e-6);
    assert_float_equal(r->spacing[2], 1.0, 0);
    assert_string_equal(r->unit, "mm");
    cog_labelgrid_free(r);
    /* The command line overrides the file. */
    cog_read_options ro;
    cog_read_options_init(&ro);
    ro.have_spacing = 1;
    ro.spacing[0] = ro.spacing[1] = 1.5;
    ro.spacing[2] = 4;
    ro.have_origin = 1;
    ro.origin[0] = -3;
    r = read_ok(path, &ro);
    assert_float_equal(r->spacing[0], 1.5, 0);
    assert_float_equal(r->spacing[2], 4, 0);
    assert_float_equal(r->origin[0], -3, 0);
    cog_labelgrid_free(r);
    cog_labelgrid_free(g);
}

/* 1-bit (bilevel) stacks, as scanners and ImageJ's binary masks write
 * them: rows padded to whole bytes, most significant bit first, in strips
 * of two rows and in 16 x 16 tiles; widths that are not multiples of 8. */
static void test_tiff_one_bit(void **state)
{
    (void)state;
    char path[4096];
    for (int tiled = 0; tiled < 2; tiled++) {
        for (uint32_t w = 5; w <= 21; w += 8) {
            const uint32_t h = 7, pages = 3;
            test_scratch_path(tiled ? "bits_tiled.tif" : "bits.tif", path, sizeof path);
            TIFF *t = TIFFOpen(path, "w");
            assert_non_null(t);
            for (uint32_t p = 0; p < pages; p++) {
                TIFFSetField(t, TIFFTAG_IMAGEWIDTH, w);
                TIFFSetField(t, TIFFTAG_IMAGELENGTH, h);
                TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, 1);
                TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
                TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
                TIFFSetField(t, TIFFTAG_COMPRESSION, p == 1 ? COMPRESSION_PACKBITS : COMPRESSION_NONE);
                uint8_t buf[16 * 16 / 8];
                if (tiled) {
                    TIFFSetField(t, TIFFTAG_TILEWIDTH, 16);
                    TIFFSetField(t, TIFFTAG_TILELENGTH, 16);
                    for (uint32_t x0 = 0; x0 < w; x0 += 16) {
                        memset(buf, 0, sizeof buf);
                        for (uint32_t y = 0; y < h; y++)
                            for (uint32_t x = x0; x < w && x < x0 + 16; x++)
                                if ((x * 3 + y * 5 + p) % 7 < 3)
                                    buf[y * 2 + (x - x0) / 8] |= (uint8_t)(0x80 >> ((x - x0) % 8));
                        assert_true(TIFFWriteTile(t, buf, x0, 0, 0, 0) > 0);
                    }
                } else {
                    TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 2);
                    for (uint32_t y = 0; y < h; y++) {
                        memset(buf, 0, sizeof buf);
                        for (uint32_t x = 0; x < w; x++)
                            if ((x * 3 + y * 5 + p) % 7 < 3)
                                buf[x / 8] |= (uint8_t)(0x80 >> (x % 8));
                        assert_true(TIFFWriteScanline(t, buf, y, 0) >= 0);
                    }
                }
                TIFFWriteDirectory(t);
            }
            TIFFClose(t);
            cog_labelgrid *g = read_ok(path, NULL);
            assert_int_equal(g->nx, w);
            assert_int_equal(g->ny, h);
            assert_int_equal(g->nz, pages);
            assert_int_equal(g->type, COG_SAMPLE_U8);
            for (uint32_t p = 0; p < pages; p++)
                for (uint32_t y = 0; y < h; y++)
                    for (uint32_t x = 0; x < w; x++) {
                        int32_t want = (x * 3 + y * 5 + p) % 7 < 3;
                        int32_t got = cog_labelgrid_get(g, x + w * (y + h * p));
                        if (got != want)
                            fail_msg("%s (%u wide): pixel (%u, %u) of page %u is %d, the file holds %d", path,
                                     (unsigned)w, (unsigned)x, (unsigned)y, (unsigned)p, (int)got, (int)want);
                    }
            assert_int_equal(g->nlabel, 2);
            cog_labelgrid_free(g);
        }
    }
}

static void test_natural_sort(void **state)
{
    (void)state;
    assert_true(cog_natural_compare("slice_2.png", "slice_10.png") < 0);
    assert_true(cog_natural_compare("slice_10.png", "slice_2.png") > 0);
    assert_true(cog_natural_compare("a9b", "a10a") < 0);
    assert_true(cog_natural_compare("img007", "img7") != 0);
    assert_true(cog_natural_compare("img007", "img8") < 0);
    assert_true(cog_natural_compare("x1y2", "x1y10") < 0);
    assert_int_equal(cog_natural_compare("same", "same"), 0);
    assert_true(cog_natural_compare("ab", "abc") < 0);
}

static void test_slices(void **state)
{
    (void)state;
    static const struct {
        const char *ext;
        cog_sample_type type;
        int pad;
    } cases[] = {{"png", COG_SAMPLE_U8, 0}, {"png", COG_SAMPLE_U16, 1}, {"tif", COG_SAMPLE_U16, 0},
                 {"tif", COG_SAMPLE_U8, 1}, {"bmp", COG_SAMPLE_U8, 0}};
    for (size_t c = 0; c < sizeof cases / sizeof cases[0]; c++) {
        /* 13 slices: unpadded names only come out right in natural order. */
        cog_labelgrid *g = make_grid("torus", 26, 22, 13, cases[c].type, cases[c].type == COG_SAMPLE_U16 ? 1000 : 1);
        char dir[4096], pattern[4200];
        snprintf(dir, sizeof dir, "%s/slices_%zu", test_scratch_dir(), c);
        cog_context ctx;
        cog_context_init(&ctx);
        if (cog_write_slice_folder(&ctx, dir, cases[c].ext, g, cases[c].type, cases[c].pad) != COG_OK)
            fail_msg("writing %s: %s", dir, ctx.message);
        cog_labelgrid *r = read_ok(dir, NULL);
        assert_same_labels(g, r);
        cog_labelgrid_free(r);
        snprintf(pattern, sizeof pattern, "%s/slice_*.%s", dir, cases[c].ext);
        r = read_ok(pattern, NULL);
        assert_same_labels(g, r);
        cog_labelgrid_free(r);
        cog_labelgrid_free(g);
    }
}

static void test_raw(void **state)
{
    (void)state;
    static const cog_sample_type types[] = {COG_SAMPLE_U8, COG_SAMPLE_I16, COG_SAMPLE_U16, COG_SAMPLE_I32};
    static const int scales[] = {1, -300, 3000, -100000};
    char path[4096];
    for (int t = 0; t < 4; t++) {
        for (int be = 0; be < 2; be++) {
            cog_labelgrid *g = make_grid("shells", 19, 17, 11, types[t], scales[t]);
            test_scratch_path("v.raw", path, sizeof path);
            assert_int_equal(cog_write_raw(NULL, path, g, types[t], be), COG_OK);
            cog_read_options o;
            cog_read_options_init(&o);
            o.raw_dims[0] = 19;
            o.raw_dims[1] = 17;
            o.raw_dims[2] = 11;
            o.raw_type = types[t];
            o.raw_big_endian = be;
            cog_labelgrid *r = read_ok(path, &o);
            assert_same_labels(g, r);
            assert_int_equal(r->type, types[t]);
            cog_labelgrid_free(r);
            cog_labelgrid_free(g);
        }
    }
}

static void test_images_2d(void **state)
{
    (void)state;
    char path[4096], pal[4200];
    /* Grey PNG, 8 and 16 bit. */
    cog_labelgrid *g = make_grid("shells", 40, 31, 1, COG_SAMPLE_U16, 700);
    test_scratch_path("grey16.png", path, sizeof path);
    assert_int_equal(cog_write_image_gray(NULL, path, g, COG_SAMPLE_U16), COG_OK);
    cog_labelgrid *r = read_ok(path, NULL);
    assert_same_labels(g, r);
    assert_int_equal(r->nz, 1);
    cog_labelgrid_free(r);
    cog_labelgrid_free(g);

    /* The colour profile with its palette: labels exactly as generated. */
    cog_synth_params p;
    cog_synth_params_init(&p);
    snprintf(p.shape, sizeof p.shape, "profile");
    p.n[0] = 120;
    p.n[1] = 50;
    p.n[2] = 1;
    cog_synth_truth truth;
    assert_int_equal(cog_synth_generate(NULL, &p, &g, &truth), COG_OK);
    cog_synth_write_options wo;
    cog_synth_write_options_init(&wo);
    test_scratch_path("profile.png", path, sizeof path);
    assert_int_equal(cog_synth_write(NULL, path, &p, g, &truth, &wo), COG_OK);
    snprintf(pal, sizeof pal, "%s.palette", path);
    cog_read_options o;
    cog_read_options_init(&o);
    o.palette_path = pal;
    r = read_ok(path, &o);
    assert_same_labels(g, r);
    cog_labelgrid_free(r);

    /* Without a palette: colours enumerated, one label per layer, and the
     * map from generated to enumerated labels is one to one. */
    r = read_ok(path, NULL);
    assert_int_equal(r->nlabel, g->nlabel);
    int32_t map[COG_SYNTH_MAX_LABEL + 1];
    for (int i = 0; i <= COG_SYNTH_MAX_LABEL; i++)
        map[i] = -1;
    for (size_t i = 0; i < cog_labelgrid_voxels(g); i++) {
        int32_t a = cog_labelgrid_get(g, i);
        assert_true(a >= 0 && a <= COG_SYNTH_MAX_LABEL);
        if (map[a] < 0)
            map[a] = cog_labelgrid_get(r, i);
        assert_int_equal(map[a], cog_labelgrid_get(r, i));
    }
    cog_labelgrid_free(r);

    /* JPEG noise: nearest palette colour restores every layer. */
    cog_image_info info;
    assert_int_equal(cog_oiio_info(NULL, path, &info), COG_OK);
    size_t n = cog_labelgrid_voxels(g);
    uint8_t *rgb = malloc(3 * n);
    assert_non_null(rgb);
    assert_int_equal(cog_oiio_read_rgb(NULL, path, &info, rgb), COG_OK);
    char jpg[4096];
    test_scratch_path("profile.jpg", jpg, sizeof jpg);
    assert_int_equal(cog_write_image_rgb(NULL, jpg, g->nx, g->ny, 3, rgb), COG_OK);
    free(rgb);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *bad = NULL;
    assert_int_equal(cog_read_labels(&ctx, jpg, &o, &bad), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "--palette-nearest"));
    o.palette_nearest = 1;
    r = read_ok(jpg, &o);
    size_t same = 0;
    for (size_t i = 0; i < n; i++)
        same += cog_labelgrid_get(r, i) == cog_labelgrid_get(g, i);
    /* Only pixels next to a layer boundary may flip. */
    assert_true((double)same >= 0.95 * (double)n);
    assert_int_equal(r->nlabel, g->nlabel);
    cog_labelgrid_free(r);
    cog_labelgrid_free(g);
}

/* ---- bad input -------------------------------------------------------- */

static void expect_fail_naming(const char *path, const char *names, const cog_read_options *o, cog_status want,
                               const char *fragment);

/* The message must name the input itself. */
static void expect_fail(const char *path, const cog_read_options *o, cog_status want, const char *fragment)
{
    expect_fail_naming(path, path, o, want, fragment);
}

/* The message must name `names`: the input, or the file at fault beside it
 * (a palette, a slice of a folder). */
static void expect_fail_naming(const char *path, const char *names, const cog_read_options *o, cog_status want,
                               const char *fragment)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = (cog_labelgrid *)&ctx;
    cog_status st = cog_read_labels(&ctx, path, o, &g);
    if (st != want)
        fail_msg("%s: status %s, expected %s (%s)", path, cog_status_string(st), cog_status_string(want),
                 ctx.message);
    assert_null(g);
    /* One sentence: names the file, says what was expected, one line. */
    if (!strstr(ctx.message, names))
        fail_msg("message \"%s\" does not name %s", ctx.message, names);
    if (!strstr(ctx.message, fragment))
        fail_msg("message \"%s\" lacks \"%s\"", ctx.message, fragment);
    assert_null(strchr(ctx.message, '\n'));
}

/* A TIFF written directly with libtiff, for layouts our writer refuses. */
static void write_odd_tiff(const char *path, int pages, int odd_page, uint16_t bps, uint16_t fmt, double fill)
{
    TIFF *t = TIFFOpen(path, "w");
    assert_non_null(t);
    for (int p = 0; p < pages; p++) {
        uint32_t w = p == odd_page ? 9 : 8, h = 6;
        TIFFSetField(t, TIFFTAG_IMAGEWIDTH, w);
        TIFFSetField(t, TIFFTAG_IMAGELENGTH, h);
        TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, bps);
        TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
        TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, fmt);
        TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
        TIFFSetField(t, TIFFTAG_PLANARCONFIG, PLANARCONFIG_CONTIG);
        TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, h);
        uint8_t row[9 * 8];
        for (uint32_t y = 0; y < h; y++) {
            for (uint32_t x = 0; x < w; x++) {
                double v = (x + y) % 3 == 0 ? fill : 1.0;
                if (fmt == SAMPLEFORMAT_IEEEFP) {
                    float f = (float)v;
                    memcpy(row + 4 * x, &f, 4);
                } else {
                    memset(row + x * (bps / 8 ? bps / 8 : 1), (int)v, bps / 8 ? bps / 8 : 1);
                }
            }
            assert_true(TIFFWriteScanline(t, row, y, 0) >= 0);
        }
        TIFFWriteDirectory(t);
    }
    TIFFClose(t);
}

static void test_bad_inputs(void **state)
{
    (void)state;
    char path[4096], dir[4096];
    cog_read_options o;
    cog_read_options_init(&o);

    expect_fail("/nonexistent/volume.tif", NULL, COG_ERR_IO, "cannot open the file");
    test_scratch_path("empty.tif", path, sizeof path);
    test_write_text(path, "");
    expect_fail(path, NULL, COG_ERR_FORMAT, "found an empty file");
    test_scratch_path("notatiff.tif", path, sizeof path);
    test_write_text(path, "this is a text file, not an image\n");
    expect_fail(path, NULL, COG_ERR_FORMAT, "expected a TIFF file");
    test_scratch_path("empty.png", path, sizeof path);
    test_write_text(path, "");
    expect_fail(path, NULL, COG_ERR_FORMAT, "found an empty file");
    test_scratch_path("garbage.png", path, sizeof path);
    test_write_text(path, "\x89PNG garbage");
    expect_fail(path, NULL, COG_ERR_FORMAT, "expected an image file");

    /* -2147483648 marks the domain boundary beyond a mesh facet
     * (label_beyond): as a label it is refused, naming the file and the
     * voxel, in a raw int32 volume, an int32 TIFF stack and a palette. */
    {
        int32_t v[2 * 3 * 2] = {0};
        v[1 + 2 * (2 + 3 * 1)] = INT32_MIN;
        test_scratch_path("min.raw", path, sizeof path);
        FILE *f = fopen(path, "wb");
        assert_non_null(f);
        assert_int_equal(fwrite(v, sizeof v, 1, f), 1);
        fclose(f);
        cog_read_options ro;
        cog_read_options_init(&ro);
        ro.raw_dims[0] = 2;
        ro.raw_dims[1] = 3;
        ro.raw_dims[2] = 2;
        ro.raw_type = COG_SAMPLE_I32;
        expect_fail(path, &ro, COG_ERR_FORMAT, "expected labels above -2147483648 (that value marks the domain "
                                               "boundary beyond a mesh facet), found it at voxel (1, 2, 1)");
        v[1 + 2 * (2 + 3 * 1)] = INT32_MIN + 1;
        f = fopen(path, "wb");
        assert_int_equal(fwrite(v, sizeof v, 1, f), 1);
        fclose(f);
        cog_labelgrid *lo = read_ok(path, &ro);
        assert_int_equal(lo->label_value[0], INT32_MIN + 1);
        cog_labelgrid_set(NULL, lo, 4, INT32_MIN);
        test_scratch_path("min.tif", path, sizeof path);
        cog_tiff_write_options to;
        cog_tiff_write_options_init(&to);
        to.type = COG_SAMPLE_I32;
        assert_int_equal(cog_write_tiff_stack(NULL, path, lo, &to), COG_OK);
        expect_fail(path, NULL, COG_ERR_FORMAT, "found it at voxel (0, 2, 0)");
        cog_labelgrid_free(lo);
        char pal[4096];
        test_scratch_path("min.palette", pal, sizeof pal);
        test_write_text(pal, "#000000 0\n#ff0000 -2147483648 boundary\n");
        cog_context pc;
        cog_context_init(&pc);
        cog_palette p = {0};
        assert_int_equal(cog_palette_read(&pc, pal, &p), COG_ERR_FORMAT);
        assert_int_equal(p.n, 0);
        assert_non_null(strstr(pc.message, pal));
        assert_non_null(strstr(pc.message, ":2: expected a label above -2147483648"));
    }

    /* A truncated deflate stack: the header is fine, the pixels are not. */
    cog_labelgrid *g = make_grid("sphere", 40, 40, 20, COG_SAMPLE_U8, 1);
    test_scratch_path("whole.tif", path, sizeof path);
    cog_tiff_write_options wo;
    cog_tiff_write_options_init(&wo);
    wo.compression = COG_TIFF_NONE;
    assert_int_equal(cog_write_tiff_stack(NULL, path, g, &wo), COG_OK);
    long long size = test_file_size(path);
    assert_true(size > 1000);
    char cut[4096];
    test_scratch_path("truncated.tif", cut, sizeof cut);
    {
        FILE *in = fopen(path, "rb"), *out = fopen(cut, "wb");
        assert_non_null(in);
        assert_non_null(out);
        /* Keep the first IFD (libtiff writes it after page 0's pixels). */
        char *buf = malloc((size_t)size);
        assert_int_equal(fread(buf, 1, (size_t)size, in), (size_t)size);
        fwrite(buf, 1, (size_t)(size / 2), out);
        free(buf);
        fclose(in);
        fclose(out);
    }
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *r = NULL;
    assert_int_not_equal(cog_read_labels(&ctx, cut, NULL, &r), COG_OK);
    assert_null(r);
    assert_non_null(strstr(ctx.message, cut));
    assert_non_null(strstr(ctx.message, "expected"));
    cog_labelgrid_free(g);

    /* A stack page of another size, found before any pixel is read. */
    test_scratch_path("oddpage.tif", path, sizeof path);
    write_odd_tiff(path, 4, 2, 8, SAMPLEFORMAT_UINT, 0);
    expect_fail(path, NULL, COG_ERR_FORMAT, "page 3 is 9 x 6, expected 8 x 6 like page 1");
    /* Unsupported sample types. */
    test_scratch_path("fourbit.tif", path, sizeof path);
    write_odd_tiff(path, 1, -1, 4, SAMPLEFORMAT_UINT, 0);
    expect_fail(path, NULL, COG_ERR_FORMAT, "found 4-bit unsigned integer");
    test_scratch_path("cplx.tif", path, sizeof path);
    write_odd_tiff(path, 1, -1, 32, SAMPLEFORMAT_COMPLEXINT, 0);
    expect_fail(path, NULL, COG_ERR_FORMAT, "complex integer");
    /* Floats: integral values are labels, others name --threshold. */
    test_scratch_path("float_int.tif", path, sizeof path);
    write_odd_tiff(path, 3, -1, 32, SAMPLEFORMAT_IEEEFP, 7.0);
    r = read_ok(path, NULL);
    assert_int_equal(r->nlabel, 2);
    assert_int_equal(r->label_value[1], 7);
    cog_labelgrid_free(r);
    test_scratch_path("float_ct.tif", path, sizeof path);
    write_odd_tiff(path, 3, -1, 32, SAMPLEFORMAT_IEEEFP, 0.25);
    expect_fail(path, NULL, COG_ERR_FORMAT, "--threshold");

    /* Raw: zero dimension, overflowing dimensions, wrong file size. */
    g = make_grid("sphere", 10, 10, 10, COG_SAMPLE_U8, 1);
    test_scratch_path("v.raw", path, sizeof path);
    assert_int_equal(cog_write_raw(NULL, path, g, COG_SAMPLE_U8, 0), COG_OK);
    cog_labelgrid_free(g);
    o.raw_dims[0] = 10;
    o.raw_dims[1] = 0;
    o.raw_dims[2] = 10;
    expect_fail(path, &o, COG_ERR_ARG, "expected positive raw dimensions");
    o.raw_dims[0] = o.raw_dims[1] = o.raw_dims[2] = 2000000000;
    o.raw_type = COG_SAMPLE_U32;
    expect_fail(path, &o, COG_ERR_LIMIT, "overflow");
    o.raw_dims[0] = o.raw_dims[1] = o.raw_dims[2] = 10;
    o.raw_type = COG_SAMPLE_U16;
    expect_fail(path, &o, COG_ERR_FORMAT, "expected 2000 bytes");
    cog_read_options_init(&o);
    expect_fail(path, &o, COG_ERR_ARG, "--dims");

    /* Slices of different sizes; a folder without images. */
    test_scratch_path("mixed", dir, sizeof dir);
    g = make_grid("sphere", 12, 12, 8, COG_SAMPLE_U8, 1);
    assert_int_equal(cog_write_slice_folder(NULL, dir, "png", g, COG_SAMPLE_U8, 1), COG_OK);
    cog_labelgrid_free(g);
    g = make_grid("sphere", 13, 12, 1, COG_SAMPLE_U8, 1);
    test_scratch_path("mixed/slice_0009.png", path, sizeof path);
    assert_int_equal(cog_write_image_gray(NULL, path, g, COG_SAMPLE_U8), COG_OK);
    cog_labelgrid_free(g);
    expect_fail(dir, NULL, COG_ERR_FORMAT, "slice is 13 x 12, expected 12 x 12");
    test_scratch_path("noimages", dir, sizeof dir);
    mkdir(dir, 0777);
    expect_fail(dir, NULL, COG_ERR_FORMAT, "found none");

    /* Palette with a bad line; colour missing from the palette. */
    g = make_grid("shells", 30, 30, 1, COG_SAMPLE_U8, 1);
    uint8_t *rgb = malloc(3 * 900);
    for (int i = 0; i < 900; i++) {
        rgb[3 * i] = (uint8_t)(60 * cog_labelgrid_get(g, i));
        rgb[3 * i + 1] = 10;
        rgb[3 * i + 2] = (uint8_t)(200 - 50 * cog_labelgrid_get(g, i));
    }
    test_scratch_path("colour.png", path, sizeof path);
    assert_int_equal(cog_write_image_rgb(NULL, path, 30, 30, 3, rgb), COG_OK);
    free(rgb);
    cog_labelgrid_free(g);
    char pal[4096];
    test_scratch_path("bad.palette", pal, sizeof pal);
    test_write_text(pal, "#000ac8 0 background\n#3c0a96 1\n#780a64 two\n");
    o.palette_path = pal;
    /* The palette is the file at fault: its line is named (the command
     * line adds the input). */
    expect_fail_naming(path, pal, &o, COG_ERR_FORMAT, ":3: expected an integer label");
    test_write_text(pal, "#000ac8 0 background\n#3c0a96 1\n#780a64 2\n");
    expect_fail(path, &o, COG_ERR_FORMAT, "#b40a32");
    test_write_text(pal, "#000ac8 0\n#3c0a96 1\n#780a64 2\n#b40a32 3\n");
    r = read_ok(path, &o);
    assert_int_equal(r->nlabel, 4);
    cog_labelgrid_free(r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_tiff_matrix),
        cmocka_unit_test(test_tiff_spacing),
        cmocka_unit_test(test_tiff_one_bit),
        cmocka_unit_test(test_natural_sort),
        cmocka_unit_test(test_slices),
        cmocka_unit_test(test_raw),
        cmocka_unit_test(test_images_2d),
        cmocka_unit_test(test_bad_inputs),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
