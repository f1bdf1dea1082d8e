/*
 * mesh_write_private.h: what the mesh writers share (mesh_write.c): a
 * buffered output that remembers its first error and writes through a
 * temporary file renamed over the target when complete, the names of
 * labels and faces, and the format bodies on an open stream (so that the
 * error path can be exercised on a stream that fails, such as /dev/full).
 */
#ifndef COG_MESH_WRITE_PRIVATE_H
#define COG_MESH_WRITE_PRIVATE_H

#include "mesh_write.h"

#include <stdint.h>
#include <stdio.h>

#ifdef __cplusplus
extern "C" {
#endif

#define COG_OUT_BUFFER 65536

typedef struct cog_out {
    cog_context *ctx;
    FILE *f;
    const char *path;          /* the target, named in messages */
    char tmp[4096];            /* temporary file, "" for a caller's stream */
    int anon;                  /* an unnamed file (O_TMPFILE) kept open until linked, or -1 */
    cog_status st;             /* first failure; later writes are skipped */
    size_t len;
    char buf[COG_OUT_BUFFER];
} cog_out;

/* Opens a temporary file next to path. On failure the message is written
 * and o->st is set (the returned status). */
cog_status cog_out_open(cog_context *ctx, const char *path, cog_out *o);
/* Writes to a caller's stream (not closed, nothing renamed); path names it. */
void cog_out_stream(cog_context *ctx, FILE *f, const char *path, cog_out *o);
/* Flushes and closes; renames the temporary file over the target if every
 * write succeeded and st == COG_OK, else removes it. st is a failure the
 * caller found itself (already with its message), or COG_OK. Returns the
 * first failure. */
cog_status cog_out_close(cog_out *o, cog_status st);

void cog_out_bytes(cog_out *o, const void *p, size_t n);
void cog_out_str(cog_out *o, const char *s);
void cog_out_char(cog_out *o, char c);
void cog_out_int(cog_out *o, int64_t v);
/* 17 significant digits (%.17g): exact round trip. */
void cog_out_double(cog_out *o, double v);
void cog_out_printf(cog_out *o, const char *fmt, ...)
#if defined(__GNUC__)
    __attribute__((format(printf, 2, 3)))
#endif
    ;

/* "face_<A>_<B>" / "boundary_<L>" for face id f (upper = 1: "FACE_...",
 * negative labels as M<n>, for Abaqus); "label_<L>" / "LABEL_<L>". */
void cog_face_name(const cog_mesh *m, int32_t f, int upper, char *out, size_t n);
void cog_label_name(int32_t label, int upper, char *out, size_t n);
/* The names of a mesh's groups in one format's style (group_names.c):
 * label i of m->label_value, face id f (interfaces, then the domain
 * boundary per label), and every label value they are made of. Without
 * names (o NULL, or o->names NULL) they are the numbered names of
 * cog_label_name and cog_face_name. */
typedef enum cog_name_style {
    COG_NAMES_GMSH = 0,   /* also STL, OBJ, SVG titles: "liver", "liver|portal_vein", "liver|box" */
    COG_NAMES_ABAQUS      /* "LIVER", "LIVER__PORTAL_VEIN", "LIVER__BOX" */
} cog_name_style;
typedef struct cog_group_names {
    int32_t nlabel, nid, nvalue;
    char **label;              /* [nlabel] */
    char **face;               /* [nid] = [nface + nlabel] */
    int32_t *value;            /* [nvalue] ascending */
    char **value_name;         /* [nvalue] */
    int any_named;             /* 1: some label has a given name */
} cog_group_names;
cog_status cog_group_names_build(cog_context *ctx, const cog_mesh *m, const cog_mesh_write_options *o,
                                 cog_name_style style, cog_group_names *g);
void cog_group_names_free(cog_group_names *g);
/* The name of label value v in g ("" if v is none of them). */
const char *cog_group_value_name(const cog_group_names *g, int32_t v);
/* The world-frame line every text format records, e.g. "world frame LPS
 * (NRRD space: left-posterior-superior)" or "world frame none (TIFF
 * stacks carry no world frame)"; "" when o says nothing about it. */
void cog_frame_line(const cog_mesh_write_options *o, char *out, size_t n);

/* Index of label value v in m->label_value, or -1. */
int32_t cog_mesh_label_index(const cog_mesh *m, int32_t v);
/* Checks the face ids of the facets and the labels of the cells against
 * the tables of m; COG_ERR_ARG with a message naming path otherwise. */
cog_status cog_mesh_check_tables(cog_context *ctx, const char *path, const cog_mesh *m);

/* Format bodies on an open output (defined by the writers' files). */
cog_status cog_msh_body(cog_out *o, const cog_mesh *m, int version, const cog_mesh_write_options *opt);
cog_status cog_medit_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt);
cog_status cog_abaqus_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt);
cog_status cog_stl_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt);
cog_status cog_ply_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt);
cog_status cog_obj_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt);
cog_status cog_svg_body(cog_out *o, const cog_mesh *m, const cog_mesh_write_options *opt);

/* cog_write_vtu and cog_write_vtk_legacy with options (names, frame): in
 * the VTK plugin, and in the library the calls that load it. */
cog_status cog_write_vtu_opt(cog_context *ctx, const char *path, const cog_mesh *m, const cog_mesh_write_options *o);
cog_status cog_write_vtk_legacy_opt(cog_context *ctx, const char *path, const cog_mesh *m,
                                    const cog_mesh_write_options *o);

/* Writes m in a text `format` (as cog_write_mesh; not vtu/vtk) to the
 * caller's stream f. */
cog_status cog_write_mesh_stream(cog_context *ctx, FILE *f, const char *name, const cog_mesh *m,
                                 const char *format, const cog_mesh_write_options *o);

#ifdef __cplusplus
}

#include <vtkSmartPointer.h>
class vtkAlgorithm;
class vtkUnstructuredGrid;
/* The VTK grid of m (vtk_legacy_writer.cpp): volume cells, then facets,
 * cell arrays label, label_beyond, face, dimension and field data
 * face_labels, and with o: label_names and world_frame. May throw
 * std::bad_alloc. */
vtkSmartPointer<vtkUnstructuredGrid> cog_vtk_mesh_grid(const cog_mesh *m, const cog_mesh_write_options *o);
/* Writes the bytes a VTK writer produced in memory to path through the
 * checked output (a temporary file renamed when complete). VTK's writers
 * are run on memory because the XML writer of VTK 9.1 crashes when its
 * file stream fails (disk full). */
cog_status cog_vtk_store(cog_context *ctx, const char *path, const char *data, size_t n);
/* Fails with COG_ERR_INTERNAL unless the VTK writer w (writing to memory)
 * succeeded. */
cog_status cog_vtk_check(cog_context *ctx, const char *path, vtkAlgorithm *w, int ok);
#endif
#endif
