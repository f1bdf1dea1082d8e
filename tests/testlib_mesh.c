/*
 * testlib_mesh.c: mesh property checkers for the tests (see testlib_mesh.h).
 * Facets and edges are matched by sorting keys: simple and exact.
 */
#include "testlib_mesh.h"
#include "predicates_private.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct facet_rec {
    cog_index v[3];
    cog_index cell;
} facet_rec;

static int cmp_facet(const void *a, const void *b)
{
    const facet_rec *x = a, *y = b;
    for (int i = 0; i < 3; i++)
        if (x->v[i] != y->v[i])
            return x->v[i] < y->v[i] ? -1 : 1;
    return (x->cell > y->cell) - (x->cell < y->cell);
}

static void sort3(cog_index *v, int n)
{
    for (int i = 1; i < n; i++)
        for (int j = i; j > 0 && v[j - 1] > v[j]; j--) {
            cog_index t = v[j];
            v[j] = v[j - 1];
            v[j - 1] = t;
        }
}

int64_t mesh_count_inverted(const cog_mesh *m)
{
    int64_t bad = 0;
    int K = m->dim + 1;
    for (cog_index c = 0; c < m->ncell; c++) {
        const cog_index *v = m->cells + (size_t)K * c;
        int s;
        if (m->dim == 3) {
            s = cog_orient3d(m->xyz + 3 * (size_t)v[0], m->xyz + 3 * (size_t)v[1], m->xyz + 3 * (size_t)v[2],
                             m->xyz + 3 * (size_t)v[3]);
        } else {
            double p[3][2];
            for (int i = 0; i < 3; i++) {
                p[i][0] = m->xyz[3 * (size_t)v[i]];
                p[i][1] = m->xyz[3 * (size_t)v[i] + 1];
            }
            s = cog_orient2d(p[0], p[1], p[2]);
        }
        bad += s <= 0;
    }
    return bad;
}

/* All cell facets, sorted. */
static facet_rec *cell_facets(const cog_mesh *m, size_t *n)
{
    int K = m->dim + 1, F = m->dim;
    *n = (size_t)m->ncell * K;
    facet_rec *r = malloc(*n * sizeof *r);
    size_t k = 0;
    for (cog_index c = 0; c < m->ncell; c++) {
        const cog_index *v = m->cells + (size_t)K * c;
        for (int j = 0; j < K; j++) {
            facet_rec *f = &r[k++];
            int q = 0;
            for (int i = 0; i < K; i++)
                if (i != j)
                    f->v[q++] = v[i];
            if (F == 2)
                f->v[2] = -1;
            sort3(f->v, F);
            f->cell = c;
        }
    }
    qsort(r, *n, sizeof *r, cmp_facet);
    return r;
}

static int same_facet(const facet_rec *a, const facet_rec *b)
{
    return a->v[0] == b->v[0] && a->v[1] == b->v[1] && a->v[2] == b->v[2];
}

const char *mesh_check_conforming(const cog_mesh *m)
{
    static char msg[256];
    int F = m->dim;
    size_t n;
    facet_rec *r = cell_facets(m, &n);
    /* The expected boundary facets, then compare with the mesh's list. */
    facet_rec *want = malloc((n + 1) * sizeof *want);
    size_t nw = 0;
    const char *problem = NULL;
    for (size_t i = 0; i < n && !problem;) {
        size_t j = i;
        while (j < n && same_facet(&r[i], &r[j]))
            j++;
        if (j - i > 2) {
            snprintf(msg, sizeof msg, "a facet is shared by %zu cells", j - i);
            problem = msg;
        } else if (j - i == 1 || m->cell_label[r[i].cell] != m->cell_label[r[i + 1].cell]) {
            want[nw] = r[i];
            want[nw].cell = 0;
            nw++;
        }
        i = j;
    }
    if (!problem) {
        facet_rec *have = malloc(((size_t)m->nfacet + 1) * sizeof *have);
        for (cog_index f = 0; f < m->nfacet; f++) {
            for (int i = 0; i < F; i++)
                have[f].v[i] = m->facets[(size_t)F * f + i];
            if (F == 2)
                have[f].v[2] = -1;
            sort3(have[f].v, F);
            have[f].cell = 0;
        }
        qsort(have, (size_t)m->nfacet, sizeof *have, cmp_facet);
        if ((size_t)m->nfacet != nw) {
            snprintf(msg, sizeof msg, "%d boundary facets listed, %zu expected", (int)m->nfacet, nw);
            problem = msg;
        } else {
            for (size_t i = 0; i < nw && !problem; i++)
                if (!same_facet(&have[i], &want[i])) {
                    snprintf(msg, sizeof msg, "boundary facet list differs at %zu", i);
                    problem = msg;
                }
        }
        free(have);
    }
    free(want);
    free(r);
    return problem;
}

static cog_index find(cog_index *p, cog_index x)
{
    while (p[x] != x) {
        p[x] = p[p[x]];
        x = p[x];
    }
    return x;
}

int32_t mesh_label_components(const cog_mesh *m, int32_t label)
{
    size_t n;
    facet_rec *r = cell_facets(m, &n);
    cog_index *parent = malloc(((size_t)m->ncell + 1) * sizeof *parent);
    for (cog_index c = 0; c < m->ncell; c++)
        parent[c] = c;
    for (size_t i = 0; i + 1 < n; i++) {
        if (!same_facet(&r[i], &r[i + 1]))
            continue;
        cog_index a = r[i].cell, b = r[i + 1].cell;
        if (m->cell_label[a] == label && m->cell_label[b] == label)
            parent[find(parent, a)] = find(parent, b);
    }
    int32_t count = 0;
    for (cog_index c = 0; c < m->ncell; c++)
        count += m->cell_label[c] == label && find(parent, c) == c;
    free(parent);
    free(r);
    return count;
}

typedef struct edge_rec {
    cog_index a, b;
    int32_t tag;
} edge_rec;

static int cmp_edge(const void *x, const void *y)
{
    const edge_rec *p = x, *q = y;
    if (p->a != q->a)
        return p->a < q->a ? -1 : 1;
    if (p->b != q->b)
        return p->b < q->b ? -1 : 1;
    return (p->tag > q->tag) - (p->tag < q->tag);
}

int32_t mesh_label_genus(const cog_mesh *m, int32_t label)
{
    if (m->dim != 3)
        return -1;
    /* The boundary surface of the label: its cells' facets not shared with
     * another cell of the label. */
    size_t n;
    facet_rec *r = cell_facets(m, &n);
    facet_rec *surf = malloc((n + 1) * sizeof *surf);
    size_t ns = 0;
    for (size_t i = 0; i < n;) {
        size_t j = i;
        while (j < n && same_facet(&r[i], &r[j]))
            j++;
        int inside = 0;
        for (size_t k = i; k < j; k++)
            inside += m->cell_label[r[k].cell] == label;
        if (inside == 1)
            surf[ns++] = r[i];
        i = j;
    }
    free(r);
    /* Components of the surface through shared edges; V, E, F of each. */
    edge_rec *e = malloc((3 * ns + 1) * sizeof *e);
    for (size_t f = 0; f < ns; f++)
        for (int k = 0; k < 3; k++) {
            cog_index a = surf[f].v[k], b = surf[f].v[(k + 1) % 3];
            e[3 * f + k] = (edge_rec){a < b ? a : b, a < b ? b : a, (int32_t)f};
        }
    qsort(e, 3 * ns, sizeof *e, cmp_edge);
    cog_index *parent = malloc((ns + 1) * sizeof *parent);
    for (size_t f = 0; f < ns; f++)
        parent[f] = (cog_index)f;
    int manifold = 1;
    for (size_t i = 0; i < 3 * ns;) {
        size_t j = i;
        while (j < 3 * ns && e[j].a == e[i].a && e[j].b == e[i].b)
            j++;
        if (j - i != 2)
            manifold = 0;
        for (size_t k = i + 1; k < j; k++)
            parent[find(parent, e[k].tag)] = find(parent, e[i].tag);
        i = j;
    }
    int32_t genus = 0;
    if (manifold) {
        /* Per component: F, E = 3F/2, V distinct vertices. */
        int64_t *F = calloc(ns + 1, sizeof *F), *V = calloc(ns + 1, sizeof *V);
        edge_rec *vr = malloc((3 * ns + 1) * sizeof *vr);
        for (size_t f = 0; f < ns; f++) {
            F[find(parent, (cog_index)f)]++;
            for (int k = 0; k < 3; k++)
                vr[3 * f + k] = (edge_rec){find(parent, (cog_index)f), surf[f].v[k], 0};
        }
        qsort(vr, 3 * ns, sizeof *vr, cmp_edge);
        for (size_t i = 0; i < 3 * ns; i++)
            if (i == 0 || vr[i].a != vr[i - 1].a || vr[i].b != vr[i - 1].b)
                V[vr[i].a]++;
        for (size_t c = 0; c < ns; c++) {
            if (!F[c])
                continue;
            int64_t chi = V[c] - 3 * F[c] / 2 + F[c];
            if ((2 - chi) % 2 != 0)
                manifold = 0;
            genus += (int32_t)((2 - chi) / 2);
        }
        free(F);
        free(V);
        free(vr);
    }
    free(parent);
    free(e);
    free(surf);
    return manifold ? genus : -1;
}

static int pair_tag(int32_t x, int32_t y, int32_t a, int32_t b, int32_t c)
{
    int32_t lo = x < y ? x : y, hi = x < y ? y : x;
    int32_t p[3][2] = {{a < b ? a : b, a < b ? b : a}, {a < c ? a : c, a < c ? c : a}, {b < c ? b : c, b < c ? c : b}};
    for (int i = 0; i < 3; i++)
        if (p[i][0] == lo && p[i][1] == hi)
            return 1 << i;
    return 0;
}

int64_t mesh_triple_edges(const cog_mesh *m, int32_t a, int32_t b, int32_t c, cog_index **edges)
{
    int F = m->dim;
    size_t ne = 0;
    edge_rec *e = malloc(((size_t)m->nfacet * 3 + 1) * sizeof *e);
    for (cog_index f = 0; f < m->nfacet; f++) {
        int tag = pair_tag(m->facet_labels[2 * (size_t)f], m->facet_labels[2 * (size_t)f + 1], a, b, c);
        if (!tag)
            continue;
        const cog_index *v = m->facets + (size_t)F * f;
        for (int k = 0; k < F; k++) {
            cog_index x = v[k], y = v[(k + 1) % F];
            e[ne++] = (edge_rec){x < y ? x : y, x < y ? y : x, tag};
        }
    }
    qsort(e, ne, sizeof *e, cmp_edge);
    cog_index *out = malloc((2 * ne + 2) * sizeof *out);
    int64_t n = 0;
    for (size_t i = 0; i < ne;) {
        size_t j = i;
        int tags = 0;
        while (j < ne && e[j].a == e[i].a && e[j].b == e[i].b)
            tags |= e[j++].tag;
        if (tags == 7) {
            out[2 * n] = e[i].a;
            out[2 * n + 1] = e[i].b;
            n++;
        }
        i = j;
    }
    free(e);
    *edges = out;
    return n;
}
