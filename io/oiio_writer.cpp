/*
 * oiio_writer.cpp: the thin extern "C" shim that writes 2D images (PNG,
 * BMP, JPEG, ...) through OpenImageIO. Every exception is caught here and
 * becomes a status with one sentence; nothing else in the project sees C++.
 */
#include "image_write.h"

extern "C" {
#include "util_private.h"
}

#include <OpenImageIO/imageio.h>

#include <cctype>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <unistd.h>
#include <vector>

namespace {

cog_status write_pixels(cog_context *ctx, const char *path, int32_t w, int32_t h, int channels,
                        OIIO::TypeDesc type, const void *pixels)
{
    std::unique_ptr<OIIO::ImageOutput> out = OIIO::ImageOutput::create(path);
    if (!out) {
        std::string e = OIIO::geterror();
        return cog_fail(ctx, COG_ERR_ARG, "%s: OpenImageIO has no writer for this extension%s%s", path,
                        e.empty() ? "" : ": ", e.c_str());
    }
    char tmp[4096];
    int fd = -1;
    cog_status st = cog_temp_create(ctx, path, tmp, sizeof tmp, &fd);
    if (st != COG_OK)
        return st;
    close(fd);
    OIIO::ImageSpec spec(w, h, channels, type);
    bool ok = out->open(tmp, spec) && out->write_image(type, pixels);
    ok = out->close() && ok;
    if (!ok) {
        std::string e = out->geterror();
        std::remove(tmp);
        return cog_fail(ctx, COG_ERR_IO, "%s: OpenImageIO failed to write it: %s", path,
                        e.empty() ? "no reason given" : e.c_str());
    }
    return cog_temp_commit(ctx, tmp, path);
}

bool has_ext(const char *path, const char *ext)
{
    const char *dot = std::strrchr(path, '.');
    if (!dot)
        return false;
    std::string e(dot + 1);
    for (char &c : e)
        c = (char)std::tolower((unsigned char)c);
    return e == ext;
}

} // namespace

extern "C" cog_status cog_write_image_rgb(cog_context *ctx, const char *path, int32_t w, int32_t h,
                                          int channels, const uint8_t *pixels)
{
    if (w <= 0 || h <= 0 || (channels != 1 && channels != 3 && channels != 4))
        return cog_fail(ctx, COG_ERR_ARG,
                        "%s: expected a positive size and 1, 3 or 4 channels, found %d x %d with %d channels",
                        path, (int)w, (int)h, channels);
    try {
        return write_pixels(ctx, path, w, h, channels, OIIO::TypeDesc::UINT8, pixels);
    } catch (const std::exception &e) {
        return cog_fail(ctx, COG_ERR_IO, "%s: OpenImageIO failed: %s", path, e.what());
    } catch (...) {
        return cog_fail(ctx, COG_ERR_IO, "%s: OpenImageIO failed with an unknown exception", path);
    }
}

extern "C" cog_status cog_write_image_gray(cog_context *ctx, const char *path, const cog_labelgrid *g,
                                           cog_sample_type type)
{
    if (g->nz != 1)
        return cog_fail(ctx, COG_ERR_ARG, "%s: a grey image holds one slice, but the grid has %d", path,
                        (int)g->nz);
    if (type != COG_SAMPLE_U8 && type != COG_SAMPLE_U16)
        return cog_fail(ctx, COG_ERR_ARG, "%s: grey images are written as uint8 or uint16, not %s", path,
                        cog_sample_type_name(type));
    if (type == COG_SAMPLE_U16 && (has_ext(path, "bmp") || has_ext(path, "jpg") || has_ext(path, "jpeg")))
        return cog_fail(ctx, COG_ERR_ARG, "%s: this format holds 8-bit samples only, not uint16", path);
    cog_status st = cog_check_labels_fit(ctx, path, g, type);
    if (st != COG_OK)
        return st;
    try {
        size_t n = (size_t)g->nx * (size_t)g->ny;
        if (type == COG_SAMPLE_U8) {
            std::vector<uint8_t> px(n);
            for (size_t i = 0; i < n; i++)
                px[i] = (uint8_t)cog_labelgrid_get(g, i);
            return write_pixels(ctx, path, g->nx, g->ny, 1, OIIO::TypeDesc::UINT8, px.data());
        }
        std::vector<uint16_t> px(n);
        for (size_t i = 0; i < n; i++)
            px[i] = (uint16_t)cog_labelgrid_get(g, i);
        return write_pixels(ctx, path, g->nx, g->ny, 1, OIIO::TypeDesc::UINT16, px.data());
    } catch (const std::bad_alloc &) {
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate the pixel buffer", path);
    } catch (const std::exception &e) {
        return cog_fail(ctx, COG_ERR_IO, "%s: OpenImageIO failed: %s", path, e.what());
    } catch (...) {
        return cog_fail(ctx, COG_ERR_IO, "%s: OpenImageIO failed with an unknown exception", path);
    }
}
