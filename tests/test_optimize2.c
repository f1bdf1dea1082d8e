/*
 * test_optimize2.c: the finite-element optimiser of triangle meshes on
 * data-synth's 2D shapes (a disc, concentric rings, two touching discs with
 * their junctions, folded faulted layers, a plate two pixels thick, the
 * geological profile, with square and with oblong pixels, with the
 * background left out and meshed). Each mesh is made with and without the optimiser and
 * checked against the analytic truth and against the raw mesh, with every
 * figure computed here: the smallest angle of every triangle, at least 25
 * degrees in the metric of the octree sizes (plain angles on square
 * pixels; on oblong ones each cell's own bounding box, its stretch kept
 * within the pixels' aspect) and no physical angle under the raw mesh's
 * smallest, on oblong pixels at most 1.35 times the raw triangles, positive
 * orientation, conformity, boundary segments exactly the edges between
 * labels and on the box with their face ids, per-label area within 1% of the
 * analytic area and not worse than the raw mesh's, interface vertices on the
 * classification boundary, box vertices on the box, the raw mesh's segment
 * vertices kept where they were, components per label, determinism, and
 * optimize = 0 giving the raw (Delaunay) mesh.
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

/* The promise of the optimiser for 2D meshes. */
#define MIN_ANGLE_DEG 25.0

typedef struct case2 {
    cog_synth_params p;
    cog_synth_shape shape;
    cog_labelgrid *grid;
    cog_geometry *geo;
    cog_mesh *raw, *opt;
    double voxel;
    int keep_background;
} case2;

static cog_mesh *mesh_of(case2 *c, int optimize)
{
    cog_context ctx;
    cog_context_init(&ctx);
    cog_mesh_options o;
    cog_mesh_options_init(&o);
    for (int d = 0; d < 3; d++)
        o.boundary_axis[d] = c->grid->spacing[d];
    o.face_table = c->grid;
    o.optimize = optimize;
    o.keep_background = c->keep_background;
    cog_mesh *m = NULL;
    cog_status st = cog_mesh_generate(&ctx, c->geo, &o, &m);
    if (st != COG_OK)
        fail_msg("%s: %s: %s", c->p.shape, cog_status_string(st), ctx.message);
    return m;
}

static void make_case(case2 *c, const char *name, int nx, int ny, double sx, double sy, int keep_background)
{
    memset(c, 0, sizeof *c);
    c->keep_background = keep_background;
    const double spacing[3] = {sx, sy, 1};
    tg_synth(name, nx, ny, 1, spacing, &c->p, &c->shape, &c->grid, &c->geo);
    c->voxel = fmax(sx, sy);
    c->raw = mesh_of(c, 0);
    c->opt = mesh_of(c, 1);
}

static void free_case(case2 *c)
{
    cog_mesh_free(c->raw);
    cog_mesh_free(c->opt);
    cog_geometry_free(c->geo);
    cog_labelgrid_free(c->grid);
}

static const double *vx(const cog_mesh *m, cog_index v)
{
    return m->xyz + 3 * (size_t)v;
}

/* Interior angles of a triangle from atan2 of cross and dot products. */
static double smallest_angle(const cog_mesh *m, cog_index t)
{
    double worst = 180;
    for (int i = 0; i < 3; i++) {
        const double *o = vx(m, m->cells[3 * t + i]), *p = vx(m, m->cells[3 * t + (i + 1) % 3]),
                     *q = vx(m, m->cells[3 * t + (i + 2) % 3]);
        double ux = p[0] - o[0], uy = p[1] - o[1], wx = q[0] - o[0], wy = q[1] - o[1];
        double a = atan2(fabs(ux * wy - uy * wx), ux * wx + uy * wy) * (180.0 / M_PI);
        worst = fmin(worst, a);
    }
    return worst;
}

static double mesh_min_angle(const cog_mesh *m)
{
    double worst = 180;
    for (cog_index t = 0; t < m->ncell; t++)
        worst = fmin(worst, smallest_angle(m, t));
    return worst;
}

/* ---- the metric of the octree sizes, recomputed here ----------------------
 * The mesher's cells are the octree's rectangles cut up, so a cell's
 * octree sizes hx, hy are the extents of its bounding box, and it is
 * measured in the coordinates (x, r y), r = hx / hy, with r kept between 1
 * and the ratio of the per-axis interface sizes (the pixel spacing here):
 * plain angles on square pixels, and no axis-thin sliver stretched into a
 * fat cell beyond the anisotropy the pixels ask for. */
typedef struct metric {
    double *cell; /* [opt ncell] r of each cell of the optimised mesh */
} metric;

static double cell_stretch(const case2 *c, const cog_mesh *m, cog_index t)
{
    double rho = c->p.spacing[0] / c->p.spacing[1];
    double x0 = INFINITY, x1 = -INFINITY, y0 = INFINITY, y1 = -INFINITY;
    for (int k = 0; k < 3; k++) {
        const double *q = vx(m, m->cells[3 * t + k]);
        x0 = fmin(x0, q[0]);
        x1 = fmax(x1, q[0]);
        y0 = fmin(y0, q[1]);
        y1 = fmax(y1, q[1]);
    }
    double r = (x1 - x0) / (y1 - y0);
    return fmin(fmax(1, rho), fmax(fmin(1, rho), r));
}

static void metric_of(const case2 *c, metric *mt)
{
    const cog_mesh *m = c->opt;
    mt->cell = malloc((size_t)m->ncell * sizeof *mt->cell);
    assert_non_null(mt->cell);
    for (cog_index t = 0; t < m->ncell; t++)
        mt->cell[t] = cell_stretch(c, m, t);
}

static void metric_free(metric *mt)
{
    free(mt->cell);
}

/* Smallest angle of cell t in the coordinates (x, r y). */
static double smallest_angle_in(const cog_mesh *m, cog_index t, double r)
{
    double worst = 180;
    for (int i = 0; i < 3; i++) {
        const double *o = vx(m, m->cells[3 * t + i]), *p = vx(m, m->cells[3 * t + (i + 1) % 3]),
                     *q = vx(m, m->cells[3 * t + (i + 2) % 3]);
        double ux = p[0] - o[0], uy = (p[1] - o[1]) * r, wx = q[0] - o[0], wy = (q[1] - o[1]) * r;
        double a = atan2(fabs(ux * wy - uy * wx), ux * wx + uy * wy) * (180.0 / M_PI);
        worst = fmin(worst, a);
    }
    return worst;
}

static const cog_synth_label_truth *truth_of(const case2 *c, int32_t label)
{
    for (int32_t i = 0; i < c->shape.truth.nlabel; i++)
        if (c->shape.truth.label[i].label == label)
            return &c->shape.truth.label[i];
    return NULL;
}

/* Area of each label summed here from the cells, relative error to the
 * analytic area. */
static double area_error(const case2 *c, const cog_mesh *m, int32_t label)
{
    double area = 0;
    for (cog_index t = 0; t < m->ncell; t++) {
        if (m->cell_label[t] != label)
            continue;
        const double *a = vx(m, m->cells[3 * t]), *b = vx(m, m->cells[3 * t + 1]), *d = vx(m, m->cells[3 * t + 2]);
        area += 0.5 * ((b[0] - a[0]) * (d[1] - a[1]) - (b[1] - a[1]) * (d[0] - a[0]));
    }
    const cog_synth_label_truth *t = truth_of(c, label);
    assert_non_null(t);
    return (area - t->volume) / t->volume;
}

static bool on_classification_boundary(const cog_geometry *g, const double x[3], double eps)
{
    cog_node n;
    cog_node_init(&n, x[0], x[1], 0);
    int32_t r0 = cog_geometry_region(g, &n, NULL);
    for (int d = 0; d < 2; d++)
        for (int s = -1; s <= 1; s += 2) {
            double y[2] = {x[0], x[1]};
            y[d] += s * eps;
            cog_node q;
            cog_node_init(&q, y[0], y[1], 0);
            if (cog_geometry_region(g, &q, NULL) != r0)
                return true;
        }
    return false;
}

/* Point exactly on one side of the box. */
static bool on_box(const cog_geometry *g, const double *a, const double *b)
{
    for (int d = 0; d < 2; d++)
        if ((a[d] == g->lo[d] && b[d] == g->lo[d]) || (a[d] == g->hi[d] && b[d] == g->hi[d]))
            return true;
    return false;
}

/* Everything but the angles. */
static void check_mesh(const case2 *c, const cog_mesh *m)
{
    const char *name = c->p.shape;
    assert_int_equal(m->dim, 2);
    assert_true(m->ncell > 0);
    assert_int_equal(mesh_count_inverted(m), 0);
    const char *problem = mesh_check_conforming(m);
    if (problem)
        fail_msg("%s: not conforming: %s", name, problem);
    int64_t cells = 0;
    for (int32_t i = 0; i < m->nlabel; i++)
        cells += m->label_cells[i];
    assert_int_equal(cells, m->ncell);
    for (cog_index f = 0; f < m->nfacet; f++) {
        int32_t a = m->facet_labels[2 * f], b = m->facet_labels[2 * f + 1], id = m->facet_face[f];
        const double *p = vx(m, m->facets[2 * f]), *q = vx(m, m->facets[2 * f + 1]);
        if (b == COG_LABEL_OUTSIDE) {
            assert_true(id >= m->nface && id < m->nface + m->nlabel);
            assert_int_equal(m->label_value[id - m->nface], a);
            if (!on_box(c->geo, p, q))
                fail_msg("%s: box segment (%g %g)-(%g %g) is not on a side of the box", name, p[0], p[1], q[0], q[1]);
            continue;
        }
        assert_int_equal(id, cog_labelgrid_face_id(c->grid, a, b));
        for (int i = 0; i < 2; i++) {
            const double *x = i ? q : p;
            if (!on_classification_boundary(c->geo, x, 2e-3 * c->voxel))
                fail_msg("%s: interface vertex (%g %g) is not on the classification boundary", name, x[0], x[1]);
            if (cog_synth_shape_distance(&c->shape, x) > 0.5 * c->voxel)
                fail_msg("%s: interface vertex (%g %g) is %g from the analytic interface", name, x[0], x[1],
                         cog_synth_shape_distance(&c->shape, x));
        }
    }
    for (int32_t i = 0; i < m->nlabel; i++) {
        int32_t l = m->label_value[i];
        double err = area_error(c, m, l);
        if (fabs(err) > 0.01)
            fail_msg("%s: label %d area error %.3f%%", name, (int)l, 100 * err);
        int32_t comp = mesh_label_components(m, l);
        if (comp != truth_of(c, l)->components)
            fail_msg("%s: label %d has %d components, expected %d", name, (int)l, (int)comp,
                     (int)truth_of(c, l)->components);
    }
}

/* The raw mesh is the Delaunay triangulation of its points: no vertex
 * strictly inside the circumcircle of a neighbouring cell (in doubles, with
 * a margin for the cocircular lattice points). */
static int64_t non_delaunay_edges(const cog_mesh *m)
{
    int64_t bad = 0;
    /* Pairs of cells through their shared edges: vertex -> cells lists. */
    cog_index *count = calloc((size_t)m->nvertex + 1, sizeof *count);
    cog_index *list = malloc(3 * (size_t)m->ncell * sizeof *list);
    assert_non_null(count);
    assert_non_null(list);
    for (cog_index i = 0; i < 3 * m->ncell; i++)
        count[m->cells[i] + 1]++;
    for (cog_index v = 0; v < m->nvertex; v++)
        count[v + 1] += count[v];
    cog_index *fill = calloc((size_t)m->nvertex, sizeof *fill);
    assert_non_null(fill);
    for (cog_index i = 0; i < 3 * m->ncell; i++) {
        cog_index v = m->cells[i];
        list[count[v] + fill[v]++] = i / 3;
    }
    for (cog_index t = 0; t < m->ncell; t++) {
        const cog_index *a = m->cells + 3 * t;
        const double *pa = vx(m, a[0]), *pb = vx(m, a[1]), *pc = vx(m, a[2]);
        double scale = 0;
        for (int i = 0; i < 2; i++)
            scale = fmax(scale, fmax(fabs(pb[i] - pa[i]), fabs(pc[i] - pa[i])));
        for (int pivot = 0; pivot < 3; pivot++)
            for (cog_index k = count[a[pivot]]; k < count[a[pivot] + 1]; k++) {
                cog_index u = list[k];
                if (u == t)
                    continue;
                /* u shares an edge with t: the pivot and one more vertex. */
                int shared = 0;
                cog_index w = COG_NONE;
                for (int i = 0; i < 3; i++) {
                    cog_index x = m->cells[3 * u + i];
                    if (x == a[(pivot + 1) % 3] || x == a[(pivot + 2) % 3])
                        shared++;
                    else if (x != a[pivot])
                        w = x;
                }
                if (shared != 1)
                    continue;
                const double *pd = vx(m, w);
                double adx = pa[0] - pd[0], ady = pa[1] - pd[1], bdx = pb[0] - pd[0], bdy = pb[1] - pd[1],
                       cdx = pc[0] - pd[0], cdy = pc[1] - pd[1];
                double det = (adx * adx + ady * ady) * (bdx * cdy - cdx * bdy) -
                             (bdx * bdx + bdy * bdy) * (adx * cdy - cdx * ady) +
                             (cdx * cdx + cdy * cdy) * (adx * bdy - bdx * ady);
                bad += det > 1e-9 * scale * scale * scale * scale;
            }
    }
    free(count);
    free(list);
    free(fill);
    return bad;
}

static bool same_mesh(const cog_mesh *a, const cog_mesh *b)
{
    return a->nvertex == b->nvertex && a->ncell == b->ncell && a->nfacet == b->nfacet &&
           memcmp(a->xyz, b->xyz, 3 * (size_t)a->nvertex * sizeof *a->xyz) == 0 &&
           memcmp(a->cells, b->cells, 3 * (size_t)a->ncell * sizeof *a->cells) == 0 &&
           memcmp(a->cell_label, b->cell_label, (size_t)a->ncell * sizeof *a->cell_label) == 0 &&
           memcmp(a->facets, b->facets, 2 * (size_t)a->nfacet * sizeof *a->facets) == 0 &&
           memcmp(a->facet_face, b->facet_face, (size_t)a->nfacet * sizeof *a->facet_face) == 0 &&
           memcmp(a->facet_labels, b->facet_labels, 2 * (size_t)a->nfacet * sizeof *a->facet_labels) == 0 &&
           memcmp(a->label_volume, b->label_volume, (size_t)a->nlabel * sizeof *a->label_volume) == 0;
}

/* Vertices of the raw mesh's boundary segments, at their raw positions. */
static void check_segment_vertices_kept(const case2 *c)
{
    const cog_mesh *r = c->raw, *m = c->opt;
    assert_true(m->nvertex >= r->nvertex);
    for (cog_index f = 0; f < r->nfacet; f++)
        for (int i = 0; i < 2; i++) {
            cog_index v = r->facets[2 * f + i];
            if (memcmp(vx(r, v), vx(m, v), 3 * sizeof(double)) != 0)
                fail_msg("%s: boundary vertex %d moved", c->p.shape, (int)v);
        }
}

static int cmp_pair(const void *a, const void *b)
{
    const cog_index *x = a, *y = b;
    return x[0] != y[0] ? (x[0] > y[0]) - (x[0] < y[0]) : (x[1] > y[1]) - (x[1] < y[1]);
}

static bool is_segment(const cog_index *pairs, cog_index n, cog_index a, cog_index b)
{
    cog_index key[2] = {a < b ? a : b, a < b ? b : a};
    return bsearch(key, pairs, (size_t)n, 2 * sizeof *pairs, cmp_pair) != NULL;
}

/* Cells under the target in the metric whose smallest angle does not lie
 * between two boundary segments (there, at an input angle, no insertion
 * can help). */
static int64_t mendable_left(const cog_mesh *m, const metric *mt)
{
    cog_index *pairs = malloc(2 * (size_t)m->nfacet * sizeof *pairs);
    assert_non_null(pairs);
    for (cog_index f = 0; f < m->nfacet; f++) {
        cog_index a = m->facets[2 * f], b = m->facets[2 * f + 1];
        pairs[2 * f] = a < b ? a : b;
        pairs[2 * f + 1] = a < b ? b : a;
    }
    qsort(pairs, (size_t)m->nfacet, 2 * sizeof *pairs, cmp_pair);
    int64_t left = 0;
    for (cog_index t = 0; t < m->ncell; t++) {
        double r = mt->cell[t];
        if (smallest_angle_in(m, t, r) >= MIN_ANGLE_DEG)
            continue;
        /* The corner of the smallest angle is opposite the shortest edge. */
        int corner = 0;
        double shortest = INFINITY;
        for (int i = 0; i < 3; i++) {
            const double *p = vx(m, m->cells[3 * t + (i + 1) % 3]), *q = vx(m, m->cells[3 * t + (i + 2) % 3]);
            double l = hypot(q[0] - p[0], (q[1] - p[1]) * r);
            if (l < shortest) {
                shortest = l;
                corner = i;
            }
        }
        cog_index v = m->cells[3 * t + corner];
        if (!is_segment(pairs, m->nfacet, v, m->cells[3 * t + (corner + 1) % 3]) ||
            !is_segment(pairs, m->nfacet, v, m->cells[3 * t + (corner + 2) % 3]))
            left++;
    }
    free(pairs);
    return left;
}

/* strict: every angle reaches the target in the metric; else only input
 * angles (two boundary segments meeting at less than it) may stay under
 * it. max_ratio: the most triangles per raw triangle (0: no bound). */
static void run(const char *name, int nx, int ny, double sx, double sy, int keep_background, bool strict,
                double max_ratio)
{
    case2 c;
    make_case(&c, name, nx, ny, sx, sy, keep_background);
    const cog_mesh *r = c.raw, *m = c.opt;
    check_mesh(&c, r);
    check_mesh(&c, m);
    check_segment_vertices_kept(&c);

    /* The raw mesh is the pipeline's: Delaunay, nothing optimised. */
    assert_int_equal(non_delaunay_edges(r), 0);
    assert_int_equal(r->stats.flips + r->stats.opt_inserted + r->stats.smoothed + r->stats.slid, 0);
    assert_true(fabs(m->stats.min_angle_raw - mesh_min_angle(r)) < 1e-9);

    metric mt;
    metric_of(&c, &mt);
    double amin = 180, raw_min = mesh_min_angle(r), phys_min = mesh_min_angle(m);
    int64_t under = 0;
    for (cog_index t = 0; t < m->ncell; t++) {
        double a = smallest_angle_in(m, t, mt.cell[t]);
        amin = fmin(amin, a);
        under += a < MIN_ANGLE_DEG;
    }
    print_message("%s %dx%d spacing %g,%g: min angle physical %.2f -> %.2f deg, in the metric -> %.2f deg, "
                  "triangles %d -> %d (x%.3f), %lld flips, %lld inserted, %lld left, %.4f s of %.4f s (raw %.4f s)\n",
                  name, nx, ny, sx, sy, raw_min, phys_min, amin, (int)r->ncell, (int)m->ncell,
                  (double)m->ncell / (double)r->ncell, (long long)m->stats.flips, (long long)m->stats.opt_inserted,
                  (long long)m->stats.opt_left, m->stats.seconds_optimize, m->stats.seconds_total,
                  r->stats.seconds_total);
    if (strict && amin < MIN_ANGLE_DEG)
        fail_msg("%s: smallest angle in the metric %.3f deg, %lld triangles under %g", name, amin, (long long)under,
                 MIN_ANGLE_DEG);
    int64_t mendable = mendable_left(m, &mt);
    if (mendable > 0)
        fail_msg("%s: %lld triangles under %g deg away from input angles", name, (long long)mendable, MIN_ANGLE_DEG);
    assert_int_equal(m->stats.opt_left, under);
    /* Whatever the metric, no cell flatter than the raw mesh's flattest. */
    if (phys_min < raw_min - 1e-9)
        fail_msg("%s: smallest physical angle %.3f deg, the raw mesh's %.3f", name, phys_min, raw_min);
    if (max_ratio > 0 && (double)m->ncell > max_ratio * (double)r->ncell)
        fail_msg("%s: %d triangles from %d raw, more than %g times", name, (int)m->ncell, (int)r->ncell, max_ratio);
    metric_free(&mt);

    for (int32_t i = 0; i < m->nlabel; i++) {
        int32_t l = m->label_value[i];
        double er = fabs(area_error(&c, r, l)), eo = fabs(area_error(&c, m, l));
        print_message("  label %d: area error %.4f%% -> %.4f%%\n", (int)l, 100 * er, 100 * eo);
        if (eo > er + 0.001)
            fail_msg("%s: label %d area error %.4f%% after, %.4f%% before", name, (int)l, 100 * eo, 100 * er);
        assert_int_equal(mesh_label_components(m, l), mesh_label_components(r, l));
    }
    assert_int_equal(m->nlabel, r->nlabel);

    /* Determinism: the same input gives the same bytes. */
    cog_mesh *again = mesh_of(&c, 1);
    assert_true(same_mesh(again, m));
    cog_mesh_free(again);
    cog_mesh *raw_again = mesh_of(&c, 0);
    assert_true(same_mesh(raw_again, r));
    cog_mesh_free(raw_again);
    free_case(&c);
}

static void test_disc(void **state)
{
    (void)state;
    run("sphere", 64, 64, 1, 1, 0, true, 0);
    /* The background meshed too: box segments of label 0, two-sided interfaces. */
    run("sphere", 64, 64, 1, 1, 1, true, 0);
}

static void test_rings(void **state)
{
    (void)state;
    run("shells", 96, 96, 1, 1, 0, true, 0);
}

static void test_touching_junctions(void **state)
{
    (void)state;
    run("touching", 96, 80, 1, 1, 0, true, 0);
}

static void test_layers(void **state)
{
    (void)state;
    run("layers", 120, 90, 1, 1, 0, true, 0);
}

static void test_thin_plate(void **state)
{
    (void)state;
    run("plate", 48, 40, 1, 1, 0, true, 0);
}

static void test_profile(void **state)
{
    (void)state;
    run("profile", 160, 80, 1, 1, 0, true, 0);
    run("profile", 256, 128, 1, 1, 0, true, 0);
}

/* Pixels wider or narrower than high (geological profiles: wide thin
 * pixels): the octree's cells are as oblong as the pixels near the
 * interfaces, and are judged in that metric rather than split into many
 * physically fat ones. */
static void test_anisotropic_pixels(void **state)
{
    (void)state;
    run("profile", 160, 80, 4, 1, 0, true, 1.35);
    run("profile", 256, 128, 4, 1, 0, true, 1.35);
    run("profile", 256, 128, 1, 0.25, 0, true, 1.35);
    run("profile", 160, 80, 2, 1, 0, true, 1.35);
    run("touching", 96, 80, 0.5, 1, 0, true, 1.35);
}

int main(void)
{
    const struct CMUnitTest tests[] = {
        cmocka_unit_test(test_disc),
        cmocka_unit_test(test_rings),
        cmocka_unit_test(test_touching_junctions),
        cmocka_unit_test(test_layers),
        cmocka_unit_test(test_thin_plate),
        cmocka_unit_test(test_profile),
        cmocka_unit_test(test_anisotropic_pixels),
    };
    return cmocka_run_group_tests(tests, NULL, NULL);
}
