#!/usr/bin/env bash
# NIfTI-1 files written by nibabel, their labels checked at the world
# coordinates nibabel and the standard define: tests/foreign_nifti.py.
exec /usr/bin/python3 "$(dirname "$0")/foreign_nifti.py"
