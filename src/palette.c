/*
 * palette.c: colour -> label maps for colour-coded images (geological
 * profiles, atlases). Exact lookup, nearest colour for lossy (JPEG) images,
 * or, without a palette, a deterministic enumeration of the colours present.
 */
#include "util_private.h"

#include <stdlib.h>
#include <string.h>

void cog_palette_free(cog_palette *p)
{
    if (!p)
        return;
    free(p->entry);
    p->entry = NULL;
    p->n = 0;
}

static uint32_t rgb_of(const uint8_t *px)
{
    return ((uint32_t)px[0] << 16) | ((uint32_t)px[1] << 8) | px[2];
}

typedef struct sorted_colour {
    uint32_t rgb;
    int32_t label;
} sorted_colour;

static int cmp_colour(const void *a, const void *b)
{
    uint32_t x = ((const sorted_colour *)a)->rgb, y = ((const sorted_colour *)b)->rgb;
    return (x > y) - (x < y);
}

static int32_t nearest_label(const cog_palette *pal, uint32_t c)
{
    int r = (int)(c >> 16), g = (int)((c >> 8) & 255), b = (int)(c & 255);
    int32_t best = 0;
    long bestd = -1;
    for (int32_t i = 0; i < pal->n; i++) {
        int dr = r - pal->entry[i].rgb[0], dg = g - pal->entry[i].rgb[1], db = b - pal->entry[i].rgb[2];
        long d = (long)dr * dr + (long)dg * dg + (long)db * db;
        /* Ties go to the earlier entry: deterministic. */
        if (bestd < 0 || d < bestd) {
            bestd = d;
            best = i;
        }
    }
    return pal->entry[best].label;
}

static cog_status map_with_palette(cog_context *ctx, const cog_palette *pal, int nearest,
                                   const uint8_t *pixels, size_t npix, int channels,
                                   int32_t *labels, const char *what)
{
    if (pal->n <= 0)
        return cog_fail(ctx, COG_ERR_ARG, "%s: expected a palette with at least one colour, found none",
                        what);
    cog_status st;
    sorted_colour *sc = cog_alloc_array(ctx, (size_t)pal->n, sizeof *sc, false, "palette", &st);
    if (!sc)
        return st;
    for (int32_t i = 0; i < pal->n; i++) {
        sc[i].rgb = rgb_of(pal->entry[i].rgb);
        sc[i].label = pal->entry[i].label;
    }
    qsort(sc, (size_t)pal->n, sizeof *sc, cmp_colour);
    uint32_t last_rgb = 0;
    int32_t last_label = 0;
    bool have_last = false;
    for (size_t i = 0; i < npix; i++) {
        uint32_t c = rgb_of(pixels + i * (size_t)channels);
        if (have_last && c == last_rgb) {
            labels[i] = last_label;
            continue;
        }
        size_t lo = 0, hi = (size_t)pal->n;
        while (lo < hi) {
            size_t mid = lo + (hi - lo) / 2;
            if (sc[mid].rgb < c)
                lo = mid + 1;
            else
                hi = mid;
        }
        int32_t lab;
        if (lo < (size_t)pal->n && sc[lo].rgb == c) {
            lab = sc[lo].label;
        } else if (nearest) {
            lab = nearest_label(pal, c);
        } else {
            free(sc);
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s: expected only palette colours, found #%06x at pixel %zu, which is not "
                            "among the palette's %d colours (--palette-nearest maps it to the nearest)",
                            what, (unsigned)c, i, (int)pal->n);
        }
        last_rgb = c;
        last_label = lab;
        have_last = true;
        labels[i] = lab;
    }
    free(sc);
    return COG_OK;
}

/* Without a palette: a bitmap of the 2^24 colours, then each colour's rank
 * among those present is its label. O(pixels + 2^24/64). */
static cog_status enumerate_colours(cog_context *ctx, const uint8_t *pixels, size_t npix, int channels,
                                    int32_t *labels, cog_palette *found)
{
    enum { WORDS = (1 << 24) / 64 };
    cog_status st;
    uint64_t *bits = cog_alloc_array(ctx, WORDS, sizeof *bits, true, "colour table", &st);
    if (!bits)
        return st;
    int32_t *rank = cog_alloc_array(ctx, WORDS, sizeof *rank, false, "colour table", &st);
    if (!rank) {
        free(bits);
        return st;
    }
    for (size_t i = 0; i < npix; i++) {
        uint32_t c = rgb_of(pixels + i * (size_t)channels);
        bits[c >> 6] |= 1ULL << (c & 63);
    }
    int32_t total = 0;
    for (size_t w = 0; w < WORDS; w++) {
        rank[w] = total;
        total += __builtin_popcountll(bits[w]);
    }
    for (size_t i = 0; i < npix; i++) {
        uint32_t c = rgb_of(pixels + i * (size_t)channels);
        uint64_t below = bits[c >> 6] & ((1ULL << (c & 63)) - 1);
        labels[i] = rank[c >> 6] + __builtin_popcountll(below);
    }
    if (found) {
        found->n = 0;
        found->entry = cog_alloc_array(ctx, (size_t)(total ? total : 1), sizeof *found->entry, true,
                                       "colour list", &st);
        if (!found->entry) {
            free(bits);
            free(rank);
            return st;
        }
        for (size_t w = 0; w < WORDS; w++) {
            for (uint64_t b = bits[w]; b; b &= b - 1) {
                uint32_t c = (uint32_t)(w * 64 + (size_t)__builtin_ctzll(b));
                cog_palette_entry *e = &found->entry[found->n];
                e->rgb[0] = (uint8_t)(c >> 16);
                e->rgb[1] = (uint8_t)(c >> 8);
                e->rgb[2] = (uint8_t)c;
                e->label = found->n;
                found->n++;
            }
        }
    }
    free(bits);
    free(rank);
    return COG_OK;
}

cog_status cog_palette_map(cog_context *ctx, const cog_palette *pal, int nearest,
                           const uint8_t *pixels, size_t npix, int channels,
                           int32_t *labels, cog_palette *found, const char *what)
{
    if (channels != 3 && channels != 4)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected an RGB or RGBA colour image, found %d channels",
                        what, channels);
    if (found) {
        found->n = 0;
        found->entry = NULL;
    }
    if (pal)
        return map_with_palette(ctx, pal, nearest, pixels, npix, channels, labels, what);
    return enumerate_colours(ctx, pixels, npix, channels, labels, found);
}
