/*
 * oiio_plugin.c: the entry point of libcogmesh_oiio.so, the OpenImageIO
 * plugin (oiio_reader.cpp, float_reader.cpp, oiio_writer.cpp): its table
 * of functions for the library's loader (plugin_private.h).
 */
#include "plugin_private.h"

static const cog_oiio_calls calls = {
    .head = {COG_PLUGIN_ABI, sizeof(cog_oiio_calls)},
    .info = cog_oiio_info,
    .read_grey = cog_oiio_read_grey,
    .read_rgb = cog_oiio_read_rgb,
    .read_thresholded = cog_oiio_read_thresholded,
    .read_values = cog_oiio_read_values,
    .write_image_rgb = cog_write_image_rgb,
    .write_image_gray = cog_write_image_gray,
};

const void *cog_oiio_plugin_entry(const cog_plugin_host *host)
{
    return cog_plugin_host_set(host) ? &calls : NULL;
}
