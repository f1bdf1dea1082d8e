/*
 * synth_write.c: writes a generated case as a file the readers accept
 * (TIFF stack, slice folder, PNG, raw; NIfTI, MetaImage, NRRD and INR
 * volumes, of labels or of the intensity phantom) plus the JSON sidecar
 * that carries its ground truth, so that reader tests and mesh accuracy
 * tests can check against the analytic values without linking the
 * generators.
 */
#define _POSIX_C_SOURCE 200809L
#include "synth.h"

#include "synth_intensity.h"
#include "util_private.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

void cog_synth_write_options_init(cog_synth_write_options *o)
{
    memset(o, 0, sizeof *o);
    o->format = COG_SYNTH_FORMAT_AUTO;
    cog_tiff_write_options_init(&o->tiff);
    strcpy(o->slice_ext, "tif");
    o->zero_pad = 1;
    o->colour = -1;
}

static int ieq(const char *a, const char *b)
{
    for (; *a && *b; a++, b++) {
        char x = *a >= 'A' && *a <= 'Z' ? (char)(*a - 'A' + 'a') : *a;
        char y = *b >= 'A' && *b <= 'Z' ? (char)(*b - 'A' + 'a') : *b;
        if (x != y)
            return 0;
    }
    return *a == *b;
}

cog_synth_format cog_synth_format_from_path(const char *path)
{
    size_t n = strlen(path);
    if (n == 0)
        return COG_SYNTH_FORMAT_AUTO;
    if (path[n - 1] == '/')
        return COG_SYNTH_FORMAT_SLICES;
    const char *base = strrchr(path, '/');
    base = base ? base + 1 : path;
    const char *dot = strrchr(base, '.');
    if (!dot || dot == base)
        return COG_SYNTH_FORMAT_SLICES;
    if (ieq(dot + 1, "tif") || ieq(dot + 1, "tiff"))
        return COG_SYNTH_FORMAT_TIFF;
    if (ieq(dot + 1, "raw"))
        return COG_SYNTH_FORMAT_RAW;
    if (ieq(dot + 1, "png"))
        return COG_SYNTH_FORMAT_PNG;
    return COG_SYNTH_FORMAT_AUTO;
}

static const char *format_name(cog_synth_format f)
{
    switch (f) {
    case COG_SYNTH_FORMAT_TIFF: return "tiff";
    case COG_SYNTH_FORMAT_SLICES: return "slices";
    case COG_SYNTH_FORMAT_PNG: return "png";
    case COG_SYNTH_FORMAT_RAW: return "raw";
    case COG_SYNTH_FORMAT_AUTO: break;
    }
    return "auto";
}

static void json_string(FILE *f, const char *s)
{
    fputc('"', f);
    for (; *s; s++) {
        unsigned char c = (unsigned char)*s;
        if (c == '"' || c == '\\')
            fprintf(f, "\\%c", c);
        else if (c < 0x20)
            fprintf(f, "\\u%04x", c);
        else
            fputc(c, f);
    }
    fputc('"', f);
}

static void json_vec(FILE *f, const double v[3])
{
    fprintf(f, "[%.17g, %.17g, %.17g]", v[0], v[1], v[2]);
}

static const char *base_name(const char *path)
{
    const char *b = strrchr(path, '/');
    return b ? b + 1 : path;
}

/* Opens a temporary file next to path for a text file written with stdio. */
static cog_status open_temp_text(cog_context *ctx, const char *path, char *tmp, size_t size, FILE **f)
{
    int fd = -1;
    cog_status st = cog_temp_create(ctx, path, tmp, size, &fd);
    if (st != COG_OK)
        return st;
    *f = fdopen(fd, "w");
    if (!*f) {
        st = cog_fail(ctx, COG_ERR_IO, "%s: cannot open the temporary file %s: %s", path, tmp, strerror(errno));
        close(fd);
        remove(tmp);
    }
    return st;
}

static cog_status close_temp_text(cog_context *ctx, const char *path, const char *tmp, FILE *f)
{
    int bad = ferror(f);
    if (fclose(f) != 0 || bad) {
        remove(tmp);
        return cog_fail(ctx, COG_ERR_IO, "%s: writing the temporary file %s failed", path, tmp);
    }
    return cog_temp_commit(ctx, tmp, path);
}

/* fmt_name names the file format; extra (may be NULL) is inserted as is
 * before the "box" entry: complete JSON members, each ending in ",\n". */
static cog_status write_sidecar(cog_context *ctx, const char *json, const char *data, const cog_synth_params *p,
                                const cog_labelgrid *g, const cog_synth_truth *t, cog_synth_format fmt,
                                const char *fmt_name, const cog_synth_write_options *o, const char *palette,
                                const char *extra)
{
    char tmp[4096];
    FILE *f;
    cog_status st = open_temp_text(ctx, json, tmp, sizeof tmp, &f);
    if (st != COG_OK)
        return st;
    fprintf(f, "{\n  \"generator\": \"cogmesh-synth %s\",\n  \"shape\": ", COG_VERSION_STRING);
    json_string(f, p->shape);
    fprintf(f, ",\n  \"dim\": %d,\n  \"dims\": [%d, %d, %d],\n  \"spacing\": ", t->dim, (int)g->nx, (int)g->ny,
            (int)g->nz);
    json_vec(f, g->spacing);
    fprintf(f, ",\n  \"origin\": ");
    json_vec(f, g->origin);
    fprintf(f, ",\n  \"unit\": ");
    json_string(f, g->unit);
    fprintf(f, ",\n  \"type\": \"%s\",\n  \"format\": \"%s\",\n  \"file\": ", cog_sample_type_name(g->type),
            fmt_name);
    json_string(f, data);
    fprintf(f, ",\n  \"seed\": %llu,\n  \"label_scale\": %d,\n", (unsigned long long)p->seed, (int)p->label_scale);
    if (strcmp(p->shape, "abdomen") == 0)
        fprintf(f, "  \"feature\": %.17g,\n", cog_synth_feature_size(p));
    if (fmt == COG_SYNTH_FORMAT_RAW)
        fprintf(f, "  \"raw\": {\"dims\": [%d, %d, %d], \"type\": \"%s\", \"endian\": \"%s\", \"header\": 0},\n",
                (int)g->nx, (int)g->ny, (int)g->nz, cog_sample_type_name(g->type), o->big_endian ? "big" : "little");
    if (fmt == COG_SYNTH_FORMAT_SLICES)
        fprintf(f, "  \"slices\": {\"pattern\": \"slice_%s.%s\", \"count\": %d},\n", o->zero_pad ? "%04d" : "%d",
                o->slice_ext, (int)g->nz);
    if (fmt == COG_SYNTH_FORMAT_TIFF) {
        static const char *const comp[] = {"none", "deflate", "lzw", "packbits"};
        fprintf(f, "  \"tiff\": {\"compression\": \"%s\", \"tile\": %d, \"bigtiff\": %s, \"imagej\": %s},\n",
                comp[o->tiff.compression], (int)o->tiff.tile, o->tiff.bigtiff ? "true" : "false",
                o->tiff.imagej ? "true" : "false");
    }
    if (palette) {
        fprintf(f, "  \"palette\": ");
        json_string(f, palette);
        fprintf(f, ",\n");
    }
    if (extra)
        fputs(extra, f);
    fprintf(f, "  \"box\": {\"lo\": ");
    json_vec(f, t->box_lo);
    fprintf(f, ", \"hi\": ");
    json_vec(f, t->box_hi);
    fprintf(f, ", \"volume\": %.17g},\n  \"labels\": [\n", t->box_volume);
    for (int i = 0; i < t->nlabel; i++) {
        const cog_synth_label_truth *l = &t->label[i];
        fprintf(f, "    {\"label\": %d, \"name\": ", (int)l->label);
        json_string(f, l->name);
        fprintf(f,
                ", \"volume\": %.17g, \"surface\": %.17g, \"box_surface\": %.17g, \"components\": %d, "
                "\"genus\": %d, \"color\": \"#%02x%02x%02x\"}%s\n",
                l->volume, l->surface, l->box_surface, (int)l->components, (int)l->genus, l->rgb[0], l->rgb[1],
                l->rgb[2], i + 1 < t->nlabel ? "," : "");
    }
    fprintf(f, "  ],\n  \"touching\": [\n");
    for (int i = 0; i < t->npair; i++)
        fprintf(f, "    {\"labels\": [%d, %d], \"area\": %.17g}%s\n", (int)t->pair[i].a, (int)t->pair[i].b,
                t->pair[i].area, i + 1 < t->npair ? "," : "");
    fprintf(f, "  ]\n}\n");
    return close_temp_text(ctx, json, tmp, f);
}

static const cog_synth_label_truth *truth_of(const cog_synth_truth *t, int32_t v)
{
    for (int k = 0; k < t->nlabel; k++)
        if (t->label[k].label == v)
            return &t->label[k];
    return NULL;
}

/* Pixel i painted with the mean colour of the shape's labels at k x k
 * points, at the centres of a k x k split of the pixel (rounded to the
 * nearest 8-bit value). */
static bool blend_pixel(const cog_synth_shape *s, const cog_labelgrid *g, const cog_synth_truth *t, size_t i,
                        int32_t k, uint8_t rgb[3])
{
    size_t ix = i % (size_t)g->nx, iy = i / (size_t)g->nx;
    int64_t sum[3] = {0, 0, 0};
    for (int32_t b = 0; b < k; b++) {
        for (int32_t a = 0; a < k; a++) {
            double x[3] = {g->origin[0] + ((double)ix + (a + 0.5) / k - 0.5) * g->spacing[0],
                           g->origin[1] + ((double)iy + (b + 0.5) / k - 0.5) * g->spacing[1], g->origin[2]};
            const cog_synth_label_truth *l = truth_of(t, cog_synth_shape_label(s, x));
            if (!l)
                return false;
            for (int c = 0; c < 3; c++)
                sum[c] += l->rgb[c];
        }
    }
    int64_t m = (int64_t)k * k;
    for (int c = 0; c < 3; c++)
        rgb[c] = (uint8_t)((2 * sum[c] + m) / (2 * m));
    return true;
}

static cog_status write_colour_png(cog_context *ctx, const char *path, const char *palette,
                                   const cog_synth_params *p, const cog_labelgrid *g, const cog_synth_truth *t,
                                   int32_t antialias)
{
    size_t n = (size_t)g->nx * (size_t)g->ny;
    cog_status st;
    cog_synth_shape *shape = NULL;
    if (antialias > 1) {
        shape = cog_alloc_array(ctx, 1, sizeof *shape, false, "shape description", &st);
        if (!shape)
            return st;
        if ((st = cog_synth_shape_init(ctx, p, shape)) != COG_OK) {
            free(shape);
            return st;
        }
    }
    uint8_t *px = cog_alloc_array(ctx, n, 3, false, "colour image", &st);
    if (!px) {
        free(shape);
        return st;
    }
    for (size_t i = 0; i < n; i++) {
        int32_t v = cog_labelgrid_get(g, i);
        const cog_synth_label_truth *l = truth_of(t, v);
        if (l && shape && !blend_pixel(shape, g, t, i, antialias, px + 3 * i))
            l = NULL;
        else if (l && !shape)
            memcpy(px + 3 * i, l->rgb, 3);
        if (!l) {
            free(px);
            free(shape);
            return cog_fail(ctx, COG_ERR_INTERNAL, "%s: a label at or near pixel %zu is not in the ground truth",
                            path, i);
        }
    }
    free(shape);
    st = cog_write_image_rgb(ctx, path, g->nx, g->ny, 3, px);
    free(px);
    if (st != COG_OK)
        return st;
    char tmp[4096];
    FILE *f;
    st = open_temp_text(ctx, palette, tmp, sizeof tmp, &f);
    if (st != COG_OK)
        return st;
    fprintf(f, "# colour label name: %s\n", base_name(path));
    for (int k = 0; k < t->nlabel; k++)
        fprintf(f, "#%02x%02x%02x %d %s\n", t->label[k].rgb[0], t->label[k].rgb[1], t->label[k].rgb[2],
                (int)t->label[k].label, t->label[k].name);
    return close_temp_text(ctx, palette, tmp, f);
}

cog_status cog_synth_write(cog_context *ctx, const char *path, const cog_synth_params *p,
                           const cog_labelgrid *g, const cog_synth_truth *truth,
                           const cog_synth_write_options *o)
{
    cog_synth_format fmt = o->format != COG_SYNTH_FORMAT_AUTO ? o->format : cog_synth_format_from_path(path);
    if (fmt == COG_SYNTH_FORMAT_AUTO)
        return cog_fail(ctx, COG_ERR_ARG,
                        "%s: cannot tell the format from the name; expected .tif, .tiff, .raw, .png, or a folder", path);
    size_t n = strlen(path);
    while (n > 1 && path[n - 1] == '/')
        n--;
    char base[4080], json[4096], palette[4096];
    if (n + 16 > sizeof base)
        return cog_fail(ctx, COG_ERR_ARG, "%s: the path is too long", path);
    memcpy(base, path, n);
    base[n] = '\0';
    snprintf(json, sizeof json, "%s.json", base);
    snprintf(palette, sizeof palette, "%s.palette", base);
    int colour = 0;
    cog_status st = COG_OK;
    switch (fmt) {
    case COG_SYNTH_FORMAT_TIFF: {
        cog_tiff_write_options to = o->tiff;
        to.type_from_grid = 1;
        st = cog_write_tiff_stack(ctx, base, g, &to);
        break;
    }
    case COG_SYNTH_FORMAT_SLICES:
        st = cog_write_slice_folder(ctx, base, o->slice_ext, g, g->type, o->zero_pad);
        break;
    case COG_SYNTH_FORMAT_PNG:
        if (g->nz != 1)
            return cog_fail(ctx, COG_ERR_ARG, "%s: PNG holds a 2D image, but the grid has %d slices", path, (int)g->nz);
        colour = o->colour >= 0 ? o->colour : strcmp(p->shape, "profile") == 0;
        st = colour ? write_colour_png(ctx, base, palette, p, g, truth, o->antialias)
                    : cog_write_image_gray(ctx, base, g, g->type);
        break;
    case COG_SYNTH_FORMAT_RAW:
        st = cog_write_raw(ctx, base, g, g->type, o->big_endian);
        break;
    case COG_SYNTH_FORMAT_AUTO:
        break;
    }
    if (st != COG_OK)
        return st;
    char extra[64] = "";
    if (colour && o->antialias > 1)
        snprintf(extra, sizeof extra, "  \"antialias\": %d,\n", (int)o->antialias);
    return write_sidecar(ctx, json, base_name(base), p, g, truth, fmt, format_name(fmt), o,
                         colour ? base_name(palette) : NULL, extra[0] ? extra : NULL);
}

cog_status cog_synth_write_volume(cog_context *ctx, const char *path, const cog_synth_params *p,
                                  const cog_labelgrid *g, const cog_synth_truth *truth,
                                  const cog_volume_write_options *o, const float *values,
                                  const cog_synth_intensity *s)
{
    static const char *const fmt_names[] = {"none", "nifti", "metaimage", "nrrd", "inr"};
    static const char *const sample_names[] = {"uint8", "int8", "uint16", "int16",
                                               "uint32", "int32", "float32", "float64"};
    int path_gz = 0;
    cog_volume_format vf = cog_volume_format_from_path(path, &path_gz);
    if (o->format != COG_VOLUME_NONE)
        vf = o->format;
    if (vf == COG_VOLUME_NONE)
        return cog_fail(ctx, COG_ERR_ARG,
                        "%s: expected .nii, .nii.gz, .mha, .mhd, .nrrd, .nhdr, .inr or .inr.gz, or a --format", path);
    char json[4096];
    if (snprintf(json, sizeof json, "%s.json", path) >= (int)sizeof json)
        return cog_fail(ctx, COG_ERR_ARG, "%s: the path is too long", path);
    cog_status st = cog_write_volume(ctx, path, g, values, o);
    if (st != COG_OK)
        return st;
    int gz = o->gzip >= 0 ? o->gzip : path_gz;
    char extra[2048];
    int n = snprintf(extra, sizeof extra,
                     "  \"volume\": {\"samples\": \"%s\", \"compressed\": %s, \"endian\": \"%s\"},\n",
                     sample_names[o->type], gz ? "true" : "false", o->big_endian ? "big" : "little");
    cog_synth_truth phantom;
    if (values && s) {
        snprintf(extra + n, sizeof extra - (size_t)n,
                 "  \"intensity\": {\"centre\": [%.17g, %.17g, %.17g], \"r1\": %.17g, \"r2\": %.17g, "
                 "\"sigma\": %.17g, \"offset\": %.17g, \"thresholds\": [%.17g, %.17g]},\n",
                 s->centre[0], s->centre[1], s->centre[2], s->r1, s->r2, s->sigma, s->offset, 500 + s->offset,
                 1500 + s->offset);
        cog_synth_intensity_truth(g, s, &phantom);
        truth = &phantom;
    }
    cog_synth_write_options wo;
    cog_synth_write_options_init(&wo);
    return write_sidecar(ctx, json, base_name(path), p, g, truth, COG_SYNTH_FORMAT_AUTO, fmt_names[vf], &wo, NULL,
                         extra);
}
