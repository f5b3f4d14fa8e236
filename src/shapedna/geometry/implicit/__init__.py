"""Smooth closed surfaces given as zero sets ``{F = 0}``, meshed and curved onto themselves exactly."""

from .builders import double_torus_surface, implicit_mesh
from .functions import ImplicitFunction, SmoothMin, TorusDistance
from .surface import ImplicitSurface, ProjectedCellMap, projection

__all__ = [
    "ImplicitFunction",
    "ImplicitSurface",
    "ProjectedCellMap",
    "SmoothMin",
    "TorusDistance",
    "double_torus_surface",
    "implicit_mesh",
    "projection",
]
