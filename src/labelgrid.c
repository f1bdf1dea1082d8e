/*
 * labelgrid.c: the voxel label image every reader fills, with its summary:
 * the labels present (sorted, with voxel counts) and the face table, i.e. the
 * pairs of labels that meet in a cell of the voxel lattice (DESIGN.md, "Face
 * table"; Schmelzer §3.7, per-label face tables). Under the trilinear
 * classification every label present at a cell corner owns a neighbourhood
 * of that corner, so exactly these pairs can share a boundary.
 */
#include "util_private.h"

#include <math.h>
#include <stdlib.h>
#include <string.h>

static const char *const type_names[] = {"uint8", "int8", "uint16", "int16", "uint32", "int32"};

const char *cog_sample_type_name(cog_sample_type t)
{
    if ((unsigned)t < sizeof type_names / sizeof type_names[0])
        return type_names[t];
    return "unknown";
}

int cog_sample_type_parse(const char *name, cog_sample_type *t)
{
    for (unsigned i = 0; i < sizeof type_names / sizeof type_names[0]; i++) {
        if (strcmp(name, type_names[i]) == 0) {
            *t = (cog_sample_type)i;
            return 0;
        }
    }
    return -1;
}

cog_status cog_labelgrid_create(cog_context *ctx, int32_t nx, int32_t ny, int32_t nz,
                                cog_labelgrid **out)
{
    *out = NULL;
    if (nx <= 0 || ny <= 0 || nz <= 0)
        return cog_fail(ctx, COG_ERR_ARG,
                        "label grid: expected positive dimensions, found %d x %d x %d",
                        (int)nx, (int)ny, (int)nz);
    size_t n;
    if (!cog_mul_size((size_t)nx, (size_t)ny, &n) || !cog_mul_size(n, (size_t)nz, &n) ||
        n > (size_t)INT64_MAX / sizeof(int32_t))
        return cog_fail(ctx, COG_ERR_LIMIT,
                        "label grid: %d x %d x %d voxels overflow the address space",
                        (int)nx, (int)ny, (int)nz);
    cog_status st;
    cog_labelgrid *g = cog_alloc_array(ctx, 1, sizeof *g, true, "label grid", &st);
    if (!g)
        return st;
    g->labels = cog_alloc_array(ctx, n, sizeof(int32_t), true, "label grid voxels", &st);
    if (!g->labels) {
        free(g);
        return st;
    }
    cog_advise_huge(g->labels, n * sizeof(int32_t));
    g->nx = nx;
    g->ny = ny;
    g->nz = nz;
    for (int d = 0; d < 3; d++)
        g->spacing[d] = 1.0;
    g->type = COG_SAMPLE_U8;
    *out = g;
    return COG_OK;
}

static void clear_summary(cog_labelgrid *g)
{
    free(g->label_value);
    free(g->label_voxels);
    free(g->face_label);
    g->label_value = NULL;
    g->label_voxels = NULL;
    g->face_label = NULL;
    g->nlabel = 0;
    g->nface = 0;
}

void cog_labelgrid_free(cog_labelgrid *g)
{
    if (!g)
        return;
    clear_summary(g);
    free(g->labels);
    free(g);
}

size_t cog_labelgrid_voxels(const cog_labelgrid *g)
{
    return (size_t)g->nx * (size_t)g->ny * (size_t)g->nz;
}

cog_status cog_labelgrid_check(cog_context *ctx, const cog_labelgrid *g)
{
    static const char axis[3] = {'x', 'y', 'z'};
    for (int d = 0; d < 3; d++) {
        if (!isfinite(g->spacing[d]) || !(g->spacing[d] > 0))
            return cog_fail(ctx, COG_ERR_ARG,
                            "label grid: expected a finite positive %c spacing, found %g",
                            axis[d], g->spacing[d]);
        if (!isfinite(g->origin[d]))
            return cog_fail(ctx, COG_ERR_ARG, "label grid: expected a finite %c origin, found %g",
                            axis[d], g->origin[d]);
    }
    return COG_OK;
}

/* Order-preserving map of int32 to uint32, so that sorted keys sort by
 * signed label value. */
static uint32_t ukey(int32_t v)
{
    return (uint32_t)v ^ 0x80000000u;
}

static int32_t unkey(uint32_t u)
{
    return (int32_t)(u ^ 0x80000000u);
}

/* End of the run of equal values that starts at i: label images are long
 * runs, so whole blocks are compared at once (a loop the compiler turns
 * into vector compares) and only the block holding the end is searched. */
static size_t run_end(const int32_t *L, size_t i, size_t n)
{
    enum { RUN_BLOCK = 16 };
    uint32_t v = (uint32_t)L[i];
    size_t j = i + 1;
    while (j + RUN_BLOCK <= n) {
        uint32_t diff = 0;
        for (int q = 0; q < RUN_BLOCK; q++)
            diff |= (uint32_t)L[j + q] ^ v;
        if (diff)
            break;
        j += RUN_BLOCK;
    }
    while (j < n && (uint32_t)L[j] == v)
        j++;
    return j;
}

/* Labels present and their counts, run by run. Types of at most 16 bits
 * use a direct histogram; wider ones a set of distinct values, then
 * counting with a binary search behind a last-value cache. */
static cog_status count_labels(cog_context *ctx, cog_labelgrid *g)
{
    size_t n = cog_labelgrid_voxels(g);
    const int32_t *L = g->labels;
    cog_status st = COG_OK;
    bool narrow = g->type == COG_SAMPLE_U8 || g->type == COG_SAMPLE_I8 ||
                  g->type == COG_SAMPLE_U16 || g->type == COG_SAMPLE_I16;
    if (narrow) {
        /* Values are promised by the type; one stray value falls back. */
        int64_t *hist = cog_alloc_array(ctx, 65536, sizeof *hist, true, "label histogram", &st);
        if (!hist)
            return st;
        int32_t off = (g->type == COG_SAMPLE_I8 || g->type == COG_SAMPLE_I16) ? 32768 : 0;
        bool fits = true;
        for (size_t i = 0; i < n;) {
            int64_t b = (int64_t)L[i] + off;
            if (b < 0 || b > 65535) {
                fits = false;
                break;
            }
            size_t j = run_end(L, i, n);
            hist[b] += (int64_t)(j - i);
            i = j;
        }
        if (fits) {
            int32_t m = 0;
            for (int i = 0; i < 65536; i++)
                m += hist[i] != 0;
            g->label_value = cog_alloc_array(ctx, (size_t)m, sizeof(int32_t), false, "label list", &st);
            g->label_voxels = g->label_value
                ? cog_alloc_array(ctx, (size_t)m, sizeof(int64_t), false, "label list", &st) : NULL;
            if (!g->label_voxels) {
                free(hist);
                return st;
            }
            /* Bins are in index order v + off, which is value order. */
            int32_t k = 0;
            for (int i = 0; i < 65536; i++) {
                if (hist[i]) {
                    g->label_value[k] = i - off;
                    g->label_voxels[k] = hist[i];
                    k++;
                }
            }
            g->nlabel = m;
            free(hist);
            return COG_OK;
        }
        free(hist);
    }

    cog_u64set set = {0};
    int32_t last = 0;
    bool have_last = false;
    for (size_t i = 0; i < n; i = run_end(L, i, n)) {
        if (have_last && L[i] == last)
            continue;
        last = L[i];
        have_last = true;
        st = cog_u64set_insert(ctx, &set, ukey(last), NULL);
        if (st != COG_OK) {
            cog_u64set_free(&set);
            return st;
        }
    }
    if (set.count > (size_t)COG_INDEX_MAX) {
        cog_u64set_free(&set);
        return cog_fail(ctx, COG_ERR_LIMIT, "label grid: %zu distinct labels, more than the index range",
                        set.count);
    }
    size_t m = set.count;
    uint64_t *keys = cog_alloc_array(ctx, m, sizeof *keys, false, "label list", &st);
    if (!keys) {
        cog_u64set_free(&set);
        return st;
    }
    cog_u64set_sorted(&set, keys);
    cog_u64set_free(&set);
    g->label_value = cog_alloc_array(ctx, m, sizeof(int32_t), false, "label list", &st);
    g->label_voxels = g->label_value ? cog_alloc_array(ctx, m, sizeof(int64_t), true, "label list", &st) : NULL;
    if (!g->label_voxels) {
        free(keys);
        return st;
    }
    for (size_t i = 0; i < m; i++)
        g->label_value[i] = unkey((uint32_t)keys[i]);
    free(keys);
    g->nlabel = (int32_t)m;
    cog_index li = 0;
    for (size_t i = 0; i < n;) {
        if (g->label_value[li] != L[i])
            li = cog_labelgrid_label_index(g, L[i]);
        size_t j = run_end(L, i, n);
        g->label_voxels[li] += (int64_t)(j - i);
        i = j;
    }
    return COG_OK;
}

cog_index cog_labelgrid_label_index(const cog_labelgrid *g, int32_t v)
{
    cog_index lo = 0, hi = g->nlabel;
    while (lo < hi) {
        cog_index mid = lo + (hi - lo) / 2;
        if (g->label_value[mid] < v)
            lo = mid + 1;
        else
            hi = mid;
    }
    return lo < g->nlabel && g->label_value[lo] == v ? lo : COG_NONE;
}

static uint64_t pair_key(int32_t a, int32_t b)
{
    if (a > b) {
        int32_t t = a;
        a = b;
        b = t;
    }
    return ((uint64_t)ukey(a) << 32) | ukey(b);
}

cog_index cog_labelgrid_face_id(const cog_labelgrid *g, int32_t a, int32_t b)
{
    if (a == b)
        return COG_NONE;
    if (a > b) {
        int32_t t = a;
        a = b;
        b = t;
    }
    cog_index lo = 0, hi = g->nface;
    while (lo < hi) {
        cog_index mid = lo + (hi - lo) / 2;
        int32_t fa = g->face_label[2 * mid], fb = g->face_label[2 * mid + 1];
        if (fa < a || (fa == a && fb < b))
            lo = mid + 1;
        else
            hi = mid;
    }
    if (lo < g->nface && g->face_label[2 * lo] == a && g->face_label[2 * lo + 1] == b)
        return lo;
    return COG_NONE;
}

enum { FACE_BLOCK = 16 };

/* Collects the pairs of distinct labels among the corners of every cell.
 * An axis with one voxel has no cells along it: corners there coincide. */
static cog_status collect_faces(cog_context *ctx, cog_labelgrid *g)
{
    const int32_t *L = g->labels;
    size_t nx = (size_t)g->nx, ny = (size_t)g->ny, nz = (size_t)g->nz;
    size_t dx = nx > 1, dy = ny > 1 ? nx : 0, dz = nz > 1 ? nx * ny : 0;
    size_t cx = nx > 1 ? nx - 1 : 1, cy = ny > 1 ? ny - 1 : 1, cz = nz > 1 ? nz - 1 : 1;
    cog_u64set set = {0};
    cog_status st = COG_OK;
    uint64_t last_key = 0;
    bool have_last = false;
    for (size_t k = 0; k < cz; k++) {
        for (size_t j = 0; j < cy; j++) {
            const int32_t *r0 = L + nx * (j + ny * k);
            const int32_t *r1 = r0 + dy, *r2 = r0 + dz, *r3 = r0 + dy + dz;
            for (size_t i = 0; i < cx; i++) {
                /* Uniform stretches (most of a label image) are passed a
                 * block of cells at a time: no difference along the four
                 * rows nor across them over the block's corners. */
                if (dx && (i & (FACE_BLOCK - 1)) == 0 && i + FACE_BLOCK < nx) {
                    uint32_t v0 = (uint32_t)r0[i], diff = 0;
                    for (int q = 0; q <= FACE_BLOCK; q++)
                        diff |= ((uint32_t)r0[i + q] ^ v0) | ((uint32_t)r1[i + q] ^ v0) |
                                ((uint32_t)r2[i + q] ^ v0) | ((uint32_t)r3[i + q] ^ v0);
                    if (!diff) {
                        i += FACE_BLOCK - 1;
                        continue;
                    }
                }
                int32_t c[8] = {r0[i], r0[i + dx], r1[i], r1[i + dx],
                                r2[i], r2[i + dx], r3[i], r3[i + dx]};
                int32_t v = c[0];
                if (c[1] == v && c[2] == v && c[3] == v && c[4] == v && c[5] == v && c[6] == v &&
                    c[7] == v)
                    continue;
                int32_t d[8];
                int m = 0;
                for (int q = 0; q < 8; q++) {
                    int r = 0;
                    while (r < m && d[r] != c[q])
                        r++;
                    if (r == m)
                        d[m++] = c[q];
                }
                for (int a = 0; a < m; a++) {
                    for (int b = a + 1; b < m; b++) {
                        uint64_t key = pair_key(d[a], d[b]);
                        if (have_last && key == last_key)
                            continue;
                        last_key = key;
                        have_last = true;
                        st = cog_u64set_insert(ctx, &set, key, NULL);
                        if (st != COG_OK)
                            goto done;
                    }
                }
            }
        }
    }
    if (set.count > (size_t)COG_INDEX_MAX / 2) {
        st = cog_fail(ctx, COG_ERR_LIMIT, "label grid: %zu touching label pairs, more than the index range",
                      set.count);
        goto done;
    }
    uint64_t *keys = cog_alloc_array(ctx, set.count, sizeof *keys, false, "face table", &st);
    if (!keys)
        goto done;
    g->face_label = cog_alloc_array(ctx, 2 * set.count, sizeof(int32_t), false, "face table", &st);
    if (!g->face_label) {
        free(keys);
        goto done;
    }
    cog_u64set_sorted(&set, keys);
    for (size_t f = 0; f < set.count; f++) {
        g->face_label[2 * f] = unkey((uint32_t)(keys[f] >> 32));
        g->face_label[2 * f + 1] = unkey((uint32_t)keys[f]);
    }
    g->nface = (int32_t)set.count;
    free(keys);
done:
    cog_u64set_free(&set);
    return st;
}

cog_status cog_labelgrid_analyze(cog_context *ctx, cog_labelgrid *g)
{
    clear_summary(g);
    cog_status st = count_labels(ctx, g);
    if (st == COG_OK && g->nlabel > 0 && g->label_value[0] == COG_LABEL_OUTSIDE) {
        /* The value names the domain boundary beyond a mesh facet
         * (label_beyond): as a label it would be mistaken for it. */
        size_t n = cog_labelgrid_voxels(g), at = 0;
        while (at < n && g->labels[at] != COG_LABEL_OUTSIDE)
            at++;
        size_t nx = (size_t)g->nx, ny = (size_t)g->ny;
        st = cog_fail(ctx, COG_ERR_FORMAT,
                      "label grid: expected labels above %d (that value marks the domain boundary beyond a "
                      "mesh facet), found it at voxel (%zu, %zu, %zu)",
                      (int)COG_LABEL_OUTSIDE, at % nx, at / nx % ny, at / (nx * ny));
    }
    if (st == COG_OK)
        st = collect_faces(ctx, g);
    if (st != COG_OK)
        clear_summary(g);
    return st;
}
