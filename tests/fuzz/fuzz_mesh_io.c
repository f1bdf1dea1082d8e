/*
 * fuzz_mesh_io.c: every mesh writer on meshes of tiny random label grids
 * (fuzz_grid, meshed raw: --no-optimize), with the coordinates scaled by a
 * power of ten from 1e-300 to 1e300 chosen by the input, so that labels
 * near the int32 limits, negative labels and extreme coordinates all reach
 * the writers. Each format the mesh can be held in is written and must
 * succeed with a non-empty file; the formats read back here are compared
 * with the mesh exactly: .vtu and .vtk through VTK's own readers (every
 * coordinate bit for bit, cells, facets, the four cell arrays and the face
 * table) and Medit .mesh through a small reader below (coordinates, cells
 * with their labels, facets with their face ids).
 */
#include "fuzz_common.h"
#include "testlib_vtk.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>

static void check_vtk(const char *path, const cog_mesh *m)
{
    test_vtk_grid g;
    char err[512];
    if (test_vtk_read(path, &g, err, sizeof err) != 0)
        fuzz_fail("%s", err);
    if (g.npoint != m->nvertex || g.ncell != (long long)m->ncell + m->nfacet)
        fuzz_fail("%s: %lld points and %lld cells, the mesh has %d and %d + %d", path, g.npoint, g.ncell,
                  (int)m->nvertex, (int)m->ncell, (int)m->nfacet);
    for (long long i = 0; i < 3 * g.npoint; i++)
        if (memcmp(&g.xyz[i], &m->xyz[i], sizeof(double)) != 0)
            fuzz_fail("%s: coordinate %lld is %.17g, the mesh has %.17g", path, i, g.xyz[i], m->xyz[i]);
    /* VTK's legacy reader drops an empty field array: no face table is
     * the empty one there. */
    bool legacy = strstr(path, ".vtk") != NULL;
    if (!g.label || !g.label_beyond || !g.face || !g.dimension ||
        (g.nface_table != m->nface && !(legacy && m->nface == 0 && g.nface_table == -1)))
        fuzz_fail("%s: a cell array or the face table is missing (%d face pairs, %d in the mesh)", path,
                  g.nface_table, (int)m->nface);
    int K = m->dim + 1, F = m->dim;
    for (long long c = 0; c < g.ncell; c++) {
        int is_cell = c < m->ncell;
        long long f = c - m->ncell;
        int n = is_cell ? K : F;
        const cog_index *v = is_cell ? m->cells + (size_t)K * (size_t)c : m->facets + (size_t)F * (size_t)f;
        if (g.offset[c + 1] - g.offset[c] != n)
            fuzz_fail("%s: cell %lld has %lld points", path, c, g.offset[c + 1] - g.offset[c]);
        for (int k = 0; k < n; k++)
            if (g.conn[g.offset[c] + k] != v[k])
                fuzz_fail("%s: cell %lld point %d is %lld, the mesh has %d", path, c, k, g.conn[g.offset[c] + k],
                          (int)v[k]);
        int label = is_cell ? m->cell_label[c] : m->facet_labels[2 * f];
        int beyond = is_cell ? m->cell_label[c] : m->facet_labels[2 * f + 1];
        int face = is_cell ? -1 : m->facet_face[f];
        if (g.label[c] != label || g.label_beyond[c] != beyond || g.face[c] != face ||
            g.dimension[c] != (is_cell ? m->dim : m->dim - 1))
            fuzz_fail("%s: cell %lld has arrays %d %d %d %d, the mesh %d %d %d %d", path, c, g.label[c],
                      g.label_beyond[c], g.face[c], g.dimension[c], label, beyond, face, is_cell ? m->dim : m->dim - 1);
    }
    for (int i = 0; i < 2 * m->nface; i++)
        if (g.face_table[i] != m->face_label[i])
            fuzz_fail("%s: face table entry %d is %d, the mesh has %d", path, i, g.face_table[i], m->face_label[i]);
    test_vtk_grid_free(&g);
}

/* ---- Medit ---------------------------------------------------------------- */

typedef struct tokens {
    char *text;
    char *at;
} tokens;

static const char *next_token(tokens *t)
{
    while (*t->at == ' ' || *t->at == '\n')
        t->at++;
    if (!*t->at)
        return "";
    char *s = t->at;
    while (*t->at && *t->at != ' ' && *t->at != '\n')
        t->at++;
    if (*t->at)
        *t->at++ = 0;
    return s;
}

static long long next_int(tokens *t, const char *path)
{
    const char *s = next_token(t);
    char *end;
    long long v = strtoll(s, &end, 10);
    if (end == s || *end)
        fuzz_fail("%s: expected an integer, found \"%s\"", path, s);
    return v;
}

static void expect_word(tokens *t, const char *path, const char *w)
{
    const char *s = next_token(t);
    if (strcmp(s, w) != 0)
        fuzz_fail("%s: expected %s, found \"%s\"", path, w, s);
}

static void check_simplices(tokens *t, const char *path, const char *kw, int k, cog_index n, const cog_index *v,
                            const int32_t *ref, long long ref_offset)
{
    expect_word(t, path, kw);
    if (next_int(t, path) != n)
        fuzz_fail("%s: %s count differs", path, kw);
    for (cog_index e = 0; e < n; e++) {
        for (int i = 0; i < k; i++)
            if (next_int(t, path) != (long long)v[(size_t)k * e + i] + 1)
                fuzz_fail("%s: %s %d vertex %d differs", path, kw, (int)e, i);
        if (next_int(t, path) != (long long)ref[e] + ref_offset)
            fuzz_fail("%s: %s %d reference differs", path, kw, (int)e);
    }
}

static void check_medit(const char *path, const cog_mesh *m)
{
    FILE *f = fopen(path, "rb");
    if (!f)
        fuzz_fail("%s: cannot open it again", path);
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fseek(f, 0, SEEK_SET);
    tokens t = {malloc((size_t)size + 1), NULL};
    if (!t.text || fread(t.text, 1, (size_t)size, f) != (size_t)size)
        fuzz_fail("%s: cannot read it again", path);
    fclose(f);
    t.text[size] = 0;
    t.at = t.text;
    expect_word(&t, path, "MeshVersionFormatted");
    expect_word(&t, path, "2");
    expect_word(&t, path, "Dimension");
    if (next_int(&t, path) != m->dim)
        fuzz_fail("%s: dimension differs", path);
    expect_word(&t, path, "Vertices");
    if (next_int(&t, path) != m->nvertex)
        fuzz_fail("%s: vertex count differs", path);
    for (cog_index v = 0; v < m->nvertex; v++) {
        for (int d = 0; d < m->dim; d++) {
            const char *s = next_token(&t);
            char *end;
            double x = strtod(s, &end);
            if (end == s || *end || memcmp(&x, &m->xyz[3 * (size_t)v + d], sizeof x) != 0)
                fuzz_fail("%s: vertex %d coordinate %d is \"%s\", the mesh has %.17g", path, (int)v, d, s,
                          m->xyz[3 * (size_t)v + d]);
        }
        expect_word(&t, path, "0");
    }
    if (m->dim == 3) {
        check_simplices(&t, path, "Tetrahedra", 4, m->ncell, m->cells, m->cell_label, 0);
        check_simplices(&t, path, "Triangles", 3, m->nfacet, m->facets, m->facet_face, 1);
    } else {
        check_simplices(&t, path, "Triangles", 3, m->ncell, m->cells, m->cell_label, 0);
        check_simplices(&t, path, "Edges", 2, m->nfacet, m->facets, m->facet_face, 1);
    }
    expect_word(&t, path, "End");
    free(t.text);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    fuzz_bytes b = {data, size, 0};
    int power = (int)(fuzz_u8(&b) % 121) * 5 - 300;
    cog_context ctx;
    fuzz_context(&ctx);
    cog_status st;
    cog_labelgrid *g = fuzz_grid(&b, &st, &ctx);
    if (!g)
        fuzz_fail("a grid of distinct labels above INT32_MIN was refused: %s", ctx.message);
    cog_geometry *geo = NULL;
    if (g->nx < 2 || g->ny < 2 || cog_voxel_geometry_create(&ctx, g, &geo) != COG_OK) {
        cog_labelgrid_free(g);
        return 0;
    }
    cog_mesh_options mo;
    cog_mesh_options_init(&mo);
    mo.optimize = 0;
    mo.quality = 0;
    mo.keep_background = 1;
    for (int d = 0; d < 3; d++)
        mo.boundary_axis[d] = g->spacing[d];
    mo.face_table = g;
    cog_mesh *m = NULL;
    st = cog_mesh_generate(&ctx, geo, &mo, &m);
    if (st != COG_OK && st != COG_PARTIAL)
        fuzz_fail("meshing: %s", ctx.message);
    double s = pow(10.0, power);
    for (size_t i = 0; i < 3 * (size_t)m->nvertex; i++)
        m->xyz[i] *= s;
    static const char *const formats[] = {"vtu", "vtk", "msh4", "msh2", "mesh", "inp", "stl", "ply", "obj", "svg"};
    for (size_t i = 0; i < sizeof formats / sizeof formats[0]; i++) {
        const char *fmt = formats[i];
        bool surface = strcmp(fmt, "stl") == 0 || strcmp(fmt, "ply") == 0 || strcmp(fmt, "obj") == 0;
        if ((surface && m->dim != 3) || (strcmp(fmt, "svg") == 0 && m->dim != 2))
            continue;
        char name[4200];
        if (snprintf(name, sizeof name, "%s/mesh.%s", fuzz_dir(), fmt) >= (int)sizeof name)
            fuzz_fail("scratch path too long: %s", fuzz_dir());
        st = cog_write_mesh(&ctx, name, m, fmt);
        if (st != COG_OK)
            fuzz_fail("writing %s (%d labels from %d to %d, scale 1e%d): %s", fmt, (int)m->nlabel,
                      (int)m->label_value[0], (int)m->label_value[m->nlabel - 1], power, ctx.message);
        struct stat sb;
        if (stat(name, &sb) != 0 || sb.st_size == 0)
            fuzz_fail("%s: written empty or not at all", name);
        if (strcmp(fmt, "vtu") == 0 || strcmp(fmt, "vtk") == 0)
            check_vtk(name, m);
        else if (strcmp(fmt, "mesh") == 0)
            check_medit(name, m);
        remove(name);
    }
    cog_mesh_free(m);
    cog_geometry_free(geo);
    cog_labelgrid_free(g);
    return 0;
}
