// vtk_legacy_writer.cpp: the extern "C" shim that writes a cog_mesh as a
// legacy VTK file (.vtk, binary, version 4.2) through
// vtkUnstructuredGridWriter, and the pieces both VTK writers share: the
// grid of a cog_mesh, and storing what a VTK writer wrote to memory through
// the checked output of mesh_write.c (temporary file, every write checked,
// rename at the end).
//
// The grid holds the volume cells (tetrahedra, 2D: triangles) followed by
// the boundary facets (triangles, 2D: segments). Cell arrays:
//   label         volume cell: its original label; facet: the label inside
//   label_beyond  facet: the label on the other side (-2147483648 = outside
//                 the domain); volume cell: the same as label
//   face          facet: its face id; volume cell: -1
//   dimension     3 (2D: 2) for volume cells, one less for facets
// Field data "face_labels" (nface x 2) is the face table of the ids; with
// label names "label_names" (UTF-8 text "LABEL<TAB>NAME" lines, one per
// named label that a group is made of) and with a frame "world_frame"
// ("RAS", "LPS", ..., "none"), both UInt8 arrays of text. Fields of the
// options (sampled scalar images) are Float64 point arrays and cell arrays
// of their name; the cell array holds NaN on the boundary facets.
#include "shim_message.h"
#include "cogmesh_io.h"
#include "mesh_write_private.h"

#include <vtkAlgorithm.h>
#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDoubleArray.h>
#include <vtkFieldData.h>
#include <vtkIdTypeArray.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPointData.h>
#include <vtkPoints.h>
#include <vtkUnsignedCharArray.h>
#include <vtkUnstructuredGrid.h>
#include <vtkUnstructuredGridWriter.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <vector>

namespace {

using cog_shim::fail;

vtkSmartPointer<vtkIntArray> int_array(const char *name, vtkIdType n, int components = 1)
{
    auto a = vtkSmartPointer<vtkIntArray>::New();
    a->SetName(name);
    a->SetNumberOfComponents(components);
    a->SetNumberOfTuples(n);
    return a;
}

// The name of label v in t (entries ascending), or nullptr; the plugin
// calls nothing of the library but through its host table.
const char *name_of(const cog_label_names *t, int32_t v)
{
    const cog_label_name_entry *e = t->entry, *end = t->entry + t->n;
    const cog_label_name_entry *it = std::lower_bound(e, end, v, [](const cog_label_name_entry &a, int32_t x) { return a.label < x; });
    return it != end && it->label == v ? it->name : nullptr;
}

// UTF-8 text as a UInt8 array: the numeric arrays every reader of the
// format knows (meshio refuses VTK's String arrays).
vtkSmartPointer<vtkUnsignedCharArray> text_array(const char *name, const std::string &text)
{
    auto a = vtkSmartPointer<vtkUnsignedCharArray>::New();
    a->SetName(name);
    a->SetNumberOfValues((vtkIdType)text.size());
    if (!text.empty())
        std::memcpy(a->GetPointer(0), text.data(), text.size());
    return a;
}

} // namespace

vtkSmartPointer<vtkUnstructuredGrid> cog_vtk_mesh_grid(const cog_mesh *m, const cog_mesh_write_options *o)
{
    const int K = m->dim + 1, F = m->dim;
    // Whole arrays handed to VTK at once: inserting cell by cell costs
    // more than writing the file.
    vtkNew<vtkDoubleArray> xyz;
    xyz->SetNumberOfComponents(3);
    xyz->SetNumberOfTuples(m->nvertex);
    if (m->nvertex > 0)
        std::memcpy(xyz->GetPointer(0), m->xyz, sizeof(double) * 3 * (size_t)m->nvertex);
    vtkNew<vtkPoints> pts;
    pts->SetData(xyz);
    auto grid = vtkSmartPointer<vtkUnstructuredGrid>::New();
    grid->SetPoints(pts);
    vtkIdType ncell = (vtkIdType)m->ncell + m->nfacet;
    vtkNew<vtkIdTypeArray> offsets, conn;
    vtkNew<vtkUnsignedCharArray> types;
    offsets->SetNumberOfValues(ncell + 1);
    conn->SetNumberOfValues((vtkIdType)K * m->ncell + (vtkIdType)F * m->nfacet);
    types->SetNumberOfValues(ncell);
    vtkIdType *off = offsets->GetPointer(0), *con = conn->GetPointer(0);
    unsigned char *type = types->GetPointer(0);
    unsigned char cell_type = m->dim == 3 ? VTK_TETRA : VTK_TRIANGLE;
    unsigned char facet_type = m->dim == 3 ? VTK_TRIANGLE : VTK_LINE;
    vtkIdType at = 0;
    for (cog_index c = 0; c < m->ncell; c++) {
        off[c] = at;
        type[c] = cell_type;
        for (int i = 0; i < K; i++)
            con[at++] = m->cells[(size_t)K * c + i];
    }
    for (cog_index f = 0; f < m->nfacet; f++) {
        off[(vtkIdType)m->ncell + f] = at;
        type[(vtkIdType)m->ncell + f] = facet_type;
        for (int i = 0; i < F; i++)
            con[at++] = m->facets[(size_t)F * f + i];
    }
    off[ncell] = at;
    vtkNew<vtkCellArray> cells;
    cells->SetData(offsets, conn);
    grid->SetCells(types, cells);
    auto label = int_array("label", ncell);
    auto beyond = int_array("label_beyond", ncell);
    auto face = int_array("face", ncell);
    auto dimension = int_array("dimension", ncell);
    int *lab = label->GetPointer(0), *bey = beyond->GetPointer(0), *fac = face->GetPointer(0),
        *dim = dimension->GetPointer(0);
    for (cog_index c = 0; c < m->ncell; c++) {
        lab[c] = m->cell_label[c];
        bey[c] = m->cell_label[c];
        fac[c] = -1;
        dim[c] = m->dim;
    }
    for (cog_index f = 0; f < m->nfacet; f++) {
        vtkIdType i = (vtkIdType)m->ncell + f;
        lab[i] = m->facet_labels[2 * (size_t)f];
        bey[i] = m->facet_labels[2 * (size_t)f + 1];
        fac[i] = m->facet_face[f];
        dim[i] = m->dim - 1;
    }
    grid->GetCellData()->AddArray(label);
    grid->GetCellData()->AddArray(beyond);
    grid->GetCellData()->AddArray(face);
    grid->GetCellData()->AddArray(dimension);
    for (int32_t k = 0; o && k < o->nfield; k++) {
        const cog_mesh_field &fl = o->field[k];
        if (fl.point) {
            vtkNew<vtkDoubleArray> a;
            a->SetName(fl.name);
            a->SetNumberOfValues(m->nvertex);
            if (m->nvertex > 0)
                std::memcpy(a->GetPointer(0), fl.point, sizeof(double) * (size_t)m->nvertex);
            grid->GetPointData()->AddArray(a);
        }
        if (fl.cell) {
            vtkNew<vtkDoubleArray> a;
            a->SetName(fl.name);
            a->SetNumberOfValues(ncell);
            double *v = a->GetPointer(0);
            for (cog_index c = 0; c < m->ncell; c++)
                v[c] = fl.cell[c];
            // A boundary facet is no volume cell: it has no value of its own.
            for (cog_index f = 0; f < m->nfacet; f++)
                v[(vtkIdType)m->ncell + f] = std::nan("");
            grid->GetCellData()->AddArray(a);
        }
    }
    auto table = int_array("face_labels", m->nface, 2);
    for (int32_t f = 0; f < m->nface; f++) {
        table->SetComponent(f, 0, m->face_label[2 * f]);
        table->SetComponent(f, 1, m->face_label[2 * f + 1]);
    }
    vtkNew<vtkFieldData> fd;
    fd->AddArray(table);
    const cog_label_names *names = o ? o->names : nullptr;
    if (names && names->n > 0) {
        // The names of the labels the mesh's groups are made of, as given.
        std::vector<int32_t> vals(m->label_value, m->label_value + m->nlabel);
        vals.insert(vals.end(), m->face_label, m->face_label + 2 * (size_t)m->nface);
        std::sort(vals.begin(), vals.end());
        vals.erase(std::unique(vals.begin(), vals.end()), vals.end());
        std::string text;
        for (int32_t v : vals)
            if (const char *n = name_of(names, v))
                text += std::to_string(v) + "\t" + n + "\n";
        fd->AddArray(text_array("label_names", text));
    }
    if (o && o->frame)
        fd->AddArray(text_array("world_frame", o->frame[0] ? o->frame : "none"));
    grid->SetFieldData(fd);
    return grid;
}

cog_status cog_vtk_check(cog_context *ctx, const char *path, vtkAlgorithm *w, int ok)
{
    unsigned long e = w->GetErrorCode();
    if (ok && e == 0)
        return COG_OK;
    return fail(ctx, COG_ERR_INTERNAL, std::string("cannot write ") + path + ": the VTK writer failed in memory" +
                                           (e ? " (VTK error code " + std::to_string(e) + ")" : std::string()));
}

cog_status cog_vtk_store(cog_context *ctx, const char *path, const char *data, size_t n)
{
    cog_status st;
    auto *out = static_cast<cog_out *>(std::malloc(sizeof(cog_out)));
    if (!out)
        return fail(ctx, COG_ERR_NOMEM, std::string(path) + ": out of memory while writing the mesh");
    st = cog_out_open(ctx, path, out);
    if (st == COG_OK) {
        cog_out_bytes(out, data, n);
        st = cog_out_close(out, COG_OK);
    }
    std::free(out);
    return st;
}

extern "C" cog_status cog_write_vtk_legacy_opt(cog_context *ctx, const char *path, const cog_mesh *m,
                                               const cog_mesh_write_options *o)
{
    try {
        cog_status st = cog_mesh_check_tables(ctx, path, m);
        if (st != COG_OK)
            return st;
        auto grid = cog_vtk_mesh_grid(m, o);
        vtkNew<vtkUnstructuredGridWriter> w;
        w->SetInputData(grid);
        // Binary, so coordinates are exact (ASCII has 11 digits), in the
        // 4.2 layout that every legacy reader knows: readers of 5.1
        // (meshio up to 7.0) take its binary "int" for 64-bit integers.
        w->SetFileTypeToBinary();
        w->SetFileVersion(vtkDataWriter::VTK_LEGACY_READER_VERSION_4_2);
        w->SetHeader("cogmesh mesh: cell arrays label, label_beyond, face, dimension");
        w->WriteToOutputStringOn();
        st = cog_vtk_check(ctx, path, w, w->Write());
        if (st != COG_OK)
            return st;
        return cog_vtk_store(ctx, path, w->GetOutputString(), (size_t)w->GetOutputStringLength());
    } catch (const std::bad_alloc &) {
        return fail(ctx, COG_ERR_NOMEM, std::string(path) + ": out of memory while writing the mesh");
    } catch (const std::exception &e) {
        return fail(ctx, COG_ERR_IO, std::string("cannot write ") + path + ": " + e.what());
    } catch (...) {
        return fail(ctx, COG_ERR_INTERNAL, std::string(path) + ": unexpected failure while writing the mesh");
    }
}
