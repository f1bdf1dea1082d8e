// vtk_reader.cpp: the extern "C" shim that reads NIfTI-1 (.nii, .nii.gz;
// vtkNIFTIImageReader), MetaImage (.mha, .mhd; vtkMetaImageReader) and NRRD
// (.nrrd, .nhdr; vtkNrrdReader) volumes, and unstructured grids (.vtu,
// vtkXMLUnstructuredGridReader; .vtk, vtkUnstructuredGridReader) as input
// meshes (cog_read_mesh), through VTK. Every exception stops
// here and becomes a cog_status with one sentence.
//
// Headers come first: NIfTI's from VTK's header reader (RequestInformation
// reads nothing else), MetaImage's and NRRD's from our own text parsers
// (meta_header.c), so that dimensions, sample type, channels, spacing and
// orientation are checked, and a truncated uncompressed file is caught,
// before VTK allocates or decodes any sample. VTK's own error and warning
// output is captured per reader object (observers of ErrorEvent and
// WarningEvent on the reader and its executive, which VTK then does not
// print), so a corrupt file yields one sentence and no console noise, and
// no process-wide VTK setting is touched.
//
// Geometry. NIfTI: the sform is taken when sform_code > 0, else the qform
// when qform_code > 0 (quaternion, qoffset and qfac = pixdim[0]), else
// spacing pixdim[1..3] at origin 0 (the standard's "method 1"). These give
// the world (RAS+) position of each voxel. MetaImage: Offset (or Origin /
// Position), ElementSpacing and TransformMatrix; NRRD: space origin and space
// directions (their lengths are the spacing), else spacings. Voxel axes that
// are flipped or permuted with respect to the world axes are mapped onto
// the axis-aligned world grid that DESIGN.md prescribes (grid axis d along
// +world axis d, origin at the voxel with the smallest coordinates), so the
// mesh lands where the image lies in the scanner's frame. An oblique
// orientation (a direction more than 1e-4 off a world axis) is refused with
// a sentence: it cannot be meshed on an axis-aligned grid without
// resampling. NIfTI's scl_slope/scl_inter are applied when slope != 0:
// scaled values must be integral to be labels, or are thresholded.
#include "shim_message.h"
#include "io_private.h"

#include <vtkCommand.h>
#include <vtkDataArray.h>
#include <vtkExecutive.h>
#include <vtkImageData.h>
#include <vtkMetaImageReader.h>
#include <vtkNIFTIImageHeader.h>
#include <vtkNIFTIImageReader.h>
#include <vtkNew.h>
#include <vtkNrrdReader.h>
#include <vtkPointData.h>
#include <vtkSmartPointer.h>
#include <vtkType.h>
#include <vtkCell.h>
#include <vtkCellData.h>
#include <vtkCellType.h>
#include <vtkCellTypes.h>
#include <vtkUnstructuredGrid.h>
#include <vtkUnstructuredGridReader.h>
#include <vtkXMLUnstructuredGridReader.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <sys/stat.h>

namespace {

using cog_shim::fail;

// Keeps the first error (or, without one, the first warning) a VTK object
// reports, reduced to its message line.
class Capture : public vtkCommand
{
  public:
    static Capture *New() { return new Capture; }
    void Execute(vtkObject *, unsigned long event, void *data) override
    {
        std::string &slot = event == vtkCommand::ErrorEvent ? error : warning;
        if (!slot.empty() || !data)
            return;
        std::string text(static_cast<const char *>(data));
        // "ERROR: In file, line N\nvtkClass (0x...): message\n\n"
        size_t end = text.find_last_not_of("\n ");
        text = end == std::string::npos ? std::string() : text.substr(0, end + 1);
        size_t nl = text.rfind('\n');
        if (nl != std::string::npos)
            text = text.substr(nl + 1);
        size_t colon = text.find("): ");
        if (colon != std::string::npos && text.compare(0, 3, "vtk") == 0)
            text = text.substr(colon + 3);
        slot = text.empty() ? "an unreadable file" : text;
    }
    bool failed() const { return !error.empty(); }
    std::string why() const { return !error.empty() ? error : !warning.empty() ? warning : "no reason given"; }
    std::string error, warning;
};

void watch(vtkAlgorithm *alg, Capture *c)
{
    alg->AddObserver(vtkCommand::ErrorEvent, c);
    alg->AddObserver(vtkCommand::WarningEvent, c);
    if (vtkExecutive *e = alg->GetExecutive()) {
        e->AddObserver(vtkCommand::ErrorEvent, c);
        e->AddObserver(vtkCommand::WarningEvent, c);
    }
}

bool value_type_of(int vtk_type, cog_value_type *t)
{
    switch (vtk_type) {
    case VTK_UNSIGNED_CHAR: *t = COG_VALUE_U8; return true;
    case VTK_SIGNED_CHAR:
    case VTK_CHAR: *t = COG_VALUE_I8; return true;
    case VTK_UNSIGNED_SHORT: *t = COG_VALUE_U16; return true;
    case VTK_SHORT: *t = COG_VALUE_I16; return true;
    case VTK_UNSIGNED_INT: *t = COG_VALUE_U32; return true;
    case VTK_INT: *t = COG_VALUE_I32; return true;
    case VTK_FLOAT: *t = COG_VALUE_F32; return true;
    case VTK_DOUBLE: *t = COG_VALUE_F64; return true;
    default: return false;
    }
}

const char *nifti_type_name(int code)
{
    switch (code) {
    case 1: return "binary (1-bit)";
    case 2: return "uint8";
    case 4: return "int16";
    case 8: return "int32";
    case 16: return "float32";
    case 32: return "complex64";
    case 64: return "float64";
    case 128: return "RGB24";
    case 256: return "int8";
    case 512: return "uint16";
    case 768: return "uint32";
    case 1024: return "int64";
    case 1280: return "uint64";
    case 1536: return "float128";
    case 1792: return "complex128";
    case 2048: return "complex256";
    case 2304: return "RGBA32";
    }
    return "unknown";
}

bool nifti_value_type(int code, cog_value_type *t)
{
    switch (code) {
    case 2: *t = COG_VALUE_U8; return true;
    case 4: *t = COG_VALUE_I16; return true;
    case 8: *t = COG_VALUE_I32; return true;
    case 16: *t = COG_VALUE_F32; return true;
    case 64: *t = COG_VALUE_F64; return true;
    case 256: *t = COG_VALUE_I8; return true;
    case 512: *t = COG_VALUE_U16; return true;
    case 768: *t = COG_VALUE_U32; return true;
    }
    return false;
}

cog_status check_file(cog_context *ctx, const char *path, const char *what, long long *size)
{
    struct stat sb;
    if (stat(path, &sb) != 0)
        return fail(ctx, COG_ERR_IO, std::string(path) + ": cannot open the file: " + std::strerror(errno));
    if (!S_ISREG(sb.st_mode))
        return fail(ctx, COG_ERR_IO, std::string(path) + ": expected a " + what + " file, found a directory or special file");
    if (sb.st_size == 0)
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected a " + what + " file, found an empty file");
    *size = (long long)sb.st_size;
    return COG_OK;
}

bool ends_with_gz(const char *path)
{
    size_t n = std::strlen(path);
    return n > 3 && (std::strcmp(path + n - 3, ".gz") == 0 || std::strcmp(path + n - 3, ".GZ") == 0);
}

// The NIfTI header (through VTK) as a volume header, checked.
cog_status nifti_header(cog_context *ctx, const char *path, vtkNIFTIImageReader *r, Capture *cap,
                        cog_volume_header *h)
{
    r->UpdateInformation();
    vtkNIFTIImageHeader *hd = cap->failed() ? nullptr : r->GetNIFTIHeader();
    if (!hd)
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected a NIfTI-1 file, found one VTK cannot read (" +
                    cap->why() + ")");
    cog_volume_header_init(h);
    int code = hd->GetDataType();
    if (!nifti_value_type(code, &h->type))
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected uint8, int8, uint16, int16, uint32, int32, "
                    "float32 or float64 samples, found datatype " + std::to_string(code) + " (" +
                    nifti_type_name(code) + ")");
    long long nd = (long long)hd->GetDim(0);
    if (nd < 1 || nd > 7)
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected dim[0] from 1 to 7, found " + std::to_string(nd));
    for (int d = 4; d <= nd; d++)
        if (hd->GetDim(d) > 1)
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected a single 3D volume, found " +
                        std::to_string((long long)hd->GetDim(d)) + (d == 4 ? " time points" : " values per voxel") +
                        " (dim[" + std::to_string(d) + "])");
    for (int d = 0; d < 3; d++) {
        h->n[d] = d < nd ? (int64_t)hd->GetDim(d + 1) : 1;
        h->spacing[d] = d < nd ? hd->GetPixDim(d + 1) : 1.0;
    }
    if (hd->GetXYZTUnits() % 8 == 3)
        std::snprintf(h->unit, sizeof h->unit, "micron");
    else if (hd->GetXYZTUnits() % 8 == 2)
        std::snprintf(h->unit, sizeof h->unit, "mm");
    else if (hd->GetXYZTUnits() % 8 == 1)
        std::snprintf(h->unit, sizeof h->unit, "m");
    double slope = hd->GetSclSlope(), inter = hd->GetSclInter();
    if (slope != 0 && std::isfinite(slope)) {
        h->slope = slope;
        h->inter = inter;
    }
    cog_status st = cog_volume_check(ctx, path, h);
    if (st != COG_OK)
        return st;
    if (hd->GetSFormCode() > 0) {
        double row[3][4];
        hd->GetSRowX(row[0]);
        hd->GetSRowY(row[1]);
        hd->GetSRowZ(row[2]);
        for (int a = 0; a < 3; a++) {
            double len = 0;
            for (int c = 0; c < 3; c++)
                len += row[c][a] * row[c][a];
            len = std::sqrt(len);
            // The sform carries the spacing in its column lengths.
            if (!(len > 0) || !std::isfinite(len))
                return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected an invertible sform, found column " +
                            std::to_string(a) + " of length " + std::to_string(len));
            if (a < nd)
                h->spacing[a] = len;
            for (int c = 0; c < 3; c++)
                h->axis[a][c] = row[c][a] / len;
        }
        for (int c = 0; c < 3; c++)
            h->origin[c] = row[c][3];
    } else if (hd->GetQFormCode() > 0) {
        double b = hd->GetQuaternB(), c = hd->GetQuaternC(), d = hd->GetQuaternD();
        // a = sqrt(1 - b^2 - c^2 - d^2) loses all precision near a rotation
        // by pi (b, c, d are stored as floats): below 1e-7 take a = 0 and
        // renormalise (b, c, d), as the NIfTI reference code does.
        double a2 = 1.0 - (b * b + c * c + d * d), a = 0;
        if (a2 < 1e-7) {
            double s = 1.0 / std::sqrt(b * b + c * c + d * d);
            b *= s, c *= s, d *= s;
        } else {
            a = std::sqrt(a2);
        }
        double R[3][3] = {{a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)},
                          {2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b)},
                          {2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b}};
        double qfac = hd->GetPixDim(0) < 0 ? -1.0 : 1.0;
        for (int ax = 0; ax < 3; ax++)
            for (int comp = 0; comp < 3; comp++)
                h->axis[ax][comp] = R[comp][ax] * (ax == 2 ? qfac : 1.0);
        h->origin[0] = hd->GetQOffsetX();
        h->origin[1] = hd->GetQOffsetY();
        h->origin[2] = hd->GetQOffsetZ();
    }
    return cog_volume_check(ctx, path, h);
}

// VTK 9.1's vtkNrrdReader takes a first axis of at most 9 samples for the
// components of a vector (NRRD does not tell them apart without "kinds",
// which it ignores): a 5 x 7 x 3 volume comes back as 7 x 3 x 1 tuples of 5
// components. Those are the same samples in the same order, so with
// vector_first such an image is taken as the volume its header describes.
cog_status samples_of(cog_context *ctx, const char *path, vtkImageData *img, const cog_volume_header *h,
                      bool vector_first, const void **data)
{
    vtkDataArray *a = img ? img->GetPointData()->GetScalars() : nullptr;
    int dims[3] = {0, 0, 0};
    if (img)
        img->GetDimensions(dims);
    cog_value_type t;
    bool as_vector = vector_first && a && h->n[0] <= 9 && a->GetNumberOfComponents() == h->n[0] &&
                     dims[0] == h->n[1] && dims[1] == h->n[2] && dims[2] == 1;
    if (!a || (a->GetNumberOfComponents() != 1 && !as_vector) || !value_type_of(a->GetDataType(), &t) ||
        t != h->type ||
        (!as_vector && (dims[0] != h->n[0] || dims[1] != h->n[1] || dims[2] != h->n[2])))
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected the " + std::to_string((long long)h->n[0]) +
                    " x " + std::to_string((long long)h->n[1]) + " x " + std::to_string((long long)h->n[2]) + " " +
                    cog_value_type_name(h->type) + " samples its header describes, found other data");
    *data = a->GetVoidPointer(0);
    return COG_OK;
}

cog_status read_nifti(cog_context *ctx, const char *path, const cog_read_options *opt, cog_labelgrid **out)
{
    long long size = 0;
    cog_status st = check_file(ctx, path, "NIfTI", &size);
    if (st != COG_OK)
        return st;
    vtkNew<vtkNIFTIImageReader> r;
    vtkNew<Capture> cap;
    watch(r, cap);
    r->SetFileName(path);
    cog_volume_header h;
    st = nifti_header(ctx, path, r, cap, &h);
    if (st != COG_OK)
        return st;
    vtkNIFTIImageHeader *hd = r->GetNIFTIHeader();
    long long offset = (long long)hd->GetVoxOffset();
    // Compressed, the file bounds what it expands to (deflate: 1032 times).
    if (ends_with_gz(path) && (double)size * 1032.0 + 64.0 < (double)cog_volume_bytes(&h))
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected " + std::to_string(cog_volume_bytes(&h)) +
                    " bytes of samples, found " + std::to_string(size) +
                    " bytes of compressed data, too few to hold them (truncated file)");
    if (!ends_with_gz(path) && (unsigned long long)size < (unsigned long long)offset + cog_volume_bytes(&h))
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected " + std::to_string(cog_volume_bytes(&h)) +
                    " bytes of samples after the " + std::to_string(offset) + "-byte header, found " +
                    std::to_string(size > offset ? size - offset : 0) + " (truncated file)");
    r->Update();
    if (cap->failed())
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected readable samples, found " + cap->why());
    // VTK stores the slices of a left-handed (qfac = -1) file in reverse
    // order, so that its (i,j,k) is right-handed: undo that here.
    if (r->GetQFac() < 0) {
        for (int c = 0; c < 3; c++) {
            h.origin[c] += (double)(h.n[2] - 1) * h.spacing[2] * h.axis[2][c];
            h.axis[2][c] = -h.axis[2][c];
        }
    }
    const void *data = nullptr;
    st = samples_of(ctx, path, r->GetOutput(), &h, false, &data);
    if (st != COG_OK)
        return st;
    return cog_volume_to_grid(ctx, path, &h, data, opt, out);
}

cog_status read_text_format(cog_context *ctx, const char *path, cog_medical_format fmt, const cog_read_options *opt,
                            cog_labelgrid **out)
{
    cog_text_header th;
    cog_status st = fmt == COG_MEDICAL_META ? cog_meta_header_read(ctx, path, &th) : cog_nrrd_header_read(ctx, path, &th);
    if (st != COG_OK)
        return st;
    vtkSmartPointer<vtkImageReader2> r;
    if (fmt == COG_MEDICAL_META)
        r = vtkSmartPointer<vtkMetaImageReader>::New();
    else
        r = vtkSmartPointer<vtkNrrdReader>::New();
    vtkNew<Capture> cap;
    watch(r, cap);
    r->SetFileName(path);
    r->Update();
    const char *what = fmt == COG_MEDICAL_META ? "MetaImage" : "NRRD";
    if (cap->failed())
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected a readable " + what + " volume, found " +
                    cap->why());
    const void *data = nullptr;
    st = samples_of(ctx, path, r->GetOutput(), &th.vol, fmt == COG_MEDICAL_NRRD, &data);
    if (st != COG_OK)
        return st;
    // VTK 9.1's vtkNrrdReader swaps raw samples into host order but leaves
    // gzip-encoded ones in file order.
    if (fmt == COG_MEDICAL_NRRD && th.compressed && th.vol.big_endian != cog_host_big_endian())
        cog_swap_bytes(const_cast<void *>(data), cog_volume_bytes(&th.vol) / cog_value_size(th.vol.type),
                       cog_value_size(th.vol.type));
    return cog_volume_to_grid(ctx, path, &th.vol, data, opt, out);
}

// An unstructured grid as an input mesh: its tetrahedra (else its
// triangles, which must lie in one plane z = constant), the integer cell
// array `label`, and the point arrays of one component. Lower-dimensional
// cells (cogmesh's boundary facets) are skipped; other cells of the
// cells' dimension are refused.
cog_status read_mesh(cog_context *ctx, const char *path, const char *label, cog_mesh_input *out)
{
    bool xml = std::strlen(path) > 4 && (std::strcmp(path + std::strlen(path) - 4, ".vtu") == 0 ||
                                         std::strcmp(path + std::strlen(path) - 4, ".VTU") == 0);
    const char *what = xml ? "VTK XML unstructured grid (.vtu)" : "legacy VTK unstructured grid (.vtk)";
    long long size = 0;
    cog_status st = check_file(ctx, path, what, &size);
    if (st != COG_OK)
        return st;
    vtkNew<Capture> cap;
    vtkSmartPointer<vtkUnstructuredGrid> grid;
    if (xml) {
        vtkNew<vtkXMLUnstructuredGridReader> r;
        watch(r, cap);
        if (!r->CanReadFile(path))
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected a " + what + ", found another file");
        r->SetFileName(path);
        r->Update();
        grid = r->GetOutput();
    } else {
        vtkNew<vtkUnstructuredGridReader> r;
        watch(r, cap);
        r->SetFileName(path);
        if (!r->IsFileUnstructuredGrid())
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected a " + what +
                        ", found another file (" + (cap->failed() ? cap->why() : "another dataset type") + ")");
        r->Update();
        grid = r->GetOutput();
    }
    if (cap->failed() || !grid)
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected a readable " + what + ", found " + cap->why());
    vtkIdType np = grid->GetNumberOfPoints(), nc = grid->GetNumberOfCells();
    if (np > (vtkIdType)COG_INDEX_MAX || nc > (vtkIdType)COG_INDEX_MAX)
        return fail(ctx, COG_ERR_LIMIT, std::string(path) + ": expected at most " + std::to_string(COG_INDEX_MAX) +
                    " points and cells, found " + std::to_string((long long)np) + " points and " +
                    std::to_string((long long)nc) + " cells");
    vtkIdType ntet = 0, ntri = 0;
    for (vtkIdType c = 0; c < nc; c++) {
        int t = grid->GetCellType(c);
        ntet += t == VTK_TETRA;
        ntri += t == VTK_TRIANGLE;
    }
    int dim = ntet > 0 ? 3 : 2;
    int want = dim == 3 ? VTK_TETRA : VTK_TRIANGLE;
    if (ntet == 0 && ntri == 0)
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected tetrahedra or triangles, found " +
                    std::to_string((long long)nc) + " cells of neither kind");
    for (vtkIdType c = 0; c < nc; c++) {
        int t = grid->GetCellType(c);
        if (t != want && t != VTK_EMPTY_CELL && grid->GetCell(c)->GetCellDimension() >= dim)
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected linear " +
                        (dim == 3 ? "tetrahedra" : "triangles") + " as cells, found cell " +
                        std::to_string((long long)c) + " of VTK type " + std::to_string(t) + " (" +
                        vtkCellTypes::GetClassNameFromTypeId(t) + ")");
    }
    vtkDataArray *lab = grid->GetCellData()->GetArray(label);
    if (!lab || lab->GetNumberOfComponents() != 1 || lab->GetNumberOfTuples() != nc) {
        std::string names;
        for (int a = 0; a < grid->GetCellData()->GetNumberOfArrays(); a++) {
            const char *n = grid->GetCellData()->GetArrayName(a);
            names += std::string(names.empty() ? "" : ", ") + "\"" + (n ? n : "") + "\"";
        }
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected a cell array \"" + label +
                    "\" of one value a cell with the labels, found " +
                    (names.empty() ? std::string("no cell arrays") : "the cell arrays " + names));
    }
    vtkIdType ncell = dim == 3 ? ntet : ntri;
    int K = dim + 1;
    out->dim = dim;
    out->npoint = (cog_index)np;
    out->ncell = (cog_index)ncell;
    out->xyz = static_cast<double *>(std::malloc(sizeof(double) * 3 * (size_t)(np > 0 ? np : 1)));
    out->cells = static_cast<cog_index *>(std::malloc(sizeof(cog_index) * (size_t)K * (size_t)ncell));
    out->label = static_cast<int32_t *>(std::malloc(sizeof(int32_t) * (size_t)ncell));
    if (!out->xyz || !out->cells || !out->label)
        throw std::bad_alloc();
    for (vtkIdType i = 0; i < np; i++)
        grid->GetPoint(i, out->xyz + 3 * (size_t)i);
    for (vtkIdType i = 0; i < 3 * np; i++)
        if (!std::isfinite(out->xyz[i]))
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected finite point coordinates, found " +
                        std::to_string(out->xyz[i]) + " at point " + std::to_string((long long)(i / 3)));
    if (dim == 2)
        for (vtkIdType i = 0; i < np; i++)
            if (out->xyz[3 * (size_t)i + 2] != out->xyz[2])
                return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected tetrahedra, or triangles in one "
                            "plane z = constant (a 2D mesh), found triangles at z = " + std::to_string(out->xyz[2]) +
                            " and z = " + std::to_string(out->xyz[3 * (size_t)i + 2]));
    vtkIdType w = 0;
    vtkNew<vtkIdList> ids;
    for (vtkIdType c = 0; c < nc; c++) {
        if (grid->GetCellType(c) != want)
            continue;
        grid->GetCellPoints(c, ids);
        for (int k = 0; k < K; k++)
            out->cells[(size_t)K * w + k] = (cog_index)ids->GetId(k);
        double v = lab->GetComponent(c, 0);
        if (!(v == std::floor(v)) || v < INT32_MIN || v > INT32_MAX)
            return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": expected integer labels in the cell array \"" +
                        label + "\", found " + std::to_string(v) + " at cell " + std::to_string((long long)c));
        out->label[w++] = (int32_t)v;
    }
    std::snprintf(out->label_source, sizeof out->label_source, "cell array %.60s", label);
    vtkPointData *pd = grid->GetPointData();
    for (int a = 0; a < pd->GetNumberOfArrays() && out->nfield < COG_MESH_INPUT_FIELDS; a++) {
        vtkDataArray *d = pd->GetArray(a);
        const char *n = pd->GetArrayName(a);
        if (!d || !n || !n[0] || d->GetNumberOfComponents() != 1 || d->GetNumberOfTuples() != np)
            continue;
        double *v = static_cast<double *>(std::malloc(sizeof(double) * (size_t)(np > 0 ? np : 1)));
        if (!v)
            throw std::bad_alloc();
        for (vtkIdType i = 0; i < np; i++)
            v[i] = d->GetComponent(i, 0);
        cog_mesh_input_field &f = out->field[out->nfield++];
        std::snprintf(f.name, sizeof f.name, "%.63s", n);
        f.value = v;
    }
    return COG_OK;
}

} // namespace

extern "C" cog_status cog_vtk_read_mesh(cog_context *ctx, const char *path, const char *label_array,
                                        cog_mesh_input *out)
{
    std::memset(out, 0, sizeof *out);
    cog_status st;
    try {
        st = read_mesh(ctx, path, label_array ? label_array : "label", out);
    } catch (const std::bad_alloc &) {
        st = fail(ctx, COG_ERR_NOMEM, std::string(path) + ": out of memory while reading the mesh");
    } catch (const std::exception &e) {
        st = fail(ctx, COG_ERR_FORMAT, std::string(path) + ": cannot be read: " + e.what());
    } catch (...) {
        st = fail(ctx, COG_ERR_INTERNAL, std::string(path) + ": unexpected failure while reading");
    }
    if (st != COG_OK) {
        std::free(out->xyz);
        std::free(out->cells);
        std::free(out->label);
        for (int32_t f = 0; f < out->nfield; f++)
            std::free(out->field[f].value);
        std::memset(out, 0, sizeof *out);
    }
    return st;
}

extern "C" cog_status cog_vtk_read_volume(cog_context *ctx, const char *path, cog_medical_format fmt,
                                          const cog_read_options *opt, cog_labelgrid **out)
{
    *out = nullptr;
    try {
        return fmt == COG_MEDICAL_NIFTI ? read_nifti(ctx, path, opt, out) : read_text_format(ctx, path, fmt, opt, out);
    } catch (const std::bad_alloc &) {
        return fail(ctx, COG_ERR_NOMEM, std::string(path) + ": out of memory while reading the volume");
    } catch (const std::exception &e) {
        return fail(ctx, COG_ERR_FORMAT, std::string(path) + ": cannot be read: " + e.what());
    } catch (...) {
        return fail(ctx, COG_ERR_INTERNAL, std::string(path) + ": unexpected failure while reading");
    }
}
