"""TIFF stacks written by tifffile (python3-tifffile) and ImageMagick, read
by cogmesh.

A TIFF has no world frame: voxel (i,j,k) is column i of row j (row 0 first
in the file) of page k, at (i*sx, j*sy, k*sz) from the origin 0. The
spacing is what the writer records: X/YResolution in pixels per centimetre
or inch (in mm), or for an ImageJ file pixels per its unit= with the slice
distance from spacing=. Labels are the stored sample values (a 1-bit
min-is-white page, as tifffile writes boolean masks, is not inverted).
Cases: tiled with partial tiles (16-bit, and 1-bit), BigTIFF (deflate,
signed labels, tiled), planar configuration 2 (refused with a sentence),
1-bit from both writers, ImageJ 16-bit with spacing in microns and in mm,
Fiji hyperstacks (slices= read as the stack, channels= and frames= refused
with a sentence), ImageJ's one-page layout of a stack over 4 GB (refused:
its images= counts more pages than the file has), ImageMagick multi-page 16-bit tiles with a resolution in
pixels per centimetre and per inch, and without any (no unit then).
"""
import os
import struct
import subprocess
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import foreign_common as fc  # noqa: E402

np, tifffile = fc.require(["numpy", "tifffile"], ["python3-numpy", "python3-tifffile"])
checks = fc.Checks()
out = fc.scratch("cogmesh_foreign_tiff")
# Debian's ImageMagick 6, by its path: another "convert" may come first on PATH.
CONVERT = "/usr/bin/convert"
if not os.access(CONVERT, os.X_OK):
    print("FAIL: %s is missing: install imagemagick (.ci/setup does)" % CONVERT)
    sys.exit(1)


def stack(shape, blocks, dtype):
    """A (Z, Y, X) array with each label's block (cogmesh indices (i,j,k)
    = (x, y, z), inclusive) filled."""
    d = np.zeros(shape, dtype)
    for label, (lo, hi) in blocks.items():
        d[lo[2]:hi[2] + 1, lo[1]:hi[1] + 1, lo[0]:hi[0] + 1] = label
    return d


def grid(sx, sy, sz):
    return np.diag([sx, sy, sz, 1.0])


def counts_of(d):
    v, c = np.unique(d, return_counts=True)
    return {int(a): int(b) for a, b in zip(v, c)}


def check(name, data, blocks, to_world, unit):
    """info and mesh of out/name against the TIFF definition."""
    path = os.path.join(out, name)
    nz, ny, nx = data.shape
    fc.check_info(checks, name, fc.info(path), to_world, [nx, ny, nz], unit=unit, frame="none",
                  counts=counts_of(data))
    got = fc.mesh_labels(path, os.path.join(out, name.rsplit(".", 1)[0] + ".vtu"))
    fc.check_blocks(checks, name, got, to_world, blocks, dims2=nz == 1)


def tags(path):
    """tiffinfo's description of every page, to confirm what the writer wrote."""
    return subprocess.run(["tiffinfo", path], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True).stdout


# Pages of 37 x 29: partial 16 x 16 tiles at the right and the bottom, where
# label 500 lies. Blocks of 4 to 7 voxels a side, apart from each other and
# from the faces of the box.
shape = (8, 29, 37)
blocks = {500: ((29, 20, 1), (34, 26, 4)), 7: ((2, 3, 3), (6, 7, 6)), 65535: ((13, 10, 2), (18, 16, 6))}

# tifffile, tiled, 16-bit, resolution in pixels per centimetre: 2 and 4 px/cm are 5 and 2.5 mm.
d = stack(shape, blocks, np.uint16)
tifffile.imwrite(os.path.join(out, "tiled.tif"), d, tile=(16, 16), resolution=(2.0, 4.0),
                 resolutionunit="CENTIMETER")
t = tags(os.path.join(out, "tiled.tif"))
checks.ok("Tile Width: 16" in t and "pixels/cm" in t, "tiled.tif: tifffile did not write 16 x 16 tiles in px/cm")
check("tiled.tif", d, blocks, grid(5.0, 2.5, 1.0), "mm")

# BigTIFF, deflate, signed 16-bit labels, resolution in pixels per inch (254 px/inch = 0.1 mm).
b = {-300: blocks[500], -1: blocks[7], 32767: blocks[65535]}
d = stack(shape, b, np.int16)
tifffile.imwrite(os.path.join(out, "big.btf"), d, bigtiff=True, compression="zlib", resolution=(254.0, 127.0),
                 resolutionunit="INCH")
with open(os.path.join(out, "big.btf"), "rb") as f:
    checks.ok(f.read(4) in (b"II+\0", b"MM\0+"), "big.btf: tifffile did not write a BigTIFF")
check("big.btf", d, b, grid(0.1, 0.2, 1.0), "mm")

# BigTIFF and tiled, 32-bit labels.
b = {100000: blocks[500], 3: blocks[7], 2147483647: blocks[65535]}
d = stack(shape, b, np.uint32)
tifffile.imwrite(os.path.join(out, "big_tiled.tif"), d, bigtiff=True, tile=(16, 16), compression="zlib")
check("big_tiled.tif", d, b, grid(1, 1, 1), "")

# 1-bit: tifffile writes a boolean stack packed, min-is-white, the set bits 1.
b1 = {1: blocks[7]}
d = stack(shape, b1, np.uint8)
tifffile.imwrite(os.path.join(out, "bits.tif"), d.astype(bool))
t = tags(os.path.join(out, "bits.tif"))
page = tifffile.TiffFile(os.path.join(out, "bits.tif")).pages[0]
checks.ok(page.bitspersample == 1 and page.photometric == 0, "bits.tif: tifffile did not write 1-bit min-is-white")
check("bits.tif", d, b1, grid(1, 1, 1), "")
# The same, tiled (rows of partial tiles are whole bytes).
b1 = {1: blocks[500]}
d = stack(shape, b1, np.uint8)
tifffile.imwrite(os.path.join(out, "bits_tiled.tif"), d.astype(bool), tile=(16, 16))
check("bits_tiled.tif", d, b1, grid(1, 1, 1), "")

# Planar configuration 2 (an RGB page in three planes): refused with a sentence.
tifffile.imwrite(os.path.join(out, "planar.tif"), np.zeros((3, 29, 37), np.uint8), planarconfig="separate",
                 photometric="rgb")
checks.ok("separate image planes" in tags(os.path.join(out, "planar.tif")), "planar.tif: not planar configuration 2")
fc.expect_refusal(checks, "planar.tif", ["info", os.path.join(out, "planar.tif")],
                  "planar.tif: page 1: expected interleaved samples, found 3 planes (planar configuration 2)")
fc.expect_refusal(checks, "planar.tif", [os.path.join(out, "planar.tif"), "-o", os.path.join(out, "planar.vtu")],
                  "planar configuration 2")

# ImageJ (as Fiji saves a stack): 16-bit, 0.25 x 0.5 um pixels, slices 1.5 um apart.
d = stack(shape, blocks, np.uint16)
tifffile.imwrite(os.path.join(out, "imagej_um.tif"), d, imagej=True, resolution=(1 / 0.25, 1 / 0.5),
                 metadata={"spacing": 1.5, "unit": "um", "axes": "ZYX"})
desc = tifffile.TiffFile(os.path.join(out, "imagej_um.tif")).pages[0].description
checks.ok(desc.startswith("ImageJ=") and "spacing=1.5" in desc and "slices=8" in desc,
          "imagej_um.tif: tifffile wrote no ImageJ description with spacing and slices: %r" % desc)
check("imagej_um.tif", d, blocks, grid(0.25, 0.5, 1.5), "micron")
# ... and in mm, 8-bit.
b = {1: blocks[500], 2: blocks[7], 255: blocks[65535]}
d = stack(shape, b, np.uint8)
tifffile.imwrite(os.path.join(out, "imagej_mm.tif"), d, imagej=True, resolution=(1 / 0.3, 1 / 0.3),
                 metadata={"spacing": 0.9, "unit": "mm", "axes": "ZYX"})
check("imagej_mm.tif", d, b, grid(0.3, 0.3, 0.9), "mm")

# Fiji hyperstacks: TZCYX. One channel and one frame: the slices are the stack.
d = stack(shape, blocks, np.uint16)
tifffile.imwrite(os.path.join(out, "hyper_slices.tif"), d[None, :, None], imagej=True, resolution=(2.0, 2.0),
                 metadata={"spacing": 2.0, "unit": "micron", "axes": "TZCYX"})
desc = tifffile.TiffFile(os.path.join(out, "hyper_slices.tif")).pages[0].description
checks.ok("slices=8" in desc, "hyper_slices.tif: no slices= in %r" % desc)
check("hyper_slices.tif", d, blocks, grid(0.5, 0.5, 2.0), "micron")
# Two channels, three frames: refused, each with its sentence.
h = np.zeros((1, 6, 2, 29, 37), np.uint8)
tifffile.imwrite(os.path.join(out, "hyper_channels.tif"), h, imagej=True, metadata={"axes": "TZCYX"})
fc.expect_refusal(checks, "hyper_channels.tif", ["info", os.path.join(out, "hyper_channels.tif")],
                  "hyper_channels.tif: expected a single-channel label stack, found an ImageJ hyperstack with 2 "
                  "channels")
h = np.zeros((3, 6, 1, 29, 37), np.uint8)
tifffile.imwrite(os.path.join(out, "hyper_frames.tif"), h, imagej=True, metadata={"axes": "TZCYX"})
fc.expect_refusal(checks, "hyper_frames.tif", [os.path.join(out, "hyper_frames.tif"), "-o",
                                               os.path.join(out, "hyper_frames.vtu")],
                  "hyper_frames.tif: expected a single time point, found an ImageJ hyperstack with 3 frames")
checks.ok(not os.path.exists(os.path.join(out, "hyper_frames.vtu")), "a refused hyperstack left a mesh behind")

# ImageJ's layout of a stack over 4 GB: one page, the other images' samples
# after it, counted only by images=. Made from a tifffile ImageJ stack (its
# samples are contiguous) by ending the page chain after the first page;
# tifffile itself still reads the whole stack from it.
d = stack(shape, blocks, np.uint16)
big = os.path.join(out, "imagej_one_ifd.tif")
tifffile.imwrite(big, d, imagej=True, metadata={"axes": "ZYX"})
with tifffile.TiffFile(big) as t:
    first_ifd = t.pages[0].offset
with open(big, "r+b") as f:
    f.seek(first_ifd)
    entries = struct.unpack("<H", f.read(2))[0]
    f.seek(first_ifd + 2 + 12 * entries)
    f.write(b"\0\0\0\0")
with tifffile.TiffFile(big) as t:
    checks.ok(len(t.pages) == 1 and t.asarray().shape == d.shape,
              "imagej_one_ifd.tif: tifffile does not read the stack from one page (%d pages)" % len(t.pages))
fc.expect_refusal(checks, "imagej_one_ifd.tif", ["info", big],
                  "imagej_one_ifd.tif: expected the 8 pages its ImageJ description counts (images=8), found 1")


# ImageMagick: pages from PGM slices (binary, 16-bit big-endian samples).
def pgm(path, plane):
    with open(path, "wb") as f:
        f.write(b"P5 %d %d 65535\n" % (plane.shape[1], plane.shape[0]))
        f.write(plane.astype(">u2").tobytes())


d = stack(shape, blocks, np.uint16)
pages = []
for k in range(shape[0]):
    pages.append(os.path.join(out, "page%d.pgm" % k))
    pgm(pages[-1], d[k])


def magick(name, *opts):
    r = subprocess.run([CONVERT] + pages + list(opts) + [os.path.join(out, name)], stdout=subprocess.PIPE,
                       stderr=subprocess.STDOUT, text=True)
    checks.ok(r.returncode == 0, "ImageMagick could not write %s: %s" % (name, r.stdout))


# 16-bit tiles, 4 pixels per centimetre (2.5 mm), LZW.
magick("im_tiled.tif", "-depth", "16", "-define", "tiff:tile-geometry=16x16", "-compress", "LZW",
       "-density", "4", "-units", "PixelsPerCentimeter")
t = tags(os.path.join(out, "im_tiled.tif"))
checks.ok("Tile Width: 16" in t and "Bits/Sample: 16" in t and "LZW" in t,
          "im_tiled.tif: ImageMagick did not write 16-bit LZW tiles")
check("im_tiled.tif", d, blocks, grid(2.5, 2.5, 1.0), "mm")
# Strips, 127 x 254 pixels per inch (0.2 x 0.1 mm).
magick("im_inch.tif", "-depth", "16", "-density", "127x254", "-units", "PixelsPerInch")
check("im_inch.tif", d, blocks, grid(0.2, 0.1, 1.0), "mm")
# No resolution at all: spacing 1 and no unit (ResolutionUnit then defaults to inch, which means nothing).
magick("im_plain.tif", "-depth", "16")
checks.ok("Resolution" not in tags(os.path.join(out, "im_plain.tif")), "im_plain.tif: has a resolution")
check("im_plain.tif", d, blocks, grid(1, 1, 1), "")

# 1-bit from ImageMagick (min-is-black): white is 1.
b1 = {1: blocks[7]}
d = stack(shape, b1, np.uint8) * 65535
pages = []
for k in range(shape[0]):
    pages.append(os.path.join(out, "bit%d.pgm" % k))
    pgm(pages[-1], d[k])
magick("im_bilevel.tif", "-type", "bilevel", "-depth", "1")
t = tags(os.path.join(out, "im_bilevel.tif"))
checks.ok("Bits/Sample: 1" in t and "min-is-black" in t, "im_bilevel.tif: ImageMagick did not write 1-bit")
check("im_bilevel.tif", (d > 0).astype(np.uint8), b1, grid(1, 1, 1), "")

checks.finish()
