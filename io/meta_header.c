/*
 * meta_header.c: the text headers of MetaImage (.mha, .mhd: "Key = Value"
 * lines ending with ElementDataFile) and NRRD (.nrrd, .nhdr: "NRRD000N",
 * then "field: value" lines up to a blank line or the end of a detached
 * header), read and checked before VTK decodes any sample. The header
 * alone tells the dimensions, sample type, channels, spacing, origin and
 * axis directions, so a bad file fails here with one sentence and never
 * reaches VTK; the sizes it gives let a truncated file be caught before
 * pixels are allocated.
 */
#include "io_private.h"
#include "util_private.h"

#include <ctype.h>
#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>
#include <zlib.h>

enum { MAX_HEADER = 1 << 16, MAX_LINE = 8192 };

typedef struct line_reader {
    FILE *f;
    long long offset;   /* bytes consumed so far */
    char line[MAX_LINE];
    bool binary;        /* the line held a NUL or other control bytes */
} line_reader;

/* Reads one line without its end-of-line; false at the end of the file. */
static bool next_line(line_reader *r)
{
    size_t n = 0;
    int c;
    r->binary = false;
    bool any = false;
    while ((c = fgetc(r->f)) != EOF) {
        any = true;
        r->offset++;
        if (c == '\n')
            break;
        if (c == 0 || (c < 0x20 && c != '\t' && c != '\r'))
            r->binary = true;
        if (n + 1 < sizeof r->line)
            r->line[n++] = (char)c;
    }
    while (n > 0 && (r->line[n - 1] == '\r' || r->line[n - 1] == ' ' || r->line[n - 1] == '\t'))
        n--;
    r->line[n] = 0;
    return any;
}

static char *skip_space(char *s)
{
    while (*s == ' ' || *s == '\t')
        s++;
    return s;
}

/* Up to max numbers separated by spaces, commas or parentheses. */
/* A field of plain numbers (dimension, sizes): no parentheses or commas,
 * which parse_numbers skips but VTK's reader does not (it then reads a
 * dimension of 0 and faults). */
static bool plain_numbers(const char *s)
{
    return !strpbrk(s, "(),");
}

static int parse_numbers(const char *s, double *v, int max, bool *clean)
{
    int k = 0;
    *clean = true;
    const char *p = s;
    for (;;) {
        while (*p == ' ' || *p == '\t' || *p == ',' || *p == '(' || *p == ')')
            p++;
        if (!*p)
            break;
        char *end;
        errno = 0;
        double x = strtod(p, &end);
        if (end == p || errno == ERANGE) {
            *clean = false;
            break;
        }
        if (k < max)
            v[k] = x;
        k++;
        p = end;
    }
    return k;
}

/* A header number as an integer, or `bad` unless it is a whole number
 * in range (a cast of anything else would be undefined). */
static int whole_int(double x, int bad)
{
    return x == floor(x) && x >= -1e9 && x <= 1e9 ? (int)x : bad;
}

static long long whole_ll(double x, long long bad)
{
    return x == floor(x) && x >= -9e18 && x <= 9e18 ? (long long)x : bad;
}

static void set_data_path(cog_text_header *h, const char *header_path, const char *name)
{
    if (name[0] == '/') {
        snprintf(h->data_path, sizeof h->data_path, "%s", name);
        return;
    }
    const char *slash = strrchr(header_path, '/');
    int dir = slash ? (int)(slash - header_path + 1) : 0;
    snprintf(h->data_path, sizeof h->data_path, "%.*s%s", dir, header_path, name);
}

/* Compressed samples are inflated here once, into nothing, before VTK
 * sees them: a corrupt stream (VTK 9.1's MetaImage reader loops forever
 * on some) or one that holds too few samples is refused with a sentence.
 * windowBits 15 + 32 takes zlib and gzip streams alike; `limit` bytes of
 * compressed data at most (-1: to the end of the file). */
static cog_status check_deflate(cog_context *ctx, const char *path, const cog_text_header *h, long long limit,
                                int64_t layers)
{
    FILE *f = fopen(h->data_path, "rb");
    if (!f)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open its data file %s: %s", path, h->data_path, strerror(errno));
    long long off = h->data_offset < 0 ? 0 : h->data_offset;
    if (fseek(f, (long)off, SEEK_SET) != 0) {
        fclose(f);
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected compressed samples at byte %lld, found the end of the file",
                        path, off);
    }
    z_stream z;
    memset(&z, 0, sizeof z);
    if (inflateInit2(&z, 15 + 32) != Z_OK) {
        fclose(f);
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot start zlib", path);
    }
    enum { CHUNK = 1 << 16 };
    unsigned char in[CHUNK], out[CHUNK];
    size_t want = cog_volume_bytes(&h->vol) * (size_t)layers, got = 0;
    long long left = limit < 0 ? -1 : limit;
    int r = Z_OK;
    while (r != Z_STREAM_END && got < want) {
        if (z.avail_in == 0) {
            size_t n = left >= 0 && left < CHUNK ? (size_t)left : CHUNK;
            n = n ? fread(in, 1, n, f) : 0;
            if (n == 0)
                break;
            if (left >= 0)
                left -= (long long)n;
            z.next_in = in;
            z.avail_in = (unsigned)n;
        }
        z.next_out = out;
        z.avail_out = CHUNK;
        r = inflate(&z, Z_NO_FLUSH);
        got += CHUNK - z.avail_out;
        if (r != Z_OK && r != Z_STREAM_END)
            break;
    }
    const char *why = z.msg ? z.msg : "data error";
    cog_status st = COG_OK;
    if (r != Z_OK && r != Z_STREAM_END && got < want)
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected zlib-compressed samples, found corrupt data (%s)", path, why);
    else if (got < want)
        st = cog_fail(ctx, COG_ERR_FORMAT,
                      "%s: expected %zu bytes of samples, found compressed data that holds %zu (truncated file)", path,
                      want, got);
    inflateEnd(&z);
    fclose(f);
    return st;
}

/* A detached or attached data file must hold every sample (of every one
 * of `layers` values per voxel). */
static cog_status check_data_size(cog_context *ctx, const char *path, const cog_text_header *h,
                                  long long compressed_size, int64_t layers)
{
    struct stat sb;
    if (stat(h->data_path, &sb) != 0)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open its data file %s: %s", path, h->data_path, strerror(errno));
    long long off = h->data_offset < 0 ? 0 : h->data_offset;
    if (h->compressed) {
        cog_status st = cog_volume_fits(ctx, path, &h->vol, (long long)sb.st_size - off, COG_ENCODING_DEFLATE);
        return st == COG_OK ? check_deflate(ctx, path, h, compressed_size, layers) : st;
    }
    if (h->ascii)
        return cog_volume_fits(ctx, path, &h->vol, (long long)sb.st_size - off, COG_ENCODING_TEXT);
    size_t bytes = cog_volume_bytes(&h->vol) * (size_t)layers;
    if ((uint64_t)sb.st_size < (uint64_t)off + bytes)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %zu bytes of samples%s, found %lld (truncated file)", path,
                        bytes, h->data_offset > 0 ? " after the header" : "", (long long)sb.st_size - off);
    return COG_OK;
}

static cog_status open_text(cog_context *ctx, const char *path, const char *what, line_reader *r)
{
    struct stat sb;
    if (stat(path, &sb) != 0)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno));
    if (!S_ISREG(sb.st_mode))
        return cog_fail(ctx, COG_ERR_IO, "%s: expected a %s file, found a directory or special file", path, what);
    if (sb.st_size == 0)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a %s file, found an empty file", path, what);
    r->f = fopen(path, "rb");
    r->offset = 0;
    if (!r->f)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno));
    return COG_OK;
}

/* ---- MetaImage ------------------------------------------------------------ */

static bool meta_true(const char *v)
{
    return strcasecmp(v, "true") == 0 || strcmp(v, "1") == 0;
}

cog_status cog_meta_header_read(cog_context *ctx, const char *path, cog_text_header *h)
{
    memset(h, 0, sizeof *h);
    cog_volume_header_init(&h->vol);
    h->data_offset = -1;
    line_reader r;
    cog_status st = open_text(ctx, path, "MetaImage", &r);
    if (st != COG_OK)
        return st;
    int ndims = 0, channels = 1, nsize = 0;
    double size[4] = {1, 1, 1, 1}, spacing[3] = {0}, element_size[3] = {0};
    bool have_spacing = false, have_size = false, have_type = false, have_file = false;
    long long header_size = 0, compressed_size = -1;
    int lines = 0;
    while (st == COG_OK && r.offset < MAX_HEADER && next_line(&r)) {
        lines++;
        if (r.binary || (lines == 1 && !strchr(r.line, '='))) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a MetaImage header of \"Key = Value\" lines, found %s",
                          path, r.binary ? "binary data" : "other text");
            break;
        }
        if (!r.line[0])
            continue;
        char *eq = strchr(r.line, '=');
        if (!eq) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: header line %d: expected \"Key = Value\", found \"%.40s\"", path,
                          lines, r.line);
            break;
        }
        char *key_end = eq;
        while (key_end > r.line && (key_end[-1] == ' ' || key_end[-1] == '\t'))
            key_end--;
        *key_end = 0;
        const char *key = skip_space(r.line);
        char *val = skip_space(eq + 1);
        double v[16];
        bool clean;
        int k;
        if (strcasecmp(key, "ObjectType") == 0) {
            if (strcasecmp(val, "Image") != 0)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected ObjectType = Image, found %.40s", path, val);
        } else if (strcasecmp(key, "NDims") == 0) {
            k = parse_numbers(val, v, 1, &clean);
            ndims = k == 1 && clean ? whole_int(v[0], -1) : -1;
            if (ndims != 2 && ndims != 3)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected NDims = 2 or 3, found %.40s", path, val);
        } else if (strcasecmp(key, "DimSize") == 0) {
            nsize = parse_numbers(val, size, 4, &clean);
            have_size = clean && nsize >= 2 && nsize <= 3;
            for (int d = 0; d < nsize && d < 4; d++)
                have_size = have_size && size[d] == floor(size[d]) && size[d] >= -9.2e18 && size[d] <= 9.2e18;
            if (!have_size)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected DimSize = NX NY [NZ] (integers), found %.60s", path,
                              val);
        } else if (strcasecmp(key, "ElementSpacing") == 0 || strcasecmp(key, "ElementSize") == 0) {
            double *dst = strcasecmp(key, "ElementSpacing") == 0 ? spacing : element_size;
            k = parse_numbers(val, v, 3, &clean);
            if (!clean || k < 2 || k > 3)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %s = SX SY [SZ], found %.60s", path, key, val);
            for (int d = 0; d < k && d < 3; d++)
                dst[d] = v[d];
            if (dst == spacing)
                have_spacing = true;
        } else if (strcasecmp(key, "Offset") == 0 || strcasecmp(key, "Origin") == 0 ||
                   strcasecmp(key, "Position") == 0) {
            k = parse_numbers(val, v, 3, &clean);
            if (!clean || k < 2 || k > 3)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %s = X Y [Z], found %.60s", path, key, val);
            for (int d = 0; d < k && d < 3; d++)
                h->vol.origin[d] = v[d];
        } else if (strcasecmp(key, "TransformMatrix") == 0 || strcasecmp(key, "Rotation") == 0 ||
                   strcasecmp(key, "Orientation") == 0) {
            /* Row d of the listing is the direction of voxel axis d (MetaIO). */
            k = parse_numbers(val, v, 9, &clean);
            if (!clean || (k != 4 && k != 9))
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %s with 4 or 9 numbers, found %.60s", path, key, val);
            int m = k == 4 ? 2 : 3;
            memset(h->vol.axis, 0, sizeof h->vol.axis);
            h->vol.axis[2][2] = 1;
            for (int a = 0; a < m; a++)
                for (int c = 0; c < m; c++)
                    h->vol.axis[a][c] = v[a * m + c];
        } else if (strcasecmp(key, "ElementType") == 0) {
            static const struct { const char *name; cog_value_type t; } types[] = {
                {"MET_UCHAR", COG_VALUE_U8}, {"MET_CHAR", COG_VALUE_I8},     {"MET_USHORT", COG_VALUE_U16},
                {"MET_SHORT", COG_VALUE_I16}, {"MET_UINT", COG_VALUE_U32},   {"MET_INT", COG_VALUE_I32},
                {"MET_FLOAT", COG_VALUE_F32}, {"MET_DOUBLE", COG_VALUE_F64}};
            have_type = false;
            for (size_t t = 0; t < sizeof types / sizeof types[0]; t++)
                if (strcmp(val, types[t].name) == 0) {
                    h->vol.type = types[t].t;
                    have_type = true;
                }
            if (!have_type)
                st = cog_fail(ctx, COG_ERR_FORMAT,
                              "%s: expected ElementType MET_UCHAR, MET_CHAR, MET_USHORT, MET_SHORT, MET_UINT, MET_INT, "
                              "MET_FLOAT or MET_DOUBLE, found %.40s",
                              path, val);
        } else if (strcasecmp(key, "ElementNumberOfChannels") == 0) {
            k = parse_numbers(val, v, 1, &clean);
            channels = k == 1 && clean ? whole_int(v[0], -1) : -1;
            if (channels != 1)
                st = cog_fail(ctx, COG_ERR_FORMAT,
                              "%s: expected one value per voxel (a label or intensity image), found "
                              "ElementNumberOfChannels = %.20s",
                              path, val);
        } else if (strcasecmp(key, "BinaryDataByteOrderMSB") == 0 || strcasecmp(key, "ElementByteOrderMSB") == 0) {
            h->vol.big_endian = meta_true(val);
        } else if (strcasecmp(key, "CompressedDataSize") == 0) {
            /* VTK inflates this many bytes: so does the check. */
            k = parse_numbers(val, v, 1, &clean);
            compressed_size = k == 1 && clean && v[0] >= 0 ? whole_ll(v[0], -2) : -2;
            if (compressed_size < -1)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected CompressedDataSize = N (bytes), found %.40s", path,
                              val);
        } else if (strcasecmp(key, "CompressedData") == 0) {
            h->compressed = meta_true(val);
        } else if (strcasecmp(key, "HeaderSize") == 0) {
            k = parse_numbers(val, v, 1, &clean);
            header_size = k == 1 && clean ? whole_ll(v[0], -2) : -2;
            if (header_size < -1)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected HeaderSize = N (bytes, or -1), found %.40s", path, val);
        } else if (strcasecmp(key, "ElementDataFile") == 0) {
            have_file = true;
            if (strcasecmp(val, "LOCAL") == 0) {
                snprintf(h->data_path, sizeof h->data_path, "%s", path);
                h->data_offset = r.offset;
            } else if (strcasecmp(val, "LIST") == 0 || strchr(val, '%') || strchr(val, ' ')) {
                st = cog_fail(ctx, COG_ERR_FORMAT,
                              "%s: expected one data file (ElementDataFile = LOCAL or a name), found a list of "
                              "slices \"%.40s\"",
                              path, val);
            } else if (!val[0]) {
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a name after ElementDataFile, found none", path);
            } else {
                set_data_path(h, path, val);
                h->data_offset = header_size;
            }
            break;
        }
    }
    fclose(r.f);
    if (st != COG_OK)
        return st;
    if (!have_file)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected a MetaImage header ending with ElementDataFile, found %s", path,
                        r.offset >= MAX_HEADER ? "none within 64 KiB" : "the end of the file");
    if (!have_size || !have_type)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected DimSize and ElementType in the MetaImage header, found %s",
                        path, have_size ? "no ElementType" : "no DimSize");
    if (ndims > 0 && nsize != ndims)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %d sizes in DimSize (NDims), found %d", path, ndims, nsize);
    if (ndims == 0)
        ndims = nsize;
    /* ElementSpacing is the grid step; ElementSize (the voxel's extent) stands in without it. */
    for (int d = 0; d < 3; d++) {
        h->vol.n[d] = d < nsize ? (int64_t)size[d] : 1;
        if (d < ndims)
            h->vol.spacing[d] = have_spacing ? spacing[d] : element_size[d] != 0 ? element_size[d] : 1.0;
    }
    st = cog_volume_check(ctx, path, &h->vol);
    if (st != COG_OK)
        return st;
    if (h->data_offset == -1 && !h->compressed) {
        /* HeaderSize = -1: the samples are the last bytes of the data file. */
        struct stat sb;
        if (stat(h->data_path, &sb) == 0 && (uint64_t)sb.st_size >= cog_volume_bytes(&h->vol))
            h->data_offset = (long long)sb.st_size - (long long)cog_volume_bytes(&h->vol);
    }
    return check_data_size(ctx, path, h, compressed_size, 1);
}

/* ---- NRRD ----------------------------------------------------------------- */

static bool nrrd_type(const char *v, cog_value_type *t)
{
    static const struct { const char *name; cog_value_type t; } types[] = {
        {"uchar", COG_VALUE_U8},         {"unsigned char", COG_VALUE_U8},   {"uint8", COG_VALUE_U8},
        {"uint8_t", COG_VALUE_U8},       {"signed char", COG_VALUE_I8},     {"int8", COG_VALUE_I8},
        {"int8_t", COG_VALUE_I8},        {"short", COG_VALUE_I16},          {"short int", COG_VALUE_I16},
        {"signed short", COG_VALUE_I16}, {"signed short int", COG_VALUE_I16}, {"int16", COG_VALUE_I16},
        {"int16_t", COG_VALUE_I16},      {"ushort", COG_VALUE_U16},         {"unsigned short", COG_VALUE_U16},
        {"unsigned short int", COG_VALUE_U16}, {"uint16", COG_VALUE_U16},   {"uint16_t", COG_VALUE_U16},
        {"int", COG_VALUE_I32},          {"signed int", COG_VALUE_I32},     {"int32", COG_VALUE_I32},
        {"int32_t", COG_VALUE_I32},      {"uint", COG_VALUE_U32},           {"unsigned int", COG_VALUE_U32},
        {"uint32", COG_VALUE_U32},       {"uint32_t", COG_VALUE_U32},       {"float", COG_VALUE_F32},
        {"double", COG_VALUE_F64}};
    for (size_t i = 0; i < sizeof types / sizeof types[0]; i++)
        if (strcmp(v, types[i].name) == 0) {
            *t = types[i].t;
            return true;
        }
    return false;
}

/* "(x,y,z) (x,y,z) none ..." into vectors; returns the count, -1 on error. */
static int parse_vectors(const char *s, double v[4][3], bool none[4])
{
    int k = 0;
    const char *p = s;
    for (;;) {
        while (*p == ' ' || *p == '\t')
            p++;
        if (!*p)
            return k;
        if (k >= 4)
            return -1;
        if (strncmp(p, "none", 4) == 0) {
            none[k] = true;
            k++;
            p += 4;
            continue;
        }
        if (*p != '(')
            return -1;
        const char *close = strchr(p, ')');
        if (!close)
            return -1;
        char buf[256];
        size_t len = (size_t)(close - p - 1);
        if (len >= sizeof buf)
            return -1;
        memcpy(buf, p + 1, len);
        buf[len] = 0;
        bool clean;
        double w[3] = {0, 0, 0};
        int c = parse_numbers(buf, w, 3, &clean);
        if (!clean || c < 2 || c > 3)
            return -1;
        memcpy(v[k], w, sizeof w);
        none[k] = false;
        k++;
        p = close + 1;
    }
}

/* layers NULL: a leading non-spatial axis must hold one value; else its
 * size (1 without one) goes to *layers (a 3D Slicer segmentation's). */
static cog_status nrrd_header(cog_context *ctx, const char *path, cog_text_header *h, int64_t *layers)
{
    memset(h, 0, sizeof *h);
    cog_volume_header_init(&h->vol);
    h->data_offset = -1;
    line_reader r;
    cog_status st = open_text(ctx, path, "NRRD", &r);
    if (st != COG_OK)
        return st;
    /* A NUL or other control byte in the header ends VTK's copy of it
     * early, and its reader then loops forever: the first line too. */
    if (!next_line(&r) || r.binary || strncmp(r.line, "NRRD000", 7) != 0 || !isdigit((unsigned char)r.line[7])) {
        fclose(r.f);
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a NRRD file starting with \"NRRD000N\", found other data",
                        path);
    }
    int dim = 0, nsizes = 0, nspacing = 0, ndir = -1;
    /* VTK 9.1's reader sizes its axis list by the last "dimension",
     * "space dimension" or "space" (3) before "sizes" and reads missing
     * sizes as 0 (it then faults): that count must be the sizes'. */
    int vtk_dim = 0;
    double sizes[4] = {1, 1, 1, 1}, spacing[4] = {0}, dir[4][3] = {{0}};
    bool dir_none[4] = {false};
    bool have_type = false, have_encoding = false, detached = false, ended = false, first_kind_spatial = true;
    long long byte_skip = 0, line_skip = 0;
    int lines = 1;
    while (st == COG_OK && r.offset < MAX_HEADER && next_line(&r)) {
        lines++;
        if (!r.line[0]) {
            ended = true;
            break;
        }
        if (r.binary) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: header line %d: expected text, found binary data", path, lines);
            break;
        }
        if (r.line[0] == '#' || strstr(r.line, ":="))
            continue;
        char *colon = strstr(r.line, ": ");
        if (!colon) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: header line %d: expected \"field: value\", found \"%.40s\"", path,
                          lines, r.line);
            break;
        }
        *colon = 0;
        const char *key = r.line;
        char *val = skip_space(colon + 2);
        double v[8];
        bool clean;
        int k;
        if (strcmp(key, "type") == 0) {
            have_type = nrrd_type(val, &h->vol.type);
            if (!have_type)
                st = cog_fail(ctx, COG_ERR_FORMAT,
                              "%s: expected an 8/16/32-bit integer, float or double sample type, found \"type: %.40s\"",
                              path, val);
        } else if (strcmp(key, "dimension") == 0) {
            k = parse_numbers(val, v, 1, &clean);
            dim = k == 1 && clean && plain_numbers(val) ? whole_int(v[0], -1) : -1;
            vtk_dim = dim;
            if (dim < 1 || dim > 4)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected dimension 2 or 3, found %.20s", path, val);
        } else if (strcmp(key, "space dimension") == 0 || strcmp(key, "space") == 0) {
            k = strcmp(key, "space") == 0 ? 1 : parse_numbers(val, v, 1, &clean);
            vtk_dim = strcmp(key, "space") == 0 ? 3 : k == 1 && clean && plain_numbers(val) ? whole_int(v[0], -1) : -1;
            if (vtk_dim < 2 || vtk_dim > 3)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected space dimension 2 or 3, found \"%.20s\"", path, val);
        } else if (strcmp(key, "sizes") == 0) {
            nsizes = parse_numbers(val, sizes, 4, &clean);
            clean = clean && plain_numbers(val);
            /* One more size than the space has: a leading non-spatial axis
             * (the layers of a 3D Slicer segmentation), judged below. Only
             * in 3D space: VTK's reader faults on a 2D space with three
             * sizes. */
            if (vtk_dim != nsizes && !(nsizes == 4 && dim == 4 && vtk_dim == 3) && clean && nsizes >= 1)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %d sizes (the %s above them), found \"sizes: %.60s\"",
                              path, vtk_dim, vtk_dim == dim ? "dimension" : "space dimension", val);
            bool ok = clean && nsizes >= 1 && nsizes <= 4;
            for (int d = 0; d < nsizes && d < 4; d++)
                ok = ok && sizes[d] == floor(sizes[d]) && fabs(sizes[d]) <= 9.2e18;
            if (!ok)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected integer sizes, found \"sizes: %.60s\"", path, val);
        } else if (strcmp(key, "spacings") == 0) {
            /* "nan" marks a non-spatial axis. */
            char *p = val;
            nspacing = 0;
            while (*p && nspacing < 4) {
                char *end;
                spacing[nspacing] = strtod(p, &end);
                if (end == p)
                    break;
                nspacing++;
                p = skip_space(end);
            }
        } else if (strcmp(key, "space directions") == 0) {
            ndir = parse_vectors(val, dir, dir_none);
            if (ndir < 0)
                st = cog_fail(ctx, COG_ERR_FORMAT,
                              "%s: expected \"space directions: (x,y,z) ...\" or none, found \"%.60s\"", path, val);
        } else if (strcmp(key, "space origin") == 0) {
            k = parse_numbers(val, v, 3, &clean);
            if (!clean || k < 2 || k > 3)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected \"space origin: (x,y,z)\", found \"%.60s\"", path, val);
            for (int d = 0; d < k && d < 3; d++)
                h->vol.origin[d] = v[d];
        } else if (strcmp(key, "encoding") == 0) {
            have_encoding = true;
            if (strcmp(val, "raw") == 0)
                ;
            else if (strcmp(val, "gzip") == 0 || strcmp(val, "gz") == 0)
                h->compressed = 1;
            else if (strcmp(val, "ascii") == 0 || strcmp(val, "text") == 0 || strcmp(val, "txt") == 0)
                h->ascii = 1;
            else
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected raw, gzip or ascii encoding, found \"%.40s\"", path, val);
        } else if (strcmp(key, "endian") == 0) {
            h->vol.big_endian = strcmp(val, "big") == 0;
        } else if (strcmp(key, "data file") == 0 || strcmp(key, "datafile") == 0) {
            if (strncmp(val, "LIST", 4) == 0 || strchr(val, '%') || strchr(val, ' '))
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected one data file, found a list \"%.40s\"", path, val);
            else
                set_data_path(h, path, val);
            detached = true;
        } else if (strcmp(key, "byte skip") == 0) {
            k = parse_numbers(val, v, 1, &clean);
            byte_skip = k == 1 && clean ? whole_ll(v[0], -2) : -2;
            if (byte_skip < -1)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected \"byte skip: N\", found \"%.20s\"", path, val);
        } else if (strcmp(key, "line skip") == 0) {
            k = parse_numbers(val, v, 1, &clean);
            line_skip = k == 1 && clean ? whole_ll(v[0], -1) : -1;
            if (line_skip < 0)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected \"line skip: N\", found \"%.20s\"", path, val);
        } else if (strcmp(key, "kinds") == 0) {
            /* Only the first axis may be non-spatial (vector, colour, list). */
            char *w = val;
            size_t len = strcspn(w, " \t");
            first_kind_spatial = (len == 6 && strncmp(w, "domain", 6) == 0) || (len == 5 && strncmp(w, "space", 5) == 0) ||
                                 (len == 4 && strncmp(w, "time", 4) == 0) || (len == 3 && strncmp(w, "???", 3) == 0);
        } else if (strcmp(key, "space units") == 0 || strcmp(key, "units") == 0) {
            const char *q = strchr(val, '"');
            if (q) {
                const char *e = strchr(q + 1, '"');
                if (e && e - q - 1 < (long)sizeof h->vol.unit)
                    snprintf(h->vol.unit, sizeof h->vol.unit, "%.*s", (int)(e - q - 1), q + 1);
            }
        }
    }
    long long header_end = r.offset;
    fclose(r.f);
    if (st != COG_OK)
        return st;
    if (!have_type || dim == 0 || nsizes == 0 || !have_encoding)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected the NRRD fields type, dimension, sizes and encoding, found no %s",
                        path, !have_type ? "type" : dim == 0 ? "dimension" : nsizes == 0 ? "sizes" : "encoding");
    if (nsizes != dim)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %d sizes (the dimension), found %d", path, dim, nsizes);
    if (!detached && !ended)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a blank line ending the header before the samples, found %s",
                        path, r.offset >= MAX_HEADER ? "none within 64 KiB" : "the end of the file");
    if (!detached)
        snprintf(h->data_path, sizeof h->data_path, "%s", path);
    /* A leading non-spatial axis (vector, RGB) must hold a single value. */
    int first = 0;
    if (dim == 4 || !first_kind_spatial || (ndir > 0 && ndir == dim && dir_none[0])) {
        if (sizes[0] != 1 && !(layers && sizes[0] >= 1 && sizes[0] <= 65536))
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: expected one value per voxel (a label or intensity image), found %.0f per voxel", path,
                            sizes[0]);
        first = 1;
    }
    if (dim - first > 3 || dim - first < 1)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected 2 or 3 spatial axes, found %d", path, dim - first);
    if (layers)
        *layers = first ? (int64_t)sizes[0] : 1;
    for (int d = first; d < dim; d++) {
        int a = d - first;
        h->vol.n[a] = (int64_t)sizes[d];
        if (ndir > 0) {
            if (ndir != dim || dir_none[d])
                return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a space direction for each of the %d axes", path, dim);
            double len = sqrt(dir[d][0] * dir[d][0] + dir[d][1] * dir[d][1] + dir[d][2] * dir[d][2]);
            h->vol.spacing[a] = len;
            for (int c = 0; c < 3; c++)
                h->vol.axis[a][c] = len > 0 ? dir[d][c] / len : 0;
            if (!(len > 0))
                h->vol.axis[a][a] = 1;
        } else if (d < nspacing) {
            h->vol.spacing[a] = spacing[d];
        }
    }
    /* VTK 9.1 takes a first axis of up to 9 samples for the components of
     * a vector; in 3D the samples still come back as they are (vtk_reader),
     * in 2D its reader faults on what is left. */
    if (dim - first == 2 && h->vol.n[0] <= 9)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected a 2D NRRD image more than 9 samples wide, found %lld (VTK's reader takes such "
                        "an axis for the components of a vector); save it as 3D with one slice, or as NIfTI",
                        path, (long long)h->vol.n[0]);
    st = cog_volume_check(ctx, path, &h->vol);
    if (st != COG_OK)
        return st;
    if (line_skip > 0 && !h->compressed)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected no line skip, found %lld", path, line_skip);
    if (byte_skip == -1) {
        struct stat sb;
        size_t bytes = cog_volume_bytes(&h->vol) * (size_t)(layers ? *layers : 1);
        if (!h->compressed && stat(h->data_path, &sb) == 0 && (uint64_t)sb.st_size >= bytes)
            h->data_offset = (long long)sb.st_size - (long long)bytes;
    } else {
        h->data_offset = (detached ? 0 : header_end) + byte_skip;
    }
    return check_data_size(ctx, path, h, -1, layers ? *layers : 1);
}

cog_status cog_nrrd_header_read(cog_context *ctx, const char *path, cog_text_header *h)
{
    return nrrd_header(ctx, path, h, NULL);
}

cog_status cog_nrrd_header_read_layers(cog_context *ctx, const char *path, cog_text_header *h, int64_t *layers)
{
    return nrrd_header(ctx, path, h, layers);
}
