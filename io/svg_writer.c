/*
 * svg_writer.c: SVG pictures of 2D meshes (geological profiles, sections)
 * in the mesh's own coordinates. SVG's y axis points down like image rows,
 * so drawing y as it is shows the mesh the way the input image looks
 * (pixel row j at y = origin + j * spacing). Triangles are grouped and
 * filled per label; boundary segments are one path per face id.
 */
#include "mesh_write_private.h"

#include "util_private.h"

#include <float.h>
#include <math.h>
#include <stdlib.h>

uint32_t cog_label_colour(int32_t label)
{
    /* Hue spaced by the golden ratio over the label value: neighbouring
     * labels get clearly different colours, and a label always the same. */
    uint32_t h = (uint32_t)label * 2654435769u;
    double hue = (double)h / 4294967296.0 * 6.0, s = 0.55, v = 0.92;
    int sector = (int)hue;
    double fr = hue - sector;
    double p = v * (1 - s), q = v * (1 - s * fr), t = v * (1 - s * (1 - fr));
    double rgb[3];
    switch (sector % 6) {
    case 0: rgb[0] = v; rgb[1] = t; rgb[2] = p; break;
    case 1: rgb[0] = q; rgb[1] = v; rgb[2] = p; break;
    case 2: rgb[0] = p; rgb[1] = v; rgb[2] = t; break;
    case 3: rgb[0] = p; rgb[1] = q; rgb[2] = v; break;
    case 4: rgb[0] = t; rgb[1] = p; rgb[2] = v; break;
    default: rgb[0] = v; rgb[1] = p; rgb[2] = q; break;
    }
    uint32_t c = 0;
    for (int i = 0; i < 3; i++)
        c = c << 8 | (uint32_t)lround(rgb[i] * 255.0);
    return c;
}

static uint32_t colour_of(int32_t label, const cog_palette *pal)
{
    if (pal)
        for (int32_t i = 0; i < pal->n; i++)
            if (pal->entry[i].label == label)
                return (uint32_t)pal->entry[i].rgb[0] << 16 | (uint32_t)pal->entry[i].rgb[1] << 8 |
                       pal->entry[i].rgb[2];
    return cog_label_colour(label);
}

/* Text with XML's five special characters escaped. */
static void xml_text(cog_out *o, const char *s)
{
    for (; *s; s++) {
        switch (*s) {
        case '&': cog_out_str(o, "&amp;"); break;
        case '<': cog_out_str(o, "&lt;"); break;
        case '>': cog_out_str(o, "&gt;"); break;
        case '"': cog_out_str(o, "&quot;"); break;
        case '\'': cog_out_str(o, "&apos;"); break;
        default: cog_out_char(o, *s); break;
        }
    }
}

static void write_xy(cog_out *o, const double *x, char sep)
{
    cog_out_double(o, x[0]);
    cog_out_char(o, sep);
    cog_out_double(o, x[1]);
}

cog_status cog_svg_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt)
{
    const cog_palette *pal = opt ? opt->palette : NULL;
    int edges = opt ? opt->svg_cell_edges : 0;
    double lo[2] = {DBL_MAX, DBL_MAX}, hi[2] = {-DBL_MAX, -DBL_MAX};
    for (cog_index v = 0; v < m->nvertex; v++)
        for (int d = 0; d < 2; d++) {
            lo[d] = fmin(lo[d], m->xyz[3 * (size_t)v + d]);
            hi[d] = fmax(hi[d], m->xyz[3 * (size_t)v + d]);
        }
    if (m->nvertex == 0)
        lo[0] = lo[1] = hi[0] = hi[1] = 0;
    double w = hi[0] - lo[0], h = hi[1] - lo[1], ext = fmax(w, h);
    if (!(ext > 0))
        ext = w = h = 1;
    /* A margin of one boundary stroke, so boundary lines on the box show whole. */
    double line = ext * 2e-3, seam = ext * 5e-4, margin = line;
    double px = 1000.0 / ext;
    cog_out_str(o, "<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    cog_out_printf(o, "<svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"%.0f\" height=\"%.0f\" "
                   "viewBox=\"", ceil((w + 2 * margin) * px), ceil((h + 2 * margin) * px));
    double origin[2] = {lo[0] - margin, lo[1] - margin}, size[2] = {w + 2 * margin, h + 2 * margin};
    write_xy(o, origin, ' ');
    cog_out_char(o, ' ');
    write_xy(o, size, ' ');
    cog_out_str(o, "\">\n");
    cog_out_printf(o, "<!-- cogmesh 2D mesh: %lld vertices, %lld triangles, %lld boundary segments; y downward "
                   "as in the image -->\n", (long long)m->nvertex, (long long)m->ncell, (long long)m->nfacet);
    char frame[512];
    cog_frame_line(opt, frame, sizeof frame);
    if (frame[0]) {
        cog_out_str(o, "<!-- ");
        xml_text(o, frame);
        cog_out_str(o, " -->\n");
    }
    cog_group_names names;
    cog_status st = cog_group_names_build(o->ctx, m, opt, COG_NAMES_GMSH, &names);
    if (st != COG_OK)
        return st;

    /* Cells grouped by label: counting sort by label index. */
    int64_t *start = cog_alloc_array(o->ctx, (size_t)m->nlabel + 1, sizeof *start, true, "svg writer groups",
                                     &st);
    cog_index *order = start ? cog_alloc_array(o->ctx, (size_t)m->ncell, sizeof *order, false,
                                               "svg writer groups", &st) : NULL;
    if (!order) {
        free(start);
        cog_group_names_free(&names);
        return st;
    }
    for (cog_index c = 0; c < m->ncell; c++)
        start[cog_mesh_label_index(m, m->cell_label[c]) + 1]++;
    for (int32_t i = 0; i < m->nlabel; i++)
        start[i + 1] += start[i];
    for (cog_index c = 0; c < m->ncell; c++)
        order[start[cog_mesh_label_index(m, m->cell_label[c])]++] = c;
    for (int32_t i = m->nlabel; i > 0; i--)
        start[i] = start[i - 1];
    start[0] = 0;

    char name[128];
    cog_out_str(o, "<g id=\"cells\" stroke-linejoin=\"round\">\n");
    for (int32_t i = 0; i < m->nlabel; i++) {
        if (start[i + 1] == start[i])
            continue;
        uint32_t c = colour_of(m->label_value[i], pal);
        cog_label_name(m->label_value[i], 0, name, sizeof name);
        /* A stroke of the fill colour closes the hairline seams that
         * anti-aliasing leaves between triangles; grey shows the cells. */
        cog_out_printf(o, "<g id=\"%s\" fill=\"#%06x\" stroke=\"#%06x\" stroke-width=\"", name, (unsigned)c,
                       edges ? 0x808080u : (unsigned)c);
        cog_out_double(o, seam);
        cog_out_str(o, "\">\n");
        if (names.any_named) {
            /* The label's name where viewers show one (tooltips, Inkscape). */
            cog_out_str(o, "<title>");
            xml_text(o, names.label[i]);
            cog_out_str(o, "</title>\n");
        }
        for (int64_t r = start[i]; r < start[i + 1]; r++) {
            const cog_index *v = m->cells + 3 * (size_t)order[r];
            cog_out_str(o, "<polygon points=\"");
            for (int k = 0; k < 3; k++) {
                if (k)
                    cog_out_char(o, ' ');
                write_xy(o, m->xyz + 3 * (size_t)v[k], ',');
            }
            cog_out_str(o, "\"/>\n");
        }
        cog_out_str(o, "</g>\n");
    }
    cog_out_str(o, "</g>\n");
    free(order);
    free(start);

    /* Boundary segments, one path per face id. */
    cog_out_str(o, "<g id=\"boundaries\" fill=\"none\" stroke=\"#000000\" stroke-linecap=\"round\" "
                   "stroke-width=\"");
    cog_out_double(o, line);
    cog_out_str(o, "\">\n");
    int32_t nid = m->nface + m->nlabel;
    start = cog_alloc_array(o->ctx, (size_t)nid + 1, sizeof *start, true, "svg writer faces", &st);
    order = start ? cog_alloc_array(o->ctx, (size_t)m->nfacet, sizeof *order, false, "svg writer faces", &st)
                  : NULL;
    if (!order) {
        free(start);
        cog_group_names_free(&names);
        return st;
    }
    for (cog_index f = 0; f < m->nfacet; f++)
        start[m->facet_face[f] + 1]++;
    for (int32_t id = 0; id < nid; id++)
        start[id + 1] += start[id];
    for (cog_index f = 0; f < m->nfacet; f++)
        order[start[m->facet_face[f]]++] = f;
    for (int32_t id = nid; id > 0; id--)
        start[id] = start[id - 1];
    start[0] = 0;
    for (int32_t id = 0; id < nid; id++) {
        if (start[id + 1] == start[id])
            continue;
        cog_face_name(m, id, 0, name, sizeof name);
        cog_out_printf(o, "<path id=\"%s\" ", name);
        if (names.any_named) {
            cog_out_str(o, "data-name=\"");
            xml_text(o, names.face[id]);
            cog_out_str(o, "\" ");
        }
        cog_out_str(o, "d=\"");
        for (int64_t r = start[id]; r < start[id + 1]; r++) {
            const cog_index *v = m->facets + 2 * (size_t)order[r];
            cog_out_str(o, r == start[id] ? "M" : " M");
            write_xy(o, m->xyz + 3 * (size_t)v[0], ' ');
            cog_out_str(o, " L");
            write_xy(o, m->xyz + 3 * (size_t)v[1], ' ');
        }
        cog_out_str(o, "\"/>\n");
    }
    free(order);
    free(start);
    cog_group_names_free(&names);
    cog_out_str(o, "</g>\n</svg>\n");
    return COG_OK;
}
