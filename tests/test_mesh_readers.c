/*
 * test_mesh_readers.c: meshes as inputs (cog_read_mesh). What cogmesh
 * writes reads back: .msh 4.1 and 2.2, .vtu and .vtk, cells, labels
 * (also 0 and negative ones, which Gmsh files carry as numbered physical
 * groups named label_L) and point data; hand-written Gmsh files with
 * entities, tags out of order and foreign sections; truncated and corrupt
 * files refused with one sentence.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "cogmesh.h"
#include "cogmesh_io.h"
#include "testlib_geometry.h"
#include "testlib_scratch.h"

static cog_mesh *make_mesh(const char *shape, int nz, int keep_background)
{
    cog_labelgrid *grid;
    cog_geometry *geo;
    tg_synth(shape, 16, 14, nz, NULL, NULL, NULL, &grid, &geo);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    o.face_table = grid;
    o.keep_background = keep_background;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh *m = NULL;
    if (cog_mesh_generate(&ctx, geo, &o, &m) != COG_OK)
        fail_msg("%s", ctx.message);
    cog_geometry_free(geo);
    cog_labelgrid_free(grid);
    return m;
}

/* Writes m as format with a point array "f" (x + 2y), reads it back and
 * compares. tol: coordinates (0: exact). */
static void round_trip(const cog_mesh *m, const char *format, const char *ext, double tol)
{
    char path[4096];
    char name[64];
    snprintf(name, sizeof name, "rt_%s_%d.%s", format, (int)m->nlabel, ext);
    test_scratch_path(name, path, sizeof path);
    double *f = malloc(sizeof *f * (size_t)m->nvertex);
    assert_non_null(f);
    for (cog_index v = 0; v < m->nvertex; v++)
        f[v] = m->xyz[3 * v] + 2 * m->xyz[3 * v + 1];
    cog_mesh_field field = {"f", f, NULL};
    cog_mesh_write_options wo;
    memset(&wo, 0, sizeof wo);
    wo.nfield = 1;
    wo.field = &field;
    cog_context ctx;
    cog_context_init(&ctx);
    if (cog_write_mesh_opt(&ctx, path, m, format, &wo) != COG_OK)
        fail_msg("%s", ctx.message);
    cog_mesh_input in;
    if (cog_read_mesh(&ctx, path, NULL, &in) != COG_OK)
        fail_msg("%s", ctx.message);
    assert_int_equal(in.dim, m->dim);
    assert_int_equal(in.npoint, m->nvertex);
    assert_int_equal(in.ncell, m->ncell);
    int K = m->dim + 1;
    /* Gmsh files list the cells by label: match them by their vertices. */
    int64_t matched = 0;
    for (cog_index c = 0, at = 0; c < in.ncell; c++) {
        const cog_index *v = in.cells + (size_t)K * c;
        for (cog_index tries = 0; tries < m->ncell; tries++, at = (at + 1) % m->ncell)
            if (memcmp(v, m->cells + (size_t)K * at, sizeof(cog_index) * (size_t)K) == 0)
                break;
        if (memcmp(v, m->cells + (size_t)K * at, sizeof(cog_index) * (size_t)K) == 0 && in.label[c] == m->cell_label[at])
            matched++;
        at = (at + 1) % m->ncell;
    }
    assert_int_equal(matched, m->ncell);
    for (cog_index v = 0; v < m->nvertex; v++)
        for (int d = 0; d < 3; d++) {
            double a = in.xyz[3 * v + d], b = m->xyz[3 * v + d];
            if (fabs(a - b) > tol * (1 + fabs(b)))
                fail_msg("%s: point %d coordinate %d: %.17g, written %.17g", path, (int)v, d, a, b);
        }
    int found = 0;
    for (int32_t k = 0; k < in.nfield; k++)
        if (strcmp(in.field[k].name, "f") == 0) {
            found = 1;
            for (cog_index v = 0; v < m->nvertex; v++)
                assert_true(fabs(in.field[k].value[v] - f[v]) <= tol * (1 + fabs(f[v])) + 1e-12 * fabs(f[v]));
        }
    assert_true(found);
    cog_mesh_input_free(&in);
    free(f);
}

static void test_round_trips(void **state)
{
    (void)state;
    cog_mesh *m3 = make_mesh("shells", 12, 0);
    cog_mesh *k3 = make_mesh("touching", 12, 1); /* label 0 meshed: numbered physical groups */
    cog_mesh *m2 = make_mesh("shells", 1, 0);
    const cog_mesh *all[3] = {m3, k3, m2};
    for (int i = 0; i < 3; i++) {
        round_trip(all[i], "msh4", "msh", 0);
        round_trip(all[i], "msh2", "msh", 0);
        round_trip(all[i], "vtu", "vtu", 1e-6);
        round_trip(all[i], "vtk", "vtk", 1e-6);
    }
    cog_mesh_free(m3);
    cog_mesh_free(k3);
    cog_mesh_free(m2);
}

static const char *msh41 =
    "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n"
    "$PhysicalNames\n2\n3 5 \"liver\"\n3 6 \"label_-7\"\n$EndPhysicalNames\n"
    "$Comments\nanything $Nodes here\n$EndComments\n"
    "$Entities\n0 0 0 2\n1 0 0 0 1 1 1 1 5 0\n2 0 0 0 1 1 1 1 6 0\n$EndEntities\n"
    "$Nodes\n2 5 10 50\n3 1 0 3\n10\n20\n30\n0 0 0\n1 0 0\n0 1 0\n3 2 0 2\n40\n50\n0 0 1\n1 1 1\n$EndNodes\n"
    "$Elements\n2 2 1 2\n3 1 4 1\n1 10 20 30 40\n3 2 4 1\n2 20 30 40 50\n$EndElements\n"
    "$NodeData\n1\n\"t\"\n1\n0\n3\n0\n1\n5\n10 1\n20 2\n30 3\n40 4\n50 5\n$EndNodeData\n";

static const char *msh22 =
    "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n"
    "$Nodes\n5\n7 0 0 0\n3 1 0 0\n9 0 1 0\n1 0 0 1\n2 1 1 1\n$EndNodes\n"
    "$Elements\n4\n1 15 2 0 1 7\n2 2 2 3 3 7 3 9\n3 4 2 4 4 7 3 9 1\n4 4 2 8 8 3 9 1 2\n$EndElements\n";

static void test_hand_written(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_input in;
    assert_int_equal(cog_msh_parse(&ctx, "a.msh", msh41, strlen(msh41), &in), COG_OK);
    assert_int_equal(in.dim, 3);
    assert_int_equal(in.npoint, 5);
    assert_int_equal(in.ncell, 2);
    assert_int_equal(in.label[0], 5);  /* physical tag */
    assert_int_equal(in.label[1], -7); /* group named label_-7 */
    assert_int_equal(in.cells[4], 1);
    assert_int_equal(in.cells[7], 4);
    assert_true(in.xyz[3 * 4 + 0] == 1 && in.xyz[3 * 4 + 2] == 1);
    assert_int_equal(in.nfield, 1);
    assert_string_equal(in.field[0].name, "t");
    assert_true(in.field[0].value[3] == 4);
    cog_mesh_input_free(&in);
    assert_int_equal(cog_msh_parse(&ctx, "b.msh", msh22, strlen(msh22), &in), COG_OK);
    assert_int_equal(in.dim, 3);
    assert_int_equal(in.ncell, 2); /* the point and the triangle skipped */
    assert_int_equal(in.label[0], 4);
    assert_int_equal(in.label[1], 8);
    assert_int_equal(in.cells[0], 0); /* tag 7 is the first node */
    assert_int_equal(in.cells[3], 3);
    cog_mesh_input_free(&in);
}

static void expect_refused(const char *text, size_t n, const char *phrase)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_input in;
    char *buf = malloc(n + 1);
    assert_non_null(buf);
    memcpy(buf, text, n);
    buf[n] = 0;
    cog_status st = cog_msh_parse(&ctx, "bad.msh", buf, n, &in);
    free(buf);
    if (st != COG_ERR_FORMAT)
        fail_msg("%.*s...: status %d, expected a format error", (int)(n < 60 ? n : 60), text, (int)st);
    assert_int_equal(in.ncell, 0);
    assert_null(in.xyz);
    assert_true(strncmp(ctx.message, "bad.msh: expected", 17) == 0);
    assert_null(strchr(ctx.message, '\n'));
    if (phrase && !strstr(ctx.message, phrase))
        fail_msg("message \"%s\" lacks \"%s\"", ctx.message, phrase);
}

static void test_refused(void **state)
{
    (void)state;
    /* Every cut before the end of $Elements is refused. */
    const char *end = strstr(msh41, "$EndElements");
    for (size_t n = 0; n < (size_t)(end - msh41) + 11; n++)
        expect_refused(msh41, n, NULL);
    end = strstr(msh22, "$EndElements");
    for (size_t n = 0; n < (size_t)(end - msh22) + 11; n++)
        expect_refused(msh22, n, NULL);
    const char *binary = "$MeshFormat\n4.1 1 8\n$EndMeshFormat\n";
    expect_refused(binary, strlen(binary), "binary");
    const char *hex = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n1\n1 0 0 0\n$EndNodes\n"
                      "$Elements\n1\n1 5 2 1 1 1 1 1 1 1 1 1 1\n$EndElements\n";
    expect_refused(hex, strlen(hex), "tetrahedra");
    const char *missing = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n1\n1 0 0 0\n$EndNodes\n"
                          "$Elements\n1\n1 4 2 1 1 1 2 3 4\n$EndElements\n";
    expect_refused(missing, strlen(missing), "tag 2 missing");
    const char *huge = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n2000000000\n";
    expect_refused(huge, strlen(huge), "truncated");
    const char *none = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n1\n1 0 0 0\n$EndNodes\n"
                       "$Elements\n1\n1 15 2 1 1 1\n$EndElements\n";
    expect_refused(none, strlen(none), "found none");
    const char *nan = "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n$Nodes\n1\n1 nan 0 0\n$EndNodes\n";
    expect_refused(nan, strlen(nan), "finite");
    const char *other = "solid x\nfacet normal 0 0 1\n";
    expect_refused(other, strlen(other), "$MeshFormat");
    /* Files: not there, and a .vtu that is not one. */
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_input in;
    char path[4096];
    test_scratch_path("absent.msh", path, sizeof path);
    assert_int_equal(cog_read_mesh(&ctx, path, NULL, &in), COG_ERR_IO);
    test_scratch_path("text.vtu", path, sizeof path);
    test_write_text(path, "not xml at all\n");
    assert_int_equal(cog_read_mesh(&ctx, path, NULL, &in), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "expected a VTK XML"));
    assert_null(strchr(ctx.message, '\n'));
    /* A cell array that is not there is named with those that are. */
    cog_mesh *m = make_mesh("sphere", 8, 0);
    test_scratch_path("sphere.vtu", path, sizeof path);
    assert_int_equal(cog_write_mesh(&ctx, path, m, "vtu"), COG_OK);
    assert_int_equal(cog_read_mesh(&ctx, path, "material", &in), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "\"material\""));
    assert_non_null(strstr(ctx.message, "\"label_beyond\""));
    assert_int_equal(cog_read_mesh(&ctx, path, "face", &in), COG_OK); /* another integer array */
    cog_mesh_input_free(&in);
    cog_mesh_free(m);
    assert_int_equal(cog_is_mesh_path("a/b.MSH"), 1);
    assert_int_equal(cog_is_mesh_path("a.vtk/b.nii"), 0);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_round_trips),
        cmocka_unit_test(test_hand_written),
        cmocka_unit_test(test_refused),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
