/*
 * fuzz_palette.c: palette files. The input is the palette's text; when it
 * reads, every entry's colour must map to its own label, and colours taken
 * from the input's last bytes must map to the label of the nearest entry
 * (the earliest of equally near ones, checked by brute force) with
 * --palette-nearest, and without it either to their exact entry or to a
 * sentence naming the image.
 */
#include "fuzz_common.h"

#include <stdbool.h>
#include <stdlib.h>
#include <string.h>

static int32_t nearest(const cog_palette *pal, const uint8_t *c)
{
    long best = -1;
    int32_t label = 0;
    for (int32_t i = 0; i < pal->n; i++) {
        long d = 0;
        for (int k = 0; k < 3; k++)
            d += (long)(c[k] - pal->entry[i].rgb[k]) * (c[k] - pal->entry[i].rgb[k]);
        if (best < 0 || d < best) {
            best = d;
            label = pal->entry[i].label;
        }
    }
    return label;
}

static int exact(const cog_palette *pal, const uint8_t *c)
{
    for (int32_t i = 0; i < pal->n; i++)
        if (memcmp(pal->entry[i].rgb, c, 3) == 0)
            return (int)i;
    return -1;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *path = fuzz_write("input.palette", data, size);
    cog_context ctx;
    fuzz_context(&ctx);
    cog_palette pal = {0};
    cog_status st = cog_palette_read(&ctx, path, &pal);
    if (st != COG_OK) {
        if (pal.n || pal.entry)
            fuzz_fail("a refused palette kept %d entries", (int)pal.n);
        if (!strstr(ctx.message, path) || strchr(ctx.message, '\n'))
            fuzz_fail("palette message \"%s\" is not one line naming the file", ctx.message);
        return 0;
    }
    if (pal.n < 1)
        fuzz_fail("a palette read with %d entries", (int)pal.n);
    for (int32_t i = 0; i < pal.n; i++) {
        if (pal.entry[i].label == COG_LABEL_OUTSIDE)
            fuzz_fail("palette label %d (the domain boundary's) accepted", (int)COG_LABEL_OUTSIDE);
        for (int32_t j = 0; j < i; j++)
            if (memcmp(pal.entry[i].rgb, pal.entry[j].rgb, 3) == 0)
                fuzz_fail("palette entries %d and %d have one colour", (int)j, (int)i);
    }
    /* The entries, then up to 16 colours from the input's last bytes. */
    size_t extra = size / 3 < 16 ? size / 3 : 16, npix = (size_t)pal.n + extra;
    uint8_t *px = malloc(3 * npix);
    int32_t *lab = malloc(sizeof *lab * npix);
    if (!px || !lab)
        fuzz_fail("out of memory");
    for (int32_t i = 0; i < pal.n; i++)
        memcpy(px + 3 * i, pal.entry[i].rgb, 3);
    memcpy(px + 3 * pal.n, data + size - 3 * extra, 3 * extra);
    st = cog_palette_map(&ctx, &pal, 1, px, npix, 3, lab, NULL, "image.png");
    if (st != COG_OK)
        fuzz_fail("nearest mapping failed: %s", ctx.message);
    for (size_t i = 0; i < npix; i++) {
        int e = exact(&pal, px + 3 * i);
        int32_t want = e >= 0 ? pal.entry[e].label : nearest(&pal, px + 3 * i);
        if (lab[i] != want)
            fuzz_fail("pixel %zu mapped to %d, the palette says %d", i, (int)lab[i], (int)want);
    }
    bool all_known = true;
    for (size_t i = 0; i < npix; i++)
        all_known = all_known && exact(&pal, px + 3 * i) >= 0;
    st = cog_palette_map(&ctx, &pal, 0, px, npix, 3, lab, NULL, "image.png");
    if (all_known ? st != COG_OK : st == COG_OK || !strstr(ctx.message, "image.png"))
        fuzz_fail("exact mapping: %s (%s) with %s colours", cog_status_string(st), ctx.message,
                  all_known ? "only palette" : "foreign");
    free(px);
    free(lab);
    cog_palette_free(&pal);
    return 0;
}
