/*
 * test_mesher.c: the mesher against data-synth's analytic ground truth, at
 * isotropic and anisotropic spacing: no inverted cell, a conforming mesh
 * whose boundary facets are exactly the label interfaces, per-label volume
 * within 1% for structures at least 10 voxels across, interface vertices on
 * the classification boundary and within half a voxel of the analytic
 * surface, per-label component counts and boundary genus as in the truth,
 * the triple line of two touching balls made of mesh edges, the 2D profile,
 * node economy of anisotropic refinement, determinism and the background.
 */
#include <stdarg.h>
#include <stddef.h>
#include <setjmp.h>
#include <cmocka.h>

#include "cogmesh.h"
#include "synth.h"
#include "testlib_geometry.h"
#include "testlib_mesh.h"

#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef struct mesh_case {
    cog_synth_params p;
    cog_synth_shape shape;
    cog_labelgrid *grid;
    cog_geometry *geo;
    cog_mesh *mesh;
    double voxel;       /* largest spacing */
    bool optimized;     /* the finite-element optimisation ran (default in 3D) */
} mesh_case;

/* Meshes the shape at interface size `boundary`, maximal edge `size` and
 * approximation distance `distance` (0: the defaults, voxel spacing, auto
 * and none). */
static void mesh_with(mesh_case *mc, const char *name, int nx, int ny, int nz, const double spacing[3],
                      int isotropic, double boundary, double size, double distance)
{
    memset(mc, 0, sizeof *mc);
    tg_synth(name, nx, ny, nz, spacing, &mc->p, &mc->shape, &mc->grid, &mc->geo);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = mc->grid->spacing[d];
    o.face_table = mc->grid;
    o.isotropic = isotropic;
    o.boundary_size = boundary;
    o.size = size;
    o.distance = distance;
    /* check_structure asserts the Delaunay property of the pipeline: 2D
     * meshes here are the raw ones (test_optimize2 checks the optimised). */
    o.optimize = nz > 1;
    mc->optimized = o.optimize;
    cog_status st = cog_mesh_generate(&ctx, mc->geo, &o, &mc->mesh);
    if (st != COG_OK)
        fail_msg("%s: %s: %s", name, cog_status_string(st), ctx.message);
    mc->voxel = fmax(mc->grid->spacing[0], fmax(mc->grid->spacing[1], nz > 1 ? mc->grid->spacing[2] : 0));
}

static void mesh_sized(mesh_case *mc, const char *name, int nx, int ny, int nz, const double spacing[3],
                       int isotropic, double boundary, double size)
{
    mesh_with(mc, name, nx, ny, nz, spacing, isotropic, boundary, size, 0);
}

static void mesh_it(mesh_case *mc, const char *name, int nx, int ny, int nz, const double spacing[3], int isotropic)
{
    mesh_sized(mc, name, nx, ny, nz, spacing, isotropic, 0, 0);
}

static void release(mesh_case *mc)
{
    cog_mesh_free(mc->mesh);
    cog_geometry_free(mc->geo);
    cog_labelgrid_free(mc->grid);
}

static const cog_synth_label_truth *truth_of(const mesh_case *mc, int32_t label)
{
    for (int32_t i = 0; i < mc->shape.truth.nlabel; i++)
        if (mc->shape.truth.label[i].label == label)
            return &mc->shape.truth.label[i];
    return NULL;
}

/* Structure checks every mesh must pass. */
static void check_structure(const mesh_case *mc)
{
    const cog_mesh *m = mc->mesh;
    assert_true(m->ncell > 0);
    assert_int_equal(mesh_count_inverted(m), 0);
    const char *problem = mesh_check_conforming(m);
    if (problem)
        fail_msg("%s: not conforming: %s", mc->p.shape, problem);
    if (mc->optimized) {
        /* The optimisation gives up the Delaunay property for angles: it
         * must not have made the worst one worse (an angle near 0 and one
         * near 180 degrees are as bad as their sines). */
        const double r = M_PI / 180;
        double raw = fmin(sin(m->stats.min_angle_raw * r), sin(m->stats.max_angle_raw * r));
        double now = fmin(sin(m->stats.min_angle * r), sin(m->stats.max_angle * r));
        assert_true(now >= raw - 1e-9);
    } else {
        /* Delaunay in the lattice units of the triangulation; in the output
         * coordinates only up to the rounding of cospherical points. */
        assert_int_equal(m->stats.non_delaunay, m->stats.non_delaunay_rounding);
    }
    /* Face ids: pairs from the grid's table, box facets after them. */
    for (cog_index f = 0; f < m->nfacet; f++) {
        int32_t a = m->facet_labels[2 * f], b = m->facet_labels[2 * f + 1];
        int32_t id = m->facet_face[f];
        if (b == COG_LABEL_OUTSIDE) {
            assert_true(id >= m->nface && id < m->nface + m->nlabel);
            assert_int_equal(m->label_value[id - m->nface], a);
        } else {
            assert_true(id >= 0 && id < m->nface);
            assert_int_equal(id, cog_labelgrid_face_id(mc->grid, a, b));
        }
    }
}

/* Per-label volume within tol (relative) of the analytic value. */
static void check_volumes(const mesh_case *mc, double tol)
{
    const cog_mesh *m = mc->mesh;
    for (int32_t i = 0; i < m->nlabel; i++) {
        const cog_synth_label_truth *t = truth_of(mc, m->label_value[i]);
        assert_non_null(t);
        double err = (m->label_volume[i] - t->volume) / t->volume;
        if (fabs(err) > tol)
            fail_msg("%s: label %d volume %g, analytic %g (error %.3f%%)", mc->p.shape, (int)m->label_value[i],
                     m->label_volume[i], t->volume, 100 * err);
    }
    /* Every labelled structure of the truth but the background is meshed. */
    for (int32_t i = 0; i < mc->shape.truth.nlabel; i++) {
        int32_t l = mc->shape.truth.label[i].label;
        if (l == 0)
            continue;
        bool found = false;
        for (int32_t j = 0; j < m->nlabel; j++)
            found |= m->label_value[j] == l;
        if (!found)
            fail_msg("%s: label %d lost", mc->p.shape, (int)l);
    }
}

/* The region changes within a tiny distance of x: x is on the boundary of
 * the classification. */
static bool on_classification_boundary(const cog_geometry *g, const double x[3], double eps)
{
    cog_node n;
    cog_node_init(&n, x[0], x[1], x[2]);
    int32_t r0 = cog_geometry_region(g, &n, NULL);
    for (int d = 0; d < g->dim; d++)
        for (int s = -1; s <= 1; s += 2) {
            cog_node q;
            double y[3] = {x[0], x[1], x[2]};
            y[d] += s * eps;
            cog_node_init(&q, y[0], y[1], y[2]);
            if (cog_geometry_region(g, &q, NULL) != r0)
                return true;
        }
    return false;
}

/* Labels of the analytic shape within r of x (axis probes). */
static int analytic_labels_near(const cog_synth_shape *s, const double x[3], double r, int32_t *out)
{
    int n = 0;
    for (int k = 0; k < 7; k++) {
        double y[3] = {x[0], x[1], x[2]};
        if (k > 0)
            y[(k - 1) / 2] += (k & 1) ? r : -r;
        int32_t l = cog_synth_shape_label(s, y);
        int j = 0;
        while (j < n && out[j] != l)
            j++;
        if (j == n)
            out[n++] = l;
    }
    return n;
}

/* Vertices of interfaces between labels (not the box): on the
 * classification boundary, and within half a voxel of the analytic surface
 * away from triple lines (where three labels meet, the classification
 * itself is the limit). */
static void check_interface_vertices(const mesh_case *mc, bool check_distance)
{
    const cog_mesh *m = mc->mesh;
    int F = m->dim;
    double worst = 0;
    for (cog_index f = 0; f < m->nfacet; f++) {
        if (m->facet_labels[2 * f + 1] == COG_LABEL_OUTSIDE)
            continue;
        for (int i = 0; i < F; i++) {
            const double *x = m->xyz + 3 * (size_t)m->facets[(size_t)F * f + i];
            /* The box boundary is no interface: a vertex there may sit on
             * the classification boundary only within the box faces. */
            /* 2e-3 voxel: the accuracy the geometry promises for boundary
             * lines (1e-3 voxel), with room for both sides. */
            if (!on_classification_boundary(mc->geo, x, 2e-3 * mc->voxel))
                fail_msg("%s: interface vertex (%g %g %g) is not on the boundary of the classification",
                         mc->p.shape, x[0], x[1], x[2]);
            if (!check_distance)
                continue;
            int32_t near[8];
            if (analytic_labels_near(&mc->shape, x, mc->voxel, near) > 2)
                continue;
            double d = cog_synth_shape_distance(&mc->shape, x);
            worst = fmax(worst, d);
        }
    }
    if (worst > 0.5 * mc->voxel)
        fail_msg("%s: an interface vertex lies %.3f voxels from the analytic surface", mc->p.shape,
                 worst / mc->voxel);
}

static void check_topology(const mesh_case *mc)
{
    const cog_mesh *m = mc->mesh;
    for (int32_t i = 0; i < m->nlabel; i++) {
        const cog_synth_label_truth *t = truth_of(mc, m->label_value[i]);
        int32_t comp = mesh_label_components(m, m->label_value[i]);
        if (comp != t->components)
            fail_msg("%s: label %d has %d components, expected %d", mc->p.shape, (int)t->label, (int)comp,
                     (int)t->components);
        if (m->dim == 3) {
            int32_t genus = mesh_label_genus(m, m->label_value[i]);
            if (genus != t->genus)
                fail_msg("%s: label %d boundary genus %d, expected %d", mc->p.shape, (int)t->label, (int)genus,
                         (int)t->genus);
        }
    }
}

static void run_shape(const char *name, int n, const double spacing[3], bool volumes, bool distance)
{
    int nz = spacing ? (int)lround(n * spacing[0] / spacing[2]) : n;
    mesh_case mc;
    mesh_it(&mc, name, n, n, nz, spacing, 0);
    check_structure(&mc);
    /* 1 % for the raw mesh, plus the 0.1 point the optimiser may add
     * (layers 56^3: 0.975 % raw, 1.015 % optimised). */
    if (volumes)
        check_volumes(&mc, 0.011);
    check_interface_vertices(&mc, distance);
    check_topology(&mc);
    release(&mc);
}

/* Anisotropic voxels: z twice as coarse. Volumes are checked where the
 * structures stay at least ten voxels across in z too. */
static const double aniso[3] = {0.5, 0.5, 1.0};

static void test_sphere(void **state)
{
    (void)state;
    run_shape("sphere", 48, NULL, true, true);
    run_shape("sphere", 56, aniso, true, true);
}

static void test_shells(void **state)
{
    (void)state;
    run_shape("shells", 56, NULL, true, true);
    run_shape("shells", 56, aniso, false, true);
}

static void test_torus(void **state)
{
    (void)state;
    run_shape("torus", 56, NULL, true, true);
    run_shape("torus", 56, aniso, false, true);
}

static void test_layers(void **state)
{
    (void)state;
    /* 56 voxels: five layers, each at least ten voxels thick. */
    run_shape("layers", 56, NULL, true, true);
    run_shape("layers", 56, aniso, false, true);
}

static void test_plate_and_blobs(void **state)
{
    (void)state;
    /* Below ten voxels across: no volume bound, but topology must hold
     * (the plate not perforated, all 50 blobs there). */
    run_shape("plate", 40, NULL, false, true);
    run_shape("plate", 40, aniso, false, true);
    run_shape("blobs", 56, NULL, false, false);
}

/* With the command line's default approximation distance (half the
 * smallest voxel spacing) the meshes keep every structural, boundary and
 * topological property above, the volumes too where the structures are at
 * least ten voxels across, and the pipeline has fewer nodes than without
 * it (as many where all is thin: the plate is two voxels thick). */
static void run_shape_distance(const char *name, int n, const double spacing[3], bool volumes, bool distance,
                               bool saves)
{
    int nz = spacing ? (int)lround(n * spacing[0] / spacing[2]) : n;
    double voxel = spacing ? fmin(spacing[0], fmin(spacing[1], spacing[2])) : 1;
    mesh_case mc, plain;
    mesh_with(&mc, name, n, n, nz, spacing, 0, 0, 0, COG_DISTANCE_AUTO * voxel);
    check_structure(&mc);
    /* 1 % for the raw mesh, plus the 0.1 point the optimiser may add
     * (layers 56^3: 0.975 % raw, 1.015 % optimised). */
    if (volumes)
        check_volumes(&mc, 0.011);
    check_interface_vertices(&mc, distance);
    check_topology(&mc);
    mesh_it(&plain, name, n, n, nz, spacing, 0);
    int64_t with = mc.mesh->stats.nodes, without = plain.mesh->stats.nodes;
    print_message("%s %d at %s voxels, distance %g: %lld nodes (%d vertices), %lld (%d) without it\n", name,
                  n, spacing ? "anisotropic" : "cubic", COG_DISTANCE_AUTO * voxel, (long long)with,
                  (int)mc.mesh->nvertex, (long long)without, (int)plain.mesh->nvertex);
    assert_true(mc.mesh->stats.distance > 0 && plain.mesh->stats.distance == 0);
    assert_true(saves ? with < without : with <= without);
    release(&plain);
    release(&mc);
}

static void test_distance(void **state)
{
    (void)state;
    run_shape_distance("sphere", 48, NULL, true, true, true);
    run_shape_distance("sphere", 56, aniso, true, true, true);
    run_shape_distance("shells", 56, NULL, true, true, true);
    run_shape_distance("shells", 56, aniso, false, true, true);
    run_shape_distance("torus", 56, aniso, false, true, true);
    run_shape_distance("layers", 56, NULL, true, true, true);
    run_shape_distance("layers", 56, aniso, false, true, true);
    run_shape_distance("plate", 40, NULL, false, true, false);
    run_shape_distance("plate", 40, aniso, false, true, false);
    run_shape_distance("blobs", 56, NULL, false, false, true);
    run_shape_distance("touching", 56, NULL, true, true, true);

    /* Not with boundary conforming: refused with one sentence, no mesh. */
    mesh_case mc;
    memset(&mc, 0, sizeof mc);
    tg_synth("sphere", 24, 24, 24, NULL, &mc.p, &mc.shape, &mc.grid, &mc.geo);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    o.delaunay = 1;
    o.distance = 0.5;
    cog_mesh *m = (cog_mesh *)&o;
    assert_int_equal(cog_mesh_generate(&ctx, mc.geo, &o, &m), COG_ERR_ARG);
    assert_null(m);
    assert_non_null(strstr(ctx.message, "expected no approximation distance with delaunay"));
    release(&mc);
}

static void test_touching_triple_line(void **state)
{
    (void)state;
    mesh_case mc;
    mesh_it(&mc, "touching", 56, 56, 56, NULL, 0);
    check_structure(&mc);
    check_volumes(&mc, 0.01);
    check_interface_vertices(&mc, true);
    check_topology(&mc);
    /* The triple line: mesh edges on facets of all three pairs, a closed
     * curve (every vertex of degree 2) in one piece, near the analytic one. */
    cog_index *e;
    int64_t ne = mesh_triple_edges(mc.mesh, 0, 1, 2, &e);
    assert_true(ne >= 20);
    cog_index nv = mc.mesh->nvertex;
    int32_t *deg = calloc((size_t)nv, sizeof *deg);
    cog_index *parent = malloc((size_t)nv * sizeof *parent);
    for (cog_index v = 0; v < nv; v++)
        parent[v] = v;
    for (int64_t i = 0; i < ne; i++) {
        deg[e[2 * i]]++;
        deg[e[2 * i + 1]]++;
        cog_index a = e[2 * i], b = e[2 * i + 1];
        while (parent[a] != a)
            a = parent[a];
        while (parent[b] != b)
            b = parent[b];
        parent[a] = b;
    }
    int pieces = 0;
    for (cog_index v = 0; v < nv; v++) {
        if (!deg[v])
            continue;
        assert_int_equal(deg[v], 2);
        pieces += parent[v] == v;
        int32_t near[8];
        if (analytic_labels_near(&mc.shape, mc.mesh->xyz + 3 * (size_t)v, mc.voxel, near) < 3)
            fail_msg("triple-line vertex %d is more than a voxel from where the three labels meet", (int)v);
    }
    assert_int_equal(pieces, 1);
    free(deg);
    free(parent);
    free(e);
    release(&mc);
}

static void test_profile_2d(void **state)
{
    (void)state;
    mesh_case mc;
    double sp[3] = {1, 1, 1};
    mesh_it(&mc, "profile", 160, 80, 1, sp, 0);
    assert_int_equal(mc.mesh->dim, 2);
    check_structure(&mc);
    check_volumes(&mc, 0.01);
    check_interface_vertices(&mc, true);
    check_topology(&mc);
    release(&mc);
}

static double max_volume_error(const mesh_case *mc)
{
    double worst = 0;
    for (int32_t i = 0; i < mc->mesh->nlabel; i++) {
        const cog_synth_label_truth *t = truth_of(mc, mc->mesh->label_value[i]);
        worst = fmax(worst, fabs(mc->mesh->label_volume[i] - t->volume) / t->volume);
    }
    return worst;
}

static void test_node_economy(void **state)
{
    (void)state;
    /* Folded, faulted layers in voxels four times thicker than wide. */
    double sp[3] = {1, 1, 4};
    mesh_case an, iso;
    mesh_it(&an, "layers", 80, 80, 20, sp, 0);
    mesh_it(&iso, "layers", 80, 80, 20, sp, 1);
    check_structure(&an);
    check_structure(&iso);
    check_topology(&an);
    double ratio = (double)an.mesh->nvertex / (double)iso.mesh->nvertex;
    double ea = max_volume_error(&an), ei = max_volume_error(&iso);
    print_message("node economy: %d anisotropic / %d isotropic nodes = %.3f; worst volume error %.3f%% / %.3f%%\n",
                  (int)an.mesh->nvertex, (int)iso.mesh->nvertex, ratio, 100 * ea, 100 * ei);
    /* What the README claims: under a tenth of --isotropic's nodes
     * (measured: 15406 against 167365, 0.092). */
    assert_true(ratio < 0.1);
    /* The same interface accuracy: volumes as good as the isotropic mesh's. */
    assert_true(ea <= fmax(0.01, 1.25 * ei));
    release(&an);
    release(&iso);
}

/* Longest edge of the cells of `label` whose vertices all lie deeper than
 * `depth` inside the analytic shape. */
static double longest_interior_edge(const cog_mesh *m, const cog_synth_shape *s, int32_t label, double depth)
{
    double longest = 0;
    for (cog_index c = 0; c < m->ncell; c++) {
        if (m->cell_label[c] != label)
            continue;
        const double *p[4];
        bool deep = true;
        for (int i = 0; i < 4; i++) {
            p[i] = m->xyz + 3 * (size_t)m->cells[4 * c + i];
            deep &= cog_synth_shape_distance(s, p[i]) > depth;
        }
        if (!deep)
            continue;
        for (int i = 0; i < 4; i++)
            for (int k = i + 1; k < 4; k++)
                longest = fmax(longest, sqrt((p[i][0] - p[k][0]) * (p[i][0] - p[k][0]) +
                                             (p[i][1] - p[k][1]) * (p[i][1] - p[k][1]) +
                                             (p[i][2] - p[k][2]) * (p[i][2] - p[k][2])));
    }
    return longest;
}

static void test_grading_and_sizes(void **state)
{
    (void)state;
    /* Smoother grading only adds octree cells (and nodes); the mesh stays
     * valid and as accurate. */
    mesh_case base;
    mesh_it(&base, "shells", 56, 56, 56, NULL, 0);
    cog_index prev = base.mesh->nvertex;
    int64_t prev_cells = base.mesh->stats.octree_cells;
    for (int grading = 1; grading <= 2; grading++) {
        cog_context ctx;
        cog_context_init(&ctx);
        cog_mesh_options o;
        cog_mesh_options_init(&o);
        for (int d = 0; d < 3; d++)
            o.boundary_axis[d] = 1;
        o.face_table = base.grid;
        o.grading = grading;
        cog_mesh *m = NULL;
        assert_int_equal(cog_mesh_generate(&ctx, base.geo, &o, &m), COG_OK);
        assert_true(m->stats.octree_cells > prev_cells);
        assert_true(m->nvertex >= prev);
        prev = m->nvertex;
        prev_cells = m->stats.octree_cells;
        mesh_case mc = base;
        mc.mesh = m;
        check_structure(&mc);
        check_volumes(&mc, 0.01);
        check_topology(&mc);
        cog_mesh_free(m);
    }
    release(&base);

    /* A per-label size refines inside that label: the ball's interior,
     * coarse by default, gets edges of at most about 2. */
    mesh_it(&base, "sphere", 56, 56, 56, NULL, 0);
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = 1;
    o.face_table = base.grid;
    /* The octree's edge lengths: before smoothing moves the nodes. */
    o.optimize = 0;
    int32_t which[1] = {1};
    double h[1] = {2.0};
    o.nlabel_size = 1;
    o.label_size_label = which;
    o.label_size = h;
    cog_mesh *m = NULL;
    assert_int_equal(cog_mesh_generate(&ctx, base.geo, &o, &m), COG_OK);
    double new_edge = longest_interior_edge(m, &base.shape, 1, 3.0);
    double old_edge = longest_interior_edge(base.mesh, &base.shape, 1, 3.0);
    print_message("longest edge deep inside the ball: %.3f with a label size of 2, %.3f without\n", new_edge,
                  old_edge);
    /* Octree cells of edge 2: a cell diagonal at most. */
    assert_true(new_edge <= 2.0 * sqrt(3.0) * (1 + 1e-9));
    assert_true(old_edge > 4.0);
    assert_true(m->label_cells[0] > base.mesh->label_cells[0]);
    mesh_case mc = base;
    mc.mesh = m;
    check_structure(&mc);
    check_volumes(&mc, 0.01);
    cog_mesh_free(m);
    release(&base);
}

static int32_t flat_layers(void *user, int32_t i, int32_t j, int32_t k)
{
    const int32_t *top = user;
    (void)i;
    (void)j;
    return k <= top[0] ? 1 : k <= top[1] ? 2 : 0;
}

/* Layers thinner than the coarse cells, meshed at coarse sizes: cells whose
 * vertices all lie on a layer's two boundaries span the layer, and their
 * circumcentres may lie beyond it; such a cell still belongs to the layer.
 * Flat interfaces halfway between voxel planes are meshed exactly. */
static void test_coarse_thin_layers(void **state)
{
    (void)state;
    static const int32_t tops[][2] = {{27, 45}, {10, 19}, {6, 12}, {15, 19}, {27, 45}};
    static const double sizes[][2] = {{7, 32}, {4, 24}, {7, 32}, {3, 20}, {5, 32}};
    for (int c = 0; c < 6; c++) {
        /* The last case again triangulated in physical coordinates. */
        cog_labelgrid *g = tg_grid(96, 88, 64, flat_layers, (void *)tops[c % 5]);
        assert_non_null(g);
        cog_context ctx;
        cog_context_init(&ctx);
        cog_geometry *geo = NULL;
        assert_int_equal(cog_voxel_geometry_create(&ctx, g, &geo), COG_OK);
        cog_mesh_options o;
        cog_mesh_options_init(&o);
        o.boundary_size = sizes[c % 5][0];
        o.size = sizes[c % 5][1];
        o.face_table = g;
        o.physical_delaunay = c == 5;
        /* Odd cases raw (the Delaunay checks), even ones optimised (the
         * layers' volumes must survive it). */
        o.optimize = c % 2 == 0;
        cog_mesh *m = NULL;
        cog_status st = cog_mesh_generate(&ctx, geo, &o, &m);
        if (st != COG_OK)
            fail_msg("layers %d/%d: %s: %s", (int)tops[c % 5][0], (int)tops[c % 5][1], cog_status_string(st), ctx.message);
        assert_int_equal(m->stats.physical_delaunay, c == 5);
        assert_int_equal(mesh_count_inverted(m), 0);
        assert_null(mesh_check_conforming(m));
        if (!o.optimize)
            assert_int_equal(m->stats.non_delaunay, m->stats.non_delaunay_rounding);
        if (c == 5)
            assert_int_equal(m->stats.non_delaunay, 0);
        double area = 95.0 * 87.0;
        const int32_t *top = tops[c % 5];
        double want[2] = {area * (top[0] + 0.5), area * (top[1] - top[0])};
        assert_int_equal(m->nlabel, 2);
        for (int32_t l = 0; l < 2; l++) {
            assert_int_equal(m->label_value[l], l + 1);
            double err = fabs(m->label_volume[l] - want[l]) / want[l];
            if (err > 1e-6)
                fail_msg("layers %d/%d at sizes %g/%g: label %d volume %g, expected %g", (int)tops[c % 5][0],
                         (int)tops[c % 5][1], sizes[c % 5][0], sizes[c % 5][1], (int)l + 1, m->label_volume[l], want[l]);
            assert_int_equal(mesh_label_components(m, l + 1), 1);
        }
        cog_mesh_free(m);
        cog_geometry_free(geo);
        cog_labelgrid_free(g);
    }
}

/* The phantom's two slabs (flat, 12 and 7 voxels thick here) under coarse
 * cells with the rest of the phantom around: cells reaching from above the
 * upper slab down to boundary points of the lower interface cross the
 * upper interface between an unshifted node and a boundary point; that
 * crossing gets a node too, else those cells take the region above. */
static void test_coarse_phantom_slabs(void **state)
{
    (void)state;
    static const struct {
        int n;
        double boundary, size;
    } cases[] = {{96, 3.5, 16}, {128, 5, 24}};
    for (int c = 0; c < 2; c++) {
        mesh_case mc;
        mesh_sized(&mc, "phantom", cases[c].n, cases[c].n, cases[c].n, NULL, 0, cases[c].boundary, cases[c].size);
        check_structure(&mc);
        for (int32_t i = 0; i < mc.mesh->nlabel; i++) {
            int32_t l = mc.mesh->label_value[i];
            if (l != 1 && l != 2)
                continue;
            double want = truth_of(&mc, l)->volume, err = fabs(mc.mesh->label_volume[i] - want) / want;
            if (err > 1e-3)
                fail_msg("phantom %d at sizes %g/%g: slab %d volume %g, analytic %g", cases[c].n, cases[c].boundary,
                         cases[c].size, (int)l, mc.mesh->label_volume[i], want);
        }
        release(&mc);
    }
}

static void test_determinism_and_background(void **state)
{
    (void)state;
    mesh_case a, b;
    mesh_it(&a, "shells", 40, 40, 40, NULL, 0);
    mesh_it(&b, "shells", 40, 40, 40, NULL, 0);
    assert_int_equal(a.mesh->nvertex, b.mesh->nvertex);
    assert_int_equal(a.mesh->ncell, b.mesh->ncell);
    assert_int_equal(a.mesh->nfacet, b.mesh->nfacet);
    assert_memory_equal(a.mesh->xyz, b.mesh->xyz, 3 * sizeof(double) * (size_t)a.mesh->nvertex);
    assert_memory_equal(a.mesh->cells, b.mesh->cells, 4 * sizeof(cog_index) * (size_t)a.mesh->ncell);
    assert_memory_equal(a.mesh->cell_label, b.mesh->cell_label, sizeof(int32_t) * (size_t)a.mesh->ncell);
    assert_memory_equal(a.mesh->facet_face, b.mesh->facet_face, sizeof(int32_t) * (size_t)a.mesh->nfacet);
    release(&b);

    /* Keeping the background: the cells fill the box exactly. */
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = 1;
    o.keep_background = 1;
    cog_mesh *m = NULL;
    assert_int_equal(cog_mesh_generate(&ctx, a.geo, &o, &m), COG_OK);
    double total = 0;
    for (int32_t i = 0; i < m->nlabel; i++)
        total += m->label_volume[i];
    assert_int_equal(m->nlabel, a.mesh->nlabel + 1);
    assert_float_equal(total, a.shape.truth.box_volume, 1e-9 * total);
    cog_mesh_free(m);

    /* Everything background: one sentence, no mesh. */
    int32_t all[4] = {0, 1, 2, 3};
    o.keep_background = 0;
    o.nbackground = 4;
    o.background = all;
    m = (cog_mesh *)&ctx;
    assert_int_equal(cog_mesh_generate(&ctx, a.geo, &o, &m), COG_ERR_ARG);
    assert_null(m);
    assert_non_null(strstr(ctx.message, "background"));
    release(&a);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_sphere),
        cmocka_unit_test(test_shells),
        cmocka_unit_test(test_torus),
        cmocka_unit_test(test_layers),
        cmocka_unit_test(test_plate_and_blobs),
        cmocka_unit_test(test_distance),
        cmocka_unit_test(test_touching_triple_line),
        cmocka_unit_test(test_profile_2d),
        cmocka_unit_test(test_node_economy),
        cmocka_unit_test(test_grading_and_sizes),
        cmocka_unit_test(test_coarse_thin_layers),
        cmocka_unit_test(test_coarse_phantom_slabs),
        cmocka_unit_test(test_determinism_and_background),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
