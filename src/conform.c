/*
 * conform.c: boundary-conforming Delaunay meshes for finite volumes, the
 * target of Schmelzer §3.2 (Voronoi boxes cut cleanly by the interfaces),
 * after Si, Gaertner & Fuhrmann, "Boundary conforming Delaunay mesh
 * generation" (2010): a Delaunay mesh is boundary conforming when every
 * boundary facet (2D: segment) has an empty diametral sphere (circle), its
 * Gabriel property; then the facet's circumcentre lies on its dual Voronoi
 * edge, and the Voronoi box of every vertex is cut by the boundary along
 * the mesh's own facets.
 *
 * The boundary facets here are those between cells of different labels
 * (background included) and those on the hull, which is the box. Facets
 * whose diametral sphere holds a vertex ("encroached") are split, by
 * Delaunay refinement: the new point goes where the facet's dual line (the
 * normal through its circumcentre) crosses the classification boundary
 * (the geometry's face call on a short segment of that line), or, for a
 * hull facet, to the circumcentre itself on the box plane (the plane
 * coordinate kept bit for bit). Where the circumcentre lies outside the
 * facet (an obtuse facet), the longest edge is split the same way at its
 * midpoint; failing that, the other edges' midpoints, the centroid and the
 * lines from the encroaching apexes are tried (split_point). A point is
 * used only if it lies strictly inside the
 * circumsphere of a cell on the facet (so the facet is destroyed: every
 * point added makes progress); otherwise the facet is left. Points go in
 * incrementally through the mesher's insertion (its frame and rounding),
 * the new cells are tagged by the mesher's rule, and the rounds go on until
 * no facet is encroached or the budget is spent.
 *
 * Which vertices to test. In a Delaunay triangulation the spheres through
 * a facet's vertices form a pencil whose centres run along the facet's
 * normal line; the power of a point with respect to them is affine in the
 * centre's position. The circumspheres of the two cells on the facet are
 * empty (the outer half-space too, for a hull facet), so every sphere of
 * the pencil between them is empty. The diametral sphere, centred in the
 * facet's plane, is therefore empty unless it lies outside that range, and
 * then it holds the apex of the cell on that side: testing the (one or two)
 * apexes is exact, not a heuristic. The tests run on the coordinates the
 * kernel triangulated (lattice units), where this holds.
 */
#include "conform_private.h"
#include "vec3_private.h"

#include <math.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

/* A point closer to the diametral sphere than this, relative to the size of
 * the expression, counts as on it: the corners of lattice squares are
 * exactly cocircular (the fourth corner sits on the sphere of the other
 * three), and rounding of the double evaluation is some 1e-15 of it. */
#define ON_SPHERE 1e-12

/* Rounds of splitting at most: each removes the facets it splits, and the
 * count of encroached facets falls geometrically on every input measured. */
#define MAX_ROUNDS 200
#define STALL_ROUNDS 8

typedef struct conform_state {
    cog_octree *t;
    cog_dt2 *d2;
    cog_dt3 *d3;
    int dim, K;
} conform_state;

static cog_index nslot_of(const conform_state *s)
{
    return s->dim == 3 ? s->d3->nslot : s->d2->nslot;
}

static const cog_index *verts(const conform_state *s, cog_index c)
{
    return s->dim == 3 ? cog_dt3_cell_vertices(s->d3, c) : cog_dt2_cell_vertices(s->d2, c);
}

static const cog_index *links(const conform_state *s, cog_index c)
{
    return s->dim == 3 ? cog_dt3_cell_links(s->d3, c) : cog_dt2_cell_links(s->d2, c);
}

static bool finite(const conform_state *s, cog_index c)
{
    return s->dim == 3 ? cog_dt3_cell_finite(s->d3, c) : cog_dt2_cell_finite(s->d2, c);
}

/* Kernel coordinates of vertex v (3 entries in 3D, 2 in 2D). */
static const double *kx(const conform_state *s, cog_index v)
{
    return s->dim == 3 ? s->d3->xyz + 3 * (size_t)v : s->d2->xy + 2 * (size_t)v;
}


/* Is p strictly inside the diametral sphere of triangle abc? With q = p - a,
 * u = b - a, v = c - a, w = u x v, the circumcentre is
 * a + ((|u|^2 v - |v|^2 u) x w) / (2 |w|^2), so the power of p times |w|^2
 * is |q|^2 |w|^2 - q . ((|u|^2 v - |v|^2 u) x w): no division, no square
 * root on the decision. */
static bool in_diametral3(const double *a, const double *b, const double *c, const double *p)
{
    double u[3], v[3], q[3], w[3], X[3], Xw[3];
    cog_sub3(b, a, u);
    cog_sub3(c, a, v);
    cog_sub3(p, a, q);
    cog_cross3(u, v, w);
    double uu = cog_dot3(u, u), vv = cog_dot3(v, v), qq = cog_dot3(q, q), ww = cog_dot3(w, w);
    for (int k = 0; k < 3; k++)
        X[k] = uu * v[k] - vv * u[k];
    cog_cross3(X, w, Xw);
    double pw = qq * ww - cog_dot3(q, Xw);
    double size = qq * ww + sqrt(qq * cog_dot3(X, X) * ww);
    return pw < -ON_SPHERE * size;
}

/* Is p strictly inside the circle with diameter ab (2D)? */
static bool in_diametral2(const double *a, const double *b, const double *p)
{
    double u0 = a[0] - p[0], u1 = a[1] - p[1], v0 = b[0] - p[0], v1 = b[1] - p[1];
    double d = u0 * v0 + u1 * v1;
    return d < -ON_SPHERE * sqrt((u0 * u0 + u1 * u1) * (v0 * v0 + v1 * v1));
}

/* The facet opposite vertex j of cell c, its vertices into f[] (dim of them). */
static void facet_vertices(const conform_state *s, cog_index c, int j, cog_index *f)
{
    const cog_index *v = verts(s, c);
    for (int i = 0, k = 0; i < s->K; i++)
        if (i != j)
            f[k++] = v[i];
}

/* Is the boundary facet opposite vertex j of c encroached by an apex? */
static bool encroached(const conform_state *s, cog_index c, int j)
{
    cog_index f[3];
    facet_vertices(s, c, j, f);
    cog_index link = links(s, c)[j], nb = link / s->K;
    cog_index apex[2] = {verts(s, c)[j], finite(s, nb) ? verts(s, nb)[link % s->K] : COG_NONE};
    for (int i = 0; i < 2; i++) {
        if (apex[i] == COG_NONE)
            continue;
        bool in = s->dim == 3 ? in_diametral3(kx(s, f[0]), kx(s, f[1]), kx(s, f[2]), kx(s, apex[i]))
                              : in_diametral2(kx(s, f[0]), kx(s, f[1]), kx(s, apex[i]));
        if (in)
            return true;
    }
    return false;
}

typedef struct facet_rec {
    cog_index cell;
    int32_t j;
} facet_rec;

/* Encroached boundary facets, each once (hull facets from their finite
 * cell, interface facets from the lower-numbered cell), in slot order. */
static cog_status scan(cog_context *ctx, const conform_state *s, const int32_t *lab, facet_rec **out,
                       size_t *cap, size_t *n)
{
    *n = 0;
    cog_index nslot = nslot_of(s);
    for (cog_index c = 0; c < nslot; c++) {
        if (!finite(s, c))
            continue;
        for (int j = 0; j < s->K; j++) {
            cog_index nb = links(s, c)[j] / s->K;
            if (finite(s, nb) && (nb < c || lab[nb] == lab[c]))
                continue;
            if (!encroached(s, c, j))
                continue;
            cog_status st = cog_grow(ctx, (void **)out, cap, *n + 1, sizeof **out, "conforming facets");
            if (st != COG_OK)
                return st;
            (*out)[(*n)++] = (facet_rec){c, j};
        }
    }
    return COG_OK;
}

/* Circumcentre and squared radius of a finite cell in physical coordinates;
 * false if it is flat in doubles. */
static bool cell_sphere(const conform_state *s, cog_index c, double cc[3], double *r2)
{
    const cog_index *v = verts(s, c);
    const double *p[4];
    for (int i = 0; i < s->K; i++)
        p[i] = s->t->node_xyz + 3 * (size_t)v[i];
    double a[3], b[3];
    cog_sub3(p[1], p[0], a);
    cog_sub3(p[2], p[0], b);
    if (s->dim == 2) {
        double den = 2 * (a[0] * b[1] - a[1] * b[0]);
        if (den == 0)
            return false;
        double aa = a[0] * a[0] + a[1] * a[1], bb = b[0] * b[0] + b[1] * b[1];
        double dx = (b[1] * aa - a[1] * bb) / den, dy = (a[0] * bb - b[0] * aa) / den;
        cc[0] = p[0][0] + dx;
        cc[1] = p[0][1] + dy;
        cc[2] = 0;
        *r2 = dx * dx + dy * dy;
        return true;
    }
    double d[3], bxd[3], dxa[3], axb[3];
    cog_sub3(p[3], p[0], d);
    cog_cross3(b, d, bxd);
    cog_cross3(d, a, dxa);
    cog_cross3(a, b, axb);
    double den = 2 * cog_dot3(a, bxd);
    if (den == 0)
        return false;
    double aa = cog_dot3(a, a), bb = cog_dot3(b, b), dd = cog_dot3(d, d), o[3];
    for (int k = 0; k < 3; k++) {
        o[k] = (aa * bxd[k] + bb * dxa[k] + dd * axb[k]) / den;
        cc[k] = p[0][k] + o[k];
    }
    *r2 = cog_dot3(o, o);
    return true;
}

/* Does a point at x destroy the facet, i.e. lie strictly inside the
 * circumsphere of one of its cells? (A cell flat in doubles: assumed.) */
static bool kills(const conform_state *s, cog_index c, cog_index nb, const double x[3])
{
    cog_index cells[2] = {c, finite(s, nb) ? nb : COG_NONE};
    for (int i = 0; i < 2; i++) {
        if (cells[i] == COG_NONE)
            continue;
        double cc[3], r2, d[3];
        if (!cell_sphere(s, cells[i], cc, &r2))
            return true;
        cog_sub3(x, cc, d);
        if (s->dim == 2)
            d[2] = 0;
        if (cog_dot3(d, d) < r2 * (1 - 1e-9))
            return true;
    }
    return false;
}

static void clamp_to_box(const cog_lattice *L, double x[3])
{
    for (int d = 0; d < L->dim; d++)
        x[d] = x[d] < L->lo[d] ? L->lo[d] : x[d] > L->hi[d] ? L->hi[d] : x[d];
}

/* The first crossing of the classification boundary on the segment
 * p1 -> p2 (classified from node `near`), into x; false if none. */
static bool boundary_on_segment(conform_state *s, const double p1[3], const double p2[3], cog_index near,
                                double x[3])
{
    cog_octree *t = s->t;
    cog_node h, n1, n2, ni;
    const double *y = t->node_xyz + 3 * (size_t)near;
    cog_node_init(&h, y[0], y[1], y[2]);
    h.hint = t->node_hint[near];
    h.region = t->node_region[near];
    cog_node_init(&n1, p1[0], p1[1], s->dim == 3 ? p1[2] : 0);
    cog_node_init(&n2, p2[0], p2[1], s->dim == 3 ? p2[2] : 0);
    cog_geometry_region(t->geo, &n1, &h);
    cog_geometry_region(t->geo, &n2, &n1);
    t->region_calls += 2;
    cog_node_init(&ni, 0, 0, 0);
    t->face_calls++;
    if (!cog_geometry_face(t->geo, &ni, &n1, &n2))
        return false;
    const cog_node *on[2] = {&n1, &n2};
    cog_keep_planes(on, 2, ni.x);
    memcpy(x, ni.x, sizeof ni.x);
    return true;
}

/* Box planes the split point must stay on: those the facet touches (a
 * vertex with that box coordinate, bit for bit) and that its diametral
 * ball (centre base, radius len) reaches; for a hull facet only its own
 * plane. An interface facet near the box then puts its point on the curve
 * where the interface meets the box: points near that curve land on it, and
 * it is resolved by points of both sides instead of by ever smaller facets
 * of each. (Hull facets snapped onto box edges the same way measured
 * worse: cascades along the edge.) */
static int box_constraints(const conform_state *s, const double *const *p, int n, bool hull, const double base[3],
                           double len, bool fix[3], double at[3])
{
    const cog_lattice *L = &s->t->lat;
    int nfix = 0;
    for (int d = 0; d < s->dim; d++) {
        fix[d] = false;
        for (int side = 0; side < 2 && !fix[d]; side++) {
            double plane = side ? L->hi[d] : L->lo[d];
            int on = 0;
            for (int i = 0; i < n; i++)
                on += p[i][d] == plane;
            bool touches = hull ? on == n : on > 0;
            if (touches && fabs(base[d] - plane) < len) {
                fix[d] = true;
                at[d] = plane;
                nfix++;
            }
        }
    }
    return nfix;
}

/* The split point for base (circumcentre of the facet, or midpoint of its
 * longest edge) and radius len, on the box planes of box_constraints: for
 * an interface facet the crossing of the boundary on the normal line
 * (projected into those planes), for a hull facet the base itself unless
 * the boundary crosses the way from it to a facet vertex closer than len
 * (then that crossing: a point of the interface's curve on the box). */
static bool place(conform_state *s, const double *const *p, int F, bool hull, bool unbound, const double base[3],
                  const double nrm[3], double len, cog_index near, double x[3])
{
    int dim = s->dim;
    bool fix[3] = {false, false, false};
    double at[3] = {0, 0, 0}, x0[3];
    memcpy(x0, base, sizeof x0);
    int nfix = box_constraints(s, p, F, hull, base, len, fix, at);
    if (unbound && nfix > 0)
        return false;
    for (int d = 0; d < dim; d++)
        if (fix[d])
            x0[d] = at[d];
    if (!hull) {
        double np[3] = {0, 0, 0}, l2 = 0;
        for (int d = 0; d < dim; d++) {
            np[d] = fix[d] ? 0 : nrm[d];
            l2 += np[d] * np[d];
        }
        /* An interface almost parallel to the box planes it touches has
         * no usable curve there: the plain normal. */
        if (nfix == 0 || l2 < 0.01) {
            memcpy(x0, base, sizeof x0);
            memcpy(np, nrm, sizeof np);
            l2 = 1;
        }
        double p1[3], p2[3], sc = 1 / sqrt(l2);
        for (int k = 0; k < 3; k++) {
            p1[k] = x0[k] - len * sc * np[k];
            p2[k] = x0[k] + len * sc * np[k];
        }
        clamp_to_box(&s->t->lat, p1);
        clamp_to_box(&s->t->lat, p2);
        /* The crossing nearest the facet: the first from either end (another
         * interface may pass within len on one side). */
        double y[3], d1[3], d2[3];
        bool h1 = boundary_on_segment(s, p1, p2, near, x), h2 = boundary_on_segment(s, p2, p1, near, y);
        if (h1 && h2) {
            cog_sub3(x, x0, d1);
            cog_sub3(y, x0, d2);
            if (cog_dot3(d2, d2) < cog_dot3(d1, d1))
                memcpy(x, y, sizeof y);
        } else if (h2) {
            memcpy(x, y, sizeof y);
        }
        return h1 || h2;
    }
    clamp_to_box(&s->t->lat, x0);
    memcpy(x, x0, sizeof x0);
    double best = len * len;
    for (int i = 0; i < F; i++) {
        double q[3], y[3], d[3];
        memcpy(q, p[i], sizeof q);
        for (int k = 0; k < dim; k++)
            if (fix[k])
                q[k] = at[k];
        if (!boundary_on_segment(s, x0, q, near, y))
            continue;
        /* The boundary point the vertex itself is, met at the end: no
         * crossing on the way. */
        double e[3];
        cog_sub3(y, q, e);
        cog_sub3(y, x0, d);
        if (dim == 2)
            d[2] = e[2] = 0;
        if (cog_dot3(e, e) < 1e-6 * len * len)
            continue;
        if (cog_dot3(d, d) < best) {
            best = cog_dot3(d, d);
            memcpy(x, y, sizeof y);
        }
    }
    return true;
}

/* Is x a new point (not one of the facet's vertices) that destroys the
 * facet? */
static bool usable(const conform_state *s, cog_index c, cog_index nb, const double *const *p, double len,
                   const double x[3])
{
    for (int i = 0; i < s->dim; i++) {
        double d[3];
        cog_sub3(x, p[i], d);
        if (s->dim == 2)
            d[2] = 0;
        if (!(cog_dot3(d, d) > 1e-12 * len * len))
            return false;
    }
    return kills(s, c, nb, x);
}

/* The point that splits the encroached facet opposite vertex j of c, into
 * x; false if none is found that destroys the facet. The candidates, in
 * order: the boundary on the facet's normal line through its circumcentre
 * (an obtuse facet: through the midpoint of its longest edge), held in the
 * box planes the facet touches; the same without those planes; the same
 * through the midpoints of the other edges and the centroid; the boundary
 * on the line from the encroaching apex through the circumcentre. Every
 * point of the open circumdisc of the facet lies inside both cells'
 * circumspheres, so a boundary crossing near it destroys the facet; where
 * the boundary bends or meets the box within the facet's size, the first
 * candidates may miss that region and a later one hits it. */
static bool split_point(conform_state *s, cog_index c, int j, double x[3])
{
    const cog_octree *t = s->t;
    int dim = s->dim, F = dim;
    cog_index f[3];
    facet_vertices(s, c, j, f);
    cog_index link = links(s, c)[j], nb = link / s->K;
    bool hull = !finite(s, nb);
    const double *p[3];
    for (int i = 0; i < F; i++)
        p[i] = t->node_xyz + 3 * (size_t)f[i];
    const double *apex = t->node_xyz + 3 * (size_t)verts(s, c)[j];

    /* Unit normal towards the other side, and the facet's circumcentre. */
    double nrm[3] = {0, 0, 0}, centre[3], rc;
    double u[3], v[3], w[3];
    cog_sub3(p[1], p[0], u);
    bool inside = true;
    if (dim == 2) {
        u[2] = 0;
        nrm[0] = -u[1];
        nrm[1] = u[0];
        for (int k = 0; k < 3; k++)
            centre[k] = 0.5 * (p[0][k] + p[1][k]);
        centre[2] = 0;
        rc = 0.5 * sqrt(cog_dot3(u, u));
    } else {
        cog_sub3(p[2], p[0], v);
        cog_cross3(u, v, w);
        double ww = cog_dot3(w, w);
        if (!(ww > 0))
            return false;
        double uu = cog_dot3(u, u), vv = cog_dot3(v, v), X[3], o[3];
        for (int k = 0; k < 3; k++)
            X[k] = uu * v[k] - vv * u[k];
        cog_cross3(X, w, o);
        for (int k = 0; k < 3; k++) {
            o[k] /= 2 * ww;
            centre[k] = p[0][k] + o[k];
            nrm[k] = w[k];
        }
        rc = sqrt(cog_dot3(o, o));
        /* Inside the facet (or on its border)? */
        for (int e = 0; e < 3 && inside; e++) {
            double ea[3], eb[3], cr[3];
            cog_sub3(p[(e + 1) % 3], p[e], ea);
            cog_sub3(centre, p[e], eb);
            cog_cross3(ea, eb, cr);
            inside = cog_dot3(cr, w) >= 0;
        }
    }
    double nl = sqrt(cog_dot3(nrm, nrm));
    if (!(nl > 0))
        return false;
    double side[3];
    cog_sub3(apex, p[0], side);
    if (dim == 2)
        side[2] = 0;
    for (int k = 0; k < 3; k++)
        nrm[k] /= cog_dot3(side, nrm) > 0 ? -nl : nl;
    if (dim == 2) {
        for (int unbound = 0; unbound < 2; unbound++) {
            if (place(s, p, F, hull, unbound, centre, nrm, rc, f[0], x) && (x[2] = 0, usable(s, c, nb, p, rc, x)))
                return true;
            if (hull)
                break;
        }
        return false;
    }

    /* Edges by decreasing length: the longest first. */
    int order[3] = {0, 1, 2};
    double el[3];
    for (int i = 0; i < 3; i++) {
        double d[3];
        cog_sub3(p[(i + 1) % 3], p[i], d);
        el[i] = cog_dot3(d, d);
    }
    for (int a = 0; a < 3; a++)
        for (int b = a + 1; b < 3; b++)
            if (el[order[b]] > el[order[a]]) {
                int tmp = order[a];
                order[a] = order[b];
                order[b] = tmp;
            }
    cog_index ap[2] = {verts(s, c)[j], finite(s, nb) ? verts(s, nb)[link % s->K] : COG_NONE};
    /* A facet with a vertex on the box: only the first two candidates, held
     * in its planes (the others put points a little off the box, beside the
     * curve where the interface meets it). */
    bool at_box = hull;
    for (int i = 0; i < F; i++)
        for (int d = 0; d < dim; d++)
            at_box |= p[i][d] == t->lat.lo[d] || p[i][d] == t->lat.hi[d];
    {
        /* Lines: the normal, then those from the apexes (away from the box:
         * near it, the points stay on the curve where the interface meets
         * it, which the apex lines do not keep). */
        for (int line = 0; line < 3; line++) {
            if (line > 0 && (at_box || ap[line - 1] == COG_NONE))
                continue;
            bool unbound = line > 0;
            /* Bases: the circumcentre (if inside), the edge midpoints, the
             * centroid. */
            for (int b = 0; b < (at_box ? 2 : 5); b++) {
                const double *on[3] = {p[0], p[1], p[2]};
                int non = 3;
                double base[3], len = rc;
                if (b == 0) {
                    if (!inside)
                        continue;
                    memcpy(base, centre, sizeof base);
                } else if (b <= 3) {
                    int e = order[b - 1];
                    for (int k = 0; k < 3; k++)
                        base[k] = 0.5 * (p[e][k] + p[(e + 1) % 3][k]);
                    len = 0.5 * sqrt(el[e]);
                    on[0] = p[e];
                    on[1] = p[(e + 1) % 3];
                    non = 2;
                } else {
                    for (int k = 0; k < 3; k++)
                        base[k] = (p[0][k] + p[1][k] + p[2][k]) / 3;
                }
                double dir[3];
                memcpy(dir, nrm, sizeof dir);
                if (line > 0) {
                    /* From the apex through the base and as far beyond. */
                    cog_sub3(base, t->node_xyz + 3 * (size_t)ap[line - 1], dir);
                    len = sqrt(cog_dot3(dir, dir));
                    if (!(len > 0))
                        continue;
                    for (int k = 0; k < 3; k++)
                        dir[k] /= len;
                }
                if (place(s, on, non, hull, unbound, base, dir, len, f[0], x) && usable(s, c, nb, p, rc, x))
                    return true;
            }
        }
    }
    return false;
}

/* Tags the cells around the vertices [first, nv): every cell an insertion
 * creates holds the inserted point. */
static cog_status retag(cog_context *ctx, conform_state *s, int32_t **lab, size_t *labcap, cog_index first,
                        const cog_conform_ops *ops, cog_index **mark, size_t *markcap, cog_index **queue,
                        size_t *qcap)
{
    cog_index nslot = nslot_of(s);
    size_t old = *markcap;
    cog_status st;
    if ((st = cog_grow(ctx, (void **)lab, labcap, (size_t)nslot, sizeof **lab, "cell labels")) != COG_OK ||
        (st = cog_grow(ctx, (void **)mark, markcap, (size_t)nslot, sizeof **mark, "conforming")) != COG_OK)
        return st;
    for (size_t i = old; i < *markcap; i++)
        (*mark)[i] = COG_NONE;
    cog_index nv = s->t->nnode;
    for (cog_index v = first; v < nv; v++) {
        cog_index c0 = s->dim == 3 ? s->d3->vcell[v] : s->d2->vcell[v];
        if (c0 == COG_NONE)
            continue;
        size_t n = 0;
        if ((st = cog_grow(ctx, (void **)queue, qcap, 1, sizeof **queue, "conforming")) != COG_OK)
            return st;
        (*queue)[n++] = c0;
        (*mark)[c0] = v;
        for (size_t h = 0; h < n; h++) {
            cog_index x = (*queue)[h];
            const cog_index *xv = verts(s, x);
            if (finite(s, x))
                (*lab)[x] = ops->tag(ops->user, x);
            for (int j = 0; j < s->K; j++) {
                if (xv[j] == v)
                    continue;
                cog_index nb = links(s, x)[j] / s->K;
                if ((*mark)[nb] == v)
                    continue;
                (*mark)[nb] = v;
                if ((st = cog_grow(ctx, (void **)queue, qcap, n + 1, sizeof **queue, "conforming")) != COG_OK)
                    return st;
                (*queue)[n++] = nb;
            }
        }
    }
    return COG_OK;
}

cog_status cog_conform(cog_context *ctx, cog_octree *t, cog_dt2 *d2, cog_dt3 *d3, int32_t **lab,
                       size_t *labcap, int64_t budget, const cog_conform_ops *ops, cog_conform_result *res)
{
    conform_state s = {.t = t, .d2 = d2, .d3 = d3, .dim = d3 ? 3 : 2, .K = d3 ? 4 : 3};
    facet_rec *rec = NULL;
    size_t rcap = 0, nrec = 0, scap = 0, mcap = 0, qcap = 0;
    cog_index *stamp = NULL, *mark = NULL, *queue = NULL;
    cog_status st = COG_OK;
    int64_t inserted = 0;
    size_t fewest = SIZE_MAX;
    int stalled = 0;
    for (int round = 0;; round++) {
        if ((st = scan(ctx, &s, *lab, &rec, &rcap, &nrec)) != COG_OK)
            break;
        if (round == 0)
            res->encroached_first += (int64_t)nrec;
        /* Points that no longer lower the count are spent on a feature the
         * splits cannot resolve (facets a rounding step off a flat
         * interface, a cascade along a box edge): stop there. */
        stalled = nrec < fewest ? 0 : stalled + 1;
        fewest = nrec < fewest ? nrec : fewest;
        if (nrec == 0 || inserted >= budget || round == MAX_ROUNDS || stalled == STALL_ROUNDS) {
            res->left += (int64_t)nrec;
            break;
        }
        /* Facets sharing a vertex are not split in one round: their points
         * would crowd each other; the survivors come back next round. */
        size_t old = scap;
        if ((st = cog_grow(ctx, (void **)&stamp, &scap, (size_t)t->nnode, sizeof *stamp, "conforming")) != COG_OK)
            break;
        for (size_t i = old; i < scap; i++)
            stamp[i] = -1;
        cog_index first = t->nnode;
        for (size_t r = 0; r < nrec && st == COG_OK; r++) {
            if (inserted + (t->nnode - first) >= budget)
                break;
            cog_index f[3];
            facet_vertices(&s, rec[r].cell, rec[r].j, f);
            bool busy = false;
            for (int i = 0; i < s.dim; i++)
                busy |= f[i] < (cog_index)scap && stamp[f[i]] == round;
            if (busy)
                continue;
            double x[3];
            if (!split_point(&s, rec[r].cell, rec[r].j, x))
                continue;
            for (int i = 0; i < s.dim; i++)
                stamp[f[i]] = round;
            cog_index v;
            st = cog_octree_add_point(ctx, t, x, f[0], &v);
        }
        if (st != COG_OK)
            break;
        if (t->nnode == first) {
            res->left += (int64_t)nrec;
            break;
        }
        if ((st = ops->insert(ctx, ops->user, first)) != COG_OK)
            break;
        inserted += t->nnode - first;
        if ((st = retag(ctx, &s, lab, labcap, first, ops, &mark, &mcap, &queue, &qcap)) != COG_OK)
            break;
    }
    res->inserted += inserted;
    free(rec);
    free(stamp);
    free(mark);
    free(queue);
    return st;
}
