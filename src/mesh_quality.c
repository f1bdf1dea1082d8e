/*
 * mesh_quality.c: the quality report of an output mesh (Schmelzer §5:
 * "what finite-element and finite-volume users check"), from the cog_mesh
 * arrays alone, on the physical coordinates as they are written.
 *
 * Per cell: the dihedral angles of a tetrahedron (2D: the interior angles
 * of a triangle), taken with atan2 of the cross and dot products of face
 * normals (edge vectors), which stays accurate near 0 and 180 degrees where
 * acos of a cosine does not; the radius-edge ratio (circumradius over the
 * shortest edge); whether the circumcentre lies in the cell's own region
 * (finite volumes need it for Voronoi boxes), through the geometry's region
 * call. The counts (histogram, thresholds) need only which 5-degree slot a
 * cell's extreme angles fall in, and that is read off a monotone
 * pseudo-angle (sin^2, reflected beyond 90 degrees) compared with the
 * slots' bounds; atan2 is taken only for a pseudo-angle within a relative
 * 1e-12 of a bound, or of the least (largest) one met so far, so the
 * figures are those of atan2 on every angle.
 *
 * Delaunay property, per interior facet (one between two output cells):
 * is the vertex of one cell opposite the facet strictly inside the
 * circumsphere (2D: circumcircle) of the other? Decided with the exact
 * predicates on the output coordinates: no tolerance, so a configuration
 * that was cospherical in the lattice units of the Delaunay stage but whose
 * physical coordinates were rounded apart counts as the violation it is in
 * the written mesh; such violations, of the size of rounding relative to
 * the facet, are counted apart as well. Facets are matched on their
 * vertices: a counting sort on the smallest vertex, reading the cells once
 * in order, then each (short) bucket matched on the others through a small
 * hash table. The two cells on a facet test one determinant of the same
 * five points (the in-sphere determinant is antisymmetric in its points),
 * so one test decides the facet unless its cell is flat. Exact ties, the
 * common case on lattice coordinates, end in the predicates' fixed-point
 * stage.
 *
 * Gabriel property, per facet of m->facets (interfaces and the domain
 * boundary): no mesh vertex strictly inside the facet's diametral sphere
 * (the smallest sphere through its vertices; 2D: the circle with the
 * segment as diameter). Vertices are found through a uniform bucket grid of
 * about one vertex per bucket, so the pass is linear for meshes whose facets
 * are not much larger than the local vertex spacing. The centre and radius
 * are computed in doubles, and on lattice meshes vertices ON those spheres
 * are the normal case (the corners of a square on the sphere of a triangle
 * spanning its diagonal), so "strictly inside" means
 * |x - c|^2 < r^2 (1 - 1e-12): about 10^4 times the rounding of the computed
 * distances, far below any geometric distance in a mesh. A vertex inside by
 * less than that is taken as on the sphere; for a report that is exact
 * enough.
 */
#include "mesh_quality_private.h"
#include "predicates_private.h"
#include "vec3_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

#define RAD_TO_DEG (180.0 / 3.14159265358979323846)

/* A Delaunay violation smaller than this, relative to the facet's scale,
 * is one of rounding (see violation_size). */
#define ROUNDING_VIOLATION 1e-10

/* The relative margin of "strictly inside a diametral sphere" (see above). */
#define GABRIEL_MARGIN 1e-12


static double norm3(const double *a)
{
    return sqrt(cog_dot3(a, a));
}

/* Pseudo-angles for an angle given as atan2(sqrt(S), c), S >= 0: *p
 * increases with the angle and *q with its supplement, both from 0 to 2,
 * without a square root or an arc tangent (sin^2 of the angle, reflected
 * beyond 90 degrees). Their slope is at most 1 per radian, so a gap in
 * them is at least as large in the angle. Returns 0 when S = c = 0 (or
 * the squares leave the normal range), where only atan2 says what it
 * returns. */
static int pseudo_angles(double S, double c, double *p, double *q)
{
    double den = S + c * c;
    *p = *q = 0;
    if (!(den >= 0x1p-1000 && den <= 0x1p+1000))
        return 0;
    double t = S / den;
    *p = c < 0 ? 2 - t : t;
    *q = c > 0 ? 2 - t : t;
    return 1;
}

/* A pseudo-angle this much (relative) beyond another is the pseudo-angle
 * of a larger angle also after the few roundings of the pseudo-angles, of
 * atan2 and of the conversion to degrees: far more than those, so every
 * decision taken on pseudo-angles outside this margin is the one atan2
 * would give, and inside it atan2 decides. */
#define PSEUDO_MARGIN 1e-12

/* A cell's angles atan2(s[i], c[i]), s[i] the root of S[i], with their
 * pseudo-angles; ok = 0 when some angle has none. */
typedef struct angle_set {
    int n;
    bool ok, root;      /* root: s[] given, else s = sqrt(S) */
    double S[6], s[6], c[6], p[6], q[6];
    double pmin, qmin;  /* least pseudo-angle and least supplement one */
} angle_set;

static void angle_set_finish(angle_set *A)
{
    A->ok = true;
    A->pmin = A->qmin = INFINITY;
    for (int i = 0; i < A->n; i++) {
        if (!pseudo_angles(A->S[i], A->c[i], &A->p[i], &A->q[i]))
            A->ok = false;
        A->pmin = A->p[i] < A->pmin ? A->p[i] : A->pmin;
        A->qmin = A->q[i] < A->qmin ? A->q[i] : A->qmin;
    }
}

/* The smallest (low) or largest angle in degrees, exactly as atan2 of
 * every one would give it: only those near the extreme pseudo-angle can
 * be it. */
static double extreme_angle(const angle_set *A, bool low)
{
    double lim = (low ? A->pmin : A->qmin) * (1 + PSEUDO_MARGIN), r = low ? 180 : 0;
    for (int i = 0; i < A->n; i++) {
        if (A->ok && (low ? A->p[i] : A->q[i]) > lim)
            continue;
        double a = atan2(A->root ? A->s[i] : sqrt(A->S[i]), A->c[i]) * RAD_TO_DEG;
        /* As fmin/fmax: a NaN leaves r. */
        if (low ? a < r : a > r)
            r = a;
    }
    return r;
}

/* The angles of a cell. */
static void cell_angles(int dim, const double *const p[4], angle_set *A)
{
    int n = 0;
    if (dim == 2) {
        for (int i = 0; i < 3; i++) {
            double u[3], v[3], w[3];
            cog_sub3(p[(i + 1) % 3], p[i], u);
            cog_sub3(p[(i + 2) % 3], p[i], v);
            u[2] = v[2] = 0;
            cog_cross3(u, v, w);
            A->s[n] = fabs(w[2]);
            A->S[n] = w[2] * w[2];
            A->c[n++] = cog_dot3(u, v);
        }
        A->root = true;
    } else {
        /* Normals of the faces opposite each vertex, all outward (or all
         * inward for a negative cell): the dihedral angle at the edge two
         * faces share is 180 degrees minus the angle of their normals. */
        static const int face[4][3] = {{1, 2, 3}, {0, 3, 2}, {0, 1, 3}, {0, 2, 1}};
        double nrm[4][3];
        for (int f = 0; f < 4; f++) {
            double u[3], v[3];
            cog_sub3(p[face[f][1]], p[face[f][0]], u);
            cog_sub3(p[face[f][2]], p[face[f][0]], v);
            cog_cross3(u, v, nrm[f]);
        }
        for (int i = 0; i < 4; i++)
            for (int j = i + 1; j < 4; j++) {
                double w[3];
                cog_cross3(nrm[i], nrm[j], w);
                A->S[n] = cog_dot3(w, w);
                A->c[n++] = -cog_dot3(nrm[i], nrm[j]);
            }
        A->root = false;
    }
    A->n = n;
    angle_set_finish(A);
}

/* The report's angle thresholds are multiples of 5 degrees: t[j] is the
 * pseudo-angle of 5 (j + 1) degrees, j = 0..34, and t[35..63] infinite
 * so that a binary search needs no bounds. */
#define NSLOT 35
#define NSLOT_PAD 64

static void slot_thresholds(double t[NSLOT_PAD])
{
    for (int j = 0; j < NSLOT_PAD; j++) {
        double a = 5.0 * (j + 1) / RAD_TO_DEG, sn = sin(a), sq = sn * sn;
        t[j] = j >= NSLOT ? INFINITY : j + 1 < 18 ? sq : j + 1 == 18 ? 1 : 2 - sq;
    }
}

/* The j with 5 j < angle < 5 (j + 1) degrees for pseudo-angle P, or -1
 * when P is within the margin of a threshold. */
static int pseudo_slot(const double t[NSLOT_PAD], double P)
{
    /* The thresholds ascend: j counts those below P. */
    int j = 0;
    for (int step = NSLOT_PAD / 2; step > 0; step /= 2)
        j += t[j + step - 1] < P ? step : 0;
    if (j < NSLOT && P >= t[j] * (1 - PSEUDO_MARGIN))
        return -1;
    if (j > 0 && P <= t[j - 1] * (1 + PSEUDO_MARGIN))
        return -1;
    return j;
}


/* Centre and squared radius of the diametral sphere of facet v[0..dim-1]
 * (3D: the circumcircle's centre, in the triangle's plane; 2D: the
 * segment's midpoint). Returns 0 for a degenerate triangle, which has no
 * finite sphere through its vertices. */
static int diametral_sphere(int dim, const double *xyz, const cog_index *v, double c[3], double *r2)
{
    const double *a = xyz + 3 * (size_t)v[0], *b = xyz + 3 * (size_t)v[1];
    if (dim == 2) {
        double d[3];
        for (int k = 0; k < 3; k++)
            c[k] = 0.5 * (a[k] + b[k]);
        cog_sub3(a, c, d);
        d[2] = 0;
        *r2 = cog_dot3(d, d);
        return 1;
    }
    const double *q = xyz + 3 * (size_t)v[2];
    double u[3], w[3], n[3];
    cog_sub3(b, a, u);
    cog_sub3(q, a, w);
    cog_cross3(u, w, n);
    double nn = cog_dot3(n, n);
    if (!(nn > 0))
        return 0;
    /* c = a + (|u|^2 (w x n) + |w|^2 (n x u)) / (2 |n|^2). */
    double wxn[3], nxu[3], uu = cog_dot3(u, u), ww = cog_dot3(w, w);
    cog_cross3(w, n, wxn);
    cog_cross3(n, u, nxu);
    double off[3];
    for (int k = 0; k < 3; k++) {
        off[k] = (uu * wxn[k] + ww * nxu[k]) / (2 * nn);
        c[k] = a[k] + off[k];
    }
    *r2 = cog_dot3(off, off);
    return 1;
}

/* ---- per-cell figures ------------------------------------------------------ */

static void cell_figures(const cog_geometry *g, cog_mesh *m)
{
    cog_mesh_stats *q = &m->stats;
    int dim = m->dim, K = dim + 1;
    double sum_re = 0;
    int64_t inside = 0;
    q->min_angle = m->ncell ? 180 : 0;
    q->max_angle = 0;
    double t[NSLOT_PAD];
    slot_thresholds(t);
    /* Least pseudo-angles among the cells whose extreme angles went
     * through atan2: a cell beyond them cannot change min/max_angle. */
    double gp = INFINITY, gq = INFINITY;
    for (cog_index c = 0; c < m->ncell; c++) {
        const double *p[4];
        for (int i = 0; i < K; i++)
            p[i] = m->xyz + 3 * (size_t)m->cells[(size_t)K * c + i];
        angle_set A;
        cell_angles(dim, p, &A);
        /* Counts from the 5-degree slot of the extreme angles; atan2 only
         * next to a threshold or to the extremes so far. */
        int jmin = A.ok ? pseudo_slot(t, A.pmin) : -1;
        /* The largest angle counts only beyond 160 degrees: its supplement
         * against 20 (t[3]); -1 when too close to tell. */
        int over = !A.ok                                   ? -1
                   : A.qmin < t[3] * (1 - PSEUDO_MARGIN) ? 1
                   : A.qmin > t[3] * (1 + PSEUDO_MARGIN) ? 0
                                                         : -1;
        double amin = NAN, amax = NAN;
        if (jmin < 0 || !(A.pmin > gp * (1 + PSEUDO_MARGIN))) {
            amin = extreme_angle(&A, true);
            q->min_angle = fmin(q->min_angle, amin);
            if (A.ok)
                gp = A.pmin < gp ? A.pmin : gp;
        }
        if (over < 0 || !(A.qmin > gq * (1 + PSEUDO_MARGIN))) {
            amax = extreme_angle(&A, false);
            q->max_angle = fmax(q->max_angle, amax);
            if (A.ok)
                gq = A.qmin < gq ? A.qmin : gq;
        }
        bool under5;
        if (jmin < 0) {
            int bin = (int)(amin / 10);
            q->min_angle_histogram[bin < 0 ? 0 : bin > 17 ? 17 : bin]++;
            q->angle_under[0] += amin < 10;
            q->angle_under[1] += amin < 15;
            q->angle_under[2] += amin < 20;
            under5 = amin < 5;
        } else {
            q->min_angle_histogram[jmin >> 1]++;
            q->angle_under[0] += jmin < 2;
            q->angle_under[1] += jmin < 3;
            q->angle_under[2] += jmin < 4;
            under5 = jmin < 1;
        }
        q->angle_over160 += over < 0 ? amax > 160 : over;

        /* The root of the least square is the least root. */
        double shortest2 = INFINITY;
        for (int i = 0; i < K; i++)
            for (int j = i + 1; j < K; j++) {
                double d[3];
                cog_sub3(p[i], p[j], d);
                if (dim == 2)
                    d[2] = 0;
                double l2 = cog_dot3(d, d);
                shortest2 = l2 < shortest2 ? l2 : shortest2;
            }
        double shortest = sqrt(shortest2);
        double cc[3], re = INFINITY;
        if (cog_circumcentre(dim, p, cc)) {
            double d[3];
            cog_sub3(cc, p[0], d);
            if (dim == 2)
                d[2] = 0;
            re = norm3(d) / shortest;
            if (g) {
                bool in_box = true;
                for (int k = 0; k < dim; k++)
                    in_box &= cc[k] >= g->lo[k] && cc[k] <= g->hi[k];
                if (in_box) {
                    cog_node n;
                    cog_node_init(&n, cc[0], cc[1], dim == 3 ? cc[2] : 0);
                    inside += cog_geometry_region(g, &n, NULL) == m->cell_label[c];
                }
            }
        }
        if (dim == 3 && under5 && re < 2)
            q->slivers++;
        q->max_radius_edge = re > q->max_radius_edge ? re : q->max_radius_edge;
        sum_re += isfinite(re) ? re : 0;
    }
    q->mean_radius_edge = m->ncell ? sum_re / (double)m->ncell : 0;
    q->circumcentre_inside = m->ncell ? (double)inside / (double)m->ncell : 0;
}

/* ---- Delaunay property of interior facets ---------------------------------- */

/* A slot of the per-bucket table that matches facets: the key, the record
 * of the cell that waits for its neighbour (-1: none), and the bucket the
 * slot belongs to (so that the table is never cleared). */
typedef struct facet_slot {
    uint64_t key;
    int64_t rec;
    uint32_t bucket;
} facet_slot;

/* Do the points take at most two values along every axis? Then they are
 * corners of one axis-aligned box and lie exactly on its circumsphere. */
static bool box_corners(int dim, const double *const *p, int n)
{
    for (int d = 0; d < dim; d++) {
        double u = p[0][d], w = u;
        for (int i = 1; i < n; i++) {
            double c = p[i][d];
            if (c == u || c == w)
                continue;
            if (w != u)
                return false;
            w = c;
        }
    }
    return true;
}

/* Sign of "vertex w lies strictly inside the circumsphere of the cell
 * made of facet f and apex", corrected for that cell's orientation (the
 * product of the two signs does not depend on the order of the cell's
 * vertices); 0 if the cell is flat, *flat then set. Octree meshes are full
 * of exact ties, and among physical coordinates that are not binary
 * fractions the exact predicate's slow stages decide each of them; the
 * corners of an octree cell, the most common tie, are told by their
 * coordinates first. */
static int opposite_inside(int dim, const double *x, const cog_index f[3], cog_index apex, cog_index w, bool *flat)
{
    const double *p0 = x + 3 * (size_t)f[0], *p1 = x + 3 * (size_t)f[1];
    const double *pa = x + 3 * (size_t)apex, *pw = x + 3 * (size_t)w;
    *flat = false;
    if (dim == 2) {
        const double *pts[4] = {p0, p1, pa, pw};
        if (box_corners(2, pts, 4))
            return 0;
        int o = cog_orient2d(p0, p1, pa);
        *flat = o == 0;
        return o ? o * cog_incircle(p0, p1, pa, pw) : 0;
    }
    const double *p2 = x + 3 * (size_t)f[2];
    const double *pts[5] = {p0, p1, p2, pa, pw};
    if (box_corners(3, pts, 5))
        return 0;
    int o = cog_orient3d(p0, p1, p2, pa);
    *flat = o == 0;
    return o ? o * cog_insphere(p0, p1, p2, pa, pw) : 0;
}

/* The in-sphere determinant of a violation relative to L^(dim+2), L the
 * largest distance of the cell's vertices (facet f and apex) from the
 * opposite vertex opp: about 1 for a plain violation, at the rounding level
 * (1e-16) for cospherical points rounded apart. Doubles suffice for a
 * size, and the order of the cell's vertices changes it only by rounding,
 * far from the threshold either way. */
static double violation_size(int dim, const double *x, const cog_index f[3], cog_index apex, cog_index opp)
{
    int K = dim + 1;
    const double *w = x + 3 * (size_t)opp;
    double r[4][4], big = 0;
    for (int i = 0; i < K; i++) {
        const double *p = x + 3 * (size_t)(i < dim ? f[i] : apex);
        double l = 0;
        for (int d = 0; d < dim; d++) {
            r[i][d] = p[d] - w[d];
            l += r[i][d] * r[i][d];
        }
        r[i][dim] = l;
        big = fmax(big, sqrt(l));
    }
    double det;
    if (dim == 2) {
        det = r[0][0] * (r[1][1] * r[2][2] - r[1][2] * r[2][1]) - r[0][1] * (r[1][0] * r[2][2] - r[1][2] * r[2][0]) +
              r[0][2] * (r[1][0] * r[2][1] - r[1][1] * r[2][0]);
    } else {
        /* Cofactor expansion along the first row of the 4 x 4 matrix. */
        det = 0;
        for (int c = 0; c < 4; c++) {
            int k[3], n = 0;
            for (int j = 0; j < 4; j++)
                if (j != c)
                    k[n++] = j;
            double minor = r[1][k[0]] * (r[2][k[1]] * r[3][k[2]] - r[2][k[2]] * r[3][k[1]]) -
                           r[1][k[1]] * (r[2][k[0]] * r[3][k[2]] - r[2][k[2]] * r[3][k[0]]) +
                           r[1][k[2]] * (r[2][k[0]] * r[3][k[1]] - r[2][k[1]] * r[3][k[0]]);
            det += (c & 1 ? -1 : 1) * r[0][c] * minor;
        }
    }
    double b2 = big * big, scale = dim == 2 ? b2 * b2 : b2 * b2 * big;
    return scale > 0 ? fabs(det) / scale : INFINITY;
}

static cog_status delaunay_check(cog_context *ctx, cog_mesh *m)
{
    int dim = m->dim, K = dim + 1;
    size_t nv = (size_t)m->nvertex, nk = (size_t)K * (size_t)m->ncell;
    cog_status st = COG_OK;
    size_t *start = cog_alloc_array(ctx, nv + 1, sizeof *start, true, "quality: facet buckets", &st);
    /* Per facet: its two larger vertices (2D: one, and 0) and the apex,
     * together so that the scatter below writes one place per facet. */
    uint32_t *rec = start ? cog_alloc_array(ctx, 3 * nk, sizeof *rec, false, "quality: facets", &st) : NULL;
    facet_slot *table = NULL;
    if (!rec)
        goto done;

    /* Counting sort of the cells' facets on their smallest vertex; each
     * record carries what the check needs (the other vertices, packed in
     * the key, and the apex), so that the cells are read once, in order,
     * and each bucket lists its facets by increasing cell. */
    for (cog_index c = 0; c < m->ncell; c++) {
        const cog_index *v = m->cells + (size_t)K * c;
        for (int j = 0; j < K; j++) {
            cog_index lo = COG_INDEX_MAX;
            for (int i = 0; i < K; i++)
                if (i != j && v[i] < lo)
                    lo = v[i];
            start[lo + 1]++;
        }
    }
    size_t most = 0;
    for (size_t i = 0; i < nv; i++) {
        most = start[i + 1] > most ? start[i + 1] : most;
        start[i + 1] += start[i];
    }
    for (cog_index c = 0; c < m->ncell; c++) {
        const cog_index *v = m->cells + (size_t)K * c;
        for (int j = 0; j < K; j++) {
            cog_index lo = COG_INDEX_MAX;
            for (int i = 0; i < K; i++)
                if (i != j && v[i] < lo)
                    lo = v[i];
            uint32_t o[2] = {0, 0};
            int k = 0;
            for (int i = 0; i < K; i++)
                if (i != j && v[i] != lo)
                    o[k++] = (uint32_t)v[i];
            if (k == 2 && o[0] > o[1]) {
                uint32_t t = o[0];
                o[0] = o[1];
                o[1] = t;
            }
            uint32_t *r = rec + 3 * start[lo]++;
            r[0] = o[0];
            r[1] = o[1];
            r[2] = (uint32_t)v[j];
        }
    }
    /* A table of at least twice the largest bucket, open addressing. */
    int bits = 4;
    while (((size_t)1 << bits) < 2 * most)
        bits++;
    size_t mask = ((size_t)1 << bits) - 1;
    table = cog_alloc_array(ctx, mask + 1, sizeof *table, true, "quality: facet table", &st);
    if (!table)
        goto done;

    /* start[i] is now the end of bucket i, and the start of bucket i+1.
     * In each bucket a facet waits in the table until the next cell on it
     * comes: the pairs are those of consecutive cells in the order of the
     * sort on (key, cell). A conforming mesh has no third cell on a facet;
     * if one had, the pairs are still checked. */
    int64_t bad = 0, rounding = 0;
    size_t b0 = 0;
    for (size_t vtx = 0; vtx < nv; vtx++) {
        size_t b1 = start[vtx];
        uint32_t stamp = (uint32_t)vtx + 1;
        for (size_t e = b0; e < b1; e++) {
            uint64_t key = ((uint64_t)rec[3 * e] << 32) | rec[3 * e + 1];
            size_t h = (size_t)((key * UINT64_C(0x9E3779B97F4A7C15)) >> (64 - bits));
            while (table[h].bucket == stamp && table[h].key != key)
                h = (h + 1) & mask;
            facet_slot *sl = &table[h];
            if (sl->bucket != stamp || sl->rec < 0) {
                sl->bucket = stamp;
                sl->key = key;
                sl->rec = (int64_t)e;
                continue;
            }
            /* Both cells' tests are one determinant of the same five
             * points, so the second is needed only when the first cell is
             * flat. */
            size_t ea = (size_t)sl->rec, eb = e;
            sl->rec = -1;
            cog_index f[3] = {(cog_index)vtx, (cog_index)rec[3 * e], (cog_index)rec[3 * e + 1]};
            cog_index pa = (cog_index)rec[3 * ea + 2], pb = (cog_index)rec[3 * eb + 2];
            bool flat;
            int r = opposite_inside(dim, m->xyz, f, pa, pb, &flat);
            if (flat) {
                r = opposite_inside(dim, m->xyz, f, pb, pa, &flat);
                cog_index t = pa;
                pa = pb;
                pb = t;
            }
            if (r > 0) {
                bad++;
                rounding += violation_size(dim, m->xyz, f, pa, pb) < ROUNDING_VIOLATION;
            }
        }
        b0 = b1;
    }
    m->stats.non_delaunay = bad;
    m->stats.non_delaunay_rounding = rounding;
done:
    free(table);
    free(rec);
    free(start);
    return st;
}

/* ---- Gabriel property of boundary facets ----------------------------------- */

typedef struct vertex_grid {
    int dim;
    double lo[3], inv[3];   /* bucket of x along d: (x - lo) * inv */
    int64_t n[3];           /* buckets per axis */
    size_t *start;          /* [nbucket + 1] */
    cog_index *vertex;      /* [nvertex], bucket by bucket */
} vertex_grid;

static int64_t bucket_coord(const vertex_grid *G, int d, double x)
{
    double u = (x - G->lo[d]) * G->inv[d];
    if (!(u > 0))
        return 0;
    if (u >= (double)(G->n[d] - 1))
        return G->n[d] - 1;
    return (int64_t)u;
}

static size_t bucket_of(const vertex_grid *G, const double *x)
{
    size_t b = 0;
    for (int d = G->dim - 1; d >= 0; d--)
        b = b * (size_t)G->n[d] + (size_t)bucket_coord(G, d, x[d]);
    return b;
}

static cog_status grid_build(cog_context *ctx, const cog_mesh *m, vertex_grid *G)
{
    int dim = m->dim;
    memset(G, 0, sizeof *G);
    G->dim = dim;
    G->n[0] = G->n[1] = G->n[2] = 1;
    double hi[3] = {0, 0, 0}, ext_max = 0;
    for (int d = 0; d < dim; d++) {
        G->lo[d] = INFINITY;
        hi[d] = -INFINITY;
    }
    for (cog_index v = 0; v < m->nvertex; v++)
        for (int d = 0; d < dim; d++) {
            G->lo[d] = fmin(G->lo[d], m->xyz[3 * (size_t)v + d]);
            hi[d] = fmax(hi[d], m->xyz[3 * (size_t)v + d]);
        }
    for (int d = 0; d < dim; d++)
        ext_max = fmax(ext_max, hi[d] - G->lo[d]);
    /* Cubic buckets of about one vertex each over the axes the vertices
     * spread along; an axis without extent gets one bucket. */
    double vol = 1;
    int spread = 0;
    for (int d = 0; d < dim; d++)
        if (hi[d] - G->lo[d] > 1e-9 * ext_max) {
            vol *= hi[d] - G->lo[d];
            spread++;
        }
    double h = spread ? pow(vol / (double)(m->nvertex > 0 ? m->nvertex : 1), 1.0 / spread) : 0;
    size_t nb = 1;
    for (int d = 0; d < dim; d++) {
        double e = hi[d] - G->lo[d];
        double n = h > 0 && e > 1e-9 * ext_max ? ceil(e / h) : 1;
        G->n[d] = n > (double)m->nvertex + 1 ? (int64_t)m->nvertex + 1 : (int64_t)n;
        G->inv[d] = G->n[d] > 1 ? (double)G->n[d] / e : 0;
        if (!cog_mul_size(nb, (size_t)G->n[d], &nb))
            return cog_fail(ctx, COG_ERR_LIMIT, "quality: expected a vertex grid that fits in memory");
    }
    cog_status st = COG_OK;
    G->start = cog_alloc_array(ctx, nb + 1, sizeof *G->start, true, "quality: vertex grid", &st);
    G->vertex = G->start ? cog_alloc_array(ctx, (size_t)m->nvertex, sizeof *G->vertex, false,
                                           "quality: vertex grid", &st)
                         : NULL;
    if (!G->vertex)
        return st;
    for (cog_index v = 0; v < m->nvertex; v++)
        G->start[bucket_of(G, m->xyz + 3 * (size_t)v) + 1]++;
    for (size_t b = 0; b < nb; b++)
        G->start[b + 1] += G->start[b];
    for (cog_index v = 0; v < m->nvertex; v++)
        G->vertex[G->start[bucket_of(G, m->xyz + 3 * (size_t)v)]++] = v;
    for (size_t b = nb; b > 0; b--)
        G->start[b] = G->start[b - 1];
    G->start[0] = 0;
    return COG_OK;
}

static void grid_free(vertex_grid *G)
{
    free(G->start);
    free(G->vertex);
}

/* Is some vertex other than the facet's own strictly inside the sphere? */
static bool vertex_inside(const vertex_grid *G, const cog_mesh *m, const cog_index *fv, const double c[3],
                          double r2)
{
    int dim = m->dim;
    double r = sqrt(r2), lim = r2 * (1 - GABRIEL_MARGIN);
    int64_t b_lo[3] = {0, 0, 0}, b_hi[3] = {0, 0, 0};
    for (int d = 0; d < dim; d++) {
        b_lo[d] = bucket_coord(G, d, c[d] - r);
        b_hi[d] = bucket_coord(G, d, c[d] + r);
    }
    for (int64_t k = b_lo[2]; k <= b_hi[2]; k++)
        for (int64_t j = b_lo[1]; j <= b_hi[1]; j++)
            for (int64_t i = b_lo[0]; i <= b_hi[0]; i++) {
                size_t b = (size_t)i + (size_t)G->n[0] * ((size_t)j + (size_t)G->n[1] * (size_t)k);
                for (size_t e = G->start[b]; e < G->start[b + 1]; e++) {
                    cog_index v = G->vertex[e];
                    if (v == fv[0] || v == fv[1] || (dim == 3 && v == fv[2]))
                        continue;
                    double d[3];
                    cog_sub3(m->xyz + 3 * (size_t)v, c, d);
                    if (dim == 2)
                        d[2] = 0;
                    if (cog_dot3(d, d) < lim)
                        return true;
                }
            }
    return false;
}

static cog_status gabriel_check(cog_context *ctx, cog_mesh *m)
{
    vertex_grid G;
    cog_status st = grid_build(ctx, m, &G);
    if (st != COG_OK) {
        grid_free(&G);
        return st;
    }
    int64_t good = 0;
    for (cog_index f = 0; f < m->nfacet; f++) {
        const cog_index *fv = m->facets + (size_t)m->dim * f;
        double c[3], r2;
        if (diametral_sphere(m->dim, m->xyz, fv, c, &r2) && !vertex_inside(&G, m, fv, c, r2))
            good++;
    }
    m->stats.boundary_facets = m->nfacet;
    m->stats.gabriel_facets = good;
    grid_free(&G);
    return COG_OK;
}

/* ---- the report ------------------------------------------------------------ */

cog_status cog_mesh_quality_report(cog_context *ctx, const cog_geometry *g, cog_mesh *m)
{
    cog_mesh_stats *q = &m->stats;
    q->non_delaunay = q->non_delaunay_rounding = 0;
    q->min_angle = q->max_angle = 0;
    q->max_radius_edge = q->mean_radius_edge = 0;
    q->slivers = 0;
    q->circumcentre_inside = 0;
    memset(q->min_angle_histogram, 0, sizeof q->min_angle_histogram);
    memset(q->angle_under, 0, sizeof q->angle_under);
    q->angle_over160 = 0;
    q->boundary_facets = q->gabriel_facets = 0;
    if (m->dim != 2 && m->dim != 3)
        return cog_fail(ctx, COG_ERR_ARG, "quality: expected a 2D or 3D mesh, found dimension %d", (int)m->dim);
    cell_figures(g, m);
    cog_status st = delaunay_check(ctx, m);
    if (st == COG_OK)
        st = gabriel_check(ctx, m);
    return st;
}
