/*
 * label_names.c: names of labels, from the files that the programs people
 * segment with write: ITK-SNAP label description files, 3D Slicer colour
 * tables (the text .ctbl and the CSV form), FreeSurfer lookup tables and
 * cogmesh palettes; and from the command line's "L=NAME,..." list. A
 * table keeps each label and each name once; whoever finds a bad line
 * writes one sentence naming the file and the line.
 */
#include "cogmesh_io.h"
#include "util_private.h"

#include <ctype.h>
#include <errno.h>
#include <limits.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

void cog_label_names_free(cog_label_names *t)
{
    if (!t)
        return;
    for (int32_t i = 0; i < t->n; i++) {
        free(t->entry[i].name);
        free(t->entry[i].where);
    }
    free(t->entry);
    t->n = 0;
    t->entry = NULL;
}

/* Index of label in t, or where it would go (with *found false). */
static int32_t find(const cog_label_names *t, int32_t label, bool *found)
{
    int32_t lo = 0, hi = t->n;
    while (lo < hi) {
        int32_t mid = lo + (hi - lo) / 2;
        if (t->entry[mid].label < label)
            lo = mid + 1;
        else
            hi = mid;
    }
    *found = lo < t->n && t->entry[lo].label == label;
    return lo;
}

const char *cog_label_names_get(const cog_label_names *t, int32_t label)
{
    if (!t || t->n == 0)
        return NULL;
    bool found;
    int32_t i = find(t, label, &found);
    return found ? t->entry[i].name : NULL;
}

static char *dup_str(cog_context *ctx, const char *s, cog_status *st)
{
    char *d = cog_alloc_array(ctx, strlen(s) + 1, 1, false, "label name", st);
    if (d)
        memcpy(d, s, strlen(s) + 1);
    return d;
}

cog_status cog_label_names_set(cog_context *ctx, cog_label_names *t, int32_t label, const char *name,
                               const char *where)
{
    size_t len = strlen(name);
    if (len == 0)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a name for label %lld, found an empty one", where,
                        (long long)label);
    if (len > COG_LABEL_NAME_MAX)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a name of at most %d bytes for label %lld, found %zu",
                        where, COG_LABEL_NAME_MAX, (long long)label, len);
    for (size_t i = 0; i < len; i++)
        if ((unsigned char)name[i] < 0x20 || name[i] == 0x7f)
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a name of printable characters for label %lld, "
                            "found a control character", where, (long long)label);
    for (int32_t i = 0; i < t->n; i++)
        if (t->entry[i].label != label && strcmp(t->entry[i].name, name) == 0)
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected one label per name, found \"%s\" for label %lld "
                            "and for label %lld (%s)", where, name, (long long)label,
                            (long long)t->entry[i].label, t->entry[i].where);
    cog_status st = COG_OK;
    char *n = dup_str(ctx, name, &st);
    char *w = n ? dup_str(ctx, where, &st) : NULL;
    if (!w) {
        free(n);
        return st;
    }
    bool found;
    int32_t at = find(t, label, &found);
    if (found) {
        free(t->entry[at].name);
        free(t->entry[at].where);
    } else {
        size_t cap = (size_t)t->n;
        st = cog_grow(ctx, (void **)&t->entry, &cap, (size_t)t->n + 1, sizeof *t->entry, "label names");
        if (st != COG_OK) {
            free(n);
            free(w);
            return st;
        }
        memmove(t->entry + at + 1, t->entry + at, (size_t)(t->n - at) * sizeof *t->entry);
        t->n++;
    }
    t->entry[at] = (cog_label_name_entry){label, n, w};
    return COG_OK;
}

cog_status cog_label_names_merge(cog_context *ctx, cog_label_names *dst, const cog_label_names *src)
{
    /* Every label of src first loses its old name, so that a later source
     * may swap two names ("1=b,2=a" over "1=a,2=b"). */
    cog_label_names copy = {0};
    cog_status st = COG_OK;
    for (int32_t i = 0; i < dst->n && st == COG_OK; i++)
        if (!cog_label_names_get(src, dst->entry[i].label))
            st = cog_label_names_set(ctx, &copy, dst->entry[i].label, dst->entry[i].name, dst->entry[i].where);
    for (int32_t i = 0; i < src->n && st == COG_OK; i++)
        st = cog_label_names_set(ctx, &copy, src->entry[i].label, src->entry[i].name, src->entry[i].where);
    if (st != COG_OK) {
        cog_label_names_free(&copy);
        return st;
    }
    cog_label_names_free(dst);
    *dst = copy;
    return COG_OK;
}

/* ---- files ----------------------------------------------------------------- */

typedef enum names_format {
    NF_UNKNOWN = 0,
    NF_ITKSNAP,     /* IDX R G B A VIS MSH "LABEL" */
    NF_TABLE,       /* LABEL NAME R G B A (Slicer .ctbl, FreeSurfer LUT) */
    NF_CSV,         /* LabelValue,Name,Color_R,... (Slicer CSV colour table) */
    NF_PALETTE      /* #rrggbb LABEL [NAME] */
} names_format;

static const char *format_shape(names_format f)
{
    switch (f) {
    case NF_ITKSNAP: return "IDX R G B A VIS MSH \"LABEL\" (an ITK-SNAP label description)";
    case NF_TABLE: return "LABEL NAME R G B A (a 3D Slicer colour table or FreeSurfer LUT)";
    case NF_CSV: return "LABEL,NAME,R,G,B,A (a 3D Slicer CSV colour table)";
    case NF_PALETTE: return "#rrggbb LABEL [NAME] (a cogmesh palette)";
    default: break;
    }
    return "a label description line";
}

static int hexval(int c)
{
    if (c >= '0' && c <= '9')
        return c - '0';
    c = tolower(c);
    return c >= 'a' && c <= 'f' ? c - 'a' + 10 : -1;
}

static bool is_palette_entry(const char *s)
{
    if (s[0] != '#')
        return false;
    for (int i = 1; i <= 6; i++)
        if (hexval((unsigned char)s[i]) < 0)
            return false;
    return s[7] == 0 || isspace((unsigned char)s[7]);
}

/* A whole integer token [s, e) in int32 range. */
static bool parse_int(const char *s, const char *e, int32_t *v)
{
    char buf[32];
    size_t n = (size_t)(e - s);
    if (n == 0 || n >= sizeof buf)
        return false;
    memcpy(buf, s, n);
    buf[n] = 0;
    char *end;
    errno = 0;
    long long x = strtoll(buf, &end, 10);
    if (*end || errno || x < INT32_MIN || x > INT32_MAX)
        return false;
    *v = (int32_t)x;
    return true;
}

static bool parse_number(const char *s, const char *e)
{
    char buf[64];
    size_t n = (size_t)(e - s);
    if (n == 0 || n >= sizeof buf)
        return false;
    memcpy(buf, s, n);
    buf[n] = 0;
    char *end;
    errno = 0;
    (void)strtod(buf, &end);
    return *end == 0 && errno == 0;
}

enum { MAX_TOKENS = 64 };

/* Splits s at blanks (or, with sep, at sep) into tokens [tok[2i], tok[2i+1]). */
static int tokens(const char *s, char sep, const char **tok)
{
    int n = 0;
    const char *p = s;
    if (sep) {
        for (;;) {
            const char *e = strchr(p, sep);
            if (!e)
                e = p + strlen(p);
            if (n == MAX_TOKENS)
                return -1;
            const char *a = p, *b = e;
            while (a < b && isspace((unsigned char)*a))
                a++;
            while (b > a && isspace((unsigned char)b[-1]))
                b--;
            tok[2 * n] = a;
            tok[2 * n + 1] = b;
            n++;
            if (!*e)
                return n;
            p = e + 1;
        }
    }
    for (;;) {
        while (isspace((unsigned char)*p))
            p++;
        if (!*p)
            return n;
        if (n == MAX_TOKENS)
            return -1;
        tok[2 * n] = p;
        while (*p && !isspace((unsigned char)*p))
            p++;
        tok[2 * n + 1] = p;
        n++;
    }
}

/* One entry line in format f: its label and name (into name[], "" if the
 * line names nothing). False if the line has another shape. */
static bool parse_entry(names_format f, const char *s, int32_t *label, char *name, size_t name_size)
{
    const char *tok[2 * MAX_TOKENS];
    name[0] = 0;
    int32_t v;
    if (f == NF_ITKSNAP) {
        const char *q1 = strchr(s, '"'), *q2 = q1 ? strrchr(q1 + 1, '"') : NULL;
        if (!q2 || q2[1] != 0)
            return false;
        char head[512];
        size_t hn = (size_t)(q1 - s);
        if (hn >= sizeof head)
            return false;
        memcpy(head, s, hn);
        head[hn] = 0;
        int n = tokens(head, 0, tok);
        if (n != 7 || !parse_int(tok[0], tok[1], label))
            return false;
        for (int i = 1; i < 7; i++)
            if (!parse_number(tok[2 * i], tok[2 * i + 1]))
                return false;
        size_t len = (size_t)(q2 - q1 - 1);
        snprintf(name, name_size, "%.*s", (int)(len < name_size ? len : name_size - 1), q1 + 1);
        return len < name_size;
    }
    if (f == NF_TABLE || f == NF_CSV) {
        int n = tokens(s, f == NF_CSV ? ',' : 0, tok);
        if (n < (f == NF_CSV ? 2 : 6) || !parse_int(tok[0], tok[1], label))
            return false;
        /* A text table ends with R G B A; a name written with blanks (older
         * tables) is every token between. A CSV table's further columns
         * (colour, terminology) are not needed here. */
        int last = f == NF_CSV ? 1 : n - 5;
        for (int i = last + 1; f == NF_TABLE && i < n; i++)
            if (!parse_number(tok[2 * i], tok[2 * i + 1]))
                return false;
        const char *a = tok[2], *b = tok[2 * last + 1];
        if (b - a >= 2 && a[0] == '"' && b[-1] == '"')
            a++, b--;
        size_t len = (size_t)(b - a);
        if (len >= name_size || (f == NF_TABLE && len == 0))
            return false;
        snprintf(name, name_size, "%.*s", (int)len, a);
        return true;
    }
    if (f == NF_PALETTE) {
        if (!is_palette_entry(s))
            return false;
        int n = tokens(s + 7, 0, tok);
        if (n < 1 || !parse_int(tok[0], tok[1], &v))
            return false;
        *label = v;
        if (n > 1) {
            const char *a = tok[2];
            size_t len = strlen(a);
            if (len >= name_size)
                return false;
            snprintf(name, name_size, "%s", a);
        }
        return true;
    }
    return false;
}

static names_format format_of(const char *s)
{
    if (is_palette_entry(s))
        return NF_PALETTE;
    if (strchr(s, '"') && isdigit((unsigned char)s[strspn(s, " \t-")]))
        return NF_ITKSNAP;
    if (strncmp(s, "LabelValue,Name", 15) == 0)
        return NF_CSV;
    return NF_TABLE;
}

cog_status cog_label_names_read(cog_context *ctx, const char *path, cog_label_names *t)
{
    FILE *f = fopen(path, "r");
    if (!f)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the label names: %s", path, strerror(errno));
    names_format fmt = NF_UNKNOWN;
    cog_label_names mine = {0};
    char line[4096];
    int lineno = 0, entries = 0;
    cog_status st = COG_OK;
    while (st == COG_OK && fgets(line, sizeof line, f)) {
        lineno++;
        if (!strchr(line, '\n') && !feof(f)) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s:%d: expected a line of at most %zu characters", path, lineno,
                          sizeof line - 2);
            break;
        }
        char *s = line;
        /* A UTF-8 byte order mark (Windows editors) is not part of the text. */
        if (lineno == 1 && (unsigned char)s[0] == 0xef && (unsigned char)s[1] == 0xbb &&
            (unsigned char)s[2] == 0xbf)
            s += 3;
        while (isspace((unsigned char)*s))
            s++;
        size_t len = strlen(s);
        while (len && isspace((unsigned char)s[len - 1]))
            s[--len] = 0;
        /* In a palette a '#' and a hex digit start an entry (or a bad one). */
        if (!*s || (s[0] == '#' && !is_palette_entry(s) && !(fmt == NF_PALETTE && hexval((unsigned char)s[1]) >= 0)))
            continue;
        if (fmt == NF_UNKNOWN) {
            fmt = format_of(s);
            if (fmt == NF_CSV)
                continue; /* its header line */
        }
        int32_t label = 0;
        char name[COG_LABEL_NAME_MAX + 2];
        if (!parse_entry(fmt, s, &label, name, sizeof name) || (fmt != NF_PALETTE && !name[0])) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s:%d: expected %s, found \"%.60s\"", path, lineno,
                          format_shape(fmt), s);
            break;
        }
        entries++;
        char where[4096 + 16];
        snprintf(where, sizeof where, "%s:%d", path, lineno);
        bool found;
        int32_t i = find(&mine, label, &found);
        /* A palette may give one label several colours (and its name once). */
        if (found && fmt == NF_PALETTE && (!name[0] || strcmp(name, mine.entry[i].name) == 0))
            continue;
        if (found && fmt == NF_PALETTE) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected one name for label %lld, found \"%s\" after \"%s\" (%s)",
                          where, (long long)label, name, mine.entry[i].name, mine.entry[i].where);
            break;
        }
        if (found) {
            st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected each label once, found label %lld again (first at %s)",
                          where, (long long)label, mine.entry[i].where);
            break;
        }
        if (name[0])
            st = cog_label_names_set(ctx, &mine, label, name, where);
    }
    if (st == COG_OK && ferror(f))
        st = cog_fail(ctx, COG_ERR_IO, "%s: cannot read the label names", path);
    fclose(f);
    if (st == COG_OK && entries == 0)
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected label names (an ITK-SNAP label description, a 3D Slicer "
                      "colour table, a FreeSurfer LUT or a palette), found no entry", path);
    if (st == COG_OK)
        st = cog_label_names_merge(ctx, t, &mine);
    cog_label_names_free(&mine);
    return st;
}

cog_status cog_label_names_parse(cog_context *ctx, const char *list, cog_label_names *t)
{
    cog_label_names mine = {0};
    cog_status st = COG_OK;
    const char *p = list;
    int item = 0;
    while (st == COG_OK) {
        const char *e = strchr(p, ',');
        if (!e)
            e = p + strlen(p);
        item++;
        const char *eq = memchr(p, '=', (size_t)(e - p));
        int32_t label;
        const char *a = p;
        while (a < eq && isspace((unsigned char)*a))
            a++;
        const char *b = eq;
        while (b > a && isspace((unsigned char)b[-1]))
            b--;
        if (!eq || !parse_int(a, b, &label)) {
            st = cog_fail(ctx, COG_ERR_ARG, "--names: expected LABEL=NAME pairs separated by commas (e.g. "
                          "1=liver,2=portal vein), found \"%.*s\" (item %d)", (int)(e - p), p, item);
            break;
        }
        const char *n0 = eq + 1, *n1 = e;
        while (n0 < n1 && isspace((unsigned char)*n0))
            n0++;
        while (n1 > n0 && isspace((unsigned char)n1[-1]))
            n1--;
        char name[COG_LABEL_NAME_MAX + 2];
        size_t len = (size_t)(n1 - n0);
        snprintf(name, sizeof name, "%.*s", (int)(len < sizeof name ? len : sizeof name - 1), n0);
        char where[64];
        snprintf(where, sizeof where, "--names (item %d)", item);
        if (cog_label_names_get(&mine, label)) {
            st = cog_fail(ctx, COG_ERR_ARG, "%s: expected each label once, found label %lld again", where,
                          (long long)label);
            break;
        }
        if (len >= sizeof name)
            st = cog_fail(ctx, COG_ERR_ARG, "%s: expected a name of at most %d bytes for label %lld, found %zu",
                          where, COG_LABEL_NAME_MAX, (long long)label, len);
        else
            st = cog_label_names_set(ctx, &mine, label, name, where);
        if (st != COG_OK && st != COG_ERR_NOMEM)
            st = COG_ERR_ARG;
        if (!*e)
            break;
        p = e + 1;
    }
    if (st == COG_OK)
        st = cog_label_names_merge(ctx, t, &mine);
    cog_label_names_free(&mine);
    return st;
}
