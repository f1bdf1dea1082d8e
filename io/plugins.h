/*
 * plugins.h: OpenImageIO and VTK as plugins of libcogmesh-io.
 *
 * The readers and writers that need OpenImageIO (2D images: PNG, JPEG,
 * BMP, ...; colour and floating-point TIFF) live in libcogmesh_oiio.so,
 * those that need VTK (NIfTI, MetaImage and NRRD volumes; .vtu and .vtk
 * meshes) in libcogmesh_vtk.so. Neither the library nor a program linking
 * it depends on OpenImageIO or VTK: a plugin is loaded (dlopen) the first
 * time a file needs it, once per process, and stays loaded until exit, so
 * a TIFF stack meshed to .msh never loads either. The calls of
 * cogmesh_io.h, image_write.h and mesh_write.h load what they need by
 * themselves; nothing here must be called first.
 *
 * Where a plugin is looked for, the first that exists being loaded:
 *  - $COGMESH_PLUGIN_DIR, if set and not empty: that folder only;
 *  - otherwise the folder of the running executable (the build tree, where
 *    build/cogmesh lies next to the plugins), then the install layout
 *    relative to it (bin/../lib/cogmesh, so an installed tree may be
 *    moved), then the folder chosen when cogmesh was configured
 *    (CMAKE_INSTALL_PREFIX/lib/cogmesh).
 * A plugin that is missing or does not load fails the call that needs it
 * with COG_ERR_IO and one sentence naming the file, the format that needs
 * the plugin, the plugin file tried and the loader's reason; nothing is
 * written.
 */
#ifndef COG_PLUGINS_H
#define COG_PLUGINS_H

#include "cogmesh.h"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum cog_plugin_id {
    COG_PLUGIN_OIIO = 0,   /* libcogmesh_oiio.so */
    COG_PLUGIN_VTK = 1     /* libcogmesh_vtk.so */
} cog_plugin_id;

#define COG_PLUGIN_COUNT 2

/* Short name: "oiio", "vtk". */
const char *cog_plugin_name(cog_plugin_id id);
/* File name: "libcogmesh_oiio.so", "libcogmesh_vtk.so". */
const char *cog_plugin_file(cog_plugin_id id);

/* Loads plugin id unless it is loaded (thread-safe; a failure is final
 * for the process). On failure returns COG_ERR_IO with ctx->message
 * "SUBJECT: NEED needs the LIBRARY plugin, which could not be loaded from
 * PATH: REASON", subject naming the file at stake and need what is being
 * done ("reading PNG images"). */
cog_status cog_plugin_require(cog_context *ctx, cog_plugin_id id, const char *subject, const char *need);

/* 1 if plugin id is loaded in this process, else 0. Never loads it. */
int cog_plugin_loaded(cog_plugin_id id);

#ifdef __cplusplus
}
#endif
#endif
