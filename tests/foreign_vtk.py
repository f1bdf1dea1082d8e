"""Volumes written by VTK's own writers (python3-vtk9), read by cogmesh.

cogmesh reads, of the formats VTK writes, MetaImage and NIfTI (not .vti or
legacy .vtk images). VTK defines voxel (i,j,k) of an image at origin +
(i*sx, j*sy, k*sz); vtkMetaImageWriter writes that as Offset and
ElementSpacing, in the LPS world MetaImage files are in (ITK's).
vtkNIFTIImageWriter maps those data coordinates through its qform or sform
matrix M into NIfTI's RAS world: world = M (origin + (i*sx, j*sy, k*sz)),
Cases: MetaImage compressed (.mha) and as a header with a raw file
(.mhd), also moved to RAS with --world ras; NIfTI with a rotation as
qform, and a left-handed permutation as sform.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import foreign_common as fc  # noqa: E402

np, vtk = fc.require(["numpy", "vtk"], ["python3-numpy", "python3-vtk9"])
from vtk.util import numpy_support  # noqa: E402

checks = fc.Checks()
out = fc.scratch("cogmesh_foreign_vtk")

dims = (17, 14, 12)
spacing = (0.6, 0.9, 2.0)
origin = (-12.5, 30.0, 4.0)
blocks = {9: ((2, 3, 2), (6, 7, 5)), 1200: ((10, 6, 5), (15, 11, 9)), 3: ((7, 1, 7), (10, 4, 10))}


def image(vtk_type, np_type):
    """A vtkImageData with each label's block (VTK indices, inclusive)."""
    a = np.zeros(dims[::-1], np_type)        # VTK's x runs fastest
    for label, (lo, hi) in blocks.items():
        a[lo[2]:hi[2] + 1, lo[1]:hi[1] + 1, lo[0]:hi[0] + 1] = label
    img = vtk.vtkImageData()
    img.SetDimensions(*dims)
    img.SetSpacing(*spacing)
    img.SetOrigin(*origin)
    img.GetPointData().SetScalars(numpy_support.numpy_to_vtk(a.ravel(), deep=1, array_type=vtk_type))
    v, c = np.unique(a, return_counts=True)
    return img, {int(x): int(n) for x, n in zip(v, c)}


def vtk_grid():
    """VTK's index -> data coordinates (origin + index * spacing)."""
    m = np.diag(list(spacing) + [1.0])
    m[:3, 3] = origin
    return m


def check(name, to_world, frame, counts, *opts):
    path = os.path.join(out, name)
    fc.check_info(checks, name + " " + " ".join(opts), fc.info(path, *opts), to_world, list(dims), frame=frame,
                  counts=counts)
    got = fc.mesh_labels(path, os.path.join(out, name.split(".")[0] + "_".join(opts).replace("-", "") + ".vtu"),
                         *opts)
    fc.check_blocks(checks, name + " " + " ".join(opts), got, to_world, blocks)


img, counts = image(vtk.VTK_UNSIGNED_SHORT, np.uint16)
for name, compress in (("meta.mha", True), ("meta.mhd", False)):
    w = vtk.vtkMetaImageWriter()
    w.SetFileName(os.path.join(out, name))
    w.SetCompression(compress)
    w.SetInputData(img)
    w.Write()
    with open(os.path.join(out, name), "rb") as f:
        head = f.read(600)
    checks.ok((b"CompressedData = True" in head) == compress and b"Offset = -12.5 30 4" in head,
              "%s: vtkMetaImageWriter wrote an unexpected header: %r" % (name, head[:300]))
    check(name, vtk_grid(), "LPS", counts)
checks.ok(os.path.exists(os.path.join(out, "meta.raw")), "meta.mhd: no raw file beside it")
# LPS to RAS turns x and y.
check("meta.mha", np.diag([-1.0, -1.0, 1.0, 1.0]) @ vtk_grid(), "RAS", counts, "--world", "ras")

# NIfTI: as qform a rotation (VTK's qform matrix is one: a reflection in it
# is dropped on writing, VTK takes handedness from qfac), x <- -y, y <- x,
# plus a shift; as sform a left-handed permutation, z flipped as well.
img, counts = image(vtk.VTK_SHORT, np.int16)
rotation = np.array([[0, -1, 0, 5], [1, 0, 0, -3], [0, 0, 1, 7], [0, 0, 0, 1]], float)
reflection = np.array([[0, -1, 0, 5], [1, 0, 0, -3], [0, 0, -1, 7], [0, 0, 0, 1]], float)
for name, setter, M in (("vtk_qform.nii.gz", "SetQFormMatrix", rotation), ("vtk_sform.nii", "SetSFormMatrix", reflection)):
    mat = vtk.vtkMatrix4x4()
    mat.DeepCopy(tuple(M.ravel()))
    w = vtk.vtkNIFTIImageWriter()
    w.SetFileName(os.path.join(out, name))
    w.SetInputData(img)
    getattr(w, setter)(mat)
    w.Write()
    check(name, M @ vtk_grid(), "RAS", counts)

checks.finish()
