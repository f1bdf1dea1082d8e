/*
 * sample.c: geometry-based functions (Schmelzer, COG §2.5): a scalar image
 * (CT intensities, porosity) carried onto a mesh. Point values are the
 * trilinear interpolation of the image at each vertex, so they are
 * continuous; cell values are computed per region, from the voxels of the
 * cell's own label only, so that they jump across interfaces as the
 * paper's geometry-based functions do (a bone cell never averages in the
 * marrow beside it). Which voxel centres a cell holds is decided by exact
 * orientation tests, so the result does not depend on rounding.
 */
#include "cogmesh.h"
#include "predicates_private.h"
#include "util_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

void cog_scalar_grid_free(cog_scalar_grid *s)
{
    if (!s)
        return;
    free(s->value);
    memset(s, 0, sizeof *s);
}

/* Lower index and fraction of coordinate x along an axis of n samples. */
static void axis_cell(double x, double o, double h, int32_t n, int32_t *i0, double *f)
{
    if (n <= 1) {
        *i0 = 0;
        *f = 0;
        return;
    }
    double t = (x - o) / h;
    if (!(t > 0))
        t = 0;
    if (t > (double)(n - 1))
        t = (double)(n - 1);
    int32_t i = (int32_t)floor(t);
    if (i > n - 2)
        i = n - 2;
    *i0 = i;
    *f = t - (double)i;
}

double cog_scalar_grid_at(const cog_scalar_grid *s, const double x[3])
{
    const int32_t n[3] = {s->nx, s->ny, s->nz};
    int32_t i0[3];
    double f[3];
    for (int d = 0; d < 3; d++)
        axis_cell(x[d], s->origin[d], s->spacing[d], n[d], &i0[d], &f[d]);
    const size_t sx = 1, sy = (size_t)s->nx, sz = (size_t)s->nx * (size_t)s->ny;
    const size_t base = (size_t)i0[0] * sx + (size_t)i0[1] * sy + (size_t)i0[2] * sz;
    const size_t step[3] = {n[0] > 1 ? sx : 0, n[1] > 1 ? sy : 0, n[2] > 1 ? sz : 0};
    double v = 0;
    for (int c = 0; c < 8; c++) {
        double w = 1;
        size_t at = base;
        for (int d = 0; d < 3; d++) {
            int up = (c >> d) & 1;
            w *= up ? f[d] : 1 - f[d];
            at += up ? step[d] : 0;
        }
        if (w != 0)
            v += w * s->value[at];
    }
    return v;
}

typedef struct sampler {
    const cog_labelgrid *g;
    const cog_scalar_grid *s;
    bool same;                   /* s lies on the label grid */
    int dim;
} sampler;

static void voxel_centre(const cog_labelgrid *g, int32_t i, int32_t j, int32_t k, double p[3])
{
    p[0] = g->origin[0] + (double)i * g->spacing[0];
    p[1] = g->origin[1] + (double)j * g->spacing[1];
    p[2] = g->origin[2] + (double)k * g->spacing[2];
}

static double voxel_value(const sampler *sm, int32_t i, int32_t j, int32_t k)
{
    const cog_labelgrid *g = sm->g;
    if (sm->same)
        return sm->s->value[((size_t)k * (size_t)g->ny + (size_t)j) * (size_t)g->nx + (size_t)i];
    double p[3];
    voxel_centre(g, i, j, k, p);
    return cog_scalar_grid_at(sm->s, p);
}

static int32_t voxel_label(const cog_labelgrid *g, int32_t i, int32_t j, int32_t k)
{
    return cog_labelgrid_get(g, ((size_t)k * (size_t)g->ny + (size_t)j) * (size_t)g->nx + (size_t)i);
}

/* Index range [lo, hi] of voxel centres along an axis within [a, b]. */
static bool index_range(double a, double b, double o, double h, int32_t n, int32_t *lo, int32_t *hi)
{
    double ta = ceil((a - o) / h), tb = floor((b - o) / h);
    /* One voxel of slack each way: the exact tests decide. */
    ta -= 1;
    tb += 1;
    if (ta < 0)
        ta = 0;
    if (tb > (double)(n - 1))
        tb = (double)(n - 1);
    if (!(ta <= tb))
        return false;
    *lo = (int32_t)ta;
    *hi = (int32_t)tb;
    return true;
}

static bool inside_cell(const sampler *sm, const double *const p[4], const double q[3])
{
    if (sm->dim == 2)
        return cog_orient2d(q, p[1], p[2]) >= 0 && cog_orient2d(p[0], q, p[2]) >= 0 &&
               cog_orient2d(p[0], p[1], q) >= 0;
    return cog_orient3d(q, p[1], p[2], p[3]) >= 0 && cog_orient3d(p[0], q, p[2], p[3]) >= 0 &&
           cog_orient3d(p[0], p[1], q, p[3]) >= 0 && cog_orient3d(p[0], p[1], p[2], q) >= 0;
}

/* Mean of s over the voxel centres of label L inside the cell; false if
 * there is none. Rows of voxels are clipped to the cell's x extent by the
 * face planes in floating point, widened by a voxel, then tested exactly. */
static bool cell_mean(const sampler *sm, const double *const p[4], int32_t L, double *out)
{
    const cog_labelgrid *g = sm->g;
    const int K = sm->dim + 1;
    double lo[3], hi[3];
    for (int d = 0; d < 3; d++) {
        lo[d] = hi[d] = p[0][d];
        for (int v = 1; v < K; v++) {
            lo[d] = fmin(lo[d], p[v][d]);
            hi[d] = fmax(hi[d], p[v][d]);
        }
    }
    const int32_t n[3] = {g->nx, g->ny, g->nz};
    int32_t a[3] = {0, 0, 0}, b[3] = {0, 0, 0};
    for (int d = 0; d < sm->dim; d++)
        if (!index_range(lo[d], hi[d], g->origin[d], g->spacing[d], n[d], &a[d], &b[d]))
            return false;
    /* Half-spaces n.x + c >= 0 of the faces, each oriented toward the opposite vertex. */
    double pn[4][3], pc[4];
    for (int f = 0; f < K; f++) {
        double e1[3], e2[3], *nn = pn[f];
        const double *q0 = p[(f + 1) % K], *q1 = p[(f + 2) % K], *q2 = p[(f + 3) % K];
        if (sm->dim == 2) {
            nn[0] = -(q1[1] - q0[1]);
            nn[1] = q1[0] - q0[0];
            nn[2] = 0;
        } else {
            for (int d = 0; d < 3; d++) {
                e1[d] = q1[d] - q0[d];
                e2[d] = q2[d] - q0[d];
            }
            nn[0] = e1[1] * e2[2] - e1[2] * e2[1];
            nn[1] = e1[2] * e2[0] - e1[0] * e2[2];
            nn[2] = e1[0] * e2[1] - e1[1] * e2[0];
        }
        pc[f] = -(nn[0] * q0[0] + nn[1] * q0[1] + nn[2] * q0[2]);
        const double *opp = p[f];
        if (nn[0] * opp[0] + nn[1] * opp[1] + nn[2] * opp[2] + pc[f] < 0) {
            for (int d = 0; d < 3; d++)
                nn[d] = -nn[d];
            pc[f] = -pc[f];
        }
    }
    double sum = 0;
    int64_t count = 0;
    const double h = g->spacing[0], ox = g->origin[0];
    for (int32_t k = a[2]; k <= b[2]; k++)
        for (int32_t j = a[1]; j <= b[1]; j++) {
            double y = g->origin[1] + (double)j * g->spacing[1], z = g->origin[2] + (double)k * g->spacing[2];
            double xa = lo[0], xb = hi[0];
            for (int f = 0; f < K; f++) {
                double r = pn[f][1] * y + (sm->dim == 3 ? pn[f][2] * z : 0) + pc[f];
                if (pn[f][0] > 0)
                    xa = fmax(xa, -r / pn[f][0]);
                else if (pn[f][0] < 0)
                    xb = fmin(xb, -r / pn[f][0]);
            }
            int32_t ia, ib;
            if (!index_range(xa, xb, ox, h, g->nx, &ia, &ib))
                continue;
            for (int32_t i = ia; i <= ib; i++) {
                if (voxel_label(g, i, j, k) != L)
                    continue;
                double q[3];
                voxel_centre(g, i, j, k, q);
                if (sm->dim == 2)
                    q[2] = 0;
                if (!inside_cell(sm, p, q))
                    continue;
                sum += voxel_value(sm, i, j, k);
                count++;
            }
        }
    if (count == 0)
        return false;
    *out = sum / (double)count;
    return true;
}

/* The trilinear weights at c restricted to the corners of label L. */
static bool corner_value(const sampler *sm, const double c[3], int32_t L, double *out)
{
    const cog_labelgrid *g = sm->g;
    const int32_t n[3] = {g->nx, g->ny, sm->dim == 3 ? g->nz : 1};
    int32_t i0[3];
    double f[3];
    for (int d = 0; d < 3; d++)
        axis_cell(c[d], g->origin[d], g->spacing[d], n[d], &i0[d], &f[d]);
    double sum = 0, wsum = 0;
    for (int corner = 0; corner < 8; corner++) {
        double w = 1;
        int32_t ix[3];
        bool skip = false;
        for (int d = 0; d < 3; d++) {
            int up = (corner >> d) & 1;
            if (up && n[d] == 1)
                skip = true;
            w *= up ? f[d] : 1 - f[d];
            ix[d] = i0[d] + up;
        }
        if (skip || w == 0 || voxel_label(g, ix[0], ix[1], ix[2]) != L)
            continue;
        sum += w * voxel_value(sm, ix[0], ix[1], ix[2]);
        wsum += w;
    }
    if (!(wsum > 0))
        return false;
    *out = sum / wsum;
    return true;
}

/* Mean over the voxels of label L in the smallest cube of half-width r <=
 * 2 voxels around the voxel nearest c that holds any. */
static bool near_value(const sampler *sm, const double c[3], int32_t L, double *out)
{
    const cog_labelgrid *g = sm->g;
    const int32_t n[3] = {g->nx, g->ny, sm->dim == 3 ? g->nz : 1};
    int32_t m[3];
    for (int d = 0; d < 3; d++) {
        double t = n[d] > 1 ? floor((c[d] - g->origin[d]) / g->spacing[d] + 0.5) : 0;
        t = t < 0 ? 0 : t > (double)(n[d] - 1) ? (double)(n[d] - 1) : t;
        m[d] = (int32_t)t;
    }
    for (int32_t r = 0; r <= 2; r++) {
        int32_t a[3], b[3];
        for (int d = 0; d < 3; d++) {
            a[d] = m[d] - r < 0 ? 0 : m[d] - r;
            b[d] = m[d] + r > n[d] - 1 ? n[d] - 1 : m[d] + r;
        }
        double sum = 0;
        int64_t count = 0;
        for (int32_t k = a[2]; k <= b[2]; k++)
            for (int32_t j = a[1]; j <= b[1]; j++)
                for (int32_t i = a[0]; i <= b[0]; i++)
                    if (voxel_label(g, i, j, k) == L) {
                        sum += voxel_value(sm, i, j, k);
                        count++;
                    }
        if (count > 0) {
            *out = sum / (double)count;
            return true;
        }
    }
    return false;
}

cog_status cog_mesh_sample(cog_context *ctx, const cog_mesh *m, const cog_labelgrid *labels,
                           const cog_scalar_grid *s, double *point, double *cell, cog_sample_stats *stats)
{
    cog_sample_stats local;
    if (!stats)
        stats = &local;
    memset(stats, 0, sizeof *stats);
    if (!m || (m->dim != 2 && m->dim != 3))
        return cog_fail(ctx, COG_ERR_ARG, "sampling: expected a 2D or 3D mesh, found dimension %d", m ? (int)m->dim : 0);
    if (!s || !s->value || s->nx < 1 || s->ny < 1 || s->nz < 1)
        return cog_fail(ctx, COG_ERR_ARG, "sampling: expected a scalar image with values, found none");
    sampler sm = {.g = labels, .s = s, .dim = m->dim};
    sm.same = s->nx == labels->nx && s->ny == labels->ny && s->nz == labels->nz;
    for (int d = 0; d < 3; d++)
        sm.same = sm.same && s->spacing[d] == labels->spacing[d] && s->origin[d] == labels->origin[d];
    const int32_t sn[3] = {s->nx, s->ny, s->nz};
    for (cog_index v = 0; point && v < m->nvertex; v++) {
        double x[3];
        memcpy(x, m->xyz + 3 * (size_t)v, sizeof x);
        if (m->dim == 2)
            x[2] = s->origin[2];
        point[v] = cog_scalar_grid_at(s, x);
        bool out = false;
        for (int d = 0; d < m->dim; d++) {
            double h = 0.5 * s->spacing[d];
            out |= x[d] < s->origin[d] - h || x[d] > s->origin[d] + (double)(sn[d] - 1) * s->spacing[d] + h;
        }
        stats->vertices_outside += out;
    }
    const int K = m->dim + 1;
    for (cog_index c = 0; cell && c < m->ncell; c++) {
        const double *p[4] = {NULL, NULL, NULL, NULL};
        double cen[3] = {0, 0, 0};
        for (int v = 0; v < K; v++) {
            p[v] = m->xyz + 3 * (size_t)m->cells[(size_t)K * c + v];
            for (int d = 0; d < 3; d++)
                cen[d] += p[v][d] / K;
        }
        if (m->dim == 2)
            cen[2] = labels->origin[2];
        int32_t L = m->cell_label[c];
        double val;
        if (cell_mean(&sm, p, L, &val)) {
            stats->cells_mean++;
        } else if (corner_value(&sm, cen, L, &val)) {
            stats->cells_corner++;
        } else if (near_value(&sm, cen, L, &val)) {
            stats->cells_near++;
        } else {
            double x[3] = {cen[0], cen[1], m->dim == 2 ? s->origin[2] : cen[2]};
            val = cog_scalar_grid_at(s, x);
            stats->cells_free++;
        }
        cell[c] = val;
    }
    return COG_OK;
}
