/*
 * mesh_read.c: meshes as inputs (cogmesh_io.h, cog_read_mesh): .vtu and
 * .vtk through the VTK plugin, .msh through msh_reader.c on the file's
 * bytes, read here whole (a Gmsh file is text; its counts are checked
 * against its size before anything is allocated for them).
 */
#include "io_private.h"
#include "util_private.h"

#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <sys/stat.h>

static const char *extension(const char *path)
{
    const char *slash = strrchr(path, '/');
    const char *dot = strrchr(slash ? slash + 1 : path, '.');
    return dot ? dot + 1 : "";
}

int cog_is_mesh_path(const char *path)
{
    const char *e = extension(path);
    return strcasecmp(e, "vtu") == 0 || strcasecmp(e, "vtk") == 0 || strcasecmp(e, "msh") == 0;
}

void cog_mesh_input_free(cog_mesh_input *m)
{
    if (!m)
        return;
    free(m->xyz);
    free(m->cells);
    free(m->label);
    for (int32_t f = 0; f < m->nfield; f++)
        free(m->field[f].value);
    memset(m, 0, sizeof *m);
}

static cog_status read_msh(cog_context *ctx, const char *path, cog_mesh_input *out)
{
    struct stat sb;
    if (stat(path, &sb) != 0)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno));
    if (!S_ISREG(sb.st_mode))
        return cog_fail(ctx, COG_ERR_IO, "%s: expected a Gmsh MSH file, found a directory or special file", path);
    if (sb.st_size == 0)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a Gmsh MSH file, found an empty file", path);
    cog_status st;
    size_t size = (size_t)sb.st_size;
    char *data = cog_alloc_array(ctx, size + 1, 1, false, "MSH file", &st);
    if (!data)
        return st;
    FILE *f = fopen(path, "rb");
    size_t got = f ? fread(data, 1, size, f) : 0;
    int err = f ? ferror(f) : errno;
    if (f)
        fclose(f);
    if (!f || got != size) {
        free(data);
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot read the file: %s", path,
                        !f ? strerror(err) : "it changed while being read");
    }
    data[size] = 0;
    st = cog_msh_parse(ctx, path, data, size, out);
    free(data);
    return st;
}

cog_status cog_read_mesh(cog_context *ctx, const char *path, const char *label_array, cog_mesh_input *out)
{
    memset(out, 0, sizeof *out);
    const char *e = extension(path);
    if (strcasecmp(e, "msh") == 0) {
        if (label_array && strcmp(label_array, "label") != 0)
            return cog_fail(ctx, COG_ERR_ARG, "%s: expected the labels of a Gmsh file from its physical tags, found a "
                            "request for the cell array \"%s\" (only .vtu and .vtk files have named cell arrays)",
                            path, label_array);
        return read_msh(ctx, path, out);
    }
    if (strcasecmp(e, "vtu") == 0 || strcasecmp(e, "vtk") == 0)
        return cog_vtk_read_mesh(ctx, path, label_array ? label_array : "label", out);
    return cog_fail(ctx, COG_ERR_ARG, "%s: expected a mesh ending in .vtu, .vtk or .msh, found another extension", path);
}
