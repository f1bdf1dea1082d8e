/*
 * fuzz_read.c: one reader of cog_read_labels on arbitrary bytes. Built once
 * per format with FUZZ_EXT naming the file's extension (".tif", ".nii",
 * ".mha", ".nrrd", ".inr", ".png", ".jpg"); FUZZ_GZ also reads the same
 * bytes gzip-compressed (".nii.gz", ".inr.gz") and requires both reads to
 * agree. The input is read as it is, then again with thresholds (the
 * intensity path of every grey reader, which also takes floats).
 */
#include "fuzz_common.h"

#include <string.h>

#ifndef FUZZ_EXT
#error "FUZZ_EXT names the extension of the format under test"
#endif

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    cog_read_options o;
    cog_read_options_init(&o);
    cog_status st;
    const char *path = fuzz_write("input" FUZZ_EXT, data, size);
    cog_labelgrid *g = fuzz_read(path, &o, &st);
#ifdef FUZZ_GZ
    if (size <= (1u << 20)) {
        cog_status stz;
        const char *pz = fuzz_write_gz("input" FUZZ_EXT ".gz", data, size);
        cog_labelgrid *gz = fuzz_read(pz, &o, &stz);
        if (g && gz)
            fuzz_same_grid("plain and gzip-compressed", g, gz);
        else if (gz)
            fuzz_fail("the gzip-compressed file was read, the plain one refused");
        cog_labelgrid_free(gz);
    }
#endif
    /* Thresholds also open floating-point images that are not integral. */
    {
        cog_labelgrid_free(g);
        o.nthreshold = 2;
        o.threshold[0] = 0.5;
        o.threshold[1] = 100.0;
        g = fuzz_read(fuzz_write("input" FUZZ_EXT, data, size), &o, &st);
        if (g)
            for (size_t i = 0, n = cog_labelgrid_voxels(g); i < n; i++)
                if (cog_labelgrid_get(g, i) < 0 || cog_labelgrid_get(g, i) > 2)
                    fuzz_fail("thresholded voxel %zu has label %d", i, (int)cog_labelgrid_get(g, i));
        cog_labelgrid_free(g);
    }
    return 0;
}
