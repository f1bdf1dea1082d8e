/*
 * seg_nrrd.c: what 3D Slicer writes into a segmentation (.seg.nrrd,
 * .seg.nhdr) beyond the voxels: the segments' names, label values and
 * layers ("Segment0_Name:=liver", "Segment0_LabelValue:=1",
 * "Segment0_Layer:=0" key/value lines of the NRRD header), and the space
 * that names the world frame. Slicer keeps segments that overlap in
 * separate layers: the file is then 4D, a leading "list" axis of one label
 * map per layer. Such a file is read here without VTK (raw or gzip
 * samples) and combined into one label image; overlapping segments are
 * refused unless the caller asks to flatten them, as Slicer's own export
 * to a labelmap does (a later segment covers an earlier one).
 */
#include "io_private.h"
#include "util_private.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include <zlib.h>

void cog_nrrd_meta_free(cog_nrrd_meta *m)
{
    free(m->segment);
    m->segment = NULL;
    m->nsegment = 0;
}

enum { MAX_SEGMENTS = 65536, LINE = 8192 };

/* Reads one header line (without its end), keeping up to LINE - 1 bytes
 * of a longer one; false at the end of the file. */
static bool header_line(FILE *f, char *buf)
{
    int c;
    size_t n = 0;
    bool any = false;
    while ((c = fgetc(f)) != EOF) {
        any = true;
        if (c == '\n')
            break;
        if (n + 1 < LINE)
            buf[n++] = (char)c;
    }
    while (n && (buf[n - 1] == '\r' || buf[n - 1] == ' ' || buf[n - 1] == '\t'))
        n--;
    buf[n] = 0;
    return any;
}

typedef struct seg_fields {
    bool id, value, layer;
} seg_fields;

cog_status cog_nrrd_meta_read(cog_context *ctx, const char *path, cog_nrrd_meta *m)
{
    memset(m, 0, sizeof *m);
    FILE *f = fopen(path, "rb");
    if (!f)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open the file: %s", path, strerror(errno));
    char *line = malloc(LINE);
    if (!line) {
        fclose(f);
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: out of memory for its header", path);
    }
    size_t cap = 0, fcap = 0;
    seg_fields *have = NULL;
    int32_t nslot = 0;
    cog_status st = COG_OK;
    bool first = true;
    while (st == COG_OK && header_line(f, line)) {
        if (first && strncmp(line, "NRRD", 4) != 0)
            break; /* not NRRD: the volume reader says so */
        first = false;
        if (!line[0])
            break;
        if (strncmp(line, "space: ", 7) == 0) {
            snprintf(m->space, sizeof m->space, "%s", line + 7);
            continue;
        }
        char *eq = strstr(line, ":=");
        int idx;
        int used = 0;
        if (!eq || sscanf(line, "Segment%d_%n", &idx, &used) != 1 || used == 0 || idx < 0 || idx >= MAX_SEGMENTS)
            continue;
        *eq = 0;
        const char *key = line + used, *val = eq + 2;
        bool is_name = strcmp(key, "Name") == 0, is_value = strcmp(key, "LabelValue") == 0,
             is_layer = strcmp(key, "Layer") == 0, is_id = strcmp(key, "ID") == 0;
        if (!is_name && !is_value && !is_layer && !is_id)
            continue;
        if (idx >= nslot) {
            st = cog_grow(ctx, (void **)&m->segment, &cap, (size_t)idx + 1, sizeof *m->segment, "segment table");
            if (st == COG_OK)
                st = cog_grow(ctx, (void **)&have, &fcap, (size_t)idx + 1, sizeof *have, "segment table");
            if (st != COG_OK)
                break;
            for (int32_t i = nslot; i <= idx; i++) {
                m->segment[i] = (cog_nrrd_segment){.layer = i, .value = 1};
                have[i] = (seg_fields){false, false, false};
            }
            nslot = idx + 1;
        }
        cog_nrrd_segment *s = &m->segment[idx];
        if (is_id) {
            have[idx].id = true;
        } else if (is_name) {
            if (strlen(val) > COG_LABEL_NAME_MAX)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected a segment name of at most %d bytes in Segment%d_Name, "
                              "found %zu", path, COG_LABEL_NAME_MAX, idx, strlen(val));
            else
                snprintf(s->name, sizeof s->name, "%s", val);
        } else {
            char *end;
            errno = 0;
            long v = strtol(val, &end, 10);
            bool ok = end != val && *end == 0 && !errno && v >= (is_layer ? 0 : 1) && v <= (is_layer ? 65535 : INT32_MAX);
            if (!ok)
                st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %s in Segment%d_%s, found \"%.40s\"", path,
                              is_layer ? "a layer number from 0" : "a positive label value", idx, key, val);
            else if (is_layer)
                s->layer = (int32_t)v;
            else
                s->value = (int32_t)v;
        }
    }
    free(line);
    fclose(f);
    /* Segments are those numbered 0, 1, ... with an ID, as Slicer reads them. */
    int32_t n = 0;
    while (n < nslot && have[n].id)
        n++;
    free(have);
    m->nsegment = st == COG_OK ? n : 0;
    if (st != COG_OK)
        cog_nrrd_meta_free(m);
    return st;
}

/* ---- multi-layer segmentations --------------------------------------------- */

/* Reads the n bytes of samples of th into buf. */
static cog_status read_samples(cog_context *ctx, const char *path, const cog_text_header *th, void *buf, size_t n)
{
    int fd = open(th->data_path, O_RDONLY | O_CLOEXEC);
    if (fd < 0)
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot open its data file %s: %s", path, th->data_path, strerror(errno));
    off_t at = th->data_offset > 0 ? (off_t)th->data_offset : 0;
    if (lseek(fd, at, SEEK_SET) != at) {
        close(fd);
        return cog_fail(ctx, COG_ERR_IO, "%s: cannot reach its samples at byte %lld", path, (long long)at);
    }
    if (!th->compressed) {
        size_t got = 0;
        while (got < n) {
            ssize_t r = read(fd, (char *)buf + got, n - got < (1u << 30) ? n - got : (1u << 30));
            if (r <= 0)
                break;
            got += (size_t)r;
        }
        close(fd);
        if (got != n)
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %zu bytes of samples, found %zu (truncated file)", path,
                            n, got);
        return COG_OK;
    }
    gzFile z = gzdopen(fd, "rb");
    if (!z) {
        close(fd);
        return cog_fail(ctx, COG_ERR_NOMEM, "%s: cannot start decompressing its samples", path);
    }
    size_t got = 0;
    const char *why = NULL;
    while (got < n) {
        unsigned chunk = n - got < (1u << 30) ? (unsigned)(n - got) : (1u << 30);
        int r = gzread(z, (char *)buf + got, chunk);
        if (r < 0) {
            int code;
            why = gzerror(z, &code);
            break;
        }
        if (r == 0)
            break;
        got += (size_t)r;
    }
    cog_status st = COG_OK;
    if (why)
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected gzip-compressed samples, found corrupt data (%s)", path, why);
    else if (got != n)
        st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected %zu bytes of samples after decompression, found %zu "
                      "(truncated file)", path, n, got);
    gzclose(z);
    return st;
}

static int64_t sample_at(const void *p, cog_value_type t, size_t i)
{
    switch (t) {
    case COG_VALUE_U8: return ((const uint8_t *)p)[i];
    case COG_VALUE_I8: return ((const int8_t *)p)[i];
    case COG_VALUE_U16: return ((const uint16_t *)p)[i];
    case COG_VALUE_I16: return ((const int16_t *)p)[i];
    case COG_VALUE_U32: return ((const uint32_t *)p)[i];
    case COG_VALUE_I32: return ((const int32_t *)p)[i];
    default: break;
    }
    return 0;
}

typedef struct seg_key {
    int64_t layer, value;
    int32_t seg;
} seg_key;

static int key_cmp(const void *a, const void *b)
{
    const seg_key *p = a, *q = b;
    if (p->layer != q->layer)
        return p->layer < q->layer ? -1 : 1;
    if (p->value != q->value)
        return p->value < q->value ? -1 : 1;
    return 0;
}

static const char *seg_label(const cog_nrrd_meta *meta, int32_t s, char *buf, size_t n)
{
    if (meta->segment[s].name[0])
        snprintf(buf, n, "\"%s\"", meta->segment[s].name);
    else
        snprintf(buf, n, "Segment%d", (int)s);
    return buf;
}

cog_status cog_seg_layers_read(cog_context *ctx, const char *path, const cog_text_header *th, int64_t layers,
                               const cog_nrrd_meta *meta, const cog_read_options *opt, cog_labelgrid **out,
                               char *note, size_t note_size)
{
    *out = NULL;
    const cog_volume_header *h = &th->vol;
    if (th->ascii)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected raw or gzip samples in a multi-layer segmentation, found "
                        "ascii", path);
    if (h->type == COG_VALUE_F32 || h->type == COG_VALUE_F64)
        return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected integer label maps in a multi-layer segmentation, found "
                        "%s samples", path, cog_value_type_name(h->type));
    if (opt->nthreshold > 0)
        return cog_fail(ctx, COG_ERR_ARG, "%s: expected an intensity image for --threshold, found a 3D Slicer "
                        "segmentation (its values are labels already)", path);
    int32_t ns = meta->nsegment;
    cog_status st = COG_OK;
    seg_key *keys = cog_alloc_array(ctx, (size_t)ns, sizeof *keys, false, "segment table", &st);
    if (!keys)
        return st;
    bool distinct = true;
    for (int32_t s = 0; s < ns; s++) {
        if (meta->segment[s].layer >= layers) {
            free(keys);
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected Segment%d_Layer below the %lld layers of the file, "
                            "found %d", path, (int)s, (long long)layers, (int)meta->segment[s].layer);
        }
        keys[s] = (seg_key){meta->segment[s].layer, meta->segment[s].value, s};
        for (int32_t t = 0; t < s; t++)
            distinct &= meta->segment[t].value != meta->segment[s].value;
    }
    qsort(keys, (size_t)ns, sizeof *keys, key_cmp);
    for (int32_t s = 1; s < ns; s++)
        if (key_cmp(&keys[s - 1], &keys[s]) == 0) {
            int32_t a = keys[s - 1].seg, b = keys[s].seg;
            free(keys);
            return cog_fail(ctx, COG_ERR_FORMAT, "%s: expected one segment per label value and layer, found "
                            "Segment%d and Segment%d both value %d in layer %d", path, (int)(a < b ? a : b),
                            (int)(a < b ? b : a), (int)meta->segment[a].value, (int)meta->segment[a].layer);
        }
    size_t nvox = (size_t)h->n[0] * (size_t)h->n[1] * (size_t)h->n[2];
    size_t vsize = cog_value_size(h->type), bytes;
    if (!cog_mul_size(nvox * vsize, (size_t)layers, &bytes)) {
        free(keys);
        return cog_fail(ctx, COG_ERR_LIMIT, "%s: %lld layers of %zu voxels overflow the address space", path,
                        (long long)layers, nvox);
    }
    /* The label of each segment, and the smallest sample type holding them
     * for the combined image (the grid holds int32 anyway). */
    int32_t *seg_out = cog_alloc_array(ctx, (size_t)ns, sizeof *seg_out, false, "segment table", &st);
    if (!seg_out) {
        free(keys);
        return st;
    }
    int32_t maxout = 0;
    for (int32_t s = 0; s < ns; s++) {
        seg_out[s] = distinct ? meta->segment[s].value : s + 1;
        maxout = seg_out[s] > maxout ? seg_out[s] : maxout;
    }
    cog_value_type out_type = maxout <= 255 ? COG_VALUE_U8 : maxout <= 65535 ? COG_VALUE_U16 : COG_VALUE_I32;
    void *raw = cog_alloc_array(ctx, bytes, 1, false, "segmentation layers", &st);
    void *lab = raw ? cog_alloc_array(ctx, nvox, cog_value_size(out_type), false, "segmentation labels", &st) : NULL;
    if (lab)
        st = read_samples(ctx, path, th, raw, bytes);
    if (st == COG_OK && vsize > 1 && h->big_endian != cog_host_big_endian())
        cog_swap_bytes(raw, nvox * (size_t)layers, vsize);
    int64_t overlaps = 0;
    int32_t maxlabel = 0;
    /* The segment of the last value seen in each layer: label maps are
     * runs of a few values, so the search is rarely needed. */
    int64_t last_value[64];
    int32_t last_seg[64];
    for (int l = 0; l < 64; l++)
        last_value[l] = 0;
    for (size_t v = 0; v < nvox && st == COG_OK; v++) {
        int32_t chosen = -1;
        bool two = false;
        for (int64_t l = 0; l < layers; l++) {
            int64_t x = sample_at(raw, h->type, v * (size_t)layers + (size_t)l);
            if (x == 0)
                continue;
            int32_t seg;
            if (l < 64 && x == last_value[l]) {
                seg = last_seg[l];
            } else {
                seg_key want = {l, x, 0};
                const seg_key *k = bsearch(&want, keys, (size_t)ns, sizeof *keys, key_cmp);
                if (!k) {
                    size_t i = v % (size_t)h->n[0], j = v / (size_t)h->n[0] % (size_t)h->n[1],
                           kk = v / ((size_t)h->n[0] * (size_t)h->n[1]);
                    st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected label values of its segments, found %lld in "
                                  "layer %lld at voxel (%zu, %zu, %zu), which no SegmentN_LabelValue names", path,
                                  (long long)x, (long long)l, i, j, kk);
                    break;
                }
                seg = k->seg;
                if (l < 64) {
                    last_value[l] = x;
                    last_seg[l] = seg;
                }
            }
            if (chosen >= 0) {
                if (!opt->flatten_layers) {
                    char a[300], b[300];
                    int32_t first = chosen < seg ? chosen : seg, second = chosen < seg ? seg : chosen;
                    size_t i = v % (size_t)h->n[0], j = v / (size_t)h->n[0] % (size_t)h->n[1],
                           kk = v / ((size_t)h->n[0] * (size_t)h->n[1]);
                    st = cog_fail(ctx, COG_ERR_FORMAT, "%s: expected segments that do not overlap, found %s (layer %d) "
                                  "and %s (layer %d) both at voxel (%zu, %zu, %zu); --flatten-layers lets the later "
                                  "segment cover the earlier one, as 3D Slicer's export to a labelmap does", path,
                                  seg_label(meta, first, a, sizeof a), (int)meta->segment[first].layer,
                                  seg_label(meta, second, b, sizeof b), (int)meta->segment[second].layer, i, j, kk);
                    break;
                }
                two = true;
                if (seg < chosen)
                    continue;
            }
            chosen = seg;
        }
        overlaps += two;
        int32_t label = chosen < 0 ? 0 : seg_out[chosen];
        if (out_type == COG_VALUE_U8)
            ((uint8_t *)lab)[v] = (uint8_t)label;
        else if (out_type == COG_VALUE_U16)
            ((uint16_t *)lab)[v] = (uint16_t)label;
        else
            ((int32_t *)lab)[v] = label;
        if (label > maxlabel)
            maxlabel = label;
    }
    free(raw);
    free(keys);
    free(seg_out);
    if (st == COG_OK) {
        cog_volume_header flat = *h;
        flat.type = out_type;
        flat.slope = 1;
        flat.inter = 0;
        cog_read_options plain = *opt;
        plain.nthreshold = 0;
        st = cog_volume_to_grid(ctx, path, &flat, lab, &plain, out);
    }
    free(lab);
    if (st != COG_OK)
        return st;
    (*out)->type = maxlabel <= 255 ? COG_SAMPLE_U8 : maxlabel <= 65535 ? COG_SAMPLE_U16 : COG_SAMPLE_I32;
    int k = snprintf(note, note_size, "%lld layers of %d segments combined into one label image", (long long)layers,
                     (int)ns);
    if (!distinct && k >= 0 && (size_t)k < note_size)
        k += snprintf(note + k, note_size - (size_t)k, "; their label values repeat across layers, so segment N "
                      "(in file order, from 0) is label N+1");
    if (overlaps > 0 && k >= 0 && (size_t)k < note_size)
        snprintf(note + k, note_size - (size_t)k, "; %lld voxels in two segments went to the later one "
                 "(--flatten-layers)", (long long)overlaps);
    return COG_OK;
}
