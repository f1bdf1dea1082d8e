/*
 * make_seeds.c: writes the seed corpus of the fuzz targets (tests/fuzz/
 * corpus/TARGET/) with the project's own writers: tiny label images in
 * each format and layout the readers know (a few voxels each, so that
 * libFuzzer mutates headers more than pixels), palettes, and byte strings
 * for the grid-decoding targets. The committed corpus is its output:
 *     build/fuzz/fuzz_make_seeds tests/fuzz/corpus
 */
#include "cogmesh.h"
#include "cogmesh_io.h"
#include "image_write.h"
#include "medical_write.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <tiffio.h>
#include <unistd.h>

static const char *root;

static void die(const char *what, const cog_context *ctx)
{
    fprintf(stderr, "make_seeds: %s: %s\n", what, ctx ? ctx->message : strerror(errno));
    exit(1);
}

static const char *seed_path(const char *target, const char *name)
{
    static char p[4096];
    snprintf(p, sizeof p, "%s/%s", root, target);
    mkdir(p, 0777);
    snprintf(p, sizeof p, "%s/%s/%s", root, target, name);
    return p;
}

/* Moves a file written under a real extension (which the writers need) to
 * its seed name. */
static void keep_as(const char *tmp, const char *target, const char *name)
{
    if (rename(tmp, seed_path(target, name)) != 0)
        die(tmp, NULL);
}

static void write_bytes(const char *target, const char *name, const void *data, size_t n)
{
    FILE *f = fopen(seed_path(target, name), "wb");
    if (!f || fwrite(data, 1, n, f) != n || fclose(f) != 0)
        die(name, NULL);
}

static void append_file(FILE *out, const char *path)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        die(path, NULL);
    char buf[4096];
    size_t r;
    while ((r = fread(buf, 1, sizeof buf, f)) > 0)
        fwrite(buf, 1, r, out);
    fclose(f);
}

/* A small grid: two labels and a third in one corner, type t. */
static cog_labelgrid *grid(int nx, int ny, int nz, cog_sample_type t, int32_t base)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = NULL;
    if (cog_labelgrid_create(&ctx, nx, ny, nz, &g) != COG_OK)
        die("grid", &ctx);
    for (int k = 0; k < nz; k++)
        for (int j = 0; j < ny; j++)
            for (int i = 0; i < nx; i++)
                cog_labelgrid_set(NULL, g, i + nx * (j + ny * k), i + j > nx / 2 ? base + 1 : i == 0 && j == 0 ? base + 2 : base);
    g->type = t;
    g->spacing[0] = 0.5;
    g->spacing[1] = 0.5;
    g->spacing[2] = nz > 1 ? 1.5 : 1.0;
    snprintf(g->unit, sizeof g->unit, "mm");
    if (cog_labelgrid_analyze(&ctx, g) != COG_OK)
        die("analyze", &ctx);
    return g;
}

static void tiff_seeds(const char *tmpdir)
{
    char tmp[4096];
    snprintf(tmp, sizeof tmp, "%s/seed.tif", tmpdir);
    cog_context ctx;
    cog_context_init(&ctx);
    struct {
        const char *name;
        cog_sample_type t;
        cog_tiff_compression c;
        int tile, bigtiff, imagej, big_endian, predictor;
    } cases[] = {
        {"u8_imagej_deflate.tif", COG_SAMPLE_U8, COG_TIFF_DEFLATE, 0, 0, 1, 0, 0},
        {"u16_resolution_lzw_pred.tif", COG_SAMPLE_U16, COG_TIFF_LZW, 0, 0, 0, 0, 1},
        {"i16_tiled_packbits.tif", COG_SAMPLE_I16, COG_TIFF_PACKBITS, 16, 0, 1, 0, 0},
        {"i32_bigtiff_be.tif", COG_SAMPLE_I32, COG_TIFF_NONE, 0, 1, 1, 1, 0},
        {"u32_strips_none.tif", COG_SAMPLE_U32, COG_TIFF_NONE, 0, 0, 0, 0, 0},
        {"i8_imagej.tif", COG_SAMPLE_I8, COG_TIFF_NONE, 0, 0, 1, 0, 0},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        cog_labelgrid *g = grid(cases[i].tile ? 17 : 4, 3, 2, cases[i].t, cases[i].t == COG_SAMPLE_I8 ? -3 : 1);
        cog_tiff_write_options o;
        cog_tiff_write_options_init(&o);
        o.type_from_grid = 1;
        o.compression = cases[i].c;
        o.tile = cases[i].tile;
        o.bigtiff = cases[i].bigtiff;
        o.imagej = cases[i].imagej;
        o.resolution = !cases[i].imagej;
        o.big_endian = cases[i].big_endian;
        o.predictor = cases[i].predictor;
        if (cog_write_tiff_stack(&ctx, tmp, g, &o) != COG_OK)
            die(cases[i].name, &ctx);
        keep_as(tmp, "read_tiff", cases[i].name);
        cog_labelgrid_free(g);
    }
    /* 1-bit and float pages, written with libtiff directly. */
    for (int kind = 0; kind < 2; kind++) {
        TIFF *t = TIFFOpen(tmp, "w");
        if (!t)
            die("libtiff", NULL);
        uint16_t bps = kind == 0 ? 1 : 32;
        for (int page = 0; page < 2; page++) {
            TIFFSetField(t, TIFFTAG_IMAGEWIDTH, 10);
            TIFFSetField(t, TIFFTAG_IMAGELENGTH, 3);
            TIFFSetField(t, TIFFTAG_BITSPERSAMPLE, bps);
            TIFFSetField(t, TIFFTAG_SAMPLESPERPIXEL, 1);
            TIFFSetField(t, TIFFTAG_SAMPLEFORMAT, kind == 0 ? SAMPLEFORMAT_UINT : SAMPLEFORMAT_IEEEFP);
            TIFFSetField(t, TIFFTAG_PHOTOMETRIC, PHOTOMETRIC_MINISBLACK);
            TIFFSetField(t, TIFFTAG_ROWSPERSTRIP, 3);
            if (page == 0)
                TIFFSetField(t, TIFFTAG_IMAGEDESCRIPTION, "ImageJ=1.54f\nimages=2\nslices=2\nunit=micron\nspacing=2.5\n");
            uint8_t row[40];
            for (uint32_t y = 0; y < 3; y++) {
                memset(row, 0, sizeof row);
                for (int x = 0; x < 10; x++) {
                    int v = (x + (int)y + page) % 3 == 0;
                    if (kind == 0)
                        row[x >> 3] |= (uint8_t)(v << (7 - (x & 7)));
                    else {
                        float f = (float)(v * 7);
                        memcpy(row + 4 * x, &f, 4);
                    }
                }
                TIFFWriteScanline(t, row, y, 0);
            }
            TIFFWriteDirectory(t);
        }
        TIFFClose(t);
        keep_as(tmp, "read_tiff", kind == 0 ? "bilevel_imagej.tif" : "float32.tif");
    }
}

static void volume_seeds(const char *tmpdir)
{
    cog_context ctx;
    cog_context_init(&ctx);
    struct {
        const char *target, *ext, *name;
        cog_volume_sample t;
        int gzip, big_endian, form;
        double flip;
    } cases[] = {
        {"read_nifti", "nii", "u8_qform_sform.nii", COG_VOLUME_U8, 0, 0, 0, 1},
        {"read_nifti", "nii", "i16_be_sform_flipped.nii", COG_VOLUME_I16, 0, 1, 2, -1},
        {"read_nifti", "nii", "f32_qform.nii", COG_VOLUME_F32, 0, 0, 1, 1},
        {"read_nifti", "nii", "u16_pixdim.nii", COG_VOLUME_U16, 0, 0, 3, 1},
        {"read_meta", "mha", "u8.mha", COG_VOLUME_U8, 0, 0, 0, 1},
        {"read_meta", "mha", "i16_compressed_flipped.mha", COG_VOLUME_I16, 1, 1, 0, -1},
        {"read_meta", "mha", "f64.mha", COG_VOLUME_F64, 0, 0, 0, 1},
        {"read_nrrd", "nrrd", "u8.nrrd", COG_VOLUME_U8, 0, 0, 0, 1},
        {"read_nrrd", "nrrd", "u32_gzip_be.nrrd", COG_VOLUME_U32, 1, 1, 0, 1},
        {"read_nrrd", "nrrd", "i8_flipped.nrrd", COG_VOLUME_I8, 0, 0, 0, -1},
        {"read_inr", "inr", "u8.inr", COG_VOLUME_U8, 0, 0, 0, 1},
        {"read_inr", "inr", "i16_sun.inr", COG_VOLUME_I16, 0, 1, 0, 1},
        {"read_inr", "inr", "f32.inr", COG_VOLUME_F32, 0, 0, 0, 1},
    };
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        char tmp[4096];
        snprintf(tmp, sizeof tmp, "%s/seed.%s", tmpdir, cases[i].ext);
        cog_labelgrid *g = grid(3, 2, 2, COG_SAMPLE_U8, 1);
        cog_volume_write_options o;
        cog_volume_write_options_init(&o);
        o.type = cases[i].t;
        o.gzip = cases[i].gzip;
        o.big_endian = cases[i].big_endian;
        o.nifti_form = cases[i].form;
        if (cases[i].flip < 0) {
            o.axis[0][0] = -1;
            o.axis[1][2] = 1;
            o.axis[2][1] = 1;
        }
        if (cog_write_volume(&ctx, tmp, g, NULL, &o) != COG_OK)
            die(cases[i].name, &ctx);
        keep_as(tmp, cases[i].target, cases[i].name);
        cog_labelgrid_free(g);
    }
    const char *ascii = "NRRD0004\ntype: short\ndimension: 3\nsizes: 3 2 2\nspacings: 0.5 0.5 2\nencoding: ascii\n\n"
                        "0 1 1 2 0 0\n1 1 1 0 0 2\n";
    write_bytes("read_nrrd", "i16_ascii.nrrd", ascii, strlen(ascii));
    const char *meta = "ObjectType = Image\nNDims = 3\nDimSize = 2 2 2\nElementSpacing = 1 1 3\n"
                       "Offset = 5 -2 0\nTransformMatrix = 1 0 0 0 1 0 0 0 1\nElementType = MET_UCHAR\n"
                       "ElementDataFile = LOCAL\n\x01\x02\x01\x00\x00\x00\x02\x01";
    write_bytes("read_meta", "hand.mha", meta, strlen(meta) + 4);
}

static void image_seeds(const char *tmpdir)
{
    cog_context ctx;
    cog_context_init(&ctx);
    char tmp[4096];
    cog_labelgrid *g = grid(5, 4, 1, COG_SAMPLE_U8, 3);
    snprintf(tmp, sizeof tmp, "%s/seed.png", tmpdir);
    if (cog_write_image_gray(&ctx, tmp, g, COG_SAMPLE_U8) != COG_OK)
        die("png", &ctx);
    keep_as(tmp, "read_png", "grey8.png");
    if (cog_write_image_gray(&ctx, tmp, g, COG_SAMPLE_U16) != COG_OK)
        die("png16", &ctx);
    keep_as(tmp, "read_png", "grey16.png");
    uint8_t rgb[5 * 4 * 3];
    for (int i = 0; i < 20; i++) {
        rgb[3 * i] = (uint8_t)(cog_labelgrid_get(g, i) * 60);
        rgb[3 * i + 1] = (uint8_t)(200 - cog_labelgrid_get(g, i) * 40);
        rgb[3 * i + 2] = (uint8_t)(i % 2 * 255);
    }
    if (cog_write_image_rgb(&ctx, tmp, 5, 4, 3, rgb) != COG_OK)
        die("rgb png", &ctx);
    keep_as(tmp, "read_png", "rgb.png");
    snprintf(tmp, sizeof tmp, "%s/seed.jpg", tmpdir);
    if (cog_write_image_rgb(&ctx, tmp, 5, 4, 3, rgb) != COG_OK)
        die("jpg", &ctx);
    keep_as(tmp, "read_jpeg", "rgb.jpg");
    if (cog_write_image_gray(&ctx, tmp, g, COG_SAMPLE_U8) != COG_OK)
        die("grey jpg", &ctx);
    keep_as(tmp, "read_jpeg", "grey.jpg");
    cog_labelgrid_free(g);

    /* Slice stacks: a mode byte, then slices cut at "SLICE--". */
    for (int mode = 0; mode < 4; mode++) {
        const char *ext = mode & 1 ? "png" : "tif";
        char dir[4096], name[64];
        snprintf(dir, sizeof dir, "%s/slices%d", tmpdir, mode);
        cog_labelgrid *s = grid(4, 3, 3, COG_SAMPLE_U8, 1);
        if (cog_write_slice_folder(&ctx, dir, ext, s, COG_SAMPLE_U8, 0) != COG_OK)
            die("slices", &ctx);
        snprintf(name, sizeof name, "%s_%s.seed", mode & 1 ? "png" : "tif", mode & 2 ? "pattern" : "folder");
        FILE *out = fopen(seed_path("read_slices", name), "wb");
        if (!out)
            die(name, NULL);
        fputc(mode, out);
        for (int k = 0; k < 3; k++) {
            char p[4200];
            snprintf(p, sizeof p, "%s/slice_%d.%s", dir, k, ext);
            if (k)
                fputs("SLICE--", out);
            append_file(out, p);
            remove(p);
        }
        fclose(out);
        rmdir(dir);
        cog_labelgrid_free(s);
    }
}

static void byte_seeds(void)
{
    /* Raw: dims 3 x 2 x 2 (bytes 2, 1, 1), type, header byte (low bit: fit the size). */
    uint8_t raw[5 + 8 + 48];
    for (int t = 0; t < 6; t++) {
        memset(raw, 0, sizeof raw);
        raw[0] = 2;
        raw[1] = 1;
        raw[2] = 1;
        raw[3] = (uint8_t)(t | (t % 2) << 3);
        raw[4] = (uint8_t)(t == 2 ? (8 << 1) | 1 : 1);
        for (size_t i = 5; i < sizeof raw; i++)
            raw[i] = (uint8_t)((i * 7) % 3);
        char name[32];
        snprintf(name, sizeof name, "type%d.seed", t);
        write_bytes("read_raw", name, raw, sizeof raw);
    }
    const char *pal[] = {"# layers\n#c8a060 1 sandstone\n#606060 2 shale\n#2040c0 3 limestone\n\x10\x20\x30\xff\x00\x7f",
                         "#000000 0\n#ffffff -7 white\n\n#123456 2147483647\n",
                         "#ABCDEF 12 upper case\r\n#abcdee 13\r\n"};
    for (int i = 0; i < 3; i++) {
        char name[32];
        snprintf(name, sizeof name, "palette%d.txt", i);
        write_bytes("palette", name, pal[i], strlen(pal[i]));
    }
    /* Grids for the mesher and the writers: mode or scale byte, dims,
     * scale, spacings, origin, label count and kinds, voxel runs. */
#define L(v) ((v) * 8 + 4) /* a small label value v */
    static const uint8_t grids[][40] = {
        /* 6^3, spacing 1, labels 0 1 2 */
        {0, 5, 5, 5, 3, 0, 0, 0, 0, 0, 0, 2, L(0), L(1), L(2), 0xe0, 0x61, 0xe0, 0x40, 0x41, 0xe1, 0x20, 0x60},
        /* 4 x 5 image, --delaunay, labels 0 2 5 3 */
        {1, 3, 4, 0, 3, 0, 90, 0, 0, 0, 0, 3, L(0), L(2), L(5), L(3), 0x41, 0x20, 0x62, 0x21, 0x40, 0x61, 0x23},
        /* 8 x 8 x 4, spacings 1000 : 15.8 : 1, --no-optimize, INT32_MAX - 1 and a negative label */
        {2, 7, 7, 3, 3, 255, 0, 128, 0, 0, 0, 3, L(0), 0, 1, 2, 7, L(1), 0x80, 0xc1, 0x22, 0x63, 0xa0, 0x41, 0xe2},
        /* 16^3, keep the background */
        {4, 15, 15, 15, 4, 0, 0, 0, 0, 0, 0, 1, L(0), L(1), 0xe0, 0xe1, 0xe0, 0xe1, 0xe0, 0xe1, 0xe0, 0xe1},
        /* 5 x 4 x 3 isotropic, spacings 0.1 * (5.6, 2.9, 1), 6 labels, one near INT32_MIN */
        {8, 4, 3, 2, 2, 64, 20, 40, 1, 0, 3, 5, L(0), L(1), L(2), 1, 0, L(3), L(4), 0x01, 0x02, 0x03, 0x04, 0x05,
         0x21, 0x43},
    };
#undef L
    for (size_t i = 0; i < sizeof grids / sizeof grids[0]; i++) {
        char name[32];
        snprintf(name, sizeof name, "grid%zu.seed", i);
        write_bytes("mesher", name, grids[i], sizeof grids[i]);
        uint8_t scaled[40];
        memcpy(scaled, grids[i], sizeof scaled);
        scaled[0] = (uint8_t)(60 + 37 * i); /* 1e0, then other powers of ten */
        write_bytes("mesh_io", name, scaled, sizeof scaled);
    }
}

int main(int argc, char **argv)
{
    if (argc != 2) {
        fprintf(stderr, "usage: fuzz_make_seeds CORPUS_DIR\n");
        return 2;
    }
    root = argv[1];
    mkdir(root, 0777);
    char tmpdir[] = "/tmp/cogmesh-seeds-XXXXXX";
    if (!mkdtemp(tmpdir))
        die("mkdtemp", NULL);
    tiff_seeds(tmpdir);
    volume_seeds(tmpdir);
    image_seeds(tmpdir);
    byte_seeds();
    rmdir(tmpdir);
    return 0;
}
