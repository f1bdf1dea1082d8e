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
 */
#include "delaunay_private.h"
#include "predicates_private.h"
#include "util_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static inline uint64_t rng_next(uint64_t *s)
{
    uint64_t x = *s;
    x ^= x << 13;
    x ^= x >> 7;
    x ^= x << 17;
    *s = x;
    return x;
}

static inline int next3(int j)
{
    return j == 2 ? 0 : j + 1;
}

static inline int prev3(int j)
{
    return j == 0 ? 2 : j - 1;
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
    dt->epoch = 2;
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
    free(dt->cv);
    free(dt->cn);
    free(dt->stamp);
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

static cog_status grow_cells(cog_context *ctx, cog_dt2 *dt, size_t need)
{
    if (need <= dt->ccap)
        return COG_OK;
    if (need > (size_t)COG_INDEX_MAX / 3)
        return cog_fail(ctx, COG_ERR_LIMIT,
                        "2D Delaunay triangulation: %zu cells exceed the index range", need);
    size_t cap = dt->ccap + dt->ccap / 2;
    cap = cap < need ? need : cap;
    cap = cap > (size_t)COG_INDEX_MAX / 3 ? (size_t)COG_INDEX_MAX / 3 : cap;
    cog_status st;
    if ((st = resize(ctx, (void **)&dt->cv, cap, 3 * sizeof(cog_index), "Delaunay cell vertices")) ||
        (st = resize(ctx, (void **)&dt->cn, cap, 3 * sizeof(cog_index), "Delaunay cell neighbours")) ||
        (st = resize(ctx, (void **)&dt->stamp, cap, sizeof(uint32_t), "Delaunay cell marks")))
        return st;
    memset(dt->stamp + dt->ccap, 0, (cap - dt->ccap) * sizeof(uint32_t));
    dt->ccap = cap;
    return COG_OK;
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

static cog_index new_cell(cog_dt2 *dt)
{
    cog_index c = dt->free_head;
    if (c != COG_NONE) {
        dt->free_head = dt->cn[3 * (size_t)c];
        return c;
    }
    return dt->nslot++;
}

static void free_cell(cog_dt2 *dt, cog_index c)
{
    cog_index *v = dt->cv + 3 * (size_t)c;
    v[0] = v[1] = v[2] = COG_NONE;
    dt->cn[3 * (size_t)c] = dt->free_head;
    dt->free_head = c;
}

static cog_status next_gen(cog_context *ctx, cog_dt_scratch *s, size_t entries)
{
    size_t need = 16;
    while (need < 2 * entries)
        need *= 2;
    if (need > s->hcap) {
        cog_status st;
        free(s->hkey);
        free(s->hval);
        free(s->hgen);
        s->hval = NULL;
        s->hgen = NULL;
        s->hcap = 0;
        if (!(s->hkey = cog_alloc_array(ctx, need, sizeof(uint64_t), false, "Delaunay vertex hash", &st)) ||
            !(s->hval = cog_alloc_array(ctx, need, sizeof(cog_index), false, "Delaunay vertex hash", &st)) ||
            !(s->hgen = cog_alloc_array(ctx, need, sizeof(uint32_t), true, "Delaunay vertex hash", &st)))
            return st;
        s->hcap = need;
        s->gen = 0;
    }
    if (++s->gen == 0) {
        memset(s->hgen, 0, s->hcap * sizeof(uint32_t));
        s->gen = 1;
    }
    return COG_OK;
}

static inline void hash_link(cog_dt_scratch *s, cog_index *cn, cog_index vertex, cog_index me)
{
    uint64_t key = (uint32_t)vertex;
    size_t mask = s->hcap - 1;
    size_t h = (size_t)((key * 0x9e3779b97f4a7c15ull) >> 32) & mask;
    for (;;) {
        if (s->hgen[h] != s->gen) {
            s->hgen[h] = s->gen;
            s->hkey[h] = key;
            s->hval[h] = me;
            return;
        }
        if (s->hkey[h] == key) {
            cog_index other = s->hval[h];
            cn[me] = other;
            cn[other] = me;
            return;
        }
        h = (h + 1) & mask;
    }
}

static inline const double *P(const cog_dt2 *dt, cog_index v)
{
    return dt->xy + 2 * (size_t)v;
}

static inline int infinite_at(const cog_index *v)
{
    return v[0] == COG_DT_INFINITE ? 0 : v[1] == COG_DT_INFINITE ? 1 : v[2] == COG_DT_INFINITE ? 2 : -1;
}

static bool in_conflict(const cog_dt2 *dt, cog_index c, const double *p, cog_index pv)
{
    const cog_index *v = dt->cv + 3 * (size_t)c;
    int k = infinite_at(v);
    if (k < 0)
        return cog_incircle_sos(P(dt, v[0]), P(dt, v[1]), P(dt, v[2]), p, v[0], v[1], v[2], pv) > 0;
    int o = cog_orient2d(P(dt, v[next3(k)]), P(dt, v[prev3(k)]), p);
    if (o != 0)
        return o > 0;
    cog_index m = dt->cn[3 * (size_t)c + k] / 3;
    const cog_index *w = dt->cv + 3 * (size_t)m;
    return cog_incircle_sos(P(dt, w[0]), P(dt, w[1]), P(dt, w[2]), p, w[0], w[1], w[2], pv) > 0;
}

static cog_index finite_cell_of(const cog_dt2 *dt, cog_index v)
{
    cog_index c = dt->vcell[v];
    int k = infinite_at(dt->cv + 3 * (size_t)c);
    return k < 0 ? c : dt->cn[3 * (size_t)c + k] / 3;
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

static cog_index locate(cog_dt2 *dt, const double *p, cog_index c)
{
    cog_index prev = COG_NONE;
    for (;;) {
        const cog_index *v = dt->cv + 3 * (size_t)c;
        if (infinite_at(v) >= 0)
            return c;
        unsigned r = (unsigned)(rng_next(&dt->rng) >> 40) % 3u;
        bool moved = false;
        for (unsigned t = 0; t < 3; t++) {
            int j = (int)((r + t) % 3u);
            cog_index n = dt->cn[3 * (size_t)c + j] / 3;
            if (n == prev)
                continue;
            if (cog_orient2d(P(dt, v[next3(j)]), P(dt, v[prev3(j)]), p) < 0) {
                prev = c;
                c = n;
                moved = true;
                break;
            }
        }
        if (!moved)
            return c;
    }
}

static cog_status insert_point(cog_context *ctx, cog_dt2 *dt, cog_index pv, cog_index start)
{
    const double *p = P(dt, pv);
    cog_index c0 = locate(dt, p, start);
    const cog_index *v0 = dt->cv + 3 * (size_t)c0;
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

    cog_dt_scratch *s = &dt->s;
    if (dt->epoch >= UINT32_MAX - 4) {
        memset(dt->stamp, 0, dt->ccap * sizeof(uint32_t));
        dt->epoch = 2;
    }
    dt->epoch += 2;
    const uint32_t in = dt->epoch, out = dt->epoch + 1;
    uint32_t *stamp = dt->stamp;
    cog_index *cn = dt->cn, *cvv = dt->cv;
    size_t nq = 0, nb = 0;
    cog_status st;
    if (s->queue_cap < 64 &&
        (st = cog_grow(ctx, (void **)&s->queue, &s->queue_cap, 64, sizeof(cog_index),
                       "Delaunay cavity")))
        return st;
    if (s->bface_cap < 64 &&
        (st = cog_grow(ctx, (void **)&s->bface, &s->bface_cap, 64, 3 * sizeof(cog_index),
                       "Delaunay cavity boundary")))
        return st;
    s->queue[nq++] = c0;
    stamp[c0] = in;
    cog_index ninf_removed = 0, ninf_added = 0;
    for (size_t qi = 0; qi < nq; qi++) {
        cog_index c = s->queue[qi];
        const cog_index *v = cvv + 3 * (size_t)c;
        if (infinite_at(v) >= 0)
            ninf_removed++;
        for (int j = 0; j < 3; j++) {
            cog_index link = cn[3 * (size_t)c + j];
            cog_index n = link / 3;
            if (stamp[n] == in)
                continue;
            if (stamp[n] != out) {
                if (in_conflict(dt, n, p, pv)) {
                    stamp[n] = in;
                    if (nq == s->queue_cap &&
                        (st = cog_grow(ctx, (void **)&s->queue, &s->queue_cap, nq + 1,
                                       sizeof(cog_index), "Delaunay cavity")))
                        return st;
                    s->queue[nq++] = n;
                    continue;
                }
                stamp[n] = out;
            }
            if (nb == s->bface_cap &&
                (st = cog_grow(ctx, (void **)&s->bface, &s->bface_cap, nb + 1,
                               3 * sizeof(cog_index), "Delaunay cavity boundary")))
                return st;
            cog_index *b = s->bface + 3 * nb++;
            b[0] = v[next3(j)];
            b[1] = v[prev3(j)];
            b[2] = link;
        }
    }

    if (nb > nq) {
        size_t need;
        if (!cog_add_size((size_t)dt->nslot, nb - nq, &need))
            return cog_fail(ctx, COG_ERR_LIMIT, "2D Delaunay triangulation: cell count overflows");
        if ((st = grow_cells(ctx, dt, need)))
            return st;
        stamp = dt->stamp;
        cn = dt->cn;
        cvv = dt->cv;
    }
    if ((st = next_gen(ctx, s, nb + 1)))
        return st;
    for (size_t i = 0; i < nb; i++) {
        const cog_index *b = s->bface + 3 * i;
        cog_index c = i < nq ? s->queue[i] : new_cell(dt);
        cog_index *v = cvv + 3 * (size_t)c;
        v[0] = b[0];
        v[1] = b[1];
        v[2] = pv;
        stamp[c] = 0;
        cog_index me = 3 * c;
        cn[me + 2] = b[2];
        cn[b[2]] = me + 2;
        hash_link(s, cn, b[1], me + 0);
        hash_link(s, cn, b[0], me + 1);
        bool inf = false;
        for (int k = 0; k < 2; k++) {
            if (b[k] >= 0)
                dt->vcell[b[k]] = c;
            else
                inf = true;
        }
        ninf_added += inf;
        dt->vcell[pv] = c;
    }
    for (size_t i = nb; i < nq; i++)
        free_cell(dt, s->queue[i]);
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
    if ((st = next_gen(ctx, &dt->s, 6)))
        return st;
    cog_index t0 = new_cell(dt);
    cog_index *v = dt->cv + 3 * (size_t)t0;
    v[0] = a;
    v[1] = b;
    v[2] = c;
    dt->stamp[t0] = 0;
    for (int j = 0; j < 3; j++) {
        cog_index e0 = dt->cv[3 * (size_t)t0 + next3(j)], e1 = dt->cv[3 * (size_t)t0 + prev3(j)];
        cog_index ic = new_cell(dt);
        cog_index *w = dt->cv + 3 * (size_t)ic;
        w[0] = e1;
        w[1] = e0;
        w[2] = COG_DT_INFINITE;
        dt->stamp[ic] = 0;
        cog_index me = 3 * ic;
        dt->cn[me + 2] = 3 * t0 + j;
        dt->cn[3 * t0 + j] = me + 2;
        hash_link(&dt->s, dt->cn, w[1], me + 0);
        hash_link(&dt->s, dt->cn, w[0], me + 1);
    }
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

cog_status cog_dt2_insert(cog_context *ctx, cog_dt2 *dt, size_t n, const double *xy,
                          const cog_index *hint, size_t *nduplicate)
{
    if (nduplicate)
        *nduplicate = 0;
    if (n == 0)
        return COG_OK;
    for (size_t i = 0; i < 2 * n; i++)
        if (!isfinite(xy[i]) || fabs(xy[i]) > 0x1p150)
            return cog_fail(ctx, COG_ERR_ARG,
                            "2D Delaunay triangulation: point %zu has coordinate %g, expected a "
                            "finite value below 2^150 in magnitude", i / 2, xy[i]);
    size_t first = (size_t)dt->nv;
    cog_status st = cog_dt2_reserve(ctx, dt, n);
    if (st)
        return st;
    memcpy(dt->xy + 2 * first, xy, 2 * n * sizeof(double));
    for (size_t i = 0; i < n; i++) {
        dt->vcell[first + i] = COG_NONE;
        dt->vdup[first + i] = (cog_index)(first + i);
    }
    cog_index *order = cog_alloc_array(ctx, n, sizeof(cog_index), false, "Delaunay insertion order", &st);
    if (!order)
        return st;
    if (hint) {
        for (size_t i = 0; i < n; i++)
            order[i] = (cog_index)(first + i);
    } else {
        if ((st = cog_dt_spatial_order(ctx, xy, 2, n, order))) {
            free(order);
            return st;
        }
        for (size_t i = 0; i < n; i++)
            order[i] += (cog_index)first;
    }
    cog_index dup0 = dt->nduplicate;
    size_t skip[3] = {n, n, n};
    if (dt->nlive == 0) {
        if ((st = find_first(ctx, dt, order, n, skip)) ||
            (st = make_first(ctx, dt, order[skip[0]], order[skip[1]], order[skip[2]]))) {
            free(order);
            return st;
        }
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
        if ((st = insert_point(ctx, dt, pv, finite_cell_of(dt, h)))) {
            free(order);
            return st;
        }
    }
    free(order);
    if (nduplicate)
        *nduplicate = (size_t)(dt->nduplicate - dup0);
    return COG_OK;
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
        memcpy(tri + 3 * (size_t)t, dt->cv + 3 * (size_t)c, 3 * sizeof(cog_index));
        t++;
    }
    if (neigh) {
        t = 0;
        for (cog_index c = 0; c < dt->nslot; c++) {
            if (map[c] == COG_NONE)
                continue;
            for (int j = 0; j < 3; j++)
                neigh[3 * (size_t)t + j] = map[dt->cn[3 * (size_t)c + j] / 3];
            t++;
        }
        free(map);
    }
    return COG_OK;
}
