#!/usr/bin/env bash
# cogmesh --sample: scalar images sampled onto meshes, read back with VTK,
# the Gmsh API and meshio: tests/sample_check.py.
exec /usr/bin/python3 "$(dirname "$0")/sample_check.py"
