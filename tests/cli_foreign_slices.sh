#!/usr/bin/env bash
# Slice folders written by ImageMagick and tifffile (natural order, PNG
# resolution, 16-bit and 1-bit PNGs, ImageJ slices, numbering with a gap or
# a doubled number refused): tests/foreign_slices.py.
exec /usr/bin/python3 "$(dirname "$0")/foreign_slices.py"
