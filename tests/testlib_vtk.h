/*
 * testlib_vtk.h: reads an unstructured grid back with VTK's own readers
 * (vtkXMLUnstructuredGridReader for .vtu, vtkUnstructuredGridReader for
 * legacy .vtk), so that tests can compare what VTK, and so ParaView, sees
 * with the mesh that was written: every point, cell and array value.
 */
#ifndef COG_TESTLIB_VTK_H
#define COG_TESTLIB_VTK_H

#include <stddef.h>

#ifdef __cplusplus
extern "C" {
#endif

typedef struct test_vtk_grid {
    long long npoint, ncell;
    double *xyz;                 /* [3*npoint] */
    int *type;                   /* [ncell] VTK cell types */
    long long *offset;           /* [ncell + 1] into conn */
    long long *conn;
    /* Cell arrays by name, NULL where the file has none (or not int32). */
    int *label, *label_beyond, *face, *dimension;
    int nface_table;             /* tuples of field data "face_labels" (-1: missing) */
    int *face_table;             /* [2*nface_table] */
} test_vtk_grid;

/* Reads path (.vtu or .vtk by extension) into g. Returns 0, or -1 with a
 * sentence in err. Free with test_vtk_grid_free (also after a failure). */
int test_vtk_read(const char *path, test_vtk_grid *g, char *err, size_t errn);
void test_vtk_grid_free(test_vtk_grid *g);

#ifdef __cplusplus
}
#endif
#endif
