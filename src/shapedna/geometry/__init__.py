"""Geometry: what the shape is (meshes, built-in shapes, files)."""

from .io import read_mesh
from .mesh import RepairReport, TriangleMesh, remove_degenerate_triangles
from .parametric import ParametricPatch, ParametricSurface, SurfaceMap
from .shapes import SHAPES, parse_shape_spec, shape_from_spec

__all__ = [
    "SHAPES",
    "ParametricPatch",
    "ParametricSurface",
    "RepairReport",
    "SurfaceMap",
    "TriangleMesh",
    "parse_shape_spec",
    "read_mesh",
    "remove_degenerate_triangles",
    "shape_from_spec",
]
