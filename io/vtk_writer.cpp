// vtk_writer.cpp: the extern "C" shim that writes a cog_mesh as a VTK XML
// unstructured grid (.vtu, binary, zlib-compressed) through VTK.
//
// The grid holds the volume cells (tetrahedra, 2D: triangles) followed by
// the boundary facets (triangles, 2D: segments). Cell arrays:
//   label         volume cell: its original label; facet: the label inside
//   label_beyond  facet: the label on the other side (-2147483648 = outside
//                 the domain); volume cell: the same as label
//   face          facet: its face id; volume cell: -1
//   dimension     3 (2D: 2) for volume cells, one less for facets
// Field data "face_labels" (nface x 2) is the face table of the ids.
// The file is written under a temporary name and renamed when complete.
#include "cogmesh_io.h"
#include "image_write.h"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkFieldData.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <string>
#include <unistd.h>

namespace {

cog_status fail(cog_context *ctx, cog_status s, const std::string &msg)
{
    if (ctx)
        std::snprintf(ctx->message, sizeof ctx->message, "%s", msg.c_str());
    return s;
}

vtkNew<vtkIntArray> int_array(const char *name, vtkIdType n, int components = 1)
{
    vtkNew<vtkIntArray> a;
    a->SetName(name);
    a->SetNumberOfComponents(components);
    a->SetNumberOfTuples(n);
    return a;
}

} // namespace

extern "C" cog_status cog_write_vtu(cog_context *ctx, const char *path, const cog_mesh *m)
{
    try {
        const int K = m->dim + 1, F = m->dim;
        vtkNew<vtkPoints> pts;
        pts->SetDataTypeToDouble();
        pts->SetNumberOfPoints(m->nvertex);
        for (cog_index v = 0; v < m->nvertex; v++)
            pts->SetPoint(v, m->xyz + 3 * (size_t)v);
        vtkNew<vtkUnstructuredGrid> grid;
        grid->SetPoints(pts);
        vtkIdType ncell = (vtkIdType)m->ncell + m->nfacet;
        grid->Allocate(ncell);
        vtkIdType ids[4];
        int cell_type = m->dim == 3 ? VTK_TETRA : VTK_TRIANGLE;
        int facet_type = m->dim == 3 ? VTK_TRIANGLE : VTK_LINE;
        for (cog_index c = 0; c < m->ncell; c++) {
            for (int i = 0; i < K; i++)
                ids[i] = m->cells[(size_t)K * c + i];
            grid->InsertNextCell(cell_type, K, ids);
        }
        for (cog_index f = 0; f < m->nfacet; f++) {
            for (int i = 0; i < F; i++)
                ids[i] = m->facets[(size_t)F * f + i];
            grid->InsertNextCell(facet_type, F, ids);
        }
        auto label = int_array("label", ncell);
        auto beyond = int_array("label_beyond", ncell);
        auto face = int_array("face", ncell);
        auto dimension = int_array("dimension", ncell);
        for (cog_index c = 0; c < m->ncell; c++) {
            label->SetValue(c, m->cell_label[c]);
            beyond->SetValue(c, m->cell_label[c]);
            face->SetValue(c, -1);
            dimension->SetValue(c, m->dim);
        }
        for (cog_index f = 0; f < m->nfacet; f++) {
            vtkIdType i = (vtkIdType)m->ncell + f;
            label->SetValue(i, m->facet_labels[2 * (size_t)f]);
            beyond->SetValue(i, m->facet_labels[2 * (size_t)f + 1]);
            face->SetValue(i, m->facet_face[f]);
            dimension->SetValue(i, m->dim - 1);
        }
        grid->GetCellData()->AddArray(label);
        grid->GetCellData()->AddArray(beyond);
        grid->GetCellData()->AddArray(face);
        grid->GetCellData()->AddArray(dimension);
        auto table = int_array("face_labels", m->nface, 2);
        for (int32_t f = 0; f < m->nface; f++) {
            table->SetComponent(f, 0, m->face_label[2 * f]);
            table->SetComponent(f, 1, m->face_label[2 * f + 1]);
        }
        vtkNew<vtkFieldData> fd;
        fd->AddArray(table);
        grid->SetFieldData(fd);

        char tmp[4096];
        int fdesc = -1;
        cog_status st = cog_temp_create(ctx, path, tmp, sizeof tmp, &fdesc);
        if (st != COG_OK)
            return st;
        close(fdesc);
        vtkNew<vtkXMLUnstructuredGridWriter> w;
        w->SetFileName(tmp);
        w->SetInputData(grid);
        w->SetDataModeToBinary();
        w->SetCompressorTypeToZLib();
        w->SetHeaderTypeToUInt64();
        int ok = w->Write();
        if (!ok || w->GetErrorCode() != 0) {
            int e = w->GetErrorCode();
            std::remove(tmp);
            std::string why = e == 0 ? "the VTK writer failed" : std::strerror(e == 28 ? ENOSPC : e);
            return fail(ctx, COG_ERR_IO, std::string(path) + ": cannot write the mesh: " + why);
        }
        return cog_temp_commit(ctx, tmp, path);
    } catch (const std::bad_alloc &) {
        return fail(ctx, COG_ERR_NOMEM, std::string(path) + ": out of memory while writing the mesh");
    } catch (const std::exception &e) {
        return fail(ctx, COG_ERR_IO, std::string(path) + ": cannot write the mesh: " + e.what());
    } catch (...) {
        return fail(ctx, COG_ERR_INTERNAL, std::string(path) + ": unexpected failure while writing the mesh");
    }
}
