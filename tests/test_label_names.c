/*
 * test_label_names.c: names of labels and world frames, from files as the
 * programs that write them write them: an ITK-SNAP label description file,
 * a 3D Slicer colour table (text and CSV), a FreeSurfer LUT excerpt, a
 * palette, 3D Slicer segmentations (.seg.nrrd: one layer, several layers
 * overlapping or not, the older one-segment-per-layer form) with Slicer's
 * whole header field set, NIfTI with and without qform/sform, MetaImage
 * and TIFF; the command line's L=NAME list; the names each format's
 * groups get (sanitised, unique); moving a mesh between frames (cells stay
 * positive, each label's surface still encloses its volume). Bad input: a
 * malformed line, a label twice, two labels with one name, each one
 * sentence naming the file and line.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "cogmesh_io.h"
#include "image_write.h"
#include "medical_write.h"
#include "mesh_write_private.h"
#include "synth.h"
#include "testlib_mesh.h"
#include "testlib_scratch.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>
#include <unistd.h>
#include <zlib.h>

/* ---- names files ------------------------------------------------------------- */

static void read_names_ok(const char *name, const char *text, cog_label_names *t)
{
    char path[4096];
    test_scratch_path(name, path, sizeof path);
    test_write_text(path, text);
    cog_context ctx;
    cog_context_init(&ctx);
    memset(t, 0, sizeof *t);
    cog_status st = cog_label_names_read(&ctx, path, t);
    if (st != COG_OK)
        fail_msg("%s: %s", name, ctx.message);
}

/* Reading fails with COG_ERR_FORMAT and a message holding "FILE:LINE" and frag. */
static void read_names_fails(const char *name, const char *text, int line, const char *frag)
{
    char path[4096], where[4200];
    test_scratch_path(name, path, sizeof path);
    test_write_text(path, text);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_label_names t = {0};
    cog_status st = cog_label_names_read(&ctx, path, &t);
    if (st != COG_ERR_FORMAT)
        fail_msg("%s: expected a format error, got %d (%s)", name, (int)st, ctx.message);
    snprintf(where, sizeof where, "%s:%d", path, line);
    if (!strstr(ctx.message, where) || !strstr(ctx.message, frag))
        fail_msg("%s: message \"%s\" lacks \"%s\" or \"%s\"", name, ctx.message, where, frag);
    assert_int_equal(t.n, 0);
    cog_label_names_free(&t);
}

static void expect_name(const cog_label_names *t, int32_t label, const char *name)
{
    const char *got = cog_label_names_get(t, label);
    if (!got || strcmp(got, name) != 0)
        fail_msg("label %d: expected \"%s\", found \"%s\"", (int)label, name, got ? got : "(none)");
}

/* As ITK-SNAP 3.8/4.0 writes it (File > Export label descriptions). */
static const char itksnap[] =
    "################################################\n"
    "# ITK-SnAP Label Description File\n"
    "# File format: \n"
    "# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL\n"
    "# Fields: \n"
    "#    IDX:   Zero-based index \n"
    "#    -R-:   Red color component (0..255)\n"
    "#    -G-:   Green color component (0..255)\n"
    "#    -B-:   Blue color component (0..255)\n"
    "#    -A-:   Label transparency (0.00 .. 1.00)\n"
    "#    VIS:   Label visibility (0 or 1)\n"
    "#    IDX:   Label mesh visibility (0 or 1)\n"
    "#  LABEL:   Label description \n"
    "################################################\n"
    "    0     0    0    0        0  0  0    \"Clear Label\"\n"
    "    1   255    0    0        1  1  1    \"liver\"\n"
    "    2     0  255    0        1  1  1    \"portal vein\"\n"
    "    3     0    0  255        1  1  1    \"Label 3\"\n"
    "   12   255  255    0      0.5  1  1    \"hepatic \"vein\"\"\n";

/* The head of a 3D Slicer colour table (GenericAnatomyColors), as Slicer
 * writes .ctbl / .txt tables. */
static const char slicer_ctbl[] =
    "# Color table file /opt/Slicer/share/Slicer-5.2/ColorFiles/GenericAnatomyColors.txt\n"
    "# 5 values\n"
    "0 background 0 0 0 0\n"
    "1 tissue 128 174 128 255\n"
    "2 bone 241 214 145 255\n"
    "3 skin 177 122 101 255\n"
    "4 connective_tissue 111 184 210 255\n";

/* Slicer 5.4's CSV colour tables. */
static const char slicer_csv[] =
    "LabelValue,Name,Color_R,Color_G,Color_B,Color_A\n"
    "0,background,0,0,0,0\n"
    "1,liver,221,130,101,255\n"
    "2,\"portal vein\",0,151,206,255\n";

/* The head of FreeSurferColorLUT.txt. */
static const char freesurfer[] =
    "#$Id: FreeSurferColorLUT.txt,v 1.105 2015/07/29 18:24:53 greve Exp $\n"
    "\n"
    "#No. Label Name:                            R   G   B   A\n"
    "\n"
    "0   Unknown                                 0   0   0   0\n"
    "1   Left-Cerebral-Exterior                  70  130 180 0\n"
    "2   Left-Cerebral-White-Matter              245 245 245 0\n"
    "3   Left-Cerebral-Cortex                    205 62  78  0\n"
    "4   Left-Lateral-Ventricle                  120 18  134 0\n"
    "\n"
    "# Below is the color table for the cortical labels of the seg volume\n"
    "1000    ctx-lh-unknown                      25  5   25  0\n"
    "1001    ctx-lh-bankssts                     25  100 40  0\n";

static void test_names_files(void **state)
{
    (void)state;
    cog_label_names t;
    read_names_ok("itksnap.txt", itksnap, &t);
    assert_int_equal(t.n, 5);
    expect_name(&t, 0, "Clear Label");
    expect_name(&t, 1, "liver");
    expect_name(&t, 2, "portal vein");
    expect_name(&t, 3, "Label 3");
    expect_name(&t, 12, "hepatic \"vein\"");
    assert_true(strstr(t.entry[2].where, "itksnap.txt:17") != NULL);
    cog_label_names_free(&t);

    read_names_ok("generic.ctbl", slicer_ctbl, &t);
    assert_int_equal(t.n, 5);
    expect_name(&t, 0, "background");
    expect_name(&t, 4, "connective_tissue");
    cog_label_names_free(&t);

    read_names_ok("colors.csv", slicer_csv, &t);
    assert_int_equal(t.n, 3);
    expect_name(&t, 2, "portal vein");
    cog_label_names_free(&t);

    read_names_ok("FreeSurferColorLUT.txt", freesurfer, &t);
    assert_int_equal(t.n, 7);
    expect_name(&t, 2, "Left-Cerebral-White-Matter");
    expect_name(&t, 1001, "ctx-lh-bankssts");
    assert_null(cog_label_names_get(&t, 5));
    cog_label_names_free(&t);

    /* A palette: several colours may share a label and its name. */
    read_names_ok("layers.palette", "# layers of profile A\n#c8a060 1 sandstone\n#c8a061 1\n#606060 2 shale\n"
                  "#2040c0 3 grey limestone\n#000000 0\n", &t);
    assert_int_equal(t.n, 3);
    expect_name(&t, 3, "grey limestone");
    assert_null(cog_label_names_get(&t, 0));
    cog_label_names_free(&t);
}

static void test_names_files_bad(void **state)
{
    (void)state;
    read_names_fails("short.txt", "0 background 0 0 0 0\n1 liver\n", 2, "LABEL NAME R G B A");
    read_names_fails("noquote.txt", "    0     0    0    0        0  0  0    \"Clear Label\"\n"
                     "    1   255    0    0        1  1  1    liver\n", 2, "ITK-SNAP");
    read_names_fails("twice.txt", "1 liver 1 2 3 255\n2 spleen 1 2 3 255\n1 kidney 1 2 3 255\n", 3,
                     "found label 1 again");
    /* Two labels with one name: the sentence names both lines. */
    read_names_fails("samename.txt", "# two liver lines\n1 liver 1 2 3 255\n\n4 liver 1 2 3 255\n", 4,
                     "samename.txt:2");
    read_names_fails("words.txt", "1 liver red green blue 255\n", 1, "expected");
    read_names_fails("twonames.palette", "#c8a060 1 sandstone\n#c8a061 1 shale\n", 2, "one name for label 1");
    read_names_fails("badpal.palette", "#c8a060 1 sandstone\n#c8a06 2 shale\n", 2, "#rrggbb");
    char path[4096];
    test_scratch_path("empty.txt", path, sizeof path);
    test_write_text(path, "# nothing here\n\n");
    cog_context ctx;
    cog_context_init(&ctx);
    cog_label_names t = {0};
    assert_int_equal(cog_label_names_read(&ctx, path, &t), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "found no entry"));
    test_scratch_path("missing.txt", path, sizeof path);
    assert_int_equal(cog_label_names_read(&ctx, path, &t), COG_ERR_IO);
    assert_non_null(strstr(ctx.message, "missing.txt"));
}

static void test_names_list(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_label_names t = {0};
    assert_int_equal(cog_label_names_parse(&ctx, "1=liver,2=portal vein, 7 = kidney ,-3=negative", &t), COG_OK);
    assert_int_equal(t.n, 4);
    expect_name(&t, 2, "portal vein");
    expect_name(&t, 7, "kidney");
    expect_name(&t, -3, "negative");
    assert_int_equal(t.entry[0].label, -3);
    /* A later source replaces names and may swap them. */
    cog_label_names over = {0};
    assert_int_equal(cog_label_names_parse(&ctx, "1=portal vein,2=liver", &over), COG_OK);
    assert_int_equal(cog_label_names_merge(&ctx, &t, &over), COG_OK);
    expect_name(&t, 1, "portal vein");
    expect_name(&t, 2, "liver");
    expect_name(&t, 7, "kidney");
    cog_label_names_free(&over);
    /* ... but two labels with one name after the merge fail. */
    assert_int_equal(cog_label_names_parse(&ctx, "9=kidney", &over), COG_OK);
    assert_int_equal(cog_label_names_merge(&ctx, &t, &over), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "\"kidney\" for label"));
    expect_name(&t, 7, "kidney");
    cog_label_names_free(&over);
    cog_label_names_free(&t);

    static const struct { const char *list, *frag; } bad[] = {
        {"1liver", "item 1"},          {"x=liver", "item 1"},     {"1=liver,2=", "empty"},
        {"1=a,1=b", "label 1 again"},  {"1=a,2=a", "\"a\" for label 2"}, {"1=a\tb", "control"},
        {"", "item 1"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        cog_label_names u = {0};
        cog_status st = cog_label_names_parse(&ctx, bad[i].list, &u);
        if (st != COG_ERR_ARG || !strstr(ctx.message, bad[i].frag) || !strstr(ctx.message, "--names"))
            fail_msg("--names \"%s\": status %d, message \"%s\" (expected \"%s\")", bad[i].list, (int)st,
                     ctx.message, bad[i].frag);
        assert_int_equal(u.n, 0);
    }
}

/* ---- group names ------------------------------------------------------------------ */

/* A mesh with only the tables the names are made of. */
static cog_mesh table_mesh(int32_t nlabel, int32_t *values, int32_t nface, int32_t *pairs)
{
    cog_mesh m;
    memset(&m, 0, sizeof m);
    m.dim = 3;
    m.nlabel = nlabel;
    m.label_value = values;
    m.nface = nface;
    m.face_label = pairs;
    return m;
}

static void assert_all_distinct(const cog_group_names *g, int fold)
{
    int32_t n = g->nlabel + g->nid;
    for (int32_t i = 0; i < n; i++)
        for (int32_t j = i + 1; j < n; j++) {
            const char *a = i < g->nlabel ? g->label[i] : g->face[i - g->nlabel];
            const char *b = j < g->nlabel ? g->label[j] : g->face[j - g->nlabel];
            if ((fold ? strcasecmp(a, b) : strcmp(a, b)) == 0)
                fail_msg("groups %d and %d are both named \"%s\"", (int)i, (int)j, a);
        }
}

static void test_group_names(void **state)
{
    (void)state;
    int32_t values[] = {1, 2, 5, 6};
    int32_t pairs[] = {0, 1, 0, 2, 1, 2, 2, 5, 5, 6};
    cog_mesh m = table_mesh(4, values, 5, pairs);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_group_names g;

    /* No names: today's numbered names, in every style. */
    assert_int_equal(cog_group_names_build(&ctx, &m, NULL, COG_NAMES_GMSH, &g), COG_OK);
    assert_string_equal(g.label[0], "label_1");
    assert_string_equal(g.face[0], "face_0_1");
    assert_string_equal(g.face[5], "boundary_1");
    assert_int_equal(g.any_named, 0);
    cog_group_names_free(&g);
    assert_int_equal(cog_group_names_build(&ctx, &m, NULL, COG_NAMES_ABAQUS, &g), COG_OK);
    assert_string_equal(g.label[2], "LABEL_5");
    assert_string_equal(g.face[3], "FACE_2_5");
    cog_group_names_free(&g);

    cog_label_names names = {0};
    assert_int_equal(cog_label_names_parse(&ctx, "1=liver,2=portal vein,6=box", &names), COG_OK);
    cog_mesh_write_options o = {.names = &names};
    assert_int_equal(cog_group_names_build(&ctx, &m, &o, COG_NAMES_GMSH, &g), COG_OK);
    assert_string_equal(g.label[0], "liver");
    assert_string_equal(g.label[1], "portal_vein");
    assert_string_equal(g.label[2], "label_5");
    assert_string_equal(g.label[3], "box_2");       /* "box" names the domain box */
    assert_string_equal(g.face[0], "liver|background");
    assert_string_equal(g.face[1], "portal_vein|background");
    assert_string_equal(g.face[2], "liver|portal_vein");
    assert_string_equal(g.face[3], "portal_vein|label_5");
    assert_string_equal(g.face[4], "label_5|box_2");
    assert_string_equal(g.face[5], "liver|box");
    assert_string_equal(g.face[7], "boundary_5");   /* a label without a name keeps its names */
    assert_string_equal(g.face[8], "box_2|box");
    assert_all_distinct(&g, 0);
    cog_group_names_free(&g);
    assert_int_equal(cog_group_names_build(&ctx, &m, &o, COG_NAMES_ABAQUS, &g), COG_OK);
    assert_string_equal(g.label[1], "PORTAL_VEIN");
    assert_string_equal(g.face[2], "LIVER__PORTAL_VEIN");
    assert_string_equal(g.face[5], "LIVER__BOX");
    assert_string_equal(g.face[0], "LIVER__BACKGROUND");
    assert_all_distinct(&g, 1);
    cog_group_names_free(&g);
    cog_label_names_free(&names);

    /* Sanitising: quotes, bars, blanks, UTF-8, names that fold together,
     * names that start with a digit, long names (Abaqus: 80 characters
     * for "A__B_S4"). */
    char longname[200];
    memset(longname, 'x', 150);
    longname[150] = 0;
    assert_int_equal(cog_label_names_set(&ctx, &names, 1, "Leber \"links\" | oben", "t"), COG_OK);
    assert_int_equal(cog_label_names_set(&ctx, &names, 2, "LEBER 'links' - oben", "t"), COG_OK);
    assert_int_equal(cog_label_names_set(&ctx, &names, 5, "3. Ventrikel \xc3\xa4", "t"), COG_OK);
    assert_int_equal(cog_label_names_set(&ctx, &names, 6, longname, "t"), COG_OK);
    assert_int_equal(cog_label_names_set(&ctx, &names, 0, "Clear Label", "t"), COG_OK);
    assert_int_equal(cog_group_names_build(&ctx, &m, &o, COG_NAMES_GMSH, &g), COG_OK);
    assert_string_equal(g.label[0], "Leber_links_oben");
    assert_string_equal(g.label[1], "LEBER_links_-_oben");
    assert_string_equal(g.label[2], "3._Ventrikel_\xc3\xa4");
    assert_int_equal(strlen(g.label[3]), 120);
    assert_string_equal(g.face[0], "Leber_links_oben|Clear_Label");
    assert_all_distinct(&g, 0);
    for (int32_t i = 0; i < g.nid; i++)
        assert_null(strpbrk(g.face[i], " \"'\\"));
    cog_group_names_free(&g);
    assert_int_equal(cog_group_names_build(&ctx, &m, &o, COG_NAMES_ABAQUS, &g), COG_OK);
    assert_string_equal(g.label[0], "LEBER_LINKS_OBEN");
    assert_string_equal(g.label[1], "LEBER_LINKS_OBEN_2");
    assert_string_equal(g.label[2], "L_3_VENTRIKEL");
    assert_true(strlen(g.label[3]) <= 36);
    for (int32_t i = 0; i < g.nid; i++) {
        assert_true(strlen(g.face[i]) + 3 <= 80);
        for (const char *p = g.face[i]; *p; p++)
            assert_true((*p >= 'A' && *p <= 'Z') || (*p >= '0' && *p <= '9') || *p == '_');
    }
    assert_all_distinct(&g, 1);
    cog_group_names_free(&g);
    cog_label_names_free(&names);
}

/* ---- world frames ---------------------------------------------------------------- */

/* Signed volume each label's surface encloses (facets outward from their
 * inside label, inward for the label beyond). */
static double enclosed(const cog_mesh *m, int32_t label)
{
    double v = 0;
    for (cog_index f = 0; f < m->nfacet; f++) {
        const double *a = m->xyz + 3 * (size_t)m->facets[3 * (size_t)f],
                     *b = m->xyz + 3 * (size_t)m->facets[3 * (size_t)f + 1],
                     *c = m->xyz + 3 * (size_t)m->facets[3 * (size_t)f + 2];
        double flux = (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
                       a[2] * (b[0] * c[1] - b[1] * c[0])) / 6;
        if (m->facet_labels[2 * (size_t)f] == label)
            v += flux;
        else if (m->facet_labels[2 * (size_t)f + 1] == label)
            v -= flux;
    }
    return v;
}

static void test_frames(void **state)
{
    (void)state;
    int s[3];
    assert_int_equal(cog_frame_signs("RAS", s), 1);
    assert_true(s[0] == 1 && s[1] == 1 && s[2] == 1);
    assert_int_equal(cog_frame_signs("LPS", s), 1);
    assert_true(s[0] == -1 && s[1] == -1 && s[2] == 1);
    assert_int_equal(cog_frame_signs("las", s), 1);
    assert_true(s[0] == -1 && s[1] == 1 && s[2] == 1);
    assert_int_equal(cog_frame_signs("ARS", s), 0);
    assert_int_equal(cog_frame_signs("scanner-xyz", s), 0);
    assert_int_equal(cog_frame_signs("", s), 0);

    cog_synth_params p;
    cog_synth_params_init(&p);
    snprintf(p.shape, sizeof p.shape, "touching");
    p.n[0] = 20, p.n[1] = 16, p.n[2] = 12;
    p.spacing[0] = 1, p.spacing[1] = 1.25, p.spacing[2] = 1.5;
    p.origin[0] = 3, p.origin[1] = -7, p.origin[2] = 2;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = NULL;
    assert_int_equal(cog_synth_generate(&ctx, &p, &g, NULL), COG_OK);
    cog_geometry *geo = NULL;
    assert_int_equal(cog_voxel_geometry_create(&ctx, g, &geo), COG_OK);
    cog_mesh_options mo;
    cog_mesh_options_init(&mo);
    mo.face_table = g;
    mo.quality = 0;
    cog_mesh *m = NULL;
    assert_int_equal(cog_mesh_generate(&ctx, geo, &mo, &m), COG_OK);
    double *orig = malloc(3 * (size_t)m->nvertex * sizeof *orig);
    memcpy(orig, m->xyz, 3 * (size_t)m->nvertex * sizeof *orig);
    double before[2];
    for (int i = 0; i < 2; i++)
        before[i] = enclosed(m, m->label_value[i]);
    assert_true(before[0] > 0 && fabs(before[0] - m->label_volume[0]) < 1e-9 * before[0]);

    /* LPS -> RAS: x and y change sign, a rotation: nothing else changes. */
    cog_index cell0[4];
    memcpy(cell0, m->cells, sizeof cell0);
    assert_int_equal(cog_mesh_convert_frame(&ctx, m, "LPS", "RAS"), COG_OK);
    for (cog_index v = 0; v < m->nvertex; v++) {
        assert_true(m->xyz[3 * v] == -orig[3 * v] && m->xyz[3 * v + 1] == -orig[3 * v + 1]);
        assert_true(m->xyz[3 * v + 2] == orig[3 * v + 2]);
        assert_false(signbit(m->xyz[3 * v]) && m->xyz[3 * v] == 0);
    }
    assert_memory_equal(cell0, m->cells, sizeof cell0);
    assert_int_equal(mesh_count_inverted(m), 0);
    assert_null(mesh_check_conforming(m));
    for (int i = 0; i < 2; i++)
        assert_true(fabs(enclosed(m, m->label_value[i]) - before[i]) < 1e-9 * before[i]);

    /* RAS -> LAS: a reflection; cells reordered to stay positive, facets to
     * keep their side. */
    assert_int_equal(cog_mesh_convert_frame(&ctx, m, "RAS", "LAS"), COG_OK);
    for (cog_index v = 0; v < m->nvertex; v++)
        assert_true(m->xyz[3 * v] == orig[3 * v] && m->xyz[3 * v + 1] == -orig[3 * v + 1]);
    assert_int_equal(mesh_count_inverted(m), 0);
    assert_null(mesh_check_conforming(m));
    for (int i = 0; i < 2; i++)
        assert_true(fabs(enclosed(m, m->label_value[i]) - before[i]) < 1e-9 * before[i]);
    assert_int_equal(cog_mesh_convert_frame(&ctx, m, "LAS", "scanner-xyz"), COG_ERR_ARG);
    assert_non_null(strstr(ctx.message, "anatomical"));
    free(orig);
    cog_mesh_free(m);
    cog_geometry_free(geo);
    cog_labelgrid_free(g);
}

/* The frame each reader reports. */
static void read_meta_ok(const char *path, const cog_read_options *o, cog_labelgrid **g, cog_image_meta *meta)
{
    cog_context ctx;
    cog_context_init(&ctx);
    if (cog_read_labels_meta(&ctx, path, o, g, meta) != COG_OK)
        fail_msg("%s: %s", path, ctx.message);
}

static void test_input_frames(void **state)
{
    (void)state;
    cog_synth_params p;
    cog_synth_params_init(&p);
    snprintf(p.shape, sizeof p.shape, "shells");
    p.n[0] = 12, p.n[1] = 10, p.n[2] = 8;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_labelgrid *g = NULL, *r = NULL;
    assert_int_equal(cog_synth_generate(&ctx, &p, &g, NULL), COG_OK);
    static const struct { const char *name; int form; const char *frame, *source; } cases[] = {
        {"f.nii", 0, "RAS", "sform"},  {"f1.nii.gz", 1, "RAS", "qform"}, {"f2.nii", 2, "RAS", "sform"},
        {"f3.nii", 3, "", "without qform and sform"}, {"f.mha", 0, "LPS", "MetaImage"},
        {"f.nrrd", 0, "", "without a space field"},   {"f.inr", 0, "", "INR"},
    };
    char path[4096];
    for (size_t i = 0; i < sizeof cases / sizeof cases[0]; i++) {
        cog_volume_write_options o;
        cog_volume_write_options_init(&o);
        o.nifti_form = cases[i].form;
        test_scratch_path(cases[i].name, path, sizeof path);
        if (cog_write_volume(&ctx, path, g, NULL, &o) != COG_OK)
            fail_msg("%s: %s", path, ctx.message);
        cog_image_meta meta;
        read_meta_ok(path, NULL, &r, &meta);
        if (strcmp(meta.frame, cases[i].frame) != 0 || !strstr(meta.frame_source, cases[i].source))
            fail_msg("%s: frame \"%s\" (%s), expected \"%s\" (%s)", path, meta.frame, meta.frame_source,
                     cases[i].frame, cases[i].source);
        assert_int_equal(meta.names.n, 0);
        cog_image_meta_free(&meta);
        cog_labelgrid_free(r);
    }
    /* A NRRD space field names the frame. (VTK 9.1 reads no NRRD with
     * fewer than 10 samples along x.) */
    test_scratch_path("space.nrrd", path, sizeof path);
    char text[512];
    int k = snprintf(text, sizeof text, "NRRD0004\ntype: uchar\ndimension: 3\nspace: right-anterior-superior\n"
                     "sizes: 12 2 2\nspace directions: (1,0,0) (0,1,0) (0,0,1)\nencoding: raw\n"
                     "space origin: (0,0,0)\n\n");
    for (int i = 0; i < 48; i++)
        text[k++] = (char)(1 + i / 24);
    text[k] = 0;
    test_write_text(path, text);
    cog_image_meta meta;
    read_meta_ok(path, NULL, &r, &meta);
    assert_string_equal(meta.frame, "RAS");
    cog_image_meta_free(&meta);
    cog_labelgrid_free(r);
    test_scratch_path("f.tif", path, sizeof path);
    cog_tiff_write_options to;
    cog_tiff_write_options_init(&to);
    to.type_from_grid = 1;
    assert_int_equal(cog_write_tiff_stack(&ctx, path, g, &to), COG_OK);
    read_meta_ok(path, NULL, &r, &meta);
    assert_string_equal(meta.frame, "");
    assert_non_null(strstr(meta.frame_source, "TIFF stacks carry no world frame"));
    cog_image_meta_free(&meta);
    cog_labelgrid_free(r);
    cog_labelgrid_free(g);
}

/* ---- 3D Slicer segmentations ------------------------------------------------------ */

typedef struct seg_spec {
    const char *name;
    int32_t layer, value;
} seg_spec;

/* Writes a segmentation as 3D Slicer 5 does: NRRD0004, LPS, the segment
 * and segmentation key/value fields, gzip (or raw) samples; one layer is
 * a 3D file, several a 4D one with a leading "list" axis. data holds
 * layers values per voxel, layer fastest. legacy: the older form without
 * LabelValue and Layer. */
static void write_seg(const char *path, int nx, int ny, int nz, int layers, const uint8_t *data, const seg_spec *segs,
                      int nseg, bool gzip, bool legacy)
{
    FILE *f = fopen(path, "wb");
    assert_non_null(f);
    fprintf(f, "NRRD0004\n# Complete NRRD file format specification at:\n"
               "# http://teem.sourceforge.net/nrrd/format.html\ntype: unsigned char\ndimension: %d\n"
               "space: left-posterior-superior\n", layers > 1 ? 4 : 3);
    if (layers > 1)
        fprintf(f, "sizes: %d %d %d %d\nspace directions: none (-0.9375,0,0) (0,-0.9375,0) (0,0,1.25)\n"
                   "kinds: list domain domain domain\n", layers, nx, ny, nz);
    else
        fprintf(f, "sizes: %d %d %d\nspace directions: (-0.9375,0,0) (0,-0.9375,0) (0,0,1.25)\n"
                   "kinds: domain domain domain\n", nx, ny, nz);
    fprintf(f, "encoding: %s\nspace origin: (119.53125,119.53125,-77.4)\nmeasurement frame: (1,0,0) (0,1,0) "
               "(0,0,1)\n", gzip ? "gzip" : "raw");
    for (int s = 0; s < nseg; s++) {
        fprintf(f, "Segment%d_Color:=0.501961 0.682353 0.501961\nSegment%d_ColorAutoGenerated:=1\n"
                   "Segment%d_Extent:=0 %d 0 %d 0 %d\nSegment%d_ID:=Segment_%d\n", s, s, s, nx - 1, ny - 1,
                nz - 1, s, s + 1);
        if (!legacy)
            fprintf(f, "Segment%d_LabelValue:=%d\nSegment%d_Layer:=%d\n", s, (int)segs[s].value, s,
                    (int)segs[s].layer);
        fprintf(f, "Segment%d_Name:=%s\nSegment%d_NameAutoGenerated:=0\nSegment%d_Tags:=Segmentation.Status:"
                   "inprogress|TerminologyEntry:Segmentation category and type - 3D Slicer General Anatomy "
                   "list~SCT^123037004^Anatomical Structure~SCT^10200004^Liver~^^~Anatomic codes - DICOM master "
                   "list~^^~^^|\n", s, segs[s].name, s, s);
    }
    fprintf(f, "Segmentation_ContainedRepresentationNames:=Binary labelmap|Closed surface|\n"
               "Segmentation_ConversionParameters:=Collapse labelmaps|1|Merge the labelmaps into as few shared "
               "labelmaps as possible 1 = created labelmaps will be shared if possible without overwriting each "
               "other.&Compute surface normals|1|Compute surface normals. 1 (default) = surface has surface "
               "normals. 0 = surface does not have surface normals.&Decimation factor|0.0|Desired reduction in "
               "the total number of polygons.&Smoothing factor|-0.5|Smoothing factor.&\n"
               "Segmentation_MasterRepresentation:=Binary labelmap\nSegmentation_ReferenceImageExtentOffset:=0 0 "
               "0\n\n");
    size_t n = (size_t)nx * ny * nz * layers;
    if (!gzip) {
        assert_int_equal(fwrite(data, 1, n, f), n);
    } else {
        z_stream z;
        memset(&z, 0, sizeof z);
        assert_int_equal(deflateInit2(&z, 6, Z_DEFLATED, 31, 8, Z_DEFAULT_STRATEGY), Z_OK);
        size_t cap = deflateBound(&z, (uLong)n);
        unsigned char *out = malloc(cap);
        z.next_in = (unsigned char *)data;
        z.avail_in = (uInt)n;
        z.next_out = out;
        z.avail_out = (uInt)cap;
        assert_int_equal(deflate(&z, Z_FINISH), Z_STREAM_END);
        assert_int_equal(fwrite(out, 1, z.total_out, f), z.total_out);
        deflateEnd(&z);
        free(out);
    }
    assert_int_equal(fclose(f), 0);
}

/* Two overlapping balls and a third one apart, in a grid of 16 x 14 x 10. */
enum { SX = 16, SY = 14, SZ = 10 };
static int in_ball(int i, int j, int k, int b)
{
    static const int c[3][4] = {{5, 7, 5, 4}, {9, 7, 5, 3}, {13, 4, 5, 2}};
    int dx = i - c[b][0], dy = j - c[b][1], dz = k - c[b][2];
    return dx * dx + dy * dy + dz * dz <= c[b][3] * c[b][3];
}

static void test_seg_nrrd(void **state)
{
    (void)state;
    char path[4096];
    size_t nv = (size_t)SX * SY * SZ;
    uint8_t *one = calloc(nv, 1), *two = calloc(2 * nv, 1), *legacy = calloc(3 * nv, 1);
    int64_t count[4] = {0};
    for (int k = 0; k < SZ; k++)
        for (int j = 0; j < SY; j++)
            for (int i = 0; i < SX; i++) {
                size_t v = (size_t)i + SX * ((size_t)j + SY * (size_t)k);
                /* One layer: the second ball cut out of the first. */
                one[v] = in_ball(i, j, k, 1) ? 7 : in_ball(i, j, k, 0) ? 1 : in_ball(i, j, k, 2) ? 2 : 0;
                /* Two layers: the first ball and the third in layer 0, the second in layer 1. */
                two[2 * v] = in_ball(i, j, k, 0) ? 1 : in_ball(i, j, k, 2) ? 2 : 0;
                two[2 * v + 1] = in_ball(i, j, k, 1) ? 1 : 0;
                for (int b = 0; b < 3; b++)
                    legacy[3 * v + b] = (uint8_t)in_ball(i, j, k, b);
                count[in_ball(i, j, k, 1) ? 2 : in_ball(i, j, k, 0) ? 1 : in_ball(i, j, k, 2) ? 3 : 0]++;
            }
    cog_read_options ro;
    cog_read_options_init(&ro);
    cog_labelgrid *g = NULL;
    cog_image_meta meta;

    /* One layer, through VTK: labels kept, names by label value, LPS. */
    const seg_spec segs1[] = {{"liver", 0, 1}, {"portal vein", 0, 7}, {"tumour", 0, 2}, {"empty", 0, 9}};
    test_scratch_path("one.seg.nrrd", path, sizeof path);
    write_seg(path, SX, SY, SZ, 1, one, segs1, 4, true, false);
    read_meta_ok(path, &ro, &g, &meta);
    assert_string_equal(meta.frame, "LPS");
    assert_int_equal(g->nlabel, 4);
    assert_int_equal(meta.names.n, 4);
    expect_name(&meta.names, 1, "liver");
    expect_name(&meta.names, 7, "portal vein");
    expect_name(&meta.names, 9, "empty");
    assert_non_null(strstr(meta.names.entry[1].where, "Segment2_Name"));
    assert_int_equal(g->label_voxels[cog_labelgrid_label_index(g, 7)], count[2]);
    assert_string_equal(meta.note, "");
    cog_image_meta_free(&meta);
    cog_labelgrid_free(g);

    /* Two layers that overlap: refused with a sentence, or flattened. The
     * label values repeat across layers (1 in both), so segments are
     * numbered 1, 2, 3 in file order. */
    const seg_spec segs2[] = {{"liver", 0, 1}, {"portal vein", 1, 1}, {"tumour", 0, 2}};
    for (int gz = 0; gz < 2; gz++) {
        test_scratch_path(gz ? "two.seg.nrrd" : "two_raw.seg.nrrd", path, sizeof path);
        write_seg(path, SX, SY, SZ, 2, two, segs2, 3, gz, false);
        cog_context ctx;
        cog_context_init(&ctx);
        assert_int_equal(cog_read_labels_meta(&ctx, path, &ro, &g, &meta), COG_ERR_FORMAT);
        assert_null(g);
        if (!strstr(ctx.message, path) || !strstr(ctx.message, "\"liver\" (layer 0) and \"portal vein\" (layer 1)") ||
            !strstr(ctx.message, "--flatten-layers"))
            fail_msg("overlap message: %s", ctx.message);
        cog_image_meta_free(&meta);
        cog_read_options flat = ro;
        flat.flatten_layers = 1;
        read_meta_ok(path, &flat, &g, &meta);
        assert_int_equal(g->nlabel, 4);
        for (int l = 0; l < 4; l++)
            assert_int_equal(g->label_voxels[cog_labelgrid_label_index(g, l)], count[l]);
        assert_int_equal(g->type, COG_SAMPLE_U8);
        expect_name(&meta.names, 1, "liver");
        expect_name(&meta.names, 2, "portal vein");
        expect_name(&meta.names, 3, "tumour");
        assert_non_null(strstr(meta.note, "label N+1"));
        assert_non_null(strstr(meta.note, "went to the later one"));
        assert_string_equal(meta.frame, "LPS");
        /* The same world grid as the one-layer file (flipped axes mapped). */
        cog_labelgrid *h = NULL;
        cog_image_meta m1;
        test_scratch_path("one.seg.nrrd", path, sizeof path);
        read_meta_ok(path, &ro, &h, &m1);
        for (int d = 0; d < 3; d++) {
            assert_true(fabs(g->origin[d] - h->origin[d]) < 1e-12);
            assert_true(g->spacing[d] == h->spacing[d]);
        }
        for (size_t v = 0; v < nv; v++) {
            int32_t want = cog_labelgrid_get(h, v) == 7 ? 2 : cog_labelgrid_get(h, v) == 2 ? 3 : cog_labelgrid_get(h, v);
            if (cog_labelgrid_get(g, v) != want)
                fail_msg("voxel %zu: %d, expected %d", v, (int)cog_labelgrid_get(g, v), (int)want);
        }
        cog_image_meta_free(&m1);
        cog_labelgrid_free(h);
        cog_image_meta_free(&meta);
        cog_labelgrid_free(g);
    }

    /* Distinct values across layers are kept; segments that do not overlap
     * need no option. */
    for (size_t v = 0; v < nv; v++) {
        if (two[2 * v] && two[2 * v + 1])
            two[2 * v] = 0;
        if (two[2 * v + 1])
            two[2 * v + 1] = 5;
    }
    const seg_spec segs3[] = {{"liver", 0, 1}, {"portal vein", 1, 5}, {"tumour", 0, 2}};
    test_scratch_path("three.seg.nrrd", path, sizeof path);
    write_seg(path, SX, SY, SZ, 2, two, segs3, 3, true, false);
    read_meta_ok(path, &ro, &g, &meta);
    assert_int_equal(g->label_voxels[cog_labelgrid_label_index(g, 5)], count[2]);
    assert_int_equal(g->label_voxels[cog_labelgrid_label_index(g, 1)], count[1]);
    expect_name(&meta.names, 5, "portal vein");
    assert_null(strstr(meta.note, "N+1"));
    cog_image_meta_free(&meta);
    cog_labelgrid_free(g);

    /* The older form: one segment per layer, no LabelValue/Layer fields;
     * two segments that share a name keep a group each. */
    const seg_spec segs4[] = {{"ball", 0, 0}, {"ball", 0, 0}, {"small", 0, 0}};
    test_scratch_path("legacy.seg.nrrd", path, sizeof path);
    write_seg(path, SX, SY, SZ, 3, legacy, segs4, 3, true, true);
    read_meta_ok(path, &(cog_read_options){.flatten_layers = 1}, &g, &meta);
    assert_int_equal(g->nlabel, 4);
    assert_int_equal(g->label_voxels[cog_labelgrid_label_index(g, 2)], count[2]);
    expect_name(&meta.names, 1, "ball");
    expect_name(&meta.names, 2, "ball_2");
    expect_name(&meta.names, 3, "small");
    assert_non_null(strstr(meta.note, "_2"));
    cog_image_meta_free(&meta);
    cog_labelgrid_free(g);

    /* A value that no segment names; a layer beyond the file's. */
    two[2 * 3 + 1] = 4;
    two[2 * 3] = 0;
    test_scratch_path("stray.seg.nrrd", path, sizeof path);
    write_seg(path, SX, SY, SZ, 2, two, segs3, 3, true, false);
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_read_labels_meta(&ctx, path, &ro, &g, &meta), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "found 4 in layer 1 at voxel (3, 0, 0)"));
    cog_image_meta_free(&meta);
    const seg_spec segs5[] = {{"liver", 0, 1}, {"portal vein", 2, 5}};
    test_scratch_path("layer.seg.nrrd", path, sizeof path);
    write_seg(path, SX, SY, SZ, 2, two, segs5, 2, false, false);
    assert_int_equal(cog_read_labels_meta(&ctx, path, &ro, &g, &meta), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "Segment1_Layer below the 2 layers"));
    cog_image_meta_free(&meta);
    /* Truncated samples. */
    test_scratch_path("cut.seg.nrrd", path, sizeof path);
    write_seg(path, SX, SY, SZ, 2, two, segs3, 3, false, false);
    FILE *f = fopen(path, "r+b");
    assert_non_null(f);
    fseek(f, 0, SEEK_END);
    long size = ftell(f);
    fclose(f);
    assert_int_equal(truncate(path, size - 100), 0);
    assert_int_equal(cog_read_labels_meta(&ctx, path, &ro, &g, &meta), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "truncated"));
    cog_image_meta_free(&meta);
    free(one);
    free(two);
    free(legacy);
}

/* A palette's names come with the image it maps. */
static void test_palette_names(void **state)
{
    (void)state;
    char png[4096], pal[4096];
    test_scratch_path("profile.png", png, sizeof png);
    test_scratch_path("profile.palette", pal, sizeof pal);
    uint8_t px[4 * 3 * 3];
    for (int i = 0; i < 12; i++) {
        static const uint8_t c[2][3] = {{0xc8, 0xa0, 0x60}, {0x60, 0x60, 0x60}};
        memcpy(px + 3 * i, c[i % 4 >= 2], 3);
    }
    cog_context ctx;
    cog_context_init(&ctx);
    if (cog_write_image_rgb(&ctx, png, 4, 3, 3, px) != COG_OK)
        fail_msg("%s: %s", png, ctx.message);
    test_write_text(pal, "# layers of profile A\n#c8a060 1 sandstone\n#606060 2 shale\n#2040c0 3 limestone\n");
    cog_read_options ro;
    cog_read_options_init(&ro);
    ro.palette_path = pal;
    cog_labelgrid *g = NULL;
    cog_image_meta meta;
    read_meta_ok(png, &ro, &g, &meta);
    assert_int_equal(g->nlabel, 2);
    assert_int_equal(meta.names.n, 3);
    expect_name(&meta.names, 1, "sandstone");
    expect_name(&meta.names, 2, "shale");
    assert_non_null(strstr(meta.names.entry[1].where, "profile.palette:3"));
    assert_string_equal(meta.frame, "");
    cog_image_meta_free(&meta);
    cog_labelgrid_free(g);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_names_files),  cmocka_unit_test(test_names_files_bad),
        cmocka_unit_test(test_names_list),   cmocka_unit_test(test_group_names),
        cmocka_unit_test(test_frames),       cmocka_unit_test(test_input_frames),
        cmocka_unit_test(test_seg_nrrd),     cmocka_unit_test(test_palette_names),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
