// float_reader.cpp: the extern "C" shim that reads floating-point grey
// images (32/64-bit float TIFF stacks, one page per OpenImageIO subimage,
// and float 2D images such as EXR or float TIFF slices) as values and turns
// them into labels through intensity thresholds, or hands them over as
// values (cog_read_values: scalar images sampled onto meshes). Integer
// images never come here: OpenImageIO would normalise them on conversion, so they are read as
// labels and classed afterwards (cog_threshold_grid).
#include "shim_message.h"
#include "io_private.h"

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

namespace {

using cog_shim::fail;

// Reads every page of path as doubles: page s into page_buffer(s), then
// on_page(s, that buffer) may judge or convert it (a status other than
// COG_OK stops the read).
template <class Buffer, class Page>
cog_status read_double_pages(cog_context *ctx, const char *path, const cog_image_info *info, Buffer page_buffer,
                             Page on_page)
{
    try {
        auto in = OIIO::ImageInput::open(path);
        if (!in) {
            std::string why = OIIO::geterror();
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected an image file, found one that cannot be read (" +
                        (why.empty() ? "no reader recognises it" : why) + ")");
        }
        for (int32_t s = 0; s < info->pages; s++) {
            if (!in->seek_subimage(s, 0))
                return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected page " + std::to_string(s + 1) +
                            " to be readable, found the file ending early");
            const OIIO::ImageSpec &spec = in->spec();
            if (spec.width != info->w || spec.height != info->h || spec.nchannels < 1)
                return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": changed while being read");
            // Float to double is not normalised: values arrive as stored.
            double *buf = page_buffer(s);
            if (!in->read_image(s, 0, 0, 1, OIIO::TypeDesc::DOUBLE, buf))
                return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": page " + std::to_string(s + 1) +
                            ": expected readable pixels, found: " + in->geterror());
            cog_status st = on_page(s, buf);
            if (st != COG_OK)
                return st;
        }
        return COG_OK;
    } catch (const std::bad_alloc &) {
        return fail(ctx, COG_ERR_NOMEM, std::string(path) + ": out of memory while reading pixels");
    } catch (const std::exception &e) {
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": cannot be read: " + e.what());
    } catch (...) {
        return fail(ctx, COG_ERR_INTERNAL, std::string(path) + ": unexpected failure while reading");
    }
}

} // namespace

extern "C" cog_status cog_oiio_read_thresholded(cog_context *ctx, const char *path, const cog_image_info *info,
                                                const cog_read_options *opt, int32_t *dst)
{
    size_t plane = (size_t)info->w * (size_t)info->h;
    std::vector<double> buf;
    try {
        buf.resize(plane);
    } catch (const std::bad_alloc &) {
        return fail(ctx, COG_ERR_NOMEM, std::string(path) + ": out of memory while reading pixels");
    }
    return read_double_pages(ctx, path, info, [&](int32_t) { return buf.data(); },
                             [&](int32_t s, const double *page) {
                                 int32_t *out = dst + plane * (size_t)s;
                                 for (size_t i = 0; i < plane; i++) {
                                     if (std::isnan(page[i]))
                                         return fail(ctx, COG_ERR_FORMAT,
                                                     std::string(path) + ": expected numbers to threshold, found NaN at sample " +
                                                         std::to_string(plane * (size_t)s + i));
                                     out[i] = cog_threshold_label(opt, page[i]);
                                 }
                                 return COG_OK;
                             });
}

extern "C" cog_status cog_oiio_read_values(cog_context *ctx, const char *path, const cog_image_info *info, double *dst)
{
    size_t plane = (size_t)info->w * (size_t)info->h;
    return read_double_pages(ctx, path, info, [&](int32_t s) { return dst + plane * (size_t)s; },
                             [](int32_t, const double *) { return COG_OK; });
}
