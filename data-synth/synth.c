/*
 * synth.c: the synthetic shapes of synth.h, their label functions, the
 * distance to their interfaces and their analytic ground truth.
 *
 * Closed forms are used wherever they exist (balls, caps, discs, lenses,
 * tori, spheroids, boxes). The folded and faulted layers are y-invariant, so
 * their volumes and areas reduce to integrals over the fold direction u of
 * smooth functions between known kinks (where an interface meets the fault
 * or the fault leaves the box); those integrals use composite 16-point
 * Gauss-Legendre quadrature on each smooth piece, which is accurate to
 * rounding for the gentle sinusoids used here.
 */
#include "synth.h"

#include "util_private.h"

#include <float.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define PI 3.14159265358979323846

enum {
    K_SPHERE, K_SHELLS, K_TOUCHING, K_TORUS, K_LAYERS, K_PLATE, K_BLOBS, K_PHANTOM, K_PROFILE,
    K_ABDOMEN, K_COUNT
};

static const struct {
    const char *name;
    int dims; /* bit 1: 2D allowed, bit 2: 3D allowed */
    const char *description;
} shapes[K_COUNT] = {
    {"sphere", 6, "ball, label 1 in background 0"},
    {"shells", 6, "concentric core 1, shell 2, shell 3 in background 0"},
    {"touching", 6, "two overlapping balls 1, 2 split by their bisector plane: flat disc interface, triple circle"},
    {"torus", 4, "solid torus 1 in 0, genus 1"},
    {"layers", 6, "folded layers 1..L filling the box, cut by a dipping normal fault with a throw"},
    {"plate", 6, "axis-aligned plate exactly 2 voxels thick, label 1 in 0"},
    {"blobs", 6, "50 separate small balls of label 1 (radius 2.5..3.5 voxels, gaps >= 2 voxels), from the seed"},
    {"phantom", 4, "8 labels: two-layer slab, body with skin, two touching organs, nested and small balls"},
    {"profile", 2, "2D geological profile: folded layers with a fault, written as a colour image + palette"},
    {"abdomen", 4, "CT-like liver 1 (rounded wedge), thin capsule 4, vessel tree 2, two tumours 3; 87 % background"},
};

int cog_synth_shape_count(void)
{
    return K_COUNT;
}

const char *cog_synth_shape_name(int i)
{
    return i >= 0 && i < K_COUNT ? shapes[i].name : NULL;
}

const char *cog_synth_shape_description(int i)
{
    return i >= 0 && i < K_COUNT ? shapes[i].description : NULL;
}

double cog_synth_feature_size(const cog_synth_params *p)
{
    return p->feature > 0 ? p->feature : fmax(p->spacing[0], p->spacing[1]);
}

void cog_synth_params_init(cog_synth_params *p)
{
    memset(p, 0, sizeof *p);
    strcpy(p->shape, "sphere");
    for (int d = 0; d < 3; d++) {
        p->n[d] = 64;
        p->spacing[d] = 1.0;
    }
    strcpy(p->unit, "mm");
    p->seed = 1;
    p->type = COG_SAMPLE_U8;
    p->label_scale = 1;
}

/* ------------------------------------------------------------------------ */
/* Small numerics.                                                            */

static double sq(double a)
{
    return a * a;
}

static double ball_measure(int dim, double r)
{
    return dim == 3 ? 4.0 / 3.0 * PI * r * r * r : PI * r * r;
}

static double sphere_measure(int dim, double r)
{
    return dim == 3 ? 4.0 * PI * r * r : 2.0 * PI * r;
}

/* Surface area of the spheroid with equatorial semi-axis a, polar c. */
static double spheroid_area(double a, double c)
{
    if (fabs(a - c) <= 1e-14 * a)
        return 4.0 * PI * a * a;
    if (c < a) {
        double e = sqrt(1.0 - c * c / (a * a));
        return 2.0 * PI * a * a + PI * c * c / e * log((1.0 + e) / (1.0 - e));
    }
    double e = sqrt(1.0 - a * a / (c * c));
    return 2.0 * PI * a * a * (1.0 + c / (a * e) * asin(e));
}

/* Distance from (y0, y1), both >= 0, to the ellipse x0^2/e0^2 + x1^2/e1^2 = 1
 * with e0 >= e1 > 0: the nearest point is (r0 y0/(s + r0), y1/(s + 1)) scaled,
 * where s is the unique root of a monotone function, found by bisection. */
static double ellipse_distance_ordered(double e0, double e1, double y0, double y1)
{
    if (y1 > 0) {
        if (y0 > 0) {
            double z0 = y0 / e0, z1 = y1 / e1;
            double g = z0 * z0 + z1 * z1 - 1.0;
            if (g == 0)
                return 0;
            double r0 = sq(e0 / e1), n0 = r0 * z0;
            double s0 = z1 - 1.0, s1 = g < 0 ? 0 : sqrt(n0 * n0 + z1 * z1) - 1.0;
            double s = 0;
            for (int it = 0; it < 2000; it++) {
                s = 0.5 * (s0 + s1);
                if (s == s0 || s == s1)
                    break;
                double q0 = n0 / (s + r0), q1 = z1 / (s + 1.0);
                double h = q0 * q0 + q1 * q1 - 1.0;
                if (h > 0)
                    s0 = s;
                else if (h < 0)
                    s1 = s;
                else
                    break;
            }
            double x0 = r0 * y0 / (s + r0), x1 = y1 / (s + 1.0);
            return hypot(x0 - y0, x1 - y1);
        }
        return fabs(y1 - e1);
    }
    double numer = e0 * y0, denom = e0 * e0 - e1 * e1;
    if (numer < denom) {
        double xd = numer / denom;
        double x0 = e0 * xd, x1 = e1 * sqrt(1.0 - xd * xd);
        return hypot(x0 - y0, x1);
    }
    return fabs(y0 - e0);
}

static double ellipse_distance(double e0, double e1, double y0, double y1)
{
    y0 = fabs(y0);
    y1 = fabs(y1);
    if (e0 >= e1)
        return ellipse_distance_ordered(e0, e1, y0, y1);
    return ellipse_distance_ordered(e1, e0, y1, y0);
}

/* 16-point Gauss-Legendre nodes and weights on [-1, 1], by Newton's method
 * on the Legendre polynomial. */
typedef struct gauss_rule {
    double x[16], w[16];
} gauss_rule;

static void gauss_init(gauss_rule *g)
{
    const int n = 16;
    for (int i = 0; i < n; i++) {
        double x = cos(PI * (i + 0.75) / (n + 0.5));
        double dp = 1;
        for (int it = 0; it < 100; it++) {
            double p0 = 1, p1 = x;
            for (int k = 2; k <= n; k++) {
                double p2 = ((2.0 * k - 1.0) * x * p1 - (k - 1.0) * p0) / k;
                p0 = p1;
                p1 = p2;
            }
            dp = n * (x * p1 - p0) / (x * x - 1.0);
            double dx = p1 / dp;
            x -= dx;
            if (fabs(dx) < 1e-16)
                break;
        }
        g->x[i] = x;
        g->w[i] = 2.0 / ((1.0 - x * x) * dp * dp);
    }
}

static uint64_t splitmix(uint64_t *state)
{
    uint64_t z = (*state += 0x9E3779B97F4A7C15ull);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

static double uniform(uint64_t *state)
{
    return (double)(splitmix(state) >> 11) * 0x1.0p-53;
}

static double dist_dim(int dim, const double a[3], const double b[3])
{
    double s = 0;
    for (int d = 0; d < dim; d++)
        s += sq(a[d] - b[d]);
    return sqrt(s);
}

/* ------------------------------------------------------------------------ */
/* Two equal balls (discs) of radius R at c -+ d e_x, split by x = c_x.         */

static int touching_label(const double c[3], double R, double d, int dim, const double x[3])
{
    double c1[3] = {c[0] - d, c[1], c[2]}, c2[3] = {c[0] + d, c[1], c[2]};
    if (dist_dim(dim, x, c1) >= R && dist_dim(dim, x, c2) >= R)
        return 0;
    return x[0] < c[0] ? 1 : 2;
}

/* Distance to the rim circle (the triple line): centre c, radius a, in the
 * plane x = c_x. In 2D the "circle" is the two points (c_x, c_y -+ a). */
static double rim_distance(const double c[3], double a, int dim, const double x[3])
{
    double rho = dim == 3 ? hypot(x[1] - c[1], x[2] - c[2]) : fabs(x[1] - c[1]);
    return hypot(x[0] - c[0], rho - a);
}

static double touching_distance(const double c[3], double R, double d, int dim, const double x[3])
{
    double a = sqrt(R * R - d * d);
    double rim = rim_distance(c, a, dim, x);
    double best = rim;
    for (int side = -1; side <= 1; side += 2) {
        double cc[3] = {c[0] + side * d, c[1], c[2]};
        double r = dist_dim(dim, x, cc);
        if (r == 0) {
            best = fmin(best, R);
            continue;
        }
        /* Radial projection onto this sphere; its cap is the part on the
         * far side of the bisector (x <= c_x for the ball at c - d). */
        double px = cc[0] + R * (x[0] - cc[0]) / r;
        if ((side < 0 && px <= c[0]) || (side > 0 && px >= c[0]))
            best = fmin(best, fabs(r - R));
    }
    double rho = dim == 3 ? hypot(x[1] - c[1], x[2] - c[2]) : fabs(x[1] - c[1]);
    if (rho <= a)
        best = fmin(best, fabs(x[0] - c[0]));
    return best;
}

/* ------------------------------------------------------------------------ */
/* Layers: u = x, w = vertical axis (z in 3D, y in 2D).                        */

static double lay_f(const cog_synth_shape *s, int j, double u)
{
    int w = s->dim - 1;
    double H = s->hi[w] - s->lo[w];
    return s->lo[w] + H * j / s->nlayer + s->lay_amp * sin(s->lay_k * (u - s->lo[0]) + 0.3 * j);
}

static double lay_df(const cog_synth_shape *s, int j, double u)
{
    return s->lay_amp * s->lay_k * cos(s->lay_k * (u - s->lo[0]) + 0.3 * j);
}

static double lay_fault(const cog_synth_shape *s, double u)
{
    return s->lay_wc + (u - s->lay_uc) * s->lay_T;
}

static int lay_stack(const cog_synth_shape *s, double u, double w)
{
    int l = 1;
    for (int j = 1; j < s->nlayer; j++)
        l += w > lay_f(s, j, u);
    return l;
}

static int lay_label(const cog_synth_shape *s, double u, double w)
{
    if (w > lay_fault(s, u))
        return lay_stack(s, u, w + s->lay_t);
    return lay_stack(s, u, w);
}

/* The u where f_j(u) - fault(u) = target; that difference decreases
 * strictly in u because every fold slope is below the fault's. */
static double lay_root(const cog_synth_shape *s, int j, double target)
{
    double span = (s->hi[0] - s->lo[0]) + (s->hi[s->dim - 1] - s->lo[s->dim - 1]);
    double a = s->lay_uc - span, b = s->lay_uc + span;
    while (lay_f(s, j, a) - lay_fault(s, a) < target)
        a -= span;
    while (lay_f(s, j, b) - lay_fault(s, b) > target)
        b += span;
    for (int it = 0; it < 200; it++) {
        double m = 0.5 * (a + b);
        if (m == a || m == b)
            break;
        if (lay_f(s, j, m) - lay_fault(s, m) > target)
            a = m;
        else
            b = m;
    }
    return 0.5 * (a + b);
}

static double overlap(double a0, double a1, double b0, double b1)
{
    double lo = fmax(a0, b0), hi = fmin(a1, b1);
    return hi > lo ? hi - lo : 0;
}

/* Length of layer l on the vertical line at u, inside the box. */
static double lay_column(const cog_synth_shape *s, int l, double u)
{
    int w = s->dim - 1;
    double wl = s->lo[w], wh = s->hi[w], zf = lay_fault(s, u);
    double bot = l == 1 ? -HUGE_VAL : lay_f(s, l - 1, u);
    double top = l == s->nlayer ? HUGE_VAL : lay_f(s, l, u);
    return overlap(wl, fmin(wh, zf), bot, top) + overlap(fmax(wl, zf), wh, bot - s->lay_t, top - s->lay_t);
}

typedef double (*lay_integrand)(const cog_synth_shape *s, int arg, double u);

static double lay_arc_foot(const cog_synth_shape *s, int j, double u)
{
    return sqrt(1.0 + sq(lay_df(s, j, u)));
}

/* Integral of f over [a, b], which must be smooth there: 8 panels of
 * 16-point Gauss-Legendre. */
static double lay_integrate(const cog_synth_shape *s, const gauss_rule *g, lay_integrand f, int arg,
                            double a, double b)
{
    if (!(b > a))
        return 0;
    const int panels = 8;
    double sum = 0, hw = 0.5 * (b - a) / panels;
    for (int p = 0; p < panels; p++) {
        double mid = a + (2 * p + 1) * hw;
        for (int i = 0; i < 16; i++)
            sum += g->w[i] * f(s, arg, mid + hw * g->x[i]);
    }
    return sum * hw;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static double lay_column_f(const cog_synth_shape *s, int l, double u)
{
    return lay_column(s, l, u);
}

/* ------------------------------------------------------------------------ */
/* Truth assembly: labels are filled by analytic value, then scaled and
 * sorted.                                                                    */

static const uint8_t palette_rgb[COG_SYNTH_MAX_LABEL][3] = {
    {0, 0, 0},       {230, 25, 75},   {60, 180, 75},   {255, 225, 25},
    {0, 130, 200},   {245, 130, 48},  {145, 30, 180},  {70, 240, 240},
    {240, 50, 230},  {210, 245, 60},  {250, 190, 212}, {0, 128, 128},
    {220, 190, 255}, {170, 110, 40},  {128, 0, 0},     {128, 128, 128},
};

static void truth_label(cog_synth_truth *t, int l, const char *name, double vol, int comps, int genus)
{
    cog_synth_label_truth *e = &t->label[l];
    memset(e, 0, sizeof *e);
    e->label = l;
    e->volume = vol;
    e->components = comps;
    e->genus = genus;
    snprintf(e->name, sizeof e->name, "%s", name);
    memcpy(e->rgb, palette_rgb[l], 3);
    if (l + 1 > t->nlabel)
        t->nlabel = l + 1;
}

static void truth_pair(cog_synth_truth *t, int a, int b, double area)
{
    cog_synth_pair_truth *e = &t->pair[t->npair++];
    e->a = a;
    e->b = b;
    e->area = area;
    t->label[a].surface += area;
    t->label[b].surface += area;
}

static int cmp_label(const void *a, const void *b)
{
    int32_t x = ((const cog_synth_label_truth *)a)->label, y = ((const cog_synth_label_truth *)b)->label;
    return (x > y) - (x < y);
}

static int cmp_pair(const void *a, const void *b)
{
    const cog_synth_pair_truth *x = a, *y = b;
    if (x->a != y->a)
        return (x->a > y->a) - (x->a < y->a);
    return (x->b > y->b) - (x->b < y->b);
}

static void truth_finish(cog_synth_truth *t, int32_t scale, int first_label)
{
    /* Shapes without background (layers) fill from label 1: drop slot 0. */
    if (first_label == 1) {
        memmove(&t->label[0], &t->label[1], (size_t)(t->nlabel - 1) * sizeof t->label[0]);
        t->nlabel--;
    }
    for (int i = 0; i < t->nlabel; i++)
        t->label[i].label *= scale;
    for (int i = 0; i < t->npair; i++) {
        int32_t a = t->pair[i].a * scale, b = t->pair[i].b * scale;
        t->pair[i].a = a < b ? a : b;
        t->pair[i].b = a < b ? b : a;
    }
    qsort(t->label, (size_t)t->nlabel, sizeof t->label[0], cmp_label);
    qsort(t->pair, (size_t)t->npair, sizeof t->pair[0], cmp_pair);
}

static int type_range(cog_sample_type t, int64_t *lo, int64_t *hi)
{
    switch (t) {
    case COG_SAMPLE_U8: *lo = 0; *hi = UINT8_MAX; return 1;
    case COG_SAMPLE_I8: *lo = INT8_MIN; *hi = INT8_MAX; return 1;
    case COG_SAMPLE_U16: *lo = 0; *hi = UINT16_MAX; return 1;
    case COG_SAMPLE_I16: *lo = INT16_MIN; *hi = INT16_MAX; return 1;
    case COG_SAMPLE_U32: *lo = 0; *hi = INT32_MAX; return 1;
    case COG_SAMPLE_I32: *lo = INT32_MIN; *hi = INT32_MAX; return 1;
    }
    return 0;
}

/* ------------------------------------------------------------------------ */
/* Shape compilation.                                                         */

static cog_status init_blobs(cog_context *ctx, cog_synth_shape *s)
{
    int dim = s->dim;
    double h = 0;
    for (int d = 0; d < dim; d++)
        h = fmax(h, s->p.spacing[d]);
    uint64_t state = s->p.seed;
    s->nball = 0;
    long attempts = 0;
    const long max_attempts = 200000;
    while (s->nball < COG_SYNTH_BLOBS && attempts < max_attempts) {
        attempts++;
        double r = h * (2.5 + uniform(&state));
        double c[3] = {0, 0, 0};
        int ok = 1;
        for (int d = 0; d < 3; d++) {
            double u = uniform(&state);
            if (d >= dim) {
                c[d] = s->lo[d];
                continue;
            }
            double a = s->lo[d] + r + 2 * h, b = s->hi[d] - r - 2 * h;
            if (b <= a)
                ok = 0;
            c[d] = a + (b - a) * u;
        }
        if (!ok)
            continue;
        for (int i = 0; i < s->nball && ok; i++)
            if (dist_dim(dim, c, s->ball[i]) < r + s->ball[i][3] + 2 * h)
                ok = 0;
        if (!ok)
            continue;
        memcpy(s->ball[s->nball], c, sizeof c);
        s->ball[s->nball][3] = r;
        s->nball++;
    }
    if (s->nball < COG_SYNTH_BLOBS)
        return cog_fail(ctx, COG_ERR_ARG,
                        "blobs: could place only %d of %d separate balls of radius >= 2.5 voxels "
                        "in a %d x %d x %d grid; use a larger grid",
                        (int)s->nball, COG_SYNTH_BLOBS, (int)s->p.n[0], (int)s->p.n[1], (int)s->p.n[2]);
    return COG_OK;
}

static void truth_layers(cog_synth_shape *s)
{
    cog_synth_truth *t = &s->truth;
    static const char *const names[] = {"basement", "sandstone", "shale", "limestone", "siltstone",
                                        "marl", "chalk", "claystone", "dolomite", "conglomerate",
                                        "mudstone", "topsoil"};
    int L = s->nlayer, w = s->dim - 1;
    double ul = s->lo[0], uh = s->hi[0];
    double Lu = uh - ul;
    double Ly = s->dim == 3 ? s->hi[1] - s->lo[1] : 1.0;
    gauss_rule g;
    gauss_init(&g);

    double ua[COG_SYNTH_MAX_LABEL], ub[COG_SYNTH_MAX_LABEL];
    double br[2 * COG_SYNTH_MAX_LABEL + 4];
    int nbr = 0;
    br[nbr++] = ul;
    br[nbr++] = uh;
    for (int j = 1; j < L; j++) {
        ua[j] = s->lay_ua[j] = lay_root(s, j, 0.0);
        ub[j] = s->lay_ub[j] = lay_root(s, j, s->lay_t);
        br[nbr++] = ua[j];
        br[nbr++] = ub[j];
    }
    br[nbr++] = s->lay_uc + (s->lo[w] - s->lay_wc) / s->lay_T;
    br[nbr++] = s->lay_uc + (s->hi[w] - s->lay_wc) / s->lay_T;
    for (int i = 0; i < nbr; i++)
        br[i] = fmin(uh, fmax(ul, br[i]));
    qsort(br, (size_t)nbr, sizeof br[0], cmp_double);

    t->nlabel = 0;
    memset(&t->label[0], 0, sizeof t->label[0]);
    for (int l = 1; l <= L; l++) {
        double area = 0;
        for (int i = 0; i + 1 < nbr; i++)
            area += lay_integrate(s, &g, lay_column_f, l, br[i], br[i + 1]);
        truth_label(t, l, names[l - 1], area * Ly, 1, 0);
        double sides = lay_column(s, l, ul) + lay_column(s, l, uh);
        double caps = (l == 1 ? Lu : 0) + (l == L ? Lu : 0);
        t->label[l].box_surface = s->dim == 3 ? 2 * area + Ly * (sides + caps) : sides + caps;
    }
    for (int j = 1; j < L; j++) {
        /* Footwall piece of interface j (right of ua), hanging piece moved
         * down by the throw (left of ub), and the fault strip between. */
        double len = lay_integrate(s, &g, lay_arc_foot, j, fmax(ul, ua[j]), uh) +
                     lay_integrate(s, &g, lay_arc_foot, j, ul, fmin(uh, ub[j]));
        double u1 = fmax(ul, ub[j]), u2 = fmin(uh, ua[j]);
        if (u2 > u1)
            len += (u2 - u1) * sqrt(1.0 + s->lay_T * s->lay_T);
        truth_pair(t, j, j + 1, len * Ly);
    }
}

static double curve_point_d2(const cog_synth_shape *s, int j, double shift, double v, double u,
                             double w)
{
    return sq(v - u) + sq(lay_f(s, j, v) - shift - w);
}

/* Distance from (u, w) to the piece v in [a, b] of the curve w = f_j(v) -
 * shift: the nearest point lies within the distance to the point above
 * the clamped u; sample that window, then refine by golden section. */
static double curve_distance(const cog_synth_shape *s, int j, double shift, double a, double b,
                             double u, double w)
{
    if (!(b > a))
        return HUGE_VAL;
    double v0 = fmin(b, fmax(a, u));
    double bound = sqrt(curve_point_d2(s, j, shift, v0, u, w));
    double lo = fmax(a, u - bound), hi = fmin(b, u + bound);
    const int ns = 48;
    double best = HUGE_VAL, vbest = v0;
    for (int i = 0; i <= ns; i++) {
        double v = lo + (hi - lo) * i / ns;
        double d2 = curve_point_d2(s, j, shift, v, u, w);
        if (d2 < best) {
            best = d2;
            vbest = v;
        }
    }
    double step = (hi - lo) / ns;
    double x0 = fmax(lo, vbest - step), x1 = fmin(hi, vbest + step);
    const double gr = 0.6180339887498949;
    double c = x1 - gr * (x1 - x0), d = x0 + gr * (x1 - x0);
    double fc = curve_point_d2(s, j, shift, c, u, w), fd = curve_point_d2(s, j, shift, d, u, w);
    for (int it = 0; it < 80; it++) {
        if (fc < fd) {
            x1 = d;
            d = c;
            fd = fc;
            c = x1 - gr * (x1 - x0);
            fc = curve_point_d2(s, j, shift, c, u, w);
        } else {
            x0 = c;
            c = d;
            fc = fd;
            d = x0 + gr * (x1 - x0);
            fd = curve_point_d2(s, j, shift, d, u, w);
        }
    }
    best = fmin(best, fmin(fc, fd));
    best = fmin(best, fmin(curve_point_d2(s, j, shift, a, u, w), curve_point_d2(s, j, shift, b, u, w)));
    return sqrt(best);
}

static double segment_distance(double ax, double ay, double bx, double by, double px, double py)
{
    double dx = bx - ax, dy = by - ay;
    double l2 = dx * dx + dy * dy;
    double t = l2 > 0 ? ((px - ax) * dx + (py - ay) * dy) / l2 : 0;
    t = fmin(1.0, fmax(0.0, t));
    return hypot(ax + t * dx - px, ay + t * dy - py);
}

static double lay_distance(const cog_synth_shape *s, double u, double w)
{
    double ul = s->lo[0], uh = s->hi[0];
    double best = HUGE_VAL;
    for (int j = 1; j < s->nlayer; j++) {
        double ua = s->lay_ua[j], ub = s->lay_ub[j];
        best = fmin(best, curve_distance(s, j, 0.0, fmax(ul, ua), uh, u, w));
        best = fmin(best, curve_distance(s, j, s->lay_t, ul, fmin(uh, ub), u, w));
        double u1 = fmax(ul, ub), u2 = fmin(uh, ua);
        if (u2 > u1)
            best = fmin(best, segment_distance(u1, lay_fault(s, u1), u2, lay_fault(s, u2), u, w));
    }
    return best;
}

/* Phantom geometry, in units of the scale s->r[0] about the centre s->c. */
static const double ph_outer[3] = {0.85, 0.85, 0.7};   /* skin outer spheroid */
static const double ph_inner[3] = {0.78, 0.78, 0.63};  /* body */
static const double ph_zc = 0.15;                      /* spheroid and organ height */
static const double ph_R = 0.3, ph_d = 0.22;           /* organs: radius, half distance */
static const double ph_lesion[4] = {-0.28, 0, 0.15, 0.1};
static const double ph_vessel[4] = {0, 0.5, 0.15, 0.1};
static const double ph_slab[2] = {-0.8, -0.65};        /* slab interfaces (z), before snapping */

static int in_spheroid(const double q[3], const double ax[3])
{
    return sq(q[0] / ax[0]) + sq(q[1] / ax[1]) + sq((q[2] - ph_zc) / ax[2]) < 1.0;
}

static int phantom_label(const cog_synth_shape *s, const double x[3])
{
    double sc = s->r[0];
    double q[3] = {(x[0] - s->c[0]) / sc, (x[1] - s->c[1]) / sc, (x[2] - s->c[2]) / sc};
    if (x[2] < s->r[1])
        return 1;
    if (x[2] < s->r[2])
        return 2;
    if (!in_spheroid(q, ph_outer))
        return 0;
    if (!in_spheroid(q, ph_inner))
        return 8;
    if (dist_dim(3, q, ph_lesion) < ph_lesion[3])
        return 6;
    if (dist_dim(3, q, ph_vessel) < ph_vessel[3])
        return 7;
    const double oc[3] = {0, 0, ph_zc};
    int t = touching_label(oc, ph_R, ph_d, 3, q);
    return t == 0 ? 3 : 3 + t;
}

static double phantom_distance(const cog_synth_shape *s, const double x[3])
{
    double sc = s->r[0];
    double q[3] = {(x[0] - s->c[0]) / sc, (x[1] - s->c[1]) / sc, (x[2] - s->c[2]) / sc};
    double rho = hypot(q[0], q[1]);
    double best = fmin(fabs(x[2] - s->r[1]), fabs(x[2] - s->r[2])) / sc;
    best = fmin(best, ellipse_distance(ph_outer[0], ph_outer[2], rho, q[2] - ph_zc));
    best = fmin(best, ellipse_distance(ph_inner[0], ph_inner[2], rho, q[2] - ph_zc));
    best = fmin(best, fabs(dist_dim(3, q, ph_lesion) - ph_lesion[3]));
    best = fmin(best, fabs(dist_dim(3, q, ph_vessel) - ph_vessel[3]));
    const double oc[3] = {0, 0, ph_zc};
    best = fmin(best, touching_distance(oc, ph_R, ph_d, 3, q));
    return best * sc;
}

static void truth_phantom(cog_synth_shape *s)
{
    cog_synth_truth *t = &s->truth;
    double sc = s->r[0], s2 = sc * sc, s3 = s2 * sc;
    double Lx = s->hi[0] - s->lo[0], Ly = s->hi[1] - s->lo[1];
    double z1 = s->r[1], z2 = s->r[2];
    double h = ph_R - ph_d;
    double organ = (4.0 / 3.0 * PI * ph_R * ph_R * ph_R - PI * h * h * (3 * ph_R - h) / 3.0) * s3;
    double organ_skin = (4.0 * PI * ph_R * ph_R - 2.0 * PI * ph_R * h) * s2;
    double disc = PI * (ph_R * ph_R - ph_d * ph_d) * s2;
    double ball6 = ball_measure(3, ph_lesion[3]) * s3, ball7 = ball_measure(3, ph_vessel[3]) * s3;
    double e8 = 4.0 / 3.0 * PI * ph_outer[0] * ph_outer[1] * ph_outer[2] * s3;
    double e3 = 4.0 / 3.0 * PI * ph_inner[0] * ph_inner[1] * ph_inner[2] * s3;
    double v1 = Lx * Ly * (z1 - s->lo[2]), v2 = Lx * Ly * (z2 - z1);

    truth_label(t, 0, "background", t->box_volume - v1 - v2 - e8, 1, 0);
    truth_label(t, 1, "slab_lower", v1, 1, 0);
    truth_label(t, 2, "slab_upper", v2, 1, 0);
    truth_label(t, 3, "body", e3 - 2 * organ - ball7, 1, 0);
    truth_label(t, 4, "organ_a", organ - ball6, 1, 0);
    truth_label(t, 5, "organ_b", organ, 1, 0);
    truth_label(t, 6, "lesion", ball6, 1, 0);
    truth_label(t, 7, "vessel", ball7, 1, 0);
    truth_label(t, 8, "skin", e8 - e3, 1, 0);
    truth_pair(t, 0, 2, Lx * Ly);
    truth_pair(t, 0, 8, spheroid_area(ph_outer[0], ph_outer[2]) * s2);
    truth_pair(t, 1, 2, Lx * Ly);
    truth_pair(t, 3, 4, organ_skin);
    truth_pair(t, 3, 5, organ_skin);
    truth_pair(t, 3, 7, sphere_measure(3, ph_vessel[3]) * s2);
    truth_pair(t, 3, 8, spheroid_area(ph_inner[0], ph_inner[2]) * s2);
    truth_pair(t, 4, 5, disc);
    truth_pair(t, 4, 6, sphere_measure(3, ph_lesion[3]) * s2);
    double perim = 2 * (Lx + Ly);
    t->label[0].box_surface = Lx * Ly + perim * (s->hi[2] - z2);
    t->label[1].box_surface = Lx * Ly + perim * (z1 - s->lo[2]);
    t->label[2].box_surface = perim * (z2 - z1);
}

/* ------------------------------------------------------------------------ */
/* Abdomen: organ P + rho B (a convex frustum P rounded by a ball), its
 * capsule P + (rho + t) B minus the organ, a tree of 15 capsules and two
 * tumour balls inside the organ. Template positions are in units of the
 * half box a (x = c + a u, so that the organ fills the box like the other
 * shapes); the tree is built in physical units from the root so that its
 * branching angles, on which its closed forms rely, do not depend on the
 * box's proportions.                                                      */

enum { AB_NV = 6, AB_NF = 5, AB_NE = 9, AB_GEN = 4 };

/* Vertices 0-2: the right triangle; 3-5: the left one, its image under the
 * homothety of centre ab_apex and ratio ab_lambda (so the three side faces
 * are planar trapezoids). */
static const double ab_right[3][3] = {{0.267, -0.279, -0.248}, {0.205, 0.267, -0.211}, {0.298, -0.062, 0.267}};
static const double ab_apex[3] = {-0.775, 0.118, 0.062};
static const double ab_lambda = 0.40;
static const int ab_face_n[AB_NF] = {3, 3, 4, 4, 4};
static const int ab_face_v[AB_NF][4] = {{0, 1, 2, -1}, {3, 4, 5, -1}, {0, 1, 4, 3}, {1, 2, 5, 4}, {2, 0, 3, 5}};
/* Edges: two vertices, the two faces that meet there. */
static const int ab_edges[AB_NE][4] = {{0, 1, 0, 2}, {1, 2, 0, 3}, {2, 0, 0, 4}, {3, 4, 1, 2}, {4, 5, 1, 3},
                                       {5, 3, 1, 4}, {0, 3, 2, 4}, {1, 4, 2, 3}, {2, 5, 3, 4}};
static const double ab_rho_frac = 0.38;              /* rho / min a */
static const double ab_capsule = 1.75;               /* capsule thickness, feature units */
static const double ab_gap = 3.0;                    /* least clearance, feature units */
/* Tree: root start and direction (template units), segment lengths per
 * generation (units of min a), radii (feature units), branching half-angle. */
static const double ab_root[3] = {-0.20, -0.03, -0.22};
static const double ab_root_dir[3] = {1.0, 0.05, 0.15};
static const double ab_len[AB_GEN] = {0.336, 0.30, 0.228, 0.144};
static const double ab_rad[AB_GEN] = {4.0, 2.52, 1.5876, 1.0};
static const double ab_alpha = 45.0 * PI / 180.0;
/* Tumours: centres (template units), radii (units of min a). */
static const double ab_tumour[2][4] = {{0.30, 0.0, 0.30, 0.13}, {-0.45, 0.0, 0.05, 0.07}};

static double dot3(const double a[3], const double b[3])
{
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}

static void cross3(const double a[3], const double b[3], double out[3])
{
    double r[3] = {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
    memcpy(out, r, sizeof r);
}

static double norm3(const double a[3])
{
    return sqrt(dot3(a, a));
}

static void unit3(double a[3])
{
    double l = norm3(a);
    for (int d = 0; d < 3; d++)
        a[d] /= l;
}

/* Squared distance from x to the segment a b. */
static double seg_d2(const double a[3], const double b[3], const double x[3])
{
    double ab[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]}, ax[3] = {x[0] - a[0], x[1] - a[1], x[2] - a[2]};
    double l2 = dot3(ab, ab), t = l2 > 0 ? dot3(ax, ab) / l2 : 0;
    t = fmin(1.0, fmax(0.0, t));
    return sq(ax[0] - t * ab[0]) + sq(ax[1] - t * ab[1]) + sq(ax[2] - t * ab[2]);
}

/* Distance between the segments p0 p1 and q0 q1: the closest pair of
 * parameters, each clamped and the other re-solved (both segments have
 * positive length here). */
static double seg_seg_distance(const double p0[3], const double p1[3], const double q0[3], const double q1[3])
{
    double d1[3], d2[3], r[3];
    for (int k = 0; k < 3; k++) {
        d1[k] = p1[k] - p0[k];
        d2[k] = q1[k] - q0[k];
        r[k] = p0[k] - q0[k];
    }
    double a = dot3(d1, d1), e = dot3(d2, d2), f = dot3(d2, r), c = dot3(d1, r), b = dot3(d1, d2);
    double den = a * e - b * b, s = den > 1e-14 * a * e ? fmin(1.0, fmax(0.0, (b * f - c * e) / den)) : 0.0;
    double t = (b * s + f) / e;
    if (t < 0) {
        t = 0;
        s = fmin(1.0, fmax(0.0, -c / a));
    } else if (t > 1) {
        t = 1;
        s = fmin(1.0, fmax(0.0, (b - c) / a));
    }
    double best = 0;
    for (int k = 0; k < 3; k++)
        best += sq(p0[k] + s * d1[k] - q0[k] - t * d2[k]);
    return sqrt(best);
}

/* Largest signed distance of x to the face planes of P (the signed
 * distance to P itself where it is <= 0). */
static double ab_planes(const cog_synth_shape *s, const double x[3])
{
    double m = -HUGE_VAL;
    for (int f = 0; f < AB_NF; f++)
        m = fmax(m, dot3(s->ab_plane[f], x) - s->ab_plane[f][3]);
    return m;
}

/* Distance from x outside P to P: a face's plane distance where x lies
 * over that face, otherwise the nearest edge (vertices are edge ends). */
static double ab_outside(const cog_synth_shape *s, const double x[3])
{
    for (int f = 0; f < AB_NF; f++) {
        double h = dot3(s->ab_plane[f], x) - s->ab_plane[f][3];
        if (!(h > 0))
            continue;
        int over = 1;
        for (int k = 0; k < s->ab_fn[f] && over; k++)
            over = dot3(s->ab_edge[f][k], x) >= s->ab_edge[f][k][3];
        if (over)
            return h;
    }
    double best = HUGE_VAL;
    for (int e = 0; e < AB_NE; e++)
        best = fmin(best, seg_d2(s->ab_v[ab_edges[e][0]], s->ab_v[ab_edges[e][1]], x));
    return sqrt(best);
}

static double ab_signed(const cog_synth_shape *s, const double x[3])
{
    double m = ab_planes(s, x);
    return m <= 0 ? m : ab_outside(s, x);
}

static int abdomen_label(const cog_synth_shape *s, const double x[3])
{
    for (int d = 0; d < 3; d++)
        if (!(x[d] > s->ab_lo[d] && x[d] < s->ab_hi[d]))
            return 0;
    double outer = s->ab_rho + s->ab_t, m = ab_planes(s, x);
    if (m >= outer)
        return 0;
    double dp = m <= 0 ? 0 : ab_outside(s, x);
    if (dp >= outer)
        return 0;
    if (dp >= s->ab_rho)
        return 4;
    for (int i = 0; i < s->nball; i++)
        if (dist_dim(3, x, s->ball[i]) < s->ball[i][3])
            return 3;
    for (int i = 0; i < s->nseg; i++) {
        const double *lo = s->seg_lo[i], *hi = s->seg_hi[i];
        if (x[0] > lo[0] && x[0] < hi[0] && x[1] > lo[1] && x[1] < hi[1] && x[2] > lo[2] && x[2] < hi[2] &&
            seg_d2(s->seg[i], s->seg[i] + 3, x) < sq(s->seg[i][6]))
            return 2;
    }
    return 1;
}

static double abdomen_distance(const cog_synth_shape *s, const double x[3])
{
    double sd = ab_signed(s, x);
    double best = fmin(fabs(sd - s->ab_rho), fabs(sd - s->ab_rho - s->ab_t));
    for (int i = 0; i < s->nball; i++)
        best = fmin(best, fabs(dist_dim(3, x, s->ball[i]) - s->ball[i][3]));
    /* Outside the tree the distance to a union is the least distance to its
     * members; inside, the deepest inscribed ball of any member is exact
     * away from the branch points (see the file comment of synth.h). */
    double out = HUGE_VAL, in = -HUGE_VAL;
    for (int i = 0; i < s->nseg; i++) {
        double g = sqrt(seg_d2(s->seg[i], s->seg[i] + 3, x)) - s->seg[i][6];
        out = fmin(out, g);
        in = fmax(in, -g);
    }
    return fmin(best, in > 0 ? in : out);
}

/* Volume of the part of a child capsule (radius rc, axis from the branch
 * point along the child) inside the parent's end ball (radius rp >= rc,
 * centred at the branch point): the child's back half ball plus discs of
 * radius min(rc, sqrt(rp^2 - s^2)) along the axis. */
static double ab_overlap_volume(double rp, double rc)
{
    double h = sqrt(rp * rp - rc * rc);
    return 2.0 / 3.0 * PI * rc * rc * rc + PI * rc * rc * h +
           PI * (rp * rp * (rp - h) - (rp * rp * rp - h * h * h) / 3.0);
}

/* Surface hidden at a branch: on the child, its back half sphere and its
 * side up to where it leaves the parent's ball; on the parent, the cap of
 * its end sphere inside the child. */
static double ab_overlap_area(double rp, double rc)
{
    double h = sqrt(rp * rp - rc * rc);
    return 2.0 * PI * rc * rc + 2.0 * PI * rc * h + 2.0 * PI * rp * (rp - h);
}

static cog_status ab_too_small(cog_context *ctx, const cog_synth_shape *s, const char *why)
{
    const cog_synth_params *p = &s->p;
    double side = HUGE_VAL;
    for (int d = 0; d < 3; d++)
        side = fmin(side, (p->n[d] - 1) * p->spacing[d]);
    return cog_fail(ctx, COG_ERR_ARG,
                    "abdomen: a %d x %d x %d grid is too small for its vessel tree (radii 1 to 4 feature sizes "
                    "of %g %s): %s; the box's shortest side must be about 87 feature sizes or more, found %.1f",
                    (int)p->n[0], (int)p->n[1], (int)p->n[2], s->ab_f, p->unit, why, side / s->ab_f);
}

static void ab_seg_box(cog_synth_shape *s, int i)
{
    for (int d = 0; d < 3; d++) {
        s->seg_lo[i][d] = fmin(s->seg[i][d], s->seg[i][3 + d]) - s->seg[i][6];
        s->seg_hi[i][d] = fmax(s->seg[i][d], s->seg[i][3 + d]) + s->seg[i][6];
    }
}

/* The tree, breadth first: segment i's children are 2i+1, 2i+2. Each
 * child leaves its parent's end at ab_alpha from the parent's direction,
 * in a plane perpendicular to the parent's own branching plane. */
static void ab_build_tree(cog_synth_shape *s, const double a[3], double S)
{
    double dir[COG_SYNTH_MAX_SEG][3], side[COG_SYNTH_MAX_SEG][3];
    double d0[3] = {a[0] * ab_root_dir[0], a[1] * ab_root_dir[1], a[2] * ab_root_dir[2]};
    const double zax[3] = {0, 0, 1};
    unit3(d0);
    double e0[3];
    cross3(d0, zax, e0);
    unit3(e0);
    s->nseg = (1 << AB_GEN) - 1;
    for (int i = 0; i < s->nseg; i++) {
        int g = 0;
        while ((2 << g) - 1 <= i)
            g++;
        double *sg = s->seg[i];
        if (i == 0) {
            for (int d = 0; d < 3; d++)
                sg[d] = s->c[d] + a[d] * ab_root[d];
            memcpy(dir[0], d0, sizeof d0);
            memcpy(side[0], e0, sizeof e0);
            s->seg_parent[0] = -1;
        } else {
            int par = (i - 1) / 2, sign = (i & 1) ? 1 : -1;
            memcpy(sg, s->seg[par] + 3, 3 * sizeof(double));
            for (int d = 0; d < 3; d++)
                dir[i][d] = cos(ab_alpha) * dir[par][d] + sign * sin(ab_alpha) * side[par][d];
            unit3(dir[i]);
            cross3(dir[i], side[par], side[i]);
            unit3(side[i]);
            s->seg_parent[i] = par;
        }
        /* Unequal siblings, as in real trees. */
        double len = ab_len[g] * S * (i == 0 ? 1.0 : (i & 1) ? 1.08 : 0.92);
        sg[6] = ab_rad[g] * s->ab_f;
        /* Branches end where they would come within the gap (and one more
         * feature size) of the organ's surface: the signed distance to P
         * is convex along the branch, so it crosses that level once. */
        double level = s->ab_rho - sg[6] - (ab_gap + 1.0) * s->ab_f, x[3];
        for (int d = 0; d < 3; d++)
            x[d] = sg[d] + len * dir[i][d];
        if (ab_signed(s, x) > level) {
            double lo = 0, hi = len;
            for (int it = 0; it < 100 && hi - lo > 1e-12 * len; it++) {
                double mid = 0.5 * (lo + hi);
                for (int d = 0; d < 3; d++)
                    x[d] = sg[d] + mid * dir[i][d];
                if (ab_signed(s, x) > level)
                    hi = mid;
                else
                    lo = mid;
            }
            len = lo;
        }
        for (int d = 0; d < 3; d++)
            sg[3 + d] = sg[d] + len * dir[i][d];
        ab_seg_box(s, i);
    }
}

/* Checks the conditions under which the closed forms of truth_abdomen
 * hold, each as a slack in feature units that must be >= 0: at each
 * branch the children leave the parent's end ball inside its front half
 * (cos alpha >= rc/rp), siblings meet only inside that ball and their caps
 * on it are disjoint, children reach past it; members that share no
 * branch point, the tumours, and the organ's surface keep ab_gap apart. */
enum { AB_TURN, AB_SIBLING, AB_CAPS, AB_SHORT, AB_CLOSE, AB_VESSEL_OUT, AB_TUMOUR_OUT, AB_TUMOUR_VESSEL,
       AB_TUMOURS, AB_NCHECK };

static const char *const ab_check_what[AB_NCHECK] = {
    "a branch turns too sharply", "two sibling branches meet outside their branch point",
    "two sibling branches overlap on their parent's end", "a branch is shorter than its branch point's ball",
    "two vessels come too close", "a vessel comes too close to the organ's surface",
    "a tumour comes too close to the organ's surface", "a tumour comes too close to a vessel",
    "the tumours come too close"};

static void ab_slack(const cog_synth_shape *s, double slack[AB_NCHECK])
{
    double f = s->ab_f, gap = ab_gap * f;
    for (int c = 0; c < AB_NCHECK; c++)
        slack[c] = HUGE_VAL;
    for (int i = 1; i < s->nseg; i++) {
        const double *pa = s->seg[s->seg_parent[i]], *ch = s->seg[i];
        double rp = pa[6], rc = ch[6], dp[3], dc[3];
        for (int d = 0; d < 3; d++) {
            dp[d] = pa[3 + d] - pa[d];
            dc[d] = ch[3 + d] - ch[d];
        }
        double lc = norm3(dc);
        /* Angles in radians times rp: arc lengths on the parent's ball. */
        double turn = acos(fmin(1.0, dot3(dp, dc) / (norm3(dp) * lc)));
        slack[AB_TURN] = fmin(slack[AB_TURN], rp * (acos(rc / rp) - turn) / f);
        slack[AB_SHORT] = fmin(slack[AB_SHORT], (lc - rp - rc) / f - 1.0);
        if (i & 1) {
            const double *sb = s->seg[i + 1];
            double ds[3] = {sb[3] - sb[0], sb[4] - sb[1], sb[5] - sb[2]};
            double cb = dot3(dc, ds) / (lc * norm3(ds)), r2 = sb[6];
            double reach = sqrt((rc * rc + r2 * r2 + 2 * rc * r2 * fabs(cb)) / (1.0 - cb * cb));
            slack[AB_SIBLING] = fmin(slack[AB_SIBLING], (rp - reach) / f);
            slack[AB_CAPS] = fmin(slack[AB_CAPS], rp * (acos(cb) - asin(rc / rp) - asin(r2 / rp)) / f);
        }
    }
    for (int i = 0; i < s->nseg; i++) {
        for (int j = i + 1; j < s->nseg; j++) {
            if (s->seg_parent[j] == i || (i > 0 && s->seg_parent[i] == s->seg_parent[j]))
                continue;
            double d = seg_seg_distance(s->seg[i], s->seg[i] + 3, s->seg[j], s->seg[j] + 3);
            slack[AB_CLOSE] = fmin(slack[AB_CLOSE], (d - s->seg[i][6] - s->seg[j][6] - gap) / f);
        }
        /* The signed distance to P is convex: its largest value on a
         * segment is at an end. */
        for (int e = 0; e < 2; e++)
            slack[AB_VESSEL_OUT] = fmin(slack[AB_VESSEL_OUT],
                                        (s->ab_rho - s->seg[i][6] - gap - ab_signed(s, s->seg[i] + 3 * e)) / f);
    }
    for (int k = 0; k < s->nball; k++) {
        const double *b = s->ball[k];
        slack[AB_TUMOUR_OUT] = fmin(slack[AB_TUMOUR_OUT], (s->ab_rho - b[3] - gap - ab_signed(s, b)) / f);
        for (int i = 0; i < s->nseg; i++)
            slack[AB_TUMOUR_VESSEL] = fmin(slack[AB_TUMOUR_VESSEL],
                                           (sqrt(seg_d2(s->seg[i], s->seg[i] + 3, b)) - b[3] - s->seg[i][6] - gap) / f);
        for (int j = k + 1; j < s->nball; j++)
            slack[AB_TUMOURS] = fmin(slack[AB_TUMOURS], (dist_dim(3, b, s->ball[j]) - b[3] - s->ball[j][3] - gap) / f);
    }
}

static const char *ab_check(const cog_synth_shape *s)
{
    double slack[AB_NCHECK];
    ab_slack(s, slack);
    for (int c = 0; c < AB_NCHECK; c++)
        if (!(slack[c] >= 0))
            return ab_check_what[c];
    return NULL;
}

static cog_status init_abdomen(cog_context *ctx, cog_synth_shape *s, const double a[3])
{
    const cog_synth_params *p = &s->p;
    if (!(p->feature >= 0) || !isfinite(p->feature))
        return cog_fail(ctx, COG_ERR_ARG, "abdomen: the feature size must be finite and >= 0, found %g", p->feature);
    s->ab_f = cog_synth_feature_size(p);
    double S = fmin(a[0], fmin(a[1], a[2]));
    s->ab_rho = ab_rho_frac * S;
    s->ab_t = ab_capsule * s->ab_f;
    for (int i = 0; i < 3; i++)
        for (int d = 0; d < 3; d++) {
            double r = ab_right[i][d], l = ab_apex[d] + ab_lambda * (r - ab_apex[d]);
            s->ab_v[i][d] = s->c[d] + a[d] * r;
            s->ab_v[3 + i][d] = s->c[d] + a[d] * l;
        }
    double cen[3] = {0, 0, 0};
    for (int v = 0; v < AB_NV; v++)
        for (int d = 0; d < 3; d++)
            cen[d] += s->ab_v[v][d] / AB_NV;
    for (int f = 0; f < AB_NF; f++) {
        int n = ab_face_n[f];
        const double *q0 = s->ab_v[ab_face_v[f][0]], *q1 = s->ab_v[ab_face_v[f][1]], *q2 = s->ab_v[ab_face_v[f][2]];
        double u[3], w[3], nrm[3];
        for (int d = 0; d < 3; d++) {
            u[d] = q1[d] - q0[d];
            w[d] = q2[d] - q0[d];
        }
        cross3(u, w, nrm);
        unit3(nrm);
        double off = dot3(nrm, q0);
        int flip = dot3(nrm, cen) > off;
        if (flip) {
            for (int d = 0; d < 3; d++)
                nrm[d] = -nrm[d];
            off = -off;
        }
        memcpy(s->ab_plane[f], nrm, sizeof nrm);
        s->ab_plane[f][3] = off;
        s->ab_fn[f] = (int8_t)n;
        for (int k = 0; k < n; k++)
            s->ab_fv[f][k] = (int8_t)ab_face_v[f][flip ? n - 1 - k : k];
        for (int k = 0; k < n; k++) {
            const double *va = s->ab_v[s->ab_fv[f][k]], *vb = s->ab_v[s->ab_fv[f][(k + 1) % n]];
            double ed[3] = {vb[0] - va[0], vb[1] - va[1], vb[2] - va[2]}, in[3];
            cross3(nrm, ed, in);
            unit3(in);
            memcpy(s->ab_edge[f][k], in, sizeof in);
            s->ab_edge[f][k][3] = dot3(in, va);
        }
    }
    double outer = s->ab_rho + s->ab_t;
    for (int d = 0; d < 3; d++) {
        s->ab_lo[d] = HUGE_VAL;
        s->ab_hi[d] = -HUGE_VAL;
        for (int v = 0; v < AB_NV; v++) {
            s->ab_lo[d] = fmin(s->ab_lo[d], s->ab_v[v][d] - outer);
            s->ab_hi[d] = fmax(s->ab_hi[d], s->ab_v[v][d] + outer);
        }
    }
    for (int d = 0; d < 3; d++)
        if (s->ab_lo[d] < s->c[d] - a[d] || s->ab_hi[d] > s->c[d] + a[d])
            return ab_too_small(ctx, s, "the capsule leaves the box");
    ab_build_tree(s, a, S);
    s->nball = 2;
    for (int k = 0; k < 2; k++) {
        for (int d = 0; d < 3; d++)
            s->ball[k][d] = s->c[d] + a[d] * ab_tumour[k][d];
        s->ball[k][3] = ab_tumour[k][3] * S;
    }
    const char *why = ab_check(s);
    if (why)
        return ab_too_small(ctx, s, why);
    return COG_OK;
}

static void truth_abdomen(cog_synth_shape *s, double box_bd)
{
    cog_synth_truth *t = &s->truth;
    /* P: volume from the pyramids over its faces, area, and the sum of
     * edge length times exterior angle. */
    double cen[3] = {0, 0, 0}, V = 0, S = 0, M = 0;
    for (int v = 0; v < AB_NV; v++)
        for (int d = 0; d < 3; d++)
            cen[d] += s->ab_v[v][d] / AB_NV;
    for (int f = 0; f < AB_NF; f++) {
        double area = 0;
        const double *q0 = s->ab_v[s->ab_fv[f][0]];
        for (int k = 1; k + 1 < s->ab_fn[f]; k++) {
            const double *q1 = s->ab_v[s->ab_fv[f][k]], *q2 = s->ab_v[s->ab_fv[f][k + 1]];
            double u[3] = {q1[0] - q0[0], q1[1] - q0[1], q1[2] - q0[2]};
            double w[3] = {q2[0] - q0[0], q2[1] - q0[1], q2[2] - q0[2]}, c[3];
            cross3(u, w, c);
            area += 0.5 * norm3(c);
        }
        S += area;
        V += area * (s->ab_plane[f][3] - dot3(s->ab_plane[f], cen)) / 3.0;
    }
    for (int e = 0; e < AB_NE; e++) {
        const double *va = s->ab_v[ab_edges[e][0]], *vb = s->ab_v[ab_edges[e][1]];
        double len = dist_dim(3, va, vb);
        double c = dot3(s->ab_plane[ab_edges[e][2]], s->ab_plane[ab_edges[e][3]]);
        M += len * acos(fmax(-1.0, fmin(1.0, c)));
    }
    double r1 = s->ab_rho, r2 = s->ab_rho + s->ab_t;
    double v1 = V + S * r1 + 0.5 * M * r1 * r1 + 4.0 / 3.0 * PI * r1 * r1 * r1;
    double v2 = V + S * r2 + 0.5 * M * r2 * r2 + 4.0 / 3.0 * PI * r2 * r2 * r2;
    double a1 = S + M * r1 + 4.0 * PI * r1 * r1, a2 = S + M * r2 + 4.0 * PI * r2 * r2;

    double vt = 0, at = 0;
    for (int i = 0; i < s->nseg; i++) {
        const double *sg = s->seg[i];
        double r = sg[6], len = dist_dim(3, sg, sg + 3);
        vt += PI * r * r * len + ball_measure(3, r);
        at += 2.0 * PI * r * len + sphere_measure(3, r);
        if (s->seg_parent[i] >= 0) {
            double rp = s->seg[s->seg_parent[i]][6];
            vt -= ab_overlap_volume(rp, r);
            at -= ab_overlap_area(rp, r);
        }
    }
    double vb = 0, ab = 0;
    for (int k = 0; k < s->nball; k++) {
        vb += ball_measure(3, s->ball[k][3]);
        ab += sphere_measure(3, s->ball[k][3]);
    }
    truth_label(t, 0, "background", t->box_volume - v2, 1, 0);
    truth_label(t, 1, "liver", v1 - vt - vb, 1, 0);
    truth_label(t, 2, "vessels", vt, 1, 0);
    truth_label(t, 3, "tumour", vb, s->nball, 0);
    truth_label(t, 4, "capsule", v2 - v1, 1, 0);
    truth_pair(t, 0, 4, a2);
    truth_pair(t, 1, 2, at);
    truth_pair(t, 1, 3, ab);
    truth_pair(t, 1, 4, a1);
    t->label[0].box_surface = box_bd;
}

cog_status cog_synth_shape_init(cog_context *ctx, const cog_synth_params *p, cog_synth_shape *s)
{
    memset(s, 0, sizeof *s);
    s->p = *p;
    s->kind = -1;
    for (int i = 0; i < K_COUNT; i++)
        if (strcmp(p->shape, shapes[i].name) == 0)
            s->kind = i;
    if (s->kind < 0)
        return cog_fail(ctx, COG_ERR_ARG, "synthetic shape \"%s\" is unknown (cogmesh-synth --list shows the shapes)",
                        p->shape);
    const char *name = shapes[s->kind].name;
    for (int d = 0; d < 3; d++) {
        if (p->n[d] < 1)
            return cog_fail(ctx, COG_ERR_ARG, "%s: grid dimensions must be positive, found %d x %d x %d", name,
                            (int)p->n[0], (int)p->n[1], (int)p->n[2]);
        if (!(p->spacing[d] > 0) || !isfinite(p->spacing[d]) || !isfinite(p->origin[d]))
            return cog_fail(ctx, COG_ERR_ARG, "%s: spacing must be finite and positive and the origin finite, "
                            "found spacing %g,%g,%g origin %g,%g,%g", name, p->spacing[0], p->spacing[1],
                            p->spacing[2], p->origin[0], p->origin[1], p->origin[2]);
    }
    if (p->label_scale == 0)
        return cog_fail(ctx, COG_ERR_ARG, "%s: the label scale must not be 0", name);
    int dim = p->n[2] == 1 ? 2 : 3;
    s->dim = dim;
    if (!(shapes[s->kind].dims & (1 << (dim - 1))))
        return cog_fail(ctx, COG_ERR_ARG, "%s: the shape is %s only, but the grid is %dD (%d x %d x %d)", name,
                        dim == 2 ? "3D" : "2D", dim, (int)p->n[0], (int)p->n[1], (int)p->n[2]);
    for (int d = 0; d < dim; d++)
        if (p->n[d] < 3)
            return cog_fail(ctx, COG_ERR_ARG, "%s: needs at least 3 voxels along each axis, found %d x %d x %d",
                            name, (int)p->n[0], (int)p->n[1], (int)p->n[2]);

    double avail = HUGE_VAL, a[3] = {0, 0, 0};
    cog_synth_truth *t = &s->truth;
    t->dim = dim;
    t->box_volume = 1;
    for (int d = 0; d < 3; d++) {
        s->lo[d] = p->origin[d];
        s->hi[d] = p->origin[d] + (p->n[d] - 1) * p->spacing[d];
        s->c[d] = 0.5 * (s->lo[d] + s->hi[d]);
        t->box_lo[d] = s->lo[d];
        t->box_hi[d] = s->hi[d];
        if (d < dim) {
            /* Two voxels of margin, less in tiny grids (which tests use). */
            double margin = fmin(2.0, 0.25 * (p->n[d] - 1));
            a[d] = 0.5 * (s->hi[d] - s->lo[d]) - margin * p->spacing[d];
            avail = fmin(avail, a[d]);
            t->box_volume *= s->hi[d] - s->lo[d];
        }
    }
    double E[3] = {s->hi[0] - s->lo[0], s->hi[1] - s->lo[1], s->hi[2] - s->lo[2]};
    double box_bd = dim == 3 ? 2 * (E[0] * E[1] + E[1] * E[2] + E[0] * E[2]) : 2 * (E[0] + E[1]);
    int bg_first = 0;

    switch (s->kind) {
    case K_SPHERE: {
        double R = s->r[0] = 0.8 * avail;
        double v = ball_measure(dim, R);
        truth_label(t, 0, "background", t->box_volume - v, 1, dim == 2 ? 1 : 0);
        truth_label(t, 1, "ball", v, 1, 0);
        truth_pair(t, 0, 1, sphere_measure(dim, R));
        t->label[0].box_surface = box_bd;
        break;
    }
    case K_SHELLS: {
        double R1 = s->r[0] = 0.35 * avail, R2 = s->r[1] = 0.6 * avail, R3 = s->r[2] = 0.85 * avail;
        double b1 = ball_measure(dim, R1), b2 = ball_measure(dim, R2), b3 = ball_measure(dim, R3);
        int holes = dim == 2 ? 1 : 0;
        truth_label(t, 0, "background", t->box_volume - b3, 1, holes);
        truth_label(t, 1, "core", b1, 1, 0);
        truth_label(t, 2, "inner_shell", b2 - b1, 1, holes);
        truth_label(t, 3, "outer_shell", b3 - b2, 1, holes);
        truth_pair(t, 0, 3, sphere_measure(dim, R3));
        truth_pair(t, 1, 2, sphere_measure(dim, R1));
        truth_pair(t, 2, 3, sphere_measure(dim, R2));
        t->label[0].box_surface = box_bd;
        break;
    }
    case K_TOUCHING: {
        double R = 0.9 * fmin(a[0] / 1.7, dim == 3 ? fmin(a[1], a[2]) : a[1]);
        double d = 0.7 * R, h = R - d, ar = sqrt(R * R - d * d);
        s->r[0] = R;
        s->r[1] = d;
        double v, skin, disc;
        if (dim == 3) {
            v = 4.0 / 3.0 * PI * R * R * R - PI * h * h * (3 * R - h) / 3.0;
            skin = 4.0 * PI * R * R - 2.0 * PI * R * h;
            disc = PI * ar * ar;
        } else {
            double seg = R * R * acos(d / R) - d * ar;
            v = PI * R * R - seg;
            skin = 2.0 * PI * R - 2.0 * R * acos(d / R);
            disc = 2.0 * ar;
        }
        truth_label(t, 0, "background", t->box_volume - 2 * v, 1, dim == 2 ? 1 : 0);
        truth_label(t, 1, "left", v, 1, 0);
        truth_label(t, 2, "right", v, 1, 0);
        truth_pair(t, 0, 1, skin);
        truth_pair(t, 0, 2, skin);
        truth_pair(t, 1, 2, disc);
        t->label[0].box_surface = box_bd;
        break;
    }
    case K_TORUS: {
        double sz = 0.9 * fmin(a[0], a[1]);
        double r = fmin(0.3 * sz, 0.9 * a[2]), R = sz - r;
        s->r[0] = R;
        s->r[1] = r;
        double v = 2.0 * PI * PI * R * r * r;
        truth_label(t, 0, "background", t->box_volume - v, 1, 1);
        truth_label(t, 1, "torus", v, 1, 1);
        truth_pair(t, 0, 1, 4.0 * PI * PI * R * r);
        t->label[0].box_surface = box_bd;
        break;
    }
    case K_PLATE: {
        int thin = dim - 1;
        for (int d = 0; d < dim; d++)
            if (p->n[d] < (d == thin ? 6 : 5))
                return cog_fail(ctx, COG_ERR_ARG, "plate: needs at least 6 voxels across and 5 along, found %d x %d x %d",
                                (int)p->n[0], (int)p->n[1], (int)p->n[2]);
        double ext[3] = {0, 0, 0};
        for (int d = 0; d < dim; d++) {
            double sp = p->spacing[d];
            if (d == thin) {
                int k0 = (p->n[d] - 2) / 2;
                s->plate_lo[d] = s->lo[d] + (k0 - 0.5) * sp;
                s->plate_hi[d] = s->lo[d] + (k0 + 1.5) * sp;
            } else {
                int m = (int)lround(0.15 * (p->n[d] - 1));
                if (m < 2)
                    m = 2;
                s->plate_lo[d] = s->lo[d] + (m - 0.5) * sp;
                s->plate_hi[d] = s->lo[d] + (p->n[d] - 1 - m + 0.5) * sp;
            }
            ext[d] = s->plate_hi[d] - s->plate_lo[d];
        }
        double v = dim == 3 ? ext[0] * ext[1] * ext[2] : ext[0] * ext[1];
        double bd = dim == 3 ? 2 * (ext[0] * ext[1] + ext[1] * ext[2] + ext[0] * ext[2])
                             : 2 * (ext[0] + ext[1]);
        truth_label(t, 0, "background", t->box_volume - v, 1, dim == 2 ? 1 : 0);
        truth_label(t, 1, "plate", v, 1, 0);
        truth_pair(t, 0, 1, bd);
        t->label[0].box_surface = box_bd;
        break;
    }
    case K_BLOBS: {
        cog_status st = init_blobs(ctx, s);
        if (st != COG_OK)
            return st;
        double v = 0, area = 0;
        for (int i = 0; i < s->nball; i++) {
            v += ball_measure(dim, s->ball[i][3]);
            area += sphere_measure(dim, s->ball[i][3]);
        }
        truth_label(t, 0, "background", t->box_volume - v, 1, dim == 2 ? s->nball : 0);
        truth_label(t, 1, "blob", v, s->nball, 0);
        truth_pair(t, 0, 1, area);
        t->label[0].box_surface = box_bd;
        break;
    }
    case K_LAYERS:
    case K_PROFILE: {
        int L = p->layers ? p->layers : 5;
        if (L < 4 || L > 12)
            return cog_fail(ctx, COG_ERR_ARG, "%s: the number of layers must be 4..12, found %d", name, L);
        int w = dim - 1;
        double H = E[w], Lu = E[0];
        s->nlayer = L;
        s->lay_amp = 0.15 * H / L;
        s->lay_k = 2.0 * PI * 1.5 / Lu;
        s->lay_t = 0.3 * H / L;
        s->lay_T = fmax(tan(PI / 3.0), 1.25 * H / Lu);
        s->lay_uc = s->c[0];
        s->lay_wc = s->c[w];
        bg_first = 1;
        truth_layers(s);
        break;
    }
    case K_PHANTOM:
        s->r[0] = avail;
        /* The slab planes sit midway between voxel centres, where the
         * interpolated indicator of an axis-aligned step has its 0.5 level,
         * so that their sampling error is nil rather than up to half a
         * voxel per plane. */
        for (int i = 0; i < 2; i++) {
            double z = s->c[2] + ph_slab[i] * avail;
            s->r[1 + i] = s->lo[2] + (floor((z - s->lo[2]) / p->spacing[2]) + 0.5) * p->spacing[2];
        }
        truth_phantom(s);
        break;
    case K_ABDOMEN: {
        cog_status st = init_abdomen(ctx, s, a);
        if (st != COG_OK)
            return st;
        truth_abdomen(s, box_bd);
        break;
    }
    }

    int64_t lo, hi;
    if (!type_range(p->type, &lo, &hi))
        return cog_fail(ctx, COG_ERR_ARG, "%s: sample type %d is unknown", name, (int)p->type);
    for (int i = bg_first; i < t->nlabel; i++) {
        int64_t v = (int64_t)i * p->label_scale;
        if (v < lo || v > hi)
            return cog_fail(ctx, COG_ERR_ARG, "%s: label %d x scale %d = %lld does not fit the sample type %s",
                            name, i, (int)p->label_scale, (long long)v, cog_sample_type_name(p->type));
    }
    truth_finish(t, p->label_scale, bg_first);
    return COG_OK;
}

static int raw_label(const cog_synth_shape *s, const double x[3])
{
    int dim = s->dim;
    switch (s->kind) {
    case K_SPHERE:
        return dist_dim(dim, x, s->c) < s->r[0];
    case K_SHELLS: {
        double r = dist_dim(dim, x, s->c);
        return r < s->r[0] ? 1 : r < s->r[1] ? 2 : r < s->r[2] ? 3 : 0;
    }
    case K_TOUCHING:
        return touching_label(s->c, s->r[0], s->r[1], dim, x);
    case K_TORUS: {
        double rho = hypot(x[0] - s->c[0], x[1] - s->c[1]);
        return sq(rho - s->r[0]) + sq(x[2] - s->c[2]) < sq(s->r[1]);
    }
    case K_PLATE:
        for (int d = 0; d < dim; d++)
            if (!(x[d] > s->plate_lo[d] && x[d] < s->plate_hi[d]))
                return 0;
        return 1;
    case K_BLOBS:
        for (int i = 0; i < s->nball; i++)
            if (dist_dim(dim, x, s->ball[i]) < s->ball[i][3])
                return 1;
        return 0;
    case K_LAYERS:
    case K_PROFILE:
        return lay_label(s, x[0], x[dim - 1]);
    case K_PHANTOM:
        return phantom_label(s, x);
    case K_ABDOMEN:
        return abdomen_label(s, x);
    }
    return 0;
}

int32_t cog_synth_shape_label(const cog_synth_shape *s, const double x[3])
{
    return raw_label(s, x) * s->p.label_scale;
}

double cog_synth_shape_distance(const cog_synth_shape *s, const double x[3])
{
    int dim = s->dim;
    switch (s->kind) {
    case K_SPHERE:
        return fabs(dist_dim(dim, x, s->c) - s->r[0]);
    case K_SHELLS: {
        double r = dist_dim(dim, x, s->c);
        return fmin(fabs(r - s->r[0]), fmin(fabs(r - s->r[1]), fabs(r - s->r[2])));
    }
    case K_TOUCHING:
        return touching_distance(s->c, s->r[0], s->r[1], dim, x);
    case K_TORUS: {
        double rho = hypot(x[0] - s->c[0], x[1] - s->c[1]);
        return fabs(hypot(rho - s->r[0], x[2] - s->c[2]) - s->r[1]);
    }
    case K_PLATE: {
        int inside = 1;
        double out = 0, in = HUGE_VAL;
        for (int d = 0; d < dim; d++) {
            double below = s->plate_lo[d] - x[d], above = x[d] - s->plate_hi[d];
            if (below > 0 || above > 0) {
                inside = 0;
                out += sq(fmax(below, above));
            }
            in = fmin(in, fmin(-below, -above));
        }
        return inside ? in : sqrt(out);
    }
    case K_BLOBS: {
        double best = HUGE_VAL;
        for (int i = 0; i < s->nball; i++)
            best = fmin(best, fabs(dist_dim(dim, x, s->ball[i]) - s->ball[i][3]));
        return best;
    }
    case K_LAYERS:
    case K_PROFILE:
        return lay_distance(s, x[0], x[dim - 1]);
    case K_PHANTOM:
        return phantom_distance(s, x);
    case K_ABDOMEN:
        return abdomen_distance(s, x);
    }
    return NAN;
}

cog_status cog_synth_generate(cog_context *ctx, const cog_synth_params *p, cog_labelgrid **grid,
                              cog_synth_truth *truth)
{
    *grid = NULL;
    cog_synth_shape *s = malloc(sizeof *s);
    if (!s)
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot allocate the shape description", p->shape);
    cog_status st = cog_synth_shape_init(ctx, p, s);
    if (st != COG_OK) {
        free(s);
        return st;
    }
    cog_labelgrid *g;
    /* Storage of the sample type: labels beyond it widen the grid. */
    st = cog_labelgrid_create_typed(ctx, p->n[0], p->n[1], p->n[2], p->type, &g);
    if (st != COG_OK) {
        free(s);
        return st;
    }
    for (int d = 0; d < 3; d++) {
        g->spacing[d] = p->spacing[d];
        g->origin[d] = p->origin[d];
    }
    g->type = p->type;
    snprintf(g->unit, sizeof g->unit, "%s", p->unit);
    int32_t *row = cog_alloc_array(ctx, (size_t)p->n[0], sizeof *row, false, "synthetic row", &st);
    size_t idx = 0;
    for (int32_t k = 0; k < p->n[2] && row && st == COG_OK; k++) {
        double x[3];
        x[2] = p->origin[2] + k * p->spacing[2];
        for (int32_t j = 0; j < p->n[1] && st == COG_OK; j++) {
            x[1] = p->origin[1] + j * p->spacing[1];
            for (int32_t i = 0; i < p->n[0]; i++) {
                x[0] = p->origin[0] + i * p->spacing[0];
                row[i] = cog_synth_shape_label(s, x);
            }
            st = cog_labelgrid_set_run(ctx, g, idx, (size_t)p->n[0], row);
            idx += (size_t)p->n[0];
        }
    }
    free(row);
    if (st == COG_OK)
        st = cog_labelgrid_analyze(ctx, g);
    if (st != COG_OK) {
        cog_labelgrid_free(g);
        free(s);
        return st;
    }
    if (truth)
        *truth = s->truth;
    free(s);
    *grid = g;
    return COG_OK;
}

int32_t cog_synth_label_at(const cog_synth_params *p, const double x[3])
{
    cog_synth_shape *s = malloc(sizeof *s);
    if (!s)
        return INT32_MIN;
    int32_t l = cog_synth_shape_init(NULL, p, s) == COG_OK ? cog_synth_shape_label(s, x) : INT32_MIN;
    free(s);
    return l;
}

double cog_synth_surface_distance(const cog_synth_params *p, const double x[3])
{
    cog_synth_shape *s = malloc(sizeof *s);
    if (!s)
        return NAN;
    double d = cog_synth_shape_init(NULL, p, s) == COG_OK ? cog_synth_shape_distance(s, x) : NAN;
    free(s);
    return d;
}
