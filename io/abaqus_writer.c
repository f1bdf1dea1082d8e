/*
 * abaqus_writer.c: Abaqus input files (.inp, also read by CalculiX and
 * most FE pre-processors). Each label's cells are one *ELEMENT block with
 * ELSET=LABEL_<L>; each face id becomes an element-based *SURFACE on the
 * cells of its inside label, through one element set per element face
 * number. The face numbers are those of the Abaqus element library
 * ("Three-dimensional solid element library" and "Two-dimensional solid
 * element library", face identification tables): C3D4 face 1 = nodes
 * 1-2-3, face 2 = 1-4-2, face 3 = 2-4-3, face 4 = 3-4-1; CPS3 face 1 = 1-2,
 * face 2 = 2-3, face 3 = 3-1. A face is known by the node it omits.
 */
#include "mesh_write_private.h"

#include "util_private.h"

#include <stdlib.h>
#include <string.h>

/* Abaqus face number (1-based) of the face that omits local node j. */
static const int tet_face_without[4] = {3, 4, 2, 1};
static const int tri_face_without[3] = {2, 3, 1};

/* For each facet, the cell of its inside label beside it and the face
 * number of the facet in that cell; through the cells around each vertex. */
static cog_status facet_cells(cog_out *o, const cog_mesh *m, cog_index *cell, int8_t *face)
{
    cog_status st;
    int K = m->dim + 1, F = m->dim;
    size_t nv = (size_t)m->nvertex;
    int64_t *start = cog_alloc_array(o->ctx, nv + 1, sizeof *start, true, "inp writer vertex cells", &st);
    if (!start)
        return st;
    size_t nref = (size_t)K * (size_t)m->ncell;
    cog_index *ring = cog_alloc_array(o->ctx, nref, sizeof *ring, false, "inp writer vertex cells", &st);
    if (!ring) {
        free(start);
        return st;
    }
    for (size_t i = 0; i < nref; i++)
        start[m->cells[i] + 1]++;
    for (size_t v = 0; v < nv; v++)
        start[v + 1] += start[v];
    for (cog_index c = 0; c < m->ncell; c++)
        for (int k = 0; k < K; k++) {
            cog_index v = m->cells[(size_t)K * c + k];
            ring[start[v]++] = c;
        }
    for (size_t v = nv; v > 0; v--)
        start[v] = start[v - 1];
    start[0] = 0;

    st = COG_OK;
    for (cog_index f = 0; f < m->nfacet && st == COG_OK; f++) {
        const cog_index *fv = m->facets + (size_t)F * f;
        int32_t inside = m->facet_labels[2 * (size_t)f];
        cell[f] = COG_NONE;
        for (int64_t r = start[fv[0]]; r < start[fv[0] + 1]; r++) {
            cog_index c = ring[r];
            if (m->cell_label[c] != inside)
                continue;
            const cog_index *cv = m->cells + (size_t)K * c;
            int found = 0, missing = -1;
            for (int k = 0; k < K; k++) {
                int in = 0;
                for (int i = 0; i < F; i++)
                    in |= cv[k] == fv[i];
                if (in)
                    found++;
                else
                    missing = k;
            }
            if (found == F) {
                cell[f] = c;
                face[f] = (int8_t)(m->dim == 3 ? tet_face_without[missing] : tri_face_without[missing]);
                break;
            }
        }
        if (cell[f] == COG_NONE)
            st = cog_fail(o->ctx, COG_ERR_ARG, "cannot write %s: facet %lld (face id %lld) has no cell of its "
                          "inside label %lld beside it", o->path, (long long)f, (long long)m->facet_face[f],
                          (long long)inside);
    }
    free(ring);
    free(start);
    return st;
}

/* Up to 16 numbers a data line (the Abaqus limit for set definitions). */
static void write_id_list(cog_out *o, const cog_index *ids, int64_t n, int64_t offset)
{
    for (int64_t i = 0; i < n; i++) {
        cog_out_int(o, (int64_t)ids[i] + offset);
        cog_out_str(o, (i % 16 == 15 || i == n - 1) ? "\n" : ", ");
    }
}

cog_status cog_abaqus_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt)
{
    int K = m->dim + 1, nfaces = K;
    cog_group_names names;
    cog_status st = cog_group_names_build(o->ctx, m, opt, COG_NAMES_ABAQUS, &names);
    if (st != COG_OK)
        return st;
    size_t nf = (size_t)m->nfacet;
    cog_index *cell = cog_alloc_array(o->ctx, nf, sizeof *cell, false, "inp writer facet cells", &st);
    int8_t *face = cell ? cog_alloc_array(o->ctx, nf, sizeof *face, false, "inp writer facet cells", &st) : NULL;
    /* Facets grouped by (face id, face number), then cells grouped by label. */
    size_t nkey = ((size_t)m->nface + (size_t)m->nlabel) * (size_t)nfaces;
    int64_t *start = face ? cog_alloc_array(o->ctx, nkey + 1, sizeof *start, true, "inp writer sets", &st) : NULL;
    cog_index *order = start ? cog_alloc_array(o->ctx, nf, sizeof *order, false, "inp writer sets", &st) : NULL;
    int64_t *lstart = order ? cog_alloc_array(o->ctx, (size_t)m->nlabel + 1, sizeof *lstart, true,
                                              "inp writer label sets", &st) : NULL;
    cog_index *lorder = lstart ? cog_alloc_array(o->ctx, (size_t)m->ncell, sizeof *lorder, false,
                                                 "inp writer label sets", &st) : NULL;
    if (!lorder)
        goto done;
    st = facet_cells(o, m, cell, face);
    if (st != COG_OK)
        goto done;
    for (size_t f = 0; f < nf; f++)
        start[(size_t)m->facet_face[f] * (size_t)nfaces + (size_t)(face[f] - 1) + 1]++;
    for (size_t k = 0; k < nkey; k++)
        start[k + 1] += start[k];
    for (size_t f = 0; f < nf; f++)
        order[start[(size_t)m->facet_face[f] * (size_t)nfaces + (size_t)(face[f] - 1)]++] = cell[f];
    for (size_t k = nkey; k > 0; k--)
        start[k] = start[k - 1];
    start[0] = 0;
    for (cog_index c = 0; c < m->ncell; c++)
        lstart[cog_mesh_label_index(m, m->cell_label[c]) + 1]++;
    for (int32_t i = 0; i < m->nlabel; i++)
        lstart[i + 1] += lstart[i];
    for (cog_index c = 0; c < m->ncell; c++)
        lorder[lstart[cog_mesh_label_index(m, m->cell_label[c])]++] = c;
    for (int32_t i = m->nlabel; i > 0; i--)
        lstart[i] = lstart[i - 1];
    lstart[0] = 0;

    cog_out_str(o, "*HEADING\n");
    if (names.any_named)
        cog_out_printf(o, "cogmesh %s mesh: %lld nodes, %lld elements; element sets named after the labels, "
                       "surfaces A__B between labels and A__BOX on the domain box\n", COG_VERSION_STRING,
                       (long long)m->nvertex, (long long)m->ncell);
    else
        cog_out_printf(o, "cogmesh %s mesh: %lld nodes, %lld elements; element sets LABEL_<label>, surfaces "
                       "FACE_<a>_<b> and BOUNDARY_<label>\n", COG_VERSION_STRING, (long long)m->nvertex,
                       (long long)m->ncell);
    cog_out_str(o, "** Negative labels are written M<n>. Surfaces lie on the cells of the first label.\n");
    for (int32_t i = 0; i < m->nlabel && names.any_named; i++)
        cog_out_printf(o, "** label %lld: %s\n", (long long)m->label_value[i], names.label[i]);
    char frame[512];
    cog_frame_line(opt, frame, sizeof frame);
    if (frame[0])
        cog_out_printf(o, "** %s\n", frame);
    cog_out_str(o, "*NODE\n");
    for (cog_index v = 0; v < m->nvertex; v++) {
        cog_out_int(o, (int64_t)v + 1);
        for (int d = 0; d < m->dim; d++) {
            cog_out_str(o, ", ");
            cog_out_double(o, m->xyz[3 * (size_t)v + d]);
        }
        cog_out_char(o, '\n');
    }
    for (int32_t i = 0; i < m->nlabel; i++) {
        if (lstart[i + 1] == lstart[i])
            continue;
        const char *name = names.label[i];
        cog_out_printf(o, "*ELEMENT, TYPE=%s, ELSET=%s\n", m->dim == 3 ? "C3D4" : "CPS3", name);
        for (int64_t r = lstart[i]; r < lstart[i + 1]; r++) {
            cog_index c = lorder[r];
            cog_out_int(o, (int64_t)c + 1);
            for (int k = 0; k < K; k++) {
                cog_out_str(o, ", ");
                cog_out_int(o, (int64_t)m->cells[(size_t)K * c + k] + 1);
            }
            cog_out_char(o, '\n');
        }
    }
    for (int32_t id = 0; id < m->nface + m->nlabel; id++) {
        size_t base = (size_t)id * (size_t)nfaces;
        if (start[base + (size_t)nfaces] == start[base])
            continue;
        const char *name = names.face[id];
        for (int k = 0; k < nfaces; k++) {
            int64_t a = start[base + (size_t)k], b = start[base + (size_t)k + 1];
            if (a == b)
                continue;
            cog_out_printf(o, "*ELSET, ELSET=%s_S%d\n", name, k + 1);
            write_id_list(o, order + a, b - a, 1);
        }
        cog_out_printf(o, "*SURFACE, NAME=%s, TYPE=ELEMENT\n", name);
        for (int k = 0; k < nfaces; k++)
            if (start[base + (size_t)k + 1] > start[base + (size_t)k])
                cog_out_printf(o, "%s_S%d, S%d\n", name, k + 1, k + 1);
    }
done:
    cog_group_names_free(&names);
    free(lorder);
    free(lstart);
    free(order);
    free(start);
    free(face);
    free(cell);
    return st;
}
