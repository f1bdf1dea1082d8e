/*
 * test_mesh_geometry.c: a labelled mesh as the geometry (COG §2.6). On a
 * hand-built L of three unit cubes (labels 1, 2, 3, each cut into the six
 * tetrahedra of the Kuhn triangulation, some given in negative
 * orientation): point location against the analytic regions, points on
 * shared facets, edges and vertices by the tie rule, outside the mesh;
 * face calls against the analytic planes, through edges and vertices and
 * from points on an interface; labels_in_box as a superset of the truth;
 * bad meshes refused. Then remeshing: a mesh made by cogmesh from
 * data-synth shapes, remeshed through its mesh geometry, keeps each
 * label's volume within the approximation and its number of components
 * (3D and 2D), and carries point data barycentrically.
 */
#include <setjmp.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <cmocka.h>

#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "cogmesh.h"
#include "testlib_geometry.h"
#include "testlib_mesh.h"

/* The six tetrahedra of the Kuhn triangulation of the unit cube, by
 * corner numbers i + 2j + 4k (all along the diagonal 0 -> 7). */
static const int kuhn[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};

typedef struct lmesh {
    double xyz[3 * 27];
    cog_index cells[4 * 18];
    int32_t labels[18];
    cog_index npoint, ncell;
} lmesh;

static cog_index point_of(lmesh *l, double x, double y, double z)
{
    for (cog_index i = 0; i < l->npoint; i++)
        if (l->xyz[3 * i] == x && l->xyz[3 * i + 1] == y && l->xyz[3 * i + 2] == z)
            return i;
    l->xyz[3 * l->npoint] = x;
    l->xyz[3 * l->npoint + 1] = y;
    l->xyz[3 * l->npoint + 2] = z;
    return l->npoint++;
}

/* Cubes [0,1]^3 (label 1), [1,2]x[0,1]^2 (2), [0,1]x[1,2]x[0,1] (3): the
 * box is [0,2]x[0,2]x[0,1] and [1,2]x[1,2]x[0,1] is a hole in it. */
static void make_l(lmesh *l)
{
    memset(l, 0, sizeof *l);
    const double org[3][2] = {{0, 0}, {1, 0}, {0, 1}};
    for (int c = 0; c < 3; c++)
        for (int t = 0; t < 6; t++) {
            cog_index *v = l->cells + 4 * l->ncell;
            for (int k = 0; k < 4; k++) {
                int n = kuhn[t][k];
                v[k] = point_of(l, org[c][0] + (n & 1), org[c][1] + ((n >> 1) & 1), (n >> 2) & 1);
            }
            if ((t + c) % 2) {
                cog_index s = v[2];
                v[2] = v[3];
                v[3] = s;
            }
            l->labels[l->ncell++] = c + 1;
        }
}

static int32_t truth_l(const double x[3])
{
    if (x[2] < 0 || x[2] > 1 || x[0] < 0 || x[1] < 0 || x[0] > 2 || x[1] > 2)
        return 0;
    if (x[0] <= 1 && x[1] <= 1)
        return 1;
    if (x[1] <= 1)
        return 2;
    if (x[0] <= 1)
        return 3;
    return 0;
}

static cog_geometry *l_geometry(void)
{
    lmesh l;
    make_l(&l);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_geometry *g = NULL;
    cog_status st = cog_mesh_geometry_create(&ctx, 3, l.npoint, l.xyz, l.ncell, l.cells, l.labels, 0, &g);
    if (st != COG_OK)
        fail_msg("%s", ctx.message);
    return g;
}

static int32_t region_at(const cog_geometry *g, double x, double y, double z)
{
    cog_node n;
    cog_node_init(&n, x, y, z);
    return cog_geometry_region(g, &n, NULL);
}

static double dist3(const double a[3], const double b[3])
{
    return sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) + (a[2] - b[2]) * (a[2] - b[2]));
}

static void test_locate(void **state)
{
    (void)state;
    cog_geometry *g = l_geometry();
    const cog_mesh_geometry_info *info = cog_mesh_geometry_get_info(g);
    assert_non_null(info);
    assert_int_equal(info->cells, 18);
    assert_int_equal(info->nlabel, 3);
    for (int i = 0; i < 3; i++)
        assert_true(fabs(info->label_volume[i] - 1.0) < 1e-14);
    /* Interfaces: x = 1 and y = 1 between labels (2 + 2 triangles), and
     * the outer boundary of the L: 14 squares, 28 triangles. */
    assert_int_equal(info->interface_facets, 32);
    assert_int_equal(g->lo[0], 0);
    assert_int_equal(g->hi[1], 2);
    tg_rng r = {7};
    cog_node prev;
    cog_node_init(&prev, 0, 0, 0);
    for (int i = 0; i < 20000; i++) {
        double x[3] = {tg_range(&r, -0.2, 2.2), tg_range(&r, -0.2, 2.2), tg_range(&r, -0.2, 1.2)};
        cog_node n;
        cog_node_init(&n, x[0], x[1], x[2]);
        int32_t got = cog_geometry_region(g, &n, i % 2 ? &prev : NULL);
        if (got != truth_l(x))
            fail_msg("(%g, %g, %g): region %d, expected %d", x[0], x[1], x[2], (int)got, (int)truth_l(x));
        prev = n;
    }
    /* The tie rule: the smallest label of the closed cells holding x. */
    assert_int_equal(region_at(g, 1, 0.3, 0.6), 1);     /* facet between 1 and 2 */
    assert_int_equal(region_at(g, 1, 0.5, 0.5), 1);     /* on the facet's diagonal edge */
    assert_int_equal(region_at(g, 0.5, 1, 0.5), 1);     /* between 1 and 3 */
    assert_int_equal(region_at(g, 1, 1, 0.5), 1);       /* edge of 1, 2 and 3 */
    assert_int_equal(region_at(g, 1, 1, 1), 1);         /* vertex of all three */
    assert_int_equal(region_at(g, 2, 0.5, 0.5), 2);     /* outer boundary of 2 */
    assert_int_equal(region_at(g, 1.5, 1, 0.5), 2);     /* boundary of 2 facing the hole */
    assert_int_equal(region_at(g, 0.5, 0.5, 0.5), 1);   /* inner diagonal of a cube */
    assert_int_equal(region_at(g, 0.25, 0.5, 0.5), 1);  /* facet between two tetrahedra of 1 */
    assert_int_equal(region_at(g, 1.5, 1.5, 0.5), 0);   /* the hole, inside the box */
    assert_int_equal(region_at(g, 1.0000001, 1.0000001, 0.5), 0);
    assert_int_equal(region_at(g, 3, 0.5, 0.5), 0);     /* beyond the box */
    /* Locate: weights reproduce the point. */
    double x[3] = {1.3, 0.2, 0.7};
    cog_index v[4];
    double w[4];
    int inside;
    assert_true(cog_mesh_geometry_locate(g, x, COG_NONE, v, w, &inside) != COG_NONE);
    assert_int_equal(inside, 1);
    lmesh l;
    make_l(&l);
    for (int d = 0; d < 3; d++) {
        double s = 0;
        for (int k = 0; k < 4; k++)
            s += w[k] * l.xyz[3 * v[k] + d];
        assert_true(fabs(s - x[d]) < 1e-14);
    }
    double far[3] = {1.5, 1.5, 0.5};
    assert_true(cog_mesh_geometry_locate(g, far, COG_NONE, v, w, &inside) != COG_NONE);
    assert_int_equal(inside, 0);
    assert_true(w[0] >= 0 && w[1] >= 0 && w[2] >= 0 && w[3] >= 0);
    cog_geometry_free(g);
}

/* The analytic first change of truth_l along p -> q: candidate parameters
 * where the segment meets the planes x, y in {0, 1, 2}, z in {0, 1}. */
static int truth_face(const double p[3], const double q[3], double *t_out, int32_t *beyond)
{
    double ts[16];
    int n = 0;
    for (int d = 0; d < 3; d++)
        for (int c = 0; c <= (d == 2 ? 1 : 2); c++)
            if (q[d] != p[d]) {
                double t = (c - p[d]) / (q[d] - p[d]);
                if (t >= 0 && t <= 1)
                    ts[n++] = t;
            }
    for (int i = 0; i < n; i++)
        for (int j = i + 1; j < n; j++)
            if (ts[j] < ts[i]) {
                double s = ts[i];
                ts[i] = ts[j];
                ts[j] = s;
            }
    int32_t r0 = truth_l(p);
    for (int i = 0; i < n; i++) {
        double tn = i + 1 < n ? ts[i + 1] : 1, x[3];
        for (int d = 0; d < 3; d++)
            x[d] = p[d] + 0.5 * (ts[i] + tn) * (q[d] - p[d]);
        /* At the end itself the region is the end's (§3.6). */
        int32_t r = ts[i] >= 1 ? truth_l(q) : truth_l(x);
        if (r != r0 && (tn > ts[i] || ts[i] >= 1)) {
            *t_out = ts[i];
            *beyond = r;
            return 1;
        }
    }
    return 0;
}

static int face_of(const cog_geometry *g, const double p[3], const double q[3], cog_node *hit)
{
    cog_node a, b;
    cog_node_init(&a, p[0], p[1], p[2]);
    cog_node_init(&b, q[0], q[1], q[2]);
    cog_node_init(hit, 0, 0, 0);
    return cog_geometry_face(g, hit, &a, &b);
}

static void test_face(void **state)
{
    (void)state;
    cog_geometry *g = l_geometry();
    cog_node h;
    /* Across x = 1 at t = 1/2. */
    double p[3] = {0.5, 0.5, 0.5}, q[3] = {1.5, 0.3, 0.7};
    assert_int_equal(face_of(g, p, q, &h), 1);
    assert_true(h.x[0] == 1.0 && fabs(h.x[1] - 0.4) < 1e-15 && fabs(h.x[2] - 0.6) < 1e-15);
    assert_int_equal(h.region, 2);
    assert_true(h.face == cog_default_face_id(1, 2));
    /* Through the diagonal edge of the facet x = 1 (y = z). */
    double p2[3] = {0.5, 0.5, 0.5}, q2[3] = {1.5, 0.5, 0.5};
    assert_int_equal(face_of(g, p2, q2, &h), 1);
    assert_true(h.x[0] == 1.0 && h.x[1] == 0.5 && h.x[2] == 0.5);
    assert_int_equal(h.region, 2);
    /* Through the vertex (1, 0, 0) out of the mesh. */
    double p3[3] = {0.5, 0.5, 0.5}, q3[3] = {1.5, -0.5, -0.5};
    assert_int_equal(face_of(g, p3, q3, &h), 1);
    assert_true(h.x[0] == 1.0 && h.x[1] == 0.0 && h.x[2] == 0.0);
    assert_int_equal(h.region, 0);
    /* Inside one label across its inner facets: no crossing. */
    double p4[3] = {0.1, 0.2, 0.3}, q4[3] = {0.9, 0.8, 0.7};
    assert_int_equal(face_of(g, p4, q4, &h), 0);
    /* From outside, through the mesh. */
    double p5[3] = {-0.5, 0.5, 0.5}, q5[3] = {2.5, 0.5, 0.5};
    assert_int_equal(face_of(g, p5, q5, &h), 1);
    assert_true(h.x[0] == 0.0 && h.region == 1);
    /* Into the hole. */
    double p6[3] = {0.5, 1.5, 0.5}, q6[3] = {1.5, 1.5, 0.5};
    assert_int_equal(face_of(g, p6, q6, &h), 1);
    assert_true(h.x[0] == 1.0 && h.region == 0);
    /* Starting on the interface x = 1 (region 1 by the tie rule): into 2 the
     * crossing is the start itself, back into 1 there is none. */
    double p7[3] = {1, 0.4, 0.6}, q7[3] = {1.5, 0.4, 0.6}, r7[3] = {0.5, 0.4, 0.6};
    assert_int_equal(face_of(g, p7, q7, &h), 1);
    assert_true(h.x[0] == 1.0 && h.region == 2);
    assert_int_equal(face_of(g, p7, r7, &h), 0);
    /* Along the interface x = 1 and out of it at its end (y = 1: 3's side
     * and the hole's edge). */
    double p8[3] = {1, 0.3, 0.5}, q8[3] = {1, 1.7, 0.5};
    assert_int_equal(face_of(g, p8, q8, &h), 1);
    assert_true(h.region == 3 && fabs(h.x[1] - 1) < 1e-15);
    /* Random segments against the analytic planes; §3.6 every time. */
    tg_rng r = {11};
    int hits = 0;
    for (int i = 0; i < 20000; i++) {
        double a[3], b[3];
        for (int d = 0; d < 3; d++) {
            a[d] = tg_range(&r, -0.3, d == 2 ? 1.3 : 2.3);
            b[d] = tg_range(&r, -0.3, d == 2 ? 1.3 : 2.3);
        }
        /* Every fourth segment snapped to the lattice of half units, so
         * that edges and vertices are hit exactly. */
        if (i % 4 == 0)
            for (int d = 0; d < 3; d++) {
                a[d] = round(2 * a[d]) / 2;
                b[d] = round(2 * b[d]) / 2;
            }
        double t = 0;
        int32_t beyond = 0;
        int want = truth_face(a, b, &t, &beyond);
        int got = face_of(g, a, b, &h);
        if (truth_l(a) != truth_l(b) && !got)
            fail_msg("segment %d: regions %d and %d at the ends, no crossing", i, (int)truth_l(a), (int)truth_l(b));
        if (got != want)
            fail_msg("segment %d (%g %g %g)-(%g %g %g): crossing %d, expected %d", i, a[0], a[1], a[2], b[0], b[1],
                     b[2], got, want);
        if (!got)
            continue;
        hits++;
        double x[3], len = 0;
        for (int d = 0; d < 3; d++) {
            x[d] = a[d] + t * (b[d] - a[d]);
            len += (b[d] - a[d]) * (b[d] - a[d]);
        }
        double err = dist3(x, h.x) / (sqrt(len) > 1 ? sqrt(len) : 1);
        if (err > 1e-13 || h.region != beyond)
            fail_msg("segment %d: crossing (%g %g %g) region %d, expected (%g %g %g) region %d", i, h.x[0], h.x[1],
                     h.x[2], (int)h.region, x[0], x[1], x[2], (int)beyond);
    }
    assert_true(hits > 5000);
    cog_geometry_free(g);
}


static void test_labels_in_box(void **state)
{
    (void)state;
    cog_geometry *g = l_geometry();
    int32_t out[8], count;
    double lo[3] = {0.2, 0.2, 0.2}, hi[3] = {0.8, 0.8, 0.8};
    assert_int_equal(cog_geometry_labels_in_box(g, lo, hi, out, 8, &count), COG_OK);
    assert_int_equal(count, 1);
    assert_int_equal(out[0], 1);
    double lo2[3] = {0.8, 0.2, 0.2}, hi2[3] = {1.2, 0.8, 0.8};
    assert_int_equal(cog_geometry_labels_in_box(g, lo2, hi2, out, 8, &count), COG_OK);
    assert_int_equal(count, 2);
    assert_true(out[0] == 1 && out[1] == 2);
    double lo3[3] = {1.2, 1.2, 0.2}, hi3[3] = {1.8, 1.8, 0.8};
    assert_int_equal(cog_geometry_labels_in_box(g, lo3, hi3, out, 8, &count), COG_OK);
    assert_int_equal(count, 1);
    assert_int_equal(out[0], 0);
    /* Random boxes: every region at random points of the box is reported. */
    tg_rng r = {5};
    for (int i = 0; i < 2000; i++) {
        double a[3], b[3];
        for (int d = 0; d < 3; d++) {
            double u = tg_range(&r, -0.2, d == 2 ? 1.2 : 2.2), s = tg_range(&r, 0, 0.6);
            a[d] = u;
            b[d] = u + s;
        }
        assert_int_equal(cog_geometry_labels_in_box(g, a, b, out, 8, &count), COG_OK);
        for (int k = 0; k < 50; k++) {
            double x[3];
            for (int d = 0; d < 3; d++)
                x[d] = a[d] + tg_uniform(&r) * (b[d] - a[d]);
            int32_t want = truth_l(x);
            int found = 0;
            for (int32_t j = 0; j < count; j++)
                found |= out[j] == want;
            if (!found)
                fail_msg("box %d: region %d at (%g %g %g) not reported", i, (int)want, x[0], x[1], x[2]);
        }
    }
    cog_geometry_free(g);
}

static void test_bad_meshes(void **state)
{
    (void)state;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_geometry *g = NULL;
    double xyz[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, 1, 1, 1, 1, -1, -1, 1, 1, 1, 0};
    cog_index three[] = {0, 1, 2, 3, 0, 1, 2, 4, 0, 1, 2, 5};
    int32_t lab[] = {1, 2, 3};
    assert_int_equal(cog_mesh_geometry_create(&ctx, 3, 7, xyz, 3, three, lab, 0, &g), COG_ERR_FORMAT);
    assert_null(g);
    assert_non_null(strstr(ctx.message, "shared by 3 cells"));
    cog_index range[] = {0, 1, 2, 7};
    assert_int_equal(cog_mesh_geometry_create(&ctx, 3, 7, xyz, 1, range, lab, 0, &g), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "found 7"));
    /* A flat cell is dropped, the rest kept. */
    cog_index flat[] = {0, 1, 2, 6, 0, 1, 2, 3};
    assert_int_equal(cog_mesh_geometry_create(&ctx, 3, 7, xyz, 2, flat, lab, 0, &g), COG_OK);
    assert_int_equal(cog_mesh_geometry_get_info(g)->flat_cells, 1);
    assert_int_equal(cog_mesh_geometry_get_info(g)->cells, 1);
    assert_int_equal(region_at(g, 0.1, 0.1, 0.1), 2);
    cog_geometry_free(g);
    double nan_xyz[] = {0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0, NAN};
    assert_int_equal(cog_mesh_geometry_create(&ctx, 3, 4, nan_xyz, 1, three, lab, 0, &g), COG_ERR_FORMAT);
    assert_int_equal(cog_mesh_geometry_create(&ctx, 4, 4, xyz, 1, three, lab, 0, &g), COG_ERR_ARG);
    int32_t outside_label[] = {COG_LABEL_OUTSIDE};
    assert_int_equal(cog_mesh_geometry_create(&ctx, 3, 7, xyz, 1, three, outside_label, 0, &g), COG_ERR_FORMAT);
    assert_non_null(strstr(ctx.message, "domain boundary"));
    assert_null(cog_mesh_geometry_get_info(NULL));
}

/* Mesh of shape `name` made by cogmesh, then remeshed through its mesh
 * geometry with the interface size of its own interface edges: label
 * volumes within the approximation, components kept. */
static cog_mesh *mesh_image(const char *name, int nx, int ny, int nz, cog_synth_shape *truth)
{
    cog_labelgrid *grid;
    cog_geometry *geo;
    tg_synth(name, nx, ny, nz, NULL, NULL, truth, &grid, &geo);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = grid->spacing[d];
    o.face_table = grid;
    o.distance = nz > 1 ? COG_DISTANCE_AUTO : 0;
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh *m = NULL;
    cog_status st = cog_mesh_generate(&ctx, geo, &o, &m);
    if (st != COG_OK)
        fail_msg("%s: %s", name, ctx.message);
    cog_geometry_free(geo);
    cog_labelgrid_free(grid);
    return m;
}

/* Area (2D: length) of the boundary of label L in m. */
static double label_boundary(const cog_mesh *m, int32_t label)
{
    double a = 0;
    for (cog_index f = 0; f < m->nfacet; f++) {
        if (m->facet_labels[2 * f] != label && m->facet_labels[2 * f + 1] != label)
            continue;
        const double *p = m->xyz + 3 * (size_t)m->facets[m->dim * f], *q = m->xyz + 3 * (size_t)m->facets[m->dim * f + 1];
        if (m->dim == 2) {
            a += dist3(p, q);
            continue;
        }
        const double *s = m->xyz + 3 * (size_t)m->facets[3 * f + 2];
        double u[3], v[3];
        for (int d = 0; d < 3; d++) {
            u[d] = q[d] - p[d];
            v[d] = s[d] - p[d];
        }
        double c[3] = {u[1] * v[2] - u[2] * v[1], u[2] * v[0] - u[0] * v[2], u[0] * v[1] - u[1] * v[0]};
        a += 0.5 * sqrt(c[0] * c[0] + c[1] * c[1] + c[2] * c[2]);
    }
    return a;
}

static void remesh_case(const char *name, int nx, int ny, int nz)
{
    cog_synth_shape truth;
    cog_mesh *old = mesh_image(name, nx, ny, nz, &truth);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_geometry *g = NULL;
    cog_status st = cog_mesh_geometry_create(&ctx, old->dim, old->nvertex, old->xyz, old->ncell, old->cells,
                                             old->cell_label, 0, &g);
    if (st != COG_OK)
        fail_msg("%s: %s", name, ctx.message);
    const cog_mesh_geometry_info *info = cog_mesh_geometry_get_info(g);
    assert_int_equal(info->nlabel, old->nlabel);
    for (int32_t i = 0; i < old->nlabel; i++)
        assert_true(fabs(info->label_volume[i] - old->label_volume[i]) <= 1e-9 * old->label_volume[i]);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = info->interface_edge;
    o.distance = nz > 1 ? COG_DISTANCE_AUTO * info->interface_edge : 0;
    cog_mesh *m = NULL;
    st = cog_mesh_generate(&ctx, g, &o, &m);
    if (st != COG_OK)
        fail_msg("%s remeshed: %s", name, ctx.message);
    assert_int_equal(m->dim, old->dim);
    assert_int_equal(m->nlabel, old->nlabel);
    assert_int_equal(mesh_count_inverted(m), 0);
    const char *why = mesh_check_conforming(m);
    if (why)
        fail_msg("%s remeshed: %s", name, why);
    /* The approximation: a label's volume moves by at most its boundary
     * times the approximation distance (2D: the interface size, as there
     * is no distance), and the result is as near the analytic volume as
     * the first mesh within that. */
    double d = nz > 1 ? o.distance : info->interface_edge;
    for (int32_t i = 0; i < m->nlabel; i++) {
        int32_t L = m->label_value[i];
        assert_int_equal(L, old->label_value[i]);
        double bound = label_boundary(old, L) * d;
        double err = fabs(m->label_volume[i] - old->label_volume[i]);
        if (!(err <= bound))
            fail_msg("%s: label %d volume %g, the input mesh's %g: off by %g, more than %g", name, (int)L,
                     m->label_volume[i], old->label_volume[i], err, bound);
        /* and within a quarter of that bound of the first mesh's error */
        const cog_synth_label_truth *t = NULL;
        for (int32_t k = 0; k < truth.truth.nlabel; k++)
            if (truth.truth.label[k].label == L)
                t = &truth.truth.label[k];
        assert_non_null(t);
        double e0 = fabs(old->label_volume[i] - t->volume), e1 = fabs(m->label_volume[i] - t->volume);
        if (!(e1 <= e0 + 0.25 * bound))
            fail_msg("%s: label %d off the analytic volume %g by %g after remeshing, by %g before", name, (int)L,
                     t->volume, e1, e0);
        int32_t c0 = mesh_label_components(old, L), c1 = mesh_label_components(m, L);
        if (c0 != c1 || c1 != t->components)
            fail_msg("%s: label %d has %d components remeshed, %d before, %d in the shape", name, (int)L, (int)c1,
                     (int)c0, (int)t->components);
    }
    /* Point data carried over: a linear function is reproduced exactly at
     * every new vertex inside the old mesh. */
    double *val = malloc(sizeof *val * (size_t)old->nvertex);
    assert_non_null(val);
    for (cog_index v = 0; v < old->nvertex; v++)
        val[v] = 2 * old->xyz[3 * v] - 3 * old->xyz[3 * v + 1] + 0.5 * old->xyz[3 * v + 2] + 1;
    cog_index hint = COG_NONE;
    int64_t inside_n = 0;
    for (cog_index v = 0; v < m->nvertex; v++) {
        cog_index vert[4];
        double w[4];
        int inside;
        const double *x = m->xyz + 3 * (size_t)v;
        hint = cog_mesh_geometry_locate(g, x, hint, vert, w, &inside);
        assert_true(hint != COG_NONE);
        double s = 0;
        for (int k = 0; k <= m->dim; k++)
            s += w[k] * val[vert[k]];
        double want = 2 * x[0] - 3 * x[1] + 0.5 * x[2] + 1;
        if (inside && fabs(s - want) > 1e-6 * (1 + fabs(want)))
            fail_msg("%s: vertex %d value %g, expected %g", name, (int)v, s, want);
        inside_n += inside;
    }
    assert_true(inside_n >= m->nvertex - m->nvertex / 100);
    free(val);
    cog_mesh_free(m);
    cog_mesh_free(old);
    cog_geometry_free(g);
}

static void test_remesh_shells(void **state)
{
    (void)state;
    remesh_case("shells", 28, 28, 28);
}

static void test_remesh_touching(void **state)
{
    (void)state;
    remesh_case("touching", 32, 24, 24);
}

static void test_remesh_2d(void **state)
{
    (void)state;
    remesh_case("shells", 48, 40, 1);
}

/* The same mesh geometry answers the same way however it was given:
 * deterministic remeshing. */
static void test_deterministic(void **state)
{
    (void)state;
    cog_mesh *old = mesh_image("sphere", 20, 20, 20, NULL);
    cog_mesh *m[2] = {NULL, NULL};
    for (int k = 0; k < 2; k++) {
        cog_context ctx;
        cog_context_init(&ctx);
        cog_geometry *g = NULL;
        assert_int_equal(cog_mesh_geometry_create(&ctx, 3, old->nvertex, old->xyz, old->ncell, old->cells,
                                                  old->cell_label, 0, &g), COG_OK);
        cog_mesh_options o;
        cog_mesh_options_init(&o);
        assert_int_equal(cog_mesh_generate(&ctx, g, &o, &m[k]), COG_OK);
        cog_geometry_free(g);
    }
    assert_int_equal(m[0]->nvertex, m[1]->nvertex);
    assert_int_equal(m[0]->ncell, m[1]->ncell);
    assert_memory_equal(m[0]->xyz, m[1]->xyz, sizeof(double) * 3 * (size_t)m[0]->nvertex);
    assert_memory_equal(m[0]->cells, m[1]->cells, sizeof(cog_index) * 4 * (size_t)m[0]->ncell);
    cog_mesh_free(m[0]);
    cog_mesh_free(m[1]);
    cog_mesh_free(old);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_locate),        cmocka_unit_test(test_face),
        cmocka_unit_test(test_labels_in_box), cmocka_unit_test(test_bad_meshes),
        cmocka_unit_test(test_remesh_shells), cmocka_unit_test(test_remesh_touching),
        cmocka_unit_test(test_remesh_2d),     cmocka_unit_test(test_deterministic),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
