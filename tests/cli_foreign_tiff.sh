#!/usr/bin/env bash
# TIFF stacks written by tifffile and ImageMagick (tiles, BigTIFF, planar
# configuration 2, 1-bit, ImageJ spacing, Fiji hyperstacks), their labels
# checked where the writers put them: tests/foreign_tiff.py.
exec /usr/bin/python3 "$(dirname "$0")/foreign_tiff.py"
