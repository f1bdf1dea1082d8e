/*
 * inr_reader.c: INR volumes (Inrimage 4, the format CGAL's Mesh_3 and
 * ImageIO read), plain or gzip-compressed (.inr.gz) through zlib.
 *
 * The header is text in blocks of 256 bytes: "#INRIMAGE-4#{" on the first
 * line, then KEY=VALUE lines (XDIM, YDIM, ZDIM, VDIM, TYPE = unsigned fixed
 * | signed fixed | float, PIXSIZE = "N bits", SCALE, CPU = decm | alpha | pc
 * (little endian) or sun | sgi (big endian), VX/VY/VZ voxel size, TX/TY/TZ
 * the position of voxel 0), '#' comment lines, newline padding, and "##}"
 * closing the last block. Samples follow, x fastest. SCALE (a fixed-point
 * exponent) is ignored as CGAL ignores it; XO/YO/ZO (integer centre offsets)
 * are ignored; a non-zero RX/RY/RZ rotation is refused as oblique.
 */
#include "io_private.h"
#include "util_private.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <zlib.h>

#define INR_MAGIC "#INRIMAGE-4#{"
enum { INR_BLOCK = 256, INR_MAX_HEADER = 64 * INR_BLOCK };

/* Reads up to n bytes; returns the count, or -1 with the zlib message. */
static long long read_all(gzFile f, void *buf, size_t n, const char **why)
{
    size_t got = 0;
    while (got < n) {
        size_t chunk = n - got < (1u << 30) ? n - got : (1u << 30);
        int r = gzread(f, (uint8_t *)buf + got, (unsigned)chunk);
        if (r < 0) {
            int code;
            *why = gzerror(f, &code);
            return -1;
        }
        if (r == 0)
            break;
        got += (size_t)r;
    }
    return (long long)got;
}

static bool parse_number(const char *s, double *out)
{
    char *end;
    errno = 0;
    double v = strtod(s, &end);
    while (*end == ' ' || *end == '\t' || *end == '\r')
        end++;
    if (end == s || *end || errno == ERANGE)
        return false;
    *out = v;
    return true;
}

static bool parse_count(const char *s, int64_t *out)
{
    char *end;
    errno = 0;
    long long v = strtoll(s, &end, 10);
    while (*end == ' ' || *end == '\t' || *end == '\r')
        end++;
    if (end == s || *end || errno == ERANGE)
        return false;
    *out = v;
    return true;
}

typedef struct inr_fields {
    int64_t dim[4];          /* XDIM YDIM ZDIM VDIM; -1 = absent */
    char type[32];
    int bits;
    int cpu;                 /* -1 absent, 0 little, 1 big */
    double voxel[3], trans[3], rot[3];
} inr_fields;

/* Parses the header text (NUL-terminated, without the magic line). */
static cog_status parse_fields(cog_context *ctx, const char *path, char *text, inr_fields *fl)
{
    for (int d = 0; d < 4; d++)
        fl->dim[d] = -1;
    fl->type[0] = 0;
    fl->bits = 0;
    fl->cpu = -1;
    for (int d = 0; d < 3; d++) {
        fl->voxel[d] = 1.0;
        fl->trans[d] = fl->rot[d] = 0.0;
    }
    int line_no = 1;
    for (char *line = text; line && *line;) {
        char *nl = strchr(line, '\n');
        if (nl)
            *nl = 0;
        line_no++;
        char *eq = strchr(line, '=');
        if (line[0] != '#' && line[0] != 0 && line[0] != '\r') {
            if (!eq)
                return cog_fail(ctx, COG_ERR_FORMAT, "%s: header line %d: expected KEY=VALUE, found \"%.40s\"", path,
                                line_no, line);
            *eq = 0;
            const char *key = line, *val = eq + 1;
            static const char *const dims[] = {"XDIM", "YDIM", "ZDIM", "VDIM"};
            static const char *const vox[] = {"VX", "VY", "VZ"};
            static const char *const tr[] = {"TX", "TY", "TZ"};
            static const char *const rot[] = {"RX", "RY", "RZ"};
            bool known = false, ok = true;
            for (int d = 0; d < 4; d++)
                if (strcmp(key, dims[d]) == 0) {
                    known = true;
                    ok = parse_count(val, &fl->dim[d]);
                }
            for (int d = 0; d < 3; d++) {
                if (strcmp(key, vox[d]) == 0) {
                    known = true;
                    ok = parse_number(val, &fl->voxel[d]);
                } else if (strcmp(key, tr[d]) == 0) {
                    known = true;
                    ok = parse_number(val, &fl->trans[d]);
                } else if (strcmp(key, rot[d]) == 0) {
                    known = true;
                    ok = parse_number(val, &fl->rot[d]);
                }
            }
            if (strcmp(key, "TYPE") == 0) {
                known = true;
                snprintf(fl->type, sizeof fl->type, "%s", val);
                size_t n = strlen(fl->type);
                while (n > 0 && (fl->type[n - 1] == ' ' || fl->type[n - 1] == '\r'))
                    fl->type[--n] = 0;
            } else if (strcmp(key, "PIXSIZE") == 0) {
                known = true;
                char *end;
                long b = strtol(val, &end, 10);
                ok = end != val && strncmp(end, " bits", 5) == 0 && b > 0 && b <= 128;
                fl->bits = (int)b;
            } else if (strcmp(key, "CPU") == 0) {
                known = true;
                if (strncmp(val, "decm", 4) == 0 || strncmp(val, "alpha", 5) == 0 || strncmp(val, "pc", 2) == 0)
                    fl->cpu = 0;
                else if (strncmp(val, "sun", 3) == 0 || strncmp(val, "sgi", 3) == 0)
                    fl->cpu = 1;
                else
                    return cog_fail(ctx, COG_ERR_FORMAT,
                                    "%s: expected CPU=decm, alpha, pc, sun or sgi in the header, found CPU=%.20s", path,
                                    val);
            }
            (void)known; /* SCALE, XO/YO/ZO and unknown keys carry nothing we use. */
            if (!ok)
                return cog_fail(ctx, COG_ERR_FORMAT, "%s: header line %d: expected a number for %s, found \"%.40s\"",
                                path, line_no, key, val);
        }
        line = nl ? nl + 1 : NULL;
    }
    return COG_OK;
}

cog_status cog_inr_read(cog_context *ctx, const char *path, const cog_read_options *opt, cog_labelgrid **out)
{
    *out = NULL;
    struct stat sb;
    if (stat(path, &sb) != 0)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno));
    if (!S_ISREG(sb.st_mode))
        return cog_fail(ctx, COG_ERR_IO, "%s: expected an INR file, found a directory or special file", path);
    gzFile f = gzopen(path, "rb");
    if (!f)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno ? errno : ENOMEM));
    cog_status st = COG_OK;
    char *text = malloc(INR_MAX_HEADER + 1);
    void *samples = NULL;
    size_t header = 0;
    const char *why = NULL;
    if (!text) {
        st = cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate the header buffer", path);
        goto done;
    }
    /* Blocks of 256 bytes until one ends the header with "##}". */
    for (;;) {
        long long got = read_all(f, text + header, INR_BLOCK, &why);
        if (got < 0) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected an INR header, found unreadable data (%s)", path, why);
            goto done;
        }
        if (header == 0 && (got < (long long)strlen(INR_MAGIC) || memcmp(text, INR_MAGIC, strlen(INR_MAGIC)) != 0)) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected an INR file starting with \"%s\", found %s", path,
                          INR_MAGIC, got == 0 ? "an empty file" : "other data");
            goto done;
        }
        if (got < INR_BLOCK) {
            st = cog_fail(ctx, COG_ERR_FORMAT,
                          "%s: expected the INR header to fill blocks of 256 bytes and end with \"##}\", found the "
                          "file ending after %lld bytes",
                          path, (long long)header + got);
            goto done;
        }
        header += INR_BLOCK;
        text[header] = 0;
        /* The closing "##}" starts a line within the last few bytes of a block. */
        const char *close = NULL;
        for (const char *p = text + header - INR_BLOCK; (p = strstr(p, "##}")) != NULL; p++)
            if (p == text || p[-1] == '\n')
                close = p;
        if (close) {
            text[close - text] = 0;
            break;
        }
        if (header >= INR_MAX_HEADER) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected the INR header to end with \"##}\" within %d bytes", path,
                          INR_MAX_HEADER);
            goto done;
        }
    }
    inr_fields fl;
    st = parse_fields(ctx, path, text + strlen(INR_MAGIC), &fl);
    if (st != COG_OK)
        goto done;
    static const char *const dim_names[] = {"XDIM", "YDIM", "ZDIM", "VDIM"};
    for (int d = 0; d < 4; d++) {
        if (fl.dim[d] < 0 && d < 2) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %s in the INR header, found none", path, dim_names[d]);
            goto done;
        }
        if (fl.dim[d] < 0)
            fl.dim[d] = 1;
    }
    if (fl.dim[3] != 1) {
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected one value per voxel (VDIM=1), found VDIM=%lld", path,
                      (long long)fl.dim[3]);
        goto done;
    }
    cog_volume_header h;
    cog_volume_header_init(&h);
    bool fixed_u = strcmp(fl.type, "unsigned fixed") == 0, fixed_s = strcmp(fl.type, "signed fixed") == 0;
    bool flt = strcmp(fl.type, "float") == 0;
    if (!fixed_u && !fixed_s && !flt) {
        st = cog_fail(ctx, COG_ERR_FORMAT,
                      "%s: expected TYPE=unsigned fixed, signed fixed or float in the INR header, found %s%s", path,
                      fl.type[0] ? "TYPE=" : "", fl.type[0] ? fl.type : "none");
        goto done;
    }
    if (fl.bits == 0)
        fl.bits = flt ? 32 : 8;
    if (flt && (fl.bits == 32 || fl.bits == 64))
        h.type = fl.bits == 32 ? COG_VALUE_F32 : COG_VALUE_F64;
    else if (!flt && (fl.bits == 8 || fl.bits == 16 || fl.bits == 32))
        h.type = fl.bits == 8 ? (fixed_u ? COG_VALUE_U8 : COG_VALUE_I8)
               : fl.bits == 16 ? (fixed_u ? COG_VALUE_U16 : COG_VALUE_I16)
                               : (fixed_u ? COG_VALUE_U32 : COG_VALUE_I32);
    else {
        st = cog_fail(ctx, COG_ERR_FORMAT,
                      "%s: expected 8/16/32-bit fixed or 32/64-bit float samples, found %d-bit %s", path, fl.bits,
                      fl.type);
        goto done;
    }
    if (fl.bits > 8 && fl.cpu < 0) {
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected CPU= (the byte order) in the header of %d-bit samples, found none",
                      path, fl.bits);
        goto done;
    }
    if (fl.rot[0] != 0 || fl.rot[1] != 0 || fl.rot[2] != 0) {
        st = cog_fail(ctx, COG_ERR_FORMAT,
                      "%s: expected voxel axes along x, y and z, found a rotation RX=%g RY=%g RZ=%g; resample it "
                      "onto an axis-aligned grid first",
                      path, fl.rot[0], fl.rot[1], fl.rot[2]);
        goto done;
    }
    h.big_endian = fl.cpu == 1;
    for (int d = 0; d < 3; d++) {
        h.n[d] = fl.dim[d];
        h.spacing[d] = fl.voxel[d];
        h.origin[d] = fl.trans[d];
    }
    st = cog_volume_check(ctx, path, &h);
    if (st != COG_OK)
        goto done;
    size_t bytes = cog_volume_bytes(&h);
    /* An uncompressed file's size is known: a short one fails before any allocation. */
    if (!gzdirect(f)) {
        /* Compressed: what the file holds bounds what it can expand to. */
        st = cog_volume_fits(ctx, path, &h, (long long)sb.st_size, COG_ENCODING_DEFLATE);
        if (st != COG_OK)
            goto done;
    } else if ((uint64_t)sb.st_size < (uint64_t)header + bytes) {
        st = cog_fail(ctx, COG_ERR_FORMAT,
                      "%s: expected %zu bytes of samples after the %zu-byte header, found %lld (truncated file)", path,
                      bytes, header, (long long)sb.st_size - (long long)header);
        goto done;
    }
    samples = cog_alloc_array(ctx, bytes, 1, false, "INR samples", &st);
    if (!samples)
        goto done;
    long long got = read_all(f, samples, bytes, &why);
    if (got < 0) {
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %zu bytes of compressed samples, found corrupt data (%s)",
                      path, bytes, why);
        goto done;
    }
    if ((size_t)got < bytes) {
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %zu bytes of samples after the %zu-byte header, found %lld "
                      "(truncated file)", path, bytes, header, got);
        goto done;
    }
    if (h.big_endian != cog_host_big_endian())
        cog_swap_bytes(samples, bytes / cog_value_size(h.type), cog_value_size(h.type));
    st = cog_volume_to_grid(ctx, path, &h, samples, opt, out);
done:
    free(samples);
    free(text);
    gzclose(f);
    return st;
}
