/*
 * surface_writer.c: the interface and boundary surfaces of a 3D mesh (its
 * boundary facets) as ASCII STL (one solid per face id), ASCII PLY (face
 * id and both labels as face properties) and Wavefront OBJ (one group per
 * face id), for viewers, CAD and surface tools. Facets keep the mesh's
 * orientation: counter-clockwise seen from the beyond side, so normals
 * point from facet_labels[2f] to facet_labels[2f+1].
 */
#include "mesh_write_private.h"

#include "util_private.h"

#include <math.h>
#include <stdlib.h>

/* Facets grouped by face id (stable): order[start[id] .. start[id+1]). */
static cog_status by_face(cog_out *o, const cog_mesh *m, int64_t **start_out, cog_index **order_out)
{
    cog_status st;
    size_t nid = (size_t)m->nface + (size_t)m->nlabel;
    int64_t *start = cog_alloc_array(o->ctx, nid + 1, sizeof *start, true, "surface writer groups", &st);
    if (!start)
        return st;
    cog_index *order = cog_alloc_array(o->ctx, (size_t)m->nfacet, sizeof *order, false, "surface writer groups",
                                       &st);
    if (!order) {
        free(start);
        return st;
    }
    for (cog_index f = 0; f < m->nfacet; f++)
        start[m->facet_face[f] + 1]++;
    for (size_t i = 0; i < nid; i++)
        start[i + 1] += start[i];
    for (cog_index f = 0; f < m->nfacet; f++)
        order[start[m->facet_face[f]]++] = f;
    for (size_t i = nid; i > 0; i--)
        start[i] = start[i - 1];
    start[0] = 0;
    *start_out = start;
    *order_out = order;
    return COG_OK;
}

/* New numbers (0-based, ascending in mesh order) of the vertices that
 * facets use, -1 for the others; returns their count in *n. */
static cog_status used_vertices(cog_out *o, const cog_mesh *m, cog_index **map_out, cog_index *n)
{
    cog_status st;
    cog_index *map = cog_alloc_array(o->ctx, (size_t)m->nvertex, sizeof *map, false, "surface writer vertices",
                                     &st);
    if (!map)
        return st;
    for (cog_index v = 0; v < m->nvertex; v++)
        map[v] = -1;
    for (size_t i = 0; i < 3 * (size_t)m->nfacet; i++)
        map[m->facets[i]] = 0;
    cog_index k = 0;
    for (cog_index v = 0; v < m->nvertex; v++)
        if (map[v] == 0)
            map[v] = k++;
    *map_out = map;
    *n = k;
    return COG_OK;
}

static void write_xyz(cog_out *o, const double *x)
{
    cog_out_double(o, x[0]);
    cog_out_char(o, ' ');
    cog_out_double(o, x[1]);
    cog_out_char(o, ' ');
    cog_out_double(o, x[2]);
}

cog_status cog_stl_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt)
{
    int64_t *start;
    cog_index *order;
    cog_group_names names;
    cog_status st = cog_group_names_build(o->ctx, m, opt, COG_NAMES_GMSH, &names);
    if (st != COG_OK)
        return st;
    st = by_face(o, m, &start, &order);
    if (st != COG_OK) {
        cog_group_names_free(&names);
        return st;
    }
    for (int32_t id = 0; id < m->nface + m->nlabel; id++) {
        if (start[id + 1] == start[id])
            continue;
        const char *name = names.face[id];
        cog_out_printf(o, "solid %s\n", name);
        for (int64_t r = start[id]; r < start[id + 1]; r++) {
            const cog_index *v = m->facets + 3 * (size_t)order[r];
            const double *a = m->xyz + 3 * (size_t)v[0], *b = m->xyz + 3 * (size_t)v[1],
                         *c = m->xyz + 3 * (size_t)v[2];
            double u[3] = {b[0] - a[0], b[1] - a[1], b[2] - a[2]};
            double w[3] = {c[0] - a[0], c[1] - a[1], c[2] - a[2]};
            double nrm[3] = {u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]};
            double len = sqrt(nrm[0] * nrm[0] + nrm[1] * nrm[1] + nrm[2] * nrm[2]);
            for (int d = 0; d < 3; d++)
                nrm[d] = len > 0 ? nrm[d] / len : 0.0;
            cog_out_str(o, "  facet normal ");
            write_xyz(o, nrm);
            cog_out_str(o, "\n    outer loop\n");
            for (int k = 0; k < 3; k++) {
                cog_out_str(o, "      vertex ");
                write_xyz(o, m->xyz + 3 * (size_t)v[k]);
                cog_out_char(o, '\n');
            }
            cog_out_str(o, "    endloop\n  endfacet\n");
        }
        cog_out_printf(o, "endsolid %s\n", name);
    }
    free(order);
    free(start);
    cog_group_names_free(&names);
    return COG_OK;
}

cog_status cog_ply_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt)
{
    cog_index *map, nv;
    cog_status st = used_vertices(o, m, &map, &nv);
    if (st != COG_OK)
        return st;
    cog_out_str(o, "ply\nformat ascii 1.0\n");
    cog_out_str(o, "comment cogmesh interface surfaces: face = face id (label pairs, then the domain boundary "
                   "per label), label_beyond -2147483648 = outside the domain\n");
    char frame[512];
    cog_frame_line(opt, frame, sizeof frame);
    if (frame[0])
        cog_out_printf(o, "comment %s\n", frame);
    if (opt && opt->names) {
        cog_group_names names;
        st = cog_group_names_build(o->ctx, m, opt, COG_NAMES_GMSH, &names);
        if (st != COG_OK) {
            free(map);
            return st;
        }
        for (int32_t i = 0; i < names.nvalue && names.any_named; i++)
            cog_out_printf(o, "comment label %lld %s\n", (long long)names.value[i], names.value_name[i]);
        cog_group_names_free(&names);
    }
    cog_out_printf(o, "element vertex %lld\nproperty double x\nproperty double y\nproperty double z\n",
                   (long long)nv);
    cog_out_printf(o, "element face %lld\nproperty list uchar int vertex_indices\nproperty int face\n"
                   "property int label_inside\nproperty int label_beyond\nend_header\n", (long long)m->nfacet);
    for (cog_index v = 0; v < m->nvertex; v++) {
        if (map[v] < 0)
            continue;
        write_xyz(o, m->xyz + 3 * (size_t)v);
        cog_out_char(o, '\n');
    }
    for (cog_index f = 0; f < m->nfacet; f++) {
        cog_out_char(o, '3');
        for (int k = 0; k < 3; k++) {
            cog_out_char(o, ' ');
            cog_out_int(o, map[m->facets[3 * (size_t)f + k]]);
        }
        cog_out_char(o, ' ');
        cog_out_int(o, m->facet_face[f]);
        cog_out_char(o, ' ');
        cog_out_int(o, m->facet_labels[2 * (size_t)f]);
        cog_out_char(o, ' ');
        cog_out_int(o, m->facet_labels[2 * (size_t)f + 1]);
        cog_out_char(o, '\n');
    }
    free(map);
    return COG_OK;
}

cog_status cog_obj_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt)
{
    cog_index *map, nv;
    cog_status st = used_vertices(o, m, &map, &nv);
    if (st != COG_OK)
        return st;
    int64_t *start;
    cog_index *order;
    st = by_face(o, m, &start, &order);
    if (st != COG_OK) {
        free(map);
        return st;
    }
    cog_group_names names;
    st = cog_group_names_build(o->ctx, m, opt, COG_NAMES_GMSH, &names);
    if (st != COG_OK) {
        free(order);
        free(start);
        free(map);
        return st;
    }
    cog_out_printf(o, "# cogmesh interface surfaces: %lld vertices, %lld triangles, one group per face id\n",
                   (long long)nv, (long long)m->nfacet);
    char frame[512];
    cog_frame_line(opt, frame, sizeof frame);
    if (frame[0])
        cog_out_printf(o, "# %s\n", frame);
    for (cog_index v = 0; v < m->nvertex; v++) {
        if (map[v] < 0)
            continue;
        cog_out_str(o, "v ");
        write_xyz(o, m->xyz + 3 * (size_t)v);
        cog_out_char(o, '\n');
    }
    for (int32_t id = 0; id < m->nface + m->nlabel; id++) {
        if (start[id + 1] == start[id])
            continue;
        cog_out_str(o, "g ");
        cog_out_str(o, names.face[id]);
        cog_out_char(o, '\n');
        for (int64_t r = start[id]; r < start[id + 1]; r++) {
            cog_out_char(o, 'f');
            for (int k = 0; k < 3; k++) {
                cog_out_char(o, ' ');
                cog_out_int(o, (int64_t)map[m->facets[3 * (size_t)order[r] + k]] + 1);
            }
            cog_out_char(o, '\n');
        }
    }
    free(order);
    free(start);
    free(map);
    cog_group_names_free(&names);
    return COG_OK;
}
