/*
 * group_names.c: the names every mesh format gives its groups (labels, the
 * interfaces between two labels, the domain boundary of one label), made
 * from the label names the caller gives, sanitised for the format and
 * kept unique. Without a name a label keeps its numbered name (label_<L>,
 * face_<A>_<B>, boundary_<L>). With names (Gmsh style):
 *     liver            the cells of a label
 *     liver|portal_vein   the interface of two labels (the smaller value first)
 *     liver|box        the label's part of the domain box
 *     liver|label_7    an interface with a meshed label that has no name
 *     liver|background an interface with the unmeshed background (its
 *                      name if it has one; "background_<L>" where there
 *                      are several background labels)
 * Gmsh style replaces blanks, control characters, quotes, backslashes and
 * '|' by '_' (runs of '_' become one, none at the ends) and keeps UTF-8;
 * Abaqus style keeps A-Z, 0-9 and '_' (upper case: Abaqus folds case),
 * starts with a letter ("L_" is put before a name that does not), joins
 * two names with "__" ("LIVER__PORTAL_VEIN", "LIVER__BOX") and keeps
 * every set name within Abaqus' 80 characters. A name that another group
 * already has gets "_2", "_3", ...; a label named "box" becomes "box_2",
 * so that the domain box stays unambiguous.
 */
#include "cogmesh_io.h"
#include "mesh_write_private.h"
#include "util_private.h"

#include <ctype.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <strings.h>

enum { GMSH_LABEL_MAX = 120, ABAQUS_LABEL_MAX = 36, NAME_BUF = 512 };

static void sanitise(const char *in, cog_name_style style, char *out, size_t n)
{
    size_t k = 0;
    size_t max = style == COG_NAMES_ABAQUS ? ABAQUS_LABEL_MAX : GMSH_LABEL_MAX;
    if (max > n - 1)
        max = n - 1;
    for (const unsigned char *p = (const unsigned char *)in; *p && k < max; p++) {
        unsigned char c = *p;
        bool keep;
        if (style == COG_NAMES_ABAQUS) {
            keep = isalnum(c) && c < 0x80;
            c = (unsigned char)toupper(c);
        } else {
            keep = c > 0x20 && c != 0x7f && c != '"' && c != '\'' && c != '|' && c != '\\';
        }
        if (!keep)
            c = '_';
        if (c == '_' && (k == 0 || out[k - 1] == '_'))
            continue;
        out[k++] = (char)c;
    }
    while (k > 0 && out[k - 1] == '_')
        k--;
    /* Never end inside a UTF-8 sequence cut by the length limit. */
    if (style == COG_NAMES_GMSH && k > 0 && ((unsigned char)out[k - 1] & 0x80)) {
        size_t s = k;
        while (s > 0 && ((unsigned char)out[s - 1] & 0xc0) == 0x80)
            s--;
        if (s > 0) {
            unsigned char lead = (unsigned char)out[s - 1];
            size_t need = lead >= 0xf0 ? 4 : lead >= 0xe0 ? 3 : lead >= 0xc0 ? 2 : 1;
            if (k - (s - 1) < need)
                k = s - 1;
        }
    }
    out[k] = 0;
    if (style == COG_NAMES_ABAQUS && k > 0 && !isalpha((unsigned char)out[0])) {
        /* "L_" before it, cut to max again, no '_' at the end. */
        size_t keep = k + 2 > max ? max - 2 : k;
        memmove(out + 2, out, keep);
        out[0] = 'L';
        out[1] = '_';
        for (k = keep + 2; k > 0 && out[k - 1] == '_'; k--)
            ;
        out[k] = 0;
    }
}

static char *copy(cog_context *ctx, const char *s, cog_status *st)
{
    char *d = cog_alloc_array(ctx, strlen(s) + 1, 1, false, "group names", st);
    if (d)
        memcpy(d, s, strlen(s) + 1);
    return d;
}

/* Whether name is among the n names of list (case-insensitively for Abaqus). */
static bool taken(char *const *list, int32_t n, const char *name, cog_name_style style)
{
    for (int32_t i = 0; i < n; i++)
        if (list[i] && (style == COG_NAMES_ABAQUS ? strcasecmp(list[i], name) : strcmp(list[i], name)) == 0)
            return true;
    return false;
}

/* name, or name_2, name_3, ...: the first in neither a[0..na) nor
 * b[0..nb), and not "box". */
static void unique(char *const *a, int32_t na, char *const *b, int32_t nb, const char *name, cog_name_style style,
                   char *out, size_t size)
{
    const char *box = style == COG_NAMES_ABAQUS ? "BOX" : "box";
    snprintf(out, size, "%s", name);
    for (int k = 2; taken(a, na, out, style) || taken(b, nb, out, style) || strcasecmp(out, box) == 0; k++) {
        char suffix[16];
        int len = snprintf(suffix, sizeof suffix, "_%d", k);
        int keep = (int)strlen(name);
        int max = style == COG_NAMES_ABAQUS ? ABAQUS_LABEL_MAX : GMSH_LABEL_MAX;
        if (keep + len > max)
            keep = max - len;
        snprintf(out, size, "%.*s%s", keep, name, suffix);
    }
}

void cog_group_names_free(cog_group_names *g)
{
    if (!g)
        return;
    for (int32_t i = 0; g->label && i < g->nlabel; i++)
        free(g->label[i]);
    for (int32_t i = 0; g->face && i < g->nid; i++)
        free(g->face[i]);
    for (int32_t i = 0; g->value_name && i < g->nvalue; i++)
        free(g->value_name[i]);
    free(g->label);
    free(g->face);
    free(g->value_name);
    free(g->value);
    memset(g, 0, sizeof *g);
}

static int cmp_i32(const void *a, const void *b)
{
    int32_t x = *(const int32_t *)a, y = *(const int32_t *)b;
    return (x > y) - (x < y);
}

cog_status cog_group_names_build(cog_context *ctx, const cog_mesh *m, const cog_mesh_write_options *o,
                                 cog_name_style style, cog_group_names *g)
{
    memset(g, 0, sizeof *g);
    const cog_label_names *names = o ? o->names : NULL;
    int upper = style == COG_NAMES_ABAQUS;
    cog_status st = COG_OK;
    g->nlabel = m->nlabel;
    g->nid = m->nface + m->nlabel;
    g->label = cog_alloc_array(ctx, (size_t)g->nlabel, sizeof *g->label, true, "group names", &st);
    g->face = g->label ? cog_alloc_array(ctx, (size_t)g->nid, sizeof *g->face, true, "group names", &st) : NULL;
    /* Every label value a group is named after: the meshed labels and the
     * labels of the face table (the background beyond an interface). */
    size_t nv = (size_t)m->nlabel + 2 * (size_t)m->nface;
    int32_t *vals = g->face ? cog_alloc_array(ctx, nv ? nv : 1, sizeof *vals, false, "group names", &st) : NULL;
    if (!vals) {
        cog_group_names_free(g);
        return st;
    }
    memcpy(vals, m->label_value, (size_t)m->nlabel * sizeof *vals);
    memcpy(vals + m->nlabel, m->face_label, 2 * (size_t)m->nface * sizeof *vals);
    qsort(vals, nv, sizeof *vals, cmp_i32);
    size_t u = 0;
    for (size_t i = 0; i < nv; i++)
        if (u == 0 || vals[u - 1] != vals[i])
            vals[u++] = vals[i];
    g->nvalue = (int32_t)u;
    g->value = vals;
    g->value_name = cog_alloc_array(ctx, u ? u : 1, sizeof *g->value_name, true, "group names", &st);
    if (!g->value_name) {
        cog_group_names_free(g);
        return st;
    }
    char buf[NAME_BUF], uniq[NAME_BUF];
    /* Labels of the face table that are not meshed are the background
     * beyond the interfaces: without a name, "background" (one) or
     * "background_<L>" (several). */
    int32_t nback = 0;
    for (size_t i = 0; i < u; i++)
        nback += cog_mesh_label_index(m, vals[i]) < 0;
    /* Numbered names first, so that a given name never takes one of them. */
    for (size_t i = 0; i < u && st == COG_OK; i++)
        if (!cog_label_names_get(names, vals[i])) {
            if (cog_mesh_label_index(m, vals[i]) >= 0)
                cog_label_name(vals[i], upper, buf, sizeof buf);
            else if (nback == 1)
                snprintf(buf, sizeof buf, "%s", upper ? "BACKGROUND" : "background");
            else if (vals[i] < 0 && upper)
                snprintf(buf, sizeof buf, "BACKGROUND_M%lld", -(long long)vals[i]);
            else
                snprintf(buf, sizeof buf, "%s_%lld", upper ? "BACKGROUND" : "background", (long long)vals[i]);
            g->value_name[i] = copy(ctx, buf, &st);
        }
    /* The numbered face names, which a given name must not take either.
     * Names made of two unique label names (no '|', no "__": sanitising
     * leaves neither) and "box" (which no label name is) are unique by
     * construction, so only the label names need checking. */
    for (int32_t f = 0; f < g->nid && st == COG_OK; f++) {
        cog_face_name(m, f, upper, buf, sizeof buf);
        g->face[f] = copy(ctx, buf, &st);
    }
    for (size_t i = 0; i < u && st == COG_OK; i++) {
        const char *given = cog_label_names_get(names, vals[i]);
        if (!given)
            continue;
        sanitise(given, style, buf, sizeof buf);
        if (!buf[0])
            cog_label_name(vals[i], upper, buf, sizeof buf);
        else
            g->any_named = 1;
        unique(g->value_name, (int32_t)u, g->face, g->nid, buf, style, uniq, sizeof uniq);
        g->value_name[i] = copy(ctx, uniq, &st);
    }
    for (int32_t i = 0; i < m->nlabel && st == COG_OK; i++)
        g->label[i] = copy(ctx, cog_group_value_name(g, m->label_value[i]), &st);
    const char *sep = upper ? "__" : "|", *box = upper ? "BOX" : "box";
    for (int32_t f = 0; f < g->nid && st == COG_OK; f++) {
        if (f < m->nface) {
            int32_t a = m->face_label[2 * f], b = m->face_label[2 * f + 1];
            /* The meshed label first: "liver|background" like "liver|box". */
            if (cog_mesh_label_index(m, a) < 0) {
                int32_t t = a;
                a = b;
                b = t;
            }
            if (!cog_label_names_get(names, a) && !cog_label_names_get(names, b))
                continue;
            snprintf(buf, sizeof buf, "%s%s%s", cog_group_value_name(g, a), sep, cog_group_value_name(g, b));
        } else {
            int32_t l = m->label_value[f - m->nface];
            if (!cog_label_names_get(names, l))
                continue;
            snprintf(buf, sizeof buf, "%s%s%s", cog_group_value_name(g, l), sep, box);
        }
        free(g->face[f]);
        g->face[f] = copy(ctx, buf, &st);
    }
    if (st != COG_OK)
        cog_group_names_free(g);
    return st;
}

const char *cog_group_value_name(const cog_group_names *g, int32_t label)
{
    int32_t i = cog_sorted_find(g->value, g->nvalue, label);
    return i >= 0 ? g->value_name[i] : "";
}
