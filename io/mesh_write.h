/*
 * mesh_write.h: writers of cog_mesh in the formats solvers read (declared
 * by the files that implement them; cog_write_vtu is in cogmesh_io.h).
 *
 * Every format keeps the original label of each volume cell and the face id
 * of each boundary facet (cog_mesh.facet_face: 0..nface-1 the label pairs of
 * face_label, nface + i the domain boundary of label_value[i]). Names used
 * throughout: a label pair is "face_<A>_<B>" (A < B), the domain boundary of
 * label L is "boundary_<L>", a label is "label_<L>".
 *
 * Every writer writes to a temporary file in the target folder and renames
 * it over the target only when complete: a failure (disk full, folder
 * missing, a mesh the format cannot hold) leaves no file behind. Each
 * failure writes one sentence into ctx->message ("cannot write PATH: No
 * space left on device"). Output is deterministic: the same mesh gives the
 * same bytes. Coordinates are written with 17 significant digits, so text
 * formats round-trip every double exactly.
 */
#ifndef COG_MESH_WRITE_H
#define COG_MESH_WRITE_H

#include "cogmesh.h"

#ifdef __cplusplus
extern "C" {
#endif

/* ---- dispatcher (mesh_write.c) ------------------------------------------ */

struct cog_label_names; /* cogmesh_io.h */

/* A function on the mesh (geometry-based, COG §2.5: a scalar image
 * sampled by cog_mesh_sample), written by the formats that carry data:
 * vtu and vtk as Float64 point and cell arrays named `name` (the cell
 * array holds NaN for the boundary facets, which follow the volume
 * cells), msh 4.1 and 2.2 as $NodeData and $ElementData (every element;
 * nan on the facets) with `name` as the string tag. Medit, Abaqus, STL, PLY, OBJ and
 * SVG are geometry only and write no fields. name must be non-empty, of
 * letters, digits, '_', '-' and '.' (the CLI sanitises it). */
typedef struct cog_mesh_field {
    const char *name;
    const double *point;        /* [nvertex], or NULL: none */
    const double *cell;         /* [ncell], or NULL: none */
} cog_mesh_field;

/* Options of cog_write_mesh_opt; zero-initialised = defaults. */
typedef struct cog_mesh_write_options {
    const cog_palette *palette; /* svg: colours of labels found in it (NULL = built-in) */
    int svg_cell_edges;         /* svg: 1 = also stroke every triangle's edges */
    /* Names of labels (NULL = none): every format with group names uses
     * them, sanitised for it and kept unique (group_names.c): Gmsh
     * physical names "liver", "liver|portal_vein", "liver|box"; Abaqus
     * element sets and surfaces LIVER, LIVER__PORTAL_VEIN, LIVER__BOX;
     * STL solids and OBJ groups as Gmsh; SVG group titles; vtu/vtk field
     * data "label_names" (the names as given, "LABEL<TAB>NAME" lines of
     * UTF-8 in a UInt8 array). Labels without a name keep label_<L>,
     * face_<A>_<B> and boundary_<L>. */
    const struct cog_label_names *names;
    /* The world frame of the coordinates ("RAS", "LPS", ...; "" = the
     * input has none), recorded by every format that can hold a comment
     * (msh $Comments, inp "**", Medit and OBJ "#", PLY comment, SVG
     * comment, vtu/vtk field data "world_frame"); NULL = not recorded. */
    const char *frame;
    const char *frame_source;   /* what said so, or why there is none (NULL allowed) */
    int32_t nfield;             /* functions on the mesh (see cog_mesh_field) */
    const cog_mesh_field *field; /* [nfield] */
} cog_mesh_write_options;

/* Writes m to path in `format`: "vtu", "vtk" (legacy), "msh" (= "msh4",
 * Gmsh 4.1), "msh4", "msh2" (Gmsh 2.2), "mesh" (Medit), "inp" (Abaqus),
 * "stl", "ply", "obj" (interface surfaces, 3D only) or "svg" (2D only);
 * case-insensitive. format NULL: chosen by the extension of path (.vtu
 * .vtk .msh .mesh .inp .stl .ply .obj .svg, case-insensitive). An unknown
 * format or extension, and a format that cannot hold the mesh (svg of a 3D
 * mesh, stl/ply/obj of a 2D one), fail with COG_ERR_ARG before anything is
 * written. */
cog_status cog_write_mesh(cog_context *ctx, const char *path, const cog_mesh *m, const char *format);
/* The same with options (o NULL = defaults). */
cog_status cog_write_mesh_opt(cog_context *ctx, const char *path, const cog_mesh *m, const char *format,
                              const cog_mesh_write_options *o);
/* The format name cog_write_mesh would use for path ("msh4" for .msh), or
 * NULL if the extension is unknown. */
const char *cog_mesh_format_of_path(const char *path);
/* Writes the n bytes at data (NULL allowed when n == 0) to path the way
 * every mesh writer writes: into a file in the folder of path that gets
 * the name only once complete (an unnamed O_TMPFILE file linked in, or
 * where the file system cannot do that a "path.partXXXXXX" renamed over
 * path). A failure leaves path as it was and no file behind; a run killed
 * at any moment leaves path either as it was or complete (and, only if it
 * is killed between linking and renaming over an existing path, a
 * "path.part<pid>_<n>" beside it). For a report next to the mesh (the
 * CLI's --stats JSON). */
cog_status cog_write_file(cog_context *ctx, const char *path, const void *data, size_t n);
/* Loads, before there is a mesh to write, what writing path in format
 * (NULL: by the extension) needs: the VTK plugin for vtu and vtk
 * (plugins.h). COG_OK, or COG_ERR_IO with the message of
 * cog_plugin_require. Formats written without a plugin, and unknown ones
 * (which cog_write_mesh refuses), give COG_OK. */
cog_status cog_write_mesh_prepare(cog_context *ctx, const char *path, const char *format);

/* ---- Gmsh (msh_writer.c) ------------------------------------------------- */

/* Gmsh MSH, ASCII: version 4 writes 4.1, version 2 writes 2.2. Nodes, the
 * volume cells (3D: tetrahedra, 2D: triangles) and the boundary facets as
 * elements one dimension lower (triangles, 2D: lines). Element tags: cell
 * c is c + 1, facet f is ncell + f + 1; node v is v + 1.
 * Physical groups, named in $PhysicalNames:
 *  - cells of label L: dimension dim, name "label_<L>", tag L when every
 *    meshed label is positive, otherwise (a label 0 or negative: physical
 *    tags must be positive) tag = index of L in label_value + 1 for all
 *    labels; the name always carries the value;
 *  - facets of face id f: dimension dim - 1, tag f + 1, name "face_<A>_<B>"
 *    or "boundary_<L>".
 * With label names (cog_mesh_write_options.names) the groups are named
 * after them ("liver", "liver|portal_vein", "liver|box"); the world frame
 * (.frame) is recorded in a $Comments section, which readers skip.
 * Elementary entities (4.1 $Entities, 2.2 second tag) are one per physical
 * group with the same tag. 4.1 lists all nodes in one block on the entity
 * of the first label. Only groups that have elements are written. */
cog_status cog_write_msh(cog_context *ctx, const char *path, const cog_mesh *m, int version);

/* ---- Medit (medit_writer.c) ---------------------------------------------- */

/* Medit .mesh, ASCII, MeshVersionFormatted 2: Vertices (ref 0); 3D:
 * Tetrahedra with ref = label value and Triangles (the facets) with ref =
 * face id + 1; 2D (Dimension 2, x y): Triangles with ref = label and Edges
 * with ref = face id + 1. Indices 1-based. */
cog_status cog_write_medit(cog_context *ctx, const char *path, const cog_mesh *m);

/* ---- Abaqus (abaqus_writer.c) -------------------------------------------- */

/* Abaqus .inp: *NODE, *ELEMENT TYPE=C3D4 (2D: CPS3, nodes x, y), element
 * sets LABEL_<L> per label, and per face id an element-based surface: for
 * each element face number k used, *ELSET FACE_<A>_<B>_S<k> (or
 * BOUNDARY_<L>_S<k>) holds the elements whose face k lies on it, and
 * *SURFACE, NAME=FACE_<A>_<B>, TYPE=ELEMENT lists those sets with Sk. The
 * element of a facet is the cell of its inside label, so the surface normal
 * points from facet_labels[2f] to facet_labels[2f+1]. Face numbers follow
 * the Abaqus element library: C3D4 S1 = nodes 1-2-3, S2 = 1-4-2, S3 = 2-4-3,
 * S4 = 3-4-1; CPS3 S1 = 1-2, S2 = 2-3, S3 = 3-1. Names are upper case
 * (Abaqus folds case); a negative label -5 is written M5. Node and element
 * numbers are 1-based (element c is c + 1). With label names the sets
 * and surfaces are LIVER, LIVER__PORTAL_VEIN, LIVER__BOX (group_names.c);
 * the world frame is a "**" comment line. A facet without a cell of its
 * inside label beside it is an invalid mesh: COG_ERR_ARG. */
cog_status cog_write_abaqus(cog_context *ctx, const char *path, const cog_mesh *m);

/* ---- interface surfaces (surface_writer.c), 3D meshes only --------------- */

/* ASCII STL, one "solid face_<A>_<B>" (or "solid boundary_<L>") per face
 * id present, in ascending id order; every facet with its normal,
 * vertices in facet order (counter-clockwise seen from the beyond side). */
cog_status cog_write_stl(cog_context *ctx, const char *path, const cog_mesh *m);
/* ASCII PLY: the vertices used by facets (x y z double, in ascending
 * mesh vertex order) and the facets with int properties "face",
 * "label_inside" and "label_beyond" (-2147483648 = outside the domain). */
cog_status cog_write_ply(cog_context *ctx, const char *path, const cog_mesh *m);
/* Wavefront OBJ: the vertices used by facets, then one group
 * "g face_<A>_<B>" (or "g boundary_<L>") per face id present, ascending. */
cog_status cog_write_obj(cog_context *ctx, const char *path, const cog_mesh *m);

/* ---- SVG (svg_writer.c), 2D meshes only ---------------------------------- */

/* A picture of a 2D mesh in its own coordinates (user units = mesh units,
 * y downward, so pixel row j of the image is drawn at y = origin + j*sy
 * and the picture looks like the input image). One group per label
 * (id "label_<L>") of filled triangles: the colour of the label's entry in
 * o->palette if there is one, else a fixed colour of the label value (the
 * same label always gets the same colour). One group per face id (id
 * "face_<A>_<B>" / "boundary_<L>") of black boundary segments. */
cog_status cog_write_svg(cog_context *ctx, const char *path, const cog_mesh *m,
                         const cog_mesh_write_options *o);
/* The built-in colour of a label (0xRRGGBB). */
uint32_t cog_label_colour(int32_t label);

/* ---- VTK legacy (vtk_legacy_writer.cpp) ---------------------------------- */

/* Legacy .vtk (binary, file version 4.2) through VTK's
 * vtkUnstructuredGridWriter: the same grid and arrays as cog_write_vtu.
 * Version 4.2 because widely used readers of 5.1 (meshio up to 7.0)
 * misread its binary "int" arrays as 64-bit. */
cog_status cog_write_vtk_legacy(cog_context *ctx, const char *path, const cog_mesh *m);

#ifdef __cplusplus
}
#endif
#endif
