/*
 * msh_reader.c: Gmsh MSH files as input meshes, ASCII 2.2 and 4.1 (the
 * "MSH file format" chapter of the Gmsh reference manual), at least all
 * that msh_writer.c writes: $MeshFormat, $PhysicalNames, $Entities,
 * $Nodes, $Elements and $NodeData; other sections are skipped. The cells
 * are the linear tetrahedra (type 4), else the triangles (type 2) of a
 * planar mesh; points, lines and the boundary triangles of a tetrahedral
 * mesh are skipped, other element types of the cells' dimension refused.
 * The label of a cell is its physical tag (4.1: the first physical tag of
 * its entity; without one the entity's tag), or L where the physical group
 * of that tag is named "label_L" (as cogmesh names unnamed labels when
 * some label is not positive and tags are numbered 1, 2, ...).
 *
 * Every count is checked against the bytes left in the file before
 * anything is allocated for it, so a corrupt header cannot ask for more
 * memory than the file could describe.
 */
#include "cogmesh_io.h"
#include "util_private.h"

#include <errno.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct parser {
    cog_context *ctx;
    const char *what;
    const char *base, *p, *end;
    int version;                /* 2 or 4 */
    /* Physical names of the cells' candidates: (dim, tag) -> label. */
    int32_t nname;
    int32_t (*name)[3];         /* dim, tag, label */
    /* 4.1 entities: (dim, tag) -> physical tag. */
    int64_t nent;
    int32_t (*ent)[3];          /* dim, tag, physical */
    /* Nodes. */
    int64_t nnode;
    int64_t *node_tag;          /* [nnode] */
    double *xyz;                /* [3*nnode] */
    int64_t *order;             /* node indices sorted by tag */
    /* Elements kept: tetrahedra and triangles. */
    int64_t ntet, ntri, captet, captri;
    int64_t *tet, *tri;         /* node tags [4*ntet], [3*ntri] */
    int32_t *tet_lab, *tri_lab; /* physical tag, or -1 - elementary when none (2.2: physical 0) */
    int32_t *tet_dimtag, *tri_dimtag;
    int32_t nfield;
    char field_name[COG_MESH_INPUT_FIELDS][64];
    int64_t *field_tag[COG_MESH_INPUT_FIELDS];
    double *field_val[COG_MESH_INPUT_FIELDS];
    int64_t field_n[COG_MESH_INPUT_FIELDS];
} parser;

static long line_of(const parser *s)
{
    long n = 1;
    for (const char *q = s->base; q < s->p && q < s->end; q++)
        n += *q == '\n';
    return n;
}

/* "FILE: expected X, found Y (line N)". */
static cog_status bad(parser *s, const char *expected)
{
    const char *q = s->p;
    while (q < s->end && (*q == ' ' || *q == '\t' || *q == '\r' || *q == '\n'))
        q++;
    char found[48];
    size_t k = 0;
    while (q + k < s->end && k < 24 && q[k] != '\n' && q[k] != '\r')
        k++;
    if (q >= s->end)
        snprintf(found, sizeof found, "the end of the file");
    else {
        snprintf(found, sizeof found, "\"%.*s%s\"", (int)k, q, k == 24 ? "..." : "");
        for (char *c = found; *c; c++)
            if ((unsigned char)*c < 0x20 || (unsigned char)*c >= 0x7f)
                *c = '?';
    }
    return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected %s, found %s (line %ld)", s->what, expected, found,
                    line_of(s));
}

static void skip_space(parser *s)
{
    while (s->p < s->end && (*s->p == ' ' || *s->p == '\t' || *s->p == '\r' || *s->p == '\n'))
        s->p++;
}

static bool at_token_end(const parser *s, const char *e)
{
    return e >= s->end || *e == ' ' || *e == '\t' || *e == '\r' || *e == '\n';
}

/* Integers by hand and doubles through a copy of the token: strtoll and
 * strtod on the file's buffer would scan all of it (sanitizers' string
 * checks do), making a large file quadratic. */
static size_t token_length(const parser *s)
{
    size_t k = 0;
    while (!at_token_end(s, s->p + k))
        k++;
    return k;
}

static cog_status get_int(parser *s, const char *what, int64_t lo, int64_t hi, int64_t *v)
{
    skip_space(s);
    size_t n = s->p < s->end ? token_length(s) : 0, i = 0;
    bool neg = n > 0 && (s->p[0] == '-' || s->p[0] == '+');
    if (neg)
        neg = s->p[i++] == '-';
    uint64_t x = 0;
    bool ok = i < n;
    for (; ok && i < n; i++) {
        unsigned d = (unsigned)(s->p[i] - '0');
        if (d > 9 || x > (UINT64_MAX - d) / 10)
            ok = false;
        else
            x = 10 * x + d;
    }
    ok = ok && x <= (uint64_t)INT64_MAX + (neg ? 1u : 0u);
    int64_t y = !ok ? 0 : neg ? (x == (uint64_t)INT64_MAX + 1u ? INT64_MIN : -(int64_t)x) : (int64_t)x;
    if (!ok || y < lo || y > hi)
        return bad(s, what);
    s->p += n;
    *v = y;
    return COG_OK;
}

static cog_status get_double(parser *s, const char *what, double *v)
{
    skip_space(s);
    size_t n = s->p < s->end ? token_length(s) : 0;
    char buf[80];
    if (n == 0 || n >= sizeof buf)
        return bad(s, what);
    memcpy(buf, s->p, n);
    buf[n] = 0;
    char *e;
    double x = strtod(buf, &e);
    if (e != buf + n)
        return bad(s, what);
    s->p += n;
    *v = x;
    return COG_OK;
}

static cog_status get_finite(parser *s, const char *what, double *v)
{
    const char *at = s->p;
    cog_status st = get_double(s, what, v);
    if (st == COG_OK && !isfinite(*v)) {
        s->p = at;
        return bad(s, what);
    }
    return st;
}

/* A quoted string (or, leniently, one bare word) into out[n]. */
static cog_status get_string(parser *s, const char *what, char *out, size_t n)
{
    skip_space(s);
    if (s->p >= s->end)
        return bad(s, what);
    const char *a, *b;
    if (*s->p == '"') {
        a = s->p + 1;
        b = a;
        while (b < s->end && *b != '"' && *b != '\n')
            b++;
        if (b >= s->end || *b != '"')
            return bad(s, what);
        s->p = b + 1;
    } else {
        a = s->p;
        b = a;
        while (!at_token_end(s, b))
            b++;
        s->p = b;
    }
    snprintf(out, n, "%.*s", (int)(b - a), a);
    return COG_OK;
}

/* Whether the next token is exactly word (consumed if so). */
static bool next_is(parser *s, const char *word)
{
    skip_space(s);
    size_t n = strlen(word);
    if ((size_t)(s->end - s->p) >= n && memcmp(s->p, word, n) == 0 && at_token_end(s, s->p + n)) {
        s->p += n;
        return true;
    }
    return false;
}

static cog_status expect(parser *s, const char *word)
{
    if (next_is(s, word))
        return COG_OK;
    char what[64];
    snprintf(what, sizeof what, "%s", word);
    return bad(s, what);
}

/* A count of items that each take at least min_bytes of text. */
static cog_status get_count(parser *s, const char *what, int64_t min_bytes, int64_t *n)
{
    const char *at = s->p;
    cog_status st = get_int(s, what, 0, INT32_MAX - 1, n);
    if (st != COG_OK)
        return st;
    if (*n > 0 && (s->end - s->p) / min_bytes < *n) {
        s->p = at;
        return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected %lld %s, found only %lld bytes left in the file "
                        "(truncated file) (line %ld)", s->what, (long long)*n, what, (long long)(s->end - s->p),
                        line_of(s));
    }
    return COG_OK;
}

static cog_status skip_section(parser *s, const char *name)
{
    char endname[80];
    snprintf(endname, sizeof endname, "$End%s", name);
    size_t n = strlen(endname);
    while (s->p < s->end) {
        const char *q = memchr(s->p, '$', (size_t)(s->end - s->p));
        if (!q)
            break;
        s->p = q;
        if ((size_t)(s->end - q) >= n && memcmp(q, endname, n) == 0 && at_token_end(s, q + n)) {
            s->p += n;
            return COG_OK;
        }
        s->p++;
    }
    char what[128];
    snprintf(what, sizeof what, "%.80s before the end of the file", endname);
    return bad(s, what);
}

/* Nodes per element of Gmsh types 1..15, and their dimension. */
static const int type_nodes[16] = {0, 2, 3, 4, 4, 8, 6, 5, 3, 6, 9, 10, 27, 18, 14, 1};
static const int type_dim[16] = {0, 1, 2, 2, 3, 3, 3, 3, 1, 2, 2, 3, 3, 3, 3, 0};

static cog_status grow64(parser *s, int64_t **a, int64_t *cap, int64_t need, int per, int32_t **lab,
                         int32_t **dimtag)
{
    if (need <= *cap)
        return COG_OK;
    int64_t nc = *cap ? 2 * *cap : 1024;
    while (nc < need)
        nc *= 2;
    int64_t *na = realloc(*a, (size_t)nc * (size_t)per * sizeof *na);
    if (na)
        *a = na;
    int32_t *nl = realloc(*lab, (size_t)nc * sizeof *nl);
    if (nl)
        *lab = nl;
    int32_t *nd = realloc(*dimtag, (size_t)nc * sizeof *nd);
    if (nd)
        *dimtag = nd;
    if (!na || !nl || !nd)
        return cog_fail(s->ctx, COG_ERR_NOMEM, "%s: out of memory for %lld elements", s->what, (long long)nc);
    *cap = nc;
    return COG_OK;
}

/* Keeps an element of type t with its node tags and label. */
static cog_status keep_element(parser *s, int type, const int64_t *nodes, int32_t label, int32_t tag)
{
    cog_status st;
    if (type == 4) {
        if ((st = grow64(s, &s->tet, &s->captet, s->ntet + 1, 4, &s->tet_lab, &s->tet_dimtag)) != COG_OK)
            return st;
        memcpy(s->tet + 4 * s->ntet, nodes, 4 * sizeof *nodes);
        s->tet_lab[s->ntet] = label;
        s->tet_dimtag[s->ntet++] = tag;
    } else if (type == 2) {
        if ((st = grow64(s, &s->tri, &s->captri, s->ntri + 1, 3, &s->tri_lab, &s->tri_dimtag)) != COG_OK)
            return st;
        memcpy(s->tri + 3 * s->ntri, nodes, 3 * sizeof *nodes);
        s->tri_lab[s->ntri] = label;
        s->tri_dimtag[s->ntri++] = tag;
    }
    return COG_OK;
}

static cog_status element_type(parser *s, int64_t type, int *dim)
{
    if (type < 1 || type > 15)
        return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected Gmsh element types 1 to 15, found type %lld (line %ld)",
                        s->what, (long long)type, line_of(s));
    *dim = type_dim[type];
    if (*dim == 3 && type != 4)
        return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected linear tetrahedra (element type 4) as volume cells, found "
                        "element type %lld (line %ld)", s->what, (long long)type, line_of(s));
    return COG_OK;
}

static cog_status read_format(parser *s)
{
    double v;
    int64_t ft, ds;
    cog_status st = get_double(s, "a version number such as 2.2 or 4.1", &v);
    if (st != COG_OK)
        return st;
    if (!(v >= 2.0 && v < 3.0) && !(v >= 4.0 && v < 5.0))
        return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected MSH version 2.2 or 4.1, found %g", s->what, v);
    s->version = v < 3 ? 2 : 4;
    if ((st = get_int(s, "the file type 0 (ASCII)", 0, 1, &ft)) != COG_OK)
        return st;
    if (ft != 0)
        return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected an ASCII MSH file (file type 0), found a binary one "
                        "(file type 1), which is not read", s->what);
    if ((st = get_int(s, "the data size 8", 4, 16, &ds)) != COG_OK)
        return st;
    return expect(s, "$EndMeshFormat");
}

static cog_status read_names(parser *s)
{
    int64_t n;
    cog_status st = get_count(s, "physical names", 6, &n);
    if (st != COG_OK)
        return st;
    /* A later section replaces an earlier one. */
    free(s->name);
    s->nname = 0;
    s->name = cog_alloc_array(s->ctx, (size_t)n + 1, sizeof *s->name, false, "msh physical names", &st);
    if (!s->name)
        return st;
    for (int64_t i = 0; i < n; i++) {
        int64_t d, t;
        char name[512];
        if ((st = get_int(s, "the dimension of a physical name", 0, 3, &d)) != COG_OK ||
            (st = get_int(s, "a physical tag", INT32_MIN, INT32_MAX, &t)) != COG_OK ||
            (st = get_string(s, "a quoted physical name", name, sizeof name)) != COG_OK)
            return st;
        char *e;
        errno = 0;
        long long l = strncmp(name, "label_", 6) == 0 ? strtoll(name + 6, &e, 10) : 0;
        if (strncmp(name, "label_", 6) == 0 && e != name + 6 && !*e && !errno && l >= INT32_MIN && l <= INT32_MAX) {
            s->name[s->nname][0] = (int32_t)d;
            s->name[s->nname][1] = (int32_t)t;
            s->name[s->nname][2] = (int32_t)l;
            s->nname++;
        }
    }
    return expect(s, "$EndPhysicalNames");
}

static cog_status read_entities(parser *s)
{
    int64_t n[4];
    cog_status st;
    for (int d = 0; d < 4; d++)
        if ((st = get_count(s, "entities", 8, &n[d])) != COG_OK)
            return st;
    int64_t total = n[0] + n[1] + n[2] + n[3];
    free(s->ent);
    s->nent = 0;
    s->ent = cog_alloc_array(s->ctx, (size_t)total + 1, sizeof *s->ent, false, "msh entities", &st);
    if (!s->ent)
        return st;
    for (int d = 0; d < 4; d++)
        for (int64_t i = 0; i < n[d]; i++) {
            int64_t tag, np, nb, x;
            double c;
            if ((st = get_int(s, "an entity tag", INT32_MIN, INT32_MAX, &tag)) != COG_OK)
                return st;
            for (int k = 0; k < (d == 0 ? 3 : 6); k++)
                if ((st = get_double(s, "an entity's bounding box", &c)) != COG_OK)
                    return st;
            if ((st = get_count(s, "physical tags", 2, &np)) != COG_OK)
                return st;
            int32_t phys = tag;
            bool has = false;
            for (int64_t k = 0; k < np; k++) {
                if ((st = get_int(s, "a physical tag", INT32_MIN, INT32_MAX, &x)) != COG_OK)
                    return st;
                if (!has)
                    phys = (int32_t)x;
                has = true;
            }
            s->ent[s->nent][0] = d;
            s->ent[s->nent][1] = (int32_t)tag;
            s->ent[s->nent][2] = has ? phys : INT32_MIN;
            s->nent++;
            if (d > 0) {
                if ((st = get_count(s, "bounding entities", 2, &nb)) != COG_OK)
                    return st;
                for (int64_t k = 0; k < nb; k++)
                    if ((st = get_int(s, "a bounding entity tag", INT32_MIN, INT32_MAX, &x)) != COG_OK)
                        return st;
            }
        }
    return expect(s, "$EndEntities");
}

static cog_status nodes_alloc(parser *s, int64_t n)
{
    cog_status st;
    if (s->node_tag)
        return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected one $Nodes section, found another (line %ld)", s->what,
                        line_of(s));
    s->node_tag = cog_alloc_array(s->ctx, (size_t)n + 1, sizeof *s->node_tag, false, "msh nodes", &st);
    s->xyz = s->node_tag ? cog_alloc_array(s->ctx, (size_t)n + 1, 3 * sizeof *s->xyz, false, "msh nodes", &st) : NULL;
    return s->xyz ? COG_OK : st;
}

static cog_status read_nodes(parser *s)
{
    cog_status st;
    if (s->version == 2) {
        int64_t n;
        if ((st = get_count(s, "nodes", 8, &n)) != COG_OK || (st = nodes_alloc(s, n)) != COG_OK)
            return st;
        for (int64_t i = 0; i < n; i++) {
            if ((st = get_int(s, "a node tag", 1, INT64_MAX, &s->node_tag[i])) != COG_OK)
                return st;
            for (int d = 0; d < 3; d++)
                if ((st = get_finite(s, "a finite node coordinate", &s->xyz[3 * i + d])) != COG_OK)
                    return st;
        }
        s->nnode = n;
        return expect(s, "$EndNodes");
    }
    int64_t nb, n, mn, mx;
    if ((st = get_count(s, "node blocks", 8, &nb)) != COG_OK || (st = get_count(s, "nodes", 8, &n)) != COG_OK ||
        (st = get_int(s, "the smallest node tag", 0, INT64_MAX, &mn)) != COG_OK ||
        (st = get_int(s, "the largest node tag", 0, INT64_MAX, &mx)) != COG_OK || (st = nodes_alloc(s, n)) != COG_OK)
        return st;
    int64_t at = 0;
    for (int64_t b = 0; b < nb; b++) {
        int64_t ed, et, par, k;
        if ((st = get_int(s, "a node block's entity dimension", 0, 3, &ed)) != COG_OK ||
            (st = get_int(s, "a node block's entity tag", INT32_MIN, INT32_MAX, &et)) != COG_OK ||
            (st = get_int(s, "0 or 1 (parametric)", 0, 1, &par)) != COG_OK ||
            (st = get_count(s, "nodes in the block", 8, &k)) != COG_OK)
            return st;
        if (k > n - at)
            return bad(s, "node blocks holding no more nodes than the $Nodes header counts");
        for (int64_t i = 0; i < k; i++)
            if ((st = get_int(s, "a node tag", 1, INT64_MAX, &s->node_tag[at + i])) != COG_OK)
                return st;
        for (int64_t i = 0; i < k; i++) {
            for (int d = 0; d < 3; d++)
                if ((st = get_finite(s, "a finite node coordinate", &s->xyz[3 * (at + i) + d])) != COG_OK)
                    return st;
            for (int64_t d = 0; par && d < ed; d++) {
                double u;
                if ((st = get_double(s, "a parametric coordinate", &u)) != COG_OK)
                    return st;
            }
        }
        at += k;
    }
    if (at != n)
        return bad(s, "as many nodes in the blocks as the $Nodes header counts");
    s->nnode = n;
    return expect(s, "$EndNodes");
}

/* The label of elements of dimension d on physical tag phys: L where
 * that group is named label_L. */
static int32_t named_label(const parser *s, int d, int32_t phys)
{
    for (int32_t i = 0; i < s->nname; i++)
        if (s->name[i][0] == d && s->name[i][1] == phys)
            return s->name[i][2];
    return phys;
}

static cog_status read_elements(parser *s)
{
    cog_status st;
    int64_t nodes[32];
    if (s->version == 2) {
        int64_t n;
        if ((st = get_count(s, "elements", 8, &n)) != COG_OK)
            return st;
        for (int64_t i = 0; i < n; i++) {
            int64_t id, type, ntag, t, tags[2] = {0, 0};
            int dim;
            if ((st = get_int(s, "an element tag", 1, INT64_MAX, &id)) != COG_OK ||
                (st = get_int(s, "an element type", INT32_MIN, INT32_MAX, &type)) != COG_OK ||
                (st = element_type(s, type, &dim)) != COG_OK ||
                (st = get_int(s, "the number of element tags", 0, 64, &ntag)) != COG_OK)
                return st;
            for (int64_t k = 0; k < ntag; k++) {
                if ((st = get_int(s, "an element tag value", INT32_MIN, INT32_MAX, &t)) != COG_OK)
                    return st;
                if (k < 2)
                    tags[k] = t;
            }
            for (int k = 0; k < type_nodes[type]; k++)
                if ((st = get_int(s, "a node tag of the element", 1, INT64_MAX, &nodes[k])) != COG_OK)
                    return st;
            int32_t label = ntag >= 1 ? named_label(s, dim, (int32_t)tags[0]) : 0;
            if ((st = keep_element(s, (int)type, nodes, label, 0)) != COG_OK)
                return st;
        }
        return expect(s, "$EndElements");
    }
    int64_t nb, n, mn, mx;
    if ((st = get_count(s, "element blocks", 8, &nb)) != COG_OK || (st = get_count(s, "elements", 4, &n)) != COG_OK ||
        (st = get_int(s, "the smallest element tag", 0, INT64_MAX, &mn)) != COG_OK ||
        (st = get_int(s, "the largest element tag", 0, INT64_MAX, &mx)) != COG_OK)
        return st;
    int64_t seen = 0;
    for (int64_t b = 0; b < nb; b++) {
        int64_t ed, et, type, k;
        int dim;
        if ((st = get_int(s, "an element block's entity dimension", 0, 3, &ed)) != COG_OK ||
            (st = get_int(s, "an element block's entity tag", INT32_MIN, INT32_MAX, &et)) != COG_OK ||
            (st = get_int(s, "an element type", INT32_MIN, INT32_MAX, &type)) != COG_OK ||
            (st = element_type(s, type, &dim)) != COG_OK || (st = get_count(s, "elements in the block", 4, &k)) != COG_OK)
            return st;
        if (k > n - seen)
            return bad(s, "element blocks holding no more elements than the $Elements header counts");
        int32_t phys = (int32_t)et;
        for (int64_t e = 0; e < s->nent; e++)
            if (s->ent[e][0] == ed && s->ent[e][1] == et && s->ent[e][2] != INT32_MIN) {
                phys = s->ent[e][2];
                break;
            }
        int32_t label = named_label(s, dim, phys);
        for (int64_t i = 0; i < k; i++) {
            int64_t id;
            if ((st = get_int(s, "an element tag", 0, INT64_MAX, &id)) != COG_OK)
                return st;
            for (int j = 0; j < type_nodes[type]; j++)
                if ((st = get_int(s, "a node tag of the element", 1, INT64_MAX, &nodes[j])) != COG_OK)
                    return st;
            if ((st = keep_element(s, (int)type, nodes, label, 0)) != COG_OK)
                return st;
        }
        seen += k;
    }
    if (seen != n)
        return bad(s, "as many elements in the blocks as the $Elements header counts");
    return expect(s, "$EndElements");
}

static cog_status read_node_data(parser *s)
{
    cog_status st;
    int64_t ns, nr, ni, x, ncomp = 1, nval = 0;
    char name[512] = "", skip[512];
    double r;
    if ((st = get_int(s, "the number of string tags", 0, 64, &ns)) != COG_OK)
        return st;
    for (int64_t k = 0; k < ns; k++)
        if ((st = get_string(s, "a quoted string tag", k == 0 ? name : skip, sizeof name)) != COG_OK)
            return st;
    if ((st = get_int(s, "the number of real tags", 0, 64, &nr)) != COG_OK)
        return st;
    for (int64_t k = 0; k < nr; k++)
        if ((st = get_double(s, "a real tag", &r)) != COG_OK)
            return st;
    if ((st = get_int(s, "the number of integer tags", 0, 64, &ni)) != COG_OK)
        return st;
    for (int64_t k = 0; k < ni; k++) {
        if ((st = get_int(s, "an integer tag", INT64_MIN, INT64_MAX, &x)) != COG_OK)
            return st;
        if (k == 1)
            ncomp = x;
        if (k == 2)
            nval = x;
    }
    if (ni < 3 || ncomp < 1 || ncomp > 9 || nval < 0 || nval > INT32_MAX)
        return bad(s, "integer tags giving the components (1 to 9) and the count of the values");
    if (nval > 0 && (s->end - s->p) / 4 < nval)
        return bad(s, "as many node values as the $NodeData header counts (truncated file)");
    bool keep = ncomp == 1 && name[0] && s->nfield < COG_MESH_INPUT_FIELDS;
    for (int32_t f = 0; keep && f < s->nfield; f++)
        keep = strcmp(s->field_name[f], name) != 0;
    int32_t f = s->nfield;
    if (keep) {
        s->field_tag[f] = cog_alloc_array(s->ctx, (size_t)nval + 1, sizeof **s->field_tag, false, "msh node data", &st);
        s->field_val[f] = s->field_tag[f]
                              ? cog_alloc_array(s->ctx, (size_t)nval + 1, sizeof **s->field_val, false, "msh node data", &st)
                              : NULL;
        if (!s->field_val[f]) {
            free(s->field_tag[f]);
            s->field_tag[f] = NULL;
            return st;
        }
        snprintf(s->field_name[f], sizeof s->field_name[f], "%.63s", name);
        s->field_n[f] = nval;
        s->nfield++;
    }
    for (int64_t i = 0; i < nval; i++) {
        int64_t tag;
        if ((st = get_int(s, "a node tag", 1, INT64_MAX, &tag)) != COG_OK)
            return st;
        for (int64_t c = 0; c < ncomp; c++) {
            if ((st = get_double(s, "a node value", &r)) != COG_OK)
                return st;
            if (keep) {
                s->field_tag[f][i] = tag;
                s->field_val[f][i] = r;
            }
        }
    }
    return expect(s, "$EndNodeData");
}

/* Index of node tag t, or -1. */
static int64_t node_index(const parser *s, int64_t t)
{
    int64_t lo = 0, hi = s->nnode - 1;
    while (lo <= hi) {
        int64_t mid = lo + (hi - lo) / 2;
        int64_t v = s->node_tag[s->order[mid]];
        if (v == t)
            return s->order[mid];
        if (v < t)
            lo = mid + 1;
        else
            hi = mid - 1;
    }
    return -1;
}

/* Sorts the node tags (insertion order kept for the points): a merge sort
 * of indices, as qsort would need file-level state to compare them. */
static cog_status sort_nodes(parser *s)
{
    cog_status st;
    size_t n = (size_t)s->nnode;
    s->order = cog_alloc_array(s->ctx, n + 1, sizeof *s->order, false, "msh node order", &st);
    int64_t *tmp = s->order ? cog_alloc_array(s->ctx, n + 1, sizeof *tmp, false, "msh node order", &st) : NULL;
    if (!tmp)
        return st;
    for (size_t i = 0; i < n; i++)
        s->order[i] = (int64_t)i;
    for (size_t w = 1; w < n; w *= 2) {
        for (size_t a = 0; a < n; a += 2 * w) {
            size_t m = a + w < n ? a + w : n, e = a + 2 * w < n ? a + 2 * w : n, i = a, j = m, k = a;
            while (i < m && j < e)
                tmp[k++] = s->node_tag[s->order[j]] < s->node_tag[s->order[i]] ? s->order[j++] : s->order[i++];
            while (i < m)
                tmp[k++] = s->order[i++];
            while (j < e)
                tmp[k++] = s->order[j++];
        }
        memcpy(s->order, tmp, n * sizeof *tmp);
    }
    free(tmp);
    for (size_t i = 1; i < n; i++)
        if (s->node_tag[s->order[i]] == s->node_tag[s->order[i - 1]])
            return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected distinct node tags, found tag %lld twice", s->what,
                            (long long)s->node_tag[s->order[i]]);
    return COG_OK;
}

static cog_status build_output(parser *s, cog_mesh_input *out)
{
    cog_status st;
    int dim = s->ntet > 0 ? 3 : 2;
    int64_t nc = dim == 3 ? s->ntet : s->ntri;
    const int64_t *conn = dim == 3 ? s->tet : s->tri;
    const int32_t *lab = dim == 3 ? s->tet_lab : s->tri_lab;
    if (nc == 0)
        return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected tetrahedra (element type 4) or triangles (type 2), found "
                        "none", s->what);
    if (s->nnode == 0)
        return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected a $Nodes section with the elements' nodes, found none",
                        s->what);
    if ((st = sort_nodes(s)) != COG_OK)
        return st;
    int K = dim + 1;
    out->dim = dim;
    out->npoint = (cog_index)s->nnode;
    out->ncell = (cog_index)nc;
    out->xyz = s->xyz;
    s->xyz = NULL;
    out->cells = cog_alloc_array(s->ctx, (size_t)nc, (size_t)K * sizeof *out->cells, false, "msh cells", &st);
    out->label = out->cells ? cog_alloc_array(s->ctx, (size_t)nc, sizeof *out->label, false, "msh cells", &st) : NULL;
    if (!out->label)
        return st;
    for (int64_t c = 0; c < nc; c++) {
        for (int k = 0; k < K; k++) {
            int64_t t = conn[(size_t)K * c + k], i = node_index(s, t);
            if (i < 0)
                return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected the node tags of every element in $Nodes, found "
                                "tag %lld missing", s->what, (long long)t);
            out->cells[(size_t)K * c + k] = (cog_index)i;
        }
        out->label[c] = lab[c];
    }
    if (dim == 2) {
        double z = out->xyz[2];
        for (cog_index i = 0; i < out->npoint; i++)
            if (out->xyz[3 * (size_t)i + 2] != z)
                return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected tetrahedra, or triangles in one plane z = constant "
                                "(a 2D mesh), found triangles at z = %g and z = %g", s->what, z,
                                out->xyz[3 * (size_t)i + 2]);
    }
    snprintf(out->label_source, sizeof out->label_source, "physical tags");
    for (int32_t f = 0; f < s->nfield; f++) {
        double *v = cog_alloc_array(s->ctx, (size_t)s->nnode + 1, sizeof *v, false, "msh node data", &st);
        if (!v)
            return st;
        for (int64_t i = 0; i < s->nnode; i++)
            v[i] = NAN;
        for (int64_t i = 0; i < s->field_n[f]; i++) {
            int64_t j = node_index(s, s->field_tag[f][i]);
            if (j < 0) {
                free(v);
                return cog_fail(s->ctx, COG_ERR_FORMAT, "%s: expected $NodeData \"%s\" on nodes of $Nodes, found node "
                                "tag %lld", s->what, s->field_name[f], (long long)s->field_tag[f][i]);
            }
            v[j] = s->field_val[f][i];
        }
        snprintf(out->field[out->nfield].name, sizeof out->field[0].name, "%s", s->field_name[f]);
        out->field[out->nfield++].value = v;
    }
    return COG_OK;
}

static void parser_free(parser *s)
{
    free(s->name);
    free(s->ent);
    free(s->node_tag);
    free(s->xyz);
    free(s->order);
    free(s->tet);
    free(s->tri);
    free(s->tet_lab);
    free(s->tri_lab);
    free(s->tet_dimtag);
    free(s->tri_dimtag);
    for (int32_t f = 0; f < s->nfield; f++) {
        free(s->field_tag[f]);
        free(s->field_val[f]);
    }
}

cog_status cog_msh_parse(cog_context *ctx, const char *what, const char *data, size_t size, cog_mesh_input *out)
{
    memset(out, 0, sizeof *out);
    parser s;
    memset(&s, 0, sizeof s);
    s.ctx = ctx;
    s.what = what;
    s.base = s.p = data;
    s.end = data + size;
    cog_status st = COG_OK;
    if (!next_is(&s, "$MeshFormat"))
        st = bad(&s, "a Gmsh MSH file starting with $MeshFormat");
    else
        st = read_format(&s);
    bool nodes = false, elements = false;
    while (st == COG_OK) {
        skip_space(&s);
        if (s.p >= s.end)
            break;
        if (*s.p != '$') {
            st = bad(&s, "a section such as $Nodes");
            break;
        }
        char name[64];
        const char *b = s.p + 1;
        size_t k = 0;
        while (!at_token_end(&s, b + k) && k + 1 < sizeof name) {
            name[k] = b[k];
            k++;
        }
        name[k] = 0;
        if (strncmp(name, "End", 3) == 0) {
            st = bad(&s, "a section start");
            break;
        }
        s.p = b + k;
        if (strcmp(name, "PhysicalNames") == 0)
            st = read_names(&s);
        else if (strcmp(name, "Entities") == 0 && s.version == 4)
            st = read_entities(&s);
        else if (strcmp(name, "Nodes") == 0) {
            st = read_nodes(&s);
            nodes = true;
        } else if (strcmp(name, "Elements") == 0) {
            if (elements)
                st = bad(&s, "one $Elements section");
            else
                st = read_elements(&s);
            elements = true;
        } else if (strcmp(name, "NodeData") == 0)
            st = read_node_data(&s);
        else
            st = skip_section(&s, name);
    }
    if (st == COG_OK && (!nodes || !elements))
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected $Nodes and $Elements sections, found %s", what,
                      nodes ? "no $Elements" : "no $Nodes");
    if (st == COG_OK)
        st = build_output(&s, out);
    parser_free(&s);
    if (st != COG_OK)
        cog_mesh_input_free(out);
    return st;
}
