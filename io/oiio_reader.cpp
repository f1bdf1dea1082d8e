// oiio_reader.cpp: the extern "C" shim that reads single-page 2D images
// (PNG, JPEG, BMP, GIF, PNM, ... and colour TIFF) through OpenImageIO.
// Every exception stops here and becomes a cog_status with a message.
// A PNG's metric pHYs, which OpenImageIO turns into pixels per inch, is
// read from the file. A grey PNG below 8 bits is widened as PNG defines it
// (bit replication: a 1-bit 1 is 255), as ImageMagick relies on when it
// stores a 0/255 mask in one bit.
#include "shim_message.h"
#include "io_private.h"

#include <OpenImageIO/imageio.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <sys/stat.h>
#include <vector>

namespace {

using cog_shim::fail;

cog_status open_input(cog_context *ctx, const char *path, std::unique_ptr<OIIO::ImageInput> &in)
{
    struct stat sb;
    if (stat(path, &sb) != 0)
        return fail(ctx, COG_ERR_IO, std::string(path) + ": cannot open the file: " + std::strerror(errno));
    if (!S_ISREG(sb.st_mode))
        return fail(ctx, COG_ERR_IO, std::string(path) + ": expected an image file, found a directory or special file");
    if (sb.st_size == 0)
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected an image file, found an empty file");
    in = OIIO::ImageInput::open(path);
    if (!in) {
        std::string why = OIIO::geterror();
        if (why.empty())
            why = "no reader recognises it";
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected an image file, found one that cannot be read (" + why + ")");
    }
    return COG_OK;
}

// What OpenImageIO's spec of a PNG does not keep: whether its pHYs
// resolution is metric (OpenImageIO 2.4 reports every pHYs in pixels per
// inch). Read from the chunks before the first IDAT.
struct png_facts {
    double ppm[2] = {0, 0};         // pixels per metre along x and y, 0 if not metric
};

uint32_t be32(const unsigned char *p)
{
    return (uint32_t)p[0] << 24 | (uint32_t)p[1] << 16 | (uint32_t)p[2] << 8 | (uint32_t)p[3];
}

png_facts png_facts_of(const char *path)
{
    png_facts f;
    std::FILE *in = std::fopen(path, "rb");
    if (!in)
        return f;
    unsigned char h[33];
    if (std::fread(h, 1, sizeof h, in) == sizeof h && std::memcmp(h, "\x89PNG\r\n\x1a\n", 8) == 0 &&
        std::memcmp(h + 12, "IHDR", 4) == 0) {
        // Chunks after IHDR (8 + 25 bytes): length, type, data, CRC.
        for (int chunk = 0; chunk < 256; chunk++) {
            unsigned char c[8];
            if (std::fread(c, 1, 8, in) != 8 || std::memcmp(c + 4, "IDAT", 4) == 0 || std::memcmp(c + 4, "IEND", 4) == 0)
                break;
            uint32_t len = be32(c);
            if (std::memcmp(c + 4, "pHYs", 4) == 0 && len == 9) {
                unsigned char d[9];
                if (std::fread(d, 1, 9, in) == 9 && d[8] == 1) {
                    f.ppm[0] = be32(d);
                    f.ppm[1] = be32(d + 4);
                }
                break;
            }
            if (len > 0x7fffffffu || std::fseek(in, (long)len + 4, SEEK_CUR) != 0)
                break;
        }
    }
    std::fclose(in);
    return f;
}

} // namespace

extern "C" cog_status cog_oiio_info(cog_context *ctx, const char *path, cog_image_info *info)
{
    try {
        std::memset(info, 0, sizeof *info);
        std::unique_ptr<OIIO::ImageInput> in;
        cog_status st = open_input(ctx, path, in);
        if (st != COG_OK)
            return st;
        const OIIO::ImageSpec &spec = in->spec();
        if (spec.width <= 0 || spec.height <= 0 || spec.depth > 1)
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected a 2D image, found " +
                        std::to_string(spec.width) + " x " + std::to_string(spec.height) + " x " +
                        std::to_string(spec.depth));
        if (spec.nchannels < 1 || spec.nchannels > 4)
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected 1 to 4 channels, found " +
                        std::to_string(spec.nchannels));
        info->w = spec.width;
        info->h = spec.height;
        info->pages = 1;
        info->channels = spec.nchannels;
        OIIO::TypeDesc t = spec.format;
        info->bits = (int)t.size() * 8;
        info->kind = COG_PIXEL_INT;
        switch (t.basetype) {
        case OIIO::TypeDesc::UINT8: info->type = COG_SAMPLE_U8; break;
        case OIIO::TypeDesc::INT8: info->type = COG_SAMPLE_I8; break;
        case OIIO::TypeDesc::UINT16: info->type = COG_SAMPLE_U16; break;
        case OIIO::TypeDesc::INT16: info->type = COG_SAMPLE_I16; break;
        case OIIO::TypeDesc::UINT32: info->type = COG_SAMPLE_U32; break;
        case OIIO::TypeDesc::INT32: info->type = COG_SAMPLE_I32; break;
        case OIIO::TypeDesc::HALF:
        case OIIO::TypeDesc::FLOAT:
        case OIIO::TypeDesc::DOUBLE:
            info->kind = COG_PIXEL_FLOAT;
            info->type = COG_SAMPLE_I32;
            break;
        default:
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected integer or float samples, found " +
                        t.c_str());
        }
        // Only a metric resolution is taken as physical spacing: an inch
        // resolution in such files is nearly always a display default.
        std::string unit = spec.get_string_attribute("ResolutionUnit");
        float xr = spec.get_float_attribute("XResolution", 0.0f);
        float yr = spec.get_float_attribute("YResolution", 0.0f);
        if (std::strcmp(in->format_name(), "png") == 0) {
            png_facts pf = png_facts_of(path);
            unit = pf.ppm[0] > 0 && pf.ppm[1] > 0 ? "cm" : "";
            xr = (float)(pf.ppm[0] / 100.0);
            yr = (float)(pf.ppm[1] / 100.0);
        }
        if (unit == "cm" && xr > 0 && yr > 0 && std::isfinite(xr) && std::isfinite(yr)) {
            info->spacing[0] = 10.0 / xr;
            info->spacing[1] = 10.0 / yr;
            info->have_spacing[0] = info->have_spacing[1] = 1;
            std::snprintf(info->unit, sizeof info->unit, "mm");
        }
        if (in->seek_subimage(1, 0))
            return fail(ctx, COG_ERR_FORMAT, std::string(path) +
                        ": expected a single image, found several subimages (give a multi-page TIFF as a stack)");
        in->close();
        return COG_OK;
    } catch (const std::exception &e) {
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": cannot be read: " + e.what());
    } catch (...) {
        return fail(ctx, COG_ERR_INTERNAL, std::string(path) + ": unexpected failure while reading");
    }
}

extern "C" cog_status cog_oiio_read_grey(cog_context *ctx, const char *path, const cog_image_info *info,
                                         int32_t *dst)
{
    try {
        std::unique_ptr<OIIO::ImageInput> in;
        cog_status st = open_input(ctx, path, in);
        if (st != COG_OK)
            return st;
        const OIIO::ImageSpec &spec = in->spec();
        if (spec.width != info->w || spec.height != info->h)
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": changed while being read");
        size_t n = (size_t)info->w * (size_t)info->h;
        if (info->kind == COG_PIXEL_FLOAT) {
            // Float to double is not normalised: values arrive as stored.
            std::vector<double> buf(n);
            if (!in->read_image(0, 0, 0, 1, OIIO::TypeDesc::DOUBLE, buf.data()))
                return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected readable pixels, found: " + in->geterror());
            for (size_t i = 0; i < n; i++) {
                st = cog_float_label(ctx, path, buf[i], i, &dst[i]);
                if (st != COG_OK)
                    return st;
            }
            return COG_OK;
        }
        // Integer samples are read in their own type: a conversion would
        // normalise them to [0, 1].
        OIIO::TypeDesc t = spec.format;
        std::vector<unsigned char> buf(n * t.size());
        if (!in->read_image(0, 0, 0, 1, t, buf.data()))
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected readable pixels, found: " + in->geterror());
        const unsigned char *b = buf.data();
        for (size_t i = 0; i < n; i++) {
            int64_t v = 0;
            switch (t.basetype) {
            case OIIO::TypeDesc::UINT8: v = b[i]; break;
            case OIIO::TypeDesc::INT8: v = (int8_t)b[i]; break;
            case OIIO::TypeDesc::UINT16: { uint16_t x; std::memcpy(&x, b + 2 * i, 2); v = x; break; }
            case OIIO::TypeDesc::INT16: { int16_t x; std::memcpy(&x, b + 2 * i, 2); v = x; break; }
            case OIIO::TypeDesc::UINT32: { uint32_t x; std::memcpy(&x, b + 4 * i, 4); v = x; break; }
            case OIIO::TypeDesc::INT32: { int32_t x; std::memcpy(&x, b + 4 * i, 4); v = x; break; }
            default:
                return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected integer samples, found " + t.c_str());
            }
            if (v > 2147483647)
                return fail(ctx, COG_ERR_LIMIT, std::string(path) + ": expected labels up to 2147483647, found " +
                            std::to_string(v) + " at pixel " + std::to_string(i));
            dst[i] = (int32_t)v;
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

extern "C" cog_status cog_oiio_read_rgb(cog_context *ctx, const char *path, const cog_image_info *info,
                                        uint8_t *dst)
{
    try {
        std::unique_ptr<OIIO::ImageInput> in;
        cog_status st = open_input(ctx, path, in);
        if (st != COG_OK)
            return st;
        const OIIO::ImageSpec &spec = in->spec();
        if (spec.width != info->w || spec.height != info->h || spec.nchannels < 3)
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": changed while being read");
        if (!in->read_image(0, 0, 0, 3, OIIO::TypeDesc::UINT8, dst))
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected readable pixels, found: " + in->geterror());
        return COG_OK;
    } catch (const std::bad_alloc &) {
        return fail(ctx, COG_ERR_NOMEM, std::string(path) + ": out of memory while reading pixels");
    } catch (const std::exception &e) {
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": cannot be read: " + e.what());
    } catch (...) {
        return fail(ctx, COG_ERR_INTERNAL, std::string(path) + ": unexpected failure while reading");
    }
}
