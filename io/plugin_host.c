/*
 * plugin_host.c: inside a plugin, the library helpers that the shims call
 * (cog_volume_to_grid, cog_out_open, cog_temp_create, ...). Each forwards
 * to the host's own function through the table the plugin was given at
 * load (plugin_private.h), so a plugin carries no copy of cogmesh and
 * links only its C++ library. cog_fail is written out here: it only
 * formats a sentence into the caller's context (as context.c does).
 *
 * host is set once by the entry point, which the library calls under
 * pthread_once before any other call into the plugin, and read-only after.
 */
#include "plugin_private.h"
#include "util_private.h"

#include <stdarg.h>
#include <stdio.h>

static const cog_plugin_host *host;

bool cog_plugin_host_set(const cog_plugin_host *h)
{
    if (!h || h->head.abi != COG_PLUGIN_ABI || h->head.size != sizeof(cog_plugin_host))
        return false;
    host = h;
    return true;
}

cog_status cog_fail(cog_context *ctx, cog_status s, const char *fmt, ...)
{
    if (ctx) {
        va_list ap;
        va_start(ap, fmt);
        vsnprintf(ctx->message, sizeof ctx->message, fmt, ap);
        va_end(ap);
    }
    return s;
}

cog_status cog_float_label(cog_context *ctx, const char *path, double v, size_t index, int32_t *out)
{
    return host->float_label(ctx, path, v, index, out);
}

int32_t cog_threshold_label(const cog_read_options *opt, double v)
{
    return host->threshold_label(opt, v);
}

cog_status cog_check_labels_fit(cog_context *ctx, const char *path, const cog_labelgrid *g, cog_sample_type type)
{
    return host->check_labels_fit(ctx, path, g, type);
}

const char *cog_sample_type_name(cog_sample_type t)
{
    return host->sample_type_name(t);
}

cog_status cog_temp_create(cog_context *ctx, const char *path, char *tmp, size_t tmp_size, int *fd)
{
    return host->temp_create(ctx, path, tmp, tmp_size, fd);
}

cog_status cog_temp_commit(cog_context *ctx, const char *tmp, const char *path)
{
    return host->temp_commit(ctx, tmp, path);
}

void cog_volume_header_init(cog_volume_header *h)
{
    host->volume_header_init(h);
}

cog_status cog_volume_check(cog_context *ctx, const char *path, const cog_volume_header *h)
{
    return host->volume_check(ctx, path, h);
}

size_t cog_volume_bytes(const cog_volume_header *h)
{
    return host->volume_bytes(h);
}

cog_status cog_volume_to_grid(cog_context *ctx, const char *path, const cog_volume_header *h, const void *samples,
                              const cog_read_options *opt, cog_labelgrid **out)
{
    return host->volume_to_grid(ctx, path, h, samples, opt, out);
}

size_t cog_value_size(cog_value_type t)
{
    return host->value_size(t);
}

const char *cog_value_type_name(cog_value_type t)
{
    return host->value_type_name(t);
}

void cog_swap_bytes(void *data, size_t n, size_t size)
{
    host->swap_bytes(data, n, size);
}

int cog_host_big_endian(void)
{
    return host->host_big_endian();
}

cog_status cog_meta_header_read(cog_context *ctx, const char *path, cog_text_header *h)
{
    return host->meta_header_read(ctx, path, h);
}

cog_status cog_nrrd_header_read(cog_context *ctx, const char *path, cog_text_header *h)
{
    return host->nrrd_header_read(ctx, path, h);
}

cog_status cog_out_open(cog_context *ctx, const char *path, cog_out *o)
{
    return host->out_open(ctx, path, o);
}

void cog_out_bytes(cog_out *o, const void *p, size_t n)
{
    host->out_bytes(o, p, n);
}

cog_status cog_out_close(cog_out *o, cog_status st)
{
    return host->out_close(o, st);
}

cog_status cog_mesh_check_tables(cog_context *ctx, const char *path, const cog_mesh *m)
{
    return host->mesh_check_tables(ctx, path, m);
}
