/*
 * context.c: status names, the error-message discipline and checked
 * allocation. Whoever detects a failure writes one sentence; everyone else
 * propagates the status.
 */
/* MADV_HUGEPAGE is a Linux extension. */
#define _DEFAULT_SOURCE
#include "util_private.h"

#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/mman.h>

const char *cog_status_string(cog_status s)
{
    switch (s) {
    case COG_OK: return "ok";
    case COG_PARTIAL: return "partial";
    case COG_ERR_NOMEM: return "out of memory";
    case COG_ERR_IO: return "input/output error";
    case COG_ERR_FORMAT: return "bad format";
    case COG_ERR_ARG: return "bad argument";
    case COG_ERR_LIMIT: return "limit exceeded";
    case COG_ERR_INTERNAL: return "internal error";
    }
    return "unknown status";
}

void cog_context_init(cog_context *ctx)
{
    memset(ctx, 0, sizeof *ctx);
}

cog_status cog_fail(cog_context *ctx, cog_status s, const char *fmt, ...)
{
    if (ctx) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(ctx->message, sizeof ctx->message, fmt, ap);
        va_end(ap);
    }
    return s;
}

/* One allocation may exceed neither the per-object cap nor the whole
 * budget of the call (no estimate can make it fit then): a size read from
 * a hostile header fails here, before any allocation is tried. */
static cog_status check_cap(cog_context *ctx, size_t bytes, const char *what)
{
    if (!ctx)
        return COG_OK;
    if (ctx->memory_limit && bytes > ctx->memory_limit)
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: needs %zu bytes, more than the memory cap of %zu bytes", what,
                        bytes, ctx->memory_limit);
    if (ctx->memory_budget && bytes > ctx->memory_budget) {
        char a[32], b[32];
        cog_format_bytes(bytes, a);
        cog_format_bytes(ctx->memory_budget, b);
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: needs %s, more than the memory budget of %s", what, a, b);
    }
    return COG_OK;
}

void *cog_alloc_array(cog_context *ctx, size_t n, size_t sz, bool zero, const char *what,
                      cog_status *st)
{
    size_t bytes;
    if (!cog_mul_size(n, sz, &bytes)) {
        *st = cog_fail(ctx, COG_ERR_LIMIT, "%s: %zu elements of %zu bytes overflow the address space",
                       what, n, sz);
        return NULL;
    }
    if ((*st = check_cap(ctx, bytes, what)) != COG_OK)
        return NULL;
    void *p = zero ? calloc(n ? n : 1, sz ? sz : 1) : malloc(bytes ? bytes : 1);
    if (!p) {
        *st = cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate %zu bytes", what, bytes);
        return NULL;
    }
    *st = COG_OK;
    return p;
}

void cog_format_bytes(size_t bytes, char out[32])
{
    static const char *const unit[] = {"kB", "MB", "GB", "TB", "PB", "EB"};
    if (bytes < 1000) {
        snprintf(out, 32, "%zu bytes", bytes);
        return;
    }
    double x = (double)bytes / 1000;
    int u = 0;
    while (x >= 1000 && u < 5) {
        x /= 1000;
        u++;
    }
    snprintf(out, 32, x < 10 ? "%.1f %s" : "%.0f %s", x, unit[u]);
}

void cog_advise_huge(void *p, size_t bytes)
{
#ifdef MADV_HUGEPAGE
    const uintptr_t huge = (uintptr_t)1 << 21;
    if (bytes < 8 * huge)
        return;
    uintptr_t lo = ((uintptr_t)p + huge - 1) & ~(huge - 1);
    uintptr_t hi = ((uintptr_t)p + bytes) & ~(huge - 1);
    if (hi > lo)
        madvise((void *)lo, hi - lo, MADV_HUGEPAGE);
#else
    (void)p;
    (void)bytes;
#endif
}

cog_status cog_grow(cog_context *ctx, void **p, size_t *cap, size_t need, size_t sz,
                    const char *what)
{
    if (need <= *cap)
        return COG_OK;
    size_t ncap = *cap ? *cap : 16;
    while (ncap < need) {
        if (!cog_mul_size(ncap, 2, &ncap))
            return cog_fail(ctx, COG_ERR_LIMIT, "%s: %zu elements overflow the address space", what, need);
    }
    size_t bytes;
    if (!cog_mul_size(ncap, sz, &bytes))
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: %zu elements of %zu bytes overflow the address space",
                        what, ncap, sz);
    cog_status st = check_cap(ctx, bytes, what);
    if (st != COG_OK)
        return st;
    void *q = realloc(*p, bytes);
    if (!q)
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate %zu bytes", what, bytes);
    *p = q;
    *cap = ncap;
    return COG_OK;
}
