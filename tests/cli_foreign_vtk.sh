#!/usr/bin/env bash
# MetaImage and NIfTI volumes written by VTK's own writers, their labels
# checked where VTK puts them: tests/foreign_vtk.py.
exec /usr/bin/python3 "$(dirname "$0")/foreign_vtk.py"
