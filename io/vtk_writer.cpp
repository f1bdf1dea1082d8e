// vtk_writer.cpp: the extern "C" shim that writes a cog_mesh as a VTK XML
// unstructured grid (.vtu, binary, zlib-compressed) through VTK.
//
// The grid and its arrays are built by cog_vtk_mesh_grid (shared with the
// legacy writer, vtk_legacy_writer.cpp): the volume cells (tetrahedra, 2D:
// triangles) followed by the boundary facets (triangles, 2D: segments),
// cell arrays "label", "label_beyond", "face", "dimension" and field data
// "face_labels", and with options "label_names" and "world_frame" (see
// vtk_legacy_writer.cpp). VTK writes to memory; the bytes go to a temporary file
// through the checked output and it is renamed when complete.
#include "shim_message.h"
#include "cogmesh_io.h"
#include "mesh_write_private.h"

#include <vtkNew.h>
#include <vtkUnstructuredGrid.h>
#include <vtkXMLUnstructuredGridWriter.h>

#include <cstdio>
#include <new>
#include <string>

namespace {

using cog_shim::fail;

} // namespace

extern "C" cog_status cog_write_vtu_opt(cog_context *ctx, const char *path, const cog_mesh *m,
                                        const cog_mesh_write_options *o)
{
    try {
        auto grid = cog_vtk_mesh_grid(m, o);
        vtkNew<vtkXMLUnstructuredGridWriter> w;
        w->SetInputData(grid);
        w->SetDataModeToBinary();
        w->SetCompressorTypeToZLib();
        w->SetHeaderTypeToUInt64();
        w->WriteToOutputStringOn();
        cog_status st = cog_vtk_check(ctx, path, w, w->Write());
        if (st != COG_OK)
            return st;
        const std::string bytes = w->GetOutputString();
        return cog_vtk_store(ctx, path, bytes.data(), bytes.size());
    } catch (const std::bad_alloc &) {
        return fail(ctx, COG_ERR_NOMEM, std::string(path) + ": out of memory while writing the mesh");
    } catch (const std::exception &e) {
        return fail(ctx, COG_ERR_IO, std::string(path) + ": cannot write the mesh: " + e.what());
    } catch (...) {
        return fail(ctx, COG_ERR_INTERNAL, std::string(path) + ": unexpected failure while writing the mesh");
    }
}
