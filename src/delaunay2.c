/*
 * delaunay2.c: incremental Delaunay triangulation in the plane
 * (Bowyer-Watson), the 2D Delaunay step of Schmelzer §7.3.
 *
 * The same method as delaunay3.c one dimension down: visibility walk from a
 * hint vertex's triangle, breadth-first cavity under the perturbed
 * in-circle test, re-coning of the cavity's boundary edges to the new point,
 * the new triangles linked through a small hash on the boundary vertices.
 * An infinite triangle conflicts with the point if the point is strictly
 * beyond its hull edge; on the edge's line, exactly when the finite
 * triangle across the edge does (that is, inside the edge's circle).
 * Storage and cavity marks as in delaunay3.c: one record per triangle (3
 * vertices, 3 links), "in the cavity" as the complement of link 0, "tested,
 * outside" as the complement of link 1.
 */
#include "delaunay_private.h"
#include "predicates_private.h"
#include "util_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* j + 1 and j - 1 modulo 3, from tables: the branches of j == 2 ? 0 : j + 1
 * mispredict whenever j is data. */
static const int next3tab[3] = {1, 2, 0}, prev3tab[3] = {2, 0, 1};

static inline int next3(int j)
{
    return next3tab[j];
}

static inline int prev3(int j)
{
    return prev3tab[j];
}

cog_status cog_dt2_create(cog_context *ctx, cog_dt2 **out)
{
    cog_status st;
    *out = NULL;
    cog_dt2 *dt = cog_alloc_array(ctx, 1, sizeof *dt, true, "2D Delaunay triangulation", &st);
    if (!dt)
        return st;
    dt->free_head = COG_NONE;
    dt->last = COG_NONE;
    dt->integral = true;
    dt->rng = 0x2545f4914f6cdd1dull;
    *out = dt;
    return COG_OK;
}

void cog_dt2_destroy(cog_dt2 *dt)
{
    if (!dt)
        return;
    free(dt->xy);
    free(dt->vcell);
    free(dt->vdup);
    free(dt->cell);
    cog_dt_scratch_free(&dt->s);
    free(dt);
}

static cog_status resize(cog_context *ctx, void **p, size_t n, size_t sz, const char *what)
{
    size_t bytes;
    if (!cog_mul_size(n, sz, &bytes))
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: %zu elements overflow the address space", what, n);
    if (ctx && ctx->memory_limit && bytes > ctx->memory_limit)
        return cog_fail(ctx, COG_ERR_LIMIT,
                        "%s: needs %zu bytes, more than the memory cap of %zu bytes", what, bytes,
                        ctx->memory_limit);
    void *q = realloc(*p, bytes ? bytes : 1);
    if (!q)
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate %zu bytes", what, bytes);
    *p = q;
    return COG_OK;
}

static cog_status grow_vertices(cog_context *ctx, cog_dt2 *dt, size_t need)
{
    if (need <= dt->vcap)
        return COG_OK;
    if (need > (size_t)COG_INDEX_MAX)
        return cog_fail(ctx, COG_ERR_LIMIT,
                        "2D Delaunay triangulation: %zu vertices exceed the index range of %d",
                        need, (int)COG_INDEX_MAX);
    size_t cap = dt->vcap + dt->vcap / 2;
    cap = cap < need ? need : cap;
    cap = cap > (size_t)COG_INDEX_MAX ? (size_t)COG_INDEX_MAX : cap;
    cog_status st;
    if ((st = resize(ctx, (void **)&dt->xy, cap, 2 * sizeof(double), "Delaunay vertex coordinates")) ||
        (st = resize(ctx, (void **)&dt->vcell, cap, sizeof(cog_index), "Delaunay vertex cells")) ||
        (st = resize(ctx, (void **)&dt->vdup, cap, sizeof(cog_index), "Delaunay vertex duplicates")))
        return st;
    dt->vcap = cap;
    return COG_OK;
}

#define REC(dt, c) ((dt)->cell + 6 * (size_t)(c))

static cog_status grow_cells(cog_context *ctx, cog_dt2 *dt, size_t need)
{
    return cog_dt_grow_records(ctx, (void **)&dt->cell, &dt->ccap, (size_t)dt->nslot, need,
                               (size_t)COG_INDEX_MAX / 3, 6 * sizeof(cog_index),
                               "2D Delaunay triangulation");
}

cog_status cog_dt2_reserve(cog_context *ctx, cog_dt2 *dt, size_t n)
{
    size_t nv, nc;
    if (!cog_add_size((size_t)dt->nv, n, &nv) || !cog_mul_size(n, 2, &nc) ||
        !cog_add_size(nc, (size_t)dt->nslot + 64, &nc))
        return cog_fail(ctx, COG_ERR_LIMIT, "2D Delaunay triangulation: %zu points overflow", n);
    cog_status st = grow_vertices(ctx, dt, nv);
    if (st)
        return st;
    return grow_cells(ctx, dt, nc);
}

static inline cog_index new_cell(cog_dt2 *dt)
{
    cog_index c = dt->free_head;
    if (c != COG_NONE) {
        dt->free_head = REC(dt, c)[3];
        return c;
    }
    return dt->nslot++;
}

static inline void free_cell(cog_dt2 *dt, cog_index c)
{
    cog_index *r = REC(dt, c);
    r[0] = r[1] = r[2] = COG_NONE;
    r[3] = dt->free_head;
    r[4] = r[5] = COG_NONE;
    dt->free_head = c;
}

/* The storage slot of link 3*c + j (at 6*c + 3 + j). */
static inline cog_index *link_slot(cog_index *cell, cog_index link)
{
    return cell + 2 * (size_t)link - (size_t)(link % 3) + 3;
}

/* Linking the new triangles as in delaunay3.c: each boundary vertex of
 * the cavity is shared by exactly two new triangles. */
static inline void hash_file(cog_dt_scratch *s, cog_index vertex, cog_index me)
{
    uint64_t key = (uint32_t)vertex;
    size_t mask = s->hmask;
    size_t h = (size_t)((key * 0x9e3779b97f4a7c15ull) >> s->hshift);
    cog_dt_hslot *t = s->hash;
    uint64_t k = t[h].key;
    /* Stop at the key or at an empty slot; the minimum makes it one
     * branch (two would put the first-or-second coin toss on one). */
    for (;;) {
        uint64_t d = k ^ key, e = ~k;
        if ((d < e ? d : e) == 0)
            break;
        h = (h + 1) & mask;
        k = t[h].key;
    }
    int second = k == key;
    t[h].key = key;
    t[h].val[second] = me;
    s->hused[s->nhused] = (cog_index)h;
    s->nhused += (size_t)!second;
}

static inline void hash_link_all(cog_dt_scratch *s, cog_index *cell)
{
    cog_dt_hslot *t = s->hash;
    for (size_t i = 0; i < s->nhused; i++) {
        cog_dt_hslot *e = t + s->hused[i];
        *link_slot(cell, e->val[0]) = e->val[1];
        *link_slot(cell, e->val[1]) = e->val[0];
        e->key = COG_DT_HASH_EMPTY;
    }
    s->nhused = 0;
}

static inline const double *P(const cog_dt2 *dt, cog_index v)
{
    return dt->xy + 2 * (size_t)v;
}

static inline int infinite_at(const cog_index *v)
{
    return v[0] == COG_DT_INFINITE ? 0 : v[1] == COG_DT_INFINITE ? 1 : v[2] == COG_DT_INFINITE ? 2 : -1;
}

static inline bool rec_finite(const cog_index *r)
{
    return (r[0] | r[1] | r[2]) >= 0;
}

/* The user's number of vertex v (the perturbation follows it). */
static inline cog_index uid(const cog_dt2 *dt, cog_index v)
{
    return dt->imap && v >= dt->ifirst ? dt->ifirst + dt->imap[v - dt->ifirst] : v;
}

static inline int incircle_rec(const cog_dt2 *dt, const cog_index *r, const double *p, cog_index pv)
{
    const double *a = P(dt, r[0]), *b = P(dt, r[1]), *c = P(dt, r[2]);
    int s = dt->integral ? cog_incircle_lattice(a, b, c, p) : cog_incircle_inline(a, b, c, p);
    if (s != 0)
        return s;
    return cog_incircle_sos_tie(a, b, c, p, uid(dt, r[0]), uid(dt, r[1]), uid(dt, r[2]), uid(dt, pv));
}

/* Whether triangle record r (not marked) conflicts with point p. */
static inline bool in_conflict(const cog_dt2 *dt, const cog_index *r, const double *p, cog_index pv)
{
    if (rec_finite(r))
        return incircle_rec(dt, r, p, pv) > 0;
    int k = infinite_at(r);
    int o = dt->integral ? cog_orient2d_lattice(P(dt, r[next3(k)]), P(dt, r[prev3(k)]), p)
                         : cog_orient2d_inline(P(dt, r[next3(k)]), P(dt, r[prev3(k)]), p);
    if (o != 0)
        return o > 0;
    return incircle_rec(dt, REC(dt, r[3 + k] / 3), p, pv) > 0;
}

static cog_index finite_cell_of(const cog_dt2 *dt, cog_index v)
{
    cog_index c = dt->vcell[v];
    const cog_index *r = REC(dt, c);
    int k = infinite_at(r);
    return k < 0 ? c : r[3 + k] / 3;
}

cog_index cog_dt2_vertex_cell(const cog_dt2 *dt, cog_index v)
{
    if (v < 0 || v >= dt->nv)
        return COG_NONE;
    v = dt->vdup[v];
    if (dt->vcell[v] == COG_NONE)
        return COG_NONE;
    return finite_cell_of(dt, v);
}

/* Visibility walk, as in delaunay3.c. */
static cog_index locate(cog_dt2 *dt, const double *p, cog_index c)
{
    cog_index prev = COG_NONE;
    uint64_t rng = dt->rng;
    const bool integral = dt->integral;
    for (;;) {
        const cog_index *r = REC(dt, c);
        if (!rec_finite(r))
            break;
        const double *q[3] = {P(dt, r[0]), P(dt, r[1]), P(dt, r[2])};
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        unsigned j0 = (unsigned)((rng >> 40) % 3u);
        cog_index next = COG_NONE;
        for (unsigned t = 0; t < 3; t++) {
            int j = (int)(j0 + t) % 3;
            cog_index n = r[3 + j] / 3;
            if (n == prev)
                continue;
            int o = integral ? cog_orient2d_lattice(q[next3(j)], q[prev3(j)], p)
                             : cog_orient2d_inline(q[next3(j)], q[prev3(j)], p);
            if (o < 0) {
                next = n;
                break;
            }
        }
        if (next == COG_NONE)
            break;
        __builtin_prefetch(REC(dt, next));
        prev = c;
        c = next;
    }
    dt->rng = rng;
    return c;
}

/* One edge j of cavity triangle r, as visit() in delaunay3.c. */
static inline void visit(const cog_dt2 *dt, cog_dt_scratch *s, const cog_index *r, int j,
                         cog_index link, const double *p, cog_index pv, size_t *nq, size_t *nb)
{
    cog_index *rn = dt->cell + 6 * (size_t)(link / 3);
    int in = rn[3] < 0, out = rn[4] < 0;
    int conf = (in | out) ? 0 : in_conflict(dt, rn, p, pv);
    rn[3] ^= -conf;
    rn[4] ^= -!(conf | out | in);
    s->queue[*nq] = link;
    *nq += (size_t)conf;
    cog_index *b = s->bface + 3 * *nb;
    b[0] = r[next3(j)];
    b[1] = r[prev3(j)];
    b[2] = link;
    *nb += (size_t)!(conf | in);
}

static cog_status insert_point(cog_context *ctx, cog_dt2 *dt, cog_index pv, cog_index start)
{
    const double *p = P(dt, pv);
    cog_index c0 = locate(dt, p, start);
    {
        const cog_index *v0 = REC(dt, c0);
        for (int i = 0; i < 3; i++) {
            if (v0[i] < 0)
                continue;
            const double *q = P(dt, v0[i]);
            if (q[0] == p[0] && q[1] == p[1]) {
                dt->vdup[pv] = v0[i];
                dt->vcell[pv] = COG_NONE;
                dt->nduplicate++;
                return COG_OK;
            }
        }
    }

    cog_dt_scratch *s = &dt->s;
    cog_index *cell = dt->cell;
    size_t nq = 1, nb = 0;
    cog_status st;
    if (s->queue_cap < 64 &&
        (st = cog_grow(ctx, (void **)&s->queue, &s->queue_cap, 64, sizeof(cog_index),
                       "Delaunay cavity")))
        return st;
    if (s->bface_cap < 64 &&
        (st = cog_grow(ctx, (void **)&s->bface, &s->bface_cap, 64, 3 * sizeof(cog_index),
                       "Delaunay cavity boundary")))
        return st;
    /* As in delaunay3.c: the queue holds the entry links, the facet back to
     * the parent is skipped, and the outcomes only advance counts. */
    s->queue[0] = 3 * c0;
    cell[6 * (size_t)c0 + 3] = ~cell[6 * (size_t)c0 + 3];
    cog_index ninf_removed = !rec_finite(cell + 6 * (size_t)c0), ninf_added = 0;
    {
        const cog_index *r = cell + 6 * (size_t)c0;
        cog_index links[3] = {~r[3], r[4], r[5]};
        for (int j = 0; j < 3; j++)
            visit(dt, s, r, j, links[j], p, pv, &nq, &nb);
    }
    for (size_t qi = 1; qi < nq; qi++) {
        if (nq + 2 > s->queue_cap &&
            (st = cog_grow(ctx, (void **)&s->queue, &s->queue_cap, nq + 2, sizeof(cog_index),
                           "Delaunay cavity")))
            return st;
        if (nb + 2 > s->bface_cap &&
            (st = cog_grow(ctx, (void **)&s->bface, &s->bface_cap, nb + 2, 3 * sizeof(cog_index),
                           "Delaunay cavity boundary")))
            return st;
        cog_index entry = s->queue[qi];
        const cog_index *r = cell + 6 * (size_t)(entry / 3);
        cog_index links[3] = {~r[3], r[4], r[5]};
        int back = entry % 3, j1 = next3(back), j2 = prev3(back);
        __builtin_prefetch(cell + 6 * (size_t)(links[j1] / 3));
        __builtin_prefetch(cell + 6 * (size_t)(links[j2] / 3));
        ninf_removed += !rec_finite(r);
        visit(dt, s, r, j1, links[j1], p, pv, &nq, &nb);
        visit(dt, s, r, j2, links[j2], p, pv, &nq, &nb);
    }

    if (nb > nq) {
        size_t need;
        if (!cog_add_size((size_t)dt->nslot, nb - nq, &need))
            return cog_fail(ctx, COG_ERR_LIMIT, "2D Delaunay triangulation: cell count overflows");
        if ((st = grow_cells(ctx, dt, need)))
            return st;
        cell = dt->cell;
    }
    if ((st = cog_dt_hash_begin(ctx, s, nb + 1)))
        return st;
    if (nb > s->queue_cap && (st = cog_grow(ctx, (void **)&s->queue, &s->queue_cap, nb,
                                            sizeof(cog_index), "Delaunay cavity")))
        return st;
    cog_index *queue = s->queue;
    size_t nreuse = nq < nb ? nq : nb;
    for (size_t i = 0; i < nreuse; i++)
        queue[i] /= 3;
    for (size_t i = nreuse; i < nb; i++)
        queue[i] = new_cell(dt);
    cog_index *vcell = dt->vcell;
    for (size_t i = 0; i < nb; i++) {
        const cog_index *b = s->bface + 3 * i;
        cog_index c = queue[i];
        cog_index *r = cell + 6 * (size_t)c;
        r[0] = b[0];
        r[1] = b[1];
        r[2] = pv;
        cog_index me = 3 * c;
        r[5] = b[2];
        cog_index *ro = cell + 6 * (size_t)(b[2] / 3);
        ro[4] ^= ro[4] >> 31;
        *link_slot(cell, b[2]) = me + 2;
        hash_file(s, b[1], me + 0);
        hash_file(s, b[0], me + 1);
        for (int k = 0; k < 2; k++)
            if (b[k] >= 0)
                vcell[b[k]] = c;
        ninf_added += (b[0] | b[1]) < 0;
    }
    hash_link_all(s, cell);
    vcell[pv] = s->queue[0];
    for (size_t i = nb; i < nq; i++)
        free_cell(dt, s->queue[i] / 3);
    dt->nlive += (cog_index)nb - (cog_index)nq;
    dt->ninf += ninf_added - ninf_removed;
    dt->last = pv;
    return COG_OK;
}

static cog_status make_first(cog_context *ctx, cog_dt2 *dt, cog_index a, cog_index b, cog_index c)
{
    if (cog_orient2d(P(dt, a), P(dt, b), P(dt, c)) < 0) {
        cog_index t = b;
        b = c;
        c = t;
    }
    cog_status st = grow_cells(ctx, dt, 4);
    if (st)
        return st;
    if ((st = cog_dt_hash_begin(ctx, &dt->s, 6)))
        return st;
    cog_index t0 = new_cell(dt);
    cog_index *v = REC(dt, t0);
    v[0] = a;
    v[1] = b;
    v[2] = c;
    for (int j = 0; j < 3; j++) {
        cog_index e0 = REC(dt, t0)[next3(j)], e1 = REC(dt, t0)[prev3(j)];
        cog_index ic = new_cell(dt);
        cog_index *w = REC(dt, ic);
        w[0] = e1;
        w[1] = e0;
        w[2] = COG_DT_INFINITE;
        cog_index me = 3 * ic;
        w[5] = 3 * t0 + j;
        *link_slot(dt->cell, 3 * t0 + j) = me + 2;
        hash_file(&dt->s, w[1], me + 0);
        hash_file(&dt->s, w[0], me + 1);
    }
    hash_link_all(&dt->s, dt->cell);
    dt->vcell[a] = dt->vcell[b] = dt->vcell[c] = t0;
    dt->nlive = 4;
    dt->ninf = 3;
    dt->last = c;
    return COG_OK;
}

static cog_status find_first(cog_context *ctx, const cog_dt2 *dt, const cog_index *order, size_t n,
                             size_t pos[3])
{
    size_t i;
    const double *a = P(dt, order[0]);
    pos[0] = 0;
    for (i = 1; i < n && P(dt, order[i])[0] == a[0] && P(dt, order[i])[1] == a[1]; i++)
        ;
    if (i == n)
        return cog_fail(ctx, COG_ERR_ARG,
                        "2D Delaunay triangulation: needs 3 points not on one line, but all %zu "
                        "points coincide", n);
    pos[1] = i;
    const double *b = P(dt, order[i]);
    for (i = i + 1; i < n && cog_orient2d(a, b, P(dt, order[i])) == 0; i++)
        ;
    if (i == n)
        return cog_fail(ctx, COG_ERR_ARG,
                        "2D Delaunay triangulation: needs 3 points not on one line, but the %zu "
                        "points are all collinear", n);
    pos[2] = i;
    return COG_OK;
}

/* Renumbering of large calls without hints, as in delaunay3.c. */
static bool renumber_call(const cog_dt2 *dt, size_t n, const cog_index *hint)
{
    return !hint && n >= 256 && (size_t)dt->nslot / 64 <= n;
}

static void restore_numbering(cog_dt2 *dt, size_t first, size_t n, const double *xy,
                              const cog_index *map, cog_index *tmp)
{
    cog_index f = (cog_index)first;
    for (size_t c = 0; c < (size_t)dt->nslot; c++) {
        cog_index *r = dt->cell + 6 * c;
        for (int j = 0; j < 3; j++)
            if (r[j] >= f)
                r[j] = f + map[r[j] - f];
    }
    memcpy(dt->xy + 2 * first, xy, 2 * n * sizeof(double));
    cog_index *vcell = dt->vcell + first, *vdup = dt->vdup + first;
    for (size_t i = 0; i < n; i++)
        tmp[map[i]] = vcell[i];
    memcpy(vcell, tmp, n * sizeof *tmp);
    for (size_t i = 0; i < n; i++)
        tmp[map[i]] = vdup[i] >= f ? f + map[vdup[i] - f] : vdup[i];
    memcpy(vdup, tmp, n * sizeof *tmp);
    if (dt->last >= f)
        dt->last = f + map[dt->last - f];
    dt->imap = NULL;
}

cog_status cog_dt2_insert(cog_context *ctx, cog_dt2 *dt, size_t n, const double *xy,
                          const cog_index *hint, size_t *nduplicate)
{
    if (nduplicate)
        *nduplicate = 0;
    if (n == 0)
        return COG_OK;
    /* One branch-free pass: the range check (NaN fails it too) and whether
     * every coordinate is an integer below 2^51; the offending point is
     * looked up only on failure. */
    int ok = 1, whole = 1;
    for (size_t i = 0; i < 2 * n; i++) {
        double x = xy[i], a = fabs(x);
        int in = a <= 0x1p150;
        ok &= in;
        double y = a < 0x1p51 ? x : 0.5;
        whole &= y == (double)(int64_t)y;
    }
    if (!ok)
        for (size_t i = 0; i < 2 * n; i++)
            if (!(fabs(xy[i]) <= 0x1p150))
                return cog_fail(ctx, COG_ERR_ARG,
                                "2D Delaunay triangulation: point %zu has coordinate %g, expected "
                                "a finite value below 2^150 in magnitude", i / 2, xy[i]);
    size_t first = (size_t)dt->nv;
    cog_status st = cog_dt2_reserve(ctx, dt, n);
    if (st)
        return st;
    bool integral = dt->integral && whole;
    bool renumber = renumber_call(dt, n, hint);
    cog_index *order = cog_alloc_array(ctx, n, sizeof(cog_index), false, "Delaunay insertion order", &st);
    if (!order)
        return st;
    cog_index *map = NULL;
    if (hint) {
        for (size_t i = 0; i < n; i++)
            order[i] = (cog_index)(first + i);
    } else {
        if (renumber) {
            map = cog_alloc_array(ctx, n, sizeof(cog_index), false, "Delaunay insertion order", &st);
            if (!map) {
                free(order);
                return st;
            }
        }
        cog_index *sorted = map ? map : order;
        if ((st = cog_dt_spatial_order(ctx, xy, 2, n, sorted))) {
            free(map);
            free(order);
            return st;
        }
        for (size_t i = 0; i < n; i++)
            order[i] = (cog_index)first + (map ? (cog_index)i : sorted[i]);
    }
    double *dst = dt->xy + 2 * first;
    if (map) {
        /* A gather from the input's order: fetch ahead. */
        for (size_t i = 0; i < n; i++) {
            if (i + 16 < n)
                __builtin_prefetch(xy + 2 * (size_t)map[i + 16]);
            memcpy(dst + 2 * i, xy + 2 * (size_t)map[i], 2 * sizeof(double));
        }
        dt->imap = map;
        dt->ifirst = (cog_index)first;
    } else {
        memcpy(dst, xy, 2 * n * sizeof(double));
    }
    for (size_t i = 0; i < n; i++) {
        dt->vcell[first + i] = COG_NONE;
        dt->vdup[first + i] = (cog_index)(first + i);
    }
    cog_index dup0 = dt->nduplicate;
    dt->integral = integral;
    size_t skip[3] = {n, n, n};
    if (dt->nlive == 0) {
        if ((st = find_first(ctx, dt, order, n, skip)) ||
            (st = make_first(ctx, dt, order[skip[0]], order[skip[1]], order[skip[2]])))
            goto done;
    }
    dt->nv = (cog_index)(first + n);
    for (size_t i = 0; i < n; i++) {
        if (i == skip[0] || i == skip[1] || i == skip[2])
            continue;
        cog_index pv = order[i];
        cog_index h = hint ? hint[pv - (cog_index)first] : COG_NONE;
        if (h < 0 || h >= dt->nv || dt->vcell[dt->vdup[h]] == COG_NONE)
            h = dt->last;
        else
            h = dt->vdup[h];
        if ((st = insert_point(ctx, dt, pv, finite_cell_of(dt, h))))
            goto done;
    }
    if (nduplicate)
        *nduplicate = (size_t)(dt->nduplicate - dup0);
done:
    if (map) {
        if (st == COG_OK || dt->nv > (cog_index)first)
            restore_numbering(dt, first, n, xy, map, order);
        dt->imap = NULL;
    }
    free(map);
    free(order);
    return st;
}

cog_index cog_dt2_ntri(const cog_dt2 *dt)
{
    return dt->nlive - dt->ninf;
}

cog_status cog_dt2_export(cog_context *ctx, const cog_dt2 *dt, cog_index *tri, cog_index *neigh)
{
    cog_status st;
    cog_index *map = NULL;
    if (neigh) {
        map = cog_alloc_array(ctx, dt->nslot ? (size_t)dt->nslot : 1, sizeof(cog_index), false,
                              "Delaunay export map", &st);
        if (!map)
            return st;
    }
    cog_index t = 0;
    for (cog_index c = 0; c < dt->nslot; c++) {
        if (!cog_dt2_cell_finite(dt, c)) {
            if (map)
                map[c] = COG_NONE;
            continue;
        }
        if (map)
            map[c] = t;
        memcpy(tri + 3 * (size_t)t, REC(dt, c), 3 * sizeof(cog_index));
        t++;
    }
    if (neigh) {
        t = 0;
        for (cog_index c = 0; c < dt->nslot; c++) {
            if (map[c] == COG_NONE)
                continue;
            for (int j = 0; j < 3; j++)
                neigh[3 * (size_t)t + j] = map[REC(dt, c)[3 + j] / 3];
            t++;
        }
        free(map);
    }
    return COG_OK;
}
