/*
 * plugin_load.c: finds and loads the OpenImageIO and VTK plugins on first
 * use (see plugins.h for where they are looked for), and lends them the
 * library's helpers (the host table of plugin_private.h).
 *
 * Loading happens once per plugin and process, under pthread_once, so the
 * workers of a batch may need a plugin at the same moment. This is the one
 * piece of process-wide state in the library, as dlopen's own is: the
 * handle, the table and, after a failure, the reason, which every later
 * call reports again. Handles are kept until exit and never closed:
 * unloading OpenImageIO or VTK would run their static destructors while
 * threads they started may still run, and nothing would be gained.
 *
 * COG_PLUGIN_RELDIR (the plugin folder relative to the executable's in the
 * install layout, "../lib/cogmesh") and COG_PLUGIN_INSTALL_DIR (the
 * absolute plugin folder of the configured prefix) come from CMake.
 */
#include "plugin_private.h"
#include "util_private.h"

#include <dlfcn.h>
#include <limits.h>
#include <pthread.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#ifndef COG_PLUGIN_RELDIR
#define COG_PLUGIN_RELDIR "../lib/cogmesh"
#endif
#ifndef COG_PLUGIN_INSTALL_DIR
#define COG_PLUGIN_INSTALL_DIR "/usr/local/lib/cogmesh"
#endif

#define PATH_SIZE 4096
#define MAX_DIRS 3

typedef struct plugin_kind {
    const char *name;     /* "oiio" */
    const char *file;     /* "libcogmesh_oiio.so" */
    const char *library;  /* "OpenImageIO", in messages */
    const char *entry;    /* the exported entry point */
    uint32_t calls_size;  /* sizeof its table */
} plugin_kind;

static const plugin_kind kinds[COG_PLUGIN_COUNT] = {
    {"oiio", "libcogmesh_oiio.so", "OpenImageIO", "cog_oiio_plugin_entry", sizeof(cog_oiio_calls)},
    {"vtk", "libcogmesh_vtk.so", "VTK", "cog_vtk_plugin_entry", sizeof(cog_vtk_calls)},
};

typedef struct plugin_state {
    pthread_once_t once;
    const void *calls;          /* NULL until loaded */
    char path[PATH_SIZE];       /* the file loaded, or the one whose failure is reported */
    char others[2 * PATH_SIZE]; /* other folders looked in, "" if none */
    char reason[1024];          /* why it failed; "" when loaded */
} plugin_state;

static plugin_state states[COG_PLUGIN_COUNT] = {{.once = PTHREAD_ONCE_INIT}, {.once = PTHREAD_ONCE_INIT}};

static const cog_plugin_host host = {
    .head = {COG_PLUGIN_ABI, sizeof(cog_plugin_host)},
    .float_label = cog_float_label,
    .threshold_label = cog_threshold_label,
    .check_labels_fit = cog_check_labels_fit,
    .sample_type_name = cog_sample_type_name,
    .temp_create = cog_temp_create,
    .temp_commit = cog_temp_commit,
    .volume_header_init = cog_volume_header_init,
    .volume_check = cog_volume_check,
    .volume_bytes = cog_volume_bytes,
    .volume_to_grid = cog_volume_to_grid,
    .value_size = cog_value_size,
    .value_type_name = cog_value_type_name,
    .swap_bytes = cog_swap_bytes,
    .host_big_endian = cog_host_big_endian,
    .meta_header_read = cog_meta_header_read,
    .nrrd_header_read = cog_nrrd_header_read,
    .out_open = cog_out_open,
    .out_bytes = cog_out_bytes,
    .out_close = cog_out_close,
    .mesh_check_tables = cog_mesh_check_tables,
};

const char *cog_plugin_name(cog_plugin_id id)
{
    return (unsigned)id < COG_PLUGIN_COUNT ? kinds[id].name : "unknown";
}

const char *cog_plugin_file(cog_plugin_id id)
{
    return (unsigned)id < COG_PLUGIN_COUNT ? kinds[id].file : "unknown";
}

/* base/rel with rel's leading "../" taken off base's end, so messages name
 * plain paths; false if it does not fit. */
static bool join(const char *base, const char *rel, char *out, size_t n)
{
    char buf[PATH_SIZE];
    if (snprintf(buf, sizeof buf, "%s", base) >= (int)sizeof buf)
        return false;
    while (strncmp(rel, "../", 3) == 0 || strcmp(rel, "..") == 0) {
        char *slash = strrchr(buf, '/');
        if (!slash || slash == buf)
            break;
        *slash = 0;
        rel += rel[2] ? 3 : 2;
    }
    int len = *rel ? snprintf(out, n, "%s/%s", buf, rel) : snprintf(out, n, "%s", buf);
    return len >= 0 && (size_t)len < n;
}

/* The folders to look in, in order, without repeats. */
static int plugin_dirs(char dirs[MAX_DIRS][PATH_SIZE])
{
    const char *env = getenv("COGMESH_PLUGIN_DIR");
    if (env && *env) {
        /* A folder too long for the buffer is kept cut: the load then
         * fails and the message names what was tried. */
        if (snprintf(dirs[0], PATH_SIZE, "%s", env) >= PATH_SIZE)
            dirs[0][PATH_SIZE - 1] = 0;
        return 1;
    }
    char cand[MAX_DIRS][PATH_SIZE];
    int nc = 0;
    char exe[PATH_SIZE];
    ssize_t len = readlink("/proc/self/exe", exe, sizeof exe - 1);
    if (len > 0) {
        exe[len] = 0;
        char *slash = strrchr(exe, '/');
        if (slash && slash != exe) {
            *slash = 0;
            snprintf(cand[nc++], PATH_SIZE, "%s", exe);
            if (join(exe, COG_PLUGIN_RELDIR, cand[nc], PATH_SIZE))
                nc++;
        }
    }
    snprintf(cand[nc++], PATH_SIZE, "%s", COG_PLUGIN_INSTALL_DIR);
    int n = 0;
    for (int i = 0; i < nc; i++) {
        /* The same folder reached two ways (an install at the configured
         * prefix) is looked in once. */
        char real[PATH_MAX];
        const char *d = realpath(cand[i], real) ? real : cand[i];
        bool seen = false;
        for (int j = 0; j < n; j++)
            seen = seen || strcmp(dirs[j], d) == 0;
        if (!seen && snprintf(dirs[n], PATH_SIZE, "%s", d) < PATH_SIZE)
            n++;
    }
    return n;
}

/* The loader's reason without the path it starts with (the message names
 * the path already). */
static void keep_reason(plugin_state *s, const char *why)
{
    if (!why)
        why = "no reason given";
    size_t n = strlen(s->path);
    if (strncmp(why, s->path, n) == 0 && strncmp(why + n, ": ", 2) == 0)
        why += n + 2;
    snprintf(s->reason, sizeof s->reason, "%s", why);
}

static void load(cog_plugin_id id)
{
    const plugin_kind *k = &kinds[id];
    plugin_state *s = &states[id];
    char dirs[MAX_DIRS][PATH_SIZE];
    int n = plugin_dirs(dirs), chosen = -1;
    for (int i = 0; i < n && chosen < 0; i++) {
        char file[PATH_SIZE];
        if (snprintf(file, sizeof file, "%s/%s", dirs[i], k->file) < (int)sizeof file && access(file, F_OK) == 0)
            chosen = i;
    }
    if (chosen < 0) {
        /* Nowhere: report the first place, and the others looked in. */
        chosen = 0;
        for (int i = 1; i < n; i++) {
            size_t at = strlen(s->others);
            snprintf(s->others + at, sizeof s->others - at, "%s%s", i == 1 ? "" : i == n - 1 ? " and " : ", ",
                     dirs[i]);
        }
    }
    if (snprintf(s->path, sizeof s->path, "%s/%s", dirs[chosen], k->file) >= (int)sizeof s->path) {
        snprintf(s->reason, sizeof s->reason, "the path is longer than %d bytes", PATH_SIZE - 1);
        return;
    }
    void *h = dlopen(s->path, RTLD_NOW | RTLD_LOCAL);
    if (!h) {
        keep_reason(s, dlerror());
        return;
    }
    dlerror();
    void *sym = dlsym(h, k->entry);
    if (!sym) {
        snprintf(s->reason, sizeof s->reason, "it is not a cogmesh %s plugin (it has no %s)", k->library, k->entry);
        dlclose(h);
        return;
    }
    /* ISO C has no conversion from an object pointer to a function
     * pointer; POSIX guarantees the representation is the same. */
    const void *(*entry)(const cog_plugin_host *);
    memcpy(&entry, &sym, sizeof entry);
    const void *calls = entry(&host);
    const cog_plugin_header *head = calls;
    if (!head || head->abi != COG_PLUGIN_ABI || head->size != k->calls_size) {
        snprintf(s->reason, sizeof s->reason,
                 "it was built with another version of cogmesh (plugin interface %u, expected %u)",
                 head ? (unsigned)head->abi : 0u, (unsigned)COG_PLUGIN_ABI);
        dlclose(h);
        return;
    }
    __atomic_store_n(&s->calls, calls, __ATOMIC_RELEASE);
}

static void load_oiio(void)
{
    load(COG_PLUGIN_OIIO);
}

static void load_vtk(void)
{
    load(COG_PLUGIN_VTK);
}

const void *cog_plugin_calls(cog_context *ctx, cog_plugin_id id, const char *subject, const char *need)
{
    if ((unsigned)id >= COG_PLUGIN_COUNT) {
        cog_fail(ctx, COG_ERR_INTERNAL, "%s: plugin %d does not exist", subject, (int)id);
        return NULL;
    }
    plugin_state *s = &states[id];
    pthread_once(&s->once, id == COG_PLUGIN_OIIO ? load_oiio : load_vtk);
    if (s->calls)
        return s->calls;
    if (s->others[0])
        cog_fail(ctx, COG_ERR_IO,
                 "%s: %s needs the %s plugin, which could not be loaded from %s: %s (also looked in %s; "
                 "set COGMESH_PLUGIN_DIR to the folder holding it)",
                 subject, need, kinds[id].library, s->path, s->reason, s->others);
    else
        cog_fail(ctx, COG_ERR_IO, "%s: %s needs the %s plugin, which could not be loaded from %s: %s", subject, need,
                 kinds[id].library, s->path, s->reason);
    return NULL;
}

cog_status cog_plugin_require(cog_context *ctx, cog_plugin_id id, const char *subject, const char *need)
{
    return cog_plugin_calls(ctx, id, subject, need) ? COG_OK : COG_ERR_IO;
}

int cog_plugin_loaded(cog_plugin_id id)
{
    if ((unsigned)id >= COG_PLUGIN_COUNT)
        return 0;
    /* calls is published by an atomic store at the end of a load, so
     * another thread may be loading meanwhile. */
    return __atomic_load_n(&states[id].calls, __ATOMIC_ACQUIRE) != NULL;
}
