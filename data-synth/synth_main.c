/*
 * synth_main.c: the cogmesh-synth command. Generates one synthetic case
 * (synth.h), or the blurred intensity phantom (synth_intensity.h), and
 * writes it with its JSON ground-truth sidecar. Every argument is checked
 * before anything is generated or written; a bad one is one sentence on
 * stderr and exit status 2 (1 for a failed write).
 */
#include "synth.h"
#include "synth_intensity.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static void usage(FILE *f)
{
    fputs("usage: cogmesh-synth SHAPE -o PATH [--size NX,NY,NZ | --size NX,NY | --size N]\n"
          "         [--spacing SX,SY,SZ | --spacing S] [--origin X,Y,Z] [--unit U]\n"
          "         [--type uint8|int8|uint16|int16|uint32|int32] [--label-scale K] [--layers L]\n"
          "         [--format tiff|slices|png|raw|nifti|mha|nrrd|inr] [--gzip]\n"
          "         [--compression none|deflate|lzw|packbits]\n"
          "         [--tile N] [--rows-per-strip N] [--predictor] [--bigtiff] [--big-endian]\n"
          "         [--no-imagej] [--resolution] [--slice-ext tif|png|bmp] [--no-zero-pad]\n"
          "         [--grey | --colour] [--antialias] [--seed S] [--feature F]\n"
          "       cogmesh-synth --intensity -o PATH [--intensity-offset V] [--type T] [--size ...]\n"
          "         [--spacing ...] [--origin ...] [--format nifti|mha|nrrd|inr] [--gzip]\n"
          "       cogmesh-synth --list\n"
          "Writes PATH and PATH.json (the analytic ground truth). Volumes (.nii, .nii.gz, .mha,\n"
          ".mhd, .nrrd, .nhdr, .inr, .inr.gz) carry spacing and origin in their header.\n"
          "--intensity writes a CT-like float32 phantom instead of labels (integers with --type):\n"
          "two concentric blurred balls at 1000 and 2000 (+ V) whose thresholds at 500 and 1500\n"
          "(+ V) give labels 0, 1, 2 with the analytic volumes of the sidecar.\n"
          "--feature F (abdomen): the length its vessel radii (1 to 4 F), capsule thickness (1.75 F)\n"
          "and gaps (3 F) are measured in; default the larger in-plane spacing.\n"
          "--antialias (colour PNG): each pixel gets the mean colour of 4 x 4 points over it, as a\n"
          "drawing program's anti-aliasing paints boundaries; the sidecar's truth is unchanged.\n",
          f);
}

static int bad(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

static int bad(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("cogmesh-synth: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    return 2;
}

/* Parses 1..max comma-separated numbers; returns how many, 0 on error. */
static int parse_doubles(const char *s, double *v, int max)
{
    int k = 0;
    const char *p = s;
    while (k < max) {
        char *end;
        errno = 0;
        double x = strtod(p, &end);
        if (end == p || errno == ERANGE || !isfinite(x))
            return 0;
        v[k++] = x;
        p = end;
        if (*p == ',') {
            p++;
            continue;
        }
        break;
    }
    return *p == '\0' ? k : 0;
}

static int parse_long(const char *s, long long lo, long long hi, long long *out)
{
    char *end;
    errno = 0;
    long long x = strtoll(s, &end, 10);
    if (end == s || *end || errno || x < lo || x > hi)
        return 0;
    *out = x;
    return 1;
}

/* A volume with a header: the shape's labels, or the intensity phantom. */
static int write_volume(const char *out, cog_synth_params *p, cog_volume_format vformat, int gzip, int big_endian,
                        int intensity, int have_type, double offset)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_synth_shape *s = malloc(sizeof *s);
    if (!s)
        return bad("cannot allocate the shape description");
    cog_status st = cog_synth_shape_init(&ctx, p, s);
    free(s);
    if (st != COG_OK)
        return bad("%s", ctx.message);
    cog_volume_write_options vo;
    cog_volume_write_options_init(&vo);
    vo.format = vformat;
    vo.gzip = gzip;
    vo.big_endian = big_endian;
    /* cog_volume_sample lists the label types in cog_sample_type's order. */
    vo.type = intensity && !have_type ? COG_VOLUME_F32 : (cog_volume_sample)p->type;
    cog_labelgrid *g = NULL;
    cog_synth_truth truth;
    float *values = NULL;
    cog_synth_intensity si;
    st = cog_synth_generate(&ctx, p, &g, &truth);
    if (st == COG_OK && intensity) {
        cog_synth_intensity_init(g, &si);
        si.offset = offset;
        st = cog_synth_intensity_sample(&ctx, g, &si, &values);
        snprintf(p->shape, sizeof p->shape, "intensity");
    }
    if (st == COG_OK)
        st = cog_synth_write_volume(&ctx, out, p, g, &truth, &vo, values, intensity ? &si : NULL);
    free(values);
    cog_labelgrid_free(g);
    if (st != COG_OK) {
        fprintf(stderr, "cogmesh-synth: %s\n", ctx.message);
        return st == COG_ERR_ARG ? 2 : 1;
    }
    printf("%s: %s %d x %d x %d%s\n", out, p->shape, (int)p->n[0], (int)p->n[1], (int)p->n[2],
           intensity ? " (intensity phantom)" : "");
    return 0;
}

int main(int argc, char **argv)
{
    if (argc == 2 && (strcmp(argv[1], "--list") == 0)) {
        for (int i = 0; i < cog_synth_shape_count(); i++)
            printf("%-9s %s\n", cog_synth_shape_name(i), cog_synth_shape_description(i));
        return 0;
    }
    if (argc == 2 && (strcmp(argv[1], "--help") == 0 || strcmp(argv[1], "-h") == 0)) {
        usage(stdout);
        return 0;
    }
    cog_synth_params p;
    cog_synth_params_init(&p);
    cog_synth_write_options wo;
    cog_synth_write_options_init(&wo);
    const char *shape = NULL, *out = NULL;
    int have_size = 0, have_type = 0, intensity = 0, gzip = -1;
    double intensity_offset = 0;
    cog_volume_format vformat = COG_VOLUME_NONE;

    for (int i = 1; i < argc; i++) {
        const char *a = argv[i];
        int has_value = i + 1 < argc;
        const char *v = has_value ? argv[i + 1] : NULL;
#define NEED_VALUE()                                                                                  \
    do {                                                                                              \
        if (!has_value)                                                                               \
            return bad("%s: expected a value after it", a);                                           \
        i++;                                                                                          \
    } while (0)
        if (strcmp(a, "-o") == 0 || strcmp(a, "--output") == 0) {
            NEED_VALUE();
            out = v;
        } else if (strcmp(a, "--size") == 0) {
            NEED_VALUE();
            double d[3];
            int k = parse_doubles(v, d, 3);
            if (k == 0)
                return bad("--size: expected N, NX,NY or NX,NY,NZ (positive integers), found \"%s\"", v);
            for (int j = 0; j < k; j++)
                if (!(d[j] >= 1 && d[j] <= 1 << 20 && d[j] == floor(d[j])))
                    return bad("--size: expected positive integers up to 1048576, found \"%s\"", v);
            for (int j = 0; j < 3; j++)
                p.n[j] = (int32_t)(k == 1 ? d[0] : j < k ? d[j] : 1);
            have_size = k;
        } else if (strcmp(a, "--spacing") == 0) {
            NEED_VALUE();
            double d[3];
            int k = parse_doubles(v, d, 3);
            if (k != 1 && k != 3)
                return bad("--spacing: expected S or SX,SY,SZ, found \"%s\"", v);
            for (int j = 0; j < 3; j++) {
                p.spacing[j] = k == 1 ? d[0] : d[j];
                if (!(p.spacing[j] > 0))
                    return bad("--spacing: expected positive values, found \"%s\"", v);
            }
        } else if (strcmp(a, "--origin") == 0) {
            NEED_VALUE();
            double d[3];
            if (parse_doubles(v, d, 3) != 3)
                return bad("--origin: expected X,Y,Z, found \"%s\"", v);
            memcpy(p.origin, d, sizeof d);
        } else if (strcmp(a, "--unit") == 0) {
            NEED_VALUE();
            if (strlen(v) >= sizeof p.unit)
                return bad("--unit: expected at most %d characters, found \"%s\"", (int)sizeof p.unit - 1, v);
            strcpy(p.unit, v);
        } else if (strcmp(a, "--type") == 0) {
            NEED_VALUE();
            if (cog_sample_type_parse(v, &p.type) != 0)
                return bad("--type: expected uint8, int8, uint16, int16, uint32 or int32, found \"%s\"", v);
            have_type = 1;
        } else if (strcmp(a, "--label-scale") == 0) {
            NEED_VALUE();
            long long x;
            if (!parse_long(v, INT32_MIN, INT32_MAX, &x) || x == 0)
                return bad("--label-scale: expected a non-zero integer, found \"%s\"", v);
            p.label_scale = (int32_t)x;
        } else if (strcmp(a, "--layers") == 0) {
            NEED_VALUE();
            long long x;
            if (!parse_long(v, 4, 12, &x))
                return bad("--layers: expected an integer from 4 to 12, found \"%s\"", v);
            p.layers = (int32_t)x;
        } else if (strcmp(a, "--feature") == 0) {
            NEED_VALUE();
            double d[1];
            if (parse_doubles(v, d, 1) != 1 || !(d[0] > 0))
                return bad("--feature: expected a positive length, found \"%s\"", v);
            p.feature = d[0];
        } else if (strcmp(a, "--seed") == 0) {
            NEED_VALUE();
            char *end;
            errno = 0;
            unsigned long long x = strtoull(v, &end, 10);
            if (end == v || *end || errno || v[0] == '-')
                return bad("--seed: expected a non-negative integer, found \"%s\"", v);
            p.seed = x;
        } else if (strcmp(a, "--format") == 0) {
            NEED_VALUE();
            if (strcmp(v, "tiff") == 0 || strcmp(v, "tif") == 0)
                wo.format = COG_SYNTH_FORMAT_TIFF;
            else if (strcmp(v, "slices") == 0)
                wo.format = COG_SYNTH_FORMAT_SLICES;
            else if (strcmp(v, "png") == 0)
                wo.format = COG_SYNTH_FORMAT_PNG;
            else if (strcmp(v, "raw") == 0)
                wo.format = COG_SYNTH_FORMAT_RAW;
            else if (strcmp(v, "nifti") == 0 || strcmp(v, "nii") == 0)
                vformat = COG_VOLUME_NIFTI;
            else if (strcmp(v, "mha") == 0 || strcmp(v, "metaimage") == 0)
                vformat = COG_VOLUME_META;
            else if (strcmp(v, "nrrd") == 0)
                vformat = COG_VOLUME_NRRD;
            else if (strcmp(v, "inr") == 0)
                vformat = COG_VOLUME_INR;
            else
                return bad("--format: expected tiff, slices, png, raw, nifti, mha, nrrd or inr, found \"%s\"", v);
        } else if (strcmp(a, "--gzip") == 0) {
            gzip = 1;
        } else if (strcmp(a, "--intensity") == 0) {
            intensity = 1;
        } else if (strcmp(a, "--intensity-offset") == 0) {
            NEED_VALUE();
            double d[1];
            if (parse_doubles(v, d, 1) != 1)
                return bad("--intensity-offset: expected a finite number, found \"%s\"", v);
            intensity_offset = d[0];
        } else if (strcmp(a, "--compression") == 0) {
            NEED_VALUE();
            static const char *const names[] = {"none", "deflate", "lzw", "packbits"};
            int found = -1;
            for (int j = 0; j < 4; j++)
                if (strcmp(v, names[j]) == 0)
                    found = j;
            if (found < 0)
                return bad("--compression: expected none, deflate, lzw or packbits, found \"%s\"", v);
            wo.tiff.compression = (cog_tiff_compression)found;
        } else if (strcmp(a, "--tile") == 0) {
            NEED_VALUE();
            long long x;
            if (!parse_long(v, 16, 1 << 16, &x) || x % 16 != 0)
                return bad("--tile: expected a positive multiple of 16, found \"%s\"", v);
            wo.tiff.tile = (int32_t)x;
        } else if (strcmp(a, "--rows-per-strip") == 0) {
            NEED_VALUE();
            long long x;
            if (!parse_long(v, 1, INT32_MAX, &x))
                return bad("--rows-per-strip: expected a positive integer, found \"%s\"", v);
            wo.tiff.rows_per_strip = (int32_t)x;
        } else if (strcmp(a, "--slice-ext") == 0) {
            NEED_VALUE();
            if (strcmp(v, "tif") != 0 && strcmp(v, "tiff") != 0 && strcmp(v, "png") != 0 && strcmp(v, "bmp") != 0)
                return bad("--slice-ext: expected tif, tiff, png or bmp, found \"%s\"", v);
            strcpy(wo.slice_ext, v);
        } else if (strcmp(a, "--predictor") == 0) {
            wo.tiff.predictor = 1;
        } else if (strcmp(a, "--bigtiff") == 0) {
            wo.tiff.bigtiff = 1;
        } else if (strcmp(a, "--big-endian") == 0) {
            wo.tiff.big_endian = 1;
            wo.big_endian = 1;
        } else if (strcmp(a, "--no-imagej") == 0) {
            wo.tiff.imagej = 0;
        } else if (strcmp(a, "--resolution") == 0) {
            wo.tiff.resolution = 1;
        } else if (strcmp(a, "--no-zero-pad") == 0) {
            wo.zero_pad = 0;
        } else if (strcmp(a, "--grey") == 0 || strcmp(a, "--gray") == 0) {
            wo.colour = 0;
        } else if (strcmp(a, "--colour") == 0 || strcmp(a, "--color") == 0) {
            wo.colour = 1;
        } else if (strcmp(a, "--antialias") == 0) {
            wo.antialias = 4;
        } else if (a[0] == '-') {
            return bad("unknown option \"%s\" (cogmesh-synth --help lists the options)", a);
        } else if (!shape) {
            shape = a;
        } else {
            return bad("expected one shape, found a second one \"%s\"", a);
        }
#undef NEED_VALUE
    }
    if (intensity && shape)
        return bad("--intensity writes its own phantom: expected no shape, found \"%s\"", shape);
    if (intensity)
        shape = "sphere";
    if (!shape)
        return bad("expected a shape name (cogmesh-synth --list shows them)");
    if (!out)
        return bad("expected an output path: -o PATH");
    int path_gz = 0;
    if (vformat == COG_VOLUME_NONE && wo.format == COG_SYNTH_FORMAT_AUTO)
        vformat = cog_volume_format_from_path(out, &path_gz);
    if (intensity && vformat == COG_VOLUME_NONE)
        return bad("--intensity: expected a volume output (.nii, .nii.gz, .mha, .nrrd, .inr, or --format nifti|mha|nrrd|inr)");
    if (gzip == 1 && vformat == COG_VOLUME_NONE)
        return bad("--gzip: expected a volume output (NIfTI, MetaImage, NRRD or INR)");
    if (strlen(shape) >= sizeof p.shape)
        return bad("shape \"%s\" is unknown (cogmesh-synth --list shows them)", shape);
    strcpy(p.shape, shape);
    if (!have_size && strcmp(shape, "profile") == 0) {
        p.n[0] = 256;
        p.n[1] = 128;
        p.n[2] = 1;
    } else if (have_size == 1 && strcmp(shape, "profile") == 0) {
        p.n[2] = 1;
    }
    if (wo.tiff.predictor && wo.tiff.compression != COG_TIFF_DEFLATE && wo.tiff.compression != COG_TIFF_LZW)
        return bad("--predictor: needs --compression deflate or lzw");

    if (wo.antialias && vformat != COG_VOLUME_NONE)
        return bad("--antialias: expected a colour PNG output (the profile, or --colour), found a volume");
    if (vformat != COG_VOLUME_NONE)
        return write_volume(out, &p, vformat, gzip, wo.big_endian, intensity, have_type, intensity_offset);
    cog_synth_format fmt = wo.format != COG_SYNTH_FORMAT_AUTO ? wo.format : cog_synth_format_from_path(out);
    if (fmt == COG_SYNTH_FORMAT_AUTO)
        return bad("%s: cannot tell the format from the name; use .tif, .tiff, .raw, .png, a folder, or --format",
                   out);
    if (fmt == COG_SYNTH_FORMAT_PNG && p.n[2] != 1)
        return bad("%s: PNG holds a 2D image, but the size has %d slices; use --size NX,NY", out, (int)p.n[2]);
    if (fmt == COG_SYNTH_FORMAT_PNG && wo.colour != 1 && strcmp(shape, "profile") != 0 &&
        p.type != COG_SAMPLE_U8 && p.type != COG_SAMPLE_U16)
        return bad("%s: a grey PNG holds uint8 or uint16 samples, not %s", out, cog_sample_type_name(p.type));
    if (wo.antialias && (fmt != COG_SYNTH_FORMAT_PNG || wo.colour == 0 || (wo.colour < 0 && strcmp(shape, "profile") != 0)))
        return bad("--antialias: expected a colour PNG output (the profile, or --colour), found %s",
                   fmt == COG_SYNTH_FORMAT_PNG ? "a grey PNG" : "another format");
    if (fmt == COG_SYNTH_FORMAT_SLICES && strcmp(wo.slice_ext, "bmp") == 0 && p.type != COG_SAMPLE_U8)
        return bad("--slice-ext bmp: BMP holds uint8 samples only, not %s", cog_sample_type_name(p.type));
    if (fmt == COG_SYNTH_FORMAT_SLICES && strcmp(wo.slice_ext, "png") == 0 && p.type != COG_SAMPLE_U8 &&
        p.type != COG_SAMPLE_U16)
        return bad("--slice-ext png: PNG holds uint8 or uint16 samples, not %s", cog_sample_type_name(p.type));
    wo.format = fmt;

    cog_context ctx;
    cog_context_init(&ctx);
    cog_synth_shape *s = malloc(sizeof *s);
    if (!s)
        return bad("cannot allocate the shape description");
    cog_status st = cog_synth_shape_init(&ctx, &p, s);
    free(s);
    if (st != COG_OK)
        return bad("%s", ctx.message);
    cog_labelgrid *g = NULL;
    cog_synth_truth truth;
    st = cog_synth_generate(&ctx, &p, &g, &truth);
    if (st == COG_OK)
        st = cog_synth_write(&ctx, out, &p, g, &truth, &wo);
    cog_labelgrid_free(g);
    if (st != COG_OK) {
        fprintf(stderr, "cogmesh-synth: %s\n", ctx.message);
        return st == COG_ERR_ARG ? 2 : 1;
    }
    printf("%s: %s %d x %d x %d, %d labels\n", out, shape, (int)p.n[0], (int)p.n[1], (int)p.n[2],
           (int)truth.nlabel);
    return 0;
}
