/*
 * test_palette.c: palette files and colour -> label mapping: exact colours,
 * nearest colours for noisy images, deterministic enumeration without a
 * palette, and a clear sentence for each bad line or missing colour.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "cogmesh_io.h"
#include "testlib_scratch.h"

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

static void test_read_palette(void **state)
{
    (void)state;
    char path[4096];
    test_scratch_path("ok.pal", path, sizeof path);
    test_write_text(path, "# layers of profile A\n"
                          "\n"
                          "#FF0000 1 sandstone\n"
                          "  #00ff00   20   shale, grey\n"
                          "#0000ff -3\n");
    cog_palette pal;
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_palette_read(&ctx, path, &pal), COG_OK);
    assert_int_equal(pal.n, 3);
    assert_int_equal(pal.entry[0].rgb[0], 255);
    assert_int_equal(pal.entry[0].label, 1);
    assert_string_equal(pal.entry[0].name, "sandstone");
    assert_int_equal(pal.entry[1].rgb[1], 255);
    assert_int_equal(pal.entry[1].label, 20);
    assert_string_equal(pal.entry[1].name, "shale, grey");
    assert_int_equal(pal.entry[2].label, -3);
    assert_string_equal(pal.entry[2].name, "");
    cog_palette_free(&pal);
}

static void expect_bad(const char *text, const char *fragment)
{
    char path[4096];
    test_scratch_path("bad.pal", path, sizeof path);
    test_write_text(path, text);
    cog_palette pal = {0};
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_palette_read(&ctx, path, &pal), COG_ERR_FORMAT);
    assert_null(pal.entry);
    assert_non_null(strstr(ctx.message, path));
    if (!strstr(ctx.message, fragment))
        fail_msg("message \"%s\" lacks \"%s\"", ctx.message, fragment);
}

static void test_bad_palettes(void **state)
{
    (void)state;
    expect_bad("#ff0000 1\nff0000 2\n", ":2: expected \"#rrggbb LABEL");
    expect_bad("#ff00 1\n", ":1: expected a colour of six hex digits");
    expect_bad("#ff00zz 1\n", "six hex digits");
    expect_bad("#ff0000\n", "expected an integer label");
    expect_bad("#ff0000 one\n", "expected an integer label");
    expect_bad("#ff0000 99999999999\n", "expected an integer label");
    expect_bad("#ff0000 1\n#FF0000 2\n", "distinct colours");
    expect_bad("# only a comment\n", "found none");
    cog_palette pal;
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_palette_read(&ctx, "/nonexistent/x.pal", &pal), COG_ERR_IO);
    assert_non_null(strstr(ctx.message, "cannot open the palette"));
}

static void test_map_exact_and_nearest(void **state)
{
    (void)state;
    cog_palette_entry e[3] = {{{255, 0, 0}, 1, ""}, {{0, 255, 0}, 2, ""}, {{0, 0, 255}, 7, ""}};
    cog_palette pal = {3, e};
    /* RGBA pixels: alpha ignored. */
    const uint8_t px[] = {255, 0, 0, 9, 0, 0, 255, 0, 0, 255, 0, 1, 250, 5, 3, 255};
    int32_t lab[4];
    cog_context ctx;
    cog_context_init(&ctx);
    assert_int_equal(cog_palette_map(&ctx, &pal, 0, px, 3, 4, lab, NULL, "img.png"), COG_OK);
    assert_int_equal(lab[0], 1);
    assert_int_equal(lab[1], 7);
    assert_int_equal(lab[2], 2);
    assert_int_equal(cog_palette_map(&ctx, &pal, 0, px, 4, 4, lab, NULL, "img.png"), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "img.png"));
    assert_non_null(strstr(ctx.message, "#fa0503"));
    assert_non_null(strstr(ctx.message, "pixel 3"));
    assert_non_null(strstr(ctx.message, "--palette-nearest"));
    assert_int_equal(cog_palette_map(&ctx, &pal, 1, px, 4, 4, lab, NULL, "img.png"), COG_OK);
    assert_int_equal(lab[3], 1);
    assert_int_equal(cog_palette_map(&ctx, &pal, 0, px, 1, 2, lab, NULL, "img.png"), COG_ERR_FORMAT);
}

static void test_enumerate(void **state)
{
    (void)state;
    /* Without a palette: colours numbered in ascending #rrggbb order. */
    const uint8_t px[] = {200, 1, 1, 0, 0, 9, 200, 1, 1, 0, 0, 0, 0, 0, 9};
    int32_t lab[5];
    cog_palette found;
    assert_int_equal(cog_palette_map(NULL, NULL, 0, px, 5, 3, lab, &found, "x"), COG_OK);
    assert_int_equal(found.n, 3);
    assert_int_equal(lab[0], 2);
    assert_int_equal(lab[1], 1);
    assert_int_equal(lab[2], 2);
    assert_int_equal(lab[3], 0);
    assert_int_equal(lab[4], 1);
    assert_int_equal(found.entry[2].rgb[0], 200);
    assert_int_equal(found.entry[2].label, 2);
    assert_int_equal(found.entry[1].rgb[2], 9);
    cog_palette_free(&found);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_read_palette),
        cmocka_unit_test(test_bad_palettes),
        cmocka_unit_test(test_map_exact_and_nearest),
        cmocka_unit_test(test_enumerate),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
