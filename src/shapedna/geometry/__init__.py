"""Geometry: what the shape is (meshes, built-in shapes, files)."""

from .io import read_mesh
from .mesh import RepairReport, TriangleMesh, remove_degenerate_triangles
from .shapes import SHAPES, mesh_from_spec, parse_shape_spec

__all__ = [
    "SHAPES",
    "RepairReport",
    "TriangleMesh",
    "mesh_from_spec",
    "parse_shape_spec",
    "read_mesh",
    "remove_degenerate_triangles",
]
