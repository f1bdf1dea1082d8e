// testlib_vtk.cpp: VTK's readers for the tests (see testlib_vtk.h); every
// exception and reader error becomes a return code with a message.
#include "testlib_vtk.h"

#include <vtkCellArray.h>
#include <vtkCellData.h>
#include <vtkDataArray.h>
#include <vtkFieldData.h>
#include <vtkIdList.h>
#include <vtkIntArray.h>
#include <vtkNew.h>
#include <vtkPoints.h>
#include <vtkUnstructuredGrid.h>
#include <vtkUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridReader.h>

#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <string>

namespace {

int *int_copy(vtkDataArray *a, long long n, int components)
{
    auto *ia = vtkIntArray::SafeDownCast(a);
    if (!ia || ia->GetNumberOfTuples() != n || ia->GetNumberOfComponents() != components)
        return nullptr;
    int *out = static_cast<int *>(std::malloc(sizeof(int) * (size_t)(n * components + 1)));
    if (out && n > 0)
        std::memcpy(out, ia->GetPointer(0), sizeof(int) * (size_t)(n * components));
    return out;
}

int read_grid(const char *path, test_vtk_grid *g, std::string &err)
{
    std::string p(path);
    vtkUnstructuredGrid *grid = nullptr;
    vtkNew<vtkXMLUnstructuredGridReader> xml;
    vtkNew<vtkUnstructuredGridReader> legacy;
    if (p.size() > 4 && p.compare(p.size() - 4, 4, ".vtu") == 0) {
        if (!xml->CanReadFile(path)) {
            err = p + ": VTK's XML reader cannot read it";
            return -1;
        }
        xml->SetFileName(path);
        xml->Update();
        if (xml->GetErrorCode() != 0) {
            err = p + ": VTK's XML reader failed";
            return -1;
        }
        grid = xml->GetOutput();
    } else {
        legacy->SetFileName(path);
        if (!legacy->IsFileUnstructuredGrid()) {
            err = p + ": VTK's legacy reader does not see an unstructured grid";
            return -1;
        }
        legacy->Update();
        if (legacy->GetErrorCode() != 0) {
            err = p + ": VTK's legacy reader failed";
            return -1;
        }
        grid = legacy->GetOutput();
    }
    if (!grid || !grid->GetPoints()) {
        err = p + ": VTK read no grid";
        return -1;
    }
    g->npoint = grid->GetNumberOfPoints();
    g->ncell = grid->GetNumberOfCells();
    g->xyz = static_cast<double *>(std::malloc(sizeof(double) * (size_t)(3 * g->npoint + 1)));
    g->type = static_cast<int *>(std::malloc(sizeof(int) * (size_t)(g->ncell + 1)));
    g->offset = static_cast<long long *>(std::malloc(sizeof(long long) * (size_t)(g->ncell + 1)));
    if (!g->xyz || !g->type || !g->offset) {
        err = "out of memory";
        return -1;
    }
    for (long long v = 0; v < g->npoint; v++)
        grid->GetPoint(v, g->xyz + 3 * v);
    long long total = 0;
    vtkNew<vtkIdList> ids;
    g->offset[0] = 0;
    for (long long c = 0; c < g->ncell; c++) {
        g->type[c] = grid->GetCellType(c);
        grid->GetCellPoints(c, ids);
        total += ids->GetNumberOfIds();
        g->offset[c + 1] = total;
    }
    g->conn = static_cast<long long *>(std::malloc(sizeof(long long) * (size_t)(total + 1)));
    if (!g->conn) {
        err = "out of memory";
        return -1;
    }
    for (long long c = 0; c < g->ncell; c++) {
        grid->GetCellPoints(c, ids);
        for (vtkIdType i = 0; i < ids->GetNumberOfIds(); i++)
            g->conn[g->offset[c] + i] = ids->GetId(i);
    }
    vtkCellData *cd = grid->GetCellData();
    g->label = int_copy(cd->GetArray("label"), g->ncell, 1);
    g->label_beyond = int_copy(cd->GetArray("label_beyond"), g->ncell, 1);
    g->face = int_copy(cd->GetArray("face"), g->ncell, 1);
    g->dimension = int_copy(cd->GetArray("dimension"), g->ncell, 1);
    g->nface_table = -1;
    vtkFieldData *fd = grid->GetFieldData();
    vtkDataArray *table = fd ? fd->GetArray("face_labels") : nullptr;
    if (table && table->GetNumberOfComponents() == 2) {
        g->face_table = int_copy(table, table->GetNumberOfTuples(), 2);
        if (g->face_table)
            g->nface_table = (int)table->GetNumberOfTuples();
    }
    return 0;
}

} // namespace

extern "C" int test_vtk_read(const char *path, test_vtk_grid *g, char *err, size_t errn)
{
    std::memset(g, 0, sizeof *g);
    std::string why;
    int rc;
    try {
        rc = read_grid(path, g, why);
    } catch (const std::exception &e) {
        why = std::string(path) + ": " + e.what();
        rc = -1;
    }
    if (rc != 0 && err && errn)
        std::snprintf(err, errn, "%s", why.c_str());
    return rc;
}

extern "C" void test_vtk_grid_free(test_vtk_grid *g)
{
    std::free(g->xyz);
    std::free(g->type);
    std::free(g->offset);
    std::free(g->conn);
    std::free(g->label);
    std::free(g->label_beyond);
    std::free(g->face);
    std::free(g->dimension);
    std::free(g->face_table);
    std::memset(g, 0, sizeof *g);
}
