"""Meshes: straight triangles and tetrahedra, their topology, subdivision, repairs, curved (isoparametric) solids."""

from .curved import CurvedTetMesh, implicit_projection, sphere_projection
from .tet import TetMesh
from .triangle import REPAIRS, RepairReport, TriangleMesh, remove_degenerate_triangles

__all__ = [
    "REPAIRS",
    "CurvedTetMesh",
    "RepairReport",
    "TetMesh",
    "TriangleMesh",
    "implicit_projection",
    "remove_degenerate_triangles",
    "sphere_projection",
]
