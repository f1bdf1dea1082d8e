/*
 * mesh_write.c: the mesh-writer dispatcher (format by name or by the
 * extension of the path) and what every writer shares: a buffered output
 * through a temporary file that is renamed over the target only when every
 * byte was written and closed without error, number formatting that round-
 * trips doubles exactly, and the names of labels and faces (DESIGN.md,
 * "Outputs": every format keeps labels and face ids).
 */
/* O_TMPFILE and linkat are Linux extensions. */
#define _GNU_SOURCE
#include "mesh_write_private.h"

#include "cogmesh_io.h"
#include "image_write.h"
#include "plugin_private.h"
#include "util_private.h"

#include <errno.h>
#include <math.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <fcntl.h>
#include <strings.h>
#include <unistd.h>

/* ---- output ------------------------------------------------------------- */

static void out_failed(cog_out *o, int e)
{
    if (o->st == COG_OK)
        o->st = cog_fail(o->ctx, COG_ERR_IO, "cannot write %s: %s", o->path, strerror(e));
}

static void out_flush(cog_out *o)
{
    if (o->st != COG_OK || o->len == 0) {
        o->len = 0;
        return;
    }
    errno = 0;
    if (fwrite(o->buf, 1, o->len, o->f) != o->len)
        out_failed(o, errno ? errno : EIO);
    o->len = 0;
}

/* An unnamed file in the folder of path (Linux O_TMPFILE): a run killed
 * while writing leaves nothing at all behind, not even a temporary name.
 * Returns -1 where the file system cannot do it. */
static int open_anonymous(const char *path)
{
#ifdef O_TMPFILE
    char dir[4096];
    const char *slash = strrchr(path, '/');
    if (!slash)
        snprintf(dir, sizeof dir, ".");
    else if (slash == path)
        snprintf(dir, sizeof dir, "/");
    else
        snprintf(dir, sizeof dir, "%.*s", (int)(slash - path), path);
    return open(dir, O_TMPFILE | O_WRONLY | O_CLOEXEC, 0666);
#else
    (void)path;
    return -1;
#endif
}

cog_status cog_out_open(cog_context *ctx, const char *path, cog_out *o)
{
    o->ctx = ctx;
    o->f = NULL;
    o->path = path;
    o->tmp[0] = 0;
    o->len = 0;
    o->anon = open_anonymous(path);
    if (o->anon >= 0) {
        int dupfd = dup(o->anon);
        o->f = dupfd >= 0 ? fdopen(dupfd, "wb") : NULL;
        if (!o->f) {
            if (dupfd >= 0)
                close(dupfd);
            close(o->anon);
            o->anon = -1;
        } else {
            /* Named only once complete: see cog_out_close. */
            snprintf(o->tmp, sizeof o->tmp, "%s", "(unnamed)");
            o->st = COG_OK;
            return o->st;
        }
    }
    int fd = -1;
    o->st = cog_temp_create(ctx, path, o->tmp, sizeof o->tmp, &fd);
    if (o->st != COG_OK) {
        o->tmp[0] = 0;
        return o->st;
    }
    o->f = fdopen(fd, "wb");
    if (!o->f) {
        o->st = cog_fail(ctx, COG_ERR_IO, "cannot write %s: %s", path, strerror(errno));
        close(fd);
        remove(o->tmp);
        o->tmp[0] = 0;
    }
    return o->st;
}

cog_status cog_write_file(cog_context *ctx, const char *path, const void *data, size_t n)
{
    /* The output's buffer is too large for the stack of a batch worker. */
    cog_out *o = malloc(sizeof *o);
    if (!o)
        return cog_fail(ctx, COG_ERR_NOMEM, "cannot write %s: out of memory for its buffer", path);
    cog_status st = cog_out_open(ctx, path, o);
    if (st == COG_OK) {
        cog_out_bytes(o, data, n);
        st = cog_out_close(o, COG_OK);
    }
    free(o);
    return st;
}

void cog_out_stream(cog_context *ctx, FILE *f, const char *path, cog_out *o)
{
    o->ctx = ctx;
    o->anon = -1;
    o->f = f;
    o->path = path;
    o->tmp[0] = 0;
    o->len = 0;
    o->st = COG_OK;
}

cog_status cog_out_close(cog_out *o, cog_status st)
{
    if (st != COG_OK && o->st == COG_OK)
        o->st = st;
    if (!o->f)
        return o->st;
    out_flush(o);
    if (!o->tmp[0]) {
        errno = 0;
        if (fflush(o->f) != 0)
            out_failed(o, errno ? errno : EIO);
        o->f = NULL;
        return o->st;
    }
    errno = 0;
    if (fclose(o->f) != 0)
        out_failed(o, errno ? errno : EIO);
    o->f = NULL;
    if (o->anon >= 0) {
        /* A target that does not exist yet gets the complete file in one
         * step, so not even a temporary name is ever seen. linkat cannot
         * replace a file: an existing target gets a temporary name renamed
         * over it. */
        if (o->st == COG_OK) {
            char proc[64], named[4096 + 16];
            snprintf(proc, sizeof proc, "/proc/self/fd/%d", o->anon);
            int made = linkat(AT_FDCWD, proc, AT_FDCWD, o->path, AT_SYMLINK_FOLLOW) == 0 ? 2 : 0;
            if (!made && errno != EEXIST)
                out_failed(o, errno ? errno : EIO);
            for (int attempt = 0; attempt < 100 && !made && o->st == COG_OK; attempt++) {
                snprintf(named, sizeof named, "%s.part%d_%d", o->path, (int)getpid(), attempt);
                if (linkat(AT_FDCWD, proc, AT_FDCWD, named, AT_SYMLINK_FOLLOW) == 0)
                    made = 1;
                else if (errno != EEXIST)
                    break;
            }
            if (!made)
                out_failed(o, errno ? errno : EIO);
            else if (made == 1)
                o->st = cog_temp_commit(o->ctx, named, o->path);
        }
        close(o->anon);
        o->anon = -1;
        return o->st;
    }
    if (o->st != COG_OK) {
        remove(o->tmp);
        return o->st;
    }
    o->st = cog_temp_commit(o->ctx, o->tmp, o->path);
    return o->st;
}

void cog_out_bytes(cog_out *o, const void *p, size_t n)
{
    if (o->st != COG_OK)
        return;
    const char *s = p;
    while (n > 0) {
        size_t room = sizeof o->buf - o->len;
        if (room == 0) {
            out_flush(o);
            if (o->st != COG_OK)
                return;
            room = sizeof o->buf;
        }
        size_t k = n < room ? n : room;
        memcpy(o->buf + o->len, s, k);
        o->len += k;
        s += k;
        n -= k;
    }
}

void cog_out_str(cog_out *o, const char *s)
{
    cog_out_bytes(o, s, strlen(s));
}

void cog_out_char(cog_out *o, char c)
{
    if (o->len == sizeof o->buf)
        out_flush(o);
    if (o->st == COG_OK)
        o->buf[o->len++] = c;
}

void cog_out_int(cog_out *o, int64_t v)
{
    char tmp[24];
    int n = 0;
    /* Through the unsigned magnitude so that INT64_MIN works too. */
    uint64_t u = v < 0 ? (uint64_t)0 - (uint64_t)v : (uint64_t)v;
    do {
        tmp[n++] = (char)('0' + u % 10);
        u /= 10;
    } while (u);
    if (v < 0)
        tmp[n++] = '-';
    char rev[24];
    for (int i = 0; i < n; i++)
        rev[i] = tmp[n - 1 - i];
    cog_out_bytes(o, rev, (size_t)n);
}

void cog_out_double(cog_out *o, double v)
{
    char tmp[40];
    /* Lattice coordinates are mostly small integers: print them directly. */
    if (v >= -1e9 && v <= 1e9 && v == (double)(int32_t)v && !(v == 0 && signbit(v))) {
        cog_out_int(o, (int32_t)v);
        return;
    }
    int n = snprintf(tmp, sizeof tmp, "%.17g", v);
    cog_out_bytes(o, tmp, (size_t)n);
}

void cog_out_printf(cog_out *o, const char *fmt, ...)
{
    if (o->st != COG_OK)
        return;
    char tmp[1024];
    va_list ap;
    va_start(ap, fmt);
    int n = vsnprintf(tmp, sizeof tmp, fmt, ap);
    va_end(ap);
    if (n < 0)
        return;
    cog_out_bytes(o, tmp, (size_t)n < sizeof tmp ? (size_t)n : sizeof tmp - 1);
}

/* ---- names -------------------------------------------------------------- */

static void put_label(int32_t l, int upper, char *out, size_t n)
{
    if (l < 0 && upper)
        snprintf(out, n, "M%lld", -(long long)l);
    else
        snprintf(out, n, "%lld", (long long)l);
}

void cog_label_name(int32_t label, int upper, char *out, size_t n)
{
    char a[24];
    put_label(label, upper, a, sizeof a);
    snprintf(out, n, "%s_%s", upper ? "LABEL" : "label", a);
}

void cog_face_name(const cog_mesh *m, int32_t f, int upper, char *out, size_t n)
{
    char a[24], b[24];
    if (f >= 0 && f < m->nface) {
        put_label(m->face_label[2 * f], upper, a, sizeof a);
        put_label(m->face_label[2 * f + 1], upper, b, sizeof b);
        snprintf(out, n, "%s_%s_%s", upper ? "FACE" : "face", a, b);
    } else if (f >= m->nface && f - m->nface < m->nlabel) {
        put_label(m->label_value[f - m->nface], upper, a, sizeof a);
        snprintf(out, n, "%s_%s", upper ? "BOUNDARY" : "boundary", a);
    } else {
        snprintf(out, n, "%s_%lld", upper ? "FACEID" : "faceid", (long long)f);
    }
}

void cog_frame_line(const cog_mesh_write_options *o, char *out, size_t n)
{
    if (!o || !o->frame) {
        snprintf(out, n, "%s", "");
        return;
    }
    const char *src = o->frame_source && o->frame_source[0] ? o->frame_source : NULL;
    snprintf(out, n, "world frame %s%s%.300s%s", o->frame[0] ? o->frame : "none", src ? " (" : "", src ? src : "",
             src ? ")" : "");
}

int32_t cog_mesh_label_index(const cog_mesh *m, int32_t v)
{
    int32_t lo = 0, hi = m->nlabel - 1;
    while (lo <= hi) {
        int32_t mid = lo + (hi - lo) / 2;
        if (m->label_value[mid] == v)
            return mid;
        if (m->label_value[mid] < v)
            lo = mid + 1;
        else
            hi = mid - 1;
    }
    return -1;
}

cog_status cog_mesh_check_tables(cog_context *ctx, const char *path, const cog_mesh *m)
{
    if (m->dim != 2 && m->dim != 3)
        return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: the mesh has dimension %d, expected 2 or 3", path,
                        (int)m->dim);
    for (cog_index c = 0; c < m->ncell; c++)
        if (cog_mesh_label_index(m, m->cell_label[c]) < 0)
            return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: cell %lld has label %lld, which is not in the "
                            "mesh's label table", path, (long long)c, (long long)m->cell_label[c]);
    int64_t nid = (int64_t)m->nface + m->nlabel;
    for (cog_index f = 0; f < m->nfacet; f++)
        if (m->facet_face[f] < 0 || m->facet_face[f] >= nid)
            return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: facet %lld has face id %lld, expected 0..%lld",
                            path, (long long)f, (long long)m->facet_face[f], (long long)nid - 1);
    int K = m->dim + 1;
    for (size_t i = 0; i < (size_t)K * (size_t)m->ncell; i++)
        if (m->cells[i] < 0 || m->cells[i] >= m->nvertex)
            return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: cell %zu names vertex %lld of %lld", path,
                            i / (size_t)K, (long long)m->cells[i], (long long)m->nvertex);
    for (size_t i = 0; i < (size_t)m->dim * (size_t)m->nfacet; i++)
        if (m->facets[i] < 0 || m->facets[i] >= m->nvertex)
            return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: facet %zu names vertex %lld of %lld", path,
                            i / (size_t)m->dim, (long long)m->facets[i], (long long)m->nvertex);
    return COG_OK;
}

/* ---- dispatcher --------------------------------------------------------- */

typedef enum fmt { F_VTU, F_VTK, F_MSH4, F_MSH2, F_MEDIT, F_INP, F_STL, F_PLY, F_OBJ, F_SVG, F_NONE } fmt;

static const struct {
    const char *name;
    fmt f;
} names[] = {{"vtu", F_VTU},  {"vtk", F_VTK},   {"msh", F_MSH4}, {"msh4", F_MSH4},
             {"msh41", F_MSH4}, {"msh2", F_MSH2}, {"msh22", F_MSH2}, {"mesh", F_MEDIT},
             {"medit", F_MEDIT}, {"inp", F_INP}, {"abaqus", F_INP}, {"stl", F_STL},
             {"ply", F_PLY},  {"obj", F_OBJ},   {"svg", F_SVG}};

static const char *known_formats = "vtu, vtk, msh (= msh4), msh4, msh2, mesh, inp, stl, ply, obj, svg";
static const char *known_extensions = ".vtu .vtk .msh .mesh .inp .stl .ply .obj .svg";

static fmt format_named(const char *s)
{
    for (size_t i = 0; i < sizeof names / sizeof names[0]; i++)
        if (strcasecmp(s, names[i].name) == 0)
            return names[i].f;
    return F_NONE;
}

static const char *extension(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *base = slash ? slash + 1 : path;
    const char *dot = strrchr(base, '.');
    return dot && dot != base ? dot + 1 : NULL;
}

static fmt format_of_path(const char *path)
{
    const char *ext = extension(path);
    if (!ext)
        return F_NONE;
    static const char *exts[] = {"vtu", "vtk", "msh", "mesh", "inp", "stl", "ply", "obj", "svg"};
    for (size_t i = 0; i < sizeof exts / sizeof exts[0]; i++)
        if (strcasecmp(ext, exts[i]) == 0)
            return format_named(exts[i]);
    return F_NONE;
}

const char *cog_mesh_format_of_path(const char *path)
{
    static const char *canon[] = {"vtu", "vtk", "msh4", "msh2", "mesh", "inp", "stl", "ply", "obj", "svg"};
    fmt f = path ? format_of_path(path) : F_NONE;
    return f == F_NONE ? NULL : canon[f];
}

cog_status cog_write_mesh_prepare(cog_context *ctx, const char *path, const char *format)
{
    fmt f = format ? format_named(format) : path ? format_of_path(path) : F_NONE;
    if (f == F_VTU)
        return cog_plugin_require(ctx, COG_PLUGIN_VTK, path, COG_NEED_VTU);
    if (f == F_VTK)
        return cog_plugin_require(ctx, COG_PLUGIN_VTK, path, COG_NEED_VTK);
    return COG_OK;
}

static cog_status choose(cog_context *ctx, const char *path, const cog_mesh *m, const char *format, fmt *out)
{
    *out = F_NONE;
    if (!path || !m)
        return cog_fail(ctx, COG_ERR_ARG, "cog_write_mesh: %s is NULL", !path ? "the path" : "the mesh");
    fmt f;
    if (format) {
        f = format_named(format);
        if (f == F_NONE)
            return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: the mesh format \"%s\" is unknown (known: %s)",
                            path, format, known_formats);
    } else {
        f = format_of_path(path);
        if (f == F_NONE) {
            const char *ext = extension(path);
            if (ext)
                return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: the extension \".%s\" is not a known mesh "
                                "format (known: %s)", path, ext, known_extensions);
            return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: the name has no extension to choose the mesh "
                            "format by (known: %s)", path, known_extensions);
        }
    }
    if (f == F_SVG && m->dim != 2)
        return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: SVG pictures are of 2D meshes, but the mesh is %dD",
                        path, (int)m->dim);
    if ((f == F_STL || f == F_PLY || f == F_OBJ) && m->dim != 3)
        return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: STL, PLY and OBJ hold triangle surfaces of 3D meshes, "
                        "but the mesh is %dD (write .svg, .msh or .vtu)", path, (int)m->dim);
    cog_status st = cog_mesh_check_tables(ctx, path, m);
    if (st != COG_OK)
        return st;
    *out = f;
    return COG_OK;
}

static cog_status body(cog_out *o, const cog_mesh *m, fmt f, const cog_mesh_write_options *opt)
{
    switch (f) {
    case F_MSH4: return cog_msh_body(o, m, 4, opt);
    case F_MSH2: return cog_msh_body(o, m, 2, opt);
    case F_MEDIT: return cog_medit_body(o, m, opt);
    case F_INP: return cog_abaqus_body(o, m, opt);
    case F_STL: return cog_stl_body(o, m, opt);
    case F_PLY: return cog_ply_body(o, m, opt);
    case F_OBJ: return cog_obj_body(o, m, opt);
    case F_SVG: return cog_svg_body(o, m, opt);
    default: break;
    }
    return cog_fail(o->ctx, COG_ERR_INTERNAL, "cannot write %s: no text writer for this format", o->path);
}

cog_status cog_write_mesh_opt(cog_context *ctx, const char *path, const cog_mesh *m, const char *format,
                              const cog_mesh_write_options *o)
{
    fmt f;
    cog_status st = choose(ctx, path, m, format, &f);
    if (st != COG_OK)
        return st;
    if (f == F_VTU)
        return cog_write_vtu_opt(ctx, path, m, o);
    if (f == F_VTK)
        return cog_write_vtk_legacy_opt(ctx, path, m, o);
    cog_out *out = cog_alloc_array(ctx, 1, sizeof *out, false, "mesh writer buffer", &st);
    if (!out)
        return st;
    st = cog_out_open(ctx, path, out);
    if (st == COG_OK)
        st = cog_out_close(out, body(out, m, f, o));
    free(out);
    return st;
}

cog_status cog_write_mesh(cog_context *ctx, const char *path, const cog_mesh *m, const char *format)
{
    return cog_write_mesh_opt(ctx, path, m, format, NULL);
}

cog_status cog_write_mesh_stream(cog_context *ctx, FILE *f, const char *name, const cog_mesh *m,
                                 const char *format, const cog_mesh_write_options *o)
{
    fmt k;
    cog_status st = choose(ctx, name, m, format, &k);
    if (st != COG_OK)
        return st;
    if (k == F_VTU || k == F_VTK)
        return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: VTK formats are written by VTK to files only", name);
    cog_out *out = cog_alloc_array(ctx, 1, sizeof *out, false, "mesh writer buffer", &st);
    if (!out)
        return st;
    cog_out_stream(ctx, f, name, out);
    st = cog_out_close(out, body(out, m, k, o));
    free(out);
    return st;
}

/* Each format's own entry point writes through the same path, so that the
 * table checks and the temporary file are handled in one place. */
cog_status cog_write_msh(cog_context *ctx, const char *path, const cog_mesh *m, int version)
{
    if (version != 2 && version != 4)
        return cog_fail(ctx, COG_ERR_ARG, "cannot write %s: Gmsh version %d is not written (2 or 4)", path,
                        version);
    return cog_write_mesh_opt(ctx, path, m, version == 2 ? "msh2" : "msh4", NULL);
}

cog_status cog_write_medit(cog_context *ctx, const char *path, const cog_mesh *m)
{
    return cog_write_mesh_opt(ctx, path, m, "mesh", NULL);
}

cog_status cog_write_abaqus(cog_context *ctx, const char *path, const cog_mesh *m)
{
    return cog_write_mesh_opt(ctx, path, m, "inp", NULL);
}

cog_status cog_write_stl(cog_context *ctx, const char *path, const cog_mesh *m)
{
    return cog_write_mesh_opt(ctx, path, m, "stl", NULL);
}

cog_status cog_write_ply(cog_context *ctx, const char *path, const cog_mesh *m)
{
    return cog_write_mesh_opt(ctx, path, m, "ply", NULL);
}

cog_status cog_write_obj(cog_context *ctx, const char *path, const cog_mesh *m)
{
    return cog_write_mesh_opt(ctx, path, m, "obj", NULL);
}

cog_status cog_write_svg(cog_context *ctx, const char *path, const cog_mesh *m, const cog_mesh_write_options *o)
{
    return cog_write_mesh_opt(ctx, path, m, "svg", o);
}
