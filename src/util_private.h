/*
 * util_private.h: helpers shared by the core's files and by io/: error
 * messages, overflow-checked sizes, allocation under the memory cap.
 * Not part of the public interface.
 */
#ifndef COG_UTIL_PRIVATE_H
#define COG_UTIL_PRIVATE_H

#include "cogmesh.h"

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>

#if defined(__GNUC__)
#define COG_PRINTF(a, b) __attribute__((format(printf, a, b)))
#else
#define COG_PRINTF(a, b)
#endif

/* Writes the sentence into ctx->message (if ctx) and returns s. Use at the
 * place that detects a failure; callers propagate the status only. */
cog_status cog_fail(cog_context *ctx, cog_status s, const char *fmt, ...) COG_PRINTF(3, 4);

/* a*b into *out; false on overflow. */
static inline bool cog_mul_size(size_t a, size_t b, size_t *out)
{
    return !__builtin_mul_overflow(a, b, out);
}

static inline bool cog_add_size(size_t a, size_t b, size_t *out)
{
    return !__builtin_add_overflow(a, b, out);
}

/* malloc/calloc of n elements of size sz with overflow and memory-cap
 * checks. what names the object in the message ("label grid"). On failure
 * returns NULL with the message written and *st set. */
void *cog_alloc_array(cog_context *ctx, size_t n, size_t sz, bool zero, const char *what,
                      cog_status *st);

/* Asks the kernel to back a large array with huge pages (where it can):
 * filling a fresh multi-hundred-megabyte array is otherwise dominated by
 * page faults. A hint only; harmless on small arrays and other systems. */
void cog_advise_huge(void *p, size_t bytes);

/* Grows *p (holding *cap elements of size sz) to at least need elements by
 * doubling; COG_OK or COG_ERR_NOMEM/COG_ERR_LIMIT with a message. */
cog_status cog_grow(cog_context *ctx, void **p, size_t *cap, size_t need, size_t sz,
                    const char *what);

/* Writes "4.6 GB", "310 MB", "12 kB", "800 bytes" (decimal units). */
void cog_format_bytes(size_t bytes, char out[32]);

/* Sets voxels at .. at+n-1 of g to values[n] if its storage holds them
 * all (the codes of the grid's sample type, as readers fill them) and
 * returns true; writes nothing and returns false otherwise. Never
 * reallocates: threads may fill disjoint runs at once. */
bool cog_labelgrid_store_run(cog_labelgrid *g, size_t at, size_t n, const int32_t *values);

/* Open-addressing set of 64-bit keys (all values allowed), for label pairs,
 * triples and the like. Zero-initialise, then insert; free with
 * cog_u64set_free. Iteration: slots [0, cap) where used[i] != 0. */
typedef struct cog_u64set {
    uint64_t *key;
    uint8_t *used;
    size_t cap;   /* power of two or 0 */
    size_t count;
} cog_u64set;

/* Inserts k; *added (may be NULL) tells whether it was new. */
cog_status cog_u64set_insert(cog_context *ctx, cog_u64set *s, uint64_t k, bool *added);
bool cog_u64set_contains(const cog_u64set *s, uint64_t k);
/* Writes the keys sorted ascending into out[count] (caller allocates). */
void cog_u64set_sorted(const cog_u64set *s, uint64_t *out);
void cog_u64set_free(cog_u64set *s);

/* The index of v in the ascending array vals[0..n), or -1 if it is not
 * there (label values of a mesh, of a grid). */
static inline int32_t cog_sorted_find(const int32_t *vals, int32_t n, int32_t v)
{
    int32_t lo = 0, hi = n;
    while (lo < hi) {
        int32_t mid = lo + (hi - lo) / 2;
        if (vals[mid] < v)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo < n && vals[lo] == v ? lo : -1;
}

#endif
