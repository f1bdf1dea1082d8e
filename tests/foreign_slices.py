"""Folders of slices written by ImageMagick and tifffile, read by cogmesh.

Slice k is the k-th file in the natural order of the names (slice_2 before
slice_10); pixel (i,j) of it is voxel (i,j,k) at (i*sx, j*sy, k*sz) from
0, the spacing that of the first slice (a PNG's metric pHYs, a TIFF's
resolution or ImageJ spacing=), 1 where the file has none. Cases:
ImageMagick 8-bit PNGs numbered without zero padding and with a metric
resolution, also as a pattern, 16-bit PNGs with padding, 1-bit PNGs (white
is 255: PNG widens a sample by bit replication, and ImageMagick stores a
0/255 mask in one bit), tifffile ImageJ slices numbered in steps of 5; numbering with a gap, and two files of one number, refused
with a sentence (a missing slice would shift every later one).
"""
import os
import shutil
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import foreign_common as fc  # noqa: E402

np, tifffile = fc.require(["numpy", "tifffile"], ["python3-numpy", "python3-tifffile"])
checks = fc.Checks()
out = fc.scratch("cogmesh_foreign_slices")
CONVERT = "/usr/bin/convert"   # Debian's ImageMagick 6, by its path
if not os.access(CONVERT, os.X_OK):
    print("FAIL: %s is missing: install imagemagick (.ci/setup does)" % CONVERT)
    sys.exit(1)

shape = (12, 26, 31)   # 12 slices: names 1..12 cross from one digit to two
blocks = {1: ((2, 3, 1), (6, 8, 4)), 2: ((20, 14, 6), (26, 21, 10)), 3: ((10, 2, 7), (14, 6, 10))}


def stack(blocks, dtype, values=None):
    d = np.zeros(shape, dtype)
    for label, (lo, hi) in blocks.items():
        d[lo[2]:hi[2] + 1, lo[1]:hi[1] + 1, lo[0]:hi[0] + 1] = values[label] if values else label
    return d


def counts_of(d):
    v, c = np.unique(d, return_counts=True)
    return {int(a): int(b) for a, b in zip(v, c)}


def pgm(path, plane, maxval):
    with open(path, "wb") as f:
        f.write(b"P5 %d %d %d\n" % (plane.shape[1], plane.shape[0], maxval))
        f.write(plane.astype(">u2" if maxval > 255 else np.uint8).tobytes())


def magick(src, dst, *opts):
    r = subprocess.run([CONVERT, src] + list(opts) + [dst], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    checks.ok(r.returncode == 0, "ImageMagick could not write %s: %s" % (dst, r.stdout))


def folder(name, data, pattern, maxval, *opts):
    """Writes each slice of data through ImageMagick into out/name."""
    d = os.path.join(out, name)
    os.makedirs(d)
    for k in range(data.shape[0]):
        src = os.path.join(out, "src.pgm")
        pgm(src, data[k], maxval)
        magick(src, os.path.join(d, pattern % (k + 1)), *opts)
    return d


def png_depth(path):
    """(bit depth, colour type) from a PNG's IHDR."""
    with open(path, "rb") as f:
        h = f.read(26)
    return (h[24], h[25]) if h[12:16] == b"IHDR" else None


def check(name, path, data, blocks, to_world, unit, labels=None):
    nz, ny, nx = data.shape
    fc.check_info(checks, name, fc.info(path), to_world, [nx, ny, nz], unit=unit, frame="none",
                  counts=counts_of(data if labels is None else labels))
    got = fc.mesh_labels(path, os.path.join(out, name + ".vtu"))
    fc.check_blocks(checks, name, got, to_world, blocks)


# 8-bit PNGs, slice_1.png .. slice_12.png, 5 pixels per centimetre (2 mm).
d = stack(blocks, np.uint8, {1: 40, 2: 200, 3: 255})
b = {40: blocks[1], 200: blocks[2], 255: blocks[3]}
png8 = folder("png8", d, "slice_%d.png", 255, "-density", "5", "-units", "PixelsPerCentimeter")
check("png8", png8, d, b, np.diag([2.0, 2.0, 1.0, 1.0]), "mm")
# The same slices as a pattern.
check("png8_pattern", os.path.join(png8, "slice_*.png"), d, b, np.diag([2.0, 2.0, 1.0, 1.0]), "mm")

# 16-bit PNGs, img_0001.png .., labels beyond 8 bits, no resolution.
d = stack(blocks, np.uint16, {1: 1000, 2: 65535, 3: 300})
b = {1000: blocks[1], 65535: blocks[2], 300: blocks[3]}
# (ImageMagick would store an empty slice in one bit without the defines.)
png16 = folder("png16", d, "img_%04d.png", 65535, "-define", "png:bit-depth=16", "-define", "png:color-type=0")
checks.ok(png_depth(os.path.join(png16, "img_0001.png")) == (16, 0), "png16: ImageMagick did not write 16-bit grey PNGs")
check("png16", png16, d, b, np.eye(4), "")

# 1-bit PNGs: white is 255, as PNG's bit replication defines it.
d = stack({1: blocks[1]}, np.uint8, {1: 255})
png1 = folder("png1", d, "mask%02d.png", 255, "-monochrome")
checks.ok(png_depth(os.path.join(png1, "mask01.png")) == (1, 0), "png1: ImageMagick did not write 1-bit grey PNGs")
check("png1", png1, d, {255: blocks[1]}, np.eye(4), "")

# tifffile ImageJ slices numbered in steps of 5, 0.4 um pixels, 2.5 um apart.
d = stack(blocks, np.uint16, {1: 1, 2: 2, 3: 3})
tif = os.path.join(out, "tif")
os.makedirs(tif)
for k in range(shape[0]):
    tifffile.imwrite(os.path.join(tif, "z%04d.tif" % (5 * k)), d[k], imagej=True, resolution=(2.5, 2.5),
                     metadata={"spacing": 2.5, "unit": "um"})
check("tif_step5", tif, d, blocks, np.diag([0.4, 0.4, 2.5, 1.0]), "micron")

# A gap: slice_7.png removed. Refused, as a folder and as a pattern.
gap = os.path.join(out, "gap")
shutil.copytree(png8, gap)
os.remove(os.path.join(gap, "slice_7.png"))
fc.expect_refusal(checks, "gap", [gap, "-o", os.path.join(out, "gap.vtu")],
                  "gap: expected slice numbers in steps of 1 (slice_1.png, slice_2.png, ...), found slice_8.png "
                  "after slice_6.png")
fc.expect_refusal(checks, "gap pattern", ["info", os.path.join(gap, "slice_*.png")], "found slice_8.png after slice_6.png")
# Steps of 5 with one missing.
os.remove(os.path.join(tif, "z0030.tif"))
fc.expect_refusal(checks, "tif gap", ["info", tif], "expected slice numbers in steps of 5 (z0000.tif, z0005.tif, ...), "
                  "found z0035.tif after z0025.tif")
# Two files of one number.
dup = os.path.join(out, "dup")
shutil.copytree(png8, dup)
shutil.copy(os.path.join(dup, "slice_3.png"), os.path.join(dup, "slice_03.png"))
fc.expect_refusal(checks, "dup", ["info", dup], "expected one slice per number, found slice_03.png and slice_3.png "
                  "both numbered 3")
checks.ok(not os.path.exists(os.path.join(out, "gap.vtu")), "a refused folder left a mesh behind")

checks.finish()
