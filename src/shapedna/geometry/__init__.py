"""Geometry: what the shape is — meshes, parametrized surfaces and solids, built-in shapes, files.

Every kind of shape is a :class:`Shape` (see :mod:`.shape`); :func:`load_shape`
makes one from a file (:mod:`.io`) or a built-in spec (:mod:`.catalog`).
"""

from .catalog import SHAPES, parse_shape_spec, shape_from_spec
from .io import load_shape, read_shape, register_reader
from .mesh import CurvedTetMesh, RepairReport, TetMesh, TriangleMesh, remove_degenerate_triangles
from .mesh_files import read_mesh
from .parametric import ParametricPatch, ParametricSolid, ParametricSurface, SolidMap, SurfaceMap
from .read_options import ReadOptions
from .shape import CellGeometry, Shape

__all__ = [
    "SHAPES",
    "CellGeometry",
    "CurvedTetMesh",
    "ParametricPatch",
    "ParametricSolid",
    "ParametricSurface",
    "ReadOptions",
    "RepairReport",
    "Shape",
    "SolidMap",
    "SurfaceMap",
    "TetMesh",
    "TriangleMesh",
    "load_shape",
    "parse_shape_spec",
    "read_mesh",
    "read_shape",
    "register_reader",
    "remove_degenerate_triangles",
    "shape_from_spec",
]
