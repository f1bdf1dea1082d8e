/*
 * refine.c: the anisotropic octree refinement of Schmelzer §7.1.
 *
 * Cells live on an integer lattice and are split in one axis at a time, so
 * it is edges that are refined: a cell next to a horizontal layer boundary
 * becomes fine in z and stays coarse in x and y. The criteria, evaluated per
 * leaf from its corner nodes and the geometry's "labels in box" query:
 *   - size: no edge longer than h(x) (global, per label, and a size field:
 *     the field's lower bound over the cell, size_field.c);
 *   - interface (anisotropic): an edge whose ends lie in different regions
 *     is split across its own direction until it is as short as the
 *     interface size there; with the isotropic switch every direction of a
 *     cell whose box holds more than one label is;
 *   - approximation distance: with one, such a cell is split only where
 *     that would move the mesh's boundary by more than the distance (the
 *     sagitta of the boundary in the cell's faces, measured with the
 *     geometry's face calls), so flat and gently curved interfaces keep
 *     coarse cells;
 *   - topology guard: a cell holding voxels of a label found at none of its
 *     corners is split, so that no component and no layer at least one
 *     voxel thick falls between nodes (the weakness of §4.1). Labels whose
 *     voxels merely neighbour the cell do not count: along a horizontal
 *     layer they would refine x and y to the voxel size for nothing, which
 *     is exactly what anisotropic refinement saves;
 *   - an optional maximal aspect ratio;
 *   - none but the aspect ratio in a cell deep inside a label that is not
 *     meshed (all its corners and every voxel it sees of that label):
 *     such cells stay roots unless the regularization splits them, and
 *     are marked deep for the background trimming (trim.c).
 * Regularization: edges in the same direction of face-neighbouring cells
 * differ by at most one level; a violation found from the finer side splits
 * the coarser cell. Every new leaf is evaluated once: O(leaves * depth).
 */
#include "mesher_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

/* ---- key map ------------------------------------------------------------ */

static size_t key_slot(uint64_t k, size_t mask)
{
    k ^= k >> 33;
    k *= 0xff51afd7ed558ccdULL;
    k ^= k >> 33;
    k *= 0xc4ceb9fe1a85ec53ULL;
    k ^= k >> 33;
    return (size_t)k & mask;
}

static cog_status keymap_rehash(cog_context *ctx, cog_keymap *m, size_t ncap)
{
    cog_status st;
    uint64_t *key = cog_alloc_array(ctx, ncap, sizeof *key, false, "node map", &st);
    if (!key)
        return st;
    cog_index *val = cog_alloc_array(ctx, ncap, sizeof *val, false, "node map", &st);
    if (!val) {
        free(key);
        return st;
    }
    for (size_t i = 0; i < ncap; i++)
        val[i] = COG_NONE;
    size_t mask = ncap - 1;
    for (size_t i = 0; i < m->cap; i++) {
        if (m->val[i] == COG_NONE)
            continue;
        size_t j = key_slot(m->key[i], mask);
        while (val[j] != COG_NONE)
            j = (j + 1) & mask;
        key[j] = m->key[i];
        val[j] = m->val[i];
    }
    free(m->key);
    free(m->val);
    m->key = key;
    m->val = val;
    m->cap = ncap;
    return COG_OK;
}

cog_index cog_keymap_get(const cog_keymap *m, uint64_t k)
{
    if (!m->cap)
        return COG_NONE;
    size_t mask = m->cap - 1;
    for (size_t j = key_slot(k, mask); m->val[j] != COG_NONE; j = (j + 1) & mask)
        if (m->key[j] == k)
            return m->val[j];
    return COG_NONE;
}

cog_status cog_keymap_put(cog_context *ctx, cog_keymap *m, uint64_t k, cog_index v, cog_index *out)
{
    if (2 * (m->count + 1) > m->cap) {
        cog_status st = keymap_rehash(ctx, m, m->cap ? 2 * m->cap : 64);
        if (st != COG_OK)
            return st;
    }
    size_t mask = m->cap - 1;
    size_t j = key_slot(k, mask);
    for (; m->val[j] != COG_NONE; j = (j + 1) & mask) {
        if (m->key[j] == k) {
            *out = m->val[j];
            return COG_OK;
        }
    }
    m->key[j] = k;
    m->val[j] = v;
    m->count++;
    *out = v;
    return COG_OK;
}

void cog_keymap_free(cog_keymap *m)
{
    free(m->key);
    free(m->val);
    memset(m, 0, sizeof *m);
}

/* ---- lattice and nodes --------------------------------------------------- */

/* Lattice units per voxel of the finest resolution: interface sizes are
 * met to within a quarter of a voxel in every axis. Four keeps the voxel
 * lattice of the default sizes (the unit times four is the smallest
 * spacing, and a slice spacing 2.15 times the pixels gets cells 8 units,
 * twice the pixels, long as before); more would let sizes follow the
 * request more closely at the price of longer integer differences in the
 * Delaunay predicates (whose fastest path ends at 512 units). */
#define UNITS_PER_VOXEL 4

cog_status cog_lattice_init(cog_context *ctx, cog_lattice *lat, const cog_geometry *geo,
                            const double hb[3], double size, const double res[3])
{
    static const char axis[3] = {'x', 'y', 'z'};
    memset(lat, 0, sizeof *lat);
    lat->dim = geo->dim;
    for (int d = 0; d < 3; d++) {
        lat->lo[d] = geo->lo[d];
        lat->hi[d] = geo->hi[d];
    }
    double hmin = INFINITY;
    for (int d = 0; d < lat->dim; d++) {
        if (!(hb[d] > 0) || !(size > 0) || !isfinite(hb[d]) || !isfinite(size))
            return cog_fail(ctx, COG_ERR_ARG, "mesher: expected positive sizes, found %g and %g", hb[d], size);
        hmin = fmin(hmin, hb[d]);
    }
    for (int d = 0; d < lat->dim; d++) {
        double len = geo->hi[d] - geo->lo[d];
        if (!(len > 0) || !isfinite(len))
            return cog_fail(ctx, COG_ERR_ARG,
                            "mesher: expected a domain of positive extent along %c, found %g to %g "
                            "(an image needs at least two voxels along each axis)",
                            axis[d], geo->lo[d], geo->hi[d]);
    }
    /* The unit from the resolution, not from the sizes: then the finest
     * cells of every axis, whole numbers of units, grow with the sizes
     * asked for and never shrink. Where the box would need more units than
     * the lattice keys hold, the unit doubles (up to the smallest interface
     * size: a larger --boundary-size then helps). */
    double r = hmin;
    for (int d = 0; d < lat->dim; d++)
        if (res[d] > 0 && isfinite(res[d]))
            r = fmin(r, res[d]);
    double u = r / UNITS_PER_VOXEL;
    for (;;) {
        double most = 0;
        for (int d = 0; d < lat->dim; d++)
            most = fmax(most, (geo->hi[d] - geo->lo[d]) / u);
        if (most < (double)(1 << 20) || 2 * u > hmin * (1 + 1e-9))
            break;
        u *= 2;
    }
    /* The unit is shrunk (slightly: less than one part in the number of
     * units) so that as many axes as possible span a whole number of units.
     * Then the far faces of the box, like the rest of the lattice, have
     * integer coordinates in the Delaunay stage, where integer points take
     * the predicates' exact integer path instead of expansion arithmetic;
     * on the (flat, cospherical-rich) box faces that matters. */
    double best_u = u;
    int best_whole = -1;
    for (int a = 0; a < lat->dim; a++) {
        double len = geo->hi[a] - geo->lo[a];
        double ua = len / ceil(len / u - 1e-9);
        int whole = 0;
        for (int d = 0; d < lat->dim; d++) {
            double q = (geo->hi[d] - geo->lo[d]) / ua;
            whole += fabs(q - nearbyint(q)) <= 1e-9 * q;
        }
        if (whole > best_whole) {
            best_whole = whole;
            best_u = ua;
        }
    }
    u = best_u;
    lat->fine = INFINITY;
    for (int d = 0; d < lat->dim; d++) {
        double len = geo->hi[d] - geo->lo[d];
        double units = ceil(len / u - 1e-9);
        double b = fmin(floor(hb[d] / u * (1 + 1e-9)), units);
        if (b < 1)
            b = 1;
        int32_t K = 0;
        while (ldexp(b * u, K) < size * (1 - 1e-9) && ldexp(b, K) < units)
            K++;
        double mm = ceil(units / ldexp(b, K));
        if (units >= (double)(1 << 21) || mm * ldexp(b, K) >= (double)(1 << 21))
            return cog_fail(ctx, COG_ERR_LIMIT,
                            "mesher: an interface size of %g needs %.0f lattice units along %c; expected at "
                            "most 2097151 (raise --boundary-size)",
                            hmin, fmax(units, mm * ldexp(b, K)), axis[d]);
        lat->m[d] = (int32_t)mm;
        lat->K[d] = K;
        lat->base[d] = (int32_t)b;
        lat->weight[d] = res[d] > 0 && isfinite(res[d]) ? res[d] : hb[d];
        lat->n[d] = (int32_t)units;
        lat->unit[d] = u;
        lat->fine = fmin(lat->fine, b * u);
    }
    for (int d = lat->dim; d < 3; d++) {
        lat->m[d] = 1;
        lat->base[d] = 1;
    }
    /* The Delaunay frame: with the default sizes every base is a multiple
     * of UNITS_PER_VOXEL, and the frame's unit is the voxel's. */
    int32_t p = 1;
    bool more = true;
    while (more) {
        for (int d = 0; d < lat->dim; d++)
            more &= lat->base[d] % (2 * p) == 0;
        if (more)
            p *= 2;
    }
    for (int d = 0; d < 3; d++)
        lat->frame[d] = u * p;
    return COG_OK;
}

static cog_status grow_cells(cog_context *ctx, cog_octree *t, size_t need)
{
    if (need <= t->cell_cap)
        return COG_OK;
    size_t cap = t->cell_cap ? t->cell_cap : 1024;
    while (cap < need)
        cap *= 2;
    size_t c0 = t->cell_cap;
    cog_status st;
    if ((st = cog_grow(ctx, (void **)&t->cell_lo, &c0, 3 * cap, sizeof(int32_t), "octree cells")) != COG_OK)
        return st;
    c0 = t->cell_cap;
    if ((st = cog_grow(ctx, (void **)&t->cell_ex, &c0, 3 * cap, sizeof(int8_t), "octree cells")) != COG_OK)
        return st;
    c0 = t->cell_cap;
    if ((st = cog_grow(ctx, (void **)&t->cell_child, &c0, cap, sizeof(cog_index), "octree cells")) != COG_OK)
        return st;
    c0 = t->cell_cap;
    if ((st = cog_grow(ctx, (void **)&t->cell_deep, &c0, cap, sizeof(uint8_t), "octree cells")) != COG_OK)
        return st;
    t->cell_cap = cap;
    return COG_OK;
}

static cog_status grow_nodes(cog_context *ctx, cog_octree *t, size_t need)
{
    if (need <= t->node_cap)
        return COG_OK;
    if (need > (size_t)COG_INDEX_MAX)
        return cog_fail(ctx, COG_ERR_LIMIT, "mesher: more than %d nodes", COG_INDEX_MAX);
    size_t cap = t->node_cap ? t->node_cap : 1024;
    while (cap < need)
        cap *= 2;
    struct {
        void **p;
        size_t per, sz;
    } arr[] = {{(void **)&t->node_ijk, 3, sizeof(int32_t)},   {(void **)&t->node_xyz, 3, sizeof(double)},
               {(void **)&t->node_region, 1, sizeof(int32_t)}, {(void **)&t->node_hint, 1, sizeof(int64_t)},
               {(void **)&t->node_father, 1, sizeof(cog_index)}, {(void **)&t->node_flags, 1, sizeof(uint8_t)},
               {(void **)&t->node_beyond, 1, sizeof(int32_t)}};
    for (size_t i = 0; i < sizeof arr / sizeof arr[0]; i++) {
        size_t c0 = t->node_cap * arr[i].per;
        cog_status st = cog_grow(ctx, arr[i].p, &c0, cap * arr[i].per, arr[i].sz, "octree nodes");
        if (st != COG_OK)
            return st;
    }
    t->node_cap = cap;
    return COG_OK;
}

cog_status cog_octree_init(cog_context *ctx, cog_octree *t, const cog_lattice *lat, const cog_geometry *geo)
{
    memset(t, 0, sizeof *t);
    t->lat = *lat;
    t->geo = geo;
    size_t roots = (size_t)lat->m[0] * (size_t)lat->m[1] * (size_t)lat->m[2];
    if (roots > (size_t)COG_INDEX_MAX / 4)
        return cog_fail(ctx, COG_ERR_LIMIT, "mesher: %zu root cells exceed the index range", roots);
    cog_status st = grow_cells(ctx, t, roots);
    if (st != COG_OK)
        return st;
    for (int32_t k = 0; k < lat->m[2]; k++)
        for (int32_t j = 0; j < lat->m[1]; j++)
            for (int32_t i = 0; i < lat->m[0]; i++) {
                cog_index c = t->ncell++;
                int32_t ijk[3] = {i, j, k};
                for (int d = 0; d < 3; d++) {
                    t->cell_lo[3 * c + d] = d < lat->dim ? ijk[d] * cog_lattice_len(lat, d, lat->K[d]) : 0;
                    t->cell_ex[3 * c + d] = (int8_t)(d < lat->dim ? lat->K[d] : 0);
                }
                t->cell_child[c] = COG_NONE;
                t->cell_deep[c] = 0;
            }
    return COG_OK;
}

void cog_octree_drop_cells(cog_octree *t)
{
    free(t->cell_lo);
    free(t->cell_ex);
    free(t->cell_child);
    free(t->cell_deep);
    t->cell_lo = NULL;
    t->cell_ex = NULL;
    t->cell_child = NULL;
    t->cell_deep = NULL;
    t->ncell = 0;
    t->cell_cap = 0;
    cog_keymap_free(&t->node_of);
}

void cog_octree_free(cog_octree *t)
{
    free(t->cell_lo);
    free(t->cell_ex);
    free(t->cell_child);
    free(t->cell_deep);
    free(t->node_ijk);
    free(t->node_xyz);
    free(t->node_region);
    free(t->node_hint);
    free(t->node_father);
    free(t->node_flags);
    free(t->node_beyond);
    cog_keymap_free(&t->node_of);
    memset(t, 0, sizeof *t);
}

static cog_index append_node(cog_context *ctx, cog_octree *t, const double x[3], const int32_t ijk[3],
                             cog_index father, cog_status *st)
{
    if ((*st = grow_nodes(ctx, t, (size_t)t->nnode + 1)) != COG_OK)
        return COG_NONE;
    cog_index v = t->nnode++;
    memcpy(t->node_ijk + 3 * (size_t)v, ijk, 3 * sizeof(int32_t));
    memcpy(t->node_xyz + 3 * (size_t)v, x, 3 * sizeof(double));
    cog_node nn, no;
    cog_node_init(&nn, x[0], x[1], x[2]);
    const cog_node *old = NULL;
    if (father != COG_NONE) {
        const double *fx = t->node_xyz + 3 * (size_t)father;
        cog_node_init(&no, fx[0], fx[1], fx[2]);
        no.hint = t->node_hint[father];
        no.region = t->node_region[father];
        old = &no;
    }
    t->node_region[v] = cog_geometry_region(t->geo, &nn, old);
    t->region_calls++;
    t->node_hint[v] = nn.hint;
    t->node_father[v] = father;
    t->node_flags[v] = 0;
    t->node_beyond[v] = COG_NONE;
    return v;
}

cog_status cog_octree_node(cog_context *ctx, cog_octree *t, const int32_t ijk[3], cog_index father,
                           cog_index *out)
{
    uint64_t key = cog_lattice_key(ijk[0], ijk[1], ijk[2]);
    cog_index v = cog_keymap_get(&t->node_of, key);
    if (v != COG_NONE) {
        *out = v;
        return COG_OK;
    }
    double x[3];
    cog_lattice_point(&t->lat, ijk, x);
    cog_status st;
    v = append_node(ctx, t, x, ijk, father, &st);
    if (v == COG_NONE)
        return st;
    cog_index stored;
    st = cog_keymap_put(ctx, &t->node_of, key, v, &stored);
    *out = v;
    return st;
}

cog_status cog_octree_add_point(cog_context *ctx, cog_octree *t, const double x[3], cog_index father,
                                cog_index *out)
{
    int32_t ijk[3] = {0, 0, 0};
    for (int d = 0; d < t->lat.dim; d++)
        ijk[d] = (int32_t)lround((x[d] - t->lat.lo[d]) / t->lat.unit[d]);
    cog_status st;
    cog_index v = append_node(ctx, t, x, ijk, father, &st);
    if (v == COG_NONE)
        return st;
    t->node_flags[v] = COG_NODE_INSERTED | COG_NODE_SHIFTED;
    *out = v;
    return COG_OK;
}

/* ---- queries --------------------------------------------------------------- */

static bool overlaps(const cog_octree *t, cog_index c, const int32_t lo[3], const int32_t hi[3])
{
    for (int d = 0; d < t->lat.dim; d++) {
        int32_t a = t->cell_lo[3 * (size_t)c + d], b = a + cog_lattice_len(&t->lat, d, t->cell_ex[3 * (size_t)c + d]);
        if (b <= lo[d] || a >= hi[d])
            return false;
    }
    return true;
}

static cog_status collect(cog_context *ctx, const cog_octree *t, cog_index c, const int32_t lo[3],
                          const int32_t hi[3], cog_index **out, size_t *n, size_t *cap)
{
    /* Descend without recursion: a small stack of pending cells. */
    cog_index stack[192];
    int top = 0;
    stack[top++] = c;
    while (top > 0) {
        cog_index x = stack[--top];
        if (!overlaps(t, x, lo, hi))
            continue;
        cog_index ch = t->cell_child[x];
        if (ch == COG_NONE) {
            cog_status st = cog_grow(ctx, (void **)out, cap, *n + 1, sizeof **out, "octree query");
            if (st != COG_OK)
                return st;
            (*out)[(*n)++] = x;
        } else if (ch >= 0) {
            stack[top++] = ch + 1;
            stack[top++] = ch;
        }
    }
    return COG_OK;
}

cog_status cog_octree_leaves_in_box(cog_context *ctx, const cog_octree *t, const int32_t lo[3],
                                    const int32_t hi[3], cog_index **out, size_t *n, size_t *cap)
{
    const cog_lattice *L = &t->lat;
    int32_t r0[3] = {0, 0, 0}, r1[3] = {0, 0, 0};
    for (int d = 0; d < L->dim; d++) {
        int32_t a = lo[d] < 0 ? 0 : lo[d], b = hi[d] > L->n[d] ? L->n[d] : hi[d];
        if (a >= b)
            return COG_OK;
        int32_t root = cog_lattice_len(L, d, L->K[d]);
        r0[d] = a / root;
        r1[d] = (b - 1) / root;
    }
    for (int32_t k = r0[2]; k <= r1[2]; k++)
        for (int32_t j = r0[1]; j <= r1[1]; j++)
            for (int32_t i = r0[0]; i <= r1[0]; i++) {
                cog_index root = i + L->m[0] * (j + L->m[1] * k);
                cog_status st = collect(ctx, t, root, lo, hi, out, n, cap);
                if (st != COG_OK)
                    return st;
            }
    return COG_OK;
}

/* ---- refinement ------------------------------------------------------------ */

typedef struct refine_state {
    cog_octree *t;
    const cog_refine_params *p;
    cog_index *queue;
    size_t qhead, qtail, qcap;
    cog_index *found;
    size_t nfound, found_cap;
    bool has_box_query;
} refine_state;

static cog_status push(cog_context *ctx, refine_state *s, cog_index c)
{
    if (s->qtail == s->qcap && s->qhead > 0) {
        memmove(s->queue, s->queue + s->qhead, (s->qtail - s->qhead) * sizeof *s->queue);
        s->qtail -= s->qhead;
        s->qhead = 0;
    }
    cog_status st = cog_grow(ctx, (void **)&s->queue, &s->qcap, s->qtail + 1, sizeof *s->queue, "refinement queue");
    if (st == COG_OK)
        s->queue[s->qtail++] = c;
    return st;
}

static cog_status split(cog_context *ctx, refine_state *s, cog_index c, int axis)
{
    cog_octree *t = s->t;
    cog_status st = grow_cells(ctx, t, (size_t)t->ncell + 2);
    if (st != COG_OK)
        return st;
    if (t->ncell > COG_INDEX_MAX - 2)
        return cog_fail(ctx, COG_ERR_LIMIT, "mesher: more than %d octree cells", COG_INDEX_MAX);
    cog_index a = t->ncell, b = a + 1;
    t->ncell += 2;
    for (int d = 0; d < 3; d++) {
        t->cell_lo[3 * (size_t)a + d] = t->cell_lo[3 * (size_t)b + d] = t->cell_lo[3 * (size_t)c + d];
        t->cell_ex[3 * (size_t)a + d] = t->cell_ex[3 * (size_t)b + d] = t->cell_ex[3 * (size_t)c + d];
    }
    int8_t ex = (int8_t)(t->cell_ex[3 * (size_t)c + axis] - 1);
    t->cell_ex[3 * (size_t)a + axis] = t->cell_ex[3 * (size_t)b + axis] = ex;
    t->cell_lo[3 * (size_t)b + axis] += cog_lattice_len(&t->lat, axis, ex);
    t->cell_child[a] = t->cell_child[b] = COG_NONE;
    t->cell_deep[a] = t->cell_deep[b] = 0;
    t->cell_child[c] = a;
    if ((st = push(ctx, s, a)) != COG_OK)
        return st;
    if (t->cell_lo[3 * (size_t)b + axis] >= t->lat.n[axis]) {
        t->cell_child[b] = COG_CELL_ABSENT;
        return COG_OK;
    }
    return push(ctx, s, b);
}

/* Corner q of cell c: bit d of q selects the upper side in axis d;
 * clamped to the box. */
static void corner_ijk(const cog_octree *t, cog_index c, int q, int32_t ijk[3])
{
    for (int d = 0; d < 3; d++) {
        ijk[d] = t->cell_lo[3 * (size_t)c + d];
        if (d < t->lat.dim && ((q >> d) & 1))
            ijk[d] += cog_lattice_len(&t->lat, d, t->cell_ex[3 * (size_t)c + d]);
    }
    cog_lattice_clamp(&t->lat, ijk);
}

static void lattice_box(const cog_octree *t, const int32_t a[3], const int32_t b[3], double lo[3], double hi[3])
{
    cog_lattice_point(&t->lat, a, lo);
    cog_lattice_point(&t->lat, b, hi);
}

/* Number of labels in the physical box of the lattice box [a, b]; labels
 * into out[max] (sorted); -1 if the geometry cannot tell. */
static int32_t box_labels(refine_state *s, const int32_t a[3], const int32_t b[3], int32_t *out, int32_t max)
{
    if (!s->has_box_query)
        return -1;
    double lo[3], hi[3];
    lattice_box(s->t, a, b, lo, hi);
    int32_t count = -1;
    s->t->box_calls++;
    if (cog_geometry_labels_in_box(s->t->geo, lo, hi, out, max, &count) != COG_OK)
        return -1;
    return count;
}

/* Labels of the cell shrunk by the guard margin (the centre if nothing is
 * left of it). */
static int32_t guard_labels(refine_state *s, cog_index c, int32_t *out, int32_t max)
{
    const cog_octree *t = s->t;
    if (!s->has_box_query)
        return 0;
    int32_t a[3], b[3];
    corner_ijk(t, c, 0, a);
    corner_ijk(t, c, (1 << t->lat.dim) - 1, b);
    double lo[3], hi[3];
    lattice_box(t, a, b, lo, hi);
    for (int d = 0; d < t->lat.dim; d++) {
        double m = s->p->guard_shrink[d];
        if (hi[d] - lo[d] > 2 * m) {
            lo[d] += m;
            hi[d] -= m;
        } else {
            lo[d] = hi[d] = 0.5 * (lo[d] + hi[d]);
        }
    }
    int32_t count = -1;
    s->t->box_calls++;
    if (cog_geometry_labels_in_box(t->geo, lo, hi, out, max, &count) != COG_OK)
        return 0;
    return count;
}

static double label_size(const cog_refine_params *p, int32_t label)
{
    for (int32_t i = 0; i < p->nlabel_size; i++)
        if (p->label_size_label[i] == label)
            return p->label_size[i];
    return 0;
}

/* ---- the distance criterion ------------------------------------------------ */

/* Up to two boundary crossings on a segment: the first from each end (one
 * if they coincide), with their face ids. */
typedef struct crossings {
    int n;
    double x[2][3];
    cog_id face[2];
} crossings;

static void node_record(const cog_octree *t, cog_index v, cog_node *n)
{
    const double *x = t->node_xyz + 3 * (size_t)v;
    cog_node_init(n, x[0], x[1], x[2]);
    n->region = t->node_region[v];
    n->hint = t->node_hint[v];
}

/* The crossings of segment a -> b, whose ends lie in different regions
 * (none if they do not: such a segment is no lattice edge the shift puts a
 * boundary point on). */
static void cross(refine_state *s, const cog_node *a, const cog_node *b, crossings *out)
{
    out->n = 0;
    if (a->region == b->region)
        return;
    const cog_node *on[2] = {a, b};
    cog_node p1, p2;
    cog_node_init(&p1, 0, 0, 0);
    cog_node_init(&p2, 0, 0, 0);
    s->t->face_calls += 2;
    if (!cog_geometry_face(s->t->geo, &p1, a, b) || !cog_geometry_face(s->t->geo, &p2, b, a))
        return;
    cog_keep_planes(on, 2, p1.x);
    cog_keep_planes(on, 2, p2.x);
    memcpy(out->x[0], p1.x, sizeof p1.x);
    out->face[0] = p1.face;
    out->n = 1;
    /* One crossing found from both ends, up to rounding (as the shift
     * judges it), or two. */
    double len = 0, gap = 0;
    for (int d = 0; d < 3; d++) {
        len += (b->x[d] - a->x[d]) * (b->x[d] - a->x[d]);
        gap += (p2.x[d] - p1.x[d]) * (p2.x[d] - p1.x[d]);
    }
    if (gap > 1e-12 * len) {
        memcpy(out->x[1], p2.x, sizeof p2.x);
        out->face[1] = p2.face;
        out->n = 2;
    }
}

/* A region is thin across a cell when it is thinner than this times the
 * cell's longest edge: such a cell keeps the interface size whatever the
 * distance. Twice the layer's thickness kept every component, layer and
 * genus of the test shapes (a plate two voxels thick under cells four
 * voxels long); the abdomen's capsule, a shell thinner than a slice,
 * refined at once (THIN 1): 720k tetrahedra against 605k, volumes alike. */
#define THIN 0.5

/* The first boundary crossing on the segment from node `from` to point y,
 * if any: 1 and its position and face id in *hit. */
static int probe(refine_state *s, const cog_node *from, const double y[3], cog_node *hit)
{
    cog_node to;
    cog_node_init(&to, y[0], y[1], y[2]);
    s->t->region_calls++;
    cog_geometry_region(s->t->geo, &to, from);
    cog_node_init(hit, 0, 0, 0);
    s->t->face_calls++;
    return cog_geometry_face(s->t->geo, hit, from, &to);
}

static double distance3(const double a[3], const double b[3])
{
    double q = 0;
    for (int d = 0; d < 3; d++)
        q += (a[d] - b[d]) * (a[d] - b[d]);
    return sqrt(q);
}

/* Is the region of corner `from` a layer thinner than len beyond the
 * crossing x of its edge? The line of the edge is followed from the corner
 * away from x, up to len from x: another boundary there means the region
 * between is thin across the cell, and cells much longer than that along
 * it let the Delaunay mesh join nodes on both sides of it (holes in a
 * plate, a blob's volume lost). The box's faces bound it too: a layer
 * between a crossing and the box face is lost when the corner on the face
 * shifts onto the crossing (a label whose only voxels off the box's edges
 * were a slab half a voxel inside the box vanished). */
static bool thin_beyond(refine_state *s, const cog_node *from, const double x[3], double len)
{
    const cog_lattice *L = &s->t->lat;
    double u[3] = {0, 0, 0}, ul = 0;
    for (int d = 0; d < 3; d++) {
        u[d] = from->x[d] - x[d];
        ul += u[d] * u[d];
    }
    ul = sqrt(ul);
    if (!(ul > 0) || ul >= len)
        return false;
    /* From the corner on, as far as the box lets the line go. */
    double reach = len - ul;
    for (int d = 0; d < L->dim; d++) {
        double v = u[d] / ul;
        if (v > 0)
            reach = fmin(reach, (L->hi[d] - from->x[d]) / v);
        else if (v < 0)
            reach = fmin(reach, (L->lo[d] - from->x[d]) / v);
    }
    if (reach < (len - ul) * (1 - 1e-9))
        return true;
    double y[3];
    for (int d = 0; d < 3; d++)
        y[d] = d < L->dim ? from->x[d] + u[d] / ul * reach : from->x[d];
    cog_node hit;
    return probe(s, from, y, &hit) != 0;
}

/* How far the mesh's boundary in the cell of corners node[] (edges e[]),
 * running straight between the crossings on the cell's edges (they become
 * boundary points), would lie from the boundary; INFINITY where that
 * cannot be judged so (the cell is then refined as without a distance).
 * In each face the boundary is a curve between two crossings of one face
 * id: its distance from their chord is found at the chord's middle, along
 * the chord's normal in the face (the sagitta). The cell's distance is the
 * sum of the largest sagittas of the faces of two normal directions (the
 * boundary bends two ways at once, and the mesh's triangles span the
 * cell's diagonals; the largest alone let a ball of radius 35 mm pass at
 * 16 mm cells for a distance of 1 mm, its volume 3 % short). Infinite: a
 * face showing a face id other than twice (a triple line ends in it, the
 * boundary wiggles back), a boundary of another face id nearer than the
 * curve, or a region thinner across the cell than THIN times its longest
 * edge (a thin layer, a small component, a narrow gap: thin parts get the
 * interface size). */
static double cell_distance(refine_state *s, const cog_index node[8], const double e[3])
{
    cog_octree *t = s->t;
    const cog_lattice *L = &t->lat;
    int dim = L->dim, ncorner = 1 << dim;
    double len = fmax(e[0], fmax(e[1], e[2]));
    cog_node corner[8];
    for (int q = 0; q < ncorner; q++)
        node_record(t, node[q], &corner[q]);
    /* Crossings on the cell's edges: edge (d, q) runs from corner q (bit d
     * clear) to corner q | 1 << d. */
    crossings edge[3][8];
    for (int d = 0; d < dim; d++)
        for (int q = 0; q < ncorner; q++) {
            edge[d][q].n = 0;
            if ((q >> d) & 1)
                continue;
            crossings *x = &edge[d][q];
            const cog_node *a = &corner[q], *b = &corner[q | 1 << d];
            cross(s, a, b, x);
            if (x->n > 0 && (thin_beyond(s, a, x->x[0], THIN * len) || thin_beyond(s, b, x->x[x->n - 1], THIN * len)))
                return INFINITY;
        }
    double sag[3] = {0, 0, 0};
    int nface = dim == 2 ? 1 : 6;
    for (int f = 0; f < nface; f++) {
        int normal = dim == 2 ? 2 : f / 2, side = dim == 2 ? 0 : f & 1;
        int in[2], k = 0;
        for (int d = 0; d < dim; d++)
            if (d != normal)
                in[k++] = d;
        /* The face's crossings, on its four sides. */
        double px[8][3];
        cog_id pf[8];
        int np = 0;
        for (int i = 0; i < 2; i++)
            for (int w = 0; w < 2; w++) {
                const crossings *x = &edge[in[i]][side << normal | w << in[1 - i]];
                for (int j = 0; j < x->n; j++) {
                    memcpy(px[np], x->x[j], sizeof px[np]);
                    pf[np++] = x->face[j];
                }
            }
        double lo[3], hi[3];
        memcpy(lo, corner[side << normal].x, sizeof lo);
        memcpy(hi, corner[side << normal | 1 << in[0] | 1 << in[1]].x, sizeof hi);
        for (int i = 0; i < np; i++) {
            int j = -1, same = 0;
            for (int r = 0; r < np; r++)
                if (pf[r] == pf[i]) {
                    same++;
                    if (r != i)
                        j = r;
                }
            if (same != 2)
                return INFINITY;
            if (j < i)
                continue;
            /* The chord's middle and its normal in the face, to the face's
             * sides both ways. */
            double m[3], w[3] = {0, 0, 0};
            for (int d = 0; d < 3; d++)
                m[d] = 0.5 * (px[i][d] + px[j][d]);
            w[in[0]] = -(px[j][in[1]] - px[i][in[1]]);
            w[in[1]] = px[j][in[0]] - px[i][in[0]];
            double wl = sqrt(w[in[0]] * w[in[0]] + w[in[1]] * w[in[1]]);
            if (!(wl > 0))
                continue;
            cog_node mid;
            cog_node_init(&mid, m[0], m[1], m[2]);
            t->region_calls++;
            cog_geometry_region(t->geo, &mid, &corner[0]);
            double best = INFINITY;
            bool other = false;
            for (int dir = -1; dir <= 1; dir += 2) {
                double reach = INFINITY;
                for (int h = 0; h < 2; h++) {
                    double v = dir * w[in[h]] / wl;
                    if (v > 0)
                        reach = fmin(reach, (hi[in[h]] - m[in[h]]) / v);
                    else if (v < 0)
                        reach = fmin(reach, (lo[in[h]] - m[in[h]]) / v);
                }
                if (!(reach > 0) || !isfinite(reach))
                    continue;
                double y[3];
                memcpy(y, m, sizeof y);
                for (int h = 0; h < 2; h++)
                    y[in[h]] += dir * w[in[h]] / wl * reach;
                cog_node hit;
                if (!probe(s, &mid, y, &hit))
                    continue;
                if (hit.face == pf[i])
                    best = fmin(best, distance3(hit.x, m));
                else
                    other = true;
            }
            if (other && !isfinite(best))
                return INFINITY;
            if (isfinite(best))
                sag[dim == 2 ? 0 : normal] = fmax(sag[dim == 2 ? 0 : normal], best);
        }
    }
    double top = fmax(sag[0], fmax(sag[1], sag[2]));
    double low = fmin(sag[0], fmin(sag[1], sag[2]));
    return dim == 2 ? top : sag[0] + sag[1] + sag[2] - low;
}

/* The axis to split cell c (physical edges e[], splittable axes can[]) in
 * for the aspect bound, or -1. A cell cut off by the far face of the box
 * counts as at least half its whole length there: the sliver of box left
 * beyond the last full cells (its length is what the box's extent leaves
 * over, not a size) is thin whatever the other axes do, and splitting them
 * down to three times its length would refine the whole face, by an amount
 * that jumps with the sizes. */
static int aspect_axis(const refine_state *s, cog_index c, const double e[3], const bool can[3])
{
    const cog_octree *t = s->t;
    const cog_lattice *L = &t->lat;
    const int8_t *ex = t->cell_ex + 3 * (size_t)c;
    int dim = L->dim;
    if (!(s->p->max_aspect > 0))
        return -1;
    double a[3] = {0, 0, 0};
    for (int d = 0; d < dim; d++) {
        int32_t len = cog_lattice_len(L, d, ex[d]);
        bool cut = t->cell_lo[3 * (size_t)c + d] + len > L->n[d];
        a[d] = cut ? fmax(e[d], 0.5 * L->unit[d] * len) : e[d];
    }
    int lo = 0, hi = 0;
    for (int d = 1; d < dim; d++) {
        if (a[d] < a[lo])
            lo = d;
        if (a[d] > a[hi])
            hi = d;
    }
    return can[hi] && a[hi] > s->p->max_aspect * a[lo] * (1 + 1e-9) ? hi : -1;
}

static bool is_dropped(const cog_refine_params *p, int32_t label)
{
    for (int32_t i = 0; i < p->ndrop; i++)
        if (p->drop[i] == label)
            return true;
    return false;
}

/* Picks the axis to split cell c in, or -1 if it is fine as it is. */
static cog_status decide(cog_context *ctx, refine_state *s, cog_index c, int *axis_out)
{
    cog_octree *t = s->t;
    const cog_lattice *L = &t->lat;
    const cog_refine_params *p = s->p;
    int dim = L->dim, ncorner = 1 << dim;
    cog_index node[8];
    int32_t reg[8];
    *axis_out = -1;
    cog_index father = COG_NONE;
    for (int q = 0; q < ncorner; q++) {
        int32_t ijk[3];
        corner_ijk(t, c, q, ijk);
        cog_status st = cog_octree_node(ctx, t, ijk, father, &node[q]);
        if (st != COG_OK)
            return st;
        father = node[q];
        reg[q] = t->node_region[node[q]];
    }
    const int8_t *ex = t->cell_ex + 3 * (size_t)c;
    /* Physical edge lengths (a cell at the far box faces is clamped). */
    double e[3] = {0, 0, 0}, x0[3], x1[3];
    cog_lattice_point(L, t->node_ijk + 3 * (size_t)node[0], x0);
    cog_lattice_point(L, t->node_ijk + 3 * (size_t)node[ncorner - 1], x1);
    for (int d = 0; d < dim; d++)
        e[d] = x1[d] - x0[d];
    /* Axes that may still be split. */
    bool can[3] = {false, false, false};
    for (int d = 0; d < dim; d++)
        can[d] = ex[d] > 0;

    bool differ = false;
    for (int q = 1; q < ncorner; q++)
        differ |= reg[q] != reg[0];
    int32_t labels[64];
    int32_t nl = 0;
    bool have_labels = false;
    if (!differ && p->ndrop > 0 && is_dropped(p, reg[0])) {
        /* Deep inside a label that is not meshed: no size applies (the
         * output never sees these cells): they stay as coarse as the roots
         * unless the regularization splits them next to finer cells. Only
         * the aspect bound is kept. */
        int32_t lo_ijk[3], hi_ijk[3];
        corner_ijk(t, c, 0, lo_ijk);
        corner_ijk(t, c, ncorner - 1, hi_ijk);
        nl = box_labels(s, lo_ijk, hi_ijk, labels, 64);
        have_labels = true;
        if (nl == 1 && labels[0] == reg[0]) {
            t->cell_deep[c] = 1;
            *axis_out = aspect_axis(s, c, e, can);
            return COG_OK;
        }
    }
    /* The size here: the global one, or the size field's lower bound over
     * the cell where that is smaller. Asked only up to the longest edge
     * that may be split: a field coarser than that changes nothing. */
    double hg = p->size;
    if (p->size_field) {
        double longest = 0;
        for (int d = 0; d < dim; d++)
            if (can[d])
                longest = fmax(longest, e[d]);
        if (longest > 0)
            hg = fmin(hg, cog_size_pyramid_min(p->size_field, x0, x1, longest));
    }
    /* Without per-label sizes, a cell longer than the size is split whatever
     * the labels in it; the box query is spared. */
    if (p->nlabel_size == 0) {
        int best = -1;
        for (int d = 0; d < dim; d++)
            if (can[d] && e[d] > hg * (1 + 1e-9) && (best < 0 || e[d] > e[best]))
                best = d;
        if (best >= 0) {
            *axis_out = best;
            return COG_OK;
        }
    }
    if (!have_labels && (!differ || p->nlabel_size > 0)) {
        int32_t lo_ijk[3], hi_ijk[3];
        corner_ijk(t, c, 0, lo_ijk);
        corner_ijk(t, c, ncorner - 1, hi_ijk);
        nl = box_labels(s, lo_ijk, hi_ijk, labels, 64);
    }
    bool multi = differ || nl > 1;

    /* Size: the local maximal edge length is the smallest of the labels met
     * (and of the field's). */
    double h = hg;
    if (p->nlabel_size > 0) {
        int32_t m = nl > 0 && nl <= 64 ? nl : 0;
        for (int32_t i = 0; i < m; i++) {
            double hl = label_size(p, labels[i]);
            if (hl > 0 && hl < h)
                h = hl;
        }
        for (int q = 0; q < ncorner; q++) {
            double hl = label_size(p, reg[q]);
            if (hl > 0 && hl < h)
                h = hl;
        }
    }
    int best = -1;
    for (int d = 0; d < dim; d++)
        if (can[d] && e[d] > h * (1 + 1e-9) && (best < 0 || e[d] > e[best]))
            best = d;
    if (best >= 0) {
        *axis_out = best;
        return COG_OK;
    }

    if (multi) {
        /* Candidates: axes along which labels change within the cell; with
         * a distance, only if splitting the cell would move the boundary by
         * more than it. The distance only takes splits away: splitting
         * instead along the axis of the largest sagitta refined along the
         * boundary wherever the classification steps between voxels, to
         * more tetrahedra than no distance at all (abdomen 220 x 175 x 83,
         * 0.5 mm: 926k against 847k, raw). */
        bool cand[3] = {false, false, false};
        bool close = false;
        if (p->distance > 0 && differ)
            close = cell_distance(s, node, e) <= p->distance;
        for (int d = 0; d < dim && !close; d++) {
            if (!can[d])
                continue;
            if (p->isotropic) {
                cand[d] = true;
                continue;
            }
            for (int q = 0; q < ncorner && !cand[d]; q++) {
                if ((q >> d) & 1)
                    continue;
                int r = q | (1 << d);
                if (reg[q] != reg[r]) {
                    cand[d] = true;
                    break;
                }
            }
        }
        /* Topology guard: a label whose voxels lie in the cell, found at no
         * corner. It can only add axes; when every axis that may be split
         * already is a candidate, it is not asked. */
        bool missing = false, all = true;
        for (int d = 0; d < dim; d++)
            all &= cand[d] || !can[d];
        int32_t gl[64];
        int32_t ng = all ? 0 : guard_labels(s, c, gl, 64);
        if (ng > 64) {
            missing = true;
        } else {
            for (int32_t i = 0; i < ng && !missing; i++) {
                bool at_corner = false;
                for (int q = 0; q < ncorner; q++)
                    at_corner |= reg[q] == gl[i];
                missing = !at_corner;
            }
        }
        /* An interface cell (a candidate, or one the distance let pass)
         * splits its physically longest edge among the axes allowed; a
         * split for the guard alone, the edge across the most voxels (in
         * units of the resolution: the missing label hides among them).
         * Measured on the abdomen (220 x 175 x 83 voxels of 1.24 x 1.24 x
         * 2.66 mm, raw, no distance): 9 % fewer tetrahedra than with
         * resolution units for both, volumes as accurate; and a larger
         * --size no longer gives more nodes (phantom 56 x 56 x 26: 31991
         * nodes at 3.9 mm, 32096 at 11.7 with resolution units). */
        bool crossing = close;
        for (int d = 0; d < dim; d++)
            crossing |= cand[d];
        for (int d = 0; d < dim; d++) {
            bool ok = cand[d] || (missing && can[d]);
            double wd = crossing ? 1 : L->weight[d], wb = best < 0 || crossing ? 1 : L->weight[best];
            if (ok && (best < 0 || e[d] / wd > e[best] / wb))
                best = d;
        }
        if (best >= 0) {
            *axis_out = best;
            return COG_OK;
        }
    }

    *axis_out = aspect_axis(s, c, e, can);
    return COG_OK;
}

/* Regularization: splits every face neighbour of leaf c that is coarser
 * than c by more than one level in some axis; with grading g, every cell
 * within g of c's own edge lengths across each face. */
static cog_status balance(cog_context *ctx, refine_state *s, cog_index c)
{
    cog_octree *t = s->t;
    const cog_lattice *L = &t->lat;
    for (int a = 0; a < L->dim; a++) {
        for (int side = 0; side < 2; side++) {
            for (;;) {
                int32_t lo[3], hi[3];
                for (int d = 0; d < 3; d++) {
                    lo[d] = t->cell_lo[3 * (size_t)c + d];
                    hi[d] = lo[d] + (d < L->dim ? cog_lattice_len(L, d, t->cell_ex[3 * (size_t)c + d]) : 1);
                }
                int32_t reach = 2 * s->p->grading * cog_lattice_len(L, a, t->cell_ex[3 * (size_t)c + a]) + 1;
                if (side == 0) {
                    if (lo[a] == 0)
                        break;
                    hi[a] = lo[a];
                    lo[a] -= reach;
                } else {
                    if (hi[a] >= L->n[a])
                        break;
                    lo[a] = hi[a];
                    hi[a] += reach;
                }
                s->nfound = 0;
                cog_status st = cog_octree_leaves_in_box(ctx, t, lo, hi, &s->found, &s->nfound, &s->found_cap);
                if (st != COG_OK)
                    return st;
                cog_index victim = COG_NONE;
                int vaxis = -1, excess = 1;
                for (size_t i = 0; i < s->nfound; i++) {
                    cog_index n = s->found[i];
                    for (int d = 0; d < L->dim; d++) {
                        int x = t->cell_ex[3 * (size_t)n + d] - t->cell_ex[3 * (size_t)c + d];
                        if (x > excess) {
                            excess = x;
                            victim = n;
                            vaxis = d;
                        }
                    }
                }
                if (victim == COG_NONE)
                    break;
                if ((st = split(ctx, s, victim, vaxis)) != COG_OK)
                    return st;
            }
        }
    }
    return COG_OK;
}

cog_status cog_refine(cog_context *ctx, cog_octree *t, const cog_refine_params *p)
{
    refine_state s = {.t = t, .p = p};
    int32_t probe_count = -1;
    double lo[3] = {t->lat.lo[0], t->lat.lo[1], t->lat.lo[2]};
    s.has_box_query = cog_geometry_labels_in_box(t->geo, lo, lo, NULL, 0, &probe_count) == COG_OK;
    cog_status st = COG_OK;
    for (cog_index c = 0; c < t->ncell && st == COG_OK; c++)
        st = push(ctx, &s, c);
    while (st == COG_OK && s.qhead < s.qtail) {
        if (p->progress && (s.qhead & 16383) == 0)
            p->progress(p->progress_user, "refine", (double)s.qhead / (double)s.qtail);
        cog_index c = s.queue[s.qhead++];
        if (t->cell_child[c] != COG_NONE)
            continue;
        int axis;
        st = decide(ctx, &s, c, &axis);
        if (st != COG_OK)
            break;
        if (axis >= 0)
            st = split(ctx, &s, c, axis);
        else
            st = balance(ctx, &s, c);
    }
    free(s.queue);
    free(s.found);
    return st;
}
