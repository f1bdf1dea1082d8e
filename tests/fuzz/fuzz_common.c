/*
 * fuzz_common.c: the scratch folder, file writing and the checks every
 * fuzz target applies to a reader's outcome (see fuzz_common.h).
 */
#include "fuzz_common.h"

#include <dirent.h>
#include <math.h>
#include <stdbool.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

void fuzz_fail(const char *fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    fputs("fuzz: ", stderr);
    vfprintf(stderr, fmt, ap);
    fputc('\n', stderr);
    va_end(ap);
    abort();
}

static char scratch[4096];

static void remove_tree(const char *dir)
{
    DIR *d = opendir(dir);
    if (!d)
        return;
    struct dirent *e;
    while ((e = readdir(d)) != NULL) {
        if (strcmp(e->d_name, ".") == 0 || strcmp(e->d_name, "..") == 0)
            continue;
        char p[4096 + 256];
        snprintf(p, sizeof p, "%s/%s", dir, e->d_name);
        struct stat sb;
        if (lstat(p, &sb) == 0 && S_ISDIR(sb.st_mode))
            remove_tree(p);
        else
            unlink(p);
    }
    closedir(d);
    rmdir(dir);
}

static void remove_scratch(void)
{
    if (scratch[0])
        remove_tree(scratch);
}

const char *fuzz_dir(void)
{
    if (!scratch[0]) {
        const char *tmp = getenv("TMPDIR");
        if (tmp && tmp[0])
            mkdir(tmp, 0777); /* CTest's scratch folder may not exist yet */
        snprintf(scratch, sizeof scratch, "%s/cogmesh-fuzz-XXXXXX", tmp && tmp[0] ? tmp : "/tmp");
        if (!mkdtemp(scratch))
            fuzz_fail("cannot create a scratch folder %s", scratch);
        atexit(remove_scratch);
    }
    return scratch;
}

static char written[4096 + 256];

const char *fuzz_write(const char *name, const void *data, size_t size)
{
    snprintf(written, sizeof written, "%s/%s", fuzz_dir(), name);
    FILE *f = fopen(written, "wb");
    if (!f || (size && fwrite(data, 1, size, f) != size) || fclose(f) != 0)
        fuzz_fail("cannot write %s", written);
    return written;
}

const char *fuzz_write_gz(const char *name, const void *data, size_t size)
{
    snprintf(written, sizeof written, "%s/%s", fuzz_dir(), name);
    gzFile f = gzopen(written, "wb");
    if (!f || (size && gzwrite(f, data, (unsigned)size) != (int)size) || gzclose(f) != Z_OK)
        fuzz_fail("cannot write %s", written);
    return written;
}

const char *fuzz_fresh_subdir(const char *sub)
{
    snprintf(written, sizeof written, "%s/%s", fuzz_dir(), sub);
    remove_tree(written);
    if (mkdir(written, 0777) != 0)
        fuzz_fail("cannot create %s", written);
    return written;
}

void fuzz_context(cog_context *ctx)
{
    cog_context_init(ctx);
    ctx->memory_limit = FUZZ_MEMORY_CAP;
}

cog_status fuzz_check_read(const char *names, cog_status st, const cog_context *ctx, const cog_labelgrid *g)
{
    if (st != COG_OK) {
        if (g)
            fuzz_fail("%s: a failed read (%s) returned a grid", names, cog_status_string(st));
        if (st == COG_PARTIAL || st == COG_ERR_INTERNAL)
            fuzz_fail("%s: a reader returned %s: %s", names, cog_status_string(st), ctx->message);
        if (!ctx->message[0])
            fuzz_fail("%s: a failed read (%s) left no message", names, cog_status_string(st));
        if (!strstr(ctx->message, names))
            fuzz_fail("%s: the message does not name the input: \"%s\"", names, ctx->message);
        if (strchr(ctx->message, '\n'))
            fuzz_fail("%s: the message is not one line: \"%s\"", names, ctx->message);
        return st;
    }
    if (!g)
        fuzz_fail("%s: a successful read returned no grid", names);
    if (g->nx <= 0 || g->ny <= 0 || g->nz <= 0 || !g->codes)
        fuzz_fail("%s: a %d x %d x %d grid", names, (int)g->nx, (int)g->ny, (int)g->nz);
    for (int d = 0; d < 3; d++)
        if (!isfinite(g->spacing[d]) || !(g->spacing[d] > 0) || !isfinite(g->origin[d]))
            fuzz_fail("%s: spacing %g, origin %g along axis %d", names, g->spacing[d], g->origin[d], d);
    if (g->nlabel < 1 || !g->label_value || !g->label_voxels)
        fuzz_fail("%s: no label summary", names);
    size_t n = cog_labelgrid_voxels(g);
    int64_t total = 0;
    for (int32_t i = 0; i < g->nlabel; i++) {
        if (i > 0 && g->label_value[i] <= g->label_value[i - 1])
            fuzz_fail("%s: labels not ascending at %d", names, (int)i);
        if (g->label_voxels[i] <= 0)
            fuzz_fail("%s: label %d with %lld voxels", names, (int)g->label_value[i],
                      (long long)g->label_voxels[i]);
        total += g->label_voxels[i];
    }
    if ((size_t)total != n)
        fuzz_fail("%s: label counts add up to %lld of %zu voxels", names, (long long)total, n);
    for (size_t i = 0; i < n; i++) {
        if (cog_labelgrid_get(g, i) == COG_LABEL_OUTSIDE)
            fuzz_fail("%s: label %d (the domain boundary's) accepted at voxel %zu", names,
                      (int)COG_LABEL_OUTSIDE, i);
        if (cog_labelgrid_label_index(g, cog_labelgrid_get(g, i)) == COG_NONE)
            fuzz_fail("%s: voxel %zu's label %d is not in the summary", names, i, (int)cog_labelgrid_get(g, i));
    }
    for (int32_t f = 0; f < g->nface; f++)
        if (g->face_label[2 * f] >= g->face_label[2 * f + 1] ||
            cog_labelgrid_label_index(g, g->face_label[2 * f]) == COG_NONE ||
            cog_labelgrid_label_index(g, g->face_label[2 * f + 1]) == COG_NONE)
            fuzz_fail("%s: face %d joins %d and %d", names, (int)f, (int)g->face_label[2 * f],
                      (int)g->face_label[2 * f + 1]);
    return st;
}

cog_labelgrid *fuzz_read(const char *path, const cog_read_options *o, cog_status *st)
{
    cog_context ctx;
    fuzz_context(&ctx);
    cog_labelgrid *g = NULL;
    *st = cog_read_labels(&ctx, path, o, &g);
    fuzz_check_read(path, *st, &ctx, g);
    return g;
}

void fuzz_same_grid(const char *what, const cog_labelgrid *a, const cog_labelgrid *b)
{
    if (a->nx != b->nx || a->ny != b->ny || a->nz != b->nz)
        fuzz_fail("%s: %d x %d x %d against %d x %d x %d", what, (int)a->nx, (int)a->ny, (int)a->nz, (int)b->nx,
                  (int)b->ny, (int)b->nz);
    size_t n = cog_labelgrid_voxels(a);
    for (size_t i = 0; i < n; i++)
        if (cog_labelgrid_get(a, i) != cog_labelgrid_get(b, i))
            fuzz_fail("%s: voxel %zu is %d against %d", what, i, (int)cog_labelgrid_get(a, i), (int)cog_labelgrid_get(b, i));
    for (int d = 0; d < 3; d++)
        if (a->spacing[d] != b->spacing[d] || a->origin[d] != b->origin[d])
            fuzz_fail("%s: spacing or origin differ along axis %d", what, d);
}

uint8_t fuzz_u8(fuzz_bytes *b)
{
    return b->at < b->n ? b->p[b->at++] : 0;
}

uint32_t fuzz_u32(fuzz_bytes *b)
{
    uint32_t v = 0;
    for (int i = 0; i < 4; i++)
        v |= (uint32_t)fuzz_u8(b) << (8 * i);
    return v;
}

cog_labelgrid *fuzz_grid(fuzz_bytes *b, cog_status *st, cog_context *ctx)
{
    int32_t n[3];
    for (int d = 0; d < 3; d++)
        n[d] = 1 + fuzz_u8(b) % 16;
    cog_labelgrid *g = NULL;
    *st = cog_labelgrid_create(ctx, n[0], n[1], n[2], &g);
    if (*st != COG_OK)
        fuzz_fail("a %d x %d x %d grid refused: %s", (int)n[0], (int)n[1], (int)n[2], ctx->message);
    /* Spacings 1000^(u/255) times a scale: every ratio up to 1:1000. */
    double scale = pow(10.0, (double)(fuzz_u8(b) % 7) - 3.0);
    for (int d = 0; d < 3; d++) {
        g->spacing[d] = scale * pow(1000.0, fuzz_u8(b) / 255.0);
        g->origin[d] = (double)(int8_t)fuzz_u8(b) * scale;
    }
    int32_t nlab = 1 + fuzz_u8(b) % 20, value[20];
    for (int32_t i = 0; i < nlab; i++) {
        uint8_t kind = fuzz_u8(b);
        int32_t v;
        switch (kind % 8) {
        case 0: v = INT32_MAX - (int32_t)(fuzz_u8(b) % 4); break;
        case 1: v = INT32_MIN + 1 + (int32_t)(fuzz_u8(b) % 4); break;
        case 2: v = -(int32_t)(fuzz_u8(b) % 100); break;
        case 3: v = (int32_t)fuzz_u32(b); break;
        default: v = (int32_t)(kind / 8) % 21; break;
        }
        if (v == COG_LABEL_OUTSIDE)
            v++;
        /* Distinct values: a repeat takes the next free one. */
        for (bool again = true; again;) {
            again = false;
            for (int32_t j = 0; j < i; j++)
                if (value[j] == v) {
                    v = v == INT32_MAX ? 0 : v + 1;
                    again = true;
                }
        }
        value[i] = v;
    }
    /* Voxels: runs, so that regions are blobs more often than noise. */
    size_t nv = cog_labelgrid_voxels(g);
    for (size_t i = 0; i < nv;) {
        uint8_t c = fuzz_u8(b);
        size_t run = 1 + (c >> 5) * (c >> 5);
        for (size_t k = 0; k < run && i < nv; k++)
            cog_labelgrid_set(NULL, g, i++, value[(c & 31) % nlab]);
    }
    *st = cog_labelgrid_analyze(ctx, g);
    if (*st != COG_OK) {
        cog_labelgrid_free(g);
        return NULL;
    }
    return g;
}
