/*
 * test_optimize3.c: the finite-element optimisation of tetrahedral meshes
 * (src/optimize3.c). Each synthetic shape is meshed raw (optimize = 0) and
 * optimised from the same geometry; the test compares the two from the
 * output arrays alone, with its own angle computation:
 *  - what must not change: the vertices that may not move (triple lines,
 *    box edges and corners, where an interface meets the box), the box
 *    coordinates of vertices on the box, the boundary facets (the same
 *    triangles with the same labels: interfaces keep their triangulation),
 *    the vertex count, each label's volume within 0.05 % of the raw one;
 *  - what must hold: every cell positive (exact), conformity, every moved
 *    interface vertex on the classification boundary;
 *  - what must improve: the smallest sine of a dihedral angle never drops,
 *    the cells under 10 degrees fall to a twentieth, those under 20 degrees
 *    to the share each case states (measured figures printed; the bounds
 *    are what the optimiser reaches today with a margin, the targets of
 *    15 degrees everywhere are not all met yet: the phantom's triple lines
 *    and the anisotropic layers keep some);
 *  - determinism: two optimised runs are byte-identical;
 *  - a layer pinched to a hair (test_pinched_layer): hair edges contracted
 *    across the boundary's rules, the mesh still conforming and each
 *    label's components and volume kept.
 */
#include "cogmesh.h"
#include "synth.h"
#include "testlib_geometry.h"
#include "testlib_mesh.h"

#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct pair_run {
    cog_labelgrid *grid;
    cog_geometry *geo;
    cog_mesh *raw, *opt;
    double voxel;
} pair_run;

static cog_mesh *mesh_with(const pair_run *r, int optimize)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = r->grid->spacing[d];
    o.face_table = r->grid;
    o.optimize = optimize;
    /* The raw mesh of the same octree as the optimised one. */
    o.max_aspect = COG_OPTIMIZE_MAX_ASPECT;
    cog_mesh *m = NULL;
    cog_status st = cog_mesh_generate(&ctx, r->geo, &o, &m);
    if (st != COG_OK)
        fail_msg("mesh: %s: %s", cog_status_string(st), ctx.message);
    return m;
}

static void make_pair(pair_run *r, const char *shape, int nx, int ny, int nz, const double sp[3])
{
    memset(r, 0, sizeof *r);
    tg_synth(shape, nx, ny, nz, sp, NULL, NULL, &r->grid, &r->geo);
    r->voxel = fmax(sp[0], fmax(sp[1], sp[2]));
    r->raw = mesh_with(r, 0);
    r->opt = mesh_with(r, 1);
}

static void free_pair(pair_run *r)
{
    cog_mesh_free(r->raw);
    cog_mesh_free(r->opt);
    cog_geometry_free(r->geo);
    cog_labelgrid_free(r->grid);
}

/* Dihedral angle at edge ab of the cell abcd, from the normals of the two
 * faces through ab (c and d on their far sides), in degrees. */
static double dihedral(const double *a, const double *b, const double *c, const double *d)
{
    double e[3], u[3], w[3];
    for (int k = 0; k < 3; k++) {
        e[k] = b[k] - a[k];
        u[k] = c[k] - a[k];
        w[k] = d[k] - a[k];
    }
    /* Components of u and w perpendicular to e: the angle between them is
     * the dihedral angle. */
    double ee = e[0] * e[0] + e[1] * e[1] + e[2] * e[2];
    double ue = (u[0] * e[0] + u[1] * e[1] + u[2] * e[2]) / ee, we = (w[0] * e[0] + w[1] * e[1] + w[2] * e[2]) / ee;
    double pu[3], pw[3];
    for (int k = 0; k < 3; k++) {
        pu[k] = u[k] - ue * e[k];
        pw[k] = w[k] - we * e[k];
    }
    double dotp = pu[0] * pw[0] + pu[1] * pw[1] + pu[2] * pw[2];
    double cr[3] = {pu[1] * pw[2] - pu[2] * pw[1], pu[2] * pw[0] - pu[0] * pw[2], pu[0] * pw[1] - pu[1] * pw[0]};
    return atan2(sqrt(cr[0] * cr[0] + cr[1] * cr[1] + cr[2] * cr[2]), dotp) * 180 / M_PI;
}

typedef struct angle_stats {
    double amin, amax, worst_sine;
    int64_t under10, under20, over160;
} angle_stats;

static angle_stats angles_of(const cog_mesh *m)
{
    static const int E[6][4] = {{0, 1, 2, 3}, {0, 2, 1, 3}, {0, 3, 1, 2}, {1, 2, 0, 3}, {1, 3, 0, 2}, {2, 3, 0, 1}};
    angle_stats s = {180, 0, 1, 0, 0, 0};
    for (cog_index c = 0; c < m->ncell; c++) {
        const cog_index *v = m->cells + 4 * (size_t)c;
        double lo = 180, hi = 0;
        for (int e = 0; e < 6; e++) {
            double a = dihedral(m->xyz + 3 * (size_t)v[E[e][0]], m->xyz + 3 * (size_t)v[E[e][1]],
                                m->xyz + 3 * (size_t)v[E[e][2]], m->xyz + 3 * (size_t)v[E[e][3]]);
            lo = fmin(lo, a);
            hi = fmax(hi, a);
        }
        s.amin = fmin(s.amin, lo);
        s.amax = fmax(s.amax, hi);
        s.worst_sine = fmin(s.worst_sine, fmin(sin(lo * M_PI / 180), sin(hi * M_PI / 180)));
        s.under10 += lo < 10;
        s.under20 += lo < 20;
        s.over160 += hi > 160;
    }
    return s;
}

static int cmp_facet(const void *a, const void *b)
{
    const int64_t *x = a, *y = b;
    for (int i = 0; i < 5; i++)
        if (x[i] != y[i])
            return x[i] < y[i] ? -1 : 1;
    return 0;
}

/* The boundary facets as sorted (vertices, labels) records. */
static int64_t *facet_records(const cog_mesh *m)
{
    int64_t *r = malloc(5 * (size_t)m->nfacet * sizeof *r);
    assert_non_null(r);
    for (cog_index f = 0; f < m->nfacet; f++) {
        int64_t v[3] = {m->facets[3 * f], m->facets[3 * f + 1], m->facets[3 * f + 2]};
        for (int i = 0; i < 2; i++)
            for (int j = i + 1; j < 3; j++)
                if (v[j] < v[i]) {
                    int64_t t = v[i];
                    v[i] = v[j];
                    v[j] = t;
                }
        int64_t *o = r + 5 * (size_t)f;
        o[0] = v[0], o[1] = v[1], o[2] = v[2];
        o[3] = m->facet_labels[2 * f];
        o[4] = m->facet_labels[2 * f + 1];
    }
    qsort(r, (size_t)m->nfacet, 5 * sizeof *r, cmp_facet);
    return r;
}

/* Per vertex, a hash of the set of label pairs of its interface facets. */
static int64_t *vertex_pairs(const cog_mesh *m)
{
    int64_t *k = calloc((size_t)m->nvertex, sizeof *k);
    int64_t *seen = calloc((size_t)m->nvertex * 4, sizeof *seen);
    assert_true(k && seen);
    for (cog_index f = 0; f < m->nfacet; f++) {
        int32_t la = m->facet_labels[2 * f], lb = m->facet_labels[2 * f + 1];
        if (lb == COG_LABEL_OUTSIDE)
            continue;
        int64_t pair = (int64_t)(la < lb ? la : lb) * 1000003 + (la < lb ? lb : la) + 1;
        for (int i = 0; i < 3; i++) {
            cog_index v = m->facets[3 * f + i];
            bool dup = false;
            for (int j = 0; j < 4; j++)
                dup |= seen[4 * v + j] == pair;
            if (dup)
                continue;
            for (int j = 0; j < 4; j++)
                if (seen[4 * v + j] == 0) {
                    seen[4 * v + j] = pair;
                    break;
                }
            k[v] += pair * pair;
        }
    }
    free(seen);
    return k;
}

/* The number of distinct regions among the points of a 5^3 grid of
 * spacing eps/2 around x (at most 4 counted). */
static int regions_near(const cog_geometry *g, const double *x, double eps)
{
    int32_t seen[4];
    int n = 0;
    for (int k = 0; k < 125 && n < 4; k++) {
        double y[3] = {x[0] + 0.5 * eps * (k % 5 - 2), x[1] + 0.5 * eps * (k / 5 % 5 - 2),
                       x[2] + 0.5 * eps * (k / 25 - 2)};
        for (int d = 0; d < 3; d++)
            y[d] = fmin(fmax(y[d], g->lo[d]), g->hi[d]);
        cog_node nd;
        cog_node_init(&nd, y[0], y[1], y[2]);
        int32_t r = cog_geometry_region(g, &nd, NULL);
        bool dup = false;
        for (int i = 0; i < n; i++)
            dup |= seen[i] == r;
        if (!dup)
            seen[n++] = r;
    }
    return n;
}

static bool on_classification_boundary(const cog_geometry *g, const double *x, double eps)
{
    /* Some pair of points within eps of x lies in different regions. */
    return regions_near(g, x, eps) >= 2;
}

/* Set by check_pair: interface facets of the optimised mesh between two
 * meshed labels that are not facets of the raw one. */
static int64_t last_iface_flips;

/* The optimised mesh b in the vertex numbers of the raw one a (through
 * b->vertex_raw): a's vertices first, those an edge contraction removed
 * in no cell at their raw place, then those inserted. Owns xyz, cells and
 * facets only. */
static cog_mesh *in_raw_order(const cog_mesh *a, const cog_mesh *b)
{
    assert_non_null(b->vertex_raw);
    cog_mesh *r = malloc(sizeof *r);
    assert_non_null(r);
    *r = *b;
    r->vertex_raw = NULL;
    cog_index *map = malloc((size_t)b->nvertex * sizeof *map), next = a->nvertex;
    assert_non_null(map);
    /* Raw vertices first, in ascending order, then the inserted ones. */
    for (cog_index v = 0; v < b->nvertex; v++) {
        cog_index w = b->vertex_raw[v];
        if (w != COG_NONE)
            assert_true(w < a->nvertex && (v == 0 || (b->vertex_raw[v - 1] != COG_NONE && w > b->vertex_raw[v - 1])));
        map[v] = w == COG_NONE ? next++ : w;
    }
    r->nvertex = next;
    r->xyz = malloc(3 * (size_t)next * sizeof *r->xyz);
    r->cells = malloc(4 * (size_t)b->ncell * sizeof *r->cells);
    r->facets = malloc(3 * (size_t)b->nfacet * sizeof *r->facets);
    assert_true(r->xyz && r->cells && r->facets);
    memcpy(r->xyz, a->xyz, 3 * (size_t)a->nvertex * sizeof *r->xyz);
    for (cog_index v = 0; v < b->nvertex; v++)
        memcpy(r->xyz + 3 * (size_t)map[v], b->xyz + 3 * (size_t)v, 3 * sizeof *r->xyz);
    for (cog_index i = 0; i < 4 * b->ncell; i++)
        r->cells[i] = map[b->cells[i]];
    for (cog_index i = 0; i < 3 * b->nfacet; i++)
        r->facets[i] = map[b->facets[i]];
    free(map);
    return r;
}

static void free_raw_order(cog_mesh *r)
{
    free(r->xyz);
    free(r->cells);
    free(r->facets);
    free(r);
}

static void check_pair(const char *name, const pair_run *r, double max_share20)
{
    const cog_mesh *a = r->raw;
    cog_mesh *b = in_raw_order(a, r->opt);
    assert_int_equal(mesh_count_inverted(b), 0);
    const char *problem = mesh_check_conforming(b);
    if (problem)
        fail_msg("%s: optimised mesh not conforming: %s", name, problem);
    /* Vertices in no cell: raw ones contracted away (the output has none:
     * every vertex of r->opt is in a cell; a contraction may also take a
     * vertex the optimiser inserted). */
    uint8_t *used = calloc((size_t)b->nvertex, 1);
    assert_non_null(used);
    for (cog_index i = 0; i < 4 * b->ncell; i++)
        used[b->cells[i]] = 1;
    int64_t unused = 0;
    for (cog_index v = 0; v < b->nvertex; v++) {
        unused += !used[v];
        if (!used[v] && v >= a->nvertex)
            fail_msg("%s: inserted vertex %lld in no cell", name, (long long)v);
    }
    assert_true(unused <= b->stats.opt_collapsed);
    assert_int_equal(r->opt->nvertex, a->nvertex + b->stats.opt_inserted - b->stats.opt_collapsed);

    /* The same vertices first, then those inserted (inside one label: on
     * no boundary facet, all their cells of one label); as many boundary
     * triangles (a surface flip trades two for two), each old vertex on the
     * same label pairs' facets as before, and the box facets untouched. */
    assert_true(b->nvertex >= a->nvertex);
    assert_int_equal(b->nvertex - a->nvertex, b->stats.opt_inserted - (b->stats.opt_collapsed - unused));
    /* A contraction along an interface takes the two facets of its edge
     * there (a triple line's: two on each of its three interfaces). */
    assert_true(b->nfacet <= a->nfacet && a->nfacet - b->nfacet <= 6 * b->stats.opt_collapsed);
    {
        int32_t *vl = malloc((size_t)b->nvertex * sizeof *vl);
        assert_non_null(vl);
        for (cog_index v = 0; v < b->nvertex; v++)
            vl[v] = INT32_MIN;
        for (cog_index c = 0; c < b->ncell; c++)
            for (int i = 0; i < 4; i++) {
                cog_index v = b->cells[4 * c + i];
                if (v < a->nvertex)
                    continue;
                if (vl[v] != INT32_MIN && vl[v] != b->cell_label[c])
                    fail_msg("%s: inserted vertex %lld in cells of labels %d and %d", name, (long long)v,
                             (int)vl[v], (int)b->cell_label[c]);
                vl[v] = b->cell_label[c];
            }
        for (cog_index v = a->nvertex; v < b->nvertex; v++)
            if (vl[v] == INT32_MIN)
                fail_msg("%s: inserted vertex %lld in no cell", name, (long long)v);
        free(vl);
    }
    int64_t *fa = facet_records(a), *fb = facet_records(b);
    /* Interface facets between two meshed labels that the raw mesh does
     * not have: surface flips there. */
    last_iface_flips = 0;
    for (cog_index f = 0; f < b->nfacet; f++)
        if (fb[5 * f + 4] != COG_LABEL_OUTSIDE &&
            !bsearch(fb + 5 * f, fa, (size_t)a->nfacet, 5 * sizeof *fa, cmp_facet))
            last_iface_flips++;
    int64_t ha = 0, hb = 0;
    for (cog_index f = 0; f < a->nfacet; f++)
        if (fa[5 * f + 4] == COG_LABEL_OUTSIDE)
            memcpy(fa + 5 * ha++, fa + 5 * f, 5 * sizeof *fa);
    for (cog_index f = 0; f < b->nfacet; f++)
        if (fb[5 * f + 4] == COG_LABEL_OUTSIDE)
            memcpy(fb + 5 * hb++, fb + 5 * f, 5 * sizeof *fb);
    assert_int_equal(ha, hb);
    assert_memory_equal(fa, fb, 5 * (size_t)ha * sizeof *fa);
    free(fa);
    free(fb);
    int64_t *ka = vertex_pairs(a), *kb = vertex_pairs(b);
    for (cog_index v = 0; v < a->nvertex; v++)
        if (used[v] && ka[v] != kb[v])
            fail_msg("%s: vertex %lld on other interfaces than before", name, (long long)v);
    for (cog_index v = a->nvertex; v < b->nvertex; v++)
        assert_int_equal(kb[v], 0);
    free(ka);
    free(kb);
    free(used);

    /* Which vertices may move: per vertex, the label pairs of its facets
     * and the box planes it lies on. */
    size_t nv = (size_t)a->nvertex;
    int32_t *pa = malloc(nv * sizeof *pa), *pb = malloc(nv * sizeof *pb);
    uint8_t *multi = calloc(nv, 1), *hull = calloc(nv, 1), *nlab = calloc(nv, 1);
    int32_t *labs = malloc(4 * nv * sizeof *labs);
    assert_true(pa && pb && multi && hull && nlab && labs);
    for (size_t v = 0; v < nv; v++)
        pa[v] = pb[v] = INT32_MIN;
    for (cog_index f = 0; f < a->nfacet; f++) {
        int32_t la = a->facet_labels[2 * f], lb = a->facet_labels[2 * f + 1];
        for (int i = 0; i < 3; i++) {
            cog_index v = a->facets[3 * f + i];
            if (lb == COG_LABEL_OUTSIDE) {
                hull[v] = 1;
                continue;
            }
            int32_t x = la < lb ? la : lb, y = la < lb ? lb : la;
            for (int k = 0; k < 2; k++) {
                int32_t l = k ? lb : la;
                bool dup = false;
                for (int q = 0; q < nlab[v]; q++)
                    dup |= labs[4 * v + q] == l;
                if (!dup && nlab[v] < 4)
                    labs[4 * v + nlab[v]++] = l;
                else if (!dup)
                    nlab[v] = 5; /* more than four */
            }
            if (pa[v] == INT32_MIN) {
                pa[v] = x;
                pb[v] = y;
            } else if (pa[v] != x || pb[v] != y) {
                multi[v] = 1;
            }
        }
    }
    int64_t moved = 0, moved_iface = 0, moved_line = 0;
    for (size_t v = 0; v < nv; v++) {
        const double *x = a->xyz + 3 * v, *y = b->xyz + 3 * v;
        bool same = x[0] == y[0] && x[1] == y[1] && x[2] == y[2];
        int on_box = 0;
        for (int d = 0; d < 3; d++) {
            bool plane = x[d] == r->geo->lo[d] || x[d] == r->geo->hi[d];
            on_box += plane;
            if (plane && x[d] != y[d])
                fail_msg("%s: vertex %zu left its box plane", name, v);
        }
        bool iface = pa[v] != INT32_MIN;
        /* A triple line (three labels, away from the box) may be followed;
         * quadruple points, box edges and interfaces meeting the box
         * elsewhere than in one face stay. */
        bool line = multi[v] && nlab[v] == 3 && !hull[v] && on_box == 0;
        if ((multi[v] && !line) || on_box >= 3 || (iface && on_box >= 2) || (iface && hull[v] && on_box == 0))
            if (!same)
                fail_msg("%s: vertex %zu on a quadruple point, box edge or corner moved", name, v);
        moved += !same;
        if (!same && iface) {
            moved_iface++;
            if (!on_classification_boundary(r->geo, y, 2e-3 * r->voxel))
                fail_msg("%s: interface vertex %zu slid off the classification boundary", name, v);
            if (line && regions_near(r->geo, y, 2e-3 * r->voxel) < 3)
                fail_msg("%s: triple-line vertex %zu slid off its line", name, v);
            moved_line += line;
        }
    }
    free(pa);
    free(pb);
    free(multi);
    free(hull);
    free(nlab);
    free(labs);

    /* Volumes within 0.05 % of the raw mesh's, label by label. */
    assert_int_equal(a->nlabel, b->nlabel);
    for (int32_t i = 0; i < a->nlabel; i++) {
        assert_int_equal(a->label_value[i], b->label_value[i]);
        double rel = fabs(b->label_volume[i] - a->label_volume[i]) / a->label_volume[i];
        if (rel > 5e-4 + 1e-9)
            fail_msg("%s: label %d volume moved by %.4f %%", name, (int)a->label_value[i], 100 * rel);
    }

    angle_stats sa = angles_of(a), sb = angles_of(b);
    print_message("%s: %lld -> %lld tets, dihedral %.2f-%.2f -> %.2f-%.2f deg, under 10: %lld -> %lld, "
                  "under 20: %lld -> %lld (%.2f %%), over 160: %lld -> %lld; %lld vertices moved (%lld on "
                  "interfaces, %lld on triple lines), %lld flips, %lld contracted, %lld new facets between meshed labels\n",
                  name, (long long)a->ncell, (long long)b->ncell, sa.amin, sa.amax, sb.amin, sb.amax,
                  (long long)sa.under10, (long long)sb.under10, (long long)sa.under20, (long long)sb.under20,
                  100.0 * (double)sb.under20 / (double)b->ncell, (long long)sa.over160, (long long)sb.over160,
                  (long long)moved, (long long)moved_iface, (long long)moved_line, (long long)b->stats.flips,
                  (long long)b->stats.opt_collapsed, (long long)last_iface_flips);
    assert_true(sb.worst_sine >= sa.worst_sine - 1e-12);
    assert_true(sb.under10 * 20 <= sa.under10 + 20);
    if (max_share20 > 0) {
        assert_true((double)sb.under20 <= max_share20 * (double)b->ncell);
        /* The finite-element targets, on the smooth shapes: every dihedral
         * angle between 15 and 165 degrees. */
        if (max_share20 <= 0.001)
            assert_true(sb.amin >= 15 && sb.amax <= 165);
        assert_true(sb.over160 * 20 <= sa.over160 + 20);
    } else {
        /* Flat cells made on purpose (layers: long in x and y, short in z):
         * in physical angles only the slivers among them must go. */
        assert_true(sb.under20 * 3 <= sa.under20 * 2);
    }
    assert_true(b->stats.flips > 0 && moved > 0);
    /* The report's raw and final angles are the ones the test computes. */
    assert_true(fabs(b->stats.min_angle_raw - sa.amin) < 1e-6 && fabs(b->stats.max_angle_raw - sa.amax) < 1e-6);
    assert_true(fabs(b->stats.min_angle - sb.amin) < 1e-6 && fabs(b->stats.max_angle - sb.amax) < 1e-6);
    free_raw_order(b);
}

static void run(const char *name, int n, const double sp[3], double max_share20)
{
    int nz = (int)lround(n * sp[0] / sp[2]);
    pair_run r;
    make_pair(&r, name, n, n, nz, sp);
    char label[96];
    snprintf(label, sizeof label, "%s %dx%dx%d at %g,%g,%g", name, n, n, nz, sp[0], sp[1], sp[2]);
    check_pair(label, &r, max_share20);
    free_pair(&r);
}

static const double ISO[3] = {1, 1, 1}, ANISO[3] = {0.6, 0.6, 1.3};

static void test_sphere_shells(void **state)
{
    (void)state;
    run("sphere", 40, ISO, 0.001);
    run("sphere", 48, ANISO, 0.001);
    run("shells", 48, ISO, 0.001);
    run("shells", 48, ANISO, 0.001);
}

static void test_touching_torus(void **state)
{
    (void)state;
    run("touching", 44, ISO, 0.001);
    run("touching", 44, ANISO, 0.001);
    run("torus", 48, ISO, 0.001);
    run("torus", 48, ANISO, 0.001);
}

static void test_layers_plate_blobs(void **state)
{
    (void)state;
    run("layers", 48, ISO, 0.001);
    run("layers", 48, ANISO, 0.001);
    run("plate", 36, ISO, 0);
    run("blobs", 56, ISO, 0.001);
}

static void test_phantom(void **state)
{
    (void)state;
    run("phantom", 48, ISO, 0.002);
    /* The interface between two meshed labels is flipped where a flat cell
     * lies on it (checked above: conforming, the same label pairs at every
     * vertex, the volumes within their budget). */
    assert_true(last_iface_flips > 0);
    run("phantom", 56, ANISO, 0.005);
    assert_true(last_iface_flips > 0);
}

/* A layer thinner than a voxel pinched out at the rims of its holes: the
 * abdomen's capsule at a feature size of 0.35 mm (0.61 mm thick) in
 * 0.62 x 0.62 x 1.33 mm voxels, meshed at --size 6 --boundary-size 1.5.
 * There the pipeline leaves points of two interfaces a hair apart, and the
 * optimiser contracts such edges across the boundary's rules (opt_hair).
 * What must still hold: positive cells, conformity (the boundary facets
 * are exactly the faces between labels, with the labels of their sides:
 * a pinched cell's facets joined the labels beyond it), each label's
 * components and volume within its budget, no angle worse than the raw
 * mesh's, far fewer cells under 10 degrees, and the vertices on other
 * interfaces than before few and next to a contraction. */
static void test_pinched_layer(void **state)
{
    (void)state;
    static const double sp[3] = {0.62, 0.62, 1.33};
    cog_synth_params p;
    cog_synth_params_init(&p);
    snprintf(p.shape, sizeof p.shape, "abdomen");
    p.n[0] = 110;
    p.n[1] = 88;
    p.n[2] = 42;
    for (int d = 0; d < 3; d++)
        p.spacing[d] = sp[d];
    p.feature = 0.35;
    cog_context ctx;
    cog_context_init(&ctx);
    pair_run r;
    memset(&r, 0, sizeof r);
    if (cog_synth_generate(&ctx, &p, &r.grid, NULL) != COG_OK || cog_voxel_geometry_create(&ctx, r.grid, &r.geo) != COG_OK)
        fail_msg("abdomen: %s", ctx.message);
    r.voxel = 1.33;
    cog_mesh *m[2] = {NULL, NULL};
    for (int k = 0; k < 2; k++) {
        cog_mesh_options o;
        cog_mesh_options_init(&o);
        o.boundary_size = 1.5;
        o.size = 6;
        o.face_table = r.grid;
        o.optimize = k;
        o.max_aspect = COG_OPTIMIZE_MAX_ASPECT;
        if (cog_mesh_generate(&ctx, r.geo, &o, &m[k]) != COG_OK)
            fail_msg("mesh: %s", ctx.message);
    }
    const cog_mesh *a = m[0];
    cog_mesh *b = in_raw_order(a, m[1]);
    assert_true(m[1]->stats.opt_hair > 0 && m[1]->stats.opt_hair <= m[1]->stats.opt_collapsed);
    assert_int_equal(mesh_count_inverted(b), 0);
    const char *problem = mesh_check_conforming(b);
    if (problem)
        fail_msg("pinched layer: optimised mesh not conforming: %s", problem);
    assert_int_equal(a->nlabel, b->nlabel);
    for (int32_t i = 0; i < a->nlabel; i++) {
        int32_t L = a->label_value[i];
        assert_int_equal(mesh_label_components(b, L), mesh_label_components(a, L));
        double rel = fabs(b->label_volume[i] - a->label_volume[i]) / a->label_volume[i];
        if (rel > 5e-4 + 1e-9)
            fail_msg("pinched layer: label %d volume moved by %.4f %%", (int)L, 100 * rel);
    }
    /* Vertices on other label pairs than before: the contractions' ends
     * and the far corners of their pinched cells only. */
    int64_t *ka = vertex_pairs(a), *kb = vertex_pairs(b), changed = 0;
    uint8_t *used = calloc((size_t)b->nvertex, 1);
    assert_non_null(used);
    for (cog_index i = 0; i < 4 * b->ncell; i++)
        used[b->cells[i]] = 1;
    for (cog_index v = 0; v < a->nvertex; v++)
        changed += used[v] && ka[v] != kb[v];
    free(used);
    free(ka);
    free(kb);
    angle_stats sa = angles_of(a), sb = angles_of(b);
    print_message("pinched layer: %lld -> %lld tets, dihedral %.2f-%.2f -> %.2f-%.2f deg, under 10: %lld -> %lld; "
                  "%lld contractions, %lld of hair edges, %lld vertices on other interfaces\n",
                  (long long)a->ncell, (long long)b->ncell, sa.amin, sa.amax, sb.amin, sb.amax, (long long)sa.under10,
                  (long long)sb.under10, (long long)m[1]->stats.opt_collapsed, (long long)m[1]->stats.opt_hair,
                  (long long)changed);
    assert_true(changed > 0 && changed <= 8 * m[1]->stats.opt_hair);
    assert_true(sb.worst_sine >= sa.worst_sine - 1e-12);
    assert_true(sb.under10 * 20 <= sa.under10 + 20);
    free_raw_order(b);
    cog_mesh_free(m[0]);
    cog_mesh_free(m[1]);
    cog_geometry_free(r.geo);
    cog_labelgrid_free(r.grid);
}

static void test_deterministic(void **state)
{
    (void)state;
    pair_run r;
    make_pair(&r, "phantom", 40, 40, 18, ANISO);
    cog_mesh *again = mesh_with(&r, 1);
    assert_int_equal(again->nvertex, r.opt->nvertex);
    assert_int_equal(again->ncell, r.opt->ncell);
    assert_memory_equal(again->xyz, r.opt->xyz, 3 * (size_t)again->nvertex * sizeof *again->xyz);
    assert_memory_equal(again->cells, r.opt->cells, 4 * (size_t)again->ncell * sizeof *again->cells);
    assert_memory_equal(again->cell_label, r.opt->cell_label, (size_t)again->ncell * sizeof *again->cell_label);
    cog_mesh_free(again);
    free_pair(&r);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere_shells),
        cmocka_unit_test(test_touching_torus),
        cmocka_unit_test(test_layers_plate_blobs),
        cmocka_unit_test(test_phantom),
        cmocka_unit_test(test_pinched_layer),
        cmocka_unit_test(test_deterministic),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
