/*
 * plugin_calls.c: the library's functions that OpenImageIO and VTK
 * implement (cog_oiio_info, ..., cog_write_image_gray, cog_vtk_read_volume, cog_vtk_read_mesh,
 * cog_write_vtu, cog_write_vtk_legacy), as callers have always called them:
 * each loads its plugin on first use and calls the plugin's function
 * through its table. When the plugin cannot be loaded the message says
 * which format needed it, from the name of the file at stake.
 */
#include "plugin_private.h"

#include <ctype.h>
#include <stdio.h>
#include <string.h>
#include <strings.h>

/* "reading PNG images" from a file name's extension. */
static const char *image_need(const char *verb, const char *path, char *buf, size_t n)
{
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(slash ? slash + 1 : path, '.');
    if (!dot || !dot[1]) {
        snprintf(buf, n, "%s images without an extension", verb);
        return buf;
    }
    dot++;
    if (strcasecmp(dot, "tif") == 0 || strcasecmp(dot, "tiff") == 0 || strcasecmp(dot, "btf") == 0) {
        snprintf(buf, n, "%s colour or floating-point TIFF images", verb);
        return buf;
    }
    char ext[16];
    size_t i = 0;
    for (; dot[i] && i + 1 < sizeof ext; i++)
        ext[i] = (char)toupper((unsigned char)dot[i]);
    ext[i] = 0;
    snprintf(buf, n, "%s %s images", verb, ext);
    return buf;
}

static const cog_oiio_calls *oiio(cog_context *ctx, const char *verb, const char *path)
{
    char need[64];
    return cog_plugin_calls(ctx, COG_PLUGIN_OIIO, path, image_need(verb, path, need, sizeof need));
}

static const cog_vtk_calls *vtk(cog_context *ctx, const char *path, const char *need)
{
    return cog_plugin_calls(ctx, COG_PLUGIN_VTK, path, need);
}

cog_status cog_oiio_info(cog_context *ctx, const char *path, cog_image_info *info)
{
    const cog_oiio_calls *c = oiio(ctx, "reading", path);
    return c ? c->info(ctx, path, info) : COG_ERR_IO;
}

cog_status cog_oiio_read_grey(cog_context *ctx, const char *path, const cog_image_info *info, int32_t *dst)
{
    const cog_oiio_calls *c = oiio(ctx, "reading", path);
    return c ? c->read_grey(ctx, path, info, dst) : COG_ERR_IO;
}

cog_status cog_oiio_read_rgb(cog_context *ctx, const char *path, const cog_image_info *info, uint8_t *dst)
{
    const cog_oiio_calls *c = oiio(ctx, "reading", path);
    return c ? c->read_rgb(ctx, path, info, dst) : COG_ERR_IO;
}

cog_status cog_oiio_read_thresholded(cog_context *ctx, const char *path, const cog_image_info *info,
                                     const cog_read_options *opt, int32_t *dst)
{
    const cog_oiio_calls *c = oiio(ctx, "reading", path);
    return c ? c->read_thresholded(ctx, path, info, opt, dst) : COG_ERR_IO;
}

cog_status cog_oiio_read_values(cog_context *ctx, const char *path, const cog_image_info *info, double *dst)
{
    const cog_oiio_calls *c = oiio(ctx, "reading", path);
    return c ? c->read_values(ctx, path, info, dst) : COG_ERR_IO;
}

cog_status cog_write_image_rgb(cog_context *ctx, const char *path, int32_t w, int32_t h, int channels,
                               const uint8_t *pixels)
{
    const cog_oiio_calls *c = oiio(ctx, "writing", path);
    return c ? c->write_image_rgb(ctx, path, w, h, channels, pixels) : COG_ERR_IO;
}

cog_status cog_write_image_gray(cog_context *ctx, const char *path, const cog_labelgrid *g, cog_sample_type type)
{
    const cog_oiio_calls *c = oiio(ctx, "writing", path);
    return c ? c->write_image_gray(ctx, path, g, type) : COG_ERR_IO;
}

cog_status cog_vtk_read_volume(cog_context *ctx, const char *path, cog_medical_format fmt,
                               const cog_read_options *opt, cog_labelgrid **out)
{
    *out = NULL;
    const char *need = fmt == COG_MEDICAL_NIFTI  ? "reading NIfTI volumes"
                       : fmt == COG_MEDICAL_META ? "reading MetaImage volumes"
                                                 : "reading NRRD volumes";
    const cog_vtk_calls *c = vtk(ctx, path, need);
    return c ? c->read_volume(ctx, path, fmt, opt, out) : COG_ERR_IO;
}

cog_status cog_vtk_read_mesh(cog_context *ctx, const char *path, const char *label_array, cog_mesh_input *out)
{
    memset(out, 0, sizeof *out);
    const cog_vtk_calls *c = vtk(ctx, path, COG_NEED_VTK_READ);
    return c ? c->read_mesh(ctx, path, label_array, out) : COG_ERR_IO;
}

cog_status cog_write_vtu_opt(cog_context *ctx, const char *path, const cog_mesh *m, const cog_mesh_write_options *o)
{
    const cog_vtk_calls *c = vtk(ctx, path, COG_NEED_VTU);
    return c ? c->write_vtu(ctx, path, m, o) : COG_ERR_IO;
}

cog_status cog_write_vtu(cog_context *ctx, const char *path, const cog_mesh *m)
{
    return cog_write_vtu_opt(ctx, path, m, NULL);
}

cog_status cog_write_vtk_legacy_opt(cog_context *ctx, const char *path, const cog_mesh *m,
                                    const cog_mesh_write_options *o)
{
    const cog_vtk_calls *c = vtk(ctx, path, COG_NEED_VTK);
    return c ? c->write_vtk_legacy(ctx, path, m, o) : COG_ERR_IO;
}

cog_status cog_write_vtk_legacy(cog_context *ctx, const char *path, const cog_mesh *m)
{
    return cog_write_vtk_legacy_opt(ctx, path, m, NULL);
}
