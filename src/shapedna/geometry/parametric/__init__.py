"""Exact geometry: parametrized surfaces and solids (analytic maps, O-grids, NURBS, height fields)."""

from .maps import ParametricMap, ParametricPatch, SolidMap, SurfaceMap
from .shape import ParametricCellMap, ParametricShape, ParametricSolid, ParametricSurface

__all__ = [
    "ParametricCellMap",
    "ParametricMap",
    "ParametricPatch",
    "ParametricShape",
    "ParametricSolid",
    "ParametricSurface",
    "SolidMap",
    "SurfaceMap",
]
