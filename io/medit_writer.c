/*
 * medit_writer.c: Medit .mesh files (ASCII, MeshVersionFormatted 2, as
 * read by Medit, MMG, Gmsh and meshio): vertices, the volume cells with
 * their label as reference and the boundary facets with face id + 1 as
 * reference (0 is the format's "no reference"). The format has no names;
 * the world frame is a '#' comment line.
 */
#include "mesh_write_private.h"

static void write_simplices(cog_out *o, const char *keyword, const cog_index *v, int k, cog_index n,
                            const int32_t *ref, int32_t ref_offset)
{
    cog_out_str(o, keyword);
    cog_out_char(o, '\n');
    cog_out_int(o, n);
    cog_out_char(o, '\n');
    for (cog_index e = 0; e < n; e++) {
        for (int i = 0; i < k; i++) {
            cog_out_int(o, (int64_t)v[(size_t)k * e + i] + 1);
            cog_out_char(o, ' ');
        }
        cog_out_int(o, (int64_t)ref[e] + ref_offset);
        cog_out_char(o, '\n');
    }
}

cog_status cog_medit_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt)
{
    int dim = m->dim;
    /* The dimension on its own line: Gmsh's reader takes it from there. */
    cog_out_printf(o, "MeshVersionFormatted 2\nDimension\n%d\n", dim);
    char frame[512];
    cog_frame_line(opt, frame, sizeof frame);
    if (frame[0])
        cog_out_printf(o, "# %s\n", frame);
    cog_out_printf(o, "Vertices\n%lld\n", (long long)m->nvertex);
    for (cog_index v = 0; v < m->nvertex; v++) {
        for (int d = 0; d < dim; d++) {
            cog_out_double(o, m->xyz[3 * (size_t)v + d]);
            cog_out_char(o, ' ');
        }
        cog_out_str(o, "0\n");
    }
    if (dim == 3) {
        write_simplices(o, "Tetrahedra", m->cells, 4, m->ncell, m->cell_label, 0);
        write_simplices(o, "Triangles", m->facets, 3, m->nfacet, m->facet_face, 1);
    } else {
        write_simplices(o, "Triangles", m->cells, 3, m->ncell, m->cell_label, 0);
        write_simplices(o, "Edges", m->facets, 2, m->nfacet, m->facet_face, 1);
    }
    cog_out_str(o, "End\n");
    return COG_OK;
}
