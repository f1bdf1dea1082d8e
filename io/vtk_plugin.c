/*
 * vtk_plugin.c: the entry point of libcogmesh_vtk.so, the VTK plugin
 * (vtk_reader.cpp, vtk_writer.cpp, vtk_legacy_writer.cpp): its table of
 * functions for the library's loader (plugin_private.h).
 */
#include "plugin_private.h"

static const cog_vtk_calls calls = {
    .head = {COG_PLUGIN_ABI, sizeof(cog_vtk_calls)},
    .read_volume = cog_vtk_read_volume,
    .write_vtu = cog_write_vtu_opt,
    .write_vtk_legacy = cog_write_vtk_legacy_opt,
    .read_mesh = cog_vtk_read_mesh,
};

const void *cog_vtk_plugin_entry(const cog_plugin_host *host)
{
    return cog_plugin_host_set(host) ? &calls : NULL;
}
