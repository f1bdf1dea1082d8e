/*
 * nifti_header.c: the NIfTI-1 header (348 bytes, either byte order, plain
 * or gzip-compressed) checked before VTK reads the file, as MetaImage and
 * NRRD headers are (meta_header.c): VTK 9.1's reader trusts fields that a
 * damaged file gets wrong (it faults on some), so the fields it relies on
 * are checked here and a bad file is refused with one sentence. Geometry
 * and samples are still taken from VTK's reading (vtk_reader.cpp).
 */
#include "io_private.h"
#include "util_private.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <zlib.h>

enum { NIFTI_HEADER = 348 };

static int16_t i16_at(const uint8_t *p, bool swap)
{
    uint16_t v = swap ? (uint16_t)(p[0] << 8 | p[1]) : (uint16_t)(p[1] << 8 | p[0]);
    return (int16_t)v;
}

static int32_t i32_at(const uint8_t *p, bool swap)
{
    uint32_t v = 0;
    for (int i = 0; i < 4; i++)
        v |= (uint32_t)p[swap ? 3 - i : i] << (8 * i);
    return (int32_t)v;
}

static float f32_at(const uint8_t *p, bool swap)
{
    uint32_t u = (uint32_t)i32_at(p, swap);
    float f;
    memcpy(&f, &u, 4);
    return f;
}

/* Bits per voxel of every NIfTI-1 datatype; 0 for a code the standard
 * does not define (VTK 9.1 faults on some). Those cogmesh cannot read are
 * refused later, by name. */
static int datatype_bits(int code)
{
    switch (code) {
    case 1: return 1;
    case 2: case 256: return 8;
    case 4: case 512: return 16;
    case 128: return 24;
    case 8: case 16: case 768: case 2304: return 32;
    case 32: case 64: case 1024: case 1280: return 64;
    case 1536: case 1792: return 128;
    case 2048: return 256;
    }
    return 0;
}

cog_status cog_nifti_header_check(cog_context *ctx, const char *path)
{
    struct stat sb;
    if (stat(path, &sb) == 0 && S_ISREG(sb.st_mode) && sb.st_size == 0)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a NIfTI file, found an empty file", path);
    gzFile f = gzopen(path, "rb");
    if (!f)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno ? errno : ENOMEM));
    uint8_t h[NIFTI_HEADER];
    int got = gzread(f, h, NIFTI_HEADER);
    gzclose(f);
    if (got < NIFTI_HEADER)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a NIfTI-1 header of %d bytes, found %s", path, NIFTI_HEADER,
                        got < 0 ? "unreadable (corrupt compressed) data" : "a shorter file");
    bool swap;
    if (i32_at(h, false) == NIFTI_HEADER)
        swap = false;
    else if (i32_at(h, true) == NIFTI_HEADER)
        swap = true;
    else
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a NIfTI-1 file (header size 348), found %d", path,
                        (int)i32_at(h, false));
    if (memcmp(h + 344, "ni1", 4) == 0)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected a single-file NIfTI-1 image (magic \"n+1\"), found the header of a .hdr/.img "
                        "pair (\"ni1\")", path);
    if (memcmp(h + 344, "n+1", 4) != 0)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected the NIfTI-1 magic \"n+1\", found bytes %02x %02x %02x %02x (an Analyze "
                        "or damaged header)", path, h[344], h[345], h[346], h[347]);
    int nd = i16_at(h + 40, swap);
    if (nd < 1 || nd > 7)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected dim[0] from 1 to 7, found %d", path, nd);
    for (int d = 1; d <= nd; d++)
        if (i16_at(h + 40 + 2 * d, swap) < 1)
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected positive dimensions, found dim[%d] = %d", path, d,
                            (int)i16_at(h + 40 + 2 * d, swap));
    int type = i16_at(h + 70, swap), bits = i16_at(h + 72, swap);
    if (!datatype_bits(type))
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a NIfTI-1 datatype, found code %d, which the standard does "
                        "not define", path, type);
    if (bits != datatype_bits(type))
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected bitpix %d for datatype %d, found %d", path,
                        datatype_bits(type), type, bits);
    for (int d = 0; d <= nd; d++)
        if (!isfinite(f32_at(h + 76 + 4 * d, swap)))
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected finite voxel sizes, found pixdim[%d] = %g", path, d,
                            (double)f32_at(h + 76 + 4 * d, swap));
    float off = f32_at(h + 108, swap);
    if (!(off >= NIFTI_HEADER + 4) || off > 1e15f || off != floorf(off))
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s: expected the samples to start at a whole byte offset of at least 352, found vox_offset %g",
                        path, (double)off);
    return COG_OK;
}
