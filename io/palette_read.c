/*
 * palette_read.c: palette files mapping colours to labels, one entry a line:
 *     #rrggbb LABEL [name]
 * e.g. "#c8a060 3 sandstone". Blank lines and comments (a line whose '#' is
 * not followed by a hex digit, such as "# layers of profile A") are skipped.
 */
#include "io_private.h"
#include "util_private.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

static int hexval(int c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    c = tolower(c);
    return c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
}

static cog_status parse_line(cog_context *ctx, const char *path, int lineno, char *s, cog_palette_entry *e,
                             bool *is_entry)
{
    *is_entry = false;
    while (isspace((unsigned char)*s))
        s++;
    size_t len = strlen(s);
    while (len && isspace((unsigned char)s[len - 1]))
        s[--len] = 0;
    if (!*s)
        return COG_OK;
    if (s[0] == '#' && hexval((unsigned char)s[1]) < 0)
        return COG_OK;
    if (s[0] != '#')
        return cog_fail(ctx, COG_ERR_FORMAT, "%s:%d: expected \"#rrggbb LABEL [name]\", found \"%.60s\"", path,
                        lineno, s);
    for (int i = 1; i <= 6; i++)
        if (hexval((unsigned char)s[i]) < 0)
            return cog_fail(ctx, COG_ERR_FORMAT,
                            "%s:%d: expected a colour of six hex digits (#rrggbb), found \"%.60s\"", path, lineno, s);
    if (s[7] && !isspace((unsigned char)s[7]))
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s:%d: expected a colour of six hex digits (#rrggbb), found \"%.60s\"", path, lineno, s);
    for (int c = 0; c < 3; c++)
        e->rgb[c] = (uint8_t)(hexval((unsigned char)s[1 + 2 * c]) * 16 + hexval((unsigned char)s[2 + 2 * c]));
    char *p = s + 7;
    while (isspace((unsigned char)*p))
        p++;
    char *end;
    errno = 0;
    long v = strtol(p, &end, 10);
    if (end == p || errno || v < INT32_MIN || v > INT32_MAX || (*end && !isspace((unsigned char)*end)))
        return cog_fail(ctx, COG_ERR_FORMAT, "%s:%d: expected an integer label after the colour, found \"%.60s\"",
                        path, lineno, p);
    if (v == COG_LABEL_OUTSIDE)
        return cog_fail(ctx, COG_ERR_FORMAT,
                        "%s:%d: expected a label above %d (that value marks the domain boundary beyond a mesh "
                        "facet), found it",
                        path, lineno, (int)COG_LABEL_OUTSIDE);
    e->label = (int32_t)v;
    while (isspace((unsigned char)*end))
        end++;
    snprintf(e->name, sizeof e->name, "%s", end);
    *is_entry = true;
    return COG_OK;
}

cog_status cog_palette_read(cog_context *ctx, const char *path, cog_palette *pal)
{
    pal->n = 0;
    pal->entry = NULL;
    FILE *f = fopen(path, "r");
    if (!f)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the palette: %s", path, strerror(errno));
    size_t cap = 0;
    char line[1024];
    int lineno = 0;
    cog_status st = COG_OK;
    while (st == COG_OK && fgets(line, sizeof line, f)) {
        lineno++;
        if (!strchr(line, '\n') && !feof(f)) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s:%d: expected a line of at most %zu characters", path, lineno,
                          sizeof line - 2);
            break;
        }
        cog_palette_entry e;
        bool is_entry;
        st = parse_line(ctx, path, lineno, line, &e, &is_entry);
        if (st != COG_OK || !is_entry)
            continue;
        for (int32_t i = 0; i < pal->n; i++) {
            if (memcmp(pal->entry[i].rgb, e.rgb, 3) == 0) {
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s:%d: expected distinct colours, found #%02x%02x%02x again",
                              path, lineno, e.rgb[0], e.rgb[1], e.rgb[2]);
                break;
            }
        }
        if (st == COG_OK)
            st = cog_grow(ctx, (void **)&pal->entry, &cap, (size_t)pal->n + 1, sizeof *pal->entry, "palette");
        if (st == COG_OK)
            pal->entry[pal->n++] = e;
    }
    if (st == COG_OK && ferror(f))
        st = cog_fail(ctx, COG_ERR_IO, "%s: cannot read the palette", path);
    fclose(f);
    if (st == COG_OK && pal->n == 0)
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected at least one \"#rrggbb LABEL\" line, found none", path);
    if (st != COG_OK)
        cog_palette_free(pal);
    return st;
}
