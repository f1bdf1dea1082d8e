/*
 * msh_writer.c: Gmsh MSH files, ASCII 4.1 and 2.2 (the "MSH file format"
 * chapter of the Gmsh reference manual). Volume cells and boundary facets
 * are elements; each label and each face id is one physical group with a
 * name, and one elementary entity of the same tag, so that Gmsh, meshio
 * and solvers reading physical groups see the labels and face ids. The tag
 * mapping is documented at cog_write_msh in mesh_write.h.
 */
#include "mesh_write_private.h"

#include "util_private.h"

#include <float.h>
#include <stdlib.h>
#include <string.h>

typedef struct groups {
    int32_t nid;           /* label groups nlabel, then face ids nface + nlabel */
    int64_t *count;        /* [nid] elements per group */
    int64_t *start;        /* [nid + 1] offsets into order */
    cog_index *order;      /* cells by label index, then facets by face id (facets offset by ncell) */
    int32_t *tag;          /* [nid] physical = entity tag */
    double *box;           /* [6 * nid] bounding boxes */
} groups;

static void groups_free(groups *g)
{
    free(g->count);
    free(g->start);
    free(g->order);
    free(g->tag);
    free(g->box);
}

static void grow_box(double *b, const double *x)
{
    for (int d = 0; d < 3; d++) {
        if (x[d] < b[d])
            b[d] = x[d];
        if (x[d] > b[3 + d])
            b[3 + d] = x[d];
    }
}

static cog_status groups_build(cog_out *o, const cog_mesh *m, groups *g)
{
    memset(g, 0, sizeof *g);
    cog_status st;
    int32_t nl = m->nlabel;
    g->nid = nl + m->nface + m->nlabel;
    size_t nid = (size_t)g->nid, n = (size_t)m->ncell + (size_t)m->nfacet;
    g->count = cog_alloc_array(o->ctx, nid, sizeof *g->count, true, "msh writer groups", &st);
    if (!g->count)
        return st;
    g->start = cog_alloc_array(o->ctx, nid + 1, sizeof *g->start, true, "msh writer groups", &st);
    if (!g->start)
        return st;
    g->tag = cog_alloc_array(o->ctx, nid, sizeof *g->tag, false, "msh writer groups", &st);
    if (!g->tag)
        return st;
    g->box = cog_alloc_array(o->ctx, nid, 6 * sizeof *g->box, false, "msh writer groups", &st);
    if (!g->box)
        return st;
    g->order = cog_alloc_array(o->ctx, n, sizeof *g->order, false, "msh writer element order", &st);
    if (!g->order)
        return st;
    int positive = 1;
    for (int32_t i = 0; i < nl; i++)
        positive &= m->label_value[i] > 0;
    for (int32_t i = 0; i < nl; i++)
        g->tag[i] = positive ? m->label_value[i] : i + 1;
    for (int32_t f = 0; f < m->nface + m->nlabel; f++)
        g->tag[nl + f] = f + 1;
    for (size_t i = 0; i < nid; i++) {
        for (int d = 0; d < 3; d++) {
            g->box[6 * i + d] = DBL_MAX;
            g->box[6 * i + 3 + d] = -DBL_MAX;
        }
    }
    /* Counting sort: the group of each element, then stable placement. */
    int32_t *grp = cog_alloc_array(o->ctx, n, sizeof *grp, false, "msh writer element groups", &st);
    if (!grp)
        return st;
    int K = m->dim + 1, F = m->dim;
    for (cog_index c = 0; c < m->ncell; c++) {
        int32_t i = cog_mesh_label_index(m, m->cell_label[c]);
        grp[c] = i;
        g->count[i]++;
        for (int k = 0; k < K; k++)
            grow_box(g->box + 6 * (size_t)i, m->xyz + 3 * (size_t)m->cells[(size_t)K * c + k]);
    }
    for (cog_index f = 0; f < m->nfacet; f++) {
        int32_t i = nl + m->facet_face[f];
        grp[(size_t)m->ncell + f] = i;
        g->count[i]++;
        for (int k = 0; k < F; k++)
            grow_box(g->box + 6 * (size_t)i, m->xyz + 3 * (size_t)m->facets[(size_t)F * f + k]);
    }
    for (size_t i = 0; i < nid; i++)
        g->start[i + 1] = g->start[i] + g->count[i];
    int64_t *at = cog_alloc_array(o->ctx, nid, sizeof *at, false, "msh writer element order", &st);
    if (!at) {
        free(grp);
        return st;
    }
    memcpy(at, g->start, nid * sizeof *at);
    for (size_t e = 0; e < n; e++)
        g->order[at[grp[e]]++] = (cog_index)e;
    free(at);
    free(grp);
    return COG_OK;
}

static int group_dim(const cog_mesh *m, const groups *g, int32_t i)
{
    (void)g;
    return i < m->nlabel ? m->dim : m->dim - 1;
}

static const char *group_name(const cog_mesh *m, const cog_group_names *names, int32_t i)
{
    return i < m->nlabel ? names->label[i] : names->face[i - m->nlabel];
}

static void write_physical_names(cog_out *o, const cog_mesh *m, const groups *g, const cog_group_names *names)
{
    int64_t used = 0;
    for (int32_t i = 0; i < g->nid; i++)
        used += g->count[i] > 0;
    cog_out_str(o, "$PhysicalNames\n");
    cog_out_int(o, used);
    cog_out_char(o, '\n');
    for (int32_t i = 0; i < g->nid; i++) {
        if (!g->count[i])
            continue;
        cog_out_printf(o, "%d %d \"", group_dim(m, g, i), (int)g->tag[i]);
        cog_out_str(o, group_name(m, names, i));
        cog_out_str(o, "\"\n");
    }
    cog_out_str(o, "$EndPhysicalNames\n");
}

static void write_element(cog_out *o, const cog_mesh *m, cog_index e)
{
    int K = m->dim + 1, F = m->dim;
    const cog_index *v;
    int n;
    if (e < m->ncell) {
        v = m->cells + (size_t)K * e;
        n = K;
    } else {
        v = m->facets + (size_t)F * (size_t)(e - m->ncell);
        n = F;
    }
    for (int k = 0; k < n; k++) {
        cog_out_char(o, ' ');
        cog_out_int(o, (int64_t)v[k] + 1);
    }
    cog_out_char(o, '\n');
}

static int element_type(int nodes)
{
    /* Gmsh element types: 1 = 2-node line, 2 = 3-node triangle, 4 = 4-node tetrahedron. */
    return nodes == 2 ? 1 : nodes == 3 ? 2 : 4;
}

static void write_point(cog_out *o, const double *x)
{
    cog_out_double(o, x[0]);
    cog_out_char(o, ' ');
    cog_out_double(o, x[1]);
    cog_out_char(o, ' ');
    cog_out_double(o, x[2]);
    cog_out_char(o, '\n');
}

/* Gmsh skips sections it does not know: a comment section is the
 * manual's own advice for remarks in a mesh file. */
static void write_comments(cog_out *o, const cog_mesh_write_options *opt)
{
    char line[512];
    cog_frame_line(opt, line, sizeof line);
    if (!line[0])
        return;
    cog_out_str(o, "$Comments\ncogmesh " COG_VERSION_STRING ": ");
    cog_out_str(o, line);
    cog_out_str(o, "\n$EndComments\n");
}

static void write_v41(cog_out *o, const cog_mesh *m, const groups *g, const cog_group_names *names,
                      const cog_mesh_write_options *opt)
{
    cog_out_str(o, "$MeshFormat\n4.1 0 8\n$EndMeshFormat\n");
    write_comments(o, opt);
    write_physical_names(o, m, g, names);
    /* Entities: one per group, per dimension. */
    int64_t ent[4] = {0, 0, 0, 0};
    for (int32_t i = 0; i < g->nid; i++)
        if (g->count[i])
            ent[group_dim(m, g, i)]++;
    cog_out_printf(o, "$Entities\n%lld %lld %lld %lld\n", (long long)ent[0], (long long)ent[1],
                   (long long)ent[2], (long long)ent[3]);
    for (int d = 1; d <= 3; d++) {
        for (int32_t i = 0; i < g->nid; i++) {
            if (!g->count[i] || group_dim(m, g, i) != d)
                continue;
            cog_out_int(o, g->tag[i]);
            for (int k = 0; k < 6; k++) {
                cog_out_char(o, ' ');
                cog_out_double(o, g->box[6 * (size_t)i + k]);
            }
            cog_out_str(o, " 1 ");
            cog_out_int(o, g->tag[i]);
            cog_out_str(o, " 0\n");
        }
    }
    cog_out_str(o, "$EndEntities\n");

    /* Nodes: one block on the first entity of the highest dimension. */
    int32_t host = -1;
    for (int32_t i = 0; i < g->nid && host < 0; i++)
        if (g->count[i] && group_dim(m, g, i) == m->dim)
            host = i;
    for (int32_t i = 0; i < g->nid && host < 0; i++)
        if (g->count[i])
            host = i;
    int64_t nn = host >= 0 ? m->nvertex : 0;
    cog_out_str(o, "$Nodes\n");
    cog_out_printf(o, "%d %lld %lld %lld\n", nn > 0, (long long)nn, (long long)(nn > 0), (long long)nn);
    if (nn > 0) {
        cog_out_printf(o, "%d %d 0 %lld\n", group_dim(m, g, host), (int)g->tag[host], (long long)nn);
        for (int64_t v = 0; v < nn; v++) {
            cog_out_int(o, v + 1);
            cog_out_char(o, '\n');
        }
        for (int64_t v = 0; v < nn; v++)
            write_point(o, m->xyz + 3 * (size_t)v);
    }
    cog_out_str(o, "$EndNodes\n");

    int64_t blocks = 0, ne = (int64_t)m->ncell + m->nfacet;
    for (int32_t i = 0; i < g->nid; i++)
        blocks += g->count[i] > 0;
    cog_out_str(o, "$Elements\n");
    cog_out_printf(o, "%lld %lld %lld %lld\n", (long long)blocks, (long long)ne, (long long)(ne > 0),
                   (long long)ne);
    for (int32_t i = 0; i < g->nid; i++) {
        if (!g->count[i])
            continue;
        int d = group_dim(m, g, i);
        cog_out_printf(o, "%d %d %d %lld\n", d, (int)g->tag[i], element_type(d + 1), (long long)g->count[i]);
        for (int64_t k = g->start[i]; k < g->start[i + 1]; k++) {
            cog_index e = g->order[k];
            cog_out_int(o, (int64_t)e + 1);
            write_element(o, m, e);
        }
    }
    cog_out_str(o, "$EndElements\n");
}

static void write_v22(cog_out *o, const cog_mesh *m, const groups *g, const cog_group_names *names,
                      const cog_mesh_write_options *opt)
{
    cog_out_str(o, "$MeshFormat\n2.2 0 8\n$EndMeshFormat\n");
    write_comments(o, opt);
    write_physical_names(o, m, g, names);
    cog_out_str(o, "$Nodes\n");
    cog_out_int(o, m->nvertex);
    cog_out_char(o, '\n');
    for (cog_index v = 0; v < m->nvertex; v++) {
        cog_out_int(o, (int64_t)v + 1);
        cog_out_char(o, ' ');
        write_point(o, m->xyz + 3 * (size_t)v);
    }
    cog_out_str(o, "$EndNodes\n$Elements\n");
    int64_t ne = (int64_t)m->ncell + m->nfacet;
    cog_out_int(o, ne);
    cog_out_char(o, '\n');
    int type_cell = element_type(m->dim + 1), type_facet = element_type(m->dim);
    for (int64_t e = 0; e < ne; e++) {
        int32_t i = e < m->ncell ? cog_mesh_label_index(m, m->cell_label[e])
                                 : m->nlabel + m->facet_face[e - m->ncell];
        cog_out_int(o, e + 1);
        cog_out_char(o, ' ');
        cog_out_int(o, e < m->ncell ? type_cell : type_facet);
        cog_out_str(o, " 2 ");
        cog_out_int(o, g->tag[i]);
        cog_out_char(o, ' ');
        cog_out_int(o, g->tag[i]);
        write_element(o, m, (cog_index)e);
    }
    cog_out_str(o, "$EndElements\n");
}

/* The fields of opt (sampled scalar images): $NodeData per point array,
 * $ElementData per cell array over every element (readers such as meshio
 * want data on all of them): the volume cells' values, then nan for the
 * boundary facets, which are no volume cells. The same layout in 2.2 and
 * 4.1: one string tag (the name), one real tag (time 0), three integer
 * tags (time step 0, 1 component, the count). */
static void write_data(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt)
{
    for (int32_t k = 0; opt && k < opt->nfield; k++) {
        const cog_mesh_field *f = &opt->field[k];
        for (int kind = 0; kind < 2; kind++) {
            const double *v = kind == 0 ? f->point : f->cell;
            int64_t n = kind == 0 ? m->nvertex : (int64_t)m->ncell + m->nfacet;
            if (!v)
                continue;
            const char *sec = kind == 0 ? "NodeData" : "ElementData";
            cog_out_printf(o, "$%s\n1\n\"%s\"\n1\n0\n3\n0\n1\n%lld\n", sec, f->name, (long long)n);
            for (int64_t i = 0; i < n; i++) {
                cog_out_int(o, i + 1);
                cog_out_char(o, ' ');
                if (kind == 1 && i >= m->ncell)
                    cog_out_str(o, "nan");
                else
                    cog_out_double(o, v[i]);
                cog_out_char(o, '\n');
            }
            cog_out_printf(o, "$End%s\n", sec);
        }
    }
}

cog_status cog_msh_body(cog_out *o, const cog_mesh *m, int version, const cog_mesh_write_options *opt)
{
    if ((int64_t)m->ncell + m->nfacet >= INT32_MAX)
        return cog_fail(o->ctx, COG_ERR_LIMIT, "cannot write %s: %lld elements exceed the tags Gmsh reads",
                        o->path, (long long)m->ncell + m->nfacet);
    groups g;
    cog_group_names names;
    cog_status st = cog_group_names_build(o->ctx, m, opt, COG_NAMES_GMSH, &names);
    if (st != COG_OK)
        return st;
    st = groups_build(o, m, &g);
    if (st == COG_OK) {
        if (version == 2)
            write_v22(o, m, &g, &names, opt);
        else
            write_v41(o, m, &g, &names, opt);
        write_data(o, m, opt);
    }
    groups_free(&g);
    cog_group_names_free(&names);
    return st;
}
