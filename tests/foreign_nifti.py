"""NIfTI-1 files written by nibabel (python3-nibabel), read by cogmesh.

nibabel defines where voxel (i,j,k) lies: the sform when sform_code > 0,
else the qform (quaternion, offset and qfac) when qform_code > 0, both in
the file's spatial unit and in NIfTI's RAS world; without either, NIfTI's
method 1 puts it at (i*pixdim1, j*pixdim2, k*pixdim3). The ground truth of
each case is that matrix as nibabel reads it back from the written file
(sform and qform are stored as float32 and a quaternion, so what the file
holds is the truth, not the matrix asked for). Cases: flipped axes (LAS),
permuted ones (a sagittal acquisition), qform only with qfac = -1 and an
sform present but switched off, sform over a disagreeing qform, method 1,
units (m, micron, unknown), label types (uint8, int8, int16, uint16, int32,
float32, float64, a scaled uint8), plain and gzip-compressed, big-endian,
a 4D file with one time point, a 2D image; refusals of a 4D series and
an oblique sform.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import foreign_common as fc  # noqa: E402

nib, np = fc.require(["nibabel", "numpy"], ["python3-nibabel", "python3-numpy"])
checks = fc.Checks()
out = fc.scratch("cogmesh_foreign_nifti")


def affine(cols, origin):
    """4 x 4 from the world vectors of file axes i, j, k and the origin."""
    a = np.eye(4)
    a[:3, :3] = np.array(cols, float).T
    a[:3, 3] = origin
    return a


def volume(dims, blocks, dtype, values=None):
    """Zeros with each label's block filled (file indices, inclusive)."""
    d = np.zeros(dims, dtype)
    for label, (lo, hi) in blocks.items():
        v = values[label] if values else label
        d[lo[0]:hi[0] + 1, lo[1]:hi[1] + 1, lo[2]:hi[2] + 1] = v
    return d


def qform(h):
    """The qform as the standard defines it (nifti1.h; its reference code
    nifti_quatern_to_mat44 takes a = 0 when 1 - b^2 - c^2 - d^2 < 1e-7, the
    float32 rounding of a rotation by pi, where nibabel's get_qform keeps
    the square root of that rounding, a rotation by some 1e-4 rad), from
    the quaternion fields nibabel wrote."""
    b, c, d = (float(h[k]) for k in ("quatern_b", "quatern_c", "quatern_d"))
    a = 1.0 - (b * b + c * c + d * d)
    if a < 1e-7:
        s = 1.0 / np.sqrt(b * b + c * c + d * d)
        b, c, d, a = b * s, c * s, d * s, 0.0
    else:
        a = np.sqrt(a)
    r = np.array([[a * a + b * b - c * c - d * d, 2 * (b * c - a * d), 2 * (b * d + a * c)],
                  [2 * (b * c + a * d), a * a + c * c - b * b - d * d, 2 * (c * d - a * b)],
                  [2 * (b * d - a * c), 2 * (c * d + a * b), a * a + d * d - c * c - b * b]])
    qfac = -1.0 if h["pixdim"][0] < 0 else 1.0
    zooms = np.array([h["pixdim"][1], h["pixdim"][2], h["pixdim"][3] * qfac], float)
    m = np.eye(4)
    m[:3, :3] = r * zooms
    m[:3, 3] = [float(h["qoffset_x"]), float(h["qoffset_y"]), float(h["qoffset_z"])]
    return m


def counts_of(d):
    v, c = np.unique(d, return_counts=True)
    return {int(a): int(n) for a, n in zip(v, c)}


def truth(path):
    """nibabel's own reading of the written file: (index -> world, unit,
    frame)."""
    h = nib.load(path).header
    unit = {"mm": "mm", "meter": "m", "micron": "micron", "unknown": ""}[h.get_xyzt_units()[0]]
    if h["sform_code"] > 0:
        return h.get_sform(), unit, "RAS"
    if h["qform_code"] > 0:
        return qform(h), unit, "RAS"
    z = h.get_zooms()
    return np.diag([z[0], z[1], z[2] if len(z) > 2 else 1.0, 1.0]), unit, "none"


def case(name, data, blocks, setup, counts=None, dims2=False):
    """Writes data through setup(image), then checks info and the mesh."""
    path = os.path.join(out, name)
    img = nib.Nifti1Image(data, np.eye(4))
    setup(img)
    nib.save(img, path)
    to_world, unit, frame = truth(path)
    dims = list(data.shape[:3]) + [1] * (3 - min(3, data.ndim))
    js = fc.info(path)
    if counts is None:
        counts = {0: int(np.prod(dims)) - sum(int(np.prod(np.array(hi) - np.array(lo) + 1))
                                                for lo, hi in blocks.values())}
        for label, (lo, hi) in blocks.items():
            counts[label] = int(np.prod(np.array(hi) - np.array(lo) + 1))
    fc.check_info(checks, name, js, to_world, dims, unit=unit, frame=frame, counts=counts)
    got = fc.mesh_labels(path, os.path.join(out, name.split(".")[0] + ".vtu"))
    fc.check_blocks(checks, name, got, to_world, blocks, dims2=dims2)


def forms(sform=None, scode=0, qform=None, qcode=0, units="mm", zooms=None, endian=None):
    """A setup that writes the given sform and qform with their codes."""
    # Through the image's own calls, which keep its affine in step with the
    # header (nibabel would otherwise write its affine over the forms on save).
    def setup(img):
        if zooms is not None:
            img.header.set_zooms(zooms)
        img.set_qform(qform, code=qcode)
        img.set_sform(sform, code=scode)
        img.header.set_xyzt_units(units)
    return setup


# Blocks of 4 to 6 voxels a side, each of another shape, one voxel or more
# from each other and from the faces of the box.
dims = (18, 15, 13)
blocks = {1: ((2, 3, 2), (5, 7, 6)), 2: ((10, 8, 5), (15, 12, 9)), 3: ((7, 1, 8), (10, 4, 11))}

# Right-anterior-superior, as an aligned scan: sform only.
ras = affine([[0.7, 0, 0], [0, 1.1, 0], [0, 0, 2.5]], [-30, 12.5, 7])
case("ras_u8.nii.gz", volume(dims, blocks, np.uint8), blocks, forms(sform=ras, scode=1))

# Radiological (LAS): x flipped, the qform the same (qfac = -1), int16 labels with a negative one.
las = affine([[-0.9, 0, 0], [0, 1.3, 0], [0, 0, 1.7]], [55, -20, -8])
b = {-3: blocks[1], 300: blocks[2], 1: blocks[3]}
case("las_i16.nii", volume(dims, b, np.int16), b, forms(sform=las, scode=1, qform=las, qcode=1))

# A sagittal acquisition: i runs toward superior, j toward left, k toward posterior.
perm = affine([[0, 0, 1.5], [-0.6, 0, 0], [0, -2.2, 0]], [40, -10, 5])
b = {1000: blocks[1], 7: blocks[2], 65535: blocks[3]}
case("sagittal_u16.nii.gz", volume(dims, b, np.uint16), b, forms(sform=perm, scode=2, qform=perm, qcode=1))

# qform only, left-handed (qfac = -1) and permuted; an sform is stored but its code is 0.
q = affine([[0, 0.8, 0], [1.2, 0, 0], [0, 0, 2.0]], [-5, 3, 100])
decoy = affine([[5, 0, 0], [0, 5, 0], [0, 0, 5]], [1000, 1000, 1000])
case("qform_only.nii.gz", volume(dims, blocks, np.uint8), blocks, forms(sform=decoy, scode=0, qform=q, qcode=1))

# qform only, a proper rotation (i -> +y, j -> -x) with right-handed qfac.
q = affine([[0, 0.5, 0], [-0.75, 0, 0], [0, 0, 1.25]], [10, -10, 0])
case("qform_rot.nii", volume(dims, blocks, np.uint8), blocks, forms(qform=q, qcode=1))

# sform and qform disagree: the sform wins.
q = affine([[1, 0, 0], [0, 1, 0], [0, 0, 1]], [-500, -500, -500])
s = affine([[0.6, 0, 0], [0, -0.6, 0], [0, 0, 1.8]], [3, 4, 5])
case("sform_over_qform.nii.gz", volume(dims, blocks, np.uint8), blocks, forms(sform=s, scode=1, qform=q, qcode=1))

# Neither: method 1, pixdim scaling from 0, in no anatomical frame.
case("method1.nii.gz", volume(dims, blocks, np.uint8), blocks, forms(zooms=(0.5, 0.75, 3.0)))

# Units: the coordinates are in the file's unit, which cogmesh reports.
m = affine([[0.0008, 0, 0], [0, 0.0008, 0], [0, 0, 0.002]], [0.01, -0.02, 0.03])
case("metres.nii.gz", volume(dims, blocks, np.uint8), blocks, forms(sform=m, scode=1, units="meter"))
um = affine([[-0.35, 0, 0], [0, 0.35, 0], [0, 0, 1.0]], [100, 200, 300])
case("microns.nii.gz", volume(dims, blocks, np.uint8), blocks, forms(sform=um, scode=1, units="micron"))
case("unknown_unit.nii.gz", volume(dims, blocks, np.uint8), blocks, forms(sform=ras, scode=1, units="unknown"))

# Label types.
b = {-1: blocks[1], 100: blocks[2], -128: blocks[3]}
case("i8.nii.gz", volume(dims, b, np.int8), b, forms(sform=las, scode=1))
b = {70000: blocks[1], -70000: blocks[2], 2: blocks[3]}
case("i32.nii.gz", volume(dims, b, np.int32), b, forms(sform=perm, scode=1))
b = {2: blocks[1], 5: blocks[2], 40000: blocks[3]}
case("f32.nii.gz", volume(dims, b, np.float32), b, forms(sform=ras, scode=1))
case("f64.nii", volume(dims, b, np.float64), b, forms(sform=perm, scode=1))

# Scaled samples: raw uint8 1, 2, 3 with scl_slope 3 are labels 3, 6, 9.
b = {3: blocks[1], 6: blocks[2], 9: blocks[3]}


# nibabel rescales an array on save, so the header (with the slope) goes
# through nibabel's own header writer and the raw samples follow it.
raw = volume(dims, blocks, np.uint8)
img = nib.Nifti1Image(raw, np.eye(4))
forms(sform=ras, scode=1)(img)
hdr = img.header.copy()
hdr.set_data_dtype(np.uint8)
hdr.set_slope_inter(3.0, 0.0)
hdr["vox_offset"] = 352
img_path = os.path.join(out, "scaled_u8.nii")
with open(img_path, "wb") as f:
    hdr.write_to(f)     # the 348 bytes and the 4 of the extension flag
    f.write(raw.tobytes(order="F"))
back = nib.load(img_path)
checks.ok(back.dataobj.slope == 3.0 and np.array_equal(np.asarray(back.dataobj), volume(dims, b, np.uint8)),
          "scaled_u8.nii: nibabel does not read raw 1..3 scaled by 3 back (slope %s)" % back.dataobj.slope)
fc.check_info(checks, "scaled_u8.nii", fc.info(img_path), back.header.get_sform(), list(dims), unit="mm",
              frame="RAS", counts=counts_of(volume(dims, b, np.uint8)))
fc.check_blocks(checks, "scaled_u8.nii", fc.mesh_labels(img_path, os.path.join(out, "scaled_u8.vtu")),
                back.header.get_sform(), b)


# Big-endian header and samples.
def big_endian(name, data, b, to):
    path = os.path.join(out, name)
    hdr = nib.Nifti1Header(endianness=">")
    hdr.set_data_dtype(data.dtype.newbyteorder(">"))
    img = nib.Nifti1Image(data.astype(data.dtype.newbyteorder(">")), None, header=hdr)
    img.header.set_sform(to, code=1)
    img.header.set_qform(to, code=1)
    img.header.set_xyzt_units("mm")
    nib.save(img, path)
    with open(path, "rb") if not name.endswith(".gz") else __import__("gzip").open(path, "rb") as f:
        checks.ok(f.read(4) == b"\x00\x00\x01\x5c", "%s: nibabel did not write a big-endian header" % name)
    t, _, _ = truth(path)
    fc.check_info(checks, name, fc.info(path), t, list(data.shape), unit="mm", frame="RAS")
    fc.check_blocks(checks, name, fc.mesh_labels(path, os.path.join(out, name.split(".")[0] + ".vtu")), t, b)


b = {1000: blocks[1], -7: blocks[2], 12: blocks[3]}
big_endian("big_i16.nii", volume(dims, b, np.int16), b, las)
big_endian("big_i16.nii.gz", volume(dims, b, np.int16), b, perm)

# A 4D file with one time point is a volume.
case("one_frame.nii.gz", volume(dims, blocks, np.uint8)[..., None], blocks, forms(sform=las, scode=1))

# A 2D image (dim[0] = 2) with x flipped: a triangle mesh at z = the sform's offset.
d2 = np.zeros((14, 11), np.uint8)
d2[2:5, 3:6] = 1
d2[8:11, 6:8] = 2
flat = affine([[-0.9, 0, 0], [0, 1.3, 0], [0, 0, 1.0]], [55, -20, -8])
b2 = {1: ((2, 3, 0), (4, 5, 0)), 2: ((8, 6, 0), (10, 7, 0))}
case("flat.nii.gz", d2, b2, forms(sform=flat, scode=1), dims2=True)
js = fc.info(os.path.join(out, "flat.nii.gz"))
checks.ok(js is not None and js["dimension"] == 2, "flat.nii.gz: expected a 2D image")

# Refusals: one sentence, exit 1, nothing written.
series = np.zeros(dims + (3,), np.uint8)
img = nib.Nifti1Image(series, ras)
nib.save(img, os.path.join(out, "series.nii.gz"))
fc.expect_refusal(checks, "series.nii.gz", [os.path.join(out, "series.nii.gz"), "-o", os.path.join(out, "series.vtu")],
                  "series.nii.gz: expected a single 3D volume, found 3 time points")
c, s_ = np.cos(0.3), np.sin(0.3)
oblique = affine([[c, s_, 0], [-s_, c, 0], [0, 0, 1]], [0, 0, 0])
img = nib.Nifti1Image(volume(dims, blocks, np.uint8), oblique)
nib.save(img, os.path.join(out, "oblique.nii.gz"))
fc.expect_refusal(checks, "oblique.nii.gz", [os.path.join(out, "oblique.nii.gz"), "-o",
                                             os.path.join(out, "oblique.vtu")], "oblique orientation")
checks.ok(not os.path.exists(os.path.join(out, "series.vtu")) and not os.path.exists(os.path.join(out, "oblique.vtu")),
          "a refused input left a mesh behind")

checks.finish()
