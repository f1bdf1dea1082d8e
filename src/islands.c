/*
 * islands.c: connected components of the labels of a grid, and the
 * removal of the small ones ("islands") before meshing, as 3D Slicer's
 * Islands effect does for segmentations: a colour profile mapped to its
 * nearest palette colours has specks of a middle colour along its
 * boundaries, a noisy segmentation has stray voxels, and the mesh would
 * reproduce each of them as a region of its own.
 *
 * Method. The grid is read once as runs of equal codes along x (label
 * images are long runs), and the runs are joined by a union-find whose
 * root is always the smallest run index, so that component numbers follow
 * the voxel order and do not depend on the order of the unions. Two runs
 * of one label join when they overlap in a neighbouring row: rows j-1 and
 * k-1 for face connectivity (6 in 3D, 4 in 2D); with full connectivity
 * (26, 8) also the diagonal rows, and runs that only touch at a corner.
 * Then each island lists the voxel faces it shares with every other
 * component, and the islands are decided in rounds (cog_labelgrid_remove_
 * islands in cogmesh.h gives the rule). Memory: about 30 bytes a run;
 * time: O(voxels + runs).
 */
#include "util_private.h"

#include <stdlib.h>
#include <string.h>

/* The runs of a grid: row r = j + ny*k holds runs first[r] .. first[r+1]-1,
 * run q covering x0[q] <= i < x1[q] with code code[q]; comp[q] is its
 * component once the components are numbered. */
typedef struct runs {
    int32_t nx, ny, nz;
    cog_index n;
    cog_index *first; /* [ny*nz + 1] */
    int32_t *x0, *x1;
    uint32_t *code;
    cog_index *comp;
    /* Components: voxel count and code. */
    cog_index ncomp;
    int64_t *size;
    uint32_t *ccode;
} runs;

static void runs_free(runs *R)
{
    free(R->first);
    free(R->x0);
    free(R->x1);
    free(R->code);
    free(R->comp);
    free(R->size);
    free(R->ccode);
    memset(R, 0, sizeof *R);
}

static size_t row_end(const cog_labelgrid *g, size_t at, size_t i, size_t nx)
{
    int32_t c = cog_labelgrid_code(g, at + i);
    i++;
    while (i < nx && cog_labelgrid_code(g, at + i) == c)
        i++;
    return i;
}

static cog_status build_runs(cog_context *ctx, const cog_labelgrid *g, runs *R)
{
    memset(R, 0, sizeof *R);
    R->nx = g->nx;
    R->ny = g->ny;
    R->nz = g->nz;
    size_t nx = (size_t)g->nx, nrow = (size_t)g->ny * (size_t)g->nz;
    cog_status st;
    R->first = cog_alloc_array(ctx, nrow + 1, sizeof *R->first, false, "island runs", &st);
    if (!R->first)
        return st;
    /* Counted first, so that the run arrays are allocated once. */
    size_t n = 0;
    for (size_t r = 0; r < nrow; r++) {
        R->first[r] = (cog_index)n;
        for (size_t i = 0; i < nx; i = row_end(g, r * nx, i, nx))
            n++;
        if (n > (size_t)COG_INDEX_MAX)
            return cog_fail(ctx, COG_ERR_LIMIT,
                            "label grid: expected at most %d runs of equal labels along x for the island search, "
                            "found more by row %zu of %zu", (int)COG_INDEX_MAX, r, nrow);
    }
    R->first[nrow] = (cog_index)n;
    R->n = (cog_index)n;
    R->x0 = cog_alloc_array(ctx, n, sizeof *R->x0, false, "island runs", &st);
    R->x1 = R->x0 ? cog_alloc_array(ctx, n, sizeof *R->x1, false, "island runs", &st) : NULL;
    R->code = R->x1 ? cog_alloc_array(ctx, n, sizeof *R->code, false, "island runs", &st) : NULL;
    R->comp = R->code ? cog_alloc_array(ctx, n, sizeof *R->comp, false, "island runs", &st) : NULL;
    if (!R->comp)
        return st;
    size_t q = 0;
    for (size_t r = 0; r < nrow; r++) {
        for (size_t i = 0; i < nx;) {
            size_t e = row_end(g, r * nx, i, nx);
            R->x0[q] = (int32_t)i;
            R->x1[q] = (int32_t)e;
            R->code[q] = (uint32_t)cog_labelgrid_code(g, r * nx + i);
            R->comp[q] = (cog_index)q;
            q++;
            i = e;
        }
    }
    return COG_OK;
}

/* Root of q, halving the path; parents are never larger than their child. */
static cog_index find(cog_index *parent, cog_index q)
{
    while (parent[q] != q) {
        parent[q] = parent[parent[q]];
        q = parent[q];
    }
    return q;
}

static void unite(cog_index *parent, cog_index a, cog_index b)
{
    a = find(parent, a);
    b = find(parent, b);
    if (a < b)
        parent[b] = a;
    else if (b < a)
        parent[a] = b;
}

/* Joins the runs of row r with those of equal code in row s that overlap
 * it, or with d = 1 also touch it at a corner. */
static void join_rows(runs *R, size_t r, size_t s, int32_t d)
{
    cog_index b = R->first[s], bend = R->first[s + 1];
    for (cog_index a = R->first[r]; a < R->first[r + 1]; a++) {
        while (b < bend && R->x1[b] + d <= R->x0[a])
            b++;
        for (cog_index c = b; c < bend && R->x0[c] < R->x1[a] + d; c++)
            if (R->code[c] == R->code[a])
                unite(R->comp, a, c);
    }
}

/* Components of the runs: comp[q] becomes a number 0 .. ncomp-1 in the
 * order of each component's first voxel. */
static cog_status number_components(cog_context *ctx, runs *R, cog_connectivity conn)
{
    size_t ny = (size_t)R->ny, nz = (size_t)R->nz;
    int32_t d = conn == COG_CONNECT_FULL ? 1 : 0;
    for (size_t k = 0; k < nz; k++) {
        for (size_t j = 0; j < ny; j++) {
            size_t r = j + ny * k;
            if (j > 0)
                join_rows(R, r, r - 1, d);
            if (k > 0)
                join_rows(R, r, r - ny, d);
            if (d && k > 0 && j > 0)
                join_rows(R, r, r - ny - 1, d);
            if (d && k > 0 && j + 1 < ny)
                join_rows(R, r, r - ny + 1, d);
        }
    }
    /* A root is its component's smallest run, so in one ascending pass a
     * run's parent (smaller) already holds the number of the component. */
    cog_index nc = 0;
    for (cog_index q = 0; q < R->n; q++)
        R->comp[q] = R->comp[q] == q ? nc++ : R->comp[R->comp[q]];
    R->ncomp = nc;
    cog_status st;
    R->size = cog_alloc_array(ctx, (size_t)nc, sizeof *R->size, true, "island components", &st);
    R->ccode = R->size ? cog_alloc_array(ctx, (size_t)nc, sizeof *R->ccode, false, "island components", &st) : NULL;
    if (!R->ccode)
        return st;
    for (cog_index q = 0; q < R->n; q++) {
        R->size[R->comp[q]] += R->x1[q] - R->x0[q];
        R->ccode[R->comp[q]] = R->code[q];
    }
    return COG_OK;
}

static cog_status components_of(cog_context *ctx, const cog_labelgrid *g, cog_connectivity conn, runs *R)
{
    if (conn != COG_CONNECT_FACE && conn != COG_CONNECT_FULL)
        return cog_fail(ctx, COG_ERR_ARG,
                        "label grid: expected face (0) or full (1) connectivity for the components, found %d",
                        (int)conn);
    if (!g->label_value || g->nlabel <= 0)
        return cog_fail(ctx, COG_ERR_ARG,
                        "label grid: expected an analysed grid (cog_labelgrid_analyze) for its components, found "
                        "none of its labels listed");
    cog_status st = build_runs(ctx, g, R);
    if (st == COG_OK)
        st = number_components(ctx, R, conn);
    if (st != COG_OK)
        runs_free(R);
    return st;
}

/* The value a code stands for. */
static int32_t value_of(const cog_labelgrid *g, uint32_t c)
{
    return g->code_bytes == 4 && !g->indexed ? (int32_t)c
           : g->indexed                      ? g->label_value[c]
                                             : (int32_t)c + g->code_base;
}

cog_status cog_labelgrid_components(cog_context *ctx, const cog_labelgrid *g, cog_connectivity conn,
                                    int64_t min_voxels, cog_label_components *out)
{
    runs R;
    cog_status st = components_of(ctx, g, conn, &R);
    if (st != COG_OK)
        return st;
    for (int32_t l = 0; l < g->nlabel; l++)
        out[l] = (cog_label_components){.label = g->label_value[l]};
    for (cog_index c = 0; c < R.ncomp; c++) {
        cog_index l = g->indexed ? (cog_index)R.ccode[c] : cog_labelgrid_label_index(g, value_of(g, R.ccode[c]));
        if (l == COG_NONE) {
            runs_free(&R);
            return cog_fail(ctx, COG_ERR_ARG,
                            "label grid: expected every label in its summary, found %d missing (analyse it again "
                            "after changing voxels)", (int)value_of(g, R.ccode[c]));
        }
        cog_label_components *o = &out[l];
        int64_t s = R.size[c];
        if (o->components == 0 || s > o->largest)
            o->largest = s;
        if (o->components == 0 || s < o->smallest)
            o->smallest = s;
        o->components++;
        if (s < min_voxels) {
            o->under++;
            o->under_voxels += s;
        }
    }
    runs_free(&R);
    return COG_OK;
}

/* ---- removal --------------------------------------------------------------- */

/* The faces island runs share with other components, grouped by island:
 * edges off[i] .. off[i+1]-1 of island number i. */
typedef struct borders {
    cog_index nisland;
    cog_index *island;   /* [ncomp]: island number of a component, COG_NONE if kept */
    cog_index *of;       /* [nisland]: component of an island */
    size_t *off;         /* [nisland + 1] */
    cog_index *to;       /* [off[nisland]]: neighbouring component */
    int32_t *faces;      /* [off[nisland]]: voxel faces shared along that run pair */
} borders;

static void borders_free(borders *B)
{
    free(B->island);
    free(B->of);
    free(B->off);
    free(B->to);
    free(B->faces);
}

/* Calls visit(B, island, neighbour component, faces) for every pair of
 * face-adjacent runs of different components where the first is an
 * island's: along x in a row, and overlaps with rows j+-1 and k+-1. */
typedef void (*border_fn)(borders *B, cog_index island, cog_index comp, int32_t faces);

static void visit_row(const runs *R, borders *B, cog_index a, size_t s, border_fn visit)
{
    cog_index ia = B->island[R->comp[a]];
    /* The first run of row s that ends after run a begins. */
    cog_index lo = R->first[s], hi = R->first[s + 1], end = hi;
    while (lo < hi) {
        cog_index mid = lo + (hi - lo) / 2;
        if (R->x1[mid] <= R->x0[a])
            lo = mid + 1;
        else
            hi = mid;
    }
    for (cog_index c = lo; c < end && R->x0[c] < R->x1[a]; c++) {
        int32_t from = R->x0[c] > R->x0[a] ? R->x0[c] : R->x0[a];
        int32_t to = R->x1[c] < R->x1[a] ? R->x1[c] : R->x1[a];
        if (R->comp[c] != R->comp[a])
            visit(B, ia, R->comp[c], to - from);
    }
}

static void visit_borders(const runs *R, borders *B, border_fn visit)
{
    size_t ny = (size_t)R->ny, nz = (size_t)R->nz;
    for (size_t r = 0; r < ny * nz; r++) {
        size_t j = r % ny, k = r / ny;
        for (cog_index a = R->first[r]; a < R->first[r + 1]; a++) {
            cog_index ia = B->island[R->comp[a]];
            if (ia == COG_NONE)
                continue;
            /* Neighbouring runs in a row have different codes, hence components. */
            if (a > R->first[r])
                visit(B, ia, R->comp[a - 1], 1);
            if (a + 1 < R->first[r + 1])
                visit(B, ia, R->comp[a + 1], 1);
            if (j > 0)
                visit_row(R, B, a, r - 1, visit);
            if (j + 1 < ny)
                visit_row(R, B, a, r + 1, visit);
            if (k > 0)
                visit_row(R, B, a, r - ny, visit);
            if (k + 1 < nz)
                visit_row(R, B, a, r + ny, visit);
        }
    }
}

static void count_border(borders *B, cog_index island, cog_index comp, int32_t faces)
{
    (void)comp;
    (void)faces;
    B->off[island + 1]++;
}

static void fill_border(borders *B, cog_index island, cog_index comp, int32_t faces)
{
    size_t e = B->off[island]++;
    B->to[e] = comp;
    B->faces[e] = faces;
}

static cog_status build_borders(cog_context *ctx, const runs *R, int64_t min_voxels, borders *B)
{
    memset(B, 0, sizeof *B);
    cog_status st;
    size_t nc = (size_t)R->ncomp;
    B->island = cog_alloc_array(ctx, nc, sizeof *B->island, false, "island borders", &st);
    if (!B->island)
        return st;
    /* Without any component of min_voxels the largest one stays (the
     * first of the largest), so that every island has a label to take. */
    cog_index largest = 0;
    bool any_kept = false;
    for (cog_index c = 0; c < R->ncomp; c++) {
        any_kept |= R->size[c] >= min_voxels;
        if (R->size[c] > R->size[largest])
            largest = c;
    }
    cog_index ni = 0;
    for (cog_index c = 0; c < R->ncomp; c++)
        B->island[c] = R->size[c] < min_voxels && (any_kept || c != largest) ? ni++ : COG_NONE;
    B->nisland = ni;
    if (ni == 0)
        return COG_OK;
    B->of = cog_alloc_array(ctx, (size_t)ni, sizeof *B->of, false, "island borders", &st);
    B->off = B->of ? cog_alloc_array(ctx, (size_t)ni + 1, sizeof *B->off, true, "island borders", &st) : NULL;
    if (!B->off)
        return st;
    for (cog_index c = 0; c < R->ncomp; c++)
        if (B->island[c] != COG_NONE)
            B->of[B->island[c]] = c;
    visit_borders(R, B, count_border);
    for (cog_index i = 0; i < ni; i++)
        B->off[i + 1] += B->off[i];
    size_t ne = B->off[ni];
    B->to = cog_alloc_array(ctx, ne, sizeof *B->to, false, "island borders", &st);
    B->faces = B->to ? cog_alloc_array(ctx, ne, sizeof *B->faces, false, "island borders", &st) : NULL;
    if (!B->faces)
        return st;
    /* Filling advances off[i] to the end of island i's edges: shift back. */
    visit_borders(R, B, fill_border);
    for (cog_index i = ni; i > 0; i--)
        B->off[i] = B->off[i - 1];
    B->off[0] = 0;
    return COG_OK;
}

typedef struct tally {
    uint32_t code;
    int64_t faces;
} tally;

static int by_code(const void *a, const void *b)
{
    uint32_t x = ((const tally *)a)->code, y = ((const tally *)b)->code;
    return (x > y) - (x < y);
}

/* The code island i takes: the one it shares most faces with among the
 * components kept so far (with their final codes), ties to the smallest
 * label value. t has room for the island's edges. */
static uint32_t decide(const cog_labelgrid *g, const borders *B, cog_index i, const uint8_t *kept,
                       const uint32_t *final, tally *t)
{
    size_t m = 0;
    for (size_t e = B->off[i]; e < B->off[i + 1]; e++)
        if (kept[B->to[e]])
            t[m++] = (tally){final[B->to[e]], B->faces[e]};
    qsort(t, m, sizeof *t, by_code);
    uint32_t best = t[0].code;
    int64_t best_faces = 0;
    for (size_t a = 0; a < m;) {
        size_t b = a;
        int64_t f = 0;
        while (b < m && t[b].code == t[a].code)
            f += t[b++].faces;
        if (f > best_faces || (f == best_faces && value_of(g, t[a].code) < value_of(g, best))) {
            best = t[a].code;
            best_faces = f;
        }
        a = b;
    }
    return best;
}

/* Decides every island, round by round (see cogmesh.h): final[c] is the
 * code component c ends with. */
static cog_status decide_all(cog_context *ctx, const cog_labelgrid *g, const runs *R, const borders *B,
                             uint32_t *final)
{
    cog_status st;
    size_t nc = (size_t)R->ncomp, ni = (size_t)B->nisland, most = 0;
    for (size_t i = 0; i < ni; i++)
        most = B->off[i + 1] - B->off[i] > most ? B->off[i + 1] - B->off[i] : most;
    uint8_t *kept = cog_alloc_array(ctx, nc, 1, false, "island rounds", &st);
    uint8_t *queued = kept ? cog_alloc_array(ctx, ni, 1, true, "island rounds", &st) : NULL;
    cog_index *front = queued ? cog_alloc_array(ctx, ni, sizeof *front, false, "island rounds", &st) : NULL;
    uint32_t *next_code = front ? cog_alloc_array(ctx, ni, sizeof *next_code, false, "island rounds", &st) : NULL;
    tally *t = next_code ? cog_alloc_array(ctx, most ? most : 1, sizeof *t, false, "island rounds", &st) : NULL;
    if (!t)
        goto done;
    for (size_t c = 0; c < nc; c++) {
        kept[c] = B->island[c] == COG_NONE;
        final[c] = R->ccode[c];
    }
    /* The first round: islands touching a kept component. The queue holds
     * each round after the previous one; a round is decided from the state
     * before it, so the order within it does not matter. */
    size_t head = 0, tail = 0;
    for (size_t i = 0; i < ni; i++)
        for (size_t e = B->off[i]; e < B->off[i + 1]; e++)
            if (kept[B->to[e]]) {
                front[tail++] = (cog_index)i;
                queued[i] = 1;
                break;
            }
    while (head < tail) {
        size_t end = tail;
        for (size_t q = head; q < end; q++)
            next_code[q] = decide(g, B, front[q], kept, final, t);
        for (size_t q = head; q < end; q++) {
            cog_index c = B->of[front[q]];
            final[c] = next_code[q];
            kept[c] = 1;
        }
        for (size_t q = head; q < end; q++) {
            cog_index i = front[q];
            for (size_t e = B->off[i]; e < B->off[i + 1]; e++) {
                cog_index n = B->island[B->to[e]];
                if (n != COG_NONE && !queued[n]) {
                    queued[n] = 1;
                    front[tail++] = n;
                }
            }
        }
        head = end;
    }
    /* The grid is face-connected, so every island is reached. */
    if (tail != ni)
        st = cog_fail(ctx, COG_ERR_INTERNAL, "label grid: %zu of %zu islands were not reached by the island rounds",
                      ni - tail, ni);
done:
    free(kept);
    free(queued);
    free(front);
    free(next_code);
    free(t);
    return st;
}

static void write_codes(cog_labelgrid *g, size_t at, size_t n, uint32_t code)
{
    if (g->code_bytes == 1) {
        memset((uint8_t *)g->codes + at, (int)code, n);
    } else if (g->code_bytes == 2) {
        uint16_t *c = (uint16_t *)g->codes + at;
        for (size_t i = 0; i < n; i++)
            c[i] = (uint16_t)code;
    } else {
        int32_t *c = (int32_t *)g->codes + at;
        for (size_t i = 0; i < n; i++)
            c[i] = (int32_t)code;
    }
}

cog_status cog_labelgrid_remove_islands(cog_context *ctx, cog_labelgrid *g, int64_t min_voxels,
                                        cog_connectivity conn, cog_island_stats *stats)
{
    cog_island_stats s = {0};
    if (stats)
        *stats = s;
    if (min_voxels < 1)
        return cog_fail(ctx, COG_ERR_ARG, "label grid: expected an island size of at least 1 voxel, found %lld",
                        (long long)min_voxels);
    runs R;
    cog_status st = components_of(ctx, g, conn, &R);
    if (st != COG_OK)
        return st;
    s.components = R.ncomp;
    s.labels_before = g->nlabel;
    borders B;
    st = build_borders(ctx, &R, min_voxels, &B);
    uint32_t *final = NULL;
    if (st == COG_OK && B.nisland > 0) {
        final = cog_alloc_array(ctx, (size_t)R.ncomp, sizeof *final, false, "island labels", &st);
        if (final)
            st = decide_all(ctx, g, &R, &B, final);
    }
    if (st == COG_OK && B.nisland > 0) {
        size_t nx = (size_t)g->nx;
        for (size_t r = 0; r < (size_t)g->ny * (size_t)g->nz; r++)
            for (cog_index q = R.first[r]; q < R.first[r + 1]; q++)
                if (B.island[R.comp[q]] != COG_NONE)
                    write_codes(g, r * nx + (size_t)R.x0[q], (size_t)(R.x1[q] - R.x0[q]), final[R.comp[q]]);
        for (cog_index i = 0; i < B.nisland; i++)
            s.voxels += R.size[B.of[i]];
        s.islands = B.nisland;
        st = cog_labelgrid_analyze(ctx, g);
    }
    s.labels_after = g->nlabel;
    free(final);
    borders_free(&B);
    runs_free(&R);
    if (stats && st == COG_OK)
        *stats = s;
    return st;
}
