/*
 * world_frame.c: the anatomical world frame an input's coordinates are in,
 * and moving a mesh from one frame into another. NIfTI defines its world
 * as RAS (x grows toward the patient's right, y toward anterior, z toward
 * superior) whenever a qform or sform is given; DICOM, ITK (so MetaImage) and 3D Slicer's NRRD files use LPS; a
 * NRRD file names its own in the space field. RAS and LPS differ by the
 * sign of x and y, a rotation by 180 degrees about z, so a mesh moved
 * between them keeps its orientation; a frame that differs in one axis
 * (LAS) is a reflection, and the cells are reordered to stay positive.
 */
#include "io_private.h"
#include "util_private.h"

#include <ctype.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>
#include <zlib.h>

static void set_frame(cog_image_meta *meta, const char *frame, const char *source)
{
    snprintf(meta->frame, sizeof meta->frame, "%s", frame);
    snprintf(meta->frame_source, sizeof meta->frame_source, "%s", source);
}

static uint32_t u32(const unsigned char *p, bool swap)
{
    uint32_t v = (uint32_t)p[0] | (uint32_t)p[1] << 8 | (uint32_t)p[2] << 16 | (uint32_t)p[3] << 24;
    return swap ? __builtin_bswap32(v) : v;
}

static int16_t s16(const unsigned char *p, bool swap)
{
    uint16_t v = (uint16_t)(p[0] | p[1] << 8);
    return (int16_t)(swap ? __builtin_bswap16(v) : v);
}

/* The header is read again here (it is small), from the file as the
 * reader saw it: gzread passes an uncompressed file through. */
void cog_nifti_frame(const char *path, cog_image_meta *meta)
{
    unsigned char hd[540];
    memset(hd, 0, sizeof hd);
    gzFile z = gzopen(path, "rb");
    int got = z ? gzread(z, hd, sizeof hd) : -1;
    if (z)
        gzclose(z);
    /* Little-endian reading of sizeof_hdr: 348 (NIfTI-1) or 540 (NIfTI-2), either byte order. */
    uint32_t size = got >= 4 ? u32(hd, false) : 0;
    bool swap = size == 0x5c010000u || size == 0x1c020000u;
    if (swap)
        size = __builtin_bswap32(size);
    int qform = 0, sform = 0;
    if (size == 348 && got >= 348) {
        qform = s16(hd + 252, swap);
        sform = s16(hd + 254, swap);
    } else if (size == 540 && got >= 540) {
        qform = (int32_t)u32(hd + 344, swap);
        sform = (int32_t)u32(hd + 348, swap);
    }
    if (sform > 0)
        set_frame(meta, "RAS", "NIfTI sform (NIfTI's world is RAS)");
    else if (qform > 0)
        set_frame(meta, "RAS", "NIfTI qform (NIfTI's world is RAS)");
    else
        set_frame(meta, "", "a NIfTI file without qform and sform has no world frame");
}

void cog_nrrd_frame(const char *space, cog_image_meta *meta)
{
    static const struct { const char *space, *frame; } spaces[] = {
        {"right-anterior-superior", "RAS"}, {"left-anterior-superior", "LAS"}, {"left-posterior-superior", "LPS"},
        {"right-anterior-superior-time", "RAS"}, {"left-anterior-superior-time", "LAS"},
        {"left-posterior-superior-time", "LPS"}, {"RAS", "RAS"}, {"LAS", "LAS"}, {"LPS", "LPS"},
        {"RAST", "RAS"}, {"LAST", "LAS"}, {"LPST", "LPS"}};
    char source[160];
    if (!space[0]) {
        set_frame(meta, "", "a NRRD file without a space field has no world frame");
        return;
    }
    snprintf(source, sizeof source, "NRRD space: %.100s", space);
    for (size_t i = 0; i < sizeof spaces / sizeof spaces[0]; i++)
        if (strcasecmp(space, spaces[i].space) == 0) {
            set_frame(meta, spaces[i].frame, source);
            return;
        }
    /* scanner-xyz, 3D-right-handed, ...: a frame, but not an anatomical one. */
    set_frame(meta, space, source);
}

int cog_frame_signs(const char *frame, int sign[3])
{
    static const char pos[3] = {'R', 'A', 'S'}, neg[3] = {'L', 'P', 'I'};
    if (!frame || strlen(frame) != 3)
        return 0;
    for (int d = 0; d < 3; d++) {
        int c = toupper((unsigned char)frame[d]);
        /* Only frames whose axes are R/L, A/P, S/I in this order: the
         * voxel grid is axis-aligned, so axes are not permuted here. */
        if (c == pos[d])
            sign[d] = 1;
        else if (c == neg[d])
            sign[d] = -1;
        else
            return 0;
    }
    return 1;
}

cog_status cog_mesh_convert_frame(cog_context *ctx, cog_mesh *m, const char *from, const char *to)
{
    int a[3], b[3];
    if (!cog_frame_signs(from, a) || !cog_frame_signs(to, b))
        return cog_fail(ctx, COG_ERR_ARG, "cannot move a mesh from the frame \"%s\" into \"%s\": expected "
                        "anatomical frames (RAS, LPS, LAS, ...)", from ? from : "", to ? to : "");
    int flip[3], flips = 0;
    for (int d = 0; d < 3; d++) {
        flip[d] = a[d] != b[d];
        flips += flip[d];
    }
    for (cog_index v = 0; v < m->nvertex; v++)
        for (int d = 0; d < 3; d++)
            if (flip[d] && m->xyz[3 * (size_t)v + d] != 0)
                m->xyz[3 * (size_t)v + d] = -m->xyz[3 * (size_t)v + d];
    /* In 2D only x and y count; a flipped z leaves the plane as it is. */
    int inplane = m->dim == 2 ? flip[0] + flip[1] : flips;
    if (inplane % 2 == 1) {
        int K = m->dim + 1, F = m->dim;
        for (cog_index c = 0; c < m->ncell; c++) {
            cog_index *p = m->cells + (size_t)K * c, t = p[0];
            p[0] = p[1];
            p[1] = t;
        }
        for (cog_index f = 0; f < m->nfacet; f++) {
            cog_index *p = m->facets + (size_t)F * f, t = p[0];
            p[0] = p[1];
            p[1] = t;
        }
    }
    return COG_OK;
}

cog_status cog_scalar_grid_convert_frame(cog_context *ctx, cog_scalar_grid *s, const char *from, const char *to)
{
    int a[3], b[3];
    if (!cog_frame_signs(from, a) || !cog_frame_signs(to, b))
        return cog_fail(ctx, COG_ERR_ARG, "cannot move an image from the frame \"%s\" into \"%s\": expected "
                        "anatomical frames (RAS, LPS, LAS, ...)", from ? from : "", to ? to : "");
    const size_t n[3] = {(size_t)s->nx, (size_t)s->ny, (size_t)s->nz};
    const size_t stride[3] = {1, n[0], n[0] * n[1]};
    for (int d = 0; d < 3; d++) {
        if (a[d] == b[d])
            continue;
        /* The sample at the far end along d comes first: reverse each line along d. */
        size_t lines = n[0] * n[1] * n[2] / n[d];
        for (size_t l = 0; l < lines; l++) {
            size_t rest = l, start = 0;
            for (int e = 0; e < 3; e++) {
                if (e == d)
                    continue;
                start += (rest % n[e]) * stride[e];
                rest /= n[e];
            }
            for (size_t i = 0, j = n[d] - 1; i < j; i++, j--) {
                double t = s->value[start + i * stride[d]];
                s->value[start + i * stride[d]] = s->value[start + j * stride[d]];
                s->value[start + j * stride[d]] = t;
            }
        }
        s->origin[d] = -(s->origin[d] + (double)(n[d] - 1) * s->spacing[d]);
        if (s->origin[d] == 0)
            s->origin[d] = 0;
    }
    return COG_OK;
}
