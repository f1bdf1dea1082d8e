/*
 * read_labels.c: the one entry point that turns an input path into a label
 * grid: it recognises TIFF stacks, slice folders and globs, raw volumes,
 * NIfTI / MetaImage / NRRD / INR volumes and other 2D images, checks every
 * header before any pixel, turns intensities into labels when thresholds
 * are given, applies spacing and origin (file, then command-line override)
 * and analyses the labels.
 */
#include "io_private.h"
#include "util_private.h"

#include <ctype.h>
#include <dirent.h>
#include <errno.h>
#include <glob.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

void cog_read_options_init(cog_read_options *o)
{
    memset(o, 0, sizeof *o);
    o->raw_type = COG_SAMPLE_U8;
}

static const char *extension(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(slash ? slash : path, '.');
    return dot ? dot + 1 : "";
}

static bool ends_with(const char *path, const char *suffix)
{
    size_t n = strlen(path), m = strlen(suffix);
    return n >= m && strcasecmp(path + n - m, suffix) == 0;
}

/* Volume formats with a header; 0 if the name is none of them. */
static int volume_format(const char *path, cog_medical_format *fmt)
{
    static const struct { const char *ext; int kind; cog_medical_format fmt; } names[] = {
        {".nii", 1, COG_MEDICAL_NIFTI},  {".nii.gz", 1, COG_MEDICAL_NIFTI}, {".mha", 1, COG_MEDICAL_META},
        {".mhd", 1, COG_MEDICAL_META},   {".nrrd", 1, COG_MEDICAL_NRRD},    {".nhdr", 1, COG_MEDICAL_NRRD},
        {".inr", 2, COG_MEDICAL_NIFTI},  {".inr.gz", 2, COG_MEDICAL_NIFTI}};
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (ends_with(path, names[i].ext)) {
            *fmt = names[i].fmt;
            return names[i].kind;
        }
    return 0;
}

static bool is_tiff_name(const char *path)
{
    const char *e = extension(path);
    return strcasecmp(e, "tif") == 0 || strcasecmp(e, "tiff") == 0 || strcasecmp(e, "btf") == 0 ||
           strcasecmp(e, "tf8") == 0;
}

static bool is_slice_name(const char *name)
{
    static const char *const exts[] = {"tif", "tiff", "png", "jpg", "jpeg", "bmp", "gif",
                                       "pgm", "ppm", "pnm", "tga", "webp"};
    if (name[0] == '.')
        return false;
    const char *e = extension(name);
    for (size_t i = 0; i < sizeof exts / sizeof exts[0]; i++)
        if (strcasecmp(e, exts[i]) == 0)
            return true;
    return false;
}

int cog_natural_compare(const char *a, const char *b)
{
    const char *p = a, *q = b;
    while (*p && *q) {
        if (isdigit((unsigned char)*p) && isdigit((unsigned char)*q)) {
            while (*p == '0' && isdigit((unsigned char)p[1]))
                p++;
            while (*q == '0' && isdigit((unsigned char)q[1]))
                q++;
            size_t lp = 0, lq = 0;
            while (isdigit((unsigned char)p[lp]))
                lp++;
            while (isdigit((unsigned char)q[lq]))
                lq++;
            if (lp != lq)
                return lp < lq ? -1 : 1;
            int c = strncmp(p, q, lp);
            if (c)
                return c < 0 ? -1 : 1;
            p += lp;
            q += lq;
        } else {
            if (*p != *q)
                return (unsigned char)*p < (unsigned char)*q ? -1 : 1;
            p++;
            q++;
        }
    }
    if (*p || *q)
        return *p ? 1 : -1;
    int c = strcmp(a, b);
    return (c > 0) - (c < 0);
}

static int cmp_natural_ptr(const void *x, const void *y)
{
    return cog_natural_compare(*(char *const *)x, *(char *const *)y);
}

static cog_status image_info(cog_context *ctx, const char *path, cog_image_info *info)
{
    return is_tiff_name(path) ? cog_tiff_info(ctx, path, info) : cog_oiio_info(ctx, path, info);
}

static bool all_grey(const uint8_t *rgb, size_t n)
{
    for (size_t i = 0; i < n; i++)
        if (rgb[3 * i] != rgb[3 * i + 1] || rgb[3 * i] != rgb[3 * i + 2])
            return false;
    return true;
}

/* Colour pixels (rgb[3*n]) to labels of a grid with int32 storage:
 * palette, or grey values, or the enumeration of colours present. */
static cog_status colour_labels(cog_context *ctx, const char *what, const cog_read_options *opt,
                                const uint8_t *rgb, size_t n, cog_labelgrid *g)
{
    cog_status st;
    if (opt->palette_path) {
        cog_palette pal = {0};
        st = cog_palette_read(ctx, opt->palette_path, &pal);
        if (st != COG_OK)
            return st;
        st = cog_palette_map(ctx, &pal, opt->palette_nearest, rgb, n, 3, (int32_t *)g->codes, NULL, what);
        int32_t lo = 0, hi = 0;
        for (int32_t i = 0; i < pal.n; i++) {
            lo = i == 0 || pal.entry[i].label < lo ? pal.entry[i].label : lo;
            hi = i == 0 || pal.entry[i].label > hi ? pal.entry[i].label : hi;
        }
        g->type = lo >= 0 ? (hi <= 255 ? COG_SAMPLE_U8 : hi <= 65535 ? COG_SAMPLE_U16 : COG_SAMPLE_U32)
                          : COG_SAMPLE_I32;
        cog_palette_free(&pal);
        return st;
    }
    if (all_grey(rgb, n)) {
        int32_t *L = g->codes;
        for (size_t i = 0; i < n; i++)
            L[i] = rgb[3 * i];
        g->type = COG_SAMPLE_U8;
        return COG_OK;
    }
    g->type = COG_SAMPLE_U32;
    return cog_palette_map(ctx, NULL, 0, rgb, n, 3, (int32_t *)g->codes, NULL, what);
}

/* Names the input in a sentence written by a lower layer ("label grid: ..."). */
static cog_status prefix_message(cog_context *ctx, cog_status st, const char *what)
{
    if (ctx) {
        char inner[COG_MESSAGE_SIZE];
        memcpy(inner, ctx->message, sizeof inner);
        cog_fail(ctx, st, "%s: %s", what, inner);
    }
    return st;
}

cog_status cog_check_read_memory(cog_context *ctx, const char *path, int64_t nx, int64_t ny, int64_t nz,
                                 cog_sample_type t, size_t extra)
{
    if (!ctx || !ctx->memory_budget)
        return COG_OK;
    size_t need = cog_labelgrid_estimate_bytes(nx, ny, nz, t);
    if (need != SIZE_MAX && !cog_add_size(need, extra, &need))
        need = SIZE_MAX;
    if (need <= ctx->memory_budget)
        return COG_OK;
    char a[32], b[32];
    cog_format_bytes(ctx->memory_budget, b);
    if (need == SIZE_MAX)
        return cog_fail(ctx, COG_ERR_LIMIT,
                        "%s: %lld x %lld x %lld %s voxels need more memory than can be addressed, more than the "
                        "memory budget of %s",
                        path, (long long)nx, (long long)ny, (long long)nz, cog_sample_type_name(t), b);
    cog_format_bytes(need, a);
    return cog_fail(ctx, COG_ERR_LIMIT,
                    "%s: %lld x %lld x %lld %s voxels need %s to read and mesh (their labels and the geometry's "
                    "summaries), more than the memory budget of %s",
                    path, (long long)nx, (long long)ny, (long long)nz, cog_sample_type_name(t), a, b);
}

/* A grid with storage for the values of type t, once the dimensions and
 * the memory they need (with extra bytes the reader holds meanwhile)
 * are known to be good. */
static cog_status new_grid(cog_context *ctx, const char *what, int64_t nx, int64_t ny, int64_t nz,
                           cog_sample_type t, size_t extra, cog_labelgrid **g)
{
    if (nx > INT32_MAX || ny > INT32_MAX || nz > INT32_MAX)
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: %lld x %lld x %lld voxels exceed the index range", what,
                        (long long)nx, (long long)ny, (long long)nz);
    cog_status st = cog_check_read_memory(ctx, what, nx, ny, nz, t, extra);
    if (st != COG_OK)
        return st;
    st = cog_labelgrid_create_typed(ctx, (int32_t)nx, (int32_t)ny, (int32_t)nz, t, g);
    return st == COG_OK ? st : prefix_message(ctx, st, what);
}

static void apply_file_spacing(cog_labelgrid *g, const cog_image_info *info)
{
    for (int d = 0; d < 3; d++)
        if (info->have_spacing[d])
            g->spacing[d] = info->spacing[d];
    memcpy(g->unit, info->unit, sizeof g->unit);
}

static cog_status refuse_colour_thresholds(cog_context *ctx, const char *path, int channels)
{
    if (channels < 0)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected a grey scalar image (one value per voxel), found %d-channel colour", path,
                        -channels);
    return cog_fail(ctx, COG_ERR_ARG,
                    "%s: expected a grey image to threshold, found %d-channel colour (thresholds apply to "
                    "intensities; colour images map to labels through --palette)",
                    path, channels);
}

/* Floats with thresholds are classed as they are read; integers are read
 * as they are and classed afterwards (cog_threshold_grid). */
static bool classed_on_read(const cog_read_options *opt, const cog_image_info *info)
{
    return opt->nthreshold > 0 && info->kind == COG_PIXEL_FLOAT;
}

/* Floats read as values (cog_read_values) go to *opt->values, not to
 * the grid. */
static bool values_on_read(const cog_read_options *opt, const cog_image_info *info)
{
    return opt->values && info->kind == COG_PIXEL_FLOAT;
}

/* The storage a grey input is read into: its own sample type, or one byte
 * for the classes of thresholded floats (and the unused labels of floats
 * read as values). */
static cog_sample_type storage_type(const cog_read_options *opt, const cog_image_info *info)
{
    return classed_on_read(opt, info) || values_on_read(opt, info) ? COG_SAMPLE_U8 : info->type;
}

/* Bytes a grey reader holds besides the grid: libtiff decodes integers
 * straight into it, other images pass through an int32 buffer. */
static size_t grey_extra(const cog_read_options *opt, const cog_image_info *info, bool tiff)
{
    if (values_on_read(opt, info))
        return (size_t)info->w * (size_t)info->h * (size_t)info->pages * sizeof(double);
    if (tiff && !classed_on_read(opt, info))
        return 0;
    return (size_t)info->w * (size_t)info->h * (size_t)info->pages * sizeof(int32_t);
}

/* Grey pixels of one file into g from voxel at: labels as they are, or
 * classed floats (see classed_on_read). */
static cog_status read_grey_pixels(cog_context *ctx, const char *path, const cog_image_info *info,
                                   const cog_read_options *opt, bool tiff, int threads, cog_labelgrid *g,
                                   size_t at)
{
    cog_status st;
    if (values_on_read(opt, info)) {
        if (!*opt->values) {
            *opt->values = cog_alloc_array(ctx, cog_labelgrid_voxels(g), sizeof(double), false, "scalar image", &st);
            if (!*opt->values)
                return prefix_message(ctx, st, path);
        }
        return cog_oiio_read_values(ctx, path, info, *opt->values + at);
    }
    if (tiff && !classed_on_read(opt, info))
        return cog_tiff_read_pages(ctx, path, info, threads, g, at);
    size_t n = (size_t)info->w * (size_t)info->h * (size_t)info->pages;
    int32_t *dst = cog_alloc_array(ctx, n, sizeof *dst, false, "image pixels", &st);
    if (!dst)
        return prefix_message(ctx, st, path);
    st = classed_on_read(opt, info) ? cog_oiio_read_thresholded(ctx, path, info, opt, dst)
                                    : cog_oiio_read_grey(ctx, path, info, dst);
    if (st == COG_OK && !cog_labelgrid_store_run(g, at, n, dst))
        st = cog_fail(ctx, COG_ERR_INTERNAL, "%s: a label outside the range of its %s samples", path,
                      cog_sample_type_name(info->type));
    free(dst);
    return st;
}

/* After the grey pixels: integers classed by the thresholds, and the
 * grid's type. */
static void finish_grey(const cog_read_options *opt, const cog_image_info *info, cog_labelgrid *g)
{
    if (opt->nthreshold > 0 && !classed_on_read(opt, info))
        cog_threshold_grid(opt, g);
    g->type = opt->nthreshold > 0 ? COG_SAMPLE_U8 : info->type;
}

static cog_status read_tiff_stack(cog_context *ctx, const char *path, const cog_read_options *opt,
                                  cog_labelgrid **out)
{
    cog_image_info info;
    cog_status st = cog_tiff_info(ctx, path, &info);
    if (st != COG_OK)
        return st;
    cog_labelgrid *g = NULL;
    if (info.channels >= 3 && (opt->nthreshold > 0 || opt->values))
        return refuse_colour_thresholds(ctx, path, opt->values ? -info.channels : info.channels);
    if (info.channels >= 3) {
        if (info.pages != 1)
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: expected a grey or indexed label stack, found %d pages of %d-channel colour",
                            path, (int)info.pages, info.channels);
        /* A colour profile saved as TIFF: read it as a colour image. */
        st = cog_oiio_info(ctx, path, &info);
        if (st != COG_OK)
            return st;
        st = new_grid(ctx, path, info.w, info.h, 1, COG_SAMPLE_I32, 3 * (size_t)info.w * (size_t)info.h, &g);
        if (st != COG_OK)
            return st;
        size_t n = cog_labelgrid_voxels(g);
        uint8_t *rgb = cog_alloc_array(ctx, n, 3, false, "colour pixels", &st);
        if (rgb) {
            st = cog_oiio_read_rgb(ctx, path, &info, rgb);
            if (st == COG_OK)
                st = colour_labels(ctx, path, opt, rgb, n, g);
            free(rgb);
        }
    } else if (info.channels != 1) {
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected one sample per pixel (a grey or indexed label image), found %d", path,
                        info.channels);
    } else {
        st = new_grid(ctx, path, info.w, info.h, info.pages, storage_type(opt, &info), grey_extra(opt, &info, true),
                      &g);
        if (st != COG_OK)
            return st;
        st = read_grey_pixels(ctx, path, &info, opt, true, opt->threads, g, 0);
        if (st == COG_OK)
            finish_grey(opt, &info, g);
    }
    if (st != COG_OK) {
        cog_labelgrid_free(g);
        return st;
    }
    apply_file_spacing(g, &info);
    *out = g;
    return COG_OK;
}

static cog_status read_single_image(cog_context *ctx, const char *path, const cog_read_options *opt,
                                    cog_labelgrid **out)
{
    cog_image_info info;
    cog_status st = cog_oiio_info(ctx, path, &info);
    if (st != COG_OK)
        return st;
    if (info.channels >= 3 && (opt->nthreshold > 0 || opt->values))
        return refuse_colour_thresholds(ctx, path, opt->values ? -info.channels : info.channels);
    cog_labelgrid *g = NULL;
    bool colour = info.channels >= 3;
    st = new_grid(ctx, path, info.w, info.h, 1, colour ? COG_SAMPLE_I32 : storage_type(opt, &info),
                  colour ? 3 * (size_t)info.w * (size_t)info.h : grey_extra(opt, &info, false), &g);
    if (st != COG_OK)
        return st;
    size_t n = cog_labelgrid_voxels(g);
    if (colour) {
        uint8_t *rgb = cog_alloc_array(ctx, n, 3, false, "colour pixels", &st);
        if (rgb) {
            st = cog_oiio_read_rgb(ctx, path, &info, rgb);
            if (st == COG_OK)
                st = colour_labels(ctx, path, opt, rgb, n, g);
            free(rgb);
        }
    } else {
        st = read_grey_pixels(ctx, path, &info, opt, false, 1, g, 0);
        if (st == COG_OK)
            finish_grey(opt, &info, g);
    }
    if (st != COG_OK) {
        cog_labelgrid_free(g);
        return st;
    }
    apply_file_spacing(g, &info);
    *out = g;
    return COG_OK;
}

static void free_names(char **names, size_t n)
{
    for (size_t i = 0; i < n; i++)
        free(names[i]);
    free(names);
}

static const char *base_name(const char *path)
{
    const char *slash = strrchr(path, '/');
    return slash ? slash + 1 : path;
}

/* The number of digit runs in a name, or -1 past max; run r starts at
 * at[r] and has len[r] digits. */
static int digit_runs(const char *name, int max, size_t *at, size_t *len)
{
    int n = 0;
    for (size_t i = 0; name[i];) {
        if (!isdigit((unsigned char)name[i])) {
            i++;
            continue;
        }
        size_t j = i;
        while (isdigit((unsigned char)name[j]))
            j++;
        if (n == max)
            return -1;
        at[n] = i;
        len[n++] = j - i;
        i = j;
    }
    return n;
}

/* Value of the digits s[0..len) (at most 18 of them: no overflow). */
static unsigned long long digits_value(const char *s, size_t len)
{
    unsigned long long v = 0;
    for (size_t i = 0; i < len; i++)
        v = v * 10 + (unsigned long long)(s[i] - '0');
    return v;
}

/* A numbered series (names alike but for one number, sorted) must not skip
 * a number: a missing slice would put every later one a slice too low, and
 * nothing else would show it. The numbers may grow by any constant step
 * (exports of every n-th slice); two names of one number (slice_2, slice_02)
 * are refused too. Names that differ in more than their number are not a
 * series and are taken in their natural order as they are. */
static cog_status check_numbering(cog_context *ctx, const char *input, char **names, size_t n)
{
    enum { RUNS = 16 };
    if (n < 2)
        return COG_OK;
    size_t at0[RUNS], len0[RUNS], at[RUNS], len[RUNS];
    const char *first = base_name(names[0]);
    int runs = digit_runs(first, RUNS, at0, len0);
    if (runs <= 0)
        return COG_OK;
    /* The one run that varies; the text between runs must be the same. */
    int varying = -1;
    for (size_t k = 1; k < n; k++) {
        const char *b = base_name(names[k]);
        if (digit_runs(b, RUNS, at, len) != runs)
            return COG_OK;
        size_t p = 0, q = 0;
        for (int r = 0; r <= runs; r++) {
            size_t pe = r < runs ? at0[r] : strlen(first), qe = r < runs ? at[r] : strlen(b);
            if (pe - p != qe - q || memcmp(first + p, b + q, pe - p) != 0)
                return COG_OK;
            if (r == runs)
                break;
            if (len0[r] != len[r] || memcmp(first + at0[r], b + at[r], len[r]) != 0) {
                if (varying >= 0 && varying != r)
                    return COG_OK;
                varying = r;
            }
            p = at0[r] + len0[r];
            q = at[r] + len[r];
        }
    }
    if (varying < 0)
        return COG_OK;
    unsigned long long prev = 0, step = 0;
    for (size_t k = 0; k < n; k++) {
        const char *b = base_name(names[k]);
        digit_runs(b, RUNS, at, len);
        size_t skip = 0;
        while (skip + 1 < len[varying] && b[at[varying] + skip] == '0')
            skip++;
        if (len[varying] - skip > 18)
            return COG_OK;
        unsigned long long v = digits_value(b + at[varying] + skip, len[varying] - skip);
        if (k > 0 && v == prev)
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected one slice per number, found %s and %s both numbered %llu",
                            input, base_name(names[k - 1]), b, v);
        if (k == 1)
            step = v - prev;
        else if (k > 1 && v - prev != step)
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: expected slice numbers in steps of %llu (%s, %s, ...), found %s after %s (a missing "
                            "slice would shift every later one; rename the slices or fill the gap)",
                            input, step, base_name(names[0]), base_name(names[1]), b, base_name(names[k - 1]));
        prev = v;
    }
    return COG_OK;
}

/* Lists the image files of a folder, or the matches of a pattern. */
static cog_status list_slices(cog_context *ctx, const char *input, bool is_dir, char ***names_out,
                              size_t *n_out)
{
    char **names = NULL;
    size_t n = 0, cap = 0;
    cog_status st = COG_OK;
    if (is_dir) {
        DIR *d = opendir(input);
        if (!d)
            return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the folder: %s", input, strerror(errno));
        struct dirent *e;
        while ((e = readdir(d)) != NULL) {
            if (!is_slice_name(e->d_name))
                continue;
            st = cog_grow(ctx, (void **)&names, &cap, n + 1, sizeof *names, "slice list");
            if (st != COG_OK)
                break;
            size_t len = strlen(input) + strlen(e->d_name) + 2;
            names[n] = malloc(len);
            if (!names[n]) {
                st = cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate the slice list", input);
                break;
            }
            snprintf(names[n], len, "%s/%s", input, e->d_name);
            n++;
        }
        closedir(d);
    } else {
        glob_t gl;
        int r = glob(input, 0, NULL, &gl);
        if (r == GLOB_NOMATCH) {
            return cog_fail(ctx, COG_ERR_IO, "%s: expected the pattern to match image files, found none", input);
        } else if (r != 0) {
            return cog_fail(ctx, COG_ERR_IO, "%s: cannot expand the pattern", input);
        }
        for (size_t i = 0; i < gl.gl_pathc && st == COG_OK; i++) {
            st = cog_grow(ctx, (void **)&names, &cap, n + 1, sizeof *names, "slice list");
            if (st == COG_OK && !(names[n] = strdup(gl.gl_pathv[i])))
                st = cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate the slice list", input);
            if (st == COG_OK)
                n++;
        }
        globfree(&gl);
    }
    if (st == COG_OK && n == 0)
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected image slices (.tif, .png, ...), found none", input);
    if (st != COG_OK) {
        free_names(names, n);
        return st;
    }
    qsort(names, n, sizeof *names, cmp_natural_ptr);
    st = check_numbering(ctx, input, names, n);
    if (st != COG_OK) {
        free_names(names, n);
        return st;
    }
    *names_out = names;
    *n_out = n;
    return COG_OK;
}

static cog_status read_slices(cog_context *ctx, const char *input, bool is_dir, const cog_read_options *opt,
                              cog_labelgrid **out)
{
    char **names = NULL;
    size_t n = 0;
    cog_status st = list_slices(ctx, input, is_dir, &names, &n);
    if (st != COG_OK)
        return st;
    cog_image_info first, info;
    cog_labelgrid *g = NULL;
    uint8_t *rgb = NULL;
    const char *ext0 = extension(names[0]);
    for (size_t k = 0; k < n && st == COG_OK; k++) {
        if (strcasecmp(extension(names[k]), ext0) != 0) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected slices of one format (.%s like %s), found %s",
                          input, ext0, names[0], names[k]);
            break;
        }
        st = image_info(ctx, names[k], k == 0 ? &first : &info);
        if (st != COG_OK)
            break;
        const cog_image_info *p = k == 0 ? &first : &info;
        if (p->pages != 1)
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a single-page slice, found %d pages", names[k],
                          (int)p->pages);
        else if (k > 0 && (info.w != first.w || info.h != first.h))
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: slice is %d x %d, expected %d x %d like %s", names[k],
                          (int)info.w, (int)info.h, (int)first.w, (int)first.h, names[0]);
        else if (k > 0 && (info.channels != first.channels || info.kind != first.kind || info.type != first.type))
            st = cog_fail(ctx, COG_ERR_FORMAT,
                          "%s: slice has %d channel(s) of %s samples, expected %d of %s like %s", names[k],
                          info.channels, cog_sample_type_name(info.type), first.channels,
                          cog_sample_type_name(first.type), names[0]);
    }
    if (st == COG_OK && first.channels >= 3 && (opt->nthreshold > 0 || opt->values))
        st = refuse_colour_thresholds(ctx, names[0], opt->values ? -first.channels : first.channels);
    size_t plane = (size_t)first.w * (size_t)first.h;
    bool colour = st == COG_OK && first.channels >= 3;
    /* Slices are read one at a time: a non-TIFF slice's buffer is one plane. */
    if (st == COG_OK)
        st = new_grid(ctx, input, first.w, first.h, (int64_t)n, colour ? COG_SAMPLE_I32 : storage_type(opt, &first),
                      colour ? 3 * plane * n : grey_extra(opt, &first, is_tiff_name(names[0])), &g);
    if (st == COG_OK && first.channels >= 3)
        rgb = cog_alloc_array(ctx, cog_labelgrid_voxels(g), 3, false, "colour pixels", &st);
    for (size_t k = 0; k < n && st == COG_OK; k++) {
        /* Each slice is checked against the first again as it is decoded. */
        st = image_info(ctx, names[k], &info);
        if (st == COG_OK && (info.w != first.w || info.h != first.h))
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: changed while being read", names[k]);
        if (st != COG_OK)
            break;
        if (rgb) {
            st = is_tiff_name(names[k]) ? cog_oiio_info(ctx, names[k], &info) : COG_OK;
            if (st == COG_OK)
                st = cog_oiio_read_rgb(ctx, names[k], &info, rgb + 3 * plane * k);
        } else {
            st = read_grey_pixels(ctx, names[k], &info, opt, is_tiff_name(names[k]), 1, g, plane * k);
        }
    }
    if (st == COG_OK) {
        if (rgb)
            st = colour_labels(ctx, input, opt, rgb, cog_labelgrid_voxels(g), g);
        else
            finish_grey(opt, &first, g);
    }
    free(rgb);
    free_names(names, n);
    if (st != COG_OK) {
        cog_labelgrid_free(g);
        return st;
    }
    apply_file_spacing(g, &first);
    *out = g;
    return COG_OK;
}

static size_t sample_bytes(cog_sample_type t)
{
    switch (t) {
    case COG_SAMPLE_U8:
    case COG_SAMPLE_I8: return 1;
    case COG_SAMPLE_U16:
    case COG_SAMPLE_I16: return 2;
    case COG_SAMPLE_U32:
    case COG_SAMPLE_I32: return 4;
    }
    return 1;
}

static cog_status read_raw(cog_context *ctx, const char *path, const cog_read_options *opt, cog_labelgrid **out)
{
    const int32_t *d = opt->raw_dims;
    struct stat sb;
    if (stat(path, &sb) != 0)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno));
    if (!S_ISREG(sb.st_mode))
        return cog_fail(ctx, COG_ERR_IO, "%s: expected a raw volume file, found a directory or special file", path);
    size_t bs = sample_bytes(opt->raw_type), n, bytes, total;
    if (!cog_mul_size((size_t)d[0], (size_t)d[1], &n) || !cog_mul_size(n, (size_t)d[2], &n) ||
        !cog_mul_size(n, bs, &bytes) || !cog_add_size(bytes, opt->raw_header, &total))
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: %d x %d x %d samples overflow the address space", path,
                        (int)d[0], (int)d[1], (int)d[2]);
    if ((uint64_t)sb.st_size != (uint64_t)total)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected %zu bytes for %d x %d x %d %s samples after a %zu-byte header, found %lld",
                        path, total, (int)d[0], (int)d[1], (int)d[2], cog_sample_type_name(opt->raw_type),
                        opt->raw_header, (long long)sb.st_size);
    cog_labelgrid *g = NULL;
    cog_status st = new_grid(ctx, path, d[0], d[1], d[2], opt->raw_type, 0, &g);
    if (st != COG_OK)
        return st;
    enum { CHUNK = 1 << 16 };
    int32_t *vals = cog_alloc_array(ctx, CHUNK, sizeof *vals, false, "raw samples", &st);
    FILE *f = vals ? fopen(path, "rb") : NULL;
    if (!f) {
        cog_labelgrid_free(g);
        free(vals);
        return vals ? cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno)) : st;
    }
    if (opt->raw_header && fseek(f, (long)opt->raw_header, SEEK_SET) != 0)
        st = cog_fail(ctx, COG_ERR_IO, "%s: cannot skip the %zu-byte header", path, opt->raw_header);
    uint8_t buf[CHUNK * 4];
    for (size_t at = 0; st == COG_OK && at < n;) {
        size_t m = n - at < CHUNK ? n - at : CHUNK;
        if (fread(buf, bs, m, f) != m) {
            st = cog_fail(ctx, COG_ERR_IO, "%s: expected %zu bytes, the file ended early", path, total);
            break;
        }
        for (size_t i = 0; i < m; i++) {
            const uint8_t *s = buf + i * bs;
            uint32_t u = 0;
            for (size_t b = 0; b < bs; b++)
                u |= (uint32_t)s[opt->raw_big_endian ? bs - 1 - b : b] << (8 * b);
            int32_t v;
            switch (opt->raw_type) {
            case COG_SAMPLE_I8: v = (int8_t)u; break;
            case COG_SAMPLE_I16: v = (int16_t)u; break;
            case COG_SAMPLE_I32: v = (int32_t)u; break;
            case COG_SAMPLE_U32:
                if (u > INT32_MAX) {
                    st = cog_fail(ctx, COG_ERR_LIMIT, "%s: expected labels up to %d, found %u at sample %zu",
                                  path, INT32_MAX, (unsigned)u, at + i);
                    v = 0;
                    break;
                }
                v = (int32_t)u;
                break;
            default: v = (int32_t)u; break;
            }
            if (st != COG_OK)
                break;
            vals[i] = v;
        }
        if (st == COG_OK && !cog_labelgrid_store_run(g, at, m, vals))
            st = cog_fail(ctx, COG_ERR_INTERNAL, "%s: a label outside the range of its %s samples", path,
                          cog_sample_type_name(opt->raw_type));
        at += m;
    }
    fclose(f);
    free(vals);
    if (st != COG_OK) {
        cog_labelgrid_free(g);
        return st;
    }
    if (opt->nthreshold > 0)
        cog_threshold_grid(opt, g);
    *out = g;
    return COG_OK;
}

void cog_image_meta_free(cog_image_meta *m)
{
    if (m)
        cog_label_names_free(&m->names);
}

/* The names of a 3D Slicer segmentation's segments, keyed by the labels
 * they have in the grid. Slicer lets two segments share a name; the
 * second becomes "name_2" (said in the note), so that each keeps a group. */
static cog_status segment_names(cog_context *ctx, const char *path, const cog_nrrd_meta *sm, bool numbered,
                                cog_image_meta *meta)
{
    cog_status st = COG_OK;
    bool renamed = false;
    for (int32_t s = 0; s < sm->nsegment && st == COG_OK; s++) {
        const cog_nrrd_segment *seg = &sm->segment[s];
        if (!seg->name[0])
            continue;
        int32_t label = numbered ? s + 1 : seg->value;
        char name[COG_LABEL_NAME_MAX + 16], where[4200];
        snprintf(name, sizeof name, "%s", seg->name);
        for (int k = 2; k < 1000; k++) {
            bool taken = false;
            for (int32_t i = 0; i < meta->names.n; i++)
                taken |= meta->names.entry[i].label != label && strcmp(meta->names.entry[i].name, name) == 0;
            if (!taken)
                break;
            snprintf(name, sizeof name, "%.*s_%d", COG_LABEL_NAME_MAX - 4, seg->name, k);
            renamed = true;
        }
        snprintf(where, sizeof where, "%s Segment%d_Name", path, (int)s);
        st = cog_label_names_set(ctx, &meta->names, label, name, where);
    }
    if (st == COG_OK && renamed) {
        size_t k = strlen(meta->note);
        snprintf(meta->note + k, sizeof meta->note - k, "%ssegments that share a name got _2, _3, ... after it",
                 k ? "; " : "");
    }
    return st;
}

/* A NRRD volume, and what 3D Slicer writes beside the samples. */
static cog_status read_nrrd(cog_context *ctx, const char *input, const cog_read_options *opt, cog_labelgrid **g,
                            cog_image_meta *meta)
{
    cog_nrrd_meta sm;
    cog_status st = cog_nrrd_meta_read(ctx, input, &sm);
    if (st != COG_OK)
        return st;
    cog_nrrd_frame(sm.space, meta);
    int64_t layers = 1;
    cog_text_header th;
    if (sm.nsegment > 0)
        st = cog_nrrd_header_read_layers(ctx, input, &th, &layers);
    if (st == COG_OK && layers > 1 && opt->values)
        st = cog_fail(ctx, COG_ERR_FORMAT,
                      "%s: expected a scalar image (one value per voxel), found a 3D Slicer segmentation of %lld "
                      "layers", input, (long long)layers);
    if (st == COG_OK && layers > 1)
        st = cog_seg_layers_read(ctx, input, &th, layers, &sm, opt, g, meta->note, sizeof meta->note);
    else if (st == COG_OK)
        st = cog_vtk_read_volume(ctx, input, COG_MEDICAL_NRRD, opt, g);
    if (st == COG_OK) {
        bool numbered = false;
        for (int32_t s = 0; s < sm.nsegment && layers > 1; s++)
            for (int32_t t = 0; t < s; t++)
                numbered |= sm.segment[s].value == sm.segment[t].value;
        st = segment_names(ctx, input, &sm, numbered, meta);
    }
    cog_nrrd_meta_free(&sm);
    return st;
}

cog_status cog_read_labels(cog_context *ctx, const char *input, const cog_read_options *opt,
                           cog_labelgrid **out)
{
    cog_image_meta meta;
    cog_status st = cog_read_labels_meta(ctx, input, opt, out, &meta);
    cog_image_meta_free(&meta);
    return st;
}

cog_status cog_read_labels_meta(cog_context *ctx, const char *input, const cog_read_options *opt,
                                cog_labelgrid **out, cog_image_meta *meta)
{
    *out = NULL;
    memset(meta, 0, sizeof *meta);
    cog_read_options defaults;
    if (!opt) {
        cog_read_options_init(&defaults);
        opt = &defaults;
    }
    if (ctx)
        ctx->message[0] = 0;
    cog_labelgrid *g = NULL;
    cog_status st;
    cog_status st0 = cog_thresholds_check(ctx, input, opt);
    if (st0 != COG_OK)
        return st0;
    bool raw = opt->raw_dims[0] != 0 || opt->raw_dims[1] != 0 || opt->raw_dims[2] != 0;
    cog_medical_format vfmt = COG_MEDICAL_NIFTI;
    struct stat sb;
    bool exists = stat(input, &sb) == 0;
    snprintf(meta->frame_source, sizeof meta->frame_source, "images and slice stacks carry no world frame");
    if (raw) {
        if (opt->raw_dims[0] <= 0 || opt->raw_dims[1] <= 0 || opt->raw_dims[2] <= 0)
            return cog_fail(ctx, COG_ERR_ARG, "%s: expected positive raw dimensions, found %d x %d x %d", input,
                            (int)opt->raw_dims[0], (int)opt->raw_dims[1], (int)opt->raw_dims[2]);
        snprintf(meta->frame_source, sizeof meta->frame_source, "raw samples carry no world frame");
        st = read_raw(ctx, input, opt, &g);
    } else if (exists && S_ISDIR(sb.st_mode)) {
        st = read_slices(ctx, input, true, opt, &g);
    } else if (!exists && strpbrk(input, "*?[")) {
        st = read_slices(ctx, input, false, opt, &g);
    } else if (!exists) {
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", input, strerror(ENOENT));
    } else if (strcasecmp(extension(input), "raw") == 0) {
        return cog_fail(ctx, COG_ERR_ARG,
                        "%s: a raw volume needs its dimensions and sample type (--dims NX,NY,NZ --type T)", input);
    } else if (volume_format(input, &vfmt) == 1 && vfmt == COG_MEDICAL_NRRD) {
        st = read_nrrd(ctx, input, opt, &g, meta);
    } else if (volume_format(input, &vfmt) == 1) {
        st = vfmt == COG_MEDICAL_NIFTI ? cog_nifti_header_check(ctx, input) : COG_OK;
        if (st == COG_OK)
            st = cog_vtk_read_volume(ctx, input, vfmt, opt, &g);
        if (st == COG_OK && vfmt == COG_MEDICAL_NIFTI) {
            cog_nifti_frame(input, meta);
        } else if (st == COG_OK) {
            snprintf(meta->frame, sizeof meta->frame, "LPS");
            snprintf(meta->frame_source, sizeof meta->frame_source, "MetaImage (ITK's world is LPS)");
        }
    } else if (volume_format(input, &vfmt) == 2) {
        snprintf(meta->frame_source, sizeof meta->frame_source, "INR volumes carry no world frame");
        st = cog_inr_read(ctx, input, opt, &g);
    } else if (is_tiff_name(input)) {
        snprintf(meta->frame_source, sizeof meta->frame_source, "TIFF stacks carry no world frame");
        st = read_tiff_stack(ctx, input, opt, &g);
    } else {
        st = read_single_image(ctx, input, opt, &g);
    }
    if (st == COG_OK && opt->palette_path)
        st = cog_label_names_read(ctx, opt->palette_path, &meta->names);
    if (st != COG_OK) {
        cog_labelgrid_free(g);
        return st;
    }
    if (opt->have_spacing)
        memcpy(g->spacing, opt->spacing, sizeof g->spacing);
    if (opt->have_origin)
        memcpy(g->origin, opt->origin, sizeof g->origin);
    if (g->nz == 1 && !opt->have_spacing)
        g->spacing[2] = 1.0;
    st = cog_labelgrid_check(ctx, g);
    if (st != COG_OK)
        st = prefix_message(ctx, st, input);
    if (st == COG_OK && !opt->skip_analysis && (st = cog_labelgrid_analyze(ctx, g)) != COG_OK)
        st = prefix_message(ctx, st, input);
    if (st != COG_OK) {
        cog_labelgrid_free(g);
        return st;
    }
    *out = g;
    return COG_OK;
}

/* ---- scalar images -------------------------------------------------------- */

cog_status cog_read_values(cog_context *ctx, const char *input, const cog_read_options *opt, cog_scalar_grid *out,
                           cog_image_meta *meta)
{
    memset(out, 0, sizeof *out);
    cog_read_options o;
    if (opt)
        o = *opt;
    else
        cog_read_options_init(&o);
    o.nthreshold = 0;
    o.palette_path = NULL;
    o.skip_analysis = 1;
    double *values = NULL;
    o.values = &values;
    cog_labelgrid *g = NULL;
    cog_status st = cog_read_labels_meta(ctx, input, &o, &g, meta);
    if (st != COG_OK) {
        free(values);
        return st;
    }
    size_t n = cog_labelgrid_voxels(g);
    if (!values) {
        /* Integer samples were read as labels (exactly): they become values here. */
        values = cog_alloc_array(ctx, n, sizeof *values, false, "scalar image", &st);
        enum { RUN = 4096 };
        int32_t run[RUN];
        for (size_t at = 0; values && at < n; at += RUN) {
            size_t m = n - at < RUN ? n - at : RUN;
            cog_labelgrid_get_run(g, at, m, run);
            for (size_t i = 0; i < m; i++)
                values[at + i] = run[i];
        }
        if (!values)
            st = prefix_message(ctx, st, input);
    }
    for (size_t i = 0; st == COG_OK && i < n; i++)
        if (!isfinite(values[i]))
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected finite values, found %g at sample %zu", input, values[i], i);
    if (st != COG_OK) {
        free(values);
        cog_labelgrid_free(g);
        return st;
    }
    out->nx = g->nx;
    out->ny = g->ny;
    out->nz = g->nz;
    memcpy(out->spacing, g->spacing, sizeof out->spacing);
    memcpy(out->origin, g->origin, sizeof out->origin);
    out->value = values;
    cog_labelgrid_free(g);
    return COG_OK;
}
