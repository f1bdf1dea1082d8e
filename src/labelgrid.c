/*
 * labelgrid.c: the voxel label image every reader fills, with its summary:
 * the labels present (sorted, with voxel counts) and the face table, i.e. the
 * pairs of labels that meet in a cell of the voxel lattice (DESIGN.md, "Face
 * table"; Schmelzer §3.7, per-label face tables). Under the trilinear
 * classification every label present at a cell corner owns a neighbourhood
 * of that corner, so exactly these pairs can share a boundary.
 *
 * Storage: readers fill codes of the source type's width (one byte for
 * 8-bit samples); the analysis rewrites them in place as indices of the
 * labels present in the narrowest type that holds them (one byte for up to
 * 256 labels, two up to 65,536), so that a uint8 volume costs one byte a
 * voxel from the file to the mesh.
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

/* Storage of the values of a sample type before the analysis. */
static void storage_of(cog_sample_type t, int32_t *bytes, int32_t *base)
{
    switch (t) {
    case COG_SAMPLE_U8: *bytes = 1; *base = 0; return;
    case COG_SAMPLE_I8: *bytes = 1; *base = -128; return;
    case COG_SAMPLE_U16: *bytes = 2; *base = 0; return;
    case COG_SAMPLE_I16: *bytes = 2; *base = -32768; return;
    default: *bytes = 4; *base = 0; return;
    }
}

static cog_status create_grid(cog_context *ctx, int32_t nx, int32_t ny, int32_t nz, int32_t bytes,
                              int32_t base, cog_labelgrid **out)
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
    g->codes = cog_alloc_array(ctx, n, (size_t)bytes, true, "label grid voxels", &st);
    if (!g->codes) {
        free(g);
        return st;
    }
    cog_advise_huge(g->codes, n * (size_t)bytes);
    g->nx = nx;
    g->ny = ny;
    g->nz = nz;
    g->code_bytes = bytes;
    g->code_base = base;
    for (int d = 0; d < 3; d++)
        g->spacing[d] = 1.0;
    g->type = COG_SAMPLE_U8;
    /* Fresh voxels hold the value 0: with a base, the code -base. */
    if (bytes == 1 && base != 0) {
        memset(g->codes, -base, n);
    } else if (bytes == 2 && base != 0) {
        uint16_t *c = g->codes;
        for (size_t i = 0; i < n; i++)
            c[i] = (uint16_t)-base;
    }
    *out = g;
    return COG_OK;
}

cog_status cog_labelgrid_create_typed(cog_context *ctx, int32_t nx, int32_t ny, int32_t nz,
                                      cog_sample_type t, cog_labelgrid **out)
{
    int32_t bytes, base;
    storage_of(t, &bytes, &base);
    cog_status st = create_grid(ctx, nx, ny, nz, bytes, base, out);
    if (st == COG_OK)
        (*out)->type = t;
    return st;
}

cog_status cog_labelgrid_create(cog_context *ctx, int32_t nx, int32_t ny, int32_t nz,
                                cog_labelgrid **out)
{
    return create_grid(ctx, nx, ny, nz, 4, 0, out);
}

static void clear_faces(cog_labelgrid *g)
{
    free(g->face_label);
    g->face_label = NULL;
    g->nface = 0;
}

void cog_labelgrid_free(cog_labelgrid *g)
{
    if (!g)
        return;
    clear_faces(g);
    free(g->label_value);
    free(g->label_voxels);
    free(g->codes);
    free(g);
}

size_t cog_labelgrid_voxels(const cog_labelgrid *g)
{
    return (size_t)g->nx * (size_t)g->ny * (size_t)g->nz;
}

size_t cog_labelgrid_bytes(const cog_labelgrid *g)
{
    return cog_labelgrid_voxels(g) * (size_t)g->code_bytes +
           (size_t)g->nlabel * (sizeof *g->label_value + sizeof *g->label_voxels) +
           2 * (size_t)g->nface * sizeof *g->face_label + sizeof *g;
}

void cog_labelgrid_get_run(const cog_labelgrid *g, size_t at, size_t n, int32_t *values)
{
    if (g->code_bytes == 1) {
        const uint8_t *c = (const uint8_t *)g->codes + at;
        if (g->indexed)
            for (size_t i = 0; i < n; i++)
                values[i] = g->label_value[c[i]];
        else
            for (size_t i = 0; i < n; i++)
                values[i] = c[i] + g->code_base;
    } else if (g->code_bytes == 2) {
        const uint16_t *c = (const uint16_t *)g->codes + at;
        if (g->indexed)
            for (size_t i = 0; i < n; i++)
                values[i] = g->label_value[c[i]];
        else
            for (size_t i = 0; i < n; i++)
                values[i] = c[i] + g->code_base;
    } else {
        memcpy(values, (const int32_t *)g->codes + at, n * sizeof *values);
    }
}

/* Replaces narrow codes by int32 values, so that any value can be set. */
static cog_status widen(cog_context *ctx, cog_labelgrid *g)
{
    size_t n = cog_labelgrid_voxels(g);
    cog_status st;
    int32_t *w = cog_alloc_array(ctx, n, sizeof *w, false, "label grid voxels", &st);
    if (!w)
        return st;
    cog_advise_huge(w, n * sizeof *w);
    cog_labelgrid_get_run(g, 0, n, w);
    free(g->codes);
    g->codes = w;
    g->code_bytes = 4;
    g->code_base = 0;
    g->indexed = 0;
    return COG_OK;
}

/* The code of value v in the current storage; false if it has none. */
static bool code_of(const cog_labelgrid *g, int32_t v, uint32_t *code)
{
    if (g->code_bytes == 4) {
        *code = (uint32_t)v;
        return true;
    }
    if (g->indexed) {
        cog_index li = cog_labelgrid_label_index(g, v);
        *code = (uint32_t)li;
        return li != COG_NONE;
    }
    int64_t c = (int64_t)v - g->code_base;
    *code = (uint32_t)c;
    return c >= 0 && c < ((int64_t)1 << (8 * g->code_bytes));
}

bool cog_labelgrid_store_run(cog_labelgrid *g, size_t at, size_t n, const int32_t *values)
{
    if (g->code_bytes == 4) {
        memcpy((int32_t *)g->codes + at, values, n * sizeof *values);
        return true;
    }
    if (g->indexed)
        return false;
    /* A range check of the whole run, then plain stores (both loops
     * vectorise). */
    int64_t top = ((int64_t)1 << (8 * g->code_bytes)) - 1, base = g->code_base;
    bool fits = true;
    for (size_t i = 0; i < n; i++)
        fits &= (int64_t)values[i] - base >= 0 && (int64_t)values[i] - base <= top;
    if (!fits)
        return false;
    if (g->code_bytes == 1) {
        uint8_t *c = (uint8_t *)g->codes + at;
        for (size_t i = 0; i < n; i++)
            c[i] = (uint8_t)(values[i] - base);
    } else {
        uint16_t *c = (uint16_t *)g->codes + at;
        for (size_t i = 0; i < n; i++)
            c[i] = (uint16_t)(values[i] - base);
    }
    return true;
}

cog_status cog_labelgrid_set_run(cog_context *ctx, cog_labelgrid *g, size_t at, size_t n,
                                 const int32_t *values)
{
    if (cog_labelgrid_store_run(g, at, n, values))
        return COG_OK;
    /* Indexed codes: each value looked up once per run of equal values. */
    uint32_t last_code = 0;
    for (size_t i = 0; i < n; i++) {
        if (i == 0 || values[i] != values[i - 1]) {
            if (!code_of(g, values[i], &last_code)) {
                cog_status st = widen(ctx, g);
                if (st != COG_OK)
                    return st;
                return cog_labelgrid_set_run(ctx, g, at, n, values);
            }
        }
        if (g->code_bytes == 1)
            ((uint8_t *)g->codes)[at + i] = (uint8_t)last_code;
        else
            ((uint16_t *)g->codes)[at + i] = (uint16_t)last_code;
    }
    return COG_OK;
}

cog_status cog_labelgrid_set(cog_context *ctx, cog_labelgrid *g, size_t i, int32_t value)
{
    return cog_labelgrid_set_run(ctx, g, i, 1, &value);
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

/* Code i of storage c of w bytes; w is a constant where this is inlined. */
static inline __attribute__((always_inline)) uint32_t load(const void *c, size_t i, int w)
{
    if (w == 1)
        return ((const uint8_t *)c)[i];
    if (w == 2)
        return ((const uint16_t *)c)[i];
    return (uint32_t)((const int32_t *)c)[i];
}

/* End of the run of equal codes that starts at i: label images are long
 * runs, so whole blocks are compared at once (a loop the compiler turns
 * into vector compares) and only the block holding the end is searched. */
static inline __attribute__((always_inline)) size_t run_end(const void *c, size_t i, size_t n, int w)
{
    enum { RUN_BLOCK = 32 };
    uint32_t v = load(c, i, w);
    size_t j = i + 1;
    while (j + RUN_BLOCK <= n) {
        uint32_t diff = 0;
        for (int q = 0; q < RUN_BLOCK; q++)
            diff |= load(c, j + q, w) ^ v;
        if (diff)
            break;
        j += RUN_BLOCK;
    }
    while (j < n && load(c, j, w) == v)
        j++;
    return j;
}

static int32_t value_of_code(const cog_labelgrid *g, uint32_t c)
{
    return g->code_bytes == 4 ? (int32_t)c : g->indexed ? g->label_value[c] : (int32_t)c + g->code_base;
}

/* A new summary of the labels present. */
typedef struct label_list {
    int32_t n;
    int32_t *value;
    int64_t *voxels;
} label_list;

static cog_status alloc_list(cog_context *ctx, label_list *l, size_t m)
{
    cog_status st;
    l->value = cog_alloc_array(ctx, m, sizeof *l->value, false, "label list", &st);
    l->voxels = l->value ? cog_alloc_array(ctx, m, sizeof *l->voxels, true, "label list", &st) : NULL;
    if (!l->voxels) {
        free(l->value);
        l->value = NULL;
        return st;
    }
    l->n = (int32_t)m;
    return COG_OK;
}

/* Narrow codes: a histogram of the codes, run by run, gives the labels in
 * value order (codes are ordered as their values); *remap (256 or 65536
 * entries, caller frees) takes each code present to its new index. */
static inline __attribute__((always_inline)) cog_status
count_narrow_w(cog_context *ctx, const cog_labelgrid *g, int w, label_list *l, int32_t **remap)
{
    size_t n = cog_labelgrid_voxels(g), ncode = (size_t)1 << (8 * w);
    cog_status st;
    int64_t *hist = cog_alloc_array(ctx, ncode, sizeof *hist, true, "label histogram", &st);
    if (!hist)
        return st;
    for (size_t i = 0; i < n;) {
        size_t j = run_end(g->codes, i, n, w);
        hist[load(g->codes, i, w)] += (int64_t)(j - i);
        i = j;
    }
    size_t m = 0;
    for (size_t c = 0; c < ncode; c++)
        m += hist[c] != 0;
    int32_t *map = cog_alloc_array(ctx, ncode, sizeof *map, false, "label histogram", &st);
    if (!map || (st = alloc_list(ctx, l, m)) != COG_OK) {
        free(map);
        free(hist);
        return st;
    }
    int32_t k = 0;
    for (size_t c = 0; c < ncode; c++) {
        map[c] = hist[c] ? k : -1;
        if (hist[c]) {
            l->value[k] = value_of_code(g, (uint32_t)c);
            l->voxels[k] = hist[c];
            k++;
        }
    }
    free(hist);
    *remap = map;
    return COG_OK;
}

/* int32 values: the set of distinct values, then counting with a binary
 * search behind a last-value cache. */
static cog_status count_wide(cog_context *ctx, const cog_labelgrid *g, label_list *l)
{
    size_t n = cog_labelgrid_voxels(g);
    const int32_t *L = g->codes;
    cog_u64set set = {0};
    cog_status st = COG_OK;
    int32_t last = 0;
    bool have_last = false;
    for (size_t i = 0; i < n; i = run_end(L, i, n, 4)) {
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
    if ((st = alloc_list(ctx, l, m)) != COG_OK) {
        free(keys);
        return st;
    }
    for (size_t i = 0; i < m; i++)
        l->value[i] = unkey((uint32_t)keys[i]);
    free(keys);
    cog_index li = 0;
    for (size_t i = 0; i < n;) {
        if (l->value[li] != L[i])
            li = cog_sorted_find(l->value, l->n, L[i]);
        size_t j = run_end(L, i, n, 4);
        l->voxels[li] += (int64_t)(j - i);
        i = j;
    }
    return COG_OK;
}

/* Rewrites the codes in place as indices of w_to bytes: through remap
 * (narrow storage) or by looking the values up in l (int32 storage).
 * Writing never overtakes reading, as w_to <= the storage's width. */
static inline __attribute__((always_inline)) void narrow_w(cog_labelgrid *g, int w, int w_to,
                                                           const int32_t *remap, const label_list *l)
{
    size_t n = cog_labelgrid_voxels(g);
    uint32_t last = 0, code = 0;
    for (size_t i = 0; i < n; i++) {
        uint32_t c = load(g->codes, i, w);
        if (remap) {
            code = (uint32_t)remap[c];
        } else if (i == 0 || c != last) {
            last = c;
            code = (uint32_t)cog_sorted_find(l->value, l->n, (int32_t)c);
        }
        if (w_to == 1)
            ((uint8_t *)g->codes)[i] = (uint8_t)code;
        else
            ((uint16_t *)g->codes)[i] = (uint16_t)code;
    }
}

static void narrow(cog_labelgrid *g, const int32_t *remap, const label_list *l)
{
    int w_to = l->n <= 256 ? 1 : 2;
    if (g->code_bytes == 1)
        narrow_w(g, 1, 1, remap, l);
    else if (g->code_bytes == 2 && w_to == 1)
        narrow_w(g, 2, 1, remap, l);
    else if (g->code_bytes == 2)
        narrow_w(g, 2, 2, remap, l);
    else if (w_to == 1)
        narrow_w(g, 4, 1, NULL, l);
    else
        narrow_w(g, 4, 2, NULL, l);
    if (w_to < g->code_bytes) {
        /* Large blocks are mapped pages: shrinking returns the rest. */
        void *p = realloc(g->codes, cog_labelgrid_voxels(g) * (size_t)w_to);
        if (p)
            g->codes = p;
    }
    g->code_bytes = w_to;
    g->code_base = 0;
    g->indexed = 1;
}

/* Counts the labels present and narrows the storage to their indices
 * (int32 values stay for more than 65536 labels). */
static cog_status count_labels(cog_context *ctx, cog_labelgrid *g)
{
    label_list l = {0};
    int32_t *remap = NULL;
    cog_status st = g->code_bytes == 1   ? count_narrow_w(ctx, g, 1, &l, &remap)
                    : g->code_bytes == 2 ? count_narrow_w(ctx, g, 2, &l, &remap)
                                         : count_wide(ctx, g, &l);
    if (st != COG_OK)
        return st;
    if (l.n <= 65536)
        narrow(g, remap, &l);
    free(remap);
    free(g->label_value);
    free(g->label_voxels);
    g->label_value = l.value;
    g->label_voxels = l.voxels;
    g->nlabel = l.n;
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

/* Collects the pairs of distinct codes among the corners of every cell
 * (codes are ordered as their values, so sorted code pairs are sorted
 * value pairs). An axis with one voxel has no cells along it: corners
 * there coincide. */
static inline __attribute__((always_inline)) cog_status collect_pairs_w(cog_context *ctx,
                                                                        const cog_labelgrid *g, int w,
                                                                        cog_u64set *set)
{
    const void *L = g->codes;
    size_t nx = (size_t)g->nx, ny = (size_t)g->ny, nz = (size_t)g->nz;
    size_t dx = nx > 1, dy = ny > 1 ? nx : 0, dz = nz > 1 ? nx * ny : 0;
    size_t cx = nx > 1 ? nx - 1 : 1, cy = ny > 1 ? ny - 1 : 1, cz = nz > 1 ? nz - 1 : 1;
    uint64_t last_key = 0;
    bool have_last = false;
    for (size_t k = 0; k < cz; k++) {
        for (size_t j = 0; j < cy; j++) {
            size_t r0 = nx * (j + ny * k), r1 = r0 + dy, r2 = r0 + dz, r3 = r0 + dy + dz;
            for (size_t i = 0; i < cx; i++) {
                /* Uniform stretches (most of a label image) are passed a
                 * block of cells at a time: no difference along the four
                 * rows nor across them over the block's corners. */
                if (dx && (i & (FACE_BLOCK - 1)) == 0 && i + FACE_BLOCK < nx) {
                    uint32_t v0 = load(L, r0 + i, w), diff = 0;
                    for (int q = 0; q <= FACE_BLOCK; q++)
                        diff |= (load(L, r0 + i + q, w) ^ v0) | (load(L, r1 + i + q, w) ^ v0) |
                                (load(L, r2 + i + q, w) ^ v0) | (load(L, r3 + i + q, w) ^ v0);
                    if (!diff) {
                        i += FACE_BLOCK - 1;
                        continue;
                    }
                }
                uint32_t c[8] = {load(L, r0 + i, w), load(L, r0 + i + dx, w), load(L, r1 + i, w),
                                 load(L, r1 + i + dx, w), load(L, r2 + i, w), load(L, r2 + i + dx, w),
                                 load(L, r3 + i, w), load(L, r3 + i + dx, w)};
                uint32_t v = c[0];
                if (c[1] == v && c[2] == v && c[3] == v && c[4] == v && c[5] == v && c[6] == v &&
                    c[7] == v)
                    continue;
                uint32_t d[8];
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
                        /* int32 values are compared signed, codes unsigned. */
                        uint64_t x = w == 4 ? ukey((int32_t)d[a]) : d[a];
                        uint64_t y = w == 4 ? ukey((int32_t)d[b]) : d[b];
                        uint64_t key = x < y ? (x << 32) | y : (y << 32) | x;
                        if (have_last && key == last_key)
                            continue;
                        last_key = key;
                        have_last = true;
                        cog_status st = cog_u64set_insert(ctx, set, key, NULL);
                        if (st != COG_OK)
                            return st;
                    }
                }
            }
        }
    }
    return COG_OK;
}

static cog_status collect_faces(cog_context *ctx, cog_labelgrid *g)
{
    cog_u64set set = {0};
    cog_status st = g->code_bytes == 1   ? collect_pairs_w(ctx, g, 1, &set)
                    : g->code_bytes == 2 ? collect_pairs_w(ctx, g, 2, &set)
                                         : collect_pairs_w(ctx, g, 4, &set);
    if (st != COG_OK)
        goto done;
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
        uint32_t a = (uint32_t)(keys[f] >> 32), b = (uint32_t)keys[f];
        g->face_label[2 * f] = g->code_bytes == 4 ? unkey(a) : value_of_code(g, a);
        g->face_label[2 * f + 1] = g->code_bytes == 4 ? unkey(b) : value_of_code(g, b);
    }
    g->nface = (int32_t)set.count;
    free(keys);
done:
    cog_u64set_free(&set);
    return st;
}

cog_status cog_labelgrid_analyze(cog_context *ctx, cog_labelgrid *g)
{
    clear_faces(g);
    /* On failure the storage stays valid; the summary may lack faces. */
    cog_status st = count_labels(ctx, g);
    if (st == COG_OK && g->nlabel > 0 && g->label_value[0] == COG_LABEL_OUTSIDE) {
        /* The value names the domain boundary beyond a mesh facet
         * (label_beyond): as a label it would be mistaken for it. */
        size_t n = cog_labelgrid_voxels(g), at = 0;
        while (at < n && cog_labelgrid_get(g, at) != COG_LABEL_OUTSIDE)
            at++;
        size_t nx = (size_t)g->nx, ny = (size_t)g->ny;
        st = cog_fail(ctx, COG_ERR_FORMAT,
                      "label grid: expected labels above %d (that value marks the domain boundary beyond a "
                      "mesh facet), found it at voxel (%zu, %zu, %zu)",
                      (int)COG_LABEL_OUTSIDE, at % nx, at / nx % ny, at / (nx * ny));
    }
    if (st == COG_OK)
        st = collect_faces(ctx, g);
    return st;
}
