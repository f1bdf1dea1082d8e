/*
 * estimate.c: what a mesh will cost, from the settings and the geometry,
 * before any refinement: its nodes, cells and the peak memory of
 * cog_mesh_generate, so that a request that cannot fit is refused at once
 * rather than after minutes of work (or by the system's out-of-memory
 * killer).
 *
 * The octree (Schmelzer §7.1) puts about one node per cell of the maximal
 * edge length in the volume of each label, and on the interfaces cells of
 * the interface size. The volume of each label and the interface area come
 * from the geometry's region calls along test lines parallel to the axes
 * (stereology: a surface of area S in a volume V is crossed 2 S / V times
 * per unit length of isotropic test lines; a curve of length L in an area A
 * 2 L / (pi A) times), on a fixed grid of lines, so the estimate is
 * deterministic and costs a few hundred thousand region calls whatever the
 * size of the volume. Structures thinner than the sampling step are
 * missed; the constants are measured on data-synth's volumes
 * (bench/memory.sh prints estimate and outcome side by side).
 */
#include "mesher_private.h"
#include "util_private.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* Test lines per axis (a LINES x LINES grid across the box) and samples
 * along each at most. */
enum { LINES = 16, SAMPLES = 1024 };

/* The nodes the pipeline triangulates (octree and boundary points, in the
 * background too): VOLUME_NODES per cell of the maximal edge length, and
 * INTERFACE_NODES per square (2D: length) of the interface size h on the
 * interfaces, fewer where the approximation distance D lets flat and
 * gently curved parts stay coarse, by (1 + D / h)^-2. Fitted on
 * data-synth's abdomen (two resolutions), phantom, shells, torus, blobs
 * and folded layers at five settings each: the outcome lies within 0.7x
 * and 1.5x of the estimate for most, from 0.1x (flat layers, which the
 * anisotropic octree meshes cheaply) to 4x (small blobs; the abdomen at a
 * distance of 3 voxels). Then the peak bytes per node (the triangulation
 * with the octree's nodes and the mesh being extracted, or the optimiser
 * and the mesh) and the cells per node, measured on the same runs. */
#define VOLUME_NODES 1.5
#define INTERFACE_NODES_3D 4.0
#define INTERFACE_NODES_2D 3.0
#define CELLS_PER_NODE_3D 4.5
#define CELLS_PER_NODE_2D 2.0
#define BYTES_PER_NODE_3D 700.0
#define BYTES_PER_NODE_2D 300.0

static double label_size_of(const cog_mesh_options *o, int32_t label, double size)
{
    for (int32_t i = 0; i < o->nlabel_size; i++)
        if (o->label_size_label[i] == label && o->label_size[i] > 0)
            return fmin(size, o->label_size[i]);
    return size;
}

/* The size field at x, or infinity beyond the box of its samples (no
 * constraint there) and where a sample is not a length. */
static double field_at(const cog_scalar_grid *f, const double x[3])
{
    const int32_t n[3] = {f->nx, f->ny, f->nz};
    for (int d = 0; d < 3; d++)
        if (n[d] > 1 && (x[d] < f->origin[d] || x[d] > f->origin[d] + (double)(n[d] - 1) * f->spacing[d]))
            return INFINITY;
    double v = cog_scalar_grid_at(f, x);
    return v > 0 ? v : INFINITY;
}

cog_status cog_mesh_estimate(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *opt,
                             cog_mesh_cost *e)
{
    memset(e, 0, sizeof *e);
    cog_mesh_options defaults;
    if (!opt) {
        cog_mesh_options_init(&defaults);
        opt = &defaults;
    }
    if (!g || (g->dim != 2 && g->dim != 3))
        return cog_fail(ctx, COG_ERR_ARG, "mesher: expected a 2D or 3D geometry");
    int dim = g->dim;
    double hb[3], size, ext[3], volume = 1;
    cog_mesh_sizes(g, opt, hb, &size);
    for (int d = 0; d < dim; d++) {
        ext[d] = g->hi[d] - g->lo[d];
        volume *= ext[d];
    }
    if (!(volume > 0) || !isfinite(volume) || !(size > 0))
        return COG_OK;
    /* Along lines of axis d: per sample the maximal edge length of its
     * region and of the size field there (the volume term) and the region
     * changes (the interfaces). */
    const cog_scalar_grid *field = opt->size_field;
    double inv_cells = 0, crossings = 0, length = 0;
    int64_t samples = 0;
    for (int d = 0; d < dim; d++) {
        int a = (d + 1) % dim, b = (d + 2) % dim;
        int nb = dim == 3 ? LINES : 1;
        /* A step as fine as the geometry's resolution along the line, but
         * not more samples than SAMPLES. */
        double res[3];
        cog_mesh_resolution(g, opt, res);
        int ns = (int)fmin(SAMPLES, ceil(ext[d] / res[d])) + 1;
        if (ns < 2)
            ns = 2;
        double step = ext[d] / (ns - 1);
        for (int ia = 0; ia < LINES; ia++)
            for (int ib = 0; ib < nb; ib++) {
                cog_node n, prev;
                cog_node_init(&n, 0, 0, 0);
                n.x[a] = g->lo[a] + ext[a] * (ia + 0.5) / LINES;
                if (dim == 3)
                    n.x[b] = g->lo[b] + ext[b] * (ib + 0.5) / nb;
                int32_t last = 0;
                double inv = 0;
                for (int s = 0; s < ns; s++) {
                    n.x[d] = s == ns - 1 ? g->hi[d] : g->lo[d] + step * s;
                    int32_t r = cog_geometry_region(g, &n, s ? &prev : NULL);
                    if (s == 0 || r != last)
                        inv = 1 / pow(label_size_of(opt, r, size), dim);
                    inv_cells += field ? 1 / pow(fmin(label_size_of(opt, r, size), field_at(field, n.x)), dim)
                                       : inv;
                    crossings += s > 0 && r != last;
                    last = r;
                    prev = n;
                    samples++;
                }
                length += ext[d];
            }
    }
    double per_length = crossings / length;
    double h2 = dim == 3 ? cbrt(hb[0] * hb[1] * hb[2]) : sqrt(hb[0] * hb[1]);
    double nodes_volume = VOLUME_NODES * volume * inv_cells / (double)samples;
    double nodes_interface;
    double coarse = 1 + opt->distance / h2;
    if (dim == 3) {
        double area = 2 * per_length * volume;
        nodes_interface = INTERFACE_NODES_3D * area / (h2 * h2) / (coarse * coarse);
        e->interface = area;
    } else {
        double curve = M_PI / 2 * per_length * volume;
        nodes_interface = INTERFACE_NODES_2D * curve / h2 / (coarse * coarse);
        e->interface = curve;
    }
    e->nodes = nodes_volume + nodes_interface;
    e->cells = e->nodes * (dim == 3 ? CELLS_PER_NODE_3D : CELLS_PER_NODE_2D);
    e->bytes = e->nodes * (dim == 3 ? BYTES_PER_NODE_3D : BYTES_PER_NODE_2D);
    /* The size field's summary lives through the refinement, besides. */
    if (field)
        e->bytes += (double)cog_size_pyramid_bytes(field);
    return COG_OK;
}

/* "69 thousand", "2.5 million", "1.2 billion". */
static void format_count(double x, char out[32])
{
    static const char *const name[] = {"thousand", "million", "billion", "trillion"};
    if (x < 1000) {
        snprintf(out, 32, "%.0f", x);
        return;
    }
    int u = 0;
    x /= 1000;
    while (x >= 1000 && u < 3) {
        x /= 1000;
        u++;
    }
    snprintf(out, 32, x < 10 ? "%.1f %s" : "%.0f %s", x, name[u]);
}

cog_status cog_mesh_check_budget(cog_context *ctx, const cog_geometry *g, const cog_mesh_options *opt,
                                 cog_mesh_cost *cost)
{
    memset(cost, 0, sizeof *cost);
    if (!ctx || !ctx->memory_budget)
        return COG_OK;
    cog_status st = cog_mesh_estimate(ctx, g, opt, cost);
    if (st != COG_OK || cost->bytes <= (double)ctx->memory_budget)
        return st;
    char need[32], have[32], nodes[32], cells[32];
    cog_format_bytes(cost->bytes < 1.8e19 ? (size_t)cost->bytes : SIZE_MAX, need);
    cog_format_bytes(ctx->memory_budget, have);
    format_count(cost->nodes, nodes);
    format_count(cost->cells, cells);
    return cog_fail(ctx, COG_ERR_LIMIT,
                    "mesher: these sizes would make about %s nodes and %s %s needing about %s, more than the "
                    "memory budget of %s (choose a larger size or interface size)",
                    nodes, cells, g->dim == 3 ? "tetrahedra" : "triangles", need, have);
}
