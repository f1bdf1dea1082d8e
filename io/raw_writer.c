/*
 * raw_writer.c: raw sample files (no header, i fastest, either byte
 * order), and the pieces every image writer shares: the check that labels
 * fit the sample type, and writing through a temporary file in the target
 * folder that is renamed over the target only when complete.
 */
#define _POSIX_C_SOURCE 200809L
#include "image_write.h"

#include "util_private.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>
#include <unistd.h>

static void type_limits(cog_sample_type t, int64_t *lo, int64_t *hi, int *bytes)
{
    switch (t) {
    case COG_SAMPLE_U8: *lo = 0; *hi = UINT8_MAX; *bytes = 1; return;
    case COG_SAMPLE_I8: *lo = INT8_MIN; *hi = INT8_MAX; *bytes = 1; return;
    case COG_SAMPLE_U16: *lo = 0; *hi = UINT16_MAX; *bytes = 2; return;
    case COG_SAMPLE_I16: *lo = INT16_MIN; *hi = INT16_MAX; *bytes = 2; return;
    case COG_SAMPLE_U32: *lo = 0; *hi = INT32_MAX; *bytes = 4; return;
    case COG_SAMPLE_I32: *lo = INT32_MIN; *hi = INT32_MAX; *bytes = 4; return;
    }
    *lo = 1;
    *hi = 0;
    *bytes = 0;
}

cog_status cog_check_labels_fit(cog_context *ctx, const char *path, const cog_labelgrid *g,
                                cog_sample_type type)
{
    int64_t lo, hi;
    int bytes;
    type_limits(type, &lo, &hi, &bytes);
    if (bytes == 0)
        return cog_fail(ctx, COG_ERR_ARG, "%s: sample type %d is unknown", path, (int)type);
    size_t n = cog_labelgrid_voxels(g);
    for (size_t i = 0; i < n; i++) {
        int64_t v = cog_labelgrid_get(g, i);
        if (v < lo || v > hi)
            return cog_fail(ctx, COG_ERR_ARG, "%s: label %lld at voxel %zu does not fit the sample type %s",
                            path, (long long)v, i, cog_sample_type_name(type));
    }
    return COG_OK;
}

cog_status cog_temp_create(cog_context *ctx, const char *path, char *tmp, size_t tmp_size, int *fd)
{
    *fd = -1;
    /* open(O_EXCL) with mode 0666 rather than mkstemp, so that the finished
     * file gets the permissions the umask gives any new file, not 0600. */
    struct timespec ts;
    clock_gettime(CLOCK_REALTIME, &ts);
    uint64_t x = (uint64_t)ts.tv_nsec ^ ((uint64_t)ts.tv_sec << 30) ^ ((uint64_t)getpid() << 12) ^
                 (uint64_t)(uintptr_t)tmp;
    for (int attempt = 0; attempt < 100; attempt++) {
        x = x * 6364136223846793005ull + 1442695040888963407ull;
        char suffix[32];
        int sl = snprintf(suffix, sizeof suffix, ".part%06llx", (unsigned long long)(x >> 40));
        size_t pl = strlen(path);
        if (sl < 0 || pl + (size_t)sl + 1 > tmp_size)
            return cog_fail(ctx, COG_ERR_ARG, "%s: the path is too long", path);
        memcpy(tmp, path, pl);
        memcpy(tmp + pl, suffix, (size_t)sl + 1);
        *fd = open(tmp, O_RDWR | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
        if (*fd >= 0)
            return COG_OK;
        if (errno != EEXIST)
            break;
    }
    return cog_fail(ctx, COG_ERR_IO, "%s: cannot create a temporary file next to it: %s", path, strerror(errno));
}

cog_status cog_temp_commit(cog_context *ctx, const char *tmp, const char *path)
{
    if (rename(tmp, path) != 0) {
        int e = errno;
        remove(tmp);
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot rename the finished temporary file %s over it: %s", path,
                        tmp, strerror(e));
    }
    return COG_OK;
}

static void put_sample(uint8_t *dst, int32_t v, int bytes, int big_endian)
{
    uint32_t u = (uint32_t)v;
    for (int b = 0; b < bytes; b++) {
        int shift = 8 * (big_endian ? bytes - 1 - b : b);
        dst[b] = (uint8_t)(u >> shift);
    }
}

cog_status cog_write_raw(cog_context *ctx, const char *path, const cog_labelgrid *g,
                         cog_sample_type type, int big_endian)
{
    cog_status st = cog_check_labels_fit(ctx, path, g, type);
    if (st != COG_OK)
        return st;
    int64_t lo, hi;
    int bytes;
    type_limits(type, &lo, &hi, &bytes);
    size_t row = (size_t)g->nx, nrow = (size_t)g->ny * (size_t)g->nz;
    uint8_t *buf = cog_alloc_array(ctx, row, (size_t)bytes, false, "raw writer row", &st);
    if (!buf)
        return st;
    char tmp[4096];
    int fd = -1;
    st = cog_temp_create(ctx, path, tmp, sizeof tmp, &fd);
    if (st != COG_OK) {
        free(buf);
        return st;
    }
    FILE *f = fdopen(fd, "wb");
    if (!f) {
        st = cog_fail(ctx, COG_ERR_IO, "%s: cannot open the temporary file %s: %s", path, tmp, strerror(errno));
        close(fd);
        remove(tmp);
        free(buf);
        return st;
    }
    for (size_t r = 0; r < nrow && st == COG_OK; r++) {
        for (size_t i = 0; i < row; i++)
            put_sample(buf + i * (size_t)bytes, cog_labelgrid_get(g, r * row + i), bytes, big_endian);
        if (fwrite(buf, (size_t)bytes, row, f) != row)
            st = cog_fail(ctx, COG_ERR_IO, "%s: writing %zu bytes failed: %s", tmp, row * (size_t)bytes,
                          strerror(errno));
    }
    free(buf);
    if (fclose(f) != 0 && st == COG_OK)
        st = cog_fail(ctx, COG_ERR_IO, "%s: closing failed: %s", tmp, strerror(errno));
    if (st != COG_OK) {
        remove(tmp);
        return st;
    }
    return cog_temp_commit(ctx, tmp, path);
}
