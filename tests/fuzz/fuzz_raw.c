/*
 * fuzz_raw.c: raw volumes (--dims, --type, --big-endian, --header-bytes).
 * The input's first five bytes choose the dimensions (1 to 16 each), the
 * sample type and byte order, and the header length; the rest is the file.
 * With the low bit of the fifth byte set the file is cut or padded to the
 * size the options expect, so that most inputs reach the samples; else it
 * is taken as it is, and a size other than expected must be refused.
 */
#include "fuzz_common.h"

#include <stdlib.h>
#include <string.h>

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_bytes b = {data, size, 0};
    cog_read_options o;
    cog_read_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.raw_dims[d] = 1 + fuzz_u8(&b) % 16;
    uint8_t t = fuzz_u8(&b), h = fuzz_u8(&b);
    o.raw_type = (cog_sample_type)(t % 6);
    o.raw_big_endian = (t >> 3) & 1;
    o.raw_header = (size_t)(h >> 1) % 64;
    if (t & 0x80) {
        o.nthreshold = 1;
        o.threshold[0] = 1.5;
    }
    size_t bs = o.raw_type <= COG_SAMPLE_I8 ? 1 : o.raw_type <= COG_SAMPLE_I16 ? 2 : 4;
    size_t want = o.raw_header + bs * (size_t)o.raw_dims[0] * (size_t)o.raw_dims[1] * (size_t)o.raw_dims[2];
    const uint8_t *body = data + b.at;
    size_t n = size - b.at;
    uint8_t *buf = NULL;
    if (h & 1) {
        buf = calloc(want ? want : 1, 1);
        if (!buf)
            fuzz_fail("out of memory");
        memcpy(buf, body, n < want ? n : want);
        body = buf;
        n = want;
    }
    cog_status st;
    cog_labelgrid *g = fuzz_read(fuzz_write("input.raw", body, n), &o, &st);
    if (g && n != want)
        fuzz_fail("a raw file of %zu bytes was read where %zu are expected", n, want);
    if (g && !o.nthreshold) {
        /* Every sample decoded in the byte order asked for. */
        for (size_t i = 0, nv = cog_labelgrid_voxels(g); i < nv; i++) {
            const uint8_t *s = body + o.raw_header + i * bs;
            uint32_t u = 0;
            for (size_t k = 0; k < bs; k++)
                u |= (uint32_t)s[o.raw_big_endian ? bs - 1 - k : k] << (8 * k);
            int32_t v = o.raw_type == COG_SAMPLE_I8    ? (int8_t)u
                      : o.raw_type == COG_SAMPLE_I16   ? (int16_t)u
                                                       : (int32_t)u;
            if (cog_labelgrid_get(g, i) != v)
                fuzz_fail("raw sample %zu read as %d, the file holds %d", i, (int)cog_labelgrid_get(g, i), (int)v);
        }
    }
    cog_labelgrid_free(g);
    free(buf);
    return 0;
}
