/*
 * plugin_private.h: the boundary between libcogmesh-io and its two plugins,
 * libcogmesh_oiio.so (OpenImageIO: 2D images, colour and float TIFF) and
 * libcogmesh_vtk.so (VTK: NIfTI, MetaImage, NRRD volumes; .vtu and .vtk
 * meshes). The library loads a plugin with dlopen the first time a file
 * needs it (plugin_load.c) and calls it through the table of functions the
 * plugin's entry point returns (plugin_calls.c). The plugin calls the
 * library's helpers back through the host table it is given at load
 * (plugin_host.c), so a plugin links nothing of cogmesh, has no undefined
 * cogmesh symbol and exports one symbol, its entry point.
 *
 * Host and plugins are built from the same tree. COG_PLUGIN_ABI changes
 * whenever a table here or a structure that crosses the boundary
 * (cog_context, cog_read_options, cog_image_info, cog_volume_header,
 * cog_text_header, cog_labelgrid, cog_mesh, cog_mesh_input, cog_out) changes; each side
 * checks the other's number and table size and refuses a mismatch.
 */
#ifndef COG_PLUGIN_PRIVATE_H
#define COG_PLUGIN_PRIVATE_H

#include "cogmesh_io.h"
#include "image_write.h"
#include "io_private.h"
#include "mesh_write_private.h"
#include "plugins.h"

#include <stdbool.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define COG_PLUGIN_ABI 3u

/* The first member of every table: its ABI number and its size in bytes. */
typedef struct cog_plugin_header {
    uint32_t abi;
    uint32_t size;
} cog_plugin_header;

/* What the host lends a plugin: the library functions the shims call. */
typedef struct cog_plugin_host {
    cog_plugin_header head;
    /* images (tiff_reader.c, volume_convert.c, raw_writer.c, labelgrid.c) */
    cog_status (*float_label)(cog_context *ctx, const char *path, double v, size_t index, int32_t *out);
    int32_t (*threshold_label)(const cog_read_options *opt, double v);
    cog_status (*check_labels_fit)(cog_context *ctx, const char *path, const cog_labelgrid *g,
                                   cog_sample_type type);
    const char *(*sample_type_name)(cog_sample_type t);
    cog_status (*temp_create)(cog_context *ctx, const char *path, char *tmp, size_t tmp_size, int *fd);
    cog_status (*temp_commit)(cog_context *ctx, const char *tmp, const char *path);
    /* volumes (volume_convert.c, meta_header.c) */
    void (*volume_header_init)(cog_volume_header *h);
    cog_status (*volume_check)(cog_context *ctx, const char *path, const cog_volume_header *h);
    size_t (*volume_bytes)(const cog_volume_header *h);
    cog_status (*volume_to_grid)(cog_context *ctx, const char *path, const cog_volume_header *h,
                                 const void *samples, const cog_read_options *opt, cog_labelgrid **out);
    size_t (*value_size)(cog_value_type t);
    const char *(*value_type_name)(cog_value_type t);
    void (*swap_bytes)(void *data, size_t n, size_t size);
    int (*host_big_endian)(void);
    cog_status (*meta_header_read)(cog_context *ctx, const char *path, cog_text_header *h);
    cog_status (*nrrd_header_read)(cog_context *ctx, const char *path, cog_text_header *h);
    /* checked output of the mesh writers (mesh_write.c) */
    cog_status (*out_open)(cog_context *ctx, const char *path, cog_out *o);
    void (*out_bytes)(cog_out *o, const void *p, size_t n);
    cog_status (*out_close)(cog_out *o, cog_status st);
    cog_status (*mesh_check_tables)(cog_context *ctx, const char *path, const cog_mesh *m);
} cog_plugin_host;

/* libcogmesh_oiio.so: the functions of oiio_reader.cpp, float_reader.cpp
 * and oiio_writer.cpp, with the contracts of io_private.h and
 * image_write.h. */
typedef struct cog_oiio_calls {
    cog_plugin_header head;
    cog_status (*info)(cog_context *ctx, const char *path, cog_image_info *info);
    cog_status (*read_grey)(cog_context *ctx, const char *path, const cog_image_info *info, int32_t *dst);
    cog_status (*read_rgb)(cog_context *ctx, const char *path, const cog_image_info *info, uint8_t *dst);
    cog_status (*read_thresholded)(cog_context *ctx, const char *path, const cog_image_info *info,
                                   const cog_read_options *opt, int32_t *dst);
    cog_status (*read_values)(cog_context *ctx, const char *path, const cog_image_info *info, double *dst);
    cog_status (*write_image_rgb)(cog_context *ctx, const char *path, int32_t w, int32_t h, int channels,
                                  const uint8_t *pixels);
    cog_status (*write_image_gray)(cog_context *ctx, const char *path, const cog_labelgrid *g,
                                   cog_sample_type type);
} cog_oiio_calls;

/* libcogmesh_vtk.so: the functions of vtk_reader.cpp, vtk_writer.cpp and
 * vtk_legacy_writer.cpp, with the contracts of io_private.h,
 * cogmesh_io.h and mesh_write.h. */
typedef struct cog_vtk_calls {
    cog_plugin_header head;
    cog_status (*read_volume)(cog_context *ctx, const char *path, cog_medical_format fmt,
                              const cog_read_options *opt, cog_labelgrid **out);
    cog_status (*write_vtu)(cog_context *ctx, const char *path, const cog_mesh *m, const cog_mesh_write_options *o);
    cog_status (*write_vtk_legacy)(cog_context *ctx, const char *path, const cog_mesh *m,
                                   const cog_mesh_write_options *o);
    cog_status (*read_mesh)(cog_context *ctx, const char *path, const char *label_array, cog_mesh_input *out);
} cog_vtk_calls;

/* The entry points, the only symbols a plugin exports. Each keeps host
 * (which must outlive the plugin) and returns its table (a
 * cog_oiio_calls or cog_vtk_calls), or NULL if host's ABI number or size
 * is not its own. Called once, before any call through the table. */
#define COG_PLUGIN_EXPORT __attribute__((visibility("default")))
COG_PLUGIN_EXPORT const void *cog_oiio_plugin_entry(const cog_plugin_host *host);
COG_PLUGIN_EXPORT const void *cog_vtk_plugin_entry(const cog_plugin_host *host);

/* Inside a plugin (plugin_host.c): keeps host for the forwarding
 * functions; false if its ABI number or size differs from the plugin's. */
bool cog_plugin_host_set(const cog_plugin_host *host);

/* What needs the VTK plugin, in messages (plugin_calls.c, mesh_write.c). */
#define COG_NEED_VTU "writing VTK XML (.vtu) meshes"
#define COG_NEED_VTK "writing legacy VTK (.vtk) meshes"
#define COG_NEED_VTK_READ "reading VTK (.vtu, .vtk) meshes"

/* In the library (plugin_load.c): the table of plugin id, loading it on
 * first use; NULL with the message of cog_plugin_require otherwise. */
const void *cog_plugin_calls(cog_context *ctx, cog_plugin_id id, const char *subject, const char *need);

#ifdef __cplusplus
}
#endif
#endif
