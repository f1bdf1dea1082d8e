/*
 * hashset.c: a small open-addressing set of 64-bit keys with linear probing.
 * Used where label tuples (pairs, triples) are collected from an image.
 */
#include "util_private.h"

#include <stdlib.h>
#include <string.h>

static size_t slot_of(uint64_t k, size_t mask)
{
    /* splitmix64 finaliser: label pairs are highly structured. */
    k ^= k >> 30;
    k *= 0xbf58476d1ce4e5b9ULL;
    k ^= k >> 27;
    k *= 0x94d049bb133111ebULL;
    k ^= k >> 31;
    return (size_t)k & mask;
}

static cog_status rehash(cog_context *ctx, cog_u64set *s, size_t ncap)
{
    cog_status st;
    uint64_t *key = cog_alloc_array(ctx, ncap, sizeof *key, false, "label tuple set", &st);
    if (!key)
        return st;
    uint8_t *used = cog_alloc_array(ctx, ncap, 1, true, "label tuple set", &st);
    if (!used) {
        free(key);
        return st;
    }
    size_t mask = ncap - 1;
    for (size_t i = 0; i < s->cap; i++) {
        if (!s->used[i])
            continue;
        size_t j = slot_of(s->key[i], mask);
        while (used[j])
            j = (j + 1) & mask;
        used[j] = 1;
        key[j] = s->key[i];
    }
    free(s->key);
    free(s->used);
    s->key = key;
    s->used = used;
    s->cap = ncap;
    return COG_OK;
}

cog_status cog_u64set_insert(cog_context *ctx, cog_u64set *s, uint64_t k, bool *added)
{
    if (added)
        *added = false;
    if (2 * (s->count + 1) > s->cap) {
        size_t ncap = s->cap ? 2 * s->cap : 64;
        cog_status st = rehash(ctx, s, ncap);
        if (st != COG_OK)
            return st;
    }
    size_t mask = s->cap - 1;
    size_t j = slot_of(k, mask);
    while (s->used[j]) {
        if (s->key[j] == k)
            return COG_OK;
        j = (j + 1) & mask;
    }
    s->used[j] = 1;
    s->key[j] = k;
    s->count++;
    if (added)
        *added = true;
    return COG_OK;
}

bool cog_u64set_contains(const cog_u64set *s, uint64_t k)
{
    if (!s->cap)
        return false;
    size_t mask = s->cap - 1;
    for (size_t j = slot_of(k, mask); s->used[j]; j = (j + 1) & mask)
        if (s->key[j] == k)
            return true;
    return false;
}

static int cmp_u64(const void *a, const void *b)
{
    uint64_t x = *(const uint64_t *)a, y = *(const uint64_t *)b;
    return (x > y) - (x < y);
}

void cog_u64set_sorted(const cog_u64set *s, uint64_t *out)
{
    size_t n = 0;
    for (size_t i = 0; i < s->cap; i++)
        if (s->used[i])
            out[n++] = s->key[i];
    qsort(out, n, sizeof *out, cmp_u64);
}

void cog_u64set_free(cog_u64set *s)
{
    free(s->key);
    free(s->used);
    memset(s, 0, sizeof *s);
}
