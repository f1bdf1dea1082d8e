/*
 * cogmesh_io.h: libcogmesh-io, reading label images into a cog_labelgrid.
 *
 * One entry point, cog_read_labels, recognises the input:
 *  - a directory, or a pattern with * ? [ : a stack of single-page slices
 *    (TIFF through libtiff; PNG, JPEG, BMP, ... through OpenImageIO),
 *    ordered by the number in the name (natural sort), sizes checked equal;
 *  - .tif/.tiff/.btf: a (multi-page) TIFF stack through libtiff;
 *  - .nii/.nii.gz (NIfTI-1), .mha/.mhd (MetaImage), .nrrd/.nhdr (NRRD):
 *    volumes through VTK with spacing and origin from the header; their
 *    orientation is mapped onto the axis-aligned world grid (axes permuted
 *    and flipped so that grid axes run along +x, +y, +z of the file's world
 *    frame: RAS for NIfTI, the file's space for MetaImage and NRRD); an
 *    oblique orientation is refused;
 *  - .inr/.inr.gz: CGAL's INR volumes (VX/VY/VZ spacing, TX/TY/TZ origin);
 *  - raw samples when opt->raw_dims is set (any extension);
 *  - anything else: a 2D image through OpenImageIO. Grey values are labels;
 *    colour images map to labels through opt->palette_path, or without a
 *    palette by enumerating the colours present in ascending #rrggbb order
 *    (an RGB image whose pixels are all grey is read as grey values).
 * Extensions are matched without regard to case.
 * Thresholds (opt->nthreshold > 0) turn intensities (CT, MRI) into labels in
 * every grey reader: the label of value v is the number of thresholds <= v
 * (0 .. nthreshold); floating-point images are accepted only with them, or
 * when every value is integral.
 * Every header is checked before pixels are read, also against
 * ctx->memory_budget when it is set: an input whose voxels (in the storage
 * of their sample type) and voxel geometry would need more is refused
 * with COG_ERR_LIMIT and a sentence giving the memory needed, before any
 * allocation for it. The result is analysed
 * (cog_labelgrid_analyze) and its spacing/origin checked. On failure *out is
 * NULL and ctx->message names the file, what was expected and what was found.
 */
#ifndef COGMESH_IO_H
#define COGMESH_IO_H

#include "cogmesh.h"
#include "mesh_write.h"

#ifdef __cplusplus
extern "C" {
#endif

#define COG_READ_MAX_THRESHOLDS 64

typedef struct cog_read_options {
    int have_spacing;           /* 1: spacing[] overrides the file's */
    double spacing[3];
    int have_origin;            /* 1: origin[] overrides the file's */
    double origin[3];
    const char *palette_path;   /* palette file for colour images, or NULL */
    int palette_nearest;        /* 1: map unknown colours to the nearest entry */
    int32_t raw_dims[3];        /* all > 0: read the input as raw samples */
    cog_sample_type raw_type;
    int raw_big_endian;
    size_t raw_header;          /* bytes to skip at the start of a raw file */
    int threads;                /* decoder threads for TIFF stacks; 0 = auto */
    int skip_analysis;          /* 1: leave the summary empty (callers that
                                   call cog_labelgrid_analyze themselves) */
    int32_t nthreshold;         /* 0: values are labels; else thresholds */
    double threshold[COG_READ_MAX_THRESHOLDS]; /* [nthreshold], finite, strictly ascending */
    int flatten_layers;         /* 1: a multi-layer Slicer .seg.nrrd whose segments overlap is
                                   flattened (a later segment covers earlier ones, as 3D
                                   Slicer's export to a labelmap does); 0: refused */
    double **values;            /* set by cog_read_values only (NULL otherwise): the readers store
                                   the samples as values into a malloc'ed *values of nx*ny*nz
                                   doubles (grid order) and leave the grid's labels 0 */
} cog_read_options;

void cog_read_options_init(cog_read_options *o);

cog_status cog_read_labels(cog_context *ctx, const char *input, const cog_read_options *opt,
                           cog_labelgrid **out);

/* ---- label names (label_names.c) ----------------------------------------- */

/* Longest name kept, in bytes (UTF-8); a longer one is refused. */
#define COG_LABEL_NAME_MAX 255

/* One named label: the name as its source wrote it (trimmed; UTF-8) and
 * where it came from, for messages ("labels.txt:12", "--names",
 * "scan.seg.nrrd Segment2_Name"). */
typedef struct cog_label_name_entry {
    int32_t label;
    char *name;
    char *where;
} cog_label_name_entry;

/* A label -> name table, entries in ascending label order, every label and
 * every name at most once. Zero-initialise; free with
 * cog_label_names_free. */
typedef struct cog_label_names {
    int32_t n;
    cog_label_name_entry *entry; /* [n] */
} cog_label_names;

void cog_label_names_free(cog_label_names *t);
/* The name of label, or NULL. t may be NULL. */
const char *cog_label_names_get(const cog_label_names *t, int32_t label);
/* Sets the name of label (replacing an earlier one of the same label);
 * where is copied. A name that another label already has fails with
 * COG_ERR_FORMAT and a sentence naming both places; an empty name, one
 * longer than COG_LABEL_NAME_MAX or one with a control character fails
 * too (naming where). */
cog_status cog_label_names_set(cog_context *ctx, cog_label_names *t, int32_t label, const char *name,
                               const char *where);
/* Copies every entry of src into dst (src's names replace dst's for the
 * same label), with the checks of cog_label_names_set. */
cog_status cog_label_names_merge(cog_context *ctx, cog_label_names *dst, const cog_label_names *src);
/* Reads a label description file into t (added to what t holds), the
 * format recognised from its first entry line:
 *  - ITK-SNAP label descriptions: IDX R G B A VIS MSH "LABEL";
 *  - 3D Slicer colour tables (.ctbl, .txt) and FreeSurfer LUTs
 *    (FreeSurferColorLUT.txt): LABEL NAME R G B A;
 *  - 3D Slicer CSV colour tables: a header line "LabelValue,Name,..." then
 *    LABEL,NAME,... lines;
 *  - cogmesh palettes: #rrggbb LABEL [NAME] (entries without a name name
 *    nothing).
 * Blank lines and comment lines ('#', for palettes a '#' not followed by
 * a hex digit) are skipped. A line of another shape, a label that appears
 * twice, or two labels with one name fail with COG_ERR_FORMAT and one
 * sentence naming the file and line. */
cog_status cog_label_names_read(cog_context *ctx, const char *path, cog_label_names *t);
/* Parses "L=NAME,L=NAME,..." (the command line's --names) into t; a name
 * runs to the next comma. */
cog_status cog_label_names_parse(cog_context *ctx, const char *list, cog_label_names *t);

/* ---- what an input says besides its labels (read_labels.c) --------------- */

/* The world frame of an input: the anatomical frame its coordinates are
 * in, as three letters toward which x, y, z grow ("RAS": right, anterior,
 * superior; "LPS"; "LAS"), another frame a NRRD space names verbatim
 * ("scanner-xyz", "3D-right-handed"), or "" where the format has none
 * (TIFF, INR, raw, PNG and other images, NIfTI without qform and sform,
 * NRRD without a space). */
typedef struct cog_image_meta {
    char frame[32];
    char frame_source[160];     /* what said so ("NIfTI sform", "NRRD space: left-posterior-superior"),
                                   or, for "", why there is none ("TIFF stacks carry no world frame") */
    cog_label_names names;      /* names the input carries: 3D Slicer segments, palette names */
    char note[320];             /* what reading did that the user should know, or "" */
} cog_image_meta;

void cog_image_meta_free(cog_image_meta *m);

/* cog_read_labels, and into *meta (zero-initialised by the call; free
 * with cog_image_meta_free, also after a failure) the input's world frame
 * and the names it carries: a 3D Slicer segmentation (.seg.nrrd: the
 * SegmentN_Name of each SegmentN_LabelValue; a multi-layer one is read
 * here, its layers combined into one label image, see flatten_layers) and
 * the names of opt->palette_path. */
cog_status cog_read_labels_meta(cog_context *ctx, const char *input, const cog_read_options *opt,
                                cog_labelgrid **out, cog_image_meta *meta);

/* Signs of the axes of frame against RAS (+1: the same direction, -1:
 * opposite): RAS (1,1,1), LPS (-1,-1,1), LAS (-1,1,1). Returns 1 for an
 * anatomical frame of three letters from R/L, A/P, S/I, else 0. */
int cog_frame_signs(const char *frame, int sign[3]);
/* Moves m from the anatomical frame `from` into `to` (both as
 * cog_frame_signs reads them): coordinates along an axis the frames
 * disagree on change sign; where an odd number of axes do (a
 * reflection), cells and facets are reordered so that cells stay
 * positively oriented and facets keep their side. COG_ERR_ARG if either
 * frame is not anatomical. */
cog_status cog_mesh_convert_frame(cog_context *ctx, cog_mesh *m, const char *from, const char *to);

/* ---- scalar images (read_labels.c) --------------------------------------- */

/* Reads input as values, not labels: a scalar image (CT intensities,
 * porosity, density) for cog_mesh_sample, in any grey format
 * cog_read_labels reads (TIFF stacks, slices, NIfTI, MetaImage, NRRD,
 * INR, raw with opt->raw_dims, 2D images), integer or floating-point
 * samples, kept as doubles (NIfTI's scl_slope/scl_inter applied). The
 * grid is placed as cog_read_labels places labels (axes mapped onto the
 * axis-aligned world grid, spacing and origin from the header, or from
 * opt's overrides); meta gets the file's world frame (zero-initialised by
 * the call; free with cog_image_meta_free, also after a failure). opt's
 * thresholds and palette are ignored. A colour image, a multi-layer
 * segmentation or a sample that is NaN or infinite fails with one
 * sentence naming the file. *out is zero-initialised by the call; free
 * with cog_scalar_grid_free. */
cog_status cog_read_values(cog_context *ctx, const char *input, const cog_read_options *opt, cog_scalar_grid *out,
                           cog_image_meta *meta);

/* Moves s from the anatomical frame `from` into `to` (as
 * cog_mesh_convert_frame moves a mesh): along an axis the frames disagree
 * on, coordinates change sign, so the values are reversed along that grid
 * axis and the origin becomes -(origin + (n-1)*spacing). COG_ERR_ARG if
 * either frame is not anatomical. */
cog_status cog_scalar_grid_convert_frame(cog_context *ctx, cog_scalar_grid *s, const char *from, const char *to);

/* Reads a palette file: one entry a line, "#rrggbb LABEL [name]". Blank
 * lines and comment lines (a '#' not followed by a hex digit, e.g. "# ...")
 * are skipped. Colours must be distinct. Free with cog_palette_free. */
cog_status cog_palette_read(cog_context *ctx, const char *path, cog_palette *pal);

/* ---- meshes as inputs (mesh_read.c, msh_reader.c, vtk_reader.cpp) ------- */

/* Point data of an input mesh: one value a point. */
#define COG_MESH_INPUT_FIELDS 32
typedef struct cog_mesh_input_field {
    char name[64];
    double *value;              /* [npoint] */
} cog_mesh_input_field;

/* A labelled mesh read from a file: the cells of its highest dimension
 * (linear tetrahedra, or triangles in the plane z = constant for a 2D
 * mesh; lower-dimensional elements such as cogmesh's boundary facets are
 * skipped), with a label per cell and the single-component point data it
 * carries (at most COG_MESH_INPUT_FIELDS). Zero-initialise; free with
 * cog_mesh_input_free. */
typedef struct cog_mesh_input {
    int32_t dim;                /* 3: tetrahedra, 2: triangles */
    cog_index npoint;
    double *xyz;                /* [3*npoint] */
    cog_index ncell;
    cog_index *cells;           /* [(dim+1)*ncell] 0-based point indices */
    int32_t *label;             /* [ncell] */
    char label_source[96];      /* where the labels came from ("cell array label", "physical tags") */
    int32_t nfield;
    cog_mesh_input_field field[COG_MESH_INPUT_FIELDS];
} cog_mesh_input;

/* 1 if path names a mesh input by its extension (.vtu, .vtk, .msh, any
 * case), else 0. */
int cog_is_mesh_path(const char *path);

/* Reads a mesh: .vtu (VTK XML) and .vtk (legacy VTK) unstructured grids
 * through the VTK plugin, the label from the integer cell array
 * label_array (NULL: "label", the one cogmesh writes); .msh (Gmsh 2.2 and
 * 4.1, ASCII) by msh_reader.c, the label from the physical tag of each
 * element (the physical group cogmesh names label_L gives L; without a
 * physical tag the elementary tag), label_array must be NULL or "label".
 * Point data: VTK point arrays of one component, Gmsh $NodeData of one
 * component (the first of each name). A file that is not such a mesh fails
 * with COG_ERR_FORMAT (COG_ERR_IO if it cannot be read) and one sentence:
 * the file, what was expected, what was found; *out is then empty. */
cog_status cog_read_mesh(cog_context *ctx, const char *path, const char *label_array, cog_mesh_input *out);
void cog_mesh_input_free(cog_mesh_input *m);

/* The Gmsh reader alone (msh_reader.c), on a file's bytes: data[size]
 * must be followed by a NUL byte (data[size] == 0); what names the file
 * in messages. */
cog_status cog_msh_parse(cog_context *ctx, const char *what, const char *data, size_t size, cog_mesh_input *out);

/* ---- mesh writers -------------------------------------------------------- */

/* Writes m as a VTK XML unstructured grid (binary, zlib): the volume cells,
 * then the boundary facets, with cell arrays "label", "label_beyond", "face"
 * and "dimension", and the face table as field data "face_labels". Written
 * under a temporary name in the target folder and renamed when complete. */
cog_status cog_write_vtu(cog_context *ctx, const char *path, const cog_mesh *m);

#ifdef __cplusplus
}
#endif
#endif
