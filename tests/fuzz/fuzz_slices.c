/*
 * fuzz_slices.c: stacks of single-page slices (a folder, or a pattern with
 * "*"). The input's first byte chooses the slice format (TIFF through
 * libtiff, PNG through OpenImageIO) and folder or pattern; the rest is cut
 * at every "SLICE--" into up to 8 slice files named slice_1, slice_2, ...
 * (natural order), so that mutations of one slice, a slice of another size
 * or type and a missing slice all occur.
 */
#include "fuzz_common.h"

#include <stdio.h>
#include <string.h>

#define SEPARATOR "SLICE--"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size < 1)
        return 0;
    uint8_t mode = data[0];
    const char *ext = mode & 1 ? "png" : "tif";
    const char *dir = fuzz_fresh_subdir("slices");
    char folder[4096];
    snprintf(folder, sizeof folder, "%s", dir);
    const uint8_t *p = data + 1, *end = data + size;
    size_t sep = strlen(SEPARATOR);
    for (int k = 1; k <= 8 && p <= end; k++) {
        const uint8_t *q = p;
        while (q + sep <= end && memcmp(q, SEPARATOR, sep) != 0)
            q++;
        if (q + sep > end)
            q = end;
        char name[64];
        snprintf(name, sizeof name, "slices/slice_%d.%s", k, ext);
        fuzz_write(name, p, (size_t)(q - p));
        p = q + sep;
    }
    char input[4200];
    if (mode & 2)
        snprintf(input, sizeof input, "%s/slice_*.%s", folder, ext);
    else
        snprintf(input, sizeof input, "%s", folder);
    cog_read_options o;
    cog_read_options_init(&o);
    o.threads = 1;
    cog_status st;
    cog_context ctx;
    fuzz_context(&ctx);
    cog_labelgrid *g = NULL;
    st = cog_read_labels(&ctx, input, &o, &g);
    /* A slice's own fault may be told by that slice's name (which holds the folder's). */
    fuzz_check_read(folder, st, &ctx, g);
    cog_labelgrid_free(g);
    return 0;
}
