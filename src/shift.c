/*
 * shift.c: the boundary shift of Schmelzer §7.2.
 *
 * Instead of inserting intersection points into the octree, nodes are moved
 * onto the boundary, in the order the geometry interface allows: first the
 * faces (every lattice edge whose ends lie in different regions: the
 * geometry's face call gives the crossing and the nearer end moves there,
 * along that edge only, so anisotropic alignment is kept), then the
 * boundary lines (rectangles with three or more regions: the line call gives
 * the triple point), then the boundary vertices (cells with four or more:
 * the vertex call). Each node moves at most once, except that a face point
 * within a fifth of the finest edge of a line or vertex point moves on to
 * it (the two would make a flat cell); where no node of the edge,
 * rectangle or cell may move, the boundary point is inserted as a new node
 * instead (the paper's "refinement plus shift" of one edge).
 *
 * Lattice edges are atomic: an edge of a leaf that carries hanging nodes of
 * finer neighbours is processed as its pieces.
 */
#include "mesher_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

typedef struct shift_state {
    cog_octree *t;
    cog_shift_stats *stats;
    cog_u64set seen;
} shift_state;

/* A geometry call record for node v at its lattice (unshifted) position. */
static void lattice_node(const cog_octree *t, cog_index v, cog_node *n)
{
    double x[3];
    cog_lattice_point(&t->lat, t->node_ijk + 3 * (size_t)v, x);
    if (t->node_flags[v] & COG_NODE_INSERTED)
        memcpy(x, t->node_xyz + 3 * (size_t)v, sizeof x);
    cog_node_init(n, x[0], x[1], x[2]);
    n->region = t->node_region[v];
    n->hint = t->node_hint[v];
}

static double dist(const double *a, const double *b)
{
    double s = 0;
    for (int d = 0; d < 3; d++)
        s += (a[d] - b[d]) * (a[d] - b[d]);
    return sqrt(s);
}

static bool is_free(const cog_octree *t, cog_index v)
{
    return !(t->node_flags[v] & COG_NODE_SHIFTED);
}

static void move_node(shift_state *s, cog_index v, const double x[3], int32_t beyond)
{
    memcpy(s->t->node_xyz + 3 * (size_t)v, x, 3 * sizeof(double));
    s->t->node_beyond[v] = beyond;
    s->t->node_flags[v] |= COG_NODE_SHIFTED;
    s->stats->shifted++;
}

/* Inserts x unless a node already sits within `near` of it. */
static cog_status insert_point(cog_context *ctx, shift_state *s, const double x[3], cog_index father,
                               const cog_index *around, int naround, double near)
{
    for (int i = 0; i < naround; i++)
        if (dist(s->t->node_xyz + 3 * (size_t)around[i], x) < near)
            return COG_OK;
    cog_index v;
    cog_status st = cog_octree_add_point(ctx, s->t, x, father, &v);
    if (st == COG_OK)
        s->stats->inserted++;
    return st;
}

/* The boundary point x of a feature whose candidate nodes are cand[n]:
 * the nearest free one moves there, or x is inserted. */
static cog_status place(cog_context *ctx, shift_state *s, const double x[3], const cog_index *cand, int n,
                        double near)
{
    int best = -1;
    double bd = 0;
    /* A face point already within `near` of x moves on to it: left beside
     * the line or vertex point, the two make a flat cell. */
    for (int i = 0; i < n; i++) {
        cog_index v = cand[i];
        if (is_free(s->t, v) || s->t->node_beyond[v] == COG_NONE || (s->t->node_flags[v] & COG_NODE_INSERTED))
            continue;
        double d = dist(s->t->node_xyz + 3 * (size_t)v, x);
        if (d < near && (best < 0 || d < bd)) {
            best = i;
            bd = d;
        }
    }
    if (best >= 0) {
        memcpy(s->t->node_xyz + 3 * (size_t)cand[best], x, 3 * sizeof(double));
        s->t->node_beyond[cand[best]] = COG_NONE;
        return COG_OK;
    }
    for (int i = 0; i < n; i++) {
        if (!is_free(s->t, cand[i]))
            continue;
        double d = dist(s->t->node_xyz + 3 * (size_t)cand[i], x);
        if (best < 0 || d < bd) {
            best = i;
            bd = d;
        }
    }
    if (best >= 0) {
        move_node(s, cand[best], x, COG_NONE);
        return COG_OK;
    }
    return insert_point(ctx, s, x, cand[0], cand, n, near);
}

/* One atomic lattice edge a -> b whose ends lie in different regions. */
static cog_status shift_edge(cog_context *ctx, shift_state *s, cog_index a, cog_index b)
{
    cog_octree *t = s->t;
    cog_node na, nb, p1, p2;
    lattice_node(t, a, &na);
    lattice_node(t, b, &nb);
    cog_node_init(&p1, 0, 0, 0);
    cog_node_init(&p2, 0, 0, 0);
    t->face_calls += 2;
    int h1 = cog_geometry_face(t->geo, &p1, &na, &nb);
    int h2 = cog_geometry_face(t->geo, &p2, &nb, &na);
    if (!h1 || !h2)
        return COG_OK; /* §3.6 promises a crossing; a geometry that breaks it gets no shift */
    const cog_node *on[2] = {&na, &nb};
    cog_keep_planes(on, 2, p1.x);
    cog_keep_planes(on, 2, p2.x);
    s->stats->crossings++;
    double len = dist(na.x, nb.x);
    double t1 = dist(na.x, p1.x) / len, t2 = dist(na.x, p2.x) / len;
    cog_index ends[2] = {a, b};
    /* A crossing this close to an end already moved (it took another
     * crossing nearby) is left to it: inserted, the two points a tenth of
     * a voxel apart make a flat cell on the interface that no flip or
     * smoothing mends (sphere 48 x 48 x 22 at 0.6,0.6,1.3 mm: 13.3 degrees
     * after optimisation with 0.1 of the edge, 18.6 with this). */
    double near = fmax(0.1 * len, 0.2 * t->lat.fine);
    if (fabs(t2 - t1) * len <= 1e-6 * len) {
        /* One crossing: the nearer end moves, else the farther, else insert. */
        cog_index first = t1 <= 0.5 ? a : b, second = first == a ? b : a;
        if (is_free(t, first)) {
            move_node(s, first, p1.x, t->node_region[second]);
            return COG_OK;
        }
        return insert_point(ctx, s, p1.x, first, ends, 2, near);
    }
    /* Several crossings: each end takes the crossing nearest to it. */
    cog_status st = COG_OK;
    if (t1 <= 0.5 && is_free(t, a))
        move_node(s, a, p1.x, p1.region);
    else
        st = insert_point(ctx, s, p1.x, a, ends, 2, near);
    if (st != COG_OK)
        return st;
    if (t2 >= 0.5 && is_free(t, b))
        move_node(s, b, p2.x, p2.region);
    else
        st = insert_point(ctx, s, p2.x, b, ends, 2, near);
    return st;
}

/* Splits the edge from ijk a along axis d of exponent e (clamped to the
 * box) at hanging nodes. */
static cog_status walk_edge(cog_context *ctx, shift_state *s, const int32_t a[3], int d, int e)
{
    cog_octree *t = s->t;
    int32_t b[3] = {a[0], a[1], a[2]};
    b[d] += cog_lattice_len(&t->lat, d, e);
    cog_lattice_clamp(&t->lat, b);
    if (e > 0) {
        int32_t m[3] = {a[0], a[1], a[2]};
        m[d] += cog_lattice_len(&t->lat, d, e - 1);
        if (m[d] >= t->lat.n[d])
            return walk_edge(ctx, s, a, d, e - 1);
        if (cog_keymap_get(&t->node_of, cog_lattice_key(m[0], m[1], m[2])) != COG_NONE) {
            cog_status st = walk_edge(ctx, s, a, d, e - 1);
            return st == COG_OK ? walk_edge(ctx, s, m, d, e - 1) : st;
        }
    }
    cog_index na = cog_keymap_get(&t->node_of, cog_lattice_key(a[0], a[1], a[2]));
    cog_index nb = cog_keymap_get(&t->node_of, cog_lattice_key(b[0], b[1], b[2]));
    if (na == COG_NONE || nb == COG_NONE)
        return cog_fail(ctx, COG_ERR_INTERNAL, "mesher: a leaf edge has no node at its end");
    if (t->node_region[na] == t->node_region[nb])
        return COG_OK;
    bool added;
    cog_status st = cog_u64set_insert(ctx, &s->seen, ((uint64_t)(uint32_t)na << 2) | (uint64_t)d, &added);
    if (st != COG_OK || !added)
        return st;
    return shift_edge(ctx, s, na, nb);
}

static cog_index node_at(const cog_octree *t, const int32_t ijk[3])
{
    return cog_keymap_get(&t->node_of, cog_lattice_key(ijk[0], ijk[1], ijk[2]));
}

/* Triple point of triangle (n1, n2, n3) of distinct regions, via line. */
static int triangle_line(cog_octree *t, cog_index v1, cog_index v2, cog_index v3, double x[3])
{
    cog_index v[3] = {v1, v2, v3};
    for (int e = 0; e < 3; e++) {
        cog_index a = v[e], b = v[(e + 1) % 3], c = v[(e + 2) % 3];
        if (t->node_region[a] == t->node_region[b])
            continue;
        cog_node na, nb, nc, nf, ni;
        lattice_node(t, a, &na);
        lattice_node(t, b, &nb);
        lattice_node(t, c, &nc);
        cog_node_init(&nf, 0, 0, 0);
        cog_node_init(&ni, 0, 0, 0);
        t->face_calls++;
        if (!cog_geometry_face(t->geo, &nf, &na, &nb))
            continue;
        t->line_calls++;
        if (cog_geometry_line(t->geo, &ni, &nf, &na, &nb, &nc) == COG_HIT_INNER) {
            const cog_node *on[3] = {&na, &nb, &nc};
            cog_keep_planes(on, 3, ni.x);
            memcpy(x, ni.x, 3 * sizeof(double));
            return 1;
        }
    }
    return 0;
}

static int distinct(const int32_t *r, int n)
{
    int m = 0;
    for (int i = 0; i < n; i++) {
        int j = 0;
        while (j < i && r[j] != r[i])
            j++;
        m += j == i;
    }
    return m;
}

/* Rectangle with corners c[4] in cyclic order (lattice edge length len). */
static cog_status shift_rectangle(cog_context *ctx, shift_state *s, const cog_index c[4], double len)
{
    cog_octree *t = s->t;
    int32_t r[4];
    for (int i = 0; i < 4; i++)
        r[i] = t->node_region[c[i]];
    if (distinct(r, 4) < 3)
        return COG_OK;
    static const int tri[4][3] = {{0, 1, 2}, {0, 2, 3}, {1, 2, 3}, {0, 1, 3}};
    for (int k = 0; k < 4; k++) {
        int32_t rr[3] = {r[tri[k][0]], r[tri[k][1]], r[tri[k][2]]};
        if (distinct(rr, 3) < 3)
            continue;
        double x[3];
        if (triangle_line(t, c[tri[k][0]], c[tri[k][1]], c[tri[k][2]], x)) {
            s->stats->line_points++;
            return place(ctx, s, x, c, 4, fmax(0.1 * len, 0.2 * t->lat.fine));
        }
    }
    return COG_OK;
}

/* Cell with four or more regions at its corners: a boundary vertex. */
static cog_status shift_cell_vertex(cog_context *ctx, shift_state *s, const cog_index c[8], double len)
{
    cog_octree *t = s->t;
    int32_t r[8];
    for (int i = 0; i < 8; i++)
        r[i] = t->node_region[c[i]];
    if (distinct(r, 8) < 4)
        return COG_OK;
    /* The six tetrahedra of the cube around its diagonal 0-7. */
    static const int tets[6][4] = {{0, 1, 3, 7}, {0, 3, 2, 7}, {0, 2, 6, 7},
                                   {0, 6, 4, 7}, {0, 4, 5, 7}, {0, 5, 1, 7}};
    for (int k = 0; k < 6; k++) {
        cog_index v[4] = {c[tets[k][0]], c[tets[k][1]], c[tets[k][2]], c[tets[k][3]]};
        int32_t rr[4] = {r[tets[k][0]], r[tets[k][1]], r[tets[k][2]], r[tets[k][3]]};
        if (distinct(rr, 4) < 4)
            continue;
        /* A line point on one side of the tetrahedron, then the vertex call. */
        static const int side[4][4] = {{0, 1, 2, 3}, {0, 1, 3, 2}, {0, 2, 3, 1}, {1, 2, 3, 0}};
        for (int f = 0; f < 4; f++) {
            cog_index a = v[side[f][0]], b = v[side[f][1]], cc = v[side[f][2]], d = v[side[f][3]];
            int32_t fr[3] = {t->node_region[a], t->node_region[b], t->node_region[cc]};
            if (distinct(fr, 3) < 3)
                continue;
            cog_node n1, n2, n3, n4, nf, nl, nv;
            lattice_node(t, a, &n1);
            lattice_node(t, b, &n2);
            lattice_node(t, cc, &n3);
            lattice_node(t, d, &n4);
            cog_node_init(&nf, 0, 0, 0);
            cog_node_init(&nl, 0, 0, 0);
            cog_node_init(&nv, 0, 0, 0);
            const cog_node *e1 = &n1, *e2 = &n2, *e3 = &n3;
            if (n1.region == n2.region) {
                e1 = &n2;
                e2 = &n3;
                e3 = &n1;
            }
            t->face_calls++;
            if (!cog_geometry_face(t->geo, &nf, e1, e2))
                continue;
            t->line_calls++;
            if (cog_geometry_line(t->geo, &nl, &nf, e1, e2, e3) != COG_HIT_INNER)
                continue;
            t->vertex_calls++;
            if (cog_geometry_vertex(t->geo, &nv, &nl, e1, e2, e3, &n4) == COG_HIT_INNER) {
                s->stats->vertex_points++;
                return place(ctx, s, nv.x, c, 8, fmax(0.1 * len, 0.2 * t->lat.fine));
            }
        }
    }
    return COG_OK;
}

/* A node closer to a boundary than a small fraction of the finest cell
 * edge, yet on no crossing edge (the boundary passes by it tangentially),
 * is snapped onto it: left where it is, it would later ask for a boundary
 * point next to itself, a sliver in the making. */
static void snap_close_nodes(shift_state *s)
{
    cog_octree *t = s->t;
    const cog_lattice *L = &t->lat;
    cog_index n = t->nnode;
    for (cog_index v = 0; v < n; v++) {
        if (t->node_flags[v])
            continue;
        cog_node nv;
        lattice_node(t, v, &nv);
        for (int d = 0; d < L->dim; d++) {
            bool moved = false;
            for (int side = -1; side <= 1 && !moved; side += 2) {
                cog_node np, ni;
                double y[3] = {nv.x[0], nv.x[1], nv.x[2]};
                y[d] += side * 0.05 * L->fine;
                if (y[d] < L->lo[d] || y[d] > L->hi[d])
                    continue;
                cog_node_init(&np, y[0], y[1], y[2]);
                t->region_calls++;
                if (cog_geometry_region(t->geo, &np, &nv) == nv.region)
                    continue;
                cog_node_init(&ni, 0, 0, 0);
                t->face_calls++;
                if (cog_geometry_face(t->geo, &ni, &nv, &np)) {
                    const cog_node *on[2] = {&nv, &np};
                    cog_keep_planes(on, 2, ni.x);
                    move_node(s, v, ni.x, ni.region);
                    moved = true;
                }
            }
            if (moved)
                break;
        }
    }
}

/* Boundary points of different origin (a face shift, a triple point, an
 * insertion) can land a hair apart on the same spot: two mesh vertices
 * there make cells of no angle. Points closer than a hundredth of the
 * shortest finest cell edge are made one: the later moves exactly onto the
 * earlier (the Delaunay stage then drops it as a duplicate), triple and
 * inserted points (no single face beyond) taking precedence over face
 * points. A point within 0.3 of that edge of a kept triple or inserted
 * point is made one with it too: that point lies on every interface there,
 * and two line points of neighbouring rectangles a tenth of a voxel apart
 * made the worst cells of thin layers (abdomen 220 x 175 x 83, its capsule
 * thinner than a slice: cells under 20 degrees after optimisation 741 ->
 * 287; 0.2 gave 301, 0.4 381). Two face points are never moved that far:
 * they may lie on the two sides of a thin layer. Neighbours are found among the points sorted by
 * grid cell. */
typedef struct close_rec {
    uint64_t key;
    cog_index v;
} close_rec;

static int cmp_close(const void *a, const void *b)
{
    const close_rec *x = a, *y = b;
    if (x->key != y->key)
        return x->key < y->key ? -1 : 1;
    return x->v < y->v ? -1 : x->v > y->v;
}

static uint64_t close_key(const int64_t c[3])
{
    return ((uint64_t)(c[0] & 0x1fffff) << 42) | ((uint64_t)(c[1] & 0x1fffff) << 21) | (uint64_t)(c[2] & 0x1fffff);
}

static void close_cell(const cog_octree *t, const double *x, double off, double h, int64_t c[3])
{
    for (int d = 0; d < 3; d++)
        c[d] = d < t->lat.dim ? (int64_t)floor((x[d] + off - t->lat.lo[d]) / h) : 0;
}

static cog_status merge_close_points(cog_context *ctx, shift_state *s)
{
    cog_octree *t = s->t;
    const cog_lattice *L = &t->lat;
    double eps = 0.01 * L->fine, reach = 0.3 * L->fine;
    /* Grid cells of 2 reach: a point's reach-ball meets one or two per axis. */
    double h = 2 * reach;
    size_t n = 0;
    for (cog_index v = 0; v < t->nnode; v++)
        n += t->node_flags[v] != 0;
    if (n < 2)
        return COG_OK;
    cog_status st;
    close_rec *r = cog_alloc_array(ctx, n, sizeof *r, false, "boundary points", &st);
    cog_index *order = r ? cog_alloc_array(ctx, n, sizeof *order, false, "boundary points", &st) : NULL;
    uint8_t *kept = order ? cog_alloc_array(ctx, (size_t)t->nnode, 1, true, "boundary points", &st) : NULL;
    if (!kept) {
        free(r);
        free(order);
        return st;
    }
    size_t k = 0, first = 0;
    for (cog_index v = 0; v < t->nnode; v++) {
        if (!t->node_flags[v])
            continue;
        int64_t c[3];
        close_cell(t, t->node_xyz + 3 * (size_t)v, 0, h, c);
        r[k].key = close_key(c);
        r[k++].v = v;
    }
    qsort(r, n, sizeof *r, cmp_close);
    /* Precedence: points with no single face beyond first, then by index. */
    for (int pass = 0; pass < 2; pass++)
        for (cog_index v = 0; v < t->nnode; v++)
            if (t->node_flags[v] && (t->node_beyond[v] == COG_NONE) == (pass == 0))
                order[first++] = v;
    for (size_t i = 0; i < n; i++) {
        cog_index v = order[i];
        double *x = t->node_xyz + 3 * (size_t)v;
        int64_t c0[3], c1[3];
        close_cell(t, x, -reach, h, c0);
        close_cell(t, x, reach, h, c1);
        cog_index to = COG_NONE;
        for (int64_t qz = c0[2]; qz <= c1[2] && to == COG_NONE; qz++)
            for (int64_t qy = c0[1]; qy <= c1[1] && to == COG_NONE; qy++)
                for (int64_t qx = c0[0]; qx <= c1[0] && to == COG_NONE; qx++) {
                    int64_t q[3] = {qx, qy, qz};
                    close_rec key = {close_key(q), -1};
                    size_t lo = 0, hi = n;
                    while (lo < hi) {
                        size_t mid = lo + (hi - lo) / 2;
                        if (cmp_close(&r[mid], &key) < 0)
                            lo = mid + 1;
                        else
                            hi = mid;
                    }
                    for (size_t j = lo; j < n && r[j].key == key.key && to == COG_NONE; j++) {
                        cog_index w = r[j].v;
                        double d = w != v && kept[w] ? dist(x, t->node_xyz + 3 * (size_t)w) : INFINITY;
                        if (d < eps || (d < reach && t->node_beyond[w] == COG_NONE))
                            to = w;
                    }
                }
        if (to == COG_NONE) {
            kept[v] = 1;
            continue;
        }
        memcpy(x, t->node_xyz + 3 * (size_t)to, 3 * sizeof *x);
        s->stats->merged++;
    }
    free(r);
    free(order);
    free(kept);
    return COG_OK;
}

cog_status cog_shift(cog_context *ctx, cog_octree *t, cog_shift_stats *stats)
{
    memset(stats, 0, sizeof *stats);
    shift_state s = {.t = t, .stats = stats};
    const cog_lattice *L = &t->lat;
    int dim = L->dim, ncorner = 1 << dim;
    cog_status st = COG_OK;
    cog_index ncell = t->ncell;

    /* Faces. */
    for (cog_index c = 0; c < ncell && st == COG_OK; c++) {
        if (t->cell_child[c] != COG_NONE)
            continue;
        const int32_t *lo = t->cell_lo + 3 * (size_t)c;
        const int8_t *ex = t->cell_ex + 3 * (size_t)c;
        for (int q = 0; q < ncorner && st == COG_OK; q++) {
            int32_t a[3];
            for (int d = 0; d < 3; d++)
                a[d] = lo[d] + (d < dim && ((q >> d) & 1) ? cog_lattice_len(L, d, ex[d]) : 0);
            cog_lattice_clamp(L, a);
            for (int d = 0; d < dim && st == COG_OK; d++)
                if (!((q >> d) & 1))
                    st = walk_edge(ctx, &s, a, d, ex[d]);
        }
    }
    cog_u64set_free(&s.seen);

    /* Boundary lines: rectangles (2D: the cells) with three regions. */
    for (cog_index c = 0; c < ncell && st == COG_OK; c++) {
        if (t->cell_child[c] != COG_NONE)
            continue;
        const int32_t *lo = t->cell_lo + 3 * (size_t)c;
        const int8_t *ex = t->cell_ex + 3 * (size_t)c;
        int nrect = dim == 2 ? 1 : 6;
        for (int f = 0; f < nrect && st == COG_OK; f++) {
            int normal = dim == 2 ? 2 : f / 2, u = normal == 0 ? 1 : 0, v = normal == 2 ? 1 : 2;
            int32_t base[3] = {lo[0], lo[1], lo[2]};
            if (dim == 3 && (f & 1)) {
                /* The upper face of each axis belongs to the neighbour's lower
                 * face unless it is on the box boundary. */
                base[normal] += cog_lattice_len(L, normal, ex[normal]);
                if (base[normal] < L->n[normal])
                    continue;
            }
            int32_t p[4][3];
            for (int k = 0; k < 4; k++) {
                memcpy(p[k], base, sizeof base);
                if (k == 1 || k == 2)
                    p[k][u] += cog_lattice_len(L, u, ex[u]);
                if (k == 2 || k == 3)
                    p[k][v] += cog_lattice_len(L, v, ex[v]);
                cog_lattice_clamp(L, p[k]);
            }
            cog_index cn[4];
            bool ok = true;
            for (int k = 0; k < 4 && ok; k++)
                ok = (cn[k] = node_at(t, p[k])) != COG_NONE;
            if (!ok)
                continue;
            double len = fmin(L->unit[u] * cog_lattice_len(L, u, ex[u]), L->unit[v] * cog_lattice_len(L, v, ex[v]));
            st = shift_rectangle(ctx, &s, cn, len);
        }
    }

    /* Boundary vertices (3D). */
    for (cog_index c = 0; dim == 3 && c < ncell && st == COG_OK; c++) {
        if (t->cell_child[c] != COG_NONE)
            continue;
        cog_index cn[8];
        bool ok = true;
        for (int q = 0; q < 8 && ok; q++) {
            int32_t a[3];
            for (int d = 0; d < 3; d++)
                a[d] = t->cell_lo[3 * (size_t)c + d] + (((q >> d) & 1) ? cog_lattice_len(L, d, t->cell_ex[3 * (size_t)c + d]) : 0);
            cog_lattice_clamp(L, a);
            ok = (cn[q] = node_at(t, a)) != COG_NONE;
        }
        if (!ok)
            continue;
        double len = L->unit[0] * cog_lattice_len(L, 0, t->cell_ex[3 * (size_t)c]);
        for (int d = 1; d < 3; d++)
            len = fmin(len, L->unit[d] * cog_lattice_len(L, d, t->cell_ex[3 * (size_t)c + d]));
        st = shift_cell_vertex(ctx, &s, cn, len);
    }
    if (st == COG_OK)
        snap_close_nodes(&s);
    if (st == COG_OK)
        st = merge_close_points(ctx, &s);
    return st;
}
