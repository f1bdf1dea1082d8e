/*
 * delaunay3.c: incremental Delaunay tetrahedralization (Bowyer-Watson),
 * the Delaunay step of Schmelzer §7.3, and the spatial insertion order
 * shared with delaunay2.c.
 *
 * Each point is located by a visibility walk from a cell incident to a hint
 * vertex (the mesher's father node, or the previously inserted point of a
 * spatially sorted batch). The cavity of cells whose circumsphere contains
 * the point is grown breadth-first from the located cell with the perturbed
 * in-sphere test, so it is always connected and star-shaped from the point;
 * its boundary facets are re-coned to the point, and the new cells are
 * linked to each other through a small hash on the boundary edges.
 * An infinite cell conflicts with the point if the point lies strictly
 * beyond its hull facet; if the point lies in the facet's plane, it
 * conflicts exactly when the finite cell across that facet does, which
 * keeps hull facets and their neighbours consistent on exact ties.
 *
 * Each cell is one 32-byte record (4 vertices, 4 neighbour links) in a
 * 64-byte aligned array, so that the walk and the cavity search touch one
 * cache line per cell. The cavity marks live in the records too, as the
 * bitwise complement of a link (links are never negative): "in the cavity"
 * on link 0, "tested, not in conflict" on link 1. Cavity cells are
 * rewritten as new cells and the outer cells get their link to the cavity
 * replaced, so every mark is gone when the insertion ends, at no extra
 * memory traffic. Freed cells are reused through a free list threaded
 * through link 0. The insertion loop allocates nothing once the arrays have
 * grown.
 *
 * Speed comes from three more things. The outcome of an in-sphere test is
 * a coin toss for the branch predictor, so the cavity search writes the
 * queue and boundary entries unconditionally and lets the outcome advance
 * their counts; the new cells are linked through a hash at load 1/8 whose
 * probe loop has one branch. Large calls without hints work on internal
 * vertex numbers in insertion order (coordinates copied in that order),
 * restored to the user's numbers at the end, so that a cavity's vertices lie
 * close together in memory; the perturbation still follows the user's
 * numbers. Integer inputs use the predicates' lattice forms, exact in
 * plain doubles.
 */
#include "delaunay_private.h"
#include "predicates_private.h"
#include "util_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* Facet j of a cell: the other three vertices, ordered so that vertex j is
 * on their positive side. */
static const int facet3[4][3] = {{1, 3, 2}, {0, 2, 3}, {0, 3, 1}, {0, 1, 2}};

/* The facets other than facet i. */
static const int others3[4][3] = {{1, 2, 3}, {0, 2, 3}, {0, 1, 3}, {0, 1, 2}};

/* ------------------------------------------------------------------------ */
/* Scratch shared with delaunay2.c (declared there as extern helpers).        */

void cog_dt_scratch_free(cog_dt_scratch *s)
{
    free(s->queue);
    free(s->bface);
    free(s->hash);
    free(s->hused);
    memset(s, 0, sizeof *s);
}

cog_status cog_dt_hash_begin(cog_context *ctx, cog_dt_scratch *s, size_t entries)
{
    /* A load of at most 1/8: then almost every key finds its slot at the
     * first probe. */
    size_t need = 64;
    int bits = 6;
    while (need < 8 * entries) {
        need *= 2;
        bits++;
    }
    if (need > s->hcap) {
        cog_status st;
        free(s->hash);
        free(s->hused);
        s->hused = NULL;
        s->hcap = 0;
        if (!(s->hash = cog_alloc_array(ctx, need, sizeof *s->hash, false, "Delaunay linking hash", &st)) ||
            !(s->hused = cog_alloc_array(ctx, need, sizeof *s->hused, false, "Delaunay linking hash", &st)))
            return st;
        for (size_t i = 0; i < need; i++)
            s->hash[i].key = COG_DT_HASH_EMPTY;
        s->hcap = need;
    }
    /* Only the part this insertion needs, so that it stays in L1 after one
     * large cavity grew the table. */
    s->hmask = need - 1;
    s->hshift = 64 - bits;
    s->nhused = 0;
    return COG_OK;
}

cog_status cog_dt_grow_records(cog_context *ctx, void **p, size_t *cap, size_t used, size_t need,
                               size_t max, size_t rec, const char *what)
{
    if (need <= *cap)
        return COG_OK;
    if (need > max)
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: %zu cells exceed the index range", what, need);
    size_t ncap = *cap + *cap / 2;
    ncap = ncap < need ? need : ncap;
    ncap = ncap > max ? max : ncap;
    size_t bytes;
    if (!cog_mul_size(ncap, rec, &bytes) || bytes > SIZE_MAX - 64)
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: %zu cells overflow the address space", what, ncap);
    bytes = (bytes + 63) & ~(size_t)63;
    if (ctx && ctx->memory_limit && bytes > ctx->memory_limit)
        return cog_fail(ctx, COG_ERR_LIMIT,
                        "%s: needs %zu bytes, more than the memory cap of %zu bytes", what, bytes,
                        ctx->memory_limit);
    void *q = aligned_alloc(64, bytes);
    if (!q)
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate %zu bytes", what, bytes);
    cog_advise_huge(q, bytes);
    if (used)
        memcpy(q, *p, used * rec);
    free(*p);
    *p = q;
    *cap = ncap;
    return COG_OK;
}

/* ------------------------------------------------------------------------ */
/* Spatial order: Hilbert keys, LSD radix sort, multiscale rounds.           */

/* Bit i of v moved to bit 2i (spread2, v < 2^32) or 3i (spread3, v < 2^21). */
static inline uint64_t spread2(uint64_t v)
{
    v &= 0xffffffffull;
    v = (v | (v << 16)) & 0x0000ffff0000ffffull;
    v = (v | (v << 8)) & 0x00ff00ff00ff00ffull;
    v = (v | (v << 4)) & 0x0f0f0f0f0f0f0f0full;
    v = (v | (v << 2)) & 0x3333333333333333ull;
    v = (v | (v << 1)) & 0x5555555555555555ull;
    return v;
}

static inline uint64_t spread3(uint64_t v)
{
    v &= 0x1fffffull;
    v = (v | (v << 32)) & 0x1f00000000ffffull;
    v = (v | (v << 16)) & 0x1f0000ff0000ffull;
    v = (v | (v << 8)) & 0x100f00f00f00f00full;
    v = (v | (v << 4)) & 0x10c30c30c30c30c3ull;
    v = (v | (v << 2)) & 0x1249249249249249ull;
    return v;
}

static uint64_t hilbert_key(uint32_t *x, int dim, int bits)
{
    uint32_t m = 1u << (bits - 1);
    /* Skilling's transform of the axes into the transposed Hilbert index. */
    for (uint32_t q = m; q > 1; q >>= 1) {
        uint32_t p = q - 1;
        for (int i = 0; i < dim; i++) {
            /* Invert the low bits of x[0] if bit q of x[i] is set, else
             * exchange them with those of x[i]; without a branch, whose
             * outcome is a coin toss. */
            uint32_t set = 0u - ((x[i] & q) != 0);
            x[0] ^= p & set;
            uint32_t t = (x[0] ^ x[i]) & p & ~set;
            x[0] ^= t;
            x[i] ^= t;
        }
    }
    for (int i = 1; i < dim; i++)
        x[i] ^= x[i - 1];
    uint32_t t = 0;
    for (uint32_t q = m; q > 1; q >>= 1)
        if (x[dim - 1] & q)
            t ^= q - 1;
    for (int i = 0; i < dim; i++)
        x[i] ^= t;
    /* Interleave the bits, x[0] most significant in each group. */
    if (dim == 3)
        return (spread3(x[0]) << 2) | (spread3(x[1]) << 1) | spread3(x[2]);
    return (spread2(x[0]) << 1) | spread2(x[1]);
}

/* Sorts order[0..n) by keys[order[i]], using kb/kt (n keys) and ot (n). */
static void radix_sort(const uint64_t *keys, cog_index *order, size_t n, uint64_t *kb,
                       uint64_t *kt, cog_index *ot, int keybits)
{
    if (n < 2)
        return;
    if (n <= 32) {
        for (size_t i = 1; i < n; i++) {
            cog_index o = order[i];
            uint64_t k = keys[o];
            size_t j = i;
            while (j > 0 && keys[order[j - 1]] > k) {
                order[j] = order[j - 1];
                j--;
            }
            order[j] = o;
        }
        return;
    }
    for (size_t i = 0; i < n; i++)
        kb[i] = keys[order[i]];
    uint64_t *ka = kb, *kc = kt;
    cog_index *oa = order, *oc = ot;
    for (int shift = 0; shift < keybits; shift += 8) {
        size_t count[256] = {0};
        for (size_t i = 0; i < n; i++)
            count[(ka[i] >> shift) & 255u]++;
        if (count[(ka[0] >> shift) & 255u] == n)
            continue;
        size_t pos = 0;
        for (int d = 0; d < 256; d++) {
            size_t c = count[d];
            count[d] = pos;
            pos += c;
        }
        for (size_t i = 0; i < n; i++) {
            size_t d = (ka[i] >> shift) & 255u;
            size_t w = count[d]++;
            kc[w] = ka[i];
            oc[w] = oa[i];
        }
        uint64_t *tk = ka;
        ka = kc;
        kc = tk;
        cog_index *to = oa;
        oa = oc;
        oc = to;
    }
    if (oa != order)
        memcpy(order, oa, n * sizeof *order);
}

/* A hash of a point's coordinates (-0.0 taken as 0.0), so that equal
 * points get equal values. */
static uint64_t point_hash(const double *p, int dim)
{
    uint64_t h = 0x243f6a8885a308d3ull;
    for (int k = 0; k < dim; k++) {
        double x = p[k] + 0.0;
        uint64_t b;
        memcpy(&b, &x, sizeof b);
        h ^= b;
        h *= 0xff51afd7ed558ccdull;
        h ^= h >> 33;
    }
    h *= 0xc4ceb9fe1a85ec53ull;
    h ^= h >> 29;
    return h;
}

cog_status cog_dt_spatial_order(cog_context *ctx, const double *pts, int dim, size_t n,
                                cog_index *order)
{
    if (n == 0)
        return COG_OK;
    /* Enough resolution for a few cells per point (finer only costs key
     * bits, Hilbert steps and radix passes): 2^(dim*bits) >= 8n. */
    int bits = 2;
    while (bits < (dim == 3 ? 16 : 24) && ((size_t)1 << (dim * bits)) < 8 * n)
        bits++;
    double lo[3] = {INFINITY, INFINITY, INFINITY}, hi[3] = {-INFINITY, -INFINITY, -INFINITY};
    for (size_t i = 0; i < n; i++)
        for (int k = 0; k < dim; k++) {
            double x = pts[(size_t)dim * i + k];
            lo[k] = x < lo[k] ? x : lo[k];
            hi[k] = x > hi[k] ? x : hi[k];
        }
    double ext = 0.0;
    for (int k = 0; k < dim; k++)
        ext = hi[k] - lo[k] > ext ? hi[k] - lo[k] : ext;
    double scale = ext > 0.0 ? ((double)(1u << bits) - 1.0) / ext : 0.0;

    cog_status st;
    uint64_t *keys = cog_alloc_array(ctx, n, 3 * sizeof(uint64_t), false, "spatial sort keys", &st);
    if (!keys)
        return st;
    cog_index *ot = cog_alloc_array(ctx, n, sizeof(cog_index), false, "spatial sort order", &st);
    if (!ot) {
        free(keys);
        return st;
    }
    /* Biased randomized insertion order: a point falls into the last round
     * with probability 3/4, the one before with 3/16, and so on; the rounds
     * go from the smallest, each along the Hilbert curve. The round is drawn
     * from the point's coordinates, not its index, so that equal points end
     * up next to each other in index order (the sort is stable): the first
     * copy of a point always represents it. */
    const int round_bits = 4, max_round = (1 << round_bits) - 1;
    for (size_t i = 0; i < n; i++) {
        const double *p = pts + (size_t)dim * i;
        uint32_t q[3] = {0, 0, 0};
        for (int k = 0; k < dim; k++) {
            double t = (p[k] - lo[k]) * scale;
            q[k] = t > 0.0 ? (uint32_t)t : 0u;
        }
        uint64_t h = point_hash(p, dim);
        int zeros = h ? __builtin_clzll(h) / 2 : 32;
        /* Below 1024 points a single round is cheaper than the walks it saves. */
        int round = n < 1024 ? max_round : max_round - (zeros < max_round ? zeros : max_round);
        keys[i] = ((uint64_t)round << (bits * dim)) | hilbert_key(q, dim, bits);
    }
    for (size_t i = 0; i < n; i++)
        order[i] = (cog_index)i;
    radix_sort(keys, order, n, keys + n, keys + 2 * n, ot, bits * dim + round_bits);
    free(ot);
    free(keys);
    return COG_OK;
}

/* ------------------------------------------------------------------------ */
/* Storage.                                                                 */

#define REC(dt, c) ((dt)->cell + 8 * (size_t)(c))

cog_status cog_dt3_create(cog_context *ctx, cog_dt3 **out)
{
    cog_status st;
    *out = NULL;
    cog_dt3 *dt = cog_alloc_array(ctx, 1, sizeof *dt, true, "3D Delaunay triangulation", &st);
    if (!dt)
        return st;
    dt->free_head = COG_NONE;
    dt->last = COG_NONE;
    dt->integral = true;
    dt->rng = 0x2545f4914f6cdd1dull;
    *out = dt;
    return COG_OK;
}

void cog_dt3_destroy(cog_dt3 *dt)
{
    if (!dt)
        return;
    free(dt->xyz);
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

static cog_status grow_vertices(cog_context *ctx, cog_dt3 *dt, size_t need)
{
    if (need <= dt->vcap)
        return COG_OK;
    if (need > (size_t)COG_INDEX_MAX)
        return cog_fail(ctx, COG_ERR_LIMIT,
                        "3D Delaunay triangulation: %zu vertices exceed the index range of %d",
                        need, (int)COG_INDEX_MAX);
    size_t cap = dt->vcap + dt->vcap / 2;
    cap = cap < need ? need : cap;
    cap = cap > (size_t)COG_INDEX_MAX ? (size_t)COG_INDEX_MAX : cap;
    cog_status st;
    if ((st = resize(ctx, (void **)&dt->xyz, cap, 3 * sizeof(double), "Delaunay vertex coordinates")) ||
        (st = resize(ctx, (void **)&dt->vcell, cap, sizeof(cog_index), "Delaunay vertex cells")) ||
        (st = resize(ctx, (void **)&dt->vdup, cap, sizeof(cog_index), "Delaunay vertex duplicates")))
        return st;
    dt->vcap = cap;
    return COG_OK;
}

static cog_status grow_cells(cog_context *ctx, cog_dt3 *dt, size_t need)
{
    return cog_dt_grow_records(ctx, (void **)&dt->cell, &dt->ccap, (size_t)dt->nslot, need,
                               (size_t)COG_INDEX_MAX / 4, 8 * sizeof(cog_index),
                               "3D Delaunay triangulation");
}

cog_status cog_dt3_reserve(cog_context *ctx, cog_dt3 *dt, size_t n)
{
    size_t nv, nc;
    if (!cog_add_size((size_t)dt->nv, n, &nv) || !cog_mul_size(n, 7, &nc) ||
        !cog_add_size(nc, (size_t)dt->nslot + 64, &nc))
        return cog_fail(ctx, COG_ERR_LIMIT, "3D Delaunay triangulation: %zu points overflow", n);
    cog_status st = grow_vertices(ctx, dt, nv);
    if (st)
        return st;
    return grow_cells(ctx, dt, nc);
}

static inline cog_index new_cell(cog_dt3 *dt)
{
    cog_index c = dt->free_head;
    if (c != COG_NONE) {
        dt->free_head = REC(dt, c)[4];
        return c;
    }
    return dt->nslot++;
}

static inline void free_cell(cog_dt3 *dt, cog_index c)
{
    cog_index *r = REC(dt, c);
    r[0] = r[1] = r[2] = r[3] = COG_NONE;
    r[4] = dt->free_head;
    r[5] = r[6] = r[7] = COG_NONE;
    dt->free_head = c;
}

/* Linking the new cells: each edge of the cavity boundary is shared by
 * exactly two new cells, so a first pass files every facet link under its
 * edge, and a second pass over the filled slots links the two links found
 * there and empties the slot again. No branch depends on which of the two
 * comes first, and those branches are the unpredictable ones. */
static inline void hash_file(cog_dt_scratch *s, uint64_t key, cog_index me)
{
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

/* Links the pairs filed since the last call; link 4*c + j is stored at
 * 8*c + 4 + j. */
static inline void hash_link_all(cog_dt_scratch *s, cog_index *cell)
{
    cog_dt_hslot *t = s->hash;
    for (size_t i = 0; i < s->nhused; i++) {
        cog_dt_hslot *e = t + s->hused[i];
        cog_index a = e->val[0], b = e->val[1];
        cell[2 * (size_t)a - (size_t)(a & 3) + 4] = b;
        cell[2 * (size_t)b - (size_t)(b & 3) + 4] = a;
        e->key = COG_DT_HASH_EMPTY;
    }
    s->nhused = 0;
}

/* The unordered pair {a, b}, without a branch on which is smaller. */
static inline uint64_t edge_key(cog_index a, cog_index b)
{
    uint64_t x = (uint32_t)a, y = (uint32_t)b;
    uint64_t m = (x ^ y) & (0 - (uint64_t)(x > y));
    return ((x ^ m) << 32) | (y ^ m);
}

/* The storage slot of link 4*c + j. */
static inline cog_index *link_slot(cog_dt3 *dt, cog_index link)
{
    return dt->cell + 8 * (size_t)(link >> 2) + 4 + (link & 3);
}

/* ------------------------------------------------------------------------ */
/* Predicates on cells.                                                     */

static inline const double *P(const cog_dt3 *dt, cog_index v)
{
    return dt->xyz + 3 * (size_t)v;
}

static inline bool rec_finite(const cog_index *r)
{
    return (r[0] | r[1] | r[2] | r[3]) >= 0;
}

/* The user's number of vertex v: the perturbation must follow the
 * numbering, not the insertion order. */
static inline cog_index uid(const cog_dt3 *dt, cog_index v)
{
    return dt->imap && v >= dt->ifirst ? dt->ifirst + dt->imap[v - dt->ifirst] : v;
}

/* Inlined into the cavity search, where the call overhead was a tenth of
 * the test. */
__attribute__((always_inline)) static inline int insphere_rec(const cog_dt3 *dt,
                                                               const cog_index *r,
                                                               const double *p, cog_index pv)
{
    const double *a = P(dt, r[0]), *b = P(dt, r[1]), *c = P(dt, r[2]), *d = P(dt, r[3]);
    int s = dt->integral ? cog_insphere_lattice(a, b, c, d, p) : cog_insphere_inline(a, b, c, d, p);
    if (s != 0)
        return s;
    return cog_insphere_sos_tie(a, b, c, d, p, uid(dt, r[0]), uid(dt, r[1]), uid(dt, r[2]),
                                uid(dt, r[3]), uid(dt, pv));
}

/* Whether cell record r (not marked) conflicts with point p of index pv. */
static inline bool in_conflict(const cog_dt3 *dt, const cog_index *r, const double *p, cog_index pv)
{
    if (rec_finite(r))
        return insphere_rec(dt, r, p, pv) > 0;
    int k = r[0] == COG_DT_INFINITE ? 0 : r[1] == COG_DT_INFINITE ? 1 : r[2] == COG_DT_INFINITE ? 2 : 3;
    const double *q[4];
    for (int i = 0; i < 4; i++)
        q[i] = i == k ? p : P(dt, r[i]);
    int o = dt->integral ? cog_orient3d_lattice(q[0], q[1], q[2], q[3])
                         : cog_orient3d_inline(q[0], q[1], q[2], q[3]);
    if (o != 0)
        return o > 0;
    return insphere_rec(dt, REC(dt, r[4 + k] >> 2), p, pv) > 0;
}

/* A finite cell incident to live vertex v. */
static cog_index finite_cell_of(const cog_dt3 *dt, cog_index v)
{
    cog_index c = dt->vcell[v];
    const cog_index *r = REC(dt, c);
    for (int i = 0; i < 4; i++)
        if (r[i] == COG_DT_INFINITE)
            return r[4 + i] >> 2;
    return c;
}

cog_index cog_dt3_vertex_cell(const cog_dt3 *dt, cog_index v)
{
    if (v < 0 || v >= dt->nv)
        return COG_NONE;
    v = dt->vdup[v];
    if (dt->vcell[v] == COG_NONE)
        return COG_NONE;
    return finite_cell_of(dt, v);
}

/* Visibility walk from finite cell c: returns a finite cell whose closure
 * holds p, or an infinite cell whose hull facet p lies strictly beyond.
 * The facets are tried from a random one on, so that the walk cannot
 * cycle; the facet the walk came through is skipped (p is on its inner
 * side). */
static cog_index locate(cog_dt3 *dt, const double *p, cog_index c)
{
    cog_index prev = COG_NONE;
    uint64_t rng = dt->rng;
    const bool integral = dt->integral;
    for (;;) {
        const cog_index *r = REC(dt, c);
        if (!rec_finite(r))
            break;
        const double *q[4] = {P(dt, r[0]), P(dt, r[1]), P(dt, r[2]), P(dt, r[3])};
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        unsigned j0 = (unsigned)(rng >> 40);
        cog_index next = COG_NONE;
        for (unsigned t = 0; t < 4; t++) {
            unsigned j = (j0 + t) & 3u;
            cog_index n = r[4 + j] >> 2;
            if (n == prev)
                continue;
            const int *f = facet3[j];
            int o = integral ? cog_orient3d_lattice(q[f[0]], q[f[1]], q[f[2]], p)
                             : cog_orient3d_inline(q[f[0]], q[f[1]], q[f[2]], p);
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

/* ------------------------------------------------------------------------ */
/* Insertion.                                                               */

/* One facet j of cavity cell r, whose neighbour link is `link`: the
 * neighbour joins the cavity (queue), or the facet joins the boundary
 * (bface). The queue and boundary have room for one more entry each. */
__attribute__((always_inline)) static inline void visit(const cog_dt3 *dt, cog_dt_scratch *s,
                                                        const cog_index *r, int j, cog_index link,
                                                        const double *p, cog_index pv, size_t *nq,
                                                        size_t *nb)
{
    cog_index *rn = dt->cell + 8 * (size_t)(link >> 2);
    int in = rn[4] < 0, out = rn[5] < 0;
    int conf = (in | out) ? 0 : in_conflict(dt, rn, p, pv);
    rn[4] ^= -conf;
    rn[5] ^= -!(conf | out | in);
    s->queue[*nq] = link;
    *nq += (size_t)conf;
    cog_index *b = s->bface + 4 * *nb;
    const int *f = facet3[j];
    b[0] = r[f[0]];
    b[1] = r[f[1]];
    b[2] = r[f[2]];
    b[3] = link;
    *nb += (size_t)!(conf | in);
}

static cog_status insert_point(cog_context *ctx, cog_dt3 *dt, cog_index pv, cog_index start)
{
    const double *p = P(dt, pv);
    cog_index c0 = locate(dt, p, start);
    {
        const cog_index *v0 = REC(dt, c0);
        for (int i = 0; i < 4; i++) {
            if (v0[i] < 0)
                continue;
            const double *q = P(dt, v0[i]);
            if (q[0] == p[0] && q[1] == p[1] && q[2] == p[2]) {
                dt->vdup[pv] = v0[i];
                dt->vcell[pv] = COG_NONE;
                dt->nduplicate++;
                return COG_OK;
            }
        }
    }

    cog_dt_scratch *s = &dt->s;
    cog_index *cell = dt->cell;
    cog_status st;
    /* Marks: an in-cavity cell has link 0 complemented, a cell tested and
     * found outside has link 1 complemented (see the file comment). The
     * queue holds, for each cavity cell, the link through which it was
     * entered, so that the facet back to its parent (known to be interior)
     * is not looked at again. Every decision that depends on
     * the geometry is kept out of the branches: the queue and the boundary
     * list are written unconditionally and their counts advanced by the
     * outcome, which the processor cannot predict. */
    size_t nq = 0, nb = 0;
    if (s->queue_cap < 64 &&
        (st = cog_grow(ctx, (void **)&s->queue, &s->queue_cap, 64, sizeof(cog_index),
                       "Delaunay cavity")))
        return st;
    if (s->bface_cap < 64 &&
        (st = cog_grow(ctx, (void **)&s->bface, &s->bface_cap, 64, 4 * sizeof(cog_index),
                       "Delaunay cavity boundary")))
        return st;
    /* The first cell's facet 0 is looked at here; the loop then takes its
     * other three as if it had been entered through facet 0. */
    visit(dt, s, cell + 8 * (size_t)c0, 0, cell[8 * (size_t)c0 + 4], p, pv, &nq, &nb);
    memmove(s->queue + 1, s->queue, nq * sizeof *s->queue);
    nq++;
    s->queue[0] = 4 * c0;
    cell[8 * (size_t)c0 + 4] = ~cell[8 * (size_t)c0 + 4];
    cog_index ninf_removed = 0;
    for (size_t qi = 0; qi < nq; qi++) {
        if (nq + 3 > s->queue_cap &&
            (st = cog_grow(ctx, (void **)&s->queue, &s->queue_cap, nq + 3, sizeof(cog_index),
                           "Delaunay cavity")))
            return st;
        if (nb + 3 > s->bface_cap &&
            (st = cog_grow(ctx, (void **)&s->bface, &s->bface_cap, nb + 3, 4 * sizeof(cog_index),
                           "Delaunay cavity boundary")))
            return st;
        cog_index entry = s->queue[qi];
        const cog_index *r = cell + 8 * (size_t)(entry >> 2);
        cog_index links[4] = {~r[4], r[5], r[6], r[7]};
        const int *o = others3[entry & 3];
        for (int t = 0; t < 3; t++)
            __builtin_prefetch(cell + 8 * (size_t)(links[o[t]] >> 2));
        ninf_removed += !rec_finite(r);
        visit(dt, s, r, o[0], links[o[0]], p, pv, &nq, &nb);
        visit(dt, s, r, o[1], links[o[1]], p, pv, &nq, &nb);
        visit(dt, s, r, o[2], links[o[2]], p, pv, &nq, &nb);
    }

    /* Room for the new cells beyond the recycled ones, and for the hash. */
    if (nb > nq) {
        size_t need;
        if (!cog_add_size((size_t)dt->nslot, nb - nq, &need))
            return cog_fail(ctx, COG_ERR_LIMIT, "3D Delaunay triangulation: cell count overflows");
        if ((st = grow_cells(ctx, dt, need)))
            return st;
        cell = dt->cell;
    }
    if ((st = cog_dt_hash_begin(ctx, s, 3 * nb / 2 + 1)))
        return st;
    if (nb > s->queue_cap && (st = cog_grow(ctx, (void **)&s->queue, &s->queue_cap, nb,
                                            sizeof(cog_index), "Delaunay cavity")))
        return st;

    cog_index ninf_added = 0;
    /* New cell i goes into the i-th cavity cell, or a fresh slot beyond;
     * the queue then lists the new cells. */
    cog_index *queue = s->queue;
    size_t nreuse = nq < nb ? nq : nb;
    for (size_t i = 0; i < nreuse; i++)
        queue[i] >>= 2;
    for (size_t i = nreuse; i < nb; i++)
        queue[i] = new_cell(dt);
    cog_index *vcell = dt->vcell;
    for (size_t i = 0; i < nb; i++) {
        const cog_index *b = s->bface + 4 * i;
        cog_index c = queue[i];
        cog_index *r = cell + 8 * (size_t)c;
        r[0] = b[0];
        r[1] = b[1];
        r[2] = b[2];
        r[3] = pv;
        cog_index me = 4 * c;
        r[7] = b[3];
        cog_index *ro = cell + 8 * (size_t)(b[3] >> 2);
        ro[5] ^= ro[5] >> 31;
        ro[4 + (b[3] & 3)] = me + 3;
        hash_file(s, edge_key(b[1], b[2]), me + 0);
        hash_file(s, edge_key(b[2], b[0]), me + 1);
        hash_file(s, edge_key(b[0], b[1]), me + 2);
        for (int k = 0; k < 3; k++)
            if (b[k] >= 0)
                vcell[b[k]] = c;
        ninf_added += (b[0] | b[1] | b[2]) < 0;
    }
    hash_link_all(s, cell);
    vcell[pv] = queue[0];
    for (size_t i = nb; i < nq; i++)
        free_cell(dt, queue[i] >> 2);
    dt->nlive += (cog_index)nb - (cog_index)nq;
    dt->ninf += ninf_added - ninf_removed;
    dt->last = pv;
    return COG_OK;
}

/* The first tetrahedron and its four infinite neighbours. */
static cog_status make_first(cog_context *ctx, cog_dt3 *dt, cog_index a, cog_index b, cog_index c,
                             cog_index d)
{
    if (cog_orient3d(P(dt, a), P(dt, b), P(dt, c), P(dt, d)) < 0) {
        cog_index t = c;
        c = d;
        d = t;
    }
    cog_status st = grow_cells(ctx, dt, 5);
    if (st)
        return st;
    if ((st = cog_dt_hash_begin(ctx, &dt->s, 8)))
        return st;
    cog_index t0 = new_cell(dt);
    cog_index *v = REC(dt, t0);
    v[0] = a;
    v[1] = b;
    v[2] = c;
    v[3] = d;
    for (int j = 0; j < 4; j++) {
        const int *f = facet3[j];
        const cog_index *tv = REC(dt, t0);
        cog_index fv[3] = {tv[f[0]], tv[f[1]], tv[f[2]]};
        cog_index ic = new_cell(dt);
        cog_index *w = REC(dt, ic);
        /* The finite vertex lies on the positive side of fv: reverse it so
         * that the infinite vertex is on the positive side. */
        w[0] = fv[0];
        w[1] = fv[2];
        w[2] = fv[1];
        w[3] = COG_DT_INFINITE;
        cog_index me = 4 * ic;
        w[7] = 4 * t0 + j;
        *link_slot(dt, 4 * t0 + j) = me + 3;
        hash_file(&dt->s, edge_key(w[1], w[2]), me + 0);
        hash_file(&dt->s, edge_key(w[2], w[0]), me + 1);
        hash_file(&dt->s, edge_key(w[0], w[1]), me + 2);
    }
    hash_link_all(&dt->s, dt->cell);
    dt->vcell[a] = dt->vcell[b] = dt->vcell[c] = dt->vcell[d] = t0;
    dt->nlive = 5;
    dt->ninf = 4;
    dt->last = d;
    return COG_OK;
}
static bool same_point(const double *p, const double *q)
{
    return p[0] == q[0] && p[1] == q[1] && p[2] == q[2];
}

static bool collinear3(const double *a, const double *b, const double *c)
{
    double ax[2] = {a[0], a[1]}, bx[2] = {b[0], b[1]}, cx[2] = {c[0], c[1]};
    double ay[2] = {a[1], a[2]}, by[2] = {b[1], b[2]}, cy[2] = {c[1], c[2]};
    double az[2] = {a[2], a[0]}, bz[2] = {b[2], b[0]}, cz[2] = {c[2], c[0]};
    return cog_orient2d(ax, bx, cx) == 0 && cog_orient2d(ay, by, cy) == 0 &&
           cog_orient2d(az, bz, cz) == 0;
}

/* Finds four affinely independent points among the new vertices, in the
 * order given; returns their positions in order[] or reports why not. */
static cog_status find_first(cog_context *ctx, const cog_dt3 *dt, const cog_index *order, size_t n,
                             size_t pos[4])
{
    size_t i = 0;
    pos[0] = 0;
    for (i = 1; i < n && same_point(P(dt, order[0]), P(dt, order[i])); i++)
        ;
    if (i == n)
        return cog_fail(ctx, COG_ERR_ARG,
                        "3D Delaunay triangulation: needs 4 points not in one plane, but all %zu "
                        "points coincide", n);
    pos[1] = i;
    const double *a = P(dt, order[0]), *b = P(dt, order[i]);
    for (i = i + 1; i < n && collinear3(a, b, P(dt, order[i])); i++)
        ;
    if (i == n)
        return cog_fail(ctx, COG_ERR_ARG,
                        "3D Delaunay triangulation: needs 4 points not in one plane, but the %zu "
                        "points are all collinear", n);
    pos[2] = i;
    const double *c = P(dt, order[i]);
    for (i = i + 1; i < n && cog_orient3d(a, b, c, P(dt, order[i])) == 0; i++)
        ;
    if (i == n)
        return cog_fail(ctx, COG_ERR_ARG,
                        "3D Delaunay triangulation: needs 4 points not in one plane, but the %zu "
                        "points are all coplanar", n);
    pos[3] = i;
    return COG_OK;
}

/* Large calls without hints are inserted under internal numbers in
 * insertion order: the call's points are stored in the spatial order, so
 * that the coordinates and vertex arrays that a cavity touches lie close
 * together in memory instead of all over the input's order. At the end
 * the cells, vertex maps and coordinates are put back in the user's
 * numbering, a pass over all slots: hence only for calls that are not
 * small against the triangulation. */
static bool renumber_call(const cog_dt3 *dt, size_t n, const cog_index *hint)
{
    return !hint && n >= 256 && (size_t)dt->nslot / 64 <= n;
}

/* Back to the user's numbering after a renumbered call of n points that
 * started at vertex `first`; tmp has room for n entries. */
static void restore_numbering(cog_dt3 *dt, size_t first, size_t n, const double *xyz,
                              const cog_index *map, cog_index *tmp)
{
    cog_index f = (cog_index)first;
    for (size_t c = 0; c < (size_t)dt->nslot; c++) {
        cog_index *r = dt->cell + 8 * c;
        for (int j = 0; j < 4; j++)
            if (r[j] >= f)
                r[j] = f + map[r[j] - f];
    }
    memcpy(dt->xyz + 3 * first, xyz, 3 * n * sizeof(double));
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

cog_status cog_dt3_insert(cog_context *ctx, cog_dt3 *dt, size_t n, const double *xyz,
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
    for (size_t i = 0; i < 3 * n; i++) {
        double x = xyz[i], a = fabs(x);
        int in = a <= 0x1p150;
        ok &= in;
        double y = a < 0x1p51 ? x : 0.5;
        whole &= y == (double)(int64_t)y;
    }
    if (!ok)
        for (size_t i = 0; i < 3 * n; i++)
            if (!(fabs(xyz[i]) <= 0x1p150))
                return cog_fail(ctx, COG_ERR_ARG,
                                "3D Delaunay triangulation: point %zu has coordinate %g, expected "
                                "a finite value below 2^150 in magnitude", i / 3, xyz[i]);
    size_t first = (size_t)dt->nv;
    cog_status st = cog_dt3_reserve(ctx, dt, n);
    if (st)
        return st;
    bool integral = dt->integral && whole;
    bool renumber = renumber_call(dt, n, hint);
    /* order[i]: the vertex inserted i-th (internal numbers if renumbered);
     * map[i]: the call's point behind internal vertex first + i. */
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
        if ((st = cog_dt_spatial_order(ctx, xyz, 3, n, sorted))) {
            free(map);
            free(order);
            return st;
        }
        for (size_t i = 0; i < n; i++)
            order[i] = (cog_index)first + (map ? (cog_index)i : sorted[i]);
    }
    double *dst = dt->xyz + 3 * first;
    if (map) {
        /* A gather from the input's order: fetch ahead. */
        for (size_t i = 0; i < n; i++) {
            if (i + 16 < n)
                __builtin_prefetch(xyz + 3 * (size_t)map[i + 16]);
            memcpy(dst + 3 * i, xyz + 3 * (size_t)map[i], 3 * sizeof(double));
        }
        dt->imap = map;
        dt->ifirst = (cog_index)first;
    } else {
        memcpy(dst, xyz, 3 * n * sizeof(double));
    }
    for (size_t i = 0; i < n; i++) {
        dt->vcell[first + i] = COG_NONE;
        dt->vdup[first + i] = (cog_index)(first + i);
    }
    cog_index dup0 = dt->nduplicate;
    dt->integral = integral;
    size_t skip[4] = {n, n, n, n};
    if (dt->nlive == 0) {
        if ((st = find_first(ctx, dt, order, n, skip)) ||
            (st = make_first(ctx, dt, order[skip[0]], order[skip[1]], order[skip[2]],
                             order[skip[3]])))
            goto done;
    }
    dt->nv = (cog_index)(first + n);
    for (size_t i = 0; i < n; i++) {
        if (i == skip[0] || i == skip[1] || i == skip[2] || i == skip[3])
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
            restore_numbering(dt, first, n, xyz, map, order);
        dt->imap = NULL;
    }
    free(map);
    free(order);
    return st;
}

cog_index cog_dt3_ntet(const cog_dt3 *dt)
{
    return dt->nlive - dt->ninf;
}

cog_status cog_dt3_export(cog_context *ctx, const cog_dt3 *dt, cog_index *tet, cog_index *neigh)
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
        if (!cog_dt3_cell_finite(dt, c)) {
            if (map)
                map[c] = COG_NONE;
            continue;
        }
        if (map)
            map[c] = t;
        memcpy(tet + 4 * (size_t)t, REC(dt, c), 4 * sizeof(cog_index));
        t++;
    }
    if (neigh) {
        t = 0;
        for (cog_index c = 0; c < dt->nslot; c++) {
            if (map[c] == COG_NONE)
                continue;
            for (int j = 0; j < 4; j++)
                neigh[4 * (size_t)t + j] = map[REC(dt, c)[4 + j] >> 2];
            t++;
        }
        free(map);
    }
    return COG_OK;
}
